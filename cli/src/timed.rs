//! `crex render --time-budget S`: the render given a wall-clock budget, its work ordered by
//! importance under a policy ([`crex_runtime::schedule`]).

use crate::CliError;
use crate::diagnostics::escape_controls;
use crex_runtime::ImportanceMap;
use crex_runtime::ScenePlan;
use crex_runtime::aov::OutputFormat;
use crex_runtime::render::RenderOptions;
use crex_runtime::scene::Scene;
use crex_runtime::schedule::{self, Policy, Round, Scheduled, TimeBudget};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Seconds kept back per output file and pixel for writing it (measured EXR and PNG
/// writes take well under this), and a fixed part for opening and renaming.
const WRITE_SECONDS_PER_PIXEL: f64 = 2e-7;
const WRITE_SECONDS: f64 = 0.01;

#[derive(clap::Args, Debug, Clone)]
pub struct TimeArgs {
    /// Render to a wall-clock budget of S seconds: loading, the importance map, a short
    /// probe and base pass that calibrate the cost model, the scheduled rounds and the
    /// output all end within it. The work goes to pixels by importance under `--policy`,
    /// or with `--osd` by the q-buffer (the pixels of the highest target first).
    #[arg(long, value_name = "S", allow_negative_numbers = true, conflicts_with_all = ["spp", "rpp"])]
    pub time_budget: Option<f64>,
    /// What a budgeted render adds, by importance: `rays` (more rays per pixel, up to
    /// `--policy-rpp`, default 16), `components` (the next `{ }` band of the crex for the
    /// pixels whose band admits it, at a fixed `--policy-rpp`, default 4) or `combined`
    /// (the most important pixels the predicted time holds get every `{ }` item and rays up
    /// to `--policy-rpp`, default 16; the others the components ladder at up to 4 rays,
    /// then more rays).
    /// Default `rays`; not with `--osd`, whose q-buffer orders the work.
    #[arg(
        long,
        value_name = "POLICY",
        requires = "time_budget",
        conflicts_with = "osd"
    )]
    pub policy: Option<String>,
    /// Rays per pixel of the policy (see `--policy`).
    #[arg(
        long,
        value_name = "N",
        requires = "time_budget",
        conflicts_with = "osd"
    )]
    pub policy_rpp: Option<u32>,
    /// Write the image after each scheduled round into DIR (an existing folder), as
    /// `round-NNN.exr` or `.png` after the output's format, each atomically.
    #[arg(
        long,
        value_name = "DIR",
        requires = "time_budget",
        conflicts_with = "osd"
    )]
    pub progressive: Option<PathBuf>,
}

/// A budgeted render's settings, checked before anything is rendered.
pub struct Timed {
    pub policy: Policy,
    pub seconds: f64,
    pub progressive: Option<PathBuf>,
}

impl TimeArgs {
    /// The settings, or `None` without `--time-budget`.
    pub fn parse(&self, format: OutputFormat) -> Result<Option<Timed>, CliError> {
        let Some(seconds) = self.time_budget else {
            return Ok(None);
        };
        if !(seconds.is_finite() && seconds > 0.0) {
            return Err(CliError::usage(format!(
                "--time-budget {seconds}: must be a number of seconds above 0"
            )));
        }
        let name = self.policy.as_deref().unwrap_or("rays");
        let policy = Policy::parse(name, self.policy_rpp, crate::render::MAX_SPP)
            .map_err(|e| CliError::usage(format!("--policy: {e}")))?;
        if let Some(dir) = &self.progressive {
            if !dir.is_dir() {
                return Err(CliError::usage(format!(
                    "--progressive `{}`: not an existing folder",
                    dir.display()
                )));
            }
            crate::render::check_writable(&[round_file(dir, 0, format)])?;
        }
        Ok(Some(Timed {
            policy,
            seconds,
            progressive: self.progressive.clone(),
        }))
    }
}

fn round_file(dir: &Path, round: usize, format: OutputFormat) -> PathBuf {
    dir.join(format!(
        "round-{round:03}.{}",
        match format {
            OutputFormat::Exr => "exr",
            OutputFormat::Png => "png",
        }
    ))
}

