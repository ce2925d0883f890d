//! Segments and depths (paper, section III-D, Algorithm 1) and the measurements that follow
//! (section III-E).
//!
//! For every `stride`-th skeleton point `s_k` (and the last one, so the profile reaches both ends):
//! the local direction by central difference over `window` points on either side (clamped at the
//! ends), the unit normal `n`; the endpoints `p1 = s − t1 n`, `p2 = s + t2 n` where the normal line
//! first crosses the boundary polygon (sub-pixel; the reference stops at the last whole pixel).
//! Depths: `d0` at `s` (or, when missing there, the median along the segment); walking out from
//! `s` in 1 px steps on each side, values within 10 % of `d0` are collected, a missing value is
//! skipped, a value outside the band (another surface) ends that side; `d1`, `d2` are the medians.
//!
//! A segment is *valid* when both sides have a median and its 3D cross-section can be computed;
//! otherwise it is kept (with `valid: false`) but takes no part in the sums and holds no NaN.
//!
//! 3D, with the section fit (default): see [`super::section`]; the front depth is the median of
//! the in-band depths within `max(1, 0.15 × half-width)` px of the bisector's pixel across the
//! object and ±`min(stride / 2, 5)` px along it (falling back to the mean of `d1`, `d2`). Using a
//! patch rather than one pixel matters for the length: independent depth errors `σ` on the
//! centres lengthen a chain of steps `l` by about `σ² / l` per step. Without it (the paper):
//! `X_i = back_project(p_i, d_i)`, `D = |X1 − X2|`, midpoint = back-projection of the midpoint
//! pixel at `(d1 + d2) / 2`.
//!
//! Sums over consecutive valid segments `k, k+1` with midpoints `m_k` (smoothed along the skeleton
//! over one visible diameter by [`smooth_centres`], so the sums do not grow with a finer stride)
//! and radii `r_k = D_k / 2`: `L = Σ |m_{k+1} − m_k|`, `V = Σ π l_k (r_k² + r_k r_{k+1} + r_{k+1}²) / 3` (frustums; the
//! paper's printed formula has a typo). The centroid is the volume-weighted mean of the frustum
//! centroids, each at `l (r_k² + 2 r_k r_{k+1} + 3 r_{k+1}²) / (4 (r_k² + r_k r_{k+1} + r_{k+1}²))`
//! from `m_k` along the segment between the midpoints.

use nalgebra::{Point2, Point3, Vector3};

use super::mask::CleanMask;
use super::{MeasureOptions, Segment, section};
use crate::camera::{Camera, PixelRays, with_pixel_rays};
use crate::io::DepthMap;
use crate::math::median::median;

/// Relative half-width of the depth band around the centre depth (Algorithm 1).
pub const DEPTH_BAND: f64 = 0.1;

/// Indices of the sampled skeleton points: `0, stride, 2·stride, …` and the last.
pub fn sample_indices(n: usize, stride: usize) -> Vec<usize> {
    if n == 0 {
        return Vec::new();
    }
    let mut idx: Vec<usize> = (0..n).step_by(stride.max(1)).collect();
    if *idx.last().unwrap_or(&0) != n - 1 {
        idx.push(n - 1);
    }
    idx
}

/// Unit direction of the skeleton at `i`, by central difference over `window` points.
pub fn direction(skel: &[[f64; 2]], i: usize, window: usize) -> Option<[f64; 2]> {
    let n = skel.len();
    let lo = i.saturating_sub(window);
    let hi = (i + window).min(n - 1);
    let (dx, dy) = (skel[hi][0] - skel[lo][0], skel[hi][1] - skel[lo][1]);
    let l = dx.hypot(dy);
    (l > 1e-9).then(|| [dx / l, dy / l])
}

/// Cumulative arc length along the skeleton, px.
fn arc_lengths(skel: &[[f64; 2]]) -> Vec<f64> {
    let mut acc = 0.0;
    let mut out = Vec::with_capacity(skel.len());
    for (i, p) in skel.iter().enumerate() {
        if i > 0 {
            acc += (p[0] - skel[i - 1][0]).hypot(p[1] - skel[i - 1][1]);
        }
        out.push(acc);
    }
    out
}

/// The part of the skeleton that segments are cast from: indices whose arc distance from both
/// ends is at least `end_zone_px` (shrunk to a quarter of the skeleton when it is short).
pub fn sampled_range(skel: &[[f64; 2]], end_zone_px: f64) -> (usize, usize) {
    let arc = arc_lengths(skel);
    let total = arc.last().copied().unwrap_or(0.0);
    let zone = end_zone_px.min(total / 4.0).max(0.0);
    let first = arc.iter().position(|&a| a >= zone).unwrap_or(0);
    let last = arc
        .iter()
        .rposition(|&a| total - a >= zone)
        .unwrap_or(skel.len().saturating_sub(1));
    if first <= last {
        (first, last)
    } else {
        (0, skel.len().saturating_sub(1))
    }
}

/// Casts every segment (see the module docs), bottom to top, from the skeleton points more than
/// `end_zone_px` from either end (see [`summarise`] for how the ends are measured).
pub fn segments(
    clean: &CleanMask,
    skel: &[[f64; 2]],
    depth: &DepthMap,
    camera: &Camera,
    opts: &MeasureOptions,
    end_zone_px: f64,
) -> Vec<Segment> {
    if skel.is_empty() {
        return Vec::new();
    }
    let (first, last) = sampled_range(skel, end_zone_px);
    sample_indices(last - first + 1, opts.stride)
        .into_iter()
        .enumerate()
        .map(|(index, i)| one_segment(index, clean, skel, first + i, depth, camera, opts))
        .collect()
}

/// The unit viewing rays through the two tips of the skeleton: where its ends, continued along
/// their local slope, cross the boundary polygon. Bottom tip first.
pub fn tip_rays(
    clean: &CleanMask,
    skel: &[[f64; 2]],
    window: usize,
    camera: &Camera,
) -> [Option<Vector3<f64>>; 2] {
    let n = skel.len();
    if n < 2 {
        return [None, None];
    }
    let k = window.max(1).min(n - 1);
    let tip = |end: [f64; 2], inner: [f64; 2]| -> Option<Vector3<f64>> {
        let (dx, dy) = (end[0] - inner[0], end[1] - inner[1]);
        let l = dx.hypot(dy);
        if l < 1e-9 {
            return None;
        }
        let d = [dx / l, dy / l];
        let t = clean.ray_exit(end, d, 0.0).unwrap_or(0.0);
        camera
            .ray(Point2::new(end[0] + d[0] * t, end[1] + d[1] * t))
            .map(|r| r.into_inner())
    };
    [tip(skel[0], skel[k]), tip(skel[n - 1], skel[n - 1 - k])]
}

/// Whether a boundary point lies within [`super::ends::BORDER_PX`] of the image edge (the test
/// the ends take for a tip cut off by the border).
pub(crate) fn at_image_edge(p: [f64; 2], depth: &DepthMap) -> bool {
    let (w, h) = (f64::from(depth.width()), f64::from(depth.height()));
    let b = super::ends::BORDER_PX;
    p[0] < b - 0.5 || p[1] < b - 0.5 || p[0] > w - 0.5 - b || p[1] > h - 0.5 - b
}

/// Leaves out every segment with an endpoint on the image edge ([`at_image_edge`]): that end is
/// where the frame cuts the object off, not its silhouette, so the width there is not seen (an
/// object running out of the image along its side shows a sliver narrower than itself). Returns
/// how many were left out.
pub(crate) fn leave_out_edge_segments(segments: &mut [Segment], depth: &DepthMap) -> usize {
    let mut n = 0;
    for s in segments.iter_mut() {
        if at_image_edge(s.p1, depth) || at_image_edge(s.p2, depth) {
            *s = invalid(s.index, s.skeleton_px, s.p1, s.p2, None);
            n += 1;
        }
    }
    n
}

fn invalid(
    index: usize,
    s: [f64; 2],
    p1: [f64; 2],
    p2: [f64; 2],
    depth_m: Option<[f64; 2]>,
) -> Segment {
    Segment {
        index,
        skeleton_px: s,
        p1,
        p2,
        depth_m,
        valid: false,
        diameter_m: None,
        midpoint_m: None,
        ends_m: None,
    }
}

fn one_segment(
    index: usize,
    clean: &CleanMask,
    skel: &[[f64; 2]],
    i: usize,
    depth: &DepthMap,
    camera: &Camera,
    opts: &MeasureOptions,
) -> Segment {
    let s = skel[i];
    let Some(u) = direction(skel, i, opts.window) else {
        return invalid(index, s, s, s, None);
    };
    let n = [-u[1], u[0]];
    // Sub-pixel endpoints: the first crossing of the normal line with the boundary polygon.
    let march_len = |d: [f64; 2]| -> f64 {
        match clean.ray_exit(s, d, 0.0) {
            Some(t) => t,
            None => {
                // Outside the polygon (should not happen): the last whole pixel inside.
                let mut t = 0.0;
                while clean.contains_f(s[0] + d[0] * (t + 1.0), s[1] + d[1] * (t + 1.0)) {
                    t += 1.0;
                }
                t
            }
        }
    };
    let neg = [-n[0], -n[1]];
    let (t1, t2) = (march_len(neg), march_len(n));
    let p1 = [s[0] - n[0] * t1, s[1] - n[1] * t1];
    let p2 = [s[0] + n[0] * t2, s[1] + n[1] * t2];

    // Centre depth, or the median along the segment when it is missing there.
    let at = |t: f64| {
        depth
            .get_nearest(s[0] + n[0] * t, s[1] + n[1] * t)
            .map(f64::from)
    };
    let d0 = match at(0.0) {
        Some(d) => d,
        None => {
            // The object's own pixels only: the last step can land on the pixel beyond the
            // boundary, and where the object has no depth (a stereo shadow) that pixel's
            // background made a section at the background's depth.
            let mut all: Vec<f64> = Vec::new();
            let mut t = -t1.floor();
            while t <= t2 {
                let (x, y) = (s[0] + n[0] * t, s[1] + n[1] * t);
                if clean.contains_f(x, y) {
                    all.extend(at(t));
                }
                t += 1.0;
            }
            match median(&mut all) {
                Some(d) => d,
                None => return invalid(index, s, p1, p2, None),
            }
        }
    };
    let side = |sign: f64, t_max: f64| -> Vec<f64> {
        let mut v = Vec::with_capacity((t_max.max(0.0) as usize).min(4096));
        let mut t = 1.0;
        while t <= t_max {
            match at(sign * t) {
                Some(d) if (d - d0).abs() < DEPTH_BAND * d0 => v.push(d),
                Some(_) => break,
                None => {}
            }
            t += 1.0;
        }
        v
    };
    let (mut v1, mut v2) = (side(-1.0, t1), side(1.0, t2));
    let (Some(d1), Some(d2)) = (median(&mut v1), median(&mut v2)) else {
        return invalid(index, s, p1, p2, None);
    };
    let depth_m = Some([d1, d2]);
    if opts.section_correction {
        let half = 0.5 * (t1 + t2);
        let z_f = section::bisector(camera, p1, p2)
            .and_then(|b| camera.project(&Point3::from(b)))
            .and_then(|bp| {
                // The bisector pixel's offset along the segment from s.
                let tb = (bp.x - s[0]) * n[0] + (bp.y - s[1]) * n[1];
                let r = (0.15 * half).max(1.0);
                // Along the skeleton too: ±half the stride (at most 5 px), where the surface's
                // depth changes only with the object's taper.
                let along = ((opts.stride / 2).min(5)) as i32;
                let per_line = ((2.0 * r) as usize + 2).min(4096);
                let mut v: Vec<f64> = Vec::with_capacity((2 * along as usize + 1) * per_line);
                for k in -along..=along {
                    let o = [s[0] + u[0] * f64::from(k), s[1] + u[1] * f64::from(k)];
                    let mut t = (tb - r).ceil();
                    while t <= tb + r {
                        let d = depth
                            .get_nearest(o[0] + n[0] * t, o[1] + n[1] * t)
                            .map(f64::from);
                        if let Some(d) = d.filter(|d| (d - d0).abs() < DEPTH_BAND * d0) {
                            v.push(d);
                        }
                        t += 1.0;
                    }
                }
                median(&mut v)
            })
            .unwrap_or(0.5 * (d1 + d2));
        match section::fit(camera, p1, p2, z_f) {
            Some(sec) => Segment {
                index,
                skeleton_px: s,
                p1,
                p2,
                depth_m,
                valid: true,
                diameter_m: Some(2.0 * sec.radius_m),
                midpoint_m: Some(sec.centre.coords.into()),
                ends_m: Some([sec.ends[0].coords.into(), sec.ends[1].coords.into()]),
            },
            None => invalid(index, s, p1, p2, depth_m),
        }
    } else {
        let x1 = camera.back_project(Point2::new(p1[0], p1[1]), d1);
        let x2 = camera.back_project(Point2::new(p2[0], p2[1]), d2);
        let mid = camera.back_project(
            Point2::new(0.5 * (p1[0] + p2[0]), 0.5 * (p1[1] + p2[1])),
            0.5 * (d1 + d2),
        );
        match (x1, x2, mid) {
            (Some(x1), Some(x2), Some(mid)) => Segment {
                index,
                skeleton_px: s,
                p1,
                p2,
                depth_m,
                valid: true,
                diameter_m: Some((x1 - x2).norm()),
                midpoint_m: Some(mid.coords.into()),
                ends_m: Some([x1.coords.into(), x2.coords.into()]),
            },
            _ => invalid(index, s, p1, p2, depth_m),
        }
    }
}

