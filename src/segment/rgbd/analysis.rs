//! The prompt-independent part of the RGB-D segmenter: back-projection, normals, support planes,
//! barriers and the partition of the frame into surface segments.

use std::collections::VecDeque;

use nalgebra::{Point2, Point3};
use rayon::prelude::*;

use super::RgbdOptions;
use crate::camera::Camera;
use crate::io::DepthMap;
use crate::plane::{Plane, PlaneFit};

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
    /// Per sample of the analysis grid (`grid_w` wide, one sample per `grid_px` × `grid_px`
    /// block): unit normal towards the camera (zero where there is none); see
    /// [`Analysis::normal_at`].
    pub normal: Vec<[f32; 3]>,
    /// The analysis grid's block size, px (1: full resolution).
    pub grid_px: usize,
    /// The analysis grid's width, samples.
    pub grid_w: usize,
    /// Per pixel: depth, metres (0 = missing).
    pub z: Vec<f32>,
    /// The planes tried, in the order they were found.
    pub planes: Vec<PlaneInfo>,
}

impl Analysis {
    /// The normal at full-resolution pixel index `k` (its block's).
    pub fn normal_at(&self, k: usize) -> [f32; 3] {
        let (x, y) = (k % self.w, k / self.w);
        self.normal[(y / self.grid_px) * self.grid_w + x / self.grid_px]
    }
}

/// The camera's normalised ray coordinates `(x/z, y/z)` on a grid every `RAY_STEP` px, from its
/// exact undistortion (the distortion is smooth: interpolating it bilinearly errs far below a
/// pixel's footprint).
const RAY_STEP: usize = 8;

fn ray_grid(camera: &Camera, w: usize, h: usize) -> (Vec<[f32; 2]>, usize) {
    let (gw, gh) = (w.div_ceil(RAY_STEP) + 1, h.div_ceil(RAY_STEP) + 1);
    let pinhole = |x: f64, y: f64| {
        [
            ((x - camera.cx) / camera.fx) as f32,
            ((y - camera.cy) / camera.fy) as f32,
        ]
    };
    let mut grid = vec![[0f32; 2]; gw * gh];
    for gy in 0..gh {
        for gx in 0..gw {
            let (x, y) = ((gx * RAY_STEP) as f64, (gy * RAY_STEP) as f64);
            grid[gy * gw + gx] = camera
                .pixel_to_normalized(Point2::new(x, y))
                .map_or_else(|| pinhole(x, y), |(a, b)| [a as f32, b as f32]);
        }
    }
    (grid, gw)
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

/// CPU time of every thread of this process so far, ms (Linux's per-thread schedstat; 0
/// elsewhere): the stage timings of `GIRTH_RGBD_DEBUG` on a machine shared with other work.
fn cpu_ms() -> f64 {
    let Ok(tasks) = std::fs::read_dir("/proc/self/task") else {
        return 0.0;
    };
    tasks
        .filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("schedstat")).ok())
        .filter_map(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .sum::<f64>()
        / 1e6
}

