//! The hand frame and the figures read off the fingers' geometry: closing and approach axes,
//! inner faces, pads, TCP, finger length and grip force. Pure functions of poses and vertices.

use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use parry3d::query::Ray;

use super::{MIN_STROKE_M, PAD_SLAB_M, SNAP_RAD};
use crate::gripper::model::CollisionShape;
use crate::math::{point_to_glam, pose_to_glam, to_glam};

/// The closing axis `y` (in the hand link) from the two finger link origins at every sampled
/// configuration: the change of `o₀ − o₁` from where they are nearest to where they are farthest
/// apart, so finger 0 lies on its `+y` side when open. Also returns those two configurations.
pub(super) fn closing_axis(poses: &[[Isometry3<f64>; 2]]) -> Option<(Vector3<f64>, usize, usize)> {
    let d = |k: usize| poses[k][0].translation.vector - poses[k][1].translation.vector;
    let (mut near, mut far) = (0, 0);
    for k in 0..poses.len() {
        if d(k).norm() < d(near).norm() {
            near = k;
        }
        if d(k).norm() > d(far).norm() {
            far = k;
        }
    }
    let delta = d(far) - d(near);
    (delta.norm() >= MIN_STROKE_M).then(|| (delta.normalize(), near, far))
}

/// The approach axis: from the palm's centroid to the fingers', made perpendicular to `y` and
/// snapped to a hand-link axis within [`SNAP_RAD`]; `None` when the two centroids are level
/// (within 0.1 mm) along it.
pub(super) fn approach_axis(
    palm_centroid: Point3<f64>,
    finger_centroid: Point3<f64>,
    y: &Vector3<f64>,
) -> Option<Vector3<f64>> {
    let v = finger_centroid - palm_centroid;
    let z = v - y * v.dot(y);
    (z.norm() >= 1e-4).then(|| snap_to_axis(z.normalize(), y))
}

/// URDF authors align the hand link with its approach direction: a derived approach within
/// [`SNAP_RAD`] of a hand-link axis (perpendicular to the closing axis `y`) is taken as that axis,
/// so an asymmetric palm mesh does not tilt the frame by a fraction of a degree.
fn snap_to_axis(z: Vector3<f64>, y: &Vector3<f64>) -> Vector3<f64> {
    for a in [Vector3::x(), Vector3::y(), Vector3::z()] {
        for s in [a, -a] {
            if s.dot(y).abs() < 1e-6 && s.dot(&z) > SNAP_RAD.cos() {
                return s;
            }
        }
    }
    z
}

/// The mean of some points; `None` for none.
pub(super) fn centroid(pts: impl Iterator<Item = Point3<f64>>) -> Option<Point3<f64>> {
    let (mut s, mut n) = (Vector3::zeros(), 0usize);
    for p in pts {
        s += p.coords;
        n += 1;
    }
    (n > 0).then(|| Point3::from(s / n as f64))
}

/// The two inner faces' `y` in a hand-aligned frame: finger 0's least `y`, finger 1's greatest.
pub(super) fn inner_faces(f0: &[Point3<f64>], f1: &[Point3<f64>]) -> (f64, f64) {
    (
        f0.iter().map(|p| p.y).fold(f64::INFINITY, f64::min),
        f1.iter().map(|p| p.y).fold(f64::NEG_INFINITY, f64::max),
    )
}

/// A pad: the `x`–`z` rectangle of the vertices within [`PAD_SLAB_M`] of an inner face at `face_y`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Pad {
    /// `[x_min, x_max]`.
    pub(super) x: [f64; 2],
    /// `[z_min, z_max]`.
    pub(super) z: [f64; 2],
    /// The face's `y`.
    pub(super) y: f64,
}

impl Pad {
    /// The pad on the face at `face_y` (which is the extreme `y` of `pts`, so the slab holds at
    /// least that vertex).
    pub(super) fn on_face(pts: &[Point3<f64>], face_y: f64) -> Pad {
        let mut pad = Pad {
            x: [f64::INFINITY, f64::NEG_INFINITY],
            z: [f64::INFINITY, f64::NEG_INFINITY],
            y: face_y,
        };
        for p in pts.iter().filter(|p| (p.y - face_y).abs() <= PAD_SLAB_M) {
            pad.x = [pad.x[0].min(p.x), pad.x[1].max(p.x)];
            pad.z = [pad.z[0].min(p.z), pad.z[1].max(p.z)];
        }
        pad
    }

    /// The centre of the face.
    pub(super) fn centre(&self) -> Point3<f64> {
        Point3::new(
            (self.x[0] + self.x[1]) / 2.0,
            self.y,
            (self.z[0] + self.z[1]) / 2.0,
        )
    }

