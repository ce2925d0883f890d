//! Dropping objects into an open box and letting them settle, with rapier3d.
//!
//! World frame: `z` up, table top at `z = 0`, the box standing on the table with its inner floor
//! centred on the `z` axis at `z = wall_m`. Objects are their convex physics parts
//! ([`super::parts`]: frustum pieces of a lathe, hulls of a tube's stretches) with the mass of
//! their true mesh. They are dropped from random orientations above the box, the largest first,
//! and simulated (single-threaded, so the result is the same bit for bit for a given seed), one
//! at a time [`SettleParams::drop_interval_s`] apart from just above the rim or the pile, until
//! every body is slower than [`SettleParams::rest_linvel_m_s`] and
//! [`SettleParams::rest_angvel_rad_s`] for [`SettleParams::rest_time_s`]. Objects that end outside
//! the box are dropped again (up to [`SettleParams::max_rounds`] times), then left out of the
//! scene.
//!
//! Then the final passes: every body is woken and the pile watched for
//! [`SettleParams::watch_time_s`]. What left the box or is wedged is removed and the rest settles
//! again; the pile is at rest ([`Settled::at_rest`]) when no point of any object moved more than
//! [`SettleParams::max_rest_drift_m`] in the watch, with gravity and every contact acting on every
//! body. Nothing is ever put to sleep by hand: in rapier 0.36.1 `RigidBody::sleep()` sets the
//! body's sleep flag without telling the island manager, so the body keeps integrating gravity
//! while the narrow phase stops handing its contacts with fixed bodies to the solver, and it
//! falls through the floor (issue 11: `--seed 7002` put 9 of 11 objects 1 km below the box that
//! way). rapier's own island sleeping is consistent and stays on.
//!
//! Contacts follow the measured recommendations for rapier 0.36 (`shared/notes/rapier-grasp.md`):
//! contact recycling off and stiff contact softness (300 Hz, 600 Hz against fixed bodies), which
//! keeps interpenetration well under a millimetre.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, RngExt};
use rapier3d::prelude::*;

use super::objects::ObjectModel;
use crate::container::BoxSpec;
use crate::math::{pose_from_glam, pose_to_glam};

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
    /// A kept object's physics parts may reach this far past the inner walls or below the inner
    /// floor, m (default 0.002: contact softness lets a resting body sink a little).
    pub inside_tol_m: f64,
    /// Simulated time over which the settled pile is watched with every body awake, s
    /// (default 0.25). An object whose parts move more than `rest_linvel_m_s` × this is not at
    /// rest.
    pub watch_time_s: f64,
    /// Final passes: watch, remove what left the box or is wedged, settle again (default 4).
    pub max_final_passes: usize,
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
            inside_tol_m: 0.002,
            watch_time_s: 0.25,
            max_final_passes: 4,
        }
    }
}

