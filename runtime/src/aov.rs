//! Arbitrary output variables of a selective render: the importance map and
//! the *component map* — which `{ }` items each pixel received, colour-coded
//! with a legend (the seed paper's Figure 3, right).
//!
//! The component map is computed from the crex and the importance alone, by
//! the same rule the masks apply (item k of n in `{ }` runs for importance
//! `> (k−1)/n`), so it shows what the plan was asked to do per pixel. The
//! thresholds of all `{ }` groups cut [0, 1] into *bands*
//! [0, t1], (t1, t2], …, (tm, 1]; every pixel of a band receives the same
//! items, so one colour per band says everything.
//!
//! The `snapshot` AOV is the pre-selective snapshot (the seed paper's Figures 3 and 4, left):
//! the image the saliency map is computed from, as `snapshot.R/G/B` layers and a PNG.
//!
//! Files: the EXR gets extra channels in the usual layer-prefix convention
//! (`importance.Y`, `components.R/G/B` beside the image's `R`, `G`, `B`), read
//! by compositing tools as layers; PNGs beside the output show the maps.

use crate::film::{EXR_ENCODING, FilmError, Image, stage_rgb8_png};
use crate::importance::{ImportanceError, ImportanceMap, Map, stage_map};
use crate::output::Outputs;
use ab_glyph::{Font, FontRef, PxScale, ScaleFont, point};
use crex::plan::{Band, BraceGroup, Plan};
use std::path::{Path, PathBuf};

/// Which AOVs a render writes beside its image.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Aovs {
    /// The importance map: layer `importance.Y`, and `NAME.importance.png`.
    pub importance: bool,
    /// The component map: layers `components.R/G/B`, and `NAME.components.png` with a legend.
    pub components: bool,
    /// Samples (rays) per pixel, the q-buffer: layer `qbuffer.Y`, and `NAME.qbuffer.png` with
    /// a legend (rays per pixel, share of pixels).
    pub qbuffer: bool,
    /// The on-screen-distractor map: layer `osd.Y` (1 on OSD pixels), and `NAME.osd.png` with
    /// a legend (each distractor's colour, share of pixels).
    pub osd: bool,
    /// The pre-selective snapshot (see [`crate::importance::snapshot()`]): layers
    /// `snapshot.R/G/B`, and `NAME.snapshot.png`.
    pub snapshot: bool,
    /// The irradiance cache's records: layer `irradiance.Y` (at each record's pixel its
    /// search radius at that pixel's accuracy, in scene units; 0 elsewhere), and
    /// `NAME.irradiance.png` (the records as dots coloured by radius, with a legend).
    pub irradiance: bool,
}

/// What a render produced besides its image, for the `qbuffer`, `osd` and `snapshot` AOVs.
#[derive(Clone, Copy, Debug, Default)]
pub struct AovData<'a> {
    /// Samples rendered per pixel, row-major.
    pub qbuffer: Option<&'a [u32]>,
    /// Per pixel, the distractor it shows (an index into `names`), if any.
    pub osd: Option<&'a [Option<u32>]>,
    /// Names of the distractors, for the legend.
    pub names: &'a [String],
    /// The pre-selective snapshot, at the image's size.
    pub snapshot: Option<&'a Image>,
    /// The irradiance cache's record layer ([`crate::irradiance::IrradianceCache::layer`]).
    pub irradiance: Option<&'a [f32]>,
}

/// The format of an output image, by its file name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputFormat {
    /// Linear float RGB, with the AOVs as extra layers.
    Exr,
    /// sRGB, 8 bits.
    Png,
}

impl OutputFormat {
    /// The format of `path` (`.exr` or `.png`, any case), or `None`.
    pub fn of(path: &Path) -> Option<OutputFormat> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("exr") => Some(OutputFormat::Exr),
            Some("png") => Some(OutputFormat::Png),
            _ => None,
        }
    }
}

/// Why the outputs could not be written.
#[derive(Debug)]
pub enum OutputError {
    /// The image or a layer.
    Film(FilmError),
    /// The importance map's PNG.
    Importance(ImportanceError),
}

