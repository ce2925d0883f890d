//! The bundled grippers read back as their data sheets say, and the mimic, linkage and
//! independent-jaw kinematics come out as the geometry dictates.
//!
//! Tolerances: the issue that added them asked for 1 mm on opening and pad size, but the bundled
//! collision geometry is boxes and meshes whose faces are exactly where the data sheet puts them,
//! so a test at 1 mm could not see a 0.9 mm reader error. Measured deviations: 0 for the prismatic
//! hands, 3.4e-7 m for the 2F-85 (its stroke comes out of the linkage's joint geometry, given to
//! 5 digits); the tolerance is 1 µm, three times the worst.

use std::path::PathBuf;

use girth::gripper::{Gripper, UrdfOptions};

const MM: f64 = 1e-3;
/// Opening and pad size, metres (see the module docs).
const SHEET_TOL_M: f64 = 1e-6;

fn bundled(name: &str) -> Gripper {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("grippers")
        .join(name);
    Gripper::from_urdf(&path, &UrdfOptions::default()).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol, "{what}: {a} vs {b} (tolerance {tol})");
}

/// A data sheet's figures.
struct Sheet {
    file: &'static str,
    min_w: f64,
    max_w: f64,
    pad: [f64; 2],
    force: f64,
    mass: f64,
}

/// From the makers' data sheets (see grippers/README.md).
const SHEETS: [Sheet; 3] = [
    Sheet {
        file: "franka_hand.urdf",
        min_w: 0.0,
        max_w: 0.080,
        pad: [0.0175, 0.0175],
        force: 70.0,
        mass: 0.73,
    },
    Sheet {
        file: "robotiq_2f85.urdf",
        min_w: 0.0,
        max_w: 0.085,
        pad: [0.022, 0.0375],
        force: 235.0,
        mass: 0.925,
    },
    Sheet {
        file: "wsg50.urdf",
        min_w: 0.0,
        max_w: 0.110,
        pad: [0.020, 0.030],
        force: 80.0,
        mass: 1.2,
    },
];

#[test]
fn bundled_grippers_match_their_data_sheets_within_1_um() {
    for Sheet {
        file,
        min_w,
        max_w,
        pad,
        force,
        mass,
    } in SHEETS
    {
        let g = bundled(file);
        close(
            g.min_width_m,
            min_w,
            SHEET_TOL_M,
            &format!("{file} min width"),
        );
        close(
            g.max_width_m,
            max_w,
            SHEET_TOL_M,
            &format!("{file} max width"),
        );
        close(
            g.pad_size_m[0],
            pad[0],
            SHEET_TOL_M,
            &format!("{file} pad width"),
        );
        close(
            g.pad_size_m[1],
            pad[1],
            SHEET_TOL_M,
            &format!("{file} pad height"),
        );
        // Force: exact for prismatic joints; for the linkage, effort / lever by a central
        // difference over 0.04 rad, whose error is (Δq)²/6 · |y'''/y'| ≈ 0.03 %; allow 0.5 %.
        close(
            g.max_force_n,
            force,
            0.005 * force,
            &format!("{file} force"),
        );
        close(
            g.mass_kg.expect("inertials given"),
            mass,
            1e-9,
            &format!("{file} mass"),
        );
        assert!(g.warnings.is_empty(), "{file}: {:?}", g.warnings);
    }
}

#[test]
// phi0 = 0.6931 rad is the knuckles' lean (grippers/README.md), not ln 2.
#[allow(clippy::approx_constant)]
fn finger_speeds_come_from_the_velocity_limits() {
    // Prismatic: the limit itself (Franka 0.1 m/s, WSG 0.42 m/s). Robotiq: 2 rad/s times the
    // lever dy/dq = 57 mm · cos(phi0 − 0.4) at mid range, 0.1091 m/s (the central difference
    // over 0.04 rad is within 0.03 % of it).
    for (file, v) in [
        ("franka_hand.urdf", 0.1),
        ("wsg50.urdf", 0.42),
        ("robotiq_2f85.urdf", 2.0 * 0.057 * (0.6931f64 - 0.4).cos()),
    ] {
        let g = bundled(file);
        close(
            g.max_finger_speed_m_s.expect("velocity limit given"),
            v,
            0.001 * v,
            &format!("{file} finger speed"),
        );
    }
}