/// How many rounds [`refit_along_axis`] alternates between the axis and the sections.
pub const AXIS_ROUNDS: usize = 3;

/// The local 3D axis direction at every valid segment: the slope of a weighted linear fit
/// (triangular weights over `± half_px` of skeleton arc) of the segment centres against the
/// skeleton arc. `None` for invalid segments and where fewer than three centres are in reach.
fn local_axes(segs: &[Segment], half_px: f64) -> Vec<Option<Vector3<f64>>> {
    let mut arc = Vec::with_capacity(segs.len());
    let mut acc = 0.0;
    for (k, s) in segs.iter().enumerate() {
        if k > 0 {
            let q = segs[k - 1].skeleton_px;
            acc += (s.skeleton_px[0] - q[0]).hypot(s.skeleton_px[1] - q[1]);
        }
        arc.push(acc);
    }
    let pts: Vec<(f64, Vector3<f64>)> = segs
        .iter()
        .zip(&arc)
        .filter_map(|(s, &a)| {
            s.valid
                .then_some(())
                .and(s.midpoint())
                .map(|m| (a, m.coords))
        })
        .collect();
    segs.iter()
        .zip(&arc)
        .map(|(s, &a)| {
            if !s.valid {
                return None;
            }
            let (mut sw, mut sx, mut sxx, mut n) = (0.0, 0.0, 0.0, 0usize);
            let (mut sy, mut sxy) = (Vector3::zeros(), Vector3::zeros());
            for &(b, q) in &pts {
                let x = b - a;
                let w = 1.0 - x.abs() / half_px;
                if w <= 0.0 {
                    continue;
                }
                n += 1;
                sw += w;
                sx += w * x;
                sxx += w * x * x;
                sy += q * w;
                sxy += q * (w * x);
            }
            let det = sw * sxx - sx * sx;
            if n < 3 || det <= 1e-9 * sw * sw {
                return None;
            }
            let slope: Vector3<f64> = (sxy * sw - sy * sx) / det;
            (slope.norm() > 1e-12).then(|| slope.normalize())
        })
        .collect()
}

/// A fitted segment's two silhouette rays and the depth of its section's front (the circle's
/// nearest point along the camera's axis: `(|m| − d/2) m_z / |m|`), when it has a midpoint and
/// a diameter and the front lies in front of the camera.
fn rays_and_front(s: &Segment, camera: &Camera) -> Option<(Vector3<f64>, Vector3<f64>, f64)> {
    let m = s.midpoint()?.coords;
    let d = s.diameter_m?;
    let r1 = camera.ray(Point2::new(s.p1[0], s.p1[1]))?.into_inner();
    let r2 = camera.ray(Point2::new(s.p2[0], s.p2[1]))?.into_inner();
    let n = m.norm();
    let z_f = (n - 0.5 * d) * m.z / n;
    (z_f > 0.0).then_some((r1, r2, z_f))
}

/// Re-solves every valid segment's cross-section with the object's 3D axis direction
/// ([`section::fit_rays_axis`]) instead of assuming the axis perpendicular to the viewing plane:
/// the axis is taken from the centres (their local slope along the skeleton over ± two visible
/// diameters), the sections are fitted to it, and that is repeated [`AXIS_ROUNDS`] times. The
/// front depth of each segment is the one its circle fit used (`z_f = (|C| − r) b_z`). A segment
/// whose section cannot be fitted to the axis keeps its circle fit.
///
/// Why: with the axis turned out of the image plane by `θ`, the viewing plane cuts the body in an
/// ellipse, and the circle fit's centre moves off the axis along the bisector by an amount that
/// grows with the body's width and `θ`, so the centres near a narrowing end drift and the length
/// reads short (a capped bottle at 35°: 4–6 %).
///
/// Then, when the object is straight ([`straighten`]), the sections are fitted once more to the
/// straight axis's direction and put on it. Returns that straight axis's direction, `None` when
/// the object is not straight.
pub fn refit_along_axis(segs: &mut [Segment], camera: &Camera) -> Option<Vector3<f64>> {
    // Rays and front depths, from the circle fits.
    type RaysAndFront = Option<(Vector3<f64>, Vector3<f64>, f64)>;
    let base: Vec<RaysAndFront> = segs
        .iter()
        .map(|s| rays_and_front(s, camera).filter(|_| s.valid))
        .collect();
    let mut widths: Vec<f64> = segs
        .iter()
        .filter(|s| s.valid)
        .map(|s| (s.p2[0] - s.p1[0]).hypot(s.p2[1] - s.p1[1]))
        .collect();
    let half_px = 2.0 * median(&mut widths).unwrap_or(0.0).max(2.0);
    for round in 0..=AXIS_ROUNDS {
        let axes = if round < AXIS_ROUNDS {
            local_axes(segs, half_px)
        } else {
            // A straight object: once more with the straight axis's direction at every
            // segment (the local slopes near a shoulder lean towards it), and straightened
            // again.
            match straighten(segs, camera) {
                Some(u) => vec![Some(u); segs.len()],
                None => return None,
            }
        };
        let fits: Vec<Option<section::Section>> = base
            .iter()
            .zip(&axes)
            .map(|(b, u)| {
                let ((r1, r2, z_f), u) = (b.as_ref()?, u.as_ref()?);
                section::fit_rays_axis(r1, r2, *z_f, u)
            })
            .collect();
        for (s, f) in segs.iter_mut().zip(fits) {
            if let Some(sec) = f {
                s.diameter_m = Some(2.0 * sec.radius_m);
                s.midpoint_m = Some(sec.centre.coords.into());
                s.ends_m = Some([sec.ends[0].coords.into(), sec.ends[1].coords.into()]);
            }
        }
    }
    straighten(segs, camera)
}

/// A centre within this of the straight axis (or 4 % of the median diameter, when larger) is on
/// it, for [`straighten`], metres.
pub const STRAIGHT_TOLERANCE_M: f64 = 0.002;
/// The share of the valid centres that must lie on one line for [`straighten`] to call the
/// object straight.
pub const STRAIGHT_SHARE: f64 = 0.7;

/// The 3D line (a point and a unit direction) through points, by least squares (PCA).
fn line_fit(pts: &[Vector3<f64>]) -> Option<(Vector3<f64>, Vector3<f64>)> {
    if pts.len() < 2 {
        return None;
    }
    let mean = pts.iter().sum::<Vector3<f64>>() / pts.len() as f64;
    let cov = pts
        .iter()
        .map(|p| (p - mean) * (p - mean).transpose())
        .sum::<nalgebra::Matrix3<f64>>();
    let eig = cov.symmetric_eigen();
    let u: Vector3<f64> = eig.eigenvectors.column(eig.eigenvalues.imax()).into_owned();
    Some((mean, u))
}

