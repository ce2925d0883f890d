//! The measuring core of *Measure Anything* (section III): from a binary mask and a depth map to a
//! 3D diameter profile, a length and a volume.
//!
//! - [`mask`] — clean-up (minimum area, largest component, opening then closing, outer contour,
//!   Ramer–Douglas–Peucker polygon, fill), keeping the polygon as the sub-pixel boundary.
//! - [`skeleton`] — the ordered skeleton, rod-like (medial axis, pruning, path, extension) or
//!   general (PCA symmetry axis; [`axis`] lets the depth choose between the two principal
//!   directions when the silhouette runs across the solid).
//! - [`profile`] — perpendicular segments with depth (Algorithm 1), the cross-section fit, and
//!   diameters, length and volume.
//!
//! The types below are the values handed on to the grasp side; they know nothing of grippers.

use std::time::Instant;

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use crate::camera::Camera;
use crate::io::{DepthMap, Mask};

pub mod axis;
pub mod cuboid;
pub mod ends;
pub mod mask;
pub mod overlay;
pub mod profile;
pub mod section;
pub mod skeleton;
pub mod sphere;

pub use cuboid::CuboidFit;
pub use ends::{End, EndState, Side};
pub use overlay::overlay;
pub use report::{ProfileReport, SegmentReport};
pub use sphere::SphereFit;

mod report;

/// Errors of the measuring core.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MeasureError {
    /// Nothing is left of the mask after clean-up.
    #[error(
        "the mask is empty: no connected component of at least {min_area_px} px survives clean-up"
    )]
    EmptyMask {
        /// The minimum component area in force.
        min_area_px: u32,
    },
    /// Mask and depth map differ in size.
    #[error(
        "the mask is {mask_w}×{mask_h} px but the depth map is {depth_w}×{depth_h} px; they must be registered and equal in size"
    )]
    SizeMismatch {
        /// Mask width.
        mask_w: u32,
        /// Mask height.
        mask_h: u32,
        /// Depth width.
        depth_w: u32,
        /// Depth height.
        depth_h: u32,
    },
    /// Every segment lacks depth: the object covers only missing depth.
    #[error(
        "no valid segment: depth is missing on the object at all {segments} segments: of its {object_px} px, {valid_px} have a depth in the valid range {range}, {out_of_range_px} have a value outside it{}, the rest are 0 or NaN",
        if *.out_of_range_px > 0 { " (a wrong depth scale, or a wrong depth range?)" } else { "" }
    )]
    NoDepth {
        /// Segments cast.
        segments: usize,
        /// Pixels of the cleaned object.
        object_px: usize,
        /// Of them, pixels with a valid depth.
        valid_px: usize,
        /// Of them, pixels with a non-zero value outside the depth range.
        out_of_range_px: usize,
        /// The depth range in force.
        range: crate::io::DepthRange,
    },
    /// No segment measured anything, and some of them end on the image edge: the frame cuts the
    /// object off along its side, so its width is not seen there.
    #[error(
        "no valid segment: {at_edge} of the {segments} cross-sections end on the image edge (the frame cuts the object off along its side, so its width is not seen), the rest have no depth"
    )]
    OffImage {
        /// Segments cast.
        segments: usize,
        /// Of them, segments with an endpoint within `BORDER_PX` of the image edge.
        at_edge: usize,
    },
    /// The camera is invalid, or implausible for the image.
    #[error(transparent)]
    Camera(#[from] crate::camera::CameraError),
    /// A measured size that no object seen by this camera within the depth range can have.
    #[error(
        "implausible measurement: {what} = {value_m} m, beyond {limit_m:.3} m, the diagonal of the camera's view frustum within the depth range {range} (a wrong camera or depth scale?)"
    )]
    Implausible {
        /// The quantity (`length_m`, `diameters_m`, `centroid_m`).
        what: &'static str,
        /// Its value, m.
        value_m: f64,
        /// The bound, m.
        limit_m: f64,
        /// The depth range in force.
        range: crate::io::DepthRange,
    },
    /// The skeleton could not be built.
    #[error("cannot build the {mode:?} skeleton: {why}")]
    Skeleton {
        /// The construction tried.
        mode: SkeletonMode,
        /// Why it failed.
        why: String,
    },
    /// An option is out of range.
    #[error("invalid option {field} = {value}: {why}")]
    BadOption {
        /// The option.
        field: &'static str,
        /// Its value.
        value: usize,
        /// What it should be.
        why: &'static str,
    },
}