/// Analyses a frame (see the module docs and [`super::RgbdSegmenter`]).
pub fn analyse(depth: &DepthMap, camera: &Camera, o: &RgbdOptions) -> Analysis {
    let (w, h) = depth.dimensions();
    let (w, h) = (w as usize, h as usize);
    let n = w * h;
    let t0 = std::time::Instant::now();
    let dbg = std::env::var_os("GIRTH_RGBD_DEBUG").is_some();
    let cpu0 = if dbg { cpu_ms() } else { 0.0 };
    let lap = |what: &str| {
        if dbg {
            eprintln!(
                "rgbd {what}: {:.1} ms wall, {:.1} ms cpu (all threads)",
                t0.elapsed().as_secs_f64() * 1e3,
                cpu_ms() - cpu0
            );
        }
    };
    let s = (o.grid_px.max(1) as usize).min(w.min(h).max(1));
    // Depth, full resolution: outside the map's range is missing.
    let range = depth.range();
    let z: Vec<f32> = depth
        .as_slice()
        .par_iter()
        .map(|&d| if range.contains(d) { d } else { 0.0 })
        .collect();
    // The analysis grid: one sample per s × s block, the mean depth of the block when all of
    // it has depth and no jump inside it (a quarter of the noise at s = 2), else its first
    // pixel's (no phantom surface between two depths); back-projected through the camera's
    // ray at the block's mean pixel.
    let (gw, gh) = (w.div_ceil(s), h.div_ceil(s));
    let (grid, rgw) = ray_grid(camera, w, h);
    let ray = |x: f32, y: f32| {
        let (ix, iy) = ((x as usize) / RAY_STEP, (y as usize) / RAY_STEP);
        let (fx, fy) = (
            (x - (ix * RAY_STEP) as f32) / RAY_STEP as f32,
            (y - (iy * RAY_STEP) as f32) / RAY_STEP as f32,
        );
        let g = |i: usize, j: usize| grid[(iy + j) * rgw + ix + i];
        let (a, b, c, e) = (g(0, 0), g(1, 0), g(0, 1), g(1, 1));
        let mut r = [0f32; 2];
        for i in 0..2 {
            let top = a[i] + (b[i] - a[i]) * fx;
            let bot = c[i] + (e[i] - c[i]) * fx;
            r[i] = top + (bot - top) * fy;
        }
        r
    };
    let jump_full =
        |a: f32, b: f32| f64::from((a - b).abs()) > o.jump_m.max(o.jump_rel * f64::from(a.min(b)));
    let mut zs = vec![0f32; gw * gh];
    let mut ps = vec![[0f32; 3]; gw * gh];
    zs.par_chunks_mut(gw)
        .zip(ps.par_chunks_mut(gw))
        .enumerate()
        .for_each(|(gy, (zr, pr))| {
            for gx in 0..gw {
                let (x0, y0) = (gx * s, gy * s);
                let (x1, y1) = ((x0 + s).min(w), (y0 + s).min(h));
                let first = z[y0 * w + x0];
                let (mut sum, mut cnt, mut whole) = (0f32, 0usize, true);
                let (mut sx, mut sy) = (0f32, 0f32);
                for y in y0..y1 {
                    for x in x0..x1 {
                        let d = z[y * w + x];
                        if d == 0.0 || (first > 0.0 && jump_full(first, d)) {
                            whole = false;
                        }
                        sum += d;
                        cnt += 1;
                        sx += x as f32;
                        sy += y as f32;
                    }
                }
                let (d, px, py) = if whole && first > 0.0 {
                    (sum / cnt as f32, sx / cnt as f32, sy / cnt as f32)
                } else {
                    (first, x0 as f32, y0 as f32)
                };
                if d > 0.0 {
                    let r = ray(px, py);
                    zr[gx] = d;
                    pr[gx] = [r[0] * d, r[1] * d, d];
                }
            }
        });
    lap("back-projection");
    // Smoothed points and normals on the grid (they need no finer one: the normals are
    // smoothed over ~11 px), each full-resolution pixel with depth taking its block's.
    let (sg, ng) = smooth_and_normals(
        &zs,
        &ps,
        gw,
        gh,
        o.smooth_px.div_ceil(s as u32) as usize,
        o.normal_px.div_ceil(s as u32).max(1) as usize,
    );
    let mut smooth = vec![[f32::NAN; 3]; n];
    let mut normal = vec![[0f32; 3]; n];
    smooth
        .par_chunks_mut(w.max(1))
        .zip(normal.par_chunks_mut(w.max(1)))
        .enumerate()
        .for_each(|(y, (sr, nr))| {
            let gy = y / s;
            for x in 0..w {
                if z[y * w + x] > 0.0 {
                    let g = gy * gw + x / s;
                    sr[x] = sg[g];
                    nr[x] = ng[g];
                }
            }
        });
    drop((sg, ng));
    lap("normals");
    // Full resolution: back-projection of every pixel.
    let mut pts = vec![[0f32; 3]; n];
    pts.par_chunks_mut(w.max(1))
        .enumerate()
        .for_each(|(y, pr)| {
            // The ray grid's row interpolated to this row, then along it.
            let (gy, fy) = (y / RAY_STEP, (y % RAY_STEP) as f32 / RAY_STEP as f32);
            let rays: Vec<[f32; 2]> = (0..rgw)
                .map(|gx| {
                    let (a, b) = (grid[gy * rgw + gx], grid[(gy + 1) * rgw + gx]);
                    [a[0] + (b[0] - a[0]) * fy, a[1] + (b[1] - a[1]) * fy]
                })
                .collect();
            for (x, p) in pr.iter_mut().enumerate() {
                let d = z[y * w + x];
                if d > 0.0 {
                    let (gx, fx) = (x / RAY_STEP, (x % RAY_STEP) as f32 / RAY_STEP as f32);
                    let (a, b) = (rays[gx], rays[gx + 1]);
                    *p = [
                        (a[0] + (b[0] - a[0]) * fx) * d,
                        (a[1] + (b[1] - a[1]) * fx) * d,
                        d,
                    ];
                }
            }
        });
    lap("points");
    let fpx = camera.fx.max(camera.fy) as f32;
    let g = segments(
        Pixels {
            z: &z,
            pts: &pts,
            smooth: &smooth,
            normal,
            w,
            h,
            fpx,
        },
        o,
        &lap,
    );
    Analysis {
        w,
        h,
        label: g.label,
        barrier: g.barrier,
        area: g.area,
        normal: g.normal,
        grid_px: 1,
        grid_w: w,
        z,
        planes: g.planes,
    }
}

