//! Reading mesh files: STL (binary and ASCII), Wavefront OBJ and COLLADA (DAE), by extension, into
//! one [`TriangleMesh`].
//!
//! **Units.** STL and OBJ carry none; their numbers are taken as metres (as ROS does; a URDF's
//! `scale` multiplies them afterwards). COLLADA's `<unit meter="…"/>` is applied (its `<up_axis>`
//! ignored, as rviz and DART do: a URDF mesh is authored in its link frame), as are the
//! `<matrix>`, `<translate>`, `<rotate>` and `<scale>` of the visual-scene nodes that instance each
//! geometry.
//!
//! **Triangles.** STL's facets, OBJ's faces (polygons fanned), COLLADA's `<triangles>`,
//! `<polylist>` and `<polygons>` (fanned), `<tristrips>` and `<trifans>`. Vertices are kept in file
//! order and not merged (a hull or a BVH does not need them shared).

use std::path::Path;

use nalgebra::{Matrix4, Point3, Rotation3, Unit, Vector3};

use super::obj::parse_obj;
use super::{MeshError, TriangleMesh};

fn parse_err(path: &Path, line: Option<usize>, why: impl Into<String>) -> MeshError {
    MeshError::Parse {
        path: path.to_path_buf(),
        line,
        why: why.into(),
    }
}

/// Reads a mesh file in metres, by extension (`.stl`, `.obj`, `.dae`, case-insensitive).
///
/// ```
/// # let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("tri.obj");
/// std::fs::write(&path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
/// let mesh = girth::mesh::load(&path).unwrap();
/// assert_eq!((mesh.vertices.len(), mesh.triangles.len()), (3, 1));
/// assert!(girth::mesh::load(&dir.path().join("tri.ply")).is_err()); // not a mesh format
/// ```
pub fn load(path: &Path) -> Result<TriangleMesh, MeshError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if !matches!(ext.as_deref(), Some("stl" | "obj" | "dae")) {
        return Err(MeshError::Unsupported {
            path: path.to_path_buf(),
        });
    }
    let bytes = std::fs::read(path).map_err(|source| MeshError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let text = || String::from_utf8_lossy(&bytes).into_owned();
    let mesh = match ext.as_deref() {
        Some("stl") => parse_stl(&bytes).map_err(|why| parse_err(path, None, why))?,
        Some("obj") => parse_obj(&text()).map_err(|(l, why)| parse_err(path, Some(l), why))?,
        _ => parse_dae(&text()).map_err(|why| parse_err(path, None, why))?,
    };
    if mesh.vertices.is_empty() {
        return Err(parse_err(path, None, "no vertices"));
    }
    Ok(mesh)
}

/// Consecutive vertex triples as triangles (STL's unshared facets).
fn soup(vertices: Vec<Point3<f64>>) -> TriangleMesh {
    let n = (vertices.len() / 3) as u32;
    TriangleMesh {
        vertices,
        triangles: (0..n).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect(),
    }
}

/// An STL file, binary or ASCII.
///
/// Binary when the size is exactly `84 + 50 n` for the `n` in its header (an ASCII file may start
/// with `solid` and still be binary, so the word alone does not decide); ASCII otherwise, read from
/// its `vertex x y z` lines.
pub fn parse_stl(bytes: &[u8]) -> Result<TriangleMesh, String> {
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
            return Ok(soup(pts));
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
    Ok(soup(pts))
}

