//! `scene::settle::resettle`, the settle `girth clear` runs after each grasp: real physics from
//! the poses the objects are at. Checked against what must hold: a pile at rest stays put, and an
//! object whose supports are taken away falls to the floor.

use girth::container::BoxSpec;
use girth::scene::SceneSpec;
use girth::scene::generate::setup_scene;
use girth::scene::objects::ObjectModel;
use girth::scene::settle::{SettleParams, resettle};
use nalgebra::{Isometry3, Point3};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

/// The lowest physics-part vertex of `o` at `pose`, world `z`.
fn lowest_z(o: &ObjectModel, pose: &Isometry3<f64>) -> f64 {
    o.hull_parts
        .iter()
        .flatten()
        .map(|p| (pose * p).z)
        .fold(f64::INFINITY, f64::min)
}

fn moved_m(o: &ObjectModel, a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
    o.hull_parts
        .iter()
        .flatten()
        .map(|p: &Point3<f64>| (a * p - b * p).norm())
        .fold(0.0, f64::max)
}

#[test]
fn a_pile_at_rest_stays_where_it_is() {
    let spec = SceneSpec::default();
    let mut rng = Pcg64Mcg::seed_from_u64(5101);
    let setup = setup_scene(&spec, 8, &mut rng).unwrap();
    let present: Vec<(usize, Isometry3<f64>)> = setup
        .settled
        .kept
        .iter()
        .copied()
        .zip(setup.settled.poses_world.iter().copied())
        .collect();
    let s = resettle(&setup.objects, &present, &spec.box_spec, &spec.settle);
    assert!(s.at_rest);
    assert_eq!(s.kept, setup.settled.kept, "an object left the box");
    // The pile was checked at rest (≤ 1.25 mm of drift in 0.25 s); settling again runs at least
    // 0.55 s more (0.3 s to rest and the 0.25 s watch): 5 mm is 2.2 times the creep that rate
    // allows over that time, and a fraction of any object's size (a fall moves it centimetres).
    for ((&i, a), b) in s
        .kept
        .iter()
        .zip(&setup.settled.poses_world)
        .zip(&s.poses_world)
    {
        let d = moved_m(&setup.objects[i], a, b);
        assert!(
            d < 0.005,
            "{:?} moved {:.1} mm",
            setup.objects[i].kind,
            d * 1e3
        );
    }
}

#[test]
fn an_object_whose_supports_are_removed_falls_to_the_floor() {
    let spec = SceneSpec::default();
    let bx = BoxSpec::default();
    let floor = bx.wall_m;
    // The first pile (seeds from 5200) with an object resting 1 cm or more above the floor: on
    // other objects.
    let (setup, k) = (5200u64..5220)
        .find_map(|seed| {
            let mut rng = Pcg64Mcg::seed_from_u64(seed);
            let setup = setup_scene(&spec, 10, &mut rng).ok()?;
            let k = (0..setup.settled.kept.len()).find(|&k| {
                let i = setup.settled.kept[k];
                lowest_z(&setup.objects[i], &setup.settled.poses_world[k]) > floor + 0.01
            })?;
            Some((setup, k))
        })
        .expect("a pile with an object on others among 20 seeds");
    let i = setup.settled.kept[k];
    let before = lowest_z(&setup.objects[i], &setup.settled.poses_world[k]);
    // Only that object stays: everything under it is gone.
    let s = resettle(
        &setup.objects,
        &[(i, setup.settled.poses_world[k])],
        &bx,
        &SettleParams::default(),
    );
    assert_eq!(s.kept, vec![i]);
    assert!(s.at_rest);
    let after = lowest_z(&setup.objects[i], &s.poses_world[0]);
    // On the floor: its lowest point at the floor within the contact softness the generator
    // allows (`inside_tol_m`, 2 mm), from at least 1 cm above it.
    assert!(
        (after - floor).abs() <= SettleParams::default().inside_tol_m,
        "{:?}: lowest point {:.1} mm above the floor (was {:.1} mm)",
        setup.objects[i].kind,
        (after - floor) * 1e3,
        (before - floor) * 1e3
    );
}
