//! `--plots DIR`: four PNGs of a run, drawn with plotters into memory and encoded as PNG.
//!
//! - `profiles.png`: measured (dots) against true (line) diameter along the true axis, one
//!   panel per object with a true profile (the first 24 in the report's order).
//! - `success_per_kind.png`: per kind, the share of graspable objects that got a grasp
//!   (coverage) and whose top-1 held, for the run's ranker.
//! - `success_vs_score.png`: is the score calibrated? Top-1 hold (0/1, jittered) against the
//!   top-1 score, and the hold rate in five score bins of equal count.
//! - `time_per_stage.png`: median wall time per object of each stage (over the objects that
//!   ran it), and per hold trial.

use std::collections::BTreeMap;

use plotters::prelude::*;

use super::EvalError;
use super::report::{EvalReport, ObjectResult, median};

const W: u32 = 1200;
const H: u32 = 800;
const FONT: &str = "sans-serif";
static FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSansMono.ttf");

fn err(e: impl std::fmt::Display) -> EvalError {
    EvalError::Plot(e.to_string())
}

/// The plots of `report` as `(file name, PNG bytes)`.
pub fn plots(report: &EvalReport) -> Result<Vec<(String, Vec<u8>)>, EvalError> {
    // Registering twice is harmless: the last one wins, and it is the same font.
    plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES)
        .map_err(|_| err("the bundled font"))?;
    let mut out = Vec::new();
    for (name, draw) in [
        ("profiles.png", profiles as Drawer),
        ("success_per_kind.png", per_kind),
        ("success_vs_score.png", vs_score),
        ("time_per_stage.png", stages),
    ] {
        let mut buf = vec![255u8; (W * H * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (W, H)).into_drawing_area();
            root.fill(&WHITE).map_err(err)?;
            draw(&root, report)?;
            root.present().map_err(err)?;
        }
        let img = image::RgbImage::from_raw(W, H, buf).ok_or_else(|| err("plot buffer"))?;
        let mut png = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .map_err(err)?;
        out.push((name.to_string(), png));
    }
    Ok(out)
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;
type Drawer = fn(&Area, &EvalReport) -> Result<(), EvalError>;

fn title(r: &EvalReport, what: &str) -> String {
    format!(
        "{what} — ranker {}, {} objects",
        r.config.ranker.name(),
        r.summary.objects
    )
}

fn profiles(root: &Area, r: &EvalReport) -> Result<(), EvalError> {
    let objs: Vec<&ObjectResult> = r
        .objects
        .iter()
        .filter(|o| !o.profile.is_empty())
        .take(24)
        .collect();
    let root = root
        .titled(
            &title(
                r,
                "measured (dots) vs true (line) diameter along the axis, mm",
            ),
            (FONT, 22),
        )
        .map_err(err)?;
    if objs.is_empty() {
        return Ok(());
    }
    let cols = 6;
    let rows = objs.len().div_ceil(cols).max(1);
    let panels = root.split_evenly((rows, cols));
    for (o, area) in objs.iter().zip(panels.iter()) {
        let s_max = o.profile.iter().map(|p| p[0]).fold(0.0, f64::max) * 1e3;
        let s_min = o.profile.iter().map(|p| p[0]).fold(f64::MAX, f64::min) * 1e3;
        let d_max = o.profile.iter().map(|p| p[1].max(p[2])).fold(0.0, f64::max) * 1e3;
        let mut c = ChartBuilder::on(area)
            .caption(
                format!("{} {}", o.frame.split('/').nth(1).unwrap_or(""), o.label),
                (FONT, 13),
            )
            .margin(4)
            .x_label_area_size(18)
            .y_label_area_size(28)
            .build_cartesian_2d(s_min.min(0.0)..(s_max + 5.0), 0.0..(d_max * 1.15 + 1.0))
            .map_err(err)?;
        c.configure_mesh()
            .x_labels(4)
            .y_labels(4)
            .label_style((FONT, 10))
            .draw()
            .map_err(err)?;
        let mut truth: Vec<(f64, f64)> =
            o.profile.iter().map(|p| (p[0] * 1e3, p[2] * 1e3)).collect();
        truth.sort_by(|a, b| a.0.total_cmp(&b.0));
        c.draw_series(LineSeries::new(truth, BLACK.stroke_width(2)))
            .map_err(err)?;
        c.draw_series(
            o.profile
                .iter()
                .map(|p| Circle::new((p[0] * 1e3, p[1] * 1e3), 3, BLUE.filled())),
        )
        .map_err(err)?;
    }
    Ok(())
}