/// Puts every valid segment of a straight object on one 3D axis: when at least
/// [`STRAIGHT_SHARE`] of the centres lie within [`STRAIGHT_TOLERANCE_M`] (or 4 % of the median
/// diameter) of one line (a trimmed least-squares fit, three rounds), each segment's centre
/// becomes the point where that line crosses its viewing plane (through the camera and its two
/// silhouette points) and its radius the mean distance from its two silhouette rays to the line
/// (a ray tangent to a solid of revolution passes its axis at the local radius).
///
/// Why: the section fit's centre rests on the front depth at the bisector's pixel and assumes
/// the body is locally a cylinder along the axis. On a shoulder or a cap (a taper) and next to
/// an end face that faces the camera neither holds, and the centres there move millimetres to
/// centimetres off the axis (a shampoo bottle's shoulder: 13 mm), which bends the ends of the
/// length and widens the end segments. The silhouette rays do not depend on the depth at all;
/// given the axis, they give the radius directly. Returns the axis's direction, or `None` when
/// the object is not straight (nothing is changed then).
pub fn straighten(segs: &mut [Segment], camera: &Camera) -> Option<Vector3<f64>> {
    let valid: Vec<usize> = (0..segs.len())
        .filter(|&k| segs[k].valid && segs[k].midpoint().is_some())
        .collect();
    if valid.len() < 5 {
        return None;
    }
    let centres: Vec<Vector3<f64>> = valid
        .iter()
        .filter_map(|&k| segs[k].midpoint().map(|m| m.coords))
        .collect();
    let mut ds: Vec<f64> = valid.iter().filter_map(|&k| segs[k].diameter_m).collect();
    let tol = (0.04 * median(&mut ds).unwrap_or(0.0)).max(STRAIGHT_TOLERANCE_M);
    let off = |p: &Vector3<f64>, (a, u): (Vector3<f64>, Vector3<f64>)| {
        let v = p - a;
        (v - u * v.dot(&u)).norm()
    };
    // Started from the middle half of the centres (the ends are where the fit fails), then the
    // points within three tolerances of that line, then within one, three times.
    let n = centres.len();
    let mut line = line_fit(&centres[n / 4..n - n / 4])?;
    let mut inliers: Vec<Vector3<f64>> = Vec::new();
    for t in [3.0 * tol, tol, tol, tol] {
        inliers = centres
            .iter()
            .filter(|p| off(p, line) <= t)
            .copied()
            .collect();
        if let Some(l) = line_fit(&inliers) {
            line = l;
        }
    }
    inliers.retain(|p| off(p, line) <= tol);
    if (inliers.len() as f64) < STRAIGHT_SHARE * centres.len() as f64 {
        return None;
    }
    let (a, u) = line;
    type OnAxis = Option<(Point3<f64>, f64, [Point3<f64>; 2])>;
    let fits: Vec<OnAxis> = valid
        .iter()
        .map(|&k| {
            let s = &segs[k];
            let r1 = camera.ray(Point2::new(s.p1[0], s.p1[1]))?.into_inner();
            let r2 = camera.ray(Point2::new(s.p2[0], s.p2[1]))?.into_inner();
            let n = r1.cross(&r2);
            let nu = n.dot(&u);
            if nu.abs() < 1e-9 * n.norm() {
                return None;
            }
            let c = a - u * (n.dot(&a) / nu);
            let perp = |v: &Vector3<f64>| v - u * v.dot(&u);
            let (mut radius, mut axial) = (0.0, 0.0);
            let mut ends = [Point3::origin(); 2];
            for (i, rho) in [r1, r2].iter().enumerate() {
                let w = rho.cross(&u);
                let wn = w.norm();
                if wn < 1e-9 {
                    return None;
                }
                radius += 0.5 * (c.dot(&w) / wn).abs();
                let rp = perp(rho);
                let t = rp.dot(&perp(&c)) / rp.norm_squared().max(1e-18);
                ends[i] = Point3::from(rho * t);
                axial += 0.5 * (rho * t - c).dot(&u);
            }
            // The centre at the mean axial position of the two tangent points (where the rays
            // pass the axis closest): on a cylinder close to where the viewing plane crosses
            // the axis.
            let mut c = c + u * axial;
            let mut d = 2.0 * radius;
            // Off the line, the section fit failed: a taper (a shoulder seen from its narrow
            // side, whose silhouette rays graze the shoulder behind the point they pass the
            // axis closest, so their radius lands too far towards the cap) or an end face (a
            // wide fit). The narrower of the two, at the fit's own place on the axis.
            if let (Some(m), Some(d_fit)) = (s.midpoint(), s.diameter_m) {
                let v = m.coords - a;
                if (v - u * v.dot(&u)).norm() > tol {
                    c = a + u * v.dot(&u);
                    d = d.min(d_fit);
                }
            }
            (c.z > 0.0 && d > 0.0).then_some((Point3::from(c), d, ends))
        })
        .collect();
    for (&k, f) in valid.iter().zip(fits) {
        if let Some((c, d, e)) = f {
            let s = &mut segs[k];
            s.diameter_m = Some(d);
            s.midpoint_m = Some(c.coords.into());
            s.ends_m = Some([e[0].coords.into(), e[1].coords.into()]);
        }
    }
    Some(u)
}

/// About how many normals [`depth_axis`] takes (on a grid over the object's pixels).
pub const NORMAL_SAMPLES: f64 = 3000.0;
/// Pixels either side of a pixel whose depths give its surface normal, for [`depth_axis`].
pub const NORMAL_SPAN_PX: i64 = 6;
/// A normal within this of perpendicular to the axis (its cosine with the axis) lies on the
/// body, for [`depth_axis`]: an end face's or a shoulder's lie farther off.
pub const NORMAL_BODY_COS: f64 = 0.35;

/// The largest smallest-over-middle eigenvalue ratio for which [`depth_axis`] takes the axis
/// as fixed by the normals. On the fit seeds 5000-5900 every marker pen and toothpaste tube
/// whose depth axis lay 8-17° off had 0.21-0.25 (thin: 15-25 px wide, the normals' noise
/// fills the third direction); the wider solids whose axis it gave within 4° had 0.06-0.20.
pub const DEPTH_AXIS_MAX_RATIO: f64 = 0.2;

/// The least share of the body's normals in the middle third of their turn about the axis
/// ([`DepthAxis::middle`]) for [`depth_axis`] to take it: a solid of revolution's front, not
/// a box's faces.
pub const DEPTH_AXIS_MIN_MIDDLE: f64 = 0.25;

/// With a starting axis, [`depth_axis`] starts from the normals less than this along it.
pub const START_BODY_COS: f64 = 0.5;

/// The direction of a solid of revolution's axis from its depth alone: the surface normals of
/// a cylinder are perpendicular to its axis, so the axis is the direction least along them (the
/// eigenvector of `Σ n nᵀ` with the smallest eigenvalue). The normals are taken on a grid over the
/// object's pixels from the depths [`NORMAL_SPAN_PX`] either side (all four in the mask, on the
/// same surface: within 3 % of the centre's depth), those within 60° of perpendicular to
/// `start` when it is given ([`START_BODY_COS`]); the normals more than [`NORMAL_BODY_COS`]
/// along the axis (an end face, a shoulder, a cap) are dropped and the axis found again, three
/// times. `None` with fewer than 50 normals, fewer than half of them on the body, or an axis
/// the normals do not fix (the smallest eigenvalue over a quarter of the middle one: a flat
/// face, a sphere).
///
/// Why: the sections' centres give the axis only when both silhouette points of each section
/// are the body's; an occluder cutting the mask slantwise (a wedge) moves them off it, and
/// every section is then cut obliquely and reads wide (`1 / cos β`).
pub fn depth_axis(
    clean: &CleanMask,
    depth: &DepthMap,
    camera: &Camera,
    start: Option<&Vector3<f64>>,
) -> Option<Vector3<f64>> {
    depth_axis_fit(clean, depth, camera, start)
        .filter(|a| {
            a.normals >= 50
                && a.share >= 0.5
                && a.ratio <= DEPTH_AXIS_MAX_RATIO
                && a.middle >= DEPTH_AXIS_MIN_MIDDLE
        })
        .map(|a| a.u)
}

/// [`depth_axis`] before its thresholds.
pub fn depth_axis_fit(
    clean: &CleanMask,
    depth: &DepthMap,
    camera: &Camera,
    start: Option<&Vector3<f64>>,
) -> Option<DepthAxis> {
    with_pixel_rays(camera, (depth.width(), depth.height()), |rays| {
        depth_axis_with(clean, depth, rays, start)
    })
}

