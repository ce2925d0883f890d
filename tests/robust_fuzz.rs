//! The standing robustness suite: property tests that drive the measuring core, the segmenter,
//! the end-to-end planner (measure → candidates → score → collide), the URDF reader and the
//! CLUBS label reader with random and adversarial inputs (masks of every shape; depth with holes,
//! spikes and extreme values; cameras inside and far outside the plausible range; mutated URDFs
//! and label files). Each case must return, within a time bound, either an `Err` with a message
//! or an `Ok` whose numbers are finite and physically plausible. A panic fails the case.
//!
//! `ROBUST_CASES` (default below) sets the cases per property; `scripts/fuzz.sh N` runs N.

use std::path::Path;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use girth::camera::{Camera, Distortion};
use girth::gripper::{Gripper, UrdfOptions};
use girth::io::clubs::{load_label_file, rasterize};
use girth::io::{DepthMap, Mask};
use girth::measure::{MeasureOptions, measure};
use girth::pipeline::{FrameInput, GraspOptions, Target, grasp};
use girth::segment::{Prompts, RegionSegmenter, RgbdFrame, Segmenter};
use image::{GrayImage, Luma, RgbImage};
use proptest::prelude::*;

/// Cases per property: `ROBUST_CASES`, else `default`.
fn cases(default: u32) -> u32 {
    std::env::var("ROBUST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

fn config(default: u32) -> ProptestConfig {
    ProptestConfig {
        cases: cases(default),
        // Failures are shrunk and saved under proptest-regressions/ (kept in git).
        max_shrink_iters: 200,
        ..ProptestConfig::default()
    }
}

/// The slowest a small-frame case may be, seconds: the cases here take milliseconds; this bound
/// is for a hang or a pathological cost, with room for a loaded 2-core machine.
const SMALL_LIMIT: Duration = Duration::from_secs(3);

/// With `ROBUST_LOG` set, one line per case on stderr (`robust <property> ok|err <message>`),
/// for `scripts/fuzz.sh` to count outcomes.
/// A full frame's planner CPU time must stay under the robustness issue's 1 s.
const FULL_FRAME_CPU_LIMIT: Duration = Duration::from_secs(1);

/// Wall-clock bound for a full frame: a hang, not a slow machine (the CPU bound above is the
/// real one; under a load of 10 on 2 cores a 1 s job takes about 5 s of wall).
const FULL_FRAME_WALL_LIMIT: Duration = Duration::from_secs(30);

/// This thread's CPU time so far (Linux's `/proc/thread-self/schedstat`, first field, ns);
/// `None` where it cannot be read.
fn thread_cpu() -> Option<Duration> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    Some(Duration::from_nanos(
        s.split_whitespace().next()?.parse().ok()?,
    ))
}

fn log<T, E: std::fmt::Display>(property: &str, r: &Result<T, E>, took: Duration) {
    if std::env::var_os("ROBUST_LOG").is_some() {
        match r {
            Ok(_) => eprintln!("robust {property} ok {:.4}", took.as_secs_f64()),
            Err(e) => {
                let m = e.to_string();
                eprintln!(
                    "robust {property} err {:.4} {}",
                    took.as_secs_f64(),
                    m.chars().take(90).collect::<String>()
                );
            }
        }
    }
}

/// A tiny deterministic generator, so one `u64` from proptest describes a whole frame.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n.max(1)
    }
}

/// Values no sensor reports as a depth, and a few at the range's edges.
const ODD_DEPTHS: [f32; 12] = [
    f32::MAX,
    f32::MIN_POSITIVE,
    f32::NAN,
    f32::INFINITY,
    -1.0,
    65.535,
    1e-30,
    0.0999,
    10.0001,
    9.99,
    0.1,
    f32::EPSILON,
];

