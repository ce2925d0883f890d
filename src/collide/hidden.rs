//! The target's hidden side: the part of the target the camera cannot see, and what it may
//! cover, as convex obstacles ([`hidden_pieces`]).
//!
//! The camera sees the target's near side only. Its back is not unknown, though: the measuring
//! core measured the whole solid (a solid of revolution's circles, a ball, a box fit). So the
//! obstacle for the target's hidden side is
//!
//! - **the measured solid**, grown by the measurement's error ([`super::SceneOptions::hidden_grow_m`]),
//!   as convex pieces: the frustum between consecutive circles (a circle whose grown section lies
//!   within [`MERGE_TOL_M`] of the frustum between its neighbours is merged into it), the ball, the
//!   box; each circle a circumscribed polygon, so the pieces hold the grown solid;
//! - **what it may cover**: an object the target hides lies between it and the support, that is
//!   below it along gravity, and behind it along the camera rays (the camera sees the space beside
//!   it). For each convex piece `P` that is the intersection of its column along gravity
//!   (`hull(P ∪ (P + L g)))`, `L` = [`super::SceneOptions::hidden_depth_m`]) with its shadow along
//!   the camera rays (`hull(P ∪ Λ P)`, the points `λ p`, `p ∈ P`, `1 ≤ λ ≤ Λ`, which is convex,
//!   `Λ` reaching `2 L` behind the piece): convex again. The piece itself lies in both, so the
//!   obstacle is that intersection alone.
//!
//! What lies behind the target along the camera rays but not below it (a finger beside a lying
//! cylinder's flank, tilted away from the view) is free: nothing rests there unseen without
//! resting on the support beside the target, where the camera sees it. Gravity comes from the
//! support plane of the scene's depth ([`gravity_from_nodes`]).

use nalgebra::{Point3, Unit, Vector3};
use parry3d::math::Vector;
use parry3d::shape::{ConvexPolyhedron, Shape, SharedShape};

use crate::io::DepthMap;
use crate::measure::{EndState, Profile, ShapeModel};

/// Sides of the polygon that stands for each circle of a solid of revolution (circumscribed:
/// its edges touch the circle, so the polygon holds it).
pub const CIRCLE_SIDES: usize = 24;

/// How far a circle's grown section may stick out of the frustum between its kept neighbours
/// for it to be merged into that frustum, metres: 1 mm, two thirds of the default growth, so the
/// merged pieces still hold the solid grown by half a millimetre.
pub const MERGE_TOL_M: f64 = 0.001;

/// Largest angle between the support plane's downward normal and the view ray through the
/// target for it to count as gravity, degrees: the camera sees the support from above.
pub const MAX_GRAVITY_FROM_VIEW_DEG: f64 = 75.0;

/// Points on the sphere's hull (a Fibonacci lattice, scaled so the hull holds the ball).
pub const SPHERE_POINTS: usize = 240;

/// One section of a solid of revolution: centre, local axis, radius (grown).
#[derive(Debug, Clone, Copy)]
struct Circle {
    c: Point3<f64>,
    axis: Unit<Vector3<f64>>,
    r: f64,
}

