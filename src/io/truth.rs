//! The ground truth written beside every generated frame, `<sensor>/truth/<ts>_truth.json`.
//!
//! Keys (a public interface):
//!
//! ```text
//! {"camera": {"fx", "fy", "cx", "cy", "width", "height", "dist": [k1, k2, p1, p2, k3]},
//!  "depth_scale_m",                       metres per unit of every depth PNG of the frame
//!  "world_from_camera": {"t_m": [x, y, z], "quat_xyzw": [x, y, z, w]},
//!  "box": {"inner_size_m": [x, y, z], "wall_m", "floor_m",
//!          "pose_world": {..}},                 pose of the inner floor's centre
//!  "objects": [{"id", "kind", "label", "params": {..}, "mass_kg", "com_world_m",
//!               "pose_world", "pose_cam", "mesh", "collision_parts", "visible_fraction",
//!               "length_m" | null, "diameter_profile": {"s_m", "diameter_m"} | null,
//!               "axis_cam" | null}]}
//! ```
//!
//! `pose_world` / `pose_cam` place the object's local frame (the frame of its mesh file and of
//! its collision parts); for a solid of revolution that frame's origin is the axis end where
//! `s = 0` and `axis_cam` is its local `+z` in the camera frame, so the axis runs from
//! `pose_cam.t_m` to `pose_cam.t_m + length_m · axis_cam`.
//!
//! `box.wall_m` and `box.floor_m` are the thickness of the walls and of the floor: the box's outer
//! size is `inner_size_m + [2 wall_m, 2 wall_m, floor_m]`, its floor slab spans
//! `z ∈ [−floor_m, 0]` below `pose_world` and the walls rise `inner_size_m[2]` above it.
//!
//! `mesh` and `collision_parts` are paths relative to the sensor folder. `mesh` is the closed
//! render mesh; `collision_parts` (`truth/meshes/<label>_parts.obj`) holds the convex physics
//! parts the generator settled the object with (see `scene::parts`): one `o part_<k>` group
//! per part, each a closed convex triangle mesh, vertices in the object's local frame in metres
//! (the shortest decimals that read back as the simulator's `f32`), 1-based face indices global
//! over the file. The object's physics shape is the union of the parts' convex hulls, with mass
//! `mass_kg`.

use std::collections::BTreeMap;

use nalgebra::{Isometry3, Translation3};
use serde::{Deserialize, Serialize};

use crate::camera::{Camera, Distortion};
use crate::math::{quat_from_xyzw, quat_xyzw};

/// A pose as JSON: translation in metres and a unit quaternion `[x, y, z, w]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseJson {
    /// Translation, m.
    pub t_m: [f64; 3],
    /// Rotation `[x, y, z, w]`.
    pub quat_xyzw: [f64; 4],
}

impl PoseJson {
    /// From an isometry.
    pub fn from_iso(iso: &Isometry3<f64>) -> Self {
        let t = iso.translation.vector;
        Self {
            t_m: [t.x, t.y, t.z],
            quat_xyzw: quat_xyzw(&iso.rotation),
        }
    }

    /// As an isometry.
    pub fn to_iso(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(self.t_m[0], self.t_m[1], self.t_m[2]),
            quat_from_xyzw(self.quat_xyzw),
        )
    }
}

/// The camera of the registered depth and RGB images.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TruthCamera {
    /// Focal length x, px.
    pub fx: f64,
    /// Focal length y, px.
    pub fy: f64,
    /// Principal point x, px.
    pub cx: f64,
    /// Principal point y, px.
    pub cy: f64,
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// `[k1, k2, p1, p2, k3]`.
    pub dist: [f64; 5],
}

impl TruthCamera {
    /// From a camera with a known size.
    pub fn from_camera(c: &Camera) -> Self {
        Self {
            fx: c.fx,
            fy: c.fy,
            cx: c.cx,
            cy: c.cy,
            width: c.width.unwrap_or(0),
            height: c.height.unwrap_or(0),
            dist: c.dist.to_array(),
        }
    }

