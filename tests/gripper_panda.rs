//! The real whole-arm Panda URDF from `shared/grippers-upstream/panda/` (not copied into the
//! repository): girth must find the hand at the end of the arm and read 0–80 mm from its OBJ
//! collision meshes. Skipped when `shared/` is absent; under CI (`CI` set) `shared_dir` fails
//! instead, since `.ci/run` provides it.

use girth::gripper::{Gripper, UrdfOptions};
use girth::math::point_from_glam;
use nalgebra::{Isometry3, Point3, Vector3};

fn panda() -> Option<std::path::PathBuf> {
    let Some(shared) = girth::testing::shared_dir() else {
        eprintln!("skipped: shared/ not found (set GIRTH_SHARED)");
        return None;
    };
    Some(shared.join("grippers-upstream/panda/urdf/panda.urdf"))
}

#[test]
fn whole_arm_panda_reads_as_0_to_80_mm_from_its_obj_collision_meshes() {
    let Some(path) = panda() else { return };
    let g = Gripper::from_urdf(&path, &UrdfOptions::default()).unwrap();
    assert_eq!(g.hand_link, "panda_hand");
    assert_eq!(
        (g.fingers[0].link.as_str(), g.fingers[1].link.as_str()),
        ("panda_leftfinger", "panda_rightfinger")
    );
    // Data sheet: 0–80 mm. The finger mesh's inner face sits 0.2 mm behind the joint axis
    // (its least y is −0.000203 m), so the opening reads 0.4 mm under 80 mm: within the 1 mm bound.
    assert!(g.min_width_m.abs() < 1e-3, "{}", g.min_width_m);
    assert!((g.max_width_m - 0.080).abs() < 1e-3, "{}", g.max_width_m);
    // The fingertip's flat face in finger-high-quality.obj spans x ±8.7 mm and z 36–54 mm.
    assert!(
        (g.pad_size_m[0] - 0.0175).abs() < 1e-3 && (g.pad_size_m[1] - 0.0178).abs() < 1e-3,
        "{:?}",
        g.pad_size_m
    );
    // franka_description puts the TCP 103.4 mm beyond the hand flange.
    assert!(
        (g.tcp_in_hand_link.translation.z - 0.1034).abs() < 1e-3,
        "{}",
        g.tcp_in_hand_link.translation
    );
    assert!(
        g.tcp_in_hand_link.rotation.angle() < 1e-9,
        "the approach is the hand link's +z"
    );
    // URDF effort of panda_finger_joint1 (N, prismatic: the grip force directly).
    assert_eq!(g.max_force_n, 20.0);
    // panda_hand 0.81 kg + two fingers of 0.1 kg.
    assert!((g.mass_kg.unwrap() - 1.01).abs() < 1e-9);
    // The upstream file points the left finger's collision at visual/finger.obj, which is not
    // shipped: the right finger's mesh stands in, and a warning says so.
    assert_eq!(g.warnings.len(), 1, "{:?}", g.warnings);
    assert!(
        g.warnings[0].contains("visual/finger.obj"),
        "{}",
        g.warnings[0]
    );
    // The arm's links stay out of the gripper: palm = the hand (+ the TCP marker link).
    assert!(
        g.palm.iter().all(|s| s.link == "panda_hand"),
        "{:?}",
        g.palm
    );
}

#[test]
fn panda_with_an_explicit_hand_link_above_the_hand_reads_the_same() {
    let Some(path) = panda() else { return };
    let auto = Gripper::from_urdf(&path, &UrdfOptions::default()).unwrap();
    let g = Gripper::from_urdf(
        &path,
        &UrdfOptions {
            hand_link: Some("panda_link8".into()),
            package_paths: vec![],
        },
    )
    .unwrap();
    assert_eq!(g.hand_link, "panda_link8");
    assert!((g.max_width_m - auto.max_width_m).abs() < 1e-12);
    // panda_link8 -> panda_hand turns by −45° about z; the TCP's pose in link8 carries that turn.
    let expect =
        nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, -std::f64::consts::FRAC_PI_4);
    assert!(
        g.tcp_in_hand_link.rotation.angle_to(&expect) < 1e-9,
        "{}",
        g.tcp_in_hand_link.rotation
    );
    // A link above a moving arm joint is no hand: the fingers' chains would carry arm joints.
    let e = Gripper::from_urdf(
        &path,
        &UrdfOptions {
            hand_link: Some("panda_link5".into()),
            package_paths: vec![],
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("below the hand link"), "{e}");
}

