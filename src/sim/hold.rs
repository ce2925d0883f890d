//! The hold trial itself: the pre-check and approach with parry, then close, lift, tug and shake
//! in rapier (see the [module docs](super) for the protocol and the setup).

use std::time::Instant;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d::query::{ShapeCastOptions, cast_shapes};
use rapier3d::geometry::NEW_CONTACT_BIT;
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};

use super::environment::{Environment, Obstacle};
use super::hand::{BodyShape, HandModel};
use super::object::Object;
use super::params::{
    Clutter, DEFAULT_FINGER_SPEED_M_S, DEFAULT_GRIP_FORCE_N, DEFAULT_HAND_MASS_KG, HoldParams,
};
use super::{Gripper, SimError};
use crate::collide::exact;
use crate::math::{pose_from_glam, pose_to_glam, to_glam};

/// A grasp as the simulation takes it: where the hand is and how far it is opened.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspPose {
    /// The hand frame of the [`Gripper`] in the camera frame (camera ← hand): origin at the TCP
    /// between the pads, `+z` the approach, `+y` the closing axis.
    pub hand_cam: Isometry3<f64>,
    /// The opening between the pads' inner faces the hand is pre-shaped to, metres.
    pub opening_m: f64,
}

/// Where a trial ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// The open hand touches something at the grasp or the pre-grasp pose.
    Collision,
    /// The open hand touches something on its way from the pre-grasp to the grasp pose.
    Approach,
    /// After closing, not both pads touch the object, or the fingers closed beyond the least
    /// opening for a hold.
    NoContact,
    /// The object was lost during the lift or the hold after it.
    DroppedLift,
    /// The object was lost during the tugs.
    DroppedTug,
    /// The object was lost during the shakes.
    DroppedShake,
    /// Held to the end.
    Ok,
}

impl Stage {
    /// The name used in JSON (`"dropped_lift"`, …).
    pub fn name(self) -> &'static str {
        match self {
            Stage::Collision => "collision",
            Stage::Approach => "approach",
            Stage::NoContact => "no_contact",
            Stage::DroppedLift => "dropped_lift",
            Stage::DroppedTug => "dropped_tug",
            Stage::DroppedShake => "dropped_shake",
            Stage::Ok => "ok",
        }
    }
}

/// The verdict of one trial and what was measured on the way.
///
/// Every field but [`HoldResult::wall_ms`] is a function of the inputs alone (bit for bit, in
/// one build); `wall_ms` is the wall-clock time and differs between runs, so `PartialEq` leaves it
/// out: two results are equal when their verdicts and measurements are.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct HoldResult {
    /// Held to the end: [`Stage::Ok`].
    pub success: bool,
    /// Where the trial ended.
    pub stage: Stage,
    /// Why it ended there, in words (what touched, how far it slipped, when).
    pub detail: String,
    /// Largest displacement of the object's centre of mass relative to the hand since the end
    /// of closing, metres (0 when the trial ended before).
    pub slip_m: f64,
    /// Largest rotation of the object relative to the hand since the end of closing, radians.
    pub rotation_rad: f64,
    /// Displacement of the object's centre of mass while the fingers closed, metres.
    pub object_motion_close_m: f64,
    /// Deepest interpenetration of any two bodies over the trial, metres (exact, parry).
    pub penetration_max_m: f64,
    /// Normal force of each pad on the object at the end, newtons (`[+y finger, −y finger]`).
    pub grip_force_n: [f64; 2],
    /// Opening between the pads at the end, metres.
    pub opening_m: f64,
    /// Time simulated (stepped), seconds.
    pub sim_time_s: f64,
    /// Wall-clock time of the trial, milliseconds (the only field that varies between runs).
    pub wall_ms: f64,
    /// What had to be assumed (default force or speed, hull objects, linkage approximation).
    pub warnings: Vec<String>,
}

impl PartialEq for HoldResult {
    /// Equal verdicts and measurements, bit for bit; [`HoldResult::wall_ms`] is left out.
    fn eq(&self, o: &Self) -> bool {
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits();
        self.success == o.success
            && self.stage == o.stage
            && self.detail == o.detail
            && same(self.slip_m, o.slip_m)
            && same(self.rotation_rad, o.rotation_rad)
            && same(self.object_motion_close_m, o.object_motion_close_m)
            && same(self.penetration_max_m, o.penetration_max_m)
            && same(self.grip_force_n[0], o.grip_force_n[0])
            && same(self.grip_force_n[1], o.grip_force_n[1])
            && same(self.opening_m, o.opening_m)
            && same(self.sim_time_s, o.sim_time_s)
            && self.warnings == o.warnings
    }
}

/// The bodies' poses at one instant of a trial, camera frame (for drawing a replay).
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Simulated time, seconds.
    pub t_s: f64,
    /// The protocol step (`"close"`, `"lift"`, `"hold"`, `"tug"`, `"shake"`).
    pub phase: &'static str,
    /// The hand frame (camera ← hand).
    pub hand_cam: Isometry3<f64>,
    /// The two finger bodies (camera ← finger body; shapes as in [`HandShapes`]).
    pub fingers_cam: [Isometry3<f64>; 2],
    /// The object's local frame (camera ← object).
    pub object_cam: Isometry3<f64>,
    /// The other objects, in [`Environment::others`] order.
    pub others_cam: Vec<Isometry3<f64>>,
    /// Every touching pair the solver saw in the last step (what presses on what, and where).
    pub contacts: Vec<ContactRecord>,
}

/// One touching pair of a [`Snapshot`]: the solver's contacts between two colliders in a step.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactRecord {
    /// The first collider (`object`, `finger 0 (left_finger)`, `palm`, `neighbour 2`, `fixed 0
    /// (container box 0)`, …).
    pub a: String,
    /// The second collider.
    pub b: String,
    /// Total normal force over the pair's solver contacts, newtons.
    pub force_n: f64,
    /// Each solver contact: point on `a` (camera frame), separation (metres, negative when
    /// penetrating), normal force (newtons), unit normal from `a` towards `b` (camera frame).
    pub points: Vec<(Point3<f64>, f64, f64, Vector3<f64>)>,
}

/// The hand's shapes as a replay draws them: palm shapes in the hand frame, each finger's in its
/// body frame ([`Snapshot::fingers_cam`]).
#[derive(Clone)]
pub struct HandShapes {
    /// Palm (and linkage) shapes, hand frame.
    pub palm: Vec<(Isometry3<f64>, parry3d::shape::SharedShape)>,
    /// Finger shapes, each finger's body frame.
    pub fingers: [Vec<(Isometry3<f64>, parry3d::shape::SharedShape)>; 2],
}