/// Which skeleton construction to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModeChoice {
    /// Always the rod-like construction.
    Rod,
    /// Always the general (PCA symmetry axis) construction.
    General,
    /// Decide from the mask: see [`skeleton::auto_mode`].
    #[default]
    Auto,
}

/// Options of [`measure`].
#[derive(Debug, Clone, PartialEq)]
pub struct MeasureOptions {
    /// Skeleton construction (default [`ModeChoice::Auto`]).
    pub mode: ModeChoice,
    /// Sampling stride `p1` along the skeleton, skeleton points (default 10).
    pub stride: usize,
    /// Slope window `p2`: central difference over this many points either side (default 25).
    pub window: usize,
    /// Fit the circular cross-section (default `true`); `false` reproduces the paper.
    pub section_correction: bool,
    /// Components of the mask smaller than this are removed, px (default 64).
    pub min_area_px: u32,
    /// The container's walls and floor in the camera frame, when known (default none): an end
    /// whose solid, continued, would enter them is not hidden ([`ends::continuation`]).
    pub container: Vec<crate::container::ContainerBox>,
    /// Search the axes leaning 10–60° from the support's normal ([`axis::lean_search`]) for a
    /// solid that neither stands nor lies (default `false`: on the fit seeds it measured 5
    /// objects differently and gave no grasp more, one fewer; README "Leaning objects").
    pub lean_axis: bool,
    /// Where gravity comes from, the direction a standing solid's axis is judged along
    /// ([`axis::standing`]): the whole frame's support plane (default,
    /// [`crate::plane::frame_support`] of the depth map; the pipeline finds it once per frame
    /// and passes it as [`crate::plane::GravitySource::Given`]), or the dominant plane of the
    /// depth around the mask ([`crate::plane::GravitySource::Local`]), which in a cluttered
    /// bin may be a neighbour's face, a heap or the bin wall.
    pub gravity: crate::plane::GravitySource,
}

impl Default for MeasureOptions {
    fn default() -> Self {
        Self {
            mode: ModeChoice::Auto,
            stride: 10,
            window: 25,
            section_correction: true,
            min_area_px: 64,
            container: Vec::new(),
            lean_axis: false,
            gravity: crate::plane::GravitySource::Frame,
        }
    }
}

/// Measures the object in `mask` with `depth` seen by `camera`: mask clean-up, skeleton,
/// segments with depth, diameters, length, volume and centroid (see the submodules).
///
/// `mask` and `depth` must be the same size and registered (the same camera). Deterministic: the
/// same input gives the same profile bit for bit ([`measure_timed`] also says how long each
/// stage took).
///
/// ```
/// use girth::testing::analytic::cylinder_case;
/// use girth::measure::{MeasureOptions, measure};
/// // A 30 mm × 200 mm cylinder 0.6 m in front of a 1280×720 camera, exact depth.
/// let case = cylinder_case(30.0);
/// let r = case.render();
/// let p = measure(&r.mask, &r.depth, &case.camera, &MeasureOptions::default()).unwrap();
/// assert!((p.median_diameter_m().unwrap() - 0.030).abs() < 0.3e-3);
/// assert!((p.length_m - 0.200).abs() < 2e-3);
/// ```
pub fn measure(
    mask: &Mask,
    depth: &DepthMap,
    camera: &Camera,
    opts: &MeasureOptions,
) -> Result<Profile, MeasureError> {
    measure_timed(mask, depth, camera, opts).map(|(p, _)| p)
}

