//! Ends (issue 16): whether each end of a measured object is seen, occluded or cut off by the
//! image border, on analytic shapes with exact and D415-noisy depth.
//!
//! The 30 mm × 200 mm cylinder lies across the view at 0.6 m (its front 0.585 m from the camera,
//! a background plane at 1 m). An occluder is a bar across the image, in front of the cylinder
//! (it replaces the cylinder's depth and mask where it covers it), at a stated height above the
//! cylinder's front.

use girth::DepthMap;
use girth::io::Mask;
use girth::measure::{EndState, MeasureOptions, Profile, Side, measure};
use girth::scene::noise::DepthNoise;
use girth::testing::analytic::{
    BACKGROUND_M, Case, Cylinder, cylinder_case, render, standard_camera,
};
use image::Luma;
use nalgebra::{Point3, Vector3};

fn measured(mask: &Mask, depth: &DepthMap, noise: Option<u64>) -> Profile {
    let depth = match noise {
        Some(seed) => DepthNoise::d415().apply(depth, seed),
        None => depth.clone(),
    };
    measure(mask, &depth, &standard_camera(), &MeasureOptions::default()).unwrap()
}

/// The state of the end whose tip is farther right in the image (`right`) or farther left.
fn state(p: &Profile, right: bool) -> EndState {
    assert_eq!(p.ends.len(), 2, "two ends: {:?}", p.ends);
    let (a, b) = (&p.ends[0], &p.ends[1]);
    assert_eq!((a.side, b.side), (Side::Start, Side::End));
    let r = if a.tip_px[0] > b.tip_px[0] { a } else { b };
    let l = if a.tip_px[0] > b.tip_px[0] { b } else { a };
    if right { r.state } else { l.state }
}

/// Covers columns `x0..x1` of the frame with an occluder at depth `z_m`.
fn occlude(mask: &mut Mask, depth: &mut DepthMap, x0: u32, x1: u32, z_m: f32) {
    for y in 0..mask.height() {
        for x in x0..x1 {
            mask.put_pixel(x, y, Luma([0]));
            depth.set(x, y, z_m);
        }
    }
}

/// The stereo shadow an occluder at `z_occ` whose left edge is column `edge` casts on the
/// object's pixels left of it (columns `from..edge`), for a partner imager `b` metres to the
/// right at focal length `f` px: a pixel at depth `z` is hidden from the partner when
/// `edge − x < f b (1/z_occ − 1/z)`, and loses its depth. Returns the widest band, px.
fn stereo_shadow(
    mask: &Mask,
    depth: &mut DepthMap,
    from: u32,
    edge: u32,
    z_occ: f32,
    f: f64,
    b: f64,
) -> f64 {
    let mut widest = 0.0_f64;
    for y in 0..mask.height() {
        for x in from..edge {
            let Some(z) = depth
                .get(i64::from(x), i64::from(y))
                .filter(|_| mask.get_pixel(x, y).0[0] != 0)
            else {
                continue;
            };
            let band = f * b * (1.0 / f64::from(z_occ) - 1.0 / f64::from(z));
            if f64::from(edge - x) < band {
                depth.set(x, y, 0.0);
                widest = widest.max(band);
            }
        }
    }
    widest
}

#[test]
fn a_whole_cylinder_has_two_visible_ends() {
    for deg in [0.0, 30.0, 75.0] {
        let r = cylinder_case(deg).render();
        for noise in [None, Some(31), Some(32)] {
            let p = measured(&r.mask, &r.depth, noise);
            assert!(
                p.ends.iter().all(|e| e.state == EndState::Visible),
                "{deg}° {noise:?}: {:?}",
                p.ends
            );
            assert!(!p.length_is_lower_bound());
            // The ends' points are the ends of the length: 200 mm apart within the length's
            // accuracy (README: under 0.2 % with noise).
            let (a, b) = (p.ends[0].point_m, p.ends[1].point_m);
            let span = Vector3::from(a) - Vector3::from(b);
            assert!(
                (span.norm() - 0.2).abs() < 0.2 * 0.004,
                "{deg}°: ends {:.4} m apart",
                span.norm()
            );
        }
    }
}

#[test]
fn a_cylinder_cut_by_a_bar_in_front_has_an_occluded_end() {
    // The cylinder spans x 486..793 px; a bar covers x 700..760 (the right 30 mm of it and a
    // little beyond), 15 mm and 100 mm in front of its front surface.
    let r = cylinder_case(0.0).render();
    for bar_z in [0.57_f32, 0.485] {
        let (mut mask, mut depth) = (r.mask.clone(), r.depth.clone());
        occlude(&mut mask, &mut depth, 700, 760, bar_z);
        for noise in [None, Some(33), Some(34)] {
            let p = measured(&mask, &depth, noise);
            assert_eq!(
                state(&p, true),
                EndState::Occluded,
                "bar at {bar_z} m {noise:?}: {:?}",
                p.ends
            );
            assert_eq!(
                state(&p, false),
                EndState::Visible,
                "bar at {bar_z} m {noise:?}: {:?}",
                p.ends
            );
            assert!(p.length_is_lower_bound());
            assert!(
                p.length_m < 0.2 * 0.9,
                "the visible part is shorter: {}",
                p.length_m
            );
        }
    }
}

#[test]
fn an_occluders_stereo_shadow_on_the_cut_end_leaves_it_occluded() {
    // An active-stereo sensor (partner imager `B` = 55 mm to the right, f = 920 px) loses the
    // cylinder's pixels left of the bar that the partner cannot see past the bar's left edge: at
    // column x the ray to the partner clears the edge only when 700 − x ≥ f B (1/z_bar − 1/z)
    // px, 2 px for the bar 15 mm in front, 18 px 100 mm in front, 26 px 135 mm in front. So
    // the cylinder's own depth next to the cut is missing over that band, as on generated bins.
    let r = cylinder_case(0.0).render();
    let (f, b) = (920.0_f64, 0.055_f64);
    for bar_z in [0.57_f32, 0.485, 0.45] {
        let (mut mask, mut depth) = (r.mask.clone(), r.depth.clone());
        occlude(&mut mask, &mut depth, 700, 760, bar_z);
        let widest = stereo_shadow(&mask, &mut depth, 600, 700, bar_z, f, b);
        assert!(widest > 1.5, "bar at {bar_z} m: a shadow of {widest:.1} px");
        for noise in [None, Some(36), Some(37)] {
            let p = measured(&mask, &depth, noise);
            assert_eq!(
                (state(&p, true), state(&p, false)),
                (EndState::Occluded, EndState::Visible),
                "bar at {bar_z} m, shadow {widest:.1} px, {noise:?}: {:?}",
                p.ends
            );
            assert!(p.length_is_lower_bound());
        }
    }
}

#[test]
fn a_farther_object_beyond_the_end_leaves_it_visible() {
    // The same columns filled by something behind the cylinder (a box top 5 cm below its back):
    // the cylinder's end is seen.
    let r = cylinder_case(0.0).render();
    let (mask, mut depth) = (r.mask.clone(), r.depth.clone());
    for y in 0..mask.height() {
        for x in 800..860 {
            if mask.get_pixel(x, y).0[0] == 0 {
                depth.set(x, y, 0.665);
            }
        }
    }
    for noise in [None, Some(35)] {
        let p = measured(&mask, &depth, noise);
        assert!(
            p.ends.iter().all(|e| e.state == EndState::Visible),
            "{:?}",
            p.ends
        );
    }
}

#[test]
fn a_cylinder_leaving_the_image_has_a_border_end() {
    // Centre at x = 0.3 m: the right end (x = 0.4 m, image x 1253 px) is in view, at x = 0.35 m
    // (1329 px) it is not.
    for (cx, right) in [(0.35, EndState::Border), (0.3, EndState::Visible)] {
        let case = Case {
            name: "cylinder_at_border",
            camera: standard_camera(),
            shape: Box::new(Cylinder {
                centre: Point3::new(cx, 0.0, 0.6),
                axis: nalgebra::Unit::new_normalize(Vector3::x()),
                radius_m: 0.015,
                length_m: 0.2,
            }),
        };
        let r = render(
            case.shape.as_ref(),
            &case.camera,
            1280,
            720,
            Some(BACKGROUND_M),
        );
        for noise in [None, Some(36)] {
            let p = measured(&r.mask, &r.depth, noise);
            assert_eq!(
                state(&p, true),
                right,
                "centre {cx} m {noise:?}: {:?}",
                p.ends
            );
            assert_eq!(
                state(&p, false),
                EndState::Visible,
                "centre {cx} m {noise:?}: {:?}",
                p.ends
            );
            assert_eq!(p.length_is_lower_bound(), right == EndState::Border);
        }
    }
}

/// A cylinder lying along the image's bottom edge with its axis 5 mm below the edge's view
/// (so a 15 px sliver of its top shows, the sensor's 2 px silhouette dropouts aside): the
/// outline runs along the edge up to each tip, so the frame cuts it along its whole side. (A
/// can on the fresh scenes of seed 9972 showed only such a sliver, measured 31 % short with both
/// ends called visible; then both ends were called `border`, but its width still read the
/// sliver's.)
#[test]
fn a_cylinder_cut_along_its_side_by_the_image_edge_is_not_measured() {
    let cam = standard_camera();
    let z = 0.6;
    // The bottom edge of the image (row 719.5) at depth z, and the axis 5 mm below it.
    let y_edge = (719.5 - cam.cy) / cam.fy * z;
    let case = Case {
        name: "cylinder_along_the_edge",
        camera: cam,
        shape: Box::new(Cylinder {
            centre: Point3::new(0.0, y_edge + 0.005, z),
            axis: nalgebra::Unit::new_normalize(Vector3::x()),
            radius_m: 0.015,
            length_m: 0.2,
        }),
    };
    let r = render(case.shape.as_ref(), &cam, 1280, 720, Some(BACKGROUND_M));
    for noise in [None, Some(37)] {
        // Every cross-section of the sliver ends on the edge, so none sees the width: a clear
        // error, not a rod of the sliver's width (tests/measure_border.rs). A cylinder the edge
        // cuts along part of its side keeps its other sections and has a `border` end (there).
        let depth = match noise {
            Some(seed) => DepthNoise::d415().apply(&r.depth, seed),
            None => r.depth.clone(),
        };
        let e = measure(&r.mask, &depth, &cam, &MeasureOptions::default()).unwrap_err();
        assert!(
            matches!(e, girth::measure::MeasureError::OffImage { .. }),
            "{noise:?}: {e}"
        );
    }
}

/// A cylinder (Ø30 × 200 mm, 30° in the image) whose depth is missing on all but its first
/// 25 % (a thin object in stereo shadows keeps depth on a few sections only): the valid
/// sections span a quarter of it, and its far end was put no farther out than that span
/// again (the extension's bound was the measured length), so it read about half its length.
/// The bound is now also twice the tip ray's distance from the end's centre: the length is
/// within 2 % (the tilted cylinder's accuracy, README "Tilted axes", with a margin for the
/// axis direction taken from a quarter of the body).
#[test]
fn a_cylinder_with_depth_on_a_quarter_of_it_keeps_its_length() {
    let r = cylinder_case(30.0).render();
    // The image direction of the axis and the pixels past a quarter of the way along it.
    let (mut xs, mut ys, mut n) = (0.0, 0.0, 0.0);
    for (x, y, p) in r.mask.enumerate_pixels() {
        if p.0[0] != 0 {
            xs += f64::from(x);
            ys += f64::from(y);
            n += 1.0;
        }
    }
    let c = [xs / n, ys / n];
    let a = 30f64.to_radians();
    let u = [a.cos(), -a.sin()];
    let along = |x: u32, y: u32| (f64::from(x) - c[0]) * u[0] + (f64::from(y) - c[1]) * u[1];
    let lo = r
        .mask
        .enumerate_pixels()
        .filter(|(_, _, p)| p.0[0] != 0)
        .map(|(x, y, _)| along(x, y))
        .fold(f64::INFINITY, f64::min);
    let hi = r
        .mask
        .enumerate_pixels()
        .filter(|(_, _, p)| p.0[0] != 0)
        .map(|(x, y, _)| along(x, y))
        .fold(f64::NEG_INFINITY, f64::max);
    // Which end of the image axis is the start does not matter: depth is kept on one quarter.
    let cut = lo + 0.25 * (hi - lo);
    let mut depth = r.depth.clone();
    for y in 0..depth.height() {
        for x in 0..depth.width() {
            if r.mask.get_pixel(x, y).0[0] != 0 && along(x, y) > cut {
                depth.set(x, y, 0.0);
            }
        }
    }
    for noise in [None, Some(38)] {
        let p = measured(&r.mask, &depth, noise);
        let e = p.length_m / 0.2 - 1.0;
        assert!(e.abs() < 0.02, "{noise:?}: length {:.4} m", p.length_m);
    }
}

