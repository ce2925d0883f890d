//! The end-to-end call: one RGB-D frame, a target, a gripper → ranked, collision-checked grasps.
//!
//! ```text
//! Target ──► mask (given, a dataset label, or segmented from prompts)
//!        ──► measure::measure ──► Profile
//!        ──► grasp::plan::plan (candidates → score → collide → top k) ──► GraspReport
//! ```
//!
//! This is what `girth grasp` and the examples call; each stage is also usable alone.

use std::sync::Arc;
use std::time::Instant;

use image::RgbImage;
use serde::Serialize;

use crate::camera::Camera;
use crate::collide::CollideError;
use crate::container::{ContainerBox, container_from_truth};
use crate::grasp::plan::{GraspJson, Plan, PlanInput, PlanOptions, RejectedJson, plan_timed};
use crate::gripper::Gripper;
use crate::io::{DepthMap, IoError, Mask};
use crate::measure::mask::bounding_box;
use crate::measure::{MeasureError, MeasureOptions, Profile, SkeletonMode, measure};
use crate::plane::GravitySource;
use crate::segment::{Prompts, RgbdFrame, RgbdSegmenter, SegmentError, Segmenter};

/// Errors of the end-to-end call.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PipelineError {
    /// `--label` was given but the frame has no labels.
    #[error("the frame has no labels to pick `{0}` from")]
    NoLabels(String),
    /// No label has that name or index.
    #[error("no label `{wanted}` in this frame; labels are: {}", .available.iter().enumerate().map(|(i, n)| format!("{i}: {n}")).collect::<Vec<_>>().join(", "))]
    UnknownLabel {
        /// What was asked for.
        wanted: String,
        /// The frame's labels, in order.
        available: Vec<String>,
    },
    /// The target mask is empty.
    #[error("the target mask has no object pixels")]
    EmptyTarget,
    /// Images of different sizes.
    #[error(transparent)]
    Io(#[from] IoError),
    /// Segmenting failed.
    #[error("segmenting the target")]
    Segment(#[from] SegmentError),
    /// Measuring failed.
    #[error("measuring the target")]
    Measure(#[from] MeasureError),
    /// Planning failed.
    #[error("planning grasps")]
    Plan(#[from] CollideError),
    /// The hold simulation could not be set up or run.
    #[error("simulating the hold")]
    Sim(#[from] crate::sim::SimError),
}

/// A named object mask (a dataset label).
#[derive(Debug, Clone, PartialEq)]
pub struct NamedMask {
    /// The label's name.
    pub name: String,
    /// Its mask (255 = object), the frame's size.
    pub mask: Mask,
}

/// One RGB-D frame with what is known about it.
#[derive(Debug, Clone)]
pub struct FrameInput {
    /// The colour image, registered to the depth map (optional: only the overlay and the
    /// segmenter's colour term use it).
    pub rgb: Option<RgbImage>,
    /// Depth in metres, registered to `rgb`.
    pub depth: DepthMap,
    /// The camera of `depth`.
    pub camera: Camera,
    /// The frame's labels, when it comes from a labelled dataset.
    pub labels: Vec<NamedMask>,
    /// The container's walls and floor, camera frame, when known.
    pub container: Vec<ContainerBox>,
}

impl FrameInput {
    /// A frame of a Clubs-style scene: its colour image, depth, camera and labels, and, for a
    /// generated scene, its box as collision geometry.
    pub fn from_clubs(frame: crate::io::clubs::Frame) -> Self {
        let container = frame
            .truth
            .as_ref()
            .map(container_from_truth)
            .unwrap_or_default();
        let labels = frame
            .labels
            .unwrap_or_default()
            .into_iter()
            .map(|l| NamedMask {
                name: l.name,
                mask: l.mask,
            })
            .collect();
        Self {
            rgb: Some(frame.rgb),
            depth: frame.depth,
            camera: frame.camera,
            labels,
            container,
        }
    }
}

/// Which object to grasp.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    /// A mask of the object.
    Mask(Mask),
    /// A label of the frame, by name or by index (`"2"`).
    Label(String),
    /// Point prompts for the segmenter.
    Prompts(Prompts),
}

/// Options of the end-to-end call.
#[derive(Debug, Clone)]
pub struct GraspOptions {
    /// The measuring core.
    pub measure: MeasureOptions,
    /// The planner (score, scene mesh, collision).
    pub plan: PlanOptions,
    /// The segmenter used for [`Target::Prompts`] (default: [`RgbdSegmenter`]); shared, so
    /// one loaded model serves every call.
    pub segmenter: Arc<dyn Segmenter>,
}

impl Default for GraspOptions {
    fn default() -> Self {
        Self {
            measure: MeasureOptions::default(),
            plan: PlanOptions::default(),
            segmenter: RgbdSegmenter::shared(),
        }
    }
}

/// Wall-clock time of each stage, milliseconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct PipelineTimings {
    /// Getting the mask (segmenting, or picking the label).
    pub segment: f64,
    /// The measuring core.
    pub measure: f64,
    /// Candidates and scores.
    pub grasp: f64,
    /// Scene mesh and collision checks.
    pub collide: f64,
    /// All of it.
    pub total: f64,
}

/// The result: the mask used, the measured profile, the plan.
#[derive(Debug, Clone)]
pub struct GraspReport {
    /// Where the mask came from: `"mask"`, `"label"` or the segmenter's name.
    pub mask_source: String,
    /// The segmenter's confidence in the mask (`None` for a given mask or a label).
    pub mask_confidence: Option<f64>,
    /// The label's name, for [`Target::Label`].
    pub label: Option<String>,
    /// The target's mask.
    pub mask: Mask,
    /// The measured object.
    pub profile: Profile,
    /// The ranked, collision-checked grasps.
    pub plan: Plan,
    /// Stage timings.
    pub timings_ms: PipelineTimings,
}

/// The object as `girth grasp --json` summarises it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObjectJson {
    /// Where the mask came from: `"mask"`, `"label"` or the segmenter's name.
    pub source: String,
    /// The segmenter's confidence in the mask, in [0, 1]; null for a given mask or a label.
    pub mask_confidence: Option<f64>,
    /// The label's name, for [`Target::Label`].
    pub label: Option<String>,
    /// The skeleton construction used.
    pub mode: SkeletonMode,
    /// The shape model: `rod`, `revolution`, `sphere` or `box`.
    pub shape: crate::measure::ShapeModel,
    /// With `"shape": "box"`, the box fit (axes, seen extents, centre), as `girth measure`
    /// reports it.
    #[serde(rename = "box", skip_serializing_if = "Option::is_none")]
    pub cuboid: Option<crate::measure::CuboidFit>,
    /// Object pixels in the mask.
    pub mask_area_px: usize,
    /// The mask's bounding box `[x, y, width, height]`, px.
    pub bbox_px: [u32; 4],
    /// Segments cast.
    pub segments: usize,
    /// Segments with a diameter.
    pub valid_segments: usize,
    /// Valid diameters, bottom to top, metres.
    pub diameters_m: Vec<f64>,
    /// Their median, metres.
    pub median_diameter_m: Option<f64>,
    /// Length, metres.
    pub length_m: f64,
    /// An end is hidden (occluded or at the image border): the length is a lower bound.
    pub length_is_lower_bound: bool,
    /// Volume, m³ (a lower bound with `length_is_lower_bound`).
    pub volume_m3: f64,
    /// Centre of the volume, camera frame, metres (of the visible part when an end is hidden).
    pub centroid_m: [f64; 3],
    /// Both ends and whether each is seen, as `girth measure` reports them.
    pub ends: Vec<crate::measure::End>,
}

/// The document of `girth grasp --json`: `{"object", "grasps", "rejected", "timings_ms"}`, camera
/// frame, metres.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GraspReportJson {
    /// The measured object.
    pub object: ObjectJson,
    /// The kept grasps, best first.
    pub grasps: Vec<GraspJson>,
    /// Rejections by reason, and the collided candidates with what they hit.
    pub rejected: RejectedJson,
    /// Why there is no grasp (only when `grasps` is empty): every candidate rejected (see
    /// `rejected`), or no candidate at all and why.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub no_grasp_reason: Option<String>,
    /// Stage timings.
    pub timings_ms: PipelineTimings,
}

