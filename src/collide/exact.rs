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
//! bounding-box test first). A triangle mesh against convex pieces is tested triangle by
//! triangle, each triangle a three-vertex polytope: parry's BVH picks the triangles whose boxes
//! meet the piece's (its false positives cost time, never a wrong answer), the piece's extent
//! along its own three axes culls most of them, and the GJK above decides the rest. Any other
//! pair (mesh against mesh, a cylinder) falls back to parry's `intersection_test`.
//!
//! [`sweep_intersects`] asks the same of a shape moved along a straight line: the volume a convex
//! piece sweeps under a translation is the convex hull of the piece at both ends (a ball's is a
//! capsule), so the swept test is the same exact test on that hull.

use nalgebra::{Isometry3, Point3, Vector3};
use parry3d::bounding_volume::Aabb;
use parry3d::math::Vector;
use parry3d::query::ShapeCastOptions;
use parry3d::shape::{Shape, SharedShape, TriMesh};

use crate::math::{pose_to_glam, to_glam};

/// GJK iterations before the separating-axis test decides.
pub const MAX_ITERATIONS: usize = 64;

/// A convex shape placed in the world, as a support function in f64.
#[derive(Debug, Clone)]
enum Convex {
    /// The convex hull of a polytope's points (a box's 8 corners, a polyhedron's vertices)
    /// swept by `travel` (zero: not swept), the hull of the points at both ends, kept implicit:
    /// its support in `d` is the points' support plus `travel` when `travel · d > 0`.
    Hull {
        /// The points, face normals and edge directions (shared by every sweep of the piece).
        data: std::sync::Arc<HullData>,
        travel: Vector3<f64>,
        /// The shape's own axes (its pose's rotation) and the swept hull's extent `[lo, hi]`
        /// along each: a separating-axis cull for triangles.
        frame: Frame,
    },
    /// A ball.
    Ball { centre: Vector3<f64>, radius: f64 },
    /// A ball swept from `a` to `b`.
    Capsule {
        a: Vector3<f64>,
        b: Vector3<f64>,
        radius: f64,
    },
    /// A triangle (of a mesh).
    Tri([Vector3<f64>; 3]),
}

/// A placed polytope: its vertices, and the face normals and edge directions the
/// separating-axis fallback needs.
#[derive(Debug)]
struct HullData {
    points: Vec<Vector3<f64>>,
    /// The points' coordinates, each axis in its own array, for [`HullData::support`].
    xyz: [Vec<f64>; 3],
    /// The points' mean, as `points.iter().sum() / len` gives it.
    mean: Vector3<f64>,
    normals: Vec<Vector3<f64>>,
    edges: Vec<Vector3<f64>>,
}

/// Independent running maxima in [`HullData::support`].
const SUPPORT_LANES: usize = 4;

impl HullData {
    fn new(
        points: Vec<Vector3<f64>>,
        normals: Vec<Vector3<f64>>,
        edges: Vec<Vector3<f64>>,
    ) -> Self {
        let xyz = [0, 1, 2].map(|k| points.iter().map(|p| p[k]).collect());
        let mean = points.iter().sum::<Vector3<f64>>() / points.len() as f64;
        Self {
            points,
            xyz,
            mean,
            normals,
            edges,
        }
    }

    /// The first point of the largest `p · d` (the first of equal ones; the first point when
    /// its product is NaN), each product computed as `p.dot(d)` does, `(x·dx + y·dy) + z·dz`: a
    /// scan of the points in order, in [`SUPPORT_LANES`] interleaved runs (point `i` in run `i`
    /// mod lanes) whose maxima are then merged, the lower index winning a tie.
    fn support(&self, d: &Vector3<f64>) -> Vector3<f64> {
        let [xs, ys, zs] = &self.xyz;
        let n = xs.len().min(ys.len()).min(zs.len());
        let dot = |i: usize| xs[i] * d.x + ys[i] * d.y + zs[i] * d.z;
        if dot(0).is_nan() {
            return self.points[0];
        }
        let mut best = [f64::NEG_INFINITY; SUPPORT_LANES];
        let mut at = [0usize; SUPPORT_LANES];
        let full = n / SUPPORT_LANES * SUPPORT_LANES;
        for c in (0..full).step_by(SUPPORT_LANES) {
            for l in 0..SUPPORT_LANES {
                let v = dot(c + l);
                if v > best[l] {
                    best[l] = v;
                    at[l] = c + l;
                }
            }
        }
        for i in full..n {
            let l = i - full;
            let v = dot(i);
            if v > best[l] {
                best[l] = v;
                at[l] = i;
            }
        }
        let (mut v, mut i) = (best[0], at[0]);
        for l in 1..SUPPORT_LANES {
            if best[l] > v || (best[l] == v && at[l] < i) {
                (v, i) = (best[l], at[l]);
            }
        }
        self.points[i]
    }
}

/// Three axes and a body's extent along each.
#[derive(Debug, Clone, Copy)]
struct Frame {
    axes: [Vector3<f64>; 3],
    lo: [f64; 3],
    hi: [f64; 3],
}

impl Frame {
    /// The extent of the body moved by `travel` as well (the hull of both ends).
    fn swept(&self, travel: &Vector3<f64>) -> Self {
        let mut out = *self;
        for k in 0..3 {
            let s = self.axes[k].dot(travel);
            out.lo[k] = self.lo[k].min(self.lo[k] + s);
            out.hi[k] = self.hi[k].max(self.hi[k] + s);
        }
        out
    }

    fn of(axes: [Vector3<f64>; 3], points: &[Vector3<f64>]) -> Self {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in points {
            for k in 0..3 {
                let v = axes[k].dot(p);
                lo[k] = lo[k].min(v);
                hi[k] = hi[k].max(v);
            }
        }
        Self { axes, lo, hi }
    }

