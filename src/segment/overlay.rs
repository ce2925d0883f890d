//! Overlays of `girth segment`: the mask tinted over the colour image with its prompts, or
//! every instance in its own colour with its id.

use image::{Rgb, RgbImage};

use super::Prompts;
use super::instances::Instances;
use crate::draw;
use crate::io::Mask;

const POSITIVE: Rgb<u8> = Rgb([40, 220, 60]);
const NEGATIVE: Rgb<u8> = Rgb([235, 40, 40]);
const BOX: Rgb<u8> = Rgb([255, 210, 0]);

fn draw_box(img: &mut RgbImage, b: [f64; 4], colour: Rgb<u8>) {
    let [x0, y0, x1, y1] = b;
    draw::polygon(img, &[[x0, y0], [x1, y0], [x1, y1], [x0, y1]], 2.0, colour);
}

fn draw_prompts(img: &mut RgbImage, prompts: &Prompts) {
    if let Some(b) = prompts.bbox {
        draw_box(img, b, BOX);
    }
    for p in &prompts.positive {
        draw::dot(img, *p, 6.0, Rgb([0, 0, 0]));
        draw::dot(img, *p, 4.0, POSITIVE);
    }
    for p in &prompts.negative {
        draw::dot(img, *p, 6.0, Rgb([0, 0, 0]));
        draw::dot(img, *p, 4.0, NEGATIVE);
    }
}

/// `background` with `mask` tinted, the prompts drawn (positive green, negative red, the box
/// yellow) and a legend with the segmenter's name and confidence.
pub fn mask_overlay(
    background: &RgbImage,
    mask: &Mask,
    prompts: &Prompts,
    label: &str,
) -> RgbImage {
    let mut img = background.clone();
    draw::tint(&mut img, mask, Rgb([30, 144, 255]), 0.5);
    draw_prompts(&mut img, prompts);
    draw::legend(&mut img, &[(Some(Rgb([30, 144, 255])), label.to_string())]);
    img
}

/// `background` with every instance tinted in its own colour, its box, its prompts and its id
/// at its deepest point.
pub fn instances_overlay(
    background: &RgbImage,
    instances: &Instances,
    min_visibility: f64,
) -> RgbImage {
    let mut img = background.clone();
    let (w, h) = instances.map.dimensions();
    let n = instances.objects.len().max(1);
    let colour = |i: usize| draw::turbo(0.1 + 0.85 * (i as f64 + 0.5) / n as f64);
    for (i, o) in instances.objects.iter().enumerate() {
        let m = Mask::from_fn(w, h, |x, y| {
            image::Luma([if instances.map.get_pixel(x, y).0[0] == o.id {
                255
            } else {
                0
            }])
        });
        draw::tint(&mut img, &m, colour(i), 0.5);
    }
    for (i, o) in instances.objects.iter().enumerate() {
        draw_box(&mut img, o.detection.bbox, colour(i));
        draw_prompts(
            &mut img,
            &Prompts {
                bbox: None,
                ..o.detection.prompts(min_visibility, w, h)
            },
        );
        let [x, y] = o.deepest_px;
        draw::text(
            &mut img,
            x as i32 - 6,
            y as i32 - 10,
            20.0,
            Rgb([255, 255, 255]),
            &o.id.to_string(),
        );
    }
    img
}

/// Whole-bin mode over the colour image: each object tinted in its own colour, its id at its
/// deepest point.
pub fn bin_overlay(rgb: &RgbImage, bin: &super::rgbd::BinSegmentation) -> RgbImage {
    let mut img = rgb.clone();
    let n = bin.objects.len().max(1) as f64;
    for (i, o) in bin.objects.iter().enumerate() {
        let colour = draw::turbo((i as f64 + 0.5) / n);
        draw::tint(&mut img, &bin.mask(o.id), colour, 0.5);
    }
    for o in &bin.objects {
        let [x, y] = o.deepest_px;
        draw::dot(
            &mut img,
            [f64::from(x), f64::from(y)],
            4.0,
            Rgb([255, 255, 255]),
        );
        draw::text(
            &mut img,
            x as i32 + 6,
            y as i32 - 8,
            18.0,
            Rgb([255, 255, 255]),
            &o.id.to_string(),
        );
    }
    let label = format!("rgbd --all: {} objects", bin.objects.len());
    draw::legend(&mut img, &[(None, label)]);
    img
}
