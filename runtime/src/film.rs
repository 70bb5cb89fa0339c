//! Images: linear RGB float buffers, EXR read/write (`exr`), sRGB 8-bit PNG (`image`), and the
//! accumulation film the tracer splats into. Files are written to a temporary name beside the
//! target and renamed, so a reader never sees a half-written image.

use crate::output::Outputs;
use glam::Vec3;
use std::fmt;
use std::path::{Path, PathBuf};

/// How every EXR is encoded: the `exr` crate's default (RLE in tiles of 64 × 64) with the
/// tiles stored in increasing order. The default leaves the order unspecified, and the crate
/// then writes each tile as soon as one of its compression threads has finished it, so the
/// same pixels could give different files from run to run; with an order declared it sorts
/// them, and a file's bytes depend on its pixels alone.
pub(crate) const EXR_ENCODING: exr::prelude::Encoding = exr::prelude::Encoding {
    line_order: exr::prelude::LineOrder::Increasing,
    ..exr::prelude::Encoding::FAST_LOSSLESS
};

/// A linear RGB image, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Row-major pixels.
    pub pixels: Vec<[f32; 3]>,
}

/// Why an image could not be read or written.
#[derive(Debug)]
pub enum FilmError {
    /// File system error.
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The image is beyond a resource limit ([`crate::limits`]), found before decoding.
    Limit(crate::limits::Exceeded),
    /// The EXR or PNG codec failed.
    Codec {
        /// The file.
        path: PathBuf,
        /// The codec's message.
        message: String,
    },
}

