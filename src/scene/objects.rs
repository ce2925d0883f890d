//! The object library: household objects with real sizes and densities.
//!
//! Every object is a closed triangle mesh in its own frame, with a mass (mesh volume × an
//! effective density: a full can counts its drink, a cereal box its air), a centre of mass, a set
//! of convex pieces for physics, and for solids of revolution an analytic diameter profile.
//!
//! Frames: a solid of revolution has its axis along local `z`, from `z = 0` (one end, where the
//! profile's `s = 0`) to `z = length_m`. Boxes are centred on the origin. The banana's arc lies in
//! the local `xz` plane. Sizes are drawn uniformly from the ranges in [`ObjectKind::sample`], which
//! follow common retail products (a 330 ml can is Ø66 × 115 mm and 0.35 kg full).

use std::collections::BTreeMap;
use std::f64::consts::PI;

use nalgebra::{Point3, Vector3};
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

use super::parts::{MAX_PIECE_EXCESS, MAX_RADIAL_GAP_M, revolution_pieces};
use crate::io::truth::DiameterProfile;
use crate::mesh::TriangleMesh;

/// Ring vertices of revolution meshes: the silhouette of the inscribed 72-gon is within
/// `1 − cos(π/72) < 0.1 %` of the true diameter.
pub const LATHE_SEGMENTS: usize = 72;

/// The kinds of object the generator knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectKind {
    /// Drink can, Ø52–68 × 90–135 mm.
    Can,
    /// Wine bottle, Ø70–80 × 290–320 mm.
    WineBottle,
    /// Shampoo bottle with a cap, Ø50–65 × 170–220 mm.
    ShampooBottle,
    /// Cup: a frustum, Ø50–60 at the foot, Ø75–90 at the rim, 80–110 mm high (solid).
    Cup,
    /// Cereal box, 180–260 × 240–300 × 50–70 mm.
    CerealBox,
    /// Tea box, 120–160 × 60–80 × 60–80 mm.
    TeaBox,
    /// Toothpaste tube tapering from the cap to the crimp, Ø32–38 × 150–190 mm.
    ToothpasteTube,
    /// Banana: a curved, tapered rod, arc 160–200 mm, Ø32–38 mm.
    Banana,
    /// Marker pen, Ø13–18 × 120–140 mm.
    MarkerPen,
    /// Ball, Ø60–75 mm (a tennis ball is 67 mm).
    Ball,
    /// Spray can with a domed top and a cap, Ø45–66 × 150–210 mm.
    SprayCan,
    /// Mug with a handle, Ø75–90 × 85–105 mm.
    Mug,
}

/// Every kind, in a fixed order.
pub const ALL_KINDS: [ObjectKind; 12] = [
    ObjectKind::Can,
    ObjectKind::WineBottle,
    ObjectKind::ShampooBottle,
    ObjectKind::Cup,
    ObjectKind::CerealBox,
    ObjectKind::TeaBox,
    ObjectKind::ToothpasteTube,
    ObjectKind::Banana,
    ObjectKind::MarkerPen,
    ObjectKind::Ball,
    ObjectKind::SprayCan,
    ObjectKind::Mug,
];

/// How an object's surface is coloured on top of its base colour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Texture {
    /// One colour.
    Plain,
    /// A printed label band between two heights along local `z`, m.
    Band {
        /// Lower edge, m.
        z0: f64,
        /// Upper edge, m.
        z1: f64,
        /// The band's colour (linear RGB, 0–1).
        colour: [f64; 3],
    },
    /// A 3D checker of cubes of `cell_m`, alternating with `colour`.
    Checker {
        /// Cell size, m.
        cell_m: f64,
        /// The second colour.
        colour: [f64; 3],
    },
    /// Stripes across local `z` of period `period_m`.
    Stripes {
        /// Period, m.
        period_m: f64,
        /// The second colour.
        colour: [f64; 3],
    },
}

