//! Bad input, as a new user gives it, is an error naming the file, field or flag at fault (or a
//! named warning), never a panic or a silent wrong answer: one test per reproducer of issue 11.

use std::path::Path;
use std::process::{Command, Output};

use girth::camera::Camera;
use girth::io::clubs::{CalibrationSource, load_frame};
use girth::io::{DepthMap, DepthRange, load_mask_png, save_depth_png};
use girth::measure::{MeasureOptions, measure};
use girth::testing::analytic::cylinder_case;
use image::{ImageBuffer, Luma, RgbImage, Rgba, RgbaImage};

fn girth(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_girth"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// The 30 mm cylinder case on disk: mask, depth (0.1 mm units), intrinsics.
fn write_case(dir: &Path) -> [String; 3] {
    let case = cylinder_case(30.0);
    let r = case.render();
    r.mask.save(dir.join("mask.png")).unwrap();
    save_depth_png(&r.depth, &dir.join("depth.png"), 1e-4).unwrap();
    std::fs::write(dir.join("k.json"), case.camera.to_json().to_string()).unwrap();
    ["mask.png", "depth.png", "k.json"].map(|f| dir.join(f).to_string_lossy().into_owned())
}

fn measure_args<'a>(files: &'a [String; 3], k: &'a str) -> Vec<&'a str> {
    vec![
        "measure",
        "--mask",
        &files[0],
        "--depth",
        &files[1],
        "--intrinsics",
        k,
        "--depth-scale",
        "0.0001",
    ]
}

#[test]
fn robust_inputs_negative_numbers_to_flags_name_the_flag_and_the_form() {
    let dir = tempfile::tempdir().unwrap();
    let f = write_case(dir.path());
    let mut args = measure_args(&f, &f[2]);
    args.extend(["--stride", "-1"]);
    let o = girth(&args);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("`--stride -1`") && stderr(&o).contains("`--stride=-1`"),
        "{}",
        stderr(&o)
    );
    // A negative prompt: the form, and then the prompt is refused as outside the image.
    let base = [
        "measure",
        "--depth",
        &f[1],
        "--intrinsics",
        &f[2],
        "--depth-scale",
        "0.0001",
    ];
    let o = girth(&[&base[..], &["--prompt", "-5,10"]].concat());
    assert!(stderr(&o).contains("`--prompt=-5,10`"), "{}", stderr(&o));
    let o = girth(&[&base[..], &["--prompt=-5,10"]].concat());
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("outside the 1280×720 image"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn robust_inputs_nan_in_intrinsics_json_names_the_field() {
    for (text, field) in [
        (
            r#"{"fx": 920, "fy": NaN, "cx": 639.5, "cy": 359.5}"#,
            "`fy` is NaN",
        ),
        (
            r#"{"fx": 920, "fy": 920, "cx": 639.5, "cy": 359.5, "dist": [0.1, -Infinity]}"#,
            "`dist` is -Infinity",
        ),
    ] {
        let e = Camera::from_json_str(text, Some(Path::new("k.json")))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(field) && e.contains("JSON has no NaN") && e.contains("k.json"),
            "{e}"
        );
    }
}

#[test]
fn robust_inputs_implausible_cameras_are_refused_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let f = write_case(dir.path());
    for (k, field) in [
        (
            r#"{"fx": 0.5, "fy": 5e5, "cx": 639.5, "cy": 359.5}"#,
            "fx = 0.5",
        ),
        (
            r#"{"fx": 1e300, "fy": 1e300, "cx": 639.5, "cy": 359.5}"#,
            "fx = 1e300",
        ),
        (
            r#"{"fx": 900, "fy": 1400, "cx": 639.5, "cy": 359.5}"#,
            "fx / fy",
        ),
        (
            r#"{"fx": 920, "fy": 920, "cx": 5000, "cy": 359.5}"#,
            "cx = 5000",
        ),
    ] {
        let path = dir.path().join("bad.json");
        std::fs::write(&path, k).unwrap();
        let o = girth(&measure_args(&f, p(&path)));
        assert_eq!(o.status.code(), Some(2), "{k}");
        assert!(
            stderr(&o).contains("implausible camera") && stderr(&o).contains(field),
            "{k}: {}",
            stderr(&o)
        );
    }
    // measure() itself, with a camera built field by field: fy = 0 gave NaN sizes.
    let case = cylinder_case(30.0);
    let r = case.render();
    let cam = Camera {
        fy: 0.0,
        ..case.camera
    };
    let e = measure(&r.mask, &r.depth, &cam, &MeasureOptions::default()).unwrap_err();
    assert!(e.to_string().contains("fy = 0"), "{e}");
}

