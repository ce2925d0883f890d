//! Segment Anything (SAM 1 and SAM 2 ONNX exports) as a [`Segmenter`], over ONNX Runtime.
//!
//! A SAM export is two files: an **encoder** (image → embedding, the expensive part, once per
//! frame) and a **decoder** (embedding + prompts → masks, cheap, once per prompt).
//! [`SamSegmenter`] keeps the last frame's embedding, so a second prompt on the same frame runs
//! the decoder only.
//!
//! # The exports it reads, told apart by their tensor names
//!
//! | | SAM 1 (official `export_onnx_model.py`; samexporter) | SAM 2 (samexporter `export_sam2.py`) |
//! |---|---|---|
//! | encoder in | `x`, `image` or `input_image` `[1,3,1024,1024]` | `image` `[1,3,1024,1024]` |
//! | encoder out | `image_embeddings` `[1,256,64,64]` | `high_res_feats_0` `[1,32,256,256]`, `high_res_feats_1` `[1,64,128,128]`, `image_embed` `[1,256,64,64]` |
//! | decoder in | `image_embeddings`, `point_coords [1,N,2]`, `point_labels [1,N]`, `mask_input [1,1,256,256]`, `has_mask_input [1]`, `orig_im_size [2]` | the three encoder outputs, `point_coords [L,N,2]`, `point_labels [L,N]`, `mask_input [L,1,256,256]`, `has_mask_input [L]` |
//! | decoder out | `masks [1,K,H,W]`, `iou_predictions [1,K]`, `low_res_masks [1,K,256,256]`; K = 1 (`--return-single-mask`) or 4 | `masks [L,K,256,256]`, `iou_predictions [L,K]`; K = 3 (multimask) or 1 |
//!
//! A decoder with a `high_res_feats_0` input is SAM 2 (some exports other than samexporter's
//! also take `orig_im_size` and return masks at the image's size: they are read too), one with
//! `orig_im_size` and no `high_res_feats_0` SAM 1; the encoder must agree. Any other name or a fixed dimension of another size is an error naming
//! the tensor and the file.
//!
//! # What happens to the image and the prompts (as the reference predictors do it)
//!
//! - **SAM 1** (`SamPredictor`, `ResizeLongestSide(1024)`): the longest side to 1024 —
//!   `new = int(old · 1024 / max(H, W) + 0.5)` — with Pillow's bilinear resize of the 8-bit
//!   image; `(v − mean) / std` per channel with mean `[123.675, 116.28, 103.53]` and std
//!   `[58.395, 57.12, 57.375]`; zero padding at the bottom and right to 1024×1024. Points:
//!   `x · new_w / W`, `y · new_h / H`. Without a box, a padding point `(0, 0)` labelled −1 ends
//!   the list (the notebook's ONNX convention); a box is two corner points labelled 2 and 3.
//!   Masks: from `low_res_masks`, SAM's `postprocess_masks` — bilinear to 1024×1024, crop to
//!   `new_h × new_w`, bilinear to `H × W` — done here, because a traced export can freeze its own
//!   crop to the aspect ratio of the image it was traced with; `masks` is used only when the
//!   export has no `low_res_masks` of shape `[1, K, 256, 256]`. With 4 masks, SAM's
//!   `select_masks`: mask 0 (the single-mask output) when the decoder gets more than 2 points
//!   (padding and box corners included), else the best of masks 1–3 by predicted IoU.
//! - **SAM 2** (`SAM2ImagePredictor`, `SAM2Transforms`): pixels to 0–1, torchvision's
//!   antialiased bilinear resize straight to 1024×1024 (the aspect ratio is not kept), ImageNet
//!   mean `[0.485, 0.456, 0.406]` and std `[0.229, 0.224, 0.225]`. Points: `x · 1024 / W`,
//!   `y · 1024 / H`; the export appends the padding point itself. Masks: the one with the highest
//!   predicted IoU, bilinear from 256×256 straight to `H × W`.
//! - Both: positive points (label 1) first, then negative points (0), then the box corners; the
//!   mask is the logits above [`SamOptions::mask_threshold`] (SAM's 0.0); the confidence is the
//!   chosen mask's predicted IoU, clamped to `[0, 1]`. Pixel coordinates are girth's (origin at
//!   the centre of the top-left pixel), which are SAM's: SAM adds the half pixel itself.

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use image::{Luma, RgbImage};
use ort::session::SessionInputValue;
use ort::value::{DynValue, Tensor};

