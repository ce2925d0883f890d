//! Settled objects are at rest, inside the box, and do not interpenetrate (checked here with
//! parry on the physics shapes, independently of the simulator's own report). A layout the
//! simulator itself does not find at rest is drawn again, as `setup_scene` does.

use girth::container::BoxSpec;
use girth::math::pose_to_glam;
use girth::scene::generate::MAX_LAYOUTS;
use girth::scene::objects::{ALL_KINDS, sample_objects};
use girth::scene::settle::{SettleParams, physics_shape, settle};
use nalgebra::Vector3;
use parry3d::shape::Cuboid;
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

#[test]
fn objects_rest_inside_the_box_without_interpenetrating() {
    let bx = BoxSpec::default();
    let params = SettleParams::default();
    for seed in [1u64, 2, 3, 4, 5] {
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let objs = sample_objects(&mut rng, 12);
        let mut s = settle(&objs, &bx, &params, &mut rng);
        let mut layouts = 1;
        while !s.at_rest && layouts < MAX_LAYOUTS {
            s = settle(&objs, &bx, &params, &mut rng);
            layouts += 1;
        }
        assert!(
            s.at_rest,
            "seed {seed}: no layout of {MAX_LAYOUTS} came to rest ({} s simulated in the last)",
            s.sim_time_s
        );
        assert!(
            s.kept.len() >= 8,
            "seed {seed}: only {} of 12 stayed in the box",
            s.kept.len()
        );
        // At rest: nothing moves more than the rest speed allows over the 0.25 s after settling
        // (5 mm/s × 0.25 s = 1.25 mm; gravity alone would move a free object 0.3 m).
        for (&i, d) in s.kept.iter().zip(&s.drift_per_object_m) {
            assert!(
                *d < params.rest_linvel_m_s * 0.25,
                "seed {seed}: {:?} drifts {d} m",
                objs[i].kind
            );
        }
        // Inside: every hull vertex within the inner walls (2 mm for contact softness) and above
        // the floor.
        for (&i, pose) in s.kept.iter().zip(&s.poses_world) {
            for p in objs[i].hull_parts.iter().flatten() {
                assert!(
                    bx.contains_xy(&(pose * p), 0.002),
                    "seed {seed}: {:?} outside at {}",
                    objs[i].kind,
                    pose * p
                );
            }
        }
        // No pair interpenetrating by more than 2 mm, objects and box slabs alike.
        let shapes: Vec<_> = s
            .kept
            .iter()
            .map(|&i| physics_shape(&objs[i].hull_parts).unwrap())
            .collect();
        let poses: Vec<_> = s.poses_world.iter().map(pose_to_glam).collect();
        let mut worst = 0.0f32;
        for a in 0..shapes.len() {
            for b in a + 1..shapes.len() {
                if let Ok(Some(c)) = parry3d::query::contact(
                    &poses[a],
                    shapes[a].as_ref(),
                    &poses[b],
                    shapes[b].as_ref(),
                    0.0,
                ) {
                    if -c.dist > 0.001 {
                        eprintln!(
                            "seed {seed}: {:?} / {:?}: {} m",
                            objs[s.kept[a]].kind, objs[s.kept[b]].kind, -c.dist
                        );
                    }
                    worst = worst.max(-c.dist);
                }
            }
            for (c, h) in bx.slabs() {
                let slab = Cuboid::new(girth::math::to_glam(&h));
                let sp = pose_to_glam(&nalgebra::Isometry3::translation(c.x, c.y, c.z));
                if let Ok(Some(k)) =
                    parry3d::query::contact(&poses[a], shapes[a].as_ref(), &sp, &slab, 0.0)
                {
                    if -k.dist > 0.001 {
                        eprintln!(
                            "seed {seed}: {:?} / box slab at {c}: {} m",
                            objs[s.kept[a]].kind, -k.dist
                        );
                    }
                    worst = worst.max(-k.dist);
                }
            }
        }
        assert!(worst < 0.002, "seed {seed}: {worst} m interpenetration");
    }
}

