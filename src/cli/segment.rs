//! `girth segment`: one RGB-D frame and prompts → an object mask (or, with `--keypoints
//! --all`, an instance map of every detected object); and the segmenter flags `girth measure`
//! and `girth grasp` share.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use girth::io::clubs::load_frame;
use girth::io::load_rgb;
use girth::pipeline::FrameInput;
use girth::segment::instances::{deepest_point, mask_bbox, segment_detections};
use girth::segment::keypoints::{Detector, DetectorOptions};
use girth::segment::overlay::{bin_overlay, instances_overlay, mask_overlay};
use girth::segment::rgbd::RgbdSegmenter;
use girth::segment::sam::{SamOptions, SamSegmenter};
use girth::segment::{Prompts, RgbdFrame, Segmenter};

use super::common::{DepthCameraArgs, check_output_dir, image_bytes, write_all_atomic};

/// A segmenter backend.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SegmenterKind {
    /// girth's geometry-first RGB-D segmenter: depth jumps, concave creases and support planes
    /// (no model file).
    Rgbd,
    /// Segment Anything (SAM 1 or SAM 2 ONNX exports) over ONNX Runtime.
    Sam,
    /// The frame's own label polygon (`--label NAME` of `girth grasp`; the default there): no
    /// segmenting at all.
    Labels,
}

/// The segmenter flags of `girth segment`, `girth measure` and `girth grasp`.
#[derive(Debug, Args, Clone)]
pub struct SegmenterArgs {
    /// The segmenter of --prompt/--box [default: rgbd], or `labels` with --label.
    #[arg(long, value_enum)]
    pub segmenter: Option<SegmenterKind>,
    /// SAM encoder ONNX export, with --segmenter sam [default: $GIRTH_SAM_ENCODER].
    #[arg(long, value_name = "E.onnx")]
    pub sam_encoder: Option<PathBuf>,
    /// SAM decoder ONNX export, with --segmenter sam [default: $GIRTH_SAM_DECODER].
    #[arg(long, value_name = "D.onnx")]
    pub sam_decoder: Option<PathBuf>,
}

impl SegmenterArgs {
    /// Whether any segmenter flag was given.
    pub fn given(&self) -> bool {
        self.segmenter.is_some() || self.sam_encoder.is_some() || self.sam_decoder.is_some()
    }

    /// Whether `--segmenter labels` was given (the label polygon: only with `--label`).
    pub fn labels(&self) -> bool {
        self.segmenter == Some(SegmenterKind::Labels)
    }

    /// The segmenter the flags choose (models are loaded here, so their errors come first).
    pub fn build(&self) -> anyhow::Result<Arc<dyn Segmenter>> {
        match self.segmenter.unwrap_or(SegmenterKind::Rgbd) {
            SegmenterKind::Labels => bail!(
                "--segmenter labels reads a labelled frame's polygon: give `girth grasp --scene DIR --frame TS --label NAME` (or `girth eval --segmenter labels`), not --prompt/--box"
            ),
            SegmenterKind::Rgbd => {
                if let Some(flag) = [
                    self.sam_encoder.as_ref().map(|_| "--sam-encoder"),
                    self.sam_decoder.as_ref().map(|_| "--sam-decoder"),
                ]
                .into_iter()
                .flatten()
                .next()
                {
                    bail!("{flag} needs --segmenter sam");
                }
                Ok(Arc::new(RgbdSegmenter::default()))
            }
            SegmenterKind::Sam => {
                let path = |flag: &Option<PathBuf>, var: &str, form: &str| {
                    flag.clone()
                        .or_else(|| {
                            std::env::var_os(var)
                                .filter(|v| !v.is_empty())
                                .map(PathBuf::from)
                        })
                        .with_context(|| format!("--segmenter sam needs {form} (or {var})"))
                };
                let enc = path(
                    &self.sam_encoder,
                    "GIRTH_SAM_ENCODER",
                    "--sam-encoder E.onnx",
                )?;
                let dec = path(
                    &self.sam_decoder,
                    "GIRTH_SAM_DECODER",
                    "--sam-decoder D.onnx",
                )?;
                Ok(Arc::new(SamSegmenter::load(
                    &enc,
                    &dec,
                    SamOptions::default(),
                )?))
            }
        }
    }
}

