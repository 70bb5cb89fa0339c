//! Bounding volume hierarchy over the scene's triangles: a binary tree built by `obvhs` (PLOC
//! and reinsertion optimisation; for small scenes also pre-splitting of large triangles),
//! then collapsed by the surface-area heuristic into an 8-wide BVH with full-precision boxes
//! stored as SIMD lanes and traversed here, with our own watertight triangle test at the
//! leaves (packets of four triangles).
//!
//! Why 8 wide: on a 1M-triangle mesh most of a ray's time is memory latency, one dependent
//! cache miss per level, and 8-wide nodes halve the levels of 4-wide ones (a random ray
//! visited 12.2 4-wide nodes); the box test of eight lanes is one AVX operation per step, or
//! two SSE ones on a build without AVX.
//!
//! Rays are traced one at a time ([`Bvh::intersect`], [`Bvh::occluded`]), as streams
//! ([`Bvh::intersect_stream`], [`Bvh::occluded_stream`]) that, on a hierarchy too large for the
//! caches, interleave the traversals of several rays so that their cache misses overlap, or,
//! when they come in coherent runs like camera rays, as beams of eight that share one
//! traversal ([`Bvh::intersect_coherent`]). All three give every ray the same closest hit:
//! the least in (distance, triangle index) order, whatever order the leaves are visited in.
//!
//! Why not obvhs's own CWBVH traversal: its 8-wide nodes store boxes quantised to bytes, and
//! decoding them costs about 300 instructions per node on SSE2 (measured with callgrind: 3 900
//! instructions per camera ray on a 1M-triangle mesh, 11 nodes per ray), and each traversal
//! zeroes a 256-byte stack. A node with `f32` boxes is tested with 18 vector operations.
//!
//! Robustness: a node is entered when the ray's slab interval [near, far] is non-empty, with
//! `far` scaled by 1 + 2γ₃ (Ize, "Robust BVH Ray Traversal", JCGT 2013), so rounding of the box
//! test never culls a box the ray touches. That is not enough on its own: the watertight
//! triangle test is conservative but not exact (Woop et al. 2013 say as much: the traversal
//! must enlarge the bounds). It works on vertices relative to the ray origin, so it may report
//! a hit up to a few ulps of max(|vertex|, |origin|) outside its triangle, and its distance
//! carries an absolute error of that size: a ray through the edge where a floor meets a wall,
//! 1e-6 from both, hit the wall at t = 2.7387e-6 while the wall's flat box spans
//! [2.73988e-6, 2.73976e-6] (empty: exactly, the ray crosses the floor first), and the hit
//! was lost. So every box is enlarged by `PAD` (2⁻²⁰) times its largest coordinate magnitude when
//! it is built, and per ray the origin is moved by `PAD`·max|origin| away from the near
//! planes and toward the far ones (equivalent to enlarging every box by that much, at no cost
//! per node). Where a direction component is zero and the origin lies on a slab plane, 0·∞
//! gives NaN; the min/max chains are ordered so a NaN lane drops out of them (that axis then
//! does not cull).

use glam::{Vec3, Vec3A, Vec4};
use obvhs::BvhBuildParams;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::builder::build_bvh2_from_tris;
use obvhs::triangle::Triangle as BvhTriangle;
use std::cell::RefCell;
use std::time::Duration;
use wide::{CmpEq, CmpGt, CmpLe, CmpLt, f32x8, i32x8};

use super::pages::on_huge_pages;
use super::triangle::RayPrecomp;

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

/// Leaf bit of a child reference; the other bits are the packet index and lane count.
const LEAF: u32 = 1 << 31;
/// A child slot with nothing in it (its box is empty, so it is never entered).
const EMPTY: u32 = u32::MAX;
/// Leaf references hold the number of triangles minus one in bits 27..31 and the first packet
/// in 0..27; a leaf of n triangles is ⌈n/4⌉ consecutive packets, all full but the last.
const LEAF_COUNT_SHIFT: u32 = 27;
const LEAF_PACKET_MASK: u32 = (1 << LEAF_COUNT_SHIFT) - 1;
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
/// Most triangles in a leaf (four packets). A leaf's packets are consecutive and prefetched
/// together, so a larger leaf costs arithmetic but no further dependent cache miss, while one
/// more node level costs a miss per ray on a mesh larger than the caches. Against a limit of
/// eight (and the cost model of [`COST_LEAF`]), this was 5-10% faster on the 1M-triangle mesh
/// and on cbox (interleaved runs of `examples/rays`).
const LEAF_MAX: u32 = 16;
/// Scenes of fewer triangles than this are built with obvhs's slow preset (see [`Bvh::build`]).
const SLOW_BUILD_BELOW: usize = 100_000;
/// Children per node.
const WIDTH: usize = 8;
/// 1 + 2γ₃ with γₙ = nu / (1 − nu), u = 2⁻²⁴ (Ize 2013), rounded up.
const FAR_SCALE: f32 = 1.000_000_4;

/// Factor on the closest hit's distance that bounds the tests for closer hits: 2⁻¹⁸ above it
/// lets through any triangle whose finished distance equals it, however the packet test's
/// scaled comparison rounds (a few ulps), so that ties can be decided by triangle index (see
/// `Walk::closest_in_leaf`).
const TIE_SLACK: f32 = 1.0 + 1.0 / 262_144.0;
/// Enlargement of the boxes for the triangle test's rounding, relative to the magnitude of
/// the coordinates: 16 u with u = 2⁻²⁴. The test's error is a few u of the vertex–origin
/// differences (one rounding in the difference, two in the shear, about four in the distance,
/// times √3 from the shear's axis); 16 u covers that with a margin and loosens a box by 1e-6
/// of its magnitude, which culls no measurably fewer nodes.
const PAD: f32 = 1.0 / 1_048_576.0;

/// A node of up to eight children: their boxes as lanes (`bounds[0]` minima, `bounds[1]`
/// maxima, each x, y, z), four cache lines per node.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct Node {
    bounds: [[[f32; WIDTH]; 3]; 2],
    /// Child reference: a node index, `LEAF | (triangles − 1) << 28 | packet`, or `EMPTY`.
    child: [u32; WIDTH],
}

/// Lanes of a node's bounds as a vector.
#[inline(always)]
fn lanes(a: &[f32; WIDTH]) -> f32x8 {
    f32x8::new(*a)
}

/// Up to four triangles as lanes (`v[vertex][axis]`), tested together; a leaf is one or two.
/// 160 bytes aligned to 32, so a packet spans at most three cache lines.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
struct Packet {
    v: [[Vec4; 3]; 3],
    /// Index of each lane's triangle in the caller's list (`u32::MAX` for an unused lane).
    /// Kept with the vertices rather than in an array of its own: reading a hit's index from
    /// a separate 4 MB array was a cache miss of its own for most rays on the 1M-triangle
    /// mesh, 15% of a random ray's time (perf).
    id: [u32; 4],
}

/// Per-ray constants of the box test.
struct BoxRay {
    /// The origin for the near planes and for the far planes, moved by [`PAD`]·max|origin| so
    /// that the interval is that much wider on both ends.
    near_origin: [f32x8; 3],
    far_origin: [f32x8; 3],
    inv: [f32x8; 3],
    /// Per axis: 1 when the direction is negative (the near plane is then the maximum).
    neg: [usize; 3],
}

impl BoxRay {
    #[inline(always)]
    fn new(origin: Vec3, dir: Vec3) -> BoxRay {
        // Along each axis the near plane's distance falls when the origin moves forward
        // (along the direction's sign) and the far plane's grows when it moves back.
        let pad = Vec3::splat(PAD * origin.abs().max_element()).copysign(dir);
        let (near, far, inv) = (origin + pad, origin - pad, dir.recip());
        BoxRay {
            near_origin: [
                f32x8::splat(near.x),
                f32x8::splat(near.y),
                f32x8::splat(near.z),
            ],
            far_origin: [
                f32x8::splat(far.x),
                f32x8::splat(far.y),
                f32x8::splat(far.z),
            ],
            inv: [
                f32x8::splat(inv.x),
                f32x8::splat(inv.y),
                f32x8::splat(inv.z),
            ],
            neg: [
                usize::from(dir.x.is_sign_negative()),
                usize::from(dir.y.is_sign_negative()),
                usize::from(dir.z.is_sign_negative()),
            ],
        }
    }

    /// Entry distances of the children and the mask of those the ray enters within
    /// (0, tmax).
    #[inline(always)]
    fn test(&self, node: &Node, tmax: f32) -> (f32x8, u32) {
        let b = &node.bounds;
        let (nx, ny, nz) = (self.neg[0] & 1, self.neg[1] & 1, self.neg[2] & 1);
        let (o, f) = (&self.near_origin, &self.far_origin);
        let near_x = (lanes(&b[nx][0]) - o[0]) * self.inv[0];
        let near_y = (lanes(&b[ny][1]) - o[1]) * self.inv[1];
        let near_z = (lanes(&b[nz][2]) - o[2]) * self.inv[2];
        let far_x = (lanes(&b[1 - nx][0]) - f[0]) * self.inv[0];
        let far_y = (lanes(&b[1 - ny][1]) - f[1]) * self.inv[1];
        let far_z = (lanes(&b[1 - nz][2]) - f[2]) * self.inv[2];
        // `a.fast_max(acc)` is the `maxps` instruction (AVX or SSE), which yields its second
        // operand `acc` when `a` is NaN, so NaN lanes fall out while `acc` never becomes NaN.
        let near = near_z.fast_max(near_y.fast_max(near_x.fast_max(f32x8::ZERO)));
        let far = far_z.fast_min(far_y.fast_min(far_x.fast_min(f32x8::splat(f32::INFINITY))))
            * f32x8::splat(FAR_SCALE);
        let far = far.fast_min(f32x8::splat(tmax));
        (near, near.cmp_le(far).move_mask() as u32)
    }
}

