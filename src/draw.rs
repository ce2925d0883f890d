//! Drawing for overlays: colour maps, thick lines, markers and text (DejaVu Sans Mono, bundled).
//!
//! Every overlay in girth (measure, grasp) is an RGB image drawn with these, so they look alike.

use ab_glyph::{FontRef, PxScale};
use image::{GrayImage, Rgb, RgbImage};
use imageproc::drawing::{
    draw_filled_circle_mut, draw_filled_rect_mut, draw_line_segment_mut, draw_text_mut, text_size,
};
use imageproc::rect::Rect;

static FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSansMono.ttf");

/// The bundled font.
pub fn font() -> FontRef<'static> {
    FontRef::try_from_slice(FONT_BYTES).expect("bundled font is valid")
}

/// Colour of `t ∈ [0, 1]` on the *turbo* map (Google's perceptual rainbow, polynomial fit by
/// Mikhailov 2019): blue → green → yellow → red. Values outside are clamped.
pub fn turbo(t: f64) -> Rgb<u8> {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let r = 0.13572138
        + t * (4.6153926
            + t * (-42.66032258 + t * (132.13108234 + t * (-152.94239396 + t * 59.28637943))));
    let g = 0.09140261
        + t * (2.19418839
            + t * (4.84296658 + t * (-14.18503333 + t * (4.27729857 + t * 2.82956604))));
    let b = 0.1066733
        + t * (12.64194608
            + t * (-60.58204836 + t * (110.36276771 + t * (-89.90310912 + t * 27.34824973))));
    let c = |v: f64| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
    Rgb([c(r), c(g), c(b)])
}

/// A line of `thickness` px (drawn as parallel 1-px lines plus round caps).
pub fn thick_line(img: &mut RgbImage, a: [f64; 2], b: [f64; 2], thickness: f64, colour: Rgb<u8>) {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len = dx.hypot(dy);
    let (nx, ny) = if len > 0.0 {
        (-dy / len, dx / len)
    } else {
        (0.0, 0.0)
    };
    let n = thickness.max(1.0).round() as i32;
    for k in 0..n {
        let o = f64::from(k) - f64::from(n - 1) / 2.0;
        let p = |q: [f64; 2]| ((q[0] + nx * o * 0.7) as f32, (q[1] + ny * o * 0.7) as f32);
        draw_line_segment_mut(img, p(a), p(b), colour);
        let p2 = |q: [f64; 2]| ((q[0] + nx * o) as f32, (q[1] + ny * o) as f32);
        draw_line_segment_mut(img, p2(a), p2(b), colour);
    }
    if n > 2 {
        for q in [a, b] {
            dot(img, q, thickness / 2.0, colour);
        }
    }
}

/// A filled disc.
pub fn dot(img: &mut RgbImage, c: [f64; 2], radius: f64, colour: Rgb<u8>) {
    draw_filled_circle_mut(
        img,
        (c[0].round() as i32, c[1].round() as i32),
        radius.max(1.0).round() as i32,
        colour,
    );
}

/// A closed polyline.
pub fn polygon(img: &mut RgbImage, pts: &[[f64; 2]], thickness: f64, colour: Rgb<u8>) {
    for i in 0..pts.len() {
        thick_line(img, pts[i], pts[(i + 1) % pts.len()], thickness, colour);
    }
}

/// Text at `(x, y)` (top-left), `size` px high.
pub fn text(img: &mut RgbImage, x: i32, y: i32, size: f32, colour: Rgb<u8>, s: &str) {
    draw_text_mut(img, colour, x, y, PxScale::from(size), &font(), s);
}

/// A legend box in the top-left corner: one line per entry, each with an optional colour swatch.
pub fn legend(img: &mut RgbImage, lines: &[(Option<Rgb<u8>>, String)]) {
    legend_clear_of(img, lines, None);
}

