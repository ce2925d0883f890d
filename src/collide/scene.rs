//! The gripper against the scene, with parry3d.
//!
//! **Scene** ([`Scene::from_depth`]): the depth map as a triangle mesh in the camera frame. Pixels
//! are sampled on a grid of `stride` px, chosen so that a cell is about
//! [`SceneOptions::cell_m`] at the object's depth (`stride = round(cell_m · fx / z)`, at least
//! 1); each grid pixel with depth is back-projected with the camera, and each grid square gives
//! two triangles unless a vertex is missing. A square whose depths differ by more than
//! [`SceneOptions::max_jump`] of the nearest one spans a depth discontinuity (the occluding edge of
//! an object over the table): it is not a surface, but with [`SceneOptions::close_shadows`] (the
//! default) it is still joined, as a wall that closes the volume hidden behind the occluding edge,
//! so the unseen space counts as occupied and a finger cannot slip into a neighbour's occlusion
//! shadow (unknown space is an obstacle, as safe planners treat it); without it such squares are
//! left open. The target's own pixels are removed, the mask first dilated by
//! [`SceneOptions::target_dilate_px`] so its silhouette edge (mixed pixels) goes too. An optional
//! container (cuboids with poses) is added as parry cuboids.
//!
//! **Region**: only pixels inside the object's bounding box grown by the gripper's reach are
//! meshed. A scene point that can touch the gripper on any checked approach lies within
//! `R = R_g + d_a` of the object's centre line, where `R_g` is the radius of the sphere about
//! the TCP that holds every gripper shape at full opening and `d_a` the approach distance;
//! projected at the nearest depth it can have (`z_min − R`), that is `R · f / (z_min − R)` px
//! (the whole image when `z_min ≤ R`). Points outside cannot matter; a test checks it.
//!
//! **Check** ([`check`]): the gripper opened to `width + clearance` (clamped to its maximum
//! opening) at the hand pose must not intersect the scene, nor along a straight approach from
//! [`CollideOptions::approach_m`] back: each gripper shape is cast (parry `cast_shapes`,
//! conservative advancement, exact) from the retreated pose along the approach to the grasp
//! pose, so the whole swept volume is covered, not samples of it. When the preferred approach
//! collides, other poses are tried ([`approach_poses`]): approaches turned about the closing axis
//! by ±`step`, ±2·`step`, …, and (round sections, [`CollideOptions::roll`]) the whole grasp
//! rolled about the object's axis by ±`step`, … ([`Candidate::rolled`]: closing axis, contacts
//! and normals turn round the section), each rolled grasp turned again, all while the approach
//! stays within [`CollideOptions::max_tilt_deg`] of the viewing direction; the free one least
//! tilted from the view is kept. A sweep whose first contact comes in its last few millimetres
//! is stopped short by raising the TCP while the pads still hold the object within the
//! friction cone (see [`check`]).
//!
//! The mesh is built once per frame and reused by every candidate: cut into tiles, each with its
//! own BVH, built the first time a swept volume reaches it (see [`Scene`]). Limits: the mesh is a
//! surface, so a shape wholly behind it (below the table, inside a neighbour's shadow) without
//! crossing it is not caught; the straight approach from outside always crosses it first. The
//! target itself is not an obstacle (its far side is unseen), so a palm that would hit the
//! object's top is not rejected here.

use std::sync::OnceLock;

use image::GrayImage;
use nalgebra::{Isometry3, Point2, Unit, Vector3};
use parry3d::math::{Pose, Vector};
use parry3d::query::{ShapeCastOptions, cast_shapes, intersection_test};
use parry3d::shape::{Shape, SharedShape, TriMesh};
use serde::Serialize;

use super::Gripper;
use super::candidate::Candidate;
use crate::camera::Camera;
use crate::io::DepthMap;
use crate::math::{point_to_glam, pose_to_glam, to_glam};
use crate::measure::Profile;

/// Errors building the collision scene.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CollideError {
    /// The target mask and the depth map differ in size.
    #[error("target mask is {mask_w}×{mask_h} px but the depth map is {depth_w}×{depth_h} px")]
    MaskSize {
        /// Mask width.
        mask_w: u32,
        /// Mask height.
        mask_h: u32,
        /// Depth width.
        depth_w: u32,
        /// Depth height.
        depth_h: u32,
    },
    /// A container box has a non-positive or non-finite half extent.
    #[error(
        "container box {index} has half extents {half_extents_m:?} m; each must be finite and > 0"
    )]
    BadBox {
        /// Index in the container list.
        index: usize,
        /// Its half extents.
        half_extents_m: [f64; 3],
    },
    /// An option is out of range.
    #[error("grasp option {field} = {value} is invalid ({why})")]
    BadOption {
        /// The option.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The valid range.
        why: &'static str,
    },
}

/// A box of the container (a tote's wall or floor), camera frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContainerBox {
    /// Centre and orientation, camera frame.
    pub pose: Isometry3<f64>,
    /// Half extents along the box's own x, y, z, metres.
    pub half_extents_m: [f64; 3],
}

