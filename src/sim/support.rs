//! Which way is down in a real frame: the support plane (bin floor or table) of the depth map.
//!
//! The depth map is back-projected on a grid of [`SupportOptions::stride_px`] pixels and the
//! dominant plane found by [`crate::plane::ransac`]; its normal turned towards the camera is
//! "up", and gravity points the other way. In a bin the floor (or the table around it) holds the
//! most points; walls are seen edge-on and hold few.

use nalgebra::{Point2, Point3, Unit, Vector3};

use super::SimError;
use crate::camera::Camera;
use crate::io::DepthMap;
use crate::plane::{Plane, RansacOptions, SupportMiss, support};

/// Options of [`gravity_from_depth`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupportOptions {
    /// Grid step over the image, px (default 8).
    pub stride_px: u32,
    /// The plane search.
    pub ransac: RansacOptions,
    /// Least fraction of the sampled points on the plane for it to count as the support
    /// (default 0.2).
    pub min_inlier_fraction: f64,
}

impl Default for SupportOptions {
    fn default() -> Self {
        Self {
            stride_px: 8,
            ransac: RansacOptions::default(),
            min_inlier_fraction: 0.2,
        }
    }
}

/// The support plane of a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Support {
    /// Unit gravity direction in the camera frame (down: away from the camera, into the plane).
    pub gravity_cam: Unit<Vector3<f64>>,
    /// The plane, its normal pointing up (towards the camera).
    pub plane: Plane,
    /// Fraction of the sampled points on it.
    pub inlier_fraction: f64,
    /// RMS distance of those points from it, metres.
    pub rms_m: f64,
}

/// The support plane and gravity of a depth map (see the module docs).
pub fn gravity_from_depth(
    depth: &DepthMap,
    camera: &Camera,
    opts: &SupportOptions,
) -> Result<Support, SimError> {
    let stride = opts.stride_px.max(1);
    let (w, h) = depth.dimensions();
    let mut pts = Vec::new();
    for y in (0..h).step_by(stride as usize) {
        for x in (0..w).step_by(stride as usize) {
            if let Some(z) = depth.get(i64::from(x), i64::from(y))
                && let Some(p) =
                    camera.back_project(Point2::new(f64::from(x), f64::from(y)), f64::from(z))
            {
                pts.push(p);
            }
        }
    }
    let none = |why: String| SimError::BadEnvironment { why };
    let fit = support(&pts, &opts.ransac, opts.min_inlier_fraction, &Point3::origin()).map_err(
        |miss| match miss {
            SupportMiss::NoPlane => none(format!(
                "no support plane: {} depth samples on a {stride} px grid span no plane",
                pts.len()
            )),
            SupportMiss::TooFew { fraction } => none(format!(
                "no support plane: the largest plane holds {:.0} % of the depth samples (at least {:.0} % needed)",
                fraction * 100.0,
                opts.min_inlier_fraction * 100.0
            )),
        },
    )?;
    let frac = fit.inliers.len() as f64 / pts.len() as f64;
    let plane = fit.plane;
    Ok(Support {
        gravity_cam: -plane.normal,
        plane,
        inlier_fraction: frac,
        rms_m: fit.rms_m,
    })
}
