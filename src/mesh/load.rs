//! Collision meshes for grippers: STL (binary and ASCII), Wavefront OBJ and COLLADA (DAE) read
//! into vertex clouds, URDF mesh paths resolved as ROS tools resolve them, and a vertex cloud
//! turned into a parry shape.
//!
//! **One convex hull per mesh.** girth collides a gripper's meshes as their convex hulls: hull
//! against triangle mesh is the fast case in parry, and collision meshes shipped with grippers are
//! already convex or nearly so (the Panda's, for one). A concave collision mesh (a finger with a
//! notch, say) is filled in, which can only make a collision check more conservative. Split such
//! a mesh into convex parts (several `<collision>` elements) to keep its concavity.
//!
//! **Paths** ([`resolve`]): `package://PKG/REST` is looked up in every `--package-path` directory
//! first, then in every `ROS_PACKAGE_PATH` entry, the way `rospack` does: a directory that is the
//! package (named `PKG`, or whose `package.xml` names it), or holds it up to three levels down.
//! `file:///abs` and absolute paths are taken as they are; other paths are relative to the URDF's
//! directory.
//!
//! **Units.** STL and OBJ carry none; their numbers are taken as metres (as ROS does), and the
//! URDF's `scale` multiplies them. COLLADA's `<unit meter="…"/>` is applied (its `<up_axis>`
//! ignored, as rviz and DART do: a URDF mesh is authored in its link frame), as are the `<matrix>`, `<translate>`, `<rotate>` and `<scale>` of the visual-scene nodes that
//! instance each geometry.

use std::path::{Path, PathBuf};

use nalgebra::{Matrix4, Point3, Rotation3, Unit, Vector3};
use parry3d::shape::SharedShape;

/// Why a mesh could not be read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MeshError {
    /// The file could not be read.
    #[error("cannot read mesh {path}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not a mesh girth can read.
    #[error("cannot parse mesh {path}: {why}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What is wrong, with the line or element at fault.
        why: String,
    },
    /// The extension is none of `stl`, `obj`, `dae`.
    #[error("mesh {path}: unsupported format (girth reads .stl, .obj and .dae)")]
    Unsupported {
        /// The file.
        path: PathBuf,
    },
    /// The mesh has fewer than four vertices not in one plane, so it has no convex hull.
    #[error("mesh {path}: {vertices} vertices span no volume, so it has no convex hull")]
    Degenerate {
        /// The file.
        path: PathBuf,
        /// How many vertices it has.
        vertices: usize,
    },
}

fn parse_err(path: &Path, why: impl Into<String>) -> MeshError {
    MeshError::Parse {
        path: path.to_path_buf(),
        why: why.into(),
    }
}

/// Reads a mesh file's vertices in metres (before the URDF `scale`), by extension
/// (`.stl`, `.obj`, `.dae`, case-insensitive).
pub fn load_vertices(path: &Path) -> Result<Vec<Point3<f64>>, MeshError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let bytes = std::fs::read(path).map_err(|source| MeshError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let text = || String::from_utf8_lossy(&bytes).into_owned();
    let points = match ext.as_deref() {
        Some("stl") => parse_stl(&bytes).map_err(|why| parse_err(path, why))?,
        Some("obj") => parse_obj(&text()).map_err(|why| parse_err(path, why))?,
        Some("dae") => parse_dae(&text()).map_err(|why| parse_err(path, why))?,
        _ => {
            return Err(MeshError::Unsupported {
                path: path.to_path_buf(),
            });
        }
    };
    if points.is_empty() {
        return Err(parse_err(path, "no vertices"));
    }
    Ok(points)
}

/// The convex hull of `points` as a parry shape, and the hull's vertices (`f64`, same frame).
/// `None` when the points span no volume.
pub fn hull(points: &[Point3<f64>]) -> Option<(SharedShape, Vec<Point3<f64>>)> {
    let glam: Vec<_> = points.iter().map(crate::math::point_to_glam).collect();
    let shape = SharedShape::convex_hull(&glam)?;
    let verts = shape
        .as_convex_polyhedron()?
        .points()
        .iter()
        .map(|v| crate::math::point_from_glam(*v))
        .collect();
    Some((shape, verts))
}

