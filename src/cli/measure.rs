//! `girth measure`: mask + depth + camera → diameter profile, length, volume (JSON, overlay).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use super::common::{camera_from_flags, image_bytes, json_text, write_all_atomic};
use super::segment::{SegmenterArgs, parse_box, parse_point};
use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use girth::draw;
use girth::io::{load_depth_png, load_mask_png, load_rgb};
use girth::measure::{MeasureOptions, ModeChoice, ProfileReport, measure_timed, overlay};
use girth::segment::{Prompts, RgbdFrame};

/// Skeleton construction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Mode {
    /// Medial axis, pruned and extended: thin, long or curved objects.
    Rod,
    /// PCA symmetry axis: bottles, cans, boxes.
    General,
    /// Rod when the cleaned mask is elongated (area / W² ≥ 4.5, W its largest inscribed
    /// diameter) or bent (its centroid lies outside it, or its rod skeleton is at least 2 W long
    /// and turns by 20° or more between its first and last thirds), general otherwise.
    Auto,
}

impl From<Mode> for ModeChoice {
    fn from(m: Mode) -> Self {
        match m {
            Mode::Rod => ModeChoice::Rod,
            Mode::General => ModeChoice::General,
            Mode::Auto => ModeChoice::Auto,
        }
    }
}

/// Flags of `girth measure`.
#[derive(Debug, Args)]
#[command(group = clap::ArgGroup::new("target").required(true).multiple(true).args(["mask", "prompt", "bbox"]))]
pub struct MeasureArgs {
    /// Object mask PNG (8- or 16-bit; non-zero = object).
    #[arg(long, value_name = "M.png")]
    mask: Option<PathBuf>,
    /// Instead of --mask: a point on the object, px `x,y` (repeatable), segmented by
    /// --segmenter (SAM needs --rgb).
    #[arg(long, value_name = "x,y", value_parser = parse_point, num_args = 1.., conflicts_with = "mask")]
    prompt: Vec<[f64; 2]>,
    /// A point not on the object, px `x,y` (repeatable), with --prompt.
    #[arg(long, value_name = "x,y", value_parser = parse_point, num_args = 1.., requires = "prompt")]
    negative: Vec<[f64; 2]>,
    /// Instead of --mask: a box the object lies in, px `x0,y0,x1,y1` (alone or with --prompt).
    #[arg(long = "box", id = "bbox", value_name = "x0,y0,x1,y1", value_parser = parse_box, conflicts_with = "mask")]
    bbox: Option<[f64; 4]>,
    #[command(flatten)]
    seg: SegmenterArgs,
    /// 16-bit depth PNG registered to the mask (0 = missing).
    #[arg(long, value_name = "D.png")]
    depth: PathBuf,
    /// Intrinsics JSON {"fx", "fy", "cx", "cy", "dist": [k1, k2, p1, p2, k3], "width", "height"}.
    #[arg(
        long,
        value_name = "K.json",
        required_unless_present = "calib",
        conflicts_with = "calib"
    )]
    intrinsics: Option<PathBuf>,
    /// CLUBS calibration YAML (its RGB camera, rescaled to the depth image, and its depth scale).
    #[arg(long, value_name = "C.yaml")]
    calib: Option<PathBuf>,
    /// Colour image for the overlay's background (else the mask is drawn).
    #[arg(long, value_name = "R.png")]
    rgb: Option<PathBuf>,
    /// Metres per depth unit [default: 0.001, or the calibration's with --calib].
    #[arg(long, value_name = "S")]
    depth_scale: Option<f64>,
    /// Valid depths, metres `MIN,MAX`: values outside are read as missing (sentinels, spikes).
    #[arg(long, value_name = "MIN,MAX", default_value = "0.1,10")]
    depth_range: girth::io::DepthRange,
    /// Skeleton construction.
    #[arg(long, value_enum, default_value_t = Mode::Auto)]
    mode: Mode,
    /// Sampling stride along the skeleton, points (the paper's p1).
    #[arg(long, default_value_t = 10)]
    stride: usize,
    /// Slope window either side, points (the paper's p2).
    #[arg(long, default_value_t = 25)]
    window: usize,
    /// Back-project the segment ends at their median depths, as the paper does, instead of
    /// fitting the circular cross-section.
    #[arg(long)]
    no_section_correction: bool,
    /// Write the profile as JSON to this file, or to stdout with `-`.
    #[arg(long, value_name = "OUT|-")]
    json: Option<String>,
    /// Write a PNG with the outline, skeleton and segments coloured by diameter.
    #[arg(long, value_name = "O.png")]
    overlay: Option<PathBuf>,
}

