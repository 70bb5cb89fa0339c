//! Error of an image against a reference: RMSE, relMSE, ꟻLIP, and each of them inside and
//! outside an importance mask.
//!
//! * RMSE: the square root of the mean of (x − r)² over the region's pixels and channels.
//! * relMSE: the mean of (x − r)² / (r² + [`REL_EPSILON`]) over the same values; the epsilon
//!   keeps black reference pixels from dominating.
//! * ꟻLIP (Andersson et al. 2020, NVIDIA's implementation through `nv-flip`): the LDR
//!   variant, on both images tone-mapped the way `crex render` writes PNGs — linear values
//!   clamped to [0, 1], then the sRGB curve, 8 bits — and viewed at a stated number of pixels
//!   per degree of visual angle ([`DEFAULT_PPD`] is ꟻLIP's own; the bench takes them from the
//!   viewing conditions, [`crate::importance::Viewing::pixels_per_degree`]). Its per-pixel
//!   error map lies in [0, 1]; the metric is the map's mean over the region.
//! * Noise-corrected MSE: MSE minus the mean per-pixel variance of the reference, the floor
//!   that the reference's own noise puts under any image's MSE (see [`crate::reference`]).
//!
//! Regions come from a per-pixel importance map: attended is importance ≥ [`ATTENDED`],
//! elsewhere is the rest, as the `{ }` masks of a crex use it.

use crate::film::Image;
use serde::{Deserialize, Serialize};

/// The ε of relMSE's denominator r² + ε.
pub const REL_EPSILON: f64 = 0.01;
/// Importance at or above which a pixel counts as attended.
pub const ATTENDED: f32 = 0.5;
/// ꟻLIP's default viewing condition: 0.7 m from a 0.7 m wide 3840-pixel monitor.
pub const DEFAULT_PPD: f32 = nv_flip::DEFAULT_PIXELS_PER_DEGREE;

/// The errors over one region of the image. As JSON, a NaN or infinite value is `null`,
/// which reads back as NaN.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RegionErrors {
    /// Pixels in the region.
    pub pixels: usize,
    #[serde(with = "finite_or_null")]
    pub mse: f64,
    #[serde(with = "finite_or_null")]
    pub rmse: f64,
    #[serde(with = "finite_or_null")]
    pub relmse: f64,
    /// Mean of the ꟻLIP error map over the region, in [0, 1].
    #[serde(with = "finite_or_null")]
    pub flip: f64,
    /// `mse` minus the mean reference variance over the region, when the variance is known.
    #[serde(with = "finite_or_null_opt")]
    pub corrected_mse: Option<f64>,
}

/// Serde of an `f64` that may be NaN or infinite (a measurement of a broken image): a
/// number when finite, else `null`, which reads back as NaN, so that JSON stays valid.
pub mod finite_or_null {
    use serde::{Deserialize, Deserializer, Serializer};

    /// `v`, or `null` when it is not finite.
    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_f64(*v)
        } else {
            s.serialize_none()
        }
    }

    /// A number, or NaN for `null`.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Option::<f64>::deserialize(d).map(|v| v.unwrap_or(f64::NAN))
    }
}

/// [`finite_or_null`] for an optional value: `None` and non-finite values are `null`, which
/// reads back as `None`.
pub mod finite_or_null_opt {
    use serde::{Deserialize, Deserializer, Serializer};

    /// `v`, or `null` when it is `None` or not finite.
    pub fn serialize<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
        match v {
            Some(v) if v.is_finite() => s.serialize_some(v),
            _ => s.serialize_none(),
        }
    }

    /// A number, or `None` for `null`.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
        Option::<f64>::deserialize(d)
    }
}

/// The errors over the whole image and, given an importance map, inside and outside its mask.
/// A region with no pixels is `None`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Errors {
    pub overall: RegionErrors,
    pub attended: Option<RegionErrors>,
    pub elsewhere: Option<RegionErrors>,
}

