//! Importance maps: one value in [0, 1] per pixel ([`ImportanceMap`]), read by the `{ }`
//! masks.
//!
//! Sources ([`source::Source`], as named by `crex render --importance`): a
//! map read from a file ([`read_map`]: a grey PNG of 8 or 16 bits, or an
//! EXR, resampled to the image and clamped to [0, 1]), the bottom-up
//! [`saliency`](saliency()) of the [`snapshot`](mod@snapshot), the [`task`] map of tagged objects with
//! its foveal fall-off, and their maximum or weighted mean.

mod map;
pub mod object;
pub mod saliency;
pub mod snapshot;
pub mod source;
pub mod task;

pub use map::{ImportanceMap, MapError};
pub use saliency::{Map, saliency};
pub use snapshot::{Snapshot, measured_snapshot, saliency_importance, saliency_of, snapshot};
pub use source::{Context, Evaluated, Source};
pub use task::Viewing;

use crate::film::{FilmError, Image};
use std::fmt;
use std::path::{Path, PathBuf};

#[derive(Debug)]
pub enum ImportanceError {
    /// The file could not be read or decoded.
    Read { path: PathBuf, message: String },
    /// A NaN or an infinity (in any channel), which has no importance to clamp to.
    NotFinite {
        path: PathBuf,
        x: usize,
        y: usize,
        value: f32,
    },
    /// The image could not be read or decoded, or is beyond a limit.
    Decode(FilmError),
    /// The file could not be written.
    Write(FilmError),
    /// Neither `.png` nor `.exr`.
    Format { path: PathBuf },
    /// A source that cannot be evaluated for this scene (e.g. a task tag
    /// that names no object), with the reason.
    Invalid(String),
    /// The snapshot could not be rendered.
    Render(crate::render::RenderError),
}

impl fmt::Display for ImportanceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ImportanceError::Read { path, message } => write!(f, "{}: {message}", path.display()),
            ImportanceError::NotFinite { path, x, y, value } => write!(
                f,
                "{}: pixel ({x}, {y}) has the value {value}; an importance map needs finite \
                 numbers (finite values outside [0, 1] are clamped)",
                path.display()
            ),
            ImportanceError::Write(e) | ImportanceError::Decode(e) => write!(f, "{e}"),
            ImportanceError::Invalid(message) => f.write_str(message),
            ImportanceError::Render(e) => write!(f, "the snapshot: {e}"),
            ImportanceError::Format { path } => {
                write!(
                    f,
                    "{}: an importance map or image is a .png or an .exr",
                    path.display()
                )
            }
        }
    }
}

impl std::error::Error for ImportanceError {}

fn kind(path: &Path) -> Option<&'static str> {
    match path.extension()?.to_str()?.to_ascii_lowercase().as_str() {
        "png" => Some("png"),
        "exr" => Some("exr"),
        _ => None,
    }
}

fn read_err(path: &Path, e: impl fmt::Display) -> ImportanceError {
    ImportanceError::Read {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Reads an importance map at its own resolution. PNG values are used as
/// they are (0 to the largest code value), EXR values as numbers (the
/// luminance of RGB, which is the value itself for a grey map); NaN is an
/// error, everything else is clamped to [0, 1].
pub fn read_map(path: &Path) -> Result<Map, ImportanceError> {
    let (width, height, values) = match kind(path) {
        Some("png") => {
            let bytes = crate::film::read_input(path).map_err(ImportanceError::Decode)?;
            let img = crate::film::decode_png(&bytes, path)
                .map_err(ImportanceError::Decode)?
                .to_luma32f();
            let (w, h) = img.dimensions();
            (w as usize, h as usize, img.into_raw())
        }
        Some(_) => read_exr_map(path)?,
        None => {
            return Err(ImportanceError::Format {
                path: path.to_path_buf(),
            });
        }
    };
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(ImportanceError::NotFinite {
            path: path.to_path_buf(),
            x: i % width.max(1),
            y: i / width.max(1),
            value: values[i],
        });
    }
    Ok(Map {
        width,
        height,
        data: values.into_iter().map(|v| v.clamp(0.0, 1.0)).collect(),
    })
}

/// An EXR map's values: the luminance of R, G, B when it has them (a channel that is not
/// finite makes the value not finite, so it is refused rather than blended), else its `Y`
/// channel, else its only channel.
fn read_exr_map(path: &Path) -> Result<(usize, usize, Vec<f32>), ImportanceError> {
    use exr::prelude::*;
    let bytes = crate::film::read_input(path).map_err(ImportanceError::Decode)?;
    crate::film::check_exr_size(&bytes, path).map_err(ImportanceError::Decode)?;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(&bytes[..]))
        .map_err(|e| read_err(path, e))?;
    let layer = image.layer_data;
    let (w, h) = (layer.size.0, layer.size.1);
    let channel = |name: &str| {
        layer
            .channel_data
            .list
            .iter()
            .find(|c| c.name == *name)
            .map(|c| c.sample_data.values_as_f32().collect::<Vec<f32>>())
    };
    let list = &layer.channel_data.list;
    let values = match (channel("R"), channel("G"), channel("B")) {
        (Some(r), Some(g), Some(b)) => r
            .iter()
            .zip(&g)
            .zip(&b)
            .map(|((&r, &g), &b)| {
                if r.is_finite() && g.is_finite() && b.is_finite() {
                    crate::film::luminance([r, g, b])
                } else {
                    [r, g, b].into_iter().find(|v| !v.is_finite()).unwrap_or(r)
                }
            })
            .collect(),
        _ => match channel("Y") {
            Some(y) => y,
            None if list.len() == 1 => list[0].sample_data.values_as_f32().collect(),
            None => {
                let names: Vec<String> = list.iter().map(|c| c.name.to_string()).collect();
                return Err(read_err(
                    path,
                    format!(
                        "has channels [{}]; an importance map needs R, G, B, or Y, or one channel",
                        names.join(", ")
                    ),
                ));
            }
        },
    };
    Ok((w, h, values))
}

