//! Analytic shapes rendered in closed form, the ground truth of the measuring tests.
//!
//! Each pixel centre's viewing ray comes from [`Camera::ray`], so lens distortion is honoured
//! exactly; the ray is intersected with the shape exactly (a quadric for the [`Cylinder`], root
//! bracketing plus bisection for the [`Revolution`], sphere tracing with a bisection refine for
//! the [`CurvedRod`]); the depth is the hit's `z` in metres, the mask every pixel whose ray hits.
//! Only the projected bounding box of the shape is traced. An optional background plane
//! `z = background_m` fills the rest of the depth map, so a sensor model sees a silhouette with
//! depth on both sides.

use nalgebra::{Point2, Point3, Unit, Vector3};
use serde::{Deserialize, Serialize};

use crate::camera::{Camera, Distortion};
use crate::io::{DepthMap, Mask};

/// What the measurement of a shape should find.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Truth {
    /// What the shape is.
    pub shape: String,
    /// The median of the diameter profile over the length, metres.
    pub median_diameter_m: f64,
    /// Length along the axis (tip to tip), metres.
    pub length_m: f64,
    /// Volume, m³.
    pub volume_m3: f64,
    /// Diameter profile `[s, D(s)]` along the axis from one end, metres.
    pub profile_m: Vec<[f64; 2]>,
}

/// A shape a ray can hit.
pub trait Shape: Sync {
    /// Distance along the unit ray `t ↦ t dir` from the camera centre to the first hit, metres.
    fn intersect(&self, dir: &Vector3<f64>) -> Option<f64>;
    /// Points on the surface dense enough that their projections bound the shape's image.
    fn surface_samples(&self) -> Vec<Point3<f64>>;
    /// The analytic truth.
    fn truth(&self) -> Truth;
}

/// Two unit vectors perpendicular to `a` and each other.
fn frame(a: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let helper = if a.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let u = a.cross(&helper).normalize();
    (u, a.cross(&u))
}

/// Rings of points around an axis: `r(s)` at `n_s` stations, `n_a` around.
fn rings(
    base: &Point3<f64>,
    a: &Vector3<f64>,
    length: f64,
    r: impl Fn(f64) -> f64,
) -> Vec<Point3<f64>> {
    let (u, v) = frame(a);
    let mut out = Vec::new();
    for i in 0..=64 {
        let s = length * f64::from(i) / 64.0;
        let rs = r(s);
        for j in 0..48 {
            let th = std::f64::consts::TAU * f64::from(j) / 48.0;
            out.push(base + a * s + (u * th.cos() + v * th.sin()) * rs);
        }
    }
    out
}

/// A finite capped cylinder.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cylinder {
    /// Centre, camera frame, metres.
    pub centre: Point3<f64>,
    /// Axis direction.
    pub axis: Unit<Vector3<f64>>,
    /// Radius, metres.
    pub radius_m: f64,
    /// Length between the caps, metres.
    pub length_m: f64,
}

impl Shape for Cylinder {
    fn intersect(&self, d: &Vector3<f64>) -> Option<f64> {
        let a = self.axis.into_inner();
        let h = self.length_m / 2.0;
        let w = -self.centre.coords; // ray origin − centre
        let (da, wa) = (d.dot(&a), w.dot(&a));
        let dp = d - a * da;
        let wp = w - a * wa;
        let mut best = f64::INFINITY;
        // Side: |wp + t dp|² = r².
        let qa = dp.norm_squared();
        let qb = 2.0 * wp.dot(&dp);
        let qc = wp.norm_squared() - self.radius_m * self.radius_m;
        let disc = qb * qb - 4.0 * qa * qc;
        if qa > 1e-300 && disc >= 0.0 {
            let sq = disc.sqrt();
            for t in [(-qb - sq) / (2.0 * qa), (-qb + sq) / (2.0 * qa)] {
                if t > 0.0 && (wa + t * da).abs() <= h {
                    best = best.min(t);
                }
            }
        }
        // Caps.
        if da.abs() > 1e-300 {
            for sgn in [-1.0, 1.0] {
                let t = (sgn * h - wa) / da;
                if t > 0.0 && (wp + dp * t).norm() <= self.radius_m {
                    best = best.min(t);
                }
            }
        }
        best.is_finite().then_some(best)
    }

