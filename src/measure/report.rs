//! The JSON of `girth measure`, as one serialisable value.

use serde::Serialize;

use super::{End, Profile, ShapeModel, SkeletonMode, Timings};

/// One segment as `girth measure --json` writes it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SegmentReport {
    /// Position in the profile, bottom to top.
    pub index: usize,
    /// One end, px (sub-pixel).
    pub p1: [f64; 2],
    /// The other end, px.
    pub p2: [f64; 2],
    /// Median depth either side, metres, when both sides have depth.
    pub depth_m: Option<[f64; 2]>,
    /// Whether the segment has a diameter.
    pub valid: bool,
    /// Diameter, metres.
    pub diameter_m: Option<f64>,
    /// Centre of the fitted cross-section (on the axis), camera frame, metres.
    pub midpoint_m: Option<[f64; 3]>,
    /// Left out: it saw a flat end face pointing at the camera (see the ends' `end_face_segments`).
    pub end_face: bool,
}

/// The document of `girth measure --json`: `{"mode", "shape", "segments", "diameters_m", "length_m",
/// "length_is_lower_bound", "volume_m3", "volume_is_lower_bound", "centroid_m", "ends",
/// "timings_ms"}`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProfileReport {
    /// The skeleton construction used.
    pub mode: SkeletonMode,
    /// The shape model: `rod`, `revolution`, `sphere` or `box`.
    pub shape: ShapeModel,
    /// Every segment, bottom to top.
    pub segments: Vec<SegmentReport>,
    /// Valid diameters, bottom to top, metres.
    pub diameters_m: Vec<f64>,
    /// Length, metres.
    pub length_m: f64,
    /// An end is hidden: the length is a lower bound.
    pub length_is_lower_bound: bool,
    /// Volume, m³.
    pub volume_m3: f64,
    /// An end is hidden: the volume is a lower bound.
    pub volume_is_lower_bound: bool,
    /// Centre of the volume, camera frame, metres.
    pub centroid_m: [f64; 3],
    /// Both ends: `{"side": "start"|"end", "state": "visible"|"occluded"|"border", "point_m",
    /// "tip_px"}`.
    pub ends: Vec<End>,
    /// With `"shape": "box"`: `{"axes_cam", "extents_m", "centre_m", "faces", "planar_fraction",
    /// "rectangularity"}`.
    #[serde(rename = "box", skip_serializing_if = "Option::is_none")]
    pub cuboid: Option<super::CuboidFit>,
    /// Stage timings, milliseconds.
    pub timings_ms: Timings,
}

impl ProfileReport {
    /// The report of a measurement and its timings.
    pub fn new(p: &Profile, timings_ms: Timings) -> Self {
        Self {
            mode: p.mode,
            shape: p.shape,
            segments: p
                .segments
                .iter()
                .map(|s| SegmentReport {
                    index: s.index,
                    p1: s.p1,
                    p2: s.p2,
                    depth_m: s.depth_m,
                    valid: s.valid,
                    diameter_m: s.diameter_m,
                    midpoint_m: s.midpoint_m,
                    end_face: p
                        .ends
                        .iter()
                        .any(|e| e.end_face_segments.contains(&s.index)),
                })
                .collect(),
            diameters_m: p.diameters_m.clone(),
            length_m: p.length_m,
            length_is_lower_bound: p.length_is_lower_bound(),
            volume_m3: p.volume_m3,
            volume_is_lower_bound: p.length_is_lower_bound(),
            centroid_m: p.centroid_m,
            ends: p.ends.clone(),
            cuboid: p.cuboid.clone(),
            timings_ms,
        }
    }
}
