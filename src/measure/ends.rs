//! Does the object end where its mask ends? Each end of the skeleton is judged from the depth just
//! beyond the mask's boundary at its tip.
//!
//! At a tip `T` (where the skeleton, continued along its local slope, leaves the boundary
//! polygon; outward direction `d`, across it `n`), girth looks at the depth jump across the
//! boundary on the lines parallel to `d` at lateral offsets `|b| ≤ 0.4 w` (1 px apart; `w` the
//! object's median visible width, px; each line starts `min(w, L/2)` inside the tip, `L` the
//! skeleton's length, so that a short can's start inside it): on each, where it leaves the
//! mask, the object's nearest depth over its first 4 valid pixels from 2 px inside, looking up
//! to 40 px in (`z_in`),
//! against the median depth over the first 4 valid pixels 2–5 px outside (`z_out`; the first
//! pixel either side is skipped, where stereo sensors lose depth at silhouettes). Inside, the
//! line looks past missing depth because an active-stereo sensor loses the farther surface next
//! to a nearer one (a stereo shadow, [`INSIDE_PX`]): where an occluder lies over the object, the
//! object's own pixels beside it have no depth, and a thin object (a pen) has none near any
//! edge; taking only the first 4 px missed such ends. A jump towards
//! the camera, `z_out < z_in − τ` with `τ = max(5 mm, 1 % of z_in)` (several times the sensor
//! noise at bin distances, less than any occluder's thickness), means something in front of the
//! object; a jump away means the support or an object behind. Only the jump right at the
//! boundary counts: a box wall or a taller neighbour that the end touches rises towards the
//! camera farther out, not at the contact. Where it rises right at the contact (the end
//! touches a wall whose face the camera sees), the jump is a side rising, not an occluder over
//! the end: a line whose outside surface runs towards the camera within 15° of the view from
//! the boundary out to one object radius and on to two, and that, continued back to the
//! boundary, meets the object's depth ([`Crossing::side_rising`]), does not count as nearer (a
//! box leaning over the end shows a face along the view that starts well above it). An occluder over the end lies across the view above where the object
//! would continue (flat, or round and flattening within a radius of its edge). Then:
//!
//! - **`border`**: the tip, or the boundary polygon within one width `w` of it, is within 2 px
//!   of the image edge (the mask runs into the edge: its boundary polygon lies half a pixel
//!   outside the last pixel centres), or half the lines run off the image: the frame cuts the
//!   object off;
//! - **`occluded`**: at least 40 % of the lines with depth on both sides (and at least 3) jump
//!   towards the camera: something in front of the object hides its end; or fewer than 3
//!   lines have depth on both sides and the tip does not run towards the side where the
//!   sensor's stereo shadows fall ([`SHADOW_SIDE_X`]: the band without depth beyond it is then
//!   a nearer surface's shadow, not the object's own), the continuation test deciding; or,
//!   whatever the
//!   depth, the object's own mask goes on past the end ([`mask_ahead_px`]: at least
//!   [`AHEAD_MIN_PX`] pixels of the mask as given, outside the cleaned largest part, ahead of the
//!   tip along the skeleton's slope or the measured axis's image, within half a width of the
//!   line): the object is seen again beyond whatever covers it between;
//! - **`visible`** otherwise: the end is seen.
//!
//! A hidden end (`occluded` or `border`) makes the length and the volume lower bounds
//! ([`super::Profile::length_is_lower_bound`]).

use serde::{Deserialize, Serialize};

use nalgebra::{Point2, Point3, Vector3};

use super::mask::CleanMask;
use crate::camera::Camera;
use crate::container::ContainerBox;
use crate::io::DepthMap;

/// Which end of the skeleton (the profile runs bottom to top, from `start` to `end`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// The first skeleton point's end (the profile's first segment).
    Start,
    /// The last skeleton point's end.
    End,
}

/// What the depth beyond an end's tip says.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EndState {
    /// The object ends here: behind the tip lies the support or something farther away.
    Visible,
    /// Something nearer the camera covers the end: the object may continue under it.
    Occluded,
    /// The image border cuts the object off.
    Border,
}

