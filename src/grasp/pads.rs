//! Where the pads of a placed hand will touch the *measured* solid, and what that predicts.
//!
//! The judge's diagnosis of dropped grasps (README, "Why trials dropped") found three causes at
//! the end of closing: a pad touching on its tip row or on a slope steeper than the friction
//! angle `atan μ` (the squeeze then pushes the object out of the pads or wedges it), the centre
//! of mass far off the closing line (two line contacts resist little turning about it), and an
//! object lying partly under a neighbour (lifting it lifts against the neighbour). This module
//! predicts each of them for a grasp from what girth knows, never the truth:
//!
//! - **The measured solid** ([`MeasuredSolid`]): a solid of revolution's circles (each valid
//!   segment's centre and diameter, in the plane perpendicular to the local axis through the
//!   neighbouring centres), a ball (centre and diameter), or a box (the fit's centre, axes and
//!   extents; an extent not seen is the one the support allows,
//!   [`crate::measure::CuboidFit::unseen_extent_m`], else the largest seen one, behind the seen
//!   face), sampled as surface points with outward normals.
//! - **The pad contacts** ([`predict`]): each pad, a rectangle of the gripper's pad size
//!   centred on [`Gripper::pad_centres_at`] the pre-shape, closes along the hand's `±y`. It first
//!   meets the sample that lies farthest out towards it among those inside its rectangle (its
//!   width along the hand's `x`, its height along the approach `z`). That point's distance from
//!   the pad's tip edge ([`PadContact::from_tip_m`]; the judge's tip row is the last 1 mm) and the
//!   angle of the surface normal there from the closing axis ([`PadContact::lean_rad`]) say
//!   whether the squeeze holds the object or pushes it along the pad: a normal leaning more than
//!   `atan μ` lets the pad slide on it. A round section whose widest chord (its equator) lies
//!   beyond the finger tips is met by the tip row on its slope, `lean = asin(dz / r)` for an
//!   equator `dz` past the tip.
//! - **The weight's moment**: the distance from the measured centre of mass to the line through
//!   the two predicted contacts.
//! - **Pinned**: the object has an occluded end ([`crate::measure::EndState::Occluded`]: the depth
//!   just beyond its tip jumps towards the camera) and the occluder's seen surface there is at
//!   most [`PIN_MAX_M`] above the measured solid's top ([`occluder_heights`]): something lies on
//!   it there; the judge's neighbours are fixed, so a lift pulls it against them. An occluder
//!   seen higher than that is a neighbour standing beside the end, which the oblique view sees
//!   over it, not one lying on it. Or a neighbour lies over the object's side
//!   ([`side_resting`]): where the depth just outside the outline jumps towards the camera, the
//!   occluder's seen surface, back-projected, projects along gravity inside the measured
//!   solid's footprint and lies at most [`SIDE_ABOVE_MAX_M`] above its top; a neighbour
//!   standing beside the object projects onto its own footprint, beside the object's.

use nalgebra::{Isometry3, Point3, Unit, Vector3};

use super::approach::Clearance;
use super::candidate::Section;
use super::score::ScoreOptions;
use crate::camera::Camera;
pub use crate::collide::hidden::occluded_outline;
use crate::collide::hidden::{convex_hull, hull_depth, outline_jump, outward_sign};
use crate::gripper::Gripper;
use crate::io::DepthMap;
use crate::measure::{EndState, Profile, ShapeModel};

/// The spacing of the samples around each circle of a solid of revolution, metres (at least
/// [`MIN_CIRCLE_SAMPLES`] a circle): 0.3 mm, so that the sample a pad's tip row meets first lies
/// within 0.3 mm of the tip and its normal within 0.6° of the surface's there (on a 30 mm
/// radius).
pub const CIRCLE_SPACING_M: f64 = 0.0003;

/// The fewest samples around a circle.
pub const MIN_CIRCLE_SAMPLES: usize = 180;

/// Samples over a ball (a Fibonacci lattice).
pub const SPHERE_SAMPLES: usize = 4000;

/// Samples along each edge of a box face.
pub const BOX_FACE_SAMPLES: usize = 40;

/// How far behind a pad's first contact a sample may lie and still count as part of the
/// contact patch, metres: 0.1 mm. A face flat on the pad lies all within it (the patch spans the
/// face); a slope met by the tip row only its last samples (0.1 mm of depth is 0.2 mm along a
/// 30 mm circle 14° from its equator), so the patch's normal is the surface's at the first
/// contact, where the squeeze acts.
pub const PATCH_DEPTH_M: f64 = 0.0001;

/// A pad contact within this of the pad's tip edge is on the tip row, metres (the judge's
/// classification uses the same 1 mm).
pub const TIP_ROW_M: f64 = 0.001;

/// The measured solid as surface samples: points and outward unit normals, camera frame.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MeasuredSolid {
    /// Surface points, metres.
    pub points: Vec<Point3<f64>>,
    /// Their outward unit normals.
    pub normals: Vec<Vector3<f64>>,
}

