//! The approach search for a grasp candidate ([`check`]): the gripper opened to `width + clearance` (clamped to its maximum
//! opening) at the hand pose must not intersect the scene, nor along a straight approach from
//! [`CollideOptions::approach_m`] back: each gripper shape is cast (parry `cast_shapes`,
//! conservative advancement, exact) from the retreated pose along the approach to the grasp
//! pose, so the whole swept volume is covered, not samples of it. When the preferred approach
//! collides, other poses are tried ([`approach_poses`]): approaches turned about the closing axis
//! by ±`step`, ±2·`step`, …, and (round sections, [`CollideOptions::roll`]) the whole grasp
//! rolled about the object's axis by ±`step`, … ([`Candidate::rolled`]: closing axis, contacts
//! and normals turn round the section), each rolled grasp turned again, all while the approach
//! stays within [`CollideOptions::max_tilt_deg`] of the viewing direction; the free one least
//! tilted from the view is kept. A sweep whose first contact comes in its last few millimetres
//! is stopped short by raising the TCP, as long as the contact line stays inside the pad by
//! [`CollideOptions::pad_margin`] of its height (see [`check`] and [`max_raise_m`]). The target's
//! own visible surface is an obstacle too (see [`crate::collide::Scene`]).
//!
//!
//! The sweeps themselves are [`crate::collide::sweep`]; this module chooses the poses and keeps
//! the first free one.

use nalgebra::{Isometry3, Point3, Unit, Vector3};

use super::candidate::Candidate;
use crate::camera::Camera;
use crate::collide::field::gripper_samples;
use crate::collide::{CollideOptions, Scene};

/// Spacing of the gripper's sample points for the height-field prune, metres.
pub const FIELD_STEP_M: f64 = 0.01;

/// How far behind the observed surface a sample point must lie for the prune to reject a pose,
/// metres: 3 mm, above a D415's depth noise at 0.7 m (about 1 mm), so the prune rejects only
/// what the exact sweep against the mesh rejects too (see [`crate::collide::field`]).
pub const FIELD_MARGIN_M: f64 = 0.003;
use crate::gripper::Gripper;

/// The outcome of checking one candidate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearance {
    /// The grasp as held: the candidate rolled by [`Clearance::roll_deg`]. Its contacts are where
    /// the pads touch (a raise within the pad leaves them where they were).
    pub candidate: Candidate,
    /// The collision-free approach found.
    pub approach: Unit<Vector3<f64>>,
    /// The hand pose (camera ← hand) with that approach: its origin is the TCP, between the pad
    /// centres.
    pub hand: Isometry3<f64>,
    /// The pre-shape the collision check used, metres (the widest chord under the pads
    /// ([`Candidate::widest_m`]) + clearance, at most the maximum opening): an executor opens
    /// the hand to this before the approach.
    pub opening_m: f64,
    /// The angle the approach was turned about the closing axis, degrees.
    pub turned_deg: f64,
    /// The angle the grasp was rolled about the object's axis, degrees.
    pub roll_deg: f64,
    /// The angle the grasp was turned about the approach through a ball's centre, degrees
    /// ([`SPHERE_YAWS_DEG`]; 0 on anything but a ball).
    pub yaw_deg: f64,
    /// How far the TCP was raised along `−approach` from the contacts' midpoint, metres: the
    /// contact line sits this far from the pad centre towards the finger tips.
    pub raise_m: f64,
    /// The distance from the contact line to the nearer pad edge along the approach, metres
    /// (`pad_half − raise`): how far the contact patch is inside the pad.
    pub pad_overlap_m: f64,
    /// The smallest distance from the open hand to the scene other than the target (depth mesh
    /// of the neighbours and the support, container), over the straight approach, metres (exact,
    /// at most 32 mm; see [`Scene::clearance`]).
    pub clearance_m: f64,
}

/// The largest raise of the TCP along `−approach` that keeps the contact patch inside the pad
/// by `pad_margin` of its height: `pad_h (1/2 − margin)`. Then the finger tips, `pad_h / 2`
/// past the TCP, also reach `margin · pad_h` past the contact line, the widest chord of a round
/// section.
pub fn max_raise_m(gripper: &Gripper, pad_margin: f64) -> f64 {
    let pad_h = gripper.pad_size_m[1].max(0.0);
    (pad_h * (0.5 - pad_margin)).max(0.0)
}

