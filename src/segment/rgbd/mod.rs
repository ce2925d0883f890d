//! The embedded RGB-D segmenter, geometry first (see [`RgbdSegmenter`]).

mod analysis;

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::sync::{Arc, Mutex};

use image::{ImageBuffer, Luma, RgbImage};

pub use analysis::{Analysis, Barrier, NONE, PlaneInfo, SUPPORT};

use super::{Prompts, RgbdFrame, SegmentError, Segmentation, Segmenter};
use crate::camera::Camera;
use crate::io::{DepthMap, Mask};

/// The options of [`RgbdSegmenter`] (the defaults suit a RealSense D415-like sensor at
/// 0.5–1 m; none was tuned on evaluation seeds).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RgbdOptions {
    /// The smoothed points and the normals are computed on a grid of one sample per
    /// `grid_px` × `grid_px` block (the block's mean depth where it is one surface), every
    /// pixel taking its block's (default 2: they are smoothed over ~11 px and need no finer
    /// grid; a quarter of the samples). Jumps, creases, planes and segments are found at full
    /// resolution; the lengths and areas below are in full-resolution pixels.
    pub grid_px: u32,
    /// Half-size of the box filter on the back-projected points before the normals, px
    /// (default 5: an 11 × 11 window, which takes a D415's 2 mm noise at 0.75 m to 0.2 mm).
    pub smooth_px: u32,
    /// Half-span of the central differences of the normals and of the crease test, px
    /// (default 5).
    pub normal_px: u32,
    /// Absolute part of a depth jump between 4-neighbours, metres (default 6 mm: twice the noise
    /// of a D415 difference at 0.75 m; the stray jumps noise makes are single pixels, filled).
    pub jump_m: f64,
    /// Relative part of a depth jump (default 0.8 % of the depth).
    pub jump_rel: f64,
    /// A span of `2 · normal_px` px whose smoothed points are farther apart than this many
    /// times its footprint is a jump (default 6: a surface seen at more than 80° from its
    /// normal).
    pub steep_ratio: f64,
    /// Concavity `(n_b − n_a) · (p_b − p_a)/|p_b − p_a|` below minus this is a crease
    /// (default 0.3: two surfaces meeting at ≥ 17° inwards).
    pub crease_concavity: f64,
    /// Jump and crease pixels in 4-connected patches smaller than this are noise, px
    /// (default 30).
    pub min_edge_px: usize,
    /// Surface pixels closer than this to a barrier are not part of a core, px (default 4):
    /// objects touching over a neck narrower than twice this fall apart.
    pub erode_px: u32,
    /// Connected cores smaller than this are not segments, px (default 150).
    pub min_segment_px: usize,
    /// How far the geodesic fill gives barrier and missing pixels to their nearest segment, px
    /// (default 40).
    pub fill_px: u32,
    /// Widest object in front that can cut one surface into pieces which are joined again
    /// (occlusion bridges), px (default 200: a wine bottle lying across a box at 0.5 m; 0:
    /// never).
    pub bridge_px: u32,
    /// RANSAC subsample step, px (default 8).
    pub ransac_step_px: u32,
    /// RANSAC triples per plane (default 200).
    pub ransac_iterations: usize,
    /// Smallest distance tolerance of a plane's pixels, metres (default 6 mm).
    pub plane_tol_m: f64,
    /// Depth noise `σ_z = c · z²`, 1/m (default 0.004, a D415); a plane's pixels lie within
    /// `max(plane_tol_m, 3 σ_z)`.
    pub noise_per_m: f64,
    /// Largest angle between a plane and a pixel's normal for the pixel to be on it, degrees
    /// (default 25).
    pub plane_normal_deg: f64,
    /// Planes are fitted while the best one holds at least this share of the remaining
    /// subsample (default 0.03).
    pub min_plane_share: f64,
    /// A support plane holds at least this share of the frame's valid pixels (default 0.015).
    pub min_support_share: f64,
    /// ... or this share when it is parallel (within 5°) to a support plane found before: a
    /// bin's floor below the table, mostly hidden by what lies on it (default 0.004).
    pub min_support_share_parallel: f64,
    /// A plane's pixels in 4-connected patches smaller than this are noise, px (default 400).
    pub min_plane_patch_px: usize,
    /// How far beyond a plane's outline to look for the surface that meets it, px (default 16).
    pub outline_look_px: u32,
    /// A surface beyond the outline more than this in front of or behind the plane decides
    /// the outline pixel, metres (default 10 mm).
    pub outline_step_m: f64,
    /// A plane is support when at most this share of its decided outline drops behind it
    /// (default 0.5).
    pub max_behind_share: f64,
    /// A plane that reaches the image border and is steep to the first support plane (a wall
    /// beside a floor) is support with up to this share of its decided outline behind it
    /// (default 0.75: a wall's rim drops to the table outside).
    pub max_behind_share_border: f64,
    /// Planes fitted at most (default 8: floor, four walls, table and two object faces).
    pub max_planes: usize,
    /// How far around a prompt to look for a segment's pixel, px (default 6).
    pub seed_radius_px: u32,
    /// Whole-bin mode: smallest object, px (default 600).
    pub min_object_px: usize,
    /// Whole-bin mode: an object's deepest pixel lies at least this far inside it, px
    /// (default 5: a box's rim, 1 cm wide, is thinner).
    pub min_object_radius_px: f64,
    /// Whole-bin mode: an object fills at least this share of its bounding box (default 0.1:
    /// a rim around the bin fills less).
    pub min_object_fill: f64,
}

