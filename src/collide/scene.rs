//! The collision scene of one frame: the depth map as a tiled triangle mesh, and the container.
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
//! left open. Missing depth (a stereo sensor's shadow band, which lies exactly at such jumps)
//! would leave a gap in those walls: a hole up to [`SceneOptions::fill_missing_nodes`] nodes wide
//! along a row is filled with its nearer side's depth (the occluder's), so it counts as occupied
//! too. The target's own pixels are removed, the mask first dilated by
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
//! The mesh is built once per frame and reused by every candidate: cut into tiles, each with its
//! own BVH, built the first time a swept volume reaches it (see [`Scene`]). Limits: the mesh is a
//! surface, so a shape wholly behind it (below the table, inside a neighbour's shadow) without
//! crossing it is not caught; the straight approach from outside always crosses it first. The
//! target's own visible surface is a second layer ([`SceneOptions::target_obstacle`]), its
//! missing depth filled, and its outline extruded away from the camera
//! ([`SceneOptions::target_shadow_m`]): its hidden back and whatever it covers are not known to
//! be free, so no finger may slip under its silhouette. Before any of these parry queries, [`super::field`] rejects the poses whose
//! open hand lies deep behind the observed surface.

use std::sync::OnceLock;

use image::GrayImage;
use parry3d::math::{Pose, Vector};
use parry3d::shape::{Shape, SharedShape, TriMesh};
use serde::Serialize;

use super::rays::with_lattice_rays;
use super::{CollideError, CollideOptions};
use crate::camera::Camera;
use crate::container::ContainerBox;
use crate::gripper::Gripper;
use crate::io::DepthMap;
use crate::math::{point_to_glam, pose_to_glam};
use crate::measure::Profile;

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
    /// The target's own visible surface is an obstacle too (default true): a palm or finger body
    /// that would hit the object's top, or a finger that lands on a part wider than the opening,
    /// collides. The pads' closing band (between the open fingers) holds the grasped section,
    /// so only what lies outside it can be hit.
    #[serde(default = "yes")]
    pub target_obstacle: bool,
    /// Erosion of the target mask before its surface is meshed as an obstacle, px (default 2:
    /// the silhouette's mixed depths are not surface).
    #[serde(default = "two")]
    pub target_erode_px: u32,
    /// Fill missing depth between observed surfaces, grid nodes along the image row (default
    /// 12, 0 = off). A stereo sensor loses depth where its second imager cannot see: the band
    /// beside an occluding edge, exactly where [`SceneOptions::close_shadows`] would join the
    /// edge to the surface behind it. Left as a hole, that band is a gap in the wall closing the
    /// occluded volume, through which a finger reaches the hidden side of a neighbour. Each
    /// missing node that has a neighbour's (not the target's) depth within this many nodes on
    /// both sides along its row takes the nearer of the two (the occluder's): what the camera
    /// did not measure is not known to be free, so the band counts as occupied up to the
    /// occluding surface, and the walls close at its far side. Wider holes stay open.
    #[serde(default = "twelve")]
    pub fill_missing_nodes: u32,
    /// The stereo partner's distance from the depth imager along the camera's `x`, metres
    /// (default 0: fill at the nearer side's depth; 0.055 is a D415's). **Off by default**: on
    /// fit seeds 5700–5704 it gave girth more grasps but two of them top-1 `collision`s, the
    /// palm or a finger on the occluder itself, which the older fill refused (README, the
    /// collision scene). A pixel a
    /// stereo sensor misses for its partner's sake is hidden from the partner: something
    /// observed along its row, towards the partner, stands in front of the straight line from the
    /// pixel's surface point to the partner. So that point lies no nearer than the line from the
    /// partner grazing the nearest such blocker, which falls away from the occluder at
    /// `Δ(1/z) = Δu / b` (`u` the normalised image `x`): missing depth is filled at that bound
    /// ([`stereo_fill_depth`]), between the depths of the two sides, and the band beside an
    /// occluding edge is a ramp from the occluder down to the surface behind, not a shelf at the
    /// occluder's height. A larger baseline is the safer error (the bound comes nearer).
    #[serde(default)]
    pub stereo_baseline_m: f64,
    /// The depth sensor's noise, `σ_z = c · z²`, as `c` in 1/m (default 0: every node at its
    /// own pixel's depth; 0.004 is a D415 at 1280×720, 1 mm at 0.5 m, the generator's model).
    /// **Off by default**: on fit seeds 5700–5704 it left girth's objects with a grasp at 113
    /// (115 without) and held 92 (96), and on held-out 9981 held 14 (16) (README, the collision
    /// scene).
    /// Each grid node takes the median depth of its cell where the cell is one smooth surface
    /// (see `cell_median`): a single pixel's noise, standing several millimetres proud of the
    /// surface, is not an obstacle.
    #[serde(default)]
    pub depth_noise_per_m: f64,
    /// Depth of walls extruding the target's outline away from the camera along the rays
    /// through it, metres (default 0: none; the target's hidden side is
    /// [`SceneOptions::target_hidden`]). The older, coarser model of the hidden side: every
    /// ray through the silhouette is blocked to this depth behind the visible surface, so a
    /// finger beside a lying cylinder's hidden flank, where the camera rays pass behind the
    /// visible surface, collides though the solid is elsewhere.
    #[serde(default)]
    pub target_shadow_m: f64,
    /// The target's hidden side is an obstacle (default true, see [`super::hidden`]): the
    /// measured solid grown by [`SceneOptions::hidden_grow_m`], and what it may cover: below it
    /// along gravity (to [`SceneOptions::hidden_depth_m`]) and behind it along the camera rays.
    #[serde(default = "yes")]
    pub target_hidden: bool,
    /// Growth of the measured solid for the hidden side, metres (default 0.0015: two pixels
    /// at 0.7 m with a D415's 900 px focal length, the silhouette's error). The solid's extent
    /// across the camera rays, where the open fingers pass it, is measured from the
    /// silhouette; along the rays, behind the visible surface, the space it may cover is an
    /// obstacle anyway (see [`super::hidden`]).
    #[serde(default = "hidden_grow")]
    pub hidden_grow_m: f64,
    /// How far below the measured solid along gravity the space it may cover reaches, metres
    /// (default 0.3: through the support of anything in a bin; 0 = the solid alone).
    #[serde(default = "hidden_depth")]
    pub hidden_depth_m: f64,
    /// Keep what the target may cover below it as an obstacle to its full depth also when the
    /// target rests on the bin's floor ([`super::hidden::rests_on`]: its measured solid's lowest
    /// point within 5 mm of the container's floor slab, else of the support plane of the depth
    /// around it) and nothing nearer the camera borders it ([`super::hidden::outline_clear`]).
    /// Default false: the space is then kept only up to [`super::hidden::wedge_height_m`]
    /// above the floor (0.34 of the solid's radius; none under a box). Under such a target a
    /// hidden object can only lie whole in the wedges beside its lower flanks (anything under
    /// it would lift it off the floor by its thickness), and no neighbour lies over its outline.
    /// On 11 fit seeds (5100–5900) that gave 4 more objects a grasp, all 4 held, and changed 4
    /// other top-1s, all still held (README, "Grasps that hold").
    #[serde(default)]
    pub hidden_under_resting: bool,
    /// Where the hidden side's gravity comes from (default `local`: the dominant plane of the
    /// depth nodes around the target, [`super::hidden::gravity_from_nodes`], within 5° of the
    /// truth for all but 3 of 475 objects on fit scenes and cheaper to sweep than the frame's;
    /// `frame`: the whole frame's support plane, [`crate::plane::frame_support`], which the
    /// pipeline then passes as [`crate::plane::GravitySource::Given`]). `local` is also the
    /// fallback when the frame has no support plane.
    #[serde(default = "local_gravity")]
    pub gravity: crate::plane::GravitySource,
}

