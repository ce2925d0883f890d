//! The CLUBS dataset layout (Novkovic et al., IJRR 2019): scene folders, frames, labels, and the
//! sensors' calibrations.
//!
//! Per scene folder (`object_scenes/<name>/` or `box_scenes/box_<n>/`) and sensor
//! (`realsense_d415`, `realsense_d435`, `primesense`):
//!
//! ```text
//! <sensor>/rgb_images/<ts>_rgb.png
//! <sensor>/depth_images/<ts>_depth.png
//! <sensor>/registered_depth_images/<ts>_registered_depth.png     depth aligned with RGB (preferred)
//! <sensor>/labels/rgb_images/<ts>_rgb_label_<sensor>.json
//!     {"labels": [name, ...], "poly": [[[x, y], ...], ...], "bbox": [[x, y, w, h], ...]}
//! <sensor>/truth/<ts>_truth.json                                  generated scenes only
//! ```
//!
//! `<ts>` is a 10-digit timestamp. Depth in metres is `value / 1000 × depth_scale × z_scaling`
//! from the sensor's calibration YAML; a generated frame's `truth.json` states its own
//! `depth_scale_m` and camera, which take precedence.
//!
//! **Label polygons.** Coordinates are in pixels with pixel `(i, j)` covering the square
//! `[i, i+1) × [j, j+1)`; a pixel belongs to a polygon when its centre `(i + ½, j + ½)` is inside
//! by the even–odd rule. Entries with the same name are one object (an object split by an
//! occluder is written as one entry per visible piece); [`Frame::labels`] unions them. The
//! generator writes each piece as the exact pixel boundary, holes joined to the outline by
//! zero-width slits along pixel edges, so rasterising gives back the instance mask exactly.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use image::{GrayImage, Luma, RgbImage};
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

use super::image::{DepthMap, IoError, Mask, load_depth_png, load_rgb};
use super::truth::Truth;
use crate::camera::{Camera, CameraError, ClubsCalibration, Distortion};

/// The sensor folder names CLUBS uses.
pub const SENSOR_NAMES: [&str; 3] = ["realsense_d415", "realsense_d435", "primesense"];

/// Errors reading a CLUBS folder.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ClubsError {
    /// A file or folder that must exist does not.
    #[error("missing {what}: {path}")]
    Missing {
        /// What it is.
        what: &'static str,
        /// Where it was looked for.
        path: PathBuf,
    },
    /// No frame with that timestamp in a sensor folder.
    #[error("no frame `{ts}` in {dir}: {}", if .found.is_empty() { "it has no frames (no rgb_images/<ts>_rgb.png)".to_string() } else { format!("its frames are {}", .found.join(", ")) })]
    NoFrame {
        /// The timestamp asked for.
        ts: String,
        /// The sensor folder.
        dir: PathBuf,
        /// The timestamps it holds.
        found: Vec<String>,
    },
    /// A folder cannot be listed.
    #[error("cannot list {path}")]
    List {
        /// The folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A JSON file is not of the expected shape.
    #[error("malformed {what} {path}: {message}")]
    Json {
        /// What it is.
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// Only the unregistered depth of a frame exists.
    #[error(
        "missing registered depth image {registered}: the frame has only the unregistered {raw}, which is not aligned with its RGB image, labels or prompts (girth does not register depth itself)"
    )]
    Unregistered {
        /// The registered depth looked for.
        registered: PathBuf,
        /// The raw depth found.
        raw: PathBuf,
    },
    /// An image.
    #[error(transparent)]
    Image(#[from] IoError),
    /// A calibration.
    #[error(transparent)]
    Calibration(#[from] CameraError),
    /// Two images of one frame disagree in size in a way that cannot be rescaled.
    #[error("{path} is {w}×{h} px but {other} is {ow}×{oh} px")]
    Size {
        /// The file at fault.
        path: PathBuf,
        /// Its width.
        w: u32,
        /// Its height.
        h: u32,
        /// What it was compared with.
        other: String,
        /// That width.
        ow: u32,
        /// That height.
        oh: u32,
    },
    /// No calibration YAML for a sensor in the calibration folder.
    #[error("no calibration for sensor {sensor}: none of {tried:?} exists")]
    NoCalibration {
        /// Sensor name.
        sensor: String,
        /// Paths tried.
        tried: Vec<PathBuf>,
    },
    /// A sensor folder with a name girth does not know and no truth or YAML to go with it.
    #[error("unknown sensor {0:?} (expected one of realsense_d415, realsense_d435, primesense)")]
    UnknownSensor(String),
}

/// The CLUBS sensors, with their calibrations built in (the numbers of the YAMLs shipped with
/// CLUBS: `realsense_d415_device_depth.yaml`, `realsense_d435_device_depth.yaml`, `primesense.yaml`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ClubsSensor {
    /// Intel RealSense D415 (active stereo, 55 mm baseline).
    RealsenseD415,
    /// Intel RealSense D435 (active stereo, 50 mm baseline).
    RealsenseD435,
    /// PrimeSense Carmine (structured light).
    Primesense,
}

