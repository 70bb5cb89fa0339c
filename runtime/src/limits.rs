//! The resource limits of every input, in one place: each checked before anything is
//! allocated for the input it bounds, each with an error naming the limit and the flag that
//! raises it (README, "Limits").
//!
//! | limit | default | flag |
//! |---|---|---|
//! | bytes of one input file (scene file, OBJ, MTL, JSON, image, `lint --file`) | 256 MiB | `--max-input-bytes` |
//! | pixels of an image read (importance map, reference, peer, saliency input, texture) | 2²³ (a 3840×2160 image fits) | `--max-image-pixels` |
//! | side of an image read | 16384 | (fixed: the largest image the tracer makes) |
//! | triangles of a scene | 2²⁰ (the 1M-triangle benchmark mesh fits) | `--max-triangles` |
//! | bytes of one `lint --file` line | 1 MiB | `--max-line-bytes` |
//! | worker threads | 4 × the cores | (fixed) |
//!
//! Files are read through [`read_file`]: only regular files are read (a FIFO, a device or a
//! folder is refused before a byte is read), and never more than the limit, whatever the
//! file's size claims.
//!
//! The limits are set once per process by the command line ([`set`]) and read by the
//! loaders ([`current`]); a library user who never sets them gets the defaults.

use std::fmt;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::RwLock;

/// The limits in force.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Bytes of one input file.
    pub input_bytes: u64,
    /// Pixels of one image read.
    pub image_pixels: u64,
    /// Triangles of one scene.
    pub triangles: u64,
    /// Bytes of one line of `lint --file`.
    pub line_bytes: u64,
    /// Whether scene files may reference files outside their folder
    /// (`--allow-outside-references`; see [`crate::scene::validate::reference`]).
    pub outside_references: bool,
}

/// The largest side of an image read: the largest the tracer renders.
pub const MAX_IMAGE_SIDE: u64 = crate::scene::camera::MAX_SIDE as u64;

/// Worker threads per core at most.
pub const THREADS_PER_CORE: usize = 4;

/// The defaults keep a command at these limits under about 600 MB (README, "Limits": the
/// saliency of an image takes about 67 bytes a pixel, a scene about 490 bytes a triangle).
impl Default for Limits {
    fn default() -> Limits {
        Limits {
            input_bytes: 256 << 20,
            image_pixels: 1 << 23,
            triangles: 1 << 20,
            line_bytes: 1 << 20,
            outside_references: false,
        }
    }
}

static CURRENT: RwLock<Option<Limits>> = RwLock::new(None);

/// Sets the limits of this process.
pub fn set(limits: Limits) {
    *CURRENT.write().unwrap_or_else(|e| e.into_inner()) = Some(limits);
}

/// The limits of this process ([`Limits::default`] unless [`set`]).
pub fn current() -> Limits {
    CURRENT
        .read()
        .unwrap_or_else(|e| e.into_inner())
        .unwrap_or_default()
}

/// An input beyond a limit.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Exceeded {
    /// What was measured, e.g. "`map.png` is 100000x100000 = 10000000000 pixels".
    pub what: String,
    /// The limit, e.g. "16777216 pixels".
    pub limit: String,
    /// The flag that raises it, if any.
    pub flag: Option<&'static str>,
}

impl fmt::Display for Exceeded {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}; the limit is {}", self.what, self.limit)?;
        match self.flag {
            Some(flag) => write!(f, " (raise it with {flag})"),
            None => Ok(()),
        }
    }
}

impl std::error::Error for Exceeded {}

/// Refuses an image of `width × height` pixels from `source` beyond the side or pixel limit.
pub fn check_image(source: &Path, width: u64, height: u64) -> Result<(), Exceeded> {
    if width > MAX_IMAGE_SIDE || height > MAX_IMAGE_SIDE {
        return Err(Exceeded {
            what: format!("image `{}` is {width}x{height}", source.display()),
            limit: format!("{MAX_IMAGE_SIDE} pixels a side"),
            flag: None,
        });
    }
    let pixels = width.saturating_mul(height);
    let max = current().image_pixels;
    if pixels > max {
        return Err(Exceeded {
            what: format!(
                "image `{}` is {width}x{height} = {pixels} pixels",
                source.display()
            ),
            limit: format!("{max} pixels"),
            flag: Some("--max-image-pixels"),
        });
    }
    Ok(())
}

/// Refuses a scene of `count` triangles beyond the limit of `limits`.
pub fn check_triangles(count: u64, limits: Limits) -> Result<(), Exceeded> {
    let max = limits.triangles;
    if count > max {
        return Err(Exceeded {
            what: format!("the scene has {count} triangles"),
            limit: format!("{max} triangles"),
            flag: Some("--max-triangles"),
        });
    }
    Ok(())
}

/// The most worker threads this machine allows.
pub fn max_threads() -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    cores.saturating_mul(THREADS_PER_CORE)
}

