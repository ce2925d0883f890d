//! The hold test's sanity cases: physics statements that must hold or must fail, each argued
//! from the forces involved, on bundled grippers read from their URDFs.
//!
//! The scene: a camera looking straight down (gravity along camera `+z`) at a table 0.7 m away;
//! cylinders lie on it along camera `x`; the hand approaches along `+z` with the closing axis
//! along camera `y`, so the hand frame is the camera's axes at the TCP.
//!
//! Franka Hand (bundled URDF): 70 N per pad, pads 17.5 × 17.5 mm, 0.1 m/s per finger.

use std::path::{Path, PathBuf};

use girth::gripper::Gripper;
use girth::sim::{self, Environment, GraspPose, HoldParams, HoldResult, Object, SimError, Stage};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d::shape::SharedShape;

const TABLE_Z: f64 = 0.7;

use crate::common::{box_object, bundled_gripper as gripper, succeeded};

/// A cylinder of diameter `d` and length `len` lying on the table along camera `x`, centred
/// under the camera.
fn lying_cylinder(d: f64, len: f64, mass: f64) -> Object {
    crate::common::cylinder_along_x(-len / 2.0, TABLE_Z - d / 2.0, d, len, mass)
}

fn table() -> Environment {
    crate::common::table_at(TABLE_Z)
}

/// A top-down grasp across a lying cylinder `x_m` along its axis from the centre, the TCP
/// `raise_m` above the axis, pre-shaped to the diameter + 10 mm.
fn across(d: f64, x_m: f64, raise_m: f64, g: &Gripper) -> GraspPose {
    GraspPose {
        hand_cam: Isometry3::translation(x_m, 0.0, TABLE_Z - d / 2.0 - raise_m),
        opening_m: (d + 0.01).min(g.max_width_m),
    }
}

fn mu(friction: f64) -> HoldParams {
    HoldParams {
        friction,
        ..Default::default()
    }
}

/// Every trial of this file: peak penetration stays under 2 mm (the bound; measured
/// 0.05–0.6 mm, the most on the thin marker).
fn checked(r: HoldResult, what: &str) -> HoldResult {
    checked_within(r, what, 0.002)
}

/// [`checked`] with another penetration bound, metres.
fn checked_within(r: HoldResult, what: &str, bound_m: f64) -> HoldResult {
    assert!(
        r.penetration_max_m < bound_m,
        "{what}: peak penetration {:.3} mm",
        r.penetration_max_m * 1e3
    );
    eprintln!(
        "{what}: {} ({}), slip {:.2} mm, rotation {:.2}°, grip {:.1}/{:.1} N, pen {:.3} mm, {:.0} ms",
        r.stage.name(),
        r.detail,
        r.slip_m * 1e3,
        r.rotation_rad.to_degrees(),
        r.grip_force_n[0],
        r.grip_force_n[1],
        r.penetration_max_m * 1e3,
        r.wall_ms
    );
    r
}

/// The hold test of `grasp` on `obj` in `env` under `p`, [`checked`] and reported as `what`.
fn held(
    grasp: &GraspPose,
    g: &Gripper,
    obj: &Object,
    env: &Environment,
    p: &HoldParams,
    what: &str,
) -> HoldResult {
    checked(sim::hold(grasp, g, obj, env, p).unwrap(), what)
}

/// [`held`] with `obj` alone on the [`table`] under the default protocol.
fn held_alone(g: &Gripper, obj: &Object, grasp: &GraspPose, what: &str) -> HoldResult {
    held(grasp, g, obj, &table(), &HoldParams::default(), what)
}

#[test]
fn a_centre_grasp_across_a_lone_60_mm_cylinder_holds_and_repeats_bit_for_bit() {
    let g = gripper("franka_hand.urdf");
    let obj = lying_cylinder(0.06, 0.15, 0.4);
    let grasp = across(0.06, 0.0, 0.0, &g);
    let r = held_alone(&g, &obj, &grasp, "centre, 60 mm, 0.4 kg");
    // Friction 2 μ F = 70 N against a weight of 3.9 N (×2 under a tug, ×2.9 at the shake's
    // peak): it cannot slide, so slip is only the contact springs' give (measured 0.02 mm).
    assert!(r.success && r.stage == Stage::Ok, "{r:?}");
    assert!(r.slip_m < 1e-3, "slip {} m", r.slip_m);
    // The motors stall at their cap: each pad pushes with 70 N (measured 70.0 N).
    for f in r.grip_force_n {
        assert!((f - 70.0).abs() < 0.02 * 70.0, "grip {f} N");
    }
    // Closed on the 32-gon prism: 59.71–60 mm across, less the pads' ~0.1 mm sink each.
    assert!(
        (r.opening_m - 0.06).abs() < 5e-4,
        "opening {} m",
        r.opening_m
    );
    assert!(
        r.object_motion_close_m < 1e-3,
        "{}",
        r.object_motion_close_m
    );
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    // All seven steps simulated: closing plus 1 + 0.5 + 5 × 0.5 + 2 × 1 s.
    assert!(
        r.sim_time_s > 6.0 && r.sim_time_s <= 7.0 + 1e-9,
        "{}",
        r.sim_time_s
    );
    // Determinism: the same inputs give the same verdict and numbers, bit for bit.
    let again = sim::hold(&grasp, &g, &obj, &table(), &HoldParams::default()).unwrap();
    assert_eq!(r, again);
    let json = |r: &HoldResult| {
        let mut v = serde_json::to_value(r).unwrap();
        v.as_object_mut().unwrap().remove("wall_ms");
        v.to_string()
    };
    assert_eq!(json(&r), json(&again));
}