    /// As a [`Camera`] (validated).
    pub fn to_camera(&self) -> Result<Camera, crate::camera::CameraError> {
        Camera {
            fx: self.fx,
            fy: self.fy,
            cx: self.cx,
            cy: self.cy,
            width: Some(self.width),
            height: Some(self.height),
            dist: Distortion::from_array(self.dist),
        }
        .validated(None)
    }
}

/// The box.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BoxTruth {
    /// Inner size `[x, y, z]`, m.
    pub inner_size_m: [f64; 3],
    /// Wall thickness, m.
    pub wall_m: f64,
    /// Floor thickness, m.
    pub floor_m: f64,
    /// World pose of the inner floor's centre.
    pub pose_world: PoseJson,
}

/// One object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectTruth {
    /// Value in the instance image (1, 2, ...).
    pub id: u16,
    /// Kind name (`can`, `wine_bottle`, ...).
    pub kind: String,
    /// Name in the label JSON (`<kind>_<id>`).
    pub label: String,
    /// The drawn dimensions, m.
    pub params: BTreeMap<String, f64>,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Centre of mass in the world, m.
    pub com_world_m: [f64; 3],
    /// World pose of the object's local frame.
    pub pose_world: PoseJson,
    /// Camera pose of the object's local frame.
    pub pose_cam: PoseJson,
    /// Mesh file (local frame, metres), relative to the sensor folder.
    pub mesh: String,
    /// The object's convex physics parts, the shapes the generator settled: an OBJ file (local
    /// frame, metres) with one `o part_<k>` group per convex part, relative to the sensor folder.
    /// The generator always writes it; it is optional only so that sets generated before it
    /// existed still load (a consumer then falls back to the mesh).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub collision_parts: Option<String>,
    /// Visible pixels over the pixels it covers when rendered alone (0 when off screen).
    pub visible_fraction: f64,
    /// Length along the axis, m (solids of revolution), else null.
    pub length_m: Option<f64>,
    /// Diameter along the axis from the `s = 0` end (solids of revolution), else null.
    pub diameter_profile: Option<DiameterProfile>,
    /// Unit axis direction in the camera frame (solids of revolution), else null.
    pub axis_cam: Option<[f64; 3]>,
}

/// A frame's ground truth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Truth {
    /// The camera of the RGB and registered depth images.
    pub camera: TruthCamera,
    /// Metres per depth PNG unit.
    pub depth_scale_m: f64,
    /// Camera pose in the world.
    pub world_from_camera: PoseJson,
    /// The box.
    #[serde(rename = "box")]
    pub box_: BoxTruth,
    /// The objects, by id.
    pub objects: Vec<ObjectTruth>,
}

/// A diameter profile along a solid of revolution's axis, from one end (`s = 0`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DiameterProfile {
    /// Arc length along the axis, m, increasing.
    pub s_m: Vec<f64>,
    /// Diameter at each `s`, m (linear in between).
    pub diameter_m: Vec<f64>,
}

impl DiameterProfile {
    /// The diameter at `s` (linear interpolation; 0 outside `[0, length]`).
    pub fn at(&self, s: f64) -> f64 {
        let (ss, dd) = (&self.s_m, &self.diameter_m);
        if ss.is_empty() || s < ss[0] || s > ss[ss.len() - 1] {
            return 0.0;
        }
        for i in 1..ss.len() {
            if s <= ss[i] {
                let w = ss[i] - ss[i - 1];
                let t = if w > 0.0 { (s - ss[i - 1]) / w } else { 1.0 };
                return dd[i - 1] + t * (dd[i] - dd[i - 1]);
            }
        }
        dd[dd.len() - 1]
    }

    /// The largest diameter, m.
    pub fn max_diameter_m(&self) -> f64 {
        self.diameter_m.iter().copied().fold(0.0, f64::max)
    }
}
