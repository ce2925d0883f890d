//! End to end on the bundled Clubs-style sample (issue 3, "How it is checked"): measuring a
//! generated can or bottle on its instance mask and the noisy registered depth gives its true
//! diameter and length within 5 %; a generated banana (a curved rod) is measured along its arc.
//!
//! This checks the renderer, the truth and the camera conventions together with the measuring
//! core: the instance image, the registered depth (the D415 stereo model: z² noise, shadows,
//! dropouts) and the camera all come from the files, as a user would read them.

use std::path::Path;
use std::process::Command;

use girth::SkeletonMode;
use girth::io::Mask;
use girth::io::clubs::{CalibrationSource, Frame, instance_mask, load_frame, load_instances};
use girth::io::truth::ObjectTruth;
use girth::measure::{MeasureOptions, Profile, measure};

/// Every frame of the bundled sample, found by the reader (so a regenerated sample is used as is).
fn scenes() -> Vec<(String, String)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/clubs-style/sample");
    let mut out = Vec::new();
    for s in girth::io::clubs::list_scenes(&root).unwrap() {
        for sf in s.sensors {
            for ts in sf.timestamps {
                out.push((sf.dir.to_string_lossy().into_owned(), ts));
            }
        }
    }
    out
}

fn frame(dir: &str, ts: &str) -> Frame {
    load_frame(Path::new(dir), ts, &CalibrationSource::Presets).unwrap()
}

fn rel(measured: f64, truth: f64) -> f64 {
    (measured / truth - 1.0).abs()
}

/// Every object of every sample frame with its instance mask.
fn objects() -> Vec<(Frame, ObjectTruth, Mask)> {
    let mut out = Vec::new();
    for (dir, ts) in scenes() {
        let f = frame(&dir, &ts);
        let inst = load_instances(&f.paths.instances, f.depth.width(), f.depth.height()).unwrap();
        for o in f.truth.clone().unwrap().objects {
            let m = instance_mask(&inst, o.id);
            out.push((f.clone(), o, m));
        }
    }
    out
}

/// The body diameter: the median of the truth profile sampled every millimetre over the middle
/// 80 % of the length (the profile's knots sit mostly at the chamfers and caps, so the median of
/// the knots is not the body's diameter).
fn body_diameter_m(o: &ObjectTruth) -> f64 {
    let p = o.diameter_profile.as_ref().unwrap();
    let l = o.length_m.unwrap();
    let n = (0.8 * l / 0.001) as usize;
    let mut d: Vec<f64> = (0..=n)
        .map(|k| {
            let s = 0.1 * l + 0.8 * l * k as f64 / n as f64;
            // Linear interpolation of the knots.
            let i = p.s_m.partition_point(|&x| x <= s).clamp(1, p.s_m.len() - 1);
            let (s0, s1) = (p.s_m[i - 1], p.s_m[i]);
            let (d0, d1) = (p.diameter_m[i - 1], p.diameter_m[i]);
            if s1 > s0 {
                d0 + (d1 - d0) * (s - s0) / (s1 - s0)
            } else {
                d1
            }
        })
        .collect();
    d.sort_by(f64::total_cmp);
    d[d.len() / 2]
}

/// Angle between the object's axis and the viewing ray to its centre, degrees (90 = side on).
fn axis_to_ray_deg(o: &ObjectTruth) -> f64 {
    let a = o.axis_cam.unwrap();
    let t = o.pose_cam.t_m;
    let l = o.length_m.unwrap();
    let c = [0, 1, 2].map(|i| t[i] + a[i] * l / 2.0);
    let n = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
    let cos = ((a[0] * c[0] + a[1] * c[1] + a[2] * c[2]) / n).abs();
    cos.acos().to_degrees()
}

fn touches_border(m: &Mask) -> bool {
    let (w, h) = m.dimensions();
    m.enumerate_pixels()
        .any(|(x, y, p)| p.0[0] != 0 && (x == 0 || y == 0 || x == w - 1 || y == h - 1))
}

/// Why a can or bottle cannot be measured from its silhouette, if it cannot: more than 2 % of it
/// hidden (by another object or the box wall: a hidden end shortens the length by as much, and
/// 5 % hidden at one end already used the whole tolerance on the sample's `can_1`); its mask cut
/// by the image border; or its axis within 50° of the line of sight (seen end on, a silhouette
/// shows the end cap, not the length; at 50° the visible cap adds `D cos 50°` to the image, which
/// the tip-ray end model takes out). `None` for other kinds.
fn unmeasurable(o: &ObjectTruth, m: &Mask) -> Option<Vec<String>> {
    if !matches!(
        o.kind.as_str(),
        "can" | "spray_can" | "wine_bottle" | "shampoo_bottle"
    ) {
        return None;
    }
    let mut why = Vec::new();
    if o.visible_fraction < 0.98 {
        why.push(format!(
            "{:.0} % hidden",
            100.0 * (1.0 - o.visible_fraction)
        ));
    }
    if touches_border(m) {
        why.push("cut by the image border".into());
    }
    let a = axis_to_ray_deg(o);
    if a < 50.0 {
        why.push(format!("axis {a:.0}° from the line of sight"));
    }
    Some(why)
}

fn measurable(o: &ObjectTruth, m: &Mask) -> bool {
    unmeasurable(o, m).is_some_and(|why| why.is_empty())
}

fn measure_obj(f: &Frame, m: &Mask) -> Profile {
    measure(m, &f.depth, &f.camera, &MeasureOptions::default()).unwrap()
}

