//! Mask clean-up (paper, section III-B) and the sub-pixel boundary polygon.
//!
//! Steps, in order: drop 8-connected components smaller than `min_area_px`; keep the largest;
//! 3×3 opening then 3×3 closing; the outer contour of the largest remaining region (Suzuki–Abe);
//! Ramer–Douglas–Peucker at `ε = 0.001 × perimeter`; fill. All of it runs on the mask's
//! bounding box plus a margin, never on the whole frame.
//!
//! The contour runs through the *centres* of the boundary pixels, which lie inside the true
//! silhouette: along an edge of unit normal `n`, a boundary pixel centre is between 0 and
//! `max(|n_x|, |n_y|)` px inside it (0.5 px on average for an axis-aligned edge). A 46 px wide rod
//! measured between contour points would read about 1 px (2 %) narrow, so every polygon edge is
//! moved outward by `max(|n_x|, |n_y|) / 2` px, the expected position of the silhouette between the
//! last pixel centre inside and the first outside. That polygon is [`CleanMask::polygon`].

use image::{GrayImage, Luma};
use imageproc::geometry::{approximate_polygon_dp, arc_length};
use imageproc::point::Point;

use super::MeasureError;
use crate::io::Mask;

/// Pixels of margin kept around the bounding box, so opening and closing see background.
const MARGIN_PX: u32 = 4;

/// The cleaned mask, cropped to its bounding box, and its boundary polygon.
#[derive(Debug, Clone, PartialEq)]
pub struct CleanMask {
    /// Column of the crop's left edge in the full image, px.
    pub x0: u32,
    /// Row of the crop's top edge in the full image, px.
    pub y0: u32,
    /// The filled polygon over the crop (255 = object).
    pub crop: GrayImage,
    /// The boundary polygon in full-image px, oriented to a positive shoelace area (clockwise on
    /// screen, y being down), moved outward onto the expected silhouette (see the module docs).
    pub polygon: Vec<[f64; 2]>,
    /// Object pixels in the cleaned mask.
    pub area_px: u32,
    /// Largest inscribed diameter, px: twice the largest Euclidean distance from an object pixel
    /// centre to the silhouette (the nearest background pixel centre, less half a pixel).
    pub inscribed_diameter_px: f64,
}

impl CleanMask {
    /// Whether full-image pixel `(x, y)` is in the cleaned object.
    #[inline]
    pub fn contains(&self, x: i64, y: i64) -> bool {
        let (cx, cy) = (x - i64::from(self.x0), y - i64::from(self.y0));
        if cx < 0
            || cy < 0
            || cx >= i64::from(self.crop.width())
            || cy >= i64::from(self.crop.height())
        {
            return false;
        }
        self.crop.get_pixel(cx as u32, cy as u32).0[0] != 0
    }

    /// Whether the pixel nearest to a sub-pixel position is in the object.
    #[inline]
    pub fn contains_f(&self, x: f64, y: f64) -> bool {
        crate::io::image::pixel_of(x, y).is_some_and(|(x, y)| self.contains(x, y))
    }

    /// The cleaned mask at full size (for overlays and tests).
    pub fn to_full(&self, width: u32, height: u32) -> Mask {
        let mut m = GrayImage::new(width, height);
        for (x, y, p) in self.crop.enumerate_pixels() {
            let (fx, fy) = (x + self.x0, y + self.y0);
            if p.0[0] != 0 && fx < width && fy < height {
                m.put_pixel(fx, fy, Luma([255]));
            }
        }
        m
    }

    /// The nearest crossing, at distance `t > min_t` px, of the ray `o + t d` with the polygon,
    /// or `None` if the ray leaves without crossing it (`d` need not be unit; `t` is in units of
    /// `|d|`).
    pub fn ray_exit(&self, o: [f64; 2], d: [f64; 2], min_t: f64) -> Option<f64> {
        ray_polygon(&self.polygon, o, d, min_t)
    }
}

/// The smallest `t > min_t` with `o + t d` on an edge of `poly`.
pub(crate) fn ray_polygon(poly: &[[f64; 2]], o: [f64; 2], d: [f64; 2], min_t: f64) -> Option<f64> {
    let n = poly.len();
    let mut best: Option<f64> = None;
    for i in 0..n {
        let a = poly[i];
        let b = poly[(i + 1) % n];
        let e = [b[0] - a[0], b[1] - a[1]];
        let den = d[0] * e[1] - d[1] * e[0];
        if den.abs() < 1e-12 {
            continue;
        }
        let w = [a[0] - o[0], a[1] - o[1]];
        let t = (w[0] * e[1] - w[1] * e[0]) / den;
        let s = (w[0] * d[1] - w[1] * d[0]) / den;
        if (0.0..=1.0).contains(&s) && t > min_t && best.is_none_or(|bt| t < bt) {
            best = Some(t);
        }
    }
    best
}

/// The inclusive bounding box `[x_min, y_min, x_max, y_max]` of a mask's non-zero pixels, px;
/// `None` for an empty mask. Every pixel is looked at once, 32 at a time (four 8-byte words
/// OR-ed): before the first object row by a search from the left and one from the right that
/// stop at the first set block; after it, only the stretches left of `xmin` and right of `xmax`
/// are searched for a pixel that widens the box, and the stretch between them only for whether
/// the row has any object pixel (for `ymax`).
pub fn bounding_box(mask: &Mask) -> Option<[u32; 4]> {
    let w = mask.width() as usize;
    if w == 0 {
        return None;
    }
    let (mut xmin, mut ymin, mut xmax, mut ymax) = (usize::MAX, usize::MAX, 0usize, 0usize);
    for (y, row) in mask.as_raw().chunks_exact(w).enumerate() {
        if xmin == usize::MAX {
            let Some(first) = first_set(row) else {
                continue;
            };
            xmin = first;
            xmax = last_set(row).expect("the row has a set pixel");
            ymin = y;
            ymax = y;
            continue;
        }
        let left = first_set(&row[..xmin]);
        let right = last_set(&row[xmax + 1..]);
        if left.is_none() && right.is_none() && !any_set(&row[xmin..=xmax]) {
            continue;
        }
        if let Some(first) = left {
            xmin = first;
        }
        if let Some(last) = right {
            xmax += 1 + last;
        }
        ymax = y;
    }
    (xmin != usize::MAX).then_some([xmin as u32, ymin as u32, xmax as u32, ymax as u32])
}

/// Pixels per block of [`first_set`], [`last_set`], [`first_clear`] and [`any_set`].
const SCAN_BLOCK: usize = 32;

/// The block's four 8-byte words, little-endian (byte `i` of a word is pixel `i` of it).
#[inline]
fn words(b: &[u8]) -> [u64; 4] {
    std::array::from_fn(|k| u64::from_le_bytes(b[8 * k..8 * k + 8].try_into().expect("8 bytes")))
}

/// Per 8-byte word, a bit 7 of byte `i` set for the zero bytes, exact for the lowest one
/// (bytes above a zero one may be flagged too): the classic `haszero` test.
#[inline]
fn zero_bytes(v: u64) -> u64 {
    const LO: u64 = 0x0101_0101_0101_0101;
    const HI: u64 = 0x8080_8080_8080_8080;
    v.wrapping_sub(LO) & !v & HI
}

/// Whether any byte of `r` is non-zero, 32 at a time.
fn any_set(r: &[u8]) -> bool {
    let blocks = r.chunks_exact(SCAN_BLOCK);
    let tail = blocks.remainder();
    blocks
        .map(|b| words(b).iter().fold(0, |a, &v| a | v))
        .fold(0, |a, v| a | v)
        != 0
        || tail.iter().any(|&v| v != 0)
}

/// How many bytes of `r` are non-zero: per block of 128, a sum of 0/1 bytes (which fits a
/// byte, so the sum takes 16 or 32 bytes an instruction).
fn count_set(r: &[u8]) -> u32 {
    r.chunks(128)
        .map(|b| u32::from(b.iter().map(|&v| u8::from(v != 0)).sum::<u8>()))
        .sum()
}

/// The index of the first non-zero byte of `r` (`position`, found a block at a time).
fn first_set(r: &[u8]) -> Option<usize> {
    let blocks = r.chunks_exact(SCAN_BLOCK);
    let tail = blocks.remainder();
    for (k, b) in blocks.enumerate() {
        let ws = words(b);
        if ws.iter().fold(0, |a, &v| a | v) != 0 {
            let (j, v) = ws.iter().enumerate().find(|(_, v)| **v != 0)?;
            return Some(k * SCAN_BLOCK + 8 * j + (v.trailing_zeros() / 8) as usize);
        }
    }
    let start = r.len() - tail.len();
    tail.iter().position(|&v| v != 0).map(|i| start + i)
}

