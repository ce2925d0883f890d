//! The target's hidden side (`collide::hidden`) on analytic scenes: a lying cylinder off the
//! image centre, seen in perspective from straight above a table (gravity along the camera's
//! +z), its profile from the known geometry.

use girth::collide::{CollideOptions, Scene, SceneOptions};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::grasp_common::{
    Cuboid, Revolution, TABLE_Z, camera, cylinder_r30, franka_like, geometry_opts, profile, render,
};

/// The cylinder's axis offset across the image, metres: at 0.67 m, 13° off the optical axis,
/// so the camera rays through its silhouette lean 13° from gravity.
const Y0: f64 = 0.16;

fn off_centre() -> Revolution {
    Revolution::lying(-0.06, 0.06, Y0, cylinder_r30, 0.03)
}

fn scene_of(obj: &Revolution, boxes: &[Cuboid], opts: &SceneOptions) -> Scene {
    let cam = camera();
    let (depth, mask) = render(&cam, obj, boxes);
    let p = profile(&cam, obj, 24);
    Scene::from_depth(
        &depth,
        &cam,
        &p,
        &franka_like(),
        Some(&mask),
        &[],
        opts,
        &CollideOptions::default(),
    )
    .unwrap()
}

/// A hand closing along the camera's y, approaching along `approach` (unit, the hand's +z), its
/// TCP at `tcp`: x = y × z.
fn hand(tcp: [f64; 3], approach: Vector3<f64>) -> Isometry3<f64> {
    let z = approach.normalize();
    let y = (Vector3::y() - z * z.dot(&Vector3::y())).normalize();
    let x = y.cross(&z);
    let r = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[x, y, z]));
    Isometry3::from_parts(
        Translation3::new(tcp[0], tcp[1], tcp[2]),
        UnitQuaternion::from_rotation_matrix(&r),
    )
}

/// The support plane of the rendered table gives gravity along the camera's +z (the camera
/// looks straight down), not the view ray through the cylinder, 13° off it.
#[test]
fn gravity_is_the_tables_normal() {
    let s = scene_of(&off_centre(), &[], &SceneOptions::default());
    let g = s.gravity.into_inner();
    assert!(g.angle(&Vector3::z()).to_degrees() < 0.5, "{g:?}");
}

/// The lying cylinder off the image centre is grasped at its widest chord (contacts 60 mm
/// apart through its axis) with the approach the candidate prefers (along the view): the
/// solid's column along gravity and its shadow along the rays leave the open fingers free.
#[test]
fn a_lying_cylinder_off_centre_is_grasped_at_its_widest_chord() {
    let cam = camera();
    let obj = off_centre();
    let (depth, mask) = render(&cam, &obj, &[]);
    let p = profile(&cam, &obj, 24);
    let input = girth::grasp::plan::PlanInput {
        profile: &p,
        depth: &depth,
        camera: &cam,
        gripper: &franka_like(),
        target: Some(&mask),
        container: &[],
    };
    let opts = geometry_opts();
    let plan = girth::grasp::plan::plan(&input, &opts).unwrap();
    let g = plan.grasps.first().expect("a grasp");
    let c = g.scored.candidate;
    let [a, b] = c.contacts_m;
    let width = (a - b).norm();
    // The profile is exact; the chord through the axis is the diameter (the candidate's
    // contacts are the section's, 0.1 mm of the ray-cast silhouette).
    assert!((width - 0.06).abs() < 1e-3, "width {width}");
    let mid = nalgebra::center(&a, &b);
    let off = ((mid.y - Y0).powi(2) + (mid.z - obj.zc).powi(2)).sqrt();
    assert!(off < 1e-3, "contact midpoint {off} m from the axis");
    let view = mid.coords.normalize();
    let tilt = g.clearance.approach.angle(&view).to_degrees();
    assert!(tilt < 1.0, "tilt {tilt}° from the view");
}

