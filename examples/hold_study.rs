//! The measurements behind README's "Hold simulation" notes, each reproducible:
//!
//! ```sh
//! cargo run --release --example hold_study -- pivot   # cylinders pivoting between flat pads
//! cargo run --release --example hold_study -- light   # a 20 g marker in fast fingers
//! cargo run --release --example hold_study -- weld    # a welded hand whose mass is off the weld
//! cargo run --release --example hold_study -- pen 300:480:4:0:1 300   # peak penetration, HZ:STEPS:SUBSTEPS:HAND_KG (0: the URDF's):LENGTH_SCALE
//! cargo run --release --example hold_study -- diag e.json DATASET dropped_lift no_contact   # re-run exhaustive trials, classify
//! cargo run --release --example hold_study -- batch e.json DATASET dropped_lift   # pad forces, leans, tip share at the end of closing
//! cargo run --release --example hold_study -- one e.json DATASET box_3 8 1 [alone|noothers|mu2|dynamic [EVERY_S]]   # one trial, every contact
//! cargo run --release --example hold_study -- girth e.json DATASET [TOP_K] [--no-pad-gates] > rows.tsv   # girth's grasps re-planned: the judge's class beside girth's prediction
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

/// Peak penetration over a set of trials at each dynamic contact stiffness (Hz): the sample's
/// spray can (box_3, id 3, between its neighbours) grasped across at rolls 0–40° about its axis,
/// and the lone Ø60 mm and Ø15 mm cylinders at offsets along their axis.
fn pen(configs: Vec<String>) {
    let g = gripper("franka_hand.urdf");
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dir = root.join("datasets/clubs-style/sample/box_scenes/box_3/realsense_d415");
    let truth = girth::io::clubs::load_truth(&dir.join("truth/1534055357_truth.json")).unwrap();
    let container = girth::container::container_from_truth(&truth);
    let o = truth.objects.iter().find(|o| o.id == 3).unwrap();
    let can = Object::from_truth(o, &dir).unwrap();
    let env = Environment::from_truth(&truth, &dir, 3, &container).unwrap();
    let a = Vector3::from(o.axis_cam.unwrap());
    let down = env.gravity_cam.into_inner();
    let y = a.cross(&down).normalize();
    let x = y.cross(&down);
    let rot = UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(
        nalgebra::Matrix3::from_columns(&[x, y, down]),
    ));
    let mut trials: Vec<(String, GraspPose, Object, Environment)> = Vec::new();
    for roll in (0..=40).step_by(5) {
        let r = UnitQuaternion::from_axis_angle(
            &nalgebra::Unit::new_normalize(a),
            f64::from(roll).to_radians(),
        );
        let grasp = GraspPose {
            hand_cam: Isometry3::from_parts(Translation3::from(can.com_cam().coords), r * rot),
            opening_m: o.diameter_profile.as_ref().unwrap().max_diameter_m() + 0.01,
        };
        trials.push((format!("can roll {roll}"), grasp, can.clone(), env.clone()));
    }
    for (d, raise) in [(0.06, 0.0), (0.015, 0.0025)] {
        for off in [-0.02, 0.0, 0.01, 0.03] {
            let grasp = GraspPose {
                hand_cam: Isometry3::translation(off, 0.0, TABLE_Z - d / 2.0 - raise),
                opening_m: d + 0.01,
            };
            let m = if d > 0.03 { 0.4 } else { 0.02 };
            trials.push((
                format!("cyl {d} off {off}"),
                grasp,
                cylinder(d, 0.15, m, 0.0),
                table(),
            ));
        }
    }
    for c in configs {
        // HZ[:STEPS_PER_S[:SUBSTEPS]]
        let v: Vec<f64> = c.split(':').map(|x| x.parse().unwrap()).collect();
        let mut p = HoldParams {
            contact_hz: v[0],
            ..Default::default()
        };
        if let Some(r) = v.get(1) {
            p.dt_s = 1.0 / r;
        }
        if let Some(n) = v.get(2) {
            p.substeps = *n as usize;
        }
        if let Some(m) = v.get(3).filter(|m| **m > 0.0) {
            p.hand_mass_kg = Some(*m);
        }
        if let Some(k) = v.get(4) {
            p.length_scale = *k;
        }
        let h = &c;
        let t0 = std::time::Instant::now();
        let mut pens = Vec::new();
        let mut line = String::new();
        for (name, grasp, obj, env) in &trials {
            let r = sim::hold(grasp, &g, obj, env, &p).unwrap();
            if r.stage != sim::Stage::Collision && r.stage != sim::Stage::Approach {
                pens.push(r.penetration_max_m * 1e3);
                line += &format!(
                    " [{name}: {} {:.2} mm]",
                    r.stage.name(),
                    r.penetration_max_m * 1e3
                );
            }
        }
        pens.sort_by(f64::total_cmp);
        println!(
            "contact {h}: {} trials in {:.1} s, penetration median {:.2} mm, max {:.2} mm;{line}",
            pens.len(),
            t0.elapsed().as_secs_f64(),
            pens[pens.len() / 2],
            pens.last().unwrap()
        );
    }
}