/// [`legend`] in the first corner, of top-left, top-right and bottom-right (the colour bar's
/// is bottom-left), whose box stays clear of `avoid` (`[x0, y0, x1, y1]` px: what the overlay
/// is about), else in the one that covers the least of it: a target at the top of the frame
/// stays in view.
pub fn legend_clear_of(
    img: &mut RgbImage,
    lines: &[(Option<Rgb<u8>>, String)],
    avoid: Option<[f64; 4]>,
) {
    let size = (img.height() as f32 / 40.0).clamp(12.0, 28.0);
    let f = font();
    let widest = lines
        .iter()
        .map(|(_, s)| text_size(PxScale::from(size), &f, s).0)
        .max()
        .unwrap_or(0);
    let line_h = (size * 1.25) as i32;
    let sw = (size * 0.9) as i32;
    let w = widest as i32 + sw + 24;
    let h = line_h * lines.len() as i32 + 12;
    let (iw, ih) = (img.width() as i32, img.height() as i32);
    let w = w.min(iw).max(1);
    let h = h.min(ih).max(1);
    let corners = [(0, 0), (iw - w, 0), (iw - w, ih - h)];
    let overlap = |&(x, y): &(i32, i32)| match avoid {
        Some([x0, y0, x1, y1]) => {
            let dx = (f64::from(x + w)).min(x1) - f64::from(x).max(x0);
            let dy = (f64::from(y + h)).min(y1) - f64::from(y).max(y0);
            dx.max(0.0) * dy.max(0.0)
        }
        None => 0.0,
    };
    // The first corner with no overlap, else the least (ties: the earlier).
    let (ox, oy) = corners
        .iter()
        .copied()
        .reduce(|best, c| {
            if overlap(&c) < overlap(&best) {
                c
            } else {
                best
            }
        })
        .unwrap_or((0, 0));
    // Darken the box for contrast.
    for y in oy.max(0) as u32..(oy + h).min(ih) as u32 {
        for x in ox.max(0) as u32..(ox + w).min(iw) as u32 {
            let p = img.get_pixel_mut(x, y);
            for c in &mut p.0 {
                *c = (u16::from(*c) * 3 / 10) as u8;
            }
        }
    }
    for (i, (swatch, s)) in lines.iter().enumerate() {
        let y = oy + 6 + line_h * i as i32;
        let mut x = ox + 8;
        if let Some(c) = swatch {
            draw_filled_rect_mut(
                img,
                Rect::at(x, y + 2).of_size(sw as u32, (size * 0.8) as u32),
                *c,
            );
        }
        x += sw + 8;
        text(img, x, y, size, Rgb([255, 255, 255]), s);
    }
}

/// The bounding box `[x0, y0, x1, y1]` of pixel positions; `None` for none.
pub fn points_bbox(px: &[[f64; 2]]) -> Option<[f64; 4]> {
    px.iter().fold(None, |b, p| {
        let [x0, y0, x1, y1] = b.unwrap_or([p[0], p[1], p[0], p[1]]);
        Some([x0.min(p[0]), y0.min(p[1]), x1.max(p[0]), y1.max(p[1])])
    })
}

/// The bounding box `[x0, y0, x1, y1]` of a mask's set pixels (their pixel squares), px; `None`
/// for an empty mask.
pub fn mask_bbox(mask: &GrayImage) -> Option<[f64; 4]> {
    let mut b: Option<[u32; 4]> = None;
    for (x, y, p) in mask.enumerate_pixels() {
        if p.0[0] != 0 {
            let e = b.get_or_insert([x, y, x, y]);
            e[0] = e[0].min(x);
            e[1] = e[1].min(y);
            e[2] = e[2].max(x);
            e[3] = e[3].max(y);
        }
    }
    b.map(|[x0, y0, x1, y1]| {
        [
            f64::from(x0),
            f64::from(y0),
            f64::from(x1) + 1.0,
            f64::from(y1) + 1.0,
        ]
    })
}

/// A horizontal colour bar with its end labels, bottom-left, for a map from `lo` to `hi`.
pub fn colour_bar(img: &mut RgbImage, lo: &str, hi: &str, title: &str) {
    let size = (img.height() as f32 / 45.0).clamp(11.0, 24.0);
    let (bw, bh) = ((img.width() / 4).max(40), (size as u32).max(8));
    let x0 = 10i32;
    let y0 = img.height() as i32 - bh as i32 - size as i32 * 2 - 10;
    if y0 < 0 {
        return;
    }
    for i in 0..bw {
        let c = turbo(f64::from(i) / f64::from(bw - 1));
        draw_filled_rect_mut(img, Rect::at(x0 + i as i32, y0).of_size(1, bh), c);
    }
    let white = Rgb([255, 255, 255]);
    text(img, x0, y0 - size as i32 - 2, size, white, title);
    text(img, x0, y0 + bh as i32 + 2, size, white, lo);
    let hw = text_size(PxScale::from(size), &font(), hi).0 as i32;
    text(
        img,
        x0 + bw as i32 - hw,
        y0 + bh as i32 + 2,
        size,
        white,
        hi,
    );
}

