//! The URDF's kinematic tree: links, joints, `<mimic>` drives and forward kinematics.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

use super::GripperError;

/// `q_joint = mult · q_driver + offset`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Drive {
    pub(super) driver: usize,
    pub(super) mult: f64,
    pub(super) offset: f64,
}

/// The robot's tree with joint drives.
pub(super) struct Tree<'a> {
    pub(super) robot: &'a urdf_rs::Robot,
    pub(super) link: HashMap<&'a str, usize>,
    /// The joint whose child each link is.
    pub(super) parent_joint: Vec<Option<usize>>,
    /// Each joint's parent and child link.
    pub(super) ends: Vec<(usize, usize)>,
    pub(super) drive: Vec<Option<Drive>>,
}

pub(super) fn movable(t: &urdf_rs::JointType) -> bool {
    use urdf_rs::JointType::*;
    matches!(t, Revolute | Continuous | Prismatic)
}

impl<'a> Tree<'a> {
    pub(super) fn new(robot: &'a urdf_rs::Robot, path: &Path) -> Result<Self, GripperError> {
        let link: HashMap<&str, usize> = robot
            .links
            .iter()
            .enumerate()
            .map(|(i, l)| (l.name.as_str(), i))
            .collect();
        let bad = |why: String| GripperError::Parse {
            path: path.to_path_buf(),
            why,
        };
        // Names are keys: a second joint or link of one name would be silently replaced (a
        // duplicate joint was reported as a mimic cycle).
        let mut seen: HashMap<&str, ()> = HashMap::new();
        for joint in &robot.joints {
            if seen.insert(joint.name.as_str(), ()).is_some() {
                return Err(bad(format!(
                    "two joints are named `{}`; joint names must be unique",
                    joint.name
                )));
            }
        }
        seen.clear();
        for l in &robot.links {
            if seen.insert(l.name.as_str(), ()).is_some() {
                return Err(bad(format!(
                    "two links are named `{}`; link names must be unique",
                    l.name
                )));
            }
        }
        for joint in &robot.joints {
            check_joint(joint).map_err(|why| bad(format!("joint `{}`: {why}", joint.name)))?;
        }
        let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
        let mut ends = Vec::with_capacity(robot.joints.len());
        for (j, joint) in robot.joints.iter().enumerate() {
            let p = *link.get(joint.parent.link.as_str()).ok_or_else(|| {
                bad(format!(
                    "joint `{}` names parent link `{}`, which does not exist",
                    joint.name, joint.parent.link
                ))
            })?;
            let c = *link.get(joint.child.link.as_str()).ok_or_else(|| {
                bad(format!(
                    "joint `{}` names child link `{}`, which does not exist",
                    joint.name, joint.child.link
                ))
            })?;
            if let Some(other) = parent_joint[c] {
                return Err(bad(format!(
                    "link `{}` is the child of two joints (`{}` and `{}`)",
                    joint.child.link, robot.joints[other].name, joint.name
                )));
            }
            parent_joint[c] = Some(j);
            ends.push((p, c));
        }
        // A URDF is a tree: climbing parents from any link must reach a root. Joints that close
        // a ring (each link the child of the next) have none, and a walk up them never ends.
        if let Some(ring) = first_loop(&parent_joint, &ends) {
            return Err(GripperError::JointLoop {
                path: path.to_path_buf(),
                joints: ring.iter().map(|&j| robot.joints[j].name.clone()).collect(),
            });
        }
        let by_name: HashMap<&str, usize> = robot
            .joints
            .iter()
            .enumerate()
            .map(|(i, j)| (j.name.as_str(), i))
            .collect();
        let mut drive = vec![None; robot.joints.len()];
        for (j, joint) in robot.joints.iter().enumerate() {
            if !movable(&joint.joint_type) {
                continue;
            }
            // Follow the mimic chain.
            let (mut cur, mut mult, mut offset) = (j, 1.0, 0.0);
            let mut seen = vec![j];
            while let Some(m) = &robot.joints[cur].mimic {
                let mimic_err = |why: &str| GripperError::BadMimic {
                    path: path.to_path_buf(),
                    joint: robot.joints[cur].name.clone(),
                    mimic: m.joint.clone(),
                    why: why.into(),
                };
                let &k = by_name
                    .get(m.joint.as_str())
                    .ok_or_else(|| mimic_err("which does not exist"))?;
                if !movable(&robot.joints[k].joint_type) {
                    return Err(mimic_err("which is not a movable joint"));
                }
                if seen.contains(&k) {
                    return Err(mimic_err("and the mimics form a cycle"));
                }
                seen.push(k);
                let (a, b) = (m.multiplier.unwrap_or(1.0), m.offset.unwrap_or(0.0));
                // q_cur = a q_k + b, and q_j = mult q_cur + offset.
                offset += mult * b;
                mult *= a;
                cur = k;
            }
            drive[j] = Some(Drive {
                driver: cur,
                mult,
                offset,
            });
        }
        Ok(Self {
            robot,
            link,
            parent_joint,
            ends,
            drive,
        })
    }

