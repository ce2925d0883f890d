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

use super::approach::{
    Clearance, Samples, check_about_approach_with, check_about_with, check_turned_about_with,
    measure_clearance,
};
use super::candidate::{
    Candidate, Section, axial_candidates, box_candidates, candidates, gravity_candidates,
    surface_candidates, widen_under_pads,
};
use super::lift::{LIFT_M, LIFT_PIN_MIN_POINTS, lift_path, revolution_samples};
use super::pads::{Drop, MeasuredSolid, lowest_occluder, predict_on, side_resting};
use super::score::{Ranker, Rejected, ScoreOptions, Scored, hold_probability, score, select};
use super::unseen::possible_centres_of_mass;
use crate::camera::Camera;
use crate::collide::{CollideError, CollideOptions, Obstacle, Scene, SceneOptions};
use crate::container::ContainerBox;
use crate::gripper::Gripper;
use crate::io::DepthMap;
use crate::math::quat_xyzw;
use crate::measure::{Profile, ShapeModel};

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

impl PlanInput<'_> {
    /// The collision scene of this input ([`Scene::from_depth`] on its depth, camera, profile,
    /// gripper, target and container), as [`plan`] builds it.
    pub fn scene(
        &self,
        scene: &crate::collide::SceneOptions,
        collide: &CollideOptions,
    ) -> Result<Scene, CollideError> {
        Scene::from_depth(
            self.depth,
            self.camera,
            self.profile,
            self.gripper,
            self.target,
            self.container,
            scene,
            collide,
        )
    }
}

/// Everything the planner can be told.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanOptions {
    /// Scoring (ranker, weights, μ, top k, separation).
    pub score: ScoreOptions,
    /// Scene mesh.
    pub scene: SceneOptions,
    /// Collision check (clearance, approach distance, tilt, step).
    pub collide: CollideOptions,
    /// How many collided candidates [`Plan::collisions`] explains (default [`MAX_EXPLAINED`];
    /// each costs a full sweep query of every gripper shape against every obstacle). A caller
    /// that never reads the explanations (`girth eval`) sets 0; nothing else in the plan
    /// depends on them.
    pub explain: usize,
    /// Try the gravity family ([`gravity_candidates`]) where no other family has a free,
    /// ungated grasp (girth ranker, a target mask; default off, `--gravity-family`: on five
    /// fit seeds it held 4 more objects and dropped 3, README "Where girth misses what
    /// `exhaustive` holds").
    pub gravity_family: bool,
    /// Try the axial family ([`axial_candidates`]: top-down grasps of a standing solid along
    /// its measured axis) where no other candidate family has a free, ungated grasp (girth
    /// ranker; before the gravity family). Default off: on fit seeds 5100, 5200 and 5300 it
    /// changed no object's grasp (3–4 objects a seed have its candidates, none of them free;
    /// README "Where girth misses what `exhaustive` holds").
    pub axial_family: bool,
}

impl Default for PlanOptions {
    fn default() -> Self {
        Self {
            score: ScoreOptions::default(),
            scene: SceneOptions::default(),
            collide: CollideOptions::default(),
            explain: MAX_EXPLAINED,
            gravity_family: false,
            axial_family: false,
        }
    }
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
    /// Every candidate lifted from the profile, bottom to top, then (girth ranker, with a
    /// target mask) those from the observed surface ([`surface_candidates`]), then (girth
    /// ranker, a box fit) those across the box's faces ([`box_candidates`]), then (girth ranker,
    /// and none of those free) those from above along a standing solid's axis
    /// ([`axial_candidates`], [`PlanOptions::axial_family`]) and then (a target mask,
    /// [`PlanOptions::gravity_family`], still none free) the surface grasps along gravity
    /// ([`gravity_candidates`]).
    pub candidates: Vec<Candidate>,
    /// Candidates that passed the gates, best first (the overlay's heat map); the gravity
    /// family's, when it was tried, after the others, best first among themselves.
    pub ranked: Vec<Scored>,
    /// The top k, collision-free, best first.
    pub grasps: Vec<Grasp>,
    /// Rejections by reason.
    pub rejected: Rejected,
    /// Segment indices of the candidates checked and found without a collision-free approach.
    pub collided: Vec<usize>,
    /// The candidates checked and found without a collision-free approach, best first, with
    /// what their preferred pose hits (the first [`PlanOptions::explain`] of them).
    pub collisions: Vec<Collided>,
    /// Gravity in the camera frame as the collision scene took it (the support plane's
    /// downward normal, else the view ray; [`crate::collide::Scene::gravity`]).
    pub gravity_cam: nalgebra::Unit<nalgebra::Vector3<f64>>,
}

