//! What the evaluation compares with: the true instance mask, the narrowest true width, the
//! true profile, length and volume, and the prompt point of the `rgbd` segmenter.

use std::path::Path;

use image::{GrayImage, Luma};
use nalgebra::Vector3;

use crate::io::Mask;
use crate::io::truth::ObjectTruth;
use crate::measure::Profile;
use crate::mesh::TriangleMesh;

/// Drawn dimensions that are not extents of the body a gripper closes on.
const NOT_EXTENTS: [&str; 3] = ["handle_reach_m", "bend_radius_m", "arc_length_m"];

/// The narrowest true width: the smallest of the object's drawn dimensions (diameters, neck,
/// width/height/depth, length; a mug's handle reach and a banana's bend and arc are not
/// extents), metres.
pub fn narrowest_width_m(o: &ObjectTruth) -> Option<f64> {
    o.params
        .iter()
        .filter(|(k, v)| k.ends_with("_m") && !NOT_EXTENTS.contains(&k.as_str()) && **v > 0.0)
        .map(|(_, v)| *v)
        .reduce(f64::min)
}

/// Intersection over union of two 0/255 masks of one size (0 when both are empty).
pub fn iou(a: &Mask, b: &Mask) -> f64 {
    let (mut i, mut u) = (0usize, 0usize);
    for (p, q) in a.pixels().zip(b.pixels()) {
        let (p, q) = (p.0[0] > 0, q.0[0] > 0);
        i += usize::from(p && q);
        u += usize::from(p || q);
    }
    if u == 0 { 0.0 } else { i as f64 / u as f64 }
}

/// The pixel of `mask` deepest inside it (largest Euclidean distance to a pixel outside it; the
/// first in raster order on a tie), as a prompt `[x + ½, y + ½]`, or `None` for an empty mask.
pub fn deepest_point(mask: &Mask) -> Option<[f64; 2]> {
    let outside = GrayImage::from_fn(mask.width(), mask.height(), |x, y| {
        Luma([if mask.get_pixel(x, y).0[0] > 0 {
            0
        } else {
            255
        }])
    });
    let dt = imageproc::distance_transform::euclidean_squared_distance_transform(&outside);
    let mut best: Option<(f64, u32, u32)> = None;
    for (x, y, p) in mask.enumerate_pixels() {
        if p.0[0] == 0 {
            continue;
        }
        let d = dt.get_pixel(x, y).0[0];
        if best.is_none_or(|(b, _, _)| d > b) {
            best = Some((d, x, y));
        }
    }
    best.map(|(_, x, y)| [f64::from(x) + 0.5, f64::from(y) + 0.5])
}

/// The errors of a measured profile against the truth.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Errors {
    /// Median relative diameter error over the valid segments.
    pub diameter: Option<f64>,
    /// Relative length error.
    pub length: Option<f64>,
    /// Relative volume error.
    pub volume: Option<f64>,
    /// `[s, measured, true]` per valid segment on the true axis.
    pub profile: Vec<[f64; 3]>,
}

/// Compares `p` with the truth `o` (`sensor_dir`: where its mesh path is relative to). Each
/// valid segment's midpoint is projected on the true axis, `s = (m − origin) · axis`, and its
/// diameter compared with the true profile at `s` (segments off the axis's ends are skipped).
pub fn errors(p: &Profile, o: &ObjectTruth, sensor_dir: &Path) -> Errors {
    let mut e = Errors::default();
    if let (Some(prof), Some(axis)) = (&o.diameter_profile, o.axis_cam) {
        let origin = Vector3::from(o.pose_cam.t_m);
        let axis = Vector3::from(axis);
        let mut rel = Vec::new();
        for s in p.valid_segments() {
            let (Some(m), Some(d)) = (s.midpoint_m, s.diameter_m) else {
                continue;
            };
            let at = (Vector3::from(m) - origin).dot(&axis);
            let t = prof.at(at);
            if t > 0.0 {
                rel.push((d - t).abs() / t);
                e.profile.push([at, d, t]);
            }
        }
        e.diameter = super::report::median(rel);
    }
    if let Some(l) = o.length_m.filter(|l| *l > 0.0) {
        e.length = Some((p.length_m - l).abs() / l);
    }
    if let Ok(mesh) = TriangleMesh::from_obj_file(&sensor_dir.join(&o.mesh)) {
        let v = mesh.volume().abs();
        if v > 0.0 {
            e.volume = Some((p.volume_m3 - v).abs() / v);
        }
    }
    e
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_deepest_point_of_a_rectangle_is_its_centre() {
        let m = GrayImage::from_fn(40, 30, |x, y| {
            Luma([if (10..=20).contains(&x) && (5..=25).contains(&y) {
                255
            } else {
                0
            }])
        });
        // 11 columns wide: the middle column is x = 15; any row far enough from the ends is as
        // deep, the first such in raster order wins.
        let [x, y] = deepest_point(&m).unwrap();
        assert_eq!(x, 15.5);
        assert!((10.5..=20.5).contains(&y), "{y}");
        assert_eq!(deepest_point(&GrayImage::new(4, 4)), None);
    }

    #[test]
    fn iou_counts_overlap_over_union() {
        let a = GrayImage::from_fn(10, 1, |x, _| Luma([if x < 6 { 255 } else { 0 }]));
        let b = GrayImage::from_fn(10, 1, |x, _| Luma([if x >= 3 { 255 } else { 0 }]));
        assert!((iou(&a, &b) - 3.0 / 10.0).abs() < 1e-12);
        assert_eq!(iou(&a, &a), 1.0);
    }
}
