//! Comparison with the Mitsuba references of the built-in scenes.
//!
//! A reference is the mean of many independent renders (`ref.exr`) with the per-pixel variance
//! of that mean (`ref_var.exr`). For an unbiased image with per-pixel variance of its own
//! mean σ²ᵢ, E[(img − ref)²] = σ²ᵢ + ref_varᵢ, so the noise-corrected error
//! `mse − mean(ref_var) − mean(σ²)` has expectation zero exactly when the image is unbiased;
//! its standard error follows from the per-pixel terms, giving a z-score. σ² is estimated from
//! independent sub-renders (different seeds: with the default stratified sampler, disjoint
//! sample ranges of one seed are not independent) by [`mean_and_variance`].

use std::path::Path;

use crate::film::{FilmError, Image, luminance_f64};
use crate::scene::{Files, builtin};

/// A reference image and the variance of its pixels.
#[derive(Clone, Debug)]
pub struct Reference {
    /// Mean of the reference renders.
    pub image: Image,
    /// Per-pixel, per-channel variance of that mean.
    pub variance: Image,
    /// Samples per pixel of the reference (from `ref.json`), if known.
    pub spp: Option<u32>,
}

impl Reference {
    /// Loads `ref.exr` and `ref_var.exr` of a built-in scene.
    pub fn load_builtin(name: &str) -> Result<Reference, FilmError> {
        Reference::load_from(Files::Builtin, &builtin::dir(name))
    }

    /// Loads `ref.exr`, `ref_var.exr` and the spp of `ref.json` from a folder on disk.
    pub fn load(dir: &Path) -> Result<Reference, FilmError> {
        Reference::load_from(Files::Disk, dir)
    }

    /// Loads `ref.exr`, `ref_var.exr` and the spp of `ref.json` from a folder of `files`.
    pub fn load_from(files: Files, dir: &Path) -> Result<Reference, FilmError> {
        let spp = files
            .read_to_string(&dir.join("ref.json"))
            .ok()
            .and_then(|json| json_uint(&json, "spp"));
        let exr = |name: &str| {
            let path = dir.join(name);
            let bytes = files.read(&path).map_err(|source| FilmError::Io {
                path: path.clone(),
                source,
            })?;
            Image::decode_exr(&bytes, &path)
        };
        Ok(Reference {
            image: exr("ref.exr")?,
            variance: exr("ref_var.exr")?,
            spp,
        })
    }

    /// The per-pixel variance an unbiased render with `spp` samples would have if its
    /// estimator had the reference's per-sample variance: ref_var · ref_spp / spp. The
    /// reference's variance comes from dozens of chunk images of hundreds of samples each,
    /// so per pixel it is far more reliable than a few sub-renders of a short render, whose
    /// variance estimate is low exactly where rare bright paths (caustics, light edges) were
    /// missed. [`Comparison::noise_ratio`] checks that the assumption holds globally.
    pub fn scaled_variance(&self, spp: u32) -> Option<Image> {
        let scale = f64::from(self.spp?) / f64::from(spp.max(1));
        let mut v = self.variance.clone();
        for p in v.pixels.iter_mut().flatten() {
            *p = (f64::from(*p) * scale) as f32;
        }
        Some(v)
    }
}

/// The unsigned integer value of the first `"key":` in a JSON text (enough for `ref.json`,
/// without a JSON dependency).
fn json_uint(json: &str, key: &str) -> Option<u32> {
    let at = json.find(&format!("\"{key}\""))? + key.len() + 2;
    let rest = json[at..].trim_start().strip_prefix(':')?.trim_start();
    let digits: String = rest.chars().take_while(char::is_ascii_digit).collect();
    digits.parse().ok()
}

/// The mean of equally weighted sub-images and the per-pixel variance of that mean (sample
/// variance / count).
pub fn mean_and_variance(subs: &[Image]) -> (Image, Image) {
    let k = subs.len();
    assert!(k >= 2, "need at least two sub-images");
    let (w, h) = (subs[0].width, subs[0].height);
    let mut mean = Image::new(w, h);
    let mut var = Image::new(w, h);
    for i in 0..w * h {
        for c in 0..3 {
            let vals: Vec<f64> = subs.iter().map(|s| f64::from(s.pixels[i][c])).collect();
            let m = vals.iter().sum::<f64>() / k as f64;
            let ss = vals.iter().map(|v| (v - m) * (v - m)).sum::<f64>();
            mean.pixels[i][c] = m as f32;
            var.pixels[i][c] = (ss / ((k - 1) * k) as f64) as f32;
        }
    }
    (mean, var)
}