/// The background of an overlay: the colour image when there is one, otherwise the mask in grey.
pub fn background(rgb: Option<&RgbImage>, mask: &GrayImage) -> RgbImage {
    match rgb {
        Some(img) => img.clone(),
        None => RgbImage::from_fn(mask.width(), mask.height(), |x, y| {
            if mask.get_pixel(x, y).0[0] > 0 {
                Rgb([150, 150, 150])
            } else {
                Rgb([30, 30, 30])
            }
        }),
    }
}

/// Tints the pixels of a mask with `colour` at opacity `alpha ∈ [0, 1]`.
pub fn tint(img: &mut RgbImage, mask: &GrayImage, colour: Rgb<u8>, alpha: f64) {
    for (x, y, m) in mask.enumerate_pixels() {
        if m.0[0] > 0 && x < img.width() && y < img.height() {
            let p = img.get_pixel_mut(x, y);
            for (c, t) in p.0.iter_mut().zip(colour.0) {
                *c = (f64::from(*c) * (1.0 - alpha) + f64::from(t) * alpha).round() as u8;
            }
        }
    }
}

/// Fills polygons into a `w × h` mask (0/255) whose pixel `(i, j)` is image pixel
/// `(x0 + i, y0 + j)`: the one polygon fill of girth, used by the label reader and the mask
/// clean-up.
///
/// **Pixel convention** (girth's everywhere): polygon coordinates are pixel coordinates with the
/// origin at the *centre* of the top-left pixel, so pixel `(x, y)` covers `[x − ½, x + ½] ×
/// [y − ½, y + ½]`. A pixel is in when its centre is inside a polygon by the even–odd rule: the
/// scanline `y` crosses edge `a → b` when `(a_y ≤ y) ≠ (b_y ≤ y)` (so a vertex on the scanline
/// counts once), and a centre on a crossing is in (each span is closed). Several polygons are
/// unioned. Polygons given with the origin at the top-left *corner* (CLUBS label files) are
/// shifted by −½ first.
///
/// ```
/// // A 4 × 3 px rectangle of pixel centres 1..=4 × 1..=3, drawn as its pixels' outer edges.
/// let rect = [[0.5, 0.5], [4.5, 0.5], [4.5, 3.5], [0.5, 3.5]];
/// let m = girth::draw::fill_polygons(&[&rect[..]], 0, 0, 6, 5);
/// assert_eq!(m.pixels().filter(|p| p.0[0] > 0).count(), 12);
/// assert!(m.get_pixel(1, 1).0[0] > 0 && m.get_pixel(0, 0).0[0] == 0);
/// ```
pub fn fill_polygons(polys: &[&[[f64; 2]]], x0: u32, y0: u32, w: u32, h: u32) -> GrayImage {
    let mut img = GrayImage::new(w, h);
    let mut xs: Vec<f64> = Vec::with_capacity(16);
    for poly in polys {
        let n = poly.len();
        if n < 3 {
            continue;
        }
        let (ymin, ymax) = poly
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
                (a.0.min(p[1]), a.1.max(p[1]))
            });
        let first = (ymin - f64::from(y0)).ceil().max(0.0);
        let last = (ymax - f64::from(y0)).floor().min(f64::from(h) - 1.0);
        if first.is_nan() || last.is_nan() || first > last {
            continue; // above, below, or not finite
        }
        for row in first as u32..=last as u32 {
            let yc = f64::from(row + y0);
            xs.clear();
            for i in 0..n {
                let (a, b) = (poly[i], poly[(i + 1) % n]);
                if (a[1] <= yc) != (b[1] <= yc) {
                    xs.push(a[0] + (yc - a[1]) * (b[0] - a[0]) / (b[1] - a[1]));
                }
            }
            xs.sort_by(f64::total_cmp);
            for pair in xs.chunks_exact(2) {
                let lo = (pair[0] - f64::from(x0)).ceil().max(0.0);
                let hi = (pair[1] - f64::from(x0)).floor().min(f64::from(w) - 1.0);
                if lo <= hi {
                    for x in lo as u32..=hi as u32 {
                        img.put_pixel(x, row, image::Luma([255]));
                    }
                }
            }
        }
    }
    img
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn turbo_runs_blue_to_red() {
        let lo = turbo(0.15);
        let hi = turbo(1.0);
        assert!(lo.0[2] > lo.0[0], "{lo:?}");
        assert!(hi.0[0] > hi.0[2], "{hi:?}");
    }

    #[test]
    fn legend_draws_text() {
        let mut img = RgbImage::new(300, 200);
        legend(&mut img, &[(Some(Rgb([255, 0, 0])), "D 30.0 mm".into())]);
        assert!(img.pixels().any(|p| p.0 == [255, 255, 255] || p.0[0] > 200));
    }

    /// Even–odd by brute force: count the edges crossing the scanline right of the centre.
    fn inside(polys: &[Vec<[f64; 2]>], x: f64, y: f64) -> bool {
        polys.iter().any(|p| {
            let n = p.len();
            n >= 3
                && (0..n)
                    .filter(|&i| {
                        let (a, b) = (p[i], p[(i + 1) % n]);
                        (a[1] <= y) != (b[1] <= y)
                            && a[0] + (y - a[1]) * (b[0] - a[0]) / (b[1] - a[1]) >= x
                    })
                    .count()
                    % 2
                    == 1
        })
    }

    proptest::proptest! {
        /// The scanline fill equals the brute-force even–odd test at every pixel centre, for
        /// random (self-intersecting too) polygons in and beyond a random crop.
        #[test]
        fn fill_matches_brute_force(
            polys in proptest::collection::vec(proptest::collection::vec((-5.0f64..45.0, -5.0f64..35.0), 3..9), 1..3),
            x0 in 0u32..5, y0 in 0u32..5, w in 1u32..40, h in 1u32..30,
        ) {
            let polys: Vec<Vec<[f64; 2]>> = polys.into_iter().map(|p| p.into_iter().map(|(x, y)| [x, y]).collect()).collect();
            let refs: Vec<&[[f64; 2]]> = polys.iter().map(Vec::as_slice).collect();
            let m = fill_polygons(&refs, x0, y0, w, h);
            for (i, j, p) in m.enumerate_pixels() {
                let want = inside(&polys, f64::from(x0 + i), f64::from(y0 + j));
                proptest::prop_assert_eq!(p.0[0] > 0, want, "pixel ({}, {})", x0 + i, y0 + j);
            }
        }
    }

    /// The legend leaves the target in view: top-left when that is clear of it, else the next
    /// corner clear of it (top-right), and the mask's box is its pixels' squares.
    #[test]
    fn legend_moves_off_the_target() {
        let lines = vec![(None, "a legend line".to_string())];
        let grey = RgbImage::from_pixel(400, 300, Rgb([200, 200, 200]));
        let dark = |img: &RgbImage, x: u32, y: u32| img.get_pixel(x, y).0[0] < 100;
        let mut img = grey.clone();
        legend_clear_of(&mut img, &lines, Some([300.0, 200.0, 390.0, 290.0]));
        assert!(dark(&img, 2, 2) && !dark(&img, 397, 2));
        let mut img = grey.clone();
        legend_clear_of(&mut img, &lines, Some([0.0, 0.0, 120.0, 60.0]));
        assert!(!dark(&img, 2, 2) && dark(&img, 397, 2));
        let mut mask = GrayImage::new(50, 40);
        mask.put_pixel(3, 4, image::Luma([255]));
        mask.put_pixel(10, 20, image::Luma([255]));
        assert_eq!(mask_bbox(&mask), Some([3.0, 4.0, 11.0, 21.0]));
        assert_eq!(mask_bbox(&GrayImage::new(5, 5)), None);
        assert_eq!(
            points_bbox(&[[3.0, 9.0], [1.0, 12.0]]),
            Some([1.0, 9.0, 3.0, 12.0])
        );
        assert_eq!(points_bbox(&[]), None);
    }
}
