//! How well girth tells a hidden end from a seen one on generated scenes (README, "Ends"):
//!
//! ```sh
//! target/release/girth scene generate --scenes 8 --seed 9300 --out /tmp/ends
//! cargo run --release --example ends_study -- /tmp/ends [OVERLAY_DIR] [-v] [--no-container]
//! ```
//!
//! The tote's walls and floor come from the truth, as `girth grasp` has them on generated scenes;
//! `--no-container` measures without them, as on a real frame.
//!
//! With `OVERLAY_DIR`, the measuring overlay of every object with a hidden end, of every
//! fully visible one whose length is off by more than 2 %, and of every partly visible one more
//! than 5 % short without a hidden end, is written there.
//!
//! Every lying solid of revolution (a can, spray can, bottle, marker, cup…: the kinds whose truth
//! has a length and an axis, balls aside; axis at least 50° from the line of sight, at least 20 %
//! visible) is measured on its true instance mask and
//! the registered depth. Partly visible (visible fraction < 0.98) objects that measure more than
//! 5 % short should have a hidden end flagged; fully visible ones (≥ 0.98, mask off the border)
//! should not, and should keep their length within 2 %. With `-v`, each fully visible one's
//! ends against the truth, and at the end their errors by kind and by whether the end faces the
//! camera.

use std::path::Path;

use girth::container::container_from_truth;
use girth::io::clubs::{CalibrationSource, instance_mask, list_scenes, load_frame, load_instances};
use girth::measure::{EndState, MeasureOptions, measure};

fn axis_to_ray_deg(t: [f64; 3], a: [f64; 3], l: f64) -> f64 {
    let c = [0, 1, 2].map(|i| t[i] + a[i] * l / 2.0);
    let n = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
    ((a[0] * c[0] + a[1] * c[1] + a[2] * c[2]) / n)
        .abs()
        .acos()
        .to_degrees()
}

