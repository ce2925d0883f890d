//! Automated prompts: a YOLOv8-pose (or plain YOLOv8 detection) ONNX export finds the objects,
//! and each detection becomes the [`Prompts`] of one object — its visible keypoints as positive
//! points and its box as the box prompt (the paper's section III-F).
//!
//! # The exports it reads (Ultralytics `yolo export format=onnx`)
//!
//! - input `images` `[1, 3, H, W]` (640×640 unless exported with another `imgsz`), RGB / 255,
//!   letterboxed;
//! - output `output0` `[1, 4 + C + K·D, N]`: per anchor the box centre and size `cx, cy, w, h`
//!   (pixels of the input), C class scores (sigmoid applied), and for a pose model K keypoints of
//!   `D = 3` values `x, y, visibility` (or `D = 2`, `x, y`).
//!
//! The model's metadata tells the layout: Ultralytics writes `task` (`pose`, `detect`) and
//! `kpt_shape` (`[17, 3]` for COCO people). Without metadata, 56 rows are read as COCO pose
//! (K = 17, D = 3, one class) and any other count as detection with C = rows − 4.
//!
//! # What happens (as Ultralytics' predictor does it)
//!
//! 1. Letterbox: `r = min(H / h, W / w)`; OpenCV's bilinear resize to `round(w r) × round(h r)`;
//!    grey (114) padding split evenly, `round(d/2 − 0.1)` before and `round(d/2 + 0.1)` after.
//! 2. Keep anchors whose best class score exceeds [`DetectorOptions::confidence`] (0.25), then
//!    non-maximum suppression per class at IoU [`DetectorOptions::iou`] (0.7), best first, at most
//!    [`DetectorOptions::max_detections`] (300).
//! 3. Boxes and keypoints back to the image: subtract the padding, divide by `r`, clip.
//!    Ultralytics' coordinates have pixel edges at integers; girth's have pixel centres there,
//!    so half a pixel is subtracted.
//! 4. Prompts: keypoints whose visibility is at least [`DetectorOptions::keypoint_visibility`]
//!    (0.5, as Ultralytics draws them) and that lie in the image are positive points; the box is
//!    the box prompt.

use std::path::Path;

use image::RgbImage;
use ort::value::Tensor;

use super::onnx::{Dim, Model};
use super::resize::resize_cv_linear;
use super::{Prompts, SegmentError};

/// How the model's output rows are laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// YOLOv8-pose: box, `classes` scores, `keypoints` × `dims` values.
    Pose {
        /// Class count (1 for the pose models Ultralytics ships).
        classes: usize,
        /// Keypoints per detection.
        keypoints: usize,
        /// Values per keypoint: 3 (`x, y, visibility`) or 2 (`x, y`).
        dims: usize,
    },
    /// YOLOv8 detection: box and `classes` scores.
    Detect {
        /// Class count.
        classes: usize,
    },
}

/// Options of [`Detector`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectorOptions {
    /// Minimum class score of a detection (Ultralytics' `conf`, 0.25).
    pub confidence: f32,
    /// IoU above which non-maximum suppression drops the weaker box (Ultralytics' `iou`, 0.7).
    pub iou: f32,
    /// Minimum visibility of a keypoint used as a prompt (0.5).
    pub keypoint_visibility: f32,
    /// Most detections kept (300).
    pub max_detections: usize,
    /// ONNX Runtime intra-op threads (`None`: one per core).
    pub threads: Option<usize>,
}

impl Default for DetectorOptions {
    fn default() -> Self {
        Self {
            confidence: 0.25,
            iou: 0.7,
            keypoint_visibility: 0.5,
            max_detections: 300,
            threads: None,
        }
    }
}

/// One keypoint of a detection, girth pixel coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Keypoint {
    /// `[x, y]`, px.
    pub xy: [f64; 2],
    /// Visibility score in `[0, 1]` (1 for models without one).
    pub visibility: f64,
}

