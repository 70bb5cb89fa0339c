//! The 8-wide node: its children's boxes as lanes, the child references, and the per-ray box
//! test of all eight children at once.

use glam::Vec3;
use wide::{CmpLe, f32x8};

/// Leaf bit of a child reference; the other bits are the packet index and lane count.
pub(super) const LEAF: u32 = 1 << 31;
/// A child slot with nothing in it (its box is empty, so it is never entered).
pub(super) const EMPTY: u32 = u32::MAX;
/// Leaf references hold the number of triangles minus one in bits 27..31 and the first packet
/// in 0..27; a leaf of n triangles is ⌈n/4⌉ consecutive packets, all full but the last.
pub(super) const LEAF_COUNT_SHIFT: u32 = 27;
pub(super) const LEAF_PACKET_MASK: u32 = (1 << LEAF_COUNT_SHIFT) - 1;

/// Children per node.
pub(super) const WIDTH: usize = 8;
/// 1 + 2γ₃ with γₙ = nu / (1 − nu), u = 2⁻²⁴ (Ize 2013), rounded up.
pub(super) const FAR_SCALE: f32 = 1.000_000_4;

/// Enlargement of the boxes for the triangle test's rounding, relative to the magnitude of
/// the coordinates: 16 u with u = 2⁻²⁴. The test's error is a few u of the vertex–origin
/// differences (one rounding in the difference, two in the shear, about four in the distance,
/// times √3 from the shear's axis); 16 u covers that with a margin and loosens a box by 1e-6
/// of its magnitude, which culls no measurably fewer nodes.
pub(super) const PAD: f32 = 1.0 / 1_048_576.0;

/// A node of up to eight children: their boxes as lanes (`bounds[0]` minima, `bounds[1]`
/// maxima, each x, y, z), four cache lines per node.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub(super) struct Node {
    pub(super) bounds: [[[f32; WIDTH]; 3]; 2],
    /// Child reference: a node index, `LEAF | (triangles − 1) << LEAF_COUNT_SHIFT | packet`, or
    /// `EMPTY`.
    pub(super) child: [u32; WIDTH],
}

/// Lanes of a node's bounds as a vector.
#[inline(always)]
fn lanes(a: &[f32; WIDTH]) -> f32x8 {
    f32x8::new(*a)
}

/// Per-ray constants of the box test.
pub(super) struct BoxRay {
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
    pub(super) fn new(origin: Vec3, dir: Vec3) -> BoxRay {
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
    pub(super) fn test(&self, node: &Node, tmax: f32) -> (f32x8, u32) {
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

/// First packet and triangle count of a leaf reference.
#[inline(always)]
pub(super) fn leaf_range(reference: u32) -> (usize, u32) {
    (
        (reference & LEAF_PACKET_MASK) as usize,
        ((reference & !LEAF) >> LEAF_COUNT_SHIFT) + 1,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