#[test]
fn mimic_fingers_of_the_franka_hand_sit_at_half_the_opening() {
    let g = bundled("franka_hand.urdf");
    assert_eq!(g.joints, ["finger_joint1", "finger_joint2"]);
    for w in [0.0, 0.013, 0.04, 0.0799] {
        let [a, b] = g.pad_centres_at(w);
        // Pure translation along the closing axis: pads at (0, ±w/2, 0) in the hand frame.
        assert!(
            (a - nalgebra::Point3::new(0.0, w / 2.0, 0.0)).norm() < 1e-9,
            "{w}: {a}"
        );
        assert!(
            (b - nalgebra::Point3::new(0.0, -w / 2.0, 0.0)).norm() < 1e-9,
            "{w}: {b}"
        );
    }
    // TCP 103.45 mm from the flange (58.4 mm to the finger joint + the pad's centre 45.05 mm up).
    close(g.tcp_in_hand_link.translation.z, 0.10345, 1e-9, "TCP");
    // Finger from the palm face to the tip: the upstream hand mesh's face is 65.96 mm from the
    // flange and its finger mesh's tip 54.02 mm beyond the finger joint (58.4 mm); the fitted
    // polytopes' planes put them at 65.97 and 58.4 + 54.02 = 112.42 mm (offsets rounded up to
    // 0.01 mm). The palm face comes from an f32 ray cast (parry), good to ~1e-8 m at this range.
    close(g.finger_length_m, 0.11242 - 0.06597, 1e-6, "finger length");
    // Closed: the pads' faces meet; all shapes in the hand frame.
    assert_eq!(g.shapes_at(0.05).len(), 5);
}

#[test]
fn robotiq_linkage_pads_stay_parallel_and_rise_on_the_arc() {
    let g = bundled("robotiq_2f85.urdf");
    assert_eq!(
        (g.fingers[0].link.as_str(), g.fingers[1].link.as_str()),
        ("left_inner_finger", "right_inner_finger")
    );
    assert_eq!(
        g.linkage.len(),
        4,
        "the outer and inner knuckles move with the opening"
    );
    // Four-bar geometry of the URDF: knuckle L = 57 mm leaning phi0 = 0.693133 rad out at q = 0;
    // the pad's face is at y = 30.6 mm + L sin(phi0 − q) − 24.52 mm and its centre rises with
    // L cos(phi0 − q). From open (q = 0) to closed (q = 0.8) it rises by
    // L (cos(phi0 − 0.8) − cos(phi0)) = 12.83 mm.
    let (l, phi0) = (0.057_f64, 0.693133_f64);
    let rise = l * ((phi0 - 0.8).cos() - phi0.cos());
    let open = g.pad_centres_at(g.max_width_m);
    let shut = g.pad_centres_at(0.0);
    close(shut[0].z - open[0].z, rise, 0.05 * MM, "pad rise");
    // At every sampled opening the pads face each other at ±w/2 and the finger has not turned.
    let r0 = g.fingers[0].pose_by_opening[0].1.rotation;
    for &(w, pose) in &g.fingers[0].pose_by_opening {
        assert!(pose.rotation.angle_to(&r0) < 1e-9, "finger turned at {w}");
        let [a, b] = g.pad_centres_at(w);
        close(a.y, w / 2.0, 1e-9, "pad 0 y");
        close(b.y, -w / 2.0, 1e-9, "pad 1 y");
        close(a.z, b.z, 1e-9, "pads level");
        // The sagging arc: z of the pad centre as the analytic four-bar gives it.
        let q = phi0 - ((w / 2.0 + 0.024520 - 0.0306) / l).asin();
        let z_link = 0.0549 + l * (phi0 - q).cos() + 0.01275 - g.tcp_in_hand_link.translation.z;
        close(a.z, z_link, 1e-6, "pad z on the arc");
    }
    // Finger length: from the base's top face (the DAE prism, 61 mm tall in millimetres with
    // <unit meter="0.001">) to the pad's tip, 31.5 mm above the finger joint at mid range (q = 0.4).
    let tip = 0.0549 + l * (phi0 - 0.4).cos() + 0.0315;
    close(g.finger_length_m, tip - 0.061, 1e-6, "finger length");
    // Between samples pose_at interpolates: still within 0.1 mm of the arc (chord sag over a
    // 0.02 rad step: L (1 − cos 0.01) ≈ 3 µm).
    let w = 0.0311;
    let q = phi0 - ((w / 2.0 + 0.024520 - 0.0306) / l).asin();
    let z = 0.0549 + l * (phi0 - q).cos() + 0.01275 - g.tcp_in_hand_link.translation.z;
    close(g.pad_centres_at(w)[0].z, z, 1e-4, "interpolated pad z");
}

#[test]
fn wsg50_independent_jaws_each_travel_half_the_stroke() {
    let g = bundled("wsg50.urdf");
    assert_eq!(g.joints.len(), 2);
    let t = &g.fingers[0].pose_by_opening;
    // Both jaws run together from closed to open: the link moves w/2.
    for &(w, pose) in t {
        close(pose.translation.y, w / 2.0, 1e-9, "jaw 0");
    }
    close(g.finger_length_m, 0.062, 1e-6, "finger length");
}