/// A can lying with its flat end towards the camera (axis 55° and 65° from the line of sight,
/// 66 mm × 120 mm at 0.6 m): every segment of the profile reads within 3 % of 66 mm (the issue's
/// bound; measured worst −1.4 %), with exact and noisy depth. (The segments start half the
/// inscribed diameter inside the tips, so on this clean silhouette none reaches the end face;
/// `profile::tests::end_faces_*` checks the rule that removes those that do in clutter.)
#[test]
fn segments_next_to_a_camera_facing_end_read_within_3_percent() {
    for (deg, sign) in [(55.0_f64, 1.0), (55.0, -1.0), (65.0, 1.0)] {
        let (s, c) = deg.to_radians().sin_cos();
        let case = Case {
            name: "can_facing",
            camera: standard_camera(),
            shape: Box::new(Cylinder {
                centre: Point3::new(0.0, 0.0, 0.6),
                axis: nalgebra::Unit::new_normalize(Vector3::new(sign * s, 0.2, c)),
                radius_m: 0.033,
                length_m: 0.12,
            }),
        };
        let r = case.render();
        for noise in [None, Some(37), Some(38)] {
            let p = measured(&r.mask, &r.depth, noise);
            let faces: usize = p.ends.iter().map(|e| e.end_face_segments.len()).sum();
            let worst = p
                .diameters_m
                .iter()
                .map(|d| d / 0.066 - 1.0)
                .fold(0.0_f64, |a, e| if e.abs() > a.abs() { e } else { a });
            assert_eq!(faces, 0, "{deg}° {noise:?}: no segment reaches the face");
            assert!(
                worst.abs() < 0.03,
                "{deg}° {noise:?}: a segment reads {:+.1} %",
                100.0 * worst
            );
        }
    }
}

/// A ball for the shape-model tests: exact ray intersection.
struct Ball {
    centre: Point3<f64>,
    r: f64,
}

impl girth::testing::analytic::Shape for Ball {
    fn intersect(&self, dir: &Vector3<f64>) -> Option<f64> {
        let c = self.centre.coords;
        let b = dir.dot(&c);
        let disc = b * b - (c.norm_squared() - self.r * self.r);
        (disc >= 0.0).then(|| b - disc.sqrt())
    }
    fn surface_samples(&self) -> Vec<Point3<f64>> {
        let mut v = Vec::new();
        for i in 0..=32 {
            for j in 0..64 {
                let th = std::f64::consts::PI * f64::from(i) / 32.0;
                let ph = std::f64::consts::TAU * f64::from(j) / 64.0;
                v.push(
                    self.centre
                        + Vector3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()) * self.r,
                );
            }
        }
        v
    }
    fn truth(&self) -> girth::testing::analytic::Truth {
        let d = 2.0 * self.r;
        girth::testing::analytic::Truth {
            shape: "ball".into(),
            median_diameter_m: d,
            length_m: d,
            volume_m3: std::f64::consts::PI * d * d * d / 6.0,
            profile_m: vec![[0.0, d], [d, d]],
        }
    }
}

/// A 67 mm ball on the axis and 25° off it through the distorting lens: `sphere`, its diameter
/// within 0.4 % and its centre within 1 mm (exact and noisy depth; measured worst −0.15 % and
/// 0.3 mm, printed with `--nocapture`). A cylinder seen from the side, and a can standing
/// under the camera (a circle in the image, but a flat top), are not spheres.
#[test]
fn a_ball_is_a_sphere_and_a_can_is_not() {
    use girth::measure::ShapeModel;
    use girth::testing::analytic::distorting_camera;
    for (centre, cam) in [
        (Point3::new(0.0, 0.0, 0.6), standard_camera()),
        (Point3::new(0.22, 0.12, 0.55), distorting_camera()),
    ] {
        let ball = Ball { centre, r: 0.0335 };
        let r = render(&ball, &cam, 1280, 720, Some(BACKGROUND_M));
        for noise in [None, Some(39), Some(40)] {
            let depth = match noise {
                Some(seed) => DepthNoise::d415().apply(&r.depth, seed),
                None => r.depth.clone(),
            };
            let p = measure(&r.mask, &depth, &cam, &MeasureOptions::default()).unwrap();
            assert_eq!(p.shape, ShapeModel::Sphere, "{centre:?} {noise:?}");
            let d = p.diameters_m[0];
            let off = (p.centroid().coords - centre.coords).norm();
            eprintln!(
                "ball at {centre:?} {noise:?}: D {:.2} mm, centre off {:.2} mm",
                d * 1e3,
                off * 1e3
            );
            assert!(
                (d / 0.067 - 1.0).abs() < 0.01,
                "{centre:?} {noise:?}: D {d}"
            );
            assert!(off < 0.001, "{centre:?} {noise:?}: centre {off} m off");
            assert_eq!(p.segments.len(), 1);
            assert!((p.volume_m3 / (std::f64::consts::PI * d.powi(3) / 6.0) - 1.0).abs() < 1e-12);
        }
    }
    let r = cylinder_case(30.0).render();
    let p = measured(&r.mask, &r.depth, Some(41));
    assert_ne!(p.shape, ShapeModel::Sphere);
    let can = Cylinder {
        centre: Point3::new(0.0, 0.0, 0.6),
        axis: nalgebra::Unit::new_normalize(Vector3::z()),
        radius_m: 0.033,
        length_m: 0.12,
    };
    let r = render(&can, &standard_camera(), 1280, 720, Some(BACKGROUND_M));
    for noise in [None, Some(42)] {
        let p = measured(&r.mask, &r.depth, noise);
        assert_ne!(p.shape, ShapeModel::Sphere, "a standing can {noise:?}");
    }
}

/// A box for the shape-model tests: exact ray intersection (slabs in its own frame).
pub(crate) struct Cuboid {
    pub(crate) pose: nalgebra::Isometry3<f64>,
    pub(crate) half: Vector3<f64>,
}

impl girth::testing::analytic::Shape for Cuboid {
    fn intersect(&self, dir: &Vector3<f64>) -> Option<f64> {
        let inv = self.pose.inverse();
        let o = inv * Point3::origin();
        let d = inv * dir;
        let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
        for k in 0..3 {
            if d[k].abs() < 1e-15 {
                if o[k].abs() > self.half[k] {
                    return None;
                }
                continue;
            }
            let (a, b) = ((-self.half[k] - o[k]) / d[k], (self.half[k] - o[k]) / d[k]);
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
        (t0 <= t1 && t0 > 0.0).then_some(t0)
    }
    fn surface_samples(&self) -> Vec<Point3<f64>> {
        let mut v = Vec::new();
        for i in 0..8 {
            let s = |b: usize| if i & (1 << b) != 0 { 1.0 } else { -1.0 };
            v.push(
                self.pose * Point3::new(s(0) * self.half.x, s(1) * self.half.y, s(2) * self.half.z),
            );
        }
        v
    }
    fn truth(&self) -> girth::testing::analytic::Truth {
        let e = self.half * 2.0;
        girth::testing::analytic::Truth {
            shape: "box".into(),
            median_diameter_m: e.y,
            length_m: e.max(),
            volume_m3: e.x * e.y * e.z,
            profile_m: vec![],
        }
    }
}

/// A tea box (140 × 75 × 65 mm) and a cereal box (240 × 190 × 55 mm) 0.65 m away, turned so
/// that the camera sees two or three faces, with exact and D415-noisy depth: `box`, every seen
/// extent within 3 % of the truth axis it lies along (measured worst printed with
/// `--nocapture`), the largest face's two extents always seen. A lying cylinder, a 15 mm pen, a
/// can standing under the camera and the wine bottle are not boxes.
#[test]
fn a_box_is_a_box_and_solids_of_revolution_are_not() {
    use girth::measure::ShapeModel;
    use girth::testing::analytic::bottle_case;
    use nalgebra::{Isometry3, UnitQuaternion};
    let cases = [
        (
            Vector3::new(0.070, 0.0375, 0.0325),
            UnitQuaternion::from_euler_angles(0.5, 0.3, 0.4),
        ),
        (
            Vector3::new(0.120, 0.095, 0.0275),
            UnitQuaternion::from_euler_angles(0.35, -0.25, 1.1),
        ),
        (
            Vector3::new(0.070, 0.0375, 0.0325),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 0.6),
        ),
    ];
    let mut worst = 0.0f64;
    for (half, rot) in cases {
        let b = Cuboid {
            pose: Isometry3::from_parts(Vector3::new(0.02, -0.01, 0.65).into(), rot),
            half,
        };
        let r = render(&b, &standard_camera(), 1280, 720, Some(BACKGROUND_M));
        for noise in [None, Some(51), Some(52)] {
            let p = measured(&r.mask, &r.depth, noise);
            assert_eq!(p.shape, ShapeModel::Box, "{half:?} {noise:?}");
            let c = p.cuboid.as_ref().unwrap();
            assert!(c.extents_m[1].is_some() && c.extents_m[2].is_some());
            for k in 0..3 {
                let Some(e) = c.extents_m[k] else { continue };
                let a = c.axis(k);
                let j = (0..3)
                    .max_by(|&i, &j| {
                        let d = |i: usize| (rot * Vector3::ith(i, 1.0)).dot(&a).abs();
                        d(i).total_cmp(&d(j))
                    })
                    .unwrap();
                let err = e / (2.0 * half[j]) - 1.0;
                worst = worst.max(err.abs());
                assert!(
                    err.abs() < 0.03,
                    "{half:?} {noise:?}: extent {k} {e} m against {} m",
                    2.0 * half[j]
                );
            }
            if let Some(v) = c.volume_m3() {
                let truth = 8.0 * half.x * half.y * half.z;
                assert!((v / truth - 1.0).abs() < 0.07, "volume {v} against {truth}");
                assert!((p.volume_m3 - v).abs() < 1e-15);
            }
        }
    }
    eprintln!("boxes: worst extent error {:.2} %", 100.0 * worst);
    let not_boxes = [
        cylinder_case(30.0).render(),
        Case {
            shape: Box::new(Cylinder {
                centre: Point3::new(0.0, 0.0, 0.6),
                axis: nalgebra::Unit::new_normalize(Vector3::x()),
                radius_m: 0.0075,
                length_m: 0.14,
            }),
            ..cylinder_case(0.0)
        }
        .render(),
        render(
            &Cylinder {
                centre: Point3::new(0.0, 0.0, 0.6),
                axis: nalgebra::Unit::new_normalize(Vector3::z()),
                radius_m: 0.033,
                length_m: 0.12,
            },
            &standard_camera(),
            1280,
            720,
            Some(BACKGROUND_M),
        ),
        bottle_case().render(),
    ];
    for (i, r) in not_boxes.iter().enumerate() {
        for noise in [None, Some(53)] {
            let p = measured(&r.mask, &r.depth, noise);
            assert_ne!(p.shape, ShapeModel::Box, "case {i} {noise:?}");
        }
    }
}

/// A 62 mm × 180 mm cylinder lying at 0.65 m with its axis turned 20°, 35° and 50° out of the
/// image plane either way: the sections fitted to the 3D axis keep the length and the diameter
/// (measured worst 0.14 % and 0.05 %, printed with `--nocapture`; with the circle model alone
/// the length read −4.3 % at 50°).
#[test]
fn a_cylinder_tilted_out_of_the_image_plane_keeps_its_length() {
    use girth::testing::analytic::Revolution;
    let mut worst = (0.0f64, 0.0f64);
    for tilt in [-50.0f64, -35.0, -20.0, 20.0, 35.0, 50.0] {
        let t = tilt.to_radians();
        let axis = nalgebra::Unit::new_normalize(Vector3::new(t.cos(), -0.25, t.sin()));
        let base = Point3::new(0.0, 0.0, 0.65) - axis.into_inner() * 0.09;
        let solid = Revolution {
            base,
            axis,
            knots: vec![(0.0, 0.031), (0.180, 0.031)],
            step_m: 2e-4,
        };
        let r = render(&solid, &standard_camera(), 1280, 720, Some(BACKGROUND_M));
        for noise in [None, Some(62)] {
            let p = measured(&r.mask, &r.depth, noise);
            let e = p.length_m / 0.180 - 1.0;
            let d = p.median_diameter_m().unwrap() / 0.062 - 1.0;
            eprintln!(
                "cylinder at {tilt}° {noise:?}: length {:+.2} %, diameter {:+.2} %",
                100.0 * e,
                100.0 * d
            );
            worst = (worst.0.max(e.abs()), worst.1.max(d.abs()));
            // Twice the worst measured (0.14 %, 0.05 %), and not under 0.2 %.
            assert!(
                e.abs() < 0.0025,
                "tilt {tilt}° {noise:?}: length {} m",
                p.length_m
            );
            assert!(
                d.abs() < 0.002,
                "tilt {tilt}° {noise:?}: diameter {:+.2} %",
                100.0 * d
            );
        }
    }
    eprintln!(
        "tilted cylinder: worst length {:.2} %, diameter {:.2} %",
        100.0 * worst.0,
        100.0 * worst.1
    );
}