/// The seconds to keep back for writing `files` outputs of `pixels` pixels.
pub fn reserve(files: usize, pixels: usize) -> f64 {
    files as f64 * (WRITE_SECONDS + WRITE_SECONDS_PER_PIXEL * pixels as f64)
}

/// A progress line of its own for a budgeted render (hidden when `quiet` or not on a
/// terminal), and the callback that shows the round, its piece and the seconds left.
pub fn spinner(quiet: bool) -> (indicatif::ProgressBar, impl FnMut(usize, usize, f64)) {
    let bar = indicatif::ProgressBar::new_spinner();
    if quiet || !std::io::stderr().is_terminal() {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let shown = bar.clone();
    let on_piece = move |round: usize, piece: usize, left: f64| {
        shown.set_message(format!(
            "round {round}, piece {piece}: {:.2} s left",
            left.max(0.0)
        ));
        shown.tick();
    };
    (bar, on_piece)
}

/// Renders under the budget that started at `start`; progress on a line of its own.
#[allow(clippy::too_many_arguments)]
pub fn render(
    timed: &Timed,
    scene: &Scene,
    plan: &ScenePlan,
    importance: Option<&ImportanceMap>,
    options: &RenderOptions,
    start: Instant,
    reserve: f64,
    format: OutputFormat,
    quiet: bool,
) -> Result<Scheduled, CliError> {
    let budget = TimeBudget {
        start,
        seconds: timed.seconds,
        reserve,
    };
    let (bar, mut on_piece) = spinner(quiet);
    let mut on_round = |round: &Round, image: &crex_runtime::Image| -> Result<(), String> {
        let Some(dir) = &timed.progressive else {
            return Ok(());
        };
        let path = round_file(dir, round.index, format);
        match format {
            OutputFormat::Exr => image.write_exr(&path),
            OutputFormat::Png => image.write_png(&path),
        }
        .map_err(|e| format!("--progressive: {e}"))
    };
    let out = schedule::render_scheduled(
        scene,
        plan,
        importance,
        timed.policy,
        &budget,
        options,
        &mut on_piece,
        &mut on_round,
    )
    .map_err(|e| CliError::usage(format!("--time-budget: {e}")))?;
    bar.finish_and_clear();
    Ok(out)
}

/// What a budgeted render did, in lines for the summary.
pub fn summary(out: &Scheduled, plan: &ScenePlan, policy: Policy) -> Vec<String> {
    let n = out.counts.len().max(1) as f64;
    let (lo, hi) = (
        out.counts.iter().copied().min().unwrap_or(0),
        out.counts.iter().copied().max().unwrap_or(0),
    );
    let mean = out.counts.iter().map(|&c| f64::from(c)).sum::<f64>() / n;
    let mut lines = vec![format!(
        "time budget, policy {policy}: {} rounds{}, rays per pixel reached {lo} to {hi}, mean {mean:.2}; probe {:.3} s",
        out.rounds.len(),
        if out.complete {
            " (complete: every pixel at the top of its ladder)"
        } else {
            " (stopped by the budget)"
        },
        out.probe_seconds
    )];
    lines.push(format!("cost model: {}", schedule::describe(&out.model)));
    if plan.is_selective() {
        let groups = plan.brace_groups();
        let mut shares = vec![0usize; out.bands.len()];
        for &l in &out.levels {
            shares[l] += 1;
        }
        let parts: Vec<String> = out
            .bands
            .iter()
            .zip(&shares)
            .filter(|(_, s)| **s > 0)
            .map(|(b, &s)| {
                format!(
                    "{} {:.1}%",
                    crex_runtime::aov::band_label(*b, groups),
                    100.0 * s as f64 / n
                )
            })
            .collect();
        lines.push(format!(
            "items received by share of pixels: {}",
            parts.join(", ")
        ));
    }
    let predicted: f64 = out.rounds.iter().map(|r| r.predicted).sum();
    let measured: f64 = out.rounds.iter().map(|r| r.measured).sum();
    lines.push(format!(
        "pieces: predicted {predicted:.3} s, measured {measured:.3} s"
    ));
    lines.into_iter().map(|l| escape_controls(&l)).collect()
}
