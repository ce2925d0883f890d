//! Why does girth give no grasp (or one that drops) where `exhaustive` finds a hold? For every
//! object whose exhaustive search held and whose girth top-1 did not, the holding pose of the
//! exhaustive run is checked in girth's own collision scene (the depth scene the planner builds),
//! and, when that scene refuses it, in the same scene with one of its conservative parts left
//! out, to name what blocks it; when the scene lets it through, girth's candidates are searched
//! for one near it (TCP within 15 mm, closing axis within 25°, exhaustive's own notion of "the
//! same pose"): generated and gated, ranked but no free approach found, or not generated.
//!
//! ```sh
//! girth eval /tmp/g --gripper grippers/franka_hand.urdf --validate --json gi.json
//! girth eval /tmp/g --gripper grippers/franka_hand.urdf --validate --ranker exhaustive --json ex.json
//! cargo run --release --example coverage_study -- /tmp/g ex.json gi.json [-v]
//! ```
//!
//! With `--blockers`, every graspable object girth gave no grasp is planned again (girth's own
//! candidates, default options) in its scene with one conservative part left out, or the
//! pre-grasp travel, or the tilt limit changed, to count how many each part alone keeps from a
//! grasp.
//!
//! With `--families`, every graspable object is planned again (default options) and each
//! candidate family's reach counted: objects with a candidate of it, with one past the gates,
//! with the top-1 from it (`-v`: the objects with axial candidates).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use girth::collide::{CollideOptions, Obstacle, Scene, SceneOptions};
use girth::container::container_from_truth;
use girth::eval::{EvalReport, GraspResult, ObjectResult, frame_list};
use girth::grasp::approach::check;
use girth::gripper::{Gripper, UrdfOptions};
use girth::io::clubs::{CalibrationSource, load_frame};
use girth::io::truth::Truth;
use girth::pipeline::{FrameInput, GraspOptions, Target, grasp};
use girth::sim::Object;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use parry3d::shape::SharedShape;
use rayon::prelude::*;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let verbose = args.iter().any(|a| a == "-v");
    let root = PathBuf::from(&args[0]);
    let ex: EvalReport = serde_json::from_reader(std::fs::File::open(&args[1])?)?;
    let gi: EvalReport = serde_json::from_reader(std::fs::File::open(&args[2])?)?;
    let hand = Gripper::from_urdf(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("grippers/franka_hand.urdf"),
        &UrdfOptions::default(),
    )?;
    let frames: BTreeMap<String, (PathBuf, String)> = frame_list(&root)?
        .into_iter()
        .map(|f| (f.name, (f.dir, f.timestamp)))
        .collect();
    let girth_of = |o: &ObjectResult| {
        gi.objects
            .iter()
            .find(|g| g.frame == o.frame && g.id == o.id)
    };
    if args.iter().any(|a| a == "--blockers") {
        return blockers(&gi, &frames, &hand);
    }
    if args.iter().any(|a| a == "--top1-collisions") {
        return top1_collisions(&gi, &frames, &hand);
    }
    if args.iter().any(|a| a == "--families") {
        return families(&gi, &frames, &hand, verbose);
    }
    // Held by exhaustive, not by girth (its holding pose); or with `--coverage`: a collision-free
    // pose found by exhaustive, no grasp from girth (every pose exhaustive tried; the object's
    // class is the first pose's that is free in girth's scene, else the first pose's).
    let coverage = args.iter().any(|a| a == "--coverage");
    let jobs: Vec<(&ObjectResult, Option<&ObjectResult>, Vec<&GraspResult>)> = ex
        .objects
        .iter()
        .filter(|o| o.in_population())
        .filter_map(|o| {
            let g = girth_of(o);
            if coverage {
                if g.is_some_and(|g| !g.grasps.is_empty()) || o.grasps.is_empty() {
                    return None;
                }
                return Some((o, g, o.grasps.iter().collect()));
            }
            if o.top1_hold != Some(true) || g.is_some_and(|g| g.top1_hold == Some(true)) {
                return None;
            }
            let held = o.grasps.iter().find(|t| t.hold.as_deref() == Some("ok"))?;
            Some((o, g, vec![held]))
        })
        .collect();
    let rows: Vec<(String, String)> = jobs
        .par_iter()
        .map(|(o, g, poses)| {
            let (dir, ts) = &frames[&o.frame];
            let what = classify(dir, ts, o, poses, &hand).unwrap_or_else(|e| format!("error {e}"));
            let girth = match g {
                Some(g) if g.grasps.is_empty() => "no grasp".to_string(),
                Some(g) => format!(
                    "top-1 {}",
                    g.grasps[0].hold.clone().unwrap_or_else(|| "-".into())
                ),
                None => "not evaluated".to_string(),
            };
            (
                format!("{} {} {} ({girth})", o.frame, o.label, o.kind),
                what,
            )
        })
        .collect();
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for (who, what) in &rows {
        let class = what.split(':').next().unwrap_or("").to_string();
        *counts.entry(class).or_default() += 1;
        if verbose {
            println!("{who}\n    {what}");
        }
    }
    println!(
        "exhaustive held, girth did not: {} objects (girth: {} no grasp)",
        rows.len(),
        rows.iter().filter(|r| r.0.contains("no grasp")).count()
    );
    for (k, v) in &counts {
        println!("  {v:3}  {k}");
    }
    Ok(())
}

