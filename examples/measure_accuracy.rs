//! The accuracy table of `README.md ("Accuracy")`: every analytic case, exact depth and the D415
//! noise model (20 seeds: mean and worst), with and without the cross-section fit.
//!
//! `cargo run --release --example measure_accuracy`

use girth::measure::{MeasureOptions, ModeChoice, measure};
use girth::scene::noise::DepthNoise;
use girth::testing::analytic::{
    bottle_case, curved_rod_case, cylinder_case, cylinder_off_axis_case,
};

fn main() -> anyhow::Result<()> {
    println!(
        "| case | mode | depth | section fit | diameter error | length error | volume error |"
    );
    println!("|---|---|---|---|---|---|---|");
    let cases = [
        (cylinder_case(30.0), ModeChoice::Rod),
        (cylinder_off_axis_case(), ModeChoice::Rod),
        (bottle_case(), ModeChoice::General),
        (curved_rod_case(), ModeChoice::Rod),
    ];
    for (case, mode) in cases {
        let r = case.render();
        for section_correction in [true, false] {
            for noisy in [false, true] {
                let seeds: Vec<u64> = if noisy { (1..=20).collect() } else { vec![0] };
                let (mut ed, mut el, mut ev) = (Vec::new(), Vec::new(), Vec::new());
                for seed in seeds {
                    let depth = if noisy {
                        DepthNoise::d415().apply(&r.depth, seed)
                    } else {
                        r.depth.clone()
                    };
                    let opts = MeasureOptions {
                        mode,
                        section_correction,
                        ..Default::default()
                    };
                    let p = measure(&r.mask, &depth, &case.camera, &opts)?;
                    ed.push(
                        100.0
                            * (p.median_diameter_m().unwrap_or(f64::NAN)
                                / r.truth.median_diameter_m
                                - 1.0),
                    );
                    el.push(100.0 * (p.length_m / r.truth.length_m - 1.0));
                    ev.push(100.0 * (p.volume_m3 / r.truth.volume_m3 - 1.0));
                }
                let f = |v: &[f64]| {
                    let mean = v.iter().sum::<f64>() / v.len() as f64;
                    let worst = v
                        .iter()
                        .cloned()
                        .fold(0.0f64, |a, b| if b.abs() > a.abs() { b } else { a });
                    if v.len() == 1 {
                        format!("{mean:+.2} %")
                    } else {
                        format!("{mean:+.2} % (worst {worst:+.2})")
                    }
                };
                println!(
                    "| {} | {:?} | {} | {} | {} | {} | {} |",
                    case.name,
                    mode,
                    if noisy {
                        "D415 noise, 20 seeds"
                    } else {
                        "exact"
                    },
                    if section_correction {
                        "on"
                    } else {
                        "off (paper)"
                    },
                    f(&ed),
                    f(&el),
                    f(&ev)
                );
            }
        }
    }
    Ok(())
}
