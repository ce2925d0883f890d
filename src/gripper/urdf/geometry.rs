//! URDF collision elements as parry shapes with their vertices.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use parry3d::shape::SharedShape;

use super::GripperError;
use super::tree::{Tree, iso};
use crate::gripper::model::CollisionShape;
use crate::gripper::package;
use crate::mesh::{self, MeshError};

/// Where meshes are looked up.
pub(super) struct Ctx<'a> {
    pub(super) path: &'a Path,
    pub(super) dir: &'a Path,
    pub(super) package_paths: &'a [PathBuf],
}

/// A collision element: its parry shape and vertices (both in the link frame).
#[derive(Clone)]
pub(super) struct Piece {
    pub(super) shape: CollisionShape,
    pub(super) points: Vec<Point3<f64>>,
}

/// Loads one link's collision elements.
pub(super) fn load_link(tree: &Tree, l: usize, ctx: &Ctx) -> Result<Vec<Piece>, GripperError> {
    let link = &tree.robot.links[l];
    let mut out = Vec::new();
    let bad = |why: String| GripperError::BadGeometry {
        link: link.name.clone(),
        why,
    };
    for c in &link.collision {
        let (xyz, rpy) = (c.origin.xyz.0, c.origin.rpy.0);
        if !xyz.iter().chain(&rpy).all(|v| v.is_finite()) {
            return Err(bad(format!(
                "a <collision> <origin xyz=\"{}\" rpy=\"{}\"> is not finite",
                join3(xyz),
                join3(rpy)
            )));
        }
        let o = iso(&c.origin);
        let (shape, pose, points): (SharedShape, Isometry3<f64>, Vec<Point3<f64>>) = match &c
            .geometry
        {
            urdf_rs::Geometry::Box { size } => {
                let s = size.0;
                if !s.iter().all(|v| positive(*v)) {
                    return Err(bad(format!("box size {s:?} must be positive")));
                }
                let h = s.map(|v| v / 2.0);
                let corners = (0..8)
                    .map(|i| Point3::new(sgn(i, 0) * h[0], sgn(i, 1) * h[1], sgn(i, 2) * h[2]))
                    .collect();
                (
                    SharedShape::cuboid(h[0] as f32, h[1] as f32, h[2] as f32),
                    o,
                    corners,
                )
            }
            urdf_rs::Geometry::Cylinder { radius, length }
            | urdf_rs::Geometry::Capsule { radius, length } => {
                if !positive(*radius) || !positive(*length) {
                    return Err(bad(format!(
                        "cylinder/capsule radius {radius} and length {length} must be positive"
                    )));
                }
                let capsule = matches!(c.geometry, urdf_rs::Geometry::Capsule { .. });
                let hl = length / 2.0;
                let mut pts = ring_points(*radius, hl);
                let shape = if capsule {
                    pts.extend(
                        sphere_points(*radius)
                            .into_iter()
                            .map(|p| p + Vector3::new(0.0, 0.0, hl.copysign(p.z))),
                    );
                    SharedShape::capsule_z(hl as f32, *radius as f32)
                } else {
                    SharedShape::cylinder(hl as f32, *radius as f32)
                };
                // parry's cylinder runs along y, URDF's along z.
                let pose = if capsule {
                    o
                } else {
                    o * UnitQuaternion::from_axis_angle(
                        &Vector3::x_axis(),
                        std::f64::consts::FRAC_PI_2,
                    )
                };
                (shape, pose, pts)
            }
            urdf_rs::Geometry::Sphere { radius } => {
                if !positive(*radius) {
                    return Err(bad(format!("sphere radius {radius} must be positive")));
                }
                (SharedShape::ball(*radius as f32), o, sphere_points(*radius))
            }
            urdf_rs::Geometry::Mesh { filename, scale } => {
                let s = scale.map(|s| s.0).unwrap_or([1.0; 3]);
                if !s.iter().all(|v| v.is_finite() && *v != 0.0) {
                    return Err(bad(format!(
                        "mesh `{filename}`: scale=\"{}\" must be finite and non-zero in x, y and z",
                        join3(s)
                    )));
                }
                let file =
                    package::resolve(filename, ctx.dir, ctx.package_paths).map_err(|tried| {
                        match tried.iter().find(|p| p.is_dir()) {
                            Some(d) => bad(format!(
                                "collision mesh `{filename}` is a folder ({}), not a mesh file",
                                d.display()
                            )),
                            None => GripperError::MissingMesh {
                                link: link.name.clone(),
                                filename: filename.clone(),
                                tried,
                            },
                        }
                    })?;
                if file.is_dir() {
                    return Err(bad(format!(
                        "collision mesh `{filename}` is a folder ({}), not a mesh file",
                        file.display()
                    )));
                }
                let verts = mesh::load(&file)
                    .map_err(|source| GripperError::Mesh {
                        link: link.name.clone(),
                        source,
                    })?
                    .vertices;
                let scaled: Vec<_> = verts
                    .iter()
                    .map(|p| Point3::new(p.x * s[0], p.y * s[1], p.z * s[2]))
                    .collect();
                let (shape, hull_pts) =
                    mesh::convex_hull(&scaled).ok_or_else(|| GripperError::Mesh {
                        link: link.name.clone(),
                        source: MeshError::Degenerate {
                            path: file.clone(),
                            vertices: scaled.len(),
                        },
                    })?;
                (shape, o, hull_pts)
            }
        };
        out.push(Piece {
            shape: CollisionShape {
                pose,
                shape,
                link: link.name.clone(),
            },
            points: points.iter().map(|p| o * p).collect(),
        });
    }
    Ok(out)
}

