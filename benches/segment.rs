//! Segment Anything and keypoint prompts on a 1280×720 frame with the tiny models of
//! `tests/models/` (the published signatures, toy graphs): what this measures is girth's own
//! cost around a model — preprocessing (resize, normalise), tensor hand-over to ONNX Runtime,
//! the prompt transform, post-processing (upsampling, threshold) — plus ONNX Runtime's fixed
//! per-run overhead, not the cost of a real SAM network, which adds its encoder (once per frame)
//! and decoder (per prompt) on top.
//!
//! The embedded `rgbd` segmenter on a generated 1280×720 bin (seed 9000's first scene): a
//! prompt on a new frame (the whole analysis: normals, planes, segments), a prompt on a frame
//! already analysed (the cache), and whole-bin mode on a new frame.
//!
//! `scripts/setup-onnxruntime` first (or set ORT_DYLIB_PATH; the rgbd benches need nothing),
//! then `cargo bench --bench segment`

use criterion::{Criterion, criterion_group, criterion_main};
use girth::camera::Camera;
use girth::io::DepthMap;
use girth::segment::keypoints::{Detector, DetectorOptions};
use girth::segment::sam::{SamOptions, SamSegmenter, sam1_input, sam2_input};
use girth::segment::{Prompts, RgbdFrame, Segmenter};
use image::{Rgb, RgbImage};
use std::path::PathBuf;

fn model(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/models")
        .join(name)
}

fn image(seed: u32) -> RgbImage {
    RgbImage::from_fn(1280, 720, |x, y| {
        let v = (x * 7 + y * 13 + seed * 31) % 251;
        Rgb([v as u8, (v / 2) as u8, (255 - v) as u8])
    })
}

fn bench_rgbd(c: &mut Criterion) {
    use girth::io::clubs::{CalibrationSource, load_frame};
    use girth::segment::instances::deepest_point;
    use girth::segment::rgbd::RgbdSegmenter;
    let dir = tempfile::tempdir().unwrap();
    girth::scene::generate::generate(
        dir.path(),
        1,
        9000,
        &girth::scene::generate::SceneSpec::default(),
    )
    .unwrap();
    let f = &girth::eval::frame_list(dir.path()).unwrap()[0];
    let fr = load_frame(&f.dir, &f.timestamp, &CalibrationSource::Presets).unwrap();
    let frame = RgbdFrame {
        rgb: Some(&fr.rgb),
        depth: &fr.depth,
        camera: &fr.camera,
    };
    // The first object's deepest pixel.
    let inst =
        girth::io::clubs::load_instances(&fr.paths.instances, fr.depth.width(), fr.depth.height())
            .unwrap();
    let id = fr.truth.as_ref().unwrap().objects[0].id;
    let [x, y] = deepest_point(&girth::io::clubs::instance_mask(&inst, id)).unwrap();
    let prompt = Prompts {
        positive: vec![[f64::from(x), f64::from(y)]],
        ..Default::default()
    };
    let mut g = c.benchmark_group("rgbd");
    g.sample_size(10);
    g.bench_function("new_frame_prompt_1280x720", |bch| {
        bch.iter(|| RgbdSegmenter::default().segment(&frame, &prompt).unwrap())
    });
    let s = RgbdSegmenter::default();
    s.segment(&frame, &prompt).unwrap();
    g.bench_function("cached_frame_prompt_1280x720", |bch| {
        bch.iter(|| s.segment(&frame, &prompt).unwrap())
    });
    g.bench_function("all_new_frame_1280x720", |bch| {
        bch.iter(|| RgbdSegmenter::default().segment_all(&frame).unwrap())
    });
    g.finish();
}

fn bench(c: &mut Criterion) {
    bench_rgbd(c);
    let (a, b) = (image(1), image(2));
    c.bench_function("sam1_preprocess_1280x720", |bch| {
        bch.iter(|| sam1_input(std::hint::black_box(&a)))
    });
    c.bench_function("sam2_preprocess_1280x720", |bch| {
        bch.iter(|| sam2_input(std::hint::black_box(&a)))
    });
    if girth::testing::onnxruntime().is_none() {
        return;
    }
    let depth = DepthMap::from_metres(1280, 720, vec![0.7; 1280 * 720]);
    let camera = Camera::pinhole(900.0, 900.0, 639.5, 359.5)
        .unwrap()
        .with_size(1280, 720);
    let frame = |rgb| RgbdFrame {
        rgb: Some(rgb),
        depth: &depth,
        camera: &camera,
    };
    let (fa, fb) = (frame(&a), frame(&b));
    let prompt = Prompts {
        positive: vec![[640.0, 360.0]],
        ..Default::default()
    };
    for (name, enc, dec) in [
        ("sam1", "sam1_encoder.onnx", "sam1_decoder.onnx"),
        ("sam2", "sam2_encoder.onnx", "sam2_decoder.onnx"),
    ] {
        let threads = SamOptions {
            threads: Some(2),
            ..SamOptions::default()
        };
        let s = SamSegmenter::load(&model(enc), &model(dec), threads).unwrap();
        // Alternating two frames: every call encodes (the cache holds the last frame).
        let mut flip = false;
        c.bench_function(&format!("{name}_new_frame_prompt_1280x720"), |bch| {
            bch.iter(|| {
                flip = !flip;
                s.segment(if flip { &fa } else { &fb }, &prompt).unwrap()
            })
        });
        s.segment(&fa, &prompt).unwrap();
        c.bench_function(&format!("{name}_cached_frame_prompt_1280x720"), |bch| {
            bch.iter(|| s.segment(&fa, &prompt).unwrap())
        });
    }
    let det = Detector::load(
        &model("yolov8_pose.onnx"),
        DetectorOptions {
            threads: Some(2),
            ..DetectorOptions::default()
        },
    )
    .unwrap();
    c.bench_function("yolov8_pose_detect_1280x720", |bch| {
        bch.iter(|| det.detect(std::hint::black_box(&a)).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