#[test]
fn the_same_grasp_with_mu_0_05_slips_at_the_first_tug() {
    let g = gripper("franka_hand.urdf");
    let obj = lying_cylinder(0.06, 0.15, 0.4);
    let r = held(
        &across(0.06, 0.0, 0.0, &g),
        &g,
        &obj,
        &table(),
        &mu(0.05),
        "centre, μ 0.05",
    );
    // 2 μ F = 7.0 N of friction holds the 3.92 N weight through the lift, but the first tug
    // pulls straight out of the hand with another 3.92 N: 7.85 N > 7.0 N, so it slides out.
    assert_eq!(r.stage, Stage::DroppedTug, "{r:?}");
    assert!(!r.success && r.slip_m >= 0.02, "{r:?}");
}

#[test]
fn ten_cm_off_centre_on_a_long_1_kg_cylinder_rotates_out_and_the_centre_grasp_holds() {
    let g = gripper("franka_hand.urdf");
    let obj = lying_cylinder(0.06, 0.25, 1.0);
    // The weight's moment about the grasp line is m g d = 0.98 N m; the pads touch the
    // cylinder along a line across their 17.5 mm width, whose two ends resist turning about the
    // pad normal with at most μ F · 8.75 mm = 0.31 N m per pad, 0.61 N m for both: it turns
    // as soon as it is lifted, and the centre of mass swings out of the hand.
    let r = held_alone(
        &g,
        &obj,
        &across(0.06, 0.10, 0.0, &g),
        "10 cm off centre, 1 kg",
    );
    assert_eq!(r.stage, Stage::DroppedLift, "{r:?}");
    assert!(
        r.slip_m >= 0.02 && r.rotation_rad > 10f64.to_radians(),
        "{r:?}"
    );
    // At the centre the moment is zero and the same cylinder holds.
    let c = held_alone(&g, &obj, &across(0.06, 0.0, 0.0, &g), "centre, 1 kg");
    assert!(c.success, "{c:?}");
}

#[test]
fn an_open_hand_beside_the_object_holds_nothing() {
    let g = gripper("franka_hand.urdf");
    let obj = lying_cylinder(0.06, 0.15, 0.4);
    // 20 cm along the axis from the centre: 12.5 cm past the cylinder's end.
    let r = held_alone(&g, &obj, &across(0.06, 0.20, 0.0, &g), "beside");
    assert_eq!(r.stage, Stage::NoContact, "{r:?}");
    assert_eq!(r.grip_force_n, [0.0, 0.0]);
    // The fingers ran to their closed limit (0.4 mm short of touching).
    assert!(r.opening_m < 1e-3, "{}", r.opening_m);
    // Untouched, gravity off: it does not move (1e-18 m is the rounding of the ×10 world's
    // lengths back into metres).
    assert!(r.object_motion_close_m < 1e-12 && r.slip_m == 0.0, "{r:?}");
}

#[test]
fn a_15_mm_marker_gripped_across_holds() {
    let g = gripper("franka_hand.urdf");
    let obj = lying_cylinder(0.015, 0.14, 0.02);
    // The TCP is raised 2.5 mm so that the pads' lower edges (8.75 mm below it) clear the table.
    let r = held_alone(&g, &obj, &across(0.015, 0.0, 0.0025, &g), "marker");
    assert!(r.success, "{r:?}");
    // 70 N a pad against 0.2 N of weight: it cannot slide; the slip is the light body's jitter
    // in per-unit-mass contact springs (measured 1.00 mm; 0.10 mm in a 1:1 world).
    assert!(r.slip_m < 2e-3, "{r:?}");
    for f in r.grip_force_n {
        assert!((f - 70.0).abs() < 0.02 * 70.0, "grip {f} N");
    }
    // 14.93–15 mm across the 32-gon, less the pads' sink into the light marker (contact springs
    // are per unit mass: 0.57 mm measured, the most of all cases).
    assert!((r.opening_m - 0.015).abs() < 1.5e-3, "{}", r.opening_m);
}

#[test]
fn the_wsg_50_holds_the_60_mm_cylinder_at_its_own_force() {
    // Another bundled gripper: two prismatic jaws, 80 N, 0.42 m/s, 20 × 30 mm pads.
    let g = gripper("wsg50.urdf");
    let obj = lying_cylinder(0.06, 0.15, 0.4);
    let r = held_alone(&g, &obj, &across(0.06, 0.0, 0.0, &g), "centre, WSG 50");
    assert!(r.success && r.slip_m < 1e-3, "{r:?}");
    for f in r.grip_force_n {
        assert!((f - 80.0).abs() < 0.02 * 80.0, "grip {f} N");
    }
}

