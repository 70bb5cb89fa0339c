//! Irradiance records (Ward, Rubinstein & Clear 1988) with rotational and translational
//! gradients (Ward & Heckbert 1992), made from a stratified cosine-weighted hemisphere.

use glam::Vec3;
use std::f32::consts::{PI, TAU};

use crate::shading::frame::Frame;

/// The stratification of a record's hemisphere: `m` rings of equal cosine-weighted measure
/// (sin²θ uniform) by `n` sectors of equal azimuth, one direction per stratum.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Strata {
    /// Rings (θ).
    pub m: u32,
    /// Sectors (φ).
    pub n: u32,
}

impl Strata {
    /// About `rays` strata with sectors ≈ π × rings, Ward's proportion (strata of about
    /// square solid angle); at least 2 × 3 so that every gradient term has neighbours.
    pub fn about(rays: u32) -> Strata {
        let m = ((f64::from(rays) / std::f64::consts::PI).sqrt().round() as u32).max(2);
        let n = (rays / m).max(3);
        Strata { m, n }
    }

    /// Directions (rays) of a record.
    pub fn count(self) -> usize {
        (self.m * self.n) as usize
    }

    /// The local direction of stratum (ring `j`, sector `k`) at jitter `(u, v)` in
    /// `[0, 1)²`, and its cosine-weighted density.
    pub fn direction(self, j: u32, k: u32, (u, v): (f32, f32)) -> (Vec3, f32) {
        let s2 = ((j as f32 + u) / self.m as f32).min(1.0 - f32::EPSILON);
        let sin_t = s2.sqrt();
        let cos_t = (1.0 - s2).sqrt();
        let phi = TAU * (k as f32 + v) / self.n as f32;
        let dir = Vec3::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t);
        (dir, cos_t / PI)
    }
}

/// One stratum's sample: its local direction, the radiance it brought back and the distance
/// to its first hit (infinite when it left the scene or was not executed).
#[derive(Clone, Copy, Debug)]
pub struct StratumSample {
    /// Local direction (z along the record's normal).
    pub dir: Vec3,
    /// Radiance (RGB).
    pub radiance: Vec3,
    /// Distance to the first hit.
    pub distance: f32,
}

/// A cached irradiance value: where, facing where, how much, how far it holds, and how it
/// changes.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Record {
    /// Position.
    pub p: Vec3,
    /// Unit normal (of the side the viewer saw).
    pub n: Vec3,
    /// Irradiance (RGB): ∫ L cos θ dω.
    pub e: Vec3,
    /// Harmonic mean distance to the surfaces seen from `p`, clamped to the cache's range.
    pub r: f32,
    /// Rotational gradient per channel (world space): dE per radian of normal rotation.
    pub grad_r: [Vec3; 3],
    /// Translational gradient per channel (world space): dE per unit of displacement.
    pub grad_t: [Vec3; 3],
    /// The pixel whose centre's camera hit made the record.
    pub pixel: u32,
}

