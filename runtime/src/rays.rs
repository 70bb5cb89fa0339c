//! Rays per pixel from importance: an importance map turned into a per-pixel sample budget
//! (the seed paper's rays-per-pixel selective rendering, §3.1 and §3.2.1).
//!
//! A pixel of importance `I` in [0, 1] gets `q(I)` samples, between `min` and `max`:
//!
//! ```text
//! linear     q = min + round(I · (max − min))
//! steps:N    q = min + round(k · (max − min) / (N − 1)),   k = min(⌊I · N⌋, N − 1)
//! ```
//!
//! `steps:N` cuts [0, 1] into N equal quality levels, as the paper's renderers do with a few
//! discrete qualities (`steps:2`: `min` below importance ½, `max` from it on). Both are
//! monotone in `I`, give `min` at 0 and `max` at 1. The samples of a pixel are its first `q`
//! sample indices ([`SampleBudget::PerPixel`]), so a pixel given `q` samples renders exactly
//! what it renders in a uniform `q`-sample render.

use std::fmt;

use crate::importance::ImportanceMap;
use crate::render::SampleBudget;

/// How importance becomes a sample count between the bounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mapping {
    /// Proportional to importance, rounded to the nearest count.
    Linear,
    /// `N` ≥ 2 equal levels of importance, each with one count.
    Steps(u32),
}

/// Rays per pixel between `min` and `max` by importance.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RaysPerPixel {
    /// Samples of a pixel of importance 0 (at least 1).
    pub min: u32,
    /// Samples of a pixel of importance 1 (at least `min`).
    pub max: u32,
    /// The rule in between.
    pub mapping: Mapping,
}

/// A range or mapping that does not parse or has no meaning, with the reason.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RaysError(pub String);

impl fmt::Display for RaysError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for RaysError {}

impl RaysPerPixel {
    /// `MIN..MAX` (e.g. `1..16`) and a mapping (`linear` or `steps:N`), checked against the
    /// largest sample count `limit`.
    pub fn parse(range: &str, mapping: &str, limit: u32) -> Result<RaysPerPixel, RaysError> {
        let bad = || RaysError(format!("`{range}`: expected MIN..MAX, e.g. 1..16"));
        let (lo, hi) = range.split_once("..").ok_or_else(bad)?;
        let lo: u32 = lo.trim().parse().map_err(|_| bad())?;
        let hi: u32 = hi.trim().parse().map_err(|_| bad())?;
        let mapping = match mapping.trim() {
            "linear" => Mapping::Linear,
            m => match m.strip_prefix("steps:").map(str::parse::<u32>) {
                Some(Ok(n)) => Mapping::Steps(n),
                _ => {
                    return Err(RaysError(format!(
                        "mapping `{m}`: expected `linear` or `steps:N`"
                    )));
                }
            },
        };
        let rays = RaysPerPixel {
            min: lo,
            max: hi,
            mapping,
        };
        rays.validate(limit)?;
        Ok(rays)
    }

    /// Refuses bounds of 0, `min` > `max`, `max` above `limit`, or fewer than two steps.
    pub fn validate(&self, limit: u32) -> Result<(), RaysError> {
        if self.min == 0 {
            return Err(RaysError(format!(
                "{}..{}: every pixel needs at least one ray (MIN ≥ 1)",
                self.min, self.max
            )));
        }
        if self.min > self.max {
            return Err(RaysError(format!(
                "{}..{}: MIN is above MAX",
                self.min, self.max
            )));
        }
        if self.max > limit {
            return Err(RaysError(format!(
                "{}..{}: MAX is above the sample limit of {limit}",
                self.min, self.max
            )));
        }
        if let Mapping::Steps(n) = self.mapping {
            if n < 2 {
                return Err(RaysError(format!("steps:{n}: give at least 2 levels")));
            }
        }
        Ok(())
    }

    /// The samples of a pixel of importance `i` (clamped to [0, 1]; NaN counts as 0).
    pub fn count(&self, i: f32) -> u32 {
        let i = if i.is_nan() { 0.0 } else { i.clamp(0.0, 1.0) };
        let span = f64::from(self.max - self.min);
        let extra = match self.mapping {
            Mapping::Linear => (f64::from(i) * span).round(),
            Mapping::Steps(n) => {
                let k = ((f64::from(i) * f64::from(n)).floor()).min(f64::from(n - 1));
                (k * span / f64::from(n - 1)).round()
            }
        };
        self.min + extra as u32
    }

    /// The per-pixel budget of a map.
    pub fn budget(&self, map: &ImportanceMap) -> SampleBudget {
        SampleBudget::PerPixel(map.values().iter().map(|&i| self.count(i)).collect())
    }
}

impl fmt::Display for Mapping {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Mapping::Linear => f.write_str("linear"),
            Mapping::Steps(n) => write!(f, "steps:{n}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_are_monotone_and_hit_both_bounds() {
        for mapping in [Mapping::Linear, Mapping::Steps(2), Mapping::Steps(5)] {
            let r = RaysPerPixel {
                min: 1,
                max: 16,
                mapping,
            };
            assert_eq!(r.count(0.0), 1, "{mapping}");
            assert_eq!(r.count(1.0), 16, "{mapping}");
            let mut last = 0;
            for k in 0..=1000 {
                let q = r.count(k as f32 / 1000.0);
                assert!(q >= last && (1..=16).contains(&q), "{mapping} at {k}");
                last = q;
            }
        }
    }

    #[test]
    fn the_documented_rules_give_these_counts() {
        let linear = RaysPerPixel {
            min: 1,
            max: 16,
            mapping: Mapping::Linear,
        };
        // 1 + round(0.5 · 15) = 1 + 8 (round half away from zero).
        assert_eq!(linear.count(0.5), 9);
        assert_eq!(linear.count(0.2), 4);
        assert_eq!(linear.count(f32::NAN), 1);
        assert_eq!(linear.count(7.0), 16);
        let two = RaysPerPixel {
            mapping: Mapping::Steps(2),
            ..linear
        };
        assert_eq!((two.count(0.499), two.count(0.5)), (1, 16));
        let four = RaysPerPixel {
            min: 1,
            max: 10,
            mapping: Mapping::Steps(4),
        };
        // Levels 0..3 at 1, 4, 7, 10.
        let got: Vec<u32> = [0.1, 0.3, 0.6, 0.8].map(|i| four.count(i)).to_vec();
        assert_eq!(got, vec![1, 4, 7, 10]);
    }

    #[test]
    fn bad_ranges_and_mappings_are_refused_with_the_reason() {
        for (range, mapping, says) in [
            ("0..4", "linear", "at least one ray"),
            ("8..4", "linear", "MIN is above MAX"),
            ("1..99999", "linear", "sample limit"),
            ("1-4", "linear", "MIN..MAX"),
            ("a..4", "linear", "MIN..MAX"),
            ("1..4", "cubic", "linear"),
            ("1..4", "steps:1", "at least 2"),
            ("1..4", "steps:x", "steps:N"),
        ] {
            let e = RaysPerPixel::parse(range, mapping, 4096).expect_err(range);
            assert!(e.0.contains(says), "{range} {mapping}: {e}");
        }
        assert_eq!(
            RaysPerPixel::parse("2..2", "steps:3", 4096),
            Ok(RaysPerPixel {
                min: 2,
                max: 2,
                mapping: Mapping::Steps(3)
            })
        );
    }
}
