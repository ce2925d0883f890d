//! The box model: is the object a cuboid, and if so its axes and the extents the camera sees.
//!
//! A box shows the camera one to three planar faces, at right angles to each other. The mask's
//! pixels (one pixel in from the silhouette, where stereo depth is mixed) are lifted to 3D and
//! the faces found one after the other: the dominant plane by RANSAC ([`crate::plane::ransac`],
//! inliers within `max(4 mm, 0.6 % of the depth)`, above a D415's noise), then the dominant plane
//! of what is left, kept only when it stands within 12° of perpendicular to every face found
//! before, and so on, up to three. It is a box when (all must hold):
//!
//! - the faces hold at least 88 % of the object's points (a lying cylinder's dominant plane holds
//!   about half of its visible surface, and the rest is no plane at right angles to it);
//! - the largest face fills its smallest enclosing rectangle where the camera can tell: of an
//!   even grid over the minimum-area rectangle around its points (in the face's plane), at least
//!   90 % lies inside the points' convex hull or is hidden, by something in front of it (depth
//!   nearer by more than the inlier distance), by a stereo shadow (an object pixel without
//!   depth) or by the image border. A disc, such as a can's top seen from above, fills π/4 =
//!   79 %: its rectangle's corners show what lies behind them (the floor, the can's own side
//!   below the top). A box whose face an occluder cuts fills all of it;
//! - the largest face is at least 8 inlier distances across (a narrower "face" could be a pen's
//!   side);
//! - every face found holds at least 6 % of the points and 60 of them.
//!
//! The axes are the faces' normals, made orthogonal in the order found (Gram–Schmidt); with one
//! face, its rectangle's sides. An extent along an axis is *seen* when the points of a face that
//! contains that direction span it: the largest face's two in-plane axes always are; the third
//! only when a side face is seen, at least 10 mm of it.
//!
//! Extents come from the silhouette where it is unambiguous: every point of the boundary polygon
//! (every half pixel) is lifted onto the face its ray enters the box through, for a convex solid
//! the front-facing plane it meets last. The depth itself is lost just where the extents end (a
//! stereo sensor drops the pixels of a steep side face next to the floor), the silhouette is
//! not. The extent along the largest face's normal runs from that face's plane to the farthest
//! lifted point of the side faces. With all three faces found, every boundary point lies on one
//! of them and the in-plane extents are the lifted points' spans too; with fewer, a face may be
//! in view but too thin to be found, and its band of outline, lifted onto a neighbouring face's
//! plane, would run past that face's edge; so the in-plane extents are then the span of the
//! faces' points between their 1st and 99th percentiles, divided by 0.98 (a face's points fall
//! uniformly along its sides, so those percentiles cut 2 % of the side), plus the pixel
//! footprint at the face's depth (the points are pixel centres, half a pixel inside the
//! silhouette on either side).

use nalgebra::{Point2, Point3, Unit, Vector3};
use serde::{Deserialize, Serialize};

use super::mask::CleanMask;
use crate::camera::Camera;
use crate::io::DepthMap;
use crate::plane::{RansacOptions, fit, ransac};

/// A fitted box, camera frame, metres (`"box"` in the measure JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CuboidFit {
    /// The box's three unit axes: the first is the largest face's normal (towards the camera),
    /// the second the next face's normal or the largest face's longer side; right-handed.
    pub axes_cam: [[f64; 3]; 3],
    /// The extent along each axis, metres, `null` where no seen face spans it.
    pub extents_m: [Option<f64>; 3],
    /// The middle of the seen spans along each axis (along an unseen one, the largest face's
    /// plane), camera frame, metres.
    pub centre_m: [f64; 3],
    /// How many faces were found (1–3).
    pub faces: usize,
    /// The fraction of the object's points on the faces.
    pub planar_fraction: f64,
    /// The share of the largest face's minimum-area rectangle that its points' hull fills or
    /// something hides (see the module docs).
    pub rectangularity: f64,
    /// Along the first axis when no seen face spans it, the extent the support allows: a box
    /// rests on the support, so its far face lies no lower than the support plane (the
    /// dominant plane of the depth around the object, [`support_plane`]); `null` when that
    /// extent is seen, or the support is not found or does not bound it (see the module docs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unseen_extent_m: Option<f64>,
}

