//! Image textures: diffuse reflectance read from a PNG, JPEG or EXR file (an MTL `map_Kd`, a
//! Mitsuba `bitmap`), looked up by bilinear filtering with a wrap mode.
//!
//! Conventions (the reference's `bitmap`): texture coordinates (u, v) put texel (x, y) of a
//! W × H image — row 0 the top row of the file — at the centre u = (x + ½)/W, v = (y + ½)/H,
//! so v grows downwards through the file; loaders convert other conventions (an OBJ `vt` has
//! v growing upwards) when they read the coordinates. 8-bit images are sRGB-encoded and
//! decoded to linear on load, unless the scene asks for raw values; 16-bit PNGs are decoded
//! the same way, EXR values are linear as stored.
//!
//! The file's declared size is checked before any pixel is decoded: a side of zero or beyond
//! [`MAX_TEXTURE_SIDE`], or more than [`MAX_TEXTURE_TEXELS`] texels, is refused.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3};

use super::{Files, SceneError};

/// The largest texture side accepted.
pub const MAX_TEXTURE_SIDE: u64 = 32_768;
/// The most texels a texture may have (2²⁸: 3 GiB of f32 RGB at the limit).
pub const MAX_TEXTURE_TEXELS: u64 = 1 << 28;

/// What happens to coordinates outside [0, 1].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Wrap {
    /// Tiled: the coordinate modulo 1 (the default of both MTL and the reference).
    Repeat,
    /// Tiled with every other tile mirrored.
    Mirror,
    /// The edge texel continues outwards.
    Clamp,
}

/// A linear RGB texture.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    /// The file it was read from, for messages.
    pub path: PathBuf,
    width: usize,
    height: usize,
    /// Row-major, row 0 the top row of the file.
    texels: Vec<Vec3>,
    wrap: Wrap,
}

