//! Segment Anything and keypoint prompts over the real ONNX Runtime, with the tiny models of
//! `scripts/make-test-models.py` (the published input/output signatures; see that script for
//! what each computes). Every expectation below follows from the models' closed-form semantics,
//! not from girth's output.
//!
//! Needs ONNX Runtime (`scripts/setup-onnxruntime`, run by scripts/test.sh and .ci/run); without
//! it the model tests skip, except under CI, where they fail.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;

use girth::camera::Camera;
use girth::io::{DepthMap, Mask};
use girth::segment::keypoints::{Detector, DetectorOptions, Layout};
use girth::segment::sam::{SamOptions, SamSegmenter, SamVersion};
use girth::segment::{Prompts, RgbdFrame, SegmentError, Segmenter};
use image::{Rgb, RgbImage};

fn model(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/models")
        .join(name)
}

fn sam(encoder: &str, decoder: &str) -> Option<SamSegmenter> {
    girth::testing::onnxruntime()?;
    Some(
        SamSegmenter::load(&model(encoder), &model(decoder), SamOptions::default())
            .unwrap_or_else(|e| panic!("{encoder} + {decoder}: {e}")),
    )
}

/// The colour SAM sees in the confidence tests.
const COLOUR: [u8; 3] = [150, 120, 100];

struct Frame {
    rgb: RgbImage,
    depth: DepthMap,
    camera: Camera,
}

impl Frame {
    fn new(rgb: RgbImage) -> Self {
        let (w, h) = rgb.dimensions();
        Self {
            depth: DepthMap::from_metres(w, h, vec![0.7; (w * h) as usize]),
            camera: Camera::pinhole(900.0, 900.0, f64::from(w - 1) / 2.0, f64::from(h - 1) / 2.0)
                .unwrap()
                .with_size(w, h),
            rgb,
        }
    }

    fn uniform(w: u32, h: u32) -> Self {
        Self::new(RgbImage::from_pixel(w, h, Rgb(COLOUR)))
    }

    fn view(&self) -> RgbdFrame<'_> {
        RgbdFrame {
            rgb: Some(&self.rgb),
            depth: &self.depth,
            camera: &self.camera,
        }
    }
}

fn points(p: &[[f64; 2]]) -> Prompts {
    Prompts {
        positive: p.to_vec(),
        ..Default::default()
    }
}

/// Centroid (px) and area of a mask.
fn centroid(m: &Mask) -> ([f64; 2], usize) {
    let (mut sx, mut sy, mut n) = (0.0, 0.0, 0usize);
    for (x, y, p) in m.enumerate_pixels() {
        if p.0[0] > 0 {
            sx += f64::from(x);
            sy += f64::from(y);
            n += 1;
        }
    }
    ([sx / n as f64, sy / n as f64], n)
}

/// The mean of the toy encoders' embedding for a uniform image of [`COLOUR`]: every channel is
/// the channel mean of the normalised image, pooled, so the mean is that value times the share
/// of the 1024² input the image covers (SAM 1 pads, SAM 2 stretches).
fn embedding_mean(version: SamVersion, w: u32, h: u32) -> f64 {
    let c = COLOUR.map(f64::from);
    match version {
        SamVersion::Sam1 => {
            let (mean, std) = ([123.675, 116.28, 103.53], [58.395, 57.12, 57.375]);
            let v = (0..3).map(|i| (c[i] - mean[i]) / std[i]).sum::<f64>() / 3.0;
            // The resized short side, 576 of 1024 for 16:9 either way up: 36 of 64 pooled rows.
            let short = (f64::from(w.min(h)) * 1024.0 / f64::from(w.max(h)) + 0.5).floor();
            v * short / 1024.0
        }
        SamVersion::Sam2 => {
            let (mean, std) = ([0.485, 0.456, 0.406], [0.229, 0.224, 0.225]);
            (0..3)
                .map(|i| (c[i] / 255.0 - mean[i]) / std[i])
                .sum::<f64>()
                / 3.0
        }
    }
}

/// The toy disk's centre for a prompt at pixel `x` of an axis scaled by `s` into the model:
/// SAM's prompt encoder puts it at `x·s + 0.5` (model continuous coordinates), which is pixel
/// `x + 0.5/s − 0.5` of the image — SAM's own sub-pixel convention, at most 0.15 px here.
fn disk_centre(x: f64, s: f64) -> f64 {
    x + 0.5 / s - 0.5
}