/// Vertices of an STL file, binary or ASCII.
///
/// Binary when the size is exactly `84 + 50 n` for the `n` in its header (an ASCII file may start
/// with `solid` and still be binary, so the word alone does not decide); ASCII otherwise, read from
/// its `vertex x y z` lines.
pub fn parse_stl(bytes: &[u8]) -> Result<Vec<Point3<f64>>, String> {
    if bytes.len() >= 84 {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        if n.checked_mul(50).and_then(|b| b.checked_add(84)) == Some(bytes.len()) {
            let f = |o: usize| {
                f64::from(f32::from_le_bytes([
                    bytes[o],
                    bytes[o + 1],
                    bytes[o + 2],
                    bytes[o + 3],
                ]))
            };
            let mut pts = Vec::with_capacity(3 * n);
            for t in 0..n {
                let base = 84 + 50 * t + 12; // skip the facet normal
                for v in 0..3 {
                    let o = base + 12 * v;
                    pts.push(Point3::new(f(o), f(o + 4), f(o + 8)));
                }
            }
            return Ok(pts);
        }
    }
    let text = std::str::from_utf8(bytes).map_err(|_| {
        "neither a binary STL (size does not match its triangle count) nor ASCII text".to_string()
    })?;
    if !text.trim_start().starts_with("solid") {
        return Err("neither a binary STL (size does not match its triangle count) nor an ASCII STL (no `solid`)".into());
    }
    let mut pts = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let mut it = line.split_whitespace();
        if it.next() == Some("vertex") {
            pts.push(
                parse_xyz(&mut it)
                    .ok_or_else(|| format!("line {}: bad vertex `{}`", i + 1, line.trim()))?,
            );
        }
    }
    if pts.is_empty() {
        return Err("ASCII STL without `vertex` lines".into());
    }
    Ok(pts)
}

fn parse_xyz<'a>(it: &mut impl Iterator<Item = &'a str>) -> Option<Point3<f64>> {
    let mut c = [0.0; 3];
    for v in &mut c {
        *v = it.next()?.parse::<f64>().ok().filter(|x| x.is_finite())?;
    }
    Some(Point3::new(c[0], c[1], c[2]))
}

/// Vertices of a Wavefront OBJ file (its `v x y z [w]` lines; faces are not needed for a hull).
pub fn parse_obj(text: &str) -> Result<Vec<Point3<f64>>, String> {
    let mut pts = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let mut it = line.split_whitespace();
        if it.next() == Some("v") {
            pts.push(
                parse_xyz(&mut it)
                    .ok_or_else(|| format!("line {}: bad vertex `{}`", i + 1, line.trim()))?,
            );
        }
    }
    Ok(pts)
}

/// A minimal XML element tree, enough for COLLADA.
#[derive(Debug, Default)]
struct Node {
    name: String,
    attrs: Vec<(String, String)>,
    text: String,
    children: Vec<Node>,
}

impl Node {
    fn attr(&self, k: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(a, _)| a == k)
            .map(|(_, v)| v.as_str())
    }
    fn child(&self, n: &str) -> Option<&Node> {
        self.children.iter().find(|c| c.name == n)
    }
    fn all<'a>(&'a self, n: &'a str) -> impl Iterator<Item = &'a Node> + 'a {
        self.children.iter().filter(move |c| c.name == n)
    }
    /// Every descendant (depth first) named `n`.
    fn descendants<'a>(&'a self, n: &str, out: &mut Vec<&'a Node>) {
        for c in &self.children {
            if c.name == n {
                out.push(c);
            }
            c.descendants(n, out);
        }
    }
    fn numbers(&self) -> Result<Vec<f64>, String> {
        self.text
            .split_whitespace()
            .map(|s| {
                s.parse::<f64>()
                    .map_err(|_| format!("<{}>: `{s}` is not a number", self.name))
            })
            .collect()
    }
}

