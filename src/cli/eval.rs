//! `girth eval`: the pipeline over a data set against its ground truth, and `girth eval merge`.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::{Args, Subcommand, ValueEnum};
use girth::eval::{
    EvalOptions, EvalRanker, EvalReport, EvalSegmenter, Progress, Shard, evaluate, merge,
    report::markdown,
};
use girth::gripper::package::search_path;
use girth::gripper::{Gripper, UrdfOptions};
use girth::io::clubs::CalibrationSource;
use girth::sim::{Clutter, HoldParams};

use super::common::{
    MergeArgs, ProtocolArg, check_outputs, json_text, write_all_atomic, write_report,
};

/// `girth eval DATASET --gripper URDF [...]`, or `girth eval merge SHARD.json... --json OUT`.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct EvalArgs {
    #[command(subcommand)]
    command: Option<EvalCommand>,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(Debug, Subcommand)]
enum EvalCommand {
    /// Combine the JSON of `--shard i/n` runs into the JSON one unsharded run writes (timings
    /// aside). Refuses shards of different configs, overlapping or missing slices.
    Merge(MergeArgs),
}

/// The ranking evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum RankerArg {
    /// girth's planner.
    Girth,
    /// The reference code of Measure Anything.
    Paper,
    /// A seeded random order of the gated, collision-free candidates.
    Random,
    /// The gated, collision-free candidate with the highest contact midpoint first.
    Highest,
    /// Not a planner: poses sampled on the true geometry, pruned by collision, tried in the
    /// hold test until one holds (generated sets only).
    Exhaustive,
}

/// Where the masks come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum SegmenterArg {
    /// The label polygons.
    Labels,
    /// girth's geometry-first RGB-D segmenter (depth jumps, concave creases, support planes)
    /// from one prompt at the point deepest inside the true instance mask.
    Rgbd,
    /// Segment Anything (--sam-encoder, --sam-decoder) from the same prompt as `rgbd`.
    Sam,
}

/// What the other objects are in the hold test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ClutterArg {
    /// Fixed colliders.
    Fixed,
    /// Dynamic bodies with their own mass.
    Dynamic,
}

