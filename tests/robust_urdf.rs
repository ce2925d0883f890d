//! URDF errors name the real cause (issue 11's reproducers, each a mutation of the bundled Franka
//! hand): a duplicate joint name is not a "mimic cycle", a non-finite origin is not "no two
//! fingers found", and axis `0 0 0` or `upper = 1e300` are errors, not a gripper.

use std::path::Path;
use std::time::{Duration, Instant};

use girth::gripper::{Gripper, UrdfOptions};

fn franka() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("grippers/franka_hand.urdf"))
        .unwrap()
}

/// Reads `text` as `dir/name.urdf` and returns the error's text (with its causes).
fn error_of(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(format!("{name}.urdf"));
    std::fs::write(&p, text).unwrap();
    let t = Instant::now();
    let r = Gripper::from_urdf(&p, &UrdfOptions::default());
    assert!(
        t.elapsed() < Duration::from_secs(2),
        "{name} took {:?}",
        t.elapsed()
    );
    let e = match r {
        Ok(g) => panic!(
            "{name}: read as a gripper {:.3}–{:.3} m",
            g.min_width_m, g.max_width_m
        ),
        Err(e) => e,
    };
    let mut s = e.to_string();
    let mut src = std::error::Error::source(&e);
    while let Some(c) = src {
        s += &format!(": {c}");
        src = c.source();
    }
    s
}

const JOINT2: &str = r#"<joint name="finger_joint2""#;
const ORIGIN1: &str = "<origin xyz=\"0 0 0.0584\" rpy=\"0 0 0\"/>\n    <axis xyz=\"0 1 0\"/>";
const HAND_BOX: &str = r#"<geometry><mesh filename="meshes/franka_hand_body.stl"/></geometry>"#;

#[test]
fn robust_urdf_errors_name_the_real_cause() {
    let dir = tempfile::tempdir().unwrap();
    // The bundled meshes/, so the hand's own meshes resolve beside the mutated copies.
    std::os::unix::fs::symlink(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("grippers/meshes"),
        dir.path().join("meshes"),
    )
    .unwrap();
    let b = franka();
    assert!(b.contains(JOINT2) && b.contains(ORIGIN1) && b.contains(HAND_BOX));
    let end = "</robot>";
    let cases: Vec<(&str, String, &[&str])> = vec![
        (
            "duplicate_joint",
            b.replace(JOINT2, r#"<joint name="finger_joint1""#),
            &["two joints are named `finger_joint1`"],
        ),
        (
            "link_cycle",
            b.replace(
                end,
                r#"<joint name="loop" type="fixed"><parent link="left_finger"/><child link="hand"/></joint></robot>"#,
            ),
            &["form a loop", "`loop`"],
        ),
        (
            "fixed_loop",
            b.replace(
                end,
                r#"<link name="a"/><link name="b"/><joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint><joint name="ba" type="fixed"><parent link="b"/><child link="a"/></joint></robot>"#,
            ),
            &["form a loop", "`ab`", "`ba`"],
        ),
        (
            "own_parent",
            b.replace(
                end,
                r#"<link name="c"/><joint name="cc" type="fixed"><parent link="c"/><child link="c"/></joint></robot>"#,
            ),
            &["joints `cc` form a loop"],
        ),
        (
            "origin_inf",
            b.replacen(
                ORIGIN1,
                "<origin xyz=\"inf 0 0.0584\" rpy=\"0 0 0\"/>\n    <axis xyz=\"0 1 0\"/>",
                1,
            ),
            &["joint `finger_joint1`", "xyz=\"inf 0 0.0584\"", "not finite"],
        ),
        (
            "axis_zero",
            b.replacen(r#"<axis xyz="0 1 0"/>"#, r#"<axis xyz="0 0 0"/>"#, 1),
            &["joint `finger_joint1`", "<axis xyz=\"0 0 0\"> has no direction"],
        ),
        (
            "upper_huge",
            b.replacen(r#"upper="0.04""#, r#"upper="1e300""#, 1),
            &["joint `finger_joint1`", "upper=\"1e300\""],
        ),
        (
            "bad_float",
            b.replacen(r#"size="0.0175 0.012 0.0175""#, r#"size="0.0175 0.0x12 0.0175""#, 1),
            &["line 39", "<box> size=\"0.0175 0.0x12 0.0175\""],
        ),
        (
            "bad_limit",
            b.replacen(r#"upper="0.04""#, r#"upper="0.0x4""#, 1),
            &["line ", "<limit> upper=\"0.0x4\" is not a number"],
        ),
        (
            "mesh_folder",
            b.replace(HAND_BOX, r#"<geometry><mesh filename="meshes"/></geometry>"#),
            &["link `hand`", "`meshes` is a folder"],
        ),
        (
            "scale_zero",
            b.replace(HAND_BOX, r#"<geometry><mesh filename="m.obj" scale="0 0 0"/></geometry>"#),
            &["link `hand`", "scale=\"0 0 0\""],
        ),
    ];
    std::fs::create_dir_all(dir.path().join("meshes")).unwrap();
    std::fs::write(
        dir.path().join("m.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n",
    )
    .unwrap();
    for (name, text, needles) in &cases {
        let e = error_of(dir.path(), name, text);
        for n in *needles {
            assert!(e.contains(n), "{name}: {n:?} not in: {e}");
        }
        assert!(
            e.contains(&format!("{name}.urdf")) || e.contains("link `"),
            "{name}: {e}"
        );
    }
}
