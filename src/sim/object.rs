//! The grasped object as a rigid body: convex parts in its local frame, its pose in the camera
//! frame, its mass and centre of mass.
//!
//! - [`Object::from_truth`]: a generated scene's object — the generator's own convex parts
//!   (`collision_parts`, an OBJ with one `o part_<k>` group per part) when the truth names them;
//!   otherwise a solid of revolution's truth diameter profile as a stack of convex frustums, or
//!   the convex hull of the truth mesh (with a warning: a concave object is filled in).
//! - [`Object::from_profile`]: the solid of revolution of a measured [`Profile`], a stack of
//!   convex frustums between consecutive valid segments' axis points (straight runs within the
//!   measuring noise merged), at a stated density; [`Object::from_measured`]: the measured
//!   ball, box or solid of revolution, as the profile's shape model says.
//! - [`Object::solid_of_revolution`], [`Object::new`]: analytic objects for tests and callers.
//!
//! A frustum is the convex hull of two rings of [`RING_VERTICES`] points on the true circles (an
//! inscribed polygon: the width across it is within `d (1 − cos(π/n))` below the diameter,
//! 0.29 mm at 60 mm). Inertia is that of the parts at uniform density scaled to the mass, about
//! the given centre of mass.

use std::path::Path;

use nalgebra::{Isometry3, Point3, Unit, UnitQuaternion, Vector3};
use parry3d::mass_properties::MassProperties;
use parry3d::shape::SharedShape;

use super::{DiameterProfile, ObjectTruth, Profile, SimError, TriangleMesh};

/// Convex parts, each with its pose in the object's local frame.
pub type Parts = Vec<(Isometry3<f64>, SharedShape)>;
use crate::math::{point_to_glam, pose_to_glam};

/// Vertices per ring of a frustum.
pub const RING_VERTICES: usize = 32;

/// A rigid object (see the module docs).
#[derive(Clone)]
pub struct Object {
    /// Convex parts, each with its pose in the object's local frame.
    pub parts: Vec<(Isometry3<f64>, SharedShape)>,
    /// The local frame in the camera frame (camera ← object).
    pub pose_cam: Isometry3<f64>,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Centre of mass, local frame, metres.
    pub com_local_m: Point3<f64>,
    /// Volume of the parts (overlaps counted twice), m³.
    pub volume_m3: f64,
    /// What the geometry was built from, for messages (`"collision parts"`, `"truth profile"`…).
    pub source: String,
    /// What had to be assumed (a hull standing in for a concave shape, …).
    pub warnings: Vec<String>,
}

impl std::fmt::Debug for Object {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Object")
            .field("parts", &self.parts.len())
            .field("pose_cam", &self.pose_cam)
            .field("mass_kg", &self.mass_kg)
            .field("com_local_m", &self.com_local_m)
            .field("volume_m3", &self.volume_m3)
            .field("source", &self.source)
            .field("warnings", &self.warnings)
            .finish()
    }
}

fn bad(why: impl Into<String>) -> SimError {
    SimError::BadObject { why: why.into() }
}

fn check_density(density_kg_m3: f64) -> Result<(), SimError> {
    if density_kg_m3.is_finite() && density_kg_m3 > 0.0 {
        Ok(())
    } else {
        Err(SimError::BadParam {
            field: "density_kg_m3",
            value: density_kg_m3,
            why: "must be finite and > 0",
        })
    }
}

fn finite_iso(iso: &Isometry3<f64>) -> bool {
    iso.translation.vector.iter().all(|v| v.is_finite())
        && iso.rotation.coords.iter().all(|v| v.is_finite())
}

impl Object {
    /// An object of the given parts, pose, mass and centre of mass (checked: at least one part,
    /// positive volume, finite positive mass, finite pose and centre).
    pub fn new(
        parts: Vec<(Isometry3<f64>, SharedShape)>,
        pose_cam: Isometry3<f64>,
        mass_kg: f64,
        com_local_m: Point3<f64>,
        source: &str,
    ) -> Result<Self, SimError> {
        let volume_m3: f64 = parts
            .iter()
            .map(|(_, s)| f64::from(s.mass_properties(1.0).mass()))
            .sum();
        let o = Self {
            parts,
            pose_cam,
            mass_kg,
            com_local_m,
            volume_m3,
            source: source.to_string(),
            warnings: Vec::new(),
        };
        o.validate()?;
        Ok(o)
    }

