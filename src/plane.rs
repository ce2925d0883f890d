//! Planes in 3D point sets: a least-squares fit and a RANSAC search for the dominant plane.
//!
//! [`fit`] is the total-least-squares plane: through the centroid, normal along the covariance's
//! smallest eigenvector (the direction of least spread). [`ransac`] draws point triples from a
//! seeded generator (the same input gives the same plane), keeps the plane with the most points
//! within [`RansacOptions::inlier_m`] (ties: the smaller summed residual), and refits it to its
//! inliers by [`fit`].
//!
//! [`frame_support`] is a whole frame's support plane (bin floor or table) and so its gravity:
//! one direction per frame, found once and passed down to the measuring core and the collision
//! scene, whose own planes (fitted to the depth around one object) may be a neighbour's face,
//! a heap or the bin wall.

use std::cell::RefCell;

use nalgebra::{Matrix3, Point2, Point3, SymmetricEigen, Unit, Vector3};
use rand::{RngExt, SeedableRng};

use crate::camera::Camera;
use crate::io::DepthMap;

/// A plane `{x : n · (x − point) = 0}`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// A point of the plane.
    pub point: Point3<f64>,
    /// Its unit normal (sign arbitrary unless a caller orients it).
    pub normal: Unit<Vector3<f64>>,
}

impl Plane {
    /// Signed distance of `p` from the plane along the normal.
    pub fn distance(&self, p: &Point3<f64>) -> f64 {
        self.normal.dot(&(p - self.point))
    }

    /// The same plane with its normal flipped when needed so that `toward` lies on its
    /// positive side (or on it).
    pub fn oriented_towards(self, toward: &Point3<f64>) -> Self {
        if self.distance(toward) < 0.0 {
            Self {
                normal: -self.normal,
                ..self
            }
        } else {
            self
        }
    }
}

/// The least-squares plane through `points` (at least three, not all on one line); `None`
/// otherwise.
pub fn fit(points: &[Point3<f64>]) -> Option<Plane> {
    if points.len() < 3 {
        return None;
    }
    let n = points.len() as f64;
    let c = points.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
    let mut cov = Matrix3::zeros();
    for p in points {
        let d = p.coords - c;
        cov += d * d.transpose();
    }
    let eig = SymmetricEigen::new(cov / n);
    let mut idx = [0, 1, 2];
    idx.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    // A line (two vanishing eigenvalues) has no plane.
    if eig.eigenvalues[idx[1]].is_nan()
        || eig.eigenvalues[idx[1]] <= 1e-18 * eig.eigenvalues[idx[2]].max(1e-300)
    {
        return None;
    }
    let normal = Unit::try_new(eig.eigenvectors.column(idx[0]).into_owned(), 1e-12)?;
    Some(Plane {
        point: Point3::from(c),
        normal,
    })
}

/// Options of [`ransac`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RansacOptions {
    /// Triples drawn (default 256: the chance that none of them falls on a plane holding 30 % of
    /// the points is 0.973^256 ≈ 1e-3).
    pub iterations: usize,
    /// Largest distance of an inlier from the plane, metres (default 0.005: above a D415's depth
    /// noise at 0.7 m).
    pub inlier_m: f64,
    /// Seed of the triple generator (default 0).
    pub seed: u64,
}

impl Default for RansacOptions {
    fn default() -> Self {
        Self {
            iterations: 256,
            inlier_m: 0.005,
            seed: 0,
        }
    }
}

/// The dominant plane of a point set and how well it is supported.
#[derive(Debug, Clone, PartialEq)]
pub struct PlaneFit {
    /// The plane refitted to its inliers.
    pub plane: Plane,
    /// Indices of the points within `inlier_m` of the refitted plane.
    pub inliers: Vec<usize>,
    /// RMS distance of the inliers from the refitted plane, metres.
    pub rms_m: f64,
}

/// Consecutive points [`ransac`] bounds by one box: a hypothesis whose plane lies clear of the
/// box (farther than the inlier distance from all of it) counts none of them without reading
/// them, and the search checks between runs that a hypothesis can still win.
pub const RANSAC_RUN: usize = 16;

