//! The triangle mesh: vertices and counter-clockwise triangles in metres; closed solids of
//! revolution (lathe), swept tubes and boxes; volume, centre of mass, conversion to parry.
//!
//! Triangles are wound counter-clockwise seen from outside, so the divergence theorem gives
//! `V = Σ (a · (b × c)) / 6` and `COM = Σ (a · (b × c)) (a + b + c) / 24 / V` over the triangles
//! `(a, b, c)` of a closed mesh.

use nalgebra::{Isometry3, Point3, Vector3};

use crate::math::point_to_glam;

/// A triangle mesh in metres, in its own (local) frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TriangleMesh {
    /// Vertex positions, m.
    pub vertices: Vec<Point3<f64>>,
    /// Triangles as vertex indices, counter-clockwise from outside.
    pub triangles: Vec<[u32; 3]>,
}

impl TriangleMesh {
    /// A solid of revolution about the local `z` axis: `profile` lists `(z_m, radius_m)` from one
    /// end to the other (`z` increasing); an end with a non-zero radius is closed by a flat cap,
    /// an end with radius 0 is a pole. `segments` vertices per ring (≥ 3).
    pub fn lathe(profile: &[(f64, f64)], segments: usize) -> Self {
        let segments = segments.max(3);
        let mut m = TriangleMesh::default();
        let ring = |m: &mut TriangleMesh, z: f64, r: f64| -> u32 {
            let start = m.vertices.len() as u32;
            if r <= 0.0 {
                m.vertices.push(Point3::new(0.0, 0.0, z));
            } else {
                for k in 0..segments {
                    let a = std::f64::consts::TAU * k as f64 / segments as f64;
                    m.vertices.push(Point3::new(r * a.cos(), r * a.sin(), z));
                }
            }
            start
        };
        let rings: Vec<(u32, bool)> = profile
            .iter()
            .map(|&(z, r)| (ring(&mut m, z, r), r <= 0.0))
            .collect();
        let s = segments as u32;
        for w in rings.windows(2) {
            let ((a, a_pole), (b, b_pole)) = (w[0], w[1]);
            for k in 0..s {
                let k1 = (k + 1) % s;
                match (a_pole, b_pole) {
                    (false, false) => {
                        m.triangles.push([a + k, a + k1, b + k1]);
                        m.triangles.push([a + k, b + k1, b + k]);
                    }
                    (true, false) => m.triangles.push([a, b + k1, b + k]),
                    (false, true) => m.triangles.push([a + k, a + k1, b]),
                    (true, true) => {}
                }
            }
        }
        // Caps on non-pole ends.
        if let (Some(&(z0, r0)), Some(&(z1, r1))) = (profile.first(), profile.last()) {
            if r0 > 0.0 {
                let c = m.vertices.len() as u32;
                m.vertices.push(Point3::new(0.0, 0.0, z0));
                let a = rings[0].0;
                for k in 0..s {
                    m.triangles.push([c, a + (k + 1) % s, a + k]);
                }
            }
            if r1 > 0.0 {
                let c = m.vertices.len() as u32;
                m.vertices.push(Point3::new(0.0, 0.0, z1));
                let a = rings[rings.len() - 1].0;
                for k in 0..s {
                    m.triangles.push([c, a + k, a + (k + 1) % s]);
                }
            }
        }
        m
    }

    /// A box with the given half extents, centred on the origin.
    pub fn cuboid(half: Vector3<f64>) -> Self {
        let (x, y, z) = (half.x, half.y, half.z);
        let vertices = vec![
            Point3::new(-x, -y, -z),
            Point3::new(x, -y, -z),
            Point3::new(x, y, -z),
            Point3::new(-x, y, -z),
            Point3::new(-x, -y, z),
            Point3::new(x, -y, z),
            Point3::new(x, y, z),
            Point3::new(-x, y, z),
        ];
        let triangles = vec![
            [0, 2, 1],
            [0, 3, 2], // -z
            [4, 5, 6],
            [4, 6, 7], // +z
            [0, 1, 5],
            [0, 5, 4], // -y
            [2, 3, 7],
            [2, 7, 6], // +y
            [1, 2, 6],
            [1, 6, 5], // +x
            [3, 0, 4],
            [3, 4, 7], // -x
        ];
        Self {
            vertices,
            triangles,
        }
    }

