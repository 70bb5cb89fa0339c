//! Bottom-up saliency after Itti, Koch & Niebur (1998), "A model of
//! saliency-based visual attention for rapid scene analysis".
//!
//! Intensity, colour opponency (red/green, blue/yellow) and orientation
//! (Gabor, 0°, 45°, 90°, 135°) are built as nine-level Gaussian pyramids;
//! centre–surround differences between a centre scale c ∈ {2, 3, 4} and a
//! surround scale s = c + δ, δ ∈ {3, 4} give 42 feature maps; the
//! normalisation operator N(·) promotes maps with one strong peak and
//! suppresses maps with many comparable ones; conspicuity maps per channel
//! are combined into one map in [0, 1].
//!
//! One deliberate difference: the paper sums the maps at scale 4 (cells of
//! 16 × 16 pixels, for its 640 × 480 inputs). Our frames are often 256 × 256,
//! where scale 4 is a 16 × 16 map, too coarse to tell which object holds the
//! peak, so the maps are summed at [`COMBINE_SCALE`] = 2 (4 × 4-pixel cells).
//! The operator and the scales of the feature maps are the paper's.

/// Pyramid levels 0 (the image) to 8.
pub const LEVELS: usize = 9;
/// Centre scales.
pub const CENTRES: [usize; 3] = [2, 3, 4];
/// Surround offsets: s = c + δ.
pub const DELTAS: [usize; 2] = [3, 4];
/// The scale at which feature maps are summed (see the module docs).
pub const COMBINE_SCALE: usize = 2;

/// A single-channel image, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Map {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

impl Map {
    pub fn new(width: usize, height: usize) -> Map {
        Map {
            width,
            height,
            data: vec![0.0; width * height],
        }
    }

    pub fn get(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.width + x]
    }

    fn at_clamped(&self, x: isize, y: isize) -> f32 {
        let x = x.clamp(0, self.width as isize - 1) as usize;
        let y = y.clamp(0, self.height as isize - 1) as usize;
        self.data[y * self.width + x]
    }

    fn map(&self, f: impl Fn(f32) -> f32) -> Map {
        Map {
            width: self.width,
            height: self.height,
            data: self.data.iter().map(|&v| f(v)).collect(),
        }
    }

    fn zip(&self, other: &Map, f: impl Fn(f32, f32) -> f32) -> Map {
        debug_assert_eq!((self.width, self.height), (other.width, other.height));
        Map {
            width: self.width,
            height: self.height,
            data: self
                .data
                .iter()
                .zip(&other.data)
                .map(|(&a, &b)| f(a, b))
                .collect(),
        }
    }

    pub fn max(&self) -> f32 {
        self.data.iter().copied().fold(0.0, f32::max)
    }

    /// The position of the largest value (the first one, in row order).
    pub fn argmax(&self) -> (usize, usize) {
        let mut best = (0, f32::NEG_INFINITY);
        for (i, &v) in self.data.iter().enumerate() {
            if v > best.1 {
                best = (i, v);
            }
        }
        (best.0 % self.width, best.0 / self.width)
    }

    /// Separable blur with the 5-tap binomial kernel [1 4 6 4 1]/16, then
    /// every second pixel: one pyramid step.
    fn reduce(&self) -> Map {
        const K: [f32; 5] = [1.0 / 16.0, 4.0 / 16.0, 6.0 / 16.0, 4.0 / 16.0, 1.0 / 16.0];
        let mut rows = Map::new(self.width, self.height);
        for y in 0..self.height {
            for x in 0..self.width {
                let mut s = 0.0;
                for (k, w) in K.iter().enumerate() {
                    s += w * self.at_clamped(x as isize + k as isize - 2, y as isize);
                }
                rows.data[y * self.width + x] = s;
            }
        }
        let (w2, h2) = (
            self.width.div_ceil(2).max(1),
            self.height.div_ceil(2).max(1),
        );
        let mut out = Map::new(w2, h2);
        for y in 0..h2 {
            for x in 0..w2 {
                let mut s = 0.0;
                for (k, w) in K.iter().enumerate() {
                    s += w * rows.at_clamped(2 * x as isize, 2 * y as isize + k as isize - 2);
                }
                out.data[y * w2 + x] = s;
            }
        }
        out
    }

    /// Bilinear resampling to another size (pixel centres aligned).
    pub fn resample(&self, width: usize, height: usize) -> Map {
        if (width, height) == (self.width, self.height) {
            return self.clone();
        }
        let mut out = Map::new(width, height);
        let sx = self.width as f32 / width as f32;
        let sy = self.height as f32 / height as f32;
        for y in 0..height {
            let fy = ((y as f32 + 0.5) * sy - 0.5).max(0.0);
            let (y0, ty) = (fy.floor() as isize, fy.fract());
            for x in 0..width {
                let fx = ((x as f32 + 0.5) * sx - 0.5).max(0.0);
                let (x0, tx) = (fx.floor() as isize, fx.fract());
                let a = self.at_clamped(x0, y0) * (1.0 - tx) + self.at_clamped(x0 + 1, y0) * tx;
                let b =
                    self.at_clamped(x0, y0 + 1) * (1.0 - tx) + self.at_clamped(x0 + 1, y0 + 1) * tx;
                out.data[y * width + x] = a * (1.0 - ty) + b * ty;
            }
        }
        out
    }

    /// Convolution with a small square kernel (clamped edges).
    fn convolve(&self, kernel: &[f32], radius: usize) -> Map {
        let side = 2 * radius + 1;
        let mut out = Map::new(self.width, self.height);
        for y in 0..self.height {
            for x in 0..self.width {
                let mut s = 0.0;
                for ky in 0..side {
                    for kx in 0..side {
                        let v = self.at_clamped(
                            x as isize + kx as isize - radius as isize,
                            y as isize + ky as isize - radius as isize,
                        );
                        s += kernel[ky * side + kx] * v;
                    }
                }
                out.data[y * self.width + x] = s;
            }
        }
        out
    }
}