/// One end of the measured object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct End {
    /// Which end.
    pub side: Side,
    /// Whether it is seen.
    pub state: EndState,
    /// Where the measured axis ends there (the end of the length), camera frame, metres.
    pub point_m: [f64; 3],
    /// The silhouette tip in the image, px.
    pub tip_px: [f64; 2],
    /// Segments next to this end that saw a flat end face pointing at the camera and were left
    /// out of the profile ([`super::profile::end_faces`]), by index.
    #[serde(default)]
    pub end_face_segments: Vec<usize>,
}

/// Pixels from the image edge within which a tip counts as cut off by the border.
pub const BORDER_PX: f64 = 2.0;

fn percentile(v: &mut [f64], q: f64) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let i = ((v.len() - 1) as f64 * q).round() as usize;
    Some(v[i])
}

/// The tip of the skeleton at one end and its outward unit direction: the end point continued
/// along the slope over `window` points to the boundary polygon.
pub fn tip(
    clean: &CleanMask,
    skel: &[[f64; 2]],
    side: Side,
    window: usize,
) -> Option<([f64; 2], [f64; 2])> {
    let n = skel.len();
    if n < 2 {
        return None;
    }
    let k = window.max(1).min(n - 1);
    let (end, inner) = match side {
        Side::Start => (skel[0], skel[k]),
        Side::End => (skel[n - 1], skel[n - 1 - k]),
    };
    let (dx, dy) = (end[0] - inner[0], end[1] - inner[1]);
    let l = dx.hypot(dy);
    if l.is_nan() || l <= 1e-9 {
        return None;
    }
    let d = [dx / l, dy / l];
    let t = clean.ray_exit(end, d, 0.0).unwrap_or(0.0);
    Some(([end[0] + d[0] * t, end[1] + d[1] * t], d))
}

/// One line of the test across the boundary at a tip: the object's depth just inside and what
/// lies just outside, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing {
    /// Lateral offset of the line from the tip, px.
    pub offset_px: f64,
    /// The object's nearest depth over its first [`SAMPLES`] valid pixels inside.
    pub z_in: Option<f64>,
    /// The median depth over the first [`SAMPLES`] valid pixels outside.
    pub z_out: Option<f64>,
    /// Pixels from the boundary to the first valid depth inside and outside.
    pub gap_px: [Option<u32>; 2],
    /// Where the outside samples lie: the pixel between the first and the last of them.
    pub out_px: [f64; 2],
    /// How far out that pixel lies from the boundary, px.
    pub out_at_px: f64,
    /// Farther out, one and two object radii beyond the boundary ([`FAR_PX`] at least): the
    /// median depth over the first [`SAMPLES`] valid pixels outside the mask, and where they lie.
    pub far: [Option<(f64, [f64; 2])>; 2],
}

impl Crossing {
    /// Whether what lies outside is nearer the camera than the object by more than the jump
    /// threshold `max(5 mm, 1 % of the depth)`.
    pub fn nearer(&self) -> Option<bool> {
        let (z_in, z_out) = (self.z_in?, self.z_out?);
        Some(z_out < z_in - (0.01 * z_in).max(0.005))
    }

    /// Whether the nearer surface outside starts only past a band without depth wider than the
    /// sensor's dropouts at a silhouette (its first valid depth more than [`SHADOW_GAP_PX`] px
    /// out): an active-stereo sensor loses the farther surface beside a nearer one, never the
    /// nearer one, so that band is something farther than the nearer surface lying between it
    /// and the object (the floor in its shadow), and the nearer surface does not cover the end
    /// at the boundary. An occluder lying over the end meets the mask with its own depth, and
    /// its shadow falls on the object, inside the mask.
    pub fn beyond_shadow(&self) -> bool {
        self.gap_px[1].is_some_and(|g| g > SHADOW_GAP_PX)
    }

