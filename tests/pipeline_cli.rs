//! `girth grasp` end to end: files on disk → the binary → JSON, PNG and PLY.

use std::path::Path;
use std::process::Command;

use crate::grasp_common::{camera, cylinder, render};
use image::{Rgb, RgbImage};

fn girth() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_girth"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

/// Writes the analytic cylinder-on-a-table frame (rgb, depth at 0.1 mm units, mask, intrinsics).
fn write_frame(dir: &Path) {
    let cam = camera();
    let (depth, mask) = render(&cam, &cylinder(), &[]);
    girth::io::save_depth_png(&depth, &dir.join("depth.png"), 1e-4).unwrap();
    mask.save(dir.join("mask.png")).unwrap();
    let rgb = RgbImage::from_fn(mask.width(), mask.height(), |x, y| {
        if mask.get_pixel(x, y).0[0] > 0 {
            Rgb([200, 60, 40])
        } else {
            Rgb([120, 120, 110])
        }
    });
    rgb.save(dir.join("rgb.png")).unwrap();
    std::fs::write(dir.join("k.json"), cam.to_json().to_string()).unwrap();
}

/// The cylinder's frame written to a new temporary folder (kept while the folder lives), and
/// `girth grasp`'s arguments for it.
fn frame_dir() -> (tempfile::TempDir, Vec<String>) {
    let dir = tempfile::tempdir().unwrap();
    write_frame(dir.path());
    let args = frame_args(dir.path());
    (dir, args)
}

fn frame_args(dir: &Path) -> Vec<String> {
    let p = |f: &str| dir.join(f).to_string_lossy().into_owned();
    vec![
        "grasp".into(),
        "--rgb".into(),
        p("rgb.png"),
        "--depth".into(),
        p("depth.png"),
        "--intrinsics".into(),
        p("k.json"),
        "--depth-scale".into(),
        "0.0001".into(),
        "--gripper".into(),
        "grippers/franka_hand.urdf".into(),
    ]
}