/// The index of the last non-zero byte of `r` (`rposition`, found a block at a time).
fn last_set(r: &[u8]) -> Option<usize> {
    let blocks = r.rchunks_exact(SCAN_BLOCK);
    let head = blocks.remainder();
    for (k, b) in blocks.enumerate() {
        let ws = words(b);
        if ws.iter().fold(0, |a, &v| a | v) != 0 {
            let (j, v) = ws.iter().enumerate().rev().find(|(_, v)| **v != 0)?;
            let start = r.len() - (k + 1) * SCAN_BLOCK;
            return Some(start + 8 * j + 7 - (v.leading_zeros() / 8) as usize);
        }
    }
    head.iter().rposition(|&v| v != 0)
}

/// The index of the first zero byte of `r` (`position(|&v| v == 0)`, found a block at a time).
fn first_clear(r: &[u8]) -> Option<usize> {
    let blocks = r.chunks_exact(SCAN_BLOCK);
    let tail = blocks.remainder();
    for (k, b) in blocks.enumerate() {
        let zs = words(b).map(zero_bytes);
        if zs.iter().fold(0, |a, &v| a | v) != 0 {
            let (j, z) = zs.iter().enumerate().find(|(_, z)| **z != 0)?;
            return Some(k * SCAN_BLOCK + 8 * j + (z.trailing_zeros() / 8) as usize);
        }
    }
    let start = r.len() - tail.len();
    tail.iter().position(|&v| v == 0).map(|i| start + i)
}

/// Cleans a mask as section III-B describes and returns it with its boundary polygon.
///
/// `min_area_px`: components smaller than this are removed before the largest is kept.
/// Errors with [`MeasureError::EmptyMask`] when nothing is left.
pub fn clean(mask: &Mask, min_area_px: u32) -> Result<CleanMask, MeasureError> {
    let (w, h) = mask.dimensions();
    let empty = || MeasureError::EmptyMask { min_area_px };
    let [xmin, ymin, xmax, ymax] = bounding_box(mask).ok_or_else(empty)?;
    let x0 = xmin.saturating_sub(MARGIN_PX);
    let y0 = ymin.saturating_sub(MARGIN_PX);
    let x1 = (xmax + MARGIN_PX).min(w - 1);
    let y1 = (ymax + MARGIN_PX).min(h - 1);
    let (cw, ch) = (x1 - x0 + 1, y1 - y0 + 1);
    let mut crop = GrayImage::new(cw, ch);
    {
        let (src, fw) = (mask.as_raw(), w as usize);
        let (cwu, x0u) = (cw as usize, x0 as usize);
        for (y, out) in crop.chunks_exact_mut(cwu).enumerate() {
            let row = (y + y0 as usize) * fw + x0u;
            for (o, &v) in out.iter_mut().zip(&src[row..row + cwu]) {
                *o = if v != 0 { 255 } else { 0 };
            }
        }
    }

    // Components: drop the small ones, keep the largest (ties: lowest label = first in raster order).
    let largest = largest_component(&crop, min_area_px).ok_or_else(empty)?;

    // 3×3 opening then closing (the L∞ ball of radius 1; as imageproc's `open`/`close` with
    // `Norm::LInf, 1`, done here as separable 3-tap min/max for speed).
    let opened = dilate3(&erode3(&largest));
    let closed = erode3(&dilate3(&opened));

    // Outer contour of the largest region that survived. The tracer needs a background frame:
    // without one, a region in the first column is taken for a hole and the mask reads empty.
    let mut framed = GrayImage::new(cw + 2, ch + 2);
    {
        let cwu = cw as usize;
        for (y, row) in closed.as_raw().chunks_exact(cwu).enumerate() {
            let o = (y + 1) * (cwu + 2) + 1;
            framed.as_mut()[o..o + cwu].copy_from_slice(row);
        }
    }
    let outer = largest_outer_border(&framed).ok_or_else(empty)?;
    let perimeter = arc_length(&outer, true);
    let approx = approximate_polygon_dp(&outer, 0.001 * perimeter, true);
    let approx: Vec<Point<i32>> = if approx.len() >= 3 {
        approx
    } else {
        outer.clone()
    };
    // Contour points are in the framed crop, one pixel in from the crop.
    let to_full = |p: &Point<i32>| {
        [
            f64::from(p.x - 1) + f64::from(x0),
            f64::from(p.y - 1) + f64::from(y0),
        ]
    };
    let contour: Vec<[f64; 2]> = outer.iter().map(to_full).collect();
    let vertices: Vec<[f64; 2]> = approx.iter().map(to_full).collect();
    let polygon = fit_edges(&contour, &vertices);

    // Fill: a pixel is in when its centre is inside the polygon (even–odd rule, scanlines).
    let filled = crate::draw::fill_polygons(&[&polygon[..]], x0, y0, cw, ch);
    let area_px = count_set(filled.as_raw());
    if area_px == 0 {
        return Err(empty());
    }
    let inscribed_diameter_px = inscribed_diameter(&filled);
    Ok(CleanMask {
        x0,
        y0,
        crop: filled,
        polygon,
        area_px,
        inscribed_diameter_px,
    })
}

/// See [`CleanMask::inscribed_diameter_px`]. The distance to the nearest background pixel
/// centre is the 5-7-11 chamfer distance (Borgefors 1986; within 2 % of Euclidean), two raster
/// passes over the crop; the crop's border counts as background.
fn inscribed_diameter(crop: &GrayImage) -> f64 {
    // Every chamfer value is at most 5 × (its row + 1) (the forward pass's distance up to the
    // background above the crop), so the passes' sums stay below 5 (h + PAD) + 11: 16 bits
    // (twice the lanes of 32) for crops of up to 6500 rows.
    let h = crop.height() as usize;
    let max = if 5 * (h + CHAMFER_PAD) + 11 < i16::MAX as usize {
        chamfer_max::<i16>(crop)
    } else {
        chamfer_max::<i32>(crop)
    };
    2.0 * (f64::from(max) / 5.0 - 0.5).max(0.5)
}

/// Background pixels around the crop in [`chamfer_max`]'s copy.
const CHAMFER_PAD: usize = 2;

/// A chamfer distance value: 16 or 32 bits.
trait ChamferCell: Copy + Ord + std::ops::Add<Output = Self> + Default {
    /// Any non-zero value, marking object pixels before a pass.
    const OBJECT: Self;
    fn cost(c: u8) -> Self;
    fn to_i32(self) -> i32;
    /// From a value known to fit.
    fn from_i32(v: i32) -> Self;
}

macro_rules! chamfer_cell {
    ($t:ty) => {
        impl ChamferCell for $t {
            const OBJECT: Self = <$t>::MAX;
            #[inline]
            fn cost(c: u8) -> Self {
                Self::from(c)
            }
            #[inline]
            fn to_i32(self) -> i32 {
                i32::from(self)
            }
            #[inline]
            fn from_i32(v: i32) -> Self {
                v as $t
            }
        }
    };
}
chamfer_cell!(i16);
chamfer_cell!(i32);