/// Runs the hold trial of `grasp` with `gripper` on `object` in `env` (see the
/// [module docs](super)). Deterministic: the same inputs give the same result, bit for bit,
/// apart from [`HoldResult::wall_ms`].
pub fn hold(
    grasp: &GraspPose,
    gripper: &Gripper,
    object: &Object,
    env: &Environment,
    params: &HoldParams,
) -> Result<HoldResult, SimError> {
    run(grasp, gripper, object, env, params, None)
}

/// [`hold`], also returning the bodies' poses about every `every_s` of simulated time (and at
/// the start and end of every step of the protocol), and the hand's shapes to draw them with.
pub fn replay(
    grasp: &GraspPose,
    gripper: &Gripper,
    object: &Object,
    env: &Environment,
    params: &HoldParams,
    every_s: f64,
) -> Result<(HoldResult, Vec<Snapshot>, HandShapes), SimError> {
    if !(every_s.is_finite() && every_s > 0.0) {
        return Err(SimError::BadParam {
            field: "every_s",
            value: every_s,
            why: "must be finite and > 0",
        });
    }
    let mut rec = Recorder {
        every_s,
        next_s: 0.0,
        frames: Vec::new(),
    };
    let r = run(grasp, gripper, object, env, params, Some(&mut rec))?;
    let hand = HandModel::new(gripper, grasp.opening_m);
    // A trial refused before anything moves (the pre-check or the approach) records nothing:
    // show the open hand where it was checked, at the pre-grasp pose and at the grasp pose.
    if rec.frames.is_empty() && matches!(r.stage, Stage::Collision | Stage::Approach) {
        let z = grasp.hand_cam.rotation * Vector3::z();
        let pre = Isometry3::from_parts(
            Translation3::from(grasp.hand_cam.translation.vector - z * params.pregrasp_m),
            grasp.hand_cam.rotation,
        );
        let approach_s = params.pregrasp_m / params.approach_speed_m_s;
        for (t_s, phase, hand_cam) in [
            (0.0, "pre-grasp", pre),
            (approach_s, "grasp", grasp.hand_cam),
        ] {
            rec.frames.push(Snapshot {
                t_s,
                phase,
                hand_cam,
                fingers_cam: [0, 1]
                    .map(|i| hand_cam * Isometry3::from(Translation3::from(hand.fingers[i].home))),
                object_cam: object.pose_cam,
                others_cam: env.others.iter().map(|o| o.pose_cam).collect(),
                contacts: Vec::new(),
            });
        }
    }
    let pick = |v: &[BodyShape]| v.iter().map(|s| (s.pose, s.shape.clone())).collect();
    let shapes = HandShapes {
        palm: pick(&hand.palm),
        fingers: [pick(&hand.fingers[0].shapes), pick(&hand.fingers[1].shapes)],
    };
    Ok((r, rec.frames, shapes))
}

struct Recorder {
    every_s: f64,
    next_s: f64,
    frames: Vec<Snapshot>,
}

fn finite_iso(iso: &Isometry3<f64>) -> bool {
    iso.translation.vector.iter().all(|v| v.is_finite())
        && iso.rotation.coords.iter().all(|v| v.is_finite())
}

/// Checks the inputs that the trial cannot take.
fn validate(
    grasp: &GraspPose,
    gripper: &Gripper,
    object: &Object,
    env: &Environment,
    params: &HoldParams,
) -> Result<(), SimError> {
    params.validate()?;
    object.validate()?;
    env.validate()?;
    if !finite_iso(&grasp.hand_cam) {
        return Err(SimError::BadGrasp {
            why: format!(
                "the hand pose is not finite (t = {:?}, q = {:?})",
                grasp.hand_cam.translation.vector.as_slice(),
                grasp.hand_cam.rotation.coords.as_slice()
            ),
        });
    }
    let (lo, hi) = (gripper.min_width_m, gripper.max_width_m);
    if !(lo.is_finite() && hi.is_finite() && hi > 0.0 && lo <= hi) {
        return Err(SimError::BadGripper {
            why: format!("opening range {lo} – {hi} m is not a finite range"),
        });
    }
    let w = grasp.opening_m;
    // 1 µm of slack for an opening computed as the maximum in floating point.
    if !(w.is_finite() && w > lo && w <= hi + 1e-6) {
        return Err(SimError::BadGrasp {
            why: format!(
                "opening {:.2} mm is outside the gripper's range {:.2} – {:.2} mm ({})",
                w * 1e3,
                lo * 1e3,
                hi * 1e3,
                gripper.name
            ),
        });
    }
    Ok(())
}