    /// Whether one of the axes separates the triangle from the body.
    fn separates(&self, t: &[Vector3<f64>; 3]) -> bool {
        self.separates_by(t, 0.0)
    }

    /// Whether one of the axes separates the triangle from the body by more than `gap`.
    fn separates_by(&self, t: &[Vector3<f64>; 3], gap: f64) -> bool {
        (0..3).any(|k| {
            let [a, b, c] = t.map(|p| self.axes[k].dot(&p));
            a.max(b).max(c) < self.lo[k] - gap || a.min(b).min(c) > self.hi[k] + gap
        })
    }
}

impl Convex {
    fn support(&self, d: &Vector3<f64>) -> Vector3<f64> {
        match self {
            Convex::Hull { data, travel, .. } => {
                let p = data.support(d);
                if travel.dot(d) > 0.0 { p + travel } else { p }
            }
            Convex::Ball { centre, radius } => {
                let n = d.norm();
                if n > 0.0 {
                    centre + d * (radius / n)
                } else {
                    *centre
                }
            }
            Convex::Capsule { a, b, radius } => {
                let end = if (b - a).dot(d) > 0.0 { b } else { a };
                let n = d.norm();
                if n > 0.0 {
                    end + d * (radius / n)
                } else {
                    *end
                }
            }
            Convex::Tri(v) => {
                let (da, db, dc) = (v[0].dot(d), v[1].dot(d), v[2].dot(d));
                if da >= db && da >= dc {
                    v[0]
                } else if db >= dc {
                    v[1]
                } else {
                    v[2]
                }
            }
        }
    }

    fn centre(&self) -> Vector3<f64> {
        match self {
            Convex::Hull { data, travel, .. } => data.mean + travel / 2.0,
            Convex::Ball { centre, .. } => *centre,
            Convex::Capsule { a, b, .. } => (a + b) / 2.0,
            Convex::Tri(v) => (v[0] + v[1] + v[2]) / 3.0,
        }
    }

    /// The volume this piece sweeps moved by `travel` (the hull of both ends).
    fn swept(&self, travel: &Vector3<f64>) -> Convex {
        if travel.norm_squared() == 0.0 {
            return self.clone();
        }
        match self {
            Convex::Hull {
                data,
                travel: t0,
                frame,
            } => {
                assert!(t0.norm_squared() == 0.0, "a swept piece is not swept again");
                Convex::Hull {
                    data: data.clone(),
                    travel: *travel,
                    frame: frame.swept(travel),
                }
            }
            Convex::Ball { centre, radius } => Convex::Capsule {
                a: *centre,
                b: centre + travel,
                radius: *radius,
            },
            Convex::Capsule { .. } | Convex::Tri(_) => {
                unreachable!("only a gripper's own pieces are swept")
            }
        }
    }

    /// Whether this piece's own axes prove it apart from a triangle (a cheap, exact cull).
    fn culls(&self, t: &[Vector3<f64>; 3]) -> bool {
        match self {
            Convex::Hull { frame, .. } => frame.separates(t),
            _ => false,
        }
    }

    /// Whether this piece's own axes prove it farther than `gap` from a triangle.
    fn culls_by(&self, t: &[Vector3<f64>; 3], gap: f64) -> bool {
        match self {
            Convex::Hull { frame, .. } => frame.separates_by(t, gap),
            _ => false,
        }
    }

    /// Axis-aligned bounds.
    fn aabb(&self) -> (Vector3<f64>, Vector3<f64>) {
        match self {
            Convex::Hull { data, travel, .. } => {
                let (lo, hi) = data.points.iter().fold(
                    (
                        Vector3::repeat(f64::INFINITY),
                        Vector3::repeat(f64::NEG_INFINITY),
                    ),
                    |(lo, hi), p| (lo.inf(p), hi.sup(p)),
                );
                (lo.inf(&(lo + travel)), hi.sup(&(hi + travel)))
            }
            Convex::Ball { centre, radius } => (
                centre - Vector3::repeat(*radius),
                centre + Vector3::repeat(*radius),
            ),
            Convex::Capsule { a, b, radius } => (
                a.inf(b) - Vector3::repeat(*radius),
                a.sup(b) + Vector3::repeat(*radius),
            ),
            Convex::Tri(v) => (v[0].inf(&v[1]).inf(&v[2]), v[0].sup(&v[1]).sup(&v[2])),
        }
    }