/// The least the pre-shape must exceed the widest chord under the pads, metres (default
/// clearance 10 mm, clamped to the maximum opening down to this): 2 mm per side, a D415's edge
/// error at 0.7 m. A cup measured 78.5 mm across, pre-shaped to the Franka's 80 mm, touched it
/// in the hold test before closing.
pub const MIN_OPENING_MARGIN_M: f64 = 0.004;

/// How many collided candidates [`Plan::collisions`] explains (each costs a full sweep query).
pub const MAX_EXPLAINED: usize = 12;

/// A candidate the collision check rejected, as JSON.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Collided {
    /// Its score.
    pub score: f64,
    /// Its width, metres.
    pub width_m: f64,
    /// The midpoint of its contacts (its preferred TCP), camera frame, metres.
    pub tcp_m: [f64; 3],
    /// Its preferred approach.
    pub approach: [f64; 3],
    /// The model of its section.
    pub section: Section,
    /// What the preferred (straight, unrolled) approach hits, one entry per gripper shape:
    /// e.g. `"finger 0 hits the target at 85 % of the approach"`.
    pub reasons: Vec<String>,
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
    /// Tool centre point: the hand frame's origin, between the pad centres. It is the midpoint
    /// of `contacts_m` moved back along the approach by `contact_offset_m`.
    pub tcp_m: [f64; 3],
    /// How far the contact line lies from the pad centres towards the finger tips, metres (the
    /// TCP's raise; 0 unless the tips had to clear something, at most half the pad height less
    /// `--pad-margin`).
    pub contact_offset_m: f64,
    /// How far the contact line lies inside the pads, from their nearer edge along the
    /// approach, metres.
    pub pad_overlap_m: f64,
    /// The pre-shape width the collision check used (width + clearance, at most the gripper's
    /// maximum): open the hand to this before the approach.
    pub opening_m: f64,
    /// The model that gave the contacts and width: `"circle"`, `"surface"`, `"box"` or `"axial"`.
    pub section: Section,
    /// The smallest distance from the open hand to the scene other than the target over the
    /// approach, metres (exact, at most 32 mm; see [`Scene::clearance`]).
    pub clearance_m: f64,
    /// Hand orientation (camera ← hand), `[x, y, z, w]`.
    pub quat_xyzw: [f64; 4],
    /// Unit approach direction.
    pub approach: [f64; 3],
}

/// The grasps and rejections as JSON: `{"grasps": [...], "rejected": {...}}`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanJson {
    /// Kept grasps, best first.
    pub grasps: Vec<GraspJson>,
    /// Rejections by reason, and the collided candidates with what they hit.
    pub rejected: RejectedJson,
}

/// The rejections as JSON: the counts of [`Rejected`] and `"collided"`, the candidates the
/// collision check refused (the best [`PlanOptions::explain`]) with their reasons.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RejectedJson {
    /// Counts by reason.
    #[serde(flatten)]
    pub counts: Rejected,
    /// The collided candidates, best first.
    pub collided: Vec<Collided>,
}

