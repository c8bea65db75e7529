//! A binary tree over a scene's lights, each node bounding how much light its lights can
//! give a receiver: the structure behind lightcuts (Walter, Fernandez, Arbree, Bala,
//! Donikian and Greenberg 2005, "Lightcuts: a scalable approach to illumination").
//!
//! Every light but the directional ones has a position it shines from (a point, or an
//! emitting triangle's box) and a largest luminous intensity `I_max` (cd, luminance): a
//! point or spot light's axial intensity, an IES profile's largest candela times its tint,
//! `L A` for a Lambertian triangle of luminance `L` and area `A`. A node holds the box
//! around its lights and the sum of their `I_max`. At a receiver `p` with unit normal `n`,
//! each light's illuminance is `E_j = I_j(ω) V cos θ / d² ≤ I_max,j · n·(q − p) / |q − p|³`,
//! so a node's lights together give at most
//!
//! `E ≤ (Σ I_max) · min(1 / d_min², max(0, max_q n·(q − p)) / d_min³)`,
//!
//! `d_min` the distance from `p` to the box and `max_q n·(q − p)` the linear function's
//! largest value over it (at a corner). A cluster stands for its lights through one
//! representative: its brightest light (a fixed choice, as a cut that must bound its error
//! needs), or one drawn down the tree with probabilities the caller weighs (then the
//! estimate is unbiased whatever the cut). The cut itself — which nodes to open at a
//! receiver — is the lighting crate's.
//!
//! The tree is built top-down, each node split at the median of its lights' centres along
//! the longest side of their box, so a node's lights are neighbours and its box is tight.

use glam::Vec3;

use crate::geometry::Bounds;
use crate::light::Light;

/// A node of the [`LightTree`]: its lights, their box and their summed largest intensity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LightNode {
    /// The box around the node's lights (m).
    pub bounds: Bounds,
    /// `Σ I_max` over the node's lights (cd, luminance).
    pub intensity: f32,
    /// The node's brightest light (index into [`crate::Scene::lights`]).
    pub brightest: u32,
    first: u32,
    count: u32,
    right: u32,
}

impl LightNode {
    /// Whether the node is one light.
    pub fn is_leaf(&self) -> bool {
        self.count == 1
    }

    /// `max_q n·(q − p)` over the node's box, a linear function: each axis at its better
    /// end. At most 0 when the box lies behind the receiver's plane.
    pub fn facing(&self, p: Vec3, n: Vec3) -> f32 {
        (n * (self.bounds.min - p)).max(n * (self.bounds.max - p)).element_sum()
    }
}

/// A binary tree over the lights that have a position (all but directional ones).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LightTree {
    nodes: Vec<LightNode>,
    /// Light indices in tree order: every node's lights are one run of it.
    order: Vec<u32>,
    /// Each tree light's `I_max`, by tree position.
    intensity: Vec<f32>,
}

/// A light chosen in a node: its index, its position in the tree's order, and `I_max`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Representative {
    /// Index into [`crate::Scene::lights`].
    pub light: u32,
    /// Position in the tree's order (see [`LightTree::contains`]).
    pub position: u32,
    /// The light's largest intensity (cd, luminance).
    pub intensity: f32,
}

impl LightTree {
    /// The tree over `lights` that have a position and emit; directional lights and dark
    /// ones stay out.
    pub fn build(lights: &[Light]) -> Self {
        let mut items: Vec<(u32, Bounds, f32)> = lights
            .iter()
            .enumerate()
            .filter_map(|(i, l)| {
                let (bounds, intensity) = (l.bounds()?, l.max_intensity());
                (intensity > 0.0).then_some((i as u32, bounds, intensity))
            })
            .collect();
        let mut tree = Self::default();
        if !items.is_empty() {
            tree.nodes.reserve(2 * items.len() - 1);
            tree.split(&mut items, 0);
            tree.order = items.iter().map(|x| x.0).collect();
            tree.intensity = items.iter().map(|x| x.2).collect();
        }
        tree
    }

    fn split(&mut self, items: &mut [(u32, Bounds, f32)], first: usize) -> u32 {
        let index = self.nodes.len() as u32;
        let bounds = Bounds::around(items.iter().flat_map(|x| [x.1.min, x.1.max])).expect("a node has lights");
        let intensity = items.iter().map(|x| x.2).sum();
        let brightest = items.iter().max_by(|a, b| a.2.total_cmp(&b.2).then(b.0.cmp(&a.0))).expect("non-empty").0;
        self.nodes.push(LightNode {
            bounds,
            intensity,
            brightest,
            first: first as u32,
            count: items.len() as u32,
            right: 0,
        });
        if items.len() > 1 {
            let centres = Bounds::around(items.iter().map(|x| x.1.centre())).expect("non-empty");
            let size = centres.size();
            let axis = if size.x >= size.y && size.x >= size.z {
                0
            } else if size.y >= size.z {
                1
            } else {
                2
            };
            let half = items.len() / 2;
            items.select_nth_unstable_by(half, |a, b| {
                a.1.centre()[axis].total_cmp(&b.1.centre()[axis]).then(a.0.cmp(&b.0))
            });
            let (left, right) = items.split_at_mut(half);
            self.split(left, first);
            let right_index = self.split(right, first + half);
            self.nodes[index as usize].right = right_index;
        }
        index
    }

    /// The number of lights in the tree.
    pub fn len(&self) -> usize {
        self.order.len()
    }

    /// Whether the tree holds no light.
    pub fn is_empty(&self) -> bool {
        self.order.is_empty()
    }

