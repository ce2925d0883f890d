//! Why an end is judged as it is, on a generated dataset (README, "Stereo shadows at the tip"):
//!
//! ```sh
//! cargo run --release --example ends_debug -- DATASET [SCENE_SUFFIX [LABEL]]
//! ```
//!
//! For every lying solid of revolution (or the one named): the depth (mm − 500; `*` inside the
//! mask) along five lines through each tip, the lines the end test uses (`z_in`, `z_out`, the
//! pixels to the first valid depth inside/outside, `N` when the outside is nearer), and which
//! truth instance lies beyond the tip. With `ENDS_BOX` set, boxes instead: the fit's faces and,
//! per fitted axis, the span's error at each side against the truth (README, "A box's far side
//! seen nearly edge-on").
use std::path::Path;

use girth::io::clubs::{CalibrationSource, instance_mask, list_scenes, load_frame, load_instances};
use girth::measure::{MeasureOptions, measure};

/// `ends_debug pen`: the analytic tilted pen of `tests/measure_ends.rs` (conical ends), its
/// length with the rod skeleton as the thinning gives it and with [`straight_ends`]' ends.
fn pen() {
    use girth::measure::{profile, skeleton};
    use girth::testing::analytic::{BACKGROUND_M, Revolution, render, standard_camera};
    use nalgebra::{Point3, Vector3};
    let knots = vec![
        (0.0, 0.00395),
        (0.004, 0.0079),
        (0.0867, 0.0079),
        (0.0877, 0.00885),
        (0.1294, 0.00885),
        (0.1334, 0.0063),
    ];
    for tilt in [-35.0f64, -25.0, 25.0, 35.0] {
        let t = tilt.to_radians();
        let axis = nalgebra::Unit::new_normalize(Vector3::new(t.cos(), 0.3, t.sin()));
        let base = Point3::new(0.01, -0.02, 0.62) - axis.into_inner() * 0.067;
        let pen = Revolution {
            base,
            axis,
            knots: knots.clone(),
            step_m: 1e-4,
        };
        let cam = standard_camera();
        let r = render(&pen, &cam, 1280, 720, Some(BACKGROUND_M));
        let clean = girth::measure::mask::clean(&r.mask, 64).unwrap();
        let opts = MeasureOptions::default();
        let raw = skeleton::rod(&clean, 25).unwrap();
        let straight = skeleton::straight_ends(&clean, raw.clone(), 25);
        for (name, sk) in [("raw", raw), ("straight", straight)] {
            let end_zone = 0.5 * skeleton::max_inscribed_diameter_px(&clean);
            let mut segs = profile::segments(&clean, &sk, &r.depth, &cam, &opts, end_zone);
            profile::end_faces(&mut segs);
            profile::refit_along_axis(&mut segs, &cam);
            let tips = profile::tip_rays(&clean, &sk, 25, &cam);
            let s = profile::summarise_with(&segs, tips, Some((&clean, &cam))).unwrap();
            println!(
                "tilt {tilt}: {name}: {} points {:?} .. {:?}; length {:+.2} %, ends {:?}",
                sk.len(),
                sk.first(),
                sk.last(),
                100.0 * (s.length_m / 0.1334 - 1.0),
                s.end_points_m
            );
        }
    }
}

/// With `ENDS_PROBE` set: how each end's extension is made (as `profile::summarise_seen` makes
/// it) against the truth: the 3D axis's direction off the true one, the end centre's distance
/// from the true axis, the extension at the body's radius, the rim fit's, the face's, and where
/// the true end lies along the measured axis (mm from the end centre, outward positive).
fn probe_ends(
    p: &girth::measure::Profile,
    clean: &girth::measure::mask::CleanMask,
    f: &girth::io::clubs::Frame,
    o: &girth::io::truth::ObjectTruth,
    raw: &image::GrayImage,
    tips: [Option<nalgebra::Vector3<f64>>; 2],
) {
    let (Some(l), Some(a)) = (o.length_m, o.axis_cam) else {
        return;
    };
    let prof = o.diameter_profile.as_ref();
    let r_true = [
        prof.map_or(f64::NAN, |q| 0.5 * q.diameter_m[0]),
        prof.map_or(f64::NAN, |q| 0.5 * q.diameter_m[q.diameter_m.len() - 1]),
    ];
    let truth = Truth {
        t: nalgebra::Vector3::from(o.pose_cam.t_m),
        a: nalgebra::Vector3::from(a),
        l,
        r_true,
        raw: Some(raw.clone()),
    };
    probe_with(p, clean, &f.camera, &f.depth, &truth, tips);
}

/// A solid of revolution's truth for [`probe_with`]: its `s = 0` end, unit axis, length and end
/// radii (metres).
struct Truth {
    t: nalgebra::Vector3<f64>,
    a: nalgebra::Vector3<f64>,
    l: f64,
    r_true: [f64; 2],
    /// The mask as given (for `ENDS_PIX`).
    raw: Option<image::GrayImage>,
}

