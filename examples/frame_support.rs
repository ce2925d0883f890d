//! The frame's support plane (`plane::frame_support`) of every frame of generated scenes, for
//! comparing two builds and for a profiler (README, "Speed"):
//!
//! ```sh
//! cargo build --release --example frame_support
//! target/release/examples/frame_support planes DIR > planes.txt
//! target/release/examples/frame_support measure DIR > measure.txt
//! valgrind --tool=callgrind --toggle-collect='*frame_support*' target/release/examples/frame_support time 1 DIR
//! ```
//!
//! `planes`: each frame's plane, inlier share, RMS and sample count in Rust's round-trip form
//! (`diff` two builds' outputs: the same bits or not). `measure`: the JSON of every labelled
//! object measured with the default options (the frame's gravity). `time RUNS`: the plane of
//! every frame RUNS times over (each call a new frame, so the memo never answers).
use std::path::Path;

use girth::io::clubs::{CalibrationSource, list_scenes, load_frame};
use girth::measure::{MeasureOptions, measure};
use girth::plane::{FrameSupportOptions, frame_support};

/// Every frame of the sensors of the scenes under `root` (`girth scene generate`'s folder).
fn frames(root: &Path) -> Vec<girth::io::clubs::Frame> {
    let mut out = Vec::new();
    for scene in list_scenes(root).unwrap() {
        for sensor in &scene.sensors {
            for ts in &sensor.timestamps {
                out.push(load_frame(&sensor.dir, ts, &CalibrationSource::Presets).unwrap());
            }
        }
    }
    out
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let opts = FrameSupportOptions::default();
    match a[1].as_str() {
        "planes" => {
            for d in &a[2..] {
                for f in frames(Path::new(d)) {
                    match frame_support(&f.depth, &f.camera, &opts) {
                        Ok(s) => println!(
                            "{d} {} n {:?} p {:?} d {:?} frac {:?} rms {:?} samples {}",
                            f.timestamp,
                            s.plane.normal.into_inner().as_slice(),
                            s.plane.point.coords.as_slice(),
                            s.plane.normal.dot(&s.plane.point.coords),
                            s.inlier_fraction,
                            s.rms_m,
                            s.samples
                        ),
                        Err(e) => println!("{d} {} miss {e:?}", f.timestamp),
                    }
                }
            }
        }
        "measure" => {
            for d in &a[2..] {
                for f in frames(Path::new(d)) {
                    for l in f.labels.iter().flatten() {
                        let r = measure(&l.mask, &f.depth, &f.camera, &MeasureOptions::default());
                        match r {
                            Ok(p) => println!(
                                "{d} {} {} {}",
                                f.timestamp,
                                l.name,
                                serde_json::to_string(&p).unwrap()
                            ),
                            Err(e) => println!("{d} {} {} err {e}", f.timestamp, l.name),
                        }
                    }
                }
            }
        }
        "time" => {
            let runs: usize = a[2].parse().unwrap();
            let fs: Vec<_> = a[3..].iter().flat_map(|d| frames(Path::new(d))).collect();
            let t0 = std::time::Instant::now();
            let mut n = 0;
            for _ in 0..runs {
                for f in &fs {
                    std::hint::black_box(frame_support(&f.depth, &f.camera, &opts).ok());
                    n += 1;
                }
            }
            println!(
                "{n} calls, {:.3} ms each",
                t0.elapsed().as_secs_f64() * 1e3 / n as f64
            );
        }
        _ => panic!("planes | measure | time"),
    }
}
