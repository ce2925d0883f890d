//! Grasp candidates: every valid line segment of a [`Profile`] lifted to a parallel-jaw grasp.
//!
//! For segment `k` with cross-section centre `c` (the object's axis point, camera frame) and
//! diameter `D = 2r`:
//!
//! - **axis** `a`: the local direction of the object's axis, by central difference of the
//!   neighbouring valid midpoints (`c_{k+1} − c_{k−1}`, one-sided at the ends);
//! - **view** `v`: the unit camera ray through `c` (looking *into* the scene);
//! - **approach** `z₀`: the direction in the plane perpendicular to `a` closest to `v`, i.e.
//!   `z₀ = normalise(v − (v·a) a)`: the hand moves along the camera ray as far as the axis allows;
//! - **closing axis** `u = a × z₀`, perpendicular to the axis and to the approach;
//! - **contacts** (circular cross-section) `c₀ = c + r u`, `c₁ = c − r u`; finger 0 of the
//!   [`Gripper`](crate::gripper::Gripper) (the `+y` side of the hand frame) closes on `c₀`;
//! - **width** `D`;
//! - **hand pose** (rotation camera←hand, TCP): columns `x = y × z`, `y = u`, `z = approach`, and
//!   the TCP at `c`, so the pads straddle the cross-section (see the hand frame in
//!   [`crate::gripper`]). Other approaches are `z₀` turned about `u` ([`Candidate::approach_turned`]):
//!   the contacts and closing axis stay, only the hand turns about the grasp line. A round
//!   section can also be held from any side: [`Candidate::rolled`] turns the whole grasp (closing
//!   axis, approach, contacts, normals) about the object's axis, and
//!   [`Candidate::hand_pose_raised`] holds it with the TCP moved back along the approach, within
//!   the pad (see [`super::approach::max_raise_m`]).
//!
//! **Contact normals** (outward, used by the friction test) come from the image and the depth map:
//!
//! 1. the *silhouette normal* `n_s`: the boundary polygon's outward normal at the segment's
//!    endpoint, lifted to 3D at the contact's depth, with its component along the approach
//!    removed. At the contact `c ± r u` of the circular section the surface normal is
//!    perpendicular to the approach (that is where the pads touch), and what the boundary adds is
//!    its tilt along the axis (a taper). (Making it perpendicular to the camera ray instead would
//!    give the normal at the silhouette point, where the ray grazes, `r / z` rad round the section
//!    from the contact: 2.6° for a 30 mm radius at 0.67 m.)
//! 2. the *depth-gradient normal* `n_d`: the normal of the surface back-projected from the depth
//!    map at 2 and 6 px inside the boundary (cross product of central differences).
//!
//! `n_d` is used when the visible surface next to the boundary is a **steep plane** — the normals
//! at 2 px and 6 px agree within [`PLANAR_AGREEMENT_DEG`] and make more than
//! [`STEEP_WALL_DEG`] with the ray — because then the contact lies on that visible wall (a box seen
//! obliquely). Otherwise (`n_d` turning: a curved surface that keeps turning until it grazes the
//! ray; or `n_d` facing the camera: a top face whose side wall is hidden) `n_s` is used.

use nalgebra::{
    Isometry3, Matrix3, Point2, Point3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3,
};
use serde::Serialize;

use crate::camera::Camera;
use crate::io::DepthMap;
use crate::measure::{EndState, Profile, Segment, ShapeModel, Side};

/// Two depth-gradient normals (2 px and 6 px inside the boundary) that agree within this angle
/// (degrees) are taken to lie on one plane. On a cylinder of radius 300 px (larger than any
/// object girth grasps at sensor range) the normals at 2 px and 6 px inside differ by 4.6°, so a
/// curved surface is not mistaken for a plane.
pub const PLANAR_AGREEMENT_DEG: f64 = 3.0;

/// A visible plane next to the boundary whose normal makes more than this angle (degrees) with
/// the reversed camera ray is a side wall, and the contact lies on it.
pub const STEEP_WALL_DEG: f64 = 45.0;

/// Where a contact normal came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum NormalSource {
    /// The boundary polygon's normal, perpendicular to the camera ray.
    Silhouette,
    /// The depth map's gradient on a steep visible wall.
    DepthGradient,
    /// No boundary polygon near the endpoint: the circular model's normal `±u`.
    Model,
}

/// Which model gave a grasp's contacts and width.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Section {
    /// The circular cross-section of a profile segment: contacts `c ± r u`.
    Circle,
    /// The observed depth surface along the closing line: its two extreme points.
    Surface,
    /// Two parallel faces of a box: a surface grasp across a visible face that is a plane
    /// filling a rectangle (see [`surface_candidates`]), its side faces taken to run along the
    /// view under the face's edges.
    Box,
    /// A standing solid's measured section, closed across from above along its axis
    /// ([`axial_candidates`]).
    Axial,
}

/// A parallel-jaw grasp candidate from one profile segment (camera frame, metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// The segment's index in [`Profile::segments`].
    pub segment_index: usize,
    /// Arc length of the chain of valid midpoints from the bottom to this segment, metres.
    pub axis_position_m: f64,
    /// Cross-section centre, on the object's axis: the TCP.
    pub centre_m: Point3<f64>,
    /// The two contacts: `[c + r u, c − r u]` (finger 0 then finger 1).
    pub contacts_m: [Point3<f64>; 2],
    /// The contacts' pixels (the segment's endpoints, matched to the contacts).
    pub contacts_px: [[f64; 2]; 2],
    /// Outward surface normals at the contacts.
    pub normals: [Unit<Vector3<f64>>; 2],
    /// Where each normal came from.
    pub normal_sources: [NormalSource; 2],
    /// Closing axis `u` (from contact 1 towards contact 0; the hand's `+y`).
    pub closing: Unit<Vector3<f64>>,
    /// The object's local axis direction (bottom to top).
    pub axis: Unit<Vector3<f64>>,
    /// The camera ray through the centre.
    pub view: Unit<Vector3<f64>>,
    /// The preferred approach `z₀` (closest to the view, perpendicular to the axis and `u`).
    pub approach: Unit<Vector3<f64>>,
    /// Grasp width `D = 2r`, metres.
    pub width_m: f64,
    /// The model that gave the contacts and the width.
    pub section: Section,
    /// The widest chord the open fingers must pass around, metres: the largest width of the
    /// profile's sections under the pads (within half the pad width along the axis), or the
    /// width itself. The pre-shape is this plus the clearance.
    pub widest_m: f64,
}

