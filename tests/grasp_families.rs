//! The candidate families of issue 10 on analytic scenes, ray-cast in closed form: a standing can
//! grasped from above across its rim, a lying box across its smaller visible extent, a pen beside
//! a neighbour 25 mm away with the fingers pre-shaped to width + clearance, and, for every kept
//! grasp of these scenes, the contact line inside the pads (never under a pad's edge).

use crate::grasp_common::*;
use girth::collide::{Scene, SceneOptions};
use girth::grasp::candidate::Section;
use girth::grasp::plan::{Plan, PlanInput, plan};
use girth::gripper::Gripper;
use girth::io::{DepthMap, Mask};
use girth::measure::{MeasureOptions, measure};
use nalgebra::{Point2, Point3, Vector3};

/// Depth and target mask of a scene of analytic solids on the table: `target(d)` and each of
/// `others` give the depth `t` of the first hit of the ray `(d₀, d₁, 1)·t`, if any.
fn render_with(
    cam: &girth::camera::Camera,
    target: impl Fn([f64; 3]) -> Option<f64>,
    boxes: &[Cuboid],
) -> (DepthMap, Mask) {
    let (w, h) = (cam.width.unwrap(), cam.height.unwrap());
    let mut depth = DepthMap::empty(w, h);
    let mut mask = Mask::new(w, h);
    for v in 0..h {
        for u in 0..w {
            let ray = cam.ray(Point2::new(f64::from(u), f64::from(v))).unwrap();
            let d = [ray.x / ray.z, ray.y / ray.z, 1.0];
            let mut best = TABLE_Z;
            for b in boxes {
                if let Some(t) = slab_entry(d, b) {
                    best = best.min(t);
                }
            }
            if let Some(t) = target(d)
                && t < best
            {
                best = t;
                mask.put_pixel(u, v, image::Luma([255]));
            }
            depth.set(u, v, best as f32);
        }
    }
    (depth, mask)
}

/// Where the ray `d·t` enters an axis-aligned box.
fn slab_entry(d: [f64; 3], b: &Cuboid) -> Option<f64> {
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    for (k, dk) in d.iter().enumerate() {
        if dk.abs() < 1e-15 {
            if 0.0 < b.min[k] || 0.0 > b.max[k] {
                return None;
            }
            continue;
        }
        let (a, c) = (b.min[k] / dk, b.max[k] / dk);
        t0 = t0.max(a.min(c));
        t1 = t1.min(a.max(c));
    }
    (t0 <= t1).then_some(t0)
}

/// A can of radius `r` standing on the table with its top at `top` (axis along the view through
/// `(cx, cy)`): its top disk, else its side wall.
fn standing_can(cx: f64, cy: f64, r: f64, top: f64) -> impl Fn([f64; 3]) -> Option<f64> {
    move |d| {
        let inside = |t: f64| (d[0] * t - cx).hypot(d[1] * t - cy) <= r;
        if inside(top) {
            return Some(top);
        }
        // The side wall: |(d₀ t − cx, d₁ t − cy)| = r, the nearer root, within the can's height.
        let (a, b, c) = (
            d[0] * d[0] + d[1] * d[1],
            -2.0 * (d[0] * cx + d[1] * cy),
            cx * cx + cy * cy - r * r,
        );
        let disc = b * b - 4.0 * a * c;
        if a < 1e-15 || disc < 0.0 {
            return None;
        }
        let t = (-b - disc.sqrt()) / (2.0 * a);
        (t > top && t <= TABLE_Z).then_some(t)
    }
}

fn plan_on(depth: &DepthMap, mask: &Mask, g: &Gripper) -> Plan {
    let cam = camera();
    let prof = measure(mask, depth, &cam, &MeasureOptions::default()).unwrap();
    plan(
        &PlanInput {
            profile: &prof,
            depth,
            camera: &cam,
            gripper: g,
            target: Some(mask),
            container: &[],
        },
        &geometry_opts(),
    )
    .unwrap()
}

/// Every kept grasp holds its contacts inside the pads: in the hand frame each contact lies on
/// the pad's face within half its width across, and along the approach within
/// `pad_h/2 − pad_margin·pad_h` of the pad centre (the default margin, 0.25: the pad's middle
/// half), measured from the hand pose and the contacts, not from the planner's own
/// `pad_overlap_m`, which must agree.
fn assert_on_the_pads(p: &Plan, g: &Gripper) {
    let [pad_w, pad_h] = g.pad_size_m;
    let margin = geometry_opts().collide.pad_margin;
    for gr in &p.grasps {
        let inv = gr.clearance.hand.inverse();
        let c = &gr.clearance.candidate;
        for (k, q) in c.contacts_m.iter().enumerate() {
            let l = inv * q;
            assert!(
                l.x.abs() <= pad_w / 2.0 + 1e-9,
                "grasp {} contact {k} {l:?} off the pad's width",
                gr.rank
            );
            assert!(
                l.z.abs() <= pad_h / 2.0 - margin * pad_h + 1e-9,
                "grasp {} contact {k} {l:?} under the pad's edge",
                gr.rank
            );
            // On the finger's side of the closing axis, where the open pad will meet it.
            let side = if k == 0 { 1.0 } else { -1.0 };
            assert!(l.y * side > 0.0, "grasp {} contact {k} {l:?}", gr.rank);
        }
        let z_mid = (inv * Point3::from((c.contacts_m[0].coords + c.contacts_m[1].coords) / 2.0)).z;
        assert!(
            (gr.clearance.pad_overlap_m - (pad_h / 2.0 - z_mid.abs())).abs() < 1e-6,
            "grasp {}: pad overlap {} vs {}",
            gr.rank,
            gr.clearance.pad_overlap_m,
            pad_h / 2.0 - z_mid.abs()
        );
    }
}