fn run(
    grasp: &GraspPose,
    gripper: &Gripper,
    object: &Object,
    env: &Environment,
    params: &HoldParams,
    rec: Option<&mut Recorder>,
) -> Result<HoldResult, SimError> {
    let t0 = Instant::now();
    validate(grasp, gripper, object, env, params)?;
    let mut warnings: Vec<String> = object.warnings.clone();
    warnings.extend(env.warnings.iter().cloned());
    let force_n = match params.grip_force_n {
        Some(f) => f,
        None if gripper.max_force_n.is_finite() && gripper.max_force_n > 0.0 => gripper.max_force_n,
        None => {
            warnings.push(format!(
                "gripper {} gives no grip force (no effort limit); simulated with {DEFAULT_GRIP_FORCE_N} N per pad",
                gripper.name
            ));
            DEFAULT_GRIP_FORCE_N
        }
    };
    let speed = match (params.finger_speed_m_s, gripper.max_finger_speed_m_s) {
        (Some(v), _) => v,
        (None, Some(v)) if v.is_finite() && v > 0.0 => v,
        _ => {
            warnings.push(format!(
                "gripper {} gives no finger speed (no velocity limit); simulated with {DEFAULT_FINGER_SPEED_M_S} m/s per pad",
                gripper.name
            ));
            DEFAULT_FINGER_SPEED_M_S
        }
    };
    let hand = HandModel::new(gripper, grasp.opening_m);
    if hand.path_error_m > 5e-4 {
        warnings.push(format!(
            "the pads of {} do not close in a straight line (a linkage): their path departs from the simulated straight closing motion by up to {:.1} mm over the stroke",
            gripper.name,
            hand.path_error_m * 1e3
        ));
    }
    let mut result = HoldResult {
        success: false,
        stage: Stage::Collision,
        detail: String::new(),
        slip_m: 0.0,
        rotation_rad: 0.0,
        object_motion_close_m: 0.0,
        penetration_max_m: 0.0,
        grip_force_n: [0.0; 2],
        opening_m: grasp.opening_m,
        sim_time_s: 0.0,
        wall_ms: 0.0,
        warnings,
    };

    // 1–2. Pre-check and approach, exactly (the f64 test of `exact`; nothing moves before the hand touches).
    let mut obstacles = env.fixed_obstacles();
    obstacles.push(Obstacle {
        name: format!("the object ({})", object.source),
        pose: object.pose_cam,
        shape: object.shape(),
    });
    for (i, o) in env.others.iter().enumerate() {
        obstacles.push(Obstacle {
            name: format!("neighbour {i} ({})", o.source),
            pose: o.pose_cam,
            shape: o.shape(),
        });
    }
    let shapes = hand.shapes_at(0.0);
    let z = grasp.hand_cam.rotation * Vector3::z();
    let pre = Isometry3::from_parts(
        Translation3::from(grasp.hand_cam.translation.vector - z * params.pregrasp_m),
        grasp.hand_cam.rotation,
    );
    for (pose, what) in [(&grasp.hand_cam, "grasp"), (&pre, "pre-grasp")] {
        if let Some((s, o)) = first_touch(&shapes, pose, &obstacles) {
            result.stage = Stage::Collision;
            result.detail = format!("at the {what} pose the open hand's {s} touches {o}");
            result.wall_ms = t0.elapsed().as_secs_f64() * 1e3;
            return Ok(result);
        }
    }
    if params.pregrasp_m > 0.0
        && let Some((s, o, t)) =
            first_sweep_hit(&shapes, &pre, &(z * params.pregrasp_m), &obstacles)
    {
        result.stage = Stage::Approach;
        result.detail = format!(
            "on the approach the open hand's {s} touches {o} {:.1} mm before the grasp pose",
            (1.0 - t) * params.pregrasp_m * 1e3
        );
        result.wall_ms = t0.elapsed().as_secs_f64() * 1e3;
        return Ok(result);
    }

    // 3–6. Close, lift, tug, shake in rapier.
    let mut sim = World::build(grasp, gripper, &hand, object, env, params, force_n, rec);
    sim.protocol(
        grasp,
        gripper,
        &hand,
        object,
        params,
        force_n,
        speed,
        &mut result,
    );
    result.sim_time_s = sim.t_s;
    result.penetration_max_m = sim.pen_max_m;
    result.wall_ms = t0.elapsed().as_secs_f64() * 1e3;
    Ok(result)
}

/// The first hand shape (by name) that touches an obstacle at `hand`, and the obstacle's name.
fn first_touch(
    shapes: &[BodyShape],
    hand: &Isometry3<f64>,
    obstacles: &[Obstacle],
) -> Option<(String, String)> {
    for s in shapes {
        let p = hand * s.pose;
        for o in obstacles {
            // Exact, in f64 (parry's GJK reports touches millimetres apart: see `exact`).
            if exact::intersects(&s.shape, &p, &o.shape, &o.pose) {
                return Some((s.name.clone(), o.name.clone()));
            }
        }
    }
    None
}

/// The earliest contact of the hand's shapes swept from `start` by `travel` (camera frame):
/// `(shape, obstacle, fraction of the travel)`.
fn first_sweep_hit(
    shapes: &[BodyShape],
    start: &Isometry3<f64>,
    travel: &Vector3<f64>,
    obstacles: &[Obstacle],
) -> Option<(String, String, f64)> {
    let opts = ShapeCastOptions {
        max_time_of_impact: 1.0,
        ..Default::default()
    };
    let v = to_glam(travel);
    let mut best: Option<(String, String, f64)> = None;
    for s in shapes {
        let p = pose_to_glam(&(start * s.pose));
        for o in obstacles {
            let toi = cast_shapes(
                &p,
                v,
                s.shape.as_ref(),
                &pose_to_glam(&o.pose),
                Vector::ZERO,
                o.shape.as_ref(),
                opts,
            )
            .map_or(Some(0.0), |h| h.map(|h| f64::from(h.time_of_impact)))
            .and_then(|t| confirm_sweep_hit(s, start, travel, o, t));
            if let Some(t) = toi
                && best.as_ref().is_none_or(|b| t < b.2)
            {
                best = Some((s.name.clone(), o.name.clone(), t));
            }
        }
    }
    best
}

/// Sample spacing of [`confirm_sweep_hit`], metres.
const SWEEP_CONFIRM_STEP_M: f64 = 5e-4;

/// parry's shape cast shares the GJK that reports touches millimetres apart (see `exact`): a
/// hit at fraction `t` is confirmed by the exact test at the poses from `t` to the end of the
/// travel every 0.5 mm, and the first that touches is the hit (at most 0.5 mm late); none: no hit.
fn confirm_sweep_hit(
    s: &BodyShape,
    start: &Isometry3<f64>,
    travel: &Vector3<f64>,
    o: &Obstacle,
    t: f64,
) -> Option<f64> {
    let t = t.clamp(0.0, 1.0);
    let n = (((1.0 - t) * travel.norm() / SWEEP_CONFIRM_STEP_M).ceil() as usize).max(1);
    (0..=n)
        .map(|i| t + (1.0 - t) * i as f64 / n as f64)
        .find(|&u| {
            let at = Translation3::from(travel * u) * start * s.pose;
            exact::intersects(&s.shape, &at, &o.shape, &o.pose)
        })
}

/// Interaction groups: the hand's bodies do not collide with each other.
const HAND: Group = Group::GROUP_1;
const OBJECT: Group = Group::GROUP_2;
const FIXED: Group = Group::GROUP_3;
const OTHERS: Group = Group::GROUP_4;

fn groups(member: Group) -> InteractionGroups {
    let filter = if member == HAND {
        OBJECT | FIXED | OTHERS
    } else {
        Group::ALL
    };
    InteractionGroups::new(member, filter, InteractionTestMode::And)
}

/// A pose with its translation scaled by `k`.
fn scale_pose(p: &Pose, k: f32) -> Pose {
    Pose::from_parts(p.translation * k, p.rotation)
}

