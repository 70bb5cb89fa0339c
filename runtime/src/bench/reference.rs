//! The reference a bench compares with, and its own noise.
//!
//! Three kinds: an EXR given as [`ReferenceChoice::File`] (variance from `STEM_var.exr`
//! beside it, if there is one); the scene's shipped Mitsuba reference (`ref.exr` +
//! `ref_var.exr` in its folder: the default), reduced by box filtering when the bench renders
//! at an integer fraction of its size; or a render of our own ([`ReferenceChoice::Render`]),
//! made of two halves of independent seeds so that its noise can be estimated
//! ([`render_reference`]), and cached under a hash of everything that determines it
//! ([`CacheKey`]).
//!
//! The noise matters because no image can get closer to a noisy reference than the
//! reference's own variance: mean(ref_var) is the floor under every MSE, and MSE − that floor
//! is the noise-corrected MSE reported next to it.

use super::results::{ReferenceInfo, ReferenceKind};
use super::{BenchError, BenchSpec, Config, Event, ReferenceChoice, Role};
use crate::ScenePlan;
use crate::film::Image;
use crate::importance::{Source, Viewing};
use crate::metrics::{box_downsample, box_downsample_variance};
use crate::render::{RENDERER_VERSION, RenderOptions, SampleBudget, render};
use crate::sampling::Sampler;
use crate::scene::file::ObjectTags;
use crate::scene::{Files, Scene};
use crate::scene_plan::FULL_CREX;
use std::path::{Path, PathBuf};

/// Our own references use the bench seed plus this, so that their noise is independent of
/// the measured renders' (same seed, same samples would correlate them).
pub const REFERENCE_SEED_OFFSET: u64 = 0x9E37_79B9_7F4A_7C15;

/// What the reference will be, decided (and checked) before any rendering.
pub enum Plan {
    /// An image read already.
    File {
        /// Where it was read from.
        path: PathBuf,
        /// The image at the bench's size.
        image: Image,
        /// Its variance, if known.
        variance: Option<Image>,
        /// Its samples per pixel, if known.
        spp: Option<u32>,
        /// A file given, or the scene's shipped reference.
        kind: ReferenceKind,
        /// The size it was box-filtered from.
        downsampled_from: Option<(usize, usize)>,
    },
    /// Our own render, to be made (or found in the cache).
    Render {
        /// The crex it renders.
        crex: crex::Checked,
        /// Its samples per pixel.
        spp: u32,
        /// The scene argument, whose files' bytes are part of the cache key.
        scene_arg: String,
    },
}

/// A reference ready to compare with.
pub struct Loaded {
    /// What it is, for the records.
    pub info: ReferenceInfo,
    /// The image.
    pub image: Image,
    /// Per-pixel variance of the reference's mean, if known.
    pub variance: Option<Image>,
}

/// A linear RGB EXR (R, G and B channels at least), refused otherwise.
pub fn read_rgb_exr(path: &Path, what: &str) -> Result<Image, BenchError> {
    let channels = Image::exr_channels(path)
        .map_err(|e| BenchError(format!("{what} `{}`: {e}", path.display())))?;
    if !["R", "G", "B"]
        .iter()
        .all(|c| channels.iter().any(|n| n == c))
    {
        return Err(BenchError(format!(
            "{what} `{}` has channels [{}]; need linear R, G, B (A optional)",
            path.display(),
            channels.join(", ")
        )));
    }
    let image = Image::read_exr(path).map_err(|e| BenchError(format!("{what}: {e}")))?;
    refuse_non_finite(&image, path, what)?;
    Ok(image)
}

/// Refuses an image to compare against that holds a NaN or an infinity: every metric of it
/// would be NaN, and a table of empty metrics says nothing.
pub fn refuse_non_finite(image: &Image, path: &Path, what: &str) -> Result<(), BenchError> {
    match image
        .pixels
        .iter()
        .enumerate()
        .find_map(|(i, p)| p.iter().find(|v| !v.is_finite()).map(|v| (i, *v)))
    {
        None => Ok(()),
        Some((i, v)) => Err(BenchError(format!(
            "{what} `{}`: pixel ({}, {}) is {v}; a reference or peer image must be finite",
            path.display(),
            i % image.width.max(1),
            i / image.width.max(1)
        ))),
    }
}

