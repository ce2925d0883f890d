//! Whether the object can be lifted straight up past what the camera sees around it.
//!
//! The hold test lifts the held object [`LIFT_M`] against gravity (the hold protocol's lift,
//! `sim::HoldParams::lift_m`) with its neighbours fixed. A neighbour that reaches over the
//! object along gravity (lying on its flank, or leaning over it) is in the way: the lift drags
//! the object against it and the pads slip. A camera looking down at a slant may see both
//! whole (the object reads fully visible), so the occluded outline
//! ([`super::pads::side_resting`]) does not find it.
//!
//! [`lift_path`] asks every seen point outside the target's mask near the object whether it
//! lies over the measured solid along gravity: its projection along gravity falls inside the
//! solid's footprint (the solid's surface samples, [`revolution_samples`], binned in
//! [`LIFT_CELL_M`] cells across gravity; the point's cell and its eight neighbours all hold
//! samples), and it lies at most the lift's height above the solid's top there (and not more
//! than [`LIFT_BELOW_M`] below it, where it would be under the solid's overhang). Lifted
//! straight up, the object runs into such a point. The container's walls and floor are left
//! out ([`LIFT_CONTAINER_M`]): the lift runs along them.
//!
//! On the eleven fit seeds (README, "Grasps that hold"), the top-1s of 10 objects with at least
//! [`LIFT_PIN_MIN_POINTS`] such points (every [`LIFT_STRIDE_PX`]-th pixel each way): 7 dropped,
//! 3 held. The planner asks it last, of an object's first grasp that its other gates pass.

use image::GrayImage;
use nalgebra::{Point3, Unit, Vector3};

use crate::camera::{Camera, with_pixel_rays};
use crate::container::ContainerBox;
use crate::io::DepthMap;
use crate::math::across;
use crate::measure::{Profile, ShapeModel};

/// The hold protocol's lift against gravity, metres (`sim::HoldParams::lift_m`'s default; a
/// test holds the two equal).
pub const LIFT_M: f64 = 0.10;

/// The fewest seen points over the solid ([`LiftPath::blocked`], every [`LIFT_STRIDE_PX`]-th
/// pixel each way) that pin it: fitted on the eleven fit seeds' top-1s (README, "Grasps that
/// hold"; counting every pixel, at 5 points 8 drops and 6 holds were refused, at 10 7 drops and
/// 2 holds, at 20 6 and 2), above a few stray pixels at the mask's edge: 3, about 12 pixels.
pub const LIFT_PIN_MIN_POINTS: usize = 3;

/// The seen points are taken every this many pixels along each image axis (one of each 2 × 2
/// block): a neighbour leaning over the object covers hundreds of pixels, and the whole window
/// (the solid and its lifted copy, 300 × 800 px for a lying wine bottle) costs 20 ms.
pub const LIFT_STRIDE_PX: usize = 2;

/// Pixels round the target's mask left out (its edge's mixed depths), px.
pub const LIFT_MASK_MARGIN_PX: i64 = 2;

/// The cell of the footprint grid [`lift_path`] builds, metres.
pub const LIFT_CELL_M: f64 = 0.002;

/// How far below the solid's surface a seen point may lie and still count as over it (the
/// depth's noise), metres: deeper, it is under the solid's overhang, not over it.
pub const LIFT_BELOW_M: f64 = 0.003;

/// Seen points this near a container box are the container's (left out), metres: the depth's
/// noise at 0.8 m, twice.
pub const LIFT_CONTAINER_M: f64 = 0.005;

/// The distance from `p` to the box, metres (0 inside).
fn box_distance(b: &ContainerBox, p: &Point3<f64>) -> f64 {
    let l = b.pose.inverse_transform_point(p);
    let d = Vector3::new(
        (l.x.abs() - b.half_extents_m[0]).max(0.0),
        (l.y.abs() - b.half_extents_m[1]).max(0.0),
        (l.z.abs() - b.half_extents_m[2]).max(0.0),
    );
    d.norm()
}

/// How far past its outermost valid section the solid is carried towards an end, in that
/// section's diameters: a flat end's last section lies within about half a segment of it, but
/// past a bottle's shoulder the end is a neck, far narrower than the section.
pub const LIFT_END_REACH: f64 = 0.3;