use super::onnx::{Dim, Model};
use super::resize::{resize_antialias_f32, resize_bilinear_f32, resize_pil_bilinear};
use super::{Prompts, RgbdFrame, SegmentError, Segmentation, Segmenter};
use crate::io::Mask;

/// The model's input side, px (both SAM versions).
pub const IMAGE_SIZE: usize = 1024;
/// The low-resolution mask side, px.
pub const LOW_RES: usize = 256;
/// SAM 1's pixel mean, 0–255 RGB.
pub const SAM1_PIXEL_MEAN: [f32; 3] = [123.675, 116.28, 103.53];
/// SAM 1's pixel standard deviation, 0–255 RGB.
pub const SAM1_PIXEL_STD: [f32; 3] = [58.395, 57.12, 57.375];
/// SAM 2's (ImageNet's) mean, 0–1 RGB.
pub const SAM2_MEAN: [f32; 3] = [0.485, 0.456, 0.406];
/// SAM 2's (ImageNet's) standard deviation, 0–1 RGB.
pub const SAM2_STD: [f32; 3] = [0.229, 0.224, 0.225];

/// Which Segment Anything the export is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SamVersion {
    /// Segment Anything (2023): ViT-H/L/B, MobileSAM.
    Sam1,
    /// SAM 2 / 2.1 (2024): Hiera tiny … large.
    Sam2,
}

/// Options of [`SamSegmenter`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SamOptions {
    /// Logit threshold of the mask (SAM's `mask_threshold`, default 0.0).
    pub mask_threshold: f32,
    /// ONNX Runtime intra-op threads per model (`None`: one per core).
    pub threads: Option<usize>,
}

impl Default for SamOptions {
    fn default() -> Self {
        Self {
            mask_threshold: 0.0,
            threads: None,
        }
    }
}

/// `ResizeLongestSide.get_preprocess_shape`: `(new_h, new_w)` with the longest side `long`.
pub fn preprocess_shape(height: u32, width: u32, long: usize) -> (usize, usize) {
    let scale = long as f64 / f64::from(height.max(width));
    let new_h = (f64::from(height) * scale + 0.5) as usize;
    let new_w = (f64::from(width) * scale + 0.5) as usize;
    (new_h, new_w)
}

/// The image as the SAM 1 encoder takes it: `[1, 3, 1024, 1024]` floats, row major (see the
/// module doc).
pub fn sam1_input(rgb: &RgbImage) -> Vec<f32> {
    let (new_h, new_w) = preprocess_shape(rgb.height(), rgb.width(), IMAGE_SIZE);
    let resized = resize_pil_bilinear(rgb, new_w as u32, new_h as u32);
    let plane = IMAGE_SIZE * IMAGE_SIZE;
    let mut x = vec![0f32; 3 * plane];
    for (px, py, p) in resized.enumerate_pixels() {
        let k = py as usize * IMAGE_SIZE + px as usize;
        for c in 0..3 {
            x[c * plane + k] = (f32::from(p.0[c]) - SAM1_PIXEL_MEAN[c]) / SAM1_PIXEL_STD[c];
        }
    }
    x
}

/// The image as the SAM 2 encoder takes it: `[1, 3, 1024, 1024]` floats, row major (see the
/// module doc).
pub fn sam2_input(rgb: &RgbImage) -> Vec<f32> {
    use rayon::prelude::*;
    let (w, h) = (rgb.width() as usize, rgb.height() as usize);
    let planes: Vec<Vec<f32>> = (0..3)
        .into_par_iter()
        .map(|c| {
            let src: Vec<f32> = rgb.pixels().map(|p| f32::from(p.0[c]) / 255.0).collect();
            let mut r = resize_antialias_f32(&src, w, h, IMAGE_SIZE, IMAGE_SIZE);
            for v in &mut r {
                *v = (*v - SAM2_MEAN[c]) / SAM2_STD[c];
            }
            r
        })
        .collect();
    planes.concat()
}

