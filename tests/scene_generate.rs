//! A generated scene read back through the CLUBS reader: labels against instances, truth against
//! rendering, depth units and noise, determinism.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use girth::io::clubs::{CalibrationSource, ClubsSensor, list_scenes, load_frame, load_instances};
use girth::scene::SceneSpec;
use girth::scene::generate::generate;
use nalgebra::{Point3, Vector3};

/// One D415 scene (1280×720, 8–10 objects), generated once for the tests of this file.
fn scene() -> &'static (tempfile::TempDir, PathBuf) {
    static S: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    S.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let spec = SceneSpec {
            objects_min: 8,
            objects_max: 10,
            ..SceneSpec::default()
        };
        let r = generate(dir.path(), 1, 42, &spec).unwrap();
        let sensor_dir = r[0].dir.join("realsense_d415");
        (dir, sensor_dir)
    })
}

fn first_ts(sensor_dir: &Path) -> String {
    let scenes = list_scenes(sensor_dir.parent().unwrap().parent().unwrap()).unwrap();
    assert_eq!(scenes.len(), 1);
    assert_eq!(scenes[0].name, "box_1");
    assert_eq!(scenes[0].sensors[0].sensor, "realsense_d415");
    let ts = scenes[0].sensors[0].timestamps[0].clone();
    assert_eq!(ts.len(), 10);
    ts
}

#[test]
fn label_polygons_match_instance_masks() {
    let (_d, sensor_dir) = scene();
    let ts = first_ts(sensor_dir);
    let f = load_frame(sensor_dir, &ts, &CalibrationSource::Presets).unwrap();
    let truth = f.truth.as_ref().unwrap();
    let inst = load_instances(&f.paths.instances, 1280, 720).unwrap();
    let labels = f.labels.as_ref().unwrap();
    let by_name: BTreeMap<&str, &girth::io::clubs::Label> =
        labels.iter().map(|l| (l.name.as_str(), l)).collect();
    let mut checked = 0;
    for o in &truth.objects {
        let n_inst = inst.pixels().filter(|p| p.0[0] == o.id).count();
        assert_eq!(
            girth::io::clubs::instance_mask(&inst, o.id)
                .pixels()
                .filter(|p| p.0[0] > 0)
                .count(),
            n_inst
        );
        assert_eq!(
            f.label(&o.label).map(|l| &l.name),
            by_name.get(o.label.as_str()).map(|l| &l.name)
        );
        let Some(l) = by_name.get(o.label.as_str()) else {
            assert_eq!(n_inst, 0, "{} is visible but has no label", o.label);
            continue;
        };
        let (mut i, mut u) = (0usize, 0usize);
        for (p, m) in inst.pixels().zip(l.mask.pixels()) {
            let (a, b) = (p.0[0] == o.id, m.0[0] > 0);
            i += usize::from(a && b);
            u += usize::from(a || b);
        }
        let iou = i as f64 / u as f64;
        assert!(iou >= 0.98, "{}: IoU {iou}", o.label);
        checked += 1;
    }
    assert!(checked >= 3, "only {checked} labelled objects");
}

#[test]
fn truth_poses_agree_with_the_rendering() {
    let (_d, sensor_dir) = scene();
    let ts = first_ts(sensor_dir);
    let f = load_frame(sensor_dir, &ts, &CalibrationSource::Presets).unwrap();
    let t = f.truth.as_ref().unwrap();
    let inst = load_instances(&f.paths.instances, 1280, 720).unwrap();
    let wfc = t.world_from_camera.to_iso();
    let mut axes = 0;
    for o in &t.objects {
        // pose_cam = camera_from_world · pose_world.
        let pc = wfc.inverse() * o.pose_world.to_iso();
        let d = (pc.translation.vector - Vector3::from(o.pose_cam.t_m)).norm();
        assert!(d < 1e-9, "{}: pose_cam off by {d} m", o.label);
        // The mesh file placed by pose_world lies inside the box's inner walls (2 mm slack for
        // contact softness) and above its floor.
        let mesh = girth::mesh::TriangleMesh::from_obj_file(&sensor_dir.join(&o.mesh)).unwrap();
        assert!(mesh.volume() > 0.0);
        let bx = girth::container::BoxSpec::default();
        let pw = o.pose_world.to_iso();
        assert!(
            mesh.vertices
                .iter()
                .all(|v| bx.contains_xy(&(pw * v), 0.002)),
            "{} outside the box",
            o.label
        );
        if let (Some(a), Some(len), Some(p)) = (o.axis_cam, o.length_m, &o.diameter_profile) {
            let a = Vector3::from(a);
            assert!((a.norm() - 1.0).abs() < 1e-9);
            assert!((pc.rotation * Vector3::z() - a).norm() < 1e-9);
            assert!((p.s_m.last().unwrap() - len).abs() < 1e-12);
            // The axis midpoint of a mostly visible object projects onto its own pixels.
            if o.visible_fraction > 0.95 {
                let mid = Point3::from(pc.translation.vector + a * len / 2.0);
                let px = f.camera.project(&mid).unwrap();
                let (x, y) = (px.x.round() as u32, px.y.round() as u32);
                if x < 1280 && y < 720 {
                    let hit = (-2i64..=2).any(|dy| {
                        (-2i64..=2).any(|dx| {
                            let (xx, yy) = (
                                (x as i64 + dx).clamp(0, 1279) as u32,
                                (y as i64 + dy).clamp(0, 719) as u32,
                            );
                            inst.get_pixel(xx, yy).0[0] == o.id
                        })
                    });
                    // Seen from behind its midpoint the object itself covers it (it is between
                    // camera and axis); only an occluder can hide it.
                    assert!(
                        hit,
                        "{}: axis midpoint at {px} is not on its pixels",
                        o.label
                    );
                    axes += 1;
                }
            }
        } else {
            assert!(o.axis_cam.is_none() && o.length_m.is_none() && o.diameter_profile.is_none());
        }
        assert!(
            o.visible_fraction >= 0.0 && o.visible_fraction <= 1.0 + 1e-9,
            "{}",
            o.visible_fraction
        );
    }
    assert!(axes >= 1, "no solid of revolution checked");
}

