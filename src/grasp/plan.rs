//! Ranked, collision-checked grasps for one object: candidates → score → collide → top k.
//!
//! ```
//! use girth::grasp::plan::{PlanInput, PlanOptions, plan};
//! use girth::gripper::Gripper;
//! use girth::testing::analytic::cylinder_case;
//! use girth::measure::{MeasureOptions, measure};
//! // A 30 mm cylinder 0.6 m away, in front of a plane, and GraspNet's three-box gripper.
//! let case = cylinder_case(30.0);
//! let r = case.render();
//! let profile = measure(&r.mask, &r.depth, &case.camera, &MeasureOptions::default()).unwrap();
//! let hand = Gripper::parallel_boxes("box", 0.08, 0.05, 0.02, 0.01, 0.02, 0.02, 70.0);
//! let input = PlanInput {
//!     profile: &profile,
//!     depth: &r.depth,
//!     camera: &case.camera,
//!     gripper: &hand,
//!     target: Some(&r.mask),
//!     container: &[],
//! };
//! let plan = plan(&input, &PlanOptions::default()).unwrap();
//! let best = &plan.grasps[0];
//! assert_eq!(best.rank, 1);
//! assert!((best.scored.candidate.width_m - 0.030).abs() < 1e-3); // across the cylinder
//! ```
//!
//! The scorer ranks every candidate that passes the width and friction gates; the collision check
//! walks that ranking best first and keeps the first `top_k` that are collision-free (trying turned
//! approaches) and at least the minimum separation apart, counting the rest as `collision`.

use std::time::Instant;

use image::GrayImage;
use serde::Serialize;

use super::approach::{Clearance, check};
use super::candidate::{Candidate, candidates};
use super::score::{Rejected, ScoreOptions, Scored, score, select};
use crate::camera::Camera;
use crate::collide::{CollideError, CollideOptions, Scene, SceneOptions};
use crate::container::ContainerBox;
use crate::gripper::Gripper;
use crate::io::DepthMap;
use crate::math::quat_xyzw;
use crate::measure::Profile;

/// What the planner plans on: one measured object in its frame, and the gripper.
#[derive(Debug, Clone, Copy)]
pub struct PlanInput<'a> {
    /// The measured object.
    pub profile: &'a Profile,
    /// The frame's depth map (metres), registered to the object's mask.
    pub depth: &'a DepthMap,
    /// The camera of `depth`.
    pub camera: &'a Camera,
    /// The gripper.
    pub gripper: &'a Gripper,
    /// The object's mask: its pixels (dilated) are cut from the collision mesh.
    pub target: Option<&'a GrayImage>,
    /// The container's boxes, camera frame.
    pub container: &'a [ContainerBox],
}

/// Everything the planner can be told.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlanOptions {
    /// Scoring (ranker, weights, μ, top k, separation).
    pub score: ScoreOptions,
    /// Scene mesh.
    pub scene: SceneOptions,
    /// Collision check (clearance, approach distance, tilt, step).
    pub collide: CollideOptions,
}

/// One kept grasp.
#[derive(Debug, Clone, PartialEq)]
pub struct Grasp {
    /// 1-based rank.
    pub rank: usize,
    /// The scored candidate.
    pub scored: Scored,
    /// The approach and hand pose the collision check found free.
    pub clearance: Clearance,
}

/// The planner's result.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Every candidate lifted from the profile, bottom to top.
    pub candidates: Vec<Candidate>,
    /// Candidates that passed the gates, best first (the overlay's heat map).
    pub ranked: Vec<Scored>,
    /// The top k, collision-free, best first.
    pub grasps: Vec<Grasp>,
    /// Rejections by reason.
    pub rejected: Rejected,
    /// Segment indices of the candidates checked and found without a collision-free approach.
    pub collided: Vec<usize>,
}

/// Wall-clock time of the planner's stages, milliseconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct PlanTimings {
    /// Candidates and scores.
    pub grasp: f64,
    /// Building the scene (in [`plan`]) and the collision checks.
    pub collide: f64,
}

/// One grasp as JSON (camera frame, metres).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GraspJson {
    /// 1-based rank.
    pub rank: usize,
    /// `S`.
    pub score: f64,
    /// The terms of `S` and the friction margin.
    pub terms: super::score::Terms,
    /// `[contact for finger 0, contact for finger 1]`.
    pub contacts_m: [[f64; 3]; 2],
    /// Grasp width, metres.
    pub width_m: f64,
    /// Tool centre point.
    pub tcp_m: [f64; 3],
    /// Hand orientation (camera ← hand), `[x, y, z, w]`.
    pub quat_xyzw: [f64; 4],
    /// Unit approach direction.
    pub approach: [f64; 3],
    /// Whether the collision check passed (always true for kept grasps).
    pub collision_free: bool,
}

/// The grasps and rejections as JSON: `{"grasps": [...], "rejected": {...}}`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanJson {
    /// Kept grasps, best first.
    pub grasps: Vec<GraspJson>,
    /// Rejections by reason.
    pub rejected: Rejected,
}

impl Grasp {
    /// This grasp as JSON.
    pub fn json(&self) -> GraspJson {
        let c = &self.scored.candidate;
        let p = |v: nalgebra::Point3<f64>| [v.x, v.y, v.z];
        let t = self.clearance.hand.translation.vector;
        let a = self.clearance.approach;
        GraspJson {
            rank: self.rank,
            score: self.scored.score,
            terms: self.scored.terms,
            contacts_m: [p(c.contacts_m[0]), p(c.contacts_m[1])],
            width_m: c.width_m,
            tcp_m: [t.x, t.y, t.z],
            quat_xyzw: quat_xyzw(&self.clearance.hand.rotation),
            approach: [a.x, a.y, a.z],
            collision_free: true,
        }
    }
}