/// A frame: a background plane and a near blob (the object), the mask of one of several
/// shapes, and depth corrupted by holes and odd values.
fn frame(w: u32, h: u32, seed: u64) -> (Mask, DepthMap) {
    let mut r = Rng(seed | 1);
    let z_bg = 0.3 + 1.7 * r.unit();
    let z_obj = z_bg - 0.02 - 0.25 * r.unit() * z_bg;
    let (cx, cy) = (r.unit() * f64::from(w), r.unit() * f64::from(h));
    let (ax, ay) = (
        1.0 + r.unit() * f64::from(w) / 2.0,
        1.0 + r.unit() * f64::from(h) / 2.0,
    );
    let turn = r.unit() * std::f64::consts::PI;
    let blob = |x: u32, y: u32| {
        let (dx, dy) = (f64::from(x) - cx, f64::from(y) - cy);
        let (u, v) = (
            dx * turn.cos() + dy * turn.sin(),
            -dx * turn.sin() + dy * turn.cos(),
        );
        (u / ax).powi(2) + (v / ay).powi(2) <= 1.0
    };
    let shape = r.below(7);
    let mask_seed = r.next();
    let mask = GrayImage::from_fn(w, h, |x, y| {
        let inside = match shape {
            0..=2 => blob(x, y),
            3 => (x / 3 + y / 3) % 2 == 0, // checkerboard
            4 => Rng(mask_seed ^ u64::from(x * 7919 + y * 104_729)).below(3) == 0, // noise
            5 => false,                    // empty
            _ => true,                     // full
        };
        Luma([if inside { 255 } else { 0 }])
    });
    let p_hole = r.unit() * 0.6;
    let p_odd = if r.below(3) == 0 { r.unit() * 0.5 } else { 0.0 };
    let mut data = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let z = if blob(x, y) { z_obj } else { z_bg } as f32;
            let u = r.unit();
            data.push(if u < p_hole {
                0.0
            } else if u < p_hole + p_odd {
                ODD_DEPTHS[r.below(ODD_DEPTHS.len() as u64) as usize]
            } else {
                z
            });
        }
    }
    (mask, DepthMap::from_metres(w, h, data))
}

/// A camera for a `w × h` frame: mostly plausible, sometimes any of the values that broke
/// things (fields set directly, past `Camera::pinhole`'s checks).
fn camera(w: u32, h: u32, seed: u64) -> Camera {
    let mut r = Rng(seed | 1);
    let side = f64::from(w.max(h));
    let f = side * (0.5 + 2.5 * r.unit());
    let mut c = Camera {
        fx: f,
        fy: f * (0.98 + 0.04 * r.unit()),
        cx: f64::from(w) * (0.4 + 0.2 * r.unit()) - 0.5,
        cy: f64::from(h) * (0.4 + 0.2 * r.unit()) - 0.5,
        width: Some(w),
        height: Some(h),
        dist: Distortion::default(),
    };
    if r.below(4) == 0 {
        const ODD: [f64; 10] = [
            0.5,
            5e5,
            1e300,
            1e-300,
            0.0,
            -900.0,
            f64::NAN,
            f64::INFINITY,
            1e6,
            3.0,
        ];
        match r.below(6) {
            0 => c.fx = ODD[r.below(10) as usize],
            1 => c.fy = ODD[r.below(10) as usize],
            2 => c.cx = ODD[r.below(10) as usize] * 1e3,
            3 => c.cy = -ODD[r.below(10) as usize],
            4 => {
                c.fx = 0.5;
                c.fy = 5e5;
            }
            _ => {
                c.dist = Distortion {
                    k1: -0.5 + r.unit(),
                    k2: r.unit() - 0.5,
                    p1: 0.01 * (r.unit() - 0.5),
                    p2: 0.01 * (r.unit() - 0.5),
                    k3: r.unit() - 0.5,
                }
            }
        }
    }
    c
}

fn franka() -> &'static Gripper {
    static G: OnceLock<Gripper> = OnceLock::new();
    G.get_or_init(|| {
        Gripper::from_urdf(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("grippers/franka_hand.urdf"),
            &UrdfOptions::default(),
        )
        .unwrap()
    })
}

/// Every number in a JSON value is finite: serde_json writes NaN and infinities as `null`.
fn no_nulls(v: &serde_json::Value, at: &str) -> Result<(), String> {
    match v {
        serde_json::Value::Null => Err(format!("{at} is null (NaN or infinite)")),
        serde_json::Value::Array(a) => a
            .iter()
            .enumerate()
            .try_for_each(|(i, x)| no_nulls(x, &format!("{at}[{i}]"))),
        serde_json::Value::Object(o) => o
            .iter()
            .try_for_each(|(k, x)| no_nulls(x, &format!("{at}.{k}"))),
        _ => Ok(()),
    }
}

