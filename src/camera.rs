//! Pinhole cameras with Brown–Conrady distortion.
//!
//! Conventions (OpenCV's): the camera frame has x right, y down, z forward, in metres; pixel
//! coordinates `(u, v)` have their origin at the *centre* of the top-left pixel, so pixel `(i, j)`
//! (column `i`, row `j`) covers `[i − ½, i + ½] × [j − ½, j + ½]`.
//!
//! A 3D point `X = (x, y, z)` projects as
//!
//! ```text
//! (a, b)   = (x / z, y / z)                                   normalised, undistorted
//! r²       = a² + b²
//! radial   = 1 + k1 r² + k2 r⁴ + k3 r⁶
//! a_d      = a · radial + 2 p1 a b + p2 (r² + 2 a²)
//! b_d      = b · radial + p1 (r² + 2 b²) + 2 p2 a b
//! (u, v)   = (fx a_d + cx, fy b_d + cy)
//! ```
//!
//! [`Camera::undistort_normalized`] inverts the distortion with Newton's method (the reference
//! implementation of *Measure Anything* evaluates the forward polynomial instead, which is wrong by
//! the size of the distortion itself), and [`Camera::back_project`] lifts a pixel with a depth to a
//! 3D point. Depth is the `z` coordinate, as RGB-D sensors report it, not the range along the ray.

use std::path::{Path, PathBuf};

use nalgebra::{Point2, Point3, Unit, Vector3};
use serde::{Deserialize, Serialize};

/// Errors from reading or validating a camera.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CameraError {
    /// The file could not be read.
    #[error("cannot read camera file {path}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is not valid JSON or YAML of the expected shape.
    #[error("cannot parse camera file {path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What the parser said.
        message: String,
    },
    /// A field has a value no camera can have.
    #[error("invalid camera{}: {field} = {} ({why})", .path.as_ref().map(|p| format!(" in {}", p.display())).unwrap_or_default(), num(*.value))]
    Invalid {
        /// The file, when the camera came from one.
        path: Option<PathBuf>,
        /// The field at fault.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What it should be.
        why: &'static str,
    },
    /// Intrinsics that are numbers but no real camera's for the image they are used on.
    #[error("implausible camera for a {width}×{height} px image: {field} = {} ({why})", num(*.value))]
    Implausible {
        /// The field at fault.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The image width, px.
        width: u32,
        /// The image height, px.
        height: u32,
        /// The bound it breaks.
        why: String,
    },
    /// The camera's stated size and an image's size disagree in a way scaling cannot fix.
    #[error(
        "camera is {cam_w}×{cam_h} px but the image is {img_w}×{img_h} px (aspect ratios differ, so the intrinsics cannot be rescaled)"
    )]
    SizeMismatch {
        /// Camera width.
        cam_w: u32,
        /// Camera height.
        cam_h: u32,
        /// Image width.
        img_w: u32,
        /// Image height.
        img_h: u32,
    },
}

/// Brown–Conrady distortion coefficients in OpenCV's order `[k1, k2, p1, p2, k3]`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Distortion {
    /// Radial coefficient of r².
    pub k1: f64,
    /// Radial coefficient of r⁴.
    pub k2: f64,
    /// First tangential coefficient.
    pub p1: f64,
    /// Second tangential coefficient.
    pub p2: f64,
    /// Radial coefficient of r⁶.
    pub k3: f64,
}

impl Distortion {
    /// From OpenCV's order `[k1, k2, p1, p2, k3]`.
    pub fn from_array(d: [f64; 5]) -> Self {
        Self {
            k1: d[0],
            k2: d[1],
            p1: d[2],
            p2: d[3],
            k3: d[4],
        }
    }

    /// In OpenCV's order `[k1, k2, p1, p2, k3]`.
    pub fn to_array(self) -> [f64; 5] {
        [self.k1, self.k2, self.p1, self.p2, self.k3]
    }

    /// True when every coefficient is zero.
    pub fn is_zero(&self) -> bool {
        self.to_array().iter().all(|&c| c == 0.0)
    }

    /// Applies the distortion to a normalised image point `(a, b)`.
    pub fn apply(&self, a: f64, b: f64) -> (f64, f64) {
        let r2 = a * a + b * b;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        (
            a * radial + 2.0 * self.p1 * a * b + self.p2 * (r2 + 2.0 * a * a),
            b * radial + self.p1 * (r2 + 2.0 * b * b) + 2.0 * self.p2 * a * b,
        )
    }

    /// Jacobian of [`Distortion::apply`] at `(a, b)`, row-major `[[∂a_d/∂a, ∂a_d/∂b], [∂b_d/∂a, ∂b_d/∂b]]`.
    fn jacobian(&self, a: f64, b: f64) -> [[f64; 2]; 2] {
        let r2 = a * a + b * b;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        // d(radial)/d(r²)
        let dradial = self.k1 + r2 * (2.0 * self.k2 + 3.0 * r2 * self.k3);
        let (dr_da, dr_db) = (2.0 * a * dradial, 2.0 * b * dradial);
        [
            [
                radial + a * dr_da + 2.0 * self.p1 * b + 6.0 * self.p2 * a,
                a * dr_db + 2.0 * self.p1 * a + 2.0 * self.p2 * b,
            ],
            [
                b * dr_da + 2.0 * self.p1 * a + 2.0 * self.p2 * b,
                radial + b * dr_db + 6.0 * self.p1 * b + 2.0 * self.p2 * a,
            ],
        ]
    }
}

/// A pinhole camera with Brown–Conrady distortion, in pixels.
///
/// Deserialising one (from any serde format) goes through [`Camera::validated`], as building one
/// in code does.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "CameraFields")]
pub struct Camera {
    /// Focal length along x, px (`K[0][0]`).
    pub fx: f64,
    /// Focal length along y, px (`K[1][1]`).
    pub fy: f64,
    /// Principal point x, px (`K[0][2]`).
    pub cx: f64,
    /// Principal point y, px (`K[1][2]`).
    pub cy: f64,
    /// Image width the intrinsics belong to, px, when known.
    pub width: Option<u32>,
    /// Image height the intrinsics belong to, px, when known.
    pub height: Option<u32>,
    /// Lens distortion.
    pub dist: Distortion,
}

