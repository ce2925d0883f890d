//! The prompt-independent part of the RGB-D segmenter: back-projection, normals, support planes,
//! barriers and the partition of the frame into surface segments.

use std::collections::VecDeque;

use nalgebra::{Point2, Point3};

use super::RgbdOptions;
use crate::camera::Camera;
use crate::io::DepthMap;
use crate::plane::{Plane, RansacOptions, ransac};

/// Label of a pixel that belongs to nothing (missing depth far from any surface).
pub const NONE: u32 = 0;
/// Label of the support (the planes fitted and kept as floor, walls, table).
pub const SUPPORT: u32 = 1;

/// Why a pixel is not inside a segment's core (before the geodesic fill gives it to one).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Barrier {
    /// A surface pixel: inside a segment.
    None = 0,
    /// No depth.
    Missing = 1,
    /// A depth discontinuity (or a surface so steep it is one).
    Jump = 2,
    /// A concave crease: two surfaces meeting at an inward angle.
    Crease = 3,
    /// A support plane's pixel.
    Support = 4,
}

/// A fitted plane and whether it was kept as support.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneInfo {
    /// The plane, normal towards the camera.
    pub plane: Plane,
    /// Pixels on it (distance and normal agreeing).
    pub pixels: usize,
    /// Share of its outline's decided neighbours that lie behind it (drops): an object's face
    /// ends in drops, a support surface in things standing on it.
    pub behind_share: f64,
    /// Kept as support.
    pub support: bool,
}

/// Everything about a frame that does not depend on the prompts.
#[derive(Debug, Clone)]
pub struct Analysis {
    /// Width, px.
    pub w: usize,
    /// Height, px.
    pub h: usize,
    /// Per pixel: `NONE`, `SUPPORT`, or a segment id ≥ 2 (after the geodesic fill).
    pub label: Vec<u32>,
    /// Per pixel: the barrier class before the fill.
    pub barrier: Vec<Barrier>,
    /// Pixels per label (index = label).
    pub area: Vec<usize>,
    /// Per pixel: unit normal towards the camera (zero where there is none).
    pub normal: Vec<[f32; 3]>,
    /// Per pixel: depth, metres (0 = missing).
    pub z: Vec<f32>,
    /// The planes tried, in the order they were found.
    pub planes: Vec<PlaneInfo>,
}

