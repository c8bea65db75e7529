//! The four-wide tree: obvhs' binary PLOC build with spatial pre-splits and reinsertion
//! (Meister and Bittner, "Parallel locally-ordered clustering for bounding volume
//! hierarchy construction", 2018), collapsed so each node holds four children's boxes.
//!
//! A binary node becomes a four-wide node by opening, while it has fewer than four
//! children, the child of largest surface area (the one rays most often enter); a subtree
//! of at most four triangle references becomes one leaf, tested as one [`Packet`].

use glam::{Vec3, Vec3A, Vec4};
use obvhs::BvhBuildParams;
use obvhs::aabb::Aabb;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::reinsertion::ReinsertionOptimizer;
use obvhs::ploc::PlocBuilder;
use obvhs::splits::split_aabbs_preset;

use super::packet::Packet;

/// A child slot that holds nothing; its box is empty (min > max), so no ray enters it.
pub(super) const EMPTY: u32 = u32::MAX;
/// Marks a child that is a leaf: the rest of the code is the index of its packet.
pub(super) const LEAF: u32 = 1 << 31;
/// Most triangle references in a leaf: the lanes of one [`Packet`].
const LEAF_SIZE: u32 = 4;

/// Four children's boxes, axis by axis (`slabs[axis] = [min, max]`), lane by lane, and
/// what each child is: a node index, `LEAF | packet`, or [`EMPTY`].
#[derive(Debug, Clone, Copy)]
pub(super) struct Node {
    pub(super) slabs: [[Vec4; 2]; 3],
    pub(super) child: [u32; 4],
}

/// The built tree: nodes (the root first), leaf packets, and for each packet lane the
/// scene triangle it holds.
pub(super) struct Tree {
    pub(super) nodes: Vec<Node>,
    pub(super) packets: Vec<Packet>,
    pub(super) lane_triangle: Vec<[u32; 4]>,
}

impl Tree {
    pub(super) fn build(corners: &[[Vec3; 3]]) -> Self {
        let mut tree = Self { nodes: Vec::new(), packets: Vec::new(), lane_triangle: Vec::new() };
        if corners.is_empty() {
            return tree;
        }
        let bvh2 = binary_tree(corners);
        let mut references = vec![0u32; bvh2.nodes.len()];
        count_references(&bvh2, 0, &mut references);
        let collapse = Collapse { bvh2: &bvh2, references: &references, corners };
        if references[0] <= LEAF_SIZE {
            // Too few triangles for an inner node: a root whose one child is the leaf.
            let leaf = collapse.leaf(0, &mut tree);
            tree.nodes.push(node_of(&[(bvh2.nodes[0].aabb, leaf)]));
        } else {
            collapse.inner(0, &mut tree);
        }
        tree
    }
}

/// obvhs' highest-quality binary build (its "very slow" preset: pre-splits of large
/// triangles, PLOC, then reinsertion tried once for every node, the step that matters most
/// here). On the 21 000-triangle theatre it takes about 40 ms and traces incoherent rays
/// 1.5–1.8 times as fast as its "slow" preset, which reinserts a fifth of the nodes. Beyond
/// [`REINSERTED_NODES`] nodes reinsertion is tried for that many, the largest first (obvhs
/// orders its candidates by area): a building's millions of small triangles gain little
/// from it, and the build stays linear in the scene. PLOC and reinsertion run on every core
/// (obvhs' `parallel` feature); the tree does not depend on how many there are.
fn binary_tree(corners: &[[Vec3; 3]]) -> Bvh2 {
    let params = BvhBuildParams::very_slow_build();
    let triangles: Vec<obvhs::triangle::Triangle> = corners
        .iter()
        .map(|c| obvhs::triangle::Triangle { v0: c[0].into(), v1: c[1].into(), v2: c[2].into() })
        .collect();
    let mut aabbs: Vec<Aabb> = corners.iter().map(aabb_of).collect();
    let largest = aabbs.iter().map(Aabb::half_area).fold(0.0, f32::max);
    let mean = aabbs.iter().map(Aabb::half_area).sum::<f32>() / aabbs.len() as f32;
    let mut indices: Vec<u32> = (0..corners.len() as u32).collect();
    split_aabbs_preset(&mut aabbs, &mut indices, &triangles, mean, largest);
    drop(triangles);
    let mut bvh2 = PlocBuilder::with_capacity(aabbs.len()).build(
        params.ploc_search_distance,
        &aabbs,
        indices,
        params.sort_precision,
        params.search_depth_threshold,
    );
    drop(aabbs);
    bvh2.uses_spatial_splits = true;
    let ratio = params.reinsertion_batch_ratio.min(REINSERTED_NODES as f32 / bvh2.nodes.len().max(1) as f32);
    ReinsertionOptimizer::default().run(&mut bvh2, ratio, None);
    bvh2
}

