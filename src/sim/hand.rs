//! The gripper as the simulation moves it: the palm (and a linkage's knuckles) fixed to the hand
//! body, and each finger as a body that slides along the closing axis.
//!
//! A finger body's frame sits at its link's origin at the pre-shape opening, with the hand
//! frame's axes, so its prismatic joint has the same axis in both bodies' frames; the link's
//! own rotation goes into the shapes' poses. Prismatic grippers move their links exactly so.
//! A linkage (the Robotiq 2F-85) moves its pads on an arc: they stay parallel but also travel
//! along the approach axis as they close. Here that motion is approximated by the straight
//! motion along the closing axis from the pre-shape pose, and the knuckles stay where the
//! pre-shape puts them; [`HandModel::path_error_m`] says how far the real pad path departs
//! from the straight one over the stroke (a warning on the result when above 0.5 mm).

use nalgebra::{Isometry3, Translation3, Unit, Vector3};
use parry3d::shape::SharedShape;

use super::Gripper;

/// A shape fixed in a body frame, with a name for messages.
#[derive(Clone)]
pub(crate) struct BodyShape {
    pub pose: Isometry3<f64>,
    pub shape: SharedShape,
    pub name: String,
}

/// One finger as a sliding body.
#[derive(Clone)]
pub(crate) struct FingerModel {
    /// Body origin in the hand frame at the pre-shape opening (joint coordinate 0).
    pub home: Vector3<f64>,
    /// Closing direction (towards the other finger) in the hand frame.
    pub axis: Unit<Vector3<f64>>,
    /// Shapes in the body frame.
    pub shapes: Vec<BodyShape>,
}

/// The hand at a pre-shape opening (see the module docs).
#[derive(Clone)]
pub(crate) struct HandModel {
    /// Shapes fixed to the hand body (palm, linkage at the pre-shape), hand frame.
    pub palm: Vec<BodyShape>,
    /// `[+y finger, −y finger]`.
    pub fingers: [FingerModel; 2],
    /// Travel of each finger from the pre-shape to the closed limit, metres.
    pub stroke_m: f64,
    /// Largest distance between the real pad path (over the stroke) and the straight one, m.
    pub path_error_m: f64,
}

/// The stroke is stopped this far short of the fingers' closed limit, metres, so that closed
/// pads do not press on each other.
const LIMIT_MARGIN_M: f64 = 2e-4;

impl HandModel {
    /// The hand opened to `opening_m` (within the gripper's range; the caller checks).
    pub fn new(gripper: &Gripper, opening_m: f64) -> Self {
        let mut palm: Vec<BodyShape> = gripper
            .palm
            .iter()
            .map(|s| BodyShape {
                pose: s.pose,
                shape: s.shape.clone(),
                name: format!("palm ({})", s.link),
            })
            .collect();
        for l in &gripper.linkage {
            let link = l.pose_at(opening_m);
            palm.extend(l.shapes.iter().map(|s| BodyShape {
                pose: link * s.pose,
                shape: s.shape.clone(),
                name: format!("linkage ({})", s.link),
            }));
        }
        let stroke_m = ((opening_m - gripper.min_width_m) / 2.0 - LIMIT_MARGIN_M).max(0.0);
        let mut path_error_m: f64 = 0.0;
        let fingers = [0, 1].map(|i| {
            let f = &gripper.fingers[i];
            let link = f.pose_at(opening_m);
            let axis = if i == 0 {
                -Vector3::y_axis()
            } else {
                Vector3::y_axis()
            };
            let home = link.translation.vector;
            // The real pad centre over the stroke against the straight path from its start.
            let pad0 = link * f.pad_centre;
            for k in 1..=20 {
                let q = stroke_m * f64::from(k) / 20.0;
                let real = f.pose_at(opening_m - 2.0 * q) * f.pad_centre;
                let straight = pad0 + axis.into_inner() * q;
                path_error_m = path_error_m.max((real - straight).norm());
            }
            // Body frame: the link's origin with the hand's axes; the link's rotation is the shapes'.
            let to_body = Isometry3::from_parts(Translation3::identity(), link.rotation);
            FingerModel {
                home,
                axis,
                shapes: f
                    .shapes
                    .iter()
                    .map(|s| BodyShape {
                        pose: to_body * s.pose,
                        shape: s.shape.clone(),
                        name: format!("finger {i} ({})", s.link),
                    })
                    .collect(),
            }
        });
        Self {
            palm,
            fingers,
            stroke_m,
            path_error_m,
        }
    }

    /// Every shape in the hand frame with both fingers at joint coordinate `q` (0 = pre-shape).
    pub fn shapes_at(&self, q: f64) -> Vec<BodyShape> {
        let mut out = self.palm.clone();
        for f in &self.fingers {
            let at = Isometry3::from(Translation3::from(f.home + f.axis.into_inner() * q));
            out.extend(f.shapes.iter().map(|s| BodyShape {
                pose: at * s.pose,
                shape: s.shape.clone(),
                name: s.name.clone(),
            }));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn at_the_pre_shape_the_hand_is_the_grippers_shapes_at_that_opening() {
        let g = Gripper::parallel_boxes("t", 0.08, 0.05, 0.02, 0.01, 0.02, 0.02, 70.0);
        let h = HandModel::new(&g, 0.06);
        let ours = h.shapes_at(0.0);
        let theirs = g.shapes_at(0.06);
        assert_eq!(ours.len(), theirs.len());
        for (a, (p, _)) in ours.iter().zip(&theirs) {
            assert!((a.pose.translation.vector - p.translation.vector).norm() < 1e-12);
            assert!(a.pose.rotation.angle_to(&p.rotation) < 1e-12);
        }
        // Prismatic: the pads travel straight, 29.8 mm each to the closed limit.
        assert!(h.path_error_m < 1e-12);
        assert!((h.stroke_m - (0.03 - LIMIT_MARGIN_M)).abs() < 1e-12);
        let closed = h.shapes_at(h.stroke_m);
        assert!((closed[1].pose.translation.y - (LIMIT_MARGIN_M + 0.005)).abs() < 1e-12);
    }
}