impl SettleParams {
    /// The largest displacement of any point of a resting object over the watch, m.
    pub fn max_rest_drift_m(&self) -> f64 {
        self.rest_linvel_m_s * self.watch_time_s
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
    /// Whether the last watch found every kept object at rest, inside the box and not wedged
    /// (every body awake, so gravity and every contact act on it).
    pub at_rest: bool,
    /// Largest pairwise penetration depth between objects and between objects and the box, m
    /// (exact, from parry's contact query on the physics shapes).
    pub max_penetration_m: f64,
    /// Largest displacement of any object's points over the last watch, m.
    pub drift_m: f64,
    /// Each kept object's largest physics-part vertex displacement over the last watch, m (same
    /// order as `kept`).
    pub drift_per_object_m: Vec<f64>,
}

/// The physics shape of an object (see [`super::parts::physics_shape`]).
pub use super::parts::physics_shape;

/// How far a world point lies outside the box's inner space (past a wall or below the inner
/// floor), m; 0 inside. The open top does not count.
pub fn outside_by_m(bx: &BoxSpec, p: &Point3<f64>) -> f64 {
    let [lx, ly, _] = bx.inner_size_m;
    (p.x.abs() - lx / 2.0)
        .max(p.y.abs() - ly / 2.0)
        .max(bx.wall_m - p.z)
        .max(0.0)
}

/// The farthest any physics-part vertex of `obj` at `pose` lies outside the box, m, with that
/// vertex (world frame).
pub fn object_outside_by_m(
    obj: &ObjectModel,
    pose: &Isometry3<f64>,
    bx: &BoxSpec,
) -> (f64, Point3<f64>) {
    obj.hull_parts
        .iter()
        .flatten()
        .map(|p| {
            let q = pose * p;
            (outside_by_m(bx, &q), q)
        })
        .fold(
            (0.0, Point3::origin()),
            |a, b| if b.0 > a.0 { b } else { a },
        )
}

/// How far the farthest-moving physics-part vertex of `obj` moves from pose `p0` to `p1`, m.
pub fn max_displacement_m(obj: &ObjectModel, p0: &Isometry3<f64>, p1: &Isometry3<f64>) -> f64 {
    obj.hull_parts
        .iter()
        .flatten()
        .map(|p| (p1 * p - p0 * p).norm())
        .fold(0.0, f64::max)
}

/// A world with the table and the box (fixed bodies), gravity `−z` and the contact settings of
/// the module docs. Returns the world and the box slabs' colliders.
pub fn new_world(bx: &BoxSpec, params: &SettleParams) -> (PhysicsWorld, Vec<ColliderHandle>) {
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
    w.insert(
        RigidBodyBuilder::fixed().translation(Vector::new(0.0, 0.0, -0.05)),
        ColliderBuilder::cuboid(1.0, 1.0, 0.05).friction(fr),
    );
    let mut slabs = Vec::new();
    for (c, h) in bx.slabs() {
        let (_, col) = w.insert(
            RigidBodyBuilder::fixed().translation(Vector::new(c.x as f32, c.y as f32, c.z as f32)),
            ColliderBuilder::cuboid(h.x as f32, h.y as f32, h.z as f32).friction(fr),
        );
        slabs.push(col);
    }
    (w, slabs)
}

/// Inserts `obj` (its physics `shape`) as a dynamic body at `pose` with the object's mass.
pub fn insert_object(
    w: &mut PhysicsWorld,
    obj: &ObjectModel,
    shape: SharedShape,
    pose: &Isometry3<f64>,
    params: &SettleParams,
) -> (RigidBodyHandle, ColliderHandle) {
    w.insert(
        RigidBodyBuilder::dynamic()
            .pose(pose_to_glam(pose))
            .angular_damping(params.angular_damping as f32)
            .linear_damping(params.linear_damping as f32),
        ColliderBuilder::new(shape)
            .mass(obj.mass_kg as f32)
            .friction(params.friction as f32),
    )
}

/// The deepest interpenetration between colliders, exact (parry's contact query): among the
/// `objects` pairwise and of each against the `fixed` colliders. Returns the depth (m, 0 when
/// nothing interpenetrates) and the pair: `(a, Some(b))` two objects (indices into `objects`),
/// `(a, None)` an object against a fixed collider.
pub fn deepest_penetration(
    w: &PhysicsWorld,
    objects: &[ColliderHandle],
    fixed: &[ColliderHandle],
) -> (f64, Option<(usize, Option<usize>)>) {
    let depth = |a: ColliderHandle, b: ColliderHandle| {
        let (ca, cb) = (&w.colliders[a], &w.colliders[b]);
        rapier3d::parry::query::contact(ca.position(), ca.shape(), cb.position(), cb.shape(), 0.0)
            .ok()
            .flatten()
            .map_or(0.0, |c| -f64::from(c.dist))
    };
    let mut worst = (0.0f64, None);
    for (i, &a) in objects.iter().enumerate() {
        let others = objects[i + 1..]
            .iter()
            .enumerate()
            .map(|(k, &b)| (b, Some(i + 1 + k)))
            .chain(fixed.iter().map(|&b| (b, None)));
        for (b, j) in others {
            let d = depth(a, b);
            if d > worst.0 {
                worst = (d, Some((i, j)));
            }
        }
    }
    worst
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

fn pose_of(w: &PhysicsWorld, h: RigidBodyHandle) -> Isometry3<f64> {
    pose_from_glam(w.bodies[h].position())
}

fn step_for(w: &mut PhysicsWorld, time_s: f64, params: &SettleParams) -> f64 {
    let steps = (time_s / params.dt_s).ceil() as usize;
    for _ in 0..steps {
        w.step();
    }
    steps as f64 * params.dt_s
}

fn set_damping(w: &mut PhysicsWorld, lin: f64, ang: f64) {
    for (_, b) in w.bodies.iter_mut() {
        if b.is_dynamic() {
            b.set_linear_damping(lin as f32);
            b.set_angular_damping(ang as f32);
        }
    }
}

fn wake_all(w: &mut PhysicsWorld) {
    for (_, b) in w.bodies.iter_mut() {
        if b.is_dynamic() {
            b.wake_up(true);
        }
    }
}

/// Drops `objects` into the box and lets them settle (see the module docs). Deterministic for a
/// given `rng` state.
pub fn settle<R: Rng>(
    objects: &[ObjectModel],
    bx: &BoxSpec,
    params: &SettleParams,
    rng: &mut R,
) -> Settled {
    let (mut w, fixed_cols) = new_world(bx, params);
    let shapes: Vec<Option<SharedShape>> = objects
        .iter()
        .map(|o| physics_shape(&o.hull_parts))
        .collect();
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
    let remove = |w: &mut PhysicsWorld, h: &mut Option<(RigidBodyHandle, ColliderHandle)>| {
        if let Some((bh, _)) = h.take() {
            w.remove_body_with_colliders(bh, true);
        }
    };
    let outside = |w: &PhysicsWorld, i: usize, h: RigidBodyHandle| {
        object_outside_by_m(&objects[i], &pose_of(w, h), bx).0 > params.inside_tol_m
    };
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
            handles[i] = Some(insert_object(&mut w, o, shape, &iso, params));
            sim_time += step_for(&mut w, params.drop_interval_s, params);
        }
        let (t, rest) = run_until_rest(&mut w, params);
        sim_time += t;
        at_rest = rest;
        // Objects outside the box (this round's and any earlier one pushed out): re-drop them
        // next round, or remove them after the last.
        let mut out: Vec<usize> = order
            .iter()
            .copied()
            .filter(|&i| handles[i].is_some_and(|(bh, _)| outside(&w, i, bh)))
            .collect();
        for &i in &out {
            remove(&mut w, &mut handles[i]);
        }
        // Objects left interpenetrating another by more than the tolerance (a thin tip wedged
        // into a hull): the smaller of the pair is dropped again, deepest pair first.
        loop {
            let live: Vec<usize> = order
                .iter()
                .copied()
                .filter(|&i| handles[i].is_some())
                .collect();
            let cols: Vec<ColliderHandle> = live.iter().map(|&i| handles[i].unwrap().1).collect();
            match deepest_penetration(&w, &cols, &[]) {
                (d, Some((a, Some(b)))) if d > params.max_penetration_m => {
                    // `live` is largest first, so `b` is the smaller.
                    let j = live[a.max(b)];
                    remove(&mut w, &mut handles[j]);
                    out.push(j);
                }
                _ => break,
            }
        }
        pending = if round < params.max_rounds {
            out
        } else {
            Vec::new()
        };
        if !pending.is_empty() {
            // Let what is left come to rest with the others removed before re-dropping.
            wake_all(&mut w);
        }
    }
    if !at_rest {
        // Something still creeps or jitters (a box sliding down a wall, a contact chattering):
        // bleed the energy with heavy damping for a while, then give normal damping back. The
        // final watch below, at normal damping, decides whether the pile really rests.
        set_damping(&mut w, 20.0, 20.0);
        let heavy = SettleParams {
            max_time_s: 2.0,
            ..*params
        };
        sim_time += run_until_rest(&mut w, &heavy).0;
        set_damping(&mut w, params.linear_damping, params.angular_damping);
        sim_time += run_until_rest(
            &mut w,
            &SettleParams {
                max_time_s: 1.0,
                ..*params
            },
        )
        .0;
    }

