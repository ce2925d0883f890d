//! On generated scenes: for every can, cup, mug and bottle the truth's axis against gravity
//! (standing or lying), what `measure::axis::standing` judges and the measured axis's angle to
//! the truth's. `cargo run --release --example standing_scenes -- DIR`.

use std::path::PathBuf;

use girth::eval::frame_list;
use girth::io::clubs::{CalibrationSource, load_frame};
use girth::measure::{MeasureOptions, axis, mask, measure, skeleton};
use nalgebra::Vector3;

fn main() -> anyhow::Result<()> {
    let root = PathBuf::from(std::env::args().nth(1).expect("DIR"));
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
            if ![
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
                axis::standing(&clean, &fr.depth, &fr.camera, g.centre, a)
            });
            let p = measure(&l.mask, &fr.depth, &fr.camera, &MeasureOptions::default());
            let got = match &p {
                Ok(p) if p.ends.len() == 2 => {
                    let d = Vector3::from(p.ends[1].point_m) - Vector3::from(p.ends[0].point_m);
                    let a = d.angle(&ax).to_degrees();
                    format!("{:?} axis {:.0}° off", p.mode, a.min(180.0 - a))
                }
                Ok(p) => format!("{:?} no ends", p.mode),
                Err(e) => format!("error {e}"),
            };
            let view = Vector3::from(t.pose_cam.t_m).normalize();
            let j = match judged {
                Some(s) => format!(
                    "miss {:.1} vs {:.1} mm ({} wall, half {:.0} mm) down {:.1}° off, taken {}",
                    s.miss_standing_m * 1e3,
                    s.miss_choice_m * 1e3,
                    s.wall_samples,
                    s.half_width_m * 1e3,
                    s.down.angle(&down).to_degrees(),
                    s.taken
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
