//! Self-intersection avoidance: rays spawned from hit points with the offset origin never
//! re-hit their own surface, at any distance from the world origin, and rays spawned toward
//! the inside of a closed mesh still hit it (the offset does not jump through thin walls).

mod common;

use common::u2;
use crex_runtime::Scene;
use crex_runtime::geometry::offset_ray_origin;
use crex_runtime::scene::shapes::icosphere;
use crex_runtime::scene::{Camera, FovAxis, Settings};
use crex_runtime::shading::diffuse::cosine_hemisphere;
use crex_runtime::shading::frame::Frame;
use glam::Vec3;

fn sphere_at(centre: Vec3, radius: f32) -> Scene {
    let camera = Camera::look_at(
        centre + Vec3::Z * 3.0,
        centre,
        Vec3::Y,
        40.0,
        FovAxis::X,
        8,
        8,
    );
    Scene::new(
        "sphere",
        icosphere(centre, radius, 3, false, 0),
        vec![common::grey_diffuse()],
        camera,
        Settings::default(),
    )
    .unwrap()
}

#[test]
fn spawned_rays_never_rehit_their_surface() {
    for (k, &(centre, radius)) in [
        (Vec3::ZERO, 1.0f32),
        (Vec3::new(0.01, -0.02, 0.03), 0.01),
        (Vec3::new(300.0, -200.0, 100.0), 2.0),
        (Vec3::new(-2.0e4, 1.0e4, 3.0e4), 50.0),
    ]
    .iter()
    .enumerate()
    {
        let scene = sphere_at(centre, radius);
        let mut stream = 1000 * k as u32;
        for i in 0..2000u32 {
            stream += 1;
            // A hit on the sphere from a ray shot at it from outside.
            let u = u2(stream, i);
            let target = centre
                + radius
                    * Frame::from_normal(Vec3::Z)
                        .to_world((2.0 * cosine_hemisphere(u) - Vec3::Z).normalize_or(Vec3::Z));
            let from = centre + (target - centre).normalize() * radius * 4.0;
            let dir = (target - from).normalize();
            let Some(hit) = scene.intersect(from, dir, f32::INFINITY) else {
                panic!("aimed ray missed");
            };
            let si = scene.surface(&hit);
            let frame = Frame::from_normal(si.ng);
            // Outward: the convex mesh must not be hit again.
            let out = frame.to_world(cosine_hemisphere(u2(stream, i + 7777)));
            let o = offset_ray_origin(si.p, si.ng, si.scale);
            assert!(
                scene.intersect(o, out, f32::INFINITY).is_none(),
                "sphere {k}: outward ray re-hit the surface"
            );
            // Inward: it must hit the far side, not its own triangle.
            let inward = -out;
            let o = offset_ray_origin(si.p, -si.ng, si.scale);
            let again = scene
                .intersect(o, inward, f32::INFINITY)
                .expect("inward ray escaped the closed mesh");
            assert_ne!(
                again.triangle, hit.triangle,
                "sphere {k}: inward ray re-hit its own triangle at t = {}",
                again.t
            );
        }
    }
}
