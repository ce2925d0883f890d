//! `girth scene`: list CLUBS(-style) scenes and generate new ones.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::{Args, Subcommand, ValueEnum};
use serde::Serialize;

use girth::io::clubs::{CalibrationSource, ClubsSensor, SceneFolder, list_scenes, load_frame};
use girth::scene::SceneSpec;

use super::common::{check_output_dir, json_text, write_all_atomic};

/// Scene commands.
#[derive(Debug, Subcommand)]
pub enum SceneCommand {
    /// List the scenes, sensors and frames found under DIR (CLUBS or generated).
    Ls(LsArgs),
    /// Generate cluttered-box scenes in the CLUBS layout, with ground truth.
    Generate(GenerateArgs),
}

/// Flags of `girth scene ls`.
#[derive(Debug, Args)]
pub struct LsArgs {
    /// A CLUBS root, a `box_scenes/` folder or one scene folder.
    dir: PathBuf,
    /// Folder of CLUBS calibration YAMLs for real CLUBS frames (default: the sensors' built-in
    /// calibrations; generated frames carry their own camera).
    #[arg(long, value_name = "DIR")]
    calib_dir: Option<PathBuf>,
    /// The old spelling of --calib-dir (a folder). `--calib` is a calibration YAML everywhere
    /// else; here it is accepted only for a folder, with a warning.
    #[arg(long, value_name = "DIR", hide = true, conflicts_with = "calib_dir")]
    calib: Option<PathBuf>,
    /// Also load every frame, checking every file (slower).
    #[arg(long)]
    check: bool,
    /// Write the listing as JSON to this file, or to stdout with `-` (then nothing else is
    /// printed): {"scenes": [{"name", "dir", "sensors": [{"sensor", "dir", "timestamps"}]}],
    /// "frames", "checked": [{"scene", "sensor", "ts", "width_px", "height_px", "registered",
    /// "valid_depth_fraction", "labels", "truth"}] (with --check)}.
    #[arg(long, value_name = "OUT|-")]
    json: Option<String>,
}

/// `girth scene ls --json`.
#[derive(Debug, Serialize)]
struct LsReport<'a> {
    scenes: &'a [SceneFolder],
    frames: usize,
    checked: Vec<CheckedFrame>,
}

/// One frame loaded by `girth scene ls --check`.
#[derive(Debug, Serialize)]
struct CheckedFrame {
    scene: String,
    sensor: String,
    ts: String,
    width_px: u32,
    height_px: u32,
    registered: bool,
    valid_depth_fraction: f64,
    labels: usize,
    truth: bool,
}

/// `girth scene generate --json`: one entry per scene.
#[derive(Debug, Serialize)]
struct GeneratedScene {
    dir: PathBuf,
    objects_drawn: usize,
    objects_kept: usize,
    timestamps: Vec<String>,
    /// Layouts drawn before one passed the checks.
    layouts: usize,
    /// Largest point displacement over the settler's final watch, m.
    rest_drift_m: f64,
    /// Farthest a physics-part vertex lies outside the box, m.
    max_outside_m: f64,
    /// Deepest interpenetration, m.
    max_penetration_m: f64,
    /// Largest displacement when restarted from the written poses, m.
    restart_drift_m: f64,
    /// Smallest label-vs-instance IoU.
    min_label_iou: f64,
    timings_s: GenerateTimings,
}

/// Wall-clock and simulated times of one generated scene, seconds.
#[derive(Debug, Serialize)]
struct GenerateTimings {
    settle_simulated: f64,
    settle_wall: f64,
    render_wall: f64,
}