fn obstacle_name(o: Obstacle) -> String {
    match o {
        Obstacle::Target => "target".to_string(),
        Obstacle::Hidden => "hidden side".to_string(),
        Obstacle::Mesh => "mesh".to_string(),
        Obstacle::Box(i) => format!("box {i}"),
    }
}

/// The generator's true solids of a frame (every object's convex parts, the box's walls and
/// floor), to tell a false refusal from a true one.
struct TruthSolids {
    solids: Vec<(Isometry3<f64>, SharedShape, String)>,
}

impl TruthSolids {
    fn new(t: &Truth, dir: &Path, target: u16) -> anyhow::Result<Self> {
        let mut solids = Vec::new();
        for o in &t.objects {
            let obj = Object::from_truth(o, dir)?;
            let who = if o.id == target {
                "target".to_string()
            } else {
                o.label.clone()
            };
            solids.push((obj.pose_cam, obj.shape(), who));
        }
        for (i, b) in container_from_truth(t).iter().enumerate() {
            let h = b.half_extents_m;
            solids.push((
                b.pose,
                SharedShape::cuboid(h[0] as f32, h[1] as f32, h[2] as f32),
                format!("box {i}"),
            ));
        }
        Ok(Self { solids })
    }

    /// Whether the gripper opened to `opening_m` touches a true solid at `hand` or at the
    /// pre-grasp pose `approach_m` back along its approach (the hold test's pre-check, as the
    /// exhaustive search does it).
    fn touches(
        &self,
        gripper: &Gripper,
        hand: &Isometry3<f64>,
        opening_m: f64,
        approach_m: f64,
    ) -> bool {
        let back = Isometry3::from_parts(
            Translation3::from(-(hand.rotation * Vector3::z()) * approach_m),
            UnitQuaternion::identity(),
        ) * hand;
        let shapes = gripper.shapes_at(opening_m);
        [*hand, back].iter().any(|h| {
            shapes.iter().any(|(sp, s)| {
                self.solids
                    .iter()
                    .any(|(op, o, _)| girth::collide::exact::intersects(s, &(h * sp), o, op))
            })
        })
    }