    /// Whether the surface outside is a side rising from the end (a wall, or a taller
    /// neighbour's flank): from the outside samples to the far ones, and on to the farthest, it
    /// runs towards the camera within [`SIDE_DEG`] of the view, so it does not continue over the
    /// object's axis (`axis_out`, the measured axis's outward unit direction at this end), and
    /// continued back along that slope to the boundary it meets the object's depth (`z_in`,
    /// within the jump threshold): it rises from the end, not from somewhere above it.
    /// `false` without the far samples.
    pub fn side_rising(&self, camera: &Camera, axis_out: &Vector3<f64>) -> bool {
        let lift = |s: Option<(f64, [f64; 2])>| -> Option<Vector3<f64>> {
            let (z, p) = s?;
            let r = camera.ray(Point2::new(p[0], p[1]))?.into_inner();
            Some(r * (z / r.z))
        };
        let (Some(q0), Some(q1), Some(q2)) = (
            lift(self.z_out.map(|z| (z, self.out_px))),
            lift(self.far[0]),
            lift(self.far[1]),
        ) else {
            return false;
        };
        // Towards the camera (from the samples to the camera centre) and outward along the axis.
        let steep = |a: Vector3<f64>, b: Vector3<f64>| {
            let v = b - a;
            let toward = v.dot(&(-a.normalize()));
            toward > 0.0 && v.dot(axis_out).atan2(toward).abs() <= SIDE_DEG.to_radians()
        };
        if !(steep(q0, q1) && steep(q1, q2)) {
            return false;
        }
        // It rises from the end: continued back along its slope from the outside samples to the
        // boundary, it meets the object's depth there (within the jump threshold). A flank that
        // starts well above the object (a box leaning over the end, its face seen along the
        // view) does not meet it: the end runs on under it.
        let (Some(z_in), Some(z_out), Some((zf, pf))) = (self.z_in, self.z_out, self.far[0]) else {
            return false;
        };
        let k0 = self.out_at_px;
        let kf = k0 + (pf[0] - self.out_px[0]).hypot(pf[1] - self.out_px[1]);
        if kf <= k0 + 0.5 {
            return false;
        }
        let z_at_boundary = z_out - (zf - z_out) / (kf - k0) * k0;
        z_at_boundary >= z_in - (0.01 * z_in).max(0.005)
    }
}

/// A surface outside the tip that runs within this angle of the view, towards the camera, over
/// two object radii, is a side rising from the end ([`Crossing::side_rising`]): "nearly along
/// the view". A bin wall or a standing neighbour's flank seen from a camera above it runs 5–15°
/// from the rays near the image centre; a round occluder lying over the end flattens within a
/// radius of its grazing edge (a wine bottle on the fit scenes: 24° over the first radius,
/// more beyond), a flat one is 90° from them.
pub const SIDE_DEG: f64 = 15.0;

/// The far samples ([`Crossing::far`]) start at least this many pixels outside the boundary.
pub const FAR_PX: u32 = 8;