fn per_kind(root: &Area, r: &EvalReport) -> Result<(), EvalError> {
    let mut kinds: BTreeMap<&str, (usize, usize, usize)> = BTreeMap::new();
    for o in r.objects.iter().filter(|o| o.in_population()) {
        let e = kinds.entry(o.kind.as_str()).or_default();
        e.0 += 1;
        e.1 += usize::from(!o.grasps.is_empty());
        e.2 += usize::from(o.top1_hold == Some(true));
    }
    let names: Vec<&str> = kinds.keys().copied().collect();
    let n = names.len().max(1);
    let mut c = ChartBuilder::on(root)
        .caption(
            title(
                r,
                "per kind: coverage (grey) and top-1 held (green), % of graspable",
            ),
            (FONT, 22),
        )
        .margin(20)
        .x_label_area_size(60)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..n as f64, 0.0..100.0)
        .map_err(err)?;
    c.configure_mesh()
        .disable_x_mesh()
        .x_labels(n * 2 + 1)
        .x_label_formatter(&|x| {
            let i = x.floor() as usize;
            if (x - i as f64 - 0.5).abs() < 0.26 {
                names.get(i).map_or(String::new(), |s| s.to_string())
            } else {
                String::new()
            }
        })
        .label_style((FONT, 13))
        .y_desc("%")
        .draw()
        .map_err(err)?;
    for (i, (_, (pop, with, held))) in kinds.iter().enumerate() {
        let x = i as f64;
        let pct = |k: usize| 100.0 * k as f64 / (*pop).max(1) as f64;
        c.draw_series([
            Rectangle::new(
                [(x + 0.1, 0.0), (x + 0.5, pct(*with))],
                RGBColor(170, 170, 170).filled(),
            ),
            Rectangle::new(
                [(x + 0.5, 0.0), (x + 0.9, pct(*held))],
                RGBColor(40, 160, 60).filled(),
            ),
        ])
        .map_err(err)?;
        c.draw_series([Text::new(
            format!("n={pop}"),
            (x + 0.3, 96.0),
            (FONT, 13).into_font(),
        )])
        .map_err(err)?;
    }
    Ok(())
}

fn vs_score(root: &Area, r: &EvalReport) -> Result<(), EvalError> {
    let mut pts: Vec<(f64, bool)> = r
        .objects
        .iter()
        .filter(|o| o.in_population())
        .filter_map(|o| Some((o.grasps.first()?.score?, o.top1_hold?)))
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (lo, hi) = match (pts.first(), pts.last()) {
        (Some(a), Some(b)) if b.0 > a.0 => (a.0, b.0),
        (Some(a), _) => (a.0 - 0.5, a.0 + 0.5),
        _ => (0.0, 1.0),
    };
    let pad = (hi - lo) * 0.05;
    let mut c = ChartBuilder::on(root)
        .caption(
            title(
                r,
                "top-1 held (1) or not (0) against the top-1 score; hold rate per score quintile",
            ),
            (FONT, 20),
        )
        .margin(20)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d((lo - pad)..(hi + pad), -0.1..1.1)
        .map_err(err)?;
    c.configure_mesh()
        .x_desc("score")
        .y_desc("held")
        .label_style((FONT, 13))
        .draw()
        .map_err(err)?;
    // A deterministic jitter so that equal points stay visible.
    c.draw_series(pts.iter().enumerate().map(|(i, (s, h))| {
        let j = ((i * 7919) % 13) as f64 / 13.0 * 0.08 - 0.04;
        let y = if *h { 1.0 } else { 0.0 } + j;
        Circle::new((*s, y), 4, if *h { GREEN.filled() } else { RED.filled() })
    }))
    .map_err(err)?;
    let bins = 5.min(pts.len());
    if bins > 0 {
        let line: Vec<(f64, f64)> = (0..bins)
            .map(|b| {
                let part = &pts[b * pts.len() / bins..(b + 1) * pts.len() / bins];
                let s = part.iter().map(|p| p.0).sum::<f64>() / part.len() as f64;
                let h = part.iter().filter(|p| p.1).count() as f64 / part.len() as f64;
                (s, h)
            })
            .collect();
        c.draw_series(LineSeries::new(line.clone(), BLUE.stroke_width(3)))
            .map_err(err)?;
        c.draw_series(line.iter().map(|p| Circle::new(*p, 6, BLUE.filled())))
            .map_err(err)?;
    }
    Ok(())
}

fn stages(root: &Area, r: &EvalReport) -> Result<(), EvalError> {
    // Over the objects that ran the stage (validate: those with a trial).
    let m = |f: fn(&ObjectResult) -> f64| {
        median(r.objects.iter().map(f).filter(|v| *v > 0.0).collect()).unwrap_or(0.0)
    };
    let bars = [
        ("segment", m(|o| o.ms_stages.segment)),
        ("measure", m(|o| o.ms_stages.measure)),
        ("plan", m(|o| o.ms_stages.plan)),
        ("validate", m(|o| o.ms_stages.validate)),
        ("object", m(|o| o.ms)),
        ("hold trial", r.summary.ms_per_trial_median.unwrap_or(0.0)),
    ];
    let top = bars.iter().map(|b| b.1).fold(1.0, f64::max) * 1.15;
    let mut c = ChartBuilder::on(root)
        .caption(
            title(
                r,
                "median wall time, ms (each stage over the objects that ran it)",
            ),
            (FONT, 22),
        )
        .margin(20)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..bars.len() as f64, 0.0..top)
        .map_err(err)?;
    c.configure_mesh()
        .disable_x_mesh()
        .x_labels(bars.len() * 2 + 1)
        .x_label_formatter(&|x| {
            let i = x.floor() as usize;
            if (x - i as f64 - 0.5).abs() < 0.26 {
                bars.get(i).map_or(String::new(), |b| b.0.to_string())
            } else {
                String::new()
            }
        })
        .label_style((FONT, 14))
        .y_desc("ms")
        .draw()
        .map_err(err)?;
    for (i, (_, v)) in bars.iter().enumerate() {
        let x = i as f64;
        c.draw_series([Rectangle::new(
            [(x + 0.15, 0.0), (x + 0.85, *v)],
            RGBColor(60, 110, 200).filled(),
        )])
        .map_err(err)?;
        c.draw_series([Text::new(
            format!("{v:.0}"),
            (x + 0.4, v + top * 0.02),
            (FONT, 14).into_font(),
        )])
        .map_err(err)?;
    }
    Ok(())
}