/// The measured solid grown by `grow` metres as convex point sets (camera frame), each set's
/// hull a piece (see the module docs); empty without a measured solid.
pub fn solid_pieces(p: &Profile, grow: f64) -> Vec<Vec<Point3<f64>>> {
    let grow = grow.max(0.0);
    match (p.shape, &p.cuboid) {
        (ShapeModel::Sphere, _) => {
            let c = p.centroid();
            match p.diameters_m.first() {
                Some(d) if d.is_finite() && *d > 0.0 && c.coords.iter().all(|v| v.is_finite()) => {
                    vec![sphere_points(c, d / 2.0 + grow)]
                }
                _ => Vec::new(),
            }
        }
        (ShapeModel::Box, Some(b)) => {
            let axes = [b.axis(0), b.axis(1), b.axis(2)];
            // The whole box as the fit has it (its unseen extent the one the support allows,
            // behind the seen face); else every unseen extent the largest seen one, the box
            // going on from the seen face's plane away from the camera, not towards it.
            let (ext, c) = match (b.solid_extents_m(), b.solid_centre()) {
                (Some(e), Some(c)) => (e, c),
                _ => {
                    let fill = b.extents_m.iter().flatten().copied().fold(0.0, f64::max);
                    let ext = b.extents_m.map(|e| e.unwrap_or(fill));
                    let mut c = b.centre();
                    for (k, a) in axes.iter().enumerate() {
                        if b.extents_m[k].is_none() {
                            let away = if a.dot(&c.coords) >= 0.0 { 1.0 } else { -1.0 };
                            c += a.into_inner() * (away * ext[k] / 2.0);
                        }
                    }
                    (ext, c)
                }
            };
            if !(ext.iter().all(|e| e.is_finite() && *e > 0.0)
                && c.coords.iter().all(|v| v.is_finite()))
            {
                return Vec::new();
            }
            let mut pts = Vec::with_capacity(8);
            for i in 0..8 {
                let mut q = c;
                for (k, a) in axes.iter().enumerate() {
                    let s = if (i >> k) & 1 == 1 { 1.0 } else { -1.0 };
                    q += a.into_inner() * (s * (ext[k] / 2.0 + grow));
                }
                pts.push(q);
            }
            vec![pts]
        }
        _ => revolution_pieces(p, grow),
    }
}

fn revolution_pieces(p: &Profile, grow: f64) -> Vec<Vec<Point3<f64>>> {
    let secs: Vec<(Point3<f64>, f64)> = p
        .valid_segments()
        .filter_map(|s| Some((s.midpoint()?, s.diameter_m?)))
        .filter(|(c, d)| c.coords.iter().all(|v| v.is_finite()) && d.is_finite() && *d > 0.0)
        .collect();
    if secs.is_empty() {
        return Vec::new();
    }
    if secs.len() == 1 {
        // One section and no axis: the ball of its diameter.
        return vec![sphere_points(secs[0].0, secs[0].1 / 2.0 + grow)];
    }
    let n = secs.len();
    let mut circles: Vec<Circle> = (0..n)
        .filter_map(|i| {
            let a = secs[(i + 1).min(n - 1)].0 - secs[i.saturating_sub(1)].0;
            let axis = Unit::try_new(a, 1e-9)?;
            Some(Circle {
                c: secs[i].0,
                axis,
                r: secs[i].1 / 2.0 + grow,
            })
        })
        .collect();
    if circles.len() < 2 {
        return circles.iter().map(|c| sphere_points(c.c, c.r)).collect();
    }
    // The ends grown along the axis too.
    let last = circles.len() - 1;
    let (a0, a1) = (circles[0].axis, circles[last].axis);
    circles[0].c -= a0.into_inner() * grow;
    circles[last].c += a1.into_inner() * grow;
    // Keep a circle only where the frustum between its kept neighbours would not hold it.
    let mut kept = vec![0usize];
    let mut i = 0;
    while i < last {
        let mut j = i + 1;
        while j < last
            && (i + 1..=j).all(|k| inside_frustum(&circles[i], &circles[j + 1], &circles[k]))
        {
            j += 1;
        }
        kept.push(j);
        i = j;
    }
    kept.windows(2)
        .map(|w| {
            let mut pts = polygon(&circles[w[0]]);
            pts.extend(polygon(&circles[w[1]]));
            pts
        })
        .collect()
}