/// [`measure`], with the wall-clock time of each stage.
pub fn measure_timed(
    mask: &Mask,
    depth: &DepthMap,
    camera: &Camera,
    opts: &MeasureOptions,
) -> Result<(Profile, Timings), MeasureError> {
    let t0 = Instant::now();
    if mask.dimensions() != depth.dimensions() {
        return Err(MeasureError::SizeMismatch {
            mask_w: mask.width(),
            mask_h: mask.height(),
            depth_w: depth.width(),
            depth_h: depth.height(),
        });
    }
    if opts.stride == 0 {
        return Err(MeasureError::BadOption {
            field: "stride",
            value: 0,
            why: "must be at least 1",
        });
    }
    if opts.window == 0 {
        return Err(MeasureError::BadOption {
            field: "window",
            value: 0,
            why: "must be at least 1",
        });
    }
    let clean = mask::clean(mask, opts.min_area_px)?;
    let t1 = Instant::now();
    // Auto judges the rod skeleton's bend, so it is built first and reused when rod is chosen.
    let auto_rod = (opts.mode == ModeChoice::Auto).then(|| skeleton::rod(&clean, opts.window));
    let mode = match (opts.mode, &auto_rod) {
        (ModeChoice::Rod, _) => SkeletonMode::Rod,
        (ModeChoice::General, _) => SkeletonMode::General,
        (ModeChoice::Auto, r) => skeleton::auto_choice(
            &clean,
            r.as_ref().and_then(|r| r.as_ref().ok()).map(|v| &v[..]),
        ),
    };
    // The standing axis, when the depth says the solid stands on the support (see below).
    let mut standing = None;
    let skel = match (mode, auto_rod) {
        // The medial axis's forks into the corners of the ends are cut back (auto judged the
        // bend on the skeleton as the thinning gives it).
        (SkeletonMode::Rod, Some(r)) => straight_unless_bent(&clean, r?, opts.window),
        (SkeletonMode::Rod, None) => {
            straight_unless_bent(&clean, skeleton::rod(&clean, opts.window)?, opts.window)
        }
        (SkeletonMode::General, _) => {
            // A squat silhouette's long side may run across the solid: the depth decides.
            let g = skeleton::general_axes(&clean)?;
            // A solid standing on the support, seen obliquely, may show an ellipse-topped
            // silhouette whose depth runs straight across it (the cap): the support's normal is
            // judged as its axis too ([`axis::standing`]), and a solid leaning on something
            // beside it the best axis tilted from that normal.
            let axis = if camera.validated(None).is_ok() {
                let gravity = opts.gravity.resolve(depth, camera);
                let a = axis::choose(&clean, depth, camera, g.centre, g.axis, g.other);
                match axis::standing(
                    &clean,
                    depth,
                    camera,
                    g.centre,
                    a,
                    opts.lean_axis,
                    gravity.as_ref(),
                ) {
                    Some(s) if s.taken => {
                        let u = s.image_dir;
                        standing = Some(s);
                        u
                    }
                    _ => a,
                }
            } else {
                g.axis
            };
            skeleton::general_along(&clean, g.centre, axis)?
        }
    };
    let t2 = Instant::now();
    // Segments start half the largest medial diameter inside the ends (see profile::summarise).
    let end_zone_px = 0.5 * skeleton::max_inscribed_diameter_px(&clean);
    // The camera enters here. It is checked where it is built, but its fields are public: fy = 0
    // gave NaN sizes.
    camera.validated(None)?;
    camera.check_plausible(depth.width(), depth.height())?;
    let cast = profile::segments(&clean, &skel, depth, camera, opts, end_zone_px);
    let mut segments = cast.clone();
    let at_edge = profile::leave_out_edge_segments(&mut segments, depth);
    // Every section ends on the image edge: no width is seen. A ball is still measured by its
    // cap and the outline the edge leaves (the sphere fit leaves the edge out), a box by its
    // faces (the cuboid fit reads the depth, not the sections), from the sections as cast;
    // anything else is an error.
    if at_edge > 0 && at_edge == segments.len() {
        let fitted = opts.mode == ModeChoice::Auto
            && (sphere::detect(&clean, depth, camera).is_some()
                || cuboid::detect(&clean, depth, camera).is_some());
        if !fitted {
            return Err(MeasureError::OffImage {
                segments: segments.len(),
                at_edge,
            });
        }
        segments = cast;
    }
    let end_faces = if opts.section_correction {
        let faces = profile::end_faces(&mut segments);
        // A standing solid's axis is known in 3D (the support's normal through the line its
        // normals meet): its sections are put on it rather than inferred from their centres.
        let placed = standing
            .as_ref()
            .is_some_and(|s| axis::place_on_axis(&mut segments, camera, s));
        if !placed {
            let cast = segments.clone();
            let straight = profile::refit_along_axis(&mut segments, camera);
            // An axis the centres give wrongly (a mask cut slantwise): the depth's (not on a
            // bent rod, a banana, which has no one axis).
            if let Some(u_c) = straight
                .or_else(|| profile::centres_axis(&segments))
                .filter(|_| skeleton::turning_angle(&skel) < skeleton::BENT_TURN_RAD)
                && let Some(u) = profile::depth_axis(&clean, depth, camera, Some(&u_c))
            {
                profile::refit_to_depth_axis(&mut segments, &cast, camera, &u_c, &u);
            }
        }
        faces
    } else {
        [Vec::new(), Vec::new()]
    };
    let tips = profile::tip_rays(&clean, &skel, opts.window, camera);
    let Some(summary) = profile::summarise_given(
        &segments,
        tips,
        Some((&clean, camera)),
        Some(depth),
        Some(mask),
    ) else {
        if at_edge > 0 {
            return Err(MeasureError::OffImage {
                segments: segments.len(),
                at_edge,
            });
        }
        let (mut object_px, mut valid_px, mut out_of_range_px) = (0, 0, 0);
        let (x0, y0) = (i64::from(clean.x0), i64::from(clean.y0));
        for (x, y, p) in clean.crop.enumerate_pixels() {
            if p.0[0] == 0 {
                continue;
            }
            let (x, y) = (x0 + i64::from(x), y0 + i64::from(y));
            object_px += 1;
            if depth.get(x, y).is_some() {
                valid_px += 1;
            } else if x < i64::from(depth.width()) && y < i64::from(depth.height()) {
                let raw = depth.as_slice()[y as usize * depth.width() as usize + x as usize];
                out_of_range_px += usize::from(raw != 0.0 && !raw.is_nan());
            }
        }
        return Err(MeasureError::NoDepth {
            segments: segments.len(),
            object_px,
            valid_px,
            out_of_range_px,
            range: depth.range(),
        });
    };
    check_plausible(&summary, depth, camera)?;
    let width_px = median_width_px(&segments);
    let ds = &summary.diameters_m;
    let solid = ends::Solid {
        end_points_m: summary.end_points_m,
        radius_m: [
            0.5 * ds.first().copied().unwrap_or(0.0),
            0.5 * ds.last().copied().unwrap_or(0.0),
        ],
        length_m: summary.length_m,
        container: &opts.container,
    };
    let ends = ends::classify(
        &clean,
        mask,
        &skel,
        opts.window,
        depth,
        camera,
        width_px,
        &solid,
        end_faces,
    );
    // A ball or box fit replaces the revolution model's numbers only when they pass the same
    // plausibility bound (a fit on corrupted depth can put a centre tens of metres away).
    let ball = (opts.mode == ModeChoice::Auto)
        .then(|| sphere::detect(&clean, depth, camera))
        .flatten()
        .filter(|b| {
            let d = b.diameter_m;
            let v = std::f64::consts::PI * d * d * d / 6.0;
            plausible(d, &[d], v, b.centre.coords.into(), depth, camera).is_ok()
        });
    let ends = if ball.is_some() { Vec::new() } else { ends };
    let cuboid = (opts.mode == ModeChoice::Auto && ball.is_none())
        .then(|| cuboid::detect(&clean, depth, camera))
        .flatten()
        .filter(|c| {
            let (v, centre) = match c.volume_m3() {
                Some(v) => (v, c.centre_m),
                None => (summary.volume_m3, summary.centroid_m),
            };
            plausible(
                c.seen_extents_m()[0],
                &summary.diameters_m,
                v,
                centre,
                depth,
                camera,
            )
            .is_ok()
        });
    let (shape, segments, diameters_m, length_m, volume_m3, centroid_m) = match (ball, &cuboid) {
        (Some(b), _) => {
            let seg = sphere_segment(&clean, &skel, &b, camera, opts.window);
            let d = b.diameter_m;
            (
                ShapeModel::Sphere,
                seg.into_iter().collect(),
                vec![d],
                d,
                std::f64::consts::PI * d * d * d / 6.0,
                b.centre.coords.into(),
            )
        }
        (None, Some(c)) => {
            let seen = c.seen_extents_m();
            (
                ShapeModel::Box,
                segments,
                summary.diameters_m,
                seen[0],
                c.solid_volume_m3().unwrap_or(summary.volume_m3),
                c.solid_centre()
                    .map_or(summary.centroid_m, |p| p.coords.into()),
            )
        }
        (None, None) => (
            match mode {
                SkeletonMode::Rod => ShapeModel::Rod,
                SkeletonMode::General => ShapeModel::Revolution,
            },
            segments,
            summary.diameters_m,
            summary.length_m,
            summary.volume_m3,
            summary.centroid_m,
        ),
    };
    let t3 = Instant::now();
    let ms = |a: Instant, b: Instant| (b - a).as_secs_f64() * 1e3;
    let profile = Profile {
        mode,
        shape,
        segments,
        diameters_m,
        length_m,
        volume_m3,
        centroid_m,
        skeleton_px: skel,
        outline_px: clean.polygon,
        ends,
        cuboid,
    };
    let timings = Timings {
        mask: ms(t0, t1),
        skeleton: ms(t1, t2),
        segments: ms(t2, t3),
        total: ms(t0, t3),
    };
    Ok((profile, timings))
}