    /// `[width, height]` of the overlap of two facing pads (negative when they do not overlap).
    pub(super) fn overlap(&self, other: &Pad) -> [f64; 2] {
        [
            self.x[1].min(other.x[1]) - self.x[0].max(other.x[0]),
            self.z[1].min(other.z[1]) - self.z[0].max(other.z[0]),
        ]
    }
}

/// The hand frame in the hand link: rotation `[x y z]` and origin at the TCP.
pub(super) fn hand_frame(
    y: Vector3<f64>,
    z: Vector3<f64>,
    tcp_in_aligned: Point3<f64>,
) -> Isometry3<f64> {
    let x = y.cross(&z);
    let rot = UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_basis_unchecked(&[
        x, y, z,
    ]));
    Isometry3::from_parts(Translation3::from(rot * tcp_in_aligned.coords), rot)
}

/// Finger length in the hand frame: from the palm face (where a ray from the TCP along `−z` first
/// meets a palm shape) to `tip_z`; from `base_z` (the fingers' lowest point) when no palm is behind.
pub(super) fn finger_length(palm: &[CollisionShape], tip_z: f64, base_z: f64) -> f64 {
    let ray = Ray::new(point_to_glam(&Point3::origin()), to_glam(&-Vector3::z()));
    let hit = palm
        .iter()
        .filter_map(|s| s.shape.cast_ray(&pose_to_glam(&s.pose), &ray, 10.0, true))
        .fold(None, |m: Option<f32>, t| Some(m.map_or(t, |m| m.min(t))));
    tip_z - hit.map_or(base_z, |t| -f64::from(t))
}

/// Grip force by virtual work: a joint torque (or force) `effort` moving the pad's face by
/// `dy` per `dq` of the joint gives `F = effort · |dq| / |dy|` at the face. `None` when the face
/// does not move or the effort is not finite.
pub(super) fn virtual_work_force(effort: f64, dq: f64, dy: f64) -> Option<f64> {
    (dy.abs() > 1e-12 && effort.is_finite()).then(|| effort * dq.abs() / dy.abs())
}

/// The half turn about the line through `m` along `z`, which maps one of two mirror-image fingers
/// onto the other.
pub(super) fn half_turn(m: Point3<f64>, z: Vector3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(m.coords),
        UnitQuaternion::from_axis_angle(&Unit::new_normalize(z), std::f64::consts::PI),
    ) * Translation3::from(-m.coords)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tilt_under_five_degrees_snaps_to_the_link_axis_and_a_larger_one_does_not() {
        let y = Vector3::y();
        let z = approach_axis(Point3::origin(), Point3::new(0.003, 0.0, 0.05), &y).unwrap();
        assert_eq!(z, Vector3::z(), "atan(3/50) = 3.4°");
        let z = approach_axis(Point3::origin(), Point3::new(0.01, 0.0, 0.05), &y).unwrap();
        assert!(
            (z - Vector3::new(0.01, 0.0, 0.05).normalize()).norm() < 1e-12,
            "atan(10/50) = 11.3°"
        );
        assert!(approach_axis(Point3::origin(), Point3::new(0.0, 0.03, 0.0), &y).is_none());
    }

    #[test]
    fn pads_of_offset_faces_overlap_in_their_common_rectangle() {
        let a = Pad {
            x: [-0.01, 0.01],
            z: [0.0, 0.03],
            y: 0.02,
        };
        let b = Pad {
            x: [-0.005, 0.015],
            z: [0.01, 0.05],
            y: -0.02,
        };
        let o = a.overlap(&b);
        assert!(
            (o[0] - 0.015).abs() < 1e-15 && (o[1] - 0.02).abs() < 1e-15,
            "{o:?}"
        );
        // The slab keeps what is within 0.5 mm of the face and drops what is 1 mm behind it.
        let pts = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(0.004, 0.0004, 0.02),
            Point3::new(0.009, 0.001, 0.04),
        ];
        let p = Pad::on_face(&pts, 0.0);
        assert_eq!((p.x, p.z), ([0.0, 0.004], [0.0, 0.02]));
    }

    #[test]
    fn virtual_work_divides_a_torque_by_its_lever() {
        // 10 N m turning a pad 5 cm from its axis: 200 N; a prismatic joint: the effort itself.
        assert!((virtual_work_force(10.0, 0.01, 0.0005).unwrap() - 200.0).abs() < 1e-9);
        assert_eq!(virtual_work_force(70.0, 0.002, 0.002), Some(70.0));
        assert_eq!(virtual_work_force(70.0, 0.002, 0.0), None);
    }
}
