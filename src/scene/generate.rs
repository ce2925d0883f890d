//! Clubs-style scenes from a seed: objects from the library dropped into a box, seen by a CLUBS
//! sensor, written in the CLUBS layout (see [`crate::io::clubs`]) with ground truth.
//!
//! Per scene `box_scenes/box_<n>/<sensor>/`:
//! `rgb_images/<ts>_rgb.png`, `registered_depth_images/<ts>_registered_depth.png` (noisy, the RGB
//! camera's view), `depth_images/<ts>_depth.png` (noisy, the depth camera's own view, placed by the
//! calibration's `depth_extrinsics`), `labels/rgb_images/<ts>_rgb_label_<sensor>.json`,
//! `truth/<ts>_truth.json`, `truth/<ts>_instances.png`, `truth/<ts>_depth_exact.png`,
//! `truth/meshes/<label>.obj` (render mesh) and `truth/meshes/<label>_parts.obj` (the convex
//! physics parts it was settled with). Depth PNGs are in units of the sensor's `depth_scale_m`.
//!
//! Every scene is checked against its own truth before it is written ([`super::check`]): a
//! layout whose objects left the box, sank through its floor, interpenetrate deeper than 2 mm
//! or do not rest is drawn again from the same stream (the same objects, new drop poses), up to
//! [`MAX_LAYOUTS`] times, and a scene that still fails, or whose labels disagree with its
//! instance masks, is an error naming the scene, the object and the check: nothing of it is
//! written.
//!
//! The camera looks at the box floor's centre (± 3 cm) from 0.5–0.9 m, tilted 0–30° from the
//! vertical, at a random azimuth. Everything is drawn from one PCG stream per scene, seeded from
//! `(seed, scene index)`, and rendering is a pure function, so the same seed gives the same bytes.

use std::path::{Path, PathBuf};
use std::time::Instant;

use image::{ImageBuffer, Luma};
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

use super::check::{Check, CheckFailure, PhysicsCheck, check_labels, check_physics};
use super::noise::DepthNoise;
use super::objects::{ObjectKind, ObjectModel, Texture, sample_objects};
use super::parts::collision_parts_obj;
use super::render::{RayGrid, RenderError, SceneGeometry, Surface, pixels_alone, render};
use super::settle::{SettleParams, Settled, settle};
use super::stereo::{StereoModel, sensor_depth, stereo_shadow};
use crate::camera::{Camera, CameraError};
use crate::container::BoxSpec;
use crate::io::clubs::{ClubsSensor, FramePaths, LabelFile, mask_polygons};
use crate::io::truth::{BoxTruth, ObjectTruth, PoseJson, Truth, TruthCamera};
use crate::io::{IoError, save_depth_png};
use crate::mesh::TriangleMesh;