/// A shape scaled by `k` about its local origin.
fn scale_shape(s: &SharedShape, k: f32) -> SharedShape {
    if k == 1.0 {
        return s.clone();
    }
    if let Some(c) = s.as_cuboid() {
        return SharedShape::cuboid(
            c.half_extents.x * k,
            c.half_extents.y * k,
            c.half_extents.z * k,
        );
    }
    if let Some(b) = s.as_ball() {
        return SharedShape::ball(b.radius * k);
    }
    if let Some(c) = s.as_cylinder() {
        return SharedShape::cylinder(c.half_height * k, c.radius * k);
    }
    if let Some(c) = s.as_capsule() {
        return SharedShape::capsule(c.segment.a * k, c.segment.b * k, c.radius * k);
    }
    if let Some(c) = s.as_convex_polyhedron() {
        return SharedShape::new(
            c.clone()
                .scaled(Vector::splat(k))
                .expect("a positive scale"),
        );
    }
    if let Some(m) = s.as_trimesh() {
        return SharedShape::new(m.clone().scaled(Vector::splat(k)));
    }
    if let Some(c) = s.as_compound() {
        return SharedShape::compound(
            c.shapes()
                .iter()
                .map(|(p, s)| (scale_pose(p, k), scale_shape(s, k)))
                .collect(),
        );
    }
    panic!("no scaling for shape {:?}", s.shape_type())
}

/// Mass properties scaled by `k` in length (the mass unchanged).
fn scale_mass(m: MassProperties, k: f32) -> MassProperties {
    MassProperties::with_principal_inertia_frame(
        m.local_com * k,
        m.mass(),
        m.principal_inertia() * (k * k),
        m.principal_inertia_local_frame,
    )
}

/// The rapier world of one trial.
struct World<'r> {
    w: PhysicsWorld,
    dt: f64,
    /// Rapier length per metre.
    k: f32,
    mocap: RigidBodyHandle,
    hand: RigidBodyHandle,
    fingers: [RigidBodyHandle; 2],
    joints: [MultibodyJointHandle; 2],
    finger_cols: [Vec<ColliderHandle>; 2],
    object: RigidBodyHandle,
    object_col: ColliderHandle,
    others: Vec<RigidBodyHandle>,
    /// Gravity when on, camera frame, m/s².
    gravity: Vector,
    t_s: f64,
    pen_max_m: f64,
    rec: Option<&'r mut Recorder>,
    patch: PadPatch,
    /// Every collider's name, for [`ContactRecord`]s.
    names: Vec<(ColliderHandle, String)>,
}

/// The pads' contact patch ([`HoldParams::pad_patch_radius_m`]), as a rapier contact hook.
///
/// A rigid pad meets a curved object at one point (a ball, a cylinder whose axis is not exactly
/// parallel to the pad) or along a line, and a point resists no turning about the contact
/// normal: the object pivots between the pads under any moment about the closing axis. A real
/// pad is soft and touches over an area. Here each pad–object manifold's touching points (those
/// within [`PATCH_ACTIVE_M`] of the nearest) are replaced by the four corners of their bounding
/// rectangle on the contact plane (along their longest spread and across it), each half side at
/// least ρ = (√2/3) a, clamped into the pad's box, each with the separation of the touching point
/// nearest to it (a flat patch, as a soft pad pressed on the object is). The normal force is
/// shared by the corners; Coulomb friction at each then resists turning about the normal up to
/// μ F √2 ρ = (2/3) μ F a for a point contact, a uniform disc patch's torsional friction, and
/// rolling. A contact already wider than the patch keeps its extent.
struct PadPatch {
    pads: Vec<ColliderHandle>,
    object: ColliderHandle,
    /// ρ, rapier lengths.
    half: f32,
    /// [`PATCH_ACTIVE_M`], rapier lengths.
    active: f32,
}

/// A manifold point farther than this beyond the nearest is not touching (metres): 0.3 mm, three
/// times the penetration of a 70 N pad (0.1 mm, README "Penetration").
const PATCH_ACTIVE_M: f64 = 3e-4;

impl PhysicsHooks for PadPatch {
    fn modify_solver_contacts(&self, ctx: &mut ContactModificationContext) {
        if self.half <= 0.0 {
            return;
        }
        let (pad, pad_is_1) = if ctx.collider2 == self.object && self.pads.contains(&ctx.collider1)
        {
            (ctx.collider1, true)
        } else if ctx.collider1 == self.object && self.pads.contains(&ctx.collider2) {
            (ctx.collider2, false)
        } else {
            return;
        };
        let pad_col = &ctx.colliders[pad];
        let pad_pose = *pad_col.position();
        // Pads are boxes (every bundled gripper's); other finger shapes keep rapier's points.
        let Some(pad_box) = pad_col.shape().as_cuboid().map(|c| c.half_extents) else {
            return;
        };
        let Some(m) = ctx.rigid_mut() else {
            return;
        };
        let n = *m.normal;
        let cs = &mut *m.solver_contacts;
        if cs.is_empty() || n.length_squared() < 0.5 {
            return;
        }
        let anchor = |c: &SolverContact| if pad_is_1 { c.anchor1 } else { c.anchor2 };
        let dmin = cs.iter().map(|c| c.dist).fold(f32::INFINITY, f32::min);
        let act: Vec<SolverContact> = cs
            .iter()
            .filter(|c| c.dist <= dmin + self.active)
            .cloned()
            .collect();
        let tangential = |v: Vector| v - n * v.dot(n);
        let o = anchor(&act[0]);
        // Along the touching points' longest spread, and across it.
        let mut t1 = None;
        let mut far = 0.0;
        for a in &act {
            for b in &act {
                let d = tangential(anchor(b) - anchor(a));
                if d.length() > far.max(1e-6) {
                    far = d.length();
                    t1 = Some(d / far);
                }
            }
        }
        let t1 = t1.unwrap_or_else(|| n.any_orthonormal_vector());
        let t2 = n.cross(t1);
        let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
        for a in &act {
            let d = anchor(a) - o;
            for (i, t) in [t1, t2].into_iter().enumerate() {
                lo[i] = lo[i].min(d.dot(t));
                hi[i] = hi[i].max(d.dot(t));
            }
        }
        let centre = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
        let half = [
            ((hi[0] - lo[0]) / 2.0).max(self.half),
            ((hi[1] - lo[1]) / 2.0).max(self.half),
        ];
        cs.clear();
        for (s1, s2) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            let target = o + t1 * (centre[0] + s1 * half[0]) + t2 * (centre[1] + s2 * half[1]);
            let near = act
                .iter()
                .min_by(|a, b| {
                    let da = tangential(anchor(a) - target).length();
                    let db = tangential(anchor(b) - target).length();
                    da.total_cmp(&db)
                })
                .expect("at least the nearest point");
            let mut c = *near;
            let p = anchor(&c);
            let q = p + tangential(target - p);
            // Keep the point on the pad: clamp it into the pad's box.
            let local = pad_pose.rotation.inverse() * (q - pad_pose.translation);
            let q = pad_pose.rotation * local.clamp(-pad_box, pad_box) + pad_pose.translation;
            let d = tangential(q - p);
            c.anchor1 += d;
            c.anchor2 += d;
            cs.push(c);
        }
    }
}

