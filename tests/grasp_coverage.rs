//! The gravity family (`grasp::candidate::gravity_candidates`): surface grasps approached along
//! the support's normal, tried only where the view's families found nothing free. On analytic
//! scenes, ray-cast in closed form through a camera tilted from the vertical: a standing can,
//! alone or in a slot between two walls 12 mm from it, whose top and side wall seen along the
//! camera ray are wider than the can in the directions it leans in the image, and which along
//! gravity is its own circle; and the planner tries the family only when asked for
//! (`PlanOptions::gravity_family`) and only where no other family has a free grasp.

use std::path::PathBuf;

use girth::camera::Camera;
use girth::container::ContainerBox;
use girth::grasp::candidate::{
    GRAVITY_INDEX_BASE, SURFACE_DIRECTIONS, gravity_candidates, surface_candidates,
};
use girth::gripper::{Gripper, UrdfOptions};
use girth::io::{DepthMap, Mask};
use girth::testing::analytic::{Cylinder, Shape};
use nalgebra::{Isometry3, Point2, Point3, Translation3, Unit, UnitQuaternion, Vector3};

fn franka() -> Gripper {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("grippers")
        .join("franka_hand.urdf");
    Gripper::from_urdf(&path, &UrdfOptions::default()).unwrap()
}

fn camera() -> Camera {
    Camera::pinhole(920.0, 920.0, 639.5, 359.5)
        .unwrap()
        .with_size(1280, 720)
}

/// The can's radius, metres.
const R: f64 = 0.03;
/// The gap between the can and each wall, metres.
const GAP: f64 = 0.012;

struct World {
    /// Down, camera frame.
    g: Unit<Vector3<f64>>,
    /// The table point under the can's axis.
    q: Point3<f64>,
    can: Cylinder,
    walls: Vec<ContainerBox>,
}

/// The camera tilted `tilt_deg` from the vertical; the table 0.75 m from it along its optical
/// axis; a can `h` tall on it there, its axis along gravity; two walls (20 mm thick, 200 mm
/// long along the slot, as tall as the can) `gap` from it at ±x.
fn world_with(tilt_deg: f64, h: f64, gap: f64) -> World {
    world_of_radius(tilt_deg, h, gap, R)
}

/// [`world_with`] with a can of radius `radius`, metres.
fn world_of_radius(tilt_deg: f64, h: f64, gap: f64, radius: f64) -> World {
    let t = tilt_deg.to_radians();
    let g = Unit::new_normalize(Vector3::new(0.0, t.sin(), t.cos()));
    let q = Point3::new(0.0, 0.0, 0.75);
    let centre = q - g.into_inner() * (h / 2.0);
    let can = Cylinder {
        centre,
        axis: g,
        radius_m: radius,
        length_m: h,
    };
    // The box frame: x across the slot, y along it (horizontal), z up.
    let x = Vector3::x();
    let up = -g.into_inner();
    let along = up.cross(&x);
    let rot = UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(
        nalgebra::Matrix3::from_columns(&[x, along, up]),
    ));
    let walls = [-1.0, 1.0]
        .iter()
        .map(|s| ContainerBox {
            pose: Isometry3::from_parts(
                Translation3::from(centre.coords + x * (s * (radius + gap + 0.01))),
                rot,
            ),
            half_extents_m: [0.01, 0.10, h / 2.0],
        })
        .collect();
    World { g, q, can, walls }
}

/// Where the unit ray `t d` enters a box, if it does.
fn box_entry(d: &Vector3<f64>, b: &ContainerBox) -> Option<f64> {
    let inv = b.pose.inverse();
    let o = inv * Point3::origin();
    let dl = inv.rotation * d;
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    for k in 0..3 {
        let (lo, hi) = (-b.half_extents_m[k], b.half_extents_m[k]);
        if dl[k].abs() < 1e-15 {
            if o[k] < lo || o[k] > hi {
                return None;
            }
            continue;
        }
        let (a, c) = ((lo - o[k]) / dl[k], (hi - o[k]) / dl[k]);
        t0 = t0.max(a.min(c));
        t1 = t1.min(a.max(c));
    }
    (t0 <= t1).then_some(t0)
}