    /// The distance from `p` (camera frame) to the nearest true solid, metres (0 inside one),
    /// and which.
    fn clearance(&self, p: &nalgebra::Point3<f64>) -> (f64, String) {
        let q = girth::math::point_to_glam(p);
        self.solids
            .iter()
            .map(|(pose, s, who)| {
                let d = s.distance_to_point(&girth::math::pose_to_glam(pose), q, true);
                (f64::from(d), who.clone())
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap_or((f64::INFINITY, "nothing".to_string()))
    }
}

fn hand_pose(t: &GraspResult) -> Isometry3<f64> {
    let q = t
        .quat_xyzw
        .expect("exhaustive poses carry their orientation");
    Isometry3::from_parts(
        Translation3::new(t.tcp_m[0], t.tcp_m[1], t.tcp_m[2]),
        UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2])),
    )
}

/// A frame of the set as girth reads it: its truth (a generated frame's), and the frame.
fn clubs_frame(dir: &Path, ts: &str) -> anyhow::Result<(Option<Truth>, FrameInput)> {
    let f = load_frame(dir, ts, &CalibrationSource::Presets)?;
    let truth = f.truth.clone();
    Ok((truth, FrameInput::from_clubs(f)))
}

/// girth's report on the object labelled `label` in `frame` (default options).
fn girth_report(
    frame: &FrameInput,
    label: &str,
    hand: &Gripper,
) -> anyhow::Result<girth::pipeline::GraspReport> {
    Ok(grasp(
        frame,
        &Target::Label(label.to_string()),
        hand,
        &GraspOptions::default(),
    )?)
}

/// girth's collision scene of `depth` (the frame's, or another of the same view) around the
/// object of `report`, with the frame's container when `container`.
fn girth_scene(
    depth: &girth::io::DepthMap,
    frame: &FrameInput,
    report: &girth::pipeline::GraspReport,
    hand: &Gripper,
    container: bool,
    so: &SceneOptions,
    co: &CollideOptions,
) -> Result<Scene, girth::collide::CollideError> {
    Scene::from_depth(
        depth,
        &frame.camera,
        &report.profile,
        hand,
        Some(&report.mask),
        if container { &frame.container } else { &[] },
        so,
        co,
    )
}

/// The conservative parts of girth's depth scene that the studies set back one at a time.
#[derive(Clone, Copy)]
enum Part {
    /// The target's hidden side.
    TargetHidden,
    /// The space under the target.
    SpaceUnder,
    /// The shadow fill.
    ShadowFill,
    /// The target's own surface as an obstacle.
    TargetSurface,
    /// The closed shadows.
    ClosedShadows,
    /// The median of the nodes' depths (set back: each node its own pixel's depth).
    MedianNodes,
    /// The nearer-side fill (set back: fill at the stereo bound).
    NearerFill,
}

/// The default scene with `part` set back.
fn without(part: Part) -> SceneOptions {
    let d = SceneOptions::default();
    match part {
        Part::TargetHidden => SceneOptions {
            target_hidden: false,
            ..d
        },
        Part::SpaceUnder => SceneOptions {
            hidden_depth_m: 0.0,
            ..d
        },
        Part::ShadowFill => SceneOptions {
            fill_missing_nodes: 0,
            ..d
        },
        Part::TargetSurface => SceneOptions {
            target_obstacle: false,
            ..d
        },
        Part::ClosedShadows => SceneOptions {
            close_shadows: false,
            ..d
        },
        Part::MedianNodes => SceneOptions {
            depth_noise_per_m: 0.0,
            ..d
        },
        Part::NearerFill => SceneOptions {
            stereo_baseline_m: 0.055,
            ..d
        },
    }
}

/// The default scene without its hidden side, shadow fill, target surface and closed shadows
/// at once.
fn without_the_four() -> SceneOptions {
    SceneOptions {
        target_hidden: false,
        fill_missing_nodes: 0,
        target_obstacle: false,
        close_shadows: false,
        ..SceneOptions::default()
    }
}

