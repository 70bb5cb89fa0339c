//! What a bench measures: a plain description (no command-line parser), and every refusal
//! that can be made before a scene is loaded.

use super::BenchError;
use super::levels::{Level, MAX_BUDGET_SECONDS, MAX_SPP};
use crate::importance::{Source, Viewing};
use crate::scene::MAX_DEPTH;
use crate::scene::file::{MAX_PIXELS, MAX_SIDE};
use std::path::{Path, PathBuf};

/// Repeats above this are refused (a typo, not a request).
pub const MAX_REPEAT: usize = 1000;

/// The importance map of the `{ }` masks: the source as given, and parsed.
#[derive(Clone, Debug, PartialEq)]
pub struct Importance {
    /// The source as the user wrote it, for the records (e.g. `saliency`, `file:map.png`).
    pub text: String,
    /// The parsed source.
    pub source: Source,
}

/// What the rows are compared with.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ReferenceChoice {
    /// The scene's shipped Mitsuba reference (`ref.exr` and `ref_var.exr` in its folder),
    /// box-filtered to the bench's size when that divides it.
    Shipped,
    /// A linear RGB EXR of the bench's size; its variance from `STEM_var.exr` beside it, if
    /// there is one.
    File(PathBuf),
    /// Our own render of the gold crex (else `(DGSTRM)*`) with this many samples per pixel,
    /// in two halves (so that its noise is known), cached under a hash of its inputs.
    Render {
        /// Samples per pixel, at least 2.
        spp: u32,
    },
}

/// A bench, described. [`BenchSpec::new`] gives the defaults of `crex bench`.
#[derive(Clone, Debug)]
pub struct BenchSpec {
    /// Scene arguments: built-in names, `.toml` or `.json` scene files, or folders.
    pub scenes: Vec<String>,
    /// The baseline crex: the first rows, and the speed-ups' numerator. Without it the first
    /// of `crexes` is the baseline.
    pub gold: Option<crex::Checked>,
    /// The crexes to measure.
    pub crexes: Vec<crex::Checked>,
    /// The levels, all sample counts or all time budgets.
    pub levels: Vec<Level>,
    /// Image size instead of each scene's own.
    pub size: Option<(u32, u32)>,
    /// Maximum path segments instead of each scene's own.
    pub max_depth: Option<u32>,
    /// Seed of the measured renders.
    pub seed: u64,
    /// Worker threads (`None`: all cores).
    pub threads: Option<usize>,
    /// Renders per configuration and level; the median times are reported.
    pub repeat: usize,
    /// What the rows are compared with.
    pub reference: ReferenceChoice,
    /// Where [`ReferenceChoice::Render`] references are cached (`None`: `out/cache`).
    pub cache: Option<PathBuf>,
    /// The importance map of the `{ }` masks (`None`: importance 1 everywhere).
    pub importance: Option<Importance>,
    /// The viewing conditions of task maps.
    pub viewing: Viewing,
    /// ꟻLIP's pixels per degree of visual angle; `None` derives them from `viewing` and each
    /// scene's image width ([`Viewing::pixels_per_degree`]).
    pub flip_ppd: Option<f32>,
    /// Report each crex's time to this RMSE.
    pub target_rmse: Option<f64>,
    /// Peer renderers' images, `NAME=DIR` each (see [`super::peer`]).
    pub peers: Vec<String>,
    /// Also write the gold-against-selective Markdown table here.
    pub table: Option<PathBuf>,
    /// Render the stress variants instead (see [`super::stress`]).
    pub stress: bool,
    /// Measure the rays-per-pixel renderers instead of levels (see [`super::rays`]).
    pub rays: Option<super::rays::RaysSpec>,
    /// The output folder (created if missing).
    pub out: PathBuf,
    /// The command that ran, shell-quoted, for the records.
    pub command: String,
}

