//! How an image is cut into the tiles a render hands out: fixed squares, or tiles of equal
//! *predicted* cost (the seed paper's §3.3: the importance map as a cost predictor, so that
//! every tile holds about the same work and no worker waits on one expensive tile).
//!
//! Balanced tiles come from recursive bisection of a per-pixel cost map: a rectangle meant
//! to hold `n` tiles is split across its longer side in the proportion ⌊n/2⌋ : ⌈n/2⌉ of its
//! cost, and each part again, until one tile is left or a part is too narrow to split. The
//! cut is a pure function of the map, so every process of a farm computes the same tiles.

/// A tile: `(x, y, width, height)` in pixels, as [`crate::render::tile_rects`] gives them.
pub type Rect = (u32, u32, u32, u32);

/// How to cut an image into tiles.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tiling {
    /// Squares of this edge (the last row and column cut short).
    Fixed(u32),
    /// This many tiles of equal predicted cost.
    Balanced(u32),
    /// This many tiles cut by predicted cost in levels of halving cost ([`guided`]).
    Guided(u32),
}

/// The most tiles a balanced cut makes (a typo, not a request).
pub const MAX_TILES: u32 = 1 << 16;

impl std::str::FromStr for Tiling {
    type Err = String;

    /// `balanced`, `balanced:N`, `guided`, `guided:N` or `fixed:N`.
    fn from_str(s: &str) -> Result<Tiling, String> {
        let count = |v: &str, what: &str, max: u32| -> Result<u32, String> {
            v.parse::<u32>()
                .ok()
                .filter(|n| (1..=max).contains(n))
                .ok_or_else(|| format!("`{s}`: {what} must be a whole number from 1 to {max}"))
        };
        match s.trim() {
            "balanced" => Ok(Tiling::Balanced(DEFAULT_BALANCED)),
            "guided" => Ok(Tiling::Guided(DEFAULT_BALANCED)),
            t => {
                if let Some(n) = t.strip_prefix("balanced:") {
                    return Ok(Tiling::Balanced(count(n, "the tile count", MAX_TILES)?));
                }
                if let Some(n) = t.strip_prefix("guided:") {
                    return Ok(Tiling::Guided(count(n, "the tile count", MAX_TILES)?));
                }
                if let Some(n) = t.strip_prefix("fixed:") {
                    return Ok(Tiling::Fixed(count(n, "the tile edge", 1 << 14)?));
                }
                Err(format!(
                    "`{s}`: expected `fixed:N` (tile edge), `balanced[:N]` or `guided[:N]` (tile count)"
                ))
            }
        }
    }
}

/// Levels of a guided cut below its last: each holds half the cost left, the last the rest.
pub const GUIDED_LEVELS: u32 = 4;

/// Tiles of a balanced cut when the count is not given: enough for a demand-driven farm to
/// even out at the end, few enough that each is worth handing out.
pub const DEFAULT_BALANCED: u32 = 256;

/// Fixed tiles of `edge` over a `width` × `height` image, row by row.
pub fn fixed(width: u32, height: u32, edge: u32) -> Vec<Rect> {
    crate::render::tile_rects(width, height, edge)
}

/// At most `count` tiles covering the `width` × `height` image exactly once, of about equal
/// summed `cost` (one non-negative value per pixel, row-major; NaN counts as 0), none
/// narrower than `min_side` pixels unless the image is. A tile meant to hold `n` tiles' share
/// is cut across its longer side where the first part holds ⌊n/2⌋/n of its cost, and each
/// part is cut again for its share: any count comes out even, not only powers of two.
/// Ordered by position (row of the top edge, then column).
pub fn balanced(cost: &[f64], width: u32, height: u32, count: u32, min_side: u32) -> Vec<Rect> {
    assert_eq!(
        cost.len(),
        width as usize * height as usize,
        "one cost per pixel"
    );
    let mut out = Vec::new();
    cut(
        cost,
        width,
        (0, 0, width, height),
        count.max(1),
        min_side.max(1),
        &mut out,
    );
    out.sort_by_key(|&(x, y, _, _)| (y, x));
    out
}

