//! Dropping objects into an open box and letting them settle, with rapier3d.
//!
//! World frame: `z` up, table top at `z = 0`, the box standing on the table with its inner floor
//! centred on the `z` axis at `z = wall_m`. Objects are convex hulls (or compounds of convex hulls
//! for the concave mug and banana) with the mass of their true mesh. They are dropped from random
//! orientations above the box, the largest first, and simulated (single-threaded, so the result is
//! the same bit for bit for a given seed), one at a time [`SettleParams::drop_interval_s`] apart
//! from just above the rim or the pile, until every body is slower than
//! [`SettleParams::rest_linvel_m_s`] and [`SettleParams::rest_angvel_rad_s`] for
//! [`SettleParams::rest_time_s`]. Objects that end outside the box are dropped again (up to
//! [`SettleParams::max_rounds`] times), then left out of the scene.
//!
//! Contacts follow the measured recommendations for rapier 0.36 (`shared/notes/rapier-grasp.md`):
//! contact recycling off and stiff contact softness (300 Hz, 600 Hz against fixed bodies), which
//! keeps interpenetration well under a millimetre.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, RngExt};
use rapier3d::prelude::*;

use super::objects::ObjectModel;
use crate::container::BoxSpec;
use crate::math::{point_to_glam, pose_from_glam, pose_to_glam};

/// Simulation parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SettleParams {
    /// Outer time step, s (default 1/240).
    pub dt_s: f64,
    /// Substeps per step (rapier's `num_solver_iterations`, default 4).
    pub substeps: usize,
    /// At rest below this linear speed, m/s (default 0.005).
    pub rest_linvel_m_s: f64,
    /// At rest below this angular speed, rad/s (default 0.05).
    pub rest_angvel_rad_s: f64,
    /// Every body must stay at rest this long, s (default 0.2).
    pub rest_time_s: f64,
    /// Give up a round after this much simulated time, s (default 6).
    pub max_time_s: f64,
    /// Time between dropping one object and the next, s (default 0.3).
    pub drop_interval_s: f64,
    /// An object interpenetrating another deeper than this after a round is dropped again, m
    /// (default 0.002).
    pub max_penetration_m: f64,
    /// Rounds of re-dropping objects that ended outside (default 3).
    pub max_rounds: usize,
    /// Friction coefficient of every surface (default 0.5).
    pub friction: f64,
    /// Angular damping, 1/s (default 1.0): stands in for rolling resistance, which rapier does
    /// not model (a lying cylinder there even gains energy while rolling).
    pub angular_damping: f64,
    /// Linear damping, 1/s (default 0.1).
    pub linear_damping: f64,
}

impl Default for SettleParams {
    fn default() -> Self {
        Self {
            dt_s: 1.0 / 240.0,
            substeps: 4,
            rest_linvel_m_s: 0.005,
            rest_angvel_rad_s: 0.05,
            rest_time_s: 0.2,
            max_time_s: 6.0,
            drop_interval_s: 0.3,
            max_penetration_m: 0.002,
            max_rounds: 3,
            friction: 0.5,
            angular_damping: 1.0,
            linear_damping: 0.1,
        }
    }
}

/// The outcome of [`settle`].
#[derive(Debug, Clone)]
pub struct Settled {
    /// Indices (into the input objects) of the objects in the box.
    pub kept: Vec<usize>,
    /// Their world poses (of the object's local frame), same order as `kept`.
    pub poses_world: Vec<Isometry3<f64>>,
    /// Simulated time over all rounds, s.
    pub sim_time_s: f64,
    /// Largest linear speed at the end, m/s.
    pub max_linvel_m_s: f64,
    /// Largest angular speed at the end, rad/s.
    pub max_angvel_rad_s: f64,
    /// Whether the last round came to rest (rather than hitting the time limit).
    pub at_rest: bool,
    /// Largest pairwise penetration depth between objects and between objects and the box, m
    /// (exact, from parry's contact query on the physics shapes).
    pub max_penetration_m: f64,
    /// Largest displacement of any object over 0.25 s simulated after settling, m.
    pub drift_m: f64,
    /// Each kept object's displacement over those 0.25 s, m (same order as `kept`).
    pub drift_per_object_m: Vec<f64>,
}

