//! Leaves' triangles in packets of four lanes, and the watertight triangle test of a ray
//! against a whole packet.

use glam::Vec4;

use super::super::triangle::RayPrecomp;

/// Up to four triangles as lanes (`v[vertex][axis]`), tested together; a leaf is one to four.
/// 160 bytes aligned to 32, so a packet spans at most three cache lines.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
pub(super) struct Packet {
    pub(super) v: [[Vec4; 3]; 3],
    /// Index of each lane's triangle in the caller's list (`u32::MAX` for an unused lane).
    /// Kept with the vertices rather than in an array of its own: on a mesh larger than the
    /// caches, reading a hit's index from a separate array would be a cache miss of its own
    /// for most rays (see `docs/perf.md`).
    pub(super) id: [u32; 4],
}

/// Per-ray constants of the packet triangle test: the watertight test's axis permutation and
/// shear (see [`RayPrecomp`]) as lanes.
pub(super) struct PacketRay {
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
    pub(super) fn new(pre: &RayPrecomp) -> PacketRay {
        let (k, o, s) = pre.permutation();
        PacketRay {
            k,
            o: o.map(Vec4::splat),
            sx: Vec4::splat(s[0]),
            sy: Vec4::splat(s[1]),
            sz: Vec4::splat(s[2]),
        }
    }

    /// The watertight test of [`intersect_triangle`] on the first `lanes` triangles of `p`,
    /// lane for lane the same arithmetic (so the same results, bit for bit). Returns the lane
    /// mask of hits within (0, tmax) and (T, det, U·, V, W) to finish them.
    ///
    /// [`intersect_triangle`]: super::super::intersect_triangle
    #[inline(always)]
    pub(super) fn test(&self, p: &Packet, lanes: u32, tmax: f32) -> (u32, [Vec4; 4]) {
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
/// sheared vertices `[ax, ay, bx, by, cx, cy]`, as [`intersect_triangle`] does when one is
/// exactly zero in single precision (an edge through the ray, where the sign decides
/// watertightness).
///
/// [`intersect_triangle`]: super::super::intersect_triangle
#[cold]
#[inline(never)]
pub(super) fn exact_edges<const N: usize>(
    zeros: u32,
    sheared: &[[f32; N]; 6],
    edges: &mut [[f32; N]; 3],
) {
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
