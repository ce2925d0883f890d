//! The JSON document of `girth eval` (a public interface), its summary, the markdown table and
//! the merge of shards.
//!
//! ```text
//! {"config": {...every option that changes a result, and the hold protocol...},
//!  "summary": {"frames", "objects", "objects_graspable", "objects_with_grasp", "coverage",
//!              "top1_success", "topk_success", "top1_success_of_graspable", "objects_held",
//!              "collision_rejected", "iou_median", "diameter_rel_err_median",
//!              "length_rel_err_median", "volume_rel_err_median", "ms_per_object_median",
//!              "ms_per_trial_median"},
//!  "objects": [{"frame", "id", "kind", "label", "visible_fraction", "graspable", "iou",
//!               "diameter_rel_err", "length_rel_err", "volume_rel_err", "grasps",
//!               "top1_hold", "topk_hold", "ms", ...}],
//!  "run": {"shard", "jobs", "wall_s"}}
//! ```
//!
//! `run` is how the document was produced (the slice, the threads, the wall time): it is not
//! part of the result, and [`merge`] writes `{"shard": null, "merged": n}` there.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{EvalConfig, EvalError};

/// One grasp of an object as the evaluation saw it (for `exhaustive`: one trial, in order).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraspResult {
    /// 1-based rank in the ranker's order (for `exhaustive`: the trial's number).
    pub rank: usize,
    /// The ranker's score (`girth`/`paper`: the planner's `S`; `random`: none; `highest`: the
    /// contact midpoint's height above the lowest contact midpoint of the object, m;
    /// `exhaustive`: its promise, lower is better).
    pub score: Option<f64>,
    /// Grasp width, m.
    pub width_m: f64,
    /// Tool centre point, camera frame, m.
    pub tcp_m: [f64; 3],
    /// Unit approach direction, camera frame.
    pub approach: [f64; 3],
    /// Where the hold trial ended (`"ok"`, `"collision"`, `"dropped_lift"`, ...); null when it
    /// was not run.
    pub hold: Option<String>,
    /// Why the trial ended there, in words (what touched what, how far it slipped).
    #[serde(default)]
    pub hold_detail: Option<String>,
    /// Wall time of the hold trial, ms.
    pub trial_ms: Option<f64>,
    /// With `--verify`: where the planner's own simulation of this grasp ended (on girth's
    /// model of the scene, not the truth: `"ok"`, `"dropped_lift"`, ...); null when it was not
    /// simulated (past the first that held, or beyond the budget) or without `--verify`.
    #[serde(default)]
    pub verify: Option<String>,
    /// The hand's orientation (camera ← hand, `x y z w`) and pre-shape opening (m), so that a
    /// grasp can be executed or its trial re-run (`examples/hold_study.rs -- diag`); with
    /// `tcp_m` the whole hand pose. Absent only in reports written before every ranker had it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quat_xyzw: Option<[f64; 4]>,
    /// See [`GraspResult::quat_xyzw`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub opening_m: Option<f64>,
}

/// Wall time of an object's stages, ms.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct StageMs {
    /// Getting the mask (label or segmenter).
    pub segment: f64,
    /// The measuring core.
    pub measure: f64,
    /// Candidates, scores and collision checks (`exhaustive`: sampling and pruning poses).
    pub plan: f64,
    /// Hold trials.
    pub validate: f64,
    /// The planner's own simulation (`--verify`).
    #[serde(default)]
    pub verify: f64,
}

/// One labelled object of one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectResult {
    /// `<scene>/<sensor>/<timestamp>`.
    pub frame: String,
    /// The object's id in the instance image (generated sets), else its label's index.
    pub id: u16,
    /// Object kind (`can`, `wine_bottle`, ...; for real frames the label without its `_<n>`).
    pub kind: String,
    /// The label's name.
    pub label: String,
    /// Visible pixels over the pixels it covers rendered alone (truth), null without truth.
    pub visible_fraction: Option<f64>,
    /// In the evaluated population: at least half visible and its narrowest true width within
    /// the gripper's opening (null without truth).
    pub graspable: Option<bool>,
    /// The narrowest true width, m (null without truth).
    pub true_width_m: Option<f64>,
    /// IoU of the mask used against the true instance mask.
    pub iou: Option<f64>,
    /// Median over the measured segments of |measured − true diameter| / true diameter, the
    /// true diameter taken at the segment's position along the true axis.
    pub diameter_rel_err: Option<f64>,
    /// |measured − true length| / true length.
    pub length_rel_err: Option<f64>,
    /// |measured − true volume| / true volume (true volume: the closed truth mesh's).
    pub volume_rel_err: Option<f64>,
    /// The grasps, best first (`exhaustive`: the trials run, in order).
    pub grasps: Vec<GraspResult>,
    /// Candidates that passed the gates but had no collision-free approach.
    pub collision_rejected: usize,
    /// With `--verify --abstain`: the object got no grasp because none of its simulated grasps
    /// held in the planner's own simulation (`grasps` is then empty).
    #[serde(default)]
    pub abstained: bool,
    /// The top-1 grasp held (`exhaustive`: the search found a hold); null without `--validate`
    /// or without a grasp.
    pub top1_hold: Option<bool>,
    /// One of the top k held (trials stop at the first hold); null as for `top1_hold`.
    pub topk_hold: Option<bool>,
    /// Why the object has no measurement or no plan (a stage's error), else null.
    pub error: Option<String>,
    /// Wall time for the object, ms.
    pub ms: f64,
    /// Wall time per stage, ms.
    pub ms_stages: StageMs,
    /// Measured and true diameter along the true axis, `[s_m, measured_m, true_m]` per valid
    /// segment (for the plots; not written).
    #[serde(skip)]
    pub profile: Vec<[f64; 3]>,
}

