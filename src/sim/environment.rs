//! What the grasped object and the hand meet besides each other: gravity, the container, a table,
//! the observed depth surface, and the other objects. Camera frame throughout.

use std::path::Path;

use nalgebra::{Isometry3, Point3, Unit, UnitQuaternion, Vector3};
use parry3d::shape::{SharedShape, TriMesh};

use super::object::Object;
use super::{ContainerBox, SimError, Truth};

/// A table: the plane through `point_cam` with unit normal `up_cam` (pointing away from the
/// table, into the free space), simulated as a 2 × 2 × 0.1 m slab under that plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table {
    /// A point of the table top, camera frame.
    pub point_cam: Point3<f64>,
    /// The table's upward unit normal, camera frame.
    pub up_cam: Unit<Vector3<f64>>,
}

/// The fixed (and, with [`Clutter::Dynamic`](super::Clutter), movable) surroundings of a trial.
#[derive(Clone)]
pub struct Environment {
    /// Unit vector along gravity in the camera frame ("down").
    pub gravity_cam: Unit<Vector3<f64>>,
    /// The container's walls and floor (fixed).
    pub container: Vec<ContainerBox>,
    /// A table (fixed), when known.
    pub table: Option<Table>,
    /// The observed depth surface as fixed triangle meshes, camera frame (real frames).
    pub surface: Vec<TriMesh>,
    /// The other objects: fixed or dynamic per [`HoldParams::clutter`](super::HoldParams).
    pub others: Vec<Object>,
    /// What had to be assumed building it (objects simulated as hulls, …).
    pub warnings: Vec<String>,
}

impl std::fmt::Debug for Environment {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Environment")
            .field("gravity_cam", &self.gravity_cam)
            .field("container", &self.container.len())
            .field("table", &self.table)
            .field("surface_meshes", &self.surface.len())
            .field("others", &self.others.len())
            .finish()
    }
}

/// One fixed or dynamic thing of the environment as parry sees it, camera frame.
#[derive(Clone)]
pub(crate) struct Obstacle {
    /// For messages: `container box 2`, `table`, `depth surface`, `object 3 (can_3)`.
    pub name: String,
    pub pose: Isometry3<f64>,
    pub shape: SharedShape,
}

impl Environment {
    /// Nothing but gravity along `gravity_cam` (normalised; must be finite and non-zero).
    pub fn new(gravity_cam: Vector3<f64>) -> Result<Self, SimError> {
        let g = Unit::try_new(gravity_cam, 1e-9)
            .filter(|g| g.iter().all(|v| v.is_finite()))
            .ok_or_else(|| SimError::BadEnvironment {
                why: format!("gravity direction {gravity_cam:?} is not a finite non-zero vector"),
            })?;
        Ok(Self {
            gravity_cam: g,
            container: Vec::new(),
            table: None,
            surface: Vec::new(),
            others: Vec::new(),
            warnings: Vec::new(),
        })
    }

    /// Gravity along `gravity_cam` and a table whose top passes through `point_cam`, facing up
    /// (against gravity).
    pub fn on_table(gravity_cam: Vector3<f64>, point_cam: Point3<f64>) -> Result<Self, SimError> {
        let mut e = Self::new(gravity_cam)?;
        e.table = Some(Table {
            point_cam,
            up_cam: -e.gravity_cam,
        });
        Ok(e)
    }

    /// The world up (`z`) of a generated scene's truth, as gravity in the camera frame.
    pub fn gravity_from_truth(truth: &Truth) -> Vector3<f64> {
        let cam_from_world = truth.world_from_camera.to_iso().inverse();
        cam_from_world.rotation * -Vector3::z()
    }

    /// The environment of object `target_id` in a generated scene: gravity from the truth's
    /// `world_from_camera` (world `z` up), the `container` boxes (camera frame; see
    /// `pipeline::container_from_truth`), and every other object of the truth
    /// ([`Object::from_truth`]; their warnings are kept in [`Environment::warnings`]).
    pub fn from_truth(
        truth: &Truth,
        sensor_dir: &Path,
        target_id: u16,
        container: &[ContainerBox],
    ) -> Result<Self, SimError> {
        let mut e = Self::new(Self::gravity_from_truth(truth))?;
        e.container = container.to_vec();
        for o in truth.objects.iter().filter(|o| o.id != target_id) {
            let obj = Object::from_truth(o, sensor_dir)?;
            e.warnings.extend(obj.warnings.iter().cloned());
            e.others.push(obj);
        }
        Ok(e)
    }

    /// Checks the gravity direction, the boxes' sizes and poses, the table and the others.
    pub fn validate(&self) -> Result<(), SimError> {
        let g = self.gravity_cam.into_inner();
        if !(g.iter().all(|v| v.is_finite()) && (g.norm() - 1.0).abs() < 1e-6) {
            return Err(SimError::BadEnvironment {
                why: format!("gravity direction {g:?} is not a finite unit vector"),
            });
        }
        for (i, b) in self.container.iter().enumerate() {
            let finite = b.pose.translation.vector.iter().all(|v| v.is_finite())
                && b.pose.rotation.coords.iter().all(|v| v.is_finite());
            if !finite || !b.half_extents_m.iter().all(|v| v.is_finite() && *v > 0.0) {
                return Err(SimError::BadEnvironment {
                    why: format!(
                        "container box {i} has pose {:?} and half extents {:?} m; each must be finite and the extents > 0",
                        b.pose.translation.vector, b.half_extents_m
                    ),
                });
            }
        }
        if let Some(t) = &self.table
            && !(t.point_cam.iter().all(|v| v.is_finite())
                && t.up_cam.iter().all(|v| v.is_finite()))
        {
            return Err(SimError::BadEnvironment {
                why: "the table's point or normal is not finite".into(),
            });
        }
        for o in &self.others {
            o.validate()?;
        }
        Ok(())
    }

    /// The fixed things as parry shapes (container boxes, table, depth surface), camera frame.
    pub(crate) fn fixed_obstacles(&self) -> Vec<Obstacle> {
        let mut out = Vec::new();
        for (i, b) in self.container.iter().enumerate() {
            let h = b.half_extents_m;
            out.push(Obstacle {
                name: format!("container box {i}"),
                pose: b.pose,
                shape: SharedShape::cuboid(h[0] as f32, h[1] as f32, h[2] as f32),
            });
        }
        if let Some(t) = &self.table {
            let rot =
                UnitQuaternion::rotation_between(&Vector3::z(), &t.up_cam).unwrap_or_else(|| {
                    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
                });
            let centre = t.point_cam - t.up_cam.into_inner() * TABLE_HALF_THICKNESS_M;
            out.push(Obstacle {
                name: "table".into(),
                pose: Isometry3::from_parts(centre.coords.into(), rot),
                shape: SharedShape::cuboid(1.0, 1.0, TABLE_HALF_THICKNESS_M as f32),
            });
        }
        for (i, m) in self.surface.iter().enumerate() {
            out.push(Obstacle {
                name: format!("depth surface {i}"),
                pose: Isometry3::identity(),
                shape: SharedShape::new(m.clone()),
            });
        }
        out
    }
}

/// Half the table slab's thickness, metres.
const TABLE_HALF_THICKNESS_M: f64 = 0.05;