/// With `ENDS_SEGS` set: every segment against the truth: its image width, the circle fit's
/// diameter and centre as cast (before the end-face rule and the axis refit), the profile's
/// (after them), the truth's diameter at the centre's place along the true axis, and the
/// centre's distance from the true axis.
fn segments_against_truth(
    p: &girth::measure::Profile,
    clean: &girth::measure::mask::CleanMask,
    f: &girth::io::clubs::Frame,
    o: &girth::io::truth::ObjectTruth,
    opts: &MeasureOptions,
) {
    use nalgebra::Vector3;
    let (Some(l), Some(a), Some(q)) = (o.length_m, o.axis_cam, o.diameter_profile.as_ref()) else {
        return;
    };
    let (t, a) = (Vector3::from(o.pose_cam.t_m), Vector3::from(a));
    let d_at = |x: f64| {
        let i = q.s_m.partition_point(|&v| v <= x).clamp(1, q.s_m.len() - 1);
        let (s0, s1, d0, d1) = (q.s_m[i - 1], q.s_m[i], q.diameter_m[i - 1], q.diameter_m[i]);
        if s1 > s0 {
            d0 + (d1 - d0) * ((x - s0) / (s1 - s0)).clamp(0.0, 1.0)
        } else {
            d1
        }
    };
    let end_zone = 0.5 * girth::measure::skeleton::max_inscribed_diameter_px(clean);
    let raw = girth::measure::profile::segments(
        clean,
        &p.skeleton_px,
        &f.depth,
        &f.camera,
        opts,
        end_zone,
    );
    // The profile without the refit to the depth's axis (`profile::refit_to_depth_axis`).
    let mut plain = raw.clone();
    girth::measure::profile::end_faces(&mut plain);
    girth::measure::profile::refit_along_axis(&mut plain, &f.camera);
    let faces: Vec<usize> = p
        .ends
        .iter()
        .flat_map(|e| e.end_face_segments.clone())
        .collect();
    let place = |m: [f64; 3]| {
        let v = Vector3::from(m) - t;
        let x = v.dot(&a);
        (x, (v - a * x).norm())
    };
    println!(
        "   true axis ({:.3},{:.3},{:.3}) from ({:.1},{:.1},{:.1}) mm, length {:.1} mm",
        a.x,
        a.y,
        a.z,
        1e3 * t.x,
        1e3 * t.y,
        1e3 * t.z,
        1e3 * l
    );
    for ((sg, rw), pl) in p.segments.iter().zip(&raw).zip(&plain) {
        let w = (sg.p2[0] - sg.p1[0]).hypot(sg.p2[1] - sg.p1[1]);
        let fmt = |s: &girth::measure::Segment| match (s.diameter_m, s.midpoint_m) {
            (Some(d), Some(m)) => {
                let (x, off) = place(m);
                format!(
                    "{:.1} mm at {:.1} ({:.1} off, truth {:.1})",
                    1e3 * d,
                    1e3 * x,
                    1e3 * off,
                    1e3 * d_at(x)
                )
            }
            _ => "-".into(),
        };
        println!(
            "   seg {:>2} {:>5.1} px{} cast {} | without the depth's axis {} | profile {}",
            sg.index,
            w,
            if faces.contains(&sg.index) {
                " FACE"
            } else {
                ""
            },
            fmt(rw),
            fmt(pl),
            fmt(sg)
        );
    }
}

/// `ends_debug can`: the analytic chamfered can of `tests/measure_ends.rs`
/// (`a_tilted_can_with_chamfered_ends_keeps_its_length`) at each tilt, probed as
/// `ENDS_PROBE` probes a generated one.
fn can() {
    use girth::testing::analytic::{BACKGROUND_M, Revolution, render, standard_camera};
    use nalgebra::{Point3, Vector3};
    let (r, h) = (0.030, 0.108);
    let knots = vec![
        (0.0, r - 0.004),
        (0.006, r),
        (h - 0.009, r),
        (h - 0.003, r - 0.005),
        (h, r - 0.005),
    ];
    for tilt in [-40.0f64, -30.0, 30.0, 40.0] {
        let t = tilt.to_radians();
        let axis = nalgebra::Unit::new_normalize(Vector3::new(t.cos(), 0.3, t.sin()));
        let base = Point3::new(0.01, -0.02, 0.65) - axis.into_inner() * (h / 2.0);
        let c = Revolution {
            base,
            axis,
            knots: knots.clone(),
            step_m: 1e-4,
        };
        let cam = standard_camera();
        let rd = render(&c, &cam, 1280, 720, Some(BACKGROUND_M));
        let p = measure(&rd.mask, &rd.depth, &cam, &MeasureOptions::default()).unwrap();
        let clean = girth::measure::mask::clean(&rd.mask, 64).unwrap();
        let tips = girth::measure::profile::tip_rays(&clean, &p.skeleton_px, 25, &cam);
        println!(
            "== can at {tilt}°: length {:+.2} %",
            100.0 * (p.length_m / h - 1.0)
        );
        let truth = Truth {
            t: base.coords,
            a: axis.into_inner(),
            l: h,
            r_true: [r - 0.004, r - 0.005],
            raw: Some(rd.mask.clone()),
        };
        probe_with(&p, &clean, &cam, &rd.depth, &truth, tips);
    }
}

