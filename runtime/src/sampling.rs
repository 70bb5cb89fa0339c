//! Random numbers keyed by ray identity.
//!
//! Every random number is a pure function of (seed, pixel, sample, path string, dimension),
//! computed by hashing, with no generator state. So a ray's samples do not depend
//! on which thread traced it, in which batch or in what order: an image is bit-identical for
//! any thread count, and two plans that execute the same rays render the same image.
//!
//! Two samplers ([`Sampler`]):
//! * [`Sampler::Sobol`] (the default): per pixel, path string and dimension pair, the
//!   pixel's samples are the points of a 2D Sobol (0, 2)-sequence, shuffled and
//!   Owen-scrambled by hashes of that key (Burley, "Practical Hash-based Owen Scrambling",
//!   JCGT 2020; pbrt-v4's `PaddedSobolSampler` and its `FastOwenScrambler`). The first 2^m
//!   samples of a pixel are stratified in every 2^a × 2^b grid with a + b = m, in each pair
//!   of dimensions that belong together (sub-pixel position, BSDF direction, light point) and
//!   in each single one (lobe, light pick, roulette); different pairs and different path
//!   strings are scrambled independently ("padding"). Each number is still uniform on its
//!   own, so every estimate stays unbiased, but the samples of one pixel are no longer
//!   independent of one another: disjoint sample ranges of one seed are negatively
//!   correlated (they fill each other's strata), while renders with different seeds are
//!   independent.
//! * [`Sampler::Independent`]: every number hashed on its own, independent across samples
//!   (the tracer's original sampler; images are bit-identical to it).

use crate::component::PathString;

