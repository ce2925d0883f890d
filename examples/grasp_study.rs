//! Do girth's grasps hold? Plans every object at least half visible in generated scenes with the
//! Franka hand and runs the hold test (`sim::hold`) on the top-1 grasp and on a random pick among
//! the kept grasps (the baseline).
//!
//! ```sh
//! target/release/girth scene generate --scenes 20 --seed 5000 --out /tmp/fit
//! cargo run --release --example grasp_study -- /tmp/fit [--all] [--csv out.csv] [--min-score P]
//! ```
//!
//! Prints held / attempted / no-grasp, the failure stages, and with `--all` every kept grasp is
//! simulated (one CSV row per grasp: the score terms and the verdict, what the score is fitted on).
//! On stderr, each top-1's verdict; for one that collided, the points of the open hand (at the
//! grasp, along the approach, at the pre-grasp) inside a true shape, counted by what the camera
//! saw along their rays (no depth, a neighbour's or the target's surface in front, the point in
//! front of the surface). `STUDY_ONLY=box_6/realsense_d415/can_10,...` keeps only the objects
//! whose `<sensor dir>/<label>` contains one of the comma-separated strings.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use girth::gripper::{Gripper, UrdfOptions};
use girth::io::clubs::{CalibrationSource, list_scenes, load_frame};
use girth::pipeline::{FrameInput, GraspOptions, Target, grasp};
use girth::sim::{self, Environment, GraspPose, HoldParams, Object};
use rayon::prelude::*;

struct Job {
    dir: PathBuf,
    ts: String,
    label: String,
    id: u16,
    kind: String,
}

#[derive(Default)]
struct Outcome {
    kind: String,
    label: String,
    no_grasp: bool,
    top1: Option<sim::Stage>,
    random: Option<sim::Stage>,
    rows: Vec<String>,
    plan_ms: f64,
    why: String,
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let root = PathBuf::from(args.first().map_or("/tmp/fit", String::as_str));
    let all = args.iter().any(|a| a == "--all");
    let min_score: Option<f64> = args
        .iter()
        .position(|a| a == "--min-score")
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok());
    let csv = args
        .iter()
        .position(|a| a == "--csv")
        .and_then(|i| args.get(i + 1))
        .cloned();
    let hand = Gripper::from_urdf(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("grippers/franka_hand.urdf"),
        &UrdfOptions::default(),
    )?;
    let mut jobs = Vec::new();
    for scene in list_scenes(&root)? {
        for s in &scene.sensors {
            for ts in &s.timestamps {
                let f = load_frame(&s.dir, ts, &CalibrationSource::Presets)?;
                let Some(truth) = &f.truth else { continue };
                let labels: Vec<String> =
                    f.labels.iter().flatten().map(|l| l.name.clone()).collect();
                for o in &truth.objects {
                    let only = std::env::var("STUDY_ONLY").ok();
                    let wanted = only.as_ref().is_none_or(|w| {
                        w.split(',')
                            .any(|w| format!("{}/{}", s.dir.display(), o.label).contains(w))
                    });
                    if wanted && o.visible_fraction >= 0.5 && labels.contains(&o.label) {
                        jobs.push(Job {
                            dir: s.dir.clone(),
                            ts: ts.clone(),
                            label: o.label.clone(),
                            id: o.id,
                            kind: o.kind.clone(),
                        });
                    }
                }
            }
        }
    }
    let outcomes: Vec<Outcome> = jobs
        .par_iter()
        .map(|j| {
            run(j, &hand, all, min_score).unwrap_or_else(|e| {
                eprintln!("{} {}: {e:#}", j.dir.display(), j.label);
                Outcome::default()
            })
        })
        .collect();
    let mut stages: BTreeMap<String, usize> = BTreeMap::new();
    let mut by_kind: BTreeMap<String, [usize; 3]> = BTreeMap::new();
    let (mut held, mut attempted, mut none, mut rnd_held) = (0, 0, 0, 0);
    let mut ms: Vec<f64> = Vec::new();
    for o in &outcomes {
        let k = by_kind.entry(o.kind.clone()).or_default();
        ms.push(o.plan_ms);
        if o.no_grasp {
            none += 1;
            k[2] += 1;
            continue;
        }
        if let Some(s) = o.top1 {
            attempted += 1;
            k[1] += 1;
            if s == sim::Stage::Ok {
                held += 1;
                k[0] += 1;
            }
            *stages.entry(s.name().to_string()).or_default() += 1;
        }
        if o.random == Some(sim::Stage::Ok) {
            rnd_held += 1;
        }
    }
    ms.sort_by(f64::total_cmp);
    println!(
        "objects {}  top-1 held {held} / attempted {attempted} ({:.0} %)  no grasp {none}  random pick held {rnd_held}  plan median {:.1} ms",
        outcomes.len(),
        100.0 * held as f64 / attempted.max(1) as f64,
        ms.get(ms.len() / 2).copied().unwrap_or(0.0)
    );
    println!("top-1 stages: {stages:?}");
    for (k, v) in &by_kind {
        println!(
            "  {k:12} held {} / attempted {}  no grasp {}",
            v[0], v[1], v[2]
        );
    }
    if std::env::var_os("STUDY_VERBOSE").is_some() {
        for o in &outcomes {
            println!(
                "{} {:?} {}\n    {}",
                o.label,
                o.top1.map(|s| s.name()),
                o.no_grasp,
                o.why
            );
        }
    }
    if let Some(path) = csv {
        let mut f = std::fs::File::create(path)?;
        writeln!(f, "{}", girth::grasp::score::FEATURE_HEADER)?;
        for o in &outcomes {
            for r in &o.rows {
                writeln!(f, "{r}")?;
            }
        }
    }
    Ok(())
}