const FRAMES: [(u32, u32); 2] = [(1280, 720), (720, 1280)];

fn prompts_for(w: u32) -> [[f64; 2]; 2] {
    if w > 1000 {
        [[400.0, 300.0], [900.3, 500.7]]
    } else {
        [[300.0, 900.0], [500.5, 250.25]]
    }
}

#[test]
fn sam1_prompt_gives_a_mask_centred_at_the_pixel_landscape_and_portrait() {
    for enc in ["sam1_encoder.onnx", "sam1_encoder_input_image.onnx"] {
        for dec in [
            "sam1_decoder.onnx",
            "sam1_decoder_multi.onnx",
            "sam1_decoder_masks_only.onnx",
        ] {
            let Some(s) = sam(enc, dec) else { return };
            assert_eq!(s.version(), SamVersion::Sam1);
            assert_eq!(s.name(), "sam1");
            for (w, h) in FRAMES {
                let f = Frame::uniform(w, h);
                let scale = 1024.0 / f64::from(w.max(h));
                for p in prompts_for(w) {
                    let seg = s.segment(&f.view(), &points(&[p])).unwrap();
                    let (c, area) = centroid(&seg.mask);
                    let want = [disk_centre(p[0], scale), disk_centre(p[1], scale)];
                    let err = (c[0] - want[0]).hypot(c[1] - want[1]);
                    let off = (c[0] - p[0]).hypot(c[1] - p[1]);
                    assert!(
                        err < 0.05,
                        "{enc} {dec} {w}×{h} {p:?}: centre {c:?}, want {want:?}"
                    );
                    assert!(
                        off < 0.2,
                        "{enc} {dec} {w}×{h} {p:?}: {off} px from the prompt"
                    );
                    // One click: the single mask, or the best of masks 1–3 (mask 1, radius 100
                    // in the model frame): a disk of radius 100 / scale = 125 px.
                    let r = 100.0 / scale;
                    let disk = std::f64::consts::PI * r * r;
                    assert!(
                        (area as f64 / disk - 1.0).abs() < 0.005,
                        "{dec} {w}×{h}: area {area} vs {disk:.0}"
                    );
                    // Predicted IoU = mean(embedding) + offset 0.5 (single) / 0.6 (mask 1) +
                    // 0.01 for the one padding point: the image reached the encoder normalised
                    // and padded as SAM 1 does it.
                    let off = if dec.contains("multi") { 0.6 } else { 0.5 };
                    let want = embedding_mean(SamVersion::Sam1, w, h) + off + 0.01;
                    assert!(
                        (seg.confidence - want).abs() < 1e-4,
                        "{dec} {w}×{h}: confidence {} vs {want}",
                        seg.confidence
                    );
                }
            }
        }
    }
}

#[test]
fn sam2_prompt_gives_a_mask_centred_at_the_pixel_landscape_and_portrait() {
    for dec in [
        "sam2_decoder.onnx",
        "sam2_decoder_single.onnx",
        "sam2_decoder_orig_size.onnx",
    ] {
        let Some(s) = sam("sam2_encoder.onnx", dec) else {
            return;
        };
        assert_eq!(s.version(), SamVersion::Sam2);
        for (w, h) in FRAMES {
            let f = Frame::uniform(w, h);
            let (sx, sy) = (1024.0 / f64::from(w), 1024.0 / f64::from(h));
            for p in prompts_for(w) {
                let seg = s.segment(&f.view(), &points(&[p])).unwrap();
                let (c, area) = centroid(&seg.mask);
                let want = [disk_centre(p[0], sx), disk_centre(p[1], sy)];
                let err = (c[0] - want[0]).hypot(c[1] - want[1]);
                assert!(
                    err < 0.05,
                    "{dec} {w}×{h} {p:?}: centre {c:?}, want {want:?}"
                );
                assert!((c[0] - p[0]).hypot(c[1] - p[1]) < 0.25);
                // The chosen mask (radius 100 of 50/100/150 by IoU, or the single one) is an
                // ellipse in the image: SAM 2 stretches the frame to 1024².
                let ellipse = std::f64::consts::PI * (100.0 / sx) * (100.0 / sy);
                assert!(
                    (area as f64 / ellipse - 1.0).abs() < 0.005,
                    "{dec} {w}×{h}: area {area} vs {ellipse:.0}"
                );
                // No padding point from girth: SAM 2's export appends its own.
                let off = if dec.contains("single") { 0.5 } else { 0.6 };
                let want = embedding_mean(SamVersion::Sam2, w, h) + off;
                assert!(
                    (seg.confidence - want).abs() < 1e-4,
                    "{dec} {w}×{h}: confidence {} vs {want}",
                    seg.confidence
                );
            }
        }
    }
}

