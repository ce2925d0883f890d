//! Convex hulls as parry shapes.
//!
//! girth collides a gripper's meshes as their convex hulls: hull against triangle mesh is the
//! fast case in parry, and collision meshes shipped with grippers are already convex or nearly so
//! (the Panda's, for one). A concave collision mesh (a finger with a notch, say) is filled in,
//! which can only make a collision check more conservative; split such a mesh into convex parts
//! (several `<collision>` elements) to keep its concavity.

use nalgebra::Point3;
use parry3d::shape::SharedShape;

use crate::math::{point_from_glam, point_to_glam};

/// The convex hull of `points` as a parry shape, and the hull's vertices (`f64`, same frame).
/// `None` when the points span no volume (fewer than four not in one plane).
///
/// ```
/// use nalgebra::Point3;
/// let mut cube: Vec<Point3<f64>> = (0..8)
///     .map(|i| Point3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64))
///     .collect();
/// cube.push(Point3::new(0.5, 0.5, 0.5)); // inside: not a hull vertex
/// let (_, hull) = girth::mesh::convex_hull(&cube).unwrap();
/// assert_eq!(hull.len(), 8);
/// assert!(!hull.contains(&Point3::new(0.5, 0.5, 0.5)));
/// ```
pub fn convex_hull(points: &[Point3<f64>]) -> Option<(SharedShape, Vec<Point3<f64>>)> {
    let glam: Vec<_> = points.iter().map(point_to_glam).collect();
    let shape = SharedShape::convex_hull(&glam)?;
    let verts = shape
        .as_convex_polyhedron()?
        .points()
        .iter()
        .map(|v| point_from_glam(*v))
        .collect();
    Some((shape, verts))
}
