//! Growing a connected shell from a seed triangle in a fixed priority order.
//!
//! Priority of triangle `t` (lower grows first):
//! `w1 * geodesic(seed, t) + w2 * min_k |distance(t, plane_k)| + w3 * angle(n_t, g) / pi`
//! (the paper's Eq. 2) with the geodesic distance along the surface ([`super::geodesic`]), the
//! barycentre's distance to the nearest of all detected symmetry planes `k` (0 without any) and
//! the angle between the outward normal and
//! a global direction `g` (gravity by default, so faces looking down grow first). Growth is a
//! best-first flood over eligible triangles from the seed, so every prefix of the order is
//! connected. The order does not depend on holdability and holdability only grows along it
//! (more covered triangles block at least as much), so the stop index is found by bisection
//! with `O(log n)` holdability evaluations ([`stop_index`]).

use super::geodesic::{geodesic_distances, DualGraph, Item};
use super::symmetry::Plane;
use crate::mesh::Mesh;
use nalgebra::Vector3;
use std::collections::BinaryHeap;

/// Everything that fixes one candidate's growth order.
#[derive(Clone, Debug)]
pub struct GrowthParams {
    /// The first triangle.
    pub seed_triangle: usize,
    /// `[w1 geodesic, w2 symmetry-plane distance, w3 normal angle]`.
    pub weights: [f64; 3],
    /// Every detected symmetry plane (Eq. 2's minimum runs over all of them).
    pub planes: Vec<Plane>,
    /// The global direction whose angle to the normal is penalised (unit).
    pub direction: Vector3<f64>,
}

/// Per-triangle priorities of `mesh` for `params` (see the module doc).
pub fn priorities(mesh: &Mesh, graph: &DualGraph, params: &GrowthParams) -> Vec<f64> {
    let geo = geodesic_distances(graph, params.seed_triangle);
    let [w1, w2, w3] = params.weights;
    (0..mesh.triangles.len())
        .map(|t| {
            let b = mesh.barycentre(t);
            let plane = params.planes.iter().map(|p| p.signed_distance(&b).abs()).fold(f64::INFINITY, f64::min);
            let plane = if plane.is_finite() { plane } else { 0.0 };
            let ang = mesh.normal(t).angle(&params.direction) / std::f64::consts::PI;
            w1 * geo[t] + w2 * plane + w3 * ang
        })
        .collect()
}

/// Best-first connected growth order over `eligible` triangles from `seed` (empty when the
/// seed itself is not eligible).
pub fn growth_order(graph: &DualGraph, eligible: &[bool], priority: &[f64], seed: usize) -> Vec<usize> {
    let mut order = Vec::new();
    if seed >= graph.len() || !eligible[seed] {
        return order;
    }
    let mut queued = vec![false; graph.len()];
    let mut heap = BinaryHeap::new();
    heap.push(Item(priority[seed], seed));
    queued[seed] = true;
    while let Some(Item(_, t)) = heap.pop() {
        order.push(t);
        for &(u, _) in &graph.neighbours[t] {
            if eligible[u] && !queued[u] {
                queued[u] = true;
                heap.push(Item(priority[u], u));
            }
        }
    }
    order
}

/// The smallest prefix length `k` of `order` with `h(&order[..k]) >= threshold`, with its
/// value, found by bisection (assumes `h` non-decreasing along the order). `Err(best)` gives
/// the value of the whole order when even that stays below the threshold.
pub fn stop_index(order: &[usize], threshold: f64, h: impl Fn(&[usize]) -> f64) -> Result<(usize, f64), f64> {
    let full = h(order);
    if order.is_empty() || full < threshold {
        return Err(full);
    }
    let (mut lo, mut hi, mut hv) = (0usize, order.len(), full);
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        let v = h(&order[..mid]);
        if v >= threshold {
            hi = mid;
            hv = v;
        } else {
            lo = mid;
        }
    }
    Ok((hi, hv))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::Cell;

    #[test]
    fn bisection_finds_the_first_prefix_over_the_threshold_in_few_calls() {
        let order: Vec<usize> = (0..1000).collect();
        let calls = Cell::new(0);
        let r = stop_index(&order, 0.5, |p| {
            calls.set(calls.get() + 1);
            p.len() as f64 / 1000.0
        });
        assert_eq!(r, Ok((500, 0.5)));
        assert!(calls.get() <= 12, "{} calls", calls.get());
        assert_eq!(stop_index(&order, 2.0, |p| p.len() as f64 / 1000.0), Err(1.0));
    }
}