/// Errors generating scenes.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// Bad parameters.
    #[error("invalid scene parameters: {0}")]
    Invalid(String),
    /// The output would overwrite a scene.
    #[error("{0} already exists; remove it or choose another --out")]
    Exists(PathBuf),
    /// A file or folder could not be written.
    #[error("cannot write {path}")]
    Write {
        /// The path.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Writing an image.
    #[error(transparent)]
    Image(#[from] IoError),
    /// Rendering.
    #[error(transparent)]
    Render(#[from] RenderError),
    /// The camera.
    #[error(transparent)]
    Camera(#[from] CameraError),
    /// A scene failed its check against its own truth (after `layouts` layouts for the physics
    /// checks); nothing of it was written.
    #[error("{scene}: {failure} (after {layouts} layout{s}); the scene was not written", s = if *.layouts == 1 { "" } else { "s" })]
    Check {
        /// The scene (`box_<n>`, or `scene` for one set up in memory).
        scene: String,
        /// Layouts drawn.
        layouts: usize,
        /// The check that failed.
        failure: CheckFailure,
    },
}

impl SceneError {
    /// The error with the scene named `scene` (for a check failure).
    #[must_use]
    pub fn in_scene(self, name: &str) -> Self {
        match self {
            SceneError::Check {
                layouts, failure, ..
            } => SceneError::Check {
                scene: name.to_string(),
                layouts,
                failure,
            },
            e => e,
        }
    }
}

/// Most layouts drawn for one scene before its physics checks are given up on.
pub const MAX_LAYOUTS: usize = 5;

/// Most scenes one `generate` call writes: 10⁶ scenes are about a month of this machine's two
/// cores (2.7 s per scene) and 4 TB (4 MB per scene).
pub const MAX_SCENES: usize = 1_000_000;

/// The label (and mesh file stem) of the `k`-th kept object (0-based) of kind `kind`:
/// `<kind>_<k + 1>`.
pub fn object_label(kind: ObjectKind, k: usize) -> String {
    format!("{}_{}", kind.name(), k + 1)
}

/// What to generate.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneSpec {
    /// The sensor.
    pub sensor: ClubsSensor,
    /// Objects per scene, inclusive range (before any that end outside the box are removed).
    pub objects_min: usize,
    /// Upper end of the range.
    pub objects_max: usize,
    /// Frames (camera views) per scene.
    pub frames: usize,
    /// The box.
    pub box_spec: BoxSpec,
    /// Physics parameters.
    pub settle: SettleParams,
    /// Whether to render the unregistered `depth_images/` too (a second ray-cast pass).
    pub raw_depth: bool,
}

impl Default for SceneSpec {
    fn default() -> Self {
        Self {
            sensor: ClubsSensor::RealsenseD415,
            objects_min: 6,
            objects_max: 12,
            frames: 1,
            box_spec: BoxSpec::default(),
            settle: SettleParams::default(),
            raw_depth: true,
        }
    }
}

/// The stereo and noise model of a sensor at its registered resolution: `σ_z = c z²` with
/// `c = σ_d / (f b)`, σ_d = 0.2 px of disparity noise (D415: 0.004 /m, 1 mm at 0.5 m).
pub fn stereo_model(sensor: ClubsSensor) -> StereoModel {
    let cal = sensor.calibration();
    let b = sensor.baseline_m();
    let c = match sensor {
        ClubsSensor::RealsenseD415 => DepthNoise::d415().sigma_per_m,
        _ => 0.2 / (cal.depth.fx * b),
    };
    StereoModel {
        baseline_m: b,
        noise: DepthNoise {
            sigma_per_m: c,
            ..DepthNoise::d415()
        },
    }
}

/// The camera of registered depth and RGB: the RGB intrinsics scaled to the depth size.
pub fn registered_camera(sensor: ClubsSensor) -> Result<Camera, CameraError> {
    let (w, h) = sensor.registered_size();
    sensor.calibration().rgb.for_image_size(w, h)
}

/// A scene ready to render: settled objects and the geometry.
pub struct SceneSetup {
    /// The objects (all drawn ones; `settled.kept` says which are in the box).
    pub objects: Vec<ObjectModel>,
    /// The physics outcome.
    pub settled: Settled,
    /// The render geometry: surface 0 the table, 1 the box, 2 + k the k-th kept object (id k + 1).
    pub geometry: SceneGeometry,
    /// Seconds spent settling (wall time, over every layout drawn).
    pub settle_wall_s: f64,
    /// The box.
    pub box_spec: BoxSpec,
    /// Layouts drawn (1 when the first passed the checks).
    pub layouts: usize,
    /// What the physics checks measured on the kept layout.
    pub check: PhysicsCheck,
}

/// Draws objects, settles them, checks the settled layout against its truth (drawing a new
/// layout of the same objects from `rng` when it fails, up to [`MAX_LAYOUTS`]) and builds the
/// render geometry.
pub fn setup_scene(
    spec: &SceneSpec,
    n_objects: usize,
    rng: &mut Pcg64Mcg,
) -> Result<SceneSetup, SceneError> {
    let objects = sample_objects(rng, n_objects);
    let t0 = Instant::now();
    let mut last: Option<CheckFailure> = None;
    let mut passed = None;
    for layout in 1..=MAX_LAYOUTS {
        let settled = settle(&objects, &spec.box_spec, &spec.settle, rng);
        let kept: Vec<&ObjectModel> = settled.kept.iter().map(|&i| &objects[i]).collect();
        let labels: Vec<String> = kept
            .iter()
            .enumerate()
            .map(|(k, o)| object_label(o.kind, k))
            .collect();
        if !settled.at_rest {
            // The simulator's own watch already saw it move or leave: name the worst mover.
            let (k, d) = settled
                .drift_per_object_m
                .iter()
                .copied()
                .enumerate()
                .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
            last = Some(CheckFailure {
                object: labels.get(k).cloned().unwrap_or_default(),
                check: Check::Rest,
                detail: format!(
                    "a point moves up to {:.2} mm in {:.2} s with every body awake after \
                     settling (limit {:.2} mm)",
                    d * 1e3,
                    spec.settle.watch_time_s,
                    spec.settle.max_rest_drift_m() * 1e3
                ),
            });
            continue;
        }
        match check_physics(
            &kept,
            &labels,
            &settled.poses_world,
            &spec.box_spec,
            &spec.settle,
        ) {
            Ok(check) => {
                passed = Some((settled, layout, check));
                break;
            }
            Err(f) => last = Some(f),
        }
    }
    let settle_wall_s = t0.elapsed().as_secs_f64();
    let Some((settled, layouts, check)) = passed else {
        return Err(SceneError::Check {
            scene: "scene".into(),
            layouts: MAX_LAYOUTS,
            failure: last.expect("a failed layout leaves its failure"),
        });
    };
    let geometry = scene_geometry(&objects, &settled, &spec.box_spec)?;
    Ok(SceneSetup {
        objects,
        settled,
        geometry,
        settle_wall_s,
        box_spec: spec.box_spec,
        layouts,
        check,
    })
}

/// The render geometry of settled objects: surface 0 the table, 1 the box, 2 + k the k-th kept
/// object (instance id k + 1).
pub fn scene_geometry(
    objects: &[ObjectModel],
    settled: &Settled,
    box_spec: &BoxSpec,
) -> Result<SceneGeometry, RenderError> {
    let mut items = Vec::new();
    let table = TriangleMesh::cuboid(Vector3::new(1.2, 1.2, 0.01))
        .transformed(&Isometry3::translation(0.0, 0.0, -0.01));
    items.push((
        table,
        Surface {
            instance_id: 0,
            colour: [0.55, 0.4, 0.28],
            texture: Texture::Checker {
                cell_m: 0.1,
                colour: [0.5, 0.36, 0.25],
            },
            local_from_world: Isometry3::identity(),
        },
    ));
    items.push((
        box_spec.mesh_world(),
        Surface {
            instance_id: 0,
            colour: [0.72, 0.6, 0.42],
            texture: Texture::Plain,
            local_from_world: Isometry3::identity(),
        },
    ));
    for (k, (&i, pose)) in settled.kept.iter().zip(&settled.poses_world).enumerate() {
        let o = &objects[i];
        items.push((
            o.mesh.transformed(pose),
            Surface {
                instance_id: (k + 1) as u16,
                colour: o.colour,
                texture: o.texture,
                local_from_world: pose.inverse(),
            },
        ));
    }
    SceneGeometry::new(items)
}

/// A camera pose looking into the box (see the module docs).
pub fn random_camera_pose(rng: &mut Pcg64Mcg, bx: &BoxSpec) -> Isometry3<f64> {
    let dist = rng.random_range(0.5..0.9);
    let tilt = rng.random_range(0.0f64..30.0).to_radians();
    let az = rng.random_range(0.0..std::f64::consts::TAU);
    let roll = rng.random_range(-0.3..0.3);
    let target = Point3::new(
        rng.random_range(-0.03..0.03),
        rng.random_range(-0.03..0.03),
        bx.wall_m,
    );
    let dir_up = Vector3::new(tilt.sin() * az.cos(), tilt.sin() * az.sin(), tilt.cos());
    let eye = target + dir_up * dist;
    let z = (target - eye).normalize();
    let hint = Vector3::new(-(az + roll).sin(), (az + roll).cos(), 0.0);
    let x = (hint - z * hint.dot(&z)).normalize();
    let y = z.cross(&x);
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    Isometry3::from_parts(
        Translation3::from(eye.coords),
        UnitQuaternion::from_rotation_matrix(&r),
    )
}

/// One rendered frame in memory.
pub struct FrameOutput {
    /// Timestamp.
    pub timestamp: String,
    /// RGB.
    pub rgb: image::RgbImage,
    /// Noisy registered depth, m.
    pub registered_depth: crate::io::DepthMap,
    /// Noisy depth of the depth camera, m (when rendered).
    pub raw_depth: Option<crate::io::DepthMap>,
    /// Exact registered depth, m.
    pub depth_exact: crate::io::DepthMap,
    /// Instance ids.
    pub instances: ImageBuffer<Luma<u16>, Vec<u16>>,
    /// Labels.
    pub labels: LabelFile,
    /// Truth.
    pub truth: Truth,
}

/// Renders one frame of a set-up scene from `world_from_camera`.
#[allow(clippy::too_many_arguments)]
pub fn render_frame(
    setup: &SceneSetup,
    spec: &SceneSpec,
    cam: &Camera,
    rays: &RayGrid,
    raw: Option<(&Camera, &RayGrid)>,
    world_from_camera: &Isometry3<f64>,
    timestamp: &str,
    noise_seed: u64,
) -> FrameOutput {
    let model = stereo_model(spec.sensor);
    let r = render(&setup.geometry, rays, world_from_camera);
    let shadow = stereo_shadow(&setup.geometry, &r, world_from_camera, model.baseline_m);
    let registered_depth = sensor_depth(&r.depth_exact, &shadow, &model.noise, noise_seed);
    let raw_depth = raw.map(|(_, raw_rays)| {
        let wfd = world_from_camera * spec.sensor.rgb_from_depth();
        let rr = render(&setup.geometry, raw_rays, &wfd);
        let sh = stereo_shadow(&setup.geometry, &rr, &wfd, model.baseline_m);
        sensor_depth(&rr.depth_exact, &sh, &model.noise, noise_seed ^ 0x5eed)
    });
    let (w, h) = (rays.width, rays.height);
    let instances = ImageBuffer::from_raw(w, h, r.instances.clone()).expect("w × h ids");
    let camera_from_world = world_from_camera.inverse();
    let mut labels = LabelFile {
        labels: Vec::new(),
        poly: Vec::new(),
        bbox: Vec::new(),
    };
    let mut objects = Vec::new();
    let mut visible = vec![0usize; setup.settled.kept.len() + 1];
    // Per-id pixel counts and bounding boxes, so each label is traced on its own crop.
    let mut bb = vec![(u32::MAX, u32::MAX, 0u32, 0u32); setup.settled.kept.len() + 1];
    for (p, &id) in r.instances.iter().enumerate() {
        visible[id as usize] += 1;
        let (x, y) = (p as u32 % w, p as u32 / w);
        let b = &mut bb[id as usize];
        *b = (b.0.min(x), b.1.min(y), b.2.max(x), b.3.max(y));
    }
    for (k, (&i, pose)) in setup
        .settled
        .kept
        .iter()
        .zip(&setup.settled.poses_world)
        .enumerate()
    {
        let o = &setup.objects[i];
        let id = (k + 1) as u16;
        let label = object_label(o.kind, k);
        let (x0, y0, x1, y1) = bb[id as usize];
        if visible[id as usize] > 0 {
            let mask = image::GrayImage::from_fn(x1 - x0 + 1, y1 - y0 + 1, |x, y| {
                Luma([if r.instances[((y + y0) * w + x + x0) as usize] == id {
                    255
                } else {
                    0
                }])
            });
            let (ox, oy) = (f64::from(x0), f64::from(y0));
            for (poly, bbox) in mask_polygons(&mask) {
                labels.labels.push(label.clone());
                labels
                    .poly
                    .push(poly.into_iter().map(|p| [p[0] + ox, p[1] + oy]).collect());
                labels
                    .bbox
                    .push([bbox[0] + ox, bbox[1] + oy, bbox[2], bbox[3]]);
            }
        }
        let alone = pixels_alone(&setup.geometry, k + 2, cam, rays, world_from_camera, &r);
        let pose_cam = camera_from_world * pose;
        let com = pose * o.com_local;
        objects.push(ObjectTruth {
            id,
            kind: o.kind.name().to_string(),
            label: label.clone(),
            params: o.params.clone(),
            mass_kg: o.mass_kg,
            com_world_m: [com.x, com.y, com.z],
            pose_world: PoseJson::from_iso(pose),
            pose_cam: PoseJson::from_iso(&pose_cam),
            mesh: format!("truth/meshes/{label}.obj"),
            collision_parts: Some(format!("truth/meshes/{label}_parts.obj")),
            visible_fraction: if alone > 0 {
                visible[k + 1] as f64 / alone as f64
            } else {
                0.0
            },
            length_m: o.length_m,
            diameter_profile: o.profile.clone(),
            axis_cam: o.axis_local().map(|a| {
                let v = pose_cam.rotation * a;
                [v.x, v.y, v.z]
            }),
        });
    }
    let truth = Truth {
        camera: TruthCamera::from_camera(cam),
        depth_scale_m: spec.sensor.calibration().depth_scale_m,
        world_from_camera: PoseJson::from_iso(world_from_camera),
        box_: BoxTruth {
            inner_size_m: setup.box_spec.inner_size_m,
            wall_m: setup.box_spec.wall_m,
            floor_m: setup.box_spec.wall_m,
            pose_world: PoseJson::from_iso(&setup.box_spec.floor_pose_world()),
        },
        objects,
    };
    FrameOutput {
        timestamp: timestamp.to_string(),
        rgb: r.rgb,
        registered_depth,
        raw_depth,
        depth_exact: r.depth_exact,
        instances,
        labels,
        truth,
    }
}

/// What [`generate`] did for one scene.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneReport {
    /// The scene folder.
    pub dir: PathBuf,
    /// Objects drawn.
    pub objects_drawn: usize,
    /// Objects in the box (those written to the truth).
    pub objects_kept: usize,
    /// Timestamps written.
    pub timestamps: Vec<String>,
    /// Simulated settle time of the kept layout, s.
    pub settle_sim_s: f64,
    /// Settle wall time over every layout drawn, s.
    pub settle_wall_s: f64,
    /// Layouts drawn (1 when the first passed the checks).
    pub layouts: usize,
    /// Largest point displacement of a kept object over the simulator's final watch, m.
    pub rest_drift_m: f64,
    /// What the physics checks measured.
    pub check: PhysicsCheck,
    /// Smallest label-vs-instance IoU over the frames' labelled objects.
    pub min_label_iou: f64,
    /// Render wall time over all frames, s.
    pub render_wall_s: f64,
}

impl std::fmt::Display for SceneReport {
    /// One line: folder, objects in the box, frames, settling, what the checks measured, render
    /// time (tab-separated).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}\t{} of {} objects in the box\tframes {}\tsettle {:.2} s simulated, {} layout{}, \
             {:.2} s\tchecked: inside (≤ {:.2} mm out), at rest (≤ {:.2} mm in 0.25 s, \
             {:.2} mm restarted), penetration ≤ {:.2} mm, labels IoU ≥ {:.4}\trender+write {:.2} s",
            self.dir.display(),
            self.objects_kept,
            self.objects_drawn,
            self.timestamps.join(","),
            self.settle_sim_s,
            self.layouts,
            if self.layouts == 1 { "" } else { "s" },
            self.settle_wall_s,
            self.check.max_outside_m * 1e3,
            self.rest_drift_m * 1e3,
            self.check.cold_drift_m * 1e3,
            self.check.max_penetration_m * 1e3,
            self.min_label_iou,
            self.render_wall_s
        )
    }
}

