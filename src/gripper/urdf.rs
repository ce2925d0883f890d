//! A parallel-jaw [`Gripper`] read from a URDF, from its collision geometry and joints alone.
//!
//! # How the fingers are found
//!
//! Links joined by fixed joints form one rigid *body*. A *finger candidate* is a body that a
//! movable joint (prismatic, revolute, continuous) carries and that declares collision geometry.
//! Every joint is driven either by itself or, through `<mimic>` (`q = multiplier · q_driver +
//! offset`, chains of mimics followed), by one *driver* joint. For every pair of candidates, the
//! hand is their lowest common ancestor link (or `--hand-link`), and the pair is kept when
//!
//! - neither finger is an ancestor of the other, and every movable joint between the hand and
//!   the fingers is driven by one driver (a `<mimic>` gripper or a linkage) or by two, one per
//!   finger (two independent prismatic jaws, as on the WSG 50);
//! - over the drivers' ranges the fingers' link origins come closer or part by at least 1 mm.
//!
//! The kept pairs are ranked: both fingers staying parallel to the hand (rotating by less than 2°
//! over the range, as a parallel gripper's pads do, linkage or not) first, then the deepest hand
//! (on a whole arm the hand, not a shoulder), then the larger stroke. A knuckle of a four-bar
//! linkage rotates, so the pads, which translate, win over it.
//!
//! # The hand frame (see [`crate::gripper::model`])
//!
//! The drivers are sampled over their ranges ([`SAMPLES`] configurations, from closed to open
//! when there are two), and the forward kinematics gives every body's pose in the hand link:
//!
//! - **closing axis `y`**: the change of `o₀ − o₁` (finger link origins) from the configuration
//!   where they are nearest to the one where they are farthest apart; finger 0 is the one on its
//!   `+y` side. Exact for translating fingers, whichever point of them is tracked.
//! - **approach axis `z`**: from the centroid of the palm's collision vertices (the hand link's
//!   own body; its origin when it has none) to the centroid of the fingers' vertices, made
//!   perpendicular to `y`, and snapped to a hand-link axis within [`SNAP_RAD`]. `x = y × z`.
//! - **inner faces**: finger 0's is the least `y` of its collision geometry, finger 1's the
//!   greatest; the **opening** is their difference, tabulated at every sample and sorted.
//! - **pads**: the geometry within [`PAD_SLAB_M`] of each inner face, at the sample of median
//!   opening; the pad size is the overlap of the two faces' `x`–`z` rectangles, and the **TCP**
//!   (hand frame origin) the midpoint of the two faces' centres.
//! - **finger length**: from the palm face (where a ray from the TCP along `−z` first meets the
//!   palm) to the farthest finger tip along `+z`; from the fingers' base when no palm is behind.
//! - **grip force** (by virtual work): `F = effort / |∂y_face / ∂q|` of each finger's first joint
//!   below the hand, at the median opening, the smaller of the two: a prismatic joint's effort in
//!   newtons directly, a revolute joint's torque divided by its lever arm.
//! - **finger speed**: `v = velocity · |∂y_face / ∂q|` of the same joints, the slower of the two
//!   (a prismatic joint's velocity limit in m/s directly, a revolute joint's rad/s times its lever).
//! - **mass**: the sum of the `<inertial>` masses of the hand link and all links below it
//!   (`None` when none is given).
//!
//! Continuous joints and the driver's `<limit>` give the range; a driver without finite
//! `lower < upper` is an error. Floating, planar and spherical joints are taken as fixed.
//!
//! **Missing finger mesh.** If one finger's collision mesh is missing and the other's is there,
//! and the two move as mirror images (the map that turns one onto the other, a half turn about the
//! approach axis through the midpoint of their link origins, is the same over the whole range),
//! the present finger's geometry is used for both and [`Gripper::warnings`] says so. The Panda
//! URDF most people copy points its left finger's collision at the visual mesh, which copies
//! without visual meshes lack. Any other missing mesh is an error.

