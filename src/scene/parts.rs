//! The convex physics parts of an object: what the settling simulation collides, what the scene
//! check measures interpenetration on, and what is written beside the truth mesh
//! (`truth/meshes/<label>_parts.obj`, truth key `collision_parts`) so that a hold simulator or any
//! outside consumer simulates exactly the shapes the generator settled.
//!
//! A solid of revolution is cut along its axis into convex frustum pieces of its profile rather
//! than taken as one hull of the whole lathe: the hull of a wine bottle fills its shoulder (a cone
//! from the body to the neck, 17 % more volume than the bottle, and up to 20 mm off the neck's
//! surface), so a hold simulated on the neck would grip air. [`revolution_pieces`] merges
//! consecutive profile segments into one piece while the piece's hull stays within
//! [`MAX_RADIAL_GAP_M`] of the profile; where the profile is concave (a can's straight body, a ball)
//! the hull is exact and one piece covers it all. Each piece is the hull of the render mesh's own
//! rings (the same 72-gons), so the parts add up to the render mesh plus at most the gaps over
//! the convex bends, and never cut into it.

use std::fmt::Write as _;

use nalgebra::Point3;
use rapier3d::prelude::{Pose, SharedShape};

use crate::math::point_to_glam;

/// Largest radial distance, m, between a frustum piece's hull and the lathe profile it covers
/// (0.5 mm: a tenth of the finger-pad compliance a hold simulation resolves, and below the
/// 1 mm the sensor's depth noise reaches at 0.5 m).
pub const MAX_RADIAL_GAP_M: f64 = 0.0005;

/// Largest fraction of its own volume a frustum piece's hull may add (0.5 %).
pub const MAX_PIECE_EXCESS: f64 = 0.005;

/// Cuts a lathe profile `(z_m, radius_m)` (z increasing) into pieces `(first, last)` of profile
/// indices, consecutive pieces sharing their boundary ring, such that the convex hull of each
/// piece's rings lies within `max_gap_m` (radially) of the profile between them and adds at most
/// `max_excess` (a fraction) to the piece's own volume.
///
/// The hull of aligned rings is the solid of revolution of the upper concave envelope of their
/// `(z, r)` points, so the gap of a piece is the largest `envelope(z_i) − r_i` over its points (both
/// are piecewise linear with breaks at profile points). Pieces grow greedily from `z = 0`.
pub fn revolution_pieces(
    profile: &[(f64, f64)],
    max_gap_m: f64,
    max_excess: f64,
) -> Vec<(usize, usize)> {
    let n = profile.len();
    if n < 2 {
        return Vec::new();
    }
    let mut pieces = Vec::new();
    let mut a = 0;
    while a + 1 < n {
        let mut b = a + 1;
        while b + 1 < n
            && hull_gap_m(&profile[a..=b + 1]) <= max_gap_m
            && pieces_excess(&profile[a..=b + 1], &[(0, b + 1 - a)]) <= max_excess
        {
            b += 1;
        }
        pieces.push((a, b));
        a = b;
    }
    pieces
}