/// How an image compares with a reference.
#[derive(Clone, Debug)]
pub struct Comparison {
    /// Mean squared error against the reference (all pixels and channels).
    pub mse: f64,
    /// The reference's own noise, mean(ref_var).
    pub ref_noise: f64,
    /// mse − ref_noise: the image's noise plus squared bias.
    pub corrected_mse: f64,
    /// The image's own noise, mean(σ²), if its variance is known.
    pub own_noise: Option<f64>,
    /// (corrected_mse − own_noise) / its standard error: ≈ N(0, 1) for an unbiased image.
    pub excess_z: Option<f64>,
    /// own_noise over the noise expected at this spp from the reference's variance; ≈ 1 when
    /// our estimator is as noisy as the reference's.
    pub noise_ratio: Option<f64>,
    /// Per-channel mean of the image over mean of the reference.
    pub mean_ratio: [f64; 3],
    /// Standard deviation of each ratio due to the noise of both images, if known.
    pub mean_ratio_sigma: Option<[f64; 3]>,
    /// Mean over 8×8 blocks and channels of z², z = (block mean difference) / (its noise);
    /// ≈ 1 for an unbiased image.
    pub block_chi2: Option<f64>,
    /// Fraction of blocks and channels with |z| > 3 (0.27 % for Gaussian noise).
    pub block_frac_over_3: Option<f64>,
    /// Largest |z| of any block and channel.
    pub block_max_z: Option<f64>,
    /// The blocks with the largest |z|, worst first (at most 8).
    pub worst_blocks: Vec<BlockZ>,
}

/// One 8×8 block's deviation from the reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlockZ {
    /// Left column of the block.
    pub x: usize,
    /// Top row of the block.
    pub y: usize,
    /// Channel (0 = R).
    pub channel: usize,
    /// Mean difference image − reference over the block.
    pub diff: f64,
    /// diff / its noise standard deviation.
    pub z: f64,
}

/// Compares `image`, rendered with `spp` samples, with `reference`. `own_variance` is the
/// per-pixel variance of `image` estimated from sub-renders. The block test uses the
/// reference-derived variance at `spp` when the reference's spp is known (see
/// [`Reference::scaled_variance`]), else `own_variance`.
pub fn compare(
    image: &Image,
    reference: &Reference,
    own_variance: Option<&Image>,
    spp: u32,
) -> Comparison {
    compare_with_noise(image, reference, own_variance, spp, None)
}