mod fingers;
mod frame;
mod geometry;
mod tree;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3, Vector3};

use self::fingers::{Pair, configs, find_pair};
use self::geometry::{Ctx, Piece, declares_collision, load_body, load_link};
use self::tree::Tree;
use super::model::{CollisionShape, Finger, Gripper};
use crate::mesh::MeshError;

/// The widest opening girth accepts from a URDF, metres: no parallel-jaw hand opens wider, so a
/// larger one comes from a broken joint limit or mesh scale (the fuzz suite found 2e300 m).
const MAX_OPENING_M: f64 = 2.0;

/// How many configurations the drivers' ranges are sampled at.
pub const SAMPLES: usize = 41;
/// Geometry within this distance of a finger's inner face counts as the pad, metres (0.5 mm:
/// the flatness of a moulded pad; the pad size is read to about this much).
pub const PAD_SLAB_M: f64 = 5e-4;
/// A finger whose link turns by less than this over the range counts as parallel, radians (2°).
pub(crate) const PARALLEL_TOL_RAD: f64 = 2.0 * std::f64::consts::PI / 180.0;
/// Largest angle by which a derived approach axis is snapped to a hand-link axis, radians (5°).
pub const SNAP_RAD: f64 = 5.0 * std::f64::consts::PI / 180.0;
/// Least change of the finger origins' distance for a pair to count as closing, metres.
pub(crate) const MIN_STROKE_M: f64 = 1e-3;

/// Options for [`Gripper::from_urdf`].
#[derive(Debug, Clone, Default)]
pub struct UrdfOptions {
    /// The link the hand frame is fixed to; found automatically when `None`.
    pub hand_link: Option<String>,
    /// The `package://` search path, in order (see [`package`](super::package); the CLI passes
    /// `--package-path` directories, then `ROS_PACKAGE_PATH`'s, built by
    /// [`search_path`](super::package::search_path)). Nothing is read from the environment.
    pub package_paths: Vec<PathBuf>,
}

/// Why a gripper could not be read from a URDF.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GripperError {
    /// The URDF file could not be read.
    #[error("cannot read URDF {path}")]
    Read {
        /// The URDF.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The URDF is not valid URDF.
    #[error("cannot parse URDF {path}: {why}")]
    Parse {
        /// The URDF.
        path: PathBuf,
        /// The parser's message.
        why: String,
    },
    /// `--hand-link` names no link.
    #[error("URDF {path}: no link named `{link}` (links: {known})")]
    UnknownLink {
        /// The URDF.
        path: PathBuf,
        /// The name asked for.
        link: String,
        /// The links there are.
        known: String,
    },
    /// No pair of links closing toward each other was found.
    #[error("URDF {path}: no two fingers found: {found}")]
    NotTwoFingers {
        /// The URDF.
        path: PathBuf,
        /// What was found instead.
        found: String,
    },
    /// A finger joint (or the driver it mimics) has no usable `<limit>`.
    #[error(
        "URDF {path}: joint `{joint}` moves a finger but has no usable <limit> (lower = {lower}, upper = {upper}); give it lower < upper"
    )]
    JointWithoutLimits {
        /// The URDF.
        path: PathBuf,
        /// The joint.
        joint: String,
        /// Its lower limit as read.
        lower: f64,
        /// Its upper limit as read.
        upper: f64,
    },
    /// A `<mimic>` names a joint that does not exist or cannot move, or mimics form a cycle.
    #[error("URDF {path}: joint `{joint}` mimics `{mimic}`, {why}")]
    BadMimic {
        /// The URDF.
        path: PathBuf,
        /// The mimicking joint.
        joint: String,
        /// The joint it names.
        mimic: String,
        /// What is wrong.
        why: String,
    },
    /// Joints whose links form a loop (each link the child of the next): a URDF must be a tree.
    #[error("URDF {path}: joints {} form a loop (each one's parent link is the child of the next); a URDF must be a tree", .joints.iter().map(|j| format!("`{j}`")).collect::<Vec<_>>().join(" → "))]
    JointLoop {
        /// The URDF.
        path: PathBuf,
        /// The joints around the loop, each the parent joint of the previous one's parent link.
        joints: Vec<String>,
    },
    /// A collision mesh file was not found.
    #[error("link `{link}`: collision mesh `{filename}` not found; tried {}{}", list_paths(.tried), if .filename.starts_with("package://") { " (package:// is searched in --package-path, then ROS_PACKAGE_PATH)" } else { " (relative to the URDF)" })]
    MissingMesh {
        /// The link.
        link: String,
        /// The `filename` as the URDF gives it.
        filename: String,
        /// Where girth looked.
        tried: Vec<PathBuf>,
    },
    /// A collision mesh could not be read.
    #[error("link `{link}`")]
    Mesh {
        /// The link.
        link: String,
        /// The mesh error.
        source: MeshError,
    },
    /// A collision element is degenerate (zero or negative size).
    #[error("link `{link}`: {why}")]
    BadGeometry {
        /// The link.
        link: String,
        /// What is wrong.
        why: String,
    },
    /// The two fingers were found but the hand frame cannot be derived from them.
    #[error("URDF {path}: fingers `{finger0}` and `{finger1}`: {why}")]
    Degenerate {
        /// The URDF.
        path: PathBuf,
        /// Finger 0's link.
        finger0: String,
        /// Finger 1's link.
        finger1: String,
        /// What is wrong.
        why: String,
    },
}