impl ObjectResult {
    /// Counted in the population the success figures are over: graspable, or without truth.
    pub fn in_population(&self) -> bool {
        self.graspable != Some(false)
    }
}

/// The summary of a run (see the module docs for the keys).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Frames evaluated.
    pub frames: usize,
    /// Labelled objects.
    pub objects: usize,
    /// Objects in the population (graspable; every object without truth).
    pub objects_graspable: usize,
    /// Objects of the population with at least one grasp.
    pub objects_with_grasp: usize,
    /// `objects_with_grasp / objects_graspable`.
    pub coverage: Option<f64>,
    /// Fraction of `objects_with_grasp` whose top-1 held (null without `--validate`).
    pub top1_success: Option<f64>,
    /// Fraction of `objects_with_grasp` of which one of the top k held.
    pub topk_success: Option<f64>,
    /// `objects_held / objects_graspable`.
    pub top1_success_of_graspable: Option<f64>,
    /// Objects of the population whose top-1 held (`exhaustive`: whose search found a hold).
    pub objects_held: Option<usize>,
    /// Objects of the population with gated candidates that all failed the collision check.
    pub collision_rejected: usize,
    /// Median IoU of the masks used.
    pub iou_median: Option<f64>,
    /// Median of the objects' `diameter_rel_err`.
    pub diameter_rel_err_median: Option<f64>,
    /// Median of the objects' `length_rel_err`.
    pub length_rel_err_median: Option<f64>,
    /// Median of the objects' `volume_rel_err`.
    pub volume_rel_err_median: Option<f64>,
    /// Median wall time per object, ms.
    pub ms_per_object_median: Option<f64>,
    /// Median wall time per hold trial, ms.
    pub ms_per_trial_median: Option<f64>,
}

/// How a document was produced (not part of the result).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    /// The slice, `"i/n"`, null for a whole run or a merge.
    pub shard: Option<String>,
    /// Worker threads (null for a merge).
    pub jobs: Option<usize>,
    /// Wall time of the run, s (a merge: the sum of its shards').
    pub wall_s: f64,
    /// Shards merged into this document (0 for a run).
    #[serde(default)]
    pub merged: usize,
}

/// The document `girth eval --json` writes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    /// Every option that changes a result, and the hold protocol.
    pub config: EvalConfig,
    /// The figures.
    pub summary: Summary,
    /// Every object, in the frame list's order, then by label order.
    pub objects: Vec<ObjectResult>,
    /// How it was produced.
    pub run: RunInfo,
}

/// The median of finite values (the mean of the middle two for an even count).
pub fn median(mut v: Vec<f64>) -> Option<f64> {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    })
}

fn ratio(a: usize, b: usize) -> Option<f64> {
    (b > 0).then(|| a as f64 / b as f64)
}