/// Per-ray constants of the packet triangle test: the watertight test's axis permutation and
/// shear (see [`RayPrecomp`]) as lanes.
struct PacketRay {
    /// kx, ky, kz.
    k: [usize; 3],
    /// Origin along kx, ky, kz.
    o: [Vec4; 3],
    sx: Vec4,
    sy: Vec4,
    sz: Vec4,
}

impl PacketRay {
    #[inline(always)]
    fn new(pre: &RayPrecomp) -> PacketRay {
        let (k, o, s) = pre.permutation();
        PacketRay {
            k,
            o: o.map(Vec4::splat),
            sx: Vec4::splat(s[0]),
            sy: Vec4::splat(s[1]),
            sz: Vec4::splat(s[2]),
        }
    }

    /// The watertight test of [`super::intersect_triangle`] on the first `lanes` triangles of `p`,
    /// lane for lane the same arithmetic (so the same results, bit for bit). Returns the lane
    /// mask of hits within (0, tmax) and (T, det, U·, V, W) to finish them.
    #[inline(always)]
    fn test(&self, p: &Packet, lanes: u32, tmax: f32) -> (u32, [Vec4; 4]) {
        let [kx, ky, kz] = self.k;
        // Sheared vertex: (a[kx] − sx·a[kz], a[ky] − sy·a[kz], sz·a[kz]) with a = v − origin.
        let shear = |v: &[Vec4; 3]| {
            let az = v[kz] - self.o[2];
            (
                (v[kx] - self.o[0]) - self.sx * az,
                (v[ky] - self.o[1]) - self.sy * az,
                self.sz * az,
            )
        };
        let (ax, ay, az) = shear(&p.v[0]);
        let (bx, by, bz) = shear(&p.v[1]);
        let (cx, cy, cz) = shear(&p.v[2]);
        let mut u = cx * by - cy * bx;
        let mut v = ax * cy - ay * cx;
        let mut w = bx * ay - by * ax;
        let used = (1u32 << lanes) - 1;
        let zero = Vec4::ZERO;
        let zeros = (u.cmpeq(zero) | v.cmpeq(zero) | w.cmpeq(zero)).bitmask() & used;
        if zeros != 0 {
            // Rare: decide exact zeros in double precision, lane by lane, as the scalar test.
            let sheared = [ax, ay, bx, by, cx, cy].map(|a| a.to_array());
            let mut edges = [u, v, w].map(|a| a.to_array());
            exact_edges(zeros, &sheared, &mut edges);
            [u, v, w] = edges.map(Vec4::from);
        }
        let any_neg = u.cmplt(zero) | v.cmplt(zero) | w.cmplt(zero);
        let any_pos = u.cmpgt(zero) | v.cmpgt(zero) | w.cmpgt(zero);
        let det = u + v + w;
        let t = u * az + v * bz + w * cz;
        let limit = Vec4::splat(tmax) * det;
        let front = det.cmpgt(zero) & t.cmpgt(zero) & t.cmplt(limit);
        let back = det.cmplt(zero) & t.cmplt(zero) & t.cmpgt(limit);
        let mask = ((front | back).bitmask() & !(any_neg & any_pos).bitmask()) & used;
        (mask, [t, det, v, w])
    }
}

/// The edge functions U, V, W of the lanes in `zeros` recomputed in double precision from the
/// sheared vertices `[ax, ay, bx, by, cx, cy]`, as [`super::intersect_triangle`] does when one
/// is exactly zero in single precision (an edge through the ray, where the sign decides
/// watertightness).
#[cold]
#[inline(never)]
fn exact_edges<const N: usize>(zeros: u32, sheared: &[[f32; N]; 6], edges: &mut [[f32; N]; 3]) {
    let mut m = zeros;
    while m != 0 {
        let l = m.trailing_zeros() as usize;
        m &= m - 1;
        let [ax, ay, bx, by, cx, cy] = sheared.map(|a| f64::from(a[l]));
        edges[0][l] = (cx * by - cy * bx) as f32;
        edges[1][l] = (ax * cy - ay * cx) as f32;
        edges[2][l] = (bx * ay - by * ax) as f32;
    }
}

/// A stack item: a child reference with its entry distance, as
/// `near.to_bits() << 32 | reference` (entry distances are never negative or NaN, so the
/// items order like the distances).
#[inline(always)]
fn pack(reference: u32, near: f32) -> u64 {
    (u64::from(near.to_bits()) << 32) | u64::from(reference)
}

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
    pub fn build(triangles: &[[Vec3; 3]]) -> Bvh {
        // Small scenes (rooms, a few objects: large triangles of very different sizes) get
        // obvhs's slow build, whose pre-splitting of large triangles into several tight boxes
        // cut the instructions per ray on cbox by 10-15% (callgrind, camera/random/shadow
        // sets); it costs milliseconds there. On the 1M-triangle mesh it more than doubled
        // the build time (0.8 s → 1.9 s) and made random rays no faster (4-13% slower).
        let preset = if triangles.len() < SLOW_BUILD_BELOW {
            BvhBuildParams::slow_build()
        } else {
            BvhBuildParams::medium_build()
        };
        Bvh::build_with(triangles, preset)
    }

    /// [`Bvh::build`] with the binary tree built by obvhs's `preset`.
    fn build_with(triangles: &[[Vec3; 3]], preset: BvhBuildParams) -> Bvh {
        if triangles.is_empty() {
            return Bvh {
                nodes: Vec::new(),
                packets: Vec::new(),
                interleave: false,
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
        let params = BvhBuildParams {
            max_prims_per_leaf: 4,
            ..preset
        };
        let bvh2 = build_bvh2_from_tris(&prims, params, &mut Duration::default());
        collapse(&bvh2, triangles)
    }

    /// Starts loading the node or leaf of `reference` into the cache, for a stream ray that
    /// visits it after the other rays in flight have taken a step (see
    /// [`Bvh::intersect_stream`]). Children pushed on the stack are not prefetched: that was
    /// measured 3-5% slower on meshes in the cache and no faster on the 1M-triangle mesh,
    /// where a ray's pending children are mostly never visited or visited long after.
    #[inline(always)]
    fn prefetch(&self, reference: u32) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
            // A node is four cache lines; a leaf is its packets (160 bytes each, from a
            // multiple of 32, so three lines for the first), all of them: they are tested one
            // after the other. Unrolled: this runs once per step of every stream ray.
            let (p, last, more) = if reference & LEAF == 0 {
                let p = self.nodes.as_ptr().wrapping_add(reference as usize) as *const i8;
                (p, 192, 0)
            } else {
                let (first, count) = leaf_range(reference);
                let p = self.packets.as_ptr().wrapping_add(first) as *const i8;
                (p, 159, count.div_ceil(4) as usize - 1)
            };
            for offset in [0, 64, 128, last] {
                // SAFETY: a prefetch is only a hint: it never faults and reads nothing, so any
                // address is sound (these are within the arrays anyway).
                unsafe { _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(offset)) };
            }
            for k in 1..=more {
                for offset in [0, 64, 128, 159] {
                    // SAFETY: as above.
                    unsafe { _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(160 * k + offset)) };
                }
            }
        }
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
        with_stacks(|stacks| {
            let stack = &mut stacks[0];
            stack.clear();
            let mut walk = Walk::new(origin, dir, tmax);
            while walk.closest_step(self, stack) {}
            walk.hit()
        })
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
            ray,
            |o, d, t| self.intersect(o, d, t),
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
        mut hit: impl FnMut(usize, Option<Hit>),
    ) {
        if self.nodes.is_empty() {
            (0..count).for_each(|i| hit(i, None));
            return;
        }
        with_stacks(|stacks| {
            // Reloaded in place for each run: a beam is a few kilobytes. One beam at a time:
            // the rays' cache misses are shared already, and interleaving four beams as the
            // stream interleaves rays was measured slower (1M-triangle sphere, camera rays at
            // 1024²: 7.0-7.2 against 9.0 Mrays/s; at 256² 4.0-4.1 against 4.1-4.3).
            let mut beam = Beam::new();
            let stack = &mut stacks[0];
            let mut start = 0;
            while start < count {
                let n = (count - start).min(BEAM);
                if beam.load(|k| ray(start + k), n) {
                    beam.start();
                    while beam.step(self, stack) {}
                } else {
                    for r in 0..n {
                        let walk = beam.ready(r);
                        stack.clear();
                        while walk.closest_step(self, stack) {}
                    }
                }
                for (k, walk) in beam.walks[..n].iter().enumerate() {
                    hit(start + k, walk.hit());
                }
                start += n;
            }
        });
    }

    /// True when something lies on `origin + t·dir` for 0 < t < tmax (shadow rays): stops at
    /// the first hit found, children in node order.
    pub fn occluded(&self, origin: Vec3, dir: Vec3, tmax: f32) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        with_stacks(|stacks| {
            let stack = &mut stacks[0];
            stack.clear();
            let mut walk = Walk::new(origin, dir, tmax);
            loop {
                match walk.any_step(self, stack) {
                    Step::More => {}
                    Step::Hit => return true,
                    Step::Done => return false,
                }
            }
        })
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
            ray,
            |o, d, t| self.occluded(o, d, t),
            |walk, stack| match walk.any_step(self, stack) {
                Step::More => None,
                Step::Hit => Some(true),
                Step::Done => Some(false),
            },
            &mut blocked,
        );
    }

    /// A stream of rays `0..count`: one at a time with `single` when the hierarchy is not
    /// interleaved, else through [`Bvh::interleaved`] with `step`; `done` receives each result.
    #[inline(always)]
    fn stream<R>(
        &self,
        count: usize,
        ray: impl Fn(usize) -> (Vec3, Vec3, f32),
        single: impl Fn(Vec3, Vec3, f32) -> R,
        step: impl FnMut(&mut Walk, &mut Vec<u64>) -> Option<R>,
        done: &mut impl FnMut(usize, R),
    ) {
        // An empty hierarchy never interleaves (see `set_interleave`).
        if !self.interleave {
            for i in 0..count {
                let (o, d, t) = ray(i);
                done(i, single(o, d, t));
            }
            return;
        }
        with_stacks(|stacks| self.interleaved(stacks, count, &ray, step, done));
    }

    /// Traces rays `0..count` with [`STREAM`] of them in flight: `step` advances a walk by
    /// one node or leaf and returns its result when it is over; `done` receives it. Each walk
    /// that goes on has its next node prefetched before the other walks take their steps.
    #[inline(always)]
    fn interleaved<R>(
        &self,
        stacks: &mut [Vec<u64>; STREAM],
        count: usize,
        ray: &impl Fn(usize) -> (Vec3, Vec3, f32),
        mut step: impl FnMut(&mut Walk, &mut Vec<u64>) -> Option<R>,
        done: &mut impl FnMut(usize, R),
    ) {
        // Lanes beyond `count` stay idle (`usize::MAX`); a lane whose ray ends takes the next.
        let launch = |walk: &mut Walk, stack: &mut Vec<u64>, i: usize| {
            let (o, d, t) = ray(i);
            *walk = Walk::new(o, d, t);
            stack.clear();
        };
        let mut walks: [Walk; STREAM] =
            std::array::from_fn(|_| Walk::new(Vec3::ZERO, Vec3::Z, 0.0));
        let mut index = [usize::MAX; STREAM];
        let mut next = 0;
        for (k, (walk, stack)) in walks
            .iter_mut()
            .zip(stacks.iter_mut())
            .enumerate()
            .take(count)
        {
            launch(walk, stack, k);
            index[k] = k;
            next += 1;
        }
        let mut active = next;
        while active > 0 {
            for k in 0..STREAM {
                if index[k] == usize::MAX {
                    continue;
                }
                let walk = &mut walks[k];
                let stack = &mut stacks[k];
                let Some(result) = step(walk, stack) else {
                    self.prefetch(walk.current);
                    continue;
                };
                done(index[k], result);
                if next < count {
                    launch(walk, stack, next);
                    index[k] = next;
                    next += 1;
                } else {
                    index[k] = usize::MAX;
                    active -= 1;
                }
            }
        }
    }
}

