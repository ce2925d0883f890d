//! The undistorted normalised coordinates of whole pixels ([`Camera::pixel_to_normalized`]),
//! kept per thread for the last camera asked, so that the collision scenes of the objects of one
//! frame (and of every frame of one camera) invert the lens model once per pixel, not once per
//! pixel per object: [`back_project`] is [`Camera::back_project`] at a whole pixel, bit for bit
//! (the same function's values, looked up).
//!
//! Inverting a distorting lens is a Newton iteration per pixel; it was the largest single cost
//! of building a scene (README, "Speed" of `girth grasp`).

use std::cell::RefCell;

use nalgebra::{Point2, Point3};

use crate::camera::Camera;

/// A camera's numbers, bit for bit (a camera with a NaN is not equal to itself, but its table
/// is the same), and the image size.
fn key(c: &Camera, width: u32, height: u32) -> [u64; 13] {
    let d = &c.dist;
    [
        c.fx.to_bits(),
        c.fy.to_bits(),
        c.cx.to_bits(),
        c.cy.to_bits(),
        d.k1.to_bits(),
        d.k2.to_bits(),
        d.p1.to_bits(),
        d.p2.to_bits(),
        d.k3.to_bits(),
        c.width.map_or(u64::MAX, u64::from),
        c.height.map_or(u64::MAX, u64::from),
        u64::from(width),
        u64::from(height),
    ]
}

/// The table of one camera over a `width × height` image.
struct Table {
    key: [u64; 13],
    camera: Camera,
    width: u32,
    /// Per pixel: 0 not computed yet, 1 `Some`, 2 `None`.
    state: Vec<u8>,
    values: Vec<(f64, f64)>,
}

impl Table {
    fn new(camera: &Camera, width: u32, height: u32) -> Self {
        let n = width as usize * height as usize;
        Self {
            key: key(camera, width, height),
            camera: *camera,
            width,
            state: vec![0; n],
            values: vec![(0.0, 0.0); n],
        }
    }

    fn normalized(&mut self, x: u32, y: u32) -> Option<(f64, f64)> {
        let k = y as usize * self.width as usize + x as usize;
        match self.state[k] {
            1 => Some(self.values[k]),
            2 => None,
            _ => {
                let v = self
                    .camera
                    .pixel_to_normalized(Point2::new(f64::from(x), f64::from(y)));
                match v {
                    Some(ab) => {
                        self.state[k] = 1;
                        self.values[k] = ab;
                    }
                    None => self.state[k] = 2,
                }
                v
            }
        }
    }
}

/// The largest image kept in a table (1920 × 1080 fits: 36 MB a thread); a larger one is
/// back-projected pixel by pixel.
const MAX_PIXELS: u64 = 1 << 21;

thread_local! {
    static TABLE: RefCell<Option<Table>> = const { RefCell::new(None) };
}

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
    let (w, h) = size;
    let (Ok(xu), Ok(yu)) = (u32::try_from(x), u32::try_from(y)) else {
        return camera.back_project(Point2::new(x as f64, y as f64), depth_m);
    };
    if xu >= w || yu >= h || u64::from(w) * u64::from(h) > MAX_PIXELS {
        return camera.back_project(Point2::new(x as f64, y as f64), depth_m);
    }
    let (a, b) = TABLE.with(|t| {
        let mut t = t.borrow_mut();
        let k = key(camera, w, h);
        let fresh = t.as_ref().is_none_or(|t| t.key != k);
        if fresh {
            *t = Some(Table::new(camera, w, h));
        }
        t.as_mut().and_then(|t| t.normalized(xu, yu))
    })?;
    Some(Point3::new(a * depth_m, b * depth_m, depth_m))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Distortion;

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