/// [`compare`] with `expected_variance`, when given, in place of the reference-derived
/// variance at `spp` (for the block test, the mean ratios' σ and the noise ratio): the
/// per-pixel variance of another, independent render made the same way. For an estimator
/// less noisy than the reference's (a stratified sampler) the reference-derived variance
/// would loosen those tests, and its per-pixel shape is not the estimator's.
pub fn compare_with_noise(
    image: &Image,
    reference: &Reference,
    own_variance: Option<&Image>,
    spp: u32,
    expected_variance: Option<&Image>,
) -> Comparison {
    let r = &reference.image;
    let rv = &reference.variance;
    let n = image.pixels.len();
    let mse = image.mse(r);
    let ref_noise = rv.mean();
    let img_mean = image.mean_rgb();
    let ref_mean = r.mean_rgb();
    let mean_ratio = [0, 1, 2].map(|c| img_mean[c] / ref_mean[c]);
    let scaled = expected_variance
        .cloned()
        .or_else(|| reference.scaled_variance(spp));
    let mut cmp = Comparison {
        mse,
        ref_noise,
        corrected_mse: mse - ref_noise,
        own_noise: own_variance.map(Image::mean),
        excess_z: None,
        noise_ratio: None,
        mean_ratio,
        mean_ratio_sigma: None,
        block_chi2: None,
        block_frac_over_3: None,
        block_max_z: None,
        worst_blocks: Vec::new(),
    };
    if let (Some(own), Some(sv)) = (cmp.own_noise, scaled.as_ref()) {
        cmp.noise_ratio = Some(own / sv.mean());
    }
    if let Some(ov) = own_variance {
        // Per-pixel excess, channels averaged (channels of one pixel are correlated, pixels
        // are independent).
        let excess: Vec<f64> = (0..n)
            .map(|i| {
                (0..3)
                    .map(|c| {
                        let d = f64::from(image.pixels[i][c]) - f64::from(r.pixels[i][c]);
                        d * d - f64::from(rv.pixels[i][c]) - f64::from(ov.pixels[i][c])
                    })
                    .sum::<f64>()
                    / 3.0
            })
            .collect();
        let m = excess.iter().sum::<f64>() / n as f64;
        let var = excess.iter().map(|e| (e - m) * (e - m)).sum::<f64>() / (n - 1) as f64;
        cmp.excess_z = Some(m / (var / n as f64).sqrt());
    }
    let Some(noise) = scaled.as_ref().or(own_variance) else {
        return cmp;
    };
    cmp.mean_ratio_sigma = Some([0, 1, 2].map(|c| {
        let total: f64 = (0..n)
            .map(|i| f64::from(noise.pixels[i][c]) + f64::from(rv.pixels[i][c]))
            .sum();
        total.sqrt() / n as f64 / ref_mean[c]
    }));
    let (w, h) = (image.width, image.height);
    let mut blocks = Vec::new();
    for by in (0..h).step_by(8) {
        for bx in (0..w).step_by(8) {
            for c in 0..3 {
                let (mut d, mut v, mut k) = (0.0f64, 0.0f64, 0.0f64);
                for y in by..(by + 8).min(h) {
                    for x in bx..(bx + 8).min(w) {
                        let i = y * w + x;
                        d += f64::from(image.pixels[i][c]) - f64::from(r.pixels[i][c]);
                        v += f64::from(noise.pixels[i][c]) + f64::from(rv.pixels[i][c]);
                        k += 1.0;
                    }
                }
                let z = if v > 0.0 {
                    d / v.sqrt()
                } else if d == 0.0 {
                    0.0
                } else {
                    f64::INFINITY.copysign(d)
                };
                blocks.push(BlockZ {
                    x: bx,
                    y: by,
                    channel: c,
                    diff: d / k,
                    z,
                });
            }
        }
    }
    let count = blocks.len().max(1) as f64;
    cmp.block_chi2 = Some(blocks.iter().map(|b| b.z * b.z).sum::<f64>() / count);
    cmp.block_frac_over_3 = Some(blocks.iter().filter(|b| b.z.abs() > 3.0).count() as f64 / count);
    cmp.block_max_z = Some(blocks.iter().map(|b| b.z.abs()).fold(0.0, f64::max));
    blocks.sort_by(|a, b| b.z.abs().total_cmp(&a.z.abs()));
    blocks.truncate(8);
    cmp.worst_blocks = blocks;
    cmp
}

/// The factor by which a pixel must outshine its neighbourhood to count as a firefly.
pub const FIREFLY_RATIO: f64 = 100.0;

/// Counts fireflies: pixels whose luminance (Rec. 709 weights of linear RGB) exceeds
/// [`FIREFLY_RATIO`] times the median luminance of their 3×3 neighbourhood (the 8 neighbours,
/// fewer at the image border; the pixel itself is left out so that it cannot raise its own
/// median). In black regions the median is 0 and any lit pixel would count, including the
/// partly covered pixels at the corners of a lit region (a convex corner has only a quarter of
/// its neighbourhood lit, so its median is 0 whatever the window), so the median is floored
/// at a tenth of the image's mean luminance: there a pixel must outshine the image's average
/// tenfold to count. Non-finite pixels always count. A converged image of a scene without
/// sub-pixel highlights has none; at low spp they come from rare high-weight paths (caustics
/// found by BSDF sampling only).
pub fn fireflies(image: &Image) -> usize {
    let (w, h) = (image.width, image.height);
    let lum: Vec<f64> = image.pixels.iter().map(|&p| luminance_f64(p)).collect();
    let finite: Vec<f64> = lum.iter().copied().filter(|v| v.is_finite()).collect();
    let floor = 0.1 * finite.iter().sum::<f64>() / finite.len().max(1) as f64;
    let mut count = 0;
    let mut neighbours = Vec::with_capacity(8);
    for y in 0..h {
        for x in 0..w {
            let v = lum[y * w + x];
            if !v.is_finite() {
                count += 1;
                continue;
            }
            neighbours.clear();
            for ny in y.saturating_sub(1)..(y + 2).min(h) {
                for nx in x.saturating_sub(1)..(x + 2).min(w) {
                    if (nx, ny) != (x, y) {
                        neighbours.push(lum[ny * w + nx]);
                    }
                }
            }
            if neighbours.is_empty() {
                continue;
            }
            neighbours.sort_by(f64::total_cmp);
            let k = neighbours.len();
            let median = if k % 2 == 1 {
                neighbours[k / 2]
            } else {
                0.5 * (neighbours[k / 2 - 1] + neighbours[k / 2])
            };
            if v > FIREFLY_RATIO * median.max(floor) {
                count += 1;
            }
        }
    }
    count
}
