//! `girth scene generate` and `girth scene ls` run as a user runs them.

use std::process::Command;

fn girth(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_girth"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn generate_then_list_then_refuse_to_overwrite() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let args = [
        "scene",
        "generate",
        "--out",
        out,
        "--scenes",
        "2",
        "--seed",
        "3",
        "--objects",
        "2..3",
        "--sensor",
        "primesense",
    ];
    let (code, stdout, stderr) = girth(&args);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(stdout.lines().count(), 2, "{stdout}");
    assert!(stdout.contains("box_scenes/box_2"), "{stdout}");

    let (code, stdout, _) = girth(&["scene", "ls", out, "--check"]);
    assert_eq!(code, 0);
    assert!(
        stdout.contains("box_scenes/box_1\tprimesense\t1 frames"),
        "{stdout}"
    );
    assert!(stdout.contains("640x480\tregistered depth"), "{stdout}");
    assert!(stdout.ends_with("2 scenes, 2 frames\n"), "{stdout}");

    let before = std::fs::read_dir(dir.path().join("box_scenes/box_1/primesense/rgb_images"))
        .unwrap()
        .count();
    let (code, _, stderr) = girth(&args);
    assert_eq!(code, 2);
    assert!(stderr.contains("box_1 already exists"), "{stderr}");
    let after = std::fs::read_dir(dir.path().join("box_scenes/box_1/primesense/rgb_images"))
        .unwrap()
        .count();
    assert_eq!(before, after, "nothing already written is touched");
}

#[test]
fn bad_input_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let (code, _, stderr) = girth(&["scene", "generate", "--out", out, "--objects", "5..2"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("need 1 ≤ MIN ≤ MAX"), "{stderr}");
    let (code, _, stderr) = girth(&["scene", "generate", "--out", out, "--sensor", "kinect"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("kinect"), "{stderr}");
    // An absurd count is refused at once (it used to check 4·10¹² folders before starting).
    let (code, stdout, stderr) = girth(&[
        "scene",
        "generate",
        "--out",
        out,
        "--scenes",
        "4294967296000",
    ]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("--scenes 4294967296000: need 1..=1000000"),
        "{stderr}"
    );
    assert!(stdout.is_empty() && !dir.path().join("box_scenes").exists());
    let (code, _, stderr) = girth(&["scene", "ls", "/nonexistent/clubs"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("/nonexistent/clubs"), "{stderr}");
    let (code, stdout, _) = girth(&["scene", "ls", out]);
    assert_eq!(code, 1, "an empty folder has no scenes");
    assert!(stdout.contains("no scenes"), "{stdout}");
}

/// `scene ls`: `--calib-dir DIR`, the old `--calib DIR` with a warning (a file is refused), and
/// `--json -` with the listing; errors print `error: …` and each cause once.
#[test]
fn ls_calib_dir_old_spelling_json_and_error_chain() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/datasets/clubs-style/sample");
    let Some(shared) = girth::testing::shared_dir() else {
        return;
    };
    let calib = shared.join("clubs");
    let calib = calib.to_str().unwrap();
    let (code, new, _) = girth(&["scene", "ls", root, "--calib-dir", calib]);
    assert_eq!(code, 0);
    let (code, old, stderr) = girth(&["scene", "ls", root, "--calib", calib]);
    assert_eq!((code, &old), (0, &new));
    assert!(stderr.contains("--calib-dir"), "{stderr}");
    let yaml = format!("{calib}/realsense_d415_device_depth.yaml");
    let (code, _, stderr) = girth(&["scene", "ls", root, "--calib", &yaml]);
    assert_eq!(code, 2);
    assert!(
        stderr.starts_with("error: --calib") && stderr.contains("--calib-dir"),
        "{stderr}"
    );
    let (code, stdout, _) = girth(&["scene", "ls", root, "--check", "--json", "-"]);
    assert_eq!(code, 0);
    let j: serde_json::Value = serde_json::from_str(&stdout).expect("only JSON on stdout");
    assert_eq!(j["frames"], 3);
    assert_eq!(j["checked"].as_array().unwrap().len(), 3);
    assert_eq!(j["scenes"][0]["sensors"][0]["sensor"], "realsense_d415");
    // A missing frame: the outer step, then its cause, each once.
    let (code, _, stderr) = girth(&[
        "grasp",
        "--scene",
        &format!("{root}/box_scenes/box_2/realsense_d415"),
        "--frame",
        "0000000000",
        "--gripper",
        concat!(env!("CARGO_MANIFEST_DIR"), "/grippers/franka_hand.urdf"),
        "--label",
        "0",
    ]);
    assert_eq!(code, 2);
    let lines: Vec<&str> = stderr.lines().collect();
    assert!(
        lines[0].starts_with("error: loading frame 0000000000"),
        "{stderr}"
    );
    assert!(
        lines[1].starts_with("  caused by: no frame `0000000000`"),
        "{stderr}"
    );
    assert_eq!(stderr.matches("0000000000").count(), 2, "{stderr}");
}