/// About `count` tiles covering the image exactly once, cut by `cost` in levels: the image
/// is halved by cost; one half is cut into `k` tiles of equal cost (as [`balanced`] cuts),
/// the other halved again, [`GUIDED_LEVELS`] times, and what is left is cut into `2k`
/// tiles, with `k = count / (GUIDED_LEVELS + 2)`. Every level's tiles then hold half the
/// cost of the level before, and the last `2k` the least. Fewer tiles than levels need are
/// cut as [`balanced`] cuts them. Ordered by position, like [`balanced`].
pub fn guided(cost: &[f64], width: u32, height: u32, count: u32, min_side: u32) -> Vec<Rect> {
    let k = count / (GUIDED_LEVELS + 2);
    if k == 0 {
        return balanced(cost, width, height, count, min_side);
    }
    assert_eq!(
        cost.len(),
        width as usize * height as usize,
        "one cost per pixel"
    );
    let min_side = min_side.max(1);
    let mut out = Vec::new();
    let mut rest = (0, 0, width, height);
    for _ in 0..GUIDED_LEVELS {
        let mut halves = Vec::new();
        cut(cost, width, rest, 2, min_side, &mut halves);
        let [level, next] = halves[..] else {
            // Too small to halve: what is left is the last level.
            break;
        };
        cut(cost, width, level, k, min_side, &mut out);
        rest = next;
    }
    cut(cost, width, rest, 2 * k, min_side, &mut out);
    out.sort_by_key(|&(x, y, _, _)| (y, x));
    out
}

/// The cost of a pixel as the cut counts it: negative and NaN costs are 0.
fn weight(c: f64) -> f64 {
    if c > 0.0 { c } else { 0.0 }
}

