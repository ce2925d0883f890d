//! The ordered skeleton (paper, section III-C): pixel positions from the bottom end of the object
//! to the top, adjacent entries adjacent on the object.
//!
//! **Rod-like** ([`rod`]): Zhang–Suen thinning (a deterministic medial axis; the reference's is
//! randomised), made strictly one pixel thin; endpoints and junctions by the connectivity
//! `c = (s ⊛ [[1,1,1],[1,10,1],[1,1,1]])` (endpoint `c = 11`, junction `c > 12`); junction pixels
//! that touch are one junction; branches from an endpoint to a junction shorter than the largest
//! medial-axis diameter `d = 2 max DT` are pruned (repeated until none is); the minimum-cost path
//! (Dijkstra, step costs 1 and √2) between the endpoint pair of **longest geodesic distance** (the
//! paper takes the pair of largest vertical separation, which fails on a horizontal object); both
//! ends extended along the local slope (over `window` points) to the boundary polygon.
//!
//! **General** ([`general`]): the two PCA axes through the centroid; for each, the number of mask
//! pixels whose mirror image about the axis falls outside the mask (half the dissimilarity
//! `DS = Σ|M_p − M_r¹| + Σ|M_p − M_r²|` of the paper, since the two halves mirror each other);
//! the axis of lower score, or the first principal axis when `min/max > 0.9` or when the mask is
//! clearly elongated (principal extents `√(λ1/λ2) ≥ 2.5`; a bent elongated mask is more symmetric
//! about its short axis, which the paper's rule then wrongly picks); marched from the centroid
//! both ways in 1 px steps to the boundary polygon. [`super::measure`] lets the depth overrule
//! that choice ([`super::axis`]): a short or half-covered lying can's silhouette is longer
//! across its axis than along it, but its depth is straight along the axis and round across.
//!
//! **Order** ([`order_bottom_to_top`]): the first point is the end lower in the image (larger
//! `y`); when the two ends are within half a pixel of the same row, the left one (smaller `x`).
//! An upright object is therefore ordered bottom → top, and a horizontal one left → right.
//!
//! **Auto** ([`auto_mode`]): rod-like when the cleaned mask is elongated, `area / W² ≥ 4.5` with
//! `W` the largest inscribed diameter (a straight rod of length `L` has `L / W`; a wine bottle
//! about 3.3, a can 1–2, a disc π/4), or when its centroid lies outside it (a bent object, which
//! has no straight symmetry axis through its centre), or when its rod skeleton is at least two
//! inscribed diameters long and turns by 20° or more between its first and last thirds (a curved
//! rod such as a banana, whose taper, occlusion or cut-off ends keep `area / W²` low and its
//! centroid inside).

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use image::GrayImage;

use super::mask::CleanMask;
use super::{MeasureError, SkeletonMode};

/// `area / W²` at and above which [`auto_mode`] picks the rod construction.
pub const ELONGATION_ROD: f64 = 4.5;

/// Rod skeletons at least this many inscribed diameters long count as bent for [`auto_choice`]
/// when they turn by [`BENT_TURN_RAD`] or more (shorter ones are blobs whose medial axis turns
/// by accident of shape).
pub const BENT_MIN_LENGTH: f64 = 2.0;

/// Turning angle ([`turning_angle`]) from which a long enough rod skeleton is bent: 20°, a
/// third of what a full banana (an arc of about 80°) shows and well above the few degrees a
/// straight object's medial axis wanders.
pub const BENT_TURN_RAD: f64 = 20.0 * std::f64::consts::PI / 180.0;

/// Above this ratio of the two reflection dissimilarities the first principal axis is taken.
pub const SYMMETRY_RATIO: f64 = 0.9;

/// Principal extent ratio ([`principal_extent_ratio`]) at and above which [`general`] takes the
/// major axis whatever the reflection scores say: a bent elongated silhouette (a banana, or a
/// straight rod bent by lens distortion) is *more* symmetric about its perpendicular bisector
/// than about its length, so the paper's rule measures it across. A squat solid of revolution
/// seen from the side whose diameter exceeds 2.5 × its height is then measured along its
/// diameter (the limitation this trades for).
pub const ELONGATED_EXTENT_RATIO: f64 = 2.5;

/// A binary grid with a one-pixel zero border, indexable by `(x + 1, y + 1)` of the crop.
struct Grid {
    w: usize,
    v: Vec<u8>,
}

/// Offsets of the 8 neighbours in ring order N, NE, E, SE, S, SW, W, NW.
const RING: [(i32, i32); 8] = [
    (0, -1),
    (1, -1),
    (1, 0),
    (1, 1),
    (0, 1),
    (-1, 1),
    (-1, 0),
    (-1, -1),
];

impl Grid {
    #[cfg(test)]
    fn from_crop(crop: &GrayImage) -> Self {
        Self::from_crop_with_pixels(crop).0
    }

    /// The grid and its object pixels in raster order.
    fn from_crop_with_pixels(crop: &GrayImage) -> (Self, Vec<usize>) {
        let (cw, ch) = (crop.width() as usize, crop.height() as usize);
        let w = cw + 2;
        let mut v = vec![0u8; w * (ch + 2)];
        let mut fg = Vec::new();
        for (y, row) in crop.as_raw().chunks_exact(cw.max(1)).take(ch).enumerate() {
            let o = (y + 1) * w + 1;
            for (x, (t, &p)) in v[o..o + cw].iter_mut().zip(row).enumerate() {
                if p != 0 {
                    *t = 1;
                    fg.push(o + x);
                }
            }
        }
        (Self { w, v }, fg)
    }

    /// Index offsets of the 8 neighbours in ring order ([`RING`]).
    #[inline]
    fn offsets(&self) -> [isize; 8] {
        let w = self.w as isize;
        RING.map(|(dx, dy)| dy as isize * w + dx as isize)
    }

    #[inline]
    fn nb(&self, i: usize) -> [u8; 8] {
        let w = self.w as isize;
        let i = i as isize;
        let off = [-w, -w + 1, 1, w + 1, w, w - 1, -1, -w - 1];
        off.map(|o| self.v[(i + o) as usize])
    }

    #[inline]
    fn nb_index(&self, i: usize, k: usize) -> usize {
        let (dx, dy) = RING[k];
        (i as isize + dy as isize * self.w as isize + dx as isize) as usize
    }

    /// The 8 neighbours as bits, bit `k` = ring position `k`.
    #[inline(always)]
    fn code(&self, i: usize) -> u8 {
        let w = self.w;
        let v = &self.v;
        v[i - w]
            | v[i - w + 1] << 1
            | v[i + 1] << 2
            | v[i + w + 1] << 3
            | v[i + w] << 4
            | v[i + w - 1] << 5
            | v[i - 1] << 6
            | v[i - w - 1] << 7
    }

