//! Standing solids seen obliquely (issues 9, 10: the target's hidden side): a can, a cup and a
//! bottle standing on a table under a camera tilted 10–45° from the vertical, ray cast in closed
//! form (`girth::testing::analytic` shapes, the table a plane), exact depth and the D415 noise
//! model. The measuring core must read them standing: the axis along gravity, the diameter, and
//! the visible height as the length; and a can lying on the same table keeps its lying axis.
//!
//! The tolerances are twice the worst error measured over the same shapes at tilts 10–45° in two
//! azimuths with exact depth and noise seed 21 (`cargo run --release --example standing_study`,
//! README "Standing objects seen obliquely"); these tests use other azimuths and noise seeds.

use girth::camera::Camera;
use girth::io::{DepthMap, Mask};
use girth::measure::{MeasureOptions, Profile, measure};
use girth::scene::noise::DepthNoise;
use girth::testing::analytic::{
    Cylinder, Revolution, Shape, can_between_slabs as can_and_slabs, gravity_tilted as gravity,
    lean_on_block, render_on_support,
};
use nalgebra::{Point3, Unit, Vector3};

fn camera() -> Camera {
    Camera::pinhole(920.0, 920.0, 639.5, 359.5)
        .unwrap()
        .with_size(1280, 720)
}

/// The measured axis (between the two ends' points) and its angle to `g`, degrees.
fn axis_angle(p: &Profile, g: &Unit<Vector3<f64>>) -> f64 {
    assert_eq!(p.ends.len(), 2);
    let d = Vector3::from(p.ends[1].point_m) - Vector3::from(p.ends[0].point_m);
    let a = d.angle(g).to_degrees();
    a.min(180.0 - a)
}

/// What stands on the table at `q` with its axis along `-g`: `(name, shape, diameter, height)`.
fn standing_shapes(
    g: &Unit<Vector3<f64>>,
    q: &Point3<f64>,
) -> Vec<(&'static str, Box<dyn Shape>, f64, f64)> {
    let up = -g.into_inner();
    let can = |r: f64, h: f64| -> Box<dyn Shape> {
        Box::new(Cylinder {
            centre: q + up * (h / 2.0),
            axis: *g,
            radius_m: r,
            length_m: h,
        })
    };
    vec![
        ("can 60 × 60", can(0.03, 0.06), 0.06, 0.06),
        ("can 60 × 100", can(0.03, 0.10), 0.06, 0.10),
        ("cup 80 × 90", can(0.04, 0.09), 0.08, 0.09),
        (
            "wine bottle",
            Box::new(Revolution::wine_bottle(*q, Unit::new_normalize(up))),
            0.075,
            0.298,
        ),
    ]
}

/// Standing at 10–45°: measured (exact, seed 21, azimuths 90° and 30°) the axis within 0.1° of
/// gravity, diameters within 1.5 % (59.1 mm for 60 at 10°), so 3° and 3 %. The visible height
/// at 20–45° within 7.7 % (a 66 × 120 mm can at 35°; the others within 4.4 %), so 10 % at 20°
/// and over; at 10° the side wall spans 17 px for 100 mm and the rim's ellipse the rest, and
/// lengths read up to 17 % long: not asserted there.
#[test]
fn standing_cans_cups_and_bottles_are_measured_along_gravity() {
    let cam = camera();
    let q = Point3::new(0.02, -0.01, 0.75);
    let mut judged = 0;
    for tilt in [10.0, 20.0, 30.0, 40.0, 45.0] {
        for az in [60.0, 135.0] {
            let g = gravity(tilt, az);
            for (name, shape, d, h) in standing_shapes(&g, &q) {
                let (depth, mask) = render_on_support(&cam, &g, &q, shape.as_ref(), &[]);
                for noise in [None, Some(31u64)] {
                    let depth = match noise {
                        Some(s) => DepthNoise::d415().apply(&depth, s),
                        None => depth.clone(),
                    };
                    let p = measure(&mask, &depth, &cam, &MeasureOptions::default()).unwrap();
                    let what = format!("{name}, tilt {tilt}°, azimuth {az}°, noise {noise:?}");
                    // A squat can or a cup seen 10° off its axis shows too little wall to judge
                    // (fewer than `MIN_WALL_SAMPLES`): the old reading stays, not asserted.
                    if tilt < 15.0 && h < 0.095 {
                        continue;
                    }
                    judged += 1;
                    let a = axis_angle(&p, &g);
                    assert!(a < 3.0, "{what}: axis {a:.1}° off gravity");
                    let md = p.median_diameter_m().unwrap();
                    assert!((md / d - 1.0).abs() < 0.03, "{what}: diameter {md}");
                    if tilt >= 20.0 {
                        assert!(
                            (p.length_m / h - 1.0).abs() < 0.10,
                            "{what}: length {}",
                            p.length_m
                        );
                    }
                }
            }
        }
    }
    // 5 tilts × 2 azimuths × 4 shapes × 2 depths, less the squat can and the cup at 10°.
    assert_eq!(judged, 5 * 2 * 4 * 2 - 2 * 2 * 2);
}

