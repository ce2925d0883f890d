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
use crate::segment::{Prompts, RegionSegmenter, RgbdFrame, SegmentError, Segmenter};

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
    /// The segmenter used for [`Target::Prompts`] (default: [`RegionSegmenter`]); shared, so
    /// one loaded model serves every call.
    pub segmenter: Arc<dyn Segmenter>,
}

impl Default for GraspOptions {
    fn default() -> Self {
        Self {
            measure: MeasureOptions::default(),
            plan: PlanOptions::default(),
            segmenter: Arc::new(RegionSegmenter::default()),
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
    /// Volume, m³.
    pub volume_m3: f64,
    /// Centre of the volume, camera frame, metres.
    pub centroid_m: [f64; 3],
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
        let rejected = r.too_wide + r.friction + r.collision + r.too_narrow + r.low_score;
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
                 below the minimum)",
                self.plan.candidates.len(),
                r.too_wide,
                r.too_narrow,
                r.friction,
                r.collision,
                r.low_score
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
                mask_area_px: area,
                bbox_px: [x0, y0, x1.saturating_sub(x0) + 1, y1.saturating_sub(y0) + 1],
                segments: p.segments.len(),
                valid_segments: p.diameters_m.len(),
                diameters_m: p.diameters_m.clone(),
                median_diameter_m: p.median_diameter_m(),
                length_m: p.length_m,
                volume_m3: p.volume_m3,
                centroid_m: p.centroid_m,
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
    let profile = measure(&mask, &frame.depth, &frame.camera, &opts.measure)?;
    let t2 = Instant::now();
    let input = PlanInput {
        profile: &profile,
        depth: &frame.depth,
        camera: &frame.camera,
        gripper,
        target: Some(&mask),
        container: &frame.container,
    };
    let (plan, plan_ms) = plan_timed(&input, &opts.plan)?;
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
