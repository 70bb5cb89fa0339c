//! Watertightness: rays aimed exactly at shared edges and vertices of closed meshes never pass
//! through.

mod common;

use common::u2;
use crex_runtime::Scene;
use crex_runtime::scene::builtin;
use crex_runtime::scene::shapes::icosphere;
use crex_runtime::scene::{Camera, FovAxis, Settings};
use glam::Vec3;

const CENTRE: Vec3 = Vec3::new(0.1, -0.2, 0.3);

fn sphere_scene(level: u32) -> Scene {
    let camera = Camera::look_at(Vec3::Z * 3.0, Vec3::ZERO, Vec3::Y, 40.0, FovAxis::X, 8, 8);
    Scene::new(
        "sphere",
        icosphere(CENTRE, 1.0, level, false, 0),
        vec![common::grey_diffuse()],
        camera,
        Settings::default(),
    )
    .unwrap()
}

#[test]
fn rays_at_shared_edges_and_vertices_always_hit() {
    let scene = sphere_scene(3);
    let centre = CENTRE;
    let mut rays = 0;
    for i in 0..scene.triangle_count() {
        let [a, b, c] = scene.triangle(i);
        // Points on the three edges (at several fractions) and the vertices themselves.
        let mut targets = vec![a, b, c];
        for (p, q) in [(a, b), (b, c), (c, a)] {
            for s in [0.5f32, 0.25, 1.0 / 3.0, 0.9] {
                targets.push(p + s * (q - p));
            }
        }
        for (k, target) in targets.into_iter().enumerate() {
            // From outside, within 60° of the surface normal there (a silhouette point may be
            // touched by a ray that misses the mesh otherwise), and from the centre.
            let u = u2(i as u32, k as u32);
            let n = (target - centre).normalize();
            let t1 = n.any_orthonormal_vector();
            let t2 = n.cross(t1);
            let tilt = 1.7 * ((u.x - 0.5) * t1 + (u.y - 0.5) * t2);
            let outside = target + 3.0 * (n + tilt);
            for origin in [outside, centre] {
                let dir = (target - origin).normalize();
                rays += 1;
                assert!(
                    scene.intersect(origin, dir, f32::INFINITY).is_some(),
                    "ray from {origin:?} to edge point {target:?} of triangle {i} escaped"
                );
            }
        }
    }
    assert!(rays > 30_000);
}

#[test]
fn camera_rays_through_cbox_diagonals_hit_the_wall() {
    // Each quad of the Cornell box is two triangles sharing a diagonal: a ray from the camera
    // to a point on that diagonal must stop at the quad, not fly through the gap.
    let scene = builtin::load("cbox").unwrap();
    let eye = scene.camera.origin;
    let mut tested = 0;
    for g in &scene.groups {
        let tris: Vec<[Vec3; 3]> = (g.first..g.first + g.count)
            .map(|t| scene.triangle(t))
            .collect();
        let edges = |t: &[Vec3; 3]| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])];
        for (i, t) in tris.iter().enumerate() {
            for (p, q) in edges(t) {
                // Only edges two triangles of the group share (the quads' diagonals).
                let shared = tris.iter().enumerate().any(|(j, o)| {
                    j != i
                        && edges(o)
                            .iter()
                            .any(|&(a, b)| (a, b) == (q, p) || (a, b) == (p, q))
                });
                if !shared || (t[1] - t[0]).cross(t[2] - t[0]).dot(p - eye) >= 0.0 {
                    continue;
                }
                for k in 1..200 {
                    let target = p + (k as f32 / 200.0) * (q - p);
                    let dir = (target - eye).normalize();
                    tested += 1;
                    assert!(
                        scene.intersect(eye, dir, f32::INFINITY).is_some(),
                        "gap in {} at {target:?}",
                        g.name
                    );
                }
            }
        }
    }
    assert!(tested > 1000, "only {tested} rays");
}
