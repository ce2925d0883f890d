//! `grasp::pads`: where the pads of a placed hand touch the measured solid, checked against the
//! analytic shape and against the judge (`sim::hold`) on the same grasp.

use std::path::PathBuf;

use girth::grasp::ScoreOptions;
use girth::grasp::pads::{MeasuredSolid, predict_on};
use girth::gripper::{Gripper, UrdfOptions};
use girth::measure::{MeasureOptions, Profile, measure};
use girth::sim::{self, Environment, GraspPose, HoldParams, Object};
use girth::testing::analytic::{Case, Cylinder, in_image_axis, standard_camera};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

fn franka() -> Gripper {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("grippers")
        .join("franka_hand.urdf");
    Gripper::from_urdf(&path, &UrdfOptions::default()).unwrap()
}

/// The Ø60 × 150 mm cylinder lying across the view 0.6 m away along the image's x, the support
/// (gravity along the view) touching its far side.
const CENTRE_Z: f64 = 0.6;
const D: f64 = 0.06;
const LEN: f64 = 0.15;

fn case() -> Case {
    Case {
        name: "lying_cylinder_60",
        camera: standard_camera(),
        shape: Box::new(Cylinder {
            centre: Point3::new(0.0, 0.0, CENTRE_Z),
            axis: in_image_axis(0.0),
            radius_m: D / 2.0,
            length_m: LEN,
        }),
    }
}

/// The same cylinder as the judge's object (0.4 kg) and its table.
fn judge_world() -> (Object, Environment) {
    let rot = UnitQuaternion::rotation_between(&Vector3::z(), &Vector3::x()).unwrap();
    let origin = Point3::new(-LEN / 2.0, 0.0, CENTRE_Z);
    let pose = Isometry3::from_parts(Translation3::from(origin.coords), rot);
    let obj = Object::solid_of_revolution(&[(0.0, D), (LEN, D)], pose, 0.4, "cylinder").unwrap();
    let env =
        Environment::on_table(Vector3::z(), Point3::new(0.0, 0.0, CENTRE_Z + D / 2.0)).unwrap();
    (obj, env)
}

/// A grasp along the view across the cylinder, the TCP `raise_m` above its axis (towards the
/// camera), the hand's x along the axis, pre-shaped to the diameter + 10 mm.
fn top_down(raise_m: f64) -> GraspPose {
    GraspPose {
        hand_cam: Isometry3::translation(0.0, 0.0, CENTRE_Z - raise_m),
        opening_m: D + 0.01,
    }
}

/// The rendered cylinder as girth measures it, and its solid: what the predictions read.
fn measured_case() -> (Profile, MeasuredSolid) {
    let c = case();
    let r = c.render();
    let profile = measure(&r.mask, &r.depth, &c.camera, &MeasureOptions::default()).unwrap();
    let solid = MeasuredSolid::from_profile(&profile);
    (profile, solid)
}

#[test]
fn a_lying_cylinder_gripped_above_its_equator_is_predicted_to_slide_and_the_judge_drops_it() {
    // The Franka's pads are 17.5 mm high: the TCP 24.75 mm above the axis puts their tips
    // 16 mm above it, where the surface leans asin(16/30) = 32.2° from the closing axis, past
    // atan 0.5 = 26.6°; 16 mm above the axis, the tips 7.25 mm above it, a lean of 14.0°; at
    // the axis the equator lies on the pads' centre row, no lean. The prediction reads the
    // measured solid (the rendered cylinder measured by girth), never the truth; the
    // tolerance, 2°, is the lean's change for the measured radius's ±0.5 mm (0.8°) and for
    // the first sample lying up to 0.3 mm inside the tip (0.7°).
    let g = franka();
    let (profile, solid) = measured_case();
    let opts = ScoreOptions::default();
    let (obj, env) = judge_world();
    let mut verdicts = Vec::new();
    for (raise, lean_deg) in [(0.02475, 32.2), (0.016, 14.0), (0.0, 0.0)] {
        let pose = top_down(raise);
        let p = predict_on(
            &solid,
            &profile,
            0.0,
            f64::NAN,
            &g,
            &pose.hand_cam,
            pose.opening_m,
            &opts,
        );
        assert!(p.both_touch(), "raise {raise}: {p:?}");
        for pad in &p.pads {
            assert!(
                (pad.lean_rad.to_degrees() - lean_deg).abs() < 2.0,
                "raise {raise}: lean {:.1}° against {lean_deg}°",
                pad.lean_rad.to_degrees()
            );
        }
        // The equator lies beyond the tips when the TCP is raised past half the pad.
        assert_eq!(p.tip_row(), raise > g.pad_size_m[1] / 2.0, "{p:?}");
        let held = sim::hold(&pose, &g, &obj, &env, &HoldParams::default()).unwrap();
        verdicts.push((raise, p.slope(), held.success, held.stage.name()));
    }
    // Predicted to slide exactly where the judge drops it.
    for (raise, slides, held, stage) in &verdicts {
        assert_eq!(*slides, !*held, "raise {raise}: judge {stage}");
    }
    assert!(
        verdicts[0].1 && !verdicts[1].1 && !verdicts[2].1,
        "{verdicts:?}"
    );
}

