//! `girth eval` on a 5-scene generated set (issue 15's eval bench): the planners only (no
//! `--validate`), the labels segmenter, the Franka Hand, one worker and every core. The set is
//! generated inside the bench, from the fixed seed 5100 (fit seeds), into a temporary folder.
//!
//! `cargo bench --bench eval`

use criterion::{Criterion, criterion_group, criterion_main};
use girth::eval::{EvalOptions, evaluate};
use girth::gripper::{Gripper, UrdfOptions};
use girth::scene::generate::{SceneSpec, generate};

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    generate(dir.path(), 5, 5100, &SceneSpec::default()).unwrap();
    let urdf = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("grippers/franka_hand.urdf");
    let gripper = Gripper::from_urdf(&urdf, &UrdfOptions::default()).unwrap();
    let urdf_s = urdf.display().to_string();
    let run = |jobs: usize| {
        let opts = EvalOptions {
            jobs: Some(jobs),
            ..EvalOptions::default()
        };
        evaluate(dir.path(), &gripper, &urdf_s, &opts, &|_| {}).unwrap()
    };
    let r = run(1);
    println!(
        "eval: {} frames, {} objects",
        r.summary.frames,
        r.objects.len()
    );
    let mut g = c.benchmark_group("eval");
    g.sample_size(10);
    for jobs in [1, 2] {
        g.bench_function(format!("eval_5_scenes_jobs_{jobs}"), |b| {
            b.iter(|| std::hint::black_box(run(jobs)))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
