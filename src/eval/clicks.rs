//! The one-click protocol of issue 12 on generated frames: per object with `visible_fraction ≥
//! 0.5`, one positive click at the deepest point of its true instance mask (then plus one
//! negative click at the nearest other object's deepest point), the IoU of the segmenter's mask
//! with the true mask; and whole-bin mode, each such object's best-matching predicted instance.

use std::path::Path;
use std::time::Instant;

use super::MIN_VISIBLE_FRACTION;
use super::truth::iou;
use crate::io::clubs::{CalibrationSource, instance_mask, load_frame, load_instances};
use crate::segment::instances::deepest_point;
use crate::segment::rgbd::RgbdSegmenter;
use crate::segment::{Prompts, RgbdFrame, Segmenter};

/// One object's figures.
#[derive(Debug, Clone, PartialEq)]
pub struct ClickResult {
    /// `<sensor dir>/<ts>`.
    pub frame: String,
    /// Its instance id.
    pub id: u16,
    /// Its label.
    pub label: String,
    /// Its visible fraction.
    pub visible_fraction: f64,
    /// IoU from one positive click (0 when the segmenter failed).
    pub iou: f64,
    /// The share of that mask inside the true mask (low: under-segmentation, the mask took
    /// in other things), 0 when it is empty.
    pub precision: f64,
    /// The share of the true mask that mask covers (low: over-segmentation, it lost part of
    /// the object).
    pub recall: f64,
    /// The other object (label) that mask covers most pixels of, and how many, when any.
    pub leak: Option<(String, usize)>,
    /// IoU with the negative click added (`None` without another object).
    pub iou_negative: Option<f64>,
    /// Whole-bin mode: the best IoU of one predicted instance (when run).
    pub iou_all: Option<f64>,
    /// The segmenter's error of the positive click, if any.
    pub error: Option<String>,
    /// Milliseconds of the positive click.
    pub ms: f64,
}

/// Whole-bin timing of a frame, ms.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameTiming {
    /// The frame.
    pub frame: String,
    /// `segment_all`, ms (a fresh segmenter: no cache).
    pub all_ms: f64,
}

/// Runs the protocol on frame `ts` of the generated sensor folder `dir` with `segmenter`; with
/// `all`, whole-bin mode too (a clone of it, so the time includes the analysis).
pub fn click_study(
    dir: &Path,
    ts: &str,
    segmenter: &dyn Segmenter,
    all: Option<&RgbdSegmenter>,
) -> Result<(Vec<ClickResult>, Option<FrameTiming>), String> {
    let f = load_frame(dir, ts, &CalibrationSource::Presets).map_err(|e| e.to_string())?;
    let truth = f.truth.as_ref().ok_or("the frame has no truth")?;
    let inst = load_instances(&f.paths.instances, f.depth.width(), f.depth.height())
        .map_err(|e| e.to_string())?;
    let frame = RgbdFrame {
        rgb: Some(&f.rgb),
        depth: &f.depth,
        camera: &f.camera,
    };
    let name = format!("{}/{ts}", dir.display());
    let masks: Vec<_> = truth
        .objects
        .iter()
        .map(|o| {
            let m = instance_mask(&inst, o.id);
            // The prompt's origin is the top-left pixel's centre: the deepest pixel itself.
            let d = deepest_point(&m).map(|[x, y]| [f64::from(x), f64::from(y)]);
            (m, d)
        })
        .collect();
    let (bin, timing) = if let Some(s) = all {
        let fresh = s.clone();
        let t = Instant::now();
        let b = fresh.segment_all(&frame).map_err(|e| e.to_string())?;
        let ms = t.elapsed().as_secs_f64() * 1e3;
        (
            Some(b),
            Some(FrameTiming {
                frame: name.clone(),
                all_ms: ms,
            }),
        )
    } else {
        (None, None)
    };
    let mut out = Vec::new();
    for (i, o) in truth.objects.iter().enumerate() {
        if o.visible_fraction < MIN_VISIBLE_FRACTION {
            continue;
        }
        let (mask, Some(p)) = (&masks[i].0, masks[i].1) else {
            continue;
        };
        let t = Instant::now();
        let prompts = Prompts {
            positive: vec![p],
            ..Prompts::default()
        };
        let (mut precision, mut recall, mut leak) = (0.0, 0.0, None);
        let (iou1, error) = match segmenter.segment(&frame, &prompts) {
            Ok(s) => {
                let (mut inter, mut pred, mut tm) = (0usize, 0usize, 0usize);
                let mut other = vec![0usize; usize::from(u16::MAX) + 1];
                for ((pm, tp), ip) in s.mask.pixels().zip(mask.pixels()).zip(inst.pixels()) {
                    let (pm, tp) = (pm.0[0] > 0, tp.0[0] > 0);
                    pred += usize::from(pm);
                    tm += usize::from(tp);
                    inter += usize::from(pm && tp);
                    if pm && !tp {
                        other[usize::from(ip.0[0])] += 1;
                    }
                }
                precision = inter as f64 / pred.max(1) as f64;
                recall = inter as f64 / tm.max(1) as f64;
                leak = (1..other.len())
                    .max_by_key(|&i| other[i])
                    .filter(|&i| other[i] > 0)
                    .map(|i| {
                        let l = truth.objects.iter().find(|o| usize::from(o.id) == i);
                        (l.map_or(format!("#{i}"), |o| o.label.clone()), other[i])
                    });
                (iou(&s.mask, mask), None)
            }
            Err(e) => (0.0, Some(e.to_string())),
        };
        let ms = t.elapsed().as_secs_f64() * 1e3;
        let nearest = masks
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .filter_map(|(_, (_, d))| *d)
            .min_by(|a, b| {
                let da = (a[0] - p[0]).hypot(a[1] - p[1]);
                let db = (b[0] - p[0]).hypot(b[1] - p[1]);
                da.total_cmp(&db)
            });
        let iou_negative = nearest.map(|q| {
            let prompts = Prompts {
                positive: vec![p],
                negative: vec![q],
                bbox: None,
            };
            segmenter
                .segment(&frame, &prompts)
                .map_or(0.0, |s| iou(&s.mask, mask))
        });
        let iou_all = bin.as_ref().map(|b| {
            let mut inter = vec![0usize; b.objects.len() + 1];
            let mut area = vec![0usize; b.objects.len() + 1];
            let mut tm = 0usize;
            for (pm, pb) in mask.pixels().zip(b.map.pixels()) {
                let id = usize::from(pb.0[0]).min(b.objects.len());
                area[id] += 1;
                if pm.0[0] > 0 {
                    tm += 1;
                    inter[id] += 1;
                }
            }
            (1..inter.len())
                .map(|id| inter[id] as f64 / (tm + area[id] - inter[id]).max(1) as f64)
                .fold(0.0, f64::max)
        });
        out.push(ClickResult {
            frame: name.clone(),
            id: o.id,
            label: o.label.clone(),
            visible_fraction: o.visible_fraction,
            iou: iou1,
            precision,
            recall,
            leak,
            iou_negative,
            iou_all,
            error,
            ms,
        });
    }
    Ok((out, timing))
}

/// The `q`-quantile (0–1, nearest rank) of `v`; `None` when empty.
pub fn quantile(v: &[f64], q: f64) -> Option<f64> {
    let mut s: Vec<f64> = v.to_vec();
    s.sort_by(f64::total_cmp);
    if s.is_empty() {
        return None;
    }
    let i = ((q * (s.len() - 1) as f64).round() as usize).min(s.len() - 1);
    Some(s[i])
}