/// Whether circle `k` lies within [`MERGE_TOL_M`] of the frustum between circles `a` and `b`,
/// both ways: its centre's distance from their axis line plus its radius at most the
/// frustum's radius there plus the tolerance (the frustum holds it), and at least that radius
/// less the tolerance (the frustum does not stand out of the solid there: the hull of a
/// bottle's shoulder circle and its neck's tip stood out of the neck, refusing grasps
/// on it that the truth lets through).
fn inside_frustum(a: &Circle, b: &Circle, k: &Circle) -> bool {
    let ab = b.c - a.c;
    let len2 = ab.norm_squared();
    if len2 < 1e-12 {
        return false;
    }
    let t = (k.c - a.c).dot(&ab) / len2;
    if !(0.0..=1.0).contains(&t) {
        return false;
    }
    let off = (k.c - (a.c + ab * t)).norm();
    let r = a.r + (b.r - a.r) * t;
    off + k.r <= r + MERGE_TOL_M && k.r >= r - MERGE_TOL_M
}

/// The circumscribed polygon of a circle.
fn polygon(c: &Circle) -> Vec<Point3<f64>> {
    let e1 = c.axis.cross(&Vector3::x());
    let e1 = if e1.norm() < 1e-6 {
        c.axis.cross(&Vector3::y()).normalize()
    } else {
        e1.normalize()
    };
    let e2 = c.axis.cross(&e1);
    let rr = c.r / (std::f64::consts::PI / CIRCLE_SIDES as f64).cos();
    (0..CIRCLE_SIDES)
        .map(|k| {
            let t = k as f64 / CIRCLE_SIDES as f64 * std::f64::consts::TAU;
            c.c + (e1 * t.cos() + e2 * t.sin()) * rr
        })
        .collect()
}

/// Points on a sphere about `c` whose hull holds the ball of radius `r`: a Fibonacci lattice
/// scaled by the ratio of `r` to the unit lattice hull's inradius.
fn sphere_points(c: Point3<f64>, r: f64) -> Vec<Point3<f64>> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let unit: Vec<Vector3<f64>> = (0..SPHERE_POINTS)
        .map(|k| {
            let z = 1.0 - 2.0 * (k as f64 + 0.5) / SPHERE_POINTS as f64;
            let rho = (1.0 - z * z).sqrt();
            let t = golden * k as f64;
            Vector3::new(rho * t.cos(), rho * t.sin(), z)
        })
        .collect();
    let inradius = hull_of(&unit.iter().map(|v| Point3::from(*v)).collect::<Vec<_>>())
        .and_then(|h| halfspaces_of(&h))
        .map(|hs| hs.iter().map(|(_, d)| *d).fold(f64::INFINITY, f64::min))
        .filter(|d| *d > 0.5)
        .unwrap_or(0.9);
    // f32 hull vertices: a hair more.
    let s = r / inradius * (1.0 + 1e-5);
    unit.iter().map(|v| c + v * s).collect()
}

fn hull_of(points: &[Point3<f64>]) -> Option<ConvexPolyhedron> {
    let v: Vec<Vector> = points
        .iter()
        .map(|p| Vector::new(p.x as f32, p.y as f32, p.z as f32))
        .collect();
    ConvexPolyhedron::from_convex_hull(&v)
}

fn halfspaces_of(h: &ConvexPolyhedron) -> Option<Vec<(Vector3<f64>, f64)>> {
    super::exact::halfspaces(h as &dyn Shape)
}

/// The hull's triangle edges and vertices in f64.
fn edges_of(h: &ConvexPolyhedron) -> Vec<(Vector3<f64>, Vector3<f64>)> {
    let (v, tris) = h.to_trimesh();
    let f = |i: u32| {
        let p = v[i as usize];
        Vector3::new(f64::from(p.x), f64::from(p.y), f64::from(p.z))
    };
    let mut out = Vec::with_capacity(tris.len() * 3);
    for t in &tris {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            if a < b {
                out.push((f(a), f(b)));
            }
        }
    }
    out
}