/// How the scene mesh is built.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct SceneOptions {
    /// Mesh cell size at the object's depth, metres (default 0.003: a third of a typical 10 mm
    /// finger, so a finger cannot pass between samples).
    pub cell_m: f64,
    /// Largest relative depth step joined by a triangle (default 0.03: 2 cm at 0.7 m, far above
    /// a D415's 1 mm noise or a 45° surface's step over a 3 mm cell, below an object's height).
    pub max_jump: f64,
    /// Dilation of the target mask before its pixels are removed, px (default 2).
    pub target_dilate_px: u32,
    /// Mesh only the region the gripper can reach (default true); false meshes the whole frame.
    pub region: bool,
    /// Join squares across depth jumps as walls closing the occluded volume (default true).
    pub close_shadows: bool,
}

impl Default for SceneOptions {
    fn default() -> Self {
        Self {
            cell_m: 0.003,
            max_jump: 0.03,
            target_dilate_px: 2,
            region: true,
            close_shadows: true,
        }
    }
}

/// How grasps are checked.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
#[serde(default)]
pub struct CollideOptions {
    /// Opening beyond the grasp width, metres (default 0.01: 5 mm per side, above a D415's
    /// ~2 mm edge error at 0.7 m plus the fit's 0.7 %, so the open fingers clear the object).
    pub clearance_m: f64,
    /// Straight approach distance checked before the grasp pose, metres (default 0.10).
    pub approach_m: f64,
    /// Largest angle between a tried approach and the viewing direction, degrees (default 60).
    pub max_tilt_deg: f64,
    /// Step between tried approaches, about the closing axis and (rolls) about the object's
    /// axis, degrees (default 10).
    pub step_deg: f64,
    /// Also roll the whole grasp about the object's axis (round sections only; default true).
    pub roll: bool,
    /// Stop short of a late contact by raising the TCP, while the pads still hold the object
    /// within the friction cone (default true; see [`check`]).
    pub raise: bool,
}

impl Default for CollideOptions {
    fn default() -> Self {
        Self {
            clearance_m: 0.01,
            approach_m: 0.10,
            max_tilt_deg: 60.0,
            step_deg: 10.0,
            roll: true,
            raise: true,
        }
    }
}

/// The collision scene of one frame: the depth mesh and the container.
///
/// The mesh is cut into tiles of [`TILE_CELLS`]² grid squares, each its own parry [`TriMesh`]
/// with its own BVH, built the first time a query's swept volume reaches it and kept for every
/// later query of the frame. A query visits only the tiles under the image of its swept volume's
/// bounding box (a box in front of the camera projects inside the hull of its corners' images;
/// a triangle is in the tile of its grid square), so the answer is the one the whole mesh gives,
/// and a frame costs only the tiles the gripper can reach.
pub struct Scene {
    camera: Camera,
    grid: Grid,
    tiles: Vec<OnceLock<Option<TriMesh>>>,
    tiles_x: usize,
    /// Container boxes.
    pub boxes: Vec<(Pose, SharedShape)>,
    /// Meshed pixel region `[x0, y0, x1, y1]` (inclusive-exclusive).
    pub region_px: [u32; 4],
    /// Grid stride used, px.
    pub stride_px: u32,
}

/// Grid squares per tile side.
pub const TILE_CELLS: usize = 16;

/// The back-projected grid: node `(i, j)` is pixel `(x0 + i·stride, y0 + j·stride)`.
struct Grid {
    x0: u32,
    y0: u32,
    nx: usize,
    ny: usize,
    stride: u32,
    /// Node positions (camera frame); `None` without depth or on the target.
    nodes: Vec<Option<Vector>>,
    max_jump: f32,
    close_shadows: bool,
}

impl Grid {
    /// The triangles of grid squares `[i0, i1) × [j0, j1)` as a mesh.
    fn mesh(&self, i0: usize, i1: usize, j0: usize, j1: usize) -> Option<TriMesh> {
        let mut verts: Vec<Vector> = Vec::new();
        let mut tris: Vec<[u32; 3]> = Vec::new();
        let w = i1 + 1 - i0;
        let mut local = vec![u32::MAX; w * (j1 + 1 - j0)];
        for j in j0..j1.min(self.ny.saturating_sub(1)) {
            for i in i0..i1.min(self.nx.saturating_sub(1)) {
                let q = [(i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)];
                let Some(p) = q
                    .iter()
                    .map(|&(a, b)| self.nodes[b * self.nx + a])
                    .collect::<Option<Vec<_>>>()
                else {
                    continue;
                };
                let (lo, hi) = p
                    .iter()
                    .fold((f32::MAX, f32::MIN), |(l, h), v| (l.min(v.z), h.max(v.z)));
                if hi - lo > self.max_jump * lo && !self.close_shadows {
                    continue;
                }
                let mut id = [0u32; 4];
                for (k, &(a, b)) in q.iter().enumerate() {
                    let slot = &mut local[(b - j0) * w + (a - i0)];
                    if *slot == u32::MAX {
                        *slot = verts.len() as u32;
                        verts.push(p[k]);
                    }
                    id[k] = *slot;
                }
                tris.push([id[0], id[2], id[1]]);
                tris.push([id[1], id[2], id[3]]);
            }
        }
        if tris.is_empty() {
            None
        } else {
            TriMesh::new(verts, tris).ok()
        }
    }
}

impl std::fmt::Debug for Scene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Scene")
            .field("tiles", &self.tiles.len())
            .field(
                "tiles_built",
                &self.tiles.iter().filter(|t| t.get().is_some()).count(),
            )
            .field("boxes", &self.boxes.len())
            .field("region_px", &self.region_px)
            .field("stride_px", &self.stride_px)
            .finish()
    }
}

