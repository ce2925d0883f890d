//! The circular cross-section fit.
//!
//! A segment's two endpoints lie on the silhouette, where the viewing rays graze the surface. For
//! a cross-section that is a circle, both rays are tangent to it. With unit rays `r1`, `r2`
//! (through the undistorted endpoints), their bisector `b = (r1 + r2) / |r1 + r2|` and half-angle
//! `φ = ½ acos(r1 · r2)`, every circle tangent to both rays has its centre on `b` at some distance
//! `c` and radius `r = c sin φ`; its point nearest the camera is at distance `c − r` along `b`.
//! The depth map at the bisector's pixel measures that front point's depth
//! `z_f = (c − r) b_z`, hence
//!
//! ```text
//! c = z_f / (b_z (1 − sin φ)),     r = c sin φ,     D = 2 r,
//! ```
//!
//! the centre `C = c b` lies on the object's axis, and the tangent points are `T_i = c cos φ · r_i`.
//! This undoes both errors of back-projecting the endpoints at the front-surface depth (about `r`
//! too near, so `D` reads `r / z` low) and of using one depth for both ends off the optical axis
//! (stretching `D` by `1 / cos` of the viewing angle). `D` scales with `z_f`, so a depth error of
//! `δ` changes `D` by the fraction `δ / z_f` only.

use nalgebra::{Point3, Vector3};

use crate::camera::Camera;

/// The fitted cross-section in the camera frame, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Section {
    /// Centre of the circle (on the object's axis).
    pub centre: Point3<f64>,
    /// Radius.
    pub radius_m: f64,
    /// Tangent points of the two silhouette rays.
    pub ends: [Point3<f64>; 2],
    /// The bisector's unit direction.
    pub bisector: Vector3<f64>,
}

/// The bisector direction of the rays through two pixels (for looking up the front depth).
pub fn bisector(camera: &Camera, p1: [f64; 2], p2: [f64; 2]) -> Option<Vector3<f64>> {
    let r1 = camera.ray(nalgebra::Point2::new(p1[0], p1[1]))?;
    let r2 = camera.ray(nalgebra::Point2::new(p2[0], p2[1]))?;
    let s = r1.into_inner() + r2.into_inner();
    (s.norm() > 1e-12).then(|| s.normalize())
}

/// Fits the circle tangent to the rays through `p1` and `p2` whose front point has depth
/// `z_front_m`. `None` for degenerate input (rays that cannot be computed, a non-positive depth,
/// or a bisector parallel to the image plane).
pub fn fit(camera: &Camera, p1: [f64; 2], p2: [f64; 2], z_front_m: f64) -> Option<Section> {
    if !(z_front_m.is_finite() && z_front_m > 0.0) {
        return None;
    }
    let r1 = camera
        .ray(nalgebra::Point2::new(p1[0], p1[1]))?
        .into_inner();
    let r2 = camera
        .ray(nalgebra::Point2::new(p2[0], p2[1]))?
        .into_inner();
    fit_rays(&r1, &r2, z_front_m)
}

/// [`fit`] from the two unit silhouette rays themselves (camera frame).
pub fn fit_rays(r1: &Vector3<f64>, r2: &Vector3<f64>, z_front_m: f64) -> Option<Section> {
    if !(z_front_m.is_finite() && z_front_m > 0.0) {
        return None;
    }
    let sum = r1 + r2;
    if sum.norm() < 1e-12 {
        return None;
    }
    let b = sum.normalize();
    let phi = 0.5 * r1.dot(r2).clamp(-1.0, 1.0).acos();
    let (sin, cos) = phi.sin_cos();
    if b.z <= 1e-9 || sin >= 1.0 - 1e-12 {
        return None;
    }
    let c = z_front_m / (b.z * (1.0 - sin));
    let radius_m = c * sin;
    let centre = Point3::from(b * c);
    let ends = [Point3::from(r1 * (c * cos)), Point3::from(r2 * (c * cos))];
    Some(Section {
        centre,
        radius_m,
        ends,
        bisector: b,
    })
}

/// How far from the front point a section's centre may lie in [`fit_rays_axis`], in radii: 4
/// (the circle's radius, and up to 3 more for an axis leaning 70° out of the image plane).
pub const FRONT_MAX_RADII: f64 = 4.0;

