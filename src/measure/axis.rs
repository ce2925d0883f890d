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
//!
//! [`standing`] then asks whether the solid stands on the support, seen obliquely (an
//! ellipse-topped silhouette whose cap's depth runs straight across the image, so that the
//! silhouette's axis, or the straightest direction, lies across it). A surface of revolution's
//! normals all meet its axis and a cap's run along it, so the depth's normals
//! ([`surface_samples`]) are asked how far their lines pass from the best axis along gravity
//! (the support's downward normal, [`support_down`]) and from the best along any lying
//! direction in the plane of the view ray and the choice ([`axis_miss`]); a standing can misses
//! the first by about 1 mm and the second by 7–13 mm, a lying solid the other way round. When
//! gravity wins (at most [`STANDING_SHARE`] of the other's miss and [`STANDING_MISS_OF_RADIUS`]
//! of the half-width), the skeleton runs along gravity's image and the sections are put on the
//! 3D axis ([`place_on_axis`]). A solid leaning on a neighbour (28–50° off gravity on the fit
//! scenes) misses both; with `lean` ([`super::MeasureOptions::lean_axis`], off by default)
//! [`lean_search`] looks for the axis tilted 10–60° from gravity that its normals meet best,
//! and takes it (as the standing axis) when it misses at most [`LEAN_SHARE`] of both gravity's
//! and the choice's miss and a quarter of the half-width.

use super::mask::CleanMask;
use crate::camera::{Camera, PixelRays, with_pixel_rays};
use crate::io::DepthMap;
use crate::math::median::upper_median;
use nalgebra::{Point2, Unit, Vector3};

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

/// The depth surface's signed curvature along lines parallel to the unit image direction `u`
/// through `c` (1/m, positive bulging towards the camera; see the module docs) and the mask's
/// half-extent along `u` from `c`, metres at the depth seen there. `None` with too few lines.
///
/// The points are lifted along rays interpolated between whole pixels' exact ones
/// ([`PixelRays::interpolated`], within [`crate::camera::INTERPOLATED_TOLERANCE_PX`] of the
/// exact inverse of the lens): a large box's lines hold over a million sub-pixel points over
/// the directions [`choose`] tries, and inverting the lens at each was half of its
/// measurement.
pub fn curvature(
    clean: &CleanMask,
    depth: &DepthMap,
    camera: &Camera,
    c: [f64; 2],
    u: [f64; 2],
) -> Option<(f64, f64)> {
    with_pixel_rays(camera, (depth.width(), depth.height()), |rays| {
        curvature_with(clean, depth, rays, c, u)
    })
}