/// A shampoo bottle (62 mm body, a 20 mm shoulder to a 25 mm cap 25 mm long; 180 mm) lying at
/// 0.65 m, its axis turned up to 20° out of the image plane either way: the tip rays graze the
/// cap's and the base chamfer's rims, not the body's; the length reads within 1 % up to 10° and
/// 3 % at 20° and 35° (measured worst printed with `--nocapture`: 2.5 % at 35°, where it read
/// 4–6 % short before the sections were fitted to the 3D axis).
#[test]
fn a_bottle_with_a_narrow_cap_keeps_its_length() {
    use girth::testing::analytic::Revolution;
    let mut worst = 0.0f64;
    for tilt in [-35.0f64, -20.0, -10.0, 0.0, 10.0, 20.0, 35.0] {
        let t = tilt.to_radians();
        let axis = nalgebra::Unit::new_normalize(Vector3::new(t.cos(), -0.25, t.sin()));
        let base = Point3::new(0.0, 0.0, 0.65) - axis.into_inner() * 0.09;
        let bottle = Revolution {
            base,
            axis,
            knots: vec![
                (0.0, 0.027),
                (0.005, 0.031),
                (0.135, 0.031),
                (0.155, 0.0125),
                (0.178, 0.0125),
                (0.180, 0.0105),
            ],
            step_m: 2e-4,
        };
        let r = render(&bottle, &standard_camera(), 1280, 720, Some(BACKGROUND_M));
        for noise in [None, Some(61)] {
            let p = measured(&r.mask, &r.depth, noise);
            let e = p.length_m / 0.180 - 1.0;
            eprintln!("shampoo at {tilt}° {noise:?}: length {:+.2} %", 100.0 * e);
            worst = worst.max(e.abs());
            // Measured worst: 0.27 % within 20° of the image plane, 1.32 % at 35° (the rims
            // fitted to the silhouette; with the silhouette's radius read 2 mm inside the end
            // instead, 0.6 %, 1.4 % and 2.5 %). Twice that within 20°; at 35° the 2 %.
            let tol = if tilt.abs() <= 20.0 { 0.006 } else { 0.02 };
            assert!(
                e.abs() < tol,
                "tilt {tilt}° {noise:?}: length {} m",
                p.length_m
            );
        }
    }
    eprintln!("shampoo: worst length error {:.2} %", 100.0 * worst);
}

/// A marker pen (the generator's: a 15.8 mm body with a 4 mm cone to 7.9 mm at one end, a
/// 17.7 mm cap narrowing to 12.6 mm over 4 mm at the other) lying 25° and 35° out of the image
/// plane: both tips are rims narrower than the body, and placing the ends at the body's radius
/// read it 2.8 % short at 35° (`(r_b − r_e) tan θ` at each end), as fully visible pens on the
/// generated fit scenes read 2.2–3.4 % short.
#[test]
fn a_tilted_pen_with_conical_ends_keeps_its_length() {
    use girth::testing::analytic::Revolution;
    let knots = vec![
        (0.0, 0.00395),
        (0.004, 0.0079),
        (0.0867, 0.0079),
        (0.0877, 0.00885),
        (0.1294, 0.00885),
        (0.1334, 0.0063),
    ];
    let mut worst = 0.0f64;
    for tilt in [-35.0f64, -25.0, 25.0, 35.0] {
        let t = tilt.to_radians();
        let axis = nalgebra::Unit::new_normalize(Vector3::new(t.cos(), 0.3, t.sin()));
        let base = Point3::new(0.01, -0.02, 0.62) - axis.into_inner() * 0.067;
        let pen = Revolution {
            base,
            axis,
            knots: knots.clone(),
            step_m: 1e-4,
        };
        let r = render(&pen, &standard_camera(), 1280, 720, Some(BACKGROUND_M));
        for noise in [None, Some(63)] {
            let p = measured(&r.mask, &r.depth, noise);
            let e = p.length_m / 0.1334 - 1.0;
            eprintln!("pen at {tilt}° {noise:?}: length {:+.2} %", 100.0 * e);
            worst = worst.max(e.abs());
            // Measured worst 0.66 %; twice that, rounded up.
            assert!(
                e.abs() < 0.014,
                "tilt {tilt}° {noise:?}: length {} m",
                p.length_m
            );
        }
    }
    eprintln!("pen: worst length error {:.2} %", 100.0 * worst);
}

/// The face-on tea box of the test above (140 × 75 mm face, turned 0.6 rad in the image plane)
/// with a bar in front covering everything right of 20 mm past its centre, and a 66 mm can
/// standing under the camera with the same kind of bar over its right side. The box's visible
/// face fills only 79 % of its smallest rectangle (the bar cuts it slantwise), so without
/// counting what the bar hides it was no box; it is a box, its seen extents no longer than the
/// truth's (+3 %, the extents' accuracy above) and the one along its long side shortened by the
/// bar. The can's cut top is still not a box: what lies beyond its disc is the floor.
#[test]
fn a_box_cut_by_an_occluder_is_a_box_and_a_cut_can_top_is_not() {
    use girth::measure::ShapeModel;
    use nalgebra::{Isometry3, UnitQuaternion};
    let half = Vector3::new(0.070, 0.0375, 0.0325);
    let rot = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.6);
    let b = Cuboid {
        pose: Isometry3::from_parts(Vector3::new(0.02, -0.01, 0.65).into(), rot),
        half,
    };
    let cam = standard_camera();
    let r = render(&b, &cam, 1280, 720, Some(BACKGROUND_M));
    // The face's plane is z = 0.6175 m; 20 mm right of its centre (x = 0.04 m) is this column.
    let x_cut = (cam.cx + cam.fx * 0.04 / 0.6175).round() as u32;
    let (mut mask, mut depth) = (r.mask.clone(), r.depth.clone());
    occlude(&mut mask, &mut depth, x_cut, 1280, 0.45);
    for noise in [None, Some(54), Some(55)] {
        let p = measured(&mask, &depth, noise);
        assert_eq!(p.shape, ShapeModel::Box, "{noise:?}");
        let c = p.cuboid.as_ref().unwrap();
        eprintln!(
            "cut box {noise:?}: filled {:.3}, extents {:?}",
            c.rectangularity, c.extents_m
        );
        let mut long = 0.0f64;
        for k in 0..3 {
            let Some(e) = c.extents_m[k] else { continue };
            let a = c.axis(k);
            let j = (0..3)
                .max_by(|&i, &j| {
                    let d = |i: usize| (rot * Vector3::ith(i, 1.0)).dot(&a).abs();
                    d(i).total_cmp(&d(j))
                })
                .unwrap();
            assert!(
                e < 1.03 * 2.0 * half[j],
                "extent {k}: {e} m, truth {}",
                2.0 * half[j]
            );
            if j == 0 {
                long = e;
            }
        }
        assert!(
            long > 0.0 && long < 0.9 * 2.0 * half.x,
            "long side {long} m"
        );
    }
    let can = render(
        &Cylinder {
            centre: Point3::new(0.0, 0.0, 0.6),
            axis: nalgebra::Unit::new_normalize(Vector3::z()),
            radius_m: 0.033,
            length_m: 0.12,
        },
        &cam,
        1280,
        720,
        Some(BACKGROUND_M),
    );
    for cut_m in [0.0, 0.01] {
        // The top is at z = 0.54 m.
        let x = (cam.cx + cam.fx * cut_m / 0.54).round() as u32;
        let (mut mask, mut depth) = (can.mask.clone(), can.depth.clone());
        occlude(&mut mask, &mut depth, x, 1280, 0.45);
        for noise in [None, Some(56)] {
            let p = measured(&mask, &depth, noise);
            assert_ne!(p.shape, ShapeModel::Box, "can cut at {cut_m} m, {noise:?}");
        }
    }
}

/// Issue 16: "the bundled wine bottle's profile is flat to its base". The sample's
/// `wine_bottle_7` (box_2), measured on its instance mask and the noisy registered depth: every
/// valid segment where the truth's profile is the body's diameter (within 1 % of its widest)
/// over its section (the viewing plane cuts the tilted body over `x ± r tan β`) reads within
/// 3 % of the truth (the bound for segments next to an end; measured worst printed
/// with `--nocapture`),
/// and the body is measured down to the base: a valid segment lies within one body diameter of
/// it. (Before the end-face rule its base read 81 mm on 70.)
#[test]
fn the_bundled_wine_bottle_is_flat_to_its_base() {
    use girth::io::clubs::{
        CalibrationSource, instance_mask, list_scenes, load_frame, load_instances,
    };
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/clubs-style/sample");
    let mut checked = false;
    for s in list_scenes(&root).unwrap() {
        for sf in s.sensors {
            for ts in &sf.timestamps {
                let f = load_frame(&sf.dir, ts, &CalibrationSource::Presets).unwrap();
                let truth = f.truth.clone().unwrap();
                let Some(o) = truth.objects.iter().find(|o| o.label == "wine_bottle_7") else {
                    continue;
                };
                let inst =
                    load_instances(&f.paths.instances, f.depth.width(), f.depth.height()).unwrap();
                let m = instance_mask(&inst, o.id);
                let p = measure(&m, &f.depth, &f.camera, &MeasureOptions::default()).unwrap();
                let (t, a, l) = (o.pose_cam.t_m, o.axis_cam.unwrap(), o.length_m.unwrap());
                let prof = o.diameter_profile.as_ref().unwrap();
                let d_at = |x: f64| {
                    let i = prof
                        .s_m
                        .partition_point(|&q| q <= x)
                        .clamp(1, prof.s_m.len() - 1);
                    let (s0, s1) = (prof.s_m[i - 1], prof.s_m[i]);
                    let (d0, d1) = (prof.diameter_m[i - 1], prof.diameter_m[i]);
                    d0 + (d1 - d0) * ((x - s0) / (s1 - s0).max(1e-12)).clamp(0.0, 1.0)
                };
                let d_body = prof.diameter_m.iter().copied().fold(0.0, f64::max);
                let (mut n, mut nearest_base, mut worst) = (0, f64::INFINITY, 0.0f64);
                for sg in p.valid_segments() {
                    let (Some(c), Some(d)) = (sg.midpoint_m, sg.diameter_m) else {
                        continue;
                    };
                    let x: f64 = (0..3).map(|k| (c[k] - t[k]) * a[k]).sum();
                    // The segment's viewing plane, tilted to the axis by β, cuts the body over
                    // x ± r tan β: the body's there when the truth is the body over all of it.
                    let ray = |q: [f64; 2]| {
                        f.camera
                            .ray(nalgebra::Point2::new(q[0], q[1]))
                            .unwrap()
                            .into_inner()
                    };
                    let nrm = ray(sg.p1).cross(&ray(sg.p2)).normalize();
                    let cb = (nrm.x * a[0] + nrm.y * a[1] + nrm.z * a[2]).abs();
                    let span = 0.5 * d * (1.0 - cb * cb).max(0.0).sqrt() / cb.max(1e-9);
                    let body = (0..=20)
                        .map(|i| d_at(x - span + 2.0 * span * f64::from(i) / 20.0))
                        .all(|q| q >= 0.99 * d_body);
                    if !(0.0..=l).contains(&x) || !body {
                        continue;
                    }
                    let e = d / d_at(x) - 1.0;
                    eprintln!(
                        "segment {} at {:.1} mm: {:.1} mm, truth {:.1} mm",
                        sg.index,
                        1e3 * x,
                        1e3 * d,
                        1e3 * d_at(x)
                    );
                    assert!(
                        e.abs() < 0.03,
                        "segment {} at {x} m reads {d} m, truth {} m",
                        sg.index,
                        d_at(x)
                    );
                    worst = worst.max(e.abs());
                    nearest_base = nearest_base.min(x);
                    n += 1;
                }
                eprintln!(
                    "wine_bottle_7: {n} body segments, worst {:.2} %, nearest the base at {:.1} mm",
                    100.0 * worst,
                    1e3 * nearest_base
                );
                assert!(n >= 5, "{n} body segments");
                assert!(
                    nearest_base < d_body,
                    "no segment within {d_body} m of the base: {nearest_base} m"
                );
                checked = true;
            }
        }
    }
    assert!(checked, "the sample holds wine_bottle_7");
}