impl GraspReport {
    /// Why `plan.grasps` is empty, `None` when it is not.
    pub fn no_grasp_reason(&self) -> Option<String> {
        if !self.plan.grasps.is_empty() {
            return None;
        }
        let r = self.plan.rejected;
        let gated = r.slope + r.pinned + r.com_off;
        let rejected = r.too_wide + r.friction + r.collision + r.too_narrow + r.low_score + gated;
        let (n, valid) = (self.profile.segments.len(), self.profile.diameters_m.len());
        Some(if self.plan.candidates.is_empty() {
            format!(
                "no candidate grasp: the object's profile has {valid} valid of {n} segments, and \
                 a candidate is a valid segment the gripper's fingers can reach"
            )
        } else if rejected > 0 {
            format!(
                "all {} candidates were rejected: {} too wide, {} too narrow, {} outside the \
                 friction cone, {} without a collision-free approach, {} predicted to drop (score \
                 below the minimum), {} predicted to drop by the pads' contacts (a slope, an \
                 occluded end or the centre of mass off the contact line)",
                self.plan.candidates.len(),
                r.too_wide,
                r.too_narrow,
                r.friction,
                r.collision,
                r.low_score,
                gated
            )
        } else {
            format!(
                "{} candidates, none rejected by a gate, and none kept",
                self.plan.candidates.len()
            )
        })
    }
}

