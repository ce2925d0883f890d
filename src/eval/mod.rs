//! `girth eval`: the whole pipeline run over a data set and measured against its ground truth.
//!
//! ```text
//! DATASET (CLUBS layout) ─► frame list ─► [--shard i/n: slice i] ─► for every frame, every label:
//!     segment (label polygon | RGB-D region segmenter from one prompt) ─► IoU against the truth
//!     measure ─► diameter / length / volume errors against the truth
//!     plan (ranker: girth | paper | random | highest) or search (exhaustive)
//!     [--validate] hold test (sim::hold) on the top k until one holds
//! ─► EvalReport {config, summary, objects, run}
//! ```
//!
//! Objects are evaluated in parallel (rayon; `jobs` threads) and reported in a fixed order: the
//! frame list's (scenes, sensors and timestamps sorted), then the frame's labels'. Every random
//! choice (the `random` ranker, nothing else) is seeded from `seed`, the frame and the object, so
//! the result does not depend on the thread count or on the slice a frame falls in.
//!
//! The population: an object is *graspable* when at least half of it is visible (truth
//! `visible_fraction` ≥ 0.5) and its narrowest true width (the smallest of its drawn dimensions:
//! diameter, neck, width/height/depth, length; not a mug's handle reach or a banana's bend) is
//! within the gripper's maximum opening. Every success figure is over the graspable objects (see
//! [`report::summarize`]).
//!
//! Modules: [`report`] (the JSON, its summary, markdown and merge), `object` (one object),
//! `truth` (the true masks, widths and errors), [`exhaustive`] (the reference search; `girth clear
//! --ranker exhaustive` runs it on its own bodies), [`plots`].

pub mod clicks;
pub mod exhaustive;
mod frame;
mod object;
pub mod plots;
pub mod report;
mod truth;

use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::gripper::Gripper;
use crate::io::clubs::{CalibrationSource, ClubsError, list_scenes};
use crate::sim::HoldParams;

pub use report::{EvalReport, GraspResult, ObjectResult, RunInfo, StageMs, Summary, merge};

/// Errors of an evaluation.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EvalError {
    /// The data set cannot be listed or a frame cannot be read.
    #[error(transparent)]
    Clubs(#[from] ClubsError),
    /// The data set has no frames.
    #[error("{0}: no frames (no <scene>/<sensor>/rgb_images/<ts>_rgb.png under it)")]
    Empty(PathBuf),
    /// An option is out of range.
    #[error("{0}")]
    BadOption(String),
    /// `exhaustive` needs ground truth.
    #[error("the exhaustive reference needs generated frames with truth/: {0} has none")]
    NoTruth(String),
    /// The worker threads could not be started.
    #[error("starting {jobs} worker threads: {why}")]
    Threads {
        /// Threads asked for.
        jobs: usize,
        /// Why not.
        why: String,
    },
    /// A plot could not be drawn.
    #[error("drawing a plot: {0}")]
    Plot(String),
    /// Shards cannot be merged.
    #[error("{0}")]
    Merge(String),
    /// A truth mesh or collision parts could not be read.
    #[error("frame {frame}: {source}")]
    Sim {
        /// The frame.
        frame: String,
        /// The error.
        source: crate::sim::SimError,
    },
}

/// The ranking evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EvalRanker {
    /// girth's planner (default).
    #[default]
    Girth,
    /// The reference code of *Measure Anything*.
    Paper,
    /// A seeded random order of the candidates that pass the gates and the collision check.
    Random,
    /// The gated, collision-free candidate whose contact midpoint is highest above the support
    /// first.
    Highest,
    /// Not a planner: hand poses sampled from the true geometry, pruned by collision, tried in
    /// the hold test until one holds (generated sets only).
    Exhaustive,
}

impl EvalRanker {
    /// The name on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            EvalRanker::Girth => "girth",
            EvalRanker::Paper => "paper",
            EvalRanker::Random => "random",
            EvalRanker::Highest => "highest",
            EvalRanker::Exhaustive => "exhaustive",
        }
    }
}

/// Where each object's mask comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EvalSegmenter {
    /// The label polygon (default).
    #[default]
    Labels,
    /// girth's RGB-D region segmenter from one positive prompt at the point of the true
    /// instance mask deepest inside it (the label's mask without truth).
    Rgbd,
    /// Segment Anything over ONNX Runtime ([`EvalOptions::prompt_segmenter`]) from the same
    /// prompt as `rgbd`.
    Sam,
}

