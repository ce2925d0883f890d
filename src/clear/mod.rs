//! `girth clear`: the clutter-removal benchmark of VGN and GIGA on generated Clubs-style bins.
//!
//! ```text
//! round r (seed = scene_seed(S, r)): the scene generator's layout and settle ─► one camera pose
//! repeat:
//!     render the RGB-D frame of the bin as it is now (the generator's renderer and noise)
//!     segment every visible object (labels: the rendered instance mask; rgbd: the RGB-D
//!     segmenter's whole-bin mode, each segment matched to the object under most of it)
//!     plan grasps on each (ranker girth | paper | random | highest)
//!     take the best grasp in the bin, across objects
//!     hold test (sim::replay) with the other objects dynamic
//!     held: the object leaves the bin; either way the bodies stay where the trial left them
//!     and the rest settles again (scene::settle::resettle: the generator's physics)
//! until the bin is empty, 2 consecutive failures, or no grasp on any object
//! ─► ClearReport {config, summary, rounds}
//! ```
//!
//! A planner does not try again a pose that the hold test's pre-check refused (the open hand
//! touched something at the grasp or pre-grasp pose, or on the approach): nothing moved, so the
//! next frame would give the same plan. Until the bin next moves, its next plans leave out
//! grasps within 15 mm and 25° of every refused pose (the object's next best grasp, or another
//! object's); the refusal still counts as a failure.
//!
//! Rounds run in parallel (rayon, `jobs` threads) and are reported in round order; every random
//! choice of a round (its objects, layout, camera, depth noise, the `random` ranker's pick) is
//! drawn from its own seed, so a round's result does not depend on the thread count or the
//! shard it falls in. Round `r`'s first frame is the frame `girth scene generate --seed S
//! --objects MIN..MAX` writes for `box_<r+1>` (the same seed, layout, camera and noise).
//!
//! The figures are VGN's, pooled over rounds ([`summarize`]): grasp success rate = successes /
//! attempts, declutter rate = objects removed / objects placed (the objects in the box after the
//! first settle; one left the box by a push or a drop is not removed).
//!
//! The cross-object choice: `girth` and `paper` take the highest score of every object's best
//! grasp, `highest` the gated, collision-free grasp whose contact midpoint is highest above the
//! box floor, `random` one of every object's gated, collision-free grasps uniformly (seeded by
//! the round and the attempt).
//!
//! `exhaustive` is not a planner but the reference of what this hand can physically clear: it
//! reads the truth (the bodies themselves, every object in the bin, seen or not), lists each
//! object's first `budget` collision-free poses of `girth eval --ranker exhaustive`'s search
//! ([`crate::eval::exhaustive::candidates`]), orders the objects by their highest such pose
//! (the TCP's height above the box floor, highest first), and runs the hold test on each
//! object's poses in turn, the bin as it is (what-if trials), until one holds; that trial is
//! the attempt, and its outcome is applied as for a planner. When none holds the attempt fails
//! and the round ends: the what-if trials left the bin as it was, so a second attempt would
//! repeat the first.

mod round;

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::eval::report::{config_difference, median};
use crate::eval::{EvalError, EvalRanker, GripperConfig, Shard, slice_order};
use crate::gripper::Gripper;
use crate::scene::SceneError;
use crate::sim::{Clutter, HoldParams, HoldResult, Stage};

/// Errors of a clutter-removal run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ClearError {
    /// An option is out of range.
    #[error("{0}")]
    BadOption(String),
    /// A round's bin could not be generated or rendered.
    #[error("round {round} (seed {seed}): {source}")]
    Scene {
        /// 1-based round.
        round: usize,
        /// Its seed.
        seed: u64,
        /// What failed.
        source: SceneError,
    },
    /// A hold trial could not be set up.
    #[error("round {round} (seed {seed}), attempt {attempt}: {why}")]
    Sim {
        /// 1-based round.
        round: usize,
        /// Its seed.
        seed: u64,
        /// 1-based attempt.
        attempt: usize,
        /// What failed.
        why: String,
    },
    /// A frame could not be written (`--frames`).
    #[error("cannot write {path}: {why}")]
    Write {
        /// The file.
        path: PathBuf,
        /// Why not.
        why: String,
    },
    /// The worker threads could not be started.
    #[error("starting {jobs} worker threads: {why}")]
    Threads {
        /// Threads asked for.
        jobs: usize,
        /// Why not.
        why: String,
    },
    /// Shards cannot be merged.
    #[error(transparent)]
    Merge(#[from] EvalError),
}