/// [`depth_axis_fit`] with the camera's rays from `rays` (each whole pixel's inverse, as
/// [`Camera::back_project`] computes it, bit for bit).
fn depth_axis_with(
    clean: &CleanMask,
    depth: &DepthMap,
    rays: &mut PixelRays,
    start: Option<&Vector3<f64>>,
) -> Option<DepthAxis> {
    let k = NORMAL_SPAN_PX;
    let step = ((f64::from(clean.area_px) / NORMAL_SAMPLES).sqrt().ceil() as i64).max(1);
    let mut pt = |x: i64, y: i64| -> Option<Vector3<f64>> {
        if !clean.contains(x, y) {
            return None;
        }
        let d = f64::from(depth.get(x, y)?);
        if !(d.is_finite() && d > 0.0) {
            return None;
        }
        let (a, b) = rays.at_pixel(x, y)?;
        Some(Vector3::new(a * d, b * d, d))
    };
    let (x0, y0) = (i64::from(clean.x0), i64::from(clean.y0));
    let (w, h) = (
        i64::from(clean.crop.width()),
        i64::from(clean.crop.height()),
    );
    let mut normals: Vec<Vector3<f64>> = Vec::new();
    for cy in (0..h).step_by(step as usize) {
        for cx in (0..w).step_by(step as usize) {
            let (x, y) = (x0 + cx, y0 + cy);
            let Some(c) = pt(x, y) else { continue };
            let q = [pt(x + k, y), pt(x - k, y), pt(x, y + k), pt(x, y - k)];
            let [Some(xp), Some(xm), Some(yp), Some(ym)] = q else {
                continue;
            };
            if [xp, xm, yp, ym]
                .iter()
                .any(|p| (p.z - c.z).abs() > 0.03 * c.z)
            {
                continue;
            }
            if let Some(n) = (xp - xm).cross(&(yp - ym)).try_normalize(1e-12) {
                normals.push(n);
            }
        }
    }
    if normals.len() < 10 {
        return None;
    }
    // From `start`, the normals within 60° of perpendicular to it: an end face's normals, all
    // along the axis, would otherwise be the direction least along the rest.
    let mut kept: Vec<&Vector3<f64>> = normals
        .iter()
        .filter(|n| start.is_none_or(|u| n.dot(u).abs() < START_BODY_COS))
        .collect();
    if kept.len() < 10 {
        return None;
    }
    let mut u = Vector3::zeros();
    let mut ratio = 1.0;
    for _ in 0..4 {
        let m = kept
            .iter()
            .map(|n| *n * n.transpose())
            .sum::<nalgebra::Matrix3<f64>>();
        let eig = m.symmetric_eigen();
        let mut order = [0usize, 1, 2];
        order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
        ratio = eig.eigenvalues[order[0]] / eig.eigenvalues[order[1]].max(1e-12);
        u = eig.eigenvectors.column(order[0]).into_owned();
        kept = normals
            .iter()
            .filter(|n| n.dot(&u).abs() < NORMAL_BODY_COS)
            .collect();
        if kept.len() < 10 {
            return None;
        }
    }
    // A solid of revolution's front shows its normals all round from one silhouette to the
    // other, most of them towards the camera; a box's faces show a cluster each, with nothing
    // between them. So the middle third of the range the body's normals turn through about the
    // axis (2nd to 98th percentile) must hold a quarter of them (on a cylinder half of them).
    let e1 = {
        let v = if u.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        u.cross(&v).normalize()
    };
    let e2 = u.cross(&e1);
    let mean = kept.iter().copied().sum::<Vector3<f64>>();
    let m0 = mean.dot(&e2).atan2(mean.dot(&e1));
    let mut turn: Vec<f64> = kept
        .iter()
        .map(|n| {
            let a = n.dot(&e2).atan2(n.dot(&e1)) - m0;
            (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
        })
        .collect();
    turn.sort_by(f64::total_cmp);
    let at = |q: f64| turn[((turn.len() - 1) as f64 * q).round() as usize];
    let (lo, hi) = (at(0.02), at(0.98));
    let third = (hi - lo) / 3.0;
    let middle = turn
        .iter()
        .filter(|&&a| a >= lo + third && a <= hi - third)
        .count() as f64
        / turn.len() as f64;
    Some(DepthAxis {
        u,
        ratio,
        share: kept.len() as f64 / normals.len() as f64,
        normals: normals.len(),
        middle,
    })
}

/// What [`depth_axis_fit`] finds: the axis, the smallest eigenvalue over the middle one, the
/// share of the normals on the body, and how many normals there were.
#[derive(Debug, Clone, Copy)]
pub struct DepthAxis {
    /// The axis direction (unit, camera frame; either sign).
    pub u: Vector3<f64>,
    /// Smallest over middle eigenvalue of `Σ n nᵀ` over the body's normals.
    pub ratio: f64,
    /// The share of the normals within [`NORMAL_BODY_COS`] of perpendicular to `u`.
    pub share: f64,
    /// Normals taken.
    pub normals: usize,
    /// The share of the body's normals in the middle third of the range they turn through
    /// about `u` (a cylinder's front: about a half; a box's two faces: none).
    pub middle: f64,
}

/// The direction of the least-squares line through the valid segments' centres.
pub fn centres_axis(segs: &[Segment]) -> Option<Vector3<f64>> {
    let centres: Vec<Vector3<f64>> = segs
        .iter()
        .filter(|s| s.valid)
        .filter_map(|s| s.midpoint().map(|m| m.coords))
        .collect();
    line_fit(&centres).map(|(_, u)| u)
}

/// A section refitted to the depth's axis replaces its diameter only when narrower by more than
/// this share: the depth's axis is itself 1-4° off on a plain solid, which moves a section's
/// diameter by up to about 1 %.
pub const DEPTH_AXIS_NARROWER: f64 = 0.015;

/// The depth's axis ([`depth_axis`]) turned more than this from the centres' about the line of
/// sight (sideways in the image): the sections are refitted to the depth's
/// ([`refit_to_depth_axis`]), degrees.
pub const DEPTH_AXIS_DISAGREE_DEG: f64 = 8.0;

/// When the depth's axis `u_depth` is turned more than [`DEPTH_AXIS_DISAGREE_DEG`] about the line
/// of sight from the sections' axis `u_c` (the straight axis [`refit_along_axis`] put them on,
/// or their centres' least-squares line, [`centres_axis`]), re-solves every valid segment's
/// section ([`section::fit_rays_axis`]) with `u_depth`, from the rays and the front depth of its
/// circle fit as cast (`cast`, the segments before [`refit_along_axis`]), and takes that
/// diameter where it is narrower than the one it had by more than [`DEPTH_AXIS_NARROWER`] (a
/// section cut obliquely reads wide, never narrow). The centres stay, and so the length and
/// the ends' places. Nothing is done on a solid narrower than four [`NORMAL_SPAN_PX`] in the
/// image (a marker pen: 15–25 px; its normals, all four depths on it, cover too narrow an arc
/// of its width). Returns whether it refitted.
///
/// Why: the centres give the axis only when both silhouette points of each section are the
/// body's. An occluder cutting the mask slantwise moves the centres off the axis in a line of
/// their own, [`straighten`] then takes that line, and every section, cut obliquely to the body,
/// reads wide by `1 / cos β` (fit 5400's `spray_can_4` of box_19: the centres' axis 18° off,
/// the sections next to its cap +4 %). A cylinder's normals do not depend on the mask. Only the
/// turn about the line of sight counts: a mask cut slantwise turns the centres' line in the
/// image, while the depth's own error on a taper lies out of the image plane (the normals seen
/// are the front half's, and on a cone they lean along the axis: on the fit seeds 5000-5900 the
/// cups' depth axes lay 8-16° out of the image plane from the centres', under 6° sideways).
pub fn refit_to_depth_axis(
    segs: &mut [Segment],
    cast: &[Segment],
    camera: &Camera,
    u_c: &Vector3<f64>,
    u_depth: &Vector3<f64>,
) -> bool {
    // A solid narrower than four normal spans gives normals only over the middle of its
    // width (all four depths must be on it), too narrow an arc to fix its axis.
    if super::median_width_px(segs) < 4.0 * NORMAL_SPAN_PX as f64 {
        return false;
    }
    // The line of sight to the object, and the depth's axis's part across the centres' axis
    // in the image (about the line of sight).
    let Some(view) = segs
        .iter()
        .filter(|s| s.valid)
        .filter_map(|s| s.midpoint().map(|m| m.coords))
        .sum::<Vector3<f64>>()
        .try_normalize(1e-12)
    else {
        return false;
    };
    let Some(across) = view.cross(u_c).try_normalize(1e-9) else {
        return false;
    };
    let sideways = u_depth.dot(&across).abs().min(1.0).asin().to_degrees();
    if sideways <= DEPTH_AXIS_DISAGREE_DEG {
        return false;
    }
    for (s, c) in segs.iter_mut().zip(cast) {
        if !(s.valid && c.valid) {
            continue;
        }
        let fit = rays_and_front(c, camera)
            .and_then(|(r1, r2, z_f)| section::fit_rays_axis(&r1, &r2, z_f, u_depth));
        if let (Some(sec), Some(d)) = (fit, s.diameter_m)
            && 2.0 * sec.radius_m < d * (1.0 - DEPTH_AXIS_NARROWER)
        {
            s.diameter_m = Some(2.0 * sec.radius_m);
        }
    }
    true
}

/// Segments next to each end, at most this many, that [`end_faces`] may leave out.
pub const END_FACE_CANDIDATES: usize = 4;
/// Valid segments just inside those that give the axis [`end_faces`] checks against.
pub const END_FACE_REFERENCE: usize = 4;

/// Finds the segments next to a flat end that faces the camera and leaves them out (`valid`
/// false, no diameter): returns their indices at the start and at the end of the profile.
///
/// Near such an end the bisector pixel of a segment sees the end face, not the body's front, so
/// the circle fit's front depth is wrong, and since `r = c sin φ` with `c ∝ z_f` and `sin φ` small
/// (0.06 for a 70 mm bottle at 0.6 m), a few millimetres of radius error move the fitted centre
/// by centimetres along the bisector, off the object's axis. So each of the
/// [`END_FACE_CANDIDATES`] valid segments nearest an end is checked against the axis through the
/// centres of the next [`END_FACE_REFERENCE`] valid ones (their least-squares line): a centre
/// farther from it than `max(6 mm, 0.1 D)` (`D` their median diameter) that also reads wider
/// than `D` is an end-face segment. The width condition keeps tapers: a narrowing end (a
/// shampoo bottle's shoulder, a cup seen obliquely) also moves the fitted centres off the axis
/// (the circle fit assumes a locally cylindrical body), but reads narrower, never wider. On a 0.6 m bin depth noise moves a centre by about the depth error (1–2 mm);
/// bending (a banana, `R` 150 mm) by under 3 mm over the candidates' span.
pub fn end_faces(segs: &mut [Segment]) -> [Vec<usize>; 2] {
    let valid: Vec<usize> = (0..segs.len()).filter(|&k| segs[k].valid).collect();
    let need = END_FACE_CANDIDATES + END_FACE_REFERENCE;
    if valid.len() < need + 1 {
        return [Vec::new(), Vec::new()];
    }
    let mut out = [Vec::new(), Vec::new()];
    for (side, order) in [
        (0, valid.clone()),
        (1, valid.iter().rev().copied().collect()),
    ] {
        let reference = &order[END_FACE_CANDIDATES..need];
        let pts: Vec<Vector3<f64>> = reference
            .iter()
            .filter_map(|&k| segs[k].midpoint().map(|m| m.coords))
            .collect();
        let mut ds: Vec<f64> = reference
            .iter()
            .filter_map(|&k| segs[k].diameter_m)
            .collect();
        let (Some(d_ref), true) = (median(&mut ds), pts.len() >= 3) else {
            continue;
        };
        let mean = pts.iter().sum::<Vector3<f64>>() / pts.len() as f64;
        let cov = pts
            .iter()
            .map(|p| (p - mean) * (p - mean).transpose())
            .sum::<nalgebra::Matrix3<f64>>();
        let eig = cov.symmetric_eigen();
        let imax = eig.eigenvalues.imax();
        let u: Vector3<f64> = eig.eigenvectors.column(imax).into_owned();
        let limit = (0.1 * d_ref).max(0.006);
        for &k in &order[..END_FACE_CANDIDATES] {
            let Some(m) = segs[k].midpoint() else {
                continue;
            };
            let v = m.coords - mean;
            let off = (v - u * v.dot(&u)).norm();
            if off > limit && segs[k].diameter_m.is_some_and(|d| d > d_ref) {
                let s = &mut segs[k];
                s.valid = false;
                s.diameter_m = None;
                s.midpoint_m = None;
                s.ends_m = None;
                out[side].push(s.index);
            }
        }
        out[side].sort_unstable();
    }
    out
}

/// What the valid segments add up to.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Diameters of the valid segments, bottom to top, metres.
    pub diameters_m: Vec<f64>,
    /// Length along the valid midpoints, metres.
    pub length_m: f64,
    /// Frustum-stack volume, m³.
    pub volume_m3: f64,
    /// Centre of the volume, metres (the mean midpoint when the volume is zero).
    pub centroid_m: [f64; 3],
    /// Where the axis ends at the start and at the end of the profile (the ends of the length),
    /// metres.
    pub end_points_m: [[f64; 3]; 2],
}

/// How far the 3D axis continues past an end centre `m` (direction `u`, unit, outward) to the
/// object's end, given the tip ray `ρ` (the unit viewing ray through the silhouette's tip) and the
/// end radius `r`. The tip ray grazes the end's rim, a circle of radius `r` in the end plane, so
/// the end is where the ray first comes within `r` of the axis:
/// `|t ρ⊥ − m⊥|² = r²` (`⊥`: the part perpendicular to `u`), the root of smaller axial offset
/// (whichever it is along the ray), or the ray's closest approach when it never does; the
/// answer is that point's axial offset from `m`, clamped to `[0, max_m]`.
pub fn end_extension(
    m: &Point3<f64>,
    u: &Vector3<f64>,
    rho: &Vector3<f64>,
    r: f64,
    max_m: f64,
) -> f64 {
    let perp = |v: &Vector3<f64>| v - u * v.dot(u);
    let (rp, mp) = (perp(rho), perp(&m.coords));
    let a = rp.norm_squared();
    if a < 1e-12 {
        return 0.0;
    }
    let b = rp.dot(&mp);
    let c = mp.norm_squared() - r * r;
    let disc = b * b - a * c;
    // The ray meets the infinite cylinder of radius r at two axial offsets; the end is at the
    // nearer one along the axis. With the end plane there, the ray only grazes the rim; with
    // it at the farther one, the ray would cross the body between the two, so it would not be
    // the silhouette's tip. (Which root that is along the ray depends on whether the end faces
    // the camera: `s` falls with `t` when `ρ · u < 0`.)
    let axial = |t: f64| (rho * t - m.coords).dot(u);
    let s = if disc >= 0.0 {
        let q = disc.sqrt();
        axial((b - q) / a).min(axial((b + q) / a))
    } else {
        axial(b / a)
    };
    if s.is_finite() {
        s.clamp(0.0, max_m)
    } else {
        0.0
    }
}

