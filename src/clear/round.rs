//! One round: a bin generated, then grasped out one object at a time (see the [module
//! docs](super)).

use std::sync::Arc;
use std::time::Instant;

use image::{Rgb, RgbImage};
use nalgebra::{Isometry3, Point3};
use parry3d::shape::SharedShape;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;

use super::{
    Attempt, AttemptHold, ClearError, ClearOptions, ClearSegmenter, MAX_CONSECUTIVE_FAILURES,
    RoundResult, Stop,
};
use crate::camera::Camera;
use crate::container::container_from_truth;
use crate::draw;
use crate::eval::EvalRanker;
use crate::eval::exhaustive::{Bin, Candidate, candidates};
use crate::grasp::overlay::{BOX_EDGES, gripper_boxes, pad_rectangles};
use crate::grasp::plan::{Grasp, PlanOptions};
use crate::grasp::score::{Ranker, ScoreOptions};
use crate::gripper::Gripper;
use crate::io::Mask;
use crate::io::clubs::instance_mask;
use crate::io::truth::Truth;
use crate::math::point_to_glam;
use crate::measure::MeasureOptions;
use crate::pipeline::{
    FrameInput, GraspOptions, GraspReport, Target, VerifyOptions, grasp, verify_plan,
};
use crate::scene::SceneSpec;
use crate::scene::generate::{
    SceneError, object_label, random_camera_pose, registered_camera, render_frame, scene_geometry,
    scene_seed, setup_scene, write_frame,
};
use crate::scene::objects::ObjectModel;
use crate::scene::render::RayGrid;
use crate::scene::settle::resettle;
use crate::segment::rgbd::RgbdOptions;
use crate::segment::{RegionSegmenter, RgbdFrame, RgbdSegmenter};
use crate::sim::{Environment, GraspPose, HoldParams, HoldResult, Object, Snapshot, replay};

/// Candidates kept per object for `random` and `highest`, which choose among all of them.
const ALL: usize = 10_000;

/// The generator's spec of a round's bin.
pub(super) fn scene_spec(opts: &ClearOptions) -> SceneSpec {
    SceneSpec {
        objects_min: opts.objects.0,
        objects_max: opts.objects.1,
        frames: 1,
        raw_depth: false,
        ..SceneSpec::default()
    }
}

/// The registered camera and its rays (computed once per run).
pub(super) struct View {
    camera: Camera,
    rays: RayGrid,
}

impl View {
    pub fn new(spec: &SceneSpec) -> Result<Self, SceneError> {
        let camera = registered_camera(spec.sensor)?;
        let rays = RayGrid::new(&camera)?;
        Ok(Self { camera, rays })
    }
}

/// What every round shares.
pub(super) struct Ctx<'a> {
    pub gripper: &'a Gripper,
    pub opts: &'a ClearOptions,
    pub hold: &'a HoldParams,
    pub spec: &'a SceneSpec,
    pub view: &'a View,
}

/// One object's planned grasps, best first for its ranker.
struct Planned {
    /// Index into the kept objects of the frame.
    k: usize,
    grasps: Vec<Grasp>,
    /// With `--verify`: the planner's report (its model of the object) to verify on.
    report: Option<GraspReport>,
}

/// The grasp chosen in the bin.
struct Choice {
    k: usize,
    grasp: Grasp,
    score: Option<f64>,
    /// With `--verify`: it held in the planner's own simulation (`false`: no simulated grasp
    /// held within the budget, the unverified best taken).
    verified: Option<bool>,
}

/// The attempt a ranker made: the object, the pose, the hold test, and what the frame showed.
struct Picked {
    /// Index into the kept objects of the frame.
    k: usize,
    /// The hand pose and pre-shape tried.
    pose: GraspPose,
    /// The contact line drawn on the frame, pixels.
    line_px: Option<([f64; 2], [f64; 2])>,
    width_m: f64,
    score: Option<f64>,
    verified: Option<bool>,
    held: HoldResult,
    /// The trial's snapshots (the last one: where it left every body).
    snaps: Vec<Snapshot>,
    segmented: usize,
    with_grasp: usize,
    /// `exhaustive`: hold trials simulated.
    trials: Option<usize>,
    /// The frame the attempt was made on.
    rgb: RgbImage,
}

