//! Ground truth that cannot lie (issue 11): the reproducers of objects that tunnelled through
//! the floor (`--seed 7002`, box_1) or ended on the table (`--seed 7004`, box_4) now give scenes
//! whose every object is inside the box and at rest, checked here from the written files alone
//! (truth JSON, collision parts OBJ) as an outside consumer would; the self-check refuses a
//! corrupted scene; a layout that cannot rest is an error and nothing is written.

use std::path::Path;

use girth::io::clubs::{CalibrationSource, LabelFile, list_scenes, load_frame};
use girth::io::truth::Truth;
use girth::math::pose_to_glam;
use girth::scene::SceneSpec;
use girth::scene::check::{COLD_REST_LIMIT_M, Check, check_labels, check_physics};
use girth::scene::generate::{
    SceneError, generate, generate_each, object_label, render_frame, scene_seed, setup_scene,
};
use girth::scene::parts::parse_collision_parts;
use girth::scene::settle::SettleParams;
use nalgebra::{Isometry3, Point3, Vector3};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use rapier3d::prelude::*;

/// The box of a truth as five slabs `(centre, half extents)` in the world, from `box.pose_world`,
/// `inner_size_m`, `wall_m` and `floor_m` only.
fn slabs(t: &Truth) -> Vec<(Point3<f64>, Vector3<f64>)> {
    let b = &t.box_;
    let [lx, ly, lz] = b.inner_size_m;
    let (w, f) = (b.wall_m, b.floor_m);
    let p = b.pose_world.to_iso();
    [
        (
            Vector3::new(0.0, 0.0, -f / 2.0),
            Vector3::new(lx / 2.0 + w, ly / 2.0 + w, f / 2.0),
        ),
        (
            Vector3::new(lx / 2.0 + w / 2.0, 0.0, lz / 2.0),
            Vector3::new(w / 2.0, ly / 2.0 + w, lz / 2.0),
        ),
        (
            Vector3::new(-lx / 2.0 - w / 2.0, 0.0, lz / 2.0),
            Vector3::new(w / 2.0, ly / 2.0 + w, lz / 2.0),
        ),
        (
            Vector3::new(0.0, ly / 2.0 + w / 2.0, lz / 2.0),
            Vector3::new(lx / 2.0, w / 2.0, lz / 2.0),
        ),
        (
            Vector3::new(0.0, -ly / 2.0 - w / 2.0, lz / 2.0),
            Vector3::new(lx / 2.0, w / 2.0, lz / 2.0),
        ),
    ]
    .into_iter()
    .map(|(c, h)| (p * Point3::from(c), h))
    .collect()
}