fn probe_with(
    p: &girth::measure::Profile,
    clean: &girth::measure::mask::CleanMask,
    camera: &girth::camera::Camera,
    depth: &girth::io::DepthMap,
    truth: &Truth,
    tips: [Option<nalgebra::Vector3<f64>>; 2],
) {
    use girth::measure::profile;
    use nalgebra::Vector3;
    let (t, a, l, r_true) = (truth.t, truth.a, truth.l, truth.r_true);
    let ends_true = [t, t + a * l];
    let sm = profile::smooth_centres(&p.segments);
    let n = sm.len();
    if n < 5 {
        return;
    }
    let mut widths: Vec<f64> = p
        .segments
        .iter()
        .filter(|s| s.valid)
        .map(|s| (s.p2[0] - s.p1[0]).hypot(s.p2[1] - s.p1[1]))
        .collect();
    widths.sort_by(f64::total_cmp);
    let h = widths[widths.len() / 2];
    let (a0, a1) = (sm[0].0, sm[n - 1].0);
    let lo = sm
        .iter()
        .position(|v| v.0 - a0 >= h)
        .unwrap_or(n - 1)
        .max(4);
    let hi = sm
        .iter()
        .rposition(|v| a1 - v.0 >= h)
        .unwrap_or(0)
        .min(n - 5);
    let mut length = 0.0;
    for w in sm.windows(2) {
        length += (w[1].2 - w[0].2).norm();
    }
    for (k, (end, inner)) in [(sm[0], sm[lo].2), (sm[n - 1], sm[hi].2)]
        .into_iter()
        .enumerate()
    {
        let (_, d, m) = end;
        let Some(rho) = tips[k] else { continue };
        let u = (m - inner).normalize();
        let to_ray = (m.coords - rho * rho.dot(&m.coords)).norm();
        let max_m = length.max(0.01).max(2.0 * to_ray);
        let rb = d / 2.0;
        let s_body = profile::end_extension(&m, &u, &rho, rb, max_m);
        // As `measure` fits it: against the pixels outside the mask as given.
        let rim = profile::rim_end_given(
            clean,
            truth.raw.as_ref(),
            camera,
            Some(depth),
            &m,
            &u,
            &rho,
            rb,
            max_m,
        );
        let s_now = rim.map_or(s_body, |r| r.0);
        let face = camera
            .project(&(m + u * s_now))
            .and_then(|tp| profile::face_reach(clean, depth, camera, [tp.x, tp.y], &m, &u, rb));
        // The true end nearer the measured end point.
        let q = m + u * s_now;
        let j = if (q.coords - ends_true[0]).norm() < (q.coords - ends_true[1]).norm() {
            0
        } else {
            1
        };
        let e = ends_true[j];
        let s_true = (e - m.coords).dot(&u);
        let off = {
            let v = m.coords - t;
            (v - a * v.dot(&a)).norm()
        };
        let ang = u.dot(&a).abs().min(1.0).acos().to_degrees();
        let out = if j == 0 { -a } else { a };
        let facing = out.dot(&e) < 0.0;
        let cosv = -out.dot(&e.normalize());
        // The tip ray's closest distance to the true rim circle, and that rim's depth there.
        let (e1, e2) = {
            let x = if a.x.abs() < 0.9 {
                Vector3::x()
            } else {
                Vector3::y()
            };
            let e1 = a.cross(&x).normalize();
            (e1, a.cross(&e1))
        };
        let mut best = (f64::INFINITY, 0.0);
        for i in 0..720 {
            let ang = i as f64 * std::f64::consts::TAU / 720.0;
            let pt = e + (e1 * ang.cos() + e2 * ang.sin()) * r_true[j];
            let dist = (pt - rho * rho.dot(&pt)).norm();
            if dist < best.0 {
                best = (dist, rho.dot(&pt));
            }
        }
        let tip_px = camera
            .project(&nalgebra::Point3::from(rho))
            .map_or([0.0; 2], |q| [q.x, q.y]);
        let (cross_true, cross_true_less) = rim_crossing(clean, camera, e, a, r_true[j], tip_px);
        if std::env::var_os("ENDS_PIX").is_some() {
            // How deep the pixel centres outside the mask (cleaned, and as given) lie inside the
            // true rim's image, px (negative: none inside).
            let (worst_clean, worst_raw) =
                pixel_crossing(clean, truth.raw.as_ref(), camera, e, a, r_true[j]);
            println!(
                "   pix {}: outside pixel centres inside the true rim's image by at most {worst_clean:.2} px (cleaned), {worst_raw:.2} px (as given)",
                ["start", "end"][k]
            );
        }
        if std::env::var_os("ENDS_PIC").is_some() {
            // The mask around the tip (`#`), the true rim's image (`R`, `r` over the mask), the
            // polygon's vertices (`V`).
            let x = if a.x.abs() < 0.9 {
                Vector3::x()
            } else {
                Vector3::y()
            };
            let f1 = a.cross(&x).normalize();
            let f2 = a.cross(&f1);
            let rim: Vec<[i64; 2]> = (0..720)
                .filter_map(|k| {
                    let g = k as f64 * std::f64::consts::TAU / 720.0;
                    camera
                        .project(&nalgebra::Point3::from(
                            e + (f1 * g.cos() + f2 * g.sin()) * r_true[j],
                        ))
                        .map(|q| [q.x.round() as i64, q.y.round() as i64])
                })
                .collect();
            let (cx, cy) = (tip_px[0].round() as i64, tip_px[1].round() as i64);
            for y in cy - 45..=cy + 45 {
                let mut row = String::from("      ");
                for x in cx - 60..=cx + 60 {
                    let on = clean.contains(x, y);
                    let is_rim = rim.iter().any(|q| q[0] == x && q[1] == y);
                    let is_v = clean
                        .polygon
                        .iter()
                        .any(|q| q[0].round() as i64 == x && q[1].round() as i64 == y);
                    row.push(match (is_v, is_rim, on) {
                        (true, _, _) => 'V',
                        (_, true, true) => 'r',
                        (_, true, false) => 'R',
                        (_, _, true) => '#',
                        _ => '.',
                    });
                }
                println!("{row}");
            }
        }
        println!(
            "   true rim crosses the silhouette by {cross_true:.2} px ({cross_true_less:.2} px beyond its edge's sagitta)"
        );
        if std::env::var_os("ENDS_SWEEP").is_some() {
            let perp = |v: &Vector3<f64>| v - u * v.dot(&u);
            let (rp, mp) = (perp(&rho), perp(&m.coords));
            let (qa, qb) = (rp.norm_squared(), rp.dot(&mp));
            let disc = qb * qb - qa * (mp.norm_squared() - rb * rb);
            if disc >= 0.0 {
                let q = disc.sqrt();
                let axial = |t: f64| (rho * t - m.coords).dot(&u);
                let (t1, t2) = ((qb - q) / qa, (qb + q) / qa);
                let t_lo = if axial(t1) <= axial(t2) { t1 } else { t2 };
                let t_hi = qb / qa;
                let mut line = String::from("   sweep s/r/cross/less/raw pixels:");
                for i in 0..=16 {
                    let t = t_lo + (t_hi - t_lo) * i as f64 / 16.0;
                    let pt = rho * t;
                    let s = (pt - m.coords).dot(&u);
                    let c = m.coords + u * s;
                    let r = (pt - c).norm();
                    let (x, y) = rim_crossing(clean, camera, c, u, r, tip_px);
                    let (_, z) = pixel_crossing(clean, truth.raw.as_ref(), camera, c, u, r);
                    line += &format!(" {:.1}/{:.1}/{x:.2}/{y:.2}/{z:.2}", 1e3 * s, 1e3 * r);
                }
                println!("{line}");
            }
        }
        println!(
            "   probe {}: true end {} ({}, cos {:+.2}, r {:.1} mm); axis {:.2} deg off, centre {:.1} mm off; rb {:.1} mm; s body {:.1} rim {:?} face {:?} true {:.1} mm; tip ray {:.2} mm from the true rim",
            ["start", "end"][k],
            j,
            if facing { "facing" } else { "away" },
            cosv,
            1e3 * r_true[j],
            ang,
            1e3 * off,
            1e3 * rb,
            1e3 * s_body,
            rim.map(|r| ((1e4 * r.0).round() / 10.0, (1e4 * r.1).round() / 10.0)),
            face.map(|v| (1e4 * v).round() / 10.0),
            1e3 * s_true,
            1e3 * best.0
        );
    }
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.get(1).is_some_and(|x| x == "pen") {
        pen();
        return;
    }
    if a.get(1).is_some_and(|x| x == "can") {
        can();
        return;
    }
    let root = &a[1];
    let want_scene = a.get(2).cloned();
    let want_label = a.get(3).cloned();
    for s in list_scenes(Path::new(root)).unwrap() {
        if want_scene
            .as_ref()
            .is_some_and(|w| !s.name.ends_with(w.as_str()))
        {
            continue;
        }
        for sf in s.sensors {
            for ts in &sf.timestamps {
                let f = load_frame(&sf.dir, ts, &CalibrationSource::Presets).unwrap();
                let inst =
                    load_instances(&f.paths.instances, f.depth.width(), f.depth.height()).unwrap();
                let truth = f.truth.clone().unwrap();
                let id_at = |x: i64, y: i64| -> String {
                    if x < 0 || y < 0 || x >= inst.width() as i64 || y >= inst.height() as i64 {
                        return "--".into();
                    }
                    let id = inst.get_pixel(x as u32, y as u32).0[0];
                    truth
                        .objects
                        .iter()
                        .find(|o| o.id as u64 == id as u64)
                        .map(|o| {
                            o.label.chars().take(6).collect::<String>()
                                + &o.label[o.label.len() - 2..]
                        })
                        .unwrap_or_else(|| format!("#{id}"))
                };
                for o in &truth.objects {
                    if want_label.as_ref().is_some_and(|w| &o.label != w) {
                        continue;
                    }
                    if o.kind == "ball" {
                        // Why a ball is or is not a sphere (`sphere::diagnose`).
                        let m = instance_mask(&inst, o.id);
                        let Ok(clean) = girth::measure::mask::clean(&m, 64) else {
                            continue;
                        };
                        let why = girth::measure::sphere::diagnose(&clean, &f.depth, &f.camera);
                        println!(
                            "== {} {} ball visible {:.2} diameter {:.1} mm: {:?}",
                            s.name,
                            o.label,
                            o.visible_fraction,
                            1e3 * o.length_m.unwrap_or(f64::NAN),
                            why.map(|b| format!(
                                "sphere {:.1} mm, cap RMS {:.2} mm, arc {:.2}",
                                1e3 * b.diameter_m,
                                1e3 * b.depth_rms_m,
                                b.arc_share
                            ))
                        );
                        continue;
                    }
                    if o.kind.ends_with("_box") {
                        if std::env::var_os("ENDS_BOX").is_some() {
                            probe_box(&f, &instance_mask(&inst, o.id), o, &s.name);
                        }
                        continue;
                    }
                    if o.length_m.is_none() {
                        continue;
                    }
                    let m = instance_mask(&inst, o.id);
                    let opts = MeasureOptions {
                        container: girth::container::container_from_truth(&truth),
                        ..MeasureOptions::default()
                    };
                    let Ok(p) = measure(&m, &f.depth, &f.camera, &opts) else {
                        continue;
                    };
                    let err = p.length_m / o.length_m.unwrap() - 1.0;
                    println!(
                        "== {} {} visible {:.2} length {:+.1} % mode {:?} shape {:?} px {}",
                        s.name,
                        o.label,
                        o.visible_fraction,
                        100.0 * err,
                        p.mode,
                        p.shape,
                        m.pixels().filter(|q| q.0[0] != 0).count()
                    );
                    if want_label.is_some()
                        && let Ok(clean) = girth::measure::mask::clean(&m, 64)
                    {
                        let why = girth::measure::sphere::diagnose(&clean, &f.depth, &f.camera);
                        println!(
                            "   sphere test: {:?}",
                            why.map(|b| (b.depth_rms_m, b.arc_share))
                        );
                    }
                    // The length with each end continued at the end segment's radius only, and
                    // with the rims fitted to the silhouette (what `measure` does).
                    let clean = girth::measure::mask::clean(&m, 64).unwrap();
                    // With ENDS_ASCII set: the cleaned mask every 2 px (`#` object, `o` the
                    // skeleton, `.` background) and the rod skeleton's point count.
                    if std::env::var_os("ENDS_ASCII").is_some() {
                        let sk = &p.skeleton_px;
                        println!(
                            "   crop at ({}, {}), {}x{}; skeleton {} points {:?} .. {:?}",
                            clean.x0,
                            clean.y0,
                            clean.crop.width(),
                            clean.crop.height(),
                            sk.len(),
                            sk.first(),
                            sk.last()
                        );
                        for y in (0..clean.crop.height()).step_by(2) {
                            let mut row = String::from("   ");
                            for x in (0..clean.crop.width()).step_by(2) {
                                let (fx, fy) = (f64::from(x + clean.x0), f64::from(y + clean.y0));
                                let on_skel = sk.iter().any(|q| {
                                    (q[0] - fx - 0.5).abs() <= 1.0 && (q[1] - fy - 0.5).abs() <= 1.0
                                });
                                row.push(if on_skel {
                                    'o'
                                } else if clean.crop.get_pixel(x, y).0[0] != 0 {
                                    '#'
                                } else {
                                    '.'
                                });
                            }
                            println!("{row}");
                        }
                        for sg in &p.segments {
                            println!(
                                "   seg {} at ({:.0},{:.0}) valid {} d {:?} mm centre {:?}",
                                sg.index,
                                sg.skeleton_px[0],
                                sg.skeleton_px[1],
                                sg.valid,
                                sg.diameter_m.map(|d| (1e4 * d).round() / 10.0),
                                sg.midpoint_m.map(|m| m.map(|v| (1e4 * v).round() / 10.0))
                            );
                        }
                    }
                    // The depth's curvature along the silhouette's axis and across it (`axis`).
                    if let Ok(g) = girth::measure::skeleton::general_axes(&clean) {
                        let k = |u: [f64; 2]| {
                            girth::measure::axis::curvature(
                                &clean, &f.depth, &f.camera, g.centre, u,
                            )
                            .map_or("-".to_string(), |(k, h)| {
                                format!("κ {k:.1}/m h {:.1} mm κh {:.2}", 1e3 * h, k * h)
                            })
                        };
                        println!(
                            "   silhouette axis ({:.2},{:.2}): {}; other: {}",
                            g.axis[0],
                            g.axis[1],
                            k(g.axis),
                            k(g.other)
                        );
                    }
                    let tips =
                        girth::measure::profile::tip_rays(&clean, &p.skeleton_px, 25, &f.camera);
                    let plain = girth::measure::profile::summarise(&p.segments, tips);
                    let rims = girth::measure::profile::summarise_with(
                        &p.segments,
                        tips,
                        Some((&clean, &f.camera)),
                    );
                    if let (Some(a), Some(b), Some(l)) = (plain, rims, o.length_m) {
                        println!(
                            "   length at the end radius {:+.1} %, with the rims {:+.1} % (truth {:.1} mm)",
                            100.0 * (a.length_m / l - 1.0),
                            100.0 * (b.length_m / l - 1.0),
                            1e3 * l
                        );
                    }
                    if std::env::var_os("ENDS_PROBE").is_some() {
                        probe_ends(&p, &clean, &f, o, &m, tips);
                    }
                    if std::env::var_os("ENDS_SEGS").is_some() {
                        segments_against_truth(&p, &clean, &f, o, &opts);
                    }
                    let sk = &p.skeleton_px;
                    for e in &p.ends {
                        let end = match e.side {
                            girth::measure::Side::Start => sk[0],
                            girth::measure::Side::End => sk[sk.len() - 1],
                        };
                        let inner = match e.side {
                            girth::measure::Side::Start => sk[25.min(sk.len() - 1)],
                            girth::measure::Side::End => sk[sk.len().saturating_sub(26)],
                        };
                        let (dx, dy) = (end[0] - inner[0], end[1] - inner[1]);
                        let l = dx.hypot(dy);
                        let d = [dx / l, dy / l];
                        // The continuation test: where the solid, continued past this end, would
                        // enter the container or be seen (mm), with and without the container.
                        let (p0, p1) = (p.ends[0].point_m, p.ends[p.ends.len() - 1].point_m);
                        let ax = nalgebra::Vector3::from(p1) - nalgebra::Vector3::from(p0);
                        let ax = if e.side == girth::measure::Side::Start {
                            -ax
                        } else {
                            ax
                        };
                        let r = 0.5
                            * match e.side {
                                girth::measure::Side::Start => p.diameters_m.first(),
                                girth::measure::Side::End => p.diameters_m.last(),
                            }
                            .copied()
                            .unwrap_or(0.0);
                        let reach = girth::measure::ends::reach_m(r, p.length_m);
                        let cont = |c: &[girth::container::ContainerBox]| {
                            ax.try_normalize(1e-9).and_then(|a| {
                                girth::measure::ends::continuation(
                                    &clean,
                                    &f.depth,
                                    &f.camera,
                                    &girth::measure::ends::seen_to(
                                        &f.camera,
                                        e.tip_px,
                                        &nalgebra::Vector3::from(e.point_m),
                                        &a,
                                        r,
                                    ),
                                    &a,
                                    r,
                                    reach,
                                    c,
                                )
                            })
                        };
                        println!(
                            "  {:?} {:?} tip ({:.0},{:.0}) d ({:.2},{:.2}); continuation over {:.1} mm stopped at {:?} mm, without the container {:?} mm",
                            e.side,
                            e.state,
                            e.tip_px[0],
                            e.tip_px[1],
                            d[0],
                            d[1],
                            1e3 * reach,
                            cont(&opts.container).map(|s| (1e3 * s).round()),
                            cont(&[]).map(|s| (1e3 * s).round())
                        );
                        if std::env::var_os("ENDS_CONT").is_some() {
                            trace_continuation(&clean, &f, e, d, &ax, r, reach);
                        }
                        // Where the end lies against the container's boxes (floor, walls): the
                        // end point's and the surface just outside the tip's offsets from each
                        // box's faces, mm (negative inside).
                        let outside_box = |q: nalgebra::Point3<f64>| -> String {
                            opts.container
                                .iter()
                                .map(|b| {
                                    let l = b.pose.inverse_transform_point(&q);
                                    let o = (0..3)
                                        .map(|i| l[i].abs() - b.half_extents_m[i])
                                        .fold(f64::NEG_INFINITY, f64::max);
                                    format!("{:.0}", 1e3 * o)
                                })
                                .collect::<Vec<_>>()
                                .join(",")
                        };
                        let px_out = [e.tip_px[0] + 4.0 * d[0], e.tip_px[1] + 4.0 * d[1]];
                        let q_out = f.depth.get_nearest(px_out[0], px_out[1]).and_then(|z| {
                            f.camera.back_project(
                                nalgebra::Point2::new(px_out[0], px_out[1]),
                                f64::from(z),
                            )
                        });
                        println!(
                            "   container offsets: end point [{}], 4 px outside [{}]",
                            outside_box(nalgebra::Point3::from(e.point_m)),
                            q_out.map_or("-".into(), outside_box)
                        );
                        let n = [-d[1], d[0]];
                        for b in [-6.0, -3.0, 0.0, 3.0, 6.0] {
                            let mut line = format!("   b{b:+3.0}:");
                            for k in -6..=14 {
                                let x = e.tip_px[0] + d[0] * k as f64 + n[0] * b;
                                let y = e.tip_px[1] + d[1] * k as f64 + n[1] * b;
                                let z = f.depth.get_nearest(x, y).map_or(0.0, f64::from);
                                let inm = m
                                    .get_pixel_checked(x.round() as u32, y.round() as u32)
                                    .is_some_and(|q| q.0[0] != 0);
                                line += &format!(
                                    " {}{:3.0}",
                                    if inm { '*' } else { ' ' },
                                    1e3 * z - 500.0
                                );
                            }
                            println!("{line}");
                        }
                        let clean = girth::measure::mask::clean(&m, 64).unwrap();
                        let wpx = girth::measure::median_width_px(&p.segments);
                        let (cr, _) = girth::measure::ends::crossings(
                            &clean,
                            &f.depth,
                            e.tip_px,
                            d,
                            wpx,
                            0.5 * girth::measure::skeleton::skeleton_length_px(sk),
                        );
                        let mut line = format!("   w {wpx:.0}px:");
                        for c in &cr {
                            line += &format!(
                                " [{:+.0} {} {} {:?}/{:?}{}]",
                                c.offset_px,
                                c.z_in.map_or("-".into(), |z| format!("{:.0}", 1e3 * z)),
                                c.z_out.map_or("-".into(), |z| format!("{:.0}", 1e3 * z)),
                                c.gap_px[0],
                                c.gap_px[1],
                                match c.nearer() {
                                    Some(true) => "N",
                                    Some(false) => "",
                                    None => "?",
                                }
                            );
                        }
                        println!(
                            "{}",
                            line.replace("Some(", "")
                                .replace(")", "")
                                .replace("None", "_")
                        );
                        let mut ids = String::from("   ids:");
                        for k in [-4, 0, 3, 6, 10, 14, 20] {
                            let x = e.tip_px[0] + d[0] * k as f64;
                            let y = e.tip_px[1] + d[1] * k as f64;
                            ids += &format!(" {k}:{}", id_at(x.round() as i64, y.round() as i64));
                        }
                        println!("{ids}");
                    }
                }
            }
        }
    }
}