impl CuboidFit {
    /// The centre as a point.
    pub fn centre(&self) -> Point3<f64> {
        Point3::from(self.centre_m)
    }

    /// Axis `k` as a unit vector.
    pub fn axis(&self, k: usize) -> Unit<Vector3<f64>> {
        Unit::new_normalize(Vector3::from(self.axes_cam[k]))
    }

    /// The seen extents, largest first.
    pub fn seen_extents_m(&self) -> Vec<f64> {
        let mut e: Vec<f64> = self.extents_m.iter().flatten().copied().collect();
        e.sort_by(|a, b| b.total_cmp(a));
        e
    }

    /// The box's volume when all three extents are seen.
    pub fn volume_m3(&self) -> Option<f64> {
        match self.extents_m {
            [Some(a), Some(b), Some(c)] => Some(a * b * c),
            _ => None,
        }
    }

    /// The whole box's three extents: the seen ones, and along the first axis, when not seen,
    /// [`CuboidFit::unseen_extent_m`]; `None` when an extent is neither.
    pub fn solid_extents_m(&self) -> Option<[f64; 3]> {
        match self.extents_m {
            [Some(a), Some(b), Some(c)] => Some([a, b, c]),
            [None, Some(b), Some(c)] => Some([self.unseen_extent_m?, b, c]),
            _ => None,
        }
    }

    /// The whole box's centre: [`CuboidFit::centre_m`] moved, along an unseen first axis, half
    /// of [`CuboidFit::unseen_extent_m`] away from the camera (the box lies behind its seen
    /// face); `None` where [`CuboidFit::solid_extents_m`] is.
    pub fn solid_centre(&self) -> Option<Point3<f64>> {
        let ext = self.solid_extents_m()?;
        let c = self.centre();
        if self.extents_m[0].is_some() {
            return Some(c);
        }
        let a = self.axis(0);
        let away = if a.dot(&c.coords) >= 0.0 { 1.0 } else { -1.0 };
        Some(c + a.into_inner() * (away * ext[0] / 2.0))
    }

    /// The whole box's volume ([`CuboidFit::solid_extents_m`]).
    pub fn solid_volume_m3(&self) -> Option<f64> {
        self.solid_extents_m().map(|[a, b, c]| a * b * c)
    }
}

/// Least fraction of the object's points on the faces.
pub const PLANAR_FRACTION: f64 = 0.88;
/// Least share of the largest face's rectangle filled or hidden.
pub const RECTANGULARITY: f64 = 0.90;
/// Least narrow side of the largest face, in inlier distances `t`: a cylinder of radius `r`
/// puts `sin(acos(1 − 2t/r))` of its visible width within `±t` of a plane (the plane may sit `t`
/// behind its front), all of it for `r ≤ 2t`; at `2r = 8t` that is 87 %, under
/// [`PLANAR_FRACTION`], so a narrower face could be a pen's side.
const NARROW_FACE: f64 = 8.0;
/// Largest angle from perpendicular between two faces, degrees.
const PERPENDICULAR_DEG: f64 = 12.0;
/// Least share of the points, and least count, of every face.
const FACE_FRACTION: f64 = 0.06;
const FACE_POINTS: usize = 60;
/// Least span of a side face along the largest face's normal for that extent to be seen, m.
const SEEN_SPAN_M: f64 = 0.010;
/// At most this many points enter the fit (every n-th pixel beyond it).
const MAX_POINTS: usize = 2000;
/// At most this many of them score each RANSAC hypothesis (every n-th beyond it).
const SCORE_POINTS: usize = 300;
/// RANSAC hypotheses drawn first for each face (more when the best plane's share asks for it).
const FIRST_TRIES: usize = 40;

