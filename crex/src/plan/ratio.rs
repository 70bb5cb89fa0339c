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

    /// The largest threshold denominator [`Ratio::parse`] keeps exact comparisons with: a
    /// threshold `(k-1)/n` has `n` the item count of a `{ }` group, and `2^32` items take
    /// more text than any input limit allows.
    pub const MAX_THRESHOLD_DEN: u64 = 1 << 32;

    /// Parse `0`, `1`, `0.25`, `.5` or `1/3`, with any number of digits; the value must lie
    /// in `[0, 1]`. A value whose lowest terms fit in `u64` is kept exactly. Any other value
    /// (`0.3333…` with 40 digits) is no fraction of denominator up to
    /// [`Ratio::MAX_THRESHOLD_DEN`], and becomes the simplest ratio between the two such
    /// fractions that enclose it: it compares with every threshold exactly as the value
    /// written does, so it lies in the same importance band.
    pub fn parse(s: &str) -> Option<Ratio> {
        let s = s.trim();
        let digits = |t: &str| t.bytes().all(|b| b.is_ascii_digit());
        let (num, den) = if let Some((n, d)) = s.split_once('/') {
            let (n, d) = (n.trim(), d.trim());
            if n.is_empty() || d.is_empty() || !digits(n) || !digits(d) {
                return None;
            }
            (Big::parse(n), Big::parse(d))
        } else {
            let (int, frac) = s.split_once('.').unwrap_or((s, ""));
            if (int.is_empty() && frac.is_empty()) || !digits(int) || !digits(frac) {
                return None;
            }
            let frac = frac.trim_end_matches('0');
            let mut all = String::with_capacity(int.len() + frac.len());
            all.push_str(int);
            all.push_str(frac);
            let mut den = String::with_capacity(frac.len() + 1);
            den.push('1');
            den.extend(std::iter::repeat_n('0', frac.len()));
            (Big::parse(&all), Big::parse(&den))
        };
        if den.is_zero() || num.cmp(&den) == Ordering::Greater {
            return None;
        }
        if let (Some(n), Some(d)) = (num.to_u64(), den.to_u64()) {
            return Ratio::new(n, d);
        }
        // `x = num / den` against `p / q`: the sign of `num·q − p·den`, exactly.
        let against = |p: u64, q: u64| num.mul(q).cmp(&den.mul(p));
        Some(band_representative(against, Ratio::MAX_THRESHOLD_DEN))
    }
}

/// The value `against` describes (`against(p, q)` orders it with `p/q`), when it is a
/// fraction of denominator at most `max_den`; else the mediant of the two consecutive such
/// fractions around it, which no fraction of denominator at most `max_den` separates from
/// it. A walk down the Stern–Brocot tree, taking each run of equal turns by a doubling
/// search, so it asks `against` O(log² max_den) times.
fn band_representative(against: impl Fn(u64, u64) -> Ordering, max_den: u64) -> Ratio {
    let (mut lo, mut hi) = ((0u64, 1u64), (1u64, 1u64));
    for end in [lo, hi] {
        if against(end.0, end.1) == Ordering::Equal {
            return Ratio::new(end.0, end.1).expect("den 1");
        }
    }
    // `lo < x < hi`, consecutive in the Farey sequence of the denominators seen so far.
    loop {
        let (md, mn) = (lo.1 + hi.1, lo.0 + hi.0);
        if md > max_den {
            return Ratio::new(mn, md).expect("den >= 2");
        }
        let step = match against(mn, md) {
            Ordering::Equal => return Ratio::new(mn, md).expect("den >= 2"),
            // x above the mediant: `lo` moves up to `lo + k·hi`, for the largest k it stays below x.
            Ordering::Greater => (lo, hi, Ordering::Greater),
            // x below it: `hi` moves down to `hi + k·lo`.
            Ordering::Less => (hi, lo, Ordering::Less),
        };
        let (moving, toward, side) = step;
        let at = |k: u64| {
            let d = moving.1.checked_add(k.checked_mul(toward.1)?)?;
            (d <= max_den).then(|| (moving.0 + k * toward.0, d))
        };
        // The largest k with `at(k)` on x's `side`; k = 1 (the mediant) is.
        let (mut good, mut bad) = (1u64, 2u64);
        while let Some(f) = at(bad) {
            match against(f.0, f.1) {
                Ordering::Equal => return Ratio::new(f.0, f.1).expect("den >= 2"),
                o if o == side => (good, bad) = (bad, bad.saturating_mul(2)),
                _ => break,
            }
        }
        while bad - good > 1 {
            let mid = good + (bad - good) / 2;
            match at(mid) {
                Some(f) => match against(f.0, f.1) {
                    Ordering::Equal => return Ratio::new(f.0, f.1).expect("den >= 2"),
                    o if o == side => good = mid,
                    _ => bad = mid,
                },
                None => bad = mid,
            }
        }
        let moved = at(good).expect("k = good was in range");
        if side == Ordering::Greater {
            lo = moved;
        } else {
            hi = moved;
        }
    }
}

