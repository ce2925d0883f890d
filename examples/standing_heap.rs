//! A can standing on the floor between two slabs rising from it on either side (a heap's
//! faces, or tilted neighbours), under a camera tilted from the vertical: how far off gravity
//! the local support plane (`measure::axis::support_down`, the depth around the mask) and the
//! whole frame's (`plane::frame_support`) are, and what the measuring core reads with each.
//! `cargo run --release --example standing_heap [-- out.png]` (the depth of the last case).

use girth::camera::Camera;
use girth::measure::{MeasureOptions, axis, mask, measure};
use girth::plane::{FrameSupportOptions, GravitySource, frame_support};
use girth::testing::analytic::{can_between_slabs, gravity_tilted, render_on_support};
use nalgebra::{Point3, Vector3};

fn main() {
    let cam = Camera::pinhole(920.0, 920.0, 639.5, 359.5)
        .unwrap()
        .with_size(1280, 720);
    let out = std::env::args().nth(1);
    let q = Point3::new(0.01, 0.02, 0.75);
    for slope_deg in [15.0, 25.0, 35.0] {
        for (tilt, az) in [(25.0, 60.0), (40.0, 135.0), (30.0, 0.0)] {
            let g = gravity_tilted(tilt, az);
            let (can, slabs) = can_between_slabs(&g, &q, slope_deg);
            let (depth, msk) = render_on_support(&cam, &g, &q, &can, &slabs);
            let t0 = std::time::Instant::now();
            let frame = frame_support(&depth, &cam, &FrameSupportOptions::default()).unwrap();
            let first_ms = t0.elapsed().as_secs_f64() * 1e3;
            // Asked again for the same depth: the per-thread memo's check only.
            let t1 = std::time::Instant::now();
            for _ in 0..100 {
                let _ = frame_support(&depth, &cam, &FrameSupportOptions::default());
            }
            let again_us = t1.elapsed().as_secs_f64() * 1e4;
            let clean = mask::clean(&msk, 64).unwrap();
            let local = axis::support_down(&clean, &depth, &cam);
            print!(
                "slope {slope_deg:2.0}° tilt {tilt:2.0}° az {az:3.0}°: mask {} px, frame plane {:.2}° off ({:.0} % of samples; {first_ms:.1} ms, again {again_us:.0} µs), local {}",
                clean.area_px,
                frame.gravity_cam.angle(&g).to_degrees(),
                frame.inlier_fraction * 100.0,
                local.map_or("none".into(), |(d, _)| format!(
                    "{:.1}° off",
                    d.angle(&g).to_degrees()
                )),
            );
            for source in [GravitySource::Frame, GravitySource::Local] {
                let opts = MeasureOptions {
                    gravity: source,
                    ..MeasureOptions::default()
                };
                if let Ok(p) = measure(&msk, &depth, &cam, &opts) {
                    let ang = if p.ends.len() == 2 {
                        let d = Vector3::from(p.ends[1].point_m) - Vector3::from(p.ends[0].point_m);
                        let a = d.angle(&g).to_degrees();
                        a.min(180.0 - a)
                    } else {
                        f64::NAN
                    };
                    print!(
                        " | {source:?}: axis {ang:.1}° d {:.1} mm l {:.1} mm",
                        p.median_diameter_m().unwrap_or(f64::NAN) * 1e3,
                        p.length_m * 1e3
                    );
                }
            }
            println!();
            if let Some(path) = &out {
                let (w, hh) = depth.dimensions();
                let img = image::GrayImage::from_fn(w, hh, |u, v| {
                    let z = depth.get(i64::from(u), i64::from(v)).unwrap_or(0.0);
                    image::Luma([((z - 0.5) * 500.0).clamp(0.0, 255.0) as u8])
                });
                img.save(path).unwrap();
            }
        }
    }
}