fn parse_xml(text: &str) -> Result<Node, String> {
    use quick_xml::events::{BytesStart, Event};
    let mut reader = quick_xml::Reader::from_str(text);
    let mut stack = vec![Node::default()];
    let open = |e: &BytesStart| -> Result<Node, String> {
        let name = String::from_utf8_lossy(e.local_name().as_ref()).into_owned();
        let mut attrs = Vec::new();
        for a in e.attributes() {
            let a = a.map_err(|err| format!("<{name}>: {err}"))?;
            let k = String::from_utf8_lossy(a.key.local_name().as_ref()).into_owned();
            let v = a
                .unescape_value()
                .map_err(|err| format!("<{name}>: {err}"))?
                .into_owned();
            attrs.push((k, v));
        }
        Ok(Node {
            name,
            attrs,
            ..Node::default()
        })
    };
    loop {
        let pos = reader.buffer_position();
        match reader
            .read_event()
            .map_err(|e| format!("XML error near byte {pos}: {e}"))?
        {
            Event::Start(e) => stack.push(open(&e)?),
            Event::Empty(e) => {
                let n = open(&e)?;
                stack.last_mut().expect("root").children.push(n);
            }
            Event::End(_) => {
                let n = stack.pop().expect("balanced");
                let Some(parent) = stack.last_mut() else {
                    return Err("unbalanced XML".into());
                };
                parent.children.push(n);
            }
            Event::Text(t) => {
                let s = t.decode().map_err(|e| format!("XML text: {e}"))?;
                let top = stack.last_mut().expect("root");
                top.text.push_str(&s);
                top.text.push(' ');
            }
            Event::Eof => break,
            _ => {}
        }
    }
    if stack.len() != 1 {
        return Err("XML ends inside an element".into());
    }
    Ok(stack.pop().expect("root"))
}

