//! The sphere model: is the object a ball, and if so its centre and diameter.
//!
//! A sphere's silhouette is where the viewing rays graze it: a right circular cone about the ray
//! `a` to its centre, of half-angle `φ` with `sin φ = R / c` (`c` the distance to the centre).
//! The unit rays through the boundary polygon's vertices therefore end on a circle of the unit
//! sphere, in a plane of normal `a` at `a · r = cos φ`: the plane through them fitted by least
//! squares (the smallest eigenvector of their covariance) gives `a` and `φ` at once, off the
//! optical axis and through lens distortion alike. The depth at the centre's pixel is the front
//! point's, `z_f = (c − R) a_z`, hence, as for a cross-section ([`super::section`]),
//! `c = z_f / (a_z (1 − sin φ))`, `R = c sin φ`; every other pixel of the cap gives `c` the same
//! way (below), and their median is used.
//!
//! The boundary where something nearer the camera hides the ball (the depth just outside jumps
//! towards the camera, as [`super::ends`] judges a tip) or the image border cuts it is not the
//! ball's outline and is left out of the fit. What remains must show enough of the circle: the
//! rays on it must be half of those kept and cover [`ARC_SHARE`] of it by angle about its axis
//! (a ball's visible depth is its cap whatever hides the rest, so a ball cut by a neighbour and
//! the border is judged on what it shows).
//!
//! It is a sphere when (all must hold):
//! - the rays fit their circle to within 1.5 % of `φ` (RMS), over the rays within 2.5 times
//!   that of it (a trimmed fit), which are at least half the outline: the silhouette is a
//!   circle seen through the camera (an ellipse in the image when off-axis), not a rod's or a
//!   box's outline, where part of it may be cut by a neighbour at the ball's own depth;
//! - the depth inside the silhouette's inner 70 % matches the sphere's cap to within
//!   `max(1 mm, 0.03 R)`: the RMS of the residuals averaged over 4 × 4 px blocks, over the
//!   best-fitting 80 % of the blocks. A standing can's flat top has a circular outline but a
//!   flat depth, about `0.08 R` from the cap (RMS; a standing can under the camera on the fit
//!   scenes read 1.9 mm); the blocks' means carry a quarter of the sensor's noise, which
//!   per pixel is 3.2 mm at 0.9 m for a D415 and made two fully visible balls there read
//!   2.0–2.1 mm over single pixels, over the 2 mm allowed then (31 balls of the fit scenes
//!   read 0.15–0.52 mm over blocks);
//! - at least 60 % of those pixels have depth;
//! - inside the circle the depth does not show what lies behind the sphere ([`DISK_FARTHER`]):
//!   the camera sees a ball or what hides it there, while the arc of something else fitted as
//!   a circle (a banana's outer side) has the floor inside it.

use nalgebra::{Matrix3, Point2, Point3, Vector3};

use super::mask::CleanMask;
use crate::camera::Camera;
use crate::io::DepthMap;
use crate::math::median::upper_median;

/// A fitted sphere, camera frame, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SphereFit {
    /// Centre.
    pub centre: Point3<f64>,
    /// Diameter.
    pub diameter_m: f64,
    /// The unit ray to the centre.
    pub axis: Vector3<f64>,
    /// RMS of the depth inside the silhouette against the sphere's cap (over
    /// [`CAP_BLOCK_PX`]² blocks' mean residuals, the best-fitting [`CAP_SHARE`] of them), metres.
    pub depth_rms_m: f64,
    /// The share of the circle, by angle about the axis, that the outline's rays on it cover
    /// (see [`ARC_SHARE`]).
    pub arc_share: f64,
}

/// Largest RMS of the silhouette rays about their circle, as a fraction of `φ`.
pub const SILHOUETTE_RMS: f64 = 0.015;

/// Where the ray `dir` (unit) first meets the sphere, metres along it.
fn hit(dir: &Vector3<f64>, centre: &Vector3<f64>, r: f64) -> Option<f64> {
    let b = dir.dot(centre);
    let disc = b * b - (centre.norm_squared() - r * r);
    (disc >= 0.0).then(|| b - disc.sqrt())
}