/// Normalised ray coordinates `(x/z, y/z)` of every pixel, interpolated bilinearly from the
/// camera's exact undistortion on a grid every `STEP` px (the distortion is smooth: the error is
/// far below a pixel's footprint).
fn rays(camera: &Camera, w: usize, h: usize) -> Vec<[f32; 2]> {
    const STEP: usize = 8;
    let (gw, gh) = (w.div_ceil(STEP) + 1, h.div_ceil(STEP) + 1);
    let pinhole = |x: f64, y: f64| {
        [
            ((x - camera.cx) / camera.fx) as f32,
            ((y - camera.cy) / camera.fy) as f32,
        ]
    };
    let mut grid = vec![[0f32; 2]; gw * gh];
    for gy in 0..gh {
        for gx in 0..gw {
            let (x, y) = ((gx * STEP) as f64, (gy * STEP) as f64);
            grid[gy * gw + gx] = camera
                .pixel_to_normalized(Point2::new(x, y))
                .map_or_else(|| pinhole(x, y), |(a, b)| [a as f32, b as f32]);
        }
    }
    let mut out = vec![[0f32; 2]; w * h];
    for y in 0..h {
        let (gy, fy) = (y / STEP, (y % STEP) as f32 / STEP as f32);
        for x in 0..w {
            let (gx, fx) = (x / STEP, (x % STEP) as f32 / STEP as f32);
            let g = |i: usize, j: usize| grid[(gy + j) * gw + gx + i];
            let (a, b, c, d) = (g(0, 0), g(1, 0), g(0, 1), g(1, 1));
            let mut r = [0f32; 2];
            for k in 0..2 {
                let top = a[k] + (b[k] - a[k]) * fx;
                let bot = c[k] + (d[k] - c[k]) * fx;
                r[k] = top + (bot - top) * fy;
            }
            out[y * w + x] = r;
        }
    }
    out
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn norm(a: [f32; 3]) -> f32 {
    dot(a, a).sqrt()
}

/// Analyses a frame (see the module docs and [`super::RgbdSegmenter`]).
pub fn analyse(depth: &DepthMap, camera: &Camera, o: &RgbdOptions) -> Analysis {
    let (w, h) = depth.dimensions();
    let (w, h) = (w as usize, h as usize);
    let n = w * h;
    let t0 = std::time::Instant::now();
    let dbg = std::env::var_os("GIRTH_RGBD_DEBUG").is_some();
    let lap = |what: &str| {
        if dbg {
            eprintln!("rgbd {what}: {:.1} ms", t0.elapsed().as_secs_f64() * 1e3);
        }
    };
    let ray = rays(camera, w, h);
    lap("rays");
    let mut z = vec![0f32; n];
    let mut pts = vec![[0f32; 3]; n];
    for y in 0..h {
        for x in 0..w {
            let k = y * w + x;
            if let Some(d) = depth.get(x as i64, y as i64) {
                z[k] = d;
                pts[k] = [ray[k][0] * d, ray[k][1] * d, d];
            }
        }
    }
    // Box-filtered points (integral images over the valid pixels).
    let hw = o.smooth_px as usize;
    let (iw, ih) = (w + 1, h + 1);
    let mut integ = vec![[0f64; 4]; iw * ih];
    for y in 0..h {
        let mut row = [0f64; 4];
        for x in 0..w {
            let k = y * w + x;
            if z[k] > 0.0 {
                for c in 0..3 {
                    row[c] += f64::from(pts[k][c]);
                }
                row[3] += 1.0;
            }
            let above = integ[y * iw + x + 1];
            let cell = &mut integ[(y + 1) * iw + x + 1];
            for c in 0..4 {
                cell[c] = above[c] + row[c];
            }
        }
    }
    let min_count = ((2 * hw + 1) * (2 * hw + 1) / 3).max(1) as f64;
    let mut smooth = vec![[f32::NAN; 3]; n];
    for y in 0..h {
        let (y0, y1) = (y.saturating_sub(hw), (y + hw + 1).min(h));
        for x in 0..w {
            if z[y * w + x] == 0.0 {
                continue;
            }
            let (x0, x1) = (x.saturating_sub(hw), (x + hw + 1).min(w));
            let (a, b, c, d) = (
                integ[y1 * iw + x1],
                integ[y0 * iw + x1],
                integ[y1 * iw + x0],
                integ[y0 * iw + x0],
            );
            let cnt = a[3] - b[3] - c[3] + d[3];
            if cnt < min_count {
                continue;
            }
            let mut s = [0f32; 3];
            for i in 0..3 {
                s[i] = ((a[i] - b[i] - c[i] + d[i]) / cnt) as f32;
            }
            smooth[y * w + x] = s;
        }
    }
    lap("smooth");
    // Normals from central differences of the smoothed points, towards the camera.
    let r = o.normal_px as usize;
    let mut normal = vec![[0f32; 3]; n];
    let ok = |p: [f32; 3]| !p[0].is_nan();
    for y in r..h.saturating_sub(r) {
        for x in r..w.saturating_sub(r) {
            let k = y * w + x;
            let (l, rt, up, dn) = (
                smooth[k - r],
                smooth[k + r],
                smooth[k - r * w],
                smooth[k + r * w],
            );
            if !(ok(smooth[k]) && ok(l) && ok(rt) && ok(up) && ok(dn)) {
                continue;
            }
            let mut nv = cross(sub(rt, l), sub(dn, up));
            let len = norm(nv);
            if len.is_nan() || len <= 0.0 {
                continue;
            }
            if dot(nv, smooth[k]) > 0.0 {
                nv = [-nv[0], -nv[1], -nv[2]];
            }
            normal[k] = [nv[0] / len, nv[1] / len, nv[2] / len];
        }
    }
    let has_n = |k: usize| normal[k][2] != 0.0 || normal[k][0] != 0.0 || normal[k][1] != 0.0;
    // Barriers: missing depth, jumps between 4-neighbours, steep spans and concave creases.
    let mut barrier = vec![Barrier::None; n];
    for k in 0..n {
        if z[k] == 0.0 {
            barrier[k] = Barrier::Missing;
        }
    }
    let jump =
        |a: f32, b: f32| f64::from((a - b).abs()) > o.jump_m.max(o.jump_rel * f64::from(a.min(b)));
    for y in 0..h {
        for x in 0..w {
            let k = y * w + x;
            if z[k] == 0.0 {
                continue;
            }
            if x + 1 < w && z[k + 1] > 0.0 && jump(z[k], z[k + 1]) {
                barrier[k] = Barrier::Jump;
                barrier[k + 1] = Barrier::Jump;
            }
            if y + 1 < h && z[k + w] > 0.0 && jump(z[k], z[k + w]) {
                barrier[k] = Barrier::Jump;
                barrier[k + w] = Barrier::Jump;
            }
        }
    }
    let fpx = camera.fx.max(camera.fy) as f32;
    let tau = o.crease_concavity as f32;
    for y in r..h.saturating_sub(r) {
        for x in r..w.saturating_sub(r) {
            let k = y * w + x;
            if barrier[k] != Barrier::None || !has_n(k) {
                continue;
            }
            let footprint = 2.0 * r as f32 * z[k] / fpx;
            for (a, b) in [(k - r, k + r), (k - r * w, k + r * w)] {
                if !(has_n(a) && has_n(b)) {
                    continue;
                }
                let d = sub(smooth[b], smooth[a]);
                let dl = norm(d);
                if dl > o.steep_ratio as f32 * footprint {
                    barrier[k] = Barrier::Jump;
                    break;
                }
                if dl > 0.0 && dot(sub(normal[b], normal[a]), d) / dl < -tau {
                    barrier[k] = Barrier::Crease;
                    break;
                }
            }
        }
    }
    lap("barriers");
    // Support planes.
    let planes = support_planes(&z, &pts, &normal, w, h, o, &mut barrier);
    lap("planes");
    // Segments: connected cores.
    let mut label = vec![NONE; n];
    for k in 0..n {
        if barrier[k] == Barrier::Support {
            label[k] = SUPPORT;
        }
    }
    let mut area = vec![0usize, 0usize];
    let mut next = 2u32;
    let mut stack = Vec::new();
    let mut members = Vec::new();
    for s in 0..n {
        if label[s] != NONE || barrier[s] != Barrier::None {
            continue;
        }
        members.clear();
        label[s] = next;
        stack.push(s);
        while let Some(k) = stack.pop() {
            members.push(k);
            let (x, y) = (k % w, k / w);
            let mut visit = |q: usize| {
                if label[q] == NONE && barrier[q] == Barrier::None {
                    label[q] = next;
                    stack.push(q);
                }
            };
            if x > 0 {
                visit(k - 1);
            }
            if x + 1 < w {
                visit(k + 1);
            }
            if y > 0 {
                visit(k - w);
            }
            if y + 1 < h {
                visit(k + w);
            }
        }
        if members.len() < o.min_segment_px {
            // Too small to be an object: its pixels go to their neighbours in the fill.
            for &k in &members {
                label[k] = u32::MAX;
            }
        } else {
            area.push(members.len());
            next += 1;
        }
    }
    for l in &mut label {
        if *l == u32::MAX {
            *l = NONE;
        }
    }
    // Geodesic fill: barrier and missing pixels go to the nearest labelled pixel.
    let mut dist = vec![u16::MAX; n];
    let mut queue = VecDeque::new();
    for k in 0..n {
        if label[k] != NONE {
            dist[k] = 0;
            queue.push_back(k);
        }
    }
    let max_fill = o.fill_px.min(u32::from(u16::MAX - 1)) as u16;
    while let Some(k) = queue.pop_front() {
        let dk = dist[k];
        if dk >= max_fill {
            continue;
        }
        let (x, y) = (k % w, k / w);
        let mut visit = |q: usize| {
            if dist[q] == u16::MAX {
                dist[q] = dk + 1;
                label[q] = label[k];
                queue.push_back(q);
            }
        };
        if x > 0 {
            visit(k - 1);
        }
        if x + 1 < w {
            visit(k + 1);
        }
        if y > 0 {
            visit(k - w);
        }
        if y + 1 < h {
            visit(k + w);
        }
    }
    lap("fill");
    for a in area.iter_mut() {
        *a = 0;
    }
    for &l in &label {
        area[l as usize] += 1;
    }
    Analysis {
        w,
        h,
        label,
        barrier,
        area,
        normal,
        z,
        planes,
    }
}

/// Sequential RANSAC on a subsample of the points; each plane's pixels (near it, normals
/// agreeing) become support when its outline mostly meets things in front of it rather than
/// drops behind it.
fn support_planes(
    z: &[f32],
    pts: &[[f32; 3]],
    normal: &[[f32; 3]],
    w: usize,
    h: usize,
    o: &RgbdOptions,
    barrier: &mut [Barrier],
) -> Vec<PlaneInfo> {
    let n = w * h;
    let step = o.ransac_step_px.max(1) as usize;
    let mut sample: Vec<usize> = Vec::new();
    for y in (0..h).step_by(step) {
        for x in (0..w).step_by(step) {
            let k = y * w + x;
            if z[k] > 0.0 && normal[k][2] != 0.0 {
                sample.push(k);
            }
        }
    }
    let total_valid = z.iter().filter(|v| **v > 0.0).count().max(1);
    let tol = |zk: f32| {
        o.plane_tol_m
            .max(3.0 * o.noise_per_m * f64::from(zk).powi(2))
    };
    let cos_n = o.plane_normal_deg.to_radians().cos() as f32;
    let mut planes = Vec::new();
    let mut on_plane = vec![false; n];
    for round in 0..o.max_planes {
        if sample.len() < 3 {
            break;
        }
        let p3: Vec<Point3<f64>> = sample
            .iter()
            .map(|&k| {
                Point3::new(
                    f64::from(pts[k][0]),
                    f64::from(pts[k][1]),
                    f64::from(pts[k][2]),
                )
            })
            .collect();
        let Some(fit) = ransac(
            &p3,
            &RansacOptions {
                iterations: o.ransac_iterations,
                inlier_m: o.plane_tol_m,
                seed: round as u64,
            },
        ) else {
            break;
        };
        if (fit.inliers.len() as f64) < o.min_plane_share * sample.len() as f64 {
            break;
        }
        let plane = fit.plane.oriented_towards(&Point3::origin());
        let pn = plane.normal.into_inner();
        let pnf = [pn.x as f32, pn.y as f32, pn.z as f32];
        let dist = |k: usize| {
            plane.distance(&Point3::new(
                f64::from(pts[k][0]),
                f64::from(pts[k][1]),
                f64::from(pts[k][2]),
            ))
        };
        // Its pixels.
        let mut count = 0usize;
        for k in 0..n {
            on_plane[k] = z[k] > 0.0
                && barrier[k] != Barrier::Support
                && dist(k).abs() <= tol(z[k])
                && (normal[k][2] == 0.0 || dot(normal[k], pnf).abs() >= cos_n);
            count += usize::from(on_plane[k]);
        }
        // Scattered pixels near the plane are noise, not a surface on it.
        drop_small(&mut on_plane, w, h, o.min_plane_patch_px, &mut count);
        // Its outline: look a few pixels beyond each edge pixel for a surface in front of or
        // behind the plane.
        let (mut behind, mut front) = (0usize, 0usize);
        let mut dbgimg = std::env::var("GIRTH_RGBD_DUMP").ok().map(|d| {
            (
                d,
                image::RgbImage::from_fn(w as u32, h as u32, |x, y| {
                    let k = y as usize * w + x as usize;
                    let v = if on_plane[k] {
                        200
                    } else if z[k] > 0.0 {
                        60
                    } else {
                        0
                    };
                    image::Rgb([v, v, v])
                }),
            )
        });
        for y in 1..h - 1 {
            for x in 1..w - 1 {
                let k = y * w + x;
                if !on_plane[k] {
                    continue;
                }
                for (dx, dy) in [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)] {
                    let q = (k as i64 + dx + dy * w as i64) as usize;
                    if on_plane[q] {
                        continue;
                    }
                    for s in 2..=o.outline_look_px as i64 {
                        let (qx, qy) = (x as i64 + dx * s, y as i64 + dy * s);
                        if qx < 0 || qy < 0 || qx >= w as i64 || qy >= h as i64 {
                            break;
                        }
                        let q = qy as usize * w + qx as usize;
                        if z[q] == 0.0 || on_plane[q] || barrier[q] == Barrier::Support {
                            continue;
                        }
                        let d = dist(q);
                        if d.abs() <= o.outline_step_m && s < o.outline_look_px as i64 {
                            continue;
                        }
                        if d < -o.outline_step_m {
                            behind += 1;
                        } else if d > o.outline_step_m {
                            front += 1;
                        }
                        if let Some((_, img)) = dbgimg.as_mut() {
                            let c = if d < -o.outline_step_m {
                                [255, 0, 0]
                            } else if d > o.outline_step_m {
                                [0, 255, 0]
                            } else {
                                [0, 0, 255]
                            };
                            img.put_pixel(x as u32, y as u32, image::Rgb(c));
                        }
                        break;
                    }
                }
            }
        }
        let behind_share = if behind + front == 0 {
            0.0
        } else {
            behind as f64 / (behind + front) as f64
        };
        if let Some((d, img)) = dbgimg {
            let _ = img.save(format!("{d}/plane{round}.png"));
        }
        let touches_border = (0..w).any(|x| on_plane[x] || on_plane[(h - 1) * w + x])
            || (0..h).any(|y| on_plane[y * w] || on_plane[y * w + w - 1]);
        let steep_to_first = planes
            .iter()
            .find(|p: &&PlaneInfo| p.support)
            .is_some_and(|p| p.plane.normal.dot(&plane.normal).abs() < 0.5);
        let support = (count as f64) >= o.min_support_share * total_valid as f64
            && (behind_share <= o.max_behind_share
                || (touches_border && steep_to_first && behind_share <= o.max_behind_share_border));
        if support {
            for k in 0..n {
                if on_plane[k] {
                    barrier[k] = Barrier::Support;
                }
            }
        }
        planes.push(PlaneInfo {
            plane,
            pixels: count,
            behind_share,
            support,
        });
        let inl: std::collections::HashSet<usize> = fit.inliers.iter().copied().collect();
        sample = sample
            .iter()
            .enumerate()
            .filter(|(i, _)| !inl.contains(i))
            .map(|(_, &k)| k)
            .collect();
    }
    planes
}

/// Clears the 4-connected components of `on` smaller than `min` px (updating `count`).
fn drop_small(on: &mut [bool], w: usize, h: usize, min: usize, count: &mut usize) {
    let n = w * h;
    let mut seen = vec![false; n];
    let mut stack = Vec::new();
    let mut members = Vec::new();
    for s in 0..n {
        if !on[s] || seen[s] {
            continue;
        }
        members.clear();
        seen[s] = true;
        stack.push(s);
        while let Some(k) = stack.pop() {
            members.push(k);
            let (x, y) = (k % w, k / w);
            for (ok, q) in [
                (x > 0, k.wrapping_sub(1)),
                (x + 1 < w, k + 1),
                (y > 0, k.wrapping_sub(w)),
                (y + 1 < h, k + w),
            ] {
                if ok && on[q] && !seen[q] {
                    seen[q] = true;
                    stack.push(q);
                }
            }
        }
        if members.len() < min {
            for &k in &members {
                on[k] = false;
            }
            *count -= members.len();
        }
    }
}