/// The hand body's mass properties: its mass at the TCP (the body origin, where the mocap's
/// weld holds it), with the inertia of a 0.1 m ball of that mass. Where the hand's mass sits
/// does not matter (the weld drives it along the scripted path), and rapier's weld between a
/// kinematic body and a multibody root whose centre of mass is off the weld's anchor drifts and
/// then blows up (seen here: 7 cm off the TCP, the hand swung ±5 cm within 0.1 s of contact).
fn hand_mass_properties(mass: f64) -> MassProperties {
    let i = (0.4 * mass * 0.05 * 0.05) as f32;
    MassProperties::new(Vector::ZERO, mass as f32, Vector::splat(i))
}

/// The mass properties of `shapes` (body frame) at uniform density scaled to `mass`; a small
/// sphere's when the shapes have no volume.
fn scaled_mass_properties(shapes: &[BodyShape], mass: f64) -> MassProperties {
    let mut acc = MassProperties::default();
    for s in shapes {
        acc += s
            .shape
            .mass_properties(1.0)
            .transform_by(&pose_to_glam(&s.pose));
    }
    let v = f64::from(acc.mass());
    if !(v.is_finite() && v > 0.0) {
        return MassProperties::new(
            Vector::ZERO,
            mass as f32,
            Vector::splat((1e-4 * mass) as f32),
        );
    }
    let mut acc = MassProperties::default();
    for s in shapes {
        acc += s
            .shape
            .mass_properties((mass / v) as f32)
            .transform_by(&pose_to_glam(&s.pose));
    }
    acc
}

/// A fixed neighbour's pose moved off the object along their contact normal by their initial
/// overlap (plus 10 µm), when that overlap is at most `max_overlap_m`
/// ([`HoldParams::settle_overlap_m`]); up to four
/// times, for a compound touching in several places. A settled scene leaves its bodies a few
/// hundredths of a millimetre inside each other. Where the object overlaps two fixed bodies
/// from opposite sides, the solver pushes it out of both at once, for as long as the overlap
/// lasts, since neither body yields: a squeeze of the order of the grip whose friction pins the
/// object in the lift (tested: a cylinder touching two blocks end to end), a load no real
/// neighbour that merely touches carries. A dynamic neighbour yields, so it is left where it is.
fn moved_off(
    pose: &Isometry3<f64>,
    shape: &SharedShape,
    object_pose: &Isometry3<f64>,
    object_shape: &SharedShape,
    max_overlap_m: f64,
) -> Isometry3<f64> {
    let mut pose = *pose;
    if max_overlap_m <= 0.0 {
        return pose;
    }
    let po = pose_to_glam(object_pose);
    for _ in 0..4 {
        let Ok(Some(c)) = parry3d::query::contact(
            &po,
            object_shape.as_ref(),
            &pose_to_glam(&pose),
            shape.as_ref(),
            0.0,
        ) else {
            break;
        };
        let depth = -f64::from(c.dist);
        if depth <= 0.0 || depth > max_overlap_m {
            break;
        }
        let n = Vector3::new(
            f64::from(c.normal1.x),
            f64::from(c.normal1.y),
            f64::from(c.normal1.z),
        );
        pose.translation.vector += n * (depth + 1e-5);
    }
    pose
}