/// A short can (Ø66 mm, 46 mm long: 0.7 × its diameter) lying across the view at 0.6 m, its axis
/// along the image's x. Its silhouette's long side runs across the axis (101 × 71 px; half
/// covered, 101 × 36 px), so only the depth (straight along the axis, a circle across it) says
/// which way it runs: it is measured along its true axis, whole with two visible ends and its
/// length within 2 % (the bound for fully visible lying solids), and with a bar 17 mm in
/// front of it over its right half, with that end occluded and the left one seen.
#[test]
fn a_short_can_is_measured_along_its_axis_and_its_covered_end_is_occluded() {
    let can = Cylinder {
        centre: Point3::new(0.0, 0.0, 0.6),
        axis: nalgebra::Unit::new_normalize(Vector3::x()),
        radius_m: 0.033,
        length_m: 0.7 * 0.066,
    };
    let r = render(&can, &standard_camera(), 1280, 720, Some(BACKGROUND_M));
    // The measured axis (between the two measured ends) against the true one, degrees.
    let off_axis_deg = |p: &Profile| {
        let v = Vector3::from(p.ends[1].point_m) - Vector3::from(p.ends[0].point_m);
        (v.x.abs() / v.norm()).min(1.0).acos().to_degrees()
    };
    for noise in [None, Some(41), Some(42)] {
        let p = measured(&r.mask, &r.depth, noise);
        assert_eq!(p.ends.len(), 2, "{noise:?}: {:?}", p.ends);
        assert!(
            off_axis_deg(&p) < 10.0,
            "{noise:?}: measured {:.0}° off the axis, ends {:?}",
            off_axis_deg(&p),
            p.ends
        );
        assert!(
            p.ends.iter().all(|e| e.state == EndState::Visible),
            "{noise:?}: {:?}",
            p.ends
        );
        assert!(
            (p.length_m / can.length_m - 1.0).abs() <= 0.02,
            "{noise:?}: length {:.4} m, truth {:.4} m",
            p.length_m,
            can.length_m
        );
        let (mut mask, mut depth) = (r.mask.clone(), r.depth.clone());
        occlude(&mut mask, &mut depth, 640, 720, 0.55);
        let p = measured(&mask, &depth, noise);
        assert_eq!(p.ends.len(), 2, "covered {noise:?}: {:?}", p.ends);
        assert!(
            off_axis_deg(&p) < 10.0,
            "covered {noise:?}: measured {:.0}° off the axis, ends {:?}",
            off_axis_deg(&p),
            p.ends
        );
        assert_eq!(
            state(&p, true),
            EndState::Occluded,
            "{noise:?}: {:?}",
            p.ends
        );
        assert_eq!(
            state(&p, false),
            EndState::Visible,
            "{noise:?}: {:?}",
            p.ends
        );
        assert!(p.length_is_lower_bound());
        assert!(
            p.length_m < 0.6 * can.length_m,
            "covered {noise:?}: length {:.4} m",
            p.length_m
        );
    }
}

/// Puts a wall across the view beyond the standard cylinder's right end (its end face in the
/// plane `x = 0.1 m`, its front 0.585 m from the camera): the wall's face towards the cylinder
/// is the plane `x = 0.1 − lean (0.615 − z)` from the cylinder's back (`z = 0.615 m`) up to its
/// top at `z = 0.435 m` (150 mm above the cylinder's front), 10 mm thick with a flat top. With
/// `lean = 0` it is vertical and touches the end; leaning (`lean > 0`), its top reaches over
/// the end. Where the wall is nearer than the cylinder it hides it (mask cleared).
fn add_wall(mask: &mut Mask, depth: &mut DepthMap, lean: f64) {
    let camera = standard_camera();
    let (top, back, thick) = (0.435_f64, 0.615_f64, 0.01_f64);
    for y in 0..mask.height() {
        for x in 0..mask.width() {
            let r = camera
                .ray(nalgebra::Point2::new(f64::from(x), f64::from(y)))
                .unwrap();
            let a = r.x / r.z;
            // The face: x = a z = 0.1 − lean (back − z), for z in [top, back].
            let mut best = f64::INFINITY;
            if (a - lean).abs() > 1e-12 {
                let z = (0.1 - lean * back) / (a - lean);
                if (top..=back).contains(&z) {
                    best = z;
                }
            }
            // The flat top: z = top, x in [face, face + thick] at that height.
            let x0 = 0.1 - lean * (back - top);
            if (x0..=x0 + thick).contains(&(a * top)) {
                best = best.min(top);
            }
            // Below the cylinder's back the vertical wall runs on down to the background.
            if lean == 0.0 && a > 0.0 && (back..BACKGROUND_M).contains(&(0.1 / a)) {
                best = best.min(0.1 / a);
            }
            let current = depth
                .get(i64::from(x), i64::from(y))
                .map_or(f64::INFINITY, f64::from);
            if best < current {
                depth.set(x, y, best as f32);
                mask.put_pixel(x, y, Luma([0]));
            }
        }
    }
}

/// Issue 16's false flags at a touching wall: a jump towards the camera at the tip that is a
/// side rising from the end (the wall's face, seen 10° from the view, rising 150 mm above the
/// cylinder's front) does not hide the end, which stays `visible`; the same wall leaning over
/// the end (its top 45 mm in from the end face, over the cylinder) hides it: `occluded`.
#[test]
fn an_end_touching_a_wall_is_visible_and_under_a_leaning_wall_occluded() {
    let r = cylinder_case(0.0).render();
    for (lean, want) in [(0.0, EndState::Visible), (0.25, EndState::Occluded)] {
        let (mut mask, mut depth) = (r.mask.clone(), r.depth.clone());
        add_wall(&mut mask, &mut depth, lean);
        for noise in [None, Some(43), Some(44)] {
            let p = measured(&mask, &depth, noise);
            assert_eq!(state(&p, true), want, "lean {lean} {noise:?}: {:?}", p.ends);
            assert_eq!(
                state(&p, false),
                EndState::Visible,
                "lean {lean} {noise:?}: {:?}",
                p.ends
            );
            assert_eq!(p.length_is_lower_bound(), want != EndState::Visible);
        }
    }
}

/// A can (Ø66 × 120 mm) lying at 0.6 m with its axis 35° from the image's x, its right part
/// under a bar (columns 660..760, 17 mm in front of its front): the visible part's silhouette
/// is a slanted piece whose principal axes are neither along the can's axis nor across it, so
/// the depth's straightest direction ([`girth::measure::axis::choose`]) sets the skeleton: it is
/// measured within 10° of its true axis, its covered end occluded, the other seen.
#[test]
fn a_covered_can_oblique_to_its_silhouette_is_measured_along_its_axis() {
    let axis = girth::testing::analytic::in_image_axis(35.0);
    let can = Cylinder {
        centre: Point3::new(0.0, 0.0, 0.6),
        axis,
        radius_m: 0.033,
        length_m: 0.12,
    };
    let r = render(&can, &standard_camera(), 1280, 720, Some(BACKGROUND_M));
    let (mut mask, mut depth) = (r.mask.clone(), r.depth.clone());
    occlude(&mut mask, &mut depth, 660, 760, 0.55);
    for noise in [None, Some(45), Some(46)] {
        let p = measured(&mask, &depth, noise);
        assert_eq!(p.ends.len(), 2, "{noise:?}: {:?}", p.ends);
        let v = Vector3::from(p.ends[1].point_m) - Vector3::from(p.ends[0].point_m);
        let off = (v.dot(&axis).abs() / v.norm()).min(1.0).acos().to_degrees();
        assert!(
            off < 10.0,
            "{noise:?}: {off:.0}° off the axis: {:?}",
            p.ends
        );
        assert_eq!(
            state(&p, true),
            EndState::Occluded,
            "{noise:?}: {:?}",
            p.ends
        );
        assert_eq!(
            state(&p, false),
            EndState::Visible,
            "{noise:?}: {:?}",
            p.ends
        );
    }
}

/// A ball far from the camera, where the sensor's noise is large: 61 mm at 0.9 m, D415 noise
/// (σ = 3.2 mm per pixel there; over single pixels its cap read 2.0–2.1 mm RMS on generated
/// bins, over the 2 mm then allowed, and it was measured as a solid of revolution): a sphere,
/// its diameter within 1.5 % (the noisy depth sets the distance; measured worst printed with
/// `--nocapture`). The standing can under the camera stays no sphere (the test above).
#[test]
fn a_far_ball_in_noisy_depth_is_a_sphere() {
    use girth::measure::ShapeModel;
    let centre = Point3::new(-0.05, 0.08, 0.9);
    let ball = Ball { centre, r: 0.0305 };
    let cam = standard_camera();
    let r = render(&ball, &cam, 1280, 720, Some(BACKGROUND_M + 0.2));
    for seed in [71, 72, 73, 74] {
        let depth = DepthNoise::d415().apply(&r.depth, seed);
        let clean = girth::measure::mask::clean(&r.mask, 64).unwrap();
        let why = girth::measure::sphere::diagnose(&clean, &depth, &cam);
        let p = measure(&r.mask, &depth, &cam, &MeasureOptions::default()).unwrap();
        eprintln!("far ball, noise {seed}: {why:?}");
        assert_eq!(p.shape, ShapeModel::Sphere, "noise {seed}: {why:?}");
        let d = p.diameters_m[0];
        assert!((d / 0.061 - 1.0).abs() < 0.015, "noise {seed}: D {d}");
    }
}

/// Puts a box (axis-aligned in the camera frame, `lo..hi`) into the frame: where its exact ray
/// hit is nearer than what is there, it hides it (mask cleared).
fn add_box(mask: &mut Mask, depth: &mut DepthMap, lo: [f64; 3], hi: [f64; 3]) {
    let camera = standard_camera();
    for y in 0..mask.height() {
        for x in 0..mask.width() {
            let r = camera
                .ray(nalgebra::Point2::new(f64::from(x), f64::from(y)))
                .unwrap();
            let (mut t0, mut t1) = (0.0_f64, f64::INFINITY);
            for k in 0..3 {
                let (a, b) = (lo[k] / r[k], hi[k] / r[k]);
                t0 = t0.max(a.min(b));
                t1 = t1.min(a.max(b));
            }
            if t0 > t1 {
                continue;
            }
            let z = t0 * r.z;
            let current = depth
                .get(i64::from(x), i64::from(y))
                .map_or(f64::INFINITY, f64::from);
            if z < current {
                depth.set(x, y, z as f32);
                mask.put_pixel(x, y, Luma([0]));
            }
        }
    }
}

/// Issue 16's false flags at the tote: a cylinder (Ø30 × 200 mm, x 0.15..0.35 m at 0.6 m)
/// whose left end touches a tote wall on the camera's side of it (x 0.14..0.15 m, its rim
/// 15 mm nearer the camera than the cylinder's front, down to the floor at 1 m). The camera
/// looks over the rim, which hides the cylinder's last 4 mm: a flat surface nearer the camera
/// right at the tip, as over an occluded end. From the depth alone the cylinder could go on
/// under the rim (the rim and the wall's outer face hide the space beyond it over about
/// 20 mm), so without the container the end is `occluded`; given the tote's wall, the solid
/// continued past the tip would enter the wall within 10 mm, so the end is `visible`. The
/// other end is seen either way.
#[test]
fn an_end_under_the_tote_rim_is_visible_when_the_tote_is_known() {
    use girth::container::ContainerBox;
    let cyl = Cylinder {
        centre: Point3::new(0.25, 0.0, 0.6),
        axis: nalgebra::Unit::new_normalize(Vector3::x()),
        radius_m: 0.015,
        length_m: 0.2,
    };
    let r = render(&cyl, &standard_camera(), 1280, 720, Some(BACKGROUND_M));
    let (lo, hi) = ([0.14, -0.3, 0.57], [0.15, 0.3, BACKGROUND_M]);
    let (mut mask, mut depth) = (r.mask.clone(), r.depth.clone());
    add_box(&mut mask, &mut depth, lo, hi);
    let wall = ContainerBox {
        pose: nalgebra::Isometry3::translation(
            0.5 * (lo[0] + hi[0]),
            0.5 * (lo[1] + hi[1]),
            0.5 * (lo[2] + hi[2]),
        ),
        half_extents_m: [
            0.5 * (hi[0] - lo[0]),
            0.5 * (hi[1] - lo[1]),
            0.5 * (hi[2] - lo[2]),
        ],
    };
    for noise in [None, Some(75), Some(76)] {
        let depth = match noise {
            Some(seed) => DepthNoise::d415().apply(&depth, seed),
            None => depth.clone(),
        };
        for (container, want) in [
            (vec![], EndState::Occluded),
            (vec![wall], EndState::Visible),
        ] {
            let known = !container.is_empty();
            let opts = MeasureOptions {
                container,
                ..MeasureOptions::default()
            };
            let p = measure(&mask, &depth, &standard_camera(), &opts).unwrap();
            assert_eq!(
                (state(&p, false), state(&p, true)),
                (want, EndState::Visible),
                "container {known} {noise:?}: {:?}",
                p.ends
            );
        }
    }
}