/// The part of segment `a → b` inside every half-space `n·p ≤ d` (+ `tol`), as its end points.
fn clip(
    a: Vector3<f64>,
    b: Vector3<f64>,
    hs: &[(Vector3<f64>, f64)],
    tol: f64,
) -> Option<[Vector3<f64>; 2]> {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    let d = b - a;
    for (n, off) in hs {
        let num = off + tol - n.dot(&a);
        let den = n.dot(&d);
        if den.abs() < 1e-15 {
            if num < 0.0 {
                return None;
            }
            continue;
        }
        let t = num / den;
        if den > 0.0 {
            t1 = t1.min(t);
        } else {
            t0 = t0.max(t);
        }
        if t0 > t1 {
            return None;
        }
    }
    Some([a + d * t0, a + d * t1])
}

/// The intersection of two convex polytopes: the hull of every edge of each clipped to the
/// other (the vertices of each inside the other, and where the edges of each cross the faces
/// of the other). `None` when they do not overlap in a solid.
fn intersect(a: &ConvexPolyhedron, b: &ConvexPolyhedron) -> Option<ConvexPolyhedron> {
    let (ha, hb) = (halfspaces_of(a)?, halfspaces_of(b)?);
    let tol = 1e-7;
    let mut pts = Vec::new();
    for (e, hs) in [(edges_of(a), &hb), (edges_of(b), &ha)] {
        for (p, q) in e {
            if let Some(s) = clip(p, q, hs, tol) {
                pts.extend(s.map(Point3::from));
            }
        }
    }
    if pts.len() < 4 {
        return None;
    }
    hull_of(&pts)
}

/// The obstacles of the target's hidden side (see the module docs): each convex piece of the
/// measured solid grown by `grow`, and with `depth > 0` what it may cover below it along
/// `gravity` (camera frame, unit) and behind it along the camera rays (from the origin). With
/// `cover_below` = `(support, h)`, what it may cover is kept only up to `h` above the support
/// plane (normal towards the camera), each piece's solid then an obstacle of its own
/// ([`wedge_height_m`]: a target resting on the support hides only the wedges beside its lower
/// flanks).
pub fn hidden_pieces(
    profile: &Profile,
    gravity: &Unit<Vector3<f64>>,
    grow: f64,
    depth: f64,
    cover_below: Option<(&crate::plane::Plane, f64)>,
) -> Vec<SharedShape> {
    let slab =
        cover_below.and_then(|(plane, h)| (h > 0.0).then(|| slab_below(plane, h, depth)).flatten());
    let mut out = Vec::new();
    for piece in solid_pieces(profile, grow) {
        let cover = if depth > 0.0 && (cover_below.is_none() || slab.is_some()) {
            let down: Vec<Point3<f64>> = piece
                .iter()
                .flat_map(|p| [*p, p + gravity.into_inner() * depth])
                .collect();
            let near = piece
                .iter()
                .map(|p| p.coords.norm())
                .fold(f64::INFINITY, f64::min);
            let scale = 1.0 + 2.0 * depth / near.max(1e-3);
            let behind: Vec<Point3<f64>> = piece.iter().flat_map(|p| [*p, p * scale]).collect();
            match (hull_of(&down), hull_of(&behind)) {
                (Some(g), Some(r)) => intersect(&g, &r),
                _ => None,
            }
        } else {
            None
        };
        match (cover, &slab) {
            // The whole column holds the piece itself.
            (Some(c), None) => out.push(SharedShape::new(c)),
            (Some(c), Some(sl)) => {
                if let Some(h) = hull_of(&piece) {
                    out.push(SharedShape::new(h));
                }
                if let Some(low) = intersect(&c, sl) {
                    out.push(SharedShape::new(low));
                }
            }
            (None, _) => {
                if let Some(h) = hull_of(&piece) {
                    out.push(SharedShape::new(h));
                }
            }
        }
    }
    out
}

/// The share of a resting solid's radius up to which the wedge beside its lower flank can hide
/// an object whole: a round one of diameter `2 r (√2 − 1) / (√2 + 1)` ≈ 0.34 r touches the
/// support, the flank and the vertical tangent (beyond the tangent a camera above sees it).
pub const WEDGE_SHARE: f64 = 0.343;

