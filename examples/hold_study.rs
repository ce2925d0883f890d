//! The measurements behind README's "Hold simulation" notes, each reproducible:
//!
//! ```sh
//! cargo run --release --example hold_study -- pivot   # cylinders pivoting between flat pads
//! cargo run --release --example hold_study -- light   # a 20 g marker in fast fingers
//! cargo run --release --example hold_study -- weld    # a welded hand whose mass is off the weld
//! ```

use std::path::PathBuf;

use girth::gripper::{Gripper, UrdfOptions};
use girth::sim::{self, Environment, GraspPose, HoldParams, Object};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

const TABLE_Z: f64 = 0.7;

fn gripper(name: &str) -> Gripper {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("grippers")
        .join(name);
    Gripper::from_urdf(&path, &UrdfOptions::default()).unwrap()
}

/// A cylinder lying on the table along camera `x`, turned by `yaw` about the vertical.
fn cylinder(d: f64, len: f64, mass: f64, yaw: f64) -> Object {
    let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
        * UnitQuaternion::rotation_between(&Vector3::z(), &Vector3::x()).unwrap();
    let centre = Point3::new(0.0, 0.0, TABLE_Z - d / 2.0);
    let origin = centre - rot * Vector3::z() * (len / 2.0);
    let pose = Isometry3::from_parts(Translation3::from(origin.coords), rot);
    Object::solid_of_revolution(&[(0.0, d), (len, d)], pose, mass, "cylinder").unwrap()
}

fn table() -> Environment {
    Environment::on_table(Vector3::z(), Point3::new(0.0, 0.0, TABLE_Z)).unwrap()
}

/// The Ø60 × 150 mm, 0.4 kg centre grasp perturbed: offset along the axis × μ × yaw. Reports the
/// largest rotation in the hand before the rotational shake (from the replay) and the verdict.
fn pivot() {
    let g = gripper("franka_hand.urdf");
    let (mut n, mut turned, mut held) = ([0; 2], [0; 2], 0);
    let mut worst_slip: f64 = 0.0;
    for (yi, yaw) in [0.0f64, 0.05].into_iter().enumerate() {
        for off in [-0.02, -0.01, 0.0, 0.005, 0.01, 0.02] {
            for mu in [0.4, 0.5, 0.7, 1.0] {
                let obj = cylinder(0.06, 0.15, 0.4, yaw);
                let grasp = GraspPose {
                    hand_cam: Isometry3::translation(off, 0.0, TABLE_Z - 0.03),
                    opening_m: 0.07,
                };
                let p = HoldParams {
                    friction: mu,
                    ..Default::default()
                };
                let (r, frames, _) = sim::replay(&grasp, &g, &obj, &table(), &p, 0.01).unwrap();
                let start = frames.iter().find(|f| f.phase == "lift").unwrap();
                let r0 = start.hand_cam.inverse() * start.object_cam;
                // The rotational shake is the last second; take what came before.
                let t_end = r.sim_time_s - p.shake_s;
                let before = frames
                    .iter()
                    .filter(|f| f.t_s <= t_end)
                    .map(|f| {
                        let rel = f.hand_cam.inverse() * f.object_cam;
                        rel.rotation.angle_to(&r0.rotation).to_degrees()
                    })
                    .fold(0.0, f64::max);
                n[yi] += 1;
                if before > 5.0 {
                    turned[yi] += 1;
                }
                if r.success {
                    held += 1;
                }
                worst_slip = worst_slip.max(r.slip_m);
                println!(
                    "yaw {:.1}° offset {:+3.0} mm μ {mu}: {} slip {:.2} mm, turned {before:.1}° before the rotational shake, {:.1}° in all",
                    yaw.to_degrees(),
                    off * 1e3,
                    r.stage.name(),
                    r.slip_m * 1e3,
                    r.rotation_rad.to_degrees()
                );
            }
        }
    }
    println!(
        "turned > 5° before the rotational shake: {}/{} at yaw 0, {}/{} at yaw 2.9°; held {held}/{}; largest slip {:.1} mm",
        turned[0],
        n[0],
        turned[1],
        n[1],
        n[0] + n[1],
        worst_slip * 1e3
    );
}