/// Parses `x,y` (px).
pub fn parse_point(s: &str) -> Result<[f64; 2], String> {
    let v = parse_numbers(s, 2, "x,y")?;
    Ok([v[0], v[1]])
}

/// Parses `x0,y0,x1,y1` (px).
pub fn parse_box(s: &str) -> Result<[f64; 4], String> {
    let v = parse_numbers(s, 4, "x0,y0,x1,y1")?;
    Ok([v[0], v[1], v[2], v[3]])
}

fn parse_numbers(s: &str, n: usize, form: &str) -> Result<Vec<f64>, String> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != n {
        return Err(format!("`{s}` is not {form}"));
    }
    parts
        .iter()
        .map(|v| {
            v.trim()
                .parse::<f64>()
                .ok()
                .filter(|f| f.is_finite())
                .ok_or_else(|| format!("`{v}` in `{s}` is not a number"))
        })
        .collect()
}

/// Flags of `girth segment`.
#[derive(Debug, Args)]
#[command(group = clap::ArgGroup::new("what").required(true).multiple(true).args(["prompt", "bbox", "all"]))]
pub struct SegmentArgs {
    /// A Clubs-style sensor folder (`<scene>/<sensor>`), with --frame.
    #[arg(long, value_name = "SENSOR_DIR", requires = "frame", conflicts_with_all = ["rgb", "depth", "intrinsics", "calib"])]
    scene: Option<PathBuf>,
    /// The frame's 10-digit timestamp in --scene.
    #[arg(long, value_name = "TS", requires = "scene")]
    frame: Option<String>,
    /// Folder of CLUBS calibration YAMLs for real CLUBS frames (default: built in).
    #[arg(long, value_name = "DIR", requires = "scene")]
    calib_dir: Option<PathBuf>,
    /// Colour image (PNG/JPEG), registered to --depth.
    #[arg(long, value_name = "R.png", required_unless_present = "scene")]
    rgb: Option<PathBuf>,
    /// 16-bit depth PNG (0 = missing).
    #[arg(long, value_name = "D.png", required_unless_present = "scene")]
    depth: Option<PathBuf>,
    #[command(flatten)]
    cam: DepthCameraArgs,
    /// A point on the object, px `x,y` (repeatable).
    #[arg(long, value_name = "x,y", value_parser = parse_point, num_args = 1.., conflicts_with = "all")]
    prompt: Vec<[f64; 2]>,
    /// A point not on the object, px `x,y` (repeatable).
    #[arg(long, value_name = "x,y", value_parser = parse_point, num_args = 1.., conflicts_with = "all")]
    negative: Vec<[f64; 2]>,
    /// A box the object lies in, px `x0,y0,x1,y1` (top-left and bottom-right corners).
    #[arg(long = "box", id = "bbox", value_name = "x0,y0,x1,y1", value_parser = parse_box, conflicts_with = "all")]
    bbox: Option<[f64; 4]>,
    /// Segment every object: with --keypoints, every object the model detects (best detection
    /// first); without, every object above the support with no prompt (rgbd whole-bin mode,
    /// largest first). --out is then a 16-bit instance map (0 = background, 1, 2, ...).
    #[arg(long)]
    all: bool,
    /// YOLOv8-pose (or YOLOv8 detection) ONNX export whose detections prompt the segmenter:
    /// visible keypoints as points, boxes as box prompts. With --all.
    #[arg(long, value_name = "M.onnx", requires = "all")]
    keypoints: Option<PathBuf>,
    #[command(flatten)]
    seg: SegmenterArgs,
    /// Write the mask PNG here (8-bit, 255 = object; with --all a 16-bit instance map).
    #[arg(long, value_name = "MASK.png")]
    out: PathBuf,
    /// Write a PNG of the mask (or instances) and prompts over the colour image.
    #[arg(long, value_name = "O.png")]
    overlay: Option<PathBuf>,
    /// Write the result as JSON to this file, or to stdout with `-`.
    #[arg(long, value_name = "OUT|-")]
    json: Option<String>,
}