impl GraspReport {
    /// The JSON document of `girth grasp` (see [`GraspReportJson`]).
    pub fn json(&self) -> GraspReportJson {
        let p = &self.profile;
        let plan = self.plan.json();
        let [x0, y0, x1, y1] = bounding_box(&self.mask).unwrap_or([0; 4]);
        let area = self.mask.pixels().filter(|v| v.0[0] > 0).count();
        GraspReportJson {
            object: ObjectJson {
                source: self.mask_source.clone(),
                mask_confidence: self.mask_confidence,
                label: self.label.clone(),
                mode: p.mode,
                shape: p.shape,
                cuboid: p.cuboid.clone(),
                mask_area_px: area,
                bbox_px: [x0, y0, x1.saturating_sub(x0) + 1, y1.saturating_sub(y0) + 1],
                segments: p.segments.len(),
                valid_segments: p.diameters_m.len(),
                diameters_m: p.diameters_m.clone(),
                median_diameter_m: p.median_diameter_m(),
                length_m: p.length_m,
                length_is_lower_bound: p.length_is_lower_bound(),
                volume_m3: p.volume_m3,
                centroid_m: p.centroid_m,
                ends: p.ends.clone(),
            },
            grasps: plan.grasps,
            rejected: plan.rejected,
            no_grasp_reason: self.no_grasp_reason(),
            timings_ms: self.timings_ms,
        }
    }
}

/// Picks a label by name (exact, then case-insensitive) or by index.
pub fn pick_label<'a>(
    labels: &'a [NamedMask],
    wanted: &str,
) -> Result<&'a NamedMask, PipelineError> {
    if labels.is_empty() {
        return Err(PipelineError::NoLabels(wanted.to_string()));
    }
    let found = labels
        .iter()
        .find(|l| l.name == wanted)
        .or_else(|| labels.iter().find(|l| l.name.eq_ignore_ascii_case(wanted)))
        .or_else(|| wanted.parse::<usize>().ok().and_then(|i| labels.get(i)));
    found.ok_or_else(|| PipelineError::UnknownLabel {
        wanted: wanted.to_string(),
        available: labels.iter().map(|l| l.name.clone()).collect(),
    })
}

/// Segments, measures and plans grasps on one object of a frame.
///
/// ```
/// use girth::gripper::{Gripper, UrdfOptions};
/// use girth::io::clubs::{CalibrationSource, load_frame};
/// use girth::pipeline::{FrameInput, GraspOptions, Target, grasp};
/// let dir = std::path::Path::new("datasets/clubs-style/sample/box_scenes/box_2/realsense_d415");
/// let frame = FrameInput::from_clubs(load_frame(dir, "1559562611", &CalibrationSource::Presets)?);
/// let hand = Gripper::from_urdf("grippers/franka_hand.urdf".as_ref(), &UrdfOptions::default())?;
/// let target = Target::Label("wine_bottle_2".into());
/// let report = grasp(&frame, &target, &hand, &GraspOptions::default())?;
/// // The bottle is 70–80 mm across (the generator's range); every kept grasp fits the hand.
/// let d = report.profile.median_diameter_m().unwrap();
/// assert!((0.068..0.082).contains(&d), "{d}");
/// assert!(report.plan.grasps.iter().all(|g| g.scored.candidate.width_m <= hand.max_width_m));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn grasp(
    frame: &FrameInput,
    target: &Target,
    gripper: &Gripper,
    opts: &GraspOptions,
) -> Result<GraspReport, PipelineError> {
    let t0 = Instant::now();
    let (w, h) = frame.depth.dimensions();
    if let Some(rgb) = &frame.rgb {
        frame
            .depth
            .check_same_size("the colour image", rgb.width(), rgb.height())?;
    }
    let (mask, source, label, confidence) = match target {
        Target::Mask(m) => (m.clone(), "mask".to_string(), None, None),
        Target::Label(name) => {
            let l = pick_label(&frame.labels, name)?;
            (
                l.mask.clone(),
                "label".to_string(),
                Some(l.name.clone()),
                None,
            )
        }
        Target::Prompts(p) => {
            let view = RgbdFrame {
                rgb: frame.rgb.as_ref(),
                depth: &frame.depth,
                camera: &frame.camera,
            };
            let s = opts.segmenter.segment(&view, p)?;
            let name = opts.segmenter.name().to_string();
            (s.mask, name, None, Some(s.confidence))
        }
    };
    frame
        .depth
        .check_same_size("the target mask", mask.width(), mask.height())?;
    if bounding_box(&mask).is_none() {
        return Err(PipelineError::EmptyTarget);
    }
    debug_assert_eq!(mask.dimensions(), (w, h));
    let t1 = Instant::now();
    // The tote's walls and floor, where the frame knows them, let the ends tell an end
    // against the tote from one under an occluder (`MeasureOptions::container`).
    let with_container;
    let measure_opts = if opts.measure.container.is_empty() && !frame.container.is_empty() {
        with_container = MeasureOptions {
            container: frame.container.clone(),
            ..opts.measure.clone()
        };
        &with_container
    } else {
        &opts.measure
    };
    // One gravity for the frame (its support plane), found once and passed down to the
    // measuring core and the collision scene, unless they were told otherwise.
    let frame_gravity = |src: GravitySource| match src {
        GravitySource::Frame => GravitySource::Frame
            .resolve(&frame.depth, &frame.camera)
            .map_or(GravitySource::Local, |g| {
                GravitySource::Given(g.into_inner().into())
            }),
        other => other,
    };
    let with_gravity;
    let measure_opts = if measure_opts.gravity == GravitySource::Frame {
        with_gravity = MeasureOptions {
            gravity: frame_gravity(GravitySource::Frame),
            ..measure_opts.clone()
        };
        &with_gravity
    } else {
        measure_opts
    };
    let profile = measure(&mask, &frame.depth, &frame.camera, measure_opts)?;
    let t2 = Instant::now();
    let plan_with_gravity;
    let plan_opts = if opts.plan.scene.gravity == GravitySource::Frame {
        let mut p = opts.plan.clone();
        p.scene.gravity = frame_gravity(GravitySource::Frame);
        plan_with_gravity = p;
        &plan_with_gravity
    } else {
        &opts.plan
    };
    let input = PlanInput {
        profile: &profile,
        depth: &frame.depth,
        camera: &frame.camera,
        gripper,
        target: Some(&mask),
        container: &frame.container,
    };
    let (plan, plan_ms) = plan_timed(&input, plan_opts)?;
    let ms = |a: Instant, b: Instant| (b - a).as_secs_f64() * 1e3;
    let timings_ms = PipelineTimings {
        segment: ms(t0, t1),
        measure: ms(t1, t2),
        grasp: plan_ms.grasp,
        collide: plan_ms.collide,
        total: t0.elapsed().as_secs_f64() * 1e3,
    };
    Ok(GraspReport {
        mask_source: source,
        mask_confidence: confidence,
        label,
        mask,
        profile,
        plan,
        timings_ms,
    })
}

