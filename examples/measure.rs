//! Measure an analytic cylinder (30 mm × 200 mm at 0.6 m) seen by a D415-like sensor.
//!
//! `cargo run --release --example measure`

use girth::measure::{MeasureOptions, measure};
use girth::scene::noise::DepthNoise;
use girth::testing::analytic::cylinder_case;

fn main() -> anyhow::Result<()> {
    let case = cylinder_case(30.0);
    let scene = case.render();
    let depth = DepthNoise::d415().apply(&scene.depth, 1);
    let profile = measure(
        &scene.mask,
        &depth,
        &case.camera,
        &MeasureOptions::default(),
    )?;
    let d = profile.median_diameter_m().unwrap_or(f64::NAN);
    println!(
        "mode {:?}, {} segments",
        profile.mode,
        profile.segments.len()
    );
    println!(
        "median diameter {:.2} mm (truth {:.2})",
        d * 1e3,
        scene.truth.median_diameter_m * 1e3
    );
    println!(
        "length {:.1} mm (truth {:.1})",
        profile.length_m * 1e3,
        scene.truth.length_m * 1e3
    );
    println!(
        "volume {:.1} ml (truth {:.1})",
        profile.volume_m3 * 1e6,
        scene.truth.volume_m3 * 1e6
    );
    Ok(())
}