#[test]
fn every_kind_has_a_physics_shape_and_positive_mass() {
    let mut rng = Pcg64Mcg::seed_from_u64(9);
    for k in ALL_KINDS {
        let o = k.sample(&mut rng);
        assert!(physics_shape(&o.hull_parts).is_some(), "{k:?}");
        assert!(o.mass_kg > 0.0);
        // The centre of mass lies inside the bounds of the mesh.
        let (lo, hi) = o.mesh.bounds();
        let c = o.com_local;
        assert!(
            (lo.coords - Vector3::repeat(1e-9))
                .iter()
                .zip(c.coords.iter())
                .all(|(l, c)| c >= l),
            "{k:?}"
        );
        assert!(
            c.coords.iter().zip(hi.coords.iter()).all(|(c, h)| c <= h),
            "{k:?}"
        );
    }
}

/// The physics parts are faithful to the render mesh: they cover every mesh vertex, add at most
/// 0.5 % to the volume (1.5 % for the banana, whose tube stretches bridge the inside of its
/// bend: 0.4–1.0 % measured), and on a solid of revolution no part reaches more than
/// `MAX_RADIAL_GAP_M` past the profile at any ring (one hull of a whole wine bottle reached
/// 20 mm past its neck). Point-in-hull is decided by support functions (the hull of a point cloud
/// is what the simulator's GJK sees): a point is outside a part when some direction `u` has
/// `u·q` above the part's largest `u·p`.
#[test]
fn physics_parts_are_faithful_to_the_render_mesh() {
    use girth::scene::objects::ObjectKind;
    use girth::scene::parts::{MAX_RADIAL_GAP_M, parts_volume_m3};
    use nalgebra::{Point3, Vector3};
    let support = |pts: &[Point3<f64>], u: &Vector3<f64>| {
        pts.iter()
            .map(|p| u.dot(&p.coords))
            .fold(f64::MIN, f64::max)
    };
    // 4000 directions spread over the sphere (a Fibonacci lattice).
    let dirs: Vec<Vector3<f64>> = (0..4000)
        .map(|i| {
            let z = 1.0 - 2.0 * (f64::from(i) + 0.5) / 4000.0;
            let a = f64::from(i) * std::f64::consts::PI * (3.0 - 5f64.sqrt());
            let r = (1.0 - z * z).sqrt();
            Vector3::new(r * a.cos(), r * a.sin(), z)
        })
        .collect();
    let mut rng = Pcg64Mcg::seed_from_u64(21);
    for k in ALL_KINDS {
        for _ in 0..10 {
            let o = k.sample(&mut rng);
            for v in &o.mesh.vertices {
                let covered = o.hull_parts.iter().any(|part| {
                    part.contains(v)
                        || dirs
                            .iter()
                            .all(|u| u.dot(&v.coords) <= support(part, u) + 1e-9)
                });
                assert!(covered, "{k:?}: mesh vertex {v} outside its parts");
            }
            let excess = parts_volume_m3(&o.hull_parts) / o.mesh.volume() - 1.0;
            let bound = if k == ObjectKind::Banana {
                0.015
            } else {
                0.005
            };
            assert!(
                excess > -1e-5 && excess < bound,
                "{k:?}: parts add {:.3} % volume",
                excess * 100.0
            );
            let Some(p) = &o.profile else { continue };
            for (s, d) in p.s_m.iter().zip(&p.diameter_m) {
                // The ring vertex at angle 0 is (r, 0, s). Every part is symmetric about the xz
                // plane, so a point just past the allowed gap there is separated from each part
                // by a direction in that plane.
                let q = Point3::new(d / 2.0 + MAX_RADIAL_GAP_M + 1e-5, 0.0, *s);
                for part in &o.hull_parts {
                    let out = (0..=3600).any(|i| {
                        let a = (f64::from(i) / 3600.0 - 0.5) * std::f64::consts::PI;
                        let u = Vector3::new(a.cos(), 0.0, a.sin());
                        u.dot(&q.coords) > support(part, &u) + 1e-9
                    });
                    assert!(
                        out,
                        "{k:?}: a part reaches past {q} (profile radius {} at s = {s})",
                        d / 2.0
                    );
                }
            }
        }
    }
}