/// `STEM_var.exr` beside `STEM.exr`.
fn variance_path(path: &Path) -> PathBuf {
    let stem = path.file_stem().unwrap_or_default().to_string_lossy();
    path.with_file_name(format!("{stem}_var.exr"))
}

/// The folder with a shipped `ref.exr` for a scene argument: a built-in's folder, the folder
/// itself, the folder of a scene file, or `ref-STEM/` beside a scene file `STEM.xml` (the
/// layout `bench/mitsuba_render.py --reference` writes).
fn shipped_dir(name: &str) -> Option<(Files, PathBuf)> {
    if crate::scene::builtin::NAMES.contains(&name) {
        let dir = crate::scene::builtin::dir(name);
        return Files::Builtin
            .is_file(&dir.join("ref.exr"))
            .then_some((Files::Builtin, dir));
    }
    let p = Path::new(name);
    let candidates = if p.is_dir() {
        vec![p.to_path_buf()]
    } else {
        let parent = p.parent()?;
        let stem = p.file_stem()?.to_string_lossy();
        vec![parent.to_path_buf(), parent.join(format!("ref-{stem}"))]
    };
    candidates
        .into_iter()
        .find(|dir| Files::Disk.is_file(&dir.join("ref.exr")))
        .map(|dir| (Files::Disk, dir))
}

