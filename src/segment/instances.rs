//! Every detected object of a frame, segmented: an instance map (16-bit, 0 = background) and
//! per object its area, box and deepest point.

use image::{ImageBuffer, Luma};

use super::keypoints::Detection;
use super::{RgbdFrame, SegmentError, Segmenter};
use crate::io::Mask;

/// A 16-bit instance map: pixel value = instance id (1, 2, ...), 0 = background.
pub type InstanceMap = ImageBuffer<Luma<u16>, Vec<u16>>;

/// One segmented object.
#[derive(Debug, Clone, PartialEq)]
pub struct Instance {
    /// Its value in the instance map (1, 2, ...: best detection first).
    pub id: u16,
    /// Pixels it holds in the map, px.
    pub area_px: usize,
    /// Bounding box of its pixels `[x, y, w, h]`, px.
    pub bbox_px: [u32; 4],
    /// The pixel farthest from its outline (the Euclidean distance transform's maximum; the
    /// image border counts as outline), px `[x, y]`.
    pub deepest_px: [u32; 2],
    /// The segmenter's confidence in its mask.
    pub confidence: f64,
    /// The detection that prompted it.
    pub detection: Detection,
}

/// A frame's instances, and the detections that gave none.
#[derive(Debug, Clone, PartialEq)]
pub struct Instances {
    /// The instance map, the frame's size.
    pub map: InstanceMap,
    /// The objects, best detection first.
    pub objects: Vec<Instance>,
    /// Detections that gave no instance, with the reason (the segmenter's error, or a mask
    /// wholly claimed by better detections).
    pub skipped: Vec<(Detection, String)>,
}

impl Detection {
    /// `{"score", "class", "box_px": [x0, y0, x1, y1], "keypoints": [{"xy_px", "visibility"}]}`.
    pub fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "score": self.score,
            "class": self.class,
            "box_px": self.bbox,
            "keypoints": self.keypoints.iter().map(|k| serde_json::json!({
                "xy_px": k.xy, "visibility": k.visibility,
            })).collect::<Vec<_>>(),
        })
    }
}

impl Instances {
    /// The JSON of `girth segment --all`: `{"objects": [{"id", "area_px", "bbox_px": [x, y, w,
    /// h], "deepest_px": [x, y], "confidence", "detection"}], "skipped": [{"detection",
    /// "reason"}]}`.
    pub fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "objects": self.objects.iter().map(|o| serde_json::json!({
                "id": o.id,
                "area_px": o.area_px,
                "bbox_px": o.bbox_px,
                "deepest_px": o.deepest_px,
                "confidence": o.confidence,
                "detection": o.detection.json(),
            })).collect::<Vec<_>>(),
            "skipped": self.skipped.iter().map(|(d, r)| serde_json::json!({
                "detection": d.json(), "reason": r,
            })).collect::<Vec<_>>(),
        })
    }
}

/// The bounding box `[x, y, w, h]` of a mask's non-zero pixels.
pub fn mask_bbox(mask: &Mask) -> Option<[u32; 4]> {
    let mut b: Option<[u32; 4]> = None;
    for (x, y, p) in mask.enumerate_pixels() {
        if p.0[0] > 0 {
            let v = b.get_or_insert([x, y, x, y]);
            v[0] = v[0].min(x);
            v[1] = v[1].min(y);
            v[2] = v[2].max(x);
            v[3] = v[3].max(y);
        }
    }
    b.map(|[x0, y0, x1, y1]| [x0, y0, x1 - x0 + 1, y1 - y0 + 1])
}

