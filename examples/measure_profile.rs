//! Runs the measurement of a bundled analytic case many times, for a profiler (README, "Speed"):
//!
//! ```sh
//! cargo build --release --example measure_profile
//! perf record -g target/release/examples/measure_profile datasets/analytic/bottle auto 300
//! ```
//!
//! Arguments: the case's folder (`mask.png`, `depth.png`, `intrinsics.json`), the mode
//! (`auto`, `rod`, `general`), the number of runs. Prints the median of the runs' timings.
use std::path::Path;

use girth::measure::{MeasureOptions, ModeChoice, measure_timed};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let dir = Path::new(a.get(1).map_or("datasets/analytic/bottle", String::as_str));
    let mode = match a.get(2).map_or("auto", String::as_str) {
        "rod" => ModeChoice::Rod,
        "general" => ModeChoice::General,
        _ => ModeChoice::Auto,
    };
    let runs: usize = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(100);
    let mask = girth::io::image::load_mask_png(&dir.join("mask.png")).unwrap();
    let depth = girth::io::image::load_depth_png(&dir.join("depth.png"), 0.001).unwrap();
    let camera = girth::camera::Camera::from_json_file(&dir.join("intrinsics.json")).unwrap();
    let opts = MeasureOptions {
        mode,
        ..MeasureOptions::default()
    };
    let mut t: Vec<[f64; 4]> = (0..runs)
        .map(|_| {
            let (_, m) = measure_timed(&mask, &depth, &camera, &opts).unwrap();
            [m.mask, m.skeleton, m.segments, m.total]
        })
        .collect();
    let med = |k: usize, t: &mut Vec<[f64; 4]>| {
        t.sort_by(|a, b| a[k].total_cmp(&b[k]));
        t[t.len() / 2][k]
    };
    let min = |k: usize, t: &[[f64; 4]]| t.iter().map(|r| r[k]).fold(f64::INFINITY, f64::min);
    println!(
        "{runs} runs, median (min) ms: mask {:.3} ({:.3})  skeleton {:.3} ({:.3})  segments {:.3} ({:.3})  total {:.3} ({:.3})",
        med(0, &mut t),
        min(0, &t),
        med(1, &mut t),
        min(1, &t),
        med(2, &mut t),
        min(2, &t),
        med(3, &mut t),
        min(3, &t)
    );
}