/// [`curvature`] with the camera's rays from `rays`.
fn curvature_with(
    clean: &CleanMask,
    depth: &DepthMap,
    rays: &mut PixelRays,
    c: [f64; 2],
    u: [f64; 2],
) -> Option<(f64, f64)> {
    let n = [-u[1], u[0]];
    let across = |s: f64| clean.ray_exit(c, [n[0] * s, n[1] * s], 0.0);
    let (lo, hi) = (across(-1.0)?, across(1.0)?);
    // The depth at the nearest pixel, the ray interpolated in the pixel's cell: from 0 up, the
    // truncation is the floor and the nearest pixel the floor or the next (as `get_nearest`
    // rounds), so both come from one split of the point.
    let mut lift = |p: [f64; 2]| -> Option<Vector3<f64>> {
        let (z, ab) = if p[0] >= 0.0 && p[1] >= 0.0 && p[0] < 4.5e15 && p[1] < 4.5e15 {
            let (x, y) = (p[0] as i64, p[1] as i64);
            let (tx, ty) = (p[0] - x as f64, p[1] - y as f64);
            let z = depth.get(x + i64::from(tx >= 0.5), y + i64::from(ty >= 0.5))?;
            (z, rays.interpolated_in_cell(x, y, tx, ty))
        } else {
            let z = depth.get_nearest(p[0], p[1])?;
            (z, rays.interpolated(Point2::new(p[0], p[1])))
        };
        let (z, (a, b)) = (f64::from(z), ab?);
        Some(Vector3::new(a * z, b * z, z))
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
        if let Some(kl) = upper_median(&mut local) {
            kappas.push(kl);
            halves.push(0.5 * (pts[pts.len() - 1] - pts[0]).norm());
        }
    }
    if kappas.len() < 3 {
        return None;
    }
    Some((upper_median(&mut kappas)?, upper_median(&mut halves)?))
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

/// Surface samples at most this many (the mask's pixels on a grid with the stride that gives
/// about this many).
pub const STANDING_SAMPLES: usize = 600;

/// Half the side of the patch each sample's normal is fitted over, px (5 × 5 points 3 px apart).
const PATCH_STEP_PX: i64 = 3;

/// A normal within this angle of a candidate axis says nothing of it (a cap's), degrees: its
/// line meets every axis parallel to it.
const NORMAL_OFF_AXIS_DEG: f64 = 30.0;

/// At least this many samples with a normal off the support's normal by
/// `NORMAL_OFF_AXIS_DEG` (a seen side wall) for the standing axis to be judged.
pub const MIN_WALL_SAMPLES: usize = 40;

/// The standing axis is taken when its miss (see [`standing`]) is at most this share of the
/// silhouette's choice's (the best of its plane) ...
pub const STANDING_SHARE: f64 = 0.5;

/// ... and at most this share of the object's visible half-width across it.
pub const STANDING_MISS_OF_RADIUS: f64 = 0.25;

/// The standing axis is judged only when its image turns from the silhouette's choice by more
/// than this, degrees, and the view ray is at least this far from the support's normal (seen
/// along it, a standing solid's axis has no direction in the image).
pub const STANDING_MIN_DEG: f64 = 10.0;

/// The silhouette's choice is judged over the directions in its plane at least this far from
/// the support's normal, degrees (the nearer ones are the standing axis's, or lean on it).
pub const CHOICE_OFF_STANDING_DEG: f64 = 45.0;

/// A segment whose viewing plane crosses the standing axis above the highest surface sample by
/// more than this share of the radius (and 3 mm) sees the cap, not the side: it is left out.
const ABOVE_TOP_OF_RADIUS: f64 = 0.1;

/// A surface sample: a point of the depth surface and its unit normal, camera frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceSample {
    /// The point, metres.
    pub p: Vector3<f64>,
    /// The unit normal of the depth surface there (sign arbitrary).
    pub n: Vector3<f64>,
}

