//! `girth gripper info` on the bundled grippers, and `package://` meshes found through
//! `--package-path`, `UrdfOptions::package_paths` and `ROS_PACKAGE_PATH` (set only on the child
//! process, so tests never race on the environment).

use std::path::{Path, PathBuf};
use std::process::Command;

use girth::gripper::{Gripper, UrdfOptions};

fn girth() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_girth"));
    c.env_remove("ROS_PACKAGE_PATH");
    c
}

fn bundled(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("grippers")
        .join(name)
}

#[test]
fn info_json_has_the_issue_keys_with_the_data_sheet_values() {
    // (file, max opening m, pad [w, h] m, force N, mass kg), as the data sheets give them.
    for (file, max_w, pad, force, mass) in [
        ("franka_hand.urdf", 0.080, [0.0175, 0.0175], 70.0, 0.73),
        ("robotiq_2f85.urdf", 0.085, [0.022, 0.0375], 235.0, 0.925),
        ("wsg50.urdf", 0.110, [0.020, 0.030], 80.0, 1.2),
    ] {
        let out = girth()
            .args(["gripper", "info", "--json", "-"])
            .arg(bundled(file))
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{file}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        for key in [
            "name",
            "min_width_m",
            "max_width_m",
            "finger_length_m",
            "pad_size_m",
            "max_force_n",
            "mass_kg",
        ] {
            assert!(v.get(key).is_some(), "{file}: no `{key}` in {v}");
        }
        let f = |k: &str| v[k].as_f64().unwrap();
        assert!(
            f("min_width_m").abs() < 1e-3 && (f("max_width_m") - max_w).abs() < 1e-3,
            "{file}: {v}"
        );
        let p = v["pad_size_m"].as_array().unwrap();
        assert_eq!(p.len(), 2);
        assert!(
            (p[0].as_f64().unwrap() - pad[0]).abs() < 1e-3
                && (p[1].as_f64().unwrap() - pad[1]).abs() < 1e-3,
            "{file}: {v}"
        );
        assert!(
            (f("max_force_n") - force).abs() < 0.005 * force,
            "{file}: {v}"
        );
        assert!((f("mass_kg") - mass).abs() < 1e-9, "{file}: {v}");
        assert!(
            f("finger_length_m") > 0.03 && f("finger_length_m") < 0.1,
            "{file}: {v}"
        );
    }
}

