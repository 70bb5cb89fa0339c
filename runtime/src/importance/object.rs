//! Object-space saliency features of an animation (the seed paper's §3.3, after Longhurst et
//! al.'s GPU saliency map): **depth**, **motion** and **habituation**, computed from what each
//! pixel's centre sees rather than from the snapshot's colours, so they can be mixed with the
//! image-space `saliency` and the task maps (`mix:saliency=1,motion=1,habituation=1`).
//!
//! * `depth`: near surfaces draw the eye. Importance falls linearly in distance along the view
//!   axis from 1 at the nearest visible surface of the frame to 0 at the farthest.
//! * `motion` / `motion:PX`: what moves across the screen draws the eye (Yee et al. weigh
//!   motion too). A pixel's speed is how far, in pixels, the surface point it shows has moved
//!   on screen since the previous frame: the point is projected into the previous frame's
//!   camera. Importance is speed / `PX` clamped to 1 (`motion` alone: speed over the frame's
//!   fastest). Scenes are static, so motion is the camera's parallax: near objects and the
//!   edges of a turn move most. A point the previous camera could not see (behind it) counts
//!   as fastest. A still camera gives 0 everywhere (speeds below 1/100 pixel per frame are
//!   rounding, not motion).
//! * `habituation` / `habituation:S`: the eye gets used to what it has seen. Each object's
//!   time on screen is summed over the animation's earlier frames (at its frame rate); its
//!   pixels have importance `0.5^(t / S)`, S the half-life in seconds (default 1 s): an object
//!   that has just appeared is 1, one watched for S seconds ½.
//!
//! The background (no surface) is 0 in every feature. Motion and habituation need the earlier
//! frames, so they exist in animations only ([`History`]); a single render refuses them.

use glam::Vec3;
use rayon::prelude::*;

use crate::scene::{Camera, Scene};

/// The default habituation half-life, seconds.
pub const HALF_LIFE: f64 = 1.0;

/// What the centre of each pixel sees: the object (scene group) and the surface point.
#[derive(Clone, Debug, PartialEq)]
pub struct View {
    /// Image width in pixels.
    pub width: usize,
    /// Image height in pixels.
    pub height: usize,
    /// Per pixel, row-major: the index into `scene.groups` of the object seen, if any.
    pub object: Vec<Option<u32>>,
    /// Per pixel: the surface point seen, if any.
    pub point: Vec<Option<Vec3>>,
    /// Per pixel: the distance of that point along the camera's view axis (0 without one).
    pub depth: Vec<f32>,
}

/// The view of `scene` through `camera`: one ray through each pixel centre.
pub fn view(scene: &Scene, camera: &Camera) -> View {
    let (w, h) = (camera.width as usize, camera.height as usize);
    let forward = camera.axes().2;
    // Triangle → group, once: groups hold contiguous triangle ranges.
    let mut group_of = vec![None; scene.triangle_count()];
    for (i, g) in scene.groups.iter().enumerate() {
        let end = (g.first + g.count).min(group_of.len());
        group_of[g.first.min(end)..end].fill(Some(i as u32));
    }
    type Sample = (Option<u32>, Option<Vec3>, f32);
    let rows: Vec<Vec<Sample>> = (0..h)
        .into_par_iter()
        .map(|y| {
            (0..w)
                .map(|x| {
                    let dir = camera.direction(x as f32 + 0.5, y as f32 + 0.5);
                    match scene.intersect(camera.origin, dir, f32::INFINITY) {
                        Some(hit) => {
                            let p = camera.origin + dir * hit.t;
                            let object = group_of.get(hit.triangle as usize).copied().flatten();
                            (object, Some(p), (p - camera.origin).dot(forward))
                        }
                        None => (None, None, 0.0),
                    }
                })
                .collect()
        })
        .collect();
    let mut v = View {
        width: w,
        height: h,
        object: Vec::with_capacity(w * h),
        point: Vec::with_capacity(w * h),
        depth: Vec::with_capacity(w * h),
    };
    for (o, p, d) in rows.into_iter().flatten() {
        v.object.push(o);
        v.point.push(p);
        v.depth.push(d);
    }
    v
}

/// Depth importance: 1 at the frame's nearest surface, 0 at its farthest (and where no
/// surface is), linear in between; a frame whose surfaces all lie at one depth is 1 on them.
pub fn depth_map(view: &View) -> Vec<f32> {
    let seen = || {
        view.point
            .iter()
            .zip(&view.depth)
            .filter(|(p, _)| p.is_some())
            .map(|(_, &d)| d)
    };
    let near = seen().fold(f32::INFINITY, f32::min);
    let far = seen().fold(f32::NEG_INFINITY, f32::max);
    view.point
        .iter()
        .zip(&view.depth)
        .map(|(p, &d)| match p {
            None => 0.0,
            Some(_) if far > near => ((far - d) / (far - near)).clamp(0.0, 1.0),
            Some(_) => 1.0,
        })
        .collect()
}

