//! The reference a bench compares with, and its own noise.
//!
//! Three kinds: an EXR given with `--reference` (variance from `STEM_var.exr` beside it, if
//! there is one); the scene's shipped Mitsuba reference (`ref.exr` + `ref_var.exr` in its
//! folder: the default), reduced by box filtering when the bench renders at an integer
//! fraction of its size; or a render of our own with `--reference-spp N`, made of two
//! independent halves so that its noise can be estimated, and cached under a hash of
//! everything that determines it.
//!
//! The noise matters because no image can get closer to a noisy reference than the
//! reference's own variance: mean(ref_var) is the floor under every MSE, and MSE − that floor
//! is the noise-corrected MSE reported next to it.

use super::{Args, Config, FULL_CREX, Role};
use crate::UsageError;
use crex_runtime::ScenePlan;
use crex_runtime::film::Image;
use crex_runtime::importance::Source;
use crex_runtime::metrics::{box_downsample, box_downsample_variance};
use crex_runtime::render::{RenderOptions, SampleBudget, render};
use crex_runtime::scene::file::ObjectTags;
use crex_runtime::scene::{Files, Scene};
use std::path::{Path, PathBuf};

/// Our own references use the bench seed plus this, so that their noise is independent of
/// the measured renders' (same seed, same samples would correlate them).
pub const REFERENCE_SEED_OFFSET: u64 = 0x9E37_79B9_7F4A_7C15;

/// What the reference will be, decided (and checked) before any rendering.
pub enum Plan {
    File {
        path: PathBuf,
        image: Image,
        variance: Option<(PathBuf, Image)>,
        spp: Option<u32>,
        kind: &'static str,
        downsampled_from: Option<(usize, usize)>,
    },
    Render {
        crex: crex::Checked,
        spp: u32,
        scene_arg: String,
    },
}

/// A reference ready to compare with.
pub struct Loaded {
    pub scene: String,
    /// `file`, `shipped` (the scene's Mitsuba reference) or `render`.
    pub kind: &'static str,
    pub path: Option<PathBuf>,
    pub image: Image,
    /// Per-pixel variance of the reference's mean, if known.
    pub variance: Option<Image>,
    pub spp: Option<u32>,
    /// The crex of a `render` reference.
    pub crex: Option<String>,
    /// A `render` reference came from the cache.
    pub cached: Option<bool>,
    pub downsampled_from: Option<(usize, usize)>,
}

impl Loaded {
    /// mean(variance): the expected MSE of a perfect image against this reference.
    pub fn noise_mse(&self) -> Option<f64> {
        self.variance.as_ref().map(Image::mean)
    }

    pub fn describe(&self) -> String {
        let what = match (self.kind, &self.path) {
            ("render", _) => format!(
                "our render of {} at {} spp{}",
                self.crex.as_deref().unwrap_or("?"),
                self.spp.unwrap_or(0),
                if self.cached == Some(true) {
                    " (cached)"
                } else {
                    ""
                }
            ),
            (kind, Some(p)) => format!(
                "{}{} `{}`{}",
                if kind == "shipped" {
                    "the scene's Mitsuba reference "
                } else {
                    ""
                },
                self.spp.map(|s| format!("({s} spp)")).unwrap_or_default(),
                p.display(),
                self.downsampled_from
                    .map(|(w, h)| format!(", box-filtered from {w}x{h}"))
                    .unwrap_or_default()
            ),
            (_, None) => "a reference".into(),
        };
        match self.noise_mse() {
            Some(n) => format!(
                "{}: {what}; its noise floor is MSE {n:.3e} (RMSE {:.3e}): errors near it are the reference's noise, not bias",
                self.scene,
                n.sqrt()
            ),
            None => format!(
                "{}: {what}; its noise is unknown (no variance image), so a floor in the errors may be the reference's",
                self.scene
            ),
        }
    }
}

pub(super) fn read_rgb_exr(path: &Path, what: &str) -> Result<Image, UsageError> {
    let channels = Image::exr_channels(path)
        .map_err(|e| UsageError(format!("{what} `{}`: {e}", path.display())))?;
    if !["R", "G", "B"]
        .iter()
        .all(|c| channels.iter().any(|n| n == c))
    {
        return Err(UsageError(format!(
            "{what} `{}` has channels [{}]; need linear R, G, B (A optional)",
            path.display(),
            channels.join(", ")
        )));
    }
    Image::read_exr(path).map_err(|e| UsageError(format!("{what}: {e}")))
}

/// `STEM_var.exr` beside `STEM.exr`.
fn variance_path(path: &Path) -> PathBuf {
    let stem = path.file_stem().unwrap_or_default().to_string_lossy();
    path.with_file_name(format!("{stem}_var.exr"))
}

