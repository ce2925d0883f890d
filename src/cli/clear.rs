//! `girth clear`: the clutter-removal benchmark on generated bins, and `girth clear merge`.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::{Args, Subcommand, ValueEnum};
use girth::clear::{ClearOptions, ClearReport, ClearSegmenter, clear, markdown, merge};
use girth::eval::{EvalRanker, Shard};
use girth::gripper::package::search_path;
use girth::gripper::{Gripper, UrdfOptions};

use super::common::{MergeArgs, ProtocolArg, check_outputs, json_text, write_report};

/// `girth clear --out DIR --rounds N --seed S --gripper URDF [...]`, or `girth clear merge
/// SHARD.json... --json OUT`.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct ClearArgs {
    #[command(subcommand)]
    command: Option<ClearCommand>,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(Debug, Subcommand)]
enum ClearCommand {
    /// Combine the JSON of `--shard i/n` runs into the JSON one unsharded run writes (timings
    /// aside). Refuses shards of different configs, overlapping or missing slices.
    Merge(MergeArgs),
}

/// The ranking that picks the grasp in the bin.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum RankerArg {
    /// girth's planner: the best score over every object's best grasp.
    Girth,
    /// The reference code of Measure Anything, the same way.
    Paper,
    /// One of every object's gated, collision-free grasps, uniformly (seeded).
    Random,
    /// The gated, collision-free grasp with the highest contact midpoint in the bin.
    Highest,
    /// Not a planner: the reference of what the hand can clear. It reads the truth, searches
    /// every object's true geometry with `girth eval --ranker exhaustive`'s poses and runs
    /// what-if hold trials, the objects with the highest collision-free pose first, until one
    /// holds.
    Exhaustive,
}

/// Where the masks come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum SegmenterArg {
    /// The rendered instance mask of every visible object.
    Labels,
    /// The RGB-D segmenter's whole-bin mode, with no prompts.
    Rgbd,
}

#[derive(Debug, Args)]
struct RunArgs {
    /// The run's folder: clear.json (clear-<i>-of-<n>.json for a shard), clear.md, and with
    /// --frames round_<r>/attempt_<a>.png.
    #[arg(long, value_name = "DIR", required = true)]
    out: Option<PathBuf>,
    /// Rounds (bins), each grasped until empty, two failures in a row, or no grasp.
    #[arg(long, value_name = "N", required = true)]
    rounds: Option<usize>,
    /// Seed: round r's bin is box_<r+1> of `girth scene generate --seed S`.
    #[arg(long, value_name = "S", required = true)]
    seed: Option<u64>,
    /// The gripper's URDF.
    #[arg(long, value_name = "URDF", required = true)]
    gripper: Option<PathBuf>,
    /// The link the hand frame is fixed to (default: found from the two fingers).
    #[arg(long, value_name = "NAME")]
    hand_link: Option<String>,
    /// A directory to search for `package://` meshes, before ROS_PACKAGE_PATH (repeatable).
    #[arg(long = "package-path", value_name = "DIR")]
    package_paths: Vec<PathBuf>,
    /// The ranking that picks the grasp in the bin.
    #[arg(long, value_enum, default_value_t = RankerArg::Girth)]
    ranker: RankerArg,
    /// Verify before each attempt (girth, paper): simulate the best-scored objects' grasps on
    /// girth's own model of the bin (the measured objects, the observed depth surface; never
    /// the truth) and take the first that held.
    #[arg(long)]
    verify: bool,
    /// With --verify: most simulated grasps per attempt.
    #[arg(long, value_name = "N", default_value_t = 7, requires = "verify")]
    verify_budget: usize,
    /// With --ranker exhaustive: most hold trials per object [default: 20, as girth eval's].
    #[arg(long, value_name = "N")]
    budget: Option<usize>,
    /// Keep collision-free grasps that the predicted pad contacts say will drop (girth ranker;
    /// see README "Grasps that hold").
    #[arg(long)]
    no_pad_gates: bool,
    /// The hold protocol: `issue` (close, lift, tug, shake) or `vgn` (close and lift; held while
    /// both pads touch the object), echoed in the JSON's config.
    #[arg(long, value_enum, default_value_t = ProtocolArg::Issue)]
    protocol: ProtocolArg,
    /// Objects dropped per bin, MIN..MAX (inclusive).
    #[arg(long, value_name = "MIN..MAX", default_value = "5..12", value_parser = super::scene::parse_range)]
    objects: (usize, usize),
    /// Where the masks come from.
    #[arg(long, value_enum, default_value_t = SegmenterArg::Labels)]
    segmenter: SegmenterArg,
    /// Also write the JSON ({"config", "summary", "rounds"}) to this file, or stdout with `-`.
    #[arg(long, value_name = "OUT|-")]
    json: Option<String>,
    /// Also write the summary as markdown tables to this file, or stdout with `-`.
    #[arg(long, value_name = "OUT|-")]
    markdown: Option<String>,
    /// Keep every attempt's rendered frame with the attempted grasp drawn
    /// (DIR/round_<r>/attempt_<a>.png).
    #[arg(long)]
    frames: bool,
    /// Run slice i (0-based) of n deterministic slices of the rounds.
    #[arg(long, value_name = "i/n", value_parser = |s: &str| s.parse::<Shard>())]
    shard: Option<Shard>,
    /// Worker threads [default: every core].
    #[arg(long, value_name = "N")]
    jobs: Option<usize>,
}

