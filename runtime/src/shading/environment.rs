//! Environment light: radiance arriving from infinitely far away, seen by every ray that
//! leaves the scene and sampled by next-event estimation. Two kinds, as the reference's
//! `constant` and `envmap` emitters:
//!
//! * constant: the same radiance from every direction, sampled uniformly over the sphere;
//! * an equirectangular (latitude–longitude) map: direction d in the map's frame has
//!   u = atan2(d.x, −d.z) / 2π and v = acos(d.y) / π (+y up, u = 0 towards −z). The radiance
//!   is the bilinear interpolation of the texels with texel x centred at u = (x + ½)/W
//!   (periodic in u) and row y at v = y/(H − 1), so the first and last rows are the poles —
//!   exactly the reference's lookup. Sampling follows the reference's warp: the density in
//!   (u, v) is proportional to the bilinear interpolation of each texel's luminance times
//!   sin θ of its row, sampled exactly (a cell between four texel centres by its integral,
//!   then v by the linear marginal, then u by the linear conditional); the solid-angle
//!   density is the (u, v) density over 2π² sin θ. Where that density is zero (black texels,
//!   the pole rows) BSDF sampling alone covers the radiance, with MIS weight 1.

use glam::{Mat3, Vec2, Vec3};
use std::f32::consts::{PI, TAU};

use crate::film::luminance;

/// A sampled direction towards the environment.
#[derive(Clone, Copy, Debug)]
pub struct EnvironmentSample {
    /// Unit world direction towards the environment.
    pub dir: Vec3,
    /// Radiance arriving along `-dir`.
    pub radiance: Vec3,
    /// Solid-angle density of the sample.
    pub pdf: f32,
}

/// Light from infinitely far away.
#[derive(Clone, Debug, PartialEq)]
pub enum Environment {
    /// The same radiance from every direction.
    Constant(Vec3),
    /// An equirectangular map.
    Map(EnvironmentMap),
}

impl Environment {
    /// Radiance arriving from direction `dir` (unit, world, pointing away from the scene).
    pub fn eval(&self, dir: Vec3) -> Vec3 {
        match self {
            Environment::Constant(l) => *l,
            Environment::Map(m) => m.eval(dir),
        }
    }

    /// Solid-angle density with which [`Environment::sample`] picks `dir`.
    pub fn pdf(&self, dir: Vec3) -> f32 {
        match self {
            Environment::Constant(_) => 1.0 / (4.0 * PI),
            Environment::Map(m) => m.pdf(dir),
        }
    }

    /// A direction sampled with `u`; `None` where the density is zero.
    pub fn sample(&self, u: Vec2) -> Option<EnvironmentSample> {
        match self {
            Environment::Constant(l) => {
                let z = 1.0 - 2.0 * u.x;
                let r = (1.0 - z * z).max(0.0).sqrt();
                let phi = TAU * u.y;
                Some(EnvironmentSample {
                    dir: Vec3::new(r * phi.cos(), r * phi.sin(), z),
                    radiance: *l,
                    pdf: 1.0 / (4.0 * PI),
                })
            }
            Environment::Map(m) => m.sample(u),
        }
    }

    /// A hash of the parameters, for the scene's fingerprint.
    pub fn hash_into(&self, h: &mut impl std::hash::Hasher) {
        use std::hash::Hash;
        match self {
            Environment::Constant(l) => l.to_array().map(f32::to_bits).hash(h),
            Environment::Map(m) => {
                (m.width, m.height).hash(h);
                m.to_local.to_cols_array().map(f32::to_bits).hash(h);
                for t in &m.texels {
                    t.to_array().map(f32::to_bits).hash(h);
                }
            }
        }
    }
}

/// An equirectangular environment map with its sampling distribution.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvironmentMap {
    width: usize,
    height: usize,
    /// Radiance (scale applied), row-major, row 0 at the north pole (+y).
    texels: Vec<Vec3>,
    /// World → map frame (the inverse of the map's rotation).
    to_local: Mat3,
    /// Map frame → world.
    to_world: Mat3,
    /// Per texel, luminance × sin θ of its row: the sampling density at the texel centres.
    weights: Vec<f64>,
    /// Inclusive prefix sums of the row weights over the `height − 1` rows of cells.
    row_cdf: Vec<f64>,
    /// Per cell row, inclusive prefix sums of the cell weights (`width` cells each).
    cell_cdf: Vec<f64>,
    /// Total weight.
    total: f64,
}