impl MeasuredSolid {
    /// The solid a profile measured (see the module docs); empty without valid sections.
    pub fn from_profile(p: &Profile) -> Self {
        let mut s = Self::default();
        match (p.shape, &p.cuboid) {
            (ShapeModel::Sphere, _) => {
                if let Some(d) = p.diameters_m.first() {
                    s.add_sphere(p.centroid(), d / 2.0);
                }
            }
            (ShapeModel::Box, Some(c)) => {
                // The whole box (an unseen extent from the support), else the seen extents with
                // the largest seen one along an unseen axis, behind the seen face.
                let (ext, centre) = match (c.solid_extents_m(), c.solid_centre()) {
                    (Some(e), Some(m)) => (e, m),
                    _ => {
                        let fill = c.seen_extents_m().first().copied().unwrap_or(0.0);
                        let ext = c.extents_m.map(|e| e.unwrap_or(fill));
                        let mut m = c.centre();
                        for (k, e) in c.extents_m.iter().enumerate() {
                            if e.is_none() {
                                let a = c.axis(k);
                                let away = if a.dot(&m.coords) >= 0.0 { 1.0 } else { -1.0 };
                                m += a.into_inner() * (away * fill / 2.0);
                            }
                        }
                        (ext, m)
                    }
                };
                s.add_box(centre, [c.axis(0), c.axis(1), c.axis(2)], ext);
            }
            _ => {
                let secs: Vec<(Point3<f64>, f64)> = p
                    .valid_segments()
                    .filter_map(|sg| Some((sg.midpoint()?, sg.diameter_m?)))
                    .filter(|(c, d)| c.coords.iter().all(|v| v.is_finite()) && d.is_finite())
                    .collect();
                for i in 0..secs.len() {
                    let a = secs[(i + 1).min(secs.len() - 1)].0 - secs[i.saturating_sub(1)].0;
                    if a.norm() < 1e-9 {
                        continue;
                    }
                    s.add_circle(secs[i].0, Unit::new_normalize(a), secs[i].1 / 2.0);
                }
            }
        }
        s
    }

    fn add_circle(&mut self, c: Point3<f64>, axis: Unit<Vector3<f64>>, r: f64) {
        let e1 = axis.cross(&Vector3::x());
        let e1 = if e1.norm() < 1e-6 {
            axis.cross(&Vector3::y()).normalize()
        } else {
            e1.normalize()
        };
        let e2 = axis.cross(&e1);
        let n = ((std::f64::consts::TAU * r / CIRCLE_SPACING_M).ceil() as usize)
            .clamp(MIN_CIRCLE_SAMPLES, 100_000);
        for k in 0..n {
            let t = k as f64 / n as f64 * std::f64::consts::TAU;
            let n = e1 * t.cos() + e2 * t.sin();
            self.points.push(c + n * r);
            self.normals.push(n);
        }
    }

    fn add_sphere(&mut self, c: Point3<f64>, r: f64) {
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        for k in 0..SPHERE_SAMPLES {
            let z = 1.0 - 2.0 * (k as f64 + 0.5) / SPHERE_SAMPLES as f64;
            let rho = (1.0 - z * z).sqrt();
            let t = golden * k as f64;
            let n = Vector3::new(rho * t.cos(), rho * t.sin(), z);
            self.points.push(c + n * r);
            self.normals.push(n);
        }
    }

    fn add_box(&mut self, c: Point3<f64>, axes: [Unit<Vector3<f64>>; 3], ext: [f64; 3]) {
        let m = BOX_FACE_SAMPLES;
        for k in 0..3 {
            let (i, j) = ((k + 1) % 3, (k + 2) % 3);
            for sign in [-1.0, 1.0] {
                let n = axes[k].into_inner() * sign;
                for a in 0..=m {
                    for b in 0..=m {
                        let u = (a as f64 / m as f64 - 0.5) * ext[i];
                        let v = (b as f64 / m as f64 - 0.5) * ext[j];
                        self.points.push(
                            c + n * (ext[k] / 2.0)
                                + axes[i].into_inner() * u
                                + axes[j].into_inner() * v,
                        );
                        self.normals.push(n);
                    }
                }
            }
        }
    }
}

/// Where one pad first meets the measured solid.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PadContact {
    /// Whether any of the solid lies in front of the pad's face at all.
    pub found: bool,
    /// The contact's distance from the pad's tip edge along the approach, metres (0: on the
    /// tip; half the pad height: at its centre).
    pub from_tip_m: f64,
    /// The angle between the outward surface normal at the contact (the patch's mean) and the
    /// closing axis, radians: above `atan μ` the squeeze slides the pad along the surface.
    pub lean_rad: f64,
    /// The contact in the hand frame, metres.
    pub point_hand_m: Point3<f64>,
}