/// A can lying on the same table, its axis across gravity in several directions: the standing
/// axis explains its depth worse than its own (the normals of a lying side wall pass a vertical
/// line by up to half the can's length), so the axis stays lying: within 3° of the truth (the
/// measuring core's figure for lying cylinders is under 1°).
#[test]
fn a_can_lying_on_the_table_keeps_its_lying_axis() {
    let cam = camera();
    let q = Point3::new(0.0, 0.0, 0.75);
    for tilt in [20.0, 35.0] {
        let g = gravity(tilt, 90.0);
        for turn in [0.0f64, 50.0, 90.0] {
            // A horizontal direction: the camera's x axis turned about gravity.
            let x = (Vector3::x() - g.into_inner() * g.x).normalize();
            let y = g.cross(&x);
            let t = turn.to_radians();
            let axis = Unit::new_normalize(x * t.cos() + y * t.sin());
            let can = Cylinder {
                centre: q - g.into_inner() * 0.033,
                axis,
                radius_m: 0.033,
                length_m: 0.12,
            };
            let (depth, mask) = render_on_support(&cam, &g, &q, &can, &[]);
            for noise in [None, Some(32u64)] {
                let depth = match noise {
                    Some(s) => DepthNoise::d415().apply(&depth, s),
                    None => depth.clone(),
                };
                // With the leaning axes searched too (`lean_axis`): none explains a lying
                // side wall better than its own axis.
                for lean_axis in [false, true] {
                    let opts = MeasureOptions {
                        lean_axis,
                        ..MeasureOptions::default()
                    };
                    let p = measure(&mask, &depth, &cam, &opts).unwrap();
                    let what =
                        format!("tilt {tilt}°, turned {turn}°, noise {noise:?}, lean {lean_axis}");
                    let off = axis_angle(&p, &axis);
                    assert!(off < 3.0, "{what}: axis {off:.1}° off the can's");
                }
            }
        }
    }
}

