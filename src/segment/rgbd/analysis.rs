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
    /// Pixels on it (distance and normal agreeing; estimated from the RANSAC subsample for a
    /// plane far too small to be support).
    pub pixels: usize,
    /// Share of its outline's decided neighbours that lie behind it (drops): an object's face
    /// ends in drops, a support surface in things standing on it (NaN when not measured: the
    /// plane was too small, or not aligned with the first support plane, to be support).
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
    /// Per sample of the analysis grid: the barrier class before the fill (see
    /// [`Analysis::barrier_at`]).
    pub barrier: Vec<Barrier>,
    /// Pixels per label (index = label).
    pub area: Vec<usize>,
    /// Per label: its pixels' box `[x0, y0, x1, y1]`, inclusive (`x0 > x1` when it has none).
    pub bbox: Vec<[u32; 4]>,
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
    /// The analysis grid's sample holding full-resolution pixel index `k`.
    pub fn grid_index(&self, k: usize) -> usize {
        let (x, y) = (k % self.w, k / self.w);
        (y / self.grid_px) * self.grid_w + x / self.grid_px
    }

    /// The normal at full-resolution pixel index `k` (its block's).
    pub fn normal_at(&self, k: usize) -> [f32; 3] {
        self.normal[self.grid_index(k)]
    }

    /// The barrier class at full-resolution pixel index `k` (its block's).
    pub fn barrier_at(&self, k: usize) -> Barrier {
        self.barrier[self.grid_index(k)]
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
    grid.par_chunks_mut(gw).enumerate().for_each(|(gy, row)| {
        for (gx, r) in row.iter_mut().enumerate() {
            let (x, y) = ((gx * RAY_STEP) as f64, (gy * RAY_STEP) as f64);
            *r = camera
                .pixel_to_normalized(Point2::new(x, y))
                .map_or_else(|| pinhole(x, y), |(a, b)| [a as f32, b as f32]);
        }
    });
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

/// A depth jump between two depths (both > 0), `> max(jump_m, jump_rel · min)`.
#[derive(Clone, Copy)]
struct Jump {
    abs: f32,
    rel: f32,
}

impl Jump {
    fn new(o: &RgbdOptions) -> Self {
        Self {
            abs: o.jump_m as f32,
            rel: o.jump_rel as f32,
        }
    }

    fn at(self, a: f32, b: f32) -> bool {
        (a - b).abs() > self.abs.max(self.rel * a.min(b))
    }
}

/// A label the full-resolution refinement has still to decide.
const UNSET: u32 = u32::MAX;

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
    // The analysis grid: one sample per s × s block, the mean depth of the block's pixels with
    // depth when they are one surface (a quarter of the noise variance at s = 2), else its
    // first such pixel's (no phantom surface between two depths); back-projected through the
    // camera's ray at their mean pixel. One surface: no two of them three jumps apart (a jump
    // between two pixels is about two noise sigmas; three are beyond noise, and the generator,
    // like a D415, loses depth along larger silhouettes anyway).
    let (gw, gh) = (w.div_ceil(s), h.div_ceil(s));
    let ng = gw * gh;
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
    let jump = Jump::new(o);
    let one_surface = Jump {
        abs: 3.0 * jump.abs,
        rel: 3.0 * jump.rel,
    };
    let mut zs = vec![0f32; ng];
    let mut ps = vec![[0f32; 3]; ng];
    let mut holes = vec![false; ng];
    zs.par_chunks_mut(gw)
        .zip(ps.par_chunks_mut(gw))
        .zip(holes.par_chunks_mut(gw))
        .enumerate()
        .for_each(|(gy, ((zr, pr), hr))| {
            let (y0, y1) = (gy * s, (gy * s + s).min(h));
            for gx in 0..gw {
                let (x0, x1) = (gx * s, (gx * s + s).min(w));
                let mut first: Option<(f32, usize, usize)> = None;
                let (mut sum, mut cnt, mut one) = (0f32, 0usize, true);
                let (mut sx, mut sy) = (0usize, 0usize);
                for y in y0..y1 {
                    for (x, &d) in z[y * w + x0..y * w + x1].iter().enumerate() {
                        if d == 0.0 {
                            continue;
                        }
                        match first {
                            None => first = Some((d, x0 + x, y)),
                            Some((f, _, _)) => one &= !one_surface.at(f, d),
                        }
                        sum += d;
                        cnt += 1;
                        sx += x0 + x;
                        sy += y;
                    }
                }
                hr[gx] = cnt < (x1 - x0) * (y1 - y0);
                let Some((f, fx, fy)) = first else {
                    continue;
                };
                let (d, px, py) = if one {
                    let c = cnt as f32;
                    (sum / c, sx as f32 / c, sy as f32 / c)
                } else {
                    (f, fx as f32, fy as f32)
                };
                let r = ray(px, py);
                zr[gx] = d;
                pr[gx] = [r[0] * d, r[1] * d, d];
            }
        });
    lap("back-projection");
    // Smoothed points and normals on the grid (they need no finer one: the normals are
    // smoothed over ~11 px).
    let (sg, nrm) = smooth_and_normals(
        &zs,
        &ps,
        gw,
        gh,
        o.smooth_px.div_ceil(s as u32) as usize,
        o.normal_px.div_ceil(s as u32).max(1) as usize,
    );
    lap("normals");
    let fpx = camera.fx.max(camera.fy) as f32;
    let g = segments(
        Samples {
            z: &zs,
            pts: &ps,
            smooth: &sg,
            normal: nrm,
            holes: &holes,
            w: gw,
            h: gh,
            s,
            fpx,
        },
        o,
        &lap,
    );
    drop(sg);
    // Full resolution: every pixel of a block inside one label (the block and its eight
    // neighbours alike) takes the block's label; the others — a band along
    // every outline — are decided pixel by pixel, by a geodesic fill from the decided pixels
    // over depth-continuous steps (each side of a jump to its own surface, at full resolution),
    // then the rest (missing depth) to the nearest label.
    let lg = &g.label;
    let unsure: Vec<bool> = (0..ng)
        .into_par_iter()
        .map(|k| {
            let (x, y) = (k % gw, k / gw);
            let l = lg[k];
            for yy in y.saturating_sub(1)..(y + 2).min(gh) {
                for xx in x.saturating_sub(1)..(x + 2).min(gw) {
                    if lg[yy * gw + xx] != l {
                        return true;
                    }
                }
            }
            false
        })
        .collect();
    let mut label = vec![NONE; n];
    label
        .par_chunks_mut(w.max(1))
        .enumerate()
        .for_each(|(y, row)| {
            let gy = y / s;
            for (x, l) in row.iter_mut().enumerate() {
                let k = gy * gw + x / s;
                *l = if unsure[k] { UNSET } else { lg[k] };
            }
        });
    let band: Vec<usize> = (0..ng)
        .filter(|&k| unsure[k])
        .flat_map(|k| {
            let (x0, y0) = ((k % gw) * s, (k / gw) * s);
            let (x1, y1) = ((x0 + s).min(w), (y0 + s).min(h));
            (y0..y1).flat_map(move |y| (x0..x1).map(move |x| y * w + x))
        })
        .collect();
    let max_fill = o.fill_px.min(u32::from(u16::MAX - 1)) as u16;
    let mut dist = vec![u16::MAX; n];
    fill_band(&mut label, &mut dist, w, h, &band, max_fill, |k, q| {
        z[k] > 0.0 && z[q] > 0.0 && !jump.at(z[k], z[q])
    });
    fill_band(&mut label, &mut dist, w, h, &band, max_fill, |_, _| true);
    for &k in &band {
        if label[k] == UNSET {
            label[k] = lg[((k / w) / s) * gw + (k % w) / s];
        }
    }
    drop(dist);
    // Areas and boxes, per band of rows.
    let labels = g.segments + 2;
    let empty = || {
        (
            vec![0usize; labels],
            vec![[u32::MAX, u32::MAX, 0, 0]; labels],
        )
    };
    let (area, bbox) = label
        .par_chunks(w.max(1) * 16)
        .enumerate()
        .fold(empty, |(mut area, mut bbox), (c, rows)| {
            for (i, &l) in rows.iter().enumerate() {
                let (x, y) = ((i % w) as u32, (c * 16 + i / w) as u32);
                let l = l as usize;
                area[l] += 1;
                let b = &mut bbox[l];
                *b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
            }
            (area, bbox)
        })
        .reduce(empty, |(mut a1, mut b1), (a2, b2)| {
            for l in 0..labels {
                a1[l] += a2[l];
                let (p, q) = (b1[l], b2[l]);
                b1[l] = [
                    p[0].min(q[0]),
                    p[1].min(q[1]),
                    p[2].max(q[2]),
                    p[3].max(q[3]),
                ];
            }
            (a1, b1)
        });
    lap("full resolution");
    Analysis {
        w,
        h,
        label,
        barrier: g.barrier,
        area,
        bbox,
        normal: g.normal,
        grid_px: s,
        grid_w: gw,
        z,
        planes: g.planes,
    }
}