/// A frame's pixels for [`segments`].
struct Pixels<'a> {
    /// Depth, m (0: missing).
    z: &'a [f32],
    /// Back-projected points.
    pts: &'a [[f32; 3]],
    /// Smoothed points (NaN: none).
    smooth: &'a [[f32; 3]],
    /// Normals (zero: none).
    normal: Vec<[f32; 3]>,
    /// Width and height, px.
    w: usize,
    h: usize,
    /// Focal length, px.
    fpx: f32,
}

/// Barriers, support planes and segments of a frame's pixels.
fn segments(px: Pixels<'_>, o: &RgbdOptions, lap: &dyn Fn(&str)) -> Grid {
    let Pixels {
        z,
        pts,
        smooth,
        normal,
        w,
        h,
        fpx,
    } = px;
    let n = w * h;
    let r = o.normal_px as usize;
    let has_n = |k: usize| normal[k][2] != 0.0 || normal[k][0] != 0.0 || normal[k][1] != 0.0;
    // Barriers, one rayon task per row: missing depth, jumps between 4-neighbours (both pixels
    // of a jump), steep spans and concave creases.
    let jump =
        |a: f32, b: f32| f64::from((a - b).abs()) > o.jump_m.max(o.jump_rel * f64::from(a.min(b)));
    let tau = o.crease_concavity as f32;
    let mut barrier = vec![Barrier::None; n];
    barrier
        .par_chunks_mut(w.max(1))
        .enumerate()
        .for_each(|(y, row)| {
            for (x, out) in row.iter_mut().enumerate() {
                let k = y * w + x;
                let zk = z[k];
                if zk == 0.0 {
                    *out = Barrier::Missing;
                    continue;
                }
                let j = |q: usize| z[q] > 0.0 && jump(zk, z[q]);
                if (x > 0 && j(k - 1))
                    || (x + 1 < w && j(k + 1))
                    || (y > 0 && j(k - w))
                    || (y + 1 < h && j(k + w))
                {
                    *out = Barrier::Jump;
                    continue;
                }
                if x < r || x + r >= w || y < r || y + r >= h || !has_n(k) {
                    continue;
                }
                let footprint = 2.0 * r as f32 * zk / fpx;
                for (a, b) in [(k - r, k + r), (k - r * w, k + r * w)] {
                    if !(has_n(a) && has_n(b)) {
                        continue;
                    }
                    let d = sub(smooth[b], smooth[a]);
                    let dl = norm(d);
                    if dl > o.steep_ratio as f32 * footprint {
                        *out = Barrier::Jump;
                        break;
                    }
                    if dl > 0.0 && dot(sub(normal[b], normal[a]), d) / dl < -tau {
                        *out = Barrier::Crease;
                        break;
                    }
                }
            }
        });
    lap("barriers");
    // Support planes.
    let planes = support_planes(z, pts, &normal, w, h, o, &mut barrier);
    lap("planes");
    // Segments: connected cores.
    let mut label = vec![NONE; n];
    for k in 0..n {
        if barrier[k] == Barrier::Support {
            label[k] = SUPPORT;
        }
    }
    // Jumps and creases in small patches are noise (a D415 difference beyond 6 mm now and
    // then), not edges: they go back to the surface.
    {
        let mut edge: Vec<bool> = barrier
            .iter()
            .map(|b| matches!(b, Barrier::Jump | Barrier::Crease))
            .collect();
        let mut kept = edge.iter().filter(|e| **e).count();
        drop_small(&mut edge, w, h, o.min_edge_px, &mut kept);
        for k in 0..n {
            if matches!(barrier[k], Barrier::Jump | Barrier::Crease) && !edge[k] {
                barrier[k] = Barrier::None;
            }
        }
    }
    lap("edges");
    // Cores: surface pixels more than `erode_px` from any barrier (chamfer distance, 3-4
    // weights), so that objects touching over a narrow neck fall apart; the fill gives the
    // eroded rim back to the nearest core.
    let mut core = vec![false; n];
    {
        let mut d = vec![u16::MAX / 2; n];
        for k in 0..n {
            if barrier[k] != Barrier::None {
                d[k] = 0;
            }
        }
        for y in 0..h {
            for x in 0..w {
                let k = y * w + x;
                let mut v = d[k];
                if x > 0 {
                    v = v.min(d[k - 1] + 3);
                }
                if y > 0 {
                    v = v.min(d[k - w] + 3);
                    if x > 0 {
                        v = v.min(d[k - w - 1] + 4);
                    }
                    if x + 1 < w {
                        v = v.min(d[k - w + 1] + 4);
                    }
                }
                d[k] = v;
            }
        }
        for y in (0..h).rev() {
            for x in (0..w).rev() {
                let k = y * w + x;
                let mut v = d[k];
                if x + 1 < w {
                    v = v.min(d[k + 1] + 3);
                }
                if y + 1 < h {
                    v = v.min(d[k + w] + 3);
                    if x + 1 < w {
                        v = v.min(d[k + w + 1] + 4);
                    }
                    if x > 0 {
                        v = v.min(d[k + w - 1] + 4);
                    }
                }
                d[k] = v;
            }
        }
        let e = (3 * o.erode_px).min(u32::from(u16::MAX / 4)) as u16;
        for k in 0..n {
            core[k] = d[k] > e;
        }
    }
    lap("cores");
    let mut area = vec![0usize, 0usize];
    let mut next = 2u32;
    let mut stack = Vec::new();
    let mut members = Vec::new();
    for s in 0..n {
        if label[s] != NONE || !core[s] {
            continue;
        }
        members.clear();
        label[s] = next;
        stack.push(s);
        while let Some(k) = stack.pop() {
            members.push(k);
            let (x, y) = (k % w, k / w);
            let mut visit = |q: usize| {
                if label[q] == NONE && core[q] {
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
    // Geodesic fill, in two passes: first the eroded rims (surface pixels) go to the nearest
    // core over surface pixels only, so no rim crosses a barrier; then barrier and missing
    // pixels go to the nearest labelled pixel.
    lap("components");
    let max_fill = o.fill_px.min(u32::from(u16::MAX - 1)) as u16;
    fill(&mut label, w, h, max_fill, |_, q| {
        barrier[q] == Barrier::None
    });
    // Barrier pixels with depth join across depth-continuous steps only (each side of a jump
    // goes to its own surface), the rest (missing depth) to the nearest label.
    fill(&mut label, w, h, max_fill, |k, q| {
        z[k] > 0.0 && z[q] > 0.0 && !jump(z[k], z[q])
    });
    fill(&mut label, w, h, max_fill, |_, _| true);
    lap("fill");
    for a in area.iter_mut() {
        *a = 0;
    }
    for &l in &label {
        area[l as usize] += 1;
    }
    Grid {
        label,
        barrier,
        area,
        normal,
        planes,
    }
}

/// Box-filtered points (`(2 hw + 1)²` window over the valid samples, NaN where too few) and
/// normals from their central differences `±r` samples away (zero where there is none) on a
/// `w` × `h` grid.
fn smooth_and_normals(
    z: &[f32],
    pts: &[[f32; 3]],
    w: usize,
    h: usize,
    hw: usize,
    r: usize,
) -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
    let n = w * h;
    // Box-filtered points over the valid pixels, separably: running sums over each row's
    // window, then over the rows of each column's window (bands of rows, one rayon task each,
    // the running sums in f64).

    let mut hsum = vec![[0f32; 4]; n];
    hsum.par_chunks_mut(w.max(1))
        .enumerate()
        .for_each(|(y, row)| {
            let col = |x: usize| {
                let k = y * w + x;
                if z[k] > 0.0 {
                    [
                        f64::from(pts[k][0]),
                        f64::from(pts[k][1]),
                        f64::from(pts[k][2]),
                        1.0,
                    ]
                } else {
                    [0.0; 4]
                }
            };
            let mut s = [0f64; 4];
            for x in 0..hw.min(w) {
                let c = col(x);
                for i in 0..4 {
                    s[i] += c[i];
                }
            }
            for (x, out) in row.iter_mut().enumerate() {
                if x + hw < w {
                    let c = col(x + hw);
                    for i in 0..4 {
                        s[i] += c[i];
                    }
                }
                for i in 0..4 {
                    out[i] = s[i] as f32;
                }
                if x >= hw {
                    let c = col(x - hw);
                    for i in 0..4 {
                        s[i] -= c[i];
                    }
                }
            }
        });
    let min_count = ((2 * hw + 1) * (2 * hw + 1) / 3).max(1) as f64;
    let mut smooth = vec![[f32::NAN; 3]; n];
    const BAND: usize = 24;
    smooth
        .par_chunks_mut((w * BAND).max(1))
        .enumerate()
        .for_each(|(b, band)| {
            let y0 = b * BAND;
            let mut acc = vec![[0f64; 4]; w];
            let add = |acc: &mut [[f64; 4]], yy: usize, sign: f64| {
                for (a, s) in acc.iter_mut().zip(&hsum[yy * w..(yy + 1) * w]) {
                    for i in 0..4 {
                        a[i] += sign * f64::from(s[i]);
                    }
                }
            };
            for yy in y0.saturating_sub(hw)..(y0 + hw).min(h) {
                add(&mut acc, yy, 1.0);
            }
            for (dy, row) in band.chunks_mut(w).enumerate() {
                let y = y0 + dy;
                if y + hw < h {
                    add(&mut acc, y + hw, 1.0);
                }
                for (x, out) in row.iter_mut().enumerate() {
                    let a = acc[x];
                    if z[y * w + x] == 0.0 || a[3] < min_count {
                        continue;
                    }
                    *out = [
                        (a[0] / a[3]) as f32,
                        (a[1] / a[3]) as f32,
                        (a[2] / a[3]) as f32,
                    ];
                }
                if y >= hw {
                    add(&mut acc, y - hw, -1.0);
                }
            }
        });
    drop(hsum);
    // Normals from central differences of the smoothed points, towards the camera.
    let mut normal = vec![[0f32; 3]; n];
    let ok = |p: [f32; 3]| !p[0].is_nan();
    normal
        .par_chunks_mut(w.max(1))
        .enumerate()
        .for_each(|(y, row)| {
            if y < r || y + r >= h {
                return;
            }
            for (x, out) in row.iter_mut().enumerate().take(w.saturating_sub(r)).skip(r) {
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
                *out = [nv[0] / len, nv[1] / len, nv[2] / len];
            }
        });
    (smooth, normal)
}

/// [`segments`]' result.
struct Grid {
    label: Vec<u32>,
    barrier: Vec<Barrier>,
    area: Vec<usize>,
    normal: Vec<[f32; 3]>,
    planes: Vec<PlaneInfo>,
}

/// Sequential RANSAC on a subsample of the points; each plane's pixels (near it, normals
/// agreeing) become support when its outline mostly meets things in front of it rather than
/// drops behind it. Planes are classified on every second pixel (rows and columns); only the
/// planes kept as support are marked at full resolution.
fn support_planes(
    z: &[f32],
    pts: &[[f32; 3]],
    normal: &[[f32; 3]],
    w: usize,
    h: usize,
    o: &RgbdOptions,
    barrier: &mut [Barrier],
) -> Vec<PlaneInfo> {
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
    // The half-resolution grid.
    let (w2, h2) = (w.div_ceil(2), h.div_ceil(2));
    let n2 = w2 * h2;
    if w2 < 3 || h2 < 3 {
        return Vec::new();
    }
    let full = |k2: usize| (k2 / w2) * 2 * w + (k2 % w2) * 2;
    let total_valid = (0..n2).filter(|&k2| z[full(k2)] > 0.0).count().max(1);
    let tol = |zk: f32| {
        o.plane_tol_m
            .max(3.0 * o.noise_per_m * f64::from(zk).powi(2)) as f32
    };
    let cos_n = o.plane_normal_deg.to_radians().cos() as f32;
    let mut planes: Vec<PlaneInfo> = Vec::new();
    let mut on_plane = vec![false; n2];
    let mut taken = vec![false; n2];
    // Per half-resolution pixel: 1 + the index in `kept` of the support plane holding it.
    let mut owner = vec![0u8; n2];
    let mut kept: Vec<([f32; 3], f32)> = Vec::new();
    let look = (o.outline_look_px / 2).max(2) as i64;
    let step_m = o.outline_step_m as f32;
    let dbg = std::env::var_os("GIRTH_RGBD_DEBUG").is_some();
    let mut tt = [0f64; 5];
    let mut tick = {
        let mut t = std::time::Instant::now();
        move |tt: &mut [f64; 5], i: usize| {
            tt[i] += t.elapsed().as_secs_f64() * 1e3;
            t = std::time::Instant::now();
        }
    };
    for round in 0..o.max_planes.min(usize::from(u8::MAX)) {
        tick(&mut tt, 4);
        if sample.len() < 3 {
            break;
        }
        let Some(fit) = fast_ransac(pts, &sample, o, round as u64) else {
            break;
        };
        if (fit.inliers.len() as f64) < o.min_plane_share * sample.len() as f64 {
            break;
        }
        let plane = fit.plane.oriented_towards(&Point3::origin());
        let pn = plane.normal.into_inner();
        let pnf = [pn.x as f32, pn.y as f32, pn.z as f32];
        let off = pn.dot(&plane.point.coords) as f32;
        let dist = |k: usize| dot(pts[k], pnf) - off;
        let member = |k: usize| {
            z[k] > 0.0
                && dist(k).abs() <= tol(z[k])
                && (normal[k][2] == 0.0 || dot(normal[k], pnf).abs() >= cos_n)
        };
        on_plane
            .par_iter_mut()
            .enumerate()
            .for_each(|(k2, on)| *on = !taken[k2] && member(full(k2)));
        let mut count = on_plane.iter().filter(|v| **v).count();
        // Scattered pixels near the plane are noise, not a surface on it.
        tick(&mut tt, 0);
        drop_small(&mut on_plane, w2, h2, o.min_plane_patch_px / 4, &mut count);
        tick(&mut tt, 1);
        // Its outline: look a few pixels beyond each edge pixel for a surface in front of or
        // behind the plane.
        // Per 4-connected patch of the plane's pixels (index 0: none).
        let (pid, patches) = patch_ids(&on_plane, w2, h2);
        let mut outline = vec![[0usize; 2]; patches + 1];
        for y in 1..h2 - 1 {
            for x in 1..w2 - 1 {
                let k2 = y * w2 + x;
                if !on_plane[k2] {
                    continue;
                }
                for (dx, dy) in [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)] {
                    let q2 = (k2 as i64 + dx + dy * w2 as i64) as usize;
                    if on_plane[q2] {
                        continue;
                    }
                    for s in 1..=look {
                        let (qx, qy) = (x as i64 + dx * s, y as i64 + dy * s);
                        if qx < 0 || qy < 0 || qx >= w2 as i64 || qy >= h2 as i64 {
                            break;
                        }
                        let q2 = qy as usize * w2 + qx as usize;
                        let q = full(q2);
                        if z[q] == 0.0 || on_plane[q2] || taken[q2] {
                            continue;
                        }
                        let d = dist(q);
                        if d.abs() <= step_m && s < look {
                            continue;
                        }
                        let p = pid[k2] as usize;
                        if d < -step_m {
                            outline[p][0] += 1;
                        } else if d > step_m {
                            outline[p][1] += 1;
                        }
                        break;
                    }
                }
            }
        }
        tick(&mut tt, 2);
        let (behind, front) = outline
            .iter()
            .fold((0, 0), |(b, f), o| (b + o[0], f + o[1]));
        let behind_share = if behind + front == 0 {
            0.0
        } else {
            behind as f64 / (behind + front) as f64
        };
        let touches_border = (0..w2).any(|x| on_plane[x] || on_plane[(h2 - 1) * w2 + x])
            || (0..h2).any(|y| on_plane[y * w2] || on_plane[y * w2 + w2 - 1]);
        let steep_to_first = planes
            .iter()
            .find(|p| p.support)
            .is_some_and(|p| p.plane.normal.dot(&plane.normal).abs() < 0.5);
        let support = (count as f64) >= o.min_support_share * total_valid as f64
            && (behind_share <= o.max_behind_share
                || (touches_border && steep_to_first && behind_share <= o.max_behind_share_border));
        if support {
            // A patch of a support plane inside the image whose outline mostly drops behind it
            // is an object's face that happens to lie in the plane (a can's lid level with the
            // table outside the bin), not support.
            let mut border_patch = vec![false; patches + 1];
            for x in 0..w2 {
                border_patch[pid[x] as usize] = true;
                border_patch[pid[(h2 - 1) * w2 + x] as usize] = true;
            }
            for y in 0..h2 {
                border_patch[pid[y * w2] as usize] = true;
                border_patch[pid[y * w2 + w2 - 1] as usize] = true;
            }
            let face: Vec<bool> = (0..=patches)
                .map(|p| {
                    let [b, f] = outline[p];
                    p > 0
                        && !border_patch[p]
                        && b > MIN_DECIDED
                        && b as f64 > o.max_behind_share * (b + f) as f64
                })
                .collect();
            for k2 in 0..n2 {
                if face[pid[k2] as usize] {
                    on_plane[k2] = false;
                }
            }
            for k2 in 0..n2 {
                taken[k2] |= on_plane[k2];
            }
            kept.push((pnf, off));
            for k2 in 0..n2 {
                if on_plane[k2] {
                    owner[k2] = kept.len() as u8;
                }
            }
        }
        tick(&mut tt, 3);
        planes.push(PlaneInfo {
            plane,
            pixels: count * 4,
            behind_share,
            support,
        });
        let mut inl = vec![false; sample.len()];
        for &i in &fit.inliers {
            inl[i] = true;
        }
        sample = sample
            .iter()
            .zip(&inl)
            .filter(|(_, t)| !**t)
            .map(|(&k, _)| k)
            .collect();
    }
    // Full resolution: a pixel near a support plane's half-resolution pixel is support when it
    // lies on that plane (the first such plane).
    barrier.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let y2 = y / 2;
        for (x, b) in row.iter_mut().enumerate() {
            let k = y * w + x;
            let x2 = x / 2;
            let mut c = [owner[y2 * w2 + x2], 0, 0];
            if x2 + 1 < w2 {
                c[1] = owner[y2 * w2 + x2 + 1];
            }
            if y2 + 1 < h2 {
                c[2] = owner[(y2 + 1) * w2 + x2];
            }
            if c == [0; 3] || z[k] == 0.0 {
                continue;
            }
            c.sort_unstable();
            for id in c.into_iter().filter(|&id| id > 0) {
                let (pnf, off) = kept[id as usize - 1];
                let on = (dot(pts[k], pnf) - off).abs() <= tol(z[k])
                    && (normal[k][2] == 0.0 || dot(normal[k], pnf).abs() >= cos_n);
                if on {
                    *b = Barrier::Support;
                    break;
                }
            }
        }
    });
    tick(&mut tt, 3);
    if dbg {
        eprintln!(
            "rgbd planes ({}): ransac+members {:.1} ms, patches {:.1}, outline {:.1}, marking {:.1}, rest {:.1}",
            planes.len(),
            tt[0],
            tt[1],
            tt[2],
            tt[3],
            tt[4]
        );
    }
    planes
}