fn run(j: &Job, hand: &Gripper, all: bool, min_score: Option<f64>) -> anyhow::Result<Outcome> {
    let f = load_frame(&j.dir, &j.ts, &CalibrationSource::Presets)?;
    let truth = f.truth.clone().expect("generated frame");
    let frame = FrameInput::from_clubs(f);
    let mut opts = GraspOptions::default();
    if let Some(m) = min_score {
        opts.plan.score.min_score = m;
    }
    let report = grasp(&frame, &Target::Label(j.label.clone()), hand, &opts)?;
    let mut out = Outcome {
        kind: j.kind.clone(),
        label: format!("{}/{}", j.dir.display(), j.label),
        plan_ms: report.timings_ms.total,
        ..Default::default()
    };
    let grasps = &report.plan.grasps;
    let j_ = report.plan.json();
    out.why = format!(
        "{:?} {:?}",
        report.plan.rejected,
        j_.rejected
            .collided
            .iter()
            .take(2)
            .map(|c| (c.width_m, c.reasons.clone()))
            .collect::<Vec<_>>()
    );
    if grasps.is_empty() {
        out.no_grasp = true;
        return Ok(out);
    }
    let ot = truth.objects.iter().find(|o| o.id == j.id).expect("truth");
    let object = Object::from_truth(ot, &j.dir)?;
    let env = Environment::from_truth(&truth, &j.dir, j.id, &frame.container)?;
    let params = HoldParams::default();
    let trial = |g: &girth::grasp::Grasp| -> anyhow::Result<sim::Stage> {
        let r = sim::hold(&GraspPose::from_planned(g), hand, &object, &env, &params)?;
        if g.rank == 1 {
            let touched = if matches!(r.stage, sim::Stage::Collision | sim::Stage::Approach) {
                where_it_touched(g, hand, &object, &env, &frame, &report.mask)
            } else {
                String::new()
            };
            eprintln!(
                "{} {}: {} {}\n    {touched}",
                j.dir.display(),
                j.label,
                r.stage.name(),
                r.detail
            );
        }
        Ok(r.stage)
    };
    // A deterministic "random" pick: a hash of the label.
    let h = j
        .label
        .bytes()
        .chain(j.ts.bytes())
        .fold(7u64, |a, b| a.wrapping_mul(31).wrapping_add(u64::from(b)));
    let ri = (h % grasps.len() as u64) as usize;
    let mut stages = vec![None; grasps.len()];
    for (i, g) in grasps.iter().enumerate() {
        if i == 0 || i == ri || all {
            stages[i] = Some(trial(g)?);
        }
    }
    out.top1 = stages[0];
    out.random = stages[ri];
    for (g, s) in grasps.iter().zip(&stages) {
        if let Some(s) = s {
            out.rows.push(format!(
                "{},{},{},{}",
                out.label,
                g.rank,
                girth::grasp::score::feature_row(&g.scored),
                u8::from(*s == sim::Stage::Ok)
            ));
        }
    }
    Ok(out)
}