/// The 3D centres of the valid segments smoothed along the skeleton: each is replaced by the
/// value at its own position of a local linear fit (least squares, triangular weights
/// `1 − |s_j − s_i| / h`) of the centres against the skeleton arc `s` (px, cumulative distance
/// between the segments' skeleton points), with the half-width `h` = the median visible
/// diameter `|p2 − p1|` of the valid segments (px), at least 2 px.
///
/// Why: the centres carry independent errors of spread `σ` (depth noise), and a chain of steps
/// `l` through them is longer than the axis by about `σ² / (2 l)` per step, so the raw sum grows
/// without bound as the stride shrinks (+50 % at stride 1 on the noisy 30 mm cylinder). The fit
/// averages the `≈ 2h / l` centres of one diameter, which leaves a straight axis (and its ends:
/// the fit is linear, not a mean) exact, and shortens a bent one of radius `R` by only about
/// `h² / (12 R²)` (0.5 % for a banana, `h` 35 mm, `R` 150 mm).
pub fn smooth_centres(segs: &[Segment]) -> Vec<(f64, f64, Point3<f64>)> {
    // Arc position of every segment (valid or not) along the skeleton.
    let mut arc = Vec::with_capacity(segs.len());
    let mut acc = 0.0;
    for (k, s) in segs.iter().enumerate() {
        if k > 0 {
            let q = segs[k - 1].skeleton_px;
            acc += (s.skeleton_px[0] - q[0]).hypot(s.skeleton_px[1] - q[1]);
        }
        arc.push(acc);
    }
    let valid: Vec<(f64, f64, Point3<f64>, f64)> = segs
        .iter()
        .zip(&arc)
        .filter(|(s, _)| s.valid)
        .filter_map(|(s, &a)| {
            let w = (s.p2[0] - s.p1[0]).hypot(s.p2[1] - s.p1[1]);
            Some((a, s.diameter_m?, s.midpoint()?, w))
        })
        .collect();
    let mut widths: Vec<f64> = valid.iter().map(|v| v.3).collect();
    let h = median(&mut widths).unwrap_or(0.0).max(2.0);
    valid
        .iter()
        .map(|&(a, d, m, _)| {
            // Weighted least squares of each coordinate on (s − a): the intercept is the fit at a.
            let (mut sw, mut sx, mut sxx) = (0.0, 0.0, 0.0);
            let (mut sy, mut sxy) = (Vector3::zeros(), Vector3::zeros());
            for &(b, _, q, _) in &valid {
                let x = b - a;
                let w = 1.0 - x.abs() / h;
                if w <= 0.0 {
                    continue;
                }
                sw += w;
                sx += w * x;
                sxx += w * x * x;
                sy += q.coords * w;
                sxy += q.coords * (w * x);
            }
            let det = sw * sxx - sx * sx;
            let fit = if sw > 0.0 && det > 1e-9 * sw * sw {
                (sy * sxx - sxy * sx) / det
            } else {
                m.coords
            };
            (a, d, Point3::from(fit))
        })
        .collect()
}

/// Length, volume and centroid of the valid segments; `None` when no segment is valid.
///
/// The sums run over the centres smoothed by [`smooth_centres`], so they do not depend on the
/// stride. With `tips` (the rays of [`tip_rays`]), the stack is continued at each end along the
/// 3D axis (through the end centre and the smoothed centre about one visible diameter inside it)
/// to [`end_extension`], as a cylinder of the end segment's radius: the segments start
/// `end_zone_px` inside the ends, where a section across the end cap is not a cross-section of
/// the body.
///
/// With `end_radius` (the silhouette and the camera), an end narrower than its last segment (a
/// bottle's cap, a chamfered base, a pen's cone) is found: the tip ray grazes the end's own
/// rim, not the body's, so the end is the widest rim through the tip ray whose image fits the
/// silhouette ([`rim_end`]; never wider than the segment), and the extension's volume is a
/// frustum from the segment's radius to the rim's.
pub fn summarise(segs: &[Segment], tips: [Option<Vector3<f64>>; 2]) -> Option<Summary> {
    summarise_with(segs, tips, None)
}

/// How far the image of an end's rim may cross the silhouette and still count as inside it, px:
/// the boundary polygon's own error on a curved outline (its edges are chords within about half
/// a pixel of the contour).
pub const RIM_TOLERANCE_PX: f64 = 0.5;
/// Points on a rim circle tested against the silhouette.
const RIM_POINTS: usize = 32;
/// The narrowest rim [`rim_end`] takes, as a share of the body's radius: when only narrower
/// circles fit, the 3D axis does not run through the silhouette's tip (a tapered cup's axis off
/// by a few millimetres), no circle about it is tangent there, and the end stays where the body's
/// radius puts it.
pub const RIM_MIN_SHARE: f64 = 0.25;
/// Coarse steps along the tip ray before the bisection, in [`rim_end`].
const RIM_STEPS: usize = 16;

/// The end of a solid of revolution at its tip: the largest circle about the axis (`m`, outward
/// unit `u`), no wider than `rb`, that passes through the tip ray `ρ` and whose image lies inside
/// the silhouette (no boundary point more than [`RIM_TOLERANCE_PX`] inside it). Returns its axial offset from `m` (clamped to
/// `[0, max_m]`) and its radius; `None` when the ray never comes within `rb` of the axis (the end
/// is then where it comes closest, [`end_extension`]).
///
/// Why: the tip ray grazes the end's own rim, and a rim is often narrower than the body (a
/// chamfered base, a pen's conical end, a bottle's cap). Taking the body's radius there places
/// the end `(rb − r_e) tan θ` too far in for an axis `θ` out of the image plane (a 16 mm marker
/// pen with a 4 mm cone at 35°: 2.8 mm, 2 %). Every circle through the tip ray is a rim that
/// could make that tip; one wider than the real rim, being farther in, would show outside the
/// silhouette beside the tip (for `k tan θ < 1`, a chamfer of slope `k`). So the end is the
/// first circle that fits, going out along the tip ray from the body's radius. The silhouette
/// alone cannot tell more: a steep chamfer (`k tan θ > 1`) hides behind the body's rim, which
/// then makes the tip, and that is where the end is put.
pub fn rim_end(
    clean: &CleanMask,
    camera: &Camera,
    m: &Point3<f64>,
    u: &Vector3<f64>,
    rho: &Vector3<f64>,
    rb: f64,
    max_m: f64,
) -> Option<(f64, f64)> {
    rim_end_seen(clean, camera, None, m, u, rho, rb, max_m)
}

/// Whether the silhouette at boundary point `p` (outward unit normal `n`, px) is something
/// nearer the camera hiding the object there: the median depth of the first
/// [`super::ends::SAMPLES`] valid pixels 2–[`super::ends::OUTSIDE_PX`] px outside is nearer than
/// the object's nearest over its first ones from 2 px inside (looking up to
/// [`super::ends::INSIDE_PX`] px in, past a stereo shadow) by more than `max(5 mm, 1 %)`, as the
/// end test judges a jump ([`super::ends::Crossing::nearer`]).
fn hidden_outline(clean: &CleanMask, depth: &DepthMap, p: [f64; 2], n: [f64; 2]) -> bool {
    use super::ends::{INSIDE_PX, OUTSIDE_PX, SAMPLES};
    let at = |k: f64| (p[0] + n[0] * k, p[1] + n[1] * k);
    let mut z_in = f64::INFINITY;
    let mut found = 0usize;
    for k in 2..=INSIDE_PX {
        let (x, y) = at(-f64::from(k));
        if !clean.contains_f(x, y) {
            break;
        }
        if let Some(z) = depth.get_nearest(x, y) {
            z_in = z_in.min(f64::from(z));
            found += 1;
            if found == SAMPLES {
                break;
            }
        }
    }
    if found == 0 {
        return false;
    }
    let mut out = [0.0f64; SAMPLES];
    let mut no = 0usize;
    for k in 2..=OUTSIDE_PX {
        let (x, y) = at(f64::from(k));
        if clean.contains_f(x, y) {
            continue;
        }
        if let Some(z) = depth.get_nearest(x, y) {
            out[no] = f64::from(z);
            no += 1;
            if no == SAMPLES {
                break;
            }
        }
    }
    let out = &mut out[..no];
    out.sort_unstable_by(f64::total_cmp);
    let z_out = match no {
        0 => return false,
        _ if no % 2 == 1 => out[no / 2],
        _ => 0.5 * (out[no / 2 - 1] + out[no / 2]),
    };
    z_out < z_in - (0.01 * z_in).max(0.005)
}

/// [`rim_end`], with the depth map: the stretches of outline near the tip where something nearer
/// the camera hides the object (`hidden_outline`: the tote's rim across an end, a neighbour over
/// part of it) do not bound the rim, since the rim's image may run on under what hides it.
///
/// On the fit scenes (seeds 5100 and 5300) the tote's rim cut the corner of two wine bottles'
/// away-facing ends (99 % visible): only circles narrower than half the true rim kept that edge
/// outside, and the fit put the ends 7.4 and 8.8 mm out.
#[allow(clippy::too_many_arguments)]
pub fn rim_end_seen(
    clean: &CleanMask,
    camera: &Camera,
    depth: Option<&DepthMap>,
    m: &Point3<f64>,
    u: &Vector3<f64>,
    rho: &Vector3<f64>,
    rb: f64,
    max_m: f64,
) -> Option<(f64, f64)> {
    rim_end_given(clean, None, camera, depth, m, u, rho, rb, max_m)
}

/// How far from the boundary polygon near the tip a pixel outside the mask as given is taken
/// into [`rim_end_given`]'s test, px: the polygon's chords lay up to 1.1 px inside the mask's
/// outline on the fit scenes (Ramer–Douglas–Peucker at 0.001 of the perimeter), and a
/// pixel farther out than that lies beyond nearer outside pixels that any circle's image reaches
/// first.
pub const RIM_GIVEN_REACH_PX: f64 = 2.5;

/// How far a pixel centre outside the mask as given may lie inside a rim's image in
/// [`rim_end_given`], px. Such a centre lies outside the true silhouette, so a true rim takes in
/// none; but every circle tried passes through the tip ray, which the boundary polygon places
/// (within about a third of a pixel of the outline), so each takes in the nearest outside
/// centre at the tip by up to that much. On the fit seeds 5000–5700 (259 fully visible lying
/// solids) 0.25 and 0.35 px kept 258 lengths within 2 %, 0.15 px 256, 0.5 px (the polygon's
/// tolerance) 256 and 0 px 251; the away ends' median error −0.1 mm with the polygon, −0.3 mm
/// at 0.3 px, −0.3 at 0.5 px, −0.5 at 1 px.
pub const RIM_GIVEN_TOLERANCE_PX: f64 = 0.3;