/// How high above the support what a resting target may cover reaches ([`hidden_pieces`]'s
/// `cover_below`), metres: [`WEDGE_SHARE`] of the measured solid's largest radius (a ball's, a
/// solid of revolution's); 0 for a box (its flat face rests on the support, with no wedge).
pub fn wedge_height_m(profile: &Profile) -> f64 {
    match profile.shape {
        ShapeModel::Box => 0.0,
        _ => {
            let d = profile
                .diameters_m
                .iter()
                .copied()
                .filter(|d| d.is_finite())
                .fold(0.0, f64::max);
            WEDGE_SHARE * d / 2.0
        }
    }
}

/// The slab from `depth` below the plane to `h` above it, 2 m across (camera frame).
fn slab_below(plane: &crate::plane::Plane, h: f64, depth: f64) -> Option<ConvexPolyhedron> {
    let n = plane.normal.into_inner();
    let u = n
        .cross(&Vector3::x())
        .try_normalize(1e-6)
        .unwrap_or_else(|| n.cross(&Vector3::y()).normalize());
    let v = n.cross(&u);
    let mut pts = Vec::with_capacity(8);
    for a in [-1.0, 1.0] {
        for b in [-1.0, 1.0] {
            for c in [-(depth + 0.01), h] {
                pts.push(plane.point + u * a + v * b + n * c);
            }
        }
    }
    hull_of(&pts)
}

/// Gravity in the camera frame from back-projected depth nodes around the target: the downward
/// normal of their dominant plane ([`crate::plane::ransac`], the support), when it lies within
/// [`MAX_GRAVITY_FROM_VIEW_DEG`] of `view` (the camera ray through the target) and holds a
/// fifth of the nodes; else `view` itself.
pub fn gravity_from_nodes(nodes: &[Point3<f64>], view: &Unit<Vector3<f64>>) -> Unit<Vector3<f64>> {
    gravity_of_support(support_of_nodes(nodes).as_ref(), view)
}

/// The support plane of depth nodes (camera frame) that [`gravity_from_nodes`] reads gravity
/// from: their dominant plane ([`crate::plane::support`], at least a fifth of them), its normal
/// towards the camera; `None` without one.
pub fn support_of_nodes(nodes: &[Point3<f64>]) -> Option<crate::plane::Plane> {
    let opts = crate::plane::RansacOptions::default();
    crate::plane::support(nodes, &opts, 0.2, &Point3::origin())
        .ok()
        .map(|fit| fit.plane)
}

/// Gravity from a support plane ([`support_of_nodes`]): against its normal when that lies
/// within [`MAX_GRAVITY_FROM_VIEW_DEG`] of `view`, else `view`.
pub fn gravity_of_support(
    support: Option<&crate::plane::Plane>,
    view: &Unit<Vector3<f64>>,
) -> Unit<Vector3<f64>> {
    match support {
        Some(p) if (-p.normal).angle(view).to_degrees() <= MAX_GRAVITY_FROM_VIEW_DEG => -p.normal,
        _ => *view,
    }
}

/// How far above its support plane the measured solid's lowest point may lie for the target to
/// rest on it ([`rests_on`]), metres: 5 mm. Anything hidden under a target lifts it off the
/// support by at least its own thickness, and the thinnest object of a Clubs-style bin (a
/// marker pen) is 13 mm; the measured solid's bottom (its circles' radius: 0.3 % median
/// diameter error on generated scenes) lies well inside it.
pub const RESTING_TOL_M: f64 = 0.005;

/// Largest angle between a support plane's downward normal and gravity for [`rests_on`] to
/// read it as the target's support, degrees.
pub const RESTING_MAX_TILT_DEG: f64 = 10.0;

