//! The `crex` command line: `main → run(args)`, one module per subcommand.
//!
//! [`run`] takes its streams as arguments so that tests drive the whole
//! command in-process. Exit codes, one contract for every subcommand (README,
//! "Exit codes"): 0 success, 1 the input failed a check (an expression with
//! errors, a limit hit, warnings under `--deny-warnings`, `equiv` found a
//! difference, `fmt --check` found one not canonical), 2 a usage or I/O error. Standard output closed by its reader (`crex plan X |
//! head -1`) is not an error: the command stops and exits 0 silently, as
//! ripgrep does.

#![forbid(unsafe_code)]

mod animate;
mod bench;
mod coverage;
mod diagnostics;
mod dry_run;
mod equiv;
mod explain;
mod farm;
mod fmt;
mod input;
mod irradiance;
mod lint;
mod plan;
mod render;
mod saliency;
mod timed;

use clap::{Parser, Subcommand};
use std::ffi::OsString;
use std::io::{Read, Write};

pub const EXIT_OK: u8 = 0;
pub const EXIT_FAIL: u8 = 1;
pub const EXIT_USAGE: u8 = 2;

#[derive(Parser, Debug)]
#[command(
    name = "crex",
    version,
    about = "The component regular expression toolchain for selective rendering"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    #[command(flatten)]
    resources: ResourceArgs,
}

/// The resource limits of every input (README, "Limits"), given before or after the
/// subcommand.
#[derive(clap::Args, Debug)]
struct ResourceArgs {
    /// The most bytes of one input file: scene files, OBJ, MTL, JSON, images, `lint --file`.
    #[arg(long, global = true, value_name = "BYTES",
          default_value_t = crex_runtime::limits::Limits::default().input_bytes)]
    max_input_bytes: u64,
    /// The most pixels of one image read (importance maps, references, peers, saliency).
    #[arg(long, global = true, value_name = "N",
          default_value_t = crex_runtime::limits::Limits::default().image_pixels)]
    max_image_pixels: u64,
    /// The most triangles of a scene.
    #[arg(long, global = true, value_name = "N",
          default_value_t = crex_runtime::limits::Limits::default().triangles)]
    max_triangles: u64,
    /// The most bytes of one line of `lint --file`.
    #[arg(long, global = true, value_name = "BYTES",
          default_value_t = crex_runtime::limits::Limits::default().line_bytes)]
    max_line_bytes: u64,
    /// Let scene files reference files outside their own folder (an OBJ, an MTL library).
    #[arg(long, global = true)]
    allow_outside_references: bool,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Check expressions and report errors (E…) and warnings (W…).
    Lint(lint::Args),
    /// Print the canonical form of expressions.
    Fmt(fmt::Args),
    /// Print the long explanation of a diagnostic code, e.g. `crex explain E0012`.
    Explain(explain::Args),
    /// Print the ray-queue execution plan, what each optimisation removed,
    /// and the bound on its steps.
    Plan(plan::Args),
    /// Print the path strings an expression executes, and those it never does.
    Coverage(coverage::Args),
    /// Exit 0 when two expressions execute the same paths (1 with a witness
    /// when not, or for an invalid expression).
    Equiv(equiv::Args),
    /// Run the plan on expected ray counts and print each step's rays.
    DryRun(dry_run::Args),
    /// Render a scene with the component tracer, executing the crex's plan.
    Render(render::Args),
    /// Write the bottom-up saliency map of an image (Itti, Koch & Niebur).
    Saliency(saliency::Args),
    /// Measure run time against error: references, metrics, tables, plots, peers, stress.
    Bench(bench::Args),
    /// Render the frames of an animation file with on-screen distractors.
    Animate(animate::Args),
}

/// Everything the subcommands write to and read from.
pub struct Io<'a> {
    pub stdin: &'a mut dyn Read,
    pub stdout: &'a mut dyn Write,
    pub stderr: &'a mut dyn Write,
}