impl BenchSpec {
    /// The defaults of `crex bench` writing to `out`: cbox, levels 1, 4, 16 and 64 spp, 3
    /// repeats, the shipped reference, no crex yet.
    pub fn new(out: impl Into<PathBuf>) -> BenchSpec {
        BenchSpec {
            scenes: vec!["cbox".into()],
            gold: None,
            crexes: Vec::new(),
            levels: [1, 4, 16, 64].map(Level::Spp).to_vec(),
            size: None,
            max_depth: None,
            seed: 0,
            threads: None,
            repeat: 3,
            reference: ReferenceChoice::Shipped,
            cache: None,
            importance: None,
            viewing: Viewing::default(),
            flip_ppd: None,
            target_rmse: None,
            peers: Vec::new(),
            table: None,
            stress: false,
            rays: None,
            out: out.into(),
            command: String::new(),
        }
    }

    /// Where [`ReferenceChoice::Render`] references are cached.
    pub fn cache_dir(&self) -> PathBuf {
        self.cache.clone().unwrap_or_else(|| self.out.join("cache"))
    }

    /// Every refusal that needs no scene: values out of range, no crex or a crex twice, and
    /// output paths that cannot be written. Creates nothing.
    pub fn validate(&self) -> Result<(), BenchError> {
        let fail = |m: String| Err(BenchError(m));
        self.validate_levels()?;
        if self.repeat == 0 || self.repeat > MAX_REPEAT {
            return fail(format!(
                "--repeat {}: must be 1 to {MAX_REPEAT}",
                self.repeat
            ));
        }
        if let Some(d) = self.max_depth {
            if d == 0 || d > MAX_DEPTH {
                return fail(format!("--max-depth {d}: must be 1 to {MAX_DEPTH}"));
            }
        }
        if let Some(n) = self.threads {
            if let Err(e) = crate::limits::check_threads(n) {
                return fail(e.to_string());
            }
        }
        if self.threads == Some(0) {
            return fail("--threads 0: need at least one thread".into());
        }
        if let Some((w, h)) = self.size {
            if w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE {
                return fail(format!(
                    "--size {w}x{h}: each side must be 1 to {MAX_SIDE} pixels"
                ));
            }
            if u64::from(w) * u64::from(h) > MAX_PIXELS {
                return fail(format!(
                    "--size {w}x{h}: {} pixels is above the limit of {MAX_PIXELS}",
                    u64::from(w) * u64::from(h)
                ));
            }
        }
        if let Some(ppd) = self.flip_ppd {
            if !(ppd.is_finite() && ppd > 0.0) {
                return fail(format!("--flip-ppd {ppd}: must be a positive number"));
            }
        }
        if let Some(x) = self.target_rmse {
            if !(x.is_finite() && x > 0.0) {
                return fail(format!("--target-rmse {x}: must be a positive number"));
            }
        }
        if let ReferenceChoice::Render { spp } = self.reference {
            if !(2..=MAX_SPP).contains(&spp) {
                return fail(format!(
                    "--reference-spp {spp}: must be 2 to {MAX_SPP} (it is rendered in two halves)"
                ));
            }
        }
        if self.scenes.is_empty() {
            return fail("give a --scene".into());
        }
        let one_scene =
            matches!(self.reference, ReferenceChoice::File(_)) || !self.peers.is_empty();
        if self.scenes.len() > 1 && one_scene {
            return fail(
                "--reference and --peer describe one scene: give exactly one --scene with them"
                    .into(),
            );
        }
        if self.crexes.is_empty() && self.gold.is_none() {
            return fail("give at least one --crex (or a --gold) to measure".into());
        }
        let configs = super::configs(self);
        for (i, c) in configs.iter().enumerate() {
            if configs[..i].iter().any(|d| d.label == c.label) {
                return fail(format!("crex `{}` is given twice", c.label));
            }
        }
        self.viewing
            .validate()
            .map_err(|e| BenchError(format!("task maps: {e}")))?;
        check_out_dir(&self.out)?;
        if let Some(t) = &self.table {
            if t.is_dir() {
                return fail(format!("--table `{}` is a folder", t.display()));
            }
            if let Some(parent) = t.parent().filter(|p| !p.as_os_str().is_empty()) {
                check_out_dir(parent)?;
            }
        }
        Ok(())
    }