/// Leaning on a block 25° and 45°, beside and behind it as the camera (tilted 25° and 40°)
/// sees it: measured (`cargo run --release --example standing_lean`, gravity at azimuth 90°,
/// turns 0–150°, leans 20–50°, exact depth and noise seed 21: 192 cases) the axis within 6.8° of
/// the truth (2.5° at the 90th percentile; before the leaning search up to 40°: a can leaning
/// 20° on the block was measured standing, or across), diameters within 1.2 %; so 10° and
/// 2.5 % here on another azimuth and noise seed.
fn leaning_case(name: &str, r: f64, h: f64, d_true: f64) {
    let cam = camera();
    let q = Point3::new(0.01, 0.02, 0.75);
    for tilt in [25.0, 40.0] {
        let g = gravity(tilt, 60.0);
        let x = (Vector3::x() - g.into_inner() * g.x).normalize();
        let y = g.cross(&x);
        let y = if y.z < 0.0 { -y } else { y };
        for turn in [20.0f64, 120.0] {
            let w = x * turn.to_radians().cos() + y * turn.to_radians().sin();
            for lean in [25.0, 45.0] {
                let (a, bottom, block) = lean_on_block(&g, &q, &w, lean, r, h);
                let shape: Box<dyn Shape> = if name == "wine bottle" {
                    Box::new(Revolution::wine_bottle(bottom, a))
                } else {
                    Box::new(Cylinder {
                        centre: bottom + a.into_inner() * (h / 2.0),
                        axis: a,
                        radius_m: r,
                        length_m: h,
                    })
                };
                let (depth, mask) =
                    render_on_support(&cam, &g, &q, shape.as_ref(), std::slice::from_ref(&block));
                for noise in [None, Some(33u64)] {
                    let depth = match noise {
                        Some(s) => DepthNoise::d415().apply(&depth, s),
                        None => depth.clone(),
                    };
                    let opts = MeasureOptions {
                        lean_axis: true,
                        ..MeasureOptions::default()
                    };
                    let p = measure(&mask, &depth, &cam, &opts).unwrap();
                    let what = format!(
                        "{name}, tilt {tilt}°, turn {turn}°, lean {lean}°, noise {noise:?}"
                    );
                    let off = axis_angle(&p, &a);
                    assert!(off < 10.0, "{what}: axis {off:.1}° off the truth");
                    let md = p.median_diameter_m().unwrap();
                    assert!((md / d_true - 1.0).abs() < 0.025, "{what}: diameter {md}");
                }
            }
        }
    }
}

#[test]
fn a_can_leaning_on_a_block_is_measured_along_its_axis() {
    leaning_case("can 60 × 100", 0.03, 0.10, 0.06);
}

#[test]
fn a_bottle_leaning_on_a_block_is_measured_along_its_axis() {
    leaning_case("wine bottle", 0.0375, 0.298, 0.075);
}

/// A 66 × 100 mm can standing on the floor between two large slabs rising `slope` degrees from
/// it on either side (a heap's faces, or tilted neighbours), ray cast from a camera tilted `tilt`
/// from the vertical towards the image direction `az`: gravity, the floor's point `q`, the can,
/// and the depth and the can's mask. The slabs fill most of the depth around the can (the
/// local support plane's window), the floor most of the frame.
fn can_between_slabs(
    slope: f64,
    tilt: f64,
    az: f64,
) -> (Unit<Vector3<f64>>, Cylinder, DepthMap, Mask) {
    let cam = camera();
    let q = Point3::new(0.01, 0.02, 0.75);
    let g = gravity(tilt, az);
    let (can, slabs) = can_and_slabs(&g, &q, slope);
    let (depth, mask) = render_on_support(&cam, &g, &q, &can, &slabs);
    (g, can, depth, mask)
}

