//! The depth surface of the collision scene (`collide::scene`) against the truth of analytic
//! scenes seen from straight above: a table at 0.7 m under a D415's per-pixel noise, and a block
//! standing on it with the band of depth its stereo partner cannot see. Each pose is checked in
//! the truth (the fingers' boxes against the table and the block) and in the scene: a pose free
//! in the truth that the older scene refused is accepted, one that enters the truth is refused.

use girth::camera::Camera;
use girth::collide::{CollideOptions, Scene, SceneOptions};
use girth::gripper::Gripper;
use girth::io::DepthMap;
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use rand_pcg::Pcg64Mcg;

use crate::grasp_common::{Revolution, TABLE_Z, camera, cylinder_r30, franka_like, profile};

/// A D415's axial noise, `σ = c z²` (1 mm at 0.5 m, 2 mm at the table).
const NOISE_PER_M: f64 = 0.004;
/// The stereo partner along the camera's `+x`, metres (a D415's).
const BASELINE_M: f64 = 0.055;
/// The block: `x, y ∈ [−30, 30] mm` about the optical axis, from 0.6 m to the table.
const BLOCK: ([f64; 3], [f64; 3]) = ([-0.03, -0.03, 0.6], [0.03, 0.03, TABLE_Z]);

/// The table, with the block when `block`, ray cast exactly (the camera sees the block's top
/// only: it straddles the optical axis, so its sides face away from the camera).
fn depth_of(cam: &Camera, block: bool) -> DepthMap {
    let (w, h) = (cam.width.unwrap(), cam.height.unwrap());
    let mut d = DepthMap::empty(w, h);
    let (lo, hi) = BLOCK;
    for v in 0..h {
        for u in 0..w {
            let (a, b) = (
                (f64::from(u) - cam.cx) / cam.fx,
                (f64::from(v) - cam.cy) / cam.fy,
            );
            let on_top =
                (lo[0]..=hi[0]).contains(&(a * lo[2])) && (lo[1]..=hi[1]).contains(&(b * lo[2]));
            let z = if block && on_top { lo[2] } else { TABLE_Z };
            d.set(u, v, z as f32);
        }
    }
    d
}

/// The first hit's depth with every pixel whose surface point the partner at `(b, 0, 0)` cannot
/// see removed: the segment from the point to the partner passes through the block.
fn stereo_shadowed(cam: &Camera, depth: &DepthMap) -> DepthMap {
    let mut out = depth.clone();
    let (lo, hi) = BLOCK;
    let (w, h) = depth.dimensions();
    for v in 0..h {
        for u in 0..w {
            let z = f64::from(depth.get(i64::from(u), i64::from(v)).unwrap());
            let p = Vector3::new(
                (f64::from(u) - cam.cx) / cam.fx * z,
                (f64::from(v) - cam.cy) / cam.fy * z,
                z,
            );
            let d = Vector3::new(BASELINE_M, 0.0, 0.0) - p;
            // Slab test of the segment p + t d, t ∈ (0, 1], against the block (its bottom a
            // hair above the table the point may lie on); the first 6 µm are skipped, so that a
            // point of the block's top (its depth rounded to f32) does not shadow itself.
            let (mut t0, mut t1) = (1e-5f64, 1.0f64);
            for k in 0..3 {
                let top = if k == 2 { hi[k] - 1e-6 } else { hi[k] };
                if d[k].abs() < 1e-15 {
                    if p[k] < lo[k] || p[k] > top {
                        t0 = 2.0;
                    }
                    continue;
                }
                let (a, b) = ((lo[k] - p[k]) / d[k], (top - p[k]) / d[k]);
                t0 = t0.max(a.min(b));
                t1 = t1.min(a.max(b));
            }
            if t0 < t1 {
                out.set(u, v, 0.0);
            }
        }
    }
    out
}

/// Seeded per-pixel normal noise, `σ = c z²`.
fn noisy(depth: &DepthMap, seed: u64) -> DepthMap {
    let mut out = depth.clone();
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let unit = Normal::new(0.0f64, 1.0).unwrap();
    for d in out.as_mut_slice() {
        let n = unit.sample(&mut rng);
        if *d > 0.0 {
            let z = f64::from(*d);
            *d = (z + n * NOISE_PER_M * z * z) as f32;
        }
    }
    out
}