/// The most nodes reinsertion is tried for.
const REINSERTED_NODES: usize = 1_000_000;

fn aabb_of(c: &[Vec3; 3]) -> Aabb {
    let (a, b, d) = (Vec3A::from(c[0]), Vec3A::from(c[1]), Vec3A::from(c[2]));
    Aabb { min: a.min(b).min(d), max: a.max(b).max(d) }
}

/// Triangle references under each binary node.
fn count_references(bvh2: &Bvh2, node: usize, out: &mut [u32]) -> u32 {
    let n = &bvh2.nodes[node];
    let count = if n.prim_count > 0 {
        debug_assert_eq!(n.prim_count, 1, "PLOC leaves hold one primitive each");
        n.prim_count
    } else {
        let first = n.first_index as usize;
        count_references(bvh2, first, out) + count_references(bvh2, first + 1, out)
    };
    out[node] = count;
    count
}

struct Collapse<'a> {
    bvh2: &'a Bvh2,
    references: &'a [u32],
    corners: &'a [[Vec3; 3]],
}

impl Collapse<'_> {
    /// Emits binary node `node` (more than four references) as a four-wide node and
    /// returns its index.
    fn inner(&self, node: usize, tree: &mut Tree) -> u32 {
        let mut children = self.children(node).to_vec();
        while children.len() < 4 {
            let widest = children
                .iter()
                .enumerate()
                .filter(|&(_, &c)| self.references[c] > LEAF_SIZE)
                .max_by(|a, b| self.area(*a.1).total_cmp(&self.area(*b.1)))
                .map(|(i, _)| i);
            let Some(i) = widest else { break };
            let [a, b] = self.children(children[i]);
            children[i] = a;
            children.push(b);
        }
        let index = tree.nodes.len();
        tree.nodes.push(node_of(&[]));
        let slots: Vec<(Aabb, u32)> = children
            .iter()
            .map(|&c| {
                let code = if self.references[c] <= LEAF_SIZE { self.leaf(c, tree) } else { self.inner(c, tree) };
                (self.bvh2.nodes[c].aabb, code)
            })
            .collect();
        tree.nodes[index] = node_of(&slots);
        index as u32
    }

    /// Emits every reference under `node` (at most four) as one packet; returns its code.
    fn leaf(&self, node: usize, tree: &mut Tree) -> u32 {
        let mut triangles = Vec::with_capacity(LEAF_SIZE as usize);
        self.gather(node, &mut triangles);
        let corners: Vec<[Vec3; 3]> = triangles.iter().map(|&t| self.corners[t as usize]).collect();
        let mut lanes = [u32::MAX; 4];
        lanes[..triangles.len()].copy_from_slice(&triangles);
        tree.packets.push(Packet::new(&corners));
        tree.lane_triangle.push(lanes);
        LEAF | (tree.packets.len() - 1) as u32
    }

    fn gather(&self, node: usize, out: &mut Vec<u32>) {
        let n = &self.bvh2.nodes[node];
        if n.prim_count > 0 {
            let first = n.first_index as usize;
            out.extend_from_slice(&self.bvh2.primitive_indices[first..first + n.prim_count as usize]);
        } else {
            let [a, b] = self.children(node);
            self.gather(a, out);
            self.gather(b, out);
        }
    }

    fn children(&self, node: usize) -> [usize; 2] {
        let first = self.bvh2.nodes[node].first_index as usize;
        [first, first + 1]
    }

    fn area(&self, node: usize) -> f32 {
        self.bvh2.nodes[node].aabb.half_area()
    }
}

/// A node of up to four `(box, code)` children; the remaining slots empty.
fn node_of(children: &[(Aabb, u32)]) -> Node {
    let mut min = [[f32::INFINITY; 4]; 3];
    let mut max = [[f32::NEG_INFINITY; 4]; 3];
    let mut child = [EMPTY; 4];
    for (slot, (aabb, code)) in children.iter().enumerate() {
        for axis in 0..3 {
            min[axis][slot] = aabb.min[axis];
            max[axis][slot] = aabb.max[axis];
        }
        child[slot] = *code;
    }
    let slab = |axis: usize| [Vec4::from_array(min[axis]), Vec4::from_array(max[axis])];
    Node { slabs: [slab(0), slab(1), slab(2)], child }
}