#[test]
fn a_standing_can_is_grasped_from_above_across_its_rim() {
    let cam = camera();
    // Ø60 × 100 mm standing on the table: top at 0.60 m, a little off the optical axis so the
    // view is not exactly along its axis.
    let (cx, cy, r, top) = (0.02, -0.01, 0.03, TABLE_Z - 0.10);
    let (depth, mask) = render_with(&cam, standing_can(cx, cy, r, top), &[]);
    let g = franka_like();
    let p = plan_on(&depth, &mask, &g);
    assert!(!p.grasps.is_empty(), "{:?}", p.rejected);
    let top1 = &p.grasps[0];
    let c = &top1.clearance.candidate;
    // From above: the approach within 10° of the can's axis (down, +z)...
    let tilt = top1.clearance.approach.angle(&Vector3::z()).to_degrees();
    assert!(tilt < 10.0, "tilt {tilt}°");
    // ...closing across the rim: through the axis (the visible top's centroid is the axis's
    // image: within 1.5 mm), 60 mm wide within the 3 mm the pixel sampling loses or gains, the
    // contacts on the can's wall (the outermost visible points along the closing line lie on
    // the top's edge or, on the side the camera sees, on the wall below it: within 2.5 mm of
    // the radius — the 1.5 px the extent is grown by, 1.2 mm, and the view ray's 2° lean over
    // the 30 mm between the two extreme points' depths, 1 mm — between the rim and the table)
    // and the closing line square to the axis.
    let mid = (c.contacts_m[0].coords + c.contacts_m[1].coords) / 2.0;
    assert!(
        (mid.x - cx).hypot(mid.y - cy) < 0.0015,
        "{mid:?} vs the axis at ({cx}, {cy})"
    );
    assert!((c.width_m - 2.0 * r).abs() < 0.003, "{}", c.width_m);
    for q in &c.contacts_m {
        let rad = (q.x - cx).hypot(q.y - cy);
        assert!(
            (rad - r).abs() < 0.0025,
            "contact {q:?}, {rad} from the axis"
        );
        assert!(
            q.z > top - 1e-3 && q.z < TABLE_Z,
            "contact {q:?}, rim at {top}"
        );
    }
    assert!(c.closing.z.abs() < 0.05, "{:?}", c.closing);
    // The fingers' tips reach past the rim down the side wall: the pads straddle the wall
    // below the top.
    let tip_z = top1.clearance.hand.translation.vector.z + g.pad_size_m[1] / 2.0;
    assert!(tip_z > top + 0.004, "tips at {tip_z}, rim at {top}");
    // The surface family holds it too, and a disk is no box face.
    let sections: Vec<Section> = p
        .grasps
        .iter()
        .map(|gr| gr.scored.candidate.section)
        .collect();
    assert!(sections.contains(&Section::Surface), "{sections:?}");
    assert!(!sections.contains(&Section::Box), "{sections:?}");
    assert_on_the_pads(&p, &g);
}

