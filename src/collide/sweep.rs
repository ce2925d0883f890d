//! Sweeps: the gripper opened to a width, moved along a straight approach from a retreated pose
//! to a hand pose, against the [`Scene`].
//!
//! Each gripper shape's whole swept volume is tested, not samples of it: the volume a convex
//! piece sweeps along the straight approach is the convex hull of the piece at both ends, and
//! [`exact::sweep_intersects`] tests it exactly in f64 against the depth mesh's triangles and the
//! container's boxes; with no approach the question is an intersection test at the hand pose.
//! The first contact along the sweep ([`Scene::first_impact`]) is found by bisecting the
//! travelled fraction with that exact test, to [`TOI_STEP_M`] of travel. The clearance
//! ([`Scene::clearance`]) is the exact f64 distance from each piece's swept hull to the scene
//! (GJK's distance algorithm, [`exact::Pieces::sweep_nearest`]), and [`Scene::explain`] reports
//! the exact first impact and the obstacle's nearest point. parry's shape cast (`cast_shapes`)
//! shares the GJK that reports touches millimetres apart (see [`exact`]); it is used only for a
//! gripper shape that is not convex pieces (a cylinder).

use nalgebra::{Isometry3, Vector3};
use parry3d::math::{Pose, Vector};
use parry3d::query::{ShapeCastHit, ShapeCastOptions, Unsupported, cast_shapes};
use parry3d::shape::{Shape, SharedShape};

use super::{Scene, exact};
use crate::gripper::Gripper;
use crate::math::{pose_from_glam, pose_to_glam, to_glam};

/// Resolution of [`Scene::first_impact`]'s bisection, metres of travel.
pub const TOI_STEP_M: f64 = 5e-5;

/// One gripper shape on the straight approach to a hand pose: it moves from `start` by `travel`
/// (camera frame, metres) and ends at `end`, its pose at the grasp.
struct ShapeSweep {
    /// Index in [`Gripper::shapes_at`].
    index: usize,
    shape: SharedShape,
    start: Pose,
    end: Pose,
    travel: Vector,
    /// `start` and `travel` in f64, for the exact tests.
    start64: Isometry3<f64>,
    travel64: Vector3<f64>,
    /// The shape at `start` as convex pieces (placed on first use), when it is convex.
    pieces: std::cell::OnceCell<Option<exact::Pieces>>,
}

/// The sweep set-up every query shares: the gripper opened to `opening_m` at `hand`
/// (camera ← hand), each of its shapes moved back along the hand's `+z` by `approach_m`, in
/// [`Gripper::shapes_at`] order (palm first).
fn sweeps(
    gripper: &Gripper,
    hand: &Isometry3<f64>,
    opening_m: f64,
    approach_m: f64,
) -> Vec<ShapeSweep> {
    let z = hand.rotation * Vector3::z();
    let travel = to_glam(&(z * approach_m));
    let back = Isometry3::from_parts(
        (hand.translation.vector - z * approach_m).into(),
        hand.rotation,
    );
    gripper
        .shapes_at(opening_m)
        .into_iter()
        .enumerate()
        .map(|(index, (local, shape))| {
            let start64 = back * local;
            let start = pose_to_glam(&start64);
            let end = Pose::from_parts(start.translation + travel, start.rotation);
            ShapeSweep {
                index,
                shape,
                start,
                end,
                travel,
                pieces: std::cell::OnceCell::new(),
                start64,
                travel64: z * approach_m,
            }
        })
        .collect()
}

impl ShapeSweep {
    /// True when the shape does not move (then the question is an intersection at `end`).
    fn still(&self) -> bool {
        self.travel.length_squared() == 0.0
    }

    /// parry's cast of this sweep against `other` at `pose2` (fixed). It reports a shape that
    /// starts penetrating at `t = 0` and one that ends touching at `t ≤ 1`, so it covers the
    /// grasp pose too.
    fn cast(
        &self,
        pose2: &Pose,
        other: &dyn Shape,
        opts: ShapeCastOptions,
    ) -> Result<Option<ShapeCastHit>, Unsupported> {
        let shape = self.shape.as_ref();
        cast_shapes(
            &self.start,
            self.travel,
            shape,
            pose2,
            Vector::ZERO,
            other,
            opts,
        )
    }

    /// The shape at `start` as convex pieces, when it is convex.
    fn pieces(&self) -> Option<&exact::Pieces> {
        self.pieces
            .get_or_init(|| exact::Pieces::of(self.shape.as_ref(), &self.start64))
            .as_ref()
    }

    /// For a shape that is not convex pieces: the largest of 0.5, 1, 2, … mm below `cap` by
    /// which its sweep stays apart from `other` (parry's shape cast), 0 when none.
    fn cast_clearance(&self, pose2: &Pose, other: &dyn Shape, cap: f64) -> f64 {
        let mut best = 0.0;
        let mut d = 0.0005f32;
        while f64::from(d) <= cap + 1e-9 {
            let opts = ShapeCastOptions {
                max_time_of_impact: 1.0,
                target_distance: d,
                ..Default::default()
            };
            if !matches!(self.cast(pose2, other, opts), Ok(None)) {
                break;
            }
            best = f64::from(d);
            d *= 2.0;
        }
        best
    }

    /// For a shape that is not convex pieces: parry's witness point on `other` at first contact.
    fn cast_witness(&self, pose2: &Pose, other: &dyn Shape) -> Option<[f64; 3]> {
        let opts = ShapeCastOptions {
            max_time_of_impact: 1.0,
            compute_impact_geometry_on_penetration: true,
            ..Default::default()
        };
        let hit = self.cast(pose2, other, opts).ok()??;
        let w = pose2.transform_point(hit.witness2);
        Some([f64::from(w.x), f64::from(w.y), f64::from(w.z)])
    }

