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

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

use super::Scene;
use crate::gripper::Gripper;
use crate::math::pose_from_glam;

/// How far inside a container box a sample point must come for
/// [`Scene::points_enter_boxes`] to count it, metres: 0.1 mm, far above the f32 rounding of the
/// box's pose and size at a metre (about 0.1 µm), so the exact tests see the contact too.
pub const BOX_MARGIN_M: f64 = 1e-4;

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
        // Each grid point's containment once (the skin test asks each point's six neighbours).
        let (sy, sz) = (ny + 1, nz + 1);
        let mut within = vec![false; (nx + 1) * sy * sz];
        for i in 0..=nx {
            for j in 0..=ny {
                for k in 0..=nz {
                    within[(i * sy + j) * sz + k] = contains(at(i as i64, j as i64, k as i64));
                }
            }
        }
        let inside = |i: i64, j: i64, k: i64| {
            (0..=nx as i64).contains(&i)
                && (0..=ny as i64).contains(&j)
                && (0..=nz as i64).contains(&k)
                && within[(i as usize * sy + j as usize) * sz + k as usize]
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

/// A convex obstacle for [`points_enter_convex`], camera frame: its bounding box and its faces
/// (`n · p ≤ d` inside, `n` a unit normal).
#[derive(Debug, Clone, PartialEq)]
pub struct ConvexFaces {
    /// Bounding box, lower corner.
    pub lo: Vector3<f64>,
    /// Bounding box, upper corner.
    pub hi: Vector3<f64>,
    /// The faces `(n, d)`.
    pub faces: Vec<(Vector3<f64>, f64)>,
}

/// Whether any of the `rotated` points (hand frame, turned into the camera's axes), placed at
/// `start` and moved by `travel · f` for some `f` in `[0, 1]`, comes more than [`BOX_MARGIN_M`]
/// inside one of `pieces` (behind every face by that much): then the gripper meets that piece
/// on that stretch of the approach, and the exact sweep finds the contact too. Exact: each
/// point's segment clipped by each face.
pub fn points_enter_convex(
    pieces: &[ConvexFaces],
    rotated: &[Point3<f64>],
    start: &Vector3<f64>,
    travel: &Vector3<f64>,
) -> bool {
    first_point_entering_convex(pieces, rotated, start, travel).is_some()
}

/// The bounding box of the segments from `r + start` to `r + start + travel` of all `rotated`
/// points (each segment's bounding box lies inside it).
fn segments_bounds(
    rotated: &[Point3<f64>],
    start: &Vector3<f64>,
    travel: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let (mut lo, mut hi) = (
        Vector3::repeat(f64::INFINITY),
        Vector3::repeat(f64::NEG_INFINITY),
    );
    for r in rotated {
        let p0 = r + start;
        let p1 = p0 + travel;
        lo = lo.inf(&p0.coords.inf(&p1.coords));
        hi = hi.sup(&p0.coords.sup(&p1.coords));
    }
    (lo, hi)
}

/// [`points_enter_convex`], with the index of the first point (in `rotated`'s order) that
/// enters a piece. Only the pieces whose bounding box meets that of all the points' segments
/// are tried (the others cannot meet any one segment's).
pub fn first_point_entering_convex(
    pieces: &[ConvexFaces],
    rotated: &[Point3<f64>],
    start: &Vector3<f64>,
    travel: &Vector3<f64>,
) -> Option<usize> {
    if pieces.is_empty() || rotated.is_empty() {
        return None;
    }
    let (all_lo, all_hi) = segments_bounds(rotated, start, travel);
    let near: Vec<&ConvexFaces> = pieces
        .iter()
        .filter(|c| !(0..3).any(|k| all_lo[k] > c.hi[k] || all_hi[k] < c.lo[k]))
        .collect();
    if near.is_empty() {
        return None;
    }
    // Whether a segment enters a piece does not depend on the order of its faces (the segment
    // enters when no face parallel to it has it outside and the latest entry `f0`, a maximum,
    // comes before the earliest exit `f1`, a minimum), so each piece tries first the face that
    // last proved a segment outside: neighbouring points of the hand are usually outside by the
    // same face, and the loop stops there.
    let mut lead = vec![0usize; near.len()];
    rotated.iter().position(|r| {
        let p0 = r + start;
        let p1 = p0 + travel;
        let (lo, hi) = (p0.coords.inf(&p1.coords), p0.coords.sup(&p1.coords));
        near.iter().zip(lead.iter_mut()).any(|(c, lead)| {
            if (0..3).any(|k| lo[k] > c.hi[k] || hi[k] < c.lo[k]) {
                return false;
            }
            let (mut f0, mut f1) = (0.0f64, 1.0f64);
            let first = (*lead).min(c.faces.len());
            for j in (first..c.faces.len()).chain(0..first) {
                let (n, d) = &c.faces[j];
                // n · (p0 + travel f) < d − margin
                let s0 = n.dot(&p0.coords) - (d - BOX_MARGIN_M);
                let ds = n.dot(travel);
                if ds == 0.0 {
                    if s0 >= 0.0 {
                        *lead = j;
                        return false;
                    }
                    continue;
                }
                let f = -s0 / ds;
                if ds > 0.0 {
                    f1 = f1.min(f);
                } else {
                    f0 = f0.max(f);
                }
                if f0 >= f1 {
                    *lead = j;
                    return false;
                }
            }
            true
        })
    })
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
        self.behind_surface_at(points, &hand.rotation, &hand.translation.vector, margin_m)
    }

    /// [`Scene::behind_surface`] with the hand given by its rotation and translation, bit for bit
    /// (`hand * p` is `rotation * p + translation`).
    pub fn behind_surface_at(
        &self,
        points: &[Point3<f64>],
        rotation: &UnitQuaternion<f64>,
        translation: &Vector3<f64>,
        margin_m: f64,
    ) -> bool {
        self.behind_surface_rotated(
            points.iter().map(|p| rotation.transform_point(p)),
            translation,
            margin_m,
        )
    }

    /// [`Scene::behind_surface`] of points already rotated into the camera's axes
    /// (`hand.rotation * p`), placed by adding `translation` (`hand.translation`): one rotation
    /// of the hand's points serves every pose along the approach.
    ///
    /// A point no deeper than the nearest node of the grid plus the margin is in front of every
    /// square, so it is passed over before it is projected (the same answer: `hi ≥` that node's
    /// depth in every square, and f32 rounding is monotone).
    pub fn behind_surface_rotated(
        &self,
        rotated: impl IntoIterator<Item = Point3<f64>>,
        translation: &Vector3<f64>,
        margin_m: f64,
    ) -> bool {
        self.first_behind_surface(rotated, translation, margin_m)
            .is_some()
    }

    /// [`Scene::behind_surface_rotated`], saying which point (its index in `rotated`) was
    /// found first behind the surface: a caller trying many similar poses can try that point
    /// first next time (the answer does not depend on the order of the points).
    pub fn first_behind_surface(
        &self,
        rotated: impl IntoIterator<Item = Point3<f64>>,
        translation: &Vector3<f64>,
        margin_m: f64,
    ) -> Option<usize> {
        let g = &self.mesh.grid;
        if g.nx < 2 || g.ny < 2 {
            return None;
        }
        let s = f64::from(g.stride);
        let margin = margin_m as f32;
        let nearest = self.mesh.nearest_z();
        let shallow = nearest + margin;
        rotated.into_iter().position(|r| {
            let q = r + translation;
            // A NaN is passed over, as `project` passes it over.
            if q.z.is_nan() || q.z as f32 <= shallow {
                return false;
            }
            let Some(px) = self.camera.project(&q) else {
                return false;
            };
            let (fi, fj) = ((px.x - f64::from(g.x0)) / s, (px.y - f64::from(g.y0)) / s);
            // `floor` of a value ≥ 0 is its truncation (`as`), and `floor(x) < 0` is `x < 0`
            // (a NaN passes both as before and casts to 0): the same square, without a call to
            // the library's `floor` per point.
            if fi < 0.0 || fj < 0.0 {
                return false;
            }
            g.square_far_z(fi as i64, fj as i64)
                .is_some_and(|hi| q.z as f32 > hi + margin)
        })
    }

    /// The target's hidden pieces ([`Scene::hidden_pieces`]) as [`ConvexFaces`], for
    /// [`points_enter_convex`]; a piece without faces is left out (the prune then says nothing
    /// about it).
    pub fn hidden_faces(&self) -> Vec<ConvexFaces> {
        self.hidden
            .iter()
            .filter_map(|h| {
                let faces = super::exact::halfspaces(h.as_ref())?;
                let b = h.compute_local_aabb();
                let v = |p: parry3d::math::Vector| {
                    Vector3::new(f64::from(p.x), f64::from(p.y), f64::from(p.z))
                };
                Some(ConvexFaces {
                    lo: v(b.mins),
                    hi: v(b.maxs),
                    faces,
                })
            })
            .collect()
    }

    /// Whether any of the `rotated` points (hand frame, turned into the camera's axes), placed
    /// at `start` and moved by `travel · f` for some `f` in `[0, 1]`, comes more than
    /// [`BOX_MARGIN_M`] inside one of the container's boxes: then the gripper (each point is
    /// part of it) meets that box on that stretch of the approach, and the exact sweep finds
    /// the contact too. Exact: a slab test of each point's segment against each box.
    pub fn points_enter_boxes(
        &self,
        rotated: &[Point3<f64>],
        start: &Vector3<f64>,
        travel: &Vector3<f64>,
    ) -> bool {
        self.first_point_entering_box(rotated, start, travel)
            .is_some()
    }

    /// [`Scene::points_enter_boxes`], with the index of a point (in `rotated`) that enters a
    /// box: the first one in `rotated`'s order that enters the first box any point enters.
    pub fn first_point_entering_box(
        &self,
        rotated: &[Point3<f64>],
        start: &Vector3<f64>,
        travel: &Vector3<f64>,
    ) -> Option<usize> {
        if self.boxes.is_empty() || rotated.is_empty() {
            return None;
        }
        let (all_lo, all_hi) = segments_bounds(rotated, start, travel);
        self.boxes.iter().find_map(|(pose, shape)| {
            let cuboid = shape.as_cuboid()?;
            let he = cuboid.half_extents;
            let h = [
                f64::from(he.x) - BOX_MARGIN_M,
                f64::from(he.y) - BOX_MARGIN_M,
                f64::from(he.z) - BOX_MARGIN_M,
            ];
            if h.iter().any(|h| *h <= 0.0) {
                return None;
            }
            let iso = pose_from_glam(pose);
            let d = iso.rotation.inverse_transform_vector(travel);
            // The box's bounding box in the camera frame (|R| h about its centre), to pass over
            // the points whose segment's bounding box is apart from it before turning them.
            let m = iso.rotation.to_rotation_matrix().into_inner().abs();
            let reach = m * Vector3::new(h[0], h[1], h[2]);
            let (blo, bhi) = (
                iso.translation.vector - reach,
                iso.translation.vector + reach,
            );
            // No point's segment meets the box's bounding box when all of them together miss it.
            if (0..3)
                .any(|k| all_lo[k] > bhi[k] + BOX_MARGIN_M || all_hi[k] < blo[k] - BOX_MARGIN_M)
            {
                return None;
            }
            rotated.iter().position(|r| {
                let p0 = r + start;
                let p1 = p0 + travel;
                let apart = (0..3).any(|k| {
                    p0[k].min(p1[k]) > bhi[k] + BOX_MARGIN_M
                        || p0[k].max(p1[k]) < blo[k] - BOX_MARGIN_M
                });
                if apart {
                    return false;
                }
                let p = iso.inverse_transform_point(&p0);
                let (mut lo, mut hi) = (0.0f64, 1.0f64);
                for k in 0..3 {
                    if d[k] == 0.0 {
                        if p[k].abs() >= h[k] {
                            return false;
                        }
                        continue;
                    }
                    let (a, b) = ((-h[k] - p[k]) / d[k], (h[k] - p[k]) / d[k]);
                    lo = lo.max(a.min(b));
                    hi = hi.min(a.max(b));
                    if lo >= hi {
                        return false;
                    }
                }
                true
            })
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

    /// The box prune never rejects a pose whose exact sweep is free, and it rejects most of
    /// those whose sweep meets a wall: hands at many places, depths and tilts beside and into
    /// two walls of a container on the fixture's table, each point's whole stretch of the
    /// approach tested.
    #[test]
    fn the_box_prune_only_rejects_what_the_sweep_rejects() {
        use crate::container::ContainerBox;
        let (cam, depth) = block_scene();
        let g = Gripper::parallel_boxes("t", 0.08, 0.05, 0.02, 0.01, 0.02, 0.02, 70.0);
        let walls = [
            ContainerBox {
                pose: Isometry3::new(Vector3::new(0.05, 0.0, 0.66), Vector3::new(0.0, 0.0, 0.3)),
                half_extents_m: [0.005, 0.12, 0.04],
            },
            ContainerBox {
                pose: Isometry3::new(Vector3::new(-0.09, 0.03, 0.65), Vector3::zeros()),
                half_extents_m: [0.1, 0.004, 0.05],
            },
        ];
        let scene = Scene::from_depth(
            &depth,
            &cam,
            &crate::collide::fixtures::empty_profile(0.65),
            &g,
            None,
            &walls,
            &SceneOptions {
                region: false,
                ..Default::default()
            },
            &crate::collide::CollideOptions::default(),
        )
        .unwrap();
        let pts = gripper_samples(&g, 0.05, 0.004);
        let (mut pruned, mut swept) = (0, 0);
        for ix in -8..=8 {
            for iy in -5..=5 {
                for (tilt, z) in [(0.0, 0.58), (0.0, 0.64), (0.4, 0.62), (-0.6, 0.66)] {
                    let hand = Isometry3::new(
                        Vector3::new(f64::from(ix) * 0.015, f64::from(iy) * 0.015, z),
                        Vector3::new(tilt, 0.2 * tilt, 0.0),
                    );
                    let a_m = 0.1;
                    let zax = hand.rotation * Vector3::z();
                    let rotated: Vec<_> = pts
                        .iter()
                        .map(|p| hand.rotation.transform_point(p))
                        .collect();
                    let start = hand.translation.vector - zax * a_m;
                    let prune = scene.points_enter_boxes(&rotated, &start, &(zax * a_m));
                    let exact = scene.gripper_collides(&g, &hand, 0.05, a_m);
                    assert!(!prune || exact, "pruned a free pose {hand:?}");
                    pruned += usize::from(prune);
                    swept += usize::from(exact);
                }
            }
        }
        assert!(pruned > 100 && swept > pruned, "{pruned} pruned of {swept}");
    }

    /// The convex prune against a dense walk along each segment: a point that comes 0.2 mm
    /// inside a tilted box on its way is always found, and every point found comes at least
    /// 0.1 mm inside somewhere, less the walk's 0.05 mm step (segments through, beside and
    /// ending inside the box).
    #[test]
    fn the_convex_prune_finds_exactly_the_segments_that_enter() {
        let pose = Isometry3::new(Vector3::new(0.01, -0.02, 0.6), Vector3::new(0.3, -0.2, 0.5));
        let he = [0.03, 0.02, 0.05];
        let mut verts = Vec::new();
        for k in 0..8 {
            let s = |b: usize, h: f64| if (k >> b) & 1 == 1 { h } else { -h };
            verts.push(pose * Point3::new(s(0, he[0]), s(1, he[1]), s(2, he[2])));
        }
        let hull = parry3d::shape::ConvexPolyhedron::from_convex_hull(
            &verts
                .iter()
                .map(|p| parry3d::math::Vector::new(p.x as f32, p.y as f32, p.z as f32))
                .collect::<Vec<_>>(),
        )
        .unwrap();
        let faces = crate::collide::exact::halfspaces(&hull).unwrap();
        let depth_inside = |q: &Point3<f64>| {
            faces
                .iter()
                .map(|(n, d)| d - n.dot(&q.coords))
                .fold(f64::INFINITY, f64::min)
        };
        let piece = ConvexFaces {
            lo: Vector3::new(-1.0, -1.0, 0.0),
            hi: Vector3::new(1.0, 1.0, 2.0),
            faces: faces.clone(),
        };
        let (mut found, mut n) = (0, 0);
        for i in 0..40 {
            // This row's points as one set about the row's first start: the first found is the
            // first of them found alone.
            let base = Vector3::new(-0.08 + 0.004 * f64::from(i), -0.1, 0.45);
            let mut row_points = Vec::new();
            let mut first_alone = None;
            let row_travel = Vector3::new(0.02 * (f64::from(i) - 20.0) / 20.0, 0.01, 0.15);
            for j in 0..40 {
                let start = Vector3::new(
                    -0.08 + 0.004 * f64::from(i),
                    -0.1 + 0.005 * f64::from(j),
                    0.45,
                );
                let travel = Vector3::new(0.02 * (f64::from(i) - 20.0) / 20.0, 0.01, 0.15);
                let p = Point3::origin();
                let prune =
                    points_enter_convex(std::slice::from_ref(&piece), &[p], &start, &travel);
                let deepest = (0..=3000)
                    .map(|k| depth_inside(&(p + start + travel * (f64::from(k) / 3000.0))))
                    .fold(f64::NEG_INFINITY, f64::max);
                if deepest > 2e-4 {
                    assert!(prune, "missed a segment {start:?} + {travel:?} ({deepest})");
                }
                if prune {
                    assert!(deepest > 1e-4 - 6e-5, "{start:?} {deepest}");
                    found += 1;
                }
                n += 1;
                let r = Point3::from(start - base);
                if first_alone.is_none()
                    && points_enter_convex(std::slice::from_ref(&piece), &[r], &base, &travel)
                {
                    first_alone = Some(j as usize);
                }
                row_points.push(r);
            }
            assert_eq!(
                first_point_entering_convex(
                    std::slice::from_ref(&piece),
                    &row_points,
                    &base,
                    &row_travel
                ),
                first_alone,
                "row {i}"
            );
        }
        assert!(found > 100 && found < n - 100, "{found} of {n}");
    }
    /// `first_behind_surface` finds the point a search with `floor` for the grid square finds
    /// (the code before the truncation), for the gripper's points at hands all over and well
    /// beyond the meshed grid (left of and above its first node too, where the floor and the
    /// truncation of a negative index differ), behind and in front of the blocks, and for
    /// single points at NaN and at fractions just either side of the grid's origin.
    #[test]
    fn the_square_found_by_truncation_is_the_one_floor_finds() {
        let (cam, depth) = block_scene();
        let g = Gripper::parallel_boxes("t", 0.08, 0.05, 0.02, 0.01, 0.02, 0.02, 70.0);
        let scene = depth_scene(&depth, &cam, &g, None, &SceneOptions::default());
        let grid = &scene.mesh.grid;
        let floor_search = |pts: &[Point3<f64>], t: &Vector3<f64>, margin_m: f64| {
            let s = f64::from(grid.stride);
            let margin = margin_m as f32;
            let shallow = scene.mesh.nearest_z() + margin;
            pts.iter().position(|r| {
                let q = r + t;
                if q.z.is_nan() || q.z as f32 <= shallow {
                    return false;
                }
                let Some(px) = scene.camera.project(&q) else {
                    return false;
                };
                let (fi, fj) = (
                    ((px.x - f64::from(grid.x0)) / s).floor(),
                    ((px.y - f64::from(grid.y0)) / s).floor(),
                );
                if fi < 0.0 || fj < 0.0 {
                    return false;
                }
                grid.square_far_z(fi as i64, fj as i64)
                    .is_some_and(|hi| q.z as f32 > hi + margin)
            })
        };
        let pts = gripper_samples(&g, 0.05, 0.004);
        let (mut found, mut n) = (0, 0);
        for ix in -30..=30 {
            for iy in -20..=20 {
                for (tilt, z) in [(0.0, 0.64), (0.4, 0.69), (-0.6, 0.75)] {
                    let hand = Isometry3::new(
                        Vector3::new(f64::from(ix) * 0.012, f64::from(iy) * 0.012, z),
                        Vector3::new(tilt, 0.2 * tilt, 0.0),
                    );
                    let rotated: Vec<Point3<f64>> = pts
                        .iter()
                        .map(|p| hand.rotation.transform_point(p))
                        .collect();
                    let t = hand.translation.vector;
                    for margin in [0.003, 0.01] {
                        let want = floor_search(&rotated, &t, margin);
                        let got = scene.first_behind_surface(rotated.iter().copied(), &t, margin);
                        assert_eq!(got, want, "{hand:?}");
                        found += usize::from(got.is_some());
                        n += 1;
                    }
                }
            }
        }
        assert!(found > 500 && found < n - 500, "{found} of {n}");
        // Points on the rays through the grid's origin, a hundredth of a square either side,
        // deep behind the table; and a NaN.
        let s = f64::from(grid.stride);
        for dx in [-1.5, -0.99, -0.01, 0.0, 0.01, 0.99, 1.5] {
            for dy in [-0.5, -0.01, 0.01, 0.5] {
                let px =
                    nalgebra::Point2::new(f64::from(grid.x0) + dx * s, f64::from(grid.y0) + dy * s);
                let one = [cam.back_project(px, 0.9).unwrap()];
                for q in [one, [Point3::new(f64::NAN, 0.0, 0.9)]] {
                    assert_eq!(
                        scene.first_behind_surface(q.iter().copied(), &Vector3::zeros(), 0.003),
                        floor_search(&q, &Vector3::zeros(), 0.003)
                    );
                }
            }
        }
    }
}