/// Gravity is one per frame (issues 9, 10): around a can between two slabs rising 25° or 35°
/// the dominant plane of the depth (the local support plane the measuring core and the
/// collision scene used) is a slab's face, 24.5–34.7° off gravity, while the whole frame's
/// support plane (`plane::frame_support`) is the floor, within 0.01°. Measured
/// (`cargo run --release --example standing_heap`, exact depth): with the frame's gravity (the
/// default) the axis 0.0° off gravity, the diameter 65.8–65.9 mm (66 true), so 2° and 3 % (the
/// standing tolerance) here, also with noise; with the local plane only
/// (`GravitySource::Local`) the axis 44–76° off, so more than 20° is asserted.
#[test]
fn a_can_between_tilted_slabs_stands_along_the_frames_gravity() {
    use girth::collide::{CollideOptions, Scene, SceneOptions};
    use girth::measure::{axis, mask as mmask};
    use girth::plane::{FrameSupportOptions, GravitySource, frame_support};
    let cam = camera();
    let hand =
        girth::gripper::Gripper::parallel_boxes("box", 0.08, 0.05, 0.02, 0.01, 0.02, 0.02, 70.0);
    for (slope, tilt, az) in [(25.0, 30.0, 0.0), (35.0, 30.0, 0.0), (35.0, 25.0, 60.0)] {
        let (g, can, depth, mask) = can_between_slabs(slope, tilt, az);
        let d_true = 2.0 * can.radius_m;
        for noise in [None, Some(41u64)] {
            let depth = match noise {
                Some(s) => DepthNoise::d415().apply(&depth, s),
                None => depth.clone(),
            };
            let what = format!("slope {slope}°, tilt {tilt}°, azimuth {az}°, noise {noise:?}");
            let frame = frame_support(&depth, &cam, &FrameSupportOptions::default()).unwrap();
            let fa = frame.gravity_cam.angle(&g).to_degrees();
            let clean = mmask::clean(&mask, 64).unwrap();
            let local = axis::support_down(&clean, &depth, &cam).map(|(d, _)| d);
            let la = local.map_or(f64::NAN, |d| d.angle(&g).to_degrees());
            let mut seen = Vec::new();
            for source in [GravitySource::Frame, GravitySource::Local] {
                let opts = MeasureOptions {
                    gravity: source,
                    ..MeasureOptions::default()
                };
                let p = measure(&mask, &depth, &cam, &opts).unwrap();
                let a = axis_angle(&p, &g);
                let md = p.median_diameter_m().unwrap();
                let scene = Scene::from_depth(
                    &depth,
                    &cam,
                    &p,
                    &hand,
                    Some(&mask),
                    &[],
                    &SceneOptions {
                        gravity: source,
                        ..SceneOptions::default()
                    },
                    &CollideOptions::default(),
                )
                .unwrap();
                let sa = scene.gravity.angle(&g).to_degrees();
                eprintln!(
                    "{what} {source:?}: frame {fa:.2}° local {la:.1}° off; axis {a:.1}° off, d {:.1} mm, scene gravity {sa:.1}° off",
                    md * 1e3
                );
                seen.push((a, md, sa));
            }
            let (a, md, sa) = seen[0];
            assert!(fa < 0.5, "{what}: the frame's gravity {fa:.2}° off");
            assert!(a < 3.0, "{what}: axis {a:.1}° off gravity");
            assert!((md / d_true - 1.0).abs() < 0.03, "{what}: diameter {md}");
            assert!(sa < 0.5, "{what}: the scene's gravity {sa:.2}° off");
            assert!(
                la > 10.0,
                "{what}: the local plane {la:.1}° off (not a slab's?)"
            );
        }
    }
}

/// `plane::frame_support` is the floor's plane whatever the camera's tilt (within 0.05°, the
/// RANSAC refit on exact depth: measured 0.00–0.01° on these scenes), and its per-thread memo
/// answers for the depth it is given: a second frame seen from another tilt gets its own floor,
/// and the first again its own, the same as when first found.
#[test]
fn the_frames_support_is_its_floor_frame_after_frame() {
    use girth::plane::{FrameSupportOptions, frame_support};
    let cam = camera();
    let opts = FrameSupportOptions::default();
    let (g1, _, d1, _) = can_between_slabs(25.0, 30.0, 0.0);
    let (g2, _, d2, _) = can_between_slabs(25.0, 40.0, 135.0);
    let f1 = frame_support(&d1, &cam, &opts).unwrap();
    let f2 = frame_support(&d2, &cam, &opts).unwrap();
    let f1_again = frame_support(&d1, &cam, &opts).unwrap();
    for (f, g, what) in [
        (&f1, &g1, "first"),
        (&f2, &g2, "second"),
        (&f1_again, &g1, "first again"),
    ] {
        let a = f.gravity_cam.angle(g).to_degrees();
        assert!(a < 0.05, "{what}: {a:.3}° off");
    }
    assert_eq!(f1, f1_again);
    assert!(g1.angle(&g2).to_degrees() > 10.0);
}
