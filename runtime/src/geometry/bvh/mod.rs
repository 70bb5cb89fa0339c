//! Bounding volume hierarchy over the scene's triangles: a binary tree built by `obvhs` (PLOC
//! and reinsertion optimisation; for small scenes also pre-splitting of large triangles),
//! then collapsed by the surface-area heuristic into an 8-wide BVH with full-precision boxes
//! stored as SIMD lanes and traversed here, with our own watertight triangle test at the
//! leaves (packets of four triangles).
//!
//! Why 8 wide: on a 1M-triangle mesh most of a ray's time is memory latency, one dependent
//! cache miss per level, and 8-wide nodes halve the levels of 4-wide ones; the box test of
//! eight lanes is one AVX operation per step, or two SSE ones on a build without AVX.
//!
//! Rays are traced one at a time ([`Bvh::intersect`], [`Bvh::occluded`]), as streams
//! ([`Bvh::intersect_stream`], [`Bvh::occluded_stream`]) that, on a hierarchy too large for the
//! caches, interleave the traversals of several rays so that their cache misses overlap, or,
//! when they come in coherent runs like camera rays, as beams of eight that share one
//! traversal ([`Bvh::intersect_coherent`]). All three give every ray the same closest hit:
//! the least in (distance, triangle index) order, whatever order the leaves are visited in.
//!
//! Why not obvhs's own CWBVH traversal: its 8-wide nodes store boxes quantised to bytes,
//! whose decoding costs many times the 18 vector operations that test a node of `f32` boxes,
//! and each of its traversals zeroes a 256-byte stack (the measurements are in
//! `docs/perf.md`).
//!
//! Robustness: a node is entered when the ray's slab interval [near, far] is non-empty, with
//! `far` scaled by 1 + 2γ₃ (Ize, "Robust BVH Ray Traversal", JCGT 2013), so rounding of the box
//! test never culls a box the ray touches. That is not enough on its own: the watertight
//! triangle test is conservative but not exact (Woop et al. 2013 say as much: the traversal
//! must enlarge the bounds). It works on vertices relative to the ray origin, so it may report
//! a hit up to a few ulps of max(|vertex|, |origin|) outside its triangle, and its distance
//! carries an absolute error of that size: a ray through the edge where a floor meets a wall,
//! 1e-6 from both, hits the wall at t = 2.7387e-6 while the wall's flat box spans
//! [2.73988e-6, 2.73976e-6] (empty: exactly, the ray crosses the floor first), so an exact
//! box test would lose the hit. So every box is enlarged by `PAD` (2⁻²⁰) times its largest
//! coordinate magnitude when it is built, and per ray the origin is moved by `PAD`·max|origin|
//! away from the near planes and toward the far ones (equivalent to enlarging every box by
//! that much, at no cost per node). Where a direction component is zero and the origin lies
//! on a slab plane, 0·∞ gives NaN; the min/max chains are ordered so a NaN lane drops out of
//! them (that axis then does not cull).

mod beam;
mod build;
mod node;
mod packet;
mod prefetch;
mod stream;
#[cfg(test)]
mod tests;
mod walk;

use glam::Vec3;
use obvhs::BvhBuildParams;

use build::{LEAF_MAX, SLOW_BUILD_BELOW};
use node::{LEAF_COUNT_SHIFT, LEAF_PACKET_MASK, Node};
use packet::Packet;
use walk::{Step, Walk, with_stacks};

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