/// Runs `girth clear` or `girth clear merge`.
pub fn run(a: ClearArgs) -> anyhow::Result<ExitCode> {
    match a.command {
        Some(ClearCommand::Merge(m)) => run_merge(m),
        None => run_clear(a.run),
    }
}

/// Writes the JSON and markdown (`extra`: more files, atomically with them; `-` to stdout).
fn write_outputs(
    report: &ClearReport,
    json: &Option<String>,
    md: &Option<String>,
    extra: &[(&Path, bool)],
) -> anyhow::Result<()> {
    write_report(&json_text(report)?, &markdown(report), json, md, extra)
}

fn run_clear(a: RunArgs) -> anyhow::Result<ExitCode> {
    let (Some(out), Some(rounds), Some(seed), Some(urdf)) = (&a.out, a.rounds, a.seed, &a.gripper)
    else {
        bail!("give --out DIR, --rounds N, --seed S and --gripper URDF");
    };
    check_outputs(&a.json, &a.markdown)?;
    if out.exists() && !out.is_dir() {
        bail!("--out {}: it is a file, not a folder", out.display());
    }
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
    if a.verify && matches!(a.ranker, RankerArg::Random | RankerArg::Highest) {
        bail!("--verify reorders girth's or the paper's grasps: not --ranker random or highest");
    }
    if a.verify && a.ranker == RankerArg::Exhaustive {
        bail!("--verify reorders girth's or the paper's grasps: not --ranker exhaustive");
    }
    if a.budget.is_some() && a.ranker != RankerArg::Exhaustive {
        bail!(
            "--budget is the exhaustive reference's trial budget: give it with --ranker exhaustive"
        );
    }
    if a.budget == Some(0) {
        bail!("--budget must be at least 1");
    }
    if a.verify && a.verify_budget == 0 {
        bail!("--verify-budget must be at least 1");
    }
    let opts = ClearOptions {
        rounds,
        seed,
        ranker: match a.ranker {
            RankerArg::Girth => EvalRanker::Girth,
            RankerArg::Paper => EvalRanker::Paper,
            RankerArg::Random => EvalRanker::Random,
            RankerArg::Highest => EvalRanker::Highest,
            RankerArg::Exhaustive => EvalRanker::Exhaustive,
        },
        segmenter: match a.segmenter {
            SegmenterArg::Labels => ClearSegmenter::Labels,
            SegmenterArg::Rgbd => ClearSegmenter::Rgbd,
        },
        objects: a.objects,
        shard: a.shard,
        jobs: a.jobs,
        hold: a.protocol.hold_params(),
        verify: a.verify,
        verify_budget: a.verify_budget,
        budget: a.budget.unwrap_or(20),
        pad_gates: !a.no_pad_gates,
        frames_dir: a.frames.then(|| out.clone()),
    };
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let bar = if std::io::stderr().is_terminal() {
        let b =
            indicatif::ProgressBar::new(a.shard.map_or(rounds, |s| s.range(rounds).len()) as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:40}] {pos}/{len} rounds, eta {eta} {msg}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let progress = |r: &girth::clear::RoundResult| {
        bar.set_message(format!(
            "seed {}: {} of {} removed",
            r.seed,
            r.removed(),
            r.objects
        ));
        bar.inc(1);
    };
    let report = clear(&gripper, &urdf.display().to_string(), &opts, &progress)
        .context("running the clutter-removal rounds")?;
    bar.finish_and_clear();
    let stem = match a.shard {
        Some(s) => format!("clear-{}-of-{}", s.index, s.count),
        None => "clear".to_string(),
    };
    let (j, m) = (
        out.join(format!("{stem}.json")),
        out.join(format!("{stem}.md")),
    );
    write_outputs(
        &report,
        &a.json,
        &a.markdown,
        &[(j.as_path(), true), (m.as_path(), false)],
    )?;
    Ok(ExitCode::SUCCESS)
}

fn run_merge(m: MergeArgs) -> anyhow::Result<ExitCode> {
    let json = Some(m.json);
    check_outputs(&json, &m.markdown)?;
    let mut shards = Vec::new();
    for p in &m.shards {
        let text =
            std::fs::read_to_string(p).with_context(|| format!("reading shard {}", p.display()))?;
        let r: ClearReport = serde_json::from_str(&text).with_context(|| {
            format!(
                "{} is not the JSON of a `girth clear --shard` run",
                p.display()
            )
        })?;
        shards.push((p.clone(), r));
    }
    let merged = merge(shards)?;
    write_outputs(&merged, &json, &m.markdown, &[])?;
    Ok(ExitCode::SUCCESS)
}