/// Radius of the sphere about the TCP that holds every gripper shape at full opening, metres.
pub fn gripper_radius_m(gripper: &Gripper) -> f64 {
    gripper
        .shapes_at(gripper.max_width_m)
        .iter()
        .map(|(pose, shape)| {
            let aabb = shape.compute_local_aabb();
            let c = (aabb.mins + aabb.maxs) * 0.5;
            let half = (aabb.maxs - aabb.mins) * 0.5;
            let centre =
                pose * nalgebra::Point3::new(f64::from(c.x), f64::from(c.y), f64::from(c.z));
            centre.coords.norm() + f64::from(half.length())
        })
        .fold(0.0, f64::max)
}

/// The pixel region the gripper can reach around the object (see the module docs).
pub fn reach_region(
    profile: &Profile,
    camera: &Camera,
    size: (u32, u32),
    reach_m: f64,
) -> [u32; 4] {
    let whole = [0, 0, size.0, size.1];
    let mut pts: Vec<[f64; 2]> = profile.outline_px.clone();
    let mut z_min = f64::INFINITY;
    for s in profile.segments.iter().filter(|s| s.valid) {
        pts.push(s.p1);
        pts.push(s.p2);
        for e in s.ends_m.iter().flatten().chain(s.midpoint_m.iter()) {
            z_min = z_min.min(e[2]);
        }
    }
    if pts.is_empty() || !z_min.is_finite() {
        return whole;
    }
    // The object's near side is at most one radius in front of its axis.
    let r_obj = profile.diameters_m.iter().copied().fold(0.0, f64::max) / 2.0;
    let z_near = z_min - r_obj - reach_m;
    if z_near <= 1e-3 {
        return whole;
    }
    let grow = reach_m * camera.fx.max(camera.fy) / z_near;
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for p in &pts {
        x0 = x0.min(p[0]);
        y0 = y0.min(p[1]);
        x1 = x1.max(p[0]);
        y1 = y1.max(p[1]);
    }
    let clamp = |v: f64, hi: u32| v.clamp(0.0, f64::from(hi)) as u32;
    [
        clamp((x0 - grow).floor(), size.0),
        clamp((y0 - grow).floor(), size.1),
        clamp((x1 + grow).ceil() + 1.0, size.0),
        clamp((y1 + grow).ceil() + 1.0, size.1),
    ]
}

