//! Direct light from many lights through a cut of the light tree (Walter, Fernandez,
//! Arbree, Bala, Donikian and Greenberg 2005, "Lightcuts: a scalable approach to
//! illumination").
//!
//! A cut is a set of tree nodes that together hold every light once; each node stands for
//! its lights through one representative (see [`jnd_scene::light_tree`]). The cut starts at
//! the root and opens the node of largest bound `B` until every node's bound is below `ε`
//! of the cut's total (Walter et al.'s criterion, from Weber's law: an error below a few
//! percent of what a point receives is not seen; for lux, `ε` is far smaller), or the cut
//! holds `max_clusters` nodes. A leaf is one light and exact. Two kinds of cut:
//!
//! - **Fixed** ([`Pick::Brightest`]): a node's estimate is its brightest light's
//!   illuminance, shadow ray included, times `Σ I_max / I_max,j`. Estimate and truth both
//!   lie in `[0, B]`, so `B` bounds the node's error, and the total the cut is judged by is
//!   the sum of the estimates. The value is a fixed function of the point, as a mesh
//!   vertex's or a sensor's must be. Opening a node keeps its representative in the child
//!   that holds it, so a cut of `k` nodes casts about `k` shadow rays.
//! - **Drawn** ([`Pick::Drawn`]): the cut is judged without shadow rays, against the sum of
//!   the nodes' [`importance`] (their unshadowed illuminance, estimated at the box's centre),
//!   so it is a fixed function of the point too; then each node's light is drawn down its
//!   subtree, each child in proportion to its importance, and its contribution divided by
//!   the draw's probability (Yuksel 2019, "Stochastic lightcuts"; the importance is Conty
//!   Estevez and Kulla's). Unbiased, for a gather's hits and the final pass's samples,
//!   where a coarse cut's error becomes noise that averages away.
//!
//! The cost of a cut grows with the number of nodes opened: the lights near enough to
//! matter one by one, and the rest in large clusters of small bound, instead of one shadow
//! ray per light.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use glam::Vec3;
use jnd_image::{Rgb, luminance};
use jnd_scene::LightTree;
use jnd_scene::light_tree::Representative;

/// How far a cut goes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct CutSize {
    /// Open nodes until every node's error bound is below this fraction of the total.
    pub relative_error: f32,
    /// ... or the cut holds this many nodes.
    pub max_clusters: usize,
}

/// How each node's representative is chosen.
pub(crate) enum Pick<'a> {
    /// The node's brightest light: a fixed estimate of bounded error.
    Brightest,
    /// Drawn down the tree from uniform numbers: unbiased.
    Drawn(&'a mut dyn FnMut() -> f32),
}

/// One light's contribution at the receiver, shadow ray included: what is summed, and the
/// illuminance (lux, luminance) the cut is judged by.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Lit {
    /// What the sum is of: illuminance, or luminance towards a viewer.
    pub value: Rgb,
    /// The light's illuminance at the receiver (lux, luminance).
    pub illuminance: f32,
}

impl Lit {
    /// A contribution that is an illuminance (lux, RGB).
    pub fn illuminance(e: Rgb) -> Self {
        Self { value: e, illuminance: luminance(e) }
    }
}

/// The direct light at `p` (unit normal `n`) from the tree's lights: the sum of the cut's
/// estimates of `lit(light)`, one light's contribution with its shadow ray.
pub(crate) fn direct_from_tree(
    tree: &LightTree,
    p: Vec3,
    n: Vec3,
    size: CutSize,
    pick: Pick<'_>,
    lit: impl FnMut(u32) -> Lit,
) -> Rgb {
    match pick {
        Pick::Brightest => fixed_cut(tree, p, n, size, lit),
        Pick::Drawn(u) => drawn_cut(tree, p, n, size, u, lit),
    }
}

/// A node of a cut, ordered by its bound.
struct Open<T> {
    bound: f32,
    node: u32,
    /// What the cut knows of the node.
    known: T,
}