/// The depth surface under the mask, sampled: on a grid of the mask's pixels (at most about
/// [`STANDING_SAMPLES`]), each point with the normal of the least-squares plane through the
/// 5 × 5 patch of pixels 3 px apart about it (all inside the mask, at least 20 with depth; the
/// rays are interpolated linearly across the patch from three exact ones).
pub fn surface_samples(clean: &CleanMask, depth: &DepthMap, camera: &Camera) -> Vec<SurfaceSample> {
    let (w, h) = (
        i64::from(clean.crop.width()),
        i64::from(clean.crop.height()),
    );
    let area = f64::from(clean.area_px.max(1));
    let stride = ((area / STANDING_SAMPLES as f64).sqrt().ceil() as i64).max(2);
    let inside = |x: i64, y: i64| {
        x >= 0 && y >= 0 && x < w && y < h && clean.crop.get_pixel(x as u32, y as u32).0[0] != 0
    };
    // The viewing ray scaled to unit depth (z = 1).
    let norm_ray = |x: f64, y: f64| {
        camera
            .back_project(Point2::new(x, y), 1.0)
            .map(|p| p.coords)
    };
    let k = PATCH_STEP_PX;
    let mut out = Vec::new();
    let mut y = stride / 2;
    while y < h {
        let mut x = stride / 2;
        while x < w {
            let here = (x, y);
            x += stride;
            let (cx, cy) = here;
            if !inside(cx - 2 * k, cy - 2 * k)
                || !inside(cx + 2 * k, cy - 2 * k)
                || !inside(cx - 2 * k, cy + 2 * k)
                || !inside(cx + 2 * k, cy + 2 * k)
                || !inside(cx, cy)
            {
                continue;
            }
            let (gx, gy) = (cx + i64::from(clean.x0), cy + i64::from(clean.y0));
            let (fx, fy) = (gx as f64, gy as f64);
            let (Some(r0), Some(rx), Some(ry)) = (
                norm_ray(fx, fy),
                norm_ray(fx + (2 * k) as f64, fy),
                norm_ray(fx, fy + (2 * k) as f64),
            ) else {
                continue;
            };
            let (dx, dy) = ((rx - r0) / (2 * k) as f64, (ry - r0) / (2 * k) as f64);
            // Least squares P ≈ P0 + i Tx + j Ty over the valid points (i, j in patch steps).
            let mut m = nalgebra::Matrix3::<f64>::zeros();
            let mut rhs = nalgebra::Matrix3::<f64>::zeros();
            let mut count = 0;
            for j in -2..=2 {
                for i in -2..=2 {
                    let (px, py) = (cx + i * k, cy + j * k);
                    if !inside(px, py) {
                        continue;
                    }
                    let Some(z) = depth.get(gx + i * k, gy + j * k) else {
                        continue;
                    };
                    let ray = r0 + dx * (i * k) as f64 + dy * (j * k) as f64;
                    let p = ray * f64::from(z);
                    let v = Vector3::new(1.0, i as f64, j as f64);
                    m += v * v.transpose();
                    rhs += v * p.transpose();
                    count += 1;
                }
            }
            if count < 20 {
                continue;
            }
            let Some(sol) = m.try_inverse().map(|inv| inv * rhs) else {
                continue;
            };
            let (p0, tx, ty) = (
                sol.row(0).transpose(),
                sol.row(1).transpose(),
                sol.row(2).transpose(),
            );
            let Some(n) = Unit::try_new(tx.cross(&ty), 1e-15) else {
                continue;
            };
            out.push(SurfaceSample {
                p: p0,
                n: n.into_inner(),
            });
        }
        y += stride;
    }
    out
}

/// How far the samples' normal lines pass from the best axis along `d` (unit, camera frame),
/// metres: the median distance between each normal line and the axis, over the samples whose
/// normal is at least `NORMAL_OFF_AXIS_DEG` off `d`, and their count. A surface of
/// revolution's normals all meet its axis (a cylinder's, a cone's, a bottle's shoulder's), and
/// a cap's lie along it, so about its own axis the miss is the depth noise's; about another,
/// the normal lines of one height or of one section pass it by up to the object's size. The
/// axis (through `o`, along `d`) minimises `Σ ((p − o) · (n × d))²` (closed form in the plane
/// across `d`), refitted once without the samples beyond three medians (the patches over a
/// cap's rim). `None` with fewer than 3 samples off `d`.
pub fn axis_miss(
    samples: &[SurfaceSample],
    d: &Vector3<f64>,
) -> Option<(f64, usize, Vector3<f64>)> {
    let min_sin = NORMAL_OFF_AXIS_DEG.to_radians().sin();
    let helper = if d.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = d.cross(&helper).normalize();
    let e2 = d.cross(&e1);
    let used: Vec<(Vector3<f64>, Vector3<f64>)> = samples
        .iter()
        .filter_map(|s| {
            let m = s.n.cross(d);
            (m.norm() >= min_sin).then_some((s.p, m))
        })
        .collect();
    if used.len() < 3 {
        return None;
    }
    let solve = |keep: &dyn Fn(usize) -> bool| -> Option<Vector3<f64>> {
        let (mut a11, mut a12, mut a22, mut b1, mut b2) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (i, (p, m)) in used.iter().enumerate() {
            if !keep(i) {
                continue;
            }
            let (u, v, t) = (m.dot(&e1), m.dot(&e2), m.dot(p));
            a11 += u * u;
            a12 += u * v;
            a22 += v * v;
            b1 += u * t;
            b2 += v * t;
        }
        let det = a11 * a22 - a12 * a12;
        if det.abs() <= 1e-18 || !det.is_finite() {
            return None;
        }
        let x = (a22 * b1 - a12 * b2) / det;
        let y = (a11 * b2 - a12 * b1) / det;
        Some(e1 * x + e2 * y)
    };
    let misses = |o: &Vector3<f64>| -> Vec<f64> {
        used.iter()
            .map(|(p, m)| ((p - o).dot(m) / m.norm()).abs())
            .collect()
    };
    let o = solve(&|_| true)?;
    let first = misses(&o);
    let mut sorted = first.clone();
    let med = upper_median(&mut sorted)?;
    let o = solve(&|i| first[i] <= 3.0 * med).unwrap_or(o);
    let mut m = misses(&o);
    Some((upper_median(&mut m)?, used.len(), o))
}

