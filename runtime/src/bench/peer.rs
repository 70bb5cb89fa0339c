//! A peer renderer's images, read into the bench as extra rows.
//!
//! `--peer NAME=DIR` reads `DIR/NAME.json`, the timings file `bench/mitsuba_render.py`
//! writes:
//!
//! ```json
//! {"results": [{"spp": 16, "seconds": 0.41, "cpu_seconds": 0.77}, ...], "repeat": 3}
//! ```
//!
//! and, for each entry, the image `DIR/NAME_sppN.exr` (linear RGB at the bench's size). The
//! peer's numbers are its own measurements on the machine the script ran on; they are
//! comparable with ours only when both ran side by side.

use super::BenchError;
use crate::film::Image;
use std::path::Path;

/// The longest peer timing accepted, in seconds (about four months): a larger one is a
/// broken timings file, not a measurement.
pub const MAX_PEER_SECONDS: f64 = 1e7;

/// A peer's images and timings.
pub struct Peer {
    /// The name its rows are labelled with.
    pub name: String,
    /// Renders its timings are medians of.
    pub repeats: usize,
    /// Its levels, by spp: (spp, wall seconds, CPU seconds, image).
    pub levels: Vec<(u32, f64, f64, Image)>,
}

impl Peer {
    /// Parses `NAME=DIR` and reads everything, checking each image's size and channels.
    pub fn load(spec: &str, size: (u32, u32)) -> Result<Peer, BenchError> {
        let (name, dir) = spec.split_once('=').ok_or_else(|| {
            BenchError(format!(
                "--peer `{spec}`: expected NAME=DIR, e.g. mitsuba=target/mitsuba-cbox"
            ))
        })?;
        let ok_name = !name.is_empty()
            && name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.');
        if !ok_name {
            return Err(BenchError(format!(
                "--peer `{spec}`: the name must be letters, digits, `-`, `_` or `.`"
            )));
        }
        let dir = Path::new(dir);
        let json_path = dir.join(format!("{name}.json"));
        let bad =
            |why: String| BenchError(format!("--peer {name}: `{}`: {why}", json_path.display()));
        let bytes = crate::limits::read_file(&json_path).map_err(|e| bad(e.to_string()))?;
        let text = String::from_utf8(bytes).map_err(|_| bad("not UTF-8 text".into()))?;
        let json: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| bad(format!("not JSON: {e}")))?;
        let results = json
            .get("results")
            .and_then(|r| r.as_array())
            .ok_or_else(|| bad("no `results` list".into()))?;
        if results.is_empty() {
            return Err(bad("`results` is empty".into()));
        }
        let repeats = json
            .get("repeat")
            .and_then(serde_json::Value::as_u64)
            .unwrap_or(1) as usize;
        let mut levels = Vec::new();
        for (i, r) in results.iter().enumerate() {
            let num = |key: &str| {
                r.get(key)
                    .and_then(serde_json::Value::as_f64)
                    .filter(|v| (0.0..=MAX_PEER_SECONDS).contains(v))
                    .ok_or_else(|| {
                        bad(format!(
                            "results[{i}] has no valid `{key}`: a number of seconds from 0 to \
                             {MAX_PEER_SECONDS:e}"
                        ))
                    })
            };
            let spp = r
                .get("spp")
                .and_then(serde_json::Value::as_u64)
                .filter(|&s| s > 0 && s <= u64::from(u32::MAX))
                .ok_or_else(|| bad(format!("results[{i}] has no valid `spp`")))?
                as u32;
            let (seconds, cpu) = (num("seconds")?, num("cpu_seconds")?);
            let image_path = dir.join(format!("{name}_spp{spp}.exr"));
            let image = super::reference::read_rgb_exr(&image_path, &format!("--peer {name}"))?;
            if (image.width as u32, image.height as u32) != size {
                return Err(BenchError(format!(
                    "--peer {name}: `{}` is {}x{} but the render is {}x{} (render the peer at --size {}x{})",
                    image_path.display(),
                    image.width,
                    image.height,
                    size.0,
                    size.1,
                    size.0,
                    size.1
                )));
            }
            levels.push((spp, seconds, cpu, image));
        }
        levels.sort_by_key(|l| l.0);
        Ok(Peer {
            name: name.to_string(),
            repeats,
            levels,
        })
    }
}
