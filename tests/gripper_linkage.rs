//! A 2F-85-style linkage built the way the ROS-Industrial description builds it (every axis
//! `1 0 0`, the right side turned half a turn about z, pads as separate links on fixed joints) and
//! mounted at the end of a two-joint arm: girth must find the hand under the arm, merge each pad
//! into its finger and read the same figures as the bundled 2F-85.

use girth::gripper::{Gripper, UrdfOptions};

const L: f64 = 0.057;
const PHI0: f64 = 0.693133;
const YP: f64 = 0.0306;
const ZP: f64 = 0.0549;
const T: f64 = 0.024520;

fn side(name: &str, sign: f64, yaw: f64) -> String {
    let mimic_outer = if name == "left" {
        String::new()
    } else {
        r#"<mimic joint="finger_joint" multiplier="1"/>"#.to_string()
    };
    let outer_name = if name == "left" {
        "finger_joint".to_string()
    } else {
        format!("{name}_outer_knuckle_joint")
    };
    format!(
        r#"
  <link name="{name}_outer_knuckle"><collision><origin xyz="0 0 {h}"/><geometry><box size="0.014 0.008 {L}"/></geometry></collision></link>
  <link name="{name}_outer_finger"><collision><origin xyz="0 0.002 {h}"/><geometry><box size="0.014 0.004 0.02"/></geometry></collision></link>
  <link name="{name}_inner_knuckle"><collision><origin xyz="0 0 {h}"/><geometry><box size="0.014 0.006 {L}"/></geometry></collision></link>
  <link name="{name}_inner_finger"><collision><origin xyz="0 -0.00626 0.003"/><geometry><box size="0.022 0.02252 0.018"/></geometry></collision></link>
  <link name="{name}_inner_finger_pad"><collision><geometry><box size="0.022 0.007 0.0375"/></geometry></collision></link>
  <joint name="{outer_name}" type="revolute"><parent link="base_link"/><child link="{name}_outer_knuckle"/>
    <origin xyz="0 {y} {ZP}" rpy="{r} 0 {yaw}"/><axis xyz="1 0 0"/><limit lower="0" upper="0.8" effort="12.824" velocity="2"/>{mimic_outer}</joint>
  <joint name="{name}_outer_finger_joint" type="fixed"><parent link="{name}_outer_knuckle"/><child link="{name}_outer_finger"/></joint>
  <joint name="{name}_inner_knuckle_joint" type="revolute"><parent link="base_link"/><child link="{name}_inner_knuckle"/>
    <origin xyz="0 {yb} 0.0614" rpy="{r} 0 {yaw}"/><axis xyz="1 0 0"/><limit lower="0" upper="0.8" effort="1" velocity="2"/>
    <mimic joint="finger_joint" multiplier="1"/></joint>
  <joint name="{name}_inner_finger_joint" type="revolute"><parent link="{name}_outer_finger"/><child link="{name}_inner_finger"/>
    <origin xyz="0 0 {L}" rpy="{PHI0} 0 0"/><axis xyz="1 0 0"/><limit lower="-0.8" upper="0" effort="1" velocity="2"/>
    <mimic joint="finger_joint" multiplier="-1"/></joint>
  <joint name="{name}_inner_finger_pad_joint" type="fixed"><parent link="{name}_inner_finger"/><child link="{name}_inner_finger_pad"/>
    <origin xyz="0 {pad_y} 0.01275"/></joint>"#,
        h = L / 2.0,
        y = sign * YP,
        yb = sign * 0.0127,
        r = -PHI0,
        pad_y = -(T - 0.0035),
    )
}

fn urdf() -> String {
    format!(
        r#"<robot name="arm_with_2f85">
  <link name="world"/>
  <link name="upper"><collision><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.04" length="0.3"/></geometry></collision></link>
  <link name="fore"><collision><origin xyz="0 0 0.12"/><geometry><cylinder radius="0.035" length="0.24"/></geometry></collision></link>
  <link name="flange"/>
  <link name="base_link"><collision><origin xyz="0 0 0.0305"/><geometry><cylinder radius="0.0375" length="0.061"/></geometry></collision></link>
  <joint name="shoulder" type="revolute"><parent link="world"/><child link="upper"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="50" velocity="1"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/><origin xyz="0 0 0.3" rpy="0 1.2 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="30" velocity="1"/></joint>
  <joint name="flange_joint" type="fixed"><parent link="fore"/><child link="flange"/><origin xyz="0 0 0.24"/></joint>
  <joint name="coupling" type="fixed"><parent link="flange"/><child link="base_link"/><origin rpy="0 0 0.3"/></joint>
  {left}
  {right}
</robot>"#,
        left = side("left", 1.0, 0.0),
        right = side("right", -1.0, std::f64::consts::PI),
    )
}

#[test]
fn ros_industrial_style_2f85_on_an_arm_reads_like_the_bundled_one() {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("arm.urdf");
    std::fs::write(&path, urdf()).unwrap();
    let g = Gripper::from_urdf(&path, &UrdfOptions::default()).unwrap();
    assert_eq!(
        g.hand_link, "base_link",
        "the hand under the arm, not the arm's root"
    );
    assert_eq!(
        (g.fingers[0].link.as_str(), g.fingers[1].link.as_str()),
        ("left_inner_finger", "right_inner_finger")
    );
    // Same pad faces as the bundled 2F-85: 85 mm open, touching at 0.8 rad; the pad link's box is
    // merged into its finger, so the pad reads 22 x 37.5 mm (1 mm bound of the issue; exact here).
    assert!(
        g.min_width_m.abs() < 1e-6 && (g.max_width_m - 0.085).abs() < 1e-6,
        "{} {}",
        g.min_width_m,
        g.max_width_m
    );
    assert!(
        (g.pad_size_m[0] - 0.022).abs() < 1e-9 && (g.pad_size_m[1] - 0.0375).abs() < 1e-9,
        "{:?}",
        g.pad_size_m
    );
    // Virtual work, as for the bundled one: 12.824 N m over a 54.57 mm lever.
    assert!((g.max_force_n - 235.0).abs() < 1.0, "{}", g.max_force_n);
    // The arm stays out: the palm is the base only, the knuckles and outer fingers are linkage.
    assert!(g.palm.iter().all(|s| s.link == "base_link"));
    assert_eq!(g.linkage.len(), 4);
    // Hand frame: the base's +z is the approach, its +y the closing axis.
    assert!(
        g.tcp_in_hand_link.rotation.angle() < 1e-9,
        "{}",
        g.tcp_in_hand_link.rotation
    );
    // Right finger frame turned half a turn: its pad normal still points at the left finger.
    let n = g.fingers[1].pose_at(0.04).rotation * g.fingers[1].pad_normal;
    assert!((n - nalgebra::Vector3::y()).norm() < 1e-9, "{n}");
}
