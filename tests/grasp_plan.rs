//! Grasp planning on analytic scenes: candidates, eq. 1 ranking, the gates, collisions.

use crate::grasp_common::*;
use girth::collide::{CollideOptions, Scene, SceneOptions};
use girth::grasp::approach::approach_angles;
use girth::grasp::candidate::{SURFACE_DIRECTIONS, Section, candidates};
use girth::grasp::plan::{PlanOptions, plan, plan_in_scene};
use girth::grasp::score::{Ranker, ScoreOptions, score};
use nalgebra::Vector3;

/// Segments 120 mm / 25 = 4.8 mm apart; the centre segment sits exactly at x = 0.
const N: usize = 25;

#[test]
fn cylinder_on_plane_is_grasped_across_its_axis_at_the_centre_of_mass_first() {
    let obj = cylinder();
    let (cam, depth, mask, prof) = seen(&obj, &[], N);
    let g = franka_like();
    let p = plan_alone(&prof, &depth, &cam, &g, &mask);
    let circle = |c: &girth::grasp::Candidate| c.section == Section::Circle;
    assert_eq!(p.candidates.iter().filter(|c| circle(c)).count(), N);
    // The surface candidates through the visible centroid: the one across the axis measures
    // the diameter (the visible extent, its points 1–2 px inside the silhouette: 0.7 mm/px at
    // 0.7 m), those along it the 120 mm length or more than the 80 mm opening.
    let surface: Vec<_> = p.candidates.iter().filter(|c| !circle(c)).collect();
    assert_eq!(surface.len(), SURFACE_DIRECTIONS);
    let across = surface
        .iter()
        .min_by(|a, b| a.closing.x.abs().total_cmp(&b.closing.x.abs()))
        .unwrap();
    assert!((across.width_m - 0.06).abs() < 0.003, "{}", across.width_m);
    // Too wide: more than the 80 mm opening less the 4 mm margin the fingers need.
    let wide = surface.iter().filter(|c| c.width_m + 0.004 > 0.08).count();
    assert_eq!(p.rejected.too_wide, wide);
    assert_eq!(
        p.rejected.friction + p.rejected.collision,
        0,
        "{:?}",
        p.rejected
    );
    // 20 mm apart (the pad width) on 4.8 mm spacing: the centre, ±24 mm and ±48 mm; the end
    // segments at ±57.6 mm are too close to ±48 mm. So 5 of the 7 asked for fit on this object
    // from its profile, the rest from the surface.
    let circles: Vec<_> = p
        .grasps
        .iter()
        .filter(|g| circle(&g.scored.candidate))
        .collect();
    assert_eq!(circles.len(), 5);
    // One surface grasp: they all pass through the visible centroid, not alternatives.
    assert_eq!(p.grasps.len(), 6);
    let top = circles[0];
    let c = &top.scored.candidate;
    // The CoG is at x = 0 and the 13th segment lies on it: p̂ = 0, exactly.
    assert!(
        c.centre_m.x.abs() < 1e-12,
        "top grasp at x = {}",
        c.centre_m.x
    );
    assert!(top.scored.terms.cog > 1.0 - 1e-9);
    // Across the axis: closing ⟂ x, contacts r from the axis, width 2r (the profile's own values).
    assert!(c.closing.dot(&Vector3::x()).abs() < 1e-9);
    for k in 0..2 {
        let d = c.contacts_m[k] - c.centre_m;
        assert!((d.norm() - 0.03).abs() < 1e-12);
    }
    assert!((c.width_m - 0.06).abs() < 1e-12);
    // Seen from straight above, the approach is the camera's +z (along the ray into the scene).
    assert!(top.clearance.approach.dot(&Vector3::z()) > 1.0 - 1e-9);
    assert_eq!(top.clearance.turned_deg, 0.0);
    // Its clearance: the finger tips, 10 mm past the TCP on the axis 30 mm above the table,
    // are 20 mm above it (exact, the mesh's f32 vertices aside: 0.7 m × 6e-8).
    assert!(
        (top.clearance.clearance_m - 0.020).abs() < 1e-6,
        "{}",
        top.clearance.clearance_m
    );
    // The boundary normals of a cylinder, lifted at the contacts, are ±u: antipodal, the full
    // friction margin (the outline joins samples of a straight edge; f32 depth aside, exact).
    assert!(
        top.scored.terms.friction > 1.0 - 1e-6,
        "{:?}",
        top.scored.terms
    );
    // Scores fall with distance from the CoG, and the picks are a pad width (20 mm) apart.
    for w in p.grasps.windows(2) {
        assert!(w[0].scored.score >= w[1].scored.score);
    }
    for (i, a) in circles.iter().enumerate() {
        for b in &circles[i + 1..] {
            let d = (a.scored.candidate.axis_position_m - b.scored.candidate.axis_position_m).abs();
            assert!(d >= 0.02 - 1e-12, "picks {d} m apart");
        }
    }
    // JSON keys exactly as specified.
    let j = serde_json::to_value(p.json()).unwrap();
    let g0 = &j["grasps"][0];
    let mut keys: Vec<_> = g0.as_object().unwrap().keys().cloned().collect();
    keys.sort();
    assert_eq!(
        keys,
        [
            "approach",
            "clearance_m",
            "contact_offset_m",
            "contacts_m",
            "opening_m",
            "pad_overlap_m",
            "quat_xyzw",
            "rank",
            "score",
            "section",
            "tcp_m",
            "terms",
            "width_m"
        ]
    );
    let mut tk: Vec<_> = g0["terms"].as_object().unwrap().keys().cloned().collect();
    tk.sort();
    assert_eq!(
        tk,
        [
            "clearance",
            "cog",
            "form_closure",
            "friction",
            "pad_overlap",
            "surface",
            "tilt",
            "torque",
            "width"
        ]
    );
    let mut rk: Vec<_> = j["rejected"].as_object().unwrap().keys().cloned().collect();
    rk.sort();
    assert_eq!(rk, ["collided", "collision", "friction", "too_wide"]);
    assert_eq!(g0["section"], "circle");
    // The TCP is the contacts' midpoint moved back along the approach by the contact offset.
    let v = |x: &serde_json::Value| {
        Vector3::new(
            x[0].as_f64().unwrap(),
            x[1].as_f64().unwrap(),
            x[2].as_f64().unwrap(),
        )
    };
    let mid = (v(&g0["contacts_m"][0]) + v(&g0["contacts_m"][1])) / 2.0;
    let off = g0["contact_offset_m"].as_f64().unwrap();
    assert!((v(&g0["tcp_m"]) + v(&g0["approach"]) * off - mid).norm() < 1e-9);
    // The quaternion turns the hand's +y onto the closing axis and +z onto the approach.
    let q = girth::math::quat_from_xyzw(serde_json::from_value(g0["quat_xyzw"].clone()).unwrap());
    assert!((q * Vector3::y() - c.closing.into_inner()).norm() < 1e-9);
    assert!((q * Vector3::z() - top.clearance.approach.into_inner()).norm() < 1e-9);
}