/// The URDF parser's message, with the line and element of the value it quotes (`… for [0.063
/// 0.2x04 0.0584]`: the parser names neither).
fn parse_hint(text: &str, why: &str) -> String {
    let quoted = why
        .rfind(" for [")
        .and_then(|i| why[i + 6..].find(']').map(|j| &why[i + 6..i + 6 + j]));
    let Some(q) = quoted.filter(|q| !q.trim().is_empty()) else {
        return bad_number(text).map_or_else(|| why.to_string(), |h| format!("{h} ({why})"));
    };
    let Some((n, line)) = text
        .lines()
        .enumerate()
        .find(|(_, l)| l.contains(&format!("\"{q}\"")) || l.contains(q))
    else {
        return why.to_string();
    };
    let at = line.find(q).unwrap_or(0);
    let element = line[..at]
        .rfind('<')
        .map(|i| {
            line[i + 1..]
                .split(|c: char| c.is_whitespace() || c == '>' || c == '/')
                .next()
                .unwrap_or("")
        })
        .unwrap_or("");
    let attr = line[..at]
        .trim_end_matches(['"', '\''])
        .trim_end_matches('=')
        .rsplit(|c: char| c.is_whitespace())
        .next()
        .unwrap_or("");
    format!(
        "line {}: <{element}> {attr}=\"{q}\" is not three numbers ({why})",
        n + 1
    )
}

/// The first numeric attribute of the URDF text (`xyz`, `rpy`, `size`, `lower`, ...) that does
/// not read as numbers, as `line N: <element> attr="value" is not a number`.
fn bad_number(text: &str) -> Option<String> {
    const NUMERIC: [&str; 22] = [
        "xyz",
        "rpy",
        "size",
        "scale",
        "radius",
        "length",
        "lower",
        "upper",
        "effort",
        "velocity",
        "value",
        "multiplier",
        "offset",
        "ixx",
        "ixy",
        "ixz",
        "iyy",
        "iyz",
        "izz",
        "damping",
        "friction",
        "rgba",
    ];
    for (n, line) in text.lines().enumerate() {
        let mut rest = line;
        let mut element = "";
        while let Some(eq) = rest.find("=\"") {
            let before = &rest[..eq];
            if let Some(lt) = before.rfind('<') {
                element = before[lt + 1..].split_whitespace().next().unwrap_or("");
            }
            let attr = before
                .rsplit(|c: char| c.is_whitespace())
                .next()
                .unwrap_or("");
            let after = &rest[eq + 2..];
            let Some(end) = after.find('"') else { break };
            let value = &after[..end];
            if NUMERIC.contains(&attr)
                && element != "robot"
                && value.split_whitespace().any(|t| t.parse::<f64>().is_err())
            {
                return Some(format!(
                    "line {}: <{element}> {attr}=\"{value}\" is not a number",
                    n + 1
                ));
            }
            rest = &after[end + 1..];
        }
    }
    None
}

