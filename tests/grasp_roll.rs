//! Rolled grasps beside a wall and raised grasps on a thin rod, on analytic scenes.

use crate::grasp_common::*;
use girth::collide::{CollideOptions, Scene};
use girth::grasp::approach::approach_poses;
use girth::grasp::plan::{PlanInput, PlanOptions, plan_in_scene};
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
        ..Default::default()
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
    let cam = camera();
    let obj = cylinder();
    let wall = Cuboid {
        min: [-0.2, 0.047, TABLE_Z - 0.15],
        max: [0.2, 0.067, TABLE_Z],
    };
    let (depth, mask) = render(&cam, &obj, &[wall]);
    let prof = profile(&cam, &obj, N);
    (cam, depth, mask, prof)
}

#[test]
fn a_cylinder_beside_a_tall_wall_is_grasped_rolled_away_from_it() {
    let (cam, depth, mask, prof) = wall_scene();
    let g = franka_like();
    let o = opts(true, true);
    let scene = Scene::from_depth(
        &depth,
        &cam,
        &prof,
        &g,
        Some(&mask),
        &[],
        &o.scene,
        &o.collide,
    )
    .unwrap();
    let p = plan_in_scene(
        &PlanInput {
            profile: &prof,
            depth: &depth,
            camera: &cam,
            gripper: &g,
            target: None,
            container: &[],
        },
        &scene,
        &o,
    )
    .unwrap();
    assert!(!p.grasps.is_empty(), "{:?}", p.rejected);
    for gr in &p.grasps {
        let cl = &gr.clearance;
        let c = &gr.scored.candidate;
        assert_ne!(cl.roll_deg, 0.0);
        // The palm (behind the TCP, along −approach) leans away from the wall.
        assert!(-cl.approach.y < 0.0, "approach {:?}", cl.approach);
        assert!(cl.approach.angle(&c.view).to_degrees() <= 60.0 + 1e-9);
        assert!(!scene.gripper_collides(&g, &cl.hand, cl.opening_m, 0.10));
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
                    scene.gripper_collides(&g, &rc.hand_pose(&a), cl.opening_m, 0.10),
                    "a less tilted free pose: roll {roll}, turn {turn}"
                );
            }
        }
    }
    // Without rolls no grasp is found: every candidate collides.
    let p0 = plan_in_scene(
        &PlanInput {
            profile: &prof,
            depth: &depth,
            camera: &cam,
            gripper: &g,
            target: None,
            container: &[],
        },
        &scene,
        &opts(false, true),
    )
    .unwrap();
    assert!(p0.grasps.is_empty());
    assert_eq!(p0.rejected.collision, p.ranked.len());
}

fn rod_r5(_: f64) -> f64 {
    0.005
}

#[test]
fn a_thin_rod_is_held_with_the_tcp_raised_so_the_finger_tips_clear_the_table() {
    let cam = camera();
    // A 5 mm radius rod on the table: axis 5 mm up, but the franka-like tips reach 10 mm (half
    // the 20 mm pad) past the TCP, 5 mm into the table.
    let obj = Revolution::lying(-0.06, 0.06, 0.0, rod_r5, 0.005);
    let (depth, mask) = render(&cam, &obj, &[]);
    let prof = profile(&cam, &obj, N);
    let g = franka_like();
    let o = opts(true, true);
    let scene = Scene::from_depth(
        &depth,
        &cam,
        &prof,
        &g,
        Some(&mask),
        &[],
        &o.scene,
        &o.collide,
    )
    .unwrap();
    let p = plan_in_scene(
        &PlanInput {
            profile: &prof,
            depth: &depth,
            camera: &cam,
            gripper: &g,
            target: None,
            container: &[],
        },
        &scene,
        &o,
    )
    .unwrap();
    assert!(!p.grasps.is_empty(), "{:?}", p.rejected);
    let pad_half = 0.01;
    for gr in &p.grasps {
        let cl = &gr.clearance;
        let c = &gr.scored.candidate;
        // The straight approach, not rolled or turned: raising is enough.
        assert_eq!((cl.roll_deg, cl.turned_deg), (0.0, 0.0));
        // Raised by the 5 mm overlap plus the 1 mm margin, to within the mesh's f32 rounding and
        // the shape cast's tolerance (well under 0.1 mm).
        assert!((cl.raise_m - 0.006).abs() < 1e-4, "raise {}", cl.raise_m);
        let tcp = cl.hand.translation.vector;
        assert!((tcp - (c.centre_m.coords - Vector3::z() * cl.raise_m)).norm() < 1e-12);
        // The tips (TCP + 10 mm along the approach, +z here) clear the table at 0.70 m.
        assert!(tcp.z + pad_half < TABLE_Z);
        // Within the pad's half height the pads still cover the widest chord: the contacts stay.
        assert!((c.width_m - 0.01).abs() < 1e-12);
        assert!(cl.raise_m <= c.max_raise_m(pad_half, 0.5));
        assert!(!scene.gripper_collides(&g, &cl.hand, cl.opening_m, 0.10 - cl.raise_m));
    }
    // At the section centre the tips are in the table on every pose tried: without raising, none.
    let p0 = plan_in_scene(
        &PlanInput {
            profile: &prof,
            depth: &depth,
            camera: &cam,
            gripper: &g,
            target: None,
            container: &[],
        },
        &scene,
        &opts(true, false),
    )
    .unwrap();
    assert!(p0.grasps.is_empty());
    assert_eq!(p0.rejected.collision, p.ranked.len());
}