#[test]
fn info_text_prints_the_figures_in_millimetres() {
    let out = girth()
        .args(["gripper", "info"])
        .arg(bundled("robotiq_2f85.urdf"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let s = String::from_utf8(out.stdout).unwrap();
    assert!(
        s.contains("0.0 – 85.0 mm") && s.contains("22.0 × 37.5 mm") && s.contains("0.925 kg"),
        "{s}"
    );
}

#[test]
fn info_on_bad_input_exits_2_with_the_reason() {
    let out = girth()
        .args(["gripper", "info", "/nonexistent/g.urdf"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/g.urdf"));
    let out = girth()
        .args(["gripper", "info", "--hand-link", "nope"])
        .arg(bundled("wsg50.urdf"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no link named `nope`"));
}

/// A ROS-style workspace `ws/src/girth_test_gripper/` holding an ASCII STL finger and a URDF in
/// another directory that references it as `package://girth_test_gripper/meshes/finger.stl`.
fn package_fixture(tmp: &Path) -> (PathBuf, PathBuf) {
    let pkg = tmp.join("ws/src/girth_test_gripper");
    std::fs::create_dir_all(pkg.join("meshes")).unwrap();
    std::fs::write(
        pkg.join("package.xml"),
        "<package format=\"2\"><name>girth_test_gripper</name></package>",
    )
    .unwrap();
    // A 20 x 10 x 40 mm block, inner face at y = 0, as 12 ASCII STL facets.
    let (x, y, z) = (0.01, 0.01, 0.04);
    let c = |i: usize| {
        [
            if i & 1 == 1 { x } else { -x },
            if i & 2 == 2 { y } else { 0.0 },
            if i & 4 == 4 { z } else { 0.0 },
        ]
    };
    let quads = [
        [0, 1, 3, 2],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 3, 7, 6],
        [0, 2, 6, 4],
        [1, 3, 7, 5],
    ];
    let mut stl = String::from("solid finger\n");
    for q in quads {
        for t in [[q[0], q[1], q[2]], [q[0], q[2], q[3]]] {
            stl += "facet normal 0 0 0\n outer loop\n";
            for i in t {
                let v = c(i);
                stl += &format!("  vertex {} {} {}\n", v[0], v[1], v[2]);
            }
            stl += " endloop\nendfacet\n";
        }
    }
    stl += "endsolid finger\n";
    std::fs::write(pkg.join("meshes/finger.stl"), stl).unwrap();
    let urdf = tmp.join("elsewhere/g.urdf");
    std::fs::create_dir_all(urdf.parent().unwrap()).unwrap();
    let mesh = r#"<mesh filename="package://girth_test_gripper/meshes/finger.stl"/>"#;
    std::fs::write(
        &urdf,
        format!(
            r#"<robot name="pkg_gripper">
  <link name="palm"><collision><origin xyz="0 0 0.02"/><geometry><box size="0.04 0.12 0.04"/></geometry></collision></link>
  <link name="f1"><collision><geometry>{mesh}</geometry></collision></link>
  <link name="f2"><collision><origin rpy="0 0 3.14159265358979"/><geometry>{mesh}</geometry></collision></link>
  <joint name="j1" type="prismatic"><parent link="palm"/><child link="f1"/><origin xyz="0 0 0.04"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.025" effort="30" velocity="0.1"/></joint>
  <joint name="j2" type="prismatic"><parent link="palm"/><child link="f2"/><origin xyz="0 0 0.04"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.025" effort="30" velocity="0.1"/><mimic joint="j1"/></joint>
</robot>"#
        ),
    )
    .unwrap();
    (urdf, tmp.join("ws"))
}

#[test]
fn package_meshes_resolve_through_the_package_paths_option() {
    let tmp = tempfile::tempdir().unwrap();
    let (urdf, ws) = package_fixture(tmp.path());
    // Without a place to look: a clear error naming the package:// rule. The library reads no
    // environment (ROS_PACKAGE_PATH is the CLI's to pass), so this holds whatever it is set to.
    let e = Gripper::from_urdf(&urdf, &UrdfOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("package://girth_test_gripper/meshes/finger.stl")
            && e.contains("--package-path"),
        "{e}"
    );
    let g = Gripper::from_urdf(
        &urdf,
        &UrdfOptions {
            hand_link: None,
            package_paths: vec![ws],
        },
    )
    .unwrap();
    // Faces on the joint axis at q = 0, 25 mm travel each: 0–50 mm; pad = the block's 20 × 40 mm.
    assert!(
        g.min_width_m.abs() < 1e-9 && (g.max_width_m - 0.05).abs() < 1e-9,
        "{g:?}"
    );
    assert!(
        (g.pad_size_m[0] - 0.02).abs() < 1e-9 && (g.pad_size_m[1] - 0.04).abs() < 1e-9,
        "{:?}",
        g.pad_size_m
    );
}

#[test]
fn package_meshes_resolve_through_ros_package_path_and_the_flag() {
    let tmp = tempfile::tempdir().unwrap();
    let (urdf, ws) = package_fixture(tmp.path());
    let rpp = std::env::join_paths([tmp.path().join("nothing_here"), ws.join("src")]).unwrap();
    let out = girth()
        .args(["gripper", "info", "--json", "-"])
        .arg(&urdf)
        .env("ROS_PACKAGE_PATH", &rpp)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(
        (v["max_width_m"].as_f64().unwrap() - 0.05).abs() < 1e-9,
        "{v}"
    );
    let out = girth()
        .args(["gripper", "info", "--json", "-", "--package-path"])
        .arg(&ws)
        .arg(&urdf)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = girth()
        .args(["gripper", "info"])
        .arg(&urdf)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("not found"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `gripper info --json OUT|-`: to a file (the text summary still printed), to stdout, and the
/// old bare-flag spelling `--json URDF` refused without touching the URDF.
#[test]
fn info_json_goes_to_a_file_or_stdout_and_the_old_spelling_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let urdf = bundled("franka_hand.urdf");
    let out_path = tmp.path().join("hand.json");
    let out = girth()
        .args(["gripper", "info", "--json"])
        .arg(&out_path)
        .arg(&urdf)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("opening      0.0 – 80.0 mm"));
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out_path).unwrap()).unwrap();
    let out = girth()
        .args(["gripper", "info", "--json", "-"])
        .arg(&urdf)
        .output()
        .unwrap();
    let stdout: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(file, stdout);
    let copy = tmp.path().join("copy.urdf");
    std::fs::copy(&urdf, &copy).unwrap();
    let before = std::fs::read(&copy).unwrap();
    let out = girth()
        .args(["gripper", "info", "--json"])
        .arg(&copy)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        std::fs::read(&copy).unwrap(),
        before,
        "the URDF was overwritten"
    );
}