/// What the lift path met ([`lift_path`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LiftPath {
    /// Seen points outside the target that lie over the measured solid along gravity, within
    /// the lift's height above its surface there: the lift passes through them.
    pub blocked: usize,
}

/// Surface samples of a solid of revolution's whole measured length, for the footprint grid:
/// circles every [`LIFT_CELL_M`] along the axis through the valid sections (centre and
/// diameter interpolated between them), carried out to the ends' points with the end
/// section's diameter, each circle sampled every [`LIFT_CELL_M`]. Empty for other shapes or
/// fewer than two sections.
pub fn revolution_samples(profile: &Profile) -> Vec<Point3<f64>> {
    if !matches!(profile.shape, ShapeModel::Revolution | ShapeModel::Rod) {
        return Vec::new();
    }
    let secs = profile.sections();
    if secs.len() < 2 {
        return Vec::new();
    }
    let Some(axis) = Unit::try_new(secs[secs.len() - 1].0 - secs[0].0, 1e-9) else {
        return Vec::new();
    };
    let mut secs = secs;
    secs.sort_by(|a, b| a.0.coords.dot(&axis).total_cmp(&b.0.coords.dot(&axis)));
    // The ends, on the axis line through the nearest section, with its diameter.
    let (first, last) = (secs[0], secs[secs.len() - 1]);
    for e in &profile.ends {
        let q = Point3::from(e.point_m);
        if !q.coords.iter().all(|v| v.is_finite()) {
            continue;
        }
        let s = (q - first.0).dot(&axis);
        if s < 0.0 {
            let s = s.max(-LIFT_END_REACH * first.1);
            secs.insert(0, (first.0 + axis.into_inner() * s, first.1));
        } else {
            let s = (q - last.0).dot(&axis).min(LIFT_END_REACH * last.1);
            if s > 0.0 {
                secs.push((last.0 + axis.into_inner() * s, last.1));
            }
        }
    }
    let (e1, e2) = across(&axis);
    let mut out = Vec::new();
    for w in secs.windows(2) {
        let ((c0, d0), (c1, d1)) = (w[0], w[1]);
        let len = (c1 - c0).norm();
        let n = (len / LIFT_CELL_M).ceil().max(1.0) as usize;
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let c = c0 + (c1 - c0) * t;
            let r = (d0 + (d1 - d0) * t) / 2.0;
            let m = ((std::f64::consts::TAU * r / LIFT_CELL_M).ceil() as usize).clamp(24, 10_000);
            for j in 0..m {
                let a = j as f64 / m as f64 * std::f64::consts::TAU;
                out.push(c + (e1 * a.cos() + e2 * a.sin()) * r);
            }
        }
    }
    out
}

