//! The stability model of *Measure Anything* (eq. 1, section III-F), computed in metres.
//!
//! ```text
//! S = w1 (1 − d̂) + w2 (1 − p̂) + w3 cond
//! d̂    = width / gripper max opening                               ∈ [0, 1]
//! p̂    = dist(grasp line, centre of mass) / (object length / 2)     clamped to [0, 1]
//! cond = 1 at a form-closure waist (below), else 0
//! ```
//!
//! The centre of mass is [`Profile::centroid_m`], the centre of the frustum-stack volume (uniform
//! density), not the 2D mask centroid; the grasp line is the line through the two contacts.
//!
//! **Form closure** (Bicchi 1995): a segment is a *waist* when its diameter (after a 3-point
//! median, which removes single-sample noise) is a local minimum and the profile rises on both
//! sides to maxima at least [`ScoreOptions::waist_min_drop`] (relative) and
//! [`ScoreOptions::waist_min_drop_m`] (absolute) above it; the maxima are the largest diameters
//! on each side. The ends never qualify (there is no maximum beyond them). Defaults 8 % and 2 mm.
//! *Absolute*: a diameter is read from two silhouette ends, each placed to about ±0.5 px, i.e.
//! ±0.4 mm at 0.7 m with a 900 px lens, so a diameter scatters by σ ≈ 0.5 mm and a dip of 2 mm
//! is 4σ: noise on a straight cylinder does not make waists (the 3-point median removes lone
//! dips besides). It is also about the compression of a rubber pad, the depth a groove needs for
//! the pad to seat in it. *Relative*: the cross-section fit is within 0.7 % on analytic shapes;
//! 8 % keeps gentle bulges of big objects (a bottle's 3 mm label seam on 90 mm) from counting,
//! since a groove that shallow relative to the object resists little axial load.
//!
//! **Gates** applied before scoring, each counted in [`Rejected`]: widths above the gripper's
//! maximum opening (`too_wide`) or below its minimum (`too_narrow`); the friction cone (two-contact
//! antipodal test): the grasp line must lie within `atan μ` of both inward normals (`friction`).
//!
//! **Default weights** `w = (0.2, 0.5, 0.3)` on (width, CoG, form closure), summing to 1 so
//! `S ∈ [0, 1]`. The CoG term weighs most because the offset `p` sets the gravity torque
//! `m g p` that pad friction must resist about the closing axis — the usual way a pinch grasp of
//! an elongated object fails; a waist resists the axial slip directly, worth 0.6 of a half-length
//! of CoG offset; the width matters least (a narrower grip leaves opening margin and a shorter
//! lever for the pads). The proportions follow the paper's code (0.8 distance, 0.2 width, +0.5
//! minima ≈ 0.53 : 0.13 : 0.33).
//!
//! [`Ranker::Paper`] reproduces the reference code in pixel units for comparison.

use nalgebra::{Point2, Unit, Vector3};
use serde::{Deserialize, Serialize};

use super::candidate::{Candidate, Section};
use crate::gripper::Gripper;
use crate::measure::Profile;

/// Which ranking to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Ranker {
    /// Eq. 1 in metres with the 3D centre of mass, form-closure depth test and friction gate.
    #[default]
    Girth,
    /// The reference code of *Measure Anything* (`MeasureGrasp.grasp_stability_score`), in pixels:
    /// `S = 0.8 (1 − p̂) + 0.2 (1 − d̂) + 0.5 [local minimum]`, where `p̂` is the mean distance of
    /// the two endpoints to the 2D mask centroid and `d̂` the segment's pixel length, both min–max
    /// normalised over the segments; a local minimum is the smallest length within ±5·stride
    /// segments; the first and last 10 % of segments are excluded; picks are at least 5·stride px
    /// apart (midpoints in the image). `stride` is the median skeleton spacing of the segments.
    Paper,
}

