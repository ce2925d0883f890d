//! The `exhaustive` reference: not a planner, a search over hand poses on the object's true
//! geometry, to tell how many objects a bin physically allows.
//!
//! Poses: TCP points along the object (a solid of revolution: at 10, 20, 35, 50, 65, 80 and 90 %
//! of its axis; anything else: the same fractions along the longest side of its parts' local
//! box, through the box's centre; a ball: those, and also about its centre), approaches over the upper hemisphere (straight down
//! and tilted 20°, 40°, 60°, 70° at eight azimuths), six rolls of the closing axis about the
//! approach (every 30°), three TCP depths (at the point, and 8 mm and 20 mm back along the
//! approach, so that the fingertips clear a floor and the palm a standing object's top; about a
//! ball's centre: its centre on the pads' faces, the TCP at most 6 mm from it along the approach
//! and across the pads, so that the pads close on its equator) and two
//! pre-shapes (the true width along the closing line plus 10 mm, and plus 25 mm, within the
//! maximum opening). The TCP is moved to the middle of the two points where the closing line
//! enters the true shape, whose distance is the width.
//!
//! Pruning: the width within the gripper's range, then the open hand at the grasp and at the
//! pre-grasp pose must touch nothing (target, neighbours, box: the hold test's own pre-check,
//! done here without stepping anything). Order: the most promising first — TCP near the centre
//! of mass, approach near vertical, narrow width
//! (`|tcp − com| / max(L/2, 2 cm) + 0.5 tilt/70° + 0.3 width/max`) — skipping a pose within 15 mm and 25° (approach and closing axis) of
//! one already tried. Up to `budget` hold trials, stopping at the first hold.

use std::time::Instant;

use nalgebra::{
    Isometry3, Matrix3, Point3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3,
};
use parry3d::bounding_volume::{Aabb, BoundingVolume};
use parry3d::query::Ray;
use parry3d::shape::SharedShape;

use super::EvalOptions;
use super::frame::{FrameSim, hold_trial};
use super::report::GraspResult;
use crate::container::ContainerBox;
use crate::gripper::Gripper;
use crate::io::truth::ObjectTruth;
use crate::math::{point_to_glam, pose_to_glam, to_glam};
use crate::sim::{GraspPose, Object};

/// Fractions along the object where TCPs are placed.
const ALONG: [f64; 7] = [0.1, 0.2, 0.35, 0.5, 0.65, 0.8, 0.9];
/// Tilts of the approach from straight down, degrees.
const TILTS: [f64; 5] = [0.0, 20.0, 40.0, 60.0, 70.0];
/// Azimuths per tilted ring.
const AZIMUTHS: usize = 8;
/// Rolls of the closing axis over 180°.
const ROLLS: usize = 6;
/// TCP pulled back along the approach, metres.
const RAISES: [f64; 3] = [0.0, 0.008, 0.02];
/// A ball's TCP offsets from its centre along the approach and across the pads, metres.
const BALL_OFFSETS: [f64; 3] = [-0.006, 0.0, 0.006];
/// Pre-shape margins over the true width, metres.
const MARGINS: [f64; 2] = [0.010, 0.025];

/// What the search did.
pub(super) struct Search {
    /// The hold trials (or, without `--validate`, the poses that would be tried), in order.
    pub trials: Vec<GraspResult>,
    /// Sampling and pruning time, ms.
    pub plan_ms: f64,
    /// A trial that could not run.
    pub error: Option<String>,
}

struct Pose {
    hand: Isometry3<f64>,
    opening: f64,
    width: f64,
    promise: f64,
    approach: Vector3<f64>,
    closing: Vector3<f64>,
}

/// The bin a search runs in: gravity (camera frame), the box, and every object by truth index
/// (the searched one among them). Borrowed, so that `girth clear` can search its own bodies.
#[derive(Clone, Copy)]
pub struct Bin<'a> {
    /// Gravity in the camera frame, m/s².
    pub gravity: Vector3<f64>,
    /// The box's walls and floor.
    pub container: &'a [ContainerBox],
    /// Every object, by truth index.
    pub objects: &'a [Object],
}

