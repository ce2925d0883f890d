//! Segmentation: from an image and prompts to an object mask.
//!
//! [`Segmenter`] is the interface every segmenter implements (image + [`Prompts`] → [`Mask`]).
//! The one built in is [`RegionSegmenter`], an RGB-D region grower that needs no model file: it
//! floods from the positive points over depth-continuous, colour-coherent pixels, and the negative
//! points flood at the same time and keep what they reach first. It is honest about what it is:
//! it separates objects where depth or colour breaks between them, and merges touching objects of
//! one colour at one depth. Masks from a dataset's labels or a mask file need no segmenter.

mod region;

use image::RgbImage;

use crate::io::{DepthMap, Mask};

pub use region::RegionSegmenter;

/// Errors from segmenting.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SegmentError {
    /// No positive prompt was given.
    #[error("no positive prompt: give at least one point on the object")]
    NoPrompt,
    /// A prompt lies outside the image.
    #[error("prompt ({x}, {y}) lies outside the {width}×{height} image")]
    PromptOutside {
        /// Prompt x, px.
        x: f64,
        /// Prompt y, px.
        y: f64,
        /// Image width.
        width: u32,
        /// Image height.
        height: u32,
    },
    /// A positive prompt has no depth anywhere near it.
    #[error("no valid depth within {radius_px} px of the prompt ({x}, {y})")]
    NoDepthAtPrompt {
        /// Prompt x, px.
        x: f64,
        /// Prompt y, px.
        y: f64,
        /// How far around it was searched.
        radius_px: u32,
    },
    /// A segmenter's option is out of range.
    #[error("segmenter option {field} = {value} is invalid ({why})")]
    BadOption {
        /// The option.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The valid range.
        why: &'static str,
    },
    /// The colour image and the depth map differ in size.
    #[error(transparent)]
    Size(#[from] crate::io::IoError),
}

/// Point (and box) prompts in pixel coordinates.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Prompts {
    /// Points on the object, px `[x, y]`.
    pub positive: Vec<[f64; 2]>,
    /// Points not on the object, px `[x, y]`.
    pub negative: Vec<[f64; 2]>,
    /// An optional box `[x0, y0, x1, y1]`, px, that the object lies within.
    pub bbox: Option<[f64; 4]>,
}

/// Anything that turns an image and prompts into an object mask.
pub trait Segmenter {
    /// A short name for reports (`"region"`, `"sam2"`, ...).
    fn name(&self) -> &str;

    /// The object's mask (same size as `depth`; 255 = object).
    fn segment(
        &self,
        rgb: Option<&RgbImage>,
        depth: &DepthMap,
        prompts: &Prompts,
    ) -> Result<Mask, SegmentError>;
}
