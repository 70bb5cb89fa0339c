//! Exact rationals in `[0, 1]` for importance values and mask thresholds.
//!
//! Thresholds are `(k-1)/n`; comparing them with floats would put band
//! boundaries a rounding error away from where the language changes, so
//! both sides of every comparison are exact.

use std::cmp::Ordering;
use std::fmt;

/// `num / den` in lowest terms, `den >= 1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Ratio {
    num: u64,
    den: u64,
}

fn gcd(mut a: u64, mut b: u64) -> u64 {
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}

impl Ratio {
    /// 0, the lowest importance.
    pub const ZERO: Ratio = Ratio { num: 0, den: 1 };
    /// 1, the highest importance.
    pub const ONE: Ratio = Ratio { num: 1, den: 1 };

    /// `num / den` reduced; `None` when `den == 0`.
    pub fn new(num: u64, den: u64) -> Option<Ratio> {
        if den == 0 {
            return None;
        }
        let g = gcd(num, den).max(1);
        Some(Ratio {
            num: num / g,
            den: den / g,
        })
    }

    /// The numerator, in lowest terms.
    pub fn num(self) -> u64 {
        self.num
    }

    /// The denominator, in lowest terms; at least 1.
    pub fn den(self) -> u64 {
        self.den
    }

    /// The nearest `f64`, for display and JSON; comparisons use the ratio itself.
    pub fn to_f64(self) -> f64 {
        self.num as f64 / self.den as f64
    }

    /// Whether an `f32` importance (as the tracer stores it) lies strictly
    /// above this ratio. Exact: `i * den` is computed in `f64`, where a
    /// 24-bit mantissa times a denominator below 2^29 cannot round.
    pub fn below_f32(self, importance: f32) -> bool {
        debug_assert!(self.den < 1 << 29);
        f64::from(importance) * self.den as f64 > self.num as f64
    }

    /// Parse `0`, `1`, `0.25`, `.5` or `1/3`; the value must lie in `[0, 1]`.
    pub fn parse(s: &str) -> Option<Ratio> {
        let s = s.trim();
        if let Some((n, d)) = s.split_once('/') {
            let (n, d) = (n.trim().parse().ok()?, d.trim().parse().ok()?);
            return Ratio::new(n, d).filter(|r| *r <= Ratio::ONE);
        }
        let (int, frac) = s.split_once('.').unwrap_or((s, ""));
        let digits = |t: &str| t.bytes().all(|b| b.is_ascii_digit());
        if (int.is_empty() && frac.is_empty()) || !digits(int) || !digits(frac) {
            return None;
        }
        // At most 18 fractional digits keep 10^d inside a u64.
        let frac = frac.trim_end_matches('0');
        if frac.len() > 18 || int.len() > 18 {
            return None;
        }
        let den = 10u64.pow(frac.len() as u32);
        let int: u64 = if int.is_empty() { 0 } else { int.parse().ok()? };
        let frac: u64 = if frac.is_empty() {
            0
        } else {
            frac.parse().ok()?
        };
        let num = int.checked_mul(den)?.checked_add(frac)?;
        Ratio::new(num, den).filter(|r| *r <= Ratio::ONE)
    }
}

impl Ord for Ratio {
    fn cmp(&self, other: &Ratio) -> Ordering {
        (u128::from(self.num) * u128::from(other.den))
            .cmp(&(u128::from(other.num) * u128::from(self.den)))
    }
}

impl PartialOrd for Ratio {
    fn partial_cmp(&self, other: &Ratio) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl fmt::Display for Ratio {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.den == 1 {
            write!(f, "{}", self.num)
        } else {
            write!(f, "{}/{}", self.num, self.den)
        }
    }
}

impl serde::Serialize for Ratio {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

#[cfg(test)]
mod tests {
    use super::Ratio;

    #[test]
    fn parses_exactly() {
        assert_eq!(Ratio::parse("0.5"), Ratio::new(1, 2));
        assert_eq!(Ratio::parse("1/3"), Ratio::new(1, 3));
        assert_eq!(Ratio::parse("1"), Some(Ratio::ONE));
        assert_eq!(Ratio::parse(".25"), Ratio::new(1, 4));
        assert_eq!(Ratio::parse("1.5"), None);
        assert_eq!(Ratio::parse("-0"), None);
        assert_eq!(Ratio::parse(""), None);
        assert_eq!(Ratio::parse("."), None);
        // 1/3 and 0.333…3 are different points: the band edge is exact.
        assert!(Ratio::parse("0.333333333333333333").unwrap() < Ratio::new(1, 3).unwrap());
    }

    #[test]
    fn f32_comparison_is_strict() {
        let half = Ratio::new(1, 2).unwrap();
        assert!(!half.below_f32(0.5));
        assert!(half.below_f32(0.500_000_06));
    }
}
