//! The parallel-jaw gripper model.
//!
//! **Hand frame** (the frame every field below is expressed in): the origin is the tool centre
//! point (TCP), midway between the two pads' centres; `+z` is the approach direction (the hand
//! moves along `+z` to reach the object, so the palm lies at negative `z`); `+y` is the closing
//! axis (finger 0 sits on the `+y` side, finger 1 on the `−y` side, and both move towards `y = 0`
//! when closing); `x = y × z`. Metres throughout.
//!
//! A finger is a set of collision shapes fixed in its link, and the link's pose in the hand frame
//! as a function of the opening (the distance between the pads' inner faces), sampled over the
//! opening range: a pure translation for prismatic fingers, a curve for linkages. A linkage's
//! other moving links (knuckles) are kept the same way in [`Gripper::linkage`].
//!
//! Read one from a URDF with [`Gripper::from_urdf`](crate::gripper::urdf), or build the
//! three-box model of GraspNet's evaluation with [`Gripper::parallel_boxes`].

use std::path::PathBuf;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d::shape::SharedShape;

/// A collision shape placed in a frame.
#[derive(Clone)]
pub struct CollisionShape {
    /// The shape's pose in its parent frame (a finger link, or the hand frame for the palm).
    pub pose: Isometry3<f64>,
    /// The shape (parry3d, `f32`).
    pub shape: SharedShape,
    /// The URDF link it came from, for messages.
    pub link: String,
}

impl std::fmt::Debug for CollisionShape {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CollisionShape")
            .field("pose", &self.pose)
            .field("shape", &self.shape.shape_type())
            .field("link", &self.link)
            .finish()
    }
}

/// One finger: its shapes and how its link moves with the opening. Also used for the other
/// links a linkage moves with the opening ([`Gripper::linkage`]).
#[derive(Debug, Clone)]
pub struct Finger {
    /// The URDF link whose frame the shapes are in.
    pub link: String,
    /// Collision shapes in the finger link's frame.
    pub shapes: Vec<CollisionShape>,
    /// `(opening_m, link pose in the hand frame)`, sorted by opening, at least one entry.
    pub pose_by_opening: Vec<(f64, Isometry3<f64>)>,
    /// Centre of the pad's inner face, in the link frame.
    pub pad_centre: Point3<f64>,
    /// Unit normal of the pad's inner face, pointing at the other finger, in the link frame.
    pub pad_normal: Vector3<f64>,
}

impl Finger {
    /// The finger link's pose in the hand frame at an opening, by linear interpolation of the
    /// sampled table (translation linearly, rotation by slerp); clamped to the sampled range.
    pub fn pose_at(&self, opening_m: f64) -> Isometry3<f64> {
        let t = &self.pose_by_opening;
        if opening_m <= t[0].0 || t.len() == 1 {
            return t[0].1;
        }
        if opening_m >= t[t.len() - 1].0 {
            return t[t.len() - 1].1;
        }
        let i = t
            .partition_point(|(w, _)| *w <= opening_m)
            .clamp(1, t.len() - 1);
        let (w0, p0) = t[i - 1];
        let (w1, p1) = t[i];
        let s = if w1 > w0 {
            (opening_m - w0) / (w1 - w0)
        } else {
            0.0
        };
        let tr = p0.translation.vector.lerp(&p1.translation.vector, s);
        let rot = p0
            .rotation
            .try_slerp(&p1.rotation, s, 1e-9)
            .unwrap_or(p0.rotation);
        Isometry3::from_parts(Translation3::from(tr), rot)
    }
}

/// A parallel-jaw gripper in its hand frame (see the module docs).
#[derive(Debug, Clone)]
pub struct Gripper {
    /// Name (the URDF's robot name, or the hand link's).
    pub name: String,
    /// Smallest opening between the pads' inner faces, metres.
    pub min_width_m: f64,
    /// Largest opening between the pads' inner faces, metres.
    pub max_width_m: f64,
    /// Length of a finger along the approach axis, from the palm face to the finger tip, metres.
    pub finger_length_m: f64,
    /// Pad contact area `[width along x, height along z]`, metres.
    pub pad_size_m: [f64; 2],
    /// Grip force from the joint effort limit, newtons.
    pub max_force_n: f64,
    /// Pad speed along the closing axis from the joint velocity limit, m/s (each pad; the
    /// opening closes at twice this), the slower finger's; `None` when the URDF gives none.
    pub max_finger_speed_m_s: Option<f64>,
    /// Total mass of the hand's links, when the URDF gives it, kg.
    pub mass_kg: Option<f64>,
    /// Shapes fixed to the hand (palm, body), in the hand frame.
    pub palm: Vec<CollisionShape>,
    /// The two fingers: `[+y side, −y side]`.
    pub fingers: [Finger; 2],
    /// Other links that move with the opening (a linkage's knuckles), each with its own pose
    /// table; empty for prismatic grippers.
    pub linkage: Vec<Finger>,
    /// The URDF link the hand frame is fixed to (the palm).
    pub hand_link: String,
    /// Pose of the hand frame (TCP) in [`Gripper::hand_link`]'s frame:
    /// `p_link = tcp_in_hand_link * p_hand`. Mount the gripper on an arm through this pose.
    pub tcp_in_hand_link: Isometry3<f64>,
    /// The joints that open and close the fingers (drivers first, then mimics).
    pub joints: Vec<String>,
    /// The URDF file it was read from.
    pub urdf_path: Option<PathBuf>,
    /// Things girth had to assume while reading the URDF (shown by `girth gripper info`).
    pub warnings: Vec<String>,
}