/// Runs `girth measure`.
pub fn run(args: MeasureArgs) -> anyhow::Result<ExitCode> {
    // Read and validate everything before writing anything.
    if args.mask.is_some() && args.seg.given() {
        bail!("--segmenter, --sam-encoder and --sam-decoder need --prompt or --box, not --mask");
    }
    let segmenter = match args.mask {
        Some(_) => None,
        None => Some(args.seg.build()?),
    };
    let mask = args.mask.as_deref().map(load_mask_png).transpose()?;
    let (camera_file, calib_scale) =
        camera_from_flags(args.intrinsics.as_deref(), args.calib.as_deref())?;
    let scale = args.depth_scale.or(calib_scale).unwrap_or(0.001);
    let depth = super::common::with_depth_range(
        load_depth_png(&args.depth, scale)?,
        args.depth_range,
        &args.depth.display().to_string(),
    );
    let camera = camera_file.for_image_size(depth.width(), depth.height())?;
    let (what, size) = match &args.mask {
        Some(p) => (
            format!("the mask {}", p.display()),
            mask.as_ref().map(|m| m.dimensions()),
        ),
        None => (
            format!("--depth {}", args.depth.display()),
            Some(depth.dimensions()),
        ),
    };
    let rgb = match &args.rgb {
        Some(p) => {
            let img = load_rgb(p)?;
            let (w, h) = size.unwrap_or(img.dimensions());
            if img.dimensions() != (w, h) {
                bail!(
                    "--rgb {} is {}×{} px but {what} is {w}×{h} px",
                    p.display(),
                    img.width(),
                    img.height(),
                );
            }
            Some(img)
        }
        None => None,
    };
    let (mask, source) = match (mask, segmenter) {
        (Some(m), _) => (
            m,
            args.mask
                .as_ref()
                .map(|p| p.display().to_string())
                .unwrap_or_default(),
        ),
        (None, Some(s)) => {
            let frame = RgbdFrame {
                rgb: rgb.as_ref(),
                depth: &depth,
                camera: &camera,
            };
            let prompts = Prompts {
                positive: args.prompt.clone(),
                negative: args.negative.clone(),
                bbox: args.bbox,
            };
            let seg = s
                .segment(&frame, &prompts)
                .with_context(|| format!("segmenting the prompts with {}", s.name()))?;
            (seg.mask, format!("the {} mask", s.name()))
        }
        (None, None) => bail!("give --mask M.png, --prompt x,y or --box x0,y0,x1,y1"),
    };
    let opts = MeasureOptions {
        mode: args.mode.into(),
        stride: args.stride,
        window: args.window,
        section_correction: !args.no_section_correction,
        ..MeasureOptions::default()
    };
    let (profile, timings) = measure_timed(&mask, &depth, &camera, &opts)
        .with_context(|| format!("measuring {source} with {}", args.depth.display()))?;
    let json = json_text(&ProfileReport::new(&profile, timings))?;
    let png = match &args.overlay {
        Some(path) => {
            let bg = draw::background(rgb.as_ref(), &mask);
            Some(image_bytes(&overlay(&bg, &profile), path)?)
        }
        None => None,
    };
    let mut outputs: Vec<(&Path, &[u8])> = Vec::new();
    if let (Some(path), Some(bytes)) = (&args.overlay, &png) {
        outputs.push((path, bytes));
    }
    if let Some(path) = args.json.as_deref().filter(|p| *p != "-") {
        outputs.push((Path::new(path), json.as_bytes()));
    }
    write_all_atomic(&outputs)?;
    if args.json.as_deref() == Some("-") {
        let mut out = std::io::stdout().lock();
        writeln!(out, "{json}")?;
        return Ok(ExitCode::SUCCESS);
    }
    let valid = profile.diameters_m.len();
    let med = profile
        .median_diameter_m()
        .map_or("-".into(), |d| format!("{:.1} mm", d * 1e3));
    println!(
        "mode {}  segments {valid}/{} valid  median diameter {med}  length {:.1} mm  volume {:.1} ml  ({:.1} ms)",
        serde_json::to_value(profile.mode)?.as_str().unwrap_or("?"),
        profile.segments.len(),
        profile.length_m * 1e3,
        profile.volume_m3 * 1e6,
        timings.total
    );
    Ok(ExitCode::SUCCESS)
}