/// Why an environment map cannot be built.
#[derive(Clone, Debug, PartialEq)]
pub enum EnvironmentError {
    /// Fewer than 2 × 3 texels (the reference's minimum).
    TooSmall(usize, usize),
    /// A texel is negative or not finite.
    BadTexel,
    /// The rotation is not orthonormal (a scale, a shear or a NaN).
    NotRotation,
}

impl std::fmt::Display for EnvironmentError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EnvironmentError::TooSmall(w, h) => {
                write!(
                    f,
                    "the map is {w}x{h}; an environment map needs at least 2x3 texels"
                )
            }
            EnvironmentError::BadTexel => {
                write!(f, "the map has negative or non-finite texels")
            }
            EnvironmentError::NotRotation => write!(
                f,
                "the environment's to_world must be a rotation (orthonormal, no scale or shear)"
            ),
        }
    }
}

impl EnvironmentMap {
    /// A map of `width` × `height` linear texels (row 0 at the top), radiance multiplied by
    /// `scale`, rotated into the world by `to_world`.
    pub fn new(
        width: usize,
        height: usize,
        texels: &[Vec3],
        scale: f32,
        to_world: Mat3,
    ) -> Result<EnvironmentMap, EnvironmentError> {
        if width < 2 || height < 3 || texels.len() != width * height {
            return Err(EnvironmentError::TooSmall(width, height));
        }
        let texels: Vec<Vec3> = texels.iter().map(|t| *t * scale).collect();
        if texels
            .iter()
            .any(|t| !t.is_finite() || t.min_element() < 0.0)
        {
            return Err(EnvironmentError::BadTexel);
        }
        let orthonormal = (to_world.transpose() * to_world - Mat3::IDENTITY)
            .to_cols_array()
            .iter()
            .all(|e| e.abs() < 1e-4);
        if !orthonormal {
            return Err(EnvironmentError::NotRotation);
        }
        let weights: Vec<f64> = (0..height)
            .flat_map(|y| {
                let sin = (y as f64 / (height - 1) as f64 * std::f64::consts::PI).sin();
                let texels = &texels;
                (0..width).map(move |x| {
                    sin * f64::from(luminance(texels[y * width + x].to_array()).max(0.0))
                })
            })
            .collect();
        let w = |x: usize, y: usize| weights[y * width + x % width];
        let mut row_cdf = Vec::with_capacity(height - 1);
        let mut cell_cdf = Vec::with_capacity((height - 1) * width);
        let mut total = 0.0f64;
        for y in 0..height - 1 {
            let mut acc = 0.0f64;
            for x in 0..width {
                // The integral of the bilinear interpolant over the unit cell.
                acc += 0.25 * (w(x, y) + w(x + 1, y) + w(x, y + 1) + w(x + 1, y + 1));
                cell_cdf.push(acc);
            }
            total += acc;
            row_cdf.push(total);
        }
        Ok(EnvironmentMap {
            width,
            height,
            texels,
            to_local: to_world.transpose(),
            to_world,
            weights,
            row_cdf,
            cell_cdf,
            total,
        })
    }

    /// (u, v) of a map-frame direction.
    fn uv(d: Vec3) -> Vec2 {
        let u = d.x.atan2(-d.z) * (0.5 / PI);
        let v = d.y.clamp(-1.0, 1.0).acos() / PI;
        Vec2::new(u - u.floor(), v)
    }

    /// Cell coordinates of (u, v): x in [0, width), y in [0, height − 1].
    fn cell_coords(&self, uv: Vec2) -> (f32, f32) {
        let u = uv.x - 0.5 / self.width as f32;
        let u = u - u.floor();
        (u * self.width as f32, uv.y * (self.height - 1) as f32)
    }

    fn texel(&self, x: usize, y: usize) -> Vec3 {
        self.texels[y * self.width + x % self.width]
    }

    fn eval(&self, dir: Vec3) -> Vec3 {
        let (x, y) = self.cell_coords(Self::uv(self.to_local * dir));
        let x0 = (x as usize).min(self.width - 1);
        let y0 = (y as usize).min(self.height - 2);
        let (wx, wy) = (x - x0 as f32, y - y0 as f32);
        let top = self.texel(x0, y0) * (1.0 - wx) + self.texel(x0 + 1, y0) * wx;
        let bottom = self.texel(x0, y0 + 1) * (1.0 - wx) + self.texel(x0 + 1, y0 + 1) * wx;
        top * (1.0 - wy) + bottom * wy
    }