fn pyramid(base: Map) -> Vec<Map> {
    let mut levels = vec![base];
    while levels.len() < LEVELS {
        let next = levels.last().expect("non-empty").reduce();
        levels.push(next);
    }
    levels
}

/// Centre–surround difference |c ⊖ s|: the surround map interpolated to the
/// centre's scale, subtracted point by point.
fn centre_surround(centre: &Map, surround: &Map) -> Map {
    let s = surround.resample(centre.width, centre.height);
    centre.zip(&s, |a, b| (a - b).abs())
}

/// Itti's N(·): scale to [0, 1], then multiply by (1 − m̄)², m̄ the mean of
/// the local maxima other than the global one. A map with one peak keeps
/// its weight, a map with many similar peaks is suppressed.
pub fn normalise(map: &Map) -> Map {
    let max = map.max();
    if max <= 0.0 || !max.is_finite() {
        return Map::new(map.width, map.height);
    }
    let m = map.map(|v| v / max);
    let (gx, gy) = m.argmax();
    let (mut sum, mut count) = (0.0f64, 0usize);
    for y in 0..m.height {
        for x in 0..m.width {
            if (x, y) == (gx, gy) {
                continue;
            }
            let v = m.get(x, y);
            // Local maxima of significant height (a tenth of the global one)
            // so that flat noise does not count as many small peaks.
            if v < 0.1 {
                continue;
            }
            let mut is_max = true;
            'n: for dy in -1isize..=1 {
                for dx in -1isize..=1 {
                    if (dx, dy) != (0, 0) && m.at_clamped(x as isize + dx, y as isize + dy) > v {
                        is_max = false;
                        break 'n;
                    }
                }
            }
            if is_max {
                sum += f64::from(v);
                count += 1;
            }
        }
    }
    let mean = if count == 0 {
        0.0
    } else {
        (sum / count as f64) as f32
    };
    let w = (1.0 - mean).powi(2);
    m.map(|v| v * w)
}

/// A Gabor kernel (even and odd part) for orientation `theta`, in pyramid
/// pixels: wavelength 4, envelope σ = 2, aspect 0.5, radius 4.
fn gabor(theta: f32) -> (Vec<f32>, Vec<f32>, usize) {
    const R: usize = 4;
    let (lambda, sigma, gamma) = (4.0f32, 2.0f32, 0.5f32);
    let side = 2 * R + 1;
    let (mut even, mut odd) = (vec![0.0; side * side], vec![0.0; side * side]);
    let (c, s) = (theta.cos(), theta.sin());
    for ky in 0..side {
        for kx in 0..side {
            let (x, y) = (kx as f32 - R as f32, ky as f32 - R as f32);
            let xr = x * c + y * s;
            let yr = -x * s + y * c;
            let env = (-(xr * xr + gamma * gamma * yr * yr) / (2.0 * sigma * sigma)).exp();
            let phase = 2.0 * std::f32::consts::PI * xr / lambda;
            even[ky * side + kx] = env * phase.cos();
            odd[ky * side + kx] = env * phase.sin();
        }
    }
    // The even part must not respond to flat regions.
    let mean = even.iter().sum::<f32>() / even.len() as f32;
    even.iter_mut().for_each(|v| *v -= mean);
    (even, odd, R)
}

