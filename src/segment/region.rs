//! The RGB-D region segmenter (see [`RegionSegmenter`]).

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use image::{Luma, RgbImage};

use super::{Prompts, RgbdFrame, SegmentError, Segmentation, Segmenter};
use crate::io::{DepthMap, Mask};

/// Competitive region growing over the depth map (and colour, when given).
///
/// Every prompt is a seed; all seeds grow at once in order of a path cost (Dijkstra), and each
/// pixel goes to the seed that reaches it most cheaply, so a negative point claims the pixels
/// nearer to it than to any positive point. Between 4-neighbours `p → q`:
///
/// - a **barrier** (never crossed) where `q` has no depth, where `|z_q − z_p| > max(jump_m,
///   jump_rel · z_p)` (a depth discontinuity: an object's silhouette), or where the colour
///   distance `|c_q − c_p|` (RGB, 0–255 per channel, Euclidean) exceeds `colour_step`;
/// - otherwise a **cost** `1 + |z_q − z_p| / jump_m + |c_q − c_seed| / colour_step`, so paths prefer
///   smooth surfaces whose colour stays near the seed's.
///
/// Positive regions are then the mask. Pixels without depth inside the object (specular holes)
/// stay out; the measuring core's clean-up fills them. A box limits the growth to its pixels;
/// with a box and no positive point, the seed is the pixel with depth nearest the box's centre.
///
/// **Confidence**: the share of the mask's outline that lies on a barrier. Each 4-neighbour pair
/// `(p, q)` with `p` in the mask and `q` inside the image but not in it is one edge of the
/// outline; it counts as closed when `q` has no depth, or the depth jump or colour step between
/// them is a barrier. Edges where the growth stopped only because a negative seed's region or
/// the box edge was reached count as open. 1 means the object is closed off by depth or colour
/// edges all round; 0.5 that half its outline is an arbitrary meeting line. Edges on the image
/// border are not counted; a mask with no counted edge has confidence 0.
///
/// ```
/// use girth::Camera;
/// use girth::io::DepthMap;
/// use girth::segment::{Prompts, RegionSegmenter, RgbdFrame, Segmenter};
/// // A 20 × 20 px box top at 0.55 m on a floor at 0.70 m.
/// let mut depth = DepthMap::from_metres(60, 40, vec![0.70; 60 * 40]);
/// for y in 10..30 {
///     for x in 10..30 {
///         depth.set(x, y, 0.55);
///     }
/// }
/// let camera = Camera::pinhole(50.0, 50.0, 29.5, 19.5).unwrap();
/// let frame = RgbdFrame { rgb: None, depth: &depth, camera: &camera };
/// let prompts = Prompts { positive: vec![[20.0, 20.0]], ..Prompts::default() };
/// let seg = RegionSegmenter::default().segment(&frame, &prompts).unwrap();
/// assert_eq!(seg.mask.pixels().filter(|p| p.0[0] > 0).count(), 400); // the box top, no floor
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RegionSegmenter {
    /// Absolute part of the depth barrier, metres (default 4 mm).
    pub jump_m: f64,
    /// Relative part of the depth barrier (default 1.5 % of the depth).
    pub jump_rel: f64,
    /// Colour step between neighbours that is a barrier (default 40).
    pub colour_step: f64,
    /// How far around a prompt to look for a pixel with depth, px (default 6).
    pub seed_radius_px: u32,
}

impl Default for RegionSegmenter {
    fn default() -> Self {
        Self {
            jump_m: 0.004,
            jump_rel: 0.015,
            colour_step: 40.0,
            seed_radius_px: 6,
        }
    }
}

impl RegionSegmenter {
    /// Checks the fields: `jump_m` and `colour_step` finite and > 0, `jump_rel` finite and ≥ 0
    /// (a NaN barrier would let every step through, or none).
    pub fn validate(&self) -> Result<(), SegmentError> {
        let bad = |field, value, why| Err(SegmentError::BadOption { field, value, why });
        for (field, value) in [("jump_m", self.jump_m), ("colour_step", self.colour_step)] {
            if !(value.is_finite() && value > 0.0) {
                return bad(field, value, "must be finite and > 0");
            }
        }
        if !(self.jump_rel.is_finite() && self.jump_rel >= 0.0) {
            return bad("jump_rel", self.jump_rel, "must be finite and ≥ 0");
        }
        Ok(())
    }