/// Why [`examine`] found the object not to be a box, with the figure that failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NotABox {
    /// Fewer than three faces' worth of points with depth.
    TooFewPoints(usize),
    /// The faces found (this many) hold only this fraction of the points.
    NotPlanar(usize, f64),
    /// No rectangle could be fitted to the largest face.
    NoRectangle,
    /// The largest face's hull fills only this fraction of its rectangle.
    NotRectangular(f64),
    /// The largest face's narrow side, metres, is under `NARROW_FACE` inlier distances.
    TooNarrow(f64),
}

/// Tests the object in `clean` for a box (see the module docs); `None` when it is not one.
pub fn detect(clean: &CleanMask, depth: &DepthMap, camera: &Camera) -> Option<CuboidFit> {
    examine(clean, depth, camera).ok()
}

/// [`detect`], saying why when the object is not a box.
pub fn examine(clean: &CleanMask, depth: &DepthMap, camera: &Camera) -> Result<CuboidFit, NotABox> {
    let (w, h) = clean.crop.dimensions();
    let (wu, hu) = (w as usize, h as usize);
    // Pixels with all four neighbours in the object, and depth.
    let src = clean.crop.as_raw();
    let mut pixels: Vec<(u32, u32)> = Vec::new();
    for y in 1..hu.saturating_sub(1) {
        let (up, row, down) = (
            &src[(y - 1) * wu..y * wu],
            &src[y * wu..(y + 1) * wu],
            &src[(y + 1) * wu..(y + 2) * wu],
        );
        for x in 1..wu - 1 {
            if row[x] != 0 && row[x - 1] != 0 && row[x + 1] != 0 && up[x] != 0 && down[x] != 0 {
                pixels.push((x as u32, y as u32));
            }
        }
    }
    let step = pixels.len().div_ceil(MAX_POINTS).max(1);
    let mut points = Vec::with_capacity(pixels.len() / step + 1);
    let mut zsum = 0.0;
    for &(x, y) in pixels.iter().step_by(step) {
        let (fx, fy) = (i64::from(x + clean.x0), i64::from(y + clean.y0));
        let Some(z) = depth.get(fx, fy) else { continue };
        if let Some(p) = camera.back_project(Point2::new(fx as f64, fy as f64), f64::from(z)) {
            zsum += p.z;
            points.push(p);
        }
    }
    let n = points.len();
    if n < 3 * FACE_POINTS {
        return Err(NotABox::TooFewPoints(n));
    }
    let z_mean = zsum / n as f64;
    let opts = RansacOptions {
        iterations: 256,
        inlier_m: (0.006 * z_mean).max(0.004),
        seed: 0,
    };
    let mut remaining: Vec<usize> = (0..n).collect();
    let mut faces: Vec<(Unit<Vector3<f64>>, Vec<usize>)> = Vec::new();
    while faces.len() < 3 && remaining.len() >= FACE_POINTS {
        // The hypotheses are scored on an even subsample of what is left (the share of its
        // points near a plane estimates the whole's within about 1/√SCORE_POINTS), the plane
        // then refitted to every point within the inlier distance of it, as `ransac` does.
        let step = remaining.len().div_ceil(SCORE_POINTS).max(1);
        let sub: Vec<Point3<f64>> = remaining.iter().step_by(step).map(|&i| points[i]).collect();
        // Adaptive RANSAC: enough hypotheses that an all-inlier triple of a plane holding the
        // best share `w` found is drawn with 99 % probability, `ln 0.01 / ln(1 − w³)` (35 for
        // half the points on one face), at most `opts.iterations`.
        let mut tries = opts.iterations.min(FIRST_TRIES);
        let rough = loop {
            let Some(r) = ransac(
                &sub,
                &RansacOptions {
                    iterations: tries,
                    ..opts
                },
            ) else {
                break None;
            };
            let w = r.inliers.len() as f64 / sub.len().max(1) as f64;
            let need = (0.01f64.ln() / (1.0 - w.powi(3)).max(1e-12).ln()).ceil();
            if need <= tries as f64 || tries >= opts.iterations {
                break Some(r);
            }
            tries = (need as usize).min(opts.iterations);
        };
        let Some(rough) = rough else {
            break;
        };
        let tol = opts.inlier_m;
        let near: Vec<Point3<f64>> = remaining
            .iter()
            .map(|&i| points[i])
            .filter(|p| rough.plane.distance(p).abs() <= tol)
            .collect();
        let plane = fit(&near).unwrap_or(rough.plane);
        let inliers: Vec<usize> = (0..remaining.len())
            .filter(|&k| plane.distance(&points[remaining[k]]).abs() <= tol)
            .collect();
        if inliers.len() < FACE_POINTS || (inliers.len() as f64) < FACE_FRACTION * n as f64 {
            break;
        }
        let normal = plane.oriented_towards(&Point3::origin()).normal;
        let square = faces
            .iter()
            .all(|(m, _)| m.dot(&normal).abs() <= PERPENDICULAR_DEG.to_radians().sin());
        if !square {
            break;
        }
        let on: Vec<usize> = inliers.iter().map(|&k| remaining[k]).collect();
        let mut taken = vec![false; n];
        for &i in &on {
            taken[i] = true;
        }
        remaining.retain(|&i| !taken[i]);
        faces.push((normal, on));
    }
    let on_faces: usize = faces.iter().map(|(_, f)| f.len()).sum();
    let planar_fraction = on_faces as f64 / n as f64;
    if faces.is_empty() || planar_fraction < PLANAR_FRACTION {
        return Err(NotABox::NotPlanar(faces.len(), planar_fraction));
    }
    // The largest face first.
    faces.sort_by_key(|(_, f)| std::cmp::Reverse(f.len()));
    let a0 = faces[0].0;
    let face0: Vec<Point3<f64>> = faces[0].1.iter().map(|&i| points[i]).collect();
    let rect = min_area_rectangle(&face0, &a0).ok_or(NotABox::NoRectangle)?;
    let (rect_dir, narrow) = (rect.long_dir(), rect.narrow());
    let level = a0.dot(&mean(&face0).coords);
    let rectangularity = rect.filled(&a0, level, clean, depth, camera, opts.inlier_m);
    if rectangularity < RECTANGULARITY {
        return Err(NotABox::NotRectangular(rectangularity));
    }
    if narrow < NARROW_FACE * opts.inlier_m {
        return Err(NotABox::TooNarrow(narrow));
    }
    let a1 = if faces.len() >= 2 {
        let v = faces[1].0.into_inner();
        Unit::try_new(v - a0.into_inner() * a0.dot(&v), 1e-9).ok_or(NotABox::NoRectangle)?
    } else {
        rect_dir
    };
    let a2 = Unit::new_normalize(a0.cross(&a1));
    let axes = [a0, a1, a2];
    let all: Vec<Point3<f64>> = faces
        .iter()
        .flat_map(|(_, f)| f.iter().map(|&i| points[i]))
        .collect();
    let sides: Vec<Point3<f64>> = faces[1..]
        .iter()
        .flat_map(|(_, f)| f.iter().map(|&i| points[i]))
        .collect();
    let footprint = z_mean / camera.fx.min(camera.fy);
    let centre_face0 = mean(&face0);
    let sil = silhouette_spans(clean, camera, &faces, &points, &axes);
    let mut extents_m = [None; 3];
    let mut centre = centre_face0.coords;
    for (k, axis) in axes.iter().enumerate() {
        let (lo, hi, extent) = if k == 0 {
            // Along the largest face's normal (towards the camera) the box runs from that face's
            // plane to the side faces' far end. Seen only when the side faces' points span at
            // least SEEN_SPAN_M.
            let Some((lo, hi)) = span(&sides, axis) else {
                continue;
            };
            let top = axis.dot(&centre_face0.coords);
            if hi - lo < SEEN_SPAN_M || top - lo < SEEN_SPAN_M {
                continue;
            }
            match sil[0] {
                Some((s_lo, _)) => (s_lo, top, top - s_lo),
                None => (lo, top, (top - lo) / 0.99 + 0.5 * footprint),
            }
        } else {
            let Some((lo, hi)) = span(&all, axis) else {
                continue;
            };
            match sil[k].filter(|_| faces.len() == 3) {
                Some((s_lo, s_hi)) => (s_lo, s_hi, s_hi - s_lo),
                None => (lo, hi, (hi - lo) / 0.98 + footprint),
            }
        };
        let mid = 0.5 * (lo + hi);
        centre += axis.into_inner() * (mid - axis.dot(&centre));
        extents_m[k] = Some(extent);
    }
    let unseen_extent_m = match extents_m {
        [None, Some(e1), Some(e2)] => {
            support_plane(clean, depth, camera, opts.inlier_m, MAX_POINTS)
                .and_then(|plane| extent_to_support(&plane, &Point3::from(centre), &axes, [e1, e2]))
        }
        _ => None,
    };
    Ok(CuboidFit {
        axes_cam: axes.map(|a| a.into_inner().into()),
        extents_m,
        centre_m: centre.into(),
        faces: faces.len(),
        planar_fraction,
        rectangularity,
        unseen_extent_m,
    })
}