/// Every frame of every scene under `root`: each object's collision parts (read from its OBJ)
/// placed by `pose_world` lie inside the box the truth describes (2 mm), no two interpenetrate
/// by more than 2 mm (exact parry contact), and restarted from the truth in a world built from
/// the truth alone they stay within [`COLD_REST_LIMIT_M`] for 0.25 s. Returns the objects seen.
fn check_written_scenes(root: &Path) -> usize {
    let mut seen = 0;
    for s in list_scenes(root).unwrap() {
        let sf = &s.sensors[0];
        for ts in &sf.timestamps {
            let f = load_frame(&sf.dir, ts, &CalibrationSource::Presets).unwrap();
            let t = f.truth.as_ref().unwrap();
            let b = &t.box_;
            assert_eq!((b.wall_m, b.floor_m), (0.01, 0.01), "{}", s.name);
            let floor = b.pose_world.to_iso();
            let [lx, ly, _] = b.inner_size_m;
            let mut world = PhysicsWorld::new();
            world.gravity = Vector::new(0.0, 0.0, -9.81);
            {
                let ip = &mut world.integration_parameters;
                ip.dt = 1.0 / 240.0;
                ip.num_solver_iterations = 4;
                ip.friction_model = FrictionModel::Coulomb;
                ip.contact_recycling = false;
                ip.contact_softness = SpringCoefficients::new(300.0, 10.0);
                ip.static_contact_softness = SpringCoefficients::new(600.0, 10.0);
            }
            let mut fixed = Vec::new();
            for (c, h) in slabs(t) {
                let (_, col) = world.insert(
                    RigidBodyBuilder::fixed()
                        .translation(Vector::new(c.x as f32, c.y as f32, c.z as f32)),
                    ColliderBuilder::cuboid(h.x as f32, h.y as f32, h.z as f32).friction(0.5),
                );
                fixed.push(col);
            }
            let mut objs = Vec::new();
            for o in &t.objects {
                let text =
                    std::fs::read_to_string(sf.dir.join(o.collision_parts.as_deref().unwrap()))
                        .unwrap();
                let parts = parse_collision_parts(&text).unwrap();
                assert!(!parts.is_empty(), "{}: {} has no parts", s.name, o.label);
                let pose = o.pose_world.to_iso();
                for q in parts.iter().flatten() {
                    // In the inner floor's frame: within the walls, above the floor.
                    let l = floor.inverse() * (pose * q);
                    let out = (l.x.abs() - lx / 2.0).max(l.y.abs() - ly / 2.0).max(-l.z);
                    assert!(
                        out <= 0.002,
                        "{} {}: part vertex {} is {:.1} mm outside the box",
                        s.name,
                        o.label,
                        pose * q,
                        out * 1e3
                    );
                }
                let hulls: Vec<(Pose, SharedShape)> = parts
                    .iter()
                    .map(|p| {
                        let pts: Vec<Vector> = p.iter().map(girth::math::point_to_glam).collect();
                        (Pose::IDENTITY, SharedShape::convex_hull(&pts).unwrap())
                    })
                    .collect();
                let shape = SharedShape::compound(hulls);
                let (bh, ch) = world.insert(
                    RigidBodyBuilder::dynamic()
                        .pose(pose_to_glam(&pose))
                        .angular_damping(1.0)
                        .linear_damping(0.1),
                    ColliderBuilder::new(shape)
                        .mass(o.mass_kg as f32)
                        .friction(0.5),
                );
                objs.push((o.label.clone(), pose, parts, bh, ch));
            }
            for (a, (la, _, _, _, ca)) in objs.iter().enumerate() {
                let others = objs[a + 1..]
                    .iter()
                    .map(|o| (o.0.clone(), o.4))
                    .chain(fixed.iter().map(|&c| ("the box".to_string(), c)));
                for (lb, cb) in others {
                    let (c1, c2) = (&world.colliders[*ca], &world.colliders[cb]);
                    if let Ok(Some(c)) = rapier3d::parry::query::contact(
                        c1.position(),
                        c1.shape(),
                        c2.position(),
                        c2.shape(),
                        0.0,
                    ) {
                        assert!(
                            -c.dist <= 0.002,
                            "{}: {la} is {:.2} mm into {lb}",
                            s.name,
                            -c.dist * 1e3
                        );
                    }
                }
            }
            for _ in 0..60 {
                world.step();
            }
            for (label, p0, parts, bh, _) in &objs {
                let p1 = girth::math::pose_from_glam(world.bodies[*bh].position());
                let d = parts
                    .iter()
                    .flatten()
                    .map(|q| (p1 * q - p0 * q).norm())
                    .fold(0.0, f64::max);
                assert!(
                    d <= COLD_REST_LIMIT_M,
                    "{} {label}: moves {:.2} mm in 0.25 s from its truth pose",
                    s.name,
                    d * 1e3
                );
            }
            seen += t.objects.len();
        }
    }
    seen
}