/// How deep boundary samples near `tip` lie inside the image of the circle (centre `c`, axis `u`,
/// radius `r`): the deepest, px, and the deepest less each sample's edge's sagitta estimate
/// (`L α / 8`, `α` the mean turning at the edge's two vertices).
/// How deep the pixel centres outside the mask lie inside the image of the circle of radius `r`
/// about `c` in the plane normal to `u`, px (negative: none inside): the cleaned mask's and the
/// mask as given's (`-inf` without it).
fn pixel_crossing(
    clean: &girth::measure::mask::CleanMask,
    raw: Option<&image::GrayImage>,
    camera: &girth::camera::Camera,
    c: nalgebra::Vector3<f64>,
    u: nalgebra::Vector3<f64>,
    r: f64,
) -> (f64, f64) {
    let img = circle_image(camera, c, u, r, 720);
    let depth_in = |q: [f64; 2]| depth_inside(&img, q);
    let (lo, hi) = img.iter().fold(
        ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]),
        |(lo, hi), q| {
            (
                [lo[0].min(q[0]), lo[1].min(q[1])],
                [hi[0].max(q[0]), hi[1].max(q[1])],
            )
        },
    );
    let (mut worst_clean, mut worst_raw) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
    for y in lo[1].floor() as i64..=hi[1].ceil() as i64 {
        for x in lo[0].floor() as i64..=hi[0].ceil() as i64 {
            let d = depth_in([x as f64, y as f64]);
            if !clean.contains(x, y) {
                worst_clean = worst_clean.max(d);
            }
            let in_raw = raw.is_some_and(|m| {
                x >= 0
                    && y >= 0
                    && (x as u32) < m.width()
                    && (y as u32) < m.height()
                    && m.get_pixel(x as u32, y as u32).0[0] != 0
            });
            if raw.is_some() && !in_raw {
                worst_raw = worst_raw.max(d);
            }
        }
    }
    (worst_clean, worst_raw)
}

