//! Where expressions come from: command-line arguments and `--file` lines.

use crate::CliError;
use std::ffi::OsString;
use std::io::{BufRead, BufReader, Read};
use std::path::PathBuf;

/// One expression to process, with where it came from.
pub struct Input {
    /// Index among all expressions processed in this run.
    pub index: usize,
    pub bytes: Vec<u8>,
    pub origin: Origin,
}

#[derive(Clone, Debug)]
pub enum Origin {
    Arg,
    /// `path` is `-` for standard input; `line` is 1-based.
    File {
        path: String,
        line: usize,
    },
}

impl Input {
    /// How diagnostics name this input.
    pub fn name(&self) -> String {
        match &self.origin {
            Origin::Arg => format!("<argument {}>", self.index),
            Origin::File { path, .. } if path == "-" => "<stdin>".to_string(),
            Origin::File { path, .. } => path.clone(),
        }
    }

    pub fn line(&self) -> Option<usize> {
        match self.origin {
            Origin::Arg => None,
            Origin::File { line, .. } => Some(line),
        }
    }
}

fn os_to_bytes(s: OsString) -> Vec<u8> {
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStringExt;
        s.into_vec()
    }
    #[cfg(not(unix))]
    {
        s.to_string_lossy().into_owned().into_bytes()
    }
}

/// A line of a file that holds no expression: blank (only white space) or
/// a comment (`#` as its first character after white space).
fn skipped(line: &[u8]) -> bool {
    match line.iter().find(|b| !matches!(b, b' ' | b'\t' | b'\r')) {
        None => true,
        Some(b) => *b == b'#',
    }
}

/// Feed every expression, arguments first, then each file's lines in order,
/// to `f`. Files are streamed a line at a time, each read within the input limit and each
/// line within the line limit ([`crex_runtime::limits`]): standard input, a pipe or a
/// device (`/dev/zero`) is cut off at the limit with an error instead of read forever.
pub fn for_each(
    args: Vec<OsString>,
    files: &[PathBuf],
    stdin: &mut dyn Read,
    mut f: impl FnMut(Input) -> Result<(), CliError>,
) -> Result<usize, CliError> {
    let mut index = 0;
    for arg in args {
        f(Input {
            index,
            bytes: os_to_bytes(arg),
            origin: Origin::Arg,
        })?;
        index += 1;
    }
    for path in files {
        let display = path.display().to_string();
        let limits = crex_runtime::limits::current();
        let name = std::path::Path::new(if display == "-" { "<stdin>" } else { &display });
        let reader: Box<dyn Read + '_> = if display == "-" {
            Box::new(&mut *stdin)
        } else {
            let file = std::fs::File::open(path)
                .map_err(|e| CliError::usage(format!("cannot read `{display}`: {e}")))?;
            Box::new(file)
        };
        let mut reader = BufReader::new(crex_runtime::limits::Bounded::new(
            reader,
            limits.input_bytes,
            name,
        ));
        let mut line_no = 0;
        let mut buf = Vec::new();
        loop {
            buf.clear();
            let n = (&mut reader)
                .take(limits.line_bytes.saturating_add(1))
                .read_until(b'\n', &mut buf)
                .map_err(|e| CliError::usage(format!("cannot read `{display}`: {e}")))?;
            if n == 0 {
                break;
            }
            line_no += 1;
            if buf.len() as u64 > limits.line_bytes && buf.last() != Some(&b'\n') {
                return Err(CliError::usage(format!(
                    "`{display}` line {line_no} is longer than {} bytes, the limit \
                     (raise it with --max-line-bytes)",
                    limits.line_bytes
                )));
            }
            if buf.last() == Some(&b'\n') {
                buf.pop();
            }
            if skipped(&buf) {
                continue;
            }
            f(Input {
                index,
                bytes: std::mem::take(&mut buf),
                origin: Origin::File {
                    path: display.clone(),
                    line: line_no,
                },
            })?;
            index += 1;
        }
    }
    Ok(index)
}