/// Options of the scorer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScoreOptions {
    /// The ranking.
    pub ranker: Ranker,
    /// `[w1 width, w2 CoG, w3 form closure]` (default `[0.2, 0.5, 0.3]`; see the module docs).
    pub weights: [f64; 3],
    /// Friction coefficient of the pads on the object (default 0.5).
    pub mu: f64,
    /// How many grasps to keep (default 7).
    pub top_k: usize,
    /// Minimum separation along the object's axis between kept grasps, metres; `None` (default)
    /// uses the gripper's pad width: grasps closer than that would seat the pads on the same
    /// stretch of the object, so they are not alternatives.
    pub min_separation_m: Option<f64>,
    /// Minimum relative drop of a waist below its neighbouring maxima (default 0.08).
    pub waist_min_drop: f64,
    /// Minimum absolute drop of a waist, metres (default 0.002).
    pub waist_min_drop_m: f64,
    /// Density assumed for the measured volume in the torque term, kg/m³ (default 600: the
    /// generated objects span about 110 (a cereal box) to 920 (a full can); the term is a log
    /// ratio, so a factor of 2 moves it by 0.7 of its ±3 range's 6).
    #[serde(default = "default_density")]
    pub density_kg_m3: f64,
    /// The hold model's `[bias, weights…]` over [`Terms::features`] (see
    /// [`hold_probability`]); fitted with the hold test on generated scenes (README, "Grasps").
    #[serde(default = "default_hold_weights")]
    pub hold_weights: [f64; 10],
    /// Grasps whose predicted hold probability is below this are not returned (counted as
    /// `low_score`): "no grasp" rather than one that drops. Default 0 (every collision-free
    /// grasp, ranked by the probability); [`MIN_SCORE`] is the threshold fitted with the weights,
    /// not the default because on held-out scenes it kept 6 of 145 objects and 3 of them held
    /// (README, "Grasps").
    #[serde(default = "default_min_score")]
    pub min_score: f64,
    /// Girth ranker: refuse a collision-free grasp that [`super::pads::predict`] says will drop
    /// (a pad on a slope past `atan μ` or meeting nothing, an occluded end, the centre of mass
    /// far off the contact line) and try the next candidate; counted in [`Rejected::slope`],
    /// [`Rejected::pinned`] and [`Rejected::com_off`]. Default on.
    #[serde(default = "default_pad_gates")]
    pub pad_gates: bool,
    /// With the pad gates: an object with an occluded end may continue unseen under the occluder
    /// ([`super::unseen`]), and the centre of mass that allows must lie within
    /// [`super::pads::COM_OFF_M`] of the contact line too ([`Rejected::com_off`]). Default on.
    #[serde(default = "default_pad_gates")]
    pub hidden_com: bool,
    /// With the pad gates: an object that seen points outside it lie over along gravity, in
    /// the lift's way ([`super::lift::lift_path`]), is pinned ([`Rejected::pinned`]). Default
    /// on.
    #[serde(default = "default_pad_gates")]
    pub lift_path: bool,
}

/// The pad gates' default (on), also the default of `config.pad_gates` in eval and clear JSON
/// written before the option existed.
pub(crate) fn default_pad_gates() -> bool {
    true
}

fn default_density() -> f64 {
    600.0
}

/// `[bias, width, cog, form_closure, friction, torque, pad_overlap, clearance, tilt, surface]`,
/// fitted by `scripts/fit_hold.py` (L2 logistic regression) on the hold-test verdicts of every
/// kept grasp of the scenes of seeds 5000–5049 (`examples/grasp_study.rs --all --csv`; 212
/// grasps, 77 held). The torque ratio weighs most, then CoG, friction margin and clearance; a
/// tilted approach holds less. Form closure got no weight: no waist grasp was kept in those
/// scenes, so the data say nothing about it (it is 0 here, not evidence against it).
pub const HOLD_WEIGHTS: [f64; 10] = [
    -3.05, 0.141, 0.823, 0.0, 0.828, 2.38, -0.43, 0.905, -1.54, -0.438,
];