/// A finger standing in the cylinder's hidden far flank (its inner face 26 mm from the axis, at
/// the axis' height; the cylinder's radius is 30 mm) is refused: the far flank lies beyond the
/// silhouette, so the visible surface alone does not stop it. 8 mm farther out (34 mm, beyond
/// the solid grown by 1.5 mm) it is free.
#[test]
fn a_finger_in_the_true_hidden_flank_is_refused() {
    let g = franka_like();
    let d = SceneOptions::default();
    let scene = scene_of(&off_centre(), &[], &d);
    let surface_only = scene_of(
        &off_centre(),
        &[],
        &SceneOptions {
            target_hidden: false,
            ..d
        },
    );
    let zc = TABLE_Z - 0.03;
    // Opened to 80 mm: the other finger stands 54 or 46 mm from the axis, clear of it.
    let opening = 0.08;
    // The +y finger's inner face `inner` from the axis.
    let at = |inner: f64| hand([0.0, Y0 + inner - opening / 2.0, zc], Vector3::z());
    assert!(scene.gripper_collides(&g, &at(0.026), opening, 0.0));
    assert!(!surface_only.gripper_collides(&g, &at(0.026), opening, 0.0));
    assert!(!scene.gripper_collides(&g, &at(0.034), opening, 0.0));
}

/// Whether a box `[min, max]` (camera frame) meets any piece of the scene's hidden side (exact).
fn in_hidden(scene: &Scene, b: &Cuboid) -> bool {
    let he = [0, 1, 2].map(|k| ((b.max[k] - b.min[k]) / 2.0) as f32);
    let c = [0, 1, 2].map(|k| (b.max[k] + b.min[k]) / 2.0);
    let probe = parry3d::shape::SharedShape::cuboid(he[0], he[1], he[2]);
    let at = Isometry3::translation(c[0], c[1], c[2]);
    scene
        .hidden_pieces()
        .iter()
        .any(|h| girth::collide::exact::intersects(h, &Isometry3::identity(), &probe, &at))
}

/// Under the cylinder's overhang and beside it. The space under the far flank (a 6 mm block
/// 22–30 mm from the axis on the table, hidden from the camera by the cylinder) is part of the
/// hidden side whether the block is there or not; the solid alone (`hidden_depth_m = 0`) does
/// not reach it. Beside the far flank, 33–40 mm from the axis and 2–12 mm above the table, the
/// camera rays pass behind the cylinder too, but nothing rests there unseen without standing on the table beside the target: it is free. A block seen
/// beside the near flank is in the depth mesh.
#[test]
fn a_neighbour_under_the_overhang_still_blocks() {
    let obj = off_centre();
    let under = Cuboid {
        min: [-0.03, Y0 + 0.022, TABLE_Z - 0.006],
        max: [0.03, Y0 + 0.030, TABLE_Z - 1e-4],
    };
    let beside = Cuboid {
        min: [-0.03, Y0 + 0.033, TABLE_Z - 0.012],
        max: [0.03, Y0 + 0.040, TABLE_Z - 0.002],
    };
    let near = Cuboid {
        min: [-0.03, Y0 - 0.050, TABLE_Z - 0.010],
        max: [0.03, Y0 - 0.034, TABLE_Z],
    };
    let d = SceneOptions::default();
    let solid_only = SceneOptions {
        hidden_depth_m: 0.0,
        ..d
    };
    // The beside box is hidden from the camera: the ray to its lower inner edge crosses the
    // axis' height within the cylinder's 30 mm radius of the axis.
    let (ty, tz) = (Y0 + 0.033, TABLE_Z - 0.012);
    let at_axis = ty * (obj.zc / tz);
    assert!((at_axis - Y0).abs() < 0.03, "{at_axis}");
    for boxes in [vec![], vec![under]] {
        let s = scene_of(&obj, &boxes, &d);
        assert!(in_hidden(&s, &under), "under, boxes {}", boxes.len());
        assert!(!in_hidden(&s, &beside), "beside, boxes {}", boxes.len());
        assert!(!in_hidden(&scene_of(&obj, &boxes, &solid_only), &under));
    }
    // The near block, seen: the depth mesh holds its top.
    let s = scene_of(&obj, &[near], &d);
    let top = s.meshes_in_box(near.min, [near.max[0], near.max[1], near.max[2]]);
    let probe = parry3d::shape::SharedShape::cuboid(0.01, 0.004, 0.002);
    let at = Isometry3::translation(0.0, Y0 - 0.042, TABLE_Z - 0.010);
    assert!(top.iter().any(|m| girth::collide::exact::intersects_dyn(
        m,
        &Isometry3::identity(),
        probe.as_ref(),
        &at
    )));
}

/// A bottle's radius along its axis: a 37.5 mm body to x = 0, a smoothstep shoulder to the
/// 15 mm neck at x = 40 mm, the neck on to its end.
fn bottle_r(x: f64) -> f64 {
    let t = (x / 0.04).clamp(0.0, 1.0);
    0.0375 - 0.0225 * t * t * (3.0 - 2.0 * t)
}