    /// The four sampling weights of the cell whose top-left texel is (x, y).
    fn corners(&self, x: usize, y: usize) -> [f64; 4] {
        let w = |x: usize, y: usize| self.weights[y * self.width + x % self.width];
        [w(x, y), w(x + 1, y), w(x, y + 1), w(x + 1, y + 1)]
    }

    fn pdf(&self, dir: Vec3) -> f32 {
        if self.total <= 0.0 {
            return 0.0;
        }
        let d = self.to_local * dir;
        let (x, y) = self.cell_coords(Self::uv(d));
        let x0 = (x as usize).min(self.width - 1);
        let y0 = (y as usize).min(self.height - 2);
        let (wx, wy) = (f64::from(x - x0 as f32), f64::from(y - y0 as f32));
        let [a, b, c, e] = self.corners(x0, y0);
        let f = (1.0 - wy) * ((1.0 - wx) * a + wx * b) + wy * ((1.0 - wx) * c + wx * e);
        let cells = (self.width * (self.height - 1)) as f64;
        let pdf_uv = f / self.total * cells;
        let sin = f64::from((d.x * d.x + d.z * d.z).sqrt());
        if sin <= 0.0 {
            return 0.0;
        }
        (pdf_uv / (2.0 * std::f64::consts::PI * std::f64::consts::PI * sin)) as f32
    }

    fn sample(&self, u: Vec2) -> Option<EnvironmentSample> {
        if self.total <= 0.0 {
            return None;
        }
        let pick =
            |cdf: &[f64], target: f64| cdf.partition_point(|&c| c <= target).min(cdf.len() - 1);
        let target = f64::from(u.x) * self.total;
        let y = pick(&self.row_cdf, target);
        let row_start = if y > 0 { self.row_cdf[y - 1] } else { 0.0 };
        let row = &self.cell_cdf[y * self.width..(y + 1) * self.width];
        let x = pick(row, target - row_start);
        let cell_start = row_start + if x > 0 { row[x - 1] } else { 0.0 };
        let cell_weight = row[x] - if x > 0 { row[x - 1] } else { 0.0 };
        if cell_weight <= 0.0 {
            return None;
        }
        // What is left of u.x inside the cell, and u.y, place the point in it.
        let ux = ((target - cell_start) / cell_weight).clamp(0.0, 1.0);
        let [a, b, c, e] = self.corners(x, y);
        let wy = sample_linear(0.5 * (a + b), 0.5 * (c + e), f64::from(u.y));
        let wx = sample_linear((1.0 - wy) * a + wy * c, (1.0 - wy) * b + wy * e, ux);
        let cu = (x as f64 + wx + 0.5) / self.width as f64;
        let cv = (y as f64 + wy) / (self.height - 1) as f64;
        let (theta, phi) = (
            (cv * std::f64::consts::PI) as f32,
            (cu * std::f64::consts::TAU) as f32,
        );
        let (sin_t, cos_t) = theta.sin_cos();
        let local = Vec3::new(phi.sin() * sin_t, cos_t, -phi.cos() * sin_t);
        let dir = (self.to_world * local).normalize();
        let pdf = self.pdf(dir);
        if !(pdf > 0.0 && pdf.is_finite()) {
            return None;
        }
        Some(EnvironmentSample {
            dir,
            radiance: self.eval(dir),
            pdf,
        })
    }
}

