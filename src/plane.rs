//! Planes in 3D point sets: a least-squares fit and a RANSAC search for the dominant plane.
//!
//! [`fit`] is the total-least-squares plane: through the centroid, normal along the covariance's
//! smallest eigenvector (the direction of least spread). [`ransac`] draws point triples from a
//! seeded generator (the same input gives the same plane), keeps the plane with the most points
//! within [`RansacOptions::inlier_m`] (ties: the smaller summed residual), and refits it to its
//! inliers by [`fit`].

use nalgebra::{Matrix3, Point3, SymmetricEigen, Unit, Vector3};
use rand::{RngExt, SeedableRng};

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
