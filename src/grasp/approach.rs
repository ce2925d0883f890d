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
use crate::collide::field::{first_point_entering_convex, gripper_samples};
use crate::collide::sweep::{ContactHint, TOI_STEP_M};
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
    check_about_with(
        scene,
        gripper,
        c,
        opts,
        ball_centre,
        &mut Samples::default(),
    )
    .map(|cl| measure_clearance(scene, gripper, cl, opts))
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
    check_turned_about_with(
        scene,
        gripper,
        c,
        opts,
        ball_centre,
        &mut Samples::default(),
    )
    .map(|cl| measure_clearance(scene, gripper, cl, opts))
}

/// The height-field prune's sample points of one gripper ([`gripper_samples`] at
/// [`FIELD_STEP_M`]), kept per opening: the candidates of one object mostly share an opening
/// (the maximum, or the same chord plus clearance), and the points need computing once. Use one
/// `Samples` with one gripper only. Behind it, each thread keeps the last [`SHARED_SAMPLES`]
/// point sets it computed, keyed by everything [`gripper_samples`] reads (each shape's pose and
/// bounding box bit for bit, and its faces), so that the objects of a frame and the frames of a
/// data set share them too.
#[derive(Debug, Clone, Default)]
pub struct Samples {
    by_opening: Vec<(u64, Vec<Point3<f64>>)>,
}

/// How many point sets each thread keeps for [`Samples`].
pub const SHARED_SAMPLES: usize = 64;

/// Point sets by [`samples_key`], oldest first.
type SharedSets = std::collections::VecDeque<(Vec<u64>, Vec<Point3<f64>>)>;

thread_local! {
    static SHARED: std::cell::RefCell<SharedSets> =
        const { std::cell::RefCell::new(std::collections::VecDeque::new()) };
}

/// Everything [`gripper_samples`] reads of the gripper opened to `opening_m`, as bits: per
/// shape its pose, its local bounding box and its faces (`None` for a shape without faces,
/// whose points are then not shared).
fn samples_key(gripper: &Gripper, opening_m: f64) -> Option<Vec<u64>> {
    // The opening first: keys of other openings differ there, not after the palm's faces.
    let mut key = vec![opening_m.to_bits(), FIELD_STEP_M.to_bits()];
    for (pose, shape) in gripper.shapes_at(opening_m) {
        let t = pose.translation.vector;
        let q = pose.rotation.coords;
        key.extend([t.x, t.y, t.z, q.x, q.y, q.z, q.w].map(f64::to_bits));
        let aabb = shape.compute_local_aabb();
        let (lo, hi) = (aabb.mins, aabb.maxs);
        key.extend([lo.x, lo.y, lo.z, hi.x, hi.y, hi.z].map(|v| u64::from(v.to_bits())));
        let faces = crate::collide::exact::halfspaces(shape.as_ref())?;
        key.push(faces.len() as u64);
        for (n, d) in faces {
            key.extend([n.x, n.y, n.z, d].map(f64::to_bits));
        }
    }
    Some(key)
}

impl Samples {
    /// The points of `gripper` opened to `opening_m`.
    fn of(&mut self, gripper: &Gripper, opening_m: f64) -> &[Point3<f64>] {
        let key = opening_m.to_bits();
        let i = match self.by_opening.iter().position(|(k, _)| *k == key) {
            Some(i) => i,
            None => {
                let pts = shared_samples(gripper, opening_m);
                self.by_opening.push((key, pts));
                self.by_opening.len() - 1
            }
        };
        &self.by_opening[i].1
    }
}

/// [`gripper_samples`] at [`FIELD_STEP_M`], from this thread's shared sets when it has them.
fn shared_samples(gripper: &Gripper, opening_m: f64) -> Vec<Point3<f64>> {
    let Some(key) = samples_key(gripper, opening_m) else {
        return gripper_samples(gripper, opening_m, FIELD_STEP_M);
    };
    if let Some(pts) = SHARED.with(|s| {
        s.borrow()
            .iter()
            .find(|(k, _)| *k == key)
            .map(|(_, p)| p.clone())
    }) {
        return pts;
    }
    let pts = gripper_samples(gripper, opening_m, FIELD_STEP_M);
    SHARED.with(|s| {
        let mut s = s.borrow_mut();
        if s.len() >= SHARED_SAMPLES {
            s.pop_front();
        }
        s.push_back((key, pts.clone()));
    });
    pts
}

