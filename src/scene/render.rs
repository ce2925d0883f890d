//! Ray-cast RGB-D rendering with parry3d: one ray per pixel through [`Camera::ray`] (so lens
//! distortion is exact), against one BVH of the whole scene (a merged world-frame [`TriMesh`] with
//! a triangle → surface map), rows in parallel with rayon.
//!
//! - Exact depth: the `z` (camera frame) of the first hit, `z = t · r_z` for the unit ray `r`.
//! - Instances: the 16-bit id of the object hit (0 for the table, the box and misses).
//! - Colour: Lambertian, `albedo · (0.18 + 0.52 max(0, n·l) + 0.30 |n·v|)` with a fixed overhead
//!   light `l` and a headlight along the view ray `v`, albedo from the surface's colour and
//!   texture at the hit's local coordinates, encoded with gamma 1/2.2.
//!
//! The result is a pure function of the geometry and the camera, so the same inputs give the same
//! bytes whatever the thread count.

use image::RgbImage;
use nalgebra::{Isometry3, Point2, Point3, Vector3};
use parry3d::query::{Ray, RayCast};
use parry3d::shape::{CompositeShapeRef, TriMesh};
use rayon::prelude::*;

use super::objects::Texture;
use crate::camera::Camera;
use crate::io::DepthMap;
use crate::math::{from_glam, point_from_glam, point_to_glam, to_glam};
use crate::mesh::TriangleMesh;

/// Farthest depth a ray is followed, m.
pub const MAX_RANGE_M: f64 = 4.0;

/// A surface's appearance and where its texture coordinates come from.
#[derive(Debug, Clone)]
pub struct Surface {
    /// Instance id written to the instance image (0 = not an object).
    pub instance_id: u16,
    /// Base colour, linear RGB 0–1.
    pub colour: [f64; 3],
    /// Pattern, evaluated in the surface's local frame.
    pub texture: Texture,
    /// `local_from_world`, to evaluate the texture.
    pub local_from_world: Isometry3<f64>,
}

/// The scene as the renderer sees it.
pub struct SceneGeometry {
    mesh: TriMesh,
    owner: Vec<u32>,
    surfaces: Vec<Surface>,
    /// Each surface's own mesh in the world (for rendering one object alone).
    parts: Vec<TriMesh>,
}

/// Errors building the geometry.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RenderError {
    /// parry rejected a mesh.
    #[error("surface {surface}: invalid triangle mesh: {message}")]
    BadMesh {
        /// Index of the surface.
        surface: usize,
        /// parry's message.
        message: String,
    },
    /// The camera cannot produce a ray for a pixel (undistortion diverged).
    #[error("camera has no viewing ray at pixel ({x}, {y})")]
    NoRay {
        /// Column.
        x: u32,
        /// Row.
        y: u32,
    },
    /// The camera has no image size.
    #[error("camera has no image size")]
    NoSize,
}

fn to_trimesh(m: &TriangleMesh, surface: usize) -> Result<TriMesh, RenderError> {
    TriMesh::new(m.glam_vertices(), m.triangles.clone()).map_err(|e| RenderError::BadMesh {
        surface,
        message: format!("{e:?}"),
    })
}

impl SceneGeometry {
    /// Builds the BVH from `(world-frame mesh, surface)` pairs.
    pub fn new(items: Vec<(TriangleMesh, Surface)>) -> Result<Self, RenderError> {
        let mut merged = TriangleMesh::default();
        let mut owner = Vec::new();
        let mut surfaces = Vec::new();
        let mut parts = Vec::new();
        for (i, (m, s)) in items.into_iter().enumerate() {
            owner.extend(std::iter::repeat_n(i as u32, m.triangles.len()));
            parts.push(to_trimesh(&m, i)?);
            merged.append(&m);
            surfaces.push(s);
        }
        Ok(Self {
            mesh: to_trimesh(&merged, usize::MAX)?,
            owner,
            surfaces,
            parts,
        })
    }

    /// The surfaces, in the order given.
    pub fn surfaces(&self) -> &[Surface] {
        &self.surfaces
    }