/// The seed of scene `index` of a run seeded `seed` (SplitMix64 of both).
pub fn scene_seed(seed: u64, index: usize) -> u64 {
    let mut z = seed
        ^ (index as u64)
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn write_err(path: &Path) -> impl FnOnce(std::io::Error) -> SceneError + '_ {
    move |source| SceneError::Write {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes `scenes` scenes under `out/box_scenes/box_<n>/` (n from 1) and returns their reports
/// (see [`generate_each`]).
pub fn generate(
    out: &Path,
    scenes: usize,
    seed: u64,
    spec: &SceneSpec,
) -> Result<Vec<SceneReport>, SceneError> {
    let mut reports = Vec::new();
    generate_each(out, scenes, seed, spec, |r| reports.push(r.clone()))?;
    Ok(reports)
}

/// Writes `scenes` scenes under `out/box_scenes/box_<n>/` (n from 1), calling `on_scene` with
/// each scene's report as soon as the scene is in place. Each scene is checked
/// ([`super::check`]), written to a temporary folder and renamed into place; an existing scene
/// folder is never overwritten (the output folder is read once, before anything is done) and a
/// scene that fails its checks is never written (the scenes before it stay).
pub fn generate_each(
    out: &Path,
    scenes: usize,
    seed: u64,
    spec: &SceneSpec,
    mut on_scene: impl FnMut(&SceneReport),
) -> Result<(), SceneError> {
    if scenes == 0 || scenes > MAX_SCENES {
        return Err(SceneError::Invalid(format!(
            "--scenes {scenes}: need 1..={MAX_SCENES} per run (each scene takes about 3 s and \
             4 MB); split a larger set over several runs with other --seed and --out"
        )));
    }
    if spec.objects_min == 0 || spec.objects_min > spec.objects_max || spec.objects_max > 60 {
        return Err(SceneError::Invalid(format!(
            "objects {}..{}: need 1 ≤ MIN ≤ MAX ≤ 60",
            spec.objects_min, spec.objects_max
        )));
    }
    if spec.frames == 0 || spec.frames > 100 {
        return Err(SceneError::Invalid(format!(
            "frames {}: need 1..=100",
            spec.frames
        )));
    }
    let root = out.join("box_scenes");
    if let Some(n) = existing_scene(&root, scenes)? {
        return Err(SceneError::Exists(root.join(format!("box_{n}"))));
    }
    std::fs::create_dir_all(&root).map_err(write_err(&root))?;
    let cam = registered_camera(spec.sensor)?;
    let rays = RayGrid::new(&cam)?;
    let raw_cam = spec.sensor.calibration().depth;
    let raw_rays = if spec.raw_depth {
        Some(RayGrid::new(&raw_cam)?)
    } else {
        None
    };
    for index in 0..scenes {
        let name = format!("box_{}", index + 1);
        let s = scene_seed(seed, index);
        let mut rng = Pcg64Mcg::seed_from_u64(s);
        let n = rng.random_range(spec.objects_min..=spec.objects_max);
        let setup = setup_scene(spec, n, &mut rng).map_err(|e| e.in_scene(&name))?;
        // Everything goes to a hidden temporary folder, renamed into place only when every
        // frame passed its label check; a failing scene's folder is removed.
        let final_dir = root.join(&name);
        let tmp = root.join(format!(".tmp-{name}"));
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).map_err(write_err(&tmp))?;
        }
        let t0 = Instant::now();
        let written = write_scene(
            &tmp.join(spec.sensor.name()),
            &name,
            spec,
            &setup,
            s,
            &mut rng,
            (&cam, &rays),
            raw_rays.as_ref().map(|r| (&raw_cam, r)),
        );
        let (timestamps, min_iou) = match written {
            Ok(w) => w,
            Err(e) => {
                // Best effort: the error that stopped the scene is the one to report.
                let _ = std::fs::remove_dir_all(&tmp);
                return Err(e);
            }
        };
        let render_wall_s = t0.elapsed().as_secs_f64();
        std::fs::rename(&tmp, &final_dir).map_err(write_err(&final_dir))?;
        on_scene(&SceneReport {
            dir: final_dir,
            objects_drawn: n,
            objects_kept: setup.settled.kept.len(),
            timestamps,
            settle_sim_s: setup.settled.sim_time_s,
            settle_wall_s: setup.settle_wall_s,
            layouts: setup.layouts,
            rest_drift_m: setup.settled.drift_m,
            check: setup.check,
            min_label_iou: min_iou,
            render_wall_s,
        });
    }
    Ok(())
}

