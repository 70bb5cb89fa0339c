//! `crex dry-run`: the plan run on expected ray counts, per instruction.

use crate::diagnostics::Color;
use crate::lint::LimitArgs;
use crate::plan::{GraphArg, OutFormat, check_arg, depth_parser, json_error};
use crate::{CliError, EXIT_FAIL, EXIT_OK, Io};
use crex::verify::{self, dry_run};
use std::ffi::OsString;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[arg(value_name = "CREX")]
    pub expr: OsString,
    /// Maximum depth (path length); default 4, or the scene's (its maximum
    /// number of segments less one) with `--scene`.
    #[arg(long, value_name = "N", value_parser = depth_parser())]
    pub depth: Option<u32>,
    /// Take the transition graph, the depth, the camera rays (one per pixel)
    /// and the branching (measured by a small probe render) from a scene:
    /// a built-in name, a `.toml` scene file, a Mitsuba 3 `.xml` scene, a
    /// `.json` scene description or a bare `.obj`/`.ply` model.
    #[arg(long, value_name = "SCENE", conflicts_with = "graph")]
    pub scene: Option<String>,
    /// Expected children per executed ray, per component: `D=1,G=0.5`
    /// (components not named: 1).
    #[arg(long, value_name = "C=X,…", value_parser = dry_run::Branching::parse)]
    pub branching: Option<dry_run::Branching>,
    /// Camera rays (pixels × samples); default 1, or the scene's pixel count.
    #[arg(long, value_name = "N")]
    pub pixels: Option<u64>,
    /// Every pixel's importance (`1`, `0.5`, `1/3`), or `uniform` over [0, 1].
    #[arg(long, default_value = "1", value_name = "X|uniform", value_parser = parse_importance)]
    pub importance: dry_run::Importance,
    /// Worker threads of the probe render that calibrates the times (with `--scene`);
    /// the predicted times hold for a render at this thread count (default: all cores).
    #[arg(long, value_name = "N", requires = "scene")]
    pub threads: Option<usize>,
    #[arg(long, value_enum, default_value_t = OutFormat::Text)]
    pub format: OutFormat,
    #[command(flatten)]
    pub graph: GraphArg,
    #[arg(long, value_enum, default_value_t = Color::Auto)]
    pub color: Color,
    #[command(flatten)]
    pub limits: LimitArgs,
}

fn parse_importance(s: &str) -> Result<dry_run::Importance, String> {
    if s == "uniform" {
        return Ok(dry_run::Importance::Uniform);
    }
    crate::coverage::parse_importance(s).map(dry_run::Importance::Fixed)
}

