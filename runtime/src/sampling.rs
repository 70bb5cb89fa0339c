//! Random numbers keyed by ray identity.
//!
//! Every random number is a pure function of (seed, pixel, sample, path string, lobe,
//! dimension), computed by hashing, with no generator state. So a ray's samples do not depend
//! on which thread traced it, in which batch or in what order: an image is bit-identical for
//! any thread count, and two plans that execute the same rays render the same image.

use crate::component::PathString;

/// The splitmix64 finaliser: a bijective mix in which every input bit flips every output bit
/// with probability about 1/2, so structured keys (consecutive pixels, samples) give
/// independent-looking outputs.
#[inline]
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// What a random number is used for at one path vertex. Each use has its own dimension so
/// that, e.g., light sampling and BSDF sampling at the same vertex are independent.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Dim {
    /// Sub-pixel position, x.
    PixelX,
    /// Sub-pixel position, y.
    PixelY,
    /// Choice among a material's lobes.
    Lobe,
    /// BSDF direction sample, first coordinate.
    DirU,
    /// BSDF direction sample, second coordinate.
    DirV,
    /// Which light triangle next-event estimation samples.
    LightPick,
    /// Point on the light triangle, first coordinate.
    LightU,
    /// Point on the light triangle, second coordinate.
    LightV,
    /// Russian roulette.
    Roulette,
}

/// The hashed identity of one ray; [`RayKey::uniform`] derives its random numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct RayKey(u64);

impl RayKey {
    /// Key of the ray (pixel, sample, path) of a render with `seed`.
    #[inline]
    pub fn new(seed: u64, pixel: u32, sample: u32, path: PathString) -> RayKey {
        let h = mix64(seed ^ 0x9e37_79b9_7f4a_7c15);
        let h = mix64(h ^ ((u64::from(pixel) << 32) | u64::from(sample)));
        RayKey(mix64(h ^ mix64(path.code())))
    }

    /// A uniform number in [0, 1) with 24 random bits (every value is exactly representable,
    /// and 1.0 is never returned).
    #[inline]
    pub fn uniform(self, lobe: u32, dim: Dim) -> f32 {
        let h = mix64(self.0 ^ mix64((u64::from(lobe) << 8) | dim as u64));
        (h >> 40) as f32 * (1.0 / 16_777_216.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_in_unit_interval_and_roughly_uniform() {
        let mut hist = [0u32; 16];
        let n = 160_000;
        for i in 0..n {
            let u = RayKey::new(7, i, 0, PathString::EMPTY).uniform(0, Dim::DirU);
            assert!((0.0..1.0).contains(&u));
            hist[(u * 16.0) as usize] += 1;
        }
        let expected = n as f64 / 16.0;
        let chi2: f64 = hist
            .iter()
            .map(|&c| (c as f64 - expected).powi(2) / expected)
            .sum();
        // 15 degrees of freedom; 37.7 is the 0.1% critical value.
        assert!(chi2 < 37.7, "chi2 = {chi2}");
    }

    #[test]
    fn keys_differ_by_every_field() {
        let base = RayKey::new(1, 2, 3, PathString::parse("D").unwrap());
        assert_ne!(base, RayKey::new(2, 2, 3, PathString::parse("D").unwrap()));
        assert_ne!(base, RayKey::new(1, 3, 3, PathString::parse("D").unwrap()));
        assert_ne!(base, RayKey::new(1, 2, 4, PathString::parse("D").unwrap()));
        assert_ne!(base, RayKey::new(1, 2, 3, PathString::parse("G").unwrap()));
        assert_ne!(base.uniform(0, Dim::DirU), base.uniform(1, Dim::DirU));
        assert_ne!(base.uniform(0, Dim::DirU), base.uniform(0, Dim::DirV));
    }
}