/// Flags of `girth scene generate`.
#[derive(Debug, Args)]
pub struct GenerateArgs {
    /// Output folder (scenes go to OUT/box_scenes/box_<n>/).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Number of scenes (at most 1000000 per run). One line per scene is printed as it is
    /// written.
    #[arg(long, value_name = "N", default_value_t = 1)]
    scenes: usize,
    /// Seed: the same seed gives the same bytes.
    #[arg(long, value_name = "S", default_value_t = 0)]
    seed: u64,
    /// Objects dropped per scene, MIN..MAX (inclusive).
    #[arg(long, value_name = "MIN..MAX", default_value = "6..12", value_parser = parse_range)]
    objects: (usize, usize),
    /// Sensor whose calibration and noise to use.
    #[arg(long, value_enum, default_value_t = SensorArg::RealsenseD415)]
    sensor: SensorArg,
    /// Camera views per scene.
    #[arg(long, value_name = "N", default_value_t = 1)]
    frames: usize,
    /// Write what was generated as JSON to this file, or to stdout with `-` (then nothing else
    /// is printed): [{"dir", "objects_drawn", "objects_kept", "timestamps", "at_rest",
    /// "max_penetration_m", "timings_s": {"settle_simulated", "settle_wall", "render_wall"}}].
    #[arg(long, value_name = "OUT|-")]
    json: Option<String>,
}

/// Sensors.
#[derive(Debug, Clone, Copy, ValueEnum)]
#[value(rename_all = "snake_case")]
enum SensorArg {
    /// Intel RealSense D415.
    #[value(name = "realsense_d415")]
    RealsenseD415,
    /// Intel RealSense D435.
    #[value(name = "realsense_d435")]
    RealsenseD435,
    /// PrimeSense Carmine.
    Primesense,
}

pub(super) fn parse_range(s: &str) -> Result<(usize, usize), String> {
    let (a, b) = s
        .split_once("..")
        .ok_or_else(|| format!("{s:?}: expected MIN..MAX, e.g. 6..12"))?;
    let a: usize = a
        .trim()
        .parse()
        .map_err(|_| format!("{a:?} is not a count"))?;
    let b: usize = b
        .trim()
        .trim_start_matches('=')
        .parse()
        .map_err(|_| format!("{b:?} is not a count"))?;
    if a == 0 || a > b {
        return Err(format!("{s:?}: need 1 ≤ MIN ≤ MAX"));
    }
    Ok((a, b))
}

/// Runs a scene command.
pub fn run(cmd: SceneCommand) -> anyhow::Result<ExitCode> {
    match cmd {
        SceneCommand::Ls(a) => ls(a),
        SceneCommand::Generate(a) => generate(a),
    }
}

fn ls(a: LsArgs) -> anyhow::Result<ExitCode> {
    let calib_dir = match (a.calib_dir, a.calib) {
        (Some(d), _) => Some(d),
        (None, Some(c)) if c.is_dir() => {
            eprintln!(
                "girth: warning: `scene ls --calib DIR` is now `--calib-dir DIR` (--calib is a calibration YAML)"
            );
            Some(c)
        }
        (None, Some(c)) => bail!(
            "--calib {}: scene ls reads a folder of calibration YAMLs, give it as --calib-dir DIR",
            c.display()
        ),
        (None, None) => None,
    };
    if let Some(j) = a.json.as_deref().filter(|j| *j != "-") {
        check_output_dir(Path::new(j))?;
    }
    let quiet = a.json.as_deref() == Some("-");
    let scenes = list_scenes(&a.dir)?;
    if scenes.is_empty() {
        if !quiet {
            println!("no scenes under {}", a.dir.display());
        }
        write_json(
            a.json.as_deref(),
            &LsReport {
                scenes: &scenes,
                frames: 0,
                checked: vec![],
            },
        )?;
        return Ok(ExitCode::from(1));
    }
    let src = calib_dir.map_or(CalibrationSource::Presets, CalibrationSource::Dir);
    let mut frames = 0;
    let mut checked = Vec::new();
    for s in &scenes {
        for sf in &s.sensors {
            let first = sf.timestamps.first().map_or("-", String::as_str);
            let last = sf.timestamps.last().map_or("-", String::as_str);
            if !quiet {
                println!(
                    "{}\t{}\t{} frames\t{first}..{last}",
                    s.name,
                    sf.sensor,
                    sf.timestamps.len()
                );
            }
            frames += sf.timestamps.len();
            if a.check {
                for ts in &sf.timestamps {
                    let f = load_frame(&sf.dir, ts, &src)
                        .with_context(|| format!("frame {ts} of {}", sf.dir.display()))?;
                    let (w, h) = f.depth.dimensions();
                    let n = f.labels.as_ref().map_or(0, Vec::len);
                    let valid = f.depth.valid_count() as f64 / f64::from(w * h);
                    if !quiet {
                        println!(
                            "  {ts}\t{w}x{h}\t{} depth, {:.0} % valid\t{n} labels\t{}",
                            if f.registered {
                                "registered"
                            } else {
                                "unregistered"
                            },
                            100.0 * valid,
                            if f.truth.is_some() {
                                "truth"
                            } else {
                                "no truth"
                            }
                        );
                    }
                    checked.push(CheckedFrame {
                        scene: s.name.clone(),
                        sensor: sf.sensor.clone(),
                        ts: ts.clone(),
                        width_px: w,
                        height_px: h,
                        registered: f.registered,
                        valid_depth_fraction: valid,
                        labels: n,
                        truth: f.truth.is_some(),
                    });
                }
            }
        }
    }
    if !quiet {
        println!("{} scenes, {frames} frames", scenes.len());
    }
    write_json(
        a.json.as_deref(),
        &LsReport {
            scenes: &scenes,
            frames,
            checked,
        },
    )?;
    Ok(ExitCode::SUCCESS)
}