    // Final passes. Every body is woken (a body rapier put to sleep is not simulated, so it
    // would pass any watch) and watched for `watch_time_s`: what moves more than
    // `max_rest_drift_m` is not at rest, what left the box or is wedged into another object or
    // into the box is removed, and the rest settles again.
    final_passes(
        &mut w,
        objects,
        &mut handles,
        &order,
        &fixed_cols,
        bx,
        params,
        sim_time,
    )
}

/// The settle's final passes (see [`settle`]) on `w`, which holds `objects[i]` as `handles[i]`
/// (`order`: largest first); `sim_time` is the time simulated before them.
#[allow(clippy::too_many_arguments)]
fn final_passes(
    w: &mut PhysicsWorld,
    objects: &[ObjectModel],
    handles: &mut [Option<(RigidBodyHandle, ColliderHandle)>],
    order: &[usize],
    fixed_cols: &[ColliderHandle],
    bx: &BoxSpec,
    params: &SettleParams,
    mut sim_time: f64,
) -> Settled {
    let remove = |w: &mut PhysicsWorld, h: &mut Option<(RigidBodyHandle, ColliderHandle)>| {
        if let Some((bh, _)) = h.take() {
            w.remove_body_with_colliders(bh, true);
        }
    };
    let outside = |w: &PhysicsWorld, i: usize, h: RigidBodyHandle| {
        object_outside_by_m(&objects[i], &pose_of(w, h), bx).0 > params.inside_tol_m
    };
    let mut kept: Vec<usize> = Vec::new();
    let mut poses_world: Vec<Isometry3<f64>> = Vec::new();
    let mut drift_per_object_m: Vec<f64> = Vec::new();
    let (mut max_v, mut max_w, mut max_pen) = (0.0f64, 0.0f64, 0.0f64);
    let mut at_rest = false;
    for pass in 0..params.max_final_passes.max(1) {
        kept = order
            .iter()
            .copied()
            .filter(|&i| handles[i].is_some())
            .collect();
        kept.sort_unstable();
        wake_all(w);
        let before: Vec<Isometry3<f64>> = kept
            .iter()
            .map(|&i| pose_of(w, handles[i].unwrap().0))
            .collect();
        sim_time += step_for(w, params.watch_time_s, params);
        poses_world = kept
            .iter()
            .map(|&i| pose_of(w, handles[i].unwrap().0))
            .collect();
        drift_per_object_m = kept
            .iter()
            .zip(before.iter().zip(&poses_world))
            .map(|(&i, (p0, p1))| max_displacement_m(&objects[i], p0, p1))
            .collect();
        (max_v, max_w) = (0.0, 0.0);
        for &i in &kept {
            let b = &w.bodies[handles[i].unwrap().0];
            max_v = max_v.max(f64::from(b.linvel().length()));
            max_w = max_w.max(f64::from(b.angvel().length()));
        }
        let cols: Vec<ColliderHandle> = kept.iter().map(|&i| handles[i].unwrap().1).collect();
        let (pen, pair) = deepest_penetration(w, &cols, fixed_cols);
        max_pen = pen;
        let mut gone: Vec<usize> = kept
            .iter()
            .copied()
            .filter(|&i| outside(w, i, handles[i].unwrap().0))
            .collect();
        if let (true, Some((a, b))) = (pen > params.max_penetration_m, pair) {
            // Wedged: the smaller of two objects, or an object sunk into the box.
            let j = match b {
                Some(b) if objects[kept[b]].mesh.volume() < objects[kept[a]].mesh.volume() => {
                    kept[b]
                }
                _ => kept[a],
            };
            if !gone.contains(&j) {
                gone.push(j);
            }
        }
        let still = drift_per_object_m
            .iter()
            .all(|&d| d <= params.max_rest_drift_m());
        if gone.is_empty() && still {
            at_rest = true;
            break;
        }
        if pass + 1 == params.max_final_passes.max(1) {
            break;
        }
        for &j in &gone {
            remove(w, &mut handles[j]);
        }
        wake_all(w);
        if pass > 0 {
            // Settling on at normal damping did not stop it: bleed energy first.
            set_damping(w, 20.0, 20.0);
            sim_time += run_until_rest(
                w,
                &SettleParams {
                    max_time_s: 2.0,
                    ..*params
                },
            )
            .0;
            set_damping(w, params.linear_damping, params.angular_damping);
        }
        sim_time += run_until_rest(w, params).0;
    }
    Settled {
        drift_m: drift_per_object_m.iter().copied().fold(0.0, f64::max),
        kept,
        poses_world,
        sim_time_s: sim_time,
        max_linvel_m_s: max_v,
        max_angvel_rad_s: max_w,
        at_rest,
        max_penetration_m: max_pen,
        drift_per_object_m,
    }
}