    fn surface_samples(&self) -> Vec<Point3<f64>> {
        let a = self.axis.into_inner();
        rings(
            &(self.centre - a * (self.length_m / 2.0)),
            &a,
            self.length_m,
            |_| self.radius_m,
        )
    }

    fn truth(&self) -> Truth {
        let d = 2.0 * self.radius_m;
        Truth {
            shape: "cylinder".into(),
            median_diameter_m: d,
            length_m: self.length_m,
            volume_m3: std::f64::consts::PI * self.radius_m.powi(2) * self.length_m,
            profile_m: vec![[0.0, d], [self.length_m, d]],
        }
    }
}

/// A solid of revolution with radius `r(s)` along its axis, `s ∈ [0, length]`, capped by flat
/// discs; `r` interpolates between knots `(s, r)` with a smoothstep (C¹, so shoulders are smooth).
#[derive(Debug, Clone, PartialEq)]
pub struct Revolution {
    /// Centre of the `s = 0` end, camera frame, metres.
    pub base: Point3<f64>,
    /// Axis direction (towards `s = length`).
    pub axis: Unit<Vector3<f64>>,
    /// Knots `(s, r)`, metres, increasing `s` from 0 to the length.
    pub knots: Vec<(f64, f64)>,
    /// Bracketing step along the ray, metres (default 0.2 mm).
    pub step_m: f64,
}

impl Revolution {
    /// A wine bottle: 75 mm body for 200 mm, a 40 mm shoulder, a 30 mm neck; 298 mm long.
    pub fn wine_bottle(base: Point3<f64>, axis: Unit<Vector3<f64>>) -> Self {
        Self {
            base,
            axis,
            knots: vec![
                (0.0, 0.0375),
                (0.200, 0.0375),
                (0.240, 0.015),
                (0.298, 0.015),
            ],
            step_m: 2e-4,
        }
    }

    /// Length along the axis, metres.
    pub fn length_m(&self) -> f64 {
        self.knots.last().map_or(0.0, |k| k.0)
    }

    /// Radius at `s`, metres.
    pub fn radius_at(&self, s: f64) -> f64 {
        let k = &self.knots;
        if s <= k[0].0 {
            return k[0].1;
        }
        for w in k.windows(2) {
            let ((s0, r0), (s1, r1)) = (w[0], w[1]);
            if s <= s1 {
                let u = if s1 > s0 { (s - s0) / (s1 - s0) } else { 1.0 };
                return r0 + (r1 - r0) * u * u * (3.0 - 2.0 * u);
            }
        }
        k[k.len() - 1].1
    }

    fn r_max(&self) -> f64 {
        self.knots.iter().map(|k| k.1).fold(0.0, f64::max)
    }

    /// Signed radial excess `ρ(t) − r(s(t))` at distance `t` along `d`, and `s(t)`.
    fn excess(&self, d: &Vector3<f64>, t: f64) -> (f64, f64) {
        let q = d * t - self.base.coords;
        let s = q.dot(&self.axis);
        let rho = (q - self.axis.into_inner() * s).norm();
        (rho - self.radius_at(s), s)
    }
}