/// What [`predict`] says about a placed grasp.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PadPrediction {
    /// Each pad's first contact (finger 0, finger 1).
    pub pads: [PadContact; 2],
    /// Distance from the measured centre of mass to the line through the two contacts, metres
    /// (NaN when a pad meets nothing).
    pub com_line_m: f64,
    /// The weight's lever arm about that line: the distance from the measured centre of mass to
    /// the plane through the line along gravity, `|((c − a) × ĝ) · û|` (0 with the centre of
    /// mass straight below the line, where the weight pulls the object along the pads' normal
    /// and does not turn it about the line); NaN until [`PadPrediction::with_gravity`] sets it,
    /// or when a pad meets nothing. The gate reads it for a centre of mass 40–50 mm off the line
    /// ([`PadPrediction::com_off`]).
    pub com_arm_m: f64,
    /// The weight's moment about that line over the friction torque two pad contacts resist,
    /// `m g d / (2 μ F r_c)` (as [`super::score::torque_term`]: `m` the measured volume × the
    /// assumed density, `F` the grip force, `r_c` a quarter of the pad width); above 1 the
    /// object turns in the pads. NaN when a pad meets nothing.
    pub moment_ratio: f64,
    /// The largest distance from the contact line to a centre of mass the object's occluded ends
    /// allow ([`super::unseen::possible_centres_of_mass`]: the solid continued unseen under the
    /// occluder), metres; NaN until [`PadPrediction::with_hidden_com`] sets it, or when nothing
    /// can hide or a pad meets nothing. [`PadPrediction::com_off`] reads it.
    pub com_hidden_line_m: f64,
    /// How many of the object's ends are occluded (something nearer the camera lies over them).
    pub occluded_ends: usize,
    /// The lowest of the occluders' seen surfaces over the occluded ends, above the measured
    /// solid's top there ([`occluder_heights`]), metres; NaN without an occluded end, or when
    /// one of them shows no depth beyond its tip.
    pub occluder_height_m: f64,
    /// The fraction of the object's outline where something nearer the camera borders it
    /// ([`occluded_outline`]): the object may continue under a neighbour there.
    pub occluded_outline: f64,
    /// How many occluder points along the outline rest on the measured solid ([`side_resting`]):
    /// a neighbour lying over the object's side; 0 until [`PadPrediction::with_side_pin`] sets
    /// it.
    pub side_resting: usize,
    /// How many seen points outside the object lie over the measured solid along gravity within
    /// the lift's height ([`super::lift::lift_path`]): a neighbour the lift runs into; 0 until
    /// [`PadPrediction::with_lift_pin`] sets it.
    pub lift_blocked: usize,
    /// `atan μ`, radians.
    pub friction_angle_rad: f64,
}

/// How far the measured centre of mass may lie from the predicted contact line before the
/// weight's moment is taken to turn the object in the pads, metres: 40 mm, where the judge's
/// drops of the exhaustive search's poses with the pads on their faces began (README, "Why
/// trials dropped"). On girth's own kept grasps of fit seeds 5300 and 5400 (`hold_study --
/// girth`), 16 of 68 with a larger offset held (24 %), 99 of 155 with less (64 %).
pub const COM_OFF_M: f64 = 0.04;

/// How far above the measured solid's top the occluder's seen surface over an occluded end may
/// lie and still be taken to lie on the object (pinning it), metres: 50 mm. Fitted on girth's
/// kept grasps of fit seeds 5300, 5400, 5600 and 9990 (`hold_study -- girth ...
/// --no-pad-gates`): occluders up to 49.5 mm above pinned the object in the judge (it pushed it
/// down at the end of closing; a shampoo bottle of 9990 at 49.5 mm), and of the objects whose
/// occluder was seen 51.9 mm or more above (standing neighbours seen over the end) none was
/// pinned; the one between, 46.7 mm, dropped too (a banana). (46 mm before 9990 was fit data.)
/// An occluder below the solid's top counts as lying on it: its surface lies lower than the top
/// only where it slopes down over the end.
pub const PIN_MAX_M: f64 = 0.050;

/// Why a placed grasp is predicted to drop ([`PadPrediction::drop`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Drop {
    /// A pad meets nothing, or meets the surface where its normal leans past `atan μ` from the
    /// closing axis: the squeeze slides the pad along it.
    Slope,
    /// An end of the object is occluded by something lying on it ([`PadPrediction::pinned`]).
    Pinned,
    /// The centre of mass lies too far from the contact line ([`PadPrediction::com_off`]).
    ComOff,
}

/// The columns of [`PadPrediction::row`], tab separated.
pub const PREDICTION_HEADER: &str = "p_found\tp_tip0_mm\tp_tip1_mm\tp_lean0_deg\tp_lean1_deg\tp_com_line_mm\tp_moment\tp_occluded\tp_occl_frac\tp_class\tp_occ_height_mm\tp_com_arm_mm\tp_side\tp_lift";

impl PadPrediction {
    /// Whether either pad touches on its tip row ([`TIP_ROW_M`]).
    pub fn tip_row(&self) -> bool {
        self.pads
            .iter()
            .any(|p| p.found && p.from_tip_m < TIP_ROW_M)
    }

