//! The off-axis cylinder through the strong lens, rendered by a projection written here from the
//! Brown–Conrady formula, sharing no code with `girth::camera` or `girth::testing::analytic`:
//! a distortion error in the library then shows as a measuring error instead of cancelling
//! between the renderer and the measurer (which both use `Camera::ray`).

use girth::camera::Camera;
use girth::measure::{MeasureOptions, ModeChoice, measure};
use girth::testing::analytic::{Case, cylinder_off_axis_case};
use girth::{DepthMap, io::Mask};
use nalgebra::Vector3;

/// The case's cylinder, as `testing::analytic::cylinder_off_axis_case` states it: centre
/// (0.2, 0.1, 0.6) m, axis 30° counter-clockwise from the image's x axis in the image plane,
/// radius 15 mm, length 200 mm, before a plane at 1 m.
const CENTRE: [f64; 3] = [0.2, 0.1, 0.6];
const RADIUS_M: f64 = 0.015;
const LENGTH_M: f64 = 0.2;
const PLANE_M: f64 = 1.0;

fn axis() -> Vector3<f64> {
    let r = 30f64.to_radians();
    Vector3::new(r.cos(), -r.sin(), 0.0)
}

/// Normalised image coordinates `(x, y)` of the undistorted ray through pixel `(u, v)`, by the
/// fixed-point iteration of OpenCV's `undistortPoints` (girth's camera uses Newton's method):
/// `x ← (x_d − Δx(x, y)) / radial(x, y)`. `None` unless it converges to 1e-12.
fn undistort(cam: &Camera, u: f64, v: f64) -> Option<(f64, f64)> {
    let d = cam.dist;
    let (xd, yd) = ((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy);
    let forward = |x: f64, y: f64| {
        let r2 = x * x + y * y;
        let radial = 1.0 + d.k1 * r2 + d.k2 * r2 * r2 + d.k3 * r2 * r2 * r2;
        let dx = 2.0 * d.p1 * x * y + d.p2 * (r2 + 2.0 * x * x);
        let dy = d.p1 * (r2 + 2.0 * y * y) + 2.0 * d.p2 * x * y;
        (radial, dx, dy)
    };
    let (mut x, mut y) = (xd, yd);
    for _ in 0..200 {
        let (radial, dx, dy) = forward(x, y);
        let next = ((xd - dx) / radial, (yd - dy) / radial);
        let step = (next.0 - x).hypot(next.1 - y);
        (x, y) = next;
        if step < 1e-15 {
            break;
        }
    }
    let (radial, dx, dy) = forward(x, y);
    let err = (x * radial + dx - xd).hypot(y * radial + dy - yd);
    (err < 1e-12).then_some((x, y))
}

/// Distance along the ray `t · dir` (from the camera centre) to the capped cylinder, if it hits.
fn hit_cylinder(dir: &Vector3<f64>) -> Option<f64> {
    let c = Vector3::from(CENTRE);
    let a = axis();
    // Side: |(t d − c) − ((t d − c)·a) a| = r, a quadratic in t.
    let dp = dir - a * dir.dot(&a);
    let cp = -c - a * (-c).dot(&a);
    let (qa, qb, qc) = (
        dp.dot(&dp),
        2.0 * dp.dot(&cp),
        cp.dot(&cp) - RADIUS_M * RADIUS_M,
    );
    let mut best: Option<f64> = None;
    let disc = qb * qb - 4.0 * qa * qc;
    if disc >= 0.0 {
        for t in [
            (-qb - disc.sqrt()) / (2.0 * qa),
            (-qb + disc.sqrt()) / (2.0 * qa),
        ] {
            let s = (dir * t - c).dot(&a);
            if t > 0.0 && s.abs() <= LENGTH_M / 2.0 && best.is_none_or(|b| t < b) {
                best = Some(t);
            }
        }
    }
    // Caps: the planes (p − c)·a = ±L/2, within the radius.
    for side in [-1.0, 1.0] {
        let den = dir.dot(&a);
        if den.abs() < 1e-15 {
            continue;
        }
        let t = (c.dot(&a) + side * LENGTH_M / 2.0) / den;
        let p = dir * t - c;
        let radial = p - a * p.dot(&a);
        if t > 0.0 && radial.norm() <= RADIUS_M && best.is_none_or(|b| t < b) {
            best = Some(t);
        }
    }
    best
}

/// Mask and exact depth of the case, pixel centres at integer coordinates.
fn render_independently(case: &Case) -> (Mask, DepthMap) {
    let cam = case.camera;
    let (w, h) = (cam.width.unwrap(), cam.height.unwrap());
    let mut mask = Mask::new(w, h);
    let mut depth = DepthMap::from_metres(w, h, vec![0.0; (w * h) as usize]);
    for v in 0..h {
        for u in 0..w {
            let Some((x, y)) = undistort(&cam, f64::from(u), f64::from(v)) else {
                continue; // no depth where the lens model does not invert
            };
            let dir = Vector3::new(x, y, 1.0); // z = 1: the distance t is the depth z
            match hit_cylinder(&dir) {
                Some(z) => {
                    mask.put_pixel(u, v, image::Luma([255]));
                    depth.set(u, v, z as f32);
                }
                None => depth.set(u, v, PLANE_M as f32),
            }
        }
    }
    (mask, depth)
}

/// The measured diameter through the independent rendering is within 0.6 % of the true 30 mm:
/// twice the worst error of the library's own rendering (−0.29 % exact, −0.30 % over the D415
/// noise seeds 1–20, `examples/measure_accuracy.rs`). The two renderings' masks agree to a
/// 0.1 % of the 12 800-pixel silhouette (they agree exactly as of writing).
#[test]
fn off_axis_cylinder_through_an_independent_projection() {
    let case = cylinder_off_axis_case();
    let (mask, depth) = render_independently(&case);
    let lib = case.render();
    let (mut ours, mut differ) = (0, 0);
    for (a, b) in mask.pixels().zip(lib.mask.pixels()) {
        ours += usize::from(a.0[0] > 0);
        differ += usize::from((a.0[0] > 0) != (b.0[0] > 0));
    }
    assert!(ours > 5000, "the cylinder covers {ours} px");
    assert!(
        differ * 1000 <= ours,
        "{differ} of {ours} px differ from the library's rendering"
    );
    let opts = MeasureOptions {
        mode: ModeChoice::Rod,
        ..Default::default()
    };
    let p = measure(&mask, &depth, &case.camera, &opts).unwrap();
    let d = p.median_diameter_m().unwrap();
    eprintln!(
        "independent projection: {differ} of {ours} px differ; diameter {d:.6} m, length {:.6} m",
        p.length_m
    );
    assert!(
        (d / (2.0 * RADIUS_M) - 1.0).abs() <= 0.006,
        "diameter {d} m vs {}",
        2.0 * RADIUS_M
    );
    // Length: the library's rendering reads −0.07 % (worst −0.14 % with noise); 0.3 % here.
    assert!(
        (p.length_m / LENGTH_M - 1.0).abs() <= 0.003,
        "length {}",
        p.length_m
    );
}
