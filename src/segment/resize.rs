//! Image and mask resampling exactly as the Python reference pipelines do it.
//!
//! A model sees the image the way its authors prepared it in training and in their predictor,
//! so each model's resize is reproduced, not approximated:
//!
//! - [`resize_pil_bilinear`] — Pillow's `Image.resize(.., BILINEAR)` on an 8-bit RGB image, as
//!   SAM 1's `ResizeLongestSide.apply_image` calls it: a triangle filter whose support widens by
//!   the scale factor when shrinking (antialiasing), horizontal pass then vertical, each rounded
//!   to 8 bits with Pillow's 22-bit fixed-point coefficients.
//! - [`resize_antialias_f32`] — torchvision's `Resize` on a float tensor (`antialias=True`), as
//!   SAM 2's `SAM2Transforms` calls it: the same triangle filter in floating point.
//! - [`resize_bilinear_f32`] — `torch.nn.functional.interpolate(.., "bilinear",
//!   align_corners=False)` (= ONNX `Resize` linear/half_pixel, = OpenCV `INTER_LINEAR`), no
//!   antialiasing: SAM's mask post-processing.
//! - [`resize_cv_linear`] — OpenCV's `cv2.resize(.., INTER_LINEAR)` on an 8-bit RGB image, as
//!   Ultralytics' `LetterBox` calls it (rounded to the nearest level; OpenCV's 11-bit fixed
//!   point can differ by one level).
//!
//! Pixel centres are at `i + 0.5` in the continuous coordinates all of these use.

use image::RgbImage;

/// Filter taps of one axis: for output sample `i`, input samples `start[i] ..
/// start[i] + len[i]` with weights `weights[i * ksize ..]`.
struct Taps {
    start: Vec<usize>,
    len: Vec<usize>,
    ksize: usize,
    weights: Vec<f64>,
}

/// Pillow's `precompute_coeffs` for the bilinear (triangle) filter, also torchvision's
/// antialiased bilinear: support `max(1, in/out)`, weights normalised to sum to 1.
fn triangle_taps(in_size: usize, out_size: usize) -> Taps {
    let scale = in_size as f64 / out_size as f64;
    let filterscale = scale.max(1.0);
    let support = filterscale; // the triangle's support is 1
    let ksize = support.ceil() as usize * 2 + 1;
    let mut t = Taps {
        start: Vec::with_capacity(out_size),
        len: Vec::with_capacity(out_size),
        ksize,
        weights: vec![0.0; out_size * ksize],
    };
    let ss = 1.0 / filterscale;
    for xx in 0..out_size {
        let center = (xx as f64 + 0.5) * scale;
        // Pillow truncates toward zero (`(int)`), then clamps.
        let xmin = ((center - support + 0.5) as i64).max(0) as usize;
        let xmax = ((center + support + 0.5) as i64).min(in_size as i64) as usize;
        let n = xmax.saturating_sub(xmin).min(ksize);
        let k = &mut t.weights[xx * ksize..xx * ksize + ksize];
        let mut ww = 0.0;
        for (x, kx) in k.iter_mut().enumerate().take(n) {
            let arg = ((x + xmin) as f64 - center + 0.5) * ss;
            let w = (1.0 - arg.abs()).max(0.0);
            *kx = w;
            ww += w;
        }
        if ww != 0.0 {
            for kx in k.iter_mut().take(n) {
                *kx /= ww;
            }
        }
        t.start.push(xmin);
        t.len.push(n);
    }
    t
}

const PRECISION_BITS: u32 = 32 - 8 - 2;

/// Pillow's `normalize_coeffs_8bpc`: weights to fixed point, rounded half away from zero.
fn fixed_point(weights: &[f64]) -> Vec<i64> {
    let one = f64::from(1u32 << PRECISION_BITS);
    weights
        .iter()
        .map(|&w| {
            if w < 0.0 {
                (-0.5 + w * one) as i64
            } else {
                (0.5 + w * one) as i64
            }
        })
        .collect()
}

/// Pillow's `clip8`: the fixed-point sum (with its rounding half added) to 0–255.
fn clip8(v: i64) -> u8 {
    if v >= (1i64 << PRECISION_BITS) << 8 {
        255
    } else if v <= 0 {
        0
    } else {
        (v >> PRECISION_BITS) as u8
    }
}