/// The lines across the boundary at `tip_px` (outward direction `d`) for an object of median
/// visible width `width_px`, and whether half of them run off the image (see the module docs).
/// Each line starts `min(width_px, back_px)` inside the tip: `back_px` is half the skeleton's
/// length, so that a short object's lines start inside it.
pub fn crossings(
    clean: &CleanMask,
    depth: &DepthMap,
    tip_px: [f64; 2],
    d: [f64; 2],
    width_px: f64,
    back_px: f64,
) -> (Vec<Crossing>, bool) {
    let (w, h) = (f64::from(depth.width()), f64::from(depth.height()));
    let (tx, ty) = (tip_px[0], tip_px[1]);
    let width_px = if width_px.is_finite() {
        width_px.clamp(2.0, w.max(h))
    } else {
        2.0
    };
    let n = [-d[1], d[0]];
    let half = 0.4 * width_px;
    let far_px = FAR_PX.max((0.5 * width_px).round() as u32);
    // Each line starts inside, one width back from the tip, or half the skeleton back when it
    // is shorter than that (a short can's end).
    let back = if back_px.is_finite() && back_px > 0.0 {
        width_px.min(back_px)
    } else {
        width_px
    };
    let on_image = |px: f64, py: f64| px >= -0.5 && py >= -0.5 && px < w - 0.5 && py < h - 0.5;
    let (mut lines, mut off_image) = (0usize, 0usize);
    let mut out = Vec::new();
    let mut b = -half.floor();
    while b <= half {
        // Across the boundary along `d`, at lateral offset `b`: where the line leaves the mask,
        // the object's nearest depth just inside and the median depth just outside.
        let o = [tx + n[0] * b, ty + n[1] * b];
        let offset_px = b;
        b += 1.0;
        let Some(exit) = clean.ray_exit([o[0] - d[0] * back, o[1] - d[1] * back], d, 0.0) else {
            continue;
        };
        let e = [o[0] - d[0] * (back - exit), o[1] - d[1] * (back - exit)];
        lines += 1;
        let at = |a: f64| (e[0] + d[0] * a, e[1] + d[1] * a);
        let (mut inside, mut outside) = ([0.0; SAMPLES], [0.0; SAMPLES]);
        let (mut ni, mut no) = (0usize, 0usize);
        let mut gap_px = [None, None];
        for k in SKIP_PX..=INSIDE_PX {
            let (px, py) = at(-f64::from(k));
            if !clean.contains_f(px, py) {
                break;
            }
            if let Some(z) = depth.get_nearest(px, py) {
                gap_px[0].get_or_insert(k);
                inside[ni] = f64::from(z);
                ni += 1;
                if ni == SAMPLES {
                    break;
                }
            }
        }
        let mut any_on_image = false;
        let (mut k_first, mut k_last) = (None, 0u32);
        for k in SKIP_PX..=OUTSIDE_PX {
            let (px, py) = at(f64::from(k));
            if !on_image(px, py) {
                break;
            }
            any_on_image = true;
            if clean.contains_f(px, py) {
                continue;
            }
            if let Some(z) = depth.get_nearest(px, py) {
                gap_px[1].get_or_insert(k);
                k_first.get_or_insert(k);
                k_last = k;
                outside[no] = f64::from(z);
                no += 1;
                if no == SAMPLES {
                    break;
                }
            }
        }
        if !any_on_image {
            off_image += 1;
            continue;
        }
        let mid = |k0: u32, k1: u32| {
            let (x, y) = at(0.5 * f64::from(k0 + k1));
            [x, y]
        };
        // Farther out, one and two radii beyond the boundary: where the surface outside goes.
        let far_at = |k0: u32| {
            let (mut far, mut nf, mut kf) = ([0.0; SAMPLES], 0usize, [0u32; 2]);
            for k in k0..=k0 + OUTSIDE_PX {
                let (px, py) = at(f64::from(k));
                if !on_image(px, py) || clean.contains_f(px, py) {
                    break;
                }
                if let Some(z) = depth.get_nearest(px, py) {
                    if nf == 0 {
                        kf[0] = k;
                    }
                    kf[1] = k;
                    far[nf] = f64::from(z);
                    nf += 1;
                    if nf == SAMPLES {
                        break;
                    }
                }
            }
            percentile(&mut far[..nf], 0.5).map(|z| (z, mid(kf[0], kf[1])))
        };
        out.push(Crossing {
            offset_px,
            z_in: inside[..ni].iter().copied().reduce(f64::min),
            z_out: percentile(&mut outside[..no], 0.5),
            gap_px,
            out_px: mid(k_first.unwrap_or(SKIP_PX), k_last.max(SKIP_PX)),
            out_at_px: 0.5 * f64::from(k_first.unwrap_or(SKIP_PX) + k_last.max(SKIP_PX)),
            far: [far_at(far_px), far_at(2 * far_px)],
        });
    }
    (out, lines > 0 && 2 * off_image >= lines)
}