/// [`rim_end_seen`], with the mask as given (`given`, full image): a circle's image is tested
/// against the centres of the pixels outside that mask next to its outline (within
/// [`RIM_GIVEN_REACH_PX`] of the boundary polygon near the tip), not against the polygon. Each
/// such pixel is hidden (something nearer the camera) where the polygon's nearest sample is.
///
/// Why: the polygon's edges are chords of the outline, and where the outline curves (an end's
/// rim seen obliquely) they cut inside it. On the fit scenes (seeds 5200–5600) the true rims of
/// away-facing ends that read 3–6 mm long crossed the polygon by 0.3–1.1 px, so the fit refused
/// them and took a circle 40–60 % narrower farther out along the tip ray; no pixel outside the
/// mask as given lay inside those rims by more than 0.02 px, and the circles wider than the true
/// rim took one in by 0.6 px or more. The polygon is still the test without `given`.
#[allow(clippy::too_many_arguments)]
pub fn rim_end_given(
    clean: &CleanMask,
    given: Option<&crate::io::Mask>,
    camera: &Camera,
    depth: Option<&DepthMap>,
    m: &Point3<f64>,
    u: &Vector3<f64>,
    rho: &Vector3<f64>,
    rb: f64,
    max_m: f64,
) -> Option<(f64, f64)> {
    let perp = |v: &Vector3<f64>| v - u * v.dot(u);
    let (rp, mp) = (perp(rho), perp(&m.coords));
    let a = rp.norm_squared();
    if a < 1e-12 {
        return None;
    }
    let b = rp.dot(&mp);
    let disc = b * b - a * (mp.norm_squared() - rb * rb);
    if disc < 0.0 {
        return None;
    }
    let q = disc.sqrt();
    let axial = |t: f64| (rho * t - m.coords).dot(u);
    let (t1, t2) = ((b - q) / a, (b + q) / a);
    // From the body's radius (the root nearer along the axis) to the ray's closest approach.
    let t_lo = if axial(t1) <= axial(t2) { t1 } else { t2 };
    let t_hi = b / a;
    let tip = camera.project(&Point3::from(*rho * t_lo))?;
    // The silhouette's boundary near the tip, sampled every half pixel.
    let reach = 1.5 * clean.inscribed_diameter_px + 2.0;
    let near = |p: &[f64; 2]| (p[0] - tip.x).hypot(p[1] - tip.y) <= reach;
    let poly = &clean.polygon;
    let np = poly.len();
    // Each sample with its edge's outward normal (the polygon has a positive shoelace area).
    let mut boundary: Vec<([f64; 2], [f64; 2])> = Vec::new();
    for i in 0..np {
        let (p, r) = (poly[i], poly[(i + 1) % np]);
        if !near(&p) && !near(&r) {
            continue;
        }
        let len = (r[0] - p[0]).hypot(r[1] - p[1]);
        let normal = [
            (r[1] - p[1]) / len.max(1e-12),
            -(r[0] - p[0]) / len.max(1e-12),
        ];
        let n = (len / 0.5).ceil().max(1.0) as usize;
        for k in 0..n {
            let f = k as f64 / n as f64;
            boundary.push(([p[0] + (r[0] - p[0]) * f, p[1] + (r[1] - p[1]) * f], normal));
        }
    }
    // With the mask as given: the centres of its outside pixels next to its outline, near the
    // polygon's samples, each with its nearest sample (whose hidden state it takes).
    let outside: Option<Vec<([f64; 2], usize)>> = given
        .map(|g| super::mask::outside_near(g, boundary.iter().map(|b| b.0), RIM_GIVEN_REACH_PX));
    // Whether something nearer hides the outline at each sample ([`hidden_outline`]), judged
    // only for a sample that some circle's image would otherwise take in (0: not yet judged,
    // 1: hidden, 2: seen), so that an outline nothing hides costs one judgement per circle.
    let judged: Vec<std::cell::Cell<u8>> = vec![std::cell::Cell::new(0); boundary.len()];
    let hidden = |i: usize| -> bool {
        let Some(d) = depth else { return false };
        if judged[i].get() == 0 {
            let (at, normal) = boundary[i];
            judged[i].set(if hidden_outline(clean, d, at, normal) {
                1
            } else {
                2
            });
        }
        judged[i].get() == 1
    };
    let unit: [(f64, f64); RIM_POINTS] = std::array::from_fn(|k| {
        let ang = k as f64 * std::f64::consts::TAU / RIM_POINTS as f64;
        (ang.cos(), ang.sin())
    });
    // The circle through the tip ray's point at `t`: its axial offset, radius, and whether its
    // image keeps every boundary sample outside (or less than the tolerance inside).
    let circle = |t: f64| -> (f64, f64, bool) {
        let p = rho * t;
        let s = (p - m.coords).dot(u);
        let c = m.coords + u * s;
        let r = (p - c).norm();
        if r < 1e-9 {
            return (s, r, true);
        }
        let e1 = (p - c) / r;
        let e2 = u.cross(&e1);
        let mut img = [[0.0f64; 2]; RIM_POINTS];
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for (q, &(cs, sn)) in img.iter_mut().zip(&unit) {
            let x = c + (e1 * cs + e2 * sn) * r;
            let Some(pp) = camera.project(&Point3::from(x)) else {
                return (s, r, false);
            };
            *q = [pp.x, pp.y];
            lo = [lo[0].min(pp.x), lo[1].min(pp.y)];
            hi = [hi[0].max(pp.x), hi[1].max(pp.y)];
        }
        let mut area = 0.0;
        for k in 0..RIM_POINTS {
            let (p0, p1) = (img[k], img[(k + 1) % RIM_POINTS]);
            area += p0[0] * p1[1] - p1[0] * p0[1];
        }
        let sign = area.signum();
        // Each edge as a unit inward normal line: `n · x + off` is the depth inside it, px.
        let lines: [[f64; 3]; RIM_POINTS] = std::array::from_fn(|k| {
            let (p0, p1) = (img[k], img[(k + 1) % RIM_POINTS]);
            let (ex, ey) = (p1[0] - p0[0], p1[1] - p0[1]);
            let l = ex.hypot(ey).max(1e-12) * sign;
            let (nx, ny) = (-ey / l, ex / l);
            [nx, ny, -(nx * p0[0] + ny * p0[1])]
        });
        // A boundary sample deeper than the tolerance inside the rim's image (so inside its
        // bounding box shrunk by the tolerance, tested first).
        let inside_by = |x: &[f64; 2], tol: f64| {
            x[0] > lo[0] + tol
                && x[0] < hi[0] - tol
                && x[1] > lo[1] + tol
                && x[1] < hi[1] - tol
                && lines.iter().all(|l| l[0] * x[0] + l[1] * x[1] + l[2] > tol)
        };
        let inside = |x: &[f64; 2]| inside_by(x, RIM_TOLERANCE_PX);
        let fits = match &outside {
            Some(out) => !out
                .iter()
                .any(|&(q, i)| inside_by(&q, RIM_GIVEN_TOLERANCE_PX) && !hidden(i)),
            None => !boundary
                .iter()
                .enumerate()
                .any(|(i, q)| inside(&q.0) && !hidden(i)),
        };
        (s, r, fits)
    };
    let at = |l: f64| t_lo + (t_hi - t_lo) * l;
    // `fits`: the circle at `hi`, the last one found to fit (each circle is computed once).
    let (first, mut fits) = (0..=RIM_STEPS).find_map(|k| {
        let c = circle(at(k as f64 / RIM_STEPS as f64));
        c.2.then_some((k, c))
    })?;
    if fits.1 < RIM_MIN_SHARE * rb {
        return None;
    }
    let (mut lo, mut hi) = (
        (first.max(1) - 1) as f64 / RIM_STEPS as f64,
        first as f64 / RIM_STEPS as f64,
    );
    if first > 0 {
        for _ in 0..10 {
            let mid = 0.5 * (lo + hi);
            let c = circle(at(mid));
            if c.2 {
                hi = mid;
                fits = c;
            } else {
                lo = mid;
            }
        }
    }
    let (s, r, _) = fits;
    Some((s.clamp(0.0, max_m), r.min(rb)))
}

/// [`end_extension`] for a cone: the end radius `rb + k s` at axial offset `s` (`k` the radius's
/// change per length outward). The tip ray grazes the end's rim where its distance from the axis
/// equals the radius there, `|v⊥|² = (rb + k s)²` with `v = tρ − m`, `s = v · u` (a quadratic in
/// `t`); the end is the root of smaller axial offset with a positive radius, clamped to
/// `[0, max_m]`; `None` when the ray never reaches the cone.
pub fn cone_extension(
    m: &Point3<f64>,
    u: &Vector3<f64>,
    rho: &Vector3<f64>,
    rb: f64,
    k: f64,
    max_m: f64,
) -> Option<f64> {
    let (a1, c1) = (rho.dot(u), m.coords.dot(u));
    let rm = rho.dot(&m.coords);
    let qa = rho.norm_squared() - a1 * a1 - k * k * a1 * a1;
    let qb = -2.0 * rm + 2.0 * a1 * c1 - 2.0 * rb * k * a1 + 2.0 * k * k * a1 * c1;
    let qc = m.coords.norm_squared() - c1 * c1 - rb * rb + 2.0 * rb * k * c1 - k * k * c1 * c1;
    let roots: Vec<f64> = if qa.abs() < 1e-12 {
        if qb.abs() < 1e-12 {
            return None;
        }
        vec![-qc / qb]
    } else {
        let disc = qb * qb - 4.0 * qa * qc;
        if disc < 0.0 {
            return None;
        }
        let q = disc.sqrt();
        vec![(-qb - q) / (2.0 * qa), (-qb + q) / (2.0 * qa)]
    };
    roots
        .into_iter()
        .filter(|&t| t > 0.0)
        .map(|t| a1 * t - c1)
        .filter(|&s| rb + k * s > 0.0 && s.is_finite())
        .min_by(f64::total_cmp)
        .map(|s| s.clamp(0.0, max_m))
}

/// Least diameter change per unit length of a [`is_cone`] body (a half-angle of 2.9°).
pub const CONE_SLOPE: f64 = 0.1;
/// Largest RMS departure of the diameters from their line, as a share of their median, for
/// [`is_cone`].
pub const CONE_RMS: f64 = 0.02;

