//! Prefetching of the node or leaf a ray visits next.

use super::Bvh;
use super::node::{LEAF, Node, leaf_range};
use super::packet::Packet;

/// Bytes of a cache line.
const LINE: usize = 64;
/// Bytes of a node: four cache lines, from a multiple of [`LINE`].
const NODE_BYTES: usize = 256;
/// Bytes of a packet, and the distance between consecutive ones: at most three cache lines,
/// from a multiple of 32.
const PACKET_BYTES: usize = 160;
// The offsets of `Bvh::prefetch` rest on these layouts: a node fills exactly the four cache
// lines from its start, and a leaf's packets follow each other every `PACKET_BYTES`, each
// covered by lines at 0, 64, 128 and its last byte.
const _: () = assert!(size_of::<Node>() == NODE_BYTES);
const _: () = assert!(align_of::<Node>() == LINE);
const _: () = assert!(size_of::<Packet>() == PACKET_BYTES);
const _: () = assert!(align_of::<Packet>() == 32);
const _: () = assert!(PACKET_BYTES - 1 - 2 * LINE < LINE);

impl Bvh {
    /// Starts loading the node or leaf of `reference` into the cache, for a stream ray that
    /// visits it after the other rays in flight have taken a step (see
    /// [`Bvh::intersect_stream`]). Children pushed on the stack are not prefetched: a ray's
    /// pending children are mostly never visited or visited long after, so prefetching them
    /// costs more than it saves (see `docs/perf.md`).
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
                (p, NODE_BYTES - LINE, 0)
            } else {
                let (first, count) = leaf_range(reference);
                let p = self.packets.as_ptr().wrapping_add(first) as *const i8;
                (p, PACKET_BYTES - 1, count.div_ceil(4) as usize - 1)
            };
            for offset in [0, LINE, 2 * LINE, last] {
                // SAFETY: a prefetch is only a hint: it never faults and reads nothing, so any
                // address is sound (these are within the arrays anyway).
                #[allow(unsafe_code)]
                unsafe {
                    _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(offset))
                };
            }
            for k in 1..=more {
                for offset in [0, LINE, 2 * LINE, PACKET_BYTES - 1] {
                    // SAFETY: as above: a prefetch never faults and reads nothing, whatever the
                    // address.
                    #[allow(unsafe_code)]
                    unsafe {
                        _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(PACKET_BYTES * k + offset))
                    };
                }
            }
        }
    }
}