impl Scene {
    /// Builds the scene of one frame for grasping the object of `profile` with `gripper`
    /// (see the module docs). `target` is the object's mask (its pixels are removed), `container`
    /// optional boxes.
    #[allow(clippy::too_many_arguments)]
    pub fn from_depth(
        depth: &DepthMap,
        camera: &Camera,
        profile: &Profile,
        gripper: &Gripper,
        target: Option<&GrayImage>,
        container: &[ContainerBox],
        scene_opts: &SceneOptions,
        collide_opts: &CollideOptions,
    ) -> Result<Self, CollideError> {
        let (w, h) = depth.dimensions();
        if let Some(m) = target
            && m.dimensions() != (w, h)
        {
            return Err(CollideError::MaskSize {
                mask_w: m.width(),
                mask_h: m.height(),
                depth_w: w,
                depth_h: h,
            });
        }
        for (field, value) in [
            ("cell_m", scene_opts.cell_m),
            ("max_jump", scene_opts.max_jump),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(CollideError::BadOption {
                    field,
                    value,
                    why: "must be finite and > 0",
                });
            }
        }
        let mut boxes = Vec::with_capacity(container.len());
        for (index, b) in container.iter().enumerate() {
            let he = b.half_extents_m;
            if !he.iter().all(|v| v.is_finite() && *v > 0.0) {
                return Err(CollideError::BadBox {
                    index,
                    half_extents_m: he,
                });
            }
            boxes.push((
                pose_to_glam(&b.pose),
                SharedShape::cuboid(he[0] as f32, he[1] as f32, he[2] as f32),
            ));
        }
        let reach = gripper_radius_m(gripper) + collide_opts.approach_m;
        let region = if scene_opts.region {
            reach_region(profile, camera, (w, h), reach)
        } else {
            [0, 0, w, h]
        };
        let z_obj = profile.centroid_m[2];
        let z_obj = if z_obj.is_finite() && z_obj > 0.0 {
            z_obj
        } else {
            1.0
        };
        let stride = ((scene_opts.cell_m * camera.fx / z_obj).round() as u32).max(1);
        let grid = build_grid(depth, camera, target, region, stride, scene_opts);
        let tiles_x = grid.nx.div_ceil(TILE_CELLS).max(1);
        let tiles_y = grid.ny.div_ceil(TILE_CELLS).max(1);
        let tiles = (0..tiles_x * tiles_y).map(|_| OnceLock::new()).collect();
        Ok(Self {
            camera: *camera,
            grid,
            tiles,
            tiles_x,
            boxes,
            region_px: region,
            stride_px: stride,
        })
    }

    /// The tile meshes under the image of a camera-frame box `[mins, maxs]`, built on first use.
    fn tiles_under(&self, mins: Vector, maxs: Vector, all: bool) -> Vec<&TriMesh> {
        let g = &self.grid;
        let (tx, ty) = (self.tiles_x, self.tiles.len() / self.tiles_x);
        let mut range = (0, tx, 0, ty);
        if mins.z > 1e-3 && !all {
            let (mut u0, mut v0, mut u1, mut v1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
            for k in 0..8 {
                let c = nalgebra::Point3::new(
                    f64::from(if k & 1 == 0 { mins.x } else { maxs.x }),
                    f64::from(if k & 2 == 0 { mins.y } else { maxs.y }),
                    f64::from(if k & 4 == 0 { mins.z } else { maxs.z }),
                );
                if let Some(px) = self.camera.project(&c) {
                    (u0, v0, u1, v1) = (u0.min(px.x), v0.min(px.y), u1.max(px.x), v1.max(px.y));
                }
            }
            // A lens's distortion bends the box's edges: two grid squares of margin.
            let pad = 2.0 * f64::from(g.stride) + 2.0;
            let s = f64::from(g.stride);
            let cell = |p: f64, o: u32| ((p - f64::from(o)) / s).floor();
            let (i0, i1) = (cell(u0 - pad, g.x0), cell(u1 + pad, g.x0));
            let (j0, j1) = (cell(v0 - pad, g.y0), cell(v1 + pad, g.y0));
            let t = |c: f64, n: usize| (c.max(0.0) as usize / TILE_CELLS).min(n);
            if i1 < 0.0 || j1 < 0.0 {
                return Vec::new();
            }
            range = (
                t(i0, tx),
                (t(i1, tx) + 1).min(tx),
                t(j0, ty),
                (t(j1, ty) + 1).min(ty),
            );
        }
        let mut out = Vec::new();
        for tj in range.2..range.3 {
            for ti in range.0..range.1 {
                let tile = self.tiles[tj * tx + ti].get_or_init(|| {
                    let (i0, j0) = (ti * TILE_CELLS, tj * TILE_CELLS);
                    g.mesh(i0, i0 + TILE_CELLS, j0, j0 + TILE_CELLS)
                });
                if let Some(m) = tile {
                    out.push(m);
                }
            }
        }
        out
    }

    /// Whether `shape` moving from `start` by `travel` (camera frame, metres) touches the scene.
    fn sweep_hits(&self, start: &Pose, travel: Vector, shape: &dyn Shape, all: bool) -> bool {
        let opts = ShapeCastOptions {
            max_time_of_impact: 1.0,
            ..Default::default()
        };
        let end = Pose::from_parts(start.translation + travel, start.rotation);
        // The cast reports a shape that starts penetrating at t = 0 and one that ends touching
        // at t ≤ 1, so it covers the grasp pose too; with no travel, an intersection test is the
        // whole question. A pair parry cannot test counts as a hit.
        let still = travel.length_squared() == 0.0;
        let hits = |pose2: &Pose, other: &dyn Shape| {
            if still {
                intersection_test(&end, shape, pose2, other).map_or(true, |r| r.intersecting)
            } else {
                cast_shapes(start, travel, shape, pose2, Vector::ZERO, other, opts)
                    .map_or(true, |hit| hit.is_some())
            }
        };
        let (a, b) = (shape.compute_aabb(start), shape.compute_aabb(&end));
        if self
            .tiles_under(a.mins.min(b.mins), a.maxs.max(b.maxs), all)
            .into_iter()
            .any(|m| hits(&Pose::IDENTITY, m))
        {
            return true;
        }
        self.boxes.iter().any(|(p, s)| hits(p, s.as_ref()))
    }

    /// Whether the gripper opened to `opening_m` collides at `hand` (camera ← hand) or on the
    /// straight approach from `approach_m` back along the hand's `+z`.
    pub fn gripper_collides(
        &self,
        gripper: &Gripper,
        hand: &Isometry3<f64>,
        opening_m: f64,
        approach_m: f64,
    ) -> bool {
        self.gripper_collides_with(gripper, hand, opening_m, approach_m, false)
    }

    /// [`Scene::gripper_collides`], against every tile when `all` (the reference for the tiling).
    fn gripper_collides_with(
        &self,
        gripper: &Gripper,
        hand: &Isometry3<f64>,
        opening_m: f64,
        approach_m: f64,
        all: bool,
    ) -> bool {
        let z = hand.rotation * Vector3::z();
        let travel = to_glam(&(z * approach_m));
        let back = Isometry3::from_parts(
            (hand.translation.vector - z * approach_m).into(),
            hand.rotation,
        );
        // Fingers first (the palm comes first in `shapes_at`): they reach into the clutter and
        // usually decide, and the palm's wide sweep is the costliest query.
        gripper
            .shapes_at(opening_m)
            .iter()
            .rev()
            .any(|(local, shape)| {
                let start = pose_to_glam(&(back * local));
                self.sweep_hits(&start, travel, shape.as_ref(), all)
            })
    }

    /// The first contact along the straight approach from `approach_m` back to `hand`, as the
    /// fraction of the approach travelled (0: touching at the start, 1: only at the grasp pose);
    /// `None` when the whole sweep is free. Returns as soon as a contact earlier than
    /// `stop_below` is found (the caller has no use for the exact value then).
    pub fn first_impact(
        &self,
        gripper: &Gripper,
        hand: &Isometry3<f64>,
        opening_m: f64,
        approach_m: f64,
        stop_below: f32,
    ) -> Option<f32> {
        let z = hand.rotation * Vector3::z();
        let travel = to_glam(&(z * approach_m));
        let back = Isometry3::from_parts(
            (hand.translation.vector - z * approach_m).into(),
            hand.rotation,
        );
        let still = approach_m == 0.0;
        let opts = ShapeCastOptions {
            max_time_of_impact: 1.0,
            ..Default::default()
        };
        let mut first: Option<f32> = None;
        // Fingers first, as in `gripper_collides_with`.
        for (local, shape) in gripper.shapes_at(opening_m).iter().rev() {
            let start = pose_to_glam(&(back * local));
            let end = Pose::from_parts(start.translation + travel, start.rotation);
            let toi = |pose2: &Pose, other: &dyn Shape| -> Option<f32> {
                if still {
                    intersection_test(&end, shape.as_ref(), pose2, other)
                        .map_or(Some(0.0), |r| r.intersecting.then_some(0.0))
                } else {
                    cast_shapes(
                        &start,
                        travel,
                        shape.as_ref(),
                        pose2,
                        Vector::ZERO,
                        other,
                        opts,
                    )
                    .map_or(Some(0.0), |hit| hit.map(|h| h.time_of_impact))
                }
            };
            let (a, b) = (shape.compute_aabb(&start), shape.compute_aabb(&end));
            let meshes = self.tiles_under(a.mins.min(b.mins), a.maxs.max(b.maxs), false);
            let obstacles = meshes
                .into_iter()
                .map(|m| (Pose::IDENTITY, m as &dyn Shape))
                .chain(self.boxes.iter().map(|(p, s)| (*p, s.as_ref())));
            for (pose2, other) in obstacles {
                if let Some(t) = toi(&pose2, other) {
                    let t = first.map_or(t, |f| f.min(t));
                    first = Some(t);
                    if t < stop_below {
                        return first;
                    }
                }
            }
        }
        first
    }

    /// Why a hand pose collides: for each gripper shape (in [`Gripper::shapes_at`] order) that
    /// touches the scene on the straight approach from `approach_m` back, the first contact
    /// along the sweep. Diagnostics only (every obstacle is queried, nothing stops early).
    pub fn explain(
        &self,
        gripper: &Gripper,
        hand: &Isometry3<f64>,
        opening_m: f64,
        approach_m: f64,
    ) -> Vec<Hit> {
        let z = hand.rotation * Vector3::z();
        let travel = to_glam(&(z * approach_m));
        let back = Isometry3::from_parts(
            (hand.translation.vector - z * approach_m).into(),
            hand.rotation,
        );
        let opts = ShapeCastOptions {
            max_time_of_impact: 1.0,
            compute_impact_geometry_on_penetration: true,
            ..Default::default()
        };
        let mut out = Vec::new();
        for (index, (local, shape)) in gripper.shapes_at(opening_m).iter().enumerate() {
            let start = pose_to_glam(&(back * local));
            let end = Pose::from_parts(start.translation + travel, start.rotation);
            let (a, b) = (shape.compute_aabb(&start), shape.compute_aabb(&end));
            let meshes = self.tiles_under(a.mins.min(b.mins), a.maxs.max(b.maxs), false);
            let mut best: Option<Hit> = None;
            let mut consider = |obstacle: Obstacle, pose2: &Pose, other: &dyn Shape| {
                if let Ok(Some(hit)) = cast_shapes(
                    &start,
                    travel,
                    shape.as_ref(),
                    pose2,
                    Vector::ZERO,
                    other,
                    opts,
                ) && best.is_none_or(|b| hit.time_of_impact < b.time_of_impact)
                {
                    let w = pose2.transform_point(hit.witness2);
                    best = Some(Hit {
                        shape_index: index,
                        obstacle,
                        time_of_impact: hit.time_of_impact,
                        point_m: [f64::from(w.x), f64::from(w.y), f64::from(w.z)],
                    });
                }
            };
            for m in meshes {
                consider(Obstacle::Mesh, &Pose::IDENTITY, m);
            }
            for (i, (p, s)) in self.boxes.iter().enumerate() {
                consider(Obstacle::Box(i), p, s.as_ref());
            }
            out.extend(best);
        }
        out
    }

    /// Triangles in the tiles built so far.
    pub fn triangles_built(&self) -> usize {
        self.tiles
            .iter()
            .filter_map(|t| t.get().and_then(|m| m.as_ref()))
            .map(|m| m.indices().len())
            .sum()
    }
}