/// The environment of kept object `k`: every other body (dynamic), the box, gravity.
type EnvWithout<'e> = dyn Fn(usize, &[Object]) -> Result<Environment, ClearError> + 'e;

/// Whether hand pose `h` is one of `refused` again: its TCP within 15 mm of one's, its approach
/// and closing axis within 25° of that one's (the closing axis either way round), as
/// `girth eval --ranker exhaustive` tells two poses apart.
fn near_refused(h: &Isometry3<f64>, refused: &[Isometry3<f64>]) -> bool {
    let cos25 = 25f64.to_radians().cos();
    let axes = |p: &Isometry3<f64>| {
        (
            p.rotation * nalgebra::Vector3::z(),
            p.rotation * nalgebra::Vector3::y(),
        )
    };
    let (z, y) = axes(h);
    refused.iter().any(|q| {
        let (qz, qy) = axes(q);
        (q.translation.vector - h.translation.vector).norm() < 0.015
            && qz.dot(&z) > cos25
            && qy.dot(&y).abs() > cos25
    })
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// A generated object as the hold test's rigid body: its convex physics parts (the hulls the
/// generator settled it with, as `Object::from_truth` reads them back from `_parts.obj`), its
/// mass and centre of mass, at `pose_cam`.
fn sim_object(o: &ObjectModel, pose_cam: Isometry3<f64>, name: &str) -> Result<Object, String> {
    let parts: Vec<(Isometry3<f64>, SharedShape)> = o
        .hull_parts
        .iter()
        .filter_map(|p| {
            SharedShape::convex_hull(&p.iter().map(point_to_glam).collect::<Vec<_>>())
                .map(|s| (Isometry3::identity(), s))
        })
        .collect();
    Object::new(parts, pose_cam, o.mass_kg, o.com_local, name).map_err(|e| e.to_string())
}

/// The kept object (index) a segmented mask lies on: the one whose rendered instance holds
/// most of its pixels, if that is at least half of them (`None`: mostly the box, the table or
/// several objects, nothing a hold test can lift).
fn on_object(
    mask: &Mask,
    instances: &image::ImageBuffer<image::Luma<u16>, Vec<u16>>,
) -> Option<usize> {
    let mut count: std::collections::BTreeMap<u16, usize> = std::collections::BTreeMap::new();
    let mut total = 0;
    for (m, id) in mask.pixels().zip(instances.pixels()) {
        if m.0[0] > 0 {
            total += 1;
            *count.entry(id.0[0]).or_default() += 1;
        }
    }
    let (&id, &n) = count
        .iter()
        .filter(|(id, _)| **id > 0)
        .max_by_key(|(id, n)| (**n, std::cmp::Reverse(**id)))?;
    (2 * n >= total).then(|| usize::from(id - 1))
}

impl Ctx<'_> {
    /// Round `r` (0-based) of the run.
    pub fn round(&self, r: usize) -> Result<RoundResult, ClearError> {
        let seed = scene_seed(self.opts.seed, r);
        let scene_err = |source: SceneError| ClearError::Scene {
            round: r + 1,
            seed,
            source,
        };
        // As `scene::generate` draws a scene: the object count, the objects and their layout,
        // then the camera.
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let n = rng.random_range(self.spec.objects_min..=self.spec.objects_max);
        let mut setup = setup_scene(self.spec, n, &mut rng).map_err(scene_err)?;
        let world_from_camera = random_camera_pose(&mut rng, &self.spec.box_spec);
        // Labels as in the first frame, kept when the objects after a removal are renumbered.
        let mut label_of = vec![String::new(); setup.objects.len()];
        for (k, &i) in setup.settled.kept.iter().enumerate() {
            label_of[i] = object_label(setup.objects[i].kind, k);
        }
        let placed = setup.settled.kept.len();
        let base_ts = 1_500_000_000 + seed % 90_000_000;
        let mut attempts = Vec::new();
        let mut failures = 0;
        // Hand poses whose attempt the pre-check refused (the open hand touched something at
        // the grasp or pre-grasp pose, or on the approach) since the bin last moved: nothing
        // moved, so the same frame would give the same plan and the same refusal. An executor
        // that felt the touch does not try that pose again; the next plan leaves out grasps
        // near it ([`near_refused`]).
        let mut refused: Vec<Isometry3<f64>> = Vec::new();
        let stop = loop {
            if setup.settled.kept.is_empty() {
                break Stop::Empty;
            }
            if failures >= MAX_CONSECUTIVE_FAILURES {
                break Stop::Failures;
            }
            let a = attempts.len();
            let t0 = Instant::now();
            let ts = format!("{:010}", base_ts + 7 * a as u64);
            let fo = render_frame(
                &setup,
                self.spec,
                &self.view.camera,
                &self.view.rays,
                None,
                &world_from_camera,
                &ts,
                seed ^ (a as u64 + 1),
            );
            if let Some(dir) = &self.opts.frames_dir {
                write_bin_frame(dir, (r, a), self.spec, &setup, &fo)?;
            }
            let truth = fo.truth;
            let in_bin = setup.settled.kept.len();
            let cam_from_world = world_from_camera.inverse();
            let body = |k: usize| {
                let j = setup.settled.kept[k];
                sim_object(
                    &setup.objects[j],
                    cam_from_world * setup.settled.poses_world[k],
                    &label_of[j],
                )
            };
            let sim_err = |why: String| ClearError::Sim {
                round: r + 1,
                seed,
                attempt: a + 1,
                why,
            };
            let container = container_from_truth(&truth);
            let gravity = Environment::gravity_from_truth(&truth);
            // Every other object a dynamic body where it lies, the box, gravity.
            let env_without = |k: usize, bodies: &[Object]| -> Result<Environment, ClearError> {
                let mut env = Environment::new(gravity).map_err(|e| sim_err(e.to_string()))?;
                env.container = container.clone();
                env.others = (0..in_bin)
                    .filter(|&j| j != k)
                    .map(|j| bodies[j].clone())
                    .collect();
                Ok(env)
            };
            let bodies = (0..in_bin)
                .map(body)
                .collect::<Result<Vec<_>, _>>()
                .map_err(sim_err)?;
            let picked = if self.opts.ranker == EvalRanker::Exhaustive {
                self.exhaustive_pick(
                    fo.rgb,
                    &fo.instances,
                    &truth,
                    &bodies,
                    &container,
                    gravity,
                    &env_without,
                    &sim_err,
                )?
            } else {
                self.planner_pick(
                    fo.rgb,
                    fo.registered_depth,
                    &fo.instances,
                    &truth,
                    container.clone(),
                    seed,
                    (r, a),
                    &bodies,
                    &env_without,
                    &refused,
                )?
            };
            let Some(picked) = picked else {
                break Stop::NoGrasp;
            };
            let i = setup.settled.kept[picked.k];
            let label = label_of[i].clone();
            let held = &picked.held;
            let snaps = &picked.snaps;
            let others: Vec<usize> = (0..in_bin).filter(|&k| k != picked.k).collect();
            if let Some(dir) = &self.opts.frames_dir {
                let img = draw_attempt(&picked, &label, &self.view.camera, self.gripper, (r, a));
                let sub = dir.join(format!("round_{}", r + 1));
                let path = sub.join(format!("attempt_{}.png", a + 1));
                std::fs::create_dir_all(&sub)
                    .map_err(|e| e.to_string())
                    .and_then(|()| img.save(&path).map_err(|e| e.to_string()))
                    .map_err(|why| ClearError::Write {
                        path: path.clone(),
                        why,
                    })?;
            }
            // The bodies where the trial left them (the grasped one gone when held), then the
            // generator's settle; what leaves the box is lost.
            let moved = snaps.last().map(|s| {
                let mut present: Vec<(usize, Isometry3<f64>)> = others
                    .iter()
                    .zip(&s.others_cam)
                    .map(|(&k, p)| (setup.settled.kept[k], world_from_camera * p))
                    .collect();
                if !held.success {
                    present.push((i, world_from_camera * s.object_cam));
                }
                present
            });
            let present = moved.unwrap_or_else(|| {
                setup
                    .settled
                    .kept
                    .iter()
                    .copied()
                    .zip(setup.settled.poses_world.iter().copied())
                    .filter(|&(j, _)| !(held.success && j == i))
                    .collect()
            });
            let before = present.len();
            if held.success || snaps.last().is_some() {
                let mut present = present;
                present.sort_by_key(|p| p.0);
                setup.settled = resettle(
                    &setup.objects,
                    &present,
                    &self.spec.box_spec,
                    &self.spec.settle,
                );
                setup.geometry = scene_geometry(&setup.objects, &setup.settled, &setup.box_spec)
                    .map_err(|e| scene_err(e.into()))?;
            }
            let lost = before - setup.settled.kept.len();
            failures = if held.success { 0 } else { failures + 1 };
            if !held.success && snaps.is_empty() {
                refused.push(picked.pose.hand_cam);
            } else {
                refused.clear();
            }
            attempts.push(Attempt {
                label,
                kind: setup.objects[i].kind.name().to_string(),
                score: picked.score,
                verified: picked.verified,
                hold: AttemptHold::from(held),
                in_bin,
                segmented: picked.segmented,
                with_grasp: picked.with_grasp,
                lost,
                trials: picked.trials,
                ms: ms(t0),
            });
            // A failed `exhaustive` attempt ran every what-if trial on a bin it left as it was:
            // a second would repeat it.
            if self.opts.ranker == EvalRanker::Exhaustive && !held.success {
                break Stop::Failures;
            }
        };
        Ok(RoundResult {
            seed,
            objects: placed,
            attempts,
            stop,
        })
    }

    /// A planner's attempt: segment, plan every object, take the ranker's grasp in the bin,
    /// and run its hold test (`None`: no object has a grasp).
    #[allow(clippy::too_many_arguments)]
    fn planner_pick(
        &self,
        rgb: RgbImage,
        depth: crate::io::DepthMap,
        instances: &image::ImageBuffer<image::Luma<u16>, Vec<u16>>,
        truth: &Truth,
        container: Vec<crate::container::ContainerBox>,
        seed: u64,
        (r, a): (usize, usize),
        bodies: &[Object],
        env_without: &EnvWithout<'_>,
        refused: &[Isometry3<f64>],
    ) -> Result<Option<Picked>, ClearError> {
        let sim_err = |why: String| ClearError::Sim {
            round: r + 1,
            seed,
            attempt: a + 1,
            why,
        };
        // Segment every visible object, each mask with the kept object it lies on.
        let masks: Vec<(usize, Mask)> = match self.opts.segmenter {
            ClearSegmenter::Labels => (0..bodies.len())
                .map(|k| (k, instance_mask(instances, (k + 1) as u16)))
                .filter(|(_, m)| m.pixels().any(|p| p.0[0] > 0))
                .collect(),
            ClearSegmenter::Rgbd => {
                let view = RgbdFrame {
                    rgb: Some(&rgb),
                    depth: &depth,
                    camera: &self.view.camera,
                };
                let bin = RgbdSegmenter::new(RgbdOptions::default())
                    .segment_all(&view)
                    .map_err(|e| sim_err(format!("segmenting the bin: {e}")))?;
                bin.objects
                    .iter()
                    .filter_map(|o| {
                        let m = bin.mask(o.id);
                        on_object(&m, instances).map(|k| (k, m))
                    })
                    .collect()
            }
        };
        let input = FrameInput {
            rgb: Some(rgb),
            depth,
            camera: self.view.camera,
            labels: Vec::new(),
            container,
        };
        let planned: Vec<Planned> = masks
            .par_iter()
            .filter_map(|(k, m)| self.plan(&input, m, *k, refused))
            .collect();
        let Some(choice) = self.choose(&planned, truth, seed, a, &input) else {
            return Ok(None);
        };
        let env = env_without(choice.k, bodies)?;
        let pose = GraspPose::from_planned(&choice.grasp);
        let (held, snaps, _) = replay(&pose, self.gripper, &bodies[choice.k], &env, self.hold, 1e9)
            .map_err(|e| sim_err(e.to_string()))?;
        let c = &choice.grasp.scored.candidate;
        Ok(Some(Picked {
            k: choice.k,
            pose,
            line_px: Some((c.contacts_px[0], c.contacts_px[1])),
            width_m: c.width_m,
            score: choice.score,
            verified: choice.verified,
            held,
            snaps,
            segmented: masks.len(),
            with_grasp: planned.len(),
            trials: None,
            rgb: input.rgb.expect("rendered"),
        }))
    }

    /// `exhaustive`'s attempt (see the [module docs](super)): every object's collision-free
    /// poses of the search on the true bodies, the objects by their highest pose, what-if hold
    /// trials until one holds (`None`: no object has a collision-free pose).
    #[allow(clippy::too_many_arguments)]
    fn exhaustive_pick(
        &self,
        rgb: RgbImage,
        instances: &image::ImageBuffer<image::Luma<u16>, Vec<u16>>,
        truth: &Truth,
        bodies: &[Object],
        container: &[crate::container::ContainerBox],
        gravity: nalgebra::Vector3<f64>,
        env_without: &EnvWithout<'_>,
        sim_err: &dyn Fn(String) -> ClearError,
    ) -> Result<Option<Picked>, ClearError> {
        let bin = Bin {
            gravity,
            container,
            objects: bodies,
        };
        let mut seen = vec![false; bodies.len()];
        for id in instances.pixels() {
            if let Some(s) = usize::from(id.0[0])
                .checked_sub(1)
                .and_then(|k| seen.get_mut(k))
            {
                *s = true;
            }
        }
        // Heights in the box's frame: its inner floor at z = 0, z up.
        let box_from_camera =
            truth.box_.pose_world.to_iso().inverse() * truth.world_from_camera.to_iso();
        let height =
            |c: &Candidate| (box_from_camera * Point3::from(c.pose.hand_cam.translation.vector)).z;
        let mut listed: Vec<(usize, Vec<Candidate>, f64)> = (0..bodies.len())
            .into_par_iter()
            .map(|k| {
                let c = candidates(
                    &truth.objects[k],
                    k,
                    bin,
                    self.gripper,
                    self.opts.budget,
                    self.hold.pregrasp_m,
                );
                let top = c.iter().map(height).fold(f64::NEG_INFINITY, f64::max);
                (k, c, top)
            })
            .filter(|(_, c, _)| !c.is_empty())
            .collect();
        if listed.is_empty() {
            return Ok(None);
        }
        // Highest first; ties by index.
        listed.sort_by(|a, b| b.2.total_cmp(&a.2).then(a.0.cmp(&b.0)));
        let with_grasp = listed.len();
        let mut trials = 0;
        let mut first_fail: Option<Picked> = None;
        for (k, cands, top) in &listed {
            let env = env_without(*k, bodies)?;
            for c in cands {
                let (held, snaps, _) =
                    replay(&c.pose, self.gripper, &bodies[*k], &env, self.hold, 1e9)
                        .map_err(|e| sim_err(e.to_string()))?;
                trials += 1;
                let success = held.success;
                let line = self.line_px(c);
                let picked = Picked {
                    k: *k,
                    pose: c.pose,
                    line_px: line,
                    width_m: c.width_m,
                    score: Some(*top),
                    verified: None,
                    held,
                    snaps,
                    segmented: seen.iter().filter(|s| **s).count(),
                    with_grasp,
                    trials: None,
                    rgb: RgbImage::new(0, 0),
                };
                if success {
                    return Ok(Some(Picked {
                        trials: Some(trials),
                        rgb,
                        ..picked
                    }));
                }
                if first_fail.is_none() {
                    first_fail = Some(picked);
                }
            }
        }
        // None held: the first object's first trial stands for the attempt; the bin unchanged.
        Ok(first_fail.map(|p| Picked {
            trials: Some(trials),
            snaps: Vec::new(),
            rgb,
            ..p
        }))
    }

    /// A candidate's contact line in the frame: its chord's ends, projected.
    fn line_px(&self, c: &Candidate) -> Option<([f64; 2], [f64; 2])> {
        let h = &c.pose.hand_cam;
        let y = h.rotation * nalgebra::Vector3::y() * (c.width_m / 2.0);
        let o = Point3::from(h.translation.vector);
        let (p, q) = (
            self.view.camera.project(&(o - y))?,
            self.view.camera.project(&(o + y))?,
        );
        Some(([p.x, p.y], [q.x, q.y]))
    }

    /// The object's gated, collision-free grasps, best first for the ranker, but those near a
    /// `refused` pose (`None`: none).
    fn plan(
        &self,
        input: &FrameInput,
        mask: &Mask,
        k: usize,
        refused: &[Isometry3<f64>],
    ) -> Option<Planned> {
        let verify =
            self.opts.verify && matches!(self.opts.ranker, EvalRanker::Girth | EvalRanker::Paper);
        let one = if verify {
            self.opts.verify_budget.max(1)
        } else {
            1
        };
        // With refused poses every grasp is ranked, so that the best one not near them is kept.
        let keep = if refused.is_empty() { one } else { ALL };
        let (ranker, top_k) = match self.opts.ranker {
            EvalRanker::Paper => (Ranker::Paper, keep),
            EvalRanker::Girth => (Ranker::Girth, keep),
            _ => (Ranker::Girth, ALL),
        };
        let gopts = GraspOptions {
            measure: MeasureOptions::default(),
            plan: PlanOptions {
                score: ScoreOptions {
                    ranker,
                    top_k,
                    pad_gates: self.opts.pad_gates,
                    ..ScoreOptions::default()
                },
                // The collided candidates' explanations are never read here.
                explain: 0,
                ..PlanOptions::default()
            },
            segmenter: Arc::new(RegionSegmenter::default()),
        };
        let mut rep = grasp(input, &Target::Mask(mask.clone()), self.gripper, &gopts).ok()?;
        if !refused.is_empty() {
            rep.plan
                .grasps
                .retain(|g| !near_refused(&g.clearance.hand, refused));
            if matches!(self.opts.ranker, EvalRanker::Girth | EvalRanker::Paper) {
                rep.plan.grasps.truncate(one);
            }
        }
        if rep.plan.grasps.is_empty() {
            return None;
        }
        let grasps = rep.plan.grasps.clone();
        Some(Planned {
            k,
            grasps,
            report: verify.then_some(rep),
        })
    }

    /// With `--verify`: the objects in the order of their best score, each object's grasps
    /// simulated in order on girth's own model of the scene (`pipeline::verify_plan`, never the
    /// truth), `verify_budget` trials in all for the bin; the first grasp that held.
    fn verified_choice(&self, planned: &[Planned], input: &FrameInput) -> Option<Choice> {
        let mut order: Vec<&Planned> = planned.iter().collect();
        order.sort_by(|a, b| {
            b.grasps[0]
                .scored
                .score
                .total_cmp(&a.grasps[0].scored.score)
                .then(a.k.cmp(&b.k))
        });
        let mut left = self.opts.verify_budget;
        for p in order {
            let Some(rep) = &p.report else { continue };
            if left == 0 {
                break;
            }
            let mut rep = rep.clone();
            rep.plan.grasps = p.grasps.clone();
            let vopts = VerifyOptions {
                hold: self.opts.hold.clone(),
                budget: left,
                ..VerifyOptions::default()
            };
            let Ok(v) = verify_plan(input, &mut rep, self.gripper, &vopts) else {
                continue;
            };
            left = left.saturating_sub(v.simulated);
            if v.verdicts
                .first()
                .is_some_and(|h| h.as_ref().is_some_and(|h| h.success))
            {
                let g = rep.plan.grasps.swap_remove(0);
                let score = Some(g.scored.score);
                return Some(Choice {
                    k: p.k,
                    grasp: g,
                    score,
                    verified: Some(true),
                });
            }
        }
        None
    }

    /// The grasp the ranker takes in the bin (see the [module docs](super)).
    fn choose(
        &self,
        planned: &[Planned],
        truth: &Truth,
        seed: u64,
        a: usize,
        input: &FrameInput,
    ) -> Option<Choice> {
        let all = planned
            .iter()
            .flat_map(|p| p.grasps.iter().map(move |g| (p.k, g)));
        match self.opts.ranker {
            EvalRanker::Random => {
                let pool: Vec<(usize, &Grasp)> = all.collect();
                if pool.is_empty() {
                    return None;
                }
                let mut rng = Pcg64Mcg::seed_from_u64(scene_seed(seed, a + 1));
                let (k, g) = pool[rng.random_range(0..pool.len())];
                Some(Choice {
                    k,
                    grasp: g.clone(),
                    score: None,
                    verified: None,
                })
            }
            EvalRanker::Highest => {
                // Heights in the box's frame: its inner floor at z = 0, z up.
                let box_from_camera =
                    truth.box_.pose_world.to_iso().inverse() * truth.world_from_camera.to_iso();
                let height = |g: &Grasp| {
                    let c = &g.scored.candidate.contacts_m;
                    (box_from_camera * Point3::from((c[0].coords + c[1].coords) / 2.0)).z
                };
                let mut best: Option<Choice> = None;
                for (k, g) in all {
                    let h = height(g);
                    if best
                        .as_ref()
                        .is_none_or(|b| h > b.score.unwrap_or(f64::MIN))
                    {
                        best = Some(Choice {
                            k,
                            grasp: g.clone(),
                            score: Some(h),
                            verified: None,
                        });
                    }
                }
                best
            }
            _ => {
                let mut best: Option<Choice> = None;
                for p in planned {
                    let g = &p.grasps[0];
                    let s = g.scored.score;
                    if best
                        .as_ref()
                        .is_none_or(|b| s > b.score.unwrap_or(f64::MIN))
                    {
                        best = Some(Choice {
                            k: p.k,
                            grasp: g.clone(),
                            score: Some(s),
                            verified: None,
                        });
                    }
                }
                if self.opts.verify {
                    if let Some(c) = self.verified_choice(planned, input) {
                        return Some(c);
                    }
                    if let Some(b) = &mut best {
                        b.verified = Some(false);
                    }
                }
                best
            }
        }
    }
}