/// Hierarchies larger than this many bytes are traced by interleaving rays (see
/// [`Bvh::intersect_stream`]). Interleaving costs coherent rays their branch prediction: on a
/// 50k-triangle mesh (3.5 MB) camera rays were 30% slower interleaved and random rays 3%
/// faster; on a 200k one (14 MB) camera rays lost 15% and random rays gained 50%; on 1M
/// triangles (70 MB) both gained (20%, 140%).
const INTERLEAVE_ABOVE: usize = 8 << 20;

/// Rays in flight at once in [`Bvh::intersect_stream`] and [`Bvh::occluded_stream`].
const STREAM: usize = 16;

thread_local! {
    /// The traversal stacks of the thread's rays, one per stream lane: kept between rays, so
    /// that a ray neither initialises an array nor allocates (an inline array zeroed per ray
    /// cost 2% of a render's instructions), and deep trees need no spill logic.
    static STACKS: RefCell<[Vec<u64>; STREAM]> = const { RefCell::new([const { Vec::new() }; STREAM]) };
}

/// Runs `f` with the thread's traversal stacks, or with new ones when they are in use: a
/// stream's callback may itself trace rays.
fn with_stacks<R>(f: impl FnOnce(&mut [Vec<u64>; STREAM]) -> R) -> R {
    STACKS.with(|stacks| match stacks.try_borrow_mut() {
        Ok(mut stacks) => f(&mut stacks),
        Err(_) => f(&mut [const { Vec::new() }; STREAM]),
    })
}

/// What a step of an any-hit walk found.
enum Step {
    More,
    Hit,
    Done,
}

/// One ray's traversal in progress: its per-ray constants, the closest hit so far and the
/// node or leaf to visit next (its pending children are on its stack).
struct Walk {
    ray: BoxRay,
    tri: PacketRay,
    /// Bound of the box and packet tests: the segment's end until a hit is found, then the
    /// hit's distance times [`TIE_SLACK`].
    tmax: f32,
    /// Distance of the closest hit so far (the segment's end before any).
    best_t: f32,
    /// Triangle, b1, b2 of the closest hit so far.
    best: Option<(u32, f32, f32)>,
    current: u32,
}

impl Walk {
    #[inline(always)]
    fn new(origin: Vec3, dir: Vec3, tmax: f32) -> Walk {
        let pre = RayPrecomp::new(origin, dir);
        Walk {
            ray: BoxRay::new(origin, dir),
            tri: PacketRay::new(&pre),
            tmax,
            best_t: tmax,
            best: None,
            current: 0,
        }
    }

    /// Starts the walk over at the root with no hit, for a ray whose constants are to be set
    /// by [`Walk::prepare`].
    #[inline(always)]
    fn restart(&mut self, tmax: f32) {
        (self.tmax, self.best_t, self.best, self.current) = (tmax, tmax, None, 0);
    }

    /// Sets the ray constants for `origin + t·dir`, keeping the walk's progress.
    #[inline(always)]
    fn prepare(&mut self, origin: Vec3, dir: Vec3) {
        self.ray = BoxRay::new(origin, dir);
        self.tri = PacketRay::new(&RayPrecomp::new(origin, dir));
    }

    #[inline(always)]
    fn hit(&self) -> Option<Hit> {
        self.best.map(|(triangle, b1, b2)| Hit {
            t: self.best_t,
            triangle,
            b1,
            b2,
        })
    }

    /// Visits `current` for the closest hit and moves to the next node or leaf to visit;
    /// false when there is none (the walk is over).
    #[inline(always)]
    fn closest_step(&mut self, bvh: &Bvh, stack: &mut Vec<u64>) -> bool {
        let current = self.current;
        if current & LEAF == 0 {
            let node = &bvh.nodes[current as usize];
            let (near, mask) = self.ray.test(node, self.tmax);
            if mask != 0 {
                if mask & (mask - 1) == 0 {
                    // One child: descend without touching the stack.
                    self.current = node.child[mask.trailing_zeros() as usize];
                    return true;
                }
                // Several: the nearest is next, the others go on the stack farthest first, so
                // they come back near to far, compared as packed items (entry distance above
                // the reference).
                let near = near.to_array();
                let rest = mask & (mask - 1);
                if rest & (rest - 1) == 0 {
                    // Two, the commonest case: one comparison, no sort.
                    let (i, j) = (
                        mask.trailing_zeros() as usize,
                        rest.trailing_zeros() as usize,
                    );
                    let a = pack(node.child[i], near[i]);
                    let b = pack(node.child[j], near[j]);
                    let (first, second) = (a.min(b), a.max(b));
                    stack.push(second);
                    self.current = first as u32;
                    return true;
                }
                // More: sorted by insertion.
                let mut k = [0u64; WIDTH];
                let mut n = 0;
                let mut m = mask;
                while m != 0 {
                    let i = m.trailing_zeros() as usize;
                    m &= m - 1;
                    let item = pack(node.child[i], near[i]);
                    let mut j = n;
                    while j > 0 && k[j - 1] > item {
                        k[j] = k[j - 1];
                        j -= 1;
                    }
                    k[j] = item;
                    n += 1;
                }
                stack.extend(k[1..n].iter().rev());
                self.current = k[0] as u32;
                return true;
            }
        } else {
            self.closest_in_leaf(bvh, current);
        }
        // Next: the nearest pending child still in front of the closest hit.
        while let Some(item) = stack.pop() {
            if f32::from_bits((item >> 32) as u32) <= self.tmax {
                self.current = item as u32;
                return true;
            }
        }
        false
    }

    /// Tests the triangles of leaf `reference` for a closer hit.
    ///
    /// The closest hit is the least in (distance, triangle index) order, so that it does not
    /// depend on the order in which leaves are visited: [`Bvh::intersect_coherent`] visits them
    /// in another order than a ray alone. Hence the packet test is bounded by the closest
    /// distance times [`TIE_SLACK`], which lets through every triangle at that distance
    /// whatever the rounding of the test's scaled comparison, and the exact choice is made
    /// here on the finished distances.
    #[inline(always)]
    fn closest_in_leaf(&mut self, bvh: &Bvh, reference: u32) {
        let (first, count) = leaf_range(reference);
        for packet in first..first + count.div_ceil(4) as usize {
            let lanes = (count - 4 * (packet - first) as u32).min(4);
            let p = &bvh.packets[packet];
            let (mask, [t, det, v, w]) = self.tri.test(p, lanes, self.tmax);
            if mask == 0 {
                continue;
            }
            // Finished as the scalar test finishes them, lane by lane the same operations.
            // In vectors, before any lane is read: the division read its operand from the
            // stack where the vector had just been stored, and waited on it (perf, cbox).
            let inv = Vec4::ONE / det;
            let (t, v, w) = (
                (t * inv).to_array(),
                (v * inv).to_array(),
                (w * inv).to_array(),
            );
            let mut m = mask;
            while m != 0 {
                let l = m.trailing_zeros() as usize;
                m &= m - 1;
                self.offer(p.id[l], t[l], v[l], w[l]);
            }
        }
    }