/// Where each object's mask comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ClearSegmenter {
    /// The rendered instance mask of every visible object (default).
    #[default]
    Labels,
    /// The RGB-D segmenter's whole-bin mode (`segment::RgbdSegmenter::segment_all`), with no
    /// prompts; each segment grasped as the object that holds most of its pixels.
    Rgbd,
}

impl ClearSegmenter {
    /// The name on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            ClearSegmenter::Labels => "labels",
            ClearSegmenter::Rgbd => "rgbd",
        }
    }
}

/// Consecutive failed attempts that end a round (VGN's rule).
pub const MAX_CONSECUTIVE_FAILURES: usize = 2;

/// Every option that changes a result, and the hold protocol (`config` in the JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClearConfig {
    /// The gripper.
    pub gripper: GripperConfig,
    /// The ranker.
    pub ranker: EvalRanker,
    /// The segmenter.
    pub segmenter: ClearSegmenter,
    /// The run's seed (round r's seed is `scene::generate::scene_seed(seed, r)`).
    pub seed: u64,
    /// Rounds of the whole run (every shard's run agrees on it).
    pub rounds: usize,
    /// Objects dropped per bin, inclusive range.
    pub objects_min: usize,
    /// Upper end of the range.
    pub objects_max: usize,
    /// The sensor rendered.
    pub sensor: String,
    /// Consecutive failures that end a round.
    pub max_consecutive_failures: usize,
    /// The girth ranker's pad gates (`ScoreOptions::pad_gates`; off with `--no-pad-gates`).
    #[serde(default = "crate::grasp::score::default_pad_gates")]
    pub pad_gates: bool,
    /// The hold protocol (the other objects dynamic).
    pub hold: HoldParams,
    /// `--verify` (its budget per attempt; 0 without).
    #[serde(default)]
    pub verify_budget: usize,
    /// `exhaustive`: most hold trials per object (`--budget`); absent for the planners.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub budget: Option<usize>,
    /// The slice of the rounds this run ran, `"i/n"`; null for a whole run or a merge.
    pub shard: Option<String>,
}

/// VGN's figures, pooled over the rounds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClearSummary {
    /// Rounds.
    pub rounds: usize,
    /// Objects placed (in the box after the first settle).
    pub objects: usize,
    /// Grasps attempted.
    pub attempts: usize,
    /// Attempts whose object was held (and removed).
    pub successes: usize,
    /// Successes / attempts (null without attempts).
    pub grasp_success_rate: Option<f64>,
    /// Objects removed / objects placed (null without objects).
    pub declutter_rate: Option<f64>,
    /// Median wall time of an attempt (render, segment, plan, hold, settle), ms.
    pub ms_per_attempt_median: Option<f64>,
}

/// The hold test of an attempt.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AttemptHold {
    /// Held to the end of the protocol.
    pub success: bool,
    /// Where the trial ended (`collision`, `approach`, `no_contact`, `dropped_lift`,
    /// `dropped_tug`, `dropped_shake`, `ok`).
    pub stage: Stage,
    /// Why it ended there.
    pub detail: String,
    /// Largest slip of the object relative to the hand, metres.
    pub slip_m: f64,
    /// How far the object moved while the fingers closed, metres.
    pub object_motion_close_m: f64,
    /// Deepest interpenetration over the trial, metres.
    pub penetration_max_m: f64,
    /// Wall time of the trial, ms.
    pub wall_ms: f64,
}

impl From<&HoldResult> for AttemptHold {
    fn from(r: &HoldResult) -> Self {
        Self {
            success: r.success,
            stage: r.stage,
            detail: r.detail.clone(),
            slip_m: r.slip_m,
            object_motion_close_m: r.object_motion_close_m,
            penetration_max_m: r.penetration_max_m,
            wall_ms: r.wall_ms,
        }
    }
}