fn scene(cam: &Camera, depth: &DepthMap, opts: &SceneOptions) -> Scene {
    // A profile only for the region and the cell size (no target: nothing is cut out).
    let p = profile(
        cam,
        &Revolution::lying(-0.02, 0.02, 0.0, cylinder_r30, 0.03),
        8,
    );
    Scene::from_depth(
        depth,
        cam,
        &p,
        &franka_like(),
        None,
        &[],
        &SceneOptions {
            region: false,
            ..*opts
        },
        &CollideOptions::default(),
    )
    .unwrap()
}

/// The hand approaching straight down (its `+z` the camera's), closing along the camera's `x`,
/// its TCP at `tcp`.
fn down(tcp: [f64; 3]) -> Isometry3<f64> {
    let (y, z) = (Vector3::x(), Vector3::z());
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[y.cross(&z), y, z]));
    Isometry3::from_parts(
        Translation3::new(tcp[0], tcp[1], tcp[2]),
        UnitQuaternion::from_rotation_matrix(&r),
    )
}

/// How far the fingertips reach beyond the TCP along the approach (the hand's `+z`), metres.
fn tip_beyond_tcp(g: &Gripper, opening: f64) -> f64 {
    g.shapes_at(opening)
        .iter()
        .map(|(pose, shape)| {
            let b = shape.compute_local_aabb();
            (0..8)
                .map(|k| {
                    let c = nalgebra::Point3::new(
                        f64::from(if k & 1 == 0 { b.mins.x } else { b.maxs.x }),
                        f64::from(if k & 2 == 0 { b.mins.y } else { b.maxs.y }),
                        f64::from(if k & 4 == 0 { b.mins.z } else { b.maxs.z }),
                    );
                    (pose * c).z
                })
                .fold(f64::MIN, f64::max)
        })
        .fold(f64::MIN, f64::max)
}

/// The truth: whether the open hand's boxes meet the table (below `TABLE_Z`) or the block, at
/// the grasp pose or on the straight approach from `approach_m` back (the hand is axis-aligned,
/// so each box's camera-frame bounds are exact; the sweep's bounds are the union of its ends').
fn truth_touches(g: &Gripper, hand: &Isometry3<f64>, opening: f64, approach_m: f64) -> bool {
    let (lo, hi) = BLOCK;
    g.shapes_at(opening).iter().any(|(pose, shape)| {
        let b = shape.compute_local_aabb();
        let (mut mn, mut mx) = ([f64::MAX; 3], [f64::MIN; 3]);
        for k in 0..8 {
            let c = nalgebra::Point3::new(
                f64::from(if k & 1 == 0 { b.mins.x } else { b.maxs.x }),
                f64::from(if k & 2 == 0 { b.mins.y } else { b.maxs.y }),
                f64::from(if k & 4 == 0 { b.mins.z } else { b.maxs.z }),
            );
            for back in [0.0, approach_m] {
                let q = hand * (pose * c) - Vector3::z() * back;
                for i in 0..3 {
                    mn[i] = mn[i].min(q[i]);
                    mx[i] = mx[i].max(q[i]);
                }
            }
        }
        mx[2] > TABLE_Z || (0..3).all(|i| mn[i] < hi[i] && mx[i] > lo[i])
    })
}

