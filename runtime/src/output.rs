//! Output files, written all of a command's or none and never through a symlink.
//!
//! Each output is written to a temporary file in its target's folder, created exclusively
//! (`O_CREAT | O_EXCL`, so a symlink or file planted under the name makes the creation fail
//! rather than be followed) under an unpredictable name, and renamed over the target only
//! when every output of the command has been written ([`Outputs::commit`]). The rename
//! replaces a symlink at the target by the file itself. Temporaries still open are removed
//! when the process is interrupted ([`remove_temporaries_on_signal`]) or when an
//! [`Outputs`] is dropped without being committed.
//!
//! Temporary names are short (`.crex-` and 10 random characters, then `.tmp`), so that any
//! target name the file system accepts has a temporary name it accepts too;
//! [`check_target`] compares the target's name with the file system's limit before the work
//! that produces it.

use crate::film::FilmError;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The temporaries that exist now, for the signal handler to remove.
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn live() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    // A panic while the list was held leaves it consistent (every change is one push or
    // one removal), so a poisoned lock is still usable.
    LIVE.lock().unwrap_or_else(|e| e.into_inner())
}

/// What the process was doing, printed if it is interrupted (a farm's tiles in flight).
static DOING: Mutex<Option<String>> = Mutex::new(None);

/// Sets (or clears) the line the signal handler prints on stderr before exiting: what work
/// an interruption cut short.
pub fn say_on_interrupt(line: Option<String>) {
    *DOING.lock().unwrap_or_else(|e| e.into_inner()) = line;
}

/// Installs the SIGINT/SIGTERM (and SIGHUP) handler that removes every temporary file the
/// process has open, prints the line of [`say_on_interrupt`] if one is set, and exits with
/// 130, the shell's code for an interrupted command. Call once, from `main`; a second call
/// is refused by the signal crate and ignored here.
pub fn remove_temporaries_on_signal() {
    let _ = ctrlc::set_handler(|| {
        for path in live().drain(..) {
            let _ = std::fs::remove_file(path);
        }
        if let Some(line) = DOING.lock().unwrap_or_else(|e| e.into_inner()).take() {
            // Not through `std::io::stderr()`: the command's thread may hold its lock for
            // the whole run, and the handler would wait for it for ever.
            if let Ok(mut fd) = File::options().append(true).open("/dev/stderr") {
                let _ = writeln!(fd, "interrupted: {line}; nothing was written");
            }
        }
        std::process::exit(130);
    });
}

/// A temporary file that exists on disk until it is renamed or dropped.
struct Temporary {
    path: Option<tempfile::TempPath>,
}

impl Temporary {
    /// Creates a fresh temporary in `dir`, with the permissions an ordinary new file gets
    /// (0666 less the umask) rather than tempfile's private 0600.
    fn create(dir: &Path) -> std::io::Result<(File, Temporary)> {
        let mut builder = tempfile::Builder::new();
        builder.prefix(".crex-").suffix(".tmp").rand_bytes(10);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            builder.permissions(std::fs::Permissions::from_mode(0o666));
        }
        let (file, path) = builder.tempfile_in(dir)?.into_parts();
        live().push(path.to_path_buf());
        Ok((file, Temporary { path: Some(path) }))
    }

    fn path(&self) -> &Path {
        self.path.as_deref().unwrap_or(Path::new(""))
    }

    /// Renames the temporary to `target` (replacing a file or symlink there).
    fn persist(mut self, target: &Path) -> std::io::Result<()> {
        let path = self.path.take().expect("a temporary is persisted once");
        let name = path.to_path_buf();
        let result = path.persist(target).map_err(|e| {
            // The rename failed: the temporary is removed by the returned TempPath's drop.
            e.error
        });
        forget_live(&name);
        result
    }
}

fn forget_live(path: &Path) {
    let mut live = live();
    if let Some(i) = live.iter().position(|p| p == path) {
        live.swap_remove(i);
    }
}

impl Drop for Temporary {
    fn drop(&mut self) {
        if let Some(path) = self.path.take() {
            let name = path.to_path_buf();
            drop(path);
            forget_live(&name);
        }
    }
}

/// The folder a target is written in (`.` for a bare file name).
fn folder(target: &Path) -> &Path {
    match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// The outputs of one command: staged one by one, committed together.
#[derive(Default)]
pub struct Outputs {
    staged: Vec<(PathBuf, Temporary)>,
}

impl Outputs {
    /// No outputs yet.
    pub fn new() -> Outputs {
        Outputs::default()
    }

    /// Writes the output for `target` into a fresh temporary beside it. `write` gets the
    /// open temporary, buffered; on its failure the temporary is removed and nothing of
    /// this command is committed (dropping `self` removes the others).
    pub fn stage(
        &mut self,
        target: &Path,
        write: impl FnOnce(&mut BufWriter<File>) -> Result<(), String>,
    ) -> Result<(), FilmError> {
        let io = |source| FilmError::Io {
            path: target.to_path_buf(),
            source,
        };
        let (file, temporary) = Temporary::create(folder(target)).map_err(io)?;
        let mut writer = BufWriter::new(file);
        write(&mut writer).map_err(|message| FilmError::Codec {
            path: target.to_path_buf(),
            message,
        })?;
        writer.flush().map_err(io)?;
        self.staged.push((target.to_path_buf(), temporary));
        Ok(())
    }

    /// Renames every staged temporary over its target, in the order staged; returns the
    /// targets. A rename that fails stops the commit and removes the temporaries left.
    pub fn commit(self) -> Result<Vec<PathBuf>, FilmError> {
        let mut written = Vec::with_capacity(self.staged.len());
        for (target, temporary) in self.staged {
            temporary.persist(&target).map_err(|source| FilmError::Io {
                path: target.clone(),
                source,
            })?;
            written.push(target);
        }
        Ok(written)
    }

    /// The temporary files staged so far (for tests).
    pub fn temporaries(&self) -> Vec<PathBuf> {
        self.staged
            .iter()
            .map(|(_, t)| t.path().to_path_buf())
            .collect()
    }
}

/// Writes `path` all or nothing: `write` fills an exclusive temporary beside it, renamed
/// over `path` only if writing succeeded and removed if not.
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> Result<(), String>,
) -> Result<(), FilmError> {
    let mut outputs = Outputs::new();
    outputs.stage(path, write)?;
    outputs.commit().map(drop)
}