/// One grasp attempt.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Attempt {
    /// The object's label (as in the round's first frame: `<kind>_<n>`).
    pub label: String,
    /// Its kind.
    pub kind: String,
    /// The ranker's score of the grasp: girth's or the paper's score; `highest`: the contact
    /// midpoint's height above the box floor, m; `random`: null.
    pub score: Option<f64>,
    /// With `--verify`: the grasp held in the planner's own simulation of its model of the bin
    /// (`false`: none of the simulated ones did, and the unverified best was taken); null
    /// without `--verify`.
    #[serde(default)]
    pub verified: Option<bool>,
    /// The hold test.
    pub hold: AttemptHold,
    /// Objects in the bin before the attempt.
    pub in_bin: usize,
    /// Objects segmented in the frame (visible).
    pub segmented: usize,
    /// Objects with at least one gated, collision-free grasp.
    pub with_grasp: usize,
    /// Objects that left the box (pushed or dropped out) in the trial and the settle after it.
    pub lost: usize,
    /// `exhaustive`: the hold trials simulated for the attempt (every object's what-if trials
    /// up to the one that held); absent for the planners.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trials: Option<usize>,
    /// Wall time of the attempt: render, segment, plan, hold, settle, ms.
    pub ms: f64,
}

/// Why a round ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stop {
    /// The bin is empty.
    Empty,
    /// Two consecutive attempts failed (`exhaustive`: one, see the [module docs](self)).
    Failures,
    /// No object has a gated, collision-free grasp (or none is visible; `exhaustive`: no object
    /// has a collision-free pose).
    NoGrasp,
}

impl Stop {
    /// The name in JSON.
    pub fn name(self) -> &'static str {
        match self {
            Stop::Empty => "empty",
            Stop::Failures => "failures",
            Stop::NoGrasp => "no_grasp",
        }
    }
}

/// One round.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RoundResult {
    /// The round's seed.
    pub seed: u64,
    /// Objects placed (in the box after the first settle).
    pub objects: usize,
    /// The attempts, in order.
    pub attempts: Vec<Attempt>,
    /// Why it ended.
    pub stop: Stop,
}

impl RoundResult {
    /// Objects removed (held).
    pub fn removed(&self) -> usize {
        self.attempts.iter().filter(|a| a.hold.success).count()
    }
}

/// The document `girth clear --json` writes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClearReport {
    /// Every option that changes a result.
    pub config: ClearConfig,
    /// The figures.
    pub summary: ClearSummary,
    /// Every round, in round order.
    pub rounds: Vec<RoundResult>,
}

/// Options of [`clear`].
#[derive(Debug, Clone)]
pub struct ClearOptions {
    /// Rounds (default 1).
    pub rounds: usize,
    /// Seed (default 0).
    pub seed: u64,
    /// The ranker (default `girth`; `exhaustive`: the reference, see the [module docs](self)).
    pub ranker: EvalRanker,
    /// The segmenter (default `labels`).
    pub segmenter: ClearSegmenter,
    /// Objects dropped per bin, inclusive (default 5..=12).
    pub objects: (usize, usize),
    /// The slice of the rounds (default: every round).
    pub shard: Option<Shard>,
    /// Worker threads (default: every core).
    pub jobs: Option<usize>,
    /// The hold protocol; its `clutter` is set to dynamic.
    pub hold: HoldParams,
    /// Verify before choosing (`girth` and `paper`): the best-scored objects' grasps simulated
    /// on girth's own model of the bin until one holds (default off).
    pub verify: bool,
    /// Most verification trials per attempt (default 7).
    pub verify_budget: usize,
    /// `exhaustive`: most hold trials per object (default 20, as `girth eval`'s).
    pub budget: usize,
    /// The girth ranker's pad gates (`ScoreOptions::pad_gates`, default on).
    pub pad_gates: bool,
    /// Write each attempt's frame, the grasp drawn, to `<dir>/round_<r>/attempt_<a>.png`.
    pub frames_dir: Option<PathBuf>,
}

impl Default for ClearOptions {
    fn default() -> Self {
        Self {
            rounds: 1,
            seed: 0,
            ranker: EvalRanker::Girth,
            segmenter: ClearSegmenter::Labels,
            objects: (5, 12),
            shard: None,
            jobs: None,
            hold: HoldParams::default(),
            verify: false,
            verify_budget: 7,
            budget: 20,
            pad_gates: true,
            frames_dir: None,
        }
    }
}

/// Most rounds of one run.
pub const MAX_ROUNDS: usize = 100_000;