impl Default for RgbdOptions {
    fn default() -> Self {
        Self {
            grid_px: 2,
            smooth_px: 5,
            normal_px: 5,
            jump_m: 0.006,
            jump_rel: 0.008,
            steep_ratio: 6.0,
            crease_concavity: 0.3,
            min_edge_px: 30,
            erode_px: 4,
            min_segment_px: 150,
            fill_px: 40,
            bridge_px: 200,
            ransac_step_px: 8,
            ransac_iterations: 200,
            plane_tol_m: 0.006,
            noise_per_m: 0.004,
            plane_normal_deg: 25.0,
            min_plane_share: 0.03,
            min_support_share: 0.015,
            min_support_share_parallel: 0.004,
            min_plane_patch_px: 400,
            outline_look_px: 16,
            outline_step_m: 0.010,
            max_behind_share: 0.5,
            max_behind_share_border: 0.75,
            max_planes: 8,
            seed_radius_px: 6,
            min_object_px: 600,
            min_object_radius_px: 5.0,
            min_object_fill: 0.1,
        }
    }
}

/// Frames analysed most recently, kept for their next prompts.
const CACHE: usize = 4;

/// The embedded RGB-D segmenter: geometry first, colour only to break ties.
///
/// Per frame (cached, so further prompts on one frame cost only the selection):
/// 1. **Back-projection** of every pixel (the camera's undistortion on an 8 px grid,
///    interpolated), a box filter of the points (integral images over the valid pixels) and
///    **normals** from central differences of the smoothed points, oriented to the camera.
/// 2. **Barriers**: missing depth; depth jumps between 4-neighbours (`> max(jump_m, jump_rel ·
///    z)`); spans too steep to be one surface; **concave creases** — the local-convexity test
///    of LCCP/CPC between the pixels `normal_px` either side (horizontally and vertically): two
///    surface pieces belong together when `(n_b − n_a) · d̂ ≥ −crease_concavity`, `d̂` the
///    direction from `a` to `b`: convex edges (a box's, a can's rim) join, concave ones (where
///    two objects, or an object and the floor, meet) separate.
/// 3. **Support**: sequential RANSAC planes on a subsample; a plane's pixels (near it, normals
///    agreeing) are support — floor, walls, table — when it holds enough of the frame and its
///    outline meets surfaces in front of it (things stand on a support and occlude it) rather
///    than drops behind it (an object's flat face ends in drops): the cereal box lying flat is
///    not the floor.
/// 4. **Segments**: connected components of the remaining pixels (4-neighbours), then a
///    geodesic fill gives every barrier and missing pixel to the nearest segment or the support
///    (missing depth inside an object goes with its neighbours; a crease is split down its
///    middle).
/// 5. **Occlusion bridges**: pieces of one surface that an object in front cuts apart (a pen
///    across a bottle) are joined when straight walks across the occluder land on the
///    continuation of the surface (`bridge_px`).
///
/// Per prompt: the mask is the union of the segments under the positive points. A negative
/// point in a positive segment splits it by competitive growth (Dijkstra from every point; a
/// step costs `1 + |Δcolour|/10 + 20 (1 − n·n')`: colour is only the tie-breaker between
/// surfaces geometry cannot tell apart); a negative point in another segment changes nothing.
/// A box clips the mask; with a box alone, the segments mostly inside it are the object.
/// A positive point on the support is an error ([`SegmentError::OnSupport`]).
///
/// **Confidence**: the share of the mask's outline that separates it from another segment or
/// the support (geometry closed it); the rest was cut by a negative point or the box.
#[derive(Debug, Default)]
pub struct RgbdSegmenter {
    /// The options.
    pub options: RgbdOptions,
    cache: Mutex<Vec<(u64, Arc<Analysis>)>>,
}

