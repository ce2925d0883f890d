//! Drawing a trial from the camera: each body's convex parts as the outline of their image, on
//! the frame's colour image, one panel per snapshot of [`replay`](super::replay), side by side
//! in one strip image (what `girth grasp --validate --sim-video DIR` writes per grasp).
//!
//! Colours: the palm blue, the fingers orange, the grasped object green while held and red in
//! the panels after the trial ended without a hold, the other objects white. Each panel is
//! labelled with its time and protocol step; the last with the verdict.

use image::{Rgb, RgbImage};
use nalgebra::{Isometry3, Point3};
use parry3d::shape::Shape;

use super::{Environment, HandShapes, HoldResult, Object, Snapshot};
use crate::camera::Camera;
use crate::draw;
use crate::math::{point_from_glam, pose_from_glam};

const PALM: Rgb<u8> = Rgb([60, 140, 255]);
const FINGER: Rgb<u8> = Rgb([255, 160, 40]);
const HELD: Rgb<u8> = Rgb([40, 220, 80]);
const LOST: Rgb<u8> = Rgb([240, 40, 40]);
const OTHER: Rgb<u8> = Rgb([235, 235, 235]);

/// Points on the surface of a convex shape (its support points in 26 directions), or of every
/// part of a compound, in the frame `pose` maps the shape's local frame to. Shapes without a
/// support map (triangle meshes) give none.
fn outline_points(shape: &dyn Shape, pose: &Isometry3<f64>, out: &mut Vec<Point3<f64>>) {
    if let Some(c) = shape.as_compound() {
        for (p, s) in c.shapes() {
            outline_points(s.as_ref(), &(pose * pose_from_glam(p)), out);
        }
        return;
    }
    let Some(sm) = shape.as_support_map() else {
        return;
    };
    for i in -1i32..=1 {
        for j in -1i32..=1 {
            for k in -1i32..=1 {
                if (i, j, k) == (0, 0, 0) {
                    continue;
                }
                let d = parry3d::math::Vector::new(i as f32, j as f32, k as f32);
                let p = point_from_glam(sm.local_support_point(d));
                out.push(pose * p);
            }
        }
    }
}

/// The convex hull of 2-D points (Andrew's monotone chain), counter-clockwise.
fn hull_2d(mut pts: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut h: Vec<[f64; 2]> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = h.len();
        let it: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in it {
            while h.len() >= start + 2 && cross(h[h.len() - 2], h[h.len() - 1], p) <= 0.0 {
                h.pop();
            }
            h.push(p);
        }
        h.pop();
    }
    h
}

/// Draws `shape` at `pose` (camera frame) as the outline of its image.
fn draw_shape(
    img: &mut RgbImage,
    camera: &Camera,
    shape: &dyn Shape,
    pose: &Isometry3<f64>,
    colour: Rgb<u8>,
) {
    let parts: Vec<&dyn Shape> = match shape.as_compound() {
        Some(c) => c.shapes().iter().map(|(_, s)| s.as_ref()).collect(),
        None => vec![shape],
    };
    let poses: Vec<Isometry3<f64>> = match shape.as_compound() {
        Some(c) => c
            .shapes()
            .iter()
            .map(|(p, _)| pose * pose_from_glam(p))
            .collect(),
        None => vec![*pose],
    };
    for (s, p) in parts.into_iter().zip(poses) {
        let mut pts = Vec::new();
        outline_points(s, &p, &mut pts);
        let px: Vec<[f64; 2]> = pts
            .iter()
            .filter_map(|q| camera.project(q))
            .map(|q| [q.x, q.y])
            .collect();
        if px.len() == pts.len() && px.len() >= 3 {
            draw::polygon(img, &hull_2d(px), 1.5, colour);
        }
    }
}

/// One panel: the bodies of `snap` drawn on `background`.
pub fn draw_snapshot(
    background: &RgbImage,
    camera: &Camera,
    snap: &Snapshot,
    hand: &HandShapes,
    object: &Object,
    env: &Environment,
    object_colour: Rgb<u8>,
) -> RgbImage {
    let mut img = background.clone();
    for (o, pose) in env.others.iter().zip(&snap.others_cam) {
        draw_shape(&mut img, camera, o.shape().as_ref(), pose, OTHER);
    }
    draw_shape(
        &mut img,
        camera,
        object.shape().as_ref(),
        &snap.object_cam,
        object_colour,
    );
    for (p, s) in &hand.palm {
        draw_shape(&mut img, camera, s.as_ref(), &(snap.hand_cam * p), PALM);
    }
    for (f, pose) in hand.fingers.iter().zip(&snap.fingers_cam) {
        for (p, s) in f {
            draw_shape(&mut img, camera, s.as_ref(), &(pose * p), FINGER);
        }
    }
    img
}

/// A strip of up to `panels` snapshots, evenly spaced over the trial, each cropped to a square
/// of `size_px` about the object's image at the start (see the module docs).
#[allow(clippy::too_many_arguments)]
pub fn strip(
    background: &RgbImage,
    camera: &Camera,
    result: &HoldResult,
    frames: &[Snapshot],
    hand: &HandShapes,
    object: &Object,
    env: &Environment,
    panels: usize,
    size_px: u32,
) -> RgbImage {
    let (w, h) = background.dimensions();
    let size = size_px.min(w).min(h).max(1);
    if frames.is_empty() || panels == 0 {
        return RgbImage::new(size, size);
    }
    let n = panels.min(frames.len());
    let pick: Vec<usize> = (0..n)
        .map(|k| {
            if n == 1 {
                frames.len() - 1
            } else {
                k * (frames.len() - 1) / (n - 1)
            }
        })
        .collect();
    // The crop: centred on the object's image at the start, inside the image.
    let c = camera
        .project(&(frames[0].object_cam * object.com_local_m))
        .map_or([f64::from(w) / 2.0, f64::from(h) / 2.0], |p| [p.x, p.y]);
    let x0 = (c[0] - f64::from(size) / 2.0).clamp(0.0, f64::from(w - size)) as u32;
    let y0 = (c[1] - f64::from(size) / 2.0).clamp(0.0, f64::from(h - size)) as u32;
    let mut out = RgbImage::new(size * n as u32, size);
    for (k, &i) in pick.iter().enumerate() {
        let snap = &frames[i];
        let lost = !result.success && (k + 1 == n || snap.phase == "end");
        let colour = if lost { LOST } else { HELD };
        let img = draw_snapshot(background, camera, snap, hand, object, env, colour);
        let crop = image::imageops::crop_imm(&img, x0, y0, size, size).to_image();
        image::imageops::replace(&mut out, &crop, i64::from(size) * k as i64, 0);
        let ts = (size as f32 / 14.0).clamp(10.0, 20.0);
        let x = size as i32 * k as i32 + 4;
        draw::text(
            &mut out,
            x,
            2,
            ts,
            Rgb([255, 255, 0]),
            &format!("{:.2} s {}", snap.t_s, snap.phase),
        );
        if k + 1 == n {
            let verdict = if result.success {
                "held".to_string()
            } else {
                result.stage.name().to_string()
            };
            draw::text(
                &mut out,
                x,
                size as i32 - ts as i32 - 4,
                ts,
                colour,
                &verdict,
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hull_of_a_square_and_its_centre_is_the_square() {
        let h = hull_2d(vec![
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 1.0],
            [0.0, 1.0],
            [0.5, 0.5],
        ]);
        assert_eq!(h.len(), 4);
        assert!(!h.contains(&[0.5, 0.5]));
    }
}