/// The state of the end at `tip_px` with outward direction `d` (see the module docs), for an
/// object of median visible width `width_px` (`back_px` as for [`crossings`]); with the
/// measured axis's outward direction `axis_out`, a line whose outside is a side rising from the
/// end ([`Crossing::side_rising`]) does not count as nearer. An end with fewer than 3 lines with
/// depth on both sides, whose tip does not run towards the stereo shadows' side
/// ([`SHADOW_SIDE_X`]), is `occluded` here: the depth cannot say it ends, the band without
/// depth beyond it is a nearer surface's shadow, and [`classify`]'s continuation test decides.
#[allow(clippy::too_many_arguments)]
pub fn state_at(
    clean: &CleanMask,
    depth: &DepthMap,
    camera: &Camera,
    tip_px: [f64; 2],
    d: [f64; 2],
    width_px: f64,
    back_px: f64,
    axis_out: Option<Vector3<f64>>,
) -> EndState {
    let (w, h) = (f64::from(depth.width()), f64::from(depth.height()));
    let at_edge = |p: &[f64; 2]| {
        p[0] < BORDER_PX - 0.5
            || p[1] < BORDER_PX - 0.5
            || p[0] > w - 0.5 - BORDER_PX
            || p[1] > h - 0.5 - BORDER_PX
    };
    // The tip, or the outline within one object width of it, on the image edge: the frame cuts
    // the object off there (a can whose body runs out of the image along its side shows a
    // sliver whose tips lie off the edge, but the object goes on past it).
    let near = width_px.max(BORDER_PX);
    if at_edge(&tip_px)
        || clean
            .polygon
            .iter()
            .any(|p| at_edge(p) && (p[0] - tip_px[0]).hypot(p[1] - tip_px[1]) <= near)
    {
        return EndState::Border;
    }
    let (lines, off_image) = crossings(clean, depth, tip_px, d, width_px, back_px);
    let judged: Vec<bool> = lines
        .iter()
        .filter_map(|c| {
            let near = c.nearer()?;
            Some(near && !c.beyond_shadow() && !axis_out.is_some_and(|a| c.side_rising(camera, &a)))
        })
        .collect();
    let (pairs, nearer) = (judged.len(), judged.iter().filter(|&&x| x).count());
    if off_image {
        EndState::Border
    } else if (nearer >= 3 && 5 * nearer >= 2 * pairs) || (pairs < 3 && d[0] * SHADOW_SIDE_X <= 0.0)
    {
        EndState::Occluded
    } else {
        EndState::Visible
    }
}

/// The side, along the image's x, on which an active-stereo sensor loses the farther surface
/// beside a nearer one: its stereo partner sits at `+x` from the depth imager, so a nearer
/// surface shadows what lies on its `−x` side (as on a RealSense, and in the generator's sensor
/// model, `scene::stereo`). Beyond a tip that runs towards `−x` a band without depth can be the
/// object's own shadow on the floor; beyond one that runs towards `+x` it cannot: something
/// nearer than what the band hides lies past it, within the shadow's width.
pub const SHADOW_SIDE_X: f64 = -1.0;

/// Pixels from the boundary within which an occluder's first valid depth lies: the first is
/// skipped (`SKIP_PX`: the sensor drops a pixel either side of every discontinuity), and the
/// boundary polygon lies up to a pixel from the last pixel centres (see
/// [`Crossing::beyond_shadow`]).
pub const SHADOW_GAP_PX: u32 = 3;

/// Pixels skipped either side of the boundary (stereo sensors lose depth at silhouettes).
const SKIP_PX: u32 = 2;
/// Valid depths taken either side of the boundary on each line.
pub const SAMPLES: usize = 4;
/// How far inside the boundary each line looks for the object's depth, px: past a stereo
/// shadow. An active-stereo sensor loses the farther surface beside a nearer one over
/// `f b (1/z_far − 1/z_near)` px (`b` its baseline): the object's own pixels next to an occluder
/// lying over it have no depth (about 18 px for a 55 mm baseline at f = 920 px and an occluder
/// 0.1 m above an object at 0.585 m), and so have a thin object's (a pen) next to any edge.
pub const INSIDE_PX: u32 = 40;
/// How far outside the boundary each line looks for what lies beyond, px: no farther, since a
/// box wall or a taller neighbour that the end touches rises towards the camera farther out.
pub const OUTSIDE_PX: u32 = 5;