/// The image of the circle of radius `r` about `c` in the plane normal to `u`, `n` points (px),
/// turned to a positive shoelace area (as [`depth_inside`] takes it).
fn circle_image(
    camera: &girth::camera::Camera,
    c: nalgebra::Vector3<f64>,
    u: nalgebra::Vector3<f64>,
    r: f64,
    n: usize,
) -> Vec<[f64; 2]> {
    let x = if u.x.abs() < 0.9 {
        nalgebra::Vector3::x()
    } else {
        nalgebra::Vector3::y()
    };
    let e1 = u.cross(&x).normalize();
    let e2 = u.cross(&e1);
    let mut img: Vec<[f64; 2]> = (0..n)
        .filter_map(|k| {
            let a = k as f64 * std::f64::consts::TAU / n as f64;
            camera
                .project(&nalgebra::Point3::from(
                    c + (e1 * a.cos() + e2 * a.sin()) * r,
                ))
                .map(|p| [p.x, p.y])
        })
        .collect();
    let m = img.len();
    let area: f64 = (0..m)
        .map(|k| {
            let (p0, p1) = (img[k], img[(k + 1) % m]);
            p0[0] * p1[1] - p1[0] * p0[1]
        })
        .sum();
    if area < 0.0 {
        img.reverse();
    }
    img
}

