//! Masks, depth maps and colour images on disk.

use std::path::{Path, PathBuf};

use image::{GrayImage, ImageBuffer, Luma, RgbImage};

/// A binary mask: non-zero pixels belong to the object.
pub type Mask = GrayImage;

/// Errors reading or writing images.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IoError {
    /// The file does not exist or cannot be opened or decoded.
    #[error("cannot read image {path}: {message}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The cause.
        message: String,
    },
    /// The file cannot be written.
    #[error("cannot write {path}: {message}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        message: String,
    },
    /// The image is not of the expected kind (a colour PNG where a 16-bit depth PNG was expected).
    #[error("{path} is not {expected} (it is {found})")]
    WrongKind {
        /// The file.
        path: PathBuf,
        /// What was expected.
        expected: &'static str,
        /// What the file holds.
        found: String,
    },
    /// Two images that must be the same size are not.
    #[error(
        "{what_a} is {a_w}×{a_h} px but {what_b} is {b_w}×{b_h} px; they must be the same size"
    )]
    SizeMismatch {
        /// Name of the first image.
        what_a: String,
        /// Its width.
        a_w: u32,
        /// Its height.
        a_h: u32,
        /// Name of the second image.
        what_b: String,
        /// Its width.
        b_w: u32,
        /// Its height.
        b_h: u32,
    },
    /// A depth scale that cannot convert units to metres.
    #[error("depth scale must be finite and > 0 metres per unit, got {0}")]
    BadDepthScale(f64),
    /// A depth range that is not `0 < MIN < MAX`, finite.
    #[error("bad depth range {0}")]
    BadDepthRange(String),
    /// A mask image whose pixels cannot be read as object/background as they are.
    #[error("mask {path}: {why}")]
    BadMask {
        /// The file.
        path: PathBuf,
        /// What is wrong and what to do.
        why: String,
    },
}

/// The physical range of depth values, metres: a value outside it (a 0, a sentinel such as
/// 65535 units, `f32::MAX`, a 65 m spike) is not a depth but a missing one. The default,
/// 0.1–10 m, spans every RGB-D sensor girth reads (the D415's minimum is 0.16 m, the PrimeSense
/// reports nothing past 8 m) and every generated scene (0.4–1.5 m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthRange {
    /// Nearest valid depth, m (> 0).
    pub min_m: f32,
    /// Farthest valid depth, m (finite, > `min_m`).
    pub max_m: f32,
}

impl Default for DepthRange {
    fn default() -> Self {
        Self {
            min_m: 0.1,
            max_m: 10.0,
        }
    }
}

impl DepthRange {
    /// A range after checking `0 < min_m < max_m < ∞`.
    pub fn new(min_m: f64, max_m: f64) -> Result<Self, IoError> {
        if !(min_m.is_finite() && max_m.is_finite() && min_m > 0.0 && max_m > min_m) {
            return Err(IoError::BadDepthRange(format!(
                "{min_m},{max_m}: MIN and MAX must be finite metres with 0 < MIN < MAX"
            )));
        }
        Ok(Self {
            min_m: min_m as f32,
            max_m: max_m as f32,
        })
    }

    /// Whether `d` (m) is a depth in this range (false for NaN).
    #[inline]
    pub fn contains(&self, d: f32) -> bool {
        d >= self.min_m && d <= self.max_m
    }
}

impl std::str::FromStr for DepthRange {
    type Err = IoError;

    /// `MIN,MAX` in metres, e.g. `0.1,10`.
    fn from_str(s: &str) -> Result<Self, IoError> {
        let bad =
            || IoError::BadDepthRange(format!("`{s}`: expected MIN,MAX in metres, e.g. 0.1,10"));
        let (a, b) = s.split_once(',').ok_or_else(bad)?;
        let a: f64 = a.trim().parse().map_err(|_| bad())?;
        let b: f64 = b.trim().parse().map_err(|_| bad())?;
        Self::new(a, b)
    }
}

impl std::fmt::Display for DepthRange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}–{} m", self.min_m, self.max_m)
    }
}

