//! Analytic scenes for the grasp tests and bench: solids on a table seen from straight above by a
//! 1280×720 pinhole camera, their depth maps by exact ray casting, and their profiles from the
//! known geometry (no dependence on the measuring core).
#![allow(dead_code)]

use girth::camera::Camera;
use girth::gripper::Gripper;
use girth::io::{DepthMap, Mask};
use girth::measure::{Profile, Segment, SkeletonMode};
use nalgebra::{Point2, Point3};

/// Table plane depth, metres.
pub const TABLE_Z: f64 = 0.70;

pub fn camera() -> Camera {
    Camera::pinhole(900.0, 900.0, 639.5, 359.5)
        .unwrap()
        .with_size(1280, 720)
}

/// A Franka-like box gripper: 0–80 mm, 50 mm fingers 20 mm wide and 10 mm thick, 20 mm pads.
pub fn franka_like() -> Gripper {
    Gripper::parallel_boxes("franka-like", 0.08, 0.05, 0.02, 0.01, 0.02, 0.02, 70.0)
}

/// A solid of revolution about a line parallel to the camera x axis through `(y0, zc)`, over
/// `x ∈ [x0, x1]`, radius `r(x)`.
#[derive(Clone, Copy)]
pub struct Revolution {
    pub x0: f64,
    pub x1: f64,
    pub y0: f64,
    pub zc: f64,
    pub r: fn(f64) -> f64,
    pub r_max: f64,
}

impl Revolution {
    /// Lying on the table: axis at `TABLE_Z − r_max`.
    pub fn lying(x0: f64, x1: f64, y0: f64, r: fn(f64) -> f64, r_max: f64) -> Self {
        Self {
            x0,
            x1,
            y0,
            zc: TABLE_Z - r_max,
            r,
            r_max,
        }
    }
    fn inside(&self, p: Point3<f64>) -> bool {
        p.x >= self.x0
            && p.x <= self.x1
            && (p.y - self.y0).powi(2) + (p.z - self.zc).powi(2) <= (self.r)(p.x).powi(2)
    }
    fn aabb(&self) -> ([f64; 3], [f64; 3]) {
        (
            [self.x0, self.y0 - self.r_max, self.zc - self.r_max],
            [self.x1, self.y0 + self.r_max, self.zc + self.r_max],
        )
    }
}