/// A natural number of any size, for parsing: base-10⁹ limbs, least significant first,
/// without trailing zero limbs.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Big(Vec<u32>);

impl Big {
    const BASE: u64 = 1_000_000_000;

    /// The value of a string of ASCII digits.
    fn parse(digits: &str) -> Big {
        let digits = digits.trim_start_matches('0').as_bytes();
        let mut limbs = Vec::with_capacity(digits.len() / 9 + 1);
        for chunk in digits.rchunks(9) {
            limbs.push(
                chunk
                    .iter()
                    .fold(0u32, |acc, d| acc * 10 + u32::from(d - b'0')),
            );
        }
        Big(limbs)
    }

    fn is_zero(&self) -> bool {
        self.0.is_empty()
    }

    fn to_u64(&self) -> Option<u64> {
        self.0.iter().rev().try_fold(0u64, |acc, &l| {
            acc.checked_mul(Big::BASE)?.checked_add(u64::from(l))
        })
    }

    fn mul(&self, k: u64) -> Big {
        let mut out = Vec::with_capacity(self.0.len() + 3);
        let mut carry: u128 = 0;
        for &l in &self.0 {
            let v = u128::from(l) * u128::from(k) + carry;
            out.push((v % u128::from(Big::BASE)) as u32);
            carry = v / u128::from(Big::BASE);
        }
        while carry > 0 {
            out.push((carry % u128::from(Big::BASE)) as u32);
            carry /= u128::from(Big::BASE);
        }
        while out.last() == Some(&0) {
            out.pop();
        }
        Big(out)
    }

    fn cmp(&self, other: &Big) -> Ordering {
        self.0
            .len()
            .cmp(&other.0.len())
            .then_with(|| self.0.iter().rev().cmp(other.0.iter().rev()))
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
        assert_eq!(
            Ratio::parse("0.50000000000000000000000000000"),
            Ratio::new(1, 2)
        );
        assert_eq!(Ratio::parse("000001/0000003"), Ratio::new(1, 3));
        assert_eq!(
            Ratio::parse("100000000000000000000000/300000000000000000000000"),
            Ratio::new(1, 3)
        );
        for bad in [
            "1.00000000000000000000000000001",
            "2/1",
            "1/0",
            "1e-3",
            "0.5.5",
            "/3",
        ] {
            assert_eq!(Ratio::parse(bad), None, "{bad}");
        }
    }

    /// Every threshold `(k-1)/n` of a `{ }` group, small and large `n`.
    fn thresholds() -> Vec<Ratio> {
        let mut out = Vec::new();
        for n in (1..=40).chain([1000, 1 << 20, (1 << 32) - 1, 1 << 32]) {
            for k in [0, 1, 2, n / 3, n / 2, n / 2 + 1, n - 1] {
                out.extend(Ratio::new(k.min(n - 1), n));
            }
        }
        out
    }

    #[test]
    fn long_decimals_keep_their_place_among_the_thresholds() {
        let third = "0.".to_string() + &"3".repeat(60);
        let above_half = "0.5".to_string() + &"0".repeat(50) + "1";
        let below_half = "0.4".to_string() + &"9".repeat(50);
        let below_one = "0.".to_string() + &"9".repeat(70);
        let tiny = "0.".to_string() + &"0".repeat(5000) + "1";
        let cases: [(&str, f64); 5] = [
            (&third, 1.0 / 3.0),
            (&above_half, 0.5),
            (&below_half, 0.5),
            (&below_one, 1.0),
            (&tiny, 0.0),
        ];
        for (text, near) in cases {
            let r = Ratio::parse(text).unwrap_or_else(|| panic!("{text} refused"));
            assert!((r.to_f64() - near).abs() < 1e-9, "{text}: {r}");
            // The value written, against each threshold, exactly (as a rational of
            // `digits / 10^len`), agrees with the representative.
            let (int, frac) = text.split_once('.').unwrap();
            assert_eq!(int, "0");
            let x = super::Big::parse(frac);
            let scale = super::Big::parse(&("1".to_string() + &"0".repeat(frac.len())));
            for t in thresholds() {
                let exact = x.mul(t.den()).cmp(&scale.mul(t.num()));
                assert_eq!(r.cmp(&t), exact, "{text} against {t}");
            }
        }
    }

    #[test]
    fn f32_comparison_is_strict() {
        let half = Ratio::new(1, 2).unwrap();
        assert!(!half.below_f32(0.5));
        assert!(half.below_f32(0.500_000_06));
    }
}
