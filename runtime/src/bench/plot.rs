//! `error_vs_time.svg` and `.png`: RMSE against wall-clock seconds, log–log, one line per
//! crex (and peer), with labelled axes and a legend.
//!
//! Text is laid out with DejaVu Sans (Bitstream Vera licence, `runtime/assets/fonts/`), compiled
//! into the binary and registered with plotters' `ab_glyph` backend, so neither file depends
//! on which fonts the machine has: the PNG's glyphs are rasterised from it, and the SVG's
//! text is sized with it and names the generic `sans-serif` family, which every SVG viewer
//! has.

use super::BenchError;
use super::results::Row;
use crate::output::Outputs;
use plotters::prelude::*;
use std::io::Write;
use std::path::Path;
use std::sync::Once;

/// The one bundled font, shared with the component map's legend.
const FONT: &[u8] = crate::aov::FONT;
const FAMILY: &str = "sans-serif";
/// Width and height of the PNG, and of the SVG's canvas.
pub const SIZE: (u32, u32) = (900, 600);
/// The x axis's title.
pub const X_TITLE: &str = "wall-clock time (s)";
/// The y axis's title.
pub const Y_TITLE: &str = "RMSE";

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is a compile-time constant known to parse (tested), so failure here
        // would only leave text unrendered; the plot is still written.
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

/// The points of each line, in legend order: (label, [(seconds, rmse)]), keeping only values
/// a log axis can show.
fn series(rows: &[&Row]) -> Vec<(String, Vec<(f64, f64)>)> {
    let mut out: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for r in rows {
        let p = (r.seconds, r.errors.overall.rmse);
        if !(p.0 > 0.0 && p.1 > 0.0 && p.0.is_finite() && p.1.is_finite()) {
            continue;
        }
        match out.iter_mut().find(|(l, _)| *l == r.label) {
            Some((_, v)) => v.push(p),
            None => out.push((r.label.clone(), vec![p])),
        }
    }
    for (_, v) in &mut out {
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    out
}

/// Three significant digits, without trailing zeros.
fn short(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let digits = (2 - v.abs().log10().floor() as i32).clamp(0, 12) as usize;
    let s = format!("{v:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// A log axis range that holds `values` with some margin.
fn log_range(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = values.fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() || hi <= 0.0 {
        return 0.1..1.0;
    }
    let (lo, hi) = if hi / lo < 1.01 {
        (lo / 2.0, hi * 2.0)
    } else {
        (lo, hi)
    };
    // A margin that stays finite: an infinite end would never finish the axis's ticks.
    lo / 1.25..(hi * 1.25).min(f64::MAX)
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    lines: &[(String, Vec<(f64, f64)>)],
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let xs = log_range(lines.iter().flat_map(|(_, v)| v.iter().map(|p| p.0)));
    let ys = log_range(lines.iter().flat_map(|(_, v)| v.iter().map(|p| p.1)));
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FAMILY, 22))
        .margin(18)
        .x_label_area_size(52)
        .y_label_area_size(80)
        .build_cartesian_2d(xs.log_scale(), ys.log_scale())
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(X_TITLE)
        .y_desc(Y_TITLE)
        .label_style((FAMILY, 14))
        .axis_desc_style((FAMILY, 16))
        .x_labels(12)
        .y_labels(12)
        .light_line_style(RGBColor(235, 235, 235))
        .x_label_formatter(&|v| short(*v))
        .y_label_formatter(&|v| short(*v))
        .draw()
        .map_err(err)?;
    for (i, (label, points)) in lines.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        chart
            .draw_series(LineSeries::new(
                points.iter().copied(),
                color.stroke_width(2),
            ))
            .map_err(err)?
            .label(label.as_str())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(2))
            });
        chart
            .draw_series(points.iter().map(|&p| Circle::new(p, 4, color.filled())))
            .map_err(err)?;
    }
    chart
        .configure_series_labels()
        .label_font((FAMILY, 15))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)
}

/// Stages `stem.svg` and `stem.png` for `rows` in `out`.
pub fn stage(out: &mut Outputs, stem: &Path, title: &str, rows: &[&Row]) -> Result<(), BenchError> {
    register_font();
    let lines = series(rows);
    let fail = |e: crate::film::FilmError| BenchError(format!("plot: {e}"));
    let mut svg = String::new();
    draw(
        SVGBackend::with_string(&mut svg, SIZE).into_drawing_area(),
        title,
        &lines,
    )
    .map_err(|e| BenchError(format!("plot: {e}")))?;
    out.stage(&stem.with_extension("svg"), |file| {
        file.write_all(svg.as_bytes()).map_err(|e| e.to_string())
    })
    .map_err(fail)?;
    let mut rgb = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    draw(
        BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area(),
        title,
        &lines,
    )
    .map_err(|e| BenchError(format!("plot: {e}")))?;
    let img = image::RgbImage::from_raw(SIZE.0, SIZE.1, rgb)
        .ok_or_else(|| BenchError("plot: buffer size".into()))?;
    out.stage(&stem.with_extension("png"), |file| {
        img.write_to(file, image::ImageFormat::Png)
            .map_err(|e| e.to_string())
    })
    .map_err(fail)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_bundled_font_parses() {
        assert!(
            plotters::style::register_font(
                "crex-test",
                plotters::style::FontStyle::Normal,
                super::FONT
            )
            .is_ok()
        );
    }
}