/// Run the command line `args` (program name first) and return the exit code.
pub fn run(
    args: Vec<OsString>,
    stdin: &mut dyn Read,
    stdout: &mut dyn Write,
    stderr: &mut dyn Write,
) -> u8 {
    // The command line as given, for the records of the commands that keep one.
    let argv = args.clone();
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { EXIT_USAGE } else { EXIT_OK };
            let out: &mut dyn Write = if e.use_stderr() { stderr } else { stdout };
            let _ = write!(out, "{}", e.render());
            return code;
        }
    };
    crex_runtime::limits::set(crex_runtime::limits::Limits {
        input_bytes: cli.resources.max_input_bytes,
        image_pixels: cli.resources.max_image_pixels,
        triangles: cli.resources.max_triangles,
        line_bytes: cli.resources.max_line_bytes,
        outside_references: cli.resources.allow_outside_references,
    });
    let mut stdout = PipeWatch {
        inner: stdout,
        closed: false,
    };
    let mut io = Io {
        stdin,
        stdout: &mut stdout,
        stderr: &mut *stderr,
    };
    let result = match cli.command {
        Command::Lint(args) => lint::run(args, &mut io),
        Command::Fmt(args) => fmt::run(args, &mut io),
        Command::Explain(args) => explain::run(args, &mut io),
        Command::Plan(args) => plan::run(args, &mut io),
        Command::Coverage(args) => coverage::run(args, &mut io),
        Command::Equiv(args) => equiv::run(args, &mut io),
        Command::DryRun(args) => dry_run::run(args, &mut io),
        Command::Render(args) => render::run(args, &mut io),
        Command::Saliency(args) => saliency::run(args, &mut io),
        Command::Bench(args) => bench::run(args, &argv, &mut io),
        Command::Animate(args) => animate::run(args, &mut io),
    };
    // Output still buffered must reach its reader before the exit code claims success.
    let result = result.and_then(|code| io.stdout.flush().map(|()| code).map_err(CliError::from));
    match result {
        Ok(code) => code,
        // A write found the reader gone, and every write passes its error up, so this is
        // that error: nobody is left to read the rest of the output, or a message about it.
        Err(_) if stdout.closed => EXIT_OK,
        Err(e) => {
            let _ = writeln!(
                stderr,
                "error: {}",
                diagnostics::escape_controls(&e.message)
            );
            e.exit
        }
    }
}

/// Standard output, noting when its reader has gone. Rust ignores SIGPIPE, so a write to a
/// closed pipe fails with [`std::io::ErrorKind::BrokenPipe`] instead of ending the process;
/// the error still stops the command (every write propagates it), and [`run`] then knows
/// not to report it.
struct PipeWatch<'a> {
    inner: &'a mut dyn Write,
    closed: bool,
}

impl PipeWatch<'_> {
    fn note<T>(&mut self, result: std::io::Result<T>) -> std::io::Result<T> {
        if let Err(e) = &result {
            self.closed |= e.kind() == std::io::ErrorKind::BrokenPipe;
        }
        result
    }
}

impl Write for PipeWatch<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let result = self.inner.write(buf);
        self.note(result)
    }

    fn write_all(&mut self, buf: &[u8]) -> std::io::Result<()> {
        let result = self.inner.write_all(buf);
        self.note(result)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        let result = self.inner.flush();
        self.note(result)
    }
}

/// Why a command stopped, and the exit code that says so: [`EXIT_USAGE`] for a usage or
/// I/O error (a file that cannot be read, output that cannot be written, a bad option
/// value), [`EXIT_FAIL`] for input that was read but is invalid (an expression with errors,
/// a limit of the checks hit).
#[derive(Debug)]
pub struct CliError {
    /// The message, printed after `error: `.
    pub message: String,
    /// The exit code.
    pub exit: u8,
}

impl CliError {
    /// A usage or I/O error (exit 2).
    pub fn usage(message: String) -> CliError {
        CliError {
            message,
            exit: EXIT_USAGE,
        }
    }

    /// Invalid input: an expression with errors, a failed check (exit 1).
    pub fn invalid(message: String) -> CliError {
        CliError {
            message,
            exit: EXIT_FAIL,
        }
    }
}

impl std::fmt::Display for CliError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl From<std::io::Error> for CliError {
    fn from(e: std::io::Error) -> CliError {
        CliError::usage(format!("writing output: {e}"))
    }
}