/// The largest 5-7-11 chamfer distance of an object pixel of `crop` to a background pixel (the
/// crop's outside counting as background).
fn chamfer_max<T: ChamferCell>(crop: &GrayImage) -> i32 {
    // On a copy framed by 2 background pixels (the crop's border counts as background), so
    // every neighbour of the masks exists and the passes need no bounds checks.
    const PAD: usize = CHAMFER_PAD;
    let (w, h) = (crop.width() as usize, crop.height() as usize);
    let pw = w + 2 * PAD;
    let mut d = vec![T::default(); pw * (h + 2 * PAD)];
    // Each padded row's object span `[first, last]` (empty: first > last): only there does a
    // pass change anything, so only there is it computed (a diagonal rod fills a third of its
    // bounding box).
    let mut span = vec![(usize::MAX, 0usize); h + 2 * PAD];
    for (y, row) in crop.as_raw().chunks_exact(w.max(1)).enumerate() {
        let o = (y + PAD) * pw + PAD;
        for (t, &v) in d[o..o + w].iter_mut().zip(row) {
            *t = if v != 0 { T::OBJECT } else { T::default() };
        }
        if let (Some(a), Some(b)) = (first_set(row), last_set(row)) {
            span[y + PAD] = (a + PAD, b + PAD);
        }
    }
    let (c5, c7, c11) = (T::cost(5), T::cost(7), T::cost(11));
    // Each pass takes a row at a time: first the neighbours in the two rows already done
    // (a pass over slices that vectorises), then the one before it in the row itself, in order.
    // Forward: (−1, −1) 7, (0, −1) 5, (1, −1) 7, (±2, −1) 11, (±1, −2) 11, then (−1, 0) 5;
    // backward the mirror image. The in-row step `v[x] = min(t[x], v[x ∓ 1] + 5)` (`t` 0 on
    // the background) is the running minimum `v[x] = min_j (t[j] ± 5 (x − j))`, kept as
    // `min_j (t[j] ∓ 5 j)`: one comparison per pixel on the chain instead of an addition, a
    // comparison and a branch.
    let mut tmp = vec![T::default(); pw];
    let mut rows = |d: &mut [T], y: usize, forward: bool| -> i32 {
        let (r1, r2) = if forward {
            (y - 1, y - 2)
        } else {
            (y + 1, y + 2)
        };
        let (first, last) = span[y];
        if first > last {
            return 0;
        }
        {
            let (a, b) = (&d[r1 * pw..(r1 + 1) * pw], &d[r2 * pw..(r2 + 1) * pw]);
            let cur = &d[y * pw..(y + 1) * pw];
            // The row's object span (the pad keeps it within columns 2..pw − 2).
            let r = first..last + 1;
            let sh = |k: isize| {
                let s = (first as isize + k) as usize;
                s..s + (last + 1 - first)
            };
            for ((((((t, &v), &am), &al), &ar), (&all, &arr)), (&bl, &br)) in tmp[r.clone()]
                .iter_mut()
                .zip(&cur[r.clone()])
                .zip(&a[r])
                .zip(&a[sh(-1)])
                .zip(&a[sh(1)])
                .zip(a[sh(-2)].iter().zip(&a[sh(2)]))
                .zip(b[sh(-1)].iter().zip(&b[sh(1)]))
            {
                let m1 = (al.min(ar) + c7).min(am + c5);
                let m2 = all.min(arr).min(bl).min(br) + c11;
                let m = m1.min(m2);
                *t = if v == T::default() {
                    T::default()
                } else if forward {
                    m
                } else {
                    m.min(v)
                };
            }
        }
        let row = &mut d[y * pw..(y + 1) * pw];
        let mut max = 0i32;
        if forward {
            // row[first − 1] is background: v = 0 there.
            let mut s = -5 * (first as i32 - 1);
            for (x, (o, t)) in row[first..=last]
                .iter_mut()
                .zip(&tmp[first..=last])
                .enumerate()
            {
                let x = (first + x) as i32;
                s = s.min(t.to_i32() - 5 * x);
                *o = T::from_i32(s + 5 * x);
            }
        } else {
            let mut s = 5 * (last as i32 + 1);
            for (x, (o, t)) in row[first..=last]
                .iter_mut()
                .zip(&tmp[first..=last])
                .enumerate()
                .rev()
            {
                let x = (first + x) as i32;
                s = s.min(t.to_i32() + 5 * x);
                let v = s - 5 * x;
                *o = T::from_i32(v);
                max = max.max(v);
            }
        }
        max
    };
    for y in PAD..PAD + h {
        rows(&mut d, y, true);
    }
    let mut max = 0i32;
    for y in (PAD..PAD + h).rev() {
        max = max.max(rows(&mut d, y, false));
    }
    max
}

/// 3×3 erosion; pixels outside the image count as object (as in imageproc).
fn erode3(img: &GrayImage) -> GrayImage {
    filter3::<true>(img)
}

/// 3×3 dilation; pixels outside the image count as background.
fn dilate3(img: &GrayImage) -> GrayImage {
    filter3::<false>(img)
}

/// Separable 3×3 min (`ERODE`) or max filter of a 0/255 image; `pad` stands for the pixels
/// outside. The choice is a constant so that each filter's loops are compiled without it
/// (and vectorise).
fn filter3<const ERODE: bool>(img: &GrayImage) -> GrayImage {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let src = img.as_raw();
    let pad = if ERODE { 255u8 } else { 0 };
    let pick = |a: u8, b: u8| if ERODE { a.min(b) } else { a.max(b) };
    // Rows: out[x] = pick(row[x − 1], row[x], row[x + 1]), slices zipped so it vectorises.
    let mut tmp = vec![pad; w * h];
    let mut padded = vec![pad; w + 2];
    for y in 0..h {
        padded[1..=w].copy_from_slice(&src[y * w..(y + 1) * w]);
        let out = &mut tmp[y * w..(y + 1) * w];
        for (o, ((l, c), r)) in out
            .iter_mut()
            .zip(padded.iter().zip(&padded[1..]).zip(&padded[2..]))
        {
            *o = pick(pick(*l, *c), *r);
        }
    }
    // Columns, as whole rows at a time.
    let mut out = vec![pad; w * h];
    let pad_row = vec![pad; w];
    for y in 0..h {
        let up = if y > 0 {
            &tmp[(y - 1) * w..y * w]
        } else {
            &pad_row[..]
        };
        let down = if y + 1 < h {
            &tmp[(y + 1) * w..(y + 2) * w]
        } else {
            &pad_row[..]
        };
        let mid = &tmp[y * w..(y + 1) * w];
        for (o, ((u, c), d)) in out[y * w..(y + 1) * w]
            .iter_mut()
            .zip(up.iter().zip(mid).zip(down))
        {
            *o = pick(pick(*u, *c), *d);
        }
    }
    GrayImage::from_raw(w as u32, h as u32, out).expect("size matches")
}

/// The 8-connected components of a 0/non-zero image as runs of pixels: `runs` row by row in
/// raster order, `(row, first x, last x)`, and a union–find forest over them whose roots are
/// each component's first run (its first pixel in raster order).
struct Components {
    runs: Vec<(usize, usize, usize)>,
    parent: Vec<usize>,
}

impl Components {
    /// Labels `src` (`w` × `h`, row-major). Runs of consecutive rows are 8-connected when their
    /// spans overlap or touch diagonally.
    fn label(src: &[u8], w: usize, h: usize) -> Self {
        let mut runs: Vec<(usize, usize, usize)> = Vec::new();
        let mut row_start = Vec::with_capacity(h + 1);
        for (y, row) in src.chunks_exact(w.max(1)).take(h).enumerate() {
            row_start.push(runs.len());
            let mut x = 0;
            while let Some(first) = first_set(&row[x..]) {
                let first = x + first;
                let end = first_clear(&row[first..]).map_or(w, |e| first + e);
                runs.push((y, first, end - 1));
                x = end;
                if x >= w {
                    break;
                }
            }
        }
        row_start.push(runs.len());
        let mut c = Self {
            parent: (0..runs.len()).collect(),
            runs,
        };
        for y in 1..h {
            let (prev, cur) = (
                row_start[y - 1]..row_start[y],
                row_start[y]..row_start[y + 1],
            );
            let mut p = prev.start;
            for k in cur {
                let (_, c0, c1) = c.runs[k];
                while p < prev.end && c.runs[p].2 + 1 < c0 {
                    p += 1;
                }
                let mut q = p;
                while q < prev.end && c.runs[q].1 <= c1 + 1 {
                    let (a, b) = (c.root(q), c.root(k));
                    let (lo, hi) = (a.min(b), a.max(b));
                    c.parent[hi] = lo;
                    q += 1;
                }
            }
        }
        c
    }

    fn root(&mut self, mut i: usize) -> usize {
        while self.parent[i] != i {
            self.parent[i] = self.parent[self.parent[i]];
            i = self.parent[i];
        }
        i
    }

    /// The roots, in raster order of the components' first pixels.
    fn roots(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.runs.len()).filter(|&i| self.parent[i] == i)
    }
}