impl Clone for RgbdSegmenter {
    fn clone(&self) -> Self {
        Self::new(self.options)
    }
}

/// One object of [`RgbdSegmenter::segment_all`].
#[derive(Debug, Clone, PartialEq)]
pub struct BinObject {
    /// Its value in the instance map (1, 2, ...: largest first).
    pub id: u16,
    /// Pixels, px.
    pub area_px: usize,
    /// Bounding box `[x, y, w, h]`, px.
    pub bbox_px: [u32; 4],
    /// The pixel farthest from its outline, px `[x, y]`.
    pub deepest_px: [u32; 2],
}

/// Every object of a frame: [`RgbdSegmenter::segment_all`].
#[derive(Debug, Clone, PartialEq)]
pub struct BinSegmentation {
    /// 16-bit instance map (0 = background).
    pub map: ImageBuffer<Luma<u16>, Vec<u16>>,
    /// The objects, largest first.
    pub objects: Vec<BinObject>,
    /// How many support planes were removed.
    pub support_planes: usize,
}

impl BinSegmentation {
    /// `{"objects": [{"id", "area_px", "bbox_px": [x, y, w, h], "deepest_px": [x, y]}],
    /// "support_planes"}`.
    pub fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "objects": self.objects.iter().map(|o| serde_json::json!({
                "id": o.id, "area_px": o.area_px, "bbox_px": o.bbox_px, "deepest_px": o.deepest_px,
            })).collect::<Vec<_>>(),
            "support_planes": self.support_planes,
        })
    }

    /// The mask (0/255) of object `id`.
    pub fn mask(&self, id: u16) -> Mask {
        Mask::from_fn(self.map.width(), self.map.height(), |x, y| {
            Luma([if self.map.get_pixel(x, y).0[0] == id {
                255
            } else {
                0
            }])
        })
    }
}