    /// Axis-aligned bounds in the frame `inv` maps to.
    fn aabb_in(&self, inv: &Isometry3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let r = match self {
            Convex::Ball { radius, .. } | Convex::Capsule { radius, .. } => *radius,
            _ => 0.0,
        };
        let pts: Vec<Vector3<f64>> = match self {
            Convex::Hull { data, travel, .. } => {
                let (lo, hi) = data.points.iter().fold(
                    (
                        Vector3::repeat(f64::INFINITY),
                        Vector3::repeat(f64::NEG_INFINITY),
                    ),
                    |(lo, hi), p| {
                        let q = (inv * Point3::from(*p)).coords;
                        (lo.inf(&q), hi.sup(&q))
                    },
                );
                let t = inv.rotation * travel;
                return (lo.inf(&(lo + t)), hi.sup(&(hi + t)));
            }
            Convex::Ball { centre, .. } => vec![*centre],
            Convex::Capsule { a, b, .. } => vec![*a, *b],
            Convex::Tri(v) => v.to_vec(),
        };
        let (lo, hi) = pts.iter().fold(
            (
                Vector3::repeat(f64::INFINITY),
                Vector3::repeat(f64::NEG_INFINITY),
            ),
            |(lo, hi), p| {
                let q = (inv * Point3::from(*p)).coords;
                (lo.inf(&q), hi.sup(&q))
            },
        );
        (lo - Vector3::repeat(r), hi + Vector3::repeat(r))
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
        let frame = Frame::of([axes[0], axes[1], axes[2]], &points);
        out.push(Convex::Hull {
            data: std::sync::Arc::new(HullData::new(points, axes.clone(), axes)),
            travel: Vector3::zeros(),
            frame,
        });
        true
    } else if let Some(c) = shape.as_convex_polyhedron() {
        let f = |v: &Vector| Vector3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z));
        let points: Vec<Vector3<f64>> = c
            .points()
            .iter()
            .map(|p| (pose * Point3::from(f(p))).coords)
            .collect();
        // parry's faces (coplanar triangles merged) and edges: the polytope's own, each once.
        let normals: Vec<Vector3<f64>> = c
            .faces()
            .iter()
            .map(|face| pose.rotation * f(&face.normal))
            .filter(|n| n.norm() > 0.0)
            .map(|n| n.normalize())
            .collect();
        let edges: Vec<Vector3<f64>> = c
            .edges()
            .iter()
            .map(|e| pose.rotation * f(&e.dir))
            .filter(|n| n.norm() > 0.0)
            .map(|n| n.normalize())
            .collect();
        let frame = Frame::of(
            [
                pose.rotation * Vector3::x(),
                pose.rotation * Vector3::y(),
                pose.rotation * Vector3::z(),
            ],
            &points,
        );
        out.push(Convex::Hull {
            data: std::sync::Arc::new(HullData::new(points, normals, edges)),
            travel: Vector3::zeros(),
            frame,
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

/// A shape at a pose, as the exact tests take it.
enum Placed<'a> {
    Convex(Vec<Convex>),
    Mesh(&'a TriMesh, Isometry3<f64>),
    Other,
}

fn place<'a>(shape: &'a dyn Shape, pose: &Isometry3<f64>) -> Placed<'a> {
    let mut pieces = Vec::new();
    if convex_pieces(shape, pose, &mut pieces) {
        Placed::Convex(pieces)
    } else if let Some(m) = shape.as_trimesh() {
        Placed::Mesh(m, *pose)
    } else {
        Placed::Other
    }
}

/// Whether `a` at `pose_a` and `b` at `pose_b` intersect or touch (see the module docs).
pub fn intersects(
    a: &SharedShape,
    pose_a: &Isometry3<f64>,
    b: &SharedShape,
    pose_b: &Isometry3<f64>,
) -> bool {
    intersects_dyn(a.as_ref(), pose_a, b.as_ref(), pose_b)
}

/// [`intersects`] for shapes by reference.
pub fn intersects_dyn(
    a: &dyn Shape,
    pose_a: &Isometry3<f64>,
    b: &dyn Shape,
    pose_b: &Isometry3<f64>,
) -> bool {
    match (place(a, pose_a), place(b, pose_b)) {
        (Placed::Convex(pa), Placed::Convex(pb)) => pieces_intersect(&pa, &pb),
        (Placed::Convex(p), Placed::Mesh(m, at)) | (Placed::Mesh(m, at), Placed::Convex(p)) => {
            pieces_touch_mesh(&p, m, &at)
        }
        // A pair parry cannot test counts as touching.
        _ => parry3d::query::intersection_test(&pose_to_glam(pose_a), a, &pose_to_glam(pose_b), b)
            .map_or(true, |r| r.intersecting),
    }
}

/// Whether `a`, moved from `start` by `travel` (a straight line, no turn), touches `b` at
/// `pose_b` anywhere on the way, ends included (see the module docs). A shape that is not
/// convex pieces, or a pair the exact test does not cover, is asked of parry's shape cast.
pub fn sweep_intersects(
    a: &dyn Shape,
    start: &Isometry3<f64>,
    travel: &Vector3<f64>,
    b: &dyn Shape,
    pose_b: &Isometry3<f64>,
) -> bool {
    let Placed::Convex(pa) = place(a, start) else {
        return parry_sweep(a, start, travel, b, pose_b);
    };
    let swept: Vec<Convex> = pa.iter().map(|p| p.swept(travel)).collect();
    match place(b, pose_b) {
        Placed::Convex(pb) => pieces_intersect(&swept, &pb),
        Placed::Mesh(m, at) => pieces_touch_mesh(&swept, m, &at),
        Placed::Other => parry_sweep(a, start, travel, b, pose_b),
    }
}

/// A shape placed once as convex pieces, to be swept or tested many times (the bisection of a
/// first contact asks the same shape at many fractions of its travel).
#[derive(Debug, Clone)]
pub struct Pieces(Vec<Convex>);

impl Pieces {
    /// `shape` at `pose` as convex pieces, `None` for a shape that is not (a mesh, a cylinder).
    pub fn of(shape: &dyn Shape, pose: &Isometry3<f64>) -> Option<Self> {
        let mut out = Vec::new();
        convex_pieces(shape, pose, &mut out).then_some(Self(out))
    }

    /// [`sweep_intersects`] of these pieces moved by `travel` against `b` at `pose_b`; `None`
    /// when `b` is neither convex pieces nor a triangle mesh (ask [`sweep_intersects`]).
    pub fn sweep_touches(
        &self,
        travel: &Vector3<f64>,
        b: &dyn Shape,
        pose_b: &Isometry3<f64>,
    ) -> Option<bool> {
        let swept: Vec<Convex> = self.0.iter().map(|p| p.swept(travel)).collect();
        match place(b, pose_b) {
            Placed::Convex(pb) => Some(pieces_intersect(&swept, &pb)),
            Placed::Mesh(m, at) => Some(pieces_touch_mesh(&swept, m, &at)),
            Placed::Other => None,
        }
    }
    /// [`Pieces::sweep_touches`] against `b` already placed as convex pieces (the same test
    /// without converting `b` again: the scene places its fixed convex obstacles once).
    pub fn sweep_touches_pieces(&self, travel: &Vector3<f64>, b: &Pieces) -> bool {
        let swept: Vec<Convex> = self.0.iter().map(|p| p.swept(travel)).collect();
        pieces_intersect(&swept, &b.0)
    }