/// [`Clearance::clearance_m`] of a pose [`check_about_with`], [`check_turned_about_with`] or
/// [`check_about_approach_with`] found: the same value [`check`] measures with the pose (the
/// exact distance of [`Scene::clearance`], over the approach left after the raise). Those three
/// leave it unmeasured (NaN), as it is the costliest query of a free pose (a distance, not a
/// yes or no) and a planner refuses many free poses for other reasons (the pad gates) first.
pub fn measure_clearance(
    scene: &Scene,
    gripper: &Gripper,
    cl: Clearance,
    opts: &CollideOptions,
) -> Clearance {
    Clearance {
        clearance_m: scene.clearance(
            gripper,
            &cl.hand,
            cl.opening_m,
            opts.approach_m - cl.raise_m,
        ),
        ..cl
    }
}

/// [`check_about`], the prune's points from `samples` (one gripper's; see [`Samples`]): the same
/// pose, its [`Clearance::clearance_m`] unmeasured (NaN; [`measure_clearance`] measures it).
pub fn check_about_with(
    scene: &Scene,
    gripper: &Gripper,
    c: &Candidate,
    opts: &CollideOptions,
    ball_centre: Option<Point3<f64>>,
    samples: &mut Samples,
) -> Option<Clearance> {
    match ball_centre {
        Some(o) => check_yaws(
            scene,
            gripper,
            c,
            opts,
            Some(o),
            &SPHERE_YAWS_DEG,
            &approach_poses(c, scene.camera(), opts),
            samples,
        ),
        None => check_yaws(
            scene,
            gripper,
            c,
            opts,
            None,
            &[0.0],
            &approach_poses(c, scene.camera(), opts),
            samples,
        ),
    }
}

/// [`check_turned_about`], the prune's points from `samples` (see [`Samples`]): the same pose,
/// its [`Clearance::clearance_m`] unmeasured (NaN; [`measure_clearance`] measures it).
pub fn check_turned_about_with(
    scene: &Scene,
    gripper: &Gripper,
    c: &Candidate,
    opts: &CollideOptions,
    ball_centre: Point3<f64>,
    samples: &mut Samples,
) -> Option<Clearance> {
    check_yaws(
        scene,
        gripper,
        c,
        opts,
        Some(ball_centre),
        &SPHERE_YAWS_DEG[1..],
        &approach_poses(c, scene.camera(), opts),
        samples,
    )
}

/// The poses tried for a candidate whose preferred approach is not the one closest to the view
/// (the gravity family, [`super::candidate::gravity_candidates`]): its approach turned about its
/// closing axis, unturned first, then by ±`step`, ±2 `step`, … ([`approach_angles`]: within
/// [`CollideOptions::max_tilt_deg`] of the view), that is least turned from the preferred approach
/// first; never rolled.
pub fn poses_about_approach(c: &Candidate, opts: &CollideOptions) -> Vec<(f64, f64)> {
    approach_angles(c, opts)
        .into_iter()
        .map(|t| (0.0, t))
        .collect()
}

/// [`check`] over [`poses_about_approach`] (the first free one), the prune's points from
/// `samples` (see [`Samples`]), its [`Clearance::clearance_m`] unmeasured (NaN;
/// [`measure_clearance`] measures it).
pub fn check_about_approach_with(
    scene: &Scene,
    gripper: &Gripper,
    c: &Candidate,
    opts: &CollideOptions,
    samples: &mut Samples,
) -> Option<Clearance> {
    check_yaws(
        scene,
        gripper,
        c,
        opts,
        None,
        &[0.0],
        &poses_about_approach(c, opts),
        samples,
    )
}