    pub(super) fn name(&self, l: usize) -> &str {
        &self.robot.links[l].name
    }

    /// Links from the root down to `l` (inclusive).
    pub(super) fn ancestors(&self, l: usize) -> Vec<usize> {
        let mut out = vec![l];
        let mut cur = l;
        while let Some(j) = self.parent_joint[cur] {
            cur = self.ends[j].0;
            if out.contains(&cur) {
                break; // unreachable: Tree::new refuses loops
            }
            out.push(cur);
        }
        out.reverse();
        out
    }

    /// Joints from `from` down to `to`, or `None` when `to` is not below `from`.
    pub(super) fn path(&self, from: usize, to: usize) -> Option<Vec<usize>> {
        let anc = self.ancestors(to);
        let i = anc.iter().position(|&l| l == from)?;
        Some(
            anc[i + 1..]
                .iter()
                .map(|&l| self.parent_joint[l].expect("below"))
                .collect(),
        )
    }

    pub(super) fn lca(&self, a: usize, b: usize) -> Option<usize> {
        let (pa, pb) = (self.ancestors(a), self.ancestors(b));
        pa.iter()
            .zip(&pb)
            .take_while(|(x, y)| x == y)
            .last()
            .map(|(x, _)| *x)
    }

    /// The root link of `l`'s rigid body (climbing fixed joints).
    pub(super) fn body_root(&self, l: usize) -> usize {
        let mut cur = l;
        while let Some(j) = self.parent_joint[cur] {
            if movable(&self.robot.joints[j].joint_type) {
                break;
            }
            cur = self.ends[j].0;
            if cur == l {
                break;
            }
        }
        cur
    }

    /// Links of the body rooted at `root`, reached from it through fixed joints downwards.
    pub(super) fn body_links(&self, root: usize) -> Vec<usize> {
        let mut out = vec![root];
        let mut i = 0;
        while i < out.len() {
            let l = out[i];
            for (j, &(p, c)) in self.ends.iter().enumerate() {
                if p == l && !movable(&self.robot.joints[j].joint_type) && !out.contains(&c) {
                    out.push(c);
                }
            }
            i += 1;
        }
        out
    }

    /// All links below `root`, itself included.
    pub(super) fn subtree(&self, root: usize) -> Vec<usize> {
        let mut out = vec![root];
        let mut i = 0;
        while i < out.len() {
            let l = out[i];
            for &(p, c) in &self.ends {
                if p == l && !out.contains(&c) {
                    out.push(c);
                }
            }
            i += 1;
        }
        out
    }

    /// The range of a driver joint, `Err((lower, upper))` when it has none usable.
    pub(super) fn range(&self, driver: usize) -> Result<(f64, f64), (f64, f64)> {
        let l = &self.robot.joints[driver].limit;
        if l.lower.is_finite() && l.upper.is_finite() && l.upper > l.lower {
            Ok((l.lower, l.upper))
        } else {
            Err((l.lower, l.upper))
        }
    }

