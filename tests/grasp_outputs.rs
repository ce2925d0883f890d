//! The grasp outputs: PLY with gripper wireframes, and the overlay.

use crate::grasp_common::*;
use girth::grasp::overlay::{add_grasps_to_ply, draw_plan, pad_rectangles, rank_colour};
use girth::io::ply::{PlyCloud, PlyFormat, read_ply, scene_points, write_ply};

/// The franka-like hand's plan of the lone Ø60 × 120 mm cylinder (profile of 25 segments): the
/// camera, the depth map, the mask, the gripper and the plan.
fn cylinder_plan() -> (
    girth::camera::Camera,
    girth::io::DepthMap,
    girth::io::Mask,
    girth::gripper::Gripper,
    girth::grasp::plan::Plan,
) {
    let (cam, depth, mask, prof) = seen(&cylinder(), &[], 25);
    let g = franka_like();
    let p = plan_alone(&prof, &depth, &cam, &g, &mask);
    (cam, depth, mask, g, p)
}

#[test]
fn ply_holds_the_scene_and_the_top_grasps_as_line_sets() {
    let (cam, depth, _, g, p) = cylinder_plan();
    let mut cloud = PlyCloud {
        vertices: scene_points(&depth, &cam, None, 8).unwrap(),
        edges: vec![],
    };
    let n_scene = cloud.vertices.len();
    // 160 × 90 samples, every pixel of the synthetic frame has depth.
    assert_eq!(n_scene, 160 * 90);
    add_grasps_to_ply(&mut cloud, &p, &g);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("grasps.ply");
    for fmt in [PlyFormat::Ascii, PlyFormat::BinaryLittleEndian] {
        write_ply(&cloud, &path, fmt).unwrap();
        let back = read_ply(&path).unwrap();
        let k = p.grasps.len();
        // Per grasp: 3 boxes × 8 corners + the 2 contacts; 3 × 12 edges + the grasp line.
        assert_eq!(back.vertices.len(), n_scene + k * 26);
        assert_eq!(back.edges.len(), k * 37);
        assert!(
            back.edges
                .iter()
                .all(|e| e.vertices.iter().all(|&v| (v as usize) >= n_scene))
        );
        // Rank 1 at TCP (0, 0, 0.67) with hand y = −y_cam, z = +z_cam, opened to 60 + 10 mm: its
        // finger 0 box spans x ∈ ±10 mm, y ∈ [−45, −35] mm, z ∈ [0.63, 0.68] m (camera frame).
        let f0 = &back.vertices[n_scene + 8..n_scene + 16];
        let range = |k: usize| {
            f0.iter()
                .map(|v| f64::from(v.xyz[k]))
                .fold((f64::MAX, f64::MIN), |(l, h), x| (l.min(x), h.max(x)))
        };
        let tol = 1e-6; // f32 storage
        for (k, (lo, hi)) in [(0, (-0.01, 0.01)), (1, (-0.045, -0.035)), (2, (0.63, 0.68))] {
            let (a, b) = range(k);
            assert!(
                (a - lo).abs() < tol && (b - hi).abs() < tol,
                "axis {k}: [{a}, {b}]"
            );
        }
        assert!(back.edges[..37].iter().all(|e| e.rgb == rank_colour(1, k)));
    }
}

#[test]
fn overlay_draws_the_pads_of_the_top_grasp_in_its_rank_colour() {
    let (cam, _, mask, g, p) = cylinder_plan();
    let bg = girth::draw::background(None, &mask);
    let img = draw_plan(&bg, Some(&mask), &p, &cam, &g);
    let top = &p.grasps[0];
    // The middle of the pad's far edge (finger 0, z = +10 mm: beyond the object, not under a
    // later-drawn line) carries rank 1's colour.
    let pads = pad_rectangles(&g, &top.clearance.hand, top.clearance.opening_m);
    let m = nalgebra::center(&pads[0][2], &pads[0][3]);
    let px = cam.project(&m).unwrap();
    let c = img.get_pixel(px.x.round() as u32, px.y.round() as u32).0;
    assert_eq!(c, rank_colour(1, p.grasps.len()), "at {px}");
    // The image changed only where something was drawn: the background far from the object and
    // the legend stays.
    assert_eq!(img.get_pixel(1200, 100).0, bg.get_pixel(1200, 100).0);
}

/// The rank numbers must read on a light object too: they are white, so without a dark outline
/// they vanished on a white bottle label (the sample's box_2 wine bottle, rank 3 of the 2F-85).
#[test]
fn rank_numbers_are_outlined_so_they_read_on_white() {
    let (cam, _, _, g, p) = cylinder_plan();
    let white = image::RgbImage::from_pixel(1280, 720, image::Rgb([255, 255, 255]));
    let img = draw_plan(&white, None, &p, &cam, &g);
    // Where draw_plan puts rank 1's number: above and right of its first contact.
    let top = &p.grasps[0];
    let c = cam.project(&top.scored.candidate.contacts_m[0]).unwrap();
    let size = (720.0f64 / 30.0).clamp(12.0, 32.0);
    let (x0, y0) = ((c.x + 6.0) as u32, (c.y - size - 4.0) as u32);
    let dark = (x0..x0 + size as u32)
        .flat_map(|x| (y0..y0 + size as u32).map(move |y| (x, y)))
        .filter(|&(x, y)| img.get_pixel(x, y).0.iter().all(|&v| v < 40))
        .count();
    assert!(
        dark > 0,
        "no dark outline around rank 1's number at ({x0}, {y0})"
    );
}