/// [`skeleton::straight_ends`], unless the skeleton is still bent with its ends' forks cut
/// ([`skeleton::turning_angle`] at least [`skeleton::BENT_TURN_RAD`]): a curved rod's ends
/// follow its curve (a banana), and only a straight body's ends run straight on.
fn straight_unless_bent(
    clean: &mask::CleanMask,
    raw: Vec<[f64; 2]>,
    window: usize,
) -> Vec<[f64; 2]> {
    let s = skeleton::straight_ends(clean, raw.clone(), window);
    if skeleton::turning_angle(&s) >= skeleton::BENT_TURN_RAD {
        raw
    } else {
        s
    }
}

/// The one segment of a sphere: the chord through the centre's pixel, perpendicular to the
/// skeleton's direction at its middle (horizontal without one), with the sphere's diameter,
/// centre and the two tangent points.
fn sphere_segment(
    clean: &mask::CleanMask,
    skel: &[[f64; 2]],
    b: &sphere::SphereFit,
    camera: &Camera,
    window: usize,
) -> Option<Segment> {
    let c = camera.project(&Point3::from(b.axis))?;
    let c = [c.x, c.y];
    let u = (skel.len() >= 2)
        .then(|| profile::direction(skel, skel.len() / 2, window))
        .flatten()
        .unwrap_or([0.0, 1.0]);
    let n = [-u[1], u[0]];
    let t1 = clean.ray_exit(c, [-n[0], -n[1]], 0.0)?;
    let t2 = clean.ray_exit(c, n, 0.0)?;
    let p1 = [c[0] - n[0] * t1, c[1] - n[1] * t1];
    let p2 = [c[0] + n[0] * t2, c[1] + n[1] * t2];
    let dist = b.centre.coords.norm();
    let along = (dist * dist - 0.25 * b.diameter_m * b.diameter_m)
        .max(0.0)
        .sqrt();
    let tangent = |p: [f64; 2]| -> Option<[f64; 3]> {
        camera
            .ray(nalgebra::Point2::new(p[0], p[1]))
            .map(|r| (r.into_inner() * along).into())
    };
    let z = |p: [f64; 2]| {
        let q = camera.ray(nalgebra::Point2::new(p[0], p[1]))?;
        Some(q.z * along)
    };
    Some(Segment {
        index: 0,
        skeleton_px: c,
        p1,
        p2,
        depth_m: z(p1).zip(z(p2)).map(|(a, b)| [a, b]),
        valid: true,
        diameter_m: Some(b.diameter_m),
        midpoint_m: Some(b.centre.coords.into()),
        ends_m: tangent(p1).zip(tangent(p2)).map(|(a, b)| [a, b]),
    })
}

