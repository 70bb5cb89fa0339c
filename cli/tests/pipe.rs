//! Standard output whose reader has gone (`crex plan X | head -1`): every subcommand that
//! writes there stops, exits 0 and prints nothing on standard error, as ripgrep does.

use std::io::{ErrorKind, Write};
use std::process::{Command, Output, Stdio};

/// One command line per subcommand that writes to standard output, with what it reads from
/// standard input (`--file -`). All but `equiv` and `explain` write well over the 64 KiB a
/// pipe buffers, so that a write fails even when the reader leaves only after the first
/// ones.
fn commands() -> Vec<(Vec<String>, Vec<u8>)> {
    let long = "(DG)".repeat(1000);
    let command = |args: &[&str], stdin: String| {
        (
            args.iter().map(|a| a.to_string()).collect(),
            stdin.into_bytes(),
        )
    };
    vec![
        command(
            &["lint", "--format", "json", "--file", "-"],
            "D1\n".repeat(2000),
        ),
        command(&["fmt", "--file", "-"], "TT M\n".repeat(20_000)),
        command(&["plan", &long], String::new()),
        command(&["plan", "--format", "json", &long], String::new()),
        command(&["coverage", "(DGSTRM)*", "--depth", "6"], String::new()),
        command(&["equiv", "TT", "T2"], String::new()),
        command(&["dry-run", &long], String::new()),
        command(&["explain", "E0012"], String::new()),
        command(&["--help"], String::new()),
    ]
}

/// A standard output whose reader left before anything was written.
struct Closed;

impl Write for Closed {
    fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
        Err(ErrorKind::BrokenPipe.into())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Err(ErrorKind::BrokenPipe.into())
    }
}

/// The command lines of [`commands`] whose exit code is not 0 or whose standard error is not
/// empty, with both.
fn not_quiet(outcome: impl Fn(&[String], &[u8]) -> (Option<i32>, Vec<u8>)) -> Vec<String> {
    commands()
        .iter()
        .filter_map(|(args, stdin)| {
            let (code, stderr) = outcome(args, stdin);
            // The long expressions, shortened.
            let shown: Vec<String> = args.iter().map(|a| a.chars().take(20).collect()).collect();
            (code != Some(0) || !stderr.is_empty()).then(|| {
                format!(
                    "{shown:?}: exit {code:?}, {}",
                    String::from_utf8_lossy(&stderr)
                )
            })
        })
        .collect()
}

#[test]
fn every_subcommand_stops_quietly_when_its_output_is_closed() {
    let failures = not_quiet(|args, mut stdin| {
        let mut stderr = Vec::new();
        let argv = std::iter::once("crex").chain(args.iter().map(String::as_str));
        let code = crex_cli::run(
            argv.map(Into::into).collect(),
            &mut stdin,
            &mut Closed,
            &mut stderr,
        );
        (Some(i32::from(code)), stderr)
    });
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn other_write_errors_are_still_reported() {
    struct Full;
    impl Write for Full {
        fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
            Err(ErrorKind::StorageFull.into())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    let mut stderr = Vec::new();
    let args = ["crex", "plan", "TT"].map(Into::into).to_vec();
    assert_eq!(
        crex_cli::run(args, &mut &b""[..], &mut Full, &mut stderr),
        2
    );
    let stderr = String::from_utf8_lossy(&stderr);
    assert!(stderr.contains("writing output"), "{stderr}");
}

/// Runs the built binary with its standard output a pipe whose reading end is closed as
/// soon as it starts, before standard input is written.
fn closed_early(args: &[String], stdin: &[u8]) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_crex"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the crex binary runs");
    drop(child.stdout.take());
    // A command that reads no input may have exited already.
    let _ = child.stdin.take().unwrap().write_all(stdin);
    child.wait_with_output().unwrap()
}

#[test]
fn the_binary_exits_zero_silently_into_a_closed_pipe() {
    let failures = not_quiet(|args, stdin| {
        let out = closed_early(args, stdin);
        (out.status.code(), out.stderr)
    });
    assert!(failures.is_empty(), "{failures:#?}");
}