#[test]
fn the_weights_line_distance_is_the_offset_along_the_axis() {
    // The hand 40 mm along the axis from the centre: the measured centre of mass lies 40 mm
    // from the contact line (within the measured length's error, about 2 % of 150 mm on each
    // side: 3 mm), and the weight's moment ratio grows in proportion.
    let g = franka();
    let (profile, solid) = measured_case();
    let opts = ScoreOptions::default();
    let at = |x: f64| {
        let hand = Isometry3::translation(x, 0.0, CENTRE_Z);
        predict_on(&solid, &profile, 0.0, f64::NAN, &g, &hand, D + 0.01, &opts)
    };
    let (p0, p40) = (at(0.0), at(0.04));
    assert!(p0.com_line_m < 0.003, "{p0:?}");
    assert!((p40.com_line_m - 0.04).abs() < 0.003, "{p40:?}");
    let ratio = p40.moment_ratio / p40.com_line_m;
    assert!(
        (at(0.02).moment_ratio / at(0.02).com_line_m - ratio).abs() < 1e-6 * ratio,
        "the moment is linear in the distance"
    );
}

#[test]
fn the_planner_refuses_the_end_grasps_of_a_long_cylinder_and_keeps_the_centre() {
    // A Ø60 × 250 mm cylinder lying alone on the table: its circle grasps run along the whole
    // length, and with the pad gates (the default) those whose contact line lies more than
    // COM_OFF_M (40 mm) from the measured centre of mass are refused as `com_off`, so every kept
    // grasp is within it and the centre grasp is kept. Without the gates the end grasps are kept.
    use crate::grasp_common::*;
    use girth::grasp::pads::{COM_OFF_M, predict};
    use girth::grasp::plan::{PlanInput, PlanOptions, plan};
    let cam = camera();
    let obj = Revolution::lying(-0.125, 0.125, 0.0, cylinder_r30, 0.03);
    let (depth, mask) = render(&cam, &obj, &[]);
    let prof = measure(&mask, &depth, &cam, &MeasureOptions::default()).unwrap();
    let g = franka();
    let input = PlanInput {
        profile: &prof,
        depth: &depth,
        camera: &cam,
        gripper: &g,
        target: Some(&mask),
        container: &[],
    };
    let mut opts = PlanOptions::default();
    opts.score.top_k = 1000;
    let gated = plan(&input, &opts).unwrap();
    opts.score.pad_gates = false;
    let open = plan(&input, &opts).unwrap();
    let off = |gr: &girth::grasp::plan::Grasp| {
        let c = &gr.scored.candidate.contacts_m;
        ((c[0].x + c[1].x) / 2.0).abs()
    };
    assert!(gated.rejected.com_off > 0, "{:?}", gated.rejected);
    assert!(!gated.grasps.is_empty());
    assert!(gated.grasps.iter().any(|gr| off(gr) < 0.01));
    for gr in &gated.grasps {
        let p = predict(&prof, &depth, &cam, &g, &gr.clearance, &opts.score);
        assert!(p.com_line_m <= COM_OFF_M, "{p:?}");
        // The measured centre of mass is the true one within the measured length's error.
        assert!(off(gr) < COM_OFF_M + 0.005, "{}", off(gr));
    }
    assert!(open.grasps.iter().any(|gr| off(gr) > 0.08));
    assert_eq!(open.rejected.com_off, 0);
}