/// [`fit_rays`] for a cylinder whose axis has the direction `u` (unit, camera frame), which
/// need not be perpendicular to the viewing plane of the two rays.
///
/// When the axis turns out of the image plane, the plane through the camera and the two
/// silhouette points cuts the body in an ellipse, not a circle, and the circle tangent to both
/// rays has its centre off the axis (on a shampoo bottle 35° out of the image plane the length
/// read 4–6 % short). For a cylinder of radius `r` about the line `C + s u`, each silhouette
/// ray `ρ_i` is tangent to it, so it passes the axis at distance `r`: `|C · w_i| = r` with
/// `w_i = ρ_i × u / |ρ_i × u|`. With `C = a ρ1 + c ρ2` in the viewing plane (the ellipse's
/// centre, inside the wedge: `a, c > 0`) that gives `C = r C₀`,
/// `C₀ = ρ1 / |ρ1 · w2| + ρ2 / |ρ2 · w1|` (for `u` perpendicular to the plane, `b / sin φ`). The
/// front point `F = t b` (`t = z_f / b_z`) lies on the surface, `|(F − r C₀)⊥| = r` (`⊥`: the
/// part perpendicular to `u`), a quadratic in `r` whose larger root is the front surface (the
/// smaller one would put `F` on the back). `None` when the geometry is degenerate (a ray along
/// the axis) or the bisector's ray misses every such cylinder (then `u` is not the axis).
pub fn fit_rays_axis(
    r1: &Vector3<f64>,
    r2: &Vector3<f64>,
    z_front_m: f64,
    u: &Vector3<f64>,
) -> Option<Section> {
    if !(z_front_m.is_finite() && z_front_m > 0.0) {
        return None;
    }
    let sum = r1 + r2;
    if sum.norm() < 1e-12 {
        return None;
    }
    let b = sum.normalize();
    if b.z <= 1e-9 {
        return None;
    }
    let (w1, w2) = (r1.cross(u), r2.cross(u));
    let (n1, n2) = (w1.norm(), w2.norm());
    if n1 < 1e-6 || n2 < 1e-6 {
        return None;
    }
    let (k1, k2) = (r1.dot(&w2).abs() / n2, r2.dot(&w1).abs() / n1);
    if k1 < 1e-9 || k2 < 1e-9 {
        return None;
    }
    let c0 = r1 / k1 + r2 / k2;
    let f = b * (z_front_m / b.z);
    let perp = |v: &Vector3<f64>| v - u * v.dot(u);
    let (a, p) = (perp(&c0), perp(&f));
    let qa = a.norm_squared() - 1.0;
    let qb = p.dot(&a);
    let qc = p.norm_squared();
    let disc = qb * qb - qa * qc;
    if qa <= 1e-12 || disc < 0.0 {
        return None;
    }
    let radius_m = (qb + disc.sqrt()) / qa;
    if !(radius_m.is_finite() && radius_m > 0.0) {
        return None;
    }
    let centre = Point3::from(c0 * radius_m);
    // The front point lies on the section's circle, so within a radius of the axis; along it,
    // an axis leaning out of the image plane by α puts the centre r·tan α off it. Farther than
    // FRONT_MAX_RADII radii (+ 1 cm) is a nearly degenerate solution, an axis almost along the
    // silhouette rays: on fit seed 5620, an L-shaped box seen as a rod had local axes 4° off
    // the rays and centres 5 m to 429 km away.
    if (centre.coords - f).norm() > FRONT_MAX_RADII * radius_m + 0.01 {
        return None;
    }
    // Where each ray passes the axis closest: its tangent point on the cylinder.
    let touch = |rho: &Vector3<f64>| {
        let rp = perp(rho);
        let t = rp.dot(&perp(&centre.coords)) / rp.norm_squared().max(1e-18);
        Point3::from(rho * t)
    };
    Some(Section {
        centre,
        radius_m,
        ends: [touch(r1), touch(r2)],
        bisector: b,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A circle of radius r centred at (x, 0, z), axis along y: project its two tangent rays and
    /// check the fit gives back r and the centre, off the optical axis too.
    #[test]
    fn recovers_circle_from_tangent_rays() {
        let cam = Camera::pinhole(920.0, 920.0, 640.0, 360.0).unwrap();
        for (x, z, r) in [(0.0, 0.6, 0.015), (0.25, 0.6, 0.015), (-0.3, 0.5, 0.004)] {
            let c = Vector3::new(x, 0.0f64, z);
            let dist = c.norm();
            let half = (r / dist).asin();
            let u = c / dist;
            // Rotate u by ±half about the y axis (in the x–z plane).
            let rot = |a: f64| {
                Vector3::new(
                    u.x * a.cos() + u.z * a.sin(),
                    0.0,
                    -u.x * a.sin() + u.z * a.cos(),
                )
            };
            let px = |v: Vector3<f64>| [920.0 * v.x / v.z + 640.0, 360.0];
            let (p1, p2) = (px(rot(half)), px(rot(-half)));
            let front = c - u * r;
            let s = fit(&cam, p1, p2, front.z).unwrap();
            assert!(
                (s.radius_m - r).abs() < 1e-9 * r.max(1.0),
                "{} vs {r}",
                s.radius_m
            );
            assert!((s.centre.coords - c).norm() < 1e-9);
        }
    }

    /// A cylinder whose axis is tilted out of the image plane: the axis-aware fit gives back its
    /// radius and a centre on the axis; with `u` perpendicular to the viewing plane it is the
    /// circle fit.
    #[test]
    fn axis_fit_recovers_a_tilted_cylinder() {
        let axis_pt = Vector3::new(0.04, -0.02, 0.6);
        let r = 0.031;
        for tilt in [0.0f64, 20.0, 35.0, 50.0, 60.0, 70.0] {
            let t = tilt.to_radians();
            let u = Vector3::new(t.cos(), -0.25, t.sin()).normalize();
            // Silhouette rays: planes through the origin tangent to the cylinder contain the
            // axis direction; their normals n satisfy n·u = 0 and |n·axis_pt| = r.
            let e1 = axis_pt.cross(&u).normalize();
            let d = (axis_pt - u * axis_pt.dot(&u)).norm();
            let (sa, ca) = ((r / d).clamp(-1.0, 1.0), (1.0 - (r / d).powi(2)).sqrt());
            // Tangent planes have normals ca e1 ± sa t, t the unit direction towards the axis.
            let to_axis = (axis_pt - u * axis_pt.dot(&u)).normalize();
            let n_a = e1 * ca + to_axis * sa;
            let n_b = -e1 * ca + to_axis * sa;
            // A viewing plane across the axis's image direction: through the projected axis point
            // with the image direction normal. Rays in it that lie in each tangent plane.
            let v = nalgebra::Vector3::new(
                920.0 * (u.x * axis_pt.z - u.z * axis_pt.x),
                920.0 * (u.y * axis_pt.z - u.z * axis_pt.y),
                0.0,
            )
            .normalize();
            // Image line through the axis point's pixel perpendicular to v: its plane has normal m.
            let ax_ray = axis_pt.normalize();
            let line_dir = Vector3::new(-v.y, v.x, 0.0);
            let m = ax_ray.cross(&line_dir).normalize();
            let rho1 = n_a.cross(&m).normalize();
            let rho2 = n_b.cross(&m).normalize();
            let (rho1, rho2) = (
                if rho1.z < 0.0 { -rho1 } else { rho1 },
                if rho2.z < 0.0 { -rho2 } else { rho2 },
            );
            // Front depth along the bisector: intersect with the cylinder.
            let b = (rho1 + rho2).normalize();
            let bp = b - u * b.dot(&u);
            let ap = axis_pt - u * axis_pt.dot(&u);
            let (qa, qb, qc) = (bp.norm_squared(), bp.dot(&ap), ap.norm_squared() - r * r);
            let tf = (qb - (qb * qb - qa * qc).sqrt()) / qa;
            let s = fit_rays_axis(&rho1, &rho2, tf * b.z, &u).unwrap();
            assert!((s.radius_m - r).abs() < 1e-9, "{tilt}°: r {}", s.radius_m);
            let off = s.centre.coords - axis_pt;
            let off = (off - u * off.dot(&u)).norm();
            assert!(off < 1e-9, "{tilt}°: centre {off} m off the axis");
            // The centre lies 1/cos(tilt) radii from the front point (1.00 at 0°, 2.91 at
            // 70°): inside the degenerate-fit bound with a radius to spare.
            let from_front = (s.centre.coords - b * tf).norm() / r;
            assert!(
                from_front <= FRONT_MAX_RADII - 1.0,
                "{tilt}°: centre {from_front} radii from the front"
            );
        }
    }

    /// A section recorded on fit seed 5620 (`box_1` `cereal_box_2`, an L-shaped box mask
    /// measured as a rod): its local axis 4° from the silhouette rays made the quadratic nearly
    /// degenerate, and the fit put a 68.7 m radius centred 429 km away. No fit now.
    #[test]
    fn an_axis_almost_along_the_rays_gives_no_section() {
        let r1 = Vector3::new(
            -0.018191886520682116,
            -0.05082842473658446,
            0.9985416999322643,
        );
        let r2 = Vector3::new(0.07608609295890481, 0.126268719866142, 0.9890738682432241);
        let u = Vector3::new(
            0.026297356189382892,
            0.03231783294085902,
            0.9991316263293117,
        );
        assert!(fit_rays_axis(&r1, &r2, 0.5418500006198883, &u).is_none());
        // The same rays and front with the axis across the viewing plane fit (the circle fit).
        let across = r1.cross(&r2).normalize();
        assert!(fit_rays_axis(&r1, &r2, 0.5418500006198883, &across).is_some());
    }

    #[test]
    fn rejects_missing_depth() {
        let cam = Camera::pinhole(920.0, 920.0, 640.0, 360.0).unwrap();
        assert!(fit(&cam, [600.0, 300.0], [640.0, 300.0], 0.0).is_none());
        assert!(fit(&cam, [600.0, 300.0], [640.0, 300.0], f64::NAN).is_none());
    }
}