/// RANSAC on the subsample `sample` of `pts`: `ransac_iterations` triples, each scored on at
/// most `SCORE` of the subsample's points spread evenly over it (a plane holding a few per cent
/// of the frame still has tens of them, and the best one is refitted on all its inliers), the
/// winner refitted by least squares on its inliers among the whole subsample.
fn fast_ransac(pts: &[[f32; 3]], sample: &[usize], o: &RgbdOptions, seed: u64) -> Option<PlaneFit> {
    use rand::{RngExt, SeedableRng};
    const SCORE: usize = 2000;
    let n = sample.len();
    if n < 3 {
        return None;
    }
    let stride = n.div_ceil(SCORE).max(1);
    let scored: Vec<[f32; 3]> = sample.iter().step_by(stride).map(|&k| pts[k]).collect();
    let tol = o.plane_tol_m as f32;
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let mut best: Option<(usize, f32, [f32; 3], f32)> = None;
    for _ in 0..o.ransac_iterations.max(1) {
        let (a, b, c) = (
            pts[sample[rng.random_range(0..n)]],
            pts[sample[rng.random_range(0..n)]],
            pts[sample[rng.random_range(0..n)]],
        );
        let nv = cross(sub(b, a), sub(c, a));
        let len = norm(nv);
        if len.is_nan() || len <= 1e-9 {
            continue;
        }
        let nv = [nv[0] / len, nv[1] / len, nv[2] / len];
        let off = dot(nv, a);
        let (mut count, mut resid) = (0usize, 0f32);
        for p in &scored {
            let d = (dot(nv, *p) - off).abs();
            if d <= tol {
                count += 1;
                resid += d;
            }
        }
        if best.is_none_or(|(bc, br, _, _)| count > bc || (count == bc && resid < br)) {
            best = Some((count, resid, nv, off));
        }
    }
    let (_, _, nv, off) = best?;
    let p64 = |k: usize| {
        Point3::new(
            f64::from(pts[k][0]),
            f64::from(pts[k][1]),
            f64::from(pts[k][2]),
        )
    };
    let near: Vec<Point3<f64>> = sample
        .iter()
        .filter(|&&k| (dot(nv, pts[k]) - off).abs() <= tol)
        .map(|&k| p64(k))
        .collect();
    let plane = crate::plane::fit(&near)?;
    let inliers: Vec<usize> = (0..n)
        .filter(|&i| plane.distance(&p64(sample[i])).abs() <= o.plane_tol_m)
        .collect();
    let rms_m = (inliers
        .iter()
        .map(|&i| plane.distance(&p64(sample[i])).powi(2))
        .sum::<f64>()
        / inliers.len().max(1) as f64)
        .sqrt();
    Some(PlaneFit {
        plane,
        inliers,
        rms_m,
    })
}