/// A pose of the search that passed the pre-check (the open hand touches nothing at the grasp
/// and at the pre-grasp pose), in the order the search tries them.
#[derive(Debug, Clone)]
pub struct Candidate {
    /// The hand pose and pre-shape.
    pub pose: GraspPose,
    /// The true width along the closing line, metres.
    pub width_m: f64,
    /// The search's order key (lower first; see the module docs).
    pub promise: f64,
}

/// The first `budget` distinct poses on truth object `k` (`o`) of `bin` that pass the hold
/// test's pre-check (`pregrasp_m` back along the approach), in the order the search tries them:
/// the poses `girth eval --ranker exhaustive` would simulate, had none of them held.
pub fn candidates(
    o: &ObjectTruth,
    k: usize,
    bin: Bin<'_>,
    gripper: &Gripper,
    budget: usize,
    pregrasp_m: f64,
) -> Vec<Candidate> {
    let (poses, obstacles) = sampled(o, k, bin, gripper);
    pruned(&poses, &obstacles, gripper, budget, pregrasp_m)
        .map(|p| Candidate {
            pose: GraspPose {
                hand_cam: p.hand,
                opening_m: p.opening,
            },
            width_m: p.width,
            promise: p.promise,
        })
        .collect()
}

/// The poses in `poses` order that pass the pre-check, skipping one similar to a pose already
/// yielded, at most `budget` (lazily: a caller that stops early pre-checks no further).
fn pruned<'p>(
    poses: &'p [Pose],
    obstacles: &'p [Obstacle],
    gripper: &'p Gripper,
    budget: usize,
    pregrasp_m: f64,
) -> impl Iterator<Item = &'p Pose> + 'p {
    let cos25 = 25f64.to_radians().cos();
    let mut tried: Vec<&'p Pose> = Vec::new();
    let mut rest = poses.iter();
    std::iter::from_fn(move || {
        if tried.len() >= budget {
            return None;
        }
        for p in rest.by_ref() {
            let similar = tried.iter().any(|q| {
                (q.hand.translation.vector - p.hand.translation.vector).norm() < 0.015
                    && q.approach.dot(&p.approach) > cos25
                    && q.closing.dot(&p.closing).abs() > cos25
            });
            if similar || touches(gripper, p, pregrasp_m, obstacles) {
                continue;
            }
            tried.push(p);
            return Some(p);
        }
        None
    })
}

/// Searches truth object `k` (`o`) of the frame for a hold.
pub(super) fn search(
    o: &ObjectTruth,
    k: usize,
    sim: &FrameSim,
    gripper: &Gripper,
    opts: &EvalOptions,
) -> Search {
    let t0 = Instant::now();
    let bin = Bin {
        gravity: sim.gravity,
        container: &sim.container,
        objects: &sim.objects,
    };
    let (poses, obstacles) = sampled(o, k, bin, gripper);
    let mut trials = Vec::new();
    let mut error = None;
    let mut trial_ms = 0.0;
    for (n, p) in pruned(
        &poses,
        &obstacles,
        gripper,
        opts.budget,
        opts.hold.pregrasp_m,
    )
    .enumerate()
    {
        let t = p.hand.translation.vector;
        let mut g = GraspResult {
            rank: n + 1,
            score: Some(p.promise),
            width_m: p.width,
            tcp_m: [t.x, t.y, t.z],
            approach: [p.approach.x, p.approach.y, p.approach.z],
            hold: None,
            hold_detail: None,
            trial_ms: None,
            verify: None,
            quat_xyzw: Some({
                let q = p.hand.rotation.coords;
                [q.x, q.y, q.z, q.w]
            }),
            opening_m: Some(p.opening),
        };
        if opts.validate {
            let t1 = Instant::now();
            let res = hold_trial(
                &GraspPose {
                    hand_cam: p.hand,
                    opening_m: p.opening,
                },
                gripper,
                sim,
                k,
                opts,
            );
            let dt = t1.elapsed().as_secs_f64() * 1e3;
            trial_ms += dt;
            g.trial_ms = Some(dt);
            match res {
                Ok(h) => {
                    g.hold = Some(h.stage.name().to_string());
                    g.hold_detail = Some(h.detail);
                }
                Err(e) => {
                    g.hold = Some(format!("error: {e}"));
                    error.get_or_insert_with(|| format!("hold trial: {e}"));
                }
            }
        }
        let held = g.hold.as_deref() == Some("ok");
        trials.push(g);
        if held {
            break;
        }
    }
    Search {
        trials,
        plan_ms: t0.elapsed().as_secs_f64() * 1e3 - trial_ms,
        error,
    }
}