/// An axis-aligned box.
#[derive(Clone, Copy)]
pub struct Cuboid {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

fn slab(dir: [f64; 3], lo: [f64; 3], hi: [f64; 3]) -> Option<(f64, f64)> {
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    for k in 0..3 {
        if dir[k].abs() < 1e-15 {
            if 0.0 < lo[k] || 0.0 > hi[k] {
                return None;
            }
            continue;
        }
        let (a, b) = (lo[k] / dir[k], hi[k] / dir[k]);
        t0 = t0.max(a.min(b));
        t1 = t1.min(a.max(b));
    }
    (t0 <= t1).then_some((t0, t1))
}

/// Depth map (z of the first hit) and the mask of the revolution solid (object 0).
pub fn render(cam: &Camera, object: &Revolution, boxes: &[Cuboid]) -> (DepthMap, Mask) {
    let (w, h) = (cam.width.unwrap(), cam.height.unwrap());
    let mut depth = DepthMap::empty(w, h);
    let mut mask = Mask::new(w, h);
    let (lo, hi) = object.aabb();
    for v in 0..h {
        for u in 0..w {
            let ray = cam.ray(Point2::new(f64::from(u), f64::from(v))).unwrap();
            // Ray parameter t along the unnormalised direction (a, b, 1): t is the depth z.
            let d = [ray.x / ray.z, ray.y / ray.z, 1.0];
            let mut best = TABLE_Z;
            let mut is_obj = false;
            for b in boxes {
                if let Some((t0, _)) = slab(d, b.min, b.max)
                    && t0 < best
                {
                    best = t0;
                }
            }
            if let Some((t0, t1)) = slab(d, lo, hi)
                && t0 < best
            {
                let at = |t: f64| Point3::new(d[0] * t, d[1] * t, t);
                let step = 2e-4;
                let mut t = t0;
                while t <= t1.min(best) {
                    if object.inside(at(t)) {
                        let (mut a, mut b) = ((t - step).max(t0), t);
                        if object.inside(at(a)) {
                            b = a;
                        }
                        for _ in 0..30 {
                            let m = 0.5 * (a + b);
                            if object.inside(at(m)) { b = m } else { a = m }
                        }
                        if b < best {
                            best = b;
                            is_obj = true;
                        }
                        break;
                    }
                    t += step;
                }
            }
            depth.set(u, v, best as f32);
            if is_obj {
                mask.put_pixel(u, v, image::Luma([255]));
            }
        }
    }
    (depth, mask)
}

/// The profile of the revolution solid from its geometry: `n` segments at
/// `x_k = x0 + (k + ½)(x1 − x0)/n`, each with the cross-section's centre, diameter and the two
/// silhouette points (the tangent points of the viewing rays to the cross-section circle).
pub fn profile(cam: &Camera, object: &Revolution, n: usize) -> Profile {
    let mut segments = Vec::with_capacity(n);
    let len = object.x1 - object.x0;
    for k in 0..n {
        let x = object.x0 + (k as f64 + 0.5) * len / n as f64;
        let r = (object.r)(x);
        // Tangent points from the optical centre to the circle in the (y, z) plane.
        let (cy, cz) = (object.y0, object.zc);
        let d = cy.hypot(cz);
        let alpha = (r / d).asin();
        let t = (d * d - r * r).sqrt();
        let (ey, ez) = (cy / d, cz / d);
        let tang = |s: f64| {
            let (c, sn) = (alpha.cos(), s * alpha.sin());
            Point3::new(x, t * (ey * c - ez * sn), t * (ey * sn + ez * c))
        };
        let (e1, e2) = (tang(1.0), tang(-1.0));
        let (p1, p2) = (cam.project(&e1).unwrap(), cam.project(&e2).unwrap());
        let mid = Point3::new(x, cy, cz);
        let sk = cam.project(&mid).unwrap();
        segments.push(Segment {
            index: k,
            skeleton_px: [sk.x, sk.y],
            p1: [p1.x, p1.y],
            p2: [p2.x, p2.y],
            depth_m: Some([e1.z, e2.z]),
            valid: true,
            diameter_m: Some(2.0 * r),
            midpoint_m: Some([mid.x, mid.y, mid.z]),
            ends_m: Some([[e1.x, e1.y, e1.z], [e2.x, e2.y, e2.z]]),
        });
    }
    // Frustum stack: volume and centroid along the axis.
    let (mut vol, mut moment, mut length) = (0.0, 0.0, 0.0);
    for w in segments.windows(2) {
        let (a, b) = (w[0].midpoint_m.unwrap(), w[1].midpoint_m.unwrap());
        let (ra, rb) = (
            w[0].diameter_m.unwrap() / 2.0,
            w[1].diameter_m.unwrap() / 2.0,
        );
        let l = b[0] - a[0];
        let v = std::f64::consts::PI * l * (ra * ra + ra * rb + rb * rb) / 3.0;
        let from_a =
            l * (ra * ra + 2.0 * ra * rb + 3.0 * rb * rb) / (4.0 * (ra * ra + ra * rb + rb * rb));
        vol += v;
        moment += v * (a[0] + from_a);
        length += l;
    }
    let outline: Vec<[f64; 2]> = segments
        .iter()
        .map(|s| s.p1)
        .chain(segments.iter().rev().map(|s| s.p2))
        .collect();
    Profile {
        mode: SkeletonMode::Rod,
        diameters_m: segments.iter().map(|s| s.diameter_m.unwrap()).collect(),
        length_m: length,
        volume_m3: vol,
        centroid_m: [moment / vol, object.y0, object.zc],
        skeleton_px: segments.iter().map(|s| s.skeleton_px).collect(),
        outline_px: outline,
        ends: Vec::new(),
        cuboid: None,
        shape: Default::default(),
        segments,
    }
}

pub fn cylinder_r30(_: f64) -> f64 {
    0.03
}

/// A 30 mm-radius, 120 mm cylinder lying across the image centre, axis along camera x.
pub fn cylinder() -> Revolution {
    Revolution::lying(-0.06, 0.06, 0.0, cylinder_r30, 0.03)
}

/// The planner's defaults without the hold model's threshold and the pad gates: tests of the
/// geometry (contacts, collisions, approaches) keep every collision-free grasp, whatever the
/// fitted model or the predicted pad contacts say (those are tests/grasp_pads.rs').
#[allow(dead_code)]
pub fn geometry_opts() -> girth::grasp::plan::PlanOptions {
    let mut o = girth::grasp::plan::PlanOptions::default();
    o.score.min_score = 0.0;
    o.score.pad_gates = false;
    o
}

/// An analytic frame of one solid: `object` and `boxes` on the table seen by [`camera`]
/// ([`render`]), and `object`'s [`profile`] in `n` segments — the camera, the depth map, the
/// solid's mask, the profile.
pub fn seen(object: &Revolution, boxes: &[Cuboid], n: usize) -> (Camera, DepthMap, Mask, Profile) {
    let cam = camera();
    let (depth, mask) = render(&cam, object, boxes);
    let prof = profile(&cam, object, n);
    (cam, depth, mask, prof)
}

/// The planner's input for one object and no container: the target mask if given.
pub fn lone_input<'a>(
    profile: &'a Profile,
    depth: &'a DepthMap,
    camera: &'a Camera,
    gripper: &'a Gripper,
    target: Option<&'a Mask>,
) -> girth::grasp::plan::PlanInput<'a> {
    girth::grasp::plan::PlanInput {
        profile,
        depth,
        camera,
        gripper,
        target,
        container: &[],
    }
}

/// girth's collision scene of `input`'s depth map (its target, its container) under the given
/// scene and collision options.
pub fn depth_scene(
    input: &girth::grasp::plan::PlanInput,
    scene: &girth::collide::SceneOptions,
    collide: &girth::collide::CollideOptions,
) -> girth::collide::Scene {
    input.scene(scene, collide).unwrap()
}

/// The plan of one object alone on the table (no container) with [`geometry_opts`].
pub fn plan_alone(
    profile: &Profile,
    depth: &DepthMap,
    camera: &Camera,
    gripper: &Gripper,
    mask: &Mask,
) -> girth::grasp::plan::Plan {
    let input = lone_input(profile, depth, camera, gripper, Some(mask));
    girth::grasp::plan::plan(&input, &geometry_opts()).unwrap()
}
