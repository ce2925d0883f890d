//! The measuring core against analytic ground truth (issue 2, "How it is checked").
//!
//! Shapes are ray cast exactly through a 1280×720 camera (`fx = fy = 920` unless stated) by
//! `girth::testing::analytic`; "noisy" adds the D415 model (σ = 0.004 z², a 2 px band of missing
//! depth at every silhouette).

use girth::camera::Camera;
use girth::measure::{MeasureError, MeasureOptions, ModeChoice, Profile, measure, section};
use girth::scene::noise::DepthNoise;
use girth::testing::analytic::{
    Case, Rendered, bottle_case, curved_rod_case, cylinder_case, cylinder_off_axis_case,
};
use girth::{DepthMap, SkeletonMode};
use image::{GrayImage, Luma};
use nalgebra::{Point2, Vector3};

fn rel(measured: f64, truth: f64) -> f64 {
    (measured / truth - 1.0).abs()
}

/// Exact depth, then the D415 noise model with seeds 21–25. The tolerances below are set from
/// the accuracy measured with other seeds (exact depth and seeds 1–20, README's "Accuracy" table,
/// `cargo run --release --example measure_accuracy`): twice the worst error there, and not under
/// 0.2 % (0.06 mm on 30 mm, a tenth of a pixel at 0.6 m), unless a test says otherwise.
const NOISE: [Option<u64>; 6] = [None, Some(21), Some(22), Some(23), Some(24), Some(25)];

fn run(
    case: &Case,
    r: &Rendered,
    noise: Option<u64>,
    mode: ModeChoice,
    section_correction: bool,
) -> Profile {
    let depth = match noise {
        Some(seed) => DepthNoise::d415().apply(&r.depth, seed),
        None => r.depth.clone(),
    };
    let opts = MeasureOptions {
        mode,
        section_correction,
        ..Default::default()
    };
    measure(&r.mask, &depth, &case.camera, &opts).unwrap()
}

/// The cylinder at 30° (rod mode): measured worst errors 0.03 % diameter, 0.07 % length,
/// 0.10 % volume, so 0.2 % each.
#[test]
fn cylinder_at_30_degrees_exact_and_noisy() {
    let case = cylinder_case(30.0);
    let r = case.render();
    let t = &r.truth;
    for noise in NOISE {
        let p = run(&case, &r, noise, ModeChoice::Auto, true);
        assert_eq!(
            p.mode,
            SkeletonMode::Rod,
            "auto picks rod for a 30 × 200 mm cylinder"
        );
        let d = p.median_diameter_m().unwrap();
        assert!(
            rel(d, t.median_diameter_m) <= 0.002,
            "{noise:?}: diameter {d}"
        );
        assert!(
            rel(p.length_m, t.length_m) <= 0.002,
            "{noise:?}: length {}",
            p.length_m
        );
        assert!(
            rel(p.volume_m3, t.volume_m3) <= 0.002,
            "{noise:?}: volume {}",
            p.volume_m3
        );
    }
}

/// Without the cross-section fit (the paper), the endpoints are back-projected at the front
/// depths, r nearer than the silhouette: the diameter reads about r / z = 2.5 % low and misses
/// the 1.5 % that the fit reaches.
#[test]
fn paper_geometry_reads_the_cylinder_low() {
    let case = cylinder_case(30.0);
    let r = case.render();
    let paper = run(&case, &r, None, ModeChoice::Rod, false);
    let err = paper.median_diameter_m().unwrap() / r.truth.median_diameter_m - 1.0;
    assert!(
        err < -0.015,
        "the paper's geometry should miss, error {err}"
    );
}

/// Bottle in general mode at 0.7 m: measured worst 0.05 % length, 0.16 % volume, so 0.2 % and
/// 0.32 %; the body's diameter (second segment) −0.07 %, the neck's (last but one) −0.55 %, so
/// 0.2 % and 1.1 %.
#[test]
fn wine_bottle_general_mode() {
    let case = bottle_case();
    let r = case.render();
    for noise in NOISE {
        let p = run(&case, &r, noise, ModeChoice::General, true);
        assert!(
            rel(p.length_m, r.truth.length_m) <= 0.002,
            "{noise:?}: length {}",
            p.length_m
        );
        assert!(
            rel(p.volume_m3, r.truth.volume_m3) <= 0.0032,
            "{noise:?}: volume {}",
            p.volume_m3
        );
        // The diameter profile has the body at the bottom and the neck at the top.
        let (first, last) = (p.diameters_m[1], p.diameters_m[p.diameters_m.len() - 2]);
        assert!(
            rel(first, 0.075) <= 0.002 && rel(last, 0.030) <= 0.011,
            "{first} {last}"
        );
    }
    let auto = run(&case, &r, None, ModeChoice::Auto, true);
    assert_eq!(
        auto.mode,
        SkeletonMode::General,
        "auto picks general for a bottle"
    );
}