    /// Whether either pad's contact normal leans past the friction angle.
    pub fn slope(&self) -> bool {
        self.pads
            .iter()
            .any(|p| p.found && p.lean_rad > self.friction_angle_rad)
    }

    /// Whether the object is pinned: an occluded end whose occluder lies on the object (its seen
    /// surface at most [`PIN_MAX_M`] above the solid's top, or not seen), at least
    /// [`SIDE_PIN_MIN_POINTS`] occluder points resting on its side ([`side_resting`]), or at
    /// least [`super::lift::LIFT_PIN_MIN_POINTS`] seen points over it along gravity, in the
    /// lift's way ([`super::lift::lift_path`]).
    pub fn pinned(&self) -> bool {
        (self.occluded_ends > 0
            && (self.occluder_height_m.is_nan() || self.occluder_height_m <= PIN_MAX_M))
            || self.side_resting >= SIDE_PIN_MIN_POINTS
            || self.lift_blocked >= super::lift::LIFT_PIN_MIN_POINTS
    }

    /// The prediction with [`PadPrediction::lift_blocked`] (from [`super::lift::lift_path`],
    /// once per object).
    pub fn with_lift_pin(mut self, blocked: usize) -> Self {
        self.lift_blocked = blocked;
        self
    }

    /// The prediction with [`PadPrediction::side_resting`] (from [`side_resting`], once per
    /// object).
    pub fn with_side_pin(mut self, resting: usize) -> Self {
        self.side_resting = resting;
        self
    }

    /// Whether both pads meet the solid.
    pub fn both_touch(&self) -> bool {
        self.pads.iter().all(|p| p.found)
    }

    /// Why the grasp is predicted to drop, the first of [`Drop`]'s reasons that applies; `None`
    /// when it is predicted to hold.
    pub fn drop(&self) -> Option<Drop> {
        self.drop_with(true)
    }

    fn drop_with(&self, slope_test: bool) -> Option<Drop> {
        if slope_test && (!self.both_touch() || self.slope()) {
            Some(Drop::Slope)
        } else if self.pinned() {
            Some(Drop::Pinned)
        } else if self.com_off() {
            Some(Drop::ComOff)
        } else {
            None
        }
    }

    /// Whether the weight turns the object in the pads (or a pad meets nothing): the centre of
    /// mass lies more than [`COM_OFF_M`] from the contact line. (A band that kept 40–50 mm with
    /// a lever arm under gravity ([`PadPrediction::com_arm_m`]) of at most 30 mm was fitted on 3
    /// top-1s of the fit seeds; on the held-out seeds 9973 and 9996 it admitted 4 grasps and all
    /// 4 dropped, so it is out: README, Grasps that hold.)
    ///
    /// With an occluded end, a centre of mass the hidden part allows must lie within
    /// [`COM_OFF_M`] too ([`PadPrediction::com_hidden_line_m`]): the true one lies between.
    pub fn com_off(&self) -> bool {
        self.com_line_m.is_nan()
            || self.com_line_m > COM_OFF_M
            || self.com_hidden_line_m > COM_OFF_M
    }

    /// The prediction with [`PadPrediction::com_hidden_line_m`] for a hand pose (camera ← hand)
    /// and the centres of mass the hidden ends allow (camera frame; from
    /// [`super::unseen::possible_centres_of_mass`], once per object).
    pub fn with_hidden_com(mut self, hand: &Isometry3<f64>, coms: &[Point3<f64>]) -> Self {
        self.com_hidden_line_m = f64::NAN;
        if self.both_touch() && !coms.is_empty() {
            let a = hand * self.pads[0].point_hand_m;
            let b = hand * self.pads[1].point_hand_m;
            self.com_hidden_line_m = coms
                .iter()
                .map(|g| line_distance(&a, &b, g))
                .fold(0.0, f64::max);
        }
        self
    }

    /// The prediction with [`PadPrediction::com_arm_m`] for a hand pose (camera ← hand), the
    /// measured centre of mass and gravity (camera frame).
    pub fn with_gravity(
        mut self,
        hand: &Isometry3<f64>,
        com: &Point3<f64>,
        gravity: &Unit<Vector3<f64>>,
    ) -> Self {
        self.com_arm_m = f64::NAN;
        if self.both_touch() {
            let a = hand * self.pads[0].point_hand_m;
            let b = hand * self.pads[1].point_hand_m;
            if let Some(u) = Unit::try_new(b - a, 1e-9) {
                self.com_arm_m = (com - a).cross(gravity).dot(&u).abs();
            }
        }
        self
    }

    /// [`PadPrediction::drop`] for a grasp of `section` on a solid measured as `shape`: on a
    /// ball, the slope test is left to the grasps through its centre ([`Section::Circle`]),
    /// since a standing can or bottle seen along its axis is measured as a ball (its round
    /// silhouette) and its grasps from the observed surface close on its rim, where the ball
    /// would put a slope.
    pub fn drop_for(&self, section: Section, shape: ShapeModel) -> Option<Drop> {
        self.drop_with(shape != ShapeModel::Sphere || section == Section::Circle)
    }