fn main() {
    match std::env::args().nth(1).as_deref() {
        Some("pivot") => pivot(),
        Some("light") => light(),
        Some("weld") => weld(),
        Some("pen") => pen(std::env::args().skip(2).collect()),
        Some("diag") => diag(std::env::args().skip(2).collect()),
        Some("patch") => patch(),
        Some("one") => one(std::env::args().skip(2).collect()),
        Some("batch") => batch(std::env::args().skip(2).collect()),
        Some("girth") => girth_rows(std::env::args().skip(2).collect()),
        _ => eprintln!(
            "usage: hold_study pivot|light|weld|pen HZ...|patch|diag EVAL.json DATASET [STAGE...]|batch EVAL.json DATASET [STAGE...]|one EVAL.json DATASET FRAME ID RANK [VARIANT [EVERY_S]]"
        ),
    }
}

/// Re-runs the `exhaustive` trials of an eval JSON that ended in one of `stages` and classifies
/// them: how the object moved in the hand (translation along the hand axes, rotation about the
/// closing axis), the gravity moment about the closing line against the pads' torsional
/// capacity, and the verdict with the neighbours removed, dynamic, with μ = 2 and with a 10 ×
/// lighter object. One line per trial, tab separated.
fn diag(args: Vec<String>) {
    use girth::io::clubs::{CalibrationSource, load_frame};
    let eval: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&args[0]).unwrap()).unwrap();
    let root = PathBuf::from(&args[1]);
    let stages: Vec<String> = args[2..].to_vec();
    let frames = girth::eval::frame_list(&root).unwrap();
    let g = gripper("franka_hand.urdf");
    let params = HoldParams::default();
    println!(
        "frame\tid\tkind\tmass_kg\tstage\tdx_mm\tdy_mm\tdz_mm\trot_deg\trot_about_y\tcom_off_line_mm\tgrav_torque_nm\tgrip_n\topening_mm\tno_others\tdynamic\tmu2\tlight\tpatch5\talone\tpen_mm\tclose_motion_mm\tpads_x,z,gap,n\tdetail"
    );
    let objects = eval["objects"].as_array().unwrap();
    let mut cache: Option<(String, girth::io::truth::Truth, PathBuf)> = None;
    for o in objects {
        let fname = o["frame"].as_str().unwrap();
        let id = o["id"].as_u64().unwrap() as u16;
        for t in o["grasps"].as_array().unwrap() {
            let stage = t["hold"].as_str().unwrap_or("");
            if !stages.is_empty() && !stages.iter().any(|s| s == stage) {
                continue;
            }
            let Some(q) = t["quat_xyzw"].as_array() else {
                continue;
            };
            if cache.as_ref().is_none_or(|c| c.0 != fname) {
                let f = frames.iter().find(|f| f.name == fname).unwrap();
                let fr = load_frame(&f.dir, &f.timestamp, &CalibrationSource::Presets).unwrap();
                cache = Some((fname.to_string(), fr.truth.unwrap(), f.dir.clone()));
            }
            let (_, truth, dir) = cache.as_ref().unwrap();
            let ot = truth.objects.iter().find(|x| x.id == id).unwrap();
            let obj = Object::from_truth(ot, dir).unwrap();
            let container = girth::container::container_from_truth(truth);
            let env = Environment::from_truth(truth, dir, id, &container).unwrap();
            let tcp = &t["tcp_m"];
            let f = |v: &serde_json::Value, i: usize| v[i].as_f64().unwrap();
            let rot = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                q[3].as_f64().unwrap(),
                q[0].as_f64().unwrap(),
                q[1].as_f64().unwrap(),
                q[2].as_f64().unwrap(),
            ));
            let hand =
                Isometry3::from_parts(Translation3::new(f(tcp, 0), f(tcp, 1), f(tcp, 2)), rot);
            let grasp = GraspPose {
                hand_cam: hand,
                opening_m: t["opening_m"].as_f64().unwrap(),
            };
            let (r, frames_, _) = sim::replay(&grasp, &g, &obj, &env, &params, 0.01).unwrap();
            // Motion in the hand from the start of the lift to the end.
            let (mut d, mut ang, mut about_y) = (Vector3::zeros(), 0.0, 0.0);
            if let (Some(a), Some(b)) = (frames_.iter().find(|s| s.phase == "lift"), frames_.last())
            {
                let ra = a.hand_cam.inverse() * a.object_cam;
                let rb = b.hand_cam.inverse() * b.object_cam;
                d = rb * obj.com_local_m - ra * obj.com_local_m;
                let rel = rb.rotation * ra.rotation.inverse();
                ang = rel.angle().to_degrees();
                about_y = rel.axis().map_or(0.0, |a| a.y.abs());
            }
            // Gravity moment about the closing line through the TCP.
            let com = obj.com_cam();
            let y = hand.rotation * Vector3::y();
            let rvec = com - hand.translation.vector;
            let perp = rvec.coords - y * rvec.coords.dot(&y);
            let gvec = env.gravity_cam.into_inner() * 9.81 * obj.mass_kg;
            let torque = perp.cross(&gvec).dot(&y);
            let mut variants = Vec::new();
            let mut e1 = env.clone();
            e1.others.clear();
            variants.push(sim::hold(&grasp, &g, &obj, &e1, &params).unwrap());
            let pd = HoldParams {
                clutter: girth::sim::Clutter::Dynamic,
                ..params.clone()
            };
            variants.push(sim::hold(&grasp, &g, &obj, &env, &pd).unwrap());
            let pm = HoldParams {
                friction: 2.0,
                ..params.clone()
            };
            variants.push(sim::hold(&grasp, &g, &obj, &env, &pm).unwrap());
            let mut light = obj.clone();
            light.mass_kg *= 0.1;
            variants.push(sim::hold(&grasp, &g, &light, &env, &params).unwrap());
            let pp = HoldParams {
                pad_patch_radius_m: 0.005,
                ..params.clone()
            };
            variants.push(sim::hold(&grasp, &g, &obj, &env, &pp).unwrap());
            let mut alone = e1.clone();
            alone.container.clear();
            variants.push(sim::hold(&grasp, &g, &obj, &alone, &params).unwrap());
            let names: Vec<&str> = variants.iter().map(|v| v.stage.name()).collect();
            // Where each closing pad first meets the object: rays across the pad face (11 × 11)
            // from the open pad towards the other, the nearest hit.
            let centres = g.pad_centres_at(grasp.opening_m);
            let shape = obj.shape();
            let opose = girth::math::pose_to_glam(&obj.pose_cam);
            let mut pads = String::new();
            for (i, c) in centres.iter().enumerate() {
                let dir = if i == 0 { -Vector3::y() } else { Vector3::y() };
                let mut best: Option<(f64, f64, f64)> = None;
                let mut n_near = 0;
                let mut hits = Vec::new();
                for a in 0..=10 {
                    for b in 0..=10 {
                        let x = (a as f64 / 10.0 - 0.5) * g.pad_size_m[0];
                        let z = (b as f64 / 10.0 - 0.5) * g.pad_size_m[1];
                        let o = hand * (c + Vector3::new(x, 0.0, z));
                        let ray = parry3d::query::Ray::new(
                            girth::math::point_to_glam(&o),
                            girth::math::to_glam(&(hand.rotation * dir)),
                        );
                        if let Some(t) = shape.cast_ray(&opose, &ray, grasp.opening_m as f32, true)
                        {
                            let t = f64::from(t);
                            hits.push(t);
                            if best.is_none_or(|bb| t < bb.2) {
                                best = Some((x, z, t));
                            }
                        }
                    }
                }
                if let Some((x, z, t)) = best {
                    n_near = hits.iter().filter(|&&h| h < t + 5e-4).count();
                    pads += &format!("{:.1},{:.1},{:.1},{}|", x * 1e3, z * 1e3, t * 1e3, n_near);
                } else {
                    pads += "miss|";
                }
                let _ = n_near;
            }
            println!(
                "{fname}\t{id}\t{}\t{:.3}\t{}\t{:.1}\t{:.1}\t{:.1}\t{:.1}\t{:.2}\t{:.1}\t{:.3}\t{:.1}/{:.1}\t{:.1}\t{}\t{}\t{}\t{}\t{}\t{}\t{:.2}\t{:.1}\t{}\t{}",
                o["kind"].as_str().unwrap_or(""),
                obj.mass_kg,
                r.stage.name(),
                d.x * 1e3,
                d.y * 1e3,
                d.z * 1e3,
                ang,
                about_y,
                perp.norm() * 1e3,
                torque,
                r.grip_force_n[0],
                r.grip_force_n[1],
                r.opening_m * 1e3,
                names[0],
                names[1],
                names[2],
                names[3],
                names[4],
                names[5],
                r.penetration_max_m * 1e3,
                r.object_motion_close_m * 1e3,
                pads,
                r.detail
            );
        }
    }
}