/// 8 mm stem along an arc at 0.5 m (15 px wide): measured worst diameter −1.11 %, so 2.2 %.
#[test]
fn curved_rod_rod_mode() {
    let case = curved_rod_case();
    let r = case.render();
    for noise in NOISE {
        let p = run(&case, &r, noise, ModeChoice::Rod, true);
        let d = p.median_diameter_m().unwrap();
        assert!(
            rel(d, r.truth.median_diameter_m) <= 0.022,
            "{noise:?}: diameter {d}"
        );
        // The skeleton follows the arc: it sags 0.15 (1 − cos 60°) m = 75 mm ≈ 138 px.
        let ys: Vec<f64> = p.skeleton_px.iter().map(|q| q[1]).collect();
        let sag = ys.iter().cloned().fold(f64::MIN, f64::max) - ys[0].min(ys[ys.len() - 1]);
        assert!((sag - 138.0).abs() < 10.0, "sag {sag}");
    }
    let auto = run(&case, &r, None, ModeChoice::Auto, true);
    assert_eq!(
        auto.mode,
        SkeletonMode::Rod,
        "auto picks rod for a curved stem"
    );
}

/// The reference's "undistortion" applies the distortion polynomial forwards.
fn forward_ray(cam: &Camera, p: [f64; 2]) -> Vector3<f64> {
    let (a_d, b_d) = ((p[0] - cam.cx) / cam.fx, (p[1] - cam.cy) / cam.fy);
    let (a, b) = cam.dist.apply(a_d, b_d);
    Vector3::new(a, b, 1.0).normalize()
}