/// What the measured solid is, for the continuation test at its ends ([`continuation`]).
#[derive(Debug, Clone, Copy)]
pub struct Solid<'a> {
    /// Where the measured axis ends at the start and at the end (camera frame, metres).
    pub end_points_m: [[f64; 3]; 2],
    /// The measured radius at the start and at the end (half the end segments' diameters),
    /// metres.
    pub radius_m: [f64; 2],
    /// The measured length, metres.
    pub length_m: f64,
    /// The container's walls and floor, camera frame, when known.
    pub container: &'a [ContainerBox],
}

/// How far past an end the object's solid must be able to continue unseen for the end to count
/// as hidden: its radius, and no more than [`REACH_OF_LENGTH`] of its length.
pub fn reach_m(radius_m: f64, length_m: f64) -> f64 {
    radius_m.min(REACH_OF_LENGTH * length_m)
}

/// The hidden continuation an end must allow, as a share of the measured length (see
/// [`reach_m`]): a hidden part shorter than this leaves the length short by less.
pub const REACH_OF_LENGTH: f64 = 0.05;

/// Whether `p` lies inside one of the container's boxes.
fn in_container(container: &[ContainerBox], p: &Point3<f64>) -> bool {
    container.iter().any(|b| {
        let q = b.pose.inverse_transform_point(p);
        (0..3).all(|i| q[i].abs() <= b.half_extents_m[i])
    })
}

/// Where the object's solid, continued past its end `end_m` along `axis_out` (outward unit) as a
/// cylinder of `radius_m`, meets something that says it does not go on: the first distance
/// `s ≤ reach_m` (metres, 1 mm steps) at which its axis enters a box of the container (a tote's
/// wall or floor: the object cannot lie inside it), or its front (the point of the cylinder's
/// surface nearest the camera) would have been seen in front of the surface the depth map shows
/// there (that surface is farther by more than the jump threshold `max(5 mm, 1 %)`: nothing
/// hides the continuation there, and it is not seen). `None` when nothing does within `reach_m`
/// (or the continuation leaves the image): the object may go on hidden. Pixels of the object's
/// own mask are not evidence either way.
#[allow(clippy::too_many_arguments)]
pub fn continuation(
    clean: &CleanMask,
    depth: &DepthMap,
    camera: &Camera,
    end_m: &Vector3<f64>,
    axis_out: &Vector3<f64>,
    radius_m: f64,
    reach_m: f64,
    container: &[ContainerBox],
) -> Option<f64> {
    if !(reach_m.is_finite() && reach_m > 0.0 && radius_m.is_finite() && radius_m >= 0.0) {
        return None;
    }
    let (w, h) = (f64::from(depth.width()), f64::from(depth.height()));
    let steps = (reach_m / 0.001).ceil().clamp(1.0, 400.0) as usize;
    for i in 1..=steps {
        let s = reach_m * i as f64 / steps as f64;
        let q = end_m + axis_out * s;
        if in_container(container, &Point3::from(q)) {
            return Some(s);
        }
        // Towards the camera, across the axis.
        let toward = -q;
        let f = (toward - axis_out * toward.dot(axis_out)).try_normalize(1e-9);
        let front = match f {
            Some(f) => q + f * radius_m,
            None => q,
        };
        let px = camera.project(&Point3::from(front))?;
        if px.x < -0.5 || px.y < -0.5 || px.x >= w - 0.5 || px.y >= h - 0.5 {
            return None;
        }
        if clean.contains_f(px.x, px.y) {
            continue;
        }
        let Some(z) = depth.get_nearest(px.x, px.y).map(f64::from) else {
            continue;
        };
        if z > front.z + (0.01 * front.z).max(0.005) {
            return Some(s);
        }
    }
    None
}