    /// First hit of a world ray: `(t, surface index, world normal)`.
    #[inline]
    pub fn cast(
        &self,
        origin: Vector3<f64>,
        dir: Vector3<f64>,
        max_t: f64,
    ) -> Option<(f64, u32, Vector3<f64>)> {
        let ray = Ray::new(to_glam(&origin), to_glam(&dir));
        // The nearest triangle without computing every candidate's normal, then its normal.
        let (tri, t) = CompositeShapeRef(&self.mesh).cast_local_ray(&ray, max_t as f32, true)?;
        let s = *self.owner.get(tri as usize)?;
        let n = self.mesh.triangle(tri).scaled_normal().normalize_or_zero();
        Some((f64::from(t), s, from_glam(n)))
    }

    /// Whether anything lies on the open segment from `a` to `b` (both world points), ignoring
    /// `skip_m` at each end.
    #[inline]
    pub fn blocked(&self, a: &Point3<f64>, b: &Point3<f64>, skip_m: f64) -> bool {
        let d = b - a;
        let len = d.norm();
        if len <= 2.0 * skip_m {
            return false;
        }
        let dir = d / len;
        let ray = Ray::new(point_to_glam(&(a + dir * skip_m)), to_glam(&dir));
        self.mesh
            .cast_local_ray(&ray, (len - 2.0 * skip_m) as f32, true)
            .is_some()
    }
}

/// Per-pixel unit viewing rays (camera frame) of a camera with a known size; computed once per
/// camera since undistortion is iterative.
#[derive(Debug, Clone)]
pub struct RayGrid {
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// Row-major unit rays.
    pub rays: Vec<Vector3<f64>>,
}

impl RayGrid {
    /// The rays through every pixel centre.
    pub fn new(cam: &Camera) -> Result<Self, RenderError> {
        let (Some(w), Some(h)) = (cam.width, cam.height) else {
            return Err(RenderError::NoSize);
        };
        let rows: Vec<Result<Vec<Vector3<f64>>, RenderError>> = (0..h)
            .into_par_iter()
            .map(|y| {
                (0..w)
                    .map(|x| {
                        cam.ray(Point2::new(f64::from(x), f64::from(y)))
                            .map(|r| r.into_inner())
                            .ok_or(RenderError::NoRay { x, y })
                    })
                    .collect()
            })
            .collect();
        let mut rays = Vec::with_capacity(w as usize * h as usize);
        for r in rows {
            rays.extend(r?);
        }
        Ok(Self {
            width: w,
            height: h,
            rays,
        })
    }
}

/// What one render produces.
#[derive(Debug, Clone)]
pub struct Rendered {
    /// Colour image.
    pub rgb: RgbImage,
    /// Exact depth (camera `z`), m; 0 where nothing was hit.
    pub depth_exact: DepthMap,
    /// Instance id per pixel, row-major (0 = background).
    pub instances: Vec<u16>,
    /// World hit point per pixel (`None` on a miss), for the stereo-shadow test.
    pub hits: Vec<Option<Point3<f64>>>,
}

fn shade(
    geom: &SceneGeometry,
    s: u32,
    p: &Point3<f64>,
    n: Vector3<f64>,
    v: Vector3<f64>,
) -> [u8; 3] {
    let surf = &geom.surfaces[s as usize];
    let local = surf.local_from_world * p;
    let albedo = surf.texture.albedo(surf.colour, &local);
    let n = if n.dot(&v) > 0.0 { -n } else { n };
    let light = Vector3::new(0.3, -0.25, 1.0).normalize();
    let k = 0.18 + 0.52 * n.dot(&light).max(0.0) + 0.30 * n.dot(&-v).abs();
    albedo.map(|a| ((a * k).clamp(0.0, 1.0).powf(1.0 / 2.2) * 255.0).round() as u8)
}

/// One pixel's result: depth, instance id, colour, world hit point.
type PixelOut = (f32, u16, [u8; 3], Option<Point3<f64>>);

