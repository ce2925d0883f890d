//! A solid the image border cuts off along its side: the cross-sections that end on the image
//! edge do not see the object's width and take no part in the profile.

use girth::measure::{MeasureError, MeasureOptions, measure};
use girth::testing::analytic::{BACKGROUND_M, Cylinder, in_image_axis, render, standard_camera};
use nalgebra::Point3;

/// A Ø30 × 200 mm cylinder at 0.6 m whose axis crosses the image's top edge at 10°: its left
/// part runs out of the image lengthwise (the edge cuts the silhouette along its side), its
/// right part lies wholly inside.
#[test]
fn measure_border_sections_cut_along_the_side_are_left_out() {
    let camera = standard_camera();
    let (w, h) = (1280, 720);
    // The axis at pixel row 14.5 in the middle: 23 px radius, so the top silhouette is off the
    // image there and the axis itself leaves the image 8 cm left of the centre.
    let centre = Point3::new(0.0, -0.225, 0.6);
    let cyl = Cylinder {
        centre,
        axis: in_image_axis(-10.0),
        radius_m: 0.015,
        length_m: 0.2,
    };
    let r = render(&cyl, &camera, w, h, Some(BACKGROUND_M));
    let opts = MeasureOptions::default();
    let p = measure(&r.mask, &r.depth, &camera, &opts).unwrap();
    let valid: Vec<_> = p.segments.iter().filter(|s| s.valid).collect();
    let cut = p.segments.iter().filter(|s| !s.valid).count();
    assert!(valid.len() >= 5, "{} valid segments", valid.len());
    // Every valid section sees the whole width: within 1 % of 30 mm (the exact-depth cylinder
    // measures within 0.2 %, README "Accuracy"; 1 % for the sections nearest the edge, whose
    // depth neighbourhood is clipped by it). Cut off at the edge, the nearest would read as little as
    // half.
    for s in &valid {
        let d = s.diameter_m.unwrap();
        assert!(
            (d / 0.03 - 1.0).abs() < 0.01,
            "segment {} at px {:?}..{:?}: {:.2} mm",
            s.index,
            s.p1,
            s.p2,
            d * 1e3
        );
    }
    assert!(cut >= 3, "only {cut} segments left out");
    // The end the edge cuts off is said to be cut by the border.
    assert!(
        p.ends
            .iter()
            .any(|e| e.state == girth::measure::EndState::Border),
        "{:?}",
        p.ends
    );
}

/// The same cylinder wholly along the top edge, every section ending on it: a clear error that
/// says so, not "depth is missing".
#[test]
fn measure_border_an_object_only_seen_as_a_sliver_along_the_edge_is_an_error() {
    let camera = standard_camera();
    let cyl = Cylinder {
        centre: Point3::new(0.0, -0.238, 0.6),
        axis: in_image_axis(0.0),
        radius_m: 0.015,
        length_m: 0.2,
    };
    let r = render(&cyl, &camera, 1280, 720, Some(BACKGROUND_M));
    let e = measure(&r.mask, &r.depth, &camera, &MeasureOptions::default()).unwrap_err();
    assert!(
        matches!(e, MeasureError::OffImage { at_edge, segments } if at_edge == segments && at_edge > 0),
        "{e}"
    );
    assert!(e.to_string().contains("image edge"), "{e}");
}

/// A tea box (140 × 75 × 65 mm) lying along the top edge, every cross-section ending on it: a
/// box is measured by its faces (the cuboid fit reads the depth, not the sections), so it is
/// still a box, not an error (held-out 8001's tea box along the edge held its grasp).
#[test]
fn measure_border_a_box_along_the_edge_is_still_a_box() {
    use crate::measure_ends::Cuboid;
    use girth::measure::ShapeModel;
    use nalgebra::{Isometry3, UnitQuaternion, Vector3};
    let camera = standard_camera();
    let z = 0.65;
    let y_edge = (-0.5 - camera.cy) / camera.fy * z;
    let b = Cuboid {
        pose: Isometry3::from_parts(
            Vector3::new(0.0, y_edge + 0.012, z).into(),
            UnitQuaternion::from_euler_angles(0.35, 0.25, 0.0),
        ),
        half: Vector3::new(0.070, 0.0375, 0.0325),
    };
    let r = render(&b, &camera, 1280, 720, Some(BACKGROUND_M));
    let p = measure(&r.mask, &r.depth, &camera, &MeasureOptions::default()).unwrap();
    assert_eq!(p.shape, ShapeModel::Box);
    let on_edge = |q: [f64; 2]| q[1] < 1.5;
    assert!(
        p.segments.iter().all(|s| on_edge(s.p1) || on_edge(s.p2)),
        "a section off the edge: {:?}",
        p.segments.iter().map(|s| (s.p1, s.p2)).collect::<Vec<_>>()
    );
}
