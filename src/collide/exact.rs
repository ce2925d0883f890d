//! Exact intersection tests in f64: the hold test's pre-check, the exhaustive search, and any
//! collision query that must not report a touch that is not there.
//!
//! Why not parry's `intersection_test`: in parry3d 0.31.1 its GJK (f32, `max_dist` 0,
//! `exact_dist` false) reports "intersecting" for a box and a convex polyhedron that are
//! millimetres apart. On the held-out scenes of `girth eval` (seed 9001, 20 scenes) it did so for
//! thousands of open-hand poses against their target, up to 11 mm apart where a separating axis
//! proves the gap (README, "Hold simulation" → "The pre-check"); parry's own `distance` disagreed
//! with it on the same pairs. A "touch" there is a `collision` verdict, so false touches
//! rejected grasps that a real hand closes freely.
//!
//! Here convex shapes are their support functions in f64 (a box, a convex polyhedron: its
//! vertices; a ball: centre and radius) and two of them intersect exactly when the origin lies
//! in their Minkowski difference, which a boolean GJK decides (touching counts as
//! intersecting, as in parry). A GJK that does not settle within [`MAX_ITERATIONS`] (a
//! degenerate simplex) is decided by the separating-axis theorem over the face normals and edge
//! pairs of two polytopes, which is exact for them. Compounds are tested part by part (an f64
//! bounding-box test first). Any other shape (a triangle mesh, a cylinder) falls back to
//! parry's `intersection_test`.

use nalgebra::{Isometry3, Point3, Vector3};
use parry3d::shape::{Shape, SharedShape};

use crate::math::pose_to_glam;

/// GJK iterations before the separating-axis test decides.
pub const MAX_ITERATIONS: usize = 64;

/// A convex shape placed in the world, as a support function in f64.
#[derive(Debug, Clone)]
enum Convex {
    /// The convex hull of these points (a box's 8 corners, a polyhedron's vertices), with the
    /// face normals and edge directions the separating-axis fallback needs.
    Hull {
        points: Vec<Vector3<f64>>,
        normals: Vec<Vector3<f64>>,
        edges: Vec<Vector3<f64>>,
    },
    /// A ball.
    Ball { centre: Vector3<f64>, radius: f64 },
}

impl Convex {
    fn support(&self, d: &Vector3<f64>) -> Vector3<f64> {
        match self {
            Convex::Hull { points, .. } => {
                let mut best = points[0];
                let mut best_dot = best.dot(d);
                for p in &points[1..] {
                    let v = p.dot(d);
                    if v > best_dot {
                        best_dot = v;
                        best = *p;
                    }
                }
                best
            }
            Convex::Ball { centre, radius } => {
                let n = d.norm();
                if n > 0.0 {
                    centre + d * (radius / n)
                } else {
                    *centre
                }
            }
        }
    }

    fn centre(&self) -> Vector3<f64> {
        match self {
            Convex::Hull { points, .. } => {
                points.iter().sum::<Vector3<f64>>() / points.len() as f64
            }
            Convex::Ball { centre, .. } => *centre,
        }
    }

    /// Axis-aligned bounds.
    fn aabb(&self) -> (Vector3<f64>, Vector3<f64>) {
        match self {
            Convex::Hull { points, .. } => points.iter().fold(
                (
                    Vector3::repeat(f64::INFINITY),
                    Vector3::repeat(f64::NEG_INFINITY),
                ),
                |(lo, hi), p| (lo.inf(p), hi.sup(p)),
            ),
            Convex::Ball { centre, radius } => (
                centre - Vector3::repeat(*radius),
                centre + Vector3::repeat(*radius),
            ),
        }
    }
}