/// `--json OUT|-`: the report to the file, or to stdout.
fn write_json(json: Option<&str>, report: &impl Serialize) -> anyhow::Result<()> {
    match json {
        Some("-") => println!("{}", json_text(report)?),
        Some(path) => write_all_atomic(&[(Path::new(path), json_text(report)?.as_bytes())])?,
        None => {}
    }
    Ok(())
}

fn generate(a: GenerateArgs) -> anyhow::Result<ExitCode> {
    if a.scenes == 0 {
        bail!("--scenes must be at least 1");
    }
    if let Some(j) = a.json.as_deref().filter(|j| *j != "-") {
        check_output_dir(Path::new(j))?;
    }
    let sensor = match a.sensor {
        SensorArg::RealsenseD415 => ClubsSensor::RealsenseD415,
        SensorArg::RealsenseD435 => ClubsSensor::RealsenseD435,
        SensorArg::Primesense => ClubsSensor::Primesense,
    };
    let spec = SceneSpec {
        sensor,
        objects_min: a.objects.0,
        objects_max: a.objects.1,
        frames: a.frames,
        ..SceneSpec::default()
    };
    let quiet = a.json.as_deref() == Some("-");
    let mut json = Vec::new();
    // One line per scene as soon as it is in place (flushed, so a long run can be followed
    // through a pipe or a log).
    let mut stdout = std::io::stdout().lock();
    girth::scene::generate::generate_each(&a.out, a.scenes, a.seed, &spec, |r| {
        if !quiet {
            let _ = writeln!(stdout, "{r}");
            let _ = stdout.flush();
        }
        json.push(GeneratedScene {
            dir: r.dir.clone(),
            objects_drawn: r.objects_drawn,
            objects_kept: r.objects_kept,
            timestamps: r.timestamps.clone(),
            layouts: r.layouts,
            rest_drift_m: r.rest_drift_m,
            max_outside_m: r.check.max_outside_m,
            max_penetration_m: r.check.max_penetration_m,
            restart_drift_m: r.check.cold_drift_m,
            min_label_iou: r.min_label_iou,
            timings_s: GenerateTimings {
                settle_simulated: r.settle_sim_s,
                settle_wall: r.settle_wall_s,
                render_wall: r.render_wall_s,
            },
        });
    })?;
    drop(stdout);
    write_json(a.json.as_deref(), &json)?;
    Ok(ExitCode::SUCCESS)
}