/// The summary of `objects` over `frames` frames, `validated` when hold trials ran.
pub fn summarize(frames: usize, objects: &[ObjectResult], validated: bool) -> Summary {
    let pop: Vec<&ObjectResult> = objects.iter().filter(|o| o.in_population()).collect();
    let with_grasp: Vec<&&ObjectResult> = pop.iter().filter(|o| !o.grasps.is_empty()).collect();
    let held = with_grasp
        .iter()
        .filter(|o| o.top1_hold == Some(true))
        .count();
    let held_k = with_grasp
        .iter()
        .filter(|o| o.topk_hold == Some(true))
        .count();
    let col = |f: fn(&ObjectResult) -> Option<f64>| median(objects.iter().filter_map(f).collect());
    let trials: Vec<f64> = objects
        .iter()
        .flat_map(|o| o.grasps.iter().filter_map(|g| g.trial_ms))
        .collect();
    Summary {
        frames,
        objects: objects.len(),
        objects_graspable: pop.len(),
        objects_with_grasp: with_grasp.len(),
        coverage: ratio(with_grasp.len(), pop.len()),
        top1_success: if validated {
            ratio(held, with_grasp.len())
        } else {
            None
        },
        topk_success: if validated {
            ratio(held_k, with_grasp.len())
        } else {
            None
        },
        top1_success_of_graspable: if validated {
            ratio(held, pop.len())
        } else {
            None
        },
        objects_held: validated.then_some(held),
        collision_rejected: pop
            .iter()
            .filter(|o| o.grasps.is_empty() && o.collision_rejected > 0)
            .count(),
        iou_median: col(|o| o.iou),
        diameter_rel_err_median: col(|o| o.diameter_rel_err),
        length_rel_err_median: col(|o| o.length_rel_err),
        volume_rel_err_median: col(|o| o.volume_rel_err),
        ms_per_object_median: median(objects.iter().map(|o| o.ms).collect()),
        ms_per_trial_median: median(trials),
    }
}

fn pct(v: Option<f64>) -> String {
    v.map_or("–".into(), |x| format!("{:.1} %", 100.0 * x))
}

fn num(v: Option<f64>, digits: usize) -> String {
    v.map_or("–".into(), |x| format!("{x:.digits$}"))
}

/// The summary as a markdown table, with a per-kind breakdown.
pub fn markdown(report: &EvalReport) -> String {
    let c = &report.config;
    let s = &report.summary;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "girth eval: ranker `{}`, segmenter `{}`, top k {}, gripper `{}`, {} frames, {} objects{}\n",
        c.ranker.name(),
        c.segmenter.name(),
        c.top_k,
        c.gripper.name,
        s.frames,
        s.objects,
        if c.validate {
            format!(
                ", hold test ({} clutter)",
                match c.hold.clutter {
                    crate::sim::Clutter::Fixed => "fixed",
                    crate::sim::Clutter::Dynamic => "dynamic",
                }
            )
        } else {
            String::new()
        }
    );
    let _ = writeln!(out, "| figure | value |\n| --- | --- |");
    let rows: Vec<(&str, String)> = vec![
        ("objects graspable", s.objects_graspable.to_string()),
        ("objects with a grasp", s.objects_with_grasp.to_string()),
        ("coverage", pct(s.coverage)),
        ("top-1 success", pct(s.top1_success)),
        ("top-k success", pct(s.topk_success)),
        (
            "objects held (top-1)",
            s.objects_held.map_or("–".into(), |n| n.to_string()),
        ),
        (
            "top-1 success of graspable",
            pct(s.top1_success_of_graspable),
        ),
        (
            "no grasp: every candidate collided",
            s.collision_rejected.to_string(),
        ),
        ("IoU median", num(s.iou_median, 3)),
        ("diameter rel. error median", pct(s.diameter_rel_err_median)),
        ("length rel. error median", pct(s.length_rel_err_median)),
        ("volume rel. error median", pct(s.volume_rel_err_median)),
        ("ms per object (median)", num(s.ms_per_object_median, 0)),
        ("ms per hold trial (median)", num(s.ms_per_trial_median, 1)),
    ];
    for (k, v) in rows {
        let _ = writeln!(out, "| {k} | {v} |");
    }
    let mut kinds: BTreeMap<&str, Vec<ObjectResult>> = BTreeMap::new();
    for o in &report.objects {
        kinds.entry(o.kind.as_str()).or_default().push(o.clone());
    }
    let _ = writeln!(
        out,
        "\n| kind | objects | graspable | with grasp | held (top-1) | top-1 success | top-k success | IoU | diameter err. |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    );
    for (k, objs) in &kinds {
        let t = summarize(0, objs, c.validate);
        let _ = writeln!(
            out,
            "| {k} | {} | {} | {} | {} | {} | {} | {} | {} |",
            t.objects,
            t.objects_graspable,
            t.objects_with_grasp,
            t.objects_held.map_or("–".into(), |n| n.to_string()),
            pct(t.top1_success),
            pct(t.topk_success),
            num(t.iou_median, 3),
            pct(t.diameter_rel_err_median),
        );
    }
    out
}

