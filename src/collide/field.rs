//! The cheapest collision test: the open hand's sample points against the depth grid as a height
//! field ([`Scene::behind_surface`]), before any parry query.
//!
//! The scene mesh with closed shadows ([`super::SceneOptions::close_shadows`]) treats everything
//! behind the observed surface as occupied, and a straight approach from in front of the scene
//! must cross that surface to reach a point behind it. So a gripper point that lies behind every
//! corner of the grid square it projects into, by more than a margin, means the sweep meets the
//! mesh there: the pose collides, and the exact sweep ([`super::sweep`]) need not run. The test
//! only ever rejects; a pose it passes still gets the exact sweep. Squares with a missing corner
//! (no depth, the target's own pixels, outside the meshed region) say nothing, and so do squares
//! that span a depth jump when shadows are left open.

use nalgebra::{Isometry3, Point3};

use super::Scene;
use crate::gripper::Gripper;

/// Points of the gripper's shapes opened to `opening_m`, in the hand frame: a grid over each
/// shape's local box with a spacing of `step_m` (or an eighth of the box's longest side, if
/// larger), kept where the shape contains the point and a grid neighbour lies outside it (the
/// shape's skin: the deepest point of a convex shape is on it), tips first (largest hand `z`:
/// the finger tips reach deepest and decide most often). Every point is part of the gripper.
pub fn gripper_samples(gripper: &Gripper, opening_m: f64, step_m: f64) -> Vec<Point3<f64>> {
    let mut out = Vec::new();
    for (pose, shape) in gripper.shapes_at(opening_m) {
        let aabb = shape.compute_local_aabb();
        let (lo, hi) = (aabb.mins, aabb.maxs);
        let longest = f64::from((hi - lo).max_element());
        let step = step_m.max(1e-3).max(longest / 8.0);
        let n = |a: f32, b: f32| ((f64::from(b - a) / step).ceil() as usize).max(1);
        let (nx, ny, nz) = (n(lo.x, hi.x), n(lo.y, hi.y), n(lo.z, hi.z));
        let at = |i: i64, j: i64, k: i64| {
            let f = |a: f32, b: f32, t: i64, m: usize| a + (b - a) * t as f32 / m as f32;
            parry3d::math::Vector::new(
                f(lo.x, hi.x, i, nx),
                f(lo.y, hi.y, j, ny),
                f(lo.z, hi.z, k, nz),
            )
        };
        // Exact in f64 for boxes and convex polyhedra (see `exact::halfspaces`).
        let faces = super::exact::halfspaces(shape.as_ref());
        let contains = |p: parry3d::math::Vector| match &faces {
            Some(f) => {
                let q = nalgebra::Vector3::new(f64::from(p.x), f64::from(p.y), f64::from(p.z));
                f.iter().all(|(n, d)| n.dot(&q) <= *d)
            }
            None => shape.contains_local_point(p),
        };
        let inside = |i: i64, j: i64, k: i64| {
            (0..=nx as i64).contains(&i)
                && (0..=ny as i64).contains(&j)
                && (0..=nz as i64).contains(&k)
                && contains(at(i, j, k))
        };
        for i in 0..=nx as i64 {
            for j in 0..=ny as i64 {
                for k in 0..=nz as i64 {
                    if !inside(i, j, k) {
                        continue;
                    }
                    let skin = [
                        (1, 0, 0),
                        (-1, 0, 0),
                        (0, 1, 0),
                        (0, -1, 0),
                        (0, 0, 1),
                        (0, 0, -1),
                    ]
                    .iter()
                    .any(|(a, b, c)| !inside(i + a, j + b, k + c));
                    if skin {
                        let p = at(i, j, k);
                        out.push(
                            pose * Point3::new(f64::from(p.x), f64::from(p.y), f64::from(p.z)),
                        );
                    }
                }
            }
        }
    }
    out.sort_by(|a, b| b.z.total_cmp(&a.z));
    out
}

impl Scene {
    /// Whether any of `points` (hand frame), placed at `hand` (camera ← hand), lies more than
    /// `margin_m` behind every corner of the depth grid square it projects into (see the module
    /// docs): then the straight approach to `hand` meets the scene mesh.
    pub fn behind_surface(
        &self,
        points: &[Point3<f64>],
        hand: &Isometry3<f64>,
        margin_m: f64,
    ) -> bool {
        let g = &self.mesh.grid;
        if g.nx < 2 || g.ny < 2 {
            return false;
        }
        let s = f64::from(g.stride);
        let margin = margin_m as f32;
        points.iter().any(|p| {
            let q = hand * p;
            let Some(px) = self.camera.project(&q) else {
                return false;
            };
            let (fi, fj) = (
                ((px.x - f64::from(g.x0)) / s).floor(),
                ((px.y - f64::from(g.y0)) / s).floor(),
            );
            if fi < 0.0 || fj < 0.0 {
                return false;
            }
            g.square_far_z(fi as i64, fj as i64)
                .is_some_and(|hi| q.z as f32 > hi + margin)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collide::SceneOptions;
    use crate::collide::fixtures::{block_scene, depth_scene};
    use nalgebra::Vector3;

    /// The prune never rejects a pose the exact sweep (from 0.1 m back, in front of the blocks)
    /// finds free, and it rejects most of those the sweep rejects (hands over and into the
    /// blocks of the fixture at many depths and tilts).
    #[test]
    fn the_height_field_only_rejects_what_the_sweep_rejects() {
        let (cam, depth) = block_scene();
        let g = Gripper::parallel_boxes("t", 0.08, 0.05, 0.02, 0.01, 0.02, 0.02, 70.0);
        let scene = depth_scene(
            &depth,
            &cam,
            &g,
            None,
            &SceneOptions {
                region: false,
                ..Default::default()
            },
        );
        let pts = gripper_samples(&g, 0.05, 0.004);
        assert!(pts.len() > 60, "{}", pts.len());
        let (mut pruned, mut swept) = (0, 0);
        for ix in -8..=8 {
            for iy in -5..=5 {
                for (tilt, z) in [
                    (0.0, 0.58),
                    (0.0, 0.64),
                    (0.4, 0.62),
                    (-0.6, 0.7),
                    (0.9, 0.66),
                ] {
                    let hand = Isometry3::new(
                        Vector3::new(f64::from(ix) * 0.02, f64::from(iy) * 0.02, z),
                        Vector3::new(tilt, 0.2 * tilt, 0.0),
                    );
                    let exact = scene.gripper_collides(&g, &hand, 0.05, 0.1);
                    let prune = scene.behind_surface(&pts, &hand, 0.003);
                    assert!(!prune || exact, "pruned a free pose {hand:?}");
                    pruned += usize::from(prune);
                    swept += usize::from(exact);
                }
            }
        }
        // It must do work to mean anything: most swept rejections are deep ones here.
        assert!(
            pruned > swept / 3 && pruned > 50,
            "{pruned} pruned of {swept}"
        );
    }
}