#[derive(Debug, Args)]
struct RunArgs {
    /// A CLUBS-layout folder: generated (with truth/) or real CLUBS frames.
    #[arg(value_name = "DATASET", required = true)]
    dataset: Option<PathBuf>,
    /// The gripper's URDF.
    #[arg(long, value_name = "URDF", required = true)]
    gripper: Option<PathBuf>,
    /// The link the hand frame is fixed to (default: found from the two fingers).
    #[arg(long, value_name = "NAME")]
    hand_link: Option<String>,
    /// A directory to search for `package://` meshes, before ROS_PACKAGE_PATH (repeatable).
    #[arg(long = "package-path", value_name = "DIR")]
    package_paths: Vec<PathBuf>,
    /// Grasps kept per object, and tried in the hold test (until one holds).
    #[arg(long, default_value_t = 7)]
    top_k: usize,
    /// The ranking evaluated.
    #[arg(long, value_enum, default_value_t = RankerArg::Girth)]
    ranker: RankerArg,
    /// Where the masks come from.
    #[arg(long, value_enum, default_value_t = SegmenterArg::Labels)]
    segmenter: SegmenterArg,
    /// SAM encoder ONNX export, with --segmenter sam [default: $GIRTH_SAM_ENCODER].
    #[arg(long, value_name = "E.onnx")]
    sam_encoder: Option<PathBuf>,
    /// SAM decoder ONNX export, with --segmenter sam [default: $GIRTH_SAM_DECODER].
    #[arg(long, value_name = "D.onnx")]
    sam_decoder: Option<PathBuf>,
    /// Run the hold test (sim::hold) on the top k of every object.
    #[arg(long)]
    validate: bool,
    /// Verify the top k in girth's own simulation of its model of the scene (the measured
    /// object, the observed depth surface; never the truth) before the hold test, ranking the
    /// first that held first.
    #[arg(long)]
    verify: bool,
    /// With --verify: most grasps simulated per object.
    #[arg(long, value_name = "N", default_value_t = 7, requires = "verify")]
    verify_budget: usize,
    /// With --verify: no grasp for an object none of whose simulated grasps held.
    #[arg(long, requires = "verify")]
    abstain: bool,
    /// Keep collision-free grasps that the predicted pad contacts say will drop (girth ranker;
    /// see README "Grasps that hold").
    #[arg(long)]
    no_pad_gates: bool,
    /// Where no other family has a free grasp, try surface grasps approached along gravity
    /// (girth ranker; see README "Where girth misses what `exhaustive` holds").
    #[arg(long)]
    gravity_family: bool,
    /// Where no other family has a free grasp, try top-down grasps of a standing solid along
    /// its measured axis (girth ranker; off by default, see README "Where girth misses what
    /// `exhaustive` holds").
    #[arg(long)]
    axial_family: bool,
    /// Seed of the `random` ranker (per object: seed, frame and label).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Most hold trials per object of the `exhaustive` search.
    #[arg(long, default_value_t = 20)]
    budget: usize,
    /// The other objects in the hold test.
    #[arg(long, value_enum, default_value_t = ClutterArg::Fixed)]
    clutter: ClutterArg,
    /// The hold protocol: `issue` (close, lift, tug, shake) or `vgn` (close and lift; held while
    /// both pads touch the object), echoed in the JSON's config.
    #[arg(long, value_enum, default_value_t = ProtocolArg::Issue)]
    protocol: ProtocolArg,
    /// Folder of CLUBS calibration YAMLs for real frames (default: the built-in ones).
    #[arg(long, value_name = "DIR")]
    calib_dir: Option<PathBuf>,
    /// Write the JSON ({"config", "summary", "objects", "run"}) to this file, or stdout with `-`.
    #[arg(long, value_name = "OUT|-")]
    json: Option<String>,
    /// Write the summary as a markdown table (with a per-kind breakdown), or stdout with `-`.
    #[arg(long, value_name = "OUT|-")]
    markdown: Option<String>,
    /// Write PNG plots to this folder (profiles, success per kind, success against score, time
    /// per stage).
    #[arg(long, value_name = "DIR")]
    plots: Option<PathBuf>,
    /// Process slice i (0-based) of n deterministic slices of the frame list.
    #[arg(long, value_name = "i/n", value_parser = |s: &str| s.parse::<Shard>())]
    shard: Option<Shard>,
    /// Worker threads [default: every core].
    #[arg(long, value_name = "N")]
    jobs: Option<usize>,
}

/// Runs `girth eval` or `girth eval merge`.
pub fn run(a: EvalArgs) -> anyhow::Result<ExitCode> {
    match a.command {
        Some(EvalCommand::Merge(m)) => run_merge(m),
        None => run_eval(a.run),
    }
}

/// Writes the JSON and markdown (files atomically, `-` to stdout).
fn write_outputs(
    report: &EvalReport,
    json: &Option<String>,
    md: &Option<String>,
) -> anyhow::Result<()> {
    write_report(&json_text(report)?, &markdown(report), json, md, &[])
}