/// The folder with a shipped `ref.exr` for a scene argument: a built-in's folder, the folder
/// itself, or the folder of a scene file.
fn shipped_dir(name: &str) -> Option<(Files, PathBuf)> {
    let (files, dir) = if crex_runtime::scene::builtin::NAMES.contains(&name) {
        (Files::Builtin, crex_runtime::scene::builtin::dir(name))
    } else {
        let p = Path::new(name);
        if p.is_dir() {
            (Files::Disk, p.to_path_buf())
        } else {
            (Files::Disk, p.parent()?.to_path_buf())
        }
    };
    files.is_file(&dir.join("ref.exr")).then_some((files, dir))
}

impl Plan {
    /// Decides the reference of scene `name` and checks it against the render's size.
    pub fn new(
        args: &Args,
        name: &str,
        scene: &Scene,
        options: &RenderOptions,
        configs: &[Config],
    ) -> Result<Plan, UsageError> {
        let (w, h) = options.image_size(scene);
        let (w, h) = (w as usize, h as usize);
        if let Some(spp) = args.reference_spp {
            let crex = configs
                .iter()
                .find(|c| c.role == Role::Gold)
                .map(|c| c.checked.clone())
                .unwrap_or_else(|| crex::check_str(FULL_CREX).expect("the full crex is valid"));
            return Ok(Plan::Render {
                crex,
                spp,
                scene_arg: name.to_string(),
            });
        }
        if let Some(path) = &args.reference {
            let image = read_rgb_exr(path, "--reference")?;
            if (image.width, image.height) != (w, h) {
                return Err(UsageError(format!(
                    "--reference `{}` is {}x{} but the render is {w}x{h} (give --size {}x{})",
                    path.display(),
                    image.width,
                    image.height,
                    image.width,
                    image.height
                )));
            }
            let vpath = variance_path(path);
            let variance = if vpath.is_file() {
                let v = read_rgb_exr(&vpath, "reference variance")?;
                if (v.width, v.height) != (w, h) {
                    return Err(UsageError(format!(
                        "reference variance `{}` is {}x{}, not {w}x{h}",
                        vpath.display(),
                        v.width,
                        v.height
                    )));
                }
                Some((vpath, v))
            } else {
                None
            };
            return Ok(Plan::File {
                path: path.clone(),
                image,
                variance,
                spp: None,
                kind: "file",
                downsampled_from: None,
            });
        }
        let (files, dir) = shipped_dir(name).ok_or_else(|| {
            UsageError(format!(
                "scene `{name}` ships no reference: give --reference REF.exr or --reference-spp N"
            ))
        })?;
        let loaded = crex_runtime::reference::Reference::load_from(files, &dir)
            .map_err(|e| UsageError(format!("the reference of `{name}`: {e}")))?;
        let (rw, rh) = (loaded.image.width, loaded.image.height);
        let (image, variance, downsampled_from) = if (rw, rh) == (w, h) {
            (loaded.image, loaded.variance, None)
        } else {
            match (
                box_downsample(&loaded.image, w, h),
                box_downsample_variance(&loaded.variance, w, h),
            ) {
                (Some(i), Some(v)) => (i, v, Some((rw, rh))),
                _ => {
                    return Err(UsageError(format!(
                        "the reference of `{name}` is {rw}x{rh}; a {w}x{h} render can only be \
                         compared with it at a size that divides it (e.g. --size {}x{}), or give \
                         --reference-spp N",
                        rw / 8,
                        rh / 8
                    )));
                }
            }
        };
        Ok(Plan::File {
            path: dir.join("ref.exr"),
            image,
            variance: Some((dir.join("ref_var.exr"), variance)),
            spp: loaded.spp,
            kind: "shipped",
            downsampled_from,
        })
    }

    /// The reference itself: loaded, or rendered (or found in the cache).
    pub fn resolve(
        self,
        args: &Args,
        scene: &Scene,
        tags: &ObjectTags,
        source: &Option<Source>,
        options: &RenderOptions,
        stderr: &mut dyn std::io::Write,
    ) -> Result<Loaded, UsageError> {
        match self {
            Plan::File {
                path,
                image,
                variance,
                spp,
                kind,
                downsampled_from,
            } => Ok(Loaded {
                scene: scene.name.clone(),
                kind,
                path: Some(path),
                image,
                variance: variance.map(|(_, v)| v),
                spp,
                crex: None,
                cached: None,
                downsampled_from,
            }),
            Plan::Render {
                crex,
                spp,
                scene_arg,
            } => render_cached(
                args, &scene_arg, scene, tags, source, options, &crex, spp, stderr,
            ),
        }
    }
}