impl Grasp {
    /// This grasp as JSON.
    pub fn json(&self) -> GraspJson {
        let c = &self.scored.candidate;
        let p = |v: nalgebra::Point3<f64>| [v.x, v.y, v.z];
        let cl = &self.clearance;
        let t = cl.hand.translation.vector;
        let a = cl.approach;
        GraspJson {
            rank: self.rank,
            score: self.scored.score,
            terms: self.scored.terms,
            contacts_m: [p(c.contacts_m[0]), p(c.contacts_m[1])],
            width_m: c.width_m,
            tcp_m: [t.x, t.y, t.z],
            contact_offset_m: cl.raise_m,
            pad_overlap_m: cl.pad_overlap_m,
            opening_m: cl.opening_m,
            section: c.section,
            clearance_m: cl.clearance_m,
            quat_xyzw: quat_xyzw(&cl.hand.rotation),
            approach: [a.x, a.y, a.z],
        }
    }
}

impl Grasp {
    /// Why this grasp ranked where it did, in words (`girth grasp --explain RANK`): each term of
    /// the hold model with its weight and share of the logit, the predicted hold probability,
    /// eq. 1's `S` with [`ScoreOptions::weights`] for comparison, the contacts, the pre-shape, the
    /// pad overlap and the clearance.
    pub fn explain(&self, opts: &ScoreOptions) -> String {
        use std::fmt::Write as _;
        let mut o = String::new();
        let t = &self.scored.terms;
        let c = &self.clearance.candidate;
        let cl = &self.clearance;
        let w = &opts.hold_weights;
        let _ = writeln!(
            o,
            "grasp #{}: P(hold) = {:.3} (threshold {:.3}), section {}",
            self.rank,
            self.scored.score,
            opts.min_score,
            format!("{:?}", c.section).to_lowercase()
        );
        let _ = writeln!(o, "  term           value    weight   share of the logit");
        let _ = writeln!(o, "  bias                    {:+.3}   {:+.3}", w[0], w[0]);
        for (k, (name, f)) in super::score::HOLD_FEATURES
            .iter()
            .zip(t.features())
            .enumerate()
        {
            let _ = writeln!(
                o,
                "  {name:<13} {f:>6.3}   {:+.3}   {:+.3}",
                w[k + 1],
                w[k + 1] * f
            );
        }
        let [w1, w2, w3] = opts.weights;
        let _ = writeln!(
            o,
            "  eq. 1 S (paper, metres) = {:.3} ({w1} width + {w2} CoG + {w3} form closure)",
            w1 * t.width + w2 * t.cog + w3 * t.form_closure
        );
        let p = |v: &nalgebra::Point3<f64>| format!("[{:.4}, {:.4}, {:.4}]", v.x, v.y, v.z);
        let _ = writeln!(
            o,
            "  contacts {} and {} m, width {:.1} mm, widest chord under the pads {:.1} mm",
            p(&c.contacts_m[0]),
            p(&c.contacts_m[1]),
            c.width_m * 1e3,
            c.widest_m * 1e3
        );
        let _ = writeln!(
            o,
            "  pre-shape {:.1} mm; contact line {:.1} mm from the pad centre, {:.1} mm inside the pad",
            cl.opening_m * 1e3,
            cl.raise_m * 1e3,
            cl.pad_overlap_m * 1e3
        );
        let _ = writeln!(
            o,
            "  approach turned {:.0}°, rolled {:.0}°, turned about the approach {:.0}°, {:.0}° from the view; clearance {:.1} mm",
            cl.turned_deg,
            cl.roll_deg,
            cl.yaw_deg,
            cl.approach.angle(&c.view).to_degrees(),
            cl.clearance_m * 1e3
        );
        o
    }
}

impl Plan {
    /// The grasps and rejections as JSON.
    pub fn json(&self) -> PlanJson {
        PlanJson {
            grasps: self.grasps.iter().map(Grasp::json).collect(),
            rejected: RejectedJson {
                counts: self.rejected,
                collided: self.collisions.clone(),
            },
        }
    }
}