/// How far below the exact distance from a run's box its floating-point bound may lie,
/// metres: a few ulps of coordinates of a few metres, with a wide margin. A run is skipped only
/// when its box lies farther than the inlier distance plus this, so no point the search would
/// have counted is skipped.
const RUN_CLEAR_MARGIN_M: f64 = 1e-9;

/// The points of a [`ransac`] search by coordinate (so that a run's count is a vector loop)
/// and the axis-aligned box of each run of [`RANSAC_RUN`] of them (its centre and half-extents).
struct RansacPoints {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    runs: Vec<(Vector3<f64>, Vector3<f64>)>,
    /// The box of each [`RANSAC_GROUP`] runs.
    groups: Vec<(Vector3<f64>, Vector3<f64>)>,
}

/// Runs [`ransac`] bounds by one box before their own.
pub const RANSAC_GROUP: usize = 8;

/// The centre and half-extents of the axis-aligned box of `boxes` (centres and half-extents).
fn box_of(
    corners: impl Iterator<Item = (Vector3<f64>, Vector3<f64>)>,
) -> (Vector3<f64>, Vector3<f64>) {
    let (lo, hi) = corners.fold(
        (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        ),
        |(lo, hi), (a, b)| (lo.inf(&a), hi.sup(&b)),
    );
    ((lo + hi) * 0.5, (hi - lo) * 0.5)
}

impl RansacPoints {
    fn new(points: &[Point3<f64>]) -> Self {
        let runs: Vec<_> = points
            .chunks(RANSAC_RUN)
            .map(|run| box_of(run.iter().map(|p| (p.coords, p.coords))))
            .collect();
        let groups = runs
            .chunks(RANSAC_GROUP)
            .map(|g| box_of(g.iter().map(|(c, h)| (c - h, c + h))))
            .collect();
        Self {
            x: points.iter().map(|p| p.x).collect(),
            y: points.iter().map(|p| p.y).collect(),
            z: points.iter().map(|p| p.z).collect(),
            runs,
            groups,
        }
    }

    /// How many points lie within `tol` of `plane` (its [`Plane::distance`], bit for bit),
    /// or `None` as soon as fewer than `need` can.
    fn count_within(&self, plane: &Plane, tol: f64, need: usize) -> Option<usize> {
        let n = plane.normal.into_inner();
        let reach = tol + RUN_CLEAR_MARGIN_M;
        let a = plane.point;
        let (mut count, mut left) = (0usize, self.x.len());
        // Every point of a box lies at least this far from the plane (NaN for a box of no
        // finite point, which is then read point by point).
        let clear = |(centre, half): &(Vector3<f64>, Vector3<f64>)| {
            n.dot(&(centre - a.coords)).abs() - n.abs().dot(half) > reach
        };
        let len = self.x.len();
        for (g, group) in self.groups.iter().enumerate() {
            let first = g * RANSAC_GROUP;
            if clear(group) {
                left -= ((first + RANSAC_GROUP) * RANSAC_RUN).min(len) - first * RANSAC_RUN;
                continue;
            }
            for (k, run) in self.runs.iter().enumerate().skip(first).take(RANSAC_GROUP) {
                if count + left < need {
                    return None;
                }
                let (lo, hi) = (k * RANSAC_RUN, ((k + 1) * RANSAC_RUN).min(len));
                left -= hi - lo;
                if clear(run) {
                    continue;
                }
                // `Plane::distance`'s arithmetic in its order: `(nx dx + ny dy) + nz dz`.
                count += self.x[lo..hi]
                    .iter()
                    .zip(&self.y[lo..hi])
                    .zip(&self.z[lo..hi])
                    .map(|((&x, &y), &z)| {
                        let d = (n.x * (x - a.x) + n.y * (y - a.y)) + n.z * (z - a.z);
                        usize::from(d.abs() <= tol)
                    })
                    .sum::<usize>();
            }
            if count + left < need {
                return None;
            }
        }
        (count >= need).then_some(count)
    }
}