/// The pad patch against pivoting: a Ø60 × 150 mm, 0.4 kg cylinder (and a Ø60 × 250 mm 1 kg one)
/// gripped `d` off its centre, its axis `yaw` off perpendicular to the closing axis (two point
/// contacts), with rigid pads (a = 0) and patches of 3, 5 and 8 mm. Prints the verdict, the
/// slip, the rotation and the analytic moment against the patch's torsional friction.
fn patch() {
    let g = gripper("franka_hand.urdf");
    println!("cyl\td_mm\tyaw_deg\ta_mm\tm_g_d_Nm\t2x(2/3)muFa_Nm\tstage\tslip_mm\trot_deg\tpen_mm");
    for (len, mass) in [(0.15, 0.4), (0.25, 1.0)] {
        for d in [0.0, 0.03, 0.05, 0.1] {
            for yaw in [0.0f64, 0.05] {
                for a in [0.0, 0.003, 0.005, 0.008] {
                    let obj = cylinder(0.06, len, mass, yaw);
                    let grasp = GraspPose {
                        hand_cam: Isometry3::translation(d, 0.0, TABLE_Z - 0.03),
                        opening_m: 0.07,
                    };
                    let p = HoldParams {
                        pad_patch_radius_m: a,
                        ..Default::default()
                    };
                    let r = sim::hold(&grasp, &g, &obj, &table(), &p).unwrap();
                    println!(
                        "{len}/{mass}\t{:.0}\t{:.1}\t{:.0}\t{:.3}\t{:.3}\t{}\t{:.1}\t{:.1}\t{:.2}",
                        d * 1e3,
                        yaw.to_degrees(),
                        a * 1e3,
                        mass * 9.81 * d,
                        2.0 * (2.0 / 3.0) * 0.5 * 70.0 * a,
                        r.stage.name(),
                        r.slip_m * 1e3,
                        r.rotation_rad.to_degrees(),
                        r.penetration_max_m * 1e3
                    );
                }
            }
        }
    }
}