/// Plans grasps on a scene already built, after [`PlanOptions::validate`] (reuse a scene for
/// several objects' checks in one frame only when they share the target, whose pixels are cut
/// from the mesh). `input.container` is not used (the scene holds it); `input.target` gives the
/// surface candidates.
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
    let mut cands = candidates(profile, depth, camera);
    widen_under_pads(&mut cands, gripper.pad_size_m[0] / 2.0);
    if opts.score.ranker == Ranker::Girth
        && let Some(mask) = input.target
    {
        cands.extend(surface_candidates(
            mask,
            depth,
            camera,
            gripper.pad_size_m[0],
        ));
    }
    if opts.score.ranker == Ranker::Girth {
        cands.extend(box_candidates(
            profile,
            camera,
            gripper.pad_size_m,
            gripper.max_width_m,
        ));
    }
    // A ball is widest at its equator, which any finger reaching round it must pass: the surface
    // grasps' contacts lie above it (the outermost visible points), so their chord is not the
    // widest one under the pads; the sphere fit's diameter is.
    if profile.shape == ShapeModel::Sphere
        && let Some(d) = profile.diameters_m.iter().copied().reduce(f64::max)
    {
        for c in &mut cands {
            c.widest_m = c.widest_m.max(d);
        }
    }
    let mut scoring = score(&cands, profile, gripper, &opts.score);
    // The open fingers must clear the widest chord under the pads by at least the depth
    // camera's edge error on each side (MIN_OPENING_MARGIN_M): a grasp whose pre-shape would need
    // more than the maximum opening is too wide.
    let fits = |s: &Scored| {
        let c = &s.candidate;
        c.widest_m.max(c.width_m) + MIN_OPENING_MARGIN_M <= gripper.max_width_m + 1e-12
    };
    let before = scoring.ranked.len();
    scoring.ranked.retain(fits);
    scoring.rejected.too_wide += before - scoring.ranked.len();
    let t1 = Instant::now();
    // The pad gates (girth ranker): a collision-free grasp predicted to drop is refused like a
    // collision, and the walk goes on to the next candidate; `gated` says which refusals.
    let solid = (opts.score.ranker == Ranker::Girth && opts.score.pad_gates).then(|| {
        let solid = MeasuredSolid::from_profile(profile);
        let side = side_resting(profile, &solid, depth, camera, &scene.gravity);
        // The lift's way is asked only of a grasp no other gate refuses first (see `drop_of`),
        // once: most objects' candidates all collide, and it is the costliest of these tests.
        let lift: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
        let coms = if opts.score.hidden_com {
            possible_centres_of_mass(profile, depth, camera)
        } else {
            Vec::new()
        };
        (
            solid,
            lowest_occluder(profile, depth, camera),
            side,
            lift,
            coms,
        )
    });
    let drop_of = |found: &Option<Clearance>, s: &Scored| match (found, &solid) {
        (Some(cl), Some((solid, occluder, side, lift, coms))) => match predict_on(
            solid,
            profile,
            0.0,
            *occluder,
            gripper,
            &cl.hand,
            cl.opening_m,
            &opts.score,
        )
        .with_gravity(&cl.hand, &profile.centroid(), &scene.gravity)
        .with_side_pin(*side)
        .with_hidden_com(&cl.hand, coms)
        .drop_for(s.candidate.section, profile.shape)
        {
            // What `with_lift_pin` would add: pinned comes after the slope test and before the
            // centre of mass, so it changes only a grasp predicted to hold or `com_off`.
            d @ (Some(Drop::Slope) | Some(Drop::Pinned)) => d,
            d => {
                let blocked = *lift.get_or_init(|| match input.target {
                    Some(mask) if opts.score.lift_path => {
                        lift_path(
                            &revolution_samples(profile),
                            depth,
                            camera,
                            &scene.gravity,
                            mask,
                            input.container,
                            LIFT_M,
                        )
                        .blocked
                    }
                    _ => 0,
                });
                if blocked >= LIFT_PIN_MIN_POINTS {
                    Some(Drop::Pinned)
                } else {
                    d
                }
            }
        },
        _ => None,
    };
    // What the first (unturned) search found for each ranked candidate: the turned ball search
    // finds the same for a candidate that had a free pose (its unturned poses come first), and
    // sweeps only the turned poses of one that had none.
    let mut first: Vec<Option<(Option<Clearance>, Option<Drop>)>> =
        vec![None; scoring.ranked.len()];
    // The prune's points of the gripper, per opening, for every candidate of this object.
    let mut samples = Samples::default();
    let mut search = |turns: Turns| {
        let ball_centre = match turns {
            Turns::Ball(o) => Some(o),
            _ => None,
        };
        let mut gated: Vec<Option<Drop>> = Vec::new();
        let (kept, refused) = select(
            &scoring.ranked,
            opts.score.top_k,
            scoring.min_separation,
            |s: &Scored| {
                let i = scoring.ranked.iter().position(|r| std::ptr::eq(r, s));
                let seen = i.and_then(|i| first[i]);
                let (found, drop) = match (seen, turns) {
                    (Some((Some(cl), drop)), Turns::Ball(_)) => (Some(cl), drop),
                    (Some((None, _)), Turns::Ball(o)) => {
                        let found = check_turned_about_with(
                            scene,
                            gripper,
                            &s.candidate,
                            &opts.collide,
                            o,
                            &mut samples,
                        );
                        (found, drop_of(&found, s))
                    }
                    _ => {
                        let found = check_about_with(
                            scene,
                            gripper,
                            &s.candidate,
                            &opts.collide,
                            ball_centre,
                            &mut samples,
                        );
                        let drop = drop_of(&found, s);
                        if turns == Turns::None
                            && let Some(i) = i
                        {
                            first[i] = Some((found, drop));
                        }
                        (found, drop)
                    }
                };
                if found.is_none() || drop.is_some() {
                    gated.push(drop);
                }
                // The clearance only for a pose kept: the gates do not read it.
                found
                    .filter(|_| drop.is_none())
                    .map(|cl| measure_clearance(scene, gripper, cl, &opts.collide))
            },
        );
        (kept, refused, gated)
    };
    let (mut kept, mut refused, mut gated) = search(Turns::None);
    // A ball with no free grasp: its grasps may also turn about their approach through its
    // centre (the sphere fit's centre, the profile's centroid), the palm along a gap. Only
    // then: on the fit seeds, turned grasps preferred wherever they were free changed the top-1
    // of balls that had a grasp, and held fewer (README, Grasps that hold).
    if kept.is_empty() && profile.shape == ShapeModel::Sphere {
        (kept, refused, gated) = search(Turns::Ball(nalgebra::Point3::from(profile.centroid_m)));
    }
    // Still nothing free (girth ranker): the fallback families, each scored and gated like the
    // others and tried over its own turns only ([`check_about_approach_with`]), in order, until
    // one has a free grasp: the top-down grasps of a standing solid along its measured axis
    // ([`axial_candidates`], [`PlanOptions::axial_family`]), then (a target mask, asked for) the
    // surface grasps approached along the support's normal ([`gravity_candidates`]). Only then:
    // they cost their sweeps only where the view's families found nothing, and rank below them.
    let mut fallbacks: Vec<Vec<Candidate>> = Vec::new();
    if opts.score.ranker == Ranker::Girth {
        if opts.axial_family {
            let max_tilt = opts.collide.max_tilt_deg.to_radians() + 1e-9;
            fallbacks.push(
                axial_candidates(
                    profile,
                    camera,
                    gripper.pad_size_m,
                    gripper.max_width_m,
                    &scene.gravity,
                )
                .into_iter()
                .filter(|c| c.approach.angle(&c.view) <= max_tilt)
                .collect(),
            );
        }
        if opts.gravity_family
            && let Some(mask) = input.target
        {
            fallbacks.push(gravity_candidates(
                mask,
                depth,
                camera,
                gripper.pad_size_m,
                &scene.gravity,
            ));
        }
    }
    for extra in fallbacks {
        if !kept.is_empty() {
            break;
        }
        if extra.is_empty() {
            continue;
        }
        let mut more = score(&extra, profile, gripper, &opts.score);
        let before = more.ranked.len();
        more.ranked.retain(fits);
        let r = &mut scoring.rejected;
        r.too_wide += more.rejected.too_wide + before - more.ranked.len();
        r.friction += more.rejected.friction;
        r.too_narrow += more.rejected.too_narrow;
        let mut gated_more: Vec<Option<Drop>> = Vec::new();
        let (kept_more, refused_more) = select(
            &more.ranked,
            opts.score.top_k,
            scoring.min_separation,
            |s: &Scored| {
                let found = check_about_approach_with(
                    scene,
                    gripper,
                    &s.candidate,
                    &opts.collide,
                    &mut samples,
                );
                let drop = drop_of(&found, s);
                if found.is_none() || drop.is_some() {
                    gated_more.push(drop);
                }
                found
                    .filter(|_| drop.is_none())
                    .map(|cl| measure_clearance(scene, gripper, cl, &opts.collide))
            },
        );
        let base = scoring.ranked.len();
        kept = kept_more.into_iter().map(|(i, c)| (base + i, c)).collect();
        refused.extend(refused_more.into_iter().map(|i| base + i));
        gated.extend(gated_more);
        scoring.ranked.extend(more.ranked);
        cands.extend(extra);
    }
    let mut rejected = scoring.rejected;
    for d in &gated {
        match d {
            None => rejected.collision += 1,
            Some(Drop::Slope) => rejected.slope += 1,
            Some(Drop::Pinned) => rejected.pinned += 1,
            Some(Drop::ComOff) => rejected.com_off += 1,
        }
    }
    let refused: Vec<usize> = refused
        .into_iter()
        .zip(&gated)
        .filter(|(_, d)| d.is_none())
        .map(|(i, _)| i)
        .collect();
    let collided = refused
        .iter()
        .map(|&i| scoring.ranked[i].candidate.segment_index)
        .collect();
    let explained: Vec<&Scored> = refused
        .iter()
        .take(opts.explain)
        .map(|&i| &scoring.ranked[i])
        .collect();
    let collisions = explain_all(scene, gripper, &explained, &opts.collide);
    let pad_half = gripper.pad_size_m[1].max(1e-9) / 2.0;
    let mut grasps: Vec<Grasp> = kept
        .into_iter()
        .map(|(i, clearance)| {
            // The grasp as held (rolled, raised): its contacts, width and normals, and the
            // terms only the placed hand knows.
            let mut scored = scoring.ranked[i].clone();
            scored.candidate = clearance.candidate;
            if opts.score.ranker == Ranker::Girth {
                let t = &mut scored.terms;
                t.pad_overlap = (clearance.pad_overlap_m / pad_half).clamp(0.0, 1.0);
                t.clearance = (clearance.clearance_m / 0.01).clamp(0.0, 1.0);
                t.tilt = clearance.approach.angle(&clearance.candidate.view)
                    / std::f64::consts::FRAC_PI_2;
                scored.score = hold_probability(t, &opts.score.hold_weights);
            }
            Grasp {
                rank: 0,
                scored,
                clearance,
            }
        })
        .collect();
    if opts.score.ranker == Ranker::Girth {
        grasps.sort_by(|a, b| b.scored.score.total_cmp(&a.scored.score));
        let before = grasps.len();
        grasps.retain(|g| g.scored.score >= opts.score.min_score);
        rejected.low_score = before - grasps.len();
    }
    for (r, g) in grasps.iter_mut().enumerate() {
        g.rank = r + 1;
    }
    let plan = Plan {
        candidates: cands,
        ranked: scoring.ranked,
        grasps,
        rejected,
        collided,
        collisions,
        gravity_cam: scene.gravity,
    };
    let timings = PlanTimings {
        grasp: (t1 - t0).as_secs_f64() * 1e3,
        collide: t1.elapsed().as_secs_f64() * 1e3,
    };
    (plan, timings)
}