    /// The paper's connectivity `c = 10 s + Σ neighbours`.
    fn connectivity(&self, i: usize) -> u8 {
        10 * self.v[i] + self.nb(i).iter().sum::<u8>()
    }

    fn px(&self, i: usize, x0: u32, y0: u32) -> [f64; 2] {
        [
            (i % self.w) as f64 - 1.0 + f64::from(x0),
            (i / self.w) as f64 - 1.0 + f64::from(y0),
        ]
    }
}

/// Deletion tables of the two Zhang–Suen sub-iterations, indexed by the neighbour code.
fn thinning_tables() -> &'static [[bool; 256]; 2] {
    static TABLES: std::sync::OnceLock<[[bool; 256]; 2]> = std::sync::OnceLock::new();
    TABLES.get_or_init(|| {
        let table = |pass: usize| -> [bool; 256] {
            let mut t = [false; 256];
            for (code, out) in t.iter_mut().enumerate() {
                let n: [u8; 8] = std::array::from_fn(|k| ((code >> k) & 1) as u8);
                let b: u8 = n.iter().sum();
                let a = (0..8).filter(|&k| n[k] == 0 && n[(k + 1) % 8] == 1).count();
                // P2 = N, P4 = E, P6 = S, P8 = W.
                let (p2, p4, p6, p8) = (n[0], n[2], n[4], n[6]);
                let ok = if pass == 0 {
                    p2 * p4 * p6 == 0 && p4 * p6 * p8 == 0
                } else {
                    p2 * p4 * p8 == 0 && p2 * p6 * p8 == 0
                };
                *out = (2..=6).contains(&b) && a == 1 && ok;
            }
            t
        };
        [table(0), table(1)]
    })
}

/// Zhang–Suen thinning in place (T. Y. Zhang, C. Y. Suen, CACM 27(3), 1984), visiting only the
/// current foreground, then removal of the pixels that keep the line two pixels thick at
/// diagonal steps, so every non-junction pixel has exactly two neighbours.
#[cfg(test)]
fn thin(g: &mut Grid) {
    let fg: Vec<usize> = (0..g.v.len()).filter(|&i| g.v[i] != 0).collect();
    thin_pixels(g, fg);
}

/// [`thin`] given the object pixels `fg` in raster order; returns the skeleton's pixels, in
/// raster order.
fn thin_pixels(g: &mut Grid, fg: Vec<usize>) -> Vec<usize> {
    let tables = thinning_tables();
    let off = g.offsets();
    // Which pixels a pass must look at: only one whose neighbour code has changed since the
    // last pass with the same table can be deleted by it (the first two passes look at every
    // pixel with a background neighbour: a pixel without one is never deleted). So the pixels
    // of a pass are the object neighbours of what the two passes before deleted: the result
    // is that of scanning every pixel in every pass.
    // `fresh`: pixels looked at so far only with the other table.
    // Each object pixel's neighbour code, kept up to date as pixels go (a look is one load).
    let mut nc = vec![0u8; g.v.len()];
    for &i in &fg {
        nc[i] = g.code(i);
    }
    // Going, a pixel clears its bit in the code of its neighbour in direction `k`, where it is
    // that neighbour's neighbour in direction `k + 4`.
    let clear: [u8; 8] = std::array::from_fn(|k| !(1u8 << ((k + 4) % 8)));
    let mut fresh: Vec<usize> = fg.iter().copied().filter(|&i| nc[i] != 0xff).collect();
    let mut cand: Vec<usize> = fresh.clone();
    let mut next_fresh: Vec<usize> = Vec::new();
    // Per pixel: `GONE` for the background and deleted pixels, else the last pass (generation)
    // that listed it, so "an object pixel not listed yet in this pass" is one comparison,
    // `stamp < generation`.
    const GONE: u32 = u32::MAX;
    let mut stamp = vec![GONE; g.v.len()];
    for &i in &fg {
        stamp[i] = 0;
    }
    let mut generation = 0u32;
    let mut del: Vec<usize> = Vec::new();
    let mut pass = 0usize;
    while !cand.is_empty() {
        let t = &tables[pass % 2];
        pass += 1;
        // Every pixel of `cand` is an object pixel (the lists are filtered after deleting).
        // Written without a branch: each pixel is stored, and kept when the table says so.
        del.clear();
        del.resize(cand.len(), 0);
        let mut n = 0;
        for &i in &cand {
            del[n] = i;
            n += usize::from(t[nc[i] as usize]);
        }
        del.truncate(n);
        for &i in &del {
            g.v[i] = 0;
            stamp[i] = GONE;
        }
        generation += 1;
        next_fresh.clear();
        let (nc, stamp) = (&mut nc[..], &mut stamp[..]);
        for &i in &del {
            for (&o, &c) in off.iter().zip(&clear) {
                let j = (i as isize + o) as usize;
                nc[j] &= c;
                if stamp[j] < generation {
                    stamp[j] = generation;
                    next_fresh.push(j);
                }
            }
        }
        cand.clear();
        cand.extend_from_slice(&next_fresh);
        cand.extend(fresh.iter().copied().filter(|&i| stamp[i] < generation));
        std::mem::swap(&mut fresh, &mut next_fresh);
    }
    // Raster order for the clean-up below.
    let fg: Vec<usize> = fg.into_iter().filter(|&i| g.v[i] != 0).collect();
    // Staircase clean-up: a pixel (not an endpoint) whose neighbours stay 8-connected among
    // themselves without it is redundant. Raster order, so the result is deterministic.
    for &i in &fg {
        if g.v[i] == 0 {
            continue;
        }
        let n = g.nb(i);
        let count: u8 = n.iter().sum();
        if !(2..=4).contains(&count) {
            continue;
        }
        if ring_components(&n) == 1 {
            g.v[i] = 0;
        }
    }
    fg.into_iter().filter(|&i| g.v[i] != 0).collect()
}

/// Number of 8-connected groups among the occupied neighbours of a pixel (without the pixel).
fn ring_components(n: &[u8; 8]) -> usize {
    let mut parent = [0usize, 1, 2, 3, 4, 5, 6, 7];
    fn find(p: &mut [usize; 8], mut i: usize) -> usize {
        while p[i] != i {
            i = p[i];
        }
        i
    }
    let mut join = |a: usize, b: usize| {
        if n[a] == 1 && n[b] == 1 {
            let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
            if ra != rb {
                parent[ra.max(rb)] = ra.min(rb);
            }
        }
    };
    for k in 0..8 {
        join(k, (k + 1) % 8);
    }
    // The 4-neighbours N, E, S, W touch diagonally.
    for (a, b) in [(0, 2), (2, 4), (4, 6), (6, 0)] {
        join(a, b);
    }
    (0..8)
        .filter(|&k| n[k] == 1 && find(&mut parent, k) == k)
        .count()
}