fn classify(
    dir: &Path,
    ts: &str,
    o: &ObjectResult,
    poses: &[&GraspResult],
    hand: &Gripper,
) -> anyhow::Result<String> {
    let (frame_truth, frame) = clubs_frame(dir, ts)?;
    let true_axis = frame_truth
        .as_ref()
        .and_then(|t| t.objects.iter().find(|t| t.id == o.id))
        .and_then(|t| t.axis_cam)
        .map(|a| Vector3::new(a[0], a[1], a[2]).normalize());
    let truth = frame_truth
        .as_ref()
        .map(|t| TruthSolids::new(t, dir, o.id))
        .transpose()?;
    let report = girth_report(&frame, &o.label, hand)?;
    let copts = CollideOptions::default();
    let build = |s: SceneOptions, container: bool| {
        girth_scene(&frame.depth, &frame, &report, hand, container, &s, &copts)
    };
    let d = SceneOptions::default();
    let scene = build(d, true)?;
    let variants: Vec<(&str, Scene)> = vec![
        (
            "target hidden side",
            build(without(Part::TargetHidden), true)?,
        ),
        (
            "space under the target",
            build(without(Part::SpaceUnder), true)?,
        ),
        ("shadow fill", build(without(Part::ShadowFill), true)?),
        ("target surface", build(without(Part::TargetSurface), true)?),
        ("closed shadows", build(without(Part::ClosedShadows), true)?),
        ("container", build(d, false)?),
        (
            "median nodes (each node its own pixel's depth instead)",
            build(without(Part::MedianNodes), true)?,
        ),
        (
            "nearer-side fill (the stereo bound instead)",
            build(without(Part::NearerFill), true)?,
        ),
    ];
    let everything = build(without_the_four(), false)?;
    let mut first_blocked = None;
    for held in poses {
        let mut r = classify_pose(
            &report,
            &frame.depth,
            &scene,
            &variants,
            &everything,
            held,
            hand,
            &copts,
            truth.as_ref(),
        );
        if let (Some(a), Some(q)) = (true_axis, held.quat_xyzw) {
            let rot = UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2]));
            let ang = (rot * Vector3::y()).angle(&a).to_degrees();
            let ap = (rot * Vector3::z()).angle(&a).to_degrees();
            let view = Vector3::new(held.tcp_m[0], held.tcp_m[1], held.tcp_m[2]).normalize();
            r.push_str(&format!(
                "; true axis {:.0}° from the view; closing {:.0}° and approach {:.0}° from the true axis; {} ; rejected {:?}",
                a.angle(&view).to_degrees().min(180.0 - a.angle(&view).to_degrees()),
                ang.min(180.0 - ang),
                ap.min(180.0 - ap),
                held.hold.clone().unwrap_or_default(),
                report.plan.rejected
            ));
            if let Some(c) = report.plan.collisions.first() {
                r.push_str(&format!(
                    "; girth's best collided: {:?} {:?}",
                    c.section, c.reasons
                ));
            }
        }
        if r.starts_with('a') {
            first_blocked.get_or_insert(r);
        } else {
            return Ok(r);
        }
    }
    Ok(first_blocked.unwrap_or_default())
}

