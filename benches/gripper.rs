//! Reading grippers from URDF: the bundled 2F-85 (linkage, DAE base) and, when `shared/` is
//! there, the whole-arm Panda (OBJ meshes, finger search over the arm); and `shapes_at`, which a
//! collision check calls once per candidate.

use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use girth::gripper::{Gripper, UrdfOptions};

fn bench(c: &mut Criterion) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let robotiq = root.join("grippers/robotiq_2f85.urdf");
    let opts = UrdfOptions::default();
    c.bench_function("from_urdf robotiq_2f85", |b| {
        b.iter(|| Gripper::from_urdf(&robotiq, &opts).unwrap())
    });
    if let Some(shared) = girth::testing::shared_dir() {
        let panda = shared.join("grippers-upstream/panda/urdf/panda.urdf");
        c.bench_function("from_urdf whole-arm panda", |b| {
            b.iter(|| Gripper::from_urdf(&panda, &opts).unwrap())
        });
    }
    let g = Gripper::from_urdf(&robotiq, &opts).unwrap();
    c.bench_function("shapes_at robotiq_2f85", |b| {
        b.iter(|| g.shapes_at(std::hint::black_box(0.0437)))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