/// Most triangles a [`Bvh`] can hold: leaf references address 2²⁷ packets, and a scene this
/// large is built without pre-splitting, so it has at most one packet per triangle. (At about
/// 300 bytes per triangle for the hierarchy and the scene's tables, it is also about 40 GB.)
pub const MAX_TRIANGLES: usize = 1 << LEAF_COUNT_SHIFT;
// Checked when compiling: a scene of MAX_TRIANGLES is built without pre-splitting (so it has
// at most one packet per triangle), every packet index fits the reference's packet bits, and
// the count field below the leaf bit holds LEAF_MAX − 1.
const _: () = assert!(MAX_TRIANGLES >= SLOW_BUILD_BELOW);
const _: () = assert!(MAX_TRIANGLES - 1 <= LEAF_PACKET_MASK as usize);
const _: () = assert!(LEAF_MAX - 1 < 1 << (31 - LEAF_COUNT_SHIFT));

/// An acceleration structure over a fixed triangle list.
pub struct Bvh {
    /// Node 0 is the root; empty for an empty scene.
    nodes: Vec<Node>,
    /// The leaves' triangles, four lanes per packet.
    packets: Vec<Packet>,
    /// Whether the stream traversals interleave rays (see [`Bvh::intersect_stream`]).
    interleave: bool,
}

impl Bvh {
    /// Builds the hierarchy. Triangles must have finite coordinates, and there may be at most
    /// [`MAX_TRIANGLES`] of them ([`crate::scene::Scene::new`] checks both).
    ///
    /// obvhs builds the binary tree on the threads of the current rayon pool (its `parallel`
    /// feature), so a render's loading runs on the threads it was given. The tree is the same
    /// for every number of threads: the parallel steps compute each node's candidates, costs
    /// and merges from the tree as it stands (PLOC's search chunks recompute, bit for bit,
    /// the costs a single chunk would have cached), and every sort among them is a
    /// deterministic function of its input (rayon's pattern-defeating quicksort seeds its
    /// shuffles with the length; for the radix sorts see `build::PARALLEL_BUILD_BELOW`, above
    /// which the tree is built on one thread). The `build_is_the_same_on_any_number_of_threads`
    /// test compares the nodes.
    pub fn build(triangles: &[[Vec3; 3]]) -> Bvh {
        // Small scenes (rooms, a few objects: large triangles of very different sizes) get
        // obvhs's slow build, whose pre-splitting of large triangles into several tight boxes
        // saves instructions on every ray for milliseconds of build; on a large mesh it more
        // than doubles the build time and makes rays no faster (see docs/perf.md).
        let preset = if triangles.len() < SLOW_BUILD_BELOW {
            BvhBuildParams::slow_build()
        } else {
            BvhBuildParams::medium_build()
        };
        Bvh::build_with(triangles, preset)
    }

    /// Whether [`Bvh::intersect_stream`] and [`Bvh::occluded_stream`] interleave rays: chosen
    /// by [`Bvh::build`] from the hierarchy's size.
    pub fn interleaves(&self) -> bool {
        self.interleave
    }

    /// Overrides the choice of [`Bvh::interleaves`] (for tests and measurements: results are
    /// the same either way, only the speed differs).
    pub fn set_interleave(&mut self, on: bool) {
        self.interleave = on && !self.nodes.is_empty();
    }

    /// Closest hit of `origin + t·dir` with 0 < t < tmax.
    pub fn intersect(&self, origin: Vec3, dir: Vec3, tmax: f32) -> Option<Hit> {
        if self.nodes.is_empty() {
            return None;
        }
        with_stacks(|stacks| self.closest_with(&mut stacks[0], origin, dir, tmax))
    }

    /// [`Bvh::intersect`] on a given traversal stack (non-empty hierarchy).
    #[inline(always)]
    fn closest_with(
        &self,
        stack: &mut Vec<u64>,
        origin: Vec3,
        dir: Vec3,
        tmax: f32,
    ) -> Option<Hit> {
        stack.clear();
        let mut walk = Walk::new(origin, dir, tmax);
        while walk.closest_step(self, stack) {}
        walk.hit()
    }