/// A generated scene's ground truth, for [`validate_plan`]: the truth and the sensor folder its
/// paths are relative to (`<scene>/<sensor>`).
#[derive(Debug, Clone, Copy)]
pub struct SimTruth<'a> {
    /// The frame's truth.
    pub truth: &'a crate::io::truth::Truth,
    /// The folder its paths (meshes, collision parts) are relative to.
    pub sensor_dir: &'a std::path::Path,
}

/// Options of [`validate_plan`].
#[derive(Debug, Clone, PartialEq)]
pub struct ValidateOptions {
    /// The hold protocol and physics setup.
    pub hold: crate::sim::HoldParams,
    /// Density of the solid of revolution on a real frame, kg/m³ (default 600).
    pub density_kg_m3: f64,
    /// Cell of the observed depth surface simulated on a real frame, metres (default 0.003,
    /// the collision scene's).
    pub surface_cell_m: f64,
}

impl Default for ValidateOptions {
    fn default() -> Self {
        Self {
            hold: crate::sim::HoldParams::default(),
            density_kg_m3: 600.0,
            surface_cell_m: crate::collide::SceneOptions::default().cell_m,
        }
    }
}

/// The hold test of a plan's grasps: one result per grasp, in the plan's order.
#[derive(Debug, Clone)]
pub struct Validation {
    /// One result per grasp of the plan, in its order.
    pub holds: Vec<crate::sim::HoldResult>,
    /// The planner's rank of each grasp (`holds[i]` is of the grasp ranked `planned_ranks[i]`;
    /// [`rank_held_first`] reorders both).
    pub planned_ranks: Vec<usize>,
    /// What the grasped object was simulated as (`"object 3 (spray_can_3), collision parts"`,
    /// `"measured profile"`).
    pub object_source: String,
    /// What had to be assumed building the scene (hulls, gravity from the depth map, …).
    pub warnings: Vec<String>,
    /// Wall-clock time of building the scene and every trial, milliseconds.
    pub wall_ms: f64,
}

