//! Which configurations are neighbours (Algorithm 2's FindNeighborPoses).
//!
//! Distance: the Euclidean norm of `[x, y, z, L·roll, L·pitch, L·yaw]` with `L` the platform radius, so that
//! a rotation counts like the displacement it gives a platform anchor (0.05 rad ≙ 5 mm on the default
//! robot). Neighbours are every pair (the paper's roadmap: each configuration tried against all others),
//! the pairs within a radius, or the k nearest of each node (a kd-tree, for large roadmaps).

use crate::kinematics::Pose;
use kiddo::{KdTree, SquaredEuclidean};

/// How neighbours are chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Neighbours {
    /// Every other node.
    All,
    /// The nodes within this distance (scaled metres: rotations times the characteristic length).
    Radius(f64),
    /// This many nearest nodes.
    Nearest(usize),
}

/// The weighted coordinates of a pose.
pub fn coordinates(pose: &Pose, length: f64) -> [f64; 6] {
    let p = pose.to_array();
    [p[0], p[1], p[2], length * p[3], length * p[4], length * p[5]]
}

/// The neighbour distance between two poses.
pub fn distance(a: &Pose, b: &Pose, length: f64) -> f64 {
    let (x, y) = (coordinates(a, length), coordinates(b, length));
    x.iter().zip(&y).map(|(u, v)| (u - v) * (u - v)).sum::<f64>().sqrt()
}

/// The neighbour pairs `(i, j)`, `i < j`, sorted, without duplicates.
pub fn neighbour_pairs(poses: &[Pose], length: f64, how: Neighbours) -> Vec<(usize, usize)> {
    let n = poses.len();
    let mut pairs: Vec<(usize, usize)> = match how {
        Neighbours::All => (0..n).flat_map(|i| (i + 1..n).map(move |j| (i, j))).collect(),
        Neighbours::Radius(r) => (0..n)
            .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
            .filter(|&(i, j)| distance(&poses[i], &poses[j], length) <= r)
            .collect(),
        Neighbours::Nearest(k) => {
            let tree = tree_of(poses, length);
            let mut v = Vec::with_capacity(n * k);
            for (i, p) in poses.iter().enumerate() {
                for nn in tree.nearest_n::<SquaredEuclidean>(&coordinates(p, length), k + 1) {
                    let j = nn.item as usize;
                    if j != i {
                        v.push((i.min(j), i.max(j)));
                    }
                }
            }
            v
        }
    };
    pairs.sort_unstable();
    pairs.dedup();
    pairs
}

/// A kd-tree of the poses' weighted coordinates, items = indices.
pub fn tree_of(poses: &[Pose], length: f64) -> KdTree<f64, 6> {
    let mut tree: KdTree<f64, 6> = KdTree::new();
    for (i, p) in poses.iter().enumerate() {
        tree.add(&coordinates(p, length), i as u64);
    }
    tree
}

/// Indices of the `k` poses nearest to `query`.
pub fn nearest(tree: &KdTree<f64, 6>, query: &Pose, length: f64, k: usize) -> Vec<usize> {
    tree.nearest_n::<SquaredEuclidean>(&coordinates(query, length), k)
        .into_iter()
        .map(|n| n.item as usize)
        .collect()
}