fn hourglass_r(x: f64) -> f64 {
    // 25 mm radius with a 8 mm deep waist of σ = 12 mm at x = +25 mm (off the centre of mass).
    0.025 - 0.008 * (-(x - 0.025).powi(2) / (2.0 * 0.012f64.powi(2))).exp()
}

#[test]
fn hourglass_ranks_its_waist_first_by_form_closure() {
    let obj = Revolution::lying(-0.07, 0.07, 0.0, hourglass_r, 0.025);
    let (cam, depth, _, prof) = seen(&obj, &[], 29);
    let g = franka_like();
    let cands = candidates(&prof, &depth, &cam);
    // The hold model with eq. 1's proportions on (width, CoG, form closure) and nothing else,
    // so that only the form-closure mechanism is tested here (the fitted weights are tested
    // against the hold simulation, not here).
    let eq1 = |form: f64| ScoreOptions {
        hold_weights: [0.0, 0.2, 0.5, form, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        ..Default::default()
    };
    let s = score(&cands, &prof, &g, &eq1(0.3));
    let top = &s.ranked[0];
    // The waist segment (x = 25 mm exactly: 140/29 spacing puts one within 2.5 mm).
    assert!(
        (top.candidate.centre_m.x - 0.025).abs() < 0.0025,
        "top at x = {}",
        top.candidate.centre_m.x
    );
    assert_eq!(top.terms.form_closure, 1.0);
    // Only the waist qualifies (one minimum, its neighbours sit on the flanks).
    assert_eq!(
        s.ranked
            .iter()
            .filter(|r| r.terms.form_closure == 1.0)
            .count(),
        1
    );
    // Without the form-closure weight the CoG (near x = 0) wins: the term is what ranks the waist.
    let s0 = score(&cands, &prof, &g, &eq1(0.0));
    assert!(
        s0.ranked[0].candidate.centre_m.x.abs() < 0.01,
        "{}",
        s0.ranked[0].candidate.centre_m.x
    );
}

#[test]
fn object_wider_than_the_gripper_yields_no_grasp_and_says_why() {
    fn r50(_: f64) -> f64 {
        0.05
    }
    let obj = Revolution::lying(-0.08, 0.08, 0.0, r50, 0.05);
    let (cam, depth, mask, prof) = seen(&obj, &[], 21);
    let p = plan(
        &lone_input(&prof, &depth, &cam, &franka_like(), Some(&mask)),
        &geometry_opts(),
    )
    .unwrap();
    assert!(p.grasps.is_empty());
    // 100 mm > 80 mm for every segment, and across the visible surface every way.
    assert_eq!(p.rejected.too_wide, 21 + SURFACE_DIRECTIONS);
    assert_eq!((p.rejected.friction, p.rejected.collision), (0, 0));
    let j = serde_json::to_value(p.json()).unwrap();
    assert_eq!(j["rejected"]["too_wide"], 21 + SURFACE_DIRECTIONS);
}

#[test]
fn fingers_that_would_hit_a_neighbouring_box_are_rejected() {
    let obj = cylinder();
    // An 80 mm tall box 8 mm beside the cylinder on the +y side, over x ∈ [−20, 100] mm: the
    // open finger on that side (5 to 15 mm off the silhouette) would stand in it.
    let b = Cuboid {
        min: [-0.02, 0.038, TABLE_Z - 0.08],
        max: [0.10, 0.09, TABLE_Z],
    };
    let (cam, depth, mask, prof) = seen(&obj, &[b], N);
    let g = franka_like();
    // Rolls off: this checks the rejection itself (rolled grasps beside the box are covered in
    // tests/grasp_roll.rs).
    let no_roll = PlanOptions {
        collide: CollideOptions {
            roll: false,
            ..Default::default()
        },
        ..geometry_opts()
    };
    let p = plan(&lone_input(&prof, &depth, &cam, &g, Some(&mask)), &no_roll).unwrap();
    assert!(p.rejected.collision > 0, "{:?}", p.rejected);
    assert!(!p.grasps.is_empty());
    let solid = parry3d::shape::Cuboid::new(parry3d::math::Vector::new(0.06, 0.026, 0.04));
    let solid_pose = girth::math::pose_to_glam(&nalgebra::Isometry3::translation(
        0.04,
        0.064,
        TABLE_Z - 0.04,
    ));
    for gr in &p.grasps {
        let c = &gr.scored.candidate;
        // A grasp straight down (not turned or raised) keeps its fingers (half width 10 mm)
        // clear of x ≥ −20 mm.
        if gr.clearance.turned_deg == 0.0 && gr.clearance.raise_m == 0.0 {
            assert!(
                c.centre_m.x + 0.01 < -0.02 + 1e-9,
                "kept a grasp at x = {}",
                c.centre_m.x
            );
        }
        // Whatever the pose, no gripper shape overlaps the box as a solid (its exact volume,
        // not the depth mesh the planner sees).
        for (local, shape) in g.shapes_at(gr.clearance.opening_m) {
            let pose = girth::math::pose_to_glam(&(gr.clearance.hand * local));
            let hit = parry3d::query::intersection_test(&pose, shape.as_ref(), &solid_pose, &solid)
                .unwrap()
                .intersecting;
            assert!(
                !hit,
                "a kept grasp's shape is in the box: {:?}",
                gr.clearance
            );
        }
    }
    // Without the box the same scene grasps at the centre.
    let (depth0, mask0) = render(&cam, &obj, &[]);
    let p0 = plan_alone(&prof, &depth0, &cam, &g, &mask0);
    assert!(p0.grasps[0].scored.candidate.centre_m.x.abs() < 1e-12);
}

#[test]
fn a_blocked_approach_is_replaced_by_a_turned_free_one() {
    let obj = cylinder();
    // A 20 mm bar floating 70–55 mm above the axis (a tote's handle, say), beyond the finger on
    // the +y side (finger at y ≤ 45 mm, bar from 48 mm) but within the palm's half width (50 mm):
    // the straight-down palm meets it; tilted 30° along the axis, the palm passes beside it. Its
    // shadow (the unseen space under it, which counts as occupied) widens away from the object.
    let bar = Cuboid {
        min: [-0.01, 0.048, 0.60],
        max: [0.01, 0.065, 0.615],
    };
    let (cam, depth, mask, prof) = seen(&obj, &[bar], N);
    let g = franka_like();
    // Turns about the closing axis only (the search; rolls are tested on their own).
    let opts = PlanOptions {
        collide: CollideOptions {
            roll: false,
            ..Default::default()
        },
        ..geometry_opts()
    };
    let scene = depth_scene(
        &lone_input(&prof, &depth, &cam, &g, Some(&mask)),
        &opts.scene,
        &opts.collide,
    );
    let p = plan_in_scene(&lone_input(&prof, &depth, &cam, &g, None), &scene, &opts).unwrap();
    let top = &p.grasps[0];
    let c = &top.scored.candidate;
    assert!(
        c.centre_m.x.abs() < 1e-12,
        "the centre grasp survives, at x = {}",
        c.centre_m.x
    );
    // The straight approach does collide…
    let straight = c.hand_pose(&c.approach);
    assert!(scene.gripper_collides(
        &g,
        &straight,
        top.clearance.opening_m,
        opts.collide.approach_m
    ));
    // …and the one found is turned, within 60° of the view, and free.
    assert!(top.clearance.turned_deg.abs() >= 10.0);
    assert!(top.clearance.approach.angle(&c.view).to_degrees() <= 60.0 + 1e-9);
    assert!(!scene.gripper_collides(
        &g,
        &top.clearance.hand,
        top.clearance.opening_m,
        opts.collide.approach_m
    ));
}

#[test]
fn a_far_obstacle_outside_the_reach_region_cannot_matter() {
    let obj = cylinder();
    // A tall tower far to the side (x = 0.35 m, 450 px off the object at 0.7 m).
    let tower = Cuboid {
        min: [0.33, -0.05, 0.45],
        max: [0.40, 0.05, TABLE_Z],
    };
    let (cam, depth, mask, prof) = seen(&obj, &[tower], N);
    let g = franka_like();
    let opts = geometry_opts();
    let input = lone_input(&prof, &depth, &cam, &g, Some(&mask));
    let region = depth_scene(&input, &opts.scene, &opts.collide);
    let full_opts = SceneOptions {
        region: false,
        ..opts.scene
    };
    let full = depth_scene(&input, &full_opts, &opts.collide);
    // The tower's image lies outside the region…
    let near_corner = cam
        .project(&nalgebra::Point3::new(0.33, 0.0, 0.45))
        .unwrap();
    assert!(
        near_corner.x > f64::from(region.region_px[2]),
        "{:?} vs {near_corner}",
        region.region_px
    );
    // …and it lies farther from the TCP path than the gripper reaches: R = R_g + 0.10 m.
    let reach = girth::collide::gripper_radius_m(&g) + opts.collide.approach_m;
    assert!(
        0.33 - 0.06 > reach,
        "the test's tower must be out of reach ({reach} m)"
    );
    // So every verdict, for every candidate and approach, is the same with the full-frame mesh.
    let cands = candidates(&prof, &depth, &cam);
    let co = CollideOptions::default();
    for c in &cands {
        for a in approach_angles(c, &co) {
            let hand = c.hand_pose(&c.approach_turned(a.to_radians()));
            let w = c.width_m + co.clearance_m;
            assert_eq!(
                region.gripper_collides(&g, &hand, w, co.approach_m),
                full.gripper_collides(&g, &hand, w, co.approach_m)
            );
        }
    }
}

fn taper_r(x: f64) -> f64 {
    // 35 mm radius at x = −70 mm down to 10 mm at +70 mm.
    0.035 - 0.025 * (x + 0.07) / 0.14
}

#[test]
fn paper_ranker_uses_the_mask_centroid_and_ours_the_3d_centre_of_mass() {
    let obj = Revolution::lying(-0.07, 0.07, 0.0, taper_r, 0.035);
    let (cam, depth, _, prof) = seen(&obj, &[], 29);
    let g = franka_like();
    let cands = candidates(&prof, &depth, &cam);
    let ours = score(&cands, &prof, &g, &ScoreOptions::default());
    let paper = score(
        &cands,
        &prof,
        &g,
        &ScoreOptions {
            ranker: Ranker::Paper,
            ..Default::default()
        },
    );
    // Frustum CoG from the wide end: L (R² + 2Rr + 3r²) / (4 (R² + Rr + r²)) = 46.5 mm → x = −23.5 mm.
    // The trapezoid's area centroid: L (R + 2r) / (3 (R + r)) = 57.0 mm → x = −13.0 mm.
    // Both over the sampled span (first to last segment), as the profile sees the object.
    let spacing = 0.14 / 29.0;
    let (a, l) = (-0.07 + spacing / 2.0, 0.14 - spacing);
    let (rw, rn) = (taper_r(a), taper_r(a + l));
    let x_cog3 =
        a + l * (rw * rw + 2.0 * rw * rn + 3.0 * rn * rn) / (4.0 * (rw * rw + rw * rn + rn * rn));
    let (x_cog, x_2d) = (
        prof.centroid_m[0],
        a + l * (rw + 2.0 * rn) / (3.0 * (rw + rn)),
    );
    assert!((x_cog - x_cog3).abs() < 1e-9, "{x_cog} vs {x_cog3}");
    let x_ours = ours.ranked[0].candidate.centre_m.x;
    assert!(
        (x_ours - x_cog).abs() <= spacing,
        "ours at {x_ours}, CoG {x_cog}"
    );
    let picks = girth::grasp::score::select(&paper.ranked, 1, paper.min_separation, |_| Some(())).0;
    let x_paper = paper.ranked[picks[0].0].candidate.centre_m.x;
    assert!(
        (x_paper - x_2d).abs() < (x_paper - x_cog).abs(),
        "paper at {x_paper}, 2D {x_2d}, CoG {x_cog}"
    );
    assert!(
        (x_paper - x_ours).abs() > spacing,
        "the rankers should differ here"
    );
}

fn steep_cone_r(x: f64) -> f64 {
    // Half angle atan(30 / 50) = 31° > atan 0.5 = 26.6°.
    0.035 - 0.03 * (x + 0.025) / 0.05
}

fn mild_cone_r(x: f64) -> f64 {
    // Half angle atan(15 / 50) = 16.7° < 26.6°.
    0.035 - 0.015 * (x + 0.025) / 0.05
}

#[test]
fn a_cone_steeper_than_the_friction_cone_slips_and_a_milder_one_holds() {
    let g = franka_like();
    let run = |r: fn(f64) -> f64| {
        let obj = Revolution::lying(-0.025, 0.025, 0.0, r, 0.035);
        let (cam, depth, _, prof) = seen(&obj, &[], 15);
        let cands = candidates(&prof, &depth, &cam);
        (
            cands.len(),
            score(&cands, &prof, &g, &ScoreOptions::default()),
        )
    };
    // The pads squeeze along u, the surface normal is tilted by the half angle along the axis:
    // the grasp line leaves the cone when the half angle exceeds atan μ.
    let (n, steep) = run(steep_cone_r);
    assert_eq!(steep.rejected.friction, n);
    let (n, mild) = run(mild_cone_r);
    assert_eq!(mild.rejected.friction, 0);
    assert_eq!(mild.ranked.len(), n);
    // Margin 1 − 16.7° / 26.6° = 0.37 (the boundary polygon is exact on a straight taper).
    let m = mild.ranked[0].terms.friction;
    assert!(
        (m - (1.0 - (0.3f64).atan() / 0.5f64.atan())).abs() < 0.02,
        "{m}"
    );
}

#[test]
fn out_of_range_options_are_named_not_panicked_on() {
    let obj = cylinder();
    let (cam, depth, mask, prof) = seen(&obj, &[], 5);
    let g = franka_like();
    let mut opts = geometry_opts();
    opts.score.mu = 0.0;
    let e = plan(&lone_input(&prof, &depth, &cam, &g, Some(&mask)), &opts).unwrap_err();
    assert!(e.to_string().contains("mu = 0"), "{e}");
    let mut opts = geometry_opts();
    opts.collide.step_deg = f64::NAN;
    let e = plan(&lone_input(&prof, &depth, &cam, &g, Some(&mask)), &opts).unwrap_err();
    assert!(e.to_string().contains("step_deg"), "{e}");
    // On a scene built beforehand the options are checked too, and NaN approach distances are
    // refused when the scene is built.
    let input = lone_input(&prof, &depth, &cam, &g, Some(&mask));
    let ok = geometry_opts();
    let scene = depth_scene(&input, &ok.scene, &ok.collide);
    let e = plan_in_scene(&input, &scene, &opts).unwrap_err();
    assert!(e.to_string().contains("step_deg"), "{e}");
    let nan = CollideOptions {
        approach_m: f64::NAN,
        ..CollideOptions::default()
    };
    let e =
        Scene::from_depth(&depth, &cam, &prof, &g, Some(&mask), &[], &ok.scene, &nan).unwrap_err();
    assert!(e.to_string().contains("approach_m"), "{e}");
}

#[test]
fn explain_names_every_term_and_its_shares_add_up_to_the_score() {
    let obj = cylinder();
    let (cam, depth, mask, prof) = seen(&obj, &[], N);
    let g = franka_like();
    let opts = geometry_opts();
    let p = plan(&lone_input(&prof, &depth, &cam, &g, Some(&mask)), &opts).unwrap();
    let top = &p.grasps[0];
    let text = top.explain(&opts.score);
    // The logit of the score is the bias plus each term's share, as printed (3 decimals each).
    let mut sum = 0.0;
    let mut named = 0;
    for line in text.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.first() == Some(&"bias") {
            sum += f[2].parse::<f64>().unwrap();
        } else if f.len() == 4 && girth::grasp::score::HOLD_FEATURES.contains(&f[0]) {
            sum += f[3].parse::<f64>().unwrap();
            named += 1;
        }
    }
    assert_eq!(named, girth::grasp::score::HOLD_FEATURES.len(), "{text}");
    let logit = (top.scored.score / (1.0 - top.scored.score)).ln();
    assert!((sum - logit).abs() < 0.006, "{sum} vs {logit}\n{text}");
    assert!(
        text.contains("pre-shape") && text.contains("clearance"),
        "{text}"
    );
}

