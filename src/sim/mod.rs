//! The hold test: a planned grasp closed on the object in rapier, lifted, tugged and shaken.
//!
//! ```text
//! let r = sim::hold(&GraspPose { hand_cam, opening_m }, &gripper, &object, &env, &HoldParams::default())?;
//! if r.success { … } else { println!("{}: {}", r.stage.name(), r.detail) }
//! ```
//!
//! Everything is in the camera frame; [`Environment::gravity_cam`] says which way is down.
//!
//! # The protocol ([`HoldParams`], every number a field; defaults below)
//!
//! 1. **Pre-check**: the open hand (pre-shaped to [`GraspPose::opening_m`]) at the grasp pose
//!    and at the pre-grasp 5 cm back along the approach must touch nothing — object, neighbours,
//!    container, table, depth surface — else [`Stage::Collision`] (not a drop).
//! 2. **Approach** from the pre-grasp to the grasp pose at 0.1 m/s: each hand shape is swept
//!    with parry's exact shape cast; a contact on the way is [`Stage::Approach`]. Until the hand
//!    touches something nothing moves (gravity is off until the lift), so this is exactly what
//!    stepping the approach would find, and it is not stepped.
//! 3. **Close**, gravity off: both finger motors drive the pads together at the finger speed
//!    with the grip force as their cap, until both pads move slower than 2 mm/s for 50 ms
//!    (stall) or the fingers reach their closed limit, at most 1 s.
//!    [`HoldResult::object_motion_close_m`] records how far the object's centre of mass moved.
//!    Then both pads must push on the object with at least 0.1 N and the opening must exceed 10 %
//!    of the gripper's maximum (VGN's width test), else [`Stage::NoContact`].
//! 4. **Lift**, gravity on: 0.10 m against gravity at 0.10 m/s (constant speed), then hold still
//!    0.5 s.
//! 5. **Tug**: five constant forces of 1 g × the object's mass on its centre of mass, 0.5 s each,
//!    along the hand's `+z` (out of the hand) and 63.4° (atan 2) off it towards `+y`, `−y`, `+x`,
//!    `−x` (GraspDataGen's sequence: `[0,0,1]`, `[0,±2,1]`, `[±2,0,1]` normalised).
//! 6. **Shake**: along the approach axis, `d(t) = A (1 − cos 2πft)` back towards the palm with
//!    A = 3 cm at f = 4 Hz for 1 s (peak acceleration A (2πf)² = 18.9 m/s², 1.93 g; at rest at
//!    both ends), then about the closing axis through the TCP, `θ(t) = Θ (1 − cos 2πft)` with
//!    Θ = 0.25 rad at 4 Hz for 1 s (peak angular acceleration 158 rad/s²). "±3 cm" and
//!    "±0.25 rad" are these amplitudes.
//! 7. **Success**: through steps 4–6, at every step the object's centre of mass stays within
//!    2 cm of where it was in the hand frame at the end of closing, and the opening above 10 % of
//!    the maximum; at the end of the lift-and-hold, of every tug and of every shake both pads
//!    push on the object (≥ 0.1 N). The first failure ends the trial as
//!    [`Stage::DroppedLift`], [`Stage::DroppedTug`] or [`Stage::DroppedShake`].
//!
//! Friction: μ = 0.5 finger–object, 0.5 object–environment. rapier combines the two colliders'
//! coefficients of a pair; every collider uses the `Min` rule, the fingers and palm carry the
//! finger μ, the environment and the other objects μ_env, and the grasped object the larger of
//! the two, so finger–object is exactly μ and object–environment exactly μ_env (no combine rule
//! can raise either).
//!
//! # The simulated hand
//!
//! A kinematic body follows the scripted hand pose; a dynamic hand body carrying the palm's
//! shapes is welded to it by an impulse fixed joint (a kinematic body cannot be the root of a
//! multibody and still be moved); the two fingers are multibody prismatic links of the hand
//! along the closing axis, their coordinates coupled (`q₂ = q₁`, a mimic joint: opposing contact
//! forces cannot make the pair drift off-centre), each with 0.15 kg of drive armature and a
//! force-based velocity motor capped at the grip force. The finger and palm shapes are the
//! [`Gripper`]'s (URDF collision geometry). Grip force and finger speed come from the URDF's
//! effort and velocity limits ([`HoldParams::grip_force_n`], [`HoldParams::finger_speed_m_s`]
//! override; without them 70 N and 0.1 m/s, with a warning). Hand and fingers feel no gravity
//! (an arm carries them).
//!
//! **Linkage grippers** (the Robotiq 2F-85): the pads move on an arc, parallel to themselves but
//! also along the approach axis. The simulation moves them in a straight line along the closing
//! axis from the pre-shape pose and keeps the knuckles where the pre-shape puts them; a warning
//! on the result gives the largest distance between the two pad paths over the stroke.
//!
//! # The rapier setup (measured in `shared/notes/rapier-grasp.md`)
//!
//! 1/480 s steps × 4 substeps; Coulomb friction; contact recycling off (recycled pairs keep
//! stale points and make held objects rotate and slip); contact springs at 300 Hz (600 Hz
//! against fixed bodies), damping ratio 10, where rapier's 30/60 Hz let 70 N pads sink 10–30 mm;
//! single-threaded, so that a trial repeats bit for bit. The rapier world is ×10
//! ([`HoldParams::length_scale`]): every length, inertia, force, speed and gravity is scaled into
//! it and back out, rapier's `length_unit` set to match, because parry's contact tolerances are
//! absolute (at 1:1 a pad's edge sank 2.02 mm into a 63 mm can; ×10: 0.07 mm). Penetration is measured after every step
//! with parry's exact contact query on every pair the narrow phase has points for (its manifold
//! distances are from the start of the step). A pad's force is the sum of the normal impulses of
//! its solver contacts with the object over the step, divided by the step.
//!
//! # Pads
//!
//! Rigid by default. With [`HoldParams::pad_patch_radius_m`] a > 0 each pad–object contact is
//! spread over a patch by a rapier contact hook, so that a point contact resists turning about
//! its normal up to (2/3) μ F a as a soft pad does (rigid point contacts resist none: a
//! cylinder pivots between flat pads).
//!
//! Modules: [`params`] (the protocol), [`object`], [`environment`], `hand` (the gripper as
//! bodies), `hold` (the trial), [`support`] (gravity from a depth map).