impl Candidate {
    /// The approach turned by `angle_rad` about the closing axis `u` (right-handed).
    pub fn approach_turned(&self, angle_rad: f64) -> Unit<Vector3<f64>> {
        let rot = UnitQuaternion::from_axis_angle(&self.closing, angle_rad);
        Unit::new_normalize(rot * self.approach.into_inner())
    }

    /// Whether the cross-section is taken as round: no contact normal came from a flat visible
    /// wall ([`NormalSource::DepthGradient`]). Only round sections may be rolled.
    pub fn is_round(&self) -> bool {
        self.section == Section::Circle
            && !self.normal_sources.contains(&NormalSource::DepthGradient)
    }

    /// This grasp rolled by `angle_rad` (right-handed) about the object's axis `a` through the
    /// section centre `c`. For a circular section of radius `r` every roll is antipodal: with
    /// `R = rot(a, angle)`, the closing axis `u' = R u`, the approach `z' = R z₀`, the contacts
    /// `c ± r u'` and the normals `R n` turn round the section together, so the width and the
    /// angles between the normals and the closing line (the friction test) are unchanged. The
    /// contacts' pixels are the new contacts projected with `camera` (kept where they do not
    /// project).
    pub fn rolled(&self, angle_rad: f64, camera: &Camera) -> Candidate {
        if angle_rad == 0.0 {
            return *self;
        }
        let rot = UnitQuaternion::from_axis_angle(&self.axis, angle_rad);
        let closing = Unit::new_normalize(rot * self.closing.into_inner());
        let approach = Unit::new_normalize(rot * self.approach.into_inner());
        let r = self.width_m / 2.0;
        let contacts_m = [
            self.centre_m + closing.into_inner() * r,
            self.centre_m - closing.into_inner() * r,
        ];
        let mut contacts_px = self.contacts_px;
        for (px, p) in contacts_px.iter_mut().zip(&contacts_m) {
            if let Some(q) = camera.project(p) {
                *px = [q.x, q.y];
            }
        }
        Candidate {
            contacts_m,
            contacts_px,
            normals: self
                .normals
                .map(|n| Unit::new_normalize(rot * n.into_inner())),
            closing,
            approach,
            ..*self
        }
    }

    /// This grasp turned rigidly by `angle_rad` (right-handed) about the line through `pivot`
    /// along `about`: centre, contacts, closing axis, approach, axis and normals together, the
    /// view re-taken through the new centre. On a ball whose centre is `pivot` every such turn is
    /// the same grasp of the same solid (its width, and the angles between the normals and the
    /// closing line, do not change); with `about` the approach, it turns the closing axis, and
    /// with it the palm's long side, about the approach ([`crate::grasp::approach`]'s yaws).
    pub fn turned_about(
        &self,
        pivot: &Point3<f64>,
        about: &Unit<Vector3<f64>>,
        angle_rad: f64,
        camera: &Camera,
    ) -> Candidate {
        if angle_rad == 0.0 {
            return *self;
        }
        let rot = UnitQuaternion::from_axis_angle(about, angle_rad);
        let turn = |p: &Point3<f64>| pivot + rot * (p - pivot);
        let turn_dir = |v: &Unit<Vector3<f64>>| Unit::new_normalize(rot * v.into_inner());
        let centre_m = turn(&self.centre_m);
        let contacts_m = self.contacts_m.map(|p| turn(&p));
        let mut contacts_px = self.contacts_px;
        for (px, p) in contacts_px.iter_mut().zip(&contacts_m) {
            if let Some(q) = camera.project(p) {
                *px = [q.x, q.y];
            }
        }
        Candidate {
            centre_m,
            contacts_m,
            contacts_px,
            normals: self.normals.map(|n| turn_dir(&n)),
            closing: turn_dir(&self.closing),
            axis: turn_dir(&self.axis),
            view: Unit::try_new(centre_m.coords, 1e-12).unwrap_or(self.view),
            approach: turn_dir(&self.approach),
            ..*self
        }
    }

    /// A grasp closing along `u` on two faces `width_widest[0]` apart about `centre`, their
    /// normals the model's (`±u`: parallel faces, or a chord closed square to the surface):
    /// the contacts `centre ± u width / 2` and their pixels (`[0, 0]` where a contact does not
    /// project), `axis` and `approach` as given, [`Candidate::widest_m`] `width_widest[1]`, no
    /// place along a measured axis.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn across_faces(
        segment_index: usize,
        centre: Point3<f64>,
        u: Unit<Vector3<f64>>,
        width_widest: [f64; 2],
        axis: Unit<Vector3<f64>>,
        approach: Unit<Vector3<f64>>,
        section: Section,
        camera: &Camera,
    ) -> Candidate {
        let [width, widest] = width_widest;
        let contacts_m = [
            centre + u.into_inner() * (width / 2.0),
            centre - u.into_inner() * (width / 2.0),
        ];
        Candidate {
            segment_index,
            axis_position_m: f64::NAN,
            centre_m: centre,
            contacts_m,
            contacts_px: contacts_m.map(|p| camera.project(&p).map_or([0.0, 0.0], |q| [q.x, q.y])),
            normals: [u, -u],
            normal_sources: [NormalSource::Model; 2],
            closing: u,
            axis,
            view: Unit::new_normalize(centre.coords),
            approach,
            width_m: width,
            section,
            widest_m: widest,
        }
    }

    /// [`Candidate::hand_pose`] with the TCP moved by `raise_m` along `−approach`.
    pub fn hand_pose_raised(&self, approach: &Unit<Vector3<f64>>, raise_m: f64) -> Isometry3<f64> {
        let mut h = self.hand_pose(approach);
        let z = h.rotation * Vector3::z();
        h.translation.vector -= z * raise_m;
        h
    }

    /// The hand pose (camera ← hand) for an approach perpendicular to the closing axis: hand
    /// `+y` = `u`, `+z` = `approach`, `x = y × z`, TCP at the cross-section centre.
    pub fn hand_pose(&self, approach: &Unit<Vector3<f64>>) -> Isometry3<f64> {
        let y = self.closing.into_inner();
        // Re-orthogonalise: the approach must be perpendicular to u.
        let z = Unit::new_normalize(approach.into_inner() - y * y.dot(approach)).into_inner();
        let x = y.cross(&z);
        let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
        Isometry3::from_parts(
            Translation3::from(self.centre_m.coords),
            UnitQuaternion::from_rotation_matrix(&rot),
        )
    }
}