fn frame_key(depth: &DepthMap, camera: &Camera, o: &RgbdOptions) -> u64 {
    // FNV-1a over the size, the depth values, the camera and the options.
    let mut hsh: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |v: u64| {
        hsh ^= v;
        hsh = hsh.wrapping_mul(0x0000_0100_0000_01b3);
    };
    let (w, h) = depth.dimensions();
    eat(u64::from(w) << 32 | u64::from(h));
    // The depth values two by two in four interleaved FNV-1a lanes (independent multiplies: a
    // quarter of one lane's latency chain), the lanes' hashes then in order.
    let d = depth.as_slice();
    let mut lanes = [0xcbf2_9ce4_8422_2325u64; 4];
    let mut quads = d.chunks_exact(8);
    for c in &mut quads {
        for (i, l) in lanes.iter_mut().enumerate() {
            let v = u64::from(c[2 * i].to_bits()) << 32 | u64::from(c[2 * i + 1].to_bits());
            *l = (*l ^ v).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    for v in quads.remainder() {
        lanes[0] = (lanes[0] ^ u64::from(v.to_bits())).wrapping_mul(0x0000_0100_0000_01b3);
    }
    for l in lanes {
        eat(l);
    }
    let r = depth.range();
    eat(format!("{r:?}").len() as u64);
    for v in [camera.fx, camera.fy, camera.cx, camera.cy] {
        eat(v.to_bits());
    }
    for v in camera.dist.to_array() {
        eat(v.to_bits());
    }
    eat(format!("{o:?}")
        .bytes()
        .fold(0u64, |a, b| a.wrapping_mul(31) + u64::from(b)));
    hsh
}

impl RgbdSegmenter {
    /// A segmenter with these options.
    pub fn new(options: RgbdOptions) -> Self {
        Self {
            options,
            cache: Mutex::new(Vec::new()),
        }
    }

    /// One process-wide segmenter with the default options (its cache shared by every caller
    /// that has no segmenter of its own).
    pub fn shared() -> Arc<Self> {
        static SHARED: std::sync::OnceLock<Arc<RgbdSegmenter>> = std::sync::OnceLock::new();
        Arc::clone(SHARED.get_or_init(|| Arc::new(Self::default())))
    }

    /// Checks the options: every length and tolerance finite and > 0.
    pub fn validate(&self) -> Result<(), SegmentError> {
        let o = &self.options;
        let bad = |field, value, why| Err(SegmentError::BadOption { field, value, why });
        for (field, value) in [
            ("jump_m", o.jump_m),
            ("steep_ratio", o.steep_ratio),
            ("crease_concavity", o.crease_concavity),
            ("plane_tol_m", o.plane_tol_m),
            ("plane_normal_deg", o.plane_normal_deg),
            ("outline_step_m", o.outline_step_m),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return bad(field, value, "must be finite and > 0");
            }
        }
        for (field, value) in [
            ("jump_rel", o.jump_rel),
            ("noise_per_m", o.noise_per_m),
            ("min_plane_share", o.min_plane_share),
            ("min_support_share", o.min_support_share),
            ("min_support_share_parallel", o.min_support_share_parallel),
            ("max_behind_share", o.max_behind_share),
            ("max_behind_share_border", o.max_behind_share_border),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return bad(field, value, "must be finite and ≥ 0");
            }
        }
        if o.normal_px == 0 {
            return bad("normal_px", 0.0, "must be ≥ 1");
        }
        Ok(())
    }

    /// The frame's analysis (from the cache when this frame was analysed recently).
    pub fn analysis(
        &self,
        depth: &DepthMap,
        camera: &Camera,
    ) -> Result<Arc<Analysis>, SegmentError> {
        self.validate()?;
        let key = frame_key(depth, camera, &self.options);
        if let Ok(c) = self.cache.lock()
            && let Some((_, a)) = c.iter().find(|(k, _)| *k == key)
        {
            return Ok(Arc::clone(a));
        }
        let a = Arc::new(analysis::analyse(depth, camera, &self.options));
        if let Ok(mut c) = self.cache.lock() {
            c.retain(|(k, _)| *k != key);
            c.insert(0, (key, Arc::clone(&a)));
            c.truncate(CACHE);
        }
        Ok(a)
    }

    /// The segment under a prompt: the pixel's label, or the nearest segment pixel within
    /// `seed_radius_px` of a pixel that belongs to nothing.
    fn seed(
        &self,
        a: &Analysis,
        depth: &DepthMap,
        p: [f64; 2],
    ) -> Result<(usize, u32), SegmentError> {
        let (cx, cy) = (p[0].round() as i64, p[1].round() as i64);
        let (w, h) = (a.w as i64, a.h as i64);
        let cx = cx.clamp(0, w - 1);
        let cy = cy.clamp(0, h - 1);
        let k = cy as usize * a.w + cx as usize;
        match a.label[k] {
            SUPPORT => return Err(SegmentError::OnSupport { x: p[0], y: p[1] }),
            NONE => {}
            l => return Ok((k, l)),
        }
        let r = i64::from(self.options.seed_radius_px);
        let mut best: Option<(i64, usize)> = None;
        let mut depth_near = false;
        for y in (cy - r).max(0)..=(cy + r).min(h - 1) {
            for x in (cx - r).max(0)..=(cx + r).min(w - 1) {
                let d2 = (x - cx).pow(2) + (y - cy).pow(2);
                if d2 > r * r {
                    continue;
                }
                depth_near |= depth.get(x, y).is_some();
                let q = y as usize * a.w + x as usize;
                if a.label[q] >= 2 && best.is_none_or(|(b, _)| d2 < b) {
                    best = Some((d2, q));
                }
            }
        }
        match best {
            Some((_, q)) => Ok((q, a.label[q])),
            None if depth_near => Err(SegmentError::OnSupport { x: p[0], y: p[1] }),
            None => Err(SegmentError::NoDepthAtPrompt {
                x: p[0],
                y: p[1],
                radius_px: self.options.seed_radius_px,
            }),
        }
    }

    /// Every object above the support, with no prompt: the segments of at least
    /// `min_object_px` that do not touch the image border (the border is background), are not
    /// thin (`min_object_radius_px`) and fill their box (`min_object_fill`).
    pub fn segment_all(&self, frame: &RgbdFrame<'_>) -> Result<BinSegmentation, SegmentError> {
        let a = self.analysis(frame.depth, frame.camera)?;
        let (w, h) = (a.w, a.h);
        if w == 0 || h == 0 {
            return Ok(BinSegmentation {
                map: ImageBuffer::new(w as u32, h as u32),
                objects: Vec::new(),
                support_planes: 0,
            });
        }
        let mut border = vec![false; a.area.len()];
        for x in 0..w {
            border[a.label[x] as usize] = true;
            border[a.label[(h - 1) * w + x] as usize] = true;
        }
        for y in 0..h {
            border[a.label[y * w] as usize] = true;
            border[a.label[y * w + w - 1] as usize] = true;
        }
        let mut keep: Vec<u32> = (2..a.area.len() as u32)
            .filter(|&l| !border[l as usize] && a.area[l as usize] >= self.options.min_object_px)
            .collect();
        keep.sort_by_key(|&l| (Reverse(a.area[l as usize]), l));
        // Boxes and deepest points; thin or sparse segments (a box's rim, a strip of wall the
        // planes missed) are not objects.
        let mut found = Vec::new();
        for &l in &keep {
            let (bbox, deepest, radius) = bbox_and_deepest(&a, l);
            let fill = a.area[l as usize] as f64 / (f64::from(bbox[2]) * f64::from(bbox[3]));
            if radius >= self.options.min_object_radius_px && fill >= self.options.min_object_fill {
                found.push((l, bbox, deepest));
            }
        }
        let mut id_of = vec![0u16; a.area.len()];
        let mut objects = Vec::new();
        for (i, (l, bbox, deepest)) in found.into_iter().enumerate() {
            let id = u16::try_from(i + 1).unwrap_or(u16::MAX);
            id_of[l as usize] = id;
            objects.push(BinObject {
                id,
                area_px: a.area[l as usize],
                bbox_px: bbox,
                deepest_px: deepest,
            });
        }
        let map = ImageBuffer::from_fn(w as u32, h as u32, |x, y| {
            Luma([id_of[a.label[y as usize * w + x as usize] as usize]])
        });
        Ok(BinSegmentation {
            map,
            objects,
            support_planes: a.planes.iter().filter(|p| p.support).count(),
        })
    }

    fn select(
        &self,
        a: &Analysis,
        frame: &RgbdFrame<'_>,
        prompts: &Prompts,
    ) -> Result<(Vec<bool>, Option<[usize; 4]>), SegmentError> {
        let (w, h) = (a.w, a.h);
        let n = w * h;
        let inside_box = |k: usize| {
            prompts.bbox.is_none_or(|b| {
                let (x, y) = ((k % w) as f64, (k / w) as f64);
                x >= b[0] && x <= b[2] && y >= b[1] && y <= b[3]
            })
        };
        let mut pos: Vec<(usize, u32)> = Vec::new();
        for p in &prompts.positive {
            pos.push(self.seed(a, frame.depth, *p)?);
        }
        let mut chosen = vec![false; a.area.len()];
        if let (true, Some(b)) = (pos.is_empty(), prompts.bbox) {
            let mut inside = vec![0usize; a.area.len()];
            for k in 0..n {
                if inside_box(k) {
                    inside[a.label[k] as usize] += 1;
                }
            }
            for l in 2..a.area.len() {
                chosen[l] = a.area[l] > 0 && inside[l] * 2 >= a.area[l];
            }
            if !chosen.iter().any(|c| *c) {
                let c = [
                    ((b[0] + b[2]) / 2.0).clamp(0.0, (w - 1) as f64),
                    ((b[1] + b[3]) / 2.0).clamp(0.0, (h - 1) as f64),
                ];
                pos.push(self.seed(a, frame.depth, c)?);
            }
        }
        for (_, l) in &pos {
            chosen[*l as usize] = true;
        }
        // Only the chosen segments' boxes can hold the mask.
        let win = window(a, &chosen);
        let mut mask = vec![false; n];
        if let Some([x0, y0, x1, y1]) = win {
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let k = y * w + x;
                    mask[k] = chosen[a.label[k] as usize] && inside_box(k);
                }
            }
        }
        // Negative points inside a chosen segment split it.
        let neg: Vec<(usize, u32)> = prompts
            .negative
            .iter()
            .filter_map(|p| self.seed(a, frame.depth, *p).ok())
            .filter(|(_, l)| chosen[*l as usize])
            .collect();
        if !neg.is_empty() {
            let lost = split(a, frame.rgb, &mask, &pos, &neg);
            for k in 0..n {
                if lost[k] {
                    mask[k] = false;
                }
            }
        }
        Ok((mask, win))
    }
}