#[test]
fn fingers_starting_inside_a_neighbour_are_a_collision_and_one_on_the_way_an_approach_contact() {
    let g = gripper("franka_hand.urdf");
    let obj = lying_cylinder(0.06, 0.15, 0.4);
    let grasp = across(0.06, 0.0, 0.0, &g);
    let block = |centre: Point3<f64>, half: [f32; 3]| {
        box_object(
            Isometry3::translation(centre.x, centre.y, centre.z),
            half,
            0.2,
            "block",
        )
    };
    // The open fingers' pads span y ∈ ±[35, 47] mm; a block at y = 45 mm beside the cylinder
    // (which ends at y = 30 mm) holds the +y finger's pad.
    let mut env = table();
    env.others.push(block(
        Point3::new(0.0, 0.045, TABLE_Z - 0.02),
        [0.02, 0.006, 0.02],
    ));
    let r = held(
        &grasp,
        &g,
        &obj,
        &env,
        &HoldParams::default(),
        "finger in a neighbour",
    );
    assert_eq!(r.stage, Stage::Collision, "{r:?}");
    assert!(
        r.detail.contains("finger 0") && r.detail.contains("neighbour 0"),
        "{}",
        r.detail
    );
    // Its replay shows the open hand where it was checked, the pre-grasp 5 cm back along the
    // approach and the grasp pose, with the +y finger's body where the pad meets the block.
    let (rr, frames, _) =
        sim::replay(&grasp, &g, &obj, &env, &HoldParams::default(), 0.25).unwrap();
    assert_eq!(rr.stage, Stage::Collision);
    let phases: Vec<&str> = frames.iter().map(|f| f.phase).collect();
    assert_eq!(phases, ["pre-grasp", "grasp"]);
    let back = frames[1].hand_cam.translation.vector - frames[0].hand_cam.translation.vector;
    let z = grasp.hand_cam.rotation * Vector3::z();
    assert!((back - z * 0.05).norm() < 1e-9, "{back:?}");
    assert!(
        (frames[1].hand_cam.translation.vector - grasp.hand_cam.translation.vector).norm() < 1e-12
    );
    // The Franka's palm covers its fingers' footprint and the hand is 157 mm long, so after a
    // 5 cm approach every point the hand swept is inside the hand at one end or the other; with a
    // 20 cm approach, a plate 13 cm behind the TCP (27 mm behind the palm's back, 7 cm in front of
    // the pre-grasp fingers' tips) is free at both ends and hit on the way.
    let mut env = table();
    env.others.push(block(
        Point3::new(0.0, 0.0, TABLE_Z - 0.03 - 0.13),
        [0.02, 0.02, 0.002],
    ));
    let long = HoldParams {
        pregrasp_m: 0.2,
        ..Default::default()
    };
    let r = held(&grasp, &g, &obj, &env, &long, "neighbour on the way");
    assert_eq!(r.stage, Stage::Approach, "{r:?}");
    assert!(r.detail.contains("neighbour 0"), "{}", r.detail);
}

#[test]
fn a_neighbour_lying_on_the_object_pins_it_when_fixed_and_rides_along_when_dynamic() {
    let g = gripper("franka_hand.urdf");
    let obj = lying_cylinder(0.06, 0.15, 0.4);
    // A 0.1 kg plate resting on the cylinder's top 5 cm from the grasp (clear of the palm's
    // ±31.5 mm): fixed, it holds the cylinder down with any force the lift needs, more than the
    // pads' 2 μ F = 70 N of friction, so the cylinder is pulled out of the hand; dynamic, it
    // weighs 1 N and is lifted with the cylinder (or slides off it).
    let plate = box_object(
        Isometry3::translation(0.055, 0.0, TABLE_Z - 0.06 - 0.005),
        [0.015, 0.02, 0.005],
        0.1,
        "plate",
    );
    let mut env = table();
    env.others.push(plate);
    let grasp = across(0.06, 0.0, 0.0, &g);
    let fixed = held(
        &grasp,
        &g,
        &obj,
        &env,
        &HoldParams::default(),
        "pinned by a fixed plate",
    );
    assert_eq!(fixed.stage, Stage::DroppedLift, "{fixed:?}");
    let p = HoldParams {
        clutter: sim::Clutter::Dynamic,
        ..Default::default()
    };
    let dynamic = held(&grasp, &g, &obj, &env, &p, "under a dynamic plate");
    assert!(dynamic.success, "{dynamic:?}");
}

#[test]
fn a_grasp_on_a_generated_frame_holds_where_the_neighbours_let_it() {
    // datasets/clubs-style/sample, box_3: the spray can (id 3, 0.383 kg) lies between the tea
    // box (id 5), the cereal box (id 4) and the can (id 1). Object and neighbours from the
    // truth (the generator's collision parts), the box as environment.
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dir = root.join("datasets/clubs-style/sample/box_scenes/box_3/realsense_d415");
    let truth = girth::io::clubs::load_truth(&dir.join("truth/1534055357_truth.json")).unwrap();
    let container = girth::container::container_from_truth(&truth);
    let o = truth.objects.iter().find(|o| o.id == 3).unwrap();
    let obj = Object::from_truth(o, &dir).unwrap();
    let env = Environment::from_truth(&truth, &dir, 3, &container).unwrap();
    assert_eq!(env.others.len(), truth.objects.len() - 1);
    // The sample has the generator's collision parts for every object, so no body falls back
    // to a mesh hull (which would warn).
    assert!(truth.objects.iter().all(|o| o.collision_parts.is_some()));
    assert!(env.warnings.is_empty(), "{:?}", env.warnings);
    let g = gripper("franka_hand.urdf");
    let grasp_rolled = |roll_deg: f64| {
        let a = Vector3::from(o.axis_cam.unwrap());
        let down = env.gravity_cam.into_inner();
        let y = a.cross(&down).normalize();
        let x = y.cross(&down);
        let rot =
            UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(
                nalgebra::Matrix3::from_columns(&[x, y, down]),
            ));
        let roll = UnitQuaternion::from_axis_angle(
            &nalgebra::Unit::new_normalize(a),
            roll_deg.to_radians(),
        );
        GraspPose {
            hand_cam: Isometry3::from_parts(Translation3::from(obj.com_cam().coords), roll * rot),
            opening_m: o.diameter_profile.as_ref().unwrap().max_diameter_m() + 0.01,
        }
    };
    // Straight down across the axis at the centre of mass, the open hand starts inside the tea box.
    let r = held(
        &grasp_rolled(0.0),
        &g,
        &obj,
        &env,
        &HoldParams::default(),
        "spray can, straight down",
    );
    assert_eq!(r.stage, Stage::Collision, "{r:?}");
    assert!(r.detail.contains("tea_box_5"), "{}", r.detail);
    // Rolled 20° about the can's axis, away from the tea box, the hand is free and holds it:
    // 70 N a pad against 3.8 N of weight, the grasp line through the centre of mass (measured:
    // 0.9 mm of slip, well inside the 2 cm of the success test).
    // In a 1:1 world the +y pad's edge sank 2.02 mm into the can here (real: an f64
    // separating-axis test gave 2.03 mm); in the default ×10 world 0.07 mm (README, "Penetration").
    let r = held(
        &grasp_rolled(20.0),
        &g,
        &obj,
        &env,
        &HoldParams::default(),
        "spray can, rolled 20°",
    );
    assert!(r.success, "{r:?}");
    assert!(r.slip_m < 5e-3, "{r:?}");
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
}