    /// The nearest these pieces, moved by `travel` (their whole swept volume, both ends
    /// included), come to `b` at `pose_b`: `Some(Some(_))` when within `max_m`, `Some(None)` when
    /// farther, `None` when `b` is neither convex pieces nor a triangle mesh. Exact in f64 (see
    /// `convex_distance`): 0 when they touch.
    pub fn sweep_nearest(
        &self,
        travel: &Vector3<f64>,
        b: &dyn Shape,
        pose_b: &Isometry3<f64>,
        max_m: f64,
    ) -> Option<Option<Nearest>> {
        let swept: Vec<Convex> = self.0.iter().map(|p| p.swept(travel)).collect();
        match place(b, pose_b) {
            Placed::Convex(pb) => Some(pieces_nearest(&swept, &pb, max_m)),
            Placed::Mesh(m, at) => Some(pieces_nearest_mesh(&swept, m, &at, max_m)),
            Placed::Other => None,
        }
    }

    /// The pieces' centre (the mean of their centres).
    pub fn centre(&self) -> Vector3<f64> {
        self.0.iter().map(Convex::centre).sum::<Vector3<f64>>() / self.0.len().max(1) as f64
    }
}

/// Where a body comes nearest an obstacle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nearest {
    /// The distance, metres (0 when they touch or overlap).
    pub distance_m: f64,
    /// The obstacle's point nearest the body, world frame (when they overlap: the obstacle's
    /// point of the last GJK iterate, a point of the overlap's neighbourhood).
    pub point: Vector3<f64>,
}

/// The nearest any of `pa` comes to any of `pb`, within `max_m`.
fn pieces_nearest(pa: &[Convex], pb: &[Convex], max_m: f64) -> Option<Nearest> {
    let mut best: Option<Nearest> = None;
    let mut limit = max_m;
    for x in pa {
        let (lo, hi) = x.aabb();
        for y in pb {
            let (lo2, hi2) = y.aabb();
            if (0..3).any(|i| hi[i] + limit < lo2[i] || hi2[i] + limit < lo[i]) {
                continue;
            }
            let (d, point) = convex_distance(x, y);
            if d <= limit {
                limit = d;
                best = Some(Nearest {
                    distance_m: d,
                    point,
                });
            }
        }
    }
    best
}

/// The nearest any piece comes to a triangle of `mesh` placed at `at`, within `max_m`.
fn pieces_nearest_mesh(
    pieces: &[Convex],
    mesh: &TriMesh,
    at: &Isometry3<f64>,
    max_m: f64,
) -> Option<Nearest> {
    let inv = at.inverse();
    let vertex =
        |v: Vector| (at * Point3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z))).coords;
    let mut best: Option<Nearest> = None;
    let mut limit = max_m;
    for piece in pieces {
        let (lo, hi) = piece.aabb_in(&inv);
        let grow = Vector3::repeat(limit);
        let query = outward(&(lo - grow), &(hi + grow));
        for i in mesh.bvh().intersect_aabb(&query) {
            let t = mesh.triangle(i);
            let tri = [vertex(t.a), vertex(t.b), vertex(t.c)];
            if piece.culls_by(&tri, limit) {
                continue;
            }
            let (d, point) = convex_distance(piece, &Convex::Tri(tri));
            if d <= limit {
                limit = d;
                best = Some(Nearest {
                    distance_m: d,
                    point,
                });
            }
        }
    }
    best
}

/// The relative gap between GJK's upper and lower bounds on the distance at which it stops.
const DISTANCE_REL_TOL: f64 = 1e-10;

/// A point of the Minkowski difference `a − b` and the point of `b` it came from.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Vert {
    w: Vector3<f64>,
    b: Vector3<f64>,
}

/// The distance between two convex pieces and the point of `b` nearest `a`: GJK's distance
/// algorithm in f64 on their support functions (the closest point of the Minkowski difference
/// `a − b` to the origin, the simplex reduced to the feature that holds it, stopped when the
/// upper and lower bounds agree to [`DISTANCE_REL_TOL`]). 0 when they touch or overlap.
fn convex_distance(a: &Convex, b: &Convex) -> (f64, Vector3<f64>) {
    let support = |d: &Vector3<f64>| {
        let pb = b.support(&-d);
        Vert {
            w: a.support(d) - pb,
            b: pb,
        }
    };
    let mut d = b.centre() - a.centre();
    if d.norm_squared() == 0.0 {
        d = Vector3::x();
    }
    let first = support(&d);
    let mut simplex = vec![first];
    let mut weights = vec![1.0];
    let mut v = first.w;
    let point = |s: &[Vert], l: &[f64]| s.iter().zip(l).map(|(p, l)| p.b * *l).sum();
    for _ in 0..MAX_ITERATIONS {
        let vv = v.norm_squared();
        if vv < 1e-24 {
            return (0.0, point(&simplex, &weights));
        }
        let w = support(&-v);
        // Upper bound |v|, lower bound v·w / |v|: stop when they agree.
        if vv - v.dot(&w.w) <= DISTANCE_REL_TOL * vv || simplex.iter().any(|p| p.w == w.w) {
            break;
        }
        let mut next = simplex.clone();
        next.push(w);
        let (nv, nl) = closest_on_simplex(&next);
        if nl.is_empty() {
            // The origin is inside the tetrahedron: they overlap.
            return (0.0, point(&simplex, &weights));
        }
        if nv.norm_squared() >= vv {
            // No progress (rounding): the current bound is the answer.
            break;
        }
        let keep: Vec<usize> = (0..next.len()).filter(|&i| nl[i] > 0.0).collect();
        simplex = keep.iter().map(|&i| next[i]).collect();
        weights = keep.iter().map(|&i| nl[i]).collect();
        v = nv;
    }
    (v.norm(), point(&simplex, &weights))
}