/// Ignoring the lens altogether.
fn pinhole_ray(cam: &Camera, p: [f64; 2]) -> Vector3<f64> {
    Vector3::new((p[0] - cam.cx) / cam.fx, (p[1] - cam.cy) / cam.fy, 1.0).normalize()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Far off the optical axis through a strong lens with fx ≠ fy: the inverse distortion and the
/// section fit read within 0.6 % (twice the measured worst −0.30 %); the same segments with the
/// reference's forward polynomial, or with no distortion model, miss by more than 1.5 %.
/// (`measure_projection.rs` renders this case without the library's camera code.)
#[test]
fn off_axis_through_a_distorting_lens() {
    let case = cylinder_off_axis_case();
    assert_ne!(case.camera.fx, case.camera.fy);
    let r = case.render();
    let truth = r.truth.median_diameter_m;
    for noise in NOISE {
        let p = run(&case, &r, noise, ModeChoice::Rod, true);
        let d = p.median_diameter_m().unwrap();
        assert!(rel(d, truth) <= 0.006, "{noise:?}: diameter {d}");
    }
    let p = run(&case, &r, None, ModeChoice::Rod, true);
    let cam = case.camera;
    let with = |ray: &dyn Fn(&Camera, [f64; 2]) -> Vector3<f64>| {
        median(
            p.valid_segments()
                .map(|s| {
                    let z = s.depth_m.unwrap().iter().sum::<f64>() / 2.0;
                    2.0 * section::fit_rays(&ray(&cam, s.p1), &ray(&cam, s.p2), z)
                        .unwrap()
                        .radius_m
                })
                .collect(),
        )
    };
    let correct =
        with(&|c: &Camera, q: [f64; 2]| c.ray(Point2::new(q[0], q[1])).unwrap().into_inner());
    let forward = with(&forward_ray);
    let none = with(&pinhole_ray);
    eprintln!(
        "off-axis median diameter: inverse {correct:.5}, forward {forward:.5}, none {none:.5} (truth {truth})"
    );
    // The correct rays, with the depth approximated by the endpoint medians, agree to < 1 %.
    assert!(rel(correct, truth) < 0.002, "correct {correct}");
    assert!(
        rel(forward, truth) > 0.015,
        "forward undistortion should miss: {forward}"
    );
    assert!(
        rel(none, truth) > 0.015,
        "no undistortion should miss: {none}"
    );
}

/// Endpoints are the crossing of the normal with the boundary polygon, not the last whole pixel
/// inside: for the horizontal cylinder on the optical axis, the silhouette is 2 f r / √(z² − r²)
/// = 46.01 px wide at the centre column.
#[test]
fn sub_pixel_endpoints_beat_the_last_whole_pixel() {
    let case = cylinder_case(0.0);
    let r = case.render();
    let p = run(&case, &r, None, ModeChoice::Rod, true);
    let (f, rad, z) = (920.0f64, 0.015f64, 0.6f64);
    let truth_px = 2.0 * f * rad / (z * z - rad * rad).sqrt();
    let s = p
        .valid_segments()
        .min_by(|a, b| {
            (a.skeleton_px[0] - 639.5)
                .abs()
                .total_cmp(&(b.skeleton_px[0] - 639.5).abs())
        })
        .unwrap();
    let sub = (s.p2[0] - s.p1[0]).hypot(s.p2[1] - s.p1[1]);
    // The reference: step one pixel at a time along the normal while still inside the mask.
    let n = [(s.p2[0] - s.p1[0]) / sub, (s.p2[1] - s.p1[1]) / sub];
    let inside = |t: f64| {
        let (x, y) = (s.skeleton_px[0] + n[0] * t, s.skeleton_px[1] + n[1] * t);
        r.mask.get_pixel(x.round() as u32, y.round() as u32).0[0] != 0
    };
    let last = |sign: f64| {
        let mut t = 0.0;
        while inside(sign * (t + 1.0)) {
            t += 1.0;
        }
        t
    };
    let whole = last(1.0) + last(-1.0);
    eprintln!("width px: sub-pixel {sub:.3}, last whole pixel {whole:.3}, truth {truth_px:.3}");
    assert!(
        (sub - truth_px).abs() < 0.3,
        "sub-pixel width {sub} vs {truth_px}"
    );
    assert!(
        (whole - truth_px).abs() > 0.7,
        "last-whole-pixel width {whole} vs {truth_px}"
    );
}

/// NaN (and zero) depth across part of the object: those segments are invalid, the rest still
/// measure, and nothing is NaN.
#[test]
fn missing_depth_invalidates_segments_not_sums() {
    let case = cylinder_case(0.0);
    let r = case.render();
    let mut depth = r.depth.clone();
    for y in 0..720 {
        for x in 600..680 {
            depth.set(x, y, if x % 2 == 0 { f32::NAN } else { 0.0 });
        }
    }
    let p = measure(&r.mask, &depth, &case.camera, &MeasureOptions::default()).unwrap();
    let invalid: Vec<_> = p.segments.iter().filter(|s| !s.valid).collect();
    assert!(
        invalid.len() >= 5,
        "segments over the hole are invalid: {}",
        invalid.len()
    );
    assert!(
        invalid
            .iter()
            .all(|s| s.diameter_m.is_none() && s.midpoint_m.is_none() && s.depth_m.is_none())
    );
    assert!(p.diameters_m.iter().all(|d| d.is_finite()));
    assert!(
        p.length_m.is_finite()
            && p.volume_m3.is_finite()
            && p.centroid_m.iter().all(|c| c.is_finite())
    );
    assert_eq!(p.diameters_m.len(), p.segments.len() - invalid.len());
    // The chain bridges the gap in a straight line, so the length of a straight cylinder holds.
    assert!(rel(p.length_m, 0.2) <= 0.02, "{}", p.length_m);
    let json = serde_json::to_string(&p).unwrap();
    assert!(!json.contains("NaN") && !json.contains("null,\"valid\":true"));
}

/// A horizontal and a vertical rod give the same measurements (the reference picks endpoints by
/// vertical separation and sorts by row).
#[test]
fn horizontal_and_vertical_rods_agree() {
    let measure_at = |deg: f64| {
        let case = cylinder_case(deg);
        let r = case.render();
        run(&case, &r, Some(21), ModeChoice::Auto, true)
    };
    let (h, v) = (measure_at(0.0), measure_at(90.0));
    assert_eq!((h.mode, v.mode), (SkeletonMode::Rod, SkeletonMode::Rod));
    // The pixel grid is the same up to a transpose; the noise differs, so allow 0.3 %.
    let (dh, dv) = (
        h.median_diameter_m().unwrap(),
        v.median_diameter_m().unwrap(),
    );
    assert!(rel(dh, dv) < 0.003, "{dh} vs {dv}");
    assert!(
        rel(h.length_m, v.length_m) < 0.01,
        "{} vs {}",
        h.length_m,
        v.length_m
    );
    assert!(rel(h.length_m, 0.2) < 0.02 && rel(v.length_m, 0.2) < 0.02);
    // Ordered left → right and bottom → top.
    assert!(h.skeleton_px[0][0] < h.skeleton_px.last().unwrap()[0]);
    assert!(v.skeleton_px[0][1] > v.skeleton_px.last().unwrap()[1]);
}

#[test]
fn reruns_are_bit_identical() {
    let case = curved_rod_case();
    let r = case.render();
    // Timings are not part of a profile, so two runs compare equal as they are.
    let a = run(&case, &r, Some(21), ModeChoice::Auto, true);
    let b = run(&case, &r, Some(21), ModeChoice::Auto, true);
    assert_eq!(
        serde_json::to_string(&a).unwrap(),
        serde_json::to_string(&b).unwrap()
    );
    assert_eq!(a, b);
}

#[test]
fn bad_inputs_are_typed_errors() {
    let cam = cylinder_case(0.0).camera;
    let opts = MeasureOptions::default();
    // Empty mask.
    let e = measure(
        &GrayImage::new(64, 48),
        &DepthMap::empty(64, 48),
        &cam,
        &opts,
    )
    .unwrap_err();
    assert!(matches!(e, MeasureError::EmptyMask { .. }), "{e}");
    // Sizes differ.
    let e = measure(
        &GrayImage::new(64, 48),
        &DepthMap::empty(32, 48),
        &cam,
        &opts,
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            MeasureError::SizeMismatch {
                mask_w: 64,
                depth_w: 32,
                ..
            }
        ),
        "{e}"
    );
    // An object over nothing but missing depth.
    let case = cylinder_case(0.0);
    let r = case.render();
    let e = measure(&r.mask, &DepthMap::empty(1280, 720), &case.camera, &opts).unwrap_err();
    assert!(
        matches!(e, MeasureError::NoDepth { .. }) && e.to_string().contains("depth is missing"),
        "{e}"
    );
    // Stride 0.
    let e = measure(
        &r.mask,
        &r.depth,
        &cam,
        &MeasureOptions {
            stride: 0,
            ..opts.clone()
        },
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            MeasureError::BadOption {
                field: "stride",
                ..
            }
        ),
        "{e}"
    );
    // General mode on a bent band: its centroid is off the object.
    let band = GrayImage::from_fn(300, 300, |x, y| {
        let rr = (f64::from(x) - 150.0).hypot(f64::from(y) - 150.0);
        Luma([if (90.0..110.0).contains(&rr) && y < 150 {
            255
        } else {
            0
        }])
    });
    let depth = DepthMap::from_metres(300, 300, vec![0.5; 90_000]);
    let e = measure(
        &band,
        &depth,
        &cam,
        &MeasureOptions {
            mode: ModeChoice::General,
            ..opts
        },
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            MeasureError::Skeleton {
                mode: SkeletonMode::General,
                ..
            }
        ),
        "{e}"
    );
    let e: girth::Error = e.into();
    assert!(e.to_string().contains("centroid"), "{e}");
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 12, ..Default::default() })]
    /// Any orientation in the image. A sweep of 0°–180° in 0.05° steps (exact depth) finds the
    /// worst errors at 2.71 % on the diameter (71.75°: the pixel staircase of some slopes biases
    /// the sub-pixel boundary) and 0.98 % on the length (6.95°); these random angles must stay
    /// within 3 % and 1.5 % (1.1 × and 1.5 × those worsts: the sweep samples the error curve
    /// densely). An integer-degree sweep had found only 1.02 %, and 1.5 % failed at 89.77°.
    #[test]
    fn cylinder_at_any_angle(deg in 0.0f64..180.0) {
        let case = cylinder_case(deg);
        let r = case.render();
        let p = run(&case, &r, None, ModeChoice::Auto, true);
        proptest::prop_assert_eq!(p.mode, SkeletonMode::Rod);
        let d = p.median_diameter_m().unwrap();
        proptest::prop_assert!(rel(d, 0.03) <= 0.03, "{} deg: diameter {}", deg, d);
        proptest::prop_assert!(rel(p.length_m, 0.2) <= 0.015, "{} deg: length {}", deg, p.length_m);
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 32, ..Default::default() })]
    /// Arbitrary blobs (a random ellipse plus a random second blob, random holes in the depth):
    /// `measure` returns a profile with finite numbers or a typed error, and never panics.
    #[test]
    fn never_panics_on_odd_masks(
        cx in 0.0f64..200.0, cy in 0.0f64..150.0, a in 0.5f64..90.0, b in 0.5f64..40.0, th in 0.0f64..3.2,
        bx in 0.0f64..200.0, by in 0.0f64..150.0, br in 0.0f64..15.0, hole in 0u32..4, mode in 0u8..3,
    ) {
        let mask = GrayImage::from_fn(200, 150, |x, y| {
            let (dx, dy) = (f64::from(x) - cx, f64::from(y) - cy);
            let (u, v) = (dx * th.cos() + dy * th.sin(), -dx * th.sin() + dy * th.cos());
            let e = (u / a).powi(2) + (v / b).powi(2) <= 1.0;
            let blob = (f64::from(x) - bx).hypot(f64::from(y) - by) <= br;
            Luma([if e || blob { 255 } else { 0 }])
        });
        let data: Vec<f32> = (0..200 * 150).map(|i| if (i / 7) % 4 < hole { 0.0 } else { 0.6 }).collect();
        let depth = DepthMap::from_metres(200, 150, data);
        let cam = Camera::pinhole(920.0, 920.0, 99.5, 74.5).unwrap();
        let mode = [ModeChoice::Rod, ModeChoice::General, ModeChoice::Auto][mode as usize];
        let opts = MeasureOptions { mode, ..Default::default() };
        if let Ok(p) = measure(&mask, &depth, &cam, &opts) {
            proptest::prop_assert!(p.diameters_m.iter().all(|d| d.is_finite() && *d >= 0.0));
            proptest::prop_assert!(p.length_m.is_finite() && p.volume_m3.is_finite());
            proptest::prop_assert!(p.centroid_m.iter().all(|c| c.is_finite()));
        }
    }
}

