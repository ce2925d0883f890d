//! `girth gripper info`: what girth reads from a gripper URDF.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Args, Subcommand};
use girth::gripper::package::search_path;
use girth::gripper::{Gripper, UrdfOptions};

/// Gripper subcommands.
#[derive(Debug, Subcommand)]
pub enum GripperCommand {
    /// Print a gripper's opening range, finger length, pad size, grip force and mass as read from
    /// its URDF (collision geometry only).
    Info(InfoArgs),
}

/// Flags of `girth gripper info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The gripper's URDF (a bare hand, or a whole arm with the hand at its end).
    #[arg(value_name = "URDF")]
    urdf: PathBuf,
    /// Print JSON: {"name", "min_width_m", "max_width_m", "finger_length_m", "pad_size_m",
    /// "max_force_n", "max_finger_speed_m_s", "mass_kg"} and more.
    #[arg(long)]
    json: bool,
    /// The link the hand frame is fixed to (default: found from the two fingers).
    #[arg(long, value_name = "NAME")]
    hand_link: Option<String>,
    /// A directory to search for `package://` meshes, before ROS_PACKAGE_PATH (repeatable).
    #[arg(long = "package-path", value_name = "DIR")]
    package_paths: Vec<PathBuf>,
}

/// Runs a gripper subcommand.
pub fn run(cmd: GripperCommand) -> anyhow::Result<ExitCode> {
    match cmd {
        GripperCommand::Info(a) => info(a),
    }
}

fn info(a: InfoArgs) -> anyhow::Result<ExitCode> {
    let opts = UrdfOptions {
        hand_link: a.hand_link,
        package_paths: search_path(
            &a.package_paths,
            std::env::var_os("ROS_PACKAGE_PATH").as_deref(),
        ),
    };
    // The library's errors name the URDF (and the mesh or link at fault) themselves.
    let g = Gripper::from_urdf(&a.urdf, &opts).context("reading the gripper")?;
    for w in &g.warnings {
        eprintln!("girth: warning: {w}");
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&info_json(&g))?);
    } else {
        print!("{}", info_text(&g));
    }
    Ok(ExitCode::SUCCESS)
}

/// The JSON of `girth gripper info --json`.
fn info_json(g: &Gripper) -> serde_json::Value {
    let t = g.tcp_in_hand_link;
    serde_json::json!({
        "name": g.name,
        "min_width_m": g.min_width_m,
        "max_width_m": g.max_width_m,
        "finger_length_m": g.finger_length_m,
        "pad_size_m": g.pad_size_m,
        "max_force_n": g.max_force_n,
        "max_finger_speed_m_s": g.max_finger_speed_m_s,
        "mass_kg": g.mass_kg,
        "hand_link": g.hand_link,
        "finger_links": [g.fingers[0].link, g.fingers[1].link],
        "joints": g.joints,
        "tcp_in_hand_link": {
            "xyz_m": [t.translation.x, t.translation.y, t.translation.z],
            "quat_xyzw": girth::math::quat_xyzw(&t.rotation),
        },
        "warnings": g.warnings,
    })
}

fn info_text(g: &Gripper) -> String {
    let t = g.tcp_in_hand_link;
    let q = girth::math::quat_xyzw(&t.rotation);
    let speed = g.max_finger_speed_m_s.map_or("not given".to_string(), |v| {
        format!("{:.3} m/s per finger", v)
    });
    let mass = g
        .mass_kg
        .map_or("not given".to_string(), |m| format!("{m:.3} kg"));
    format!(
        "gripper      {}\nopening      {:.1} – {:.1} mm\nfinger       {:.1} mm long\npad          {:.1} × {:.1} mm (across × along the approach)\ngrip force   {:.1} N\nfinger speed {speed}\nmass         {mass}\nhand link    {} (TCP at [{:.4}, {:.4}, {:.4}] m, quat xyzw [{:.4}, {:.4}, {:.4}, {:.4}])\nfingers      {}, {}\njoints       {}\n",
        g.name,
        g.min_width_m * 1e3,
        g.max_width_m * 1e3,
        g.finger_length_m * 1e3,
        g.pad_size_m[0] * 1e3,
        g.pad_size_m[1] * 1e3,
        g.max_force_n,
        g.hand_link,
        t.translation.x,
        t.translation.y,
        t.translation.z,
        q[0],
        q[1],
        q[2],
        q[3],
        g.fingers[0].link,
        g.fingers[1].link,
        g.joints.join(", "),
    )
}