pub mod environment;
mod hand;
mod hold;
pub mod object;
pub mod params;
pub mod support;
pub mod video;

use std::path::PathBuf;

pub use environment::{Environment, Table};
pub use hold::{ContactRecord, GraspPose, HandShapes, HoldResult, Snapshot, Stage, hold, replay};
pub use object::Object;
pub use params::{Clutter, HoldParams};

// The girth types the simulation builds on, named here only: the house moves rename their
// modules, and this is the one place to follow them.
pub(crate) use crate::container::ContainerBox;
pub(crate) use crate::gripper::Gripper;
pub(crate) use crate::io::truth::{DiameterProfile, ObjectTruth, Truth};
pub(crate) use crate::measure::Profile;
pub(crate) use crate::mesh::TriangleMesh;

/// Why a trial could not be run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A protocol or physics parameter is out of range.
    #[error("hold parameter {field} = {value} is invalid: {why}")]
    BadParam {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The valid range.
        why: &'static str,
    },
    /// The grasp pose or opening cannot be simulated.
    #[error("grasp: {why}")]
    BadGrasp {
        /// What is wrong.
        why: String,
    },
    /// The gripper model cannot be simulated.
    #[error("gripper: {why}")]
    BadGripper {
        /// What is wrong.
        why: String,
    },
    /// The object cannot be simulated.
    #[error("object: {why}")]
    BadObject {
        /// What is wrong.
        why: String,
    },
    /// The environment cannot be simulated.
    #[error("environment: {why}")]
    BadEnvironment {
        /// What is wrong.
        why: String,
    },
    /// A file could not be read.
    #[error("cannot read {path}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A collision-parts file is malformed.
    #[error("{path}:{line}: {why}")]
    Parts {
        /// The file.
        path: PathBuf,
        /// 1-based line (0: the file as a whole).
        line: usize,
        /// What is wrong.
        why: String,
    },
    /// A truth mesh could not be read.
    #[error("mesh {path}: {why}")]
    Mesh {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
}

impl GraspPose {
    /// The pose and pre-shape of a planned grasp: the hand pose its collision check found free
    /// (`clearance.hand`) and the opening it checked (`clearance.opening_m`, width + clearance).
    pub fn from_planned(g: &crate::grasp::plan::Grasp) -> Self {
        Self {
            hand_cam: g.clearance.hand,
            opening_m: g.clearance.opening_m,
        }
    }
}