    /// Keeps the hit of `triangle` at distance `t` with barycentrics (b1, b2) when it comes
    /// before the closest hit so far in (distance, triangle index) order; true if it does.
    #[inline(always)]
    fn offer(&mut self, triangle: u32, t: f32, b1: f32, b2: f32) -> bool {
        let closer =
            t < self.best_t || (t == self.best_t && self.best.is_some_and(|b| triangle < b.0));
        if closer {
            self.best_t = t;
            self.best = Some((triangle, b1, b2));
            self.tmax = t * TIE_SLACK;
        }
        closer
    }

    /// Visits `current` for any hit (children in node order, no distances kept) and moves to
    /// the next node or leaf to visit.
    #[inline(always)]
    fn any_step(&mut self, bvh: &Bvh, stack: &mut Vec<u64>) -> Step {
        let current = self.current;
        if current & LEAF == 0 {
            let node = &bvh.nodes[current as usize];
            let (_, mut mask) = self.ray.test(node, self.tmax);
            if mask != 0 {
                self.current = node.child[mask.trailing_zeros() as usize];
                mask &= mask - 1;
                while mask != 0 {
                    stack.push(u64::from(node.child[mask.trailing_zeros() as usize]));
                    mask &= mask - 1;
                }
                return Step::More;
            }
        } else {
            let (first, count) = leaf_range(current);
            for packet in first..first + count.div_ceil(4) as usize {
                let lanes = (count - 4 * (packet - first) as u32).min(4);
                if self.tri.test(&bvh.packets[packet], lanes, self.tmax).0 != 0 {
                    return Step::Hit;
                }
            }
        }
        match stack.pop() {
            Some(item) => {
                self.current = item as u32;
                Step::More
            }
            None => Step::Done,
        }
    }
}

/// Rays traced together by [`Bvh::intersect_coherent`]: the lanes of one box-test vector.
const BEAM: usize = 8;

const ALONE: u32 = 1;

/// Rays of a beam that must enter a leaf for it to be tested across rays.
const ACROSS_RAYS: u32 = 3;

/// Up to [`BEAM`] rays of the same direction signs sharing one traversal: their box-test
/// constants as lanes (ray k in lane k), and each ray's own walk for its triangle tests, its
/// closest hit and, once it is alone in a subtree, its own traversal.
struct Beam {
    /// The padded origins for the near and far planes (see [`BoxRay`]) times `inv`.
    near_origin: [f32x8; 3],
    far_origin: [f32x8; 3],
    inv: [f32x8; 3],
    /// Per axis: 1 when the rays' directions are negative.
    neg: [usize; 3],
    /// Each ray's test bound (its walk's `tmax`, or less where that exceeds the segment's
    /// end: see [`Beam::leaf_across_rays`]), as lanes. Kept as a vector and updated as one:
    /// assembled from lanes written one at a time, its load waited for those stores to
    /// complete (store forwarding cannot join them), on every node a beam visited.
    bound: f32x8,
    walks: [Walk; BEAM],
    /// Mask of the lanes that hold rays.
    live: u32,
    /// Whether the rays share the triangle test's axis permutation `k`; if so, `tri_o` and
    /// `tri_s` hold each ray's origin along kx, ky, kz and its shear, as lanes, and a leaf
    /// entered by several rays is tested one triangle against all of them at a time.
    shared: bool,
    k: [usize; 3],
    tri_o: [f32x8; 3],
    tri_s: [f32x8; 3],
    /// Each lane's ray (origin, direction), for its walk's constants.
    rays_in: [(Vec3, Vec3); BEAM],
    /// Mask of the walks whose ray constants are set (see [`Beam::ready`]).
    ready: u32,
    /// The node or leaf to visit next, and the rays that enter it.
    current: u32,
    rays: u32,
    /// Pending children, nearest last.
    items: Vec<BeamItem>,
}

/// A pending child of a beam's traversal: its reference, the rays that enter it and their
/// entry distances.
struct BeamItem {
    near: f32x8,
    reference: u32,
    rays: u32,
}

impl Beam {
    /// A beam of no rays, to be loaded.
    fn new() -> Beam {
        Beam {
            near_origin: [f32x8::ZERO; 3],
            far_origin: [f32x8::ZERO; 3],
            inv: [f32x8::ZERO; 3],
            neg: [0; 3],
            bound: f32x8::ZERO,
            walks: std::array::from_fn(|_| Walk::new(Vec3::ZERO, Vec3::Z, 0.0)),
            live: 0,
            shared: false,
            k: [0; 3],
            tri_o: [f32x8::ZERO; 3],
            tri_s: [f32x8::ZERO; 3],
            rays_in: [(Vec3::ZERO, Vec3::Z); BEAM],
            ready: 0,
            current: 0,
            rays: 0,
            items: Vec::new(),
        }
    }

    /// Loads rays `ray(0..n)`, `n` ≤ [`BEAM`], each with a new walk; false when their
    /// directions' signs differ or one is too nearly parallel to an axis for [`Beam::test`]
    /// (the walks are then to be traced one by one).
    ///
    /// The beam's constants are computed in vectors: the padded origins as [`BoxRay::new`]
    /// makes them (then times `inv`, for [`Beam::test`]) and the shear as [`RayPrecomp::new`]
    /// makes it, lane for lane the same operations, so the same values. A walk's own ray
    /// constants are made only when it goes on alone ([`Beam::ready`]): making all eight for
    /// every beam was a fifth of a beam's time on cbox (perf), and most beams never split.
    #[inline(always)]
    fn load(&mut self, ray: impl Fn(usize) -> (Vec3, Vec3, f32), n: usize) -> bool {
        let mut o = [[0.0f32; BEAM]; 3];
        let mut d = [[0.0f32; BEAM]; 3];
        let mut bound = [0.0f32; BEAM];
        for k in 0..BEAM {
            // Lanes beyond the run repeat its last ray; they are never live.
            let (ok, dk, t) = ray(k.min(n - 1));
            for a in 0..3 {
                o[a][k] = ok[a];
                d[a][k] = dk[a];
            }
            bound[k] = t;
            self.rays_in[k] = (ok, dk);
            if k < n {
                self.walks[k].restart(t);
            }
        }
        self.ready = 0;
        let (o, d) = (o.map(f32x8::new), d.map(f32x8::new));
        let signs = d.map(|d| d.move_mask() as u32);
        let uniform = signs.iter().all(|&s| s == 0 || s == 0xff);
        self.neg = signs.map(|s| (s & 1) as usize);
        let sign = f32x8::splat(-0.0);
        let magnitude = o[0].abs().fast_max(o[1].abs().fast_max(o[2].abs()));
        let pad = f32x8::splat(PAD) * magnitude;
        let pad = d.map(|d| pad | (d & sign));
        self.inv = d.map(|d| f32x8::ONE / d);
        self.near_origin = std::array::from_fn(|a| (o[a] + pad[a]) * self.inv[a]);
        self.far_origin = std::array::from_fn(|a| (o[a] - pad[a]) * self.inv[a]);
        // The product overflows where a direction component is tinier than |origin| /
        // f32::MAX (subnormal in a scene of unit size) but not zero: the fused slab test
        // would then see ±∞ for a finite distance and could cull the box a ray is in.
        let overflow = (0..3).fold(0, |m, a| {
            let inf = self.near_origin[a].is_inf() | self.far_origin[a].is_inf();
            m | (inf & self.inv[a].is_finite()).move_mask()
        });
        self.bound = f32x8::new(bound);
        self.live = (1 << n) - 1;
        let uniform = uniform && overflow == 0;
        self.k = RayPrecomp::axes(self.rays_in[0].1);
        // Compared as small integers: comparing the arrays went through memory and stalled
        // on store forwarding (14% of a beam's time on cbox, perf).
        let code = |k: [usize; 3]| k[0] | k[1] << 2 | k[2] << 4;
        let first = code(self.k);
        self.shared = self.rays_in[1..n]
            .iter()
            .all(|&(_, d)| code(RayPrecomp::axes(d)) == first);
        if self.shared {
            let [kx, ky, kz] = self.k;
            self.tri_o = [o[kx], o[ky], o[kz]];
            self.tri_s = [d[kx] / d[kz], d[ky] / d[kz], f32x8::ONE / d[kz]];
        }
        uniform
    }

    /// Ray `r`'s walk, with its ray constants made if they are not yet.
    #[inline(always)]
    fn ready(&mut self, r: usize) -> &mut Walk {
        if self.ready & (1 << r) == 0 {
            self.ready |= 1 << r;
            let (o, d) = self.rays_in[r];
            self.walks[r].prepare(o, d);
        }
        &mut self.walks[r]
    }

