//! Importance bands and the `{ }` groups that define them.
//!
//! The thresholds `(k-1)/n` of every `{ }` item cut `[0, 1]` into finitely many
//! [`Band`]s. No threshold lies inside a band, so every mask admits all of a band or
//! none of it: the band is the unit in which the verifier compares languages and in
//! which a renderer reports what each pixel received.

use super::Ratio;
use std::fmt;

/// The importances `I` with `lower < I <= upper` (`0 <= I <= upper` when
/// `lower` is `None`). No threshold lies inside a band, so every mask admits
/// all of a band or none of it, and the band's language is that of `upper`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Band {
    /// Exclusive lower bound; `None` for the first band, which starts at 0 inclusive.
    pub lower: Option<Ratio>,
    /// Inclusive upper bound.
    pub upper: Ratio,
}

impl Band {
    /// The importance that stands for the band.
    pub fn representative(self) -> Ratio {
        self.upper
    }

    /// Whether `i` lies in the band (exactly, as the masks compare).
    pub fn contains(self, i: Ratio) -> bool {
        self.lower.is_none_or(|l| i > l) && i <= self.upper
    }

    /// Whether the importance `i` of a pixel lies in the band, compared exactly as the
    /// masks compare an `f32` importance with a threshold.
    pub fn contains_f32(self, i: f32) -> bool {
        self.lower.is_none_or(|l| l.below_f32(i)) && !self.upper.below_f32(i)
    }

    /// The band of `thresholds` holding `i`.
    pub fn of(thresholds: &[Ratio], i: Ratio) -> Band {
        bands(thresholds)
            .into_iter()
            .find(|b| b.contains(i))
            .expect("the bands cover [0, 1]")
    }

    /// The band as a legend writes it: `I = 0`, `I ≤ 1/2`, `1/4 < I ≤ 1/2`, …
    pub fn range(self) -> String {
        match self.lower {
            None if self.upper == Ratio::ZERO => "I = 0".to_string(),
            None => format!("I ≤ {}", self.upper),
            Some(l) => format!("{l} < I ≤ {}", self.upper),
        }
    }
}

impl fmt::Display for Band {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.lower {
            None if self.upper == Ratio::ZERO => f.write_str("I = 0"),
            None => write!(f, "0 <= I <= {}", self.upper),
            Some(l) => write!(f, "{l} < I <= {}", self.upper),
        }
    }
}

/// The bands that `thresholds` cut `[0, 1]` into, ascending.
pub fn bands(thresholds: &[Ratio]) -> Vec<Band> {
    let mut cuts: Vec<Ratio> = thresholds
        .iter()
        .copied()
        .filter(|t| *t < Ratio::ONE)
        .collect();
    cuts.sort();
    cuts.dedup();
    cuts.push(Ratio::ONE);
    let mut lower = None;
    cuts.into_iter()
        .map(|upper| {
            let band = Band { lower, upper };
            lower = Some(upper);
            band
        })
        .collect()
}

/// One `{ }` group of the expression a plan was lowered from: its top-level items in
/// canonical spelling (`{RS(GM)2}` has the items `R`, `S` and `(GM)2`). Item `k` of `n`
/// (1-based) runs for importance `I > (k-1)/n`.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct BraceGroup {
    /// The items, each printed as the canonical printer writes it.
    pub items: Vec<String>,
}

impl BraceGroup {
    /// How many of the group's items (the first ones) run at importances in `band`.
    pub fn received(&self, band: Band) -> usize {
        let n = self.items.len() as u64;
        // Item k runs for I > (k−1)/n: in (a, b] exactly when (k−1)/n ≤ a.
        band.lower.map_or(0, |a| {
            (0..n)
                .filter(|&k| Ratio::new(k, n).expect("0 ≤ k < n") <= a)
                .count()
        })
    }

    /// The thresholds of the group's items: `0, 1/n, …, (n-1)/n`.
    pub fn thresholds(&self) -> impl Iterator<Item = Ratio> + '_ {
        let n = self.items.len() as u64;
        (0..n).map(move |k| Ratio::new(k, n).expect("0 ≤ k < n"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::check_str;

    fn groups(src: &str) -> Vec<BraceGroup> {
        crate::plan::lower(&check_str(src).unwrap())
            .brace_groups()
            .to_vec()
    }

    #[test]
    fn brace_groups_are_found_wherever_they_stand_and_kept_by_the_passes() {
        assert_eq!(
            groups("T{RSGM}"),
            vec![BraceGroup {
                items: vec!["R".into(), "S".into(), "G".into(), "M".into()]
            }]
        );
        let g = groups("TT{TTMRSGD}2");
        assert_eq!(g.len(), 1);
        assert_eq!(g[0].items.len(), 7);
        let g = groups("M(D{S (DG)}){D2}");
        assert_eq!(g.len(), 2);
        assert_eq!(g[0].items, vec!["S".to_string(), "(DG)".to_string()]);
        assert_eq!(g[1].items, vec!["D2".to_string()]);
        assert!(groups("(DGSTRM)*").is_empty());
        // A scene without glossy surfaces loses the `G` step, not the band it stands for.
        let plan = crate::plan::lower(&check_str("T{DG}").unwrap());
        let d = crate::plan::ComponentSet::of(crate::Component::D);
        let graph = crate::machine::Graph::new(d, [d; 6]);
        let (pruned, _) = crate::plan::optimize(&plan, &graph);
        assert_eq!(pruned.brace_groups(), plan.brace_groups());
        assert_eq!(pruned.brace_bands(), plan.brace_bands());
        assert_eq!(plan.brace_bands().len(), 3);
    }

    #[test]
    fn the_pre_selective_part_is_what_comes_before_the_first_brace() {
        let pre = |s: &str| check_str(s).unwrap().pre_selective().map(|c| c.canonical());
        assert_eq!(pre("TTM{RSGDTTRSG}").as_deref(), Some("TTM"));
        assert_eq!(pre("TT{TTMRSGD}2").as_deref(), Some("TT"));
        assert_eq!(pre("M T(D{S})").as_deref(), Some("MT"));
        assert_eq!(pre("{DMT}"), None);
        assert_eq!(pre("(DGSTRM)*"), None);
    }

    #[test]
    fn a_pre_selective_part_keeps_the_limits_it_was_checked_under() {
        // A multiplier above the default limit, allowed by the caller's limits: the prefix is
        // not re-parsed, so it stays valid.
        let limits = crate::Limits {
            max_multiplier: 10_000,
            ..crate::Limits::default()
        };
        let checked = crate::check_bytes(b"D9000{S}", limits).unwrap();
        assert_eq!(checked.pre_selective().unwrap().canonical(), "D9000");
    }
}
