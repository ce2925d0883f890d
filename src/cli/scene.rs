//! `girth scene`: list CLUBS(-style) scenes and generate new ones.

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::{Args, Subcommand, ValueEnum};

use girth::io::clubs::{CalibrationSource, ClubsSensor, list_scenes, load_frame};
use girth::scene::SceneSpec;

/// Scene commands.
#[derive(Debug, Subcommand)]
pub enum SceneCommand {
    /// List the scenes, sensors and frames found under DIR (CLUBS or generated).
    Ls {
        /// A CLUBS root, a `box_scenes/` folder or one scene folder.
        dir: PathBuf,
        /// Folder of CLUBS calibration YAMLs (default: the built-in presets).
        #[arg(long, value_name = "DIR")]
        calib: Option<PathBuf>,
        /// Also load every frame, checking every file (slower).
        #[arg(long)]
        check: bool,
    },
    /// Generate cluttered-box scenes in the CLUBS layout, with ground truth.
    Generate(GenerateArgs),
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

fn parse_range(s: &str) -> Result<(usize, usize), String> {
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
        SceneCommand::Ls { dir, calib, check } => {
            let scenes = list_scenes(&dir)?;
            if scenes.is_empty() {
                println!("no scenes under {}", dir.display());
                return Ok(ExitCode::from(1));
            }
            let src = calib.map_or(CalibrationSource::Presets, CalibrationSource::Dir);
            let mut frames = 0;
            for s in &scenes {
                for sf in &s.sensors {
                    let first = sf.timestamps.first().map_or("-", String::as_str);
                    let last = sf.timestamps.last().map_or("-", String::as_str);
                    println!(
                        "{}\t{}\t{} frames\t{first}..{last}",
                        s.name,
                        sf.sensor,
                        sf.timestamps.len()
                    );
                    frames += sf.timestamps.len();
                    if check {
                        for ts in &sf.timestamps {
                            let f = load_frame(&sf.dir, ts, &src)
                                .with_context(|| format!("frame {ts} of {}", sf.dir.display()))?;
                            let (w, h) = f.depth.dimensions();
                            let n = f.labels.as_ref().map_or(0, Vec::len);
                            println!(
                                "  {ts}\t{w}x{h}\t{} depth, {:.0} % valid\t{n} labels\t{}",
                                if f.registered {
                                    "registered"
                                } else {
                                    "unregistered"
                                },
                                100.0 * f.depth.valid_count() as f64 / f64::from(w * h),
                                if f.truth.is_some() {
                                    "truth"
                                } else {
                                    "no truth"
                                }
                            );
                        }
                    }
                }
            }
            println!("{} scenes, {frames} frames", scenes.len());
            Ok(ExitCode::SUCCESS)
        }
        SceneCommand::Generate(a) => {
            if a.scenes == 0 {
                bail!("--scenes must be at least 1");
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
            // One line per scene as soon as it is in place (flushed, so a long run can be
            // followed through a pipe or a log).
            let mut stdout = std::io::stdout().lock();
            girth::scene::generate::generate_each(&a.out, a.scenes, a.seed, &spec, |r| {
                let _ = writeln!(stdout, "{r}");
                let _ = stdout.flush();
            })?;
            Ok(ExitCode::SUCCESS)
        }
    }
}