/// Whether the boundary at `p` (outward roughly along `out`) is where something nearer the camera
/// hides the object, or the image border: the median depth 2–5 px outside is nearer than the
/// object's nearest 2–5 px inside by `max(5 mm, 1 %)` (as [`super::ends`] judges a tip), or the
/// outside runs off the image.
fn occluding_edge(clean: &CleanMask, depth: &DepthMap, p: [f64; 2], out: [f64; 2]) -> bool {
    let l = out[0].hypot(out[1]);
    if l < 1e-9 {
        return false;
    }
    let d = [out[0] / l, out[1] / l];
    let (w, h) = (f64::from(depth.width()), f64::from(depth.height()));
    // At most four samples each side (no allocation: this runs for every outline sample).
    let (mut inside, mut n_in) = ([0.0f64; 4], 0);
    let (mut outside, mut n_out) = ([0.0f64; 4], 0);
    for k in 2..=5 {
        let k = f64::from(k);
        let (ix, iy) = (p[0] - d[0] * k, p[1] - d[1] * k);
        if clean.contains_f(ix, iy)
            && let Some(z) = depth.get_nearest(ix, iy)
        {
            inside[n_in] = f64::from(z);
            n_in += 1;
        }
        let (ox, oy) = (p[0] + d[0] * k, p[1] + d[1] * k);
        if ox < -0.5 || oy < -0.5 || ox >= w - 0.5 || oy >= h - 0.5 {
            return true;
        }
        if !clean.contains_f(ox, oy)
            && let Some(z) = depth.get_nearest(ox, oy)
        {
            outside[n_out] = f64::from(z);
            n_out += 1;
        }
    }
    let (Some(z_in), Some(z_out)) = (
        inside[..n_in].iter().copied().reduce(f64::min),
        upper_median(&mut outside[..n_out]),
    ) else {
        return false;
    };
    z_out < z_in - (0.01 * z_in).max(0.005)
}

/// A ray farther than this many [`SILHOUETTE_RMS`] tolerances from the fitted circle is not on
/// the ball's outline.
pub const TRIM: f64 = 2.5;
/// Rounds of the trimmed circle fit.
const TRIM_ROUNDS: usize = 3;