/// Exact depth and the can's mask.
fn render(cam: &Camera, w: &World) -> (DepthMap, Mask) {
    let (wd, ht) = (cam.width.unwrap(), cam.height.unwrap());
    let mut depth = DepthMap::empty(wd, ht);
    let mut mask = Mask::new(wd, ht);
    for v in 0..ht {
        for u in 0..wd {
            let d = cam.ray(Point2::new(f64::from(u), f64::from(v))).unwrap();
            let d = d.normalize();
            let mut best = w.q.coords.dot(&w.g) / d.dot(&w.g);
            for b in &w.walls {
                if let Some(t) = box_entry(&d, b) {
                    best = best.min(t);
                }
            }
            if let Some(t) = w.can.intersect(&d)
                && t < best
            {
                best = t;
                mask.put_pixel(u, v, image::Luma([255]));
            }
            depth.set(u, v, (best * d.z) as f32);
        }
    }
    (depth, mask)
}

#[test]
fn along_gravity_every_closing_direction_measures_a_standing_cans_diameter() {
    let cam = camera();
    let g = franka();
    for (tilt, h, walls) in [(25.0, 0.06, false), (35.0, 0.10, false), (45.0, 0.08, true)] {
        let mut w = world_with(tilt, h, GAP);
        if !walls {
            w.walls.clear();
        }
        let (depth, mask) = render(&cam, &w);
        let grav = gravity_candidates(&mask, &depth, &cam, g.pad_size_m, &w.g);
        let view = surface_candidates(&mask, &depth, &cam, g.pad_size_m[0]);
        // Every direction, and each a half pad lower where the seen side wall reaches a pad
        // height below the rim (here always: the seen wall is 40–100 mm tall).
        assert_eq!(grav.len(), 2 * SURFACE_DIRECTIONS, "tilt {tilt}");
        for c in &grav {
            assert!(
                c.segment_index <= GRAVITY_INDEX_BASE
                    && c.segment_index > GRAVITY_INDEX_BASE - 2 * SURFACE_DIRECTIONS
            );
            // The 60 mm diameter within the 1.5 px (1.1–1.3 mm at 0.66–0.78 m) each extreme
            // point's pixel may misplace, on each side.
            assert!(
                (c.width_m - 2.0 * R).abs() < 0.0025,
                "tilt {tilt}: {}",
                c.width_m
            );
            assert!(c.approach.angle(&w.g) < 1e-9);
            assert!(c.closing.dot(&w.g).abs() < 1e-9);
            // Each pad's plane (through its contact, across the closing axis) touches the can:
            // the contact lies the radius from the axis along the closing axis (to the pixel
            // error), within half a pad width of it across (the band the width was measured
            // in), and between the can's top and the table.
            for (k, q) in c.contacts_m.iter().enumerate() {
                let rel = q - w.can.centre;
                let along = rel.dot(&w.g);
                let out = rel.dot(&c.closing) * if k == 0 { 1.0 } else { -1.0 };
                let across = rel.dot(&c.axis);
                assert!((out - R).abs() < 0.0025, "tilt {tilt}: {out}");
                assert!(
                    across.abs() <= g.pad_size_m[0] / 2.0,
                    "tilt {tilt}: {across}"
                );
                assert!(along.abs() <= h / 2.0 + 0.002, "tilt {tilt}: {along}");
            }
        }
        // The lower twins: half a pad height below the upper ones, the same width.
        for (a, b) in grav.iter().zip(&grav[SURFACE_DIRECTIONS..]) {
            let d = b.centre_m - a.centre_m;
            assert!((d - w.g.into_inner() * (g.pad_size_m[1] / 2.0)).norm() < 1e-9);
            assert_eq!(a.width_m, b.width_m);
        }
        // The highest contacts are on the rim, to the 2 mm its pixels leave between the rim and
        // the extreme points.
        let rim = w.can.centre - w.g.into_inner() * (h / 2.0);
        let highest = grav
            .iter()
            .map(|c| (c.centre_m - rim).dot(&w.g))
            .fold(f64::INFINITY, f64::min);
        assert!(highest.abs() < 0.002, "tilt {tilt}: {highest}");
        // Along the camera ray the side wall adds to the width where the can leans in the
        // image: by `h sin(tilt) − D (1 − cos(tilt))` at most (the wall's projection less the
        // top's foreshortening), within the same pixel error.
        let widest = view.iter().map(|c| c.width_m).fold(0.0, f64::max);
        let t = tilt.to_radians();
        let lean = 2.0 * R * t.cos() + h * t.sin();
        assert!(
            widest > 2.0 * R + 0.01 && widest < lean + 0.0025,
            "tilt {tilt}: {widest} vs {lean}"
        );
    }
}