/// One trial of an eval JSON: `one EVAL.json DATASET FRAME_SUBSTRING ID RANK [VARIANT [EVERY_S]]`
/// (VARIANT `-`, `alone`, `noothers`, `mu2`, `dynamic`): the collider against the truth mesh,
/// then the trial every EVERY_S (default 0.05 s): the fingers and the object's centre of mass in
/// the hand frame and every pair that pushes (force, points and normals in the hand frame).
fn one(args: Vec<String>) {
    let t = Trial::load(&args);
    let every: f64 = args.get(6).map_or(0.05, |a| a.parse().unwrap());
    let (obj, hand) = (&t.object, t.grasp.hand_cam);
    let hinv = hand.inverse();
    println!(
        "{} ({}), {:.3} kg, {}; opening {:.1} mm; centre of mass in the hand frame {:.1?} mm; gravity in the hand frame {:.2?}",
        t.label,
        t.kind,
        obj.mass_kg,
        obj.source,
        t.grasp.opening_m * 1e3,
        (hinv * obj.com_cam()).coords.map(|v| v * 1e3).as_slice(),
        (hinv.rotation * t.env.gravity_cam.into_inner()).as_slice()
    );
    // The collider against the truth mesh: every mesh vertex's distance to the parts (local).
    let shape = obj.shape();
    let id = girth::math::pose_to_glam(&Isometry3::identity());
    let mut ds: Vec<f64> = t
        .mesh
        .vertices
        .iter()
        .map(|v| {
            let pp = shape.project_point(&id, girth::math::point_to_glam(v), false);
            let d = (girth::math::point_from_glam(pp.point) - v).norm();
            if pp.is_inside { -d } else { d }
        })
        .collect();
    ds.sort_by(f64::total_cmp);
    println!(
        "truth mesh vertices against the collider (local frame, + outside): min {:.2} median {:.2} max {:.2} mm over {}; parts' centroid {:.2?} mm, centre of mass {:.2?} mm",
        ds[0] * 1e3,
        ds[ds.len() / 2] * 1e3,
        ds[ds.len() - 1] * 1e3,
        ds.len(),
        obj.parts_centroid().coords.map(|v| v * 1e3).as_slice(),
        obj.com_local_m.coords.map(|v| v * 1e3).as_slice()
    );
    let (r, snaps, _) = sim::replay(&t.grasp, &t.gripper, obj, &t.env, &t.params, every).unwrap();
    for s in &snaps {
        let h = s.hand_cam.inverse();
        let f = |i: usize| (h * s.fingers_cam[i]).translation.vector.map(|v| v * 1e3);
        let com = h * (s.object_cam * obj.com_local_m);
        println!(
            "t {:.3} {:5}  fingers y {:.1} / {:.1} mm  object centre of mass {:.1?} mm",
            s.t_s,
            s.phase,
            f(0).y,
            f(1).y,
            com.coords.map(|v| v * 1e3).as_slice()
        );
        for c in s.contacts.iter().filter(|c| c.force_n > 0.05) {
            let pts: Vec<String> = c
                .points
                .iter()
                .filter(|p| p.2 > 0.05)
                .map(|(p, d, f, n)| {
                    let p = h * p;
                    let n = h.rotation * n;
                    format!(
                        "({:.1},{:.1},{:.1}) d {:.2} mm {:.1} N n ({:.2},{:.2},{:.2})",
                        p.x * 1e3,
                        p.y * 1e3,
                        p.z * 1e3,
                        d * 1e3,
                        f,
                        n.x,
                        n.y,
                        n.z
                    )
                })
                .collect();
            println!(
                "    {} - {}: {:.1} N  {}",
                c.a,
                c.b,
                c.force_n,
                pts.join("  ")
            );
        }
    }
    println!("{}: {}", r.stage.name(), r.detail);
}