/// Largest inscribed diameter of the cleaned mask, px (see [`CleanMask::inscribed_diameter_px`]).
pub fn max_inscribed_diameter_px(clean: &CleanMask) -> f64 {
    clean.inscribed_diameter_px
}

/// Picks the construction for `--mode auto` (see the module docs for the rule), building the rod
/// skeleton with the default window of 25 points to judge its bend.
pub fn auto_mode(clean: &CleanMask) -> SkeletonMode {
    let rod_skel = rod(clean, 25).ok();
    auto_choice(clean, rod_skel.as_deref())
}

/// Turning angle of an ordered skeleton, radians: the angle between the chord over its first
/// third and the chord over its last third (an arc of total angle `φ` gives `2φ / 3`; a
/// straight line 0). Zero for fewer than 6 points.
pub fn turning_angle(skel: &[[f64; 2]]) -> f64 {
    let n = skel.len();
    if n < 6 {
        return 0.0;
    }
    let (a, b, c, d) = (skel[0], skel[n / 3], skel[n - 1 - n / 3], skel[n - 1]);
    let u = [b[0] - a[0], b[1] - a[1]];
    let v = [d[0] - c[0], d[1] - c[1]];
    let cross = u[0] * v[1] - u[1] * v[0];
    let dot = u[0] * v[0] + u[1] * v[1];
    cross.atan2(dot).abs()
}

/// Arc length of an ordered skeleton, px.
pub fn skeleton_length_px(skel: &[[f64; 2]]) -> f64 {
    skel.windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum()
}

/// [`auto_mode`] given the rod skeleton already built (`None` when it could not be): rod when
/// `area / W² ≥` [`ELONGATION_ROD`], when the centroid lies outside the mask, or when the rod
/// skeleton is at least [`BENT_MIN_LENGTH`] inscribed diameters long and turns by at least
/// [`BENT_TURN_RAD`] ([`turning_angle`]): a curved rod (a banana), also when it tapers, is
/// partly hidden or cut, so that its area is well below `length × width`.
pub fn auto_choice(clean: &CleanMask, rod_skel: Option<&[[f64; 2]]>) -> SkeletonMode {
    let w = max_inscribed_diameter_px(clean);
    let elongation = f64::from(clean.area_px) / (w * w);
    let (c, _, _) = pca(clean);
    let bent = rod_skel.is_some_and(|s| {
        skeleton_length_px(s) >= BENT_MIN_LENGTH * w && turning_angle(s) >= BENT_TURN_RAD
    });
    if elongation >= ELONGATION_ROD || !clean.contains_f(c[0], c[1]) || bent {
        SkeletonMode::Rod
    } else {
        SkeletonMode::General
    }
}