/// The grasped object and its surroundings for the hold test of one frame.
///
/// With `truth` (a generated scene): the target is the truth object whose label covers most of
/// the target mask (the frame's labels are the truth's), simulated from its truth geometry
/// ([`crate::sim::Object::from_truth`]); every other object from the truth (fixed, or dynamic with
/// [`crate::sim::Clutter::Dynamic`]), the container from the truth, gravity from the truth.
/// Without (a real frame): the measured object at `density_kg_m3`
/// ([`crate::sim::Object::from_measured`]: the measured ball, box or solid of revolution), the observed depth surface around it
/// (the collision scene's mesh, the target cut out) and the container as fixed colliders, and
/// gravity against the depth map's support plane ([`crate::sim::support::gravity_from_depth`]).
pub fn sim_scene(
    frame: &FrameInput,
    truth: Option<SimTruth>,
    report: &GraspReport,
    gripper: &Gripper,
    opts: &ValidateOptions,
) -> Result<(crate::sim::Object, crate::sim::Environment, Vec<String>), PipelineError> {
    use crate::sim::{Environment, Object, SimError};
    let mut warnings = Vec::new();
    if let Some(SimTruth { truth, sensor_dir }) = truth {
        // The label the target mask lies on most.
        let overlap = |m: &Mask| {
            m.pixels()
                .zip(report.mask.pixels())
                .filter(|(a, b)| a.0[0] > 0 && b.0[0] > 0)
                .count()
        };
        let best = frame
            .labels
            .iter()
            .filter(|l| l.mask.dimensions() == report.mask.dimensions())
            .map(|l| (overlap(&l.mask), l))
            .filter(|(n, _)| *n > 0)
            .max_by_key(|(n, _)| *n);
        let target = best
            .and_then(|(_, l)| truth.objects.iter().find(|o| o.label == l.name))
            .ok_or_else(|| SimError::BadObject {
                why: "the target mask lies on no labelled object of the truth".into(),
            })?;
        let object = Object::from_truth(target, sensor_dir)?;
        let env = Environment::from_truth(truth, sensor_dir, target.id, &frame.container)?;
        return Ok((object, env, warnings));
    }
    let support = crate::sim::support::gravity_from_depth(
        &frame.depth,
        &frame.camera,
        &crate::sim::support::SupportOptions::default(),
    )?;
    let hidden = hidden_extension(&report.profile, &frame.depth, &frame.camera);
    let object = Object::from_measured(
        &report.profile,
        opts.density_kg_m3,
        Some(&support.plane),
        hidden,
    )?;
    for (h, side) in hidden.iter().zip(["start", "end"]) {
        if *h > 0.0 {
            warnings.push(format!(
                "the {side} end is occluded: the measured solid goes on {:.1} mm under what hides it",
                h * 1e3
            ));
        }
    }
    warnings.extend(object.warnings.iter().cloned());
    let mut env = Environment::new(support.gravity_cam.into_inner())?;
    env.container = frame.container.clone();
    let scene = crate::collide::Scene::from_depth(
        &frame.depth,
        &frame.camera,
        &report.profile,
        gripper,
        Some(&report.mask),
        &frame.container,
        &crate::collide::SceneOptions {
            cell_m: opts.surface_cell_m,
            ..crate::collide::SceneOptions::default()
        },
        &crate::collide::CollideOptions::default(),
    )?;
    // Everything the hand can reach: the object's centre ± the hand's radius, the pre-grasp,
    // the lift and the shake.
    let p = &opts.hold;
    let reach = crate::collide::gripper_radius_m(gripper)
        + p.pregrasp_m
        + p.lift_m
        + p.shake_m
        + report.profile.length_m;
    let c = report.profile.centroid_m;
    env.surface = scene.meshes_in_box(
        [c[0] - reach, c[1] - reach, (c[2] - reach).max(1e-3)],
        [c[0] + reach, c[1] + reach, c[2] + reach],
    );
    warnings.push(format!(
        "real frame: the object is the {} at {} kg/m³ ({:.3} kg), gravity {:.2}° from the camera axis (the depth map's support plane)",
        object.source,
        opts.density_kg_m3,
        object.mass_kg,
        support.gravity_cam.angle(&nalgebra::Vector3::z()).to_degrees()
    ));
    Ok((object, env, warnings))
}

/// Step along the axis, metres, of [`hidden_extension`].
const HIDDEN_STEP_M: f64 = 0.002;
/// How much nearer than the object's top a surface must be seen to hide it, metres (depth
/// noise 1 mm at 0.7 m, ×5).
const HIDDEN_NEARER_M: f64 = 0.005;

/// How far the measured object goes on under what hides each occluded end (`[start, end]`,
/// metres; 0 at a seen end or one cut by the border): from the end's point along the axis
/// there, as long as the depth map sees something at least [`HIDDEN_NEARER_M`] nearer than the
/// object's top would be (its occluder), at most the measured length. Where the depth sees the
/// object's top or beyond, the object would be seen, and it is not: it ended.
fn hidden_extension(
    profile: &Profile,
    depth: &DepthMap,
    camera: &crate::camera::Camera,
) -> [f64; 2] {
    use crate::measure::{EndState, Side};
    let rings: Vec<(nalgebra::Point3<f64>, f64)> = profile
        .valid_segments()
        .filter_map(|s| Some((s.midpoint()?, s.diameter_m?)))
        .collect();
    let mut out = [0.0; 2];
    if rings.len() < 2 || profile.shape == crate::measure::ShapeModel::Sphere {
        return out;
    }
    for (k, side) in [Side::Start, Side::End].into_iter().enumerate() {
        let Some(e) = profile
            .ends
            .iter()
            .find(|e| e.side == side && e.state == EndState::Occluded)
        else {
            continue;
        };
        let n = rings.len();
        let (last, inner) = if k == 0 {
            (rings[0], rings[1])
        } else {
            (rings[n - 1], rings[n - 2])
        };
        let tip = nalgebra::Point3::from(e.point_m);
        let dir = (last.0 - inner.0).normalize();
        if !dir.iter().all(|v| v.is_finite()) {
            continue;
        }
        let cap = profile.length_m.max(last.1);
        let mut s = HIDDEN_STEP_M;
        let mut ext = 0.0;
        while s <= cap {
            let q = tip + dir * s;
            let top = q - q.coords.normalize() * (last.1 / 2.0);
            let Some(px) = camera.project(&top) else {
                break;
            };
            let Some(seen) = depth.get(px.x.round() as i64, px.y.round() as i64) else {
                break;
            };
            if f64::from(seen) < top.z - HIDDEN_NEARER_M {
                ext = s;
                s += HIDDEN_STEP_M;
            } else {
                break;
            }
        }
        out[k] = ext;
    }
    out
}

