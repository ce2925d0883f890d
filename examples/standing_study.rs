//! Standing cans and bottles on a table under a camera tilted from the vertical: what the
//! measuring core reads (the axis's angle to gravity, diameter, length), exact depth and the
//! D415 noise model. `cargo run --release --example standing_study`.

use girth::camera::Camera;
use girth::measure::{MeasureOptions, measure_timed};
use girth::scene::noise::DepthNoise;
use girth::testing::analytic::{
    Cylinder, Revolution, Shape, gravity_tilted as gravity, render_on_support,
};
use nalgebra::{Point2, Point3, Unit, Vector3};

fn camera() -> Camera {
    Camera::pinhole(920.0, 920.0, 639.5, 359.5)
        .unwrap()
        .with_size(1280, 720)
}

fn main() {
    let cam = camera();
    let q = Point3::new(0.0, 0.0, 0.75);
    for (name, r, h) in [
        ("can60x60", 0.03, 0.06),
        ("can60x100", 0.03, 0.10),
        ("can66x120", 0.033, 0.12),
        ("cup80x90", 0.04, 0.09),
        ("bottle", 0.0, 0.298),
    ] {
        for tilt in [0.0, 10.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0] {
            for az in [90.0, 30.0] {
                let g = gravity(tilt, az);
                let up = -g.into_inner();
                let shape: Box<dyn Shape> = if name == "bottle" {
                    Box::new(Revolution::wine_bottle(q, Unit::new_normalize(up)))
                } else {
                    Box::new(Cylinder {
                        centre: q + up * (h / 2.0),
                        axis: g,
                        radius_m: r,
                        length_m: h,
                    })
                };
                let (depth, mask) = render_on_support(&cam, &g, &q, shape.as_ref(), &[]);
                for noise in [None, Some(21u64)] {
                    let depth = match noise {
                        Some(s) => DepthNoise::d415().apply(&depth, s),
                        None => depth.clone(),
                    };
                    if let Ok(clean) = girth::measure::mask::clean(&mask, 64)
                        && let Ok(gx) = girth::measure::skeleton::general_axes(&clean)
                    {
                        let a = girth::measure::axis::choose(
                            &clean, &depth, &cam, gx.centre, gx.axis, gx.other,
                        );
                        match girth::measure::axis::standing(
                            &clean, &depth, &cam, gx.centre, a, true, None,
                        ) {
                            Some(s) => println!(
                                "    standing: miss {:.1} mm ({} wall) vs choice {:.1} mm, half-width {:.1} mm, down {:.1}° off truth, taken {}",
                                s.miss_standing_m * 1e3,
                                s.wall_samples,
                                s.miss_choice_m * 1e3,
                                s.half_width_m * 1e3,
                                s.down.angle(&g).to_degrees(),
                                s.taken
                            ),
                            None => println!("    standing: not judged"),
                        }
                    }
                    let res = measure_timed(&mask, &depth, &cam, &MeasureOptions::default());
                    match res {
                        Ok((p, t)) => {
                            let v: Vec<_> =
                                p.valid_segments().filter_map(|s| s.midpoint()).collect();
                            let ang = if v.len() >= 2 {
                                let d = v[v.len() - 1] - v[0];
                                d.angle(&g.into_inner()).to_degrees()
                            } else {
                                f64::NAN
                            };
                            let ang = ang.min(180.0 - ang);
                            // The skeleton's image direction against gravity's image there.
                            let sk = &p.skeleton_px;
                            let (a0, a1) = (sk[0], sk[sk.len() - 1]);
                            let mid = [(a0[0] + a1[0]) / 2.0, (a0[1] + a1[1]) / 2.0];
                            let ray = cam.ray(Point2::new(mid[0], mid[1])).unwrap().into_inner();
                            let pt = Point3::from(ray * (0.7 / ray.z));
                            let (g0, g1) = (
                                cam.project(&pt).unwrap(),
                                cam.project(&(pt + g.into_inner() * 0.01)).unwrap(),
                            );
                            let gi = (g1.y - g0.y).atan2(g1.x - g0.x);
                            let si = (a1[1] - a0[1]).atan2(a1[0] - a0[0]);
                            let img = (si - gi).to_degrees().rem_euclid(180.0);
                            let img = img.min(180.0 - img);
                            let ends3 = if p.ends.len() == 2 {
                                let d = Vector3::from(p.ends[1].point_m)
                                    - Vector3::from(p.ends[0].point_m);
                                let a = d.angle(&g.into_inner()).to_degrees();
                                a.min(180.0 - a)
                            } else {
                                f64::NAN
                            };
                            print!("img {img:5.1}° ends3d {ends3:5.1}° ");
                            if std::env::var("STUDY_VERBOSE").is_ok() {
                                let up = -g.into_inner();
                                for s in &p.segments {
                                    if let Some(m) = s.midpoint() {
                                        let rel = m - q;
                                        let hgt = rel.dot(&up);
                                        let rad = (rel - up * hgt).norm();
                                        println!(
                                            "      seg {} valid {} d {:?} height {:.1} off-axis {:.1} mm",
                                            s.index,
                                            s.valid,
                                            s.diameter_m.map(|d| (d * 1e4).round() / 10.0),
                                            hgt * 1e3,
                                            rad * 1e3
                                        );
                                    }
                                }
                                for e in &p.ends {
                                    let rel = Point3::from(e.point_m) - q;
                                    let hgt = rel.dot(&up);
                                    let rad = (rel - up * hgt).norm();
                                    println!(
                                        "      end {:?} {:?} height {:.1} off-axis {:.1} mm faces {:?}",
                                        e.side,
                                        e.state,
                                        hgt * 1e3,
                                        rad * 1e3,
                                        e.end_face_segments
                                    );
                                }
                            }
                            println!(
                                "{name:10} tilt {tilt:4.0} az {az:3.0} {:5} {:?} {:?} axis {ang:5.1}° d {:6.1} mm l {:6.1} mm segs {} ({:.1} ms)",
                                if noise.is_some() { "noisy" } else { "exact" },
                                p.mode,
                                p.shape,
                                p.median_diameter_m().unwrap_or(f64::NAN) * 1e3,
                                p.length_m * 1e3,
                                v.len(),
                                t.total,
                            );
                        }
                        Err(e) => println!("{name:10} tilt {tilt:4.0} az {az:3.0}: {e}"),
                    }
                }
            }
        }
    }
}
