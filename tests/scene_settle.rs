//! Settled objects are at rest, inside the box, and do not interpenetrate (checked here with
//! parry on the physics shapes, independently of the simulator's own report).

use girth::container::BoxSpec;
use girth::math::pose_to_glam;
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
        let s = settle(&objs, &bx, &params, &mut rng);
        assert!(
            s.at_rest,
            "seed {seed}: did not come to rest in {} s",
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
            .map(|&i| physics_shape(&objs[i]).unwrap())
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
        assert!(physics_shape(&o).is_some(), "{k:?}");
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
