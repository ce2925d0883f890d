//! One full hold trial: the bundled Franka Hand (URDF) closing on a Ø60 × 150 mm, 0.4 kg cylinder
//! lying on a table, centre grasp from above, the default protocol (close until stall, lift
//! 0.1 m, hold 0.5 s, five tugs of 0.5 s, two shakes of 1 s: 6.13 s simulated, 2942 steps of
//! 1/480 s × 4 substeps). It holds; building the world is included.

use std::path::PathBuf;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use girth::gripper::{Gripper, UrdfOptions};
use girth::sim::{self, Environment, GraspPose, HoldParams, Object};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

fn bench(c: &mut Criterion) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("grippers/franka_hand.urdf");
    let g = Gripper::from_urdf(&path, &UrdfOptions::default()).unwrap();
    let table_z = 0.7;
    let rot = UnitQuaternion::rotation_between(&Vector3::z(), &Vector3::x()).unwrap();
    let pose = Isometry3::from_parts(Translation3::new(-0.075, 0.0, table_z - 0.03), rot);
    let obj =
        Object::solid_of_revolution(&[(0.0, 0.06), (0.15, 0.06)], pose, 0.4, "cylinder").unwrap();
    let env = Environment::on_table(Vector3::z(), Point3::new(0.0, 0.0, table_z)).unwrap();
    let grasp = GraspPose {
        hand_cam: Isometry3::translation(0.0, 0.0, table_z - 0.03),
        opening_m: 0.07,
    };
    let p = HoldParams::default();
    let r = sim::hold(&grasp, &g, &obj, &env, &p).unwrap();
    assert!(r.success, "{r:?}");
    c.bench_function("hold_trial_franka_cylinder_60mm", |b| {
        b.iter(|| sim::hold(&grasp, &g, &obj, &env, &p).unwrap())
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(Duration::from_secs(8));
    targets = bench
}
criterion_main!(benches);