#[allow(clippy::too_many_arguments)]
fn classify_pose(
    report: &girth::pipeline::GraspReport,
    report_depth: &girth::io::DepthMap,
    scene: &Scene,
    variants: &[(&str, Scene)],
    everything: &Scene,
    held: &GraspResult,
    hand: &Gripper,
    copts: &CollideOptions,
    truth: Option<&TruthSolids>,
) -> String {
    let pose = hand_pose(held);
    let opening = held.opening_m.unwrap_or(held.width_m + 0.01);
    let a_m = copts.approach_m;
    let approach = pose.rotation * Vector3::z();
    let closing = pose.rotation * Vector3::y();
    let c = pose.translation.vector;
    let view = c.normalize();
    let tilt = approach.angle(&view).to_degrees();
    // The measured axis at the nearest candidate, to tell the closing axis against it.
    let nearest = report.plan.candidates.iter().min_by(|a, b| {
        (a.centre_m.coords - c)
            .norm()
            .total_cmp(&(b.centre_m.coords - c).norm())
    });
    let geom = match nearest {
        Some(n) => {
            let off = c - n.centre_m.coords;
            let ang = closing.angle(&n.axis).to_degrees();
            format!(
                "tilt {tilt:.0}° from view, closing {:.0}° from the axis, approach {:.0}° from the axis; TCP from the nearest candidate: {:.0} mm back along the approach, {:.0} mm along the axis, {:.0} mm in all; width {:.0} mm",
                ang.min(180.0 - ang),
                approach.angle(&n.axis).to_degrees(),
                -off.dot(&approach) * 1e3,
                off.dot(&n.axis) * 1e3,
                off.norm() * 1e3,
                held.width_m * 1e3
            )
        }
        None => format!("tilt {tilt:.0}° from view, no candidate"),
    };
    if scene.gripper_collides(hand, &pose, opening, a_m) {
        let hits = scene.explain(hand, &pose, opening, a_m);
        // Each shape's first contact, and how far the scene's obstacle point there lies from
        // the true solids: a refusal whose point is clear of every true solid by more than the
        // depth noise is false, one inside a true solid is right.
        let truth_of_hits = truth.map(|t| {
            hits.iter()
                .map(|h| {
                    let p = nalgebra::Point3::new(h.point_m[0], h.point_m[1], h.point_m[2]);
                    let (d, what) = t.clearance(&p);
                    let part = if h.obstacle == Obstacle::Mesh {
                        scene.mesh_square_at(&p).map_or(String::new(), |q| {
                            let zs: Vec<String> = q
                                .nodes
                                .iter()
                                .zip(q.filled)
                                .map(|(n, f)| match n {
                                    Some(v) => {
                                        format!("{:.0}{}", v[2] * 1e3, if f { "f" } else { "" })
                                    }
                                    None => "-".to_string(),
                                })
                                .collect();
                            format!(" [{}{}]", if q.jump { "wall " } else { "" }, zs.join(" "))
                        })
                    } else {
                        String::new()
                    };
                    format!(
                        "{} {}{part} {:+.1} mm ({what})",
                        h.shape_index,
                        obstacle_name(h.obstacle),
                        d * 1e3
                    )
                })
                .collect::<Vec<_>>()
                .join(", ")
        });
        let first = hits
            .iter()
            .min_by(|a, b| a.time_of_impact.total_cmp(&b.time_of_impact));
        let hit = first.map_or("?".to_string(), |h| {
            let p = pose.inverse()
                * nalgebra::Point3::new(h.point_m[0], h.point_m[1], h.point_m[2]);
            format!(
                "shape {} at hand [{:.0} {:.0} {:.0}] mm (opening {:.0} mm, width {:.0}) {} at {:.0} %",
                h.shape_index,
                p.x * 1e3,
                p.y * 1e3,
                p.z * 1e3,
                opening * 1e3,
                held.width_m * 1e3,
                obstacle_name(h.obstacle),
                h.time_of_impact * 100.0
            )
        });
        if std::env::var_os("COVERAGE_PATCH").is_some()
            && let Some(h) = first
            && h.obstacle == Obstacle::Target
        {
            let p = nalgebra::Point3::new(h.point_m[0], h.point_m[1], h.point_m[2]);
            if let Some(q) = scene.camera().project(&p) {
                let (w, _) = report_depth.dimensions();
                let d = report_depth.as_slice();
                let mut t = format!(
                    "\n      hit at px ({:.0},{:.0}) z {:.1} mm; depth (mm, * = mask):",
                    q.x,
                    q.y,
                    p.z * 1e3
                );
                for j in -4i64..=4 {
                    t.push_str("\n       ");
                    for i in -4i64..=4 {
                        let (x, y) = (q.x.round() as i64 + i, q.y.round() as i64 + j);
                        let z = d[(y * i64::from(w) + x) as usize];
                        let m = report.mask.get_pixel(x as u32, y as u32)[0] > 0;
                        t.push_str(&format!(" {:6.1}{}", z * 1e3, if m { '*' } else { ' ' }));
                    }
                }
                eprintln!("{t}");
            }
        }
        let mut freed = Vec::new();
        for (name, sc) in variants {
            if !sc.gripper_collides(hand, &pose, opening, a_m) {
                freed.push(*name);
            }
        }
        let class = if freed.len() == 1 {
            format!("a blocked by {}", freed[0])
        } else if freed.len() > 1 {
            format!("a blocked by any of {}", freed.join("/"))
        } else if everything.gripper_collides(hand, &pose, opening, a_m) {
            "a blocked by the depth surface".to_string()
        } else {
            "a blocked by several parts together".to_string()
        };
        let truth_of_hits = truth_of_hits
            .map(|t| format!("; hits' clearance from the truth (shape obstacle ±mm): {t}"))
            .unwrap_or_default();
        return format!("{class}: first hit {hit}; {geom}{truth_of_hits}");
    }
    // Free in girth's scene: did girth generate something like it?
    let near = |cand: &girth::grasp::Candidate| {
        let dc = (cand.centre_m.coords - c).norm();
        let ang = cand.closing.angle(&closing).to_degrees();
        dc <= 0.015 && ang.min(180.0 - ang) <= 25.0
    };
    let generated = report.plan.candidates.iter().filter(|c| near(c)).count();
    let ranked: Vec<_> = report
        .plan
        .ranked
        .iter()
        .filter(|s| near(&s.candidate))
        .collect();
    let kept = report
        .plan
        .grasps
        .iter()
        .filter(|g| near(&g.scored.candidate))
        .count();
    let class = if generated == 0 {
        "b free, not generated".to_string()
    } else if ranked.is_empty() {
        "c free, generated, gated (width/friction)".to_string()
    } else if kept > 0 {
        "c free, generated and kept (ranked below the top-1)".to_string()
    } else if ranked
        .iter()
        .any(|s| check(scene, hand, &s.candidate, copts).is_some())
    {
        "c free, generated, a free approach exists but not kept (top-k/separation/score)"
            .to_string()
    } else if ranked.iter().any(|s| !s.eligible) {
        "c free, generated, not eligible".to_string()
    } else {
        "b free, generated, its pose not in girth's search".to_string()
    };
    format!(
        "{class}: {generated} near candidates, {} ranked; {geom}",
        ranked.len()
    )
}

