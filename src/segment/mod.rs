//! Segmentation: from an RGB-D frame and prompts to an object mask with a confidence.
//!
//! [`Segmenter`] is the one interface every backend implements: an [`RgbdFrame`] (colour, depth,
//! camera) and [`Prompts`] (positive points, negative points, optionally a box) in, a
//! [`Segmentation`] (mask + confidence) out. It is object safe and `Send + Sync`: a backend is
//! shared as `Arc<dyn Segmenter>` and called from several threads with `&self` (backends that
//! cache, such as [`sam::SamSegmenter`]'s per-frame image embedding, do so behind a lock).
//!
//! Backends:
//! - [`RegionSegmenter`] — an RGB-D region grower that needs no model file: it floods from the
//!   positive points over depth-continuous, colour-coherent pixels, and the negative points flood
//!   at the same time and keep what they reach first. It separates objects where depth or colour
//!   breaks between them, and merges touching objects of one colour at one depth.
//! - [`sam::SamSegmenter`] — Segment Anything (SAM 1 or SAM 2 ONNX exports) over ONNX Runtime.
//!
//! [`keypoints::Detector`] turns a YOLOv8-pose or YOLOv8 detection export's detections into
//! prompts, one set per object, and [`instances::segment_detections`] segments them all into an
//! instance map. Masks from a dataset's labels or a mask file need no segmenter.

pub mod instances;
pub mod keypoints;
pub mod onnx;
pub mod overlay;
mod region;
pub mod resize;
pub mod rgbd;
pub mod sam;

use std::path::PathBuf;

use image::RgbImage;

use crate::camera::Camera;
use crate::io::{DepthMap, Mask};

pub use region::RegionSegmenter;
pub use rgbd::RgbdSegmenter;

/// Errors from segmenting, and from loading or running a model.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SegmentError {
    /// No positive prompt (and no box) was given.
    #[error("no positive prompt: give at least one point on the object (or a box)")]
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
    /// A box prompt is empty, inverted or outside the image.
    #[error("box ({x0}, {y0}, {x1}, {y1}) {reason} (image {width}×{height})")]
    BadBox {
        /// Left, px.
        x0: f64,
        /// Top, px.
        y0: f64,
        /// Right, px.
        x1: f64,
        /// Bottom, px.
        y1: f64,
        /// What is wrong with it.
        reason: &'static str,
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
    /// A positive prompt lies on the support (the floor, a wall or the table), not on an
    /// object.
    #[error(
        "prompt ({x}, {y}) lies on the support (a floor, wall or table plane), not on an object"
    )]
    OnSupport {
        /// Prompt x, px.
        x: f64,
        /// Prompt y, px.
        y: f64,
    },
    /// The backend needs the colour image and the frame has none.
    #[error("the {0} segmenter needs the colour image (give --rgb)")]
    NoColour(&'static str),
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
    /// ONNX Runtime's shared library could not be found or loaded.
    #[error(
        "ONNX Runtime is not available: {reason}. Install it with scripts/setup-onnxruntime \
         (the onnxruntime wheel from PyPI) and set ORT_DYLIB_PATH to the path it prints"
    )]
    Runtime {
        /// What went wrong (variable unset, dlopen failure, version).
        reason: String,
    },
    /// A model file could not be loaded (missing, unreadable, not ONNX).
    #[error("{role} model {}: {reason}", path.display())]
    ModelFile {
        /// Which model (`"SAM encoder"`, `"keypoint"`...).
        role: &'static str,
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// A model's inputs or outputs are not the signature girth expects.
    #[error("{role} model {}: {tensor} {reason}", path.display())]
    ModelSignature {
        /// Which model.
        role: &'static str,
        /// The file.
        path: PathBuf,
        /// The tensor at fault (`input \`point_coords\``, `output \`masks\``...).
        tensor: String,
        /// What is wrong with it, as a predicate (`is missing`, `has shape [..], expected [..]`).
        reason: String,
    },
    /// Running a model failed.
    #[error("running the {role} model {}: {reason}", path.display())]
    Inference {
        /// Which model.
        role: &'static str,
        /// The file.
        path: PathBuf,
        /// ONNX Runtime's message.
        reason: String,
    },
}