/// A bottle lying on the table, its profile exact (24 sections, 10 mm apart): the hidden side
/// holds the neck (a 2 mm cube 13–15 mm from its axis meets it) and does not stand out of it
/// (the cube 20.5–22.5 mm from the axis, 5.5 mm beyond the neck and past the 1.5 mm growth and
/// the 24-gon's 0.2 mm, is free). The hull of the shoulder's last body circle and the neck's
/// tip, kept as one piece because every circle between lay inside it, reached that cube.
#[test]
fn a_bottles_hidden_side_follows_its_neck() {
    let obj = Revolution::lying(-0.12, 0.12, 0.0, bottle_r, 0.0375);
    let scene = scene_of(&obj, &[], &SceneOptions::default());
    let cube = |x: f64, y: f64, z: f64| Cuboid {
        min: [x - 0.001, y - 0.001, z - 0.001],
        max: [x + 0.001, y + 0.001, z + 0.001],
    };
    for x in [0.06, 0.08, 0.10] {
        for side in [-1.0, 1.0] {
            let inside = cube(x, side * 0.014, obj.zc);
            assert!(
                in_hidden(&scene, &inside),
                "x {x}, side {side}: the neck itself"
            );
            let beyond = cube(x, side * 0.0215, obj.zc);
            assert!(
                !in_hidden(&scene, &beyond),
                "x {x}, side {side}: 5.5 mm beyond the neck"
            );
        }
    }
}

/// A solid resting on the support with nothing nearer the camera at its outline hides only the
/// wedges beside its lower flanks: what it may cover is kept up to `WEDGE_SHARE` of its radius
/// above the support (10.3 mm for the 30 mm cylinder), so the 6 mm block under the far flank
/// above is still covered, and a box 12–16 mm above the table, 29–31 mm from the axis under
/// the far flank (outside the grown solid, inside the column it covered, where a tilted finger
/// tip swings), is free. Raised 20 mm off the table, or with a plate lying over part of its outline, the
/// whole column stays; `hidden_under_resting` keeps it too.
#[test]
fn a_resting_unoccluded_solid_hides_only_the_wedge_under_its_flanks() {
    use girth::collide::hidden::{WEDGE_SHARE, wedge_height_m};
    let obj = off_centre();
    let under = Cuboid {
        min: [-0.03, Y0 + 0.022, TABLE_Z - 0.006],
        max: [0.03, Y0 + 0.030, TABLE_Z - 1e-4],
    };
    // 12–16 mm above the table the solid grown by 1.5 mm reaches at most
    // sqrt(31.5² − 14²) = 28.2 mm from the axis across the table (28.5 mm for its 24-gon); the
    // column, 31.5 mm.
    let flank = Cuboid {
        min: [-0.03, Y0 + 0.029, TABLE_Z - 0.016],
        max: [0.03, Y0 + 0.031, TABLE_Z - 0.012],
    };
    let d = SceneOptions::default();
    let s = scene_of(&obj, &[], &d);
    assert!(s.cover_left_out);
    let p = profile(&camera(), &obj, 24);
    assert!((wedge_height_m(&p) - WEDGE_SHARE * 0.03).abs() < 1e-12);
    assert!(in_hidden(&s, &under));
    assert!(!in_hidden(&s, &flank));
    let kept = SceneOptions {
        hidden_under_resting: true,
        ..d
    };
    let s = scene_of(&obj, &[], &kept);
    assert!(!s.cover_left_out);
    assert!(in_hidden(&s, &under) && in_hidden(&s, &flank));
    // Raised 20 mm above the table (the probes move with it).
    let mut raised = off_centre();
    raised.zc -= 0.02;
    let up = |b: &Cuboid| Cuboid {
        min: [b.min[0], b.min[1], b.min[2] - 0.02],
        max: [b.max[0], b.max[1], b.max[2] - 0.02],
    };
    let s = scene_of(&raised, &[], &d);
    assert!(!s.cover_left_out);
    assert!(in_hidden(&s, &up(&flank)));
    // A plate 10–15 mm over the cylinder's top, across its far flank along a third of it.
    let plate = Cuboid {
        min: [-0.06, Y0 + 0.02, TABLE_Z - 0.075],
        max: [-0.02, Y0 + 0.08, TABLE_Z - 0.070],
    };
    let s = scene_of(&obj, &[plate], &d);
    assert!(!s.cover_left_out);
    assert!(in_hidden(&s, &flank));
}