/// Every pose of the search on object `k` of `bin`, most promising first, and the obstacles of
/// its pre-check.
fn sampled(
    o: &ObjectTruth,
    k: usize,
    bin: Bin<'_>,
    gripper: &Gripper,
) -> (Vec<Pose>, Vec<Obstacle>) {
    let obj = &bin.objects[k];
    let shape = obj.shape();
    let pose = obj.pose_cam;
    let gpose = pose_to_glam(&pose);
    let up = Unit::new_normalize(-bin.gravity);
    let com = obj.com_cam();
    // Points along the object, local frame, and its length.
    let (along, length): (Vec<Point3<f64>>, f64) = match o.length_m {
        Some(l) if o.diameter_profile.is_some() => (
            ALONG.iter().map(|f| Point3::new(0.0, 0.0, f * l)).collect(),
            l,
        ),
        _ => {
            let a = shape.compute_local_aabb();
            let (lo, hi) = (
                Vector3::new(a.mins.x, a.mins.y, a.mins.z).cast::<f64>(),
                Vector3::new(a.maxs.x, a.maxs.y, a.maxs.z).cast::<f64>(),
            );
            let ext = hi - lo;
            let axis = ext.imax();
            let centre = (lo + hi) / 2.0;
            let pts = ALONG
                .iter()
                .map(|f| {
                    let mut p = centre;
                    p[axis] = lo[axis] + f * ext[axis];
                    Point3::from(p)
                })
                .collect();
            (pts, ext[axis])
        }
    };
    let half = (length / 2.0).max(0.02);
    // Where the TCPs go: the points along the object, each with the raises back along the
    // approach and no offset across the pads. A ball also gets its centre on the pads' faces,
    // the TCP up to 6 mm from it across and along the pads (their half size is 8.75 mm on the
    // Franka): its equator between the pads' centres. Both, because each holds balls the other
    // misses (README, `girth eval`): the centre holds at the pads' centres, the chords beside
    // it (pads' edges on a light ball's flank) let the palm clear the neighbours.
    let ball = o.kind == "ball";
    let mut places: Vec<(Point3<f64>, &[f64], &[f64])> = Vec::new();
    if ball {
        places.push((obj.com_local_m, &BALL_OFFSETS, &BALL_OFFSETS));
    }
    places.extend(along.iter().map(|p| (*p, &RAISES[..], &[0.0][..])));
    // Two unit vectors perpendicular to up.
    let e1 = Unit::new_normalize(up.cross(&if up.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    }));
    let e2 = Unit::new_normalize(up.cross(&e1));
    let mut approaches = Vec::new();
    for &t in &TILTS {
        let n = if t == 0.0 { 1 } else { AZIMUTHS };
        for a in 0..n {
            let (t, az) = (t.to_radians(), a as f64 * std::f64::consts::TAU / n as f64);
            let horiz = e1.into_inner() * az.cos() + e2.into_inner() * az.sin();
            approaches.push((
                t,
                Unit::new_normalize(-up.into_inner() * t.cos() + horiz * t.sin()),
            ));
        }
    }
    let mut poses = Vec::new();
    for &(p, raises, laterals) in &places {
        let p_cam = pose * p;
        for (tilt, z) in &approaches {
            let f1 = Unit::new_normalize(z.cross(&if z.x.abs() < 0.9 {
                Vector3::x()
            } else {
                Vector3::y()
            }));
            let f2 = z.cross(&f1);
            for r in 0..ROLLS {
                let roll = r as f64 * std::f64::consts::PI / ROLLS as f64;
                let y = Unit::new_normalize(f1.into_inner() * roll.cos() + f2 * roll.sin());
                let x_dir = y.cross(z);
                for (&raise, &lateral) in raises
                    .iter()
                    .flat_map(|r| laterals.iter().map(move |l| (r, l)))
                {
                    let c = p_cam - z.into_inner() * raise + x_dir * lateral;
                    let Some((mid, width)) = chord(&shape, &gpose, &c, &y) else {
                        continue;
                    };
                    if width < gripper.min_width_m {
                        continue;
                    }
                    for &m in &MARGINS {
                        let opening = width + m;
                        if opening > gripper.max_width_m {
                            continue;
                        }
                        let x = y.cross(z);
                        let rot = UnitQuaternion::from_rotation_matrix(
                            &Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
                                x,
                                y.into_inner(),
                                z.into_inner(),
                            ])),
                        );
                        let hand = Isometry3::from_parts(Translation3::from(mid.coords), rot);
                        let promise = (mid - com).norm() / half
                            + 0.5 * tilt.to_degrees() / 70.0
                            + 0.3 * width / gripper.max_width_m;
                        poses.push(Pose {
                            hand,
                            opening,
                            width,
                            promise,
                            approach: z.into_inner(),
                            closing: y.into_inner(),
                        });
                    }
                }
            }
        }
    }
    // Stable: ties keep the generation order.
    poses.sort_by(|a, b| a.promise.total_cmp(&b.promise));
    let obstacles = obstacles(bin, k, &shape, &pose);
    (poses, obstacles)
}