/// Which turns about the approach the search adds to the poses of [`approach_poses`]
/// ([`crate::grasp::approach::approach_poses`]).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Turns {
    /// None: the first search.
    None,
    /// A ball's: every grasp turned about its approach through the ball's centre.
    Ball(nalgebra::Point3<f64>),
}

/// [`explain_collision`] of each of `refused`, in order: shared with a second thread when there
/// is a second core ([`crate::collide::second_core`]). Each answer is its
/// candidate's alone (the tiles the two threads build are the mesh's, once each), so the same
/// either way.
fn explain_all(
    scene: &Scene,
    gripper: &Gripper,
    refused: &[&Scored],
    opts: &CollideOptions,
) -> Vec<Collided> {
    let one = |s: &&Scored| explain_collision(scene, gripper, s, opts);
    if !crate::collide::second_core(refused.len(), 2) {
        return refused.iter().map(one).collect();
    }
    // Each thread takes the next candidate not yet taken (their costs differ tenfold: those
    // whose sweeps reach tiles not built yet build them), and each answer goes to its place.
    let next = std::sync::atomic::AtomicUsize::new(0);
    let take = || {
        let mut got = Vec::new();
        loop {
            let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let Some(s) = refused.get(k) else {
                return got;
            };
            got.push((k, one(s)));
        }
    };
    let mut out: Vec<Option<Collided>> = vec![None; refused.len()];
    std::thread::scope(|t| {
        let other = t.spawn(take);
        let mine = take();
        let theirs = other.join().expect("the explanations' second thread");
        for (k, c) in mine.into_iter().chain(theirs) {
            out[k] = Some(c);
        }
    });
    out.into_iter().flatten().collect()
}