proptest! {
    #![proptest_config(config(300))]

    /// The measuring core on random masks, corrupted depth and random cameras.
    #[test]
    fn robust_fuzz_measure(w in 8u32..160, h in 8u32..120, seed in any::<u64>(), cseed in any::<u64>()) {
        let (mask, depth) = frame(w, h, seed);
        let cam = camera(w, h, cseed);
        let t = Instant::now();
        let r = measure(&mask, &depth, &cam, &MeasureOptions::default());
        log("measure", &r, t.elapsed());
        prop_assert!(t.elapsed() < SMALL_LIMIT, "took {:?}", t.elapsed());
        match r {
            Ok(p) => {
                let far = f64::from(depth.range().max_m);
                prop_assert!(p.length_m.is_finite() && p.length_m >= 0.0, "length {}", p.length_m);
                prop_assert!(p.volume_m3.is_finite() && p.volume_m3 >= 0.0, "volume {}", p.volume_m3);
                for d in &p.diameters_m {
                    prop_assert!(d.is_finite() && *d > 0.0, "diameter {d}");
                }
                prop_assert!(p.centroid_m.iter().all(|c| c.is_finite()));
                // The section centres lie behind the seen surface (depth at most `far`) by
                // their radius, and the centre of mass between them along the axis: no deeper
                // than `far` + the largest radius + half the length (a 20 m wide section seen
                // whole at 10 m by a wide random camera has its centre at 20 m).
                let deepest = far + 0.5 * (p.diameters_m.iter().cloned().fold(0.0, f64::max) + p.length_m);
                prop_assert!(p.centroid_m[2] > 0.0 && p.centroid_m[2] <= deepest + 1e-6, "centroid {:?}, deepest {deepest}", p.centroid_m);
                prop_assert!(cam.check_plausible(w, h).is_ok(), "measured with an implausible camera");
            }
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }

    /// The region segmenter on random prompts (inside, at the edge and outside the image).
    #[test]
    fn robust_fuzz_segment(w in 8u32..160, h in 8u32..120, seed in any::<u64>(),
                           pts in proptest::collection::vec((-0.1f64..1.1, -0.1f64..1.1), 0..4),
                           neg in proptest::collection::vec((-0.1f64..1.1, -0.1f64..1.1), 0..3),
                           bbox in proptest::option::of((-0.2f64..1.0, -0.2f64..1.0, 0.0f64..1.2, 0.0f64..1.2))) {
        // Prompts as fractions of the image, most inside it, some off its edges.
        let (fw, fh) = (f64::from(w), f64::from(h));
        let pts: Vec<(f64, f64)> = pts.iter().map(|p| (p.0 * fw, p.1 * fh)).collect();
        let neg: Vec<(f64, f64)> = neg.iter().map(|p| (p.0 * fw, p.1 * fh)).collect();
        let bbox = bbox.map(|b| (b.0 * fw, b.1 * fh, b.2 * fw, b.3 * fh));
        let (_, depth) = frame(w, h, seed);
        let cam = camera(w, h, seed.rotate_left(17));
        let rgb = RgbImage::from_fn(w, h, |x, y| image::Rgb([(x * 7) as u8, (y * 5) as u8, ((x ^ y) * 3) as u8]));
        let frame = RgbdFrame { rgb: Some(&rgb), depth: &depth, camera: &cam };
        let prompts = Prompts {
            positive: pts.iter().map(|p| [p.0, p.1]).collect(),
            negative: neg.iter().map(|p| [p.0, p.1]).collect(),
            bbox: bbox.map(|b| [b.0, b.1, b.2, b.3]),
        };
        let t = Instant::now();
        let r = RegionSegmenter::default().segment(&frame, &prompts);
        log("segment", &r, t.elapsed());
        prop_assert!(t.elapsed() < SMALL_LIMIT, "took {:?}", t.elapsed());
        match r {
            Ok(s) => {
                prop_assert_eq!(s.mask.dimensions(), (w, h));
                prop_assert!(prompts.check(w, h).is_ok(), "segmented from prompts that fail their check");
            }
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }
}

proptest! {
    #![proptest_config(config(120))]

    /// The end-to-end planner (measure, candidates, score, scene mesh, collision) with the
    /// Franka hand, on the same random frames: the path of the parry panics (gjk.rs:820,
    /// epa3.rs:100) from depths near f32::MAX or f32::MIN_POSITIVE.
    #[test]
    fn robust_fuzz_grasp_plan(w in 16u32..160, h in 16u32..120, seed in any::<u64>(), cseed in any::<u64>(), prompt in any::<bool>()) {
        let (mask, depth) = frame(w, h, seed);
        let cam = camera(w, h, cseed);
        let input = FrameInput { rgb: None, depth, camera: cam, labels: Vec::new(), container: Vec::new() };
        let target = if prompt {
            Target::Prompts(Prompts { positive: vec![[f64::from(w) / 2.0, f64::from(h) / 2.0]], negative: vec![], bbox: None })
        } else {
            Target::Mask(mask)
        };
        let g = franka();
        let t = Instant::now();
        let r = grasp(&input, &target, g, &GraspOptions::default());
        log("grasp_plan", &r, t.elapsed());
        prop_assert!(t.elapsed() < SMALL_LIMIT, "took {:?}", t.elapsed());
        match r {
            Ok(rep) => {
                let j = serde_json::to_value(rep.json()).unwrap();
                if let Err(e) = no_nulls(&j["grasps"], "grasps") { prop_assert!(false, "{}", e); }
                for gr in j["grasps"].as_array().unwrap() {
                    let wd = gr["width_m"].as_f64().unwrap();
                    prop_assert!(wd >= 0.0 && wd <= g.max_width_m + 1e-9, "width {wd}");
                }
                if rep.plan.grasps.is_empty() {
                    prop_assert!(rep.no_grasp_reason().is_some());
                }
            }
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }
}

/// Mutations of a URDF's text: numbers replaced by odd values, attributes and elements dropped or
/// repeated, names swapped.
fn mutate_urdf(base: &str, seed: u64, n: usize) -> String {
    let mut r = Rng(seed | 1);
    let mut s = base.to_string();
    const ODD: [&str; 14] = [
        "inf", "-inf", "nan", "NaN", "0", "-1", "1e300", "-1e300", "1e-300", "0 0 0", "", "x",
        "1 2", "0.04",
    ];
    for _ in 0..n {
        match r.below(5) {
            0 | 1 => {
                // Replace one number.
                let nums: Vec<(usize, usize)> = {
                    let b = s.as_bytes();
                    let mut v = Vec::new();
                    let mut i = 0;
                    while i < b.len() {
                        if b[i].is_ascii_digit()
                            && (i == 0 || !b[i - 1].is_ascii_alphabetic() && b[i - 1] != b'_')
                        {
                            let j = (i..b.len())
                                .find(|&j| {
                                    !(b[j].is_ascii_digit()
                                        || b[j] == b'.'
                                        || b[j] == b'e'
                                        || b[j] == b'-')
                                })
                                .unwrap_or(b.len());
                            v.push((i, j));
                            i = j;
                        } else {
                            i += 1;
                        }
                    }
                    v
                };
                if !nums.is_empty() {
                    let (a, b) = nums[r.below(nums.len() as u64) as usize];
                    s.replace_range(a..b, ODD[r.below(ODD.len() as u64) as usize]);
                }
            }
            2 => {
                // Drop a line.
                let lines: Vec<&str> = s.lines().collect();
                let k = r.below(lines.len() as u64) as usize;
                s = lines
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| *i != k)
                    .map(|(_, l)| *l)
                    .collect::<Vec<_>>()
                    .join("\n");
            }
            3 => {
                // Repeat a line.
                let lines: Vec<&str> = s.lines().collect();
                let k = r.below(lines.len() as u64) as usize;
                let mut out: Vec<&str> = lines.clone();
                out.insert(k, lines[k]);
                s = out.join("\n");
            }
            _ => {
                // Swap two names.
                let names = [
                    "hand",
                    "left_finger",
                    "right_finger",
                    "finger_joint1",
                    "finger_joint2",
                ];
                let a = names[r.below(5) as usize];
                let b = names[r.below(5) as usize];
                s = s.replacen(&format!("\"{a}\""), &format!("\"{b}\""), 1);
            }
        }
    }
    s
}

proptest! {
    #![proptest_config(config(300))]

    /// The URDF reader on mutated grippers (the three bundled ones).
    #[test]
    fn robust_fuzz_urdf(which in 0usize..3, seed in any::<u64>(), n in 1usize..5) {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("grippers");
        let name = ["franka_hand.urdf", "robotiq_2f85.urdf", "wsg50.urdf"][which];
        let base = std::fs::read_to_string(root.join(name)).unwrap();
        let text = mutate_urdf(&base, seed, n);
        // In a folder whose meshes/ is the bundled one, so the meshes resolve.
        let dir = tempfile::tempdir().unwrap();
        std::os::unix::fs::symlink(root.join("meshes"), dir.path().join("meshes")).unwrap();
        let p = dir.path().join(name);
        std::fs::write(&p, &text).unwrap();
        let t = Instant::now();
        let r = Gripper::from_urdf(&p, &UrdfOptions::default());
        let took = t.elapsed();
        log("urdf", &r, took);
        prop_assert!(took < SMALL_LIMIT, "took {took:?}");
        match r {
            Ok(g) => {
                prop_assert!(g.min_width_m.is_finite() && g.max_width_m.is_finite());
                prop_assert!(g.min_width_m >= 0.0 && g.max_width_m >= g.min_width_m, "{} {}", g.min_width_m, g.max_width_m);
                prop_assert!(g.max_width_m <= 20.0, "opening {} m", g.max_width_m);
            }
            Err(e) => {
                let mut msg = e.to_string();
                let mut src = std::error::Error::source(&e);
                while let Some(c) = src { msg += &format!(": {c}"); src = c.source(); }
                prop_assert!(msg.contains(".urdf") || msg.contains("link `") || msg.contains("joint `"), "names nothing: {msg}");
            }
        }
    }

    /// The CLUBS label reader on random and broken label files.
    #[test]
    fn robust_fuzz_labels(seed in any::<u64>(), n in 0usize..5, garble in 0u8..6) {
        let mut r = Rng(seed | 1);
        let odd = [f64::MAX, -1e300, 1e9, -5.0, 0.0, 2000.0];
        let mut polys = Vec::new();
        for _ in 0..n {
            let k = 3 + r.below(8) as usize;
            let p: Vec<[f64; 2]> = (0..k).map(|_| {
                if r.below(10) == 0 { [odd[r.below(6) as usize], odd[r.below(6) as usize]] }
                else { [r.unit() * 1400.0 - 60.0, r.unit() * 800.0 - 40.0] }
            }).collect();
            polys.push(p);
        }
        let names: Vec<String> = (0..n).map(|i| format!("obj_{}", i % 3)).collect();
        let bbox: Vec<[f64; 4]> = polys.iter().map(|_| [0.0, 0.0, 1.0, 1.0]).collect();
        let mut text = serde_json::json!({"labels": names, "poly": polys, "bbox": bbox}).to_string();
        match garble {
            0 => {}
            1 => { let cut = r.below(text.len() as u64) as usize; text.truncate(cut); }
            2 => text = text.replacen("1", "NaN", 1),
            3 => text = text.replacen("\"bbox\"", "\"box\"", 1),
            4 => text = text.replacen("[[", "[[[", 1),
            _ => text = text.replacen(',', ",,", 1),
        }
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("1520000001_rgb_label_realsense_d415.json");
        std::fs::write(&p, &text).unwrap();
        let t = Instant::now();
        let r = load_label_file(&p);
        log("labels", &r, t.elapsed());
        match r {
            Ok(f) => {
                prop_assert_eq!(f.labels.len(), f.poly.len());
                let m = rasterize(&f.poly, 1280, 720);
                prop_assert_eq!(m.dimensions(), (1280, 720));
            }
            Err(e) => prop_assert!(e.to_string().contains("rgb_label_realsense_d415.json"), "{}", e),
        }
        prop_assert!(t.elapsed() < SMALL_LIMIT, "took {:?}", t.elapsed());
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: std::env::var("ROBUST_FULL_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(12),
        ..config(12)
    })]

    /// Full-size frames (1280 × 720) through the planner: each under the 1 s bound, in
    /// the thread's CPU time (`scripts/fuzz.sh` reports the slowest).
    #[test]
    fn robust_fuzz_grasp_plan_full_frame(seed in any::<u64>(), cseed in any::<u64>()) {
        let (w, h) = (1280, 720);
        let (mask, depth) = frame(w, h, seed);
        let cam = camera(w, h, cseed);
        let input = FrameInput { rgb: None, depth, camera: cam, labels: Vec::new(), container: Vec::new() };
        let (t, cpu0) = (Instant::now(), thread_cpu());
        let r = grasp(&input, &Target::Mask(mask), franka(), &GraspOptions::default());
        let (wall, cpu) = (t.elapsed(), thread_cpu().zip(cpu0).map(|(b, a)| b.saturating_sub(a)));
        log("grasp_plan_full_frame", &r, cpu.unwrap_or(wall));
        // The planner runs on this thread alone: its CPU time is the work, whatever else the
        // machine (or the other tests of this binary) is doing; the wall-clock bound only
        // catches a hang.
        if let Some(cpu) = cpu {
            prop_assert!(cpu < FULL_FRAME_CPU_LIMIT, "took {cpu:?} of CPU");
        }
        prop_assert!(wall < FULL_FRAME_WALL_LIMIT, "took {wall:?}");
        if let Ok(rep) = r {
            let j = serde_json::to_value(rep.json()).unwrap();
            if let Err(e) = no_nulls(&j["grasps"], "grasps") { prop_assert!(false, "{}", e); }
        }
    }
}

/// The argument words of a `girth measure` run on the cylinder case, with `k` words replaced by
/// odd values (negative, NaN, huge, empty, flag-like, a folder, a missing file).
fn mutated_args(files: &[String; 3], seed: u64, k: usize) -> Vec<String> {
    let mut a: Vec<String> = [
        "measure",
        "--mask",
        &files[0],
        "--depth",
        &files[1],
        "--intrinsics",
        &files[2],
        "--depth-scale",
        "0.0001",
        "--stride",
        "10",
        "--window",
        "25",
        "--depth-range",
        "0.1,10",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let odd = [
        "-1",
        "=-1",
        "NaN",
        "inf",
        "1e300",
        "0",
        "",
        "--",
        "-",
        "/",
        "/nonexistent.png",
        "0,0",
        "5,1",
        "-0.5,2",
        "1,2,3",
        "\u{7f}",
        "--json",
        "--mask",
        "999999999999999999999",
        "0.1,1e30",
    ];
    let mut r = Rng(seed | 1);
    for _ in 0..k {
        // Mostly a value (words 2, 4, ...), sometimes a flag.
        let i = if r.below(6) == 0 {
            1 + r.below(a.len() as u64 - 1) as usize
        } else {
            2 + 2 * r.below((a.len() as u64 - 1) / 2) as usize
        };
        let v = odd[r.below(odd.len() as u64) as usize];
        if v.starts_with('=') && a[i - 1].starts_with("--") {
            a[i - 1] = format!("{}{v}", a[i - 1]);
            a[i] = a[i - 1].clone();
        } else {
            a[i] = v.to_string();
        }
    }
    a
}

fn cli_case() -> &'static (tempfile::TempDir, [String; 3]) {
    static C: OnceLock<(tempfile::TempDir, [String; 3])> = OnceLock::new();
    C.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let case = girth::testing::analytic::cylinder_case(30.0);
        let r = case.render();
        r.mask.save(dir.path().join("mask.png")).unwrap();
        girth::io::save_depth_png(&r.depth, &dir.path().join("depth.png"), 1e-4).unwrap();
        std::fs::write(dir.path().join("k.json"), case.camera.to_json().to_string()).unwrap();
        let f = ["mask.png", "depth.png", "k.json"]
            .map(|n| dir.path().join(n).to_string_lossy().into_owned());
        (dir, f)
    })
}