/// Appends the tiles of `rect`, meant to hold `n` of them, to `out`.
fn cut(cost: &[f64], width: u32, rect: Rect, n: u32, min_side: u32, out: &mut Vec<Rect>) {
    let (x, y, w, h) = rect;
    let (can_x, can_y) = (w >= 2 * min_side, h >= 2 * min_side);
    if n <= 1 || !(can_x || can_y) {
        out.push(rect);
        return;
    }
    let across_x = if can_x && can_y { w >= h } else { can_x };
    // The cost of each column (or row) of the rectangle.
    let lines: Vec<f64> = if across_x {
        (x..x + w)
            .map(|i| {
                (y..y + h)
                    .map(|j| weight(cost[(j * width + i) as usize]))
                    .sum()
            })
            .collect()
    } else {
        (y..y + h)
            .map(|j| {
                cost[(j * width + x) as usize..(j * width + x + w) as usize]
                    .iter()
                    .map(|&c| weight(c))
                    .sum()
            })
            .collect()
    };
    let total: f64 = lines.iter().sum();
    let first = n / 2;
    let goal = total * f64::from(first) / f64::from(n);
    let len = lines.len() as u32;
    // The cut after `at` lines, min_side ≤ at ≤ len − min_side, nearest the goal; without
    // any cost, where the lines divide as the tiles do.
    let mut best = (f64::INFINITY, min_side);
    let mut before = 0.0;
    for (k, line) in lines.iter().enumerate() {
        before += line;
        let at = k as u32 + 1;
        if at < min_side || at > len - min_side {
            continue;
        }
        let off = if total > 0.0 {
            (before - goal).abs()
        } else {
            (f64::from(at) - f64::from(len) * f64::from(first) / f64::from(n)).abs()
        };
        if off < best.0 {
            best = (off, at);
        }
    }
    let at = best.1;
    let (a, b) = if across_x {
        ((x, y, at, h), (x + at, y, w - at, h))
    } else {
        ((x, y, w, at), (x, y + at, w, h - at))
    };
    cut(cost, width, a, first, min_side, out);
    cut(cost, width, b, n - first, min_side, out);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn covers_exactly_once(rects: &[Rect], w: u32, h: u32) {
        let mut seen = vec![0u8; (w * h) as usize];
        for &(x, y, tw, th) in rects {
            assert!(
                tw > 0 && th > 0 && x + tw <= w && y + th <= h,
                "{:?}",
                (x, y, tw, th)
            );
            for j in y..y + th {
                for i in x..x + tw {
                    seen[(j * w + i) as usize] += 1;
                }
            }
        }
        assert!(seen.iter().all(|&c| c == 1), "every pixel in one tile");
    }

    fn tile_cost(cost: &[f64], w: u32, r: Rect) -> f64 {
        let (x, y, tw, th) = r;
        (y..y + th)
            .flat_map(|j| (x..x + tw).map(move |i| cost[(j * w + i) as usize]))
            .sum()
    }

    /// A frame whose cost is concentrated in a corner (an attended object at 16 rays per
    /// pixel, the rest at 1): fixed tiles are far from even, balanced ones within a few per
    /// cent of the mean.
    #[test]
    fn balanced_tiles_hold_equal_cost_where_fixed_ones_do_not() {
        let (w, h) = (160u32, 120u32);
        let cost: Vec<f64> = (0..w * h)
            .map(|p| {
                let (x, y) = (p % w, p / w);
                if x < 40 && y < 30 { 16.0 } else { 1.0 }
            })
            .collect();
        let spread = |rects: &[Rect]| {
            let c: Vec<f64> = rects.iter().map(|&r| tile_cost(&cost, w, r)).collect();
            let mean = c.iter().sum::<f64>() / c.len() as f64;
            c.iter().fold(0.0f64, |m, &v| m.max(v)) / mean
        };
        let fixed = fixed(w, h, 40);
        covers_exactly_once(&fixed, w, h);
        let balanced = balanced(&cost, w, h, fixed.len() as u32, 2);
        covers_exactly_once(&balanced, w, h);
        assert_eq!(balanced.len(), fixed.len());
        assert!(spread(&fixed) > 4.0, "fixed: max/mean {}", spread(&fixed));
        assert!(
            spread(&balanced) < 1.1,
            "balanced: max/mean {}",
            spread(&balanced)
        );
        // The same map cuts the same way.
        assert_eq!(
            balanced,
            super::balanced(&cost, w, h, fixed.len() as u32, 2)
        );
    }

    #[test]
    fn a_cut_stops_at_the_smallest_side_and_handles_tiny_images() {
        let cost = vec![1.0; 6 * 4];
        let r = balanced(&cost, 6, 4, 1000, 2);
        covers_exactly_once(&r, 6, 4);
        assert!(r.iter().all(|&(_, _, w, h)| w >= 2 && h >= 2));
        // 6 x 4 cut across x at 3, then each 3 x 4 (too narrow to cut again across x) across
        // y: four 3 x 2 tiles, none of which can be cut.
        assert_eq!(
            r,
            vec![(0, 0, 3, 2), (3, 0, 3, 2), (0, 2, 3, 2), (3, 2, 3, 2)]
        );
        let one = balanced(&[5.0], 1, 1, 8, 4);
        assert_eq!(one, vec![(0, 0, 1, 1)]);
        // A zero cost map still partitions (by halving).
        let zero = balanced(&vec![0.0; 64 * 64], 64, 64, 16, 1);
        covers_exactly_once(&zero, 64, 64);
        assert_eq!(zero.len(), 16);
    }

    proptest::proptest! {
        /// Any cost map and count: the tiles partition the image, there are at most as many
        /// as asked for, none is thinner than the smallest side unless the image is, and
        /// the same map cuts the same way.
        #[test]
        fn balanced_tiles_partition_any_image(
            w in 1u32..48,
            h in 1u32..48,
            count in 1u32..40,
            min_side in 1u32..6,
            seed in proptest::prelude::any::<u64>(),
        ) {
            let cost: Vec<f64> = (0..w * h)
                .map(|p| {
                    let v = (u64::from(p) ^ seed).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40;
                    if v % 7 == 0 { f64::NAN } else { (v % 100) as f64 - 10.0 }
                })
                .collect();
            let r = balanced(&cost, w, h, count, min_side);
            covers_exactly_once(&r, w, h);
            proptest::prop_assert!(r.len() <= count as usize);
            for &(_, _, tw, th) in &r {
                proptest::prop_assert!(tw >= min_side.min(w) && th >= min_side.min(h));
            }
            proptest::prop_assert_eq!(r, balanced(&cost, w, h, count, min_side));
            let g = guided(&cost, w, h, count, min_side);
            covers_exactly_once(&g, w, h);
            proptest::prop_assert!(g.len() <= count as usize);
            for &(_, _, tw, th) in &g {
                proptest::prop_assert!(tw >= min_side.min(w) && th >= min_side.min(h));
            }
        }
    }

    /// The guided cut of a frame with an expensive corner: its tiles, by predicted cost,
    /// come in levels whose costs halve (within the cut's granularity), and its cheapest
    /// tiles cost a small part of the balanced cut's, at about the same count.
    #[test]
    fn guided_tiles_come_in_levels_of_halving_cost() {
        let (w, h) = (256u32, 192u32);
        let cost: Vec<f64> = (0..w * h)
            .map(|p| {
                let (x, y) = (p % w, p / w);
                if (100..160).contains(&x) && (50..120).contains(&y) {
                    20.0
                } else {
                    1.0
                }
            })
            .collect();
        let total: f64 = cost.iter().sum();
        let g = guided(&cost, w, h, 240, 2);
        covers_exactly_once(&g, w, h);
        let k = 240 / (GUIDED_LEVELS + 2);
        assert_eq!(g.len() as u32, (GUIDED_LEVELS + 2) * k);
        let mut c: Vec<f64> = g.iter().map(|&r| tile_cost(&cost, w, r)).collect();
        c.sort_by(|a, b| b.total_cmp(a));
        let mut start = 0;
        for level in 0..=GUIDED_LEVELS {
            let n = if level == GUIDED_LEVELS { 2 * k } else { k } as usize;
            let want = total / f64::from(1 << (level + 1)) / n as f64
                * if level == GUIDED_LEVELS { 2.0 } else { 1.0 };
            let tiles = &c[start..start + n];
            let mean = tiles.iter().sum::<f64>() / n as f64;
            assert!(
                (mean / want - 1.0).abs() < 0.05,
                "level {level}: mean {mean}, want {want}"
            );
            start += n;
        }
        let b = balanced(&cost, w, h, 240, 2);
        let cheapest_balanced = b
            .iter()
            .map(|&r| tile_cost(&cost, w, r))
            .fold(f64::INFINITY, f64::min);
        assert!(c[c.len() - 1] < 0.4 * cheapest_balanced);
        assert_eq!(g, guided(&cost, w, h, 240, 2));
    }

    /// Why guided tiles exist: on a simulated demand-driven farm of 16 processors, whose
    /// tiles take their predicted cost give or take up to 40% (a prediction's error, a
    /// shared core), guided tiles end closer to the perfect makespan than balanced ones.
    #[test]
    fn guided_tiles_shorten_the_farms_tail() {
        use crate::farm::sim::{MessageCost, SimTile, simulate};
        let (w, h) = (256u32, 256u32);
        let cost: Vec<f64> = (0..w * h)
            .map(|p| 1.0 + f64::from((p % w) / 32) + if p / w < 64 { 8.0 } else { 0.0 })
            .collect();
        let free = MessageCost {
            latency: 0.0,
            bandwidth: f64::INFINITY,
            per_message: 0.0,
        };
        let noisy = |rects: &[Rect]| -> Vec<SimTile> {
            let mut tiles: Vec<(f64, SimTile)> = rects
                .iter()
                .enumerate()
                .map(|(i, &r)| {
                    let c = tile_cost(&cost, w, r);
                    let u = ((i as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 11) as f64
                        / (1u64 << 53) as f64;
                    let tile = SimTile {
                        seconds: c * (0.6 + 0.8 * u) * 1e-6,
                        result_bytes: 0,
                        order_bytes: 0,
                    };
                    (c, tile)
                })
                .collect();
            // Most expensive first by prediction, as the farm hands them out.
            tiles.sort_by(|a, b| b.0.total_cmp(&a.0));
            tiles.into_iter().map(|(_, t)| t).collect()
        };
        let b = simulate(&noisy(&balanced(&cost, w, h, 256, 4)), 16, 1, 0, &free);
        let g = simulate(&noisy(&guided(&cost, w, h, 256, 4)), 16, 1, 0, &free);
        assert!(
            g.efficiency > b.efficiency + 0.01,
            "guided {} against balanced {}",
            g.efficiency,
            b.efficiency
        );
    }

    #[test]
    fn tilings_parse_and_mistakes_are_explained() {
        assert_eq!("fixed:16".parse(), Ok(Tiling::Fixed(16)));
        assert_eq!("balanced".parse(), Ok(Tiling::Balanced(DEFAULT_BALANCED)));
        assert_eq!("balanced:64".parse(), Ok(Tiling::Balanced(64)));
        assert_eq!("guided".parse(), Ok(Tiling::Guided(DEFAULT_BALANCED)));
        assert_eq!("guided:300".parse(), Ok(Tiling::Guided(300)));
        for bad in [
            "fixed:0",
            "fixed:x",
            "balanced:0",
            "balanced:99999999",
            "guided:0",
            "guided:",
            "squares",
        ] {
            assert!(bad.parse::<Tiling>().is_err(), "{bad}");
        }
    }
}