/// The physics shape of an object: the convex hull, or a compound of hulls.
pub fn physics_shape(obj: &ObjectModel) -> Option<SharedShape> {
    let hulls: Vec<SharedShape> = obj
        .hull_parts
        .iter()
        .filter_map(|p| SharedShape::convex_hull(&p.iter().map(point_to_glam).collect::<Vec<_>>()))
        .collect();
    match hulls.len() {
        0 => None,
        1 => hulls.into_iter().next(),
        _ => Some(SharedShape::compound(
            hulls.into_iter().map(|h| (Pose::IDENTITY, h)).collect(),
        )),
    }
}

fn random_rotation<R: Rng>(rng: &mut R) -> UnitQuaternion<f64> {
    // Shoemake's uniform quaternion.
    let (u1, u2, u3): (f64, f64, f64) = (rng.random(), rng.random(), rng.random());
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let t = std::f64::consts::TAU;
    UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        a * (t * u2).sin(),
        a * (t * u2).cos(),
        b * (t * u3).sin(),
        b * (t * u3).cos(),
    ))
}

/// Drops `objects` into the box and lets them settle (see the module docs). Deterministic for a
/// given `rng` state.
pub fn settle<R: Rng>(
    objects: &[ObjectModel],
    bx: &BoxSpec,
    params: &SettleParams,
    rng: &mut R,
) -> Settled {
    let mut w = PhysicsWorld::new();
    w.gravity = Vector::new(0.0, 0.0, -9.81);
    {
        let ip = &mut w.integration_parameters;
        ip.dt = params.dt_s as f32;
        ip.num_solver_iterations = params.substeps.max(1);
        ip.friction_model = FrictionModel::Coulomb;
        ip.contact_recycling = false;
        ip.contact_softness = SpringCoefficients::new(300.0, 10.0);
        ip.static_contact_softness = SpringCoefficients::new(600.0, 10.0);
    }
    let fr = params.friction as f32;
    // Table and box.
    w.insert(
        RigidBodyBuilder::fixed().translation(Vector::new(0.0, 0.0, -0.05)),
        ColliderBuilder::cuboid(1.0, 1.0, 0.05).friction(fr),
    );
    let mut fixed_cols = Vec::new();
    for (c, h) in bx.slabs() {
        let (_, col) = w.insert(
            RigidBodyBuilder::fixed().translation(Vector::new(c.x as f32, c.y as f32, c.z as f32)),
            ColliderBuilder::cuboid(h.x as f32, h.y as f32, h.z as f32).friction(fr),
        );
        fixed_cols.push(col);
    }
    let shapes: Vec<Option<SharedShape>> = objects.iter().map(physics_shape).collect();
    // Largest first, so boxes lie under small things as a packer would leave them.
    let mut order: Vec<usize> = (0..objects.len())
        .filter(|&i| shapes[i].is_some())
        .collect();
    order.sort_by(|&a, &b| {
        objects[b]
            .mesh
            .volume()
            .total_cmp(&objects[a].mesh.volume())
            .then(a.cmp(&b))
    });

    let mut handles: Vec<Option<(RigidBodyHandle, ColliderHandle)>> = vec![None; objects.len()];
    let mut pending = order.clone();
    let mut sim_time = 0.0;
    let mut at_rest = false;
    let rim = bx.wall_m + bx.inner_size_m[2];
    for round in 0..=params.max_rounds {
        if pending.is_empty() {
            break;
        }
        for &i in &pending {
            let o = &objects[i];
            let rot = random_rotation(rng);
            // Anywhere its footprint (in the drawn orientation) fits between the walls, 5 mm clear.
            let [lx, ly, _] = bx.inner_size_m;
            let (mut lo, mut hi) = (
                Vector3::repeat(f64::INFINITY),
                Vector3::repeat(f64::NEG_INFINITY),
            );
            for p in o.hull_parts.iter().flatten() {
                let q = rot * (p - o.com_local);
                lo = lo.inf(&q);
                hi = hi.sup(&q);
            }
            let span = |half: f64, lo: f64, hi: f64, rng: &mut R| {
                let (a, b) = (-half + 0.005 - lo, half - 0.005 - hi);
                if a < b { rng.random_range(a..=b) } else { 0.0 }
            };
            let x = span(lx / 2.0, lo.x, hi.x, rng);
            let y = span(ly / 2.0, lo.y, hi.y, rng);
            // Just above the rim or the top of the pile, whichever is higher: a short drop, as
            // when a person drops things into a box one at a time.
            let top = w
                .colliders
                .iter()
                .filter(|(_, c)| c.parent().is_some_and(|b| w.bodies[b].is_dynamic()))
                .map(|(_, c)| f64::from(c.compute_aabb().maxs.z))
                .fold(rim, f64::max);
            let com_world = Point3::new(x, y, top - lo.z + 0.01);
            let t = com_world - rot * o.com_local;
            let iso = Isometry3::from_parts(Translation3::from(t), rot);
            let shape = shapes[i].clone().expect("filtered above");
            let h = w.insert(
                RigidBodyBuilder::dynamic()
                    .pose(pose_to_glam(&iso))
                    .angular_damping(params.angular_damping as f32)
                    .linear_damping(params.linear_damping as f32),
                ColliderBuilder::new(shape)
                    .mass(o.mass_kg as f32)
                    .friction(fr),
            );
            handles[i] = Some(h);
            let steps = (params.drop_interval_s / params.dt_s).ceil() as usize;
            for _ in 0..steps {
                w.step();
            }
            sim_time += steps as f64 * params.dt_s;
        }
        let (t, rest) = run_until_rest(&mut w, params);
        sim_time += t;
        at_rest = rest;
        // Objects outside the box: re-drop them next round, or remove them after the last.
        let mut outside = Vec::new();
        for &i in &pending {
            let Some((bh, _)) = handles[i] else { continue };
            let iso = pose_from_glam(w.bodies[bh].position());
            let inside = objects[i]
                .hull_parts
                .iter()
                .flatten()
                .all(|p| bx.contains_xy(&(iso * p), 0.002));
            if !inside {
                outside.push(i);
                w.remove_body_with_colliders(bh, true);
                handles[i] = None;
            }
        }
        // Objects left interpenetrating another by more than the tolerance (a thin tip wedged
        // into a hull): the smaller of the pair is dropped again.
        let live: Vec<usize> = order
            .iter()
            .copied()
            .filter(|&i| handles[i].is_some() && !outside.contains(&i))
            .collect();
        for (a, &i) in live.iter().enumerate() {
            for &j in &live[a + 1..] {
                if outside.contains(&i) || outside.contains(&j) {
                    continue;
                }
                let (ci, cj) = (
                    &w.colliders[handles[i].unwrap().1],
                    &w.colliders[handles[j].unwrap().1],
                );
                let deep = rapier3d::parry::query::contact(
                    ci.position(),
                    ci.shape(),
                    cj.position(),
                    cj.shape(),
                    0.0,
                )
                .ok()
                .flatten()
                .is_some_and(|c| -f64::from(c.dist) > params.max_penetration_m);
                if deep {
                    // `order` is largest first, so `j` is the smaller.
                    outside.push(j);
                    w.remove_body_with_colliders(handles[j].unwrap().0, true);
                    handles[j] = None;
                }
            }
        }
        // Also any earlier-placed object pushed out.
        for &i in &order {
            if outside.contains(&i) {
                continue;
            }
            let Some((bh, _)) = handles[i] else { continue };
            let iso = pose_from_glam(w.bodies[bh].position());
            if !objects[i]
                .hull_parts
                .iter()
                .flatten()
                .all(|p| bx.contains_xy(&(iso * p), 0.002))
            {
                outside.push(i);
                w.remove_body_with_colliders(bh, true);
                handles[i] = None;
            }
        }
        pending = if round < params.max_rounds {
            outside
        } else {
            Vec::new()
        };
        if !pending.is_empty() {
            // Let what is left come to rest with the others removed before re-dropping.
            for b in w.bodies.iter_mut() {
                b.1.wake_up(true);
            }
        }
    }
    if !at_rest {
        // Something still creeps or jitters (a box sliding down a wall, a contact chattering):
        // bleed the energy with heavy damping for a while, then give normal damping back.
        let set_damping = |w: &mut PhysicsWorld, lin: f64, ang: f64| {
            for (_, b) in w.bodies.iter_mut() {
                if b.is_dynamic() {
                    b.set_linear_damping(lin as f32);
                    b.set_angular_damping(ang as f32);
                }
            }
        };
        set_damping(&mut w, 20.0, 20.0);
        let heavy = SettleParams {
            max_time_s: 2.0,
            ..*params
        };
        let (t, _) = run_until_rest(&mut w, &heavy);
        sim_time += t;
        set_damping(&mut w, params.linear_damping, params.angular_damping);
        // Light cylinders (markers) lying on a flat floor can keep rolling to and fro in rapier
        // (its line contacts feed energy in, shared/notes/rapier-grasp.md pitfall 9); any pose
        // along such a roll is a rest pose, so slow movers are put to sleep where they are.
        for (_, b) in w.bodies.iter_mut() {
            if b.is_dynamic()
                && f64::from(b.linvel().length()) < 0.05
                && f64::from(b.angvel().length()) < 2.0
            {
                b.sleep();
            }
        }
        let (t, rest) = run_until_rest(
            &mut w,
            &SettleParams {
                max_time_s: 1.0,
                ..*params
            },
        );
        sim_time += t;
        at_rest = rest;
    }

    let mut kept: Vec<usize> = Vec::new();
    let mut poses_world: Vec<Isometry3<f64>> = Vec::new();
    let mut drift_per_object_m: Vec<f64> = Vec::new();
    let (mut max_v, mut max_w) = (0.0f64, 0.0f64);
    let (mut drift, mut max_pen) = (0.0f64, 0.0f64);
    // Up to three passes: an object found wedged into another deeper than
    // `max_penetration_m` (a thin tip inside a hull, which rapier can leave behind) is removed
    // and the rest settles again.
    for pass in 0..3 {
        kept = (0..objects.len())
            .filter(|&i| handles[i].is_some())
            .collect();
        let pose_of = |w: &PhysicsWorld, h: RigidBodyHandle| pose_from_glam(w.bodies[h].position());
        // Verify the rest: simulate 0.25 s more and measure how far anything moves. Something that
        // went to sleep balanced on an edge can start again; then settle on and check once more.
        let steps = (0.25 / params.dt_s).ceil() as usize;
        let tol = params.rest_linvel_m_s * 0.25;
        for check in 0..4 {
            poses_world = kept
                .iter()
                .map(|&i| pose_of(&w, handles[i].unwrap().0))
                .collect();
            (max_v, max_w) = (0.0, 0.0);
            for &i in &kept {
                let b = &w.bodies[handles[i].unwrap().0];
                max_v = max_v.max(f64::from(b.linvel().length()));
                max_w = max_w.max(f64::from(b.angvel().length()));
            }
            for _ in 0..steps {
                w.step();
            }
            sim_time += 0.25;
            drift_per_object_m = kept
                .iter()
                .zip(&poses_world)
                .map(|(&i, p0)| {
                    let c = objects[i].com_local;
                    ((pose_of(&w, handles[i].unwrap().0) * c) - (p0 * c)).norm()
                })
                .collect();
            if drift_per_object_m.iter().all(|&d| d < tol) || check == 3 {
                break;
            }
            let (t, rest) = run_until_rest(&mut w, params);
            sim_time += t;
            at_rest = rest;
        }
        drift = drift_per_object_m.iter().copied().fold(0.0, f64::max);
        // Penetration (exact, parry) among objects and against the box, at the reported poses.
        max_pen = 0.0f64;
        let mut worst_pair: Option<(usize, usize, f64)> = None;
        let shapes: Vec<SharedShape> = kept
            .iter()
            .map(|&i| w.colliders[handles[i].unwrap().1].shared_shape().clone())
            .collect();
        let glam_poses: Vec<Pose> = poses_world.iter().map(pose_to_glam).collect();
        let fixed: Vec<(Pose, SharedShape)> = fixed_cols
            .iter()
            .map(|&c| {
                (
                    *w.colliders[c].position(),
                    w.colliders[c].shared_shape().clone(),
                )
            })
            .collect();
        for a in 0..shapes.len() {
            let others = (a + 1..shapes.len())
                .map(|b| (Some(b), glam_poses[b], shapes[b].clone()))
                .chain(fixed.iter().cloned().map(|(p, s)| (None, p, s)));
            for (b_obj, pb, sb) in others {
                if let Ok(Some(c)) = rapier3d::parry::query::contact(
                    &glam_poses[a],
                    shapes[a].as_ref(),
                    &pb,
                    sb.as_ref(),
                    0.0,
                ) {
                    let pen = -f64::from(c.dist);
                    max_pen = max_pen.max(pen);
                    if let Some(b) = b_obj
                        && pen > params.max_penetration_m
                        && worst_pair.is_none_or(|w| pen > w.2)
                    {
                        worst_pair = Some((a, b, pen));
                    }
                }
            }
        }
        match worst_pair {
            Some((a, b, _)) if pass < 2 => {
                // Remove the smaller object of the pair.
                let (ia, ib) = (kept[a], kept[b]);
                let a_idx = if objects[ia].mesh.volume() < objects[ib].mesh.volume() {
                    ia
                } else {
                    ib
                };
                w.remove_body_with_colliders(handles[a_idx].unwrap().0, true);
                handles[a_idx] = None;
                for (_, body) in w.bodies.iter_mut() {
                    body.wake_up(true);
                }
                let (t, rest) = run_until_rest(&mut w, params);
                sim_time += t;
                at_rest = rest;
            }
            _ => break,
        }
    }
    Settled {
        kept,
        poses_world,
        sim_time_s: sim_time,
        max_linvel_m_s: max_v,
        max_angvel_rad_s: max_w,
        at_rest,
        max_penetration_m: max_pen,
        drift_m: drift,
        drift_per_object_m,
    }
}

/// Steps until every dynamic body is at rest for `rest_time_s` or `max_time_s` passes; returns
/// the simulated time and whether it came to rest.
fn run_until_rest(w: &mut PhysicsWorld, p: &SettleParams) -> (f64, bool) {
    let need = (p.rest_time_s / p.dt_s).ceil() as usize;
    let max_steps = (p.max_time_s / p.dt_s).ceil() as usize;
    let mut calm = 0;
    for step in 1..=max_steps {
        w.step();
        let moving = w.bodies.iter().any(|(_, b)| {
            b.is_dynamic()
                && (f64::from(b.linvel().length()) > p.rest_linvel_m_s
                    || f64::from(b.angvel().length()) > p.rest_angvel_rad_s)
        });
        calm = if moving { 0 } else { calm + 1 };
        if calm >= need && step as f64 * p.dt_s > 0.3 {
            return (step as f64 * p.dt_s, true);
        }
    }
    (max_steps as f64 * p.dt_s, false)
}