/// Vertices of a COLLADA file: every `<triangles>`, `<polylist>`, `<polygons>` (and `<tristrips>`,
/// `<trifans>`) primitive's referenced positions, placed by each `<instance_geometry>`'s node
/// transforms in the visual scene (geometries no node instances are taken untransformed when the
/// file has no visual scene), scaled by `<unit meter>`. `<up_axis>` is ignored, as ROS tools do.
pub fn parse_dae(text: &str) -> Result<Vec<Point3<f64>>, String> {
    let doc = parse_xml(text)?;
    let root = doc.child("COLLADA").ok_or("no <COLLADA> root element")?;
    let asset = root.child("asset");
    let meter = match asset
        .and_then(|a| a.child("unit"))
        .and_then(|u| u.attr("meter"))
    {
        Some(m) => m
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|m| *m > 0.0 && m.is_finite())
            .ok_or(format!("<unit meter=\"{m}\"> is not a positive number"))?,
        None => 1.0,
    };
    // `<up_axis>` is ignored, as robotics loaders do (assimp with
    // AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION in rviz and DART): a URDF mesh is authored in
    // its link frame.
    let global = Matrix4::new_scaling(meter);

    let mut geoms = Vec::new();
    root.descendants("geometry", &mut geoms);
    let geometry_points = |id: &str| -> Result<Vec<Point3<f64>>, String> {
        let g = geoms
            .iter()
            .find(|g| g.attr("id") == Some(id))
            .ok_or(format!(
                "<instance_geometry url=\"#{id}\"> names no <geometry>"
            ))?;
        geometry_vertices(g)
    };

    let mut out = Vec::new();
    let mut scenes = Vec::new();
    root.descendants("visual_scene", &mut scenes);
    if let Some(scene) = scenes.first() {
        fn walk(
            node: &Node,
            parent: Matrix4<f64>,
            f: &GeometryLookup,
            out: &mut Vec<Point3<f64>>,
        ) -> Result<(), String> {
            let mut m = parent;
            for c in &node.children {
                let v = || c.numbers();
                match c.name.as_str() {
                    "matrix" => {
                        let n = v()?;
                        if n.len() != 16 {
                            return Err(format!("<matrix> with {} numbers, not 16", n.len()));
                        }
                        m *= Matrix4::from_row_slice(&n);
                    }
                    "translate" => {
                        let n = v()?;
                        if n.len() != 3 {
                            return Err("<translate> needs 3 numbers".into());
                        }
                        m *= Matrix4::new_translation(&Vector3::new(n[0], n[1], n[2]));
                    }
                    "rotate" => {
                        let n = v()?;
                        if n.len() != 4 {
                            return Err("<rotate> needs 4 numbers".into());
                        }
                        let axis = Vector3::new(n[0], n[1], n[2]);
                        if axis.norm() > 0.0 {
                            m *= Rotation3::from_axis_angle(
                                &Unit::new_normalize(axis),
                                n[3].to_radians(),
                            )
                            .to_homogeneous();
                        }
                    }
                    "scale" => {
                        let n = v()?;
                        if n.len() != 3 {
                            return Err("<scale> needs 3 numbers".into());
                        }
                        m *= Matrix4::new_nonuniform_scaling(&Vector3::new(n[0], n[1], n[2]));
                    }
                    _ => {}
                }
            }
            for c in &node.children {
                match c.name.as_str() {
                    "instance_geometry" => {
                        let url = c.attr("url").unwrap_or("");
                        let pts = f(url.trim_start_matches('#'))?;
                        out.extend(pts.iter().map(|p| m.transform_point(p)));
                    }
                    "node" => walk(c, m, f, out)?,
                    _ => {}
                }
            }
            Ok(())
        }
        for n in scene.all("node") {
            walk(n, global, &geometry_points, &mut out)?;
        }
    } else {
        for g in &geoms {
            out.extend(
                geometry_vertices(g)?
                    .iter()
                    .map(|p| global.transform_point(p)),
            );
        }
    }
    if out.is_empty() {
        return Err("no triangles in any <geometry>".into());
    }
    Ok(out)
}

/// Looks a `<geometry>` up by id and returns its positions.
type GeometryLookup<'a> = dyn Fn(&str) -> Result<Vec<Point3<f64>>, String> + 'a;

