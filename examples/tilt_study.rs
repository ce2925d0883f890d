//! How the length of a lying solid holds up as its axis turns out of the image plane (README,
//! "Ends", "Tilted axes"): a capped shampoo bottle and a plain cylinder, exact and D415-noisy
//! depth, per tilt; with `-v` every segment's centre offset from the true axis and its diameter
//! against the true radius at that point.
//!
//! `cargo run --release --example tilt_study [-- -v]`

use girth::measure::{MeasureOptions, measure};
use girth::scene::noise::DepthNoise;
use girth::testing::analytic::{BACKGROUND_M, Revolution, render, standard_camera};
use nalgebra::{Point3, Unit, Vector3};

fn main() {
    let verbose = std::env::args().any(|a| a == "-v");
    let shampoo = [
        (0.0, 0.027),
        (0.005, 0.031),
        (0.135, 0.031),
        (0.155, 0.0125),
        (0.178, 0.0125),
        (0.180, 0.0105),
    ];
    let cylinder = [(0.0, 0.031), (0.180, 0.031)];
    for (name, knots) in [("shampoo", &shampoo[..]), ("cylinder", &cylinder[..])] {
        for tilt in [-50.0f64, -35.0, -20.0, 0.0, 20.0, 35.0, 50.0] {
            let t = tilt.to_radians();
            let axis = Unit::new_normalize(Vector3::new(t.cos(), -0.25, t.sin()));
            let base = Point3::new(0.0, 0.0, 0.65) - axis.into_inner() * 0.09;
            let solid = Revolution {
                base,
                axis,
                knots: knots.to_vec(),
                step_m: 2e-4,
            };
            let r = render(&solid, &standard_camera(), 1280, 720, Some(BACKGROUND_M));
            for noise in [None, Some(61u64)] {
                let depth = match noise {
                    Some(s) => DepthNoise::d415().apply(&r.depth, s),
                    None => r.depth.clone(),
                };
                let Ok(p) = measure(
                    &r.mask,
                    &depth,
                    &standard_camera(),
                    &MeasureOptions::default(),
                ) else {
                    println!("{name} {tilt:+}° {noise:?}: failed");
                    continue;
                };
                let l = solid.length_m();
                println!(
                    "{name:<8} {tilt:+5}° {:<8} length {:+6.2} %  volume {:+6.2} %  ({:?})",
                    format!("{noise:?}"),
                    100.0 * (p.length_m / l - 1.0),
                    100.0 * (p.volume_m3 / volume(&solid) - 1.0),
                    p.shape
                );
                if verbose {
                    for s in p.segments.iter().filter(|s| s.valid) {
                        let m = s.midpoint().unwrap();
                        let q = m - base;
                        let sa = q.dot(&axis);
                        let off = (q - axis.into_inner() * sa).norm();
                        let d = s.diameter_m.unwrap();
                        println!(
                            "    s {:6.1} mm  off-axis {:5.2} mm  D {:6.2} mm (truth {:6.2})",
                            1e3 * sa,
                            1e3 * off,
                            1e3 * d,
                            2e3 * solid.radius_at(sa)
                        );
                    }
                    for e in &p.ends {
                        let q = Point3::from(Vector3::from(e.point_m)) - base;
                        println!("    end {:?}: s {:6.1} mm", e.side, 1e3 * q.dot(&axis));
                    }
                }
            }
        }
    }
}

fn volume(s: &Revolution) -> f64 {
    let n = 20_000;
    let l = s.length_m();
    (0..n)
        .map(|i| {
            let r = s.radius_at((i as f64 + 0.5) * l / n as f64);
            std::f64::consts::PI * r * r * l / n as f64
        })
        .sum()
}