/// A trial of an eval JSON, loaded.
struct Trial {
    label: String,
    kind: String,
    object: Object,
    env: Environment,
    grasp: GraspPose,
    gripper: Gripper,
    params: HoldParams,
    mesh: girth::mesh::TriangleMesh,
}

impl Trial {
    /// `EVAL.json DATASET FRAME_SUBSTRING ID RANK [VARIANT]`.
    fn load(args: &[String]) -> Self {
        use girth::io::clubs::{CalibrationSource, load_frame};
        let eval: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&args[0]).unwrap()).unwrap();
        let frames = girth::eval::frame_list(&PathBuf::from(&args[1])).unwrap();
        let id: u16 = args[3].parse().unwrap();
        let rank: usize = args[4].parse().unwrap();
        let o = eval["objects"]
            .as_array()
            .unwrap()
            .iter()
            .find(|o| {
                o["frame"].as_str().unwrap().contains(&args[2])
                    && o["id"].as_u64() == Some(u64::from(id))
            })
            .expect("the object in the JSON");
        let fname = o["frame"].as_str().unwrap();
        let g = &o["grasps"][rank - 1];
        let f = frames.iter().find(|f| f.name == fname).unwrap();
        let fr = load_frame(&f.dir, &f.timestamp, &CalibrationSource::Presets).unwrap();
        let truth = fr.truth.unwrap();
        let ot = truth.objects.iter().find(|x| x.id == id).unwrap();
        let object = Object::from_truth(ot, &f.dir).unwrap();
        let container = girth::container::container_from_truth(&truth);
        let mut env = Environment::from_truth(&truth, &f.dir, id, &container).unwrap();
        let v = |v: &serde_json::Value, i: usize| v[i].as_f64().unwrap();
        let q = &g["quat_xyzw"];
        let rot = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            v(q, 3),
            v(q, 0),
            v(q, 1),
            v(q, 2),
        ));
        let tcp = &g["tcp_m"];
        let hand_cam =
            Isometry3::from_parts(Translation3::new(v(tcp, 0), v(tcp, 1), v(tcp, 2)), rot);
        let mut params = HoldParams::default();
        match args.get(5).map_or("-", String::as_str) {
            "alone" => {
                env.others.clear();
                env.container.clear();
            }
            "noothers" => env.others.clear(),
            "mu2" => params.friction = 2.0,
            "dynamic" => params.clutter = girth::sim::Clutter::Dynamic,
            _ => {}
        }
        Self {
            label: ot.label.clone(),
            kind: ot.kind.clone(),
            object,
            env,
            grasp: GraspPose {
                hand_cam,
                opening_m: g["opening_m"].as_f64().unwrap(),
            },
            gripper: gripper("franka_hand.urdf"),
            params,
            mesh: girth::mesh::TriangleMesh::from_obj_file(&f.dir.join(&ot.mesh)).unwrap(),
        }
    }
}