#[test]
fn boxes_negatives_and_the_multimask_choice() {
    for (enc, dec, version) in [
        (
            "sam1_encoder.onnx",
            "sam1_decoder_multi.onnx",
            SamVersion::Sam1,
        ),
        ("sam2_encoder.onnx", "sam2_decoder.onnx", SamVersion::Sam2),
    ] {
        let Some(s) = sam(enc, dec) else { return };
        for (w, h) in FRAMES {
            let f = Frame::uniform(w, h);
            let (sx, sy) = match version {
                SamVersion::Sam1 => {
                    let s = 1024.0 / f64::from(w.max(h));
                    (s, s)
                }
                SamVersion::Sam2 => (1024.0 / f64::from(w), 1024.0 / f64::from(h)),
            };
            let one = s.segment(&f.view(), &points(&[[350.0, 400.0]])).unwrap();
            // A box alone: the disk at the box's centre (the toy's mean of the corners labelled
            // 2 and 3), and for SAM 1 no padding point (0.01 less predicted IoU).
            let b = [200.0, 300.0, 500.0, 500.0];
            let boxed = s
                .segment(
                    &f.view(),
                    &Prompts {
                        bbox: Some(b),
                        ..Default::default()
                    },
                )
                .unwrap();
            let (c, _) = centroid(&boxed.mask);
            let want = [disk_centre(350.0, sx), disk_centre(400.0, sy)];
            assert!(
                (c[0] - want[0]).hypot(c[1] - want[1]) < 0.05,
                "{dec} box: {c:?}"
            );
            let pad = if version == SamVersion::Sam1 {
                0.01
            } else {
                0.0
            };
            assert!(
                (one.confidence - boxed.confidence - pad).abs() < 1e-5,
                "{dec}: {} vs {}",
                one.confidence,
                boxed.confidence
            );
            // A negative point 60 px to the right carves out everything within 40 model px.
            let p = [350.0, 400.0];
            let n = [410.0, 400.0];
            let carved = s
                .segment(
                    &f.view(),
                    &Prompts {
                        positive: vec![p],
                        negative: vec![n],
                        bbox: None,
                    },
                )
                .unwrap();
            let at = |m: &Mask, q: [f64; 2]| m.get_pixel(q[0] as u32, q[1] as u32).0[0];
            assert_eq!(at(&carved.mask, p), 255);
            assert_eq!(at(&carved.mask, n), 0, "{dec}: the negative point's pixel");
            assert_eq!(at(&one.mask, n), 255);
            // Two positive points: the disk at their mean. For SAM 1's 4-mask export three
            // decoder points (with the padding point) select mask 0 (radius 50), as SAM's
            // `select_masks` does; SAM 2 keeps the highest IoU (radius 100).
            let two = s
                .segment(&f.view(), &points(&[[300.0, 400.0], [400.0, 400.0]]))
                .unwrap();
            let (c, area) = centroid(&two.mask);
            assert!((c[0] - disk_centre(350.0, sx)).abs() < 0.05, "{dec}: {c:?}");
            let r_model = if version == SamVersion::Sam1 {
                50.0
            } else {
                100.0
            };
            let want = std::f64::consts::PI * (r_model / sx) * (r_model / sy);
            assert!(
                (area as f64 / want - 1.0).abs() < 0.01,
                "{dec} {w}×{h}: two clicks, area {area} vs {want:.0}"
            );
        }
    }
}

fn textured(w: u32, h: u32, seed: u32) -> RgbImage {
    RgbImage::from_fn(w, h, |x, y| {
        let v = (x * 7 + y * 13 + seed * 31) % 251;
        Rgb([v as u8, (v / 2) as u8, (255 - v) as u8])
    })
}