/// One detected object, girth pixel coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// `[x0, y0, x1, y1]`, px, clipped to the image.
    pub bbox: [f64; 4],
    /// Class score.
    pub score: f64,
    /// Class index.
    pub class: usize,
    /// Keypoints (empty for a detection model).
    pub keypoints: Vec<Keypoint>,
}

impl Detection {
    /// This object's prompts: keypoints with visibility ≥ `min_visibility` inside a
    /// `width × height` image as positive points, the box as the box prompt.
    pub fn prompts(&self, min_visibility: f64, width: u32, height: u32) -> Prompts {
        let (w, h) = (f64::from(width), f64::from(height));
        Prompts {
            positive: self
                .keypoints
                .iter()
                .filter(|k| k.visibility >= min_visibility)
                .map(|k| k.xy)
                .filter(|p| p[0] >= -0.5 && p[1] >= -0.5 && p[0] < w - 0.5 && p[1] < h - 0.5)
                .collect(),
            negative: Vec::new(),
            bbox: Some(self.bbox),
        }
    }
}

/// Intersection over union of two `[x0, y0, x1, y1]` boxes.
pub fn box_iou(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    let iw = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let ih = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let inter = iw * ih;
    let area = |r: &[f64; 4]| (r[2] - r[0]).max(0.0) * (r[3] - r[1]).max(0.0);
    let union = area(a) + area(b) - inter;
    if union > 0.0 { inter / union } else { 0.0 }
}

/// Greedy non-maximum suppression per class: `dets` best first, dropping any box whose IoU
/// with a kept box of its class exceeds `iou`; at most `max` kept.
pub fn nms(mut dets: Vec<Detection>, iou: f64, max: usize) -> Vec<Detection> {
    dets.sort_by(|a, b| b.score.total_cmp(&a.score));
    let mut kept: Vec<Detection> = Vec::new();
    for d in dets {
        if kept.len() >= max {
            break;
        }
        if kept
            .iter()
            .all(|k| k.class != d.class || box_iou(&k.bbox, &d.bbox) <= iou)
        {
            kept.push(d);
        }
    }
    kept
}

/// The letterbox of a `w × h` image into `in_w × in_h`: scale and the padding before, px.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Letterbox {
    /// Scale `r` from image to model input.
    pub gain: f64,
    /// Resized size `(w, h)`, px.
    pub resized: (u32, u32),
    /// Padding left and top, px.
    pub pad: (u32, u32),
}

impl Letterbox {
    /// Ultralytics' `LetterBox(auto=False, center=True)` geometry.
    pub fn new(width: u32, height: u32, in_w: u32, in_h: u32) -> Self {
        let gain = (f64::from(in_h) / f64::from(height)).min(f64::from(in_w) / f64::from(width));
        let rw = (f64::from(width) * gain).round_ties_even() as u32;
        let rh = (f64::from(height) * gain).round_ties_even() as u32;
        let dw = f64::from(in_w.saturating_sub(rw)) / 2.0;
        let dh = f64::from(in_h.saturating_sub(rh)) / 2.0;
        Self {
            gain,
            resized: (rw, rh),
            pad: (
                (dw - 0.1).round_ties_even().max(0.0) as u32,
                (dh - 0.1).round_ties_even().max(0.0) as u32,
            ),
        }
    }

    /// A point of the model input (Ultralytics' coordinates) back in the image, girth's pixel
    /// coordinates (`scale_boxes`/`scale_coords`, minus the half pixel).
    pub fn to_image(&self, x: f64, y: f64) -> [f64; 2] {
        [
            (x - f64::from(self.pad.0)) / self.gain - 0.5,
            (y - f64::from(self.pad.1)) / self.gain - 0.5,
        ]
    }
}

/// A YOLOv8-pose or YOLOv8 detection model (see the module doc).
#[derive(Debug)]
pub struct Detector {
    model: Model,
    input: String,
    output: String,
    input_size: (u32, u32),
    rows: usize,
    layout: Layout,
    opts: DetectorOptions,
}