/// The depth's own evidence past a tip: a bar 20 mm in front of the cylinder's front over its
/// right tip, and beyond the bar the background, 0.4 m behind. Over a narrow bar (10 px,
/// 6 mm; it hides the cylinder's last 4.5 mm) the solid continued past the tip would have
/// been seen beyond the bar within 5 % of the length, so the end is `visible` (the length
/// within 3 %); over a wide one (30 px, 19 mm) it could go on hidden: `occluded`.
#[test]
fn an_end_beside_a_narrow_bar_is_visible_and_under_a_wide_one_occluded() {
    let r = cylinder_case(0.0).render();
    for (x1, want) in [(800, EndState::Visible), (820, EndState::Occluded)] {
        let (mut mask, mut depth) = (r.mask.clone(), r.depth.clone());
        occlude(&mut mask, &mut depth, 790, x1, 0.565);
        for noise in [None, Some(77), Some(78)] {
            let p = measured(&mask, &depth, noise);
            assert_eq!(
                (state(&p, true), state(&p, false)),
                (want, EndState::Visible),
                "bar to {x1} px {noise:?}: {:?}",
                p.ends
            );
            if want == EndState::Visible {
                assert!(
                    (p.length_m / 0.2 - 1.0).abs() < 0.03,
                    "bar to {x1} px {noise:?}: length {} m",
                    p.length_m
                );
            }
        }
    }
}

/// A box lying on the support face-on shows one face; its depth (the extent along the face's
/// normal) is not seen. It rests on the support, so its far face lies no lower than the support
/// plane ([`girth::measure::cuboid::support_plane`], the dominant plane of the depth around it):
/// a tea box (140 × 75 × 65 mm) and a cereal box (240 × 190 × 55 mm) on the background plane,
/// turned about the view, exact and D415-noisy depth. The unseen extent reads within 5 % of the
/// truth (the support's plane fit and the face's plane each within a millimetre or so of the
/// truth under the noise: 2 mm of 55 mm is 3.6 %), the seen extents stay within 3 % as before,
/// the centre of mass (`centroid_m`) lies within 3 mm of the box's centre and the volume within
/// 7 % (the seen extents' 3 % and the depth's 5 % less their overlap). Floating in front of
/// the plane (its back 0.3 m off it), the support bounds the depth at the plane, never
/// nearer; with no depth around it (no support), the extent stays unknown.
#[test]
fn a_box_face_on_takes_its_unseen_depth_from_the_support() {
    use girth::measure::ShapeModel;
    use nalgebra::{Isometry3, UnitQuaternion};
    let cases = [
        (Vector3::new(0.070, 0.0375, 0.0325), 0.6),
        (Vector3::new(0.120, 0.095, 0.0275), -0.3),
    ];
    let mut worst = 0.0f64;
    for (half, yaw) in cases {
        let rot = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
        let centre = Vector3::new(0.02, -0.01, BACKGROUND_M - half.z);
        let b = Cuboid {
            pose: Isometry3::from_parts(centre.into(), rot),
            half,
        };
        let r = render(&b, &standard_camera(), 1280, 720, Some(BACKGROUND_M));
        for noise in [None, Some(61), Some(62)] {
            let p = measured(&r.mask, &r.depth, noise);
            assert_eq!(p.shape, ShapeModel::Box, "{half:?} {noise:?}");
            let c = p.cuboid.as_ref().unwrap();
            assert!(c.extents_m[0].is_none(), "{:?}", c.extents_m);
            let e = c.unseen_extent_m.expect("the support bounds the depth");
            let err = e / (2.0 * half.z) - 1.0;
            worst = worst.max(err.abs());
            assert!(
                err.abs() < 0.05,
                "{half:?} {noise:?}: depth {e} m, truth {}",
                2.0 * half.z
            );
            for k in 1..3 {
                let s = c.extents_m[k].unwrap();
                let a = c.axis(k);
                let j = (0..2)
                    .max_by(|&i, &j| {
                        let d = |i: usize| (rot * Vector3::ith(i, 1.0)).dot(&a).abs();
                        d(i).total_cmp(&d(j))
                    })
                    .unwrap();
                assert!((s / (2.0 * half[j]) - 1.0).abs() < 0.03, "extent {k}: {s}");
            }
            let com = Point3::from(p.centroid_m);
            assert!(
                (com - Point3::from(centre)).norm() < 0.003,
                "{half:?} {noise:?}: centre {com} against {centre}"
            );
            let truth = 8.0 * half.x * half.y * half.z;
            assert!(
                (p.volume_m3 / truth - 1.0).abs() < 0.07,
                "volume {}",
                p.volume_m3
            );
        }
    }
    eprintln!(
        "face-on boxes: worst unseen-depth error {:.2} %",
        100.0 * worst
    );
    let half = Vector3::new(0.070, 0.0375, 0.0325);
    let floating = Cuboid {
        pose: Isometry3::from_parts(
            Vector3::new(0.02, -0.01, BACKGROUND_M - 0.3 - half.z).into(),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 0.6),
        ),
        half,
    };
    let r = render(&floating, &standard_camera(), 1280, 720, Some(BACKGROUND_M));
    let p = measured(&r.mask, &r.depth, None);
    let e = p.cuboid.as_ref().unwrap().unseen_extent_m.unwrap();
    assert!((e - (0.3 + 2.0 * half.z)).abs() < 0.003, "floating: {e} m");
    let r = render(&floating, &standard_camera(), 1280, 720, None);
    let p = measured(&r.mask, &r.depth, None);
    assert_eq!(p.shape, ShapeModel::Box);
    assert_eq!(p.cuboid.as_ref().unwrap().unseen_extent_m, None);
}

/// A nearer surface beyond the tip that starts only past a band without depth (4 px: the floor
/// in its stereo shadow, as generated bins show between an end and a neighbour lying higher a
/// few millimetres away) does not cover the end: `visible`. The same surface meeting the mask
/// right at the tip could: `occluded`. (The cylinder's right tip is at column 796.8; the
/// surface is 35 mm in front of its front, columns from `x0` to 900.)
#[test]
fn a_nearer_surface_past_a_shadow_band_leaves_the_end_visible() {
    let r = cylinder_case(0.0).render();
    for (x0, want) in [(801, EndState::Visible), (797, EndState::Occluded)] {
        let (mut mask, mut depth) = (r.mask.clone(), r.depth.clone());
        occlude(&mut mask, &mut depth, x0, 900, 0.55);
        for y in 0..mask.height() {
            for x in 797..x0 {
                depth.set(x, y, 0.0);
            }
        }
        for noise in [None, Some(79), Some(80)] {
            let p = measured(&mask, &depth, noise);
            assert_eq!(
                (state(&p, true), state(&p, false)),
                (want, EndState::Visible),
                "surface from {x0} px {noise:?}: {:?}",
                p.ends
            );
        }
    }
}

/// The generator's can (a 60 mm body, its base chamfered 4 mm over 6 mm, its top rolled in 5 mm
/// over 6 mm to a 3 mm lip; 108 mm long) lying at 0.65 m, its axis 37° out of the image plane,
/// its base facing the camera.
fn tilted_can() -> (girth::testing::analytic::Revolution, f64) {
    let (r, h) = (0.030, 0.108);
    let t = 37.0f64.to_radians();
    let axis = nalgebra::Unit::new_normalize(Vector3::new(t.cos(), 0.3, t.sin()));
    let base = Point3::new(0.01, -0.02, 0.65) - axis.into_inner() * (h / 2.0);
    let can = girth::testing::analytic::Revolution {
        base,
        axis,
        knots: vec![
            (0.0, r - 0.004),
            (0.006, r),
            (h - 0.009, r),
            (h - 0.003, r - 0.005),
            (h, r - 0.005),
        ],
        step_m: 1e-4,
    };
    (can, h)
}

/// The rim fit (`profile::rim_end`) takes the widest circle through the tip's ray whose image
/// stays inside the silhouette within half a pixel; a tip ray that misses the true rim by a
/// little puts the end millimetres off (on the generated fit scenes the silhouettes lie
/// 0.3–0.75 px off their objects' true rims, and the tip is where the skeleton's line leaves the
/// mask: a can's base facing the camera read 6 mm long on fit seed 5900, +6.0 %). Here the
/// base's tip ray is moved 2 px inward along the axis's image: the rim fit alone puts the base
/// more than 2 mm off (−2.6 mm), and with the depth of the base's face, which the camera sees
/// (`profile::face_reach`), it stays within 1.2 mm (`FACE_SLACK_M` and the face's noise), with
/// exact and D415-noisy depth. The far end, facing away, has no face to see: unchanged.
#[test]
fn a_facing_end_stays_at_its_faces_depth_when_the_tip_ray_misses_its_rim() {
    use girth::measure::{mask, profile, skeleton};
    let (can, h) = tilted_can();
    let cam = standard_camera();
    let rd = render(&can, &cam, 1280, 720, Some(BACKGROUND_M));
    let opts = MeasureOptions::default();
    let clean = mask::clean(&rd.mask, opts.min_area_px).unwrap();
    let g = skeleton::general_axes(&clean).unwrap();
    let skel = skeleton::general_along(&clean, g.centre, g.axis).unwrap();
    let zone = 0.5 * skeleton::max_inscribed_diameter_px(&clean);
    // Which skeleton end is the base: the one nearer the base's image.
    let b = cam.project(&can.base).unwrap();
    let near = |p: [f64; 2]| (p[0] - b.x).hypot(p[1] - b.y);
    let base_first = near(skel[0]) < near(skel[skel.len() - 1]);
    let (k_base, k_top) = if base_first { (0, 1) } else { (1, 0) };
    // The axial offset of a measured end from the base (outward positive) or from the top.
    let axial = |e: [f64; 3]| (Vector3::from(e) - can.base.coords).dot(&can.axis);
    for noise in [None, Some(66)] {
        let depth = match noise {
            Some(seed) => DepthNoise::d415().apply(&rd.depth, seed),
            None => rd.depth.clone(),
        };
        let mut segs = profile::segments(&clean, &skel, &depth, &cam, &opts, zone);
        profile::end_faces(&mut segs);
        profile::refit_along_axis(&mut segs, &cam);
        let mut tips = profile::tip_rays(&clean, &skel, opts.window, &cam);
        let plain =
            profile::summarise_seen(&segs, tips, Some((&clean, &cam)), Some(&depth)).unwrap();
        // The base's tip 2 px inward along the axis's image.
        let rho = tips[k_base].unwrap();
        let tip = cam.project(&Point3::from(rho)).unwrap();
        let a0 = cam.project(&can.base).unwrap();
        let a1 = cam
            .project(&(can.base + can.axis.into_inner() * h))
            .unwrap();
        let d = (a0 - a1).normalize();
        let moved = nalgebra::Point2::new(tip.x - 2.0 * d.x, tip.y - 2.0 * d.y);
        tips[k_base] = Some(cam.ray(moved).unwrap().into_inner());
        let rim = profile::summarise_with(&segs, tips, Some((&clean, &cam))).unwrap();
        let seen =
            profile::summarise_seen(&segs, tips, Some((&clean, &cam)), Some(&depth)).unwrap();
        let (e_plain, e_rim, e_seen) = (
            -axial(plain.end_points_m[k_base]),
            -axial(rim.end_points_m[k_base]),
            -axial(seen.end_points_m[k_base]),
        );
        eprintln!(
            "can base {noise:?}: {:+.2} mm; tip 2 px in: rim alone {:+.2} mm, with the face's depth {:+.2} mm",
            1e3 * e_plain,
            1e3 * e_rim,
            1e3 * e_seen
        );
        assert!(
            e_plain.abs() < 0.0012,
            "{noise:?}: base {:+.2} mm",
            1e3 * e_plain
        );
        assert!(
            e_rim.abs() > 0.002,
            "{noise:?}: the moved tip misleads the rim fit: {:+.2} mm",
            1e3 * e_rim
        );
        assert!(
            e_seen.abs() < 0.0012,
            "{noise:?}: base {:+.2} mm",
            1e3 * e_seen
        );
        // The top faces away: no face to see, the same end as the rim fit's.
        let (t_rim, t_seen) = (
            axial(rim.end_points_m[k_top]),
            axial(seen.end_points_m[k_top]),
        );
        assert_eq!(t_rim, t_seen, "{noise:?}: the far end moved");
    }
}