/// The support's downward normal (gravity), camera frame, and a point of the support, from the
/// depth around the mask: [`super::cuboid::support_plane`] over at most
/// [`SUPPORT_SAMPLES`] pixels, inliers within 5 mm (the dominant plane, a fifth of the points,
/// within 75° of the view ray through the mask's centre: the collision scene's rule,
/// `collide::hidden::gravity_from_nodes`).
pub fn support_down(
    clean: &CleanMask,
    depth: &DepthMap,
    camera: &Camera,
) -> Option<(Unit<Vector3<f64>>, Vector3<f64>)> {
    let inlier_m = crate::plane::RansacOptions::default().inlier_m;
    let plane = super::cuboid::support_plane(clean, depth, camera, inlier_m, SUPPORT_SAMPLES)?;
    Some((-plane.normal, plane.point.coords))
}

/// [`support_for`]'s answer: gravity (camera frame, down) and a point of the support plane
/// when one was found around the mask.
pub type SupportFor = (Unit<Vector3<f64>>, Option<Vector3<f64>>);

/// The support [`standing`] judges against: gravity and, when the depth around the mask has
/// a dominant plane ([`support_down`]), a point of it (the support's height). With the frame's
/// gravity (`gravity`, [`crate::plane::frame_support`]) the local plane gives the point only:
/// around an object in a cluttered bin it is often a neighbour's face, a heap or the bin wall,
/// tilted 20–35° from gravity (README "Gravity: one per frame"). Without, its normal is gravity.
pub fn support_for(
    clean: &CleanMask,
    depth: &DepthMap,
    camera: &Camera,
    gravity: Option<&Unit<Vector3<f64>>>,
) -> Option<SupportFor> {
    let local = support_down(clean, depth, camera);
    match (gravity, local) {
        (Some(g), l) => Some((*g, l.map(|(_, p)| p))),
        (None, Some((d, p))) => Some((d, Some(p))),
        (None, None) => None,
    }
}

/// The most depth pixels [`support_down`] fits the support plane to.
pub const SUPPORT_SAMPLES: usize = 1500;