/// Where the line through `c` along `y` enters the shape from both sides: the midpoint of the
/// two entry points and their distance.
fn chord(
    shape: &SharedShape,
    pose: &parry3d::math::Pose,
    c: &Point3<f64>,
    y: &Unit<Vector3<f64>>,
) -> Option<(Point3<f64>, f64)> {
    let r = 0.5;
    let from = |s: f64| {
        let o = c + y.into_inner() * (s * r);
        let ray = Ray::new(point_to_glam(&o), to_glam(&(-y.into_inner() * s)));
        shape
            .cast_ray(pose, &ray, (2.0 * r) as f32, true)
            .map(|t| o - y.into_inner() * (s * f64::from(t)))
    };
    let (a, b) = (from(1.0)?, from(-1.0)?);
    let w = (a - b).norm();
    (w > 0.0 && (a - b).dot(y) > 0.0).then(|| (Point3::from((a.coords + b.coords) / 2.0), w))
}

/// An obstacle of the pre-check: its pose, its shape and its world bounding box (loosened).
type Obstacle = (Isometry3<f64>, SharedShape, Aabb);

/// Bounding boxes are loosened by this much before the cull, metres: parry computes them in
/// f32 (rounding far below a micrometre here), so a box test that fails proves the exact test
/// would.
const CULL_MARGIN_M: f32 = 1e-3;

fn with_box(pose: Isometry3<f64>, shape: SharedShape) -> Obstacle {
    let b = shape
        .compute_aabb(&pose_to_glam(&pose))
        .loosened(CULL_MARGIN_M);
    (pose, shape, b)
}

fn obstacles(sim: Bin<'_>, k: usize, shape: &SharedShape, pose: &Isometry3<f64>) -> Vec<Obstacle> {
    let mut v = vec![with_box(*pose, shape.clone())];
    for (i, o) in sim.objects.iter().enumerate() {
        if i != k {
            v.push(with_box(o.pose_cam, o.shape()));
        }
    }
    for b in sim.container {
        let h = b.half_extents_m;
        v.push(with_box(
            b.pose,
            SharedShape::cuboid(h[0] as f32, h[1] as f32, h[2] as f32),
        ));
    }
    v
}

