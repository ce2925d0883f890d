//! The sphere model: is the object a ball, and if so its centre and diameter.
//!
//! A sphere's silhouette is where the viewing rays graze it: a right circular cone about the ray
//! `a` to its centre, of half-angle `φ` with `sin φ = R / c` (`c` the distance to the centre).
//! The unit rays through the boundary polygon's vertices therefore end on a circle of the unit
//! sphere, in a plane of normal `a` at `a · r = cos φ`: the plane through them fitted by least
//! squares (the smallest eigenvector of their covariance) gives `a` and `φ` at once, off the
//! optical axis and through lens distortion alike. The depth at the centre's pixel is the front
//! point's, `z_f = (c − R) a_z`, hence, as for a cross-section ([`super::section`]),
//! `c = z_f / (a_z (1 − sin φ))`, `R = c sin φ`.
//!
//! It is a sphere when (all three must hold):
//! - the rays fit their circle to within 1.5 % of `φ` (RMS): the silhouette is a circle seen
//!   through the camera (an ellipse in the image when off-axis), not a rod's or a box's outline;
//! - the depth inside the silhouette's inner 70 % matches the sphere's cap to within
//!   `max(3 mm, 0.1 R)` (RMS): a standing can's flat top has a circular outline but a flat depth;
//! - at least 60 % of those pixels have depth.

use nalgebra::{Matrix3, Point2, Point3, Vector3};

use super::mask::CleanMask;
use crate::camera::Camera;
use crate::io::DepthMap;

/// A fitted sphere, camera frame, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SphereFit {
    /// Centre.
    pub centre: Point3<f64>,
    /// Diameter.
    pub diameter_m: f64,
    /// The unit ray to the centre.
    pub axis: Vector3<f64>,
    /// RMS of the depth inside the silhouette against the sphere's cap, metres.
    pub depth_rms_m: f64,
}

/// Largest RMS of the silhouette rays about their circle, as a fraction of `φ`.
pub const SILHOUETTE_RMS: f64 = 0.015;

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[v.len() / 2])
}

/// Where the ray `dir` (unit) first meets the sphere, metres along it.
fn hit(dir: &Vector3<f64>, centre: &Vector3<f64>, r: f64) -> Option<f64> {
    let b = dir.dot(centre);
    let disc = b * b - (centre.norm_squared() - r * r);
    (disc >= 0.0).then(|| b - disc.sqrt())
}

/// The sphere that `clean` and `depth` show, if they show one (see the module docs).
pub fn detect(clean: &CleanMask, depth: &DepthMap, camera: &Camera) -> Option<SphereFit> {
    let poly = &clean.polygon;
    if poly.len() < 8 {
        return None;
    }
    // Rays through the boundary, resampled evenly along it so that RDP's uneven vertices do not
    // weight the fit.
    let mut rays: Vec<Vector3<f64>> = Vec::new();
    let n = poly.len();
    let perim: f64 = (0..n)
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            (b[0] - a[0]).hypot(b[1] - a[1])
        })
        .sum();
    let step = (perim / 256.0).max(0.5);
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let l = (b[0] - a[0]).hypot(b[1] - a[1]);
        let k = (l / step).ceil().max(1.0) as usize;
        for j in 0..k {
            let t = j as f64 / k as f64;
            let p = Point2::new(a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t);
            rays.extend(camera.ray(p).map(|r| r.into_inner()));
        }
    }
    if rays.len() < 16 {
        return None;
    }
    let mean = rays.iter().sum::<Vector3<f64>>() / rays.len() as f64;
    let cov: Matrix3<f64> = rays
        .iter()
        .map(|r| (r - mean) * (r - mean).transpose())
        .sum();
    let eig = cov.symmetric_eigen();
    let mut axis: Vector3<f64> = eig.eigenvectors.column(eig.eigenvalues.imin()).into_owned();
    if axis.dot(&mean) < 0.0 {
        axis = -axis;
    }
    let cos_phi = mean.dot(&axis).clamp(-1.0, 1.0);
    let phi = cos_phi.acos();
    if !(phi > 1e-4 && phi < 1.2) || axis.z <= 1e-6 {
        return None;
    }
    let rms_angle = (rays
        .iter()
        .map(|r| (r.dot(&axis).clamp(-1.0, 1.0).acos() - phi).powi(2))
        .sum::<f64>()
        / rays.len() as f64)
        .sqrt();
    if rms_angle > SILHOUETTE_RMS * phi {
        return None;
    }
    // Front depth: the median over a small disc about the centre's pixel.
    let c_px = camera.project(&Point3::from(axis))?;
    let r_px = {
        let edge = Point2::new(poly[0][0], poly[0][1]);
        (edge - c_px).norm()
    };
    let win = (0.1 * r_px).clamp(1.0, 6.0);
    let mut zs = Vec::new();
    let wi = win.ceil() as i64;
    for dy in -wi..=wi {
        for dx in -wi..=wi {
            let (x, y) = (c_px.x.round() as i64 + dx, c_px.y.round() as i64 + dy);
            if ((dx * dx + dy * dy) as f64) <= win * win && clean.contains(x, y) {
                zs.extend(depth.get(x, y).map(f64::from));
            }
        }
    }
    let z_f = median(&mut zs)?;
    let sin_phi = phi.sin();
    let c = z_f / (axis.z * (1.0 - sin_phi));
    let r = c * sin_phi;
    let centre = axis * c;
    if !(r.is_finite() && r > 0.0) {
        return None;
    }
    // The cap: the depth inside the inner 70 % of the silhouette against the sphere's.
    let (mut sq, mut count, mut with_depth) = (0.0, 0usize, 0usize);
    let x0 = clean.x0 as i64;
    let y0 = clean.y0 as i64;
    for (x, y, p) in clean.crop.enumerate_pixels() {
        if p.0[0] == 0 {
            continue;
        }
        let (fx, fy) = (x0 + i64::from(x), y0 + i64::from(y));
        let Some(ray) = camera.ray(Point2::new(fx as f64, fy as f64)) else {
            continue;
        };
        let ray = ray.into_inner();
        if ray.dot(&axis).clamp(-1.0, 1.0).acos() > 0.7 * phi {
            continue;
        }
        count += 1;
        let (Some(z), Some(t)) = (depth.get(fx, fy), hit(&ray, &centre, r)) else {
            continue;
        };
        with_depth += 1;
        sq += (f64::from(z) - t * ray.z).powi(2);
    }
    if count < 12 || with_depth * 10 < count * 6 {
        return None;
    }
    let depth_rms_m = (sq / with_depth as f64).sqrt();

    if depth_rms_m > (0.1 * r).max(0.003) {
        return None;
    }
    Some(SphereFit {
        centre: Point3::from(centre),
        diameter_m: 2.0 * r,
        axis,
        depth_rms_m,
    })
}