/// How far out along the axis the solid is seen at a tip: the measured end `end_m` puts the end
/// where the tip ray first comes within `radius_m` of the axis (its rim grazes the ray), but
/// where something in front cuts the silhouette the solid is seen up to where the tip ray
/// leaves its cylinder, farther out (the front surface at the occluder's edge). That point on
/// the axis (at most two radii out; `end_m` when the ray misses the cylinder), camera frame.
pub fn seen_to(
    camera: &Camera,
    tip_px: [f64; 2],
    end_m: &Vector3<f64>,
    axis_out: &Vector3<f64>,
    radius_m: f64,
) -> Vector3<f64> {
    let Some(rho) = camera.ray(Point2::new(tip_px[0], tip_px[1])) else {
        return *end_m;
    };
    let rho = rho.into_inner();
    let perp = |v: &Vector3<f64>| v - axis_out * v.dot(axis_out);
    let (rp, mp) = (perp(&rho), perp(end_m));
    let a = rp.norm_squared();
    let b = rp.dot(&mp);
    let disc = b * b - a * (mp.norm_squared() - radius_m * radius_m);
    if a < 1e-12 || disc < 0.0 {
        return *end_m;
    }
    let q = disc.sqrt();
    let axial = |t: f64| (rho * t - end_m).dot(axis_out);
    let s = axial((b - q) / a).max(axial((b + q) / a));
    end_m + axis_out * s.clamp(0.0, 2.0 * radius_m)
}

/// Pixels of the object's own mask as given (`raw`, before [`super::mask::clean`] kept its
/// largest part) that the cleaned mask leaves out: its other parts, and what the opening and
/// the polygon's fill took off its outline. Full-image px, row by row. Only the cleaned mask's
/// crop is looked at (it holds every pixel of `raw`): one pass over it per measurement, and the
/// list is short (a fully visible object's is its outline's few stray pixels).
pub fn stray_px(clean: &CleanMask, raw: &crate::io::Mask) -> Vec<[u32; 2]> {
    let (cw, ch) = (clean.crop.width() as usize, clean.crop.height() as usize);
    let (rw, rh) = (raw.width() as usize, raw.height() as usize);
    let (x0, y0) = (clean.x0 as usize, clean.y0 as usize);
    let w = cw.min(rw.saturating_sub(x0));
    let mut out = Vec::new();
    for cy in 0..ch.min(rh.saturating_sub(y0)) {
        let r = &raw.as_raw()[(y0 + cy) * rw + x0..][..w];
        let c = &clean.crop.as_raw()[cy * cw..][..w];
        // Most rows have none: a branch-free pass first (it vectorises).
        if !r
            .iter()
            .zip(c)
            .fold(false, |a, (&r, &c)| a | ((r != 0) & (c == 0)))
        {
            continue;
        }
        for (i, (&r, &c)) in r.iter().zip(c).enumerate() {
            if r != 0 && c == 0 {
                out.push([(x0 + i) as u32, (y0 + cy) as u32]);
            }
        }
    }
    out
}

/// How many of the pixels `stray` ([`stray_px`]) lie ahead of the tip at `tip_px` (outward
/// direction `d`): their centres at least [`AHEAD_GAP_PX`] beyond it along `d`, and within half
/// the object's width `width_px` (and [`AHEAD_SLACK_PX`]) of the skeleton's line. Each pixel
/// counts once.
pub fn ahead_of(stray: &[[u32; 2]], tip_px: [f64; 2], d: [f64; 2], width_px: f64) -> usize {
    let half = if width_px.is_finite() {
        0.5 * width_px.max(2.0) + AHEAD_SLACK_PX
    } else {
        1.0 + AHEAD_SLACK_PX
    };
    stray
        .iter()
        .filter(|p| {
            let (dx, dy) = (f64::from(p[0]) - tip_px[0], f64::from(p[1]) - tip_px[1]);
            dx * d[0] + dy * d[1] >= AHEAD_GAP_PX && (dy * d[0] - dx * d[1]).abs() <= half
        })
        .count()
}

/// Pixels of the object's own mask (`raw`, as given) outside the cleaned mask that lie ahead of
/// the tip at `tip_px` (outward direction `d`; see [`ahead_of`]), for an object of median
/// visible width `width_px`. [`classify`] collects [`stray_px`] once for both ends.
pub fn mask_ahead_px(
    clean: &CleanMask,
    raw: &crate::io::Mask,
    tip_px: [f64; 2],
    d: [f64; 2],
    width_px: f64,
) -> usize {
    ahead_of(&stray_px(clean, raw), tip_px, d, width_px)
}