/// Issue 3: diameter within 5 % and length within 5 % of the truth. Measured on this sample:
/// worst 1.1 % on a diameter and 2.8 % on a length (`shampoo_bottle_7`, whose cap is a
/// narrower cylinder the silhouette's tip model reads short), so 5 % is the target and
/// about twice the worst length error; the diameters hold to 2.5 % (twice their worst, checked
/// below too).
///
/// Every can and bottle of the sample is measured and reported (stderr, `--nocapture`), the
/// ones left out of the check with the reason; a measurable one that fails is reported with all
/// the others before the test fails, and one that errors counts as failing.
#[test]
fn generated_cans_and_bottles_measure_their_true_diameter_and_length() {
    let (mut checked, mut failed, mut report) = (Vec::new(), Vec::new(), Vec::new());
    for (f, o, m) in objects() {
        let Some(why) = unmeasurable(&o, &m) else {
            continue;
        };
        let (d_true, l_true) = (body_diameter_m(&o), o.length_m.unwrap());
        let got = measure(&m, &f.depth, &f.camera, &MeasureOptions::default());
        let line = match &got {
            Ok(p) => {
                let d = p.median_diameter_m().unwrap_or(f64::NAN);
                format!(
                    "diameter {:+.2} % ({d:.4} / {d_true:.4} m), length {:+.2} % ({:.4} / {l_true:.4} m)",
                    100.0 * (d / d_true - 1.0),
                    100.0 * (p.length_m / l_true - 1.0),
                    p.length_m
                )
            }
            Err(e) => format!("error: {e}"),
        };
        let name = format!("{} ({})", o.label, f.timestamp);
        if why.is_empty() {
            let ok = got.as_ref().is_ok_and(|p| {
                p.median_diameter_m()
                    .is_some_and(|d| rel(d, d_true) <= 0.025)
                    && rel(p.length_m, l_true) <= 0.05
            });
            if !ok {
                failed.push(name.clone());
            }
            report.push(format!(
                "  checked  {name}: {line}{}",
                if ok { "" } else { "  FAILS" }
            ));
            checked.push(name);
        } else {
            report.push(format!("  left out {name} ({}): {line}", why.join(", ")));
        }
    }
    eprintln!("cans and bottles of the sample:\n{}", report.join("\n"));
    assert!(
        failed.is_empty(),
        "outside 5 %: {failed:?}\n{}",
        report.join("\n")
    );
    // The sample holds 3 shampoo bottles and 2 spray cans that pass the selection.
    assert!(
        checked.len() >= 5,
        "too few measurable cans and bottles: {checked:?}"
    );
}

/// A banana is a curved rod: `auto` must take the rod construction and measure it along its
/// arc (truth `params.arc_length_m`; the banana's `length_m` is null in the truth since it is not
/// a solid of revolution), not across (the general construction read 3 segments 124 mm wide).
/// Its diameter tapers as `d √sin(π t)` (at least 0.3 d), whose median over the arc is
/// `d √sin(π/4) = 0.84 d`: the measured median must lie between that and `d`, within 5 %.
#[test]
fn generated_bananas_are_measured_along_their_arc() {
    let mut checked = 0;
    for (f, o, m) in objects() {
        if o.kind != "banana" || o.visible_fraction < 0.95 || touches_border(&m) {
            continue;
        }
        let p = measure_obj(&f, &m);
        assert_eq!(p.mode, SkeletonMode::Rod, "{}: auto mode", o.label);
        let arc = o.params["arc_length_m"];
        assert!(
            rel(p.length_m, arc) <= 0.05,
            "{}: length {} m, arc {arc} m",
            o.label,
            p.length_m
        );
        let d = o.params["diameter_m"];
        let med = p.median_diameter_m().unwrap();
        assert!(
            med >= 0.95 * 0.84 * d && med <= 1.05 * d,
            "{}: median diameter {med} m, largest {d} m",
            o.label
        );
        eprintln!(
            "{}: length {:.4} m, arc {arc:.4} m, median diameter {med:.4} m",
            o.label, p.length_m
        );
        checked += 1;
    }
    assert!(checked >= 1, "the sample has a fully visible banana");
}

/// The same through the CLI: an exported instance mask, the registered depth PNG and an
/// intrinsics JSON written from the truth's camera.
#[test]
fn girth_measure_binary_on_an_exported_instance_mask() {
    let (f, o, m) = objects()
        .into_iter()
        .find(|(_, o, m)| measurable(o, m))
        .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mask_path = dir.path().join("mask.png");
    m.save(&mask_path).unwrap();
    let t = f.truth.as_ref().unwrap();
    let k = &t.camera;
    let intr = serde_json::json!({"fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy,
        "dist": k.dist, "width": k.width, "height": k.height});
    let k_path = dir.path().join("k.json");
    std::fs::write(&k_path, intr.to_string()).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_girth"))
        .arg("measure")
        .arg("--mask")
        .arg(&mask_path)
        .arg("--depth")
        .arg(&f.paths.registered_depth)
        .arg("--intrinsics")
        .arg(&k_path)
        .arg("--depth-scale")
        .arg(t.depth_scale_m.to_string())
        .args(["--json", "-"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let mut d: Vec<f64> = j["diameters_m"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    d.sort_by(f64::total_cmp);
    let med = d[d.len() / 2];
    let l = j["length_m"].as_f64().unwrap();
    assert!(rel(med, body_diameter_m(&o)) <= 0.05, "{}: {med}", o.label);
    assert!(rel(l, o.length_m.unwrap()) <= 0.05, "{}: {l}", o.label);
}
