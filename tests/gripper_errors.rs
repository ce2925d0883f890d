//! Malformed gripper URDFs, written into a temporary directory, give errors that name what is
//! wrong; and a gripper can be read in any orientation of its hand link.

use std::path::{Path, PathBuf};

use girth::gripper::{Gripper, GripperError, UrdfOptions};

/// A two-finger prismatic gripper: palm box, two finger boxes. `{F1}` / `{F2}` are the fingers'
/// collision geometry, `{L1}` / `{L2}` the joints' limit elements, `{M2}` finger 2's mimic.
const TEMPLATE: &str = r#"<?xml version="1.0"?>
<robot name="t">
  <link name="palm"><collision><origin xyz="0 0 0.02"/><geometry>{PALM}</geometry></collision></link>
  <link name="f1"><collision><origin xyz="0 0.005 0.02"/><geometry>{F1}</geometry></collision></link>
  <link name="f2"><collision><origin xyz="0 -0.005 0.02"/><geometry>{F2}</geometry></collision></link>
  <joint name="j1" type="prismatic"><parent link="palm"/><child link="f1"/><origin xyz="0 0 0.04"/>
    <axis xyz="0 1 0"/>{L1}</joint>
  <joint name="j2" type="prismatic"><parent link="palm"/><child link="f2"/><origin xyz="0 0 0.04"/>
    <axis xyz="0 -1 0"/>{L2}{M2}</joint>
</robot>"#;

const BOX: &str = r#"<box size="0.02 0.01 0.04"/>"#;
const LIMIT: &str = r#"<limit lower="0" upper="0.03" effort="25" velocity="0.1"/>"#;

