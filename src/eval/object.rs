//! One frame's objects: segment, measure, plan (or search), hold.

use std::time::Instant;

use nalgebra::{Unit, Vector3};
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;

use super::frame::{FrameSim, hold_trial};
use super::report::{GraspResult, ObjectResult, StageMs};
use super::truth::{deepest_point, errors, iou, narrowest_width_m};
use super::{EvalError, EvalOptions, EvalRanker, EvalSegmenter, FrameRef, MIN_VISIBLE_FRACTION};
use super::{Progress, exhaustive};
use crate::grasp::plan::{Grasp, PlanOptions};
use crate::grasp::score::{Ranker, ScoreOptions};
use crate::gripper::Gripper;
use crate::io::Mask;
use crate::io::clubs::{instance_mask, load_frame, load_instances};
use crate::io::truth::{ObjectTruth, Truth};
use crate::measure::{MeasureOptions, measure};
use crate::pipeline::{
    FrameInput, GraspOptions, GraspReport, Target, ValidateOptions, VerifyOptions, grasp,
    validate_plan, verify_plan,
};
use crate::segment::{Prompts, RgbdFrame, RgbdSegmenter, Segmenter};
use crate::sim::{Environment, GraspPose};

/// Grasps in the ranker's order, with the ranker's score.
type Ranked = Vec<(Grasp, Option<f64>)>;

/// Candidates kept by the planner for `random` and `highest`, which reorder all of them.
const ALL: usize = 10_000;