/// The open hand touches an obstacle at the grasp or at the pre-grasp pose (the exact test,
/// asked only where the bounding boxes meet).
fn touches(gripper: &Gripper, p: &Pose, pregrasp_m: f64, obstacles: &[Obstacle]) -> bool {
    let shapes = gripper.shapes_at(p.opening);
    let back = Isometry3::from_parts(
        Translation3::from(-p.approach * pregrasp_m),
        UnitQuaternion::identity(),
    ) * p.hand;
    [p.hand, back].iter().any(|h| {
        shapes.iter().any(|(sp, s)| {
            let hp = h * sp;
            let hb = s.compute_aabb(&pose_to_glam(&hp)).loosened(CULL_MARGIN_M);
            obstacles.iter().any(|(op, o, ob)| {
                hb.intersects(ob) && crate::collide::exact::intersects(s, &hp, o, op)
            })
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::truth::{DiameterProfile, PoseJson};
    use crate::sim::Object;

    /// A ball's grasps close on its equator: a lone 60 mm ball (its truth as the generator writes
    /// one: a solid of revolution along local `z` with `length_m` its diameter) 0.5 m below a
    /// camera that looks straight down; without `--validate` the search lists the poses it would
    /// try, and each has the ball's centre on its closing plane (within the chord's ray-cast
    /// rounding, 0.1 mm) and within 6 mm of its TCP across and along the pads, inside the pads'
    /// faces; sampling 10–90 % of the ball's length put poses up to 24 mm off it.
    #[test]
    fn a_balls_poses_all_close_through_its_centre() {
        let d = 0.06;
        let n = 33;
        // The truth's profile: rings at equal latitudes, as the generator writes a ball's.
        let s_m: Vec<f64> = (0..n)
            .map(|k| d / 2.0 * (1.0 - (std::f64::consts::PI * k as f64 / (n - 1) as f64).cos()))
            .collect();
        let diameter_m: Vec<f64> = s_m
            .iter()
            .map(|s| 2.0 * (s * (d - s)).max(0.0).sqrt())
            .collect();
        // Local +z along the camera's x, the ball's centre 0.5 m below the camera.
        let rot = UnitQuaternion::rotation_between(&Vector3::z(), &Vector3::x()).unwrap();
        let pose = Isometry3::from_parts(Translation3::new(-d / 2.0, 0.0, 0.5), rot);
        // The collider a true sphere (parry's ball), centred on the profile's middle.
        let ball = Object::new(
            vec![(
                Isometry3::translation(0.0, 0.0, d / 2.0),
                SharedShape::ball((d / 2.0) as f32),
            )],
            pose,
            0.05,
            Point3::new(0.0, 0.0, d / 2.0),
            "ball",
        )
        .unwrap();
        let centre = pose * Point3::new(0.0, 0.0, d / 2.0);
        let q = pose.rotation.coords;
        let truth = ObjectTruth {
            id: 1,
            kind: "ball".into(),
            label: "ball_1".into(),
            params: Default::default(),
            mass_kg: 0.05,
            com_world_m: [0.0; 3],
            pose_world: PoseJson {
                t_m: [0.0; 3],
                quat_xyzw: [0.0, 0.0, 0.0, 1.0],
            },
            pose_cam: PoseJson {
                t_m: pose.translation.vector.into(),
                quat_xyzw: [q.x, q.y, q.z, q.w],
            },
            mesh: String::new(),
            collision_parts: None,
            visible_fraction: 1.0,
            length_m: Some(d),
            diameter_profile: Some(DiameterProfile { s_m, diameter_m }),
            axis_cam: None,
        };
        let sim = FrameSim {
            gravity: Vector3::z(),
            container: Vec::new(),
            objects: vec![ball],
        };
        let gripper = Gripper::parallel_boxes("t", 0.08, 0.05, 0.02, 0.01, 0.02, 0.02, 70.0);
        let opts = EvalOptions {
            budget: 50,
            ..Default::default()
        };
        let s = search(&truth, 0, &sim, &gripper, &opts);
        assert!(s.trials.len() > 10, "{} poses", s.trials.len());
        for t in &s.trials {
            let [x, y, z, w] = t.quat_xyzw.unwrap();
            let rot = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
            let closing = rot * Vector3::y();
            let tcp = Point3::from(Vector3::from(t.tcp_m));
            let off = (tcp - centre) - closing * (tcp - centre).dot(&closing);
            let approach = rot * Vector3::z();
            let across = rot * Vector3::x();
            assert!(off.dot(&approach).abs() < 6e-3 + 1e-4, "{off:?}");
            assert!(off.dot(&across).abs() < 6e-3 + 1e-4, "{off:?}");
            assert!(
                off.norm() < (2f64).sqrt() * 6e-3 + 1e-4,
                "closing line {:.2} mm off the centre",
                off.norm() * 1e3
            );
            // The chord is the width of the ball's section 0–8.5 mm off its centre:
            // 2 √(r² − h²) ≥ 57.5 mm; the pads' faces then meet the equator, 60 mm apart.
            let h = off.norm();
            let w = 2.0 * ((d / 2.0).powi(2) - h * h).sqrt();
            assert!(
                (t.width_m - w).abs() < 1e-6,
                "width {} for {}",
                t.width_m,
                w
            );
        }
    }
}