fn json_of(out: &std::process::Output) -> serde_json::Value {
    assert!(
        out.status.code() == Some(0),
        "exit {:?}: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

/// The cylinder (Ø60 mm, 120 mm, axis along camera x through the optical axis, lying on a
/// table at 0.70 m) is grasped across its axis, first at its centre of mass, and the JSON has the
/// issue's keys.
#[test]
fn mask_target_grasps_the_cylinder_across_its_middle() {
    let (dir, mut args) = frame_dir();
    args.extend([
        "--mask".into(),
        dir.path().join("mask.png").to_string_lossy().into_owned(),
    ]);
    args.extend(["--json".into(), "-".into()]);
    let j = json_of(&girth().args(&args).output().unwrap());
    for k in ["object", "grasps", "rejected", "timings_ms"] {
        assert!(j.get(k).is_some(), "missing {k}");
    }
    for k in ["too_wide", "friction", "collision"] {
        assert!(j["rejected"].get(k).is_some(), "missing rejected.{k}");
    }
    for k in ["segment", "measure", "grasp", "collide", "total"] {
        assert!(j["timings_ms"].get(k).is_some(), "missing timings_ms.{k}");
    }
    let g = &j["grasps"][0];
    for k in [
        "rank",
        "score",
        "terms",
        "contacts_m",
        "width_m",
        "tcp_m",
        "quat_xyzw",
        "approach",
        "opening_m",
        "pad_overlap_m",
        "section",
        "clearance_m",
    ] {
        assert!(g.get(k).is_some(), "missing grasps[0].{k}");
    }
    // Width: the diameter, 60 mm; the measuring core is within about 1 % on exact depth, the
    // 0.1 mm depth quantisation adds nothing visible at this size.
    let w = g["width_m"].as_f64().unwrap();
    assert!((w - 0.060).abs() < 0.0015, "width {w}");
    // Across the axis: the contacts differ in y (and z), not along the axis (x).
    let c = &g["contacts_m"];
    let dx = c[0][0].as_f64().unwrap() - c[1][0].as_f64().unwrap();
    assert!(dx.abs() < 0.003, "contacts {c}");
    // At the centre of mass (x = 0): within one segment spacing (stride 10 px ≈ 7 mm here).
    let tcp_x = g["tcp_m"][0].as_f64().unwrap();
    assert!(tcp_x.abs() < 0.008, "tcp {tcp_x}");
    // The pre-shape the check used is the widest section under the pads plus the 10 mm
    // clearance: on a straight cylinder within the 1.5 mm the widths scatter by.
    let o = g["opening_m"].as_f64().unwrap();
    assert!(
        o >= w + 0.01 - 1e-9 && o <= w + 0.0115,
        "opening {o} for width {w}"
    );
}

/// A prompt on the object segments it with the rgbd segmenter (the default) and gives the same
/// grasp.
#[test]
fn prompt_target_finds_the_same_object() {
    let (_dir, mut args) = frame_dir();
    args.extend([
        "--prompt".into(),
        "639,359".into(),
        "--json".into(),
        "-".into(),
    ]);
    let j = json_of(&girth().args(&args).output().unwrap());
    assert_eq!(j["object"]["source"], "rgbd");
    let w = j["grasps"][0]["width_m"].as_f64().unwrap();
    assert!((w - 0.060).abs() < 0.0015, "width {w}");
    // The mask is the cylinder's silhouette: 120 mm × 60 mm at 0.67 m with f = 900 px is about
    // 161 × 81 px (≈ 13 000 px); the table would be ~900 000.
    let area = j["object"]["mask_area_px"].as_u64().unwrap();
    assert!((10_000..16_000).contains(&area), "area {area}");
}

/// JSON, overlay and PLY are written; a later failing run leaves them untouched.
#[test]
fn outputs_are_written_and_survive_a_failed_run() {
    let dir = tempfile::tempdir().unwrap();
    write_frame(dir.path());
    let (json, png, ply) = (
        dir.path().join("g.json"),
        dir.path().join("g.png"),
        dir.path().join("g.ply"),
    );
    let mut args = frame_args(dir.path());
    let s = |p: &Path| p.to_string_lossy().into_owned();
    args.extend(["--mask".into(), s(&dir.path().join("mask.png"))]);
    args.extend([
        "--json".into(),
        s(&json),
        "--overlay".into(),
        s(&png),
        "--ply".into(),
        s(&ply),
    ]);
    let out = girth().args(&args).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let before: Vec<Vec<u8>> = [&json, &png, &ply]
        .iter()
        .map(|p| std::fs::read(p).unwrap())
        .collect();
    assert_eq!(image::open(&png).unwrap().width(), 1280);
    let cloud = girth::io::ply::read_ply(&ply).unwrap();
    assert!(cloud.vertices.len() > 100_000 && !cloud.edges.is_empty());
    // Same outputs, but a mask of the wrong size: the run fails and nothing is replaced.
    image::GrayImage::new(64, 48)
        .save(dir.path().join("small.png"))
        .unwrap();
    let mut bad = frame_args(dir.path());
    bad.extend(["--mask".into(), s(&dir.path().join("small.png"))]);
    bad.extend([
        "--json".into(),
        s(&json),
        "--overlay".into(),
        s(&png),
        "--ply".into(),
        s(&ply),
    ]);
    let out = girth().args(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("64×48") && err.contains("1280×720"), "{err}");
    let after: Vec<Vec<u8>> = [&json, &png, &ply]
        .iter()
        .map(|p| std::fs::read(p).unwrap())
        .collect();
    assert!(before == after, "a failed run changed an output");
}

/// Two outputs given the same file, or an output that is a folder: an error before anything is
/// written, so a file that was there is not replaced (two outputs on one file used to share one
/// temporary file: the JSON replaced the file, then the PNG's rename failed with exit 2).
#[test]
fn two_outputs_on_one_file_are_refused_and_replace_nothing() {
    let dir = tempfile::tempdir().unwrap();
    write_frame(dir.path());
    let out_path = dir.path().join("same.out");
    std::fs::write(&out_path, b"KEEP").unwrap();
    let s = |p: &Path| p.to_string_lossy().into_owned();
    let mut args = frame_args(dir.path());
    args.extend(["--mask".into(), s(&dir.path().join("mask.png"))]);
    // The second spelling names the same file through `.`.
    let other = dir.path().join(".").join("same.out");
    args.extend(["--json".into(), s(&out_path), "--overlay".into(), s(&other)]);
    let out = girth().args(&args).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("same.out") && err.contains("one file"),
        "{err}"
    );
    assert_eq!(std::fs::read(&out_path).unwrap(), b"KEEP");
    // An output that is a folder: refused before the other output is renamed into place.
    let folder = dir.path().join("a_folder");
    std::fs::create_dir(&folder).unwrap();
    let mut args = frame_args(dir.path());
    args.extend(["--mask".into(), s(&dir.path().join("mask.png"))]);
    args.extend(["--overlay".into(), s(&out_path), "--ply".into(), s(&folder)]);
    let out = girth().args(&args).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("a_folder"), "{err}");
    assert_eq!(std::fs::read(&out_path).unwrap(), b"KEEP");
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(names.is_empty(), "left behind: {names:?}");
}