/// Least cosine between the support's normal and an unseen first axis for the support to bound
/// its extent: cos 60°. Past that the far face runs nearly along the support, which bounds it
/// little (a small tilt of the fitted plane would move it far).
const SUPPORT_BOUNDS_COS: f64 = 0.5;
/// Least share of the sampled depth around the object on the support plane.
const SUPPORT_SHARE: f64 = 0.2;
/// Largest angle between the support's normal (towards the camera) and the ray to the object,
/// degrees: the camera sees the support from above (as `collide::hidden` takes gravity).
const SUPPORT_FROM_VIEW_DEG: f64 = 75.0;

/// The support plane under an object: the dominant plane ([`crate::plane::support`], inliers within
/// `inlier_m`) of the depth points outside its mask within a window around it (its bounding box
/// grown by its larger side on every side, at most `max_points` samples on a grid), its normal
/// towards the camera. `None` unless it holds `SUPPORT_SHARE` of the samples and faces the camera
/// within `SUPPORT_FROM_VIEW_DEG` of the ray to the object's middle.
pub fn support_plane(
    clean: &CleanMask,
    depth: &DepthMap,
    camera: &Camera,
    inlier_m: f64,
    max_points: usize,
) -> Option<crate::plane::Plane> {
    let (w, h) = clean.crop.dimensions();
    let (dw, dh) = depth.dimensions();
    let grow = i64::from(w.max(h));
    let (x0, y0) = (i64::from(clean.x0), i64::from(clean.y0));
    let (xa, xb) = (
        (x0 - grow).max(0),
        (x0 + i64::from(w) + grow).min(i64::from(dw)),
    );
    let (ya, yb) = (
        (y0 - grow).max(0),
        (y0 + i64::from(h) + grow).min(i64::from(dh)),
    );
    if xb <= xa || yb <= ya {
        return None;
    }
    let area = ((xb - xa) * (yb - ya)) as f64;
    let stride = ((area / max_points as f64).sqrt().ceil() as i64).max(1);
    let mut pts = Vec::new();
    for y in (ya..yb).step_by(stride as usize) {
        for x in (xa..xb).step_by(stride as usize) {
            if clean.contains(x, y) {
                continue;
            }
            let Some(z) = depth.get(x, y) else { continue };
            if let Some(p) = camera.back_project(Point2::new(x as f64, y as f64), f64::from(z)) {
                pts.push(p);
            }
        }
    }
    let plane = crate::plane::support(
        &pts,
        &RansacOptions {
            iterations: 256,
            inlier_m,
            seed: 0,
        },
        SUPPORT_SHARE,
        &Point3::origin(),
    )
    .ok()?
    .plane;
    let mid = camera.ray(Point2::new(
        (x0 as f64) + f64::from(w) / 2.0,
        (y0 as f64) + f64::from(h) / 2.0,
    ))?;
    (plane.normal.dot(&-mid.into_inner()) >= SUPPORT_FROM_VIEW_DEG.to_radians().cos())
        .then_some(plane)
}