    /// Tests the triangles of leaf `reference` against the rays `rays` (at least two), one
    /// triangle against all of them at a time: per lane the arithmetic of
    /// [`PacketRay::test`], so each ray finds what its own test would.
    #[inline(always)]
    fn leaf_across_rays(&mut self, bvh: &Bvh, reference: u32, rays: u32) {
        let (first, count) = leaf_range(reference);
        let [kx, ky, kz] = self.k;
        let (o, s) = (&self.tri_o, &self.tri_s);
        let zero = f32x8::ZERO;
        for i in 0..count as usize {
            let p = &bvh.packets[first + i / 4];
            let l = i % 4;
            let shear = |v: &[Vec4; 3]| {
                let az = f32x8::splat(v[kz][l]) - o[2];
                (
                    (f32x8::splat(v[kx][l]) - o[0]) - s[0] * az,
                    (f32x8::splat(v[ky][l]) - o[1]) - s[1] * az,
                    s[2] * az,
                )
            };
            let (ax, ay, az) = shear(&p.v[0]);
            let (bx, by, bz) = shear(&p.v[1]);
            let (cx, cy, cz) = shear(&p.v[2]);
            let mut u = cx * by - cy * bx;
            let mut v = ax * cy - ay * cx;
            let mut w = bx * ay - by * ax;
            let zeros =
                (u.cmp_eq(zero) | v.cmp_eq(zero) | w.cmp_eq(zero)).move_mask() as u32 & rays;
            if zeros != 0 {
                // Rare: exact zeros decided in double precision, lane by lane, as there.
                let sheared = [ax, ay, bx, by, cx, cy].map(f32x8::to_array);
                let mut edges = [u, v, w].map(f32x8::to_array);
                exact_edges(zeros, &sheared, &mut edges);
                [u, v, w] = edges.map(f32x8::new);
            }
            let any_neg = u.cmp_lt(zero) | v.cmp_lt(zero) | w.cmp_lt(zero);
            let any_pos = u.cmp_gt(zero) | v.cmp_gt(zero) | w.cmp_gt(zero);
            let det = u + v + w;
            let t = u * az + v * bz + w * cz;
            let limit = self.bound * det;
            let front = det.cmp_gt(zero) & t.cmp_gt(zero) & t.cmp_lt(limit);
            let back = det.cmp_lt(zero) & t.cmp_lt(zero) & t.cmp_gt(limit);
            let mask = (front | back).move_mask() as u32 & !(any_neg & any_pos).move_mask() as u32;
            let mut m = mask & rays;
            if m == 0 {
                continue;
            }
            // Finished as there, in vectors (see [`Walk::closest_in_leaf`]).
            let inv = f32x8::ONE / det;
            let (t, v, w) = (t * inv, v * inv, w * inv);
            // A hit the ray's walk takes sets its bound to t·TIE_SLACK; one it refuses is
            // farther than the walk's closest, so t·TIE_SLACK is no less than the bound. The
            // least of the two is then the new bound (below the walk's `tmax` only where a
            // first hit lies within TIE_SLACK of the segment's end, and then still beyond
            // every hit the segment can have).
            let hit = lane_mask(m);
            let slack = t * f32x8::splat(TIE_SLACK);
            self.bound = self.bound.fast_min(hit.blend(slack, self.bound));
            let (t, v, w) = (t.to_array(), v.to_array(), w.to_array());
            while m != 0 {
                let r = m.trailing_zeros() as usize;
                m &= m - 1;
                self.walks[r].offer(p.id[l], t[r], v[r], w[r]);
            }
        }
    }

    /// Entry distances of child `c` of `node` for every lane, and the mask of the lanes that
    /// enter it within their bounds.
    ///
    /// [`BoxRay::test`]'s slabs as one fused multiply-add per plane, `plane·inv − origin·inv`
    /// with the product of the padded origin precomputed (4.5% fewer instructions per beam
    /// ray, callgrind, 1M-triangle sphere at 1024²). The box test need not match a lone ray's
    /// bit for bit, only never cull a box a ray's hit is in (the hits come from the triangle
    /// tests, and the closest is the same in any order of visits). The precomputed product's
    /// rounding is within the origin's padding ([`PAD`] is 16 u of the origin's magnitude);
    /// the rest rounds relative to the distance no more often than the unfused test, which
    /// [`FAR_SCALE`] covers: once fused, or, without FMA hardware, in the product (its part
    /// beyond the distance again within the padding) and the subtraction. Where a direction
    /// component is zero, that slab's distances are infinite or, where 0·∞ or ∞ − ∞ arises,
    /// NaN; NaN slabs fall out of the min/max, so that axis then culls nothing (conservative,
    /// where the unfused test culls exactly).
    #[inline(always)]
    fn test(&self, node: &Node, c: usize, bound: f32x8) -> (f32x8, u32) {
        let b = &node.bounds;
        let [nx, ny, nz] = self.neg;
        let plane = |side: usize, axis: usize| f32x8::splat(b[side][axis][c]);
        let (o, f) = (&self.near_origin, &self.far_origin);
        let near_x = plane(nx, 0).mul_sub(self.inv[0], o[0]);
        let near_y = plane(ny, 1).mul_sub(self.inv[1], o[1]);
        let near_z = plane(nz, 2).mul_sub(self.inv[2], o[2]);
        let far_x = plane(1 - nx, 0).mul_sub(self.inv[0], f[0]);
        let far_y = plane(1 - ny, 1).mul_sub(self.inv[1], f[1]);
        let far_z = plane(1 - nz, 2).mul_sub(self.inv[2], f[2]);
        let near = near_z.fast_max(near_y.fast_max(near_x.fast_max(f32x8::ZERO)));
        let far = far_z.fast_min(far_y.fast_min(far_x.fast_min(f32x8::splat(f32::INFINITY))))
            * f32x8::splat(FAR_SCALE);
        let far = far.fast_min(bound);
        (near, near.cmp_le(far).move_mask() as u32)
    }

    /// Starts the traversal of the loaded rays at the root.
    #[inline(always)]
    fn start(&mut self) {
        self.items.clear();
        (self.current, self.rays) = (0, self.live);
    }

    /// Visits `current` with the rays `rays` that enter it and moves to the next node or leaf
    /// to visit; false when there is none (every live ray's walk then holds its closest hit).
    #[inline(always)]
    fn step(&mut self, bvh: &Bvh, stack: &mut Vec<u64>) -> bool {
        let (current, rays) = (self.current, self.rays);
        if rays.count_ones() <= ALONE {
            // Few rays left here: each finishes the subtree alone, with its own stack.
            let mut m = rays;
            while m != 0 {
                let r = m.trailing_zeros() as usize;
                m &= m - 1;
                let walk = self.ready(r);
                walk.current = current;
                stack.clear();
                while walk.closest_step(bvh, stack) {}
                self.bound = lane_mask(1 << r).blend(f32x8::splat(walk.tmax), self.bound);
            }
        } else if current & LEAF == 0 {
            let node = &bvh.nodes[current as usize];
            let bound = self.bound;
            // The children some ray enters, as (key, slot) sorted near to far by the entry
            // distance of their first ray, with their distances and rays. Each is prefetched:
            // the rays of a beam mostly visit the children they enter, unlike a lone ray,
            // which culls most of the ones it pushes.
            let mut order = [0u64; WIDTH];
            let mut nears = [f32x8::ZERO; WIDTH];
            let mut masks = [0u32; WIDTH];
            let mut n = 0;
            for c in 0..WIDTH {
                if node.child[c] == EMPTY {
                    break;
                }
                let (near, mask) = self.test(node, c, bound);
                let mask = mask & rays;
                if mask == 0 {
                    continue;
                }
                bvh.prefetch(node.child[c]);
                nears[c] = near;
                masks[c] = mask;
                let key = pack(
                    c as u32,
                    near.as_array_ref()[mask.trailing_zeros() as usize],
                );
                let mut j = n;
                while j > 0 && order[j - 1] > key {
                    order[j] = order[j - 1];
                    j -= 1;
                }
                order[j] = key;
                n += 1;
            }
            if n > 0 {
                for &key in order[1..n].iter().rev() {
                    let c = key as u32 as usize;
                    self.items.push(BeamItem {
                        near: nears[c],
                        reference: node.child[c],
                        rays: masks[c],
                    });
                }
                let c = order[0] as u32 as usize;
                (self.current, self.rays) = (node.child[c], masks[c]);
                return true;
            }
        } else if self.shared && rays.count_ones() >= ACROSS_RAYS {
            self.leaf_across_rays(bvh, current, rays);
        } else {
            let mut m = rays;
            while m != 0 {
                let r = m.trailing_zeros() as usize;
                m &= m - 1;
                let walk = self.ready(r);
                walk.closest_in_leaf(bvh, current);
                let tmax = f32x8::splat(walk.tmax);
                self.bound = lane_mask(1 << r).blend(tmax, self.bound);
            }
        }
        // Next: the nearest pending child that some ray still enters before its closest hit.
        while let Some(item) = self.items.pop() {
            let still = item.near.cmp_le(self.bound).move_mask() as u32;
            if item.rays & still != 0 {
                (self.current, self.rays) = (item.reference, item.rays & still);
                return true;
            }
        }
        false
    }
}

/// The lanes of the bits of `bits` as a vector mask (all ones in lane k when bit k is set).
#[inline(always)]
fn lane_mask(bits: u32) -> f32x8 {
    // Bit k to the sign, then the sign to every bit.
    let shift = i32x8::new([31, 30, 29, 28, 27, 26, 25, 24]);
    bytemuck::cast((i32x8::splat(bits as i32) << shift) >> 31)
}