/// A depth map in metres, row-major, with the [`DepthRange`] of valid values (default
/// 0.1–10 m). Missing depth is stored as `0.0`; [`DepthMap::get`] treats every value outside the
/// range (0, negative, NaN, infinite, `f32::MAX`, `f32::MIN_POSITIVE`, a spike) as missing, so
/// none reaches a sum, a point cloud or a collision shape.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthMap {
    width: u32,
    height: u32,
    data: Vec<f32>,
    range: DepthRange,
}

impl DepthMap {
    /// A depth map from row-major values in metres (`data.len() == width × height`).
    ///
    /// # Panics
    /// If `data.len() != width × height` (a programming error, not user input).
    pub fn from_metres(width: u32, height: u32, data: Vec<f32>) -> Self {
        assert_eq!(
            data.len(),
            width as usize * height as usize,
            "depth data length"
        );
        Self {
            width,
            height,
            data,
            range: DepthRange::default(),
        }
    }

    /// The same depth map with another range of valid depths.
    #[must_use]
    pub fn with_range(mut self, range: DepthRange) -> Self {
        self.range = range;
        self
    }

    /// The range of valid depths.
    pub fn range(&self) -> DepthRange {
        self.range
    }

    /// A depth map with every pixel missing.
    pub fn empty(width: u32, height: u32) -> Self {
        Self::from_metres(width, height, vec![0.0; width as usize * height as usize])
    }