/// The extent along `axes[0]` (unseen, towards the camera) of a box whose seen face's middle is
/// `centre` and whose in-plane extents along `axes[1]`, `axes[2]` are `seen`, when it rests on
/// `support` (normal towards the camera): its lowest corner on the plane. `None` when the axis
/// runs within 60° of the plane (`SUPPORT_BOUNDS_COS`) or the face lies less than
/// `SEEN_SPAN_M` above the plane at its lowest corner (the plane is not under the box).
pub fn extent_to_support(
    support: &crate::plane::Plane,
    centre: &Point3<f64>,
    axes: &[Unit<Vector3<f64>>; 3],
    seen: [f64; 2],
) -> Option<f64> {
    let n = support.normal;
    let cos = n.dot(&axes[0]);
    if cos < SUPPORT_BOUNDS_COS {
        return None;
    }
    let lowest = support.distance(centre)
        - n.dot(&axes[1]).abs() * seen[0] / 2.0
        - n.dot(&axes[2]).abs() * seen[1] / 2.0;
    (lowest >= SEEN_SPAN_M).then(|| lowest / cos)
}

/// The spans the silhouette gives: every point of the boundary polygon (every half pixel)
/// lifted onto the face its ray enters the box through (for a convex solid, the front-facing
/// plane it meets last), and the span of those points along each axis over the faces that
/// contain it.
fn silhouette_spans(
    clean: &CleanMask,
    camera: &Camera,
    faces: &[(Unit<Vector3<f64>>, Vec<usize>)],
    points: &[Point3<f64>],
    axes: &[Unit<Vector3<f64>>; 3],
) -> [Option<(f64, f64)>; 3] {
    // Each face's plane at the median of its points' offsets, not their mean: a face's inliers
    // (within the inlier distance of its plane) also take in the points of a neighbouring face
    // too small to be found, all inside the box near their common edge, and on a face seen
    // nearly edge-on a plane moved 0.4 mm inward puts the lifted silhouette's far end 3 mm out.
    let planes: Vec<(Unit<Vector3<f64>>, f64)> = faces
        .iter()
        .map(|(n, on)| {
            let mut d: Vec<f64> = on.iter().map(|&i| n.dot(&points[i].coords)).collect();
            d.sort_by(f64::total_cmp);
            (*n, d[d.len() / 2])
        })
        .collect();
    let poly = &clean.polygon;
    let mut lifted: Vec<Vec<Point3<f64>>> = vec![Vec::new(); planes.len()];
    for i in 0..poly.len() {
        let (p, r) = (poly[i], poly[(i + 1) % poly.len()]);
        let n = ((r[0] - p[0]).hypot(r[1] - p[1]) / 0.5).ceil().max(1.0) as usize;
        for k in 0..n {
            let f = k as f64 / n as f64;
            let px = Point2::new(p[0] + (r[0] - p[0]) * f, p[1] + (r[1] - p[1]) * f);
            let Some(ray) = camera.ray(px) else { continue };
            let best = planes
                .iter()
                .enumerate()
                .filter_map(|(j, (nrm, c))| {
                    let d = nrm.dot(&ray);
                    (d < -1e-6).then(|| (j, c / d))
                })
                .filter(|(_, t)| *t > 0.0)
                .max_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((j, t)) = best {
                lifted[j].push(Point3::from(ray.into_inner() * t));
            }
        }
    }
    let mut out = [None; 3];
    for (k, axis) in axes.iter().enumerate() {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (j, (nrm, _)) in planes.iter().enumerate() {
            if nrm.dot(axis).abs() > 0.5 {
                continue;
            }
            for q in &lifted[j] {
                let t = axis.dot(&q.coords);
                lo = lo.min(t);
                hi = hi.max(t);
            }
        }
        if hi > lo {
            out[k] = Some((lo, hi));
        }
    }
    out
}

