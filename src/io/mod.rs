//! Reading and writing images, scenes and results.
//!
//! - [`image`] — masks (8-bit, non-zero = object), depth maps (16-bit PNG with a scale in metres per
//!   unit, 0 = missing) and colour images.
//! - [`ply`] — PLY point clouds with line sets (scene points and gripper poses).
//! - [`clubs`] — the CLUBS dataset layout (scene folders, frames, labels).
//! - [`truth`] — the ground-truth schema of generated data sets (`<sensor>/truth/<ts>_truth.json`).

pub mod clubs;
pub mod image;
pub mod ply;
pub mod truth;

pub use self::image::{
    DepthMap, DepthRange, IoError, Mask, load_depth_png, load_mask_png, load_rgb, save_depth_png,
};