fn ball_r30(x: f64) -> f64 {
    (0.03f64 * 0.03 - x * x).max(0.0).sqrt()
}

#[test]
fn a_ball_is_grasped_through_its_centre_from_the_surface() {
    // A 60 mm ball resting on the table, centre 30 mm above it, on the optical axis.
    let obj = Revolution::lying(-0.03, 0.03, 0.0, ball_r30, 0.03);
    let (cam, depth, mask, prof) = seen(&obj, &[], N);
    let g = franka_like();
    let p = plan_alone(&prof, &depth, &cam, &g, &mask);
    let centre = Vector3::new(0.0, 0.0, TABLE_Z - 0.03);
    let surface: Vec<_> = p
        .grasps
        .iter()
        .filter(|gr| gr.scored.candidate.section == Section::Surface)
        .collect();
    assert!(!surface.is_empty(), "{:?}", p.rejected);
    for gr in surface {
        let c = &gr.scored.candidate;
        // Through the centre: the contacts' midpoint lies on the vertical through it (the
        // visible points' centroid is the centre's image, within a pixel, 0.8 mm). Along the
        // view it sits at the depth of the outermost kept pixels, 1.5 px (1.2 mm) inside the
        // silhouette, where the sphere is already sqrt(30² − 28.8²) = 8.4 mm above its equator:
        // the equator is inside the 20 mm pad, not at its centre (README, Limits).
        let mid = (c.contacts_m[0].coords + c.contacts_m[1].coords) / 2.0;
        assert!((mid.xy() - centre.xy()).norm() < 0.0015, "{mid:?}");
        assert!(mid.z < centre.z && centre.z - mid.z < 0.0085, "{mid:?}");
        // Across the diameter: 60 mm within the 3 mm the sampling loses or gains.
        assert!((c.width_m - 0.06).abs() < 0.003, "{}", c.width_m);
        // Pre-shaped to the width plus the 10 mm clearance.
        assert!((gr.clearance.opening_m - (c.width_m + 0.01)).abs() < 1e-9);
    }
}