/// What a gripper shape hit (see [`Scene::explain`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Obstacle {
    /// The depth mesh.
    Mesh,
    /// Container box `i`.
    Box(usize),
}

/// One gripper shape's first contact along its approach sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Index of the shape in [`Gripper::shapes_at`] (palm shapes first, then the fingers').
    pub shape_index: usize,
    /// What it hit.
    pub obstacle: Obstacle,
    /// Fraction of the approach travelled at first contact (0: already touching at the start,
    /// 1: only at the grasp pose).
    pub time_of_impact: f32,
    /// The contact point on the obstacle, camera frame, metres.
    pub point_m: [f64; 3],
}

/// The back-projected grid over `region` with `stride`, target pixels removed.
fn build_grid(
    depth: &DepthMap,
    camera: &Camera,
    target: Option<&GrayImage>,
    region: [u32; 4],
    stride: u32,
    opts: &SceneOptions,
) -> Grid {
    let [x0, y0, x1, y1] = region;
    let (nx, ny) = if x1 > x0 && y1 > y0 {
        (
            ((x1 - x0 - 1) / stride + 1) as usize,
            ((y1 - y0 - 1) / stride + 1) as usize,
        )
    } else {
        (0, 0)
    };
    let r = i64::from(opts.target_dilate_px);
    let is_target = |x: i64, y: i64| -> bool {
        let Some(m) = target else { return false };
        let (w, h) = (i64::from(m.width()), i64::from(m.height()));
        for yy in (y - r).max(0)..=(y + r).min(h - 1) {
            for xx in (x - r).max(0)..=(x + r).min(w - 1) {
                if m.get_pixel(xx as u32, yy as u32).0[0] > 0 {
                    return true;
                }
            }
        }
        false
    };
    let mut nodes = vec![None; nx * ny];
    for j in 0..ny {
        let y = i64::from(y0) + (j as i64) * i64::from(stride);
        for i in 0..nx {
            let x = i64::from(x0) + (i as i64) * i64::from(stride);
            let Some(z) = depth.get(x, y) else { continue };
            if is_target(x, y) {
                continue;
            }
            if let Some(p) = camera.back_project(Point2::new(x as f64, y as f64), f64::from(z)) {
                nodes[j * nx + i] = Some(point_to_glam(&p));
            }
        }
    }
    Grid {
        x0,
        y0,
        nx,
        ny,
        stride,
        nodes,
        max_jump: opts.max_jump as f32,
        close_shadows: opts.close_shadows,
    }
}