/// Where `p` appears in `camera`'s image, in continuous pixel coordinates, when it lies in
/// front of the camera.
pub fn project(camera: &Camera, p: Vec3) -> Option<(f32, f32)> {
    let (right, up, forward) = camera.axes();
    let (tx, ty) = camera.tangents();
    let d = p - camera.origin;
    let z = d.dot(forward);
    // A NaN depth (a degenerate point) is not in front either.
    if z.is_nan() || z <= 0.0 {
        return None;
    }
    let x = d.dot(right) / z / tx;
    let y = d.dot(up) / z / ty;
    Some((
        (x + 1.0) * 0.5 * camera.width as f32,
        (1.0 - y) * 0.5 * camera.height as f32,
    ))
}

/// Per pixel, the on-screen speed in pixels per frame of the surface point it shows, from
/// `previous` (the camera of the frame before) to this view; `INFINITY` for a point the
/// previous camera had behind it, 0 for the background.
pub fn speeds(view: &View, previous: &Camera) -> Vec<f32> {
    // The previous camera's pixels are measured at this image's size.
    let previous = previous.with_size(view.width as u32, view.height as u32);
    view.point
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let Some(p) = p else { return 0.0 };
            let (x, y) = ((i % view.width) as f32 + 0.5, (i / view.width) as f32 + 0.5);
            match project(&previous, *p) {
                Some((px, py)) => ((px - x).powi(2) + (py - y).powi(2)).sqrt(),
                None => f32::INFINITY,
            }
        })
        .collect()
}

/// On-screen speeds below this many pixels per frame are still: the rounding of projecting a
/// point back and forth, not motion (the frame's fastest would otherwise magnify it to 1).
pub const STILL: f32 = 0.01;

/// Motion importance from [`speeds`]: speed / `reference` pixels per frame, clamped to 1;
/// without a reference, speed over the frame's fastest finite speed (a point that came from
/// behind the camera is 1). Speeds below [`STILL`] are 0.
pub fn motion_map(speeds: &[f32], reference: Option<f32>) -> Vec<f32> {
    let reference = reference.unwrap_or_else(|| {
        speeds
            .iter()
            .copied()
            .filter(|s| s.is_finite())
            .fold(0.0, f32::max)
    });
    speeds
        .iter()
        .map(|&s| {
            if s < STILL {
                0.0
            } else if reference > 0.0 {
                (s / reference).min(1.0)
            } else {
                1.0
            }
        })
        .collect()
}

/// What an animation remembers of its earlier frames for the object-space features.
#[derive(Clone, Debug, Default)]
pub struct History {
    /// The camera of the frame before, if this is not the first.
    pub previous: Option<Camera>,
    /// Per scene group, seconds it has been on screen in the earlier frames.
    pub on_screen: Vec<f64>,
    /// Seconds a frame lasts (1 / the frame rate).
    pub frame_seconds: f64,
}

impl History {
    /// The history before the first frame of an animation at `fps` frames per second.
    pub fn start(fps: f64) -> History {
        History {
            previous: None,
            on_screen: Vec::new(),
            frame_seconds: 1.0 / fps,
        }
    }

    /// Records the frame seen through `camera`, whose view is `view`: its camera becomes the
    /// previous one, and every object it shows gains a frame's time on screen.
    pub fn advance(&mut self, camera: &Camera, view: &View) {
        let mut seen: Vec<u32> = view.object.iter().flatten().copied().collect();
        seen.sort_unstable();
        seen.dedup();
        for g in seen {
            let g = g as usize;
            if self.on_screen.len() <= g {
                self.on_screen.resize(g + 1, 0.0);
            }
            self.on_screen[g] += self.frame_seconds;
        }
        self.previous = Some(*camera);
    }