fn hidden_grow() -> f64 {
    0.0015
}

fn hidden_depth() -> f64 {
    0.3
}

fn local_gravity() -> crate::plane::GravitySource {
    crate::plane::GravitySource::Local
}

fn twelve() -> u32 {
    12
}

fn yes() -> bool {
    true
}

fn two() -> u32 {
    2
}

impl Default for SceneOptions {
    fn default() -> Self {
        Self {
            cell_m: 0.003,
            max_jump: 0.03,
            target_dilate_px: 2,
            region: true,
            close_shadows: true,
            target_obstacle: true,
            target_erode_px: 2,
            fill_missing_nodes: 12,
            stereo_baseline_m: 0.0,
            depth_noise_per_m: 0.0,
            target_shadow_m: 0.0,
            target_hidden: true,
            hidden_grow_m: hidden_grow(),
            hidden_depth_m: hidden_depth(),
            hidden_under_resting: false,
            gravity: local_gravity(),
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
    pub(super) camera: Camera,
    /// The depth mesh without the target.
    pub(super) mesh: Layer,
    /// The target's own visible surface (its mask eroded by
    /// [`SceneOptions::target_erode_px`]), when a target mask was given.
    target: Option<Layer>,
    /// The target's hidden side ([`super::hidden`]): convex pieces in the camera frame.
    pub(super) hidden: Vec<SharedShape>,
    /// [`Scene::hidden`] placed as the exact tests take them, once (every sweep meets them).
    pub(super) hidden_placed: Vec<Option<super::exact::Pieces>>,
    /// Gravity in the camera frame, as the hidden side used it.
    pub gravity: nalgebra::Unit<nalgebra::Vector3<f64>>,
    /// Whether the hidden side is the measured solid alone, without what it may cover below
    /// it: the target rests on the support and nothing nearer the camera borders it
    /// ([`SceneOptions::hidden_under_resting`]).
    pub cover_left_out: bool,
    /// Container boxes.
    pub boxes: Vec<(Pose, SharedShape)>,
    /// Meshed pixel region `[x0, y0, x1, y1]` (inclusive-exclusive).
    pub region_px: [u32; 4],
    /// Grid stride used, px.
    pub stride_px: u32,
}

/// Grid squares per tile side.
pub const TILE_CELLS: usize = 16;

/// One grid square of the depth mesh ([`Scene::mesh_square_at`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshSquare {
    /// Its nodes (camera frame, metres), `(i, j)`, `(i + 1, j)`, `(i, j + 1)`, `(i + 1, j + 1)`;
    /// `None` without depth or on the target.
    pub nodes: [Option<[f64; 3]>; 4],
    /// Which nodes were filled, not measured ([`SceneOptions::fill_missing_nodes`]).
    pub filled: [bool; 4],
    /// All four nodes, depths more than [`SceneOptions::max_jump`] apart: a wall.
    pub jump: bool,
}

/// A grid meshed in tiles, each built on first use.
pub(super) struct Layer {
    pub(super) grid: Grid,
    tiles: Vec<OnceLock<Option<TriMesh>>>,
    /// Each tile's bounds `[mins, maxs]` (camera frame): every vertex its mesh can have, the
    /// walls' far ends included; `None` when it has no node.
    bounds: Vec<OnceLock<Option<[Vector; 2]>>>,
    tiles_x: usize,
    /// The smallest node depth of the grid (`+∞` without nodes), on first use.
    nearest_z: OnceLock<f32>,
}

/// Whether a query keeps a tile, given its bounds (grown by [`CULL_MARGIN_M`]).
type KeepTile<'k> = &'k dyn Fn(Vector, Vector) -> bool;

/// How far apart a query's box and a tile's bounds must be for the tile to be skipped, metres:
/// far above the f32 rounding of either box, so no triangle the exact tests could touch is left
/// out.
const CULL_MARGIN_M: f32 = 1e-3;

impl Layer {
    fn new(grid: Grid) -> Self {
        let tiles_x = grid.nx.div_ceil(TILE_CELLS).max(1);
        let tiles_y = grid.ny.div_ceil(TILE_CELLS).max(1);
        let tiles = (0..tiles_x * tiles_y).map(|_| OnceLock::new()).collect();
        let bounds = (0..tiles_x * tiles_y).map(|_| OnceLock::new()).collect();
        Self {
            grid,
            tiles,
            bounds,
            tiles_x,
            nearest_z: OnceLock::new(),
        }
    }

    /// The smallest node depth of the grid, `+∞` when it has no node: no square's far corner
    /// is nearer ([`Grid::square_far_z`]).
    pub(super) fn nearest_z(&self) -> f32 {
        *self.nearest_z.get_or_init(|| {
            self.grid
                .nodes
                .iter()
                .flatten()
                .map(|v| v.z)
                .fold(f32::INFINITY, f32::min)
        })
    }

    fn triangles_built(&self) -> usize {
        self.tiles
            .iter()
            .filter_map(|t| t.get().and_then(|m| m.as_ref()))
            .map(|m| m.indices().len())
            .sum()
    }
}

/// The back-projected grid: node `(i, j)` is pixel `(x0 + i·stride, y0 + j·stride)`.
pub(super) struct Grid {
    pub(super) x0: u32,
    pub(super) y0: u32,
    pub(super) nx: usize,
    pub(super) ny: usize,
    pub(super) stride: u32,
    /// Node positions (camera frame); `None` without depth or on the target.
    pub(super) nodes: Vec<Option<Vector>>,
    pub(super) max_jump: f32,
    pub(super) close_shadows: bool,
    /// Extrude the layer's outline away from the camera by this much, metres (0: no walls).
    pub(super) shadow_walls_m: f32,
    /// Per node: its depth was filled ([`SceneOptions::fill_missing_nodes`]), not measured.
    pub(super) filled: Vec<bool>,
}

impl Grid {
    /// Whether grid square `(i, j)` is a surface square of the layer (all four nodes, and no
    /// depth jump unless shadows are closed).
    fn square_ok(&self, i: i64, j: i64) -> bool {
        self.square_far_z(i, j).is_some()
    }

    /// The largest node depth of grid square `(i, j)` when it is a surface square of the layer
    /// ([`Grid::square_ok`]), else `None`.
    pub(super) fn square_far_z(&self, i: i64, j: i64) -> Option<f32> {
        if i < 0 || j < 0 || i + 1 >= self.nx as i64 || j + 1 >= self.ny as i64 {
            return None;
        }
        let (i, j) = (i as usize, j as usize);
        let mut lo = f32::MAX;
        let mut hi = f32::MIN;
        for (a, b) in [(i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)] {
            let v = self.nodes[b * self.nx + a]?;
            lo = lo.min(v.z);
            hi = hi.max(v.z);
        }
        (self.close_shadows || hi - lo <= self.max_jump * lo).then_some(hi)
    }