#[derive(PartialEq)]
struct Node(f64, usize);
impl Eq for Node {}
impl PartialOrd for Node {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Node {
    fn cmp(&self, o: &Self) -> Ordering {
        // Min-heap on cost, ties by index: deterministic.
        o.0.total_cmp(&self.0).then_with(|| o.1.cmp(&self.1))
    }
}

/// Dijkstra over the skeleton pixels `pix` (grid indices; `id[i]` is the position of grid index
/// `i` in `pix`) from position `src`: distances and predecessors, by position.
fn dijkstra(g: &Grid, pix: &[usize], id: &[u32], src: usize) -> (Vec<f64>, Vec<usize>) {
    let mut dist = vec![f64::INFINITY; pix.len()];
    let mut prev = vec![usize::MAX; pix.len()];
    let mut heap = BinaryHeap::new();
    dist[src] = 0.0;
    heap.push(Node(0.0, src));
    while let Some(Node(d, p)) = heap.pop() {
        if d > dist[p] {
            continue;
        }
        for k in 0..8 {
            let j = g.nb_index(pix[p], k);
            if g.v[j] == 0 {
                continue;
            }
            let q = id[j] as usize;
            let nd = d + if k % 2 == 0 {
                1.0
            } else {
                std::f64::consts::SQRT_2
            };
            if nd < dist[q] {
                dist[q] = nd;
                prev[q] = p;
                heap.push(Node(nd, q));
            }
        }
    }
    (dist, prev)
}

/// Prunes branches from an endpoint to a junction shorter than `d_px`, until none is left;
/// `pixels` are the skeleton's in raster order, and so is what is returned.
fn prune(g: &mut Grid, d_px: f64, mut pixels: Vec<usize>) -> Vec<usize> {
    for _round in 0..32 {
        let mut removed = false;
        for &e in &pixels {
            if g.v[e] == 0 || g.connectivity(e) != 11 {
                continue;
            }
            // Walk from the endpoint to the first junction (c > 12) or the other end.
            let mut path = vec![e];
            let (mut prev, mut cur) = (usize::MAX, e);
            let mut len = 0.0;
            let reached_junction = loop {
                if cur != e && g.connectivity(cur) > 12 {
                    break true;
                }
                // The first object neighbour in ring order other than the one came from,
                // but a junction pixel if one touches (merged junctions).
                let (mut first, mut junction) = (None, None);
                for k in 0..8 {
                    let j = g.nb_index(cur, k);
                    if g.v[j] == 0 || j == prev {
                        continue;
                    }
                    first = first.or(Some((k, j)));
                    if g.connectivity(j) > 12 {
                        junction = Some((k, j));
                        break;
                    }
                }
                let Some((k, j)) = junction.or(first) else {
                    break false;
                };
                len += if k % 2 == 0 {
                    1.0
                } else {
                    std::f64::consts::SQRT_2
                };
                prev = cur;
                cur = j;
                path.push(cur);
                if path.len() > g.v.len() {
                    break false;
                }
            };
            if reached_junction && len < d_px {
                for &p in &path[..path.len() - 1] {
                    g.v[p] = 0;
                }
                removed = true;
            }
        }
        if !removed {
            break;
        }
        // Removing a branch can leave a junction two pixels thick; thin it again.
        pixels.retain(|&i| g.v[i] != 0);
        pixels = thin_pixels(g, pixels);
    }
    pixels
}

/// The rod-like skeleton, ordered bottom → top, px.
pub fn rod(clean: &CleanMask, window: usize) -> Result<Vec<[f64; 2]>, MeasureError> {
    let fail = |why: &str| MeasureError::Skeleton {
        mode: SkeletonMode::Rod,
        why: why.to_string(),
    };
    let (mut g, fg) = Grid::from_crop_with_pixels(&clean.crop);
    let pixels = thin_pixels(&mut g, fg);
    let d_px = max_inscribed_diameter_px(clean);
    let pixels = prune(&mut g, d_px, pixels);
    if pixels.is_empty() {
        return Err(fail("the medial axis is empty"));
    }
    let mut id = vec![u32::MAX; g.v.len()];
    for (k, &i) in pixels.iter().enumerate() {
        id[i] = k as u32;
    }
    // Endpoints, as positions in `pixels`.
    let ends: Vec<usize> = (0..pixels.len())
        .filter(|&k| g.connectivity(pixels[k]) == 11)
        .collect();
    let path: Vec<usize> = if pixels.len() == 1 {
        pixels.clone()
    } else {
        if ends.len() < 2 {
            return Err(fail(
                "the medial axis has no two endpoints (the object is a ring or a blob)",
            ));
        }
        // The endpoint pair of longest geodesic distance.
        let mut best: Option<(f64, usize, usize, Vec<usize>)> = None;
        for (a_i, &a) in ends.iter().enumerate() {
            let (dist, prev) = dijkstra(&g, &pixels, &id, a);
            for &b in &ends[a_i + 1..] {
                if dist[b].is_finite() && best.as_ref().is_none_or(|bb| dist[b] > bb.0 + 1e-9) {
                    best = Some((dist[b], a, b, prev.clone()));
                }
            }
        }
        let Some((_, a, b, prev)) = best else {
            return Err(fail("the medial axis is not connected"));
        };
        let mut p = vec![b];
        let mut cur = b;
        while cur != a {
            cur = prev[cur];
            p.push(cur);
        }
        p.reverse();
        p.into_iter().map(|k| pixels[k]).collect()
    };
    let pts: Vec<[f64; 2]> = path.iter().map(|&i| g.px(i, clean.x0, clean.y0)).collect();
    let pts = extend(clean, pts, window.max(1));
    Ok(order_bottom_to_top(pts))
}

/// Extends both ends along their local slope (over `window` points) to half a pixel short of the
/// boundary polygon, in 1 px steps.
fn extend(clean: &CleanMask, pts: Vec<[f64; 2]>, window: usize) -> Vec<[f64; 2]> {
    extend_with(clean, pts, [Some(window), Some(window)])
}

/// [`extend`] with the slope over `window[0]` points at the first end and `window[1]` at the
/// last; an end whose window is `None` is left as it is.
fn extend_with(clean: &CleanMask, pts: Vec<[f64; 2]>, window: [Option<usize>; 2]) -> Vec<[f64; 2]> {
    let n = pts.len();
    let dir_at_end = |from: [f64; 2], to: [f64; 2]| {
        let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
        let l = dx.hypot(dy);
        (l > 1e-9).then(|| [dx / l, dy / l])
    };
    let ray = |o: [f64; 2], d: Option<[f64; 2]>| -> Vec<[f64; 2]> {
        let Some(d) = d else { return Vec::new() };
        let Some(t) = clean.ray_exit(o, d, 0.0) else {
            return Vec::new();
        };
        let t_end = t - 0.5;
        let mut out = Vec::new();
        let mut s = 1.0;
        while s < t_end {
            out.push([o[0] + d[0] * s, o[1] + d[1] * s]);
            s += 1.0;
        }
        if t_end > 0.0 {
            out.push([o[0] + d[0] * t_end, o[1] + d[1] * t_end]);
        }
        out
    };
    if n == 1 {
        return pts;
    }
    let k = |w: usize| w.max(1).min(n - 1);
    let head = window[0].map_or_else(Vec::new, |w| ray(pts[0], dir_at_end(pts[k(w)], pts[0])));
    let tail = window[1].map_or_else(Vec::new, |w| {
        ray(pts[n - 1], dir_at_end(pts[n - 1 - k(w)], pts[n - 1]))
    });
    let mut out: Vec<[f64; 2]> = head.into_iter().rev().collect();
    out.extend(pts);
    out.extend(tail);
    out
}

/// Where [`straight_ends`] cuts a rod skeleton back: at the first point, from each end, where
/// the distance to the silhouette grows by less than this much per pixel of arc over the last
/// half-width. Along the branch into a corner of angle `α` it grows by `sin(α/2)` (0.38 for a
/// 45° corner an occluder's edge makes, 0.71 for a right angle); past the fork, along the
/// body, by nothing.
pub const END_FORK_GROWTH: f64 = 0.25;

/// Distance from `p` to the polygon's edges, px.
fn distance_to_polygon(poly: &[[f64; 2]], p: [f64; 2]) -> f64 {
    let n = poly.len();
    let mut best = f64::INFINITY;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let e = [b[0] - a[0], b[1] - a[1]];
        let l2 = e[0] * e[0] + e[1] * e[1];
        let t = if l2 > 0.0 {
            (((p[0] - a[0]) * e[0] + (p[1] - a[1]) * e[1]) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let q = [a[0] + e[0] * t - p[0], a[1] + e[1] * t - p[1]];
        best = best.min(q[0].hypot(q[1]));
    }
    best
}

/// A rod skeleton `skel` (ordered, as [`rod`] gives it) whose ends run along the body, not into
/// the corners of the object's ends: the thinning's medial axis forks where an end begins and
/// the longest path takes one branch to a corner (of a flat end, or of one an occluder cuts
/// slantwise), so the extension along its slope left the silhouette through a side or near a
/// corner, and the tip was there. Each end is cut back to the first point past the fork (where
/// the distance to the silhouette has stopped growing over the last half-width,
/// [`END_FORK_GROWTH`]; at most a quarter of the skeleton's length in) and, when the end lay more than a quarter of the local width off the
/// line from there, extended again along the slope over one local width (at least `window`
/// points) to the boundary polygon; reordered bottom to top.
pub fn straight_ends(clean: &CleanMask, skel: Vec<[f64; 2]>, window: usize) -> Vec<[f64; 2]> {
    let n = skel.len();
    if n < 3 {
        return skel;
    }
    let max_trim = 0.25 * skeleton_length_px(&skel);
    // The first index past the fork from one end (`idx` runs from that end inward), and the
    // object's local width there (twice its distance to the silhouette), px.
    let past_fork = |idx: &mut dyn Iterator<Item = usize>| -> (usize, f64) {
        let mut s = 0.0;
        // (arc, distance to the silhouette) of the points walked so far.
        let mut walked: Vec<(f64, f64)> = Vec::new();
        let mut last = (0, 0.0);
        let mut prev: Option<usize> = None;
        for i in idx {
            if let Some(p) = prev {
                s += (skel[i][0] - skel[p][0]).hypot(skel[i][1] - skel[p][1]);
            }
            prev = Some(i);
            let dt = distance_to_polygon(&clean.polygon, skel[i]);
            last = (i, 2.0 * dt);
            // The point half a local width (at least 2 px) back towards the end.
            let back = s - dt.max(2.0);
            let stalled = walked
                .iter()
                .rev()
                .find(|w| w.0 <= back)
                .is_some_and(|&(s0, dt0)| dt - dt0 < END_FORK_GROWTH * (s - s0));
            if s >= max_trim || stalled {
                break;
            }
            walked.push((s, dt));
        }
        last
    };
    let (a, wa) = past_fork(&mut (0..n));
    let (b, wb) = past_fork(&mut (0..n).rev());
    if b <= a + 1 {
        return skel;
    }
    // The slope over one local width at least: the body's direction, not the fork's.
    let win = |w: f64| (window as f64).max(w.round()).max(1.0) as usize;
    let (ka, kb) = (win(wa).min(b - a), win(wb).min(b - a));
    // Whether the end `e` lies off the line from the cut point `c` away from the inner point
    // `i` by more than a quarter of the local width `w`: the path ran into a corner. A tip
    // closer to the line is on the end's own face (a pen's narrow conical end) and stays.
    let forked = |e: [f64; 2], c: [f64; 2], i: [f64; 2], w: f64| {
        let (dx, dy) = (c[0] - i[0], c[1] - i[1]);
        let l = dx.hypot(dy);
        l > 1e-9 && ((e[0] - c[0]) * dy - (e[1] - c[1]) * dx).abs() / l > 0.25 * w
    };
    let cut_start = forked(skel[0], skel[a], skel[a + ka], wa);
    let cut_end = forked(skel[n - 1], skel[b], skel[b - kb], wb);
    if !cut_start && !cut_end {
        return skel;
    }
    let (a, b) = (
        if cut_start { a } else { 0 },
        if cut_end { b } else { n - 1 },
    );
    let windows = [cut_start.then_some(ka), cut_end.then_some(kb)];
    order_bottom_to_top(extend_with(clean, skel[a..=b].to_vec(), windows))
}

/// Reverses the points if needed so the first is lower in the image (larger `y`), or, with both
/// ends within half a pixel of one row, further left.
pub fn order_bottom_to_top(mut pts: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    if let (Some(a), Some(b)) = (pts.first(), pts.last()) {
        let flip = if (a[1] - b[1]).abs() > 0.5 {
            a[1] < b[1]
        } else {
            a[0] > b[0]
        };
        if flip {
            pts.reverse();
        }
    }
    pts
}

/// Centroid and the two principal directions (major first) of the cleaned mask, px.
pub fn pca(clean: &CleanMask) -> ([f64; 2], [f64; 2], [f64; 2]) {
    let (c, e1, e2, _) = moments(clean);
    (c, e1, e2)
}

/// The ratio of the mask's principal extents, `√(λ1 / λ2)` of its second moments (a rectangle
/// of length `L` and width `W` has `L / W`, a disc 1); infinite for a one-pixel-wide line.
pub fn principal_extent_ratio(clean: &CleanMask) -> f64 {
    moments(clean).3
}

fn moments(clean: &CleanMask) -> ([f64; 2], [f64; 2], [f64; 2], f64) {
    // One pass over the crop's rows in exact integer sums (a 1280×720 mask's `Σ x²` is under
    // 2⁵³), then the central moments from them.
    let w = clean.crop.width() as usize;
    let (mut n, mut sx, mut sy, mut sxx, mut syy, mut sxy) = (0u64, 0u64, 0u64, 0u64, 0u64, 0u64);
    if w > 0 {
        for (y, row) in clean.crop.as_raw().chunks_exact(w).enumerate() {
            let (mut rn, mut rx, mut rxx) = (0u64, 0u64, 0u64);
            for (x, &v) in row.iter().enumerate() {
                if v != 0 {
                    let x = x as u64;
                    rn += 1;
                    rx += x;
                    rxx += x * x;
                }
            }
            let y = y as u64;
            n += rn;
            sx += rx;
            sxx += rxx;
            sy += rn * y;
            syy += rn * y * y;
            sxy += rx * y;
        }
    }
    let nf = (n as f64).max(1.0);
    let (mx, my) = (sx as f64 / nf, sy as f64 / nf);
    let cxx = sxx as f64 - sx as f64 * mx;
    let cyy = syy as f64 - sy as f64 * my;
    let cxy = sxy as f64 - sx as f64 * my;
    let th = 0.5 * (2.0 * cxy).atan2(cxx - cyy);
    let e1 = [th.cos(), th.sin()];
    let e2 = [-th.sin(), th.cos()];
    // Eigenvalues of [[cxx, cxy], [cxy, cyy]].
    let (mean, dev) = (
        0.5 * (cxx + cyy),
        (0.25 * (cxx - cyy).powi(2) + cxy * cxy).sqrt(),
    );
    let (l1, l2) = (mean + dev, (mean - dev).max(0.0));
    let ratio = if l2 > 0.0 {
        (l1 / l2).sqrt()
    } else {
        f64::INFINITY
    };
    (
        [mx + f64::from(clean.x0), my + f64::from(clean.y0)],
        e1,
        e2,
        ratio,
    )
}

/// Mask pixels whose mirror image about the line through `c` along unit `a` is outside the mask.
pub fn reflection_dissimilarity(clean: &CleanMask, c: [f64; 2], a: [f64; 2]) -> u64 {
    let mut count = 0;
    for (x, y, p) in clean.crop.enumerate_pixels() {
        if p.0[0] == 0 {
            continue;
        }
        let v = [
            f64::from(x + clean.x0) - c[0],
            f64::from(y + clean.y0) - c[1],
        ];
        let d = v[0] * a[0] + v[1] * a[1];
        let r = [2.0 * d * a[0] - v[0], 2.0 * d * a[1] - v[1]];
        if !clean.contains_f(c[0] + r[0], c[1] + r[1]) {
            count += 1;
        }
    }
    count
}

fn general_fail(why: &str) -> MeasureError {
    MeasureError::Skeleton {
        mode: SkeletonMode::General,
        why: why.to_string(),
    }
}

/// The general construction's candidate axes ([`general_axes`]), px.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeneralAxes {
    /// The mask's centroid.
    pub centre: [f64; 2],
    /// The symmetry axis the silhouette chooses (unit).
    pub axis: [f64; 2],
    /// The other principal direction (unit).
    pub other: [f64; 2],
}

/// The general construction's centroid, its symmetry axis by the silhouette (see the module
/// docs) and the other principal direction, which [`super::axis::choose`] may take instead
/// from the depth (a lying can half covered shows a silhouette 3 × longer across its axis than
/// along it).
pub fn general_axes(clean: &CleanMask) -> Result<GeneralAxes, MeasureError> {
    let (c, e1, e2, ratio) = moments(clean);
    if !clean.contains_f(c[0], c[1]) {
        return Err(general_fail(
            "the centroid lies outside the mask (a bent object: use rod mode)",
        ));
    }
    // An elongated mask takes its long axis whatever the symmetry says (no need to count it).
    if ratio >= ELONGATED_EXTENT_RATIO {
        return Ok(GeneralAxes {
            centre: c,
            axis: e1,
            other: e2,
        });
    }
    let ds1 = reflection_dissimilarity(clean, c, e1) as f64;
    let ds2 = reflection_dissimilarity(clean, c, e2) as f64;
    let (lo, hi) = (ds1.min(ds2), ds1.max(ds2));
    let (axis, other) = if hi == 0.0 || lo / hi > SYMMETRY_RATIO || ds1 <= ds2 {
        (e1, e2)
    } else {
        (e2, e1)
    };
    Ok(GeneralAxes {
        centre: c,
        axis,
        other,
    })
}

/// The general (symmetry-axis) skeleton, ordered bottom → top, px.
pub fn general(clean: &CleanMask) -> Result<Vec<[f64; 2]>, MeasureError> {
    let g = general_axes(clean)?;
    general_along(clean, g.centre, g.axis)
}

/// The general skeleton through the centroid `c` along the unit direction `axis`, marched both
/// ways in 1 px steps to the boundary polygon, ordered bottom → top, px.
pub fn general_along(
    clean: &CleanMask,
    c: [f64; 2],
    axis: [f64; 2],
) -> Result<Vec<[f64; 2]>, MeasureError> {
    let march = |d: [f64; 2]| -> Vec<[f64; 2]> {
        let t = clean.ray_exit(c, d, 0.0).unwrap_or(0.0) - 0.5;
        let mut out = Vec::new();
        let mut s = 1.0;
        while s < t {
            out.push([c[0] + d[0] * s, c[1] + d[1] * s]);
            s += 1.0;
        }
        if t > 0.0 {
            out.push([c[0] + d[0] * t, c[1] + d[1] * t]);
        }
        out
    };
    let mut pts: Vec<[f64; 2]> = march([-axis[0], -axis[1]]).into_iter().rev().collect();
    pts.push(c);
    pts.extend(march(axis));
    if pts.len() < 2 {
        return Err(general_fail("the symmetry axis is shorter than a pixel"));
    }
    Ok(order_bottom_to_top(pts))
}

#[cfg(test)]
mod tests {
    use super::super::mask::clean;
    use super::*;
    use image::Luma;