/// The threshold fitted with [`HOLD_WEIGHTS`]: the lowest predicted probability above which at
/// least 85 % of the fit grasps held (15 of 212 fit grasps pass it, 13 held).
pub const MIN_SCORE: f64 = 0.641;

fn default_hold_weights() -> [f64; 10] {
    HOLD_WEIGHTS
}

fn default_min_score() -> f64 {
    0.0
}

impl Default for ScoreOptions {
    fn default() -> Self {
        Self {
            ranker: Ranker::Girth,
            weights: [0.2, 0.5, 0.3],
            mu: 0.5,
            top_k: 7,
            min_separation_m: None,
            waist_min_drop: 0.08,
            waist_min_drop_m: 0.002,
            density_kg_m3: default_density(),
            hold_weights: HOLD_WEIGHTS,
            min_score: default_min_score(),
            pad_gates: default_pad_gates(),
            hidden_com: default_pad_gates(),
            lift_path: default_pad_gates(),
        }
    }
}

/// The terms of a score (each in `[0, 1]`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Terms {
    /// `1 − d̂`.
    pub width: f64,
    /// `1 − p̂`.
    pub cog: f64,
    /// `cond`: 1 at a waist (local minimum of a concave stretch).
    pub form_closure: f64,
    /// Friction margin `1 − θ / atan μ`, `θ` the larger angle between the grasp line and an
    /// inward normal; > 0 passes the cone test.
    pub friction: f64,
    /// `ln(τ_f / τ_g)` clamped to `[−3, 3]`: the friction torque the two pads can resist about
    /// the closing line, `τ_f = 2 μ F r_c` (`F` the grip force, `r_c` = a quarter of the pad
    /// width, the mean lever of a line contact across the pad), against the weight's moment
    /// about it, `τ_g = m g d` (`d` the distance from the centre of mass to the contact line, `m`
    /// the measured volume × [`ScoreOptions::density_kg_m3`]). > 0: the pads can resist.
    #[serde(default)]
    pub torque: f64,
    /// How far inside the pads the contact line lies, as a fraction of the pad's half height
    /// (1 at the pad centre, 0 at its edge); 1 before the collision check places the hand.
    #[serde(default)]
    pub pad_overlap: f64,
    /// The hand's clearance to the scene other than the target over the approach, as a fraction
    /// of 10 mm (capped at 1); 1 before the collision check.
    #[serde(default)]
    pub clearance: f64,
    /// The approach's tilt from the camera ray, as a fraction of 90°; 0 before the check.
    #[serde(default)]
    pub tilt: f64,
    /// 1 for a grasp from the observed surface ([`Section::Surface`] or [`Section::Box`]), 0 for a
    /// profile circle.
    #[serde(default)]
    pub surface: f64,
}

impl Terms {
    /// The features of the hold model, in [`HOLD_FEATURES`] order.
    pub fn features(&self) -> [f64; 9] {
        [
            self.width,
            self.cog,
            self.form_closure,
            self.friction,
            self.torque / 3.0,
            self.pad_overlap,
            self.clearance,
            self.tilt,
            self.surface,
        ]
    }
}

/// The names of [`Terms::features`].
pub const HOLD_FEATURES: [&str; 9] = [
    "width",
    "cog",
    "form_closure",
    "friction",
    "torque",
    "pad_overlap",
    "clearance",
    "tilt",
    "surface",
];

/// The hold model: `P(hold) = σ(b + Σ wᵢ fᵢ)` over [`Terms::features`], `weights = [b, w…]`.
pub fn hold_probability(terms: &Terms, weights: &[f64; 10]) -> f64 {
    let z = weights[0]
        + terms
            .features()
            .iter()
            .zip(&weights[1..])
            .map(|(f, w)| f * w)
            .sum::<f64>();
    1.0 / (1.0 + (-z).exp())
}