/// Runs the hold test ([`crate::sim::hold`]) on every grasp of `report`'s plan, in its order,
/// on the object and surroundings [`sim_scene`] builds for the frame (`truth` for a generated
/// scene, `None` for a real frame). Deterministic: the same inputs give the same results, bit
/// for bit, apart from the wall-clock times.
///
/// ```no_run
/// # use girth::pipeline::*;
/// # fn f(frame: &FrameInput, report: &GraspReport, hand: &girth::gripper::Gripper) -> Result<(), PipelineError> {
/// let v = validate_plan(frame, None, report, hand, &ValidateOptions::default())?;
/// println!("top-1 held: {}", v.holds.first().is_some_and(|h| h.success));
/// # Ok(()) }
/// ```
pub fn validate_plan(
    frame: &FrameInput,
    truth: Option<SimTruth>,
    report: &GraspReport,
    gripper: &Gripper,
    opts: &ValidateOptions,
) -> Result<Validation, PipelineError> {
    let t0 = Instant::now();
    let (object, env, warnings) = sim_scene(frame, truth, report, gripper, opts)?;
    let mut holds = Vec::with_capacity(report.plan.grasps.len());
    for g in &report.plan.grasps {
        let pose = crate::sim::GraspPose::from_planned(g);
        holds.push(crate::sim::hold(&pose, gripper, &object, &env, &opts.hold)?);
    }
    Ok(Validation {
        holds,
        planned_ranks: report.plan.grasps.iter().map(|g| g.rank).collect(),
        object_source: object.source.clone(),
        warnings,
        wall_ms: t0.elapsed().as_secs_f64() * 1e3,
    })
}

/// Reorders the plan's grasps (and `v`'s results with them) so that those that held come first,
/// each group in its planned order, and renumbers their ranks from 1.
pub fn rank_held_first(report: &mut GraspReport, v: &mut Validation) {
    let n = report.plan.grasps.len().min(v.holds.len());
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by_key(|&i| !v.holds[i].success);
    let grasps = std::mem::take(&mut report.plan.grasps);
    let holds = std::mem::take(&mut v.holds);
    let planned = std::mem::take(&mut v.planned_ranks);
    let mut grasps: Vec<Option<_>> = grasps.into_iter().map(Some).collect();
    let mut holds: Vec<Option<_>> = holds.into_iter().map(Some).collect();
    for (r, i) in order.into_iter().enumerate() {
        let mut g = grasps[i].take().expect("each index once");
        g.rank = r + 1;
        report.plan.grasps.push(g);
        v.holds.push(holds[i].take().expect("each index once"));
        v.planned_ranks
            .push(planned.get(i).copied().unwrap_or(i + 1));
    }
}

/// Options of [`verify_plan`].
#[derive(Debug, Clone, PartialEq)]
pub struct VerifyOptions {
    /// The hold protocol of the planner's own simulation.
    pub hold: crate::sim::HoldParams,
    /// Density of the measured solid, kg/m³ (default 600, as [`ValidateOptions`]).
    pub density_kg_m3: f64,
    /// Most grasps simulated, in the plan's order; the first that holds ends the search
    /// (default 7, the planner's k).
    pub budget: usize,
    /// Return no grasp when none of the simulated ones held (default off).
    pub abstain: bool,
    /// Cell of the depth surface simulated, metres (default 0.006: twice the collision
    /// scene's, still three cells across a 20 mm finger; the contacts of the multibody fingers
    /// with every triangle near the hand are most of a trial's cost, 1.1 s against 2.2 s at
    /// 3 mm on a fit frame).
    pub surface_cell_m: f64,
}

impl Default for VerifyOptions {
    fn default() -> Self {
        Self {
            hold: crate::sim::HoldParams::default(),
            density_kg_m3: 600.0,
            budget: 7,
            abstain: false,
            surface_cell_m: 0.006,
        }
    }
}

