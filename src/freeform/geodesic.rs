//! Geodesic distances along a surface: Dijkstra on the dual graph of a triangle mesh.
//!
//! Nodes are triangles; two triangles are adjacent when they share an edge (vertices compared by
//! exact position, so unwelded meshes work); the edge weight is the distance between their
//! barycentres. The result approximates the geodesic distance along the surface from the seed
//! triangle, never the straight-line distance through space.

use crate::mesh::Mesh;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::hashing::HashMap;

/// Triangle adjacency across shared edges (a non-manifold edge links all of its triangles).
#[derive(Clone, Debug)]
pub struct DualGraph {
    /// `neighbours[t]` = (triangle, barycentre distance) pairs.
    pub neighbours: Vec<Vec<(usize, f64)>>,
}

impl DualGraph {
    /// Builds the dual graph of `mesh`.
    pub fn new(mesh: &Mesh) -> Self {
        let (vid, _) = mesh.position_ids();
        let mut edges: HashMap<(u32, u32), Vec<usize>> = HashMap::default();
        for (t, tri) in mesh.triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (vid[tri[k] as usize], vid[tri[(k + 1) % 3] as usize]);
                if a != b {
                    edges.entry((a.min(b), a.max(b))).or_default().push(t);
                }
            }
        }
        let cent: Vec<_> = (0..mesh.triangles.len()).map(|t| mesh.barycentre(t)).collect();
        let mut neighbours = vec![Vec::new(); mesh.triangles.len()];
        for list in edges.values() {
            for (i, &a) in list.iter().enumerate() {
                for &b in &list[i + 1..] {
                    if a != b {
                        let d = (cent[a] - cent[b]).norm();
                        neighbours[a].push((b, d));
                        neighbours[b].push((a, d));
                    }
                }
            }
        }
        for n in &mut neighbours {
            n.sort_by_key(|x| x.0);
            n.dedup_by(|x, y| x.0 == y.0);
        }
        DualGraph { neighbours }
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.neighbours.len()
    }

    /// True for an empty mesh.
    pub fn is_empty(&self) -> bool {
        self.neighbours.is_empty()
    }
}

/// A min-heap item: smallest key first, ties by smaller index.
#[derive(PartialEq)]
pub(crate) struct Item(pub(crate) f64, pub(crate) usize);
impl Eq for Item {}
impl PartialOrd for Item {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Item {
    fn cmp(&self, o: &Self) -> Ordering {
        o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
    }
}

/// Geodesic distance from triangle `seed` to every triangle (`f64::INFINITY` when unreachable).
pub fn geodesic_distances(graph: &DualGraph, seed: usize) -> Vec<f64> {
    let mut dist = vec![f64::INFINITY; graph.len()];
    if seed >= graph.len() {
        return dist;
    }
    let mut heap = BinaryHeap::new();
    dist[seed] = 0.0;
    heap.push(Item(0.0, seed));
    while let Some(Item(d, t)) = heap.pop() {
        if d > dist[t] {
            continue;
        }
        for &(u, w) in &graph.neighbours[t] {
            let nd = d + w;
            if nd < dist[u] {
                dist[u] = nd;
                heap.push(Item(nd, u));
            }
        }
    }
    dist
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    /// A flat strip of `n` squares along x folded 90 degrees at its middle.
    fn folded_strip(n: usize) -> Mesh {
        let mut m = Mesh::default();
        for i in 0..=n {
            let (x, z) = if i <= n / 2 { (i as f64, 0.0) } else { ((n / 2) as f64, (i - n / 2) as f64) };
            m.vertices.push(Point3::new(x, 0.0, z));
            m.vertices.push(Point3::new(x, 1.0, z));
        }
        for i in 0..n as u32 {
            let (a, b, c, d) = (2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 3);
            m.triangles.push([a, c, d]);
            m.triangles.push([a, d, b]);
        }
        m
    }

    #[test]
    fn distance_along_a_fold_exceeds_the_straight_line() {
        let m = folded_strip(8);
        let g = DualGraph::new(&m);
        let d = geodesic_distances(&g, 0);
        let last = m.triangles.len() - 1;
        let straight = (m.barycentre(0) - m.barycentre(last)).norm();
        assert!(d[last] > straight * 1.3, "{} vs {}", d[last], straight);
        assert!(d.iter().all(|x| x.is_finite()));
    }
}
