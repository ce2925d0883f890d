//! `girth measure` end to end: the built binary on files in a temporary folder.

use std::path::Path;
use std::process::{Command, Output};

use girth::io::save_depth_png;
use girth::scene::noise::DepthNoise;
use girth::testing::analytic::cylinder_case;
use image::GrayImage;

use crate::common::succeeded;

fn girth(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_girth"))
        .args(args)
        .output()
        .expect("runs")
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// `girth measure` on the mask, depth and intrinsics files given, then `rest`.
fn measure_args<'a>(
    mask: &'a Path,
    depth: &'a Path,
    k: &'a Path,
    rest: &[&'a str],
) -> Vec<&'a str> {
    let mut args = vec![
        "measure",
        "--mask",
        p(mask),
        "--depth",
        p(depth),
        "--intrinsics",
        p(k),
    ];
    args.extend_from_slice(rest);
    args
}

/// Writes the 30° cylinder case into `dir` and returns (mask, depth, intrinsics) paths.
fn write_case(dir: &Path) -> (std::path::PathBuf, std::path::PathBuf, std::path::PathBuf) {
    let case = cylinder_case(30.0);
    let r = case.render();
    let (m, d, k) = (
        dir.join("mask.png"),
        dir.join("depth.png"),
        dir.join("k.json"),
    );
    r.mask.save(&m).unwrap();
    save_depth_png(&DepthNoise::d415().apply(&r.depth, 3), &d, 0.0001).unwrap();
    std::fs::write(&k, case.camera.to_json().to_string()).unwrap();
    (m, d, k)
}

#[test]
fn json_to_stdout_has_the_issue_keys_and_measures_the_cylinder() {
    let dir = tempfile::tempdir().unwrap();
    let (m, d, k) = write_case(dir.path());
    let overlay = dir.path().join("o.png");
    let out = succeeded(girth(&measure_args(
        &m,
        &d,
        &k,
        &[
            "--depth-scale",
            "0.0001",
            "--json",
            "-",
            "--overlay",
            p(&overlay),
        ],
    )));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    for key in [
        "mode",
        "segments",
        "diameters_m",
        "length_m",
        "volume_m3",
        "centroid_m",
        "timings_ms",
    ] {
        assert!(keys.contains(&key), "missing {key} in {keys:?}");
    }
    assert_eq!(v["mode"], "rod");
    let seg = &v["segments"][0];
    for key in [
        "index",
        "p1",
        "p2",
        "depth_m",
        "valid",
        "diameter_m",
        "midpoint_m",
    ] {
        assert!(seg.get(key).is_some(), "segment lacks {key}");
    }
    for key in ["mask", "skeleton", "segments", "total"] {
        assert!(v["timings_ms"][key].is_number());
    }
    let mut ds: Vec<f64> = v["diameters_m"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    ds.sort_by(f64::total_cmp);
    let med = ds[ds.len() / 2];
    assert!((med / 0.03 - 1.0).abs() < 0.04, "median diameter {med}");
    assert!((v["length_m"].as_f64().unwrap() / 0.2 - 1.0).abs() < 0.02);
    let img = image::open(&overlay).unwrap();
    assert_eq!((img.width(), img.height()), (1280, 720));
    // With a colour background of the same size, and one of the wrong size.
    let rgb = dir.path().join("rgb.png");
    image::RgbImage::from_pixel(1280, 720, image::Rgb([10, 200, 10]))
        .save(&rgb)
        .unwrap();
    succeeded(girth(&measure_args(
        &m,
        &d,
        &k,
        &[
            "--depth-scale",
            "0.0001",
            "--rgb",
            p(&rgb),
            "--overlay",
            p(&overlay),
        ],
    )));
    let img = image::open(&overlay).unwrap().to_rgb8();
    assert_eq!(
        img.get_pixel(1279, 360).0,
        [10, 200, 10],
        "the colour image is the background"
    );
    let small = dir.path().join("rgb_small.png");
    image::RgbImage::new(64, 48).save(&small).unwrap();
    fails_with(&measure_args(&m, &d, &k, &["--rgb", p(&small)]), "64×48");
}

#[test]
fn json_file_and_paper_mode() {
    let dir = tempfile::tempdir().unwrap();
    let (m, d, k) = write_case(dir.path());
    let json = dir.path().join("out.json");
    let out = succeeded(girth(&measure_args(
        &m,
        &d,
        &k,
        &[
            "--depth-scale",
            "0.0001",
            "--mode",
            "general",
            "--stride",
            "5",
            "--window",
            "10",
            "--no-section-correction",
            "--json",
            p(&json),
        ],
    )));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["mode"], "general");
    assert!(String::from_utf8_lossy(&out.stdout).contains("median diameter"));
}