    /// The predicted class, in the judge's words: `miss` (a pad meets nothing), `tip_or_slope`,
    /// `pinned`, `com_off` ([`PadPrediction::com_off`]), or `ok`.
    pub fn class(&self) -> &'static str {
        if !self.both_touch() {
            "miss"
        } else if self.tip_row() || self.slope() {
            "tip_or_slope"
        } else if self.pinned() {
            "pinned"
        } else if self.com_off() {
            "com_off"
        } else {
            "ok"
        }
    }

    /// The prediction as the tab-separated columns of [`PREDICTION_HEADER`].
    pub fn row(&self) -> String {
        let p = &self.pads;
        format!(
            "{}\t{:.1}\t{:.1}\t{:.1}\t{:.1}\t{:.1}\t{:.3}\t{}\t{:.3}\t{}\t{:.1}\t{:.1}\t{}\t{}",
            u8::from(self.both_touch()),
            p[0].from_tip_m * 1e3,
            p[1].from_tip_m * 1e3,
            p[0].lean_rad.to_degrees(),
            p[1].lean_rad.to_degrees(),
            self.com_line_m * 1e3,
            self.moment_ratio,
            self.occluded_ends,
            self.occluded_outline,
            self.class(),
            self.occluder_height_m * 1e3,
            self.com_arm_m * 1e3,
            self.side_resting,
            self.lift_blocked
        )
    }
}

/// Where the pads of `hand` (camera ← hand) pre-shaped to `opening_m` first meet `solid`
/// (see the module docs).
pub fn pad_contacts(
    solid: &MeasuredSolid,
    gripper: &Gripper,
    hand: &Isometry3<f64>,
    opening_m: f64,
) -> [PadContact; 2] {
    let inv = hand.inverse();
    let pts: Vec<(Point3<f64>, Vector3<f64>)> = solid
        .points
        .iter()
        .zip(&solid.normals)
        .map(|(p, n)| (inv * p, inv.rotation * n))
        .collect();
    let [pw, ph] = gripper.pad_size_m;
    let centres = gripper.pad_centres_at(opening_m);
    centres.map(|c| {
        // The pad closes towards the hand's y = 0 plane: from +y downwards or from −y upwards.
        let s = if c.y >= 0.0 { 1.0 } else { -1.0 };
        let inside = |q: &Point3<f64>| {
            (q.x - c.x).abs() <= pw / 2.0 && (q.z - c.z).abs() <= ph / 2.0 && s * q.y <= s * c.y
        };
        let Some(best) = pts
            .iter()
            .filter(|(q, _)| inside(q))
            .map(|(q, _)| s * q.y)
            .reduce(f64::max)
        else {
            return PadContact::default();
        };
        // The contact patch: the samples within PATCH_DEPTH_M of the first contact. Its distance
        // from the tip is that of its sample farthest from it (a face flat on the pad reaches
        // its centre; a slope met by the tip row stays within the last millimetre).
        let (mut n_sum, mut p_sum, mut k) = (Vector3::zeros(), Vector3::zeros(), 0.0);
        let mut from_tip = 0.0f64;
        for (q, n) in pts.iter().filter(|(q, _)| inside(q)) {
            if s * q.y >= best - PATCH_DEPTH_M {
                n_sum += n;
                p_sum += q.coords;
                k += 1.0;
                from_tip = from_tip.max(c.z + ph / 2.0 - q.z);
            }
        }
        let n = n_sum / k;
        let lean = if n.norm() > 1e-9 {
            (n.normalize().y * s).clamp(-1.0, 1.0).acos()
        } else {
            std::f64::consts::FRAC_PI_2
        };
        PadContact {
            found: true,
            from_tip_m: from_tip.min(ph),
            lean_rad: lean,
            point_hand_m: Point3::from(p_sum / k),
        }
    })
}

/// The prediction for a placed grasp (see the module docs): its clearance (`Grasp::clearance`:
/// the hand pose and pre-shape), on the profile it was planned from and the frame's depth and
/// camera (μ and the density from `opts`).
pub fn predict(
    profile: &Profile,
    depth: &DepthMap,
    camera: &Camera,
    gripper: &Gripper,
    clearance: &Clearance,
    opts: &ScoreOptions,
) -> PadPrediction {
    let solid = MeasuredSolid::from_profile(profile);
    let occluded = occluded_outline(profile, depth);
    predict_on(
        &solid,
        profile,
        occluded,
        lowest_occluder(profile, depth, camera),
        gripper,
        &clearance.hand,
        clearance.opening_m,
        opts,
    )
}