    fn validate_levels(&self) -> Result<(), BenchError> {
        let Some(first) = self.levels.first() else {
            return Err(BenchError("--spp-list: empty list".into()));
        };
        for level in &self.levels {
            match *level {
                Level::Spp(n) if !(1..=MAX_SPP).contains(&n) => {
                    return Err(BenchError(format!(
                        "--spp-list: {n} is not a sample count from 1 to {MAX_SPP}"
                    )));
                }
                Level::Seconds(s) if !(s.is_finite() && s > 0.0 && s <= MAX_BUDGET_SECONDS) => {
                    return Err(BenchError(format!(
                        "--time-list: {s} is not a number of seconds above 0 and at most {MAX_BUDGET_SECONDS}"
                    )));
                }
                _ => {}
            }
            if std::mem::discriminant(level) != std::mem::discriminant(first) {
                return Err(BenchError(
                    "the levels are all sample counts (--spp-list) or all time budgets (--time-list)"
                        .into(),
                ));
            }
        }
        // Each level once, cheapest first: a repeated level is the same render twice, and
        // the speed-ups and plots read the levels in order.
        for pair in self.levels.windows(2) {
            let (flag, a, b, increasing) = match (pair[0], pair[1]) {
                (Level::Spp(a), Level::Spp(b)) => {
                    ("--spp-list", a.to_string(), b.to_string(), a < b)
                }
                (Level::Seconds(a), Level::Seconds(b)) => {
                    ("--time-list", a.to_string(), b.to_string(), a < b)
                }
                _ => unreachable!("the levels are of one kind, checked above"),
            };
            if !increasing {
                return Err(BenchError(format!(
                    "{flag}: {b} comes after {a}; give each level once, in increasing order"
                )));
            }
        }
        Ok(())
    }

    /// ꟻLIP's pixels per degree for an image `width` pixels wide: as given, or from the
    /// viewing conditions.
    pub fn flip_ppd_for(&self, width: u32) -> f32 {
        self.flip_ppd
            .unwrap_or_else(|| self.viewing.pixels_per_degree(width) as f32)
    }

    /// Whether the levels are time budgets.
    pub fn time_mode(&self) -> bool {
        matches!(self.levels.first(), Some(Level::Seconds(_)))
    }
}

/// Fails unless `dir` can be created and written, without creating anything: probes `dir`
/// if it exists, else its nearest existing ancestor.
pub fn check_out_dir(dir: &Path) -> Result<(), BenchError> {
    if dir.exists() && !dir.is_dir() {
        return Err(BenchError(format!(
            "--out `{}` is not a folder",
            dir.display()
        )));
    }
    let mut probe_in = dir;
    while !probe_in.exists() {
        match probe_in.parent() {
            Some(p) if !p.as_os_str().is_empty() => probe_in = p,
            _ => {
                probe_in = Path::new(".");
                break;
            }
        }
    }
    // An exclusive temporary of unpredictable name, removed at once: a planted symlink is
    // never followed.
    tempfile::Builder::new()
        .prefix(".crex-")
        .tempfile_in(probe_in)
        .map(drop)
        .map_err(|e| BenchError(format!("--out `{}` cannot be written: {e}", dir.display())))?;
    Ok(())
}

