//! The renderer against closed-form geometry: a can lying on the table under a D415 (with its
//! real lens distortion), seen from straight above.

use girth::io::clubs::ClubsSensor;
use girth::mesh::TriangleMesh;
use girth::scene::generate::registered_camera;
use girth::scene::objects::{ObjectKind, Texture};
use girth::scene::render::{RayGrid, SceneGeometry, Surface, render};
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;

#[test]
fn can_silhouette_width_is_its_projected_diameter() {
    let cam = registered_camera(ClubsSensor::RealsenseD415).unwrap();
    let rays = RayGrid::new(&cam).unwrap();
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(3);
    let can = ObjectKind::Can.sample(&mut rng);
    let (d, len) = (can.params["diameter_m"], can.length_m.unwrap());
    let r = d / 2.0;
    // Axis (local z) along world x, lying on the table, centred under the camera.
    let rot = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2);
    let pose = Isometry3::from_parts(Translation3::new(-len / 2.0, 0.0, r), rot);
    let table = TriangleMesh::cuboid(Vector3::new(1.0, 1.0, 0.01))
        .transformed(&Isometry3::translation(0.0, 0.0, -0.01));
    let s = |id| Surface {
        instance_id: id,
        colour: [0.5; 3],
        texture: Texture::Plain,
        local_from_world: Isometry3::identity(),
    };
    let geom =
        SceneGeometry::new(vec![(table, s(0)), (can.mesh.transformed(&pose), s(1))]).unwrap();
    // Camera 0.6 m above the table looking down: x_cam = x_w, y_cam = −y_w, z_cam = −z_w.
    let h = 0.6;
    let m = Matrix3::from_columns(&[Vector3::x(), -Vector3::y(), -Vector3::z()]);
    let wfc = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, h),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m)),
    );
    let out = render(&geom, &rays, &wfc);

    // In the camera frame the axis runs along x at depth zc = h − r; the rays grazing the can
    // touch it at y = ±r √(zc² − r²) / zc, z = zc − r² / zc.
    let zc = h - r;
    let (yt, zt) = (r * (zc * zc - r * r).sqrt() / zc, zc - r * r / zc);
    let top = cam.project(&Point3::new(0.0, -yt, zt)).unwrap();
    let bottom = cam.project(&Point3::new(0.0, yt, zt)).unwrap();
    let centre = cam.project(&Point3::new(0.0, 0.0, zc - r)).unwrap();
    let col = centre.x.round() as u32;
    let want = bottom.y - top.y;
    let n_inst = (0..720)
        .filter(|&y| out.instances[(y * 1280 + col) as usize] == 1)
        .count() as f64;
    let n_depth = (0..720)
        .filter(|&y| {
            out.depth_exact
                .get(i64::from(col), y)
                .is_some_and(|z| f64::from(z) < h - 0.001)
        })
        .count() as f64;
    // Pixel centres inside a span of `want` px: want ± 1; the 72-gon's flats are within 0.1 %.
    assert!(
        (n_inst - want).abs() <= 1.0,
        "instance width {n_inst} px vs projected diameter {want:.2} px"
    );
    assert!(
        (n_depth - want).abs() <= 1.0,
        "depth width {n_depth} px vs {want:.2} px"
    );
    // Exact depth at the axis: the can's top at zc − r (facet sag r (1 − cos(π/72)) < 0.04 mm).
    let z = out.depth_exact.get_nearest(centre.x, centre.y).unwrap();
    assert!(
        (f64::from(z) - (zc - r)).abs() < 1e-4,
        "depth {z} vs {}",
        zc - r
    );
    // Depth is z, not range: the table is at h even in the distorted corner.
    assert!((f64::from(out.depth_exact.get(5, 5).unwrap()) - h).abs() < 1e-4);
}
