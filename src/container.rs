//! The container a scene stands in (a tote: a floor and four walls), as plain geometry that
//! `collide`, `scene` and `sim` share.
//!
//! [`BoxSpec`] is the box in its own (world) frame, as the scene generator builds it;
//! [`ContainerBox`] is one of its slabs placed in the camera frame, as the collision scene takes
//! it; [`container_from_truth`] turns a generated frame's ground truth into those slabs.

use nalgebra::{Isometry3, Point3, Vector3};

use crate::io::truth::Truth;
use crate::mesh::TriangleMesh;

/// The open box the objects are dropped into.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxSpec {
    /// Inner size `[x, y, z]`, m (z = wall height above the inner floor).
    pub inner_size_m: [f64; 3],
    /// Wall and floor thickness, m.
    pub wall_m: f64,
}

impl Default for BoxSpec {
    /// 0.40 × 0.30 × 0.15 m inside, 10 mm walls: the size of CLUBS' boxes.
    fn default() -> Self {
        Self {
            inner_size_m: [0.40, 0.30, 0.15],
            wall_m: 0.01,
        }
    }
}

impl BoxSpec {
    /// World pose of the inner floor's centre (`z = wall_m`, axes along the world's).
    pub fn floor_pose_world(&self) -> Isometry3<f64> {
        Isometry3::translation(0.0, 0.0, self.wall_m)
    }

    /// The five slabs (floor, walls ±x, ±y) as `(centre, half extents)` in the world.
    pub fn slabs(&self) -> Vec<(Vector3<f64>, Vector3<f64>)> {
        let [lx, ly, lz] = self.inner_size_m;
        let w = self.wall_m;
        let zc = w + lz / 2.0;
        vec![
            (
                Vector3::new(0.0, 0.0, w / 2.0),
                Vector3::new(lx / 2.0 + w, ly / 2.0 + w, w / 2.0),
            ),
            (
                Vector3::new(lx / 2.0 + w / 2.0, 0.0, zc),
                Vector3::new(w / 2.0, ly / 2.0 + w, lz / 2.0),
            ),
            (
                Vector3::new(-lx / 2.0 - w / 2.0, 0.0, zc),
                Vector3::new(w / 2.0, ly / 2.0 + w, lz / 2.0),
            ),
            (
                Vector3::new(0.0, ly / 2.0 + w / 2.0, zc),
                Vector3::new(lx / 2.0, w / 2.0, lz / 2.0),
            ),
            (
                Vector3::new(0.0, -ly / 2.0 - w / 2.0, zc),
                Vector3::new(lx / 2.0, w / 2.0, lz / 2.0),
            ),
        ]
    }

    /// The box as one closed-slab mesh in the world frame.
    pub fn mesh_world(&self) -> TriangleMesh {
        let mut m = TriangleMesh::default();
        for (c, h) in self.slabs() {
            m.append(&TriangleMesh::cuboid(h).transformed(&Isometry3::translation(c.x, c.y, c.z)));
        }
        m
    }

    /// True when a world point lies within the inner walls (xy, with `tol_m` slack) and above the
    /// inner floor (less `tol_m`).
    pub fn contains_xy(&self, p: &Point3<f64>, tol_m: f64) -> bool {
        let [lx, ly, _] = self.inner_size_m;
        p.x.abs() <= lx / 2.0 + tol_m && p.y.abs() <= ly / 2.0 + tol_m && p.z >= self.wall_m - tol_m
    }
}

/// A box of the container (a tote's wall or floor), camera frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContainerBox {
    /// Centre and orientation, camera frame.
    pub pose: Isometry3<f64>,
    /// Half extents along the box's own x, y, z, metres.
    pub half_extents_m: [f64; 3],
}

/// The container of a generated scene (floor and four walls, [`BoxSpec::slabs`] with the
/// generator's wall thickness) as collision boxes in the camera frame, from its ground truth.
///
/// `box.pose_world` is the pose of the inner floor's centre; the slabs are laid out about the
/// box's outer bottom, `wall_m` below it.
pub fn container_from_truth(truth: &Truth) -> Vec<ContainerBox> {
    let spec = BoxSpec {
        inner_size_m: truth.box_.inner_size_m,
        ..BoxSpec::default()
    };
    let world_from_floor = truth.box_.pose_world.to_iso();
    let cam_from_world = truth.world_from_camera.to_iso().inverse();
    spec.slabs()
        .into_iter()
        .map(|(c, h)| {
            let local = nalgebra::Isometry3::translation(c.x, c.y, c.z - spec.wall_m);
            ContainerBox {
                pose: cam_from_world * world_from_floor * local,
                half_extents_m: [h.x, h.y, h.z],
            }
        })
        .collect()
}
