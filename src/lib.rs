//! # girth
//!
//! Grasp planning from one RGB-D frame: measure an object as *Measure Anything* does (mask
//! clean-up, ordered skeleton, perpendicular segments with depth, 3D diameter profile, length and
//! volume), score every segment as a parallel-jaw grasp with the paper's stability model made
//! physical, and check the best for collision with the scene.
//!
//! The stages hand plain values on and never reach back:
//!
//! ```text
//! RGB-D + Camera ─► mask ─► measure::Profile ─► grasp candidates ─► collision-checked grasps
//! ```
//!
//! - [`camera`] — pinhole + Brown–Conrady, with a true inverse; intrinsics JSON and CLUBS YAML.
//! - [`io`] — masks, depth maps, colour images, the CLUBS layout.
//! - [`measure`] — the measuring core.
//! - [`grasp`] — grippers from URDF, candidates, scores, collisions.
//! - [`sim`] — the hold test: a grasp closed, lifted, tugged and shaken in rapier.
//! - [`plane`] — plane fits (the support plane of a frame).
//! - [`scene`] — synthetic scenes with ground truth.
//! - [`draw`] — overlays.
//! - [`math`] — conversions between nalgebra (`f64`) and parry/rapier's glam (`f32`).
//!
//! Units are SI (metres, kilograms, newtons) unless a name says otherwise (`_px`, `_ms`).

#![warn(missing_docs)]

pub mod camera;
pub mod draw;
pub mod error;
pub mod grasp;
pub mod io;
pub mod math;
pub mod measure;
pub mod pipeline;
pub mod plane;
pub mod scene;
pub mod segment;
pub mod sim;
#[doc(hidden)]
pub mod testing;

pub use camera::{Camera, ClubsCalibration, Distortion};
pub use error::{Error, Result};
pub use io::DepthMap;
pub use measure::{MeasureError, MeasureOptions, ModeChoice, Profile, Segment, SkeletonMode};
