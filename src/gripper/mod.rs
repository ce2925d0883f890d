//! The parallel-jaw gripper: its model in the hand frame, read from a URDF.
//!
//! - [`model`] — [`Gripper`]: fingers, palm and their collision shapes as functions of the
//!   opening, in the hand frame (TCP at the origin, `+z` the approach, `+y` the closing axis).
//! - [`urdf`] — [`Gripper::from_urdf`]: the fingers, drivers, hand frame, pads, force and mass
//!   found from a URDF's collision geometry and joints.
//! - [`info`] — [`GripperInfo`], the figures `girth gripper info` reports.
//! - [`package`] — `package://` and relative mesh paths, resolved on a search path the caller
//!   passes.
//!
//! A gripper knows nothing of images or grasps: `grasp`, `collide` and `sim` use it; it uses only
//! `math` and `mesh`.

pub mod info;
pub mod model;
pub mod package;
pub mod urdf;

pub use info::GripperInfo;
pub use model::{CollisionShape, Finger, Gripper};
pub use urdf::{GripperError, UrdfOptions};