/// The hypotheses of a [`ransac`] search (at least three points): `opts.iterations` (at least
/// one) triples drawn from the seeded generator, each the plane through its first point, those
/// that span one.
fn hypotheses<'a>(
    points: &'a [Point3<f64>],
    opts: &RansacOptions,
) -> impl Iterator<Item = Plane> + 'a {
    let n = points.len();
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(opts.seed);
    (0..opts.iterations.max(1)).filter_map(move |_| {
        let (a, b, c) = (
            rng.random_range(0..n),
            rng.random_range(0..n),
            rng.random_range(0..n),
        );
        let (pa, pb, pc) = (points[a], points[b], points[c]);
        let normal = Unit::try_new((pb - pa).cross(&(pc - pa)), 1e-12)?;
        Some(Plane { point: pa, normal })
    })
}

/// The plane with the most points within `opts.inlier_m` (see the module docs); `None` with
/// fewer than three points or when no triple spans a plane.
///
/// A hypothesis counts its points a run at a time ([`RANSAC_RUN`] consecutive points), skipping
/// a run whose box lies clear of its plane, and stops once it cannot reach the best count; one
/// that can win then sums its residuals over every point in order. So the counts and sums that
/// decide are those of a point-by-point count, bit for bit, and so is the answer.
pub fn ransac(points: &[Point3<f64>], opts: &RansacOptions) -> Option<PlaneFit> {
    let n = points.len();
    if n < 3 {
        return None;
    }
    let tol = opts.inlier_m.max(0.0);
    let soa = RansacPoints::new(points);
    let mut best: Option<(usize, f64, Plane)> = None;
    for plane in hypotheses(points, opts) {
        // A plane that cannot reach the best count even if every point left were an inlier is
        // not kept whatever its residual.
        let need = best.as_ref().map_or(0, |(bc, _, _)| *bc);
        let Some(count) = soa.count_within(&plane, tol, need) else {
            continue;
        };
        let resid = points
            .iter()
            .map(|p| plane.distance(p).abs())
            .filter(|&d| d <= tol)
            .fold(0.0, |s, d| s + d);
        let better = match &best {
            None => true,
            Some((bc, br, _)) => count > *bc || (count == *bc && resid < *br),
        };
        if better {
            best = Some((count, resid, plane));
        }
    }
    let (_, _, rough) = best?;
    let near: Vec<Point3<f64>> = points
        .iter()
        .filter(|p| rough.distance(p).abs() <= tol)
        .copied()
        .collect();
    let plane = fit(&near).unwrap_or(rough);
    let inliers: Vec<usize> = (0..n)
        .filter(|&i| plane.distance(&points[i]).abs() <= tol)
        .collect();
    let rms_m = if inliers.is_empty() {
        0.0
    } else {
        (inliers
            .iter()
            .map(|&i| plane.distance(&points[i]).powi(2))
            .sum::<f64>()
            / inliers.len() as f64)
            .sqrt()
    };
    Some(PlaneFit {
        plane,
        inliers,
        rms_m,
    })
}

/// Why [`support`] found no support plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SupportMiss {
    /// Fewer than three points, or no triple spans a plane.
    NoPlane,
    /// The dominant plane holds only this fraction of the points.
    TooFew {
        /// Its share of the points.
        fraction: f64,
    },
}

/// The support plane (bin floor or table) of a point set seen from `viewpoint`: the
/// [`ransac`] plane when it holds at least `min_fraction` of the points, its normal turned
/// towards the viewpoint ("up"; gravity is its negation). In a bin the floor, or the table
/// around it, holds the most points; walls are seen edge-on and hold few.
pub fn support(
    points: &[Point3<f64>],
    opts: &RansacOptions,
    min_fraction: f64,
    viewpoint: &Point3<f64>,
) -> Result<PlaneFit, SupportMiss> {
    let fit = ransac(points, opts).ok_or(SupportMiss::NoPlane)?;
    let fraction = fit.inliers.len() as f64 / points.len() as f64;
    if fraction < min_fraction {
        return Err(SupportMiss::TooFew { fraction });
    }
    Ok(PlaneFit {
        plane: fit.plane.oriented_towards(viewpoint),
        ..fit
    })
}

/// Where a consumer of one object (the measuring core's standing axis, the collision scene's
/// hidden side) takes gravity from.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GravitySource {
    /// The whole frame's support plane ([`frame_support`] of the depth map, default options;
    /// the local plane's when the frame has none).
    #[default]
    Frame,
    /// The dominant plane of the depth around the object (what girth did before: in a
    /// cluttered bin often a neighbour's face, a heap or the bin wall).
    Local,
    /// This direction, camera frame (a unit vector, down): the frame's, found once and passed
    /// down by the pipeline.
    Given([f64; 3]),
}