    /// Checks the fields (they are public): at least one part, positive volume, finite positive
    /// mass, finite pose and centre of mass.
    pub fn validate(&self) -> Result<(), SimError> {
        let source = &self.source;
        if self.parts.is_empty() {
            return Err(bad(format!("{source}: no convex part")));
        }
        let m = self.mass_kg;
        if !(m.is_finite() && m > 0.0) {
            return Err(bad(format!(
                "{source}: mass {m} kg; it must be finite and > 0"
            )));
        }
        if !finite_iso(&self.pose_cam) || !self.parts.iter().all(|(p, _)| finite_iso(p)) {
            return Err(bad(format!("{source}: its pose is not finite")));
        }
        if !self.com_local_m.coords.iter().all(|v| v.is_finite()) {
            return Err(bad(format!("{source}: its centre of mass is not finite")));
        }
        // A solid thinner than a micrometre over a centimetre square is none.
        let v = self.volume_m3;
        if !(v.is_finite() && v > 1e-12) {
            return Err(bad(format!(
                "{source}: its parts have zero volume ({v:e} m³)"
            )));
        }
        Ok(())
    }

    /// An object of the given parts at uniform density: its centre of mass is the parts'.
    pub fn uniform(
        parts: Vec<(Isometry3<f64>, SharedShape)>,
        pose_cam: Isometry3<f64>,
        mass_kg: f64,
        source: &str,
    ) -> Result<Self, SimError> {
        let mut o = Self::new(parts, pose_cam, mass_kg, Point3::origin(), source)?;
        o.com_local_m = o.parts_centroid();
        Ok(o)
    }

    /// A solid of revolution about the local `+z` axis: `profile` lists `(z_m, diameter_m)`
    /// with `z` increasing; one convex frustum per interval (intervals of zero length or with
    /// both diameters zero are skipped). Uniform density.
    pub fn solid_of_revolution(
        profile: &[(f64, f64)],
        pose_cam: Isometry3<f64>,
        mass_kg: f64,
        source: &str,
    ) -> Result<Self, SimError> {
        let mut parts = Vec::new();
        for (k, w) in profile.windows(2).enumerate() {
            let ((z0, d0), (z1, d1)) = (w[0], w[1]);
            if ![z0, d0, z1, d1].iter().all(|v| v.is_finite()) || d0 < 0.0 || d1 < 0.0 {
                return Err(bad(format!(
                    "{source}: profile interval {k} ({z0}, {d0}) – ({z1}, {d1}) m is not finite and non-negative"
                )));
            }
            if z1 < z0 {
                return Err(bad(format!(
                    "{source}: profile z decreases at interval {k} ({z0} → {z1} m)"
                )));
            }
            let axis = Point3::new(0.0, 0.0, 1.0) - Point3::origin();
            if let Some(f) = frustum(
                Point3::new(0.0, 0.0, z0),
                Point3::new(0.0, 0.0, z1),
                d0 / 2.0,
                d1 / 2.0,
                Some(axis),
            ) {
                parts.push((Isometry3::identity(), f));
            }
        }
        Self::uniform(parts, pose_cam, mass_kg, source)
    }