    /// The walls extruding the layer's outline away from the camera by
    /// [`Grid::shadow_walls_m`]: for every grid edge between two nodes of the layer that
    /// borders a square which is not a surface square, the quad from the edge to the same edge
    /// pushed back along the camera rays through its nodes. An edge belongs to the tile of its
    /// first node, so each is meshed once; its far end projects onto the same pixels, inside
    /// the tile's footprint.
    fn walls(
        &self,
        i0: usize,
        i1: usize,
        j0: usize,
        j1: usize,
        verts: &mut Vec<Vector>,
        tris: &mut Vec<[u32; 3]>,
    ) {
        let back = |v: Vector| v * (1.0 + self.shadow_walls_m / v.z.max(1e-3));
        for j in j0..j1.min(self.ny) {
            for i in i0..i1.min(self.nx) {
                let Some(a) = self.nodes[j * self.nx + i] else {
                    continue;
                };
                let (ii, jj) = (i as i64, j as i64);
                // The edge to the right borders squares (i, j − 1) and (i, j); the edge down
                // borders (i − 1, j) and (i, j).
                let edges = [
                    (i + 1 < self.nx, (i + 1, j), (ii, jj - 1)),
                    (j + 1 < self.ny, (i, j + 1), (ii - 1, jj)),
                ];
                for (inside, (bi, bj), other) in edges {
                    if !inside {
                        continue;
                    }
                    let Some(b) = self.nodes[bj * self.nx + bi] else {
                        continue;
                    };
                    if self.square_ok(other.0, other.1) && self.square_ok(ii, jj) {
                        continue;
                    }
                    let k = verts.len() as u32;
                    verts.extend([a, b, back(b), back(a)]);
                    tris.push([k, k + 1, k + 2]);
                    tris.push([k, k + 2, k + 3]);
                }
            }
        }
    }

