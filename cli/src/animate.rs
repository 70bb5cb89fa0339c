//! `crex animate FILE --out DIR`: the frames of an animation file
//! ([`crex_runtime::animate`]) rendered with on-screen distractors, written as numbered images
//! with a per-frame CSV and, on request, the q-buffer and OSD AOVs.

use crate::lint::LimitArgs;
use crate::render::{
    check_crex, check_depth_and_threads, load_scene_on, parse_size, render_options,
};
use crate::{CliError, EXIT_OK, Io};
use crex_runtime::ScenePlan;
use crex_runtime::animate::{Animation, CSV_HEADER, history_before, render_frame};
use crex_runtime::aov::{self, AovData, Aovs, OutputFormat};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The animation file (TOML; see docs/animate.md).
    pub file: PathBuf,
    /// The output folder: frame-NNNNN.png (or .exr), frames.csv.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Image format of the frames.
    #[arg(long, value_name = "png|exr", default_value = "png")]
    pub format: String,
    /// Only these frames, `FIRST..LAST` (inclusive), of the file's.
    #[arg(long, value_name = "FIRST..LAST")]
    pub frames: Option<String>,
    /// AOVs of every frame, comma-separated: `qbuffer`, `osd`.
    #[arg(long, value_delimiter = ',')]
    pub aov: Vec<String>,
    /// Image size `WxH` instead of the scene's.
    #[arg(long, value_name = "WxH")]
    pub size: Option<String>,
    #[arg(long, value_name = "N")]
    pub max_depth: Option<u32>,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// No progress bar or summary.
    #[arg(long)]
    pub quiet: bool,
    #[command(flatten)]
    pub limits: LimitArgs,
}

/// `FIRST..LAST` within `0..count`.
fn frame_range(text: &str, count: u32) -> Result<(u32, u32), CliError> {
    let bad = || {
        CliError::usage(format!(
            "--frames `{text}`: expected FIRST..LAST within 0..{}",
            count - 1
        ))
    };
    let (a, b) = text.split_once("..").ok_or_else(bad)?;
    let a: u32 = a.trim().parse().map_err(|_| bad())?;
    let b: u32 = b.trim().parse().map_err(|_| bad())?;
    if a > b || b >= count {
        return Err(bad());
    }
    Ok((a, b))
}

pub fn run(args: Args, io: &mut Io<'_>) -> Result<u8, CliError> {
    // Everything that can be refused is refused before the first frame.
    check_depth_and_threads(args.max_depth, args.threads)?;
    args.size.as_deref().map(parse_size).transpose()?;
    let (_, ext) = image_format(&args.format)?;
    let aovs = aovs(&args.aov)?;
    let animation = Animation::read(&args.file).map_err(|e| CliError::usage(e.to_string()))?;
    let (first, last) = match &args.frames {
        Some(t) => frame_range(t, animation.frames)?,
        None => (0, animation.frames - 1),
    };
    let checked = check_crex(&animation.crex, &args.limits, io.stderr)?;
    let (mut scene, tags) = load_scene_on(&animation.scene, args.threads)?;
    for w in &scene.warnings {
        writeln!(io.stderr, "warning: {}: {w}", animation.scene)?;
    }
    animation
        .check_against(&scene, &tags)
        .map_err(|e| CliError::usage(e.to_string()))?;
    let plan = ScenePlan::bind(&scene, &checked);
    let name = |f: u32| args.out.join(format!("frame-{f:05}.{ext}"));
    let mut files = vec![args.out.join("frames.csv")];
    for f in first..=last {
        files.extend(aov::output_files(&name(f), aovs));
    }
    crex_runtime::bench::spec::check_out_dir(&args.out).map_err(|e| CliError::usage(e.0))?;
    // A failed animation leaves no folder it created behind, empty.
    let created = crex_runtime::bench::CreatedFolders::missing(&args.out);
    std::fs::create_dir_all(&args.out).map_err(|e| {
        CliError::usage(format!(
            "--out `{}` cannot be created: {e}",
            args.out.display()
        ))
    })?;
    let result = crate::render::check_writable(&files).and_then(|()| {
        render_frames(
            &args,
            &animation,
            (first, last),
            &mut scene,
            &tags,
            &plan,
            io,
        )
    });
    if result.is_err() {
        created.remove_empty();
    }
    result.map(|()| EXIT_OK)
}