    /// A generated scene's object from its ground truth (see the module docs). `sensor_dir` is
    /// the folder the truth's paths are relative to (`<scene>/<sensor>`).
    pub fn from_truth(truth: &ObjectTruth, sensor_dir: &Path) -> Result<Self, SimError> {
        let name = format!("object {} ({})", truth.id, truth.label);
        let pose_cam = truth.pose_cam.to_iso();
        let pose_world = truth.pose_world.to_iso();
        let c = truth.com_world_m;
        let com_local = pose_world.inverse() * Point3::new(c[0], c[1], c[2]);
        let mut warnings = Vec::new();
        let (parts, source) = if let Some(rel) = &truth.collision_parts {
            (read_parts(&sensor_dir.join(rel))?, "collision parts")
        } else if let Some(DiameterProfile { s_m, diameter_m }) = &truth.diameter_profile {
            if s_m.len() != diameter_m.len() {
                return Err(bad(format!(
                    "{name}: diameter_profile has {} s_m but {} diameter_m",
                    s_m.len(),
                    diameter_m.len()
                )));
            }
            let prof: Vec<(f64, f64)> = s_m
                .iter()
                .copied()
                .zip(diameter_m.iter().copied())
                .collect();
            let o = Self::solid_of_revolution(&prof, pose_cam, truth.mass_kg, &name)?;
            (o.parts, "truth diameter profile")
        } else {
            let path = sensor_dir.join(&truth.mesh);
            let mesh = TriangleMesh::from_obj_file(&path).map_err(|e| SimError::Mesh {
                path: path.clone(),
                why: e.to_string(),
            })?;
            let hull = SharedShape::convex_hull(
                &mesh.vertices.iter().map(point_to_glam).collect::<Vec<_>>(),
            )
            .filter(|h| f64::from(h.mass_properties(1.0).mass()) > 1e-12)
            .ok_or_else(|| {
                bad(format!(
                    "{name}: its mesh {} spans no volume",
                    path.display()
                ))
            })?;
            warnings.push(format!(
                "{name} ({}): no collision parts in the truth; simulated as the convex hull of its mesh, which fills in any concavity",
                truth.kind
            ));
            (
                vec![(Isometry3::identity(), hull)],
                "convex hull of the truth mesh",
            )
        };
        let mut o = Self::new(parts, pose_cam, truth.mass_kg, com_local, &name)?;
        o.source = format!("{name}, {source}");
        o.warnings = warnings;
        Ok(o)
    }

    /// The solid of revolution of a measured profile (see the module docs): frustums between
    /// consecutive valid segments' axis points (their `midpoint_m`) with their diameters, a run
    /// of segments merged into one frustum where every ring lies within
    /// [`PROFILE_TOLERANCE_M`] of it,
    /// mass = volume × `density_kg_m3`, centre of mass the frustums'. The local frame is the
    /// camera's axes at the solid's centre of volume.
    pub fn from_profile(profile: &Profile, density_kg_m3: f64) -> Result<Self, SimError> {
        Self::from_profile_extended(profile, density_kg_m3, [0.0, 0.0])
    }

