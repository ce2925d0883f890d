//! Issue 12's one-click protocol on generated scenes: per object (visible fraction ≥ 0.5) one
//! positive click at the deepest point of its true mask, then plus one negative click at the
//! nearest other object's deepest point, and whole-bin mode (`segment_all`).
//!
//! `girth scene generate --scenes 5 --seed 5000 --out /tmp/s`, then
//! `cargo run --release --example segment_study -- /tmp/s [-v]`

use girth::eval::clicks::{click_study, quantile};
use girth::eval::frame_list;
use girth::segment::rgbd::RgbdSegmenter;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let root = args.get(1).map_or("/tmp/s", String::as_str);
    let verbose = args.iter().any(|a| a == "-v");
    let mut o = girth::segment::rgbd::RgbdOptions::default();
    for a in args.iter().filter_map(|a| a.strip_prefix("--")) {
        let Some((k, v)) = a.split_once('=') else {
            continue;
        };
        let f: f64 = v.parse()?;
        match k {
            "grid_px" => o.grid_px = f as u32,
            "smooth_px" => o.smooth_px = f as u32,
            "normal_px" => o.normal_px = f as u32,
            "jump_m" => o.jump_m = f,
            "jump_rel" => o.jump_rel = f,
            "steep_ratio" => o.steep_ratio = f,
            "crease" => o.crease_concavity = f,
            "min_edge_px" => o.min_edge_px = f as usize,
            "erode_px" => o.erode_px = f as u32,
            "min_segment_px" => o.min_segment_px = f as usize,
            "behind" => o.max_behind_share = f,
            "behind_border" => o.max_behind_share_border = f,
            "outline_step_m" => o.outline_step_m = f,
            "outline_look_px" => o.outline_look_px = f as u32,
            "plane_tol_m" => o.plane_tol_m = f,
            "max_planes" => o.max_planes = f as usize,
            "bridge_px" => o.bridge_px = f as u32,
            _ => anyhow::bail!("unknown option {k}"),
        }
    }
    let seg = RgbdSegmenter::new(o);
    // `-t N`: a prompt on a new frame (the first frame's analysis), N times; min and median ms.
    if let Some(n) = args
        .iter()
        .position(|a| a == "-t")
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse::<usize>().ok())
    {
        use girth::segment::{Prompts, RgbdFrame, Segmenter};
        let f = &frame_list(std::path::Path::new(root))?[0];
        let fr = girth::io::clubs::load_frame(
            &f.dir,
            &f.timestamp,
            &girth::io::clubs::CalibrationSource::Presets,
        )?;
        let frame = RgbdFrame {
            rgb: Some(&fr.rgb),
            depth: &fr.depth,
            camera: &fr.camera,
        };
        let p = Prompts {
            positive: vec![[640.0, 360.0]],
            ..Prompts::default()
        };
        // CPU time of every thread of this process, ms (wall time on a loaded machine says
        // little).
        let cpu = || -> f64 {
            std::fs::read_dir("/proc/self/task")
                .map(|d| {
                    d.filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("schedstat")).ok())
                        .filter_map(|s| s.split_whitespace().next()?.parse::<f64>().ok())
                        .sum::<f64>()
                        / 1e6
                })
                .unwrap_or(0.0)
        };
        let (mut ms, mut cpu_ms): (Vec<f64>, Vec<f64>) = (0..n)
            .map(|_| {
                let s = seg.clone();
                let (t, c) = (std::time::Instant::now(), cpu());
                let _ = s.segment(&frame, &p);
                (t.elapsed().as_secs_f64() * 1e3, cpu() - c)
            })
            .unzip();
        ms.sort_by(f64::total_cmp);
        cpu_ms.sort_by(f64::total_cmp);
        println!(
            "new-frame prompt: wall min {:.1} ms, median {:.1}; cpu min {:.1} ms, median {:.1} ({n} runs)",
            ms[0],
            ms[n / 2],
            cpu_ms[0],
            cpu_ms[n / 2]
        );
        return Ok(());
    }
    let (mut all, mut times) = (Vec::new(), Vec::new());
    for f in frame_list(std::path::Path::new(root))? {
        let (r, t) =
            click_study(&f.dir, &f.timestamp, &seg, Some(&seg)).map_err(anyhow::Error::msg)?;
        if verbose {
            for o in &r {
                println!(
                    "{}\t{}\tvis {:.2}\tiou {:.3}\tprec {:.2} rec {:.2}{}\tneg {}\tall {}\t{:.0} ms\t{}",
                    f.name,
                    o.label,
                    o.visible_fraction,
                    o.iou,
                    o.precision,
                    o.recall,
                    o.leak
                        .as_ref()
                        .map_or(String::new(), |(l, n)| format!(" (+{n} px of {l})")),
                    o.iou_negative.map_or("-".into(), |v| format!("{v:.3}")),
                    o.iou_all.map_or("-".into(), |v| format!("{v:.3}")),
                    o.ms,
                    o.error.as_deref().unwrap_or("")
                );
            }
        }
        if let Some(d) = args
            .iter()
            .position(|a| a == "-d")
            .and_then(|i| args.get(i + 1))
        {
            let fr = girth::io::clubs::load_frame(
                &f.dir,
                &f.timestamp,
                &girth::io::clubs::CalibrationSource::Presets,
            )?;
            let a = seg.analysis(&fr.depth, &fr.camera)?;
            let out = format!("{d}/{}.png", f.name.replace('/', "_"));
            dump(&a, &out);
            for p in &a.planes {
                println!(
                    "  plane n {:?} pixels {} behind {:.2} support {}",
                    p.plane.normal.into_inner().as_slice(),
                    p.pixels,
                    p.behind_share,
                    p.support
                );
            }
        }
        all.extend(r);
        times.extend(t.map(|t| t.all_ms));
    }
    let ious: Vec<f64> = all.iter().map(|o| o.iou).collect();
    let neg: Vec<f64> = all.iter().filter_map(|o| o.iou_negative).collect();
    let matched = all
        .iter()
        .filter(|o| o.iou_all.is_some_and(|v| v >= 0.7))
        .count();
    let ms: Vec<f64> = all.iter().map(|o| o.ms).collect();
    println!(
        "objects {}  median IoU {:.3}  10th percentile {:.3}  ≥0.70: {:.1} %  with a negative: median {:.3}  --all matched (IoU ≥ 0.7) {}/{} = {:.1} %  prompt ms median {:.1} max {:.1}  --all ms median {:.0} max {:.0}",
        all.len(),
        quantile(&ious, 0.5).unwrap_or(f64::NAN),
        quantile(&ious, 0.1).unwrap_or(f64::NAN),
        100.0 * ious.iter().filter(|v| **v >= 0.7).count() as f64 / ious.len().max(1) as f64,
        quantile(&neg, 0.5).unwrap_or(f64::NAN),
        matched,
        all.len(),
        100.0 * matched as f64 / all.len().max(1) as f64,
        quantile(&ms, 0.5).unwrap_or(f64::NAN),
        ms.iter().copied().fold(0.0, f64::max),
        quantile(&times, 0.5).unwrap_or(f64::NAN),
        times.iter().copied().fold(0.0, f64::max),
    );
    Ok(())
}

/// Writes the analysis of a frame as a colour PNG: segments in colours, support grey, nothing
/// black; barriers (before the fill) darkened.
#[allow(dead_code)]
pub fn dump(a: &girth::segment::rgbd::Analysis, path: &str) {
    use girth::segment::rgbd::{Barrier, NONE, SUPPORT};
    let img = image::RgbImage::from_fn(a.w as u32, a.h as u32, |x, y| {
        let k = y as usize * a.w + x as usize;
        let l = a.label[k];
        let mut c = match l {
            NONE => [0u8, 0, 0],
            SUPPORT => [110, 110, 110],
            l => {
                let v = l.wrapping_mul(2654435761);
                [
                    (v >> 24) as u8 | 64,
                    (v >> 16) as u8 | 64,
                    (v >> 8) as u8 | 64,
                ]
            }
        };
        match a.barrier_at(k) {
            Barrier::Crease => c = [255, 0, 0],
            Barrier::Jump => c = [255, 255, 0],
            Barrier::Missing => c = [0, 0, 255],
            _ => {}
        }
        image::Rgb(c)
    });
    img.save(path).unwrap();
}