/// `--label` on a frame whose label file is missing names the file it looked for.
#[test]
fn label_without_a_label_file_names_the_file() {
    let sample = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("datasets/clubs-style/sample/box_scenes/box_2/realsense_d415");
    let dir = tempfile::tempdir().unwrap();
    let sensor = dir.path().join("realsense_d415");
    for sub in ["rgb_images", "registered_depth_images"] {
        std::fs::create_dir_all(sensor.join(sub)).unwrap();
        for e in std::fs::read_dir(sample.join(sub)).unwrap() {
            let e = e.unwrap();
            std::fs::copy(e.path(), sensor.join(sub).join(e.file_name())).unwrap();
        }
    }
    let s = sensor.to_string_lossy().into_owned();
    let out = girth()
        .args([
            "grasp",
            "--scene",
            &s,
            "--frame",
            "1559562611",
            "--label",
            "0",
        ])
        .args(["--gripper", "grippers/franka_hand.urdf"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("1559562611_rgb_label_realsense_d415.json"),
        "{err}"
    );
}

/// An object wider than every opening: no grasp, exit 1, and the JSON says why.
#[test]
fn too_wide_for_the_gripper_says_why() {
    let (dir, mut args) = frame_dir();
    // Claim a depth scale twice the true one: the object is then measured at twice its
    // distance and so twice its size, 120 mm, beyond the Franka hand's 80 mm.
    let i = args.iter().position(|a| a == "0.0001").unwrap();
    args[i] = "0.0002".into();
    args.extend([
        "--mask".into(),
        dir.path().join("mask.png").to_string_lossy().into_owned(),
    ]);
    args.extend(["--json".into(), "-".into()]);
    let out = girth().args(&args).output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["grasps"].as_array().unwrap().len(), 0);
    let too_wide = j["rejected"]["too_wide"].as_u64().unwrap();
    assert!(too_wide >= 10, "{}", j["rejected"]);
}