/// A [`Camera`]'s fields as read, before validation.
#[derive(Deserialize)]
struct CameraFields {
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    width: Option<u32>,
    height: Option<u32>,
    dist: Distortion,
}

impl TryFrom<CameraFields> for Camera {
    type Error = CameraError;

    fn try_from(c: CameraFields) -> Result<Self, CameraError> {
        Camera {
            fx: c.fx,
            fy: c.fy,
            cx: c.cx,
            cy: c.cy,
            width: c.width,
            height: c.height,
            dist: c.dist,
        }
        .validated(None)
    }
}

/// A number as a person reads it: `1e300` rather than 301 digits, `0.5` as `0.5`.
fn num(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e7).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// When a JSON parse failed at `line`/`column` (1-based, serde_json's) on a `NaN`, `Infinity` or
/// `inf` token, says which field holds it and that JSON has no such numbers.
pub fn json_non_number_hint(text: &str, line: usize, column: usize) -> Option<String> {
    let start: usize = text
        .split_inclusive('\n')
        .take(line.saturating_sub(1))
        .map(str::len)
        .sum();
    let at = (start + column.saturating_sub(1)).min(text.len());
    // serde_json reports the column of the token's first character, or one past it.
    let from = text[..at].rfind([':', ',', '['])? + 1;
    let token: String = text[from..]
        .trim_start()
        .chars()
        .take_while(|c| c.is_ascii_alphanumeric() || *c == '-' || *c == '+' || *c == '.')
        .collect();
    let t = token.trim_start_matches(['-', '+']).to_ascii_lowercase();
    if !(t.starts_with("nan") || t.starts_with("inf")) {
        return None;
    }
    let before = &text[..from];
    let field = before
        .rfind("\":")
        .or_else(|| before.rfind("\" :"))
        .and_then(|end| before[..end].rfind('"').map(|b| &before[b + 1..end]))
        .unwrap_or("a value");
    Some(format!(
        "`{field}` is {token}: JSON has no NaN or Infinity; give a finite number"
    ))
}

/// [`Camera::check_plausible`]: focal lengths lie within this factor of the image's larger side.
pub const FOCAL_FACTOR: f64 = 20.0;

/// [`Camera::check_plausible`]: the largest pixel aspect ratio `fx / fy` (or `fy / fx`).
pub const MAX_ASPECT: f64 = 1.25;

/// Pixel tolerance of [`Camera::undistort_pixel`]: the undistorted point re-distorts to within this.
pub const UNDISTORT_TOLERANCE_PX: f64 = 1e-6;

impl Camera {
    /// An ideal pinhole camera (no distortion) after validating the focal lengths.
    pub fn pinhole(fx: f64, fy: f64, cx: f64, cy: f64) -> Result<Self, CameraError> {
        Self {
            fx,
            fy,
            cx,
            cy,
            width: None,
            height: None,
            dist: Distortion::default(),
        }
        .validated(None)
    }

    /// The same camera with a known image size.
    #[must_use]
    pub fn with_size(mut self, width: u32, height: u32) -> Self {
        self.width = Some(width);
        self.height = Some(height);
        self
    }

    /// The same camera with distortion coefficients.
    #[must_use]
    pub fn with_distortion(mut self, dist: Distortion) -> Self {
        self.dist = dist;
        self
    }