/// The torque term of [`Terms::torque`] for a candidate.
pub fn torque_term(
    c: &Candidate,
    profile: &Profile,
    gripper: &Gripper,
    opts: &ScoreOptions,
) -> f64 {
    let d = line_distance(c, &profile.centroid());
    let m = profile.volume_m3 * opts.density_kg_m3;
    let tau_f = 2.0 * opts.mu * gripper.max_force_n * gripper.pad_size_m[0] / 4.0;
    let tau_g = m * 9.81 * d;
    if !(tau_g.is_finite() && tau_f.is_finite()) {
        return 0.0;
    }
    (tau_f.max(1e-12) / tau_g.max(1e-12)).ln().clamp(-3.0, 3.0)
}

/// Candidates rejected, by reason.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Rejected {
    /// Wider than the gripper's maximum opening.
    pub too_wide: usize,
    /// Outside the friction cone.
    pub friction: usize,
    /// No collision-free approach.
    pub collision: usize,
    /// Narrower than the gripper's minimum opening (listed only when non-zero).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub too_narrow: usize,
    /// Collision-free, but predicted to drop: below [`ScoreOptions::min_score`] (listed only
    /// when non-zero).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub low_score: usize,
    /// Collision-free, but a pad is predicted to meet nothing or a slope past `atan μ`
    /// ([`super::pads::Drop::Slope`]; listed only when non-zero).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub slope: usize,
    /// Collision-free, but an end of the object is occluded: something lies over it
    /// ([`super::pads::Drop::Pinned`]; listed only when non-zero).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub pinned: usize,
    /// Collision-free, but the centre of mass lies too far from the contact line
    /// ([`super::pads::Drop::ComOff`]; listed only when non-zero).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub com_off: usize,
}