    /// Whether the sweep's first `fraction` of the travel touches `other` at `pose2` (exact);
    /// `placed`: `other` at `pose2` already as convex pieces.
    fn touches_within(
        &self,
        fraction: f64,
        pose2: &Isometry3<f64>,
        other: &dyn Shape,
        placed: Option<&exact::Pieces>,
    ) -> bool {
        if let (Some(p), Some(b)) = (self.pieces(), placed) {
            return p.sweep_touches_pieces(&(self.travel64 * fraction), b);
        }
        if let Some(hit) = self
            .pieces()
            .and_then(|p| p.sweep_touches(&(self.travel64 * fraction), other, pose2))
        {
            return hit;
        }
        exact::sweep_intersects(
            self.shape.as_ref(),
            &self.start64,
            &(self.travel64 * fraction),
            other,
            pose2,
        )
    }

    /// Whether the whole sweep (the grasp pose included) touches `other` (exact).
    fn touches(&self, pose2: &Pose, other: &dyn Shape, placed: Option<&exact::Pieces>) -> bool {
        self.touches_within(1.0, &pose_from_glam(pose2), other, placed)
    }

    /// The fraction of the approach travelled at first contact with `other` (0 when it already
    /// touches at the start, or whenever the sweep does not move and it touches at the grasp),
    /// `None` when free: the exact test, bisected to [`TOI_STEP_M`] of travel, a fraction by
    /// which the sweep touches (so at most that much late: a raise computed from it is re-checked
    /// by the caller). A contact more than one step before `stop_below` ends the bisection there
    /// (the caller has no use for the value), reported one step before `stop_below`.
    ///
    /// `touching_at`: a fraction by which the caller already knows the sweep touches `other`
    /// (`None`: nothing known). Touching is monotone in the fraction (the shorter sweep's hull
    /// lies inside the longer one's), so every fraction at or past it touches too: those tests
    /// are not repeated, and the answer is the one the tests would give.
    fn time_of_impact(
        &self,
        pose2: &Pose,
        other: &dyn Shape,
        placed: Option<&exact::Pieces>,
        stop_below: f32,
        touching_at: Option<f64>,
    ) -> Option<f32> {
        let at = pose_from_glam(pose2);
        if self.still() {
            return self.touches_within(0.0, &at, other, placed).then_some(0.0);
        }
        if touching_at.is_none() && !self.touches_within(1.0, &at, other, placed) {
            return None;
        }
        if self.touches_within(0.0, &at, other, placed) {
            return Some(0.0);
        }
        let step = TOI_STEP_M / self.travel64.norm();
        let mut lo = 0.0f64;
        let early = f64::from(stop_below) - step;
        if early > 0.0 && early < 1.0 {
            if touching_at.is_some_and(|k| early >= k)
                || self.touches_within(early, &at, other, placed)
            {
                return Some(early as f32);
            }
            lo = early;
        }
        Some(self.bisect(lo, &at, other, placed, touching_at.unwrap_or(f64::INFINITY)))
    }

    /// The bisection of [`ShapeSweep::time_of_impact`] from `lo` (a fraction by which the sweep
    /// does not touch `other`) to 1 (one by which it does), to [`TOI_STEP_M`] of travel: the
    /// smallest fraction of its halvings that touches. Fractions at or past `touching_at` touch
    /// (monotone) and are not tested.
    fn bisect(
        &self,
        mut lo: f64,
        at: &Isometry3<f64>,
        other: &dyn Shape,
        placed: Option<&exact::Pieces>,
        touching_at: f64,
    ) -> f32 {
        let step = TOI_STEP_M / self.travel64.norm();
        let mut hi = 1.0f64;
        while hi - lo > step {
            let mid = 0.5 * (lo + hi);
            if mid >= touching_at || self.touches_within(mid, at, other, placed) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        hi as f32
    }
}

impl Scene {
    /// What a sweep can touch: the mesh tiles under the image of its swept box (built on first
    /// use; every tile when `all`), then the container's boxes.
    #[allow(clippy::type_complexity)]
    fn obstacles(
        &self,
        s: &ShapeSweep,
        all: bool,
    ) -> Vec<(Obstacle, Pose, &dyn Shape, Option<&exact::Pieces>)> {
        if !all && s.pieces().is_some() {
            // A tile not built yet is built only when the sweep touches its bounds box: one
            // without would add no contact.
            return self.obstacles_by_bounds(s, false);
        }
        let (a, b) = (s.shape.compute_aabb(&s.start), s.shape.compute_aabb(&s.end));
        let (lo, hi) = (a.mins.min(b.mins), a.maxs.max(b.maxs));
        let meshes = self.tiles_meeting(lo, hi, all);
        self.obstacles_of(self.target_tiles_meeting(lo, hi), meshes, lo, hi)
    }

    /// The obstacles of a sweep whose bounds are `lo..hi`, given its target-surface and
    /// depth-mesh tiles: the target's surface first (it is nearest the grasp, so it decides most
    /// often), the hidden pieces under the bounds, the mesh tiles, then the container's boxes.
    #[allow(clippy::type_complexity)]
    fn obstacles_of<'s>(
        &'s self,
        target: Vec<&'s parry3d::shape::TriMesh>,
        meshes: Vec<&'s parry3d::shape::TriMesh>,
        lo: Vector,
        hi: Vector,
    ) -> Vec<(Obstacle, Pose, &'s dyn Shape, Option<&'s exact::Pieces>)> {
        target
            .into_iter()
            .map(|m| (Obstacle::Target, Pose::IDENTITY, m as &dyn Shape, None))
            .chain(
                self.hidden_under(lo, hi)
                    .map(|(h, placed)| (Obstacle::Hidden, Pose::IDENTITY, h, placed)),
            )
            .chain(
                meshes
                    .into_iter()
                    .map(|m| (Obstacle::Mesh, Pose::IDENTITY, m as &dyn Shape, None)),
            )
            .chain(
                self.boxes
                    .iter()
                    .enumerate()
                    .map(|(i, (p, s))| (Obstacle::Box(i), *p, s.as_ref(), None)),
            )
            .collect()
    }

