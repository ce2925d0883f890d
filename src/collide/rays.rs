//! The undistorted normalised coordinates of whole pixels ([`Camera::pixel_to_normalized`]),
//! kept per thread for the last camera asked ([`crate::camera::with_pixel_rays`]), so that the
//! collision scenes of the objects of one frame (and of every frame of one camera) invert the
//! lens model once per pixel, not once per pixel per object: [`back_project`] is
//! [`Camera::back_project`] at a whole pixel, bit for bit (the same function's values, looked
//! up).
//!
//! Inverting a distorting lens is a Newton iteration per pixel; it was the largest single cost
//! of building a scene (README, "Speed" of `girth grasp`).
//!
//! The scene's grid nodes lie on a lattice (pixels whose `x` and `y` are multiples of the grid's
//! stride), so their rays are kept in a table of that lattice alone ([`with_lattice_rays`]): the
//! whole image's table holds 16 bytes for every pixel, and a grid of stride 4 touches one pixel
//! in 16 of it, which put a fresh page of memory under nearly every node (2 000 page faults, a
//! few milliseconds, for one object's scene in a process of its own); the lattice's table is
//! dense in what the grid asks.

use std::cell::RefCell;

use nalgebra::{Point2, Point3};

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

/// How many lattices (cameras, image sizes and strides) each thread keeps tables for: the objects
/// of a frame have a stride or two between them (their distances from the camera).
const LATTICES: usize = 4;

/// The undistorted normalised coordinates of the pixels of one lattice of one camera's image
/// (`x` and `y` multiples of `stride`), each computed once ([`Camera::pixel_to_normalized`])
/// when first asked.
#[derive(Debug)]
pub struct LatticeRays {
    key: [u64; 14],
    camera: Camera,
    stride: i64,
    width: i64,
    height: i64,
    cols: usize,
    /// Per lattice pixel: 0 not computed yet, 1 `Some`, 2 `None`.
    state: Vec<u8>,
    values: Vec<(f64, f64)>,
}

/// The bits a table is kept for: the camera's (as `PixelRays` keys them), the image size and the
/// stride.
fn lattice_key(c: &Camera, (w, h): (u32, u32), stride: u32) -> [u64; 14] {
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
        u64::from(w),
        u64::from(h),
        u64::from(stride),
    ]
}

impl LatticeRays {
    fn new(camera: &Camera, size: (u32, u32), stride: u32) -> Self {
        let s = stride.max(1);
        let (w, h) = size;
        // As `PixelRays`, no table over an image too large (every query is then computed).
        let fits = u64::from(w) * u64::from(h) <= 1 << 21;
        let (w, h) = if fits { (w, h) } else { (0, 0) };
        let cols = w.div_ceil(s) as usize;
        let n = cols * h.div_ceil(s) as usize;
        Self {
            key: lattice_key(camera, size, stride),
            camera: *camera,
            stride: i64::from(s),
            width: i64::from(w),
            height: i64::from(h),
            cols,
            state: vec![0; n],
            values: vec![(0.0, 0.0); n],
        }
    }

    /// [`Camera::pixel_to_normalized`] at whole pixel `(x, y)`, bit for bit: looked up on the
    /// lattice (computed on first use), computed every time off it or outside the image.
    #[inline]
    pub fn at_pixel(&mut self, x: i64, y: i64) -> Option<(f64, f64)> {
        let s = self.stride;
        if x < 0 || y < 0 || x >= self.width || y >= self.height || x % s != 0 || y % s != 0 {
            return self
                .camera
                .pixel_to_normalized(Point2::new(x as f64, y as f64));
        }
        let k = (y / s) as usize * self.cols + (x / s) as usize;
        crate::camera::memo_normalized(&self.camera, &mut self.state, &mut self.values, k, x, y)
    }

    /// [`LatticeRays::at_pixel`] at lattice column `col` and row `row` (pixel
    /// `(col · stride, row · stride)`), without dividing by the stride.
    #[inline]
    pub fn at_node(&mut self, col: usize, row: usize) -> Option<(f64, f64)> {
        let (x, y) = (col as i64 * self.stride, row as i64 * self.stride);
        if x >= self.width || y >= self.height {
            return self
                .camera
                .pixel_to_normalized(Point2::new(x as f64, y as f64));
        }
        let k = row * self.cols + col;
        crate::camera::memo_normalized(&self.camera, &mut self.state, &mut self.values, k, x, y)
    }

