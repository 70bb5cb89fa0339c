//! Building: obvhs's binary tree, collapsed by the surface-area heuristic into 8-wide nodes
//! with packet leaves.

use glam::{Vec3, Vec3A, Vec4};
use obvhs::BvhBuildParams;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::builder::build_bvh2_from_tris;
use obvhs::triangle::Triangle as BvhTriangle;
use std::time::Duration;

use super::super::pages::on_huge_pages;
use super::Bvh;
use super::node::{EMPTY, LEAF, LEAF_COUNT_SHIFT, LEAF_PACKET_MASK, Node, PAD, WIDTH};
use super::packet::Packet;
use super::stream::INTERLEAVE_ABOVE;

/// Most triangles in a leaf (four packets). A leaf's packets are consecutive and prefetched
/// together, so a larger leaf costs arithmetic but no further dependent cache miss, while one
/// more node level costs a miss per ray on a mesh larger than the caches (the comparison with
/// a limit of eight, under the cost model of [`COST_LEAF`], is in `docs/perf.md`).
pub(super) const LEAF_MAX: u32 = 16;
/// Scenes of fewer triangles than this are built with obvhs's slow preset (see [`Bvh::build`]).
pub(super) const SLOW_BUILD_BELOW: usize = 100_000;
/// Scenes of fewer triangles than this are built on the threads of the current pool; larger
/// ones on one thread. obvhs's reinsertion sorts its candidates with `rdst`, whose tuner picks
/// by length: below 800 000 keys only sorts whose output does not depend on the number of
/// threads (comparison sorts, single-threaded LSB and ska sorts, the stable multi-threaded LSB
/// sort), beyond that also the recombinating and regions sorts, which are unstable and cut the
/// keys into one tile per thread, so that equal costs could come out in another order on
/// another number of threads. The candidates are at most 0.4 per triangle under
/// `medium_build` (twice a tenth of at most 2n nodes), under 800 000 below this limit; under
/// `slow_build` (below [`SLOW_BUILD_BELOW`] triangles) at most 1.6 per box after
/// pre-splitting, which would take over five boxes per triangle to reach them.
pub(super) const PARALLEL_BUILD_BELOW: usize = 2_000_000;

impl Bvh {
    /// [`Bvh::build`] with the binary tree built by obvhs's `preset`.
    pub(super) fn build_with(triangles: &[[Vec3; 3]], preset: BvhBuildParams) -> Bvh {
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
        let build = || build_bvh2_from_tris(&prims, params, &mut Duration::default());
        let bvh2 = if triangles.len() < PARALLEL_BUILD_BELOW || rayon::current_num_threads() == 1 {
            build()
        } else {
            // A tree this large would reach the thread-dependent radix sorts (see
            // PARALLEL_BUILD_BELOW): build it as on one thread, whatever the pool.
            rayon::ThreadPoolBuilder::new()
                .num_threads(1)
                .build()
                .expect("a thread for the BVH build")
                .install(build)
        };
        collapse(&bvh2, triangles)
    }
}

/// Relative costs for the surface-area heuristic of [`collapse`]: visiting a node, visiting a
/// leaf, and testing each of a leaf's packets. A visit of either kind is one dependent memory
/// access, which on a large mesh is most of the cost; a packet's watertight test is about the
/// arithmetic of a node's slab test. Costing a leaf by its packets alone, with nothing per
/// visit, makes trees with more levels, which are slower (see `docs/perf.md`).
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
/// Wide BVHs", HPG 2017): for every BVH2 node and every number of slots 1..=WIDTH it computes
/// the cheapest way to cover the subtree, where a leaf of n ≤ [`LEAF_MAX`] triangles costs
/// [`COST_LEAF`] + ⌈n/4⌉·[`COST_PACKET`] and a node [`COST_NODE`] plus its children, each
/// weighted by the box's surface area (the chance that a ray through the parent enters it). A
/// greedy collapse (open the largest child until the node is full) can make leaves that mix a
/// light with two walls and so span the whole Cornell box, which every ray then tests.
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
    // (BVH2 node, index of the node to fill)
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
                    // A BVH2 leaf of more than LEAF_MAX triangles: a node of packets of four.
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