#[test]
fn calib_yaml_is_accepted() {
    let Some(shared) = girth::testing::shared_dir() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (m, d, _) = write_case(dir.path());
    let calib = shared.join("clubs/realsense_d415_device_depth.yaml");
    // The calibration is 1920×1080 and rescales to 1280×720; its depth scale is 0.1 mm, as written.
    let out = succeeded(girth(&[
        "measure",
        "--mask",
        p(&m),
        "--depth",
        p(&d),
        "--calib",
        p(&calib),
        "--json",
        "-",
    ]));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["length_m"].as_f64().unwrap() > 0.1);
}

fn fails_with(args: &[&str], needle: &str) {
    let out = girth(args);
    assert!(!out.status.success(), "should fail: {args:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(needle), "stderr should name {needle:?}: {err}");
}

#[test]
fn bad_inputs_fail_and_name_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let (m, d, k) = write_case(dir.path());
    let missing = dir.path().join("nope.png");
    fails_with(&measure_args(&missing, &d, &k, &[]), "nope.png");
    // fx ≤ 0.
    let bad_k = dir.path().join("bad.json");
    std::fs::write(&bad_k, r#"{"fx": 0, "fy": 920, "cx": 640, "cy": 360}"#).unwrap();
    fails_with(&measure_args(&m, &d, &bad_k, &[]), "fx = 0");
    // Different sizes.
    let small = dir.path().join("small.png");
    GrayImage::from_pixel(64, 48, image::Luma([255]))
        .save(&small)
        .unwrap();
    fails_with(&measure_args(&small, &d, &k, &[]), "1280×720");
    // Empty mask.
    let empty = dir.path().join("empty.png");
    GrayImage::new(1280, 720).save(&empty).unwrap();
    fails_with(&measure_args(&empty, &d, &k, &[]), "mask is empty");
    // Object over missing depth only.
    let zero = dir.path().join("zero.png");
    image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::new(1280, 720)
        .save(&zero)
        .unwrap();
    fails_with(&measure_args(&m, &zero, &k, &[]), "depth is missing");
    // A colour PNG given as depth.
    fails_with(&measure_args(&m, &m, &k, &[]), "16-bit");
    // Neither intrinsics nor calibration.
    fails_with(
        &["measure", "--mask", p(&m), "--depth", p(&d)],
        "--intrinsics",
    );
    // A failed run leaves an earlier output alone.
    let json = dir.path().join("keep.json");
    std::fs::write(&json, "earlier").unwrap();
    fails_with(
        &measure_args(&empty, &d, &k, &["--json", p(&json)]),
        "empty",
    );
    assert_eq!(std::fs::read_to_string(&json).unwrap(), "earlier");
}

/// A run that fails while writing its second output (here the JSON, into a folder that does not
/// exist) must not have replaced the first (the overlay) already.
#[test]
fn a_failed_write_leaves_the_other_output_alone() {
    let dir = tempfile::tempdir().unwrap();
    let (m, d, k) = write_case(dir.path());
    let overlay = dir.path().join("keep.png");
    std::fs::write(&overlay, "earlier").unwrap();
    let json = dir.path().join("no_such_dir").join("out.json");
    fails_with(
        &measure_args(
            &m,
            &d,
            &k,
            &[
                "--depth-scale",
                "0.0001",
                "--overlay",
                p(&overlay),
                "--json",
                p(&json),
            ],
        ),
        "out.json",
    );
    assert_eq!(std::fs::read_to_string(&overlay).unwrap(), "earlier");
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "temporary files left behind: {left:?}");
}

/// A missing file is named once and its OS error given once: the error types keep the I/O
/// error as their `source` and do not repeat it in their message, since the CLI prints the
/// whole chain (`{:#}`). Checked for the camera file (`girth measure`) and the gripper URDF
/// (`girth gripper`'s reader, through `girth grasp`).
#[test]
fn a_missing_file_is_named_once_with_its_os_error_once() {
    let dir = tempfile::tempdir().unwrap();
    let (m, d, _) = write_case(dir.path());
    let missing = dir.path().join("no-such-intrinsics.json");
    let out = girth(&measure_args(&m, &d, &missing, &[]));
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.matches("no-such-intrinsics.json").count(), 1, "{err}");
    assert_eq!(err.matches("os error").count(), 1, "{err}");
    // The gripper reader, and a URDF whose collision mesh is missing (the link's error wraps
    // the mesh's, which wraps the I/O error: each level once).
    let missing = dir.path().join("no-such-hand.urdf");
    let out = girth(&["gripper", "info", p(&missing)]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.matches("no-such-hand.urdf").count(), 1, "{err}");
    assert_eq!(err.matches("os error").count(), 1, "{err}");
}