#[test]
fn the_gravity_family_is_tried_only_when_asked_for_and_nothing_else_is_free() {
    use girth::grasp::plan::{PlanInput, PlanOptions, plan};
    use girth::measure::{MeasureOptions, measure};
    let cam = camera();
    let g = franka();
    let mut branches = [false; 2];
    // A squat 60 mm can seen 25° off its axis, and a 90 mm one seen 35° off, wider than the
    // hand opens (no walls). (A 60 mm can at 35° once read 78–95 mm wide with its axis across
    // the image, which left it without a free grasp; measured along gravity it has one:
    // `measure::axis::standing`.)
    for (tilt, h, radius) in [(25.0, 0.06, R), (35.0, 0.06, 0.045)] {
        let mut w = world_of_radius(tilt, h, GAP, radius);
        w.walls.clear();
        let (depth, mask) = render(&cam, &w);
        let prof = measure(&mask, &depth, &cam, &MeasureOptions::default()).unwrap();
        let input = PlanInput {
            profile: &prof,
            depth: &depth,
            camera: &cam,
            gripper: &g,
            target: Some(&mask),
            container: &[],
        };
        // The other fallbacks (tried before it) off, so that "nothing else is free" is the
        // view's families'.
        let base = PlanOptions {
            axial_family: false,
            ..PlanOptions::default()
        };
        let off = plan(&input, &base).unwrap();
        let on = plan(
            &input,
            &PlanOptions {
                gravity_family: true,
                ..base.clone()
            },
        )
        .unwrap();
        let family = |p: &girth::grasp::plan::Plan| {
            p.candidates
                .iter()
                .filter(|c| in_gravity_family(c.segment_index))
                .count()
        };
        assert_eq!(family(&off), 0, "tilt {tilt}");
        if off.grasps.is_empty() {
            // Tried: all 24 (every direction, and each half a pad lower on the seen wall).
            branches[1] = true;
            assert_eq!(family(&on), 2 * SURFACE_DIRECTIONS, "tilt {tilt}");
            for gr in &on.grasps {
                assert!(in_gravity_family(gr.clearance.candidate.segment_index));
            }
        } else {
            // Not tried: the same plan.
            branches[0] = true;
            assert_eq!(family(&on), 0, "tilt {tilt}");
            // (As printed: the surface grasps' `axis_position_m` is NaN, never equal.)
            assert_eq!(
                format!("{:?}", on.grasps),
                format!("{:?}", off.grasps),
                "tilt {tilt}"
            );
        }
    }
    // Both cases met.
    assert_eq!(branches, [true, true]);
}

/// Whether a candidate's segment index is one the gravity family gives.
fn in_gravity_family(i: usize) -> bool {
    i <= GRAVITY_INDEX_BASE && i > GRAVITY_INDEX_BASE - 2 * SURFACE_DIRECTIONS
}