impl EvalSegmenter {
    /// The name on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            EvalSegmenter::Labels => "labels",
            EvalSegmenter::Rgbd => "rgbd",
            EvalSegmenter::Sam => "sam",
        }
    }
}

/// Slice `index` (0-based) of `count` deterministic slices of the frame list: the frames
/// `[index·N/count, (index+1)·N/count)` of the N frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 0-based slice.
    pub index: usize,
    /// Number of slices.
    pub count: usize,
}

impl Shard {
    /// The range of frame indices of this slice among `n` frames.
    pub fn range(&self, n: usize) -> std::ops::Range<usize> {
        (self.index * n / self.count)..((self.index + 1) * n / self.count)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| format!("`{s}` is not i/n (e.g. 0/4)"))?;
        let index: usize = i
            .trim()
            .parse()
            .map_err(|_| format!("`{s}`: slice `{i}` is not a number"))?;
        let count: usize = n
            .trim()
            .parse()
            .map_err(|_| format!("`{s}`: count `{n}` is not a number"))?;
        if count == 0 || index >= count {
            return Err(format!(
                "`{s}`: the slice must be 0 ≤ i < n (i is 0-based, as JOB_COMPLETION_INDEX)"
            ));
        }
        Ok(Self { index, count })
    }
}

/// The slices of one sharded run, checked: each shard's `"i/n"` (`None`: not a shard) parsed,
/// every slice of one `n` once, none missing. Returns the indices into `shards` in slice order.
/// `girth eval merge` and `girth clear merge` both check their shards with it.
pub fn slice_order(shards: &[(&Path, Option<&str>)]) -> Result<Vec<usize>, EvalError> {
    let mut slices: Vec<(Shard, &Path, usize)> = Vec::new();
    for (k, &(p, s)) in shards.iter().enumerate() {
        let Some(s) = s else {
            return Err(EvalError::Merge(format!(
                "{} is not a shard (its shard is null: a whole run or a merge)",
                p.display()
            )));
        };
        let s: Shard = s
            .parse()
            .map_err(|e| EvalError::Merge(format!("{}: shard: {e}", p.display())))?;
        if let Some((o, op, _)) = slices.iter().find(|(o, _, _)| o.count != s.count) {
            return Err(EvalError::Merge(format!(
                "{} is slice {s} but {} is slice {o}: shards of one run share n",
                p.display(),
                op.display()
            )));
        }
        if let Some((_, op, _)) = slices.iter().find(|(o, _, _)| o.index == s.index) {
            return Err(EvalError::Merge(format!(
                "{} and {} are both slice {s}: overlapping slices would count their items twice",
                op.display(),
                p.display()
            )));
        }
        slices.push((s, p, k));
    }
    let Some(n) = slices.first().map(|s| s.0.count) else {
        return Err(EvalError::Merge("no shard to merge".into()));
    };
    let missing: Vec<String> = (0..n)
        .filter(|i| !slices.iter().any(|(s, _, _)| s.index == *i))
        .map(|i| format!("{i}/{n}"))
        .collect();
    if !missing.is_empty() {
        return Err(EvalError::Merge(format!(
            "slices {} are missing: the merge of a part of the run is not the whole run",
            missing.join(", ")
        )));
    }
    slices.sort_by_key(|(s, _, _)| s.index);
    Ok(slices.into_iter().map(|(_, _, k)| k).collect())
}

/// The gripper as the config records it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GripperConfig {
    /// Its name (the URDF's robot name).
    pub name: String,
    /// The URDF as given.
    pub urdf: String,
    /// Maximum opening, m.
    pub max_width_m: f64,
    /// Minimum opening, m.
    pub min_width_m: f64,
}