/// `girth scene generate --scenes 5 --seed 7002` wrote box_1 with 9 of its 11 objects about 1 km
/// below the floor: rapier's `RigidBody::sleep()` set the sleep flag without telling the island
/// manager, so the bodies kept falling under gravity while the narrow phase stopped giving their
/// contacts with the box to the solver. `--seed 7004` wrote box_4 with a spray can on the table:
/// the last re-settling let it roll over the wall and nothing checked the box again.
#[test]
fn reproducers_rest_inside_the_box() {
    let spec = SceneSpec::default();
    for (seed, scenes, name, drawn) in [(7002u64, 1usize, "box_1", 11usize), (7004, 4, "box_4", 9)]
    {
        let dir = tempfile::tempdir().unwrap();
        let reports = generate(dir.path(), scenes, seed, &spec).unwrap();
        let r = reports.last().unwrap();
        assert!(r.dir.ends_with(name), "{}", r.dir.display());
        assert_eq!(r.objects_drawn, drawn, "the reproducer's draw");
        // The summary counts what the truth holds, and what the truth holds is inside and at rest.
        let ts = &r.timestamps[0];
        let f = load_frame(
            &r.dir.join("realsense_d415"),
            ts,
            &CalibrationSource::Presets,
        )
        .unwrap();
        assert_eq!(f.truth.as_ref().unwrap().objects.len(), r.objects_kept);
        // Most stay in the box (11 of 11 and 6 of 9 here): not a run that removed the pile.
        assert!(r.objects_kept * 3 >= r.objects_drawn * 2, "{r:?}");
        assert!(r.rest_drift_m <= SettleParams::default().max_rest_drift_m());
        let seen = check_written_scenes(dir.path());
        let kept: usize = reports.iter().map(|r| r.objects_kept).sum();
        assert_eq!(seen, kept);
    }
}

/// The checks run on a set-up scene refuse it once it is corrupted, each naming the object and
/// the check: an object moved below the floor, one lifted into the air, two overlapping, a label
/// that does not match its mask.
#[test]
fn the_self_check_refuses_a_corrupted_scene() {
    let spec = SceneSpec {
        raw_depth: false,
        ..SceneSpec::default()
    };
    let mut rng = Pcg64Mcg::seed_from_u64(scene_seed(11, 0));
    let setup = setup_scene(&spec, 8, &mut rng).unwrap();
    let kept: Vec<_> = setup
        .settled
        .kept
        .iter()
        .map(|&i| &setup.objects[i])
        .collect();
    let labels: Vec<String> = kept
        .iter()
        .enumerate()
        .map(|(k, o)| object_label(o.kind, k))
        .collect();
    let poses = setup.settled.poses_world.clone();
    let (bx, p) = (&spec.box_spec, &spec.settle);
    let ok = check_physics(&kept, &labels, &poses, bx, p).unwrap();
    assert!(ok.max_penetration_m <= 0.002 && ok.cold_drift_m <= COLD_REST_LIMIT_M);

    // Below the floor by 5 cm.
    let mut bad = poses.clone();
    bad[0] = Isometry3::translation(0.0, 0.0, -0.05) * bad[0];
    let e = check_physics(&kept, &labels, &bad, bx, p).unwrap_err();
    assert_eq!(
        (e.check, e.object.as_str()),
        (Check::Inside, labels[0].as_str())
    );
    assert!(e.to_string().contains("below the inner floor"), "{e}");

    // The object whose top is highest, lifted 3 cm into the air: nothing is above it to overlap,
    // and it falls 3 cm.
    let top = (0..kept.len())
        .max_by(|&a, &b| {
            let h = |k: usize| {
                kept[k]
                    .hull_parts
                    .iter()
                    .flatten()
                    .map(|q| (poses[k] * q).z)
                    .fold(f64::MIN, f64::max)
            };
            h(a).total_cmp(&h(b))
        })
        .unwrap();
    let mut bad = poses.clone();
    bad[top] = Isometry3::translation(0.0, 0.0, 0.03) * bad[top];
    let e = check_physics(&kept, &labels, &bad, bx, p).unwrap_err();
    assert_eq!(
        (e.check, e.object.as_str()),
        (Check::Rest, labels[top].as_str())
    );

    // A second copy of an object in the same place (both inside the box).
    let (mut twice, mut names, mut bad) = (kept.clone(), labels.clone(), poses.clone());
    twice.push(kept[0]);
    names.push("copy_of_the_first".into());
    bad.push(poses[0]);
    let e = check_physics(&twice, &names, &bad, bx, p).unwrap_err();
    assert_eq!(e.check, Check::Interpenetration, "{e}");
    assert!(
        e.object == labels[0] && e.to_string().contains("copy_of_the_first"),
        "{e}"
    );

    // Labels: the largest piece's polygon shifted, then a label naming nobody.
    let cam = girth::scene::generate::registered_camera(spec.sensor).unwrap();
    let rays = girth::scene::render::RayGrid::new(&cam).unwrap();
    let pose = girth::scene::generate::random_camera_pose(&mut rng, bx);
    let fo = render_frame(&setup, &spec, &cam, &rays, None, &pose, "1500000000", 1);
    assert_eq!(
        check_labels(&fo.truth, &fo.instances, &fo.labels).unwrap(),
        1.0
    );
    let mut labels_bad: LabelFile = fo.labels.clone();
    // The largest piece's polygon shifted by 5 px: most of its pixels are still covered, not all.
    let big = (0..labels_bad.bbox.len())
        .max_by(|&a, &b| {
            let area = |k: usize| labels_bad.bbox[k][2] * labels_bad.bbox[k][3];
            area(a).total_cmp(&area(b))
        })
        .unwrap();
    let name = labels_bad.labels[big].clone();
    for q in &mut labels_bad.poly[big] {
        q[0] += 5.0;
    }
    let e = check_labels(&fo.truth, &fo.instances, &labels_bad).unwrap_err();
    assert_eq!((e.check, e.object.as_str()), (Check::Label, name.as_str()));
    assert!(e.to_string().contains("IoU"), "{e}");
    let mut labels_bad = fo.labels.clone();
    labels_bad.labels[0] = "teapot_99".into();
    let e = check_labels(&fo.truth, &fo.instances, &labels_bad).unwrap_err();
    assert_eq!(e.object, "teapot_99");
}