/// The outcome of checking one candidate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearance {
    /// The grasp as held: the candidate rolled by [`Clearance::roll_deg`] and, when raised,
    /// with the contacts where the pads hold it ([`Candidate::raised`]).
    pub candidate: Candidate,
    /// The collision-free approach found.
    pub approach: Unit<Vector3<f64>>,
    /// The hand pose (camera ← hand) with that approach.
    pub hand: Isometry3<f64>,
    /// The opening used, metres (`width + clearance`, at most the maximum opening).
    pub opening_m: f64,
    /// The angle the approach was turned about the closing axis, degrees.
    pub turned_deg: f64,
    /// The angle the grasp was rolled about the object's axis, degrees.
    pub roll_deg: f64,
    /// How far the TCP was raised along `−approach` from the section centre, metres.
    pub raise_m: f64,
}

/// The approach angles tried, in order: 0, +step, −step, +2 step, … while the approach stays
/// within `max_tilt_deg` of the view.
pub fn approach_angles(c: &Candidate, opts: &CollideOptions) -> Vec<f64> {
    let step = opts.step_deg.max(0.5);
    let max_turn = 180.0;
    let mut out = vec![0.0];
    let mut k = 1.0;
    while k * step <= max_turn {
        for a in [k * step, -k * step] {
            let z = c.approach_turned(a.to_radians());
            if z.angle(&c.view).to_degrees() <= opts.max_tilt_deg + 1e-9 {
                out.push(a);
            }
        }
        k += 1.0;
    }
    out
}

/// The `(roll, turn)` pairs tried, degrees, least tilt from the view first (ties in the order
/// roll 0, +step, −step, …, then [`approach_angles`] order). Rolls (about the object's axis, by
/// ±step, ±2 step, … up to `max_tilt_deg`) are tried only with [`CollideOptions::roll`] and on
/// round sections ([`Candidate::is_round`]); each rolled grasp then turns its approach about its
/// own closing axis. Every pair kept has its approach within `max_tilt_deg` of the view.
pub fn approach_poses(c: &Candidate, camera: &Camera, opts: &CollideOptions) -> Vec<(f64, f64)> {
    let step = opts.step_deg.max(0.5);
    let mut rolls = vec![0.0];
    if opts.roll && c.is_round() {
        let mut k = 1.0;
        while k * step <= opts.max_tilt_deg + 1e-9 {
            rolls.extend([k * step, -k * step]);
            k += 1.0;
        }
    }
    let mut out: Vec<(f64, f64, f64)> = Vec::new();
    for roll in rolls {
        let rc = c.rolled(roll.to_radians(), camera);
        for turn in approach_angles(&rc, opts) {
            let tilt = rc.approach_turned(turn.to_radians()).angle(&c.view);
            out.push((tilt, roll, turn));
        }
    }
    // Stable: equal tilts keep the generation order.
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out.into_iter().map(|(_, r, t)| (r, t)).collect()
}