    /// [`Scene::obstacles`] without the mesh tiles (the depth mesh's and the target surface's)
    /// whose bounds box the sweep does not touch (exact, [`ShapeSweep::touches_within`] against
    /// the box grown by the cull margin): every triangle of a tile lies in that box, so a tile
    /// left out has no contact to report, and its mesh is not built. For a sweep of a shape that
    /// is not convex pieces, [`Scene::obstacles`] itself.
    #[allow(clippy::type_complexity)]
    fn obstacles_touching_bounds(
        &self,
        s: &ShapeSweep,
    ) -> Vec<(Obstacle, Pose, &dyn Shape, Option<&exact::Pieces>)> {
        if s.pieces().is_none() {
            return self.obstacles(s, false);
        }
        self.obstacles_by_bounds(s, true)
    }

    /// [`Scene::obstacles_touching_bounds`] for a sweep of convex pieces; with `ask_built`
    /// false, every tile already built is kept as [`Scene::obstacles`] keeps it.
    #[allow(clippy::type_complexity)]
    fn obstacles_by_bounds(
        &self,
        s: &ShapeSweep,
        ask_built: bool,
    ) -> Vec<(Obstacle, Pose, &dyn Shape, Option<&exact::Pieces>)> {
        let (a, b) = (s.shape.compute_aabb(&s.start), s.shape.compute_aabb(&s.end));
        let (lo, hi) = (a.mins.min(b.mins), a.maxs.max(b.maxs));
        let touches_box = |blo: Vector, bhi: Vector| {
            let half = (bhi - blo) * 0.5;
            let centre = (blo + bhi) * 0.5;
            let cuboid = parry3d::shape::Cuboid::new(half);
            let at = Isometry3::translation(
                f64::from(centre.x),
                f64::from(centre.y),
                f64::from(centre.z),
            );
            s.touches_within(1.0, &at, &cuboid, None)
        };
        let target = self.tiles_meeting_where(true, lo, hi, &touches_box, ask_built);
        let meshes = self.tiles_meeting_where(false, lo, hi, &touches_box, ask_built);
        self.obstacles_of(target, meshes, lo, hi)
    }

    /// Whether the gripper opened to `opening_m` collides at `hand` (camera ← hand) or on the
    /// straight approach from `approach_m` back along the hand's `+z`.
    pub fn gripper_collides(
        &self,
        gripper: &Gripper,
        hand: &Isometry3<f64>,
        opening_m: f64,
        approach_m: f64,
    ) -> bool {
        self.gripper_collides_with(gripper, hand, opening_m, approach_m, false)
    }

    /// [`Scene::gripper_collides`], against every tile when `all` (the reference for the tiling).
    pub(super) fn gripper_collides_with(
        &self,
        gripper: &Gripper,
        hand: &Isometry3<f64>,
        opening_m: f64,
        approach_m: f64,
        all: bool,
    ) -> bool {
        // Fingers first (the palm comes first in `shapes_at`): they reach into the clutter and
        // usually decide, and the palm's wide sweep is the costliest query.
        sweeps(gripper, hand, opening_m, approach_m)
            .iter()
            .rev()
            .any(|s| {
                self.obstacles(s, all)
                    .into_iter()
                    .any(|(_, pose2, other, placed)| s.touches(&pose2, other, placed))
            })
    }

    /// The first contact along the straight approach from `approach_m` back to `hand`, as the
    /// fraction of the approach travelled (0: touching at the start, 1: only at the grasp pose);
    /// `None` when the whole sweep is free. Returns as soon as a contact earlier than
    /// `stop_below` is found (the caller has no use for the exact value then).
    pub fn first_impact(
        &self,
        gripper: &Gripper,
        hand: &Isometry3<f64>,
        opening_m: f64,
        approach_m: f64,
        stop_below: f32,
    ) -> Option<f32> {
        let sweeps = sweeps(gripper, hand, opening_m, approach_m);
        let obstacles: Vec<_> = sweeps.iter().map(|s| self.obstacles(s, false)).collect();
        Self::first_impact_of(&sweeps, &obstacles, stop_below)
    }