/// Which shape model measured the object (`--mode auto` chooses; `rod` and `general` force the
/// rod and the solid-of-revolution models).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ShapeModel {
    /// A thin, long or curved solid measured along its medial axis.
    #[default]
    Rod,
    /// A solid of revolution measured along its symmetry axis.
    Revolution,
    /// A ball: one diameter, its centre ([`sphere`]).
    Sphere,
    /// A box: its axes and the extents seen ([`cuboid`]).
    Box,
}

/// The measured sizes must be finite and fit in the camera's view within the depth range: no
/// object seen by the camera between the range's near and far ends is longer than the diagonal
/// of that frustum, `√((w/fx)² + (h/fy)²) · max + (max − min)` (a bound, not an estimate).
fn check_plausible(
    s: &profile::Summary,
    depth: &DepthMap,
    camera: &Camera,
) -> Result<(), MeasureError> {
    plausible(
        s.length_m,
        &s.diameters_m,
        s.volume_m3,
        s.centroid_m,
        depth,
        camera,
    )
}

/// [`check_plausible`] on the numbers of any shape model.
fn plausible(
    length_m: f64,
    diameters_m: &[f64],
    volume_m3: f64,
    centroid_m: [f64; 3],
    depth: &DepthMap,
    camera: &Camera,
) -> Result<(), MeasureError> {
    let range = depth.range();
    let (w, h) = (f64::from(depth.width()), f64::from(depth.height()));
    let (near, far) = (f64::from(range.min_m), f64::from(range.max_m));
    let limit_m = ((w / camera.fx).powi(2) + (h / camera.fy).powi(2)).sqrt() * far + (far - near);
    let bad = |what, value_m: f64| MeasureError::Implausible {
        what,
        value_m,
        limit_m,
        range,
    };
    if !(length_m.is_finite() && length_m <= limit_m) {
        return Err(bad("length_m", length_m));
    }
    if let Some(d) = diameters_m
        .iter()
        .find(|d| !(d.is_finite() && **d <= limit_m))
    {
        return Err(bad("diameters_m", *d));
    }
    if !volume_m3.is_finite() {
        return Err(bad("volume_m3", volume_m3));
    }
    if let Some(c) = centroid_m
        .iter()
        .find(|c| !(c.is_finite() && c.abs() <= limit_m + far))
    {
        return Err(bad("centroid_m", *c));
    }
    // The centre of a seen object lies in front of the camera, and behind the farthest depth
    // seen by at most the object's own size.
    let size = diameters_m.iter().copied().fold(length_m, f64::max);
    let z = centroid_m[2];
    if !(z > 0.0 && z <= far + size) {
        return Err(bad("centroid_m", z));
    }
    Ok(())
}