impl GravitySource {
    /// The direction asked for: [`GravitySource::Given`]'s (normalised; `None` when not finite
    /// and non-zero), the frame's from `depth` for [`GravitySource::Frame`] (`None` without a
    /// support plane), `None` for [`GravitySource::Local`] (the caller fits its own).
    pub fn resolve(&self, depth: &DepthMap, camera: &Camera) -> Option<Unit<Vector3<f64>>> {
        match self {
            Self::Local => None,
            Self::Given(g) => {
                let v = Vector3::from(*g);
                v.iter()
                    .all(|c| c.is_finite())
                    .then(|| Unit::try_new(v, 1e-12))
                    .flatten()
            }
            Self::Frame => frame_support(depth, camera, &FrameSupportOptions::default())
                .ok()
                .map(|s| s.gravity_cam),
        }
    }
}

/// Options of [`frame_support`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameSupportOptions {
    /// Grid step over the image, px (default 8).
    pub stride_px: u32,
    /// The plane search.
    pub ransac: RansacOptions,
    /// Least fraction of the sampled points on the plane for it to count as the support
    /// (default 0.2).
    pub min_inlier_fraction: f64,
}

impl Default for FrameSupportOptions {
    fn default() -> Self {
        Self {
            stride_px: 8,
            ransac: RansacOptions::default(),
            min_inlier_fraction: 0.2,
        }
    }
}

/// The support plane of a frame ([`frame_support`]).
#[derive(Debug, Clone, PartialEq)]
pub struct FrameSupport {
    /// Unit gravity direction in the camera frame (down: away from the camera, into the plane).
    pub gravity_cam: Unit<Vector3<f64>>,
    /// The plane, its normal pointing up (towards the camera).
    pub plane: Plane,
    /// Fraction of the sampled points on it.
    pub inlier_fraction: f64,
    /// RMS distance of those points from it, metres.
    pub rms_m: f64,
    /// The depth samples fitted.
    pub samples: usize,
}

/// What [`frame_support`] last answered on this thread: its inputs (the options, the camera,
/// the image size and the sampled depths, bit for bit) and its answer.
type FrameSupportMemo = (
    FrameSupportOptions,
    Camera,
    (u32, u32),
    Vec<u32>,
    Result<FrameSupport, SupportMiss>,
);

thread_local! {
    static FRAME_SUPPORT_MEMO: RefCell<Option<FrameSupportMemo>> = const { RefCell::new(None) };
}