/// t in [0, 1] with density proportional to (1 − t)·p + t·q (p, q ≥ 0), from u in [0, 1]:
/// the inverse of the cumulative p·t + (q − p)·t²/2, written without the cancellation of the
/// textbook root near p = q.
fn sample_linear(p: f64, q: f64, u: f64) -> f64 {
    let r = ((1.0 - u) * p * p + u * q * q).sqrt();
    if p + r <= 0.0 {
        return u;
    }
    (u * (p + q) / (p + r)).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(width: usize, height: usize, f: impl Fn(usize, usize) -> Vec3) -> EnvironmentMap {
        let texels: Vec<Vec3> = (0..height)
            .flat_map(|y| (0..width).map(move |x| (x, y)))
            .map(|(x, y)| f(x, y))
            .collect();
        EnvironmentMap::new(width, height, &texels, 1.0, Mat3::IDENTITY).unwrap()
    }

    fn direction(u: f32, v: f32) -> Vec3 {
        let (theta, phi) = (v * PI, u * TAU);
        Vec3::new(
            phi.sin() * theta.sin(),
            theta.cos(),
            -phi.cos() * theta.sin(),
        )
    }

    #[test]
    fn lookup_follows_the_references_texel_placement() {
        // The values Mitsuba 3.9.1's envmap returns for a 4 × 3 map with texel (x, y) =
        // (x, y, 1), read from `mi.load_dict({'type': 'envmap', 'bitmap': ...}).eval(si)`.
        let m = map(4, 3, |x, y| Vec3::new(x as f32, y as f32, 1.0));
        let cases = [
            ((0.125, 0.5), Vec3::new(0.0, 1.0, 1.0)),
            ((0.25, 0.5), Vec3::new(0.5, 1.0, 1.0)),
            ((0.0, 0.5), Vec3::new(1.5, 1.0, 1.0)),
            ((0.375, 0.25), Vec3::new(1.0, 0.5, 1.0)),
        ];
        for ((u, v), expected) in cases {
            let got = m.eval(direction(u, v));
            assert!(
                (got - expected).length() < 1e-4,
                "({u}, {v}): {got} vs {expected}"
            );
        }
    }

    #[test]
    fn sampling_density_integrates_to_one_and_matches_the_samples() {
        let m = map(8, 5, |x, y| Vec3::splat(1.0 + (x * 3 + y * 7) as f32 % 5.0));
        // ∫ pdf dω over a fine grid of directions.
        let n = 400;
        let mut integral = 0.0f64;
        for i in 0..n {
            for j in 0..2 * n {
                let theta = (i as f64 + 0.5) / n as f64 * std::f64::consts::PI;
                let phi = (j as f64 + 0.5) / (2 * n) as f64 * std::f64::consts::TAU;
                let d = Vec3::new(
                    (phi.sin() * theta.sin()) as f32,
                    theta.cos() as f32,
                    (-phi.cos() * theta.sin()) as f32,
                );
                let dw = theta.sin() * (std::f64::consts::PI / n as f64).powi(2);
                integral += f64::from(m.pdf(d)) * dw;
            }
        }
        assert!((integral - 1.0).abs() < 2e-3, "∫pdf = {integral}");
        // Each sample reports the density that pdf() gives its direction.
        for i in 0..64 {
            let u = Vec2::new(
                (i as f32 + 0.5) / 64.0,
                ((i * 37) % 64) as f32 / 64.0 + 0.007,
            );
            let s = Environment::Map(m.clone()).sample(u).expect("a sample");
            assert!((s.pdf - m.pdf(s.dir)).abs() <= 1e-4 * s.pdf);
            assert!((s.dir.length() - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn linear_sampling_inverts_its_cumulative() {
        for (p, q) in [(1.0, 1.0), (0.0, 2.0), (3.0, 0.0), (0.2, 0.7)] {
            for i in 0..=10 {
                let u = f64::from(i) / 10.0;
                let t = sample_linear(p, q, u);
                let cdf = (p * t + (q - p) * t * t / 2.0) / ((p + q) / 2.0);
                assert!(
                    (cdf - u).abs() < 1e-12,
                    "p {p} q {q} u {u}: t {t}, cdf {cdf}"
                );
            }
        }
        assert_eq!(sample_linear(0.0, 0.0, 0.3), 0.3);
    }

    #[test]
    fn rotation_and_size_are_checked() {
        let t = vec![Vec3::ONE; 6];
        assert_eq!(
            EnvironmentMap::new(2, 2, &t[..4], 1.0, Mat3::IDENTITY),
            Err(EnvironmentError::TooSmall(2, 2))
        );
        assert_eq!(
            EnvironmentMap::new(2, 3, &t, 1.0, Mat3::from_diagonal(Vec3::splat(2.0))),
            Err(EnvironmentError::NotRotation)
        );
        let mut bad = t.clone();
        bad[3] = Vec3::splat(f32::NAN);
        assert_eq!(
            EnvironmentMap::new(2, 3, &bad, 1.0, Mat3::IDENTITY),
            Err(EnvironmentError::BadTexel)
        );
    }
}