/// Creates a sensor folder's layout (`rgb_images`, `depth_images`, `registered_depth_images`,
/// `labels/rgb_images`, `truth/meshes`) and writes every kept object's truth mesh and convex
/// physics parts under its label; `tool` names the writer in the OBJ comments (`"girth scene"`).
pub fn write_layout(sensor_dir: &Path, setup: &SceneSetup, tool: &str) -> Result<(), SceneError> {
    for sub in [
        "rgb_images",
        "depth_images",
        "registered_depth_images",
        "labels/rgb_images",
        "truth/meshes",
    ] {
        let p = sensor_dir.join(sub);
        std::fs::create_dir_all(&p).map_err(write_err(&p))?;
    }
    for (k, &i) in setup.settled.kept.iter().enumerate() {
        let o = &setup.objects[i];
        let label = object_label(o.kind, k);
        let what = format!("{tool} object {} ({})", k + 1, o.kind.name());
        let p = sensor_dir.join(format!("truth/meshes/{label}.obj"));
        let comment = format!("{what}, local frame, metres");
        std::fs::write(&p, o.mesh.to_obj(&comment)).map_err(write_err(&p))?;
        let p = sensor_dir.join(format!("truth/meshes/{label}_parts.obj"));
        let comment = format!(
            "{what}: its {} convex physics parts, local frame, metres",
            o.hull_parts.len()
        );
        std::fs::write(&p, collision_parts_obj(&o.hull_parts, &comment)).map_err(write_err(&p))?;
    }
    Ok(())
}