    fn disc_mask(w: u32, h: u32, cx: f64, cy: f64, r: f64) -> GrayImage {
        GrayImage::from_fn(w, h, |x, y| {
            Luma([if (f64::from(x) - cx).hypot(f64::from(y) - cy) <= r {
                255
            } else {
                0
            }])
        })
    }

    /// A 160 × 20 px bar in a 200 × 100 image (transposed when upright).
    fn bar(horizontal: bool) -> GrayImage {
        let (w, h) = if horizontal { (200, 100) } else { (100, 200) };
        GrayImage::from_fn(w, h, |x, y| {
            let (a, b) = if horizontal { (x, y) } else { (y, x) };
            Luma([if (20..180).contains(&a) && (40..60).contains(&b) {
                255
            } else {
                0
            }])
        })
    }

    #[test]
    fn staircase_pixels_are_removed_but_lines_kept() {
        // N and E set: removable; W and E only: a line, kept.
        assert_eq!(ring_components(&[1, 0, 1, 0, 0, 0, 0, 0]), 1);
        assert_eq!(ring_components(&[0, 0, 1, 0, 0, 0, 1, 0]), 2);
    }

    #[test]
    fn rod_skeleton_of_a_bar_spans_it_and_is_ordered() {
        let m = bar(false);
        let c = clean(&m, 1).unwrap();
        let s = rod(&c, 25).unwrap();
        let (a, b) = (s[0], s[s.len() - 1]);
        assert!(a[1] > b[1], "bottom first");
        // Ends half a pixel inside the silhouette rows 19.5 and 179.5.
        assert!(
            (a[1] - 179.0).abs() < 1.0 && (b[1] - 20.0).abs() < 1.0,
            "{a:?} {b:?}"
        );
        assert!(
            s.iter().all(|p| (p[0] - 49.5).abs() <= 1.0),
            "on the centre line"
        );
    }

