//! Robustness of the label polygons: the generator traces each object's instance mask into CLUBS
//! label polygons, and its own check (and every reader) rasterises them back. They must give the
//! mask back pixel for pixel, on the shapes that broke it.

use girth::io::clubs::{mask_polygons, rasterize};
use image::{GrayImage, Luma};

fn mask(rows: &[&str]) -> GrayImage {
    let (w, h) = (rows[0].len() as u32, rows.len() as u32);
    GrayImage::from_fn(w, h, |x, y| {
        Luma([if rows[y as usize].as_bytes()[x as usize] == b'X' {
            255
        } else {
            0
        }])
    })
}

/// Pixels where the rasterised polygons and the mask disagree.
fn round_trip_errors(m: &GrayImage) -> usize {
    let polys: Vec<Vec<[f64; 2]>> = mask_polygons(m).into_iter().map(|p| p.0).collect();
    let back = rasterize(&polys, m.width(), m.height());
    m.pixels()
        .zip(back.pixels())
        .filter(|(a, b)| (a.0[0] > 0) != (b.0[0] > 0))
        .count()
}

/// `girth scene generate --scenes 3 --seed 9000` failed its own label check on box_2 (can_1:
/// 249 rasterised pixels against 247, IoU 0.9920): a piece traced as several loops (here the
/// diagonal pinches at the right) was joined by straight slits, and a diagonal slit crossing a
/// scanline exactly at a pixel centre filled that pixel outside the object. This is the smallest
/// such mask proptest found; the old tracer got 2 pixels wrong on it.
#[test]
fn robust_labels_pinched_piece_rasterises_back_exactly() {
    let m = mask(&["X.XXXX.", "......X", "XXXXXX."]);
    assert_eq!(round_trip_errors(&m), 0);
}

/// A ring with an island in its hole, pinched diagonally to a second ring: several loops, slits
/// across the hole and past the island.
#[test]
fn robust_labels_rings_islands_and_pinches_rasterise_back_exactly() {
    let m = mask(&[
        "..........XXXXXX",
        ".XXXXXXX..X....X",
        ".X.....X..X.XX.X",
        ".X.XXX.X..X....X",
        ".X.X.X.X..XXXXXX",
        ".X.XXX.X.X......",
        ".X.....XX.......",
        ".XXXXXXX........",
    ]);
    assert_eq!(round_trip_errors(&m), 0);
}

/// An object with one visible pixel has a 1 × 1 bounding-box mask; imageproc's labelling
/// panicked on it (union_find.rs:38).
#[test]
fn robust_labels_one_pixel_masks_trace() {
    for rows in [&["X"][..], &["XX"][..], &["X", "X"][..], &["."][..]] {
        let m = mask(rows);
        assert_eq!(round_trip_errors(&m), 0, "{rows:?}");
    }
    assert_eq!(mask_polygons(&mask(&["X"])).len(), 1);
    assert!(mask_polygons(&mask(&["."])).is_empty());
}