/// What [`standing`] judged, for studies and tests.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StandingJudgement {
    /// The support's downward normal, camera frame.
    pub down: Unit<Vector3<f64>>,
    /// The axis judged, camera frame, pointing down: `down` for a standing solid, the leaning
    /// axis ([`lean_search`]) when that was taken.
    pub axis: Unit<Vector3<f64>>,
    /// The image direction of the axis at the mask's centre.
    pub image_dir: [f64; 2],
    /// [`axis_miss`] about the support's normal, metres, and the samples it judged.
    pub miss_standing_m: f64,
    /// Samples off the support's normal (a seen side wall).
    pub wall_samples: usize,
    /// The smallest [`axis_miss`] over the directions in the plane of the view ray and the
    /// silhouette's choice, metres.
    pub miss_choice_m: f64,
    /// The smallest [`axis_miss`] over the leaning directions ([`lean_search`]), metres
    /// (infinite when not searched).
    pub miss_lean_m: f64,
    /// The visible half-width across the axis, metres.
    pub half_width_m: f64,
    /// A point of the axis, camera frame, metres.
    pub axis_point_m: Vector3<f64>,
    /// The highest surface sample's height above `axis_point_m` along the axis, metres (the
    /// cap, when it is seen).
    pub top_m: f64,
    /// The height along the axis where it meets the support plane, metres (−∞ when the plane
    /// lies above the lowest surface sample: not this solid's support).
    pub support_m: f64,
    /// Whether the axis was taken.
    pub taken: bool,
    /// Whether the axis taken is the leaning one (not the support's normal).
    pub leaning: bool,
}

/// The leaning axes searched: tilted from the support's normal by [`LEAN_MIN_DEG`] to this,
/// degrees (a bottle leaning on a neighbour or the bin wall: 28–50° on the fit scenes).
pub const LEAN_MAX_DEG: f64 = 60.0;

/// ... from this tilt on (nearer, the support's normal itself is judged).
pub const LEAN_MIN_DEG: f64 = 10.0;

/// A leaning axis is taken when its miss is at most this share of both the support normal's
/// and the silhouette choice's.
pub const LEAN_SHARE: f64 = 0.5;

/// [`lean_search`]'s grid judges at most about this many of the samples.
pub const LEAN_GRID_SAMPLES: usize = 150;

/// [`lean_search`]'s answer: the downward axis direction, its miss (metres), the samples it
/// judged and a point of the axis (camera frame, metres).
pub type LeanAxis = (Unit<Vector3<f64>>, f64, usize, Vector3<f64>);