/// Renders the scene seen by a camera at `world_from_camera` through `rays`.
pub fn render(
    geom: &SceneGeometry,
    rays: &RayGrid,
    world_from_camera: &Isometry3<f64>,
) -> Rendered {
    let (w, h) = (rays.width as usize, rays.height as usize);
    let origin = world_from_camera.translation.vector;
    let rows: Vec<Vec<PixelOut>> = (0..h)
        .into_par_iter()
        .map(|y| {
            (0..w)
                .map(|x| {
                    let rc = rays.rays[y * w + x];
                    let dir = world_from_camera.rotation * rc;
                    match geom.cast(origin, dir, MAX_RANGE_M / rc.z.max(1e-3)) {
                        Some((t, s, n)) => {
                            let p = Point3::from(origin + dir * t);
                            let c = shade(geom, s, &p, n, dir);
                            (
                                (t * rc.z) as f32,
                                geom.surfaces[s as usize].instance_id,
                                c,
                                Some(p),
                            )
                        }
                        None => (0.0, 0, [20, 20, 24], None),
                    }
                })
                .collect()
        })
        .collect();
    let mut rgb = RgbImage::new(w as u32, h as u32);
    let mut depth = Vec::with_capacity(w * h);
    let mut instances = Vec::with_capacity(w * h);
    let mut hits = Vec::with_capacity(w * h);
    for (y, row) in rows.into_iter().enumerate() {
        for (x, (d, id, c, p)) in row.into_iter().enumerate() {
            rgb.put_pixel(x as u32, y as u32, image::Rgb(c));
            depth.push(d);
            instances.push(id);
            hits.push(p);
        }
    }
    Rendered {
        rgb,
        depth_exact: DepthMap::from_metres(w as u32, h as u32, depth),
        instances,
        hits,
    }
}

/// Pixels covered by surface `surface` when rendered alone (nothing in front of it), given the
/// full render `seen` from the same camera: pixels already showing it count without a ray, and
/// pixels whose first hit lies beyond the surface's farthest vertex cannot show it; only the rest
/// of its projected bounding box is ray cast.
pub fn pixels_alone(
    geom: &SceneGeometry,
    surface: usize,
    cam: &Camera,
    rays: &RayGrid,
    world_from_camera: &Isometry3<f64>,
    seen: &Rendered,
) -> usize {
    let id = geom.surfaces[surface].instance_id;
    let part = &geom.parts[surface];
    let (w, h) = (rays.width as i64, rays.height as i64);
    // Bounding box of the projected vertices, with a margin for the distortion between them.
    let camera_from_world = world_from_camera.inverse();
    let (mut x0, mut y0, mut x1, mut y1) = (i64::MAX, i64::MAX, i64::MIN, i64::MIN);
    let eye = Point3::from(world_from_camera.translation.vector);
    let mut far_m = 0.0f64;
    for v in part.vertices() {
        far_m = far_m.max((point_from_glam(*v) - eye).norm());
        let pc = camera_from_world * point_from_glam(*v);
        let Some(px) = cam.project(&pc) else {
            return full_count(part, rays, world_from_camera);
        };
        x0 = x0.min(px.x.floor() as i64);
        y0 = y0.min(px.y.floor() as i64);
        x1 = x1.max(px.x.ceil() as i64);
        y1 = y1.max(px.y.ceil() as i64);
    }
    let (x0, y0, x1, y1) = (
        (x0 - 3).max(0),
        (y0 - 3).max(0),
        (x1 + 3).min(w - 1),
        (y1 + 3).min(h - 1),
    );
    if x0 > x1 || y0 > y1 {
        return 0;
    }
    let origin = to_glam(&world_from_camera.translation.vector);
    (y0..=y1)
        .into_par_iter()
        .map(|y| {
            (x0..=x1)
                .filter(|&x| {
                    let i = (y * w + x) as usize;
                    if id != 0 && seen.instances[i] == id {
                        return true;
                    }
                    if seen.hits[i].is_some_and(|p| (p - eye).norm() > far_m + 1e-4) {
                        return false;
                    }
                    let rc = rays.rays[i];
                    let dir = to_glam(&(world_from_camera.rotation * rc));
                    part.cast_local_ray(&Ray::new(origin, dir), MAX_RANGE_M as f32 * 2.0, true)
                        .is_some()
                })
                .count()
        })
        .sum()
}

fn full_count(part: &TriMesh, rays: &RayGrid, world_from_camera: &Isometry3<f64>) -> usize {
    let origin = to_glam(&world_from_camera.translation.vector);
    rays.rays
        .par_iter()
        .filter(|rc| {
            let dir = to_glam(&(world_from_camera.rotation * **rc));
            part.cast_local_ray(&Ray::new(origin, dir), MAX_RANGE_M as f32 * 2.0, true)
                .is_some()
        })
        .count()
}