#[test]
fn embedding_is_cached_per_frame_and_shared_across_threads() {
    let Some(s) = sam("sam1_encoder.onnx", "sam1_decoder.onnx") else {
        return;
    };
    let a = Frame::new(textured(640, 480, 1));
    let b = Frame::new(textured(640, 480, 2));
    let first = s.segment(&a.view(), &points(&[[100.0, 100.0]])).unwrap();
    assert_eq!(s.encoder_runs(), 1);
    let again = s.segment(&a.view(), &points(&[[100.0, 100.0]])).unwrap();
    let other_prompt = s.segment(&a.view(), &points(&[[300.0, 200.0]])).unwrap();
    assert_eq!(s.encoder_runs(), 1, "same frame: decoder only");
    assert_eq!(first, again);
    assert_ne!(first.mask, other_prompt.mask);
    s.segment(&b.view(), &points(&[[100.0, 100.0]])).unwrap();
    assert_eq!(s.encoder_runs(), 2, "a new frame is encoded");
    // The textured frames differ in their mean: so do the predicted IoUs.
    let on_b = s.segment(&b.view(), &points(&[[100.0, 100.0]])).unwrap();
    assert_ne!(first.confidence, on_b.confidence);
    assert_eq!(s.encoder_runs(), 2);

    // Four threads, one new frame: encoded once, every answer the sequential one.
    let s = Arc::new(s);
    let c = Arc::new(Frame::new(textured(640, 480, 3)));
    let handles: Vec<_> = (0..4)
        .map(|i| {
            let (s, c) = (Arc::clone(&s), Arc::clone(&c));
            std::thread::spawn(move || {
                s.segment(&c.view(), &points(&[[100.0 + 50.0 * f64::from(i), 200.0]]))
                    .unwrap()
            })
        })
        .collect();
    let results: Vec<_> = handles.into_iter().map(|h| h.join().unwrap()).collect();
    assert_eq!(s.encoder_runs(), 3);
    for (i, r) in results.iter().enumerate() {
        let seq = s
            .segment(&c.view(), &points(&[[100.0 + 50.0 * i as f64, 200.0]]))
            .unwrap();
        assert_eq!(*r, seq);
    }
    assert_eq!(s.encoder_runs(), 3);
}

#[test]
fn sam_needs_the_colour_image_and_checks_prompts() {
    let Some(s) = sam("sam2_encoder.onnx", "sam2_decoder.onnx") else {
        return;
    };
    let f = Frame::uniform(320, 240);
    let no_rgb = RgbdFrame {
        rgb: None,
        ..f.view()
    };
    let e = s.segment(&no_rgb, &points(&[[10.0, 10.0]])).unwrap_err();
    assert!(e.to_string().contains("colour image"), "{e}");
    let e = s.segment(&f.view(), &points(&[[400.0, 10.0]])).unwrap_err();
    assert!(e.to_string().contains("(400, 10)"), "{e}");
    let e = s
        .segment(
            &f.view(),
            &Prompts {
                bbox: Some([50.0, 50.0, 40.0, 60.0]),
                ..Default::default()
            },
        )
        .unwrap_err();
    assert!(matches!(e, SegmentError::BadBox { .. }), "{e}");
    let e = s.segment(&f.view(), &Prompts::default()).unwrap_err();
    assert!(matches!(e, SegmentError::NoPrompt));
    assert_eq!(
        s.encoder_runs(),
        0,
        "bad prompts fail before the encoder runs"
    );
}

fn load_err(encoder: &Path, decoder: &Path) -> String {
    SamSegmenter::load(encoder, decoder, SamOptions::default())
        .unwrap_err()
        .to_string()
}

