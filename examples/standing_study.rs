//! Standing cans and bottles on a table under a camera tilted from the vertical: what the
//! measuring core reads (the axis's angle to gravity, diameter, length), exact depth and the
//! D415 noise model. `cargo run --release --example standing_study`.

use girth::camera::Camera;
use girth::io::{DepthMap, Mask};
use girth::measure::{MeasureOptions, measure_timed};
use girth::scene::noise::DepthNoise;
use girth::testing::analytic::{Cylinder, Revolution, Shape};
use nalgebra::{Point2, Point3, Unit, Vector3};

fn camera() -> Camera {
    Camera::pinhole(920.0, 920.0, 639.5, 359.5)
        .unwrap()
        .with_size(1280, 720)
}

/// Gravity tilted `tilt` from the optical axis, in the direction `az` (degrees, in the image).
fn gravity(tilt: f64, az: f64) -> Unit<Vector3<f64>> {
    let (t, a) = (tilt.to_radians(), az.to_radians());
    Unit::new_normalize(Vector3::new(t.sin() * a.cos(), t.sin() * a.sin(), t.cos()))
}

fn render(
    cam: &Camera,
    g: &Unit<Vector3<f64>>,
    q: &Point3<f64>,
    s: &dyn Shape,
) -> (DepthMap, Mask) {
    let (wd, ht) = (cam.width.unwrap(), cam.height.unwrap());
    let mut depth = DepthMap::empty(wd, ht);
    let mut mask = Mask::new(wd, ht);
    for v in 0..ht {
        for u in 0..wd {
            let d = cam.ray(Point2::new(f64::from(u), f64::from(v))).unwrap();
            let d = d.normalize();
            let mut best = q.coords.dot(g) / d.dot(g);
            if let Some(t) = s.intersect(&d)
                && t < best
            {
                best = t;
                mask.put_pixel(u, v, image::Luma([255]));
            }
            depth.set(u, v, (best * d.z) as f32);
        }
    }
    (depth, mask)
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
                let (depth, mask) = render(&cam, &g, &q, shape.as_ref());
                for noise in [None, Some(21u64)] {
                    let depth = match noise {
                        Some(s) => DepthNoise::d415().apply(&depth, s),
                        None => depth.clone(),
                    };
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