impl Plan {
    /// Decides the reference of scene argument `name` and checks it against the render's
    /// size.
    pub fn new(
        spec: &BenchSpec,
        name: &str,
        scene: &Scene,
        options: &RenderOptions,
        configs: &[Config],
    ) -> Result<Plan, BenchError> {
        let (w, h) = options.image_size(scene);
        let (w, h) = (w as usize, h as usize);
        match &spec.reference {
            ReferenceChoice::Render { spp } => {
                let crex = configs
                    .iter()
                    .find(|c| c.role == Role::Gold)
                    .map(|c| c.checked.clone())
                    .unwrap_or_else(|| crex::check_str(FULL_CREX).expect("the full crex is valid"));
                Ok(Plan::Render {
                    crex,
                    spp: *spp,
                    scene_arg: name.to_string(),
                })
            }
            ReferenceChoice::File(path) => {
                let image = read_rgb_exr(path, "--reference")?;
                if (image.width, image.height) != (w, h) {
                    return Err(BenchError(format!(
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
                        return Err(BenchError(format!(
                            "reference variance `{}` is {}x{}, not {w}x{h}",
                            vpath.display(),
                            v.width,
                            v.height
                        )));
                    }
                    Some(v)
                } else {
                    None
                };
                Ok(Plan::File {
                    path: path.clone(),
                    image,
                    variance,
                    spp: None,
                    kind: ReferenceKind::File,
                    downsampled_from: None,
                })
            }
            ReferenceChoice::Shipped => shipped(name, w, h),
        }
    }

    /// The reference itself: loaded, or rendered (or found in the cache).
    pub fn resolve(
        self,
        spec: &BenchSpec,
        scene: &Scene,
        tags: &ObjectTags,
        options: &RenderOptions,
        progress: &mut dyn FnMut(Event),
    ) -> Result<Loaded, BenchError> {
        let (w, h) = options.image_size(scene);
        let size = (w as usize, h as usize);
        let flip_ppd = spec.flip_ppd_for(w);
        match self {
            Plan::File {
                path,
                image,
                variance,
                spp,
                kind,
                downsampled_from,
            } => Ok(Loaded {
                info: ReferenceInfo {
                    scene: scene.name.clone(),
                    kind,
                    path: Some(path.display().to_string()),
                    spp,
                    crex: None,
                    cached: None,
                    size,
                    downsampled_from,
                    noise_mse: variance.as_ref().map(Image::mean),
                    noise_rmse: variance.as_ref().map(|v| v.mean().sqrt()),
                    flip_ppd,
                },
                image,
                variance,
            }),
            Plan::Render {
                crex,
                spp,
                scene_arg,
            } => render_cached(spec, &scene_arg, scene, tags, options, &crex, spp, progress),
        }
    }
}

/// The scene's shipped reference at `w` × `h`.
fn shipped(name: &str, w: usize, h: usize) -> Result<Plan, BenchError> {
    let (files, dir) = shipped_dir(name).ok_or_else(|| {
        BenchError(format!(
            "scene `{name}` ships no reference: give --reference REF.exr or --reference-spp N"
        ))
    })?;
    let loaded = crate::reference::Reference::load_from(files, &dir)
        .map_err(|e| BenchError(format!("the reference of `{name}`: {e}")))?;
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
                return Err(BenchError(format!(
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
        variance: Some(variance),
        spp: loaded.spp,
        kind: ReferenceKind::Shipped,
        downsampled_from,
    })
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
pub fn scene_bytes(name: &str) -> Vec<u8> {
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

/// The version of the renderer whose output a cache holds: the crate's version and
/// [`RENDERER_VERSION`].
pub fn renderer_version() -> String {
    format!("{}+{RENDERER_VERSION}", env!("CARGO_PKG_VERSION"))
}

/// The bytes that determine an importance source's map: its description, and the bytes of
/// the files it reads.
pub fn source_bytes(source: &Source) -> Vec<Vec<u8>> {
    match source {
        Source::Saliency => vec![b"saliency".to_vec()],
        Source::Task(tag) => vec![b"task".to_vec(), tag.as_bytes().to_vec()],
        Source::File(path) => vec![
            b"file".to_vec(),
            path.to_string_lossy().as_bytes().to_vec(),
            std::fs::read(path).unwrap_or_default(),
        ],
        Source::Depth => vec![b"depth".to_vec()],
        Source::Motion(px) => vec![
            b"motion".to_vec(),
            px.map_or(vec![], |v| v.to_bits().to_le_bytes().to_vec()),
        ],
        Source::Habituation(t) => vec![b"habituation".to_vec(), t.to_bits().to_le_bytes().to_vec()],
        Source::Max(parts) => {
            let mut out = vec![b"max".to_vec(), (parts.len() as u64).to_le_bytes().to_vec()];
            out.extend(parts.iter().flat_map(source_bytes));
            out
        }
        Source::Mix(parts) => {
            let mut out = vec![b"mix".to_vec(), (parts.len() as u64).to_le_bytes().to_vec()];
            for (part, weight) in parts {
                out.extend(source_bytes(part));
                out.push(weight.to_bits().to_le_bytes().to_vec());
            }
            out
        }
    }
}

/// Everything a cached reference render depends on: every input that changes its image.
#[derive(Clone, Debug, PartialEq)]
pub struct CacheKey {
    /// [`scene_bytes`] of the scene argument.
    pub scene: Vec<u8>,
    /// The canonical crex.
    pub crex: String,
    /// Image width and height.
    pub size: (u32, u32),
    /// Maximum path segments.
    pub max_depth: u32,
    /// The reference's seed.
    pub seed: u64,
    /// Samples per pixel.
    pub spp: u32,
    /// How random numbers are drawn.
    pub sampler: Sampler,
    /// For a crex with `{ }`: the importance source and the viewing conditions of task maps
    /// (`None` for a crex without, whose image no map changes).
    pub importance: Option<(Source, Viewing)>,
    /// [`renderer_version`].
    pub renderer: String,
}

impl CacheKey {
    /// The key of `spec`'s reference render of `crex` at `spp` on scene argument `scene_arg`
    /// (loaded as `scene`), rendered with `options` but for its own seed.
    pub fn new(
        spec: &BenchSpec,
        scene_arg: &str,
        scene: &Scene,
        options: &RenderOptions,
        crex: &crex::Checked,
        spp: u32,
    ) -> CacheKey {
        let canonical = crex.canonical();
        let selective = canonical.contains('{');
        CacheKey {
            scene: scene_bytes(scene_arg),
            crex: canonical,
            size: options.image_size(scene),
            max_depth: options.max_depth(scene),
            seed: reference_seed(spec),
            spp,
            sampler: options.sampler,
            importance: spec
                .importance
                .as_ref()
                .filter(|_| selective)
                .map(|i| (i.source.clone(), spec.viewing)),
            renderer: renderer_version(),
        }
    }

    /// The hash naming the cache files.
    pub fn hash(&self) -> u64 {
        let sampler: &[u8] = match self.sampler {
            Sampler::Sobol => b"sobol",
            Sampler::Independent => b"independent",
        };
        let mut parts: Vec<Vec<u8>> = vec![
            b"crex-bench-reference-v3".to_vec(),
            self.renderer.as_bytes().to_vec(),
            self.scene.clone(),
            self.crex.as_bytes().to_vec(),
            self.size.0.to_le_bytes().to_vec(),
            self.size.1.to_le_bytes().to_vec(),
            self.max_depth.to_le_bytes().to_vec(),
            self.seed.to_le_bytes().to_vec(),
            self.spp.to_le_bytes().to_vec(),
            sampler.to_vec(),
        ];
        if let Some((source, viewing)) = &self.importance {
            parts.extend(source_bytes(source));
            for v in [
                viewing.foveal_angle,
                viewing.viewing_distance,
                viewing.screen_width,
            ] {
                parts.push(v.to_bits().to_le_bytes().to_vec());
            }
        }
        fnv1a(&parts.iter().map(Vec::as_slice).collect::<Vec<_>>())
    }
}

/// The seed of `spec`'s reference renders.
pub fn reference_seed(spec: &BenchSpec) -> u64 {
    spec.seed.wrapping_add(REFERENCE_SEED_OFFSET)
}

#[allow(clippy::too_many_arguments)]
fn render_cached(
    spec: &BenchSpec,
    scene_arg: &str,
    scene: &Scene,
    tags: &ObjectTags,
    options: &RenderOptions,
    crex: &crex::Checked,
    spp: u32,
    progress: &mut dyn FnMut(Event),
) -> Result<Loaded, BenchError> {
    let canonical = crex.canonical();
    let (w, h) = options.image_size(scene);
    let seed = reference_seed(spec);
    let key = CacheKey::new(spec, scene_arg, scene, options, crex, spp).hash();
    let dir = spec.cache_dir();
    let stem = format!("ref-{key:016x}");
    let path = dir.join(format!("{stem}.exr"));
    let vpath = dir.join(format!("{stem}_var.exr"));
    let loaded = |image: Image, variance: Image, cached| Loaded {
        info: ReferenceInfo {
            scene: scene.name.clone(),
            kind: ReferenceKind::Render,
            path: Some(path.display().to_string()),
            spp: Some(spp),
            crex: Some(canonical.clone()),
            cached: Some(cached),
            size: (w as usize, h as usize),
            downsampled_from: None,
            noise_mse: Some(variance.mean()),
            noise_rmse: Some(variance.mean().sqrt()),
            flip_ppd: spec.flip_ppd_for(w),
        },
        image,
        variance: Some(variance),
    };
    if let (Ok(image), Ok(variance)) = (Image::read_exr(&path), Image::read_exr(&vpath)) {
        if (image.width, image.height) == (w as usize, h as usize) {
            return Ok(loaded(image, variance, true));
        }
    }
    std::fs::create_dir_all(&dir)
        .map_err(|e| BenchError(format!("cache `{}`: {e}", dir.display())))?;
    let plan = ScenePlan::bind(scene, crex);
    let evaluated = super::evaluate_map(spec, scene, &plan, tags, options)?;
    super::warn(evaluated.as_ref(), progress);
    let map = evaluated.map(|e| e.map);
    let options = RenderOptions {
        seed,
        ..options.clone()
    };
    let (image, variance) = render_reference(scene, &plan, map.as_ref(), spp, &options)?;
    if !image.all_finite() {
        return Err(BenchError(
            "the reference render produced non-finite pixels".into(),
        ));
    }
    image
        .write_exr(&path)
        .and_then(|()| variance.write_exr(&vpath))
        .map_err(|e| BenchError(format!("cache: {e}")))?;
    Ok(loaded(image, variance, false))
}

/// The seeds of a reference's two halves, derived from the reference's seed. The halves
/// need seeds of their own: the default sampler stratifies a pixel's samples over the sample
/// indices, so two index ranges of one seed fill each other's strata, are anti-correlated,
/// and their difference overstates the noise of their mean.
pub fn half_seeds(seed: u64) -> [u64; 2] {
    [0u8, 1].map(|k| fnv1a(&[b"crex-bench-reference-half", &seed.to_le_bytes(), &[k]]))
}

/// A reference of `spp` samples per pixel from `options.seed`: two independent halves of
/// ⌊spp/2⌋ and ⌈spp/2⌉ samples with the seeds [`half_seeds`], combined by [`combine_halves`].
pub fn render_reference(
    scene: &Scene,
    plan: &ScenePlan,
    importance: Option<&crate::ImportanceMap>,
    spp: u32,
    options: &RenderOptions,
) -> Result<(Image, Image), BenchError> {
    let counts = [spp / 2, spp - spp / 2];
    let fail = |e: crate::RenderError| BenchError(format!("reference render: {e}"));
    let mut halves = Vec::with_capacity(2);
    for (seed, n) in half_seeds(options.seed).into_iter().zip(counts) {
        let options = RenderOptions {
            seed,
            ..options.clone()
        };
        let budget = SampleBudget::Uniform(n);
        halves.push(render(scene, plan, importance, &budget, 0..n, &options).map_err(fail)?);
    }
    Ok(combine_halves(
        &halves[0].image,
        &halves[1].image,
        counts[0],
        counts[1],
    ))
}

/// The count-weighted mean of two independent renders of `na` and `nb` samples, and the
/// variance of that mean estimated from their difference. With per-sample variance σ², the
/// halves differ by E[(x − y)²] = σ²(1/na + 1/nb), and the mean's variance is σ²/(na + nb),
/// so the estimate is (x − y)² · na·nb / (na + nb)²: (x − y)² / 4 for equal halves.
pub fn combine_halves(a: &Image, b: &Image, na: u32, nb: u32) -> (Image, Image) {
    let (wa, wb) = (f64::from(na), f64::from(nb));
    let share = wa * wb / ((wa + wb) * (wa + wb));
    let mut image = Image::new(a.width, a.height);
    let mut variance = Image::new(a.width, a.height);
    for i in 0..image.pixels.len() {
        for c in 0..3 {
            let (x, y) = (f64::from(a.pixels[i][c]), f64::from(b.pixels[i][c]));
            image.pixels[i][c] = ((x * wa + y * wb) / (wa + wb)) as f32;
            variance.pixels[i][c] = ((x - y) * (x - y) * share) as f32;
        }
    }
    (image, variance)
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

    #[test]
    fn every_input_that_changes_the_image_changes_the_cache_key() {
        let dir = crate::bench::test_dir("cache-key");
        let map = dir.join("map.png");
        std::fs::write(&map, b"one map").unwrap();
        let scene = crate::builtin::load("cbox").unwrap();
        let selective = crex::check_str("TT{TTMRSGD}2").unwrap();
        let task = |spec: &mut BenchSpec, text: &str| {
            spec.importance = Some(crate::bench::Importance {
                text: text.into(),
                source: text.parse().unwrap(),
            })
        };
        let mut spec = crate::bench::test_spec(&dir.join("out"));
        task(&mut spec, "task");
        let options = crate::bench::render_options(&spec);
        let key = |spec: &BenchSpec, options: &RenderOptions, crex: &crex::Checked, spp| {
            CacheKey::new(spec, "cbox", &scene, options, crex, spp).hash()
        };
        let base = key(&spec, &options, &selective, 64);
        assert_eq!(
            key(&spec, &options, &selective, 64),
            base,
            "a function of its inputs"
        );
        let of_scene = CacheKey::new(&spec, "cbox-spheres", &scene, &options, &selective, 64);
        let mut changed: Vec<(&str, u64)> = vec![
            ("scene", of_scene.hash()),
            ("spp", key(&spec, &options, &selective, 65)),
            (
                "crex",
                key(
                    &spec,
                    &options,
                    &crex::check_str("TT{TTMRSG}2").unwrap(),
                    64,
                ),
            ),
        ];
        let with = |f: &dyn Fn(&mut BenchSpec)| {
            let mut s = spec.clone();
            f(&mut s);
            key(&s, &crate::bench::render_options(&s), &selective, 64)
        };
        changed.extend([
            ("width", with(&|s| s.size = Some((24, 16)))),
            ("height", with(&|s| s.size = Some((16, 24)))),
            ("depth", with(&|s| s.max_depth = Some(5))),
            ("seed", with(&|s| s.seed = 1)),
            ("source", with(&|s| task(s, "saliency"))),
            ("tag", with(&|s| task(s, "task:exit"))),
            ("foveal angle", with(&|s| s.viewing.foveal_angle = 3.0)),
            (
                "viewing distance",
                with(&|s| s.viewing.viewing_distance = 0.7),
            ),
            ("screen width", with(&|s| s.viewing.screen_width = 0.4)),
            ("mix weight", with(&|s| task(s, "mix:task=1,saliency=2"))),
        ]);
        let independent = RenderOptions {
            sampler: Sampler::Independent,
            ..options.clone()
        };
        changed.push(("sampler", key(&spec, &independent, &selective, 64)));
        let other_renderer = CacheKey {
            renderer: format!("{}+{}", env!("CARGO_PKG_VERSION"), RENDERER_VERSION + 1),
            ..CacheKey::new(&spec, "cbox", &scene, &options, &selective, 64)
        };
        changed.push(("renderer version", other_renderer.hash()));
        let file = format!("file:{}", map.display());
        let before = with(&|s| task(s, &file));
        std::fs::write(&map, b"another map").unwrap();
        assert_ne!(
            with(&|s| task(s, &file)),
            before,
            "the map file's bytes do not count"
        );
        changed.push(("file source", before));
        for (what, k) in &changed {
            assert_ne!(*k, base, "{what} does not change the key");
        }
        // A crex without `{ }` reads no map: its reference is shared whatever the map.
        let full = crex::check_str("(DGSTRM)*").unwrap();
        let plain = key(&spec, &options, &full, 64);
        let mut other = spec.clone();
        task(&mut other, "saliency");
        other.viewing.screen_width = 0.4;
        assert_eq!(key(&other, &options, &full, 64), plain);
    }

    #[test]
    fn a_scene_file_is_keyed_by_its_bytes() {
        let dir = super::super::test_dir("scene-bytes");
        let file = dir.join("s.toml");
        std::fs::write(&file, "a = 1\n").unwrap();
        let name = file.to_str().unwrap();
        let before = scene_bytes(name);
        std::fs::write(&file, "a = 2\n").unwrap();
        assert_ne!(scene_bytes(name), before);
    }

    #[test]
    fn two_halves_give_their_weighted_mean_and_a_variance_from_their_difference() {
        let mut a = Image::new(1, 1);
        let mut b = Image::new(1, 1);
        a.pixels[0] = [1.0, 2.0, 0.0];
        b.pixels[0] = [3.0, 2.0, 4.0];
        let (mean, var) = combine_halves(&a, &b, 2, 2);
        assert_eq!(mean.pixels[0], [2.0, 2.0, 2.0]);
        assert_eq!(var.pixels[0], [1.0, 0.0, 4.0]);
        // 1 and 3 samples: the mean weights them so, the variance is (x − y)² · 3/16.
        let (mean, var) = combine_halves(&a, &b, 1, 3);
        assert_eq!(mean.pixels[0], [2.5, 2.0, 3.0]);
        assert_eq!(var.pixels[0], [0.75, 0.0, 3.0]);
        let [s, t] = half_seeds(7);
        assert!(s != t && s != 7 && t != 7);
        assert_eq!(half_seeds(7), [s, t]);
        assert_ne!(half_seeds(8), [s, t]);
    }

    #[test]
    fn the_variance_estimate_predicts_the_spread_between_two_references() {
        // Independent references r1 and r2 differ by E[(r1 − r2)²] = Var r1 + Var r2, which
        // their variance images estimate. Pooled over many pairs of small direct-light renders
        // (one pair's ratio is too noisy, 0.3–3.5): 1.00 with these seeds and 0.93–1.09 with
        // five other sets, against 0.28–0.32 when each reference's halves were two sample
        // ranges of one seed.
        let scene = crate::builtin::load("cbox").unwrap();
        let plan = ScenePlan::full(&scene);
        let (mut spread, mut predicted) = (0.0, 0.0);
        for k in 0..128 {
            let reference = |seed| {
                let options = RenderOptions {
                    seed,
                    size: Some((16, 16)),
                    max_depth: Some(1),
                    ..RenderOptions::default()
                };
                render_reference(&scene, &plan, None, 16, &options).unwrap()
            };
            let ((r1, v1), (r2, v2)) = (reference(2 * k), reference(2 * k + 1));
            spread += r1.mse(&r2);
            predicted += v1.mean() + v2.mean();
        }
        let ratio = spread / predicted;
        assert!(
            (0.8..1.25).contains(&ratio),
            "spread / predicted = {ratio:.3}"
        );
    }
}