#[test]
fn bad_models_name_the_file_and_the_tensor() {
    if girth::testing::onnxruntime().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let garbage = dir.path().join("encoder.onnx");
    std::fs::write(&garbage, b"this is not an ONNX model\n").unwrap();
    let e = load_err(&garbage, &model("sam1_decoder.onnx"));
    assert!(
        e.contains("SAM encoder model") && e.contains(&garbage.display().to_string()),
        "{e}"
    );
    assert!(e.contains("not an ONNX model"), "{e}");
    let missing = dir.path().join("nowhere.onnx");
    let e = load_err(&model("sam1_encoder.onnx"), &missing);
    assert!(
        e.contains("SAM decoder model") && e.contains("nowhere.onnx"),
        "{e}"
    );

    let e = load_err(
        &model("sam1_encoder.onnx"),
        &model("bad_decoder_names.onnx"),
    );
    assert!(
        e.contains("bad_decoder_names.onnx") && e.contains("input `point_coords` is missing"),
        "{e}"
    );
    assert!(e.contains("`coords`"), "lists the model's inputs: {e}");
    let e = load_err(
        &model("bad_encoder_shape.onnx"),
        &model("sam1_decoder.onnx"),
    );
    assert!(
        e.contains("bad_encoder_shape.onnx")
            && e.contains("input `x` has shape [1,3,512,512], expected [1,3,1024,1024]"),
        "{e}"
    );
    let e = load_err(
        &model("sam1_encoder.onnx"),
        &model("bad_decoder_outputs.onnx"),
    );
    assert!(e.contains("output `iou_predictions` is missing"), "{e}");
    // Mixed versions and swapped files.
    let e = load_err(&model("sam2_encoder.onnx"), &model("sam1_decoder.onnx"));
    assert!(e.contains("SAM 2 encoder") && e.contains("SAM 1"), "{e}");
    let e = load_err(&model("sam1_encoder.onnx"), &model("sam2_decoder.onnx"));
    assert!(e.contains("SAM 1 encoder") && e.contains("SAM 2"), "{e}");
    let e = load_err(&model("sam1_decoder.onnx"), &model("sam1_decoder.onnx"));
    assert!(
        e.contains("SAM encoder model") && e.contains("6 inputs"),
        "{e}"
    );
    let e = load_err(&model("sam1_encoder.onnx"), &model("yolov8_pose.onnx"));
    assert!(e.contains("orig_im_size") && e.contains("`images`"), "{e}");
    let e = Detector::load(&model("bad_yolo_nms.onnx"), DetectorOptions::default()).unwrap_err();
    let e = e.to_string();
    assert!(
        e.contains("bad_yolo_nms.onnx")
            && e.contains("output `output0` has 300 rows")
            && e.contains("nms=True"),
        "{e}"
    );
    let e = Detector::load(&model("sam1_decoder.onnx"), DetectorOptions::default()).unwrap_err();
    assert!(
        e.to_string().contains("keypoint model") && e.to_string().contains("6 inputs"),
        "{e}"
    );
}

/// A dark frame with a red rectangle (object A: red > 0.9 for the toy YOLO) and a green one
/// (object B), given as `[x0, y0, x1, y1)` pixel ranges.
fn two_objects(w: u32, h: u32, a: [u32; 4], b: [u32; 4]) -> RgbImage {
    RgbImage::from_fn(w, h, |x, y| {
        let inside = |r: [u32; 4]| x >= r[0] && x < r[2] && y >= r[1] && y < r[3];
        if inside(a) {
            Rgb([255, 0, 0])
        } else if inside(b) {
            Rgb([0, 255, 0])
        } else {
            Rgb([20, 20, 20])
        }
    })
}