fn mean(p: &[Point3<f64>]) -> Point3<f64> {
    Point3::from(p.iter().fold(Vector3::zeros(), |a, q| a + q.coords) / p.len().max(1) as f64)
}

/// The 1st and 99th percentiles of the points' projections on `axis`.
fn span(points: &[Point3<f64>], axis: &Unit<Vector3<f64>>) -> Option<(f64, f64)> {
    if points.len() < 2 {
        return None;
    }
    let mut t: Vec<f64> = points.iter().map(|p| axis.dot(&p.coords)).collect();
    t.sort_by(f64::total_cmp);
    let k = (t.len() - 1) / 100;
    Some((t[k], t[t.len() - 1 - k]))
}

/// The minimum-area rectangle around a face's points, in the face's plane.
#[derive(Debug, Clone)]
struct Rectangle {
    /// The plane's in-plane basis (3D).
    u: Unit<Vector3<f64>>,
    v: Unit<Vector3<f64>>,
    /// The points' convex hull in `(u, v)` coordinates, counter-clockwise.
    hull: Vec<[f64; 2]>,
    /// The direction of one side in `(u, v)`, and the rectangle's spans along it (`s`) and
    /// across it (`t`).
    d: [f64; 2],
    s: [f64; 2],
    t: [f64; 2],
}