/// Whether the measured body is a cone (a cup, a frustum): its diameters (`valid`: diameter and
/// smoothed centre of each valid segment, bottom to top) lie on one line against the position
/// along the axis, within [`CONE_RMS`] of their median, with a slope of at least
/// [`CONE_SLOPE`], over at least 5 segments. Returns that slope (diameter per length, from the
/// first segment towards the last).
///
/// [`rim_end`] assumes a body that is a cylinder up to the last segment, its axis through the
/// tip, and an end rim no wider than that segment (a cap, a chamfer, a pen's point, all beyond
/// the last segment). A cone breaks each: the section fit, which takes each section for a
/// cylinder's, puts the centres a few millimetres off the axis, and the wide end's rim is wider
/// than its last segment, so the widest circle that fits the silhouette is a narrower one
/// farther out (the fit scenes' cups read +0.2 to +3.3 % long with it, −1.1 to 0 % without).
/// A bottle's shoulder or cap narrows only over its last segments, off the line of its body.
/// So a cone's ends are continued along its taper instead ([`cone_extension`]).
pub fn is_cone(valid: &[(f64, Point3<f64>)]) -> Option<f64> {
    let n = valid.len();
    if n < 5 {
        return None;
    }
    let axis = valid[n - 1].1 - valid[0].1;
    let len = axis.norm();
    if len < 1e-9 {
        return None;
    }
    let u = axis / len;
    let xs: Vec<f64> = valid.iter().map(|v| (v.1 - valid[0].1).dot(&u)).collect();
    let nf = n as f64;
    let (mx, my) = (
        xs.iter().sum::<f64>() / nf,
        valid.iter().map(|v| v.0).sum::<f64>() / nf,
    );
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for (x, v) in xs.iter().zip(valid) {
        sxx += (x - mx) * (x - mx);
        sxy += (x - mx) * (v.0 - my);
    }
    if sxx <= 0.0 {
        return None;
    }
    let b = sxy / sxx;
    let rms = (xs
        .iter()
        .zip(valid)
        .map(|(x, v)| (v.0 - my - b * (x - mx)).powi(2))
        .sum::<f64>()
        / nf)
        .sqrt();
    let mut ds: Vec<f64> = valid.iter().map(|v| v.0).collect();
    let med = median(&mut ds).unwrap_or(0.0);
    (b.abs() >= CONE_SLOPE && rms <= CONE_RMS * med).then_some(b)
}

/// [`summarise`] with each end's rim fitted to the silhouette ([`rim_end`]; `clean`, `camera`),
/// unless the body is a cone ([`is_cone`]).
pub fn summarise_with(
    segs: &[Segment],
    tips: [Option<Vector3<f64>>; 2],
    end_radius: Option<(&CleanMask, &Camera)>,
) -> Option<Summary> {
    summarise_seen(segs, tips, end_radius, None)
}

/// Least cosine between a flat end's outward normal and the direction to the camera for
/// [`face_reach`] to place the end (0.2: the face seen at most 78° from face-on). More oblique,
/// the face is a thin sliver whose top points are mostly the rim's and the side's.
pub const FACE_VIEW_COS: f64 = 0.2;
/// Least number of pixels the end face is expected to cover for [`face_reach`].
pub const FACE_MIN_PX: f64 = 100.0;
/// How far from [`face_reach`] an end may stay where its rim put it, m. On the fit scenes (seeds
/// 5800 and 5900, 40 scenes each) the face's estimate of the 39 fully visible solids' ends that
/// face the camera at `cos ≥ 0.2` lay within −0.4 to +0.7 mm of the truth for all but four
/// (−0.9 to −2.2 mm: two shampoo caps narrower than the segment next to them, a pen's cone, a
/// toothpaste tube's crimp), the rims' between −4.7 and +6.1 mm.
pub const FACE_SLACK_M: f64 = 0.001;
/// Largest number of pixels [`face_reach`] lifts to 3D (an even subsample beyond it).
const FACE_SAMPLES: usize = 600;

/// Where the end face that the camera sees lies along the axis: the axial offset from the end
/// centre `m` (outward unit `u`) of the object's seen surface at its far end. `None` unless the
/// end faces the camera (`−u · m̂ ≥ FACE_VIEW_COS`) and its face, a disc of radius `r`, is
/// expected to cover at least [`FACE_MIN_PX`] pixels.
///
/// The pixels at least 2 px inside the silhouette (stereo depth is mixed at it) within reach of
/// `tip_px` (the end's image) are lifted to 3D; the face's pixels are the farthest out along `u`, so of
/// the `K` farthest (`K` half the pixels the face is expected to cover, `π r² cos φ` over the
/// pixel's footprint squared: robust to half the face lost to the inset or to dropouts), the
/// median is the face's level, biased outward by about 0.7 of the depth noise's axial share.
///
/// Why: the rim fit ([`rim_end`]) asks whether a circle's image stays inside the silhouette
/// within half a pixel, and on generated scenes the true rim's image crosses the silhouette by
/// 0.3–0.75 px: the true rim was refused and a narrower circle farther out taken (a can's base
/// facing the camera at 37° read 6 mm long). A face that faces the camera is seen, and its depth
/// says where it is.
pub fn face_reach(
    clean: &CleanMask,
    depth: &DepthMap,
    camera: &Camera,
    tip_px: [f64; 2],
    m: &Point3<f64>,
    u: &Vector3<f64>,
    r: f64,
) -> Option<f64> {
    let dist = m.coords.norm();
    if dist <= 0.0 || r <= 0.0 {
        return None;
    }
    let cos_phi = -u.dot(&m.coords) / dist;
    if cos_phi < FACE_VIEW_COS {
        return None;
    }
    let pixel_m = m.z / camera.fx.min(camera.fy);
    if pixel_m <= 0.0 {
        return None;
    }
    let expected = std::f64::consts::PI * r * r * cos_phi / (pixel_m * pixel_m);
    if expected < FACE_MIN_PX {
        return None;
    }
    // The face lies within one end diameter (plus a margin) of the tip in the image.
    let reach = 2.0 * r / pixel_m + 4.0;
    let (w, h) = clean.crop.dimensions();
    let (x0, y0) = (f64::from(clean.x0), f64::from(clean.y0));
    let lo = |c: f64, o: f64| ((c - reach - o).floor().max(2.0)) as u32;
    let hi =
        |c: f64, o: f64, n: u32| ((c + reach - o).ceil().max(0.0) as u32).min(n.saturating_sub(2));
    let (xa, xb) = (lo(tip_px[0], x0), hi(tip_px[0], x0, w));
    let (ya, yb) = (lo(tip_px[1], y0), hi(tip_px[1], y0, h));
    if xb <= xa || yb <= ya {
        return None;
    }
    let area = f64::from(xb - xa) * f64::from(yb - ya);
    let step = ((area / FACE_SAMPLES as f64).sqrt().ceil() as usize).max(1);
    let inside = |x: u32, y: u32| clean.crop.get_pixel(x, y).0[0] != 0;
    let mut ax: Vec<f64> = Vec::new();
    let mut taken = 0usize;
    for y in (ya..yb).step_by(step) {
        for x in (xa..xb).step_by(step) {
            let near = (f64::from(x) + x0 - tip_px[0]).hypot(f64::from(y) + y0 - tip_px[1]);
            if near > reach || !inside(x, y) {
                continue;
            }
            // At least 2 px inside: the pixels 2 px away along the axes and 1 px diagonally.
            let inset = [
                (2, 0),
                (-2, 0),
                (0, 2),
                (0, -2),
                (1, 1),
                (1, -1),
                (-1, 1),
                (-1, -1),
            ]
            .iter()
            .all(|&(dx, dy)| inside((x as i32 + dx) as u32, (y as i32 + dy) as u32));
            if !inset {
                continue;
            }
            taken += 1;
            let (fx, fy) = (i64::from(x + clean.x0), i64::from(y + clean.y0));
            let Some(z) = depth.get(fx, fy) else { continue };
            if let Some(p) = camera.back_project(Point2::new(fx as f64, fy as f64), f64::from(z)) {
                ax.push((p - m).dot(u));
            }
        }
    }
    // The face's expected count among the sampled pixels.
    let k = (0.5 * expected / (step * step) as f64).floor() as usize;
    if ax.len() < 10 || k < 5 || taken == 0 {
        return None;
    }
    let k = k.min(ax.len());
    // The median of the k farthest out: the (k/2)-th largest.
    let nth = ax.len() - 1 - k / 2;
    let (_, v, _) = ax.select_nth_unstable_by(nth, f64::total_cmp);
    Some(*v)
}

/// [`summarise_with`], and with `seen` (the depth map) an end whose face the camera sees is kept within [`FACE_SLACK_M`] of where that face's depth puts it
/// ([`face_reach`]), and the rim fit leaves out the outline that something nearer hides
/// ([`rim_end_seen`]).
pub fn summarise_seen(
    segs: &[Segment],
    tips: [Option<Vector3<f64>>; 2],
    end_radius: Option<(&CleanMask, &Camera)>,
    seen: Option<&DepthMap>,
) -> Option<Summary> {
    summarise_given(segs, tips, end_radius, seen, None)
}