/// Writes one set-up scene into `sensor_dir` (meshes, collision parts, then each frame rendered,
/// checked against its labels and written), drawing the camera poses from `rng`. Returns the
/// timestamps and the smallest label IoU.
#[allow(clippy::too_many_arguments)]
fn write_scene(
    sensor_dir: &Path,
    name: &str,
    spec: &SceneSpec,
    setup: &SceneSetup,
    seed: u64,
    rng: &mut Pcg64Mcg,
    (cam, rays): (&Camera, &RayGrid),
    raw: Option<(&Camera, &RayGrid)>,
) -> Result<(Vec<String>, f64), SceneError> {
    write_layout(sensor_dir, setup, "girth scene")?;
    let base_ts = 1_500_000_000 + seed % 90_000_000;
    let mut timestamps = Vec::with_capacity(spec.frames);
    let mut min_iou = 1.0f64;
    for f in 0..spec.frames {
        let ts = format!("{:010}", base_ts + 7 * f as u64);
        let pose = random_camera_pose(rng, &spec.box_spec);
        let fo = render_frame(
            setup,
            spec,
            cam,
            rays,
            raw,
            &pose,
            &ts,
            seed ^ (f as u64 + 1),
        );
        let iou = check_labels(&fo.truth, &fo.instances, &fo.labels).map_err(|failure| {
            SceneError::Check {
                scene: format!("{name} frame {ts}"),
                layouts: setup.layouts,
                failure,
            }
        })?;
        min_iou = min_iou.min(iou);
        write_frame(sensor_dir, spec, &fo)?;
        timestamps.push(ts);
    }
    Ok((timestamps, min_iou))
}