pub fn run(args: Args, io: &mut Io<'_>) -> Result<u8, CliError> {
    let Some(checked) = check_arg(&args.expr, 0, &args.limits, args.color, io)? else {
        return Ok(EXIT_FAIL);
    };
    crate::render::check_depth_and_threads(None, args.threads)?;
    let mut model = None;
    let (graph, depth, branching, pixels) = match &args.scene {
        None => (
            args.graph.graph,
            args.depth.unwrap_or(4),
            args.branching.unwrap_or_default(),
            args.pixels.unwrap_or(1),
        ),
        Some(name) => {
            let (scene, _) = crate::render::load_scene(name)?;
            let graph = crex_runtime::backend::transition_graph(&scene);
            let depth = args
                .depth
                .unwrap_or(scene.settings.max_depth.saturating_sub(1).max(1))
                .min(crex::machine::PathString::MAX_LEN);
            let pixels = args
                .pixels
                .unwrap_or(u64::from(scene.camera.width) * u64::from(scene.camera.height));
            let options = crex_runtime::RenderOptions {
                seed: 1,
                threads: args.threads,
                ..crex_runtime::RenderOptions::default()
            };
            // The probe times every kind of ray as well as measuring the branching.
            let (probed, seconds) = crex_runtime::cost::CostModel::probe(
                &scene,
                PROBE_SECONDS,
                PROBE_REPEATS,
                &options,
            )
            .map_err(|e| CliError::usage(format!("the probe render: {e}")))?;
            let listed = |children: [f64; 6]| {
                crex::Component::ALL
                    .iter()
                    .zip(children)
                    .map(|(c, b)| format!("{c}={b:.3}"))
                    .collect::<Vec<_>>()
                    .join(",")
            };
            writeln!(
                io.stderr,
                "branching measured on `{name}` (a probe at the image's aspect ratio, at most {} pixels a side, {seconds:.3} s): per ray {}; per camera ray {}",
                crex_runtime::cost::PROBE_EDGE,
                listed(probed.branching),
                listed(probed.transitions.camera),
            )?;
            // A branching given on the command line holds after every kind of ray and at
            // every path length; the probe's varies with both as the render's paths do.
            if let Some(b) = args.branching {
                model = Some(crex_runtime::cost::CostModel {
                    branching: b.0,
                    transitions: b.into(),
                    survival: crex_runtime::cost::EVERY_LENGTH,
                    ..probed
                });
            } else {
                model = Some(probed);
            }
            (graph, depth, args.branching.unwrap_or_default(), pixels)
        }
    };
    let (transitions, survival) = match &model {
        Some(m) => (m.transitions, m.survival),
        None => (branching.into(), crex_runtime::cost::EVERY_LENGTH),
    };
    let result = verify::optimize(&checked, &graph, depth).and_then(|o| {
        dry_run::dry_run_with(
            &o.plan,
            &graph,
            depth,
            &transitions,
            &survival,
            pixels,
            args.importance,
        )
    });
    let report = match result {
        Ok(r) => r,
        Err(e) => {
            writeln!(io.stderr, "error: {e}")?;
            return Ok(EXIT_FAIL);
        }
    };
    let predicted = match model {
        Some(model) => {
            let plan = verify::optimize(&checked, &graph, depth)
                .map_err(|e| CliError::invalid(e.to_string()))?
                .plan;
            let p = model
                .predict(&plan, &graph, depth, args.importance, pixels)
                .map_err(|e| CliError::invalid(e.to_string()))?;
            Some((model, p))
        }
        None => None,
    };
    match args.format {
        OutFormat::Json => {
            // With a scene, the cost model's prediction beside the dry run's fields.
            #[derive(serde::Serialize)]
            struct Report<'a> {
                #[serde(flatten)]
                run: &'a dry_run::DryRun,
                #[serde(skip_serializing_if = "Option::is_none")]
                predicted_seconds: Option<f64>,
                #[serde(skip_serializing_if = "Option::is_none")]
                predicted_steps: Option<&'a [crex_runtime::cost::PredictedStep]>,
            }
            let doc = Report {
                run: &report,
                predicted_seconds: predicted.as_ref().map(|(_, p)| p.seconds),
                predicted_steps: predicted.as_ref().map(|(_, p)| p.steps.as_slice()),
            };
            serde_json::to_writer(&mut *io.stdout, &doc).map_err(json_error)?;
            writeln!(io.stdout)?;
        }
        OutFormat::Text => {
            write!(io.stdout, "{report}")?;
            if let Some((model, predicted)) = &predicted {
                write_times(io, model, predicted)?;
            }
        }
    }
    Ok(EXIT_OK)
}

/// The shortest probe render that calibrates the cost model: long enough that its
/// start-up is a small part of its time.
const PROBE_SECONDS: f64 = 0.1;
/// Renders of the probe, the median calibrating: one render slowed by other work on the
/// machine does not set the prediction.
const PROBE_REPEATS: usize = 3;

fn write_times(
    io: &mut Io<'_>,
    model: &crex_runtime::cost::CostModel,
    predicted: &crex_runtime::cost::Prediction,
) -> Result<(), CliError> {
    writeln!(
        io.stdout,
        "predicted time ({})",
        crex_runtime::schedule::describe(model)
    )?;
    writeln!(
        io.stdout,
        "{:>4}  {:<36} {:>14} {:>12}",
        "pc", "instruction", "rays", "seconds"
    )?;
    for s in predicted.steps.iter().filter(|s| s.rays > 0.0) {
        writeln!(
            io.stdout,
            "{:>4}  {:<36} {:>14.2} {:>12.4}",
            s.pc, s.instruction, s.rays, s.seconds
        )?;
    }
    writeln!(io.stdout, "total: {:.4} s", predicted.seconds)?;
    Ok(())
}