/// [`predict`] on a solid already sampled, for a hand pose and pre-shape, with the profile's
/// [`occluded_outline`] and [`lowest_occluder`].
#[allow(clippy::too_many_arguments)]
pub fn predict_on(
    solid: &MeasuredSolid,
    profile: &Profile,
    occluded_outline: f64,
    occluder_height_m: f64,
    gripper: &Gripper,
    hand: &Isometry3<f64>,
    opening_m: f64,
    opts: &ScoreOptions,
) -> PadPrediction {
    let mu = opts.mu;
    let pads = pad_contacts(solid, gripper, hand, opening_m);
    let com_line_m = if pads.iter().all(|p| p.found) {
        let g = hand.inverse() * profile.centroid();
        line_distance(&pads[0].point_hand_m, &pads[1].point_hand_m, &g)
    } else {
        f64::NAN
    };
    let mass = profile.volume_m3 * opts.density_kg_m3;
    let tau_f = 2.0 * mu * gripper.max_force_n * gripper.pad_size_m[0] / 4.0;
    PadPrediction {
        pads,
        com_line_m,
        com_arm_m: f64::NAN,
        com_hidden_line_m: f64::NAN,
        moment_ratio: mass * 9.81 * com_line_m / tau_f.max(1e-12),
        occluded_ends: profile
            .ends
            .iter()
            .filter(|e| e.state == EndState::Occluded)
            .count(),
        occluder_height_m,
        occluded_outline,
        side_resting: 0,
        lift_blocked: 0,
        friction_angle_rad: mu.atan(),
    }
}

/// The distance from `g` to the line through `a` and `b` (to `a` when they coincide), metres.
fn line_distance(a: &Point3<f64>, b: &Point3<f64>, g: &Point3<f64>) -> f64 {
    let d = b - a;
    let w = g - a;
    if d.norm() < 1e-9 {
        w.norm()
    } else {
        let u = d.normalize();
        (w - u * u.dot(&w)).norm()
    }
}

/// The lowest of [`occluder_heights`], metres: NaN without an occluded end or when one of them
/// shows no depth beyond its tip (an unseen occluder may lie on the object).
pub fn lowest_occluder(profile: &Profile, depth: &DepthMap, camera: &Camera) -> f64 {
    let h = occluder_heights(profile, depth, camera);
    if h.is_empty() || h.iter().any(|v| v.is_nan()) {
        f64::NAN
    } else {
        h.into_iter().fold(f64::INFINITY, f64::min)
    }
}

/// For each occluded end of a profile, how far the surface just beyond its tip lies nearer the
/// camera than the measured solid's top there, metres (NaN where no depth is seen beyond it).
///
/// The end's measured point (where the axis ends) and the radius of the nearest valid section
/// give the solid's top at the end, the point nearest the camera along the ray through it; the
/// occluder's surface is the median depth 2–8 px beyond the silhouette tip along the axis's
/// image direction, on 5 lines 1 px apart across it. The judge's neighbours are fixed, so an
/// occluder pins the object only when it lies on it: its underside is then at the solid's top,
/// and its seen surface no farther above it than the occluder is thick.
pub fn occluder_heights(profile: &Profile, depth: &DepthMap, camera: &Camera) -> Vec<f64> {
    let secs: Vec<(Point3<f64>, f64)> = profile
        .valid_segments()
        .filter_map(|sg| Some((sg.midpoint()?, sg.diameter_m?)))
        .filter(|(c, d)| c.coords.iter().all(|v| v.is_finite()) && d.is_finite())
        .collect();
    profile
        .ends
        .iter()
        .filter(|e| e.state == EndState::Occluded)
        .map(|e| {
            let p = Point3::from(e.point_m);
            let Some((c, d)) = secs
                .iter()
                .min_by(|a, b| (a.0 - p).norm().total_cmp(&(b.0 - p).norm()))
            else {
                return f64::NAN;
            };
            let r = d / 2.0;
            let top = p - p.coords.normalize() * r;
            // The axis's outward direction at the end, in the image.
            let out = p - c;
            let (Some(a), Some(b)) = (
                camera.project(&p),
                camera.project(&(p + out.normalize() * 0.01)),
            ) else {
                return f64::NAN;
            };
            let dir = b - a;
            if !(out.norm() > 1e-6 && dir.norm() > 1e-6) {
                return f64::NAN;
            }
            let dir = dir.normalize();
            let across = nalgebra::Vector2::new(-dir.y, dir.x);
            let mut zs: Vec<f64> = Vec::new();
            for l in -2..=2 {
                for k in 2..=8 {
                    let q = nalgebra::Point2::new(e.tip_px[0], e.tip_px[1])
                        + dir * f64::from(k)
                        + across * f64::from(l);
                    if let Some(z) = depth.get_nearest(q.x, q.y) {
                        zs.push(f64::from(z));
                    }
                }
            }
            if zs.is_empty() {
                return f64::NAN;
            }
            zs.sort_by(f64::total_cmp);
            top.z - zs[zs.len() / 2]
        })
        .collect()
}

/// How far from a pad's predicted contact the depth map's points may lie and count for the
/// local plane fit of [`surface_leans`], metres: 4 mm, a little under half the Franka's pad
/// height, the patch a pad presses on.
pub const PLANE_RADIUS_M: f64 = 0.004;