/// Competitive growth over the mask's pixels from the positive and negative seeds; the pixels
/// the negatives reach first.
fn split(
    a: &Analysis,
    rgb: Option<&RgbImage>,
    mask: &[bool],
    pos: &[(usize, u32)],
    neg: &[(usize, u32)],
) -> Vec<bool> {
    let (w, h) = (a.w, a.h);
    let n = w * h;
    let mut cost = vec![f32::INFINITY; n];
    let mut side = vec![0u8; n]; // 1 positive, 2 negative
    let mut heap = BinaryHeap::new();
    for (seeds, s) in [(pos, 1u8), (neg, 2u8)] {
        for (k, _) in seeds {
            if mask[*k] && cost[*k] > 0.0 {
                cost[*k] = 0.0;
                side[*k] = s;
                heap.push(Reverse((0u32, *k)));
            }
        }
    }
    let colour = |k: usize| {
        rgb.map(|img| {
            let c = img.get_pixel((k % w) as u32, (k / w) as u32).0;
            [f32::from(c[0]), f32::from(c[1]), f32::from(c[2])]
        })
    };
    while let Some(Reverse((cb, k))) = heap.pop() {
        let c = f32::from_bits(cb);
        if c > cost[k] {
            continue;
        }
        let (x, y) = (k % w, k / w);
        let ck = colour(k);
        let nk = a.normal_at(k);
        let mut next = |q: usize| {
            if !mask[q] {
                return;
            }
            let mut step = 1.0;
            if let (Some(p), Some(r)) = (ck, colour(q)) {
                let d: f32 = (0..3).map(|i| (p[i] - r[i]).powi(2)).sum();
                step += d.sqrt() / 10.0;
            }
            let nq = a.normal_at(q);
            if nk[2] != 0.0 && nq[2] != 0.0 {
                step += 20.0 * (1.0 - (nk[0] * nq[0] + nk[1] * nq[1] + nk[2] * nq[2])).max(0.0);
            }
            let cq = c + step;
            if cq < cost[q] {
                cost[q] = cq;
                side[q] = side[k];
                heap.push(Reverse((cq.to_bits(), q)));
            }
        };
        if x > 0 {
            next(k - 1);
        }
        if x + 1 < w {
            next(k + 1);
        }
        if y > 0 {
            next(k - w);
        }
        if y + 1 < h {
            next(k + w);
        }
    }
    side.iter().map(|s| *s == 2).collect()
}

