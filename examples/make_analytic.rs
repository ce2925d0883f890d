//! Renders the bundled analytic cases into `<out>/<case>/{mask.png, depth.png, intrinsics.json,
//! truth.json}`: exact ray casting, then the D415 depth-noise model (seed 1), depth in 1 mm units,
//! the background plane (at 1 m) kept within 16 px of the object.
//!
//! `cargo run --release --example make_analytic -- datasets/analytic`

use std::path::PathBuf;

use girth::io::save_depth_png;
use girth::scene::noise::DepthNoise;
use girth::testing::analytic::{
    bottle_case, curved_rod_case, cylinder_case, cylinder_off_axis_case,
};

fn main() -> anyhow::Result<()> {
    let out = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "datasets/analytic".into()),
    );
    for case in [
        cylinder_case(30.0),
        cylinder_off_axis_case(),
        bottle_case(),
        curved_rod_case(),
    ] {
        let dir = out.join(case.name);
        std::fs::create_dir_all(&dir)?;
        let r = case.render();
        let mut depth = DepthNoise::d415().apply(&r.depth, 1);
        // Keep the background plane only within 16 px of the object (enough for the silhouette
        // and the depth band), so the PNG stays small; elsewhere depth is missing.
        let near =
            imageproc::morphology::dilate(&r.mask, imageproc::distance_transform::Norm::LInf, 16);
        for (x, y, m) in near.enumerate_pixels() {
            if m.0[0] == 0 {
                depth.set(x, y, 0.0);
            }
        }
        r.mask.save(dir.join("mask.png"))?;
        save_depth_png(&depth, &dir.join("depth.png"), 0.001)?;
        std::fs::write(
            dir.join("intrinsics.json"),
            serde_json::to_string_pretty(&case.camera.to_json())? + "\n",
        )?;
        let truth = serde_json::json!({
            "truth": r.truth,
            "depth_scale_m": 0.001,
            "noise": "DepthNoise::d415(), seed 1",
        });
        std::fs::write(
            dir.join("truth.json"),
            serde_json::to_string_pretty(&truth)? + "\n",
        )?;
        println!("{}: {}", dir.display(), r.truth.shape);
    }
    Ok(())
}