impl ClubsSensor {
    /// Folder name.
    pub fn name(self) -> &'static str {
        match self {
            ClubsSensor::RealsenseD415 => "realsense_d415",
            ClubsSensor::RealsenseD435 => "realsense_d435",
            ClubsSensor::Primesense => "primesense",
        }
    }

    /// From the folder name.
    pub fn from_name(s: &str) -> Option<Self> {
        [Self::RealsenseD415, Self::RealsenseD435, Self::Primesense]
            .into_iter()
            .find(|k| k.name() == s)
    }

    /// The calibration as CLUBS' YAML states it.
    pub fn calibration(self) -> ClubsCalibration {
        let cam = |k: [f64; 4], d: [f64; 5], w, h| Camera {
            fx: k[0],
            fy: k[1],
            cx: k[2],
            cy: k[3],
            width: Some(w),
            height: Some(h),
            dist: Distortion::from_array(d),
        };
        match self {
            ClubsSensor::RealsenseD415 => ClubsCalibration {
                sensor_name: self.name().into(),
                rgb: cam(
                    [
                        1374.857782919569,
                        1373.845365668889,
                        948.551732755740,
                        541.477354850265,
                    ],
                    [
                        0.135775752283,
                        -0.418056082917,
                        0.000556837458,
                        0.000123527682,
                        0.332401963670,
                    ],
                    1920,
                    1080,
                ),
                depth: cam(
                    [946.040771, 946.040771, 633.883240, 370.771332],
                    [0.0; 5],
                    1280,
                    720,
                ),
                depth_scale_m: 0.1 * 1.0 / 1000.0,
            },
            ClubsSensor::RealsenseD435 => ClubsCalibration {
                sensor_name: self.name().into(),
                rgb: cam(
                    [
                        1377.903797992831,
                        1378.596853789097,
                        939.265767435483,
                        543.722840196365,
                    ],
                    [
                        0.141655009897,
                        -0.427922046792,
                        0.000859113994,
                        0.001865152870,
                        0.372289863803,
                    ],
                    1920,
                    1080,
                ),
                depth: cam(
                    [638.970764, 638.970764, 640.048828, 355.030151],
                    [0.0; 5],
                    1280,
                    720,
                ),
                depth_scale_m: 0.1 * 1.0 / 1000.0,
            },
            ClubsSensor::Primesense => ClubsCalibration {
                sensor_name: self.name().into(),
                rgb: cam(
                    [
                        538.618956966031,
                        538.862307010849,
                        319.423323651251,
                        239.927284694301,
                    ],
                    [
                        0.060311306274,
                        -0.237609268117,
                        0.000474728334,
                        -0.000569275032,
                        0.202269784100,
                    ],
                    640,
                    480,
                ),
                depth: cam(
                    [
                        576.557546114420,
                        576.428784845132,
                        317.250301945960,
                        245.457409910615,
                    ],
                    [0.0; 5],
                    640,
                    480,
                ),
                depth_scale_m: 1.0 * 1.032500 / 1000.0,
            },
        }
    }

    /// Size of the registered depth (and generated RGB) images: the depth sensor's size.
    pub fn registered_size(self) -> (u32, u32) {
        let d = self.calibration().depth;
        (d.width.unwrap_or(640), d.height.unwrap_or(480))
    }

    /// The depth camera's pose in the RGB camera's frame (`depth_extrinsics` of the YAML, read as
    /// `rgb_from_depth`).
    pub fn rgb_from_depth(self) -> Isometry3<f64> {
        let m: [f64; 12] = match self {
            ClubsSensor::RealsenseD415 => [
                0.999987510895,
                0.003531992676,
                0.003535969669,
                0.014944465045,
                -0.003538921961,
                0.999991826342,
                0.001955320976,
                -0.000049816138,
                -0.003529034587,
                -0.001967810077,
                0.999991836786,
                0.000086832557,
            ],
            ClubsSensor::RealsenseD435 => [
                0.999987971999,
                -0.002920499407,
                0.003940373090,
                0.015102103489,
                0.002909143123,
                0.999991607682,
                0.002884692807,
                -0.000070988774,
                -0.003948764764,
                -0.002873195001,
                0.999988075933,
                0.000004818064,
            ],
            ClubsSensor::Primesense => [
                0.999971108239,
                -0.004539876914,
                -0.006096901188,
                -0.026408547972,
                0.004537274579,
                0.999989609454,
                -0.000440593333,
                -0.000229340757,
                0.006098838077,
                0.000412917288,
                0.999981316662,
                -0.000355566150,
            ],
        };
        let r = Matrix3::new(m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]);
        let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix(&r));
        Isometry3::from_parts(Translation3::new(m[3], m[7], m[11]), rot)
    }

    /// Distance from the depth imager to its stereo partner (or projector) along camera `+x`, m:
    /// `ir_extrinsics` for the RealSenses (55.1 and 50.0 mm), 75 mm for the PrimeSense projector.
    pub fn baseline_m(self) -> f64 {
        match self {
            ClubsSensor::RealsenseD415 => 0.055080948077,
            ClubsSensor::RealsenseD435 => 0.049984515341,
            ClubsSensor::Primesense => 0.075,
        }
    }
}

/// One sensor folder of a scene and its frames.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SensorFolder {
    /// Sensor name (the folder's name).
    pub sensor: String,
    /// The folder.
    pub dir: PathBuf,
    /// Timestamps of the frames with an RGB image, sorted.
    pub timestamps: Vec<String>,
}