impl<T> PartialEq for Open<T> {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl<T> Eq for Open<T> {}
impl<T> PartialOrd for Open<T> {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl<T> Ord for Open<T> {
    fn cmp(&self, other: &Self) -> Ordering {
        self.bound.total_cmp(&other.bound).then(other.node.cmp(&self.node))
    }
}

/// A node's error bound at the receiver (0 for a leaf, which is exact); `None` when none of
/// its lights can reach it.
fn error_bound(tree: &LightTree, node: u32, p: Vec3, n: Vec3) -> Option<f32> {
    let bound = tree.illuminance_bound(node, p, n);
    (bound > 0.0).then(|| if tree.node(node).is_leaf() { 0.0 } else { bound })
}

/// The fixed cut: brightest representatives, judged by the estimates themselves.
fn fixed_cut(tree: &LightTree, p: Vec3, n: Vec3, size: CutSize, mut lit: impl FnMut(u32) -> Lit) -> Rgb {
    // A node's representative, its own contribution and the node's estimate.
    type Known = (Representative, Lit, Lit);
    let Some(root) = tree.root() else { return [0.0; 3] };
    let estimate = |node: u32, r: Representative, own: Lit| {
        let s = tree.node(node).intensity / r.intensity;
        (r, own, Lit { value: own.value.map(|x| x * s), illuminance: own.illuminance * s })
    };
    let mut cut: BinaryHeap<Open<Known>> = BinaryHeap::new();
    let mut total = 0.0f64;
    if let Some(bound) = error_bound(tree, root, p, n) {
        let r = tree.brightest(root);
        let known = estimate(root, r, lit(r.light));
        total += f64::from(known.2.illuminance);
        cut.push(Open { bound, node: root, known });
    }
    let mut done = Vec::new();
    while let Some(top) = cut.peek() {
        if f64::from(top.bound) <= f64::from(size.relative_error) * total || cut.len() + done.len() >= size.max_clusters
        {
            break;
        }
        let Open { node, known: (r, own, guess), .. } = cut.pop().expect("peeked");
        total -= f64::from(guess.illuminance);
        for child in tree.children(node).expect("a node with a bound is inner") {
            let bound = error_bound(tree, child, p, n);
            let known = if tree.contains(child, r.position) {
                estimate(child, r, own)
            } else if bound.is_some() {
                let r = tree.brightest(child);
                estimate(child, r, lit(r.light))
            } else {
                continue;
            };
            total += f64::from(known.2.illuminance);
            match bound {
                Some(bound) if bound > 0.0 => cut.push(Open { bound, node: child, known }),
                _ => done.push(known.2.value),
            }
        }
    }
    sum(done.into_iter().chain(cut.into_iter().map(|c| c.known.2.value)))
}

/// The drawn cut: chosen by bounds against importance, then one light drawn per node.
fn drawn_cut(
    tree: &LightTree,
    p: Vec3,
    n: Vec3,
    size: CutSize,
    u: &mut dyn FnMut() -> f32,
    mut lit: impl FnMut(u32) -> Lit,
) -> Rgb {
    let Some(root) = tree.root() else { return [0.0; 3] };
    // The cut's open nodes with their importance, its leaves, and its total importance.
    type Cut = (BinaryHeap<Open<f32>>, Vec<u32>, f64);
    let enter = |node: u32, (cut, leaves, total): &mut Cut| {
        let Some(bound) = error_bound(tree, node, p, n) else { return };
        let weight = importance(tree, node, p, n);
        *total += f64::from(weight);
        if bound > 0.0 {
            cut.push(Open { bound, node, known: weight });
        } else {
            leaves.push(node);
        }
    };
    let mut state: Cut = (BinaryHeap::new(), Vec::new(), 0.0);
    enter(root, &mut state);
    while let Some(top) = state.0.peek() {
        if f64::from(top.bound) <= f64::from(size.relative_error) * state.2
            || state.0.len() + state.1.len() >= size.max_clusters
        {
            break;
        }
        let Open { node, known: weight, .. } = state.0.pop().expect("peeked");
        state.2 -= f64::from(weight);
        for child in tree.children(node).expect("a node with a bound is inner") {
            enter(child, &mut state);
        }
    }
    let (cut, leaves, _) = state;
    let nodes = leaves.into_iter().chain(cut.into_iter().map(|c| c.node));
    sum(nodes.filter_map(|node| {
        let (r, probability) = tree.draw(node, u(), |c| importance(tree, c, p, n))?;
        Some(lit(r.light).value.map(|x| x / probability))
    }))
}

/// A node's unshadowed illuminance at the receiver `p` (normal `n`), estimated as
/// `Σ I_max cos / d²` towards the centre of its box (Conty Estevez and Kulla 2018,
/// "Importance sampling of many lights with adaptive tree splitting"), `d` no less than the
/// box's half-diagonal and `cos` the bound's best facing over `d`; zero exactly where the
/// bound is.
fn importance(tree: &LightTree, node: u32, p: Vec3, n: Vec3) -> f32 {
    let m = tree.node(node);
    let facing = m.facing(p, n);
    if facing <= 0.0 {
        return 0.0;
    }
    let d2 = (m.bounds.centre() - p).length_squared().max(0.25 * m.bounds.size().length_squared()).max(1e-6);
    m.intensity * (facing / d2.sqrt()).min(1.0) / d2
}

fn sum(values: impl Iterator<Item = Rgb>) -> Rgb {
    let mut total = [0.0f64; 3];
    for x in values {
        for k in 0..3 {
            total[k] += f64::from(x[k]);
        }
    }
    total.map(|x| x as f32)
}