/// Point (and box) prompts in pixel coordinates (origin at the centre of the top-left pixel).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Prompts {
    /// Points on the object, px `[x, y]`.
    pub positive: Vec<[f64; 2]>,
    /// Points not on the object, px `[x, y]`.
    pub negative: Vec<[f64; 2]>,
    /// An optional box `[x0, y0, x1, y1]`, px (top-left and bottom-right corners), that the
    /// object lies within.
    pub bbox: Option<[f64; 4]>,
}

impl Prompts {
    /// Checks every point and the box against an image of `width × height` px: points must lie
    /// on a pixel (`-0.5 ≤ x < width − 0.5`), the box must have `x0 < x1`, `y0 < y1` and overlap
    /// the image. Without a positive point or a box there is nothing to segment.
    pub fn check(&self, width: u32, height: u32) -> Result<(), SegmentError> {
        if self.positive.is_empty() && self.bbox.is_none() {
            return Err(SegmentError::NoPrompt);
        }
        let (w, h) = (f64::from(width), f64::from(height));
        for p in self.positive.iter().chain(&self.negative) {
            if !(p[0] >= -0.5 && p[1] >= -0.5 && p[0] < w - 0.5 && p[1] < h - 0.5) {
                return Err(SegmentError::PromptOutside {
                    x: p[0],
                    y: p[1],
                    width,
                    height,
                });
            }
        }
        if let Some([x0, y0, x1, y1]) = self.bbox {
            let bad = |reason| SegmentError::BadBox {
                x0,
                y0,
                x1,
                y1,
                reason,
                width,
                height,
            };
            if ![x0, y0, x1, y1].iter().all(|v| v.is_finite()) || x1 <= x0 || y1 <= y0 {
                return Err(bad(
                    "is empty or inverted: give x0,y0,x1,y1 with x0 < x1, y0 < y1",
                ));
            }
            if x1 < -0.5 || y1 < -0.5 || x0 >= w - 0.5 || y0 >= h - 0.5 {
                return Err(bad("lies outside the image"));
            }
        }
        Ok(())
    }
}

/// One RGB-D frame as a segmenter sees it (borrowed).
#[derive(Debug, Clone, Copy)]
pub struct RgbdFrame<'a> {
    /// The colour image, registered to `depth` (SAM needs it; the region segmenter uses it for
    /// its colour term when given).
    pub rgb: Option<&'a RgbImage>,
    /// Depth in metres.
    pub depth: &'a DepthMap,
    /// The camera of `depth`.
    pub camera: &'a Camera,
}

impl RgbdFrame<'_> {
    /// The frame's size, px `(width, height)` (the depth map's; the colour image must match).
    pub fn dimensions(&self) -> (u32, u32) {
        self.depth.dimensions()
    }

    /// The colour image, checked to be the depth map's size; `who` names the backend in the
    /// error when there is none.
    pub fn rgb_checked(&self, who: &'static str) -> Result<&RgbImage, SegmentError> {
        let rgb = self.rgb.ok_or(SegmentError::NoColour(who))?;
        self.depth
            .check_same_size("the colour image", rgb.width(), rgb.height())?;
        Ok(rgb)
    }
}

/// A segmenter's answer: the mask and how sure it is.
#[derive(Debug, Clone, PartialEq)]
pub struct Segmentation {
    /// The object's mask, the frame's size (255 = object).
    pub mask: Mask,
    /// Confidence in `[0, 1]`; what it measures is the backend's to say
    /// ([`RegionSegmenter`]: the share of the outline on depth or colour edges;
    /// [`sam::SamSegmenter`]: SAM's predicted IoU of the chosen mask).
    pub confidence: f64,
}

/// Anything that turns an RGB-D frame and prompts into an object mask with a confidence.
///
/// Object safe; `&self` and `Send + Sync` so one backend serves several threads (caches live
/// behind interior locks).
pub trait Segmenter: Send + Sync + std::fmt::Debug {
    /// A short name for reports (`"rgbd"`, `"region"`, `"sam1"`, `"sam2"`).
    fn name(&self) -> &str;

    /// The object's mask (the frame's size; 255 = object) and the confidence in it.
    fn segment(
        &self,
        frame: &RgbdFrame<'_>,
        prompts: &Prompts,
    ) -> Result<Segmentation, SegmentError>;
}