/// First packet and triangle count of a leaf reference.
#[inline(always)]
fn leaf_range(reference: u32) -> (usize, u32) {
    (
        (reference & LEAF_PACKET_MASK) as usize,
        ((reference & !LEAF) >> LEAF_COUNT_SHIFT) + 1,
    )
}

/// Relative costs for the surface-area heuristic of [`collapse`]: visiting a node, visiting a
/// leaf, and testing each of a leaf's packets. A visit of either kind is one dependent memory
/// access, which on a large mesh is most of the cost; a packet's watertight test is about the
/// arithmetic of a node's slab test. (Leaves costed at two per packet and nothing per visit
/// made trees with more levels, 5-10% slower on the 1M-triangle mesh and on cbox.)
const COST_NODE: f32 = 1.0;
const COST_LEAF: f32 = 1.0;
const COST_PACKET: f32 = 1.0;

/// How a BVH2 subtree is represented when it is given some number of child slots of a node
/// (see [`collapse`]).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Choice {
    /// One slot: a leaf of all its triangles.
    Leaf,
    /// One slot: a node of its own.
    Node,
    /// The slots are shared by its two BVH2 children, this many for the first.
    Split(u8),
    /// Fewer slots serve it best: use one less.
    Fewer,
}

/// Collapses obvhs's binary tree into nodes of [`WIDTH`] children with packet leaves,
/// choosing by the surface-area heuristic with dynamic programming over the binary tree (after
/// Ylitie, Karras and Laine, "Efficient Incoherent Ray Traversal on GPUs Through Compressed
/// Wide BVHs", HPG 2017): for every BVH2 node and every number of slots 1..=WIDTH it computes the
/// cheapest way to cover the subtree, where a leaf of n ≤ [`LEAF_MAX`] triangles costs
/// [`COST_LEAF`] + ⌈n/4⌉·[`COST_PACKET`] and a node [`COST_NODE`] plus its children, each weighted by the
/// box's surface area (the chance that a ray through the parent enters it). A greedy collapse
/// (open the largest child until the node is full) made leaves that mix a light with two walls and so span
/// the whole Cornell box: every ray then tested them.
fn collapse(bvh2: &Bvh2, triangles: &[[Vec3; 3]]) -> Bvh {
    let b2 = &bvh2.nodes;
    let n = b2.len();
    // Children before parents: obvhs stores a node's children after it, so a reverse sweep
    // over a pre-order is a post-order; an explicit order keeps this independent of that.
    let mut order = Vec::with_capacity(n);
    let mut todo = vec![0usize];
    while let Some(i) = todo.pop() {
        order.push(i);
        if !b2[i].is_leaf() {
            let f = b2[i].first_index as usize;
            todo.extend([f, f + 1]);
        }
    }
    let mut under = vec![0u32; n];
    // cost[i][s − 1], choice[i][s − 1]: the best cover of subtree i with at most s slots.
    let mut cost = vec![[f32::INFINITY; WIDTH]; n];
    let mut choice = vec![[Choice::Fewer; WIDTH]; n];
    for &i in order.iter().rev() {
        let area = b2[i].aabb.half_area().max(0.0);
        let node = &b2[i];
        if node.is_leaf() {
            under[i] = node.prim_count;
            // A BVH2 leaf cannot be opened; one too large for a leaf becomes a node of
            // packets (only a safeguard: obvhs caps leaves at four).
            let (c, ch) = if node.prim_count <= LEAF_MAX {
                let packets = node.prim_count.div_ceil(4) as f32;
                (area * (COST_LEAF + COST_PACKET * packets), Choice::Leaf)
            } else {
                let packets = node.prim_count.div_ceil(4) as f32;
                (
                    area * (COST_NODE + (COST_LEAF + COST_PACKET) * packets),
                    Choice::Node,
                )
            };
            cost[i] = [c; WIDTH];
            choice[i][0] = ch;
            continue;
        }
        let (l, r) = (node.first_index as usize, node.first_index as usize + 1);
        under[i] = under[l] + under[r];
        // With s ≥ 2 slots: share them between the children.
        let split = |s: usize| -> (f32, u8) {
            (1..s)
                .map(|j| (cost[l][j - 1] + cost[r][s - j - 1], j as u8))
                .fold((f32::INFINITY, 0), |a, b| if b.0 < a.0 { b } else { a })
        };
        let (open, _) = split(WIDTH);
        let as_node = area * COST_NODE + open;
        let as_leaf = if under[i] <= LEAF_MAX {
            area * (COST_LEAF + COST_PACKET * under[i].div_ceil(4) as f32)
        } else {
            f32::INFINITY
        };
        let mut c = [0.0f32; WIDTH];
        let mut ch = [Choice::Leaf; WIDTH];
        (c[0], ch[0]) = if as_leaf <= as_node {
            (as_leaf, Choice::Leaf)
        } else {
            (as_node, Choice::Node)
        };
        for s in 2..=WIDTH {
            let (shared, j) = split(s);
            (c[s - 1], ch[s - 1]) = if shared < c[s - 2] {
                (shared, Choice::Split(j))
            } else {
                (c[s - 2], Choice::Fewer)
            };
        }
        cost[i] = c;
        choice[i] = ch;
    }

    let empty = Node {
        bounds: [[[f32::INFINITY; WIDTH]; 3], [[f32::NEG_INFINITY; WIDTH]; 3]],
        child: [EMPTY; WIDTH],
    };
    let mut out = Bvh {
        nodes: vec![empty],
        packets: Vec::new(),
        interleave: false,
    };
    // The subtrees that take the slots of the node made from BVH2 node `i`.
    let slots_of = |i: usize| -> Vec<usize> {
        let mut slots = Vec::with_capacity(WIDTH);
        let mut todo = vec![(i, WIDTH)];
        while let Some((k, s)) = todo.pop() {
            match choice[k][s - 1] {
                _ if s == 1 => slots.push(k),
                Choice::Fewer => todo.push((k, s - 1)),
                Choice::Split(j) => {
                    let f = b2[k].first_index as usize;
                    todo.push((f + 1, s - j as usize));
                    todo.push((f, j as usize));
                }
                // Leaf or Node only name the one-slot case.
                Choice::Leaf | Choice::Node => slots.push(k),
            }
        }
        slots
    };
    // (BVH2 node, index of the 4-wide node to fill)
    let mut work = vec![(0usize, 0usize)];
    while let Some((src, dst)) = work.pop() {
        // A root that is a BVH2 leaf (a scene of a few triangles) gets a node of one lane.
        let kids = if b2[src].is_leaf() {
            vec![src]
        } else {
            slots_of(src)
        };
        let mut node = empty;
        for (lane, &k) in kids.iter().enumerate() {
            let bb = b2[k].aabb;
            set_lane(&mut node, lane, bb.min.into(), bb.max.into());
            match choice[k][0] {
                Choice::Leaf => node.child[lane] = out.subtree_leaf(bvh2, k, triangles),
                _ if !b2[k].is_leaf() => {
                    let idx = out.nodes.len();
                    out.nodes.push(empty);
                    node.child[lane] = idx as u32;
                    work.push((k, idx));
                }
                _ => {
                    // A BVH2 leaf of more than eight triangles: a node of packets of four.
                    let idx = out.nodes.len();
                    out.nodes.push(empty);
                    node.child[lane] = idx as u32;
                    let first = b2[k].first_index as usize;
                    let prims = &bvh2.primitive_indices[first..first + b2[k].prim_count as usize];
                    assert!(
                        prims.len() <= 4 * WIDTH,
                        "BVH leaf of {} triangles",
                        prims.len()
                    );
                    let mut sub = empty;
                    for (l, chunk) in prims.chunks(4).enumerate() {
                        let (lo, hi) = chunk
                            .iter()
                            .flat_map(|&p| triangles[p as usize])
                            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), v| {
                                (lo.min(v), hi.max(v))
                            });
                        set_lane(&mut sub, l, lo, hi);
                        sub.child[l] = out.leaf(chunk, triangles);
                    }
                    out.nodes[idx] = sub;
                }
            }
        }
        out.nodes[dst] = node;
    }
    Bvh {
        nodes: on_huge_pages(&out.nodes),
        packets: on_huge_pages(&out.packets),
        interleave: out.nodes.len() * size_of::<Node>() + out.packets.len() * size_of::<Packet>()
            > INTERLEAVE_ABOVE,
    }
}

/// Stores the box [lo, hi] in lane `lane` of `node`, enlarged by [`PAD`] times its largest
/// coordinate magnitude (over all axes: a flat box at x = 0 still needs room in x for the
/// rounding of its other coordinates).
fn set_lane(node: &mut Node, lane: usize, lo: Vec3, hi: Vec3) {
    let pad = PAD * lo.abs().max(hi.abs()).max_element();
    for axis in 0..3 {
        node.bounds[0][axis][lane] = lo[axis] - pad;
        node.bounds[1][axis][lane] = hi[axis] + pad;
    }
}

impl Bvh {
    /// A leaf of the triangles under BVH2 node `k` (at most [`LEAF_MAX`], in the tree's
    /// order so that each packet holds neighbours); returns its reference.
    fn subtree_leaf(&mut self, bvh2: &Bvh2, k: usize, triangles: &[[Vec3; 3]]) -> u32 {
        let mut prims = Vec::with_capacity(LEAF_MAX as usize);
        let mut todo = vec![k];
        while let Some(i) = todo.pop() {
            let n = &bvh2.nodes[i];
            let f = n.first_index as usize;
            if n.is_leaf() {
                // Pre-splitting may put pieces of one triangle under one subtree: once is enough.
                for &p in &bvh2.primitive_indices[f..f + n.prim_count as usize] {
                    if !prims.contains(&p) {
                        prims.push(p);
                    }
                }
            } else {
                todo.extend([f + 1, f]);
            }
        }
        self.leaf(&prims, triangles)
    }