/// Every trial of an eval JSON that ended in one of STAGES: `batch EVAL.json DATASET [STAGE...]`,
/// one line each at the end of closing: each pad's force on the object, the lean of its contact
/// normal from the closing axis (force-weighted) and how much of that force is on the pad's tip
/// row (within 1 mm of its tip), the force the environment puts on the object, and the verdict.
fn batch(args: Vec<String>) {
    let eval: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&args[0]).unwrap()).unwrap();
    let stages = &args[2..];
    println!(
        "frame\tid\tkind\trank\tstage\tpad0_n\tlean0_deg\ttip0\tpad1_n\tlean1_deg\ttip1\tenv_n\tcom_off_mm\tclose_motion_mm\tdetail"
    );
    for o in eval["objects"].as_array().unwrap() {
        let fname = o["frame"].as_str().unwrap();
        let id = o["id"].as_u64().unwrap().to_string();
        for (r, g) in o["grasps"].as_array().unwrap().iter().enumerate() {
            let stage = g["hold"].as_str().unwrap_or("");
            if g["quat_xyzw"].is_null()
                || (!stages.is_empty() && !stages.iter().any(|s| s == stage))
            {
                continue;
            }
            let a = [
                args[0].clone(),
                args[1].clone(),
                fname.to_string(),
                id.clone(),
                (r + 1).to_string(),
            ];
            let t = Trial::load(&a);
            let (res, snaps, _) =
                sim::replay(&t.grasp, &t.gripper, &t.object, &t.env, &t.params, 100.0).unwrap();
            // The forced record at the end of closing: the second `close` snapshot.
            let Some(s) = snaps.iter().filter(|s| s.phase == "close").nth(1) else {
                continue;
            };
            let h = s.hand_cam.inverse();
            let tip = t.gripper.pad_size_m[1] / 2.0 - 1e-3;
            let mut cols = Vec::new();
            for i in 0..2 {
                let pre = format!("finger {i} ");
                let (mut f, mut nw, mut ftip) = (0.0, Vector3::zeros(), 0.0);
                for c in s.contacts.iter().filter(|c| {
                    (c.a.starts_with(&pre) && c.b == "object")
                        || (c.b.starts_with(&pre) && c.a == "object")
                }) {
                    for (p, _, fi, n) in &c.points {
                        f += fi;
                        nw += (h.rotation * n) * *fi;
                        if (h * p).z > tip {
                            ftip += fi;
                        }
                    }
                }
                let lean = if nw.norm() > 0.0 {
                    nw.normalize().y.abs().acos().to_degrees()
                } else {
                    f64::NAN
                };
                cols.push(format!(
                    "{f:.1}\t{lean:.1}\t{:.2}",
                    if f > 0.0 { ftip / f } else { 0.0 }
                ));
            }
            let env_n: f64 = s
                .contacts
                .iter()
                .filter(|c| (c.a == "object") != (c.b == "object"))
                .filter(|c| !c.a.starts_with("finger") && !c.b.starts_with("finger"))
                .map(|c| c.force_n)
                .sum();
            let com = h * t.object.com_cam();
            println!(
                "{fname}\t{id}\t{}\t{}\t{}\t{}\t{env_n:.1}\t{:.1}\t{:.1}\t{}",
                t.kind,
                r + 1,
                res.stage.name(),
                cols.join("\t"),
                (com.x * com.x + com.z * com.z).sqrt() * 1e3,
                res.object_motion_close_m * 1e3,
                res.detail
            );
        }
    }
}

/// The judge's view of one trial at the end of closing (from [`sim::replay`]'s snapshots): each
/// pad's force on the object, the force-weighted lean of its contact normal from the closing
/// axis and the share of its force on the tip row (within 1 mm of the tip), the force the
/// environment puts on the object, and the force along gravity the neighbours put on it (it lies
/// under one, or the squeeze wedges it under one: "pinned"), from the first snapshot with
/// contacts: the end of closing, as the world is not stepped before the close and gravity is off
/// while the pads close.
struct JudgeView {
    pad_n: [f64; 2],
    lean_deg: [f64; 2],
    tip: [f64; 2],
    env_n: f64,
    pinned_n: f64,
    com_off_mm: f64,
}

fn judge_view(
    snaps: &[sim::Snapshot],
    gripper: &Gripper,
    object: &Object,
    gravity: &Vector3<f64>,
) -> Option<JudgeView> {
    let s = snaps.iter().filter(|s| s.phase == "close").nth(1)?;
    let h = s.hand_cam.inverse();
    let tip = gripper.pad_size_m[1] / 2.0 - 1e-3;
    let mut v = JudgeView {
        pad_n: [0.0; 2],
        lean_deg: [f64::NAN; 2],
        tip: [0.0; 2],
        env_n: 0.0,
        pinned_n: 0.0,
        com_off_mm: 0.0,
    };
    for i in 0..2 {
        let pre = format!("finger {i} ");
        let (mut f, mut nw, mut ftip) = (0.0, Vector3::zeros(), 0.0);
        for c in s.contacts.iter().filter(|c| {
            (c.a.starts_with(&pre) && c.b == "object") || (c.b.starts_with(&pre) && c.a == "object")
        }) {
            for (p, _, fi, n) in &c.points {
                f += fi;
                nw += (h.rotation * n) * *fi;
                if (h * p).z > tip {
                    ftip += fi;
                }
            }
        }
        v.pad_n[i] = f;
        if nw.norm() > 0.0 {
            v.lean_deg[i] = nw.normalize().y.abs().acos().to_degrees();
        }
        v.tip[i] = if f > 0.0 { ftip / f } else { 0.0 };
    }
    v.env_n = s
        .contacts
        .iter()
        .filter(|c| (c.a == "object") != (c.b == "object"))
        .filter(|c| !c.a.starts_with("finger") && !c.b.starts_with("finger"))
        .map(|c| c.force_n)
        .sum();
    // The first snapshot with contacts (the end of closing), the neighbours' push on the
    // object along gravity (a neighbour over it).
    let g = gravity.normalize();
    if let Some(s0) = snaps.iter().find(|s| !s.contacts.is_empty()) {
        for c in s0.contacts.iter().filter(|c| {
            (c.a == "object" && c.b.starts_with("neighbour"))
                || (c.b == "object" && c.a.starts_with("neighbour"))
        }) {
            // The normal points from `a` to `b`: the force on the object is along −n when it
            // is `a`, along +n when it is `b`.
            let sign = if c.a == "object" { -1.0 } else { 1.0 };
            for (_, _, f, n) in &c.points {
                v.pinned_n += (sign * n.dot(&g) * f).max(0.0);
            }
        }
    }
    let com = h * (s.object_cam * object.com_local_m);
    v.com_off_mm = (com.x * com.x + com.z * com.z).sqrt() * 1e3;
    Some(v)
}