/// Fingertips 4 mm above the noisy table (2σ of the noise at 0.7 m), at ten places: free in the
/// truth; a mesh whose every node is its own pixel's depth refuses most of them (a finger spans
/// some 30 nodes, and one in 45 stands that proud); with each node its cell's median, stood
/// 0.94σ (1.8 mm) proud, none. One millimetre into the table they are refused either way.
#[test]
fn a_finger_over_the_noisy_table_is_not_refused_by_its_noise() {
    let cam = camera();
    let depth = noisy(&depth_of(&cam, false), 7);
    let g = franka_like();
    let d = SceneOptions {
        depth_noise_per_m: NOISE_PER_M,
        ..SceneOptions::default()
    };
    let (median, own) = (
        scene(&cam, &depth, &d),
        scene(
            &cam,
            &depth,
            &SceneOptions {
                depth_noise_per_m: 0.0,
                ..d
            },
        ),
    );
    let (opening, approach) = (0.08, 0.05);
    let tip = tip_beyond_tcp(&g, opening);
    let mut refused_own = 0;
    for k in 0..10 {
        let x = -0.2 + 0.04 * f64::from(k);
        let above = down([x, 0.05, TABLE_Z - 0.004 - tip]);
        assert!(!truth_touches(&g, &above, opening, approach));
        refused_own += usize::from(own.gripper_collides(&g, &above, opening, approach));
        assert!(
            !median.gripper_collides(&g, &above, opening, approach),
            "x {x}"
        );
        let into = down([x, 0.05, TABLE_Z + 0.001 - tip]);
        assert!(truth_touches(&g, &into, opening, approach));
        assert!(own.gripper_collides(&g, &into, opening, approach), "x {x}");
        assert!(
            median.gripper_collides(&g, &into, opening, approach),
            "x {x}"
        );
    }
    assert!(refused_own >= 5, "{refused_own} of 10");
}

/// The block's stereo shadow: the table beside its `−x` face (the side away from the partner)
/// is missing over the partner's disparity difference, about 12 px. Filled at the occluder's
/// depth, that band is a shelf 8 mm wide at the block's top; the partner's geometry says only
/// that the table there lies behind the line from the partner grazing the block's edge, so the
/// stereo-bounded fill is a ramp down from the edge. A finger standing beside the face, its tips
/// 5 mm below the top: free in the truth at every gap; the older fill refuses it up to a gap
/// 1.5 mm wider (at least) than the stereo-bounded one does. A finger 1 mm into the block, just under its top, is
/// refused by both.
#[test]
fn the_stereo_band_beside_a_block_is_a_ramp_not_a_shelf() {
    let cam = camera();
    let depth = stereo_shadowed(&cam, &depth_of(&cam, true));
    // The band: the table pixels left of the block's top that the partner cannot see.
    let row = 360i64;
    let missing: Vec<i64> = (0..1280).filter(|&u| depth.get(u, row).is_none()).collect();
    let edge_px = BLOCK.0[0] / BLOCK.0[2] * cam.fx + cam.cx;
    assert!(
        missing.len() >= 10 && missing.iter().all(|&u| (u as f64) < edge_px),
        "{missing:?}"
    );
    let g = franka_like();
    let d = SceneOptions {
        depth_noise_per_m: 0.0,
        stereo_baseline_m: BASELINE_M,
        ..SceneOptions::default()
    };
    let (stereo, nearer) = (
        scene(&cam, &depth, &d),
        scene(
            &cam,
            &depth,
            &SceneOptions {
                stereo_baseline_m: 0.0,
                ..d
            },
        ),
    );
    let (opening, approach) = (0.08, 0.05);
    let tip = tip_beyond_tcp(&g, opening);
    // The +x finger's outer face `gap` from the block's −x face (the finger is 10 mm thick and
    // its inner face is opening/2 from the TCP).
    let at = |gap: f64, tip_z: f64| {
        let outer = BLOCK.0[0] - gap;
        down([outer - opening / 2.0 - 0.01, 0.0, tip_z - tip])
    };
    let tip_z = BLOCK.0[2] + 0.005;
    let first_free = |s: &Scene| {
        (0..=40)
            .map(|k| f64::from(k) * 0.0005)
            .find(|&gap| !s.gripper_collides(&g, &at(gap, tip_z), opening, approach))
    };
    let (a, b) = (first_free(&stereo).unwrap(), first_free(&nearer).unwrap());
    for gap in [a, b] {
        assert!(!truth_touches(&g, &at(gap, tip_z), opening, approach));
    }
    assert!(
        a + 0.0015 <= b,
        "stereo-bounded from {a} m, nearer-side fill from {b} m"
    );
    let inside = at(-0.001, BLOCK.0[2] + 0.003);
    assert!(truth_touches(&g, &inside, opening, approach));
    assert!(stereo.gripper_collides(&g, &inside, opening, approach));
    assert!(nearer.gripper_collides(&g, &inside, opening, approach));
}