impl Shape for Revolution {
    fn intersect(&self, d: &Vector3<f64>) -> Option<f64> {
        let a = self.axis.into_inner();
        let len = self.length_m();
        let w = -self.base.coords;
        let (da, wa) = (d.dot(&a), w.dot(&a));
        // Slab 0 ≤ s ≤ len.
        let (mut lo, mut hi) = if da.abs() < 1e-300 {
            if (0.0..=len).contains(&wa) {
                (0.0, f64::INFINITY)
            } else {
                return None;
            }
        } else {
            let (t0, t1) = ((0.0 - wa) / da, (len - wa) / da);
            (t0.min(t1), t0.max(t1))
        };
        // Bounding cylinder of radius r_max.
        let dp = d - a * da;
        let wp = w - a * wa;
        let qa = dp.norm_squared();
        let qb = 2.0 * wp.dot(&dp);
        let qc = wp.norm_squared() - self.r_max().powi(2);
        if qa > 1e-300 {
            let disc = qb * qb - 4.0 * qa * qc;
            if disc < 0.0 {
                return None;
            }
            let sq = disc.sqrt();
            lo = lo.max((-qb - sq) / (2.0 * qa));
            hi = hi.min((-qb + sq) / (2.0 * qa));
        } else if qc > 0.0 {
            return None;
        }
        lo = lo.max(0.0);
        if lo > hi {
            return None;
        }
        // Entering inside (through a cap, or tangent to the widest part): hit at entry.
        if self.excess(d, lo).0 <= 0.0 {
            return Some(lo);
        }
        let mut t_prev = lo;
        let mut t = lo;
        while t < hi {
            t = (t + self.step_m).min(hi);
            if self.excess(d, t).0 <= 0.0 {
                // Bisection on [t_prev (outside), t (inside)] to 1e-12 m.
                let (mut a0, mut b0) = (t_prev, t);
                while b0 - a0 > 1e-12 {
                    let m = 0.5 * (a0 + b0);
                    if self.excess(d, m).0 <= 0.0 {
                        b0 = m
                    } else {
                        a0 = m
                    }
                }
                return Some(b0);
            }
            t_prev = t;
        }
        None
    }

    fn surface_samples(&self) -> Vec<Point3<f64>> {
        rings(&self.base, &self.axis, self.length_m(), |s| {
            self.radius_at(s)
        })
    }

    fn truth(&self) -> Truth {
        let len = self.length_m();
        // Simpson's rule on π r(s)², 20 000 intervals (the integrand is smooth piecewise).
        let n = 20_000;
        let h = len / f64::from(n);
        let mut v = 0.0;
        for i in 0..=n {
            let w = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            v += w * self.radius_at(f64::from(i) * h).powi(2);
        }
        let volume_m3 = std::f64::consts::PI * v * h / 3.0;
        let profile_m: Vec<[f64; 2]> = (0..=298)
            .map(|i| f64::from(i) * len / 298.0)
            .map(|s| [s, 2.0 * self.radius_at(s)])
            .collect();
        let mut ds: Vec<f64> = profile_m.iter().map(|p| p[1]).collect();
        ds.sort_by(f64::total_cmp);
        Truth {
            shape: "revolution".into(),
            median_diameter_m: ds[ds.len() / 2],
            length_m: len,
            volume_m3,
            profile_m,
        }
    }
}

/// A tube of radius `radius_m` swept along a circular arc, with hemispherical ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvedRod {
    /// Centre of the arc's circle, camera frame, metres.
    pub centre: Point3<f64>,
    /// Unit vector from the centre to the arc's start.
    pub u: Unit<Vector3<f64>>,
    /// Unit vector, perpendicular to `u`, in the arc's plane towards increasing angle.
    pub v: Unit<Vector3<f64>>,
    /// Radius of the arc (of the tube's centre line), metres.
    pub arc_radius_m: f64,
    /// Angle swept, radians (< 2π).
    pub sweep_rad: f64,
    /// Tube radius, metres.
    pub radius_m: f64,
}

impl CurvedRod {
    fn ends(&self) -> [Point3<f64>; 2] {
        let (u, v) = (self.u.into_inner(), self.v.into_inner());
        let (s, c) = self.sweep_rad.sin_cos();
        [
            self.centre + u * self.arc_radius_m,
            self.centre + (u * c + v * s) * self.arc_radius_m,
        ]
    }

    /// Exact signed distance to the tube, metres.
    pub fn sdf(&self, p: &Point3<f64>) -> f64 {
        let q = p - self.centre;
        let (u, v) = (self.u.into_inner(), self.v.into_inner());
        let n = u.cross(&v);
        let (x, y, z) = (q.dot(&u), q.dot(&v), q.dot(&n));
        let mut th = y.atan2(x);
        if th < 0.0 {
            th += std::f64::consts::TAU;
        }
        if th <= self.sweep_rad {
            ((x.hypot(y) - self.arc_radius_m).hypot(z)) - self.radius_m
        } else {
            let [e0, e1] = self.ends();
            (p - e0).norm().min((p - e1).norm()) - self.radius_m
        }
    }
}