impl Texture {
    /// The albedo at a point `p` (local frame) of a surface of base colour `base`.
    pub fn albedo(&self, base: [f64; 3], p: &Point3<f64>) -> [f64; 3] {
        match *self {
            Texture::Plain => base,
            Texture::Band { z0, z1, colour } => {
                if p.z >= z0 && p.z <= z1 {
                    colour
                } else {
                    base
                }
            }
            Texture::Checker { cell_m, colour } => {
                let c = (p.coords / cell_m).map(f64::floor);
                if (c.x + c.y + c.z).rem_euclid(2.0) < 1.0 {
                    base
                } else {
                    colour
                }
            }
            Texture::Stripes { period_m, colour } => {
                if (p.z / period_m + 0.25).rem_euclid(1.0) < 0.5 {
                    base
                } else {
                    colour
                }
            }
        }
    }
}

/// One object instance: geometry, mass and appearance, in its local frame.
#[derive(Debug, Clone)]
pub struct ObjectModel {
    /// Its kind.
    pub kind: ObjectKind,
    /// The drawn dimensions, m (names per kind, e.g. `diameter_m`, `height_m`).
    pub params: BTreeMap<String, f64>,
    /// The render mesh (closed), local frame.
    pub mesh: TriangleMesh,
    /// Convex pieces for physics (vertex clouds whose hulls the simulator uses), local frame.
    pub hull_parts: Vec<Vec<Point3<f64>>>,
    /// Effective density, kg/m³.
    pub density_kg_m3: f64,
    /// Mass, kg (mesh volume × density).
    pub mass_kg: f64,
    /// Centre of mass, local frame, m.
    pub com_local: Point3<f64>,
    /// For solids of revolution: the diameter profile along local `z` from `z = 0`.
    pub profile: Option<DiameterProfile>,
    /// For solids of revolution: the length along the axis, m.
    pub length_m: Option<f64>,
    /// Base colour, linear RGB 0–1.
    pub colour: [f64; 3],
    /// Surface pattern.
    pub texture: Texture,
}

impl ObjectModel {
    /// The axis of a solid of revolution in the local frame (`+z`), `None` for other kinds.
    pub fn axis_local(&self) -> Option<Vector3<f64>> {
        self.profile.as_ref().map(|_| Vector3::z())
    }

    /// Radius of the smallest origin-centred sphere holding the mesh, m.
    pub fn bounding_radius_m(&self) -> f64 {
        self.mesh
            .vertices
            .iter()
            .map(|p| (p - self.com_local).norm())
            .fold(0.0, f64::max)
    }
}

fn hsv(h: f64, s: f64, v: f64) -> [f64; 3] {
    let h6 = (h.rem_euclid(1.0)) * 6.0;
    let c = v * s;
    let x = c * (1.0 - ((h6 % 2.0) - 1.0).abs());
    let (r, g, b) = match h6 as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    [r + m, g + m, b + m]
}

/// A revolution object from a `(z, r)` profile.
fn revolution(
    kind: ObjectKind,
    params: BTreeMap<String, f64>,
    profile: Vec<(f64, f64)>,
    density: f64,
    colour: [f64; 3],
    texture: Texture,
) -> ObjectModel {
    let mesh = TriangleMesh::lathe(&profile, LATHE_SEGMENTS);
    let length = profile.last().map_or(0.0, |p| p.0) - profile[0].0;
    let prof = DiameterProfile {
        s_m: profile.iter().map(|p| p.0 - profile[0].0).collect(),
        diameter_m: profile.iter().map(|p| 2.0 * p.1).collect(),
    };
    // The render mesh's ring `i` (profile point `i`) starts at `start[i]`: one vertex for a pole,
    // `LATHE_SEGMENTS` otherwise, as `TriangleMesh::lathe` lays them out.
    let mut start = Vec::with_capacity(profile.len() + 1);
    let mut next = 0;
    for &(_, r) in &profile {
        start.push(next);
        next += if r <= 0.0 { 1 } else { LATHE_SEGMENTS };
    }
    start.push(next);
    let hull_parts = revolution_pieces(&profile, MAX_RADIAL_GAP_M, MAX_PIECE_EXCESS)
        .into_iter()
        .map(|(a, b)| mesh.vertices[start[a]..start[b + 1]].to_vec())
        .collect();
    finish(
        kind,
        params,
        mesh,
        hull_parts,
        density,
        colour,
        texture,
        Some(prof),
        Some(length),
    )
}