/// `--blockers`: for every graspable object without a girth grasp, which single change of the
/// scene or the search would give it one (see the module docs).
fn blockers(
    gi: &EvalReport,
    frames: &BTreeMap<String, (PathBuf, String)>,
    hand: &Gripper,
) -> anyhow::Result<()> {
    use girth::grasp::plan::{PlanInput, PlanOptions, plan_in_scene};
    let d = SceneOptions::default();
    let c = CollideOptions::default();
    // (name, scene, collision options, container, the exact depth instead of the sensor's)
    let variants: Vec<(&str, SceneOptions, CollideOptions, bool, bool)> = vec![
        (
            "no target hidden side",
            without(Part::TargetHidden),
            c,
            true,
            false,
        ),
        (
            "no space under the target",
            without(Part::SpaceUnder),
            c,
            true,
            false,
        ),
        ("no shadow fill", without(Part::ShadowFill), c, true, false),
        (
            "no closed shadows",
            without(Part::ClosedShadows),
            c,
            true,
            false,
        ),
        (
            "no target surface",
            without(Part::TargetSurface),
            c,
            true,
            false,
        ),
        ("no container boxes", d, c, false, false),
        (
            "each node its own pixel's depth (older)",
            without(Part::MedianNodes),
            c,
            true,
            false,
        ),
        (
            "fill at the stereo bound (off by default)",
            without(Part::NearerFill),
            c,
            true,
            false,
        ),
        (
            "the exact depth (no stereo shadow, dropout or noise)",
            d,
            c,
            true,
            true,
        ),
        (
            "no pre-grasp travel",
            d,
            CollideOptions {
                approach_m: 0.0,
                ..c
            },
            true,
            false,
        ),
        (
            "pre-grasp 20 mm",
            d,
            CollideOptions {
                approach_m: 0.02,
                ..c
            },
            true,
            false,
        ),
        (
            "tilt to 75 deg",
            d,
            CollideOptions {
                max_tilt_deg: 75.0,
                ..c
            },
            true,
            false,
        ),
        (
            "clearance 6 mm",
            d,
            CollideOptions {
                clearance_m: 0.006,
                ..c
            },
            true,
            false,
        ),
        ("all scene parts out", without_the_four(), c, false, false),
    ];
    let objs: Vec<&ObjectResult> = gi
        .objects
        .iter()
        .filter(|o| o.in_population() && o.grasps.is_empty())
        .collect();
    // Per object and variant: no grasp (None), or whether its top-1's pose is free in the truth.
    let rows: Vec<Vec<Option<bool>>> = objs
        .par_iter()
        .map(|o| {
            let (dir, ts) = &frames[&o.frame];
            let run = || -> anyhow::Result<Vec<Option<bool>>> {
                let (frame_truth, frame) = clubs_frame(dir, ts)?;
                let truth = frame_truth
                    .as_ref()
                    .map(|t| TruthSolids::new(t, dir, o.id))
                    .transpose()?;
                let frame_truth_scale = frame_truth.as_ref().map(|t| t.depth_scale_m);
                let report = girth_report(&frame, &o.label, hand)?;
                let mut out = Vec::new();
                let exact = match &frame_truth_scale {
                    Some(scale) => Some(girth::io::load_depth_png(
                        &dir.join("truth").join(format!("{ts}_depth_exact.png")),
                        *scale,
                    )?),
                    None => None,
                };
                for (_, so, co, container, use_exact) in &variants {
                    let boxes: &[_] = if *container { &frame.container } else { &[] };
                    let depth = match (&exact, use_exact) {
                        (Some(e), true) => e,
                        _ => &frame.depth,
                    };
                    let scene = girth_scene(depth, &frame, &report, hand, *container, so, co)?;
                    let input = PlanInput {
                        profile: &report.profile,
                        depth,
                        camera: &frame.camera,
                        gripper: hand,
                        target: Some(&report.mask),
                        container: boxes,
                    };
                    let opts = PlanOptions {
                        collide: *co,
                        scene: *so,
                        ..GraspOptions::default().plan
                    };
                    let plan = plan_in_scene(&input, &scene, &opts)?;
                    out.push(plan.grasps.first().map(|g| {
                        let c = &g.clearance;
                        truth
                            .as_ref()
                            .is_none_or(|t| !t.touches(hand, &c.hand, c.opening_m, co.approach_m))
                    }));
                }
                Ok(out)
            };
            run().unwrap_or_else(|e| {
                eprintln!("{} {}: {e}", o.frame, o.label);
                vec![None; variants.len()]
            })
        })
        .collect();
    println!(
        "{} graspable objects without a girth grasp; a grasp with one change (its top-1's pose \
         free in the truth at the grasp and the pre-grasp pose / touching a true solid):",
        objs.len()
    );
    for (k, (name, ..)) in variants.iter().enumerate() {
        let free = rows.iter().filter(|r| r[k] == Some(true)).count();
        let touching = rows.iter().filter(|r| r[k] == Some(false)).count();
        println!(
            "  {:3}  {name} ({free} free / {touching} touching)",
            free + touching
        );
    }
    Ok(())
}