/// The circle of the unit sphere that unit rays lie on: the plane through them by least squares
/// (its normal the smallest eigenvector of their covariance, towards them) and the cone's
/// half-angle `φ`, `cos φ = mean · axis`. `None` when it is degenerate or faces away.
fn circle_of_rays(rays: &[Vector3<f64>]) -> Option<(Vector3<f64>, f64)> {
    if rays.len() < 3 {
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
    let phi = mean.dot(&axis).clamp(-1.0, 1.0).acos();
    (phi > 1e-4 && phi < 1.2 && axis.z > 1e-6).then_some((axis, phi))
}

/// The circle through three of the rays that the most rays lie within [`TRIM`] RMS tolerances of,
/// over [`RANSAC_TRIES`] triples drawn by a fixed generator (so reruns agree).
fn ransac_circle(rays: &[Vector3<f64>]) -> Option<(Vector3<f64>, f64)> {
    let n = rays.len();
    if n < 3 {
        return None;
    }
    let mean = rays.iter().sum::<Vector3<f64>>();
    // No circle wider than twice the rays' spread about their mean direction: three rays
    // nearly in a line lie on a wide circle whose band (`TRIM` tolerances of a wide `φ`) holds
    // every ray of a small ball (fit 5720's `ball_10` of box_19: `φ` 1.08 rad for the ball's
    // 0.04, and the trimmed rounds never came back).
    let mean_dir = mean.normalize();
    let spread = rays
        .iter()
        .map(|r| r.dot(&mean_dir).clamp(-1.0, 1.0).acos())
        .fold(0.0, f64::max);
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = |m: usize| {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((state >> 33) % m as u64) as usize
    };
    let mut best: Option<((Vector3<f64>, f64), usize)> = None;
    for _ in 0..RANSAC_TRIES {
        let (a, b, c) = (next(n), next(n), next(n));
        if a == b || b == c || a == c {
            continue;
        }
        let normal = (rays[b] - rays[a]).cross(&(rays[c] - rays[a]));
        if normal.norm() < 1e-12 {
            continue;
        }
        let mut axis = normal.normalize();
        if axis.dot(&mean) < 0.0 {
            axis = -axis;
        }
        let phi = rays[a].dot(&axis).clamp(-1.0, 1.0).acos();
        if !(phi > 1e-4 && phi < 1.2 && phi <= 2.0 * spread && axis.z > 1e-6) {
            continue;
        }
        // |acos(r · axis) − φ| ≤ tol, without an acos per ray.
        let tol = TRIM * SILHOUETTE_RMS * phi;
        let (lo, hi) = (
            (phi + tol).min(std::f64::consts::PI).cos(),
            (phi - tol).cos(),
        );
        // Only a count above the best so far replaces it: stop once the rays left cannot
        // lift this one above it (the kept circle is the same).
        let beat = best.map_or(0, |(_, k)| k + 1);
        let mut count = 0usize;
        for (j, r) in rays.iter().enumerate() {
            if count + (n - j) < beat {
                break;
            }
            if (lo..=hi).contains(&r.dot(&axis)) {
                count += 1;
            }
        }
        if best.is_none_or(|(_, k)| count > k) {
            best = Some(((axis, phi), count));
        }
    }
    best.map(|(f, _)| f)
}

/// The share of the cap's blocks whose depth RMS is judged (the best-fitting ones).
pub const CAP_SHARE: f64 = 0.8;

/// The largest RMS of the cap's block residuals, metres, and as a share of the radius (the
/// larger counts; see [`diagnose`]).
pub const CAP_RMS_M: f64 = 0.001;
/// See [`CAP_RMS_M`].
pub const CAP_RMS_OF_RADIUS: f64 = 0.03;

/// The cap's depth residuals are averaged over blocks of this many pixels square before their
/// RMS is taken (see [`diagnose`]).
pub const CAP_BLOCK_PX: u32 = 4;

/// The circle's sectors (equal angles about its axis) `arc_share` counts.
pub const ARC_BINS: usize = 36;
/// The least share of the circle, by angle about its axis, that its rays must cover.
pub const ARC_SHARE: f64 = 0.25;

/// The share of the [`ARC_BINS`] sectors about `axis` that hold at least one of `rays`.
fn arc_share<'a>(rays: impl Iterator<Item = &'a Vector3<f64>>, axis: &Vector3<f64>) -> f64 {
    let e1 = axis
        .cross(&Vector3::x())
        .try_normalize(1e-9)
        .unwrap_or_else(|| {
            axis.cross(&Vector3::y())
                .try_normalize(1e-9)
                .unwrap_or(Vector3::z())
        });
    let e2 = axis.cross(&e1);
    let mut seen = [false; ARC_BINS];
    for r in rays {
        let a = r.dot(&e2).atan2(r.dot(&e1)) + std::f64::consts::PI;
        let k = ((a / std::f64::consts::TAU * ARC_BINS as f64) as usize).min(ARC_BINS - 1);
        seen[k] = true;
    }
    seen.iter().filter(|&&b| b).count() as f64 / ARC_BINS as f64
}

/// The largest share of the silhouette's inner disk (rays within [`DISK_INNER`] of `φ` from
/// the axis) where the depth map shows something behind the sphere's front by more than the
/// jump threshold `max(5 mm, 1 %)`. Inside a ball's silhouette the camera sees the ball or what
/// hides it, never what lies behind it; the arc of something else (a banana's outer side, a
/// bottle's shoulder) fitted as a circle has the support or the floor inside it.
pub const DISK_FARTHER: f64 = 0.05;
/// See [`DISK_FARTHER`].
pub const DISK_INNER: f64 = 0.9;