/// Combines shard documents (each read from the path beside it) into the document one
/// unsharded run writes (timings aside). Refuses shards of different configs, two shards of
/// the same slice, slices of different counts, and missing slices.
pub fn merge(shards: Vec<(PathBuf, EvalReport)>) -> Result<EvalReport, EvalError> {
    let Some((first_path, first)) = shards.first() else {
        return Err(EvalError::Merge("no shard to merge".into()));
    };
    for (p, r) in &shards {
        if r.config != first.config {
            return Err(EvalError::Merge(format!(
                "{} and {} were run with different configs ({}); merge only shards of one run",
                first_path.display(),
                p.display(),
                config_difference(&first.config, &r.config)
            )));
        }
    }
    let named: Vec<(&Path, Option<&str>)> = shards
        .iter()
        .map(|(p, r)| (p.as_path(), r.run.shard.as_deref()))
        .collect();
    let slices: Vec<&EvalReport> = super::slice_order(&named)?
        .into_iter()
        .map(|k| &shards[k].1)
        .collect();
    let frames = slices.iter().map(|r| r.summary.frames).sum();
    let objects: Vec<ObjectResult> = slices
        .iter()
        .flat_map(|r| r.objects.iter().cloned())
        .collect();
    let summary = summarize(frames, &objects, first.config.validate);
    Ok(EvalReport {
        config: first.config.clone(),
        summary,
        objects,
        run: RunInfo {
            shard: None,
            jobs: None,
            wall_s: slices.iter().map(|r| r.run.wall_s).sum(),
            merged: slices.len(),
        },
    })
}

/// The fields in which two configs differ, `key: a vs b; …` (for a merge's refusal).
pub fn config_difference<T: Serialize>(a: &T, b: &T) -> String {
    let (Ok(serde_json::Value::Object(a)), Ok(serde_json::Value::Object(b))) =
        (serde_json::to_value(a), serde_json::to_value(b))
    else {
        return "unreadable".into();
    };
    let diff: Vec<String> = a
        .iter()
        .filter(|(k, v)| b.get(*k) != Some(v))
        .map(|(k, v)| {
            format!(
                "{k}: {v} vs {}",
                b.get(k).unwrap_or(&serde_json::Value::Null)
            )
        })
        .collect();
    diff.join("; ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn object(graspable: bool, grasps: usize, held: Option<bool>, collided: usize) -> ObjectResult {
        ObjectResult {
            frame: "f".into(),
            id: 1,
            kind: "can".into(),
            label: "can_1".into(),
            visible_fraction: Some(1.0),
            graspable: Some(graspable),
            true_width_m: Some(0.06),
            iou: Some(0.9),
            diameter_rel_err: None,
            length_rel_err: None,
            volume_rel_err: None,
            grasps: (0..grasps)
                .map(|i| GraspResult {
                    rank: i + 1,
                    score: None,
                    width_m: 0.06,
                    tcp_m: [0.0; 3],
                    approach: [0.0, 0.0, 1.0],
                    hold: held.map(|h| if h { "ok" } else { "dropped_lift" }.into()),
                    hold_detail: None,
                    trial_ms: Some(100.0 * (i + 1) as f64),
                    verify: None,
                    quat_xyzw: None,
                    opening_m: None,
                })
                .collect(),
            collision_rejected: collided,
            abstained: false,
            top1_hold: held,
            topk_hold: held,
            error: None,
            ms: 10.0,
            ms_stages: StageMs::default(),
            profile: Vec::new(),
        }
    }

    #[test]
    fn the_figures_are_over_the_graspable_objects() {
        let objs = vec![
            object(true, 2, Some(true), 0),
            object(true, 1, Some(false), 3),
            object(true, 0, None, 5),
            // Not graspable: held, but outside every success figure.
            object(false, 1, Some(true), 0),
        ];
        let s = summarize(2, &objs, true);
        assert_eq!((s.frames, s.objects, s.objects_graspable), (2, 4, 3));
        assert_eq!(s.objects_with_grasp, 2);
        assert_eq!(s.objects_held, Some(1));
        assert_eq!(s.coverage, Some(2.0 / 3.0));
        assert_eq!(s.top1_success, Some(0.5));
        assert_eq!(s.top1_success_of_graspable, Some(1.0 / 3.0));
        // Only the object left without a grasp counts as rejected by collision.
        assert_eq!(s.collision_rejected, 1);
        // Trials of every object: 100, 200, 100, 100 ms.
        assert_eq!(s.ms_per_trial_median, Some(100.0));
        assert_eq!(s.iou_median, Some(0.9));
        let s = summarize(2, &objs, false);
        assert_eq!((s.top1_success, s.objects_held), (None, None));
    }

    #[test]
    fn medians_of_odd_and_even_counts() {
        assert_eq!(median(vec![3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(vec![4.0, 1.0, 2.0, 3.0]), Some(2.5));
        assert_eq!(median(vec![f64::NAN]), None);
    }
}