#[test]
fn depth_is_in_sensor_units_with_z_squared_noise() {
    let (_d, sensor_dir) = scene();
    let ts = first_ts(sensor_dir);
    let f = load_frame(sensor_dir, &ts, &CalibrationSource::Presets).unwrap();
    assert!(f.registered);
    assert_eq!(
        f.depth_scale_m,
        ClubsSensor::RealsenseD415.calibration().depth_scale_m
    );
    let exact = girth::io::load_depth_png(&f.paths.depth_exact, f.depth_scale_m).unwrap();
    // Residuals divided by the model's σ = 0.004 z² must have unit spread: a wrong depth scale
    // would show as a ratio of 10 or 1000, a wrong noise model as a ratio far from 1.
    let (mut n, mut s2) = (0usize, 0.0f64);
    for y in 0..720 {
        for x in 0..1280 {
            if let (Some(a), Some(b)) = (f.depth.get(x, y), exact.get(x, y)) {
                let sigma = 0.004 * f64::from(b) * f64::from(b);
                let r = f64::from(a - b) / sigma;
                s2 += r * r;
                n += 1;
            }
        }
    }
    let ratio = (s2 / n as f64).sqrt();
    // Quantisation to 0.1 mm adds (1e-4)²/12 to a σ ≥ 1 mm: < 0.5 %; 5 % covers the sampling.
    assert!((ratio - 1.0).abs() < 0.05, "noise / model = {ratio}");
    // The depth camera's own view (15 mm beside the RGB camera, its own intrinsics) sees the same
    // box: the median depths agree within 1 cm.
    let raw = girth::io::load_depth_png(&f.paths.depth, f.depth_scale_m).unwrap();
    assert_eq!(raw.dimensions(), (1280, 720));
    let median = |d: &girth::DepthMap| {
        let mut v: Vec<f32> = d.as_slice().iter().copied().filter(|z| *z > 0.0).collect();
        v.sort_by(f32::total_cmp);
        v[v.len() / 2]
    };
    assert!(
        (median(&raw) - median(&f.depth)).abs() < 0.01,
        "{} vs {}",
        median(&raw),
        median(&f.depth)
    );
    // Missing depth from shadows and edges: some, not most.
    let missing = 1.0 - f.depth.valid_count() as f64 / exact.valid_count() as f64;
    assert!(
        missing > 0.005 && missing < 0.2,
        "missing fraction {missing}"
    );
}

fn hash_tree(dir: &Path) -> Vec<(String, u64)> {
    fn walk(d: &Path, root: &Path, out: &mut Vec<(String, u64)>) {
        let mut es: Vec<_> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        es.sort();
        for p in es {
            if p.is_dir() {
                walk(&p, root, out);
            } else {
                // FNV-1a of the bytes.
                let h = std::fs::read(&p)
                    .unwrap()
                    .iter()
                    .fold(0xcbf29ce484222325u64, |h, &b| {
                        (h ^ u64::from(b)).wrapping_mul(0x100000001b3)
                    });
                out.push((p.strip_prefix(root).unwrap().display().to_string(), h));
            }
        }
    }
    let mut v = Vec::new();
    walk(dir, dir, &mut v);
    v
}

#[test]
fn same_seed_same_bytes() {
    let spec = SceneSpec {
        sensor: ClubsSensor::Primesense,
        objects_min: 3,
        objects_max: 4,
        ..SceneSpec::default()
    };
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    generate(a.path(), 1, 7, &spec).unwrap();
    generate(b.path(), 1, 7, &spec).unwrap();
    let (ha, hb) = (hash_tree(a.path()), hash_tree(b.path()));
    assert!(ha.len() >= 9, "{ha:?}");
    assert_eq!(ha, hb);
    let c = tempfile::tempdir().unwrap();
    generate(c.path(), 1, 8, &spec).unwrap();
    assert_ne!(ha, hash_tree(c.path()), "another seed gives another scene");
}

#[test]
fn refuses_to_overwrite_a_scene() {
    let (d, sensor_dir) = scene();
    let before = std::fs::metadata(sensor_dir.join("truth"))
        .unwrap()
        .modified()
        .unwrap();
    let e = generate(d.path(), 1, 1, &SceneSpec::default()).unwrap_err();
    assert!(e.to_string().contains("box_1"), "{e}");
    assert_eq!(
        std::fs::metadata(sensor_dir.join("truth"))
            .unwrap()
            .modified()
            .unwrap(),
        before
    );
}
