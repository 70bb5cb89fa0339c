//! A loose octree of spheres: the spatial index of the irradiance cache's records.
//!
//! A record influences the points within `a·R` of it, with `R` its harmonic mean distance
//! and `a` the accuracy of the lookup; radii of one cache differ by orders of magnitude (a
//! record in a corner against one in the middle of a floor). A loose octree stores a sphere
//! in the deepest node whose half-size is at least its radius and whose box holds its
//! centre; the node's box grown by its half-size on every side (its *loose* box) then holds
//! the whole sphere. A lookup visits the nodes whose loose box holds the point: a point is
//! in a sphere only if it is in the loose box of the node holding the sphere, and every
//! ancestor's loose box holds that one. Unlike a uniform grid, one index serves every
//! radius; unlike a BVH over the spheres, records can be added level by level without a
//! rebuild, which the cache's placement passes do.

use glam::Vec3;

/// Deeper nodes than this hold whatever reaches them: their boxes are 2⁻²⁰ of the root's.
const MAX_DEPTH: u32 = 20;

#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
struct Node {
    centre: Vec3,
    half: f32,
    children: [u32; 8],
    items: Vec<u32>,
}

impl Node {
    fn new(centre: Vec3, half: f32) -> Node {
        Node {
            centre,
            half,
            children: [0; 8],
            items: Vec::new(),
        }
    }

    /// Whether `p` lies in the box grown by the half-size on every side.
    fn loose_contains(&self, p: Vec3) -> bool {
        let d = (p - self.centre).abs();
        d.max_element() <= 2.0 * self.half
    }
}

/// Spheres (an item index, a centre and a radius), found by the points they contain.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Octree {
    nodes: Vec<Node>,
}

impl Octree {
    /// An empty tree over the cube of centre `centre` and half-size `half` (> 0); spheres
    /// centred outside it are held by the root.
    pub fn new(centre: Vec3, half: f32) -> Octree {
        Octree {
            nodes: vec![Node::new(centre, half.max(f32::MIN_POSITIVE))],
        }
    }

    /// Adds item `item`, the sphere of `centre` and `radius`.
    pub fn insert(&mut self, item: u32, centre: Vec3, radius: f32) {
        let mut node = 0usize;
        let mut depth = 0;
        loop {
            let n = &self.nodes[node];
            let inside = (centre - n.centre).abs().max_element() <= n.half;
            let child_half = n.half * 0.5;
            if !inside || depth >= MAX_DEPTH || child_half < radius {
                break;
            }
            let d = centre - n.centre;
            let octant = usize::from(d.x >= 0.0)
                | usize::from(d.y >= 0.0) << 1
                | usize::from(d.z >= 0.0) << 2;
            let child = n.children[octant];
            node = if child != 0 {
                child as usize
            } else {
                let offset = Vec3::new(
                    if octant & 1 != 0 {
                        child_half
                    } else {
                        -child_half
                    },
                    if octant & 2 != 0 {
                        child_half
                    } else {
                        -child_half
                    },
                    if octant & 4 != 0 {
                        child_half
                    } else {
                        -child_half
                    },
                );
                let c = Node::new(n.centre + offset, child_half);
                let index = self.nodes.len();
                self.nodes.push(c);
                self.nodes[node].children[octant] = index as u32;
                index
            };
            depth += 1;
        }
        self.nodes[node].items.push(item);
    }

    /// Calls `f` with every item whose node's loose box holds `p` (a superset of the
    /// spheres that hold it), in a fixed order.
    pub fn visit(&self, p: Vec3, mut f: impl FnMut(u32)) {
        // Depth first, children in octant order. A node is pushed only when its loose box
        // holds `p`, and at most 8 siblings wait per level of the path being followed, so
        // the stack never holds more than 8 per level: no allocation per lookup.
        let mut stack = [0u32; 8 * (MAX_DEPTH as usize + 1)];
        let mut len = 1;
        while len > 0 {
            len -= 1;
            let n = &self.nodes[stack[len] as usize];
            for &item in &n.items {
                f(item);
            }
            for &c in n.children.iter().rev() {
                if c != 0 && self.nodes[c as usize].loose_contains(p) {
                    stack[len] = c;
                    len += 1;
                }
            }
        }
    }

    /// Nodes of the tree (for tests of its shape).
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every sphere holding a point is visited, whatever the radii, on a deterministic
    /// cloud of spheres checked against a brute-force scan.
    #[test]
    fn visits_every_sphere_that_holds_the_point() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let mut tree = Octree::new(Vec3::ZERO, 1.0);
        let mut spheres = Vec::new();
        for i in 0..500 {
            let c = Vec3::new(next(), next(), next()) * 2.0 - 1.0;
            let r = 0.001 * 300f32.powf(next());
            tree.insert(i, c, r);
            spheres.push((c, r));
        }
        assert!(tree.node_count() > 50, "small spheres go deep");
        for _ in 0..2000 {
            let p = Vec3::new(next(), next(), next()) * 2.2 - 1.1;
            let mut seen = Vec::new();
            tree.visit(p, |i| seen.push(i));
            for (i, (c, r)) in spheres.iter().enumerate() {
                if (p - *c).length() <= *r {
                    assert!(
                        seen.contains(&(i as u32)),
                        "sphere {i} holds {p} but was not visited"
                    );
                }
            }
            assert!(
                seen.len() < 250,
                "a lookup visits a fraction of the spheres"
            );
        }
    }
}
