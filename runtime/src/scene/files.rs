//! Where a scene's files are read from: the file system, or the built-in scenes' files
//! compiled into the binary.
//!
//! Every loader ([`super::obj`], [`super::file`], [`super::json`], [`crate::reference`]) reads
//! through [`Files`], and a file names the others by paths relative to its own (an OBJ's
//! `mtllib`, a scene file's `obj`), so the same code loads a user's scene from disk and a
//! built-in scene from memory.

use std::borrow::Cow;
use std::io;
use std::path::Path;

use super::builtin;

/// A source of scene files, each named by a path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Files {
    /// The file system: paths are opened as given.
    Disk,
    /// The built-in scenes' files, compiled into the binary so that an installed `crex`
    /// needs no source tree: paths are [`builtin::path`]s, and nothing is read from disk.
    Builtin,
}

impl Files {
    /// The contents of the file at `path`: from disk only a regular file, and at most the
    /// input limit ([`crate::limits`]).
    pub fn read(self, path: &Path) -> io::Result<Cow<'static, [u8]>> {
        match self {
            Files::Disk => Ok(Cow::Owned(crate::limits::read_file(path)?)),
            Files::Builtin => builtin::embedded(path)
                .map(Cow::Borrowed)
                .ok_or_else(not_built_in),
        }
    }

    /// The contents of the file at `path` as text; not UTF-8 is an
    /// [`io::ErrorKind::InvalidData`] error, as for [`std::fs::read_to_string`].
    pub fn read_to_string(self, path: &Path) -> io::Result<Cow<'static, str>> {
        match self {
            Files::Disk => String::from_utf8(crate::limits::read_file(path)?)
                .map(Cow::Owned)
                .map_err(|e| io::Error::new(io::ErrorKind::InvalidData, e)),
            Files::Builtin => {
                let bytes = builtin::embedded(path).ok_or_else(not_built_in)?;
                std::str::from_utf8(bytes)
                    .map(Cow::Borrowed)
                    .map_err(|e| io::Error::new(io::ErrorKind::InvalidData, e))
            }
        }
    }

    /// [`Files::read_to_string`] for a scene loader: a failure is the scene error naming the
    /// file.
    pub fn read_scene_text(self, path: &Path) -> Result<Cow<'static, str>, super::SceneError> {
        self.read_to_string(path)
            .map_err(|source| super::SceneError::Io {
                path: path.to_path_buf(),
                source,
            })
    }

    /// The file `name` that the scene file `from` references (an OBJ, an MTL library),
    /// relative to `from`'s folder. On disk it must lie inside that folder unless the
    /// process allows more ([`crate::limits::Limits::outside_references`]); the message
    /// says why not.
    pub fn reference(self, from: &Path, name: &str) -> Result<std::path::PathBuf, String> {
        let policy = match self {
            Files::Builtin => super::validate::References::Anywhere,
            Files::Disk if crate::limits::current().outside_references => {
                super::validate::References::Anywhere
            }
            Files::Disk => super::validate::References::InsideTheFolder,
        };
        super::validate::reference(from, name, policy)
    }

    /// Whether `path` names a file of this source.
    pub fn is_file(self, path: &Path) -> bool {
        match self {
            Files::Disk => path.is_file(),
            Files::Builtin => builtin::embedded(path).is_some(),
        }
    }
}

fn not_built_in() -> io::Error {
    io::Error::new(
        io::ErrorKind::NotFound,
        "not one of the built-in scenes' files",
    )
}
