//! Does the object end where its mask ends? Each end of the skeleton is judged from the depth just
//! beyond the mask's boundary at its tip.
//!
//! At a tip `T` (where the skeleton, continued along its local slope, leaves the boundary
//! polygon; outward direction `d`, across it `n`), girth samples a band of pixels outside the
//! mask: `T + a d + b n` for `a` from 2 px to `2 + max(4, w / 4)` px and `|b| ≤ w / 2`, `w` being
//! the object's median visible width (px). The object's own depth there, `z_obj`, is the 10th
//! percentile of the depths inside the mask within `w / 2` of the point `w / 2` inside the tip
//! (its surface nearest the camera near that end). Then:
//!
//! - **`border`**: the tip is within 2 px of the image edge (the mask runs into the edge: its
//!   boundary polygon lies half a pixel outside the last pixel centres), or the whole band falls
//!   outside the image: the frame cuts the object off;
//! - **`occluded`**: at least a quarter of the band's pixels with depth (and at least 3) are
//!   nearer the camera than `z_obj − τ`, `τ = max(5 mm, 1 % of z_obj)` (several times the
//!   sensor noise at bin distances, and less than any occluder's thickness above the object):
//!   something in front of the object hides its end;
//! - **`visible`** otherwise: what lies beyond the tip is the support or an object behind —
//!   the end is seen.
//!
//! A hidden end (`occluded` or `border`) makes the length and the volume lower bounds
//! ([`super::Profile::length_is_lower_bound`]).

use serde::{Deserialize, Serialize};

use super::mask::CleanMask;
use crate::io::DepthMap;

/// Which end of the skeleton (the profile runs bottom to top, from `start` to `end`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// The first skeleton point's end (the profile's first segment).
    Start,
    /// The last skeleton point's end.
    End,
}

/// What the depth beyond an end's tip says.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EndState {
    /// The object ends here: behind the tip lies the support or something farther away.
    Visible,
    /// Something nearer the camera covers the end: the object may continue under it.
    Occluded,
    /// The image border cuts the object off.
    Border,
}

/// One end of the measured object.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct End {
    /// Which end.
    pub side: Side,
    /// Whether it is seen.
    pub state: EndState,
    /// Where the measured axis ends there (the end of the length), camera frame, metres.
    pub point_m: [f64; 3],
    /// The silhouette tip in the image, px.
    pub tip_px: [f64; 2],
}

/// Pixels from the image edge within which a tip counts as cut off by the border.
pub const BORDER_PX: f64 = 2.0;

fn percentile(v: &mut [f64], q: f64) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let i = ((v.len() - 1) as f64 * q).round() as usize;
    Some(v[i])
}

/// The tip of the skeleton at one end and its outward unit direction: the end point continued
/// along the slope over `window` points to the boundary polygon.
fn tip(
    clean: &CleanMask,
    skel: &[[f64; 2]],
    side: Side,
    window: usize,
) -> Option<([f64; 2], [f64; 2])> {
    let n = skel.len();
    if n < 2 {
        return None;
    }
    let k = window.max(1).min(n - 1);
    let (end, inner) = match side {
        Side::Start => (skel[0], skel[k]),
        Side::End => (skel[n - 1], skel[n - 1 - k]),
    };
    let (dx, dy) = (end[0] - inner[0], end[1] - inner[1]);
    let l = dx.hypot(dy);
    if l.is_nan() || l <= 1e-9 {
        return None;
    }
    let d = [dx / l, dy / l];
    let t = clean.ray_exit(end, d, 0.0).unwrap_or(0.0);
    Some(([end[0] + d[0] * t, end[1] + d[1] * t], d))
}

/// The state of the end at `tip_px` with outward direction `d` (see the module docs), for an
/// object of median visible width `width_px`.
pub fn state_at(
    clean: &CleanMask,
    depth: &DepthMap,
    tip_px: [f64; 2],
    d: [f64; 2],
    width_px: f64,
) -> EndState {
    let (w, h) = (f64::from(depth.width()), f64::from(depth.height()));
    let (tx, ty) = (tip_px[0], tip_px[1]);
    if tx < BORDER_PX - 0.5
        || ty < BORDER_PX - 0.5
        || tx > w - 0.5 - BORDER_PX
        || ty > h - 0.5 - BORDER_PX
    {
        return EndState::Border;
    }
    let width_px = if width_px.is_finite() {
        width_px.clamp(2.0, w.max(h))
    } else {
        2.0
    };
    let n = [-d[1], d[0]];
    let half = 0.5 * width_px;
    // The object's nearest surface near the tip.
    let centre = [tx - d[0] * half, ty - d[1] * half];
    let r = half.ceil() as i64;
    let (cx, cy) = (centre[0].round() as i64, centre[1].round() as i64);
    let mut inside = Vec::new();
    for y in cy - r..=cy + r {
        for x in cx - r..=cx + r {
            let (fx, fy) = (x as f64 - centre[0], y as f64 - centre[1]);
            if fx * fx + fy * fy <= half * half && clean.contains(x, y) {
                inside.extend(depth.get(x, y).map(f64::from));
            }
        }
    }
    let Some(z_obj) = percentile(&mut inside, 0.1) else {
        return EndState::Visible;
    };
    let tau = (0.01 * z_obj).max(0.005);
    let reach = 2.0 + (0.25 * width_px).max(4.0);
    let (mut total, mut off_image, mut with_depth, mut nearer) = (0usize, 0usize, 0usize, 0usize);
    let mut a = 2.0;
    while a <= reach {
        let mut b = -half;
        while b <= half {
            let (px, py) = (tx + d[0] * a + n[0] * b, ty + d[1] * a + n[1] * b);
            b += 1.0;
            if clean.contains_f(px, py) {
                continue;
            }
            total += 1;
            if px < -0.5 || py < -0.5 || px >= w - 0.5 || py >= h - 0.5 {
                off_image += 1;
                continue;
            }
            if let Some(z) = depth.get_nearest(px, py) {
                with_depth += 1;
                if f64::from(z) < z_obj - tau {
                    nearer += 1;
                }
            }
        }
        a += 1.0;
    }
    if total > 0 && off_image == total {
        EndState::Border
    } else if nearer >= 3 && 4 * nearer >= with_depth {
        EndState::Occluded
    } else {
        EndState::Visible
    }
}

/// Both ends of the skeleton `skel` of `clean`, judged on `depth`: `end_points_m` are where the
/// measured axis ends at the start and at the end (camera frame, metres).
pub fn classify(
    clean: &CleanMask,
    skel: &[[f64; 2]],
    window: usize,
    depth: &DepthMap,
    width_px: f64,
    end_points_m: [[f64; 3]; 2],
) -> Vec<End> {
    [(Side::Start, end_points_m[0]), (Side::End, end_points_m[1])]
        .into_iter()
        .filter_map(|(side, point_m)| {
            let (tip_px, d) = tip(clean, skel, side, window)?;
            Some(End {
                side,
                state: state_at(clean, depth, tip_px, d, width_px),
                point_m,
                tip_px,
            })
        })
        .collect()
}
