//! On generated scenes: for every can, cup, mug and bottle the truth's axis against gravity
//! (standing or lying), what `measure::axis::standing` judges and the measured axis's angle to
//! the truth's. `cargo run --release --example standing_scenes -- DIR [--timing]`.

use std::path::PathBuf;

use girth::eval::frame_list;
use girth::io::clubs::{CalibrationSource, load_frame};
use girth::measure::{MeasureOptions, axis, mask, measure, measure_timed, skeleton};
use nalgebra::Vector3;

fn main() -> anyhow::Result<()> {
    let root = PathBuf::from(std::env::args().nth(1).expect("DIR"));
    // `--timing`: every object, the time of `axis::standing` and of the whole measuring.
    let timing = std::env::args().any(|a| a == "--timing");
    // `--all`: every kind, not only the solids of revolution.
    let all = std::env::args().any(|a| a == "--all");
    for f in frame_list(&root)? {
        let fr = load_frame(&f.dir, &f.timestamp, &CalibrationSource::Presets)?;
        let Some(truth) = fr.truth.as_ref() else {
            continue;
        };
        let cam_from_world = truth.world_from_camera.to_iso().inverse();
        let down = cam_from_world.rotation * Vector3::new(0.0, 0.0, -1.0);
        for l in fr.labels.iter().flatten() {
            let Some(t) = truth.objects.iter().find(|o| o.label == l.name) else {
                continue;
            };
            if timing {
                let Ok(clean) = mask::clean(&l.mask, 64) else {
                    continue;
                };
                let Ok(g) = skeleton::general_axes(&clean) else {
                    continue;
                };
                let t0 = std::time::Instant::now();
                let s = axis::standing(&clean, &fr.depth, &fr.camera, g.centre, g.axis, true, None);
                let t1 = t0.elapsed().as_secs_f64() * 1e3;
                let m = measure_timed(&l.mask, &fr.depth, &fr.camera, &MeasureOptions::default())
                    .map(|(_, t)| t.total)
                    .unwrap_or(f64::NAN);
                let t2 = std::time::Instant::now();
                let _ = axis::support_down(&clean, &fr.depth, &fr.camera);
                let t3 = t2.elapsed().as_secs_f64() * 1e3;
                let t4 = std::time::Instant::now();
                let samples = axis::surface_samples(&clean, &fr.depth, &fr.camera);
                let t5 = t4.elapsed().as_secs_f64() * 1e3;
                let t6 = std::time::Instant::now();
                let _ = axis::lean_search(&samples, &nalgebra::Unit::new_normalize(down));
                let t7 = t6.elapsed().as_secs_f64() * 1e3;
                println!(
                    "{} {} standing {t1:.2} ms (support {t3:.2}, samples {t5:.2}, lean search {t7:.2}) (judged {}), measure {m:.2} ms",
                    f.name,
                    l.name,
                    s.is_some()
                );
                continue;
            }
            if !all
                && ![
                    "can",
                    "cup",
                    "mug",
                    "spray_can",
                    "wine_bottle",
                    "shampoo_bottle",
                ]
                .contains(&t.kind.as_str())
            {
                continue;
            }
            let Some(ax) = t.axis_cam else { continue };
            let ax = Vector3::from(ax).normalize();
            let tilt = ax.angle(&down).to_degrees();
            let tilt = tilt.min(180.0 - tilt);
            let Ok(clean) = mask::clean(&l.mask, 64) else {
                continue;
            };
            let judged = skeleton::general_axes(&clean).ok().and_then(|g| {
                let a = axis::choose(&clean, &fr.depth, &fr.camera, g.centre, g.axis, g.other);
                axis::standing(&clean, &fr.depth, &fr.camera, g.centre, a, true, None)
            });
            // Before (the standing judgement alone) and after (with the leaning axes).
            let got = [false, true].map(|lean_axis| {
                let opts = MeasureOptions {
                    lean_axis,
                    ..MeasureOptions::default()
                };
                match measure(&l.mask, &fr.depth, &fr.camera, &opts) {
                    Ok(p) if p.ends.len() == 2 => {
                        let d = Vector3::from(p.ends[1].point_m) - Vector3::from(p.ends[0].point_m);
                        let a = d.angle(&ax).to_degrees();
                        let dt = t
                            .diameter_profile
                            .as_ref()
                            .map_or(f64::NAN, |d| d.max_diameter_m());
                        format!(
                            "axis {:.0}° off, d {:.1} mm (truth max {:.1}), l {:.1} mm (truth {:.1})",
                            a.min(180.0 - a),
                            p.median_diameter_m().unwrap_or(f64::NAN) * 1e3,
                            dt * 1e3,
                            p.length_m * 1e3,
                            t.length_m.unwrap_or(f64::NAN) * 1e3
                        )
                    }
                    Ok(p) => format!("{:?} no ends", p.mode),
                    Err(e) => format!("error {e}"),
                }
            });
            let got = format!("before {} | after {}", got[0], got[1]);
            let view = Vector3::from(t.pose_cam.t_m).normalize();
            let j = match judged {
                Some(s) => format!(
                    "miss {:.1} vs {:.1}, lean {:.1} mm ({} wall, half {:.0} mm) down {:.1}° off, taken {} leaning {} ({:.0}° off the truth)",
                    s.miss_standing_m * 1e3,
                    s.miss_choice_m * 1e3,
                    s.miss_lean_m * 1e3,
                    s.wall_samples,
                    s.half_width_m * 1e3,
                    s.down.angle(&down).to_degrees(),
                    s.taken,
                    s.leaning,
                    {
                        let x = s.axis.angle(&ax).to_degrees();
                        x.min(180.0 - x)
                    }
                ),
                None => "not judged".into(),
            };
            println!(
                "{} {} vis {:.2} axis {:.0}° from gravity, view {:.0}°: {j}; {got}",
                f.name,
                l.name,
                t.visible_fraction,
                tilt,
                view.angle(&down).to_degrees()
            );
        }
    }
    Ok(())
}
