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

/// Points [`ransac`] counts between its checks that a hypothesis can still win.
const RANSAC_BLOCK: usize = 64;

/// The plane with the most points within `opts.inlier_m` (see the module docs); `None` with
/// fewer than three points or when no triple spans a plane.
pub fn ransac(points: &[Point3<f64>], opts: &RansacOptions) -> Option<PlaneFit> {
    let n = points.len();
    if n < 3 {
        return None;
    }
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(opts.seed);
    let tol = opts.inlier_m.max(0.0);
    let mut best: Option<(usize, f64, Plane)> = None;
    for _ in 0..opts.iterations.max(1) {
        let (a, b, c) = (
            rng.random_range(0..n),
            rng.random_range(0..n),
            rng.random_range(0..n),
        );
        let (pa, pb, pc) = (points[a], points[b], points[c]);
        let Some(normal) = Unit::try_new((pb - pa).cross(&(pc - pa)), 1e-12) else {
            continue;
        };
        let plane = Plane { point: pa, normal };
        let (mut count, mut resid) = (0usize, 0.0);
        // A plane that cannot reach the best count even if every point left were an inlier is
        // not kept whatever its residual: its count stops there (a block of points at a time).
        let need = best.as_ref().map_or(0, |(bc, _, _)| *bc);
        let mut left = n;
        for block in points.chunks(RANSAC_BLOCK) {
            if count + left < need {
                break;
            }
            left -= block.len();
            for p in block {
                let d = plane.distance(p).abs();
                if d <= tol {
                    count += 1;
                    resid += d;
                }
            }
        }
        if count + left < need {
            continue;
        }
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
    let stride = opts.stride_px.max(1);
    let (w, h) = depth.dimensions();
    let mut pixels = Vec::new();
    let mut key = Vec::new();
    for y in (0..h).step_by(stride as usize) {
        for x in (0..w).step_by(stride as usize) {
            match depth.get(i64::from(x), i64::from(y)) {
                Some(z) => {
                    pixels.push((x, y, z));
                    key.push(z.to_bits());
                }
                // A NaN's bits: no depth the map holds.
                None => key.push(u32::MAX),
            }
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
    let pts: Vec<Point3<f64>> = pixels
        .iter()
        .filter_map(|&(x, y, z)| {
            camera.back_project(Point2::new(f64::from(x), f64::from(y)), f64::from(z))
        })
        .collect();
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