    /// Checks that the intrinsics can describe a camera: finite, `fx > 0`, `fy > 0`, and a
    /// stated `width`/`height` of at least 1 px; with a stated size, also
    /// [`Camera::check_plausible`] for it.
    pub fn validated(self, path: Option<&Path>) -> Result<Self, CameraError> {
        let bad = |field, value, why| CameraError::Invalid {
            path: path.map(Path::to_path_buf),
            field,
            value,
            why,
        };
        for (field, value) in [("fx", self.fx), ("fy", self.fy)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(bad(field, value, "focal lengths must be finite and > 0"));
            }
        }
        for (field, value) in [("cx", self.cx), ("cy", self.cy)] {
            if !value.is_finite() {
                return Err(bad(field, value, "must be finite"));
            }
        }
        for (field, value) in [("width", self.width), ("height", self.height)] {
            if value == Some(0) {
                return Err(bad(field, 0.0, "an image size must be at least 1 px"));
            }
        }
        let names = [
            "dist[0] (k1)",
            "dist[1] (k2)",
            "dist[2] (p1)",
            "dist[3] (p2)",
            "dist[4] (k3)",
        ];
        for (field, value) in names.into_iter().zip(self.dist.to_array()) {
            if !value.is_finite() {
                return Err(bad(field, value, "must be finite"));
            }
        }
        if let (Some(w), Some(h)) = (self.width, self.height) {
            self.check_plausible(w, h).map_err(|e| match (e, path) {
                (
                    CameraError::Implausible {
                        field,
                        value,
                        width,
                        height,
                        why,
                    },
                    Some(p),
                ) => CameraError::Implausible {
                    field,
                    value,
                    width,
                    height,
                    why: format!("{why}; in {}", p.display()),
                },
                (e, _) => e,
            })?;
        }
        Ok(self)
    }

    /// Checks that the (valid) intrinsics are a plausible camera for a `width × height` px image:
    ///
    /// - focal lengths within a factor [`FOCAL_FACTOR`] (20) of the image's larger side `L`:
    ///   `L / 20 ≤ fx, fy ≤ 20 L`, a field of view across that side between 2.9° and 169°;
    /// - pixel aspect ratio near 1: `fx / fy` within `[1 / MAX_ASPECT, MAX_ASPECT]` (1.25; real
    ///   sensors are within 1 %);
    /// - the principal point inside the image: `−½ ≤ cx ≤ width − ½`, `−½ ≤ cy ≤ height − ½`.
    ///
    /// Anything else makes nonsense cheap to compute and expensive to run into (a camera with
    /// fx 0.5 and fy 5·10⁵ gave seven 7.7 nm "grasps" after 5–10 s; fx 10³⁰⁰ measured 0.0 mm).
    ///
    /// ```
    /// use girth::camera::Camera;
    /// let d415 = Camera::pinhole(1374.0, 1373.0, 959.5, 539.5).unwrap();
    /// assert!(d415.check_plausible(1920, 1080).is_ok());
    /// let odd = Camera::pinhole(0.5, 5e5, 320.0, 240.0).unwrap();
    /// assert!(odd.check_plausible(640, 480).unwrap_err().to_string().contains("fx = 0.5"));
    /// ```
    pub fn check_plausible(&self, width: u32, height: u32) -> Result<(), CameraError> {
        let bad = |field, value, why: String| CameraError::Implausible {
            field,
            value,
            width,
            height,
            why,
        };
        let side = f64::from(width.max(height).max(1));
        for (field, value) in [("fx", self.fx), ("fy", self.fy)] {
            if !(value.is_finite() && value >= side / FOCAL_FACTOR && value <= side * FOCAL_FACTOR)
            {
                return Err(bad(
                    field,
                    value,
                    format!(
                        "focal lengths must lie within a factor {FOCAL_FACTOR} of the image's larger side, {:.1}–{:.0} px",
                        side / FOCAL_FACTOR,
                        side * FOCAL_FACTOR
                    ),
                ));
            }
        }
        let aspect = self.fx / self.fy;
        if !(1.0 / MAX_ASPECT..=MAX_ASPECT).contains(&aspect) {
            return Err(bad(
                "fx / fy",
                aspect,
                format!(
                    "the pixel aspect ratio must be near 1, within {:.2}–{MAX_ASPECT} (fx = {}, fy = {})",
                    1.0 / MAX_ASPECT,
                    self.fx,
                    self.fy
                ),
            ));
        }
        for (field, value, n) in [("cx", self.cx, width), ("cy", self.cy, height)] {
            if !(value >= -0.5 && value <= f64::from(n) - 0.5) {
                return Err(bad(
                    field,
                    value,
                    format!(
                        "the principal point must lie inside the image, −0.5–{} px",
                        f64::from(n) - 0.5
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The camera for an image of `width × height` px: the intrinsics unchanged when the size
    /// matches (or is unknown), scaled by `width / self.width` when the aspect ratio agrees
    /// (a 1920×1080 calibration used on 1280×720 images, say).
    ///
    /// Scaling maps pixel *edges* onto each other: `f' = s f`, `c' = s (c + ½) − ½`.
    pub fn for_image_size(&self, width: u32, height: u32) -> Result<Self, CameraError> {
        let (Some(cw), Some(ch)) = (self.width, self.height) else {
            self.check_plausible(width, height)?;
            return Ok(self.with_size(width, height));
        };
        if (cw, ch) == (width, height) {
            self.check_plausible(width, height)?;
            return Ok(*self);
        }
        let sx = f64::from(width) / f64::from(cw);
        let sy = f64::from(height) / f64::from(ch);
        if (sx - sy).abs() > 1e-3 * sx.max(sy) {
            return Err(CameraError::SizeMismatch {
                cam_w: cw,
                cam_h: ch,
                img_w: width,
                img_h: height,
            });
        }
        let scaled = Self {
            fx: self.fx * sx,
            fy: self.fy * sy,
            cx: sx * (self.cx + 0.5) - 0.5,
            cy: sy * (self.cy + 0.5) - 0.5,
            width: Some(width),
            height: Some(height),
            dist: self.dist,
        };
        scaled.check_plausible(width, height)?;
        Ok(scaled)
    }

    /// Normalised, distorted coordinates of a pixel (no undistortion).
    fn pixel_to_distorted_normalized(&self, px: Point2<f64>) -> (f64, f64) {
        ((px.x - self.cx) / self.fx, (px.y - self.cy) / self.fy)
    }

    /// Inverts the distortion: the undistorted normalised point `(a, b)` whose distortion is
    /// `(a_d, b_d)`, by Newton's method on the 2×2 system (damped, from the distorted point).
    ///
    /// Returns `None` when it fails to converge (a point far outside the calibrated field of a
    /// strongly distorting lens, where the model folds back on itself).
    pub fn undistort_normalized(&self, a_d: f64, b_d: f64) -> Option<(f64, f64)> {
        if self.dist.is_zero() {
            return Some((a_d, b_d));
        }
        // Convergence in normalised units equivalent to the pixel tolerance.
        let tol = UNDISTORT_TOLERANCE_PX / self.fx.max(self.fy);
        let (mut a, mut b) = (a_d, b_d);
        for _ in 0..50 {
            let (fa, fb) = self.dist.apply(a, b);
            let (ea, eb) = (fa - a_d, fb - b_d);
            if ea.abs() < tol && eb.abs() < tol {
                return Some((a, b));
            }
            let j = self.dist.jacobian(a, b);
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            if !det.is_finite() || det.abs() < 1e-12 {
                return None;
            }
            let da = (j[1][1] * ea - j[0][1] * eb) / det;
            let db = (-j[1][0] * ea + j[0][0] * eb) / det;
            // Limit the step so a poor start cannot jump across the fold of the model.
            let step = (da * da + db * db).sqrt();
            let scale = if step > 0.5 { 0.5 / step } else { 1.0 };
            a -= da * scale;
            b -= db * scale;
        }
        let (fa, fb) = self.dist.apply(a, b);
        ((fa - a_d).abs() < tol * 10.0 && (fb - b_d).abs() < tol * 10.0).then_some((a, b))
    }

    /// Undistorted normalised coordinates `(x/z, y/z)` of the point seen at pixel `px`.
    pub fn pixel_to_normalized(&self, px: Point2<f64>) -> Option<(f64, f64)> {
        let (a_d, b_d) = self.pixel_to_distorted_normalized(px);
        self.undistort_normalized(a_d, b_d)
    }

    /// The pixel where an ideal (undistorted) pinhole with the same `K` would see the point seen
    /// at `px`: OpenCV's `undistortPoints(.., P = K)`.
    pub fn undistort_pixel(&self, px: Point2<f64>) -> Option<Point2<f64>> {
        let (a, b) = self.pixel_to_normalized(px)?;
        Some(Point2::new(self.fx * a + self.cx, self.fy * b + self.cy))
    }

    /// Projects a 3D point in the camera frame to a pixel, with distortion. `None` behind the camera.
    ///
    /// ```
    /// use girth::camera::{Camera, Distortion};
    /// use nalgebra::{Point2, Point3};
    /// let lens = Distortion { k1: -0.28, k2: 0.09, p1: 0.0012, p2: -0.0008, k3: -0.012 };
    /// let cam = Camera::pinhole(900.0, 940.0, 646.0, 352.0).unwrap().with_distortion(lens);
    /// // A pixel near the corner of a strongly barrel-distorted image, back-projected at 0.6 m
    /// // and projected again, lands where it started.
    /// let px = Point2::new(1200.0, 650.0);
    /// let p = cam.back_project(px, 0.6).unwrap();
    /// assert!((p.z - 0.6).abs() < 1e-12);
    /// assert!((cam.project(&p).unwrap() - px).norm() < 1e-6);
    /// assert!(cam.project(&Point3::new(0.0, 0.0, -1.0)).is_none()); // behind the camera
    /// ```
    pub fn project(&self, p: &Point3<f64>) -> Option<Point2<f64>> {
        if p.z.is_nan() || p.z <= 0.0 {
            return None;
        }
        let (a_d, b_d) = self.dist.apply(p.x / p.z, p.y / p.z);
        Some(Point2::new(
            self.fx * a_d + self.cx,
            self.fy * b_d + self.cy,
        ))
    }

    /// Back-projects a pixel and its depth (the point's `z`, metres) to a 3D point in the camera
    /// frame, undistorting the pixel first. `None` when the depth is not finite and positive or
    /// the undistortion does not converge.
    pub fn back_project(&self, px: Point2<f64>, depth_m: f64) -> Option<Point3<f64>> {
        if !(depth_m.is_finite() && depth_m > 0.0) {
            return None;
        }
        let (a, b) = self.pixel_to_normalized(px)?;
        Some(Point3::new(a * depth_m, b * depth_m, depth_m))
    }

    /// The unit viewing ray through a pixel (from the optical centre, camera frame).
    pub fn ray(&self, px: Point2<f64>) -> Option<Unit<Vector3<f64>>> {
        let (a, b) = self.pixel_to_normalized(px)?;
        Some(Unit::new_normalize(Vector3::new(a, b, 1.0)))
    }

    /// Reads an intrinsics JSON:
    /// `{"fx": .., "fy": .., "cx": .., "cy": .., "dist": [k1, k2, p1, p2, k3], "width": .., "height": ..}`
    /// (`dist`, `width` and `height` optional; `dist` may be shorter than 5, missing terms are 0).
    pub fn from_json_file(path: &Path) -> Result<Self, CameraError> {
        let text = std::fs::read_to_string(path).map_err(|source| CameraError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_json_str(&text, Some(path))
    }

    /// Parses an intrinsics JSON (see [`Camera::from_json_file`]).
    pub fn from_json_str(text: &str, path: Option<&Path>) -> Result<Self, CameraError> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Json {
            fx: f64,
            fy: f64,
            cx: f64,
            cy: f64,
            #[serde(default)]
            dist: Vec<f64>,
            width: Option<u32>,
            height: Option<u32>,
        }
        let p = || {
            path.map(Path::to_path_buf)
                .unwrap_or_else(|| PathBuf::from("<string>"))
        };
        let j: Json = serde_json::from_str(text).map_err(|e| CameraError::Parse {
            path: p(),
            message: json_non_number_hint(text, e.line(), e.column())
                .map_or_else(|| e.to_string(), |h| format!("{h} ({e})")),
        })?;
        if j.dist.len() > 5 {
            return Err(CameraError::Parse {
                path: p(),
                message: format!(
                    "`dist` has {} coefficients; expected at most 5 [k1, k2, p1, p2, k3]",
                    j.dist.len()
                ),
            });
        }
        let mut d = [0.0; 5];
        d[..j.dist.len()].copy_from_slice(&j.dist);
        Self {
            fx: j.fx,
            fy: j.fy,
            cx: j.cx,
            cy: j.cy,
            width: j.width,
            height: j.height,
            dist: Distortion::from_array(d),
        }
        .validated(path)
    }

    /// The intrinsics JSON that [`Camera::from_json_str`] reads.
    pub fn to_json(&self) -> serde_json::Value {
        let mut v = serde_json::json!({
            "fx": self.fx, "fy": self.fy, "cx": self.cx, "cy": self.cy,
            "dist": self.dist.to_array(),
        });
        if let (Some(w), Some(h)) = (self.width, self.height) {
            v["width"] = w.into();
            v["height"] = h.into();
        }
        v
    }
}

/// A camera's numbers, bit for bit (a camera with a NaN is not equal to itself, but its table
/// is the same), and the image size: the key of a [`PixelRays`] table.
fn rays_key(c: &Camera, width: u32, height: u32) -> [u64; 13] {
    let d = &c.dist;
    [
        c.fx.to_bits(),
        c.fy.to_bits(),
        c.cx.to_bits(),
        c.cy.to_bits(),
        d.k1.to_bits(),
        d.k2.to_bits(),
        d.p1.to_bits(),
        d.p2.to_bits(),
        d.k3.to_bits(),
        c.width.map_or(u64::MAX, u64::from),
        c.height.map_or(u64::MAX, u64::from),
        u64::from(width),
        u64::from(height),
    ]
}

/// The largest image a [`PixelRays`] table covers (1920 × 1080 fits: 36 MB a thread); over a
/// larger one every query is [`Camera::pixel_to_normalized`] itself.
const MAX_TABLE_PIXELS: u64 = 1 << 21;

/// Largest distance, in pixels, between [`PixelRays::interpolated`] and the exact inverse of the
/// lens ([`Camera::pixel_to_normalized`]) on the real CLUBS colour calibrations (D415, D435,
/// PrimeSense; at their own size and, for the 1920 × 1080 ones, at 1280 × 720), anywhere in the
/// image: measured 0.56e-4 (PrimeSense) to 1.62e-4 px (the D435 at 1280 × 720), so about twice
/// that as a bound (`camera::tests::interpolated_rays_match_the_exact_inverse_on_real_calibrations`,
/// every 3rd pixel at three offsets within it). In angle, under 3.3e-7 rad at a 916 px focal
/// length.
pub const INTERPOLATED_TOLERANCE_PX: f64 = 3e-4;

/// Undistorted normalised coordinates `(x/z, y/z)` of the whole pixels of one camera's image,
/// each computed once ([`Camera::pixel_to_normalized`], a Newton iteration) when first asked and
/// kept, so that the many lookups of a frame (the collision scenes of all its objects, the axis
/// search's sub-pixel lines) invert the lens once per pixel. One table per thread, for the last
/// camera and image size asked ([`with_pixel_rays`]).
#[derive(Debug)]
pub struct PixelRays {
    key: [u64; 13],
    camera: Camera,
    /// The camera has no distortion (its rays are computed: cheaper than looked up).
    pinhole: bool,
    width: u32,
    height: u32,
    /// Per pixel: 0 not computed yet, 1 `Some`, 2 `None`.
    state: Vec<u8>,
    values: Vec<(f64, f64)>,
}

impl PixelRays {
    /// An empty table for `camera` over a `width × height` image (no table over one larger than
    /// [`MAX_TABLE_PIXELS`]: every query is then computed).
    fn new(camera: &Camera, width: u32, height: u32) -> Self {
        let key = rays_key(camera, width, height);
        let fits = u64::from(width) * u64::from(height) <= MAX_TABLE_PIXELS;
        let (width, height) = if fits { (width, height) } else { (0, 0) };
        let n = width as usize * height as usize;
        Self {
            key,
            camera: *camera,
            pinhole: camera.dist.is_zero(),
            width,
            height,
            state: vec![0; n],
            values: vec![(0.0, 0.0); n],
        }
    }

    /// [`Camera::pixel_to_normalized`] at whole pixel `(x, y)`, bit for bit (looked up; computed
    /// on first use, and outside the image every time).
    #[inline]
    pub fn at_pixel(&mut self, x: i64, y: i64) -> Option<(f64, f64)> {
        if x < 0 || y < 0 || x >= i64::from(self.width) || y >= i64::from(self.height) {
            return self
                .camera
                .pixel_to_normalized(Point2::new(x as f64, y as f64));
        }
        let k = y as usize * self.width as usize + x as usize;
        memo_normalized(&self.camera, &mut self.state, &mut self.values, k, x, y)
    }

    /// Undistorted normalised coordinates of sub-pixel `px`: bilinear between the exact values
    /// of the four whole pixels around it ([`PixelRays::at_pixel`]), within
    /// [`INTERPOLATED_TOLERANCE_PX`] of [`Camera::pixel_to_normalized`] on the CLUBS lenses (the
    /// inverse is smooth: the error is an eighth of its second derivative over a pixel). Exact
    /// for a camera without distortion, at a whole pixel, and where four pixels of the image do
    /// not surround `px` or one of them does not invert.
    #[inline]
    pub fn interpolated(&mut self, px: Point2<f64>) -> Option<(f64, f64)> {
        // Truncation is the floor from 0 up (and `f64::floor` a library call on baseline
        // x86-64); a negative or NaN coordinate fails the test.
        if !(px.x >= 0.0 && px.y >= 0.0) {
            return self.camera.pixel_to_normalized(px);
        }
        let (x, y) = (px.x as i64, px.y as i64);
        self.interpolated_in_cell(x, y, px.x - x as f64, px.y - y as f64)
    }

    /// [`PixelRays::interpolated`] at `(x + tx, y + ty)`, for a caller that has split its point
    /// into the whole pixel `(x, y)` and the offsets `tx, ty` in `[0, 1)` from it.
    #[inline]
    pub fn interpolated_in_cell(&mut self, x: i64, y: i64, tx: f64, ty: f64) -> Option<(f64, f64)> {
        let c = &self.camera;
        if self.pinhole {
            // `Camera::pixel_to_normalized` without distortion (`x + tx` is the point exactly).
            return Some(((x as f64 + tx - c.cx) / c.fx, (y as f64 + ty - c.cy) / c.fy));
        }
        let (w, h) = (i64::from(self.width), i64::from(self.height));
        if x < 0 || y < 0 || x >= w - 1 || y >= h - 1 {
            let px = Point2::new(x as f64 + tx, y as f64 + ty);
            return self.camera.pixel_to_normalized(px);
        }
        if tx == 0.0 && ty == 0.0 {
            return self.at_pixel(x, y);
        }
        let k = (y * w + x) as usize;
        let k2 = k + w as usize;
        if self.state[k..k + 2] != [1, 1] || self.state[k2..k2 + 2] != [1, 1] {
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                if self.at_pixel(x + dx, y + dy).is_none() {
                    let px = Point2::new(x as f64 + tx, y as f64 + ty);
                    return self.camera.pixel_to_normalized(px);
                }
            }
        }
        let (&[p00, p10], &[p01, p11]) = (
            <&[(f64, f64); 2]>::try_from(&self.values[k..k + 2]).expect("two"),
            <&[(f64, f64); 2]>::try_from(&self.values[k2..k2 + 2]).expect("two"),
        );
        let lerp = |a: f64, b: f64, t: f64| a + (b - a) * t;
        Some((
            lerp(lerp(p00.0, p10.0, tx), lerp(p01.0, p11.0, tx), ty),
            lerp(lerp(p00.1, p10.1, tx), lerp(p01.1, p11.1, tx), ty),
        ))
    }
}

thread_local! {
    static PIXEL_RAYS: std::cell::RefCell<Option<PixelRays>> = const { std::cell::RefCell::new(None) };
}

/// Runs `f` with this thread's [`PixelRays`] table for `camera` over an image of `size`
/// (`(width, height)`, px): the one kept since an earlier call with the same camera (bit for
/// bit) and size, or a new one replacing it. Called again from inside `f`, the inner call gets a
/// table of its own for the duration.
pub fn with_pixel_rays<R>(
    camera: &Camera,
    size: (u32, u32),
    f: impl FnOnce(&mut PixelRays) -> R,
) -> R {
    let (w, h) = size;
    PIXEL_RAYS.with(|cell| {
        let Ok(mut slot) = cell.try_borrow_mut() else {
            return f(&mut PixelRays::new(camera, w, h));
        };
        let key = rays_key(camera, w, h);
        let rays = match slot.as_mut() {
            Some(t) if t.key == key => t,
            _ => slot.insert(PixelRays::new(camera, w, h)),
        };
        f(rays)
    })
}

/// A CLUBS calibration file (`realsense_d415_device_depth.yaml` and its siblings), as girth uses it.
#[derive(Debug, Clone, PartialEq)]
pub struct ClubsCalibration {
    /// The sensor's name (`sensor_name`), e.g. `realsense_d415`.
    pub sensor_name: String,
    /// The RGB camera (`rgb_intrinsics`, `rgb_distortion_coeffs`, `rgb_width`, `rgb_height`).
    /// Registered depth is aligned with RGB, so this is the camera of registered depth too.
    pub rgb: Camera,
    /// The depth camera (`depth_intrinsics`, `depth_distortion_coeffs`, `depth_width`, `depth_height`).
    pub depth: Camera,
    /// Metres per depth PNG unit: `depth_scale × z_scaling / 1000`.
    pub depth_scale_m: f64,
}

impl ClubsCalibration {
    /// Reads a CLUBS calibration YAML.
    pub fn from_yaml_file(path: &Path) -> Result<Self, CameraError> {
        let text = std::fs::read_to_string(path).map_err(|source| CameraError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_yaml_str(&text, path)
    }

    /// Parses a CLUBS calibration YAML; `path` names it in errors.
    pub fn from_yaml_str(text: &str, path: &Path) -> Result<Self, CameraError> {
        #[derive(Deserialize)]
        struct Mat {
            rows: usize,
            cols: usize,
            data: Vec<f64>,
        }
        #[derive(Deserialize)]
        struct Yaml {
            rgb_intrinsics: Mat,
            rgb_distortion_coeffs: Mat,
            depth_intrinsics: Mat,
            depth_distortion_coeffs: Mat,
            rgb_width: u32,
            rgb_height: u32,
            depth_width: u32,
            depth_height: u32,
            #[serde(default)]
            sensor_name: String,
            z_scaling: f64,
            depth_scale: f64,
        }
        // OpenCV writes `%YAML:1.0` and `!!opencv-matrix` tags; drop both so a plain YAML parser reads it.
        let cleaned: String = text
            .lines()
            .filter(|l| !l.trim_start().starts_with("%YAML"))
            .map(|l| l.replace("!!opencv-matrix", ""))
            .collect::<Vec<_>>()
            .join("\n");
        let parse_err = |message: String| CameraError::Parse {
            path: path.to_path_buf(),
            message,
        };
        let y: Yaml = serde_yaml_ng::from_str(&cleaned).map_err(|e| parse_err(e.to_string()))?;
        let check = |m: &Mat, name: &str, rows, cols| {
            if m.rows != rows || m.cols != cols || m.data.len() != rows * cols {
                Err(parse_err(format!(
                    "`{name}` is {}×{} with {} values; expected {rows}×{cols}",
                    m.rows,
                    m.cols,
                    m.data.len()
                )))
            } else {
                Ok(())
            }
        };
        check(&y.rgb_intrinsics, "rgb_intrinsics", 3, 3)?;
        check(&y.depth_intrinsics, "depth_intrinsics", 3, 3)?;
        check(&y.rgb_distortion_coeffs, "rgb_distortion_coeffs", 1, 5)?;
        check(&y.depth_distortion_coeffs, "depth_distortion_coeffs", 1, 5)?;
        let cam = |k: &Mat, d: &Mat, w, h| {
            let dist: [f64; 5] = d.data[..5].try_into().expect("checked above");
            Camera {
                fx: k.data[0],
                fy: k.data[4],
                cx: k.data[2],
                cy: k.data[5],
                width: Some(w),
                height: Some(h),
                dist: Distortion::from_array(dist),
            }
            .validated(Some(path))
        };
        let depth_scale_m = y.depth_scale * y.z_scaling / 1000.0;
        if !(depth_scale_m.is_finite() && depth_scale_m > 0.0) {
            return Err(CameraError::Invalid {
                path: Some(path.to_path_buf()),
                field: "depth_scale × z_scaling",
                value: y.depth_scale * y.z_scaling,
                why: "must be finite and > 0",
            });
        }
        Ok(Self {
            sensor_name: y.sensor_name,
            rgb: cam(
                &y.rgb_intrinsics,
                &y.rgb_distortion_coeffs,
                y.rgb_width,
                y.rgb_height,
            )?,
            depth: cam(
                &y.depth_intrinsics,
                &y.depth_distortion_coeffs,
                y.depth_width,
                y.depth_height,
            )?,
            depth_scale_m,
        })
    }
}

/// Slot `k` of a memo of [`Camera::pixel_to_normalized`] at whole pixel `(x, y)`: `state[k]` 0
/// not yet computed, 1 a value in `values[k]`, 2 no value (the inversion does not converge).
/// Computed on first use, bit for bit the camera's.
#[inline]
pub(crate) fn memo_normalized(
    camera: &Camera,
    state: &mut [u8],
    values: &mut [(f64, f64)],
    k: usize,
    x: i64,
    y: i64,
) -> Option<(f64, f64)> {
    match state[k] {
        1 => Some(values[k]),
        2 => None,
        _ => {
            let v = camera.pixel_to_normalized(Point2::new(x as f64, y as f64));
            match v {
                Some(ab) => {
                    state[k] = 1;
                    values[k] = ab;
                }
                None => state[k] = 2,
            }
            v
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn a_deserialised_camera_is_validated_as_one_built_in_code() {
        let good =
            serde_json::to_string(&Camera::pinhole(900.0, 900.0, 640.0, 360.0).unwrap()).unwrap();
        let back: Camera = serde_json::from_str(&good).unwrap();
        assert_eq!(back.fx, 900.0);
        let bad = good.replace("\"fx\":900.0", "\"fx\":-1.0");
        assert_ne!(bad, good);
        let e = serde_json::from_str::<Camera>(&bad)
            .unwrap_err()
            .to_string();
        assert!(e.contains("fx"), "{e}");
        let zero = good.replace("\"width\":null", "\"width\":0");
        assert!(serde_json::from_str::<Camera>(&zero).is_err());
    }

    fn strong() -> Camera {
        Camera::pinhole(900.0, 940.0, 640.0, 360.0)
            .unwrap()
            .with_distortion(Distortion {
                k1: -0.28,
                k2: 0.09,
                p1: 0.0012,
                p2: -0.0008,
                k3: -0.012,
            })
            .with_size(1280, 720)
    }

    #[test]
    fn project_then_back_project_is_identity() {
        let cam = strong();
        let p = Point3::new(0.21, -0.13, 0.74);
        let px = cam.project(&p).unwrap();
        let q = cam.back_project(px, p.z).unwrap();
        assert!((p - q).norm() < 1e-9, "{p} vs {q}");
    }

    /// The reference implementation "undistorts" by applying the forward polynomial; near the
    /// image corner of a strong lens that misplaces the ray by tens of pixels.
    #[test]
    fn undistortion_inverts_distortion_not_reapplies_it() {
        let cam = strong();
        let px = Point2::new(60.0, 40.0);
        let (a_d, b_d) = cam.pixel_to_distorted_normalized(px);
        let (a, b) = cam.undistort_normalized(a_d, b_d).unwrap();
        let (ra, rb) = cam.dist.apply(a, b);
        assert!(((ra - a_d) * cam.fx).abs() < 1e-4 && ((rb - b_d) * cam.fy).abs() < 1e-4);
        let (fa, fb) = cam.dist.apply(a_d, b_d); // the reference's mistake
        let err_px = ((fa - a) * cam.fx).hypot((fb - b) * cam.fy);
        assert!(
            err_px > 10.0,
            "forward polynomial should be far off, was {err_px} px"
        );
    }

    #[test]
    fn rejects_non_positive_focal_length() {
        let e =
            Camera::from_json_str(r#"{"fx": 0, "fy": 900, "cx": 1, "cy": 1}"#, None).unwrap_err();
        assert!(e.to_string().contains("fx = 0"), "{e}");
        let e =
            Camera::from_json_str(r#"{"fx": 900, "fy": -1, "cx": 1, "cy": 1}"#, None).unwrap_err();
        assert!(e.to_string().contains("fy = -1"), "{e}");
    }

    #[test]
    fn rejects_zero_image_size() {
        // A zero width or height would make `for_image_size` scale by infinity and the whole
        // measurement NaN (with exit status 0).
        let e = Camera::from_json_str(
            r#"{"fx": 920, "fy": 920, "cx": 640, "cy": 360, "width": 0, "height": 0}"#,
            None,
        )
        .unwrap_err();
        assert!(e.to_string().contains("width = 0"), "{e}");
        let e = Camera::from_json_str(
            r#"{"fx": 920, "fy": 920, "cx": 640, "cy": 360, "width": 1280, "height": 0}"#,
            None,
        )
        .unwrap_err();
        assert!(e.to_string().contains("height = 0"), "{e}");
    }

    #[test]
    fn json_reads_optional_fields() {
        let c = Camera::from_json_str(
            r#"{"fx": 920, "fy": 921, "cx": 640, "cy": 360, "dist": [0.1, -0.2], "width": 1280, "height": 720}"#,
            None,
        )
        .unwrap();
        assert_eq!(
            c.dist,
            Distortion {
                k1: 0.1,
                k2: -0.2,
                ..Default::default()
            }
        );
        assert_eq!((c.width, c.height), (Some(1280), Some(720)));
        let back = Camera::from_json_str(&c.to_json().to_string(), None).unwrap();
        assert_eq!(back, c);
    }

    #[test]
    fn scaling_keeps_pixel_edges() {
        let c = Camera::pinhole(1374.0, 1373.0, 959.5, 539.5)
            .unwrap()
            .with_size(1920, 1080);
        let s = c.for_image_size(1280, 720).unwrap();
        assert!((s.cx - 639.5).abs() < 1e-9 && (s.cy - 359.5).abs() < 1e-9);
        assert!((s.fx - 916.0).abs() < 1e-9);
        assert!(c.for_image_size(1280, 1024).is_err());
    }

    #[test]
    fn reads_real_clubs_calibration_fx_is_k00() {
        let Some(shared) = crate::testing::shared_dir() else {
            eprintln!("skipping: shared/ not present");
            return;
        };
        let path = shared.join("clubs/realsense_d415_device_depth.yaml");
        let c = ClubsCalibration::from_yaml_file(&path).unwrap();
        assert_eq!(c.sensor_name, "realsense_d415");
        assert!((c.rgb.fx - 1374.857782919569).abs() < 1e-9);
        assert!((c.rgb.fy - 1373.845365668889).abs() < 1e-9);
        assert!((c.rgb.cx - 948.551732755740).abs() < 1e-9);
        assert_eq!((c.rgb.width, c.rgb.height), (Some(1920), Some(1080)));
        assert!((c.rgb.dist.k1 - 0.135775752283).abs() < 1e-12);
        assert!((c.depth_scale_m - 1e-4).abs() < 1e-15);
    }

    /// The exact inverse of a lens at `(a_d, b_d)`: undamped Newton from the distorted point,
    /// run until the residual is below 1e-12 px.
    fn reference_inverse(cam: &Camera, a_d: f64, b_d: f64) -> (f64, f64) {
        let tol = 1e-12 / cam.fx.max(cam.fy);
        let (mut a, mut b) = (a_d, b_d);
        for _ in 0..100 {
            let (fa, fb) = cam.dist.apply(a, b);
            let (ea, eb) = (fa - a_d, fb - b_d);
            if ea.abs() < tol && eb.abs() < tol {
                return (a, b);
            }
            let j = cam.dist.jacobian(a, b);
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            a -= (j[1][1] * ea - j[0][1] * eb) / det;
            b -= (-j[1][0] * ea + j[0][0] * eb) / det;
        }
        panic!("the reference did not converge at ({a_d}, {b_d})");
    }

    /// The colour cameras of the real CLUBS calibrations (`shared/clubs/*.yaml`), each at its
    /// own size and, for the 1920×1080 ones, also at the 1280×720 the generated scenes use, with
    /// the calibration's file name (`None` without `shared/`).
    fn real_calibration_cameras() -> Option<Vec<(&'static str, Camera)>> {
        let shared = crate::testing::shared_dir()?;
        let mut out = Vec::new();
        for name in [
            "realsense_d415_device_depth.yaml",
            "realsense_d435_device_depth.yaml",
            "primesense.yaml",
        ] {
            let c = ClubsCalibration::from_yaml_file(&shared.join("clubs").join(name)).unwrap();
            let (w, h) = (c.rgb.width.unwrap(), c.rgb.height.unwrap());
            out.push((name, c.rgb));
            if (w, h) == (1920, 1080) {
                out.push((name, c.rgb.for_image_size(1280, 720).unwrap()));
            }
        }
        Some(out)
    }

    /// On the real CLUBS colour calibrations (`shared/clubs/*.yaml`, at their own size and, for
    /// the 1920×1080 ones, at the 1280×720 the generated scenes use), over every 5th pixel and
    /// a sub-pixel offset: the undistorted point re-distorts to within
    /// [`UNDISTORT_TOLERANCE_PX`] of the pixel, and lies within 1e-5 px of the exact inverse
    /// (two points whose residuals are below 1e-6 px differ by at most that over the Jacobian's
    /// smallest singular value, which these lenses keep above 0.9).
    #[test]
    fn undistortion_matches_the_exact_inverse_on_real_calibrations() {
        let Some(cams) = real_calibration_cameras() else {
            eprintln!("skipping: shared/ not present");
            return;
        };
        for (name, cam) in cams {
            assert!(!cam.dist.is_zero(), "{name}");
            let (w, h) = (cam.width.unwrap(), cam.height.unwrap());
            let (mut worst_back, mut worst_ref, mut worst_disp) = (0.0f64, 0.0f64, 0.0f64);
            for v in (0..h).step_by(5) {
                for u in (0..w).step_by(5) {
                    let px = Point2::new(f64::from(u) + 0.37, f64::from(v) + 0.81);
                    let (a_d, b_d) = cam.pixel_to_distorted_normalized(px);
                    let (a, b) = cam.undistort_normalized(a_d, b_d).unwrap();
                    let (ra, rb) = cam.dist.apply(a, b);
                    let back = ((ra - a_d) * cam.fx).hypot((rb - b_d) * cam.fy);
                    let (ea, eb) = reference_inverse(&cam, a_d, b_d);
                    let off = ((a - ea) * cam.fx).hypot((b - eb) * cam.fy);
                    let disp = ((a - a_d) * cam.fx).hypot((b - b_d) * cam.fy);
                    worst_back = worst_back.max(back);
                    worst_ref = worst_ref.max(off);
                    worst_disp = worst_disp.max(disp);
                }
            }
            // Each axis is within the tolerance, so the distance within √2 of it.
            assert!(
                worst_back < UNDISTORT_TOLERANCE_PX * std::f64::consts::SQRT_2,
                "{name} {w}x{h}: re-distorts {worst_back} px off"
            );
            assert!(
                worst_ref < 1e-5,
                "{name} {w}x{h}: {worst_ref} px from the exact inverse"
            );
            // The lens does move points (the test is not on a trivial lens).
            assert!(
                worst_disp > 1.0,
                "{name} {w}x{h}: largest displacement {worst_disp} px"
            );
        }
    }

    /// On the real CLUBS colour calibrations (at their own size and, for the 1920×1080 ones, at
    /// 1280×720), at sub-pixel points over the whole image (every 3rd pixel, offsets across
    /// the pixel): [`PixelRays::interpolated`] lies within [`INTERPOLATED_TOLERANCE_PX`] of the
    /// exact inverse, and at whole pixels [`PixelRays::at_pixel`] is it bit for bit.
    #[test]
    fn interpolated_rays_match_the_exact_inverse_on_real_calibrations() {
        let Some(cams) = real_calibration_cameras() else {
            eprintln!("skipping: shared/ not present");
            return;
        };
        for (name, cam) in cams {
            let (w, h) = (cam.width.unwrap(), cam.height.unwrap());
            let mut worst = 0.0f64;
            with_pixel_rays(&cam, (w, h), |rays| {
                for v in (0..h).step_by(3) {
                    for u in (0..w).step_by(3) {
                        let whole = Point2::new(f64::from(u), f64::from(v));
                        assert_eq!(
                            rays.at_pixel(i64::from(u), i64::from(v))
                                .map(|(a, b)| (a.to_bits(), b.to_bits())),
                            cam.pixel_to_normalized(whole)
                                .map(|(a, b)| (a.to_bits(), b.to_bits()))
                        );
                        let off = [(0.5, 0.5), (0.37, 0.81), (0.93, 0.04)][((u + v) % 3) as usize];
                        let px = Point2::new(whole.x + off.0, whole.y + off.1);
                        let (a, b) = rays.interpolated(px).unwrap();
                        let (ea, eb) = cam.pixel_to_normalized(px).unwrap();
                        worst = worst.max(((a - ea) * cam.fx).hypot((b - eb) * cam.fy));
                    }
                }
            });
            eprintln!("{name} {w}x{h}: interpolated within {worst:.2e} px");
            assert!(
                worst < INTERPOLATED_TOLERANCE_PX,
                "{name} {w}x{h}: {worst} px from the exact inverse"
            );
            // Not a trivial bound: half a pixel's steps do differ from the straight line.
            assert!(worst > 1e-7, "{name} {w}x{h}: {worst}");
        }
    }

    /// Without distortion, [`PixelRays::interpolated`] is the camera's own, bit for bit.
    #[test]
    fn interpolated_rays_are_exact_without_distortion() {
        let cam = Camera::pinhole(920.0, 920.0, 639.5, 359.5)
            .unwrap()
            .with_size(1280, 720);
        with_pixel_rays(&cam, (1280, 720), |rays| {
            for px in [(0.25, 0.75), (639.5, 359.5), (1279.9, 719.9), (-3.0, 4.5)] {
                let px = Point2::new(px.0, px.1);
                assert_eq!(rays.interpolated(px), cam.pixel_to_normalized(px));
            }
        });
    }

    proptest! {
        /// Undistortion converges to < 1e-4 px over the whole 1280×720 image of a strong lens.
        #[test]
        fn undistort_converges_everywhere(u in 0.0f64..1280.0, v in 0.0f64..720.0) {
            let cam = strong();
            let (a, b) = cam.pixel_to_normalized(Point2::new(u, v)).unwrap();
            let (ad, bd) = cam.dist.apply(a, b);
            let back = Point2::new(cam.fx * ad + cam.cx, cam.fy * bd + cam.cy);
            prop_assert!((back - Point2::new(u, v)).norm() < 1e-4);
        }
    }
}