/// The point of the simplex's hull nearest the origin and its barycentric weights (one per
/// point, zero for points off the nearest feature); no weights when a tetrahedron holds the
/// origin.
fn closest_on_simplex(s: &[Vert]) -> (Vector3<f64>, Vec<f64>) {
    match s.len() {
        1 => (s[0].w, vec![1.0]),
        2 => {
            let (a, b) = (s[0].w, s[1].w);
            let ab = b - a;
            let l = ab.norm_squared();
            let t = if l > 0.0 {
                (-a.dot(&ab) / l).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (a + ab * t, vec![1.0 - t, t])
        }
        3 => {
            let (p, l) = closest_on_triangle(&[s[0].w, s[1].w, s[2].w]);
            (p, l.to_vec())
        }
        4 => {
            let p = [s[0].w, s[1].w, s[2].w, s[3].w];
            let mut best: Option<(f64, Vector3<f64>, Vec<f64>)> = None;
            let mut inside = true;
            for skip in 0..4 {
                let f: Vec<usize> = (0..4).filter(|&i| i != skip).collect();
                let (a, b, c) = (p[f[0]], p[f[1]], p[f[2]]);
                let n = (b - a).cross(&(c - a));
                let side_o = -n.dot(&a);
                let side_d = n.dot(&(p[skip] - a));
                // The origin is beyond this face (opposite the fourth point), or the
                // tetrahedron is flat: the nearest point may be on this face.
                if side_o * side_d > 0.0 && side_d != 0.0 {
                    continue;
                }
                inside = false;
                let (q, l) = closest_on_triangle(&[a, b, c]);
                let dq = q.norm_squared();
                if best.as_ref().is_none_or(|(d, _, _)| dq < *d) {
                    let mut full = vec![0.0; 4];
                    for (k, &i) in f.iter().enumerate() {
                        full[i] = l[k];
                    }
                    best = Some((dq, q, full));
                }
            }
            match best {
                Some((_, q, l)) if !inside => (q, l),
                _ => (Vector3::zeros(), Vec::new()),
            }
        }
        _ => unreachable!("a simplex has 1 to 4 points"),
    }
}

/// The point of triangle `t` nearest the origin and its barycentric weights (Ericson,
/// *Real-Time Collision Detection*, 5.1.5).
fn closest_on_triangle(t: &[Vector3<f64>; 3]) -> (Vector3<f64>, [f64; 3]) {
    let [a, b, c] = *t;
    let (ab, ac) = (b - a, c - a);
    let ap = -a;
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, [1.0, 0.0, 0.0]);
    }
    let bp = -b;
    let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (b, [0.0, 1.0, 0.0]);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, [1.0 - v, v, 0.0]);
    }
    let cp = -c;
    let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (c, [0.0, 0.0, 1.0]);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, [1.0 - w, 0.0, w]);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, [0.0, 1.0 - w, w]);
    }
    let sum = va + vb + vc;
    if sum == 0.0 || !sum.is_finite() {
        // A flat (collinear) triangle: its nearest point is on an edge.
        let edges = [(0, 1), (1, 2), (0, 2)];
        let mut best = (f64::INFINITY, a, [1.0, 0.0, 0.0]);
        for (i, j) in edges {
            let (p, q) = (t[i], t[j]);
            let e = q - p;
            let l = e.norm_squared();
            let s = if l > 0.0 {
                (-p.dot(&e) / l).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let x = p + e * s;
            if x.norm_squared() < best.0 {
                let mut w = [0.0; 3];
                w[i] = 1.0 - s;
                w[j] += s;
                best = (x.norm_squared(), x, w);
            }
        }
        return (best.1, best.2);
    }
    let (v, w) = (vb / sum, vc / sum);
    (a + ab * v + ac * w, [1.0 - v - w, v, w])
}

fn parry_sweep(
    a: &dyn Shape,
    start: &Isometry3<f64>,
    travel: &Vector3<f64>,
    b: &dyn Shape,
    pose_b: &Isometry3<f64>,
) -> bool {
    let opts = ShapeCastOptions {
        max_time_of_impact: 1.0,
        ..Default::default()
    };
    parry3d::query::cast_shapes(
        &pose_to_glam(start),
        to_glam(travel),
        a,
        &pose_to_glam(pose_b),
        Vector::ZERO,
        b,
        opts,
    )
    .map_or(true, |h| h.is_some())
}

/// Any piece of `pa` against any of `pb`, an f64 bounding-box test first.
fn pieces_intersect(pa: &[Convex], pb: &[Convex]) -> bool {
    let boxes_b: Vec<_> = pb.iter().map(Convex::aabb).collect();
    pa.iter().any(|x| {
        let (lo, hi) = x.aabb();
        pb.iter().zip(&boxes_b).any(|(y, (lo2, hi2))| {
            let apart = (0..3).any(|i| hi[i] < lo2[i] || hi2[i] < lo[i]);
            !apart && convex_intersect(x, y)
        })
    })
}

