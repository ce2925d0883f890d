//! Wavefront OBJ: reading `v` and `f` lines into a [`TriangleMesh`], and writing one.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::Point3;

use super::{MeshError, TriangleMesh};

/// Parses OBJ text: `v x y z [w]` and `f a b c ...` lines (1-based or negative indices, `a/t/n`
/// forms allowed; polygons are fanned into triangles); other lines are ignored. An error gives the
/// 1-based line and what is wrong with it.
pub fn parse_obj(text: &str) -> Result<TriangleMesh, (usize, String)> {
    let bad = |line: usize, why: String| (line, why);
    let mut m = TriangleMesh::default();
    for (n, l) in text.lines().enumerate() {
        let mut it = l.split_whitespace();
        match it.next() {
            Some("v") => {
                let c: Vec<f64> = it
                    .take(3)
                    .map(str::parse)
                    .collect::<Result<_, _>>()
                    .map_err(|e| bad(n + 1, format!("vertex: {e}")))?;
                if c.len() != 3 || c.iter().any(|x| !x.is_finite()) {
                    return Err(bad(n + 1, "vertex needs 3 finite coordinates".into()));
                }
                m.vertices.push(Point3::new(c[0], c[1], c[2]));
            }
            Some("f") => {
                let nv = m.vertices.len() as i64;
                let idx: Vec<u32> = it
                    .map(|t| {
                        let i: i64 = t
                            .split('/')
                            .next()
                            .unwrap_or("")
                            .parse()
                            .map_err(|_| bad(n + 1, format!("face index {t:?}")))?;
                        let k = if i < 0 { nv + i } else { i - 1 };
                        if k < 0 || k >= nv {
                            return Err(bad(
                                n + 1,
                                format!("face index {i} outside the {nv} vertices so far"),
                            ));
                        }
                        Ok(k as u32)
                    })
                    .collect::<Result<_, _>>()?;
                if idx.len() < 3 {
                    return Err(bad(n + 1, "face needs at least 3 vertices".into()));
                }
                for k in 1..idx.len() - 1 {
                    m.triangles.push([idx[0], idx[k], idx[k + 1]]);
                }
            }
            _ => {}
        }
    }
    Ok(m)
}

impl TriangleMesh {
    /// Reads a Wavefront OBJ file (see [`parse_obj`]).
    pub fn from_obj_file(path: &Path) -> Result<Self, MeshError> {
        let text = std::fs::read_to_string(path).map_err(|source| MeshError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        parse_obj(&text).map_err(|(line, why)| MeshError::Parse {
            path: path.to_path_buf(),
            line: Some(line),
            why,
        })
    }

    /// Wavefront OBJ text (metres, `v` then `f` lines, 1-based indices).
    pub fn to_obj(&self, comment: &str) -> String {
        let mut s = String::with_capacity(self.vertices.len() * 40 + self.triangles.len() * 20);
        for line in comment.lines() {
            let _ = writeln!(s, "# {line}");
        }
        for p in &self.vertices {
            let _ = writeln!(s, "v {:.6} {:.6} {:.6}", p.x, p.y, p.z);
        }
        for t in &self.triangles {
            let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn obj_round_trip_and_errors_name_the_line() {
        let m = TriangleMesh::lathe(&[(0.0, 0.03), (0.1, 0.03)], 12);
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.obj");
        std::fs::write(&p, m.to_obj("test")).unwrap();
        let back = TriangleMesh::from_obj_file(&p).unwrap();
        assert_eq!(back.triangles, m.triangles);
        // Coordinates are written to 1 µm: on a 30 mm radius and 100 mm height the volume moves by
        // at most 2·0.5e-6/0.03 + 0.5e-6/0.1 ≈ 4e-5 of itself.
        assert!((back.volume() / m.volume() - 1.0).abs() < 1e-4);
        std::fs::write(&p, "v 0 0 0\nv 1 0 0\nf 1 2 5\n").unwrap();
        let e = TriangleMesh::from_obj_file(&p).unwrap_err().to_string();
        assert!(e.contains("c.obj:3") && e.contains("outside"), "{e}");
    }
}