fn parse_xyz<'a>(it: &mut impl Iterator<Item = &'a str>) -> Option<Point3<f64>> {
    let mut c = [0.0; 3];
    for v in &mut c {
        *v = it.next()?.parse::<f64>().ok().filter(|x| x.is_finite())?;
    }
    Some(Point3::new(c[0], c[1], c[2]))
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

/// A COLLADA file: every `<triangles>`, `<polylist>`, `<polygons>` (and `<tristrips>`,
/// `<trifans>`) primitive, placed by each `<instance_geometry>`'s node transforms in the visual
/// scene (geometries no node instances are taken untransformed when the file has no visual scene),
/// scaled by `<unit meter>`. `<up_axis>` is ignored, as ROS tools do.
pub fn parse_dae(text: &str) -> Result<TriangleMesh, String> {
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
    let geometry_points = |id: &str| -> Result<TriangleMesh, String> {
        let g = geoms
            .iter()
            .find(|g| g.attr("id") == Some(id))
            .ok_or(format!(
                "<instance_geometry url=\"#{id}\"> names no <geometry>"
            ))?;
        geometry_mesh(g)
    };

    let mut out = TriangleMesh::default();
    let mut scenes = Vec::new();
    root.descendants("visual_scene", &mut scenes);
    if let Some(scene) = scenes.first() {
        fn walk(
            node: &Node,
            parent: Matrix4<f64>,
            f: &GeometryLookup,
            out: &mut TriangleMesh,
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
                        out.append(&placed(f(url.trim_start_matches('#'))?, &m));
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
            out.append(&placed(geometry_mesh(g)?, &global));
        }
    }
    if out.vertices.is_empty() {
        return Err("no triangles in any <geometry>".into());
    }
    Ok(out)
}

/// Looks a `<geometry>` up by id and returns its mesh.
type GeometryLookup<'a> = dyn Fn(&str) -> Result<TriangleMesh, String> + 'a;

/// `mesh` with its vertices mapped by the homogeneous `m` (a node's transform, any affine map).
fn placed(mut mesh: TriangleMesh, m: &Matrix4<f64>) -> TriangleMesh {
    for p in &mut mesh.vertices {
        *p = m.transform_point(p);
    }
    mesh
}

/// `ids` (one primitive's vertices in order) as triangles: a fan from the first (a polygon, a
/// fan) or a strip (alternate windings).
fn triangulate(ids: &[u32], strip: bool, out: &mut Vec<[u32; 3]>) {
    for k in 0..ids.len().saturating_sub(2) {
        out.push(match (strip, k % 2) {
            (false, _) => [ids[0], ids[k + 1], ids[k + 2]],
            (true, 0) => [ids[k], ids[k + 1], ids[k + 2]],
            (true, _) => [ids[k + 1], ids[k], ids[k + 2]],
        });
    }
}

/// One `<geometry>`'s primitives as a mesh, in the geometry's own frame (every referenced
/// position a vertex of its own, in file order).
fn geometry_mesh(g: &Node) -> Result<TriangleMesh, String> {
    let gid = g.attr("id").unwrap_or("?");
    let mut out = TriangleMesh::default();
    let Some(mesh) = g.child("mesh") else {
        return Ok(out);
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
        let mut all: Vec<u32> = Vec::new();
        for p in prim.all("p") {
            let idx = p.numbers()?;
            let mut ids = Vec::with_capacity(idx.len() / width);
            for chunk in idx.chunks(width) {
                let Some(&i) = chunk.get(offset) else {
                    continue;
                };
                let i = i as usize;
                ids.push(out.vertices.len() as u32);
                out.vertices.push(*pos.get(i).ok_or(format!(
                    "geometry {gid}: index {i} beyond its {} positions",
                    pos.len()
                ))?);
            }
            match prim.name.as_str() {
                "polygons" | "trifans" => triangulate(&ids, false, &mut out.triangles),
                "tristrips" => triangulate(&ids, true, &mut out.triangles),
                _ => all.extend(ids),
            }
        }
        // <triangles> in threes; <polylist> by its <vcount> (threes when it has none).
        let counts = match prim.child("vcount") {
            Some(v) if prim.name == "polylist" => v.numbers()?,
            _ => Vec::new(),
        };
        let mut rest: &[u32] = &all;
        for n in counts {
            let n = (n.max(0.0) as usize).min(rest.len());
            triangulate(&rest[..n], false, &mut out.triangles);
            rest = &rest[n..];
        }
        for t in rest.chunks_exact(3) {
            out.triangles.push([t[0], t[1], t[2]]);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::obj::parse_obj;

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
        let m = parse_stl(&b).unwrap();
        assert_eq!((m.vertices.len(), m.triangles.len()), (36, 12));
        // Facet t is vertices 3t, 3t + 1, 3t + 2, as written.
        assert_eq!(m.triangles[11], [33, 34, 35]);
        assert_eq!(m.vertices[35], Point3::new(1.0, 0.0, 1.0));
        let (_, hull) = crate::mesh::convex_hull(&m.vertices).unwrap();
        assert_eq!(hull.len(), 8);
    }

    #[test]
    fn ascii_stl_and_obj() {
        let stl = "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n";
        assert_eq!(
            parse_stl(stl.as_bytes()).unwrap().vertices[1],
            Point3::new(1.0, 0.0, 0.0)
        );
        assert!(
            parse_stl(b"solid x\nvertex 1 2\n")
                .unwrap_err()
                .contains("line 2")
        );
        let obj = "# c\nv 1 2 3\nvt 0 0\nv 4 5 6 1.0\nf 1 2 1\n";
        let m = parse_obj(obj).unwrap();
        assert_eq!(
            m.vertices,
            vec![Point3::new(1.0, 2.0, 3.0), Point3::new(4.0, 5.0, 6.0)]
        );
        assert_eq!(m.triangles, vec![[0, 1, 0]]);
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
        let m = parse_dae(dae).unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2]]);
        let pts = m.vertices;
        assert_eq!(pts.len(), 3);
        // (2, 0, 0) mm scaled ×2 in x -> 4 mm, lifted 10 mm.
        assert!(
            (pts[1] - Point3::new(0.004, 0.0, 0.010)).norm() < 1e-12,
            "{:?}",
            pts[1]
        );
        // Y_UP changes nothing: a URDF mesh is in its link's frame whatever the file says.
        let y_up = dae.replace("Z_UP", "Y_UP");
        assert_eq!(parse_dae(&y_up).unwrap().vertices, pts);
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
        let m = parse_dae(dae).unwrap();
        // The quad fanned into two triangles.
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        let pts = m.vertices;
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
    fn dae_geometry_instanced_twice_is_placed_twice() {
        // One finger geometry, instanced by two nodes 0.1 m apart (as a two-finger file may be).
        let dae = r##"<COLLADA><library_geometries><geometry id="f"><mesh>
  <source id="p"><float_array id="pa" count="9">0 0 0  1 0 0  0 1 0</float_array></source>
  <vertices id="v"><input semantic="POSITION" source="#p"/></vertices>
  <triangles count="1"><input semantic="VERTEX" source="#v" offset="0"/><p>0 1 2</p></triangles>
 </mesh></geometry></library_geometries>
 <library_visual_scenes><visual_scene id="s">
  <node><instance_geometry url="#f"/></node>
  <node><translate>0 0 0.1</translate><instance_geometry url="#f"/></node>
 </visual_scene></library_visual_scenes></COLLADA>"##;
        let m = parse_dae(dae).unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2], [3, 4, 5]]);
        assert_eq!(m.vertices[3], Point3::new(0.0, 0.0, 0.1));
    }
}