fn list_paths(p: &[PathBuf]) -> String {
    if p.is_empty() {
        return "no directory (give --package-path DIR or set ROS_PACKAGE_PATH)".into();
    }
    p.iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

impl Gripper {
    /// Reads a parallel-jaw gripper from a URDF file (see the [module docs](self) for how).
    ///
    /// ```
    /// use girth::gripper::{Gripper, UrdfOptions};
    /// let g = Gripper::from_urdf("grippers/franka_hand.urdf".as_ref(), &UrdfOptions::default())
    ///     .unwrap();
    /// // Franka Hand data sheet: 0–80 mm stroke, 70 N continuous force.
    /// assert!(g.min_width_m.abs() < 1e-9 && (g.max_width_m - 0.080).abs() < 1e-9);
    /// assert_eq!(g.max_force_n, 70.0);
    /// ```
    pub fn from_urdf(path: &Path, opts: &UrdfOptions) -> Result<Gripper, GripperError> {
        let text = std::fs::read_to_string(path).map_err(|source| GripperError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let robot = urdf_rs::read_from_string(&text).map_err(|e| GripperError::Parse {
            path: path.to_path_buf(),
            why: parse_hint(&text, &e.to_string()),
        })?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let ctx = Ctx {
            path,
            dir: &dir,
            package_paths: &opts.package_paths,
        };
        read(&robot, &ctx, opts.hand_link.as_deref())
    }
}

/// The hand's bodies, by how they move: the palm (the hand link's own body, below it), the
/// linkage (moved by the fingers' drivers only) and the rest (moved by other joints).
struct Bodies {
    /// All links below the hand, itself included.
    subtree: Vec<usize>,
    palm_links: Vec<usize>,
    linkage_roots: Vec<usize>,
    frozen_roots: Vec<usize>,
}

impl Bodies {
    fn classify(tree: &Tree, pair: &Pair) -> Self {
        let h = pair.hand;
        let subtree = tree.subtree(h);
        let mut palm_links = tree.body_links(h);
        palm_links.retain(|l| subtree.contains(l));
        let (mut linkage_roots, mut frozen_roots) = (Vec::new(), Vec::new());
        for &l in &subtree {
            if tree.body_root(l) != l
                || l == h
                || pair.fingers.contains(&l)
                || palm_links.contains(&l)
                || !declares_collision(tree, l)
            {
                continue;
            }
            let joints = tree.path(h, l).unwrap_or_default();
            if joints
                .iter()
                .all(|&j| tree.drive[j].is_none_or(|d| pair.drivers.contains(&d.driver)))
            {
                linkage_roots.push(l);
            } else {
                frozen_roots.push(l);
            }
        }
        Self {
            subtree,
            palm_links,
            linkage_roots,
            frozen_roots,
        }
    }
}

/// `pieces` moved by `tf`.
fn moved(pieces: Vec<Piece>, tf: &Isometry3<f64>) -> impl Iterator<Item = Piece> + '_ {
    pieces.into_iter().map(move |p| Piece {
        shape: CollisionShape {
            pose: tf * p.shape.pose,
            ..p.shape
        },
        points: p.points.iter().map(|q| tf * q).collect(),
    })
}

fn read(
    robot: &urdf_rs::Robot,
    ctx: &Ctx,
    hand_link: Option<&str>,
) -> Result<Gripper, GripperError> {
    let path = ctx.path;
    let tree = Tree::new(robot, path)?;
    let hand = match hand_link {
        Some(name) => Some(*tree.link.get(name).ok_or_else(|| {
            let mut known: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
            known.truncate(40);
            GripperError::UnknownLink {
                path: path.to_path_buf(),
                link: name.into(),
                known: known.join(", "),
            }
        })?),
        None => None,
    };
    let pair = find_pair(&tree, hand, path)?;
    let h = pair.hand;
    let mut ranges = HashMap::new();
    for &d in &pair.drivers {
        let r = tree
            .range(d)
            .map_err(|(lower, upper)| GripperError::JointWithoutLimits {
                path: path.to_path_buf(),
                joint: robot.joints[d].name.clone(),
                lower,
                upper,
            })?;
        ranges.insert(d, r);
    }
    let cs = configs(&tree, &pair, &ranges);
    let fname = |i: usize| tree.name(pair.fingers[i]).to_string();
    let degenerate = |why: String| GripperError::Degenerate {
        path: path.to_path_buf(),
        finger0: fname(0),
        finger1: fname(1),
        why,
    };
    let mut warnings = Vec::new();

    // Palm pieces in the hand link's frame: its own body, and bodies moved by other joints, held
    // at q = 0 (clamped to their range).
    let bodies = Bodies::classify(&tree, &pair);
    let frozen_q: HashMap<usize, f64> = (0..robot.joints.len())
        .filter(|&j| tree.drive[j].is_some_and(|d| d.driver == j))
        .map(|j| {
            (
                j,
                tree.range(j).map_or(0.0, |(lo, hi)| 0.0f64.clamp(lo, hi)),
            )
        })
        .chain(ranges.iter().map(|(&d, &(lo, hi))| (d, (lo + hi) / 2.0)))
        .collect();
    let mut palm: Vec<Piece> = Vec::new();
    for &l in &bodies.palm_links {
        palm.extend(moved(
            load_link(&tree, l, ctx)?,
            &tree.pose(h, l, &HashMap::new()),
        ));
    }
    for &l in &bodies.frozen_roots {
        palm.extend(moved(
            load_body(&tree, l, ctx)?,
            &tree.pose(h, l, &frozen_q),
        ));
    }

    // Fingers: a missing mesh may be stood in for by the twin's (below); other errors stop here.
    let mut got: [Option<Vec<Piece>>; 2] = [None, None];
    let mut missing: [Option<GripperError>; 2] = [None, None];
    for i in 0..2 {
        match load_body(&tree, pair.fingers[i], ctx) {
            Ok(p) => got[i] = Some(p),
            Err(e @ GripperError::MissingMesh { .. }) => missing[i] = Some(e),
            Err(e) => return Err(e),
        }
    }
    if got.iter().all(Option::is_none) {
        return Err(missing[0].take().expect("both missing"));
    }

    // Axes from the finger links' motion and the geometry's layout.
    let fposes: Vec<[Isometry3<f64>; 2]> = cs
        .iter()
        .map(|q| {
            [
                tree.pose(h, pair.fingers[0], q),
                tree.pose(h, pair.fingers[1], q),
            ]
        })
        .collect();
    let Some((y, k_near, k_far)) = frame::closing_axis(&fposes) else {
        return Err(degenerate("they do not move toward each other".into()));
    };
    let in_hand_link = |i: usize, k: usize, pieces: &[Piece]| -> Vec<Point3<f64>> {
        pieces
            .iter()
            .flat_map(|p| p.points.iter().map(|q| fposes[k][i] * q))
            .collect()
    };
    let present = got
        .iter()
        .enumerate()
        .filter_map(|(i, p)| p.as_ref().map(|p| in_hand_link(i, k_far, p)))
        .flatten();
    let Some(fc) = frame::centroid(present) else {
        return Err(degenerate(
            "the fingers declare collision elements but none has any vertex".into(),
        ));
    };
    let pc = frame::centroid(palm.iter().flat_map(|p| p.points.iter().copied()))
        .unwrap_or_else(Point3::origin);
    let Some(z) = frame::approach_axis(pc, fc, &y) else {
        return Err(degenerate("the fingers' centroid is level with the palm's, so the approach direction is undefined".into()));
    };

    // A missing finger mesh: the twin's geometry, turned half a turn about the approach axis
    // through the midpoint of the finger origins, if that map is the same over the whole range.
    let mut pieces: [Vec<Piece>; 2] = [Vec::new(), Vec::new()];
    for i in 0..2 {
        match (&got[i], missing[i].take()) {
            (Some(p), _) => pieces[i] = p.clone(),
            (None, None) => unreachable!("a finger is either loaded or missing"),
            (None, Some(e)) => {
                let o = 1 - i;
                let Some(twin) = &got[o] else { return Err(e) };
                let map = |k: usize| {
                    let m = Point3::from(
                        (fposes[k][0].translation.vector + fposes[k][1].translation.vector) / 2.0,
                    );
                    fposes[k][i].inverse() * frame::half_turn(m, z) * fposes[k][o]
                };
                let (m0, m1) = (map(k_near), map(k_far));
                if (m0.translation.vector - m1.translation.vector).norm() > 1e-3
                    || m0.rotation.angle_to(&m1.rotation) > PARALLEL_TOL_RAD
                {
                    return Err(e);
                }
                let link = fname(i);
                pieces[i] = moved(twin.clone(), &m0)
                    .map(|p| Piece {
                        shape: CollisionShape {
                            link: link.clone(),
                            ..p.shape
                        },
                        points: p.points,
                    })
                    .collect();
                warnings.push(format!(
                    "{e}; used the geometry of `{}` for it, turned half a turn about the approach axis (the fingers move as mirror images)",
                    fname(o)
                ));
            }
        }
    }

    // Inner faces and openings in the hand-aligned frame at the hand link's origin.
    let rot = frame::hand_frame(y, z, Point3::origin()).rotation;
    let aligned = |i: usize, k: usize| -> Vec<Point3<f64>> {
        in_hand_link(i, k, &pieces[i])
            .into_iter()
            .map(|p| rot.inverse() * p)
            .collect()
    };
    let faces: Vec<(f64, f64)> = (0..cs.len())
        .map(|k| frame::inner_faces(&aligned(0, k), &aligned(1, k)))
        .collect();
    let openings: Vec<f64> = faces.iter().map(|(a, b)| a - b).collect();
    let mut order: Vec<usize> = (0..cs.len()).collect();
    order.sort_by(|&i, &j| openings[i].total_cmp(&openings[j]));
    let (min_open, max_open) = (openings[order[0]], openings[order[order.len() - 1]]);
    if max_open <= 0.0 {
        return Err(degenerate(format!(
            "their inner faces never part (largest opening {:.1} mm)",
            max_open * 1e3
        )));
    }
    if !max_open.is_finite() || max_open > MAX_OPENING_M {
        return Err(degenerate(format!(
            "their largest opening is {max_open:.3e} m, more than any parallel-jaw hand's {MAX_OPENING_M} m (a joint limit or a mesh scale out of range)"
        )));
    }
    if min_open < -PAD_SLAB_M {
        warnings.push(format!(
            "the fingers' geometry overlaps by {:.1} mm when closed; minimum opening reported as 0",
            -min_open * 1e3
        ));
    }

    // Pads and TCP at the median opening.
    let k_ref = order[order.len() / 2];
    let ref_pts = [aligned(0, k_ref), aligned(1, k_ref)];
    let pads = [
        frame::Pad::on_face(&ref_pts[0], faces[k_ref].0),
        frame::Pad::on_face(&ref_pts[1], faces[k_ref].1),
    ];
    let [pad_w, pad_h] = pads[0].overlap(&pads[1]);
    if pad_w <= 0.0 || pad_h <= 0.0 {
        warnings.push(format!(
            "the pads' inner faces do not overlap across the closing axis (overlap {:.1} × {:.1} mm); pad size reported as 0",
            pad_w * 1e3,
            pad_h * 1e3
        ));
    }
    let tcp = Point3::from((pads[0].centre().coords + pads[1].centre().coords) / 2.0);
    let t_h_hand = frame::hand_frame(y, z, tcp);
    let t_hand_h = t_h_hand.inverse();

    // Pose tables sorted by opening (equal openings kept once).
    let mut table_k: Vec<usize> = Vec::new();
    for &k in &order {
        if table_k
            .last()
            .is_none_or(|&p| openings[k] - openings[p] > 1e-9)
        {
            table_k.push(k);
        }
    }
    let table = |pose_of: &dyn Fn(usize) -> Isometry3<f64>| -> Vec<(f64, Isometry3<f64>)> {
        table_k
            .iter()
            .map(|&k| (openings[k], t_hand_h * pose_of(k)))
            .collect()
    };
    let make_finger = |i: usize| -> Finger {
        let at_ref = t_hand_h * fposes[k_ref][i];
        let centre = t_hand_h * (rot * pads[i].centre());
        let normal = if i == 0 { -Vector3::y() } else { Vector3::y() };
        Finger {
            link: fname(i),
            shapes: pieces[i].iter().map(|p| p.shape.clone()).collect(),
            pose_by_opening: table(&|k| fposes[k][i]),
            pad_centre: at_ref.inverse() * centre,
            pad_normal: at_ref.rotation.inverse() * normal,
        }
    };
    let fingers = [make_finger(0), make_finger(1)];
    let mut linkage = Vec::new();
    for &l in &bodies.linkage_roots {
        let shapes: Vec<CollisionShape> = load_body(&tree, l, ctx)?
            .into_iter()
            .map(|p| p.shape)
            .collect();
        if !shapes.is_empty() {
            let pose_by_opening = table(&|k| tree.pose(h, l, &cs[k]));
            linkage.push(Finger {
                link: tree.name(l).to_string(),
                shapes,
                pose_by_opening,
                pad_centre: Point3::origin(),
                pad_normal: Vector3::zeros(),
            });
        }
    }
    let palm: Vec<CollisionShape> = palm
        .into_iter()
        .map(|p| CollisionShape {
            pose: t_hand_h * p.shape.pose,
            ..p.shape
        })
        .collect();

    // Finger length along the approach, in the hand frame.
    let zs = ref_pts.iter().flatten().map(|p| p.z - tcp.z);
    let (tip_z, base_z) = zs.fold((f64::NEG_INFINITY, f64::INFINITY), |(hi, lo), z| {
        (hi.max(z), lo.min(z))
    });
    let finger_length_m = frame::finger_length(&palm, tip_z, base_z);

    // Grip force by virtual work on each finger's first joint, between the samples around k_ref.
    let kr = order
        .iter()
        .position(|&k| k == k_ref)
        .expect("k_ref is in order");
    let (k0, k1) = (
        order[kr.saturating_sub(1)],
        order[(kr + 1).min(order.len() - 1)],
    );
    let mut force = f64::INFINITY;
    let mut speed = f64::INFINITY;
    for i in 0..2 {
        let joints = tree.path(h, pair.fingers[i]).unwrap_or_default();
        let Some(&j) = joints.iter().find(|&&j| tree.drive[j].is_some()) else {
            continue;
        };
        let dr = tree.drive[j].expect("movable");
        let face = |k: usize| if i == 0 { faces[k].0 } else { faces[k].1 };
        let dq = dr.mult * (cs[k1][&dr.driver] - cs[k0][&dr.driver]);
        if let Some(f) =
            frame::virtual_work_force(robot.joints[j].limit.effort, dq, face(k1) - face(k0))
        {
            force = force.min(f);
        }
        let v = robot.joints[j].limit.velocity;
        if v.is_finite() && v > 0.0 && dq.abs() > 1e-12 {
            speed = speed.min(v * (face(k1) - face(k0)).abs() / dq.abs());
        }
    }
    if !force.is_finite() || force <= 0.0 {
        warnings.push("the finger joints give no effort limit; grip force reported as 0".into());
        force = 0.0;
    }
    let mass: f64 = bodies
        .subtree
        .iter()
        .map(|&l| robot.links[l].inertial.mass.value)
        .filter(|m| m.is_finite() && *m > 0.0)
        .sum();

    let mut joints: Vec<String> = pair
        .drivers
        .iter()
        .map(|&d| robot.joints[d].name.clone())
        .collect();
    for (j, dr) in tree.drive.iter().enumerate() {
        if dr.is_some_and(|d| d.driver != j && pair.drivers.contains(&d.driver))
            && bodies.subtree.contains(&tree.ends[j].1)
        {
            joints.push(robot.joints[j].name.clone());
        }
    }
    Ok(Gripper {
        name: if robot.name.is_empty() {
            tree.name(h).to_string()
        } else {
            robot.name.clone()
        },
        min_width_m: min_open.max(0.0),
        max_width_m: max_open,
        finger_length_m,
        pad_size_m: [pad_w.max(0.0), pad_h.max(0.0)],
        max_force_n: force,
        max_finger_speed_m_s: (speed.is_finite() && speed > 0.0).then_some(speed),
        mass_kg: (mass > 0.0).then_some(mass),
        palm,
        fingers,
        linkage,
        hand_link: tree.name(h).to_string(),
        tcp_in_hand_link: t_h_hand,
        joints,
        urdf_path: Some(path.to_path_buf()),
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mimic_of_a_mimic_composes_multipliers_and_offsets() {
        // j3 = 2 j2 + 0.1, j2 = -0.5 j1 + 0.2  =>  j3 = -j1 + 0.5.
        let text = r#"<robot name="m">
          <link name="a"/><link name="b"/><link name="c"/><link name="d"/>
          <joint name="j1" type="revolute"><parent link="a"/><child link="b"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>
          <joint name="j2" type="revolute"><parent link="a"/><child link="c"/><limit lower="0" upper="1" effort="1" velocity="1"/>
            <mimic joint="j1" multiplier="-0.5" offset="0.2"/></joint>
          <joint name="j3" type="prismatic"><parent link="a"/><child link="d"/><limit lower="0" upper="1" effort="1" velocity="1"/>
            <mimic joint="j2" multiplier="2" offset="0.1"/></joint>
        </robot>"#;
        let robot = urdf_rs::read_from_string(text).unwrap();
        let tree = Tree::new(&robot, Path::new("m.urdf")).unwrap();
        let d = tree.drive[2].unwrap();
        assert_eq!(d.driver, 0);
        assert!(
            (d.mult + 1.0).abs() < 1e-12 && (d.offset - 0.5).abs() < 1e-12,
            "{d:?}"
        );
        // A cycle is refused, naming the joints.
        let cyc = text.replace(
            r#"<limit lower="0" upper="1" effort="1" velocity="1"/></joint>"#,
            r#"<limit lower="0" upper="1" effort="1" velocity="1"/><mimic joint="j3"/></joint>"#,
        );
        let robot = urdf_rs::read_from_string(&cyc).unwrap();
        let e = Tree::new(&robot, Path::new("m.urdf")).err().expect("cycle");
        assert!(e.to_string().contains("cycle"), "{e}");
    }
}