    fn seed(&self, depth: &DepthMap, p: [f64; 2]) -> Result<(u32, u32), SegmentError> {
        let (w, h) = depth.dimensions();
        if !(p[0] >= -0.5 && p[1] >= -0.5 && p[0] < f64::from(w) - 0.5 && p[1] < f64::from(h) - 0.5)
        {
            return Err(SegmentError::PromptOutside {
                x: p[0],
                y: p[1],
                width: w,
                height: h,
            });
        }
        let (cx, cy) = (p[0].round() as i64, p[1].round() as i64);
        let r = i64::from(self.seed_radius_px);
        let mut best: Option<(i64, (u32, u32))> = None;
        for y in cy - r..=cy + r {
            for x in cx - r..=cx + r {
                let d2 = (x - cx).pow(2) + (y - cy).pow(2);
                if d2 <= r * r && depth.get(x, y).is_some() && best.is_none_or(|(b, _)| d2 < b) {
                    best = Some((d2, (x as u32, y as u32)));
                }
            }
        }
        best.map(|(_, s)| s).ok_or(SegmentError::NoDepthAtPrompt {
            x: p[0],
            y: p[1],
            radius_px: self.seed_radius_px,
        })
    }
}

fn colour_dist(a: &image::Rgb<u8>, b: [f64; 3]) -> f64 {
    let d: f64 = (0..3).map(|i| (f64::from(a.0[i]) - b[i]).powi(2)).sum();
    d.sqrt()
}

impl RegionSegmenter {
    /// Whether the step `p → q` (4-neighbours, both inside the image) is a barrier: `q` without
    /// depth, a depth jump, or a colour step.
    fn barrier(
        &self,
        depth: &DepthMap,
        rgb: Option<&RgbImage>,
        p: (u32, u32),
        q: (u32, u32),
    ) -> bool {
        let (Some(zp), Some(zq)) = (
            depth.get(i64::from(p.0), i64::from(p.1)),
            depth.get(i64::from(q.0), i64::from(q.1)),
        ) else {
            return true;
        };
        let (zp, zq) = (f64::from(zp), f64::from(zq));
        if (zq - zp).abs() > self.jump_m.max(self.jump_rel * zp) {
            return true;
        }
        rgb.is_some_and(|img| {
            let cp = img.get_pixel(p.0, p.1).0;
            colour_dist(
                img.get_pixel(q.0, q.1),
                [f64::from(cp[0]), f64::from(cp[1]), f64::from(cp[2])],
            ) > self.colour_step
        })
    }