/// A patch's outline with fewer drops than this says nothing about it (noise at a corner).
const MIN_DECIDED: usize = 8;

/// The 4-connected components of `on` (ids 1..=count; 0 off) and their count.
fn patch_ids(on: &[bool], w: usize, h: usize) -> (Vec<u32>, usize) {
    let mut id = vec![0u32; w * h];
    let mut next = 0u32;
    let mut stack = Vec::new();
    for s in 0..w * h {
        if !on[s] || id[s] != 0 {
            continue;
        }
        next += 1;
        id[s] = next;
        stack.push(s);
        while let Some(k) = stack.pop() {
            let (x, y) = (k % w, k / w);
            for (ok, q) in [
                (x > 0, k.wrapping_sub(1)),
                (x + 1 < w, k + 1),
                (y > 0, k.wrapping_sub(w)),
                (y + 1 < h, k + w),
            ] {
                if ok && on[q] && id[q] == 0 {
                    id[q] = next;
                    stack.push(q);
                }
            }
        }
    }
    (id, next as usize)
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

/// Multi-source BFS from the labelled pixels into the unlabelled ones over the steps `k → q`
/// that `open` admits, up to
/// `max` steps: each gets the label of the nearest labelled pixel.
fn fill(label: &mut [u32], w: usize, h: usize, max: u16, open: impl Fn(usize, usize) -> bool) {
    let n = w * h;
    let mut dist = vec![u16::MAX; n];
    let mut queue = VecDeque::new();
    for k in 0..n {
        if label[k] != NONE {
            dist[k] = 0;
            let (x, y) = (k % w, k / w);
            let edge = (x > 0 && label[k - 1] == NONE)
                || (x + 1 < w && label[k + 1] == NONE)
                || (y > 0 && label[k - w] == NONE)
                || (y + 1 < h && label[k + w] == NONE);
            if edge {
                queue.push_back(k);
            }
        }
    }
    while let Some(k) = queue.pop_front() {
        let dk = dist[k];
        if dk >= max {
            continue;
        }
        let (x, y) = (k % w, k / w);
        for (ok, q) in [
            (x > 0, k.wrapping_sub(1)),
            (x + 1 < w, k + 1),
            (y > 0, k.wrapping_sub(w)),
            (y + 1 < h, k + w),
        ] {
            if ok && dist[q] == u16::MAX && label[q] == NONE && open(k, q) {
                dist[q] = dk + 1;
                label[q] = label[k];
                queue.push_back(q);
            }
        }
    }
}