/// The largest 8-connected component with at least `min_area_px` pixels, as a 0/255 image
/// (ties: the component met first in raster order). Labels runs of pixels rather than pixels
/// ([`Components`]), equivalent to imageproc's `connected_components(.., Connectivity::Eight,
/// ..)` followed by an area count.
fn largest_component(crop: &GrayImage, min_area_px: u32) -> Option<GrayImage> {
    let (w, h) = (crop.width() as usize, crop.height() as usize);
    if w == 0 {
        return None;
    }
    let mut c = Components::label(crop.as_raw(), w, h);
    let mut area = vec![0u32; c.runs.len()];
    for i in 0..c.runs.len() {
        let (_, x0, x1) = c.runs[i];
        let r = c.root(i);
        area[r] += (x1 - x0 + 1) as u32;
    }
    // The largest component of at least `min_area_px`; ties: the first in raster order.
    let mut best: Option<(usize, u32)> = None;
    for i in c.roots() {
        let a = area[i];
        if a >= min_area_px.max(1) && best.is_none_or(|(_, ba)| a > ba) {
            best = Some((i, a));
        }
    }
    let (best, _) = best?;
    let mut out = vec![0u8; w * h];
    for i in 0..c.runs.len() {
        let (y, x0, x1) = c.runs[i];
        if c.root(i) == best {
            out[y * w + x0..=y * w + x1].fill(255);
        }
    }
    GrayImage::from_raw(w as u32, h as u32, out)
}

/// The outer border of the component starting at index `start` of `img` (`w` wide, with a
/// background frame of at least one pixel, `start` the component's first pixel in raster
/// order): the pixels of the border in the order, and from the same first step, that
/// imageproc's `find_contours` (Suzuki–Abe border following) gives them.
fn trace_outer(img: &[u8], w: usize, start: usize) -> Vec<Point<i32>> {
    let wi = w as isize;
    // Directions in imageproc's order: W, NW, N, NE, E, SE, S, SW (clockwise on screen).
    let off: [isize; 8] = [-1, -wi - 1, -wi, -wi + 1, 1, wi + 1, wi, wi - 1];
    let at = |i: usize| Point::new((i % w) as i32, (i / w) as i32);
    let step = |i: usize, k: usize| (i as isize + off[k]) as usize;
    // The first neighbour clockwise from the west (the background pixel the scan came from).
    let Some(k1) = (0..8).find(|&k| img[step(start, k)] != 0) else {
        return vec![at(start)];
    };
    let pos1 = step(start, k1);
    let mut points = Vec::new();
    // `d`: the direction from the current pixel to the previous one.
    let (mut cur, mut d) = (start, k1);
    loop {
        points.push(at(cur));
        // Counter-clockwise from the one after the previous pixel, ending at it.
        let k = (1..=8)
            .map(|j| (d + 8 - j) % 8)
            .find(|&k| img[step(cur, k)] != 0)
            .expect("the previous pixel is an object pixel");
        let next = step(cur, k);
        if next == start && cur == pos1 {
            break;
        }
        d = (k + 4) % 8;
        cur = next;
    }
    points
}

/// The outer border, as imageproc's `find_contours` gives it, of the component of `img` (with
/// a background frame of at least one pixel) whose outer border encloses the largest area (of
/// those with at least 3 border pixels; ties: the first in raster order); `None` when no
/// component has one. Equal to taking the largest outer border without a parent from
/// `find_contours`, since a component inside another's hole has a smaller border; but only
/// the outer borders are traced, not the holes'.
fn largest_outer_border(img: &GrayImage) -> Option<Vec<Point<i32>>> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    if w == 0 {
        return None;
    }
    let c = Components::label(img.as_raw(), w, h);
    let mut best: Option<(f64, Vec<Point<i32>>)> = None;
    let roots: Vec<usize> = c.roots().collect();
    for &r in &roots {
        let (y, x0, _) = c.runs[r];
        let pts = trace_outer(img.as_raw(), w, y * w + x0);
        if pts.len() < 3 {
            continue;
        }
        if roots.len() == 1 {
            return Some(pts);
        }
        let a = imageproc::geometry::contour_area(&pts);
        if best.as_ref().is_none_or(|(ba, _)| a > *ba) {
            best = Some((a, pts));
        }
    }
    best.map(|b| b.1)
}

/// The sub-pixel silhouette polygon from the contour (boundary pixel centres, in order) and its
/// Ramer–Douglas–Peucker vertices (a subsequence of it).
///
/// Each RDP edge is replaced by the least-squares line through the contour points it stands for
/// (the RDP vertices sit anywhere in the digital line's band, so the raw edge can be off by up to
/// a pixel), moved outward by `max(|n_x|, |n_y|) / 2` px: along a digital edge of normal `n`, the
/// boundary pixel centres lie uniformly between 0 and `max(|n_x|, |n_y|)` px inside the true
/// silhouette. Neighbouring lines are re-intersected (mitre joins, limited to 2 px from the
/// vertex). The result has positive shoelace area (x right, y down).
fn fit_edges(contour: &[[f64; 2]], vertices: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let nc = contour.len();
    // Positions of the vertices in the contour, matched in order.
    let mut idx: Vec<usize> = Vec::with_capacity(vertices.len());
    let rdp_vertices = vertices;
    let mut from = 0usize;
    for v in vertices {
        let found = (0..nc).map(|k| (from + k) % nc).find(|&i| contour[i] == *v);
        match found {
            Some(i) => {
                idx.push(i);
                from = i + 1;
            }
            None => return offset_outward(rdp_vertices),
        }
    }
    // RDP at 0.001 × perimeter (sub-pixel) splits a straight digital edge, whose pixel centres
    // scatter over a band up to a pixel wide, into short pieces whose means are biased. Merge
    // neighbouring edges while the contour points they stand for still fit one line within that
    // band (see `line_fits`).
    let span = |ia: usize, ib: usize| -> Vec<[f64; 2]> {
        let count = if ib >= ia {
            ib - ia + 1
        } else {
            ib + nc - ia + 1
        };
        (0..count).map(|j| contour[(ia + j) % nc]).collect()
    };
    let mut merged = true;
    while merged && idx.len() > 3 {
        merged = false;
        let mut k = 0;
        while k < idx.len() && idx.len() > 3 {
            let n = idx.len();
            let (ia, ib) = (idx[(k + n - 1) % n], idx[(k + 1) % n]);
            let pts = span(ia, ib);
            if pts.len() < nc / 2 && line_fits(&pts) {
                idx.remove(k);
                merged = true;
            } else {
                k += 1;
            }
        }
    }
    let vertices: Vec<[f64; 2]> = idx.iter().map(|&i| contour[i]).collect();
    let vertices = &vertices[..];
    let n = idx.len();
    if n < 3 {
        return offset_outward(vertices);
    }
    let sign = if shoelace(vertices) >= 0.0 { 1.0 } else { -1.0 };
    // One line per edge: (point on the line, unit direction).
    let lines: Vec<([f64; 2], [f64; 2])> = (0..n)
        .map(|k| {
            let (ia, ib) = (idx[k], idx[(k + 1) % n]);
            let count = if ib >= ia {
                ib - ia + 1
            } else {
                ib + nc - ia + 1
            };
            let pts: Vec<[f64; 2]> = (0..count).map(|j| contour[(ia + j) % nc]).collect();
            let (a, b) = (contour[ia], contour[ib]);
            let (mut dx, mut dy) = (b[0] - a[0], b[1] - a[1]);
            let l = dx.hypot(dy).max(1e-12);
            dx /= l;
            dy /= l;
            let m = pts.len() as f64;
            let c = [
                pts.iter().map(|p| p[0]).sum::<f64>() / m,
                pts.iter().map(|p| p[1]).sum::<f64>() / m,
            ];
            if pts.len() >= 3 {
                let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
                for p in &pts {
                    let (u, v) = (p[0] - c[0], p[1] - c[1]);
                    sxx += u * u;
                    syy += v * v;
                    sxy += u * v;
                }
                let th = 0.5 * (2.0 * sxy).atan2(sxx - syy);
                let (fx, fy) = (th.cos(), th.sin());
                // Keep the edge's orientation.
                if fx * dx + fy * dy >= 0.0 {
                    (dx, dy) = (fx, fy)
                } else {
                    (dx, dy) = (-fx, -fy)
                }
            }
            let nrm = [sign * dy, -sign * dx];
            let off = 0.5 * nrm[0].abs().max(nrm[1].abs());
            ([c[0] + nrm[0] * off, c[1] + nrm[1] * off], [dx, dy])
        })
        .collect();
    let mut out: Vec<[f64; 2]> = (0..n)
        .map(|k| {
            let (pa, da) = lines[(k + n - 1) % n];
            let (pb, db) = lines[k];
            let v = vertices[k];
            // The vertex projected onto line k, for (near-)parallel neighbours.
            let w = [v[0] - pb[0], v[1] - pb[1]];
            let t0 = w[0] * db[0] + w[1] * db[1];
            let fallback = [pb[0] + db[0] * t0, pb[1] + db[1] * t0];
            let den = da[0] * db[1] - da[1] * db[0];
            if den.abs() < 1e-3 {
                return fallback;
            }
            let w = [pb[0] - pa[0], pb[1] - pa[1]];
            let t = (w[0] * db[1] - w[1] * db[0]) / den;
            let q = [pa[0] + da[0] * t, pa[1] + da[1] * t];
            let dist = (q[0] - v[0]).hypot(q[1] - v[1]);
            if dist > 2.0 {
                let s = 2.0 / dist;
                [v[0] + (q[0] - v[0]) * s, v[1] + (q[1] - v[1]) * s]
            } else {
                q
            }
        })
        .collect();
    if sign < 0.0 {
        out.reverse();
    }
    out
}