/// The pixel of `mask` farthest from its outline (see [`Instance::deepest_px`]). Where several
/// tie (a bar's centre line), the one nearest their mean: the middle of the bar.
pub fn deepest_point(mask: &Mask) -> Option<[u32; 2]> {
    let (w, h) = mask.dimensions();
    // Background = 255 (the distance transform's foreground), with a one-pixel border of it so
    // that the image edge counts as outline.
    let inv = image::GrayImage::from_fn(w + 2, h + 2, |x, y| {
        let inside = x >= 1 && y >= 1 && x <= w && y <= h && mask.get_pixel(x - 1, y - 1).0[0] > 0;
        Luma([if inside { 0 } else { 255 }])
    });
    let dt = imageproc::distance_transform::euclidean_squared_distance_transform(&inv);
    let inside = |x: u32, y: u32| mask.get_pixel(x, y).0[0] > 0;
    let d = |x: u32, y: u32| dt.get_pixel(x + 1, y + 1).0[0];
    let mut max = None::<f64>;
    for (x, y, _) in mask.enumerate_pixels().filter(|(_, _, p)| p.0[0] > 0) {
        max = Some(max.map_or(d(x, y), |m| m.max(d(x, y))));
    }
    let max = max?;
    let tops: Vec<[u32; 2]> = (0..h)
        .flat_map(|y| (0..w).map(move |x| [x, y]))
        .filter(|&[x, y]| inside(x, y) && d(x, y) >= max)
        .collect();
    let n = tops.len() as f64;
    let mx = tops.iter().map(|p| f64::from(p[0])).sum::<f64>() / n;
    let my = tops.iter().map(|p| f64::from(p[1])).sum::<f64>() / n;
    tops.into_iter().min_by(|a, b| {
        let da = (f64::from(a[0]) - mx).powi(2) + (f64::from(a[1]) - my).powi(2);
        let db = (f64::from(b[0]) - mx).powi(2) + (f64::from(b[1]) - my).powi(2);
        da.total_cmp(&db)
    })
}

/// Segments every detection with `segmenter` and lays them into one instance map, best
/// detection first: a pixel goes to the best detection whose mask holds it.
///
/// `min_visibility` selects the keypoints used as prompts (see [`Detection::prompts`]). A
/// detection the segmenter fails on, or whose mask better detections claimed wholly, is listed
/// in [`Instances::skipped`] with the reason; a frame-level error (no colour image, a model
/// failure) is returned.
pub fn segment_detections(
    segmenter: &dyn Segmenter,
    frame: &RgbdFrame<'_>,
    detections: &[Detection],
    min_visibility: f64,
) -> Result<Instances, SegmentError> {
    let (w, h) = frame.dimensions();
    let mut map = InstanceMap::new(w, h);
    let mut objects = Vec::new();
    let mut skipped = Vec::new();
    let mut order: Vec<&Detection> = detections.iter().collect();
    order.sort_by(|a, b| b.score.total_cmp(&a.score));
    for d in order {
        let prompts = d.prompts(min_visibility, w, h);
        let seg = match segmenter.segment(frame, &prompts) {
            Ok(s) => s,
            Err(
                e @ (SegmentError::NoPrompt
                | SegmentError::PromptOutside { .. }
                | SegmentError::BadBox { .. }
                | SegmentError::NoDepthAtPrompt { .. }),
            ) => {
                skipped.push((d.clone(), e.to_string()));
                continue;
            }
            Err(e) => return Err(e),
        };
        let id = u16::try_from(objects.len() + 1).unwrap_or(u16::MAX);
        let mut own = Mask::new(w, h);
        for (x, y, p) in seg.mask.enumerate_pixels() {
            if p.0[0] > 0 && map.get_pixel(x, y).0[0] == 0 {
                own.put_pixel(x, y, Luma([255]));
            }
        }
        let (Some(bbox_px), Some(deepest_px)) = (mask_bbox(&own), deepest_point(&own)) else {
            let why = if seg.mask.pixels().any(|p| p.0[0] > 0) {
                "its mask lies wholly in better detections' masks"
            } else {
                "the segmenter returned an empty mask"
            };
            skipped.push((d.clone(), why.to_string()));
            continue;
        };
        let mut area_px = 0;
        for (x, y, p) in own.enumerate_pixels() {
            if p.0[0] > 0 {
                map.put_pixel(x, y, Luma([id]));
                area_px += 1;
            }
        }
        objects.push(Instance {
            id,
            area_px,
            bbox_px,
            deepest_px,
            confidence: seg.confidence,
            detection: d.clone(),
        });
        if id == u16::MAX {
            break;
        }
    }
    Ok(Instances {
        map,
        objects,
        skipped,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deepest_point_of_a_bar_and_a_border_square() {
        // A 21×5 bar: the middle of its centre row.
        let m = Mask::from_fn(40, 20, |x, y| {
            Luma([if (10..31).contains(&x) && (5..10).contains(&y) {
                255
            } else {
                0
            }])
        });
        assert_eq!(deepest_point(&m), Some([20, 7]));
        assert_eq!(mask_bbox(&m), Some([10, 5, 21, 5]));
        // A square cut by the left image border: the border counts as outline.
        let m = Mask::from_fn(40, 20, |x, y| {
            Luma([if x < 9 && (5..14).contains(&y) {
                255
            } else {
                0
            }])
        });
        assert_eq!(deepest_point(&m), Some([4, 9]));
        assert_eq!(deepest_point(&Mask::new(3, 3)), None);
    }
}