/// Checks a candidate: the first collision-free pose in [`approach_poses`] order, or `None`.
///
/// Each pose is swept from [`CollideOptions::approach_m`] back. With
/// [`CollideOptions::raise`], a sweep whose first contact comes late — after travelling
/// `t · d_a` of the approach `d_a` — is stopped short: the TCP is raised along `−approach` by
/// `(1 − t) d_a + 1 mm` (the sweep is then free up to 1 mm before that contact), if that stays
/// within [`Candidate::max_raise_m`] for the gripper's pad half height and the friction
/// coefficient `mu`. This is what lets the finger tips clear the support under a thin object
/// (the tips reach `pad_half` past the TCP, further than a thin object's radius). The raised
/// pose is checked again before it is kept.
pub fn check(
    scene: &Scene,
    gripper: &Gripper,
    c: &Candidate,
    opts: &CollideOptions,
    mu: f64,
) -> Option<Clearance> {
    let opening = (c.width_m + opts.clearance_m).min(gripper.max_width_m);
    let pad_half = gripper.pad_size_m[1].max(0.0) / 2.0;
    let a_m = opts.approach_m;
    let max_raise = if opts.raise && a_m > 0.0 {
        c.max_raise_m(pad_half, mu)
    } else {
        0.0
    };
    let margin = 0.001;
    // A first contact before this fraction needs a larger raise than allowed.
    let t_min = if a_m > 0.0 {
        (1.0 - (max_raise - margin) / a_m) as f32
    } else {
        1.0
    };
    approach_poses(c, &scene.camera, opts)
        .into_iter()
        .find_map(|(roll, turn)| {
            let rc = c.rolled(roll.to_radians(), &scene.camera);
            let approach = rc.approach_turned(turn.to_radians());
            let hand = rc.hand_pose(&approach);
            let raise = if max_raise > margin {
                match scene.first_impact(gripper, &hand, opening, a_m, t_min) {
                    None => 0.0,
                    Some(t) if t >= t_min => {
                        let raise = (1.0 - f64::from(t)) * a_m + margin;
                        let raised = rc.hand_pose_raised(&approach, raise);
                        if scene.gripper_collides(gripper, &raised, opening, a_m - raise) {
                            return None;
                        }
                        raise
                    }
                    Some(_) => return None,
                }
            } else if scene.gripper_collides(gripper, &hand, opening, a_m) {
                return None;
            } else {
                0.0
            };
            Some(Clearance {
                candidate: rc.raised(raise, pad_half),
                approach,
                hand: rc.hand_pose_raised(&approach, raise),
                opening_m: opening,
                turned_deg: turn,
                roll_deg: roll,
                raise_m: raise,
            })
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measure::{SkeletonMode, Timings};

    fn empty_profile(z: f64) -> Profile {
        Profile {
            mode: SkeletonMode::Rod,
            segments: vec![],
            diameters_m: vec![],
            length_m: 0.0,
            volume_m3: 0.0,
            centroid_m: [0.0, 0.0, z],
            skeleton_px: vec![],
            outline_px: vec![],
            timings_ms: Timings::default(),
        }
    }

    /// A table at 0.7 m with a 0.1 m tall block: pixels `x ∈ [600, 700)`, `y ∈ [300, 420)`.
    fn block_scene() -> (Camera, DepthMap) {
        let cam = Camera::pinhole(900.0, 900.0, 639.5, 359.5).unwrap();
        (cam, block_depth())
    }

    /// The table with a 0.1 m block in the middle and one near the top-left corner.
    fn block_depth() -> DepthMap {
        let mut d = DepthMap::from_metres(1280, 720, vec![0.7; 1280 * 720]);
        for (xs, ys) in [(600..700, 300..420), (100..220, 60..160)] {
            for y in ys {
                for x in xs.clone() {
                    d.set(x, y, 0.6);
                }
            }
        }
        d
    }

    #[test]
    fn tiled_queries_agree_with_the_whole_mesh() {
        let g = Gripper::parallel_boxes("t", 0.08, 0.05, 0.02, 0.01, 0.02, 0.02, 70.0);
        let pinhole = Camera::pinhole(900.0, 900.0, 639.5, 359.5).unwrap();
        // A strong barrel lens: the tile lookup projects with distortion, the corner block is
        // where it bends most.
        let dist = crate::camera::Distortion {
            k1: -0.28,
            k2: 0.09,
            p1: 0.0012,
            p2: -0.0008,
            k3: -0.012,
        };
        let depth = block_depth();
        for cam in [pinhole, pinhole.with_distortion(dist)] {
            let opts = SceneOptions {
                region: false,
                ..Default::default()
            };
            let scene = Scene::from_depth(
                &depth,
                &cam,
                &empty_profile(0.65),
                &g,
                None,
                &[],
                &opts,
                &CollideOptions::default(),
            )
            .unwrap();
            let (mut hits, mut misses) = (0, 0);
            // Hands over and around each block's edges, tilted, at a few heights.
            for px in [Point2::new(700.0, 420.0), Point2::new(220.0, 160.0)] {
                let edge = cam.back_project(px, 0.6).unwrap();
                for ix in -5..=5 {
                    for iy in -3..=3 {
                        for (tilt, z) in [(0.0, 0.62), (0.5, 0.58), (-0.7, 0.66), (1.0, 0.55)] {
                            let hand = Isometry3::new(
                                Vector3::new(
                                    edge.x + f64::from(ix) * 0.012,
                                    edge.y + f64::from(iy) * 0.015,
                                    z,
                                ),
                                Vector3::new(tilt, 0.3 * tilt, 0.0),
                            );
                            let a = scene.gripper_collides(&g, &hand, 0.06, 0.1);
                            let b = scene.gripper_collides_with(&g, &hand, 0.06, 0.1, true);
                            assert_eq!(a, b, "hand at {hand:?}");
                            if a { hits += 1 } else { misses += 1 }
                        }
                    }
                }
            }
            // The sample must exercise both answers to mean anything.
            assert!(hits > 40 && misses > 40, "{hits} hits, {misses} misses");
        }
    }

    #[test]
    fn open_shadows_let_a_finger_slip_under_an_occluding_edge_closed_ones_do_not() {
        let (cam, depth) = block_scene();
        let g = Gripper::parallel_boxes("t", 0.08, 0.05, 0.02, 0.01, 0.02, 0.02, 70.0);
        // The block's top face spans y ∈ [−0.041, 0.042] m at 0.6 m; the rays past its +y edge
        // reach the table at y = 0.049 m. A hand at rest (no approach) beside that edge, 20 mm
        // open: its −y finger (y ∈ [0.04, 0.05], z ∈ [0.63, 0.68]) stands across that shadow
        // boundary, below the top face; the palm (z ∈ [0.61, 0.63]) clears the top.
        let hand = Isometry3::new(Vector3::new(0.0, 0.06, 0.67), Vector3::zeros());
        let closed = Scene::from_depth(
            &depth,
            &cam,
            &empty_profile(0.65),
            &g,
            None,
            &[],
            &SceneOptions {
                region: false,
                ..Default::default()
            },
            &CollideOptions::default(),
        )
        .unwrap();
        let open = Scene::from_depth(
            &depth,
            &cam,
            &empty_profile(0.65),
            &g,
            None,
            &[],
            &SceneOptions {
                region: false,
                close_shadows: false,
                ..Default::default()
            },
            &CollideOptions::default(),
        )
        .unwrap();
        assert!(closed.gripper_collides(&g, &hand, 0.02, 0.0));
        assert!(!open.gripper_collides(&g, &hand, 0.02, 0.0));
    }

    #[test]
    fn bad_inputs_are_named() {
        let (cam, depth) = block_scene();
        let g = Gripper::parallel_boxes("t", 0.08, 0.05, 0.02, 0.01, 0.02, 0.02, 70.0);
        let mask = GrayImage::new(10, 10);
        let e = Scene::from_depth(
            &depth,
            &cam,
            &empty_profile(0.65),
            &g,
            Some(&mask),
            &[],
            &SceneOptions::default(),
            &CollideOptions::default(),
        )
        .unwrap_err();
        assert!(e.to_string().contains("10×10"), "{e}");
        let bad = ContainerBox {
            pose: Isometry3::identity(),
            half_extents_m: [0.1, 0.0, 0.1],
        };
        let e = Scene::from_depth(
            &depth,
            &cam,
            &empty_profile(0.65),
            &g,
            None,
            &[bad],
            &SceneOptions::default(),
            &CollideOptions::default(),
        )
        .unwrap_err();
        assert!(e.to_string().contains("box 0"), "{e}");
    }

    #[test]
    fn a_container_wall_blocks_the_approach() {
        let cam = Camera::pinhole(900.0, 900.0, 639.5, 359.5).unwrap();
        let depth = DepthMap::from_metres(1280, 720, vec![0.7; 1280 * 720]);
        let g = Gripper::parallel_boxes("t", 0.08, 0.05, 0.02, 0.01, 0.02, 0.02, 70.0);
        // A 1 cm wall across the approach path, 5 cm above the grasp.
        let wall = ContainerBox {
            pose: Isometry3::translation(0.0, 0.0, 0.55),
            half_extents_m: [0.1, 0.1, 0.005],
        };
        let s = Scene::from_depth(
            &depth,
            &cam,
            &empty_profile(0.6),
            &g,
            None,
            &[wall],
            &SceneOptions::default(),
            &CollideOptions::default(),
        )
        .unwrap();
        let hand = Isometry3::translation(0.0, 0.0, 0.6);
        assert!(s.gripper_collides(&g, &hand, 0.05, 0.1));
        // The hand's palm reaches back to 0.54 m at the grasp, so the wall at 0.545–0.555 m is hit;
        // without the wall the same hand and approach are free (the table is 9 cm below the TCP).
        let s0 = Scene::from_depth(
            &depth,
            &cam,
            &empty_profile(0.6),
            &g,
            None,
            &[],
            &SceneOptions::default(),
            &CollideOptions::default(),
        )
        .unwrap();
        assert!(!s0.gripper_collides(&g, &hand, 0.05, 0.1));
        // Where along the sweep: the fingers (z ∈ [−0.04, 0.01] about the TCP) start 0.1 m back
        // with their tips at 0.51 m and reach the wall's near face (0.545 m) after 35 mm, t = 0.35;
        // the palm (z ∈ [−0.06, −0.04]) after 85 mm, t = 0.85. parry's cast stops within its
        // default 1e-6 m target distance, far inside the 1e-3 allowed.
        let first = s.first_impact(&g, &hand, 0.05, 0.1, 0.0).unwrap();
        assert!((first - 0.35).abs() < 1e-3, "{first}");
        let hits = s.explain(&g, &hand, 0.05, 0.1);
        assert_eq!(hits.len(), 3, "{hits:?}");
        for h in &hits {
            assert_eq!(h.obstacle, Obstacle::Box(0));
            let t = if h.shape_index == 0 { 0.85 } else { 0.35 };
            assert!((h.time_of_impact - t).abs() < 1e-3, "{h:?}");
            assert!((h.point_m[2] - 0.545).abs() < 1e-3, "{h:?}");
        }
        assert_eq!(s0.first_impact(&g, &hand, 0.05, 0.1, 0.0), None);
        assert!(s0.explain(&g, &hand, 0.05, 0.1).is_empty());
    }
}