#[test]
fn pose_detections_come_back_in_image_pixels() {
    if girth::testing::onnxruntime().is_none() {
        return;
    }
    let det = Detector::load(&model("yolov8_pose.onnx"), DetectorOptions::default()).unwrap();
    assert_eq!(
        det.layout(),
        Layout::Pose {
            classes: 1,
            keypoints: 4,
            dims: 3
        }
    );
    // Rectangles on even pixels: the 2× letterbox shrink is exact, so are the detections.
    for (w, h, a, b) in [
        (1280, 720, [300, 200, 420, 280], [800, 400, 880, 460]),
        (720, 1280, [100, 300, 220, 380], [400, 900, 480, 960]),
    ] {
        let d = det.detect(&two_objects(w, h, a, b)).unwrap();
        // The duplicate (IoU 0.94 with A) is suppressed, the 0.05 anchor filtered.
        assert_eq!(d.len(), 2, "{w}×{h}: {d:?}");
        assert_eq!(d[0].score as f32, 0.9);
        assert_eq!(d[1].score as f32, 0.7);
        for (det, r) in [(&d[0], a), (&d[1], b)] {
            // Pixel edges x0 … x1 are girth coordinates x0 − 0.5 … x1 − 0.5.
            let want = r.map(|v| f64::from(v) - 0.5);
            for i in 0..4 {
                assert!(
                    (det.bbox[i] - want[i]).abs() < 1e-3,
                    "{w}×{h}: {:?} vs {want:?}",
                    det.bbox
                );
            }
            let (cx, cy) = ((want[0] + want[2]) / 2.0, (want[1] + want[3]) / 2.0);
            let (qw, qh) = ((want[2] - want[0]) / 4.0, (want[3] - want[1]) / 4.0);
            let kp: Vec<[f64; 2]> = det.keypoints.iter().map(|k| k.xy).collect();
            let want_kp = [[cx - qw, cy], [cx + qw, cy], [cx, cy - qh], [cx, cy + qh]];
            for (g, w_) in kp.iter().zip(want_kp) {
                assert!(
                    (g[0] - w_[0]).abs() < 1e-3 && (g[1] - w_[1]).abs() < 1e-3,
                    "{kp:?}"
                );
            }
            // The fourth keypoint (visibility 0.2) is no prompt.
            let p = det.prompts(0.5, w, h);
            assert_eq!(p.positive.len(), 3);
            assert_eq!(p.bbox, Some(det.bbox));
        }
        // Rectangles off the even grid: blurred by the shrink, within 2 px.
        let a2 = [a[0] + 1, a[1] + 1, a[2] + 1, a[3] + 1];
        let d = det.detect(&two_objects(w, h, a2, b)).unwrap();
        for i in 0..4 {
            let want = f64::from(a2[i]) - 0.5;
            assert!(
                (d[0].bbox[i] - want).abs() <= 2.0,
                "{:?} vs {a2:?}",
                d[0].bbox
            );
        }
    }
    // Without object B, its anchor's score is 0: one detection.
    let d = det
        .detect(&two_objects(1280, 720, [300, 200, 420, 280], [0, 0, 0, 0]))
        .unwrap();
    assert_eq!(d.len(), 1);
}

#[test]
fn detection_model_gives_box_prompts_per_class() {
    if girth::testing::onnxruntime().is_none() {
        return;
    }
    let det = Detector::load(&model("yolov8_det.onnx"), DetectorOptions::default()).unwrap();
    assert_eq!(det.layout(), Layout::Detect { classes: 2 });
    let (a, b) = ([300, 200, 420, 280], [800, 400, 880, 460]);
    let d = det.detect(&two_objects(1280, 720, a, b)).unwrap();
    assert_eq!(d.len(), 2, "{d:?}");
    assert_eq!((d[0].class, d[1].class), (0, 1));
    assert!(d[0].keypoints.is_empty());
    let p = d[1].prompts(0.5, 1280, 720);
    assert!(p.positive.is_empty());
    assert_eq!(p.bbox, Some(b.map(|v| f64::from(v) - 0.5)));
}

// ------------------------------------------------------------------------------------ the CLI

fn girth() -> Command {
    Command::new(env!("CARGO_BIN_EXE_girth"))
}

/// Writes a frame's colour image, 16-bit depth (flat, 0.7 m) and intrinsics into `dir`.
fn write_frame(dir: &Path, rgb: &RgbImage) -> [PathBuf; 3] {
    let (w, h) = rgb.dimensions();
    let paths = [
        dir.join("rgb.png"),
        dir.join("depth.png"),
        dir.join("k.json"),
    ];
    rgb.save(&paths[0]).unwrap();
    let depth = DepthMap::from_metres(w, h, vec![0.7; (w * h) as usize]);
    girth::io::save_depth_png(&depth, &paths[1], 0.001).unwrap();
    let k = serde_json::json!({
        "fx": 900.0, "fy": 900.0, "cx": f64::from(w - 1) / 2.0, "cy": f64::from(h - 1) / 2.0,
        "dist": [0.0, 0.0, 0.0, 0.0, 0.0], "width": w, "height": h,
    });
    std::fs::write(&paths[2], k.to_string()).unwrap();
    paths
}

fn frame_args(p: &[PathBuf; 3]) -> Vec<String> {
    vec![
        "--rgb".into(),
        p[0].display().to_string(),
        "--depth".into(),
        p[1].display().to_string(),
        "--intrinsics".into(),
        p[2].display().to_string(),
    ]
}

fn sam_args(enc: &str, dec: &str) -> Vec<String> {
    vec![
        "--segmenter".into(),
        "sam".into(),
        "--sam-encoder".into(),
        model(enc).display().to_string(),
        "--sam-decoder".into(),
        model(dec).display().to_string(),
    ]
}