/// f32 bounds that hold the f64 ones (rounded outward), for parry's BVH.
fn outward(lo: &Vector3<f64>, hi: &Vector3<f64>) -> Aabb {
    let down = |v: f64| {
        let f = v as f32;
        if f64::from(f) > v { f.next_down() } else { f }
    };
    let up = |v: f64| {
        let f = v as f32;
        if f64::from(f) < v { f.next_up() } else { f }
    };
    Aabb::new(
        Vector::new(down(lo.x), down(lo.y), down(lo.z)),
        Vector::new(up(hi.x), up(hi.y), up(hi.z)),
    )
}

/// Whether any piece touches a triangle of `mesh` placed at `at` (see the module docs).
fn pieces_touch_mesh(pieces: &[Convex], mesh: &TriMesh, at: &Isometry3<f64>) -> bool {
    let inv = at.inverse();
    let identity = *at == Isometry3::identity();
    let vertex = |v: Vector| {
        let p = Vector3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z));
        if identity {
            p
        } else {
            (at * Point3::from(p)).coords
        }
    };
    pieces.iter().any(|piece| {
        let (lo, hi) = piece.aabb_in(&inv);
        let query = outward(&lo, &hi);
        mesh.bvh().intersect_aabb(&query).any(|i| {
            let t = mesh.triangle(i);
            let tri = [vertex(t.a), vertex(t.b), vertex(t.c)];
            !piece.culls(&tri) && convex_intersect(piece, &Convex::Tri(tri))
        })
    })
}