/// Every valid segment of `profile` as a candidate, bottom to top. Segments without a midpoint
/// or diameter, and segments whose axis points along the camera ray (no approach perpendicular to
/// it can be told from the view), are skipped.
pub fn candidates(profile: &Profile, depth: &DepthMap, camera: &Camera) -> Vec<Candidate> {
    let valid: Vec<(&Segment, Point3<f64>, f64)> = profile
        .segments
        .iter()
        .filter(|s| s.valid)
        .filter_map(|s| Some((s, s.midpoint()?, s.diameter_m?)))
        .filter(|(_, c, d)| d.is_finite() && *d > 0.0 && c.coords.iter().all(|v| v.is_finite()))
        .collect();
    let mut out = Vec::with_capacity(valid.len());
    let mut arc = 0.0;
    for (i, &(seg, c, d)) in valid.iter().enumerate() {
        if i > 0 {
            arc += (c - valid[i - 1].1).norm();
        }
        let prev = valid[i.saturating_sub(1)].1;
        let next = valid[(i + 1).min(valid.len() - 1)].1;
        let axis = if (next - prev).norm() > 1e-9 {
            next - prev
        } else {
            image_axis(seg, camera, c)
        };
        let Some(axis) = Unit::try_new(axis, 1e-12) else {
            continue;
        };
        let view = Unit::new_normalize(c.coords);
        let Some(approach) = Unit::try_new(
            view.into_inner() - axis.into_inner() * axis.dot(&view),
            1e-3,
        ) else {
            continue;
        };
        let closing = Unit::new_normalize(axis.cross(&approach));
        let r = d / 2.0;
        let contacts = [c + closing.into_inner() * r, c - closing.into_inner() * r];
        // Match the segment's endpoints to the contacts by their projections.
        let (q0, q1) = (pt(seg.p1), pt(seg.p2));
        let px0 = camera.project(&contacts[0]).unwrap_or(q0);
        let contacts_px = if (px0 - q0).norm() <= (px0 - q1).norm() {
            [seg.p1, seg.p2]
        } else {
            [seg.p2, seg.p1]
        };
        let mut normals = [closing, -closing];
        let mut sources = [NormalSource::Model; 2];
        for k in 0..2 {
            if let Some((n, s)) = contact_normal(
                profile,
                depth,
                camera,
                &contacts[k],
                &approach,
                contacts_px[k],
                contacts_px[1 - k],
            ) {
                normals[k] = n;
                sources[k] = s;
            }
        }
        out.push(Candidate {
            segment_index: seg.index,
            axis_position_m: arc,
            centre_m: c,
            contacts_m: contacts,
            contacts_px,
            normals,
            normal_sources: sources,
            closing,
            axis,
            view,
            approach,
            width_m: d,
            section: Section::Circle,
            widest_m: d,
        });
    }
    out
}

/// Sets each circle candidate's [`Candidate::widest_m`] to the largest width among the circle
/// candidates within `half_pad_m` of it along the axis (the sections the pads' footprint covers).
pub fn widen_under_pads(cands: &mut [Candidate], half_pad_m: f64) {
    let circ: Vec<(f64, f64)> = cands
        .iter()
        .filter(|c| c.section == Section::Circle)
        .map(|c| (c.axis_position_m, c.width_m))
        .collect();
    for c in cands.iter_mut().filter(|c| c.section == Section::Circle) {
        c.widest_m = circ
            .iter()
            .filter(|(a, _)| (a - c.axis_position_m).abs() <= half_pad_m + 1e-9)
            .map(|(_, w)| *w)
            .fold(c.width_m, f64::max);
    }
}

/// Closing directions tried by [`surface_candidates`], evenly spread over 180°.
pub const SURFACE_DIRECTIONS: usize = 12;

/// Grasps from the observed depth surface, where the circular-section model does not hold (a
/// standing can or bottle seen from above, a box, a ball): the target's visible points (the mask
/// eroded by 1 px) are back-projected; through their centroid `g`, with the
/// approach `v` along the camera ray through `g`, each closing direction `u` perpendicular to `v`
/// (every 180° / [`SURFACE_DIRECTIONS`]) takes the points within half the pad width
/// `pad_width_m / 2` of the closing line (across it, along `v × u`); their extent along `u`,
/// `[s₀, s₁]`, grown by the 1.5 px the erosion and the pixel centres lose at each end, is the
/// width, and the contacts are `g' ± (s₁ − s₀)/2 u` at the mean depth (along
/// `v`) of the two extreme points, `g'` the extent's midpoint. The side wall under the extreme
/// points is taken to continue along the approach (an extruded shape), so the pads' lower halves
/// hold it; the contact normals are the model's `±u` ([`NormalSource::Model`]). Lines with fewer
/// than 3 points on either side of `g'` are skipped. Each candidate's `axis` is `v × u` (the
/// pads' width direction) and it is never rolled ([`Candidate::is_round`] is false). When the
/// visible points are one box face (a plane filling a rotated rectangle, [`BOX_PLANE_RMS_M`],
/// [`BOX_FILL`]) the candidates' section is [`Section::Box`], else [`Section::Surface`]; among
/// a box's directions the narrowest is across its smaller visible extent.
pub fn surface_candidates(
    mask: &image::GrayImage,
    depth: &DepthMap,
    camera: &Camera,
    pad_width_m: f64,
) -> Vec<Candidate> {
    let (pts, pxs) = visible_points(mask, depth, camera);
    if pts.len() < 12 {
        return Vec::new();
    }
    let g = centroid(&pts);
    let Some(v) = Unit::try_new(g.coords, 1e-9) else {
        return Vec::new();
    };
    let section = if is_box_face(&pts, &g, &pxs) {
        Section::Box
    } else {
        Section::Surface
    };
    extent_candidates(&pts, camera, &g, &v, pad_width_m, section, usize::MAX)
}

/// Where [`gravity_candidates`]' segment indices start (counting down; the surface family's
/// start at `usize::MAX`, the box family's at `usize::MAX - 1000`).
///
/// The extent candidates with this base measure each extreme point's pixel at its own depth.
pub const GRAVITY_INDEX_BASE: usize = usize::MAX - 2000;