#[allow(clippy::too_many_arguments)]
fn finish(
    kind: ObjectKind,
    params: BTreeMap<String, f64>,
    mesh: TriangleMesh,
    hull_parts: Vec<Vec<Point3<f64>>>,
    density: f64,
    colour: [f64; 3],
    texture: Texture,
    profile: Option<DiameterProfile>,
    length_m: Option<f64>,
) -> ObjectModel {
    let vol = mesh.volume();
    ObjectModel {
        kind,
        params,
        com_local: mesh.centroid(),
        mass_kg: vol * density,
        density_kg_m3: density,
        mesh,
        hull_parts,
        profile,
        length_m,
        colour,
        texture,
    }
}

/// `n` points of a quarter-ellipse rounding from radius `r` at `z0` to radius 0 at `z0 + h`
/// (a dome), excluding the first point.
fn dome(z0: f64, r: f64, h: f64, n: usize) -> Vec<(f64, f64)> {
    (1..=n)
        .map(|i| {
            let a = PI / 2.0 * i as f64 / n as f64;
            (z0 + h * a.sin(), r * a.cos())
        })
        .collect()
}

/// A lathe profile's straight wall of radius `r` up to `z_top`, on a foot bevelled in by
/// `bevel_in` at `z = 0` and reaching `r` at `foot_z`: `(z, radius)` points.
fn footed_wall(r: f64, bevel_in: f64, foot_z: f64, z_top: f64) -> Vec<(f64, f64)> {
    vec![(0.0, r - bevel_in), (foot_z, r), (z_top, r)]
}

/// The last two profile points of a neck of radius `r` whose mouth at `z_top` is bevelled in by
/// `bevel` (as far along the axis as across it).
fn bevelled_top(z_top: f64, r: f64, bevel: f64) -> [(f64, f64); 2] {
    [(z_top - bevel, r), (z_top, r - bevel)]
}

/// A band of `colour` around the axis from `from` to `to` times `len` (of the object's height or
/// radius).
fn band(len: f64, from: f64, to: f64, colour: [f64; 3]) -> Texture {
    Texture::Band {
        z0: from * len,
        z1: to * len,
        colour,
    }
}