    /// [`Scene::first_impact`] when it is `stop_below` or later; otherwise some fraction below
    /// `stop_below` (not always the first contact's). A sweep that touches the scene within its
    /// first `stop_below − ` [`TOI_STEP_M`] of travel (one exact test per obstacle of that
    /// shorter sweep) makes `first_impact` return a contact before `stop_below` too: its
    /// bisection tests that same fraction and returns it. Only when none does is the bisection
    /// run, the same as [`Scene::first_impact`]'s.
    ///
    /// `hint`: the shape and obstacle whose contact this found last (kept by the caller across
    /// similar poses), tried first; whether any contact comes that early does not depend on the
    /// order of the tests.
    pub fn first_impact_unless_before(
        &self,
        gripper: &Gripper,
        hand: &Isometry3<f64>,
        opening_m: f64,
        approach_m: f64,
        stop_below: f32,
        hint: &mut ContactHint,
    ) -> Option<f32> {
        let sweeps = sweeps(gripper, hand, opening_m, approach_m);
        // The obstacles of each sweep, found when first needed.
        let mut obstacles: Vec<Option<Vec<_>>> = vec![None; sweeps.len()];
        // `time_of_impact`'s early fraction (the same travel for every shape).
        let early = sweeps
            .first()
            .filter(|s| !s.still())
            .map(|s| f64::from(stop_below) - TOI_STEP_M / s.travel64.norm())
            .filter(|&e| e > 0.0 && e < 1.0);
        if let Some(early) = early {
            let hinted = hint.0.filter(|(i, _)| *i < sweeps.len());
            let touches = |s: &ShapeSweep,
                           (_, pose2, other, placed): &(
                Obstacle,
                Pose,
                &dyn Shape,
                Option<&exact::Pieces>,
            )| {
                s.touches_within(early, &pose_from_glam(pose2), *other, *placed)
            };
            if let Some((i, kind)) = hinted {
                let obs = self.obstacles(&sweeps[i], false);
                let hit = obs
                    .iter()
                    .any(|o| o.0.same_kind(&kind) && touches(&sweeps[i], o));
                obstacles[i] = Some(obs);
                if hit {
                    return Some(early as f32);
                }
            }
            // Fingers first, as in `first_impact`.
            for (i, s) in sweeps.iter().enumerate().rev() {
                let obs = obstacles[i]
                    .take()
                    .unwrap_or_else(|| self.obstacles(s, false));
                let skip = |o: &Obstacle| hinted.is_some_and(|(h, k)| h == i && o.same_kind(&k));
                if let Some(o) = obs.iter().find(|o| !skip(&o.0) && touches(s, o)) {
                    hint.0 = Some((i, o.0));
                    return Some(early as f32);
                }
                obstacles[i] = Some(obs);
            }
        }
        let obstacles: Vec<_> = sweeps
            .iter()
            .zip(obstacles)
            .map(|(s, o)| o.unwrap_or_else(|| self.obstacles(s, false)))
            .collect();
        Self::first_impact_of(&sweeps, &obstacles, stop_below)
    }

    /// [`Scene::first_impact`] of these sweeps, each against its obstacles.
    #[allow(clippy::type_complexity)]
    fn first_impact_of(
        sweeps: &[ShapeSweep],
        obstacles: &[Vec<(Obstacle, Pose, &dyn Shape, Option<&exact::Pieces>)>],
        stop_below: f32,
    ) -> Option<f32> {
        let mut first: Option<f32> = None;
        // Fingers first, as in `gripper_collides_with`.
        for (s, obs) in sweeps.iter().zip(obstacles).rev() {
            for &(_, pose2, other, placed) in obs {
                // Only a contact before the earliest found so far matters.
                if let Some(f) = first
                    && !s.touches_within(f64::from(f), &pose_from_glam(&pose2), other, placed)
                {
                    continue;
                }
                if let Some(t) =
                    s.time_of_impact(&pose2, other, placed, stop_below, first.map(f64::from))
                {
                    let t = first.map_or(t, |f| f.min(t));
                    first = Some(t);
                    if t < stop_below {
                        return first;
                    }
                }
            }
        }
        first
    }

    /// The smallest distance from the gripper opened to `opening_m` to the scene other than
    /// the target (the depth mesh and the container's boxes) over the straight approach from
    /// `approach_m` back to `hand` (the whole swept volume, the grasp pose included), metres, at
    /// most [`CLEARANCE_CAP_M`]: exact in f64 (GJK's distance on each convex piece's swept hull
    /// against each triangle and box, [`exact::Pieces::sweep_nearest`]). A gripper shape that
    /// is not convex pieces (a cylinder) is bounded from below by parry's shape cast instead (the
    /// largest of 0.5, 1, 2, … mm it stays apart by).
    pub fn clearance(
        &self,
        gripper: &Gripper,
        hand: &Isometry3<f64>,
        opening_m: f64,
        approach_m: f64,
    ) -> f64 {
        let mut best = CLEARANCE_CAP_M;
        for s in sweeps(gripper, hand, opening_m, approach_m).iter().rev() {
            let (a, b) = (s.shape.compute_aabb(&s.start), s.shape.compute_aabb(&s.end));
            let grow = Vector::splat(best as f32);
            let (lo, hi) = (a.mins.min(b.mins) - grow, a.maxs.max(b.maxs) + grow);
            let meshes = self
                .tiles_meeting(lo, hi, false)
                .into_iter()
                .map(|m| (Pose::IDENTITY, m as &dyn Shape));
            let boxes = self.boxes.iter().map(|(p, b)| (*p, b.as_ref()));
            for (p2, other) in meshes.chain(boxes) {
                let near = s
                    .pieces()
                    .and_then(|p| p.sweep_nearest(&s.travel64, other, &pose_from_glam(&p2), best));
                match near {
                    Some(Some(n)) => best = best.min(n.distance_m),
                    Some(None) => {}
                    None => best = best.min(s.cast_clearance(&p2, other, best)),
                }
                if best <= 0.0 {
                    return 0.0;
                }
            }
        }
        best
    }