/// The surface grasps of [`surface_candidates`] with the approach along gravity instead of the
/// camera ray: each of [`SURFACE_DIRECTIONS`] closing directions perpendicular to `gravity` (the
/// support plane's downward normal, [`crate::collide::Scene::gravity`]) takes the visible points
/// within half the pad width of a closing line through the middle of their extent across it
/// (seen along gravity); their extent along the line is the width and the mean height of its
/// two extreme points along gravity the contacts' (`"section": "surface"`, never rolled). On a standing can seen obliquely the visible top and
/// the visible side wall both lie within its circle seen along gravity, so every direction
/// measures the diameter, where along the camera ray the side wall adds to the width in the
/// directions the can leans in the image. Where the visible points reach at least a pad height
/// below the contacts along gravity (a side wall seen that deep), the grasp is also placed
/// half a pad height lower, so that the whole pad is on the wall. `pad_size_m` is the pad `[width, height]`. Empty when
/// gravity is the camera ray itself (no support plane seen), where [`surface_candidates`] are
/// the same grasps.
pub fn gravity_candidates(
    mask: &image::GrayImage,
    depth: &DepthMap,
    camera: &Camera,
    pad_size_m: [f64; 2],
    gravity: &Unit<Vector3<f64>>,
) -> Vec<Candidate> {
    let (pts, _) = visible_points(mask, depth, camera);
    if pts.len() < 12 {
        return Vec::new();
    }
    let g = centroid(&pts);
    let Some(view) = Unit::try_new(g.coords, 1e-9) else {
        return Vec::new();
    };
    // Gravity along the view ray (to a degree): the surface family already holds these.
    if gravity.angle(&view) < 1f64.to_radians() {
        return Vec::new();
    }
    let mut out = extent_candidates(
        &pts,
        camera,
        &g,
        gravity,
        pad_size_m[0],
        Section::Surface,
        GRAVITY_INDEX_BASE,
    );
    let drop = pad_size_m[1].max(0.0) / 2.0;
    let lowest = pts
        .iter()
        .map(|p| (p - g).dot(gravity))
        .fold(f64::NEG_INFINITY, f64::max);
    let deeper: Vec<Candidate> = out
        .iter()
        .filter(|c| drop > 0.0 && (c.centre_m - g).dot(gravity) + 2.0 * drop <= lowest)
        .map(|c| {
            let d = gravity.into_inner() * drop;
            let contacts_m = c.contacts_m.map(|p| p + d);
            Candidate {
                segment_index: c.segment_index - SURFACE_DIRECTIONS,
                centre_m: c.centre_m + d,
                contacts_m,
                contacts_px: contacts_m
                    .map(|p| camera.project(&p).map_or([0.0, 0.0], |q| [q.x, q.y])),
                view: Unit::new_normalize((c.centre_m + d).coords),
                ..*c
            }
        })
        .collect();
    out.extend(deeper);
    out
}

/// The target's visible points (the mask eroded by 1 px, back-projected) and their pixels.
fn visible_points(
    mask: &image::GrayImage,
    depth: &DepthMap,
    camera: &Camera,
) -> (Vec<Point3<f64>>, Vec<[f64; 2]>) {
    let (w, h) = mask.dimensions();
    let on = |x: i64, y: i64| {
        x >= 0
            && y >= 0
            && x < i64::from(w)
            && y < i64::from(h)
            && mask.get_pixel(x as u32, y as u32).0[0] > 0
    };
    let mut pts: Vec<Point3<f64>> = Vec::new();
    let mut pxs: Vec<[f64; 2]> = Vec::new();
    let (mut x0, mut y0, mut x1, mut y1) = (i64::MAX, i64::MAX, i64::MIN, i64::MIN);
    for (x, y, p) in mask.enumerate_pixels() {
        if p.0[0] > 0 {
            let (x, y) = (i64::from(x), i64::from(y));
            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
        }
    }
    if x0 > x1 {
        return (pts, pxs);
    }
    let mut y = y0;
    while y <= y1 {
        let mut x = x0;
        while x <= x1 {
            if on(x, y)
                && on(x - 1, y)
                && on(x + 1, y)
                && on(x, y - 1)
                && on(x, y + 1)
                && let Some(z) = depth.get(x, y)
                && let Some(p) = crate::collide::rays::back_project(
                    camera,
                    depth.dimensions(),
                    x,
                    y,
                    f64::from(z),
                )
            {
                pts.push(p);
                pxs.push([x as f64, y as f64]);
            }
            x += 1;
        }
        y += 1;
    }
    (pts, pxs)
}

fn centroid(pts: &[Point3<f64>]) -> Point3<f64> {
    Point3::from(pts.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / pts.len() as f64)
}

/// The extent grasps through `g` with the approach `v` (see [`surface_candidates`]): for each
/// of [`SURFACE_DIRECTIONS`] closing directions `u` perpendicular to `v`, the points within half
/// the pad width of the closing line, their extent along `u` the width. Segment indices count
/// down from `index_base`.
fn extent_candidates(
    pts: &[Point3<f64>],
    camera: &Camera,
    g: &Point3<f64>,
    v: &Unit<Vector3<f64>>,
    pad_width_m: f64,
    section: Section,
    index_base: usize,
) -> Vec<Candidate> {
    let g = *g;
    // Two directions perpendicular to the approach (image y lifted, else x).
    let e1 = Unit::try_new(v.cross(&Vector3::y()).cross(v), 1e-6)
        .unwrap_or_else(|| Unit::new_normalize(v.cross(&Vector3::x()).cross(v)));
    let e2 = Unit::new_normalize(v.cross(&e1));
    let half_pad = pad_width_m.max(0.002) / 2.0;
    let mut out = Vec::new();
    for k in 0..SURFACE_DIRECTIONS {
        let th = std::f64::consts::PI * k as f64 / SURFACE_DIRECTIONS as f64;
        let u = Unit::new_normalize(e1.into_inner() * th.cos() + e2.into_inner() * th.sin());
        let across = Unit::new_normalize(v.cross(&u));
        // Along the camera ray the band goes through the centroid (as it always did); along
        // gravity through the middle of the points' extent across it, where a round section's
        // diameter lies (a seen side wall pulls the centroid towards the camera).
        let along_view = index_base == usize::MAX;
        let mid_across = if along_view {
            0.0
        } else {
            let (lo, hi) = pts.iter().fold((f64::MAX, f64::MIN), |(lo, hi), p| {
                let a = (p - g).dot(&across);
                (lo.min(a), hi.max(a))
            });
            (lo + hi) / 2.0
        };
        let band: Vec<(f64, f64)> = pts
            .iter()
            .filter(|p| ((*p - g).dot(&across) - mid_across).abs() <= half_pad)
            .map(|p| ((p - g).dot(&u), (p - g).dot(v)))
            .collect();
        let (Some(lo), Some(hi)) = (
            band.iter().min_by(|a, b| a.0.total_cmp(&b.0)),
            band.iter().max_by(|a, b| a.0.total_cmp(&b.0)),
        ) else {
            continue;
        };
        // The extreme kept pixel lies 1 px (the erosion) plus half a pixel (the pixel centre)
        // inside the silhouette: add that back, at each extreme point's depth.
        // Along the camera ray the depth is the centroid's plus the offset along it (as it
        // always was); along gravity, the extreme point's own depth.
        let px_m = |s: f64, d: f64| {
            let z = if along_view {
                g.z + d
            } else {
                (g + u.into_inner() * s + v.into_inner() * d).z
            };
            1.5 * z / camera.fx
        };
        let (lo, hi) = (
            (lo.0 - px_m(lo.0, lo.1), lo.1),
            (hi.0 + px_m(hi.0, hi.1), hi.1),
        );
        let mid = (lo.0 + hi.0) / 2.0;
        if band.iter().filter(|b| b.0 < mid).count() < 3
            || band.iter().filter(|b| b.0 > mid).count() < 3
        {
            continue;
        }
        let width = hi.0 - lo.0;
        let centre = g
            + u.into_inner() * mid
            + v.into_inner() * ((lo.1 + hi.1) / 2.0)
            + across.into_inner() * mid_across;
        out.push(Candidate::across_faces(
            index_base - k,
            centre,
            u,
            [width, width],
            across,
            *v,
            section,
            camera,
        ));
    }
    out
}