/// The splitmix64 finaliser: a bijective mix in which every input bit flips every output bit
/// with probability about 1/2, so structured keys (consecutive pixels, samples) give
/// independent-looking outputs.
#[inline(always)]
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The hash permutation at the heart of nested uniform (Owen) scrambling (pbrt-v4's
/// `FastOwenScrambler`, after Burley 2020), applied to a *bit-reversed* 32-bit fraction: on
/// reversed values, multiplication by an even constant, addition and multiplication by an odd
/// one all change a bit only as a function of the bits below it, i.e. each bit of the fraction
/// is flipped by a hash of the more significant ones. The Owen scramble of `v` keyed by `seed`
/// is `lk(v.reverse_bits(), seed).reverse_bits()` (`owen`, kept for the tests); the sampler
/// works on reversed values where it can, because a 32-bit reversal costs more than the hash
/// itself on x86-64.
#[inline(always)]
fn lk(mut v: u32, seed: u32) -> u32 {
    v ^= v.wrapping_mul(0x3d20_adea);
    v = v.wrapping_add(seed);
    v = v.wrapping_mul((seed >> 16) | 1);
    v ^= v.wrapping_mul(0x0552_6c56);
    v ^= v.wrapping_mul(0x53a2_2864);
    v
}

/// Nested uniform (Owen) scrambling of a 32-bit fraction, keyed by `seed`. Applied to a sample
/// index it is a permutation that maps every aligned block of 2^m indices onto an aligned
/// block (the shuffle of Burley's paper): the first 2^m samples then take a whole net of the
/// sequence. The sampler computes it on reversed values ([`RayKey::uniform2`]); this direct
/// form is what the tests compare against.
#[cfg(test)]
fn owen(v: u32, seed: u32) -> u32 {
    lk(v.reverse_bits(), seed).reverse_bits()
}

/// The direction numbers of the second dimension of the Sobol sequence (primitive polynomial
/// x + 1): vₖ = vₖ₋₁ ⊕ vₖ₋₁/2 from v₀ = 1/2.
const SOBOL1_V: [u32; 32] = {
    let mut v = [0u32; 32];
    v[0] = 1 << 31;
    let mut k = 1;
    while k < 32 {
        v[k] = v[k - 1] ^ (v[k - 1] >> 1);
        k += 1;
    }
    v
};

/// The second Sobol dimension in the reversed domain, as a table per byte: for r the reversed
/// index, the XOR of the four bytes' entries is the reversed point of index `r.reverse_bits()`.
/// Bit j of r is bit 31 − j of the index, whose direction number is v₃₁₋ⱼ.
const SOBOL1_REV: [[u32; 256]; 4] = {
    let mut table = [[0u32; 256]; 4];
    let mut byte = 0;
    while byte < 4 {
        let mut b = 0;
        while b < 256 {
            let mut x = 0u32;
            let mut bit = 0;
            while bit < 8 {
                if b & (1 << bit) != 0 {
                    x ^= SOBOL1_V[31 - (8 * byte + bit)].reverse_bits();
                }
                bit += 1;
            }
            table[byte][b] = x;
            b += 1;
        }
        byte += 1;
    }
    table
};

/// `sobol1(r.reverse_bits()).reverse_bits()`, without either reversal.
#[inline(always)]
fn sobol1_rev(r: u32) -> u32 {
    let b = r.to_le_bytes();
    SOBOL1_REV[0][b[0] as usize]
        ^ SOBOL1_REV[1][b[1] as usize]
        ^ SOBOL1_REV[2][b[2] as usize]
        ^ SOBOL1_REV[3][b[3] as usize]
}

/// The point of index `i` of the second Sobol dimension, straight from the definition (the
/// XOR of the direction numbers of i's set bits): the reference for [`sobol1_rev`].
#[cfg(test)]
fn sobol1(i: u32) -> u32 {
    (0..32)
        .filter(|k| i & (1 << k) != 0)
        .fold(0, |x, k| x ^ SOBOL1_V[k])
}

/// A 32-bit fraction as a uniform number in [0, 1) with its 24 leading bits (every value is
/// exactly representable, and 1.0 is never returned).
#[inline]
fn unit(x: u32) -> f32 {
    (x >> 8) as f32 * (1.0 / 16_777_216.0)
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

/// Dimensions used together as one 2D sample; [`Sampler::Sobol`] stratifies them jointly.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pair {
    /// [`Dim::PixelX`], [`Dim::PixelY`].
    Pixel,
    /// [`Dim::DirU`], [`Dim::DirV`].
    Dir,
    /// [`Dim::LightU`], [`Dim::LightV`].
    Light,
}

impl Pair {
    #[inline(always)]
    fn dims(self) -> (Dim, Dim) {
        match self {
            Pair::Pixel => (Dim::PixelX, Dim::PixelY),
            Pair::Dir => (Dim::DirU, Dim::DirV),
            Pair::Light => (Dim::LightU, Dim::LightV),
        }
    }
}

impl Dim {
    /// The pair `self` belongs to and whether it is the pair's second coordinate.
    #[inline(always)]
    fn pair(self) -> Option<(Pair, bool)> {
        match self {
            Dim::PixelX => Some((Pair::Pixel, false)),
            Dim::PixelY => Some((Pair::Pixel, true)),
            Dim::DirU => Some((Pair::Dir, false)),
            Dim::DirV => Some((Pair::Dir, true)),
            Dim::LightU => Some((Pair::Light, false)),
            Dim::LightV => Some((Pair::Light, true)),
            Dim::Lobe | Dim::LightPick | Dim::Roulette => None,
        }
    }
}

/// How the random numbers of a render are drawn (see the module doc).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Sampler {
    /// Owen-scrambled Sobol points per pixel, stratified over the pixel's samples.
    #[default]
    Sobol,
    /// Independent hashed numbers.
    Independent,
}

/// The part of every key that depends on the seed alone: a tracer hashes it once.
#[inline]
pub(crate) fn seed_hash(seed: u64) -> u64 {
    mix64(seed ^ 0x9e37_79b9_7f4a_7c15)
}

impl Sampler {
    /// Key of the ray (pixel, sample, path) of a render with `seed`.
    #[inline]
    pub fn key(self, seed: u64, pixel: u32, sample: u32, path: PathString) -> RayKey {
        self.key_hashed(seed_hash(seed), pixel, sample, path)
    }

