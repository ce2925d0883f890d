//! Profile → scored and collision-checked top 7 for one object in a 1280×720 frame.
//!
//! `grasp_sample/<box>/<label>`: `pipeline::grasp` (measure, candidates, scores, collision
//! checks) on each of the 22 objects of the bundled Clubs-style sample with the Franka hand, the
//! frame already loaded: the "per object on the bundled sample" figure is the median
//! over these.
//!
//! The scene: the analytic 30 mm × 120 mm cylinder lying on a table 0.70 m below the camera, an
//! 80 mm box beside it; the profile of 25 segments from the known geometry. Timed: building the
//! scene mesh (its BVH), candidates, scores and the collision checks with turned approaches.

#[path = "../tests/grasp_common/mod.rs"]
mod grasp_common;

use criterion::{Criterion, criterion_group, criterion_main};
use girth::grasp::plan::{PlanInput, PlanOptions, plan};
use grasp_common::*;

fn bench(c: &mut Criterion) {
    let cam = camera();
    let obj = cylinder();
    let b = Cuboid {
        min: [-0.02, 0.038, TABLE_Z - 0.08],
        max: [0.10, 0.09, TABLE_Z],
    };
    let (depth, mask) = render(&cam, &obj, &[b]);
    let prof = profile(&cam, &obj, 25);
    let g = franka_like();
    let opts = PlanOptions::default();
    c.bench_function("grasp_plan_cylinder_box_1280x720", |bch| {
        bch.iter(|| {
            plan(
                &PlanInput {
                    profile: &prof,
                    depth: &depth,
                    camera: &cam,
                    gripper: &g,
                    target: Some(&mask),
                    container: &[],
                },
                &opts,
            )
            .unwrap()
        })
    });
    // A dense profile (one segment per 1.2 mm, as a stride-2 skeleton gives at this depth).
    let dense = profile(&cam, &obj, 100);
    c.bench_function("grasp_plan_cylinder_box_100_segments", |bch| {
        bch.iter(|| {
            plan(
                &PlanInput {
                    profile: &dense,
                    depth: &depth,
                    camera: &cam,
                    gripper: &g,
                    target: Some(&mask),
                    container: &[],
                },
                &opts,
            )
            .unwrap()
        })
    });
    let (depth0, mask0) = render(&cam, &obj, &[]);
    c.bench_function("grasp_plan_cylinder_free_1280x720", |bch| {
        bch.iter(|| {
            plan(
                &PlanInput {
                    profile: &prof,
                    depth: &depth0,
                    camera: &cam,
                    gripper: &g,
                    target: Some(&mask0),
                    container: &[],
                },
                &opts,
            )
            .unwrap()
        })
    });
}

fn sample(c: &mut Criterion) {
    use girth::gripper::{Gripper, UrdfOptions};
    use girth::io::clubs::{CalibrationSource, load_frame};
    use girth::pipeline::{FrameInput, GraspOptions, Target, grasp};
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let hand = Gripper::from_urdf(
        &root.join("grippers/franka_hand.urdf"),
        &UrdfOptions::default(),
    )
    .unwrap();
    let opts = GraspOptions::default();
    let mut group = c.benchmark_group("grasp_sample");
    group.sample_size(10);
    for b in 1..=3 {
        let dir = root.join(format!(
            "datasets/clubs-style/sample/box_scenes/box_{b}/realsense_d415"
        ));
        let ts = std::fs::read_dir(dir.join("rgb_images"))
            .unwrap()
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy()[..10].to_string())
            .next()
            .unwrap();
        let frame =
            FrameInput::from_clubs(load_frame(&dir, &ts, &CalibrationSource::Presets).unwrap());
        let mut names: Vec<String> = Vec::new();
        for l in &frame.labels {
            if !names.contains(&l.name) {
                names.push(l.name.clone());
            }
        }
        for name in names {
            let target = Target::Label(name.clone());
            group.bench_function(format!("box_{b}/{name}"), |bch| {
                bch.iter(|| grasp(&frame, &target, &hand, &opts).unwrap())
            });
        }
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench, sample
}
criterion_main!(benches);