/// The leaning direction whose axis the surface samples' normals meet best: the downward
/// direction `d` tilted from `g` by [`LEAN_MIN_DEG`]–[`LEAN_MAX_DEG`] (5° steps, azimuths every
/// 15°), then refined about the best (2.5° and 1° steps, in tilt and in arc along the azimuth),
/// judged by [`axis_miss`]. Returns `d`, its miss, the samples judged and the axis point.
pub fn lean_search(samples: &[SurfaceSample], g: &Unit<Vector3<f64>>) -> Option<LeanAxis> {
    let g = g.into_inner();
    let helper = if g.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = g.cross(&helper).normalize();
    let e2 = g.cross(&e1);
    let dir = |tilt: f64, az: f64| {
        let (t, a) = (tilt.to_radians(), az.to_radians());
        g * t.cos() + (e1 * a.cos() + e2 * a.sin()) * t.sin()
    };
    type Best = Option<(f64, f64, f64, usize, Vector3<f64>)>;
    // `(tilt, azimuth)` judged on `set`, kept in `best` when it misses less (and sees a wall).
    let consider = |set: &[SurfaceSample], min_wall: usize, tilt: f64, az: f64, best: &mut Best| {
        let tilt = tilt.clamp(LEAN_MIN_DEG, LEAN_MAX_DEG);
        if let Some((m, n, o)) = axis_miss(set, &dir(tilt, az))
            && n >= min_wall
            && best.is_none_or(|b| m < b.2)
        {
            *best = Some((tilt, az, m, n, o));
        }
    };
    // The grid on every `k`-th sample (at most about [`LEAN_GRID_SAMPLES`]).
    let k = samples.len().div_ceil(LEAN_GRID_SAMPLES).max(1);
    let coarse: Vec<SurfaceSample> = samples.iter().step_by(k).copied().collect();
    let mut grid: Best = None;
    let mut tilt = LEAN_MIN_DEG;
    while tilt <= LEAN_MAX_DEG + 1e-9 {
        for i in 0..24 {
            consider(
                &coarse,
                MIN_WALL_SAMPLES / k,
                tilt,
                15.0 * f64::from(i),
                &mut grid,
            );
        }
        tilt += 5.0;
    }
    // The grid's best is within 5° of the miss's minimum, whose basin about the true axis is
    // narrower on a long solid (5° off it, a 100 mm can's far sections pass by 4 mm): so the
    // direction the side wall's normals are all across (the least eigenvector of their
    // scatter, a cylinder's axis) is refined too.
    let mut scatter = nalgebra::Matrix3::<f64>::zeros();
    for s in samples {
        if s.n.dot(&g).abs() < NORMAL_OFF_AXIS_DEG.to_radians().cos() {
            scatter += s.n * s.n.transpose();
        }
    }
    let eig = scatter.symmetric_eigen();
    let e = eig.eigenvectors.column(eig.eigenvalues.imin()).into_owned();
    let e = if e.dot(&g) < 0.0 { -e } else { e };
    let seed = (
        e.dot(&g).clamp(-1.0, 1.0).acos().to_degrees(),
        e.dot(&e2).atan2(e.dot(&e1)).to_degrees(),
    );
    let mut starts = Vec::new();
    if let Some((t, a, ..)) = grid {
        starts.push((t, a));
    }
    if (LEAN_MIN_DEG..=LEAN_MAX_DEG).contains(&seed.0) {
        starts.push(seed);
    }
    // Each start refined on every sample: 2.5° then 1° steps in tilt and in arc.
    let refine = |(t, a): (f64, f64)| -> Best {
        let mut best: Best = None;
        consider(samples, MIN_WALL_SAMPLES, t, a, &mut best);
        for step in [2.5, 1.0] {
            let (t0, a0, ..) = best?;
            // The azimuth's step as the same arc as the tilt's at this tilt.
            let da = step / t0.to_radians().sin().max(0.2);
            for (i, j) in [(-1.0, 0.0), (1.0, 0.0), (0.0, -1.0), (0.0, 1.0)] {
                consider(
                    samples,
                    MIN_WALL_SAMPLES,
                    t0 + i * step,
                    a0 + j * da,
                    &mut best,
                );
            }
            let (t1, a1, ..) = best?;
            for (i, j) in [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
                consider(
                    samples,
                    MIN_WALL_SAMPLES,
                    t1 + i * step,
                    a1 + j * da,
                    &mut best,
                );
            }
        }
        best
    };
    let best = starts
        .into_iter()
        .filter_map(refine)
        .min_by(|x, y| x.2.total_cmp(&y.2));
    let (t, a, m, n, o) = best?;
    Some((Unit::new_normalize(dir(t, a)), m, n, o))
}

