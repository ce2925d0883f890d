//! One 1280×720 D415 frame of a box with 12 objects: settling (rapier), rendering (parry ray
//! casting: RGB, exact depth, instances, stereo shadows, noise, labels, truth) and the checks
//! against the truth measured apart.
//!
//! `cargo bench --bench scene`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use girth::scene::check::{check_labels, check_physics};
use girth::scene::generate::{
    SceneSpec, object_label, random_camera_pose, registered_camera, render_frame, setup_scene,
};
use girth::scene::render::{RayGrid, render};
use girth::scene::settle::settle;
use girth::scene::stereo::stereo_shadow;
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

fn bench(c: &mut Criterion) {
    let spec = SceneSpec {
        raw_depth: false,
        ..SceneSpec::default()
    };
    let cam = registered_camera(spec.sensor).unwrap();
    let rays = RayGrid::new(&cam).unwrap();
    let mut rng = Pcg64Mcg::seed_from_u64(12);
    let setup = setup_scene(&spec, 12, &mut rng).unwrap();
    let pose = random_camera_pose(&mut rng, &spec.box_spec);
    println!(
        "scene: {} of 12 objects in the box",
        setup.settled.kept.len()
    );

    let mut g = c.benchmark_group("scene");
    g.sample_size(10);
    g.bench_function("frame_1280x720_12_objects", |b| {
        b.iter(|| {
            black_box(render_frame(
                &setup,
                &spec,
                &cam,
                &rays,
                None,
                &pose,
                "1500000000",
                1,
            ))
        })
    });
    g.bench_function("raycast_only_1280x720", |b| {
        b.iter(|| black_box(render(&setup.geometry, &rays, &pose)))
    });
    let r = render(&setup.geometry, &rays, &pose);
    g.bench_function("stereo_shadow_1280x720", |b| {
        b.iter(|| black_box(stereo_shadow(&setup.geometry, &r, &pose, 0.055)))
    });
    g.bench_function("settle_12_objects", |b| {
        b.iter(|| {
            let mut rng = Pcg64Mcg::seed_from_u64(12);
            let objs = girth::scene::objects::sample_objects(&mut rng, 12);
            black_box(settle(&objs, &spec.box_spec, &spec.settle, &mut rng))
        })
    });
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
    g.bench_function("check_physics_inside_rest_penetration", |b| {
        b.iter(|| {
            black_box(
                check_physics(
                    &kept,
                    &labels,
                    &setup.settled.poses_world,
                    &spec.box_spec,
                    &spec.settle,
                )
                .unwrap(),
            )
        })
    });
    let fo = render_frame(&setup, &spec, &cam, &rays, None, &pose, "1500000000", 1);
    g.bench_function("check_labels_1280x720", |b| {
        b.iter(|| black_box(check_labels(&fo.truth, &fo.instances, &fo.labels).unwrap()))
    });
    g.bench_function("rays_1280x720_undistort", |b| {
        b.iter(|| black_box(RayGrid::new(&cam).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