/// The union `[x0, y0, x1, y1]` (inclusive) of the boxes of the labels `chosen`.
fn window(a: &Analysis, chosen: &[bool]) -> Option<[usize; 4]> {
    let mut win: Option<[usize; 4]> = None;
    for (l, b) in a.bbox.iter().enumerate() {
        if !chosen[l] || b[0] > b[2] {
            continue;
        }
        let b = b.map(|v| v as usize);
        win = Some(win.map_or(b, |u| {
            [
                u[0].min(b[0]),
                u[1].min(b[1]),
                u[2].max(b[2]),
                u[3].max(b[3]),
            ]
        }));
    }
    win
}

/// Bounding box `[x, y, w, h]`, deepest pixel and its distance to the outline (px) of label `l` (the distance transform on its
/// box with a one-pixel margin, so the image border counts as outline).
fn bbox_and_deepest(a: &Analysis, l: u32) -> ([u32; 4], [u32; 2], f64) {
    let (label, w, h) = (&a.label, a.w, a.h);
    let [x0, y0, x1, y1] = a.bbox[l as usize].map(|v| v as usize);
    if x1 < x0 {
        return ([0; 4], [0; 2], 0.0);
    }
    let (bw, bh) = (x1 - x0 + 3, y1 - y0 + 3);
    let outside = image::GrayImage::from_fn(bw as u32, bh as u32, |x, y| {
        let (x, y) = (x as i64 + x0 as i64 - 1, y as i64 + y0 as i64 - 1);
        let inside = x >= 0
            && y >= 0
            && (x as usize) < w
            && (y as usize) < h
            && label[y as usize * w + x as usize] == l;
        Luma([if inside { 0 } else { 255 }])
    });
    let dt = imageproc::distance_transform::euclidean_squared_distance_transform(&outside);
    let mut best = (0f64, 0u32, 0u32);
    for (x, y, p) in dt.enumerate_pixels() {
        if p.0[0] > best.0 {
            best = (p.0[0], x, y);
        }
    }
    (
        [
            x0 as u32,
            y0 as u32,
            (x1 - x0 + 1) as u32,
            (y1 - y0 + 1) as u32,
        ],
        [best.1 + x0 as u32 - 1, best.2 + y0 as u32 - 1],
        best.0.sqrt(),
    )
}