/// The decoder's points and labels for `prompts` on a `width × height` image, in the model's
/// 1024 frame (see the module doc): positives (1), negatives (0), box corners (2, 3), and for
/// SAM 1 without a box the padding point `(0, 0)` labelled −1.
pub fn decoder_points(
    version: SamVersion,
    prompts: &Prompts,
    width: u32,
    height: u32,
) -> (Vec<[f32; 2]>, Vec<f32>) {
    let (sx, sy) = match version {
        SamVersion::Sam1 => {
            let (new_h, new_w) = preprocess_shape(height, width, IMAGE_SIZE);
            (
                new_w as f64 / f64::from(width),
                new_h as f64 / f64::from(height),
            )
        }
        SamVersion::Sam2 => (
            IMAGE_SIZE as f64 / f64::from(width),
            IMAGE_SIZE as f64 / f64::from(height),
        ),
    };
    let t = |p: [f64; 2]| [(p[0] * sx) as f32, (p[1] * sy) as f32];
    let mut coords = Vec::new();
    let mut labels = Vec::new();
    for p in &prompts.positive {
        coords.push(t(*p));
        labels.push(1.0);
    }
    for p in &prompts.negative {
        coords.push(t(*p));
        labels.push(0.0);
    }
    match prompts.bbox {
        Some([x0, y0, x1, y1]) => {
            coords.push(t([x0, y0]));
            labels.push(2.0);
            coords.push(t([x1, y1]));
            labels.push(3.0);
        }
        None if version == SamVersion::Sam1 => {
            coords.push([0.0, 0.0]);
            labels.push(-1.0);
        }
        None => {}
    }
    (coords, labels)
}

/// The mask to keep among `iou.len()` (see the module doc): SAM 1's `select_masks` for its
/// 4-mask export given `num_points` decoder points, the highest predicted IoU otherwise.
pub fn choose_mask(version: SamVersion, iou: &[f32], num_points: usize) -> usize {
    let score = |k: usize| {
        if version == SamVersion::Sam1 && iou.len() == 4 && k == 0 {
            // score = iou + (num_points − 2.5) · [1000, 0, 0, 0]
            f64::from(iou[0]) + (num_points as f64 - 2.5) * 1000.0
        } else {
            f64::from(iou[k])
        }
    };
    (0..iou.len())
        .max_by(|&a, &b| score(a).total_cmp(&score(b)).then(b.cmp(&a)))
        .unwrap_or(0)
}

/// The encoder's outputs for one frame, kept for the frame's further prompts.
struct Embedding {
    width: u32,
    height: u32,
    pixels: Vec<u8>,
    /// Decoder input name → encoder output.
    values: Vec<(&'static str, DynValue)>,
}

impl Embedding {
    fn is_of(&self, rgb: &RgbImage) -> bool {
        self.width == rgb.width() && self.height == rgb.height() && self.pixels == rgb.as_raw()[..]
    }
}

/// Segment Anything over ONNX Runtime (see the module doc).
pub struct SamSegmenter {
    version: SamVersion,
    encoder: Model,
    decoder: Model,
    encoder_input: String,
    low_res_output: bool,
    opts: SamOptions,
    cache: Mutex<Option<Arc<Embedding>>>,
    encoder_runs: AtomicUsize,
}

impl std::fmt::Debug for SamSegmenter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SamSegmenter")
            .field("version", &self.version)
            .field("encoder", &self.encoder.path)
            .field("decoder", &self.decoder.path)
            .field("opts", &self.opts)
            .finish_non_exhaustive()
    }
}

const ENCODER: &str = "SAM encoder";
const DECODER: &str = "SAM decoder";
const SAM2_FEATURES: [(&str, [i64; 4]); 3] = [
    ("high_res_feats_0", [1, 32, 256, 256]),
    ("high_res_feats_1", [1, 64, 128, 128]),
    ("image_embed", [1, 256, 64, 64]),
];