#[test]
fn a_measured_ball_is_pre_shaped_past_its_equator() {
    let cam = camera();
    // The 60 mm ball on the table, measured from its render (the sphere fit): every grasp, the
    // surface ones whose contacts lie above the equator included, opens to the measured
    // diameter plus the clearance, or the open fingers would land on the ball.
    let obj = Revolution::lying(-0.03, 0.03, 0.0, ball_r30, 0.03);
    let (depth, mask) = render(&cam, &obj, &[]);
    let prof = girth::measure::measure(
        &mask,
        &depth,
        &cam,
        &girth::measure::MeasureOptions::default(),
    )
    .unwrap();
    assert_eq!(prof.shape, girth::measure::ShapeModel::Sphere);
    let d = prof.diameters_m.iter().copied().fold(0.0, f64::max);
    assert!((d - 0.06).abs() < 0.003, "{d}");
    let g = franka_like();
    let p = plan_alone(&prof, &depth, &cam, &g, &mask);
    assert!(!p.grasps.is_empty(), "{:?}", p.rejected);
    let clearance = geometry_opts().collide.clearance_m;
    for gr in &p.grasps {
        assert!(
            gr.clearance.opening_m >= (d + clearance).min(g.max_width_m) - 1e-9,
            "{:?} opens {} for a {d} m ball",
            gr.scored.candidate.section,
            gr.clearance.opening_m
        );
    }
}