/// How the skeleton is built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SkeletonMode {
    /// Medial axis, pruned and extended: thin, long or curved objects.
    Rod,
    /// The PCA symmetry axis through the centroid: bottles, cans, boxes.
    General,
}

/// One line segment perpendicular to the skeleton, with what was measured along it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    /// Position in the profile, bottom to top (0-based, over all segments, valid or not).
    pub index: usize,
    /// The skeleton point the segment was cast from, px `[x, y]`.
    pub skeleton_px: [f64; 2],
    /// First endpoint on the boundary, px `[x, y]` (sub-pixel).
    pub p1: [f64; 2],
    /// Second endpoint on the boundary, px `[x, y]` (sub-pixel).
    pub p2: [f64; 2],
    /// Median depths near each endpoint (metres), `None` when either side had none.
    pub depth_m: Option<[f64; 2]>,
    /// Whether the segment has a measured diameter and takes part in the sums.
    pub valid: bool,
    /// Diameter of the cross-section, metres.
    pub diameter_m: Option<f64>,
    /// The segment's 3D midpoint in the camera frame, metres: the cross-section's centre (on the
    /// object's axis) with the section fit, the midpoint of the two endpoints without it.
    pub midpoint_m: Option<[f64; 3]>,
    /// The two endpoints lifted to 3D in the camera frame, metres (the silhouette points, at the
    /// depth that the cross-section fit assigns them when it is on).
    pub ends_m: Option<[[f64; 3]; 2]>,
}