fn error(path: &Path, message: impl Into<String>) -> SceneError {
    SceneError::Format {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// Refuses a declared image size before anything is allocated for its pixels.
pub fn check_size(path: &Path, width: u64, height: u64) -> Result<(), SceneError> {
    if width == 0 || height == 0 {
        return Err(error(
            path,
            format!("the image is {width}x{height}: a texture needs at least one texel"),
        ));
    }
    if width > MAX_TEXTURE_SIDE || height > MAX_TEXTURE_SIDE {
        return Err(error(
            path,
            format!(
                "the image is {width}x{height}: a texture side may be at most {MAX_TEXTURE_SIDE}"
            ),
        ));
    }
    if width * height > MAX_TEXTURE_TEXELS {
        return Err(error(
            path,
            format!(
                "the image is {width}x{height}: a texture may have at most {MAX_TEXTURE_TEXELS} texels"
            ),
        ));
    }
    // The process-wide limit on every image read (`--max-image-pixels`) holds for textures.
    crate::limits::check_image(path, width, height).map_err(|e| SceneError::Invalid(e.to_string()))
}

impl Texture {
    /// A texture from linear texels (row-major, row 0 at the top).
    pub fn from_texels(
        path: PathBuf,
        width: usize,
        height: usize,
        texels: Vec<Vec3>,
        wrap: Wrap,
    ) -> Result<Texture, SceneError> {
        check_size(&path, width as u64, height as u64)?;
        if texels.len() != width * height {
            return Err(error(&path, "texel count does not match the size"));
        }
        if texels.iter().any(|t| !t.is_finite()) {
            return Err(error(&path, "the image has non-finite texels"));
        }
        Ok(Texture {
            path,
            width,
            height,
            texels,
            wrap,
        })
    }

    /// Reads an image file of `files`: EXR by its extension, PNG and JPEG by their contents.
    /// `raw` keeps 8- and 16-bit values as they are instead of decoding sRGB.
    pub fn read(files: Files, path: &Path, wrap: Wrap, raw: bool) -> Result<Texture, SceneError> {
        let bytes = files.read(path).map_err(|source| SceneError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let is_exr = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
        let (width, height, texels) = if is_exr {
            decode_exr(path, &bytes)?
        } else {
            decode_image(path, &bytes, raw)?
        };
        Texture::from_texels(path.to_path_buf(), width, height, texels, wrap)
    }

    /// Width and height in texels.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// The texel at integer coordinates, wrapped.
    fn texel(&self, x: i64, y: i64) -> Vec3 {
        let wrap = |i: i64, n: usize| -> usize {
            let n = n as i64;
            match self.wrap {
                Wrap::Repeat => i.rem_euclid(n) as usize,
                Wrap::Clamp => i.clamp(0, n - 1) as usize,
                Wrap::Mirror => {
                    let m = i.rem_euclid(2 * n);
                    (if m < n { m } else { 2 * n - 1 - m }) as usize
                }
            }
        };
        self.texels[wrap(y, self.height) * self.width + wrap(x, self.width)]
    }

    /// Bilinear lookup at `uv` (see the module documentation for the convention).
    pub fn eval(&self, uv: Vec2) -> Vec3 {
        let x = uv.x * self.width as f32 - 0.5;
        let y = uv.y * self.height as f32 - 0.5;
        // Coordinates far outside [0, 1] (or NaN, which casts to 0) land on some texel:
        // clamped to ±2^40 texels, beyond which an f32 has no fractional part anyway.
        let limit = (1u64 << 40) as f32;
        let (x, y) = (x.clamp(-limit, limit), y.clamp(-limit, limit));
        let (fx, fy) = (x.floor(), y.floor());
        let (wx, wy) = (x - fx, y - fy);
        let (ix, iy) = (fx as i64, fy as i64);
        let top = self.texel(ix, iy) * (1.0 - wx) + self.texel(ix + 1, iy) * wx;
        let bottom = self.texel(ix, iy + 1) * (1.0 - wx) + self.texel(ix + 1, iy + 1) * wx;
        let v = top * (1.0 - wy) + bottom * wy;
        if v.is_finite() { v } else { Vec3::ZERO }
    }

    /// A hash of the size, wrap mode and texels, for the scene's fingerprint.
    pub fn hash_into(&self, h: &mut impl std::hash::Hasher) {
        use std::hash::Hash;
        (self.width, self.height, self.wrap as u8).hash(h);
        for t in &self.texels {
            t.to_array().map(f32::to_bits).hash(h);
        }
    }
}

fn decode_exr(path: &Path, bytes: &[u8]) -> Result<(usize, usize, Vec<Vec3>), SceneError> {
    // The header first: its size is checked before the pixels are allocated.
    let meta = exr::meta::MetaData::read_from_buffered(Cursor::new(bytes), false)
        .map_err(|e| error(path, format!("not a readable EXR image: {e}")))?;
    let header = meta
        .headers
        .first()
        .ok_or_else(|| error(path, "the EXR file has no image"))?;
    let size = header.layer_size;
    check_size(path, size.width() as u64, size.height() as u64)?;
    let image = crate::film::Image::decode_exr(bytes, path)
        .map_err(|e| error(path, format!("not a readable EXR image: {e}")))?;
    let texels = image.pixels.iter().map(|p| Vec3::from_array(*p)).collect();
    Ok((image.width, image.height, texels))
}

fn decode_image(
    path: &Path,
    bytes: &[u8],
    raw: bool,
) -> Result<(usize, usize, Vec<Vec3>), SceneError> {
    let reader = image::ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| error(path, e.to_string()))?;
    if reader.format().is_none() {
        return Err(error(
            path,
            "not a PNG, JPEG or EXR image (EXR files must end in .exr)",
        ));
    }
    let (w, h) = reader
        .into_dimensions()
        .map_err(|e| error(path, format!("unreadable image header: {e}")))?;
    check_size(path, u64::from(w), u64::from(h))?;
    let mut reader = image::ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| error(path, e.to_string()))?;
    // The size is checked; the decoder's own limits would refuse large images we accept.
    reader.no_limits();
    let decoded = reader
        .decode()
        .map_err(|e| error(path, format!("cannot decode the image: {e}")))?;
    let decode = |c: f32| if raw { c } else { srgb_to_linear(c) };
    let rgb = decoded.to_rgb32f();
    let texels = rgb
        .pixels()
        .map(|p| Vec3::new(decode(p[0]), decode(p[1]), decode(p[2])))
        .collect();
    Ok((w as usize, h as usize, texels))
}

/// The sRGB transfer function's inverse (IEC 61966-2-1), the inverse of [`crate::film::srgb_curve`].
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::film::srgb_curve;

    fn texture(wrap: Wrap) -> Texture {
        // 2 × 2: red, green / blue, white.
        let texels = vec![Vec3::X, Vec3::Y, Vec3::Z, Vec3::ONE];
        Texture::from_texels("t.png".into(), 2, 2, texels, wrap).unwrap()
    }

    #[test]
    fn texel_centres_return_their_texel_and_midpoints_blend() {
        let t = texture(Wrap::Repeat);
        assert_eq!(t.eval(Vec2::new(0.25, 0.25)), Vec3::X);
        assert_eq!(t.eval(Vec2::new(0.75, 0.25)), Vec3::Y);
        assert_eq!(t.eval(Vec2::new(0.25, 0.75)), Vec3::Z);
        assert_eq!(t.eval(Vec2::new(0.5, 0.25)), Vec3::new(0.5, 0.5, 0.0));
        assert!((t.eval(Vec2::new(0.5, 0.5)) - Vec3::splat(0.5)).length() < 1e-6);
    }

    #[test]
    fn wrap_modes_differ_outside_the_unit_square() {
        // One texel beyond the right edge, at the centre of the top row.
        let uv = Vec2::new(1.25, 0.25);
        assert_eq!(texture(Wrap::Repeat).eval(uv), Vec3::X);
        assert_eq!(texture(Wrap::Clamp).eval(uv), Vec3::Y);
        assert_eq!(texture(Wrap::Mirror).eval(uv), Vec3::Y);
        assert_eq!(texture(Wrap::Mirror).eval(Vec2::new(1.75, 0.25)), Vec3::X);
        // Far away and NaN stay finite.
        assert!(
            texture(Wrap::Repeat)
                .eval(Vec2::new(1e30, f32::NAN))
                .is_finite()
        );
    }

    #[test]
    fn srgb_decoding_inverts_the_encoding_curve() {
        for i in 0..=255 {
            let c = i as f32 / 255.0;
            assert!((srgb_curve(srgb_to_linear(c)) - c).abs() < 1e-5);
        }
        assert_eq!(srgb_to_linear(1.0), 1.0);
    }

    #[test]
    fn zero_and_absurd_sizes_are_refused() {
        let p = Path::new("t.png");
        assert!(check_size(p, 0, 5).unwrap_err().to_string().contains("0x5"));
        assert!(check_size(p, 40_000, 1).is_err());
        assert!(check_size(p, 32_768, 32_768).is_err());
        assert!(check_size(p, 4096, 2048).is_ok());
        // Beyond the process-wide image limit, the error names the flag that raises it.
        let e = check_size(p, 4096, 4096).unwrap_err().to_string();
        assert!(e.contains("--max-image-pixels"), "{e}");
    }

    #[test]
    fn a_png_header_claiming_a_huge_image_is_refused_before_decoding() {
        // A PNG signature and IHDR of 100000 × 100000 pixels, without any pixel data.
        let mut png = b"\x89PNG\r\n\x1a\n\0\0\0\x0dIHDR".to_vec();
        png.extend(100_000u32.to_be_bytes());
        png.extend(100_000u32.to_be_bytes());
        png.extend([8, 2, 0, 0, 0]);
        let crc = crc32(&png[12..]);
        png.extend(crc.to_be_bytes());
        png.extend(b"\0\0\0\0IDAT");
        png.extend(crc32(b"IDAT").to_be_bytes());
        png.extend(b"\0\0\0\0IEND");
        png.extend(crc32(b"IEND").to_be_bytes());
        let (_, _, _) = match decode_image(Path::new("huge.png"), &png, false) {
            Err(e) => {
                let m = e.to_string();
                assert!(m.contains("100000x100000") && m.contains("huge.png"), "{m}");
                return;
            }
            Ok(t) => t,
        };
        panic!("a 10^10-texel header was accepted");
    }

    fn crc32(bytes: &[u8]) -> u32 {
        let mut crc = 0xFFFF_FFFFu32;
        for &b in bytes {
            crc ^= u32::from(b);
            for _ in 0..8 {
                crc = if crc & 1 != 0 {
                    (crc >> 1) ^ 0xEDB8_8320
                } else {
                    crc >> 1
                };
            }
        }
        !crc
    }
}
