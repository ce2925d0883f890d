//! Subcommands. Each file holds one subcommand's flags (with their docs) and its glue to the
//! library; the work happens in the library.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod clear;
mod common;
mod eval;
mod grasp;
mod gripper;
mod measure;
mod scene;
mod segment;

/// Grasp planning from RGB-D images: measure objects, score parallel-jaw grasps, check collisions.
///
/// Exit codes: 0 success, 1 ran but found nothing (no valid grasp, say), 2 error.
#[derive(Debug, Parser)]
#[command(name = "girth", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Measure an object: mask + depth + camera → diameter profile, length, volume.
    Measure(Box<measure::MeasureArgs>),
    /// Rank parallel-jaw grasps on an object of an RGB-D frame for a gripper URDF.
    Grasp(Box<grasp::GraspArgs>),
    /// Read a gripper URDF: `girth gripper info URDF [--json OUT|-]`.
    #[command(subcommand)]
    Gripper(gripper::GripperCommand),
    /// Segment an object of an RGB-D frame from prompts (or every object a keypoint model
    /// detects): mask PNG, overlay, JSON.
    Segment(Box<segment::SegmentArgs>),
    /// CLUBS scenes: list them, or generate cluttered-box scenes with ground truth.
    #[command(subcommand)]
    Scene(scene::SceneCommand),
    /// Run the pipeline over a data set against its ground truth (`girth eval DATASET
    /// --gripper URDF`), or merge shards (`girth eval merge SHARD.json... --json OUT`).
    Eval(Box<eval::EvalArgs>),
    /// The clutter-removal benchmark: generated bins grasped empty one object at a time
    /// (`girth clear --out DIR --rounds N --seed S --gripper URDF`), or merge shards
    /// (`girth clear merge SHARD.json... --json OUT`).
    Clear(Box<clear::ClearArgs>),
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Measure(args) => measure::run(*args),
        Command::Grasp(args) => grasp::run(*args),
        Command::Gripper(cmd) => gripper::run(cmd),
        Command::Scene(c) => scene::run(c),
        Command::Segment(args) => segment::run(*args),
        Command::Eval(args) => eval::run(*args),
        Command::Clear(args) => clear::run(*args),
    }
}

/// When clap refused a value that starts with `-` (a negative number, `-1` or `-5,10`) as an
/// unknown flag, the message to print instead: which flag it followed and that `--flag=-1` is the
/// form. `None` for any other error.
pub fn negative_value_hint(e: &clap::Error, argv: &[String]) -> Option<String> {
    use clap::error::{ContextKind, ContextValue, ErrorKind};
    if e.kind() != ErrorKind::UnknownArgument {
        return None;
    }
    let Some(ContextValue::String(bad)) = e.get(ContextKind::InvalidArg) else {
        return None;
    };
    let numeric = bad
        .strip_prefix('-')
        .and_then(|r| r.chars().next())
        .is_some_and(|c| c.is_ascii_digit() || c == '.');
    if !numeric {
        return None;
    }
    // clap names the flag-like part (`-5` of `-5,10`): the whole word is the value.
    let i = argv.iter().position(|a| a.starts_with(bad.as_str()))?;
    let bad = &argv[i];
    let flag = argv[..i]
        .last()
        .filter(|f| f.starts_with("--") && !f.contains('='));
    let outside = "; a point or box outside the image is then refused with the image's size";
    Some(match flag {
        Some(f) => format!(
            "`{f} {bad}`: a value that starts with '-' reads as a flag; write it as `{f}={bad}`{}",
            if ["--prompt", "--negative", "--box"].contains(&f.as_str()) {
                outside
            } else {
                ""
            }
        ),
        None => format!(
            "unexpected argument `{bad}`: a negative value must follow its flag as `--flag={bad}`"
        ),
    })
}
