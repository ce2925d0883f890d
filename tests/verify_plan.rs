//! Model-based verification (`pipeline::verify_plan`, `girth grasp --verify`): the planner
//! simulates its own grasps on its own model of the scene — the measured object, the observed
//! depth surface, gravity from the support plane — never on ground truth, and ranks the first
//! grasp that held first.
//!
//! The case is one whose verdicts physics fixes: a Ø60 × 250 mm cylinder lying alone on a table
//! (rendered exactly, seen from straight above), at 1400 kg/m³ (≈ 1 kg, the sanity case of
//! `sim_hold`). A grasp across its middle has no weight moment about the grasp line and holds
//! (friction 2 μ F = 70 N against ≈ 10 N, ×2 under a tug); a grasp 8 cm or more from the centre
//! meets a moment m g d ≥ 0.78 N m against at most ≈ 0.61 N m of friction torque from the two
//! line contacts (μ F × half the 17.5 mm pad, per pad), so the cylinder turns out of the pads.

use girth::gripper::Gripper;
use girth::pipeline::{
    FrameInput, GraspOptions, GraspReport, Target, VerifyOptions, grasp, verify_plan,
};

use crate::common::franka_hand;
use crate::grasp_common::{Revolution, camera, cylinder_r30, geometry_opts, render};

/// The frame (no truth, no labels, no container) and the planner's report with every
/// collision-free candidate kept.
fn long_cylinder() -> (FrameInput, GraspReport, Gripper) {
    let cam = camera();
    let (depth, mask) = render(
        &cam,
        &Revolution::lying(-0.125, 0.125, 0.0, cylinder_r30, 0.03),
        &[],
    );
    let frame = FrameInput {
        rgb: None,
        depth,
        camera: cam,
        labels: Vec::new(),
        container: Vec::new(),
    };
    let mut plan = geometry_opts();
    plan.score.top_k = 1000;
    let opts = GraspOptions {
        plan,
        ..GraspOptions::default()
    };
    let hand = franka_hand();
    let report = grasp(&frame, &Target::Mask(mask), &hand, &opts).unwrap();
    (frame, report, hand)
}

/// Distance of a grasp's contact midpoint from the cylinder's centre along its axis (camera x).
fn off_centre(g: &girth::grasp::plan::Grasp) -> f64 {
    let c = &g.scored.candidate.contacts_m;
    ((c[0].x + c[1].x) / 2.0).abs()
}

fn opts(abstain: bool) -> VerifyOptions {
    VerifyOptions {
        density_kg_m3: 1400.0,
        abstain,
        ..VerifyOptions::default()
    }
}