    /// The share of the mask's outline that lies on barriers (see the type's doc).
    fn confidence(&self, depth: &DepthMap, rgb: Option<&RgbImage>, mask: &Mask) -> f64 {
        let (w, h) = mask.dimensions();
        let (mut closed, mut total) = (0usize, 0usize);
        for y in 0..h {
            for x in 0..w {
                if mask.get_pixel(x, y).0[0] == 0 {
                    continue;
                }
                for (dx, dy) in [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)] {
                    let (nx, ny) = (i64::from(x) + dx, i64::from(y) + dy);
                    if nx < 0 || ny < 0 || nx >= i64::from(w) || ny >= i64::from(h) {
                        continue;
                    }
                    let q = (nx as u32, ny as u32);
                    if mask.get_pixel(q.0, q.1).0[0] > 0 {
                        continue;
                    }
                    total += 1;
                    if self.barrier(depth, rgb, (x, y), q) {
                        closed += 1;
                    }
                }
            }
        }
        if total == 0 {
            0.0
        } else {
            closed as f64 / total as f64
        }
    }

    /// The region mask (see the type's doc).
    fn grow(
        &self,
        rgb: Option<&RgbImage>,
        depth: &DepthMap,
        prompts: &Prompts,
    ) -> Result<Mask, SegmentError> {
        self.validate()?;
        let (w, h) = depth.dimensions();
        prompts.check(w, h)?;
        let inside_box = |x: u32, y: u32| {
            prompts.bbox.is_none_or(|b| {
                let (x, y) = (f64::from(x), f64::from(y));
                x >= b[0] && x <= b[2] && y >= b[1] && y <= b[3]
            })
        };
        // Seeds: (pixel, positive?). Colours of each seed for the drift term.
        let mut seeds = Vec::new();
        for p in &prompts.positive {
            seeds.push((self.seed(depth, *p)?, true));
        }
        if let (true, Some(b)) = (prompts.positive.is_empty(), prompts.bbox) {
            let c = [
                ((b[0] + b[2]) / 2.0).clamp(0.0, f64::from(w - 1)),
                ((b[1] + b[3]) / 2.0).clamp(0.0, f64::from(h - 1)),
            ];
            seeds.push((self.seed(depth, c)?, true));
        }
        for p in &prompts.negative {
            // A negative point without depth near it cannot claim anything; it is not an error.
            if let Ok(s) = self.seed(depth, *p) {
                seeds.push((s, false));
            }
        }
        let idx = |x: u32, y: u32| y as usize * w as usize + x as usize;
        let n = w as usize * h as usize;
        let mut label: Vec<u32> = vec![u32::MAX; n]; // seed index
        let mut cost = vec![f64::INFINITY; n];
        let mut heap = BinaryHeap::new();
        let seed_colour: Vec<[f64; 3]> = seeds
            .iter()
            .map(|((x, y), _)| {
                rgb.map(|img| {
                    let c = img.get_pixel(*x, *y).0;
                    [f64::from(c[0]), f64::from(c[1]), f64::from(c[2])]
                })
                .unwrap_or([0.0; 3])
            })
            .collect();
        for (i, ((x, y), _)) in seeds.iter().enumerate() {
            let k = idx(*x, *y);
            if cost[k] > 0.0 {
                cost[k] = 0.0;
                label[k] = i as u32;
                // Costs are finite and non-negative, so their bit patterns order like the values.
                heap.push(Reverse((0u64, k)));
            }
        }
        while let Some(Reverse((c_bits, k))) = heap.pop() {
            let c = f64::from_bits(c_bits);
            if c > cost[k] {
                continue;
            }
            let (x, y) = ((k % w as usize) as u32, (k / w as usize) as u32);
            let zp = f64::from(
                depth
                    .get(i64::from(x), i64::from(y))
                    .expect("seeded pixels have depth"),
            );
            let s = label[k] as usize;
            for (dx, dy) in [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)] {
                let (nx, ny) = (i64::from(x) + dx, i64::from(y) + dy);
                let Some(zq) = depth.get(nx, ny) else {
                    continue;
                };
                let (nx, ny) = (nx as u32, ny as u32);
                if !inside_box(nx, ny) {
                    continue;
                }
                let dz = (f64::from(zq) - zp).abs();
                if dz > self.jump_m.max(self.jump_rel * zp) {
                    continue;
                }
                let mut step = 1.0 + dz / self.jump_m;
                if let Some(img) = rgb {
                    let cq = img.get_pixel(nx, ny);
                    let cp = img.get_pixel(x, y).0;
                    let local =
                        colour_dist(cq, [f64::from(cp[0]), f64::from(cp[1]), f64::from(cp[2])]);
                    if local > self.colour_step {
                        continue;
                    }
                    step += colour_dist(cq, seed_colour[s]) / self.colour_step;
                }
                let kq = idx(nx, ny);
                let cq = c + step;
                if cq < cost[kq] {
                    cost[kq] = cq;
                    label[kq] = s as u32;
                    heap.push(Reverse((cq.to_bits(), kq)));
                }
            }
        }
        let mut mask = Mask::new(w, h);
        for (k, l) in label.iter().enumerate() {
            if *l != u32::MAX && seeds[*l as usize].1 {
                mask.put_pixel(
                    (k % w as usize) as u32,
                    (k / w as usize) as u32,
                    Luma([255]),
                );
            }
        }
        Ok(mask)
    }
}

impl Segmenter for RegionSegmenter {
    fn name(&self) -> &str {
        "region"
    }