/// For an object more than 5 % short with no hidden end (`--misses`): per measured end, what the
/// depth jump alone says (the lines with depth both sides, those nearer, and the verdict before
/// the continuation test), where the continuation test stops, how far the truth goes on past
/// the measured end (mm along the true axis), and what covers the truth's hidden part there:
/// the instance over the point of the true surface nearest the camera half-way along it (a
/// neighbour, the background `bg`: the tote's wall or floor, or `off` the image), with the true
/// surface's depth there and the depth map's.
#[allow(clippy::too_many_arguments)]
fn explain_miss(
    f: &girth::io::clubs::Frame,
    inst: &image::ImageBuffer<image::Luma<u16>, Vec<u16>>,
    truth: &girth::io::truth::Truth,
    o: &girth::io::truth::ObjectTruth,
    m: &image::GrayImage,
    p: &girth::measure::Profile,
    opts: &MeasureOptions,
) {
    use girth::measure::ends;
    use nalgebra::{Point3, Vector3};
    let (Some(l), Some(a)) = (o.length_m, o.axis_cam) else {
        return;
    };
    let Ok(clean) = girth::measure::mask::clean(m, opts.min_area_px) else {
        return;
    };
    let a = Vector3::from(a);
    let t0 = Vector3::from(o.pose_cam.t_m);
    let t1 = t0 + a * l;
    let radius_at = |s: f64| {
        o.diameter_profile.as_ref().map_or(0.0, |q| {
            let i = q.s_m.partition_point(|&x| x <= s).clamp(1, q.s_m.len() - 1);
            0.5 * q.diameter_m[i.min(q.diameter_m.len() - 1)]
        })
    };
    let width_px = girth::measure::median_width_px(&p.segments);
    let back_px = 0.5 * girth::measure::skeleton::skeleton_length_px(&p.skeleton_px);
    let (e0, e1) = (
        Vector3::from(p.ends[0].point_m),
        Vector3::from(p.ends[p.ends.len() - 1].point_m),
    );
    let axis = (e1 - e0).try_normalize(1e-9);
    let name = |id: u16| -> String {
        if id == 0 {
            return "bg".into();
        }
        truth
            .objects
            .iter()
            .find(|q| q.id == id)
            .map_or(format!("#{id}"), |q| q.label.clone())
    };
    let (w, h) = (f64::from(f.depth.width()), f64::from(f.depth.height()));
    {
        use imageproc::region_labelling::{Connectivity, connected_components};
        let labels = connected_components(m, Connectivity::Eight, image::Luma([0u8]));
        let mut area = std::collections::BTreeMap::<u32, usize>::new();
        for q in labels.pixels() {
            if q.0[0] != 0 {
                *area.entry(q.0[0]).or_default() += 1;
            }
        }
        let mut a: Vec<usize> = area.into_values().collect();
        a.sort_unstable_by(|x, y| y.cmp(x));
        println!("    mask parts (px): {a:?}");
    }
    for (k, e) in p.ends.iter().enumerate() {
        let Some((tip_px, d)) = ends::tip(&clean, &p.skeleton_px, e.side, opts.window) else {
            continue;
        };
        let axis_out = axis.map(|x| if k == 0 { -x } else { x });
        let raw = ends::state_at(
            &clean, &f.depth, &f.camera, tip_px, d, width_px, back_px, axis_out,
        );
        let ahead = ends::mask_ahead_px(&clean, m, tip_px, d, width_px);
        let (lines, _) = ends::crossings(&clean, &f.depth, tip_px, d, width_px, back_px);
        let (mut pairs, mut nearer, mut shadow, mut side) = (0, 0, 0, 0);
        for c in &lines {
            let Some(n) = c.nearer() else { continue };
            pairs += 1;
            if n {
                nearer += 1;
                shadow += usize::from(c.beyond_shadow());
                side += usize::from(axis_out.is_some_and(|x| c.side_rising(&f.camera, &x)));
            }
        }
        let r = 0.5
            * if k == 0 {
                p.diameters_m.first()
            } else {
                p.diameters_m.last()
            }
            .copied()
            .unwrap_or(0.0);
        let cont = axis_out.and_then(|x| {
            ends::continuation(
                &clean,
                &f.depth,
                &f.camera,
                &ends::seen_to(&f.camera, tip_px, &Vector3::from(e.point_m), &x, r),
                &x,
                r,
                ends::reach_m(r, p.length_m),
                &opts.container,
            )
        });
        // The truth's end nearer this measured end, and how far past it the truth goes on.
        let q = Vector3::from(e.point_m);
        let (s_meas, truth_end_is_0) = {
            let s = (q - t0).dot(&a);
            (s, (q - t0).norm() < (q - t1).norm())
        };
        let gap = if truth_end_is_0 { s_meas } else { l - s_meas };
        // Half-way along the hidden part: the true surface's point nearest the camera.
        let s_mid = if truth_end_is_0 {
            0.5 * s_meas
        } else {
            0.5 * (s_meas + l)
        };
        let c = t0 + a * s_mid.clamp(0.0, l);
        let toward = -c;
        let fr = (toward - a * toward.dot(&a))
            .try_normalize(1e-9)
            .map_or(c, |u| c + u * radius_at(s_mid));
        let cover = f
            .camera
            .project(&Point3::from(fr))
            .map_or("?".into(), |px| {
                if px.x < -0.5 || px.y < -0.5 || px.x >= w - 0.5 || px.y >= h - 0.5 {
                    return "off".into();
                }
                let id = inst.get_pixel(px.x.round() as u32, px.y.round() as u32).0[0];
                let kept = clean.contains_f(px.x, px.y);
                let z = f.depth.get_nearest(px.x, px.y).map(f64::from);
                let dist_border = px.x.min(px.y).min(w - px.x).min(h - px.y);
                format!(
                    "{} at ({:.0},{:.0}) {:.0} px from the border, truth z {:.1} mm, depth map {}",
                    if id == o.id {
                        format!(
                            "itself ({})",
                            if kept {
                                "in the cleaned mask"
                            } else {
                                "another part of the mask"
                            }
                        )
                    } else {
                        name(id)
                    },
                    px.x,
                    px.y,
                    dist_border,
                    1e3 * fr.z,
                    z.map_or("-".into(), |z| format!("{:.1} mm", 1e3 * z))
                )
            });
        println!(
            "    {:?} {:?}: raw {:?}, mask ahead {ahead} px, {nearer}/{pairs} lines nearer ({shadow} past a shadow band, {side} side rising), continuation stopped at {:?} mm; truth goes on {:.1} mm; hidden part under {cover}",
            e.side,
            e.state,
            raw,
            cont.map(|s| (1e3 * s).round()),
            1e3 * gap
        );
    }
}

