//! Pieces every subcommand shares: camera flags, atomic writes, PNG encoding.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use girth::camera::{Camera, ClubsCalibration};
use girth::io::clubs::CalibrationSource;
use girth::io::{DepthMap, DepthRange};

/// The camera and depth flags of a frame given by files (`girth grasp`, `girth segment`):
/// --intrinsics or --calib, --depth-scale, --depth-range.
#[derive(Debug, clap::Args)]
pub struct DepthCameraArgs {
    /// Intrinsics JSON {"fx", "fy", "cx", "cy", "dist", "width", "height"}.
    #[arg(long, value_name = "K.json", conflicts_with = "calib")]
    pub intrinsics: Option<PathBuf>,
    /// CLUBS calibration YAML (RGB camera rescaled to the depth image, and its depth scale).
    #[arg(long, value_name = "C.yaml")]
    pub calib: Option<PathBuf>,
    /// Metres per depth unit [default: 0.001, or the calibration's with --calib].
    #[arg(long, value_name = "S")]
    pub depth_scale: Option<f64>,
    /// Valid depths, metres `MIN,MAX`: values outside are read as missing (sentinels, spikes).
    #[arg(long, value_name = "MIN,MAX", default_value = "0.1,10")]
    pub depth_range: DepthRange,
}

impl DepthCameraArgs {
    /// The camera of the flags (for its own image size) and the depth PNG at `depth` read with
    /// the flags' scale and range.
    pub fn load(&self, depth: &Path) -> anyhow::Result<(Camera, DepthMap)> {
        let (camera, calib_scale) =
            camera_from_flags(self.intrinsics.as_deref(), self.calib.as_deref())?;
        let map = with_depth_range(
            girth::io::load_depth_png(depth, self.depth_scale.or(calib_scale).unwrap_or(0.001))?,
            self.depth_range,
            &depth.display().to_string(),
        );
        Ok((camera, map))
    }
}

/// The hold protocol preset of `--protocol` (grasp, eval, clear).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ProtocolArg {
    /// The issue's: close, lift, tug, shake, the object within 2 cm of where the pads closed.
    Issue,
    /// VGN's: close and lift, no tug, no shake; held while both pads still touch the object.
    Vgn,
}

impl ProtocolArg {
    /// The protocol's [`girth::sim::HoldParams`].
    pub fn hold_params(self) -> girth::sim::HoldParams {
        match self {
            ProtocolArg::Issue => girth::sim::HoldParams::default(),
            ProtocolArg::Vgn => girth::sim::HoldParams::vgn(),
        }
    }
}

/// The camera from `--intrinsics K.json` or `--calib C.yaml`, and the depth scale the
/// calibration implies (`None` for a plain intrinsics file).
pub fn camera_from_flags(
    intrinsics: Option<&Path>,
    calib: Option<&Path>,
) -> anyhow::Result<(Camera, Option<f64>)> {
    match (intrinsics, calib) {
        (Some(k), _) => Ok((Camera::from_json_file(k)?, None)),
        (None, Some(c)) => {
            let cal = ClubsCalibration::from_yaml_file(c)?;
            Ok((cal.rgb, Some(cal.depth_scale_m)))
        }
        (None, None) => bail!("give --intrinsics K.json or --calib C.yaml"),
    }
}

/// A subcommand's report as the JSON girth prints: pretty, keys in alphabetical order.
pub fn json_text(report: &impl serde::Serialize) -> anyhow::Result<String> {
    // Through a `Value`, whose maps are sorted: every report's keys come out in one order.
    Ok(serde_json::to_string_pretty(&serde_json::to_value(
        report,
    )?)?)
}

/// Writes each `(path, bytes)` to a temporary file beside its target, and only when all of them
/// are written renames them into place, so a failure (of any one) leaves every earlier file intact.
pub fn write_all_atomic(outputs: &[(&Path, &[u8])]) -> anyhow::Result<()> {
    // Two outputs on one path would share one temporary file: the first rename would replace the
    // target and the second fail, so a failed run would still have replaced a file.
    let key = |p: &Path| {
        let dir = p.parent().filter(|d| !d.as_os_str().is_empty());
        let dir = dir.map_or_else(|| Path::new(".").canonicalize(), Path::canonicalize);
        dir.ok().zip(p.file_name()).map(|(d, n)| d.join(n))
    };
    for (i, &(a, _)) in outputs.iter().enumerate() {
        // A folder cannot be renamed over: caught only after earlier outputs were renamed.
        if a.is_dir() {
            bail!("cannot write {}: it is a folder", a.display());
        }
        for &(b, _) in &outputs[..i] {
            if a == b || key(a).is_some_and(|k| Some(k) == key(b)) {
                bail!(
                    "cannot write {} and {}: two outputs on one file",
                    b.display(),
                    a.display()
                );
            }
        }
    }
    let mut staged: Vec<(PathBuf, &Path)> = Vec::new();
    let cleanup = |staged: &[(PathBuf, &Path)]| {
        for (tmp, _) in staged {
            let _ = std::fs::remove_file(tmp);
        }
    };
    for &(path, bytes) in outputs {
        let Some(name) = path.file_name() else {
            cleanup(&staged);
            bail!("cannot write {}: not a file name", path.display());
        };
        let tmp = path.with_file_name(format!(
            ".{}.{}.tmp",
            name.to_string_lossy(),
            std::process::id()
        ));
        if let Err(e) = std::fs::write(&tmp, bytes) {
            let _ = std::fs::remove_file(&tmp);
            cleanup(&staged);
            return Err(e).with_context(|| format!("cannot write {}", path.display()));
        }
        staged.push((tmp, path));
    }
    for (i, (tmp, path)) in staged.iter().enumerate() {
        if let Err(e) = std::fs::rename(tmp, path) {
            cleanup(&staged[i..]);
            return Err(e).with_context(|| format!("cannot write {}", path.display()));
        }
    }
    Ok(())
}

