//! Synthetic scenes with exact ground truth: Clubs-style cluttered boxes, ray-cast RGB-D rendering
//! and a depth-sensor noise model. (The closed-form measuring cases are test fixtures:
//! [`crate::testing::analytic`].)
//!
//! - [`objects`]: the household object library (meshes, masses, diameter profiles).
//! - [`parts`]: the convex physics parts of the objects (frustum pieces of lathes), their OBJ.
//! - [`settle`]: dropping objects into an open box with rapier3d.
//! - [`check`]: a generated scene checked against its own truth before it is written.
//! - [`render`]: parry3d ray casting: RGB, exact depth, instance ids.
//! - [`stereo`]: stereo shadows and the sensor's depth.
//! - the ground-truth JSON it writes: [`crate::io::truth`]; the box: [`crate::container`].
//! - [`generate`](mod@generate): scene spec → files in the CLUBS layout.
//!
//! ```
//! use girth::scene::{SceneSpec, generate};
//! // One scene of two objects, in a temporary folder: the CLUBS layout with ground truth.
//! let out = tempfile::tempdir().unwrap();
//! let spec = SceneSpec { objects_min: 2, objects_max: 2, ..SceneSpec::default() };
//! let reports = generate(out.path(), 1, 7, &spec).unwrap();
//! let dir = &reports[0].dir;
//! assert!(dir.join("realsense_d415/rgb_images").is_dir());
//! assert!(reports[0].objects_kept <= 2 && reports[0].check.max_penetration_m < 0.002);
//! ```

pub mod check;
pub mod generate;
pub mod noise;
pub mod objects;
pub mod parts;
pub mod render;
pub mod settle;
pub mod stereo;

pub use generate::{SceneError, SceneSpec, generate};