/// The fewest depth points a local plane fit needs.
pub const PLANE_MIN_POINTS: usize = 8;

/// Each pad's lean from the observed depth surface: the normal of the plane fitted (least
/// squares) to the depth map's points within [`PLANE_RADIUS_M`] of the pad's predicted contact
/// (`pads`, hand frame; the hand pose `hand`, camera ← hand), turned to face the pad, against
/// the pad's closing axis. NaN for a pad that meets nothing, or where fewer than
/// [`PLANE_MIN_POINTS`] depth points lie that near (the contact on the hidden side).
///
/// A measurement (`hold_study -- girth` prints it), not a gate: on the fit seeds it saw 8 of
/// the 28 pad contacts of the 14 surface grasps the solid's slope test refused (the others lie
/// on the hidden side), and put 7 of them on the same side of `atan μ` as the solid; used in
/// place of the solid's lean where it sees the contact, the planner kept one more object on the
/// fit seeds, and it dropped (README, "Grasps that hold").
pub fn surface_leans(
    depth: &DepthMap,
    camera: &Camera,
    hand: &Isometry3<f64>,
    pads: &[PadContact; 2],
) -> [f64; 2] {
    let mut out = [f64::NAN; 2];
    for (i, pad) in pads.iter().enumerate() {
        if !pad.found {
            continue;
        }
        let c = hand * pad.point_hand_m;
        let Some(px) = camera.project(&c) else {
            continue;
        };
        let r_px = (camera.fx * PLANE_RADIUS_M / c.z.max(1e-3)).ceil() as i64 + 1;
        let mut pts: Vec<Point3<f64>> = Vec::new();
        let (u0, v0) = (px.x.round() as i64, px.y.round() as i64);
        for v in v0 - r_px..=v0 + r_px {
            for u in u0 - r_px..=u0 + r_px {
                let Some(z) = depth.get(u, v) else {
                    continue;
                };
                let Some(p) =
                    camera.back_project(nalgebra::Point2::new(u as f64, v as f64), f64::from(z))
                else {
                    continue;
                };
                if (p - c).norm() <= PLANE_RADIUS_M {
                    pts.push(p);
                }
            }
        }
        if pts.len() < PLANE_MIN_POINTS {
            continue;
        }
        let n = pts.len() as f64;
        let mean = pts.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
        let mut cov = nalgebra::Matrix3::zeros();
        for p in &pts {
            let d = p.coords - mean;
            cov += d * d.transpose();
        }
        let eig = nalgebra::SymmetricEigen::new(cov);
        let k = (0..3)
            .min_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]))
            .unwrap_or(0);
        let normal = hand.inverse().rotation * eig.eigenvectors.column(k).into_owned();
        // The plane's normal either way: the pad touches the side that faces it.
        out[i] = normal.y.abs().clamp(0.0, 1.0).acos();
    }
    out
}

/// An occluder point beside the object's outline ([`side_occluders`]): where the depth just
/// outside the mask jumps towards the camera, the occluder's seen surface there, against the
/// measured solid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SideOccluder {
    /// How far its projection along gravity lies inside the measured solid's footprint (the
    /// convex hull of the solid's samples projected along gravity), metres; negative outside.
    pub inside_m: f64,
    /// Its height above the measured solid's top (along −gravity), metres.
    pub above_top_m: f64,
    /// Its height above the solid's highest sample within [`SURFACE_RADIUS_M`] of it across
    /// gravity, metres (NaN where no sample is that near, or where the point lies outside the
    /// footprint or too high to rest on the solid anyway): below 0 the occluder lies under the
    /// solid's overhang, not on it.
    pub above_surface_m: f64,
}

/// The radius across gravity within which [`SideOccluder::above_surface_m`] takes the solid's
/// highest sample, metres: 5 mm.
pub const SURFACE_RADIUS_M: f64 = 0.005;

/// How far inside the measured solid's footprint an occluder point must project to be taken to
/// rest on the solid, metres (negative: the footprint grown). A neighbour standing against the
/// object's side projects at the footprint's edge (the occluder's point is taken 3.5 px
/// beyond the outline, nearer the camera than the object's silhouette, so up to a few
/// millimetres over the edge); one lying on it reaches over the solid. Fitted on the fit seeds
/// (README, "Grasps that hold").
pub const SIDE_INSIDE_M: f64 = 0.002;

/// How far above the measured solid's top an occluder point may lie and still be taken to rest
/// on it, metres: 30 mm. Fitted on the fit seeds (README, "Grasps that hold"): at 50 mm (the
/// end's [`PIN_MAX_M`]) a banana of 9992 that held reads pinned, its neighbour seen 48 mm above
/// it; none of the pinned drops' resting points lies more than 14 mm above.
pub const SIDE_ABOVE_MAX_M: f64 = 0.030;

/// How far below the solid's surface there an occluder point may lie and still be taken to rest
/// on it (the depth's noise), metres.
pub const SIDE_BELOW_M: f64 = 0.003;