fn dims(d: &[i64]) -> Vec<Dim> {
    d.iter().map(|&n| Dim::Is(n)).collect()
}

impl SamSegmenter {
    /// Loads an encoder and a decoder export, tells SAM 1 from SAM 2 by their tensor names and
    /// checks every input and output girth uses (see the module doc).
    pub fn load(encoder: &Path, decoder: &Path, opts: SamOptions) -> Result<Self, SegmentError> {
        let encoder = Model::load(encoder, ENCODER, opts.threads)?;
        let decoder = Model::load(decoder, DECODER, opts.threads)?;
        let version = if decoder.input("high_res_feats_0").is_some() {
            SamVersion::Sam2
        } else if decoder.input("orig_im_size").is_some() {
            SamVersion::Sam1
        } else {
            return Err(decoder.signature_error(
                "inputs",
                format!(
                    "have neither `orig_im_size` (a SAM 1 decoder) nor `high_res_feats_0` (a SAM \
                     2 decoder): {}",
                    decoder
                        .inputs
                        .iter()
                        .map(|t| format!("`{}`", t.name))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        };
        // The encoder: one image input, [1,3,1024,1024].
        let [input] = &encoder.inputs[..] else {
            return Err(encoder.signature_error(
                "the model",
                format!(
                    "has {} inputs, expected one image (`x`, `image` or `input_image`)",
                    encoder.inputs.len()
                ),
            ));
        };
        if !["x", "image", "input_image"].contains(&input.name.as_str()) {
            return Err(encoder.signature_error(
                format!("input `{}`", input.name),
                "is not a SAM encoder input (expected `x`, `image` or `input_image`)",
            ));
        }
        if input.shape.len() == 3 {
            return Err(encoder.signature_error(
                format!("input `{}`", input.name),
                format!(
                    "has shape {}: an encoder exported with samexporter's --use-preprocess \
                     (HWC) is not supported; export it without --use-preprocess ([1,3,1024,1024])",
                    input.shape_text()
                ),
            ));
        }
        encoder.check_tensor("input", input, &dims(&[1, 3, 1024, 1024]))?;
        let encoder_input = input.name.clone();
        let has_sam2_outputs = encoder.output("high_res_feats_0").is_some();
        let emb4 = |c: i64, s: i64| vec![Dim::Is(1), Dim::Is(c), Dim::Is(s), Dim::Is(s)];
        match version {
            SamVersion::Sam1 => {
                if has_sam2_outputs {
                    return Err(encoder.signature_error(
                        "outputs",
                        "are a SAM 2 encoder's (`high_res_feats_0`...) but the decoder is a SAM 1 \
                         export (it has `orig_im_size`)",
                    ));
                }
                encoder.check_outputs(&[("image_embeddings", &emb4(256, 64))])?;
                decoder.check_inputs(&[
                    ("image_embeddings", &emb4(256, 64)),
                    ("point_coords", &[Dim::Is(1), Dim::Any, Dim::Is(2)]),
                    ("point_labels", &[Dim::Is(1), Dim::Any]),
                    ("mask_input", &emb4(1, 256)),
                    ("has_mask_input", &[Dim::Is(1)]),
                    ("orig_im_size", &[Dim::Is(2)]),
                ])?;
                decoder.check_outputs(&[
                    ("masks", &[Dim::Is(1), Dim::Any, Dim::Any, Dim::Any]),
                    ("iou_predictions", &[Dim::Is(1), Dim::Any]),
                ])?;
            }
            SamVersion::Sam2 => {
                if encoder.output("image_embeddings").is_some() && !has_sam2_outputs {
                    return Err(encoder.signature_error(
                        "outputs",
                        "are a SAM 1 encoder's (`image_embeddings`) but the decoder is a SAM 2 \
                         export (it has `high_res_feats_0`)",
                    ));
                }
                let feats: Vec<(&str, Vec<Dim>)> =
                    SAM2_FEATURES.iter().map(|(n, d)| (*n, dims(d))).collect();
                let feats: Vec<(&str, &[Dim])> =
                    feats.iter().map(|(n, d)| (*n, d.as_slice())).collect();
                encoder.check_outputs(&feats)?;
                let mut want = feats.clone();
                want.extend_from_slice(&[
                    ("point_coords", &[Dim::Any, Dim::Any, Dim::Is(2)][..]),
                    ("point_labels", &[Dim::Any, Dim::Any][..]),
                    (
                        "mask_input",
                        &[Dim::Any, Dim::Is(1), Dim::Is(256), Dim::Is(256)][..],
                    ),
                    ("has_mask_input", &[Dim::Any][..]),
                ]);
                // Some SAM 2 exports (not samexporter's) also take `orig_im_size` and return
                // masks at the image's size.
                let orig = decoder.input("orig_im_size").is_some();
                if orig {
                    want.push(("orig_im_size", &[Dim::Is(2)][..]));
                }
                decoder.check_inputs(&want)?;
                let side = if orig { Dim::Any } else { Dim::Is(256) };
                decoder.check_outputs(&[
                    ("masks", &[Dim::Any, Dim::Any, side, side]),
                    ("iou_predictions", &[Dim::Any, Dim::Any]),
                ])?;
            }
        }
        // `--return-extra-metrics` exports name their third output (stability scores, [1, K])
        // `low_res_masks` too: only a [1, K, 256, 256] one is the low-resolution logits.
        let low_res_output = version == SamVersion::Sam1
            && decoder.output("low_res_masks").is_some_and(|t| {
                let want = [Dim::Is(1), Dim::Any, Dim::Is(256), Dim::Is(256)];
                decoder.check_tensor("output", t, &want).is_ok()
            });
        Ok(Self {
            version,
            encoder,
            decoder,
            encoder_input,
            low_res_output,
            opts,
            cache: Mutex::new(None),
            encoder_runs: AtomicUsize::new(0),
        })
    }

    /// Which SAM the export is.
    pub fn version(&self) -> SamVersion {
        self.version
    }

    /// How many times the encoder has run (once per new frame; a prompt on the frame of the last
    /// call reuses its embedding).
    pub fn encoder_runs(&self) -> usize {
        self.encoder_runs.load(Ordering::Relaxed)
    }

    /// The embedding of `rgb`: the cached one when `rgb` is the last frame's image (compared
    /// pixel for pixel), else a new encoder run. The lock is held while encoding, so threads
    /// asking for one new frame at once encode it once.
    fn embedding(&self, rgb: &RgbImage) -> Result<Arc<Embedding>, SegmentError> {
        let mut cache = self.cache.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(e) = cache.as_ref().filter(|e| e.is_of(rgb)) {
            return Ok(Arc::clone(e));
        }
        *cache = None;
        let x = match self.version {
            SamVersion::Sam1 => sam1_input(rgb),
            SamVersion::Sam2 => sam2_input(rgb),
        };
        let tensor = Tensor::from_array(([1usize, 3, IMAGE_SIZE, IMAGE_SIZE], x))
            .map_err(|e| self.inference_error(&self.encoder, e))?;
        let mut out = self
            .encoder
            .run(vec![(self.encoder_input.clone(), tensor.into())])?;
        self.encoder_runs.fetch_add(1, Ordering::Relaxed);
        let names: &[(&'static str, [i64; 4])] = match self.version {
            SamVersion::Sam1 => &[("image_embeddings", [1, 256, 64, 64])],
            SamVersion::Sam2 => &SAM2_FEATURES,
        };
        let mut values = Vec::new();
        for (name, shape) in names {
            let (got, _) = self.encoder.extract(&out, name, 4)?;
            if got.iter().zip(shape).any(|(g, s)| *g as i64 != *s) {
                return Err(self.encoder.signature_error(
                    format!("output `{name}`"),
                    format!("came out as {got:?}, expected {shape:?}"),
                ));
            }
            let v = out.remove(*name).expect("extracted above");
            values.push((*name, v));
        }
        let e = Arc::new(Embedding {
            width: rgb.width(),
            height: rgb.height(),
            pixels: rgb.as_raw().clone(),
            values,
        });
        *cache = Some(Arc::clone(&e));
        Ok(e)
    }

    fn inference_error(&self, model: &Model, e: impl std::fmt::Display) -> SegmentError {
        SegmentError::Inference {
            role: model.role,
            path: model.path.clone(),
            reason: e.to_string(),
        }
    }

    /// Runs the decoder on `emb` for `prompts` and returns the logits of the chosen mask at the
    /// image's size, row major, and its predicted IoU.
    fn decode(&self, emb: &Embedding, prompts: &Prompts) -> Result<(Vec<f32>, f32), SegmentError> {
        let (w, h) = (emb.width, emb.height);
        let (coords, labels) = decoder_points(self.version, prompts, w, h);
        let n = coords.len();
        let ierr = |e: ort::Error| self.inference_error(&self.decoder, e);
        let flat: Vec<f32> = coords.iter().flatten().copied().collect();
        let mut inputs: Vec<(String, SessionInputValue<'_>)> = emb
            .values
            .iter()
            .map(|(name, v)| (name.to_string(), SessionInputValue::from(v)))
            .collect();
        let mut push =
            |name: &str, shape: Vec<usize>, data: Vec<f32>| -> Result<(), SegmentError> {
                let t = Tensor::from_array((shape, data)).map_err(ierr)?;
                inputs.push((name.to_string(), t.into()));
                Ok(())
            };
        push("point_coords", vec![1, n, 2], flat)?;
        push("point_labels", vec![1, n], labels)?;
        push(
            "mask_input",
            vec![1, 1, LOW_RES, LOW_RES],
            vec![0.0; LOW_RES * LOW_RES],
        )?;
        push("has_mask_input", vec![1], vec![0.0])?;
        if self.decoder.input("orig_im_size").is_some() {
            push("orig_im_size", vec![2], vec![h as f32, w as f32])?;
        }
        let out = self.decoder.run(inputs)?;
        let (iou_shape, iou) = self.decoder.extract(&out, "iou_predictions", 2)?;
        let k = iou_shape[1];
        if iou_shape[0] != 1 || k == 0 {
            return Err(self.decoder.signature_error(
                "output `iou_predictions`",
                format!("came out as {iou_shape:?}, expected [1, K]"),
            ));
        }
        let best = choose_mask(self.version, &iou[..k], n);
        let check = |name: &str, shape: &[usize], want: [usize; 2]| {
            if shape[0] != 1 || shape[1] != k || (want != [0, 0] && shape[2..] != want) {
                let hw = if want == [0, 0] {
                    "H, W".to_string()
                } else {
                    format!("{}, {}", want[0], want[1])
                };
                return Err(self.decoder.signature_error(
                    format!("output `{name}`"),
                    format!("came out as {shape:?}, expected [1, {k}, {hw}]"),
                ));
            }
            Ok(())
        };
        let (wu, hu) = (w as usize, h as usize);
        let logits = if self.low_res_output {
            let (shape, data) = self.decoder.extract(&out, "low_res_masks", 4)?;
            check("low_res_masks", &shape, [LOW_RES, LOW_RES])?;
            let low = &data[best * LOW_RES * LOW_RES..][..LOW_RES * LOW_RES];
            let (new_h, new_w) = preprocess_shape(h, w, IMAGE_SIZE);
            let crop =
                resize_bilinear_f32(low, LOW_RES, LOW_RES, IMAGE_SIZE, IMAGE_SIZE, new_w, new_h);
            resize_bilinear_f32(&crop, new_w, new_h, wu, hu, wu, hu)
        } else {
            // SAM 1 without low_res_masks: `masks` at the image's size; SAM 2: 256×256 logits
            // (or the image's size), bilinear to the image.
            let (shape, data) = self.decoder.extract(&out, "masks", 4)?;
            check("masks", &shape, [0, 0])?;
            let (mh, mw) = (shape[2], shape[3]);
            let m = &data[best * mh * mw..][..mh * mw];
            if (mw, mh) == (wu, hu) {
                m.to_vec()
            } else {
                resize_bilinear_f32(m, mw, mh, wu, hu, wu, hu)
            }
        };
        Ok((logits, iou[best]))
    }
}

impl Segmenter for SamSegmenter {
    fn name(&self) -> &str {
        match self.version {
            SamVersion::Sam1 => "sam1",
            SamVersion::Sam2 => "sam2",
        }
    }

    fn segment(
        &self,
        frame: &RgbdFrame<'_>,
        prompts: &Prompts,
    ) -> Result<Segmentation, SegmentError> {
        let rgb = frame.rgb_checked("SAM")?;
        let (w, h) = rgb.dimensions();
        prompts.check(w, h)?;
        let emb = self.embedding(rgb)?;
        let (logits, iou) = self.decode(&emb, prompts)?;
        let t = self.opts.mask_threshold;
        let mask = Mask::from_fn(w, h, |x, y| {
            Luma([if logits[(y * w + x) as usize] > t {
                255
            } else {
                0
            }])
        });
        Ok(Segmentation {
            mask,
            confidence: f64::from(iou).clamp(0.0, 1.0),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn longest_side_shapes() {
        assert_eq!(preprocess_shape(720, 1280, 1024), (576, 1024));
        assert_eq!(preprocess_shape(1280, 720, 1024), (1024, 576));
        assert_eq!(preprocess_shape(480, 640, 1024), (768, 1024));
        // 1024 · 333 / 500 = 681.98 → 682
        assert_eq!(preprocess_shape(333, 500, 1024), (682, 1024));
    }

    #[test]
    fn points_labels_and_padding() {
        let p = Prompts {
            positive: vec![[640.0, 360.0]],
            negative: vec![[100.0, 50.0]],
            bbox: None,
        };
        let (c, l) = decoder_points(SamVersion::Sam1, &p, 1280, 720);
        assert_eq!(l, vec![1.0, 0.0, -1.0]);
        assert_eq!(c, vec![[512.0, 288.0], [80.0, 40.0], [0.0, 0.0]]);
        let (c, l) = decoder_points(SamVersion::Sam2, &p, 1280, 720);
        assert_eq!(l, vec![1.0, 0.0]);
        assert_eq!(c[0], [512.0, 512.0]);
        let b = Prompts {
            bbox: Some([100.0, 200.0, 300.0, 400.0]),
            ..p
        };
        let (c, l) = decoder_points(SamVersion::Sam1, &b, 720, 1280);
        assert_eq!(l, vec![1.0, 0.0, 2.0, 3.0]);
        assert_eq!(c[2], [80.0, 160.0]);
        assert_eq!(c[3], [240.0, 320.0]);
    }

    #[test]
    fn select_masks_as_sam_does() {
        let iou = [0.9, 0.5, 0.7, 0.6];
        // One click + padding: the best of the three multimask outputs, never mask 0.
        assert_eq!(choose_mask(SamVersion::Sam1, &iou, 2), 2);
        // Three or more points: the single-mask output.
        assert_eq!(choose_mask(SamVersion::Sam1, &[0.1, 0.5, 0.7, 0.6], 3), 0);
        // SAM 2 (and any other count): the highest predicted IoU.
        assert_eq!(choose_mask(SamVersion::Sam2, &[0.4, 0.8, 0.6], 1), 1);
        assert_eq!(choose_mask(SamVersion::Sam1, &[0.3], 2), 0);
    }

    #[test]
    fn sam1_input_normalises_and_pads() {
        let rgb = RgbImage::from_pixel(1280, 720, image::Rgb([150, 120, 100]));
        let x = sam1_input(&rgb);
        let plane = IMAGE_SIZE * IMAGE_SIZE;
        let v = |c: usize, y: usize, xx: usize| x[c * plane + y * IMAGE_SIZE + xx];
        assert!((v(0, 0, 0) - (150.0 - 123.675) / 58.395).abs() < 1e-6);
        assert!((v(2, 575, 1023) - (100.0 - 103.53) / 57.375).abs() < 1e-6);
        assert_eq!(v(1, 576, 0), 0.0);
        assert_eq!(v(1, 1023, 1023), 0.0);
    }
}