/// A 20 g Ø15 mm marker in the WSG 50 (80 N, 0.42 m/s per pad) and variations.
fn light() {
    let g = gripper("wsg50.urdf");
    let obj = cylinder(0.015, 0.14, 0.02, 0.0);
    // TCP 8 mm above the axis: the 30 mm pads' lower edges clear the table.
    let grasp = GraspPose {
        hand_cam: Isometry3::translation(0.0, 0.0, TABLE_Z - 0.0075 - 0.008),
        opening_m: 0.025,
    };
    let base = HoldParams::default();
    let cases: Vec<(&str, HoldParams)> = vec![
        ("URDF speed 0.42 m/s, 80 N", base.clone()),
        (
            "0.1 m/s",
            HoldParams {
                finger_speed_m_s: Some(0.1),
                ..base.clone()
            },
        ),
        (
            "0.3 m/s",
            HoldParams {
                finger_speed_m_s: Some(0.3),
                ..base.clone()
            },
        ),
        (
            "70 N",
            HoldParams {
                grip_force_n: Some(70.0),
                ..base.clone()
            },
        ),
        (
            "8 substeps",
            HoldParams {
                substeps: 8,
                ..base.clone()
            },
        ),
    ];
    for (what, p) in cases {
        let r = sim::hold(&grasp, &g, &obj, &table(), &p).unwrap();
        println!(
            "{what}: {} slip {:.2} mm, rotation {:.2}°, penetration {:.2} mm",
            r.stage.name(),
            r.slip_m * 1e3,
            r.rotation_rad.to_degrees(),
            r.penetration_max_m * 1e3
        );
    }
}

/// The prototype's hand (a kinematic body, a dynamic 0.7 kg hand welded to it, two coupled
/// multibody pads closing on a Ø60 mm cylinder at 70 N), with the hand's centre of mass on the
/// weld's anchor and 7 cm off it: the largest hand displacement over 3 s.
fn weld() {
    use rapier3d::prelude::*;
    for off in [0.0f32, 0.07] {
        let mut w = PhysicsWorld::new();
        w.gravity = Vector::ZERO;
        let ip = &mut w.integration_parameters;
        ip.dt = 1.0 / 480.0;
        ip.friction_model = FrictionModel::Coulomb;
        ip.contact_recycling = false;
        ip.contact_softness = SpringCoefficients::new(300.0, 10.0);
        ip.static_contact_softness = SpringCoefficients::new(600.0, 10.0);
        w.insert(
            RigidBodyBuilder::fixed().translation(Vector::new(0.0, -0.05, 0.0)),
            ColliderBuilder::cuboid(0.5, 0.05, 0.5),
        );
        w.insert(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(0.0, 0.03, 0.0))
                .rotation(Vector::new(0.0, 0.0, -std::f32::consts::FRAC_PI_2)),
            ColliderBuilder::cylinder(0.075, 0.03).mass(0.35),
        );
        let p0 = Pose::from_translation(Vector::new(0.0, 0.03, 0.0));
        let mocap = w.insert_body(RigidBodyBuilder::kinematic_position_based().pose(p0));
        let hand = w.insert_body(
            RigidBodyBuilder::dynamic()
                .pose(p0)
                .additional_mass_properties(MassProperties::new(
                    Vector::new(0.0, off, 0.0),
                    0.7,
                    Vector::splat(1.2e-3),
                )),
        );
        w.impulse_joints.insert(
            mocap,
            hand,
            FixedJointBuilder::new().contacts_enabled(false),
            true,
        );
        let mut joints = Vec::new();
        for s in [1.0f32, -1.0] {
            let anchor = Vector::new(0.0, 0.0, s * 0.044);
            let f = w.insert_body(
                RigidBodyBuilder::dynamic().pose(Pose::from_translation(p0.translation + anchor)),
            );
            w.insert_collider(
                ColliderBuilder::cuboid(0.01, 0.02, 0.004).mass(0.05),
                Some(f),
            );
            let j = PrismaticJointBuilder::new(Vector::new(0.0, 0.0, -s))
                .local_anchor1(anchor)
                .limits([0.0, 0.0395])
                .contacts_enabled(false)
                .motor_model(MotorModel::ForceBased)
                .motor_velocity(0.1, 5000.0)
                .motor_max_force(70.0);
            joints.push(w.multibody_joints.insert(hand, f, j, true).unwrap());
        }
        let l1 = w.multibody_joints.get(joints[0]).unwrap().1;
        let l2 = w.multibody_joints.get(joints[1]).unwrap().1;
        let (mb, _) = w.multibody_joints.get_mut(joints[0]).unwrap();
        mb.add_dof_coupling(MultibodyDofCoupling {
            link1: l1,
            dof1: 0,
            axis1: 0,
            link2: l2,
            dof2: 0,
            axis2: 0,
            coeff: 1.0,
            offset: 0.0,
        });
        for l in [l1, l2] {
            let aid = mb.link(l).unwrap().assembly_id();
            mb.armature_mut()[aid] = 0.15;
        }
        let mut worst: f32 = 0.0;
        for _ in 0..1440 {
            w.bodies[mocap].set_next_kinematic_position(p0);
            w.step();
            worst = worst.max((w.bodies[hand].translation() - p0.translation).length());
        }
        println!(
            "hand mass {:.0} mm off the weld: largest hand displacement {:.2e} m over 3 s",
            off * 1e3,
            worst
        );
    }
}

fn main() {
    match std::env::args().nth(1).as_deref() {
        Some("pivot") => pivot(),
        Some("light") => light(),
        Some("weld") => weld(),
        _ => eprintln!("usage: hold_study pivot|light|weld"),
    }
}