/// Grasps across a measured box's parallel faces ([`Profile::cuboid`], the measuring core's
/// box fit): for each axis `i` whose extent `e_i` was seen and fits `max_width_m`, the closing
/// axis `u` is that face normal, the approach the view turned square to `u`
/// (`z₀ = normalise(v − (v·u) u)`), and the contacts `t ± (e_i/2) u` lie on the two faces. The
/// TCP `t` is placed at up to three depths below the box's near surface along `z₀` (half the
/// pad height + 2 mm, so the whole pad is on the faces; the box's centre, or that shallow depth
/// when the box's extent along the approach was not seen; half-way between)
/// and at the middle of the third extent or a quarter of it to either side (when that is at
/// least a pad width). What the visible surface's extreme points cannot give: a standing box's
/// side faces run below the top face the camera sees, and the faces' distance is the fit's
/// extent, not the projected width of the faces seen obliquely.
pub fn box_candidates(
    profile: &Profile,
    camera: &Camera,
    pad_size_m: [f64; 2],
    max_width_m: f64,
) -> Vec<Candidate> {
    let Some(b) = &profile.cuboid else {
        return Vec::new();
    };
    let c0 = b.centre();
    let Some(view) = Unit::try_new(c0.coords, 1e-9) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for i in 0..3 {
        let Some(e_i) = b.extents_m[i].filter(|e| e.is_finite() && *e > 0.0 && *e <= max_width_m)
        else {
            continue;
        };
        let u = b.axis(i);
        let Some(z0) = Unit::try_new(view.into_inner() - u.into_inner() * u.dot(&view), 1e-9)
        else {
            continue;
        };
        let others: Vec<usize> = (0..3).filter(|&k| k != i).collect();
        // From the centre to the near surface along the approach (an unseen extent: the centre
        // is on the seen face).
        let near: f64 = others
            .iter()
            .map(|&k| b.extents_m[k].map_or(0.0, |e| z0.dot(&b.axis(k)).abs() * e / 2.0))
            .sum();
        let lat = others
            .iter()
            .copied()
            .min_by(|&a, &c| {
                z0.dot(&b.axis(a))
                    .abs()
                    .total_cmp(&z0.dot(&b.axis(c)).abs())
            })
            .expect("two other axes");
        let Some(across) = Unit::try_new(
            b.axis(lat).into_inner() - z0.into_inner() * z0.dot(&b.axis(lat)),
            1e-9,
        ) else {
            continue;
        };
        let lat_e = b.extents_m[lat].unwrap_or(0.0);
        let shallow = pad_size_m[1].max(0.0) / 2.0 + 0.002;
        // The axis nearest the approach: when its extent was not seen (only the face towards
        // the camera), the centre is on that face and the box goes on behind it by at least
        // the shallow depth (its side faces run down from the seen face's edges).
        let deep_axis = others
            .iter()
            .copied()
            .max_by(|&a, &c| {
                z0.dot(&b.axis(a))
                    .abs()
                    .total_cmp(&z0.dot(&b.axis(c)).abs())
            })
            .expect("two other axes");
        let deep = if b.extents_m[deep_axis].is_some() {
            near
        } else {
            near + shallow
        };
        let mut depths = vec![deep];
        if deep > shallow + 0.005 {
            depths.push(shallow);
            if deep > shallow + 0.015 {
                depths.push((deep + shallow) / 2.0);
            }
        }
        let mut sides = vec![0.0];
        if lat_e / 4.0 >= pad_size_m[0] {
            sides.extend([0.25, -0.25]);
        }
        for &d in &depths {
            for &s in &sides {
                let centre = c0 + z0.into_inner() * (d - near) + across.into_inner() * (s * lat_e);
                out.push(Candidate::across_faces(
                    usize::MAX - 1000 - out.len(),
                    centre,
                    u,
                    [e_i, e_i],
                    across,
                    z0,
                    Section::Box,
                    camera,
                ));
            }
        }
    }
    out
}

/// Where [`axial_candidates`]' segment indices start (counting down; below the gravity
/// family's [`GRAVITY_INDEX_BASE`]).
pub const AXIAL_INDEX_BASE: usize = usize::MAX - 3000;

/// A measured axis within this angle of the support's upward normal is a standing solid's, to
/// [`axial_candidates`], degrees.
pub const AXIAL_STANDING_DEG: f64 = 20.0;

/// Closing directions of [`axial_candidates`], evenly spread over 180° (30° apart, as the
/// `exhaustive` reference's rolls).
pub const AXIAL_DIRECTIONS: usize = 6;