/// The planner's search leaves a free pose's clearance unmeasured (`check_about_with`) and
/// measures it for the poses it keeps (`measure_clearance`): the same pose and the same exact
/// distance as `check`, which measures it with the pose, for every ranked candidate of the
/// scene of the blocked bar and the neighbouring box above (free ones straight and turned, and
/// ones with no free pose); and the kept grasps' clearances are that distance for their own
/// hand pose.
#[test]
fn the_clearance_measured_after_the_search_is_the_one_measured_with_it() {
    use girth::grasp::approach::{Samples, check, check_about_with, measure_clearance};
    let cam = camera();
    let obj = cylinder();
    let bar = Cuboid {
        min: [-0.01, 0.048, 0.60],
        max: [0.01, 0.065, 0.615],
    };
    let neighbour = Cuboid {
        min: [0.03, 0.038, TABLE_Z - 0.08],
        max: [0.10, 0.09, TABLE_Z],
    };
    let (depth, mask) = render(&cam, &obj, &[bar, neighbour]);
    let prof = profile(&cam, &obj, N);
    let g = franka_like();
    let opts = geometry_opts();
    let input = lone_input(&prof, &depth, &cam, &g, Some(&mask));
    let scene = depth_scene(&input, &opts.scene, &opts.collide);
    let p = plan_in_scene(&input, &scene, &opts).unwrap();
    let a_m = opts.collide.approach_m;
    let mut samples = Samples::default();
    let (mut free, mut blocked, mut turned) = (0, 0, 0);
    for s in &p.ranked {
        let want = check(&scene, &g, &s.candidate, &opts.collide);
        let got = check_about_with(&scene, &g, &s.candidate, &opts.collide, None, &mut samples);
        assert_eq!(want.is_some(), got.is_some());
        let (Some(want), Some(got)) = (want, got) else {
            blocked += 1;
            continue;
        };
        free += 1;
        if want.turned_deg != 0.0 || want.roll_deg != 0.0 {
            turned += 1;
        }
        assert!(got.clearance_m.is_nan());
        let measured = measure_clearance(&scene, &g, got, &opts.collide);
        // Field by field, bit for bit (a surface candidate's axis position is NaN, which no
        // `==` equals).
        assert_eq!(format!("{measured:?}"), format!("{want:?}"));
        let direct = scene.clearance(&g, &want.hand, want.opening_m, a_m - want.raise_m);
        assert_eq!(want.clearance_m.to_bits(), direct.to_bits());
        assert!((0.0..=girth::collide::sweep::CLEARANCE_CAP_M).contains(&want.clearance_m));
    }
    assert!(
        free > 3 && blocked > 0 && turned > 0,
        "{free} free ({turned} turned), {blocked} blocked"
    );
    for gr in &p.grasps {
        let cl = &gr.clearance;
        let direct = scene.clearance(&g, &cl.hand, cl.opening_m, a_m - cl.raise_m);
        assert_eq!(cl.clearance_m.to_bits(), direct.to_bits());
    }
}