#[test]
fn bad_inputs_name_what_is_wrong() {
    let dir = tempfile::tempdir().unwrap();
    write_frame(dir.path());
    let run = |extra: &[&str], base: bool| {
        let mut args = if base {
            frame_args(dir.path())
        } else {
            vec!["grasp".into()]
        };
        args.extend(extra.iter().map(|s| s.to_string()));
        let out = girth().args(&args).output().unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let mask = dir.path().join("mask.png").to_string_lossy().into_owned();
    let (code, err) = run(&["--mask", "/nonexistent/m.png"], true);
    assert_eq!(code, Some(2));
    assert!(err.contains("/nonexistent/m.png"), "{err}");
    let mut args = frame_args(dir.path());
    let g = args
        .iter()
        .position(|a| a == "grippers/franka_hand.urdf")
        .unwrap();
    args[g] = "/nonexistent/hand.urdf".into();
    args.extend(["--mask".into(), mask.clone()]);
    let out = girth().args(&args).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/hand.urdf"));
    // A prompt off the image.
    let (code, err) = run(&["--prompt", "5000,10"], true);
    assert_eq!(code, Some(2));
    assert!(err.contains("(5000, 10)"), "{err}");
    // --label needs a scene.
    let (code, _) = run(&["--label", "can"], true);
    assert_eq!(code, Some(2));
    // No target at all.
    let (code, _) = run(&[], true);
    assert_eq!(code, Some(2));
    // Flags that would otherwise be ignored without a word, and a request for no grasp.
    for (extra, says) in [
        (vec!["--mask", &mask, "--frame", "1559562611"], "--frame"),
        (vec!["--mask", &mask, "--negative", "10,10"], "--negative"),
        (vec!["--mask", &mask, "--top-k", "0"], "--top-k"),
    ] {
        let (code, err) = run(&extra, true);
        assert_eq!(code, Some(2), "{extra:?}: {err}");
        assert!(err.contains(says), "{extra:?}: {err}");
    }
}

/// The bundled sample: the reader, labels, the box as collision geometry and the planner together.
#[test]
fn bundled_scene_by_label_and_unknown_label() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/clubs-style/sample");
    let scenes = girth::io::clubs::list_scenes(&root).unwrap();
    let s = &scenes[0].sensors[0];
    let (dir, ts) = (
        s.dir.to_string_lossy().into_owned(),
        s.timestamps[0].clone(),
    );
    let base = [
        "grasp",
        "--scene",
        &dir,
        "--frame",
        &ts,
        "--gripper",
        "grippers/franka_hand.urdf",
    ];
    let out = girth()
        .args(base)
        .args(["--label", "0", "--json", "-"])
        .output()
        .unwrap();
    // 0: grasps found, 1: none found (both are answers); never an error.
    assert!(
        matches!(out.status.code(), Some(0 | 1)),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["object"]["source"], "label");
    assert!(j["object"]["label"].is_string());
    // `--segmenter labels` names the default of --label: the same plan, timings aside.
    let named = girth()
        .args(base)
        .args(["--label", "0", "--segmenter", "labels", "--json", "-"])
        .output()
        .unwrap();
    assert_eq!(named.status.code(), out.status.code());
    let mut k: serde_json::Value = serde_json::from_slice(&named.stdout).unwrap();
    let mut j = j;
    j["timings_ms"] = serde_json::Value::Null;
    k["timings_ms"] = serde_json::Value::Null;
    assert_eq!(j, k);
    // ... and has nothing to read without --label.
    let out = girth()
        .args(base)
        .args(["--prompt", "300,200", "--segmenter", "labels"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--segmenter labels needs --label"), "{err}");
    let out = girth()
        .args(base)
        .args(["--label", "no_such_object"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no_such_object") && err.contains("0: "),
        "{err}"
    );
}

/// The README's demo object: the sample's wine bottle lying in the middle of box_2 is grasped,
/// with widths of its true diameter (truth `params.diameter_m`, 75.6 mm; the measuring core reads
/// the sample's bottles within 1 %, so 3 % covers the noise and the chamfers) and the whole pose
/// within the box. (Before the generator's physics were fixed the demo bottle was
/// `wine_bottle_2`, lying on top of that pile; settled again it lies against the wall, where
/// every approach meets the rim or a neighbour.)
#[test]
fn bundled_wine_bottle_is_grasped_across_its_body() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/clubs-style/sample");
    let mut found = None;
    for s in girth::io::clubs::list_scenes(&root).unwrap() {
        for sf in s.sensors {
            for ts in &sf.timestamps {
                let f = girth::io::clubs::load_frame(
                    &sf.dir,
                    ts,
                    &girth::io::clubs::CalibrationSource::Presets,
                )
                .unwrap();
                let truth = f.truth.unwrap();
                if let Some(o) = truth.objects.iter().find(|o| o.label == "wine_bottle_7") {
                    found = Some((sf.dir.clone(), ts.clone(), o.params["diameter_m"]));
                }
            }
        }
    }
    let (dir, ts, d_true) = found.expect("the sample holds wine_bottle_7");
    let out = girth()
        .args(["grasp", "--scene", &dir.to_string_lossy(), "--frame", &ts])
        .args([
            "--gripper",
            "grippers/franka_hand.urdf",
            "--label",
            "wine_bottle_7",
            // The geometry is tested here, not the hold model's verdict.
            "--min-score",
            "0",
            "--no-pad-gates",
            "--json",
            "-",
        ])
        .output()
        .unwrap();
    let j = json_of(&out);
    let grasps = j["grasps"].as_array().unwrap();
    assert!(!grasps.is_empty(), "no grasp: {}", j["rejected"]);
    for g in grasps {
        let w = g["width_m"].as_f64().unwrap();
        assert!(
            (w / d_true - 1.0).abs() < 0.03,
            "width {w} vs diameter {d_true}"
        );
        assert!(g["clearance_m"].as_f64().unwrap() >= 0.0);
    }
}

/// `--explain` says where the CoG term's centre of gravity comes from: with both ends of the
/// cylinder seen, the measured centroid; with one end hidden behind a bar 10 cm in front of it,
/// only the visible part's, and which end is hidden (issue 16).
#[test]
fn explain_says_whether_the_centre_of_gravity_is_of_the_visible_part() {
    let (dir, mut args) = frame_dir();
    args.extend([
        "--mask".into(),
        dir.path().join("mask.png").to_string_lossy().into_owned(),
        "--explain".into(),
        "1".into(),
        // The explanation is tested here: with the bar below over an end, the pad gates would
        // refuse every grasp (an occluded end: something may lie on the object).
        "--no-pad-gates".into(),
    ]);
    let out = girth().args(&args).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("centre of gravity (the CoG term)"), "{text}");
    assert!(text.contains("both ends seen"), "{text}");

    // A bar across the right quarter of the cylinder, 10 cm nearer the camera.
    let mut mask = image::open(dir.path().join("mask.png")).unwrap().to_luma8();
    let depth_path = dir.path().join("depth.png");
    let mut depth = girth::io::load_depth_png(&depth_path, 1e-4).unwrap();
    let [x0, _, x1, _] = girth::measure::mask::bounding_box(&mask).unwrap();
    let cut = x1 - (x1 - x0) / 4;
    for y in 0..mask.height() {
        for x in cut..(cut + 40).min(mask.width()) {
            mask.put_pixel(x, y, image::Luma([0]));
            depth.set(x, y, 0.60);
        }
    }
    mask.save(dir.path().join("mask.png")).unwrap();
    girth::io::save_depth_png(&depth, &depth_path, 1e-4).unwrap();
    let out = girth().args(&args).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("only its visible part"), "{text}");
    assert!(text.contains("occluded"), "{text}");
}