/// Whether a solid standing on the support, or leaning on something beside it, explains the
/// depth better than the silhouette's choice `a` (unit image direction through the mask's
/// centre `c`), and the axis's image direction then; the leaning axes are searched only with
/// `lean`. Gravity is the frame's when given, else the local support plane's
/// ([`support_for`]). See the module docs. `None` when it is not judged (no support plane,
/// seen along gravity, or too few samples).
pub fn standing(
    clean: &CleanMask,
    depth: &DepthMap,
    camera: &Camera,
    c: [f64; 2],
    a: [f64; 2],
    lean: bool,
    gravity: Option<&Unit<Vector3<f64>>>,
) -> Option<StandingJudgement> {
    let (down, support_point) = support_for(clean, depth, camera, gravity)?;
    let view = camera.ray(Point2::new(c[0], c[1]))?.into_inner();
    if down.angle(&view).to_degrees() < STANDING_MIN_DEG {
        return None;
    }
    let samples = surface_samples(clean, depth, camera);
    let (miss_g, wall, o_g) = axis_miss(&samples, &down)?;
    if wall < MIN_WALL_SAMPLES {
        return None;
    }
    let g = down.into_inner();
    // The silhouette's choice: the best direction in the plane of the view ray and `a`.
    let ra = camera
        .ray(Point2::new(c[0] + a[0], c[1] + a[1]))?
        .into_inner();
    let vn = view.normalize();
    let t = (ra - vn * ra.dot(&vn)).normalize();
    let miss_a = (-6..=6)
        .filter_map(|i| {
            let th = (15.0 * f64::from(i)).to_radians();
            let d = t * th.cos() + vn * th.sin();
            // Not the standing axis again: a direction that lies down, or leans.
            (d.dot(&g).abs() <= CHOICE_OFF_STANDING_DEG.to_radians().cos())
                .then(|| axis_miss(&samples, &d).map(|m| m.0))
                .flatten()
        })
        .fold(f64::INFINITY, f64::min);
    // What the axis along `d` through `o` looks like: its image direction, the half-width
    // across it, the top and the support along it.
    let along = |d: &Vector3<f64>, o: &Vector3<f64>| -> Option<([f64; 2], f64, f64, f64)> {
        // The axis's image through the point of it nearest the view ray through the centre.
        let (vv, vg) = (view.dot(&view), view.dot(d));
        let (wv, wg) = (o.dot(&view), o.dot(d));
        let det = vv - vg * vg;
        let s = if det.abs() > 1e-12 {
            (vv * wg - vg * wv) / det
        } else {
            0.0
        };
        let q = o - d * s;
        let (p0, p1) = (
            camera.project(&nalgebra::Point3::from(q - d * 0.01))?,
            camera.project(&nalgebra::Point3::from(q + d * 0.01))?,
        );
        let (ux, uy) = (p1.x - p0.x, p1.y - p0.y);
        let len = ux.hypot(uy);
        if len.is_nan() || len <= 1e-9 {
            return None;
        }
        let u = [ux / len, uy / len];
        // The half-width across the axis, at the depth of its nearest point.
        let n = [-u[1], u[0]];
        let across = clean.ray_exit(c, n, 0.0)? + clean.ray_exit(c, [-n[0], -n[1]], 0.0)?;
        let half = 0.5 * across * q.z.max(1e-3) / camera.fx.max(camera.fy);
        let heights = || samples.iter().map(|s| (o - s.p).dot(d));
        let top_m = heights().fold(f64::NEG_INFINITY, f64::max);
        // The support plane bounds the solid below only when the solid stands above it (not
        // when the plane found is another object's face, or a wall): the height along the axis
        // where the axis meets the plane.
        let lowest = heights().fold(f64::INFINITY, f64::min);
        let support_m = support_point.map_or(f64::NEG_INFINITY, |sp| {
            (o - sp).dot(&g) / d.dot(&g).max(1e-9)
        });
        let support_m = if support_m <= lowest + 0.003 {
            support_m
        } else {
            f64::NEG_INFINITY
        };
        Some((u, half, top_m, support_m))
    };
    let (u, half, top_m, support_m) = along(&g, &o_g)?;
    let taken = miss_g <= STANDING_SHARE * miss_a && miss_g <= STANDING_MISS_OF_RADIUS * half;
    let standing = StandingJudgement {
        axis_point_m: o_g,
        top_m,
        support_m,
        down,
        axis: down,
        image_dir: u,
        miss_standing_m: miss_g,
        wall_samples: wall,
        miss_choice_m: miss_a,
        miss_lean_m: f64::INFINITY,
        half_width_m: half,
        taken,
        leaning: false,
    };
    if !lean {
        return Some(standing);
    }
    // A solid leaning on something beside it? (Standing judged taken too: a can leaning 20°
    // misses gravity by 2.4–2.9 mm, a quarter of its radius, and the leaning axis by 0.1–1.2.)
    let Some((d, miss_l, _, o_l)) = lean_search(&samples, &down) else {
        return Some(standing);
    };
    let lean = StandingJudgement {
        miss_lean_m: miss_l,
        ..standing
    };
    if d.angle(&view).to_degrees() < STANDING_MIN_DEG
        || d.angle(&view).to_degrees() > 180.0 - STANDING_MIN_DEG
    {
        return Some(lean);
    }
    let Some((u, half, top_m, support_m)) = along(&d, &o_l) else {
        return Some(lean);
    };
    let taken =
        miss_l <= LEAN_SHARE * miss_g.min(miss_a) && miss_l <= STANDING_MISS_OF_RADIUS * half;
    if !taken {
        return Some(lean);
    }
    Some(StandingJudgement {
        axis: d,
        image_dir: u,
        half_width_m: half,
        axis_point_m: o_l,
        top_m,
        support_m,
        taken: true,
        leaning: true,
        ..lean
    })
}