    /// The joint's transform parent → child at driver values `q`.
    pub(super) fn joint_tf(&self, j: usize, q: &HashMap<usize, f64>) -> Isometry3<f64> {
        let joint = &self.robot.joints[j];
        let o = iso(&joint.origin);
        let Some(d) = self.drive[j] else { return o };
        let v = d.mult * q.get(&d.driver).copied().unwrap_or(0.0) + d.offset;
        let a = Vector3::from(joint.axis.xyz.0);
        let axis = if a.norm() > 1e-12 {
            Unit::new_normalize(a)
        } else {
            Vector3::x_axis()
        };
        match joint.joint_type {
            urdf_rs::JointType::Prismatic => o * Translation3::from(axis.into_inner() * v),
            _ => o * UnitQuaternion::from_axis_angle(&axis, v),
        }
    }

    /// Pose of link `to` in link `from` (which must be an ancestor) at driver values `q`.
    pub(super) fn pose(&self, from: usize, to: usize, q: &HashMap<usize, f64>) -> Isometry3<f64> {
        self.path(from, to)
            .unwrap_or_default()
            .iter()
            .fold(Isometry3::identity(), |acc, &j| acc * self.joint_tf(j, q))
    }
}

/// The joints of the first ring found by climbing parents (`parent_joint[l]` is the joint whose
/// child `l` is, `ends[j]` its parent and child links), in climbing order; `None` for a forest.
/// The farthest a prismatic joint's limit may lie from 0, m: no gripper's finger travels 10 m
/// (`upper = 1e300` reported a 2·10³⁰⁰ mm opening).
pub(super) const MAX_PRISMATIC_M: f64 = 10.0;

/// The farthest a revolute joint's limit may lie from 0, rad (16 turns).
pub(super) const MAX_REVOLUTE_RAD: f64 = 100.0;

/// A joint's own numbers: a finite origin, a non-zero finite axis on a moving joint, and limits
/// of a plausible size.
fn check_joint(joint: &urdf_rs::Joint) -> Result<(), String> {
    let j3 = |v: [f64; 3]| format!("{} {} {}", v[0], v[1], v[2]);
    let (xyz, rpy) = (joint.origin.xyz.0, joint.origin.rpy.0);
    if !xyz.iter().chain(&rpy).all(|v| v.is_finite()) {
        return Err(format!(
            "<origin xyz=\"{}\" rpy=\"{}\"> is not finite",
            j3(xyz),
            j3(rpy)
        ));
    }
    if !movable(&joint.joint_type) {
        return Ok(());
    }
    let a = joint.axis.xyz.0;
    let n = a.iter().map(|v| v * v).sum::<f64>().sqrt();
    if !(n.is_finite() && n > 1e-9) {
        return Err(format!(
            "<axis xyz=\"{}\"> has no direction; give a non-zero axis such as \"0 1 0\"",
            j3(a)
        ));
    }
    let (bound, unit) = match joint.joint_type {
        urdf_rs::JointType::Prismatic => (MAX_PRISMATIC_M, "m"),
        _ => (MAX_REVOLUTE_RAD, "rad"),
    };
    for (name, v) in [("lower", joint.limit.lower), ("upper", joint.limit.upper)] {
        if v.is_finite() && v.abs() > bound {
            return Err(format!(
                "<limit {name}=\"{v:e}\"> is no joint's travel (at most {bound} {unit} from 0)"
            ));
        }
    }
    Ok(())
}

fn first_loop(parent_joint: &[Option<usize>], ends: &[(usize, usize)]) -> Option<Vec<usize>> {
    // 0: not seen, 1: on the current climb, 2: reaches a root.
    let mut state = vec![0u8; parent_joint.len()];
    for start in 0..parent_joint.len() {
        let mut climb = Vec::new();
        let mut cur = start;
        loop {
            match state[cur] {
                2 => break,
                1 => {
                    // Back on this climb: the ring is the climb from `cur` on.
                    let i = climb.iter().position(|&l| l == cur)?;
                    return climb[i..].iter().map(|&l| parent_joint[l]).collect();
                }
                _ => {}
            }
            state[cur] = 1;
            climb.push(cur);
            match parent_joint[cur] {
                Some(j) => cur = ends[j].0,
                None => break,
            }
        }
        for l in climb {
            state[l] = 2;
        }
    }
    None
}

pub(super) fn iso(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [r, pi, y] = p.rpy.0;
    Isometry3::from_parts(
        Translation3::from(Vector3::from(p.xyz.0)),
        UnitQuaternion::from_euler_angles(r, pi, y),
    )
}