/// The approach angles tried, in order: 0, +step, −step, +2 step, … while the approach stays
/// within `max_tilt_deg` of the view.
pub fn approach_angles(c: &Candidate, opts: &CollideOptions) -> Vec<f64> {
    let step = opts.step_deg.max(0.5);
    let max_turn = 180.0;
    let mut out = vec![0.0];
    let mut k = 1.0;
    while k * step <= max_turn {
        for a in [k * step, -k * step] {
            let z = c.approach_turned(a.to_radians());
            if z.angle(&c.view).to_degrees() <= opts.max_tilt_deg + 1e-9 {
                out.push(a);
            }
        }
        k += 1.0;
    }
    out
}

/// The `(roll, turn)` pairs tried, degrees, least tilt from the view first (ties in the order
/// roll 0, +step, −step, …, then [`approach_angles`] order). Rolls (about the object's axis, by
/// ±step, ±2 step, … up to `max_tilt_deg`) are tried only with [`CollideOptions::roll`] and on
/// round sections ([`Candidate::is_round`]); each rolled grasp then turns its approach about its
/// own closing axis. Every pair kept has its approach within `max_tilt_deg` of the view.
pub fn approach_poses(c: &Candidate, camera: &Camera, opts: &CollideOptions) -> Vec<(f64, f64)> {
    let step = opts.step_deg.max(0.5);
    let mut rolls = vec![0.0];
    if opts.roll && c.is_round() {
        let mut k = 1.0;
        while k * step <= opts.max_tilt_deg + 1e-9 {
            rolls.extend([k * step, -k * step]);
            k += 1.0;
        }
    }
    let mut out: Vec<(f64, f64, f64)> = Vec::new();
    for roll in rolls {
        let rc = c.rolled(roll.to_radians(), camera);
        for turn in approach_angles(&rc, opts) {
            let tilt = rc.approach_turned(turn.to_radians()).angle(&c.view);
            out.push((tilt, roll, turn));
        }
    }
    // Stable: equal tilts keep the generation order.
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out.into_iter().map(|(_, r, t)| (r, t)).collect()
}

/// The turns of a grasp about its approach through a ball's centre, degrees, tried for each
/// approach of [`approach_poses`] ([`check_about`]): the closing axis, and with it the palm's
/// 204 mm long side on a Franka hand, 30° apart over the half turn (exhaustive's six rolls),
/// unturned first. On a ball each is the same grasp of the same solid (its width and friction
/// margin do not change), so the palm may lie along a gap between neighbours the unturned hand
/// would hit.
pub const SPHERE_YAWS_DEG: [f64; 6] = [0.0, 30.0, -30.0, 60.0, -60.0, 90.0];

/// Checks a candidate: the first collision-free pose in [`approach_poses`] order, or `None`.
///
/// Each pose is swept from [`CollideOptions::approach_m`] back, against the scene and the
/// target's own visible surface. With [`CollideOptions::raise`], a sweep whose first contact
/// comes late — after travelling `t · d_a` of the approach `d_a` — is stopped short: the TCP is
/// raised along `−approach` by `(1 − t) d_a + 1 mm` (the sweep is then free up to 1 mm before
/// that contact), if that stays within [`max_raise_m`] for [`CollideOptions::pad_margin`]: the
/// contact patch stays inside the pad by that fraction of its height, and the finger tips reach
/// past the widest chord. This is what lets the finger tips clear the support under a thin
/// object. The raised pose is checked again before it is kept.
pub fn check(
    scene: &Scene,
    gripper: &Gripper,
    c: &Candidate,
    opts: &CollideOptions,
) -> Option<Clearance> {
    check_about(scene, gripper, c, opts, None)
}

/// [`check`]; on a ball (`ball_centre`: its measured centre), each approach is also tried with
/// the grasp turned about it through the centre by [`SPHERE_YAWS_DEG`]
/// ([`Candidate::turned_about`]): every pose of [`approach_poses`] unturned first (so a ball's
/// grasp free without a turn is the one [`check`] finds), then each turn in that order.
pub fn check_about(
    scene: &Scene,
    gripper: &Gripper,
    c: &Candidate,
    opts: &CollideOptions,
    ball_centre: Option<Point3<f64>>,
) -> Option<Clearance> {
    match ball_centre {
        Some(o) => check_yaws(scene, gripper, c, opts, Some(o), &SPHERE_YAWS_DEG),
        None => check_yaws(scene, gripper, c, opts, None, &[0.0]),
    }
}