/// Whether the measured solid rests on `support` (camera frame, normal towards the camera):
/// its lowest point lies at most [`RESTING_TOL_M`] above the plane (or below it), and the
/// plane is level with `gravity` within [`RESTING_MAX_TILT_DEG`]. False without a measured
/// solid.
pub fn rests_on(
    profile: &Profile,
    support: &crate::plane::Plane,
    gravity: &Unit<Vector3<f64>>,
) -> bool {
    if (-support.normal).angle(gravity).to_degrees() > RESTING_MAX_TILT_DEG {
        return false;
    }
    let lowest = solid_pieces(profile, 0.0)
        .iter()
        .flatten()
        .map(|p| support.distance(p))
        .fold(f64::INFINITY, f64::min);
    lowest.is_finite() && lowest <= RESTING_TOL_M
}

/// Largest [`occluded_outline`] fraction of an outline that [`outline_clear`] still calls
/// unoccluded: 5 %. On the fit seeds' top-1s, 188 of 215 fully visible objects (truth) read at
/// most that with no occluded end, and 8 of 63 partly visible ones.
pub const CLEAR_OUTLINE_MAX: f64 = 0.05;

/// Whether nothing nearer the camera borders the target: no end occluded
/// ([`EndState::Occluded`]) and at most [`CLEAR_OUTLINE_MAX`] of its outline occluded
/// ([`occluded_outline`]).
pub fn outline_clear(profile: &Profile, depth: &DepthMap) -> bool {
    profile.ends.iter().all(|e| e.state != EndState::Occluded)
        && occluded_outline(profile, depth) <= CLEAR_OUTLINE_MAX
}

/// The sign that turns an outline's travel direction into its outward normal: +1 for a
/// positive shoelace area (the outward normal then lies right of the direction of travel).
pub(crate) fn outward_sign(poly: &[[f64; 2]]) -> f64 {
    let n = poly.len();
    let area: f64 = (0..n)
        .map(|i| {
            let (p, q) = (poly[i], poly[(i + 1) % n]);
            p[0] * q[1] - q[0] * p[1]
        })
        .sum();
    if area >= 0.0 { 1.0 } else { -1.0 }
}

/// The depth across an outline point: the object's nearest depth 2–5 px inside along the
/// inward normal and the median depth 2–5 px outside, metres.
pub(crate) struct OutlineJump {
    pub(crate) inside_m: f64,
    pub(crate) outside_m: f64,
}

impl OutlineJump {
    /// A jump of more than `max(5 mm, 1 %)` towards the camera, as [`crate::measure::ends`]
    /// judges an end: something nearer borders the object there.
    pub(crate) fn towards_camera(&self) -> bool {
        self.outside_m < self.inside_m - (0.005f64).max(0.01 * self.inside_m)
    }
}

/// [`OutlineJump`] at outline point `p` with unit outward normal `out` (pixels); `None` without
/// depth on both sides.
pub(crate) fn outline_jump(depth: &DepthMap, p: [f64; 2], out: [f64; 2]) -> Option<OutlineJump> {
    let at = |x: f64, y: f64| {
        depth
            .get(x.round() as i64, y.round() as i64)
            .map(f64::from)
            .filter(|d| d.is_finite() && *d > 0.0)
    };
    let inside_m = (2..=5)
        .filter_map(|k| at(p[0] - out[0] * k as f64, p[1] - out[1] * k as f64))
        .reduce(f64::min)?;
    let mut outside: Vec<f64> = (2..=5)
        .filter_map(|k| at(p[0] + out[0] * k as f64, p[1] + out[1] * k as f64))
        .collect();
    if outside.is_empty() {
        return None;
    }
    outside.sort_by(f64::total_cmp);
    Some(OutlineJump {
        inside_m,
        outside_m: outside[outside.len() / 2],
    })
}

