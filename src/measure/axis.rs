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
//! [`choose`] keeps the silhouette's choice `a` unless its lines are curved
//! (`κ(a) · h(a) ≥` [`CURVED_ALONG`]; a circular section spanning the visible half-width `h`
//! has `κ h ≈ 1`); then it looks for the straightest direction (the other principal direction,
//! every 15°, then 2.5° steps about the best) and takes it when the depth is round in some
//! direction (`κ h ≥` [`CURVED`]), it is at least [`MIN_TURN_DEG`] from `a`, and
//! `|κ| ≤` [`STRAIGHT_SHARE`] `· κ(a)` along it. A sphere is curved every way and a box's
//! faces are straight every way, so neither changes; a lying solid seen obliquely to its
//! silhouette's axes (partly covered) is measured along its own.

use super::mask::CleanMask;
use crate::camera::Camera;
use crate::io::DepthMap;
use nalgebra::{Point2, Vector3};

/// `κ h` at and above which the depth counts as round in some direction (a circular section
/// spanning the visible half-width `h` gives about 1): a third of that.
pub const CURVED: f64 = 0.35;

/// `κ(a) · h(a)` at and above which the silhouette's choice `a` counts as curved, so that the
/// straightest direction is looked for: a lying solid measured along its axis shows 0.03–0.1
/// on the fit scenes (noise, a shoulder), one measured 40° off it 0.28.
pub const CURVED_ALONG: f64 = 0.2;

/// The straightest direction is taken when its curvature is at most this share of `a`'s.
pub const STRAIGHT_SHARE: f64 = 0.3;

/// ... and when it turns from `a` by more than this (closer, `a` is kept).
pub const MIN_TURN_DEG: f64 = 20.0;

/// Lines with fewer valid depths than this are not judged.
const MIN_POINTS: usize = 10;

/// The element at `len / 2` in `total_cmp` order (the upper median), by selection: the value a
/// full sort puts there, bit for bit (`total_cmp` is a total order, so that element is one
/// value), without sorting. `v` is left reordered.
fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mid = v.len() / 2;
    Some(*v.select_nth_unstable_by(mid, f64::total_cmp).1)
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
    // One buffer each for every line's points and local curvatures.
    let (mut pts, mut local): (Vec<Vector3<f64>>, Vec<f64>) = (Vec::new(), Vec::new());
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
        pts.clear();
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
        local.clear();
        local.extend((k..pts.len() - k).filter_map(|i| {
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
        }));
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
/// direction along which the depth is straightest when it is clearly curved along `a` (see the
/// module docs; `b` is the other principal direction, tried first).
pub fn choose(
    clean: &CleanMask,
    depth: &DepthMap,
    camera: &Camera,
    c: [f64; 2],
    a: [f64; 2],
    b: [f64; 2],
) -> [f64; 2] {
    let k = |u: [f64; 2]| curvature(clean, depth, camera, c, u);
    let Some((ka, ha)) = k(a) else {
        return a;
    };
    if ka * ha < CURVED_ALONG {
        return a;
    }
    // The straightest direction: `b`, then every 15°, then ±7.5° about the best in 2.5° steps.
    let dir = |deg: f64| {
        let r = deg.to_radians();
        [r.cos(), r.sin()]
    };
    let mut round = ka * ha;
    let mut best = (a, ka.abs());
    let mut consider = |u: [f64; 2], best: &mut ([f64; 2], f64)| {
        if let Some((ku, hu)) = k(u) {
            round = round.max(ku * hu);
            if ku.abs() < best.1 {
                *best = (u, ku.abs());
            }
        }
    };
    consider(b, &mut best);
    for i in 0..12 {
        consider(dir(15.0 * f64::from(i)), &mut best);
    }
    let base = best.0[1].atan2(best.0[0]).to_degrees();
    for step in [-3.0, -2.0, -1.0, 1.0, 2.0, 3.0] {
        consider(dir(base + 2.5 * step), &mut best);
    }
    let (u, ku) = best;
    let turned = (u[0] * a[0] + u[1] * a[1]).abs() < MIN_TURN_DEG.to_radians().cos();
    if round >= CURVED && turned && ku <= STRAIGHT_SHARE * ka {
        u
    } else {
        a
    }
}