/// The saliency map of a display-referred RGB image (values in [0, 1]),
/// at the image's resolution, in [0, 1].
pub fn saliency(rgb: &[[f32; 3]], width: usize, height: usize) -> Map {
    assert_eq!(rgb.len(), width * height, "pixel count");
    if width == 0 || height == 0 {
        return Map::new(width, height);
    }
    let clean = |v: f32| {
        if v.is_finite() {
            v.clamp(0.0, 1.0)
        } else {
            0.0
        }
    };
    let px: Vec<[f32; 3]> = rgb
        .iter()
        .map(|p| [clean(p[0]), clean(p[1]), clean(p[2])])
        .collect();
    let intensity = Map {
        width,
        height,
        data: px.iter().map(|p| (p[0] + p[1] + p[2]) / 3.0).collect(),
    };
    // Hue is decoupled from intensity by dividing by it, only where the
    // intensity is above a tenth of its maximum (dark hues are unreliable).
    let imax = intensity.max();
    let mut chans = [
        Map::new(width, height),
        Map::new(width, height),
        Map::new(width, height),
        Map::new(width, height),
    ];
    for (i, p) in px.iter().enumerate() {
        let iv = intensity.data[i];
        if iv <= 0.1 * imax || iv <= 0.0 {
            continue;
        }
        let (r, g, b) = (p[0] / iv, p[1] / iv, p[2] / iv);
        chans[0].data[i] = (r - (g + b) / 2.0).max(0.0);
        chans[1].data[i] = (g - (r + b) / 2.0).max(0.0);
        chans[2].data[i] = (b - (r + g) / 2.0).max(0.0);
        chans[3].data[i] = ((r + g) / 2.0 - (r - g).abs() / 2.0 - b).max(0.0);
    }
    let [red, green, blue, yellow] = chans;
    let rg_pyr = pyramid(red.zip(&green, |a, b| a - b));
    let by_pyr = pyramid(blue.zip(&yellow, |a, b| a - b));
    let ipyr = pyramid(intensity);
    let orient: Vec<Vec<Map>> = [0.0f32, 45.0, 90.0, 135.0]
        .iter()
        .map(|deg| {
            let (even, odd, r) = gabor(deg.to_radians());
            // Only the levels some centre or surround uses are filtered.
            ipyr.iter()
                .enumerate()
                .map(|(l, level)| {
                    if l < CENTRES[0] {
                        return Map::new(0, 0);
                    }
                    let e = level.convolve(&even, r);
                    let o = level.convolve(&odd, r);
                    e.zip(&o, |a, b| (a * a + b * b).sqrt())
                })
                .collect()
        })
        .collect();

    let (cw, ch) = (ipyr[COMBINE_SCALE].width, ipyr[COMBINE_SCALE].height);
    let mut i_bar = Map::new(cw, ch);
    let mut c_bar = Map::new(cw, ch);
    let mut o_bar = Map::new(cw, ch);
    let add = |acc: &mut Map, m: &Map| {
        let m = m.resample(cw, ch);
        acc.data.iter_mut().zip(&m.data).for_each(|(a, b)| *a += b);
    };
    let mut o_theta: Vec<Map> = (0..4).map(|_| Map::new(cw, ch)).collect();
    for c in CENTRES {
        for d in DELTAS {
            let s = c + d;
            add(&mut i_bar, &normalise(&centre_surround(&ipyr[c], &ipyr[s])));
            // Double opponency: red-centre/green-surround and the reverse.
            // The paper's Eq. 2 writes the surround as (G − R), which read
            // literally would add the two signals; the intent (and common
            // implementations) is the difference of R − G across scales.
            let rg = centre_surround(&rg_pyr[c], &rg_pyr[s]);
            let by = centre_surround(&by_pyr[c], &by_pyr[s]);
            add(&mut c_bar, &normalise(&rg));
            add(&mut c_bar, &normalise(&by));
            for (t, o) in orient.iter().enumerate() {
                add(&mut o_theta[t], &normalise(&centre_surround(&o[c], &o[s])));
            }
        }
    }
    for o in &o_theta {
        add(&mut o_bar, &normalise(o));
    }
    let combined = normalise(&i_bar)
        .zip(&normalise(&c_bar), |a, b| a + b)
        .zip(&normalise(&o_bar), |a, b| (a + b) / 3.0);
    let full = combined.resample(width, height);
    let max = full.max();
    if max > 0.0 {
        full.map(|v| v / max)
    } else {
        full
    }
}

#[cfg(test)]
mod tests {
    use super::{Map, saliency};

    struct Canvas {
        w: usize,
        h: usize,
        px: Vec<[f32; 3]>,
    }