/// Why two images cannot be compared.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SizeMismatch {
    pub image: (usize, usize),
    pub reference: (usize, usize),
}

impl std::fmt::Display for SizeMismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the image is {}x{} but the reference is {}x{}",
            self.image.0, self.image.1, self.reference.0, self.reference.1
        )
    }
}

impl std::error::Error for SizeMismatch {}

/// The ꟻLIP error map (one value in [0, 1] per pixel, row-major) of `image` against
/// `reference`, both tone-mapped as sRGB of clamped linear values, at `ppd` pixels per degree.
pub fn flip_map(image: &Image, reference: &Image, ppd: f32) -> Result<Vec<f32>, SizeMismatch> {
    check_size(image, reference)?;
    let (w, h) = (image.width as u32, image.height as u32);
    let ldr = |img: &Image| nv_flip::FlipImageRgb8::with_data(w, h, &img.to_srgb8());
    Ok(nv_flip::flip(ldr(reference), ldr(image), ppd).to_vec())
}

fn check_size(image: &Image, reference: &Image) -> Result<(), SizeMismatch> {
    if (image.width, image.height) != (reference.width, reference.height) {
        return Err(SizeMismatch {
            image: (image.width, image.height),
            reference: (reference.width, reference.height),
        });
    }
    Ok(())
}