    /// [`Object::from_profile`] going on `hidden_m[0]` beyond the profile's start end and
    /// `hidden_m[1]` beyond its end (0: not at all) at that end's diameter: from the last
    /// measured ring to the end's point (`End::point_m`) and on along the axis there, the part of
    /// an occluded object its occluder hides.
    pub fn from_profile_extended(
        profile: &Profile,
        density_kg_m3: f64,
        hidden_m: [f64; 2],
    ) -> Result<Self, SimError> {
        check_density(density_kg_m3)?;
        let rings: Vec<(Point3<f64>, f64)> = profile
            .valid_segments()
            .filter_map(|s| Some((s.midpoint()?, s.diameter_m?)))
            .filter(|(p, d)| p.coords.iter().all(|v| v.is_finite()) && d.is_finite() && *d > 0.0)
            .collect();
        if rings.len() < 2 {
            return Err(bad(format!(
                "the measured profile has {} valid segment(s) with an axis point; a solid needs two",
                rings.len()
            )));
        }
        let mut rings = simplify_rings(&rings, PROFILE_TOLERANCE_M);
        for (k, side) in [crate::measure::Side::Start, crate::measure::Side::End]
            .into_iter()
            .enumerate()
        {
            let ext = hidden_m[k];
            let Some(e) = profile.ends.iter().find(|e| e.side == side) else {
                continue;
            };
            if !(ext.is_finite() && ext > 0.0) {
                continue;
            }
            let n = rings.len();
            let (last, inner) = if k == 0 {
                (rings[0], rings[1])
            } else {
                (rings[n - 1], rings[n - 2])
            };
            let tip = Point3::from(e.point_m);
            let out = tip - last.0;
            let dir = if out.norm() > 1e-6 {
                out.normalize()
            } else {
                (last.0 - inner.0).normalize()
            };
            if !dir.iter().all(|v| v.is_finite()) {
                continue;
            }
            let far = (tip + dir * ext, last.1);
            let mut add = vec![far];
            if out.norm() > 1e-6 && out.dot(&(last.0 - inner.0)) > 0.0 {
                add.insert(0, (tip, last.1));
            }
            if k == 0 {
                for r in add {
                    rings.insert(0, r);
                }
            } else {
                rings.extend(add);
            }
        }
        // Centre of volume of the analytic frustums (exact circles) for the local origin.
        let (mut vol, mut moment) = (0.0, Vector3::zeros());
        for w in rings.windows(2) {
            let ((p0, d0), (p1, d1)) = (w[0], w[1]);
            let (r0, r1, h) = (d0 / 2.0, d1 / 2.0, (p1 - p0).norm());
            let v = std::f64::consts::PI * h * (r0 * r0 + r0 * r1 + r1 * r1) / 3.0;
            // Centroid of a frustum from the r0 end: h (r0² + 2 r0 r1 + 3 r1²) / (4 (r0² + r0 r1 + r1²)).
            let den = r0 * r0 + r0 * r1 + r1 * r1;
            let t = if den > 0.0 {
                (r0 * r0 + 2.0 * r0 * r1 + 3.0 * r1 * r1) / (4.0 * den)
            } else {
                0.5
            };
            vol += v;
            moment += v * (p0.coords + t * (p1 - p0));
        }
        if vol.is_nan() || vol <= 0.0 {
            return Err(bad("the measured profile encloses no volume"));
        }
        let centre = Point3::from(moment / vol);
        let mut parts = Vec::new();
        // Each frustum's rings lie perpendicular to the axis through both of its ends, so
        // neighbouring frustums share no exact ring where the axis bends; their overlap or gap
        // is of the order of r·(bend angle), as in the measured volume.
        for w in rings.windows(2) {
            let ((p0, d0), (p1, d1)) = (w[0], w[1]);
            let a = p0 - centre;
            let b = p1 - centre;
            if let Some(f) = frustum(Point3::from(a), Point3::from(b), d0 / 2.0, d1 / 2.0, None) {
                parts.push((Isometry3::identity(), f));
            }
        }
        let pose = Isometry3::translation(centre.x, centre.y, centre.z);
        let mut o = Self::uniform(parts, pose, vol * density_kg_m3, "measured profile")?;
        o.source = "measured profile".into();
        Ok(o)
    }