    /// Why a hand pose collides: for each gripper shape (in [`Gripper::shapes_at`] order) that
    /// touches the scene on the straight approach from `approach_m` back, the first contact
    /// along the sweep: the exact first impact of each obstacle ([`TOI_STEP_M`] of travel)
    /// ([`Scene::first_contacts`]), and the obstacle's point nearest the shape one step before it
    /// (exact; when the shape touches already at the start, a point where they overlap).
    /// Diagnostics only (every obstacle is queried, nothing stops early).
    pub fn explain(
        &self,
        gripper: &Gripper,
        hand: &Isometry3<f64>,
        opening_m: f64,
        approach_m: f64,
    ) -> Vec<Hit> {
        let sweeps = sweeps(gripper, hand, opening_m, approach_m);
        self.first_contacts_of(&sweeps, false)
            .into_iter()
            .map(|(s, c, pose2, other)| {
                let before = if s.still() {
                    0.0
                } else {
                    (f64::from(c.time_of_impact) - TOI_STEP_M / s.travel64.norm()).max(0.0)
                };
                let mut at = s.start64;
                at.translation.vector += s.travel64 * before;
                // The shape one step before its first contact is within that step of the
                // obstacle (it touches one step on), so the nearest point lies within
                // `EXPLAIN_NEAR_M` (20 steps): the search stops there and passes over the rest
                // of the obstacle's triangles. The nearest within that cap is the nearest (every
                // triangle it passes over is farther than the nearest point); were it ever
                // farther, the search runs again without the cap.
                let near = |p: &exact::Pieces, cap: f64| {
                    p.sweep_nearest(&Vector3::zeros(), other, &pose_from_glam(&pose2), cap)
                };
                let point = exact::Pieces::of(s.shape.as_ref(), &at)
                    .and_then(|p| match near(&p, EXPLAIN_NEAR_M) {
                        Some(None) => near(&p, f64::INFINITY),
                        found => found,
                    })
                    .flatten()
                    .map(|n| [n.point.x, n.point.y, n.point.z])
                    .or_else(|| s.cast_witness(&pose2, other));
                Hit {
                    shape_index: c.shape_index,
                    obstacle: c.obstacle,
                    time_of_impact: c.time_of_impact,
                    point_m: point.unwrap_or([f64::NAN; 3]),
                }
            })
            .collect()
    }

    /// For each gripper shape (in [`Gripper::shapes_at`] order) that touches the scene on the
    /// straight approach from `approach_m` back, what it hits first and when: [`Scene::explain`]
    /// without the contact points (which cost more than the contacts on a large scene).
    pub fn first_contacts(
        &self,
        gripper: &Gripper,
        hand: &Isometry3<f64>,
        opening_m: f64,
        approach_m: f64,
    ) -> Vec<Contact> {
        let sweeps = sweeps(gripper, hand, opening_m, approach_m);
        self.first_contacts_of(&sweeps, false)
            .into_iter()
            .map(|(_, c, _, _)| c)
            .collect()
    }

    /// [`Scene::first_contacts`] against every tile of the depth mesh, none culled (the
    /// reference for the culling).
    #[cfg(test)]
    fn first_contacts_all(
        &self,
        gripper: &Gripper,
        hand: &Isometry3<f64>,
        opening_m: f64,
        approach_m: f64,
    ) -> Vec<Contact> {
        let sweeps = sweeps(gripper, hand, opening_m, approach_m);
        self.first_contacts_of(&sweeps, true)
            .into_iter()
            .map(|(_, c, _, _)| c)
            .collect()
    }

    /// Each sweep's first contact, with the obstacle's pose and shape: the exact first impact
    /// of every obstacle it can touch ([`ShapeSweep::time_of_impact`]), the earliest kept (the
    /// first in order of those equally early).
    /// Every tile of the depth mesh, none culled, when `all` (the reference).
    ///
    /// The same contact, with fewer exact tests: a contact at the start (for a sweep that does
    /// not move, at the grasp) is the earliest there can be, so the first obstacle in order
    /// touching there is the answer, and one test each finds it; when none does, each obstacle
    /// touching within the earliest fraction so far is bisected knowing that it does not touch
    /// at the start and does at that fraction (touching is monotone in the fraction), and one
    /// that does not touch within it has a later contact and cannot be the earliest.
    fn first_contacts_of<'a>(
        &'a self,
        sweeps: &'a [ShapeSweep],
        all: bool,
    ) -> Vec<(&'a ShapeSweep, Contact, Pose, &'a dyn Shape)> {
        let mut out = Vec::new();
        for s in sweeps {
            let obstacles = if all {
                self.obstacles(s, true)
            } else {
                self.obstacles_touching_bounds(s)
            };
            let mut best: Option<(f32, Obstacle, Pose, &dyn Shape)> = obstacles
                .iter()
                .find(|(_, pose2, other, placed)| {
                    s.touches_within(0.0, &pose_from_glam(pose2), *other, *placed)
                })
                .map(|&(obstacle, pose2, other, _)| (0.0, obstacle, pose2, other));
            if best.is_none() && !s.still() {
                for (obstacle, pose2, other, placed) in obstacles {
                    let at = pose_from_glam(&pose2);
                    let within = best.as_ref().map_or(1.0, |b| f64::from(b.0));
                    if !s.touches_within(within, &at, other, placed) {
                        continue;
                    }
                    let t = s.bisect(0.0, &at, other, placed, within);
                    if best.is_none_or(|b| t < b.0) {
                        best = Some((t, obstacle, pose2, other));
                    }
                }
            }
            if let Some((t, obstacle, pose2, other)) = best {
                let contact = Contact {
                    shape_index: s.index,
                    obstacle,
                    time_of_impact: t,
                };
                out.push((s, contact, pose2, other));
            }
        }
        out
    }
}

/// How far [`Scene::explain`] looks for the obstacle's point nearest a shape one bisection step
/// ([`TOI_STEP_M`]) before its first contact, metres: 20 steps, before it looks farther.
pub const EXPLAIN_NEAR_M: f64 = 20.0 * TOI_STEP_M;

/// The largest clearance [`Scene::clearance`] reports, metres.
pub const CLEARANCE_CAP_M: f64 = 0.032;