impl Shape for CurvedRod {
    fn intersect(&self, d: &Vector3<f64>) -> Option<f64> {
        // Bounding sphere about the arc's centre.
        let rb = self.arc_radius_m + self.radius_m;
        let oc = -self.centre.coords;
        let b = oc.dot(d);
        let disc = b * b - (oc.norm_squared() - rb * rb);
        if disc < 0.0 {
            return None;
        }
        let t_exit = -b + disc.sqrt();
        let mut t = (-b - disc.sqrt()).max(0.0);
        for _ in 0..2000 {
            let dist = self.sdf(&Point3::from(d * t));
            if dist < 1e-7 {
                // Bisection refine between a point just before (outside) and t.
                let mut a0 = (t - 1e-6).max(0.0);
                let mut b0 = t;
                if self.sdf(&Point3::from(d * a0)) > 0.0 && dist <= 0.0 {
                    while b0 - a0 > 1e-12 {
                        let m = 0.5 * (a0 + b0);
                        if self.sdf(&Point3::from(d * m)) <= 0.0 {
                            b0 = m
                        } else {
                            a0 = m
                        }
                    }
                }
                return Some(b0);
            }
            t += dist;
            if t > t_exit {
                return None;
            }
        }
        None
    }

    fn surface_samples(&self) -> Vec<Point3<f64>> {
        let (u, v) = (self.u.into_inner(), self.v.into_inner());
        let n = u.cross(&v);
        let mut out = Vec::new();
        for i in 0..=96 {
            let th = self.sweep_rad * f64::from(i) / 96.0;
            let radial = u * th.cos() + v * th.sin();
            let c = self.centre + radial * self.arc_radius_m;
            for j in 0..32 {
                let a = std::f64::consts::TAU * f64::from(j) / 32.0;
                out.push(c + (radial * a.cos() + n * a.sin()) * self.radius_m);
            }
        }
        for e in self.ends() {
            for k in [u, v, n] {
                out.push(e + k * self.radius_m);
                out.push(e - k * self.radius_m);
            }
        }
        out
    }

    fn truth(&self) -> Truth {
        let len = self.arc_radius_m * self.sweep_rad;
        let d = 2.0 * self.radius_m;
        Truth {
            shape: "curved_rod".into(),
            median_diameter_m: d,
            // Tip to tip along the centre line: the arc and the two hemispherical ends.
            length_m: len + 2.0 * self.radius_m,
            volume_m3: std::f64::consts::PI * self.radius_m.powi(2) * len
                + 4.0 / 3.0 * std::f64::consts::PI * self.radius_m.powi(3),
            profile_m: vec![[0.0, d], [len, d]],
        }
    }
}

/// A rendered shape: mask, exact depth (metres; 0 = nothing, or the background plane) and truth.
#[derive(Debug, Clone, PartialEq)]
pub struct Rendered {
    /// 255 where a pixel centre's ray hits the shape.
    pub mask: Mask,
    /// Exact `z` of the hit, metres, or the background plane's depth, or 0.
    pub depth: DepthMap,
    /// The analytic truth.
    pub truth: Truth,
}

/// Renders `shape` through `camera` into a `width × height` mask and depth map, with an optional
/// background plane at depth `background_m` (metres, perpendicular to the optical axis).
pub fn render(
    shape: &dyn Shape,
    camera: &Camera,
    width: u32,
    height: u32,
    background_m: Option<f64>,
) -> Rendered {
    let bg = background_m.unwrap_or(0.0) as f32;
    let mut depth =
        DepthMap::from_metres(width, height, vec![bg; width as usize * height as usize]);
    let mut mask = Mask::new(width, height);
    let (mut x0, mut y0, mut x1, mut y1) = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    for p in shape.surface_samples() {
        if let Some(px) = camera.project(&p) {
            x0 = x0.min(px.x);
            y0 = y0.min(px.y);
            x1 = x1.max(px.x);
            y1 = y1.max(px.y);
        }
    }
    if x0.is_finite() {
        let margin = 3.0;
        let xa = (x0 - margin).floor().max(0.0) as u32;
        let ya = (y0 - margin).floor().max(0.0) as u32;
        let xb = ((x1 + margin).ceil().min(f64::from(width) - 1.0)).max(0.0) as u32;
        let yb = ((y1 + margin).ceil().min(f64::from(height) - 1.0)).max(0.0) as u32;
        for y in ya..=yb {
            for x in xa..=xb {
                let Some(ray) = camera.ray(Point2::new(f64::from(x), f64::from(y))) else {
                    continue;
                };
                if let Some(t) = shape.intersect(&ray) {
                    let z = t * ray.z;
                    if background_m.is_none_or(|b| z < b) {
                        depth.set(x, y, z as f32);
                        mask.put_pixel(x, y, image::Luma([255]));
                    }
                }
            }
        }
    }
    Rendered {
        mask,
        depth,
        truth: shape.truth(),
    }
}