#[test]
fn the_panda_arm_without_its_fingers_is_no_gripper_and_says_what_it_found() {
    let Some(path) = panda() else { return };
    // Drop the two finger joints (in a temporary copy; the arm's meshes are never loaded, since
    // no finger pair is found).
    let text = std::fs::read_to_string(&path).unwrap();
    let mut out = String::new();
    let mut skip = false;
    for line in text.lines() {
        if line.contains(r#"<joint name="panda_finger_joint"#) {
            skip = true;
        }
        if !skip {
            out.push_str(line);
            out.push('\n');
        }
        if skip && line.contains("</joint>") {
            skip = false;
        }
    }
    assert!(!out.contains("panda_finger_joint1"));
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("arm_only.urdf");
    std::fs::write(&p, out).unwrap();
    let e = Gripper::from_urdf(&p, &UrdfOptions::default()).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("no two fingers")
            && msg.contains("`panda_link1` (joint `panda_joint1`)")
            && msg.contains("close toward each other"),
        "{msg}"
    );
}

/// Planes `(n, d)` (outward unit `n`, `n·x ≤ d` inside) of the convex hull of `pts`, every
/// supporting plane through three of them, found by brute force (independent of parry's hull).
fn hull_planes(pts: &[Point3<f64>]) -> Vec<(Vector3<f64>, f64)> {
    let mut out = Vec::new();
    for i in 0..pts.len() {
        for j in i + 1..pts.len() {
            for k in j + 1..pts.len() {
                let n = (pts[j] - pts[i]).cross(&(pts[k] - pts[i]));
                if n.norm() < 1e-12 {
                    continue;
                }
                let n = n.normalize();
                let d = n.dot(&pts[i].coords);
                let s: Vec<f64> = pts.iter().map(|p| n.dot(&p.coords) - d).collect();
                let (lo, hi) = s
                    .iter()
                    .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
                if hi <= 1e-9 {
                    out.push((n, d));
                } else if lo >= -1e-9 {
                    out.push((-n, -d));
                }
            }
        }
    }
    out
}

/// How far `p` is outside the convex body with these planes (≤ 0 inside; outside, a lower
/// bound of the distance that is exact where the nearest feature is a face).
fn outside(planes: &[(Vector3<f64>, f64)], p: &Point3<f64>) -> f64 {
    planes
        .iter()
        .map(|(n, d)| n.dot(&p.coords) - d)
        .fold(f64::MIN, f64::max)
}

/// A convex collision shape's vertices, moved by `to`.
fn vertices(shape: &parry3d::shape::SharedShape, to: &Isometry3<f64>) -> Vec<Point3<f64>> {
    let pts: Vec<Point3<f64>> = if let Some(c) = shape.as_convex_polyhedron() {
        c.points().iter().map(|v| point_from_glam(*v)).collect()
    } else if let Some(b) = shape.as_cuboid() {
        let h = b.half_extents;
        (0..8)
            .map(|i| {
                let s = |bit: usize| if (i >> bit) & 1 == 1 { 1.0 } else { -1.0 };
                Point3::new(s(0) * h.x as f64, s(1) * h.y as f64, s(2) * h.z as f64)
            })
            .collect()
    } else {
        panic!("the bundled Franka hand is polytopes and boxes");
    };
    pts.iter().map(|p| to * p).collect()
}