/// The support plane and gravity of a whole frame: the depth map back-projected on a grid of
/// [`FrameSupportOptions::stride_px`] pixels and its dominant plane ([`support`]), the normal
/// turned towards the camera ("up"; gravity the other way). In a bin the floor (or the table
/// around it) holds the most points; walls are seen edge-on and hold few.
///
/// Every object of a frame asks for the same plane, so each thread keeps its last answer with
/// the sampled depths it came from: the same depths (bit for bit), camera and options give it
/// again without the search (a few milliseconds on a 1280 × 720 frame).
pub fn frame_support(
    depth: &DepthMap,
    camera: &Camera,
    opts: &FrameSupportOptions,
) -> Result<FrameSupport, SupportMiss> {
    let stride = opts.stride_px.max(1) as usize;
    let (w, h) = depth.dimensions();
    // The sampled depths' bits, row by row (a NaN's, which no depth the map holds, where it
    // has none): the memo's key, and the points when it misses.
    let mut key = Vec::with_capacity((w as usize).div_ceil(stride) * (h as usize).div_ceil(stride));
    let range = depth.range();
    if w > 0 {
        for row in depth.as_slice().chunks_exact(w as usize).step_by(stride) {
            key.extend(row.iter().step_by(stride).map(|&d| {
                if range.contains(d) {
                    d.to_bits()
                } else {
                    u32::MAX
                }
            }));
        }
    }
    let hit = FRAME_SUPPORT_MEMO.with(|m| {
        m.borrow().as_ref().and_then(|(o, c, size, k, r)| {
            (o == opts && c == camera && *size == (w, h) && *k == key).then(|| r.clone())
        })
    });
    if let Some(r) = hit {
        return r;
    }
    let cols = (w as usize).div_ceil(stride);
    let mut pts = Vec::with_capacity(key.len());
    for (i, &bits) in key.iter().enumerate() {
        let (x, y) = ((i % cols) * stride, (i / cols) * stride);
        if bits != u32::MAX
            && let Some(p) = camera.back_project(
                Point2::new(x as f64, y as f64),
                f64::from(f32::from_bits(bits)),
            )
        {
            pts.push(p);
        }
    }
    let r = support(
        &pts,
        &opts.ransac,
        opts.min_inlier_fraction,
        &Point3::origin(),
    )
    .map(|fit| FrameSupport {
        gravity_cam: -fit.plane.normal,
        plane: fit.plane,
        inlier_fraction: fit.inliers.len() as f64 / pts.len() as f64,
        rms_m: fit.rms_m,
        samples: pts.len(),
    });
    FRAME_SUPPORT_MEMO.with(|m| {
        *m.borrow_mut() = Some((*opts, *camera, (w, h), key, r.clone()));
    });
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ransac_finds_a_tilted_plane_under_clutter_and_is_repeatable() {
        // A plane through (0, 0, 0.7) with normal (0.2, −0.5, −1) (normalised), 60 % of the
        // points on it with ±1 mm of noise, the rest scattered 2–10 cm in front of it.
        let n = Unit::new_normalize(Vector3::new(0.2, -0.5, -1.0));
        let (u, v) = (
            n.cross(&Vector3::x()).normalize(),
            n.cross(&n.cross(&Vector3::x())).normalize(),
        );
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(7);
        let o = Point3::new(0.0, 0.0, 0.7);
        let mut pts = Vec::new();
        for k in 0..2000 {
            let (a, b): (f64, f64) = (rng.random_range(-0.2..0.2), rng.random_range(-0.2..0.2));
            let h = if k % 5 < 3 {
                rng.random_range(-0.001..0.001)
            } else {
                rng.random_range(0.02..0.10)
            };
            pts.push(o + u * a + v * b + n.into_inner() * h);
        }
        let f = ransac(&pts, &RansacOptions::default()).unwrap();
        // 1200 points on the plane; noise ±1 mm uniform gives an RMS of 0.58 mm.
        assert!(
            (1150..=1250).contains(&f.inliers.len()),
            "{}",
            f.inliers.len()
        );
        let angle = f.plane.normal.angle(&n).min(f.plane.normal.angle(&-n));
        assert!(angle < 0.2f64.to_radians(), "{}", angle.to_degrees());
        assert!(f.plane.distance(&o).abs() < 5e-4);
        assert!(f.rms_m < 8e-4, "{}", f.rms_m);
        assert_eq!(ransac(&pts, &RansacOptions::default()), Some(f));
    }

    /// A floor under scattered clutter, seen from a camera above it: `support` turns the
    /// normal up (towards the camera) whatever sign the fit gave, and refuses a set whose
    /// dominant plane holds less than the asked share.
    #[test]
    fn support_is_the_floor_turned_towards_the_viewer() {
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(3);
        let mut pts = Vec::new();
        for k in 0..1000 {
            let (x, y): (f64, f64) = (rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3));
            // The floor at z = 0.8 (camera at the origin looking along +z); 30 % clutter above it.
            let z = if k % 10 < 7 {
                0.8
            } else {
                rng.random_range(0.6..0.78)
            };
            pts.push(Point3::new(x, y, z));
        }
        let eye = Point3::origin();
        let f = support(&pts, &RansacOptions::default(), 0.2, &eye).unwrap();
        assert!(f.plane.normal.z < -0.9999, "{:?}", f.plane.normal);
        assert!((f.plane.point.z - 0.8).abs() < 1e-9);
        assert_eq!(f.inliers.len(), 700);
        match support(&pts, &RansacOptions::default(), 0.75, &eye) {
            Err(SupportMiss::TooFew { fraction }) => assert!((fraction - 0.7).abs() < 1e-12),
            other => panic!("{other:?}"),
        }
        assert_eq!(
            support(&pts[..2], &RansacOptions::default(), 0.2, &eye),
            Err(SupportMiss::NoPlane)
        );
    }

    /// The point-by-point search `ransac` stands for: every hypothesis counts and sums every
    /// point, in order (what it did before its runs, boxes and early stops).
    fn ransac_point_by_point(points: &[Point3<f64>], opts: &RansacOptions) -> Option<Plane> {
        let mut best: Option<(usize, f64, Plane)> = None;
        for plane in hypotheses(points, opts) {
            let (mut count, mut resid) = (0usize, 0.0);
            for p in points {
                let d = plane.distance(p).abs();
                if d <= opts.inlier_m {
                    count += 1;
                    resid += d;
                }
            }
            if best
                .as_ref()
                .is_none_or(|(bc, br, _)| count > *bc || (count == *bc && resid < *br))
            {
                best = Some((count, resid, plane));
            }
        }
        best.map(|(_, _, p)| p)
    }

    /// `ransac`'s runs, boxes and early stops choose the very hypothesis a point-by-point count
    /// does (the refit then sees the same points): on floors tilted every way under clutter,
    /// with ties (each point repeated), points in random order (boxes that bound little) and
    /// missing or infinite coordinates, the planes are equal bit for bit.
    #[test]
    fn ransac_chooses_what_a_point_by_point_count_chooses() {
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(11);
        for case in 0..24 {
            let n = Unit::new_normalize(Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..-0.2),
            ));
            let u = n.cross(&Vector3::x()).normalize();
            let v = n.cross(&u);
            let o = Point3::new(0.0, 0.0, 0.7);
            let mut pts = Vec::new();
            // A grid over the floor in raster order, a quarter of it clutter 1-10 cm above.
            for i in 0..60 {
                for j in 0..40 {
                    let (a, b) = (f64::from(i) * 0.01 - 0.3, f64::from(j) * 0.01 - 0.2);
                    let up = if rng.random_range(0..4) == 0 {
                        rng.random_range(0.01..0.10)
                    } else {
                        rng.random_range(-0.003..0.003)
                    };
                    pts.push(o + u * a + v * b + n.into_inner() * up);
                }
            }
            match case % 4 {
                1 => pts = pts.iter().flat_map(|&p| [p, p]).collect(),
                2 => {
                    for k in (1..pts.len()).rev() {
                        pts.swap(k, rng.random_range(0..=k));
                    }
                }
                3 => {
                    for k in (0..pts.len()).step_by(37) {
                        pts[k] = Point3::new(f64::NAN, 0.0, f64::INFINITY);
                    }
                }
                _ => {}
            }
            let opts = RansacOptions {
                seed: case,
                ..RansacOptions::default()
            };
            let want = ransac_point_by_point(&pts, &opts).unwrap();
            let near: Vec<_> = pts
                .iter()
                .filter(|p| want.distance(p).abs() <= opts.inlier_m)
                .copied()
                .collect();
            let got = ransac(&pts, &opts).unwrap();
            assert_eq!(got.plane, fit(&near).unwrap(), "case {case}");
            // Each count alone, on planes through random triples and the floor's own.
            let soa = RansacPoints::new(&pts);
            for k in 0..200 {
                let plane = if k == 0 {
                    Plane {
                        point: o,
                        normal: n,
                    }
                } else {
                    let [a, b, c] = [0; 3].map(|_| pts[rng.random_range(0..pts.len())]);
                    let Some(normal) = Unit::try_new((b - a).cross(&(c - a)), 1e-12) else {
                        continue;
                    };
                    Plane { point: a, normal }
                };
                let want = pts
                    .iter()
                    .filter(|p| plane.distance(p).abs() <= opts.inlier_m)
                    .count();
                assert_eq!(soa.count_within(&plane, opts.inlier_m, 0), Some(want));
                assert_eq!(soa.count_within(&plane, opts.inlier_m, want), Some(want));
                assert_eq!(soa.count_within(&plane, opts.inlier_m, want + 1), None);
            }
        }
    }

    #[test]
    fn degenerate_sets_have_no_plane() {
        assert!(fit(&[Point3::origin(), Point3::new(1.0, 0.0, 0.0)]).is_none());
        let line: Vec<_> = (0..10)
            .map(|i| Point3::new(f64::from(i), 0.0, 0.0))
            .collect();
        assert!(fit(&line).is_none());
        assert!(ransac(&line, &RansacOptions::default()).is_none());
    }
}
