//! Subcommands. Each file holds one subcommand's flags (with their docs) and its glue to the
//! library; the work happens in the library.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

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
    }
}
