//! The real whole-arm Panda URDF from `shared/grippers-upstream/panda/` (not copied into the
//! repository): girth must find the hand at the end of the arm and read 0–80 mm from its OBJ
//! collision meshes. Skipped when `shared/` is absent; under CI (`CI` set) `shared_dir` fails
//! instead, since `.ci/run` provides it.

use girth::gripper::{Gripper, UrdfOptions};

fn panda() -> Option<std::path::PathBuf> {
    let Some(shared) = girth::testing::shared_dir() else {
        eprintln!("skipped: shared/ not found (set GIRTH_SHARED)");
        return None;
    };
    Some(shared.join("grippers-upstream/panda/urdf/panda.urdf"))
}

#[test]
fn whole_arm_panda_reads_as_0_to_80_mm_from_its_obj_collision_meshes() {
    let Some(path) = panda() else { return };
    let g = Gripper::from_urdf(&path, &UrdfOptions::default()).unwrap();
    assert_eq!(g.hand_link, "panda_hand");
    assert_eq!(
        (g.fingers[0].link.as_str(), g.fingers[1].link.as_str()),
        ("panda_leftfinger", "panda_rightfinger")
    );
    // Data sheet: 0–80 mm. The finger mesh's inner face sits 0.2 mm behind the joint axis
    // (its least y is −0.000203 m), so the opening reads 0.4 mm under 80 mm: within the 1 mm bound.
    assert!(g.min_width_m.abs() < 1e-3, "{}", g.min_width_m);
    assert!((g.max_width_m - 0.080).abs() < 1e-3, "{}", g.max_width_m);
    // The fingertip's flat face in finger-high-quality.obj spans x ±8.7 mm and z 36–54 mm.
    assert!(
        (g.pad_size_m[0] - 0.0175).abs() < 1e-3 && (g.pad_size_m[1] - 0.0178).abs() < 1e-3,
        "{:?}",
        g.pad_size_m
    );
    // franka_description puts the TCP 103.4 mm beyond the hand flange.
    assert!(
        (g.tcp_in_hand_link.translation.z - 0.1034).abs() < 1e-3,
        "{}",
        g.tcp_in_hand_link.translation
    );
    assert!(
        g.tcp_in_hand_link.rotation.angle() < 1e-9,
        "the approach is the hand link's +z"
    );
    // URDF effort of panda_finger_joint1 (N, prismatic: the grip force directly).
    assert_eq!(g.max_force_n, 20.0);
    // panda_hand 0.81 kg + two fingers of 0.1 kg.
    assert!((g.mass_kg.unwrap() - 1.01).abs() < 1e-9);
    // The upstream file points the left finger's collision at visual/finger.obj, which is not
    // shipped: the right finger's mesh stands in, and a warning says so.
    assert_eq!(g.warnings.len(), 1, "{:?}", g.warnings);
    assert!(
        g.warnings[0].contains("visual/finger.obj"),
        "{}",
        g.warnings[0]
    );
    // The arm's links stay out of the gripper: palm = the hand (+ the TCP marker link).
    assert!(
        g.palm.iter().all(|s| s.link == "panda_hand"),
        "{:?}",
        g.palm
    );
}

#[test]
fn panda_with_an_explicit_hand_link_above_the_hand_reads_the_same() {
    let Some(path) = panda() else { return };
    let auto = Gripper::from_urdf(&path, &UrdfOptions::default()).unwrap();
    let g = Gripper::from_urdf(
        &path,
        &UrdfOptions {
            hand_link: Some("panda_link8".into()),
            package_paths: vec![],
        },
    )
    .unwrap();
    assert_eq!(g.hand_link, "panda_link8");
    assert!((g.max_width_m - auto.max_width_m).abs() < 1e-12);
    // panda_link8 -> panda_hand turns by −45° about z; the TCP's pose in link8 carries that turn.
    let expect =
        nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, -std::f64::consts::FRAC_PI_4);
    assert!(
        g.tcp_in_hand_link.rotation.angle_to(&expect) < 1e-9,
        "{}",
        g.tcp_in_hand_link.rotation
    );
    // A link above a moving arm joint is no hand: the fingers' chains would carry arm joints.
    let e = Gripper::from_urdf(
        &path,
        &UrdfOptions {
            hand_link: Some("panda_link5".into()),
            package_paths: vec![],
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("below the hand link"), "{e}");
}

#[test]
fn the_panda_arm_without_its_fingers_is_no_gripper_and_says_what_it_found() {
    let Some(path) = panda() else { return };
    // Drop the two finger joints (in a temporary copy; the arm's meshes are never loaded, since
    // no finger pair is found).
    let text = std::fs::read_to_string(&path).unwrap();
    let mut out = String::new();
    let mut skip = false;
    for line in text.lines() {
        if line.contains(r#"<joint name="panda_finger_joint"#) {
            skip = true;
        }
        if !skip {
            out.push_str(line);
            out.push('\n');
        }
        if skip && line.contains("</joint>") {
            skip = false;
        }
    }
    assert!(!out.contains("panda_finger_joint1"));
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("arm_only.urdf");
    std::fs::write(&p, out).unwrap();
    let e = Gripper::from_urdf(&p, &UrdfOptions::default()).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("no two fingers")
            && msg.contains("`panda_link1` (joint `panda_joint1`)")
            && msg.contains("close toward each other"),
        "{msg}"
    );
}