    /// The measured object as its shape model says: a ball of the measured diameter at the
    /// measured centre for [`ShapeModel::Sphere`](crate::measure::ShapeModel::Sphere), a cuboid
    /// of the box fit for [`ShapeModel::Box`](crate::measure::ShapeModel::Box), otherwise the
    /// solid of revolution ([`Object::from_profile_extended`], going on `hidden_m` beyond its
    /// ends); mass = volume × `density_kg_m3`.
    ///
    /// A box's extent that no seen face spans (its depth along the front face's normal, away
    /// from the camera) is the front face's height above `support` (the support plane, normal
    /// up) when that is positive and at most the smallest seen extent, else the smallest seen
    /// extent: a box at rest lies on one of its larger faces (said in the warnings).
    pub fn from_measured(
        profile: &Profile,
        density_kg_m3: f64,
        support: Option<&crate::plane::Plane>,
        hidden_m: [f64; 2],
    ) -> Result<Self, SimError> {
        use crate::measure::ShapeModel;
        check_density(density_kg_m3)?;
        match (profile.shape, &profile.cuboid) {
            (ShapeModel::Sphere, _) => {
                let d = profile.diameters_m.first().copied().unwrap_or(f64::NAN);
                if !(d.is_finite() && d > 0.0) {
                    return Err(bad(format!("the measured ball has diameter {d} m")));
                }
                let c = profile.centroid();
                let ball = SharedShape::ball((d / 2.0) as f32);
                let v = std::f64::consts::PI * d * d * d / 6.0;
                Self::new(
                    vec![(Isometry3::identity(), ball)],
                    Isometry3::translation(c.x, c.y, c.z),
                    v * density_kg_m3,
                    Point3::origin(),
                    "measured ball",
                )
            }
            (ShapeModel::Box, Some(b)) => {
                let seen = b.seen_extents_m();
                let Some(&smallest) = seen.last() else {
                    return Self::from_profile(profile, density_kg_m3);
                };
                let mut centre = b.centre();
                let mut warnings = Vec::new();
                let mut e = [0.0; 3];
                for (k, ek) in e.iter_mut().enumerate() {
                    *ek = match b.extents_m[k] {
                        Some(x) => x,
                        None => {
                            let a = b.axis(k);
                            // The front face's plane holds the centre along an unseen axis;
                            // the box goes on away from the camera (−a when a faces it).
                            let back = if a.z < 0.0 {
                                a.into_inner()
                            } else {
                                -a.into_inner()
                            };
                            let height = support
                                .map(|p| p.distance(&centre))
                                .filter(|h| h.is_finite() && *h > 0.0 && *h <= smallest);
                            let depth = height.unwrap_or(smallest);
                            warnings.push(format!(
                                "measured box: its extent along axis {k} is not seen; taken as {:.1} mm ({})",
                                depth * 1e3,
                                if height.is_some() {
                                    "its front face's height above the support plane"
                                } else {
                                    "its smallest seen extent"
                                }
                            ));
                            centre += back * depth / 2.0;
                            depth
                        }
                    };
                }
                let rot = nalgebra::Rotation3::from_basis_unchecked(&[
                    b.axis(0).into_inner(),
                    b.axis(1).into_inner(),
                    b.axis(2).into_inner(),
                ]);
                let rot = UnitQuaternion::from_rotation_matrix(&rot);
                let h = |x: f64| (x / 2.0) as f32;
                let cuboid = SharedShape::cuboid(h(e[0]), h(e[1]), h(e[2]));
                let v = e[0] * e[1] * e[2];
                let mut o = Self::new(
                    vec![(Isometry3::identity(), cuboid)],
                    Isometry3::from_parts(centre.coords.into(), rot),
                    v * density_kg_m3,
                    Point3::origin(),
                    "measured box",
                )?;
                o.warnings = warnings;
                Ok(o)
            }
            _ => Self::from_profile_extended(profile, density_kg_m3, hidden_m),
        }
    }

    /// Centre of volume of the parts (uniform density), local frame.
    pub fn parts_centroid(&self) -> Point3<f64> {
        let mp = self.parts_mass_properties(1.0);
        crate::math::point_from_glam(mp.local_com)
    }

    /// The parts' mass properties at `density` (kg/m³), local frame.
    fn parts_mass_properties(&self, density: f32) -> MassProperties {
        let mut acc = MassProperties::default();
        for (pose, s) in &self.parts {
            acc += s.mass_properties(density).transform_by(&pose_to_glam(pose));
        }
        acc
    }

    /// Mass properties for the physics body: the parts' inertia at uniform density scaled to
    /// [`Object::mass_kg`], about [`Object::com_local_m`], local frame.
    pub fn mass_properties(&self) -> MassProperties {
        let density = (self.mass_kg / self.volume_m3) as f32;
        let mp = self.parts_mass_properties(density);
        let inertia = mp.reconstruct_inertia_matrix();
        MassProperties::with_inertia_matrix(
            point_to_glam(&self.com_local_m),
            self.mass_kg as f32,
            inertia,
        )
    }

    /// The parts as one parry shape (a compound when there are several), local frame.
    pub fn shape(&self) -> SharedShape {
        if self.parts.len() == 1 && self.parts[0].0 == Isometry3::identity() {
            return self.parts[0].1.clone();
        }
        SharedShape::compound(
            self.parts
                .iter()
                .map(|(p, s)| (pose_to_glam(p), s.clone()))
                .collect(),
        )
    }

    /// Centre of mass in the camera frame.
    pub fn com_cam(&self) -> Point3<f64> {
        self.pose_cam * self.com_local_m
    }
}

/// How far a measured ring may lie from the simplified solid of [`Object::from_profile`]
/// (its axis point from the frustum's axis, its radius from the frustum's there), metres: the
/// measured diameters scatter by about this much (depth noise of 1 mm at 0.7 m), so a straight
/// stretch of rings within it is one frustum. Each frustum a pad touches is a contact manifold
/// of its own, and the multibody fingers pay for every one (a ten-part cylinder simulated about
/// five times slower than its two-part truth), while ridges of noise between parts are not
/// the object's.
pub const PROFILE_TOLERANCE_M: f64 = 0.001;

