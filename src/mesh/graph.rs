//! Distances along a mesh's edges: the one multi-source Dijkstra the stages share (the distance
//! of every vertex to a patch boundary when refining and when shaping a shell's rim).

use nalgebra::Point3;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Shortest path length along edges from the nearest source vertex, for every vertex
/// (`f64::INFINITY` where no source is reachable). `adjacency[v]` lists `v`'s neighbours
/// (duplicates allowed); edge lengths are the Euclidean distances of `positions`.
pub fn edge_distances(positions: &[Point3<f64>], adjacency: &[Vec<u32>], is_source: &[bool]) -> Vec<f64> {
    let n = positions.len();
    let mut dist = vec![f64::INFINITY; n];
    let mut heap = BinaryHeap::new();
    for v in (0..n).filter(|&v| is_source[v]) {
        dist[v] = 0.0;
        heap.push(Reverse((0u64, v as u32)));
    }
    // Non-negative f64 compare like their bit patterns, so the heap orders by distance.
    while let Some(Reverse((bits, v))) = heap.pop() {
        let d = f64::from_bits(bits);
        if d > dist[v as usize] {
            continue;
        }
        for &w in &adjacency[v as usize] {
            let nd = d + (positions[w as usize] - positions[v as usize]).norm();
            if nd < dist[w as usize] {
                dist[w as usize] = nd;
                heap.push(Reverse((nd.to_bits(), w)));
            }
        }
    }
    dist
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_follow_the_shortest_chain_of_edges() {
        // A square 0-1-2-3 with a diagonal 0-2 and a lone vertex 4.
        let p = vec![
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(3.0, 0.0, 0.0),
            Point3::new(3.0, 4.0, 0.0),
            Point3::new(0.0, 4.0, 0.0),
            Point3::new(9.0, 9.0, 9.0),
        ];
        let adj = vec![vec![1, 3, 2], vec![0, 2], vec![1, 3, 0], vec![2, 0], vec![]];
        let d = edge_distances(&p, &adj, &[true, false, false, false, false]);
        assert_eq!(&d[..4], &[0.0, 3.0, 5.0, 4.0]);
        assert!(d[4].is_infinite());
        // Two sources: each vertex takes the nearer.
        let d = edge_distances(&p, &adj, &[true, false, true, false, false]);
        assert_eq!(&d[..4], &[0.0, 3.0, 0.0, 3.0]);
    }
}