proptest! {
    #![proptest_config(config(40))]

    /// The CLI on mutated command lines: exit 0, 1 or 2 with a message, never a panic (exit 101).
    #[test]
    fn robust_fuzz_cli(seed in any::<u64>(), k in 1usize..4) {
        let (dir, files) = cli_case();
        let args = mutated_args(files, seed, k);
        let t = Instant::now();
        // In the case's folder: a mutation can turn a value into an output path (`--json 0.0001`),
        // and that file must not land in the checkout.
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_girth"))
            .args(&args)
            .current_dir(dir.path())
            .output()
            .unwrap();
        let took = t.elapsed();
        let err = String::from_utf8_lossy(&o.stderr);
        if std::env::var_os("ROBUST_LOG").is_some() {
            eprintln!("robust cli {} {:.4} {}", if o.status.success() { "ok" } else { "err" }, took.as_secs_f64(),
                err.lines().next().unwrap_or("").chars().take(90).collect::<String>());
        }
        prop_assert!(!err.contains("panicked"), "{args:?}: {err}");
        prop_assert!(matches!(o.status.code(), Some(0..=2)), "{args:?}: exit {:?}: {err}", o.status);
        if !o.status.success() {
            prop_assert!(err.contains("error"), "{args:?}: no message: {err}");
        }
        prop_assert!(took < SMALL_LIMIT, "{args:?} took {took:?}");
    }
}