/// `--top1-collisions`: every girth top-1 the hold test's pre-check found touching a true solid,
/// checked again in girth's scene with each of the newer parts of its depth surface set back to
/// the older rule: which of them would have refused it.
fn top1_collisions(
    gi: &EvalReport,
    frames: &BTreeMap<String, (PathBuf, String)>,
    hand: &Gripper,
) -> anyhow::Result<()> {
    let variants = [
        ("default", SceneOptions::default()),
        ("own-pixel nodes", without(Part::MedianNodes)),
        ("stereo-bounded fill", without(Part::NearerFill)),
    ];
    let copts = CollideOptions::default();
    for o in gi.objects.iter().filter(|o| o.in_population()) {
        let Some(t) = o.grasps.first() else { continue };
        if t.hold.as_deref() != Some("collision") {
            continue;
        }
        let (dir, ts) = &frames[&o.frame];
        let (_, frame) = clubs_frame(dir, ts)?;
        let report = girth_report(&frame, &o.label, hand)?;
        let pose = hand_pose(t);
        let opening = t.opening_m.unwrap_or(t.width_m + 0.01);
        let mut out = Vec::new();
        for (name, so) in &variants {
            let scene = girth_scene(&frame.depth, &frame, &report, hand, true, so, &copts)?;
            let refused = scene.gripper_collides(hand, &pose, opening, copts.approach_m);
            out.push(format!(
                "{name}: {}",
                if refused { "refused" } else { "free" }
            ));
        }
        println!(
            "{} {}: {}\n    {}",
            o.frame,
            o.label,
            t.hold_detail.clone().unwrap_or_default(),
            out.join("; ")
        );
    }
    Ok(())
}