/// The upper concave envelope of `pts` (z increasing) as indices into `pts`.
fn upper_envelope(pts: &[(f64, f64)]) -> Vec<usize> {
    let mut hull: Vec<usize> = Vec::with_capacity(pts.len());
    for i in 0..pts.len() {
        while hull.len() >= 2 {
            let (o, a) = (pts[hull[hull.len() - 2]], pts[hull[hull.len() - 1]]);
            let b = pts[i];
            // Remove `a` while it lies on or below the chord o → b.
            let cross = (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
            if cross >= 0.0 {
                hull.pop();
            } else {
                break;
            }
        }
        hull.push(i);
    }
    hull
}

/// Largest radial distance, m, between the convex hull of a lathe stretch and its profile: the
/// largest `envelope(z_i) − r_i` over its points.
pub fn hull_gap_m(pts: &[(f64, f64)]) -> f64 {
    let env = upper_envelope(pts);
    let mut gap = 0.0f64;
    for w in env.windows(2) {
        let (p, q) = (pts[w[0]], pts[w[1]]);
        for &(z, r) in &pts[w[0]..=w[1]] {
            let t = if q.0 > p.0 {
                (z - p.0) / (q.0 - p.0)
            } else {
                0.0
            };
            gap = gap.max(p.1 + t * (q.1 - p.1) - r);
        }
    }
    gap
}

/// Volume of the lathe of a `(z, r)` polyline about `z` (frustums), m³ (exact circles; a regular
/// n-gon lathe has the same volume times a constant, so ratios of the two agree).
pub fn lathe_volume(profile: &[(f64, f64)]) -> f64 {
    profile
        .windows(2)
        .map(|w| {
            let ((z0, r0), (z1, r1)) = (w[0], w[1]);
            std::f64::consts::PI * (z1 - z0) * (r0 * r0 + r0 * r1 + r1 * r1) / 3.0
        })
        .sum()
}

/// Volume of the pieces' hulls over the lathe volume, minus 1: the fraction of volume the physics
/// parts add to the profile (0 when every piece is exact).
pub fn pieces_excess(profile: &[(f64, f64)], pieces: &[(usize, usize)]) -> f64 {
    let hulls: f64 = pieces
        .iter()
        .map(|&(a, b)| {
            let stretch = &profile[a..=b];
            let env: Vec<(f64, f64)> = upper_envelope(stretch)
                .into_iter()
                .map(|i| stretch[i])
                .collect();
            lathe_volume(&env)
        })
        .sum();
    hulls / lathe_volume(profile) - 1.0
}

/// The convex parts of an object as rapier shapes (`None` for a part whose points span no volume).
pub fn part_shapes(hull_parts: &[Vec<Point3<f64>>]) -> Vec<Option<SharedShape>> {
    hull_parts
        .iter()
        .map(|p| SharedShape::convex_hull(&p.iter().map(point_to_glam).collect::<Vec<_>>()))
        .collect()
}

/// The physics shape of an object: its convex part, or the compound of its parts (each in the
/// object's local frame). `None` when no part spans a volume.
pub fn physics_shape(hull_parts: &[Vec<Point3<f64>>]) -> Option<SharedShape> {
    let hulls: Vec<SharedShape> = part_shapes(hull_parts).into_iter().flatten().collect();
    match hulls.len() {
        0 => None,
        1 => hulls.into_iter().next(),
        _ => Some(SharedShape::compound(
            hulls.into_iter().map(|h| (Pose::IDENTITY, h)).collect(),
        )),
    }
}

/// Volume of the convex hull of `points`, m³: parry's hull triangulation of the `f32` points the
/// simulator is given, summed in `f64` by the divergence theorem. (Not parry's own mass
/// properties: `ConvexPolyhedron` merges faces whose normals are within 1.5°, and on a lathe's
/// nearly flat bands that merges a whole ring into one non-planar face with a wrong normal, which
/// puts its volume up to 6 % off.)
pub fn hull_volume_m3(points: &[Point3<f64>]) -> f64 {
    let pts: Vec<_> = points.iter().map(point_to_glam).collect();
    let (v, t) = rapier3d::parry::transformation::convex_hull(&pts);
    t.iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| v[i as usize].as_dvec3());
            a.dot(b.cross(c))
        })
        .sum::<f64>()
        / 6.0
}

/// Total volume of an object's convex parts, m³ (overlaps between parts counted twice).
pub fn parts_volume_m3(hull_parts: &[Vec<Point3<f64>>]) -> f64 {
    hull_parts.iter().map(|p| hull_volume_m3(p)).sum()
}

/// The collision-parts OBJ: one `o part_<k>` group per convex part (k from 0, in the order of
/// `ObjectModel::hull_parts`), each the closed triangulated hull exactly as the simulator built it
/// (parry's `ConvexPolyhedron`), vertices in the object's local frame in metres, written with the
/// shortest decimal that reads back as the same `f32`. Face indices are 1-based and global over the
/// file, as OBJ has them.
pub fn collision_parts_obj(hull_parts: &[Vec<Point3<f64>>], comment: &str) -> String {
    let mut s = String::new();
    for line in comment.lines() {
        let _ = writeln!(s, "# {line}");
    }
    let mut base = 1usize;
    for (k, shape) in part_shapes(hull_parts).into_iter().flatten().enumerate() {
        let Some(poly) = shape.as_convex_polyhedron() else {
            continue;
        };
        let (verts, tris) = poly.to_trimesh();
        let _ = writeln!(s, "o part_{k}");
        for v in &verts {
            let _ = writeln!(s, "v {} {} {}", v.x, v.y, v.z);
        }
        for t in &tris {
            let _ = writeln!(
                s,
                "f {} {} {}",
                t[0] as usize + base,
                t[1] as usize + base,
                t[2] as usize + base
            );
        }
        base += verts.len();
    }
    s
}

/// A collision-parts OBJ that cannot be read: the 1-based line and what is wrong with it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("collision parts line {line}: {why}")]
pub struct PartsError {
    /// 1-based line number (0 for the file as a whole).
    pub line: usize,
    /// What is wrong.
    pub why: String,
}