    /// A leaf of `prims` (triangle indices, one to [`LEAF_MAX`]); returns its reference.
    fn leaf(&mut self, prims: &[u32], triangles: &[[Vec3; 3]]) -> u32 {
        let index = self.packets.len();
        assert!(index as u32 <= LEAF_PACKET_MASK, "too many BVH leaves");
        assert!((1..=LEAF_MAX as usize).contains(&prims.len()));
        for chunk in prims.chunks(4) {
            self.packet(chunk, triangles);
        }
        LEAF | ((prims.len() as u32 - 1) << LEAF_COUNT_SHIFT) | index as u32
    }

    /// Appends a packet of `prims` (triangle indices, at most four).
    fn packet(&mut self, prims: &[u32], triangles: &[[Vec3; 3]]) {
        let mut p = Packet {
            v: [[Vec4::ZERO; 3]; 3],
            id: [u32::MAX; 4],
        };
        for (lane, &t) in prims.iter().enumerate() {
            p.id[lane] = t;
            for (vertex, v) in triangles[t as usize].iter().enumerate() {
                for axis in 0..3 {
                    p.v[vertex][axis][lane] = v[axis];
                }
            }
        }
        self.packets.push(p);
    }
}

#[cfg(test)]
mod tests {
    use super::super::intersect_triangle;
    use super::*;
    use crate::bench::workload::{BenchRay, displaced_sphere, random_rays};
    use crate::scene::shapes::cuboid;

    /// The triangles of axis-aligned cubes, each `(min, max, inward)` on all three axes.
    fn cubes(list: &[(f32, f32, bool)]) -> Vec<[Vec3; 3]> {
        let cube = |(k, &(lo, hi, inward)): (usize, &(f32, f32, bool))| {
            cuboid(Vec3::splat(lo), Vec3::splat(hi), inward, k as u32)
        };
        list.iter()
            .enumerate()
            .flat_map(cube)
            .map(|t| t.v)
            .collect()
    }

    /// Closest hit by testing every triangle with the scalar watertight test: the least
    /// (distance, triangle index) of the hits before the segment's end.
    fn brute(tris: &[[Vec3; 3]], r: &BenchRay) -> Option<(f32, u32)> {
        let pre = RayPrecomp::new(r.origin, r.dir);
        tris.iter()
            .enumerate()
            .filter_map(|(i, t)| {
                let (t, _, _) = intersect_triangle(&pre, t[0], t[1], t[2], r.tmax)?;
                (t < r.tmax).then_some((t, i as u32))
            })
            .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
    }

    #[test]
    fn closest_and_any_hit_match_brute_force() {
        let tris = displaced_sphere(5);
        // Both presets: small scenes get pre-split triangles (one triangle in several
        // leaves), large ones not.
        for preset in [BvhBuildParams::slow_build(), BvhBuildParams::medium_build()] {
            check_against_brute_force(&tris, &Bvh::build_with(&tris, preset));
        }
        // A room of large and small triangles, where pre-splitting does split.
        let room: Vec<[Vec3; 3]> = cubes(&[(-4.0, 4.0, true), (-0.5, 0.1, false)])
            .into_iter()
            .chain(
                displaced_sphere(2)
                    .into_iter()
                    .map(|t| t.map(|v| v * 0.3 + 1.5)),
            )
            .collect();
        check_against_brute_force(&room, &Bvh::build(&room));
    }

    fn check_against_brute_force(tris: &[[Vec3; 3]], bvh: &Bvh) {
        let mut rays = random_rays(Vec3::splat(-1.3), Vec3::splat(1.3), 3000, 5);
        // Axis-parallel rays from points on box planes (0·∞ in the slab test).
        for &(o, d) in &[
            (Vec3::new(0.0, 0.0, 3.0), Vec3::NEG_Z),
            (Vec3::new(0.0, 3.0, 0.0), Vec3::NEG_Y),
            (Vec3::new(-3.0, 0.0, 0.0), Vec3::X),
            (tris[7][0] + Vec3::Z * 3.0, Vec3::NEG_Z),
            (tris[9][1] - Vec3::X * 3.0, Vec3::X),
        ] {
            rays.push(BenchRay {
                origin: o,
                dir: d,
                tmax: f32::INFINITY,
            });
        }
        for r in &rays {
            let want = brute(tris, r);
            let got = bvh.intersect(r.origin, r.dir, r.tmax);
            // The same distance and triangle: ties (rays through a vertex hit every triangle
            // around it at the same t) go to the least index whatever the traversal order.
            assert_eq!(got.map(|h| (h.t, h.triangle)), want, "ray {r:?}");
            if let Some(h) = got {
                let t = tris[h.triangle as usize];
                let pre = RayPrecomp::new(r.origin, r.dir);
                let again = intersect_triangle(&pre, t[0], t[1], t[2], r.tmax);
                assert_eq!(again, Some((h.t, h.b1, h.b2)), "ray {r:?}");
            }
            assert_eq!(bvh.occluded(r.origin, r.dir, r.tmax), want.is_some());
            if let Some((t, _)) = want {
                // Just short of the hit: nothing in the way (the hit is the closest).
                assert!(!bvh.occluded(r.origin, r.dir, t * 0.999_99));
            }
        }
        check_streams(bvh, &rays);
        check_coherent(bvh, &rays);
    }

    #[test]
    fn a_stream_callback_may_trace_rays() {
        // The callback runs while the stream holds the thread's stacks: tracing from it (one
        // ray, or a nested stream) must work and give the same answers.
        let tris = displaced_sphere(8);
        let mut bvh = Bvh::build(&tris);
        let rays = random_rays(Vec3::splat(-1.3), Vec3::splat(1.3), 200, 3);
        let ray = |i: usize| (rays[i].origin, rays[i].dir, rays[i].tmax);
        for interleave in [false, true] {
            bvh.set_interleave(interleave);
            let mut same = 0;
            bvh.intersect_stream(rays.len(), ray, |i, h| {
                let (o, d, t) = ray(i);
                let mut nested = None;
                bvh.intersect_stream(1, |_| (o, d, t), |_, n| nested = Some(n));
                assert_eq!(nested, Some(h));
                assert_eq!(bvh.intersect(o, d, t), h);
                assert_eq!(bvh.occluded(o, d, t), h.is_some());
                same += 1;
            });
            assert_eq!(same, rays.len());
        }
    }

    /// The stream traversals, interleaved or not, give every ray exactly its single-ray
    /// result, once.
    fn check_streams(bvh: &Bvh, rays: &[BenchRay]) {
        let want: Vec<Option<Hit>> = rays
            .iter()
            .map(|r| bvh.intersect(r.origin, r.dir, r.tmax))
            .collect();
        let blocked: Vec<bool> = rays
            .iter()
            .map(|r| bvh.occluded(r.origin, r.dir, r.tmax))
            .collect();
        let ray = |i: usize| (rays[i].origin, rays[i].dir, rays[i].tmax);
        // Counts below, at and above the number of rays in flight, so that lanes start empty,
        // fill exactly and refill.
        for count in [0, 1, STREAM - 1, STREAM, STREAM + 1, rays.len()] {
            for interleave in [false, true] {
                let bvh = Bvh {
                    nodes: bvh.nodes.clone(),
                    packets: bvh.packets.clone(),
                    interleave,
                };
                let mut got = vec![None; count];
                let mut seen = vec![0u32; count];
                bvh.intersect_stream(count, ray, |i, h| {
                    got[i] = h;
                    seen[i] += 1;
                });
                assert!(seen.iter().all(|&n| n == 1), "interleave {interleave}");
                assert_eq!(got, want[..count], "interleave {interleave}, {count} rays");
                let mut got = vec![None; count];
                bvh.occluded_stream(count, ray, |i, b| got[i] = Some(b));
                let got: Vec<bool> = got.into_iter().map(|b| b.expect("every ray")).collect();
                assert_eq!(
                    got,
                    blocked[..count],
                    "interleave {interleave}, {count} rays"
                );
            }
        }
    }

    /// `intersect_coherent` gives every ray exactly its single-ray result, once, in order.
    fn check_coherent(bvh: &Bvh, rays: &[BenchRay]) {
        let ray = |i: usize| (rays[i].origin, rays[i].dir, rays[i].tmax);
        // Counts around one beam and several: the last run is short, full or one ray.
        let counts = [0, 1, BEAM - 1, BEAM, BEAM + 1, 3 * BEAM + 3, rays.len()];
        for count in counts.map(|c| c.min(rays.len())) {
            let mut got = Vec::with_capacity(count);
            bvh.intersect_coherent(count, ray, |i, h| {
                assert_eq!(i, got.len(), "out of order");
                got.push(h);
            });
            assert_eq!(got.len(), count);
            for (i, (g, r)) in got.iter().zip(rays).enumerate() {
                assert_eq!(*g, bvh.intersect(r.origin, r.dir, r.tmax), "ray {i}: {r:?}");
            }
        }
    }

