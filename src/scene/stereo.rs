//! Stereo shadows: an active-stereo sensor measures a point only when both of its imagers see
//! it. The depth image belongs to one imager; the other (the stereo partner) sits `baseline_m` to
//! the side along the camera's `+x`. A surface point is missing when the straight segment from it
//! to the partner's optical centre is blocked, which leaves the familiar band of missing depth
//! beside every object on the side away from the partner (for a partner at `+x`, on the objects'
//! left in the image, as on a RealSense).

use nalgebra::{Isometry3, Point3, Vector3};
use rayon::prelude::*;

use super::noise::DepthNoise;
use super::render::{Rendered, SceneGeometry};
use crate::io::DepthMap;

/// A sensor's stereo geometry and noise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StereoModel {
    /// Distance from the depth imager to its partner along camera `+x`, m (D415: 55 mm).
    pub baseline_m: f64,
    /// Axial noise and discontinuity dropouts.
    pub noise: DepthNoise,
}

/// Ignored length at each end of a shadow segment, m: keeps a point from shadowing itself through
/// float rounding (0.2 mm, a tenth of the noise at 0.5 m).
const SKIP_M: f64 = 2e-4;

/// Per pixel: true when the hit is hidden from the partner at `world_from_camera · (b, 0, 0)`.
pub fn stereo_shadow(
    geom: &SceneGeometry,
    rendered: &Rendered,
    world_from_camera: &Isometry3<f64>,
    baseline_m: f64,
) -> Vec<bool> {
    let partner = world_from_camera * Point3::from(Vector3::new(baseline_m, 0.0, 0.0));
    rendered
        .hits
        .par_iter()
        .map(|h| {
            h.as_ref()
                .is_some_and(|p| geom.blocked(p, &partner, SKIP_M))
        })
        .collect()
}

/// The depth the sensor reports: exact depth with the stereo shadows removed, then the noise
/// model's discontinuity dropouts and `σ = c z²` noise (deterministic for `seed`).
pub fn sensor_depth(exact: &DepthMap, shadow: &[bool], noise: &DepthNoise, seed: u64) -> DepthMap {
    let mut d = exact.clone();
    for (v, &s) in d.as_mut_slice().iter_mut().zip(shadow) {
        if s {
            *v = 0.0;
        }
    }
    noise.apply(&d, seed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Camera;
    use crate::mesh::TriangleMesh;
    use crate::scene::objects::Texture;
    use crate::scene::render::{RayGrid, Surface, render};

    fn surface(id: u16) -> Surface {
        Surface {
            instance_id: id,
            colour: [0.5; 3],
            texture: Texture::Plain,
            local_from_world: Isometry3::identity(),
        }
    }

    /// A 10 cm square plate 0.59–0.61 m in front of a wall at 1 m, partner 55 mm to the right:
    /// the wall is hidden from the partner over the disparity difference of the plate's front
    /// edge and the wall, `f · b · (1/0.59 − 1/1)` = 34.4 px at f = 900 px, left of the plate
    /// only.
    #[test]
    fn shadow_band_has_the_width_geometry_gives() {
        let cam = Camera::pinhole(900.0, 900.0, 199.5, 99.5)
            .unwrap()
            .with_size(400, 200);
        let rays = RayGrid::new(&cam).unwrap();
        let wall = TriangleMesh::cuboid(Vector3::new(2.0, 2.0, 0.01))
            .transformed(&Isometry3::translation(0.0, 0.0, 1.01));
        let plate = TriangleMesh::cuboid(Vector3::new(0.05, 0.05, 0.01))
            .transformed(&Isometry3::translation(0.0, 0.0, 0.6));
        let geom = SceneGeometry::new(vec![(wall, surface(0)), (plate, surface(1))]).unwrap();
        let pose = Isometry3::identity();
        let r = render(&geom, &rays, &pose);
        let shadow = stereo_shadow(&geom, &r, &pose, 0.055);
        let row = 100usize;
        let line: Vec<(bool, u16)> = (0..400)
            .map(|x| (shadow[row * 400 + x], r.instances[row * 400 + x]))
            .collect();
        let first_plate = line.iter().position(|p| p.1 == 1).unwrap();
        let left = line[..first_plate].iter().filter(|p| p.0).count() as f64;
        let right = line[first_plate..]
            .iter()
            .filter(|p| p.0 && p.1 == 0)
            .count();
        let want = 900.0 * 0.055 * (1.0 / 0.59 - 1.0);
        assert!(
            (left - want).abs() <= 1.5,
            "shadow {left} px, geometry says {want:.1}"
        );
        assert_eq!(
            right, 0,
            "nothing is hidden from a partner on the right, right of the plate"
        );
        // The plate's own front face is seen by both.
        assert!(line.iter().filter(|p| p.1 == 1).all(|p| !p.0));
    }
}