/// Samples per side of the rectangle in [`Rectangle::filled`].
const FILL_SAMPLES: usize = 40;

impl Rectangle {
    /// The direction of the longer side, 3D.
    fn long_dir(&self) -> Unit<Vector3<f64>> {
        let (ls, lt) = (self.s[1] - self.s[0], self.t[1] - self.t[0]);
        let long = if ls >= lt {
            self.d
        } else {
            [-self.d[1], self.d[0]]
        };
        Unit::new_normalize(self.u.into_inner() * long[0] + self.v.into_inner() * long[1])
    }

    /// The shorter side.
    fn narrow(&self) -> f64 {
        (self.s[1] - self.s[0]).min(self.t[1] - self.t[0])
    }

    #[cfg(test)]
    fn hull_area_share(&self) -> f64 {
        polygon_area(&self.hull) / ((self.s[1] - self.s[0]) * (self.t[1] - self.t[0]))
    }

    /// The share of the rectangle that the face fills or that is hidden: a sample of it
    /// (an even grid) counts when it lies inside the face's hull, or when the camera cannot see
    /// whether the face is there: something lies in front of it (the depth at its pixel nearer
    /// by more than `tol`), its pixel is the object's but without depth (a stereo shadow), or
    /// it falls outside the image. A disc's corners show what lies behind them (the floor, the
    /// can's own side below its top), so a can's top fills π/4 whatever occludes it; a box's
    /// face cut by an occluder fills its rectangle.
    fn filled(
        &self,
        normal: &Unit<Vector3<f64>>,
        level: f64,
        clean: &CleanMask,
        depth: &DepthMap,
        camera: &Camera,
        tol: f64,
    ) -> f64 {
        let n = self.hull.len();
        let in_hull = |q: [f64; 2]| {
            (0..n).all(|i| {
                let (a, b) = (self.hull[i], self.hull[(i + 1) % n]);
                (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0]) >= 0.0
            })
        };
        let (w, h) = (i64::from(depth.width()), i64::from(depth.height()));
        let perp = [-self.d[1], self.d[0]];
        let mut hit = 0usize;
        for i in 0..FILL_SAMPLES {
            for j in 0..FILL_SAMPLES {
                let fs = (i as f64 + 0.5) / FILL_SAMPLES as f64;
                let ft = (j as f64 + 0.5) / FILL_SAMPLES as f64;
                let s = self.s[0] + (self.s[1] - self.s[0]) * fs;
                let t = self.t[0] + (self.t[1] - self.t[0]) * ft;
                let q = [s * self.d[0] + t * perp[0], s * self.d[1] + t * perp[1]];
                if in_hull(q) {
                    hit += 1;
                    continue;
                }
                let p = Point3::from(
                    self.u.into_inner() * q[0]
                        + self.v.into_inner() * q[1]
                        + normal.into_inner() * level,
                );
                let Some(px) = camera.project(&p) else {
                    continue;
                };
                let (x, y) = (px.x.round() as i64, px.y.round() as i64);
                let hidden = if x < 0 || y < 0 || x >= w || y >= h {
                    true
                } else {
                    match depth.get(x, y) {
                        Some(z) => f64::from(z) < p.z - tol,
                        None => clean.contains(x, y),
                    }
                };
                hit += usize::from(hidden);
            }
        }
        hit as f64 / (FILL_SAMPLES * FILL_SAMPLES) as f64
    }
}