/// A 64-bit FNV-1a hash (the per-object seed: the same whatever the thread or slice).
fn fnv(parts: &[&[u8]]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for p in parts {
        for b in p.iter().chain(std::iter::once(&0xff)) {
            h ^= u64::from(*b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    h
}

/// The object's kind from a label name without truth: the name without a trailing `_<n>`.
fn kind_of(label: &str) -> String {
    match label.rsplit_once('_') {
        Some((k, n)) if !k.is_empty() && n.bytes().all(|b| b.is_ascii_digit()) => k.to_string(),
        _ => label.to_string(),
    }
}

/// Evaluates every labelled object of one frame.
pub(super) fn evaluate_frame(
    f: &FrameRef,
    gripper: &Gripper,
    opts: &EvalOptions,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<Vec<ObjectResult>, EvalError> {
    let frame = load_frame(&f.dir, &f.timestamp, &opts.calibration)?;
    let truth = frame.truth.clone();
    let (w, h) = frame.depth.dimensions();
    let instances = match &truth {
        Some(_) => Some(load_instances(&frame.paths.instances, w, h)?),
        None => None,
    };
    if opts.ranker == EvalRanker::Exhaustive && truth.is_none() {
        return Err(EvalError::NoTruth(f.name.clone()));
    }
    let sim = match &truth {
        Some(t) if opts.validate || opts.ranker == EvalRanker::Exhaustive => {
            Some(FrameSim::new(t, &f.dir, &f.name)?)
        }
        _ => None,
    };
    let input = FrameInput::from_clubs(frame);
    progress(Progress::Queued(input.labels.len()));
    let ctx = Ctx {
        f,
        input: &input,
        truth: truth.as_ref(),
        instances: instances.as_ref(),
        sim: sim.as_ref(),
        gripper,
        opts,
    };
    Ok((0..input.labels.len())
        .into_par_iter()
        .map(|i| {
            let r = ctx.object(i);
            progress(Progress::Done(&r));
            r
        })
        .collect())
}

struct Ctx<'a> {
    f: &'a FrameRef,
    input: &'a FrameInput,
    truth: Option<&'a Truth>,
    instances: Option<&'a image::ImageBuffer<image::Luma<u16>, Vec<u16>>>,
    sim: Option<&'a FrameSim>,
    gripper: &'a Gripper,
    opts: &'a EvalOptions,
}

impl Ctx<'_> {
    fn object(&self, li: usize) -> ObjectResult {
        let t0 = Instant::now();
        let label = &self.input.labels[li];
        let found = self.truth.and_then(|t| {
            t.objects
                .iter()
                .enumerate()
                .find(|(_, o)| o.label == label.name)
        });
        let ot: Option<&ObjectTruth> = found.map(|(_, o)| o);
        let true_mask: Option<Mask> = match (ot, self.instances) {
            (Some(o), Some(inst)) => Some(instance_mask(inst, o.id)),
            _ => None,
        };
        let true_width_m = ot.and_then(narrowest_width_m);
        let graspable = ot.map(|o| {
            o.visible_fraction >= MIN_VISIBLE_FRACTION
                && true_width_m.is_some_and(|w| w <= self.gripper.max_width_m)
        });
        let mut r = ObjectResult {
            frame: self.f.name.clone(),
            id: ot.map_or(li as u16, |o| o.id),
            kind: ot.map_or_else(|| kind_of(&label.name), |o| o.kind.clone()),
            label: label.name.clone(),
            visible_fraction: ot.map(|o| o.visible_fraction),
            graspable,
            true_width_m,
            iou: None,
            diameter_rel_err: None,
            length_rel_err: None,
            volume_rel_err: None,
            grasps: Vec::new(),
            collision_rejected: 0,
            abstained: false,
            top1_hold: None,
            topk_hold: None,
            error: None,
            ms: 0.0,
            ms_stages: StageMs::default(),
            profile: Vec::new(),
        };
        // Segment.
        let mask = match self.opts.segmenter {
            EvalSegmenter::Labels => Ok(label.mask.clone()),
            EvalSegmenter::Rgbd | EvalSegmenter::Sam => {
                self.segment_rgbd(true_mask.as_ref().unwrap_or(&label.mask))
            }
        };
        let mask = match mask {
            Ok(m) => m,
            Err(e) => {
                r.error = Some(format!("segmenting: {e}"));
                return self.finish(r, t0);
            }
        };
        r.iou = true_mask.as_ref().map(|t| iou(&mask, t));
        r.ms_stages.segment = ms(t0);
        let (grasps, profile) = if self.opts.ranker == EvalRanker::Exhaustive {
            let t1 = Instant::now();
            let p = measure(
                &mask,
                &self.input.depth,
                &self.input.camera,
                &MeasureOptions {
                    container: self.input.container.clone(),
                    ..MeasureOptions::default()
                },
            );
            r.ms_stages.measure = ms(t1);
            (None, p.map_err(|e| e.to_string()))
        } else {
            match self.plan(mask, &mut r) {
                Ok((g, rep)) => {
                    let p = rep.profile.clone();
                    (Some((g, rep)), Ok(p))
                }
                Err(e) => (None, Err(e)),
            }
        };
        match &profile {
            Ok(p) => {
                if let Some(o) = ot {
                    let e = errors(p, o, &self.f.dir);
                    r.diameter_rel_err = e.diameter;
                    r.length_rel_err = e.length;
                    r.volume_rel_err = e.volume;
                    r.profile = e.profile;
                }
            }
            Err(e) => r.error = Some(e.clone()),
        }
        match (self.opts.ranker, found, self.sim) {
            (EvalRanker::Exhaustive, Some((k, o)), Some(sim)) => {
                let t = Instant::now();
                let s = exhaustive::search(o, k, sim, self.gripper, self.opts);
                r.ms_stages.plan = s.plan_ms;
                r.ms_stages.validate = ms(t) - s.plan_ms;
                r.grasps = s.trials;
                if self.opts.validate {
                    let held = r.grasps.iter().any(|g| g.hold.as_deref() == Some("ok"));
                    r.top1_hold = Some(held);
                    r.topk_hold = Some(held);
                }
                if let Some(e) = s.error {
                    r.error = Some(e);
                }
            }
            (_, _, _) => {
                if let Some((g, rep)) = grasps {
                    if self.truth.is_none() {
                        self.validate_measured(&g, rep, &mut r);
                    } else {
                        self.validate(&g, found.map(|(k, _)| k), &mut r);
                    }
                }
            }
        }
        self.finish(r, t0)
    }

    fn finish(&self, mut r: ObjectResult, t0: Instant) -> ObjectResult {
        r.ms = ms(t0);
        r
    }

    fn segment_rgbd(&self, guide: &Mask) -> Result<Mask, String> {
        let p = deepest_point(guide).ok_or("the true mask is empty")?;
        let view = RgbdFrame {
            rgb: self.input.rgb.as_ref(),
            depth: &self.input.depth,
            camera: &self.input.camera,
        };
        let prompts = Prompts {
            positive: vec![p],
            negative: Vec::new(),
            bbox: None,
        };
        let segmented = match (&self.opts.prompt_segmenter, self.opts.segmenter) {
            (Some(s), _) => s.segment(&view, &prompts),
            (None, EvalSegmenter::Sam) => {
                return Err("--segmenter sam needs a loaded SAM model".to_string());
            }
            (None, _) => RgbdSegmenter::shared().segment(&view, &prompts),
        };
        segmented.map(|s| s.mask).map_err(|e| e.to_string())
    }

    /// Plans with the ranker; `random` and `highest` reorder every gated, collision-free
    /// candidate of girth's planner and keep the first k.
    fn plan(&self, mask: Mask, r: &mut ObjectResult) -> Result<(Ranked, GraspReport), String> {
        let (ranker, k) = match self.opts.ranker {
            EvalRanker::Paper => (Ranker::Paper, self.opts.top_k),
            EvalRanker::Girth => (Ranker::Girth, self.opts.top_k),
            _ => (Ranker::Girth, ALL),
        };
        let gopts = GraspOptions {
            measure: MeasureOptions::default(),
            plan: PlanOptions {
                score: ScoreOptions {
                    ranker,
                    top_k: k,
                    pad_gates: self.opts.pad_gates,
                    ..ScoreOptions::default()
                },
                // The collided candidates' explanations are never read here.
                explain: 0,
                gravity_family: self.opts.gravity_family,
                axial_family: self.opts.axial_family,
                ..PlanOptions::default()
            },
            segmenter: RgbdSegmenter::shared(),
        };
        let mut rep = grasp(self.input, &Target::Mask(mask), self.gripper, &gopts)
            .map_err(|e| error_chain(&e))?;
        r.ms_stages.measure = rep.timings_ms.measure;
        r.ms_stages.plan = rep.timings_ms.grasp + rep.timings_ms.collide;
        r.collision_rejected = rep.plan.rejected.collision;
        let mut gs: Ranked = rep
            .plan
            .grasps
            .iter()
            .map(|g| (g.clone(), Some(g.scored.score)))
            .collect();
        match self.opts.ranker {
            EvalRanker::Random => {
                let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(fnv(&[
                    &self.opts.seed.to_le_bytes(),
                    r.frame.as_bytes(),
                    r.label.as_bytes(),
                ]));
                for i in (1..gs.len()).rev() {
                    let j = rng.random_range(0..=i);
                    gs.swap(i, j);
                }
                for g in &mut gs {
                    g.1 = None;
                }
            }
            EvalRanker::Highest => {
                let up = self.up();
                let h = |g: &Grasp| {
                    let c = &g.scored.candidate.contacts_m;
                    up.dot(&((c[0].coords + c[1].coords) / 2.0))
                };
                let low = gs.iter().map(|g| h(&g.0)).fold(f64::INFINITY, f64::min);
                for g in &mut gs {
                    g.1 = Some(h(&g.0) - low);
                }
                gs.sort_by(|a, b| b.1.unwrap_or(0.0).total_cmp(&a.1.unwrap_or(0.0)));
            }
            _ => {}
        }
        gs.truncate(self.opts.top_k);
        let verdicts = self.verify(&mut gs, &mut rep, r);
        r.grasps = gs
            .iter()
            .enumerate()
            .zip(verdicts)
            .map(|((i, (g, score)), verify)| {
                let t = g.clearance.hand.translation.vector;
                let q = g.clearance.hand.rotation;
                let a = g.clearance.approach;
                GraspResult {
                    rank: i + 1,
                    score: *score,
                    width_m: g.scored.candidate.width_m,
                    tcp_m: [t.x, t.y, t.z],
                    approach: [a.x, a.y, a.z],
                    hold: None,
                    hold_detail: None,
                    trial_ms: None,
                    verify,
                    quat_xyzw: Some([q.coords.x, q.coords.y, q.coords.z, q.coords.w]),
                    opening_m: Some(g.clearance.opening_m),
                }
            })
            .collect();
        Ok((gs, rep))
    }

    /// With `--verify`: the planner's own simulation of `gs` (its model of the scene, never the
    /// truth; `pipeline::verify_plan`), reordering `gs` (the first that held first; emptied
    /// when it abstains). The verdicts in the new order.
    fn verify(
        &self,
        gs: &mut Ranked,
        rep: &mut GraspReport,
        r: &mut ObjectResult,
    ) -> Vec<Option<String>> {
        if !self.opts.verify || gs.is_empty() {
            return vec![None; gs.len()];
        }
        let t = Instant::now();
        rep.plan.grasps = gs.iter().map(|(g, _)| g.clone()).collect();
        let vopts = VerifyOptions {
            hold: self.opts.hold.clone(),
            budget: self.opts.verify_budget,
            abstain: self.opts.abstain,
            ..VerifyOptions::default()
        };
        let out = match verify_plan(self.input, rep, self.gripper, &vopts) {
            Ok(v) => {
                let mut old: Vec<Option<(Grasp, Option<f64>)>> =
                    std::mem::take(gs).into_iter().map(Some).collect();
                for h in &v.hands {
                    if let Some(x) = old
                        .iter_mut()
                        .find(|x| x.as_ref().is_some_and(|(g, _)| g.clearance.hand == *h))
                    {
                        gs.push(x.take().expect("found"));
                    }
                }
                r.abstained = v.abstained;
                v.verdicts
                    .iter()
                    .map(|h| h.as_ref().map(|h| h.stage.name().to_string()))
                    .collect()
            }
            Err(e) => {
                r.error = Some(format!("verifying: {}", error_chain(&e)));
                vec![None; gs.len()]
            }
        };
        r.ms_stages.verify = ms(t);
        out
    }

    /// World up in the camera frame: from the truth, else from the support plane of the depth.
    fn up(&self) -> Unit<Vector3<f64>> {
        if let Some(t) = self.truth {
            return Unit::new_normalize(-Environment::gravity_from_truth(t));
        }
        crate::sim::support::gravity_from_depth(
            &self.input.depth,
            &self.input.camera,
            &crate::sim::support::SupportOptions::default(),
        )
        .map(|s| Unit::new_normalize(-s.gravity_cam.into_inner()))
        .unwrap_or_else(|_| Unit::new_normalize(-Vector3::z()))
    }

    /// A frame without truth (real CLUBS): the pipeline's validation on the measured solid
    /// (`Object::from_profile`, 600 kg/m³) with the observed depth surface as the environment,
    /// every one of the top k (`pipeline::validate_plan` runs them all).
    fn validate_measured(
        &self,
        gs: &[(Grasp, Option<f64>)],
        mut rep: GraspReport,
        r: &mut ObjectResult,
    ) {
        if !self.opts.validate || gs.is_empty() {
            return;
        }
        let t = Instant::now();
        rep.plan.grasps = gs.iter().map(|(g, _)| g.clone()).collect();
        let vopts = ValidateOptions {
            hold: self.opts.hold.clone(),
            ..ValidateOptions::default()
        };
        match validate_plan(self.input, None, &rep, self.gripper, &vopts) {
            Ok(v) => {
                for (g, h) in r.grasps.iter_mut().zip(&v.holds) {
                    g.hold = Some(h.stage.name().to_string());
                    g.hold_detail = Some(h.detail.clone());
                    g.trial_ms = Some(h.wall_ms);
                }
                r.top1_hold = v.holds.first().map(|h| h.success);
                r.topk_hold = Some(v.holds.iter().any(|h| h.success));
            }
            Err(e) => r.error = Some(format!("validating: {}", error_chain(&e))),
        }
        r.ms_stages.validate = ms(t);
    }

    /// Hold trials on the top k in order until one holds.
    fn validate(&self, gs: &[(Grasp, Option<f64>)], k: Option<usize>, r: &mut ObjectResult) {
        let (true, Some(sim), Some(k)) = (self.opts.validate, self.sim, k) else {
            return;
        };
        if gs.is_empty() {
            return;
        }
        let t = Instant::now();
        let mut held = false;
        for (i, (g, _)) in gs.iter().enumerate() {
            let t1 = Instant::now();
            let res = hold_trial(&GraspPose::from_planned(g), self.gripper, sim, k, self.opts);
            r.grasps[i].trial_ms = Some(ms(t1));
            let (stage, detail) = match res {
                Ok(h) => (h.stage.name().to_string(), h.detail),
                Err(e) => (format!("error: {e}"), String::new()),
            };
            r.grasps[i].hold = Some(stage);
            r.grasps[i].hold_detail = Some(detail);
            if r.grasps[i].hold.as_deref() == Some("ok") {
                held = true;
                break;
            }
        }
        r.top1_hold = Some(r.grasps[0].hold.as_deref() == Some("ok"));
        r.topk_hold = Some(held);
        r.ms_stages.validate = ms(t);
    }
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// An error and its causes on one line.
fn error_chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut c = e.source();
    while let Some(x) = c {
        s.push_str(": ");
        s.push_str(&x.to_string());
        c = x.source();
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_from_label_names() {
        assert_eq!(kind_of("wine_bottle_2"), "wine_bottle");
        assert_eq!(kind_of("mug"), "mug");
        assert_eq!(kind_of("box_x"), "box_x");
    }

    #[test]
    fn the_object_seed_depends_on_every_part() {
        let a = fnv(&[b"1", b"f", b"l"]);
        assert_ne!(a, fnv(&[b"2", b"f", b"l"]));
        assert_ne!(a, fnv(&[b"1", b"g", b"l"]));
        // Parts are delimited: ("ab", "c") is not ("a", "bc").
        assert_ne!(fnv(&[b"ab", b"c"]), fnv(&[b"a", b"bc"]));
    }
}