    fn segment(
        &self,
        frame: &RgbdFrame<'_>,
        prompts: &Prompts,
    ) -> Result<Segmentation, SegmentError> {
        if let Some(img) = frame.rgb {
            frame
                .depth
                .check_same_size("the colour image", img.width(), img.height())?;
        }
        let mask = self.grow(frame.rgb, frame.depth, prompts)?;
        let confidence = self.confidence(frame.depth, frame.rgb, &mask);
        Ok(Segmentation { mask, confidence })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Camera;

    fn seg(
        rgb: Option<&RgbImage>,
        depth: &DepthMap,
        prompts: &Prompts,
    ) -> Result<Segmentation, SegmentError> {
        seg_with(&RegionSegmenter::default(), rgb, depth, prompts)
    }

    fn seg_with(
        s: &RegionSegmenter,
        rgb: Option<&RgbImage>,
        depth: &DepthMap,
        prompts: &Prompts,
    ) -> Result<Segmentation, SegmentError> {
        let (w, h) = depth.dimensions();
        let camera = Camera::pinhole(500.0, 500.0, f64::from(w) / 2.0, f64::from(h) / 2.0)
            .unwrap()
            .with_size(w, h);
        let frame = RgbdFrame {
            rgb,
            depth,
            camera: &camera,
        };
        s.segment(&frame, prompts)
    }

    /// Two boxes (tops at 0.55 m and 0.60 m) on a floor at 0.70 m.
    fn scene() -> DepthMap {
        let mut d = DepthMap::from_metres(80, 40, vec![0.70; 3200]);
        for y in 10..30 {
            for x in 10..30 {
                d.set(x, y, 0.55);
            }
            for x in 30..60 {
                d.set(x, y, 0.60);
            }
        }
        d
    }

    fn count(m: &Mask) -> usize {
        m.pixels().filter(|p| p.0[0] > 0).count()
    }

    #[test]
    fn nan_or_negative_fields_are_refused_before_any_growing() {
        let prompts = Prompts {
            positive: vec![[20.0, 20.0]],
            ..Prompts::default()
        };
        for (field, s) in [
            (
                "jump_m",
                RegionSegmenter {
                    jump_m: f64::NAN,
                    ..Default::default()
                },
            ),
            (
                "jump_rel",
                RegionSegmenter {
                    jump_rel: -0.1,
                    ..Default::default()
                },
            ),
            (
                "colour_step",
                RegionSegmenter {
                    colour_step: 0.0,
                    ..Default::default()
                },
            ),
        ] {
            let e = seg_with(&s, None, &scene(), &prompts)
                .unwrap_err()
                .to_string();
            assert!(e.contains(field), "{e}");
        }
        assert!(RegionSegmenter::default().validate().is_ok());
    }

    #[test]
    fn stops_at_depth_discontinuities() {
        let s = seg(
            None,
            &scene(),
            &Prompts {
                positive: vec![[15.0, 15.0]],
                ..Default::default()
            },
        )
        .unwrap();
        let m = &s.mask;
        assert_eq!(count(m), 400);
        assert!(m.get_pixel(29, 29).0[0] > 0 && m.get_pixel(30, 15).0[0] == 0);
        // Closed off by depth jumps all round.
        assert_eq!(s.confidence, 1.0);
    }

    #[test]
    fn negative_point_claims_its_side_of_a_continuous_surface() {
        // One flat surface: a positive at x = 10 and a negative at x = 70 split it halfway.
        let d = DepthMap::from_metres(80, 10, vec![0.6; 800]);
        let p = Prompts {
            positive: vec![[10.0, 5.0]],
            negative: vec![[69.0, 5.0]],
            bbox: None,
        };
        let s = seg(None, &d, &p).unwrap();
        let m = &s.mask;
        assert!(m.get_pixel(30, 5).0[0] > 0 && m.get_pixel(50, 5).0[0] == 0);
        // The only outline inside the image is the meeting line with the negative region.
        assert_eq!(s.confidence, 0.0);
    }

    #[test]
    fn colour_edges_separate_touching_objects_at_one_depth() {
        let d = DepthMap::from_metres(40, 10, vec![0.6; 400]);
        let rgb = RgbImage::from_fn(40, 10, |x, _| {
            if x < 20 {
                image::Rgb([200, 30, 30])
            } else {
                image::Rgb([30, 30, 200])
            }
        });
        let p = Prompts {
            positive: vec![[5.0, 5.0]],
            ..Default::default()
        };
        let s = seg(Some(&rgb), &d, &p).unwrap();
        assert_eq!(count(&s.mask), 200);
        assert_eq!(s.confidence, 1.0);
    }

    #[test]
    fn prompt_errors_name_the_point() {
        let e = seg(None, &scene(), &Prompts::default()).unwrap_err();
        assert!(matches!(e, SegmentError::NoPrompt));
        let e = seg(
            None,
            &scene(),
            &Prompts {
                positive: vec![[500.0, 1.0]],
                ..Default::default()
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("(500, 1)"), "{e}");
        let empty = DepthMap::empty(20, 20);
        let e = seg(
            None,
            &empty,
            &Prompts {
                positive: vec![[5.0, 5.0]],
                ..Default::default()
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("no valid depth"), "{e}");
    }

    #[test]
    fn half_closed_outline_has_half_confidence() {
        // A 20×20 box top at 0.55 m on a floor at 0.70 m, and a box prompt that cuts it in half
        // down the middle: the cut edge (20 pixel edges) is open, the other sides' 10 + 20 + 10
        // edges are depth jumps, so 40 / 60 of the outline is closed.
        let d = scene();
        let p = Prompts {
            positive: vec![],
            negative: vec![],
            bbox: Some([10.0, 10.0, 19.0, 29.0]),
        };
        let s = seg(None, &d, &p).unwrap();
        assert_eq!(count(&s.mask), 200);
        assert!(
            (s.confidence - 40.0 / 60.0).abs() < 1e-12,
            "{}",
            s.confidence
        );
    }
}