/// FNV-1a, 64 bits: a hash that is the same on every platform and Rust version, so that a
/// cache made by one build is found by the next.
pub fn fnv1a(parts: &[&[u8]]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for part in parts {
        // Length-prefixed, so that ("ab", "c") and ("a", "bc") differ.
        for b in (part.len() as u64).to_le_bytes().iter().chain(part.iter()) {
            h ^= u64::from(*b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

/// The bytes that determine a scene argument's content: the file's (or the folder's scene
/// files') bytes, or the name of a built-in (whose files ship with this build).
fn scene_bytes(name: &str) -> Vec<u8> {
    let p = Path::new(name);
    let mut bytes = name.as_bytes().to_vec();
    let files: Vec<PathBuf> = if p.is_file() {
        vec![p.to_path_buf()]
    } else if p.is_dir() {
        let mut v: Vec<PathBuf> = std::fs::read_dir(p)
            .map(|d| {
                d.filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|f| {
                        f.extension()
                            .and_then(|e| e.to_str())
                            .is_some_and(|e| ["json", "toml", "obj", "mtl"].contains(&e))
                    })
                    .collect()
            })
            .unwrap_or_default();
        v.sort();
        v
    } else {
        Vec::new()
    };
    for f in files {
        bytes.extend(std::fs::read(&f).unwrap_or_default());
    }
    bytes
}

#[allow(clippy::too_many_arguments)]
fn render_cached(
    args: &Args,
    scene_arg: &str,
    scene: &Scene,
    tags: &ObjectTags,
    source: &Option<Source>,
    options: &RenderOptions,
    crex: &crex::Checked,
    spp: u32,
    stderr: &mut dyn std::io::Write,
) -> Result<Loaded, UsageError> {
    let canonical = crex.canonical();
    let masked = canonical.contains('{');
    let (w, h) = options.image_size(scene);
    let seed = args.seed.wrapping_add(REFERENCE_SEED_OFFSET);
    let importance = if masked {
        args.importance.importance.clone().unwrap_or_default()
    } else {
        String::new()
    };
    let key = fnv1a(&[
        b"crex-bench-reference-v1",
        &scene_bytes(scene_arg),
        canonical.as_bytes(),
        &w.to_le_bytes(),
        &h.to_le_bytes(),
        &options.max_depth(scene).to_le_bytes(),
        &seed.to_le_bytes(),
        &spp.to_le_bytes(),
        importance.as_bytes(),
    ]);
    let dir = args.cache.clone().unwrap_or_else(|| args.out.join("cache"));
    let stem = format!("ref-{key:016x}");
    let path = dir.join(format!("{stem}.exr"));
    let vpath = dir.join(format!("{stem}_var.exr"));
    let scene_name = scene.name.clone();
    let loaded = |image, variance, cached| Loaded {
        scene: scene_name.clone(),
        kind: "render",
        path: Some(path.clone()),
        image,
        variance: Some(variance),
        spp: Some(spp),
        crex: Some(canonical.clone()),
        cached: Some(cached),
        downsampled_from: None,
    };
    if let (Ok(image), Ok(variance)) = (Image::read_exr(&path), Image::read_exr(&vpath)) {
        if (image.width, image.height) == (w as usize, h as usize) {
            return Ok(loaded(image, variance, true));
        }
    }
    std::fs::create_dir_all(&dir)
        .map_err(|e| UsageError(format!("cache `{}`: {e}", dir.display())))?;
    let plan = ScenePlan::bind(scene, crex);
    let map = args
        .importance
        .evaluate(source.as_ref(), scene, &plan, tags, options, stderr)?
        .map(|e| e.map);
    let options = RenderOptions {
        seed,
        ..options.clone()
    };
    let half = spp / 2;
    let imp = map.as_ref();
    let fail = |e: crex_runtime::RenderError| UsageError(format!("reference render: {e}"));
    let all = SampleBudget::Uniform(spp);
    let a = render(scene, &plan, imp, &all, 0..half, &options).map_err(fail)?;
    let b = render(scene, &plan, imp, &all, half..spp, &options).map_err(fail)?;
    let (wa, wb) = (f64::from(half), f64::from(spp - half));
    let mut image = Image::new(w as usize, h as usize);
    let mut variance = Image::new(w as usize, h as usize);
    for i in 0..image.pixels.len() {
        for c in 0..3 {
            let (x, y) = (
                f64::from(a.image.pixels[i][c]),
                f64::from(b.image.pixels[i][c]),
            );
            image.pixels[i][c] = ((x * wa + y * wb) / (wa + wb)) as f32;
            // Two independent estimates of one mean: the variance of their average is
            // (x − y)² / 4 in expectation (exact for equal halves; an odd spp is close).
            variance.pixels[i][c] = ((x - y) * (x - y) / 4.0) as f32;
        }
    }
    if !image.all_finite() {
        return Err(UsageError(
            "the reference render produced non-finite pixels".into(),
        ));
    }
    image
        .write_exr(&path)
        .and_then(|()| variance.write_exr(&vpath))
        .map_err(|e| UsageError(format!("cache: {e}")))?;
    Ok(loaded(image, variance, false))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_is_stable_and_length_prefixed() {
        assert_eq!(fnv1a(&[]), 0xcbf2_9ce4_8422_2325);
        assert_ne!(fnv1a(&[b"ab", b"c"]), fnv1a(&[b"a", b"bc"]));
        assert_eq!(fnv1a(&[b"x"]), fnv1a(&[b"x"]));
    }
}