/// Top-down grasps of a standing solid along its measured axis: where the profile's axis (from
/// its first to its last valid section) lies within [`AXIAL_STANDING_DEG`] of the support's
/// upward normal `−gravity` and its upper end is seen ([`EndState::Visible`]), the hand comes
/// down the axis onto that end (approach `−a`, `a` the axis pointing up) and closes across it
/// at the section `d` below the top end, for `d` = half the pad height + 2 mm (the whole pad on
/// the side wall) and that + half the pad height, each in [`AXIAL_DIRECTIONS`] closing
/// directions `u ⊥ a`. The section there is the profile's, interpolated along the axis
/// (centre and diameter); the width is the largest diameter the pads' span covers
/// (`d ± pad_h/2`) and [`Candidate::widest_m`] the largest from the top down to the pads'
/// lower edge (the fingers pass it all). The contacts are `c ± (w/2) u`, their normals the
/// circle's `±u` ([`NormalSource::Model`]; a taper under the pads is the pad gates' slope
/// test). Nothing wider than `max_width_m`, and no section below the solid's lower end, is
/// generated. `"section": "axial"`; never rolled (the directions are the rolls).
///
/// What the view's families cannot give: a standing can or bottle seen obliquely has its
/// circle candidates' approaches across its axis, 60–90° from the view and into its
/// neighbours, and its surface grasps along the camera ray close across the top and the seen
/// side wall at once (`too_wide`); seen along gravity the gravity family measures the visible
/// points, this one the measured solid.
pub fn axial_candidates(
    profile: &Profile,
    camera: &Camera,
    pad_size_m: [f64; 2],
    max_width_m: f64,
    gravity: &Unit<Vector3<f64>>,
) -> Vec<Candidate> {
    if !matches!(profile.shape, ShapeModel::Revolution | ShapeModel::Rod) {
        return Vec::new();
    }
    let secs = profile.sections();
    if secs.len() < 2 {
        return Vec::new();
    }
    let Some(a) = Unit::try_new(secs[secs.len() - 1].0 - secs[0].0, 1e-6) else {
        return Vec::new();
    };
    let up = -gravity.into_inner();
    let (a, top_side) = if a.dot(&up) >= 0.0 {
        (a, Side::End)
    } else {
        (-a, Side::Start)
    };
    if a.angle(&up).to_degrees() > AXIAL_STANDING_DEG {
        return Vec::new();
    }
    // The upper end: where the measured axis ends there, seen.
    let Some(top) = profile
        .ends
        .iter()
        .find(|e| e.side == top_side && e.state == EndState::Visible)
        .map(|e| Point3::from(e.point_m))
    else {
        return Vec::new();
    };
    // The sections by their height below the top along the axis (0 at the top, growing down).
    let mut by_depth: Vec<(f64, Point3<f64>, f64)> = secs
        .iter()
        .map(|(c, d)| ((top - c).dot(&a), *c, *d))
        .collect();
    by_depth.sort_by(|x, y| x.0.total_cmp(&y.0));
    let bottom = by_depth[by_depth.len() - 1].0;
    // The section at depth `s` (linear between the two nearest, held at the ends).
    let at = |s: f64| -> (Point3<f64>, f64) {
        let k = by_depth.partition_point(|x| x.0 < s);
        if k == 0 {
            let (h, c, d) = by_depth[0];
            return (c + a.into_inner() * (h - s), d);
        }
        if k == by_depth.len() {
            let (h, c, d) = by_depth[k - 1];
            return (c + a.into_inner() * (h - s), d);
        }
        let (h0, c0, d0) = by_depth[k - 1];
        let (h1, c1, d1) = by_depth[k];
        let t = if h1 > h0 { (s - h0) / (h1 - h0) } else { 0.0 };
        (c0 + (c1 - c0) * t, d0 + (d1 - d0) * t)
    };
    let widest_over = |lo: f64, hi: f64| -> f64 {
        let (_, d_lo) = at(lo);
        let (_, d_hi) = at(hi);
        by_depth
            .iter()
            .filter(|x| x.0 >= lo && x.0 <= hi)
            .map(|x| x.2)
            .fold(d_lo.max(d_hi), f64::max)
    };
    let pad_h = pad_size_m[1].max(0.0);
    let shallow = pad_h / 2.0 + 0.002;
    let e1 = Unit::new_normalize(if a.x.abs() < 0.9 {
        a.cross(&Vector3::x())
    } else {
        a.cross(&Vector3::y())
    });
    let e2 = Unit::new_normalize(a.cross(&e1));
    let approach = -a;
    let mut out = Vec::new();
    for d in [shallow, shallow + pad_h / 2.0] {
        if d + pad_h / 2.0 > bottom + 1e-9 {
            continue;
        }
        let (centre, _) = at(d);
        let width = widest_over(d - pad_h / 2.0, d + pad_h / 2.0);
        let widest = widest_over(0.0, d + pad_h / 2.0);
        if widest > max_width_m {
            continue;
        }
        for k in 0..AXIAL_DIRECTIONS {
            let th = std::f64::consts::PI * k as f64 / AXIAL_DIRECTIONS as f64;
            let u = Unit::new_normalize(e1.into_inner() * th.cos() + e2.into_inner() * th.sin());
            out.push(Candidate::across_faces(
                AXIAL_INDEX_BASE - out.len(),
                centre,
                u,
                [width, widest],
                a,
                approach,
                Section::Axial,
                camera,
            ));
        }
    }
    out
}

/// Largest RMS distance of the visible points from their least-squares plane for a box face,
/// metres: 1.5 mm, above a D415's depth noise at 0.7 m (about 1 mm), far below the sagitta of
/// a 60 mm can's or ball's visible cap over 40 mm (7 mm).
pub const BOX_PLANE_RMS_M: f64 = 0.0015;

/// Smallest fill of the mask's best rotated bounding rectangle for a box face: a rectangle
/// fills it wholly (less the pixel staircase), a disk to `π/4 = 0.785`.
pub const BOX_FILL: f64 = 0.9;

