//! Cans and a bottle LEANING on a block (a bottle against a neighbour or the bin wall) on a
//! table under a camera tilted from the vertical: what the measuring core reads (the measured
//! axis's angle to the true one, diameter, length) and what `measure::axis::standing` judged,
//! exact depth and the D415 noise model. `cargo run --release --example standing_lean`.
//!
//! The solid's bottom rim rests on the table, its upper side against the vertical face of a box
//! block (beside or behind it as the camera sees it), the block's top at the lower half of the
//! solid's height; everything ray cast in closed form.

use girth::camera::Camera;
use girth::measure::{MeasureOptions, axis, mask, measure_timed, skeleton};
use girth::scene::noise::DepthNoise;
use girth::testing::analytic::{
    Cylinder, Revolution, Shape, gravity_tilted as gravity, lean_on_block, render_on_support,
};
use nalgebra::{Point3, Vector3};

fn camera() -> Camera {
    Camera::pinhole(920.0, 920.0, 639.5, 359.5)
        .unwrap()
        .with_size(1280, 720)
}

fn main() {
    let cam = camera();
    let q = Point3::new(0.0, 0.0, 0.75);
    for (name, r, h) in [
        ("can60x100", 0.03, 0.10),
        ("can66x120", 0.033, 0.12),
        ("bottle", 0.0, 0.298),
    ] {
        for tilt in [20.0, 35.0] {
            let g = gravity(tilt, 90.0);
            let up = -g.into_inner();
            // Horizontal directions: the camera's x axis turned about gravity (0: to the right
            // in the image; 90: away from the camera).
            let x = (Vector3::x() - g.into_inner() * g.x).normalize();
            let y = g.cross(&x);
            let y = if y.z < 0.0 { -y } else { y };
            for turn in [0.0f64, 45.0, 90.0, 150.0] {
                let t = turn.to_radians();
                let w = x * t.cos() + y * t.sin();
                for lean in [20.0, 30.0, 40.0, 50.0] {
                    let (a, bottom, block) = if name == "bottle" {
                        lean_on_block(&g, &q, &w, lean, 0.0375, h)
                    } else {
                        lean_on_block(&g, &q, &w, lean, r, h)
                    };
                    let shape: Box<dyn Shape> = if name == "bottle" {
                        Box::new(Revolution::wine_bottle(bottom, a))
                    } else {
                        Box::new(Cylinder {
                            centre: bottom + a.into_inner() * (h / 2.0),
                            axis: a,
                            radius_m: r,
                            length_m: h,
                        })
                    };
                    let (depth, msk) = render_on_support(
                        &cam,
                        &g,
                        &q,
                        shape.as_ref(),
                        std::slice::from_ref(&block),
                    );
                    let _ = up;
                    for noise in [None, Some(21u64)] {
                        let depth = match noise {
                            Some(s) => DepthNoise::d415().apply(&depth, s),
                            None => depth.clone(),
                        };
                        let what = format!(
                            "{name:10} tilt {tilt:3.0} turn {turn:4.0} lean {lean:3.0} {:5}",
                            if noise.is_some() { "noisy" } else { "exact" }
                        );
                        let judged = mask::clean(&msk, 64).ok().and_then(|clean| {
                            let gx = skeleton::general_axes(&clean).ok()?;
                            let c =
                                axis::choose(&clean, &depth, &cam, gx.centre, gx.axis, gx.other);
                            axis::standing(&clean, &depth, &cam, gx.centre, c, true, None)
                        });
                        let j = match judged {
                            Some(s) => format!(
                                "miss g {:.1} lean {:.1} choice {:.1} mm half {:.1}, axis {:.1}° off, {}",
                                s.miss_standing_m * 1e3,
                                s.miss_lean_m * 1e3,
                                s.miss_choice_m * 1e3,
                                s.half_width_m * 1e3,
                                {
                                    let x = s.axis.angle(&a).to_degrees();
                                    x.min(180.0 - x)
                                },
                                match (s.taken, s.leaning) {
                                    (true, true) => "LEAN",
                                    (true, false) => "STAND",
                                    _ => "-",
                                }
                            ),
                            None => "not judged".into(),
                        };
                        for lean_axis in [false, true] {
                            let opts = MeasureOptions {
                                lean_axis,
                                ..MeasureOptions::default()
                            };
                            let what =
                                format!("{what} {}", if lean_axis { "after " } else { "before" });
                            match measure_timed(&msk, &depth, &cam, &opts) {
                                Ok((p, tm)) => {
                                    let ang = if p.ends.len() == 2 {
                                        let d = Vector3::from(p.ends[1].point_m)
                                            - Vector3::from(p.ends[0].point_m);
                                        let x = d.angle(&a).to_degrees();
                                        x.min(180.0 - x)
                                    } else {
                                        f64::NAN
                                    };
                                    let dd = if name == "bottle" { 0.075 } else { 2.0 * r };
                                    println!(
                                        "{what} {:?} axis {ang:5.1}° d {:6.1} ({:+5.1} %) l {:6.1} mm ({:.1} ms) | {j}",
                                        p.shape,
                                        p.median_diameter_m().unwrap_or(f64::NAN) * 1e3,
                                        (p.median_diameter_m().unwrap_or(f64::NAN) / dd - 1.0)
                                            * 100.0,
                                        p.length_m * 1e3,
                                        tm.total
                                    );
                                }
                                Err(e) => println!("{what}: {e}"),
                            }
                        }
                    }
                }
            }
        }
    }
}