    /// The bounds of every vertex [`Grid::mesh`] can give grid squares `[i0, i1) × [j0, j1)`:
    /// its nodes `[i0, i1] × [j0, j1]` and, with walls, their far ends.
    fn node_bounds(&self, i0: usize, i1: usize, j0: usize, j1: usize) -> Option<[Vector; 2]> {
        let back = |v: Vector| v * (1.0 + self.shadow_walls_m / v.z.max(1e-3));
        let mut out: Option<[Vector; 2]> = None;
        for j in j0..(j1 + 1).min(self.ny) {
            for i in i0..(i1 + 1).min(self.nx) {
                let Some(v) = self.nodes[j * self.nx + i] else {
                    continue;
                };
                let [lo, hi] = out.get_or_insert([v, v]);
                *lo = lo.min(v);
                *hi = hi.max(v);
                if self.shadow_walls_m > 0.0 {
                    let b = back(v);
                    *lo = lo.min(b);
                    *hi = hi.max(b);
                }
            }
        }
        out
    }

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
        if self.shadow_walls_m > 0.0 {
            self.walls(i0, i1, j0, j1, &mut verts, &mut tris);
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
            .field("tiles", &self.mesh.tiles.len())
            .field(
                "tiles_built",
                &self.mesh.tiles.iter().filter(|t| t.get().is_some()).count(),
            )
            .field("target", &self.target.is_some())
            .field("hidden", &self.hidden.len())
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
    ///
    /// ```
    /// use girth::collide::{CollideOptions, Scene, SceneOptions};
    /// use girth::gripper::Gripper;
    /// use girth::testing::analytic::cylinder_case;
    /// use girth::measure::{MeasureOptions, measure};
    /// use nalgebra::Isometry3;
    /// let case = cylinder_case(0.0);
    /// let r = case.render(); // a 30 mm cylinder at 0.6 m before a plane
    /// let p = measure(&r.mask, &r.depth, &case.camera, &MeasureOptions::default()).unwrap();
    /// let hand = Gripper::parallel_boxes("box", 0.08, 0.05, 0.02, 0.01, 0.02, 0.02, 70.0);
    /// let opts = (SceneOptions::default(), CollideOptions::default());
    /// let scene =
    ///     Scene::from_depth(&r.depth, &case.camera, &p, &hand, Some(&r.mask), &[], &opts.0, &opts.1)
    ///         .unwrap();
    /// // The hand 20 mm before the cylinder, fingers open 60 mm: free (the cylinder itself is cut
    /// // out of the mesh); with its TCP on the plane behind (1 m), it collides.
    /// let above = Isometry3::translation(0.0, 0.0, 0.6 - 0.015 - 0.02);
    /// assert!(!scene.gripper_collides(&hand, &above, 0.06, 0.1));
    /// let into_plane = Isometry3::translation(0.0, 0.0, 1.0);
    /// assert!(scene.gripper_collides(&hand, &into_plane, 0.06, 0.1));
    /// ```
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
        let approach_m = collide_opts.approach_m;
        if !(approach_m.is_finite() && approach_m >= 0.0) {
            return Err(CollideError::BadOption {
                field: "approach_m",
                value: approach_m,
                why: "must be finite and ≥ 0",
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
        for (field, value) in [
            ("hidden_grow_m", scene_opts.hidden_grow_m),
            ("hidden_depth_m", scene_opts.hidden_depth_m),
            ("target_shadow_m", scene_opts.target_shadow_m),
            ("stereo_baseline_m", scene_opts.stereo_baseline_m),
            ("depth_noise_per_m", scene_opts.depth_noise_per_m),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(CollideError::BadOption {
                    field,
                    value,
                    why: "must be finite and ≥ 0",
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
        // Grid nodes on multiples of the stride, so a region's grid is a part of the whole
        // frame's and both give the same mesh where they overlap.
        let region = [
            region[0] / stride * stride,
            region[1] / stride * stride,
            region[2],
            region[3],
        ];
        let grid = build_grid(depth, camera, target, region, stride, scene_opts);
        let target_layer = target.filter(|_| scene_opts.target_obstacle).map(|m| {
            Layer::new(build_target_grid(
                depth, camera, m, region, stride, scene_opts,
            ))
        });
        let view = nalgebra::Vector3::from(profile.centroid_m);
        let view = nalgebra::Unit::try_new(view, 1e-9)
            .filter(|v| v.iter().all(|c| c.is_finite()))
            .unwrap_or_else(nalgebra::Vector3::z_axis);
        // The support plane of the depth around the target (RANSAC), fitted only when gravity
        // or the floor under the target needs it.
        let local = std::cell::OnceCell::new();
        let support =
            || *local.get_or_init(|| super::hidden::support_of_nodes(&support_sample(&grid)));
        let gravity = scene_opts
            .gravity
            .resolve(depth, camera)
            .unwrap_or_else(|| super::hidden::gravity_of_support(support().as_ref(), &view));
        // What the target may cover below it is kept only up to its wedges when it rests on the
        // bin's floor (the container's floor slab, else the support plane of the depth around
        // it) with nothing nearer the camera bordering it (`SceneOptions::hidden_under_resting`).
        let floor = (target.is_some()
            && scene_opts.target_hidden
            && !scene_opts.hidden_under_resting
            && scene_opts.hidden_depth_m > 0.0)
            .then(|| floor_plane(container, &gravity).or_else(support))
            .flatten();
        let cover_left_out = floor
            .as_ref()
            .is_some_and(|f| super::hidden::rests_on(profile, f, &gravity))
            && super::hidden::outline_clear(profile, depth);
        let hidden = if target.is_some() && scene_opts.target_hidden {
            super::hidden::hidden_pieces(
                profile,
                &gravity,
                scene_opts.hidden_grow_m,
                scene_opts.hidden_depth_m,
                floor
                    .as_ref()
                    .filter(|_| cover_left_out)
                    .map(|f| (f, super::hidden::wedge_height_m(profile))),
            )
        } else {
            Vec::new()
        };
        let identity = crate::math::pose_from_glam(&Pose::IDENTITY);
        let hidden_placed = hidden
            .iter()
            .map(|h| super::exact::Pieces::of(h.as_ref(), &identity))
            .collect();
        Ok(Self {
            camera: *camera,
            mesh: Layer::new(grid),
            target: target_layer,
            hidden,
            hidden_placed,
            gravity,
            cover_left_out,
            boxes,
            region_px: region,
            stride_px: stride,
        })
    }

    /// The tile meshes under the image of a camera-frame box `[mins, maxs]`, built on first use.
    pub(super) fn tiles_under(&self, mins: Vector, maxs: Vector, all: bool) -> Vec<&TriMesh> {
        self.layer_tiles_under(&self.mesh, mins, maxs, all, false, None)
    }

    /// The target surface's tile meshes under the image of a camera-frame box.
    #[cfg(test)]
    pub(super) fn target_tiles_under(&self, mins: Vector, maxs: Vector) -> Vec<&TriMesh> {
        match &self.target {
            Some(l) => self.layer_tiles_under(l, mins, maxs, false, false, None),
            None => Vec::new(),
        }
    }

    /// [`Scene::tiles_under`] without the tiles whose bounds lie more than [`CULL_MARGIN_M`]
    /// outside the box (no triangle of theirs can meet what the box holds; they are not
    /// built): what a query of a shape within the box needs. Every tile when `all`.
    pub(super) fn tiles_meeting(&self, mins: Vector, maxs: Vector, all: bool) -> Vec<&TriMesh> {
        self.layer_tiles_under(&self.mesh, mins, maxs, all, !all, None)
    }

    /// [`Scene::target_tiles_under`], culled as [`Scene::tiles_meeting`].
    pub(super) fn target_tiles_meeting(&self, mins: Vector, maxs: Vector) -> Vec<&TriMesh> {
        match &self.target {
            Some(l) => self.layer_tiles_under(l, mins, maxs, false, true, None),
            None => Vec::new(),
        }
    }

    /// [`Scene::tiles_meeting`] (the target surface's tiles with `target`) without the tiles
    /// whose bounds `keep` refuses (given the bounds grown by [`CULL_MARGIN_M`]; every vertex of
    /// a tile's mesh lies within its bounds): a query that can tell from that box that it cannot
    /// meet the tile leaves it unbuilt.
    /// With `ask_built` false, a tile already built is kept without asking `keep` (it costs
    /// nothing more to test than to skip).
    pub(super) fn tiles_meeting_where(
        &self,
        target: bool,
        mins: Vector,
        maxs: Vector,
        keep: &dyn Fn(Vector, Vector) -> bool,
        ask_built: bool,
    ) -> Vec<&TriMesh> {
        let layer = if target {
            match &self.target {
                Some(l) => l,
                None => return Vec::new(),
            }
        } else {
            &self.mesh
        };
        self.layer_tiles_under(layer, mins, maxs, false, true, Some((keep, ask_built)))
    }

    fn layer_tiles_under<'a>(
        &self,
        layer: &'a Layer,
        mins: Vector,
        maxs: Vector,
        all: bool,
        cull: bool,
        keep: Option<(KeepTile<'_>, bool)>,
    ) -> Vec<&'a TriMesh> {
        let g = &layer.grid;
        let (tx, ty) = (layer.tiles_x, layer.tiles.len() / layer.tiles_x);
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
                let (i0, j0) = (ti * TILE_CELLS, tj * TILE_CELLS);
                if cull {
                    let b = layer.bounds[tj * tx + ti]
                        .get_or_init(|| g.node_bounds(i0, i0 + TILE_CELLS, j0, j0 + TILE_CELLS));
                    match b {
                        None => continue,
                        Some([lo, hi]) => {
                            if (*lo - maxs).max_element() > CULL_MARGIN_M
                                || (mins - *hi).max_element() > CULL_MARGIN_M
                            {
                                continue;
                            }
                            let grow = Vector::splat(CULL_MARGIN_M);
                            let built = layer.tiles[tj * tx + ti].get().is_some();
                            if keep.is_some_and(|(k, ask_built)| {
                                (ask_built || !built) && !k(*lo - grow, *hi + grow)
                            }) {
                                continue;
                            }
                        }
                    }
                }
                let tile = layer.tiles[tj * tx + ti]
                    .get_or_init(|| g.mesh(i0, i0 + TILE_CELLS, j0, j0 + TILE_CELLS));
                if let Some(m) = tile {
                    out.push(m);
                }
            }
        }
        out
    }

    /// The hidden side's pieces whose bounding boxes meet the camera-frame box `[mins, maxs]`.
    pub(super) fn hidden_under(
        &self,
        mins: Vector,
        maxs: Vector,
    ) -> impl Iterator<Item = (&dyn Shape, Option<&super::exact::Pieces>)> {
        self.hidden
            .iter()
            .zip(&self.hidden_placed)
            .filter_map(move |(h, placed)| {
                let b = h.compute_local_aabb();
                let apart = b.mins.x > maxs.x
                    || b.mins.y > maxs.y
                    || b.mins.z > maxs.z
                    || b.maxs.x < mins.x
                    || b.maxs.y < mins.y
                    || b.maxs.z < mins.z;
                (!apart).then_some((h.as_ref(), placed.as_ref()))
            })
    }

    /// The hidden side's pieces (see [`super::hidden`]), camera frame.
    pub fn hidden_pieces(&self) -> &[SharedShape] {
        &self.hidden
    }

    /// The depth mesh's tiles under the image of a camera-frame box `[mins, maxs]` (metres),
    /// built on first use and cloned: the observed surface as another stage (the hold
    /// simulation) collides with it.
    pub fn meshes_in_box(&self, mins: [f64; 3], maxs: [f64; 3]) -> Vec<TriMesh> {
        let v = |p: [f64; 3]| Vector::new(p[0] as f32, p[1] as f32, p[2] as f32);
        self.tiles_under(v(mins), v(maxs), false)
            .into_iter()
            .cloned()
            .collect()
    }

    /// The camera the scene was built with.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// Triangles in the tiles built so far (the depth mesh and the target's surface).
    pub fn triangles_built(&self) -> usize {
        self.mesh.triangles_built() + self.target.as_ref().map_or(0, Layer::triangles_built)
    }

    /// The depth mesh's grid square under the image of `p` (camera frame), for diagnostics:
    /// its four nodes, which of them were filled, and whether it spans a depth jump (a wall
    /// closing an occlusion shadow); `None` outside the grid.
    pub fn mesh_square_at(&self, p: &nalgebra::Point3<f64>) -> Option<MeshSquare> {
        let g = &self.mesh.grid;
        let px = self.camera.project(p)?;
        let s = f64::from(g.stride);
        let (fi, fj) = (
            ((px.x - f64::from(g.x0)) / s).floor(),
            ((px.y - f64::from(g.y0)) / s).floor(),
        );
        if fi < 0.0 || fj < 0.0 || fi + 1.0 >= g.nx as f64 || fj + 1.0 >= g.ny as f64 {
            return None;
        }
        let (i, j) = (fi as usize, fj as usize);
        let q = [(i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)];
        let nodes = q.map(|(a, b)| {
            g.nodes[b * g.nx + a].map(|v| [f64::from(v.x), f64::from(v.y), f64::from(v.z)])
        });
        let filled = q.map(|(a, b)| g.filled[b * g.nx + a]);
        let zs: Vec<f64> = nodes.iter().flatten().map(|v| v[2]).collect();
        let (lo, hi) = zs
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), z| (l.min(*z), h.max(*z)));
        Some(MeshSquare {
            nodes,
            filled,
            jump: zs.len() == 4 && hi - lo > f64::from(g.max_jump) * lo,
        })
    }

    /// Whether the target's own surface is an obstacle in this scene.
    pub fn has_target(&self) -> bool {
        self.target.is_some()
    }
}

/// At most [`SUPPORT_SAMPLES`] of the grid's nodes, evenly spaced, for the support plane.
fn support_sample(grid: &Grid) -> Vec<nalgebra::Point3<f64>> {
    let nodes: Vec<&Vector> = grid.nodes.iter().flatten().collect();
    let step = nodes.len().div_ceil(SUPPORT_SAMPLES).max(1);
    nodes
        .iter()
        .step_by(step)
        .map(|v| nalgebra::Point3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z)))
        .collect()
}