#[test]
fn robust_inputs_depth_outside_the_range_is_missing_not_a_value() {
    let d = DepthMap::from_metres(5, 1, vec![f32::MAX, f32::MIN_POSITIVE, 65.535, 0.8, 0.05]);
    assert_eq!(
        (0..5).map(|x| d.get(x, 0)).collect::<Vec<_>>(),
        [None, None, None, Some(0.8), None]
    );
    assert_eq!((d.valid_count(), d.out_of_range_count()), (1, 4));
    assert!("0.1".parse::<DepthRange>().is_err());
    assert!("5,1".parse::<DepthRange>().is_err());
    assert_eq!(
        "0.2,4".parse::<DepthRange>().unwrap(),
        DepthRange::new(0.2, 4.0).unwrap()
    );

    // 65535-unit spikes (65.5 m at 1 mm) on every 5th pixel of the cylinder gave a 127 m length;
    // now they are holes, and the cylinder measures as without them (exact depth: 0.3 mm).
    let case = cylinder_case(30.0);
    let r = case.render();
    let mut spiky = r.depth.clone();
    for (i, v) in spiky.as_mut_slice().iter_mut().enumerate() {
        if i % 5 == 0 {
            *v = 65.535;
        }
    }
    let prof = measure(&r.mask, &spiky, &case.camera, &MeasureOptions::default()).unwrap();
    let d = prof.median_diameter_m().unwrap();
    assert!((d - 0.030).abs() < 1e-3, "{d}");
    assert!((prof.length_m - 0.200).abs() < 5e-3, "{}", prof.length_m);
}

#[test]
fn robust_inputs_a_wrong_depth_scale_is_blamed_on_the_scale_not_missing_depth() {
    let dir = tempfile::tempdir().unwrap();
    let f = write_case(dir.path());
    let mut args = measure_args(&f, &f[2]);
    let i = args.iter().position(|a| *a == "0.0001").unwrap();
    args[i] = "0.1"; // 1000× too large: the object at 600 m
    let o = girth(&args);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("outside --depth-range")
            && e.contains("outside it")
            && e.contains("wrong depth scale"),
        "{e}"
    );
    // ... and a stated range that holds it measures it (600 m away, 30 m wide).
    args.extend(["--depth-range", "0.1,1000", "--json", "-"]);
    let o = girth(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let bad = girth(&[&args[..], &["--depth-range", "5,1"]].concat());
    assert!(stderr(&bad).contains("--depth-range"), "{}", stderr(&bad));
}

#[test]
fn robust_inputs_alpha_only_and_palette_masks() {
    let dir = tempfile::tempdir().unwrap();
    // The object only in alpha.
    let alpha = dir.path().join("alpha.png");
    RgbaImage::from_fn(40, 30, |x, _| Rgba([0, 0, 0, if x > 20 { 255 } else { 0 }]))
        .save(&alpha)
        .unwrap();
    let e = load_mask_png(&alpha).unwrap_err().to_string();
    assert!(e.contains("alpha") && e.contains("alpha.png"), "{e}");
    // A palette PNG whose entry 0 (the background) is grey: read by index, not as all object.
    let pal = dir.path().join("palette.png");
    let mut enc = png::Encoder::new(std::fs::File::create(&pal).unwrap(), 40, 30);
    enc.set_color(png::ColorType::Indexed);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_palette(vec![128, 128, 128, 255, 0, 0]);
    let mut w = enc.write_header().unwrap();
    let idx: Vec<u8> = (0..30 * 40).map(|i| u8::from(i % 40 >= 30)).collect();
    w.write_image_data(&idx).unwrap();
    drop(w);
    let m = load_mask_png(&pal).unwrap();
    assert_eq!(m.pixels().filter(|p| p.0[0] > 0).count(), 30 * 10);
}

