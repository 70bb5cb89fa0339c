//! Task maps: importance from the objects the viewer's task is about.
//!
//! A pixel whose camera rays hit a tagged task object has importance 1.
//! Around the object's projected region importance falls off with the
//! *visual angle* between the pixel and the nearest task pixel, reaching 0
//! at the foveal angle (the paper's "quality degrades from the object's
//! border within the foveal radius"):
//!
//! ```text
//! I(p) = 1                        if p shows a task object
//! I(p) = max(0, 1 − θ(p) / θf)    otherwise
//! ```
//!
//! θ(p) is the angle, seen from the viewer's eye, between p and the nearest
//! task pixel q on a screen `screen_width` metres wide (the image fills its
//! width, square pixels) at `viewing_distance` metres, the eye on the
//! screen's perpendicular through its centre: the angle between the vectors
//! (p − c, d) and (q − c, d), with c the screen centre — exact, not the
//! small-angle approximation, so pixels far from the centre, which the eye
//! sees obliquely, fall off over more pixels. The nearest task pixel is
//! found in pixel space by an exact Euclidean distance transform
//! (Felzenszwalb & Huttenlocher 2012); on a flat screen the pixel nearest in
//! pixels is also nearest in angle up to second order.
//!
//! Coverage: a pixel shows a task object if any of its 2 × 2 stratified
//! camera rays hits one first; occluded parts of a task object do not count
//! (the viewer cannot look at what is hidden). Reflections of task objects
//! are not task pixels: that is the on-screen-distractor renderer's job.

use super::Map;
use crate::scene::file::ObjectTags;
use crate::scene::{Camera, Scene};
use rayon::prelude::*;

/// The viewing conditions of the foveal fall-off.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Viewing {
    /// Angle, in degrees, over which importance falls from 1 to 0.
    pub foveal_angle: f64,
    /// Eye to screen, metres.
    pub viewing_distance: f64,
    /// Width of the displayed image, metres.
    pub screen_width: f64,
}

impl Default for Viewing {
    /// 2° fovea; a 0.5 m wide image seen from 0.6 m (a desktop monitor).
    fn default() -> Viewing {
        Viewing {
            foveal_angle: 2.0,
            viewing_distance: 0.6,
            screen_width: 0.5,
        }
    }
}

impl Viewing {
    /// Pixels per degree of visual angle of an image `width` pixels wide filling the screen's
    /// width, over the whole width: width / (2·atan(screen_width / (2·viewing_distance))),
    /// the angle in degrees. The same conditions as the foveal fall-off, so that a perceptual
    /// metric sees the image as the task maps assume it is seen. (ꟻLIP's own default of 67
    /// takes the value at the screen's centre, d·(width/screen_width)·π/180, which is
    /// smaller: pixels off the centre are seen obliquely and subtend less.)
    pub fn pixels_per_degree(&self, width: u32) -> f64 {
        let field = 2.0 * (self.screen_width / (2.0 * self.viewing_distance)).atan();
        f64::from(width) / field.to_degrees()
    }

    /// Refuses what has no meaning: non-finite or negative values, a distance or width of
    /// zero, or a foveal angle of 90° or more. A foveal angle of 0 gives binary task maps
    /// (1 on the tagged objects, 0 elsewhere: the seed paper's Figure 3, left).
    pub fn validate(&self) -> Result<(), String> {
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("{name} {v}: must be a positive number"))
            }
        };
        if !(self.foveal_angle.is_finite() && self.foveal_angle >= 0.0) {
            return Err(format!(
                "foveal angle {}: must be 0 (a binary map) or a positive number",
                self.foveal_angle
            ));
        }
        positive("viewing distance", self.viewing_distance)?;
        positive("screen width", self.screen_width)?;
        if self.foveal_angle >= 90.0 {
            return Err(format!(
                "foveal angle {}: must be below 90 degrees",
                self.foveal_angle
            ));
        }
        Ok(())
    }
}

/// Why a task map cannot be made.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TaskError {
    /// No object of the scene carries the tag.
    NoTaggedObject { tag: String, scene: String },
}

impl std::fmt::Display for TaskError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TaskError::NoTaggedObject { tag, scene } => write!(
                f,
                "scene `{scene}` has no object tagged `{tag}` (tags are set per object in a .toml scene file: `[objects.NAME] tags = [\"{tag}\"]`)"
            ),
        }
    }
}