impl Rejected {
    /// The pad gates' refusals as a suffix for a one-line summary, `""` when there were none:
    /// `", 3 predicted to drop (0 slope, 0 pinned, 3 centre of mass off)"`.
    pub fn pads_summary(&self) -> String {
        let gated = self.slope + self.pinned + self.com_off;
        if gated == 0 {
            return String::new();
        }
        format!(
            ", {gated} predicted to drop ({} slope, {} pinned, {} centre of mass off)",
            self.slope, self.pinned, self.com_off
        )
    }
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// A candidate with its score.
#[derive(Debug, Clone, PartialEq)]
pub struct Scored {
    /// The candidate.
    pub candidate: Candidate,
    /// `S`.
    pub score: f64,
    /// Its terms.
    pub terms: Terms,
    /// Where it may be picked: the ranker's exclusion (paper: first/last 10 %) is `false`.
    pub eligible: bool,
    /// Position for the separation rule: metres along the axis (girth) or the image midpoint (paper).
    pub separation_key: [f64; 2],
}

/// Every candidate that passes the gates, best first, and the rejection counts.
#[derive(Debug, Clone, PartialEq)]
pub struct Scoring {
    /// Scored candidates, best first.
    pub ranked: Vec<Scored>,
    /// Rejections so far (`collision` is filled by the collision check).
    pub rejected: Rejected,
    /// The separation distance the ranker uses (metres along the axis, or px for the paper).
    pub min_separation: f64,
}

/// The friction margin `1 − θ / atan μ` of a two-contact grasp (see [`Terms::friction`]).
pub fn friction_margin(c: &Candidate, mu: f64) -> f64 {
    let line = Unit::new_normalize(c.contacts_m[1] - c.contacts_m[0]);
    // Finger 0 pushes along the line 0 → 1 against inward normal −n0; finger 1 the other way.
    let t0 = line.angle(&(-c.normals[0]));
    let t1 = (-line).angle(&(-c.normals[1]));
    // `f64::max` drops a NaN: a side whose angle is not a number must make the margin NaN.
    let worst = if t0.is_nan() || t1.is_nan() {
        f64::NAN
    } else {
        t0.max(t1)
    };
    1.0 - worst / mu.atan()
}

/// Distance from the line through the contacts to a point, metres.
fn line_distance(c: &Candidate, g: &nalgebra::Point3<f64>) -> f64 {
    let d: Vector3<f64> = g - c.centre_m;
    (d - c.closing.into_inner() * c.closing.dot(&d)).norm()
}

/// 3-point median of a sequence (ends kept).
fn median3(x: &[f64]) -> Vec<f64> {
    (0..x.len())
        .map(|i| {
            if i == 0 || i + 1 == x.len() {
                x[i]
            } else {
                let mut w = [x[i - 1], x[i], x[i + 1]];
                w.sort_by(f64::total_cmp);
                w[1]
            }
        })
        .collect()
}

/// Which entries of a diameter sequence are form-closure waists (see the module docs).
pub fn waists(diameters_m: &[f64], min_drop: f64, min_drop_m: f64) -> Vec<bool> {
    let d = median3(diameters_m);
    let raw = diameters_m;
    let n = d.len();
    (0..n)
        .map(|i| {
            // A raw local minimum whose smoothed drop is deep enough: the median flattens a lone
            // dip to its neighbours' level (no drop), a real waist keeps its depth.
            if i == 0 || i + 1 == n || raw[i] > raw[i - 1] || raw[i] > raw[i + 1] {
                return false;
            }
            let left = d[..i].iter().copied().fold(f64::MIN, f64::max);
            let right = d[i + 1..].iter().copied().fold(f64::MIN, f64::max);
            let drop = left.min(right) - d[i];
            drop >= min_drop_m && drop >= min_drop * left.min(right)
        })
        .collect()
}

/// Scores candidates (bottom to top, as [`super::candidate::candidates`] returns them) with the
/// chosen ranker, after the width and friction gates.
pub fn score(
    cands: &[Candidate],
    profile: &Profile,
    gripper: &Gripper,
    opts: &ScoreOptions,
) -> Scoring {
    let mut rejected = Rejected::default();
    let mut pass = Vec::with_capacity(cands.len());
    for (i, c) in cands.iter().enumerate() {
        // Each gate is written so that a NaN fails it: a width or margin that is not a number
        // is no evidence that a grasp holds.
        let margin = friction_margin(c, opts.mu);
        if c.width_m.is_nan() || c.width_m > gripper.max_width_m {
            rejected.too_wide += 1;
        } else if c.width_m < gripper.min_width_m {
            rejected.too_narrow += 1;
        } else if margin.is_nan() || margin < 0.0 {
            rejected.friction += 1;
        } else {
            pass.push(i);
        }
    }
    // Form closure and the paper's terms use the whole profile, not only the gated candidates.
    let (mut ranked, min_separation) = match opts.ranker {
        Ranker::Girth => (
            score_girth(cands, &pass, profile, gripper, opts),
            girth_separation(gripper, opts),
        ),
        Ranker::Paper => score_paper(cands, &pass, profile, opts),
    };
    ranked.sort_by(|a, b| b.score.total_cmp(&a.score));
    Scoring {
        ranked,
        rejected,
        min_separation,
    }
}

fn girth_separation(gripper: &Gripper, opts: &ScoreOptions) -> f64 {
    opts.min_separation_m.unwrap_or(gripper.pad_size_m[0])
}

fn score_girth(
    all: &[Candidate],
    pass: &[usize],
    profile: &Profile,
    gripper: &Gripper,
    opts: &ScoreOptions,
) -> Vec<Scored> {
    // Form closure is read along the profile: the circle sections only, in their order.
    let circles: Vec<usize> = (0..all.len())
        .filter(|&i| all[i].section == Section::Circle)
        .collect();
    let diam: Vec<f64> = circles.iter().map(|&i| all[i].width_m).collect();
    let mut waist = vec![false; all.len()];
    for (k, w) in waists(&diam, opts.waist_min_drop, opts.waist_min_drop_m)
        .into_iter()
        .enumerate()
    {
        waist[circles[k]] = w;
    }
    let g = profile.centroid();
    let half_len = (profile.length_m / 2.0).max(1e-9);
    let [w1, w2, w3] = opts.weights;
    pass.iter()
        .map(|&i| {
            let c = &all[i];
            let d_hat = (c.width_m / gripper.max_width_m).clamp(0.0, 1.0);
            let p = line_distance(c, &g) / half_len;
            // A profile without a finite centre of mass gives no CoG credit.
            let p_hat = if p.is_finite() {
                p.clamp(0.0, 1.0)
            } else {
                1.0
            };
            let cond = if waist[i] { 1.0 } else { 0.0 };
            let terms = Terms {
                width: 1.0 - d_hat,
                cog: 1.0 - p_hat,
                form_closure: cond,
                friction: friction_margin(c, opts.mu),
                torque: torque_term(c, profile, gripper, opts),
                pad_overlap: 1.0,
                clearance: 1.0,
                tilt: 0.0,
                surface: if c.section == Section::Circle {
                    0.0
                } else {
                    1.0
                },
            };
            let _ = (w1, w2, w3);
            Scored {
                candidate: *c,
                score: hold_probability(&terms, &opts.hold_weights),
                terms,
                eligible: true,
                // Surface grasps are alternatives to the profile's, and to each other when
                // their centres are apart (one kept per stretch; the next tried if it collides).
                separation_key: if c.section == Section::Circle {
                    [c.axis_position_m, 0.0]
                } else {
                    [1e3 + c.centre_m.x, c.centre_m.y]
                },
            }
        })
        .collect()
}

/// Area centroid of a polygon (shoelace); the vertex mean when degenerate.
fn polygon_centroid(poly: &[[f64; 2]]) -> Option<Point2<f64>> {
    if poly.is_empty() {
        return None;
    }
    let (mut a, mut cx, mut cy) = (0.0, 0.0, 0.0);
    for i in 0..poly.len() {
        let (p, q) = (poly[i], poly[(i + 1) % poly.len()]);
        let cr = p[0] * q[1] - q[0] * p[1];
        a += cr;
        cx += (p[0] + q[0]) * cr;
        cy += (p[1] + q[1]) * cr;
    }
    if a.abs() < 1e-9 {
        let n = poly.len() as f64;
        return Some(Point2::new(
            poly.iter().map(|p| p[0]).sum::<f64>() / n,
            poly.iter().map(|p| p[1]).sum::<f64>() / n,
        ));
    }
    Some(Point2::new(cx / (3.0 * a), cy / (3.0 * a)))
}

fn score_paper(
    all: &[Candidate],
    pass: &[usize],
    profile: &Profile,
    opts: &ScoreOptions,
) -> (Vec<Scored>, f64) {
    let n = all.len();
    let pt = |p: [f64; 2]| Point2::new(p[0], p[1]);
    // Without an outline, the mean of the segments' midpoints stands in for the mask centroid.
    let centroid = polygon_centroid(&profile.outline_px).unwrap_or_else(|| {
        all.iter().fold(Point2::origin(), |acc: Point2<f64>, c| {
            acc + (pt(c.contacts_px[0]).coords + pt(c.contacts_px[1]).coords)
                / (2.0 * n.max(1) as f64)
        })
    });
    let dist: Vec<f64> = all
        .iter()
        .map(|c| {
            ((pt(c.contacts_px[0]) - centroid).norm() + (pt(c.contacts_px[1]) - centroid).norm())
                / 2.0
        })
        .collect();
    let len: Vec<f64> = all
        .iter()
        .map(|c| (pt(c.contacts_px[0]) - pt(c.contacts_px[1])).norm())
        .collect();
    let norm = |v: &[f64]| -> Vec<f64> {
        let (lo, hi) = v
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), &x| (l.min(x), h.max(x)));
        v.iter()
            .map(|&x| {
                if hi - lo == 0.0 {
                    1.0
                } else {
                    (x - lo) / (hi - lo)
                }
            })
            .collect()
    };
    let (dn, ln) = (norm(&dist), norm(&len));
    // Stride: the median skeleton spacing of consecutive segments, px.
    let by_index = |i: usize| {
        profile
            .segments
            .iter()
            .find(|s| s.index == all[i].segment_index)
    };
    let mut gaps: Vec<f64> = (1..n)
        .filter_map(|i| {
            Some((pt(by_index(i)?.skeleton_px) - pt(by_index(i - 1)?.skeleton_px)).norm())
        })
        .collect();
    gaps.sort_by(f64::total_cmp);
    let stride = gaps.get(gaps.len() / 2).copied().unwrap_or(1.0).max(1.0);
    let window = ((5.0 * stride).round() as usize).max(1);
    let excl = (0.1 * n as f64).ceil() as usize;
    let ranked = pass
        .iter()
        .map(|&i| {
            let c = &all[i];
            let (lo, hi) = (i.saturating_sub(window), (i + window + 1).min(n));
            let is_min = len[lo..hi].iter().all(|&l| len[i] <= l);
            let terms = Terms {
                width: 1.0 - ln[i],
                cog: 1.0 - dn[i],
                form_closure: if is_min { 1.0 } else { 0.0 },
                friction: friction_margin(c, opts.mu),
                ..Terms::default()
            };
            let mid = (pt(c.contacts_px[0]).coords + pt(c.contacts_px[1]).coords) / 2.0;
            Scored {
                candidate: *c,
                score: 0.8 * terms.cog + 0.2 * terms.width + 0.5 * terms.form_closure,
                terms,
                eligible: i >= excl && i + excl < n,
                separation_key: [mid.x, mid.y],
            }
        })
        .collect();
    (ranked, 5.0 * stride)
}