/// The median image length of the valid segments (`p1` to `p2`), pixels; 2 without any: the
/// object's width in the image, as the ends' tests take it.
pub fn median_width_px(segments: &[Segment]) -> f64 {
    let mut widths: Vec<f64> = segments
        .iter()
        .filter(|s| s.valid)
        .map(|s| (s.p2[0] - s.p1[0]).hypot(s.p2[1] - s.p1[1]))
        .collect();
    widths.sort_by(f64::total_cmp);
    widths.get(widths.len() / 2).copied().unwrap_or(2.0)
}

impl Segment {
    /// The 3D midpoint as a point, when valid.
    pub fn midpoint(&self) -> Option<Point3<f64>> {
        self.midpoint_m.map(|m| Point3::new(m[0], m[1], m[2]))
    }
}

/// Wall-clock time of each stage, milliseconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Timings {
    /// Mask clean-up.
    pub mask: f64,
    /// Skeleton construction.
    pub skeleton: f64,
    /// Segments, depths and 3D.
    pub segments: f64,
    /// All of it.
    pub total: f64,
}

/// The measured object: segments bottom to top and what follows from them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Profile {
    /// The skeleton construction used.
    pub mode: SkeletonMode,
    /// The shape model that gave the measurements.
    #[serde(default)]
    pub shape: ShapeModel,
    /// Every segment, valid or not, bottom to top.
    pub segments: Vec<Segment>,
    /// Diameters of the valid segments, bottom to top, metres.
    pub diameters_m: Vec<f64>,
    /// Length along the chain of valid midpoints (smoothed along the skeleton over one visible
    /// diameter, see [`profile::smooth_centres`]) and its continuation to the tips, metres.
    pub length_m: f64,
    /// Volume as a stack of frustums between consecutive valid segments, m³.
    pub volume_m3: f64,
    /// Centre of the volume (the centre of mass at uniform density), camera frame, metres.
    pub centroid_m: [f64; 3],
    /// The ordered skeleton, px `[x, y]`, bottom to top.
    pub skeleton_px: Vec<[f64; 2]>,
    /// The clean-up's boundary polygon, px `[x, y]`.
    pub outline_px: Vec<[f64; 2]>,
    /// Both ends of the skeleton and whether each is seen ([`ends`]); empty when the skeleton
    /// has no direction (a single point).
    #[serde(default)]
    pub ends: Vec<End>,
    /// The box fit when the shape is [`ShapeModel::Box`] ([`cuboid`]).
    #[serde(default, rename = "box", skip_serializing_if = "Option::is_none")]
    pub cuboid: Option<CuboidFit>,
}

impl Profile {
    /// The valid segments, bottom to top.
    pub fn valid_segments(&self) -> impl Iterator<Item = &Segment> {
        self.segments.iter().filter(|s| s.valid)
    }

    /// The valid segments' sections as `(centre, diameter)` (camera frame, metres), bottom to
    /// top: those with a centre and a finite, positive diameter.
    pub fn sections(&self) -> Vec<(Point3<f64>, f64)> {
        self.valid_segments()
            .filter_map(|s| Some((s.midpoint()?, s.diameter_m?)))
            .filter(|(c, d)| d.is_finite() && *d > 0.0 && c.coords.iter().all(|v| v.is_finite()))
            .collect()
    }

    /// Median of the valid diameters, metres (`None` without valid segments).
    pub fn median_diameter_m(&self) -> Option<f64> {
        let mut d = self.diameters_m.clone();
        if d.is_empty() {
            return None;
        }
        d.sort_by(f64::total_cmp);
        let n = d.len();
        Some(if n % 2 == 1 {
            d[n / 2]
        } else {
            0.5 * (d[n / 2 - 1] + d[n / 2])
        })
    }

    /// Whether an end is hidden (occluded or cut off by the image border), so that the object
    /// may be longer than [`Profile::length_m`] and larger than [`Profile::volume_m3`].
    pub fn length_is_lower_bound(&self) -> bool {
        self.ends.iter().any(|e| e.state != EndState::Visible)
    }

    /// The centroid as a point.
    pub fn centroid(&self) -> Point3<f64> {
        Point3::new(self.centroid_m[0], self.centroid_m[1], self.centroid_m[2])
    }
}