/// The faces of a box or convex polyhedron as outward half-spaces `n·p ≤ d` in its own frame
/// (f64; a point is inside when it satisfies all), `None` for any other shape. parry's
/// `contains_local_point` decides a convex polyhedron by the same GJK projection as its
/// distances, which was found millimetres off on the Franka hand's body.
pub fn halfspaces(shape: &dyn Shape) -> Option<Vec<(Vector3<f64>, f64)>> {
    if let Some(c) = shape.as_cuboid() {
        let h = c.half_extents;
        let h = [f64::from(h.x), f64::from(h.y), f64::from(h.z)];
        let mut out = Vec::with_capacity(6);
        for (k, hk) in h.iter().enumerate() {
            out.push((Vector3::ith(k, 1.0), *hk));
            out.push((Vector3::ith(k, -1.0), *hk));
        }
        return Some(out);
    }
    let c = shape.as_convex_polyhedron()?;
    let (v, tris) = c.to_trimesh();
    let pts: Vec<Vector3<f64>> = v
        .iter()
        .map(|p| Vector3::new(f64::from(p.x), f64::from(p.y), f64::from(p.z)))
        .collect();
    let centre = pts.iter().sum::<Vector3<f64>>() / pts.len() as f64;
    Some(
        tris.iter()
            .filter_map(|t| {
                let [a, b, c] = t.map(|i| pts[i as usize]);
                let n = (b - a).cross(&(c - a));
                if n.norm() == 0.0 {
                    return None;
                }
                let mut n = n.normalize();
                if n.dot(&(centre - a)) > 0.0 {
                    n = -n;
                }
                Some((n, n.dot(&a)))
            })
            .collect(),
    )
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
            Convex::Hull { data, travel, .. } => {
                let mut n = data.normals.clone();
                let mut e = data.edges.clone();
                if travel.norm_squared() > 0.0 {
                    n.extend(
                        data.edges
                            .iter()
                            .map(|e| e.cross(travel))
                            .filter(|v| v.norm() > 1e-12),
                    );
                    e.push(travel.normalize());
                }
                (n, e)
            }
            Convex::Ball { .. } => (Vec::new(), Vec::new()),
            Convex::Capsule { a, b, .. } => (Vec::new(), vec![b - a]),
            Convex::Tri([a, b, c]) => {
                let n = (b - a).cross(&(c - a));
                let e = vec![b - a, c - b, a - c];
                let mut ns = vec![n];
                ns.extend(e.iter().map(|x| x.cross(&n)));
                (ns, e)
            }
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

#[cfg(test)]
mod mesh_tests {
    //! The convex-against-triangle-mesh test and the swept test against an independent
    //! separating-axis test written here: a box (or a box swept along a straight line, a convex
    //! polytope with the box's edges and the travel as edges) and a triangle are apart exactly
    //! when one of the box's face normals, the swept faces' normals `eᵢ × t`, the triangle's
    //! normal, or an edge of one crossed with an edge of the other separates their projections.
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};
    use parry3d::math::Vector as V;

    /// The support the laned scan gives is the one a plain scan in order gives (the first
    /// point of the largest `p.dot(d)`), the same point bit for bit: on random clouds of 1 to
    /// 70 points (the Franka hand's body has 64), with repeated points and coordinates (ties),
    /// in random directions, the axes and zero among them.
    #[test]
    fn hull_support_is_the_first_point_of_the_largest_product() {
        let mut rng = Rng(0x5eed_0f15);
        let mut ties = 0;
        for case in 0..400 {
            let n = 1 + case % 70;
            let mut pts: Vec<Vector3<f64>> = (0..n).map(|_| rng.vec(0.1)).collect();
            // Repeat some points and snap some coordinates to a few values: equal products.
            for i in 0..n {
                if rng.next(0.0, 1.0) < 0.3 {
                    pts[i] = pts[(rng.next(0.0, n as f64) as usize).min(n - 1)];
                }
                if case % 3 == 0 {
                    pts[i].x = (pts[i].x * 20.0).round() / 20.0;
                }
            }
            let hull = HullData::new(pts.clone(), Vec::new(), Vec::new());
            let dirs = [
                Vector3::x(),
                -Vector3::y(),
                Vector3::z(),
                Vector3::zeros(),
                rng.vec(1.0),
                rng.vec(1.0),
            ];
            for d in dirs {
                let mut want = pts[0];
                let mut best = want.dot(&d);
                for p in &pts[1..] {
                    if p.dot(&d) > best {
                        best = p.dot(&d);
                        want = *p;
                    }
                }
                let got = hull.support(&d);
                assert_eq!(
                    got.map(f64::to_bits),
                    want.map(f64::to_bits),
                    "{case} {d:?}"
                );
                ties += usize::from(pts.iter().filter(|p| p.dot(&d) == best).count() > 1);
            }
        }
        assert!(ties > 100, "{ties} cases with tied products");
    }

    /// A small deterministic generator (xorshift64*), uniform in [lo, hi).
    struct Rng(u64);
    impl Rng {
        fn next(&mut self, lo: f64, hi: f64) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            let u = (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64;
            lo + (hi - lo) * u
        }
        fn vec(&mut self, r: f64) -> Vector3<f64> {
            Vector3::new(self.next(-r, r), self.next(-r, r), self.next(-r, r))
        }
        /// A random box (half extents 2–50 mm, near the origin, turned), and its travel: none
        /// for even cases, up to 60 mm per axis for odd ones.
        fn swept_box(&mut self, case: usize) -> (Vector3<f64>, Isometry3<f64>, Vector3<f64>) {
            let h = Vector3::new(
                self.next(0.002, 0.05),
                self.next(0.002, 0.05),
                self.next(0.002, 0.05),
            );
            let pose = Isometry3::from_parts(
                Translation3::from(self.vec(0.03)),
                UnitQuaternion::from_scaled_axis(self.vec(3.0)),
            );
            let travel = if case.is_multiple_of(2) {
                Vector3::zeros()
            } else {
                self.vec(0.06)
            };
            (h, pose, travel)
        }
    }

    /// The separating-axis test of a box (half extents `h`, at `pose`) swept by `t` and a
    /// triangle, from the definitions only.
    fn sat_reference(
        h: &Vector3<f64>,
        pose: &Isometry3<f64>,
        t: &Vector3<f64>,
        tri: &[Vector3<f64>; 3],
    ) -> bool {
        let mut corners = Vec::new();
        for i in 0..8 {
            let s = |b: usize| if (i >> b) & 1 == 1 { 1.0 } else { -1.0 };
            let p = (pose * Point3::new(s(0) * h.x, s(1) * h.y, s(2) * h.z)).coords;
            corners.push(p);
            corners.push(p + t);
        }
        let u: Vec<Vector3<f64>> = (0..3)
            .map(|k| pose.rotation * Vector3::ith(k, 1.0))
            .collect();
        let e = [tri[1] - tri[0], tri[2] - tri[1], tri[0] - tri[2]];
        let n = e[0].cross(&e[1]);
        let mut box_edges = u.clone();
        if t.norm() > 0.0 {
            box_edges.push(*t);
        }
        let mut axes: Vec<Vector3<f64>> = u.clone();
        axes.extend(u.iter().map(|a| a.cross(t)));
        axes.push(n);
        for a in &box_edges {
            for b in &e {
                axes.push(a.cross(b));
            }
        }
        let apart = axes.iter().filter(|a| a.norm() > 1e-12).any(|a| {
            let (blo, bhi) = corners
                .iter()
                .map(|p| p.dot(a))
                .fold((f64::MAX, f64::MIN), |(l, h), v| (l.min(v), h.max(v)));
            let (tlo, thi) = tri
                .iter()
                .map(|p| p.dot(a))
                .fold((f64::MAX, f64::MIN), |(l, h), v| (l.min(v), h.max(v)));
            bhi < tlo || thi < blo
        });
        !apart
    }

    fn mesh_of(tris: &[[Vector3<f64>; 3]], at: &Isometry3<f64>) -> SharedShape {
        let inv = at.inverse();
        let mut verts = Vec::new();
        let mut idx = Vec::new();
        for t in tris {
            let base = verts.len() as u32;
            for p in t {
                let q = inv * Point3::from(*p);
                verts.push(V::new(q.x as f32, q.y as f32, q.z as f32));
            }
            idx.push([base, base + 1, base + 2]);
        }
        SharedShape::new(TriMesh::new(verts, idx).unwrap())
    }

    /// The triangles as the f32 mesh stores them, back in the world frame (the reference
    /// must test the same triangles).
    /// `count` random triangles (corners within 0.04 m of a centre within `spread` m of the
    /// origin) as a mesh placed at `at` and as the triangles it stores, and the box of
    /// half-extents `h` as parry's cuboid with those half-extents (f32) in f64.
    #[allow(clippy::type_complexity)]
    fn tris_and_box(
        rng: &mut Rng,
        count: usize,
        spread: f64,
        at: &Isometry3<f64>,
        h: &Vector3<f64>,
    ) -> (
        SharedShape,
        Vec<[Vector3<f64>; 3]>,
        SharedShape,
        Vector3<f64>,
    ) {
        let tris: Vec<[Vector3<f64>; 3]> = (0..count)
            .map(|_| {
                let c = rng.vec(spread);
                [c + rng.vec(0.04), c + rng.vec(0.04), c + rng.vec(0.04)]
            })
            .collect();
        (
            mesh_of(&tris, at),
            stored(&tris, at),
            SharedShape::cuboid(h.x as f32, h.y as f32, h.z as f32),
            h.map(|v| f64::from(v as f32)),
        )
    }

    fn stored(tris: &[[Vector3<f64>; 3]], at: &Isometry3<f64>) -> Vec<[Vector3<f64>; 3]> {
        let inv = at.inverse();
        tris.iter()
            .map(|t| {
                t.map(|p| {
                    let q = inv * Point3::from(p);
                    let q = Point3::new(
                        f64::from(q.x as f32),
                        f64::from(q.y as f32),
                        f64::from(q.z as f32),
                    );
                    (at * q).coords
                })
            })
            .collect()
    }

    /// The distance from a point to a box (half extents `h` at `pose`), by clamping in the box's
    /// frame.
    fn point_box(q: &Vector3<f64>, h: &Vector3<f64>, pose: &Isometry3<f64>) -> f64 {
        let p = pose.inverse() * Point3::from(*q);
        Vector3::new(
            (p.x.abs() - h.x).max(0.0),
            (p.y.abs() - h.y).max(0.0),
            (p.z.abs() - h.z).max(0.0),
        )
        .norm()
    }

    /// The minimum of a convex function on `[lo, hi]` by ternary search.
    fn ternary(lo: f64, hi: f64, f: impl Fn(f64) -> f64) -> f64 {
        let (mut a, mut b) = (lo, hi);
        for _ in 0..45 {
            let (m1, m2) = (a + (b - a) / 3.0, b - (b - a) / 3.0);
            if f(m1) <= f(m2) { b = m2 } else { a = m1 }
        }
        f(0.5 * (a + b))
    }

    /// The distance from the box swept by `t` (the set `box + s·t`, `s ∈ [0, 1]`) to a triangle:
    /// the minimum over `s` and the triangle's points of the point-to-box distance, a convex
    /// function of `(s, u, v)`, minimised by nested ternary searches.
    fn distance_reference(
        h: &Vector3<f64>,
        pose: &Isometry3<f64>,
        t: &Vector3<f64>,
        tri: &[Vector3<f64>; 3],
    ) -> f64 {
        let (a, ab, ac) = (tri[0], tri[1] - tri[0], tri[2] - tri[0]);
        let at = |s: f64| {
            ternary(0.0, 1.0, |u| {
                ternary(0.0, 1.0 - u, |v| {
                    point_box(&(a + ab * u + ac * v - t * s), h, pose)
                })
            })
        };
        if t.norm() == 0.0 {
            at(0.0)
        } else {
            ternary(0.0, 1.0, at)
        }
    }

    #[test]
    fn distances_from_boxes_and_swept_boxes_to_meshes_agree_with_a_direct_minimisation() {
        let mut rng = Rng(0x51_7cc1_b727_220a);
        let (mut apart, mut touching) = (0, 0);
        for case in 0..240 {
            let (h, pose, travel) = rng.swept_box(case);
            let at = Isometry3::from_parts(
                Translation3::from(rng.vec(0.5)),
                UnitQuaternion::from_scaled_axis(rng.vec(3.0)),
            );
            let (mesh, exact_tris, cube, hf) = tris_and_box(&mut rng, 1 + case % 3, 0.1, &at, &h);
            let expect = exact_tris
                .iter()
                .map(|t| distance_reference(&hf, &pose, &travel, t))
                .fold(f64::INFINITY, f64::min);
            let pieces = Pieces::of(cube.as_ref(), &pose).unwrap();
            let got = pieces
                .sweep_nearest(&travel, mesh.as_ref(), &at, 1.0)
                .unwrap()
                .unwrap();
            // The reference's searches end within 1e-8 of the minimiser; the GJK's relative
            // stop is 1e-10: 1 µm is far above both.
            assert!(
                (got.distance_m - expect).abs() < 1e-6,
                "case {case}: {} vs {expect}",
                got.distance_m
            );
            if expect > 1e-6 {
                apart += 1;
                // The reported point is on the mesh and at that distance from the body.
                let d = distance_reference(&hf, &pose, &travel, &[got.point; 3]);
                assert!(
                    (d - expect).abs() < 1e-6,
                    "case {case}: point {d} vs {expect}"
                );
            } else {
                touching += 1;
            }
            // Beyond the limit: nothing.
            if expect > 2e-3 {
                assert!(
                    pieces
                        .sweep_nearest(&travel, mesh.as_ref(), &at, expect - 1e-3)
                        .unwrap()
                        .is_none()
                );
            }
        }
        assert!(
            apart > 100 && touching > 20,
            "{apart} apart, {touching} touching"
        );
    }

    #[test]
    fn boxes_and_swept_boxes_against_meshes_agree_with_a_separating_axis_reference() {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let (mut hits, mut misses, mut swept_hits) = (0, 0, 0);
        for case in 0..3000 {
            let (h, pose, travel) = rng.swept_box(case);
            // A mesh of a few triangles around the box, in a turned frame for some cases.
            let at = if case % 3 == 0 {
                Isometry3::identity()
            } else {
                Isometry3::from_parts(
                    Translation3::from(rng.vec(0.5)),
                    UnitQuaternion::from_scaled_axis(rng.vec(3.0)),
                )
            };
            let (mesh, exact_tris, cube, hf) = tris_and_box(&mut rng, 1 + case % 5, 0.08, &at, &h);
            let expect = exact_tris
                .iter()
                .any(|t| sat_reference(&hf, &pose, &travel, t));
            let got = if travel.norm() == 0.0 {
                intersects(&cube, &pose, &mesh, &at)
            } else {
                sweep_intersects(cube.as_ref(), &pose, &travel, mesh.as_ref(), &at)
            };
            assert_eq!(got, expect, "case {case}");
            if expect {
                hits += 1;
                swept_hits += usize::from(travel.norm() > 0.0);
            } else {
                misses += 1;
            }
        }
        // Both answers, and swept hits, must be common for the agreement to mean anything.
        assert!(
            hits > 500 && misses > 500 && swept_hits > 200,
            "{hits} {misses} {swept_hits}"
        );
    }
}
