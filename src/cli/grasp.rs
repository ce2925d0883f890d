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
use girth::io::clubs::{FrameParts, load_frame_with};
use girth::io::ply::{PlyCloud, PlyFormat, encode_ply, scene_points};
use girth::io::{load_mask_png, load_rgb};
use girth::measure::MeasureOptions;
use girth::pipeline::{
    FrameInput, GraspOptions, SimTruth, Target, ValidateOptions, Validation, VerifyOptions, grasp,
    rank_held_first, sim_scene, validate_plan, verify_plan,
};
use girth::segment::Prompts;

use super::common::{
    DepthCameraArgs, ProtocolArg, check_output_dir, image_bytes, json_text, write_all_atomic,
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
#[command(group = clap::ArgGroup::new("target").multiple(true).args(["prompt", "bbox", "mask", "label"]))]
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
    #[arg(long, value_name = "R.png", required_unless_present_any = ["scene", "validate_protocol"])]
    rgb: Option<PathBuf>,
    /// 16-bit depth PNG (0 = missing).
    #[arg(long, value_name = "D.png", required_unless_present_any = ["scene", "validate_protocol"])]
    depth: Option<PathBuf>,
    #[command(flatten)]
    cam: DepthCameraArgs,
    /// The gripper's URDF (a bare hand or a whole arm with the hand at its end).
    #[arg(
        long,
        value_name = "URDF",
        required_unless_present = "validate_protocol"
    )]
    gripper: Option<PathBuf>,
    /// The link the hand frame is fixed to (default: found from the two fingers).
    #[arg(long, value_name = "NAME")]
    hand_link: Option<String>,
    /// A directory to search for `package://` meshes, before ROS_PACKAGE_PATH (repeatable).
    #[arg(long = "package-path", value_name = "DIR")]
    package_paths: Vec<PathBuf>,
    /// A point on the object, px `x,y` (repeatable), segmented by --segmenter (default: girth's
    /// geometry-first RGB-D segmenter, no model file).
    #[arg(long, value_name = "x,y", value_parser = parse_point, num_args = 1.., conflicts_with_all = ["mask", "label"])]
    prompt: Vec<[f64; 2]>,
    /// A point not on the object, px `x,y` (repeatable), with --prompt.
    #[arg(long, value_name = "x,y", value_parser = parse_point, num_args = 1.., requires = "prompt")]
    negative: Vec<[f64; 2]>,
    /// Whole-bin mode: segment every object above the support with no prompt (the rgbd
    /// segmenter), plan grasps for each; the best grasp in the bin first, then the others,
    /// each with its object's instance id.
    #[arg(long, conflicts_with_all = ["mask", "label", "prompt", "bbox"])]
    all: bool,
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
    /// Keep collision-free grasps that the predicted pad contacts say will drop (a pad on a
    /// slope past atan mu or meeting nothing, a neighbour lying on an occluded end or over the
    /// side, the centre of mass more than 40 mm off the contact line, 50 mm when it lies
    /// nearly straight below or above it; see README "Grasps that hold").
    #[arg(long)]
    no_pad_gates: bool,
    /// Where no other family has a free grasp, try surface grasps approached along gravity
    /// (girth ranker; see README "Where girth misses what `exhaustive` holds").
    #[arg(long)]
    gravity_family: bool,
    /// Where no other family has a free grasp, try top-down grasps of a standing solid along
    /// its measured axis (girth ranker; off by default, see README "Where girth misses what
    /// `exhaustive` holds").
    #[arg(long)]
    axial_family: bool,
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
    #[command(flatten)]
    sim: ValidateArgs,
}

/// Other objects in the hold simulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ClutterArg {
    /// Fixed colliders.
    Fixed,
    /// Dynamic bodies.
    Dynamic,
}