impl Plan {
    /// The grasps and rejections as JSON.
    pub fn json(&self) -> PlanJson {
        PlanJson {
            grasps: self.grasps.iter().map(Grasp::json).collect(),
            rejected: self.rejected,
        }
    }
}

/// Plans grasps on a scene already built, after [`PlanOptions::validate`] (reuse a scene for
/// several objects' checks in one frame only when they share the target, whose pixels are cut
/// from the mesh). `input.target` and `input.container` are not used: the scene holds them.
pub fn plan_in_scene(
    input: &PlanInput,
    scene: &Scene,
    opts: &PlanOptions,
) -> Result<Plan, CollideError> {
    opts.validate(input.gripper)?;
    Ok(plan_checked(input, scene, opts).0)
}

/// [`plan_in_scene`] on options already validated, with its timings.
fn plan_checked(input: &PlanInput, scene: &Scene, opts: &PlanOptions) -> (Plan, PlanTimings) {
    let PlanInput {
        profile,
        depth,
        camera,
        gripper,
        ..
    } = *input;
    let t0 = Instant::now();
    let cands = candidates(profile, depth, camera);
    let scoring = score(&cands, profile, gripper, &opts.score);
    let t1 = Instant::now();
    let (kept, refused) = select(
        &scoring.ranked,
        opts.score.top_k,
        scoring.min_separation,
        |s| check(scene, gripper, &s.candidate, &opts.collide, opts.score.mu),
    );
    let mut rejected = scoring.rejected;
    rejected.collision = refused.len();
    let collided = refused
        .iter()
        .map(|&i| scoring.ranked[i].candidate.segment_index)
        .collect();
    let grasps = kept
        .into_iter()
        .enumerate()
        .map(|(r, (i, clearance))| {
            // The grasp as held (rolled, raised): its contacts, width and normals.
            let mut scored = scoring.ranked[i].clone();
            scored.candidate = clearance.candidate;
            Grasp {
                rank: r + 1,
                scored,
                clearance,
            }
        })
        .collect();
    let plan = Plan {
        candidates: cands,
        ranked: scoring.ranked,
        grasps,
        rejected,
        collided,
    };
    let timings = PlanTimings {
        grasp: (t1 - t0).as_secs_f64() * 1e3,
        collide: t1.elapsed().as_secs_f64() * 1e3,
    };
    (plan, timings)
}

impl PlanOptions {
    /// Checks every number against its range (μ > 0, finite weights, clearance and approach
    /// ≥ 0, step > 0, tilt in [0, 90]°), and the gripper's maximum opening (> 0).
    pub fn validate(&self, gripper: &Gripper) -> Result<(), CollideError> {
        let bad = |field, value, why| Err(CollideError::BadOption { field, value, why });
        let s = &self.score;
        let c = &self.collide;
        if !(s.mu.is_finite() && s.mu > 0.0) {
            return bad("mu", s.mu, "must be finite and > 0");
        }
        if let Some(w) = s.weights.iter().find(|w| !w.is_finite()) {
            return bad("weights", *w, "must be finite");
        }
        if let Some(d) = s.min_separation_m.filter(|d| !(d.is_finite() && *d >= 0.0)) {
            return bad("min_separation_m", d, "must be finite and ≥ 0");
        }
        for (field, value) in [("clearance_m", c.clearance_m), ("approach_m", c.approach_m)] {
            if !(value.is_finite() && value >= 0.0) {
                return bad(field, value, "must be finite and ≥ 0");
            }
        }
        if !(c.step_deg.is_finite() && c.step_deg > 0.0) {
            return bad("step_deg", c.step_deg, "must be finite and > 0");
        }
        if !(c.max_tilt_deg.is_finite() && (0.0..=90.0).contains(&c.max_tilt_deg)) {
            return bad(
                "max_tilt_deg",
                c.max_tilt_deg,
                "must be within [0, 90] degrees",
            );
        }
        let w = gripper.max_width_m;
        if !(w.is_finite() && w > 0.0) {
            return bad("gripper max_width_m", w, "must be finite and > 0");
        }
        Ok(())
    }
}

/// Builds the scene (depth mesh minus `input.target`, plus `input.container`) and plans grasps on
/// it, after [`PlanOptions::validate`]. See the module docs for an example.
pub fn plan(input: &PlanInput, opts: &PlanOptions) -> Result<Plan, CollideError> {
    plan_timed(input, opts).map(|(p, _)| p)
}

/// [`plan`], with the wall-clock time of its stages.
pub fn plan_timed(
    input: &PlanInput,
    opts: &PlanOptions,
) -> Result<(Plan, PlanTimings), CollideError> {
    opts.validate(input.gripper)?;
    let t0 = Instant::now();
    let scene = Scene::from_depth(
        input.depth,
        input.camera,
        input.profile,
        input.gripper,
        input.target,
        input.container,
        &opts.scene,
        &opts.collide,
    )?;
    let build_ms = t0.elapsed().as_secs_f64() * 1e3;
    let (p, mut timings) = plan_checked(input, &scene, opts);
    timings.collide += build_ms;
    Ok((p, timings))
}
