//! Pictures of a [`Plan`]: the grasp overlay (PNG, in the style of the paper's grasping figure)
//! and the gripper wireframes for the PLY writer.
//!
//! The overlay shows the object tinted, every candidate's segment coloured by its score on the
//! turbo map (blue low → red high; candidates rejected by the width or friction gates thin and
//! grey, those without a collision-free approach thin with a dark centre dot), and the top k with their
//! pads (the fingers' inner faces, `pad_size_m` around the TCP at `±opening/2` on the hand's
//! `y`) and their rank, and for the best one the fingers' and palm's boxes projected with the camera; a legend lists
//! the top k and the rejections, a colour bar the score range.

use image::{GrayImage, Rgb, RgbImage};
use nalgebra::{Isometry3, Point3};

use super::plan::{Grasp, Plan};
use crate::camera::Camera;
use crate::draw;
use crate::gripper::Gripper;
use crate::io::ply::PlyCloud;

/// The 12 edges of a box whose corners are numbered by bits (x = bit 0, y = bit 1, z = bit 2).
pub const BOX_EDGES: [[u32; 2]; 12] = [
    [0, 1],
    [2, 3],
    [4, 5],
    [6, 7],
    [0, 2],
    [1, 3],
    [4, 6],
    [5, 7],
    [0, 4],
    [1, 5],
    [2, 6],
    [3, 7],
];

/// The corners of every gripper shape's bounding box (exact for the box shapes of
/// [`Gripper::parallel_boxes`]) at `hand` (camera ← hand), opened to `opening_m`.
pub fn gripper_boxes(
    gripper: &Gripper,
    hand: &Isometry3<f64>,
    opening_m: f64,
) -> Vec<[Point3<f64>; 8]> {
    gripper
        .shapes_at(opening_m)
        .iter()
        .map(|(local, shape)| {
            let a = shape.compute_local_aabb();
            let pose = hand * local;
            std::array::from_fn(|k| {
                let pick =
                    |bit: usize, lo: f32, hi: f32| f64::from(if k & bit == 0 { lo } else { hi });
                pose * Point3::new(
                    pick(1, a.mins.x, a.maxs.x),
                    pick(2, a.mins.y, a.maxs.y),
                    pick(4, a.mins.z, a.maxs.z),
                )
            })
        })
        .collect()
}