/// The hold-simulation flags of `girth grasp`.
#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// Simulate each of the top k for hold in rapier (close, lift, tug, shake): adds "hold" to
    /// every grasp, timings_ms.validate, marks in the overlay, and ranks held grasps first.
    #[arg(long)]
    validate: bool,
    /// Verify before returning: simulate the top grasps in order on girth's own model of the
    /// scene (the measured object, the observed depth surface, gravity from the support plane;
    /// never ground truth) until one holds, and rank that one first. Adds "verify" to every
    /// grasp and timings_ms.verify.
    #[arg(long)]
    verify: bool,
    /// With --verify: most grasps simulated.
    #[arg(long, value_name = "N", default_value_t = 7, requires = "verify")]
    verify_budget: usize,
    /// With --verify: return no grasp when none of the simulated ones held.
    #[arg(long, requires = "verify")]
    abstain: bool,
    /// Print the hold protocol (every number of a trial) as JSON and exit.
    #[arg(long)]
    validate_protocol: bool,
    /// Write one strip image per simulated grasp into DIR (grasp_<rank>.png), drawn from the
    /// camera.
    #[arg(long, value_name = "DIR", requires = "validate")]
    sim_video: Option<PathBuf>,
    /// The protocol preset.
    #[arg(long, value_enum, default_value_t = ProtocolArg::Issue)]
    protocol: ProtocolArg,
    /// Friction coefficient finger–object in the simulation.
    #[arg(long, default_value_t = 0.5)]
    friction: f64,
    /// Density of the measured solid on a real frame, kg/m³.
    #[arg(long, default_value_t = 600.0)]
    density: f64,
    /// Other objects fixed or dynamic in the simulation (generated scenes).
    #[arg(long, value_enum, default_value_t = ClutterArg::Fixed)]
    clutter: ClutterArg,
    /// Grip force per pad, N [default: the URDF's effort limit, or 70 N with a warning].
    #[arg(long, value_name = "N")]
    force: Option<f64>,
    /// Closing speed per pad, m/s [default: the URDF's velocity limit, or 0.1 m/s with a warning].
    #[arg(long, value_name = "M_S")]
    finger_speed: Option<f64>,
}

impl ValidateArgs {
    /// The hold protocol these flags give.
    fn hold_params(&self) -> anyhow::Result<girth::sim::HoldParams> {
        let p = girth::sim::HoldParams {
            friction: self.friction,
            grip_force_n: self.force,
            finger_speed_m_s: self.finger_speed,
            clutter: match self.clutter {
                ClutterArg::Fixed => girth::sim::Clutter::Fixed,
                ClutterArg::Dynamic => girth::sim::Clutter::Dynamic,
            },
            ..self.protocol.hold_params()
        };
        p.validate()
            .context("--friction, --force or --finger-speed")?;
        if !(self.density.is_finite() && self.density > 0.0) {
            bail!("--density {}: must be finite and > 0 kg/m³", self.density);
        }
        Ok(p)
    }
}

/// Loads the frame from --scene/--frame or from --rgb/--depth and a camera, with the frame's
/// ground truth when it has one (a generated scene).
fn load_input(a: &GraspArgs) -> anyhow::Result<(FrameInput, Option<girth::io::truth::Truth>)> {
    if let (Some(dir), Some(ts)) = (&a.scene, &a.frame) {
        let calib = super::common::calib_source(a.calib_dir.as_deref())?;
        // The colour image only for what reads it: the segmenters (a prompt, a box, --all),
        // and the overlay, the PLY and the simulation's strips, which draw it.
        let rgb = !a.prompt.is_empty()
            || a.bbox.is_some()
            || a.all
            || a.overlay.is_some()
            || a.ply.is_some()
            || a.sim.sim_video.is_some();
        let mut f = load_frame_with(dir, ts, &calib, FrameParts { rgb })
            .with_context(|| format!("loading frame {ts} of {}", dir.display()))?;
        f.depth = super::common::with_depth_range(
            f.depth,
            a.cam.depth_range,
            &f.paths.registered_depth.display().to_string(),
        );
        if let (Some(l), None) = (&a.label, &f.labels) {
            bail!(
                "--label {l}: frame {ts} has no labels: missing label file {}",
                f.paths.labels.display()
            );
        }
        let truth = f.truth.clone();
        let mut input = FrameInput::from_clubs(f);
        if !rgb {
            input.rgb = None;
        }
        return Ok((input, truth));
    }
    let (Some(rgb), Some(depth)) = (&a.rgb, &a.depth) else {
        bail!("give --scene DIR --frame TS, or --rgb R.png --depth D.png with a camera");
    };
    let (camera, depth) = a.cam.load(depth)?;
    let rgb = load_rgb(rgb)?;
    let camera = camera.for_image_size(depth.width(), depth.height())?;
    Ok((
        FrameInput {
            rgb: Some(rgb),
            depth,
            camera,
            labels: Vec::new(),
            container: Vec::new(),
        },
        None,
    ))
}