/// A Ø60 × 250 mm cylinder lying along the image's x on the table at x ∈ [−0.35, −0.10], its
/// end at −0.10 hidden by a box over it: lying on its top (20 mm thick, across the end), or
/// standing on the table just beyond the end (5 mm from it, 120 mm tall, its top 60 mm above
/// the cylinder's), which the camera straight above the origin sees over the end.
fn end_scene(lying: bool) -> (girth::grasp::plan::Plan, girth::grasp::plan::Plan, f64) {
    use crate::grasp_common::*;
    use girth::grasp::pads::lowest_occluder;
    use girth::grasp::plan::{PlanInput, PlanOptions, plan};
    let cam = camera();
    let obj = Revolution::lying(-0.35, -0.10, 0.0, cylinder_r30, 0.03);
    let top = TABLE_Z - 0.06;
    let occluder = if lying {
        Cuboid {
            min: [-0.14, -0.04, top - 0.02],
            max: [-0.06, 0.04, top],
        }
    } else {
        Cuboid {
            min: [-0.095, -0.04, TABLE_Z - 0.12],
            max: [-0.02, 0.04, TABLE_Z],
        }
    };
    let (depth, mask) = render(&cam, &obj, &[occluder]);
    let prof = measure(&mask, &depth, &cam, &MeasureOptions::default()).unwrap();
    let g = franka();
    let input = PlanInput {
        profile: &prof,
        depth: &depth,
        camera: &cam,
        gripper: &g,
        target: Some(&mask),
        container: &[],
    };
    let mut opts = PlanOptions::default();
    let gated = plan(&input, &opts).unwrap();
    opts.score.pad_gates = false;
    let open = plan(&input, &opts).unwrap();
    (gated, open, lowest_occluder(&prof, &depth, &cam))
}

/// The judge's world of [`end_scene`]: the cylinder (0.4 kg), the table, the box fixed.
fn end_world(lying: bool) -> (Object, Environment) {
    use crate::grasp_common::TABLE_Z;
    let rot = UnitQuaternion::rotation_between(&Vector3::z(), &Vector3::x()).unwrap();
    let origin = Point3::new(-0.35, 0.0, TABLE_Z - 0.03);
    let pose = Isometry3::from_parts(Translation3::from(origin.coords), rot);
    let obj =
        Object::solid_of_revolution(&[(0.0, 0.06), (0.25, 0.06)], pose, 0.4, "cylinder").unwrap();
    let mut env = Environment::on_table(Vector3::z(), Point3::new(0.0, 0.0, TABLE_Z)).unwrap();
    let (c, h) = if lying {
        (
            Point3::new(-0.10, 0.0, TABLE_Z - 0.07),
            Vector3::new(0.04, 0.04, 0.01),
        )
    } else {
        (
            Point3::new(-0.0575, 0.0, TABLE_Z - 0.06),
            Vector3::new(0.0375, 0.04, 0.06),
        )
    };
    let part = (
        Isometry3::identity(),
        parry3d::shape::SharedShape::cuboid(h.x as f32, h.y as f32, h.z as f32),
    );
    env.others.push(
        Object::uniform(
            vec![part],
            Isometry3::translation(c.x, c.y, c.z),
            0.2,
            "box",
        )
        .unwrap(),
    );
    (obj, env)
}

#[test]
fn an_occluder_lying_on_an_end_pins_and_one_standing_beside_it_does_not() {
    // The box lying on the cylinder's end: its seen top 20 mm above the cylinder's (within the
    // depth's 1 mm), pinned; the judge, the box fixed as the generated scenes' neighbours are,
    // drops the cylinder the planner would grasp without the gate, and holds it with the box
    // gone. The box standing beyond the
    // end: its top 60 mm above the cylinder's, past PIN_MAX_M, not pinned; the planner keeps a
    // grasp and the judge holds it.
    use girth::grasp::pads::PIN_MAX_M;
    let params = HoldParams::default();
    let (gated, open, h) = end_scene(true);
    assert!((h - 0.02).abs() < 0.002, "lying occluder {h}");
    assert!(gated.rejected.pinned > 0, "{:?}", gated.rejected);
    assert!(gated.grasps.is_empty(), "{:?}", gated.rejected);
    let (obj, env) = end_world(true);
    let top = &open.grasps[0];
    let r = sim::hold(
        &GraspPose::from_planned(top),
        &franka(),
        &obj,
        &env,
        &params,
    )
    .unwrap();
    assert!(!r.success, "the pinned cylinder held: {}", r.stage.name());
    // The box is what drops it: the same grasp holds with the box gone.
    let mut alone = env.clone();
    alone.others.clear();
    let r = sim::hold(
        &GraspPose::from_planned(top),
        &franka(),
        &obj,
        &alone,
        &params,
    )
    .unwrap();
    assert!(r.success, "without the box: {}", r.stage.name());

    let (gated, _, h) = end_scene(false);
    assert!(
        h > PIN_MAX_M && (h - 0.06).abs() < 0.002,
        "standing occluder {h}"
    );
    assert_eq!(gated.rejected.pinned, 0, "{:?}", gated.rejected);
    let (obj, env) = end_world(false);
    let top = &gated.grasps[0];
    let r = sim::hold(
        &GraspPose::from_planned(top),
        &franka(),
        &obj,
        &env,
        &params,
    )
    .unwrap();
    assert!(r.success, "beside the standing box: {}", r.stage.name());
}