    /// Habituation importance of `view`: `0.5^(t / half_life)` on an object seen for `t`
    /// seconds before this frame, 0 on the background.
    pub fn habituation_map(&self, view: &View, half_life: f64) -> Vec<f32> {
        view.object
            .iter()
            .map(|o| match o {
                None => 0.0,
                Some(g) => {
                    let t = self.on_screen.get(*g as usize).copied().unwrap_or(0.0);
                    0.5f64.powf(t / half_life) as f32
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::builtin;

    fn corridor(w: u32, h: u32) -> (Scene, Camera) {
        let scene = builtin::load("corridor").unwrap();
        let camera = scene.camera.with_size(w, h);
        (scene, camera)
    }

    #[test]
    fn projection_inverts_the_camera_ray() {
        let (_, camera) = corridor(40, 30);
        for (x, y) in [(0.5, 0.5), (20.0, 15.0), (39.5, 3.25), (7.0, 29.5)] {
            let p = camera.origin + camera.direction(x, y) * 3.7;
            let (px, py) = project(&camera, p).unwrap();
            assert!((px - x).abs() < 1e-3 && (py - y).abs() < 1e-3, "{x},{y}");
        }
        let behind = camera.origin - camera.axes().2;
        assert_eq!(project(&camera, behind), None);
    }

    #[test]
    fn depth_is_one_on_the_nearest_surface_and_zero_on_the_farthest() {
        let (scene, camera) = corridor(40, 30);
        let v = view(&scene, &camera);
        let map = depth_map(&v);
        let (near, far) = v
            .depth
            .iter()
            .enumerate()
            .filter(|(i, _)| v.point[*i].is_some())
            .fold((0, 0), |(n, f), (i, &d)| {
                (
                    if d < v.depth[n] { i } else { n },
                    if d > v.depth[f] { i } else { f },
                )
            });
        assert_eq!(map[near], 1.0);
        assert_eq!(map[far], 0.0);
        // Monotone: a nearer surface is never less important.
        for i in 0..map.len() {
            for j in (0..map.len()).step_by(97) {
                if v.point[i].is_some() && v.point[j].is_some() && v.depth[i] < v.depth[j] {
                    assert!(map[i] >= map[j]);
                }
            }
        }
    }

    /// A still camera gives no motion; a camera moved sideways moves near points further on
    /// screen than far ones, and the reference speed scales the map.
    #[test]
    fn motion_is_parallax_of_the_moving_camera() {
        let (scene, camera) = corridor(40, 30);
        let v = view(&scene, &camera);
        let still = speeds(&v, &camera);
        assert!(still.iter().all(|&s| s < STILL));
        assert!(motion_map(&still, None).iter().all(|&m| m == 0.0));
        let (right, _, _) = camera.axes();
        let moved = Camera::look_at(
            camera.origin - right * 0.1,
            camera.target() - right * 0.1,
            camera.up_hint(),
            camera.fov().0,
            camera.fov().1,
            40,
            30,
        );
        let s = speeds(&v, &moved);
        let seen: Vec<usize> = (0..s.len()).filter(|&i| v.point[i].is_some()).collect();
        let nearest = *seen
            .iter()
            .min_by(|&&a, &&b| v.depth[a].total_cmp(&v.depth[b]))
            .unwrap();
        let farthest = *seen
            .iter()
            .max_by(|&&a, &&b| v.depth[a].total_cmp(&v.depth[b]))
            .unwrap();
        assert!(
            s[nearest] > 2.0 * s[farthest],
            "{} {}",
            s[nearest],
            s[farthest]
        );
        let m = motion_map(&s, None);
        assert!(m.iter().all(|v| (0.0..=1.0).contains(v)));
        assert!(m.contains(&1.0));
        let half = motion_map(&s, Some(2.0 * s[nearest]));
        assert!((half[nearest] - 0.5).abs() < 1e-6);
    }

    #[test]
    fn habituation_halves_per_half_life_on_screen() {
        let (scene, camera) = corridor(20, 15);
        let v = view(&scene, &camera);
        let mut h = History::start(4.0);
        let first = h.habituation_map(&v, 1.0);
        assert!(
            v.object
                .iter()
                .zip(&first)
                .all(|(o, &m)| m == if o.is_some() { 1.0 } else { 0.0 })
        );
        for _ in 0..4 {
            h.advance(&camera, &v);
        }
        // Four frames at 4 fps: one second, one half-life.
        let later = h.habituation_map(&v, 1.0);
        for (o, &m) in v.object.iter().zip(&later) {
            if o.is_some() {
                assert!((m - 0.5).abs() < 1e-6);
            }
        }
        assert_eq!(h.previous.map(|c| c.origin), Some(camera.origin));
        // An object never seen keeps importance 1.
        let unseen = View {
            object: vec![Some(scene.groups.len() as u32 + 3)],
            point: vec![Some(Vec3::ZERO)],
            depth: vec![1.0],
            width: 1,
            height: 1,
        };
        assert_eq!(h.habituation_map(&unseen, 1.0), vec![1.0]);
    }
}
