//! `girth grasp`: one RGB-D frame, a target, a gripper URDF → ranked, collision-checked grasps.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use girth::draw;
use girth::grasp::overlay::{add_grasps_to_ply, draw_plan};
use girth::grasp::score::Ranker;
use girth::gripper::package::search_path;
use girth::gripper::{Gripper, UrdfOptions};
use girth::io::clubs::{CalibrationSource, load_frame};
use girth::io::ply::{PlyCloud, PlyFormat, encode_ply, scene_points};
use girth::io::{load_depth_png, load_mask_png, load_rgb};
use girth::measure::MeasureOptions;
use girth::pipeline::{FrameInput, GraspOptions, Target, grasp};
use girth::segment::Prompts;

use super::common::{
    camera_from_flags, check_output_dir, image_bytes, json_text, write_all_atomic,
};
use super::measure::Mode;
use super::segment::{SegmenterArgs, parse_box, parse_point};

/// The ranking of candidates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RankerArg {
    /// Eq. 1 in metres: width, distance to the 3D centre of mass, form closure; friction-cone and
    /// width gates.
    Girth,
    /// The reference code of Measure Anything, in pixels (for comparison).
    Paper,
}

/// Flags of `girth grasp`.
#[derive(Debug, Args)]
#[command(group = clap::ArgGroup::new("target").required(true).multiple(true).args(["prompt", "bbox", "mask", "label"]))]
pub struct GraspArgs {
    /// A Clubs-style sensor folder (`<scene>/<sensor>`), with --frame.
    #[arg(long, value_name = "SENSOR_DIR", requires = "frame", conflicts_with_all = ["rgb", "depth", "intrinsics", "calib"])]
    scene: Option<PathBuf>,
    /// The frame's 10-digit timestamp in --scene.
    #[arg(long, value_name = "TS", requires = "scene")]
    frame: Option<String>,
    /// Folder of CLUBS calibration YAMLs for real CLUBS frames (default: the sensors' built-in
    /// calibrations; generated frames carry their own camera).
    #[arg(long, value_name = "DIR", requires = "scene")]
    calib_dir: Option<PathBuf>,
    /// Colour image (PNG/JPEG), registered to --depth.
    #[arg(long, value_name = "R.png", required_unless_present = "scene")]
    rgb: Option<PathBuf>,
    /// 16-bit depth PNG (0 = missing).
    #[arg(long, value_name = "D.png", required_unless_present = "scene")]
    depth: Option<PathBuf>,
    /// Intrinsics JSON {"fx", "fy", "cx", "cy", "dist", "width", "height"}.
    #[arg(long, value_name = "K.json", conflicts_with = "calib")]
    intrinsics: Option<PathBuf>,
    /// CLUBS calibration YAML (RGB camera rescaled to the depth image, and its depth scale).
    #[arg(long, value_name = "C.yaml")]
    calib: Option<PathBuf>,
    /// Metres per depth unit [default: 0.001, or the calibration's with --calib].
    #[arg(long, value_name = "S")]
    depth_scale: Option<f64>,
    /// The gripper's URDF (a bare hand or a whole arm with the hand at its end).
    #[arg(long, value_name = "URDF")]
    gripper: PathBuf,
    /// The link the hand frame is fixed to (default: found from the two fingers).
    #[arg(long, value_name = "NAME")]
    hand_link: Option<String>,
    /// A directory to search for `package://` meshes, before ROS_PACKAGE_PATH (repeatable).
    #[arg(long = "package-path", value_name = "DIR")]
    package_paths: Vec<PathBuf>,
    /// A point on the object, px `x,y` (repeatable), segmented by --segmenter (default: girth's
    /// RGB-D region segmenter, no model file).
    #[arg(long, value_name = "x,y", value_parser = parse_point, num_args = 1.., conflicts_with_all = ["mask", "label"])]
    prompt: Vec<[f64; 2]>,
    /// A point not on the object, px `x,y` (repeatable), with --prompt.
    #[arg(long, value_name = "x,y", value_parser = parse_point, num_args = 1.., requires = "prompt")]
    negative: Vec<[f64; 2]>,
    /// A box the object lies in, px `x0,y0,x1,y1`, segmented by --segmenter (alone or with
    /// --prompt).
    #[arg(long = "box", id = "bbox", value_name = "x0,y0,x1,y1", value_parser = parse_box, conflicts_with_all = ["mask", "label"])]
    bbox: Option<[f64; 4]>,
    #[command(flatten)]
    seg: SegmenterArgs,
    /// The object's mask PNG (non-zero = object).
    #[arg(long, value_name = "M.png", conflicts_with = "label")]
    mask: Option<PathBuf>,
    /// A label of the --scene frame, by name or index.
    #[arg(long, value_name = "NAME_OR_INDEX", requires = "scene")]
    label: Option<String>,
    /// How many grasps to keep.
    #[arg(long, default_value_t = 7)]
    top_k: usize,
    /// Ranking of the candidates.
    #[arg(long, value_enum, default_value_t = RankerArg::Girth)]
    ranker: RankerArg,
    /// Friction coefficient of the pads on the object (friction-cone gate).
    #[arg(long, default_value_t = 0.5)]
    mu: f64,
    /// Try approaches only turned about the closing axis, never rolled about the object's axis.
    #[arg(long)]
    no_roll: bool,
    /// Never raise the TCP short of a late contact (keep it at the section centre).
    #[arg(long)]
    no_raise: bool,
    /// How far inside the pads the contact line must stay when the TCP is raised, as a fraction
    /// of the pad height (0: anywhere on the pad, 0.5: only at its centre).
    #[arg(long, default_value_t = 0.25)]
    pad_margin: f64,
    /// Return only grasps whose predicted hold probability (the girth ranker's score) is at
    /// least this [default: the threshold fitted with the hold model, see README].
    #[arg(long, value_name = "P")]
    min_score: Option<f64>,
    /// Print, for the grasp of this rank, each term of the score, the contacts, the pre-shape
    /// and the clearance.
    #[arg(long, value_name = "RANK")]
    explain: Option<usize>,
    /// Straight approach checked before the grasp pose (the pre-grasp retreat), metres.
    #[arg(long, default_value_t = 0.05)]
    approach_m: f64,
    /// Step between tried approaches (turns and rolls), degrees.
    #[arg(long, default_value_t = 10.0)]
    step_deg: f64,
    /// Skeleton construction of the measuring core.
    #[arg(long, value_enum, default_value_t = Mode::Auto)]
    mode: Mode,
    /// Sampling stride along the skeleton, points.
    #[arg(long, default_value_t = 10)]
    stride: usize,
    /// Write the result as JSON to this file, or to stdout with `-`.
    #[arg(long, value_name = "OUT|-")]
    json: Option<String>,
    /// Write a PNG: the object, every candidate as a heat map of its score, the top k with rank
    /// and pads.
    #[arg(long, value_name = "O.png")]
    overlay: Option<PathBuf>,
    /// Write a PLY: the scene points and the top-k gripper poses as coloured line sets.
    #[arg(long, value_name = "O.ply")]
    ply: Option<PathBuf>,
}