/// A scene that cannot pass (no layout can rest when nothing may move at all) is an error naming
/// the scene, the object and the check, and nothing of it is written.
#[test]
fn a_scene_that_fails_its_checks_is_an_error_and_not_written() {
    let dir = tempfile::tempdir().unwrap();
    let spec = SceneSpec {
        objects_min: 2,
        objects_max: 3,
        raw_depth: false,
        settle: SettleParams {
            rest_linvel_m_s: 0.0,
            max_time_s: 0.5,
            ..SettleParams::default()
        },
        ..SceneSpec::default()
    };
    let e = generate(dir.path(), 1, 5, &spec).unwrap_err();
    let msg = e.to_string();
    assert!(
        matches!(&e, SceneError::Check { scene, failure, .. } if scene == "box_1" && failure.check == Check::Rest),
        "{msg}"
    );
    assert!(msg.contains("box_1") && msg.contains("at-rest"), "{msg}");
    let root = dir.path().join("box_scenes");
    let left: Vec<_> = std::fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

/// An absurd count is refused before any work, and the output folder is read once: a scene
/// already there (box_3) is found before box_1 is written, even when a million are asked for.
#[test]
fn counts_are_bounded_and_the_output_is_checked_once() {
    let dir = tempfile::tempdir().unwrap();
    let spec = SceneSpec::default();
    let e = generate_each(dir.path(), 4_294_967_296_000, 1, &spec, |_| {}).unwrap_err();
    assert!(e.to_string().contains("need 1..=1000000"), "{e}");
    std::fs::create_dir_all(dir.path().join("box_scenes/box_3")).unwrap();
    let mut called = 0;
    let e = generate_each(dir.path(), 1_000_000, 1, &spec, |_| called += 1).unwrap_err();
    assert!(
        matches!(&e, SceneError::Exists(p) if p.ends_with("box_3")),
        "{e}"
    );
    assert_eq!(called, 0);
    assert!(!dir.path().join("box_scenes/box_1").exists());
}

/// Scenes stream: the callback sees each scene once it is in place, in order.
#[test]
fn each_scene_is_reported_as_it_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let spec = SceneSpec {
        sensor: girth::io::clubs::ClubsSensor::Primesense,
        objects_min: 2,
        objects_max: 3,
        raw_depth: false,
        ..SceneSpec::default()
    };
    let mut seen = Vec::new();
    generate_each(dir.path(), 2, 3, &spec, |r| {
        assert!(
            r.dir.join("primesense/truth").is_dir(),
            "{}",
            r.dir.display()
        );
        seen.push(r.dir.file_name().unwrap().to_string_lossy().into_owned());
    })
    .unwrap();
    assert_eq!(seen, ["box_1", "box_2"]);
    assert!(check_written_scenes(dir.path()) >= 2);
}