/// A miniature CLUBS sensor folder with RGB, raw depth, optional registered depth and a label.
fn miniature(root: &Path, registered: bool, label: &str) -> std::path::PathBuf {
    let s = root.join("object_scenes/mug/realsense_d415");
    for d in ["rgb_images", "depth_images", "labels/rgb_images"] {
        std::fs::create_dir_all(s.join(d)).unwrap();
    }
    let ts = "1520000001";
    RgbImage::new(1280, 720)
        .save(s.join(format!("rgb_images/{ts}_rgb.png")))
        .unwrap();
    let depth: ImageBuffer<Luma<u16>, Vec<u16>> = ImageBuffer::from_pixel(1280, 720, Luma([800]));
    depth
        .save(s.join(format!("depth_images/{ts}_depth.png")))
        .unwrap();
    if registered {
        std::fs::create_dir_all(s.join("registered_depth_images")).unwrap();
        depth
            .save(s.join(format!("registered_depth_images/{ts}_registered_depth.png")))
            .unwrap();
    }
    std::fs::write(
        s.join(format!(
            "labels/rgb_images/{ts}_rgb_label_realsense_d415.json"
        )),
        label,
    )
    .unwrap();
    s
}

const LABEL: &str = r#"{"labels": ["mug"], "poly": [[[300, 150], [600, 150], [600, 450], [300, 450]]], "bbox": [[300, 150, 300, 300]]}"#;

#[test]
fn robust_inputs_missing_registered_depth_is_an_error_not_a_fallback() {
    let dir = tempfile::tempdir().unwrap();
    let s = miniature(dir.path(), false, LABEL);
    let e = load_frame(&s, "1520000001", &CalibrationSource::Presets)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("missing registered depth")
            && e.contains("registered_depth_images")
            && e.contains("unregistered")
            && e.contains("depth_images/1520000001_depth.png"),
        "{e}"
    );
}

#[test]
fn robust_inputs_a_label_polygon_off_the_image_names_label_and_file() {
    let dir = tempfile::tempdir().unwrap();
    let off = r#"{"labels": ["mug", "ghost"], "poly": [[[300, 150], [600, 150], [600, 450]], [[3000, 150], [3600, 150], [3600, 450]]], "bbox": [[300, 150, 300, 300], [3000, 150, 600, 300]]}"#;
    let s = miniature(dir.path(), true, off);
    let e = load_frame(&s, "1520000001", &CalibrationSource::Presets)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`ghost`") && e.contains("off the 1280×720") && e.contains("_rgb_label_"),
        "{e}"
    );
}

#[test]
fn robust_inputs_a_missing_calib_dir_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let s = miniature(dir.path(), true, LABEL);
    let o = girth(&[
        "grasp",
        "--scene",
        p(&s),
        "--frame",
        "1520000001",
        "--calib-dir",
        "/nonexistent/calib",
        "--gripper",
        "grippers/franka_hand.urdf",
        "--label",
        "mug",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--calib-dir /nonexistent/calib: no such folder"),
        "{}",
        stderr(&o)
    );
}

/// Exit 1 (no grasp) must say why in the JSON, not only through counters (which can all be 0).
#[test]
fn robust_inputs_no_grasp_says_why() {
    use crate::grasp_common::{camera, cylinder, render};
    let dir = tempfile::tempdir().unwrap();
    let cam = camera();
    let (depth, mask) = render(&cam, &cylinder(), &[]);
    save_depth_png(&depth, &dir.path().join("depth.png"), 1e-4).unwrap();
    mask.save(dir.path().join("mask.png")).unwrap();
    RgbImage::new(mask.width(), mask.height())
        .save(dir.path().join("rgb.png"))
        .unwrap();
    std::fs::write(dir.path().join("k.json"), cam.to_json().to_string()).unwrap();
    // The Franka hand opening to 20 mm only: the 60 mm cylinder is too wide everywhere.
    let urdf = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("grippers/franka_hand.urdf"),
    )
    .unwrap()
    .replace(r#"upper="0.04""#, r#"upper="0.01""#);
    let g = dir.path().join("small.urdf");
    std::fs::write(&g, urdf).unwrap();
    std::os::unix::fs::symlink(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("grippers/meshes"),
        dir.path().join("meshes"),
    )
    .unwrap();
    let f = |n: &str| dir.path().join(n).to_string_lossy().into_owned();
    let o = girth(&[
        "grasp",
        "--rgb",
        &f("rgb.png"),
        "--depth",
        &f("depth.png"),
        "--intrinsics",
        &f("k.json"),
        "--depth-scale",
        "0.0001",
        "--gripper",
        p(&g),
        "--mask",
        &f("mask.png"),
        "--json",
        "-",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["grasps"].as_array().unwrap().is_empty());
    let why = v["no_grasp_reason"].as_str().unwrap();
    assert!(
        why.contains("too wide") && why.contains("rejected"),
        "{why}"
    );
}