/// The bytes of an image for `path`: JPEG for `.jpg`/`.jpeg`, PNG otherwise (encoded in memory,
/// so encoding cannot fail half-way through a file).
pub fn image_bytes(img: &image::RgbImage, path: &Path) -> anyhow::Result<Vec<u8>> {
    let jpeg = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("jpg") || e.eq_ignore_ascii_case("jpeg"));
    let format = if jpeg {
        image::ImageFormat::Jpeg
    } else {
        image::ImageFormat::Png
    };
    let mut buf = std::io::Cursor::new(Vec::new());
    img.write_to(&mut buf, format)?;
    Ok(buf.into_inner())
}

/// Checks that an output's folder exists before any work is done, so a typo fails fast.
pub fn check_output_dir(path: &Path) -> anyhow::Result<()> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .map(PathBuf::from);
    if let Some(d) = dir
        && !d.is_dir()
    {
        bail!(
            "cannot write {}: folder {} does not exist",
            path.display(),
            d.display()
        );
    }
    Ok(())
}

/// The calibration source of `--calib-dir DIR` (the built-in presets without it); a folder that
/// does not exist is an error, not a silent fall-back.
pub fn calib_source(dir: Option<&Path>) -> anyhow::Result<CalibrationSource> {
    match dir {
        Some(d) if !d.is_dir() => bail!(
            "--calib-dir {}: no such folder (leave it out to use the sensors' built-in calibrations)",
            d.display()
        ),
        Some(d) => Ok(CalibrationSource::Dir(d.to_path_buf())),
        None => Ok(CalibrationSource::Presets),
    }
}

/// `depth` with the valid range of `--depth-range`; warns (naming the flag) when values outside
/// it are read as missing.
pub fn with_depth_range(depth: DepthMap, range: DepthRange, what: &str) -> DepthMap {
    let d = depth.with_range(range);
    let n = d.out_of_range_count();
    if n > 0 {
        eprintln!(
            "girth: warning: {what}: {n} depth pixels outside --depth-range {range} are read as missing"
        );
    }
    d
}

/// The arguments of `girth eval merge` and `girth clear merge`: shards in, one document out.
#[derive(Debug, clap::Args)]
pub struct MergeArgs {
    /// The shards' JSON files (every slice 0/n … n−1/n once).
    #[arg(value_name = "SHARD.json", required = true, num_args = 1..)]
    pub shards: Vec<PathBuf>,
    /// Write the merged JSON to this file, or to stdout with `-`.
    #[arg(long, value_name = "OUT|-", required = true)]
    pub json: String,
    /// Write the summary as markdown tables, or to stdout with `-`.
    #[arg(long, value_name = "OUT|-")]
    pub markdown: Option<String>,
}

/// The file an output flag names: `None` when it is absent or `-` (stdout).
pub fn out_path(o: &Option<String>) -> Option<&Path> {
    o.as_deref().filter(|p| *p != "-").map(Path::new)
}

/// Refuses `--json -` together with `--markdown -`, and output files in folders that do not
/// exist, before any work is done.
pub fn check_outputs(json: &Option<String>, md: &Option<String>) -> anyhow::Result<()> {
    if json.as_deref() == Some("-") && md.as_deref() == Some("-") {
        bail!("--json - and --markdown - would both write to stdout; give one a file");
    }
    for p in [out_path(json), out_path(md)].into_iter().flatten() {
        check_output_dir(p)?;
    }
    Ok(())
}

/// Writes a report's JSON and markdown texts: every file (`--json`, `--markdown` and `extra`,
/// each `(path, is_json)`) atomically together, then `-` to stdout; with neither flag on stdout,
/// the markdown is printed.
pub fn write_report(
    json_text: &str,
    md_text: &str,
    json: &Option<String>,
    md: &Option<String>,
    extra: &[(&Path, bool)],
) -> anyhow::Result<()> {
    use std::io::Write;
    let mut files: Vec<(&Path, &[u8])> = extra
        .iter()
        .map(|&(p, is_json)| {
            let text = if is_json { json_text } else { md_text };
            (p, text.as_bytes())
        })
        .collect();
    if let Some(p) = out_path(json) {
        files.push((p, json_text.as_bytes()));
    }
    if let Some(p) = out_path(md) {
        files.push((p, md_text.as_bytes()));
    }
    write_all_atomic(&files)?;
    let mut out = std::io::stdout().lock();
    if json.as_deref() == Some("-") {
        writeln!(out, "{json_text}")?;
    } else if md.as_deref() == Some("-") || md.is_none() {
        write!(out, "{md_text}")?;
    }
    Ok(())
}
