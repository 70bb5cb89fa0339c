//! Ray–scene intersection: a BVH over the scene's triangles ([`bvh`]), a watertight
//! ray–triangle test ([`triangle`]) and self-intersection avoidance for spawned rays
//! ([`offset`]); the ray-throughput benchmark workloads are in [`crate::bench::workload`].

pub mod bvh;
pub mod offset;
mod pages;
pub mod triangle;

pub use bvh::{Bvh, Hit, MAX_TRIANGLES};
pub use offset::{SurfaceOffset, offset_ray_origin, triangle_scale};
pub(crate) use pages::on_huge_pages;
pub use triangle::{RayPrecomp, intersect_triangle};