/// A 60 mm can standing on the table under a camera tilted 25–35° (60 and 100 mm tall): the
/// measured solid stands where the can does. Its axis along gravity (within 3°), its diameter
/// within 2 mm of 60 (these read 75–95 mm with the axis across the image before
/// `measure::axis::standing`), its length the height within 10 %, its axis's points on the can's
/// axis within 3 mm; and the planner finds a grasp free of the can's own hidden side (which the
/// solid lying across the image blocked).
#[test]
fn a_standing_can_seen_obliquely_is_measured_standing_and_has_a_free_grasp() {
    use girth::grasp::plan::{PlanInput, PlanOptions, plan};
    use girth::measure::{MeasureOptions, measure};
    let cam = camera();
    let g = franka();
    for tilt in [25.0, 30.0, 35.0] {
        for h in [0.06, 0.10] {
            let mut w = world_with(tilt, h, GAP);
            w.walls.clear();
            let (depth, mask) = render(&cam, &w);
            let prof = measure(&mask, &depth, &cam, &MeasureOptions::default()).unwrap();
            let what = format!("tilt {tilt}°, height {h} m");
            let d = prof.median_diameter_m().unwrap();
            assert!((d - 2.0 * R).abs() < 0.002, "{what}: diameter {d}");
            assert!(
                (prof.length_m / h - 1.0).abs() < 0.10,
                "{what}: length {}",
                prof.length_m
            );
            assert_eq!(prof.ends.len(), 2, "{what}");
            let e: Vec<Vector3<f64>> = prof.ends.iter().map(|e| Vector3::from(e.point_m)).collect();
            let axis = e[1] - e[0];
            let a = axis.angle(&w.g).to_degrees();
            assert!(a.min(180.0 - a) < 3.0, "{what}: axis {a:.1}° off gravity");
            for p in &e {
                let rel = Point3::from(*p) - w.can.centre;
                let off = (rel - w.g.into_inner() * rel.dot(&w.g)).norm();
                assert!(off < 0.003, "{what}: end {off} m off the can's axis");
            }
            let input = PlanInput {
                profile: &prof,
                depth: &depth,
                camera: &cam,
                gripper: &g,
                target: Some(&mask),
                container: &[],
            };
            let p = plan(&input, &PlanOptions::default()).unwrap();
            assert!(!p.grasps.is_empty(), "{what}: no free grasp");
        }
    }
}