    /// Rays of a pinhole camera at `eye` looking at `at`: a `side`² grid of pixel centres
    /// row by row, or `side`² jittered samples per pixel of a coarser grid.
    fn camera(eye: Vec3, at: Vec3, side: u32, samples: u32) -> Vec<BenchRay> {
        let forward = (at - eye).normalize();
        let right = forward.cross(Vec3::Y).normalize();
        let up = right.cross(forward);
        let mut rays = Vec::new();
        let mut k = 0u32;
        for y in 0..side {
            for x in 0..side {
                for s in 0..samples {
                    k = k.wrapping_mul(747_796_405).wrapping_add(2_891_336_453 + s);
                    let jitter = (k >> 8) as f32 / 16_777_216.0 - 0.5;
                    let px = (x as f32 + 0.5 + jitter * 0.9) / side as f32 * 2.0 - 1.0;
                    let py = (y as f32 + 0.5 - jitter * 0.7) / side as f32 * 2.0 - 1.0;
                    rays.push(BenchRay {
                        origin: eye,
                        dir: (forward + 0.6 * (px * right + py * up)).normalize(),
                        tmax: f32::INFINITY,
                    });
                }
            }
        }
        rays
    }

    #[test]
    fn coherent_beams_give_the_single_ray_results() {
        let sphere = displaced_sphere(8);
        let room: Vec<[Vec3; 3]> = cubes(&[(-4.0, 4.0, true), (-0.5, 0.1, false)])
            .into_iter()
            .chain(sphere.iter().map(|t| t.map(|v| v * 0.3 + 1.5)))
            .collect();
        for tris in [&sphere, &room] {
            let bvh = Bvh::build(tris);
            // Views whose image centre is on an axis (direction signs change inside beams),
            // off every axis, from inside the room and from outside the sphere; pixel
            // centres, and several jittered samples per pixel.
            for (eye, at) in [
                (Vec3::new(0.0, 0.0, 3.5), Vec3::ZERO),
                (Vec3::new(2.1, 1.3, 2.9), Vec3::new(0.1, -0.2, 0.0)),
                (Vec3::new(-3.0, 2.5, -3.5), Vec3::new(1.0, -1.0, 1.0)),
            ] {
                check_coherent(&bvh, &camera(eye, at, 24, 1));
                check_coherent(&bvh, &camera(eye, at, 6, 9));
            }
            // Finite segments, some ending before the hit.
            let mut rays = camera(Vec3::new(2.1, 1.3, 2.9), Vec3::ZERO, 16, 1);
            for (i, r) in rays.iter_mut().enumerate() {
                r.tmax = 2.0 + (i % 7) as f32 * 0.5;
            }
            check_coherent(&bvh, &rays);
        }
    }

    #[test]
    fn beams_of_nearly_axis_parallel_rays_give_the_single_ray_results() {
        // Direction components of 0, a subnormal and the least normal, from origins off
        // and on the axes: the inverse is then infinite or near f32::MAX, and the origin
        // times it overflows; the beam must still find what each ray alone does.
        let room = cubes(&[(-4.0, 4.0, true), (-0.5, 0.7, false)]);
        let bvh = Bvh::build(&room);
        for tiny in [0.0, 5e-39, f32::MIN_POSITIVE, 1e-30] {
            for origin in [Vec3::new(3.0, 0.3, 0.2), Vec3::new(0.0, -3.5, 0.0)] {
                let rays: Vec<BenchRay> = (0..3 * BEAM)
                    .map(|k| {
                        let s = k as f32 / BEAM as f32 - 1.5;
                        BenchRay {
                            origin,
                            dir: Vec3::new(tiny, 0.4 + 0.1 * s, 0.9 - 0.05 * s),
                            tmax: f32::INFINITY,
                        }
                    })
                    .collect();
                for r in &rays {
                    assert!(bvh.intersect(r.origin, r.dir, r.tmax).is_some(), "{r:?}");
                }
                check_coherent(&bvh, &rays);
            }
        }
    }

    #[test]
    fn ties_go_to_the_least_triangle_index_in_every_traversal() {
        // A flat grid of unit squares, two triangles each, listed in a shuffled order; rays
        // straight down through its vertices and edge midpoints hit two to six triangles at
        // exactly the same distance.
        let n = 12;
        let mut tris = Vec::new();
        for y in 0..n {
            for x in 0..n {
                let p = |dx: i32, dy: i32| Vec3::new((x + dx) as f32, (y + dy) as f32, 0.0);
                tris.push([p(0, 0), p(1, 0), p(1, 1)]);
                tris.push([p(0, 0), p(1, 1), p(0, 1)]);
            }
        }
        let len = tris.len();
        for i in 0..len {
            tris.swap(i, (i * 7919 + 13) % len);
        }
        let bvh = Bvh::build(&tris);
        let mut rays = Vec::new();
        for y in 1..2 * n {
            for x in 1..2 * n {
                rays.push(BenchRay {
                    origin: Vec3::new(x as f32 * 0.5, y as f32 * 0.5, 3.0),
                    dir: Vec3::NEG_Z,
                    tmax: f32::INFINITY,
                });
            }
        }
        let mut ties = 0;
        for r in &rays {
            let want = brute(&tris, r).expect("the grid is hit");
            let pre = RayPrecomp::new(r.origin, r.dir);
            ties += usize::from(
                tris.iter()
                    .filter(|t| intersect_triangle(&pre, t[0], t[1], t[2], r.tmax).is_some())
                    .count()
                    > 1,
            );
            let got = bvh.intersect(r.origin, r.dir, r.tmax).expect("hit");
            assert_eq!((got.t, got.triangle), want, "ray {r:?}");
        }
        assert!(ties > rays.len() / 2, "only {ties} ties");
        check_coherent(&bvh, &rays);
        check_streams(&bvh, &rays);
    }

    #[test]
    fn box_test_keeps_a_box_whose_plane_holds_an_axis_parallel_ray() {
        // From the world origin (no padding of the origin) along +z, the ray lies in the
        // planes x = 0 and y = 0 of the boxes below: 0·∞ gives NaN on those axes, which must
        // not cull (the ray touches every box).
        let mut node = Node {
            bounds: [[[f32::INFINITY; WIDTH]; 3], [[f32::NEG_INFINITY; WIDTH]; 3]],
            child: [EMPTY; WIDTH],
        };
        let boxes = [
            (Vec3::new(0.0, -1.0, 1.0), Vec3::new(1.0, 1.0, 2.0)),
            (Vec3::new(-1.0, 0.0, 3.0), Vec3::new(0.0, 1.0, 4.0)),
            (Vec3::new(0.0, 0.0, 5.0), Vec3::new(1.0, 1.0, 6.0)),
            // Missed: beside the ray.
            (Vec3::new(0.5, 0.0, 1.0), Vec3::new(1.0, 1.0, 2.0)),
        ];
        for (lane, (lo, hi)) in boxes.iter().enumerate() {
            for axis in 0..3 {
                node.bounds[0][axis][lane] = lo[axis];
                node.bounds[1][axis][lane] = hi[axis];
            }
        }
        let ray = BoxRay::new(Vec3::ZERO, Vec3::Z);
        let (near, mask) = ray.test(&node, f32::INFINITY);
        assert_eq!(mask, 0b0111);
        assert_eq!(&near.to_array()[..3], &[1.0, 3.0, 5.0]);
    }

    #[test]
    fn hit_beside_a_flat_box_at_a_concave_edge_is_found() {
        // The ray of `tests/stress.rs` 8 ulps from a box's floor–wall edge: the triangle test
        // puts its hit on the wall, just outside the wall's flat box (see the module doc).
        let unit = cubes(&[(-1.0, 1.0, true), (-4.0, 4.0, true)]);
        // Also 1e4 times larger and away from the world origin.
        for (scale, shift) in [(1.0, Vec3::ZERO), (1e4, Vec3::new(3e4, 0.0, 0.0))] {
            let tris: Vec<[Vec3; 3]> = unit.iter().map(|t| t.map(|v| v * scale + shift)).collect();
            let r = BenchRay {
                origin: Vec3::new(0.999_999, -0.999_999, 0.95) * scale + shift,
                dir: Vec3::new(0.369_826_35, -0.369_842_32, -0.852_317_45),
                tmax: f32::INFINITY,
            };
            let bvh = Bvh::build(&tris);
            let want = brute(&tris, &r).unwrap();
            assert!(want.0 < 1e-5 * scale, "{want:?}");
            let got = bvh.intersect(r.origin, r.dir, r.tmax).map(|h| h.t);
            assert_eq!(got, Some(want.0), "scale {scale}");
            assert!(bvh.occluded(r.origin, r.dir, 1e-5 * scale));
        }
    }

    #[test]
    fn empty_and_single_triangle_scenes() {
        let empty = Bvh::build(&[]);
        assert!(
            empty
                .intersect(Vec3::ZERO, Vec3::Z, f32::INFINITY)
                .is_none()
        );
        assert!(!empty.occluded(Vec3::ZERO, Vec3::Z, 1.0));
        let one = Bvh::build(&[[
            Vec3::new(-1.0, -1.0, 1.0),
            Vec3::new(1.0, -1.0, 1.0),
            Vec3::new(0.0, 1.0, 1.0),
        ]]);
        let h = one.intersect(Vec3::ZERO, Vec3::Z, f32::INFINITY).unwrap();
        assert_eq!((h.t, h.triangle), (1.0, 0));
        assert!(one.occluded(Vec3::ZERO, Vec3::Z, 2.0));
        assert!(!one.occluded(Vec3::ZERO, Vec3::Z, 0.5));
    }
}
