//! A tapered cup (a truncated cone, 55 mm at the bottom, 82 mm at the top, 90 mm tall; the
//! generator's cups are such solids) standing on a table under a camera tilted 10–40° from
//! the vertical: each valid section's measured diameter against the cone's at the section's
//! height, exact depth. `cargo run --release --example standing_cup`.

use girth::camera::Camera;
use girth::measure::{MeasureOptions, axis, mask, measure, skeleton};
use girth::testing::analytic::{Revolution, gravity_tilted, render_on_support};
use nalgebra::{Point3, Unit, Vector3};

fn main() {
    let cam = Camera::pinhole(920.0, 920.0, 639.5, 359.5)
        .unwrap()
        .with_size(1280, 720);
    let q = Point3::new(0.01, 0.02, 0.75);
    let (r0, r1, h) = (0.0275, 0.041, 0.09);
    // Knots every 5 mm: the smoothstep between them stays within 0.01 mm of the cone.
    let knots: Vec<(f64, f64)> = (0..=18)
        .map(|i| {
            let s = h * f64::from(i) / 18.0;
            (s, r0 + (r1 - r0) * s / h)
        })
        .collect();
    for tilt in [10.0, 15.0, 20.0, 30.0, 40.0] {
        let g = gravity_tilted(tilt, 90.0);
        let up = Unit::new_normalize(-g.into_inner());
        let cup = Revolution {
            base: q,
            axis: up,
            knots: knots.clone(),
            step_m: 2e-4,
        };
        let (depth, mask) = render_on_support(&cam, &g, &q, &cup, &[]);
        let p = measure(&mask, &depth, &cam, &MeasureOptions::default()).unwrap();
        // What `axis::standing` judged (the samples off gravity: the seen side wall).
        let clean = mask::clean(&mask, 64).unwrap();
        let gx = skeleton::general_axes(&clean).unwrap();
        let a = axis::choose(&clean, &depth, &cam, gx.centre, gx.axis, gx.other);
        let samples = axis::surface_samples(&clean, &depth, &cam);
        let wall = axis::axis_miss(&samples, &g).map_or(0, |m| m.1);
        match axis::standing(&clean, &depth, &cam, gx.centre, a, false, Some(&g)) {
            Some(j) => println!(
                "  standing judged: miss {:.1} mm vs the choice's {:.1} mm, half-width {:.1} mm, taken {}",
                j.miss_standing_m * 1e3,
                j.miss_choice_m * 1e3,
                j.half_width_m * 1e3,
                j.taken
            ),
            None => println!(
                "  standing not judged: {wall} of {} samples off gravity by 30° (at least {} needed)",
                samples.len(),
                axis::MIN_WALL_SAMPLES
            ),
        }
        println!(
            "tilt {tilt:2.0}°: {:?} {:?} median d {:.1} mm (true median of the profile {:.1})",
            p.mode,
            p.shape,
            p.median_diameter_m().unwrap_or(f64::NAN) * 1e3,
            (r0 + r1) * 1e3
        );
        for s in p.valid_segments() {
            let (Some(m), Some(d)) = (s.midpoint_m, s.diameter_m) else {
                continue;
            };
            let at = (Vector3::from(m) - q.coords).dot(&up);
            let t = 2.0 * (r0 + (r1 - r0) * (at / h).clamp(0.0, 1.0));
            println!(
                "   section at {:5.1} mm: d {:5.1} mm, the cone's there {:5.1} ({:+.1} %)",
                at * 1e3,
                d * 1e3,
                t * 1e3,
                (d / t - 1.0) * 100.0
            );
        }
    }
}