impl Gripper {
    /// Every collision shape in the hand frame with the fingers at `opening_m`.
    pub fn shapes_at(&self, opening_m: f64) -> Vec<(Isometry3<f64>, SharedShape)> {
        let mut out: Vec<_> = self
            .palm
            .iter()
            .map(|s| (s.pose, s.shape.clone()))
            .collect();
        for f in self.fingers.iter().chain(&self.linkage) {
            let link = f.pose_at(opening_m);
            out.extend(f.shapes.iter().map(|s| (link * s.pose, s.shape.clone())));
        }
        out
    }

    /// A gripper of three boxes, as GraspNet-1Billion's evaluation models one: two fingers of
    /// `finger_width × finger_thickness × finger_length` (x × y × z) whose inner faces are the pads,
    /// and a palm of `palm_width × (max opening + 2 fingers) × palm_depth` behind them.
    ///
    /// The pads span `z ∈ [−pad_height/2, pad_height/2]` around the TCP, so the finger tips reach
    /// `z = pad_height/2` and the palm face sits at `z = pad_height/2 − finger_length`.
    #[allow(clippy::too_many_arguments)]
    pub fn parallel_boxes(
        name: &str,
        max_width_m: f64,
        finger_length_m: f64,
        finger_width_m: f64,
        finger_thickness_m: f64,
        pad_height_m: f64,
        palm_depth_m: f64,
        max_force_n: f64,
    ) -> Self {
        let tip_z = pad_height_m / 2.0;
        let finger_centre_z = tip_z - finger_length_m / 2.0;
        let half = |x: f64| (x / 2.0) as f32;
        let finger_shape = SharedShape::cuboid(
            half(finger_width_m),
            half(finger_thickness_m),
            half(finger_length_m),
        );
        let finger = |side: f64| {
            // Link frame: at the pad's inner-face centre. Shape centre is behind the face (away from y = 0).
            let shape = CollisionShape {
                pose: Isometry3::translation(0.0, side * finger_thickness_m / 2.0, finger_centre_z),
                shape: finger_shape.clone(),
                link: if side > 0.0 {
                    "finger_left".into()
                } else {
                    "finger_right".into()
                },
            };
            let pose = |w: f64| {
                Isometry3::from_parts(
                    Translation3::new(0.0, side * w / 2.0, 0.0),
                    UnitQuaternion::identity(),
                )
            };
            Finger {
                link: shape.link.clone(),
                shapes: vec![shape],
                pose_by_opening: vec![(0.0, pose(0.0)), (max_width_m, pose(max_width_m))],
                pad_centre: Point3::origin(),
                pad_normal: Vector3::new(0.0, -side, 0.0),
            }
        };
        let palm_y = max_width_m + 2.0 * finger_thickness_m;
        let palm = CollisionShape {
            pose: Isometry3::translation(0.0, 0.0, tip_z - finger_length_m - palm_depth_m / 2.0),
            shape: SharedShape::cuboid(
                half(finger_width_m.max(0.02)),
                half(palm_y),
                half(palm_depth_m),
            ),
            link: "palm".into(),
        };
        Self {
            name: name.to_string(),
            min_width_m: 0.0,
            max_width_m,
            finger_length_m,
            pad_size_m: [finger_width_m, pad_height_m],
            max_force_n,
            max_finger_speed_m_s: None,
            mass_kg: None,
            palm: vec![palm],
            fingers: [finger(1.0), finger(-1.0)],
            linkage: Vec::new(),
            hand_link: "palm".into(),
            tcp_in_hand_link: Isometry3::identity(),
            joints: Vec::new(),
            urdf_path: None,
            warnings: Vec::new(),
        }
    }

    /// The two pads' inner-face centres in the hand frame with the fingers at `opening_m`
    /// (`[+y finger, −y finger]`). For prismatic grippers they stay at `(0, ±w/2, 0)`; a linkage's
    /// pads move along `z` as well, by as much as its arc sags.
    pub fn pad_centres_at(&self, opening_m: f64) -> [Point3<f64>; 2] {
        [0, 1].map(|i| self.fingers[i].pose_at(opening_m) * self.fingers[i].pad_centre)
    }

    /// The closing axis in the hand frame (`+y`).
    pub fn closing_axis() -> Vector3<f64> {
        Vector3::y()
    }

    /// The approach axis in the hand frame (`+z`).
    pub fn approach_axis() -> Vector3<f64> {
        Vector3::z()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_gripper_pads_sit_at_half_the_opening() {
        let g = Gripper::parallel_boxes("t", 0.08, 0.05, 0.02, 0.01, 0.02, 0.02, 70.0);
        let p0 = g.fingers[0].pose_at(0.06);
        let p1 = g.fingers[1].pose_at(0.06);
        assert!((p0.translation.y - 0.03).abs() < 1e-12 && (p1.translation.y + 0.03).abs() < 1e-12);
        assert_eq!(g.shapes_at(0.06).len(), 3);
    }
}