/// Reads a collision-parts OBJ back: the vertices of each `o` group, in file order (for tests
/// and consumers that rebuild the hulls). `f` lines and comments are skipped (each part is the
/// hull of its vertices); a vertex before the first `o`, a vertex without three finite
/// coordinates, a part with fewer than 4 vertices or a file without parts is an error.
pub fn parse_collision_parts(text: &str) -> Result<Vec<Vec<Point3<f64>>>, PartsError> {
    let mut parts: Vec<(usize, Vec<Point3<f64>>)> = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let bad = |why: String| PartsError { line: n + 1, why };
        let mut it = line.split_whitespace();
        match it.next() {
            Some("o") => parts.push((n + 1, Vec::new())),
            Some("v") => {
                let c: Vec<f64> = it
                    .map(str::parse)
                    .collect::<Result<_, _>>()
                    .map_err(|e| bad(format!("vertex: {e}")))?;
                if c.len() != 3 || c.iter().any(|x| !x.is_finite()) {
                    return Err(bad("a vertex needs 3 finite coordinates".into()));
                }
                let Some((_, p)) = parts.last_mut() else {
                    return Err(bad("a vertex before the first `o part_<k>`".into()));
                };
                p.push(Point3::new(c[0], c[1], c[2]));
            }
            _ => {}
        }
    }
    if parts.is_empty() {
        return Err(PartsError {
            line: 0,
            why: "no `o part_<k>` group".into(),
        });
    }
    if let Some((line, p)) = parts.iter().find(|(_, p)| p.len() < 4) {
        return Err(PartsError {
            line: *line,
            why: format!("the part has {} vertices; a convex part needs 4", p.len()),
        });
    }
    Ok(parts.into_iter().map(|(_, p)| p).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn concave_profiles_are_one_exact_piece() {
        // A ball's profile r = sqrt(z (2R − z)) is concave: one piece, no excess.
        let r = 0.03;
        let ball: Vec<(f64, f64)> = (0..=36)
            .map(|i| {
                let a = std::f64::consts::PI * f64::from(i) / 36.0;
                (r * (1.0 - a.cos()), r * a.sin())
            })
            .collect();
        let p = revolution_pieces(&ball, MAX_RADIAL_GAP_M, MAX_PIECE_EXCESS);
        assert_eq!(p, vec![(0, 36)]);
        assert!(pieces_excess(&ball, &p).abs() < 1e-12);
    }

    #[test]
    fn a_neck_is_not_filled_by_the_shoulder() {
        // Body Ø70 × 170 mm, a straight shoulder to a Ø26 neck over 40 mm, neck 80 mm: one hull
        // would be the frustum from body to the neck top.
        let prof = [(0.0, 0.035), (0.17, 0.035), (0.21, 0.013), (0.29, 0.013)];
        let p = revolution_pieces(&prof, MAX_RADIAL_GAP_M, MAX_PIECE_EXCESS);
        assert_eq!(p, vec![(0, 2), (2, 3)]);
        assert!(pieces_excess(&prof, &p).abs() < 1e-12);
        // Whole hull for comparison: the gap at the neck's base is the chord from the shoulder
        // top (0.17, 0.035) to the neck end (0.29, 0.013), 0.035 − 0.022·(40/120) − 0.013.
        let whole = hull_gap_m(&prof);
        assert!((whole - (0.035 - 0.022 * 40.0 / 120.0 - 0.013)).abs() < 1e-12);
    }

    #[test]
    fn a_bad_parts_file_names_the_line() {
        let e = parse_collision_parts("# c\nv 0 0 0\n").unwrap_err();
        assert_eq!(e.line, 2, "{e}");
        let e = parse_collision_parts("o part_0\nv 0 0 nan\n").unwrap_err();
        assert!(e.line == 2 && e.to_string().contains("finite"), "{e}");
        let e = parse_collision_parts("o part_0\nv 0 0 0\nv 1 0 0\nv 0 1 0\n").unwrap_err();
        assert!(e.line == 1 && e.to_string().contains("3 vertices"), "{e}");
        assert_eq!(parse_collision_parts("# empty\n").unwrap_err().line, 0);
    }

    #[test]
    fn collision_parts_obj_round_trips_the_f32_hull() {
        let mut rng = <rand_pcg::Pcg64Mcg as rand::SeedableRng>::seed_from_u64(3);
        let o = super::super::objects::ObjectKind::WineBottle.sample(&mut rng);
        let text = collision_parts_obj(&o.hull_parts, "test");
        let back = parse_collision_parts(&text).unwrap();
        assert_eq!(back.len(), o.hull_parts.len());
        for (shape, pts) in part_shapes(&o.hull_parts).into_iter().zip(&back) {
            let poly = shape.unwrap();
            let poly = poly.as_convex_polyhedron().unwrap();
            assert_eq!(poly.points().len(), pts.len());
            for (a, b) in poly.points().iter().zip(pts) {
                assert_eq!((a.x, a.y, a.z), (b.x as f32, b.y as f32, b.z as f32));
            }
        }
    }
}