/// The positions one `<geometry>`'s primitives reference, in the geometry's own frame.
fn geometry_vertices(g: &Node) -> Result<Vec<Point3<f64>>, String> {
    let gid = g.attr("id").unwrap_or("?");
    let Some(mesh) = g.child("mesh") else {
        return Ok(Vec::new());
    }; // splines etc. carry no triangles
    let source = |id: &str| -> Result<Vec<Point3<f64>>, String> {
        let s = mesh
            .all("source")
            .find(|s| s.attr("id") == Some(id))
            .ok_or(format!("geometry {gid}: no <source id=\"{id}\">"))?;
        let arr = s
            .child("float_array")
            .ok_or(format!("geometry {gid}: source {id} has no <float_array>"))?;
        let n = arr.numbers()?;
        let stride = s
            .child("technique_common")
            .and_then(|t| t.child("accessor"))
            .and_then(|a| a.attr("stride"))
            .and_then(|s| s.parse::<usize>().ok())
            .unwrap_or(3)
            .max(3);
        Ok(n.chunks_exact(stride)
            .map(|c| Point3::new(c[0], c[1], c[2]))
            .collect())
    };
    // <vertices id> maps to a POSITION source.
    let vertices = mesh.child("vertices");
    let positions_of = |src: &str| -> Result<Vec<Point3<f64>>, String> {
        let src = src.trim_start_matches('#');
        if let Some(v) = vertices.filter(|v| v.attr("id") == Some(src)) {
            let p = v
                .all("input")
                .find(|i| i.attr("semantic") == Some("POSITION"))
                .and_then(|i| i.attr("source"))
                .ok_or(format!(
                    "geometry {gid}: <vertices> without a POSITION input"
                ))?;
            source(p.trim_start_matches('#'))
        } else {
            source(src)
        }
    };
    let mut out = Vec::new();
    for prim in mesh.children.iter().filter(|c| {
        matches!(
            c.name.as_str(),
            "triangles" | "polylist" | "polygons" | "tristrips" | "trifans"
        )
    }) {
        let inputs: Vec<&Node> = prim.all("input").collect();
        let Some(vin) = inputs.iter().find(|i| i.attr("semantic") == Some("VERTEX")) else {
            return Err(format!(
                "geometry {gid}: <{}> without a VERTEX input",
                prim.name
            ));
        };
        let offset = vin
            .attr("offset")
            .and_then(|o| o.parse::<usize>().ok())
            .unwrap_or(0);
        let width = inputs
            .iter()
            .filter_map(|i| i.attr("offset").and_then(|o| o.parse::<usize>().ok()))
            .max()
            .unwrap_or(0)
            + 1;
        let pos = positions_of(vin.attr("source").unwrap_or(""))?;
        for p in prim.all("p") {
            let idx = p.numbers()?;
            for chunk in idx.chunks(width) {
                let Some(&i) = chunk.get(offset) else {
                    continue;
                };
                let i = i as usize;
                out.push(*pos.get(i).ok_or(format!(
                    "geometry {gid}: index {i} beyond its {} positions",
                    pos.len()
                ))?);
            }
        }
    }
    Ok(out)
}

/// Where a URDF mesh `filename` is, and every path tried on the way (for error messages).
///
/// `package_paths` are searched before the `ROS_PACKAGE_PATH` entries `ros_package_path` holds
/// (pass `std::env::var_os("ROS_PACKAGE_PATH")`). See the module docs for the rules.
pub fn resolve(
    filename: &str,
    urdf_dir: &Path,
    package_paths: &[PathBuf],
    ros_package_path: Option<&std::ffi::OsStr>,
) -> Result<PathBuf, Vec<PathBuf>> {
    if let Some(rest) = filename.strip_prefix("package://") {
        let (pkg, rel) = rest.split_once('/').unwrap_or((rest, ""));
        let mut roots: Vec<PathBuf> = package_paths.to_vec();
        if let Some(rpp) = ros_package_path {
            roots.extend(std::env::split_paths(rpp).filter(|p| !p.as_os_str().is_empty()));
        }
        let mut tried = Vec::new();
        for root in &roots {
            let dirs = package_dirs(root, pkg, 3);
            if dirs.is_empty() {
                tried.push(root.join(pkg).join(rel));
            }
            for dir in dirs {
                let p = dir.join(rel);
                if p.is_file() {
                    return Ok(p);
                }
                tried.push(p);
            }
        }
        return Err(tried);
    }
    let p = match filename.strip_prefix("file://") {
        Some(abs) => PathBuf::from(abs),
        None if Path::new(filename).is_absolute() => PathBuf::from(filename),
        None => clean(&urdf_dir.join(filename)),
    };
    if p.is_file() { Ok(p) } else { Err(vec![p]) }
}

/// `p` without its `.` components (`a/./b` → `a/b`); `..` is kept, as symlinks make it unsafe to fold.
fn clean(p: &Path) -> PathBuf {
    p.components()
        .filter(|c| !matches!(c, std::path::Component::CurDir))
        .collect()
}

