//! What `girth gripper info` reports about a gripper, as one serialisable value.

use serde::Serialize;

use super::Gripper;
use crate::math::quat_xyzw;

/// A gripper's figures as read from its URDF: the JSON of `girth gripper info --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GripperInfo {
    /// Name (the URDF's robot name, or the hand link's).
    pub name: String,
    /// Smallest opening between the pads' inner faces, metres.
    pub min_width_m: f64,
    /// Largest opening between the pads' inner faces, metres.
    pub max_width_m: f64,
    /// Finger length along the approach, palm face to tip, metres.
    pub finger_length_m: f64,
    /// Pad contact area `[across, along the approach]`, metres.
    pub pad_size_m: [f64; 2],
    /// Grip force from the joint effort limit, newtons.
    pub max_force_n: f64,
    /// Finger closing speed from the joint velocity limit, when the URDF gives it, m/s.
    pub max_finger_speed_m_s: Option<f64>,
    /// Mass of the hand's links, when the URDF gives it, kg.
    pub mass_kg: Option<f64>,
    /// The link the hand frame is fixed to.
    pub hand_link: String,
    /// The two finger links, `[+y side, −y side]`.
    pub finger_links: [String; 2],
    /// The joints that open and close the fingers (drivers first).
    pub joints: Vec<String>,
    /// The hand frame (TCP) in the hand link's frame.
    pub tcp_in_hand_link: PoseInLink,
    /// What girth had to assume while reading the URDF.
    pub warnings: Vec<String>,
}

/// A pose: translation in metres, rotation as a unit quaternion `[x, y, z, w]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PoseInLink {
    /// Translation, metres.
    pub xyz_m: [f64; 3],
    /// Rotation `[x, y, z, w]`.
    pub quat_xyzw: [f64; 4],
}

impl Gripper {
    /// The figures `girth gripper info` prints.
    ///
    /// ```
    /// let g = girth::gripper::Gripper::parallel_boxes("box", 0.08, 0.05, 0.02, 0.01, 0.02, 0.02, 70.0);
    /// let info = g.info();
    /// assert_eq!((info.max_width_m, info.max_force_n), (0.08, 70.0));
    /// assert_eq!(info.finger_links, ["finger_left", "finger_right"]);
    /// ```
    pub fn info(&self) -> GripperInfo {
        let t = self.tcp_in_hand_link;
        GripperInfo {
            name: self.name.clone(),
            min_width_m: self.min_width_m,
            max_width_m: self.max_width_m,
            finger_length_m: self.finger_length_m,
            pad_size_m: self.pad_size_m,
            max_force_n: self.max_force_n,
            max_finger_speed_m_s: self.max_finger_speed_m_s,
            mass_kg: self.mass_kg,
            hand_link: self.hand_link.clone(),
            finger_links: [self.fingers[0].link.clone(), self.fingers[1].link.clone()],
            joints: self.joints.clone(),
            tcp_in_hand_link: PoseInLink {
                xyz_m: [t.translation.x, t.translation.y, t.translation.z],
                quat_xyzw: quat_xyzw(&t.rotation),
            },
            warnings: self.warnings.clone(),
        }
    }
}