/// Pillow's `Image.resize((w, h), Image.BILINEAR)` of an RGB image (see the module doc).
///
/// Like Pillow, an axis whose size does not change is not resampled.
pub fn resize_pil_bilinear(img: &RgbImage, width: u32, height: u32) -> RgbImage {
    let (w0, h0) = (img.width() as usize, img.height() as usize);
    let (w1, h1) = (width as usize, height as usize);
    let src = img.as_raw();
    let round_half = 1i64 << (PRECISION_BITS - 1);
    // Horizontal pass: w0×h0 → w1×h0.
    let horizontal: Vec<u8> = if w1 == w0 {
        src.clone()
    } else {
        let t = triangle_taps(w0, w1);
        let k = fixed_point(&t.weights);
        let mut out = vec![0u8; w1 * h0 * 3];
        for y in 0..h0 {
            let row = &src[y * w0 * 3..(y + 1) * w0 * 3];
            for x in 0..w1 {
                let kk = &k[x * t.ksize..x * t.ksize + t.len[x]];
                for c in 0..3 {
                    let mut ss = round_half;
                    for (j, &kj) in kk.iter().enumerate() {
                        ss += i64::from(row[(t.start[x] + j) * 3 + c]) * kj;
                    }
                    out[(y * w1 + x) * 3 + c] = clip8(ss);
                }
            }
        }
        out
    };
    // Vertical pass: w1×h0 → w1×h1.
    let out = if h1 == h0 {
        horizontal
    } else {
        let t = triangle_taps(h0, h1);
        let k = fixed_point(&t.weights);
        let mut out = vec![0u8; w1 * h1 * 3];
        for y in 0..h1 {
            let kk = &k[y * t.ksize..y * t.ksize + t.len[y]];
            for x in 0..w1 * 3 {
                let mut ss = round_half;
                for (j, &kj) in kk.iter().enumerate() {
                    ss += i64::from(horizontal[(t.start[y] + j) * w1 * 3 + x]) * kj;
                }
                out[y * w1 * 3 + x] = clip8(ss);
            }
        }
        out
    };
    RgbImage::from_raw(width, height, out).expect("buffer of the right size")
}

/// torchvision's antialiased bilinear `Resize` of one float plane (`width × height`, row major)
/// to `new_width × new_height` (see the module doc).
pub fn resize_antialias_f32(
    src: &[f32],
    width: usize,
    height: usize,
    new_width: usize,
    new_height: usize,
) -> Vec<f32> {
    assert_eq!(src.len(), width * height, "plane of the stated size");
    let th = triangle_taps(width, new_width);
    let kh: Vec<f32> = th.weights.iter().map(|&w| w as f32).collect();
    let mut horizontal = vec![0f32; new_width * height];
    for y in 0..height {
        let row = &src[y * width..(y + 1) * width];
        for x in 0..new_width {
            let k = &kh[x * th.ksize..x * th.ksize + th.len[x]];
            let src = &row[th.start[x]..th.start[x] + k.len()];
            horizontal[y * new_width + x] = k.iter().zip(src).map(|(w, v)| w * v).sum();
        }
    }
    let tv = triangle_taps(height, new_height);
    let mut out = vec![0f32; new_width * new_height];
    for (y, row) in out.chunks_exact_mut(new_width).enumerate() {
        let k = &tv.weights[y * tv.ksize..y * tv.ksize + tv.len[y]];
        for (j, &w) in k.iter().enumerate() {
            let src = &horizontal[(tv.start[y] + j) * new_width..][..new_width];
            let w = w as f32;
            for (o, v) in row.iter_mut().zip(src) {
                *o += w * v;
            }
        }
    }
    out
}

/// Linear-interpolation taps of one axis with half-pixel centres and edge clamping: output `i`
/// reads input `(i + 0.5) · in/out − 0.5`, clamped to `[0, in − 1]`.
fn linear_taps(in_size: usize, out_size: usize) -> Vec<(usize, usize, f32)> {
    let scale = in_size as f64 / out_size as f64;
    (0..out_size)
        .map(|i| {
            let src = ((i as f64 + 0.5) * scale - 0.5).max(0.0);
            let i0 = (src.floor() as usize).min(in_size - 1);
            let i1 = (i0 + 1).min(in_size - 1);
            let l = if i0 == in_size - 1 {
                0.0
            } else {
                (src - i0 as f64) as f32
            };
            (i0, i1, l)
        })
        .collect()
}

/// Bilinear resize of one float plane, half-pixel centres, no antialiasing (see the module
/// doc): `torch.nn.functional.interpolate(mode="bilinear", align_corners=False)`.
///
/// Only the output window `x < out_width`, `y < out_height` of the full `new_width ×
/// new_height` result is computed (a crop of the resized plane, as SAM's post-processing
/// takes), so the taps are those of the full size.
pub fn resize_bilinear_f32(
    src: &[f32],
    width: usize,
    height: usize,
    new_width: usize,
    new_height: usize,
    out_width: usize,
    out_height: usize,
) -> Vec<f32> {
    assert_eq!(src.len(), width * height, "plane of the stated size");
    let tx = &linear_taps(width, new_width)[..out_width.min(new_width)];
    let ty = &linear_taps(height, new_height)[..out_height.min(new_height)];
    let ow = tx.len();
    // Horizontal pass on the source rows the vertical taps read.
    let mut horizontal = vec![0f32; ow * height];
    for y in 0..height {
        let row = &src[y * width..(y + 1) * width];
        for (x, &(i0, i1, l)) in tx.iter().enumerate() {
            horizontal[y * ow + x] = row[i0] + (row[i1] - row[i0]) * l;
        }
    }
    let mut out = vec![0f32; ow * ty.len()];
    for (y, &(j0, j1, l)) in ty.iter().enumerate() {
        let (r0, r1) = (&horizontal[j0 * ow..][..ow], &horizontal[j1 * ow..][..ow]);
        for x in 0..ow {
            out[y * ow + x] = r0[x] + (r1[x] - r0[x]) * l;
        }
    }
    out
}