#[test]
fn a_gripper_without_an_effort_limit_closes_with_the_default_force_and_says_so() {
    let mut g = gripper("franka_hand.urdf");
    g.max_force_n = 0.0;
    g.max_finger_speed_m_s = None;
    let obj = lying_cylinder(0.06, 0.15, 0.4);
    let r = sim::hold(
        &across(0.06, 0.0, 0.0, &g),
        &g,
        &obj,
        &table(),
        &HoldParams::default(),
    )
    .unwrap();
    assert!(r.success, "{r:?}");
    for f in r.grip_force_n {
        assert!((f - sim::params::DEFAULT_GRIP_FORCE_N).abs() < 1.5, "{f}");
    }
    assert!(
        r.warnings.iter().any(|w| w.contains("no grip force")),
        "{:?}",
        r.warnings
    );
    assert!(
        r.warnings.iter().any(|w| w.contains("no finger speed")),
        "{:?}",
        r.warnings
    );
    // --force overrides it.
    let p = HoldParams {
        grip_force_n: Some(30.0),
        ..Default::default()
    };
    let r = sim::hold(&across(0.06, 0.0, 0.0, &g), &g, &obj, &table(), &p).unwrap();
    for f in r.grip_force_n {
        assert!((f - 30.0).abs() < 0.6, "{f}");
    }
}

#[test]
fn bad_input_is_a_clear_error() {
    let g = gripper("franka_hand.urdf");
    let obj = lying_cylinder(0.06, 0.15, 0.4);
    let env = table();
    let p = HoldParams::default();
    // Wider than the gripper opens.
    let mut wide = across(0.06, 0.0, 0.0, &g);
    wide.opening_m = 0.12;
    let e = sim::hold(&wide, &g, &obj, &env, &p).unwrap_err();
    assert!(matches!(e, SimError::BadGrasp { .. }), "{e}");
    assert!(
        e.to_string().contains("120.00 mm") && e.to_string().contains("80.00"),
        "{e}"
    );
    // NaN poses: the hand's, and the object's.
    let mut nan = across(0.06, 0.0, 0.0, &g);
    nan.hand_cam.translation.x = f64::NAN;
    let e = sim::hold(&nan, &g, &obj, &env, &p).unwrap_err();
    assert!(e.to_string().contains("not finite"), "{e}");
    let mut bad = obj.clone();
    bad.pose_cam.rotation =
        UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(f64::NAN, 0.0, 0.0, 0.0));
    let e = sim::hold(&across(0.06, 0.0, 0.0, &g), &g, &bad, &env, &p).unwrap_err();
    assert!(matches!(e, SimError::BadObject { .. }), "{e}");
    // Zero volume: a cylinder of no length, a flat part.
    let e = Object::solid_of_revolution(
        &[(0.0, 0.06), (0.0, 0.06)],
        Isometry3::identity(),
        0.4,
        "disc",
    )
    .unwrap_err();
    assert!(e.to_string().contains("no convex part"), "{e}");
    let flat = SharedShape::cuboid(0.05, 0.05, 0.0);
    let e = Object::uniform(
        vec![(Isometry3::identity(), flat)],
        Isometry3::identity(),
        0.4,
        "sheet",
    )
    .unwrap_err();
    assert!(e.to_string().contains("zero volume"), "{e}");
    // A bad protocol number, named.
    let e = sim::hold(
        &across(0.06, 0.0, 0.0, &g),
        &g,
        &obj,
        &env,
        &HoldParams {
            dt_s: -1.0,
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("dt_s"), "{e}");
    // A NaN gravity direction.
    assert!(Environment::new(Vector3::new(f64::NAN, 0.0, 1.0)).is_err());
    // A missing parts file names the path.
    let e = sim::object::read_parts(Path::new("/nonexistent/parts.obj")).unwrap_err();
    assert!(e.to_string().contains("/nonexistent/parts.obj"), "{e}");
}