/// Runs the rounds of `opts` (its slice `opts.shard`) with `gripper` (read from `urdf`, as
/// recorded), calling `progress` from the worker threads as each round ends.
pub fn clear(
    gripper: &Gripper,
    urdf: &str,
    opts: &ClearOptions,
    progress: &(dyn Fn(&RoundResult) + Sync),
) -> Result<ClearReport, ClearError> {
    if opts.rounds == 0 || opts.rounds > MAX_ROUNDS {
        return Err(ClearError::BadOption(format!(
            "--rounds {}: need 1..={MAX_ROUNDS}",
            opts.rounds
        )));
    }
    let (lo, hi) = opts.objects;
    if lo == 0 || lo > hi || hi > 60 {
        return Err(ClearError::BadOption(format!(
            "--objects {lo}..{hi}: need 1 ≤ MIN ≤ MAX ≤ 60"
        )));
    }
    if opts.ranker == EvalRanker::Exhaustive && opts.budget == 0 {
        return Err(ClearError::BadOption("--budget must be at least 1".into()));
    }
    let hold = HoldParams {
        clutter: Clutter::Dynamic,
        ..opts.hold.clone()
    };
    hold.validate()
        .map_err(|e| ClearError::BadOption(format!("the hold protocol: {e}")))?;
    if opts.jobs == Some(0) {
        return Err(ClearError::BadOption("--jobs must be at least 1".into()));
    }
    let spec = round::scene_spec(opts);
    let config = ClearConfig {
        gripper: GripperConfig {
            name: gripper.name.clone(),
            urdf: urdf.to_string(),
            max_width_m: gripper.max_width_m,
            min_width_m: gripper.min_width_m,
        },
        ranker: opts.ranker,
        segmenter: opts.segmenter,
        seed: opts.seed,
        rounds: opts.rounds,
        objects_min: lo,
        objects_max: hi,
        sensor: spec.sensor.name().to_string(),
        max_consecutive_failures: MAX_CONSECUTIVE_FAILURES,
        pad_gates: opts.pad_gates,
        hold: hold.clone(),
        verify_budget: if opts.verify { opts.verify_budget } else { 0 },
        budget: (opts.ranker == EvalRanker::Exhaustive).then_some(opts.budget),
        shard: opts.shard.map(|s| s.to_string()),
    };
    let view = round::View::new(&spec).map_err(|source| ClearError::Scene {
        round: 0,
        seed: opts.seed,
        source,
    })?;
    let jobs = opts.jobs.unwrap_or_else(rayon::current_num_threads).max(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| ClearError::Threads {
            jobs,
            why: e.to_string(),
        })?;
    let range = opts.shard.map_or(0..opts.rounds, |s| s.range(opts.rounds));
    let ctx = round::Ctx {
        gripper,
        opts,
        hold: &hold,
        spec: &spec,
        view: &view,
    };
    let results: Vec<Result<RoundResult, ClearError>> = pool.install(|| {
        range
            .into_par_iter()
            .map(|r| {
                let res = ctx.round(r);
                if let Ok(rr) = &res {
                    progress(rr);
                }
                res
            })
            .collect()
    });
    let rounds = results.into_iter().collect::<Result<Vec<_>, _>>()?;
    Ok(ClearReport {
        config,
        summary: summarize(&rounds),
        rounds,
    })
}

/// VGN's figures over `rounds`.
pub fn summarize(rounds: &[RoundResult]) -> ClearSummary {
    let objects: usize = rounds.iter().map(|r| r.objects).sum();
    let attempts: usize = rounds.iter().map(|r| r.attempts.len()).sum();
    let successes: usize = rounds.iter().map(RoundResult::removed).sum();
    let rate = |a: usize, b: usize| (b > 0).then(|| a as f64 / b as f64);
    ClearSummary {
        rounds: rounds.len(),
        objects,
        attempts,
        successes,
        grasp_success_rate: rate(successes, attempts),
        declutter_rate: rate(successes, objects),
        ms_per_attempt_median: median(
            rounds
                .iter()
                .flat_map(|r| r.attempts.iter().map(|a| a.ms))
                .collect(),
        ),
    }
}