/// One object of [`families`]: who, candidates per family, ranked per family, the top-1's family.
type FamilyRow = (
    String,
    [usize; 4],
    [usize; 4],
    Option<girth::grasp::candidate::Section>,
);

/// Every graspable object planned again (default options): per candidate family, the objects
/// with a candidate, with one past the gates (ranked) and with the top-1, and the objects whose
/// top-1 is in the family.
fn families(
    gi: &EvalReport,
    frames: &BTreeMap<String, (PathBuf, String)>,
    hand: &Gripper,
    verbose: bool,
) -> anyhow::Result<()> {
    use girth::grasp::candidate::Section;
    let objs: Vec<&ObjectResult> = gi.objects.iter().filter(|o| o.in_population()).collect();
    let sections = [
        Section::Circle,
        Section::Surface,
        Section::Box,
        Section::Axial,
    ];
    let rows: Vec<FamilyRow> = objs
        .par_iter()
        .filter_map(|o| {
            let (dir, ts) = &frames[&o.frame];
            let (_, frame) = clubs_frame(dir, ts).ok()?;
            let r = girth_report(&frame, &o.label, hand).ok()?;
            let count = |f: &dyn Fn(Section) -> usize| sections.map(f);
            let made = count(&|s| r.plan.candidates.iter().filter(|c| c.section == s).count());
            let ranked = count(&|s| {
                r.plan
                    .ranked
                    .iter()
                    .filter(|c| c.candidate.section == s)
                    .count()
            });
            let top = r.plan.grasps.first().map(|g| g.scored.candidate.section);
            let who = format!(
                "{} {} {} {:?} (eval top-1 {})",
                o.frame,
                o.label,
                o.kind,
                r.profile.shape,
                o.grasps
                    .first()
                    .and_then(|g| g.hold.clone())
                    .unwrap_or_else(|| "none".into())
            );
            Some((who, made, ranked, top))
        })
        .collect();
    for (k, s) in sections.iter().enumerate() {
        let with = rows.iter().filter(|r| r.1[k] > 0).count();
        let ranked = rows.iter().filter(|r| r.2[k] > 0).count();
        let top = rows.iter().filter(|r| r.3 == Some(*s)).count();
        println!(
            "{s:?}: {with} objects with a candidate, {ranked} with one ranked, {top} with the top-1"
        );
    }
    if verbose {
        for (who, g, r, t) in &rows {
            if g[3] > 0 {
                println!("{who}: generated {g:?}, ranked {r:?}, top-1 {t:?}");
            }
        }
    }
    Ok(())
}