/// What the planner's own simulation said about a plan (see [`verify_plan`]).
#[derive(Debug, Clone)]
pub struct Verification {
    /// One verdict per grasp of the plan after [`verify_plan`] reordered it (`None`: not
    /// simulated, past the budget or after the first hold).
    pub verdicts: Vec<Option<crate::sim::HoldResult>>,
    /// The planner's rank of each grasp, in the same order.
    pub planned_ranks: Vec<usize>,
    /// The hand pose of each grasp, in the same order (to find a grasp's verdict after a
    /// later reordering, [`Verification::of`]).
    pub hands: Vec<nalgebra::Isometry3<f64>>,
    /// Grasps simulated.
    pub simulated: usize,
    /// No simulated grasp held and [`VerifyOptions::abstain`] removed every grasp (they are
    /// in `dropped`, planner's order).
    pub abstained: bool,
    /// With `abstained`: the removed grasps and their verdicts.
    pub dropped: Vec<(crate::grasp::plan::Grasp, Option<crate::sim::HoldResult>)>,
    /// What the object was simulated as (`"measured profile"`, `"measured ball"`, …), or why
    /// the model could not be built (then nothing was simulated and the order is the planner's).
    pub object_source: String,
    /// What had to be assumed building the model.
    pub warnings: Vec<String>,
    /// Wall-clock time of building the model and every trial, milliseconds.
    pub wall_ms: f64,
}

/// Model-based verification: simulates the plan's grasps, in its order, on girth's own model
/// of the scene, never on ground truth — the measured object ([`crate::sim::Object::from_measured`])
/// and the observed depth surface as a fixed environment, gravity from the support plane (what
/// [`sim_scene`] builds without truth) — at most `budget` of them, stopping at the first that
/// holds, and moves that one to rank 1 (the others keep their order: [`rank_held_first`] on
/// the verdicts, an unsimulated grasp counting as not held). With `abstain`, a plan none of
/// whose simulated grasps held is emptied. When the model cannot be built (too few valid
/// segments for a solid), nothing is simulated, the plan is left as it is and the reason is in
/// `object_source` and `warnings`. Deterministic like [`validate_plan`].
pub fn verify_plan(
    frame: &FrameInput,
    report: &mut GraspReport,
    gripper: &Gripper,
    opts: &VerifyOptions,
) -> Result<Verification, PipelineError> {
    let t0 = Instant::now();
    let n = report.plan.grasps.len();
    let mut v = Verification {
        verdicts: vec![None; n],
        planned_ranks: report.plan.grasps.iter().map(|g| g.rank).collect(),
        hands: report
            .plan
            .grasps
            .iter()
            .map(|g| g.clearance.hand)
            .collect(),
        simulated: 0,
        abstained: false,
        dropped: Vec::new(),
        object_source: String::new(),
        warnings: Vec::new(),
        wall_ms: 0.0,
    };
    if n == 0 {
        return Ok(v);
    }
    let vopts = ValidateOptions {
        hold: opts.hold.clone(),
        density_kg_m3: opts.density_kg_m3,
        surface_cell_m: opts.surface_cell_m,
    };
    let (object, env, warnings) = match sim_scene(frame, None, report, gripper, &vopts) {
        Ok(x) => x,
        Err(PipelineError::Sim(e)) if !matches!(e, crate::sim::SimError::BadParam { .. }) => {
            v.object_source = format!("no model: {e}");
            v.warnings.push(format!(
                "verification skipped, the plan is the planner's: {e}"
            ));
            v.wall_ms = t0.elapsed().as_secs_f64() * 1e3;
            return Ok(v);
        }
        Err(e) => return Err(e),
    };
    v.object_source = object.source.clone();
    v.warnings = warnings;
    let mut held = None;
    for (i, g) in report.plan.grasps.iter().enumerate().take(opts.budget) {
        let pose = crate::sim::GraspPose::from_planned(g);
        let r = crate::sim::hold(&pose, gripper, &object, &env, &opts.hold)?;
        v.simulated += 1;
        let ok = r.success;
        v.verdicts[i] = Some(r);
        if ok {
            held = Some(i);
            break;
        }
    }
    match held {
        Some(i) if i > 0 => {
            let g = report.plan.grasps.remove(i);
            report.plan.grasps.insert(0, g);
            let r = v.verdicts.remove(i);
            v.verdicts.insert(0, r);
            let p = v.planned_ranks.remove(i);
            v.planned_ranks.insert(0, p);
            let h = v.hands.remove(i);
            v.hands.insert(0, h);
            for (k, g) in report.plan.grasps.iter_mut().enumerate() {
                g.rank = k + 1;
            }
        }
        Some(_) => {}
        None if opts.abstain => {
            v.abstained = true;
            v.dropped = std::mem::take(&mut report.plan.grasps)
                .into_iter()
                .zip(std::mem::take(&mut v.verdicts))
                .collect();
            v.planned_ranks.clear();
            v.hands.clear();
        }
        None => {}
    }
    v.wall_ms = t0.elapsed().as_secs_f64() * 1e3;
    Ok(v)
}

/// A hold result as `girth grasp --validate` writes it in each grasp's `"hold"`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HoldJson {
    /// Held to the end of the protocol.
    pub success: bool,
    /// Where the trial ended (`collision`, `approach`, `no_contact`, `dropped_lift`,
    /// `dropped_tug`, `dropped_shake`, `ok`).
    pub stage: crate::sim::Stage,
    /// Largest slip of the object relative to the hand, metres.
    pub slip_m: f64,
    /// How far the object moved while the fingers closed, metres.
    pub object_motion_close_m: f64,
    /// Deepest interpenetration over the trial, metres.
    pub penetration_max_m: f64,
    /// Wall-clock time of the trial, milliseconds.
    pub wall_ms: f64,
}