/// A scene folder.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SceneFolder {
    /// Path relative to the listed root (e.g. `box_scenes/box_1`).
    pub name: String,
    /// The folder.
    pub dir: PathBuf,
    /// Its sensors, by name.
    pub sensors: Vec<SensorFolder>,
}

fn read_dir_sorted(dir: &Path) -> Result<Vec<PathBuf>, ClubsError> {
    let rd = std::fs::read_dir(dir).map_err(|source| ClubsError::List {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut v: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
    v.sort();
    Ok(v)
}

/// Timestamps of `<dir>/rgb_images/<ts>_rgb.png`.
fn frames_of(sensor_dir: &Path) -> Result<Vec<String>, ClubsError> {
    let rgb = sensor_dir.join("rgb_images");
    let mut ts: Vec<String> = read_dir_sorted(&rgb)?
        .iter()
        .filter_map(|p| {
            p.file_name()?
                .to_str()?
                .strip_suffix("_rgb.png")
                .map(str::to_string)
        })
        .filter(|t| t.len() == 10 && t.bytes().all(|b| b.is_ascii_digit()))
        .collect();
    ts.sort();
    Ok(ts)
}

/// Lists the scenes under `root` (a CLUBS root, `box_scenes/`, or one scene folder): every folder
/// up to three levels down that holds a sensor folder with `rgb_images/`.
pub fn list_scenes(root: &Path) -> Result<Vec<SceneFolder>, ClubsError> {
    if !root.is_dir() {
        return Err(ClubsError::Missing {
            what: "dataset folder",
            path: root.to_path_buf(),
        });
    }
    let mut out = Vec::new();
    walk(root, root, 0, &mut out)?;
    Ok(out)
}

fn walk(
    root: &Path,
    dir: &Path,
    depth: usize,
    out: &mut Vec<SceneFolder>,
) -> Result<(), ClubsError> {
    let mut sensors = Vec::new();
    let entries = read_dir_sorted(dir)?;
    for p in &entries {
        let Some(name) = p.file_name().and_then(|n| n.to_str()) else {
            continue;
        };
        if SENSOR_NAMES.contains(&name) && p.join("rgb_images").is_dir() {
            sensors.push(SensorFolder {
                sensor: name.to_string(),
                dir: p.clone(),
                timestamps: frames_of(p)?,
            });
        }
    }
    if !sensors.is_empty() {
        let name = dir
            .strip_prefix(root)
            .ok()
            .map(|p| p.display().to_string())
            .filter(|s| !s.is_empty());
        let name = name.unwrap_or_else(|| {
            dir.file_name()
                .map_or(".".into(), |n| n.to_string_lossy().into_owned())
        });
        out.push(SceneFolder {
            name,
            dir: dir.to_path_buf(),
            sensors,
        });
        return Ok(());
    }
    if depth < 3 {
        for p in entries {
            if p.is_dir()
                && !p
                    .file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with('.'))
            {
                walk(root, &p, depth + 1, out)?;
            }
        }
    }
    Ok(())
}

/// Where the camera and depth scale of a frame without `truth.json` come from.
#[derive(Debug, Clone, PartialEq)]
pub enum CalibrationSource {
    /// A folder of CLUBS YAMLs (`<sensor>_device_depth.yaml` or `<sensor>.yaml`).
    Dir(PathBuf),
    /// The calibrations built into [`ClubsSensor`].
    Presets,
}

impl CalibrationSource {
    /// The calibration of `sensor`.
    pub fn calibration(&self, sensor: &str) -> Result<ClubsCalibration, ClubsError> {
        match self {
            CalibrationSource::Presets => ClubsSensor::from_name(sensor)
                .map(ClubsSensor::calibration)
                .ok_or_else(|| ClubsError::UnknownSensor(sensor.to_string())),
            CalibrationSource::Dir(d) => {
                let tried = vec![
                    d.join(format!("{sensor}_device_depth.yaml")),
                    d.join(format!("{sensor}.yaml")),
                ];
                match tried.iter().find(|p| p.is_file()) {
                    Some(p) => Ok(ClubsCalibration::from_yaml_file(p)?),
                    None => Err(ClubsError::NoCalibration {
                        sensor: sensor.to_string(),
                        tried,
                    }),
                }
            }
        }
    }
}

/// The label JSON as written on disk.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LabelFile {
    /// Object name per entry.
    pub labels: Vec<String>,
    /// Polygon per entry, `[[x, y], ...]` in pixels (see the module docs).
    pub poly: Vec<Vec<[f64; 2]>>,
    /// Bounding box per entry, `[x, y, w, h]` in pixels.
    pub bbox: Vec<[f64; 4]>,
}

/// One labelled object of a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Label {
    /// Its name.
    pub name: String,
    /// Its pixels (union of its entries), at the depth image's size.
    pub mask: Mask,
    /// Its polygons, in RGB image pixels.
    pub polygons: Vec<Vec<[f64; 2]>>,
}