impl<'r> World<'r> {
    #[allow(clippy::too_many_arguments)]
    fn build(
        grasp: &GraspPose,
        gripper: &Gripper,
        hand_model: &HandModel,
        object: &Object,
        env: &Environment,
        p: &HoldParams,
        force_n: f64,
        rec: Option<&'r mut Recorder>,
    ) -> Self {
        let mut w = PhysicsWorld::new();
        w.gravity = Vector::ZERO;
        let k = p.length_scale as f32;
        let sp = |p: &Pose| scale_pose(p, k);
        let ss = |s: &SharedShape| scale_shape(s, k);
        {
            let ip = &mut w.integration_parameters;
            ip.dt = p.dt_s as f32;
            ip.num_solver_iterations = p.substeps;
            ip.friction_model = FrictionModel::Coulomb;
            ip.contact_recycling = false;
            ip.length_unit = k;
            let zeta = p.contact_damping_ratio as f32;
            ip.contact_softness = SpringCoefficients::new(p.contact_hz as f32, zeta);
            ip.static_contact_softness = SpringCoefficients::new(p.static_contact_hz as f32, zeta);
        }
        // Friction with the Min rule on every collider: finger–object μ, object–anything else
        // μ_env, as long as the object carries the larger of the two (see the module docs).
        let (mu_f, mu_e) = (p.friction as f32, p.friction_env as f32);
        let mu_obj = mu_f.max(mu_e);
        let collider = |shape: SharedShape, mu: f32, member: Group| {
            ColliderBuilder::new(shape)
                .density(0.0)
                .friction(mu)
                .friction_combine_rule(CoefficientCombineRule::Min)
                .collision_groups(groups(member))
        };

        let mut names = Vec::new();
        // Fixed surroundings.
        for (i, o) in env.fixed_obstacles().into_iter().enumerate() {
            let b = w.insert_body(RigidBodyBuilder::fixed().pose(sp(&pose_to_glam(&o.pose))));
            let c = w.insert_collider(collider(ss(&o.shape), mu_e, FIXED), Some(b));
            names.push((c, format!("fixed {i} ({})", o.name)));
        }
        let mut others = Vec::new();
        let object_shape = object.shape();
        for o in &env.others {
            let dynamic = p.clutter == Clutter::Dynamic;
            let shape = o.shape();
            let (rb, pose_cam) = if dynamic {
                let rb = RigidBodyBuilder::dynamic()
                    .can_sleep(false)
                    .additional_mass_properties(scale_mass(o.mass_properties(), k));
                (rb, o.pose_cam)
            } else {
                let pose = moved_off(
                    &o.pose_cam,
                    &shape,
                    &object.pose_cam,
                    &object_shape,
                    p.settle_overlap_m,
                );
                (RigidBodyBuilder::fixed(), pose)
            };
            let b = w.insert_body(rb.pose(sp(&pose_to_glam(&pose_cam))));
            let c = w.insert_collider(
                collider(ss(&shape), mu_e, if dynamic { OTHERS } else { FIXED }),
                Some(b),
            );
            names.push((c, format!("neighbour {} ({})", others.len(), o.source)));
            others.push(b);
        }

        // The object.
        let object_b = w.insert_body(
            RigidBodyBuilder::dynamic()
                .pose(sp(&pose_to_glam(&object.pose_cam)))
                .can_sleep(false)
                .additional_mass_properties(scale_mass(object.mass_properties(), k)),
        );
        let object_col =
            w.insert_collider(collider(ss(&object_shape), mu_obj, OBJECT), Some(object_b));
        names.push((object_col, "object".to_string()));

        // The hand: a kinematic mocap, a dynamic hand welded to it, fingers on prismatic
        // multibody joints of the hand, coupled so that they move as one.
        let hand_pose = sp(&pose_to_glam(&grasp.hand_cam));
        let mocap = w.insert_body(RigidBodyBuilder::kinematic_position_based().pose(hand_pose));
        let finger_mass = p.finger_mass_kg;
        let hand_mass = p
            .hand_mass_kg
            .or(gripper
                .mass_kg
                .map(|m| m - 2.0 * finger_mass)
                .filter(|m| *m > 0.05))
            .unwrap_or(DEFAULT_HAND_MASS_KG);
        let hand = w.insert_body(
            RigidBodyBuilder::dynamic()
                .pose(hand_pose)
                .can_sleep(false)
                .gravity_scale(0.0)
                .additional_mass_properties(scale_mass(hand_mass_properties(hand_mass), k)),
        );
        for s in &hand_model.palm {
            let c = w.insert_collider(
                collider(ss(&s.shape), mu_f, HAND).position(sp(&pose_to_glam(&s.pose))),
                Some(hand),
            );
            names.push((c, s.name.clone()));
        }
        w.impulse_joints.insert(
            mocap,
            hand,
            FixedJointBuilder::new().contacts_enabled(false),
            true,
        );
        let mut fingers = [hand; 2];
        let mut finger_cols: [Vec<ColliderHandle>; 2] = [Vec::new(), Vec::new()];
        let mut joints = Vec::new();
        for (i, f) in hand_model.fingers.iter().enumerate() {
            let at = grasp.hand_cam * Isometry3::from(Translation3::from(f.home));
            let b = w.insert_body(
                RigidBodyBuilder::dynamic()
                    .pose(sp(&pose_to_glam(&at)))
                    .can_sleep(false)
                    .gravity_scale(0.0)
                    .additional_mass_properties(scale_mass(
                        scaled_mass_properties(&f.shapes, finger_mass),
                        k,
                    )),
            );
            for s in &f.shapes {
                let c = w.insert_collider(
                    collider(ss(&s.shape), mu_f, HAND)
                        .position(sp(&pose_to_glam(&s.pose)))
                        .active_hooks(ActiveHooks::MODIFY_SOLVER_CONTACTS),
                    Some(b),
                );
                names.push((c, s.name.clone()));
                finger_cols[i].push(c);
            }
            let j = PrismaticJointBuilder::new(to_glam(&f.axis.into_inner()))
                .local_anchor1(to_glam(&f.home) * k)
                .local_anchor2(Vector::ZERO)
                .limits([0.0, hand_model.stroke_m as f32 * k])
                .contacts_enabled(false)
                .motor_model(MotorModel::ForceBased)
                .motor_position(0.0, 1e5, 1e3)
                .motor_max_force(force_n as f32 * k);
            let h = w
                .multibody_joints
                .insert(hand, b, j, true)
                .expect("a finger joins the hand's multibody: it is a new body, no loop");
            fingers[i] = b;
            joints.push(h);
        }
        let joints = [joints[0], joints[1]];
        // Couple the second finger's coordinate to the first's, and give both drive armature.
        let l1 = w.multibody_joints.get(joints[0]).expect("just inserted").1;
        let l2 = w.multibody_joints.get(joints[1]).expect("just inserted").1;
        {
            let (mb, _) = w
                .multibody_joints
                .get_mut(joints[0])
                .expect("just inserted");
            mb.add_dof_coupling(MultibodyDofCoupling {
                link1: l1,
                dof1: 0,
                axis1: 0,
                link2: l2,
                dof2: 0,
                axis2: 0,
                coeff: 1.0,
                offset: 0.0,
            });
            for l in [l1, l2] {
                let aid = mb.link(l).expect("link of this multibody").assembly_id();
                mb.armature_mut()[aid] = p.finger_armature_kg as f32;
            }
        }
        let dt = f64::from(w.integration_parameters.dt);
        let patch = PadPatch {
            pads: finger_cols.iter().flatten().copied().collect(),
            object: object_col,
            half: (2f64.sqrt() / 3.0 * p.pad_patch_radius_m) as f32 * k,
            active: PATCH_ACTIVE_M as f32 * k,
        };
        Self {
            w,
            dt,
            k,
            mocap,
            hand,
            fingers,
            joints,
            finger_cols,
            object: object_b,
            object_col,
            others,
            gravity: to_glam(&(env.gravity_cam.into_inner() * p.gravity_m_s2)) * k,
            t_s: 0.0,
            pen_max_m: 0.0,
            patch,
            rec,
            names,
        }
    }

    /// Sets both finger motors.
    fn set_motors(&mut self, close: Option<(f64, f64)>, force_n: f64) {
        for h in self.joints {
            let (mb, l) = self.w.multibody_joints.get_mut(h).expect("finger joint");
            let jd = &mut mb.link_mut(l).expect("finger link").joint.data;
            jd.set_motor_model(JointAxis::LinX, MotorModel::ForceBased);
            match close {
                // Force-based velocity motor: the stall force is min(max force, factor · v), so
                // a factor of 10 F / v makes it exactly the max force.
                Some((v, factor)) => {
                    jd.set_motor_velocity(JointAxis::LinX, v as f32 * self.k, factor as f32);
                }
                None => {
                    jd.set_motor_position(JointAxis::LinX, 0.0, 1e5, 1e3);
                }
            }
            jd.set_motor_max_force(JointAxis::LinX, force_n as f32 * self.k);
        }
    }

    fn pose(&self, b: RigidBodyHandle) -> Isometry3<f64> {
        pose_from_glam(&scale_pose(self.w.bodies[b].position(), 1.0 / self.k))
    }

    /// One step with the mocap at `target` (camera ← hand); tracks penetration and records.
    fn step(&mut self, target: &Isometry3<f64>, phase: &'static str) {
        let k = self.k;
        self.w.bodies[self.mocap].set_next_kinematic_position(scale_pose(&pose_to_glam(target), k));
        self.w.step_with_events(&self.patch, &());
        self.t_s += self.dt;
        self.track_penetration();
        self.record(phase, false);
    }