/// The analysis grid's samples for [`segments`].
struct Samples<'a> {
    /// Depth, m (0: missing).
    z: &'a [f32],
    /// Back-projected points.
    pts: &'a [[f32; 3]],
    /// Smoothed points (NaN: none).
    smooth: &'a [[f32; 3]],
    /// Normals (zero: none).
    normal: Vec<[f32; 3]>,
    /// Some pixel of the block has no depth.
    holes: &'a [bool],
    /// Width and height, samples.
    w: usize,
    h: usize,
    /// Block size, px.
    s: usize,
    /// Focal length, px.
    fpx: f32,
}

/// Barriers, support planes and segments of the grid's samples (every length and area of the
/// options, in full-resolution pixels, scaled to the grid).
fn segments(px: Samples<'_>, o: &RgbdOptions, lap: &dyn Fn(&str)) -> Grid {
    let Samples {
        z,
        pts,
        smooth,
        normal,
        holes,
        w,
        h,
        s,
        fpx,
    } = px;
    let n = w * h;
    let s2 = s * s;
    let r = o.normal_px.div_ceil(s as u32).max(1) as usize;
    let has_n = |k: usize| normal[k][2] != 0.0 || normal[k][0] != 0.0 || normal[k][1] != 0.0;
    // Barriers, one rayon task per row: missing depth, depth jumps between 4-neighbours (both
    // samples; measured against each side's linear extrapolation, so that a steep surface is
    // no jump: the grid's samples are `s` px apart), steep spans and concave creases.
    let jump = Jump::new(o);
    let tau = o.crease_concavity as f32;
    let mut barrier = vec![Barrier::None; n];
    barrier
        .par_chunks_mut(w.max(1))
        .enumerate()
        .for_each(|(y, row)| {
            for (x, out) in row.iter_mut().enumerate() {
                let k = y * w + x;
                let zk = z[k];
                if zk == 0.0 || holes[k] {
                    // A block with a pixel without depth is a barrier: sensors lose depth
                    // along silhouettes, and that band is often the only trace of one.
                    *out = Barrier::Missing;
                    continue;
                }
                // A jump from k to its neighbour q (p: k's other neighbour, t: q's), slope
                // aside: each side's linear extrapolation misses the other by a jump.
                let j = |q: usize, p: Option<usize>, t: Option<usize>| {
                    let zq = z[q];
                    if zq == 0.0 {
                        return false;
                    }
                    let (zp, zt) = (p.map_or(0.0, |p| z[p]), t.map_or(0.0, |t| z[t]));
                    let to_q = if zp > 0.0 { 2.0 * zk - zp } else { zk };
                    let to_k = if zt > 0.0 { 2.0 * zq - zt } else { zq };
                    jump.at(zq, to_q) && jump.at(zk, to_k)
                };
                let some = |ok: bool, q: usize| ok.then_some(q);
                if (x > 0
                    && j(
                        k - 1,
                        some(x + 1 < w, k + 1),
                        some(x >= 2, k.wrapping_sub(2)),
                    ))
                    || (x + 1 < w
                        && j(
                            k + 1,
                            some(x > 0, k.wrapping_sub(1)),
                            some(x + 2 < w, k + 2),
                        ))
                    || (y > 0
                        && j(
                            k - w,
                            some(y + 1 < h, k + w),
                            some(y >= 2, k.wrapping_sub(2 * w)),
                        ))
                    || (y + 1 < h
                        && j(
                            k + w,
                            some(y > 0, k.wrapping_sub(w)),
                            some(y + 2 < h, k + 2 * w),
                        ))
                {
                    *out = Barrier::Jump;
                    continue;
                }
                if x < r || x + r >= w || y < r || y + r >= h || !has_n(k) {
                    continue;
                }
                let footprint = 2.0 * (r * s) as f32 * zk / fpx;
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
    let planes = support_planes(z, pts, &normal, w, h, s, o, &mut barrier);
    lap("planes");
    // Segments: connected cores.
    let mut label: Vec<u32> = barrier
        .par_iter()
        .map(|b| {
            if *b == Barrier::Support {
                SUPPORT
            } else {
                NONE
            }
        })
        .collect();
    // Jumps and creases in small patches are noise (a D415 difference beyond 6 mm now and
    // then), not edges: they go back to the surface.
    {
        let mut edge: Vec<bool> = barrier
            .iter()
            .map(|b| matches!(b, Barrier::Jump | Barrier::Crease))
            .collect();
        let mut kept = edge.iter().filter(|e| **e).count();
        drop_small(&mut edge, w, h, o.min_edge_px.div_ceil(s2), &mut kept);
        for k in 0..n {
            if matches!(barrier[k], Barrier::Jump | Barrier::Crease) && !edge[k] {
                barrier[k] = Barrier::None;
            }
        }
    }
    lap("edges");
    // Cores: surface samples more than `erode_px` from any barrier (chamfer distance, 3-4
    // weights), so that objects touching over a narrow neck fall apart; the fill gives the
    // eroded rim back to the nearest core.
    let mut core = vec![false; n];
    {
        let mut d: Vec<u16> = barrier
            .iter()
            .map(|b| if *b == Barrier::None { u16::MAX / 2 } else { 0 })
            .collect();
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
        // `erode_px` in chamfer units of the grid (3 per sample).
        let e = (3 * o.erode_px)
            .div_ceil(s as u32)
            .min(u32::from(u16::MAX / 4)) as u16;
        for k in 0..n {
            core[k] = d[k] > e;
        }
    }
    lap("cores");
    let min_segment = o.min_segment_px.div_ceil(s2).max(1);
    let mut next = 2u32;
    let mut stack = Vec::new();
    let mut members = Vec::new();
    for start in 0..n {
        if label[start] != NONE || !core[start] {
            continue;
        }
        members.clear();
        label[start] = next;
        stack.push(start);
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
        if members.len() < min_segment {
            // Too small to be an object: its samples go to their neighbours in the fill.
            for &k in &members {
                label[k] = UNSET;
            }
        } else {
            next += 1;
        }
    }
    for l in &mut label {
        if *l == UNSET {
            *l = NONE;
        }
    }
    // Geodesic fill, in two passes: first the eroded rims (surface samples) go to the nearest
    // core over surface samples only, so no rim crosses a barrier; then barrier and missing
    // samples go to the nearest labelled sample.
    lap("components");
    let max_fill = o.fill_px.div_ceil(s as u32).min(u32::from(u16::MAX - 1)) as u16;
    fill(&mut label, w, h, max_fill, NONE, |_, q| {
        barrier[q] == Barrier::None
    });
    // Barrier samples with depth join across depth-continuous steps only (each side of a jump
    // goes to its own surface), the rest (missing depth) to the nearest label.
    fill(&mut label, w, h, max_fill, NONE, |k, q| {
        z[k] > 0.0 && z[q] > 0.0 && !jump.at(z[k], z[q])
    });
    fill(&mut label, w, h, max_fill, NONE, |_, _| true);
    lap("fill");
    let segments = bridge_occlusions(
        &mut label,
        (next - 2) as usize,
        z,
        pts,
        &normal,
        (w, h, s),
        o,
    );
    lap("bridges");
    Grid {
        label,
        barrier,
        segments,
        normal,
        planes,
    }
}

/// Bridges (see [`bridge_occlusions`]) two segments need to be one surface: 14 outline samples,
/// 28 px of occlusion (the pieces of one surface an object in front cut apart had 15 to 250 on
/// the development seeds, the pairs of different objects that passed the surface test 8 to 11).
const MIN_BRIDGES: usize = 14;

/// Pieces of one surface that an object in front cuts apart (a pen lying across a bottle, a
/// bottle across a box) join again (issue 12's misses were mostly such pieces: one click took one
/// piece). From every segment sample whose outline neighbour is in front of it (by a jump) or
/// has no depth, a straight walk (eight directions) over at most `bridge_px` of samples that are
/// in front of it, without depth or of the object in front (where it rests on the surface, a
/// contact without a jump), at least two of them in front, that lands on another segment's
/// sample on the continuation of the surface — each point within `jump + 0.1 · |Δp|` of the
/// other's tangent plane (curvature allowance), the normals (taken inside the pieces, beyond
/// their smoothing window) within 30° — is a bridge; two segments with at least
/// [`MIN_BRIDGES`] bridges between them are one (union-find). Two objects side by side are not
/// joined: between them nothing is in front. Labels are compacted; returns the number of
/// segments.
fn bridge_occlusions(
    label: &mut [u32],
    segments: usize,
    z: &[f32],
    pts: &[[f32; 3]],
    normal: &[[f32; 3]],
    (w, h, s): (usize, usize, usize),
    o: &RgbdOptions,
) -> usize {
    let max_run = (o.bridge_px as usize).div_ceil(s);
    if max_run == 0 || segments < 2 {
        return segments;
    }
    let jump = Jump::new(o);
    let cos_max = 30f32.to_radians().cos();
    // The normals are smoothed over `smooth_px + normal_px`: the one that far inside a
    // segment's outline is its own surface's.
    let back = ((o.smooth_px + o.normal_px) as usize).div_ceil(s) + 1;
    let has_n = |k: usize| normal[k] != [0.0; 3];
    let inner_normal = |k: usize, dx: i64, dy: i64| {
        let (x, y) = (
            (k % w) as i64 - dx * back as i64,
            (k / w) as i64 - dy * back as i64,
        );
        if x < 0 || y < 0 || x >= w as i64 || y >= h as i64 {
            return None;
        }
        let q = y as usize * w + x as usize;
        (label[q] == label[k] && has_n(q)).then_some(normal[q])
    };
    let dirs = [(1i64, 0i64), (0, 1), (1, 1), (-1, 1)];
    let votes: std::collections::HashMap<(u32, u32), usize> = (0..h)
        .into_par_iter()
        .fold(std::collections::HashMap::new, |mut votes, y| {
            for x in 0..w {
                let k = y * w + x;
                let a = label[k];
                if a < 2 || z[k] == 0.0 {
                    continue;
                }
                for sign in [1i64, -1] {
                    for &(dx0, dy0) in &dirs {
                        let (dx, dy) = (dx0 * sign, dy0 * sign);
                        let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                        if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                            continue;
                        }
                        // Only where the outline is an occlusion: the next sample is in front
                        // or has no depth.
                        let q1 = ny as usize * w + nx as usize;
                        if label[q1] == a
                            || (z[q1] > 0.0 && !(z[q1] < z[k] && jump.at(z[k], z[q1])))
                        {
                            continue;
                        }
                        let Some(na) = inner_normal(k, dx, dy) else {
                            continue;
                        };
                        let mut front = 0usize;
                        let mut occluder = None;
                        let mut hit = None;
                        for t in 1..=max_run as i64 + 1 {
                            let (qx, qy) = (x as i64 + dx * t, y as i64 + dy * t);
                            if qx < 0 || qy < 0 || qx >= w as i64 || qy >= h as i64 {
                                break;
                            }
                            let q = qy as usize * w + qx as usize;
                            let lq = label[q];
                            if z[q] == 0.0 {
                                continue;
                            }
                            if z[q] < z[k] && jump.at(z[k], z[q]) {
                                front += 1;
                                occluder.get_or_insert(lq);
                                continue;
                            }
                            // Where the object in front rests on the surface, its samples
                            // reach the surface's depth (a concave contact, no jump).
                            if occluder == Some(lq) {
                                continue;
                            }
                            if lq >= 2 && lq != a && t > 1 {
                                hit = Some(q);
                            }
                            break;
                        }
                        let Some(q) = hit else {
                            continue;
                        };
                        if front < 2 {
                            continue;
                        }
                        let b = label[q];
                        let Some(nb) = inner_normal(q, -dx, -dy) else {
                            continue;
                        };
                        let d = sub(pts[q], pts[k]);
                        let tol = jump.abs.max(jump.rel * z[k].min(z[q])) + 0.1 * norm(d);
                        if dot(na, d).abs() <= tol
                            && dot(nb, d).abs() <= tol
                            && dot(na, nb) >= cos_max
                        {
                            *votes.entry((a.min(b), a.max(b))).or_insert(0) += 1;
                        }
                    }
                }
            }
            votes
        })
        .reduce(std::collections::HashMap::new, |mut v1, v2| {
            for (k, n) in v2 {
                *v1.entry(k).or_insert(0) += n;
            }
            v1
        });
    if std::env::var_os("GIRTH_RGBD_DEBUG").is_some() {
        let mut v: Vec<_> = votes.iter().collect();
        v.sort_by_key(|(_, n)| std::cmp::Reverse(**n));
        eprintln!("rgbd bridges: {:?}", &v[..v.len().min(12)]);
    }
    let mut parent: Vec<u32> = (0..segments as u32 + 2).collect();
    fn root(p: &mut [u32], mut i: u32) -> u32 {
        while p[i as usize] != i {
            p[i as usize] = p[p[i as usize] as usize];
            i = p[i as usize];
        }
        i
    }
    let mut pairs: Vec<_> = votes
        .into_iter()
        .filter(|(_, n)| *n >= MIN_BRIDGES)
        .collect();
    if pairs.is_empty() {
        return segments;
    }
    pairs.sort_unstable();
    for ((a, b), _) in pairs {
        let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
        if ra != rb {
            parent[ra.max(rb) as usize] = ra.min(rb);
        }
    }
    let mut new_id = vec![0u32; segments + 2];
    new_id[SUPPORT as usize] = SUPPORT;
    let mut next = 2u32;
    for l in 2..segments as u32 + 2 {
        let r = root(&mut parent, l);
        if r == l {
            new_id[l as usize] = next;
            next += 1;
        }
    }
    for l in 2..segments as u32 + 2 {
        let r = root(&mut parent, l);
        new_id[l as usize] = new_id[r as usize];
    }
    label.par_iter_mut().for_each(|l| *l = new_id[*l as usize]);
    (next - 2) as usize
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
    /// Segments found (labels 2..segments + 2).
    segments: usize,
    normal: Vec<[f32; 3]>,
    planes: Vec<PlaneInfo>,
}

/// Sequential RANSAC on a subsample of the grid's points; each plane's samples (near it,
/// normals agreeing) become support when its outline mostly meets things in front of it
/// rather than drops behind it.
#[allow(clippy::too_many_arguments)]
fn support_planes(
    z: &[f32],
    pts: &[[f32; 3]],
    normal: &[[f32; 3]],
    w: usize,
    h: usize,
    s: usize,
    o: &RgbdOptions,
    barrier: &mut [Barrier],
) -> Vec<PlaneInfo> {
    let n = w * h;
    if w < 3 || h < 3 {
        return Vec::new();
    }
    let step = (o.ransac_step_px as usize).div_ceil(s).max(1);
    let mut sample: Vec<usize> = Vec::new();
    for y in (0..h).step_by(step) {
        for x in (0..w).step_by(step) {
            let k = y * w + x;
            if z[k] > 0.0 && normal[k][2] != 0.0 {
                sample.push(k);
            }
        }
    }
    let total_valid = z.par_iter().filter(|&&d| d > 0.0).count().max(1);
    let sample0 = sample.len();
    // Per sample, its distance tolerance to a plane (0: no depth), once for every round.
    let tol: Vec<f32> = z
        .par_iter()
        .map(|&zk| {
            if zk > 0.0 {
                o.plane_tol_m
                    .max(3.0 * o.noise_per_m * f64::from(zk).powi(2)) as f32
            } else {
                0.0
            }
        })
        .collect();
    let cos_n = o.plane_normal_deg.to_radians().cos() as f32;
    let mut planes: Vec<PlaneInfo> = Vec::new();
    let mut on_plane = vec![false; n];
    let mut taken = vec![false; n];
    let look = (o.outline_look_px as usize).div_ceil(s).max(2) as i64;
    let step_m = o.outline_step_m as f32;
    let dbg = std::env::var_os("GIRTH_RGBD_DEBUG").is_some();
    let mut tt = [0f64; 5];
    // CPU time (every thread's) per part, when debugging.
    let mut tick = {
        let mut t = if dbg { cpu_ms() } else { 0.0 };
        move |tt: &mut [f64; 5], i: usize| {
            if dbg {
                let now = cpu_ms();
                tt[i] += now - t;
                t = now;
            }
        }
    };
    for round in 0..o.max_planes {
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
        let first_support = planes.iter().find(|p| p.support);
        let steep_to_first =
            first_support.is_some_and(|p| p.plane.normal.dot(&plane.normal).abs() < 0.5);
        // A plane parallel to a support plane found before (a bin's floor below the table,
        // mostly hidden by what lies on it) needs less of the frame.
        let parallel = planes
            .iter()
            .any(|p| p.support && p.plane.normal.dot(&plane.normal).abs() >= PARALLEL_COS);
        let share = if parallel {
            o.min_support_share_parallel
        } else {
            o.min_support_share
        };
        // A bin's floor, walls and the table are parallel or steep to each other: a plane a
        // few degrees off the first support is one through objects' tops, not support.
        let aligned = first_support.is_none_or(|p| {
            let c = p.plane.normal.dot(&plane.normal).abs();
            !(0.5..PARALLEL_COS).contains(&c)
        });
        // A plane whose inliers on the subsample (one sample in `step²`) hold less than half
        // the share of the frame support needs cannot be support: neither its members nor its
        // patches and outline are needed.
        if !aligned || 2.0 * (fit.inliers.len() as f64) < share * sample0 as f64 {
            planes.push(PlaneInfo {
                plane,
                pixels: fit.inliers.len() * total_valid / sample0.max(1) * s * s,
                behind_share: f64::NAN,
                support: false,
            });
            remove_inliers(&mut sample, &fit.inliers);
            continue;
        }
        let dist = |k: usize| dot(pts[k], pnf) - off;
        let member = |k: usize| {
            tol[k] > 0.0
                && dist(k).abs() <= tol[k]
                && (normal[k][2] == 0.0 || dot(normal[k], pnf).abs() >= cos_n)
        };
        let mut count: usize = on_plane
            .par_iter_mut()
            .enumerate()
            .map(|(k, on)| {
                *on = !taken[k] && member(k);
                usize::from(*on)
            })
            .sum();
        tick(&mut tt, 0);
        let enough = |count: usize| (count as f64) >= share * total_valid as f64;
        if !enough(count) {
            // It cannot be support (its samples before the patches are an upper bound): no
            // patches, no outline.
            planes.push(PlaneInfo {
                plane,
                pixels: count * s * s,
                behind_share: f64::NAN,
                support: false,
            });
            remove_inliers(&mut sample, &fit.inliers);
            continue;
        }
        // Scattered samples near the plane are noise, not a surface on it; the rest in
        // 4-connected patches (index 0: none).
        let (pid, patches) = big_patches(
            &mut on_plane,
            w,
            h,
            o.min_plane_patch_px.div_ceil(s * s),
            &mut count,
        );
        tick(&mut tt, 1);
        // Its outline: look a few samples beyond each edge sample for a surface in front of or
        // behind the plane, per patch (one rayon task per band of rows).
        let empty = || vec![[0usize; 2]; patches + 1];
        let outline = (1..h - 1)
            .into_par_iter()
            .fold(empty, |mut outline, y| {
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
                        for st in 1..=look {
                            let (qx, qy) = (x as i64 + dx * st, y as i64 + dy * st);
                            if qx < 0 || qy < 0 || qx >= w as i64 || qy >= h as i64 {
                                break;
                            }
                            let q = qy as usize * w + qx as usize;
                            if z[q] == 0.0 || on_plane[q] || taken[q] {
                                continue;
                            }
                            let d = dist(q);
                            if d.abs() <= step_m && st < look {
                                continue;
                            }
                            let p = pid[k] as usize;
                            if d < -step_m {
                                outline[p][0] += 1;
                            } else if d > step_m {
                                outline[p][1] += 1;
                            }
                            break;
                        }
                    }
                }
                outline
            })
            .reduce(empty, |mut a, b| {
                for (x, y) in a.iter_mut().zip(b) {
                    x[0] += y[0];
                    x[1] += y[1];
                }
                a
            });
        tick(&mut tt, 2);
        let (behind, front) = outline
            .iter()
            .fold((0, 0), |(b, f), o| (b + o[0], f + o[1]));
        let behind_share = if behind + front == 0 {
            0.0
        } else {
            behind as f64 / (behind + front) as f64
        };
        let touches_border = (0..w).any(|x| on_plane[x] || on_plane[(h - 1) * w + x])
            || (0..h).any(|y| on_plane[y * w] || on_plane[y * w + w - 1]);
        let support = enough(count)
            && (behind_share <= o.max_behind_share
                || (touches_border && steep_to_first && behind_share <= o.max_behind_share_border));
        if support {
            // A patch of a support plane inside the image whose outline mostly drops behind it
            // is an object's face that happens to lie in the plane (a can's lid level with the
            // table outside the bin), not support.
            let mut border_patch = vec![false; patches + 1];
            for x in 0..w {
                border_patch[pid[x] as usize] = true;
                border_patch[pid[(h - 1) * w + x] as usize] = true;
            }
            for y in 0..h {
                border_patch[pid[y * w] as usize] = true;
                border_patch[pid[y * w + w - 1] as usize] = true;
            }
            let face: Vec<bool> = (0..=patches)
                .map(|p| {
                    let [b, f] = outline[p];
                    p > 0
                        && !border_patch[p]
                        && b > MIN_DECIDED.div_ceil(s)
                        && b as f64 > o.max_behind_share * (b + f) as f64
                })
                .collect();
            taken
                .par_iter_mut()
                .zip(barrier.par_iter_mut())
                .enumerate()
                .for_each(|(k, (t, b))| {
                    if on_plane[k] && !face[pid[k] as usize] {
                        *t = true;
                        *b = Barrier::Support;
                    }
                });
        }
        tick(&mut tt, 3);
        planes.push(PlaneInfo {
            plane,
            pixels: count * s * s,
            behind_share,
            support,
        });
        remove_inliers(&mut sample, &fit.inliers);
    }
    tick(&mut tt, 3);
    if dbg {
        eprintln!(
            "rgbd planes ({}), cpu: ransac+members {:.1} ms, patches {:.1}, outline {:.1}, marking {:.1}, rest {:.1}",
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

/// Drops the positions `inliers` (ascending) from `sample`.
fn remove_inliers(sample: &mut Vec<usize>, inliers: &[usize]) {
    let mut inl = vec![false; sample.len()];
    for &i in inliers {
        inl[i] = true;
    }
    let mut i = 0;
    sample.retain(|_| {
        i += 1;
        !inl[i - 1]
    });
}

/// [`patch_ids`] of `on` without the patches smaller than `min` samples (cleared from `on`,
/// their samples taken off `count`): ids `1..=patches`, 0 off.
fn big_patches(
    on: &mut [bool],
    w: usize,
    h: usize,
    min: usize,
    count: &mut usize,
) -> (Vec<u32>, usize) {
    let (mut id, all) = patch_ids(on, w, h);
    let mut size = vec![0usize; all + 1];
    for &i in &id {
        size[i as usize] += 1;
    }
    let mut new_id = vec![0u32; all + 1];
    let mut next = 0u32;
    for p in 1..=all {
        if size[p] >= min {
            next += 1;
            new_id[p] = next;
        } else {
            *count -= size[p];
        }
    }
    id.par_iter_mut().zip(on.par_iter_mut()).for_each(|(i, o)| {
        *i = new_id[*i as usize];
        *o &= *i != 0;
    });
    (id, next as usize)
}

/// Two planes whose normals are within 5° are parallel.
const PARALLEL_COS: f64 = 0.996;

/// A patch's outline with fewer drops than this (full-resolution px) says nothing about it
/// (noise at a corner).
const MIN_DECIDED: usize = 16;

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

/// [`fill`] of the `UNSET` pixels among `band` only (no pass over the frame): from their
/// labelled 4-neighbours, over the steps `open` admits, up to `max` steps; `dist` (all
/// `u16::MAX` at first, as this leaves it outside the band's neighbourhood) is scratch.
#[allow(clippy::too_many_arguments)]
fn fill_band(
    label: &mut [u32],
    dist: &mut [u16],
    w: usize,
    h: usize,
    band: &[usize],
    max: u16,
    open: impl Fn(usize, usize) -> bool,
) {
    let nbrs = |k: usize| {
        let (x, y) = (k % w, k / w);
        [
            (x > 0, k.wrapping_sub(1)),
            (x + 1 < w, k + 1),
            (y > 0, k.wrapping_sub(w)),
            (y + 1 < h, k + w),
        ]
    };
    let mut queue = VecDeque::new();
    let mut touched = Vec::new();
    for &k in band {
        if label[k] != UNSET {
            continue;
        }
        for (ok, q) in nbrs(k) {
            if ok && label[q] != UNSET && label[q] != NONE && dist[q] == u16::MAX {
                dist[q] = 0;
                touched.push(q);
                queue.push_back(q);
            }
        }
    }
    while let Some(k) = queue.pop_front() {
        let dk = dist[k];
        if dk >= max {
            continue;
        }
        for (ok, q) in nbrs(k) {
            if ok && dist[q] == u16::MAX && label[q] == UNSET && open(k, q) {
                dist[q] = dk + 1;
                label[q] = label[k];
                touched.push(q);
                queue.push_back(q);
            }
        }
    }
    for k in touched {
        dist[k] = u16::MAX;
    }
}

/// Multi-source BFS from the labelled pixels (neither `empty` nor [`NONE`]) into the `empty`
/// ones over the steps `k → q` that `open` admits, up to `max` steps: each gets the label of
/// the nearest labelled pixel.
fn fill(
    label: &mut [u32],
    w: usize,
    h: usize,
    max: u16,
    empty: u32,
    open: impl Fn(usize, usize) -> bool,
) {
    let n = w * h;
    let mut dist = vec![u16::MAX; n];
    let mut queue = VecDeque::new();
    for k in 0..n {
        if label[k] != empty && label[k] != NONE {
            dist[k] = 0;
            let (x, y) = (k % w, k / w);
            let edge = (x > 0 && label[k - 1] == empty)
                || (x + 1 < w && label[k + 1] == empty)
                || (y > 0 && label[k - w] == empty)
                || (y + 1 < h && label[k + w] == empty);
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
            if ok && dist[q] == u16::MAX && label[q] == empty && open(k, q) {
                dist[q] = dk + 1;
                label[q] = label[k];
                queue.push_back(q);
            }
        }
    }
}