/// Per triangle: does it belong to a group tagged `tag`?
fn tagged_triangles(scene: &Scene, tags: &ObjectTags, tag: &str) -> Result<Vec<bool>, TaskError> {
    let groups = tags.groups_with(tag);
    let mut tagged = vec![false; scene.triangle_count()];
    let mut any = false;
    for g in scene
        .groups
        .iter()
        .filter(|g| groups.contains(&g.name.as_str()))
    {
        tagged[g.first..g.first + g.count].fill(true);
        any |= g.count > 0;
    }
    if !any {
        return Err(TaskError::NoTaggedObject {
            tag: tag.to_string(),
            scene: scene.name.clone(),
        });
    }
    Ok(tagged)
}

/// Which pixels of `camera`'s view of `scene` show an object tagged `tag`, row-major.
pub fn coverage(
    scene: &Scene,
    camera: &Camera,
    tags: &ObjectTags,
    tag: &str,
) -> Result<Vec<bool>, TaskError> {
    let tagged = tagged_triangles(scene, tags, tag)?;
    let (w, h) = (camera.width as usize, camera.height as usize);
    let mut out = vec![false; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (x, px) in row.iter_mut().enumerate() {
            *px = [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)]
                .iter()
                .any(|&(dx, dy)| {
                    let dir = camera.direction(x as f32 + dx, y as f32 + dy);
                    scene
                        .intersect(camera.origin, dir, f32::INFINITY)
                        .is_some_and(|hit| tagged[hit.triangle as usize])
                });
        }
    });
    Ok(out)
}

/// The task map of `camera`'s view of `scene`, and whether any task object is visible at
/// all (when none is, the map is 0 everywhere).
pub fn task_map(
    scene: &Scene,
    camera: &Camera,
    tags: &ObjectTags,
    tag: &str,
    viewing: &Viewing,
) -> Result<(Map, bool), TaskError> {
    let inside = coverage(scene, camera, tags, tag)?;
    let (w, h) = (camera.width as usize, camera.height as usize);
    let visible = inside.iter().any(|&b| b);
    Ok((foveal_falloff(&inside, w, h, viewing), visible))
}

/// Importance from a mask of task pixels and the viewing conditions.
pub fn foveal_falloff(inside: &[bool], width: usize, height: usize, viewing: &Viewing) -> Map {
    let mut map = Map::new(width, height);
    if !inside.iter().any(|&b| b) {
        return map;
    }
    let nearest = nearest_feature(inside, width, height);
    // Screen coordinates in metres, origin at the screen centre.
    let pitch = viewing.screen_width / width as f64;
    let d = viewing.viewing_distance;
    let at = |x: usize, y: usize| {
        [
            (x as f64 + 0.5 - width as f64 * 0.5) * pitch,
            (y as f64 + 0.5 - height as f64 * 0.5) * pitch,
            d,
        ]
    };
    let fovea = viewing.foveal_angle.to_radians();
    map.data
        .par_chunks_mut(width)
        .enumerate()
        .for_each(|(y, row)| {
            for (x, v) in row.iter_mut().enumerate() {
                let i = y * width + x;
                if inside[i] {
                    *v = 1.0;
                    continue;
                }
                let (qx, qy) = nearest[i];
                let theta = angle(at(x, y), at(qx as usize, qy as usize));
                // A foveal angle of 0 is the binary map: nothing outside the objects.
                *v = if fovea > 0.0 {
                    (1.0 - theta / fovea).max(0.0) as f32
                } else {
                    0.0
                };
            }
        });
    map
}

fn angle(a: [f64; 3], b: [f64; 3]) -> f64 {
    let dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let cross = [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ];
    let sin = (cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2]).sqrt();
    // atan2 of |a × b| and a · b is accurate for small angles, unlike acos.
    sin.atan2(dot)
}