/// For a top-1 that collided in the hold test: the points of the open hand (at the grasp, along
/// the approach and at the pre-grasp) inside a true shape, and what the camera saw along the
/// ray through each: no depth (a stereo shadow), the surface in front of the point (occluded:
/// by the target, whose pixels the collision mesh cuts out, or by a neighbour), or the point
/// in front of the observed surface.
fn where_it_touched(
    g: &girth::grasp::Grasp,
    hand: &Gripper,
    object: &Object,
    env: &Environment,
    frame: &FrameInput,
    mask: &girth::io::Mask,
) -> String {
    use nalgebra::{Point3, Vector3};
    let pose = g.clearance.hand;
    let z = pose.rotation * Vector3::z();
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    let n_palm = hand.palm.len();
    let bodies: Vec<(String, &Object)> = std::iter::once(("target".to_string(), object))
        .chain(
            env.others
                .iter()
                .enumerate()
                .map(|(i, o)| (format!("neighbour {i}"), o)),
        )
        .collect();
    for (si, (local, shape)) in hand.shapes_at(g.clearance.opening_m).iter().enumerate() {
        let part = if si < n_palm { "palm" } else { "finger" };
        let aabb = shape.compute_local_aabb();
        let step = 0.002f32;
        let n = |a: f32, b: f32| ((b - a) / step).ceil() as i32;
        for f in [0.0, 0.25, 0.5, 0.75, 1.0] {
            let mut at = pose;
            at.translation.vector -= z * (0.05 * f);
            for i in 0..=n(aabb.mins.x, aabb.maxs.x) {
                for jj in 0..=n(aabb.mins.y, aabb.maxs.y) {
                    for k in 0..=n(aabb.mins.z, aabb.maxs.z) {
                        let lp = parry3d::math::Vector::new(
                            (aabb.mins.x + step * i as f32).min(aabb.maxs.x),
                            (aabb.mins.y + step * jj as f32).min(aabb.maxs.y),
                            (aabb.mins.z + step * k as f32).min(aabb.maxs.z),
                        );
                        if !shape.contains_local_point(lp) {
                            continue;
                        }
                        let q = at
                            * local
                            * Point3::new(f64::from(lp.x), f64::from(lp.y), f64::from(lp.z));
                        for (name, o) in &bodies {
                            let inside = o.parts.iter().any(|(pp, s)| {
                                let l = (o.pose_cam * pp).inverse() * q;
                                s.contains_local_point(parry3d::math::Vector::new(
                                    l.x as f32, l.y as f32, l.z as f32,
                                ))
                            });
                            if !inside {
                                continue;
                            }
                            let seen = frame
                                .camera
                                .project(&q)
                                .map(|px| {
                                    let (x, y) = (px.x.round() as i64, px.y.round() as i64);
                                    let d = frame.depth.get(x, y);
                                    let on_target = (-2..=2).any(|a| {
                                        (-2..=2).any(|b| {
                                            let (u, v) = (x + a, y + b);
                                            u >= 0
                                                && v >= 0
                                                && (u as u32) < mask.width()
                                                && (v as u32) < mask.height()
                                                && mask.get_pixel(u as u32, v as u32).0[0] > 0
                                        })
                                    });
                                    match d {
                                        None => "no depth".to_string(),
                                        Some(d) if q.z > f64::from(d) + 0.003 => {
                                            if on_target {
                                                "behind the target's pixels".into()
                                            } else {
                                                "behind a neighbour's surface".into()
                                            }
                                        }
                                        Some(d) if q.z < f64::from(d) - 0.003 => {
                                            "in front of the surface".into()
                                        }
                                        Some(_) => "on the surface".into(),
                                    }
                                })
                                .unwrap_or_else(|| "off the image".into());
                            *counts
                                .entry(format!(
                                    "{part} in {name} at {:.0}% back: {seen}",
                                    f * 100.0
                                ))
                                .or_default() += 1;
                        }
                    }
                }
            }
        }
    }
    format!("{counts:?}")
}