/// Three numbers as a URDF attribute writes them.
fn join3(v: [f64; 3]) -> String {
    format!("{} {} {}", v[0], v[1], v[2])
}

/// A finite, strictly positive size.
pub(super) fn positive(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

pub(super) fn sgn(i: usize, bit: usize) -> f64 {
    if (i >> bit) & 1 == 1 { 1.0 } else { -1.0 }
}

/// The two rims of a z-axis cylinder, 48 points each (a chord sags by r·(1 − cos 3.75°) ≈ 0.2 % r).
pub(super) fn ring_points(r: f64, hl: f64) -> Vec<Point3<f64>> {
    let n = 48;
    (0..2 * n)
        .map(|i| {
            let a = (i % n) as f64 * std::f64::consts::TAU / n as f64;
            Point3::new(r * a.cos(), r * a.sin(), if i < n { -hl } else { hl })
        })
        .collect()
}

/// Points on a sphere: 24 longitudes × 11 latitudes and the poles.
pub(super) fn sphere_points(r: f64) -> Vec<Point3<f64>> {
    let mut out = vec![Point3::new(0.0, 0.0, r), Point3::new(0.0, 0.0, -r)];
    for i in 1..12 {
        let th = i as f64 * std::f64::consts::PI / 12.0;
        for k in 0..24 {
            let ph = k as f64 * std::f64::consts::TAU / 24.0;
            out.push(Point3::new(
                r * th.sin() * ph.cos(),
                r * th.sin() * ph.sin(),
                r * th.cos(),
            ));
        }
    }
    out
}

/// A rigid body's collision pieces in its root link's frame.
pub(super) fn load_body(tree: &Tree, root: usize, ctx: &Ctx) -> Result<Vec<Piece>, GripperError> {
    let none = HashMap::new();
    let mut out = Vec::new();
    for l in tree.body_links(root) {
        let tf = tree.pose(root, l, &none);
        for p in load_link(tree, l, ctx)? {
            out.push(Piece {
                shape: CollisionShape {
                    pose: tf * p.shape.pose,
                    ..p.shape
                },
                points: p.points.iter().map(|q| tf * q).collect(),
            });
        }
    }
    Ok(out)
}

pub(super) fn declares_collision(tree: &Tree, root: usize) -> bool {
    tree.body_links(root)
        .iter()
        .any(|&l| !tree.robot.links[l].collision.is_empty())
}