/// Loads the frame from --scene/--frame or from --rgb/--depth and a camera.
fn load_input(a: &SegmentArgs) -> anyhow::Result<FrameInput> {
    if let (Some(dir), Some(ts)) = (&a.scene, &a.frame) {
        let calib = super::common::calib_source(a.calib_dir.as_deref())?;
        let mut f = load_frame(dir, ts, &calib)
            .with_context(|| format!("loading frame {ts} of {}", dir.display()))?;
        f.depth = super::common::with_depth_range(
            f.depth,
            a.cam.depth_range,
            &f.paths.registered_depth.display().to_string(),
        );
        return Ok(FrameInput::from_clubs(f));
    }
    let (Some(rgb), Some(depth)) = (&a.rgb, &a.depth) else {
        bail!("give --scene DIR --frame TS, or --rgb R.png --depth D.png with a camera");
    };
    let (camera, depth) = a.cam.load(depth)?;
    let rgb = load_rgb(rgb)?;
    if rgb.dimensions() != depth.dimensions() {
        bail!(
            "--rgb is {}×{} px but --depth is {}×{} px: they must be registered",
            rgb.width(),
            rgb.height(),
            depth.width(),
            depth.height()
        );
    }
    let camera = camera.for_image_size(depth.width(), depth.height())?;
    Ok(FrameInput {
        rgb: Some(rgb),
        depth,
        camera,
        labels: Vec::new(),
        container: Vec::new(),
    })
}

fn png16(map: &girth::segment::instances::InstanceMap) -> anyhow::Result<Vec<u8>> {
    let mut buf = std::io::Cursor::new(Vec::new());
    map.write_to(&mut buf, image::ImageFormat::Png)?;
    Ok(buf.into_inner())
}