impl Segmenter for RgbdSegmenter {
    fn name(&self) -> &str {
        "rgbd"
    }

    fn segment(
        &self,
        frame: &RgbdFrame<'_>,
        prompts: &Prompts,
    ) -> Result<Segmentation, SegmentError> {
        self.validate()?;
        let (w, h) = frame.dimensions();
        prompts.check(w, h)?;
        if let Some(img) = frame.rgb {
            frame
                .depth
                .check_same_size("the colour image", img.width(), img.height())?;
        }
        let a = self.analysis(frame.depth, frame.camera)?;
        let (sel, win) = self.select(&a, frame, prompts)?;
        let (wu, hu) = (a.w, a.h);
        // Confidence: outline edges onto another label vs all outline edges.
        let (mut closed, mut total) = (0usize, 0usize);
        let mut raw = vec![0u8; wu * hu];
        if let Some([x0, y0, x1, y1]) = win {
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let k = y * wu + x;
                    if !sel[k] {
                        continue;
                    }
                    raw[k] = 255;
                    let mut edge = |q: usize| {
                        if !sel[q] {
                            total += 1;
                            closed += usize::from(a.label[q] != a.label[k]);
                        }
                    };
                    if x > 0 {
                        edge(k - 1);
                    }
                    if x + 1 < wu {
                        edge(k + 1);
                    }
                    if y > 0 {
                        edge(k - wu);
                    }
                    if y + 1 < hu {
                        edge(k + wu);
                    }
                }
            }
        }
        let mask = Mask::from_raw(w, h, raw).expect("the mask has the frame's size");
        Ok(Segmentation {
            mask,
            confidence: if total == 0 {
                0.0
            } else {
                closed as f64 / total as f64
            },
        })
    }
}