/// The test camera of the issue: 1280×720, `fx = fy = 920`, principal point at the centre.
pub fn standard_camera() -> Camera {
    Camera {
        fx: 920.0,
        fy: 920.0,
        cx: 639.5,
        cy: 359.5,
        width: Some(1280),
        height: Some(720),
        dist: Distortion::default(),
    }
}

/// A strongly distorting lens with `fx ≠ fy` (barrel, about 8 % at the image corners).
pub fn distorting_camera() -> Camera {
    Camera {
        fx: 900.0,
        fy: 940.0,
        cx: 646.0,
        cy: 352.0,
        width: Some(1280),
        height: Some(720),
        dist: Distortion {
            k1: -0.28,
            k2: 0.09,
            p1: 0.0012,
            p2: -0.0008,
            k3: -0.012,
        },
    }
}

/// Depth of the background plane behind the standard cases, metres.
pub const BACKGROUND_M: f64 = 1.0;

/// A named test case: a shape and the camera it is seen through.
pub struct Case {
    /// Short name (the folder under `datasets/analytic/`).
    pub name: &'static str,
    /// The camera.
    pub camera: Camera,
    /// The shape.
    pub shape: Box<dyn Shape>,
}

impl Case {
    /// Renders the case at the camera's size with the background plane.
    pub fn render(&self) -> Rendered {
        let (w, h) = (
            self.camera.width.unwrap_or(1280),
            self.camera.height.unwrap_or(720),
        );
        render(self.shape.as_ref(), &self.camera, w, h, Some(BACKGROUND_M))
    }
}

/// The axis at `deg` degrees from the image's x axis, counter-clockwise on screen (y is down).
pub fn in_image_axis(deg: f64) -> Unit<Vector3<f64>> {
    let r = deg.to_radians();
    Unit::new_normalize(Vector3::new(r.cos(), -r.sin(), 0.0))
}

/// Straight cylinder, 30 mm × 200 mm, centred on the optical axis at 0.6 m, its axis at `deg`
/// degrees in the image.
pub fn cylinder_case(deg: f64) -> Case {
    Case {
        name: "cylinder",
        camera: standard_camera(),
        shape: Box::new(Cylinder {
            centre: Point3::new(0.0, 0.0, 0.6),
            axis: in_image_axis(deg),
            radius_m: 0.015,
            length_m: 0.2,
        }),
    }
}

/// The same cylinder far off the optical axis (centre at x = 0.2 m, y = 0.1 m, z = 0.6 m, about
/// 20° off axis) through [`distorting_camera`].
pub fn cylinder_off_axis_case() -> Case {
    Case {
        name: "cylinder_off_axis",
        camera: distorting_camera(),
        shape: Box::new(Cylinder {
            centre: Point3::new(0.2, 0.1, 0.6),
            axis: in_image_axis(30.0),
            radius_m: 0.015,
            length_m: 0.2,
        }),
    }
}

/// The wine bottle upright in the image at 0.7 m, tilted 10° in the image.
pub fn bottle_case() -> Case {
    let axis = in_image_axis(100.0);
    let base = Point3::new(0.0, 0.0, 0.7) - axis.into_inner() * 0.149;
    Case {
        name: "bottle",
        camera: standard_camera(),
        shape: Box::new(Revolution::wine_bottle(base, axis)),
    }
}