#[test]
fn verification_ranks_the_centre_grasp_that_holds_before_the_end_grasp_that_does_not() {
    let (frame, mut report, hand) = long_cylinder();
    let gs = &report.plan.grasps;
    let centre = gs
        .iter()
        .min_by(|a, b| off_centre(a).total_cmp(&off_centre(b)))
        .unwrap()
        .clone();
    let end = gs
        .iter()
        .max_by(|a, b| off_centre(a).total_cmp(&off_centre(b)))
        .unwrap()
        .clone();
    assert!(off_centre(&centre) < 0.01, "{}", off_centre(&centre));
    assert!(off_centre(&end) >= 0.08, "{}", off_centre(&end));
    // The planner's order puts the end grasp first.
    let mut e = end.clone();
    e.rank = 1;
    let mut c = centre.clone();
    c.rank = 2;
    report.plan.grasps = vec![e, c];
    let mut again = report.clone();
    let v = verify_plan(&frame, &mut report, &hand, &opts(false)).unwrap();
    // Its model: the measured solid of revolution, ≈ 1 kg.
    assert_eq!(v.object_source, "measured profile", "{v:?}");
    // Both simulated: the end grasp dropped, the centre grasp held and is now first.
    assert_eq!(v.simulated, 2, "{v:?}");
    assert_eq!(v.planned_ranks, [2, 1]);
    let held = v.verdicts[0].as_ref().unwrap();
    assert!(held.success, "{held:?}");
    let dropped = v.verdicts[1].as_ref().unwrap();
    assert!(!dropped.success, "{dropped:?}");
    assert!(
        matches!(
            dropped.stage,
            girth::sim::Stage::DroppedLift
                | girth::sim::Stage::DroppedTug
                | girth::sim::Stage::DroppedShake
        ),
        "{dropped:?}"
    );
    assert_eq!(report.plan.grasps[0].clearance.hand, centre.clearance.hand);
    assert_eq!(report.plan.grasps[1].clearance.hand, end.clearance.hand);
    assert_eq!(
        report
            .plan
            .grasps
            .iter()
            .map(|g| g.rank)
            .collect::<Vec<_>>(),
        [1, 2]
    );
    // Deterministic: the same verdicts again, bit for bit.
    let w = verify_plan(&frame, &mut again, &hand, &opts(false)).unwrap();
    assert_eq!(v.verdicts, w.verdicts);
    // The budget: one trial simulates the end grasp only and keeps the planner's order.
    let mut one = report.clone();
    one.plan.grasps = vec![end.clone(), centre.clone()];
    let o = verify_plan(
        &frame,
        &mut one,
        &hand,
        &VerifyOptions {
            budget: 1,
            ..opts(false)
        },
    )
    .unwrap();
    assert_eq!(o.simulated, 1);
    assert!(o.verdicts[1].is_none());
    assert_eq!(one.plan.grasps[0].clearance.hand, end.clearance.hand);
    // Abstaining: with the end grasp alone, nothing held, so no grasp is returned.
    let mut alone = report.clone();
    alone.plan.grasps = vec![end.clone()];
    let a = verify_plan(&frame, &mut alone, &hand, &opts(true)).unwrap();
    assert!(a.abstained && alone.plan.grasps.is_empty(), "{a:?}");
    assert_eq!(a.dropped.len(), 1);
    // … and with the centre grasp beside it, the centre one is returned.
    let mut both = report.clone();
    both.plan.grasps = vec![end, centre.clone()];
    let b = verify_plan(&frame, &mut both, &hand, &opts(true)).unwrap();
    assert!(!b.abstained);
    assert_eq!(both.plan.grasps[0].clearance.hand, centre.clearance.hand);
}

#[test]
fn grasp_verify_writes_the_planners_own_verdicts_and_repeats_bit_for_bit() {
    use crate::sim_hold::{analytic_frame, run_json};
    let dir = tempfile::tempdir().unwrap();
    let mut args = analytic_frame(dir.path());
    args.extend(["--verify", "--top-k", "3", "--json", "-"].map(String::from));
    let a = run_json(&args);
    let grasps = a["grasps"].as_array().unwrap();
    assert!(!grasps.is_empty(), "{a}");
    // The lone Ø60 mm cylinder at 600 kg/m³ (0.2 kg) holds at the planner's first grasp, so
    // one trial ran and the order is the planner's.
    assert_eq!(a["verify"]["simulated"], 1, "{a}");
    assert_eq!(a["verify"]["abstained"], false, "{a}");
    assert_eq!(a["verify"]["object_source"], "measured profile", "{a}");
    assert_eq!(grasps[0]["verify"]["success"], true, "{a}");
    assert_eq!(grasps[0]["planned_rank"], 1, "{a}");
    for g in &grasps[1..] {
        assert!(g["verify"].is_null(), "{g}");
    }
    assert!(
        grasps[0].get("hold").is_none(),
        "verify is not the judge's hold: {a}"
    );
    assert!(a["timings_ms"]["verify"].as_f64().unwrap() > 0.0, "{a}");
    let strip = |mut v: serde_json::Value| {
        v.as_object_mut().unwrap().remove("timings_ms");
        for g in v["grasps"].as_array_mut().unwrap() {
            if let Some(o) = g["verify"].as_object_mut() {
                o.remove("wall_ms");
            }
        }
        v
    };
    let b = run_json(&args);
    assert_eq!(strip(a).to_string(), strip(b).to_string());
}