/// Of the pixels whose rays lie within [`DISK_INNER`] `φ` of `axis`, those outside the object
/// whose depth lies behind the sphere's front by more than the jump threshold, and all of them.
fn behind_disk(
    clean: &CleanMask,
    depth: &DepthMap,
    camera: &Camera,
    centre: &Vector3<f64>,
    r: f64,
    axis: &Vector3<f64>,
    phi: f64,
) -> (usize, usize) {
    // The disk's pixels lie within the bounding box of its projected rim.
    let Some(c) = camera.project(&Point3::from(*centre)) else {
        return (0, 0);
    };
    let e1 = axis
        .cross(&Vector3::x())
        .try_normalize(1e-9)
        .unwrap_or(Vector3::y());
    let e2 = axis.cross(&e1);
    let (mut x0, mut y0, mut x1, mut y1) = (c.x, c.y, c.x, c.y);
    for k in 0..32 {
        let a = f64::from(k) * std::f64::consts::TAU / 32.0;
        let dir = axis * phi.cos() + (e1 * a.cos() + e2 * a.sin()) * phi.sin();
        let Some(q) = camera.project(&Point3::from(dir)) else {
            return (0, 0);
        };
        (x0, y0, x1, y1) = (x0.min(q.x), y0.min(q.y), x1.max(q.x), y1.max(q.y));
    }
    let (w, h) = (i64::from(depth.width()), i64::from(depth.height()));
    let cos_inner = (DISK_INNER * phi).cos();
    let (mut farther, mut disk) = (0usize, 0usize);
    for y in (y0.floor() as i64).max(0)..=(y1.ceil() as i64).min(h - 1) {
        for x in (x0.floor() as i64).max(0)..=(x1.ceil() as i64).min(w - 1) {
            let Some(ray) = camera.ray(Point2::new(x as f64, y as f64)) else {
                continue;
            };
            let ray = ray.into_inner();
            if ray.dot(axis) < cos_inner {
                continue;
            }
            disk += 1;
            if clean.contains(x, y) {
                continue;
            }
            if let (Some(z), Some(t)) = (depth.get(x, y), hit(&ray, centre, r)) {
                let (z, front) = (f64::from(z), t * ray.z);
                farther += usize::from(z > front + (0.01 * front).max(0.005));
            }
        }
    }
    (farther, disk)
}

/// Triples [`ransac_circle`] tries.
const RANSAC_TRIES: usize = 300;

/// Why [`diagnose`] found no sphere: the first test that failed, with its numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NotSphere {
    /// Too few outline points are the object's own (not hidden by something nearer, not at the
    /// image border).
    Outline {
        /// Outline samples kept.
        kept: usize,
        /// Outline samples in all.
        total: usize,
    },
    /// No circle of rays (degenerate), or fewer than half of the outline kept lies on it.
    Circle {
        /// Rays within the trim of the circle.
        on_circle: usize,
        /// Outline samples kept (the object's own).
        kept: usize,
    },
    /// The rays on the circle cover less than [`ARC_SHARE`] of it.
    Arc {
        /// The share of the circle's [`ARC_BINS`] sectors about its axis holding a ray on it.
        share: f64,
    },
    /// The rays lie on their circle, but not closely enough.
    Silhouette {
        /// RMS of the rays about their circle, as a fraction of `φ`.
        rms_rel: f64,
    },
    /// Too little of the cap has depth.
    CapDepth {
        /// Cap pixels with depth.
        with_depth: usize,
        /// Cap pixels.
        count: usize,
    },
    /// The depth map shows what lies behind the sphere inside its silhouette (see
    /// [`DISK_FARTHER`]).
    Disk {
        /// Pixels of the inner disk behind the sphere's front.
        farther: usize,
        /// Pixels of the inner disk.
        disk: usize,
    },
    /// The cap's depth is not the sphere's.
    Cap {
        /// RMS of the depth about the cap, metres.
        rms_m: f64,
        /// The tolerance, metres.
        tol_m: f64,
        /// The radius the fit gave, metres.
        radius_m: f64,
    },
}

/// The sphere that `clean` and `depth` show, if they show one (see the module docs).
pub fn detect(clean: &CleanMask, depth: &DepthMap, camera: &Camera) -> Option<SphereFit> {
    diagnose(clean, depth, camera).ok()
}

