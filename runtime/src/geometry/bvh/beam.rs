//! Beams: runs of eight coherent rays of the same direction signs that share one traversal.

use glam::{Vec3, Vec4};
use wide::{CmpEq, CmpGt, CmpLe, CmpLt, f32x8, i32x8};

use super::super::triangle::RayPrecomp;
use super::node::{EMPTY, FAR_SCALE, LEAF, Node, PAD, WIDTH, leaf_range};
use super::packet::exact_edges;
use super::walk::{TIE_SLACK, Walk, pack, with_stacks};
use super::{Bvh, Hit};

/// Rays traced together by [`Bvh::intersect_coherent`]: the lanes of one box-test vector.
pub(super) const BEAM: usize = 8;

const ALONE: u32 = 1;

/// Rays of a beam that must enter a leaf for it to be tested across rays.
const ACROSS_RAYS: u32 = 3;

impl Bvh {
    /// [`Bvh::intersect_coherent`]: each run of up to [`BEAM`] rays traced as a beam or, when
    /// [`Beam::load`] refuses it, ray by ray.
    #[inline(always)]
    pub(super) fn coherent(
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
            // the rays' cache misses are shared already, so interleaving beams as the stream
            // interleaves rays does not pay (see docs/perf.md).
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
}

/// Up to [`BEAM`] rays of the same direction signs sharing one traversal: their box-test
/// constants as lanes (ray k in lane k), and each ray's own walk for its triangle tests, its
/// closest hit and, once it is alone in a subtree, its own traversal.
struct Beam {
    /// The padded origins for the near and far planes (see [`BoxRay`]) times `inv`.
    ///
    /// [`BoxRay`]: super::node::BoxRay
    near_origin: [f32x8; 3],
    far_origin: [f32x8; 3],
    inv: [f32x8; 3],
    /// Per axis: 1 when the rays' directions are negative.
    neg: [usize; 3],
    /// Each ray's test bound (its walk's `tmax`, or less where that exceeds the segment's
    /// end: see [`Beam::leaf_across_rays`]), as lanes. Kept as a vector and updated as one:
    /// assembled from lanes written one at a time, its load would wait for those stores to
    /// complete (store forwarding cannot join them), on every node a beam visits.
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
    /// constants are made only when it goes on alone ([`Beam::ready`]): most beams never
    /// split, and making all eight for every beam is a large share of its time (see
    /// `docs/perf.md`).
    ///
    /// [`BoxRay::new`]: super::node::BoxRay::new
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
        // Compared as small integers: comparing the arrays goes through memory and stalls on
        // store forwarding (see docs/perf.md).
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
    ///
    /// [`PacketRay::test`]: super::packet::PacketRay::test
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
    /// with the product of the padded origin precomputed, which saves instructions on every
    /// beam ray (see `docs/perf.md`). The box test need not match a lone ray's bit for bit,
    /// only never cull a box a ray's hit is in (the hits come from the triangle tests, and the
    /// closest is the same in any order of visits). The precomputed product's rounding is
    /// within the origin's padding ([`PAD`] is 16 u of the origin's magnitude); the rest rounds
    /// relative to the distance no more often than the unfused test, which [`FAR_SCALE`]
    /// covers: once fused, or, without FMA hardware, in the product (its part beyond the
    /// distance again within the padding) and the subtraction. Where a direction component is
    /// zero, that slab's distances are infinite or, where 0·∞ or ∞ − ∞ arises, NaN; NaN slabs
    /// fall out of the min/max, so that axis then culls nothing (conservative, where the
    /// unfused test culls exactly).
    ///
    /// [`BoxRay::test`]: super::node::BoxRay::test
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