/// A can (the generator's profile: a 60 mm body, its base chamfered 4 mm over 6 mm, its top
/// rolled in 5 mm over 6 mm to a 3 mm lip; 108 mm long) lying at 0.65 m, its axis turned up to
/// 40° out of the image plane either way, keeps its length within the 2 % (measured
/// worst 1.55 %, at 40°, exact and D415-noisy depth).
#[test]
fn a_tilted_can_with_chamfered_ends_keeps_its_length() {
    use girth::testing::analytic::Revolution;
    let (r, h) = (0.030, 0.108);
    let knots = vec![
        (0.0, r - 0.004),
        (0.006, r),
        (h - 0.009, r),
        (h - 0.003, r - 0.005),
        (h, r - 0.005),
    ];
    let mut worst = 0.0f64;
    for tilt in [-40.0f64, -30.0, -20.0, -10.0, 10.0, 20.0, 30.0, 40.0] {
        let t = tilt.to_radians();
        let axis = nalgebra::Unit::new_normalize(Vector3::new(t.cos(), 0.3, t.sin()));
        let base = Point3::new(0.01, -0.02, 0.65) - axis.into_inner() * (h / 2.0);
        let can = Revolution {
            base,
            axis,
            knots: knots.clone(),
            step_m: 1e-4,
        };
        let rd = render(&can, &standard_camera(), 1280, 720, Some(BACKGROUND_M));
        for noise in [None, Some(64)] {
            let p = measured(&rd.mask, &rd.depth, noise);
            let e = p.length_m / h - 1.0;
            let ends: Vec<String> = p
                .ends
                .iter()
                .map(|e| {
                    let v = Vector3::from(e.point_m) - base.coords;
                    let x = v.dot(&axis);
                    format!("{:+.1} mm", 1e3 * if x < h / 2.0 { -x } else { x - h })
                })
                .collect();
            eprintln!(
                "can at {tilt}° {noise:?}: length {:+.2} %, {:?} {:?}, ends {ends:?}",
                100.0 * e,
                p.mode,
                p.shape
            );
            worst = worst.max(e.abs());
        }
    }
    eprintln!("can: worst length error {:.2} %", 100.0 * worst);
    assert!(worst < 0.02, "worst {:.2} %", 100.0 * worst);
}