/// Loads the frame from --scene/--frame or from --rgb/--depth and a camera.
fn load_input(a: &GraspArgs) -> anyhow::Result<FrameInput> {
    if let (Some(dir), Some(ts)) = (&a.scene, &a.frame) {
        let calib = match &a.calib_dir {
            Some(d) => CalibrationSource::Dir(d.clone()),
            None => CalibrationSource::Presets,
        };
        let f = load_frame(dir, ts, &calib)
            .with_context(|| format!("loading frame {ts} of {}", dir.display()))?;
        if let (Some(l), None) = (&a.label, &f.labels) {
            bail!(
                "--label {l}: frame {ts} has no labels: missing label file {}",
                f.paths.labels.display()
            );
        }
        return Ok(FrameInput::from_clubs(f));
    }
    let (Some(rgb), Some(depth)) = (&a.rgb, &a.depth) else {
        bail!("give --scene DIR --frame TS, or --rgb R.png --depth D.png with a camera");
    };
    let (camera, calib_scale) = camera_from_flags(a.intrinsics.as_deref(), a.calib.as_deref())?;
    let depth = load_depth_png(depth, a.depth_scale.or(calib_scale).unwrap_or(0.001))?;
    let rgb = load_rgb(rgb)?;
    let camera = camera.for_image_size(depth.width(), depth.height())?;
    Ok(FrameInput {
        rgb: Some(rgb),
        depth,
        camera,
        labels: Vec::new(),
        container: Vec::new(),
    })
}