    /// [`Sampler::key`] from the seed's [`seed_hash`].
    #[inline(always)]
    pub(crate) fn key_hashed(self, h: u64, pixel: u32, sample: u32, path: PathString) -> RayKey {
        match self {
            // The sample is the index into the pixel's sequence, not part of the hash. It is
            // kept bit-reversed: the index shuffle takes it so (see `lk`).
            Sampler::Sobol => RayKey {
                hash: mix64(mix64(h ^ (u64::from(pixel) << 32)) ^ mix64(path.code())),
                sample_rev: sample.reverse_bits(),
                sobol: true,
            },
            Sampler::Independent => {
                let h = mix64(h ^ ((u64::from(pixel) << 32) | u64::from(sample)));
                RayKey {
                    hash: mix64(h ^ mix64(path.code())),
                    sample_rev: sample.reverse_bits(),
                    sobol: false,
                }
            }
        }
    }
}

/// The hashed identity of one ray; [`RayKey::uniform`] derives its random numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct RayKey {
    /// Hash of (seed, pixel, path), and of the sample too for the independent sampler.
    hash: u64,
    /// The sample index, bit-reversed.
    sample_rev: u32,
    sobol: bool,
}

impl RayKey {
    /// [`Sampler::key`] of [`Sampler::Independent`].
    #[inline]
    pub fn independent(seed: u64, pixel: u32, sample: u32, path: PathString) -> RayKey {
        Sampler::Independent.key(seed, pixel, sample, path)
    }

    /// The hash of this key's stream for `dim`. Inlined so that, for the constant dimension of
    /// a call site, the inner mix folds away.
    #[inline(always)]
    fn stream(self, dim: Dim) -> u64 {
        mix64(self.hash ^ mix64(dim as u64))
    }

    /// The reversed index of this key's sample in the sequence of stream `s`: the sample
    /// shuffled by an Owen scramble (`owen(sample, s)`), in the reversed domain. Reversed, the
    /// index is also the first (van der Corput) dimension's point of the shuffled index.
    #[inline(always)]
    fn shuffled_rev(self, s: u64) -> u32 {
        lk(self.sample_rev, s as u32)
    }

    /// A uniform number in [0, 1) with 24 random bits (every value is exactly representable,
    /// and 1.0 is never returned). For a dimension of a [`Pair`] it is that coordinate of
    /// [`RayKey::uniform2`].
    #[inline(always)]
    pub fn uniform(self, dim: Dim) -> f32 {
        if !self.sobol {
            return self.independent_uniform(dim);
        }
        match dim.pair() {
            Some((pair, second)) => {
                let (a, b) = self.sobol2(pair);
                if second { b } else { a }
            }
            None => {
                let s = self.stream(dim);
                // Dimension 0 of the sequence (van der Corput), shuffled and scrambled: the
                // reversed point is the shuffled index itself.
                let index = self.shuffled_rev(s).reverse_bits();
                unit(lk(index, (s >> 32) as u32).reverse_bits())
            }
        }
    }

    /// The two coordinates of `pair`, each as [`RayKey::uniform`].
    #[inline(always)]
    pub fn uniform2(self, pair: Pair) -> (f32, f32) {
        if self.sobol {
            self.sobol2(pair)
        } else {
            let (first, second) = pair.dims();
            (
                self.independent_uniform(first),
                self.independent_uniform(second),
            )
        }
    }

    /// [`RayKey::uniform`] of the independent sampler. `uniform` and `uniform2` call this and
    /// [`RayKey::sobol2`] rather than each other so that neither is recursive and both inline.
    #[inline(always)]
    fn independent_uniform(self, dim: Dim) -> f32 {
        unit((self.stream(dim) >> 32) as u32)
    }