/// The fewest resting occluder points ([`side_resting`]) that pin the object along its side.
pub const SIDE_PIN_MIN_POINTS: usize = 5;

/// The most samples of the solid the footprint is built from (a stride over them).
const FOOTPRINT_SAMPLES: usize = 3000;

/// The occluders along the object's outline (see [`SideOccluder`]): walking the outline in 1 px
/// steps, the object's nearest depth 2–5 px inside along the inward normal against the median
/// depth 2–5 px outside; a jump of more than `max(5 mm, 1 %)` towards the camera (as
/// [`occluded_outline`]) is an occluder, whose point is the outside median depth back-projected
/// 3.5 px outside. Points projecting more than 15 mm outside the footprint are left out (they
/// cannot rest on the solid). Empty without a solid or a gravity to project along.
pub fn side_occluders(
    profile: &Profile,
    solid: &MeasuredSolid,
    depth: &DepthMap,
    camera: &Camera,
    gravity: &Unit<Vector3<f64>>,
) -> Vec<SideOccluder> {
    let poly = &profile.outline_px;
    let n = poly.len();
    if n < 3 || solid.points.is_empty() {
        return Vec::new();
    }
    let g = gravity.into_inner();
    let (e1, e2) = crate::math::across(&g);
    let flat = |p: &Point3<f64>| nalgebra::Point2::new(p.coords.dot(&e1), p.coords.dot(&e2));
    let height = |p: &Point3<f64>| -p.coords.dot(&g);
    let stride = (solid.points.len() / FOOTPRINT_SAMPLES).max(1);
    let samples: Vec<(nalgebra::Point2<f64>, f64)> = solid
        .points
        .iter()
        .step_by(stride)
        .map(|p| (flat(p), height(p)))
        .collect();
    let top = solid
        .points
        .iter()
        .map(height)
        .fold(f64::NEG_INFINITY, f64::max);
    let hull = convex_hull(samples.iter().map(|s| s.0).collect());
    if hull.len() < 3 {
        return Vec::new();
    }
    let sign = outward_sign(poly);
    let mut out = Vec::new();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let t = [b[0] - a[0], b[1] - a[1]];
        let len = t[0].hypot(t[1]);
        if len < 1e-9 {
            continue;
        }
        let o = [sign * t[1] / len, -sign * t[0] / len];
        let steps = len.ceil() as usize;
        for s in 0..steps {
            let f = s as f64 / steps as f64;
            let p = [a[0] + t[0] * f, a[1] + t[1] * f];
            let Some(jump) = outline_jump(depth, p, o) else {
                continue;
            };
            if !jump.towards_camera() {
                continue;
            }
            let z_out = jump.outside_m;
            let Some(q) = camera.back_project(
                nalgebra::Point2::new(p[0] + o[0] * 3.5, p[1] + o[1] * 3.5),
                z_out,
            ) else {
                continue;
            };
            let fq = flat(&q);
            let inside_m = hull_depth(&hull, &fq);
            if inside_m < -0.015 {
                continue;
            }
            let hq = height(&q);
            // The surface there only where the point could rest (the search is the costly part).
            let local = if inside_m >= SIDE_INSIDE_M && hq - top <= SIDE_ABOVE_MAX_M {
                samples
                    .iter()
                    .filter(|(s, _)| (s - fq).norm() <= SURFACE_RADIUS_M)
                    .map(|s| s.1)
                    .fold(f64::NEG_INFINITY, f64::max)
            } else {
                f64::NAN
            };
            out.push(SideOccluder {
                inside_m,
                above_top_m: hq - top,
                above_surface_m: if local.is_finite() {
                    hq - local
                } else {
                    f64::NAN
                },
            });
        }
    }
    out
}

/// Whether an occluder point rests on the solid: it projects at least [`SIDE_INSIDE_M`] inside
/// the footprint, at most [`SIDE_ABOVE_MAX_M`] above the solid's top, and not under its overhang
/// (at most [`SIDE_BELOW_M`] below the surface there).
pub fn rests_on(o: &SideOccluder) -> bool {
    o.inside_m >= SIDE_INSIDE_M
        && o.above_top_m <= SIDE_ABOVE_MAX_M
        && (o.above_surface_m.is_nan() || o.above_surface_m >= -SIDE_BELOW_M)
}

/// How many of [`side_occluders`] rest on the solid ([`rests_on`]): with at least
/// [`SIDE_PIN_MIN_POINTS`] of them a neighbour lies over the object's side (or leans on it),
/// and the lift pulls it against that neighbour as against one over an occluded end.
pub fn side_resting(
    profile: &Profile,
    solid: &MeasuredSolid,
    depth: &DepthMap,
    camera: &Camera,
    gravity: &Unit<Vector3<f64>>,
) -> usize {
    side_occluders(profile, solid, depth, camera, gravity)
        .iter()
        .filter(|o| rests_on(o))
        .count()
}