/// [`summarise_seen`], with the mask as given (`given`): the rim fit tests each circle against
/// the pixels outside it rather than the boundary polygon ([`rim_end_given`]).
pub fn summarise_given(
    segs: &[Segment],
    tips: [Option<Vector3<f64>>; 2],
    end_radius: Option<(&CleanMask, &Camera)>,
    seen: Option<&DepthMap>,
    given: Option<&crate::io::Mask>,
) -> Option<Summary> {
    let smoothed = smooth_centres(segs);
    if smoothed.is_empty() {
        return None;
    }
    let valid: Vec<(f64, Point3<f64>)> = smoothed.iter().map(|&(_, d, m)| (d, m)).collect();
    let diameters_m: Vec<f64> = valid.iter().map(|v| v.0).collect();
    let (mut length_m, mut volume_m3) = (0.0, 0.0);
    let mut moment = nalgebra::Vector3::zeros();
    for w in valid.windows(2) {
        let ((d0, m0), (d1, m1)) = (w[0], w[1]);
        let (r0, r1) = (d0 / 2.0, d1 / 2.0);
        let l = (m1 - m0).norm();
        let q = r0 * r0 + r0 * r1 + r1 * r1;
        let v = std::f64::consts::PI * l * q / 3.0;
        length_m += l;
        volume_m3 += v;
        if q > 0.0 {
            let f = (r0 * r0 + 2.0 * r0 * r1 + 3.0 * r1 * r1) / (4.0 * q);
            moment += (m0.coords + (m1 - m0) * f) * v;
        }
    }
    let n = valid.len();
    let mut end_points_m = [valid[0].1.coords.into(), valid[n - 1].1.coords.into()];
    if n >= 2 {
        // The inner point of each end's axis: the first centre at least one visible diameter
        // (the smoothing half-width) along the skeleton from that end, at least 1 and at most 4
        // segments in when the profile is short.
        let mut widths: Vec<f64> = segs
            .iter()
            .filter(|s| s.valid)
            .map(|s| (s.p2[0] - s.p1[0]).hypot(s.p2[1] - s.p1[1]))
            .collect();
        let h = median(&mut widths).unwrap_or(0.0);
        let (a0, a1) = (smoothed[0].0, smoothed[n - 1].0);
        let lo = smoothed
            .iter()
            .position(|v| v.0 - a0 >= h)
            .unwrap_or(n - 1)
            .max(4.min(n - 1));
        let hi = smoothed
            .iter()
            .rposition(|v| a1 - v.0 >= h)
            .unwrap_or(0)
            .min(n - 1 - 4.min(n - 1));
        let ends = [
            (valid[0], valid[lo].1, tips[0]),
            (valid[n - 1], valid[hi].1, tips[1]),
        ];
        let cone = is_cone(&valid);
        for (k, ((d, m), inner, tip)) in ends.into_iter().enumerate() {
            let Some(rho) = tip else { continue };
            let u = m - inner;
            if u.norm() < 1e-12 {
                continue;
            }
            let u = u.normalize();
            // No farther than the measured length (a tip ray nearly along the axis would run
            // away), or than twice the tip ray's distance from the end centre: where depth is
            // missing on most sections (a thin pen in stereo shadows) the valid ones span only
            // part of what the silhouette shows, and the rest is up to the tip.
            let to_ray = (m.coords - rho * rho.dot(&m.coords)).norm();
            let max_m = length_m.max(0.01).max(2.0 * to_ray);
            let rb = d / 2.0;
            let mut re = rb;
            let mut s = end_extension(&m, &u, &rho, re, max_m);
            if let Some(b) = cone {
                // The radius changes by b/2 per length from the first segment towards the
                // last: outward at the start end that is −b/2.
                let k = if k == 0 { -b / 2.0 } else { b / 2.0 };
                s = cone_extension(&m, &u, &rho, rb, k, max_m).unwrap_or(s);
                re = (rb + k * s).max(0.0);
            } else if let Some((clean, camera)) = end_radius
                && let Some((s_rim, r_rim)) =
                    rim_end_given(clean, given, camera, seen, &m, &u, &rho, rb, max_m)
            {
                s = s_rim;
                re = r_rim;
            }
            if let (Some((clean, camera)), Some(depth)) = (end_radius, seen)
                && let Some(tip) = camera.project(&(m + u * s))
                && let Some(face) = face_reach(clean, depth, camera, [tip.x, tip.y], &m, &u, rb)
            {
                s = s.clamp(face - FACE_SLACK_M, face + FACE_SLACK_M).max(0.0);
            }
            let v = std::f64::consts::PI * (rb * rb + rb * re + re * re) / 3.0 * s;
            length_m += s;
            volume_m3 += v;
            moment += (m.coords + u * (s / 2.0)) * v;
            end_points_m[k] = (m.coords + u * s).into();
        }
    }
    let centroid = if volume_m3 > 0.0 {
        moment / volume_m3
    } else {
        valid
            .iter()
            .map(|v| v.1.coords)
            .sum::<nalgebra::Vector3<f64>>()
            / valid.len() as f64
    };
    Some(Summary {
        diameters_m,
        length_m,
        volume_m3,
        centroid_m: centroid.into(),
        end_points_m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tip of a flat end seen by a pinhole at the origin: the rim point of the end circle
    /// (centre `m + s_true u`, radius `r`) that projects farthest along the axis's image
    /// direction, found by sampling the rim finely.
    fn tip_ray(m: Point3<f64>, u: Vector3<f64>, r: f64, s_true: f64) -> Vector3<f64> {
        let e = m.coords + u * s_true;
        let proj = |p: Vector3<f64>| nalgebra::Vector2::new(p.x / p.z, p.y / p.z);
        let dir = (proj(e + u * 1e-4) - proj(e)).normalize();
        let v1 = u.cross(&Vector3::y()).normalize();
        let v2 = u.cross(&v1);
        let rim = |k: usize| {
            let a = k as f64 * std::f64::consts::TAU / 200_000.0;
            e + (v1 * a.cos() + v2 * a.sin()) * r
        };
        let best = (0..200_000)
            .max_by(|&i, &j| proj(rim(i)).dot(&dir).total_cmp(&proj(rim(j)).dot(&dir)))
            .unwrap();
        rim(best).normalize()
    }

    /// Regression: the end of a can whose flat end faces the camera (its axis points towards
    /// the camera there, `ρ · u < 0`) was placed at the far crossing of the tip ray with the
    /// body's cylinder, 22 mm long on a 56 mm can lying 59° from the line of sight.
    #[test]
    fn end_extension_finds_a_flat_end_facing_the_camera_and_facing_away() {
        let m = Point3::new(0.02, -0.01, 0.6);
        for u in [Vector3::new(1.0, 0.2, -0.9), Vector3::new(1.0, 0.2, 0.9)] {
            let u = u.normalize();
            let rho = tip_ray(m, u, 0.028, 0.05);
            let s = end_extension(&m, &u, &rho, 0.028, 1.0);
            // Rim sampling at 200 000 points places the tip to ~1e-9 rad: sub-micrometre.
            assert!(
                (s - 0.05).abs() < 1e-5,
                "u {u:?}: end at {s} m, truth 0.05 m"
            );
        }
    }

    /// A cup's flat ends: the rim of a frustum whose radius grows (or shrinks) by `k` per length
    /// outward, 25–40 mm, facing the camera and away. `cone_extension` puts the end where the
    /// tip ray grazes that rim; the cylinder model (`end_extension` at the last radius) does not.
    #[test]
    fn cone_extension_finds_a_frustums_flat_end() {
        let m = Point3::new(0.02, -0.01, 0.6);
        for u in [Vector3::new(1.0, 0.2, -0.5), Vector3::new(1.0, 0.2, 0.5)] {
            let u = u.normalize();
            for k in [0.15, -0.15] {
                let (rb, s_true) = (0.032, 0.04);
                let rho = tip_ray(m, u, rb + k * s_true, s_true);
                let s = cone_extension(&m, &u, &rho, rb, k, 1.0).unwrap();
                assert!(
                    (s - s_true).abs() < 1e-5,
                    "u {u:?} k {k}: end at {s} m, truth {s_true} m"
                );
                let c = end_extension(&m, &u, &rho, rb, 1.0);
                assert!((c - s_true).abs() > 1e-3, "u {u:?} k {k}: cylinder {c} m");
            }
        }
    }

    /// A frustum's diameters (a cup: 54 → 80 mm over 86 mm) are a cone; a cylinder's, and a
    /// bottle's body with its narrowing shoulder over the last two segments, are not.
    #[test]
    fn a_cups_profile_is_a_cone_and_a_bottles_is_not() {
        let line = |d: &dyn Fn(f64) -> f64| -> Vec<(f64, Point3<f64>)> {
            (0..9)
                .map(|i| {
                    let x = 0.01 * i as f64;
                    (d(x), Point3::new(x, 0.0, 0.6))
                })
                .collect()
        };
        let b = is_cone(&line(&|x| 0.054 + 0.3 * x)).unwrap();
        assert!((b - 0.3).abs() < 1e-9, "{b}");
        assert!(is_cone(&line(&|_| 0.062)).is_none());
        assert!(is_cone(&line(&|x| if x > 0.065 { 0.045 } else { 0.062 })).is_none());
    }

    fn seg(index: usize, d: Option<f64>, z: f64) -> Segment {
        Segment {
            index,
            skeleton_px: [0.0; 2],
            p1: [0.0; 2],
            p2: [0.0; 2],
            depth_m: d.map(|_| [0.5, 0.5]),
            valid: d.is_some(),
            diameter_m: d,
            midpoint_m: d.map(|_| [0.0, z, 0.5]),
            ends_m: None,
        }
    }

    #[test]
    fn frustum_stack_of_a_cylinder_and_a_cone() {
        // A cylinder of radius 1 cm, 10 cm long, in 10 steps: V = π r² h exactly.
        let s: Vec<Segment> = (0..11)
            .map(|k| seg(k, Some(0.02), 0.01 * k as f64))
            .collect();
        let m = summarise(&s, [None, None]).unwrap();
        assert!((m.length_m - 0.1).abs() < 1e-12);
        assert!((m.volume_m3 - std::f64::consts::PI * 1e-4 * 0.1).abs() < 1e-15);
        assert!((m.centroid_m[1] - 0.05).abs() < 1e-12);
        // A cone (r from 0 to R over h, one frustum): V = π R² h / 3, centroid at 3h/4 from the tip.
        let s = vec![seg(0, Some(0.0), 0.0), seg(1, Some(0.04), 0.1)];
        let m = summarise(&s, [None, None]).unwrap();
        assert!((m.volume_m3 - std::f64::consts::PI * 4e-4 * 0.1 / 3.0).abs() < 1e-15);
        assert!((m.centroid_m[1] - 0.075).abs() < 1e-12);
    }

    #[test]
    fn invalid_segments_are_skipped_not_nan() {
        let s = vec![
            seg(0, Some(0.02), 0.0),
            seg(1, None, 0.05),
            seg(2, Some(0.02), 0.1),
        ];
        let m = summarise(&s, [None, None]).unwrap();
        assert_eq!(m.diameters_m.len(), 2);
        assert!(m.length_m.is_finite() && (m.length_m - 0.1).abs() < 1e-12);
        assert!(summarise(&[seg(0, None, 0.0)], [None, None]).is_none());
    }

    /// Twelve segments of a 40 mm body along `z`; returns them with the first `faced` pushed
    /// 20 mm off the axis and given `d_first`.
    fn body(faced: usize, d_first: f64) -> Vec<Segment> {
        (0..12)
            .map(|k| {
                let mut s = seg(k, Some(0.04), 0.01 * k as f64);
                if k < faced {
                    s.diameter_m = Some(d_first);
                    s.midpoint_m = Some([0.02, 0.01 * k as f64, 0.5]);
                }
                s
            })
            .collect()
    }

    #[test]
    fn end_faces_leaves_out_wide_off_axis_segments_and_keeps_tapers() {
        // Wide and off the axis: an end face, both segments left out, nothing at the other end.
        let mut s = body(2, 0.046);
        let f = end_faces(&mut s);
        assert_eq!(f, [vec![0, 1], Vec::<usize>::new()]);
        assert!(!s[0].valid && !s[1].valid && s[2].valid);
        assert!(s[0].diameter_m.is_none());
        // Narrower and off the axis (a taper read by the cylinder model): kept.
        let mut s = body(2, 0.030);
        assert_eq!(end_faces(&mut s), [Vec::<usize>::new(), Vec::new()]);
        // Wider but on the axis (a flare): kept.
        let mut s = body(0, 0.0);
        s[0].diameter_m = Some(0.05);
        assert_eq!(end_faces(&mut s), [Vec::<usize>::new(), Vec::new()]);
        // 5 mm off (under the 6 mm floor): kept.
        let mut s = body(1, 0.046);
        s[0].midpoint_m = Some([0.005, 0.0, 0.5]);
        assert_eq!(end_faces(&mut s), [Vec::<usize>::new(), Vec::new()]);
    }

    #[test]
    fn samples_reach_the_last_point() {
        assert_eq!(sample_indices(25, 10), vec![0, 10, 20, 24]);
        assert_eq!(sample_indices(21, 10), vec![0, 10, 20]);
        assert_eq!(sample_indices(1, 10), vec![0]);
    }
}
