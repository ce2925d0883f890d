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
    scene_seed, setup_scene,
};
use crate::scene::objects::ObjectModel;
use crate::scene::render::RayGrid;
use crate::scene::settle::resettle;
use crate::segment::rgbd::RgbdOptions;
use crate::segment::{RegionSegmenter, RgbdFrame, RgbdSegmenter};
use crate::sim::{Environment, GraspPose, HoldParams, Object, replay};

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
            // Segment every visible object, each mask with the kept object it lies on.
            let masks: Vec<(usize, Mask)> = match self.opts.segmenter {
                ClearSegmenter::Labels => (0..setup.settled.kept.len())
                    .map(|k| (k, instance_mask(&fo.instances, (k + 1) as u16)))
                    .filter(|(_, m)| m.pixels().any(|p| p.0[0] > 0))
                    .collect(),
                ClearSegmenter::Rgbd => {
                    let view = RgbdFrame {
                        rgb: Some(&fo.rgb),
                        depth: &fo.registered_depth,
                        camera: &self.view.camera,
                    };
                    let bin = RgbdSegmenter::new(RgbdOptions::default())
                        .segment_all(&view)
                        .map_err(|e| ClearError::Sim {
                            round: r + 1,
                            seed,
                            attempt: a + 1,
                            why: format!("segmenting the bin: {e}"),
                        })?;
                    bin.objects
                        .iter()
                        .filter_map(|o| {
                            let m = bin.mask(o.id);
                            on_object(&m, &fo.instances).map(|k| (k, m))
                        })
                        .collect()
                }
            };
            let truth = fo.truth;
            let input = FrameInput {
                rgb: Some(fo.rgb),
                depth: fo.registered_depth,
                camera: self.view.camera,
                labels: Vec::new(),
                container: container_from_truth(&truth),
            };
            let planned: Vec<Planned> = masks
                .par_iter()
                .filter_map(|(k, m)| self.plan(&input, m, *k))
                .collect();
            let in_bin = setup.settled.kept.len();
            let Some(choice) = self.choose(&planned, &truth, seed, a, &input) else {
                break Stop::NoGrasp;
            };
            let i = setup.settled.kept[choice.k];
            let label = label_of[i].clone();
            // The hold test, every other object a dynamic body where it lies.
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
            let target = body(choice.k).map_err(sim_err)?;
            let mut env = Environment::new(Environment::gravity_from_truth(&truth))
                .map_err(|e| sim_err(e.to_string()))?;
            env.container = input.container.clone();
            let others: Vec<usize> = (0..in_bin).filter(|&k| k != choice.k).collect();
            for &k in &others {
                env.others.push(body(k).map_err(sim_err)?);
            }
            let pose = GraspPose::from_planned(&choice.grasp);
            let (held, snaps, _) = replay(&pose, self.gripper, &target, &env, self.hold, 1e9)
                .map_err(|e| sim_err(e.to_string()))?;
            if let Some(dir) = &self.opts.frames_dir {
                let img = draw_attempt(
                    input.rgb.as_ref().expect("rendered"),
                    &choice,
                    &label,
                    &held,
                    &self.view.camera,
                    self.gripper,
                    (r, a),
                );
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
            attempts.push(Attempt {
                label,
                kind: setup.objects[i].kind.name().to_string(),
                score: choice.score,
                verified: choice.verified,
                hold: AttemptHold::from(&held),
                in_bin,
                segmented: masks.len(),
                with_grasp: planned.len(),
                lost,
                ms: ms(t0),
            });
        };
        Ok(RoundResult {
            seed,
            objects: placed,
            attempts,
            stop,
        })
    }

    /// The object's gated, collision-free grasps, best first for the ranker (`None`: none).
    fn plan(&self, input: &FrameInput, mask: &Mask, k: usize) -> Option<Planned> {
        let verify =
            self.opts.verify && matches!(self.opts.ranker, EvalRanker::Girth | EvalRanker::Paper);
        let one = if verify {
            self.opts.verify_budget.max(1)
        } else {
            1
        };
        let (ranker, top_k) = match self.opts.ranker {
            EvalRanker::Paper => (Ranker::Paper, one),
            EvalRanker::Girth => (Ranker::Girth, one),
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
        let rep = grasp(input, &Target::Mask(mask.clone()), self.gripper, &gopts).ok()?;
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

/// The frame with the attempted grasp drawn: the gripper's boxes at the grasp pose, its pads,
/// the contact line, and what happened.
fn draw_attempt(
    rgb: &RgbImage,
    choice: &Choice,
    label: &str,
    held: &crate::sim::HoldResult,
    camera: &Camera,
    gripper: &Gripper,
    (r, a): (usize, usize),
) -> RgbImage {
    let mut img = rgb.clone();
    let colour = if held.success {
        Rgb([40, 220, 60])
    } else {
        Rgb([235, 50, 40])
    };
    let thick = (f64::from(img.height()) / 360.0).max(1.0);
    let project = |p: &Point3<f64>| camera.project(p).map(|q| [q.x, q.y]);
    let g = &choice.grasp;
    for corners in gripper_boxes(gripper, &g.clearance.hand, g.clearance.opening_m) {
        let px: Vec<Option<[f64; 2]>> = corners.iter().map(project).collect();
        for e in BOX_EDGES {
            if let (Some(p), Some(q)) = (px[e[0] as usize], px[e[1] as usize]) {
                draw::thick_line(&mut img, p, q, 1.0, colour);
            }
        }
    }
    for pad in pad_rectangles(gripper, &g.clearance.hand, g.clearance.opening_m) {
        if let Some(px) = pad.iter().map(project).collect::<Option<Vec<_>>>() {
            draw::polygon(&mut img, &px, thick * 1.5, colour);
        }
    }
    let c = &g.scored.candidate;
    draw::thick_line(
        &mut img,
        c.contacts_px[0],
        c.contacts_px[1],
        thick * 2.0,
        colour,
    );
    let score = choice.score.map_or("–".into(), |s| format!("{s:.3}"));
    draw::legend(
        &mut img,
        &[
            (
                Some(colour),
                format!("round {} attempt {}: {label}", r + 1, a + 1),
            ),
            (
                None,
                format!("score {score}, width {:.1} mm", c.width_m * 1e3),
            ),
            (None, format!("hold: {}", held.stage.name())),
        ],
    );
    img
}