/// Writes the frame of attempt `a` of round `r` in the generated data set's layout, as `girth
/// scene generate` writes a scene (its meshes under this frame's labels, the RGB, depth, labels,
/// instances and truth), to `<dir>/bins/round_<r>/frame_<a>/<sensor>/`: the bin as the attempt
/// saw it, for `girth eval` and the studies to read.
fn write_bin_frame(
    dir: &std::path::Path,
    (r, a): (usize, usize),
    spec: &SceneSpec,
    setup: &crate::scene::generate::SceneSetup,
    fo: &crate::scene::generate::FrameOutput,
) -> Result<(), ClearError> {
    let sensor_dir = dir
        .join("bins")
        .join(format!("round_{}", r + 1))
        .join(format!("frame_{}", a + 1))
        .join(spec.sensor.name());
    let why = |e: crate::scene::SceneError| ClearError::Write {
        path: sensor_dir.clone(),
        why: e.to_string(),
    };
    crate::scene::generate::write_layout(&sensor_dir, setup, "girth clear").map_err(why)?;
    write_frame(&sensor_dir, spec, fo).map_err(why)
}

/// The frame with the attempted grasp drawn: the gripper's boxes at the grasp pose, its pads,
/// the contact line, and what happened.
fn draw_attempt(
    picked: &Picked,
    label: &str,
    camera: &Camera,
    gripper: &Gripper,
    (r, a): (usize, usize),
) -> RgbImage {
    let mut img = picked.rgb.clone();
    let held = &picked.held;
    let colour = if held.success {
        Rgb([40, 220, 60])
    } else {
        Rgb([235, 50, 40])
    };
    let thick = (f64::from(img.height()) / 360.0).max(1.0);
    let project = |p: &Point3<f64>| camera.project(p).map(|q| [q.x, q.y]);
    let (hand, opening) = (&picked.pose.hand_cam, picked.pose.opening_m);
    for corners in gripper_boxes(gripper, hand, opening) {
        let px: Vec<Option<[f64; 2]>> = corners.iter().map(project).collect();
        for e in BOX_EDGES {
            if let (Some(p), Some(q)) = (px[e[0] as usize], px[e[1] as usize]) {
                draw::thick_line(&mut img, p, q, 1.0, colour);
            }
        }
    }
    for pad in pad_rectangles(gripper, hand, opening) {
        if let Some(px) = pad.iter().map(project).collect::<Option<Vec<_>>>() {
            draw::polygon(&mut img, &px, thick * 1.5, colour);
        }
    }
    if let Some((p, q)) = picked.line_px {
        draw::thick_line(&mut img, p, q, thick * 2.0, colour);
    }
    let score = picked.score.map_or("–".into(), |s| format!("{s:.3}"));
    draw::legend(
        &mut img,
        &[
            (
                Some(colour),
                format!("round {} attempt {}: {label}", r + 1, a + 1),
            ),
            (
                None,
                format!("score {score}, width {:.1} mm", picked.width_m * 1e3),
            ),
            (None, format!("hold: {}", held.stage.name())),
        ],
    );
    img
}

