//! `crex saliency IMAGE -o MAP`: the bottom-up saliency map of any image
//! (Itti, Koch & Niebur 1998), in [0, 1], written as a 16-bit grey PNG or an
//! EXR.

use crate::{CliError, EXIT_OK, Io};
use crex_runtime::importance;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The image: `.png` (display-referred) or `.exr` (linear; shown through
    /// the sRGB curve, clamped, as a screen would).
    pub image: PathBuf,
    /// The map to write: `.png` (16-bit grey) or `.exr`.
    #[arg(short, long, value_name = "MAP")]
    pub output: PathBuf,
}

pub fn run(args: Args, io: &mut Io<'_>) -> Result<u8, CliError> {
    let (rgb, w, h) =
        importance::read_display_rgb(&args.image).map_err(|e| CliError::usage(e.to_string()))?;
    let map = importance::saliency(&rgb, w, h);
    importance::write_map(&map, &args.output).map_err(|e| CliError::usage(e.to_string()))?;
    let (x, y) = map.argmax();
    let line = format!(
        "saliency of {} ({w}x{h}): maximum at ({x}, {y}); wrote {}",
        args.image.display(),
        args.output.display()
    );
    writeln!(io.stderr, "{}", crate::diagnostics::escape_controls(&line))?;
    Ok(EXIT_OK)
}