#[test]
fn a_lying_box_is_grasped_across_its_smallest_visible_extent() {
    let cam = camera();
    // 120 × 40 × 70 mm lying on its long side: its top face 120 mm along x and 40 mm along y,
    // rotated in the image by nothing (the 12 surface directions include both axes).
    let b = Cuboid {
        min: [-0.06, -0.02, TABLE_Z - 0.07],
        max: [0.06, 0.02, TABLE_Z],
    };
    let (depth, mask) = render_with(&cam, |d| slab_entry(d, &b), &[]);
    let g = franka_like();
    let p = plan_on(&depth, &mask, &g);
    let boxed: Vec<_> = p
        .grasps
        .iter()
        .filter(|gr| gr.scored.candidate.section == Section::Box)
        .collect();
    assert!(!boxed.is_empty(), "{:?}", p.rejected);
    // Across the 40 mm extent, never the 120 mm one (too wide for the 80 mm hand) nor a
    // diagonal: the closing axis along y within the 15° between surface directions, the width
    // 40 mm within 2 mm.
    for gr in &boxed {
        let c = &gr.clearance.candidate;
        assert!(
            c.closing.y.abs() > 15f64.to_radians().cos(),
            "{:?}",
            c.closing
        );
        assert!((c.width_m - 0.04).abs() < 0.002, "{}", c.width_m);
        // The contacts on the two 120 × 70 mm side faces (y = ±20 mm), from the top face's
        // edges (70 mm above the table) down: the surface family's at the edges, the box fit's
        // with the pads below them.
        for q in &c.contacts_m {
            assert!((q.y.abs() - 0.02).abs() < 0.002, "{q:?}");
            assert!(q.z > TABLE_Z - 0.07 - 0.002 && q.z < TABLE_Z, "{q:?}");
        }
    }
    // The box fit's grasps hold the whole pad on the side faces: the contact line at least
    // half a pad height below the top face.
    assert!(
        boxed.iter().any(|gr| gr
            .clearance
            .candidate
            .contacts_m
            .iter()
            .all(|q| q.z >= TABLE_Z - 0.07 + g.pad_size_m[1] / 2.0)),
        "{:?}",
        boxed
            .iter()
            .map(|gr| gr.clearance.candidate.contacts_m)
            .collect::<Vec<_>>()
    );
    // The best box grasp is across the middle of the face, where the weight's moment is least.
    let best = &boxed[0].clearance.candidate;
    let mid = (best.contacts_m[0].coords + best.contacts_m[1].coords) / 2.0;
    assert!(mid.x.abs() < 0.01, "{mid:?}");
    assert_on_the_pads(&p, &g);
}

#[test]
fn a_pen_beside_a_neighbour_25_mm_away_is_held_with_the_fingers_pre_shaped() {
    let cam = camera();
    // A 16 mm pen lying along x; a 30 mm tall block whose side faces it 25 mm from its surface.
    fn r8(_: f64) -> f64 {
        0.008
    }
    let pen = Revolution::lying(-0.07, 0.07, 0.0, r8, 0.008);
    let block = Cuboid {
        min: [-0.1, 0.008 + 0.025, TABLE_Z - 0.03],
        max: [0.1, 0.09, TABLE_Z],
    };
    let (depth, mask) = render(&cam, &pen, &[block]);
    let prof = profile(&cam, &pen, 25);
    let g = franka_like();
    let input = PlanInput {
        profile: &prof,
        depth: &depth,
        camera: &cam,
        gripper: &g,
        target: Some(&mask),
        container: &[],
    };
    let opts = geometry_opts();
    let p = plan(&input, &opts).unwrap();
    assert!(!p.grasps.is_empty(), "{:?}", p.rejected);
    let scene = Scene::from_depth(
        &depth,
        &cam,
        &prof,
        &g,
        Some(&mask),
        &[],
        &SceneOptions::default(),
        &opts.collide,
    )
    .unwrap();
    for gr in &p.grasps {
        let c = &gr.clearance.candidate;
        let cl = &gr.clearance;
        // Pre-shaped to the width plus the 10 mm clearance: 26 mm, not the 80 mm maximum.
        assert!(
            (cl.opening_m - (c.width_m + opts.collide.clearance_m)).abs() < 1e-9,
            "{} vs {}",
            cl.opening_m,
            c.width_m
        );
        // 16 mm: the circle's exactly, the surface's within the 1.5 mm its pixel sampling loses.
        assert!((c.width_m - 0.016).abs() < 0.0015, "{}", c.width_m);
        // The same pose fully open puts finger 0 (inner face 40 mm from the axis) into the
        // block 33 mm from it: the pre-shape is what makes the grasp possible.
        let free_at =
            |w: f64| !scene.gripper_collides(&g, &cl.hand, w, opts.collide.approach_m - cl.raise_m);
        assert!(free_at(cl.opening_m));
        assert!(!free_at(g.max_width_m), "grasp {} free fully open", gr.rank);
    }
    // Held across the pen (closing along y) from above.
    let top1 = &p.grasps[0].clearance;
    assert!(
        top1.candidate.closing.y.abs() > 0.95,
        "{:?}",
        top1.candidate.closing
    );
    assert_on_the_pads(&p, &g);
}

#[test]
fn no_grasp_has_the_object_under_a_pads_edge_when_the_tips_must_clear_the_table() {
    // A 14 mm rod on the table: with the contact line at the 20 mm pads' centre their tips
    // reach 10 mm below its axis, 3 mm into the table, so a grasp must be raised (by 4 mm: the
    // 3 mm and the 1 mm margin), and the raise must stop inside the pad's middle half (the
    // default margin, at most 5 mm), never at its edge.
    fn r7(_: f64) -> f64 {
        0.007
    }
    let cam = camera();
    let rod = Revolution::lying(-0.06, 0.06, 0.0, r7, 0.007);
    let (depth, mask) = render(&cam, &rod, &[]);
    let prof = profile(&cam, &rod, 25);
    let g = franka_like();
    let p = plan_alone(&prof, &depth, &cam, &g, &mask);
    assert!(!p.grasps.is_empty(), "{:?}", p.rejected);
    assert!(p.grasps.iter().any(|gr| gr.clearance.raise_m > 0.003));
    assert_on_the_pads(&p, &g);
}