/// What the preferred pose of a rejected candidate hits.
fn explain_collision(
    scene: &Scene,
    gripper: &Gripper,
    s: &Scored,
    opts: &CollideOptions,
) -> Collided {
    let c = &s.candidate;
    let opening = (c.widest_m.max(c.width_m) + opts.clearance_m).min(gripper.max_width_m);
    let hand = c.hand_pose(&c.approach);
    let n_palm = gripper.palm.len();
    let n_finger = gripper.fingers[0].shapes.len();
    // The reasons name the shape, the obstacle and the fraction: the contacts alone, not
    // `Scene::explain`'s contact points.
    let reasons = scene
        .first_contacts(gripper, &hand, opening, opts.approach_m)
        .iter()
        .map(|h| {
            let part = if h.shape_index < n_palm {
                "the palm".to_string()
            } else if h.shape_index < n_palm + 2 * n_finger {
                format!("finger {}", (h.shape_index - n_palm) / n_finger.max(1))
            } else {
                "a linkage part".to_string()
            };
            let what = match h.obstacle {
                Obstacle::Target => "the target".to_string(),
                Obstacle::Hidden => "the target's hidden side".to_string(),
                Obstacle::Mesh => "the scene (depth mesh)".to_string(),
                Obstacle::Box(i) => format!("container box {i}"),
            };
            format!(
                "{part} hits {what} at {:.0} % of the approach",
                f64::from(h.time_of_impact) * 100.0
            )
        })
        .collect();
    let m = c.centre_m;
    Collided {
        score: s.score,
        width_m: c.width_m,
        tcp_m: [m.x, m.y, m.z],
        approach: [c.approach.x, c.approach.y, c.approach.z],
        section: c.section,
        reasons,
    }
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
        if let Some(w) = s.hold_weights.iter().find(|w| !w.is_finite()) {
            return bad("hold_weights", *w, "must be finite");
        }
        if !(s.density_kg_m3.is_finite() && s.density_kg_m3 > 0.0) {
            return bad("density_kg_m3", s.density_kg_m3, "must be finite and > 0");
        }
        if !(s.min_score.is_finite() && (0.0..=1.0).contains(&s.min_score)) {
            return bad("min_score", s.min_score, "must be within [0, 1]");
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
        if !(c.pad_margin.is_finite() && (0.0..=0.5).contains(&c.pad_margin)) {
            return bad(
                "pad_margin",
                c.pad_margin,
                "must be a fraction of the pad height within [0, 0.5]",
            );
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
    let scene = input.scene(&opts.scene, &opts.collide)?;
    let build_ms = t0.elapsed().as_secs_f64() * 1e3;
    let (p, mut timings) = plan_checked(input, &scene, opts);
    timings.collide += build_ms;
    Ok((p, timings))
}