/// The minimum-area rectangle around the points projected on the plane of normal `normal`
/// (rotating calipers over their convex hull).
fn min_area_rectangle(points: &[Point3<f64>], normal: &Unit<Vector3<f64>>) -> Option<Rectangle> {
    let helper = if normal.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let u = Unit::new_normalize(normal.cross(&helper));
    let v = Unit::new_normalize(normal.cross(&u));
    let flat: Vec<[f64; 2]> = points
        .iter()
        .map(|p| [u.dot(&p.coords), v.dot(&p.coords)])
        .collect();
    let hull = convex_hull(flat);
    if hull.len() < 3 {
        return None;
    }
    // (area, side direction, span along it, span across it)
    type Candidate = (f64, [f64; 2], [f64; 2], [f64; 2]);
    let mut best: Option<Candidate> = None;
    for i in 0..hull.len() {
        let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
        let e = [b[0] - a[0], b[1] - a[1]];
        let len = e[0].hypot(e[1]);
        if len < 1e-12 {
            continue;
        }
        let d = [e[0] / len, e[1] / len];
        let (mut s0, mut s1, mut t0, mut t1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for p in &hull {
            let s = p[0] * d[0] + p[1] * d[1];
            let t = -p[0] * d[1] + p[1] * d[0];
            s0 = s0.min(s);
            s1 = s1.max(s);
            t0 = t0.min(t);
            t1 = t1.max(t);
        }
        let r = (s1 - s0) * (t1 - t0);
        if best.is_none_or(|b| r < b.0) {
            best = Some((r, d, [s0, s1], [t0, t1]));
        }
    }
    let (rect, d, s, t) = best?;
    if rect <= 0.0 {
        return None;
    }
    Some(Rectangle {
        u,
        v,
        hull,
        d,
        s,
        t,
    })
}

/// Andrew's monotone chain; counter-clockwise, no collinear points.
fn convex_hull(mut p: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull
}

#[cfg(test)]
fn polygon_area(p: &[[f64; 2]]) -> f64 {
    let n = p.len();
    (0..n)
        .map(|i| {
            let (a, b) = (p[i], p[(i + 1) % n]);
            a[0] * b[1] - a[1] * b[0]
        })
        .sum::<f64>()
        .abs()
        / 2.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_and_rectangle_of_a_square_and_a_disc() {
        let n = Unit::new_normalize(Vector3::z());
        let mut sq = Vec::new();
        let mut disc = Vec::new();
        for i in 0..=40 {
            for j in 0..=40 {
                let (x, y) = (i as f64 / 40.0 - 0.5, j as f64 / 40.0 - 0.5);
                // A rotated square.
                let (c, s) = (0.5f64.cos(), 0.5f64.sin());
                sq.push(Point3::new(c * x - s * y, s * x + c * y, 1.0));
                if x * x + y * y <= 0.25 {
                    disc.push(Point3::new(x, y, 1.0));
                }
            }
        }
        let r = min_area_rectangle(&sq, &n).unwrap();
        let (r_sq, side) = (r.hull_area_share(), r.narrow());
        let r_disc = min_area_rectangle(&disc, &n).unwrap().hull_area_share();
        assert!((side - 1.0).abs() < 1e-9, "{side}");
        assert!(r_sq > 0.999, "{r_sq}");
        assert!(
            (r_disc - std::f64::consts::FRAC_PI_4).abs() < 0.02,
            "{r_disc}"
        );
    }
}