/// The rings kept by a greedy simplification: from each kept ring, the farthest ring such
/// that every ring between lies within `tol` of the frustum joining the two (its centre from
/// the axis segment, its radius from the interpolated radius).
fn simplify_rings(rings: &[(Point3<f64>, f64)], tol: f64) -> Vec<(Point3<f64>, f64)> {
    let fits = |a: usize, b: usize| {
        let ((p0, d0), (p1, d1)) = (rings[a], rings[b]);
        let ax = p1 - p0;
        let len2 = ax.norm_squared();
        (a + 1..b).all(|k| {
            let (p, d) = rings[k];
            let t = if len2 > 0.0 {
                ((p - p0).dot(&ax) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let off = (p - (p0 + ax * t)).norm();
            let r = (d0 + t * (d1 - d0)) / 2.0;
            off <= tol && (d / 2.0 - r).abs() <= tol
        })
    };
    let mut out = vec![rings[0]];
    let mut a = 0;
    while a + 1 < rings.len() {
        let mut b = a + 1;
        while b + 1 < rings.len() && fits(a, b + 1) {
            b += 1;
        }
        out.push(rings[b]);
        a = b;
    }
    out
}

/// The convex hull of two rings of [`RING_VERTICES`] points: radius `r0` about `c0` and `r1`
/// about `c1`, perpendicular to `c1 − c0` (or to `axis` when given and `c0 = c1`). A ring of
/// radius 0 is its centre. `None` when it spans no volume.
fn frustum(
    c0: Point3<f64>,
    c1: Point3<f64>,
    r0: f64,
    r1: f64,
    axis: Option<Vector3<f64>>,
) -> Option<SharedShape> {
    let d = c1 - c0;
    if d.norm() < 1e-9 || (r0 <= 0.0 && r1 <= 0.0) {
        return None;
    }
    let z = Unit::new_normalize(axis.filter(|_| d.norm() < 1e-9).unwrap_or(d));
    let rot = UnitQuaternion::rotation_between(&Vector3::z(), &z).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
    });
    let mut pts = Vec::with_capacity(2 * RING_VERTICES);
    for (c, r) in [(c0, r0), (c1, r1)] {
        if r <= 0.0 {
            pts.push(point_to_glam(&c));
            continue;
        }
        for k in 0..RING_VERTICES {
            let a = std::f64::consts::TAU * k as f64 / RING_VERTICES as f64;
            let p = c + rot * Vector3::new(r * a.cos(), r * a.sin(), 0.0);
            pts.push(point_to_glam(&p));
        }
    }
    SharedShape::convex_hull(&pts).filter(|h| f64::from(h.mass_properties(1.0).mass()) > 1e-15)
}

