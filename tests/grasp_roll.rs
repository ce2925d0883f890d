//! Rolled grasps beside a wall and raised grasps on a thin rod, on analytic scenes.

use crate::grasp_common::*;
use girth::collide::CollideOptions;
use girth::grasp::approach::approach_poses;
use girth::grasp::candidate::Section;
use girth::grasp::plan::{PlanOptions, plan_in_scene};
use nalgebra::{Point3, Vector3};

/// Segments 120 mm / 25 = 4.8 mm apart.
const N: usize = 25;

fn opts(roll: bool, raise: bool) -> PlanOptions {
    PlanOptions {
        collide: CollideOptions {
            roll,
            raise,
            ..Default::default()
        },
        ..geometry_opts()
    }
}

/// The 30 mm cylinder (axis along x at y = 0, z = 0.67 m) and a 150 mm tall wall parallel to
/// its axis on the +y side, its inner face at y = 47 mm. The franka-like hand opened to
/// 60 + 10 mm has its +y finger at y ∈ [35, 45] mm (free) and its palm out to y = 50 mm at
/// z ∈ [0.61, 0.63] m (in the wall). Turning the approach about the closing axis (y) leaves
/// the palm's y extent as it is, so only a roll about the axis can clear the wall.
fn wall_scene() -> (
    girth::camera::Camera,
    girth::io::DepthMap,
    girth::io::Mask,
    girth::measure::Profile,
) {
    let wall = Cuboid {
        min: [-0.2, 0.047, TABLE_Z - 0.15],
        max: [0.2, 0.067, TABLE_Z],
    };
    seen(&cylinder(), &[wall], N)
}

#[test]
fn a_cylinder_beside_a_tall_wall_is_grasped_rolled_away_from_it() {
    let (cam, depth, mask, prof) = wall_scene();
    let g = franka_like();
    let o = opts(true, true);
    let scene = depth_scene(
        &lone_input(&prof, &depth, &cam, &g, Some(&mask)),
        &o.scene,
        &o.collide,
    );
    let p = plan_in_scene(&lone_input(&prof, &depth, &cam, &g, None), &scene, &o).unwrap();
    assert!(!p.grasps.is_empty(), "{:?}", p.rejected);
    for gr in &p.grasps {
        let cl = &gr.clearance;
        let c = &gr.scored.candidate;
        assert_ne!(cl.roll_deg, 0.0);
        // The palm (behind the TCP, along −approach) leans away from the wall.
        assert!(-cl.approach.y < 0.0, "approach {:?}", cl.approach);
        assert!(cl.approach.angle(&c.view).to_degrees() <= 60.0 + 1e-9);
        assert!(!scene.gripper_collides(&g, &cl.hand, cl.opening_m, o.collide.approach_m));
        // The grasp as held is the rolled one: contacts r = 30 mm from the axis along the hand's
        // +y, antipodal normals, the closing axis still ⟂ the object's axis (x); the JSON says so.
        let y = cl.hand.rotation * Vector3::y();
        assert!((c.closing.into_inner() - y).norm() < 1e-9);
        assert!(c.closing.x.abs() < 1e-9);
        for k in 0..2 {
            let d = c.contacts_m[k] - c.centre_m;
            assert!((d.norm() - 0.03).abs() < 1e-12);
            let px = cam.project(&c.contacts_m[k]).unwrap();
            assert!((px.x - c.contacts_px[k][0]).abs() + (px.y - c.contacts_px[k][1]).abs() < 1e-9);
        }
        assert!((c.contacts_m[0] - c.contacts_m[1]).normalize().dot(&y) > 1.0 - 1e-12);
        // The cylinder's lifted boundary normals are ±u and roll with it (f32 depths aside).
        assert!(c.normals[0].dot(&c.closing) > 1.0 - 1e-6);
        assert!(c.normals[1].dot(&c.closing) < -1.0 + 1e-6);
        let j = gr.json();
        let jc = Point3::from(j.contacts_m[0]);
        assert!((jc - c.contacts_m[0]).norm() < 1e-12);
        assert_eq!(j.approach, [cl.approach.x, cl.approach.y, cl.approach.z]);
        // Least tilt: every pose tried before it, tilted less, collides.
        let tilt = cl.approach.angle(&c.view);
        let orig = p
            .candidates
            .iter()
            .find(|k| k.segment_index == c.segment_index)
            .unwrap();
        for (roll, turn) in approach_poses(orig, &cam, &o.collide) {
            let rc = orig.rolled(roll.to_radians(), &cam);
            let a = rc.approach_turned(turn.to_radians());
            if a.angle(&orig.view) < tilt - 1e-9 {
                assert!(
                    scene.gripper_collides(
                        &g,
                        &rc.hand_pose(&a),
                        cl.opening_m,
                        o.collide.approach_m
                    ),
                    "a less tilted free pose: roll {roll}, turn {turn}"
                );
            }
        }
    }
    // Without rolls no grasp is found: every candidate collides.
    let p0 = plan_in_scene(
        &lone_input(&prof, &depth, &cam, &g, None),
        &scene,
        &opts(false, true),
    )
    .unwrap();
    assert!(p0.grasps.is_empty());
    assert_eq!(p0.rejected.collision, p.ranked.len());
}