fn main() {
    let root = std::env::args()
        .nth(1)
        .expect("usage: ends_study DATASET_DIR [OVERLAY_DIR]");
    let overlays = std::env::args()
        .nth(2)
        .filter(|a| !a.starts_with('-'))
        .map(std::path::PathBuf::from);
    let verbose = std::env::args().any(|a| a == "-v");
    // `--axes`: every lying solid's axis from its depth's normals against the truth.
    let axes = std::env::args().any(|a| a == "--axes");
    // `--misses`: for each partly visible object > 5 % short without a hidden end, why.
    let misses = std::env::args().any(|a| a == "--misses");
    // The tote's walls and floor from the truth, as `girth grasp` has them on generated scenes
    // (`--no-container`: without them, as on a real frame).
    let with_container = !std::env::args().any(|a| a == "--no-container");
    let (mut short, mut short_flagged) = (0usize, 0usize);
    let (mut whole, mut whole_flagged, mut whole_within_2) = (0usize, 0usize, 0usize);
    // Fully visible ones with no end flagged, and of those within 2 %.
    let (mut whole_seen, mut whole_seen_within_2) = (0usize, 0usize);
    // With `-v`: each fully visible solid's end errors (mm, outward positive) by kind and by
    // whether the end faces the camera.
    let mut end_errors: std::collections::BTreeMap<(String, &str), Vec<f64>> =
        std::collections::BTreeMap::new();
    let mut partly_ok = 0usize;
    let (mut balls, mut balls_sphere, mut balls_within_3) = (0usize, 0usize, 0usize);
    let (mut others, mut others_sphere) = (0usize, 0usize);
    // Boxes: called boxes; fully visible ones' seen extents within 5 %; others called boxes.
    let (mut boxes, mut boxes_box, mut boxes_whole, mut boxes_whole_ok) = (0, 0, 0, 0);
    let (mut extents_seen, mut extents_ok, mut worst_extent) = (0usize, 0usize, 0.0f64);
    let mut others_box = 0usize;
    // Segments within one diameter of an end whose face points at the camera.
    let (mut facing_segs, mut facing_wide, mut facing_left_out) = (0usize, 0usize, 0usize);
    // Objects measured across their axis (the measured axis more than 30° from the true one):
    // their segments are not sections, so they are counted apart.
    let (mut across, mut across_segs, mut across_wide) = (0usize, 0usize, 0usize);
    let mut worst_facing = 0.0f64;
    // The same against the truth over each section's axial span.
    let (mut facing_wide_span, mut worst_facing_span) = (0usize, 0.0f64);
    for s in list_scenes(Path::new(&root)).expect("a Clubs-style folder") {
        for sf in s.sensors {
            for ts in &sf.timestamps {
                let f = load_frame(&sf.dir, ts, &CalibrationSource::Presets).unwrap();
                let inst =
                    load_instances(&f.paths.instances, f.depth.width(), f.depth.height()).unwrap();
                let truth = f.truth.clone().unwrap();
                let opts = MeasureOptions {
                    container: if with_container {
                        container_from_truth(&truth)
                    } else {
                        Vec::new()
                    },
                    ..MeasureOptions::default()
                };
                for o in truth.objects.clone() {
                    if o.visible_fraction >= 0.5 {
                        let m = instance_mask(&inst, o.id);
                        let measured = measure(&m, &f.depth, &f.camera, &opts);
                        if let Err(e) = &measured {
                            // Not measured at all: a ball counts as not called a sphere.
                            balls += usize::from(o.kind == "ball");
                            println!(
                                "{}/{ts} {:<18} {:<6} visible {:.2} not measured: {e}",
                                s.name, o.label, o.kind, o.visible_fraction
                            );
                        }
                        if let Ok(p) = measured {
                            let is_sphere = p.shape == girth::measure::ShapeModel::Sphere;
                            if o.kind == "ball" {
                                balls += 1;
                                let d_true = o.length_m.unwrap_or(f64::NAN);
                                let e =
                                    p.diameters_m.first().map_or(f64::NAN, |d| d / d_true - 1.0);
                                if is_sphere {
                                    balls_sphere += 1;
                                    balls_within_3 += usize::from(e.abs() <= 0.03);
                                }
                                println!(
                                    "{}/{ts} {:<18} ball   visible {:.2} shape {:?} diameter {:+.1} %",
                                    s.name,
                                    o.label,
                                    o.visible_fraction,
                                    p.shape,
                                    100.0 * e
                                );
                            } else if o.kind.ends_with("_box") {
                                boxes += 1;
                                let is_box = p.shape == girth::measure::ShapeModel::Box;
                                boxes_box += usize::from(is_box);
                                // Fully visible: not hidden, and not cut by the image border
                                // (as the lying solids below), where the extent along the
                                // border's side is not seen.
                                let (w, h) = m.dimensions();
                                let cut = m.enumerate_pixels().any(|(x, y, q)| {
                                    q.0[0] != 0 && (x == 0 || y == 0 || x == w - 1 || y == h - 1)
                                });
                                let whole = o.visible_fraction >= 0.98 && !cut;
                                boxes_whole += usize::from(whole);
                                let mut line = String::new();
                                let mut all_ok = is_box;
                                if let Some(c) = p.cuboid.as_ref().filter(|_| is_box) {
                                    // Truth: the mesh's x, y, z half extents are width/2,
                                    // depth/2, height/2 in the object's frame.
                                    let dims = [
                                        o.params["width_m"],
                                        o.params["depth_m"],
                                        o.params["height_m"],
                                    ];
                                    let rot = o.pose_cam.to_iso().rotation;
                                    for k in 0..3 {
                                        let Some(e) = c.extents_m[k] else { continue };
                                        let a = c.axis(k);
                                        let j = (0..3)
                                            .max_by(|&i, &j| {
                                                let d = |i: usize| {
                                                    (rot * nalgebra::Vector3::ith(i, 1.0))
                                                        .dot(&a)
                                                        .abs()
                                                };
                                                d(i).total_cmp(&d(j))
                                            })
                                            .unwrap();
                                        let err = e / dims[j] - 1.0;
                                        line += &format!(" {:.1}/{:.1}", 1e3 * e, 1e3 * dims[j]);
                                        if whole {
                                            extents_seen += 1;
                                            extents_ok += usize::from(err.abs() <= 0.05);
                                            worst_extent = worst_extent.max(err.abs());
                                            all_ok &= err.abs() <= 0.05;
                                        }
                                    }
                                }
                                boxes_whole_ok += usize::from(whole && all_ok);
                                println!(
                                    "{}/{ts} {:<18} box    visible {:.2}{} shape {:?} extents mm{line}",
                                    s.name,
                                    o.label,
                                    o.visible_fraction,
                                    if cut { " (cut by the border)" } else { "" },
                                    p.shape
                                );
                            } else {
                                others += 1;
                                others_sphere += usize::from(is_sphere);
                                let is_box = p.shape == girth::measure::ShapeModel::Box;
                                others_box += usize::from(is_box);
                                if is_box {
                                    println!("{}/{ts} {:<18} called a box", s.name, o.label);
                                }
                                if is_sphere {
                                    println!("{}/{ts} {:<18} called a sphere", s.name, o.label);
                                }
                            }
                        }
                    }
                    let (Some(l), Some(a)) = (o.length_m, o.axis_cam) else {
                        continue;
                    };
                    // A ball has no axis to lie along: its "length" is a diameter.
                    if o.kind == "ball"
                        || axis_to_ray_deg(o.pose_cam.t_m, a, l) < 50.0
                        || o.visible_fraction < 0.2
                    {
                        continue;
                    }
                    let m = instance_mask(&inst, o.id);
                    let Ok(p) = measure(&m, &f.depth, &f.camera, &opts) else {
                        continue;
                    };
                    // The measured axis (between the two measured ends) against the true one.
                    let off_axis_deg = (p.ends.len() == 2)
                        .then(|| {
                            let (e0, e1) = (p.ends[0].point_m, p.ends[1].point_m);
                            let v = [e1[0] - e0[0], e1[1] - e0[1], e1[2] - e0[2]];
                            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                            ((v[0] * a[0] + v[1] * a[1] + v[2] * a[2]) / n)
                                .abs()
                                .min(1.0)
                                .acos()
                                .to_degrees()
                        })
                        .filter(|d| d.is_finite());
                    if let Some(prof) = &o.diameter_profile {
                        let t = o.pose_cam.t_m;
                        let dot =
                            |u: [f64; 3], v: [f64; 3]| u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
                        let d_at = |x: f64| {
                            let i = prof
                                .s_m
                                .partition_point(|&q| q <= x)
                                .clamp(1, prof.s_m.len() - 1);
                            let (s0, s1) = (prof.s_m[i - 1], prof.s_m[i]);
                            let (d0, d1) = (prof.diameter_m[i - 1], prof.diameter_m[i]);
                            if s1 > s0 {
                                d0 + (d1 - d0) * ((x - s0) / (s1 - s0)).clamp(0.0, 1.0)
                            } else {
                                d1
                            }
                        };
                        let d_body = prof.diameter_m.iter().copied().fold(0.0, f64::max);
                        let end1 = [t[0] + a[0] * l, t[1] + a[1] * l, t[2] + a[2] * l];
                        // An end faces the camera when its outward normal points towards it.
                        let faces = [dot(a, t) > 0.0, -dot(a, end1) > 0.0];
                        let is_across = off_axis_deg.is_some_and(|d| d > 30.0);
                        across += usize::from(is_across);
                        for sg in &p.segments {
                            let near_end =
                                |x: f64| (x < d_body && faces[0]) || (x > l - d_body && faces[1]);
                            if p.ends
                                .iter()
                                .any(|e| e.end_face_segments.contains(&sg.index))
                            {
                                facing_left_out += 1;
                                continue;
                            }
                            let (Some(m), Some(dm)) = (sg.midpoint_m, sg.diameter_m) else {
                                continue;
                            };
                            let x = dot([m[0] - t[0], m[1] - t[1], m[2] - t[2]], a);
                            if !near_end(x) || !(0.0..=l).contains(&x) {
                                continue;
                            }
                            let e = dm / d_at(x) - 1.0;
                            // The section is the viewing plane through the segment's two
                            // silhouette rays; tilted to the axis by β it cuts the body over
                            // `x ± r tan β`, and its rays graze the surface anywhere in that
                            // span, so the truth there is the profile's widest over it.
                            let ray = |q: [f64; 2]| {
                                f.camera
                                    .ray(nalgebra::Point2::new(q[0], q[1]))
                                    .map(|r| r.into_inner())
                            };
                            let span_m = ray(sg.p1).zip(ray(sg.p2)).map_or(0.0, |(r1, r2)| {
                                let n = r1.cross(&r2).normalize();
                                let c = (n.x * a[0] + n.y * a[1] + n.z * a[2]).abs();
                                0.5 * dm * (1.0 - c * c).max(0.0).sqrt() / c.max(1e-9)
                            });
                            let d_span = (0..=20)
                                .map(|i| d_at(x - span_m + 2.0 * span_m * i as f64 / 20.0))
                                .fold(0.0, f64::max);
                            let e_span = dm / d_span - 1.0;
                            if is_across {
                                across_segs += 1;
                                across_wide += usize::from(e > 0.03);
                                continue;
                            }
                            facing_segs += 1;
                            if e > 0.03 || e_span > 0.03 {
                                // The true end it is next to: its facing angle (outward normal
                                // to the line of sight), the measured end nearest it, that end's
                                // state and end-face segments, and the segment's rank among the
                                // valid ones from that end.
                                let k_end = usize::from(
                                    x >= l - d_body && faces[1] && !(x < d_body && faces[0]),
                                );
                                let (q, nrm) = if k_end == 0 {
                                    (t, [-a[0], -a[1], -a[2]])
                                } else {
                                    (end1, a)
                                };
                                let qn = dot(q, q).sqrt();
                                let facing_deg =
                                    (-dot(nrm, q) / qn).clamp(-1.0, 1.0).acos().to_degrees();
                                let me = p.ends.iter().min_by(|e1, e2| {
                                    let d = |e: &girth::measure::End| {
                                        let v = [
                                            e.point_m[0] - q[0],
                                            e.point_m[1] - q[1],
                                            e.point_m[2] - q[2],
                                        ];
                                        dot(v, v)
                                    };
                                    d(e1).total_cmp(&d(e2))
                                });
                                let valid: Vec<usize> = p
                                    .segments
                                    .iter()
                                    .filter(|g| g.valid)
                                    .map(|g| g.index)
                                    .collect();
                                let rank = valid.iter().position(|&i| i == sg.index).map(|r| {
                                    if me.is_some_and(|e| e.side == girth::measure::Side::Start) {
                                        r
                                    } else {
                                        valid.len() - 1 - r
                                    }
                                });
                                println!(
                                    "{}/{ts} {:<18} wide segment {} at {:.1} of {:.1} mm: {:.1} mm, truth {:.1} mm at its centre ({:+.1} %), {:.1} mm widest over its section's span ±{:.1} mm ({:+.1} %)",
                                    s.name,
                                    o.label,
                                    sg.index,
                                    1e3 * x,
                                    1e3 * l,
                                    1e3 * dm,
                                    1e3 * d_at(x),
                                    100.0 * e,
                                    1e3 * d_span,
                                    1e3 * span_m,
                                    100.0 * e_span
                                );
                                println!(
                                    "    visible {:.2}, tilt {:.0} deg, end {k_end} faces the camera at {facing_deg:.0} deg, measured end {:?} {:?} end faces {:?}, valid rank {:?} of {} from it, {:?} {:?}",
                                    o.visible_fraction,
                                    90.0 - axis_to_ray_deg(t, a, l),
                                    me.map(|e| e.side),
                                    me.map(|e| e.state),
                                    me.map(|e| e.end_face_segments.clone()),
                                    rank,
                                    valid.len(),
                                    p.mode,
                                    p.shape
                                );
                            }
                            facing_wide += usize::from(e > 0.03);
                            facing_wide_span += usize::from(e_span > 0.03);
                            worst_facing = worst_facing.max(e);
                            worst_facing_span = worst_facing_span.max(e_span);
                        }
                    }
                    if axes {
                        // The axis from the depth's normals (from the centres' axis, as
                        // `measure` takes it) against the truth and against the centres' axis.
                        if let Ok(clean) = girth::measure::mask::clean(&m, opts.min_area_px) {
                            let u_c = girth::measure::profile::centres_axis(&p.segments);
                            let fit = girth::measure::profile::depth_axis_fit(
                                &clean,
                                &f.depth,
                                &f.camera,
                                u_c.as_ref(),
                            );
                            let ang = |u: &nalgebra::Vector3<f64>, v: &nalgebra::Vector3<f64>| {
                                u.dot(v).abs().min(1.0).acos().to_degrees()
                            };
                            let at = nalgebra::Vector3::from(a);
                            // The depth's axis off the centres' about the view ray (sideways in
                            // the image) and out of the image plane, degrees.
                            let (side, out) =
                                fit.zip(u_c).map_or((f64::NAN, f64::NAN), |(q, uc)| {
                                    let v = p
                                        .segments
                                        .iter()
                                        .filter_map(|g| g.midpoint_m)
                                        .map(nalgebra::Vector3::from)
                                        .sum::<nalgebra::Vector3<f64>>()
                                        .normalize();
                                    let e1 = v.cross(&uc).normalize();
                                    let e2 = uc.cross(&e1);
                                    let ud = if q.u.dot(&uc) < 0.0 { -q.u } else { q.u };
                                    (
                                        ud.dot(&e1).asin().to_degrees(),
                                        ud.dot(&e2).asin().to_degrees(),
                                    )
                                });
                            println!(
                                "AXES {}/{ts} {} {} vis {:.2} centres {:.1} depth {:.1} apart {:.1} ratio {:.3} share {:.2} normals {} middle {:.2} width_px {:.1} side {:.1} out {:.1} used {}",
                                s.name,
                                o.label,
                                o.kind,
                                o.visible_fraction,
                                u_c.map_or(f64::NAN, |u| ang(&u, &at)),
                                fit.map_or(f64::NAN, |q| ang(&q.u, &at)),
                                fit.zip(u_c).map_or(f64::NAN, |(q, u)| ang(&q.u, &u)),
                                fit.map_or(f64::NAN, |q| q.ratio),
                                fit.map_or(f64::NAN, |q| q.share),
                                fit.map_or(0, |q| q.normals),
                                fit.map_or(f64::NAN, |q| q.middle),
                                girth::measure::median_width_px(&p.segments),
                                side,
                                out,
                                girth::measure::profile::depth_axis(
                                    &clean,
                                    &f.depth,
                                    &f.camera,
                                    u_c.as_ref()
                                )
                                .is_some()
                            );
                        }
                    }
                    let err = p.length_m / l - 1.0;
                    let flagged = p.length_is_lower_bound();
                    let whole_short = o.visible_fraction >= 0.98 && err.abs() > 0.02;
                    let missed = o.visible_fraction < 0.98 && err < -0.05 && !flagged;
                    if let (Some(dir), true) = (&overlays, flagged || whole_short || missed) {
                        std::fs::create_dir_all(dir).unwrap();
                        let img = girth::measure::overlay(&f.rgb, &p);
                        img.save(dir.join(format!("{}_{}.png", s.name.replace('/', "_"), o.label)))
                            .unwrap();
                    }
                    let states: Vec<&str> = p
                        .ends
                        .iter()
                        .map(|e| match e.state {
                            EndState::Visible => "visible",
                            EndState::Occluded => "occluded",
                            EndState::Border => "border",
                        })
                        .collect();
                    let (w, h) = m.dimensions();
                    let on_border = m.enumerate_pixels().any(|(x, y, q)| {
                        q.0[0] != 0 && (x == 0 || y == 0 || x == w - 1 || y == h - 1)
                    });
                    let class = if o.visible_fraction >= 0.98 && !on_border {
                        whole += 1;
                        whole_flagged += usize::from(flagged);
                        whole_within_2 += usize::from(err.abs() <= 0.02);
                        whole_seen += usize::from(!flagged);
                        whole_seen_within_2 += usize::from(!flagged && err.abs() <= 0.02);
                        "whole"
                    } else if err < -0.05 {
                        short += 1;
                        short_flagged += usize::from(flagged);
                        "short"
                    } else {
                        partly_ok += 1;
                        "partly"
                    };
                    println!(
                        "{}/{ts} {:<18} {class:<6} visible {:.2} length {:+6.1} % ends {:?}{}",
                        s.name,
                        o.label,
                        o.visible_fraction,
                        100.0 * err,
                        states,
                        match off_axis_deg {
                            Some(d) if d > 30.0 => format!(" ACROSS ({d:.0} deg off the axis)"),
                            _ => String::new(),
                        }
                    );
                    if misses && missed {
                        explain_miss(&f, &inst, &truth, &o, &m, &p, &opts);
                    }
                    if verbose && class == "whole" {
                        // Where each measured end lies on the true axis: its axial error (outward
                        // positive) and its distance off the axis; and the axis's tilt out of the
                        // image plane, the median diameter against the body's.
                        let t = o.pose_cam.t_m;
                        let sub = |p: [f64; 3]| [p[0] - t[0], p[1] - t[1], p[2] - t[2]];
                        let dot =
                            |u: [f64; 3], v: [f64; 3]| u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
                        let mut line = String::new();
                        for e in &p.ends {
                            let v = sub(e.point_m);
                            let x = dot(v, a);
                            let off = (dot(v, v) - x * x).max(0.0).sqrt();
                            let ax = if x < 0.5 * l { -x } else { x - l };
                            let face = if (x < 0.5 * l) == (dot(a, t) > 0.0) {
                                "facing"
                            } else {
                                "away"
                            };
                            let kind = o.label.trim_end_matches(|c: char| c.is_ascii_digit());
                            end_errors
                                .entry((kind.trim_end_matches('_').to_string(), face))
                                .or_default()
                                .push(1e3 * ax);
                            line += &format!(
                                " {}@{:.0}: {:+.1} mm ({face}, {:.1} mm off)",
                                match e.side {
                                    girth::measure::Side::Start => "start",
                                    girth::measure::Side::End => "end",
                                },
                                1e3 * x,
                                1e3 * ax,
                                1e3 * off
                            );
                        }
                        let d_body = o.diameter_profile.as_ref().map_or(f64::NAN, |q| {
                            q.diameter_m.iter().copied().fold(0.0, f64::max)
                        });
                        println!(
                            "    tilt {:.0} deg, {:?} {:?}, {} of {} segments valid, median diameter {:.1} / {:.1} mm, length {:.1} / {:.1} mm;{line}",
                            90.0 - axis_to_ray_deg(t, a, l),
                            p.mode,
                            p.shape,
                            p.segments.iter().filter(|s| s.valid).count(),
                            p.segments.len(),
                            1e3 * p.median_diameter_m().unwrap_or(f64::NAN),
                            1e3 * d_body,
                            1e3 * p.length_m,
                            1e3 * l
                        );
                    }
                }
            }
        }
    }
    let pct = |a: usize, b: usize| 100.0 * a as f64 / b.max(1) as f64;
    if verbose {
        println!(
            "fully visible lying solids' end errors, mm (outward positive), by kind and facing:"
        );
        for ((kind, face), v) in &mut end_errors {
            v.sort_by(f64::total_cmp);
            println!(
                "  {kind:<16} {face:<6} n {:>3}  median {:+.1}  min {:+.1}  max {:+.1}  over 2 mm {}",
                v.len(),
                v[v.len() / 2],
                v[0],
                v[v.len() - 1],
                v.iter().filter(|x| x.abs() > 2.0).count()
            );
        }
    }
    println!(
        "partly visible and > 5 % short: {short_flagged}/{short} flagged ({:.0} %)",
        pct(short_flagged, short)
    );
    println!(
        "fully visible: {whole_flagged}/{whole} falsely flagged ({:.0} %), {whole_within_2}/{whole} length within 2 % ({:.0} %)",
        pct(whole_flagged, whole),
        pct(whole_within_2, whole)
    );
    println!(
        "fully visible, no end flagged: {whole_seen_within_2}/{whole_seen} length within 2 % ({:.0} %)",
        pct(whole_seen_within_2, whole_seen)
    );
    println!("partly visible, length within 5 %: {partly_ok}");
    println!(
        "balls at least half visible: {balls_sphere}/{balls} called spheres, {balls_within_3} of those within 3 %; other objects called spheres: {others_sphere}/{others}"
    );
    println!(
        "boxes at least half visible: {boxes_box}/{boxes} called boxes; fully visible: {boxes_whole_ok}/{boxes_whole} with every seen extent within 5 % ({extents_ok}/{extents_seen} extents, worst {:.1} %); other objects called boxes: {others_box}/{others}",
        100.0 * worst_extent
    );
    println!(
        "segments within one diameter of a camera-facing end: {facing_wide}/{facing_segs} over 3 % wide (worst {:+.1} %) against the truth at their centre, {facing_wide_span}/{facing_segs} (worst {:+.1} %) against the widest truth over their section's span; {facing_left_out} left out as end faces",
        100.0 * worst_facing,
        100.0 * worst_facing_span
    );
    println!(
        "objects measured across their axis (> 30° off): {across}, their {across_segs} segments near a camera-facing end not counted above ({across_wide} over 3 % wide)"
    );
}