impl From<&crate::sim::HoldResult> for HoldJson {
    fn from(r: &crate::sim::HoldResult) -> Self {
        Self {
            success: r.success,
            stage: r.stage,
            slip_m: r.slip_m,
            object_motion_close_m: r.object_motion_close_m,
            penetration_max_m: r.penetration_max_m,
            wall_ms: r.wall_ms,
        }
    }
}

impl Verification {
    /// The verdict and planner's rank of `g` (found by its hand pose), when `g` was in the
    /// verified plan: `Some((planned_rank, verdict))`, the verdict `None` when not simulated.
    pub fn of(
        &self,
        g: &crate::grasp::plan::Grasp,
    ) -> Option<(usize, Option<&crate::sim::HoldResult>)> {
        self.hands
            .iter()
            .position(|h| *h == g.clearance.hand)
            .map(|i| (self.planned_ranks[i], self.verdicts[i].as_ref()))
    }
}

impl GraspReport {
    /// [`GraspReport::json_value`] with the planner's own simulation: `"verify"` (a verdict as
    /// `"hold"` writes one, or null when the grasp was not simulated) and `"planned_rank"` in
    /// every grasp, `"verify": {"object_source", "simulated", "abstained", "warnings"}` in the
    /// document and `timings_ms.verify`.
    pub fn json_value_verified(
        &self,
        v: Option<&Validation>,
        ver: Option<&Verification>,
    ) -> serde_json::Value {
        let mut doc = self.json_value(v);
        let Some(ver) = ver else {
            return doc;
        };
        if let Some(gs) = doc.get_mut("grasps").and_then(|g| g.as_array_mut()) {
            for (gj, g) in gs.iter_mut().zip(&self.plan.grasps) {
                if let (Some(o), Some((planned, verdict))) = (gj.as_object_mut(), ver.of(g)) {
                    o.insert("planned_rank".into(), serde_json::json!(planned));
                    o.insert(
                        "verify".into(),
                        verdict.map_or(serde_json::Value::Null, |h| {
                            serde_json::to_value(HoldJson::from(h)).expect("plain data")
                        }),
                    );
                }
            }
        }
        if let Some(o) = doc.as_object_mut() {
            o.insert(
                "verify".into(),
                serde_json::json!({
                    "object_source": ver.object_source,
                    "simulated": ver.simulated,
                    "abstained": ver.abstained,
                    "warnings": ver.warnings,
                }),
            );
            if ver.abstained {
                o.insert(
                    "no_grasp_reason".into(),
                    serde_json::json!(format!(
                        "none of the {} grasps simulated on girth's own model of the scene held (--verify abstains)",
                        ver.simulated
                    )),
                );
            }
        }
        if let Some(t) = doc.get_mut("timings_ms").and_then(|t| t.as_object_mut()) {
            t.insert("verify".into(), serde_json::json!(ver.wall_ms));
        }
        doc
    }

    /// [`GraspReport::json`] as a JSON value, with `"hold"` and `"planned_rank"` (the planner's
    /// rank, before [`rank_held_first`]) added to every grasp and `timings_ms.validate` when `v`
    /// is given (the grasps in `report`'s order).
    pub fn json_value(&self, v: Option<&Validation>) -> serde_json::Value {
        let mut doc = serde_json::to_value(self.json()).expect("plain data serialises");
        if let Some(v) = v {
            if let Some(gs) = doc.get_mut("grasps").and_then(|g| g.as_array_mut()) {
                for ((g, h), r) in gs.iter_mut().zip(&v.holds).zip(&v.planned_ranks) {
                    if let Some(o) = g.as_object_mut() {
                        o.insert("planned_rank".into(), serde_json::json!(r));
                        o.insert(
                            "hold".into(),
                            serde_json::to_value(HoldJson::from(h)).expect("plain data"),
                        );
                    }
                }
            }
            if let Some(t) = doc.get_mut("timings_ms").and_then(|t| t.as_object_mut()) {
                t.insert("validate".into(), serde_json::json!(v.wall_ms));
            }
        }
        doc
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn named(n: &str) -> NamedMask {
        NamedMask {
            name: n.into(),
            mask: Mask::new(2, 2),
        }
    }

    #[test]
    fn labels_by_name_case_or_index() {
        let ls = vec![named("can_1"), named("Wine_Bottle")];
        assert_eq!(pick_label(&ls, "can_1").unwrap().name, "can_1");
        assert_eq!(pick_label(&ls, "wine_bottle").unwrap().name, "Wine_Bottle");
        assert_eq!(pick_label(&ls, "1").unwrap().name, "Wine_Bottle");
        let e = pick_label(&ls, "mug").unwrap_err().to_string();
        assert!(
            e.contains("0: can_1") && e.contains("1: Wine_Bottle"),
            "{e}"
        );
        assert!(matches!(
            pick_label(&[], "x"),
            Err(PipelineError::NoLabels(_))
        ));
    }
}