/// Renders and writes frames `first..=last`, then the CSV: every file, or none.
fn render_frames(
    args: &Args,
    animation: &Animation,
    (first, last): (u32, u32),
    scene: &mut crex_runtime::Scene,
    tags: &crex_runtime::scene::file::ObjectTags,
    plan: &ScenePlan,
    io: &mut Io<'_>,
) -> Result<(), CliError> {
    let start = Instant::now();
    let size = args.size.as_deref().map(parse_size).transpose()?;
    let (format, ext) = image_format(&args.format)?;
    let aovs = aovs(&args.aov)?;
    let name = |f: u32| args.out.join(format!("frame-{f:05}.{ext}"));
    let options = render_options(size, args.max_depth, args.seed, args.threads, None);
    let base = scene.camera;
    let bar = indicatif::ProgressBar::new(u64::from(last - first + 1));
    if args.quiet || !std::io::stderr().is_terminal() {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    } else if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{spinner} {elapsed_precise} [{wide_bar}] {pos}/{len} frames, ETA {eta} {msg}",
    ) {
        bar.set_style(style);
    }
    let mut csv = format!("{CSV_HEADER}\n");
    let mut staged = crex_runtime::output::Outputs::new();
    let mut counts = [0usize; 3];
    let mut history = history_before(animation, first, scene, &base, &options);
    for f in first..=last {
        scene.camera = animation.camera(f, &base);
        let frame = render_frame(animation, f, scene, plan, tags, &options, &mut history)
            .map_err(|e| CliError::usage(format!("frame {f}: {e}")))?;
        for w in &frame.warnings {
            bar.suspend(|| writeln!(io.stderr, "warning: frame {f}: {w}"))?;
        }
        if !frame.image.all_finite() {
            return Err(CliError::usage(format!(
                "frame {f}: the render produced non-finite pixels; it was not written"
            )));
        }
        // Staged on disk beside their targets, committed with frames.csv when every frame
        // is done: all of the animation's files, or none.
        aov::stage_outputs(
            &mut staged,
            &name(f),
            format,
            aovs,
            &frame.image,
            None,
            plan.plan(),
            AovData {
                qbuffer: aovs.qbuffer.then_some(frame.qbuffer.as_slice()),
                osd: aovs.osd.then_some(frame.osd.0.as_slice()),
                names: &frame.osd.1,
                snapshot: None,
                irradiance: None,
            },
        )
        .map_err(|e| CliError::usage(format!("frame {f}: {e}")))?;
        csv.push_str(&frame.csv_line());
        csv.push('\n');
        counts[frame.rendered as usize] += 1;
        bar.set_message(frame.rendered.name());
        bar.inc(1);
    }
    bar.finish_and_clear();
    staged
        .stage(&args.out.join("frames.csv"), |w| {
            use std::io::Write;
            w.write_all(csv.as_bytes()).map_err(|e| e.to_string())
        })
        .and_then(|_| staged.commit())
        .map_err(|e| CliError::usage(format!("writing {e}")))?;
    if !args.quiet {
        writeln!(
            io.stderr,
            "rendered {} frames of {} ({} selective, {} at base quality, {} high quality) in {:.2} s; wrote {}",
            last - first + 1,
            animation.path.display(),
            counts[0],
            counts[1],
            counts[2],
            start.elapsed().as_secs_f64(),
            args.out.display()
        )?;
    }
    Ok(())
}

fn image_format(text: &str) -> Result<(OutputFormat, &'static str), CliError> {
    match text {
        "png" => Ok((OutputFormat::Png, "png")),
        "exr" => Ok((OutputFormat::Exr, "exr")),
        other => Err(CliError::usage(format!(
            "--format `{other}`: expected png or exr"
        ))),
    }
}

/// `render`'s AOV names, of which an animation writes the rays-per-pixel ones.
fn aovs(list: &[String]) -> Result<Aovs, CliError> {
    let aovs = crate::render::parse_aovs(list)?;
    if aovs.importance || aovs.components || aovs.snapshot || aovs.irradiance {
        return Err(CliError::usage(
            "--aov: the AOVs of an animation are `qbuffer` and `osd`".into(),
        ));
    }
    Ok(aovs)
}