/// The fraction of a profile's outline where the depth just outside jumps towards the camera:
/// at each outline vertex, the object's nearest depth 2–5 px inside along the outline's inward
/// normal against the median depth 2–5 px outside; a jump of more than `max(5 mm, 1 %)` towards
/// the camera (as [`crate::measure::ends`] judges an end) means something nearer borders the
/// object there. Vertices without depth on both sides do not count; 0 when none has.
pub fn occluded_outline(profile: &Profile, depth: &DepthMap) -> f64 {
    let poly = &profile.outline_px;
    let n = poly.len();
    if n < 3 {
        return 0.0;
    }
    let sign = outward_sign(poly);
    let (mut judged, mut jumps) = (0usize, 0usize);
    for i in 0..n {
        let (a, b) = (poly[(i + n - 1) % n], poly[(i + 1) % n]);
        let t = [b[0] - a[0], b[1] - a[1]];
        let len = t[0].hypot(t[1]);
        if len < 1e-9 {
            continue;
        }
        // Outward: right of the direction of travel for a positive shoelace area.
        let out = [sign * t[1] / len, -sign * t[0] / len];
        let Some(jump) = outline_jump(depth, poly[i], out) else {
            continue;
        };
        judged += 1;
        if jump.towards_camera() {
            jumps += 1;
        }
    }
    if judged == 0 {
        0.0
    } else {
        jumps as f64 / judged as f64
    }
}

/// The convex hull of 2D points, counter-clockwise (Andrew's monotone chain).
pub(crate) fn convex_hull(mut pts: Vec<nalgebra::Point2<f64>>) -> Vec<nalgebra::Point2<f64>> {
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross =
        |o: &nalgebra::Point2<f64>, a: &nalgebra::Point2<f64>, b: &nalgebra::Point2<f64>| {
            (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
        };
    let mut h: Vec<nalgebra::Point2<f64>> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = h.len();
        let order: Vec<nalgebra::Point2<f64>> = if pass == 0 {
            pts.clone()
        } else {
            pts.iter().rev().copied().collect()
        };
        for p in &order {
            while h.len() >= start + 2 && cross(&h[h.len() - 2], &h[h.len() - 1], p) <= 0.0 {
                h.pop();
            }
            h.push(*p);
        }
        h.pop();
    }
    h
}

/// The signed distance of `p` into a counter-clockwise convex polygon: positive inside (to the
/// nearest edge), negative outside (minus the distance to the polygon).
pub(crate) fn hull_depth(hull: &[nalgebra::Point2<f64>], p: &nalgebra::Point2<f64>) -> f64 {
    let n = hull.len();
    let mut inside = true;
    let mut nearest = f64::INFINITY;
    for i in 0..n {
        let (a, b) = (hull[i], hull[(i + 1) % n]);
        let d = b - a;
        let w = p - a;
        let l2 = d.norm_squared().max(1e-18);
        if d.x * w.y - d.y * w.x < 0.0 {
            inside = false;
        }
        let t = (w.dot(&d) / l2).clamp(0.0, 1.0);
        nearest = nearest.min((w - d * t).norm());
    }
    if inside { nearest } else { -nearest }
}
#[cfg(test)]
mod tests {
    use super::*;

    fn inside(h: &ConvexPolyhedron, p: Vector3<f64>) -> bool {
        halfspaces_of(h)
            .unwrap()
            .iter()
            .all(|(n, d)| n.dot(&p) <= d + 1e-6)
    }

    /// Two cubes overlapping in a box: the intersection's vertices are that box's corners.
    #[test]
    fn the_intersection_of_two_cubes_is_their_overlap() {
        let cube = |o: [f64; 3], s: f64| {
            let mut v = Vec::new();
            for i in 0..8 {
                let b = |k: usize| if (i >> k) & 1 == 1 { s } else { 0.0 };
                v.push(Point3::new(o[0] + b(0), o[1] + b(1), o[2] + b(2)));
            }
            hull_of(&v).unwrap()
        };
        let a = cube([0.0, 0.0, 0.0], 1.0);
        let b = cube([0.5, 0.25, -0.5], 1.0);
        let i = intersect(&a, &b).unwrap();
        let aabb = i.local_aabb();
        for (k, (l, h)) in [(0.5, 1.0), (0.25, 1.0), (0.0, 0.5)].iter().enumerate() {
            assert!((f64::from(aabb.mins[k]) - l).abs() < 1e-6, "{aabb:?}");
            assert!((f64::from(aabb.maxs[k]) - h).abs() < 1e-6, "{aabb:?}");
        }
        assert!(inside(&i, Vector3::new(0.75, 0.5, 0.25)));
        assert!(!inside(&i, Vector3::new(0.25, 0.5, 0.25)));
        assert!(intersect(&a, &cube([2.0, 0.0, 0.0], 1.0)).is_none());
    }