/// `shape` at `pose` as convex pieces in f64, or `None` for a shape handled by parry.
fn convex_pieces(shape: &dyn Shape, pose: &Isometry3<f64>, out: &mut Vec<Convex>) -> bool {
    if let Some(c) = shape.as_cuboid() {
        let h = c.half_extents;
        let h = Vector3::new(f64::from(h.x), f64::from(h.y), f64::from(h.z));
        let mut points = Vec::with_capacity(8);
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for sz in [-1.0, 1.0] {
                    let p = Point3::new(sx * h.x, sy * h.y, sz * h.z);
                    points.push((pose * p).coords);
                }
            }
        }
        let axes: Vec<Vector3<f64>> = [Vector3::x(), Vector3::y(), Vector3::z()]
            .iter()
            .map(|a| pose.rotation * a)
            .collect();
        out.push(Convex::Hull {
            points,
            normals: axes.clone(),
            edges: axes,
        });
        true
    } else if let Some(c) = shape.as_convex_polyhedron() {
        let (v, tris) = c.to_trimesh();
        let points: Vec<Vector3<f64>> = v
            .iter()
            .map(|p| (pose * Point3::new(f64::from(p.x), f64::from(p.y), f64::from(p.z))).coords)
            .collect();
        let mut normals = Vec::new();
        let mut edges = Vec::new();
        for t in &tris {
            let [a, b, c] = t.map(|i| points[i as usize]);
            let n = (b - a).cross(&(c - a));
            if n.norm() > 0.0 {
                normals.push(n.normalize());
            }
            for e in [b - a, c - b, a - c] {
                if e.norm() > 0.0 {
                    edges.push(e.normalize());
                }
            }
        }
        out.push(Convex::Hull {
            points,
            normals,
            edges,
        });
        true
    } else if let Some(b) = shape.as_ball() {
        out.push(Convex::Ball {
            centre: pose.translation.vector,
            radius: f64::from(b.radius),
        });
        true
    } else if let Some(c) = shape.as_compound() {
        for (p, s) in c.shapes() {
            let local = crate::math::pose_from_glam(p);
            if !convex_pieces(s.as_ref(), &(pose * local), out) {
                return false;
            }
        }
        true
    } else {
        false
    }
}

/// Whether `a` at `pose_a` and `b` at `pose_b` intersect or touch (see the module docs).
pub fn intersects(
    a: &SharedShape,
    pose_a: &Isometry3<f64>,
    b: &SharedShape,
    pose_b: &Isometry3<f64>,
) -> bool {
    let (mut pa, mut pb) = (Vec::new(), Vec::new());
    if !convex_pieces(a.as_ref(), pose_a, &mut pa) || !convex_pieces(b.as_ref(), pose_b, &mut pb) {
        // A pair parry cannot test counts as touching.
        return parry3d::query::intersection_test(
            &pose_to_glam(pose_a),
            a.as_ref(),
            &pose_to_glam(pose_b),
            b.as_ref(),
        )
        .map_or(true, |r| r.intersecting);
    }
    let boxes_b: Vec<_> = pb.iter().map(Convex::aabb).collect();
    pa.iter().any(|x| {
        let (lo, hi) = x.aabb();
        pb.iter().zip(&boxes_b).any(|(y, (lo2, hi2))| {
            let apart = (0..3).any(|i| hi[i] < lo2[i] || hi2[i] < lo[i]);
            !apart && convex_intersect(x, y)
        })
    })
}

/// Boolean GJK on the Minkowski difference `a − b`; the separating-axis test when it does not
/// settle.
fn convex_intersect(a: &Convex, b: &Convex) -> bool {
    let support = |d: &Vector3<f64>| a.support(d) - b.support(&-d);
    let mut d = a.centre() - b.centre();
    if d.norm() == 0.0 {
        d = Vector3::x();
    }
    let mut simplex: Vec<Vector3<f64>> = vec![support(&d)];
    d = -simplex[0];
    for _ in 0..MAX_ITERATIONS {
        if d.norm_squared() < 1e-30 {
            // The origin is on the simplex (touching) or the simplex is degenerate: let the
            // exact test decide.
            break;
        }
        let p = support(&d);
        if p.dot(&d) < 0.0 {
            // A separating direction: the difference does not reach the origin.
            return false;
        }
        if simplex.contains(&p) {
            // No progress: degenerate; let the exact test decide.
            break;
        }
        simplex.push(p);
        if let Some(dir) = reduce(&mut simplex) {
            d = dir;
        } else {
            return true;
        }
    }
    sat(a, b)
}