/// Whether the visible points are one box face: they lie on a plane (RMS within
/// [`BOX_PLANE_RMS_M`]) and their pixels fill a rotated rectangle (one of 90 directions, every
/// 2°) to at least [`BOX_FILL`]. Then the object is a box seen square to a face, its side faces
/// continue along the view under the face's edges, and a surface grasp across the face closes
/// on two parallel faces ([`Section::Box`]).
fn is_box_face(pts: &[Point3<f64>], g: &Point3<f64>, pxs: &[[f64; 2]]) -> bool {
    // The plane through the centroid: the eigenvector of the smallest eigenvalue of the
    // scatter matrix.
    let mut m = Matrix3::zeros();
    for p in pts {
        let d = p - g;
        m += d * d.transpose();
    }
    let eig = m.symmetric_eigen();
    let k = eig.eigenvalues.imin();
    let rms = (eig.eigenvalues[k].max(0.0) / pts.len() as f64).sqrt();
    if rms > BOX_PLANE_RMS_M {
        return false;
    }
    let ends = row_ends(pxs);
    let best = (0..90)
        .map(|i| {
            let th = (i as f64 * 2.0).to_radians();
            let (c, s) = (th.cos(), th.sin());
            let (mut a0, mut a1, mut b0, mut b1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
            for q in &ends {
                let (a, b) = (q[0] * c + q[1] * s, -q[0] * s + q[1] * c);
                (a0, a1, b0, b1) = (a0.min(a), a1.max(a), b0.min(b), b1.max(b));
            }
            // Pixel centres: each extent spans one more pixel than its centres' distance.
            (a1 - a0 + 1.0) * (b1 - b0 + 1.0)
        })
        .fold(f64::INFINITY, f64::min);
    pxs.len() as f64 / best >= BOX_FILL
}

/// The ends of every run of pixels on one row (`[x, y]`, consecutive entries with the same `y`):
/// its least and its greatest `x`. Along a row a projection `x c + y s` is monotone in `x`, in
/// floating point too (rounding keeps the order), so the extremes of every projection of `pxs`
/// are extremes of these, exactly: [`is_box_face`]'s rectangle search reads a large box's face
/// from a few hundred points instead of tens of thousands.
fn row_ends(pxs: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut ends = Vec::new();
    let mut i = 0;
    while i < pxs.len() {
        let y = pxs[i][1];
        let (mut lo, mut hi) = (pxs[i][0], pxs[i][0]);
        let mut j = i + 1;
        while j < pxs.len() && pxs[j][1] == y {
            (lo, hi) = (lo.min(pxs[j][0]), hi.max(pxs[j][0]));
            j += 1;
        }
        ends.push([lo, y]);
        if hi != lo {
            ends.push([hi, y]);
        }
        i = j;
    }
    ends
}

fn pt(p: [f64; 2]) -> Point2<f64> {
    Point2::new(p[0], p[1])
}

/// The axis of a lone segment: perpendicular in the image to its endpoints, lifted at `c`'s depth.
fn image_axis(seg: &Segment, camera: &Camera, c: Point3<f64>) -> Vector3<f64> {
    let (a, b) = (pt(seg.p1), pt(seg.p2));
    let mid = Point2::from((a.coords + b.coords) / 2.0);
    let d = b - a;
    let perp = Point2::new(mid.x - d.y, mid.y + d.x);
    match (
        camera.back_project(mid, c.z),
        camera.back_project(perp, c.z),
    ) {
        (Some(p), Some(q)) => q - p,
        _ => Vector3::zeros(),
    }
}

/// The outward 2D normal of the boundary polygon at the edge nearest to `p`, oriented away from
/// `other` (the segment's other endpoint).
fn boundary_normal(
    outline: &[[f64; 2]],
    p: Point2<f64>,
    other: Point2<f64>,
) -> Option<Unit<nalgebra::Vector2<f64>>> {
    if outline.len() < 3 {
        return None;
    }
    // Edges within half a pixel of the nearest one all touch the endpoint (a corner of the
    // polygon); the finger meets the one facing it, the edge whose normal is most nearly along
    // the segment.
    let dir = Unit::try_new(p - other, 1e-12)?;
    let edges: Vec<(f64, nalgebra::Vector2<f64>)> = (0..outline.len())
        .filter_map(|i| {
            let (a, b) = (pt(outline[i]), pt(outline[(i + 1) % outline.len()]));
            let e = b - a;
            let l2 = e.norm_squared();
            if l2 <= 0.0 {
                return None;
            }
            let t = ((p - a).dot(&e) / l2).clamp(0.0, 1.0);
            Some((
                (a + e * t - p).norm(),
                nalgebra::Vector2::new(-e.y, e.x) / l2.sqrt(),
            ))
        })
        .collect();
    let nearest = edges.iter().map(|e| e.0).fold(f64::INFINITY, f64::min);
    // An endpoint far from the polygon means the polygon is not this object's boundary.
    if nearest > 3.0 {
        return None;
    }
    let n = edges
        .iter()
        .filter(|e| e.0 <= nearest + 0.5)
        .map(|e| e.1)
        .max_by(|a, b| a.dot(&dir).abs().total_cmp(&b.dot(&dir).abs()))?;
    let n = Unit::try_new(n, 1e-12)?;
    Some(if n.dot(&(p - other)) >= 0.0 { n } else { -n })
}

/// The depth map's surface normal at pixel `q` (facing the camera), from central differences of
/// back-projected neighbours; `None` when any neighbour lacks depth or jumps by more than 5 %.
fn depth_normal(depth: &DepthMap, camera: &Camera, q: Point2<f64>) -> Option<Unit<Vector3<f64>>> {
    let (x, y) = crate::io::image::pixel_of(q.x, q.y)?;
    let z0 = f64::from(depth.get(x, y)?);
    let at = |dx: i64, dy: i64| -> Option<Point3<f64>> {
        let z = f64::from(depth.get(x + dx, y + dy)?);
        if (z - z0).abs() > 0.05 * z0 {
            return None;
        }
        camera.back_project(Point2::new((x + dx) as f64, (y + dy) as f64), z)
    };
    let (l, r, u, d) = (at(-1, 0)?, at(1, 0)?, at(0, -1)?, at(0, 1)?);
    let n = Unit::try_new((r - l).cross(&(d - u)), 1e-15)?;
    let p = camera.back_project(Point2::new(x as f64, y as f64), z0)?;
    Some(if n.dot(&p.coords) < 0.0 { n } else { -n })
}

/// The outward normal at a contact and its source (see the module docs).
fn contact_normal(
    profile: &Profile,
    depth: &DepthMap,
    camera: &Camera,
    contact: &Point3<f64>,
    approach: &Unit<Vector3<f64>>,
    p: [f64; 2],
    other: [f64; 2],
) -> Option<(Unit<Vector3<f64>>, NormalSource)> {
    let (p, other) = (pt(p), pt(other));
    let n2 = boundary_normal(&profile.outline_px, p, other)?;
    // Lift the 2D normal: back-project a pixel step along it at the contact's depth.
    let a = camera.back_project(p, contact.z)?;
    let b = camera.back_project(p + n2.into_inner(), contact.z)?;
    let t = b - a;
    let sil = Unit::try_new(t - approach.into_inner() * approach.dot(&t), 1e-15)?;
    let inner = |k: f64| depth_normal(depth, camera, p - n2.into_inner() * k);
    if let (Some(n_a), Some(n_b)) = (inner(2.0), inner(6.0)) {
        let planar = n_a.angle(&n_b).to_degrees() < PLANAR_AGREEMENT_DEG;
        let q = camera
            .back_project(p - n2.into_inner() * 2.0, contact.z)
            .unwrap_or(*contact);
        let steep = n_a.angle(&(-Unit::new_normalize(q.coords))).to_degrees() > STEEP_WALL_DEG;
        if planar && steep {
            // Both face the camera; outward means away from the object's inside, towards `sil`.
            let n = if n_a.dot(&sil) >= 0.0 { n_a } else { -n_a };
            return Some((n, NormalSource::DepthGradient));
        }
    }
    Some((sil, NormalSource::Silhouette))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measure::SkeletonMode;

    #[test]
    fn row_ends_keep_every_projections_extremes_exactly() {
        // A ragged blob with holes, rows in order, then the same pixels shuffled (runs broken
        // up): at each of the rectangle search's 90 angles the extremes over the row ends are
        // those over every pixel, to the bit.
        let mut pxs = Vec::new();
        let mut r: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut next = || {
            r ^= r << 13;
            r ^= r >> 7;
            r ^= r << 17;
            r
        };
        for y in 100..260 {
            let (lo, hi) = (300 + next() % 40, 420 + next() % 60);
            for x in lo..hi {
                if next() % 7 != 0 {
                    pxs.push([x as f64, y as f64]);
                }
            }
        }
        let mut shuffled = pxs.clone();
        for i in (1..shuffled.len()).rev() {
            shuffled.swap(i, (next() % (i as u64 + 1)) as usize);
        }
        for set in [&pxs, &shuffled] {
            let ends = row_ends(set);
            assert!(ends.len() < set.len());
            for i in 0..90 {
                let th = (i as f64 * 2.0).to_radians();
                let (c, s) = (th.cos(), th.sin());
                let ext = |q: &[[f64; 2]]| {
                    q.iter()
                        .fold([f64::MAX, f64::MIN, f64::MAX, f64::MIN], |e, q| {
                            let (a, b) = (q[0] * c + q[1] * s, -q[0] * s + q[1] * c);
                            [e[0].min(a), e[1].max(a), e[2].min(b), e[3].max(b)]
                        })
                };
                assert_eq!(ext(&ends), ext(set), "angle {}°", 2 * i);
            }
        }
    }

    /// A box top at 0.6 m spanning pixels 565..=715 across row 360; with `wall`, its last 15 px
    /// before the right edge are a side wall whose outward normal `(sin 60°, 0, −cos 60°)` makes
    /// 60° with the reversed view ray.
    fn scene(wall: bool) -> (Camera, DepthMap, Profile) {
        let cam = Camera::pinhole(900.0, 900.0, 639.5, 359.5).unwrap();
        let n = Vector3::new(60f64.to_radians().sin(), 0.0, -60f64.to_radians().cos());
        let d_plane = n.dot(&Vector3::new(0.05, 0.0, 0.6));
        let mut depth = DepthMap::from_metres(1280, 720, vec![0.8; 1280 * 720]);
        for y in 200..520 {
            for x in 565..=715u32 {
                let a = (f64::from(x) - 639.5) / 900.0;
                let b = (f64::from(y) - 359.5) / 900.0;
                let z_wall = d_plane / n.dot(&Vector3::new(a, b, 1.0));
                let z = if wall && x >= 700 { z_wall } else { 0.6 };
                depth.set(x, y, z as f32);
            }
        }
        let outline = vec![
            [565.0, 200.0],
            [715.0, 200.0],
            [715.0, 520.0],
            [565.0, 520.0],
        ];
        let e1 = cam.back_project(Point2::new(715.0, 360.0), 0.6).unwrap();
        let e2 = cam.back_project(Point2::new(565.0, 360.0), 0.6).unwrap();
        let mid = Point3::from((e1.coords + e2.coords) / 2.0);
        let seg = Segment {
            index: 0,
            skeleton_px: [640.0, 360.0],
            p1: [715.0, 360.0],
            p2: [565.0, 360.0],
            depth_m: Some([0.6, 0.6]),
            valid: true,
            diameter_m: Some((e1 - e2).norm()),
            midpoint_m: Some([mid.x, mid.y, mid.z]),
            ends_m: Some([[e1.x, e1.y, e1.z], [e2.x, e2.y, e2.z]]),
        };
        let prof = Profile {
            mode: SkeletonMode::General,
            segments: vec![seg],
            diameters_m: vec![(e1 - e2).norm()],
            length_m: 0.0,
            volume_m3: 0.0,
            centroid_m: [mid.x, mid.y, mid.z],
            skeleton_px: vec![[640.0, 360.0]],
            outline_px: outline,
            ends: Vec::new(),
            cuboid: None,
            shape: Default::default(),
        };
        (cam, depth, prof)
    }

    #[test]
    fn a_visible_steep_wall_gives_the_depth_gradient_normal() {
        let (cam, depth, prof) = scene(true);
        let c = &candidates(&prof, &depth, &cam)[0];
        let k = c.contacts_px.iter().position(|p| p[0] > 700.0).unwrap();
        assert_eq!(c.normal_sources[k], NormalSource::DepthGradient);
        let truth = Vector3::new(60f64.to_radians().sin(), 0.0, -60f64.to_radians().cos());
        // Exact plane; f32 depths (~6e-8 m) over 0.67 mm pixel steps: ~1e-4 rad.
        assert!(
            c.normals[k].angle(&Unit::new_normalize(truth)) < 1e-3,
            "{:?}",
            c.normals[k]
        );
        // The other side is the flat top's edge: the silhouette normal, −x made perpendicular to
        // the approach, which follows the view ray through the centre (0.3 mm off the optical
        // axis at 0.6 m: 5e-4 rad).
        assert_eq!(c.normal_sources[1 - k], NormalSource::Silhouette);
        assert!(c.normals[1 - k].angle(&-Vector3::x()) < 1e-3);
        assert!(c.normals[1 - k].dot(&c.approach).abs() < 1e-12);
    }

    proptest::proptest! {
        /// For any turn about the closing axis, the hand frame is right-handed, its +y is the
        /// closing axis, its +z the turned approach (perpendicular to it), and the contacts sit
        /// on the hand's y axis at ±width/2.
        #[test]
        fn hand_pose_matches_the_gripper_frame(turn in -3.2f64..3.2) {
            let (cam, depth, prof) = scene(false);
            let c = &candidates(&prof, &depth, &cam)[0];
            let z = c.approach_turned(turn);
            proptest::prop_assert!(z.dot(&c.closing).abs() < 1e-12);
            let h = c.hand_pose(&z);
            proptest::prop_assert!((h.rotation * Vector3::y() - c.closing.into_inner()).norm() < 1e-9);
            proptest::prop_assert!((h.rotation * Vector3::z() - z.into_inner()).norm() < 1e-9);
            let local0 = h.inverse() * c.contacts_m[0];
            let local1 = h.inverse() * c.contacts_m[1];
            proptest::prop_assert!((local0 - Point3::new(0.0, c.width_m / 2.0, 0.0)).norm() < 1e-9);
            proptest::prop_assert!((local1 - Point3::new(0.0, -c.width_m / 2.0, 0.0)).norm() < 1e-9);
        }
    }

    #[test]
    fn a_flat_top_edge_gives_the_silhouette_normal() {
        let (cam, depth, prof) = scene(false);
        let c = &candidates(&prof, &depth, &cam)[0];
        assert_eq!(c.normal_sources, [NormalSource::Silhouette; 2]);
        assert!(c.normals[0].dot(&-c.normals[1]) > 1.0 - 1e-9);
        // A lone segment's axis comes from the image: perpendicular to the segment (image y).
        assert!(c.axis.y.abs() > 1.0 - 1e-9);
    }
}
