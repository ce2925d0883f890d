//! The undistorted normalised coordinates of whole pixels ([`Camera::pixel_to_normalized`]),
//! kept per thread for the last camera asked ([`crate::camera::with_pixel_rays`]), so that the
//! collision scenes of the objects of one frame (and of every frame of one camera) invert the
//! lens model once per pixel, not once per pixel per object: [`back_project`] is
//! [`Camera::back_project`] at a whole pixel, bit for bit (the same function's values, looked
//! up).
//!
//! Inverting a distorting lens is a Newton iteration per pixel; it was the largest single cost
//! of building a scene (README, "Speed" of `girth grasp`).

use nalgebra::Point3;

use crate::camera::{Camera, PixelRays, with_pixel_rays};

/// [`Camera::back_project`] of whole pixel `(x, y)` of a `size` image at `depth_m`, from this
/// thread's table for `camera` (built on first use, replaced when another camera or size is
/// asked).
pub fn back_project(
    camera: &Camera,
    size: (u32, u32),
    x: i64,
    y: i64,
    depth_m: f64,
) -> Option<Point3<f64>> {
    if !(depth_m.is_finite() && depth_m > 0.0) {
        return None;
    }
    with_pixel_rays(camera, size, |rays| back_project_in(rays, x, y, depth_m))
}

/// [`back_project`] from a table already at hand (inside [`with_pixel_rays`]): a loop over many
/// pixels asks for this thread's table once, not once a pixel (the lookup of the table, which
/// compares the camera's bits, cost more than half as much as inverting the lens).
#[inline]
pub fn back_project_in(rays: &mut PixelRays, x: i64, y: i64, depth_m: f64) -> Option<Point3<f64>> {
    if !(depth_m.is_finite() && depth_m > 0.0) {
        return None;
    }
    let (a, b) = rays.at_pixel(x, y)?;
    Some(Point3::new(a * depth_m, b * depth_m, depth_m))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Distortion;
    use nalgebra::Point2;

    /// The table gives the camera's own back-projection bit for bit, for two cameras in turn
    /// (the second replaces the first) and again for the first.
    #[test]
    fn the_table_is_the_cameras_back_projection() {
        let lens = Distortion {
            k1: -0.28,
            k2: 0.09,
            p1: 0.0012,
            p2: -0.0008,
            k3: -0.012,
        };
        let a = Camera::pinhole(900.0, 940.0, 646.0, 352.0)
            .unwrap()
            .with_distortion(lens);
        let b = Camera::pinhole(610.0, 612.0, 320.5, 240.5).unwrap();
        // A NaN (as the fuzz tests make) keeps its table too.
        let mut c = b;
        c.cx = f64::NAN;
        for cam in [a, b, a, c, c] {
            for (x, y) in [
                (0, 0),
                (1279, 719),
                (640, 360),
                (3, 700),
                (1200, 650),
                (-2, 5),
            ] {
                for z in [0.6, 1.25, 0.0, f64::NAN] {
                    for _ in 0..2 {
                        let want = cam.back_project(Point2::new(x as f64, y as f64), z);
                        let got = back_project(&cam, (1280, 720), x, y, z);
                        assert_eq!(
                            want.map(|p| p.coords.map(f64::to_bits)),
                            got.map(|p| p.coords.map(f64::to_bits)),
                            "{x} {y} {z}"
                        );
                    }
                }
            }
        }
    }
}