    /// Width, px.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height, px.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// `(width, height)`, px.
    pub fn dimensions(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// The raw values in metres, row-major (0 = missing).
    pub fn as_slice(&self) -> &[f32] {
        &self.data
    }

    /// The raw values in metres, mutable.
    pub fn as_mut_slice(&mut self) -> &mut [f32] {
        &mut self.data
    }

    /// Depth at pixel `(x, y)` in metres, `None` outside the image or where missing: outside
    /// [`DepthMap::range`] (so 0, negative, NaN, infinite and sentinel values).
    ///
    /// ```
    /// use girth::io::{DepthMap, DepthRange};
    /// let d = DepthMap::from_metres(4, 1, vec![0.0, 0.8, f32::MAX, 65.535]);
    /// assert_eq!((d.get(0, 0), d.get(1, 0), d.get(2, 0), d.get(3, 0)), (None, Some(0.8), None, None));
    /// let far = d.with_range(DepthRange::new(0.1, 100.0).unwrap());
    /// assert_eq!(far.get(3, 0), Some(65.535));
    /// ```
    #[inline]
    pub fn get(&self, x: i64, y: i64) -> Option<f32> {
        if x < 0 || y < 0 || x >= i64::from(self.width) || y >= i64::from(self.height) {
            return None;
        }
        let d = self.data[y as usize * self.width as usize + x as usize];
        self.range.contains(d).then_some(d)
    }

    /// Depth at the pixel nearest to a sub-pixel position (`None` for a NaN or infinite one,
    /// which names no pixel).
    #[inline]
    pub fn get_nearest(&self, x: f64, y: f64) -> Option<f32> {
        pixel_of(x, y).and_then(|(x, y)| self.get(x, y))
    }

    /// Sets the depth at `(x, y)` (metres; 0 = missing). Ignored outside the image.
    pub fn set(&mut self, x: u32, y: u32, d: f32) {
        if x < self.width && y < self.height {
            self.data[y as usize * self.width as usize + x as usize] = d;
        }
    }

    /// Number of pixels with a valid depth (inside [`DepthMap::range`]).
    pub fn valid_count(&self) -> usize {
        self.data
            .iter()
            .filter(|d| self.range.contains(**d))
            .count()
    }

    /// Number of pixels with a value that is neither missing (0) nor valid: outside the range,
    /// and so ignored.
    pub fn out_of_range_count(&self) -> usize {
        let (lo, hi) = (self.range.min_m, self.range.max_m);
        // Without a branch per pixel (a vector loop): `d != 0` and not `lo ≤ d ≤ hi`, NaN
        // counted, as `DepthRange::contains` has it.
        self.data
            .iter()
            .map(|&d| usize::from((d != 0.0) & !((d >= lo) & (d <= hi))))
            .sum()
    }

    /// Checks that this depth map and an image are the same size.
    pub fn check_same_size(&self, what: &str, w: u32, h: u32) -> Result<(), IoError> {
        if (w, h) != (self.width, self.height) {
            return Err(IoError::SizeMismatch {
                what_a: what.to_string(),
                a_w: w,
                a_h: h,
                what_b: "the depth map".into(),
                b_w: self.width,
                b_h: self.height,
            });
        }
        Ok(())
    }

    /// Quantises to 16-bit units of `scale_m` metres (rounded; missing and out-of-range → 0).
    pub fn to_u16(&self, scale_m: f64) -> Result<ImageBuffer<Luma<u16>, Vec<u16>>, IoError> {
        check_scale(scale_m)?;
        let mut img = ImageBuffer::new(self.width, self.height);
        for (p, &d) in img.pixels_mut().zip(&self.data) {
            let units = if d.is_finite() && d > 0.0 {
                (f64::from(d) / scale_m).round()
            } else {
                0.0
            };
            *p = Luma([if units >= 1.0 && units <= f64::from(u16::MAX) {
                units as u16
            } else {
                0
            }]);
        }
        Ok(img)
    }

    /// From 16-bit units of `scale_m` metres (0 = missing).
    pub fn from_u16(img: &ImageBuffer<Luma<u16>, Vec<u16>>, scale_m: f64) -> Result<Self, IoError> {
        check_scale(scale_m)?;
        let data = img
            .pixels()
            .map(|p| (f64::from(p.0[0]) * scale_m) as f32)
            .collect();
        Ok(Self::from_metres(img.width(), img.height(), data))
    }
}

fn check_scale(scale_m: f64) -> Result<(), IoError> {
    if scale_m.is_finite() && scale_m > 0.0 {
        Ok(())
    } else {
        Err(IoError::BadDepthScale(scale_m))
    }
}

/// An image file's reader with its format guessed, naming the file when it is missing or
/// unreadable.
fn reader(path: &Path) -> Result<image::ImageReader<std::io::BufReader<std::fs::File>>, IoError> {
    if !path.exists() {
        return Err(IoError::Read {
            path: path.to_path_buf(),
            message: "no such file".into(),
        });
    }
    image::ImageReader::open(path)
        .and_then(|r| r.with_guessed_format())
        .map_err(|e| read_error(path, e))
}

fn read_error(path: &Path, e: impl std::fmt::Display) -> IoError {
    IoError::Read {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

fn open(path: &Path) -> Result<image::DynamicImage, IoError> {
    reader(path)?.decode().map_err(|e| read_error(path, e))
}

/// The colour of palette entry 0 of a palette (indexed-colour) PNG, `None` for any other file.
fn png_palette_background(path: &Path) -> Option<[u8; 3]> {
    let bytes = std::fs::read(path).ok()?;
    if bytes.len() < 33 || &bytes[..8] != b"\x89PNG\r\n\x1a\n" || bytes[25] != 3 {
        return None; // not a PNG, or IHDR's colour type is not 3 (indexed)
    }
    let mut at = 8;
    while at + 8 <= bytes.len() {
        let len = u32::from_be_bytes(bytes[at..at + 4].try_into().ok()?) as usize;
        let kind = &bytes[at + 4..at + 8];
        let data = bytes.get(at + 8..at + 8 + len)?;
        if kind == b"PLTE" {
            return (data.len() >= 3).then(|| [data[0], data[1], data[2]]);
        }
        at += 12 + len;
    }
    None
}

/// Loads a mask PNG: any single- or multi-channel 8- or 16-bit image; a pixel is in the object
/// when its first channel is non-zero (any colour channel, for a colour image). Returned as
/// 0/255. A palette (indexed-colour) PNG is read by index: palette entry 0 is background, so a
/// palette whose entry 0 is not black is not read as all object.
///
/// Errors (naming the file) when no pixel is object but the alpha channel varies: girth ignores
/// alpha, and an object drawn only in alpha is not read as one.
pub fn load_mask_png(path: &Path) -> Result<Mask, IoError> {
    let m = load_mask_unchecked(path)?;
    let bad = |why: String| IoError::BadMask {
        path: path.to_path_buf(),
        why,
    };
    let n_in = m.pixels().filter(|p| p.0[0] > 0).count();
    let n = m.pixels().len();
    if n_in == 0 && n > 0 {
        let img = open(path)?;
        if img.color().has_alpha() {
            let a = img.to_rgba16();
            let lo = a.pixels().map(|p| p.0[3]).min();
            let hi = a.pixels().map(|p| p.0[3]).max();
            if lo != hi {
                return Err(bad(
                    "its colour channels are 0 everywhere and only its alpha channel varies: \
                     girth ignores alpha; draw the object into the colour channels (non-zero = \
                     object, 0 = background)"
                        .into(),
                ));
            }
        }
    }
    Ok(m)
}

fn load_mask_unchecked(path: &Path) -> Result<Mask, IoError> {
    let img = open(path)?;
    if let Some(bg) = png_palette_background(path) {
        let rgb = img.to_rgb8();
        return Ok(GrayImage::from_fn(rgb.width(), rgb.height(), |x, y| {
            Luma([if rgb.get_pixel(x, y).0 == bg { 0 } else { 255 }])
        }));
    }
    let luma = img.to_luma16();
    let mut m = GrayImage::new(luma.width(), luma.height());
    // Take channel 0 of the original rather than the luma mix, so a red-on-black mask works.
    match &img {
        image::DynamicImage::ImageLuma8(g) => {
            for (o, i) in m.pixels_mut().zip(g.pixels()) {
                o.0[0] = if i.0[0] != 0 { 255 } else { 0 };
            }
        }
        _ => {
            let rgba = img.to_rgba16();
            for (o, i) in m.pixels_mut().zip(rgba.pixels()) {
                o.0[0] = if i.0[0] != 0 || i.0[1] != 0 || i.0[2] != 0 {
                    255
                } else {
                    0
                };
            }
        }
    }
    Ok(m)
}

/// Loads a 16-bit single-channel depth PNG with `scale_m` metres per unit (0 = missing).
pub fn load_depth_png(path: &Path, scale_m: f64) -> Result<DepthMap, IoError> {
    check_scale(scale_m)?;
    match open(path)? {
        image::DynamicImage::ImageLuma16(img) => DepthMap::from_u16(&img, scale_m),
        other => Err(IoError::WrongKind {
            path: path.to_path_buf(),
            expected: "a 16-bit single-channel depth PNG",
            found: format!("{:?}", other.color()),
        }),
    }
}

/// Saves a depth map as a 16-bit PNG with `scale_m` metres per unit.
pub fn save_depth_png(depth: &DepthMap, path: &Path, scale_m: f64) -> Result<(), IoError> {
    depth
        .to_u16(scale_m)?
        .save(path)
        .map_err(|e| IoError::Write {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
}

/// Loads a colour image (PNG or JPEG) as 8-bit RGB.
pub fn load_rgb(path: &Path) -> Result<RgbImage, IoError> {
    Ok(open(path)?.to_rgb8())
}

/// The width and height of an image file, from its header (the pixels are not decoded).
pub fn image_size(path: &Path) -> Result<(u32, u32), IoError> {
    reader(path)?
        .into_dimensions()
        .map_err(|e| read_error(path, e))
}

/// Saves any `image` buffer, naming the file on failure.
pub fn save_image<P, C>(img: &ImageBuffer<P, C>, path: &Path) -> Result<(), IoError>
where
    P: image::PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
    C: std::ops::Deref<Target = [P::Subpixel]>,
{
    img.save(path).map_err(|e| IoError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// The pixel nearest to a sub-pixel position, or `None` when either coordinate is not finite (a
/// NaN cast to an integer would be pixel 0).
#[inline]
pub fn pixel_of(x: f64, y: f64) -> Option<(i64, i64)> {
    (x.is_finite() && y.is_finite()).then(|| (round_to_i64(x), round_to_i64(y)))
}

/// `x.round() as i64` (half away from zero, saturating) for a finite `x`, without the libm
/// call `round` is on x86-64 without SSE4.1: below 2⁵² the truncation and the fraction
/// `x − trunc(x)` are exact, so the comparison with ½ decides as `round` does; above it every
/// double is already an integer.
#[inline]
fn round_to_i64(x: f64) -> i64 {
    if x.abs() < 4_503_599_627_370_496.0 {
        let t = x as i64;
        let f = x - t as f64;
        if f >= 0.5 {
            t + 1
        } else if f <= -0.5 {
            t - 1
        } else {
            t
        }
    } else {
        x as i64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The out-of-range count is the pixels neither missing (0) nor in the range: the range's
    /// ends are in it, NaN and the infinities are not, nor is a negative depth.
    #[test]
    fn out_of_range_counts_what_is_neither_missing_nor_valid() {
        let vals = [
            0.0,
            -0.0,
            0.1,
            10.0,
            0.5,
            0.099_999,
            10.000_01,
            -1.0,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            3.0,
        ];
        let d = DepthMap::from_metres(4, 3, vals.to_vec());
        // 0.099999, 10.00001, -1, NaN, +inf, -inf.
        assert_eq!(d.out_of_range_count(), 6);
        let narrow = d.with_range(DepthRange::new(0.4, 0.6).unwrap());
        // And now 0.1, 10 and 3 too.
        assert_eq!(narrow.out_of_range_count(), 9);
    }

    /// The inline rounding against `f64::round` on halves, their neighbours one ulp either
    /// side, large and saturating values, both signs.
    #[test]
    fn rounding_to_a_pixel_is_rounds_own() {
        let mut xs = vec![
            0.0,
            -0.0,
            0.5,
            1.5,
            2.5,
            1e15 + 0.5,
            2f64.powi(52),
            2f64.powi(52) - 0.5,
            2f64.powi(53) + 2.0,
        ];
        xs.extend([
            1e19,
            9.3e18,
            f64::MAX,
            f64::MIN_POSITIVE,
            0.49999999999999994,
        ]);
        for k in -3000..3000 {
            let h = f64::from(k) * 0.5;
            xs.extend([h, h.next_up(), h.next_down(), f64::from(k) * 0.37 + 0.013]);
        }
        let mut state = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..20000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            // Any double, and thousandths over ±1000 px.
            xs.push(f64::from_bits(state));
            xs.push((state % 2_000_001) as f64 / 1000.0 - 1000.0);
        }
        for x in xs.iter().flat_map(|&x| [x, -x]).filter(|x| x.is_finite()) {
            assert_eq!(round_to_i64(x), x.round() as i64, "{x:e}");
        }
    }

    #[test]
    fn a_nan_position_names_no_pixel() {
        let d = DepthMap::from_metres(2, 2, vec![0.5; 4]);
        assert_eq!(d.get_nearest(0.2, 0.4), Some(0.5));
        assert_eq!(d.get_nearest(f64::NAN, 0.0), None);
        assert_eq!(d.get_nearest(0.0, f64::INFINITY), None);
        assert_eq!(pixel_of(f64::NAN, 1.0), None);
    }

    #[test]
    fn depth_round_trips_through_png_at_its_scale() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d.png");
        let d = DepthMap::from_metres(3, 2, vec![0.5, 0.0, 1.2345, f32::NAN, 0.6, -1.0]);
        save_depth_png(&d, &p, 1e-4).unwrap();
        let back = load_depth_png(&p, 1e-4).unwrap();
        assert!((back.get(0, 0).unwrap() - 0.5).abs() < 1e-6);
        assert!((back.get(2, 0).unwrap() - 1.2345).abs() < 0.6e-4);
        assert_eq!(back.get(1, 0), None);
        assert_eq!(back.get(0, 1), None, "NaN is written as missing");
        assert_eq!(back.get(2, 1), None, "negative is written as missing");
    }

    #[test]
    fn nan_depth_is_missing_not_a_value() {
        let d = DepthMap::from_metres(2, 1, vec![f32::NAN, f32::INFINITY]);
        assert_eq!(d.get(0, 0), None);
        assert_eq!(d.get(1, 0), None);
        assert_eq!(d.valid_count(), 0);
    }

    #[test]
    fn missing_file_is_named() {
        let e = load_mask_png(Path::new("/nonexistent/m.png")).unwrap_err();
        assert!(e.to_string().contains("/nonexistent/m.png"), "{e}");
    }

    #[test]
    fn colour_png_is_not_a_depth_map() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("rgb.png");
        RgbImage::new(4, 4).save(&p).unwrap();
        let e = load_depth_png(&p, 0.001).unwrap_err();
        assert!(e.to_string().contains("16-bit"), "{e}");
    }
}