    impl Canvas {
        fn new(w: usize, h: usize, bg: [f32; 3]) -> Canvas {
            Canvas {
                w,
                h,
                px: vec![bg; w * h],
            }
        }
        fn disc(&mut self, cx: f32, cy: f32, r: f32, c: [f32; 3]) {
            for y in 0..self.h {
                for x in 0..self.w {
                    let (dx, dy) = (x as f32 + 0.5 - cx, y as f32 + 0.5 - cy);
                    if dx * dx + dy * dy <= r * r {
                        self.px[y * self.w + x] = c;
                    }
                }
            }
        }
        fn bar(&mut self, cx: f32, cy: f32, len: f32, thick: f32, deg: f32, c: [f32; 3]) {
            let (s, co) = deg.to_radians().sin_cos();
            for y in 0..self.h {
                for x in 0..self.w {
                    let (dx, dy) = (x as f32 + 0.5 - cx, y as f32 + 0.5 - cy);
                    let along = dx * co + dy * s;
                    let across = -dx * s + dy * co;
                    if along.abs() <= len / 2.0 && across.abs() <= thick / 2.0 {
                        self.px[y * self.w + x] = c;
                    }
                }
            }
        }
        fn saliency(&self) -> Map {
            saliency(&self.px, self.w, self.h)
        }
    }

    fn inside(m: &Map, cx: f32, cy: f32, r: f32) -> bool {
        let (x, y) = m.argmax();
        let (dx, dy) = (x as f32 + 0.5 - cx, y as f32 + 0.5 - cy);
        dx * dx + dy * dy <= r * r
    }

    #[test]
    fn a_colour_disc_among_grey_discs_holds_the_maximum() {
        let grid = [
            (40.0, 40.0),
            (128.0, 40.0),
            (216.0, 40.0),
            (40.0, 128.0),
            (128.0, 128.0),
            (216.0, 128.0),
            (40.0, 216.0),
            (128.0, 216.0),
            (216.0, 216.0),
        ];
        for target in 0..grid.len() {
            let mut c = Canvas::new(256, 256, [0.2, 0.2, 0.2]);
            for (i, &(x, y)) in grid.iter().enumerate() {
                let colour = if i == target {
                    [0.9, 0.25, 0.2]
                } else {
                    [0.45, 0.45, 0.45]
                };
                c.disc(x, y, 18.0, colour);
            }
            let m = c.saliency();
            assert!(
                inside(&m, grid[target].0, grid[target].1, 18.0),
                "target {target}: max at {:?}",
                m.argmax()
            );
            assert!(
                m.data
                    .iter()
                    .all(|v| v.is_finite() && (0.0..=1.0).contains(v))
            );
        }
    }

    #[test]
    fn an_oriented_bar_among_others_holds_the_maximum() {
        let mut grid = Vec::new();
        for gy in 0..4 {
            for gx in 0..4 {
                grid.push((32.0 + 64.0 * gx as f32, 32.0 + 64.0 * gy as f32));
            }
        }
        for target in [0, 5, 10, 15, 6] {
            let mut c = Canvas::new(256, 256, [0.1, 0.1, 0.1]);
            for (i, &(x, y)) in grid.iter().enumerate() {
                let deg = if i == target { 45.0 } else { 90.0 };
                c.bar(x, y, 30.0, 6.0, deg, [0.8, 0.8, 0.8]);
            }
            let m = c.saliency();
            assert!(
                inside(&m, grid[target].0, grid[target].1, 18.0),
                "target {target}: max at {:?}",
                m.argmax()
            );
        }
    }

    #[test]
    fn a_bright_disc_on_a_dark_ground_holds_the_maximum_at_other_sizes() {
        for (w, h) in [(320, 240), (512, 512), (100, 80)] {
            let mut c = Canvas::new(w, h, [0.05, 0.05, 0.05]);
            let (cx, cy, r) = (w as f32 * 0.7, h as f32 * 0.35, (w.min(h) as f32) * 0.08);
            c.disc(cx, cy, r, [0.9, 0.9, 0.9]);
            let m = c.saliency();
            assert_eq!((m.width, m.height), (w, h));
            assert!(
                inside(&m, cx, cy, r * 1.5),
                "{w}x{h}: max at {:?}",
                m.argmax()
            );
        }
    }

    #[test]
    fn a_flat_image_has_no_saliency_and_bad_values_are_contained() {
        let c = Canvas::new(64, 64, [0.5, 0.5, 0.5]);
        assert!(c.saliency().data.iter().all(|&v| v == 0.0));
        let mut c = Canvas::new(64, 64, [0.5, 0.5, 0.5]);
        c.px[100] = [f32::NAN, f32::INFINITY, -3.0];
        assert!(c.saliency().data.iter().all(|v| v.is_finite()));
    }
}
