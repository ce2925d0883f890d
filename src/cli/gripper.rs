//! `girth gripper info`: what girth reads from a gripper URDF.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::{Args, Subcommand};
use girth::gripper::package::search_path;
use girth::gripper::{Gripper, UrdfOptions};

use super::common::{check_output_dir, json_text, write_all_atomic};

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
    /// Write the figures as JSON to this file, or to stdout with `-` (then nothing else is
    /// printed): {"name", "min_width_m", "max_width_m", "finger_length_m", "pad_size_m",
    /// "max_force_n", "max_finger_speed_m_s", "mass_kg", "hand_link", "finger_links", "joints", "tcp_in_hand_link",
    /// "warnings"}.
    #[arg(long, value_name = "OUT|-")]
    json: Option<String>,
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
    // `--json` used to be a bare flag (`gripper info --json URDF`); now it takes OUT|-, and a
    // URDF given as its value is that old spelling, not a file to overwrite.
    if let Some(j) = a.json.as_deref()
        && Path::new(j)
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("urdf"))
    {
        bail!(
            "--json takes OUT|- (a file to write, or - for stdout), and {j} looks like a URDF: write `--json - {j}`"
        );
    }
    if let Some(j) = a.json.as_deref().filter(|j| *j != "-") {
        check_output_dir(Path::new(j))?;
    }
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
    let json = json_text(&g.info())?;
    match a.json.as_deref() {
        Some("-") => println!("{json}"),
        Some(path) => {
            write_all_atomic(&[(Path::new(path), json.as_bytes())])?;
            print!("{}", info_text(&g));
        }
        None => print!("{}", info_text(&g)),
    }
    Ok(ExitCode::SUCCESS)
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
