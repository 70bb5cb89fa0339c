//! Prefetching of the node or leaf a ray visits next.

use super::Bvh;
use super::node::{LEAF, leaf_range};

impl Bvh {
    /// Starts loading the node or leaf of `reference` into the cache, for a stream ray that
    /// visits it after the other rays in flight have taken a step (see
    /// [`Bvh::intersect_stream`]). Children pushed on the stack are not prefetched: that was
    /// measured 3-5% slower on meshes in the cache and no faster on the 1M-triangle mesh,
    /// where a ray's pending children are mostly never visited or visited long after.
    #[inline(always)]
    pub(super) fn prefetch(&self, reference: u32) {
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
}