fn rod_r6(_: f64) -> f64 {
    0.006
}

#[test]
fn a_thin_rod_is_held_with_the_tcp_raised_within_the_pad_margin() {
    // A 6 mm radius rod on the table: axis 6 mm up, but the franka-like tips reach 10 mm (half
    // the 20 mm pad) past the TCP, 4 mm into the table. The default margin (a quarter of the pad
    // height) allows a raise of 5 mm: the 4 mm plus the 1 mm stand-off.
    let obj = Revolution::lying(-0.06, 0.06, 0.0, rod_r6, 0.006);
    let (cam, depth, mask, prof) = seen(&obj, &[], N);
    let g = franka_like();
    let o = opts(true, true);
    let scene = depth_scene(
        &lone_input(&prof, &depth, &cam, &g, Some(&mask)),
        &o.scene,
        &o.collide,
    );
    let input = lone_input(&prof, &depth, &cam, &g, None);
    let p = plan_in_scene(&input, &scene, &o).unwrap();
    assert!(!p.grasps.is_empty(), "{:?}", p.rejected);
    let pad_half = 0.01;
    for gr in &p.grasps {
        let cl = &gr.clearance;
        let c = &gr.scored.candidate;
        // Raised by the 4 mm overlap plus the 1 mm stand-off, to within the mesh's f32 rounding
        // and the exact sweep's bisection step (TOI_STEP_M, 0.05 mm), on whatever pose was free.
        assert!((cl.raise_m - 0.005).abs() < 1e-4, "raise {}", cl.raise_m);
        let tcp = cl.hand.translation.vector;
        let mid = (c.contacts_m[0].coords + c.contacts_m[1].coords) / 2.0;
        assert!((tcp - (mid - cl.approach.into_inner() * cl.raise_m)).norm() < 1e-12);
        // The contact line is inside the pad by at least the margin, 5 mm of the 20 mm pad.
        assert!(
            cl.pad_overlap_m >= 0.25 * 0.02 - 1e-4,
            "{}",
            cl.pad_overlap_m
        );
        assert!((cl.pad_overlap_m - (pad_half - cl.raise_m)).abs() < 1e-12);
        // The contacts stay on the widest chord.
        assert!((c.width_m - 0.012).abs() < 1e-12);
        assert!(!scene.gripper_collides(
            &g,
            &cl.hand,
            cl.opening_m,
            o.collide.approach_m - cl.raise_m
        ));
    }
    // A margin of 0.4 (raise at most 2 mm) leaves the tips in the table: no grasp.
    let mut strict = opts(true, true);
    strict.collide.pad_margin = 0.4;
    let p1 = plan_in_scene(&input, &scene, &strict).unwrap();
    assert!(p1.grasps.is_empty(), "{:?}", p1.grasps[0].clearance);
    assert_eq!(p1.rejected.collision, p.ranked.len());
    // Never raising, none either.
    let p0 = plan_in_scene(&input, &scene, &opts(true, false)).unwrap();
    assert!(p0.grasps.is_empty());
    assert_eq!(p0.rejected.collision, p.ranked.len());
}

fn ball_r30(x: f64) -> f64 {
    (0.03f64 * 0.03 - x * x).max(0.0).sqrt()
}