    /// A wide bar (600 × 80 px, flat ends), and the same with its right end cut slantwise (an
    /// occluder's edge at 45°, leaving a 45° corner): the thinning's path runs into a corner
    /// of that end, so the extended skeleton left the silhouette there, over 30 px off the
    /// centre line; with [`straight_ends`] it runs along the centre line to where that meets
    /// the cut. The flat ends, which the path already meets in their middle, stay as they were.
    #[test]
    fn straight_ends_run_a_wide_bars_skeleton_to_the_middle_of_its_ends() {
        for slant in [false, true] {
            // Rows 60..140 (centre line y = 99.5), columns 40..640; the slant removes x + (y −
            // 60) ≥ 660, so the centre line meets it at x = 660 − 39.5 = 620.5.
            let m = GrayImage::from_fn(700, 200, |x, y| {
                let inside = (40..640).contains(&x) && (60..140).contains(&y);
                let cut = slant && y >= 60 && x + (y - 60) >= 660;
                Luma([if inside && !cut { 255 } else { 0 }])
            });
            let c = clean(&m, 1).unwrap();
            let by_x = |s: &[[f64; 2]]| {
                let (p, q) = (s[0], s[s.len() - 1]);
                if p[0] < q[0] { (p, q) } else { (q, p) }
            };
            let raw = rod(&c, 25).unwrap();
            let s = straight_ends(&c, raw.clone(), 25);
            let ((ra, rb), (a, b)) = (by_x(&raw), by_x(&s));
            let off = |p: [f64; 2]| (p[1] - 99.5).abs();
            if slant {
                assert!(off(rb) > 10.0, "the raw path ends in the corner: {rb:?}");
            } else {
                assert_eq!(raw, s, "flat ends met in their middle stay");
            }
            // On the centre line (±1.5 px: the path's pixels are whole, the polygon is moved
            // onto the expected silhouette), half a pixel short of the boundary.
            let right_x = if slant { 620.5 } else { 639.5 };
            assert!(
                off(a) <= 1.5 && off(b) <= 1.5,
                "slant {slant}: ends {a:?} {b:?} (raw {ra:?} {rb:?})"
            );
            assert!(
                (a[0] - 40.0).abs() <= 1.5 && (b[0] - right_x).abs() <= 1.5,
                "slant {slant}: ends {a:?} {b:?} (raw {ra:?} {rb:?})"
            );
        }
    }

    #[test]
    fn horizontal_bar_is_ordered_left_to_right() {
        let c = clean(&bar(true), 1).unwrap();
        let s = rod(&c, 25).unwrap();
        assert!(s[0][0] < s[s.len() - 1][0]);
        let g = general(&c).unwrap();
        assert!(g[0][0] < g[g.len() - 1][0]);
    }

