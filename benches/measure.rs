//! Mask → profile for the 1280×720 cylinder case (30 mm × 200 mm at 0.6 m, 30° in the image),
//! one thread, exact depth with the D415 noise model applied.
//!
//! `cargo bench --bench measure`

use criterion::{Criterion, criterion_group, criterion_main};
use girth::measure::{MeasureOptions, measure};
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
}

criterion_group!(benches, bench);
criterion_main!(benches);