/// Reads a collision-parts OBJ: one convex part per `o` (or `g`) group, its hull over the
/// vertices its faces use (or, in a group without faces, the vertices declared in it).
pub fn read_parts(path: &Path) -> Result<Parts, SimError> {
    let text = std::fs::read_to_string(path).map_err(|source| SimError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    parse_parts(&text).map_err(|(line, why)| SimError::Parts {
        path: path.to_path_buf(),
        line,
        why,
    })
}

/// [`read_parts`] on the text of the file; errors are `(1-based line, why)`.
fn parse_parts(text: &str) -> Result<Parts, (usize, String)> {
    struct Group {
        name: String,
        line: usize,
        declared: Vec<usize>,
        used: Vec<usize>,
    }
    let mut verts: Vec<Point3<f64>> = Vec::new();
    let mut groups: Vec<Group> = Vec::new();
    for (n, l) in text.lines().enumerate() {
        let mut it = l.split_whitespace();
        match it.next() {
            Some("o") | Some("g") => groups.push(Group {
                name: it.collect::<Vec<_>>().join(" "),
                line: n + 1,
                declared: Vec::new(),
                used: Vec::new(),
            }),
            Some("v") => {
                let c: Vec<f64> = it
                    .take(3)
                    .map(str::parse)
                    .collect::<Result<_, _>>()
                    .map_err(|e| (n + 1, format!("vertex: {e}")))?;
                if c.len() != 3 || c.iter().any(|x| !x.is_finite()) {
                    return Err((n + 1, "vertex needs 3 finite coordinates".into()));
                }
                if let Some(g) = groups.last_mut() {
                    g.declared.push(verts.len());
                } else {
                    groups.push(Group {
                        name: "(unnamed)".into(),
                        line: n + 1,
                        declared: vec![verts.len()],
                        used: Vec::new(),
                    });
                }
                verts.push(Point3::new(c[0], c[1], c[2]));
            }
            Some("f") => {
                let nv = verts.len() as i64;
                let Some(g) = groups.last_mut() else {
                    return Err((n + 1, "face before any vertex".into()));
                };
                for t in it {
                    let i: i64 = t
                        .split('/')
                        .next()
                        .unwrap_or("")
                        .parse()
                        .map_err(|_| (n + 1, format!("face index {t:?}")))?;
                    let k = if i < 0 { nv + i } else { i - 1 };
                    if k < 0 || k >= nv {
                        return Err((
                            n + 1,
                            format!("face index {i} outside the {nv} vertices so far"),
                        ));
                    }
                    g.used.push(k as usize);
                }
            }
            _ => {}
        }
    }
    let mut parts = Vec::new();
    for g in groups {
        let idx = if g.used.is_empty() {
            &g.declared
        } else {
            &g.used
        };
        if idx.is_empty() {
            continue;
        }
        let pts: Vec<_> = idx.iter().map(|&i| point_to_glam(&verts[i])).collect();
        // parry hulls coplanar points as a flat two-sided polygon: that is no solid either.
        let hull = SharedShape::convex_hull(&pts)
            .filter(|h| f64::from(h.mass_properties(1.0).mass()) > 1e-12)
            .ok_or_else(|| {
                (
                    g.line,
                    format!(
                        "part `{}`: its {} vertices span no volume",
                        g.name,
                        pts.len()
                    ),
                )
            })?;
        parts.push((Isometry3::identity(), hull));
    }
    if parts.is_empty() {
        return Err((0, "no part with vertices".into()));
    }
    Ok(parts)
}

/// The OBJ text of parts given as vertex lists, one `o part_<k>` group each (the layout
/// [`read_parts`] reads; used by tests and by writers of physics parts).
pub fn parts_obj(parts: &[Vec<Point3<f64>>]) -> String {
    use std::fmt::Write as _;
    let mut s = String::from("# convex physics parts, local frame, metres\n");
    for (k, p) in parts.iter().enumerate() {
        let _ = writeln!(s, "o part_{k}");
        for v in p {
            let _ = writeln!(s, "v {} {} {}", v.x, v.y, v.z);
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cylinders_frustum_has_the_inscribed_prisms_volume_and_its_centre() {
        // Ø60 × 150 mm: the 32-gon prism's area is n/2 r² sin(2π/n) = 0.99359 π r².
        let o = Object::solid_of_revolution(
            &[(0.0, 0.06), (0.15, 0.06)],
            Isometry3::identity(),
            0.4,
            "cyl",
        )
        .unwrap();
        let n = RING_VERTICES as f64;
        let area = n / 2.0 * 0.03f64.powi(2) * (std::f64::consts::TAU / n).sin();
        assert!((o.volume_m3 - area * 0.15).abs() < 1e-9, "{}", o.volume_m3);
        assert!((o.com_local_m - Point3::new(0.0, 0.0, 0.075)).norm() < 1e-6);
        let mp = o.mass_properties();
        assert!((mp.mass() - 0.4).abs() < 1e-6);
        // I about the axis of a solid cylinder: m r² / 2 = 1.8e-4 kg m² (the polygon: 0.4 % less).
        let i = mp.reconstruct_inertia_matrix();
        assert!(
            (f64::from(i.z_axis.z) - 1.8e-4).abs() < 0.01 * 1.8e-4,
            "{i:?}"
        );
    }

    #[test]
    fn parts_files_give_one_hull_per_group_and_name_bad_lines() {
        let cube = |o: f64| -> Vec<Point3<f64>> {
            (0..8)
                .map(|k| {
                    Point3::new(
                        o + f64::from(k & 1) * 0.01,
                        f64::from((k >> 1) & 1) * 0.01,
                        f64::from((k >> 2) & 1) * 0.01,
                    )
                })
                .collect()
        };
        let text = parts_obj(&[cube(0.0), cube(0.05)]);
        let parts = parse_parts(&text).unwrap();
        assert_eq!(parts.len(), 2);
        for (_, s) in &parts {
            assert!((f64::from(s.mass_properties(1.0).mass()) - 1e-6).abs() < 1e-12);
        }
        let e = parse_parts("o part_0\nv 0 0 0\nv 1 0 0\nv 0 1 0\n").unwrap_err();
        assert_eq!(e.0, 1);
        assert!(e.1.contains("part_0"), "{e:?}");
        let e = parse_parts("o a\nv 0 0 x\n").unwrap_err();
        assert_eq!(e.0, 2);
    }

    #[test]
    fn a_measured_cone_frustum_has_its_analytic_volume_mass_and_centre() {
        use crate::measure::{Segment, SkeletonMode};
        // Five axis points along a tilted line, diameters 60 → 40 mm over 0.1 m.
        let dir = Vector3::new(1.0, 0.2, -0.3).normalize();
        let start = Point3::new(0.05, -0.02, 0.6);
        let seg = |k: usize| {
            let t = k as f64 / 4.0;
            let m = start + dir * (0.1 * t);
            Segment {
                index: k,
                skeleton_px: [0.0; 2],
                p1: [0.0; 2],
                p2: [0.0; 2],
                depth_m: Some([0.6; 2]),
                valid: true,
                diameter_m: Some(0.06 - 0.02 * t),
                midpoint_m: Some([m.x, m.y, m.z]),
                ends_m: None,
            }
        };
        let segments: Vec<Segment> = (0..5).map(seg).collect();
        let profile = Profile {
            mode: SkeletonMode::General,
            diameters_m: segments.iter().filter_map(|s| s.diameter_m).collect(),
            segments,
            length_m: 0.1,
            volume_m3: 0.0,
            centroid_m: [0.0; 3],
            skeleton_px: vec![],
            outline_px: vec![],
            ends: Vec::new(),
            cuboid: None,
            shape: Default::default(),
        };
        let o = Object::from_profile(&profile, 600.0).unwrap();
        // V = π h (R² + R r + r²) / 3 with R = 30, r = 20 mm, h = 0.1 m.
        let (r0, r1, h) = (0.03f64, 0.02f64, 0.1f64);
        let v = std::f64::consts::PI * h * (r0 * r0 + r0 * r1 + r1 * r1) / 3.0;
        assert!(
            (o.mass_kg - 600.0 * v).abs() < 1e-9 * o.mass_kg,
            "{}",
            o.mass_kg
        );
        // Centroid h (R² + 2 R r + 3 r²) / (4 (R² + R r + r²)) from the wide end.
        let zc =
            h * (r0 * r0 + 2.0 * r0 * r1 + 3.0 * r1 * r1) / (4.0 * (r0 * r0 + r0 * r1 + r1 * r1));
        let want = start + dir * zc;
        assert!((o.pose_cam.translation.vector - want.coords).norm() < 1e-9);
        // The 32-gon parts: 0.64 % less volume, their centroid on the same axis point.
        assert!(
            (o.volume_m3 / v - 0.99359).abs() < 1e-4,
            "{}",
            o.volume_m3 / v
        );
        assert!(o.com_cam().coords.metric_distance(&want.coords) < 1e-5);
        // Under two valid segments there is no solid.
        let mut one = profile.clone();
        one.segments.truncate(1);
        assert!(Object::from_profile(&one, 600.0).is_err());
        assert!(Object::from_profile(&profile, 0.0).is_err());
    }

    #[test]
    fn zero_volume_and_bad_mass_are_errors() {
        let flat = Object::solid_of_revolution(
            &[(0.0, 0.05), (0.0, 0.05)],
            Isometry3::identity(),
            0.1,
            "flat",
        );
        assert!(flat.unwrap_err().to_string().contains("no convex part"));
        let e = Object::solid_of_revolution(
            &[(0.0, 0.05), (0.1, 0.05)],
            Isometry3::identity(),
            0.0,
            "m",
        )
        .unwrap_err();
        assert!(e.to_string().contains("mass"), "{e}");
    }
}
