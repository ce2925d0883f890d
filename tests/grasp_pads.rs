//! `grasp::pads`: where the pads of a placed hand touch the measured solid, checked against the
//! analytic shape and against the judge (`sim::hold`) on the same grasp.

use girth::grasp::ScoreOptions;
use girth::grasp::pads::{MeasuredSolid, PadPrediction, predict_on};
use girth::grasp::plan::{Grasp, Plan, PlanOptions, plan};
use girth::gripper::Gripper;
use girth::measure::{MeasureOptions, Profile, measure};
use girth::sim::{self, Environment, GraspPose, HoldParams, HoldResult, Object};
use girth::testing::analytic::{Case, Cylinder, in_image_axis, standard_camera};
use nalgebra::{Isometry3, Point3, Vector3};

use crate::common::{box_object, cylinder_along_x, franka_hand as franka, table_at};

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
    let obj = cylinder_along_x(-LEN / 2.0, CENTRE_Z, D, LEN, 0.4);
    (obj, table_at(CENTRE_Z + D / 2.0))
}

/// A grasp along the view across the cylinder, the TCP `raise_m` above its axis (towards the
/// camera), the hand's x along the axis, pre-shaped to the diameter + 10 mm.
fn top_down(raise_m: f64) -> GraspPose {
    GraspPose {
        hand_cam: Isometry3::translation(0.0, 0.0, CENTRE_Z - raise_m),
        opening_m: D + 0.01,
    }
}

