//! The embedded RGB-D segmenter (`segment::rgbd`): on analytic frames (a box on a tilted floor,
//! truth by construction) and on generated bins against the generator's instance masks, issue
//! 12's one-click protocol.

use std::path::PathBuf;
use std::sync::OnceLock;

use girth::camera::Camera;
use girth::eval::clicks::{click_study, quantile};
use girth::eval::frame_list;
use girth::io::DepthMap;
use girth::scene::generate::{SceneSpec, generate};
use girth::segment::rgbd::RgbdSegmenter;
use girth::segment::{Prompts, RgbdFrame, SegmentError, Segmenter};

/// 320 × 240 px, f = 300 px: a floor tilted 20° about x at 0.7 m on the optical axis, a 60 × 40
/// px box top 8 cm above it (parallel to it), a cylinder-free world: the truth mask is the set
/// of pixels whose ray hits the box top first.
fn box_on_floor(hole: bool) -> (DepthMap, Camera, Vec<bool>) {
    let (w, h) = (320u32, 240u32);
    let camera = Camera::pinhole(300.0, 300.0, 159.5, 119.5)
        .unwrap()
        .with_size(w, h);
    let tilt = 20f64.to_radians();
    // Floor: points p with n·p = d, n = (0, −sin t, −cos t) towards the camera... written as
    // z = z0 + y·tan t along each ray.
    let (n, d0) = ([0.0, -tilt.sin(), -tilt.cos()], -0.7 * tilt.cos());
    let mut depth = vec![0f32; (w * h) as usize];
    let mut truth = vec![false; (w * h) as usize];
    for y in 0..h {
        for x in 0..w {
            let r = [
                (f64::from(x) - 159.5) / 300.0,
                (f64::from(y) - 119.5) / 300.0,
                1.0,
            ];
            let along = |d: f64| d / (n[0] * r[0] + n[1] * r[1] + n[2] * r[2]);
            let z_floor = along(d0);
            // The box top: the floor plane moved 8 cm towards the camera, within its footprint.
            let z_top = along(d0 + 0.08);
            let on_top = (120..180).contains(&x) && (100..140).contains(&y);
            let k = (y * w + x) as usize;
            depth[k] = if on_top { z_top } else { z_floor } as f32;
            truth[k] = on_top;
            if hole && (145..150).contains(&x) && (115..120).contains(&y) {
                depth[k] = 0.0; // a specular hole inside the box top
            }
        }
    }
    (DepthMap::from_metres(w, h, depth), camera, truth)
}

fn iou(mask: &image::GrayImage, truth: &[bool]) -> f64 {
    let (mut i, mut u) = (0usize, 0usize);
    for (p, t) in mask.pixels().zip(truth) {
        let p = p.0[0] > 0;
        i += usize::from(p && *t);
        u += usize::from(p || *t);
    }
    i as f64 / u.max(1) as f64
}

fn click(depth: &DepthMap, camera: &Camera, p: [f64; 2]) -> Result<f64, SegmentError> {
    let frame = RgbdFrame {
        rgb: None,
        depth,
        camera,
    };
    let prompts = Prompts {
        positive: vec![p],
        ..Prompts::default()
    };
    RgbdSegmenter::default()
        .segment(&frame, &prompts)
        .map(|s| s.confidence)
}

#[test]
fn rgbd_box_on_a_tilted_floor_is_the_box_and_the_floor_is_support() {
    for hole in [false, true] {
        let (depth, camera, truth) = box_on_floor(hole);
        let frame = RgbdFrame {
            rgb: None,
            depth: &depth,
            camera: &camera,
        };
        let seg = RgbdSegmenter::default();
        let s = seg
            .segment(
                &frame,
                &Prompts {
                    positive: vec![[150.0, 120.0]],
                    ..Prompts::default()
                },
            )
            .unwrap();
        // The box top's outline is a depth jump all round: the mask is the box top up to the
        // pixels the fill splits (a one-pixel band at most), hole included.
        let v = iou(&s.mask, &truth);
        let area = s.mask.pixels().filter(|p| p.0[0] > 0).count();
        let (mut x0, mut y0, mut x1, mut y1) = (u32::MAX, u32::MAX, 0, 0);
        for (x, y, p) in s.mask.enumerate_pixels() {
            if p.0[0] > 0 {
                (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
            }
        }
        assert!(
            v >= 0.95,
            "hole {hole}: IoU {v}, area {area}, box {x0},{y0}-{x1},{y1}"
        );
        assert!(s.confidence >= 0.99, "{}", s.confidence);
        let a = seg.analysis(&depth, &camera).unwrap();
        assert!(a.planes.iter().any(|p| p.support), "{:?}", a.planes);
        // Whole-bin mode finds the box and only the box.
        let bin = seg.segment_all(&frame).unwrap();
        assert_eq!(bin.objects.len(), 1, "{:?}", bin.objects);
        assert!(iou(&bin.mask(1), &truth) >= 0.95);
        let [x, y] = bin.objects[0].deepest_px;
        // The box top's deepest pixels are its midline, 20 px from the long sides.
        assert!(
            (139..=160).contains(&x) && (118..=121).contains(&y),
            "{x},{y}"
        );
    }
}

#[test]
fn rgbd_bad_prompts_are_errors_that_say_why() {
    let (depth, camera, _) = box_on_floor(false);
    let e = click(&depth, &camera, [20.0, 20.0]).unwrap_err();
    assert!(matches!(e, SegmentError::OnSupport { .. }), "{e}");
    assert!(e.to_string().contains("support"), "{e}");
    let e = click(&depth, &camera, [400.0, 20.0]).unwrap_err();
    assert!(e.to_string().contains("outside"), "{e}");
    let e = click(&depth, &camera, [f64::NAN, 20.0]).unwrap_err();
    assert!(matches!(e, SegmentError::PromptOutside { .. }), "{e}");
    let empty = DepthMap::empty(320, 240);
    let e = click(&empty, &camera, [150.0, 120.0]).unwrap_err();
    assert!(e.to_string().contains("no valid depth"), "{e}");
    // Degenerate frames: no panic.
    for (w, h) in [(1u32, 1u32), (2, 300), (300, 2)] {
        let d = DepthMap::from_metres(w, h, vec![0.7; (w * h) as usize]);
        let cam = Camera::pinhole(300.0, 300.0, 0.0, 0.0)
            .unwrap()
            .with_size(w, h);
        let _ = click(&d, &cam, [0.0, 0.0]);
        let frame = RgbdFrame {
            rgb: None,
            depth: &d,
            camera: &cam,
        };
        assert!(RgbdSegmenter::default().segment_all(&frame).is_ok());
    }
}

/// Four generated bins (D415, the generator's default spec) at seed 7000: a CI seed, neither
/// the development seeds (5000–5999) nor the held-out ones the README reports (9000+).
fn bins() -> &'static (tempfile::TempDir, PathBuf) {
    static BINS: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    BINS.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        generate(dir.path(), 4, 7000, &SceneSpec::default()).unwrap();
        let p = dir.path().to_path_buf();
        (dir, p)
    })
}