/// The CSV header of [`feature_row`] as `examples/grasp_study.rs` writes it (object and rank
/// first, the verdict last).
pub const FEATURE_HEADER: &str = "object,rank,score,width,cog,form_closure,friction,torque,pad_overlap,clearance,tilt,surface,held";

/// A scored grasp's score and [`Terms::features`] as CSV fields (the columns of
/// [`FEATURE_HEADER`] between `rank` and `held`).
pub fn feature_row(s: &Scored) -> String {
    let f = s.terms.features();
    let mut out = format!("{:.5}", s.score);
    for v in f {
        out.push_str(&format!(",{v:.5}"));
    }
    out
}

/// Greedy top-k: walk `ranked` best first and keep eligible entries at least `min_separation`
/// from every kept one (by [`Scored::separation_key`]) that `accept` says yes to; returns the kept
/// `(index into ranked, accept's value)` and the indices `accept` refused. Stops after `k` kept.
pub fn select<T>(
    ranked: &[Scored],
    k: usize,
    min_separation: f64,
    mut accept: impl FnMut(&Scored) -> Option<T>,
) -> (Vec<(usize, T)>, Vec<usize>) {
    let mut kept: Vec<(usize, T)> = Vec::new();
    let mut refused = Vec::new();
    for (i, s) in ranked.iter().enumerate() {
        if kept.len() >= k {
            break;
        }
        if !s.eligible {
            continue;
        }
        let far = kept.iter().all(|(j, _)| {
            let o = ranked[*j].separation_key;
            (o[0] - s.separation_key[0]).hypot(o[1] - s.separation_key[1]) >= min_separation
        });
        if !far {
            continue;
        }
        match accept(s) {
            Some(t) => kept.push((i, t)),
            None => refused.push(i),
        }
    }
    (kept, refused)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn waist_needs_a_deep_enough_drop_on_both_sides() {
        // 40 mm → 30 mm → 40 mm: 25 % and 10 mm, a waist.
        let d = [0.04, 0.038, 0.034, 0.030, 0.034, 0.038, 0.04];
        assert_eq!(
            waists(&d, 0.08, 0.002),
            vec![false, false, false, true, false, false, false]
        );
        // A 1 mm dip on a 30 mm cylinder is noise.
        let d = [0.030, 0.030, 0.0295, 0.029, 0.0295, 0.030, 0.030];
        assert!(waists(&d, 0.08, 0.002).iter().all(|w| !w));
        // A monotone taper has no waist; its narrow end is excluded.
        let d = [0.02, 0.025, 0.03, 0.035, 0.04];
        assert!(waists(&d, 0.08, 0.002).iter().all(|w| !w));
    }

    proptest::proptest! {
        /// A monotone profile (a taper) has no waist, whatever its values.
        #[test]
        fn monotone_profiles_have_no_waist(mut d in proptest::collection::vec(0.005f64..0.1, 3..40)) {
            d.sort_by(f64::total_cmp);
            proptest::prop_assert!(waists(&d, 0.08, 0.002).iter().all(|w| !w));
            d.reverse();
            proptest::prop_assert!(waists(&d, 0.08, 0.002).iter().all(|w| !w));
        }
    }

    /// A candidate across a 30 mm section at 0.6 m, contacts on ±x, normals outward.
    fn across(width_m: f64, tilt: f64) -> Candidate {
        use crate::grasp::candidate::NormalSource;
        let h = width_m / 2.0;
        let n = |s: f64| Unit::new_normalize(Vector3::new(s, tilt, 0.0));
        Candidate {
            segment_index: 0,
            axis_position_m: 0.0,
            centre_m: nalgebra::Point3::new(0.0, 0.0, 0.6),
            contacts_m: [
                nalgebra::Point3::new(-h, 0.0, 0.6),
                nalgebra::Point3::new(h, 0.0, 0.6),
            ],
            contacts_px: [[600.0, 360.0], [680.0, 360.0]],
            normals: [n(-1.0), n(1.0)],
            normal_sources: [NormalSource::Model; 2],
            closing: Vector3::x_axis(),
            axis: Vector3::y_axis(),
            view: Vector3::z_axis(),
            approach: Vector3::z_axis(),
            width_m,
            section: Section::Circle,
            widest_m: width_m,
        }
    }

    fn empty_profile() -> Profile {
        Profile {
            mode: crate::measure::SkeletonMode::General,
            segments: vec![],
            diameters_m: vec![0.03],
            length_m: 0.1,
            volume_m3: 1e-4,
            centroid_m: [0.0, 0.0, 0.6],
            skeleton_px: vec![],
            outline_px: vec![],
            ends: Vec::new(),
            cuboid: None,
            shape: Default::default(),
        }
    }

    #[test]
    fn a_nan_width_or_margin_fails_its_gate() {
        let g = Gripper::parallel_boxes("t", 0.08, 0.05, 0.02, 0.01, 0.02, 0.02, 70.0);
        let opts = ScoreOptions::default();
        let ok = across(0.03, 0.0);
        assert!(friction_margin(&ok, opts.mu) > 0.99);
        let mut nan_normal = across(0.03, 0.0);
        nan_normal.normals[0] = Unit::new_unchecked(Vector3::new(f64::NAN, 0.0, 0.0));
        assert!(friction_margin(&nan_normal, opts.mu).is_nan());
        let steep = across(0.03, 2.0); // normals 63° off the grasp line: outside atan 0.5
        let s = score(
            &[ok, across(f64::NAN, 0.0), nan_normal, steep],
            &empty_profile(),
            &g,
            &opts,
        );
        assert_eq!(s.ranked.len(), 1, "only the finite, antipodal grasp passes");
        assert_eq!((s.rejected.too_wide, s.rejected.friction), (1, 2));
    }

    #[test]
    fn single_sample_spike_is_removed_by_the_median() {
        let d = [0.04, 0.04, 0.04, 0.02, 0.04, 0.04, 0.04];
        assert!(waists(&d, 0.08, 0.002).iter().all(|w| !w));
    }
}
