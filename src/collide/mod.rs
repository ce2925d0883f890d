//! The gripper against the scene, with parry3d.
//!
//! - [`scene`] — [`Scene`]: the depth map of one frame as a tiled triangle mesh (the target's
//!   pixels cut out, occlusion shadows closed), plus the container's boxes.
//! - [`hidden`] — the target's hidden side: the measured solid, and what it may cover below it.
//! - [`field`] — the cheapest test, the open hand's points against the depth grid as a height
//!   field: a pose it rejects needs no sweep.
//! - [`sweep`] — the gripper opened to a width and swept along a straight approach to a hand
//!   pose: does it touch the scene ([`Scene::gripper_collides`]), where first
//!   ([`Scene::first_impact`]), and what ([`Scene::explain`]).
//!
//! `collide` knows the hand, the scene and sweeps, never grasps: the search over approaches for a
//! grasp candidate is [`crate::grasp::approach`].

pub mod exact;
pub mod field;
pub mod hidden;
pub mod rays;
pub mod scene;
pub mod sweep;

use serde::Serialize;

pub use scene::{
    MeshSquare, PARALLEL_GRID_NODES, Scene, SceneOptions, TILE_CELLS, gripper_radius_m,
    reach_region, second_core,
};
pub use sweep::{Contact, Hit, Obstacle};

/// Errors building the collision scene or checking grasps against it.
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

/// How grasps are checked.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
#[serde(default)]
pub struct CollideOptions {
    /// Opening beyond the grasp width, metres (default 0.01: 5 mm per side, above a D415's
    /// ~2 mm edge error at 0.7 m plus the fit's 0.7 %, so the open fingers clear the object).
    pub clearance_m: f64,
    /// Straight approach distance checked before the grasp pose, metres (default 0.05: the
    /// pre-grasp of the hold protocol, `sim::HoldParams::pregrasp_m`, and of VGN's benchmark).
    pub approach_m: f64,
    /// Largest angle between a tried approach and the viewing direction, degrees (default 60).
    pub max_tilt_deg: f64,
    /// Step between tried approaches, about the closing axis and (rolls) about the object's
    /// axis, degrees (default 10).
    pub step_deg: f64,
    /// Also roll the whole grasp about the object's axis (round sections only; default true).
    pub roll: bool,
    /// Stop short of a late contact by raising the TCP, while the contact patch stays inside
    /// the pads by [`CollideOptions::pad_margin`] (default true; see
    /// the approach check (`grasp::approach::check`)).
    pub raise: bool,
    /// How far inside the pad the contact line must stay, as a fraction of the pad height
    /// (default 0.25: the contact in the pad's middle half; for the Franka's 17.5 mm pad a raise
    /// of at most 4.4 mm). Grasps whose contact sat at the pad's edge (raised by half the pad)
    /// held 36 % against 88 % at its centre: the pad rolls off a curved surface under the lift.
    pub pad_margin: f64,
}

impl Default for CollideOptions {
    fn default() -> Self {
        Self {
            clearance_m: 0.01,
            approach_m: 0.05,
            max_tilt_deg: 60.0,
            step_deg: 10.0,
            roll: true,
            raise: true,
            pad_margin: 0.25,
        }
    }
}

#[cfg(test)]
mod fixtures;