#[test]
fn the_support_plane_of_a_generated_frame_gives_the_true_gravity() {
    use girth::io::clubs::{CalibrationSource, load_frame};
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    for scene in ["box_1", "box_2", "box_3"] {
        let dir = root.join(format!(
            "datasets/clubs-style/sample/box_scenes/{scene}/realsense_d415"
        ));
        let ts = std::fs::read_dir(dir.join("truth"))
            .unwrap()
            .filter_map(|e| {
                let n = e.unwrap().file_name().into_string().unwrap();
                n.strip_suffix("_truth.json").map(str::to_string)
            })
            .next()
            .unwrap();
        let f = load_frame(&dir, &ts, &CalibrationSource::Presets).unwrap();
        let truth = f.truth.as_ref().unwrap();
        let s = sim::support::gravity_from_depth(
            &f.depth,
            &f.camera,
            &sim::support::SupportOptions::default(),
        )
        .unwrap();
        let want = Environment::gravity_from_truth(truth);
        let angle = s.gravity_cam.angle(&want).to_degrees();
        eprintln!(
            "{scene}: support plane {:.2}° from the true vertical, {:.0} % of samples, rms {:.2} mm",
            angle,
            s.inlier_fraction * 100.0,
            s.rms_m * 1e3
        );
        // The floor is flat to the sensor noise (1.3–2.4 mm rms here) over ~0.3 m: a fit to
        // thousands of its points is good to a few hundredths of a degree (measured
        // 0.01–0.06°); 0.25° is the bound.
        assert!(angle < 0.25, "{scene}: {angle}°");
    }
}

// ---- `girth grasp --validate` end to end

pub(crate) fn girth_cmd() -> std::process::Command {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_girth"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

/// The analytic real frame (no truth): the Ø60 × 120 mm cylinder lying on a table at 0.70 m,
/// rendered exactly, with its mask; arguments of `girth grasp` on it.
pub(crate) fn analytic_frame(dir: &Path) -> Vec<String> {
    use crate::grasp_common::{camera, cylinder, render};
    let cam = camera();
    let (depth, mask) = render(&cam, &cylinder(), &[]);
    girth::io::save_depth_png(&depth, &dir.join("depth.png"), 1e-4).unwrap();
    mask.save(dir.join("mask.png")).unwrap();
    let rgb = image::RgbImage::from_fn(mask.width(), mask.height(), |x, y| {
        if mask.get_pixel(x, y).0[0] > 0 {
            image::Rgb([200, 60, 40])
        } else {
            image::Rgb([120, 120, 110])
        }
    });
    rgb.save(dir.join("rgb.png")).unwrap();
    std::fs::write(dir.join("k.json"), cam.to_json().to_string()).unwrap();
    let p = |f: &str| dir.join(f).to_string_lossy().into_owned();
    [
        "grasp",
        "--rgb",
        &p("rgb.png"),
        "--depth",
        &p("depth.png"),
        "--intrinsics",
        &p("k.json"),
        "--depth-scale",
        "0.0001",
        "--mask",
        &p("mask.png"),
        "--gripper",
        "grippers/franka_hand.urdf",
    ]
    .map(String::from)
    .to_vec()
}

pub(crate) fn run_json(args: &[String]) -> serde_json::Value {
    let out = girth_cmd().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "exit {:?}: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

/// The JSON without what the wall clock sets (every `wall_ms`, `timings_ms`).
fn without_clock(mut v: serde_json::Value) -> serde_json::Value {
    v.as_object_mut().unwrap().remove("timings_ms");
    for g in v["grasps"].as_array_mut().unwrap() {
        g["hold"].as_object_mut().unwrap().remove("wall_ms");
    }
    v
}

#[test]
fn validate_on_a_real_frame_holds_the_measured_cylinder_and_repeats_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let mut args = analytic_frame(dir.path());
    args.extend(["--validate", "--top-k", "3", "--json", "-"].map(String::from));
    let a = run_json(&args);
    let grasps = a["grasps"].as_array().unwrap();
    assert!(!grasps.is_empty(), "{a}");
    let keys: Vec<&str> = grasps[0]["hold"]
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    assert_eq!(
        keys,
        [
            "object_motion_close_m",
            "penetration_max_m",
            "slip_m",
            "stage",
            "success",
            "wall_ms"
        ]
    );
    assert!(a["timings_ms"]["validate"].as_f64().unwrap() > 0.0, "{a}");
    // The solid of revolution of the measured profile, 600 kg/m³: about 0.2 kg across 60 mm, in
    // 70 N pads with μ 0.5 — friction 70 N against a weight of 2 N (×2 under a tug, ×2.9 at the
    // shake's peak): the best grasp across the lone cylinder holds.
    let h = &grasps[0]["hold"];
    assert_eq!(h["success"], true, "{a}");
    assert_eq!(h["stage"], "ok", "{a}");
    for g in grasps {
        // Peak penetration under the 2 mm (the depth surface, the solid, the pads).
        assert!(
            g["hold"]["penetration_max_m"].as_f64().unwrap() < 0.002,
            "{g}"
        );
    }
    // Held grasps first, ranks renumbered 1..k.
    let held: Vec<bool> = grasps
        .iter()
        .map(|g| g["hold"]["success"].as_bool().unwrap())
        .collect();
    assert!(held.windows(2).all(|w| w[0] >= w[1]), "{held:?}");
    let ranks: Vec<u64> = grasps.iter().map(|g| g["rank"].as_u64().unwrap()).collect();
    assert_eq!(ranks, (1..=grasps.len() as u64).collect::<Vec<_>>());
    // Stable within each group: the planner's ranks increase among the held and among the rest.
    for group in [true, false] {
        let planned: Vec<u64> = grasps
            .iter()
            .filter(|g| g["hold"]["success"] == group)
            .map(|g| g["planned_rank"].as_u64().unwrap())
            .collect();
        assert!(planned.windows(2).all(|w| w[0] < w[1]), "{planned:?}");
    }
    // Determinism: a second run writes the same JSON, bit for bit, but for the clock.
    let b = run_json(&args);
    assert_eq!(without_clock(a).to_string(), without_clock(b).to_string());
}

#[test]
fn validate_protocol_prints_the_protocol_and_the_flags_change_it() {
    let out = succeeded(
        girth_cmd()
            .args(["grasp", "--validate-protocol"])
            .output()
            .unwrap(),
    );
    let p: HoldParams = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(p, HoldParams::default());
    let out = succeeded(
        girth_cmd()
            .args([
                "grasp",
                "--validate-protocol",
                "--protocol",
                "vgn",
                "--friction",
                "0.8",
                "--force",
                "40",
                "--clutter",
                "dynamic",
            ])
            .output()
            .unwrap(),
    );
    let p: HoldParams = serde_json::from_slice(&out.stdout).unwrap();
    assert!(
        p.tug_directions_hand.is_empty() && p.shake_s == 0.0,
        "{p:?}"
    );
    assert_eq!(
        (p.friction, p.grip_force_n, p.clutter),
        (0.8, Some(40.0), sim::Clutter::Dynamic)
    );
    // Bad numbers name their flag, and nothing runs.
    for (flag, v) in [("--density", "0"), ("--friction", "-1"), ("--force", "nan")] {
        let out = girth_cmd()
            .args(["grasp", "--validate-protocol", &format!("{flag}={v}")])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(flag), "{flag}: {err}");
    }
}

