//! `crex render --irradiance-cache`: the cache's options, checked before anything is
//! loaded, and the render through the runtime's cache.

use crate::diagnostics::escape_controls;
use crate::{CliError, Io};
use crex_runtime::ScenePlan;
use crex_runtime::importance::ImportanceMap;
use crex_runtime::irradiance::{self, CacheSettings, IrradianceCache};
use crex_runtime::render::{RenderOptions, Rendered, SampleBudget, render};
use crex_runtime::scene::Scene;
use std::ops::Range;

/// The irradiance cache's options.
#[derive(clap::Args, Debug, Clone)]
pub struct CacheArgs {
    /// Answer the D children of camera hits on purely diffuse surfaces from Ward's
    /// irradiance cache (spec/semantics.md §6) at accuracy ACCURACY where importance is 1
    /// (smaller is more accurate) [default: 0.2]. Off by default.
    #[arg(
        long,
        value_name = "ACCURACY",
        num_args = 0..=1,
        default_missing_value = "0.2",
        allow_negative_numbers = true,
        conflicts_with_all = ["osd", "time_budget"]
    )]
    pub irradiance_cache: Option<String>,
    /// How many times looser the cache's accuracy is at importance 0 than at 1:
    /// a(I) = ACCURACY · K^(1−I); 1 is a uniform cache.
    #[arg(long, value_name = "K", default_value_t = irradiance::DEFAULT_SPREAD, requires = "irradiance_cache", allow_negative_numbers = true)]
    pub irradiance_spread: f32,
    /// Hemisphere rays per cache record (stratified).
    #[arg(long, value_name = "N", default_value_t = irradiance::DEFAULT_RAYS, requires = "irradiance_cache")]
    pub irradiance_rays: u32,
    /// The smallest search radius of a cache record, in pixels (a floor under the
    /// split-sphere radius near edges and corners; 0 for none).
    #[arg(long, value_name = "PX", default_value_t = irradiance::DEFAULT_MIN_RADIUS_PIXELS, requires = "irradiance_cache", allow_negative_numbers = true)]
    pub irradiance_min_radius: f32,
}

impl CacheArgs {
    /// The settings asked for, checked; `None` without `--irradiance-cache`.
    pub fn settings(&self) -> Result<Option<CacheSettings>, CliError> {
        let Some(text) = &self.irradiance_cache else {
            return Ok(None);
        };
        let accuracy: f32 = text.trim().parse().map_err(|_| {
            CliError::usage(format!(
                "--irradiance-cache `{}`: the accuracy is a positive number such as 0.2",
                escape_controls(text)
            ))
        })?;
        let settings = CacheSettings {
            accuracy,
            spread: self.irradiance_spread,
            rays: self.irradiance_rays,
            min_radius_pixels: self.irradiance_min_radius,
            ..CacheSettings::default()
        };
        settings
            .check()
            .map_err(|e| CliError::usage(format!("--{e}")))?;
        Ok(Some(settings))
    }
}

/// [`render`], or with `cache` the render through an irradiance cache built for it, whose
/// warnings go to stderr.
#[allow(clippy::too_many_arguments)]
pub fn render_maybe_cached(
    scene: &Scene,
    plan: &ScenePlan,
    map: Option<&ImportanceMap>,
    budget: &SampleBudget,
    samples: Range<u32>,
    options: &RenderOptions,
    cache: Option<&CacheSettings>,
    io: &mut Io<'_>,
) -> Result<(Rendered, Option<IrradianceCache>), CliError> {
    let render_error = |e: &dyn std::fmt::Display| CliError::usage(format!("render: {e}"));
    let Some(settings) = cache else {
        let out =
            render(scene, plan, map, budget, samples, options).map_err(|e| render_error(&e))?;
        return Ok((out, None));
    };
    let out = irradiance::render_cached(scene, plan, map, budget, samples, options, settings)
        .map_err(|e| match e {
            irradiance::CacheError::Render(e) => render_error(&e),
            other => CliError::usage(format!("--irradiance-cache: {other}")),
        })?;
    for w in &out.warnings {
        writeln!(
            io.stderr,
            "warning: --irradiance-cache: {}",
            escape_controls(w)
        )?;
    }
    let mut rendered = out.rendered;
    rendered.seconds = out.seconds;
    rendered.stats.add(out.cache.stats.rays);
    Ok((rendered, Some(out.cache)))
}

/// The cache a farm's master builds for a render (its warnings to stderr), or `None`
/// without `--irradiance-cache`.
pub fn build_for_farm(
    scene: &Scene,
    plan: &ScenePlan,
    map: Option<&ImportanceMap>,
    budget: &SampleBudget,
    options: &RenderOptions,
    cache: Option<&CacheSettings>,
    io: &mut Io<'_>,
) -> Result<Option<IrradianceCache>, CliError> {
    let Some(settings) = cache else {
        return Ok(None);
    };
    let (cache, warnings) = irradiance::build_cache(scene, plan, map, budget, options, settings)
        .map_err(|e| match e {
            irradiance::CacheError::Render(e) => CliError::usage(format!("render: {e}")),
            other => CliError::usage(format!("--irradiance-cache: {other}")),
        })?;
    for w in &warnings {
        writeln!(
            io.stderr,
            "warning: --irradiance-cache: {}",
            escape_controls(w)
        )?;
    }
    Ok(Some(cache))
}

/// The summary line of a cache.
pub fn summary(cache: &IrradianceCache) -> String {
    let s = cache.settings();
    let per_band: Vec<String> = cache
        .bands()
        .iter()
        .map(|b| {
            if b.active() {
                b.records().len().to_string()
            } else {
                "-".to_string()
            }
        })
        .collect();
    format!(
        "irradiance cache: {} records (per band {}), accuracy {} to {} (spread {}), {} rays per record; built in {:.2} s with {} rays",
        cache.record_count(),
        per_band.join("/"),
        s.accuracy,
        s.loosest(),
        s.spread,
        s.strata().count(),
        cache.stats.seconds,
        cache.stats.rays.total()
    )
}