/// How far `q` lies inside the convex polygon `img` of positive area ([`circle_image`]), px
/// (negative outside).
fn depth_inside(img: &[[f64; 2]], q: [f64; 2]) -> f64 {
    let n = img.len();
    (0..n)
        .map(|k| {
            let (p0, p1) = (img[k], img[(k + 1) % n]);
            let (ex, ey) = (p1[0] - p0[0], p1[1] - p0[1]);
            let l = ex.hypot(ey).max(1e-12);
            let (nx, ny) = (-ey / l, ex / l);
            nx * q[0] + ny * q[1] - (nx * p0[0] + ny * p0[1])
        })
        .fold(f64::INFINITY, f64::min)
}

fn rim_crossing(
    clean: &girth::measure::mask::CleanMask,
    camera: &girth::camera::Camera,
    c: nalgebra::Vector3<f64>,
    u: nalgebra::Vector3<f64>,
    r: f64,
    tip: [f64; 2],
) -> (f64, f64) {
    let img = circle_image(camera, c, u, r, 64);
    let depth_in = |q: [f64; 2]| depth_inside(&img, q);
    let poly = &clean.polygon;
    let n = poly.len();
    let reach = 1.5 * clean.inscribed_diameter_px + 2.0;
    let turn = |i: usize| {
        let (a, b, c) = (poly[(i + n - 1) % n], poly[i], poly[(i + 1) % n]);
        let (d1, d2) = ([b[0] - a[0], b[1] - a[1]], [c[0] - b[0], c[1] - b[1]]);
        (d1[0] * d2[1] - d1[1] * d2[0])
            .atan2(d1[0] * d2[0] + d1[1] * d2[1])
            .abs()
    };
    let (mut worst, mut worst_less) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
    for i in 0..n {
        let (p, q) = (poly[i], poly[(i + 1) % n]);
        let near = |a: [f64; 2]| (a[0] - tip[0]).hypot(a[1] - tip[1]) <= reach;
        if !near(p) && !near(q) {
            continue;
        }
        let len = (q[0] - p[0]).hypot(q[1] - p[1]);
        let sag = len * turn(i).min(turn((i + 1) % n)) / 8.0;
        let m = (len / 0.5).ceil().max(1.0) as usize;
        for k in 0..m {
            let f = k as f64 / m as f64;
            let s = [p[0] + (q[0] - p[0]) * f, p[1] + (q[1] - p[1]) * f];
            let d = depth_in(s);
            if d > worst && std::env::var_os("ENDS_WHERE").is_some() {
                eprintln!(
                    "      worst so far {d:.2} px at ({:.1},{:.1}), tip ({:.1},{:.1}), sag {sag:.2}",
                    s[0], s[1], tip[0], tip[1]
                );
            }
            worst = worst.max(d);
            worst_less = worst_less.max(d - sag);
        }
    }
    (worst, worst_less)
}