    fn record(&mut self, phase: &'static str, force: bool) {
        let Some(rec) = self.rec.as_deref() else {
            return;
        };
        if !force && self.t_s + 1e-9 < rec.next_s {
            return;
        }
        let next = self.t_s + rec.every_s;
        let snap = Snapshot {
            t_s: self.t_s,
            phase,
            hand_cam: self.pose(self.hand),
            fingers_cam: [self.pose(self.fingers[0]), self.pose(self.fingers[1])],
            object_cam: self.pose(self.object),
            others_cam: self.others.iter().map(|&b| self.pose(b)).collect(),
            contacts: self.contacts(),
        };
        let rec = self.rec.as_deref_mut().expect("checked above");
        rec.next_s = next;
        rec.frames.push(snap);
    }

    /// Every pair with solver contacts in the last step, as [`ContactRecord`]s (camera frame).
    fn contacts(&self) -> Vec<ContactRecord> {
        let k = f64::from(self.k);
        let name = |c: ColliderHandle| {
            self.names
                .iter()
                .find(|(h, _)| *h == c)
                .map_or_else(|| "?".to_string(), |(_, n)| n.clone())
        };
        let v64 = |v: Vector| Vector3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z));
        let mut out = Vec::new();
        for pair in self.w.narrow_phase.contact_pairs() {
            if !pair.has_any_active_contact() {
                continue;
            }
            let pos1 = *self.w.colliders[pair.collider1].position();
            let mut rec = ContactRecord {
                a: name(pair.collider1),
                b: name(pair.collider2),
                force_n: 0.0,
                points: Vec::new(),
            };
            for m in pair.solver_manifolds() {
                let n = v64(m.data.normal);
                for sc in m.data.solver_contacts.iter() {
                    let id = (sc.contact_id[0] & !NEW_CONTACT_BIT) as usize;
                    let Some(pt) = m.points.get(id) else {
                        continue;
                    };
                    let f = f64::from(pt.data.impulse) / self.dt / k;
                    let p = Point3::from(v64(pos1 * pt.local_p1) / k);
                    rec.force_n += f;
                    rec.points.push((p, f64::from(pt.dist) / k, f, n));
                }
            }
            out.push(rec);
        }
        out
    }

    /// The deepest penetration at the end of the step, exactly (parry's contact query), over
    /// every pair that can touch: the narrow phase's manifolds are from the start of the step,
    /// so a pair is queried when its nearest manifold point was closer than what its bodies can
    /// close in one step, `dt (|v₁| + |v₂| + (|ω₁| + |ω₂|) · 0.3 m)` (0.3 m bounds the distance
    /// of any shape point from its body's centre of mass here), plus 0.5 mm.
    fn track_penetration(&mut self) {
        let mut deepest = self.pen_max_m;
        let bodies = &self.w.bodies;
        let reach = |c: &Collider| {
            c.parent().map_or(0.0, |b| {
                let b = &bodies[b];
                b.linvel().length() + 0.3 * self.k * b.angvel().length()
            })
        };
        for pair in self.w.narrow_phase.contact_pairs() {
            let nearest = pair
                .manifolds()
                .iter()
                .flat_map(|m| m.points.iter().map(|p| p.dist))
                .fold(f32::INFINITY, f32::min);
            if !nearest.is_finite() {
                continue;
            }
            let (c1, c2) = (
                &self.w.colliders[pair.collider1],
                &self.w.colliders[pair.collider2],
            );
            let closing = self.dt as f32 * (reach(c1) + reach(c2)) + 5e-4 * self.k;
            if nearest > closing {
                continue;
            }
            if let Ok(Some(c)) =
                parry3d::query::contact(c1.position(), c1.shape(), c2.position(), c2.shape(), 0.0)
            {
                deepest = deepest.max(-f64::from(c.dist / self.k));
            }
        }
        self.pen_max_m = deepest;
    }

    /// The normal force of finger `i` on the object at the last step, newtons.
    fn pad_force_n(&self, i: usize) -> f64 {
        let mut impulse = 0.0f64;
        for &c in &self.finger_cols[i] {
            let Some(pair) = self.w.narrow_phase.contact_pair(c, self.object_col) else {
                continue;
            };
            for m in pair.solver_manifolds() {
                for sc in m.data.solver_contacts.iter() {
                    let id = (sc.contact_id[0] & !NEW_CONTACT_BIT) as usize;
                    if let Some(pt) = m.points.get(id) {
                        impulse += f64::from(pt.data.impulse);
                    }
                }
            }
        }
        impulse / self.dt / f64::from(self.k)
    }

    /// Each finger's joint coordinate (travel from the pre-shape towards the other), metres.
    fn finger_q(&self, hand: &HandModel) -> [f64; 2] {
        let inv = self.pose(self.hand).inverse();
        [0, 1].map(|i| {
            let p = inv * Point3::from(self.pose(self.fingers[i]).translation.vector);
            (p.coords - hand.fingers[i].home).dot(&hand.fingers[i].axis)
        })
    }

    /// The object's pose in the hand frame.
    fn object_in_hand(&self) -> Isometry3<f64> {
        self.pose(self.hand).inverse() * self.pose(self.object)
    }

    /// Runs steps 3–7 and fills `r` (stage, detail, slip, forces, opening).
    #[allow(clippy::too_many_arguments)]
    fn protocol(
        &mut self,
        grasp: &GraspPose,
        gripper: &Gripper,
        hand: &HandModel,
        object: &Object,
        p: &HoldParams,
        force_n: f64,
        speed: f64,
        r: &mut HoldResult,
    ) {
        let dt = self.dt;
        let steps = |s: f64| (s / dt).round().max(0.0) as usize;
        let com_local = object.com_local_m;
        let opening = |q: [f64; 2]| grasp.opening_m - q[0] - q[1];
        let min_opening = p.min_opening_fraction * gripper.max_width_m;
        self.record("close", true);

        // 3. Close, gravity off.
        let com0 = self.pose(self.object) * com_local;
        self.set_motors(Some((speed, 10.0 * force_n / speed)), force_n);
        let mut q_prev = self.finger_q(hand);
        let mut still_s = 0.0;
        let mut how = "at the time limit";
        for _ in 0..steps(p.close_max_s) {
            self.step(&grasp.hand_cam, "close");
            let q = self.finger_q(hand);
            let v = [0, 1].map(|i| (q[i] - q_prev[i]).abs() / dt);
            q_prev = q;
            if q.iter().all(|&q| q >= hand.stroke_m - 1e-4) {
                how = "with the fingers fully closed";
                break;
            }
            if v.iter().all(|&v| v < p.stall_speed_m_s) {
                still_s += dt;
                if still_s >= p.stall_time_s - 1e-12 {
                    how = "with the fingers stalled";
                    break;
                }
            } else {
                still_s = 0.0;
            }
        }
        self.record("close", true);
        r.object_motion_close_m = (self.pose(self.object) * com_local - com0).norm();
        let forces = [self.pad_force_n(0), self.pad_force_n(1)];
        let q = self.finger_q(hand);
        r.grip_force_n = forces;
        r.opening_m = opening(q);
        let touching = |f: [f64; 2]| f.iter().all(|&f| f >= p.pad_contact_min_n);
        if !touching(forces) || r.opening_m <= min_opening {
            r.stage = Stage::NoContact;
            r.detail = format!(
                "closing ended {how} at {:.1} mm opening with pad forces {:.1} / {:.1} N (a hold needs both ≥ {} N and more than {:.1} mm)",
                r.opening_m * 1e3,
                forces[0],
                forces[1],
                p.pad_contact_min_n,
                min_opening * 1e3
            );
            return;
        }

        // 4–6. Lift, hold, tug, shake with gravity on; the hold is checked at every step (slip,
        // opening) and at the end of every phase (both pads in contact).
        self.w.gravity = self.gravity;
        let reference = self.object_in_hand();
        let up = -self.gravity.normalize();
        let up = Vector3::new(f64::from(up.x), f64::from(up.y), f64::from(up.z));
        let lifted = Isometry3::from_parts(
            Translation3::from(grasp.hand_cam.translation.vector + up * p.lift_m),
            grasp.hand_cam.rotation,
        );
        let weight_n = p.tug_g * p.gravity_m_s2 * object.mass_kg;
        let mut phases: Vec<Phase> = Vec::new();
        let n_lift = steps(p.lift_m / p.lift_speed_m_s).max(1);
        phases.push(Phase {
            name: "lift",
            stage: Stage::DroppedLift,
            steps: n_lift,
            motion: Motion::Lift { n: n_lift },
            force: None,
        });
        phases.push(Phase {
            name: "hold",
            stage: Stage::DroppedLift,
            steps: steps(p.hold_s),
            motion: Motion::Still,
            force: None,
        });
        for d in &p.tug_directions_hand {
            let d = Vector3::new(d[0], d[1], d[2]).normalize();
            phases.push(Phase {
                name: "tug",
                stage: Stage::DroppedTug,
                steps: steps(p.tug_s),
                motion: Motion::Still,
                force: Some(grasp.hand_cam.rotation * d * weight_n),
            });
        }
        phases.push(Phase {
            name: "shake",
            stage: Stage::DroppedShake,
            steps: steps(p.shake_s),
            motion: Motion::ShakeAlong,
            force: None,
        });
        phases.push(Phase {
            name: "shake",
            stage: Stage::DroppedShake,
            steps: steps(p.shake_s),
            motion: Motion::ShakeAbout,
            force: None,
        });
        let w_shake = std::f64::consts::TAU * p.shake_hz;
        for ph in phases {
            if let Some(f) = ph.force {
                let b = &mut self.w.bodies[self.object];
                b.reset_forces(true);
                b.add_force(to_glam(&f) * self.k, true);
            }
            let t_phase = self.t_s;
            for k in 1..=ph.steps {
                let tk = k as f64 * dt;
                let target = match ph.motion {
                    Motion::Lift { n } => Isometry3::from_parts(
                        Translation3::from(
                            grasp.hand_cam.translation.vector
                                + up * (p.lift_m * k as f64 / n as f64),
                        ),
                        grasp.hand_cam.rotation,
                    ),
                    Motion::Still => lifted,
                    // Back along the approach and forth: d(t) = A (1 − cos ωt), at rest at both ends.
                    Motion::ShakeAlong => {
                        lifted
                            * Translation3::new(0.0, 0.0, -p.shake_m * (1.0 - (w_shake * tk).cos()))
                    }
                    // About the closing axis through the TCP: θ(t) = Θ (1 − cos ωt).
                    Motion::ShakeAbout => {
                        let a = p.shake_rad * (1.0 - (w_shake * tk).cos());
                        lifted * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), a)
                    }
                };
                self.step(&target, ph.name);
                let rel = self.object_in_hand();
                let slip = (rel * com_local - reference * com_local).norm();
                r.slip_m = r.slip_m.max(slip);
                r.rotation_rad = r
                    .rotation_rad
                    .max(rel.rotation.angle_to(&reference.rotation));
                let q = self.finger_q(hand);
                r.opening_m = opening(q);
                let lost = if slip >= p.max_slip_m {
                    Some(format!(
                        "the object slipped {:.1} mm relative to the hand (limit {:.1} mm)",
                        slip * 1e3,
                        p.max_slip_m * 1e3
                    ))
                } else if r.opening_m <= min_opening {
                    Some(format!(
                        "the fingers closed to {:.1} mm (a hold needs more than {:.1} mm)",
                        r.opening_m * 1e3,
                        min_opening * 1e3
                    ))
                } else {
                    None
                };
                if let Some(why) = lost {
                    self.fail(r, ph.stage, ph.name, self.t_s - t_phase, &why);
                    return;
                }
            }
            let forces = [self.pad_force_n(0), self.pad_force_n(1)];
            r.grip_force_n = forces;
            if ph.force.is_some() {
                self.w.bodies[self.object].reset_forces(true);
            }
            self.record(ph.name, true);
            if !touching(forces) {
                let why = format!(
                    "at its end the pads push with {:.2} / {:.2} N (both must be ≥ {} N)",
                    forces[0], forces[1], p.pad_contact_min_n
                );
                self.fail(r, ph.stage, ph.name, self.t_s - t_phase, &why);
                return;
            }
        }
        r.success = true;
        r.stage = Stage::Ok;
        r.detail = format!(
            "held: slip {:.2} mm, rotation {:.2}°, grip {:.1} / {:.1} N",
            r.slip_m * 1e3,
            r.rotation_rad.to_degrees(),
            r.grip_force_n[0],
            r.grip_force_n[1]
        );
    }

    fn fail(&mut self, r: &mut HoldResult, stage: Stage, phase: &str, into_s: f64, why: &str) {
        r.grip_force_n = [self.pad_force_n(0), self.pad_force_n(1)];
        r.stage = stage;
        r.detail = format!("{phase}, {into_s:.3} s in: {why}");
        self.record("end", true);
    }
}

/// One step of the protocol after closing.
struct Phase {
    name: &'static str,
    stage: Stage,
    steps: usize,
    motion: Motion,
    /// Constant force on the object's centre of mass, camera frame, N.
    force: Option<Vector3<f64>>,
}

#[derive(Clone, Copy)]
enum Motion {
    Lift { n: usize },
    Still,
    ShakeAlong,
    ShakeAbout,
}