/// The first free pose over `yaws` (each over every `(roll, turn)` of `poses`).
#[allow(clippy::too_many_arguments)]
fn check_yaws(
    scene: &Scene,
    gripper: &Gripper,
    c: &Candidate,
    opts: &CollideOptions,
    ball_centre: Option<Point3<f64>>,
    yaws: &[f64],
    poses: &[(f64, f64)],
    samples: &mut Samples,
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
    // pull the hand back by `max_raise`; elsewhere only the noise margin. The points are
    // reordered as it goes: the one found behind the surface moves to the front, as the next
    // pose (a small turn or roll away) most often has that same point behind it. Any order
    // gives the same answer.
    let mut samples: Vec<Point3<f64>> = samples.of(gripper, opening).to_vec();
    // Whether the raise's sweep starts with the test of its first `t_min` of travel (its
    // fraction `t_min − TOI_STEP_M / a_m` strictly inside (0, 1), with room for rounding).
    let early_sweep = max_raise > margin && a_m > 0.0 && {
        let e = f64::from(t_min) - TOI_STEP_M / a_m;
        e > 1e-6 && e < 1.0 - 1e-6
    };
    let z_margin = FIELD_MARGIN_M;
    // The prune's points turned with the hand, once per pose for its three tests.
    let mut rotated: Vec<Point3<f64>> = Vec::with_capacity(samples.len());
    let hidden = scene.hidden_faces();
    // The shape and obstacle of the last early contact, tried first at the next pose.
    let mut hint = ContactHint::default();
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
            // Rotated as the grasp pose's test goes: when it passes, it has turned every point
            // (the search ran to the end), and the other two take them from `rotated`.
            rotated.clear();
            let t = hand.translation.vector;
            let at_grasp = scene.first_behind_surface(
                samples.iter().map(|p| {
                    let r = hand.rotation.transform_point(p);
                    rotated.push(r);
                    r
                }),
                &t,
                max_raise + z_margin,
            );
            if let Some(i) = at_grasp {
                samples[..=i].rotate_right(1);
                return None;
            }
            if a_m > 0.0 {
                for f in [1.0, 0.5] {
                    let t = back(f).translation.vector;
                    if let Some(i) =
                        scene.first_behind_surface(rotated.iter().copied(), &t, z_margin)
                    {
                        samples[..=i].rotate_right(1);
                        return None;
                    }
                }
            }
            // Points of the open hand inside a container box or a piece of the target's hidden
            // side on the stretch of the approach where a contact cannot be raised out of
            // (before `t_min`, less two bisection steps; anywhere without a raise): the sweep
            // below would reject the pose too.
            let f_max = if max_raise > margin && a_m > 0.0 {
                f64::from(t_min) - 2.0 * TOI_STEP_M / a_m
            } else {
                1.0
            };
            if f_max >= 0.0 {
                let z = hand.rotation * Vector3::z();
                let start = hand.translation.vector - z * a_m;
                let travel = z * (a_m * f_max);
                // The point found goes first, as for the height field.
                if let Some(i) = scene
                    .first_point_entering_box(&rotated, &start, &travel)
                    .or_else(|| first_point_entering_convex(&hidden, &rotated, &start, &travel))
                {
                    samples[..=i].rotate_right(1);
                    return None;
                }
            }
            // The open hand at the pre-grasp pose, a static intersection. A contact there is a
            // first impact at t = 0, which no raise frees, so the sweep below would reject the
            // pose too. With a raise, the sweep's first test (its first `t_min` of travel, the
            // pre-grasp pose included; see `Scene::first_impact_unless_before`) finds that
            // contact itself, and this test would repeat it on every pose that passes.
            if a_m > 0.0 && !early_sweep {
                let z = hand.rotation * Vector3::z();
                let mut pre = hand;
                pre.translation.vector -= z * a_m;
                if scene.gripper_collides(gripper, &pre, opening, 0.0) {
                    return None;
                }
            }
            let raise = if max_raise > margin {
                // A contact before `t_min` rejects the pose whichever it is: the first found.
                match scene
                    .first_impact_unless_before(gripper, &hand, opening, a_m, t_min, &mut hint)
                {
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
                // Measured by `measure_clearance` for the poses a caller keeps.
                clearance_m: f64::NAN,
            })
        })
}