    #[test]
    fn pruning_removes_short_spurs_keeps_long_arms() {
        // A bar with a short bump: no branch survives but the main line.
        let mut m = bar(false);
        for y in 90..96 {
            for x in 60..66 {
                m.put_pixel(x, y, Luma([255]));
            }
        }
        let c = clean(&m, 1).unwrap();
        let s = rod(&c, 25).unwrap();
        assert!(
            s.iter().all(|p| p[0] < 61.0),
            "the bump's branch was pruned"
        );
        assert!((s[0][1] - s[s.len() - 1][1]).abs() > 150.0);
    }

    #[test]
    fn a_long_side_arm_survives_pruning_but_the_path_takes_the_longest_pair() {
        // A 20 px bar from y = 20 to 280 and a 20 px arm from its middle to the upper right, 100 px
        // long: bottom → top (260 px) is longer than bottom → arm tip (≈ 230 px).
        let m = GrayImage::from_fn(300, 300, |x, y| {
            let (fx, fy) = (f64::from(x), f64::from(y));
            let bar = (90.0..110.0).contains(&fx) && (20.0..280.0).contains(&fy);
            // Arm along (1, −1)/√2 from (100, 150).
            let (u, v) = (
                (fx - 100.0 - (fy - 150.0)) / 2f64.sqrt(),
                (fx - 100.0 + (fy - 150.0)) / 2f64.sqrt(),
            );
            let arm = (0.0..100.0).contains(&u) && v.abs() < 10.0;
            Luma([if bar || arm { 255 } else { 0 }])
        });
        let c = clean(&m, 1).unwrap();
        let (mut g, fg) = Grid::from_crop_with_pixels(&c.crop);
        let pixels = thin_pixels(&mut g, fg);
        prune(&mut g, c.inscribed_diameter_px, pixels);
        let ends = (0..g.v.len())
            .filter(|&i| g.v[i] != 0 && g.connectivity(i) == 11)
            .count();
        assert_eq!(ends, 3, "bar ends and the arm tip survive pruning");
        let s = rod(&c, 25).unwrap();
        assert!(
            s.iter().all(|p| (p[0] - 99.5).abs() < 3.0),
            "the path stays on the bar"
        );
        assert!(s[0][1] > 275.0 && s[s.len() - 1][1] < 25.0);
    }

    #[test]
    fn general_axis_of_an_upright_ellipse_is_vertical() {
        let m = GrayImage::from_fn(200, 300, |x, y| {
            let (dx, dy) = (
                (f64::from(x) - 100.0) / 40.0,
                (f64::from(y) - 150.0) / 100.0,
            );
            Luma([if dx * dx + dy * dy <= 1.0 { 255 } else { 0 }])
        });
        let c = clean(&m, 1).unwrap();
        let s = general(&c).unwrap();
        assert!(s.iter().all(|p| (p[0] - 100.0).abs() < 0.5));
        assert!((s[0][1] - s[s.len() - 1][1]).abs() > 195.0);
    }

    #[test]
    fn auto_picks_rod_for_bars_general_for_discs() {
        let c = clean(&bar(false), 1).unwrap();
        assert_eq!(auto_mode(&c), SkeletonMode::Rod);
        let c = clean(&disc_mask(100, 100, 50.0, 50.0, 30.0), 1).unwrap();
        assert_eq!(auto_mode(&c), SkeletonMode::General);
        // A bent band (a half annulus): its centroid is outside it.
        let m = GrayImage::from_fn(200, 200, |x, y| {
            let r = (f64::from(x) - 100.0).hypot(f64::from(y) - 100.0);
            Luma([if (60.0..80.0).contains(&r) && y < 100 {
                255
            } else {
                0
            }])
        });
        let c = clean(&m, 1).unwrap();
        assert_eq!(auto_mode(&c), SkeletonMode::Rod);
    }

    #[test]
    fn auto_picks_rod_for_a_tapered_banana_that_the_area_rule_misses() {
        // A band along an 80° arc of radius 150 px, 50 px wide in the middle, tapering as
        // √sin(π t) (at least 0.3) to the tips: area / W² ≈ 3.5 and its centroid lies inside,
        // so only the bend of its rod skeleton tells it is a rod.
        let (cx, cy, rr) = (200.0, 260.0, 150.0);
        let half_span = 40f64.to_radians();
        let m = GrayImage::from_fn(400, 300, |x, y| {
            let (dx, dy) = (f64::from(x) - cx, f64::from(y) - cy);
            let a = dx.atan2(-dy);
            let t = (a + half_span) / (2.0 * half_span);
            let inside = (0.0..=1.0).contains(&t) && {
                let h = 25.0 * (std::f64::consts::PI * t).sin().sqrt().max(0.3);
                (dx.hypot(dy) - rr).abs() <= h
            };
            Luma([if inside { 255 } else { 0 }])
        });
        let c = clean(&m, 1).unwrap();
        let w = max_inscribed_diameter_px(&c);
        let (centroid, _, _) = pca(&c);
        assert!(f64::from(c.area_px) / (w * w) < ELONGATION_ROD);
        assert!(c.contains_f(centroid[0], centroid[1]));
        let skel = rod(&c, 25).unwrap();
        assert!(
            turning_angle(&skel) > BENT_TURN_RAD,
            "{}",
            turning_angle(&skel)
        );
        assert_eq!(auto_mode(&c), SkeletonMode::Rod);
        // A straight 3:1 bar of the same width stays general.
        let bar = GrayImage::from_fn(300, 300, |x, y| {
            Luma([if (125..175).contains(&x) && (75..225).contains(&y) {
                255
            } else {
                0
            }])
        });
        let c = clean(&bar, 1).unwrap();
        assert_eq!(auto_mode(&c), SkeletonMode::General);
    }

    /// Zhang–Suen thinning as first written: every candidate kept while it is an object pixel,
    /// the grid scanned for the object pixels; the reference of [`thin_pixels`].
    fn thin_reference(g: &mut Grid) {
        let tables = thinning_tables();
        let fg: Vec<usize> = (0..g.v.len()).filter(|&i| g.v[i] != 0).collect();
        let mut cand: Vec<usize> = fg.iter().copied().filter(|&i| g.code(i) != 0xff).collect();
        let mut stamp = vec![0u32; g.v.len()];
        let mut generation = 0u32;
        let mut idle_passes = 0;
        let mut pass = 0usize;
        while idle_passes < 2 {
            let t = &tables[pass % 2];
            pass += 1;
            let del: Vec<usize> = cand
                .iter()
                .copied()
                .filter(|&i| g.v[i] != 0 && t[g.code(i) as usize])
                .collect();
            for &i in &del {
                g.v[i] = 0;
            }
            if del.is_empty() {
                idle_passes += 1;
                continue;
            }
            idle_passes = 0;
            generation += 1;
            let mut next: Vec<usize> = Vec::new();
            for &i in &cand {
                if g.v[i] != 0 && stamp[i] != generation {
                    stamp[i] = generation;
                    next.push(i);
                }
            }
            for &i in &del {
                for k in 0..8 {
                    let j = g.nb_index(i, k);
                    if g.v[j] != 0 && stamp[j] != generation {
                        stamp[j] = generation;
                        next.push(j);
                    }
                }
            }
            cand = next;
        }
        let fg: Vec<usize> = fg.into_iter().filter(|&i| g.v[i] != 0).collect();
        for &i in &fg {
            if g.v[i] == 0 {
                continue;
            }
            let n = g.nb(i);
            let count: u8 = n.iter().sum();
            if (2..=4).contains(&count) && ring_components(&n) == 1 {
                g.v[i] = 0;
            }
        }
    }