/// Puts every valid segment on the standing axis of `s` (the line through
/// [`StandingJudgement::axis_point_m`] along the support's normal), as
/// [`super::profile::straighten`] puts a straight object's on its fitted line: the centre where
/// the axis crosses the segment's viewing plane, the radius the mean distance of its two
/// silhouette rays from the axis (a ray tangent to a solid of revolution passes its axis at the
/// local radius), the ends where they pass it closest. A segment whose plane crosses the axis
/// above the highest surface sample by more than `ABOVE_TOP_OF_RADIUS` of the radius (and
/// 3 mm) spans the cap seen from above, not a section, and one that crosses it as far below the
/// support plane spans the bottom's rim: they are left out (`valid` false).
///
/// Returns whether at least [`MIN_PLACED`] segments are left valid; when not, the segments are
/// as they were (the caller measures them as before).
pub fn place_on_axis(segs: &mut [super::Segment], camera: &Camera, s: &StandingJudgement) -> bool {
    let before = segs.to_vec();
    place(segs, camera, s);
    if segs.iter().filter(|seg| seg.valid).count() >= MIN_PLACED {
        return true;
    }
    segs.clone_from_slice(&before);
    false
}

/// [`place_on_axis`] leaves at least this many valid segments, or changes nothing.
pub const MIN_PLACED: usize = 2;

fn place(segs: &mut [super::Segment], camera: &Camera, s: &StandingJudgement) {
    let u = s.axis.into_inner();
    let a = s.axis_point_m;
    for seg in segs.iter_mut().filter(|seg| seg.valid) {
        let (Some(r1), Some(r2)) = (
            camera.ray(Point2::new(seg.p1[0], seg.p1[1])),
            camera.ray(Point2::new(seg.p2[0], seg.p2[1])),
        ) else {
            continue;
        };
        let (r1, r2) = (r1.into_inner(), r2.into_inner());
        let n = r1.cross(&r2);
        let nu = n.dot(&u);
        if nu.abs() < 1e-9 * n.norm() {
            continue;
        }
        let c = a - u * (n.dot(&a) / nu);
        let perp = |v: &Vector3<f64>| v - u * v.dot(&u);
        let (mut radius, mut axial) = (0.0, 0.0);
        let mut ends = [[0.0; 3]; 2];
        let mut ok = true;
        for (i, rho) in [r1, r2].iter().enumerate() {
            let w = rho.cross(&u);
            let wn = w.norm();
            if wn < 1e-9 {
                ok = false;
                break;
            }
            radius += 0.5 * (c.dot(&w) / wn).abs();
            let rp = perp(rho);
            let t = rp.dot(&perp(&c)) / rp.norm_squared().max(1e-18);
            ends[i] = (rho * t).into();
            axial += 0.5 * (rho * t - c).dot(&u);
        }
        let c = c + u * axial;
        let height = (a - c).dot(&u);
        if !ok || c.z <= 0.0 || radius <= 0.0 {
            continue;
        }
        let tol = (ABOVE_TOP_OF_RADIUS * radius).max(0.003);
        if height > s.top_m + tol || height < s.support_m - tol {
            seg.valid = false;
            seg.diameter_m = None;
            seg.midpoint_m = None;
            seg.ends_m = None;
            continue;
        }
        seg.diameter_m = Some(2.0 * radius);
        seg.midpoint_m = Some(c.into());
        seg.ends_m = Some(ends);
    }
}