#[test]
fn sim_video_writes_one_strip_per_grasp_of_a_generated_frame() {
    let dir = tempfile::tempdir().unwrap();
    let video = dir.path().join("video");
    let out = succeeded(
        girth_cmd()
            .args([
                "grasp",
                "--scene",
                "datasets/clubs-style/sample/box_scenes/box_3/realsense_d415",
                "--frame",
                "1534055357",
                "--label",
                "spray_can_3",
                "--gripper",
                "grippers/franka_hand.urdf",
                "--top-k",
                "2",
                "--min-score",
                "0",
                "--validate",
                "--json",
                "-",
                "--sim-video",
            ])
            .arg(&video)
            .output()
            .unwrap(),
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let n = v["grasps"].as_array().unwrap().len();
    assert!(n >= 1, "{v}");
    for rank in 1..=n {
        let img = image::open(video.join(format!("grasp_{rank}.png")))
            .unwrap()
            .to_rgb8();
        // Panels of 240 px side by side, one per snapshot (up to 8).
        assert_eq!(img.height(), 240);
        assert!(
            img.width().is_multiple_of(240) && img.width() >= 240,
            "{}",
            img.width()
        );
    }
    // --sim-video without --validate is refused.
    let out = girth_cmd()
        .args(["grasp", "--validate-protocol", "--sim-video", "/tmp/x"])
        .output()
        .unwrap();
    assert!(!out.status.success());
}

/// A convex polytope in f64 for the separating-axis test: vertices, face normals, edges.
struct Polytope {
    v: Vec<Vector3<f64>>,
    n: Vec<Vector3<f64>>,
    e: Vec<Vector3<f64>>,
}

fn polytope(s: &SharedShape, pose: &Isometry3<f64>) -> Polytope {
    let (v, t) = if let Some(c) = s.as_cuboid() {
        parry3d::shape::Cuboid::new(c.half_extents).to_trimesh()
    } else {
        s.as_convex_polyhedron()
            .expect("boxes and hulls")
            .to_trimesh()
    };
    let v: Vec<Vector3<f64>> = v
        .iter()
        .map(|p| (pose * Point3::from(Vector3::new(p.x, p.y, p.z).cast())).coords)
        .collect();
    let (mut n, mut e) = (Vec::new(), Vec::new());
    for t in &t {
        let [a, b, c] = t.map(|i| v[i as usize]);
        n.push((b - a).cross(&(c - a)));
        e.extend([b - a, c - b, a - c]);
    }
    Polytope { v, n, e }
}

/// Exact for convex polytopes: they intersect (or touch) when no face normal or edge-pair
/// cross product separates their projections.
fn sat_intersect(a: &Polytope, b: &Polytope) -> bool {
    let separates = |ax: &Vector3<f64>| {
        if ax.norm() < 1e-12 {
            return false;
        }
        let span = |p: &Polytope| {
            p.v.iter()
                .map(|v| v.dot(ax))
                .fold((f64::MAX, f64::MIN), |(lo, hi), d| (lo.min(d), hi.max(d)))
        };
        let ((a0, a1), (b0, b1)) = (span(a), span(b));
        a1 < b0 || b1 < a0
    };
    !(a.n.iter().chain(&b.n).any(separates)
        || a.e
            .iter()
            .any(|x| b.e.iter().any(|y| separates(&x.cross(y)))))
}

#[test]
fn the_pre_check_touch_is_a_real_intersection_of_the_open_hand_and_the_object() {
    // The pre-check used parry's `intersection_test`, whose f32 GJK said "touching" for the
    // hand's boxes and the object's convex parts millimetres apart (up to 11 mm on the
    // held-out scenes): a `collision` verdict for grasps a real hand closes freely. On every
    // object of the three sample frames (the generator's collision parts, hulls of up to 400
    // vertices) the open-hand poses of a sweep over rolls, tilts and raises at its centre of
    // mass are judged here with an independent f64 separating-axis test over every hand box and
    // every part, at the grasp and the pre-grasp pose: a `collision` must be a real
    // intersection with the object, and a pose the pre-check lets through must touch no part.
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let g = gripper("franka_hand.urdf");
    let short = HoldParams {
        close_max_s: 0.005,
        lift_m: 0.0,
        hold_s: 0.0,
        tug_directions_hand: Vec::new(),
        shake_s: 0.0,
        ..Default::default()
    };
    let (mut collisions, mut free, mut parry_false, mut objects) = (0, 0, 0, 0);
    for (scene, ts) in [
        ("box_1", "1578926275"),
        ("box_2", "1559562611"),
        ("box_3", "1534055357"),
    ] {
        let dir = root.join(format!(
            "datasets/clubs-style/sample/box_scenes/{scene}/realsense_d415"
        ));
        let truth =
            girth::io::clubs::load_truth(&dir.join(format!("truth/{ts}_truth.json"))).unwrap();
        for o in &truth.objects {
            let obj = Object::from_truth(o, &dir).unwrap();
            let parts: Vec<Polytope> = obj
                .parts
                .iter()
                .map(|(p, s)| polytope(s, &(obj.pose_cam * p)))
                .collect();
            if parts.iter().any(|p| p.v.len() > 400) {
                continue;
            }
            objects += 1;
            // The object alone (the neighbours and the box would end most trials first).
            let env = Environment::new(Environment::gravity_from_truth(&truth)).unwrap();
            let down = env.gravity_cam.into_inner();
            let a = o
                .axis_cam
                .map_or_else(|| down.cross(&Vector3::x()).normalize(), Vector3::from);
            let a = (a - down * a.dot(&down))
                .try_normalize(1e-9)
                .unwrap_or(Vector3::x());
            let opening = (o
                .diameter_profile
                .as_ref()
                .map_or(0.05, |p| p.max_diameter_m())
                + 0.01)
                .min(g.max_width_m);
            for tilt_deg in [0.0f64, 30.0, 60.0] {
                for roll_deg in (0..180).step_by(30) {
                    for raise in [0.0, 0.008] {
                        let y0 = a.cross(&down).normalize();
                        let turn = UnitQuaternion::from_axis_angle(
                            &nalgebra::Unit::new_normalize(a),
                            (roll_deg as f64).to_radians(),
                        ) * UnitQuaternion::from_axis_angle(
                            &nalgebra::Unit::new_normalize(y0),
                            tilt_deg.to_radians(),
                        );
                        let z = turn * down;
                        let y = turn * y0;
                        let x = y.cross(&z);
                        let rot = UnitQuaternion::from_rotation_matrix(
                            &nalgebra::Rotation3::from_matrix_unchecked(
                                nalgebra::Matrix3::from_columns(&[x, y, z]),
                            ),
                        );
                        let tcp = obj.com_cam() - z * raise;
                        let grasp = GraspPose {
                            hand_cam: Isometry3::from_parts(Translation3::from(tcp.coords), rot),
                            opening_m: opening,
                        };
                        let pre = Translation3::from(-z * short.pregrasp_m) * grasp.hand_cam;
                        let hand = g.shapes_at(grasp.opening_m);
                        let real = [grasp.hand_cam, pre].iter().any(|h| {
                            hand.iter().any(|(sp, s)| {
                                let box_ = polytope(s, &(h * sp));
                                parts.iter().any(|p| sat_intersect(&box_, p))
                            })
                        });
                        let parry_touch = [grasp.hand_cam, pre].iter().any(|h| {
                            hand.iter().any(|(sp, s)| {
                                parry3d::query::intersection_test(
                                    &girth::math::pose_to_glam(&(h * sp)),
                                    s.as_ref(),
                                    &girth::math::pose_to_glam(&obj.pose_cam),
                                    obj.shape().as_ref(),
                                )
                                .unwrap()
                                .intersecting
                            })
                        });
                        parry_false += usize::from(parry_touch && !real);
                        let r = sim::hold(&grasp, &g, &obj, &env, &short).unwrap();
                        let what = format!(
                            "{} tilt {tilt_deg}°, roll {roll_deg}°, raise {raise}",
                            o.label
                        );
                        if r.stage == Stage::Collision {
                            collisions += 1;
                            assert!(real, "{what}: {}", r.detail);
                        } else {
                            free += 1;
                            assert!(
                                !real,
                                "{what}: touches, but the pre-check said {:?}",
                                r.stage
                            );
                        }
                    }
                }
            }
        }
    }
    println!(
        "pre-check on {objects} sample objects: {collisions} collisions, {free} free; parry's intersection_test called {parry_false} poses touching that are apart"
    );
    assert!(collisions > 0 && free > 0, "{collisions} / {free}");
}

#[test]
fn pad_tips_on_the_upper_slope_of_a_lying_cylinder_squeeze_it_out() {
    // Class "the object under the pads' tips": the TCP 24.75 mm above the axis of the lying
    // Ø60 mm cylinder puts the pads' tips 16 mm above it, where the surface leans
    // asin(16/30) = 32° from the closing axis, past the friction angle atan 0.5 = 26.6°: the
    // squeeze pushes the cylinder down and out instead of gripping it, and the lift leaves it
    // on the table (most of the exhaustive search's lift drops end so). 8.75 mm lower (the tips
    // 7.25 mm above the axis, a lean of 14°, within the friction cone with room for the
    // weight and the tugs: 2 F tan(26.6° − 14°) = 31 N against 7.8 N) it holds.
    let g = gripper("franka_hand.urdf");
    let obj = lying_cylinder(0.06, 0.15, 0.4);
    let r = held_alone(
        &g,
        &obj,
        &across(0.06, 0.0, 0.02475, &g),
        "tips 16 mm above the axis",
    );
    assert!(!r.success, "{r:?}");
    let ok = held_alone(
        &g,
        &obj,
        &across(0.06, 0.0, 0.016, &g),
        "tips 7.25 mm above the axis",
    );
    assert!(ok.success, "{ok:?}");
}

/// The replay's contact records are the solver's forces: at the end of closing on the lone
/// cylinder (gravity off) each pad pushes with its 70 N cap along the closing axis and the pads'
/// forces balance, so the table carries nothing; held up after the lift, the table is gone and
/// the pads' friction carries the weight. This is the instrument behind the diagnosis of
/// dropped lifts (README "Why trials dropped").
#[test]
fn the_replays_contact_records_show_the_pads_pushing_along_the_closing_axis() {
    let g = gripper("franka_hand.urdf");
    let obj = lying_cylinder(0.06, 0.15, 0.4);
    let grasp = across(0.06, 0.0, 0.0, &g);
    let (r, snaps, _) =
        sim::replay(&grasp, &g, &obj, &table(), &HoldParams::default(), 0.25).unwrap();
    assert!(r.success, "{r:?}");
    // The second `close` snapshot is the one taken when closing ended.
    let closed = snaps.iter().filter(|s| s.phase == "close").nth(1).unwrap();
    let pad = |s: &sim::Snapshot, i: usize| {
        s.contacts
            .iter()
            .filter(|c| {
                let f = format!("finger {i} ");
                (c.a == "object" && c.b.starts_with(&f)) || (c.b == "object" && c.a.starts_with(&f))
            })
            .flat_map(|c| {
                // The normal from the object towards the pad.
                let sign = if c.a == "object" { 1.0 } else { -1.0 };
                c.points.iter().map(move |p| (p.2, p.3 * sign))
            })
            .collect::<Vec<_>>()
    };
    for (i, y) in [(0, 1.0), (1, -1.0)] {
        let pts = pad(closed, i);
        let f: f64 = pts.iter().map(|p| p.0).sum();
        // The motor's cap (the same 2 % as the grip force above).
        assert!((f - 70.0).abs() < 0.02 * 70.0, "pad {i}: {f} N");
        // Finger 0 is on the hand's +y side; the hand frame is the camera's axes here. The
        // 32-gon's faces are 11.25° apart, so a face normal is within 5.7° of the axis.
        for (fi, n) in &pts {
            if *fi > 1.0 {
                assert!(n.y * y > 5.7f64.to_radians().cos(), "pad {i} normal {n:?}");
            }
        }
    }
    let table_n = |s: &sim::Snapshot| -> f64 {
        s.contacts
            .iter()
            .filter(|c| c.a.contains("table") || c.b.contains("table"))
            .map(|c| c.force_n)
            .sum()
    };
    // Gravity is off while closing and the pads' 70 N balance: the table carries (almost)
    // nothing — under 1 N, 1.4 % of a pad's force.
    assert!(table_n(closed) < 1.0, "table {} N", table_n(closed));
    // After the lift the object is 0.1 m above the table: no table contact, and the pads carry
    // the weight 0.4 × 9.81 = 3.9 N by friction while still squeezing with 70 N each.
    let held = snaps.iter().rfind(|s| s.phase == "hold").unwrap();
    assert_eq!(table_n(held), 0.0);
    for i in 0..2 {
        let f: f64 = pad(held, i).iter().map(|p| p.0).sum();
        assert!(
            (f - 70.0).abs() < 0.02 * 70.0,
            "pad {i} after the lift: {f} N"
        );
    }
}

#[test]
fn a_cylinder_wedged_end_to_end_between_fixed_blocks_it_overlaps_lifts_free() {
    // A generated bin's settled poses overlap their neighbours by up to 0.18 mm (the
    // generator's checked bound). Two fixed blocks whose faces overlap a lying cylinder's flat
    // ends by 0.1 mm: touching faces along the lift carry no load, so nothing but the pads' grip
    // and the weight acts on the cylinder and it lifts free, with any friction (μ 0.5 between
    // the ends and the blocks). Left in, the overlap is pushed out from both ends at once by
    // the solver's position correction against bodies that cannot yield: a squeeze of the
    // order of the grip itself, whose friction pinned the cylinder in the lift.
    let g = gripper("franka_hand.urdf");
    let (d, len) = (0.06, 0.15);
    let obj = lying_cylinder(d, len, 0.4);
    let overlap = 1e-4;
    let half = [0.01f32, 0.04, 0.035];
    let block = |x: f64| {
        box_object(
            Isometry3::translation(x, 0.0, TABLE_Z - 0.035),
            half,
            0.2,
            "block",
        )
    };
    let mut env = table();
    let reach = len / 2.0 + f64::from(half[0]) - overlap;
    env.others.push(block(reach));
    env.others.push(block(-reach));
    let grasp = across(d, 0.0, 0.0, &g);
    let r = held(
        &grasp,
        &g,
        &obj,
        &env,
        &HoldParams::default(),
        "wedged end to end",
    );
    assert!(r.success, "{r:?}");
    // The artefact itself, with the overlaps left in: the squeeze's friction pulls the
    // cylinder out of the pads in the lift.
    let left_in = HoldParams {
        settle_overlap_m: 0.0,
        ..Default::default()
    };
    let r = held(&grasp, &g, &obj, &env, &left_in, "wedged, overlaps left in");
    assert_eq!(r.stage, Stage::DroppedLift, "{r:?}");
}
