//! Single-ray traversal: one ray's walk through the hierarchy, for its closest hit or any
//! hit, and the thread's traversal stacks.

use glam::{Vec3, Vec4};
use std::cell::RefCell;

use super::super::triangle::RayPrecomp;
use super::node::{BoxRay, LEAF, WIDTH, leaf_range};
use super::packet::PacketRay;
use super::stream::STREAM;
use super::{Bvh, Hit};

/// Factor on the closest hit's distance that bounds the tests for closer hits: 2⁻¹⁸ above it
/// lets through any triangle whose finished distance equals it, however the packet test's
/// scaled comparison rounds (a few ulps), so that ties can be decided by triangle index (see
/// `Walk::closest_in_leaf`).
pub(super) const TIE_SLACK: f32 = 1.0 + 1.0 / 262_144.0;

/// A stack item: a child reference with its entry distance, as
/// `near.to_bits() << 32 | reference` (entry distances are never negative or NaN, so the
/// items order like the distances).
#[inline(always)]
pub(super) fn pack(reference: u32, near: f32) -> u64 {
    (u64::from(near.to_bits()) << 32) | u64::from(reference)
}

thread_local! {
    /// The traversal stacks of the thread's rays, one per stream lane: kept between rays, so
    /// that a ray neither initialises an array nor allocates (zeroing an inline array per ray
    /// is a measurable share of a render's instructions: see `docs/perf.md`), and deep trees
    /// need no spill logic.
    static STACKS: RefCell<[Vec<u64>; STREAM]> = const { RefCell::new([const { Vec::new() }; STREAM]) };
}

/// Runs `f` with the thread's traversal stacks, or with new ones when they are in use: a
/// stream's callback may itself trace rays.
pub(super) fn with_stacks<R>(f: impl FnOnce(&mut [Vec<u64>; STREAM]) -> R) -> R {
    STACKS.with(|stacks| match stacks.try_borrow_mut() {
        Ok(mut stacks) => f(&mut stacks),
        Err(_) => f(&mut [const { Vec::new() }; STREAM]),
    })
}

/// What a step of an any-hit walk found.
pub(super) enum Step {
    More,
    Hit,
    Done,
}

/// One ray's traversal in progress: its per-ray constants, the closest hit so far and the
/// node or leaf to visit next (its pending children are on its stack).
pub(super) struct Walk {
    ray: BoxRay,
    tri: PacketRay,
    /// Bound of the box and packet tests: the segment's end until a hit is found, then the
    /// hit's distance times [`TIE_SLACK`].
    pub(super) tmax: f32,
    /// Distance of the closest hit so far (the segment's end before any).
    best_t: f32,
    /// Triangle, b1, b2 of the closest hit so far.
    best: Option<(u32, f32, f32)>,
    pub(super) current: u32,
}

impl Walk {
    #[inline(always)]
    pub(super) fn new(origin: Vec3, dir: Vec3, tmax: f32) -> Walk {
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
    pub(super) fn restart(&mut self, tmax: f32) {
        (self.tmax, self.best_t, self.best, self.current) = (tmax, tmax, None, 0);
    }

    /// Sets the ray constants for `origin + t·dir`, keeping the walk's progress.
    #[inline(always)]
    pub(super) fn prepare(&mut self, origin: Vec3, dir: Vec3) {
        self.ray = BoxRay::new(origin, dir);
        self.tri = PacketRay::new(&RayPrecomp::new(origin, dir));
    }

    #[inline(always)]
    pub(super) fn hit(&self) -> Option<Hit> {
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
    pub(super) fn closest_step(&mut self, bvh: &Bvh, stack: &mut Vec<u64>) -> bool {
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
    pub(super) fn closest_in_leaf(&mut self, bvh: &Bvh, reference: u32) {
        let (first, count) = leaf_range(reference);
        for packet in first..first + count.div_ceil(4) as usize {
            let lanes = (count - 4 * (packet - first) as u32).min(4);
            let p = &bvh.packets[packet];
            let (mask, [t, det, v, w]) = self.tri.test(p, lanes, self.tmax);
            if mask == 0 {
                continue;
            }
            // Finished as the scalar test finishes them, lane by lane the same operations.
            // In vectors, before any lane is read: divided lane by lane, each division would
            // read its operand from the stack where the vector has just been stored, and wait
            // on that store (see docs/perf.md).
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
    pub(super) fn offer(&mut self, triangle: u32, t: f32, b1: f32, b2: f32) -> bool {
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
    pub(super) fn any_step(&mut self, bvh: &Bvh, stack: &mut Vec<u64>) -> Step {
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
