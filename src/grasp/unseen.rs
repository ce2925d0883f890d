//! How far a long object may continue unseen beyond its occluded ends, and where that may put its
//! centre of mass.
//!
//! An end the depth calls occluded ([`EndState::Occluded`]: just beyond its tip something nearer
//! the camera lies over the axis) says only that the object is *at least* as long as measured:
//! it may go on under the occluder. Its measured centre of mass (the visible solid's) is then
//! where the true one lies only if nothing is hidden; the rest moves it towards the hidden end.
//! On the fit seeds the grasps that missed that were the planner's worst: a top-1 whose true
//! centre of mass lay more than 12 mm farther from the contact line than girth's measured one
//! held 6 of 19, and 15 of the 18 with one occluded end gripped the object on the visible side of
//! its measured centre (README, "Grasps that hold").
//!
//! The depth bounds what can hide: the object continues only where it would not be seen. Walking
//! out along the axis from the end ([`hidden_reach`]) in steps of [`STEP_M`], the continued
//! solid's top (the axis point moved towards the camera by the end's radius) is projected into
//! the image; where the depth there lies more than [`SEEN_BEYOND_M`] *farther* than that top on
//! two steps in a row, the background shows where the object's top would be, so the object ends
//! before it. A nearer surface (the occluder) or no depth lets it go on, up to [`MAX_REACH_M`] or
//! the image border. The hidden part is taken as a cylinder of the end's diameter
//! ([`centre_of_mass_extended`]); the centre of mass then lies between the measured one (nothing
//! hidden) and the extended solid's (all of the reach hidden), and the grasp gate
//! ([`super::pads::PadPrediction::com_off`]) asks both to lie near the contact line.
//!
//! Only rods and solids of revolution are extended: a ball cannot continue, and a box's unseen
//! extent is its fit's ([`crate::measure::CuboidFit`]). An end cut by the image border is not
//! extended (the depth cannot bound it).

use nalgebra::{Point2, Point3, Vector2, Vector3};

use crate::camera::Camera;
use crate::io::DepthMap;
use crate::measure::{EndState, Profile, ShapeModel};
use crate::plane::{FrameSupportOptions, Plane, frame_support};

/// The walk's step along the axis, metres.
pub const STEP_M: f64 = 0.002;

/// How much farther than the continued solid's top the depth must lie for the background to show
/// where the object would be, metres: 5 mm, about twice the depth noise at 0.8 m (σ = 0.004 z²,
/// 2.6 mm).
pub const SEEN_BEYOND_M: f64 = 0.005;

/// The longest hidden continuation taken, metres: 0.3 m, about the longest of the objects a
/// parallel-jaw hand picks from a bin (a wine bottle is 0.30–0.32 m long).
pub const MAX_REACH_M: f64 = 0.3;

/// How far below the floor (the frame's support plane, [`crate::plane::frame_support`]) the
/// continued solid's lowest point may reach before the walk stops, metres: the plane's fit
/// error and the axis's (5 mm).
pub const BELOW_FLOOR_M: f64 = 0.005;

/// The steps nearest the tip the walk does not stop on, in image pixels: the silhouette's
/// mixed pixels and the depth's edge error (the end's own test starts 2 px out).
pub const TIP_SKIP_PX: f64 = 3.0;

/// An occluded end's hidden continuation ([`hidden_reach`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HiddenEnd {
    /// The end's measured point on the axis (camera frame), metres.
    pub point_m: Point3<f64>,
    /// The axis's outward direction there (unit, camera frame).
    pub direction: Vector3<f64>,
    /// The nearest valid section's radius, metres.
    pub radius_m: f64,
    /// How far beyond the end the object may continue unseen, metres (0 when the background
    /// shows right beyond it).
    pub reach_m: f64,
}

