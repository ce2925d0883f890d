//! Which way is down in a real frame: the support plane (bin floor or table) of the depth map,
//! [`crate::plane::frame_support`] (the measuring core and the collision scene take the same
//! frame gravity from the pipeline).

use super::SimError;
use crate::camera::Camera;
use crate::io::DepthMap;
use crate::plane::{SupportMiss, frame_support};

/// Options of [`gravity_from_depth`] ([`crate::plane::FrameSupportOptions`]).
pub type SupportOptions = crate::plane::FrameSupportOptions;

/// The support plane of a frame ([`crate::plane::FrameSupport`]).
pub type Support = crate::plane::FrameSupport;

/// The support plane and gravity of a depth map ([`crate::plane::frame_support`]), its misses
/// as [`SimError::BadEnvironment`].
pub fn gravity_from_depth(
    depth: &DepthMap,
    camera: &Camera,
    opts: &SupportOptions,
) -> Result<Support, SimError> {
    let stride = opts.stride_px.max(1);
    frame_support(depth, camera, opts).map_err(|miss| {
        let why = match miss {
            SupportMiss::NoPlane => format!(
                "no support plane: the depth samples on a {stride} px grid span no plane"
            ),
            SupportMiss::TooFew { fraction } => format!(
                "no support plane: the largest plane holds {:.0} % of the depth samples (at least {:.0} % needed)",
                fraction * 100.0,
                opts.min_inlier_fraction * 100.0
            ),
        };
        SimError::BadEnvironment { why }
    })
}