/// The errors over the pixels where `inside` is true; `None` when there are none.
/// `flip` is the ꟻLIP map of the whole image (regions share it: ꟻLIP is computed on the
/// whole picture, as a viewer sees it, and only averaged per region).
pub fn region_errors(
    image: &Image,
    reference: &Image,
    variance: Option<&Image>,
    flip: &[f32],
    inside: impl Fn(usize) -> bool,
) -> Option<RegionErrors> {
    let (mut pixels, mut se, mut rel, mut fl, mut var) = (0usize, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for (i, (a, b)) in image.pixels.iter().zip(&reference.pixels).enumerate() {
        if !inside(i) {
            continue;
        }
        pixels += 1;
        for c in 0..3 {
            let r = f64::from(b[c]);
            let d = f64::from(a[c]) - r;
            se += d * d;
            rel += d * d / (r * r + REL_EPSILON);
        }
        fl += f64::from(flip[i]);
        if let Some(v) = variance {
            var += v.pixels[i].iter().map(|&x| f64::from(x)).sum::<f64>();
        }
    }
    if pixels == 0 {
        return None;
    }
    let values = (3 * pixels) as f64;
    let mse = se / values;
    Some(RegionErrors {
        pixels,
        mse,
        rmse: mse.sqrt(),
        relmse: rel / values,
        flip: fl / pixels as f64,
        corrected_mse: variance.map(|_| mse - var / values),
    })
}

/// Compares `image` with `reference` (whose per-pixel variance of its mean is `variance`, if
/// known) over the whole image and, given `importance` (one value per pixel), inside and
/// outside its mask.
pub fn compare(
    image: &Image,
    reference: &Image,
    variance: Option<&Image>,
    importance: Option<&[f32]>,
    ppd: f32,
) -> Result<Errors, SizeMismatch> {
    if let Some(v) = variance {
        check_size(v, reference)?;
    }
    let flip = flip_map(image, reference, ppd)?;
    let overall =
        region_errors(image, reference, variance, &flip, |_| true).unwrap_or(RegionErrors {
            pixels: 0,
            mse: 0.0,
            rmse: 0.0,
            relmse: 0.0,
            flip: 0.0,
            corrected_mse: variance.map(|_| 0.0),
        });
    let (attended, elsewhere) = match importance {
        Some(map) => (
            region_errors(image, reference, variance, &flip, |i| map[i] >= ATTENDED),
            region_errors(image, reference, variance, &flip, |i| map[i] < ATTENDED),
        ),
        None => (None, None),
    };
    Ok(Errors {
        overall,
        attended,
        elsewhere,
    })
}

/// `image` reduced by an integer factor in each direction to `width` × `height`, each output
/// pixel the mean of its block; `None` unless both sides divide exactly. For a box-filtered
/// render (each pixel the mean of its samples) this is exactly the box-filtered render at the
/// smaller size, which is what lets one high-resolution reference serve smaller benchmarks.
pub fn box_downsample(image: &Image, width: usize, height: usize) -> Option<Image> {
    block_reduce(image, width, height, 1.0)
}

/// The per-pixel variance of [`box_downsample`]'s output, from the variance of its input:
/// independent pixels, so the block mean's variance is the mean variance over the block size.
pub fn box_downsample_variance(variance: &Image, width: usize, height: usize) -> Option<Image> {
    let k = (variance.width / width.max(1)) * (variance.height / height.max(1));
    block_reduce(variance, width, height, 1.0 / k.max(1) as f64)
}

fn block_reduce(image: &Image, width: usize, height: usize, scale: f64) -> Option<Image> {
    if width == 0
        || height == 0
        || !image.width.is_multiple_of(width)
        || !image.height.is_multiple_of(height)
        || image.width < width
    {
        return None;
    }
    let (fx, fy) = (image.width / width, image.height / height);
    let mut out = Image::new(width, height);
    let n = (fx * fy) as f64;
    for y in 0..height {
        for x in 0..width {
            let mut s = [0.0f64; 3];
            for yy in y * fy..(y + 1) * fy {
                for xx in x * fx..(x + 1) * fx {
                    let p = image.get(xx, yy);
                    for c in 0..3 {
                        s[c] += f64::from(p[c]);
                    }
                }
            }
            out.pixels[y * width + x] = s.map(|v| (v / n * scale) as f32);
        }
    }
    Some(out)
}

/// Counts of non-finite values: (NaN, ±infinity), over all pixels and channels.
pub fn non_finite(image: &Image) -> (usize, usize) {
    let values = image.pixels.iter().flatten();
    let nan = values.clone().filter(|v| v.is_nan()).count();
    let inf = values.filter(|v| v.is_infinite()).count();
    (nan, inf)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gradient(w: usize, h: usize) -> Image {
        let mut img = Image::new(w, h);
        for (i, p) in img.pixels.iter_mut().enumerate() {
            let t = i as f32 / (w * h) as f32;
            *p = [t, 0.5 * t, 1.0 - t];
        }
        img
    }

    fn constant(w: usize, h: usize, v: f32) -> Image {
        Image {
            width: w,
            height: h,
            pixels: vec![[v; 3]; w * h],
        }
    }

    #[test]
    fn identical_images_have_no_error() {
        let a = gradient(24, 16);
        let e = compare(&a, &a, None, None, DEFAULT_PPD).unwrap();
        assert_eq!(e.overall.mse, 0.0);
        assert_eq!(e.overall.rmse, 0.0);
        assert_eq!(e.overall.relmse, 0.0);
        assert_eq!(e.overall.flip, 0.0);
        assert_eq!(e.overall.pixels, 24 * 16);
        assert!(e.attended.is_none() && e.elsewhere.is_none());
    }

    #[test]
    fn a_constant_offset_has_known_rmse_and_relmse() {
        let r = constant(8, 8, 0.3);
        let x = constant(8, 8, 0.4);
        let e = compare(&x, &r, None, None, DEFAULT_PPD).unwrap();
        assert!((e.overall.rmse - 0.1).abs() < 1e-6, "{}", e.overall.rmse);
        let rel = 0.01 / (0.09 + 0.01);
        assert!(
            (e.overall.relmse - rel).abs() < 1e-6,
            "{}",
            e.overall.relmse
        );
        // A uniform offset is a visible change of brightness but no structure.
        assert!(e.overall.flip > 0.0 && e.overall.flip < 0.5);
    }

    #[test]
    fn black_against_white_is_near_one() {
        let e = compare(
            &constant(32, 32, 0.0),
            &constant(32, 32, 1.0),
            None,
            None,
            DEFAULT_PPD,
        )
        .unwrap();
        assert!(
            e.overall.flip > 0.9 && e.overall.flip <= 1.0,
            "{}",
            e.overall.flip
        );
        assert!((e.overall.rmse - 1.0).abs() < 1e-9);
    }

    #[test]
    fn flip_stays_in_the_unit_interval_on_hdr_input() {
        let mut x = gradient(20, 20);
        x.pixels[7] = [1e6, 0.0, -3.0];
        let e = compare(&x, &gradient(20, 20), None, None, 67.0).unwrap();
        assert!((0.0..=1.0).contains(&e.overall.flip));
    }

    #[test]
    fn masks_split_the_image() {
        // Left half differs by 0.2, right half is exact; importance 1 on the left.
        let (w, h) = (10, 4);
        let r = constant(w, h, 0.5);
        let mut x = r.clone();
        let mut importance = vec![0.0f32; w * h];
        for y in 0..h {
            for xx in 0..w / 2 {
                x.pixels[y * w + xx] = [0.7; 3];
                importance[y * w + xx] = if xx == 0 { 0.5 } else { 1.0 };
            }
        }
        let var = constant(w, h, 0.001);
        let e = compare(&x, &r, Some(&var), Some(&importance), DEFAULT_PPD).unwrap();
        let a = e.attended.unwrap();
        let o = e.elsewhere.unwrap();
        assert_eq!((a.pixels, o.pixels), (20, 20));
        assert!((a.rmse - 0.2).abs() < 1e-6);
        assert_eq!(o.rmse, 0.0);
        assert!((e.overall.mse - 0.02).abs() < 1e-6);
        assert!((a.corrected_mse.unwrap() - (0.04 - 0.001)).abs() < 1e-6);
        assert!((o.corrected_mse.unwrap() + 0.001).abs() < 1e-6);
        assert!(a.flip > o.flip);
        // No pixel attended: that region is absent, not zero.
        let none = vec![0.0f32; w * h];
        let e = compare(&x, &r, None, Some(&none), DEFAULT_PPD).unwrap();
        assert!(e.attended.is_none());
        assert_eq!(e.elsewhere.unwrap().pixels, w * h);
    }

    #[test]
    fn sizes_must_match() {
        let err = compare(&gradient(4, 4), &gradient(4, 5), None, None, 67.0).unwrap_err();
        assert_eq!(err.to_string(), "the image is 4x4 but the reference is 4x5");
    }

    #[test]
    fn box_downsampling_averages_blocks_and_their_variance() {
        let img = gradient(8, 6);
        let small = box_downsample(&img, 4, 3).unwrap();
        let expect = (0..3).map(|c| {
            [(0, 0), (1, 0), (0, 1), (1, 1)]
                .iter()
                .map(|&(x, y)| img.get(x, y)[c])
                .sum::<f32>()
                / 4.0
        });
        for (c, e) in expect.enumerate() {
            assert!((small.get(0, 0)[c] - e).abs() < 1e-6);
        }
        assert_eq!(
            small.mean_rgb().map(|v| (v * 1e5).round()),
            img.mean_rgb().map(|v| (v * 1e5).round())
        );
        let v = box_downsample_variance(&constant(8, 6, 0.4), 4, 3).unwrap();
        assert!((v.get(1, 1)[0] - 0.1).abs() < 1e-7);
        assert!(box_downsample(&img, 3, 3).is_none());
        assert!(box_downsample(&img, 16, 12).is_none());
    }

    #[test]
    fn non_finite_values_are_counted() {
        let mut img = constant(3, 1, 0.0);
        img.pixels[0] = [f32::NAN, f32::INFINITY, 1.0];
        img.pixels[2][1] = f32::NEG_INFINITY;
        assert_eq!(non_finite(&img), (1, 2));
    }
}
