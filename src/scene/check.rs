//! Checks of a generated scene against its own truth, run by [`generate`](super::generate())
//! before anything of the scene is written. A scene that fails them is never written.
//!
//! - **inside**: every physics-part vertex of every kept object, at its truth pose, lies within
//!   the box's inner walls and above its inner floor, to [`SettleParams::inside_tol_m`] (2 mm:
//!   contact softness lets a resting body sink by micrometres; a tunnelled object is metres off).
//! - **at rest**: the simulator itself watched the settled pile for
//!   [`SettleParams::watch_time_s`] with every body awake (so gravity and every contact act on
//!   it) and no point moved more than [`SettleParams::max_rest_drift_m`] (5 mm/s × 0.25 s =
//!   1.25 mm; a free fall covers 0.3 m in that time): [`Settled::at_rest`]. Then, independently of
//!   the simulator's state, the kept objects alone are put at their truth poses in a fresh world
//!   and simulated for the same time: no point may move more than [`COLD_REST_LIMIT_M`].
//! - **interpenetration**: the exact contact depth (parry's `contact` query on the physics shapes)
//!   of every pair of objects and of every object against the box's slabs is at most
//!   [`SettleParams::max_penetration_m`] (2 mm).
//! - **labels**: each object's label polygons, rasterised as the CLUBS reader rasterises them,
//!   against its instance mask: IoU ≥ [`MIN_LABEL_IOU`]; an object with pixels has a label, one
//!   without has none, and no label names an object that is not in the truth.

use std::collections::BTreeMap;
use std::fmt;

use image::{ImageBuffer, Luma};
use nalgebra::Isometry3;
use rapier3d::prelude::ColliderHandle;

use super::objects::ObjectModel;
use super::parts::physics_shape;
#[cfg(doc)]
use super::settle::Settled;
use super::settle::{
    SettleParams, deepest_penetration, insert_object, max_displacement_m, new_world,
    object_outside_by_m,
};
use crate::container::BoxSpec;
use crate::io::clubs::{LabelFile, rasterize};
use crate::io::truth::Truth;
use crate::math::pose_from_glam;

/// The farthest any point may move when the kept objects are restarted from their truth poses in
/// a fresh world and simulated for [`SettleParams::watch_time_s`], m (5 mm). A restart is not a
/// continuation: rapier's solver starts without the previous step's impulses, so a resting pile
/// slumps a little before friction has built up. On the 78 settled layouts of the fitting scenes
/// (seeds 7002 and 7004, 20 scenes each, two layouts per scene) the farthest point moved 0.9 mm
/// (median), under 3.3 mm in 90 % and up to 4.8 mm below this limit; three moved 7.5, 8.7 and
/// 37 mm (something sliding or toppling), and a tunnelled or floating object moves metres.
pub const COLD_REST_LIMIT_M: f64 = 0.005;

/// The smallest IoU allowed between an object's rasterised label polygons and its instance
/// mask. The polygons are the exact pixel boundary of the mask, holes and pinches joined by slits
/// along pixel edges, so they rasterise back to it exactly: a property test checks this on random
/// masks (20,000 ran clean), and IoU is exactly 1 on every labelled object of the fitting scenes
/// (seeds 5000–5009) and of the held-out seed 9000 (README, Robustness). 0.999 allows one pixel
/// in a thousand; an object under 1,000 pixels must match exactly. (Before the slits ran along
/// pixel edges, a diagonal slit crossing a pixel centre could fill it: seed 9000's box_2 can_1
/// got IoU 0.9920, 249 pixels against 247, and generation failed.)
pub const MIN_LABEL_IOU: f64 = 0.999;

/// Which check failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Check {
    /// An object outside the box or below its floor.
    Inside,
    /// An object not at rest.
    Rest,
    /// Two objects, or an object and the box, interpenetrating too deep.
    Interpenetration,
    /// A label inconsistent with the instance mask.
    Label,
}

impl fmt::Display for Check {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Check::Inside => "inside-the-box",
            Check::Rest => "at-rest",
            Check::Interpenetration => "interpenetration",
            Check::Label => "label",
        })
    }
}

/// A failed check: the object (its truth label), the check and what was measured.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("object {object}: {check} check failed: {detail}")]
pub struct CheckFailure {
    /// The object's label (`<kind>_<id>`).
    pub object: String,
    /// The check.
    pub check: Check,
    /// What was measured against what limit.
    pub detail: String,
}

/// What the physics checks measured on a scene that passed them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhysicsCheck {
    /// Farthest any part vertex lies outside the inner walls or below the floor, m.
    pub max_outside_m: f64,
    /// Deepest exact interpenetration, m.
    pub max_penetration_m: f64,
    /// Largest point displacement over the watch in a fresh world from the truth poses, m.
    pub cold_drift_m: f64,
}