#[test]
fn cli_segment_with_sam_and_with_keypoints_all() {
    let Some(lib) = girth::testing::onnxruntime() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = ([300, 200, 420, 280], [800, 400, 880, 460]);
    let files = write_frame(dir.path(), &two_objects(1280, 720, a, b));
    let out = dir.path().join("mask.png");
    let json = dir.path().join("mask.json");
    let run = girth()
        .env("ORT_DYLIB_PATH", &lib)
        .args(["segment", "--prompt", "640,360"])
        .args(frame_args(&files))
        .args(sam_args("sam1_encoder.onnx", "sam1_decoder.onnx"))
        .args([
            "--out".as_ref(),
            out.as_os_str(),
            "--json".as_ref(),
            json.as_os_str(),
        ])
        .args(["--overlay".as_ref(), dir.path().join("o.png").as_os_str()])
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let mask = image::open(&out).unwrap().to_luma8();
    let (c, area) = centroid(&mask);
    assert!(
        (c[0] - 640.0).abs() < 0.2 && (c[1] - 360.0).abs() < 0.2,
        "{c:?}"
    );
    let j: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(j["segmenter"], "sam1");
    assert_eq!(j["mask_area_px"].as_u64().unwrap() as usize, area);
    let deepest = &j["deepest_px"];
    assert!(
        (deepest[0].as_f64().unwrap() - 640.0).abs() <= 1.0,
        "{deepest}"
    );

    // Every object the pose model finds, segmented by SAM 2 from its keypoints and box.
    let inst = dir.path().join("instances.png");
    let run = girth()
        .env("ORT_DYLIB_PATH", &lib)
        .args(["segment", "--all", "--keypoints"])
        .arg(model("yolov8_pose.onnx"))
        .args(frame_args(&files))
        .args(sam_args("sam2_encoder.onnx", "sam2_decoder.onnx"))
        .args([
            "--out".as_ref(),
            inst.as_os_str(),
            "--json".as_ref(),
            "-".as_ref(),
        ])
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let objects = j["objects"].as_array().unwrap();
    assert_eq!(objects.len(), 2, "{j}");
    let map = image::open(&inst).unwrap().to_luma16();
    for (o, r) in objects.iter().zip([a, b]) {
        // The toy decoder's disk sits at the mean of the three visible keypoints:
        // (cx, cy − h/12) of the rectangle.
        let r = r.map(|v| f64::from(v) - 0.5);
        let want = [
            (r[0] + r[2]) / 2.0,
            (r[1] + r[3]) / 2.0 - (r[3] - r[1]) / 12.0,
        ];
        let id = o["id"].as_u64().unwrap() as u16;
        let m = Mask::from_fn(1280, 720, |x, y| {
            image::Luma([if map.get_pixel(x, y).0[0] == id {
                255
            } else {
                0
            }])
        });
        let (c, area) = centroid(&m);
        assert_eq!(o["area_px"].as_u64().unwrap() as usize, area);
        assert!(
            (c[0] - want[0]).hypot(c[1] - want[1]) < 0.3,
            "{c:?} vs {want:?}"
        );
        let d = &o["deepest_px"];
        let dd = (d[0].as_f64().unwrap() - want[0]).hypot(d[1].as_f64().unwrap() - want[1]);
        assert!(dd <= 1.5, "deepest {d} vs {want:?}");
    }
}