/// For every pixel, the coordinates of a nearest `true` pixel (Euclidean),
/// by the two-pass lower-envelope transform of Felzenszwalb & Huttenlocher.
/// `mask` must hold at least one `true`.
fn nearest_feature(mask: &[bool], width: usize, height: usize) -> Vec<(u32, u32)> {
    // Pass 1, per column: the nearest feature row in the same column.
    const NONE: u32 = u32::MAX;
    let mut col_row = vec![NONE; width * height];
    for x in 0..width {
        let mut last = NONE;
        for y in 0..height {
            if mask[y * width + x] {
                last = y as u32;
            }
            col_row[y * width + x] = last;
        }
        let mut next = NONE;
        for y in (0..height).rev() {
            if mask[y * width + x] {
                next = y as u32;
            }
            let i = y * width + x;
            let up = col_row[i];
            let dist = |r: u32| (r as i64 - y as i64).abs();
            col_row[i] = match (up, next) {
                (NONE, n) => n,
                (u, NONE) => u,
                (u, n) => {
                    if dist(u) <= dist(n) {
                        u
                    } else {
                        n
                    }
                }
            };
        }
    }
    // Pass 2, per row: the lower envelope of parabolas (x − i)² + g(i)²,
    // where g(i) is column i's vertical distance; columns without a
    // feature contribute nothing.
    let mut out = vec![(0u32, 0u32); width * height];
    out.par_chunks_mut(width).enumerate().for_each(|(y, row)| {
        let f = |i: usize| -> Option<f64> {
            let r = col_row[y * width + i];
            (r != NONE).then(|| {
                let g = r as f64 - y as f64;
                g * g
            })
        };
        let mut v: Vec<usize> = Vec::with_capacity(width);
        let mut z: Vec<f64> = Vec::with_capacity(width + 1);
        for q in 0..width {
            let Some(fq) = f(q) else { continue };
            loop {
                let Some(&p) = v.last() else {
                    v.push(q);
                    z.push(f64::NEG_INFINITY);
                    break;
                };
                let fp = f(p).expect("only columns with features are kept");
                let s = ((fq + (q * q) as f64) - (fp + (p * p) as f64)) / (2.0 * (q - p) as f64);
                if s <= *z.last().expect("z has one entry per kept column") {
                    v.pop();
                    z.pop();
                } else {
                    v.push(q);
                    z.push(s);
                    break;
                }
            }
        }
        let mut k = 0;
        for (x, px) in row.iter_mut().enumerate() {
            while k + 1 < v.len() && z[k + 1] < x as f64 {
                k += 1;
            }
            let c = v[k];
            *px = (c as u32, col_row[y * width + c]);
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute_nearest_dist2(mask: &[bool], w: usize, x: usize, y: usize) -> i64 {
        mask.iter()
            .enumerate()
            .filter(|(_, b)| **b)
            .map(|(i, _)| {
                let (fx, fy) = ((i % w) as i64, (i / w) as i64);
                (fx - x as i64).pow(2) + (fy - y as i64).pow(2)
            })
            .min()
            .unwrap()
    }

    #[test]
    fn the_distance_transform_finds_a_nearest_feature_exactly() {
        // Pseudo-random sparse masks, including one feature only and a full row.
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for case in 0..40 {
            let (w, h) = (1 + (next() % 23) as usize, 1 + (next() % 19) as usize);
            let density = 1 + next() % 30;
            let mut mask: Vec<bool> = (0..w * h).map(|_| next() % 100 < density).collect();
            if !mask.iter().any(|&b| b) {
                mask[(next() as usize) % (w * h)] = true;
            }
            let near = nearest_feature(&mask, w, h);
            for y in 0..h {
                for x in 0..w {
                    let (qx, qy) = near[y * w + x];
                    assert!(
                        mask[qy as usize * w + qx as usize],
                        "case {case}: not a feature"
                    );
                    let d2 = (qx as i64 - x as i64).pow(2) + (qy as i64 - y as i64).pow(2);
                    assert_eq!(
                        d2,
                        brute_nearest_dist2(&mask, w, x, y),
                        "case {case} ({x}, {y})"
                    );
                }
            }
        }
    }

    #[test]
    fn importance_falls_linearly_in_visual_angle_to_zero_at_the_fovea() {
        // One task pixel at the centre of a 201-pixel-wide screen 0.201 m wide
        // (1 mm pixels) at 0.5 m: 2° is 0.5·tan 2° = 17.46 mm, so ~17 pixels.
        let (w, h) = (201, 1);
        let mut inside = vec![false; w];
        inside[100] = true;
        let viewing = Viewing {
            foveal_angle: 2.0,
            viewing_distance: 0.5,
            screen_width: 0.201,
        };
        let map = foveal_falloff(&inside, w, h, &viewing);
        assert_eq!(map.get(100, 0), 1.0);
        for x in 0..w {
            let r = (x as f64 - 100.0).abs() * 1e-3;
            let expected = (1.0 - (r / 0.5).atan().to_degrees() / 2.0).max(0.0);
            assert!((map.get(x, 0) as f64 - expected).abs() < 1e-5, "x {x}");
        }
        assert!(map.get(100 + 17, 0) > 0.0 && map.get(100 + 18, 0) == 0.0);
        // Symmetric, monotone away from the object.
        for k in 1..30 {
            assert_eq!(map.get(100 - k, 0), map.get(100 + k, 0));
            assert!(map.get(100 + k, 0) <= map.get(100 + k - 1, 0));
        }
    }

    #[test]
    fn a_foveal_angle_of_zero_gives_the_binary_map() {
        let (w, h) = (32, 16);
        let inside: Vec<bool> = (0..w * h).map(|i| i % 7 == 0 || i % 11 == 3).collect();
        let viewing = Viewing {
            foveal_angle: 0.0,
            ..Viewing::default()
        };
        assert_eq!(viewing.validate(), Ok(()));
        let map = foveal_falloff(&inside, w, h, &viewing);
        for (v, &b) in map.data.iter().zip(&inside) {
            assert_eq!(*v, if b { 1.0 } else { 0.0 });
        }
    }

    #[test]
    fn a_wider_fovea_or_a_nearer_viewer_spreads_importance_further() {
        let (w, h) = (64, 64);
        let mut inside = vec![false; w * h];
        inside[32 * w + 32] = true;
        let base = Viewing::default();
        let sum = |v: &Viewing| foveal_falloff(&inside, w, h, v).data.iter().sum::<f32>();
        let wider = Viewing {
            foveal_angle: 4.0,
            ..base
        };
        let nearer = Viewing {
            viewing_distance: 0.3,
            ..base
        };
        assert!(sum(&wider) > 2.0 * sum(&base));
        // Nearer, each pixel subtends a larger angle: the fall-off covers fewer pixels.
        assert!(sum(&nearer) < sum(&base));
    }

    #[test]
    fn pixels_per_degree_follow_from_the_screen_and_the_distance() {
        // 0.5 m seen from 0.6 m spans 2·atan(0.25 / 0.6) = 45.24°.
        let v = Viewing::default();
        assert!((v.pixels_per_degree(256) - 256.0 / 45.2397).abs() < 1e-3);
        // ꟻLIP's default monitor, 3840 pixels 0.7 m wide at 0.7 m: 3840 / 53.13° over its
        // width, against the 67 at its centre that ꟻLIP's default is.
        let flip = Viewing {
            viewing_distance: 0.7,
            screen_width: 0.7,
            ..v
        };
        assert!((flip.pixels_per_degree(3840) - 3840.0 / 53.1301).abs() < 1e-3);
        let centre = 0.7 * (3840.0 / 0.7) * std::f64::consts::PI / 180.0;
        assert!((centre - 67.02).abs() < 0.01 && flip.pixels_per_degree(3840) > centre);
        // Twice as far, nearly twice the pixels per degree (the angle is not small).
        let far = Viewing {
            viewing_distance: 1.2,
            ..v
        };
        let ratio = far.pixels_per_degree(256) / v.pixels_per_degree(256);
        assert!(ratio > 1.9 && ratio < 2.0, "{ratio}");
    }

    #[test]
    fn nonsense_viewing_conditions_are_refused() {
        for bad in [
            Viewing {
                foveal_angle: -1.0,
                ..Viewing::default()
            },
            Viewing {
                foveal_angle: f64::NAN,
                ..Viewing::default()
            },
            Viewing {
                viewing_distance: f64::NAN,
                ..Viewing::default()
            },
            Viewing {
                screen_width: -1.0,
                ..Viewing::default()
            },
            Viewing {
                foveal_angle: 90.0,
                ..Viewing::default()
            },
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
        assert!(Viewing::default().validate().is_ok());
    }
}