/// A 60 mm ball on the table between two 150 mm walls parallel to camera x, their inner faces at
/// y = ±55 mm: the Franka hand's 204 mm palm lies along its closing axis, so a hand closing
/// along y (the profile's grasps across the ball's x axis, rolled or turned however) meets a
/// wall; closing along x, the palm lies along the gap and its fingers are ±40 mm along x from
/// the centre, clear of both. On a ball every turn of the grasp about the approach through the
/// centre is the same grasp (`approach::SPHERE_YAWS_DEG`), so with the sphere model the planner
/// finds it, the contacts still on the ball, 60 mm apart; with the solid-of-revolution model
/// (the same profile) it may not turn them and no profile grasp is free. (No target mask: the
/// profile's grasps alone, no surface grasps, which close in 12 directions of their own.)
#[test]
fn a_ball_between_two_walls_is_grasped_with_the_palm_along_the_gap() {
    let obj = Revolution::lying(-0.03, 0.03, 0.0, ball_r30, 0.03);
    let walls = [
        Cuboid {
            min: [-0.2, 0.055, TABLE_Z - 0.15],
            max: [0.2, 0.075, TABLE_Z],
        },
        Cuboid {
            min: [-0.2, -0.075, TABLE_Z - 0.15],
            max: [0.2, -0.055, TABLE_Z],
        },
    ];
    let (cam, depth, _, mut prof) = seen(&obj, &walls, N);
    let centre = Point3::new(0.0, 0.0, TABLE_Z - 0.03);
    let g = crate::common::franka_hand();
    let o = geometry_opts();
    let mut circle = |shape| {
        prof.shape = shape;
        let input = lone_input(&prof, &depth, &cam, &g, None);
        let scene = depth_scene(&input, &o.scene, &o.collide);
        let p = plan_in_scene(&input, &scene, &o).unwrap();
        let kept: Vec<_> = p
            .grasps
            .into_iter()
            .filter(|gr| gr.scored.candidate.section == Section::Circle)
            .collect();
        (kept, scene, p.candidates)
    };
    let (unturned, _, _) = circle(girth::measure::ShapeModel::Revolution);
    assert!(unturned.is_empty(), "{:?}", unturned[0].clearance);
    let (kept, scene, cands) = circle(girth::measure::ShapeModel::Sphere);
    assert!(!kept.is_empty());
    for gr in &kept {
        let cl = &gr.clearance;
        let c = &cl.candidate;
        assert_ne!(cl.yaw_deg, 0.0);
        assert!(!scene.gripper_collides(&g, &cl.hand, cl.opening_m, o.collide.approach_m));
        assert!(cl.approach.angle(&c.view).to_degrees() <= 60.0 + 1e-6);
        // The hand's closing axis is the candidate's; the palm lies along the gap (within the
        // 30° steps: the walls leave the palm's ±102 mm no more than 30° from x).
        let y = cl.hand.rotation * Vector3::y();
        assert!((c.closing.into_inner() - y).norm() < 1e-9);
        assert!(y.x.abs() > 30f64.to_radians().cos() - 1e-9, "closing {y:?}");
        // The same grasp of the same ball: the profile's section through the centre turned
        // about the line through it, so the contacts stay on the ball (its section at the
        // candidate's place along the axis, within the segment spacing: the chord is
        // `width` wide at `|centre − c|` from the ball's centre) and antipodal along the
        // closing axis, the normals turned with them.
        let half = c.width_m / 2.0;
        for (k, q) in c.contacts_m.iter().enumerate() {
            let r = (q - centre).norm();
            let off = (c.centre_m - centre).norm();
            assert!((r - half.hypot(off)).abs() < 1e-9, "contact {k} {r} m");
            assert!(r <= 0.03 + 1e-9);
        }
        let line = (c.contacts_m[0] - c.contacts_m[1]).normalize();
        assert!(line.dot(&y) > 1.0 - 1e-12);
        // The friction angles do not change.
        let orig = cands
            .iter()
            .find(|k| k.segment_index == c.segment_index && k.section == Section::Circle)
            .unwrap();
        for k in 0..2 {
            let (a, b) = (
                c.normals[k].dot(&c.closing),
                orig.normals[k].dot(&orig.closing),
            );
            assert!((a - b).abs() < 1e-9, "normal {k}: {a} vs {b}");
        }
        assert!((c.width_m - orig.width_m).abs() < 1e-12);
    }
}
