//! The `--overlay` picture: the outline, the skeleton and the segments coloured by diameter
//! (turbo, smallest blue → largest red; invalid segments magenta), the ends (a white dot where
//! the object is seen to end; an orange dashed continuation and the word `occluded` or `border`
//! where it may go on hidden), with a legend and colour bar.

use image::{Rgb, RgbImage};

use super::{EndState, Profile, Side};
use crate::draw;

/// Colour of segments without a valid diameter.
pub const INVALID_COLOUR: Rgb<u8> = Rgb([255, 0, 255]);

/// Colour of a hidden end's continuation.
pub const HIDDEN_END_COLOUR: Rgb<u8> = Rgb([255, 140, 0]);

/// The ends: a dot at a seen tip; at a hidden one a dashed continuation one visible width long
/// along the skeleton's direction there, and its state in words.
fn draw_ends(img: &mut RgbImage, profile: &Profile, scale: f64) {
    let sk = &profile.skeleton_px;
    let mut widths: Vec<f64> = profile
        .valid_segments()
        .map(|s| (s.p2[0] - s.p1[0]).hypot(s.p2[1] - s.p1[1]))
        .collect();
    widths.sort_by(f64::total_cmp);
    let w = widths
        .get(widths.len() / 2)
        .copied()
        .unwrap_or(20.0)
        .max(10.0);
    for e in &profile.ends {
        let base = match e.side {
            Side::Start => sk.first(),
            Side::End => sk.last(),
        };
        if e.state == EndState::Visible {
            draw::dot(img, e.tip_px, 3.0 * scale, Rgb([255, 255, 255]));
            continue;
        }
        let Some(b) = base else { continue };
        let (dx, dy) = (e.tip_px[0] - b[0], e.tip_px[1] - b[1]);
        let l = dx.hypot(dy);
        let d = if l > 1e-6 {
            [dx / l, dy / l]
        } else {
            [0.0, 0.0]
        };
        let dash = 4.0 * scale;
        let mut t = 0.0;
        while t < w {
            let a = [e.tip_px[0] + d[0] * t, e.tip_px[1] + d[1] * t];
            let t1 = (t + dash).min(w);
            let z = [e.tip_px[0] + d[0] * t1, e.tip_px[1] + d[1] * t1];
            draw::thick_line(img, a, z, 2.0 * scale, HIDDEN_END_COLOUR);
            t += 2.0 * dash;
        }
        let word = match e.state {
            EndState::Occluded => "occluded",
            _ => "border",
        };
        let at = [e.tip_px[0] + d[0] * w, e.tip_px[1] + d[1] * w];
        draw::text(
            img,
            at[0] as i32 + 4,
            at[1] as i32 - 8,
            (14.0 * scale) as f32,
            HIDDEN_END_COLOUR,
            word,
        );
    }
}

/// Draws `profile` over `background` (the RGB image, or [`draw::background`] of the mask).
pub fn overlay(background: &RgbImage, profile: &Profile) -> RgbImage {
    let mut img = background.clone();
    let scale = (f64::from(img.height()) / 720.0).max(0.5);
    draw::polygon(
        &mut img,
        &profile.outline_px,
        1.5 * scale,
        Rgb([255, 255, 255]),
    );
    for w in profile.skeleton_px.windows(2) {
        draw::thick_line(&mut img, w[0], w[1], 2.0 * scale, Rgb([255, 220, 0]));
    }
    let (lo, hi) = profile
        .diameters_m
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &d| {
            (a.min(d), b.max(d))
        });
    let span = if hi > lo { hi - lo } else { 1.0 };
    for s in &profile.segments {
        let c = match s.diameter_m {
            Some(d) if s.valid => draw::turbo((d - lo) / span),
            _ => INVALID_COLOUR,
        };
        draw::thick_line(&mut img, s.p1, s.p2, 2.0 * scale, c);
        draw::dot(&mut img, s.p1, 2.0 * scale, c);
        draw::dot(&mut img, s.p2, 2.0 * scale, c);
    }
    draw_ends(&mut img, profile, scale);
    let valid = profile.segments.iter().filter(|s| s.valid).count();
    let med = profile
        .median_diameter_m()
        .map_or("-".to_string(), |d| format!("{:.1} mm", d * 1e3));
    let bound = if profile.length_is_lower_bound() {
        "≥ "
    } else {
        ""
    };
    let mut lines = vec![
        (None, format!("mode {:?}", profile.mode).to_lowercase()),
        (None, format!("median diameter {med}")),
        (
            None,
            format!("length {bound}{:.1} mm", profile.length_m * 1e3),
        ),
        (
            None,
            format!("volume {bound}{:.1} ml", profile.volume_m3 * 1e6),
        ),
        (
            Some(draw::turbo(0.5)),
            format!("segments {valid}/{} valid", profile.segments.len()),
        ),
        (
            Some(INVALID_COLOUR),
            "invalid (no depth, an end face or the image edge)".to_string(),
        ),
    ];
    if profile.length_is_lower_bound() {
        lines.push((
            Some(HIDDEN_END_COLOUR),
            "end hidden: length a lower bound".to_string(),
        ));
    }
    // Clear of the object's outline, so an object at the top of the frame stays in view.
    let avoid = draw::points_bbox(&profile.outline_px);
    draw::legend_clear_of(&mut img, &lines, avoid);
    if lo.is_finite() {
        draw::colour_bar(
            &mut img,
            &format!("{:.1} mm", lo * 1e3),
            &format!("{:.1} mm", hi * 1e3),
            "diameter",
        );
    }
    img
}