/// An end facing away whose outline is cut by something nearer (on the generated fit scenes,
/// the tote's rim across the corner of a wine bottle's base): the rim fit (`profile::rim_end`)
/// asks which circles' images stay inside the silhouette, and the occluder's edge, inside the
/// true rim's image, let only narrow circles farther out through, the end millimetres long
/// (7.4 and 8.8 mm on the fit seeds 5300 and 5100). With the depth, outline where something
/// nearer lies just outside does not bound the rim (`profile::rim_end_seen`). Here the can of
/// `tilted_can` (its top facing away at 37°) has a notch cut in its top's outline, a disc of
/// 10 px about the image of the top rim's lowest point (away from the tip) covered by a surface
/// 0.55 m away: without the depth the rim fit puts the top more than
/// 3 mm out (+5.4 mm), with it within 1 mm of where the whole can's reads (+1.1 against
/// +1.8 mm: the true rim's image crosses the polygon by a fraction of a pixel, "A face the camera
/// sees" in the README), exact and D415-noisy depth.
#[test]
fn an_away_end_whose_outline_an_occluder_cuts_keeps_its_rim() {
    use girth::measure::{mask, profile, skeleton};
    let (can, h) = tilted_can();
    let cam = standard_camera();
    let rd = render(&can, &cam, 1280, 720, Some(BACKGROUND_M));
    let opts = MeasureOptions::default();
    // The top's tip: the silhouette's end nearer the top's image.
    let top = cam
        .project(&(can.base + can.axis.into_inner() * h))
        .unwrap();
    let whole = measure(&rd.mask, &rd.depth, &cam, &opts).unwrap();
    let tip = whole
        .ends
        .iter()
        .map(|e| e.tip_px)
        .min_by(|a, b| {
            let d = |p: &[f64; 2]| (p[0] - top.x).hypot(p[1] - top.y);
            d(a).total_cmp(&d(b))
        })
        .unwrap();
    // A disc of 10 px about the image of the top rim's lowest point: a notch in the outline
    // of the top, away from its tip.
    let (e1, e2) = {
        let a = can.axis.into_inner();
        let e1 = a.cross(&Vector3::x()).normalize();
        (e1, a.cross(&e1))
    };
    let c = can.base + can.axis.into_inner() * h;
    let low = (0..360)
        .filter_map(|k| {
            let g = f64::from(k).to_radians();
            cam.project(&(c + (e1 * g.cos() + e2 * g.sin()) * 0.025))
        })
        .max_by(|a, b| a.y.total_cmp(&b.y))
        .unwrap();
    let from_tip = (low.x - tip[0]).hypot(low.y - tip[1]);
    assert!(
        from_tip > 20.0,
        "the notch is {from_tip:.1} px from the tip"
    );
    let (mut m, mut depth0) = (rd.mask.clone(), rd.depth.clone());
    let mut covered = 0usize;
    for y in 0..m.height() {
        for x in 0..m.width() {
            if (f64::from(x) - low.x).hypot(f64::from(y) - low.y) <= 10.0 {
                covered += usize::from(m.get_pixel(x, y).0[0] != 0);
                m.put_pixel(x, y, Luma([0]));
                depth0.set(x, y, 0.55);
            }
        }
    }
    assert!(covered > 100, "the occluder covers {covered} px of the can");
    let axial = |e: [f64; 3]| (Vector3::from(e) - can.base.coords).dot(&can.axis);
    let top_of_ends = |p: &Profile| {
        p.ends
            .iter()
            .map(|e| axial(e.point_m) - h)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let e_whole = top_of_ends(&whole);
    // The whole can's top as the rim fit against the polygon puts it (`measure` tests the rims
    // against the pixels outside the mask as given: `profile::rim_end_given`).
    let e_whole_polygon = {
        let clean = mask::clean(&rd.mask, opts.min_area_px).unwrap();
        let tips = profile::tip_rays(&clean, &whole.skeleton_px, opts.window, &cam);
        let s =
            profile::summarise_seen(&whole.segments, tips, Some((&clean, &cam)), Some(&rd.depth))
                .unwrap();
        s.end_points_m
            .iter()
            .map(|&e| axial(e) - h)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    for noise in [None, Some(67)] {
        let depth = match noise {
            Some(seed) => DepthNoise::d415().apply(&depth0, seed),
            None => depth0.clone(),
        };
        let clean = mask::clean(&m, opts.min_area_px).unwrap();
        let g = skeleton::general_axes(&clean).unwrap();
        let skel = skeleton::general_along(&clean, g.centre, g.axis).unwrap();
        let zone = 0.5 * skeleton::max_inscribed_diameter_px(&clean);
        let mut segs = profile::segments(&clean, &skel, &depth, &cam, &opts, zone);
        profile::end_faces(&mut segs);
        profile::refit_along_axis(&mut segs, &cam);
        let tips = profile::tip_rays(&clean, &skel, opts.window, &cam);
        let rim = profile::summarise_with(&segs, tips, Some((&clean, &cam))).unwrap();
        let seen =
            profile::summarise_seen(&segs, tips, Some((&clean, &cam)), Some(&depth)).unwrap();
        // The top's end: the one farther along the axis.
        let top_of = |s: &profile::Summary| {
            s.end_points_m
                .iter()
                .map(|&e| axial(e) - h)
                .fold(f64::NEG_INFINITY, f64::max)
        };
        let (e_rim, e_seen) = (top_of(&rim), top_of(&seen));
        let p = measure(&m, &depth, &cam, &opts).unwrap();
        let top_measured = top_of_ends(&p);
        eprintln!(
            "can's top, a notch in its outline {noise:?}: rim fit without the depth {:+.2} mm, with it {:+.2} mm (without the notch {:+.2} mm); measure {:+.2} mm (without the notch {:+.2} mm), length {:+.2} %",
            1e3 * e_rim,
            1e3 * e_seen,
            1e3 * e_whole_polygon,
            1e3 * top_measured,
            1e3 * e_whole,
            100.0 * (p.length_m / h - 1.0)
        );
        assert!(
            e_rim > 0.003,
            "{noise:?}: without the depth {:+.2} mm",
            1e3 * e_rim
        );
        assert!(
            (e_seen - e_whole_polygon).abs() < 0.001 && (top_measured - e_whole).abs() < 0.001,
            "{noise:?}: with it {:+.2} mm, measure {:+.2} mm",
            1e3 * e_seen,
            1e3 * top_measured
        );
        assert!((p.length_m / h - 1.0).abs() < 0.02, "{noise:?}: length");
    }
}

/// The right end of the cylinder's larger part (the right tip, `state(p, true)`), its length,
/// the whole mask's and the larger part's, for a plate over columns `x0..x1` at depth `z_m`
/// (it replaces the cylinder's mask and depth there; the floor behind at 1 m elsewhere).
fn split_by_plate(x0: u32, x1: u32, z_m: f32, noise: Option<u64>) -> (EndState, EndState, f64) {
    let r = cylinder_case(0.0).render();
    let (mut mask, mut depth) = (r.mask.clone(), r.depth.clone());
    occlude(&mut mask, &mut depth, x0, x1, z_m);
    let p = measured(&mask, &depth, noise);
    (state(&p, false), state(&p, true), p.length_m)
}

/// A cylinder crossed by a flat plate level with its top (the plate's depth the cylinder's
/// front's, 0.585 m: no depth jump at the cut at all, and 2 mm nearer, under the jump
/// threshold): the depth says nothing, but the cylinder's own mask goes on past the plate
/// (columns 740–793 of its 486–793), so the end at the plate is occluded, and the far end seen.
/// The length is the larger part's (the flag does not change it): 700 − 486 px of the 307 px
/// for 200 mm, within 3 % (the plate's edge cuts the body, not a rim). Without the part beyond
/// (the plate over the rest of the cylinder, a flat neighbour level with its top beyond a seen
/// end in `a_seen_end_beside_a_level_plate_stays_visible`) the same cut reads visible: one depth
/// map cannot tell a plate over the end from a plate beside it.
#[test]
fn a_cylinder_crossed_by_a_level_plate_is_occluded_at_the_plate() {
    let want_m = 0.2 * (700.0 - 486.0) / (793.0 - 486.0);
    for z in [0.585_f32, 0.583] {
        for noise in [None, Some(91), Some(92)] {
            let (left, right, l) = split_by_plate(700, 740, z, noise);
            assert_eq!(
                (left, right),
                (EndState::Visible, EndState::Occluded),
                "plate at {z} m {noise:?}"
            );
            assert!(
                (l / want_m - 1.0).abs() < 0.03,
                "plate at {z} m {noise:?}: {l} m for {want_m} m"
            );
        }
    }
}

/// The same plate, covering the cylinder from column 700 to past its end (nothing of it seen
/// beyond): no part of the mask goes on, the depth jump is nil, so the end reads `visible`,
/// the same as a seen end beside a level plate (`a_seen_end_beside_a_level_plate_stays_visible`):
/// the mask alone flags only what it shows.
#[test]
fn a_cylinder_under_a_level_plate_with_nothing_beyond_is_not_flagged_by_the_mask() {
    for noise in [None, Some(93)] {
        let (left, right, _) = split_by_plate(700, 900, 0.585, noise);
        assert_eq!(
            (left, right),
            (EndState::Visible, EndState::Visible),
            "{noise:?}"
        );
    }
}

/// A whole cylinder whose right end touches a flat neighbour level with its top (a plate at the
/// cylinder's front depth from 1 px past its tip, column 797, to 900): both ends seen, and a
/// small separate piece of mask beside the cylinder (not ahead of either end: 30 px above its
/// top edge, 40 px², as a segmenter's stray blob) does not flag either.
#[test]
fn a_seen_end_beside_a_level_plate_stays_visible() {
    let r = cylinder_case(0.0).render();
    let (mut mask, mut depth) = (r.mask.clone(), r.depth.clone());
    for y in 0..mask.height() {
        for x in 797..900 {
            if mask.get_pixel(x, y).0[0] == 0 {
                depth.set(x, y, 0.585);
            }
        }
    }
    let top = (0..mask.height())
        .find(|&y| mask.get_pixel(640, y).0[0] != 0)
        .unwrap();
    for y in top - 38..top - 30 {
        for x in 600..605 {
            mask.put_pixel(x, y, Luma([255]));
            depth.set(x, y, 0.585);
        }
    }
    for noise in [None, Some(94), Some(95)] {
        let p = measured(&mask, &depth, noise);
        assert!(
            p.ends.iter().all(|e| e.state == EndState::Visible),
            "{noise:?}: {:?}",
            p.ends
        );
        assert!((p.length_m / 0.2 - 1.0).abs() < 0.02, "{}", p.length_m);
    }
}

/// A box leaning over an end: its face towards the cylinder is the plane `x = 0.1 m`, seen 10°
/// from the view like the touching wall's (`add_wall`), but held up from elsewhere: it runs
/// from 40 mm above the cylinder's front (`z = 0.545 m`) up to `z = 0.435 m`, with a 10 mm flat
/// top. A 240 mm cylinder (x −0.1..0.14 m at 0.6 m) runs on under it: the face hides it from
/// `x ≈ 0.107 m`, the top beyond. The face rises along the view as a wall's does, but it
/// starts 40 mm above the cylinder's front, where a wall the end touched would meet it
/// ([`girth::measure::ends::Crossing::side_rising`]): the end is `occluded` (before this
/// check, `visible`), the other end seen, and the length is the part seen (x −0.1 m to the
/// face's edge, 0.107–0.110 m over the cylinder's front and sides), a lower bound.
#[test]
fn an_end_under_a_raised_face_along_the_view_is_occluded() {
    let cyl = Cylinder {
        centre: Point3::new(0.02, 0.0, 0.6),
        axis: nalgebra::Unit::new_normalize(Vector3::x()),
        radius_m: 0.015,
        length_m: 0.24,
    };
    let camera = standard_camera();
    let r = render(&cyl, &camera, 1280, 720, Some(BACKGROUND_M));
    let (mut mask, mut depth) = (r.mask.clone(), r.depth.clone());
    let (face_x, bottom, top, thick) = (0.1_f64, 0.545_f64, 0.435_f64, 0.01_f64);
    for y in 0..mask.height() {
        for x in 0..mask.width() {
            let ray = camera
                .ray(nalgebra::Point2::new(f64::from(x), f64::from(y)))
                .unwrap();
            let a = ray.x / ray.z;
            let mut best = f64::INFINITY;
            if a > 0.0 && (top..=bottom).contains(&(face_x / a)) {
                best = face_x / a;
            }
            if (face_x..=face_x + thick).contains(&(a * top)) {
                best = best.min(top);
            }
            let current = depth
                .get(i64::from(x), i64::from(y))
                .map_or(f64::INFINITY, f64::from);
            if best < current {
                depth.set(x, y, best as f32);
                mask.put_pixel(x, y, Luma([0]));
            }
        }
    }
    for noise in [None, Some(81), Some(82)] {
        let p = measured(&mask, &depth, noise);
        assert_eq!(
            (state(&p, true), state(&p, false)),
            (EndState::Occluded, EndState::Visible),
            "{noise:?}: {:?}",
            p.ends
        );
        assert!(p.length_is_lower_bound());
        // The part seen: 0.2073 m to the face's edge over the front (0.1 m × 0.585 / 0.545),
        // up to 0.210 m over the sides; read 0.2073 m exact and noisy.
        assert!(
            (0.2023..0.215).contains(&p.length_m),
            "{noise:?}: length {:.4} m",
            p.length_m
        );
    }
}

/// An end with no depth on both sides of its tip. A plate 40 mm in front of the cylinder's front
/// covers its right 33 px and beyond (columns 760..900); the stereo partner, 55 mm to the right,
/// sees neither the plate's first 10 columns (its flank) nor the cylinder's pixels within
/// `f b (1/0.545 − 1/0.585)` = 6.3 px left of it, so no line has depth 2–5 px outside the tip.
/// Left of the cylinder the background at 1 m lies in the cylinder's own shadow over
/// `f b (1/0.585 − 1/1)` = 36 px of every row. A band without depth beyond a tip that runs
/// towards `+x` is a nearer surface's shadow, and the solid could go on under the plate: the
/// right end is `occluded`. Beyond the left tip, running towards `−x`, it is the object's own
/// shadow and says nothing: that end stays `visible`, although nothing within the
/// continuation's reach (10 mm, 15 px) shows depth either.
#[test]
fn an_end_without_depth_beyond_it_is_occluded_only_away_from_its_own_shadow() {
    let r = cylinder_case(0.0).render();
    let (f, b) = (920.0_f64, 0.055_f64);
    let (mut mask, mut depth) = (r.mask.clone(), r.depth.clone());
    let plate = 0.545_f32;
    // The cylinder's own shadow on the background, left of its leftmost pixel in each row.
    for y in 0..mask.height() {
        let Some(x_l) = (0..mask.width()).find(|&x| mask.get_pixel(x, y).0[0] != 0) else {
            continue;
        };
        let z = f64::from(depth.get(i64::from(x_l), i64::from(y)).unwrap());
        let band = (f * b * (1.0 / z - 1.0 / BACKGROUND_M)).ceil() as u32;
        for x in x_l.saturating_sub(band)..x_l {
            depth.set(x, y, 0.0);
        }
    }
    occlude(&mut mask, &mut depth, 760, 900, plate);
    for y in 0..mask.height() {
        for x in 760..770 {
            depth.set(x, y, 0.0);
        }
    }
    stereo_shadow(&mask, &mut depth, 740, 760, plate, f, b);
    for noise in [None, Some(83), Some(84)] {
        let p = measured(&mask, &depth, noise);
        assert_eq!(
            (state(&p, true), state(&p, false)),
            (EndState::Occluded, EndState::Visible),
            "{noise:?}: {:?}",
            p.ends
        );
        assert!(p.length_is_lower_bound());
    }
}

/// Covers the pixels past the line through `p` (px) whose normal is `n` (the side `n` points
/// to) with an occluder at depth `z_m`: an occluder's edge across the object slantwise.
fn occlude_slant(mask: &mut Mask, depth: &mut DepthMap, p: [f64; 2], n: [f64; 2], z_m: f32) {
    for y in 0..mask.height() {
        for x in 0..mask.width() {
            if (f64::from(x) - p[0]) * n[0] + (f64::from(y) - p[1]) * n[1] > 0.0 {
                mask.put_pixel(x, y, Luma([0]));
                depth.set(x, y, z_m);
            }
        }
    }
}

/// The fit seeds' segments over 3 % wide next to a camera-facing end (fit 5100-5400: 4 of 949,
/// worst +6.4 %) were none of them an end face: each was a section of a partly hidden object
/// whose occluder cut its mask slantwise, so that the axis through the sections' centres lay
/// 10-25° off the body's and every section was cut obliquely. A Ø64 × 177 mm cylinder (a spray
/// can) at 0.6 m, its axis turned 35° out of the image plane so that its near end faces the
/// camera, an occluder 100 mm nearer over its far half, its edge at 40-50° across the axis in
/// the image: the sections next to the facing end within 3 % of the true 64 mm, exact and
/// D415-noisy depth (the depth's normals give the axis: `profile::depth_axis`).
#[test]
fn sections_next_to_a_facing_end_of_a_slantwise_cut_cylinder_read_within_3_percent() {
    let cam = standard_camera();
    let (r, l) = (0.032, 0.177);
    for (tilt, cut_deg) in [(35.0_f64, 40.0_f64), (35.0, -50.0), (30.0, 45.0)] {
        let (s, c) = tilt.to_radians().sin_cos();
        let axis = nalgebra::Unit::new_normalize(Vector3::new(c, 0.15, s));
        let centre = Point3::new(0.0, 0.0, 0.6);
        let can = Cylinder {
            centre,
            axis,
            radius_m: r,
            length_m: l,
        };
        let rd = render(&can, &cam, 1280, 720, Some(BACKGROUND_M));
        let (mut mask, mut depth) = (rd.mask.clone(), rd.depth.clone());
        // The edge through the centre's image, at `cut_deg` to the axis's image, hiding the far
        // (+axis) half.
        let pc = cam.project(&centre).unwrap();
        let pf = cam.project(&(centre + axis.into_inner() * 0.05)).unwrap();
        let d = (pf - pc).normalize();
        let (sn, cs) = cut_deg.to_radians().sin_cos();
        // The edge's direction is the axis's image turned by cut_deg; its normal towards +axis.
        let e = [d.x * cs - d.y * sn, d.x * sn + d.y * cs];
        let mut n = [-e[1], e[0]];
        if n[0] * d.x + n[1] * d.y < 0.0 {
            n = [-n[0], -n[1]];
        }
        occlude_slant(&mut mask, &mut depth, [pc.x, pc.y], n, 0.5);
        // The near end (−axis) faces the camera.
        let near = centre - axis.into_inner() * (0.5 * l);
        assert!(axis.dot(&near.coords) > 0.0);
        for noise in [None, Some(81), Some(82)] {
            let p = measured(&mask, &depth, noise);
            let mut worst = 0.0_f64;
            for sg in p.segments.iter().filter(|s| s.valid) {
                let (Some(m), Some(dm)) = (sg.midpoint_m, sg.diameter_m) else {
                    continue;
                };
                let x = (Vector3::from(m) - near.coords).dot(&axis);
                if x < 2.0 * r {
                    worst = worst.max(dm / (2.0 * r) - 1.0);
                }
            }
            println!(
                "tilt {tilt}° cut {cut_deg}° {noise:?}: worst {:+.2} %",
                100.0 * worst
            );
            assert!(
                worst < 0.03,
                "tilt {tilt}° cut {cut_deg}° {noise:?}: a section next to the facing end reads {:+.1} %",
                100.0 * worst
            );
        }
    }
}

/// `profile::depth_axis`, the axis from the depth's normals alone, on a Ø64 × 177 mm cylinder
/// whose near end faces the camera (its face's normals, along the axis, dropped) and on a cup
/// (a frustum, Ø66 → Ø80 mm over 95 mm), each turned 35° out of the image plane, exact and
/// D415-noisy depth. The cylinder's lies within 2° of its axis. The cup's leans out of the image
/// plane (a cone's normals keep an angle to its axis, and only the front half is seen: on the
/// fit seeds 8-16° out, under 6° sideways), but turns less than the 8° sideways about the line
/// of sight that would refit its sections (`profile::DEPTH_AXIS_DISAGREE_DEG`).
#[test]
fn the_depth_axis_lies_on_a_cylinders_axis_and_leans_only_out_of_the_image_on_a_cup() {
    use girth::measure::profile::{DEPTH_AXIS_DISAGREE_DEG, depth_axis};
    use girth::testing::analytic::Revolution;
    let cam = standard_camera();
    let (s, c) = 35.0_f64.to_radians().sin_cos();
    let axis = nalgebra::Unit::new_normalize(Vector3::new(c, 0.15, s));
    let centre = Point3::new(0.0, 0.0, 0.6);
    let can = Cylinder {
        centre,
        axis,
        radius_m: 0.032,
        length_m: 0.177,
    };
    let cup = Revolution {
        base: centre - axis.into_inner() * 0.0475,
        axis,
        knots: vec![(0.0, 0.033), (0.095, 0.040)],
        step_m: 1e-4,
    };
    let sideways = |u: &Vector3<f64>| {
        // About the line of sight through the centre: the part across the axis in the image.
        let across = centre.coords.normalize().cross(&axis).normalize();
        u.dot(&across).abs().asin().to_degrees()
    };
    for (name, r) in [
        ("can", render(&can, &cam, 1280, 720, Some(BACKGROUND_M))),
        ("cup", render(&cup, &cam, 1280, 720, Some(BACKGROUND_M))),
    ] {
        let clean = girth::measure::mask::clean(&r.mask, 64).unwrap();
        for noise in [None, Some(91), Some(92)] {
            let depth = match noise {
                Some(seed) => DepthNoise::d415().apply(&r.depth, seed),
                None => r.depth.clone(),
            };
            let u = depth_axis(&clean, &depth, &cam, Some(&axis)).expect("an axis");
            let off = u.dot(&axis).abs().min(1.0).acos().to_degrees();
            println!(
                "{name} {noise:?}: {off:.2}° off the axis, {:.2}° sideways",
                sideways(&u)
            );
            if name == "can" {
                assert!(off < 2.0, "{name} {noise:?}: {off:.2}° off the axis");
            } else {
                assert!(
                    sideways(&u) < DEPTH_AXIS_DISAGREE_DEG,
                    "{name} {noise:?}: {:.2}° sideways",
                    sideways(&u)
                );
            }
        }
    }
}

/// An end facing away whose rim the boundary polygon cuts inside (`profile::rim_end_given`): a
/// wine bottle (the generator's profile: a 73.3 mm body whose base is chamfered to 67.3 mm over
/// 4 mm, a 28.6 mm neck; 317.7 mm long) lying at 0.47 m as fit seed 5200's `wine_bottle_7` of
/// box_6 lies (+6.3 mm at its base there), its base facing away, moved across the image in 8
/// steps of 13 mm. The polygon's chords (Ramer–Douglas–Peucker at 0.001 of a 1,500 px
/// perimeter) cut inside the base's outline, and the rim fit tested against them put the base
/// up to 6.5 mm out (at 6 of the 8 places over 2 mm); tested against the centres of the pixels
/// outside the mask as given, within 0.21 mm (asserted 0.5 mm), exact and D415-noisy depth.
#[test]
fn an_away_end_keeps_its_rim_against_the_pixels_outside_the_mask() {
    use girth::measure::{mask, profile};
    use girth::testing::analytic::Revolution;
    let h = 0.317693;
    let s = [
        0.0, 0.004, 0.184262, 0.190616, 0.19697, 0.203324, 0.209677, 0.216031, 0.222385, 0.309693,
        0.310693, h,
    ];
    let d = [
        0.067322, 0.073322, 0.073322, 0.070328, 0.062149, 0.050975, 0.039802, 0.031623, 0.028629,
        0.028629, 0.031629, 0.031629,
    ];
    let knots: Vec<(f64, f64)> = s.iter().zip(&d).map(|(&s, &d)| (s, d / 2.0)).collect();
    let cam = standard_camera();
    let opts = MeasureOptions::default();
    let (mut worst_poly, mut worst_given) = (0.0f64, 0.0f64);
    for k in -4..4 {
        let (dx, dy) = (0.011 * f64::from(k), 0.007 * f64::from(k));
        let axis = nalgebra::Unit::new_normalize(Vector3::new(-0.8065, -0.5877, -0.0647));
        let base = Point3::new(0.0971 + dx, 0.0579 + dy, 0.4702);
        let bottle = Revolution {
            base,
            axis,
            knots: knots.clone(),
            step_m: 1e-4,
        };
        let rd = render(&bottle, &cam, 1280, 720, Some(BACKGROUND_M));
        let axial = |e: [f64; 3]| (Vector3::from(e) - base.coords).dot(&axis);
        for noise in [None, Some(71)] {
            let depth = match noise {
                Some(seed) => DepthNoise::d415().apply(&rd.depth, seed),
                None => rd.depth.clone(),
            };
            let p = measure(&rd.mask, &depth, &cam, &opts).unwrap();
            let clean = mask::clean(&rd.mask, opts.min_area_px).unwrap();
            let tips = profile::tip_rays(&clean, &p.skeleton_px, opts.window, &cam);
            let segs = &p.segments;
            let poly =
                profile::summarise_seen(segs, tips, Some((&clean, &cam)), Some(&depth)).unwrap();
            let given = profile::summarise_given(
                segs,
                tips,
                Some((&clean, &cam)),
                Some(&depth),
                Some(&rd.mask),
            )
            .unwrap();
            // The base's end: the one nearer s = 0, outward error positive.
            let base_of =
                |s: &[[f64; 3]; 2]| -s.iter().map(|&e| axial(e)).fold(f64::INFINITY, f64::min);
            let (e_poly, e_given) = (base_of(&poly.end_points_m), base_of(&given.end_points_m));
            eprintln!(
                "bottle at ({dx}, {dy}) {noise:?}: base {:+.2} mm against the polygon, {:+.2} mm against the pixels, length {:+.2} %",
                1e3 * e_poly,
                1e3 * e_given,
                100.0 * (p.length_m / h - 1.0)
            );
            assert!(
                (p.length_m / h - 1.0).abs() < 0.005,
                "({dx}, {dy}) {noise:?}: length {:+.2} %",
                100.0 * (p.length_m / h - 1.0)
            );
            worst_poly = worst_poly.max(e_poly.abs());
            worst_given = worst_given.max(e_given.abs());
        }
    }
    assert!(
        worst_poly > 0.002,
        "against the polygon the base is within {:.2} mm",
        1e3 * worst_poly
    );
    assert!(
        worst_given < 0.0005,
        "against the pixels the base is {:.2} mm off",
        1e3 * worst_given
    );
}

/// A tea box (134 × 64 × 61 mm) 0.63 m away, its 134 × 61 mm face 14.5° from the view and its
/// other two seen faces 82° and 78° from it (fit 5450's `tea_box_4` of box_1): only the nearly
/// edge-on long side is found besides the largest face, and the extent along the largest
/// face's normal comes from the silhouette lifted onto that side, where a plane 0.1 mm off
/// moves the far end 0.7 mm. Rolled about the view in 15° steps: that extent within 5 % with
/// exact depth and within 7 % with D415 noise (measured worst +4.4 % and +6.4 %; with each face's
/// plane at its points' mean offset, the previous code, +5.4 % and +8.0 %).
#[test]
fn a_box_whose_side_is_seen_nearly_edge_on_keeps_its_depth_extent() {
    use girth::measure::ShapeModel;
    use nalgebra::{Isometry3, Unit, UnitQuaternion};
    let half = Vector3::new(0.067, 0.032, 0.0305);
    let centre = Vector3::new(0.03, -0.02, 0.63);
    // The direction to the camera in the box's frame: the +x, +y, +z faces seen at 77.8°,
    // 14.5° and 82.4° from the view.
    let v = Vector3::new(
        77.8f64.to_radians().cos(),
        14.5f64.to_radians().cos(),
        82.4f64.to_radians().cos(),
    )
    .normalize();
    let to_camera = -centre.normalize();
    let base = UnitQuaternion::rotation_between(&v, &to_camera).unwrap();
    let mut worst = [0.0f64; 2];
    for roll_deg in [0.0f64, 15.0, 30.0, 45.0, 60.0, 75.0] {
        let roll =
            UnitQuaternion::from_axis_angle(&Unit::new_normalize(to_camera), roll_deg.to_radians());
        let rot = roll * base;
        let b = Cuboid {
            pose: Isometry3::from_parts(centre.into(), rot),
            half,
        };
        let r = render(&b, &standard_camera(), 1280, 720, Some(BACKGROUND_M));
        for noise in [None, Some(61), Some(62)] {
            let p = measured(&r.mask, &r.depth, noise);
            assert_eq!(p.shape, ShapeModel::Box, "roll {roll_deg} {noise:?}");
            let c = p.cuboid.as_ref().unwrap();
            // The largest face is the 134 × 61 mm one: its normal along the box's y.
            let off_deg = (rot * Vector3::y())
                .dot(&c.axis(0))
                .abs()
                .min(1.0)
                .acos()
                .to_degrees();
            assert!(
                off_deg < 1.0,
                "roll {roll_deg} {noise:?}: axis 0 {off_deg}° off"
            );
            let Some(e) = c.extents_m[0] else { continue };
            let err = e / (2.0 * half.y) - 1.0;
            let (k, limit) = if noise.is_none() {
                (0, 0.05)
            } else {
                (1, 0.07)
            };
            worst[k] = worst[k].max(err.abs());
            assert!(
                err.abs() < limit,
                "roll {roll_deg} {noise:?}: extent {:.1} mm against {:.1} mm",
                1e3 * e,
                2e3 * half.y
            );
        }
    }
    eprintln!(
        "edge-on side: worst {:.2} % exact, {:.2} % noisy",
        100.0 * worst[0],
        100.0 * worst[1]
    );
}

/// Issue 16's partly covered balls: a 67 mm ball at 0.6 m seen through a 30 mm band between
/// two bars 60–100 mm in front of it (55 % of its disk seen). Its own outline is two arcs of
/// 54° each, 35 % of the mask's outline: the previous test wanted half of it (a ball
/// 73 % visible on fit 5020, cut by the border and a neighbour, kept 42 %) and called it no
/// sphere. The depth it sees is the sphere's cap whatever hides the rest, and the arcs lie on
/// its silhouette's circle: a sphere, its diameter within 1 % (exact and D415 depth; measured
/// worst printed with `--nocapture`).
#[test]
fn a_ball_seen_between_two_bars_is_a_sphere() {
    use girth::measure::ShapeModel;
    let cam = standard_camera();
    let centre = Point3::new(0.0, 0.0, 0.6);
    let ball = Ball { centre, r: 0.0335 };
    let r = render(&ball, &cam, 1280, 720, Some(BACKGROUND_M));
    let (mut mask, mut depth) = (r.mask.clone(), r.depth.clone());
    add_box(&mut mask, &mut depth, [-0.1, 0.01, 0.5], [0.1, 0.2, 0.54]);
    add_box(&mut mask, &mut depth, [-0.1, -0.2, 0.5], [0.1, -0.02, 0.54]);
    for noise in [None, Some(47), Some(48)] {
        let d = match noise {
            Some(s) => DepthNoise::d415().apply(&depth, s),
            None => depth.clone(),
        };
        let clean = girth::measure::mask::clean(&mask, 64).unwrap();
        let why = girth::measure::sphere::diagnose(&clean, &d, &cam);
        eprintln!("ball between bars {noise:?}: {why:?}");
        let p = measure(&mask, &d, &cam, &MeasureOptions::default()).unwrap();
        assert_eq!(p.shape, ShapeModel::Sphere, "{noise:?}: {why:?}");
        let e = p.diameters_m[0] / 0.067 - 1.0;
        assert!(e.abs() < 0.01, "{noise:?}: diameter {:+.2} %", 100.0 * e);
    }
}

/// A ball with a wedge cut out along the view: rays whose direction from the ball's centre
/// line lies within `half_angle` of `+x` (about the line) pass it by.
struct CutBall {
    ball: Ball,
    half_angle: f64,
}

impl girth::testing::analytic::Shape for CutBall {
    fn intersect(&self, dir: &Vector3<f64>) -> Option<f64> {
        let c = self.ball.centre.coords;
        let t = self.ball.intersect(dir)?;
        let q = dir * t - c;
        // The point's angle about the centre line (nearly the view's z), from +x.
        (q.y.atan2(q.x).abs() > self.half_angle).then_some(t)
    }
    fn surface_samples(&self) -> Vec<Point3<f64>> {
        self.ball.surface_samples()
    }
    fn truth(&self) -> girth::testing::analytic::Truth {
        self.ball.truth()
    }
}

/// Inside a ball's silhouette the camera sees the ball or what hides it, never what lies
/// behind it (the test that keeps a banana's outer side, a half circle once the outline rule
/// judged the arc, from being a ball: on the fit seeds 5020-5920, 21 bananas called spheres
/// without it, none with it). A 67 mm ball at 0.6 m with a 60° wedge cut out along the view:
/// its outline is five sixths of the ball's circle and the wedge's two sides, its depth the
/// ball's cap, but the floor 400 mm behind it shows through the wedge, a sixth of the disk: no
/// sphere. The previous test called it one.
#[test]
fn a_ball_showing_the_floor_through_a_cut_wedge_is_no_sphere() {
    use girth::measure::ShapeModel;
    use girth::measure::sphere::NotSphere;
    let cam = standard_camera();
    let cut = CutBall {
        ball: Ball {
            centre: Point3::new(0.0, 0.0, 0.6),
            r: 0.0335,
        },
        half_angle: 30f64.to_radians(),
    };
    let r = render(&cut, &cam, 1280, 720, Some(BACKGROUND_M));
    for noise in [None, Some(49)] {
        let d = match noise {
            Some(s) => DepthNoise::d415().apply(&r.depth, s),
            None => r.depth.clone(),
        };
        let clean = girth::measure::mask::clean(&r.mask, 64).unwrap();
        let why = girth::measure::sphere::diagnose(&clean, &d, &cam);
        eprintln!("cut ball {noise:?}: {why:?}");
        assert!(
            matches!(why, Err(NotSphere::Disk { .. })),
            "{noise:?}: {why:?}"
        );
        let p = measure(&r.mask, &d, &cam, &MeasureOptions::default()).unwrap();
        assert_ne!(p.shape, ShapeModel::Sphere, "{noise:?}");
    }
}