/// OpenCV's `cv2.resize(img, (w, h), interpolation=INTER_LINEAR)` of an RGB image (see the
/// module doc), rounded to the nearest level.
pub fn resize_cv_linear(img: &RgbImage, width: u32, height: u32) -> RgbImage {
    let (w0, h0) = (img.width() as usize, img.height() as usize);
    let (w1, h1) = (width as usize, height as usize);
    let tx = linear_taps(w0, w1);
    let ty = linear_taps(h0, h1);
    let src = img.as_raw();
    let mut horizontal = vec![0f32; w1 * h0 * 3];
    for y in 0..h0 {
        let row = &src[y * w0 * 3..(y + 1) * w0 * 3];
        for (x, &(i0, i1, l)) in tx.iter().enumerate() {
            for c in 0..3 {
                let (a, b) = (f32::from(row[i0 * 3 + c]), f32::from(row[i1 * 3 + c]));
                horizontal[(y * w1 + x) * 3 + c] = a + (b - a) * l;
            }
        }
    }
    let mut out = vec![0u8; w1 * h1 * 3];
    for (y, &(j0, j1, l)) in ty.iter().enumerate() {
        for x in 0..w1 * 3 {
            let (a, b) = (horizontal[j0 * w1 * 3 + x], horizontal[j1 * w1 * 3 + x]);
            out[y * w1 * 3 + x] = (a + (b - a) * l).round().clamp(0.0, 255.0) as u8;
        }
    }
    RgbImage::from_raw(width, height, out).expect("buffer of the right size")
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn fixture(name: &str) -> RgbImage {
        let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("tests/models/resize")
            .join(name);
        image::open(&p)
            .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
            .to_rgb8()
    }

    fn max_diff(a: &RgbImage, b: &RgbImage) -> u8 {
        assert_eq!(a.dimensions(), b.dimensions());
        a.as_raw()
            .iter()
            .zip(b.as_raw())
            .map(|(x, y)| x.abs_diff(*y))
            .max()
            .unwrap()
    }

    /// Against Pillow 13.0's own output (`scripts/make-resize-fixtures.py`): bit for bit, shrinking
    /// and enlarging, one axis and both.
    #[test]
    fn pillow_bilinear_bit_exact() {
        let src = fixture("source.png");
        for (w, h) in [(16, 10), (50, 31), (37, 12), (101, 23), (7, 40)] {
            let want = fixture(&format!("pil_{w}x{h}.png"));
            let got = resize_pil_bilinear(&src, w, h);
            assert_eq!(max_diff(&got, &want), 0, "{w}×{h}");
        }
    }

    /// Against OpenCV 4's `INTER_LINEAR`: within one level (its 11-bit fixed point).
    #[test]
    fn opencv_linear_within_one_level() {
        let src = fixture("source.png");
        for (w, h) in [(16, 10), (50, 31), (37, 12), (101, 23), (7, 40)] {
            let want = fixture(&format!("cv_{w}x{h}.png"));
            let got = resize_cv_linear(&src, w, h);
            assert!(max_diff(&got, &want) <= 1, "{w}×{h}");
        }
    }

    #[test]
    fn antialias_matches_pillow_before_rounding() {
        // Same filter: on a smooth ramp the float result rounds to Pillow's within one level.
        let src = fixture("source.png");
        let (w0, h0) = (src.width() as usize, src.height() as usize);
        let plane: Vec<f32> = src.pixels().map(|p| f32::from(p.0[1])).collect();
        let got = resize_antialias_f32(&plane, w0, h0, 16, 10);
        let want = fixture("pil_16x10.png");
        for (g, p) in got.iter().zip(want.pixels()) {
            assert!((g - f32::from(p.0[1])).abs() <= 1.0, "{g} vs {}", p.0[1]);
        }
    }

    #[test]
    fn bilinear_upsampling_keeps_constants_and_ramps() {
        // A ramp v = x on a 4-wide plane upsampled ×4 reads (x' + 0.5)/4 − 0.5 inside, clamped at
        // the edges: the half-pixel convention.
        let src: Vec<f32> = (0..2).flat_map(|_| (0..4).map(|x| x as f32)).collect();
        let out = resize_bilinear_f32(&src, 4, 2, 16, 8, 16, 8);
        for x in 0..16 {
            let want = ((x as f32 + 0.5) / 4.0 - 0.5).clamp(0.0, 3.0);
            assert!((out[x] - want).abs() < 1e-6, "{x}: {} vs {want}", out[x]);
            assert!((out[7 * 16 + x] - want).abs() < 1e-6);
        }
        // The crop is the top-left window of the full result.
        let crop = resize_bilinear_f32(&src, 4, 2, 16, 8, 5, 3);
        assert_eq!(crop.len(), 15);
        assert_eq!(crop[2 * 5 + 4], out[2 * 16 + 4]);
    }
}