/// What the lift of `solid` (surface samples, [`revolution_samples`]) meets in `depth`,
/// outside `target` and the `container`, over `lift_m` against `gravity` (see the module docs).
pub fn lift_path(
    solid: &[Point3<f64>],
    depth: &DepthMap,
    camera: &Camera,
    gravity: &Unit<Vector3<f64>>,
    target: &GrayImage,
    container: &[ContainerBox],
    lift_m: f64,
) -> LiftPath {
    let mut out = LiftPath::default();
    if solid.is_empty() || lift_m <= 0.0 {
        return out;
    }
    let g = gravity.into_inner();
    let (e1, e2) = across(&g);
    let cell = |p: &Point3<f64>| {
        (
            (p.coords.dot(&e1) / LIFT_CELL_M).floor() as i64,
            (p.coords.dot(&e2) / LIFT_CELL_M).floor() as i64,
        )
    };
    let height = |p: &Point3<f64>| -p.coords.dot(&g);
    // The footprint grid: each cell's highest sample (NaN: none), over the cells' range.
    let cells: Vec<(i64, i64)> = solid.iter().map(cell).collect();
    let (ci0, cj0, ci1, cj1) = cells.iter().fold(
        (i64::MAX, i64::MAX, i64::MIN, i64::MIN),
        |(a, b, c, d), &(i, j)| (a.min(i), b.min(j), c.max(i), d.max(j)),
    );
    let gw = (ci1 - ci0 + 1) as usize;
    let gh = (cj1 - cj0 + 1) as usize;
    let mut grid = vec![f64::NAN; gw * gh];
    let mut hi = f64::NEG_INFINITY;
    for (p, &(i, j)) in solid.iter().zip(&cells) {
        let hp = height(p);
        let e = &mut grid[(j - cj0) as usize * gw + (i - ci0) as usize];
        if e.is_nan() || hp > *e {
            *e = hp;
        }
        hi = hi.max(hp);
    }
    // The lowest of the cells' tops: a point lower than that less the noise lies under the
    // solid wherever it projects (the floor round a lying solid, mostly).
    let min_top = grid
        .iter()
        .copied()
        .filter(|t| !t.is_nan())
        .fold(f64::INFINITY, f64::min);
    let top_of = |i: i64, j: i64| -> f64 {
        if i < ci0 || j < cj0 || i > ci1 || j > cj1 {
            return f64::NAN;
        }
        grid[(j - cj0) as usize * gw + (i - ci0) as usize]
    };
    // The window of the image the solid and its lifted copy project into (every fourth sample:
    // they lie 2 mm apart, under 2 px at 0.5 m, and the window is grown by 3 px).
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for p in solid.iter().step_by(4) {
        for q in [*p, p - g * lift_m] {
            if let Some(px) = camera.project(&q) {
                x0 = x0.min(px.x);
                y0 = y0.min(px.y);
                x1 = x1.max(px.x);
                y1 = y1.max(px.y);
            }
        }
    }
    if x0 > x1 {
        return out;
    }
    let (w, h) = (target.width() as i64, target.height() as i64);
    let xa = (x0.floor() as i64 - 3).max(0);
    let ya = (y0.floor() as i64 - 3).max(0);
    let xb = (x1.ceil() as i64 + 3).min(w - 1);
    let yb = (y1.ceil() as i64 + 3).min(h - 1);
    if xa > xb || ya > yb {
        return out;
    }
    let m = LIFT_MASK_MARGIN_PX;
    // The target's mask grown by `m`: asked last, of the few points that pass the rest.
    let near_target = |x: i64, y: i64| {
        (-m..=m).any(|dy| {
            (-m..=m).any(|dx| {
                let (u, v) = (x + dx, y + dy);
                u >= 0 && v >= 0 && u < w && v < h && target.get_pixel(u as u32, v as u32)[0] > 0
            })
        })
    };
    with_pixel_rays(camera, (depth.width(), depth.height()), |rays| {
        for y in (ya..=yb).step_by(LIFT_STRIDE_PX) {
            for x in (xa..=xb).step_by(LIFT_STRIDE_PX) {
                let Some(z) = depth.get(x, y).map(f64::from) else {
                    continue;
                };
                if !(z.is_finite() && z > 0.0) {
                    continue;
                }
                let Some((a, b)) = rays.at_pixel(x, y) else {
                    continue;
                };
                let p = Point3::new(a * z, b * z, z);
                let hp = height(&p);
                // Below the solid's lowest sample or above its top by more than the lift: over
                // no part of it within reach.
                if hp < min_top - LIFT_BELOW_M || hp > hi + lift_m {
                    continue;
                }
                let (ci, cj) = cell(&p);
                // Inside the footprint (the cell and its eight neighbours hold samples) and the
                // solid's top there.
                let mut local = f64::NEG_INFINITY;
                let mut inside = true;
                'cells: for dj in -1..=1 {
                    for di in -1..=1 {
                        let t = top_of(ci + di, cj + dj);
                        if t.is_nan() {
                            inside = false;
                            break 'cells;
                        }
                        local = local.max(t);
                    }
                }
                if !inside {
                    continue;
                }
                // The container's walls and floor (the lift runs along them, not into them), and
                // the target itself.
                if container
                    .iter()
                    .any(|b| box_distance(b, &p) <= LIFT_CONTAINER_M)
                    || near_target(x, y)
                {
                    continue;
                }
                let above = hp - local;
                if above >= -LIFT_BELOW_M && above <= lift_m {
                    out.blocked += 1;
                }
            }
        }
    });
    out
}