/// The longest file name the file system holding `dir` accepts, in bytes (255 where it
/// cannot be asked).
pub fn name_limit(dir: &Path) -> u64 {
    #[cfg(unix)]
    {
        if let Ok(stat) = rustix::fs::statvfs(dir) {
            if stat.f_namemax > 0 {
                return stat.f_namemax;
            }
        }
    }
    let _ = dir;
    255
}

/// Why an output target is refused before any work.
#[derive(Debug)]
pub struct TargetError {
    /// The target.
    pub path: PathBuf,
    /// What is wrong with it.
    pub message: String,
}

impl std::fmt::Display for TargetError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "output `{}` {}", self.path.display(), self.message)
    }
}

impl std::error::Error for TargetError {}

/// Checks, before the work that produces it, that `target` can be written: its name fits
/// the file system's limit, it is not a folder, and a temporary can be created in its
/// folder (one is, exclusively, and removed).
pub fn check_target(target: &Path) -> Result<(), TargetError> {
    let refuse = |message: String| TargetError {
        path: target.to_path_buf(),
        message,
    };
    let dir = folder(target);
    if let Some(name) = target.file_name() {
        let len = name.len() as u64;
        let limit = name_limit(dir);
        if len > limit {
            return Err(refuse(format!(
                "has a file name of {len} bytes; this file system allows at most {limit}"
            )));
        }
    } else {
        return Err(refuse("has no file name".into()));
    }
    if target.is_dir() {
        return Err(refuse("is a directory".into()));
    }
    Temporary::create(dir)
        .map(drop)
        .map_err(|e| refuse(format!("cannot be written: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir()
            .join(format!("crex-output-{}", std::process::id()))
            .join(name);
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn entries(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_failed_output_leaves_none_of_the_command() {
        let d = dir("all-or-none");
        let mut out = Outputs::new();
        out.stage(&d.join("a.txt"), |w| {
            w.write_all(b"a").map_err(|e| e.to_string())
        })
        .unwrap();
        let err = out.stage(&d.join("b.txt"), |_| Err("codec failed".into()));
        assert!(err.is_err());
        drop(out);
        assert_eq!(entries(&d), Vec::<String>::new());
    }

    #[test]
    fn outputs_appear_only_at_commit() {
        let d = dir("commit");
        let mut out = Outputs::new();
        for n in ["a.txt", "b.txt"] {
            out.stage(&d.join(n), |w| {
                w.write_all(n.as_bytes()).map_err(|e| e.to_string())
            })
            .unwrap();
        }
        assert!(!d.join("a.txt").exists() && !d.join("b.txt").exists());
        let temps = out.temporaries();
        assert!(temps.iter().all(|t| {
            let name = t.file_name().unwrap().to_string_lossy().into_owned();
            name.starts_with(".crex-") && name.len() == ".crex-".len() + 10 + ".tmp".len()
        }));
        assert_eq!(out.commit().unwrap().len(), 2);
        assert_eq!(entries(&d), vec!["a.txt", "b.txt"]);
        assert_eq!(std::fs::read(d.join("b.txt")).unwrap(), b"b.txt");
        assert!(temps.iter().all(|t| !live().contains(t)));
    }

    #[cfg(unix)]
    #[test]
    fn a_symlink_at_the_target_is_replaced_not_followed() {
        let d = dir("symlink");
        let victim = d.join("victim");
        std::fs::write(&victim, b"keep").unwrap();
        std::os::unix::fs::symlink(&victim, d.join("out.txt")).unwrap();
        write_atomically(&d.join("out.txt"), |w| {
            w.write_all(b"new").map_err(|e| e.to_string())
        })
        .unwrap();
        assert_eq!(std::fs::read(&victim).unwrap(), b"keep");
        let meta = std::fs::symlink_metadata(d.join("out.txt")).unwrap();
        assert!(meta.file_type().is_file());
    }

    #[test]
    fn a_name_over_the_limit_is_refused_before_the_work() {
        let d = dir("names");
        let limit = name_limit(&d) as usize;
        let long = d.join("x".repeat(limit + 1));
        let err = check_target(&long).unwrap_err();
        assert!(err.message.contains("at most"), "{err}");
        // The longest legal name is accepted and writable: the temporary's name is short.
        let longest = d.join("x".repeat(limit));
        check_target(&longest).unwrap();
        write_atomically(&longest, |w| w.write_all(b"ok").map_err(|e| e.to_string())).unwrap();
        assert_eq!(entries(&d), vec!["x".repeat(limit)]);
    }
}