#[test]
fn cli_measure_and_grasp_take_the_sam_flags_and_variables() {
    let Some(lib) = girth::testing::onnxruntime() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let files = write_frame(dir.path(), &textured(1280, 720, 4));
    let json = dir.path().join("g.json");
    let gripper = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("grippers/franka_hand.urdf");
    // The models from GIRTH_SAM_ENCODER / GIRTH_SAM_DECODER.
    let run = girth()
        .env("ORT_DYLIB_PATH", &lib)
        .env("GIRTH_SAM_ENCODER", model("sam1_encoder.onnx"))
        .env("GIRTH_SAM_DECODER", model("sam1_decoder.onnx"))
        .args([
            "grasp",
            "--prompt",
            "640,360",
            "--segmenter",
            "sam",
            "--gripper",
        ])
        .arg(&gripper)
        .args(frame_args(&files))
        .args(["--json".as_ref(), json.as_os_str()])
        .output()
        .unwrap();
    assert!(
        matches!(run.status.code(), Some(0 | 1)),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(j["object"]["source"], "sam1");
    // The disk of radius 125 px.
    let area = j["object"]["mask_area_px"].as_f64().unwrap();
    let disk = std::f64::consts::PI * 125.0 * 125.0;
    assert!((area / disk - 1.0).abs() < 0.005, "{area}");
    assert!(j["object"]["mask_confidence"].as_f64().is_some());

    let mj = dir.path().join("m.json");
    let run = girth()
        .env("ORT_DYLIB_PATH", &lib)
        .args(["measure", "--prompt", "640,360", "--mode", "general"])
        .args([
            "--depth".as_ref(),
            files[1].as_os_str(),
            "--rgb".as_ref(),
            files[0].as_os_str(),
        ])
        .args([
            "--intrinsics".as_ref(),
            files[2].as_os_str(),
            "--json".as_ref(),
            mj.as_os_str(),
        ])
        .args(sam_args("sam2_encoder.onnx", "sam2_decoder.onnx"))
        .args(["--no-section-correction"])
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    // SAM 2's disk of radius 100 in the model frame is an ellipse of half-axes 125 × 70.3 px in
    // the image; on a plane at 0.7 m seen with f = 900 px the segments across it are at most
    // one of its two diameters long, 250 · 0.7 / 900 or 140.6 · 0.7 / 900 m (whichever axis the
    // measuring core takes for the skeleton; the ellipse is symmetric about both). Measured
    // 0.3 % off; 1 % allowed (one pixel of 250).
    let m: serde_json::Value = serde_json::from_slice(&std::fs::read(&mj).unwrap()).unwrap();
    let widest = m["diameters_m"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|v| v.as_f64())
        .fold(0.0, f64::max);
    let near = |d: f64| (widest / d - 1.0).abs() < 0.01;
    assert!(
        near(250.0 * 0.7 / 900.0) || near(2.0 * 100.0 * 720.0 / 1024.0 * 0.7 / 900.0),
        "widest segment {widest} m"
    );
}

#[test]
fn cli_without_onnx_runtime_says_how_to_get_it() {
    let dir = tempfile::tempdir().unwrap();
    let files = write_frame(dir.path(), &textured(320, 240, 5));
    let out = dir.path().join("m.png");
    for (var, want) in [
        (None, "ORT_DYLIB_PATH is not set"),
        (
            Some("/nonexistent/libonnxruntime.so.1.32.0"),
            "is not a file",
        ),
    ] {
        let mut cmd = girth();
        cmd.env_remove("ORT_DYLIB_PATH");
        if let Some(v) = var {
            cmd.env("ORT_DYLIB_PATH", v);
        }
        let run = cmd
            .args(["segment", "--prompt", "100,100"])
            .args(frame_args(&files))
            .args(sam_args("sam1_encoder.onnx", "sam1_decoder.onnx"))
            .args(["--out".as_ref(), out.as_os_str()])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{err}");
        assert!(
            err.contains(want) && err.contains("scripts/setup-onnxruntime"),
            "{err}"
        );
        assert!(!err.contains("panicked"), "{err}");
        assert!(!out.exists(), "nothing written");
    }
    // The rgbd segmenter needs no library: on this frame (one plane, nothing on it) it
    // answers that the prompt is on the support, not that ONNX Runtime is missing.
    let run = girth()
        .env_remove("ORT_DYLIB_PATH")
        .args(["segment", "--prompt", "100,100"])
        .args(frame_args(&files))
        .args(["--out".as_ref(), out.as_os_str()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{err}");
    assert!(
        err.contains("lies on the support") && !err.contains("ONNX"),
        "{err}"
    );
    // Flag errors: SAM paths without --segmenter sam, and sam without its models.
    let run = girth()
        .args(["segment", "--prompt", "100,100", "--sam-encoder", "e.onnx"])
        .args(frame_args(&files))
        .args(["--out".as_ref(), out.as_os_str()])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&run.stderr).contains("--sam-encoder needs --segmenter sam"));
    let run = girth()
        .env_remove("GIRTH_SAM_ENCODER")
        .args(["segment", "--prompt", "100,100", "--segmenter", "sam"])
        .args(frame_args(&files))
        .args(["--out".as_ref(), out.as_os_str()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains("--sam-encoder E.onnx (or GIRTH_SAM_ENCODER)"),
        "{err}"
    );
}