/// Directories under `root` (itself included, `depth` levels down) that are package `pkg`: named
/// `pkg`, or holding a `package.xml` whose `<name>` is `pkg`.
fn package_dirs(root: &Path, pkg: &str, depth: usize) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let is_pkg = |d: &Path| {
        d.file_name().is_some_and(|n| n == pkg)
            || std::fs::read_to_string(d.join("package.xml"))
                .is_ok_and(|x| x.contains(&format!("<name>{pkg}</name>")))
    };
    if root.is_dir() && is_pkg(root) {
        out.push(root.to_path_buf());
    }
    if depth > 0
        && let Ok(rd) = std::fs::read_dir(root)
    {
        let mut subs: Vec<PathBuf> = rd
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.is_dir())
            .collect();
        subs.sort();
        for s in subs {
            out.extend(package_dirs(&s, pkg, depth - 1));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit cube's 8 corners as 12 triangles (two per face).
    fn cube_tris() -> Vec<[[f32; 3]; 3]> {
        let c = |i: usize| [(i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32];
        let quads = [
            [0, 1, 3, 2],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 3, 7, 6],
            [0, 2, 6, 4],
            [1, 3, 7, 5],
        ];
        quads
            .iter()
            .flat_map(|q| [[c(q[0]), c(q[1]), c(q[2])], [c(q[0]), c(q[2]), c(q[3])]])
            .collect()
    }

    #[test]
    fn binary_stl_starting_with_solid_is_read_as_binary() {
        let tris = cube_tris();
        let mut b = b"solid but binary".to_vec();
        b.resize(80, 0);
        b.extend((tris.len() as u32).to_le_bytes());
        for t in &tris {
            b.extend([0u8; 12]);
            for v in t {
                for x in v {
                    b.extend(x.to_le_bytes());
                }
            }
            b.extend([0u8; 2]);
        }
        let pts = parse_stl(&b).unwrap();
        assert_eq!(pts.len(), 36);
        let (_, hull) = hull(&pts).unwrap();
        assert_eq!(hull.len(), 8);
    }

    #[test]
    fn ascii_stl_and_obj() {
        let stl = "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n";
        assert_eq!(
            parse_stl(stl.as_bytes()).unwrap()[1],
            Point3::new(1.0, 0.0, 0.0)
        );
        assert!(
            parse_stl(b"solid x\nvertex 1 2\n")
                .unwrap_err()
                .contains("line 2")
        );
        let obj = "# c\nv 1 2 3\nvt 0 0\nv 4 5 6 1.0\nf 1 2 1\n";
        assert_eq!(
            parse_obj(obj).unwrap(),
            vec![Point3::new(1.0, 2.0, 3.0), Point3::new(4.0, 5.0, 6.0)]
        );
    }

    #[test]
    fn dae_applies_unit_up_axis_and_node_transforms() {
        // One triangle at x = 1..2 (in mm, Z up), instanced by a node translated by 10 mm in z and
        // scaled by 2 in x.
        let dae = r##"<?xml version="1.0"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
 <asset><unit meter="0.001" name="millimetre"/><up_axis>Z_UP</up_axis></asset>
 <library_geometries><geometry id="g"><mesh>
  <source id="g-pos"><float_array id="g-arr" count="9">1 0 0 2 0 0 1 1 0</float_array>
   <technique_common><accessor source="#g-arr" count="3" stride="3"/></technique_common></source>
  <source id="g-nrm"><float_array id="n-arr" count="3">0 0 1</float_array></source>
  <vertices id="g-v"><input semantic="POSITION" source="#g-pos"/></vertices>
  <triangles count="1"><input semantic="VERTEX" source="#g-v" offset="0"/><input semantic="NORMAL" source="#g-nrm" offset="1"/>
   <p>0 0 1 0 2 0</p></triangles>
 </mesh></geometry></library_geometries>
 <library_visual_scenes><visual_scene id="s"><node id="n"><translate>0 0 10</translate><scale>2 1 1</scale>
  <instance_geometry url="#g"/></node></visual_scene></library_visual_scenes>
</COLLADA>"##;
        let pts = parse_dae(dae).unwrap();
        assert_eq!(pts.len(), 3);
        // (2, 0, 0) mm scaled ×2 in x -> 4 mm, lifted 10 mm.
        assert!(
            (pts[1] - Point3::new(0.004, 0.0, 0.010)).norm() < 1e-12,
            "{:?}",
            pts[1]
        );
        // Y_UP changes nothing: a URDF mesh is in its link's frame whatever the file says.
        let y_up = dae.replace("Z_UP", "Y_UP");
        assert_eq!(parse_dae(&y_up).unwrap(), pts);
        assert!(parse_dae("<COLLADA><library_geometries>").is_err());
    }

    #[test]
    fn dae_polylist_under_nested_matrix_and_rotate_nodes() {
        // A quad as a <polylist> (4 vertices, interleaved with normals), in a node with a 4x4
        // <matrix> translating by (1, 2, 3) m, inside a node turning 90° about z.
        let dae = r##"<COLLADA><library_geometries><geometry id="q"><mesh>
  <source id="p"><float_array id="pa" count="12">1 0 0  0 1 0  -1 0 0  0 -1 0</float_array></source>
  <vertices id="v"><input semantic="POSITION" source="#p"/></vertices>
  <polylist count="1"><input semantic="VERTEX" source="#v" offset="0"/><input semantic="NORMAL" source="#p" offset="1"/>
   <vcount>4</vcount><p>0 9 1 9 2 9 3 9</p></polylist>
 </mesh></geometry></library_geometries>
 <library_visual_scenes><visual_scene id="s"><node><rotate>0 0 1 90</rotate>
  <node><matrix>1 0 0 1  0 1 0 2  0 0 1 3  0 0 0 1</matrix><instance_geometry url="#q"/></node>
 </node></visual_scene></library_visual_scenes></COLLADA>"##;
        let pts = parse_dae(dae).unwrap();
        assert_eq!(pts.len(), 4);
        // (1, 0, 0) + (1, 2, 3) = (2, 2, 3), turned 90° about z -> (-2, 2, 3).
        assert!(
            (pts[0] - Point3::new(-2.0, 2.0, 3.0)).norm() < 1e-12,
            "{:?}",
            pts[0]
        );
        // An index beyond the positions is an error naming the geometry.
        let bad = dae.replace("<p>0 9 1 9 2 9 3 9</p>", "<p>0 0 7 0 2 0 3 0</p>");
        assert!(parse_dae(&bad).unwrap_err().contains("geometry q"));
    }

    #[test]
    fn package_paths_resolve_by_directory_name_and_package_xml() {
        let tmp = tempfile::tempdir().unwrap();
        let pkg = tmp.path().join("ws/src/my_desc_dir");
        std::fs::create_dir_all(pkg.join("meshes")).unwrap();
        std::fs::write(
            pkg.join("package.xml"),
            "<package><name>my_desc</name></package>",
        )
        .unwrap();
        std::fs::write(pkg.join("meshes/a.stl"), "solid").unwrap();
        let found = resolve(
            "package://my_desc/meshes/a.stl",
            Path::new("/nowhere"),
            &[tmp.path().join("ws")],
            None,
        )
        .unwrap();
        assert_eq!(found, pkg.join("meshes/a.stl"));
        let rpp =
            std::env::join_paths([tmp.path().join("none"), tmp.path().join("ws/src")]).unwrap();
        assert_eq!(
            resolve(
                "package://my_desc/meshes/a.stl",
                Path::new("/"),
                &[],
                Some(&rpp)
            )
            .unwrap(),
            pkg.join("meshes/a.stl")
        );
        let err = resolve(
            "package://other/x.stl",
            Path::new("/"),
            &[tmp.path().to_path_buf()],
            None,
        )
        .unwrap_err();
        assert_eq!(err, vec![tmp.path().join("other/x.stl")]);
        assert_eq!(
            resolve("m/x.stl", Path::new("/u"), &[], None).unwrap_err(),
            vec![PathBuf::from("/u/m/x.stl")]
        );
    }
}
