//! How far off the true gravity each per-object gravity estimate is on generated scenes, and
//! how standing solids of revolution are measured across.
//!
//! For every labelled object of every frame: the angle to the truth's gravity
//! (`sim::Environment::gravity_from_truth`) of the measuring core's support plane
//! (`measure::axis::support_down`, the depth around the mask), of the collision scene's
//! (`collide::Scene::gravity`, the depth nodes around the target) and of the whole frame's
//! (`sim::support::gravity_from_depth`); where the local plane lies (on the frame's floor, raised
//! above it: a neighbour or a heap, or steep: a wall). Then every solid of revolution standing
//! (its true axis within 20° of gravity): its measured median diameter against the true profile
//! at its segments.
//!
//! ```sh
//! girth scene generate --scenes 20 --seed 5010 --out /tmp/g5010
//! cargo run --release --example standing_gravity -- /tmp/g5010 [-v]
//! ```

use std::path::{Path, PathBuf};

use girth::collide::{CollideOptions, Scene, SceneOptions};
use girth::container::container_from_truth;
use girth::eval::frame_list;
use girth::gripper::{Gripper, UrdfOptions};
use girth::io::clubs::{CalibrationSource, load_frame};
use girth::measure::{MeasureOptions, axis, mask, measure, skeleton};
use girth::plane::GravitySource;
use girth::sim::Environment;
use nalgebra::{Point3, Unit, Vector3};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let verbose = args.iter().any(|a| a == "-v");
    let frame_gravity_in = args.iter().any(|a| a == "--frame");
    let hand = Gripper::from_urdf(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("grippers/franka_hand.urdf"),
        &UrdfOptions::default(),
    )?;
    // [measure, scene, frame] angles.
    let mut angles: [Vec<f64>; 3] = [Vec::new(), Vec::new(), Vec::new()];
    let mut off_kind: Vec<(String, f64, &'static str)> = Vec::new();
    let mut standing_rows = Vec::new();
    for root in args.iter().filter(|a| !a.starts_with('-')) {
        for f in frame_list(&PathBuf::from(root))? {
            let fr = load_frame(&f.dir, &f.timestamp, &CalibrationSource::Presets)?;
            let Some(truth) = fr.truth.clone() else {
                continue;
            };
            let g_true = Unit::new_normalize(Environment::gravity_from_truth(&truth));
            let container = container_from_truth(&truth);
            let t0 = std::time::Instant::now();
            let frame_support = girth::sim::support::gravity_from_depth(
                &fr.depth,
                &fr.camera,
                &girth::sim::support::SupportOptions::default(),
            )
            .ok();
            let frame_ms = t0.elapsed().as_secs_f64() * 1e3;
            let frame_g = frame_support.as_ref().map(|s| s.gravity_cam);
            if let Some(g) = frame_g {
                angles[2].push(g.angle(&g_true).to_degrees());
            }
            let labels = fr.labels.clone().unwrap_or_default();
            for o in &truth.objects {
                let Some(l) = labels.iter().find(|l| l.name == o.label) else {
                    continue;
                };
                let Ok(clean) = mask::clean(&l.mask, 64) else {
                    continue;
                };
                let local = axis::support_down(&clean, &fr.depth, &fr.camera);
                let mut opts = MeasureOptions {
                    container: container.clone(),
                    ..MeasureOptions::default()
                };
                let source = if frame_gravity_in {
                    GravitySource::Frame
                } else {
                    GravitySource::Local
                };
                opts.gravity = source;
                let Ok(p) = measure(&l.mask, &fr.depth, &fr.camera, &opts) else {
                    continue;
                };
                let sopts = SceneOptions {
                    gravity: source,
                    ..SceneOptions::default()
                };
                let scene_g = Scene::from_depth(
                    &fr.depth,
                    &fr.camera,
                    &p,
                    &hand,
                    Some(&l.mask),
                    &container,
                    &sopts,
                    &CollideOptions::default(),
                )
                .ok()
                .map(|s| s.gravity);
                let a_m = local.map(|(d, _)| d.angle(&g_true).to_degrees());
                let a_s = scene_g.map(|d| d.angle(&g_true).to_degrees());
                // Where the local plane lies: its point's height above the frame's floor.
                let place = match (&local, &frame_support) {
                    (Some((d, pt)), Some(fs)) => {
                        let h = fs.plane.distance(&Point3::from(*pt));
                        if d.angle(&g_true).to_degrees() > 45.0 {
                            "steep"
                        } else if h.abs() < 0.01 {
                            "floor"
                        } else {
                            "raised"
                        }
                    }
                    (None, _) => "none",
                    _ => "?",
                };
                if let Some(a) = a_m {
                    angles[0].push(a);
                    if a > 5.0 {
                        off_kind.push((format!("{} measure", o.kind), a, place));
                    }
                }
                if let Some(a) = a_s {
                    angles[1].push(a);
                    if a > 5.0 {
                        off_kind.push((format!("{} scene", o.kind), a, place));
                    }
                }
                if verbose {
                    println!(
                        "{} {:16} measure {:>5.1}° scene {:>5.1}° frame {:>5.2}° ({frame_ms:.1} ms) local plane {place}",
                        f.name,
                        o.label,
                        a_m.unwrap_or(f64::NAN),
                        a_s.unwrap_or(f64::NAN),
                        frame_g.map_or(f64::NAN, |g| g.angle(&g_true).to_degrees()),
                    );
                }
                // Standing solids of revolution.
                let (Some(prof), Some(ax)) = (&o.diameter_profile, o.axis_cam) else {
                    continue;
                };
                let ax = Vector3::from(ax);
                let tilt = ax.angle(&g_true).to_degrees();
                let tilt = tilt.min(180.0 - tilt);
                if tilt > 20.0 || o.visible_fraction < 0.3 || o.kind == "ball" {
                    continue;
                }
                let view = Vector3::from(p.centroid_m).normalize();
                let seen = ax.angle(&view).to_degrees();
                let seen = seen.min(180.0 - seen);
                let origin = Vector3::from(o.pose_cam.t_m);
                let (mut meas, mut tru) = (Vec::new(), Vec::new());
                for s in p.valid_segments() {
                    let (Some(m), Some(d)) = (s.midpoint_m, s.diameter_m) else {
                        continue;
                    };
                    let at = (Vector3::from(m) - origin).dot(&ax);
                    let t = prof.at(at);
                    if t > 0.0 {
                        meas.push(d);
                        tru.push(t);
                    }
                    if verbose {
                        println!(
                            "      seg s {:5.1} mm: d {:5.1} true {:5.1} mm ({:?})",
                            at * 1e3,
                            d * 1e3,
                            t * 1e3,
                            o.params
                        );
                    }
                }
                let med = |v: &mut Vec<f64>| {
                    v.sort_by(f64::total_cmp);
                    if v.is_empty() {
                        f64::NAN
                    } else {
                        v[v.len() / 2]
                    }
                };
                let judged = skeleton::general_axes(&clean).ok().and_then(|gx| {
                    let a =
                        axis::choose(&clean, &fr.depth, &fr.camera, gx.centre, gx.axis, gx.other);
                    axis::standing(
                        &clean,
                        &fr.depth,
                        &fr.camera,
                        gx.centre,
                        a,
                        false,
                        source.resolve(&fr.depth, &fr.camera).as_ref(),
                    )
                });
                let n = meas.len();
                let (dm, dt) = (med(&mut meas), med(&mut tru));
                let row = format!(
                    "{} {:16} tilt {tilt:4.1}° seen {seen:4.1}° off the axis, {:?} {:?} d {:5.1} mm true {:5.1} ({:+5.1} %, {n} segs) profile median {:5.1} standing {}",
                    f.name,
                    o.label,
                    p.mode,
                    p.shape,
                    dm * 1e3,
                    dt * 1e3,
                    (dm / dt - 1.0) * 100.0,
                    p.median_diameter_m().unwrap_or(f64::NAN) * 1e3,
                    judged.map_or("not judged".to_string(), |j| format!(
                        "taken {} (miss {:.1} vs {:.1} mm, down {:.1}° off)",
                        j.taken,
                        j.miss_standing_m * 1e3,
                        j.miss_choice_m * 1e3,
                        j.down.angle(&g_true).to_degrees()
                    ))
                );
                standing_rows.push((o.kind.clone(), dm / dt - 1.0, row));
            }
        }
    }
    for (name, a) in ["measure", "scene", "frame"].iter().zip(&angles) {
        let c = |t: f64| a.iter().filter(|x| **x > t).count();
        let mut s = a.clone();
        s.sort_by(f64::total_cmp);
        println!(
            "{name:8}: {} estimates, median {:.2}°, > 5° {}, > 10° {}, > 20° {}, max {:.1}°",
            a.len(),
            s.get(s.len() / 2).copied().unwrap_or(f64::NAN),
            c(5.0),
            c(10.0),
            c(20.0),
            s.last().copied().unwrap_or(f64::NAN)
        );
    }
    let mut places = std::collections::BTreeMap::<(String, &str), usize>::new();
    for (k, a, pl) in &off_kind {
        if *a > 10.0 {
            *places.entry((k.clone(), pl)).or_default() += 1;
        }
    }
    println!("> 10° off, by kind and estimate, where the local plane lies:");
    for ((k, pl), n) in places {
        println!("  {k:28} {pl:7} {n}");
    }
    println!("standing solids of revolution:");
    standing_rows.sort_by(|a, b| a.0.cmp(&b.0));
    for (_, _, r) in &standing_rows {
        println!("  {r}");
    }
    let mut kinds: Vec<&String> = standing_rows.iter().map(|r| &r.0).collect();
    kinds.dedup();
    for k in kinds {
        let mut e: Vec<f64> = standing_rows
            .iter()
            .filter(|r| &r.0 == k)
            .map(|r| r.1)
            .filter(|x| x.is_finite())
            .collect();
        e.sort_by(f64::total_cmp);
        if !e.is_empty() {
            println!(
                "  {k:16} {} standing, measured/true - 1: median {:+.1} %, max {:+.1} %",
                e.len(),
                e[e.len() / 2] * 100.0,
                e[e.len() - 1] * 100.0
            );
        }
    }
    Ok(())
}