/// The measured axis's image direction at an end is looked along as well as the skeleton's
/// slope when the two differ by more than this cosine's angle (10°).
const AHEAD_COS: f64 = 0.985;

/// Pixels of the object's own mask ahead of an end ([`mask_ahead_px`]) that make it occluded.
pub const AHEAD_MIN_PX: usize = 20;

/// Pixels beyond a tip before [`mask_ahead_px`] counts the object's own mask: past the cleaned
/// polygon's half-pixel offset and the 3 × 3 opening's pixel.
pub const AHEAD_GAP_PX: f64 = 3.0;
/// Pixels either side of half the object's width within which [`mask_ahead_px`] looks.
pub const AHEAD_SLACK_PX: f64 = 2.0;

/// Both ends of the skeleton `skel` of `clean`, judged on `depth` (`solid`: where the measured
/// axis ends, its radius and length, the container), `end_faces` the segments left out there as
/// end faces. An end the depth jump calls occluded stays so only when the solid can continue
/// unseen by [`reach_m`] past where it is seen ([`continuation`] from [`seen_to`]); otherwise
/// it is visible. And an end is occluded whatever the depth says when the object's own mask
/// `raw` goes on past it ([`mask_ahead_px`] at least [`AHEAD_MIN_PX`]): the object is seen again
/// beyond something that covers it between (a neighbour lying across it, whatever its depth
/// at the boundary).
#[allow(clippy::too_many_arguments)]
pub fn classify(
    clean: &CleanMask,
    raw: &crate::io::Mask,
    skel: &[[f64; 2]],
    window: usize,
    depth: &DepthMap,
    camera: &Camera,
    width_px: f64,
    solid: &Solid<'_>,
    end_faces: [Vec<usize>; 2],
) -> Vec<End> {
    let end_points_m = solid.end_points_m;
    let [f0, f1] = end_faces;
    let back_px = 0.5 * super::skeleton::skeleton_length_px(skel);
    let (p0, p1) = (
        Vector3::from(end_points_m[0]),
        Vector3::from(end_points_m[1]),
    );
    let axis = (p1 - p0).try_normalize(1e-9);
    let stray = stray_px(clean, raw);
    [
        (Side::Start, end_points_m[0], f0, solid.radius_m[0]),
        (Side::End, end_points_m[1], f1, solid.radius_m[1]),
    ]
    .into_iter()
    .filter_map(|(side, point_m, end_face_segments, radius_m)| {
        let (tip_px, d) = tip(clean, skel, side, window)?;
        let axis_out = axis.map(|a| if side == Side::Start { -a } else { a });
        let mut state = state_at(clean, depth, camera, tip_px, d, width_px, back_px, axis_out);
        // Ahead along the skeleton's slope at the tip, or along the measured axis's image (a
        // rod skeleton can bend towards a side at an end that something covers).
        let axis_d = axis_out.and_then(|a| {
            let q = Vector3::from(point_m);
            let p0 = camera.project(&Point3::from(q))?;
            let p1 = camera.project(&Point3::from(q + a * 0.01))?;
            let (dx, dy) = (p1.x - p0.x, p1.y - p0.y);
            let l = dx.hypot(dy);
            (l > 1e-9).then(|| [dx / l, dy / l])
        });
        let seen_beyond = state != EndState::Border
            && std::iter::once(d)
                .chain(axis_d.filter(|u| u[0] * d[0] + u[1] * d[1] < AHEAD_COS))
                .any(|u| ahead_of(&stray, tip_px, u, width_px) >= AHEAD_MIN_PX);
        if seen_beyond {
            state = EndState::Occluded;
        } else if state == EndState::Occluded
            && let Some(a) = axis_out
            && continuation(
                clean,
                depth,
                camera,
                &seen_to(camera, tip_px, &Vector3::from(point_m), &a, radius_m),
                &a,
                radius_m,
                reach_m(radius_m, solid.length_m),
                solid.container,
            )
            .is_some()
        {
            state = EndState::Visible;
        }
        Some(End {
            side,
            state,
            point_m,
            tip_px,
            end_face_segments,
        })
    })
    .collect()
}