/// `ENDS_CONT`: the continuation test's steps at an end ([`girth::measure::ends::continuation`]
/// without the container): per step, the distance past where the solid is seen, the front
/// point's pixel, its depth and the depth map's there, and what the step says.
fn trace_continuation(
    clean: &girth::measure::mask::CleanMask,
    f: &girth::io::clubs::Frame,
    e: &girth::measure::End,
    d: [f64; 2],
    ax: &nalgebra::Vector3<f64>,
    r: f64,
    reach: f64,
) {
    use nalgebra::{Point3, Vector3};
    let Some(a) = ax.try_normalize(1e-9) else {
        return;
    };
    let start =
        girth::measure::ends::seen_to(&f.camera, e.tip_px, &Vector3::from(e.point_m), &a, r);
    println!(
        "   continuation from {:.1} mm past the measured end, radius {:.1} mm, reach {:.1} mm, axis out ({:.2},{:.2},{:.2}):",
        1e3 * (start - Vector3::from(e.point_m)).dot(&a),
        1e3 * r,
        1e3 * reach,
        a.x,
        a.y,
        a.z
    );
    let steps = (reach / 0.001).ceil().clamp(1.0, 400.0) as usize;
    for i in 1..=steps {
        let s = reach * i as f64 / steps as f64;
        let q = start + a * s;
        let toward = -q;
        let front = (toward - a * toward.dot(&a))
            .try_normalize(1e-9)
            .map_or(q, |u| q + u * r);
        let Some(px) = f.camera.project(&Point3::from(front)) else {
            return;
        };
        let z = f.depth.get_nearest(px.x, px.y).map(f64::from);
        let own = clean.contains_f(px.x, px.y);
        let says = if own {
            "own mask"
        } else {
            match z {
                None => "no depth",
                Some(z) if z > front.z + (0.01 * front.z).max(0.005) => "farther: stop",
                Some(_) => "nearer or level",
            }
        };
        let pq = f.camera.project(&Point3::from(q));
        // The front's pixel from the tip: along the tip's outward direction, and across it.
        let (dx, dy) = (px.x - e.tip_px[0], px.y - e.tip_px[1]);
        let (along, across) = (dx * d[0] + dy * d[1], dy * d[0] - dx * d[1]);
        println!(
            "     {:.1} mm: axis at ({:.1},{:.1}) z {:.1} mm, front ({:.1},{:.1}; {along:+.1} along the tip, {across:+.1} across) z {:.1} mm, depth map {}: {says}",
            1e3 * s,
            pq.map_or(f64::NAN, |p| p.x),
            pq.map_or(f64::NAN, |p| p.y),
            1e3 * q.z,
            px.x,
            px.y,
            1e3 * front.z,
            z.map_or("-".into(), |z| format!("{:.1} mm", 1e3 * z))
        );
        if says == "farther: stop" && std::env::var_os("ENDS_CONT_ALL").is_none() {
            return;
        }
    }
}