impl ObjectKind {
    /// The kind's name in labels and truth (`can`, `wine_bottle`, ...).
    pub fn name(self) -> &'static str {
        match self {
            ObjectKind::Can => "can",
            ObjectKind::WineBottle => "wine_bottle",
            ObjectKind::ShampooBottle => "shampoo_bottle",
            ObjectKind::Cup => "cup",
            ObjectKind::CerealBox => "cereal_box",
            ObjectKind::TeaBox => "tea_box",
            ObjectKind::ToothpasteTube => "toothpaste_tube",
            ObjectKind::Banana => "banana",
            ObjectKind::MarkerPen => "marker_pen",
            ObjectKind::Ball => "ball",
            ObjectKind::SprayCan => "spray_can",
            ObjectKind::Mug => "mug",
        }
    }

    /// The kind named `name` (as [`ObjectKind::name`] spells it).
    pub fn from_name(name: &str) -> Option<Self> {
        ALL_KINDS.into_iter().find(|k| k.name() == name)
    }

    /// Draws an instance: sizes uniform in the kind's ranges, a colour, a texture.
    pub fn sample<R: Rng>(self, rng: &mut R) -> ObjectModel {
        let mut u = |lo: f64, hi: f64| rng.random_range(lo..hi);
        let hue = u(0.0, 1.0);
        let base = hsv(hue, u(0.45, 0.85), u(0.55, 0.95));
        let second = hsv(hue + u(0.3, 0.7), u(0.3, 0.8), u(0.6, 1.0));
        let mut params = BTreeMap::new();
        let mut put = |k: &str, v: f64| {
            params.insert(k.to_string(), v);
            v
        };
        match self {
            ObjectKind::Can => {
                let d = put("diameter_m", u(0.052, 0.068));
                let h = put("height_m", u(0.09, 0.135));
                let r = d / 2.0;
                let mut prof = footed_wall(r, 0.004, 0.006, h - 0.009);
                prof.extend([(h - 0.003, r - 0.005), (h, r - 0.005)]);
                let tex = band(h, 0.25, 0.75, second);
                revolution(self, params, prof, 950.0, base, tex)
            }
            ObjectKind::WineBottle => {
                let d = put("diameter_m", u(0.070, 0.080));
                let h = put("height_m", u(0.29, 0.32));
                let dn = put("neck_diameter_m", u(0.025, 0.030));
                let (r, rn) = (d / 2.0, dn / 2.0);
                let body = 0.58 * h;
                let mut prof = footed_wall(r, 0.003, 0.004, body);
                // Shoulder: a smooth (cosine) blend from r to rn over 0.12 h.
                for i in 1..=6 {
                    let t = i as f64 / 6.0;
                    prof.push((
                        body + 0.12 * h * t,
                        rn + (r - rn) * 0.5 * (1.0 + (PI * t).cos()),
                    ));
                }
                prof.push((h - 0.008, rn));
                prof.push((h - 0.007, rn + 0.0015));
                prof.push((h, rn + 0.0015));
                let tex = band(h, 0.2, 0.45, [0.92, 0.9, 0.8]);
                let dark = [base[0] * 0.3, base[1] * 0.45, base[2] * 0.3];
                revolution(self, params, prof, 1250.0, dark, tex)
            }
            ObjectKind::ShampooBottle => {
                let d = put("diameter_m", u(0.050, 0.065));
                let h = put("height_m", u(0.17, 0.22));
                let r = d / 2.0;
                let rc = 0.0125;
                let body = h - 0.045;
                let mut prof = footed_wall(r, 0.004, 0.005, body);
                for i in 1..=4 {
                    let t = i as f64 / 4.0;
                    let a = PI / 2.0 * t;
                    prof.push((body + 0.02 * a.sin(), rc + (r - rc) * a.cos()));
                }
                prof.extend(bevelled_top(h, rc, 0.002));
                let tex = band(h, 0.3, 0.65, second);
                revolution(self, params, prof, 900.0, base, tex)
            }
            ObjectKind::Cup => {
                let d0 = put("bottom_diameter_m", u(0.050, 0.060));
                let d1 = put("top_diameter_m", u(0.075, 0.090));
                let h = put("height_m", u(0.08, 0.11));
                let prof = vec![(0.0, d0 / 2.0), (h, d1 / 2.0)];
                let tex = Texture::Stripes {
                    period_m: h / 4.0,
                    colour: second,
                };
                revolution(self, params, prof, 80.0, base, tex)
            }
            ObjectKind::CerealBox | ObjectKind::TeaBox => {
                let (w, h, t, density) = if self == ObjectKind::CerealBox {
                    (u(0.18, 0.26), u(0.24, 0.30), u(0.05, 0.07), 110.0)
                } else {
                    (u(0.12, 0.16), u(0.06, 0.08), u(0.06, 0.08), 150.0)
                };
                put("width_m", w);
                put("height_m", h);
                put("depth_m", t);
                let mesh = TriangleMesh::cuboid(Vector3::new(w / 2.0, t / 2.0, h / 2.0));
                let hull = mesh.vertices.clone();
                let tex = Texture::Checker {
                    cell_m: 0.04,
                    colour: second,
                };
                finish(
                    self,
                    params,
                    mesh,
                    vec![hull],
                    density,
                    base,
                    tex,
                    None,
                    None,
                )
            }
            ObjectKind::ToothpasteTube => {
                let d = put("diameter_m", u(0.032, 0.038));
                let l = put("length_m", u(0.15, 0.19));
                let r = d / 2.0;
                let rc = 0.009;
                // Cap at z = 0..0.014, then the tube swells to r and tapers to 0.45 r at the crimp.
                let prof = vec![
                    (0.0, rc),
                    (0.014, rc),
                    (0.016, 0.6 * r),
                    (0.03, r),
                    (0.35 * l, r),
                    (0.97 * l, 0.45 * r),
                    (l, 0.45 * r),
                ];
                let tex = Texture::Band {
                    z0: -0.01, // past the cap face at z = 0
                    z1: 0.014,
                    colour: second,
                };
                revolution(self, params, prof, 1100.0, [0.9, 0.9, 0.92], tex)
            }
            ObjectKind::MarkerPen => {
                let d = put("diameter_m", u(0.013, 0.018));
                let l = put("length_m", u(0.12, 0.14));
                let r = d / 2.0;
                let prof = vec![
                    (0.0, 0.5 * r),
                    (0.004, r),
                    (0.65 * l, r),
                    (0.65 * l + 0.001, 1.12 * r),
                    (l - 0.004, 1.12 * r),
                    (l, 0.8 * r),
                ];
                let tex = Texture::Band {
                    z0: 0.65 * l,
                    z1: l + 0.01, // past the end face at z = l
                    colour: second,
                };
                revolution(self, params, prof, 600.0, [0.92, 0.92, 0.9], tex)
            }
            ObjectKind::Ball => {
                let d = put("diameter_m", u(0.060, 0.075));
                let r = d / 2.0;
                let n = 36;
                let prof: Vec<(f64, f64)> = (0..=n)
                    .map(|i| {
                        let a = PI * i as f64 / n as f64;
                        (r * (1.0 - a.cos()), r * a.sin())
                    })
                    .collect();
                let tex = band(r, 0.9, 1.1, second);
                revolution(self, params, prof, 400.0, base, tex)
            }
            ObjectKind::SprayCan => {
                let d = put("diameter_m", u(0.045, 0.066));
                let h = put("height_m", u(0.15, 0.21));
                let r = d / 2.0;
                let body = h - 0.045;
                let mut prof = footed_wall(r, 0.003, 0.004, body);
                let dome_pts = dome(body, r, 0.012, 4);
                let rc = 0.75 * r;
                prof.extend(dome_pts.into_iter().filter(|p| p.1 > rc));
                prof.push((body + 0.010, rc));
                prof.extend(bevelled_top(h, rc, 0.004));
                let tex = band(h, 0.15, 0.7, second);
                revolution(self, params, prof, 700.0, base, tex)
            }
            ObjectKind::Banana => {
                let arc = put("arc_length_m", u(0.16, 0.20));
                let rad = put("bend_radius_m", u(0.12, 0.16));
                let d = put("diameter_m", u(0.032, 0.038));
                let n = 16;
                let phi = arc / rad;
                let mut path = Vec::new();
                let mut radii = Vec::new();
                for i in 0..=n {
                    let t = i as f64 / n as f64;
                    let a = -phi / 2.0 + phi * t;
                    path.push(Point3::new(rad * a.sin(), 0.0, rad * (1.0 - a.cos())));
                    // Tapered ends: 0.3 d at the tips, full in the middle.
                    let taper = (PI * t).sin().powf(0.5).max(0.3);
                    radii.push(0.5 * d * taper);
                }
                let mesh = TriangleMesh::swept_tube(&path, &radii, 24);
                // Convex pieces: 8 consecutive stretches of the tube, 2 path segments each (the
                // hull of a stretch bridges the inside of the bend: 4 stretches added 1–4 % to
                // the volume, 8 add under 1 %).
                let ring = 24;
                let mut parts = Vec::new();
                for p in 0..8 {
                    let (a, b) = (p * n / 8, (p + 1) * n / 8);
                    parts.push(mesh.vertices[a * ring..(b + 1) * ring].to_vec());
                }
                let yellow = [0.95, 0.8 + 0.1 * (hue - 0.5), 0.2];
                finish(
                    self,
                    params,
                    mesh,
                    parts,
                    950.0,
                    yellow,
                    Texture::Plain,
                    None,
                    None,
                )
            }
            ObjectKind::Mug => {
                let d = put("diameter_m", u(0.075, 0.090));
                let h = put("height_m", u(0.085, 0.105));
                let r = d / 2.0;
                let mut mesh =
                    TriangleMesh::lathe(&footed_wall(r, 0.003, 0.004, h), LATHE_SEGMENTS);
                let body_hull = mesh.vertices.clone();
                // Handle: a C-shaped tube of radius 6 mm in the xz plane beside +x, its ends
                // 3 mm inside the wall (the overlap counts twice in the volume: < 1 %).
                let (hr, reach) = (0.006, 0.028);
                let (za, zb) = (0.22 * h, 0.80 * h);
                let (zc, half) = ((za + zb) / 2.0, (zb - za) / 2.0);
                let n = 14;
                let path: Vec<Point3<f64>> = (0..=n)
                    .map(|i| {
                        let a = -PI / 2.0 + PI * i as f64 / n as f64;
                        Point3::new(r - 0.003 + reach * a.cos(), 0.0, zc + half * a.sin())
                    })
                    .collect();
                let handle = TriangleMesh::swept_tube(&path, &vec![hr; n + 1], 16);
                // The handle as 7 stretches of 2 path segments each (3 stretches bridged the
                // inside of the C by up to 3 mm).
                let mut parts = vec![body_hull];
                for p in 0..7 {
                    let (a, b) = (p * n / 7, ((p + 1) * n / 7).min(n));
                    parts.push(handle.vertices[a * 16..(b + 1) * 16].to_vec());
                }
                mesh.append(&handle);
                put("handle_reach_m", reach);
                let tex = band(h, 0.6, 0.7, second);
                finish(self, params, mesh, parts, 650.0, base, tex, None, None)
            }
        }
    }
}

