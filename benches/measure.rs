//! Mask → profile for the two analytic cases of issue 15, one thread:
//!
//! - `measure_cylinder_1280x720`: the 30 mm × 200 mm cylinder at 0.6 m, 30° in the image,
//!   exact depth with the D415 noise model applied, `--mode auto` (the default: the sphere and
//!   box tests run too);
//! - `measure_bottle_general_1280x720`: the bundled analytic wine bottle
//!   (`datasets/analytic/bottle`, D415 noise at 1 mm units), `--mode general`.
//!
//! `cargo bench --bench measure`

use criterion::{Criterion, criterion_group, criterion_main};
use girth::measure::{MeasureOptions, ModeChoice, measure};
use girth::scene::noise::DepthNoise;
use girth::testing::analytic::cylinder_case;

fn bench(c: &mut Criterion) {
    let case = cylinder_case(30.0);
    let r = case.render();
    let depth = DepthNoise::d415().apply(&r.depth, 1);
    let opts = MeasureOptions::default();
    c.bench_function("measure_cylinder_1280x720", |b| {
        b.iter(|| measure(std::hint::black_box(&r.mask), &depth, &case.camera, &opts).unwrap())
    });
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/analytic/bottle");
    let mask = girth::io::image::load_mask_png(&dir.join("mask.png")).unwrap();
    let depth = girth::io::image::load_depth_png(&dir.join("depth.png"), 0.001).unwrap();
    let camera = girth::camera::Camera::from_json_file(&dir.join("intrinsics.json")).unwrap();
    let general = MeasureOptions {
        mode: ModeChoice::General,
        ..MeasureOptions::default()
    };
    c.bench_function("measure_bottle_general_1280x720", |b| {
        b.iter(|| measure(std::hint::black_box(&mask), &depth, &camera, &general).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
