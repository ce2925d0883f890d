//! Finding the two fingers: candidate pairs, judged by their motion.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::Isometry3;

use super::geometry::declares_collision;
use super::tree::{Tree, movable};
use super::{GripperError, MIN_STROKE_M, PARALLEL_TOL_RAD, SAMPLES};

/// A finger pair under a hand link.
#[derive(Debug, Clone)]
pub(super) struct Pair {
    pub(super) hand: usize,
    pub(super) fingers: [usize; 2],
    /// The drivers: one, or two (one per finger).
    pub(super) drivers: Vec<usize>,
    pub(super) parallel: usize,
    pub(super) depth: usize,
    pub(super) stroke_m: f64,
}

/// Driver values of `SAMPLES` configurations, from one end of the range(s) to the other.
pub(super) fn configs(
    tree: &Tree,
    pair: &Pair,
    ranges: &HashMap<usize, (f64, f64)>,
) -> Vec<HashMap<usize, f64>> {
    // With two drivers, run each from its closed end to its open end, judged by the finger
    // origins' distance with the other driver mid-range.
    let mut ends: Vec<(usize, f64, f64)> = Vec::new();
    for &d in &pair.drivers {
        let (lo, hi) = ranges[&d];
        let at = |v: f64| {
            let mut q: HashMap<usize, f64> = pair
                .drivers
                .iter()
                .map(|&e| (e, (ranges[&e].0 + ranges[&e].1) / 2.0))
                .collect();
            q.insert(d, v);
            let a = tree.pose(pair.hand, pair.fingers[0], &q).translation.vector;
            let b = tree.pose(pair.hand, pair.fingers[1], &q).translation.vector;
            (a - b).norm()
        };
        let (s_lo, s_hi) = (at(lo), at(hi));
        ends.push(if pair.drivers.len() == 2 && s_hi < s_lo {
            (d, hi, lo)
        } else {
            (d, lo, hi)
        });
    }
    (0..SAMPLES)
        .map(|k| {
            let s = k as f64 / (SAMPLES - 1) as f64;
            ends.iter().map(|&(d, a, b)| (d, a + s * (b - a))).collect()
        })
        .collect()
}

/// Checks a candidate pair under `hand`; `None` when it is not a gripper pair.
pub(super) fn judge(tree: &Tree, hand: usize, a: usize, b: usize) -> Option<Pair> {
    let pa = tree.path(hand, a)?;
    let pb = tree.path(hand, b)?;
    if tree.path(a, b).is_some() || tree.path(b, a).is_some() {
        return None;
    }
    let drivers_of = |p: &[usize]| -> Vec<usize> {
        let mut d: Vec<usize> = p
            .iter()
            .filter_map(|&j| tree.drive[j].map(|d| d.driver))
            .collect();
        d.sort_unstable();
        d.dedup();
        d
    };
    let (da, db) = (drivers_of(&pa), drivers_of(&pb));
    if da.len() != 1 || db.len() != 1 {
        return None;
    }
    let drivers = if da == db { da } else { vec![da[0], db[0]] };
    // For judging, a driver without limits gets a nominal range (the error comes later).
    let ranges: HashMap<usize, (f64, f64)> = drivers
        .iter()
        .map(|&d| {
            let nominal = if tree.robot.joints[d].joint_type == urdf_rs::JointType::Prismatic {
                (0.0, 0.05)
            } else {
                (0.0, 1.0)
            };
            (d, tree.range(d).unwrap_or(nominal))
        })
        .collect();
    let mut pair = Pair {
        hand,
        fingers: [a, b],
        drivers,
        parallel: 0,
        depth: tree.ancestors(hand).len(),
        stroke_m: 0.0,
    };
    let cs = configs(tree, &pair, &ranges);
    let poses: Vec<[Isometry3<f64>; 2]> = cs
        .iter()
        .map(|q| [tree.pose(hand, a, q), tree.pose(hand, b, q)])
        .collect();
    let seps: Vec<f64> = poses
        .iter()
        .map(|p| (p[0].translation.vector - p[1].translation.vector).norm())
        .collect();
    let stroke = seps.iter().cloned().fold(f64::MIN, f64::max)
        - seps.iter().cloned().fold(f64::MAX, f64::min);
    if stroke < MIN_STROKE_M {
        return None;
    }
    pair.stroke_m = stroke;
    pair.parallel = (0..2)
        .filter(|&i| {
            poses
                .iter()
                .all(|p| p[i].rotation.angle_to(&poses[0][i].rotation) < PARALLEL_TOL_RAD)
        })
        .count();
    Some(pair)
}

pub(super) fn find_pair(
    tree: &Tree,
    hand: Option<usize>,
    path: &Path,
) -> Result<Pair, GripperError> {
    let region: Vec<usize> = match hand {
        Some(h) => tree.subtree(h),
        None => (0..tree.robot.links.len()).collect(),
    };
    let cands: Vec<usize> = region
        .iter()
        .copied()
        .filter(|&l| tree.body_root(l) == l && Some(l) != hand)
        .filter(|&l| {
            tree.parent_joint[l].is_some_and(|j| movable(&tree.robot.joints[j].joint_type))
        })
        .filter(|&l| declares_collision(tree, l))
        .collect();
    let mut best: Option<Pair> = None;
    for (i, &a) in cands.iter().enumerate() {
        for &b in &cands[i + 1..] {
            let Some(h) = hand.or_else(|| tree.lca(a, b)) else {
                continue;
            };
            let Some(p) = judge(tree, h, a, b) else {
                continue;
            };
            let key = |p: &Pair| (p.parallel, p.depth, (p.stroke_m * 1e6) as i64);
            if best.as_ref().is_none_or(|q| key(&p) > key(q)) {
                best = Some(p);
            }
        }
    }
    best.ok_or_else(|| {
        let names: Vec<String> = cands
            .iter()
            .map(|&l| format!("`{}` (joint `{}`)", tree.name(l), tree.robot.joints[tree.parent_joint[l].expect("movable")].name))
            .collect();
        let found = match names.len() {
            0 => "no link that a prismatic or revolute joint moves has collision geometry".to_string(),
            1 => format!("only one moving link with collision geometry, {}", names[0]),
            _ => format!(
                "{} moving links with collision geometry ({}), but no two of them on separate branches, driven by one joint (or one each), close toward each other",
                names.len(),
                names.join(", ")
            ),
        };
        GripperError::NotTwoFingers { path: path.to_path_buf(), found: if hand.is_some() { format!("{found} below the hand link") } else { found } }
    })
}