/// An 8 mm stem along a 120° arc of radius 150 mm at 0.5 m, its plane facing the camera, bowing
/// downward on screen (from 210° through 270° to 330°, screen angles counter-clockwise).
pub fn curved_rod() -> CurvedRod {
    let a0 = 210f64.to_radians();
    let u = Unit::new_normalize(Vector3::new(a0.cos(), -a0.sin(), 0.0));
    let v = Unit::new_normalize(Vector3::new(-a0.sin(), -a0.cos(), 0.0));
    CurvedRod {
        centre: Point3::new(0.0, -0.11, 0.5),
        u,
        v,
        arc_radius_m: 0.15,
        sweep_rad: 120f64.to_radians(),
        radius_m: 0.004,
    }
}

/// [`curved_rod`] through the standard camera.
pub fn curved_rod_case() -> Case {
    Case {
        name: "curved_rod",
        camera: standard_camera(),
        shape: Box::new(curved_rod()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cylinder_depth_is_exact_on_axis() {
        let c = cylinder_case(0.0);
        let r = c.render();
        // The central pixel sees the front of the cylinder at 0.6 − 0.015 m.
        let z = r.depth.get(640, 360).unwrap();
        assert!((f64::from(z) - 0.585).abs() < 1e-5, "{z}");
        let width = (0..720)
            .filter(|&y| r.mask.get_pixel(640, y).0[0] != 0)
            .count();
        // 30 mm at ≈ 0.6 m with f = 920: about 46 px (the grazing rays are slightly further).
        assert!((44..=48).contains(&width), "{width}");
    }

    #[test]
    fn bottle_truth_volume_is_about_a_litre() {
        let b = Revolution::wine_bottle(
            Point3::new(0.0, 0.0, 0.7),
            Unit::new_normalize(Vector3::y()),
        );
        let t = b.truth();
        // Body π 0.0375² 0.2 = 0.884 l, neck π 0.015² 0.058 = 0.041 l, shoulder ≈ 0.09 l.
        assert!((0.95e-3..1.1e-3).contains(&t.volume_m3), "{}", t.volume_m3);
        assert!(
            (b.radius_at(0.22) - 0.02625).abs() < 1e-12,
            "smoothstep midpoint"
        );
    }

    #[test]
    fn curved_rod_sdf_is_zero_on_the_surface() {
        let rod = curved_rod();
        for p in rod.surface_samples().iter().take(3000) {
            assert!(rod.sdf(p).abs() < 1e-12);
        }
        let r = curved_rod_case().render();
        assert!(r.mask.pixels().filter(|p| p.0[0] != 0).count() > 2000);
    }
}

/// Gravity tilted `tilt_deg` degrees from the optical axis towards the image direction
/// `az_deg` (camera frame, unit): the camera of a standing or leaning scene
/// ([`render_on_support`]) looks down at the support that far off the vertical.
pub fn gravity_tilted(tilt_deg: f64, az_deg: f64) -> Unit<Vector3<f64>> {
    let (t, a) = (tilt_deg.to_radians(), az_deg.to_radians());
    Unit::new_normalize(Vector3::new(t.sin() * a.cos(), t.sin() * a.sin(), t.cos()))
}

/// A box (a neighbour, a block a solid leans on, a heap's face): centre, three unit axes and
/// the half extents along them, camera frame, metres.
#[derive(Debug, Clone, PartialEq)]
pub struct Block {
    /// The centre.
    pub c: Point3<f64>,
    /// Its three unit axes (orthonormal).
    pub axes: [Vector3<f64>; 3],
    /// Half extents along them.
    pub half: [f64; 3],
}

impl Block {
    /// Distance along the unit ray `t ↦ t d` from the camera centre to where it enters the box
    /// (the slab method); `None` when it misses it, or starts inside it.
    pub fn hit(&self, d: &Vector3<f64>) -> Option<f64> {
        let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
        for k in 0..3 {
            let a = self.axes[k];
            let (o, v) = (-self.c.coords.dot(&a), d.dot(&a));
            if v.abs() < 1e-15 {
                if o.abs() > self.half[k] {
                    return None;
                }
                continue;
            }
            let (t0, t1) = ((-self.half[k] - o) / v, (self.half[k] - o) / v);
            lo = lo.max(t0.min(t1));
            hi = hi.min(t0.max(t1));
        }
        (lo <= hi && lo > 0.0).then_some(lo)
    }
}

/// A solid of bottom radius `r` and height `h` leaning `lean` degrees from the support's normal
/// (gravity `g` down) towards the horizontal `w`, its bottom rim on the support through `q`, its
/// upper side on the vertical face of a block whose top is at 60 % of the solid's height:
/// `(axis, bottom centre, block)`, for [`render_on_support`].
pub fn lean_on_block(
    g: &Unit<Vector3<f64>>,
    q: &Point3<f64>,
    w: &Vector3<f64>,
    lean: f64,
    r: f64,
    h: f64,
) -> (Unit<Vector3<f64>>, Point3<f64>, Block) {
    let up = -g.into_inner();
    let b = lean.to_radians();
    let a = up * b.cos() + w * b.sin();
    // The lowest rim point is `bottom − r w'`, on the support.
    let wp = w * b.cos() - up * b.sin();
    let bottom = q + wp * r;
    // The block's face: the vertical plane across `w` through the top rim's farthest point.
    let face = (bottom + a * h - q).dot(w) + r * b.cos();
    let block_h = 0.6 * h * b.cos();
    let block = Block {
        c: q + w * (face + 0.04) + up * (block_h / 2.0),
        axes: [*w, up.cross(w), up],
        half: [0.04, 0.12, block_h / 2.0],
    };
    (Unit::new_normalize(a), bottom, block)
}

/// A 66 × 100 mm can standing on the support through `q` across gravity `g`, between two
/// large slabs (250 × 300 × 20 mm) rising `slope_deg` degrees from it on either side, 12 mm
/// from its wall (a heap's faces, or tilted neighbours): the can and the two slabs, for
/// [`render_on_support`]. The slabs fill most of the depth around the can, the support most of
/// a frame seen from 0.75 m.
pub fn can_between_slabs(
    g: &Unit<Vector3<f64>>,
    q: &Point3<f64>,
    slope_deg: f64,
) -> (Cylinder, Vec<Block>) {
    let up = -g.into_inner();
    // Horizontal directions: the camera's x turned into the support, and across it.
    let x = (Vector3::x() - g.into_inner() * g.x).normalize();
    let y = g.cross(&x);
    let (r, h) = (0.033, 0.10);
    let can = Cylinder {
        centre: q + up * (h / 2.0),
        axis: *g,
        radius_m: r,
        length_m: h,
    };
    let slope = slope_deg.to_radians();
    let slabs = [1.0, -1.0]
        .iter()
        .map(|side: &f64| {
            let out = x * *side;
            // Up the slope, away from the can; the face's normal leans back towards it.
            let s = out * slope.cos() + up * slope.sin();
            let n = up * slope.cos() - out * slope.sin();
            Block {
                c: q + out * (r + 0.012) + s * 0.125 - n * 0.01,
                axes: [s, y, n],
                half: [0.125, 0.15, 0.01],
            }
        })
        .collect();
    (can, slabs)
}

/// A scene on a support: the plane through `q` across gravity `g` (a table, the bin floor,
/// unbounded), the `blocks` on or above it and `target`, ray cast in closed form through every
/// pixel centre of `cam` (its `width` × `height`). Returns the exact depth (`z` of the nearest
/// hit, metres; the plane's where nothing else is hit and it lies in front) and `target`'s mask
/// (255 where it is the nearest hit).
pub fn render_on_support(
    cam: &Camera,
    g: &Unit<Vector3<f64>>,
    q: &Point3<f64>,
    target: &dyn Shape,
    blocks: &[Block],
) -> (DepthMap, Mask) {
    let (wd, ht) = (cam.width.unwrap_or(1280), cam.height.unwrap_or(720));
    let mut depth = DepthMap::empty(wd, ht);
    let mut mask = Mask::new(wd, ht);
    for v in 0..ht {
        for u in 0..wd {
            let Some(d) = cam.ray(Point2::new(f64::from(u), f64::from(v))) else {
                continue;
            };
            let d = d.into_inner();
            let mut best = q.coords.dot(g) / d.dot(g);
            for b in blocks {
                if let Some(t) = b.hit(&d)
                    && t < best
                {
                    best = t;
                }
            }
            if let Some(t) = target.intersect(&d)
                && t < best
            {
                best = t;
                mask.put_pixel(u, v, image::Luma([255]));
            }
            depth.set(u, v, (best * d.z) as f32);
        }
    }
    (depth, mask)
}
