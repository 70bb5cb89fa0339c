//! The comparison of each row's image with its scene's reference ([`crate::metrics`]): over
//! the whole image and, with an importance map, inside and outside one mask shared by every
//! row of the scene, so that rows compare the same pixels.

use super::BenchError;
use super::reference::Loaded;
use crate::film::Image;
use crate::metrics::{self, Errors, RegionErrors};

/// The errors of `image` against `reference`, split by `mask` if there is one, with ꟻLIP at
/// `ppd` pixels per degree. `what` names the row in the error.
pub fn score(
    what: &str,
    image: &Image,
    reference: &Loaded,
    mask: Option<&[f32]>,
    ppd: f32,
) -> Result<Errors, BenchError> {
    metrics::compare(
        image,
        &reference.image,
        reference.variance.as_ref(),
        mask,
        ppd,
    )
    .map_err(|e| BenchError(format!("{what}: {e}")))
}

/// Errors not measured yet: NaN everywhere, no regions.
pub fn unmeasured() -> Errors {
    let nan = RegionErrors {
        pixels: 0,
        mse: f64::NAN,
        rmse: f64::NAN,
        relmse: f64::NAN,
        flip: f64::NAN,
        corrected_mse: None,
    };
    Errors {
        overall: nan,
        attended: None,
        elsewhere: None,
    }
}

/// The mean of the finite values of every channel of `image` (0 when there are none).
pub fn finite_mean(image: &Image) -> f64 {
    let (sum, n) = image
        .pixels
        .iter()
        .flatten()
        .map(|&x| f64::from(x))
        .filter(|x| x.is_finite())
        .fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    sum / n.max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::results::{ReferenceInfo, ReferenceKind};

    #[test]
    fn a_mask_splits_the_errors_and_nan_is_left_out_of_the_mean() {
        let mut reference = Image::new(2, 1);
        reference.pixels = vec![[0.5; 3], [0.5; 3]];
        let loaded = Loaded {
            info: ReferenceInfo {
                scene: "s".into(),
                kind: ReferenceKind::File,
                path: None,
                spp: None,
                crex: None,
                cached: None,
                size: (2, 1),
                downsampled_from: None,
                noise_mse: None,
                noise_rmse: None,
                flip_ppd: 67.0,
            },
            image: reference,
            variance: None,
        };
        let mut image = Image::new(2, 1);
        image.pixels = vec![[0.5; 3], [0.7; 3]];
        let e = score("row", &image, &loaded, Some(&[1.0, 0.0]), 67.0).unwrap();
        assert_eq!(e.attended.unwrap().mse, 0.0);
        assert!((e.elsewhere.unwrap().rmse - 0.2).abs() < 1e-6);
        assert!(unmeasured().overall.rmse.is_nan());
        image.pixels[0] = [f32::NAN, 1.0, 1.0];
        assert!((finite_mean(&image) - (2.0 + 2.1) / 5.0).abs() < 1e-6);
    }
}