    /// Random blobs (discs and rectangles, with holes) on a 60 × 40 crop.
    fn blob(shapes: &[(u32, u32, u32, u32, bool)]) -> GrayImage {
        GrayImage::from_fn(60, 40, |x, y| {
            let mut on = false;
            for &(cx, cy, a, b, disc) in shapes {
                let inside = if disc {
                    (f64::from(x) - f64::from(cx)).hypot(f64::from(y) - f64::from(cy))
                        <= f64::from(a.max(b))
                } else {
                    x.abs_diff(cx) <= a && y.abs_diff(cy) <= b
                };
                // Odd shapes add, even ones (after the first) cut holes.
                if inside {
                    on = !on || shapes.len() < 3;
                }
            }
            Luma([if on { 255 } else { 0 }])
        })
    }

    proptest::proptest! {
        /// The thinning that looks only at the neighbours of the last two passes' deletions
        /// leaves the skeleton that the first-written thinning leaves, pixel for pixel, and
        /// says which pixels those are in raster order; and so does pruning after it.
        #[test]
        fn thinning_matches_the_reference(
            shapes in proptest::collection::vec((0u32..60, 0u32..40, 1u32..20, 1u32..14, proptest::bool::ANY), 1..5),
        ) {
            let crop = blob(&shapes);
            let (mut g, fg) = Grid::from_crop_with_pixels(&crop);
            let mut want = Grid::from_crop(&crop);
            thin_reference(&mut want);
            let pixels = thin_pixels(&mut g, fg);
            proptest::prop_assert_eq!(&g.v, &want.v);
            let listed: Vec<usize> = (0..g.v.len()).filter(|&i| g.v[i] != 0).collect();
            proptest::prop_assert_eq!(&pixels, &listed);
            let pruned = prune(&mut g, 6.0, pixels);
            let listed: Vec<usize> = (0..g.v.len()).filter(|&i| g.v[i] != 0).collect();
            proptest::prop_assert_eq!(pruned, listed);
        }

        /// Thinning invariants on random blobs: the skeleton is a subset of the object, thinning
        /// it again changes nothing, and it is one pixel thin (no 2 × 2 block survives).
        #[test]
        fn thinning_is_a_thin_idempotent_subset(
            rects in proptest::collection::vec((0u32..30, 0u32..20, 1u32..20, 1u32..14), 1..4),
        ) {
            let mut crop = GrayImage::new(32, 22);
            for (x, y, w, h) in rects {
                for yy in y..(y + h).min(22) {
                    for xx in x..(x + w).min(32) {
                        crop.put_pixel(xx, yy, image::Luma([255]));
                    }
                }
            }
            let mut g = Grid::from_crop(&crop);
            let before = g.v.clone();
            thin(&mut g);
            let once = g.v.clone();
            proptest::prop_assert!(once.iter().zip(&before).all(|(a, b)| *a <= *b), "not a subset");
            thin(&mut g);
            proptest::prop_assert_eq!(&g.v, &once, "thinning twice changed the skeleton");
            let w = g.w;
            for i in 0..once.len() - w - 1 {
                proptest::prop_assert!(
                    !(once[i] == 1 && once[i + 1] == 1 && once[i + w] == 1 && once[i + w + 1] == 1),
                    "a 2 x 2 block at {}", i
                );
            }
        }
    }
}

#[cfg(test)]
mod diagonal_tests {
    use super::*;
    use image::Luma;

    /// Zhang–Suen thinning is known to erase two-pixel-thick diagonal lines; this one keeps a
    /// thin diagonal bridge whole: two 20 px bars joined by a strip 1–4 px wide at 30°, 45° and
    /// 60° thin to one connected skeleton (issue 16 found a marker pen's diagonal branch gone
    /// on seed 9972; on the fit seeds no such loss was found, and plain diagonal bands and
    /// bridges keep their skeleton).
    #[test]
    fn a_thin_diagonal_bridge_keeps_its_skeleton_connected() {
        for w in [1.0f64, 2.0, 3.0, 4.0] {
            for deg in [30.0f64, 45.0, 60.0] {
                let (c, s) = (deg.to_radians().cos(), deg.to_radians().sin());
                let (bx, by) = (100.0 + 150.0 * c, 50.0 + 150.0 * s);
                let m = GrayImage::from_fn(300, 300, |x, y| {
                    let (fx, fy) = (f64::from(x), f64::from(y));
                    let a = (20.0..100.0).contains(&fx) && (40.0..60.0).contains(&fy);
                    let b = (bx..bx + 80.0).contains(&fx) && (by - 10.0..by + 10.0).contains(&fy);
                    let (dx, dy) = (fx - 100.0, fy - 50.0);
                    let (u, v) = (dx * c + dy * s, -dx * s + dy * c);
                    let strip = (0.0..=150.0).contains(&u) && v.abs() <= w / 2.0;
                    Luma([if a || b || strip { 255 } else { 0 }])
                });
                let (mut g, fg) = Grid::from_crop_with_pixels(&m);
                let px = thin_pixels(&mut g, fg);
                // The skeleton's 8-connected pieces.
                let on: std::collections::HashSet<usize> = px.iter().copied().collect();
                let mut seen = std::collections::HashSet::new();
                let mut pieces = 0;
                for &p in &px {
                    if !seen.insert(p) {
                        continue;
                    }
                    pieces += 1;
                    let mut stack = vec![p];
                    while let Some(q) = stack.pop() {
                        for k in 0..8 {
                            let j = g.nb_index(q, k);
                            if on.contains(&j) && seen.insert(j) {
                                stack.push(j);
                            }
                        }
                    }
                }
                assert_eq!(pieces, 1, "strip {w} px at {deg}°: {pieces} pieces");
                // It reaches both bars.
                let xs: Vec<f64> = px.iter().map(|&i| g.px(i, 0, 0)[0]).collect();
                let (lo, hi) = xs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, &x| {
                    (a.0.min(x), a.1.max(x))
                });
                assert!(
                    lo < 45.0 && hi > bx + 40.0,
                    "strip {w} px at {deg}°: {lo}..{hi}"
                );
            }
        }
    }
}
