//! Parallel-jaw grasps on a measured object: candidates from its profile, the stability score, the
//! search for a collision-free approach, and the ranked plan.
//!
//! - [`candidate`] — a grasp pose from a line segment.
//! - [`score`] — the stability model of *Measure Anything* (eq. 1), in metres.
//! - [`approach`] — the approach search: turned and rolled approaches swept against the
//!   [`collide::Scene`](crate::collide::Scene).
//! - [`plan`](mod@plan) — candidates → score → approach search → ranked top k, and their JSON.
//! - [`overlay`] — the grasp overlay image.
//! - [`pads`] — where the pads of a placed hand touch the measured solid, and what that predicts.
//! - [`lift`] — whether a lift against gravity runs into something seen over the object.
//! - [`unseen`] — how far an object may continue under an occluder, and its centre of mass then.
//!
//! The gripper itself is [`crate::gripper`]; the collision scene and sweeps are
//! [`crate::collide`].

pub mod approach;
pub mod candidate;
pub mod lift;
pub mod overlay;
pub mod pads;
pub mod plan;
pub mod score;
pub mod unseen;

pub use approach::Clearance;
pub use candidate::Candidate;
pub use plan::{
    Collided, Grasp, Plan, PlanInput, PlanOptions, PlanTimings, RejectedJson, plan, plan_timed,
};
pub use score::{Ranker, Rejected, ScoreOptions, Scored};