/// A loaded frame.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Sensor name.
    pub sensor: String,
    /// Timestamp.
    pub timestamp: String,
    /// Colour image, resized to the depth image's size when it differs (0 × 0 when
    /// [`load_frame_with`] was not asked for it, [`FrameParts::rgb`]).
    pub rgb: RgbImage,
    /// Depth in metres (registered when available).
    pub depth: DepthMap,
    /// Whether `depth` is the registered depth (aligned with `rgb` and the labels): always, as
    /// [`load_frame`] refuses a frame with only unregistered depth.
    pub registered: bool,
    /// The camera of `depth` (and of `rgb` when registered).
    pub camera: Camera,
    /// Metres per depth unit used.
    pub depth_scale_m: f64,
    /// Labelled objects in file order (`None` when the frame has no label file).
    pub labels: Option<Vec<Label>>,
    /// Ground truth of a generated frame.
    pub truth: Option<Truth>,
    /// Paths of the files read: rgb, depth, labels, truth.
    pub paths: FramePaths,
}

/// The files of a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FramePaths {
    /// `rgb_images/<ts>_rgb.png`.
    pub rgb: PathBuf,
    /// `registered_depth_images/<ts>_registered_depth.png`.
    pub registered_depth: PathBuf,
    /// `depth_images/<ts>_depth.png`.
    pub depth: PathBuf,
    /// `labels/rgb_images/<ts>_rgb_label_<sensor>.json`.
    pub labels: PathBuf,
    /// `truth/<ts>_truth.json`.
    pub truth: PathBuf,
    /// `truth/<ts>_instances.png`.
    pub instances: PathBuf,
    /// `truth/<ts>_depth_exact.png`.
    pub depth_exact: PathBuf,
}

impl FramePaths {
    /// The paths of frame `ts` in sensor folder `dir` of sensor `sensor`.
    pub fn new(dir: &Path, sensor: &str, ts: &str) -> Self {
        Self {
            rgb: dir.join("rgb_images").join(format!("{ts}_rgb.png")),
            registered_depth: dir
                .join("registered_depth_images")
                .join(format!("{ts}_registered_depth.png")),
            depth: dir.join("depth_images").join(format!("{ts}_depth.png")),
            labels: dir
                .join("labels")
                .join("rgb_images")
                .join(format!("{ts}_rgb_label_{sensor}.json")),
            truth: dir.join("truth").join(format!("{ts}_truth.json")),
            instances: dir.join("truth").join(format!("{ts}_instances.png")),
            depth_exact: dir.join("truth").join(format!("{ts}_depth_exact.png")),
        }
    }
}