/// The top face of the container's floor slab (camera frame, normal towards the camera): the
/// box whose thinnest axis lies within 30° of gravity, the largest of them across it; `None`
/// without one.
fn floor_plane(
    container: &[ContainerBox],
    gravity: &nalgebra::Unit<nalgebra::Vector3<f64>>,
) -> Option<crate::plane::Plane> {
    container
        .iter()
        .filter_map(|b| {
            let h = b.half_extents_m;
            let thin = (0..3).min_by(|&i, &j| h[i].total_cmp(&h[j]))?;
            let axis = b.pose.rotation * nalgebra::Vector3::ith(thin, 1.0);
            let up = if axis.dot(gravity) > 0.0 { -axis } else { axis };
            (up.dot(gravity) <= -(30f64.to_radians().cos())).then(|| {
                let area: f64 = (0..3).filter(|&k| k != thin).map(|k| h[k]).product();
                let top = b.pose.translation.vector + up * h[thin];
                (nalgebra::Point3::from(top), up, area)
            })
        })
        .max_by(|a, b| a.2.total_cmp(&b.2))
        .map(|(point, up, _)| crate::plane::Plane {
            point,
            normal: nalgebra::Unit::new_normalize(up),
        })
}

/// The most depth nodes the support plane is fitted to (see [`super::hidden::gravity_from_nodes`]).
pub const SUPPORT_SAMPLES: usize = 2000;

/// Least share of a node's cell that must have depth (and be of the layer) for
/// [`cell_median`] to stand for it.
const CELL_MEDIAN_SHARE: f64 = 0.5;

/// How many noise deviations the depths of a node's cell may spread over for it to count as
/// one smooth surface (`cell_median`): the range of 16 normal samples passes 6σ about once in
/// 400 cells, and an edge between two surfaces further apart than that keeps its own pixel.
pub const CELL_SMOOTH_SIGMAS: f64 = 6.0;

/// The median depth of the `stride × stride` cell about pixel `(x, y)` (the pixels with depth
/// that `keep` accepts), when they are at least [`CELL_MEDIAN_SHARE`] of it and spread over at
/// most [`CELL_SMOOTH_SIGMAS`] of the sensor's noise `σ = noise_per_m · z²` at that depth (a
/// smooth surface, not an edge), less [`MEDIAN_PROUD_SIGMAS`] of the median's own error; else
/// `None` (the node keeps its own pixel's depth). One pixel's noise is not surface: a node at a
/// pixel 2.5σ nearer than the surface (one in 160) makes the mesh stand 5 mm proud of a floor at
/// 0.8 m, and a finger over a few dozen nodes meets one such; the median of a cell's 16 pixels
/// errs by a third of σ, and the node stands three of those proud (0.94σ: 1.8 mm at 0.7 m), so
/// that the surface still errs towards occupied, as the truth's neighbours ask (a finger that
/// grazed a mug where each node was its pixel's depth refused it, fit seed 5703).
fn cell_median(
    depth: &DepthMap,
    x: i64,
    y: i64,
    stride: u32,
    noise_per_m: f64,
    keep: &impl Fn(i64, i64) -> bool,
) -> Option<f32> {
    let s = i64::from(stride);
    if s < 2 {
        return None;
    }
    let lo = -(s / 2);
    let mut zs: Vec<f32> = Vec::with_capacity((s * s) as usize);
    for yy in y + lo..y + lo + s {
        for xx in x + lo..x + lo + s {
            if let Some(z) = depth.get(xx, yy)
                && keep(xx, yy)
            {
                zs.push(z);
            }
        }
    }
    if (zs.len() as f64) < CELL_MEDIAN_SHARE * (s * s) as f64 {
        return None;
    }
    zs.sort_by(f32::total_cmp);
    let n = zs.len();
    let med = if n % 2 == 1 {
        zs[n / 2]
    } else {
        0.5 * (zs[n / 2 - 1] + zs[n / 2])
    };
    let sigma = noise_per_m * f64::from(med).powi(2);
    // The median's own error is `√(π/2) σ / √n`; the node stands that, three times, nearer the
    // camera, so that it errs towards occupied as one pixel's spikes did, by 2 mm at 0.7 m.
    let proud =
        MEDIAN_PROUD_SIGMAS * (std::f64::consts::FRAC_PI_2).sqrt() * sigma / (n as f64).sqrt();
    (f64::from(zs[n - 1] - zs[0]) <= CELL_SMOOTH_SIGMAS * sigma)
        .then_some((f64::from(med) - proud) as f32)
}

/// How many of the median's own deviations a node of `cell_median` stands nearer the camera
/// than the median.
pub const MEDIAN_PROUD_SIGMAS: f64 = 3.0;

/// Grid nodes from which the collision grid shares its rows with a second thread (about
/// 0.4 µs a node, most of it inverting the lens: a thread costs some tens of µs).
pub const PARALLEL_GRID_NODES: usize = 20_000;

/// Rows a thread of [`grid_where`] takes at a time: 8 rows of a 1280 px frame at stride 3,
/// about 0.4 ms.
const GRID_BAND_ROWS: usize = 8;

/// Whether a job of `n` items (at least `least`) is worth a second thread: the machine has a
/// second core, `RAYON_NUM_THREADS` does not ask for one thread, and the caller is not one of a
/// rayon pool's workers (`girth eval` and `girth clear` already keep every core busy with an
/// object each).
pub fn second_core(n: usize, least: usize) -> bool {
    n >= least
        && rayon::current_thread_index().is_none()
        && std::env::var("RAYON_NUM_THREADS").map_or(true, |v| v.trim() != "1")
        && std::thread::available_parallelism().is_ok_and(|c| c.get() > 1)
}