#[test]
fn rgbd_one_click_per_object_on_generated_bins() {
    let seg = RgbdSegmenter::default();
    let mut all = Vec::new();
    for f in frame_list(&bins().1).unwrap() {
        all.extend(
            click_study(&f.dir, &f.timestamp, &seg, Some(&seg))
                .unwrap()
                .0,
        );
    }
    // Measured on these 24 objects: median IoU 0.907, 91.7 % (22) at ≥ 0.70, with the negative
    // click median 0.907, whole-bin mode 22 of 24 matched at IoU ≥ 0.7 (the analysis on the
    // 2 px grid; before it, with barriers and segments at full resolution: 0.917, 22, 0.917,
    // 22). The bounds leave a margin of about 0.05 on the median and two objects on the counts.
    assert!(all.len() >= 20, "{} objects", all.len());
    let ious: Vec<f64> = all.iter().map(|o| o.iou).collect();
    let neg: Vec<f64> = all.iter().filter_map(|o| o.iou_negative).collect();
    let median = quantile(&ious, 0.5).unwrap();
    let share = ious.iter().filter(|v| **v >= 0.7).count() as f64 / ious.len() as f64;
    let matched = all
        .iter()
        .filter(|o| o.iou_all.is_some_and(|v| v >= 0.7))
        .count() as f64
        / all.len() as f64;
    let report = format!(
        "median {median:.3}, ≥ 0.70 {:.1} %, negative median {:.3}, --all {:.1} %",
        100.0 * share,
        quantile(&neg, 0.5).unwrap(),
        100.0 * matched
    );
    assert!(median >= 0.86, "{report}");
    assert!(share >= 0.83, "{report}");
    assert!(quantile(&neg, 0.5).unwrap() >= median - 0.02, "{report}");
    assert!(matched >= 0.83, "{report}");
    assert!(
        all.iter().all(|o| o.error.is_none()),
        "{:?}",
        all.iter()
            .filter_map(|o| o.error.as_ref())
            .collect::<Vec<_>>()
    );
}

#[test]
fn rgbd_cli_segment_all_and_grasp_all() {
    let f = &frame_list(&bins().1).unwrap()[0];
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("inst.png");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_girth"))
        .args(["segment", "--all", "--json", "-", "--scene"])
        .arg(&f.dir)
        .args(["--frame", &f.timestamp, "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let objects = j["objects"].as_array().unwrap();
    assert!(!objects.is_empty());
    let map = image::open(&out).unwrap().into_luma16();
    for o in objects {
        let id = o["id"].as_u64().unwrap() as u16;
        let area = map.pixels().filter(|p| p.0[0] == id).count();
        assert_eq!(area as u64, o["area_px"].as_u64().unwrap());
        let d = &o["deepest_px"];
        let (x, y) = (d[0].as_u64().unwrap() as u32, d[1].as_u64().unwrap() as u32);
        assert_eq!(map.get_pixel(x, y).0[0], id);
    }
    // Whole-bin grasping: objects by their best grasp's score, each with its instance id.
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_girth"))
        .args([
            "grasp",
            "--all",
            "--json",
            "-",
            "--gripper",
            "grippers/franka_hand.urdf",
        ])
        .arg("--scene")
        .arg(&f.dir)
        .args(["--frame", &f.timestamp])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(matches!(run.status.code(), Some(0 | 1)), "{err}");
    let j: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let best: Vec<f64> = j["objects"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| o["grasps"][0]["score"].as_f64().unwrap())
        .collect();
    assert!(best.windows(2).all(|w| w[0] >= w[1]), "{best:?}");
    let ids = objects.len() as u64;
    for o in j["objects"]
        .as_array()
        .unwrap()
        .iter()
        .chain(j["skipped"].as_array().unwrap())
    {
        assert!(
            (1..=ids).contains(&o["instance_id"].as_u64().unwrap()),
            "{o}"
        );
    }
    // --all with a one-object flag is refused.
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_girth"))
        .args([
            "grasp",
            "--all",
            "--explain",
            "1",
            "--gripper",
            "grippers/franka_hand.urdf",
        ])
        .arg("--scene")
        .arg(&f.dir)
        .args(["--frame", &f.timestamp])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{err}");
    assert!(err.contains("for one object"), "{err}");
}