/// What a gripper shape hit (see [`Scene::explain`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Obstacle {
    /// The target's own visible surface.
    Target,
    /// The target's hidden side: its measured solid and what it may cover
    /// ([`super::hidden`]).
    Hidden,
    /// The depth mesh (neighbours, support).
    Mesh,
    /// Container box `i`.
    Box(usize),
}

impl Obstacle {
    /// The same kind of obstacle: both the target's surface, both its hidden side, both the
    /// depth mesh (any tiles), or the same box.
    fn same_kind(&self, o: &Obstacle) -> bool {
        std::mem::discriminant(self) == std::mem::discriminant(o)
            && (!matches!(self, Obstacle::Box(_)) || self == o)
    }
}

/// The gripper shape (its index in [`Gripper::shapes_at`]) and the kind of obstacle of the last
/// early contact [`Scene::first_impact_unless_before`] found; keep one per search over similar
/// poses (`Default` to start).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactHint(Option<(usize, Obstacle)>);

/// One gripper shape's first contact along its approach sweep ([`Scene::first_contacts`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Index of the shape in [`Gripper::shapes_at`] (palm shapes first, then the fingers').
    pub shape_index: usize,
    /// What it hit.
    pub obstacle: Obstacle,
    /// Fraction of the approach travelled at first contact (0: already touching at the start,
    /// 1: only at the grasp pose).
    pub time_of_impact: f32,
}