    /// The closest hits of many rays: `ray(i)` gives ray `i` of `0..count` as (origin,
    /// direction, tmax), and `hit(i, h)` receives its closest hit, as [`Bvh::intersect`]
    /// would return it, in no particular order of `i`.
    ///
    /// Why: on a mesh much larger than the caches most of a ray's time is spent waiting for
    /// the next node, one dependent miss per level, and a single ray has nothing else to do
    /// meanwhile. Here `STREAM` (16) rays are traced in turn, one node or leaf each, and the
    /// node a ray will visit next is prefetched before the others take their steps, so the
    /// misses of several rays overlap. Scenes whose hierarchy fits in the cache are traced one ray
    /// at a time, which costs less bookkeeping. Each ray's result is what it would be alone.
    pub fn intersect_stream(
        &self,
        count: usize,
        ray: impl Fn(usize) -> (Vec3, Vec3, f32),
        mut hit: impl FnMut(usize, Option<Hit>),
    ) {
        self.stream(
            count,
            None,
            ray,
            |stack, o, d, t| self.closest_with(stack, o, d, t),
            |walk, stack| {
                if walk.closest_step(self, stack) {
                    None
                } else {
                    Some(walk.hit())
                }
            },
            &mut hit,
        );
    }

    /// The closest hits of rays that come in coherent runs, like camera rays through
    /// adjacent pixels or the samples of one pixel: `ray(i)` gives ray `i` of `0..count` and
    /// `hit(i, h)` receives its closest hit, exactly as [`Bvh::intersect`] would return it,
    /// in order of `i`.
    ///
    /// Each run of `BEAM` (8) consecutive rays whose directions have the same signs is traced
    /// as one beam: the rays share one traversal, whose nodes are visited once for all of
    /// them and whose boxes are tested against all of them at once (one vector operation per
    /// child and slab plane instead of one per ray and plane). A leaf that `ACROSS_RAYS` (3)
    /// or more of them enter is tested one triangle at a time against all of them, when they
    /// share the triangle test's axis permutation (each ray's own test otherwise), and once a
    /// single ray is left in a subtree it goes on alone. A run of mixed signs is traced one
    /// ray at a time. Incoherent rays should use [`Bvh::intersect_stream`]: a beam of rays
    /// that part ways early pays for all of them at every node.
    pub fn intersect_coherent(
        &self,
        count: usize,
        ray: impl Fn(usize) -> (Vec3, Vec3, f32),
        hit: impl FnMut(usize, Option<Hit>),
    ) {
        self.coherent(count, ray, hit);
    }

    /// True when something lies on `origin + t·dir` for 0 < t < tmax (shadow rays): stops at
    /// the first hit found, children in node order.
    pub fn occluded(&self, origin: Vec3, dir: Vec3, tmax: f32) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        with_stacks(|stacks| self.any_with(&mut stacks[0], origin, dir, tmax))
    }

    /// [`Bvh::occluded`] on a given traversal stack (non-empty hierarchy).
    #[inline(always)]
    fn any_with(&self, stack: &mut Vec<u64>, origin: Vec3, dir: Vec3, tmax: f32) -> bool {
        stack.clear();
        let mut walk = Walk::new(origin, dir, tmax);
        loop {
            match walk.any_step(self, stack) {
                Step::More => {}
                Step::Hit => return true,
                Step::Done => return false,
            }
        }
    }

    /// [`Bvh::occluded`] for many rays, interleaved as in [`Bvh::intersect_stream`]:
    /// `blocked(i, b)` receives whether ray `i` is blocked, in no particular order of `i`.
    pub fn occluded_stream(
        &self,
        count: usize,
        ray: impl Fn(usize) -> (Vec3, Vec3, f32),
        mut blocked: impl FnMut(usize, bool),
    ) {
        self.stream(
            count,
            false,
            ray,
            |stack, o, d, t| self.any_with(stack, o, d, t),
            |walk, stack| match walk.any_step(self, stack) {
                Step::More => None,
                Step::Hit => Some(true),
                Step::Done => Some(false),
            },
            &mut blocked,
        );
    }
}