#[cfg(test)]
mod tests {
    use super::near_refused;
    use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

    #[test]
    fn a_refused_pose_is_the_same_within_15_mm_and_25_degrees_either_way_round() {
        let q = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1);
        let h = Isometry3::from_parts(Translation3::new(0.1, -0.05, 0.7), q);
        let refused = [h];
        let moved = |d: Vector3<f64>| {
            Isometry3::from_parts(Translation3::from(h.translation.vector + d), q)
        };
        let turned = |axis: Vector3<f64>, deg: f64| {
            let r = UnitQuaternion::from_axis_angle(
                &nalgebra::Unit::new_normalize(axis),
                deg.to_radians(),
            );
            Isometry3::from_parts(h.translation, q * r)
        };
        assert!(near_refused(&h, &refused));
        assert!(near_refused(
            &moved(Vector3::new(0.0, 0.014, 0.0)),
            &refused
        ));
        assert!(!near_refused(
            &moved(Vector3::new(0.0, 0.016, 0.0)),
            &refused
        ));
        // About the approach (z): the closing axis turns; 180° is the same pad pair swapped.
        assert!(near_refused(&turned(Vector3::z(), 20.0), &refused));
        assert!(!near_refused(&turned(Vector3::z(), 30.0), &refused));
        assert!(near_refused(&turned(Vector3::z(), 180.0), &refused));
        // About the closing axis (y): the approach tilts.
        assert!(near_refused(&turned(Vector3::y(), 24.0), &refused));
        assert!(!near_refused(&turned(Vector3::y(), 26.0), &refused));
        assert!(!near_refused(&h, &[]));
    }
}
