//! Scenes shared by the collision tests.

use image::GrayImage;

use crate::camera::Camera;
use crate::collide::{CollideOptions, Scene, SceneOptions};
use crate::container::ContainerBox;
use crate::gripper::Gripper;
use crate::io::DepthMap;
use crate::measure::{Profile, SkeletonMode};

/// The collision scene of `depth` for `hand` about a point at 0.65 m (the blocks' mid-height),
/// with no container and the default collision options.
pub(crate) fn depth_scene(
    depth: &DepthMap,
    cam: &Camera,
    hand: &Gripper,
    mask: Option<&GrayImage>,
    opts: &SceneOptions,
) -> Scene {
    Scene::from_depth(
        depth,
        cam,
        &empty_profile(0.65),
        hand,
        mask,
        &[],
        opts,
        &CollideOptions::default(),
    )
    .unwrap()
}

/// The collision scene of `depth` for `hand` about a point at `z` m, with `walls` as the
/// container's boxes and the default scene and collision options.
pub(crate) fn walled_scene(
    depth: &DepthMap,
    cam: &Camera,
    hand: &Gripper,
    z: f64,
    walls: &[ContainerBox],
) -> Scene {
    Scene::from_depth(
        depth,
        cam,
        &empty_profile(z),
        hand,
        None,
        walls,
        &SceneOptions::default(),
        &CollideOptions::default(),
    )
    .unwrap()
}

/// A table at 0.7 m under the whole image and the camera over it.
pub(crate) fn table() -> (Camera, DepthMap) {
    let cam = Camera::pinhole(900.0, 900.0, 639.5, 359.5).unwrap();
    (cam, DepthMap::from_metres(1280, 720, vec![0.7; 1280 * 720]))
}

pub(crate) fn empty_profile(z: f64) -> Profile {
    Profile {
        mode: SkeletonMode::Rod,
        segments: vec![],
        diameters_m: vec![],
        length_m: 0.0,
        volume_m3: 0.0,
        centroid_m: [0.0, 0.0, z],
        skeleton_px: vec![],
        outline_px: vec![],
        ends: Vec::new(),
        cuboid: None,
        shape: Default::default(),
    }
}

/// A table at 0.7 m with a 0.1 m tall block: pixels `x ∈ [600, 700)`, `y ∈ [300, 420)`.
pub(crate) fn block_scene() -> (Camera, DepthMap) {
    let cam = Camera::pinhole(900.0, 900.0, 639.5, 359.5).unwrap();
    (cam, block_depth())
}

/// The table with a 0.1 m block in the middle and one near the top-left corner.
pub(crate) fn block_depth() -> DepthMap {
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

/// A strongly distorting lens (barrel, with tangential terms), for tests that check a
/// back-projection bit for bit.
pub(crate) fn strong_lens() -> crate::camera::Distortion {
    crate::camera::Distortion {
        k1: -0.28,
        k2: 0.09,
        p1: 0.0012,
        p2: -0.0008,
        k3: -0.012,
    }
}