/// Reads a generated frame's truth JSON.
pub fn load_truth(path: &Path) -> Result<Truth, ClubsError> {
    let text = std::fs::read_to_string(path).map_err(|_| ClubsError::Missing {
        what: "truth JSON",
        path: path.to_path_buf(),
    })?;
    serde_json::from_str(&text).map_err(|e| ClubsError::Json {
        what: "truth JSON",
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Reads a label JSON and checks its three lists agree.
pub fn load_label_file(path: &Path) -> Result<LabelFile, ClubsError> {
    let text = std::fs::read_to_string(path).map_err(|_| ClubsError::Missing {
        what: "label JSON",
        path: path.to_path_buf(),
    })?;
    let bad = |message: String| ClubsError::Json {
        what: "label JSON",
        path: path.to_path_buf(),
        message,
    };
    let f: LabelFile = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
    if f.poly.len() != f.labels.len() || f.bbox.len() != f.labels.len() {
        return Err(bad(format!(
            "{} labels, {} polygons, {} boxes: they must match",
            f.labels.len(),
            f.poly.len(),
            f.bbox.len()
        )));
    }
    for (i, p) in f.poly.iter().enumerate() {
        if p.len() < 3 || p.iter().flatten().any(|c| !c.is_finite()) {
            return Err(bad(format!(
                "polygon {i} ({}) has {} vertices or a non-finite coordinate",
                f.labels[i],
                p.len()
            )));
        }
    }
    Ok(f)
}

/// Loads frame `ts` of the sensor folder `dir` (named after its sensor). The camera and depth
/// scale come from the frame's `truth.json` when there is one, else from `calib`.
///
/// ```
/// use girth::io::clubs::{CalibrationSource, load_frame};
/// let dir = std::path::Path::new("datasets/clubs-style/sample/box_scenes/box_2/realsense_d415");
/// let f = load_frame(dir, "1559562611", &CalibrationSource::Presets).unwrap();
/// assert_eq!(f.depth.dimensions(), (1280, 720));
/// assert!(f.labels.unwrap().iter().any(|l| l.name == "wine_bottle_2"));
/// assert!(load_frame(dir, "0000000000", &CalibrationSource::Presets).is_err());
/// ```
pub fn load_frame(dir: &Path, ts: &str, calib: &CalibrationSource) -> Result<Frame, ClubsError> {
    load_frame_with(dir, ts, calib, FrameParts::default())
}

/// What [`load_frame_with`] decodes besides the depth, the camera, the labels and the truth.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameParts {
    /// The colour image (default true). Without it only the file's header is read (its size is
    /// checked against the depth's all the same) and [`Frame::rgb`] is 0 × 0: a caller that
    /// plans on a label or a mask and draws nothing has no use for the pixels, whose decoding
    /// was a fifth of a one-object `girth grasp` process.
    pub rgb: bool,
}

impl Default for FrameParts {
    fn default() -> Self {
        Self { rgb: true }
    }
}

/// [`load_frame`], decoding only the `parts` asked for.
pub fn load_frame_with(
    dir: &Path,
    ts: &str,
    calib: &CalibrationSource,
    parts: FrameParts,
) -> Result<Frame, ClubsError> {
    let sensor = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let paths = FramePaths::new(dir, &sensor, ts);
    if !paths.rgb.exists() && !paths.registered_depth.exists() && !paths.depth.exists() {
        // No file of the frame at all: a wrong timestamp or folder. Say which frames there are
        // rather than which file is missing.
        let mut found: Vec<String> = std::fs::read_dir(dir.join("rgb_images"))
            .map(|rd| {
                rd.filter_map(|e| e.ok())
                    .filter_map(|e| {
                        e.file_name()
                            .to_str()?
                            .strip_suffix("_rgb.png")
                            .map(str::to_string)
                    })
                    .collect()
            })
            .unwrap_or_default();
        found.sort();
        return Err(ClubsError::NoFrame {
            ts: ts.to_string(),
            dir: dir.to_path_buf(),
            found,
        });
    }
    let truth = if paths.truth.exists() {
        Some(load_truth(&paths.truth)?)
    } else {
        None
    };
    let (rgb_cam, depth_cam, scale) = match &truth {
        Some(t) => {
            let c = t.camera.to_camera()?;
            (c, c, t.depth_scale_m)
        }
        None => {
            let c = calib.calibration(&sensor)?;
            (c.rgb, c.depth, c.depth_scale_m)
        }
    };
    let (depth_path, registered) = if paths.registered_depth.exists() {
        (&paths.registered_depth, true)
    } else if paths.depth.exists() {
        // The unregistered depth is not aligned with the RGB image, its labels or prompts given
        // on it: using it as if it were gave wrong answers with exit 0.
        return Err(ClubsError::Unregistered {
            registered: paths.registered_depth.clone(),
            raw: paths.depth.clone(),
        });
    } else {
        return Err(ClubsError::Missing {
            what: "registered depth image",
            path: paths.registered_depth.clone(),
        });
    };
    let depth = load_depth_png(depth_path, scale)?;
    let (dw, dh) = depth.dimensions();
    let rgb_full = if parts.rgb {
        Some(load_rgb(&paths.rgb)?)
    } else {
        None
    };
    let (rw, rh) = match &rgb_full {
        Some(img) => img.dimensions(),
        None => crate::io::image::image_size(&paths.rgb)?,
    };
    let size_err = |p: &Path, w, h| ClubsError::Size {
        path: p.to_path_buf(),
        w,
        h,
        other: depth_path.display().to_string(),
        ow: dw,
        oh: dh,
    };
    // The RGB image may be larger than the depth (1920×1080 vs 1280×720): same aspect only.
    if (u64::from(rw) * u64::from(dh)).abs_diff(u64::from(rh) * u64::from(dw))
        > u64::from(dw.max(dh))
    {
        return Err(size_err(&paths.rgb, rw, rh));
    }
    let rgb = match rgb_full {
        None => RgbImage::new(0, 0),
        Some(full) if (rw, rh) == (dw, dh) => full,
        Some(full) => image::imageops::resize(&full, dw, dh, image::imageops::FilterType::Triangle),
    };
    let camera = if registered {
        rgb_cam.for_image_size(dw, dh)?
    } else {
        depth_cam.for_image_size(dw, dh)?
    };
    let labels = if paths.labels.exists() {
        let f = load_label_file(&paths.labels)?;
        let s = f64::from(dw) / f64::from(rw);
        let mut by_name: BTreeMap<String, usize> = BTreeMap::new();
        let mut out: Vec<Label> = Vec::new();
        for (i, (name, poly)) in f.labels.iter().zip(&f.poly).enumerate() {
            let (x0, x1, y0, y1) = poly.iter().fold(
                (
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                ),
                |b, p| (b.0.min(p[0]), b.1.max(p[0]), b.2.min(p[1]), b.3.max(p[1])),
            );
            if x1 <= 0.0 || y1 <= 0.0 || x0 >= f64::from(rw) || y0 >= f64::from(rh) {
                return Err(ClubsError::Json {
                    what: "label file",
                    path: paths.labels.clone(),
                    message: format!(
                        "label `{name}` (polygon {i}) lies off the {rw}×{rh} px RGB image: x \
                         {x0}–{x1}, y {y0}–{y1}"
                    ),
                });
            }
            let scaled: Vec<[f64; 2]> = poly.iter().map(|p| [p[0] * s, p[1] * s]).collect();
            let m = rasterize(&[scaled], dw, dh);
            // A name's first polygon is its mask as rasterized (the union with an empty mask);
            // only a further one is merged in. A whole-image copy per label was most of the
            // memory a one-object `girth grasp` touched.
            match by_name.get(name) {
                Some(&i) => {
                    for (o, p) in out[i].mask.pixels_mut().zip(m.pixels()) {
                        o.0[0] |= p.0[0];
                    }
                    out[i].polygons.push(poly.clone());
                }
                None => {
                    by_name.insert(name.clone(), out.len());
                    out.push(Label {
                        name: name.clone(),
                        mask: m,
                        polygons: vec![poly.clone()],
                    });
                }
            }
        }
        Some(out)
    } else {
        None
    };
    if let Some(t) = &truth
        && (t.camera.width, t.camera.height) != (dw, dh)
    {
        return Err(ClubsError::Size {
            path: paths.truth.clone(),
            w: t.camera.width,
            h: t.camera.height,
            other: depth_path.display().to_string(),
            ow: dw,
            oh: dh,
        });
    }
    Ok(Frame {
        sensor,
        timestamp: ts.to_string(),
        rgb,
        depth,
        registered,
        camera,
        depth_scale_m: scale,
        labels,
        truth,
        paths,
    })
}

/// Loads a generated frame's 16-bit instance image (0 = background), checking its size.
pub fn load_instances(
    path: &Path,
    width: u32,
    height: u32,
) -> Result<image::ImageBuffer<Luma<u16>, Vec<u16>>, ClubsError> {
    if !path.exists() {
        return Err(ClubsError::Missing {
            what: "instance image",
            path: path.to_path_buf(),
        });
    }
    let img = image::open(path).map_err(|e| IoError::Read {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let img = match img {
        image::DynamicImage::ImageLuma16(i) => i,
        other => {
            return Err(IoError::WrongKind {
                path: path.to_path_buf(),
                expected: "a 16-bit instance PNG",
                found: format!("{:?}", other.color()),
            }
            .into());
        }
    };
    if img.dimensions() != (width, height) {
        return Err(ClubsError::Size {
            path: path.to_path_buf(),
            w: img.width(),
            h: img.height(),
            other: "the frame".into(),
            ow: width,
            oh: height,
        });
    }
    Ok(img)
}

/// The mask (0/255) of instance `id` in a 16-bit instance image.
pub fn instance_mask(instances: &image::ImageBuffer<Luma<u16>, Vec<u16>>, id: u16) -> Mask {
    GrayImage::from_fn(instances.width(), instances.height(), |x, y| {
        Luma([if instances.get_pixel(x, y).0[0] == id {
            255
        } else {
            0
        }])
    })
}

impl Frame {
    /// The label named `name`, if the frame has labels and one of that name.
    pub fn label(&self, name: &str) -> Option<&Label> {
        self.labels.as_ref()?.iter().find(|l| l.name == name)
    }
}

/// Rasterises label polygons, whose coordinates have their origin at the top-left *corner* of the
/// image (CLUBS label files): pixel `(i, j)` is in when its centre `(i+½, j+½)` is inside one
/// polygon by the even–odd rule; several polygons are unioned. Returns 0/255. This is
/// [`crate::draw::fill_polygons`] (girth's one fill) after shifting the polygons by −½.
pub fn rasterize(polys: &[Vec<[f64; 2]>], width: u32, height: u32) -> Mask {
    let centred: Vec<Vec<[f64; 2]>> = polys
        .iter()
        .map(|p| p.iter().map(|q| [q[0] - 0.5, q[1] - 0.5]).collect())
        .collect();
    let refs: Vec<&[[f64; 2]]> = centred.iter().map(Vec::as_slice).collect();
    crate::draw::fill_polygons(&refs, 0, 0, width, height)
}

/// The exact pixel boundary of a mask (non-zero = in) as one polygon per 8-connected piece, each
/// piece's holes joined to its outline by zero-width slits (see the module docs), with the piece's
/// bounding box `[x, y, w, h]`. Pieces are ordered by their first pixel in row-major order.
pub fn mask_polygons(mask: &Mask) -> Vec<(Vec<[f64; 2]>, [f64; 4])> {
    let (w, h) = mask.dimensions();
    // Labelled with a one-pixel frame of background: imageproc 0.27's `connected_components`
    // panics (union_find.rs:38) on a 1 × 1 image holding one set pixel (the mask of an object
    // with one visible pixel). Pixel (x, y) of the mask is pixel (x + 1, y + 1) of `cc`.
    let framed = GrayImage::from_fn(w + 2, h + 2, |x, y| {
        let inner = x >= 1 && y >= 1 && x <= w && y <= h;
        Luma([if inner && mask.get_pixel(x - 1, y - 1).0[0] > 0 {
            255
        } else {
            0
        }])
    });
    let cc = imageproc::region_labelling::connected_components(
        &framed,
        imageproc::region_labelling::Connectivity::Eight,
        Luma([0u8]),
    );
    let n = cc.pixels().map(|p| p.0[0]).max().unwrap_or(0) as usize;
    let mut out = Vec::with_capacity(n);
    for label in 1..=n as u32 {
        let inside = |x: i64, y: i64| {
            x >= 0
                && y >= 0
                && x < i64::from(w)
                && y < i64::from(h)
                && cc.get_pixel(x as u32 + 1, y as u32 + 1).0[0] == label
        };
        let (mut x0, mut y0, mut x1, mut y1) = (i64::MAX, i64::MAX, i64::MIN, i64::MIN);
        // Directed boundary edges between corners, inside on the right (clockwise on screen).
        let mut next: BTreeMap<(i64, i64), Vec<(i64, i64)>> = BTreeMap::new();
        for y in 0..i64::from(h) {
            for x in 0..i64::from(w) {
                if !inside(x, y) {
                    continue;
                }
                (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
                if !inside(x, y - 1) {
                    next.entry((x, y)).or_default().push((x + 1, y));
                }
                if !inside(x + 1, y) {
                    next.entry((x + 1, y)).or_default().push((x + 1, y + 1));
                }
                if !inside(x, y + 1) {
                    next.entry((x + 1, y + 1)).or_default().push((x, y + 1));
                }
                if !inside(x - 1, y) {
                    next.entry((x, y + 1)).or_default().push((x, y));
                }
            }
        }
        let mut loops: Vec<Vec<(i64, i64)>> = Vec::new();
        while let Some((&start, _)) = next.iter().find(|(_, v)| !v.is_empty()) {
            let mut lp = vec![start];
            let mut cur = start;
            loop {
                let outs = next
                    .get_mut(&cur)
                    .expect("every boundary corner has an edge out");
                let nxt = outs.pop().expect("boundary loops close");
                if nxt == start {
                    break;
                }
                lp.push(nxt);
                cur = nxt;
            }
            loops.push(simplify(&lp));
        }
        // One polygon: the first loop, then each further loop reached by a slit from the first
        // loop's first vertex and back. A slit runs along pixel edges (horizontal, then
        // vertical), never diagonally: a diagonal one can cross a scanline exactly at a pixel
        // centre, and the fill's closed spans then fill that pixel even outside the object
        // (seed 9000's box_2 can_1 rasterised to 249 pixels against its 247). Along pixel edges
        // every crossing lies half-way between centres, so the slit's two passes cancel exactly.
        let mut poly: Vec<[f64; 2]> = Vec::new();
        let anchor = loops[0][0];
        for (k, lp) in loops.iter().enumerate() {
            let bend = [lp[0].0 as f64, anchor.1 as f64];
            if k > 0 {
                poly.push(bend);
            }
            poly.extend(lp.iter().map(|&(x, y)| [x as f64, y as f64]));
            if k > 0 {
                poly.push([lp[0].0 as f64, lp[0].1 as f64]);
                poly.push(bend);
                poly.push([anchor.0 as f64, anchor.1 as f64]);
            } else if loops.len() > 1 {
                poly.push([anchor.0 as f64, anchor.1 as f64]);
            }
        }
        out.push((
            poly,
            [
                x0 as f64,
                y0 as f64,
                (x1 - x0 + 1) as f64,
                (y1 - y0 + 1) as f64,
            ],
        ));
    }
    out
}

/// Drops vertices where the boundary goes straight on.
fn simplify(lp: &[(i64, i64)]) -> Vec<(i64, i64)> {
    let n = lp.len();
    let keep: Vec<(i64, i64)> = (0..n)
        .filter(|&i| {
            let (a, b, c) = (lp[(i + n - 1) % n], lp[i], lp[(i + 1) % n]);
            (b.0 - a.0) * (c.1 - b.1) - (b.1 - a.1) * (c.0 - b.0) != 0
        })
        .map(|i| lp[i])
        .collect();
    if keep.len() >= 3 { keep } else { lp.to_vec() }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn iou(a: &Mask, b: &Mask) -> f64 {
        let (mut i, mut u) = (0usize, 0usize);
        for (p, q) in a.pixels().zip(b.pixels()) {
            let (x, y) = (p.0[0] > 0, q.0[0] > 0);
            i += usize::from(x && y);
            u += usize::from(x || y);
        }
        i as f64 / u.max(1) as f64
    }

    #[test]
    fn polygons_rasterise_back_exactly_with_holes_and_pieces() {
        // A ring (hole), a diagonal pinch, and a separate piece.
        let mut m = GrayImage::new(30, 20);
        for y in 2..12 {
            for x in 2..12 {
                let hole = (5..8).contains(&x) && (5..8).contains(&y);
                if !hole {
                    m.put_pixel(x, y, Luma([255]));
                }
            }
        }
        m.put_pixel(12, 12, Luma([255])); // touches the ring diagonally
        for y in 3..9 {
            for x in 20..27 {
                m.put_pixel(x, y, Luma([255]));
            }
        }
        let polys = mask_polygons(&m);
        assert_eq!(
            polys.len(),
            2,
            "ring+pinch is one 8-connected piece, plus the separate block"
        );
        let back = rasterize(
            &polys.iter().map(|p| p.0.clone()).collect::<Vec<_>>(),
            30,
            20,
        );
        assert_eq!(iou(&m, &back), 1.0);
        assert_eq!(polys[1].1, [20.0, 3.0, 7.0, 6.0]);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(300))]
        /// Random masks (pieces, holes, islands in holes, diagonal pinches) rasterise back from
        /// their traced polygons exactly. Regression: seed 9000's box_2 can_1 (a straight slit
        /// from the outline to a hole crossed a pixel centre outside the object, filling it).
        #[test]
        fn traced_polygons_rasterise_back_exactly(
            w in 1u32..24, h in 1u32..24, bits in proptest::collection::vec(0u8..4, 576)
        ) {
            let m = GrayImage::from_fn(w, h, |x, y| {
                Luma([if bits[(y * 24 + x) as usize] == 0 { 0 } else { 255 }])
            });
            let polys: Vec<Vec<[f64; 2]>> = mask_polygons(&m).into_iter().map(|p| p.0).collect();
            let back = rasterize(&polys, w, h);
            let diff = m.pixels().zip(back.pixels()).filter(|(a, b)| (a.0[0] > 0) != (b.0[0] > 0)).count();
            proptest::prop_assert_eq!(diff, 0);
        }
    }

    /// A label split over two polygons is one mask, their union, and a label of one polygon is
    /// that polygon's pixels (rectangles traced around whole pixels, whose pixels are known);
    /// a frame read without its colour image has the same depth, camera and labels, a 0 × 0
    /// colour image, and is refused all the same when the colour image's size does not fit the
    /// depth's.
    #[test]
    fn labels_merge_by_name_and_the_colour_image_may_be_left_unread() {
        let sample = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("datasets/clubs-style/sample/box_scenes/box_2/realsense_d415");
        let ts = "1559562611";
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("realsense_d415");
        for sub in ["rgb_images", "registered_depth_images", "labels/rgb_images"] {
            std::fs::create_dir_all(dir.join(sub)).unwrap();
        }
        for f in [
            format!("rgb_images/{ts}_rgb.png"),
            format!("registered_depth_images/{ts}_registered_depth.png"),
        ] {
            std::fs::copy(sample.join(&f), dir.join(&f)).unwrap();
        }
        // Pixels [x0, x1) × [y0, y1) of each rectangle.
        let rects = [
            ("split", [100, 200, 140, 230]),
            ("whole", [600, 300, 650, 420]),
            ("split", [900, 500, 910, 560]),
        ];
        let rect = |[x0, y0, x1, y1]: [i32; 4]| {
            let c = |x: i32, y: i32| [f64::from(x), f64::from(y)];
            vec![c(x0, y0), c(x1, y0), c(x1, y1), c(x0, y1)]
        };
        let labels = serde_json::json!({
            "labels": rects.iter().map(|r| r.0).collect::<Vec<_>>(),
            "poly": rects.iter().map(|r| rect(r.1)).collect::<Vec<_>>(),
            "bbox": rects.iter().map(|r| {
                let [x0, y0, x1, y1] = r.1;
                [x0, y0, x1 - x0, y1 - y0]
            }).collect::<Vec<_>>(),
        });
        let label_path = dir.join(format!(
            "labels/rgb_images/{ts}_rgb_label_realsense_d415.json"
        ));
        std::fs::write(&label_path, labels.to_string()).unwrap();
        let calib = CalibrationSource::Presets;
        let full = load_frame(&dir, ts, &calib).unwrap();
        let bare = load_frame_with(&dir, ts, &calib, FrameParts { rgb: false }).unwrap();
        let got = full.labels.as_ref().unwrap();
        assert_eq!(
            got.iter().map(|l| l.name.as_str()).collect::<Vec<_>>(),
            ["split", "whole"]
        );
        assert_eq!(got[0].polygons.len(), 2);
        let inside = |r: [i32; 4], x: u32, y: u32| {
            let (x, y) = (x as i32, y as i32);
            (r[0]..r[2]).contains(&x) && (r[1]..r[3]).contains(&y)
        };
        for (x, y, p) in got[0].mask.enumerate_pixels() {
            let want = inside(rects[0].1, x, y) || inside(rects[2].1, x, y);
            assert_eq!(p.0[0] > 0, want, "split at {x} {y}");
        }
        for (x, y, p) in got[1].mask.enumerate_pixels() {
            assert_eq!(p.0[0] > 0, inside(rects[1].1, x, y), "whole at {x} {y}");
        }
        assert_eq!(full.rgb.dimensions(), full.depth.dimensions());
        assert_eq!(bare.rgb.dimensions(), (0, 0));
        assert_eq!(bare.camera, full.camera);
        assert_eq!(bare.labels, full.labels);
        assert!(
            bare.depth
                .as_slice()
                .iter()
                .zip(full.depth.as_slice())
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
        // A colour image of another shape than the depth's.
        RgbImage::new(64, 64)
            .save(dir.join(format!("rgb_images/{ts}_rgb.png")))
            .unwrap();
        for parts in [FrameParts { rgb: true }, FrameParts { rgb: false }] {
            let e = load_frame_with(&dir, ts, &calib, parts).unwrap_err();
            assert!(matches!(e, ClubsError::Size { w: 64, h: 64, .. }), "{e}");
        }
    }

    #[test]
    fn presets_equal_the_real_yamls() {
        let Some(shared) = crate::testing::shared_dir() else {
            return;
        };
        let dir = CalibrationSource::Dir(shared.join("clubs"));
        for s in [
            ClubsSensor::RealsenseD415,
            ClubsSensor::RealsenseD435,
            ClubsSensor::Primesense,
        ] {
            let y = dir.calibration(s.name()).unwrap();
            let p = s.calibration();
            assert_eq!(y.rgb, p.rgb, "{s:?}");
            assert_eq!(y.depth, p.depth, "{s:?}");
            assert!((y.depth_scale_m - p.depth_scale_m).abs() < 1e-15);
        }
    }
}