/// One argument quoted for a POSIX shell: as it is when it has no character the shell
/// treats specially, else in single quotes.
pub fn shell_quote(arg: &str) -> String {
    if !arg.is_empty()
        && arg
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=,:".contains(c))
    {
        arg.to_string()
    } else {
        format!("'{}'", arg.replace('\'', "'\\''"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn out_of_range_values_are_refused_with_the_flag_that_sets_them() {
        let dir = super::super::test_dir("spec");
        let ok = super::super::test_spec(&dir.join("out"));
        assert_eq!(ok.validate(), Ok(()));
        std::fs::write(dir.join("a-file"), b"x").unwrap();
        let cases: Vec<(BenchSpec, &str)> = vec![
            (
                BenchSpec {
                    repeat: 0,
                    ..ok.clone()
                },
                "--repeat 0",
            ),
            (
                BenchSpec {
                    levels: vec![],
                    ..ok.clone()
                },
                "empty list",
            ),
            (
                BenchSpec {
                    levels: vec![Level::Spp(0)],
                    ..ok.clone()
                },
                "--spp-list",
            ),
            (
                BenchSpec {
                    levels: vec![Level::Spp(1), Level::Seconds(1.0)],
                    ..ok.clone()
                },
                "all sample counts",
            ),
            (
                BenchSpec {
                    levels: vec![Level::Seconds(f64::NAN)],
                    ..ok.clone()
                },
                "--time-list",
            ),
            (
                BenchSpec {
                    levels: vec![Level::Spp(4), Level::Spp(1)],
                    ..ok.clone()
                },
                "--spp-list: 1 comes after 4",
            ),
            (
                BenchSpec {
                    levels: vec![Level::Spp(1), Level::Spp(4), Level::Spp(4)],
                    ..ok.clone()
                },
                "--spp-list: 4 comes after 4",
            ),
            (
                BenchSpec {
                    levels: vec![Level::Seconds(2.0), Level::Seconds(0.5)],
                    ..ok.clone()
                },
                "--time-list: 0.5 comes after 2",
            ),
            (
                BenchSpec {
                    max_depth: Some(0),
                    ..ok.clone()
                },
                "--max-depth 0",
            ),
            (
                BenchSpec {
                    threads: Some(0),
                    ..ok.clone()
                },
                "--threads 0",
            ),
            (
                BenchSpec {
                    size: Some((0, 4)),
                    ..ok.clone()
                },
                "--size 0x4",
            ),
            (
                BenchSpec {
                    flip_ppd: Some(-1.0),
                    ..ok.clone()
                },
                "--flip-ppd",
            ),
            (
                BenchSpec {
                    target_rmse: Some(0.0),
                    ..ok.clone()
                },
                "--target-rmse",
            ),
            (
                BenchSpec {
                    reference: ReferenceChoice::Render { spp: 1 },
                    ..ok.clone()
                },
                "--reference-spp 1",
            ),
            (
                BenchSpec {
                    scenes: vec![],
                    ..ok.clone()
                },
                "--scene",
            ),
            (
                BenchSpec {
                    scenes: vec!["cbox".into(), "corridor".into()],
                    peers: vec!["p=dir".into()],
                    ..ok.clone()
                },
                "exactly one --scene",
            ),
            (
                BenchSpec {
                    crexes: vec![],
                    ..ok.clone()
                },
                "at least one --crex",
            ),
            (
                BenchSpec {
                    gold: Some(crex::check_str("(DGSTRM) *").unwrap()),
                    ..ok.clone()
                },
                "given twice",
            ),
            (
                BenchSpec {
                    out: dir.join("a-file").join("out"),
                    ..ok.clone()
                },
                "cannot be written",
            ),
            (
                BenchSpec {
                    out: dir.join("a-file"),
                    ..ok.clone()
                },
                "is not a folder",
            ),
        ];
        for (spec, needle) in cases {
            let e = spec.validate().expect_err(needle);
            assert!(e.0.contains(needle), "`{e}` lacks `{needle}`");
        }
        assert!(
            !dir.join("out").exists(),
            "validation created the output folder"
        );
    }

    #[test]
    fn arguments_are_quoted_only_when_the_shell_would_read_them_otherwise() {
        assert_eq!(shell_quote("--spp-list"), "--spp-list");
        assert_eq!(shell_quote("1,4"), "1,4");
        assert_eq!(shell_quote("(DGSTRM)*"), "'(DGSTRM)*'");
        assert_eq!(shell_quote("it's"), "'it'\\''s'");
        assert_eq!(shell_quote(""), "''");
    }
}