/// `ENDS_BOX`: a box's fit against the truth: per fitted axis, its angle to the nearest true
/// axis, the fitted span (centre ± extent / 2 along it) against the true box's projection on it,
/// mm, and the errors at each side (`near`: the side towards the camera).
fn probe_box(
    f: &girth::io::clubs::Frame,
    m: &image::GrayImage,
    o: &girth::io::truth::ObjectTruth,
    scene: &str,
) {
    use nalgebra::Vector3;
    let Ok(clean) = girth::measure::mask::clean(m, 64) else {
        return;
    };
    let fit = girth::measure::cuboid::examine(&clean, &f.depth, &f.camera);
    println!(
        "== {scene} {} box visible {:.2}: {}",
        o.label,
        o.visible_fraction,
        match &fit {
            Ok(c) => format!(
                "{} faces, planar {:.3}, rectangular {:.3}",
                c.faces, c.planar_fraction, c.rectangularity
            ),
            Err(e) => format!("not a box: {e:?}"),
        }
    );
    let Ok(c) = fit else { return };
    let half = [
        o.params["width_m"] / 2.0,
        o.params["depth_m"] / 2.0,
        o.params["height_m"] / 2.0,
    ];
    let iso = o.pose_cam.to_iso();
    let t = iso.translation.vector;
    let cols: Vec<Vector3<f64>> = (0..3)
        .map(|i| iso.rotation * Vector3::ith(i, 1.0))
        .collect();
    // The silhouette lifted onto the true box's front-facing faces (as `cuboid` lifts it onto
    // the fitted ones): the span along each true axis against the true extent.
    {
        let faces: Vec<(Vector3<f64>, f64, usize)> = (0..6)
            .map(|q| {
                let (i, sgn) = (q / 2, if q % 2 == 0 { 1.0 } else { -1.0 });
                let n = cols[i] * sgn;
                (n, n.dot(&t) + half[i], i)
            })
            .filter(|(n, c, _)| *c > 0.0 || n.dot(&t) < 0.0)
            .collect();
        for (n, c, i) in &faces {
            if n.dot(&t) < 0.0 {
                println!(
                    "   true face {i}: n [{:.4} {:.4} {:.4}] c {:.2} mm",
                    -n.x,
                    -n.y,
                    -n.z,
                    -1e3 * c
                );
            }
        }
        // The depth map against the true box, per face its rays enter through: the median
        // and mean of (measured − true) depth, and that along the face's normal.
        {
            let inv = iso.inverse();
            let mut per: Vec<Vec<(f64, f64)>> = vec![Vec::new(); 6];
            for (x, y, q) in m.enumerate_pixels() {
                if q.0[0] == 0 {
                    continue;
                }
                let Some(z) = f.depth.get(i64::from(x), i64::from(y)) else {
                    continue;
                };
                let Some(ray) = f
                    .camera
                    .ray(nalgebra::Point2::new(f64::from(x), f64::from(y)))
                else {
                    continue;
                };
                let o = inv * nalgebra::Point3::origin();
                let d = inv * ray.into_inner();
                let (mut t0, mut t1, mut face) = (f64::NEG_INFINITY, f64::INFINITY, 0usize);
                for k in 0..3 {
                    if d[k].abs() < 1e-15 {
                        continue;
                    }
                    let (a, b) = ((-half[k] - o[k]) / d[k], (half[k] - o[k]) / d[k]);
                    if a.min(b) > t0 {
                        t0 = a.min(b);
                        face = 2 * k + usize::from(a < b);
                    }
                    t1 = t1.min(a.max(b));
                }
                if t0 > t1 || t0 <= 0.0 {
                    continue;
                }
                let zt = ray.z * t0;
                let n = cols[face / 2];
                per[face].push((
                    f64::from(z) - zt,
                    (f64::from(z) - zt) / ray.z * ray.dot(&n).abs(),
                ));
            }
            for (k, v) in per.iter_mut().enumerate() {
                if v.len() < 20 {
                    continue;
                }
                let mut a: Vec<f64> = v.iter().map(|q| q.0).collect();
                a.sort_by(f64::total_cmp);
                let mut b: Vec<f64> = v.iter().map(|q| q.1).collect();
                b.sort_by(f64::total_cmp);
                let mean = b.iter().sum::<f64>() / b.len() as f64;
                println!(
                    "   depth on true face {} ({} px): median {:+.2} mm along the ray, along its normal median {:+.2} mean {:+.2} mm",
                    k / 2,
                    v.len(),
                    1e3 * a[a.len() / 2],
                    1e3 * b[b.len() / 2],
                    1e3 * mean
                );
            }
        }
        if std::env::var_os("BOX_CORNERS").is_some() {
            let c: Vec<String> = (0..8)
                .map(|i| {
                    let sg = |b: usize| if i & (1 << b) != 0 { 1.0 } else { -1.0 };
                    let p = t
                        + cols[0] * sg(0) * half[0]
                        + cols[1] * sg(1) * half[1]
                        + cols[2] * sg(2) * half[2];
                    format!("{:.3},{:.3},{:.3}", 1e3 * p.x, 1e3 * p.y, 1e3 * p.z)
                })
                .collect();
            println!("   CORNERS {}", c.join(" "));
        }
        let poly = &clean.polygon;
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for i in 0..poly.len() {
            let (p, r) = (poly[i], poly[(i + 1) % poly.len()]);
            let n = ((r[0] - p[0]).hypot(r[1] - p[1]) / 0.5).ceil().max(1.0) as usize;
            for k in 0..n {
                let fr = k as f64 / n as f64;
                let px =
                    nalgebra::Point2::new(p[0] + (r[0] - p[0]) * fr, p[1] + (r[1] - p[1]) * fr);
                let Some(ray) = f.camera.ray(px) else {
                    continue;
                };
                let best = faces
                    .iter()
                    .filter_map(|(nrm, c, i)| {
                        let d = nrm.dot(&ray);
                        (d < -1e-6).then(|| (*i, c / d))
                    })
                    .filter(|(_, tt)| *tt > 0.0)
                    .max_by(|a, b| a.1.total_cmp(&b.1));
                if let Some((fi, tt)) = best {
                    let q = ray.into_inner() * tt - t;
                    for j in 0..3 {
                        if j != fi {
                            lo[j] = lo[j].min(q.dot(&cols[j]));
                            hi[j] = hi[j].max(q.dot(&cols[j]));
                        }
                    }
                }
            }
        }
        println!(
            "   the silhouette on the true faces, per true axis: {}",
            (0..3)
                .map(|j| format!(
                    "{j}: lo {:+.1} hi {:+.1} mm",
                    1e3 * (-half[j] - lo[j]),
                    1e3 * (hi[j] - half[j])
                ))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    for k in 0..3 {
        let a = c.axis(k).into_inner();
        let j = (0..3)
            .max_by(|&i, &j| cols[i].dot(&a).abs().total_cmp(&cols[j].dot(&a).abs()))
            .unwrap();
        let ang = cols[j].dot(&a).abs().min(1.0).acos().to_degrees();
        let tc = t.dot(&a);
        let th: f64 = (0..3).map(|i| half[i] * cols[i].dot(&a).abs()).sum();
        let mc = c.centre().coords.dot(&a);
        // Which side of the span is nearer the camera: the axis points along +a, the camera at
        // the origin, so the side nearer the camera is the one at smaller |depth|: lo when a
        // points away from the camera (a · centre > 0).
        let away = a.dot(&t) > 0.0;
        match c.extents_m[k] {
            Some(e) => {
                let (lo, hi) = (mc - e / 2.0, mc + e / 2.0);
                let (dlo, dhi) = (1e3 * (lo - (tc - th)), 1e3 * (hi - (tc + th)));
                println!(
                    "   axis {k} ({ang:.1} deg off true {j}, {:.1} deg to the view): {:.1} / {:.1} mm ({:+.1} %), lo {:+.1} mm hi {:+.1} mm ({} side near)",
                    a.dot(&t.normalize()).abs().min(1.0).acos().to_degrees(),
                    1e3 * e,
                    2e3 * half[j],
                    100.0 * (e / (2.0 * half[j]) - 1.0),
                    -dlo,
                    dhi,
                    if away { "lo" } else { "hi" }
                );
            }
            None => println!(
                "   axis {k} ({ang:.1} deg off true {j}): unseen (true {:.1} mm; unseen extent {:?})",
                2e3 * half[j],
                c.unseen_extent_m.map(|x| 1e3 * x)
            ),
        }
    }
}