impl Record {
    /// A record at `p` in `frame` from its strata's samples (ring-major: index `j·n + k`),
    /// its distance clamped to `[r_min, r_max]`.
    pub fn from_samples(
        p: Vec3,
        frame: &Frame,
        strata: Strata,
        samples: &[StratumSample],
        (r_min, r_max): (f32, f32),
        pixel: u32,
    ) -> Record {
        let (m, n) = (strata.m as usize, strata.n as usize);
        assert_eq!(samples.len(), m * n, "one sample per stratum");
        let at = |j: usize, k: usize| &samples[j * n + k];
        let scale = PI / (m * n) as f32;
        let mut e = Vec3::ZERO;
        let mut inv_sum = 0.0f32;
        let mut grad_r = [Vec3::ZERO; 3];
        let mut grad_t = [Vec3::ZERO; 3];
        for (i, s) in samples.iter().enumerate() {
            e += s.radiance;
            if s.distance.is_finite() && s.distance > 0.0 {
                inv_sum += 1.0 / s.distance;
            }
            // Rotating the normal by δ changes cos θ of ω by δ·(n × ω) = δ·sinθ·v(φ), so
            // ∇r = ∫ L sinθ v(φ) dω, estimated with the cosine-weighted density as
            // π/(MN) Σ tanθ L v(φ). tanθ is taken at the ring's centre, as Ward & Heckbert
            // do: at the jittered direction it is unbounded near the horizon, and its heavy
            // tail would make the gradient's noise, not its value, decide the extrapolation.
            let j = i / n;
            let s2 = (j as f32 + 0.5) / m as f32;
            let tan_t = (s2 / (1.0 - s2)).sqrt();
            let sin_t = (s.dir.x * s.dir.x + s.dir.y * s.dir.y).sqrt();
            if sin_t > 0.0 {
                let v = Vec3::new(-s.dir.y / sin_t, s.dir.x / sin_t, 0.0);
                let w = scale * tan_t;
                for (c, g) in grad_r.iter_mut().enumerate() {
                    *g += v * (w * s.radiance[c]);
                }
            }
        }
        e *= scale;
        // Ward & Heckbert's translational gradient: the change of each stratum's solid angle
        // as its walls move with the point, from the radiance differences across the
        // walls between rings (u_k, radial) and between sectors (v_k⁻, tangential), each
        // over the nearer of the two distances.
        let fm = m as f32;
        let sin_minus = |j: usize| (j as f32 / fm).sqrt();
        for k in 0..n {
            let phi = TAU * (k as f32 + 0.5) / n as f32;
            let u_k = Vec3::new(phi.cos(), phi.sin(), 0.0);
            let phi_minus = TAU * k as f32 / n as f32;
            let v_minus = Vec3::new(-phi_minus.sin(), phi_minus.cos(), 0.0);
            let km = (k + n - 1) % n;
            for j in 0..m {
                if j > 0 {
                    let s = sin_minus(j);
                    let cos2 = 1.0 - s * s;
                    let r = at(j, k).distance.min(at(j - 1, k).distance);
                    if r.is_finite() && r > 0.0 {
                        let w = TAU / n as f32 * s * cos2 / r;
                        let d = at(j, k).radiance - at(j - 1, k).radiance;
                        for (c, g) in grad_t.iter_mut().enumerate() {
                            *g += u_k * (w * d[c]);
                        }
                    }
                }
                let r = at(j, k).distance.min(at(j, km).distance);
                if r.is_finite() && r > 0.0 {
                    let w = (sin_minus(j + 1) - sin_minus(j)) / r;
                    let d = at(j, k).radiance - at(j, km).radiance;
                    for (c, g) in grad_t.iter_mut().enumerate() {
                        *g += v_minus * (w * d[c]);
                    }
                }
            }
        }
        let harmonic = if inv_sum > 0.0 {
            samples.len() as f32 / inv_sum
        } else {
            f32::INFINITY
        };
        Record {
            p,
            n: frame.n,
            e,
            r: harmonic.clamp(r_min, r_max),
            grad_r: grad_r.map(|g| frame.to_world(g)),
            grad_t: grad_t.map(|g| frame.to_world(g)),
            pixel,
        }
    }

    /// Ward's weight at `p` with normal `n`: 1 / (|p − pᵢ|/Rᵢ + √(1 − n·nᵢ)), the inverse of
    /// the split-sphere bound on the relative error of using this record there. Zero for a
    /// point facing away or lying behind the record's tangent plane (the record is "in
    /// front" of it: it sees what the point does not).
    pub fn weight(&self, p: Vec3, n: Vec3) -> f32 {
        let cos = n.dot(self.n);
        if cos <= 0.0 {
            return 0.0;
        }
        let d = p - self.p;
        // Ward's in-front test, with a tolerance for points on the same plane.
        if d.dot(n + self.n) * 0.5 < -0.01 * self.r {
            return 0.0;
        }
        // At the record's own point the weight is bounded, so that sums stay finite.
        let err = d.length() / self.r + (1.0 - cos).max(0.0).sqrt();
        1.0 / err.max(1e-6)
    }

    /// The record's irradiance moved to `p` and turned to `n` by its gradients.
    ///
    /// Each stratum's radiance is one path's, so the gradients are noisy estimates of
    /// mean zero where irradiance is flat; a correction that would turn the irradiance
    /// negative, if cut at 0, would bias it upwards. The correction is therefore limited to
    /// half the record's value either way: a symmetric limit keeps symmetric noise unbiased,
    /// and a real gradient that large is beyond what a first-order extrapolation holds.
    pub fn extrapolate(&self, p: Vec3, n: Vec3) -> Vec3 {
        let axis = self.n.cross(n);
        let d = p - self.p;
        let mut e = self.e;
        for c in 0..3 {
            let limit = 0.5 * self.e[c];
            let correction = axis.dot(self.grad_r[c]) + d.dot(self.grad_t[c]);
            e[c] += correction.max(-limit).min(limit);
        }
        e
    }
}