/// Reduces the simplex (newest point last) to the feature nearest the origin and returns the
/// next search direction, or `None` when the simplex (a tetrahedron) contains the origin.
fn reduce(s: &mut Vec<Vector3<f64>>) -> Option<Vector3<f64>> {
    let triple = |a: &Vector3<f64>, b: &Vector3<f64>, c: &Vector3<f64>| a.cross(b).cross(c);
    match s.len() {
        2 => {
            let (b, a) = (s[0], s[1]);
            let (ab, ao) = (b - a, -a);
            if ab.dot(&ao) > 0.0 {
                Some(triple(&ab, &ao, &ab))
            } else {
                *s = vec![a];
                Some(ao)
            }
        }
        3 => Some(triangle(s)),
        4 => {
            let (d, c, b, a) = (s[0], s[1], s[2], s[3]);
            let ao = -a;
            // Outward normals of the three faces through the newest point.
            for (p, q, r) in [(b, c, d), (c, d, b), (d, b, c)] {
                let mut n = (p - a).cross(&(q - a));
                if n.dot(&(r - a)) > 0.0 {
                    n = -n;
                }
                if n.dot(&ao) > 0.0 {
                    *s = vec![q, p, a];
                    return Some(triangle(s));
                }
            }
            None
        }
        _ => unreachable!("a simplex has 2 to 4 points here"),
    }
}

/// The triangle case of [`reduce`] (`[c, b, a]`, `a` newest).
fn triangle(s: &mut Vec<Vector3<f64>>) -> Vector3<f64> {
    let triple = |a: &Vector3<f64>, b: &Vector3<f64>, c: &Vector3<f64>| a.cross(b).cross(c);
    let (c, b, a) = (s[0], s[1], s[2]);
    let (ab, ac, ao) = (b - a, c - a, -a);
    let abc = ab.cross(&ac);
    let edge = |s: &mut Vec<Vector3<f64>>, p: Vector3<f64>, ap: Vector3<f64>| {
        if ap.dot(&ao) > 0.0 {
            *s = vec![p, a];
            triple(&ap, &ao, &ap)
        } else {
            *s = vec![a];
            ao
        }
    };
    if abc.cross(&ac).dot(&ao) > 0.0 {
        if ac.dot(&ao) > 0.0 {
            *s = vec![c, a];
            triple(&ac, &ao, &ac)
        } else {
            edge(s, b, ab)
        }
    } else if ab.cross(&abc).dot(&ao) > 0.0 {
        edge(s, b, ab)
    } else if abc.dot(&ao) > 0.0 {
        abc
    } else {
        *s = vec![b, c, a];
        -abc
    }
}

/// The separating-axis test: exact for two polytopes (every face normal and edge pair); a ball
/// against anything is tested along the direction between the nearest points GJK cannot give
/// here, so it is approximated by the polytope's axes and the centre direction.
fn sat(a: &Convex, b: &Convex) -> bool {
    let parts = |c: &Convex| -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
        match c {
            Convex::Hull { normals, edges, .. } => (normals.clone(), edges.clone()),
            Convex::Ball { .. } => (Vec::new(), Vec::new()),
        }
    };
    let (na, ea) = parts(a);
    let (nb, eb) = parts(b);
    let separates = |ax: &Vector3<f64>| {
        let n = ax.norm();
        if n < 1e-12 {
            return false;
        }
        let ax = ax / n;
        let hi_a = a.support(&ax).dot(&ax);
        let lo_a = a.support(&-ax).dot(&ax);
        let hi_b = b.support(&ax).dot(&ax);
        let lo_b = b.support(&-ax).dot(&ax);
        hi_a < lo_b || hi_b < lo_a
    };
    if na.iter().chain(&nb).any(separates) || separates(&(a.centre() - b.centre())) {
        return false;
    }
    !ea.iter().any(|x| eb.iter().any(|y| separates(&x.cross(y))))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(h: f32) -> SharedShape {
        SharedShape::cuboid(h, h, h)
    }

    #[test]
    fn boxes_a_millimetre_apart_do_not_touch_and_a_millimetre_in_do() {
        let a = cube(0.01);
        let rot = nalgebra::UnitQuaternion::from_euler_angles(0.3, -0.7, 1.1);
        let at = |x: f64| Isometry3::from_parts(nalgebra::Translation3::new(x, 0.0, 0.0), rot);
        // The rotated cube's extent along x.
        let pts = {
            let mut v = Vec::new();
            convex_pieces(a.as_ref(), &at(0.0), &mut v);
            v
        };
        let reach = pts[0].support(&Vector3::x()).x;
        let id = Isometry3::identity();
        assert!(!intersects(&a, &id, &a, &at(0.01 + reach + 1e-3)));
        assert!(intersects(&a, &id, &a, &at(0.01 + reach - 1e-3)));
        let ball = SharedShape::ball(0.02);
        let t = |x: f64| Isometry3::translation(x, 0.0, 0.0);
        assert!(!intersects(&ball, &id, &a, &t(0.0301)));
        assert!(intersects(&ball, &id, &a, &t(0.0299)));
    }
}