/// Combines shard documents (each read from the path beside it) into the document one unsharded
/// run writes (timings aside). Refuses shards of different configs, two shards of one slice,
/// slices of different counts, and missing slices (the checks of `girth eval merge`).
pub fn merge(shards: Vec<(PathBuf, ClearReport)>) -> Result<ClearReport, ClearError> {
    let Some((first_path, first)) = shards.first() else {
        return Err(EvalError::Merge("no shard to merge".into()).into());
    };
    let unsharded = |c: &ClearConfig| ClearConfig {
        shard: None,
        ..c.clone()
    };
    let base = unsharded(&first.config);
    for (p, r) in &shards {
        let c = unsharded(&r.config);
        if c != base {
            return Err(EvalError::Merge(format!(
                "{} and {} were run with different configs ({}); merge only shards of one run",
                first_path.display(),
                p.display(),
                config_difference(&base, &c)
            ))
            .into());
        }
    }
    let named: Vec<(&Path, Option<&str>)> = shards
        .iter()
        .map(|(p, r)| (p.as_path(), r.config.shard.as_deref()))
        .collect();
    let rounds: Vec<RoundResult> = slice_order(&named)?
        .into_iter()
        .flat_map(|k| shards[k].1.rounds.iter().cloned())
        .collect();
    Ok(ClearReport {
        config: base,
        summary: summarize(&rounds),
        rounds,
    })
}

fn pct(v: Option<f64>) -> String {
    v.map_or("–".into(), |v| format!("{:.1} %", v * 100.0))
}

/// The summary as markdown: VGN's figures, attempts per round, how the attempts ended, why the
/// rounds ended, time per attempt.
pub fn markdown(report: &ClearReport) -> String {
    use std::collections::BTreeMap;
    use std::fmt::Write as _;
    let c = &report.config;
    let s = &report.summary;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "girth clear: ranker `{}`, segmenter `{}`, gripper `{}`, seed {}, {} rounds of {}..{} \
         objects\n",
        c.ranker.name(),
        c.segmenter.name(),
        c.gripper.name,
        c.seed,
        s.rounds,
        c.objects_min,
        c.objects_max
    );
    let _ = writeln!(out, "| figure | value |\n| --- | --- |");
    let per_round = if s.rounds > 0 {
        format!("{:.2}", s.attempts as f64 / s.rounds as f64)
    } else {
        "–".into()
    };
    let rows = [
        ("rounds", s.rounds.to_string()),
        ("objects placed", s.objects.to_string()),
        ("attempts", s.attempts.to_string()),
        ("successes (objects removed)", s.successes.to_string()),
        ("grasp success rate", pct(s.grasp_success_rate)),
        ("declutter rate", pct(s.declutter_rate)),
        ("attempts per round", per_round),
        (
            "objects lost (left the box)",
            report
                .rounds
                .iter()
                .flat_map(|r| &r.attempts)
                .map(|a| a.lost)
                .sum::<usize>()
                .to_string(),
        ),
        (
            "ms per attempt (median)",
            s.ms_per_attempt_median
                .map_or("–".into(), |v| format!("{v:.0}")),
        ),
    ];
    for (k, v) in rows {
        let _ = writeln!(out, "| {k} | {v} |");
    }
    let trials: Vec<usize> = report
        .rounds
        .iter()
        .flat_map(|r| &r.attempts)
        .filter_map(|a| a.trials)
        .collect();
    if !trials.is_empty() {
        let _ = writeln!(
            out,
            "| hold trials simulated (what-if, `exhaustive`) | {} |",
            trials.iter().sum::<usize>()
        );
    }
    let mut stages: BTreeMap<&str, usize> = BTreeMap::new();
    for a in report.rounds.iter().flat_map(|r| &r.attempts) {
        *stages.entry(a.hold.stage.name()).or_default() += 1;
    }
    let _ = writeln!(out, "\n| attempt ended | attempts |\n| --- | --- |");
    for (k, v) in &stages {
        let _ = writeln!(out, "| {k} | {v} |");
    }
    let mut stops: BTreeMap<&str, usize> = BTreeMap::new();
    for r in &report.rounds {
        *stops.entry(r.stop.name()).or_default() += 1;
    }
    let _ = writeln!(out, "\n| round ended | rounds |\n| --- | --- |");
    for (k, v) in &stops {
        let _ = writeln!(out, "| {k} | {v} |");
    }
    out
}
