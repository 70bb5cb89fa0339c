//! The snapshot the saliency map is computed from: a fast first estimate of the frame.
//!
//! It is the crex's pre-selective guidance (the items before its first `{`) rendered at one
//! sample per pixel, or, when the crex starts with `{`, one sample per pixel of emission and
//! direct light (the full plan cut at two path segments: what the camera sees, lit
//! directly). It goes through the render's own tile loop ([`crate::render::render_pass`]) with
//! the render's options, so it has the render's size, seed and threads, and it counts the hits
//! of each pixel's path on the way: what a sample costs where, the render's cost predictor.

use super::{display, saliency};
use crate::film::Image;
use crate::render::{
    PixelHits, RenderError, RenderOptions, SampleBudget, render_pass, sample_costs,
};
use crate::scene::Scene;
use crate::scene_plan::ScenePlan;

/// The snapshot of `plan`'s render of `scene` with `options`.
pub fn snapshot(
    scene: &Scene,
    plan: &ScenePlan,
    options: &RenderOptions,
) -> Result<Image, RenderError> {
    Ok(measured_snapshot(scene, plan, options)?.image)
}

/// A snapshot with what its samples cost per pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    /// The image ([`snapshot()`]).
    pub image: Image,
    /// Per pixel, the relative cost of its sample ([`crate::render::sample_costs`]: one plus
    /// the hits of its path, over the image's mean): the render's cost predictor.
    pub sample_cost: Vec<f32>,
}

/// The snapshot of `plan`'s render of `scene` with `options`, and its samples' costs.
pub fn measured_snapshot(
    scene: &Scene,
    plan: &ScenePlan,
    options: &RenderOptions,
) -> Result<Snapshot, RenderError> {
    let one = SampleBudget::Uniform(1);
    let direct;
    let (plan, options) = match plan.pre_selective(scene) {
        Some(prefix) => (prefix, options),
        None => {
            direct = RenderOptions {
                max_depth: Some(options.max_depth(scene).min(2)),
                ..options.clone()
            };
            (ScenePlan::full(scene), &direct)
        }
    };
    let pass = render_pass(scene, &plan, None, &one, 0..1, options, &PixelHits::default)?;
    let (w, h) = options.image_size(scene);
    let mut image = Image::new(w as usize, h as usize);
    for film in &pass.films {
        film.resolve_counted(&mut image, |_| 1.0);
    }
    let sample_cost = sample_costs(&pass, w, h)
        .into_iter()
        .map(|c| c as f32)
        .collect();
    Ok(Snapshot { image, sample_cost })
}

/// Importance from the saliency of the snapshot, one value in [0, 1] per pixel.
pub fn saliency_importance(
    scene: &Scene,
    plan: &ScenePlan,
    options: &RenderOptions,
) -> Result<Vec<f32>, RenderError> {
    let shot = snapshot(scene, plan, options)?;
    Ok(saliency_of(&shot, options))
}

/// The saliency of a snapshot, one value in [0, 1] per pixel, on the render's threads.
pub fn saliency_of(shot: &Image, options: &RenderOptions) -> Vec<f32> {
    let rgb = display(shot);
    crate::render::in_pool(options.threads, || {
        saliency(&rgb, shot.width, shot.height).data
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::render;

    fn bound(scene: &Scene, src: &str) -> ScenePlan {
        ScenePlan::bind(scene, &crex::check_str(src).unwrap())
    }

    fn small(size: u32) -> RenderOptions {
        RenderOptions {
            size: Some((size, size)),
            seed: 1,
            ..RenderOptions::default()
        }
    }

    #[test]
    fn a_saliency_map_from_a_snapshot_covers_the_frame_in_unit_range() {
        let scene = crate::scene::builtin::load("cbox-spheres").unwrap();
        for src in ["T{RSGM}", "{DMT}"] {
            let map = saliency_importance(&scene, &bound(&scene, src), &small(48)).unwrap();
            assert_eq!(map.len(), 48 * 48);
            assert!(map.iter().all(|v| (0.0..=1.0).contains(v)));
            assert!(
                map.contains(&1.0) && map.iter().any(|&v| v < 0.5),
                "{src}: a flat map"
            );
        }
    }

    /// The snapshot of a crex with a prefix is the prefix rendered at one sample; without
    /// one it is direct light only (two segments), darker than the full one-sample frame.
    #[test]
    fn the_snapshot_renders_the_prefix_or_direct_light() {
        let scene = crate::scene::builtin::load("cbox-spheres").unwrap();
        let options = small(32);
        let one = SampleBudget::Uniform(1);
        let prefix = render(&scene, &bound(&scene, "TT"), None, &one, 0..1, &options).unwrap();
        let shot = snapshot(&scene, &bound(&scene, "TT{DMG}"), &options).unwrap();
        assert_eq!(shot, prefix.image);
        let direct = snapshot(&scene, &bound(&scene, "{DMT}"), &options).unwrap();
        let full = render(&scene, &ScenePlan::full(&scene), None, &one, 0..1, &options).unwrap();
        assert!(direct.mean() < 0.95 * full.image.mean());
        let two = RenderOptions {
            max_depth: Some(2),
            ..options.clone()
        };
        let lit = render(&scene, &ScenePlan::full(&scene), None, &one, 0..1, &two).unwrap();
        assert_eq!(direct, lit.image);
    }

    /// The snapshot test on cbox: the saliency of its direct-light snapshot peaks on the
    /// light (the brightest, highest-contrast object), which stands out from the frame as a
    /// whole. The light's pixels come from the scene's own geometry.
    #[test]
    fn cbox_saliency_peaks_on_the_light() {
        use crate::importance::task;
        use crate::scene::file::ObjectTags;
        let scene = crate::scene::builtin::load("cbox").unwrap();
        let options = RenderOptions::default();
        let map = saliency_importance(&scene, &bound(&scene, "{D}"), &options).unwrap();
        let w = scene.camera.width as usize;
        let region = |group: &str| {
            let tags = ObjectTags {
                by_group: [(group.to_string(), vec!["x".to_string()])].into(),
            };
            task::coverage(&scene, &scene.camera, &tags, "x").unwrap()
        };
        let light = region("light");
        let (best, _) =
            map.iter().enumerate().fold(
                (0, f32::MIN),
                |acc, (i, &v)| if v > acc.1 { (i, v) } else { acc },
            );
        let near_light = (0..light.len()).filter(|&i| light[i]).any(|i| {
            let (dx, dy) = (
                (i % w) as i64 - (best % w) as i64,
                (i / w) as i64 - (best / w) as i64,
            );
            dx * dx + dy * dy <= 16
        });
        assert!(
            near_light,
            "maximum at ({}, {}) is not on the light",
            best % w,
            best / w
        );
        let mean = |mask: &[bool]| {
            let (sum, n) = mask
                .iter()
                .zip(&map)
                .filter(|(m, _)| **m)
                .fold((0.0f64, 0usize), |(s, n), (_, &v)| {
                    (s + f64::from(v), n + 1)
                });
            sum / n.max(1) as f64
        };
        let frame = mean(&vec![true; map.len()]);
        let lit = mean(&light);
        assert!(lit > 1.5 * frame, "light {lit:.3} vs frame {frame:.3}");
    }
}