/// [`check_about`] on a ball without its unturned poses: the first free pose of the turns
/// [`SPHERE_YAWS_DEG`]`[1..]`, for a candidate [`check`] already found no free pose for (then
/// `check_about(.., Some(ball_centre))` finds exactly this, and the unturned poses need not be
/// swept again).
pub fn check_turned_about(
    scene: &Scene,
    gripper: &Gripper,
    c: &Candidate,
    opts: &CollideOptions,
    ball_centre: Point3<f64>,
) -> Option<Clearance> {
    check_yaws(
        scene,
        gripper,
        c,
        opts,
        Some(ball_centre),
        &SPHERE_YAWS_DEG[1..],
    )
}

/// The first free pose over `yaws` (each over every pose of [`approach_poses`]).
fn check_yaws(
    scene: &Scene,
    gripper: &Gripper,
    c: &Candidate,
    opts: &CollideOptions,
    ball_centre: Option<Point3<f64>>,
    yaws: &[f64],
) -> Option<Clearance> {
    let opening = (c.widest_m.max(c.width_m) + opts.clearance_m).min(gripper.max_width_m);
    let pad_half = gripper.pad_size_m[1].max(0.0) / 2.0;
    let a_m = opts.approach_m;
    let max_raise = if opts.raise && a_m > 0.0 {
        max_raise_m(gripper, opts.pad_margin)
    } else {
        0.0
    };
    let margin = 0.001;
    // A first contact before this fraction needs a larger raise than allowed.
    let t_min = if a_m > 0.0 {
        (1.0 - (max_raise - margin) / a_m) as f32
    } else {
        1.0
    };
    // The height-field prune's points, and its margins: at the grasp pose a raise may still
    // pull the hand back by `max_raise`; elsewhere only the noise margin.
    let samples = gripper_samples(gripper, opening, FIELD_STEP_M);
    let z_margin = FIELD_MARGIN_M;
    let poses = approach_poses(c, scene.camera(), opts);
    yaws.iter()
        .flat_map(|&yaw| poses.iter().map(move |&(roll, turn)| (roll, turn, yaw)))
        .find_map(|(roll, turn, yaw)| {
            let rolled = c.rolled(roll.to_radians(), scene.camera());
            let approach = rolled.approach_turned(turn.to_radians());
            let rc = match ball_centre {
                Some(o) if yaw != 0.0 => {
                    rolled.turned_about(&o, &approach, yaw.to_radians(), scene.camera())
                }
                _ => rolled,
            };
            let hand = rc.hand_pose(&approach);
            // The cheapest test: sample points of the open hand deep behind the observed
            // surface at the grasp, half-way or at the pre-grasp pose (no parry query).
            let back = |f: f64| {
                let mut h = hand;
                h.translation.vector -= approach.into_inner() * (a_m * f);
                h
            };
            if scene.behind_surface(&samples, &hand, max_raise + z_margin)
                || (a_m > 0.0
                    && (scene.behind_surface(&samples, &back(1.0), z_margin)
                        || scene.behind_surface(&samples, &back(0.5), z_margin)))
            {
                return None;
            }
            // The cheapest test first: the open hand at the pre-grasp pose, a static
            // intersection. A contact there is a first impact at t = 0, which no raise frees, so
            // the sweep below would reject the pose too.
            if a_m > 0.0 {
                let z = hand.rotation * Vector3::z();
                let mut pre = hand;
                pre.translation.vector -= z * a_m;
                if scene.gripper_collides(gripper, &pre, opening, 0.0) {
                    return None;
                }
            }
            let raise = if max_raise > margin {
                match scene.first_impact(gripper, &hand, opening, a_m, t_min) {
                    None => 0.0,
                    Some(t) if t >= t_min => {
                        let raise = (1.0 - f64::from(t)) * a_m + margin;
                        let raised = rc.hand_pose_raised(&approach, raise);
                        if scene.gripper_collides(gripper, &raised, opening, a_m - raise) {
                            return None;
                        }
                        raise
                    }
                    Some(_) => return None,
                }
            } else if scene.gripper_collides(gripper, &hand, opening, a_m) {
                return None;
            } else {
                0.0
            };
            let hand = rc.hand_pose_raised(&approach, raise);
            Some(Clearance {
                candidate: rc,
                approach,
                hand,
                opening_m: opening,
                turned_deg: turn,
                roll_deg: roll,
                yaw_deg: yaw,
                raise_m: raise,
                pad_overlap_m: pad_half - raise,
                clearance_m: scene.clearance(gripper, &hand, opening, a_m - raise),
            })
        })
}