impl fmt::Display for FilmError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FilmError::Io { path, source } => write!(f, "{}: {source}", path.display()),
            FilmError::Codec { path, message } => write!(f, "{}: {message}", path.display()),
            FilmError::Limit(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for FilmError {}

pub use crate::output::write_atomically;

/// The bytes of an input image, read within the input limit (a FIFO or device refused).
pub fn read_input(path: &Path) -> Result<Vec<u8>, FilmError> {
    crate::limits::read_file(path).map_err(|e| match e {
        crate::limits::ReadError::TooLarge(e) => FilmError::Limit(e),
        e => FilmError::Io {
            path: path.to_path_buf(),
            source: e.into(),
        },
    })
}

/// Refuses an EXR whose headers declare an image beyond the limits: the headers alone are
/// read, so a file of a few hundred bytes cannot make the decoder allocate gigabytes.
pub fn check_exr_size(bytes: &[u8], path: &Path) -> Result<(), FilmError> {
    let meta =
        exr::meta::MetaData::read_from_buffered(bytes, false).map_err(|e| FilmError::Codec {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
    let mut total: u64 = 0;
    for header in &meta.headers {
        let (w, h) = (header.layer_size.0 as u64, header.layer_size.1 as u64);
        crate::limits::check_image(path, w, h).map_err(FilmError::Limit)?;
        total = total.saturating_add(w.saturating_mul(h));
        // The decoder allocates a whole tile per block, whatever the image's size: a tile
        // is bounded like an image (a 4×4 image may declare 64×8388672 tiles).
        if let exr::meta::BlockDescription::Tiles(tiles) = &header.blocks {
            let (tw, th) = (tiles.tile_size.0 as u64, tiles.tile_size.1 as u64);
            crate::limits::check_image(path, tw, th).map_err(|mut e| {
                e.what = format!("image `{}` has tiles of {tw}x{th} pixels", path.display());
                FilmError::Limit(e)
            })?;
        }
    }
    // Several layers together are bounded like one image of their summed pixels.
    let limit = crate::limits::current().image_pixels;
    if total > limit {
        return Err(FilmError::Limit(crate::limits::Exceeded {
            what: format!(
                "image `{}` has {} layers of {total} pixels in all",
                path.display(),
                meta.headers.len()
            ),
            limit: format!("{limit} pixels"),
            flag: Some("--max-image-pixels"),
        }));
    }
    Ok(())
}

/// Decodes a PNG (8 or 16 bits, any colour type) after checking its declared size against
/// the image limits, and with the decoder's own allocation bounded by them.
pub fn decode_png(bytes: &[u8], path: &Path) -> Result<image::DynamicImage, FilmError> {
    let codec = |e: image::ImageError| FilmError::Codec {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let reader = || {
        let mut r =
            image::ImageReader::with_format(std::io::Cursor::new(bytes), image::ImageFormat::Png);
        let mut limits = image::Limits::default();
        let side = crate::limits::MAX_IMAGE_SIDE as u32;
        limits.max_image_width = Some(side);
        limits.max_image_height = Some(side);
        // Four channels of 16 bits, and as much again for the conversion that follows.
        limits.max_alloc = Some(crate::limits::current().image_pixels.saturating_mul(16));
        r.limits(limits);
        r
    };
    let (w, h) = reader().into_dimensions().map_err(codec)?;
    crate::limits::check_image(path, u64::from(w), u64::from(h)).map_err(FilmError::Limit)?;
    reader().decode().map_err(codec)
}

/// The Rec. 709 luminance weights of linear RGB.
const REC709_LUMINANCE: [f64; 3] = [0.2126, 0.7152, 0.0722];

/// The Rec. 709 luminance of a linear RGB value.
pub fn luminance(p: [f32; 3]) -> f32 {
    let [r, g, b] = REC709_LUMINANCE.map(|w| w as f32);
    r * p[0] + g * p[1] + b * p[2]
}

/// [`luminance`] in double precision, for sums and medians over many pixels.
pub fn luminance_f64(p: [f32; 3]) -> f64 {
    let [r, g, b] = REC709_LUMINANCE;
    r * f64::from(p[0]) + g * f64::from(p[1]) + b * f64::from(p[2])
}

/// The sRGB transfer curve (IEC 61966-2-1) of a linear value in [0, 1]: display-referred, in
/// [0, 1].
pub fn srgb_curve(x: f32) -> f32 {
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// The sRGB transfer curve of a value clamped to [0, 1], to 8 bits: for display, and the
/// tone mapping the perceptual metrics see. NaN gives 0 (`as` saturates it).
pub fn srgb_encode(x: f32) -> u8 {
    (srgb_curve(x.clamp(0.0, 1.0)) * 255.0 + 0.5) as u8
}

impl Image {
    /// A black image.
    pub fn new(width: usize, height: usize) -> Image {
        Image {
            width,
            height,
            pixels: vec![[0.0; 3]; width * height],
        }
    }

    /// Pixel at column `x`, row `y`.
    pub fn get(&self, x: usize, y: usize) -> [f32; 3] {
        self.pixels[y * self.width + x]
    }

    /// Mean of each channel over the image (f64 accumulation).
    pub fn mean_rgb(&self) -> [f64; 3] {
        let mut s = [0.0f64; 3];
        for p in &self.pixels {
            for c in 0..3 {
                s[c] += f64::from(p[c]);
            }
        }
        let n = self.pixels.len().max(1) as f64;
        s.map(|v| v / n)
    }

    /// Mean squared difference over all pixels and channels.
    pub fn mse(&self, other: &Image) -> f64 {
        assert_eq!((self.width, self.height), (other.width, other.height));
        let mut s = 0.0f64;
        for (a, b) in self.pixels.iter().zip(&other.pixels) {
            for c in 0..3 {
                let d = f64::from(a[c]) - f64::from(b[c]);
                s += d * d;
            }
        }
        s / (3 * self.pixels.len().max(1)) as f64
    }

    /// Mean of all pixel values (all channels).
    pub fn mean(&self) -> f64 {
        self.mean_rgb().iter().sum::<f64>() / 3.0
    }

    /// True when every value is finite.
    pub fn all_finite(&self) -> bool {
        self.pixels.iter().flatten().all(|v| v.is_finite())
    }

    /// Reads the first RGB(A) layer of an EXR file (alpha is ignored). The file is read
    /// within the input limit and its headers checked against the image limits before any
    /// pixel is allocated.
    pub fn read_exr(path: &Path) -> Result<Image, FilmError> {
        let bytes = read_input(path)?;
        Image::decode_exr(&bytes, path)
    }

    /// Decodes the first RGB(A) layer of an EXR file's contents (alpha is ignored); `path`
    /// names the file in errors. The headers are checked against the image limits first.
    pub fn decode_exr(bytes: &[u8], path: &Path) -> Result<Image, FilmError> {
        check_exr_size(bytes, path)?;
        Image::decode_exr_from(std::io::Cursor::new(bytes), path)
    }

    fn decode_exr_from(
        reader: impl std::io::Read + std::io::Seek,
        path: &Path,
    ) -> Result<Image, FilmError> {
        use exr::prelude::{ReadChannels as _, ReadLayers as _};
        let image = exr::prelude::read()
            .no_deep_data()
            .largest_resolution_level()
            .rgba_channels(
                |res, _| Image::new(res.width(), res.height()),
                |img: &mut Image, pos, (r, g, b, _a): (f32, f32, f32, f32)| {
                    let w = img.width;
                    img.pixels[pos.y() * w + pos.x()] = [r, g, b];
                },
            )
            .first_valid_layer()
            .all_attributes()
            .from_buffered(reader)
            .map_err(|e| FilmError::Codec {
                path: path.to_path_buf(),
                message: e.to_string(),
            })?;
        Ok(image.layer_data.channel_data.pixels)
    }

    /// The channel names of an EXR file's first layer, to check its layout before reading.
    pub fn exr_channels(path: &Path) -> Result<Vec<String>, FilmError> {
        let (file, _) = crate::limits::open_file(path).map_err(|e| FilmError::Io {
            path: path.to_path_buf(),
            source: e.into(),
        })?;
        let meta = exr::meta::MetaData::read_from_unbuffered(file, false).map_err(|e| match e {
            exr::error::Error::Io(source) => FilmError::Io {
                path: path.to_path_buf(),
                source,
            },
            e => FilmError::Codec {
                path: path.to_path_buf(),
                message: e.to_string(),
            },
        })?;
        Ok(meta
            .headers
            .first()
            .map(|h| h.channels.list.iter().map(|c| c.name.to_string()).collect())
            .unwrap_or_default())
    }

    /// Writes a float32 RGB EXR, atomically.
    pub fn write_exr(&self, path: &Path) -> Result<(), FilmError> {
        let mut out = Outputs::new();
        self.stage_exr(&mut out, path)?;
        out.commit().map(drop)
    }

    /// Stages a float32 RGB EXR in `out` (written when `out` is committed).
    pub fn stage_exr(&self, out: &mut Outputs, path: &Path) -> Result<(), FilmError> {
        use exr::prelude::{SpecificChannels, Vec2, WritableImage};
        let channels = SpecificChannels::rgb(|Vec2(x, y)| {
            let p = self.get(x, y);
            (p[0], p[1], p[2])
        });
        out.stage(path, |file| {
            exr::prelude::Image::from_encoded_channels(
                (self.width, self.height),
                EXR_ENCODING,
                channels,
            )
            .write()
            .to_buffered(file)
            .map_err(|e| e.to_string())
        })
    }

    /// The image as a screen shows it: 8-bit sRGB of values clamped to [0, 1], 3 bytes a
    /// pixel, no tone mapping.
    pub fn to_srgb8(&self) -> Vec<u8> {
        self.pixels
            .iter()
            .flatten()
            .map(|&v| srgb_encode(v))
            .collect()
    }

    /// Writes an 8-bit sRGB PNG (values clamped to [0, 1], no tone mapping).
    pub fn write_png(&self, path: &Path) -> Result<(), FilmError> {
        write_rgb8_png(path, self.width, self.height, self.to_srgb8())
    }

    /// Stages an 8-bit sRGB PNG in `out`.
    pub fn stage_png(&self, out: &mut Outputs, path: &Path) -> Result<(), FilmError> {
        stage_rgb8_png(out, path, self.width, self.height, self.to_srgb8())
    }
}

/// Writes 8-bit RGB bytes (row-major, 3 a pixel) as a PNG, atomically.
pub fn write_rgb8_png(
    path: &Path,
    width: usize,
    height: usize,
    bytes: Vec<u8>,
) -> Result<(), FilmError> {
    let mut out = Outputs::new();
    stage_rgb8_png(&mut out, path, width, height, bytes)?;
    out.commit().map(drop)
}

/// Stages 8-bit RGB bytes (row-major, 3 a pixel) as a PNG in `out`.
pub fn stage_rgb8_png(
    out: &mut Outputs,
    path: &Path,
    width: usize,
    height: usize,
    bytes: Vec<u8>,
) -> Result<(), FilmError> {
    let buffer =
        image::RgbImage::from_raw(width as u32, height as u32, bytes).ok_or_else(|| {
            FilmError::Codec {
                path: path.to_path_buf(),
                message: "image size overflow".to_string(),
            }
        })?;
    out.stage(path, |file| {
        buffer
            .write_to(file, image::ImageFormat::Png)
            .map_err(|e| e.to_string())
    })
}

/// Where the tracer puts radiance: one call per contribution of a path to its pixel.
pub trait Splat {
    /// Adds `value` (already weighted by throughput and MIS) to pixel `pixel` (row-major
    /// index in the full image).
    fn splat(&mut self, pixel: u32, value: Vec3);
}

/// Sums of contributions over a rectangle of the image, in f64 so that adding many small
/// contributions loses nothing and the order of summation barely matters.
#[derive(Clone, Debug)]
pub struct Film {
    /// Full image width (pixel indices are row-major in the full image).
    pub image_width: u32,
    /// Left column of the rectangle.
    pub x0: u32,
    /// Top row of the rectangle.
    pub y0: u32,
    /// Rectangle width.
    pub width: u32,
    /// Rectangle height.
    pub height: u32,
    /// Row-major sums over the rectangle.
    pub sums: Vec<[f64; 3]>,
}

impl Film {
    /// A zeroed film over the rectangle (x0, y0, width, height) of an image `image_width` wide.
    pub fn new(image_width: u32, x0: u32, y0: u32, width: u32, height: u32) -> Film {
        Film {
            image_width,
            x0,
            y0,
            width,
            height,
            sums: vec![[0.0; 3]; (width * height) as usize],
        }
    }

    /// Adds another film of the same rectangle.
    pub fn add(&mut self, other: &Film) {
        for (a, b) in self.sums.iter_mut().zip(&other.sums) {
            for c in 0..3 {
                a[c] += b[c];
            }
        }
    }

    /// Writes sums / `count` into the matching rectangle of `image`.
    pub fn resolve_into(&self, image: &mut Image, count: f64) {
        for y in 0..self.height {
            for x in 0..self.width {
                let s = self.sums[(y * self.width + x) as usize];
                let i = (self.y0 + y) as usize * image.width + (self.x0 + x) as usize;
                image.pixels[i] = s.map(|v| (v / count) as f32);
            }
        }
    }
}

impl Film {
    /// Writes each pixel's sums / `count(pixel)` (row-major index in the full image) into
    /// the matching rectangle of `image`.
    pub fn resolve_counted(&self, image: &mut Image, count: impl Fn(u32) -> f64) {
        for y in 0..self.height {
            for x in 0..self.width {
                let s = self.sums[(y * self.width + x) as usize];
                let pixel = (self.y0 + y) * self.image_width + self.x0 + x;
                let n = count(pixel);
                image.pixels[pixel as usize] = s.map(|v| (v / n) as f32);
            }
        }
    }
}

impl Splat for Film {
    #[inline]
    fn splat(&mut self, pixel: u32, value: Vec3) {
        let (x, y) = (pixel % self.image_width, pixel / self.image_width);
        let (lx, ly) = (x.wrapping_sub(self.x0), y.wrapping_sub(self.y0));
        debug_assert!(
            lx < self.width && ly < self.height,
            "splat outside the film"
        );
        let s = &mut self.sums[(ly * self.width + lx) as usize];
        s[0] += f64::from(value.x);
        s[1] += f64::from(value.y);
        s[2] += f64::from(value.z);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exr_round_trip_is_exact_and_png_is_written() {
        let dir = std::env::temp_dir().join(format!("crex-film-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut img = Image::new(5, 3);
        for (i, p) in img.pixels.iter_mut().enumerate() {
            *p = [i as f32 * 0.37, 1.0 / (i as f32 + 1.0), 1e-3 * i as f32];
        }
        let exr = dir.join("a.exr");
        img.write_exr(&exr).unwrap();
        assert_eq!(Image::read_exr(&exr).unwrap(), img);
        let png = dir.join("a.png");
        img.write_png(&png).unwrap();
        assert!(std::fs::metadata(&png).unwrap().len() > 0);
        // No temporary file is left behind.
        let names: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
        assert_eq!(names.len(), 2);
        assert!(Image::read_exr(&dir.join("missing.exr")).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Whether every layer of the EXR at `path` declares its blocks in increasing order, and
    /// whether its chunks are stored in that order.
    fn exr_blocks_in_increasing_order(path: &Path) -> (bool, bool) {
        use exr::block::chunk::CompressedBlock;
        use exr::prelude::LineOrder;
        let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
        let reader = exr::block::read(file, true).unwrap();
        let headers = reader.headers().to_vec();
        let declared = headers
            .iter()
            .all(|h| h.line_order == LineOrder::Increasing);
        let increasing: Vec<_> = headers
            .iter()
            .enumerate()
            .flat_map(|(layer, h)| {
                h.blocks_increasing_y_order()
                    .map(move |block| (layer, block.location))
            })
            .collect();
        let stored: Vec<_> = reader
            .all_chunks(true)
            .unwrap()
            .map(|chunk| {
                let chunk = chunk.unwrap();
                match chunk.compressed_block {
                    CompressedBlock::Tile(tile) => (chunk.layer_index, tile.coordinates),
                    other => panic!("a flat image is tiled, not {other:?}"),
                }
            })
            .collect();
        (declared, stored == increasing)
    }

    #[test]
    fn exr_files_store_their_tiles_in_a_fixed_order() {
        // Twenty tiles that compress at different speeds (flat ones to a few runs, noisy ones
        // not at all), so that compression threads may finish them out of order. Unless the
        // file declares an order, `exr` writes the tiles as they finish, and the same pixels
        // can give different files; with one declared it sorts them. The declaration is
        // checked as well as the stored order, since one write can come out sorted by luck.
        let dir = std::env::temp_dir().join(format!("crex-film-order-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut img = Image::new(300, 200);
        let mut state = 1u32;
        for (i, p) in img.pixels.iter_mut().enumerate() {
            let (x, y) = (i % 300, i / 300);
            *p = if (x / 64 + y / 64) % 2 == 0 {
                [0.25; 3]
            } else {
                state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                [state as f32, (state >> 8) as f32, (state >> 16) as f32]
            };
        }
        let rgb = dir.join("rgb.exr");
        img.write_exr(&rgb).unwrap();
        let layered = dir.join("layers.exr");
        let extra = vec![("importance.Y".to_string(), vec![0.5; 300 * 200])];
        let mut out = Outputs::new();
        crate::aov::stage_exr_with_layers(&mut out, &img, &extra, &layered).unwrap();
        out.commit().unwrap();
        for path in [&rgb, &layered] {
            assert_eq!(
                exr_blocks_in_increasing_order(path),
                (true, true),
                "{path:?}"
            );
        }
        assert_eq!(Image::read_exr(&rgb).unwrap(), img);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn luminance_weights_are_rec709_in_either_precision() {
        // The weights rounded to f32 are the f32 literals, so both precisions weigh alike.
        let unit = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let weights = [0.2126f32, 0.7152, 0.0722];
        for (p, w) in unit.into_iter().zip(weights) {
            assert_eq!(luminance(p), w);
            assert_eq!(luminance_f64(p) as f32, w);
        }
        let p = [0.3, 2.5, 0.01];
        assert_eq!(luminance(p), 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]);
        let q = p.map(f64::from);
        assert_eq!(
            luminance_f64(p),
            0.2126 * q[0] + 0.7152 * q[1] + 0.0722 * q[2]
        );
    }

    #[test]
    fn srgb_curve_endpoints() {
        assert_eq!(srgb_encode(0.0), 0);
        assert_eq!(srgb_encode(1.0), 255);
        assert_eq!(srgb_encode(7.0), 255);
        assert_eq!(srgb_encode(f32::NAN), 0);
        assert_eq!(srgb_encode(0.5), 188);
        assert_eq!(srgb_encode(f32::INFINITY), 255);
        assert_eq!(srgb_curve(0.0), 0.0);
        assert_eq!(srgb_curve(0.003_130_8), 12.92 * 0.003_130_8);
        assert!((srgb_curve(1.0) - 1.0).abs() < 1e-6);
    }
}