/// Length and volume must not depend on the stride: with independent depth errors `σ` on the
/// centres, the raw chain of steps `l` through them is longer than the axis by about `σ² / 2l`
/// per step (+50 % at stride 1 on the noisy cylinder before the centres were smoothed). The
/// tolerances are the issue's: cylinder length 2 % (and volume 5 %, D² L with a 1.5 % diameter),
/// bottle length 3 %, volume 5 %.
#[test]
fn length_and_volume_do_not_grow_with_a_fine_stride() {
    let cases = [
        (cylinder_case(30.0), ModeChoice::Auto, 0.02, 0.05),
        (bottle_case(), ModeChoice::General, 0.03, 0.05),
    ];
    for (case, mode, tol_l, tol_v) in cases {
        let r = case.render();
        let t = &r.truth;
        let depth = DepthNoise::d415().apply(&r.depth, 11);
        for stride in [1, 2, 5, 10] {
            let opts = MeasureOptions {
                mode,
                stride,
                ..Default::default()
            };
            let p = measure(&r.mask, &depth, &case.camera, &opts).unwrap();
            assert!(
                rel(p.length_m, t.length_m) <= tol_l,
                "{}: stride {stride}: length {} (truth {})",
                case.name,
                p.length_m,
                t.length_m
            );
            assert!(
                rel(p.volume_m3, t.volume_m3) <= tol_v,
                "{}: stride {stride}: volume {} (truth {})",
                case.name,
                p.volume_m3,
                t.volume_m3
            );
        }
    }
}

/// The off-axis cylinder, bent by the lens's barrel distortion, is more mirror-symmetric about
/// its short axis (a bent bar is symmetric about its perpendicular bisector) than about its long
/// one; the general construction must still measure it along its length (truth 30 mm, 200 mm).
#[test]
fn general_mode_measures_an_elongated_bent_silhouette_along_its_length() {
    let case = cylinder_off_axis_case();
    let r = case.render();
    let p = run(&case, &r, Some(21), ModeChoice::General, true);
    assert_eq!(p.mode, SkeletonMode::General);
    let t = &r.truth;
    // The general axis is straight, the silhouette bent: the diameter is read a little wide
    // where the straight axis leaves the bent centre line, so 5 % here (rod mode gets 1.5 %);
    // the length is the 2 % plus the sagitta's share.
    let d = p.median_diameter_m().unwrap();
    assert!(rel(d, t.median_diameter_m) <= 0.05, "diameter {d}");
    assert!(rel(p.length_m, t.length_m) <= 0.03, "length {}", p.length_m);
}
