//! Numbers shared by every stage: the one place where girth's nalgebra types (`f64`, used for
//! measuring) meet parry's and rapier's glam types (`f32`, used for collision and physics), and
//! the medians ([`median`]).
//!
//! girth computes in `f64` nalgebra (`Point3<f64>`, `Isometry3<f64>`); parry3d 0.31 and rapier3d
//! 0.36 take `glam` vectors and poses (`parry3d::math::{Vector, Pose}`, `f32`). Convert here and
//! nowhere else.

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use parry3d::math::{Pose, Rotation, Vector};

pub mod median;

/// Two unit vectors across `a` (a unit vector), `(e1, e2)` with `e2 = a × e1`: `e1` is `a × x`
/// normalised, or `a × y` where `a` lies within about 1e-6 of `x`.
pub fn across(a: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let t = a.cross(&Vector3::x());
    let e1 = if t.norm() < 1e-6 {
        a.cross(&Vector3::y()).normalize()
    } else {
        t.normalize()
    };
    (e1, a.cross(&e1))
}

/// A nalgebra vector as a parry/rapier vector.
#[inline]
pub fn to_glam(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

/// A nalgebra point as a parry/rapier vector.
#[inline]
pub fn point_to_glam(p: &Point3<f64>) -> Vector {
    Vector::new(p.x as f32, p.y as f32, p.z as f32)
}

/// A parry/rapier vector as a nalgebra vector.
#[inline]
pub fn from_glam(v: Vector) -> Vector3<f64> {
    Vector3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z))
}

/// A parry/rapier vector as a nalgebra point.
#[inline]
pub fn point_from_glam(v: Vector) -> Point3<f64> {
    Point3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z))
}

/// A nalgebra rotation as a glam quaternion.
#[inline]
pub fn rot_to_glam(q: &UnitQuaternion<f64>) -> Rotation {
    let q = q.quaternion();
    Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize()
}

/// A glam quaternion as a nalgebra rotation.
#[inline]
pub fn rot_from_glam(q: Rotation) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(
        f64::from(q.w),
        f64::from(q.x),
        f64::from(q.y),
        f64::from(q.z),
    ))
}

/// A nalgebra isometry as a parry/rapier pose.
#[inline]
pub fn pose_to_glam(iso: &Isometry3<f64>) -> Pose {
    Pose::from_parts(to_glam(&iso.translation.vector), rot_to_glam(&iso.rotation))
}

/// A parry/rapier pose as a nalgebra isometry.
#[inline]
pub fn pose_from_glam(p: &Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(from_glam(p.translation)),
        rot_from_glam(p.rotation),
    )
}

/// `[x, y, z, w]` of a rotation, the order JSON outputs use (`quat_xyzw`).
pub fn quat_xyzw(q: &UnitQuaternion<f64>) -> [f64; 4] {
    let q = q.quaternion();
    [q.i, q.j, q.k, q.w]
}

/// The rotation of `[x, y, z, w]`, normalised.
pub fn quat_from_xyzw(q: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pose_round_trip() {
        let iso = Isometry3::new(Vector3::new(0.1, -0.2, 0.7), Vector3::new(0.3, -0.5, 1.1));
        let back = pose_from_glam(&pose_to_glam(&iso));
        assert!((back.translation.vector - iso.translation.vector).norm() < 1e-6);
        assert!(back.rotation.angle_to(&iso.rotation) < 1e-6);
        let p = Point3::new(0.01, 0.02, 0.03);
        let a = iso * p;
        let b = point_from_glam(pose_to_glam(&iso) * point_to_glam(&p));
        assert!((a - b).norm() < 1e-6);
    }

    #[test]
    fn xyzw_round_trip() {
        let q = UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3);
        assert!(quat_from_xyzw(quat_xyzw(&q)).angle_to(&q) < 1e-12);
    }
}