impl std::fmt::Display for OutputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            OutputError::Film(e) => e.fmt(f),
            OutputError::Importance(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for OutputError {}

/// `dir/name.exr` → `dir/name.SUFFIX.png`.
pub fn beside(output: &Path, suffix: &str) -> PathBuf {
    let stem = output
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    output.with_file_name(format!("{stem}.{suffix}.png"))
}

/// Writes a render's image to `output` and the AOVs asked for: as layers of the EXR, and
/// as PNGs beside it. Without a map every pixel has importance 1; `data` holds the q-buffer,
/// OSD map and snapshot when they are asked for. Returns the files written: all of them, or on an
/// error none (each is staged, and all are committed together).
pub fn write_outputs(
    output: &Path,
    format: OutputFormat,
    aovs: Aovs,
    image: &Image,
    importance: Option<&ImportanceMap>,
    plan: &Plan,
    data: AovData<'_>,
) -> Result<Vec<PathBuf>, OutputError> {
    let mut out = Outputs::new();
    stage_outputs(
        &mut out, output, format, aovs, image, importance, plan, data,
    )?;
    out.commit().map_err(OutputError::Film)
}

/// [`write_outputs`] staged in `out`, for a command that commits several renders' files
/// together.
#[allow(clippy::too_many_arguments)]
pub fn stage_outputs(
    out: &mut Outputs,
    output: &Path,
    format: OutputFormat,
    aovs: Aovs,
    image: &Image,
    importance: Option<&ImportanceMap>,
    plan: &Plan,
    data: AovData<'_>,
) -> Result<(), OutputError> {
    let (w, h) = (image.width, image.height);
    let ones;
    let importance = match importance {
        Some(map) => map.values(),
        None => {
            ones = vec![1.0; w * h];
            &ones
        }
    };
    let groups = plan.brace_groups();
    let bands = plan.brace_bands();
    let per_pixel = component_bands(&bands, importance);
    let qbuffer = data.qbuffer.filter(|_| aovs.qbuffer);
    let osd = data.osd.filter(|_| aovs.osd);
    let snapshot = data.snapshot.filter(|_| aovs.snapshot);
    if let Some(shot) = snapshot {
        assert_eq!(
            (shot.width, shot.height),
            (w, h),
            "the snapshot has the image's size"
        );
    }
    let irradiance = data.irradiance.filter(|_| aovs.irradiance);
    let mut layers = Vec::new();
    if aovs.importance {
        layers.push(("importance.Y".to_string(), importance.to_vec()));
    }
    if aovs.components {
        let colours = component_colours(&bands, &per_pixel);
        for (c, name) in ["R", "G", "B"].iter().enumerate() {
            layers.push((
                format!("components.{name}"),
                colours.iter().map(|p| p[c]).collect(),
            ));
        }
    }
    if let Some(q) = qbuffer {
        layers.push((
            "qbuffer.Y".to_string(),
            q.iter().map(|&n| n as f32).collect(),
        ));
    }
    if let Some(o) = osd {
        layers.push((
            "osd.Y".to_string(),
            o.iter()
                .map(|d| if d.is_some() { 1.0 } else { 0.0 })
                .collect(),
        ));
    }
    if let Some(shot) = snapshot {
        for (c, name) in ["R", "G", "B"].iter().enumerate() {
            layers.push((
                format!("snapshot.{name}"),
                shot.pixels.iter().map(|p| p[c]).collect(),
            ));
        }
    }
    if let Some(r) = irradiance {
        layers.push(("irradiance.Y".to_string(), r.to_vec()));
    }
    match format {
        OutputFormat::Exr if !layers.is_empty() => {
            stage_exr_with_layers(out, image, &layers, output).map_err(OutputError::Film)?
        }
        OutputFormat::Exr => image.stage_exr(out, output).map_err(OutputError::Film)?,
        OutputFormat::Png => image.stage_png(out, output).map_err(OutputError::Film)?,
    }
    if aovs.importance {
        let path = beside(output, "importance");
        let map = Map {
            width: w,
            height: h,
            data: importance.to_vec(),
        };
        stage_map(out, &map, &path).map_err(OutputError::Importance)?;
    }
    if aovs.components {
        let path = beside(output, "components");
        component_map_png(out, groups, &bands, &per_pixel, w, h, &path)
            .map_err(OutputError::Film)?;
    }
    if let Some(q) = qbuffer {
        let path = beside(output, "qbuffer");
        qbuffer_png(out, q, w, h, &path).map_err(OutputError::Film)?;
    }
    if let Some(o) = osd {
        let path = beside(output, "osd");
        osd_png(out, o, data.names, w, h, &path).map_err(OutputError::Film)?;
    }
    if let Some(shot) = snapshot {
        shot.stage_png(out, &beside(output, "snapshot"))
            .map_err(OutputError::Film)?;
    }
    if let Some(r) = irradiance {
        let path = beside(output, "irradiance");
        irradiance_png(out, r, w, h, &path).map_err(OutputError::Film)?;
    }
    Ok(())
}

/// Every file [`write_outputs`] writes for `output` and `aovs`, to check before rendering.
pub fn output_files(output: &Path, aovs: Aovs) -> Vec<PathBuf> {
    let mut files = vec![output.to_path_buf()];
    for (wanted, suffix) in [
        (aovs.importance, "importance"),
        (aovs.components, "components"),
        (aovs.qbuffer, "qbuffer"),
        (aovs.osd, "osd"),
        (aovs.snapshot, "snapshot"),
        (aovs.irradiance, "irradiance"),
    ] {
        if wanted {
            files.push(beside(output, suffix));
        }
    }
    files
}

/// The font of the legends (DejaVu Sans; its licence is beside it).
pub const FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");

/// What a band's pixels receive: every group's received items, in braces, e.g. `{R S}`.
pub fn band_label(band: Band, groups: &[BraceGroup]) -> String {
    groups
        .iter()
        .map(|g| format!("{{{}}}", g.items[..g.received(band)].join(" ")))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The band of an importance value (as the masks compare: exactly).
pub fn band_of(bands: &[Band], importance: f32) -> usize {
    bands
        .iter()
        .position(|b| !b.upper.below_f32(importance))
        .unwrap_or(bands.len() - 1)
}

/// The colour of band `i` of `n`: dark grey for the first (no `{ }` item),
/// then viridis from dark blue to yellow as importance rises.
pub fn band_colour(i: usize, n: usize) -> [f32; 3] {
    const VIRIDIS: [[f32; 3]; 5] = [
        [0.267, 0.005, 0.329],
        [0.229, 0.322, 0.546],
        [0.128, 0.567, 0.551],
        [0.369, 0.789, 0.383],
        [0.993, 0.906, 0.144],
    ];
    if i == 0 || n < 2 {
        return [0.15, 0.15, 0.15];
    }
    let t = if n == 2 {
        1.0
    } else {
        (i - 1) as f32 / (n - 2) as f32
    };
    let x = t * (VIRIDIS.len() - 1) as f32;
    let j = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - j as f32;
    std::array::from_fn(|c| VIRIDIS[j][c] * (1.0 - f) + VIRIDIS[j + 1][c] * f)
}

/// Per pixel, its band index.
pub fn component_bands(bands: &[Band], importance: &[f32]) -> Vec<usize> {
    importance.iter().map(|&v| band_of(bands, v)).collect()
}

/// The component map as display colours (sRGB in [0, 1]).
pub fn component_colours(bands: &[Band], per_pixel: &[usize]) -> Vec<[f32; 3]> {
    per_pixel
        .iter()
        .map(|&b| band_colour(b, bands.len()))
        .collect()
}

/// Stages the image as an EXR with extra float channels (`name` → values, one per pixel).
pub fn stage_exr_with_layers(
    out: &mut Outputs,
    image: &Image,
    layers: &[(String, Vec<f32>)],
    path: &Path,
) -> Result<(), FilmError> {
    use exr::prelude::*;
    let (w, h) = (image.width, image.height);
    let plane = |c: usize| -> Vec<f32> { image.pixels.iter().map(|p| p[c]).collect() };
    let mut channels: Vec<AnyChannel<FlatSamples>> = vec![
        AnyChannel::new("R", FlatSamples::F32(plane(0))),
        AnyChannel::new("G", FlatSamples::F32(plane(1))),
        AnyChannel::new("B", FlatSamples::F32(plane(2))),
    ];
    for (name, values) in layers {
        assert_eq!(
            values.len(),
            w * h,
            "layer `{name}` has one value per pixel"
        );
        channels.push(AnyChannel::new(
            name.as_str(),
            FlatSamples::F32(values.clone()),
        ));
    }
    let layer = Layer::new(
        (w, h),
        LayerAttributes::default(),
        EXR_ENCODING,
        AnyChannels::sort(channels.into()),
    );
    out.stage(path, |file| {
        exr::prelude::Image::from_layer(layer)
            .write()
            .to_buffered(file)
            .map_err(|e| e.to_string())
    })
}

/// Reads one float channel of an EXR by name (e.g. `importance.Y`), from
/// whichever layer holds it.
pub fn read_exr_channel(path: &Path, name: &str) -> Result<Vec<f32>, FilmError> {
    use exr::prelude::*;
    let codec = |message: String| FilmError::Codec {
        path: path.to_path_buf(),
        message,
    };
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_file(path)
        .map_err(|e| codec(e.to_string()))?;
    image
        .layer_data
        .iter()
        .flat_map(|layer| layer.channel_data.list.iter())
        .find(|c| c.name == *name)
        .map(|c| c.sample_data.values_as_f32().collect())
        .ok_or_else(|| codec(format!("no channel `{name}`")))
}

/// A legend row's height and the text size, in pixels.
const ROW: usize = 18;
const TEXT: f32 = 13.0;

/// Stages the component map with its legend below as `path`: one row per band present in
/// the image (colour, importance range, items received, share of pixels).
pub fn component_map_png(
    out: &mut Outputs,
    groups: &[BraceGroup],
    bands: &[Band],
    per_pixel: &[usize],
    width: usize,
    height: usize,
    path: &Path,
) -> Result<(), FilmError> {
    let mut counts = vec![0usize; bands.len()];
    for &b in per_pixel {
        counts[b] += 1;
    }
    let rows: Vec<(usize, String)> = (0..bands.len())
        .filter(|&b| counts[b] > 0)
        .map(|b| {
            let share = 100.0 * counts[b] as f64 / per_pixel.len().max(1) as f64;
            (
                b,
                format!(
                    "{}: {}  ({share:.1}%)",
                    bands[b].range(),
                    band_label(bands[b], groups)
                ),
            )
        })
        .collect();
    legend_png(
        out,
        per_pixel,
        &|b| band_colour(b, bands.len()),
        &rows,
        width,
        height,
        path,
    )
}

/// The q-buffer as a PNG: one colour per sample count (dark for the fewest, viridis up to
/// yellow for the most), with a legend giving each count's share of the pixels.
pub fn qbuffer_png(
    out: &mut Outputs,
    qbuffer: &[u32],
    width: usize,
    height: usize,
    path: &Path,
) -> Result<(), FilmError> {
    let mut levels: Vec<u32> = qbuffer.to_vec();
    levels.sort_unstable();
    levels.dedup();
    let class: Vec<usize> = qbuffer
        .iter()
        .map(|q| levels.binary_search(q).unwrap_or(0))
        .collect();
    let n = levels.len();
    let colour = |i: usize| {
        if n < 2 {
            band_colour(1, 2)
        } else {
            band_colour(i, n)
        }
    };
    let rows: Vec<(usize, String)> = levels
        .iter()
        .enumerate()
        .map(|(i, &q)| {
            let count = class.iter().filter(|&&c| c == i).count();
            let share = 100.0 * count as f64 / class.len().max(1) as f64;
            (
                i,
                format!(
                    "{q} ray{} per pixel  ({share:.1}%)",
                    if q == 1 { "" } else { "s" }
                ),
            )
        })
        .collect();
    // A legend of many counts says little row by row: keep the first, last and every step
    // that holds at least 1% of the pixels, at most 16 rows.
    let rows: Vec<(usize, String)> = if rows.len() <= 16 {
        rows
    } else {
        let total = class.len().max(1);
        let mut kept: Vec<(usize, String)> = rows
            .iter()
            .filter(|(i, _)| {
                *i == 0 || *i == n - 1 || class.iter().filter(|&&c| c == *i).count() * 100 >= total
            })
            .cloned()
            .collect();
        kept.truncate(16);
        kept
    };
    legend_png(out, &class, &colour, &rows, width, height, path)
}

/// The OSD map as a PNG: black where no distractor shows, one colour per distractor, with a
/// legend naming them and their share of the pixels.
pub fn osd_png(
    out: &mut Outputs,
    osd: &[Option<u32>],
    names: &[String],
    width: usize,
    height: usize,
    path: &Path,
) -> Result<(), FilmError> {
    let n = names.len() + 1;
    let class: Vec<usize> = osd
        .iter()
        .map(|d| d.map_or(0, |o| o as usize + 1))
        .collect();
    let colour = |i: usize| {
        if i == 0 {
            [0.0, 0.0, 0.0]
        } else {
            band_colour(i, n)
        }
    };
    let mut rows = Vec::new();
    for i in 0..n {
        let count = class.iter().filter(|&&c| c == i).count();
        if count == 0 {
            continue;
        }
        let share = 100.0 * count as f64 / class.len().max(1) as f64;
        let name = if i == 0 {
            "no distractor".to_string()
        } else {
            names[i - 1].clone()
        };
        rows.push((i, format!("{name}  ({share:.1}%)")));
    }
    legend_png(out, &class, &colour, &rows, width, height, path)
}

/// Stages a map of pixel classes (row-major, `width` × `height`) with a legend below as `path`,
/// an 8-bit sRGB PNG: per row a swatch of the class's colour and a label.
pub fn legend_png(
    out: &mut Outputs,
    class: &[usize],
    colour: &dyn Fn(usize) -> [f32; 3],
    rows: &[(usize, String)],
    width: usize,
    height: usize,
    path: &Path,
) -> Result<(), FilmError> {
    let font = FontRef::try_from_slice(FONT).expect("the bundled font parses");
    let scaled = font.as_scaled(PxScale::from(TEXT));
    let text_width =
        |s: &str| -> f32 { s.chars().map(|c| scaled.h_advance(font.glyph_id(c))).sum() };
    let legend_width = rows
        .iter()
        .map(|(_, s)| 8 + ROW + 6 + text_width(s).ceil() as usize + 8)
        .max()
        .unwrap_or(0);
    let canvas_w = width.max(legend_width);
    let canvas_h = height + 6 + rows.len() * ROW + 4;
    let mut rgb = vec![[1.0f32; 3]; canvas_w * canvas_h];
    for y in 0..height {
        for x in 0..width {
            rgb[y * canvas_w + x] = colour(class[y * width + x]);
        }
    }
    for (row, (b, text)) in rows.iter().enumerate() {
        let top = height + 6 + row * ROW;
        for y in top + 2..top + ROW - 2 {
            for x in 8..8 + ROW - 4 {
                rgb[y * canvas_w + x] = colour(*b);
            }
        }
        let mut pen = (8 + ROW + 2) as f32;
        let baseline = top as f32 + scaled.ascent() + (ROW as f32 - scaled.height()) * 0.5;
        for c in text.chars() {
            let id = font.glyph_id(c);
            let glyph = id.with_scale_and_position(PxScale::from(TEXT), point(pen, baseline));
            pen += scaled.h_advance(id);
            if let Some(outline) = font.outline_glyph(glyph) {
                let bounds = outline.px_bounds();
                outline.draw(|gx, gy, coverage| {
                    let x = bounds.min.x as i64 + i64::from(gx);
                    let y = bounds.min.y as i64 + i64::from(gy);
                    if (0..canvas_w as i64).contains(&x) && (0..canvas_h as i64).contains(&y) {
                        let p = &mut rgb[y as usize * canvas_w + x as usize];
                        for v in p.iter_mut() {
                            *v *= 1.0 - coverage.clamp(0.0, 1.0);
                        }
                    }
                });
            }
        }
    }
    let bytes: Vec<u8> = rgb
        .iter()
        .flatten()
        .map(|&v| (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8)
        .collect();
    stage_rgb8_png(out, path, canvas_w, canvas_h, bytes)
}

/// The irradiance cache's records as a picture with a legend: each record a 3 × 3 dot at
/// its pixel, coloured by its search radius in four equal steps of its logarithm between
/// the smallest and the largest (dark grey where there is none).
pub fn irradiance_png(
    out: &mut Outputs,
    radii: &[f32],
    width: usize,
    height: usize,
    path: &Path,
) -> Result<(), FilmError> {
    const STEPS: usize = 4;
    let placed: Vec<f32> = radii.iter().copied().filter(|&r| r > 0.0).collect();
    let lo = placed.iter().copied().fold(f32::INFINITY, f32::min);
    let hi = placed.iter().copied().fold(0.0f32, f32::max);
    let span = if hi > lo { (hi / lo).ln() } else { 1.0 };
    let step = |r: f32| -> usize {
        let t = if hi > lo { (r / lo).ln() / span } else { 1.0 };
        1 + ((t * STEPS as f32) as usize).min(STEPS - 1)
    };
    let mut class = vec![0usize; width * height];
    for (i, &r) in radii.iter().enumerate() {
        if r > 0.0 {
            let (x, y) = (i % width, i / width);
            for dy in y.saturating_sub(1)..(y + 2).min(height) {
                for dx in x.saturating_sub(1)..(x + 2).min(width) {
                    class[dy * width + dx] = step(r);
                }
            }
        }
    }
    let colour = |i: usize| band_colour(i, STEPS + 1);
    let mut rows = vec![(0, format!("no record  ({} records)", placed.len()))];
    for s in 0..STEPS {
        let bound = |t: f32| if hi > lo { lo * (span * t).exp() } else { hi };
        let (a, b) = (
            bound(s as f32 / STEPS as f32),
            bound((s + 1) as f32 / STEPS as f32),
        );
        let count = placed.iter().filter(|&&r| step(r) == s + 1).count();
        rows.push((s + 1, format!("search radius {a:.3} to {b:.3}  ({count})")));
    }
    legend_png(out, &class, &colour, &rows, width, height, path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crex::plan::Ratio;

    fn plan(src: &str) -> crex::plan::Plan {
        crex::plan::lower(&crex::check_str(src).unwrap())
    }

    #[test]
    fn bands_follow_the_mask_rule() {
        let p = plan("T{RSGM}");
        let (g, b) = (p.brace_groups(), p.brace_bands());
        // [0,0], (0,1/4], (1/4,1/2], (1/2,3/4], (3/4,1]
        assert_eq!(b.len(), 5);
        assert_eq!(
            b.iter().map(|&b| g[0].received(b)).collect::<Vec<_>>(),
            vec![0, 1, 2, 3, 4]
        );
        assert_eq!(b[0].range(), "I = 0");
        assert_eq!(b[2].range(), "1/4 < I ≤ 1/2");
        assert_eq!(band_label(b[2], g), "{R S}");
        assert_eq!(band_of(&b, 0.0), 0);
        assert_eq!(band_of(&b, 0.25), 1, "1/4 is not above 1/4");
        assert_eq!(band_of(&b, 0.2500001), 2);
        assert_eq!(band_of(&b, 1.0), 4);
        // Two groups of different sizes: cuts 0, 1/3, 1/2, 2/3, 1.
        let p = plan("{DD}{DDD}");
        let (g, b) = (p.brace_groups(), p.brace_bands());
        assert_eq!(
            b.iter()
                .map(|&b| g.iter().map(|g| g.received(b)).collect::<Vec<_>>())
                .collect::<Vec<_>>(),
            vec![vec![0, 0], vec![1, 1], vec![1, 2], vec![2, 2], vec![2, 3]]
        );
        // Brute force: for any importance, the band's counts equal the rule's.
        for i in 0..=120 {
            let v = i as f32 / 120.0;
            let band = b[band_of(&b, v)];
            assert!(band.contains_f32(v), "I = {v} outside {band}");
            for (gi, grp) in g.iter().enumerate() {
                let n = grp.items.len() as u64;
                let want = (0..n)
                    .filter(|&k| Ratio::new(k, n).unwrap().below_f32(v))
                    .count();
                assert_eq!(grp.received(band), want, "I = {v}, group {gi}");
            }
        }
        // No braces: one band, everything.
        assert_eq!(plan("(DGSTRM)*").brace_bands().len(), 1);
    }

    #[test]
    fn colours_tell_bands_apart() {
        for n in 1..12 {
            let c: Vec<_> = (0..n).map(|i| band_colour(i, n)).collect();
            for i in 0..n {
                for j in 0..i {
                    let d: f32 = (0..3).map(|k| (c[i][k] - c[j][k]).abs()).sum();
                    assert!(d > 0.02, "{n} bands: {i} and {j} look alike");
                }
            }
        }
    }
}