/// [`detect`], saying which test failed when it finds no sphere.
pub fn diagnose(
    clean: &CleanMask,
    depth: &DepthMap,
    camera: &Camera,
) -> Result<SphereFit, NotSphere> {
    let poly = &clean.polygon;
    if poly.len() < 8 {
        return Err(NotSphere::Outline {
            kept: 0,
            total: poly.len(),
        });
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
    // The polygon's centroid (vertex mean; only a direction reference for "outward").
    let (mx, my) = (
        poly.iter().map(|p| p[0]).sum::<f64>() / n as f64,
        poly.iter().map(|p| p[1]).sum::<f64>() / n as f64,
    );
    let (mut kept, mut total) = (0usize, 0usize);
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let l = (b[0] - a[0]).hypot(b[1] - a[1]);
        let k = (l / step).ceil().max(1.0) as usize;
        for j in 0..k {
            let t = j as f64 / k as f64;
            let p = Point2::new(a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t);
            total += 1;
            if occluding_edge(clean, depth, [p.x, p.y], [p.x - mx, p.y - my]) {
                continue;
            }
            kept += 1;
            rays.extend(camera.ray(p).map(|r| r.into_inner()));
        }
    }
    // Enough of the outline must be the object's own; how much of the ball's circle it shows is
    // judged on the circle below ([`ARC_SHARE`]).
    if rays.len() < 16 {
        return Err(NotSphere::Outline { kept, total });
    }
    let no_circle = |on_circle: usize| NotSphere::Circle { on_circle, kept };
    // The circle of the rays, trimmed: the outline where a neighbour at nearly the ball's own
    // depth cuts the mask is no depth jump, so the occlusion test keeps it, but it is no part
    // of the ball's circle either. The circle through three rays that most rays lie near
    // ([`ransac_circle`]), then [`TRIM_ROUNDS`] times the least-squares circle of the rays
    // within [`TRIM`] RMS tolerances of the last one; those must be half the outline kept.
    let mut fit = ransac_circle(&rays).ok_or(no_circle(0))?;
    for _ in 0..TRIM_ROUNDS {
        let (axis, phi) = fit;
        let near: Vec<Vector3<f64>> = rays
            .iter()
            .filter(|r| {
                (r.dot(&axis).clamp(-1.0, 1.0).acos() - phi).abs() <= TRIM * SILHOUETTE_RMS * phi
            })
            .copied()
            .collect();
        if near.len() < 16 || 2 * near.len() < kept {
            return Err(no_circle(near.len()));
        }
        fit = circle_of_rays(&near).ok_or(no_circle(near.len()))?;
    }
    let (axis, phi) = fit;
    let near_circle = |r: &&Vector3<f64>| {
        (r.dot(&axis).clamp(-1.0, 1.0).acos() - phi).abs() <= TRIM * SILHOUETTE_RMS * phi
    };
    let on_circle: Vec<f64> = rays
        .iter()
        .filter(near_circle)
        .map(|r| r.dot(&axis).clamp(-1.0, 1.0).acos() - phi)
        .collect();
    if on_circle.len() < 16 || 2 * on_circle.len() < kept {
        return Err(no_circle(on_circle.len()));
    }
    // Half the circle must be seen, by its angle about the axis: a ball mostly hidden, or an
    // arc of something else, is not judged.
    let share = arc_share(rays.iter().filter(near_circle), &axis);
    if share < ARC_SHARE {
        return Err(NotSphere::Arc { share });
    }
    let rms_angle = (on_circle.iter().map(|e| e * e).sum::<f64>() / on_circle.len() as f64).sqrt();
    if rms_angle > SILHOUETTE_RMS * phi {
        return Err(NotSphere::Silhouette {
            rms_rel: rms_angle / phi,
        });
    }
    // The distance to the centre from the visible cap: a pixel whose ray is `α` from the axis
    // meets the sphere's front at `t = c (cos α − √(sin²φ − sin²α))`, so each pixel inside the
    // inner 70 % of the cone with depth `z` gives `c = z / (r_z (cos α − √(sin²φ − sin²α)))`;
    // the median of them is robust to the part of the cap a neighbour hides.
    let sin_phi = phi.sin();
    let mut cap: Vec<(Vector3<f64>, f64, [u32; 2])> = Vec::new();
    let mut count = 0usize;
    let (x0, y0) = (i64::from(clean.x0), i64::from(clean.y0));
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
        if let Some(z) = depth.get(fx, fy) {
            cap.push((ray, f64::from(z), [x, y]));
        }
    }
    let cap_depth = |with_depth: usize| NotSphere::CapDepth { with_depth, count };
    if count < 12 || cap.len() * 10 < count * 6 {
        return Err(cap_depth(cap.len()));
    }
    let mut cs: Vec<f64> = cap
        .iter()
        .map(|(ray, z, _)| {
            let sa = ray.cross(&axis).norm();
            let ca = ray.dot(&axis);
            z / (ray.z * (ca - (sin_phi * sin_phi - sa * sa).max(0.0).sqrt()))
        })
        .filter(|c| c.is_finite() && *c > 0.0)
        .collect();
    let c = upper_median(&mut cs).ok_or(cap_depth(0))?;
    let r = c * sin_phi;
    let centre = axis * c;
    if !(r.is_finite() && r > 0.0) {
        return Err(cap_depth(0));
    }
    // The cap must be the sphere's: RMS of the depths against it, over the [`CAP_SHARE`] of the
    // blocks that fit it best (a neighbour's edge or a specular patch over part of the cap is
    // not the ball's shape; a flat top or a cup's opening misses the cap everywhere). The
    // residuals are averaged over [`CAP_BLOCK_PX`]² blocks first, so that the sensor's noise
    // (3.2 mm per pixel at 0.9 m for a D415) does not hide the shape: a block's mean has
    // `1/CAP_BLOCK_PX` of it, while a flat top's misfit to the cap (about 0.08 R) stays.
    let (bw, bh) = (
        clean.crop.width().div_ceil(CAP_BLOCK_PX) as usize,
        clean.crop.height().div_ceil(CAP_BLOCK_PX) as usize,
    );
    let mut blocks = vec![(0.0f64, 0u32); bw * bh];
    let mut with_depth = 0usize;
    for (ray, z, [x, y]) in &cap {
        if let Some(t) = hit(ray, &centre, r) {
            with_depth += 1;
            let b = &mut blocks[(y / CAP_BLOCK_PX) as usize * bw + (x / CAP_BLOCK_PX) as usize];
            b.0 += z - t * ray.z;
            b.1 += 1;
        }
    }
    if with_depth * 10 < count * 6 {
        return Err(cap_depth(with_depth));
    }
    // Blocks with at least half their pixels on the cap with depth.
    let half_block = CAP_BLOCK_PX * CAP_BLOCK_PX / 2;
    let mut sq: Vec<f64> = blocks
        .iter()
        .filter(|b| b.1 >= half_block.max(1))
        .map(|b| (b.0 / f64::from(b.1)).powi(2))
        .collect();
    if sq.is_empty() {
        return Err(cap_depth(with_depth));
    }
    sq.sort_by(f64::total_cmp);
    let keep = ((CAP_SHARE * sq.len() as f64).ceil() as usize).clamp(1, sq.len());
    let depth_rms_m = (sq[..keep].iter().sum::<f64>() / keep as f64).sqrt();

    let tol_m = (CAP_RMS_OF_RADIUS * r).max(CAP_RMS_M);
    if depth_rms_m > tol_m {
        return Err(NotSphere::Cap {
            rms_m: depth_rms_m,
            tol_m,
            radius_m: r,
        });
    }
    // Where the ball is not seen inside its own silhouette, something nearer hides it: the
    // depth there cannot lie behind its front (see [`DISK_FARTHER`]).
    let (farther, disk) = behind_disk(clean, depth, camera, &centre, r, &axis, phi);
    if farther as f64 > DISK_FARTHER * disk as f64 {
        return Err(NotSphere::Disk { farther, disk });
    }
    Ok(SphereFit {
        centre: Point3::from(centre),
        diameter_m: 2.0 * r,
        axis,
        depth_rms_m,
        arc_share: share,
    })
}