/// Runs `girth segment`.
pub fn run(a: SegmentArgs) -> anyhow::Result<ExitCode> {
    if a.frame.is_some() && a.scene.is_none() {
        bail!("--frame needs --scene SENSOR_DIR (with --rgb/--depth there is no frame to pick)");
    }
    if !a.negative.is_empty() && a.prompt.is_empty() && a.bbox.is_none() {
        bail!("--negative needs --prompt or --box (a point not on the object, beside one on it)");
    }
    check_output_dir(&a.out)?;
    if let Some(p) = &a.overlay {
        check_output_dir(p)?;
    }
    if let Some(j) = a.json.as_deref().filter(|j| *j != "-") {
        check_output_dir(Path::new(j))?;
    }
    if a.all && a.keypoints.is_none() && a.seg.segmenter == Some(SegmenterKind::Sam) {
        bail!(
            "--all without --keypoints is the rgbd segmenter's whole-bin mode: drop --segmenter sam or give --keypoints M.onnx"
        );
    }
    let segmenter = a.seg.build()?;
    let detector = match &a.keypoints {
        Some(p) => Some(Detector::load(p, DetectorOptions::default())?),
        None => None,
    };
    let input = load_input(&a)?;
    let frame = RgbdFrame {
        rgb: input.rgb.as_ref(),
        depth: &input.depth,
        camera: &input.camera,
    };
    let t0 = Instant::now();
    let mut outputs: Vec<(&Path, Vec<u8>)> = Vec::new();
    let (json, summary, found) = if let Some(det) = &detector {
        let rgb = frame.rgb_checked("keypoint")?;
        let detections = det.detect(rgb)?;
        let t1 = Instant::now();
        let vis = f64::from(det.options().keypoint_visibility);
        let inst = segment_detections(segmenter.as_ref(), &frame, &detections, vis)?;
        let ms = |a: Instant, b: Instant| (b - a).as_secs_f64() * 1e3;
        let mut json = inst.json();
        json["segmenter"] = segmenter.name().into();
        json["detections"] = detections.len().into();
        json["timings_ms"] = serde_json::json!({
            "detect": ms(t0, t1), "segment": ms(t1, Instant::now()), "total": ms(t0, Instant::now()),
        });
        outputs.push((&a.out, png16(&inst.map)?));
        if let Some(p) = &a.overlay {
            outputs.push((p, image_bytes(&instances_overlay(rgb, &inst, vis), p)?));
        }
        let summary = format!(
            "{} objects from {} detections ({} skipped), segmenter {}  ({:.1} ms)",
            inst.objects.len(),
            detections.len(),
            inst.skipped.len(),
            segmenter.name(),
            ms(t0, Instant::now())
        );
        (json, summary, !inst.objects.is_empty())
    } else if a.all {
        let rgbd = RgbdSegmenter::default();
        let bin = rgbd.segment_all(&frame)?;
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        let mut json = bin.json();
        json["segmenter"] = "rgbd".into();
        json["timings_ms"] = serde_json::json!({"segment": ms});
        outputs.push((&a.out, png16(&bin.map)?));
        if let Some(p) = &a.overlay {
            let bg = input
                .rgb
                .clone()
                .unwrap_or_else(|| image::RgbImage::new(input.depth.width(), input.depth.height()));
            outputs.push((p, image_bytes(&bin_overlay(&bg, &bin), p)?));
        }
        let summary = format!(
            "{} objects above {} support planes, segmenter rgbd  ({ms:.1} ms)",
            bin.objects.len(),
            bin.support_planes
        );
        (json, summary, !bin.objects.is_empty())
    } else {
        let prompts = Prompts {
            positive: a.prompt.clone(),
            negative: a.negative.clone(),
            bbox: a.bbox,
        };
        let s = segmenter.segment(&frame, &prompts)?;
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        let area = s.mask.pixels().filter(|p| p.0[0] > 0).count();
        let bbox = mask_bbox(&s.mask);
        let deepest = deepest_point(&s.mask);
        let json = serde_json::json!({
            "segmenter": segmenter.name(),
            "confidence": s.confidence,
            "mask_area_px": area,
            "bbox_px": bbox,
            "deepest_px": deepest,
            "prompts": {"positive": prompts.positive, "negative": prompts.negative, "box": prompts.bbox},
            "timings_ms": {"segment": ms},
        });
        let mut png = std::io::Cursor::new(Vec::new());
        s.mask.write_to(&mut png, image::ImageFormat::Png)?;
        outputs.push((&a.out, png.into_inner()));
        if let Some(p) = &a.overlay {
            let bg = girth::draw::background(input.rgb.as_ref(), &s.mask);
            let label = format!("{}  confidence {:.2}", segmenter.name(), s.confidence);
            outputs.push((
                p,
                image_bytes(&mask_overlay(&bg, &s.mask, &prompts, &label), p)?,
            ));
        }
        let summary = format!(
            "mask ({}): {area} px, bbox {}, confidence {:.3}  ({ms:.1} ms)",
            segmenter.name(),
            bbox.map_or("-".into(), |b| format!(
                "[{}, {}, {}, {}]",
                b[0], b[1], b[2], b[3]
            )),
            s.confidence
        );
        (json, summary, area > 0)
    };
    let text = serde_json::to_string_pretty(&json)?;
    if let Some(j) = a.json.as_deref().filter(|j| *j != "-") {
        outputs.push((Path::new(j), text.clone().into_bytes()));
    }
    let staged: Vec<(&Path, &[u8])> = outputs.iter().map(|(p, b)| (*p, b.as_slice())).collect();
    write_all_atomic(&staged)?;
    if a.json.as_deref() == Some("-") {
        writeln!(std::io::stdout().lock(), "{text}")?;
    } else {
        println!("{summary}");
    }
    Ok(if found {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// Where `girth grasp --all` writes.
#[derive(Debug)]
pub struct GraspAllOutputs<'a> {
    /// `--json OUT|-`.
    pub json: Option<&'a str>,
    /// `--overlay O.png`.
    pub overlay: Option<&'a Path>,
}

/// `girth grasp --all`: every object of the bin segmented with no prompt (rgbd whole-bin mode),
/// grasps planned for each, objects ordered by their best grasp's score (the best grasp in the
/// bin first). JSON `{"segmenter", "objects": [{"instance_id", "area_px", "bbox_px",
/// "deepest_px", "grasps": [...]}], "skipped": [{"instance_id", "reason"}], "timings_ms"}`.
pub fn grasp_all(
    input: &FrameInput,
    gripper: &girth::gripper::Gripper,
    opts: &girth::pipeline::GraspOptions,
    out: &GraspAllOutputs<'_>,
) -> anyhow::Result<ExitCode> {
    use girth::pipeline::{Target, grasp};
    let t0 = Instant::now();
    let frame = RgbdFrame {
        rgb: input.rgb.as_ref(),
        depth: &input.depth,
        camera: &input.camera,
    };
    let bin = RgbdSegmenter::shared().segment_all(&frame)?;
    let t_seg = t0.elapsed().as_secs_f64() * 1e3;
    let mut planned = Vec::new();
    let mut skipped = Vec::new();
    for o in &bin.objects {
        let mask = bin.mask(o.id);
        match grasp(input, &Target::Mask(mask.clone()), gripper, opts) {
            Ok(r) if !r.plan.grasps.is_empty() => planned.push((o, mask, r)),
            Ok(_) => skipped.push(serde_json::json!({
                "instance_id": o.id, "reason": "no grasp passed the gates and the collision check",
            })),
            Err(e) => {
                skipped.push(serde_json::json!({"instance_id": o.id, "reason": e.to_string()}))
            }
        }
    }
    planned.sort_by(|a, b| {
        b.2.plan.grasps[0]
            .scored
            .score
            .total_cmp(&a.2.plan.grasps[0].scored.score)
    });
    let objects: Vec<serde_json::Value> = planned
        .iter()
        .map(|(o, _, r)| {
            serde_json::json!({
                "instance_id": o.id,
                "area_px": o.area_px,
                "bbox_px": o.bbox_px,
                "deepest_px": o.deepest_px,
                "grasps": r.plan.json().grasps,
            })
        })
        .collect();
    let ms = t0.elapsed().as_secs_f64() * 1e3;
    let json = serde_json::json!({
        "segmenter": "rgbd",
        "objects": objects,
        "skipped": skipped,
        "timings_ms": {"segment": t_seg, "total": ms},
    });
    let text = serde_json::to_string_pretty(&json)?;
    let mut outputs: Vec<(&Path, Vec<u8>)> = Vec::new();
    if let Some(p) = out.overlay {
        let bg = input
            .rgb
            .clone()
            .unwrap_or_else(|| image::RgbImage::new(input.depth.width(), input.depth.height()));
        let mut img = bg;
        // Worst first, so the best is drawn on top.
        for (o, mask, r) in planned.iter().rev() {
            img =
                girth::grasp::overlay::draw_plan(&img, Some(mask), &r.plan, &input.camera, gripper);
            let [x, y] = o.deepest_px;
            girth::draw::text(
                &mut img,
                x as i32 + 6,
                y as i32 - 8,
                18.0,
                image::Rgb([255, 255, 255]),
                &format!("#{}", o.id),
            );
        }
        outputs.push((p, image_bytes(&img, p)?));
    }
    if let Some(j) = out.json.filter(|j| *j != "-") {
        outputs.push((Path::new(j), text.clone().into_bytes()));
    }
    let staged: Vec<(&Path, &[u8])> = outputs.iter().map(|(p, b)| (*p, b.as_slice())).collect();
    write_all_atomic(&staged)?;
    if out.json == Some("-") {
        writeln!(std::io::stdout().lock(), "{text}")?;
    } else {
        println!(
            "{} objects, {} with grasps ({} skipped){}  ({ms:.0} ms)",
            bin.objects.len(),
            planned.len(),
            skipped.len(),
            planned.first().map_or(String::new(), |(o, _, r)| format!(
                "; pick next: instance {} (S = {:.3})",
                o.id, r.plan.grasps[0].scored.score
            ))
        );
    }
    Ok(if planned.is_empty() {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}