/// The axial family (`grasp::candidate::axial_candidates`): a 60 mm can 100 mm tall standing
/// in a slot between two walls 12 mm from it and as tall as it, under a camera tilted 30°,
/// measured by girth, gravity the collision scene's (the support plane's). All 12 candidates
/// (two depths, six directions) lie on the can: each contact's distance from its true axis is
/// its true radius within 2 mm (the measured diameter's tolerance of the test above, at most 1
/// mm more than half of it), a pad's half height + 2 mm, or that + half a pad height, below its
/// true top within 3 mm (the measured top's error; the length is within 10 % above, at most 2
/// mm seen on these cans), the width the true diameter within 2 mm, the approach along gravity
/// within 3° (the axis's tolerance above). One of them is free in girth's scene of the slot, and
/// the judge (`sim::hold`, the walls and the table fixed) holds it.
#[test]
fn a_standing_cans_grasps_from_above_lie_on_it_and_one_holds_in_a_slot() {
    use girth::collide::{CollideOptions, Scene, SceneOptions};
    use girth::grasp::approach::check;
    use girth::grasp::candidate::{AXIAL_DIRECTIONS, Section, axial_candidates};
    use girth::measure::{MeasureOptions, measure};
    use girth::sim::{self, Environment, GraspPose, HoldParams, Object};
    let cam = camera();
    let g = franka();
    let h = 0.10;
    let w = world_with(30.0, h, GAP);
    let (depth, mask) = render(&cam, &w);
    let prof = measure(&mask, &depth, &cam, &MeasureOptions::default()).unwrap();
    let copts = CollideOptions::default();
    let scene = Scene::from_depth(
        &depth,
        &cam,
        &prof,
        &g,
        Some(&mask),
        &[],
        &SceneOptions::default(),
        &copts,
    )
    .unwrap();
    let cands = axial_candidates(&prof, &cam, g.pad_size_m, g.max_width_m, &scene.gravity);
    assert_eq!(cands.len(), 2 * AXIAL_DIRECTIONS);
    let up = -w.g.into_inner();
    let top = w.can.centre + up * (h / 2.0);
    let shallow = g.pad_size_m[1] / 2.0 + 0.002;
    for c in &cands {
        assert_eq!(c.section, Section::Axial);
        assert!((c.width_m - 2.0 * R).abs() < 0.002, "width {}", c.width_m);
        let a = c.approach.angle(&w.g).to_degrees();
        assert!(a < 3.0, "approach {a:.1}° from gravity");
        for p in &c.contacts_m {
            let rel = p - w.can.centre;
            let off_axis = (rel - up * rel.dot(&up)).norm();
            assert!(
                (off_axis - R).abs() < 0.002,
                "contact {off_axis} m from the axis"
            );
            let below = (top - p).dot(&up);
            let nearest = [shallow, shallow + g.pad_size_m[1] / 2.0]
                .iter()
                .map(|d| (below - d).abs())
                .fold(f64::INFINITY, f64::min);
            assert!(nearest < 0.003, "contact {below} m below the top");
        }
    }
    let (c, cl) = cands
        .iter()
        .find_map(|c| check(&scene, &g, c, &copts).map(|cl| (c, cl)))
        .expect("a free grasp from above");
    assert_eq!(cl.candidate.contacts_m, c.contacts_m);
    // The judge: the can (0.3 kg) on the table between the fixed walls.
    let rot = UnitQuaternion::rotation_between(&Vector3::z(), &up).unwrap();
    let pose = Isometry3::from_parts(Translation3::from(w.q.coords), rot);
    let obj =
        Object::solid_of_revolution(&[(0.0, 2.0 * R), (h, 2.0 * R)], pose, 0.3, "can").unwrap();
    let mut env = Environment::on_table(w.g.into_inner(), w.q).unwrap();
    env.container = w.walls.clone();
    let grasp = GraspPose {
        hand_cam: cl.hand,
        opening_m: cl.opening_m,
    };
    let held = sim::hold(&grasp, &g, &obj, &env, &HoldParams::default()).unwrap();
    assert!(held.success, "the judge: {}", held.stage.name());
}

/// The planner tries the axial family only when asked for and where nothing else is free: the
/// same 60 mm can standing alone (no walls), which the view's families grasp, gets the same
/// grasps with the family on, and no axial candidate.
#[test]
fn the_axial_family_is_tried_only_when_asked_for_and_nothing_else_is_free() {
    use girth::grasp::candidate::Section;
    use girth::grasp::plan::{PlanInput, PlanOptions, plan};
    use girth::measure::{MeasureOptions, measure};
    let cam = camera();
    let g = franka();
    let mut w = world_with(30.0, 0.10, GAP);
    w.walls.clear();
    let (depth, mask) = render(&cam, &w);
    let prof = measure(&mask, &depth, &cam, &MeasureOptions::default()).unwrap();
    let input = PlanInput {
        profile: &prof,
        depth: &depth,
        camera: &cam,
        gripper: &g,
        target: Some(&mask),
        container: &[],
    };
    let off = plan(&input, &PlanOptions::default()).unwrap();
    assert!(!off.grasps.is_empty());
    let on = plan(
        &input,
        &PlanOptions {
            axial_family: true,
            ..PlanOptions::default()
        },
    )
    .unwrap();
    let axial = |p: &girth::grasp::plan::Plan| {
        p.candidates
            .iter()
            .filter(|c| c.section == Section::Axial)
            .count()
    };
    assert_eq!((axial(&off), axial(&on)), (0, 0));
    assert_eq!(format!("{:?}", on.grasps), format!("{:?}", off.grasps));
}