/// Runs `girth grasp`.
pub fn run(a: GraspArgs) -> anyhow::Result<ExitCode> {
    let hold_params = a.sim.hold_params()?;
    if a.sim.validate_protocol {
        writeln!(std::io::stdout().lock(), "{}", json_text(&hold_params)?)?;
        return Ok(ExitCode::SUCCESS);
    }
    if a.prompt.is_empty() && a.bbox.is_none() && a.mask.is_none() && a.label.is_none() && !a.all {
        bail!("give the target: --prompt, --box, --mask, --label or --all");
    }
    let Some(gripper_path) = a.gripper.clone() else {
        bail!("--gripper URDF is required");
    };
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
    if a.seg.labels() {
        if a.label.is_none() || prompted {
            bail!(
                "--segmenter labels needs --label NAME (the frame's label polygon) and no --prompt/--box"
            );
        }
        if a.seg.sam_encoder.is_some() || a.seg.sam_decoder.is_some() {
            bail!("--sam-encoder and --sam-decoder need --segmenter sam");
        }
    } else if a.seg.given() && !prompted {
        bail!("--segmenter, --sam-encoder and --sam-decoder need --prompt or --box");
    }
    if a.top_k == 0 {
        bail!("--top-k must be at least 1");
    }
    if let Some(d) = &a.sim.sim_video {
        std::fs::create_dir_all(d)
            .with_context(|| format!("--sim-video: cannot create {}", d.display()))?;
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
        &gripper_path,
        &UrdfOptions {
            hand_link: a.hand_link.clone(),
            package_paths: search_path(
                &a.package_paths,
                std::env::var_os("ROS_PACKAGE_PATH").as_deref(),
            ),
        },
    )
    .with_context(|| format!("reading gripper {}", gripper_path.display()))?;
    for w in &gripper.warnings {
        eprintln!("girth: warning: {w}");
    }
    let segmenter = if prompted { Some(a.seg.build()?) } else { None };
    let (input, truth) = load_input(&a)?;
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
    opts.plan.score.pad_gates = !a.no_pad_gates;
    opts.plan.gravity_family = a.gravity_family;
    opts.plan.axial_family = a.axial_family;
    opts.plan.collide.approach_m = a.approach_m;
    opts.plan.score.ranker = match a.ranker {
        RankerArg::Girth => Ranker::Girth,
        RankerArg::Paper => Ranker::Paper,
    };
    if a.all {
        if a.sim.validate || a.sim.verify || a.explain.is_some() || a.ply.is_some() {
            bail!(
                "--all plans every object of the bin: --validate, --verify, --explain and --ply are for one object"
            );
        }
        let out = super::segment::GraspAllOutputs {
            json: a.json.as_deref(),
            overlay: a.overlay.as_deref(),
        };
        return super::segment::grasp_all(&input, &gripper, &opts, &out);
    }
    let mut report = grasp(&input, &target, &gripper, &opts)?;
    let verification = if a.sim.verify {
        if a.sim.verify_budget == 0 {
            bail!("--verify-budget must be at least 1");
        }
        let vopts = VerifyOptions {
            hold: hold_params.clone(),
            density_kg_m3: a.sim.density,
            budget: a.sim.verify_budget,
            abstain: a.sim.abstain,
            ..VerifyOptions::default()
        };
        let v = verify_plan(&input, &mut report, &gripper, &vopts)?;
        let mut said = std::collections::BTreeSet::new();
        for w in v
            .warnings
            .iter()
            .chain(v.verdicts.iter().flatten().flat_map(|h| &h.warnings))
        {
            if said.insert(w.clone()) {
                eprintln!("girth: warning: verify: {w}");
            }
        }
        Some(v)
    } else {
        None
    };
    let validation = if a.sim.validate {
        let vopts = ValidateOptions {
            hold: hold_params.clone(),
            density_kg_m3: a.sim.density,
            ..ValidateOptions::default()
        };
        let sim_truth = truth
            .as_ref()
            .zip(a.scene.as_deref())
            .map(|(t, d)| SimTruth {
                truth: t,
                sensor_dir: d,
            });
        let mut v = validate_plan(&input, sim_truth, &report, &gripper, &vopts)?;
        let mut said = std::collections::BTreeSet::new();
        for w in v
            .warnings
            .iter()
            .chain(v.holds.iter().flat_map(|h| &h.warnings))
        {
            if said.insert(w.clone()) {
                eprintln!("girth: warning: {w}");
            }
        }
        rank_held_first(&mut report, &mut v);
        if let Some(dir) = &a.sim.sim_video {
            write_sim_video(dir, &input, sim_truth, &report, &gripper, &vopts)?;
        }
        Some(v)
    } else {
        None
    };

    let json = json_text(&report.json_value_verified(validation.as_ref(), verification.as_ref()))?;
    // Encode every output in memory, then stage them all before renaming any into place.
    let mut outputs: Vec<(&Path, Vec<u8>)> = Vec::new();
    if let Some(path) = &a.overlay {
        // The overlay's background only when an overlay is asked for (a whole-image copy).
        let background = draw::background(input.rgb.as_ref(), &report.mask);
        let mut img = draw_plan(
            &background,
            Some(&report.mask),
            &report.plan,
            &input.camera,
            &gripper,
        );
        if let Some(v) = &validation {
            mark_holds(&mut img, &report, v, &input.camera);
        }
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
        if let Some(ver) = &verification {
            if ver.abstained {
                println!(
                    "  verify: none of the {} grasps simulated on girth's own model held: no grasp (--abstain)",
                    ver.simulated
                );
            }
            for g in &report.plan.grasps {
                if let Some((planned, Some(h))) = ver.of(g) {
                    println!(
                        "  verify #{} (planned #{planned}): {} ({})",
                        g.rank,
                        if h.success { "held" } else { h.stage.name() },
                        h.detail
                    );
                }
            }
        }
        if let Some(v) = &validation {
            for (g, h) in report.plan.grasps.iter().zip(&v.holds) {
                println!(
                    "  hold #{}: {} ({})",
                    g.rank,
                    if h.success { "held" } else { h.stage.name() },
                    h.detail
                );
            }
        }
    }
    if let Some(rank) = a.explain {
        let Some(g) = report.plan.grasps.iter().find(|g| g.rank == rank) else {
            bail!(
                "--explain {rank}: there are {} grasps (ranks 1 to {})",
                report.plan.grasps.len(),
                report.plan.grasps.len()
            );
        };
        let mut text = g.explain(&opts.plan.score);
        text += &centre_of_gravity_note(&report.profile);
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

/// Where the CoG term's centre of gravity comes from, for `--explain`: the centroid of what was
/// measured, and whether an end is hidden so that the object's own may lie beyond it.
fn centre_of_gravity_note(p: &girth::measure::Profile) -> String {
    let c = p.centroid();
    let mut o = format!(
        "  centre of gravity (the CoG term): [{:.4}, {:.4}, {:.4}] m, the centroid of the measured {}",
        c.x,
        c.y,
        c.z,
        format!("{:?}", p.shape).to_lowercase()
    );
    let hidden: Vec<String> = p
        .ends
        .iter()
        .filter(|e| e.state != girth::measure::EndState::Visible)
        .map(|e| format!("{:?} end {:?}", e.side, e.state).to_lowercase())
        .collect();
    if hidden.is_empty() {
        o += ", both ends seen\n";
    } else {
        o += &format!(
            " — only its visible part: the {} (length ≥ {:.1} mm), so the object's centre of gravity may lie beyond this one, towards the hidden end\n",
            hidden.join(" and the "),
            p.length_m * 1e3
        );
    }
    o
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
    if let Some(why) = r.no_grasp_reason() {
        println!("  no grasp: {why}");
    }
    let pads = r_.pads_summary();
    println!(
        "rejected: {} too wide, {} friction, {} collision{pads}  ({:.1} ms)",
        r_.too_wide, r_.friction, r_.collision, r.timings_ms.total
    );
}

/// Marks each simulated grasp at its TCP's image: a green ring and tick when it held, a red
/// cross and the stage where it ended when it did not.
fn mark_holds(
    img: &mut image::RgbImage,
    report: &girth::pipeline::GraspReport,
    v: &Validation,
    camera: &girth::camera::Camera,
) {
    let green = image::Rgb([40, 220, 80]);
    let red = image::Rgb([240, 40, 40]);
    let r = (img.height() as f64 / 60.0).clamp(6.0, 16.0);
    for (g, h) in report.plan.grasps.iter().zip(&v.holds) {
        let t = g.clearance.hand.translation.vector;
        let Some(c) = camera.project(&nalgebra::Point3::from(t)) else {
            continue;
        };
        let (x, y) = (c.x, c.y);
        if h.success {
            let ring: Vec<[f64; 2]> = (0..24)
                .map(|k| {
                    let a = std::f64::consts::TAU * f64::from(k) / 24.0;
                    [x + r * a.cos(), y + r * a.sin()]
                })
                .collect();
            draw::polygon(img, &ring, 2.0, green);
            draw::thick_line(
                img,
                [x - 0.5 * r, y],
                [x - 0.1 * r, y + 0.4 * r],
                2.5,
                green,
            );
            draw::thick_line(
                img,
                [x - 0.1 * r, y + 0.4 * r],
                [x + 0.6 * r, y - 0.5 * r],
                2.5,
                green,
            );
        } else {
            draw::thick_line(img, [x - r, y - r], [x + r, y + r], 2.5, red);
            draw::thick_line(img, [x - r, y + r], [x + r, y - r], 2.5, red);
            draw::text(
                img,
                (x + r + 2.0) as i32,
                (y - r) as i32,
                (r * 1.4) as f32,
                red,
                h.stage.name(),
            );
        }
    }
}

/// `--sim-video DIR`: one strip image per grasp (`grasp_<rank>.png`, the ranks of the JSON), the trial
/// replayed ([`girth::sim::replay`]) and drawn from the camera.
fn write_sim_video(
    dir: &Path,
    input: &FrameInput,
    truth: Option<SimTruth>,
    report: &girth::pipeline::GraspReport,
    gripper: &Gripper,
    opts: &ValidateOptions,
) -> anyhow::Result<()> {
    let (object, env, _) = sim_scene(input, truth, report, gripper, opts)?;
    let background = match &input.rgb {
        Some(rgb) => rgb.clone(),
        None => draw::background(None, &report.mask),
    };
    for g in &report.plan.grasps {
        let pose = girth::sim::GraspPose::from_planned(g);
        let (r, frames, shapes) =
            girth::sim::replay(&pose, gripper, &object, &env, &opts.hold, 0.25)?;
        let img = girth::sim::video::strip(
            &background,
            &input.camera,
            &r,
            &frames,
            &shapes,
            &object,
            &env,
            8,
            240,
        );
        let path = dir.join(format!("grasp_{}.png", g.rank));
        write_all_atomic(&[(&path, &image_bytes(&img, &path)?)])?;
    }
    Ok(())
}
