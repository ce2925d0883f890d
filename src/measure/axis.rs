//! Which way a squat silhouette's solid runs, from its depth surface.
//!
//! The general construction ([`super::skeleton::general`]) takes the silhouette's long principal
//! axis when its two mirror symmetries are alike. A lying can whose visible length is below its
//! diameter (a short can, or one partly covered) has its long side *across* its axis, so both
//! "ends" were its sides. The depth tells the two apart: a solid of revolution's surface is
//! straight along its axis (a cylinder's generators; nearly so on a cone) and curved across it
//! (its sections are circles of its radius), whatever the silhouette's proportions.
//!
//! [`curvature`] measures, along lines parallel to a direction `u` through the central 60 % of
//! the mask's width across `u` (2 px apart), the depth surface's signed curvature: the valid
//! depths along each line lifted to 3D, and at each point the sagitta `s` of the chord between
//! the points `k = n/5` samples either side (`κ = 8 s / c²`, `c` the chord's length; positive
//! where the surface bulges towards the camera), the median over the line's points, then over
//! the lines. A circle of radius `r` gives `1/r` whatever the window; a straight line 0; depth
//! noise scatters `s` both ways, so the median is not biased by it; a kink (a cap meeting the
//! side) bends only the windows over it.
//!
//! [`choose`] keeps the silhouette's choice `a` unless its lines are clearly curved and the
//! other direction's clearly straight: `κ(a) · h(a) ≥` [`CURVED`] (a circular section spanning
//! the visible half-width `h` has `κ h ≈ 1`), and `|κ(b)| ≤` [`STRAIGHT_SHARE`] `· κ(a)`. A
//! sphere is curved both ways and a box's faces are straight both ways, so neither changes.

use super::mask::CleanMask;
use crate::camera::Camera;
use crate::io::DepthMap;
use nalgebra::{Point2, Vector3};

/// `κ(a) · h(a)` at and above which the silhouette's choice counts as measured across a round
/// section: a third of what a circle of the visible half-width gives.
pub const CURVED: f64 = 0.35;

/// The other direction is straight when its curvature is at most this share of the first's.
pub const STRAIGHT_SHARE: f64 = 0.3;

/// Lines with fewer valid depths than this are not judged.
const MIN_POINTS: usize = 10;

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[v.len() / 2])
}

/// The depth surface's signed curvature along lines parallel to the unit image direction `u`
/// through `c` (1/m, positive bulging towards the camera; see the module docs) and the mask's
/// half-extent along `u` from `c`, metres at the depth seen there. `None` with too few lines.
pub fn curvature(
    clean: &CleanMask,
    depth: &DepthMap,
    camera: &Camera,
    c: [f64; 2],
    u: [f64; 2],
) -> Option<(f64, f64)> {
    let n = [-u[1], u[0]];
    let across = |s: f64| clean.ray_exit(c, [n[0] * s, n[1] * s], 0.0);
    let (lo, hi) = (across(-1.0)?, across(1.0)?);
    let lift = |p: [f64; 2]| -> Option<Vector3<f64>> {
        let z = f64::from(depth.get_nearest(p[0], p[1])?);
        let r = camera.ray(Point2::new(p[0], p[1]))?.into_inner();
        Some(r * (z / r.z))
    };
    let (mut kappas, mut halves) = (Vec::new(), Vec::new());
    let mut b = -0.6 * lo;
    while b <= 0.6 * hi {
        let o = [c[0] + n[0] * b, c[1] + n[1] * b];
        b += 2.0;
        if !clean.contains_f(o[0], o[1]) {
            continue;
        }
        let (Some(t0), Some(t1)) = (
            clean.ray_exit(o, [-u[0], -u[1]], 0.0),
            clean.ray_exit(o, u, 0.0),
        ) else {
            continue;
        };
        let mut pts = Vec::new();
        let mut t = -t0 + 3.0;
        while t <= t1 - 3.0 {
            if let Some(p) = lift([o[0] + u[0] * t, o[1] + u[1] * t]) {
                pts.push(p);
            }
            t += 1.0;
        }
        if pts.len() < MIN_POINTS {
            continue;
        }
        let k = (pts.len() / 5).max(2);
        let mut local: Vec<f64> = (k..pts.len() - k)
            .filter_map(|i| {
                let (a, m, e) = (pts[i - k], pts[i], pts[i + k]);
                let v = e - a;
                let c2 = v.norm_squared();
                if c2 <= 1e-12 {
                    return None;
                }
                let w = (m - a) - v * (v.dot(&(m - a)) / c2);
                let toward = -m.normalize();
                let s = w.norm().copysign(w.dot(&toward));
                Some(8.0 * s / c2)
            })
            .collect();
        if let Some(kl) = median(&mut local) {
            kappas.push(kl);
            halves.push(0.5 * (pts[pts.len() - 1] - pts[0]).norm());
        }
    }
    if kappas.len() < 3 {
        return None;
    }
    Some((median(&mut kappas)?, median(&mut halves)?))
}

/// The skeleton direction for the general construction: the silhouette's choice `a`, or the
/// other principal direction `b` when the depth is curved along `a` and straight along `b` (see
/// the module docs).
pub fn choose(
    clean: &CleanMask,
    depth: &DepthMap,
    camera: &Camera,
    c: [f64; 2],
    a: [f64; 2],
    b: [f64; 2],
) -> [f64; 2] {
    let Some((ka, ha)) = curvature(clean, depth, camera, c, a) else {
        return a;
    };
    if ka * ha < CURVED {
        return a;
    }
    match curvature(clean, depth, camera, c, b) {
        Some((kb, _)) if kb.abs() <= STRAIGHT_SHARE * ka => b,
        _ => a,
    }
}