/// Closest point to `p` on the triangle `abc` (Ericson, *Real-Time Collision Detection* 5.1.5).
fn closest_on_triangle(
    p: &Point3<f64>,
    a: &Point3<f64>,
    b: &Point3<f64>,
    c: &Point3<f64>,
) -> Point3<f64> {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return *a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
    if d3 >= 0.0 && d4 <= d3 {
        return *b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
    if d6 >= 0.0 && d5 <= d6 {
        return *c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let den = 1.0 / (va + vb + vc);
    a + ab * (vb * den) + ac * (vc * den)
}

/// Distance from `p` to the convex hull of `pts` (0 inside): outside, the nearest point is on a
/// face, and every triangle of three vertices on one supporting plane lies in that face.
fn distance_to_hull(p: &Point3<f64>, pts: &[Point3<f64>], planes: &[(Vector3<f64>, f64)]) -> f64 {
    if outside(planes, p) <= 0.0 {
        return 0.0;
    }
    let mut best = f64::MAX;
    for (n, d) in planes {
        let on: Vec<_> = pts
            .iter()
            .filter(|v| (n.dot(&v.coords) - d).abs() < 1e-9)
            .collect();
        for i in 1..on.len() {
            for j in i + 1..on.len() {
                best = best.min((p - closest_on_triangle(p, on[0], on[i], on[j])).norm());
            }
        }
    }
    best
}

/// Largest distance from a vertex of `pieces` to the upstream hull: the farthest any point of
/// the pieces is from it, since the distance to a convex set is a convex function, so its
/// maximum over a polytope is at a vertex.
fn bigger_by(pieces: &[Vec<Point3<f64>>], upstream: &[Point3<f64>]) -> f64 {
    let planes = hull_planes(upstream);
    pieces
        .iter()
        .flatten()
        .map(|p| distance_to_hull(p, upstream, &planes))
        .fold(0.0, f64::max)
}

/// Largest distance by which an upstream vertex lies outside every piece (so the upstream hull
/// lies within that distance of the pieces' union when they are one convex piece).
fn uncovered_by(pieces: &[Vec<Point3<f64>>], upstream: &[Point3<f64>]) -> f64 {
    let planes: Vec<_> = pieces.iter().map(|p| hull_planes(p)).collect();
    upstream
        .iter()
        .map(|v| {
            planes
                .iter()
                .map(|pl| outside(pl, v))
                .fold(f64::MAX, f64::min)
        })
        .fold(f64::MIN, f64::max)
}

/// grippers/franka_hand.urdf against the upstream hand (collision/hand.obj, in the flange frame)
/// and finger (collision/finger-high-quality.obj, in the left finger's frame).
///
/// Bounds, measured (grippers/meshes/fit_franka_hand.py fits the polytopes): the body holds the
/// hand mesh's hull exactly (its planes' offsets are rounded up; the STL's f32 vertices move it
/// by < 1e-8 m; 1 µm allowed); the finger (body polytope, clipped 0.6 mm behind the pad's face,
/// and the 17.5 mm pad box) holds the finger mesh's vertices but for the upstream pad face,
/// 0.203 mm in front of the joint axis where the bundled face is (so the finger's hull lies
/// within 0.203 mm of the finger; 1 µm allowed). Oversize: the body is 3.81 mm bigger at most,
/// the finger 1.77 mm (the pad box's corner at the tip, which the upstream finger rounds off;
/// its body polytope 1.41 mm); 0.02 mm allowed over each. The old 63 × 204 × 58.4 mm box was
/// 26 mm wider than the hand across its face, and ended 7.6 mm short of it.
///
/// Distances are computed here in f64 (brute-force hull planes, point-to-triangle); parry's
/// point projection onto a convex polyhedron was found up to 9 mm off on these shapes.
#[test]
fn bundled_franka_hand_holds_the_upstream_collision_meshes_and_is_at_most_3_8_mm_bigger() {
    let Some(shared) = girth::testing::shared_dir() else {
        eprintln!("skipped: shared/ not found (set GIRTH_SHARED)");
        return;
    };
    let coll = shared.join("grippers-upstream/panda/meshes/panda/collision");
    let load = |f: &str| girth::mesh::load(&coll.join(f)).unwrap().vertices;
    let g = Gripper::from_urdf(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("grippers/franka_hand.urdf"),
        &UrdfOptions::default(),
    )
    .unwrap();
    // The hand body, in the flange (hand link) frame.
    let body: Vec<_> = g
        .palm
        .iter()
        .map(|s| vertices(&s.shape, &(g.tcp_in_hand_link * s.pose)))
        .collect();
    let hand = load("hand.obj");
    let (out, big) = (uncovered_by(&body, &hand), bigger_by(&body, &hand));
    eprintln!("hand body: upstream outside by {out:.3e} m, bundled bigger by {big:.5} m");
    assert!(out <= 1e-6, "an upstream hand vertex is {out} m outside");
    assert!(big <= 0.00383, "the bundled body is {big} m bigger");
    // The left finger (on +y), in its link frame: body polytope and pad box.
    let f = &g.fingers[0];
    assert_eq!(f.link, "left_finger");
    let pieces: Vec<_> = f
        .shapes
        .iter()
        .map(|s| vertices(&s.shape, &s.pose))
        .collect();
    let finger = load("finger-high-quality.obj");
    let (out, big) = (uncovered_by(&pieces, &finger), bigger_by(&pieces, &finger));
    eprintln!("finger: upstream outside by {out:.3e} m, bundled bigger by {big:.5} m");
    assert!(
        out <= 0.0008 + 1e-6,
        "an upstream finger vertex is {out} m outside"
    );
    assert!(big <= 0.00179, "the bundled finger is {big} m bigger");
}