/// Centroid and unit direction of the least-squares line through `pts`.
fn fit_line(pts: &[[f64; 2]]) -> ([f64; 2], [f64; 2]) {
    let m = pts.len() as f64;
    let c = [
        pts.iter().map(|p| p[0]).sum::<f64>() / m,
        pts.iter().map(|p| p[1]).sum::<f64>() / m,
    ];
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for p in pts {
        let (u, v) = (p[0] - c[0], p[1] - c[1]);
        sxx += u * u;
        syy += v * v;
        sxy += u * v;
    }
    let th = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    (c, [th.cos(), th.sin()])
}

/// Whether the points lie on one digital straight line: the residuals from the least-squares
/// line span at most the digital band `max(|n_x|, |n_y|)` plus 0.1 px (a curve adds its sagitta).
fn line_fits(pts: &[[f64; 2]]) -> bool {
    if pts.len() < 3 {
        return true;
    }
    let (c, d) = fit_line(pts);
    let n = [-d[1], d[0]];
    let band = n[0].abs().max(n[1].abs()) + 0.1;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in pts {
        let r = (p[0] - c[0]) * n[0] + (p[1] - c[1]) * n[1];
        lo = lo.min(r);
        hi = hi.max(r);
    }
    hi - lo <= band
}

/// Moves each edge of a polygon through boundary-pixel centres outward by
/// `max(|n_x|, |n_y|) / 2` px and re-intersects neighbouring edges (mitre joins, limited to 2 px).
/// The result has positive shoelace area (in image coordinates, x right, y down). The fallback of
/// [`fit_edges`] when the vertices cannot be matched to the contour.
fn offset_outward(pts: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut p: Vec<[f64; 2]> = pts.to_vec();
    p.dedup();
    if p.len() > 1 && p[0] == p[p.len() - 1] {
        p.pop();
    }
    if shoelace(&p) < 0.0 {
        p.reverse();
    }
    let n = p.len();
    if n < 3 {
        return p;
    }
    // With positive area, (dy, −dx)/|d| is the outward normal of edge a → b.
    let edges: Vec<([f64; 2], [f64; 2])> = (0..n)
        .map(|i| {
            let (a, b) = (p[i], p[(i + 1) % n]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let l = dx.hypot(dy).max(1e-12);
            let nrm = [dy / l, -dx / l];
            let off = 0.5 * nrm[0].abs().max(nrm[1].abs());
            ([a[0] + nrm[0] * off, a[1] + nrm[1] * off], [dx / l, dy / l])
        })
        .collect();
    (0..n)
        .map(|i| {
            let (pa, da) = edges[(i + n - 1) % n];
            let (pb, db) = edges[i];
            let den = da[0] * db[1] - da[1] * db[0];
            if den.abs() < 1e-6 {
                return pb;
            }
            let w = [pb[0] - pa[0], pb[1] - pa[1]];
            let t = (w[0] * db[1] - w[1] * db[0]) / den;
            let q = [pa[0] + da[0] * t, pa[1] + da[1] * t];
            let v = p[i];
            let m = (q[0] - v[0]).hypot(q[1] - v[1]);
            if m > 2.0 {
                let s = 2.0 / m;
                [v[0] + (q[0] - v[0]) * s, v[1] + (q[1] - v[1]) * s]
            } else {
                q
            }
        })
        .collect()
}

/// Shoelace area (positive for clockwise-on-screen in y-down coordinates).
pub(crate) fn shoelace(p: &[[f64; 2]]) -> f64 {
    let n = p.len();
    (0..n)
        .map(|i| p[i][0] * p[(i + 1) % n][1] - p[(i + 1) % n][0] * p[i][1])
        .sum::<f64>()
        / 2.0
}

/// `v.ceil() as i64` without libm's call (baseline x86-64 has no rounding instruction):
/// truncation and one step, exact below 2^52 in magnitude (so NaN and the rest take `ceil`).
#[inline]
fn ceil_i64(v: f64) -> i64 {
    if v.abs() < 4.5e15 {
        let t = v as i64;
        if (t as f64) < v { t + 1 } else { t }
    } else {
        v.ceil() as i64
    }
}

/// `v.floor() as i64`, as [`ceil_i64`].
#[inline]
fn floor_i64(v: f64) -> i64 {
    if v.abs() < 4.5e15 {
        let t = v as i64;
        if (t as f64) > v { t - 1 } else { t }
    } else {
        v.floor() as i64
    }
}

/// How far apart two squared distances of [`outside_near`] must be, relatively, for their
/// order to be that of their `hypot`s without taking them: the squares are within 3 ulps of the
/// exact one and `hypot` within 1 ulp of its root, so a margin a million times wider than
/// their errors leaves no doubt.
pub const SQUARE_MARGIN: f64 = 1e-9;

/// The pixels of `given` that are off (0) and lie within `reach` px of one of `samples` (the
/// Euclidean distance of the pixel's centre, `f64::hypot`), of those each one with a pixel of
/// `given` on among its eight neighbours, with the index of its nearest sample (the first of
/// equally near ones). In no particular order; a pixel appears once.
///
/// The rim fit's pixels outside the mask next to its outline
/// ([`super::profile::rim_end_given`]): a table over the samples' reach instead of a hash map
/// of pixels, and distances compared by their squares, the `hypot`s taken only where two
/// squares (or a square and `reach`'s) lie within [`SQUARE_MARGIN`] of each other, so every
/// comparison is the `hypot`s', bit for bit.
pub fn outside_near(
    given: &Mask,
    samples: impl Iterator<Item = [f64; 2]> + Clone,
    reach: f64,
) -> Vec<([f64; 2], usize)> {
    let (gw, gh) = (i64::from(given.width()), i64::from(given.height()));
    let raw = given.as_raw();
    let on =
        |x: i64, y: i64| x >= 0 && y >= 0 && x < gw && y < gh && raw[(y * gw + x) as usize] != 0;
    // Each sample's square of pixels, clipped to the image (pixels outside it are never kept).
    let square = |q: &[f64; 2]| {
        (
            ceil_i64(q[0] - reach).max(0),
            floor_i64(q[0] + reach).min(gw - 1),
            ceil_i64(q[1] - reach).max(0),
            floor_i64(q[1] + reach).min(gh - 1),
        )
    };
    let (mut bx0, mut bx1, mut by0, mut by1) = (i64::MAX, i64::MIN, i64::MAX, i64::MIN);
    for q in samples.clone() {
        let (xa, xb, ya, yb) = square(&q);
        if xa <= xb && ya <= yb {
            (bx0, bx1, by0, by1) = (bx0.min(xa), bx1.max(xb), by0.min(ya), by1.max(yb));
        }
    }
    if bx0 > bx1 {
        return Vec::new();
    }
    let bw = (bx1 - bx0 + 1) as usize;
    // A squared distance whose order against another's is certain: finite, and too large to
    // have lost precision to underflow.
    let sure = |sq: f64| sq.is_finite() && sq > 1e-200;
    let r2 = reach * reach;
    let (r2_lo, r2_hi) = (r2 * (1.0 - SQUARE_MARGIN), r2 * (1.0 + SQUARE_MARGIN));
    // Whether one of the eight neighbours is on: away from the image's edges, the three rows'
    // bytes OR-ed.
    let touches = |x: i64, y: i64| {
        if x >= 1 && y >= 1 && x + 1 < gw && y + 1 < gh {
            let i = (y * gw + x) as usize;
            let w = gw as usize;
            let (up, down) = (&raw[i - w - 1..=i - w + 1], &raw[i + w - 1..=i + w + 1]);
            up.iter()
                .chain(down)
                .fold(raw[i - 1] | raw[i + 1], |a, &v| a | v)
                != 0
        } else {
            (-1..=1).any(|dy| (-1..=1).any(|dx| (dx, dy) != (0, 0) && on(x + dx, y + dy)))
        }
    };
    // Per pixel of the box: 0 until a sample reaches it; then `NEVER` if none of its
    // neighbours is on (it is never kept, so no later sample looks at it again), else 1 + its
    // place in `found`.
    const NEVER: u32 = u32::MAX;
    let mut slot = vec![0u32; bw * (by1 - by0 + 1) as usize];
    // Each pixel reached and kept: its place, the sample it takes (the first to reach it until
    // one is at a distance under infinity) and, when one was, that sample's offset and its
    // square.
    struct Reached {
        x: i64,
        y: i64,
        sample: usize,
        best: Option<(f64, f64, f64)>,
    }
    let mut found: Vec<Reached> = Vec::new();
    for (i, q) in samples.enumerate() {
        let (xa, xb, ya, yb) = square(&q);
        if xa > xb {
            continue;
        }
        for y in ya..=yb {
            let dy = y as f64 - q[1];
            let dy2 = dy * dy;
            // Every pixel of the row lies beyond: its square is at least `dy2`.
            if dy2 > r2_hi {
                continue;
            }
            let row = &raw[(y * gw + xa) as usize..=(y * gw + xb) as usize];
            let slots = (y - by0) as usize * bw;
            for (x, _) in (xa..).zip(row).filter(|(_, m)| **m == 0) {
                let s = &mut slot[slots + (x - bx0) as usize];
                if *s == NEVER {
                    continue;
                }
                let dx = x as f64 - q[0];
                let sq = dx * dx + dy2;
                // `hypot(dx, dy) > reach`, from the square where it decides.
                let beyond = if sq < r2_lo {
                    false
                } else if sq > r2_hi {
                    true
                } else {
                    dx.hypot(dy) > reach
                };
                if beyond {
                    continue;
                }
                if *s == 0 {
                    if !touches(x, y) {
                        *s = NEVER;
                        continue;
                    }
                    found.push(Reached {
                        x,
                        y,
                        sample: i,
                        best: None,
                    });
                    *s = found.len() as u32;
                }
                let e = &mut found[*s as usize - 1];
                // `hypot(dx, dy) < ` the best's `hypot` (infinity while there is none).
                let nearer = match e.best {
                    None if sq.is_finite() => true,
                    None => dx.hypot(dy) < f64::INFINITY,
                    Some((bsq, _, _))
                        if sure(sq) && sure(bsq) && sq > bsq * (1.0 + SQUARE_MARGIN) =>
                    {
                        false
                    }
                    Some((bsq, _, _))
                        if sure(sq) && sure(bsq) && sq < bsq * (1.0 - SQUARE_MARGIN) =>
                    {
                        true
                    }
                    Some((_, bdx, bdy)) => dx.hypot(dy) < bdx.hypot(bdy),
                };
                if nearer {
                    e.sample = i;
                    e.best = Some((sq, dx, dy));
                }
            }
        }
    }
    found
        .into_iter()
        .map(|e| ([e.x as f64, e.y as f64], e.sample))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect_mask(w: u32, h: u32, x0: u32, y0: u32, x1: u32, y1: u32) -> Mask {
        GrayImage::from_fn(w, h, |x, y| {
            Luma([if (x0..=x1).contains(&x) && (y0..=y1).contains(&y) {
                255
            } else {
                0
            }])
        })
    }

    /// The pixels [`outside_near`] finds, the plain way: a hash map of every pixel of each
    /// sample's square, the distance taken first, sorted.
    fn outside_near_by_map(g: &Mask, samples: &[[f64; 2]], reach: f64) -> Vec<([f64; 2], usize)> {
        let (gw, gh) = (i64::from(g.width()), i64::from(g.height()));
        let on = |x: i64, y: i64| {
            x >= 0 && y >= 0 && x < gw && y < gh && g.get_pixel(x as u32, y as u32).0[0] != 0
        };
        let mut near: std::collections::HashMap<(i64, i64), (f64, usize)> =
            std::collections::HashMap::new();
        for (i, q) in samples.iter().enumerate() {
            let (xa, xb) = ((q[0] - reach).ceil() as i64, (q[0] + reach).floor() as i64);
            let (ya, yb) = ((q[1] - reach).ceil() as i64, (q[1] + reach).floor() as i64);
            for y in ya..=yb {
                for x in xa..=xb {
                    let d = (x as f64 - q[0]).hypot(y as f64 - q[1]);
                    if d > reach || x < 0 || y < 0 || x >= gw || y >= gh || on(x, y) {
                        continue;
                    }
                    let e = near.entry((x, y)).or_insert((f64::INFINITY, i));
                    if d < e.0 {
                        *e = (d, i);
                    }
                }
            }
        }
        let mut v: Vec<([f64; 2], usize)> = near
            .into_iter()
            .filter(|&((x, y), _)| {
                (-1..=1).any(|dy| (-1..=1).any(|dx| (dx, dy) != (0, 0) && on(x + dx, y + dy)))
            })
            .map(|((x, y), (_, i))| ([x as f64, y as f64], i))
            .collect();
        v.sort_by(|a, b| a.partial_cmp(b).unwrap());
        v
    }

    /// [`outside_near`] against the hash map of pixels it replaced (every pixel of each
    /// sample's square, the distance taken first), sorted: the same pixels with the same
    /// nearest sample, on pseudo-random masks with samples inside, outside and past the image's
    /// edges, at several reaches (ties of distance included: samples on whole and half pixels).
    #[test]
    fn outside_near_matches_a_map_of_pixels() {
        let reference = outside_near_by_map;
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut nonempty = 0;
        for case in 0..300u32 {
            let (w, h) = (1 + case % 29, 1 + (case * 5) % 31);
            let mut g = GrayImage::new(w, h);
            for _ in 0..(case % 60) {
                let r = next();
                let (x, y) = ((r % u64::from(w)) as u32, ((r >> 32) % u64::from(h)) as u32);
                g.put_pixel(x, y, Luma([255]));
            }
            let samples: Vec<[f64; 2]> = (0..(case % 40))
                .map(|_| {
                    let r = next();
                    // Quarter pixels from 4 px before the image to 4 px past it.
                    let f = |v: u64, n: u32| (v % u64::from(4 * n + 32)) as f64 / 4.0 - 4.0;
                    [f(r, w), f(r >> 32, h)]
                })
                .collect();
            for reach in [0.5, 1.0, 2.5, 3.7] {
                let mut got = outside_near(&g, samples.iter().copied(), reach);
                got.sort_by(|a, b| a.partial_cmp(b).unwrap());
                let want = reference(&g, &samples, reach);
                nonempty += usize::from(!want.is_empty());
                assert_eq!(got, want, "case {case} reach {reach}");
            }
        }
        assert!(nonempty > 300, "{nonempty}");
    }

    /// [`outside_near`] against the map of pixels on a frame-sized case like the rim fit's: an
    /// ellipse's mask with ragged rows, and samples every half pixel along a polygon about its
    /// outline (some past the image's edge), at the rim fit's reach and others.
    #[test]
    fn outside_near_matches_a_map_on_an_outline() {
        let (w, h) = (320u32, 240u32);
        let g = GrayImage::from_fn(w, h, |x, y| {
            let (u, v) = (
                (f64::from(x) - 150.0) / 120.0,
                (f64::from(y) - 115.0) / 130.0,
            );
            let ragged = 0.01 * f64::from((x * 7 + y * 13) % 5);
            Luma([if u * u + v * v < 1.0 - ragged { 255 } else { 0 }])
        });
        let corners: Vec<[f64; 2]> = (0..37)
            .map(|k| {
                let a = f64::from(k) * std::f64::consts::TAU / 37.0;
                [150.0 + 120.3 * a.cos(), 115.0 + 129.6 * a.sin()]
            })
            .collect();
        let mut samples = Vec::new();
        for k in 0..corners.len() {
            let (p, r) = (corners[k], corners[(k + 1) % corners.len()]);
            let n = ((r[0] - p[0]).hypot(r[1] - p[1]) / 0.5).ceil() as usize;
            for j in 0..n {
                let f = j as f64 / n as f64;
                samples.push([p[0] + (r[0] - p[0]) * f, p[1] + (r[1] - p[1]) * f]);
            }
        }
        for reach in [0.4, 2.5, 7.3] {
            let mut got = outside_near(&g, samples.iter().copied(), reach);
            got.sort_by(|a, b| a.partial_cmp(b).unwrap());
            let want = outside_near_by_map(&g, &samples, reach);
            assert!(want.len() > 300, "reach {reach}: {}", want.len());
            assert_eq!(got, want, "reach {reach}");
        }
    }

    /// The row-skipping bounding box against a plain scan, on scattered pixels (a pseudo-random
    /// generator, so rows widen the box on either side in any order) and on empty masks.
    #[test]
    fn bounding_box_matches_a_plain_scan() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        for case in 0..200 {
            let (w, h) = (1 + case % 37, 1 + (case * 7) % 23);
            let mut m = GrayImage::new(w, h);
            for _ in 0..(case % 9) {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                let (x, y) = (
                    (state % u64::from(w)) as u32,
                    ((state >> 32) % u64::from(h)) as u32,
                );
                m.put_pixel(x, y, Luma([1 + (state >> 56) as u8 % 255]));
            }
            let mut want: Option<[u32; 4]> = None;
            for (x, y, p) in m.enumerate_pixels() {
                if p.0[0] != 0 {
                    want = Some(match want {
                        None => [x, y, x, y],
                        Some([a, b, c, d]) => [a.min(x), b.min(y), c.max(x), d.max(y)],
                    });
                }
            }
            assert_eq!(bounding_box(&m), want, "case {case}");
        }
    }

    /// The block-wise searches against `position` / `rposition` / `any`, on sparse to full
    /// random rows of every length up to three blocks and a half.
    #[test]
    fn block_searches_match_position() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        for len in (0..(3 * SCAN_BLOCK + SCAN_BLOCK / 2)).chain([127, 128, 129, 256, 1000]) {
            for density in [0u64, 1, 3, 20, 80, 97, 99, 100] {
                let row: Vec<u8> = (0..len)
                    .map(|_| {
                        state ^= state << 13;
                        state ^= state >> 7;
                        state ^= state << 17;
                        if state % 100 < density {
                            1 + (state >> 40) as u8 % 255
                        } else {
                            0
                        }
                    })
                    .collect();
                assert_eq!(first_set(&row), row.iter().position(|&v| v != 0), "{row:?}");
                assert_eq!(last_set(&row), row.iter().rposition(|&v| v != 0), "{row:?}");
                assert_eq!(
                    first_clear(&row),
                    row.iter().position(|&v| v == 0),
                    "{row:?}"
                );
                assert_eq!(any_set(&row), row.iter().any(|&v| v != 0), "{row:?}");
                let count = row.iter().filter(|&&v| v != 0).count() as u32;
                assert_eq!(count_set(&row), count, "{row:?}");
            }
        }
    }

    #[test]
    fn keeps_the_largest_component_and_drops_specks() {
        let mut m = rect_mask(100, 80, 20, 20, 60, 50);
        // A second, smaller blob and a speck.
        for y in 5..12 {
            for x in 80..90 {
                m.put_pixel(x, y, Luma([255]));
            }
        }
        m.put_pixel(2, 70, Luma([255]));
        let c = clean(&m, 20).unwrap();
        let full = c.to_full(100, 80);
        assert_eq!(full.get_pixel(85, 8).0[0], 0);
        assert_eq!(full.get_pixel(2, 70).0[0], 0);
        assert_eq!(c.area_px, 41 * 31, "a rectangle survives clean-up exactly");
    }

    #[test]
    fn rectangle_polygon_lies_on_pixel_edges() {
        let m = rect_mask(100, 80, 20, 20, 60, 50);
        let c = clean(&m, 1).unwrap();
        // The silhouette of pixels 20..=60 is x ∈ [19.5, 60.5].
        let t = c.ray_exit([40.0, 35.0], [1.0, 0.0], 0.0).unwrap();
        assert!((40.0 + t - 60.5).abs() < 1e-9, "{t}");
        let t = c.ray_exit([40.0, 35.0], [-1.0, 0.0], 0.0).unwrap();
        assert!((40.0 - t - 19.5).abs() < 1e-9, "{t}");
    }

    #[test]
    fn fills_holes_and_removes_one_pixel_spurs() {
        let mut m = rect_mask(60, 60, 10, 10, 50, 50);
        m.put_pixel(30, 30, Luma([0]));
        m.put_pixel(31, 30, Luma([0]));
        // A one-pixel-wide spur sticking out.
        for x in 51..58 {
            m.put_pixel(x, 30, Luma([255]));
        }
        let c = clean(&m, 1).unwrap();
        assert!(c.contains(30, 30) && c.contains(31, 30));
        assert!(!c.contains(55, 30));
    }

    #[test]
    fn inscribed_diameter_of_a_disc_and_a_bar() {
        // A disc of radius 30 px: within the chamfer metric's 2 % of the exact Euclidean value.
        let m = GrayImage::from_fn(100, 100, |x, y| {
            Luma([
                if (f64::from(x) - 50.0).hypot(f64::from(y) - 50.0) <= 30.0 {
                    255
                } else {
                    0
                },
            ])
        });
        let c = clean(&m, 1).unwrap();
        let inv = GrayImage::from_fn(c.crop.width(), c.crop.height(), |x, y| {
            Luma([if c.crop.get_pixel(x, y).0[0] == 0 {
                255
            } else {
                0
            }])
        });
        let dt = imageproc::distance_transform::euclidean_squared_distance_transform(&inv);
        let exact = 2.0 * (dt.pixels().map(|p| p.0[0]).fold(0.0f64, f64::max).sqrt() - 0.5);
        let d = c.inscribed_diameter_px;
        assert!((d / exact - 1.0).abs() < 0.02, "{d} vs {exact}");
        // A 21 px wide bar: exactly 21 across an axis-aligned band (5-7-11 is exact along axes).
        let d = clean(&rect_mask(100, 60, 10, 20, 90, 40), 1)
            .unwrap()
            .inscribed_diameter_px;
        assert!((d - 21.0).abs() < 1e-9, "{d}");
    }

    #[test]
    fn an_object_at_the_left_image_border_is_not_empty() {
        // imageproc's contour tracer takes a region in the image's first column for a hole, so
        // a mask cut by the left border (or one pixel from it) used to be "empty".
        let c = clean(&rect_mask(100, 60, 0, 20, 60, 40), 1).unwrap();
        assert_eq!(c.area_px, 61 * 21);
        // One pixel in, the closing (whose erosion takes the outside for object) also fills the
        // one-pixel gap to the border.
        let c = clean(&rect_mask(100, 60, 1, 20, 60, 40), 1).unwrap();
        assert!([60 * 21, 61 * 21].contains(&c.area_px), "{}", c.area_px);
        let c = clean(&rect_mask(100, 60, 0, 0, 99, 59), 1).unwrap();
        assert_eq!(c.area_px, 100 * 60, "a mask filling the frame");
    }

    /// A ring around a hole holding a smaller disc, next to a square of the ring's pixel count:
    /// the tracer takes the border imageproc's `find_contours` takes (the ring's, the largest
    /// enclosed area), not the disc inside the hole.
    #[test]
    fn outer_border_of_a_ring_around_a_disc_matches_imageproc() {
        let img = GrayImage::from_fn(120, 70, |x, y| {
            let r = (f64::from(x) - 35.0).hypot(f64::from(y) - 35.0);
            let ring = (28.0..=31.0).contains(&r);
            let disc = r <= 20.0;
            let square = (80..110).contains(&x) && (20..50).contains(&y);
            Luma([if ring || disc || square { 255 } else { 0 }])
        });
        let framed = frame(&img);
        let got = largest_outer_border(&framed).unwrap();
        assert_eq!(Some(got.clone()), imageproc_outer(&framed));
        assert!(
            got.iter().any(|p| p.x == 35 + 1 - 31),
            "the ring's border: {:?}",
            &got[..4]
        );
    }

    #[test]
    fn empty_and_too_small_masks_are_errors() {
        let m = GrayImage::new(10, 10);
        assert!(matches!(clean(&m, 1), Err(MeasureError::EmptyMask { .. })));
        let m = rect_mask(40, 40, 10, 10, 12, 12);
        assert!(matches!(clean(&m, 50), Err(MeasureError::EmptyMask { .. })));
    }

    /// A random 0/255 image: blobs of random rectangles (so components and borders occur).
    fn random_image(
        w: u32,
        h: u32,
        rects: &[(u32, u32, u32, u32)],
        noise: &[(u32, u32)],
    ) -> GrayImage {
        let mut img = GrayImage::new(w, h);
        for &(x, y, rw, rh) in rects {
            for yy in y..(y + rh).min(h) {
                for xx in x..(x + rw).min(w) {
                    img.put_pixel(xx, yy, Luma([255]));
                }
            }
        }
        for &(x, y) in noise {
            let p = img.get_pixel_mut(x % w, y % h);
            p.0[0] = 255 - p.0[0];
        }
        img
    }

    /// `img` framed by one pixel of background.
    fn frame(img: &GrayImage) -> GrayImage {
        let mut f = GrayImage::new(img.width() + 2, img.height() + 2);
        for (x, y, p) in img.enumerate_pixels() {
            f.put_pixel(x + 1, y + 1, *p);
        }
        f
    }

    /// The outer border as `clean` chose it from imageproc's `find_contours`.
    fn imageproc_outer(framed: &GrayImage) -> Option<Vec<Point<i32>>> {
        use imageproc::contours::{BorderType, find_contours};
        let contours = find_contours::<i32>(framed);
        contours
            .iter()
            .filter(|c| {
                c.border_type == BorderType::Outer && c.parent.is_none() && c.points.len() >= 3
            })
            .map(|c| (imageproc::geometry::contour_area(&c.points), c))
            .fold(
                None::<(f64, &imageproc::contours::Contour<i32>)>,
                |best, (a, c)| match best {
                    Some((ba, _)) if ba >= a => best,
                    _ => Some((a, c)),
                },
            )
            .map(|(_, c)| c.points.clone())
    }

    /// The 5-7-11 chamfer distance's largest value by the textbook passes (Borgefors 1986),
    /// pixel by pixel with bounds checks, the outside counting as background.
    fn chamfer_reference(img: &GrayImage) -> i32 {
        let (w, h) = (img.width() as i64, img.height() as i64);
        let mut d: Vec<i64> = img
            .pixels()
            .map(|p| if p.0[0] != 0 { i64::MAX / 4 } else { 0 })
            .collect();
        let get = |d: &[i64], x: i64, y: i64| {
            if x < 0 || y < 0 || x >= w || y >= h {
                0
            } else {
                d[(y * w + x) as usize]
            }
        };
        let fwd = [
            (-1, -1, 7),
            (0, -1, 5),
            (1, -1, 7),
            (-2, -1, 11),
            (2, -1, 11),
            (-1, -2, 11),
            (1, -2, 11),
            (-1, 0, 5),
        ];
        for y in 0..h {
            for x in 0..w {
                let i = (y * w + x) as usize;
                if d[i] != 0 {
                    let m = fwd
                        .iter()
                        .map(|&(dx, dy, c)| get(&d, x + dx, y + dy) + c)
                        .min()
                        .unwrap();
                    d[i] = d[i].min(m);
                }
            }
        }
        for y in (0..h).rev() {
            for x in (0..w).rev() {
                let i = (y * w + x) as usize;
                if d[i] != 0 {
                    let m = fwd
                        .iter()
                        .map(|&(dx, dy, c)| get(&d, x - dx, y - dy) + c)
                        .min()
                        .unwrap();
                    d[i] = d[i].min(m);
                }
            }
        }
        d.into_iter().max().unwrap_or(0) as i32
    }

    fn image_strategy() -> impl proptest::strategy::Strategy<Value = GrayImage> {
        use proptest::prelude::*;
        (3u32..40, 3u32..30).prop_flat_map(|(w, h)| {
            (
                proptest::collection::vec((0..w, 0..h, 1..w, 1..h), 0..5),
                proptest::collection::vec((0..w, 0..h), 0..20),
            )
                .prop_map(move |(r, n)| random_image(w, h, &r, &n))
        })
    }

    /// Random images with about half the pixels set.
    fn noise_strategy() -> impl proptest::strategy::Strategy<Value = GrayImage> {
        use proptest::prelude::*;
        (3usize..40, 3usize..30).prop_flat_map(|(w, h)| {
            proptest::collection::vec(proptest::bool::ANY, w * h).prop_map(move |bits| {
                GrayImage::from_fn(w as u32, h as u32, |x, y| {
                    Luma([if bits[y as usize * w + x as usize] {
                        255
                    } else {
                        0
                    }])
                })
            })
        })
    }

    proptest::proptest! {
        /// The separable 3×3 min/max filter equals imageproc's erode/dilate (L∞, radius 1).
        #[test]
        fn filter3_matches_imageproc(img in image_strategy()) {
            use imageproc::distance_transform::Norm;
            proptest::prop_assert_eq!(erode3(&img), imageproc::morphology::erode(&img, Norm::LInf, 1));
            proptest::prop_assert_eq!(dilate3(&img), imageproc::morphology::dilate(&img, Norm::LInf, 1));
        }

        /// The flood fill keeps the component imageproc's 8-connected labelling finds largest
        /// (ties: the first met in raster order), or none when all are under the minimum area.
        #[test]
        fn largest_component_matches_imageproc_labelling(img in image_strategy(), min_area in 1u32..30) {
            use imageproc::region_labelling::{Connectivity, connected_components};
            let labels = connected_components(&img, Connectivity::Eight, Luma([0u8]));
            let mut area: Vec<u32> = Vec::new();
            let mut order: Vec<u32> = Vec::new(); // labels in raster order of first pixel
            for p in labels.pixels() {
                let l = p.0[0];
                if l == 0 { continue; }
                if area.len() <= l as usize { area.resize(l as usize + 1, 0); }
                if area[l as usize] == 0 { order.push(l); }
                area[l as usize] += 1;
            }
            let mut best: Option<u32> = None;
            for &l in &order {
                let a = area[l as usize];
                if a >= min_area && best.is_none_or(|b| a > area[b as usize]) {
                    best = Some(l);
                }
            }
            let want = best.map(|b| GrayImage::from_fn(img.width(), img.height(), |x, y| {
                Luma([if labels.get_pixel(x, y).0[0] == b { 255 } else { 0 }])
            }));
            proptest::prop_assert_eq!(largest_component(&img, min_area), want);
        }

        /// The outer-border tracer picks the border imageproc's `find_contours` gives, point for
        /// point: the largest-area outer border without a parent of at least 3 points (ties:
        /// the first), on the image framed by background as `clean` frames it.
        #[test]
        fn outer_border_matches_imageproc(img in image_strategy()) {
            let framed = frame(&img);
            proptest::prop_assert_eq!(largest_outer_border(&framed), imageproc_outer(&framed));
        }

        /// As above on dense noise (about half the pixels set): many components, holes, and
        /// components inside holes.
        #[test]
        fn outer_border_matches_imageproc_on_noise(img in noise_strategy()) {
            let framed = frame(&img);
            proptest::prop_assert_eq!(largest_outer_border(&framed), imageproc_outer(&framed));
        }

        /// The two-pass chamfer with running minima, in 16 and in 32 bits, equals the textbook
        /// two-pass 5-7-11 chamfer distance.
        #[test]
        fn chamfer_matches_the_textbook_passes(img in image_strategy()) {
            let want = chamfer_reference(&img);
            proptest::prop_assert_eq!(chamfer_max::<i16>(&img), want);
            proptest::prop_assert_eq!(chamfer_max::<i32>(&img), want);
        }

        /// The 5-7-11 chamfer distance of the deepest pixel is within 2.1 % of the Euclidean
        /// distance to the nearest background pixel centre found by brute force (Borgefors'
        /// bound for 5-7-11 is 2.02 %), the crop's outside counting as background.
        #[test]
        fn chamfer_depth_is_within_2_percent_of_brute_force(img in image_strategy()) {
            let (w, h) = (img.width() as i64, img.height() as i64);
            let bg: Vec<(i64, i64)> = (-1..=h)
                .flat_map(|y| (-1..=w).map(move |x| (x, y)))
                .filter(|&(x, y)| x < 0 || y < 0 || x >= w || y >= h || img.get_pixel(x as u32, y as u32).0[0] == 0)
                .collect();
            let mut deepest = 0.0f64;
            for y in 0..h {
                for x in 0..w {
                    if img.get_pixel(x as u32, y as u32).0[0] == 0 { continue; }
                    let d = bg.iter().map(|&(bx, by)| (((bx - x).pow(2) + (by - y).pow(2)) as f64).sqrt())
                        .fold(f64::INFINITY, f64::min);
                    deepest = deepest.max(d);
                }
            }
            // inscribed_diameter = 2 (depth − ½), floored at 1 px.
            let chamfer_depth = inscribed_diameter(&img) / 2.0 + 0.5;
            if deepest >= 1.0 {
                proptest::prop_assert!((chamfer_depth - deepest).abs() <= 0.021 * deepest + 1e-9,
                    "chamfer {} vs brute force {}", chamfer_depth, deepest);
            }
        }
    }
}