/// `girth EVAL.json DATASET [TOP_K]`: every object of a `girth eval` JSON that got a grasp is
/// planned again as the evaluation plans it (its label's mask, default options, top k 7), and
/// each of its grasps (the first TOP_K, default all) is run in the judge with its contacts
/// recorded. One row per grasp: the judge's verdict and class at the end of closing, and
/// girth's own prediction of the same grasp ([`girth::grasp::pads`]: where the pads touch the
/// measured solid, the contact normal's lean, the weight's moment, a pinned end). The row's
/// `tcp_match` says the re-planned top-1 is the JSON's. With `--no-pad-gates` the grasps are
/// planned as `girth eval --no-pad-gates` plans them (every collision-free grasp, whatever the
/// prediction), so each gate's precision and recall can be read off the rows. The hold model's
/// features ([`girth::grasp::score::HOLD_FEATURES`], prefixed `f_`) follow, and `p_side_pts`
/// closes the row: the object's occluder points along its outline
/// ([`girth::grasp::pads::side_occluders`]), `inside,above_top,above_surface` in mm each,
/// `;`-separated (`-` for none); `p_side` counts those resting on the solid.
fn girth_rows(args: Vec<String>) {
    let no_gates = args.iter().any(|a| a == "--no-pad-gates");
    let args: Vec<String> = args.into_iter().filter(|a| a != "--no-pad-gates").collect();
    use girth::io::clubs::{CalibrationSource, load_frame};
    use girth::pipeline::{FrameInput, GraspOptions, Target, grasp};
    let eval: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&args[0]).unwrap()).unwrap();
    let frames = girth::eval::frame_list(&PathBuf::from(&args[1])).unwrap();
    let top_k: usize = args.get(2).map_or(usize::MAX, |a| a.parse().unwrap());
    let g = gripper("franka_hand.urdf");
    let params = HoldParams::default();
    let mut gopts = GraspOptions::default();
    gopts.plan.score.pad_gates = !no_gates;
    let mu = params.friction;
    println!(
        "frame\tid\tkind\tshape\tsection\trank\tscore\tstage\tclass\tpad0_n\tlean0\ttip0\tpad1_n\tlean1\ttip1\tenv_n\tpinned_n\tcom_off_mm\traise_mm\ttilt_deg\ttcp_match\t{}\t{}\tp_slean0_deg\tp_slean1_deg\tp_side_pts",
        girth::grasp::pads::PREDICTION_HEADER,
        girth::grasp::score::HOLD_FEATURES
            .map(|f| format!("f_{f}"))
            .join("\t")
    );
    let objects = eval["objects"].as_array().unwrap();
    let mut last: Option<(String, girth::io::clubs::Frame)> = None;
    for o in objects {
        let Some(jg) = o["grasps"].as_array().filter(|g| !g.is_empty()) else {
            continue;
        };
        let fname = o["frame"].as_str().unwrap();
        let id = o["id"].as_u64().unwrap() as u16;
        if last.as_ref().is_none_or(|l| l.0 != fname) {
            let f = frames.iter().find(|f| f.name == fname).unwrap();
            let fr = load_frame(&f.dir, &f.timestamp, &CalibrationSource::Presets).unwrap();
            last = Some((fname.to_string(), fr));
        }
        let (_, fr) = last.as_ref().unwrap();
        let dir = frames.iter().find(|f| f.name == fname).unwrap().dir.clone();
        let truth = fr.truth.clone().unwrap();
        let ot = truth.objects.iter().find(|x| x.id == id).unwrap();
        let input = FrameInput::from_clubs(fr.clone());
        let Some(label) = input.labels.iter().find(|l| l.name == ot.label) else {
            continue;
        };
        let rep = match grasp(&input, &Target::Mask(label.mask.clone()), &g, &gopts) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("{fname} {id}: {e}");
                continue;
            }
        };
        let object = Object::from_truth(ot, &dir).unwrap();
        let container = girth::container::container_from_truth(&truth);
        let env = Environment::from_truth(&truth, &dir, id, &container).unwrap();
        let t0 = &jg[0]["tcp_m"];
        // The occluders along the outline, once per object: (inside the footprint, above the
        // solid's top, above its surface there), mm.
        let solid = girth::grasp::pads::MeasuredSolid::from_profile(&rep.profile);
        let side = girth::grasp::pads::side_occluders(
            &rep.profile,
            &solid,
            &input.depth,
            &input.camera,
            &rep.plan.gravity_cam,
        );
        let side_n = side
            .iter()
            .filter(|o| girth::grasp::pads::rests_on(o))
            .count();
        // The seen points in the lift's way, once per object (`grasp::lift`; the label's
        // mask, as the pipeline's target).
        let lift_n = girth::grasp::lift::lift_path(
            &girth::grasp::lift::revolution_samples(&rep.profile),
            &input.depth,
            &input.camera,
            &rep.plan.gravity_cam,
            &label.mask,
            &container,
            girth::grasp::lift::LIFT_M,
        )
        .blocked;
        let side_pts: Vec<String> = side
            .iter()
            .map(|o| {
                format!(
                    "{:.0},{:.0},{:.0}",
                    o.inside_m * 1e3,
                    o.above_top_m * 1e3,
                    o.above_surface_m * 1e3
                )
            })
            .collect();
        let side_pts = if side_pts.is_empty() {
            "-".to_string()
        } else {
            side_pts.join(";")
        };
        for (r, pg) in rep.plan.grasps.iter().enumerate().take(top_k) {
            let pose = sim::GraspPose::from_planned(pg);
            let (res, snaps, _) = sim::replay(&pose, &g, &object, &env, &params, 100.0).unwrap();
            let stage = res.stage.name();
            let v = judge_view(&snaps, &g, &object, &env.gravity_cam.into_inner());
            let class = match (&v, res.success) {
                (_, true) => "held",
                (None, _) => stage,
                (Some(v), _) => {
                    let slope = (0..2).any(|i| {
                        v.pad_n[i] > 1.0
                            && (v.tip[i] > 0.5 || v.lean_deg[i] > mu.atan().to_degrees())
                    });
                    if stage == "no_contact" || stage == "collision" || stage == "approach" {
                        stage
                    } else if v.pinned_n > 0.5 {
                        "pinned"
                    } else if slope {
                        "tip_or_slope"
                    } else if v.com_off_mm > 40.0 {
                        "com_off"
                    } else {
                        "other"
                    }
                }
            };
            let t = pg.clearance.hand.translation.vector;
            let tcp_match =
                r > 0 || (0..3).all(|k| (t[k] - t0[k].as_f64().unwrap_or(f64::NAN)).abs() < 1e-6);
            let cols = v.as_ref().map_or_else(
                || vec!["nan".to_string(); 9].join("\t"),
                |v| {
                    format!(
                        "{:.1}\t{:.1}\t{:.2}\t{:.1}\t{:.1}\t{:.2}\t{:.1}\t{:.2}\t{:.1}",
                        v.pad_n[0],
                        v.lean_deg[0],
                        v.tip[0],
                        v.pad_n[1],
                        v.lean_deg[1],
                        v.tip[1],
                        v.env_n,
                        v.pinned_n,
                        v.com_off_mm
                    )
                },
            );
            let pred = girth::grasp::pads::predict(
                &rep.profile,
                &input.depth,
                &input.camera,
                &g,
                &pg.clearance,
                &gopts.plan.score,
            )
            .with_gravity(
                &pg.clearance.hand,
                &rep.profile.centroid(),
                &rep.plan.gravity_cam,
            )
            .with_side_pin(side_n)
            .with_lift_pin(lift_n);
            let sl = girth::grasp::pads::surface_leans(
                &input.depth,
                &input.camera,
                &pg.clearance.hand,
                &pred.pads,
            );
            let feats: Vec<String> = pg
                .scored
                .terms
                .features()
                .iter()
                .map(|f| format!("{f:.4}"))
                .collect();
            println!(
                "{fname}\t{id}\t{}\t{:?}\t{:?}\t{}\t{:.3}\t{stage}\t{class}\t{cols}\t{:.1}\t{:.1}\t{tcp_match}\t{}\t{}\t{:.1}\t{:.1}\t{side_pts}",
                ot.kind,
                rep.profile.shape,
                pg.scored.candidate.section,
                r + 1,
                pg.scored.score,
                pg.clearance.raise_m * 1e3,
                pg.clearance
                    .approach
                    .angle(&pg.clearance.candidate.view)
                    .to_degrees(),
                pred.row(),
                feats.join("\t"),
                sl[0].to_degrees(),
                sl[1].to_degrees()
            );
        }
    }
}