/// `n` objects of kinds drawn uniformly from the library.
pub fn sample_objects<R: Rng>(rng: &mut R, n: usize) -> Vec<ObjectModel> {
    (0..n)
        .map(|_| {
            let k = ALL_KINDS[rng.random_range(0..ALL_KINDS.len())];
            k.sample(rng)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn masses_are_those_of_real_products() {
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(1);
        // Real ranges, kg: a 250–500 ml can full, an empty-ish wine bottle to a full one, etc.
        let ranges = [
            (ObjectKind::Can, 0.17, 0.50),
            (ObjectKind::WineBottle, 0.9, 1.6),
            (ObjectKind::ShampooBottle, 0.25, 0.75),
            (ObjectKind::Cup, 0.015, 0.06),
            (ObjectKind::CerealBox, 0.2, 0.7),
            (ObjectKind::TeaBox, 0.05, 0.2),
            (ObjectKind::ToothpasteTube, 0.06, 0.2),
            (ObjectKind::Banana, 0.08, 0.22),
            (ObjectKind::MarkerPen, 0.008, 0.03),
            (ObjectKind::Ball, 0.04, 0.1),
            (ObjectKind::SprayCan, 0.15, 0.55),
            (ObjectKind::Mug, 0.2, 0.55),
        ];
        for (k, lo, hi) in ranges {
            for _ in 0..20 {
                let o = k.sample(&mut rng);
                assert!(o.mesh.volume() > 0.0, "{k:?} inside out");
                assert!(o.mass_kg > lo && o.mass_kg < hi, "{k:?}: {} kg", o.mass_kg);
            }
        }
    }

    #[test]
    fn can_profile_matches_its_mesh() {
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(2);
        let o = ObjectKind::Can.sample(&mut rng);
        let p = o.profile.as_ref().unwrap();
        let d = o.params["diameter_m"];
        assert!((p.at(o.length_m.unwrap() / 2.0) - d).abs() < 1e-12);
        // Mesh extent equals the diameter (a vertex sits at angle 0).
        let (lo, hi) = o.mesh.bounds();
        assert!((hi.x - lo.x - d).abs() < 1e-9);
        // Can COM on the axis, near mid-height.
        assert!(
            o.com_local.x.abs() < 1e-9 && (o.com_local.z - o.length_m.unwrap() / 2.0).abs() < 0.005
        );
    }
}
