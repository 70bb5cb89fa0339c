//! Typed scene-loading errors. Each names the file and, where the problem sits on one line,
//! the line, so bad input is reported rather than panicking deep inside the tracer.

use std::fmt;
use std::path::PathBuf;

/// Why a scene could not be loaded.
#[derive(Debug)]
pub enum SceneError {
    /// A file could not be read.
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A line of a file is wrong: of an OBJ or MTL file (bad number, non-finite coordinate,
    /// index out of range, face with fewer than three vertices), or a value of a scene file or
    /// JSON description out of range.
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The OBJ/MTL parser rejected the file (no line information available).
    Format {
        /// The file.
        path: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// The scene description is inconsistent (unknown built-in name, material index out of
    /// range, non-finite vertex given programmatically).
    Invalid(String),
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SceneError::Io { path, source } => write!(f, "{}: {source}", path.display()),
            SceneError::Parse {
                path,
                line,
                message,
            } => write!(f, "{}:{line}: {message}", path.display()),
            SceneError::Format { path, message } => write!(f, "{}: {message}", path.display()),
            SceneError::Invalid(m) => write!(f, "invalid scene: {m}"),
        }
    }
}

impl std::error::Error for SceneError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            SceneError::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}