    /// A tube swept along a polyline `path` with a radius per path point, closed by flat caps.
    /// The cross-section frames are carried along the path by parallel transport (no twist).
    pub fn swept_tube(path: &[Point3<f64>], radii: &[f64], segments: usize) -> Self {
        assert!(
            path.len() >= 2 && path.len() == radii.len(),
            "tube needs ≥ 2 points, one radius each"
        );
        let segments = segments.max(3);
        let n = path.len();
        let tangent = |i: usize| {
            let (a, b) = (path[i.saturating_sub(1)], path[(i + 1).min(n - 1)]);
            (b - a).normalize()
        };
        let t0 = tangent(0);
        let helper = if t0.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let mut u = (helper - t0 * helper.dot(&t0)).normalize();
        let mut m = TriangleMesh::default();
        for i in 0..n {
            let t = tangent(i);
            // Parallel transport: remove the component along the new tangent.
            u = (u - t * u.dot(&t)).normalize();
            let v = t.cross(&u);
            for k in 0..segments {
                let a = std::f64::consts::TAU * k as f64 / segments as f64;
                m.vertices
                    .push(path[i] + (u * a.cos() + v * a.sin()) * radii[i]);
            }
        }
        let s = segments as u32;
        for i in 0..n as u32 - 1 {
            let (a, b) = (i * s, (i + 1) * s);
            for k in 0..s {
                let k1 = (k + 1) % s;
                m.triangles.push([a + k, a + k1, b + k1]);
                m.triangles.push([a + k, b + k1, b + k]);
            }
        }
        let c0 = m.vertices.len() as u32;
        m.vertices.push(path[0]);
        let c1 = c0 + 1;
        m.vertices.push(path[n - 1]);
        let last = (n as u32 - 1) * s;
        for k in 0..s {
            m.triangles.push([c0, (k + 1) % s, k]);
            m.triangles.push([c1, last + k, last + (k + 1) % s]);
        }
        m
    }

    /// The mesh moved by `iso`.
    #[must_use]
    pub fn transformed(&self, iso: &Isometry3<f64>) -> Self {
        Self {
            vertices: self.vertices.iter().map(|p| iso * p).collect(),
            triangles: self.triangles.clone(),
        }
    }

    /// Appends another mesh (a union of closed pieces; volumes add only if they do not overlap).
    pub fn append(&mut self, other: &TriangleMesh) {
        let off = self.vertices.len() as u32;
        self.vertices.extend_from_slice(&other.vertices);
        self.triangles.extend(
            other
                .triangles
                .iter()
                .map(|t| [t[0] + off, t[1] + off, t[2] + off]),
        );
    }

    /// Signed volume, m³ (positive for a closed, outward-wound mesh).
    pub fn volume(&self) -> f64 {
        self.triangles.iter().map(|t| self.tri(t).0).sum::<f64>() / 6.0
    }

    /// Centre of mass of the solid at uniform density, m (local frame).
    pub fn centroid(&self) -> Point3<f64> {
        let mut acc = Vector3::zeros();
        let mut v6 = 0.0;
        for t in &self.triangles {
            let (d, s) = self.tri(t);
            acc += s * d;
            v6 += d;
        }
        if v6.abs() < 1e-18 {
            return Point3::origin();
        }
        Point3::from(acc / (4.0 * v6))
    }

    /// `(a · (b × c), a + b + c)` of a triangle.
    fn tri(&self, t: &[u32; 3]) -> (f64, Vector3<f64>) {
        let [a, b, c] = t.map(|i| self.vertices[i as usize].coords);
        (a.dot(&b.cross(&c)), a + b + c)
    }

    /// Axis-aligned bounds `(min, max)` of the vertices.
    pub fn bounds(&self) -> (Point3<f64>, Point3<f64>) {
        let mut lo = Point3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
        let mut hi = Point3::new(f64::NEG_INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
        for p in &self.vertices {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        (lo, hi)
    }

    /// Vertices as parry/rapier vectors (f32).
    pub fn glam_vertices(&self) -> Vec<parry3d::math::Vector> {
        self.vertices.iter().map(point_to_glam).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn lathe_cylinder_volume_and_centroid() {
        // A 64-gon prism inscribed in a circle has area (n/2) r² sin(2π/n).
        let (r, h, n) = (0.033, 0.12, 64);
        let m = TriangleMesh::lathe(&[(0.0, r), (h, r)], n);
        let want = 0.5 * n as f64 * r * r * (2.0 * PI / n as f64).sin() * h;
        assert!(
            (m.volume() - want).abs() < 1e-12,
            "{} vs {want}",
            m.volume()
        );
        assert!((m.centroid() - Point3::new(0.0, 0.0, h / 2.0)).norm() < 1e-9);
    }

    #[test]
    fn cone_centroid_is_a_quarter_up() {
        let m = TriangleMesh::lathe(&[(0.0, 0.05), (0.2, 0.0)], 48);
        assert!((m.centroid().z - 0.05).abs() < 1e-9, "{}", m.centroid());
        assert!(m.volume() > 0.0);
    }

    #[test]
    fn cuboid_volume_and_tube_positive() {
        let b = TriangleMesh::cuboid(Vector3::new(0.1, 0.2, 0.3));
        assert!((b.volume() - 0.048).abs() < 1e-12);
        let path: Vec<_> = (0..10)
            .map(|i| Point3::new(0.0, 0.0, i as f64 * 0.01))
            .collect();
        let t = TriangleMesh::swept_tube(&path, &[0.01; 10], 32);
        let want = 0.5 * 32.0 * 1e-4 * (2.0 * PI / 32.0).sin() * 0.09;
        assert!(
            (t.volume() - want).abs() < 1e-10,
            "{} vs {want}",
            t.volume()
        );
    }
}