    /// [`RayKey::uniform2`] of the Sobol sampler: for the shuffled index i, `owen(vdc(i))` and
    /// `owen(sobol1(i))` with independent seeds, computed on reversed values (reversed, vdc(i)
    /// is i and sobol1(i) is a table lookup on the reversed index).
    #[inline(always)]
    fn sobol2(self, pair: Pair) -> (f32, f32) {
        let s = self.stream(pair.dims().0);
        let rev = self.shuffled_rev(s);
        let x = lk(rev.reverse_bits(), (s >> 32) as u32);
        let y = lk(sobol1_rev(rev), mix64(s) as u32);
        // Both final reversals in one: a 64-bit reversal costs what a 32-bit one does and
        // swaps the halves: reversed x lands in the low half, reversed y in the high one.
        let both = ((u64::from(x) << 32) | u64::from(y)).reverse_bits();
        (unit(both as u32), unit((both >> 32) as u32))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_in_unit_interval_and_roughly_uniform() {
        for sampler in [Sampler::Sobol, Sampler::Independent] {
            let mut hist = [0u32; 16];
            let n = 160_000;
            for i in 0..n {
                let u = sampler.key(7, i, 0, PathString::EMPTY).uniform(Dim::DirU);
                assert!((0.0..1.0).contains(&u));
                hist[(u * 16.0) as usize] += 1;
            }
            let expected = n as f64 / 16.0;
            let chi2: f64 = hist
                .iter()
                .map(|&c| (c as f64 - expected).powi(2) / expected)
                .sum();
            // 15 degrees of freedom; 37.7 is the 0.1% critical value.
            assert!(chi2 < 37.7, "{sampler:?}: chi2 = {chi2}");
        }
    }

    #[test]
    fn the_numbers_of_a_key_do_not_change() {
        // Images are reproducible across versions only while these stay bit for bit.
        let p = PathString::parse("TDG").unwrap();
        let bits = |k: RayKey| {
            let (u, v) = k.uniform2(Pair::Dir);
            [k.uniform(Dim::Roulette), u, v, k.uniform(Dim::LightV)].map(f32::to_bits)
        };
        assert_eq!(
            bits(Sampler::Sobol.key(9, 40_000, 17, p)),
            [1_062_981_105, 1_051_149_470, 1_035_645_920, 1_035_536_744]
        );
        assert_eq!(
            bits(RayKey::independent(9, 40_000, 17, p)),
            [1_031_519_248, 1_060_030_470, 1_056_127_664, 1_062_360_090]
        );
    }

    #[test]
    fn keys_differ_by_every_field() {
        for s in [Sampler::Sobol, Sampler::Independent] {
            let d = PathString::parse("D").unwrap();
            let base = s.key(1, 2, 3, d);
            assert_ne!(base, s.key(2, 2, 3, d));
            assert_ne!(base, s.key(1, 3, 3, d));
            assert_ne!(base, s.key(1, 2, 4, d));
            assert_ne!(base, s.key(1, 2, 3, PathString::parse("G").unwrap()));
            assert_ne!(base.uniform(Dim::DirU), base.uniform(Dim::DirV));
        }
    }

    #[test]
    fn sobol_samples_of_a_pixel_are_stratified_in_pairs_and_singles() {
        // 256 samples of one pixel: in each of the 9 elementary grids 2^a × 2^b (a + b = 8)
        // every cell holds exactly one point, and in 1D each of 256 intervals one number.
        let d = PathString::parse("DD").unwrap();
        for pixel in [0, 17, 40_000] {
            let keys: Vec<RayKey> = (0..256)
                .map(|i| Sampler::Sobol.key(5, pixel, i, d))
                .collect();
            for pair in [Pair::Pixel, Pair::Dir, Pair::Light] {
                let pts: Vec<(f32, f32)> = keys.iter().map(|k| k.uniform2(pair)).collect();
                for a in 0..=8 {
                    let (nx, ny) = (1usize << a, 1usize << (8 - a));
                    let mut cells = vec![0u8; 256];
                    for &(x, y) in &pts {
                        let (cx, cy) = ((x * nx as f32) as usize, (y * ny as f32) as usize);
                        cells[cy * nx + cx] += 1;
                    }
                    assert!(cells.iter().all(|&c| c == 1), "{pair:?} {nx}×{ny}");
                }
            }
            for dim in [Dim::Lobe, Dim::LightPick, Dim::Roulette] {
                let mut cells = vec![0u8; 256];
                for k in &keys {
                    cells[(k.uniform(dim) * 256.0) as usize] += 1;
                }
                assert!(cells.iter().all(|&c| c == 1), "{dim:?}");
            }
            // The first 16 samples alone are a net too (a prefix of 2^m is stratified).
            let mut cells = [0u8; 16];
            for k in &keys[..16] {
                let (x, y) = k.uniform2(Pair::Dir);
                cells[(y * 4.0) as usize * 4 + (x * 4.0) as usize] += 1;
            }
            assert!(cells.iter().all(|&c| c == 1));
        }
    }

    #[test]
    fn second_sobol_dimension_is_the_pascal_matrix() {
        // The generator matrix of the (0, 2)-sequence's second dimension is Pascal's triangle
        // mod 2: digit j of the point of index i is the parity of the index bits k with
        // C(k, j) odd, i.e. (by Lucas) with j & k == j. Both the definition from direction
        // numbers and the reversed-domain table must give exactly that.
        let pascal = |i: u32| {
            (0..32u32).fold(0u32, |y, j| {
                let bit = (0..32u32)
                    .filter(|&k| j & k == j && i & (1 << k) != 0)
                    .count()
                    & 1;
                y | (bit as u32) << (31 - j)
            })
        };
        let first = [0.0, 0.5, 0.75, 0.25, 0.625, 0.125, 0.375, 0.875];
        for (i, &x) in first.iter().enumerate() {
            assert_eq!(f64::from(sobol1(i as u32)) / 2f64.powi(32), x);
        }
        let indices = (0..4096).chain((0..4096).map(|k| (mix64(k) >> 32) as u32));
        for i in indices {
            assert_eq!(sobol1(i), pascal(i), "index {i}");
            assert_eq!(
                sobol1_rev(i.reverse_bits()),
                sobol1(i).reverse_bits(),
                "index {i}"
            );
        }
    }

    #[test]
    fn sobol_numbers_are_shuffled_owen_scrambled_sobol_points() {
        // The reversed-domain computation is the definition: per stream s, the index is the
        // sample Owen-scrambled by s₀, and the numbers are owen(vdc(index), s₁) and
        // owen(sobol1(index), s₂), with s₀, s₁ the halves of s and s₂ a further hash.
        let path = PathString::parse("DG").unwrap();
        for (pixel, sample) in [
            (0, 0),
            (3, 1),
            (17, 255),
            (40_000, 1_000_003),
            (9, u32::MAX),
        ] {
            let k = Sampler::Sobol.key(9, pixel, sample, path);
            for pair in [Pair::Pixel, Pair::Dir, Pair::Light] {
                let s = k.stream(pair.dims().0);
                let index = owen(sample, s as u32);
                let x = unit(owen(index.reverse_bits(), (s >> 32) as u32));
                let y = unit(owen(sobol1(index), mix64(s) as u32));
                assert_eq!(k.uniform2(pair), (x, y), "{pair:?}");
                assert_eq!(k.uniform(pair.dims().0), x);
                assert_eq!(k.uniform(pair.dims().1), y);
            }
            for dim in [Dim::Lobe, Dim::LightPick, Dim::Roulette] {
                let s = k.stream(dim);
                let index = owen(sample, s as u32);
                let x = unit(owen(index.reverse_bits(), (s >> 32) as u32));
                assert_eq!(k.uniform(dim), x, "{dim:?}");
            }
        }
    }

    #[test]
    fn sobol_pairs_are_scrambled_independently() {
        // The same sample index in different pixels or pairs gives unrelated points:
        // the correlation of x across pixels and between pairs is at the 1/√n level.
        let n = 20_000;
        let corr = |f: &dyn Fn(u32) -> (f32, f32)| {
            let (mut sxy, mut sx, mut sy, mut sxx, mut syy) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for i in 0..n {
                let (x, y) = f(i);
                let (x, y) = (f64::from(x), f64::from(y));
                sxy += x * y;
                sx += x;
                sy += y;
                sxx += x * x;
                syy += y * y;
            }
            let k = f64::from(n);
            (sxy / k - sx * sy / k / k)
                / ((sxx / k - (sx / k).powi(2)) * (syy / k - (sy / k).powi(2))).sqrt()
        };
        let e = PathString::EMPTY;
        let c = corr(&|i| {
            let k = Sampler::Sobol.key(3, i, 0, e);
            (k.uniform(Dim::DirU), k.uniform(Dim::LightU))
        });
        assert!(c.abs() < 0.03, "pairs: {c}");
        let c = corr(&|i| {
            (
                Sampler::Sobol.key(3, 2 * i, 5, e).uniform(Dim::PixelX),
                Sampler::Sobol.key(3, 2 * i + 1, 5, e).uniform(Dim::PixelX),
            )
        });
        assert!(c.abs() < 0.03, "pixels: {c}");
    }
}
