//! Set-ups shared by the test files of the one test binary: the bundled grippers, and the judge's
//! (`sim::hold`'s) worlds of the analytic scenes — a cylinder lying along camera x, boxes, a
//! table. Each builds what its name says and asserts nothing: the tests keep their assertions.
#![allow(dead_code)]

use std::path::PathBuf;

use girth::gripper::{Gripper, UrdfOptions};
use girth::sim::{Environment, Object};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d::shape::SharedShape;

/// A bundled gripper (`grippers/<file>`) read from its URDF with the default options.
pub fn bundled_gripper(file: &str) -> Gripper {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("grippers")
        .join(file);
    Gripper::from_urdf(&path, &UrdfOptions::default()).unwrap()
}

/// The bundled Franka Hand (`grippers/franka_hand.urdf`).
pub fn franka_hand() -> Gripper {
    bundled_gripper("franka_hand.urdf")
}

/// The judge's cylinder of diameter `d` and length `len` (`mass` kg) lying along camera `+x`
/// from `x0`, its axis at `y = 0` and depth `axis_z`.
pub fn cylinder_along_x(x0: f64, axis_z: f64, d: f64, len: f64, mass: f64) -> Object {
    let rot = UnitQuaternion::rotation_between(&Vector3::z(), &Vector3::x()).unwrap();
    let origin = Point3::new(x0, 0.0, axis_z);
    let pose = Isometry3::from_parts(Translation3::from(origin.coords), rot);
    Object::solid_of_revolution(&[(0.0, d), (len, d)], pose, mass, "cylinder").unwrap()
}

/// The judge's solid box of half extents `half` at `pose` (`mass` kg, named `name`).
pub fn box_object(pose: Isometry3<f64>, half: [f32; 3], mass: f64, name: &str) -> Object {
    Object::uniform(
        vec![(
            Isometry3::identity(),
            SharedShape::cuboid(half[0], half[1], half[2]),
        )],
        pose,
        mass,
        name,
    )
    .unwrap()
}

/// A table (the support plane) at depth `z` seen straight down: gravity along camera `+z`.
pub fn table_at(z: f64) -> Environment {
    Environment::on_table(Vector3::z(), Point3::new(0.0, 0.0, z)).unwrap()
}

/// `out` once its command is seen to have exited 0 (else the test fails with its stderr, at the
/// caller's line).
#[track_caller]
pub fn succeeded(out: std::process::Output) -> std::process::Output {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}