/// One gripper shape's first contact along its approach sweep and where ([`Scene::explain`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Index of the shape in [`Gripper::shapes_at`] (palm shapes first, then the fingers').
    pub shape_index: usize,
    /// What it hit.
    pub obstacle: Obstacle,
    /// Fraction of the approach travelled at first contact (0: already touching at the start,
    /// 1: only at the grasp pose).
    pub time_of_impact: f32,
    /// The contact point on the obstacle, camera frame, metres.
    pub point_m: [f64; 3],
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Camera;
    use crate::collide::SceneOptions;
    use crate::collide::fixtures::{block_depth, block_scene, depth_scene, table, walled_scene};
    use crate::container::ContainerBox;
    use nalgebra::Point2;

    #[test]
    fn tiled_queries_agree_with_the_whole_mesh() {
        let g = Gripper::parallel_boxes("t", 0.08, 0.05, 0.02, 0.01, 0.02, 0.02, 70.0);
        let pinhole = Camera::pinhole(900.0, 900.0, 639.5, 359.5).unwrap();
        // A strong barrel lens: the tile lookup projects with distortion, the corner block is
        // where it bends most.
        let dist = crate::camera::Distortion {
            k1: -0.28,
            k2: 0.09,
            p1: 0.0012,
            p2: -0.0008,
            k3: -0.012,
        };
        let depth = block_depth();
        for cam in [pinhole, pinhole.with_distortion(dist)] {
            let opts = SceneOptions {
                region: false,
                ..Default::default()
            };
            let scene = depth_scene(&depth, &cam, &g, None, &opts);
            let (mut hits, mut misses) = (0, 0);
            // Hands over and around each block's edges, tilted, at a few heights.
            for px in [Point2::new(700.0, 420.0), Point2::new(220.0, 160.0)] {
                let edge = cam.back_project(px, 0.6).unwrap();
                for ix in -5..=5 {
                    for iy in -3..=3 {
                        for (tilt, z) in [(0.0, 0.62), (0.5, 0.58), (-0.7, 0.66), (1.0, 0.55)] {
                            let hand = Isometry3::new(
                                Vector3::new(
                                    edge.x + f64::from(ix) * 0.012,
                                    edge.y + f64::from(iy) * 0.015,
                                    z,
                                ),
                                Vector3::new(tilt, 0.3 * tilt, 0.0),
                            );
                            let a = scene.gripper_collides(&g, &hand, 0.06, 0.1);
                            let b = scene.gripper_collides_with(&g, &hand, 0.06, 0.1, true);
                            assert_eq!(a, b, "hand at {hand:?}");
                            if a {
                                hits += 1
                            } else {
                                misses += 1
                            }
                            // The collision reasons: the tiles left out by their bounds boxes
                            // change no shape's first contact, nor its fraction by a bit.
                            let c = scene.first_contacts(&g, &hand, 0.06, 0.1);
                            let d = scene.first_contacts_all(&g, &hand, 0.06, 0.1);
                            assert_eq!(c, d, "hand at {hand:?}");
                            assert_eq!(c.is_empty(), !a, "hand at {hand:?}");
                        }
                    }
                }
            }
            // The sample must exercise both answers to mean anything.
            assert!(hits > 40 && misses > 40, "{hits} hits, {misses} misses");
        }
    }

    #[test]
    fn open_shadows_let_a_finger_slip_under_an_occluding_edge_closed_ones_do_not() {
        let (cam, depth) = block_scene();
        let g = Gripper::parallel_boxes("t", 0.08, 0.05, 0.02, 0.01, 0.02, 0.02, 70.0);
        // The block's top face spans y ∈ [−0.041, 0.042] m at 0.6 m; the rays past its +y edge
        // reach the table at y = 0.049 m. A hand at rest (no approach) beside that edge, 20 mm
        // open: its −y finger (y ∈ [0.04, 0.05], z ∈ [0.63, 0.68]) stands across that shadow
        // boundary, below the top face; the palm (z ∈ [0.61, 0.63]) clears the top.
        let hand = Isometry3::new(Vector3::new(0.0, 0.06, 0.67), Vector3::zeros());
        let closed = depth_scene(
            &depth,
            &cam,
            &g,
            None,
            &SceneOptions {
                region: false,
                ..Default::default()
            },
        );
        let open = depth_scene(
            &depth,
            &cam,
            &g,
            None,
            &SceneOptions {
                region: false,
                close_shadows: false,
                ..Default::default()
            },
        );
        assert!(closed.gripper_collides(&g, &hand, 0.02, 0.0));
        assert!(!open.gripper_collides(&g, &hand, 0.02, 0.0));
    }

    #[test]
    fn clearance_over_a_table_is_the_gap_below_the_lowest_corner() {
        // A flat table at 0.7 m; the box gripper's shapes are cuboids, so the swept volume's
        // nearest approach to the plane is its deepest corner at either end of the approach:
        // 0.7 − max z over the corners (independent of any GJK).
        let (cam, depth) = table();
        let g = Gripper::parallel_boxes("t", 0.08, 0.05, 0.02, 0.01, 0.02, 0.02, 70.0);
        let s = walled_scene(&depth, &cam, &g, 0.66, &[]);
        let mut checked = 0;
        for (k, tilt) in [0.0f64, 0.2, -0.35, 0.6].iter().enumerate() {
            for z in [0.655, 0.665, 0.675, 0.69] {
                let hand = Isometry3::new(
                    Vector3::new(0.01 * k as f64, -0.02, z),
                    Vector3::new(*tilt, 0.5 * tilt, 0.3),
                );
                let approach = 0.03;
                let back = hand.rotation * Vector3::z() * approach;
                let mut deepest = f64::MIN;
                for (local, shape) in g.shapes_at(0.05) {
                    let h = shape.as_cuboid().unwrap().half_extents;
                    for i in 0..8 {
                        let sg = |b: usize| if (i >> b) & 1 == 1 { 1.0 } else { -1.0 };
                        let c = nalgebra::Point3::new(
                            sg(0) * f64::from(h.x),
                            sg(1) * f64::from(h.y),
                            sg(2) * f64::from(h.z),
                        );
                        let p = hand * local * c;
                        deepest = deepest.max(p.z).max(p.z - back.z);
                    }
                }
                let expect = (0.7 - deepest).clamp(0.0, CLEARANCE_CAP_M);
                let got = s.clearance(&g, &hand, 0.05, approach);
                assert!(
                    (got - expect).abs() < 1e-6,
                    "tilt {tilt}, z {z}: {got} vs {expect}"
                );
                checked += usize::from(expect > 0.0 && expect < CLEARANCE_CAP_M);
            }
        }
        assert!(checked >= 6, "only {checked} cases between 0 and the cap");
    }

    #[test]
    fn a_container_wall_blocks_the_approach() {
        let (cam, depth) = table();
        let g = Gripper::parallel_boxes("t", 0.08, 0.05, 0.02, 0.01, 0.02, 0.02, 70.0);
        // A 1 cm wall across the approach path, 5 cm above the grasp.
        let wall = ContainerBox {
            pose: Isometry3::translation(0.0, 0.0, 0.55),
            half_extents_m: [0.1, 0.1, 0.005],
        };
        let s = walled_scene(&depth, &cam, &g, 0.6, &[wall]);
        let hand = Isometry3::translation(0.0, 0.0, 0.6);
        assert!(s.gripper_collides(&g, &hand, 0.05, 0.1));
        // The hand's palm reaches back to 0.54 m at the grasp, so the wall at 0.545–0.555 m is hit;
        // without the wall the same hand and approach are free (the table is 9 cm below the TCP).
        let s0 = walled_scene(&depth, &cam, &g, 0.6, &[]);
        assert!(!s0.gripper_collides(&g, &hand, 0.05, 0.1));
        // Where along the sweep: the fingers (z ∈ [−0.04, 0.01] about the TCP) start 0.1 m back
        // with their tips at 0.51 m and reach the wall's near face (0.545 m) after 35 mm, t = 0.35;
        // the palm (z ∈ [−0.06, −0.04]) after 85 mm, t = 0.85. parry's cast stops within its
        // default 1e-6 m target distance, far inside the 1e-3 allowed.
        let first = s.first_impact(&g, &hand, 0.05, 0.1, 0.0).unwrap();
        assert!((first - 0.35).abs() < 1e-3, "{first}");
        let hits = s.explain(&g, &hand, 0.05, 0.1);
        assert_eq!(hits.len(), 3, "{hits:?}");
        for h in &hits {
            assert_eq!(h.obstacle, Obstacle::Box(0));
            let t = if h.shape_index == 0 { 0.85 } else { 0.35 };
            assert!((h.time_of_impact - t).abs() < 1e-3, "{h:?}");
            assert!((h.point_m[2] - 0.545).abs() < 1e-3, "{h:?}");
        }
        assert_eq!(s0.first_impact(&g, &hand, 0.05, 0.1, 0.0), None);
        assert!(s0.explain(&g, &hand, 0.05, 0.1).is_empty());
    }

    /// `first_impact_unless_before` against `first_impact`, the wall moved through the fingers'
    /// path (first contact at t ≈ 0.05–0.95) and `stop_below` from 0 to 1: the same fraction
    /// whenever `first_impact` finds none or one at or after `stop_below`, and one below
    /// `stop_below` exactly when `first_impact` does.
    #[test]
    fn the_early_test_agrees_with_the_bisection() {
        let (cam, depth) = table();
        let g = Gripper::parallel_boxes("t", 0.08, 0.05, 0.02, 0.01, 0.02, 0.02, 70.0);
        let hand = Isometry3::translation(0.0, 0.0, 0.6);
        let mut cases = [0usize; 3];
        // One hint over every case, so that some cases start from a stale one.
        let mut hint = ContactHint::default();
        for wall_z in [0.515, 0.53, 0.545, 0.56, 0.58, 0.6, 0.605, 0.62, 0.65] {
            let wall = ContainerBox {
                pose: Isometry3::translation(0.0, 0.0, wall_z + 0.005),
                half_extents_m: [0.1, 0.1, 0.005],
            };
            let s = walled_scene(&depth, &cam, &g, 0.6, &[wall]);
            for k in 0..=20 {
                let stop = k as f32 / 20.0;
                let want = s.first_impact(&g, &hand, 0.05, 0.1, stop);
                let got = s.first_impact_unless_before(&g, &hand, 0.05, 0.1, stop, &mut hint);
                match want {
                    Some(t) if t < stop => {
                        assert!(
                            got.is_some_and(|u| u < stop),
                            "{wall_z} {stop}: {got:?} {t}"
                        );
                        cases[0] += 1;
                    }
                    _ => {
                        assert_eq!(got, want, "wall at {wall_z}, stop below {stop}");
                        cases[usize::from(want.is_some()) + 1] += 1;
                    }
                }
            }
        }
        // Contacts before and after `stop_below`, and sweeps that stay free.
        assert!(cases.iter().all(|&n| n >= 10), "{cases:?}");
    }
    /// [`Scene::explain`] as it was before its nearest-point search was capped at
    /// [`EXPLAIN_NEAR_M`]: the same, the search unbounded.
    fn explain_uncapped(
        scene: &Scene,
        gripper: &Gripper,
        hand: &Isometry3<f64>,
        opening_m: f64,
        approach_m: f64,
    ) -> Vec<Hit> {
        let mut out = Vec::new();
        for s in sweeps(gripper, hand, opening_m, approach_m) {
            let mut best: Option<(f32, Obstacle, Pose, &dyn Shape)> = None;
            for (obstacle, pose2, other, placed) in scene.obstacles(&s, false) {
                if let Some(t) = s.time_of_impact(&pose2, other, placed, 0.0, None)
                    && best.is_none_or(|b| t < b.0)
                {
                    best = Some((t, obstacle, pose2, other));
                }
            }
            let Some((t, obstacle, pose2, other)) = best else {
                continue;
            };
            let before = if s.still() {
                0.0
            } else {
                (f64::from(t) - TOI_STEP_M / s.travel64.norm()).max(0.0)
            };
            let mut at = s.start64;
            at.translation.vector += s.travel64 * before;
            let point = exact::Pieces::of(s.shape.as_ref(), &at)
                .and_then(|p| {
                    p.sweep_nearest(
                        &Vector3::zeros(),
                        other,
                        &pose_from_glam(&pose2),
                        f64::INFINITY,
                    )
                })
                .flatten()
                .map(|n| [n.point.x, n.point.y, n.point.z])
                .or_else(|| s.cast_witness(&pose2, other));
            out.push(Hit {
                shape_index: s.index,
                obstacle,
                time_of_impact: t,
                point_m: point.unwrap_or([f64::NAN; 3]),
            });
        }
        out
    }

    /// The capped nearest-point search of `explain` finds the point the unbounded one finds,
    /// bit for bit, with the same shapes, obstacles and first contacts (and `first_contacts`
    /// the same contacts), for hands swept into
    /// and beside both blocks of the fixture (tilted, at several depths, with and without an
    /// approach), and that point lies within one bisection step of the shape one step before
    /// its contact, well inside the cap.
    #[test]
    fn explain_finds_the_nearest_point_the_unbounded_search_finds() {
        let (cam, depth) = block_scene();
        let g = Gripper::parallel_boxes("t", 0.08, 0.05, 0.02, 0.01, 0.02, 0.02, 70.0);
        let scene = depth_scene(
            &depth,
            &cam,
            &g,
            None,
            &SceneOptions {
                region: false,
                ..Default::default()
            },
        );
        let mut hits = 0;
        for px in [Point2::new(700.0, 420.0), Point2::new(220.0, 160.0)] {
            let edge = cam.back_project(px, 0.6).unwrap();
            for ix in -3..=3 {
                for iy in -2..=2 {
                    for (tilt, z, a) in [(0.0, 0.62, 0.1), (0.5, 0.6, 0.05), (-0.7, 0.66, 0.0)] {
                        let hand = Isometry3::new(
                            Vector3::new(
                                edge.x + f64::from(ix) * 0.015,
                                edge.y + f64::from(iy) * 0.02,
                                z,
                            ),
                            Vector3::new(tilt, 0.3 * tilt, 0.0),
                        );
                        let got = scene.explain(&g, &hand, 0.06, a);
                        let want = explain_uncapped(&scene, &g, &hand, 0.06, a);
                        assert_eq!(got.len(), want.len(), "{hand:?}");
                        // The contacts alone (what `girth grasp`'s reasons print) are the same.
                        let contacts = scene.first_contacts(&g, &hand, 0.06, a);
                        assert_eq!(
                            contacts
                                .iter()
                                .map(|c| (c.shape_index, c.obstacle, c.time_of_impact.to_bits()))
                                .collect::<Vec<_>>(),
                            want.iter()
                                .map(|h| (h.shape_index, h.obstacle, h.time_of_impact.to_bits()))
                                .collect::<Vec<_>>()
                        );
                        for (x, y) in got.iter().zip(&want) {
                            assert_eq!(
                                (x.shape_index, x.obstacle, x.time_of_impact.to_bits()),
                                (y.shape_index, y.obstacle, y.time_of_impact.to_bits())
                            );
                            assert_eq!(x.point_m.map(f64::to_bits), y.point_m.map(f64::to_bits));
                        }
                        hits += got.len();
                    }
                }
            }
        }
        assert!(hits > 100, "{hits} contacts explained");
    }
}