/// Refuses a thread count above [`max_threads`].
pub fn check_threads(threads: usize) -> Result<(), Exceeded> {
    let max = max_threads();
    if threads > max {
        return Err(Exceeded {
            what: format!("--threads {threads}"),
            limit: format!("{max} ({THREADS_PER_CORE} per core of this machine)"),
            flag: None,
        });
    }
    Ok(())
}

/// Why a file could not be read.
#[derive(Debug)]
pub enum ReadError {
    /// The operating system's error.
    Io(std::io::Error),
    /// Not a regular file (a FIFO, device, socket or folder).
    NotAFile,
    /// Larger than the limit.
    TooLarge(Exceeded),
}

impl fmt::Display for ReadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ReadError::Io(e) => e.fmt(f),
            ReadError::NotAFile => f.write_str("not a regular file (a FIFO, device or folder)"),
            ReadError::TooLarge(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for ReadError {}

impl From<ReadError> for std::io::Error {
    fn from(e: ReadError) -> std::io::Error {
        match e {
            ReadError::Io(e) => e,
            other => std::io::Error::new(std::io::ErrorKind::InvalidInput, other.to_string()),
        }
    }
}

/// Opens `path` for reading if it is a regular file within the input limit; returns it
/// with its length.
pub fn open_file(path: &Path) -> Result<(std::fs::File, u64), ReadError> {
    let file = std::fs::File::open(path).map_err(ReadError::Io)?;
    let meta = file.metadata().map_err(ReadError::Io)?;
    if !meta.is_file() {
        return Err(ReadError::NotAFile);
    }
    let max = current().input_bytes;
    if meta.len() > max {
        return Err(ReadError::TooLarge(too_large(path, Some(meta.len()), max)));
    }
    Ok((file, meta.len()))
}

fn too_large(path: &Path, len: Option<u64>, max: u64) -> Exceeded {
    Exceeded {
        what: match len {
            Some(n) => format!("`{}` has {n} bytes", path.display()),
            None => format!("`{}` has more than {max} bytes", path.display()),
        },
        limit: format!("{max} bytes"),
        flag: Some("--max-input-bytes"),
    }
}

/// The bytes of the regular file `path`, at most the input limit (a file that grows while
/// it is read is cut off there and refused).
pub fn read_file(path: &Path) -> Result<Vec<u8>, ReadError> {
    let (file, len) = open_file(path)?;
    let max = current().input_bytes;
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(max.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(ReadError::Io)?;
    if bytes.len() as u64 > max {
        return Err(ReadError::TooLarge(too_large(path, None, max)));
    }
    Ok(bytes)
}

/// A reader of at most `max` bytes, failing (rather than ending early) past them: for
/// streams such as standard input, whose size is not known in advance.
pub struct Bounded<R> {
    inner: R,
    left: u64,
    source: PathBuf,
    max: u64,
}

impl<R: Read> Bounded<R> {
    /// `inner`, read at most `max` bytes; `source` names it in the error.
    pub fn new(inner: R, max: u64, source: &Path) -> Bounded<R> {
        Bounded {
            inner,
            left: max,
            source: source.to_path_buf(),
            max,
        }
    }
}

impl<R: Read> Read for Bounded<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if self.left == 0 {
            // One byte more would pass the limit: see whether the input has ended.
            let mut probe = [0u8; 1];
            return match self.inner.read(&mut probe)? {
                0 => Ok(0),
                _ => Err(ReadError::TooLarge(too_large(&self.source, None, self.max)).into()),
            };
        }
        let n = buf.len().min(self.left.min(usize::MAX as u64) as usize);
        let got = self.inner.read(&mut buf[..n])?;
        self.left -= got as u64;
        Ok(got)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn images_beyond_the_limits_name_the_limit_and_the_flag() {
        let p = Path::new("m.exr");
        assert!(check_image(p, 3840, 2160).is_ok());
        let e = check_image(p, 4096, 4096).unwrap_err().to_string();
        assert!(
            e.contains("16777216 pixels; the limit is 8388608 pixels"),
            "{e}"
        );
        let e = check_image(p, 100_000, 100_000).unwrap_err();
        assert!(e.to_string().contains("16384 pixels a side"), "{e}");
        let e = check_image(p, 16000, 16000).unwrap_err().to_string();
        assert!(e.contains("256000000 pixels"), "{e}");
        assert!(e.contains("--max-image-pixels"), "{e}");
    }

    #[cfg(unix)]
    #[test]
    fn devices_are_refused_and_streams_are_bounded() {
        assert!(matches!(
            read_file(Path::new("/dev/zero")),
            Err(ReadError::NotAFile)
        ));
        let mut r = Bounded::new(std::io::repeat(0), 1000, Path::new("-"));
        let mut v = Vec::new();
        let e = r.read_to_end(&mut v).unwrap_err();
        assert!(e.to_string().contains("--max-input-bytes"), "{e}");
        assert!(v.len() <= 1000);
        let mut exact = Bounded::new(&[7u8; 1000][..], 1000, Path::new("-"));
        let mut v = Vec::new();
        exact.read_to_end(&mut v).unwrap();
        assert_eq!(v.len(), 1000);
    }
}