/// The inside, at-rest (restarted from the poses) and interpenetration checks of `objects` (with their truth `labels`) at
/// `poses` (world) in the box `bx`, with the limits and physics of `params`.
pub fn check_physics(
    objects: &[&ObjectModel],
    labels: &[String],
    poses: &[Isometry3<f64>],
    bx: &BoxSpec,
    params: &SettleParams,
) -> Result<PhysicsCheck, CheckFailure> {
    let fail = |k: usize, check: Check, detail: String| CheckFailure {
        object: labels[k].clone(),
        check,
        detail,
    };
    let mut max_outside = 0.0f64;
    for (k, (o, p)) in objects.iter().zip(poses).enumerate() {
        let (d, q) = object_outside_by_m(o, p, bx);
        if d > params.inside_tol_m {
            return Err(fail(
                k,
                Check::Inside,
                format!(
                    "a vertex of its physics parts at ({:.4}, {:.4}, {:.4}) m is {:.1} mm outside \
                     the inner walls or below the inner floor at z = {:.3} m (limit {:.1} mm)",
                    q.x,
                    q.y,
                    q.z,
                    d * 1e3,
                    bx.wall_m,
                    params.inside_tol_m * 1e3
                ),
            ));
        }
        max_outside = max_outside.max(d);
    }
    let (mut w, slabs) = new_world(bx, params);
    let mut bodies = Vec::with_capacity(objects.len());
    let mut cols: Vec<ColliderHandle> = Vec::with_capacity(objects.len());
    for (k, (o, p)) in objects.iter().zip(poses).enumerate() {
        let Some(shape) = physics_shape(&o.hull_parts) else {
            return Err(fail(
                k,
                Check::Interpenetration,
                "its physics parts span no volume".into(),
            ));
        };
        let (b, c) = insert_object(&mut w, o, shape, p, params);
        bodies.push(b);
        cols.push(c);
    }
    let (pen, pair) = deepest_penetration(&w, &cols, &slabs);
    if let (true, Some((a, b))) = (pen > params.max_penetration_m, pair) {
        let other = b.map_or("the box".to_string(), |b| labels[b].clone());
        return Err(fail(
            a,
            Check::Interpenetration,
            format!(
                "{:.2} mm into {other} (exact contact depth of the physics shapes; limit {:.1} mm)",
                pen * 1e3,
                params.max_penetration_m * 1e3
            ),
        ));
    }
    let steps = (params.watch_time_s / params.dt_s).ceil() as usize;
    for _ in 0..steps {
        w.step();
    }
    let mut max_drift = 0.0f64;
    for (k, ((o, p0), b)) in objects.iter().zip(poses).zip(&bodies).enumerate() {
        let d = max_displacement_m(o, p0, &pose_from_glam(w.bodies[*b].position()));
        if d > COLD_REST_LIMIT_M {
            return Err(fail(
                k,
                Check::Rest,
                format!(
                    "a point of it moves {:.2} mm in {:.2} s simulated from the truth poses in a \
                     fresh world (limit {:.1} mm)",
                    d * 1e3,
                    params.watch_time_s,
                    COLD_REST_LIMIT_M * 1e3
                ),
            ));
        }
        max_drift = max_drift.max(d);
    }
    Ok(PhysicsCheck {
        max_outside_m: max_outside,
        max_penetration_m: pen,
        cold_drift_m: max_drift,
    })
}

/// The label check of one frame: its `truth`, its instance image and its label file (polygons
/// in the instance image's pixels). Returns the smallest IoU over the labelled objects (1 when
/// none has pixels).
pub fn check_labels(
    truth: &Truth,
    instances: &ImageBuffer<Luma<u16>, Vec<u16>>,
    labels: &LabelFile,
) -> Result<f64, CheckFailure> {
    let (w, h) = instances.dimensions();
    let mut polys: BTreeMap<&str, Vec<Vec<[f64; 2]>>> = BTreeMap::new();
    for (name, poly) in labels.labels.iter().zip(&labels.poly) {
        polys.entry(name.as_str()).or_default().push(poly.clone());
    }
    if let Some(name) = polys
        .keys()
        .find(|n| !truth.objects.iter().any(|o| o.label == **n))
    {
        return Err(CheckFailure {
            object: (*name).to_string(),
            check: Check::Label,
            detail: "the label file names an object that is not in the truth".into(),
        });
    }
    let mut min_iou = 1.0f64;
    for o in &truth.objects {
        let fail = |detail: String| CheckFailure {
            object: o.label.clone(),
            check: Check::Label,
            detail,
        };
        let n_inst = instances.pixels().filter(|p| p.0[0] == o.id).count();
        let Some(ps) = polys.get(o.label.as_str()) else {
            if n_inst > 0 {
                return Err(fail(format!(
                    "{n_inst} pixels of id {} in the instance image but no label",
                    o.id
                )));
            }
            continue;
        };
        if n_inst == 0 {
            return Err(fail(format!(
                "labelled, but id {} has no pixel in the instance image",
                o.id
            )));
        }
        let m = rasterize(ps, w, h);
        let (mut inter, mut union) = (0usize, 0usize);
        for (a, b) in instances.pixels().zip(m.pixels()) {
            let (a, b) = (a.0[0] == o.id, b.0[0] > 0);
            inter += usize::from(a && b);
            union += usize::from(a || b);
        }
        let iou = inter as f64 / union as f64;
        if iou < MIN_LABEL_IOU {
            return Err(fail(format!(
                "its label polygons rasterise to {} pixels against {n_inst} in its instance mask: \
                 IoU {iou:.4} (limit {MIN_LABEL_IOU})",
                m.pixels().filter(|p| p.0[0] > 0).count()
            )));
        }
        min_iou = min_iou.min(iou);
    }
    Ok(min_iou)
}