fn urdf(dir: &Path, name: &str, subs: &[(&str, &str)]) -> PathBuf {
    let mut s = TEMPLATE.to_string();
    let defaults = [
        ("{PALM}", r#"<box size="0.04 0.1 0.04"/>"#),
        ("{F1}", BOX),
        ("{F2}", BOX),
        ("{L1}", LIMIT),
        ("{L2}", LIMIT),
        ("{M2}", r#"<mimic joint="j1"/>"#),
    ];
    for (k, v) in defaults {
        let v = subs.iter().find(|(a, _)| *a == k).map_or(v, |(_, b)| b);
        s = s.replace(k, v);
    }
    let p = dir.join(name);
    std::fs::write(&p, s).unwrap();
    p
}

fn read(p: &Path) -> Result<Gripper, GripperError> {
    Gripper::from_urdf(p, &UrdfOptions::default())
}

#[test]
fn the_template_itself_reads_as_a_0_to_60_mm_gripper() {
    let tmp = tempfile::tempdir().unwrap();
    let g = read(&urdf(tmp.path(), "ok.urdf", &[])).unwrap();
    // Each finger's inner face is on its joint origin at q = 0 and travels 30 mm.
    assert!(
        g.min_width_m.abs() < 1e-12 && (g.max_width_m - 0.06).abs() < 1e-12,
        "{g:?}"
    );
    assert_eq!(g.pad_size_m, [0.02, 0.04]);
    assert_eq!(g.max_force_n, 25.0);
    assert_eq!(g.mass_kg, None, "no <inertial> given");
}

#[test]
fn one_finger_is_not_a_gripper_and_the_error_says_what_was_found() {
    let tmp = tempfile::tempdir().unwrap();
    // Finger 2's joint fixed: only f1 moves.
    let p = tmp.path().join("one.urdf");
    let text = std::fs::read_to_string(urdf(tmp.path(), "x.urdf", &[("{M2}", "")]))
        .unwrap()
        .replace(r#"name="j2" type="prismatic""#, r#"name="j2" type="fixed""#);
    std::fs::write(&p, text).unwrap();
    let e = read(&p).unwrap_err();
    assert!(matches!(e, GripperError::NotTwoFingers { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("only one moving link") && msg.contains("`f1`") && msg.contains("one.urdf"),
        "{msg}"
    );
}

#[test]
fn fingers_without_collision_geometry_are_not_found() {
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("bare.urdf");
    let text = std::fs::read_to_string(urdf(tmp.path(), "x.urdf", &[])).unwrap();
    let text = text.replace(r#"<link name="f1"><collision><origin xyz="0 0.005 0.02"/><geometry><box size="0.02 0.01 0.04"/></geometry></collision></link>"#, r#"<link name="f1"/>"#);
    let text = text.replace(r#"<link name="f2"><collision><origin xyz="0 -0.005 0.02"/><geometry><box size="0.02 0.01 0.04"/></geometry></collision></link>"#, r#"<link name="f2"/>"#);
    std::fs::write(&p, text).unwrap();
    let msg = read(&p).unwrap_err().to_string();
    assert!(
        msg.contains("no two fingers")
            && msg.contains(
                "no link that a prismatic or revolute joint moves has collision geometry"
            ),
        "{msg}"
    );
}

#[test]
fn a_finger_joint_without_limits_is_named() {
    let tmp = tempfile::tempdir().unwrap();
    let e = read(&urdf(tmp.path(), "nolimit.urdf", &[("{L1}", "")])).unwrap_err();
    assert!(
        matches!(&e, GripperError::JointWithoutLimits { joint, .. } if joint == "j1"),
        "{e}"
    );
    assert!(
        e.to_string().contains("`j1`") && e.to_string().contains("<limit>"),
        "{e}"
    );
}

#[test]
fn a_missing_palm_mesh_names_the_file_and_where_it_was_looked_for() {
    let tmp = tempfile::tempdir().unwrap();
    let e = read(&urdf(
        tmp.path(),
        "m.urdf",
        &[("{PALM}", r#"<mesh filename="meshes/palm.stl"/>"#)],
    ))
    .unwrap_err();
    let GripperError::MissingMesh { link, tried, .. } = &e else {
        panic!("{e}")
    };
    assert_eq!(link, "palm");
    assert_eq!(tried, &[tmp.path().join("meshes/palm.stl")]);
    let msg = e.to_string();
    assert!(
        msg.contains("meshes/palm.stl") && msg.contains("relative to the URDF"),
        "{msg}"
    );
    // package:// with nowhere to look says how to give a place.
    let e = read(&urdf(
        tmp.path(),
        "p.urdf",
        &[(
            "{PALM}",
            r#"<mesh filename="package://nopkg_for_girth_test/palm.stl"/>"#,
        )],
    ))
    .unwrap_err();
    assert!(e.to_string().contains("--package-path"), "{e}");
}

#[test]
fn both_finger_meshes_missing_is_an_error_but_one_borrows_its_twin() {
    let tmp = tempfile::tempdir().unwrap();
    let e = read(&urdf(
        tmp.path(),
        "m2.urdf",
        &[
            ("{F1}", r#"<mesh filename="gone1.obj"/>"#),
            ("{F2}", r#"<mesh filename="gone2.obj"/>"#),
        ],
    ))
    .unwrap_err();
    assert!(
        matches!(&e, GripperError::MissingMesh { link, .. } if link == "f1"),
        "{e}"
    );
    // One missing: the mirror finger's box, turned half a turn about the approach axis, stands in,
    // so the opening is what the two boxes give (0-60 mm) and a warning says so.
    let g = read(&urdf(
        tmp.path(),
        "m1.urdf",
        &[("{F1}", r#"<mesh filename="gone1.obj"/>"#)],
    ))
    .unwrap();
    assert!(
        (g.max_width_m - 0.06).abs() < 1e-9 && g.min_width_m.abs() < 1e-9,
        "{g:?}"
    );
    assert_eq!(g.warnings.len(), 1);
    assert!(
        g.warnings[0].contains("gone1.obj") && g.warnings[0].contains("`f2`"),
        "{}",
        g.warnings[0]
    );
}

/// The error and its sources, `: `-separated, as the CLI prints them.
fn chain(e: &dyn std::error::Error) -> String {
    let mut out = e.to_string();
    let mut cur = e.source();
    while let Some(c) = cur {
        out += &format!(": {c}");
        cur = c.source();
    }
    out
}

#[test]
fn unparseable_urdf_and_mesh_are_reported_with_their_paths() {
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("broken.urdf");
    std::fs::write(&p, "<robot name='x'><link name='a'>").unwrap();
    let e = read(&p).unwrap_err();
    assert!(
        matches!(e, GripperError::Parse { .. }) && e.to_string().contains("broken.urdf"),
        "{e}"
    );
    std::fs::write(tmp.path().join("bad.stl"), "this is no mesh").unwrap();
    let e = read(&urdf(
        tmp.path(),
        "badmesh.urdf",
        &[("{PALM}", r#"<mesh filename="bad.stl"/>"#)],
    ))
    .unwrap_err();
    // The link's error names the link; its source (the mesh's error) names the file.
    let chain = chain(&e);
    assert!(
        matches!(e, GripperError::Mesh { .. })
            && chain.contains("bad.stl")
            && chain.contains("palm"),
        "{chain}"
    );
    let e = read(&tmp.path().join("absent.urdf")).unwrap_err();
    assert!(
        matches!(e, GripperError::Read { .. }) && e.to_string().contains("absent.urdf"),
        "{e}"
    );
}

#[test]
fn unknown_hand_link_and_bad_mimic_are_named() {
    let tmp = tempfile::tempdir().unwrap();
    let p = urdf(tmp.path(), "ok.urdf", &[]);
    let e = Gripper::from_urdf(
        &p,
        &UrdfOptions {
            hand_link: Some("wrist".into()),
            package_paths: vec![],
        },
    )
    .unwrap_err();
    assert!(
        matches!(e, GripperError::UnknownLink { .. })
            && e.to_string().contains("`wrist`")
            && e.to_string().contains("palm"),
        "{e}"
    );
    let e = read(&urdf(
        tmp.path(),
        "mimic.urdf",
        &[("{M2}", r#"<mimic joint="j9"/>"#)],
    ))
    .unwrap_err();
    assert!(
        matches!(e, GripperError::BadMimic { .. }) && e.to_string().contains("`j9`"),
        "{e}"
    );
}

#[test]
fn a_hand_closing_along_x_and_approaching_along_minus_y_gets_its_frame_from_the_motion() {
    // The template turned: joints along ±x, fingers toward −y. Build it by text replacement.
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("turned.urdf");
    let t = r#"<?xml version="1.0"?>
<robot name="turned">
  <link name="palm"><collision><origin xyz="0 -0.02 0"/><geometry><box size="0.1 0.04 0.04"/></geometry></collision></link>
  <link name="f1"><collision><origin xyz="0.005 -0.02 0"/><geometry><box size="0.01 0.04 0.02"/></geometry></collision></link>
  <link name="f2"><collision><origin xyz="-0.005 -0.02 0"/><geometry><box size="0.01 0.04 0.02"/></geometry></collision></link>
  <joint name="j1" type="prismatic"><parent link="palm"/><child link="f1"/><origin xyz="0 -0.04 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.03" effort="25" velocity="0.1"/></joint>
  <joint name="j2" type="prismatic"><parent link="palm"/><child link="f2"/><origin xyz="0 -0.04 0"/><axis xyz="-1 0 0"/>
    <limit lower="0" upper="0.03" effort="25" velocity="0.1"/><mimic joint="j1"/></joint>
</robot>"#;
    std::fs::write(&p, t).unwrap();
    let g = read(&p).unwrap();
    assert!((g.max_width_m - 0.06).abs() < 1e-9);
    let r = g.tcp_in_hand_link.rotation;
    // Hand y (closing) is the link's +x; hand z (approach) the link's −y.
    assert!((r * nalgebra::Vector3::y() - nalgebra::Vector3::x()).norm() < 1e-9);
    assert!((r * nalgebra::Vector3::z() + nalgebra::Vector3::y()).norm() < 1e-9);
    // TCP between the pads' centres: 40 mm + 20 mm down the fingers.
    assert!(
        (g.tcp_in_hand_link.translation.vector - nalgebra::Vector3::new(0.0, -0.06, 0.0)).norm()
            < 1e-9
    );
    // Pad: the finger box's 20 mm (along link z = hand x) by 40 mm (along link y = hand z).
    assert!(
        (g.pad_size_m[0] - 0.02).abs() < 1e-12 && (g.pad_size_m[1] - 0.04).abs() < 1e-12,
        "{:?}",
        g.pad_size_m
    );
}

/// Regression: a hand fixed to a ring of fixed joints made `girth gripper info` spin forever
/// (`body_root` climbed the ring looking for its start). The loop is refused when the tree is
/// built, naming its joints, and the CLI answers at once.
#[test]
fn fixed_joints_in_a_loop_are_refused_naming_them_without_hanging() {
    let tmp = tempfile::tempdir().unwrap();
    // The template's palm, mounted by a fixed joint on `a` of the ring base → a → base.
    let ring = r#"<link name="base"/><link name="a"/>
  <joint name="ring_1" type="fixed"><parent link="base"/><child link="a"/></joint>
  <joint name="ring_2" type="fixed"><parent link="a"/><child link="base"/></joint>
  <joint name="mount" type="fixed"><parent link="a"/><child link="palm"/></joint>
</robot>"#;
    let p = urdf(tmp.path(), "loop.urdf", &[]);
    let text = std::fs::read_to_string(&p)
        .unwrap()
        .replace("</robot>", ring);
    std::fs::write(&p, text).unwrap();
    // The CLI first (a regression would hang the library call): exit 2 within seconds.
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_girth"))
        .args(["gripper", "info"])
        .arg(&p)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t0.elapsed() > std::time::Duration::from_secs(20) {
            child.kill().unwrap();
            panic!("girth gripper info on a looped URDF did not return within 20 s");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    assert_eq!(status.code(), Some(2));
    let e = read(&p).unwrap_err();
    assert!(matches!(e, GripperError::JointLoop { .. }), "{e:?}");
    let msg = e.to_string();
    assert!(
        msg.contains("`ring_1`") && msg.contains("`ring_2`") && !msg.contains("`mount`"),
        "{msg}"
    );
    assert!(msg.contains("loop") && msg.contains("loop.urdf"), "{msg}");
    // A joint from a link to itself is the smallest loop.
    let own = r#"<link name="c"/><joint name="own" type="fixed"><parent link="c"/><child link="c"/></joint></robot>"#;
    let q = urdf(tmp.path(), "own.urdf", &[]);
    let text = std::fs::read_to_string(&q)
        .unwrap()
        .replace("</robot>", own);
    std::fs::write(&q, text).unwrap();
    let e = read(&q).unwrap_err().to_string();
    assert!(e.contains("joints `own` form a loop"), "{e}");
}
