//! Synthetic scenes with exact ground truth: analytic test shapes, Clubs-style cluttered boxes,
//! ray-cast RGB-D rendering and a depth-sensor noise model.
//!
//! - [`objects`]: the household object library (meshes, masses, diameter profiles).
//! - [`mesh`]: closed triangle meshes (lathe, swept tube, box) with volume and centre of mass.
//! - [`parts`]: the convex physics parts of the objects (frustum pieces of lathes), their OBJ.
//! - [`settle`]: dropping objects into an open box with rapier3d.
//! - [`check`]: a generated scene checked against its own truth before it is written.
//! - [`render`]: parry3d ray casting: RGB, exact depth, instance ids.
//! - [`stereo`]: stereo shadows and the sensor's depth.
//! - [`truth`]: the ground-truth JSON.
//! - [`generate`](mod@generate): scene spec → files in the CLUBS layout.

pub mod analytic;
pub mod check;
pub mod generate;
pub mod mesh;
pub mod noise;
pub mod objects;
pub mod parts;
pub mod render;
pub mod settle;
pub mod stereo;
pub mod truth;

pub use generate::{SceneError, SceneSpec, generate};