/// Every option that changes a result, and the hold protocol (`config` in the JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalConfig {
    /// The data set folder as given.
    pub dataset: String,
    /// Frames in the whole data set (every slice's run agrees on it).
    pub frames_total: usize,
    /// The gripper.
    pub gripper: GripperConfig,
    /// Grasps kept per object (and tried in the hold test).
    pub top_k: usize,
    /// The ranker.
    pub ranker: EvalRanker,
    /// The segmenter.
    pub segmenter: EvalSegmenter,
    /// Hold trials ran.
    pub validate: bool,
    /// The planner's own simulation reordered the top k (`--verify`).
    #[serde(default)]
    pub verify: bool,
    /// Its budget (most grasps simulated per object).
    #[serde(default)]
    pub verify_budget: usize,
    /// No grasp when none held in it (`--abstain`).
    #[serde(default)]
    pub abstain: bool,
    /// The girth ranker's pad gates (`ScoreOptions::pad_gates`; off with `--no-pad-gates`).
    #[serde(default = "crate::grasp::score::default_pad_gates")]
    pub pad_gates: bool,
    /// The gravity family tried where nothing else was free (`PlanOptions::gravity_family`,
    /// `--gravity-family`).
    #[serde(default)]
    pub gravity_family: bool,
    /// The axial family where nothing was free (`PlanOptions::axial_family`,
    /// `--axial-family`).
    #[serde(default)]
    pub axial_family: bool,
    /// Seed of every random choice.
    pub seed: u64,
    /// Most hold trials per object of the `exhaustive` search.
    pub budget: usize,
    /// Least visible fraction of a graspable object.
    pub min_visible_fraction: f64,
    /// The population's rule, in words.
    pub graspable_rule: String,
    /// The hold protocol and physics setup (`sim::HoldParams`).
    pub hold: HoldParams,
}

/// Options of [`evaluate`].
#[derive(Debug, Clone)]
pub struct EvalOptions {
    /// Grasps kept per object (default 7).
    pub top_k: usize,
    /// The ranker (default `girth`).
    pub ranker: EvalRanker,
    /// The segmenter (default `labels`).
    pub segmenter: EvalSegmenter,
    /// The segmenter of the one-prompt segmenters (`rgbd`, `sam`): `None` is girth's RGB-D region
    /// segmenter; `sam` needs a loaded `segment::sam::SamSegmenter` here.
    pub prompt_segmenter: Option<std::sync::Arc<dyn crate::segment::Segmenter>>,
    /// Run the hold test (default off).
    pub validate: bool,
    /// Verify the top k in girth's own simulation of its model of the scene before the hold
    /// test, ranking the first that held first (`pipeline::verify_plan`; default off).
    pub verify: bool,
    /// Most grasps verified per object (default 7).
    pub verify_budget: usize,
    /// With `verify`: no grasp when none held in it (default off).
    pub abstain: bool,
    /// The girth ranker's pad gates (`ScoreOptions::pad_gates`, default on).
    pub pad_gates: bool,
    /// The gravity family (`PlanOptions::gravity_family`, default off).
    pub gravity_family: bool,
    /// The axial family (`PlanOptions::axial_family`, default off).
    pub axial_family: bool,
    /// Seed (default 0).
    pub seed: u64,
    /// `exhaustive`'s trial budget per object (default 20).
    pub budget: usize,
    /// The slice of the frame list (default: every frame).
    pub shard: Option<Shard>,
    /// Worker threads (default: every core).
    pub jobs: Option<usize>,
    /// The hold protocol.
    pub hold: HoldParams,
    /// Calibrations of real CLUBS frames.
    pub calibration: CalibrationSource,
}

impl Default for EvalOptions {
    fn default() -> Self {
        Self {
            top_k: 7,
            ranker: EvalRanker::Girth,
            segmenter: EvalSegmenter::Labels,
            prompt_segmenter: None,
            validate: false,
            verify: false,
            verify_budget: 7,
            abstain: false,
            pad_gates: true,
            gravity_family: false,
            axial_family: false,
            seed: 0,
            budget: 20,
            shard: None,
            jobs: None,
            hold: HoldParams::default(),
            calibration: CalibrationSource::Presets,
        }
    }
}

/// The least visible fraction of a graspable object.
pub const MIN_VISIBLE_FRACTION: f64 = 0.5;

/// One frame of the data set.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FrameRef {
    /// `<scene>/<sensor>/<timestamp>`.
    pub name: String,
    /// The sensor folder.
    pub dir: PathBuf,
    /// The timestamp.
    pub timestamp: String,
}

/// Every frame under `root`, sorted by scene, sensor and timestamp.
pub fn frame_list(root: &Path) -> Result<Vec<FrameRef>, EvalError> {
    let mut out = Vec::new();
    for scene in list_scenes(root)? {
        for sensor in &scene.sensors {
            for ts in &sensor.timestamps {
                out.push(FrameRef {
                    name: format!("{}/{}/{}", scene.name, sensor.sensor, ts),
                    dir: sensor.dir.clone(),
                    timestamp: ts.clone(),
                });
            }
        }
    }
    if out.is_empty() {
        return Err(EvalError::Empty(root.to_path_buf()));
    }
    Ok(out)
}