/// The pads' prediction for the hand at `pose` on the measured `solid` (of `profile`), no
/// gravity given.
fn predicted_at(
    solid: &MeasuredSolid,
    profile: &Profile,
    g: &Gripper,
    pose: &GraspPose,
    opts: &ScoreOptions,
) -> PadPrediction {
    predict_on(
        solid,
        profile,
        0.0,
        f64::NAN,
        g,
        &pose.hand_cam,
        pose.opening_m,
        opts,
    )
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
        let p = predicted_at(&solid, &profile, &g, &pose, &opts);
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
    let obj = Revolution::lying(-0.125, 0.125, 0.0, cylinder_r30, 0.03);
    let Planned {
        cam,
        depth,
        prof,
        g,
        gated,
        open,
        opts,
    } = planned(&obj, &[], Some(1000));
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

/// A lying solid of the analytic scenes with its occluders: the camera, the depth map and the
/// profile girth measures from it, the Franka Hand, and its plans under the default options
/// (`top_k` set when given) with the pad gates and without them, and the options of the latter.
struct Planned {
    cam: girth::camera::Camera,
    depth: girth::io::DepthMap,
    prof: Profile,
    g: Gripper,
    gated: Plan,
    open: Plan,
    opts: PlanOptions,
}

/// `obj` and `occluders` rendered ([`crate::grasp_common::render`]), measured and planned (see
/// [`Planned`]).
fn planned(
    obj: &crate::grasp_common::Revolution,
    occluders: &[crate::grasp_common::Cuboid],
    top_k: Option<usize>,
) -> Planned {
    use crate::grasp_common::{camera, lone_input, render};
    let cam = camera();
    let (depth, mask) = render(&cam, obj, occluders);
    let prof = measure(&mask, &depth, &cam, &MeasureOptions::default()).unwrap();
    let g = franka();
    let input = lone_input(&prof, &depth, &cam, &g, Some(&mask));
    let mut opts = PlanOptions::default();
    if let Some(k) = top_k {
        opts.score.top_k = k;
    }
    let gated = plan(&input, &opts).unwrap();
    opts.score.pad_gates = false;
    let open = plan(&input, &opts).unwrap();
    Planned {
        cam,
        depth,
        prof,
        g,
        gated,
        open,
        opts,
    }
}

/// A Ø60 × 250 mm cylinder lying along the image's x on the table at x ∈ [−0.35, −0.10], its
/// end at −0.10 hidden by a box over it: lying on its top (20 mm thick, across the end), or
/// standing on the table just beyond the end (5 mm from it, 120 mm tall, its top 60 mm above
/// the cylinder's), which the camera straight above the origin sees over the end.
fn end_scene(lying: bool) -> (girth::grasp::plan::Plan, girth::grasp::plan::Plan, f64) {
    use crate::grasp_common::*;
    use girth::grasp::pads::lowest_occluder;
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
    let Planned {
        cam,
        depth,
        prof,
        gated,
        open,
        ..
    } = planned(&obj, &[occluder], None);
    (gated, open, lowest_occluder(&prof, &depth, &cam))
}

/// A 0.2 kg box neighbour centred at `c` with half extents `h`, axis-aligned.
fn fixed_box(c: Point3<f64>, h: Vector3<f64>) -> Object {
    box_object(
        Isometry3::translation(c.x, c.y, c.z),
        [h.x as f32, h.y as f32, h.z as f32],
        0.2,
        "box",
    )
}

/// The judge's verdict on the planned grasp `top` for the Franka Hand on `obj` in `env`, under
/// the default protocol.
fn held_planned(top: &Grasp, obj: &Object, env: &Environment) -> HoldResult {
    sim::hold(
        &GraspPose::from_planned(top),
        &franka(),
        obj,
        env,
        &HoldParams::default(),
    )
    .unwrap()
}

/// The judge's world of [`end_scene`]: the cylinder (0.4 kg), the table, the box fixed.
fn end_world(lying: bool) -> (Object, Environment) {
    use crate::grasp_common::TABLE_Z;
    let obj = cylinder_along_x(-0.35, TABLE_Z - 0.03, 0.06, 0.25, 0.4);
    let mut env = table_at(TABLE_Z);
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
    env.others.push(fixed_box(c, h));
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
    let (gated, open, h) = end_scene(true);
    assert!((h - 0.02).abs() < 0.002, "lying occluder {h}");
    assert!(gated.rejected.pinned > 0, "{:?}", gated.rejected);
    assert!(gated.grasps.is_empty(), "{:?}", gated.rejected);
    let (obj, env) = end_world(true);
    let top = &open.grasps[0];
    let r = held_planned(top, &obj, &env);
    assert!(!r.success, "the pinned cylinder held: {}", r.stage.name());
    // The box is what drops it: the same grasp holds with the box gone.
    let mut alone = env.clone();
    alone.others.clear();
    let r = held_planned(top, &obj, &alone);
    assert!(r.success, "without the box: {}", r.stage.name());

    let (gated, _, h) = end_scene(false);
    assert!(
        h > PIN_MAX_M && (h - 0.06).abs() < 0.002,
        "standing occluder {h}"
    );
    assert_eq!(gated.rejected.pinned, 0, "{:?}", gated.rejected);
    let (obj, env) = end_world(false);
    let top = &gated.grasps[0];
    let r = held_planned(top, &obj, &env);
    assert!(r.success, "beside the standing box: {}", r.stage.name());
}

/// The cylinder of [`end_scene`] with a 60 × 80 mm box over x −0.33 to −0.27 (its middle is at
/// −0.225, where the grasps that keep the centre of mass near the contact line lie), both ends
/// seen: lying over its side (the box's underside on the cylinder's top line, the box
/// reaching from above the axis 80 mm out across the +y side), or standing on the table beside
/// it (2 mm from its side, its top 20 mm above the cylinder's, below [`SIDE_ABOVE_MAX_M`]). The gated
/// plan, the plan without the gates, the resting occluder points, and the first grasp of the
/// open plan that the other gates pass.
fn side_scene(
    over: bool,
) -> (
    girth::grasp::plan::Plan,
    girth::grasp::plan::Plan,
    usize,
    Option<usize>,
) {
    use crate::grasp_common::*;
    use girth::grasp::pads::side_resting;
    let obj = Revolution::lying(-0.35, -0.10, 0.0, cylinder_r30, 0.03);
    let top = TABLE_Z - 0.06;
    let occluder = if over {
        Cuboid {
            min: [-0.33, 0.0, top - 0.02],
            max: [-0.27, 0.08, top],
        }
    } else {
        Cuboid {
            min: [-0.33, 0.032, top - 0.02],
            max: [-0.27, 0.112, TABLE_Z],
        }
    };
    let Planned {
        cam,
        depth,
        prof,
        g,
        gated,
        open,
        opts,
    } = planned(&obj, &[occluder], None);
    assert!(
        prof.ends
            .iter()
            .all(|e| e.state != girth::measure::EndState::Occluded),
        "an end reads occluded: {:?}",
        prof.ends
    );
    let solid = MeasuredSolid::from_profile(&prof);
    let n = side_resting(&prof, &solid, &depth, &cam, &open.gravity_cam);
    // The grasp the gates would return without the side test: the first of the open plan's
    // that every other gate passes.
    let first = open.grasps.iter().position(|gr| {
        girth::grasp::pads::predict(&prof, &depth, &cam, &g, &gr.clearance, &opts.score)
            .with_gravity(&gr.clearance.hand, &prof.centroid(), &open.gravity_cam)
            .drop_for(gr.scored.candidate.section, prof.shape)
            .is_none()
    });
    (gated, open, n, first)
}

/// The judge's world of [`side_scene`]: the cylinder (0.4 kg), the table, the box fixed.
fn side_world(over: bool) -> (Object, Environment) {
    use crate::grasp_common::TABLE_Z;
    let (obj, mut env) = end_world(true);
    env.others.clear();
    let top = TABLE_Z - 0.06;
    let (c, h) = if over {
        (
            Point3::new(-0.30, 0.04, top - 0.01),
            Vector3::new(0.03, 0.04, 0.01),
        )
    } else {
        (
            Point3::new(-0.30, 0.072, (top - 0.02 + TABLE_Z) / 2.0),
            Vector3::new(0.03, 0.04, 0.04),
        )
    };
    env.others.push(fixed_box(c, h));
    (obj, env)
}

#[test]
fn a_box_lying_over_the_side_pins_and_one_standing_beside_it_does_not() {
    // Both ends seen, so only the side test can tell. The box lying over the cylinder's side:
    // the depth outside the outline jumps to its top, 20 mm above the cylinder's, over the
    // footprint: pinned, every grasp refused; the judge (the box fixed, as the generated
    // scenes' neighbours are) drops the grasp the planner would return without the side test,
    // and holds it with the box gone. The box standing 2 mm beside the cylinder, as high: its points
    // project outside the footprint, nothing refused as pinned, and the judge holds the
    // planner's grasp with the box there.
    use girth::grasp::pads::SIDE_PIN_MIN_POINTS;
    let (gated, open, n, first) = side_scene(true);
    assert!(
        n >= SIDE_PIN_MIN_POINTS,
        "lying over the side: {n} resting points"
    );
    assert!(gated.rejected.pinned > 0, "{:?}", gated.rejected);
    assert!(gated.grasps.is_empty(), "{:?}", gated.rejected);
    let (obj, env) = side_world(true);
    let top = &open.grasps[first.expect("a grasp the other gates pass")];
    let r = held_planned(top, &obj, &env);
    assert!(!r.success, "the pinned cylinder held: {}", r.stage.name());
    let mut alone = env.clone();
    alone.others.clear();
    let r = held_planned(top, &obj, &alone);
    assert!(r.success, "without the box: {}", r.stage.name());

    let (gated, _, n, _) = side_scene(false);
    assert!(
        n < SIDE_PIN_MIN_POINTS,
        "standing beside: {n} resting points"
    );
    assert_eq!(gated.rejected.pinned, 0, "{:?}", gated.rejected);
    let (obj, env) = side_world(false);
    let top = &gated.grasps[0];
    let r = held_planned(top, &obj, &env);
    assert!(r.success, "beside the standing box: {}", r.stage.name());
}

#[test]
fn the_depth_maps_lean_at_a_seen_contact_is_the_surfaces() {
    // The lying Ø60 mm cylinder's rendered depth map, the pads' contacts 16 mm and 7.25 mm
    // above its axis (the tips of a hand raised 24.75 mm and 16 mm): the plane fitted to the
    // depth points within 4 mm of each contact leans as the cylinder's surface there, 32.2° and
    // 14.0° from the closing axis. Tolerance 3°: the arc within 4 mm of the contact spans
    // ±7.6°, whose plane's normal would be the contact's by symmetry, but the depth map samples
    // it unevenly: its pixels per millimetre of arc grow with the sine of the elevation from the
    // equator (3.3× across the patch at 14°, 1.6× at 32°), which tilts the fit towards the
    // camera by up to about 2.5°.
    use girth::grasp::pads::surface_leans;
    let g = franka();
    let c = case();
    let r = c.render();
    let (profile, solid) = measured_case();
    let opts = ScoreOptions::default();
    for (raise, lean_deg) in [(0.02475, 32.2), (0.016, 14.0)] {
        let pose = top_down(raise);
        let p = predicted_at(&solid, &profile, &g, &pose, &opts);
        let leans = surface_leans(&r.depth, &c.camera, &pose.hand_cam, &p.pads);
        for l in leans {
            assert!(
                (l.to_degrees() - lean_deg).abs() < 3.0,
                "raise {raise}: {:.1}° against {lean_deg}°",
                l.to_degrees()
            );
        }
    }
}

/// A 116 g box of half extents `half` standing on the table (the background plane, gravity
/// along the view) on the standard camera's axis: its centre and pose, the profile girth
/// measures from its render, and the judge's box and table.
struct TeaBox {
    centre: Point3<f64>,
    pose: Isometry3<f64>,
    profile: Profile,
    obj: Object,
    env: Environment,
}

fn tea_box_on_table(half: Vector3<f64>) -> TeaBox {
    use crate::measure_ends::Cuboid;
    use girth::testing::analytic::{BACKGROUND_M, render};
    let centre = Point3::new(0.0, 0.0, BACKGROUND_M - half.z);
    let b = Cuboid {
        pose: Isometry3::translation(centre.x, centre.y, centre.z),
        half,
    };
    let r = render(&b, &standard_camera(), 1280, 720, Some(BACKGROUND_M));
    let profile = measure(
        &r.mask,
        &r.depth,
        &standard_camera(),
        &MeasureOptions::default(),
    )
    .unwrap();
    let half_f32 = [half.x as f32, half.y as f32, half.z as f32];
    TeaBox {
        centre,
        pose: b.pose,
        profile,
        obj: box_object(b.pose, half_f32, 0.116, "tea_box"),
        env: table_at(BACKGROUND_M),
    }
}

/// A tea box (129 × 77 × 64 mm, as the generated scenes' `tea_box_1` of seed 5600) on the
/// table (the background plane, gravity along the view), seen from above: standing on its end
/// the camera sees only its 77 × 64 mm top, lying flat its 129 × 77 mm face; either way its
/// depth along the view is not seen. The measured box takes it from the support
/// (`CuboidFit::unseen_extent_m`), so the measured centre of mass lies within 5 mm of the
/// box's centre (before, the unseen depth was the largest seen extent, 77 mm of the standing
/// box's 129, and on the scene the centre of mass lay 30 mm off; now 2 mm). Top-down grasps
/// across the 64 mm side, the pads on the top 17.5 mm and 0–30 mm along the box: the predicted
/// distance from the centre of mass to the contact line is the judge's (`sim::hold`'s object,
/// its centre of mass and the pads' contacts at the end of closing, the same box) within
/// 5 mm (the centre's 5 mm; the contacts lie on the flat faces, exact). The judge holds all of
/// them, the standing box's too, 55–63 mm off: a 116 g box turns little in the pads, so the
/// 40 mm `com_off` refuses grasps of it that hold (README, Grasps that hold). The weight's lever
/// arm about the contact line (`PadPrediction::com_arm_m`, gravity along the view) is the offset
/// along the box within 5 mm.
#[test]
fn a_box_s_unseen_depth_from_the_support_puts_its_centre_of_mass_where_the_judge_has_it() {
    use girth::testing::analytic::BACKGROUND_M;
    let g = franka();
    let opts = ScoreOptions::default();
    for (name, half) in [
        ("standing", Vector3::new(0.0385, 0.032, 0.0645)),
        ("lying", Vector3::new(0.0645, 0.032, 0.0385)),
    ] {
        let TeaBox {
            centre,
            pose: box_pose,
            profile,
            obj,
            env,
        } = tea_box_on_table(half);
        assert_eq!(profile.shape, girth::measure::ShapeModel::Box, "{name}");
        let com = Point3::from(profile.centroid_m);
        assert!(
            (com - centre).norm() < 0.005,
            "{name}: centre of mass {com} against {centre}"
        );
        let solid = MeasuredSolid::from_profile(&profile);
        let top = BACKGROUND_M - 2.0 * half.z;
        for dx in [0.0, 0.015, 0.03] {
            let pose = GraspPose {
                hand_cam: Isometry3::translation(dx, 0.0, top + 0.009),
                opening_m: 2.0 * half.y + 0.01,
            };
            let p = predicted_at(&solid, &profile, &g, &pose, &opts);
            assert!(p.both_touch(), "{name} {dx}: {p:?}");
            // The judge's: its object's centre of mass from the line through the pads'
            // contacts (the hand's y axis through the pad centres at the top + 9 mm).
            let c = box_pose * obj.com_local_m;
            let judge = ((c.x - dx).powi(2) + (c.z - (top + 0.009)).powi(2)).sqrt();
            assert!(
                (p.com_line_m - judge).abs() < 0.005,
                "{name} {dx}: {} m against the judge's {judge} m",
                p.com_line_m
            );
            // The weight's lever arm about the contact line under gravity (along the view):
            // the offset along the box, the depth below the line pulling along the pads.
            let arm = p
                .with_gravity(&pose.hand_cam, &com, &Vector3::z_axis())
                .com_arm_m;
            assert!((arm - dx).abs() < 0.005, "{name} {dx}: arm {arm} m");
            let held = sim::hold(&pose, &g, &obj, &env, &HoldParams::default()).unwrap();
            eprintln!(
                "{name} box, {dx} m along: predicted {:?} ({:.1} mm, the judge's {:.1}), judge {}",
                p.drop(),
                p.com_line_m * 1e3,
                judge * 1e3,
                held.stage.name()
            );
            assert!(held.success, "{name} {dx}: {}", held.stage.name());
        }
    }
}

/// The 40 mm `com_off` is a distance, not a moment, and costs holds on light objects: a 100 mm
/// tall tea box (77 × 64 mm, 116 g) standing on the table, gripped from above across its 64 mm
/// side with the pads on its top 17.5 mm, has its measured centre of mass 41 mm below the
/// contact line and straight below it (arm under gravity under 5 mm, the measured centre's
/// error): girth refuses it as `com_off`, and the judge holds it. The test keeps both facts, so
/// a change to the rule shows here (a band that kept such grasps admitted 4 drops on held-out
/// seeds; README, Grasps that hold).
#[test]
fn a_centre_of_mass_41_mm_straight_below_the_contact_line_is_refused_though_it_holds() {
    use girth::grasp::pads::{COM_OFF_M, Drop};
    use girth::testing::analytic::BACKGROUND_M;
    let g = franka();
    let opts = ScoreOptions::default();
    let half = Vector3::new(0.0385, 0.032, 0.05);
    let TeaBox {
        profile, obj, env, ..
    } = tea_box_on_table(half);
    let solid = MeasuredSolid::from_profile(&profile);
    let top = BACKGROUND_M - 2.0 * half.z;
    let pose = GraspPose {
        hand_cam: Isometry3::translation(0.0, 0.0, top + 0.009),
        opening_m: 2.0 * half.y + 0.01,
    };
    let p = predicted_at(&solid, &profile, &g, &pose, &opts).with_gravity(
        &pose.hand_cam,
        &profile.centroid(),
        &Vector3::z_axis(),
    );
    assert!(
        p.com_line_m > COM_OFF_M && p.com_line_m < COM_OFF_M + 0.01,
        "standing box: {} m off the line",
        p.com_line_m
    );
    assert!(p.com_arm_m < 0.005, "{p:?}");
    assert_eq!(p.drop(), Some(Drop::ComOff), "{p:?}");
    let held = sim::hold(&pose, &g, &obj, &env, &HoldParams::default()).unwrap();
    assert!(held.success, "standing box: {}", held.stage.name());
}

/// A Ø60 × 300 mm cylinder lying along the image's x on the table over x ∈ [−0.30, 0.0], its
/// +x half under a shelf: a 20 mm thick box over x ∈ [−0.15, 0.03] whose underside is 60 mm
/// above the cylinder's top (its seen surface 80 mm above, past [`PIN_MAX_M`]: it pins
/// nothing). The camera straight above the origin sees the cylinder up to x ≈ −0.166. The
/// rendered depth, the profile measured from it, and the plans with the pad gates, with and
/// without the hidden centre of mass ([`ScoreOptions::hidden_com`]).
fn shelf_scene() -> (
    girth::io::DepthMap,
    girth::camera::Camera,
    Profile,
    girth::grasp::plan::Plan,
    girth::grasp::plan::Plan,
) {
    use crate::grasp_common::*;
    let obj = Revolution::lying(-0.30, 0.0, 0.0, cylinder_r30, 0.03);
    let top = TABLE_Z - 0.06;
    let shelf = Cuboid {
        min: [-0.15, -0.05, top - 0.08],
        max: [0.03, 0.05, top - 0.06],
    };
    let cam = camera();
    let (depth, mask) = render(&cam, &obj, &[shelf]);
    let prof = measure(&mask, &depth, &cam, &MeasureOptions::default()).unwrap();
    let g = franka();
    let input = lone_input(&prof, &depth, &cam, &g, Some(&mask));
    let mut opts = PlanOptions::default();
    let with = plan(&input, &opts).unwrap();
    opts.score.hidden_com = false;
    let without = plan(&input, &opts).unwrap();
    (depth, cam, prof, with, without)
}

/// The judge's world of [`shelf_scene`]: a 0.8 kg cylinder `len` long from x = −0.30, the
/// table, the shelf fixed.
fn shelf_world(len: f64) -> (Object, Environment) {
    use crate::grasp_common::TABLE_Z;
    let obj = cylinder_along_x(-0.30, TABLE_Z - 0.03, 0.06, len, 0.8 * len / 0.30);
    let mut env = table_at(TABLE_Z);
    let top = TABLE_Z - 0.06;
    env.others.push(fixed_box(
        Point3::new(-0.06, 0.0, top - 0.07),
        Vector3::new(0.09, 0.05, 0.01),
    ));
    (obj, env)
}

#[test]
fn an_end_hidden_under_a_shelf_may_carry_the_centre_of_mass_and_the_grasp_that_ignores_it_drops() {
    // The end under the shelf reads occluded; the object may go on unseen until the table
    // shows beyond the shelf: its far edge's ray meets the cylinder's top height at
    // x = 0.03 · 0.64 / 0.58 ≈ 0.033, so the reach from the measured end is at least the true
    // hidden part (to x = 0) and at most the way to there (each ± a 2 mm step of the walk). The grasps within 40 mm of
    // the measured centre of mass (the seen part's, x ≈ −0.233) are then more than 40 mm from
    // the one the hidden part allows: refused, and girth returns none. Without that gate it
    // returns one by the seen part's centre, 70–110 mm from the true centre of mass (−0.15),
    // which the judge drops; the same grasp holds on a cylinder that ends where the seen part
    // does, so the hidden part's weight is what drops it. (Measured: the end at −0.178, the
    // reach 212 mm, the allowed centre of mass at −0.133 against the seen part's −0.239; 14
    // grasps refused as com_off; without the gate the top-1 at −0.239 `dropped_lift`.)
    use girth::grasp::unseen::{STEP_M, hidden_reach, possible_centres_of_mass};
    use girth::measure::EndState;
    let (depth, cam, prof, with, without) = shelf_scene();
    let occluded: Vec<_> = prof
        .ends
        .iter()
        .filter(|e| e.state == EndState::Occluded)
        .collect();
    assert_eq!(occluded.len(), 1, "{:?}", prof.ends);
    let end_x = occluded[0].point_m[0];
    // The measured end lies where the skeleton ends, within 15 mm of the silhouette's.
    assert!(
        end_x < -0.16 && end_x > -0.181,
        "the seen end at x = {end_x}"
    );
    let reach = hidden_reach(&prof, &depth, &cam, None);
    assert_eq!(reach.len(), 1);
    let r = reach[0].reach_m;
    let far = 0.03 * 0.64 / 0.58;
    assert!(
        r >= -end_x - STEP_M && r <= far - end_x + 2.0 * STEP_M,
        "reach {r} from the end at {end_x}"
    );
    let coms = possible_centres_of_mass(&prof, &depth, &cam);
    assert_eq!(coms.len(), 1);
    assert!(
        coms[0].x > -0.15,
        "the hidden part's centre of mass {:?}",
        coms[0]
    );

    assert!(with.grasps.is_empty(), "kept {:?}", with.grasps.len());
    assert!(with.rejected.com_off > 0, "{:?}", with.rejected);
    let top = without
        .grasps
        .first()
        .expect("a grasp without the hidden centre of mass");
    let mid = top.json().contacts_m.iter().map(|p| p[0]).sum::<f64>() / 2.0;
    assert!(
        (mid - prof.centroid().x).abs() < 0.04 && (mid + 0.15).abs() > 0.07,
        "the ungated grasp at x = {mid}"
    );
    let (obj, env) = shelf_world(0.30);
    let held = held_planned(top, &obj, &env);
    assert!(
        !held.success,
        "held with the hidden part: {}",
        held.stage.name()
    );
    let (obj, env) = shelf_world(end_x + 0.30);
    let held = held_planned(top, &obj, &env);
    assert!(
        held.success,
        "without the hidden part: {}",
        held.stage.name()
    );
}

#[test]
fn a_lift_against_gravity_runs_into_a_neighbour_only_where_it_leans_over_the_object() {
    // The Ø60 mm cylinder lying on the table along x, the box of the side test standing 2 mm
    // beside its flank (y from 32 mm), 20 mm taller. Gravity along the view: the box stands
    // beside the cylinder, and none of its seen points lies over the cylinder along gravity.
    // Gravity tilted 30° towards −y (a camera looking down at a slant across the pair, the
    // box on the uphill side): the box's top and its face towards the cylinder now lean over
    // the cylinder's flank (a line from the box's top edge along that gravity passes 5 mm inside
    // the cylinder 40 mm below), so the lift against gravity runs into the box: pinned. Tilted
    // 30° the other way, the lift moves the cylinder away from the box: nothing over it. A box
    // lying over the flank (the side test's) is over it with gravity along the view.
    use crate::grasp_common::*;
    use girth::grasp::lift::{LIFT_M, lift_path, revolution_samples};
    use nalgebra::Unit;
    let obj = Revolution::lying(-0.35, -0.10, 0.0, cylinder_r30, 0.03);
    let top = TABLE_Z - 0.06;
    let beside = Cuboid {
        min: [-0.33, 0.032, top - 0.02],
        max: [-0.27, 0.112, TABLE_Z],
    };
    let over = Cuboid {
        min: [-0.33, 0.0, top - 0.02],
        max: [-0.27, 0.08, top],
    };
    let cam = camera();
    let count = |b: &Cuboid, g: Vector3<f64>| {
        let (depth, mask) = render(&cam, &obj, std::slice::from_ref(b));
        let prof = measure(&mask, &depth, &cam, &MeasureOptions::default()).unwrap();
        let samples = revolution_samples(&prof);
        assert!(!samples.is_empty());
        lift_path(
            &samples,
            &depth,
            &cam,
            &Unit::new_normalize(g),
            &mask,
            &[],
            LIFT_M,
        )
        .blocked
    };
    let (s, c) = (30f64.to_radians().sin(), 30f64.to_radians().cos());
    let down = count(&beside, Vector3::z());
    let uphill = count(&beside, Vector3::new(0.0, -s, c));
    let downhill = count(&beside, Vector3::new(0.0, s, c));
    let lying = count(&over, Vector3::z());
    assert_eq!(down, 0, "beside, gravity along the view");
    assert_eq!(downhill, 0, "beside, gravity tilted away from the box");
    // Tilted towards the box: the strip of its top and near face over the cylinder along that
    // gravity, about 20 mm wide across the box's 60 mm (1 218 points of every second pixel each
    // way measured; at least half).
    assert!(
        uphill >= 600,
        "beside, gravity tilted towards the box: {uphill}"
    );
    // Lying over the flank, the box hides the cylinder's middle, and the measured solid reaches
    // under the box only the end's carry past its last section (0.3 of the diameter, 18 mm):
    // 134 points of every second pixel each way measured; at least half, far above the gate's
    // three.
    assert!(lying >= 67, "lying over the flank: {lying}");
}

#[test]
fn the_lift_the_planner_clears_is_the_hold_tests() {
    assert_eq!(girth::grasp::lift::LIFT_M, HoldParams::default().lift_m);
}