/// Runs `girth grasp`.
pub fn run(a: GraspArgs) -> anyhow::Result<ExitCode> {
    // Read and check everything before any work, and work before any write.
    // clap waives `requires` when the required flag conflicts with one given (--frame with --rgb,
    // --negative with --mask), so these would be ignored silently.
    if a.frame.is_some() && a.scene.is_none() {
        bail!("--frame needs --scene SENSOR_DIR (with --rgb/--depth there is no frame to pick)");
    }
    if !a.negative.is_empty() && a.prompt.is_empty() {
        bail!("--negative needs --prompt (it only steers the prompt segmenter)");
    }
    let prompted = !a.prompt.is_empty() || a.bbox.is_some();
    if a.seg.given() && !prompted {
        bail!("--segmenter, --sam-encoder and --sam-decoder need --prompt or --box");
    }
    if a.top_k == 0 {
        bail!("--top-k must be at least 1");
    }
    if a.explain == Some(0) {
        bail!("--explain RANK: ranks start at 1");
    }
    for p in [a.overlay.as_deref(), a.ply.as_deref()]
        .into_iter()
        .flatten()
    {
        check_output_dir(p)?;
    }
    if let Some(j) = a.json.as_deref().filter(|j| *j != "-") {
        check_output_dir(Path::new(j))?;
    }
    let gripper = Gripper::from_urdf(
        &a.gripper,
        &UrdfOptions {
            hand_link: a.hand_link.clone(),
            package_paths: search_path(
                &a.package_paths,
                std::env::var_os("ROS_PACKAGE_PATH").as_deref(),
            ),
        },
    )
    .with_context(|| format!("reading gripper {}", a.gripper.display()))?;
    for w in &gripper.warnings {
        eprintln!("girth: warning: {w}");
    }
    let segmenter = if prompted { Some(a.seg.build()?) } else { None };
    let input = load_input(&a)?;
    let target = if let Some(m) = &a.mask {
        Target::Mask(load_mask_png(m)?)
    } else if let Some(l) = &a.label {
        Target::Label(l.clone())
    } else {
        Target::Prompts(Prompts {
            positive: a.prompt.clone(),
            negative: a.negative.clone(),
            bbox: a.bbox,
        })
    };
    let mut opts = GraspOptions {
        measure: MeasureOptions {
            mode: a.mode.into(),
            stride: a.stride,
            ..MeasureOptions::default()
        },
        ..GraspOptions::default()
    };
    if let Some(s) = segmenter {
        opts.segmenter = s;
    }
    opts.plan.score.top_k = a.top_k;
    opts.plan.score.mu = a.mu;
    opts.plan.collide.roll = !a.no_roll;
    opts.plan.collide.raise = !a.no_raise;
    opts.plan.collide.step_deg = a.step_deg;
    opts.plan.collide.pad_margin = a.pad_margin;
    if let Some(p) = a.min_score {
        opts.plan.score.min_score = p;
    }
    opts.plan.collide.approach_m = a.approach_m;
    opts.plan.score.ranker = match a.ranker {
        RankerArg::Girth => Ranker::Girth,
        RankerArg::Paper => Ranker::Paper,
    };
    let report = grasp(&input, &target, &gripper, &opts)?;

    let json = json_text(&report.json())?;
    let background = draw::background(input.rgb.as_ref(), &report.mask);
    // Encode every output in memory, then stage them all before renaming any into place.
    let mut outputs: Vec<(&Path, Vec<u8>)> = Vec::new();
    if let Some(path) = &a.overlay {
        let img = draw_plan(
            &background,
            Some(&report.mask),
            &report.plan,
            &input.camera,
            &gripper,
        );
        outputs.push((path, image_bytes(&img, path)?));
    }
    if let Some(path) = &a.ply {
        let mut cloud = PlyCloud {
            vertices: scene_points(&input.depth, &input.camera, input.rgb.as_ref(), 2)?,
            edges: Vec::new(),
        };
        add_grasps_to_ply(&mut cloud, &report.plan, &gripper);
        let bytes = encode_ply(&cloud, PlyFormat::BinaryLittleEndian)
            .map_err(|m| anyhow::anyhow!("cannot write {}: {m}", path.display()))?;
        outputs.push((path, bytes));
    }
    if let Some(path) = a.json.as_deref().filter(|j| *j != "-") {
        outputs.push((Path::new(path), json.clone().into_bytes()));
    }
    let staged: Vec<(&Path, &[u8])> = outputs.iter().map(|(p, b)| (*p, b.as_slice())).collect();
    write_all_atomic(&staged)?;
    if a.json.as_deref() == Some("-") {
        writeln!(std::io::stdout().lock(), "{json}")?;
    }
    if a.json.as_deref() != Some("-") {
        print_summary(&report);
    }
    if let Some(rank) = a.explain {
        let Some(g) = report.plan.grasps.iter().find(|g| g.rank == rank) else {
            bail!(
                "--explain {rank}: there are {} grasps (ranks 1 to {})",
                report.plan.grasps.len(),
                report.plan.grasps.len()
            );
        };
        let text = g.explain(&opts.plan.score);
        if a.json.as_deref() == Some("-") {
            eprint!("{text}");
        } else {
            print!("{text}");
        }
    }
    Ok(if report.plan.grasps.is_empty() {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

fn print_summary(r: &girth::pipeline::GraspReport) {
    let p = &r.profile;
    let r_ = r.plan.rejected;
    println!(
        "object ({}{}): {} segments, median diameter {}, length {:.1} mm",
        r.mask_source,
        r.label
            .as_ref()
            .map(|l| format!(" {l}"))
            .unwrap_or_default(),
        p.diameters_m.len(),
        p.median_diameter_m()
            .map_or("-".into(), |d| format!("{:.1} mm", d * 1e3)),
        p.length_m * 1e3
    );
    for g in &r.plan.grasps {
        let j = g.json();
        println!(
            "  #{} score {:.3}  width {:.1} mm  tcp [{:.3}, {:.3}, {:.3}] m  approach [{:.2}, {:.2}, {:.2}]",
            j.rank,
            j.score,
            j.width_m * 1e3,
            j.tcp_m[0],
            j.tcp_m[1],
            j.tcp_m[2],
            j.approach[0],
            j.approach[1],
            j.approach[2]
        );
    }
    if r.plan.grasps.is_empty() {
        println!("  no grasp");
    }
    println!(
        "rejected: {} too wide, {} friction, {} collision  ({:.1} ms)",
        r_.too_wide, r_.friction, r_.collision, r.timings_ms.total
    );
}