    /// [`back_project`] of whole pixel `(x, y)` at `depth_m`, bit for bit.
    #[inline]
    pub fn back_project(&mut self, x: i64, y: i64, depth_m: f64) -> Option<Point3<f64>> {
        if !(depth_m.is_finite() && depth_m > 0.0) {
            return None;
        }
        let (a, b) = self.at_pixel(x, y)?;
        Some(Point3::new(a * depth_m, b * depth_m, depth_m))
    }

    /// [`LatticeRays::back_project`] of the pixel at lattice column `col` and row `row`.
    #[inline]
    pub fn back_project_node(
        &mut self,
        col: usize,
        row: usize,
        depth_m: f64,
    ) -> Option<Point3<f64>> {
        if !(depth_m.is_finite() && depth_m > 0.0) {
            return None;
        }
        let (a, b) = self.at_node(col, row)?;
        Some(Point3::new(a * depth_m, b * depth_m, depth_m))
    }
}

thread_local! {
    static LATTICE_RAYS: RefCell<Vec<LatticeRays>> = const { RefCell::new(Vec::new()) };
}

/// Runs `f` with this thread's table of the rays of `camera`'s pixels on the lattice of
/// `stride` over an image of `size` (`(width, height)`, px): the one kept since an earlier call
/// with the same camera (bit for bit), size and stride, or a new one (the thread keeps the last
/// four asked). Called again from inside `f`, the inner call gets a table of its own.
pub fn with_lattice_rays<R>(
    camera: &Camera,
    size: (u32, u32),
    stride: u32,
    f: impl FnOnce(&mut LatticeRays) -> R,
) -> R {
    LATTICE_RAYS.with(|cell| {
        let Ok(mut tables) = cell.try_borrow_mut() else {
            return f(&mut LatticeRays::new(camera, size, stride));
        };
        let key = lattice_key(camera, size, stride);
        // The most recently asked last.
        let table = match tables.iter().position(|t| t.key == key) {
            Some(i) => tables.remove(i),
            None => LatticeRays::new(camera, size, stride),
        };
        if tables.len() >= LATTICES {
            tables.remove(0);
        }
        tables.push(table);
        let last = tables.len() - 1;
        f(&mut tables[last])
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lattice's table gives the camera's own back-projection bit for bit, on and off its
    /// lattice, inside and outside the image, for several strides and cameras asked in turn
    /// (more than the thread keeps, so tables are dropped and built again).
    #[test]
    fn the_lattice_table_is_the_cameras_back_projection() {
        let lens = crate::collide::fixtures::strong_lens();
        let a = Camera::pinhole(900.0, 940.0, 646.0, 352.0)
            .unwrap()
            .with_distortion(lens);
        let b = Camera::pinhole(610.0, 612.0, 320.5, 240.5).unwrap();
        let mut c = b;
        c.cx = f64::NAN;
        for (cam, stride) in [
            (a, 4),
            (a, 5),
            (b, 4),
            (a, 3),
            (c, 4),
            (a, 4),
            (a, 1),
            (a, 5),
        ] {
            for (x, y) in [
                (0, 0),
                (1276, 716),
                (1279, 719),
                (640, 360),
                (641, 360),
                (4, 700),
                (1200, 650),
                (-4, 8),
                (1280, 8),
            ] {
                for z in [0.6, 1.25, 0.0, f64::NAN] {
                    for _ in 0..2 {
                        let want = cam.back_project(Point2::new(x as f64, y as f64), z);
                        let got = with_lattice_rays(&cam, (1280, 720), stride, |t| {
                            t.back_project(x, y, z)
                        });
                        assert_eq!(
                            want.map(|p| p.coords.map(f64::to_bits)),
                            got.map(|p| p.coords.map(f64::to_bits)),
                            "{x} {y} {z} stride {stride}"
                        );
                        let s = i64::from(stride);
                        if x >= 0 && y >= 0 && x % s == 0 && y % s == 0 {
                            let (col, row) = ((x / s) as usize, (y / s) as usize);
                            let node = with_lattice_rays(&cam, (1280, 720), stride, |t| {
                                t.back_project_node(col, row, z)
                            });
                            assert_eq!(
                                want.map(|p| p.coords.map(f64::to_bits)),
                                node.map(|p| p.coords.map(f64::to_bits)),
                                "node {col} {row} {z} stride {stride}"
                            );
                        }
                    }
                }
            }
        }
    }

    /// The table gives the camera's own back-projection bit for bit, for two cameras in turn
    /// (the second replaces the first) and again for the first.
    #[test]
    fn the_table_is_the_cameras_back_projection() {
        let lens = crate::collide::fixtures::strong_lens();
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
