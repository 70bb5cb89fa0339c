//! Bounding volume hierarchy over the scene's triangles, built and traversed by `obvhs`
//! (a compressed 8-wide BVH), with our own watertight triangle test at the leaves.

use glam::{Vec3, Vec3A};
use obvhs::BvhBuildParams;
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::builder::build_cwbvh_from_tris;
use obvhs::ray::Ray as BvhRay;
use obvhs::triangle::Triangle as BvhTriangle;
use std::time::Duration;

use super::triangle::{RayPrecomp, intersect_triangle};

/// The closest hit of a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Distance along the ray, in units of its direction vector.
    pub t: f32,
    /// Index of the triangle in the order given to [`Bvh::build`].
    pub triangle: u32,
    /// Barycentric weight of the triangle's second vertex.
    pub b1: f32,
    /// Barycentric weight of the triangle's third vertex.
    pub b2: f32,
}

/// An acceleration structure over a fixed triangle list.
pub struct Bvh {
    /// `None` for an empty scene (obvhs needs at least one primitive).
    tree: Option<CwBvh>,
    /// Triangles in the BVH's leaf order, so a leaf reads contiguous memory.
    triangles: Vec<[Vec3; 3]>,
    /// Leaf slot → index in the caller's triangle list.
    original: Vec<u32>,
}

impl Bvh {
    /// Builds the hierarchy. Triangles must have finite coordinates.
    pub fn build(triangles: &[[Vec3; 3]]) -> Bvh {
        if triangles.is_empty() {
            return Bvh {
                tree: None,
                triangles: Vec::new(),
                original: Vec::new(),
            };
        }
        let prims: Vec<BvhTriangle> = triangles
            .iter()
            .map(|t| BvhTriangle {
                v0: Vec3A::from(t[0]),
                v1: Vec3A::from(t[1]),
                v2: Vec3A::from(t[2]),
            })
            .collect();
        let tree = build_cwbvh_from_tris(
            &prims,
            BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );
        let original = tree.primitive_indices.clone();
        let ordered = original.iter().map(|&i| triangles[i as usize]).collect();
        Bvh {
            tree: Some(tree),
            triangles: ordered,
            original,
        }
    }

    /// Closest hit of `origin + t·dir` with 0 < t < tmax.
    pub fn intersect(&self, origin: Vec3, dir: Vec3, tmax: f32) -> Option<Hit> {
        let tree = self.tree.as_ref()?;
        let pre = RayPrecomp::new(origin, dir);
        let mut best: Option<Hit> = None;
        let ray = BvhRay::new(Vec3A::from(origin), Vec3A::from(dir), 0.0, tmax);
        let mut record = obvhs::ray::RayHit::none();
        tree.ray_traverse(ray, &mut record, |r, slot| {
            let [v0, v1, v2] = self.triangles[slot];
            match intersect_triangle(&pre, v0, v1, v2, r.tmax) {
                Some((t, b1, b2)) => {
                    best = Some(Hit {
                        t,
                        triangle: self.original[slot],
                        b1,
                        b2,
                    });
                    t
                }
                None => f32::INFINITY,
            }
        });
        best
    }

    /// True when something lies on `origin + t·dir` for 0 < t < tmax (shadow rays).
    pub fn occluded(&self, origin: Vec3, dir: Vec3, tmax: f32) -> bool {
        let Some(tree) = self.tree.as_ref() else {
            return false;
        };
        let pre = RayPrecomp::new(origin, dir);
        let ray = BvhRay::new(Vec3A::from(origin), Vec3A::from(dir), 0.0, tmax);
        !tree.ray_traverse_miss(ray, |r, slot| {
            let [v0, v1, v2] = self.triangles[slot];
            intersect_triangle(&pre, v0, v1, v2, r.tmax).map_or(f32::INFINITY, |h| h.0)
        })
    }
}