const ROLE: &str = "keypoint";

fn parse_pair(s: &str) -> Option<(usize, usize)> {
    let v: Vec<usize> = s
        .trim_matches(|c| c == '[' || c == ']' || c == '(' || c == ')')
        .split(',')
        .map(|t| t.trim().parse().ok())
        .collect::<Option<_>>()?;
    match v[..] {
        [a, b] => Some((a, b)),
        [a] => Some((a, a)),
        _ => None,
    }
}

impl Detector {
    /// Loads an Ultralytics YOLOv8-pose or detection export and reads its layout (see the
    /// module doc).
    pub fn load(path: &Path, opts: DetectorOptions) -> Result<Self, SegmentError> {
        let model = Model::load(path, ROLE, opts.threads)?;
        let [input] = &model.inputs[..] else {
            return Err(model.signature_error(
                "inputs",
                format!(
                    "{} inputs, expected one image (`images`)",
                    model.inputs.len()
                ),
            ));
        };
        model.check_tensor(
            "input",
            input,
            &[Dim::Is(1), Dim::Is(3), Dim::Any, Dim::Any],
        )?;
        let imgsz = model.metadata.get("imgsz").and_then(|s| parse_pair(s));
        let dim = |i: usize, fallback: usize| {
            u32::try_from(input.shape[i])
                .ok()
                .filter(|d| *d > 0)
                .unwrap_or(fallback as u32)
        };
        let (mh, mw) = imgsz.unwrap_or((640, 640));
        let input_size = (dim(3, mw), dim(2, mh));
        let [output] = &model.outputs[..] else {
            return Err(model.signature_error(
                "the model",
                format!(
                    "has {} outputs ({}), expected one (`output0`): a segmentation or other export?",
                    model.outputs.len(),
                    model
                        .outputs
                        .iter()
                        .map(|t| format!("`{}`", t.name))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        };
        model.check_tensor("output", output, &[Dim::Is(1), Dim::Any, Dim::Any])?;
        let rows = usize::try_from(output.shape[1]).map_err(|_| {
            model.signature_error(
                format!("output `{}`", output.name),
                "has a dynamic row count; expected [1, 4 + classes + keypoints, N]",
            )
        })?;
        let task = model.metadata.get("task").map(String::as_str);
        let kpt = model.metadata.get("kpt_shape").and_then(|s| parse_pair(s));
        let out_name = format!("output `{}`", output.name);
        let layout = match (task, kpt) {
            (_, Some((k, d))) => {
                if d != 2 && d != 3 || rows <= 4 + k * d {
                    return Err(model.signature_error(
                        out_name,
                        format!("has {rows} rows, which does not fit kpt_shape [{k}, {d}]"),
                    ));
                }
                Layout::Pose {
                    classes: rows - 4 - k * d,
                    keypoints: k,
                    dims: d,
                }
            }
            (Some("pose"), None) => {
                if rows < 8 || (rows - 5) % 3 != 0 {
                    return Err(model.signature_error(
                        out_name,
                        format!("has {rows} rows; a pose model without kpt_shape needs 5 + 3K"),
                    ));
                }
                Layout::Pose {
                    classes: 1,
                    keypoints: (rows - 5) / 3,
                    dims: 3,
                }
            }
            (Some("detect"), None) | (None, None) if rows > 4 => {
                if task.is_none() && rows == 56 {
                    Layout::Pose {
                        classes: 1,
                        keypoints: 17,
                        dims: 3,
                    }
                } else {
                    Layout::Detect { classes: rows - 4 }
                }
            }
            (Some(t), None) if t != "detect" => {
                return Err(model.signature_error(
                    "metadata `task`",
                    format!("is `{t}`; girth reads `pose` and `detect` exports"),
                ));
            }
            _ => {
                return Err(model.signature_error(
                    out_name,
                    format!("has {rows} rows; expected 4 + classes (+ keypoints)"),
                ));
            }
        };
        // Ultralytics' `names` ("{0: 'person'}") tells the class count: an export with its own
        // NMS (`nms=True`, output [1, 300, 6 + ...]) or another layout does not fit it.
        let names = model.metadata.get("names").map(|n| {
            n.split(['{', ','])
                .filter(|t| {
                    t.trim()
                        .split_once(':')
                        .is_some_and(|(k, _)| k.trim().parse::<usize>().is_ok())
                })
                .count()
        });
        let classes = match layout {
            Layout::Pose { classes, .. } | Layout::Detect { classes } => classes,
        };
        if let Some(n) = names.filter(|&n| n > 0 && n != classes) {
            return Err(model.signature_error(
                format!("output `{}`", output.name),
                format!(
                    "has {rows} rows, which leaves {classes} class scores but the metadata names \
                     {n} classes (exported with nms=True? girth needs the raw [1, 4 + C (+ 3K), N] \
                     output)"
                ),
            ));
        }
        Ok(Self {
            input: input.name.clone(),
            output: output.name.clone(),
            input_size,
            rows,
            layout,
            opts,
            model,
        })
    }

    /// The output layout read from the model.
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// The options.
    pub fn options(&self) -> &DetectorOptions {
        &self.opts
    }

    /// The model's input tensor for `rgb`, and the letterbox used (see the module doc).
    pub fn input_tensor(&self, rgb: &RgbImage) -> (Vec<f32>, Letterbox) {
        let (iw, ih) = self.input_size;
        let lb = Letterbox::new(rgb.width(), rgb.height(), iw, ih);
        let resized = if (rgb.width(), rgb.height()) == lb.resized {
            rgb.clone()
        } else {
            resize_cv_linear(rgb, lb.resized.0, lb.resized.1)
        };
        let plane = iw as usize * ih as usize;
        let grey = 114.0 / 255.0;
        let mut x = vec![grey; 3 * plane];
        for (px, py, p) in resized.enumerate_pixels() {
            let (xx, yy) = (px + lb.pad.0, py + lb.pad.1);
            if xx >= iw || yy >= ih {
                continue;
            }
            let k = yy as usize * iw as usize + xx as usize;
            for c in 0..3 {
                x[c * plane + k] = f32::from(p.0[c]) / 255.0;
            }
        }
        (x, lb)
    }

    /// The objects in `rgb`, best first (see the module doc).
    pub fn detect(&self, rgb: &RgbImage) -> Result<Vec<Detection>, SegmentError> {
        let (iw, ih) = self.input_size;
        let (x, lb) = self.input_tensor(rgb);
        let t = Tensor::from_array(([1usize, 3, ih as usize, iw as usize], x)).map_err(|e| {
            SegmentError::Inference {
                role: ROLE,
                path: self.model.path.clone(),
                reason: e.to_string(),
            }
        })?;
        let out = self.model.run(vec![(self.input.clone(), t.into())])?;
        let (shape, data) = self.model.extract(&out, &self.output, 3)?;
        if shape[0] != 1 || shape[1] != self.rows {
            return Err(self.model.signature_error(
                format!("output `{}`", self.output),
                format!("came out as {shape:?}, expected [1, {}, N]", self.rows),
            ));
        }
        let n = shape[2];
        let at = |r: usize, j: usize| f64::from(data[r * n + j]);
        let (classes, kp) = match self.layout {
            Layout::Pose {
                classes,
                keypoints,
                dims,
            } => (classes, Some((keypoints, dims))),
            Layout::Detect { classes } => (classes, None),
        };
        let (w, h) = (f64::from(rgb.width()), f64::from(rgb.height()));
        let clip = |p: [f64; 2]| [p[0].clamp(-0.5, w - 0.5), p[1].clamp(-0.5, h - 0.5)];
        let mut dets = Vec::new();
        for j in 0..n {
            let (class, score) = (0..classes)
                .map(|c| (c, at(4 + c, j)))
                .fold((0, f64::NEG_INFINITY), |b, c| if c.1 > b.1 { c } else { b });
            if score.is_nan() || score <= f64::from(self.opts.confidence) {
                continue;
            }
            let (cx, cy, bw, bh) = (at(0, j), at(1, j), at(2, j), at(3, j));
            let p0 = clip(lb.to_image(cx - bw / 2.0, cy - bh / 2.0));
            let p1 = clip(lb.to_image(cx + bw / 2.0, cy + bh / 2.0));
            let keypoints = kp
                .map(|(k, d)| {
                    (0..k)
                        .map(|i| {
                            let r = 4 + classes + i * d;
                            Keypoint {
                                xy: lb.to_image(at(r, j), at(r + 1, j)),
                                visibility: if d == 3 { at(r + 2, j) } else { 1.0 },
                            }
                        })
                        .collect()
                })
                .unwrap_or_default();
            dets.push(Detection {
                bbox: [p0[0], p0[1], p1[0], p1[1]],
                score,
                class,
                keypoints,
            });
        }
        // NMS in the model's frame and the image's frame differ by one scale: same IoUs.
        Ok(nms(
            dets,
            f64::from(self.opts.iou),
            self.opts.max_detections,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn letterbox_of_landscape_and_portrait() {
        let l = Letterbox::new(1280, 720, 640, 640);
        assert_eq!(l.resized, (640, 360));
        assert_eq!(l.pad, (0, 140));
        // Input coordinate (320.5, 320.5) is (641, 361) in the image's Ultralytics coordinates
        // (pixel edges at integers), (640.5, 360.5) in girth's (pixel centres at integers).
        assert_eq!(l.to_image(320.5, 320.5), [640.5, 360.5]);
        let p = Letterbox::new(720, 1280, 640, 640);
        assert_eq!(p.pad, (140, 0));
        // Odd padding: 640 − 427 = 213 → 106 before, 107 after.
        let o = Letterbox::new(1000, 667, 640, 640);
        assert_eq!(o.resized, (640, 427));
        assert_eq!(o.pad, (0, 106));
    }

    fn det(b: [f64; 4], score: f64, class: usize) -> Detection {
        Detection {
            bbox: b,
            score,
            class,
            keypoints: vec![],
        }
    }

    #[test]
    fn nms_per_class_best_first() {
        let d = vec![
            det([0.0, 0.0, 10.0, 10.0], 0.8, 0),
            det([1.0, 0.0, 11.0, 10.0], 0.9, 0), // IoU 9/11 = 0.82 with the first
            det([1.0, 0.0, 11.0, 10.0], 0.7, 1), // other class: kept
            det([20.0, 0.0, 30.0, 10.0], 0.6, 0),
        ];
        let k = nms(d, 0.7, 300);
        let scores: Vec<f64> = k.iter().map(|d| d.score).collect();
        assert_eq!(scores, vec![0.9, 0.7, 0.6]);
        assert!(
            (box_iou(&[0.0, 0.0, 10.0, 10.0], &[1.0, 0.0, 11.0, 10.0]) - 90.0 / 110.0).abs()
                < 1e-12
        );
    }

    #[test]
    fn prompts_keep_visible_keypoints_in_the_image() {
        let d = Detection {
            bbox: [10.0, 10.0, 50.0, 40.0],
            score: 0.9,
            class: 0,
            keypoints: vec![
                Keypoint {
                    xy: [20.0, 20.0],
                    visibility: 0.9,
                },
                Keypoint {
                    xy: [30.0, 20.0],
                    visibility: 0.3,
                },
                Keypoint {
                    xy: [300.0, 20.0],
                    visibility: 0.9,
                },
            ],
        };
        let p = d.prompts(0.5, 100, 100);
        assert_eq!(p.positive, vec![[20.0, 20.0]]);
        assert_eq!(p.bbox, Some([10.0, 10.0, 50.0, 40.0]));
    }
}