/// The map at the image's size (bilinear, pixel centres aligned), clamped.
pub fn for_image(map: &Map, width: usize, height: usize) -> Vec<f32> {
    map.resample(width, height)
        .data
        .into_iter()
        .map(|v| v.clamp(0.0, 1.0))
        .collect()
}

/// An image as saliency sees it: display-referred RGB in [0, 1]. PNG values
/// are already display-referred; EXR (linear radiance) is clamped and put
/// through the sRGB curve, as a screen would show it.
pub fn read_display_rgb(path: &Path) -> Result<(Vec<[f32; 3]>, usize, usize), ImportanceError> {
    match kind(path) {
        Some("png") => {
            let bytes = crate::film::read_input(path).map_err(ImportanceError::Decode)?;
            let img = crate::film::decode_png(&bytes, path)
                .map_err(ImportanceError::Decode)?
                .to_rgb32f();
            let (w, h) = img.dimensions();
            let px = img.pixels().map(|p| p.0).collect();
            Ok((px, w as usize, h as usize))
        }
        Some(_) => {
            let img = Image::read_exr(path).map_err(ImportanceError::Decode)?;
            Ok((display(&img), img.width, img.height))
        }
        None => Err(ImportanceError::Format {
            path: path.to_path_buf(),
        }),
    }
}

/// A rendered image as a screen shows it (clamped, sRGB curve).
pub fn display(img: &Image) -> Vec<[f32; 3]> {
    let curve = |x: f32| {
        crate::film::srgb_curve(if x.is_finite() {
            x.clamp(0.0, 1.0)
        } else {
            0.0
        })
    };
    img.pixels
        .iter()
        .map(|p| [curve(p[0]), curve(p[1]), curve(p[2])])
        .collect()
}

/// Writes a map atomically: a 16-bit grey PNG or a grey float EXR.
pub fn write_map(map: &Map, path: &Path) -> Result<(), ImportanceError> {
    let mut out = crate::output::Outputs::new();
    stage_map(&mut out, map, path)?;
    out.commit().map(drop).map_err(ImportanceError::Write)
}

/// Stages a map in `out`: a 16-bit grey PNG or a grey float EXR.
pub fn stage_map(
    out: &mut crate::output::Outputs,
    map: &Map,
    path: &Path,
) -> Result<(), ImportanceError> {
    match kind(path) {
        Some("png") => {
            let codes: Vec<u16> = map
                .data
                .iter()
                .map(|v| (v.clamp(0.0, 1.0) * 65535.0 + 0.5) as u16)
                .collect();
            let buffer = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_raw(
                map.width as u32,
                map.height as u32,
                codes,
            )
            .ok_or_else(|| read_err(path, "map size overflow"))?;
            out.stage(path, |file| {
                buffer
                    .write_to(file, image::ImageFormat::Png)
                    .map_err(|e| e.to_string())
            })
            .map_err(ImportanceError::Write)
        }
        Some(_) => {
            let mut img = Image::new(map.width, map.height);
            for (p, &v) in img.pixels.iter_mut().zip(&map.data) {
                *p = [v; 3];
            }
            img.stage_exr(out, path).map_err(ImportanceError::Write)
        }
        None => Err(ImportanceError::Format {
            path: path.to_path_buf(),
        }),
    }
}

#[cfg(test)]
mod file_tests {
    use super::*;

    fn dir() -> PathBuf {
        let d = std::env::temp_dir().join(format!("crex-importance-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn maps_round_trip_through_png_and_exr_and_resample() {
        let map = Map {
            width: 4,
            height: 2,
            data: vec![0.0, 0.25, 0.5, 1.0, 1.0, 0.5, 0.25, 0.0],
        };
        for ext in ["png", "exr"] {
            let path = dir().join(format!("ramp.{ext}"));
            write_map(&map, &path).unwrap();
            let back = read_map(&path).unwrap();
            assert_eq!((back.width, back.height), (4, 2));
            for (a, b) in back.data.iter().zip(&map.data) {
                assert!((a - b).abs() < 1e-4, "{ext}: {a} vs {b}");
            }
            let big = for_image(&back, 8, 4);
            assert_eq!(big.len(), 32);
            assert!(big.iter().all(|v| (0.0..=1.0).contains(v)));
        }
    }

    #[test]
    fn nan_is_an_error_and_out_of_range_values_are_clamped() {
        let path = dir().join("bad.exr");
        let mut img = Image::new(3, 1);
        img.pixels = vec![[f32::NAN; 3], [2.0; 3], [-1.0; 3]];
        img.write_exr(&path).unwrap();
        let e = read_map(&path).expect_err("NaN refused").to_string();
        assert!(e.contains("(0, 0)") && e.contains("NaN"), "{e}");
        img.pixels[0] = [0.5; 3];
        img.write_exr(&path).unwrap();
        assert_eq!(read_map(&path).unwrap().data, vec![0.5, 1.0, 0.0]);
        assert!(read_map(&dir().join("missing.png")).is_err());
        assert!(matches!(
            read_map(&dir().join("map.jpg")),
            Err(ImportanceError::Format { .. })
        ));
    }
}