/// What the evaluation reports while it runs (to draw a progress bar).
#[derive(Debug, Clone, Copy)]
pub enum Progress<'a> {
    /// A frame was read: its objects are queued.
    Queued(usize),
    /// One object is done.
    Done(&'a ObjectResult),
}

/// Evaluates `opts.ranker` with `gripper` (read from `urdf`, as recorded) on the frames of
/// `dataset` (its slice `opts.shard`), calling `progress` from the worker threads.
pub fn evaluate(
    dataset: &Path,
    gripper: &Gripper,
    urdf: &str,
    opts: &EvalOptions,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<EvalReport, EvalError> {
    let t0 = Instant::now();
    if opts.top_k == 0 {
        return Err(EvalError::BadOption("--top-k must be at least 1".into()));
    }
    if opts.verify && opts.verify_budget == 0 {
        return Err(EvalError::BadOption(
            "--verify-budget must be at least 1".into(),
        ));
    }
    if opts.budget == 0 {
        return Err(EvalError::BadOption("--budget must be at least 1".into()));
    }
    opts.hold
        .validate()
        .map_err(|e| EvalError::BadOption(format!("the hold protocol: {e}")))?;
    let frames = frame_list(dataset)?;
    let range = opts
        .shard
        .map_or(0..frames.len(), |s| s.range(frames.len()));
    let config = EvalConfig {
        dataset: dataset.display().to_string(),
        frames_total: frames.len(),
        gripper: GripperConfig {
            name: gripper.name.clone(),
            urdf: urdf.to_string(),
            max_width_m: gripper.max_width_m,
            min_width_m: gripper.min_width_m,
        },
        top_k: opts.top_k,
        ranker: opts.ranker,
        segmenter: opts.segmenter,
        validate: opts.validate,
        verify: opts.verify,
        verify_budget: if opts.verify { opts.verify_budget } else { 0 },
        abstain: opts.verify && opts.abstain,
        pad_gates: opts.pad_gates,
        gravity_family: opts.gravity_family,
        axial_family: opts.axial_family,
        seed: opts.seed,
        budget: opts.budget,
        min_visible_fraction: MIN_VISIBLE_FRACTION,
        graspable_rule: format!(
            "truth visible_fraction >= {MIN_VISIBLE_FRACTION} and the narrowest true width (the smallest drawn dimension: diameter, neck, width/height/depth, length; not a handle reach, bend radius or arc length) <= the gripper's max opening"
        ),
        hold: opts.hold.clone(),
    };
    let jobs = opts.jobs.unwrap_or_else(rayon::current_num_threads).max(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| EvalError::Threads {
            jobs,
            why: e.to_string(),
        })?;
    let slice = &frames[range];
    let per_frame: Vec<Result<Vec<ObjectResult>, EvalError>> = pool.install(|| {
        slice
            .par_iter()
            .map(|f| object::evaluate_frame(f, gripper, opts, progress))
            .collect()
    });
    let mut objects = Vec::new();
    for r in per_frame {
        objects.extend(r?);
    }
    let summary = report::summarize(slice.len(), &objects, opts.validate);
    Ok(EvalReport {
        config,
        summary,
        objects,
        run: RunInfo {
            shard: opts.shard.map(|s| s.to_string()),
            jobs: Some(jobs),
            wall_s: t0.elapsed().as_secs_f64(),
            merged: 0,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_slices_of_a_frame_list_cover_it_once_in_order() {
        for n_frames in [0, 1, 3, 7, 20] {
            for count in 1..=9 {
                let mut covered = Vec::new();
                for index in 0..count {
                    let s: Shard = format!("{index}/{count}").parse().unwrap();
                    covered.extend(s.range(n_frames));
                }
                assert_eq!(covered, (0..n_frames).collect::<Vec<_>>(), "{count}");
            }
        }
    }

    #[test]
    fn a_shard_is_i_of_n_with_i_below_n() {
        assert_eq!(
            "2/4".parse::<Shard>().unwrap(),
            Shard { index: 2, count: 4 }
        );
        assert_eq!(Shard { index: 2, count: 4 }.to_string(), "2/4");
        for bad in ["4/4", "1/0", "x/2", "1", "-1/2"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }
}