    /// The root (node 0), when the tree has lights.
    pub fn root(&self) -> Option<u32> {
        (!self.nodes.is_empty()).then_some(0)
    }

    /// Node `node`.
    pub fn node(&self, node: u32) -> &LightNode {
        &self.nodes[node as usize]
    }

    /// The two children of an inner node; `None` for a leaf.
    pub fn children(&self, node: u32) -> Option<[u32; 2]> {
        let n = self.node(node);
        (!n.is_leaf()).then_some([node + 1, n.right])
    }

    /// Whether the light at tree position `position` belongs to `node`.
    pub fn contains(&self, node: u32, position: u32) -> bool {
        let n = self.node(node);
        (n.first..n.first + n.count).contains(&position)
    }

    /// The node's brightest light as its representative.
    pub fn brightest(&self, node: u32) -> Representative {
        let n = self.node(node);
        let run = n.first as usize..(n.first + n.count) as usize;
        let offset =
            self.order[run.clone()].iter().position(|&l| l == n.brightest).expect("the brightest is the node's");
        let position = (run.start + offset) as u32;
        Representative { light: n.brightest, position, intensity: self.intensity[position as usize] }
    }

    /// A light of `node` drawn from the uniform number `u` in [0, 1), down the tree, each
    /// child taken in proportion to `weight(child)`; with the probability of drawing it.
    /// `None` when both children of a node on the way weigh nothing.
    pub fn draw(&self, mut node: u32, mut u: f32, weight: impl Fn(u32) -> f32) -> Option<(Representative, f32)> {
        let mut probability = 1.0f32;
        while let Some([left, right]) = self.children(node) {
            let (l, r) = (weight(left), weight(right));
            if l + r <= 0.0 {
                return None;
            }
            let p_left = l / (l + r);
            if u < p_left {
                u /= p_left;
                (node, probability) = (left, probability * p_left);
            } else {
                u = ((u - p_left) / (1.0 - p_left)).min(1.0 - f32::EPSILON);
                (node, probability) = (right, probability * (1.0 - p_left));
            }
        }
        let position = self.node(node).first;
        let light = self.order[position as usize];
        Some((Representative { light, position, intensity: self.intensity[position as usize] }, probability))
    }

    /// An upper bound on the illuminance (lux, luminance) the node's lights give a receiver
    /// at `p` with unit normal `n`, were nothing in the way; infinite when `p` is inside
    /// the node's box.
    pub fn illuminance_bound(&self, node: u32, p: Vec3, n: Vec3) -> f32 {
        let node = self.node(node);
        let Bounds { min, max } = node.bounds;
        let d_min = (min - p).max(p - max).max(Vec3::ZERO).length();
        let facing = node.facing(p, n);
        if facing <= 0.0 {
            return 0.0;
        }
        if d_min <= 0.0 {
            return f32::INFINITY;
        }
        node.intensity * (1.0 / (d_min * d_min)).min(facing / (d_min * d_min * d_min))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::vec3;

    fn lights() -> Vec<Light> {
        (0..37)
            .map(|i| Light::Point {
                position: vec3((i % 6) as f32 * 2.0, 3.0, (i / 6) as f32 * 2.0),
                intensity: [1.0 + (i % 5) as f32; 3],
            })
            .collect()
    }

    #[test]
    fn every_node_bounds_what_its_lights_give() {
        let lights = lights();
        let tree = LightTree::build(&lights);
        assert_eq!(tree.len(), lights.len());
        let receivers =
            [(vec3(1.0, 0.0, 1.0), Vec3::Y), (vec3(20.0, 1.0, 3.0), Vec3::NEG_X), (vec3(4.0, 2.9, 4.0), Vec3::Y)];
        for (p, n) in receivers {
            for node in 0..tree.nodes.len() as u32 {
                let m = tree.node(node);
                let lit: f32 = tree.order[m.first as usize..(m.first + m.count) as usize]
                    .iter()
                    .map(|&j| {
                        let s = lights[j as usize].sample_towards(p, [0.5; 2]);
                        jnd_image::luminance(s.illuminance) * n.dot(s.direction).max(0.0)
                    })
                    .sum();
                assert!(lit <= tree.illuminance_bound(node, p, n) * 1.0001, "node {node}: {lit}");
            }
        }
        // Lights all above a receiver facing down give it nothing, and the bound says so.
        assert_eq!(tree.illuminance_bound(0, vec3(4.0, 0.0, 4.0), Vec3::NEG_Y), 0.0);
    }

    #[test]
    fn draws_follow_the_weights_and_say_their_probability() {
        let lights = lights();
        let tree = LightTree::build(&lights);
        let total: f32 = (0..lights.len()).map(|j| lights[j].max_intensity()).sum();
        assert!((tree.node(0).intensity - total).abs() < 1e-3 * total);
        let mut counts = vec![0u32; lights.len()];
        let n = 100_000;
        for i in 0..n {
            let (r, p) = tree.draw(0, (i as f32 + 0.5) / n as f32, |node| tree.node(node).intensity).unwrap();
            assert!((p - lights[r.light as usize].max_intensity() / total).abs() < 1e-5);
            assert!(tree.contains(0, r.position));
            counts[r.light as usize] += 1;
        }
        for (j, &c) in counts.iter().enumerate() {
            let expected = lights[j].max_intensity() / total;
            assert!((c as f32 / n as f32 - expected).abs() < 1e-3, "light {j}: {c}");
        }
        let b = tree.brightest(0);
        assert_eq!(b.intensity, 5.0);
        assert_eq!(tree.order[b.position as usize], b.light);
    }
}
