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
//! RGB-D + Camera ─► segment ─► mask ─► measure::Profile ─► grasp candidates ─► collision-checked grasps
//! ```
//!
//! The modules, lowest first (a module imports only modules above it in this list; the
//! `layers` test checks it):
//!
//! - [`math`] — conversions between nalgebra (`f64`) and parry/rapier's glam (`f32`).
//! - [`draw`] — drawing primitives for overlays.
//! - [`camera`] — pinhole + Brown–Conrady, with a true inverse; intrinsics JSON and CLUBS YAML.
//! - [`io`] — masks, depth maps, colour images, PLY, the CLUBS layout and its ground-truth schema.
//! - [`mesh`] — the triangle mesh: STL/OBJ/DAE loading, convex hulls, OBJ writing.
//! - [`container`] — the box a scene stands in, as plain geometry.
//! - [`gripper`] — the parallel-jaw gripper model, read from a URDF.
//! - [`segment`] — the `Segmenter` trait (RGB-D frame + prompts → mask + confidence): the RGB-D
//!   region segmenter, Segment Anything over ONNX Runtime, YOLOv8-pose keypoint prompts.
//! - [`measure`] — the measuring core: mask → diameter profile, length, volume.
//! - [`collide`] — the collision scene from depth and container, gripper sweeps.
//! - [`plane`] — plane fits (the support plane of a frame).
//! - [`grasp`] — candidates, the stability score, the approach search, the ranked plan.
//! - [`sim`] — the hold test: a grasp closed, lifted, tugged and shaken in rapier.
//! - [`scene`] — synthetic Clubs-style scenes with ground truth.
//! - [`pipeline`] — the end-to-end call.
//! - [`eval`] — the pipeline over a data set, measured against its ground truth.
//! - [`clear`] — the clutter-removal benchmark: generated bins grasped empty, one object at a time.
//! - [`testing`] — fixtures for tests; [`error`] — the crate's error, wrapping every stage's.
//!
//! Units are SI (metres, kilograms, newtons) unless a name says otherwise (`_px`, `_ms`).

#![warn(missing_docs)]

pub mod camera;
pub mod clear;
pub mod collide;
pub mod container;
pub mod draw;
pub mod error;
pub mod eval;
pub mod grasp;
pub mod gripper;
pub mod io;
pub mod math;
pub mod measure;
pub mod mesh;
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