/// The pads' rectangles (4 corners each, finger 0 then finger 1), camera frame.
pub fn pad_rectangles(
    gripper: &Gripper,
    hand: &Isometry3<f64>,
    opening_m: f64,
) -> [[Point3<f64>; 4]; 2] {
    let [w, h] = gripper.pad_size_m;
    std::array::from_fn(|f| {
        let y = if f == 0 {
            opening_m / 2.0
        } else {
            -opening_m / 2.0
        };
        [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
            .map(|(sx, sz)| hand * Point3::new(sx * w / 2.0, y, sz * h / 2.0))
    })
}

/// The colour of rank `rank` (1-based) of `k`: red for the best, down the turbo map.
pub fn rank_colour(rank: usize, k: usize) -> [u8; 3] {
    let t = if k <= 1 {
        1.0
    } else {
        1.0 - 0.75 * (rank as f64 - 1.0) / (k as f64 - 1.0)
    };
    draw::turbo(t).0
}

/// Adds the kept grasps' gripper wireframes (box edges, rank colours) and their grasp lines to a
/// PLY cloud.
pub fn add_grasps_to_ply(cloud: &mut PlyCloud, plan: &Plan, gripper: &Gripper) {
    let k = plan.grasps.len();
    for g in &plan.grasps {
        let rgb = rank_colour(g.rank, k);
        for corners in gripper_boxes(gripper, &g.clearance.hand, g.clearance.opening_m) {
            let pts: Vec<[f64; 3]> = corners.iter().map(|p| [p.x, p.y, p.z]).collect();
            cloud.add_lines(&pts, &BOX_EDGES, rgb);
        }
        let c = &g.scored.candidate.contacts_m;
        cloud.add_lines(
            &[[c[0].x, c[0].y, c[0].z], [c[1].x, c[1].y, c[1].z]],
            &[[0, 1]],
            rgb,
        );
    }
}

fn project(camera: &Camera, p: &Point3<f64>) -> Option<[f64; 2]> {
    camera.project(p).map(|q| [q.x, q.y])
}

/// Draws the grasp overlay on `background` (the colour image, or [`draw::background`] of the mask).
pub fn draw_plan(
    background: &RgbImage,
    mask: Option<&GrayImage>,
    plan: &Plan,
    camera: &Camera,
    gripper: &Gripper,
) -> RgbImage {
    let mut img = background.clone();
    if let Some(m) = mask {
        draw::tint(&mut img, m, Rgb([255, 255, 255]), 0.25);
    }
    let thick = (f64::from(img.height()) / 360.0).max(1.0);
    let ranked_ids: Vec<usize> = plan
        .ranked
        .iter()
        .map(|s| s.candidate.segment_index)
        .collect();
    for c in &plan.candidates {
        if !ranked_ids.contains(&c.segment_index) {
            draw::thick_line(
                &mut img,
                c.contacts_px[0],
                c.contacts_px[1],
                1.0,
                Rgb([90, 90, 90]),
            );
        }
    }
    let (lo, hi) = plan.ranked.iter().fold((f64::MAX, f64::MIN), |(l, h), s| {
        (l.min(s.score), h.max(s.score))
    });
    let span = if hi > lo { hi - lo } else { 1.0 };
    for s in plan.ranked.iter().rev() {
        let t = (s.score - lo) / span;
        // Candidates without a free approach: thin, with a dark dot at the centre.
        let hit = plan.collided.contains(&s.candidate.segment_index);
        let (a, b) = (s.candidate.contacts_px[0], s.candidate.contacts_px[1]);
        draw::thick_line(
            &mut img,
            a,
            b,
            if hit { 1.0 } else { thick },
            draw::turbo(t),
        );
        if hit {
            draw::dot(
                &mut img,
                [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0],
                thick,
                Rgb([20, 20, 20]),
            );
        }
    }
    let k = plan.grasps.len();
    for g in plan.grasps.iter().rev() {
        draw_grasp(&mut img, g, k, camera, gripper, thick);
    }
    let mut lines: Vec<(Option<Rgb<u8>>, String)> = plan
        .grasps
        .iter()
        .map(|g| {
            let cl = &g.clearance;
            let mut turned = String::new();
            if cl.turned_deg != 0.0 {
                turned += &format!(" tilt {:+.0}°", cl.turned_deg);
            }
            if cl.roll_deg != 0.0 {
                turned += &format!(" roll {:+.0}°", cl.roll_deg);
            }
            if cl.yaw_deg != 0.0 {
                turned += &format!(" turn {:+.0}°", cl.yaw_deg);
            }
            if cl.raise_m != 0.0 {
                turned += &format!(" up {:.0} mm", cl.raise_m * 1000.0);
            }
            (
                Some(Rgb(rank_colour(g.rank, k))),
                format!(
                    "#{} S {:.2}  {:.1} mm{turned}",
                    g.rank,
                    g.scored.score,
                    g.scored.candidate.width_m * 1000.0
                ),
            )
        })
        .collect();
    let r = plan.rejected;
    lines.push((
        None,
        format!(
            "rejected: {} too wide, {} friction, {} collision{}",
            r.too_wide + r.too_narrow,
            r.friction,
            r.collision,
            r.pads_summary()
        ),
    ));
    // Clear of the target (its mask, else the grasps' contacts), so an object at the top of
    // the frame is not under the legend.
    let avoid = mask.and_then(draw::mask_bbox).or_else(|| {
        let px: Vec<[f64; 2]> = plan
            .grasps
            .iter()
            .flat_map(|g| g.scored.candidate.contacts_px)
            .collect();
        draw::points_bbox(&px)
    });
    draw::legend_clear_of(&mut img, &lines, avoid);
    if !plan.ranked.is_empty() {
        draw::colour_bar(
            &mut img,
            &format!("{lo:.2}"),
            &format!("{hi:.2}"),
            "score S",
        );
    }
    img
}

fn draw_grasp(
    img: &mut RgbImage,
    g: &Grasp,
    k: usize,
    camera: &Camera,
    gripper: &Gripper,
    thick: f64,
) {
    let colour = Rgb(rank_colour(g.rank, k));
    let hand = &g.clearance.hand;
    // The whole gripper's wireframe only for the best grasp: seven of them hide the scene.
    let boxes = if g.rank == 1 {
        gripper_boxes(gripper, hand, g.clearance.opening_m)
    } else {
        Vec::new()
    };
    for corners in boxes {
        let px: Vec<Option<[f64; 2]>> = corners.iter().map(|p| project(camera, p)).collect();
        for e in BOX_EDGES {
            if let (Some(a), Some(b)) = (px[e[0] as usize], px[e[1] as usize]) {
                draw::thick_line(img, a, b, 1.0, colour);
            }
        }
    }
    for pad in pad_rectangles(gripper, hand, g.clearance.opening_m) {
        let px: Option<Vec<[f64; 2]>> = pad.iter().map(|p| project(camera, p)).collect();
        if let Some(px) = px {
            draw::polygon(img, &px, thick * 1.5, colour);
        }
    }
    let c = &g.scored.candidate;
    draw::thick_line(img, c.contacts_px[0], c.contacts_px[1], thick * 2.0, colour);
    if let Some(p) = project(camera, &c.contacts_m[0]) {
        let size = (img.height() as f32 / 30.0).clamp(12.0, 32.0);
        let (x, y) = ((p[0] + 6.0) as i32, (p[1] - f64::from(size) - 4.0) as i32);
        let label = format!("{}", g.rank);
        // White with a dark outline, so the number reads on a light object as on a dark one.
        let o = (size / 16.0).ceil() as i32;
        for (dx, dy) in (-o..=o).flat_map(|dx| (-o..=o).map(move |dy| (dx, dy))) {
            if (dx, dy) != (0, 0) {
                draw::text(img, x + dx, y + dy, size, Rgb([0, 0, 0]), &label);
            }
        }
        draw::text(img, x, y, size, Rgb([255, 255, 255]), &label);
    }
}