/// The back-projected grid over `region` with `stride`: every pixel with depth that `keep`
/// accepts becomes a node, at its cell's median depth ([`cell_median`]) with
/// `noise_per_m > 0`.
#[allow(clippy::too_many_arguments)]
fn grid_where(
    depth: &DepthMap,
    camera: &Camera,
    region: [u32; 4],
    stride: u32,
    max_jump: f64,
    close_shadows: bool,
    noise_per_m: f64,
    keep: impl Fn(i64, i64) -> bool + Sync,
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
    let mut nodes = vec![None; nx * ny];
    let filled = vec![false; nx * ny];
    // The lattice column and row of node (0, 0) (the region starts on the lattice).
    let origin = (x0 % stride == 0 && y0 % stride == 0)
        .then_some(((x0 / stride) as usize, (y0 / stride) as usize));
    // Rows `j0..` into `out` (whole rows), with this thread's table of the rays of the grid's
    // lattice, asked for once for them (nodes lie on multiples of the stride:
    // `Scene::from_depth`).
    let rows = |j0: usize, out: &mut [Option<Vector>]| {
        with_lattice_rays(camera, depth.dimensions(), stride, |rays| {
            for (dj, row) in out.chunks_mut(nx.max(1)).enumerate() {
                let j = j0 + dj;
                let y = i64::from(y0) + (j as i64) * i64::from(stride);
                for (i, node) in row.iter_mut().enumerate() {
                    let x = i64::from(x0) + (i as i64) * i64::from(stride);
                    if !keep(x, y) {
                        continue;
                    }
                    let Some(z) = depth.get(x, y) else { continue };
                    let z = if noise_per_m > 0.0 {
                        cell_median(depth, x, y, stride, noise_per_m, &keep).unwrap_or(z)
                    } else {
                        z
                    };
                    let p = match origin {
                        Some((c, r)) => rays.back_project_node(c + i, r + j, f64::from(z)),
                        None => rays.back_project(x, y, f64::from(z)),
                    };
                    *node = p.map(|p| point_to_glam(&p));
                }
            }
        })
    };
    // Each node is its own pixel's (the lens inverted there by the same function, whichever
    // thread's table holds it), so the grid is the same however its rows are shared. The two
    // threads take bands of rows in turn as they come free, so a second thread that starts
    // late (a busy machine) leaves the first only its band in hand to wait for.
    if second_core(nx * ny, PARALLEL_GRID_NODES) {
        let band = GRID_BAND_ROWS.min(ny.max(1));
        let bands = std::sync::Mutex::new(nodes.chunks_mut(band * nx).enumerate());
        let take = || {
            loop {
                let next = bands.lock().map(|mut b| b.next());
                let Ok(Some((k, out))) = next else { return };
                rows(k * band, out);
            }
        };
        std::thread::scope(|s| {
            let other = s.spawn(take);
            take();
            other.join().expect("the grid's second thread");
        });
    } else {
        rows(0, &mut nodes);
    }
    Grid {
        x0,
        y0,
        nx,
        ny,
        stride,
        nodes,
        max_jump: max_jump as f32,
        close_shadows,
        shadow_walls_m: 0.0,
        filled,
    }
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
    let r = i64::from(opts.target_dilate_px);
    // The target's pixels' bounds near the region (only nodes of the region are asked): a node
    // farther than `r` from them is not the target's, without looking at its neighbourhood.
    let near = target.and_then(|m| mask_bounds(m, region, r));
    let is_target = |x: i64, y: i64| -> bool {
        let Some(m) = target else { return false };
        match near {
            Some([bx0, by0, bx1, by1])
                if x + r >= bx0 && x - r <= bx1 && y + r >= by0 && y - r <= by1 => {}
            _ => return false,
        }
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
    let mut grid = grid_where(
        depth,
        camera,
        region,
        stride,
        opts.max_jump,
        opts.close_shadows,
        opts.depth_noise_per_m,
        |x, y| !is_target(x, y),
    );
    fill_missing(
        &mut grid,
        depth,
        camera,
        opts.fill_missing_nodes,
        opts.stereo_baseline_m,
        &|x, y| !is_target(x, y),
    );
    grid
}

/// The bounds `[x0, y0, x1, y1]` (inclusive) of the mask's set pixels within `region` grown by
/// `r` px (clipped to the image), `None` when there are none there.
fn mask_bounds(m: &GrayImage, region: [u32; 4], r: i64) -> Option<[i64; 4]> {
    let (w, h) = (i64::from(m.width()), i64::from(m.height()));
    let xa = (i64::from(region[0]) - r).clamp(0, w);
    let xb = (i64::from(region[2]) + r).clamp(0, w);
    let ya = (i64::from(region[1]) - r).clamp(0, h);
    let yb = (i64::from(region[3]) + r).clamp(0, h);
    let raw = m.as_raw();
    let mut out: Option<[i64; 4]> = None;
    for y in ya..yb {
        let row = &raw[(y * w + xa) as usize..(y * w + xb) as usize];
        if row.iter().fold(0u8, |a, &v| a | v) == 0 {
            continue;
        }
        let (Some(first), Some(last)) = (
            row.iter().position(|&v| v > 0),
            row.iter().rposition(|&v| v > 0),
        ) else {
            continue;
        };
        let (fx, lx) = (xa + first as i64, xa + last as i64);
        out = Some(match out {
            None => [fx, y, lx, y],
            Some([x0, y0, x1, _]) => [x0.min(fx), y0, x1.max(lx), y],
        });
    }
    out
}

/// Fills the missing nodes of `grid` (no depth, pixels of the layer: `of_layer`) that have a
/// valid node within `window` nodes on both sides along their row (see
/// [`SceneOptions::fill_missing_nodes`]): with `baseline_m > 0` at the stereo bound
/// ([`stereo_fill_depth`]) between those two depths, else at the nearer of the two;
/// back-projected through the node's own pixel. A scan stops at a pixel not of the layer (the
/// target's pixels are cut out of the neighbours' mesh, not missing).
fn fill_missing(
    grid: &mut Grid,
    depth: &DepthMap,
    camera: &Camera,
    window: u32,
    baseline_m: f64,
    of_layer: &dyn Fn(i64, i64) -> bool,
) {
    if window == 0 {
        return;
    }
    let w = window as usize;
    let s = i64::from(grid.stride);
    let px = |g: &Grid, i: usize, j: usize| {
        (
            i64::from(g.x0) + i as i64 * s,
            i64::from(g.y0) + j as i64 * s,
        )
    };
    let mut fills = Vec::new();
    for j in 0..grid.ny {
        let row = j * grid.nx;
        for i in 0..grid.nx {
            if grid.nodes[row + i].is_some() {
                continue;
            }
            let (x, y) = px(grid, i, j);
            if depth.get(x, y).is_some() || !of_layer(x, y) {
                continue;
            }
            // The nearest valid node on each side.
            let side = |range: &mut dyn Iterator<Item = usize>| -> Option<f32> {
                for k in range {
                    if let Some(v) = grid.nodes[row + k] {
                        return Some(v.z);
                    }
                    let (xx, yy) = px(grid, k, j);
                    if depth.get(xx, yy).is_some() || !of_layer(xx, yy) {
                        return None;
                    }
                }
                None
            };
            let left = side(&mut (i.saturating_sub(w)..i).rev());
            let right = side(&mut (i + 1..(i + 1 + w).min(grid.nx)));
            let (Some(a), Some(b)) = (left, right) else {
                continue;
            };
            let (near, far) = (f64::from(a.min(b)), f64::from(a.max(b)));
            let z = if baseline_m > 0.0 {
                let reach = i64::try_from(w).unwrap_or(i64::MAX) * s;
                stereo_fill_depth(depth, camera, (x, y), reach, s, baseline_m).clamp(near, far)
            } else {
                near
            };
            fills.push((row + i, x, y, z));
        }
    }
    // Back-projected after the scan (which may ask the table itself, `stereo_fill_depth`), with
    // the table asked for once.
    with_lattice_rays(camera, depth.dimensions(), grid.stride, |rays| {
        for (k, x, y, z) in fills {
            if let Some(p) = rays.back_project(x, y, z) {
                grid.nodes[k] = Some(point_to_glam(&p));
                grid.filled[k] = true;
            }
        }
    });
}

/// Pixels of slack in [`stereo_fill_depth`]'s line: the sensor also drops a pixel on each side
/// of every depth discontinuity (the occluder's own edge among them), which its partner does see,
/// so the occluder's true edge may lie that far beyond its last measured pixel.
pub const STEREO_SLACK_PX: i64 = 2;

/// Rows on either side of a missing pixel's own that [`stereo_fill_depth`] asks at least: the
/// partner's epipolar lines are the image rows only in an undistorted image, and the sensor
/// drops a pixel above and below every hole too.
pub const STEREO_ROWS: i64 = 2;

/// The nearest depth the surface at missing pixel `(x, y)` can have if the stereo partner,
/// `baseline_m` along the camera's `±x`, could not see it (see
/// [`SceneOptions::stereo_baseline_m`]), for a node of a grid of stride `near_px`:
/// `1 / max(t)` over the measured pixels within `reach_px` on either side, in its row and
/// `max(near_px − 1,` [`STEREO_ROWS`]`)` rows about it, where a pixel of depth `z'` gives
/// `t = 1/z'` when it lies within one stride (both ways) and else
/// `t = 1/z' − max(0, |u' − u| − slack) / b` (`u` the normalised image `x`, `slack`
/// [`STEREO_SLACK_PX`] pixels in those units). Beyond a stride, that is the line from the
/// partner grazing the pixel, moved out by the slack. Within one, the mesh is linear between
/// this node and the next, and the occluder's true edge may lie anywhere between them: only the
/// occluder's own depth at this node keeps the square between covering that edge. Both sides
/// are asked, so the partner's side need not be known; every measured pixel may be the
/// blocker, so taking them all only brings the bound nearer. `+∞` when no pixel bounds it.
pub fn stereo_fill_depth(
    depth: &DepthMap,
    camera: &Camera,
    (x, y): (i64, i64),
    reach_px: i64,
    near_px: i64,
    baseline_m: f64,
) -> f64 {
    let size = depth.dimensions();
    let u = |xx: i64| super::rays::back_project(camera, size, xx, y, 1.0).map(|p| p.x);
    let (Some(u0), true) = (u(x), baseline_m > 0.0) else {
        return f64::INFINITY;
    };
    let slack = STEREO_SLACK_PX as f64 / camera.fx.max(1e-9);
    let rows = (near_px - 1).max(STEREO_ROWS);
    let mut best = 0.0f64;
    for yy in y - rows..=y + rows {
        for xx in (x - reach_px).max(0)..=(x + reach_px).min(i64::from(size.0) - 1) {
            let Some(z) = depth.get(xx, yy) else { continue };
            let inv = if (xx - x).abs() < near_px && (yy - y).abs() < near_px {
                1.0 / f64::from(z)
            } else {
                let Some(ux) = u(xx) else { continue };
                1.0 / f64::from(z) - ((ux - u0).abs() - slack).max(0.0) / baseline_m
            };
            best = best.max(inv);
        }
    }
    if best > 0.0 {
        1.0 / best
    } else {
        f64::INFINITY
    }
}

/// The target's own visible surface on the same grid as [`build_grid`]: only pixels of the
/// target mask eroded by [`SceneOptions::target_erode_px`] (its silhouette's mixed pixels are
/// not surface), and no walls across depth jumps (a jump inside the target is its own
/// self-occlusion, and the volume behind it is the object, which the fingers straddle).
fn build_target_grid(
    depth: &DepthMap,
    camera: &Camera,
    mask: &GrayImage,
    region: [u32; 4],
    stride: u32,
    opts: &SceneOptions,
) -> Grid {
    let r = i64::from(opts.target_erode_px);
    let (w, h) = (i64::from(mask.width()), i64::from(mask.height()));
    let on = |x: i64, y: i64| {
        (0..w).contains(&x) && (0..h).contains(&y) && mask.get_pixel(x as u32, y as u32).0[0] > 0
    };
    let inside =
        |x: i64, y: i64| -> bool { (y - r..=y + r).all(|yy| (x - r..=x + r).all(|xx| on(xx, yy))) };
    let mut grid = grid_where(
        depth,
        camera,
        region,
        stride,
        opts.max_jump,
        false,
        opts.depth_noise_per_m,
        |x, y| on(x, y) && inside(x, y),
    );
    // The target's own missing depth (a cup's dark inside, its stereo shadow on itself) is not
    // known to be free either: a finger may not dip into it, however wide the hole (it is
    // bounded by the object's own surface on both sides).
    let window = if opts.fill_missing_nodes > 0 {
        u32::try_from(grid.nx).unwrap_or(u32::MAX)
    } else {
        0
    };
    fill_missing(
        &mut grid,
        depth,
        camera,
        window,
        opts.stereo_baseline_m,
        &|x, y| on(x, y) && inside(x, y),
    );
    grid.shadow_walls_m = opts.target_shadow_m.max(0.0) as f32;
    grid
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collide::fixtures::{block_scene, depth_scene, empty_profile};
    use nalgebra::{Isometry3, Point2};

    /// The first hit of the camera ray through pixel `(x, y)` on the scene's depth mesh, as a
    /// depth (camera z), metres.
    fn ray_depth(scene: &Scene, cam: &Camera, x: f64, y: f64) -> Option<f64> {
        use parry3d::query::{Ray, RayCast};
        let d = cam.back_project(Point2::new(x, y), 1.0).unwrap();
        let ray = Ray::new(
            Vector::ZERO,
            Vector::new(d.x as f32, d.y as f32, d.z as f32),
        );
        scene
            .meshes_in_box([-1.0, -1.0, 0.3], [1.0, 1.0, 1.0])
            .iter()
            .filter_map(|m| m.cast_local_ray(&ray, 10.0, true))
            .reduce(f32::min)
            .map(|t| f64::from(t) * d.z)
    }

    /// A stereo shadow: 12 px of missing depth beside the block's +x edge (x ∈ [700, 712),
    /// between its top at 0.6 m and the table at 0.7 m: the partner's disparity difference,
    /// `900 · 0.055 · (1/0.6 − 1/0.7)` = 11.8 px). With the older rule (`stereo_baseline_m` 0)
    /// the camera ray through the band meets the occluder's depth (0.6 m) all across: a shelf.
    /// With the partner's bound it meets 0.6 m up to the first filled node (within a stride of
    /// the block's last pixel, x = 699) and a ramp beyond it, deeper than the block's top and
    /// nearer than the table (the band's true surface); unfilled, it passes through the hole. A
    /// hole 100 px wide in the open table (25 grid nodes, beyond the 12-node window) stays open
    /// either way.
    #[test]
    fn missing_depth_beside_an_edge_is_filled_within_the_stereo_bound() {
        let (cam, mut depth) = block_scene();
        for y in 300..420 {
            for x in (700..712).chain(900..1000) {
                depth.set(x, y, 0.0);
            }
        }
        let g = Gripper::parallel_boxes("t", 0.08, 0.05, 0.02, 0.01, 0.02, 0.02, 70.0);
        let build = |fill: u32, baseline: f64| {
            depth_scene(
                &depth,
                &cam,
                &g,
                None,
                &SceneOptions {
                    region: false,
                    fill_missing_nodes: fill,
                    stereo_baseline_m: baseline,
                    ..Default::default()
                },
            )
        };
        let d = SceneOptions::default();
        assert_eq!(d.stereo_baseline_m, 0.0, "off by default");
        let (stereo, shelf, open) = (
            build(d.fill_missing_nodes, 0.055),
            build(d.fill_missing_nodes, 0.0),
            build(0, 0.0),
        );
        // The stride is 4 px here: nodes at x = 700, 704, 708 are missing, 696 (block) and 712
        // (table) are not.
        assert_eq!(stereo.stride_px, 4);
        for x in [699.0, 702.0, 705.0] {
            let z = ray_depth(&shelf, &cam, x, 360.0).expect("the filled band is a surface");
            assert!((z - 0.6).abs() < 1e-4, "x {x}: {z}");
            assert_eq!(ray_depth(&open, &cam, x, 360.0), None, "x {x}");
        }
        let z = ray_depth(&stereo, &cam, 699.0, 360.0).unwrap();
        assert!((z - 0.6).abs() < 1e-4, "{z}");
        let ramp: Vec<Option<f64>> = [702.0, 705.0, 709.0]
            .iter()
            .map(|&x| ray_depth(&stereo, &cam, x, 361.0))
            .collect();
        assert!(
            ramp.iter()
                .all(|z| z.is_some_and(|z| z > 0.6 + 1e-3 && z < 0.7)),
            "{ramp:?}"
        );
        assert_eq!(ray_depth(&stereo, &cam, 950.0, 360.0), None);
        // Away from the holes the meshes are the table.
        let z = ray_depth(&stereo, &cam, 800.0, 360.0).unwrap();
        assert!((z - 0.7).abs() < 1e-4, "{z}");
    }

    /// The partner's bound of a pixel beside a 0.1 m step, by hand: the step's edge 10 px
    /// away, less 2 px of slack, so 8 px of the line's fall at 1/(f·b) per px in 1/z; within a
    /// stride (4 px) of it, the step's own depth.
    #[test]
    fn the_stereo_bound_falls_from_the_occluder_at_the_partners_rate() {
        let cam = Camera::pinhole(900.0, 900.0, 639.5, 359.5).unwrap();
        let mut depth = DepthMap::from_metres(1280, 720, vec![0.7; 1280 * 720]);
        for y in 0..720 {
            for x in 0..1280 {
                if x >= 650 {
                    depth.set(x, y, 0.6);
                } else if x >= 630 {
                    depth.set(x, y, 0.0);
                }
            }
        }
        let z = stereo_fill_depth(&depth, &cam, (640, 360), 48, 4, 0.055);
        let want = 1.0 / (1.0 / 0.6 - 8.0 / 900.0 / 0.055);
        assert!((z - want).abs() < 1e-6, "{z} vs {want}");
        // Within a stride, the occluder's depth; without a baseline, no bound.
        let z = stereo_fill_depth(&depth, &cam, (647, 360), 48, 4, 0.055);
        assert!((z - 0.6).abs() < 1e-6, "{z}");
        assert!(stereo_fill_depth(&depth, &cam, (640, 360), 48, 4, 0.0).is_infinite());
    }

    /// The block of the fixture as the target (its mask: x ∈ [600, 700), y ∈ [300, 420), top at
    /// 0.6 m over the table at 0.7 m). A ray along the camera's x at 0.65 m depth, below the
    /// block's top and above the table, crosses the volume hidden under the block's silhouette:
    /// with the target's shadow walls it meets the wall through the outermost node of the eroded
    /// mask (x = 604 px and 696 px, stride 4), from either side; without them, neither the
    /// target's surface nor the depth mesh (the block's pixels cut out) stops it.
    #[test]
    fn the_volume_under_the_targets_silhouette_is_walled_off() {
        use parry3d::query::{Ray, RayCast};
        let (cam, depth) = block_scene();
        let mut mask = GrayImage::new(1280, 720);
        for y in 300..420 {
            for x in 600..700 {
                mask.put_pixel(x, y, image::Luma([255]));
            }
        }
        let g = Gripper::parallel_boxes("t", 0.08, 0.05, 0.02, 0.01, 0.02, 0.02, 70.0);
        let build = |walls: f64| {
            depth_scene(
                &depth,
                &cam,
                &g,
                Some(&mask),
                &SceneOptions {
                    region: false,
                    target_shadow_m: walls,
                    ..Default::default()
                },
            )
        };
        let (walled, open) = (build(0.3), build(0.0));
        assert_eq!(walled.stride_px, 4);
        let z = 0.65f32;
        let (lo, hi) = (Vector::new(-1.0, -1.0, 0.3), Vector::new(1.0, 1.0, 1.0));
        let first_hit = |scene: &Scene, from: f32, dir: f32| {
            let ray = Ray::new(Vector::new(from, 0.0, z), Vector::new(dir, 0.0, 0.0));
            scene
                .target_tiles_under(lo, hi)
                .into_iter()
                .chain(scene.tiles_under(lo, hi, true))
                .filter_map(|m| m.cast_local_ray(&ray, 1.0, true))
                .reduce(f32::min)
                .map(|t| from + dir * t)
        };
        for (from, dir, px) in [(-0.1f32, 1.0f32, 604.0f64), (0.1, -1.0, 696.0)] {
            let expect = (px - 639.5) / 900.0 * f64::from(z);
            let x = first_hit(&walled, from, dir).expect("the wall");
            assert!((f64::from(x) - expect).abs() < 1e-4, "{x} vs {expect}");
            assert_eq!(first_hit(&open, from, dir), None);
        }
    }

    /// The grid built in two bands (its lower half in a thread of its own, `second_core`) is
    /// the camera's own back-projection of every node's pixel at its depth, bit for bit, with a
    /// strongly distorting lens, the region off the lattice and on it, holes and the target cut
    /// out: the band a node was computed in does not show.
    #[test]
    fn a_grid_built_in_two_bands_is_the_cameras_back_projection() {
        let lens = crate::collide::fixtures::strong_lens();
        let cam = Camera::pinhole(900.0, 940.0, 646.0, 352.0)
            .unwrap()
            .with_distortion(lens);
        let mut depth = crate::collide::fixtures::block_depth();
        for (x, y) in (0..1280).step_by(7).zip((0..720).step_by(4)) {
            depth.set(x, y, 0.0);
        }
        let mut mask = GrayImage::new(1280, 720);
        for y in 300..420 {
            for x in 600..700 {
                mask.put_pixel(x, y, image::Luma([255]));
            }
        }
        for (region, stride) in [([0, 0, 1280, 720], 3), ([7, 5, 1280, 700], 4)] {
            let nodes = |g: &Grid| g.nx * g.ny;
            let opts = SceneOptions::default();
            let grid = build_grid(&depth, &cam, Some(&mask), region, stride, &opts);
            assert!(nodes(&grid) >= PARALLEL_GRID_NODES, "{}", nodes(&grid));
            let (mut some, mut none) = (0, 0);
            for j in 0..grid.ny {
                for i in 0..grid.nx {
                    let k = j * grid.nx + i;
                    if grid.filled[k] {
                        continue;
                    }
                    let (x, y) = (region[0] + i as u32 * stride, region[1] + j as u32 * stride);
                    let on_target = (598..702).contains(&x) && (298..422).contains(&y);
                    let want = depth
                        .get(i64::from(x), i64::from(y))
                        .filter(|_| !on_target)
                        .and_then(|z| {
                            cam.back_project(Point2::new(f64::from(x), f64::from(y)), f64::from(z))
                        })
                        .map(|p| point_to_glam(&p));
                    assert_eq!(grid.nodes[k], want, "node ({i}, {j}) of {region:?}");
                    if want.is_some() { some += 1 } else { none += 1 }
                }
            }
            assert!(some > 10_000 && none > 100, "{some} {none}");
        }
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
}