/// Lets objects already in the box settle again from the poses they are at (after one was lifted
/// out, say): `present` lists `(index into objects, world pose)`. The same world, contacts and
/// final passes as [`settle`] (what leaves the box or is wedged is removed), without the drop:
/// every body is woken and stepped until at rest, heavily damped for a while if it creeps. No
/// randomness: the same input gives the same result bit for bit.
pub fn resettle(
    objects: &[ObjectModel],
    present: &[(usize, Isometry3<f64>)],
    bx: &BoxSpec,
    params: &SettleParams,
) -> Settled {
    let (mut w, fixed_cols) = new_world(bx, params);
    let mut handles: Vec<Option<(RigidBodyHandle, ColliderHandle)>> = vec![None; objects.len()];
    for (i, pose) in present {
        let Some(shape) = physics_shape(&objects[*i].hull_parts) else {
            continue;
        };
        handles[*i] = Some(insert_object(&mut w, &objects[*i], shape, pose, params));
    }
    let mut order: Vec<usize> = (0..objects.len())
        .filter(|&i| handles[i].is_some())
        .collect();
    order.sort_by(|&a, &b| {
        objects[b]
            .mesh
            .volume()
            .total_cmp(&objects[a].mesh.volume())
            .then(a.cmp(&b))
    });
    let (mut sim_time, rest) = run_until_rest(&mut w, params);
    if !rest {
        set_damping(&mut w, 20.0, 20.0);
        sim_time += run_until_rest(
            &mut w,
            &SettleParams {
                max_time_s: 2.0,
                ..*params
            },
        )
        .0;
        set_damping(&mut w, params.linear_damping, params.angular_damping);
    }
    final_passes(
        &mut w,
        objects,
        &mut handles,
        &order,
        &fixed_cols,
        bx,
        params,
        sim_time,
    )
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