fn run_eval(a: RunArgs) -> anyhow::Result<ExitCode> {
    let (Some(dataset), Some(urdf)) = (&a.dataset, &a.gripper) else {
        bail!("give DATASET and --gripper URDF");
    };
    if a.jobs == Some(0) {
        bail!("--jobs must be at least 1");
    }
    check_outputs(&a.json, &a.markdown)?;
    let gripper = Gripper::from_urdf(
        urdf,
        &UrdfOptions {
            hand_link: a.hand_link.clone(),
            package_paths: search_path(
                &a.package_paths,
                std::env::var_os("ROS_PACKAGE_PATH").as_deref(),
            ),
        },
    )
    .with_context(|| format!("reading the gripper {}", urdf.display()))?;
    if a.verify && a.ranker == RankerArg::Exhaustive {
        bail!("--verify reorders a planner's grasps: --ranker exhaustive is not a planner");
    }
    let opts = EvalOptions {
        top_k: a.top_k,
        ranker: match a.ranker {
            RankerArg::Girth => EvalRanker::Girth,
            RankerArg::Paper => EvalRanker::Paper,
            RankerArg::Random => EvalRanker::Random,
            RankerArg::Highest => EvalRanker::Highest,
            RankerArg::Exhaustive => EvalRanker::Exhaustive,
        },
        segmenter: match a.segmenter {
            SegmenterArg::Labels => EvalSegmenter::Labels,
            SegmenterArg::Rgbd => EvalSegmenter::Rgbd,
            SegmenterArg::Sam => EvalSegmenter::Sam,
        },
        prompt_segmenter: match a.segmenter {
            SegmenterArg::Sam => Some(
                super::segment::SegmenterArgs {
                    segmenter: Some(super::segment::SegmenterKind::Sam),
                    sam_encoder: a.sam_encoder.clone(),
                    sam_decoder: a.sam_decoder.clone(),
                }
                .build()?,
            ),
            _ => {
                if let Some(flag) = [
                    a.sam_encoder.as_ref().map(|_| "--sam-encoder"),
                    a.sam_decoder.as_ref().map(|_| "--sam-decoder"),
                ]
                .into_iter()
                .flatten()
                .next()
                {
                    bail!("{flag} needs --segmenter sam");
                }
                None
            }
        },
        validate: a.validate,
        verify: a.verify,
        verify_budget: a.verify_budget,
        abstain: a.abstain,
        pad_gates: !a.no_pad_gates,
        gravity_family: a.gravity_family,
        axial_family: a.axial_family,
        seed: a.seed,
        budget: a.budget,
        shard: a.shard,
        jobs: a.jobs,
        hold: HoldParams {
            clutter: match a.clutter {
                ClutterArg::Fixed => Clutter::Fixed,
                ClutterArg::Dynamic => Clutter::Dynamic,
            },
            ..a.protocol.hold_params()
        },
        calibration: match &a.calib_dir {
            Some(d) => CalibrationSource::Dir(d.clone()),
            None => CalibrationSource::Presets,
        },
    };
    let bar = if std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new(0);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:40}] {pos}/{len} objects, eta {eta} {msg}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let progress = |p: Progress| match p {
        Progress::Queued(n) => bar.inc_length(n as u64),
        Progress::Done(o) => {
            bar.set_message(format!("{} {}", o.frame, o.label));
            bar.inc(1);
        }
    };
    let report = evaluate(
        dataset,
        &gripper,
        &urdf.display().to_string(),
        &opts,
        &progress,
    )
    .with_context(|| format!("evaluating {}", dataset.display()))?;
    bar.finish_and_clear();
    if let Some(dir) = &a.plots {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("creating the plots folder {}", dir.display()))?;
        let pngs = girth::eval::plots::plots(&report)?;
        let paths: Vec<PathBuf> = pngs.iter().map(|(n, _)| dir.join(n)).collect();
        let files: Vec<(&Path, &[u8])> = paths
            .iter()
            .zip(&pngs)
            .map(|(p, (_, b))| (p.as_path(), b.as_slice()))
            .collect();
        write_all_atomic(&files)?;
    }
    write_outputs(&report, &a.json, &a.markdown)?;
    Ok(ExitCode::SUCCESS)
}

fn run_merge(m: MergeArgs) -> anyhow::Result<ExitCode> {
    check_outputs(&Some(m.json.clone()), &m.markdown)?;
    let mut shards = Vec::new();
    for p in &m.shards {
        let text =
            std::fs::read_to_string(p).with_context(|| format!("reading shard {}", p.display()))?;
        let r: EvalReport = serde_json::from_str(&text).with_context(|| {
            format!(
                "{} is not the JSON of a `girth eval --shard` run",
                p.display()
            )
        })?;
        shards.push((p.clone(), r));
    }
    let merged = merge(shards)?;
    write_outputs(&merged, &Some(m.json), &m.markdown)?;
    Ok(ExitCode::SUCCESS)
}