    /// A box seen from above, its top 80 × 50 mm at 0.6 m and its height not seen: the hidden
    /// side is the box the fit has, its height the 30 mm the support allows
    /// (`unseen_extent_m`, the box standing on a support at 0.63 m), behind the top, grown by
    /// `grow` on every side; without that extent, the largest seen one (80 mm) stands for it.
    #[test]
    fn a_box_s_hidden_side_is_its_solid_down_to_the_support() {
        use crate::measure::{CuboidFit, ShapeModel};
        let fit = |unseen: Option<f64>| {
            let mut p = crate::collide::fixtures::empty_profile(0.6);
            p.shape = ShapeModel::Box;
            p.cuboid = Some(CuboidFit {
                axes_cam: [[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]],
                extents_m: [None, Some(0.08), Some(0.05)],
                centre_m: [0.01, -0.02, 0.6],
                faces: 1,
                planar_fraction: 1.0,
                rectangularity: 1.0,
                unseen_extent_m: unseen,
            });
            p
        };
        let grow = 0.0015;
        let bounds = |p: &Profile| {
            let pieces = solid_pieces(p, grow);
            assert_eq!(pieces.len(), 1);
            let (mut lo, mut hi) = (Vector3::repeat(f64::MAX), Vector3::repeat(f64::MIN));
            for q in &pieces[0] {
                lo = lo.inf(&q.coords);
                hi = hi.sup(&q.coords);
            }
            (lo, hi)
        };
        let (lo, hi) = bounds(&fit(Some(0.03)));
        let want_lo = Vector3::new(0.01 - 0.04 - grow, -0.02 - 0.025 - grow, 0.6 - grow);
        let want_hi = Vector3::new(0.01 + 0.04 + grow, -0.02 + 0.025 + grow, 0.63 + grow);
        assert!((lo - want_lo).norm() < 1e-9, "{lo:?}");
        assert!((hi - want_hi).norm() < 1e-9, "{hi:?}");
        let (lo, hi) = bounds(&fit(None));
        assert!((lo.z - (0.6 - grow)).abs() < 1e-9, "{lo:?}");
        assert!((hi.z - (0.68 + grow)).abs() < 1e-9, "{hi:?}");
    }

    /// The sphere's hull holds the ball: every point at radius r is inside, and the hull
    /// reaches no farther than 2 % beyond it.
    #[test]
    fn the_sphere_hull_holds_the_ball() {
        let c = Point3::new(0.1, -0.05, 0.7);
        let h = hull_of(&sphere_points(c, 0.03)).unwrap();
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        for k in 0..2000 {
            let z = 1.0 - 2.0 * (k as f64 + 0.5) / 2000.0;
            let rho = (1.0 - z * z).sqrt();
            let t = golden * k as f64 * 1.37;
            let p = c.coords + Vector3::new(rho * t.cos(), rho * t.sin(), z) * 0.03;
            assert!(inside(&h, p), "{p:?}");
        }
        let far = h
            .points()
            .iter()
            .map(|p| {
                (Vector3::new(f64::from(p.x), f64::from(p.y), f64::from(p.z)) - c.coords).norm()
            })
            .fold(0.0, f64::max);
        assert!(far < 0.03 * 1.02, "{far}");
    }
}