/// For each occluded end of a rod or solid of revolution, how far the object may continue unseen
/// (see the module docs). Empty for other shapes, or without an occluded end.
pub fn hidden_reach(
    profile: &Profile,
    depth: &DepthMap,
    camera: &Camera,
    floor: Option<&Plane>,
) -> Vec<HiddenEnd> {
    if !matches!(profile.shape, ShapeModel::Rod | ShapeModel::Revolution) {
        return Vec::new();
    }
    let secs = profile.sections();
    let (w, h) = (f64::from(depth.width()), f64::from(depth.height()));
    profile
        .ends
        .iter()
        .filter(|e| e.state == EndState::Occluded)
        .filter_map(|e| {
            let p = Point3::from(e.point_m);
            let (c, d) = secs
                .iter()
                .min_by(|a, b| (a.0 - p).norm().total_cmp(&(b.0 - p).norm()))?;
            let out = p - c;
            if !(out.norm() > 1e-6 && p.coords.iter().all(|v| v.is_finite())) {
                return None;
            }
            let dir = out.normalize();
            let r = d / 2.0;
            let tip = Point2::new(e.tip_px[0], e.tip_px[1]);
            let top_at = |t: f64| {
                let q = p + dir * t;
                q - q.coords.normalize() * r
            };
            let mut reach = 0.0;
            let mut seen_run = 0;
            let mut t = 0.0;
            while t < MAX_REACH_M {
                t += STEP_M;
                let top = top_at(t);
                let Some(px) = camera.project(&top) else {
                    break;
                };
                if !(px.x >= 0.0 && px.y >= 0.0 && px.x < w && px.y < h) {
                    // Out of the image: the depth bounds it no further.
                    break;
                }
                if floor.is_some_and(|f| f.distance(&(p + dir * t)) - r < -BELOW_FLOOR_M) {
                    // The continued solid would pass through the floor.
                    break;
                }
                reach = t;
                if (px - tip).norm() < TIP_SKIP_PX {
                    continue;
                }
                // The median of three pixels across the axis's image direction.
                let ahead = camera.project(&top_at(t + STEP_M)).map(|b| b - px);
                let across = match ahead {
                    Some(v) if v.norm() > 1e-9 => Vector2::new(-v.y, v.x).normalize(),
                    _ => Vector2::new(1.0, 0.0),
                };
                let mut zs: Vec<f64> = (-1..=1)
                    .filter_map(|l| {
                        let q = px + across * f64::from(l);
                        depth.get_nearest(q.x, q.y).map(f64::from)
                    })
                    .collect();
                if zs.is_empty() {
                    seen_run = 0;
                    continue;
                }
                zs.sort_by(f64::total_cmp);
                if zs[zs.len() / 2] > top.z + SEEN_BEYOND_M {
                    seen_run += 1;
                    if seen_run == 2 {
                        // The background showed on this step and the one before: the object
                        // ends before the first of them.
                        reach = (t - 2.0 * STEP_M).max(0.0);
                        break;
                    }
                } else {
                    seen_run = 0;
                }
            }
            Some(HiddenEnd {
                point_m: p,
                direction: dir,
                radius_m: r,
                reach_m: reach,
            })
        })
        .collect()
}

/// The centre of mass of the measured solid (its volume and centroid) with a cylinder of each
/// hidden end's radius and reach added beyond it (uniform density).
pub fn centre_of_mass_extended(profile: &Profile, ends: &[HiddenEnd]) -> Point3<f64> {
    let v0 = profile.volume_m3.max(0.0);
    let mut sum = profile.centroid().coords * v0;
    let mut vol = v0;
    for e in ends {
        let v = std::f64::consts::PI * e.radius_m * e.radius_m * e.reach_m;
        sum += (e.point_m + e.direction * (e.reach_m / 2.0)).coords * v;
        vol += v;
    }
    if vol > 0.0 {
        Point3::from(sum / vol)
    } else {
        profile.centroid()
    }
}

/// The centres of mass the hidden ends allow besides the measured one: with each occluded end's
/// whole reach hidden, alone and (with two) together. Empty when nothing can hide.
///
/// The floor is the frame's support plane ([`frame_support`], looked up only when an end is
/// occluded; without one the walk is bounded by [`MAX_REACH_M`] and the image alone).
pub fn possible_centres_of_mass(
    profile: &Profile,
    depth: &DepthMap,
    camera: &Camera,
) -> Vec<Point3<f64>> {
    if !profile.ends.iter().any(|e| e.state == EndState::Occluded) {
        return Vec::new();
    }
    let floor = frame_support(depth, camera, &FrameSupportOptions::default())
        .ok()
        .map(|s| s.plane);
    let ends: Vec<HiddenEnd> = hidden_reach(profile, depth, camera, floor.as_ref())
        .into_iter()
        .filter(|e| e.reach_m > 0.0)
        .collect();
    let mut out: Vec<Point3<f64>> = ends
        .iter()
        .map(|e| centre_of_mass_extended(profile, std::slice::from_ref(e)))
        .collect();
    if ends.len() > 1 {
        out.push(centre_of_mass_extended(profile, &ends));
    }
    out
}
