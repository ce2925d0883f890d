//! Runs the measurement of a bundled analytic case many times, for a profiler (README, "Speed"):
//!
//! ```sh
//! cargo build --release --example measure_profile
//! perf record -g target/release/examples/measure_profile datasets/analytic/bottle auto 300
//! ```
//!
//! Arguments: the case's folder (`mask.png`, `depth.png`, `intrinsics.json`), the mode
//! (`auto`, `rod`, `general`), the number of runs; or `frame SENSOR_DIR TIMESTAMP ID MODE RUNS`
//! for instance `ID` of a generated frame (`…/box_6/realsense_d415 1516009187 3 auto 5`). Prints the median of the runs' timings and
//! the thread's CPU time per run (from `/proc/thread-self/schedstat`: steadier than the wall
//! clock on a shared machine).
//!
//! `measure_profile digest DIR...` prints, for each folder, everything the measurement computed
//! in every mode (the cleaned mask, its polygon, the rod and general skeletons, the profile) in
//! Rust's round-trip `Debug` form, so that two builds can be compared bit for bit with `diff`.
//! A folder may also be a generated scene's sensor folder (`…/box_1/realsense_d415`): then every
//! frame's labels and instance masks are digested.
use std::path::Path;

use girth::measure::{MeasureOptions, ModeChoice, mask, measure_timed, skeleton};

/// The calling thread's CPU time so far, ns (`None` where the kernel does not say).
fn thread_cpu_ns() -> Option<u64> {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// FNV-1a of a byte slice (a digest of a mask crop).
fn fnv(b: &[u8]) -> u64 {
    b.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &v| {
        (h ^ u64::from(v)).wrapping_mul(0x100_0000_01b3)
    })
}

fn digest_one(
    name: &str,
    m: &girth::io::Mask,
    depth: &girth::io::DepthMap,
    cam: &girth::camera::Camera,
) {
    match mask::clean(m, 64) {
        Ok(c) => {
            println!(
                "{name} clean x0 {} y0 {} {}x{} area {} crop {:016x} inscribed {:?}\n{name} polygon {:?}",
                c.x0,
                c.y0,
                c.crop.width(),
                c.crop.height(),
                c.area_px,
                fnv(c.crop.as_raw()),
                c.inscribed_diameter_px,
                c.polygon
            );
            println!("{name} rod {:?}", skeleton::rod(&c, 25));
            println!("{name} general {:?}", skeleton::general(&c));
            println!("{name} auto {:?}", skeleton::auto_mode(&c));
        }
        Err(e) => println!("{name} clean {e}"),
    }
    for mode in [ModeChoice::Auto, ModeChoice::Rod, ModeChoice::General] {
        let opts = MeasureOptions {
            mode,
            ..MeasureOptions::default()
        };
        println!(
            "{name} {mode:?} {:?}",
            measure_timed(m, depth, cam, &opts).map(|r| r.0)
        );
    }
}

fn digest(dir: &Path) {
    if dir.join("mask.png").exists() {
        let m = girth::io::image::load_mask_png(&dir.join("mask.png")).unwrap();
        let depth = girth::io::image::load_depth_png(&dir.join("depth.png"), 0.001).unwrap();
        let cam = girth::camera::Camera::from_json_file(&dir.join("intrinsics.json")).unwrap();
        digest_one(&dir.display().to_string(), &m, &depth, &cam);
        return;
    }
    use girth::io::clubs::{CalibrationSource, instance_mask, load_frame, load_instances};
    let mut ts: Vec<String> = std::fs::read_dir(dir.join("rgb_images"))
        .unwrap()
        .filter_map(|e| {
            let n = e.ok()?.file_name().into_string().ok()?;
            n.strip_suffix("_rgb.png").map(str::to_string)
        })
        .collect();
    ts.sort();
    for t in ts {
        let f = load_frame(dir, &t, &CalibrationSource::Presets).unwrap();
        for l in f.labels.iter().flatten() {
            let name = format!("{}/{t}/label/{}", dir.display(), l.name);
            digest_one(&name, &l.mask, &f.depth, &f.camera);
        }
        let (w, h) = f.depth.dimensions();
        if let Ok(inst) = load_instances(&f.paths.instances, w, h) {
            let mut ids: Vec<u16> = inst.pixels().map(|p| p.0[0]).filter(|&v| v != 0).collect();
            ids.sort_unstable();
            ids.dedup();
            for id in ids {
                let name = format!("{}/{t}/instance/{id}", dir.display());
                digest_one(&name, &instance_mask(&inst, id), &f.depth, &f.camera);
            }
        }
    }
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.get(1).map(String::as_str) == Some("digest") {
        for d in a[2..].iter().map(Path::new).filter(|d| d.is_dir()) {
            digest(d);
        }
        return;
    }
    // `frame SENSOR_DIR TIMESTAMP ID MODE RUNS`: one object (instance `ID`) of a generated frame.
    let (a, frame) = if a.get(1).map(String::as_str) == Some("frame") {
        use girth::io::clubs::{CalibrationSource, instance_mask, load_frame, load_instances};
        let f = load_frame(Path::new(&a[2]), &a[3], &CalibrationSource::Presets).unwrap();
        let (w, h) = f.depth.dimensions();
        let inst = load_instances(&f.paths.instances, w, h).unwrap();
        let m = instance_mask(&inst, a[4].parse().unwrap());
        let rest = [&a[..1], &a[4..]].concat();
        (rest, Some((m, f.depth, f.camera)))
    } else {
        (a, None)
    };
    let dir = Path::new(a.get(1).map_or("datasets/analytic/bottle", String::as_str));
    let mode = match a.get(2).map_or("auto", String::as_str) {
        "rod" => ModeChoice::Rod,
        "general" => ModeChoice::General,
        _ => ModeChoice::Auto,
    };
    let runs: usize = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(100);
    let (mask, depth, camera) = frame.unwrap_or_else(|| {
        (
            girth::io::image::load_mask_png(&dir.join("mask.png")).unwrap(),
            girth::io::image::load_depth_png(&dir.join("depth.png"), 0.001).unwrap(),
            girth::camera::Camera::from_json_file(&dir.join("intrinsics.json")).unwrap(),
        )
    });
    let opts = MeasureOptions {
        mode,
        ..MeasureOptions::default()
    };
    let cpu0 = thread_cpu_ns();
    let mut t: Vec<[f64; 4]> = (0..runs)
        .map(|_| {
            let (_, m) = measure_timed(&mask, &depth, &camera, &opts).unwrap();
            [m.mask, m.skeleton, m.segments, m.total]
        })
        .collect();
    let cpu = cpu0
        .zip(thread_cpu_ns())
        .map(|(a, b)| (b - a) as f64 * 1e-6 / runs.max(1) as f64);
    let med = |k: usize, t: &mut Vec<[f64; 4]>| {
        t.sort_by(|a, b| a[k].total_cmp(&b[k]));
        t[t.len() / 2][k]
    };
    let min = |k: usize, t: &[[f64; 4]]| t.iter().map(|r| r[k]).fold(f64::INFINITY, f64::min);
    println!(
        "{runs} runs, median (min) ms: mask {:.3} ({:.3})  skeleton {:.3} ({:.3})  segments {:.3} ({:.3})  total {:.3} ({:.3})  cpu per run {}",
        med(0, &mut t),
        min(0, &t),
        med(1, &mut t),
        min(1, &t),
        med(2, &mut t),
        min(2, &t),
        med(3, &mut t),
        min(3, &t),
        cpu.map_or("n/a".into(), |c| format!("{c:.3}"))
    );
}