/// The smallest `n ≤ scenes` for which `root/box_<n>` exists, reading `root` once.
fn existing_scene(root: &Path, scenes: usize) -> Result<Option<usize>, SceneError> {
    let entries = match std::fs::read_dir(root) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => {
            return Err(SceneError::Write {
                path: root.to_path_buf(),
                source,
            });
        }
    };
    let mut first: Option<usize> = None;
    for e in entries {
        let e = e.map_err(write_err(root))?;
        let name = e.file_name();
        let Some(n) = name
            .to_str()
            .and_then(|n| n.strip_prefix("box_"))
            .and_then(|n| n.parse::<usize>().ok())
        else {
            continue;
        };
        if (1..=scenes).contains(&n) && first.is_none_or(|f| n < f) {
            first = Some(n);
        }
    }
    Ok(first)
}

/// Writes one frame's files into a sensor folder.
pub fn write_frame(
    sensor_dir: &Path,
    spec: &SceneSpec,
    fo: &FrameOutput,
) -> Result<(), SceneError> {
    let sensor = spec.sensor.name();
    let paths = FramePaths::new(sensor_dir, sensor, &fo.timestamp);
    let scale = fo.truth.depth_scale_m;
    fo.rgb.save(&paths.rgb).map_err(|e| IoError::Write {
        path: paths.rgb.clone(),
        message: e.to_string(),
    })?;
    save_depth_png(&fo.registered_depth, &paths.registered_depth, scale)?;
    if let Some(d) = &fo.raw_depth {
        save_depth_png(d, &paths.depth, scale)?;
    }
    save_depth_png(&fo.depth_exact, &paths.depth_exact, scale)?;
    fo.instances
        .save(&paths.instances)
        .map_err(|e| IoError::Write {
            path: paths.instances.clone(),
            message: e.to_string(),
        })?;
    let lj = serde_json::to_string(&fo.labels).expect("labels serialise");
    std::fs::write(&paths.labels, lj).map_err(write_err(&paths.labels))?;
    let tj = serde_json::to_string_pretty(&fo.truth).expect("truth serialises");
    std::fs::write(&paths.truth, tj).map_err(write_err(&paths.truth))?;
    Ok(())
}
