//! Conforming longest-edge bisection of a mesh near a patch boundary, so that a function sampled
//! at vertices (the smoothed patch region of [`super::thicken`]) can describe a smooth curve even
//! where the object's triangles are much larger than the smoothing radius.
//!
//! Each split inserts the midpoint of an edge and halves every triangle on it, so the surface
//! keeps its exact shape and stays conforming (no T-junctions). Only edges within `band` (graph
//! distance) of the patch boundary are split.

use crate::mesh::Mesh;
use std::collections::BinaryHeap;

use crate::hashing::HashMap;

/// A refined copy of a mesh plus, per new triangle, the input triangle it lies in.
pub(crate) struct Refined {
    /// The refined mesh (vertices welded by exact position; same surface).
    pub mesh: Mesh,
    /// The input triangle each refined triangle lies in.
    pub parent: Vec<u32>,
}

fn key(a: u32, b: u32) -> (u32, u32) {
    (a.min(b), a.max(b))
}

/// Splits edges longer than `target` whose nearer end lies within `band` of a patch boundary
/// (mm, along edges); stops after `max_triangles` triangles.
/// Near the boundary of any of several patches, so that shells on one object can share one
/// refined surface.
pub(crate) fn refine_near_boundaries(object: &Mesh, shells: &[&[usize]], target: f64, band: f64, max_triangles: usize) -> Refined {
    let (mut verts, vid) = object.welded_positions();
    let mut tris: Vec<[u32; 3]> =
        object.triangles.iter().map(|t| [vid[t[0] as usize], vid[t[1] as usize], vid[t[2] as usize]]).collect();
    let mut parent: Vec<u32> = (0..tris.len() as u32).collect();
    // Graph distance of every vertex to the nearest patch boundary.
    let nv = verts.len();
    let mut on_boundary = vec![false; nv];
    let mut member = vec![false; tris.len()];
    for shell in shells {
        member.iter_mut().for_each(|m| *m = false);
        shell.iter().for_each(|&t| member[t] = true);
        let mut touch = vec![(false, false); nv];
        for (t, c) in tris.iter().enumerate() {
            for &a in c {
                if member[t] {
                    touch[a as usize].0 = true;
                } else {
                    touch[a as usize].1 = true;
                }
            }
        }
        for v in 0..nv {
            on_boundary[v] |= touch[v].0 && touch[v].1;
        }
    }
    let mut adj: Vec<Vec<u32>> = vec![Vec::new(); nv];
    let mut edges: HashMap<(u32, u32), Vec<u32>> = HashMap::default();
    for (t, c) in tris.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (c[k], c[(k + 1) % 3]);
            adj[a as usize].push(b);
            adj[b as usize].push(a);
            edges.entry(key(a, b)).or_default().push(t as u32);
        }
    }
    let mut dist = crate::mesh::graph::edge_distances(&verts, &adj, &on_boundary);
    // Longest edge first.
    let len = |verts: &Vec<nalgebra::Point3<f64>>, e: (u32, u32)| (verts[e.0 as usize] - verts[e.1 as usize]).norm();
    let mut queue: BinaryHeap<(u64, (u32, u32))> = BinaryHeap::new();
    let wanted = |dist: &Vec<f64>, e: (u32, u32), l: f64| l > target && dist[e.0 as usize].min(dist[e.1 as usize]) <= band;
    for &e in edges.keys() {
        let l = len(&verts, e);
        if wanted(&dist, e, l) {
            queue.push((l.to_bits(), e));
        }
    }
    while let Some((_, e)) = queue.pop() {
        if tris.len() >= max_triangles {
            break;
        }
        let Some(list) = edges.remove(&e) else { continue };
        let l = len(&verts, e);
        let m = verts.len() as u32;
        verts.push(nalgebra::center(&verts[e.0 as usize], &verts[e.1 as usize]));
        dist.push(dist[e.0 as usize].min(dist[e.1 as usize]) + 0.5 * l);
        let mut new_edges = vec![key(e.0, m), key(m, e.1)];
        for &t in &list {
            let c = tris[t as usize];
            // Rotate so the split edge is c[r] -> c[r+1].
            let r = (0..3).find(|&k| key(c[k], c[(k + 1) % 3]) == e).expect("edge map lists only triangles on the edge");
            let (x, y, z) = (c[r], c[(r + 1) % 3], c[(r + 2) % 3]);
            let nt = tris.len() as u32;
            tris[t as usize] = [x, m, z];
            tris.push([m, y, z]);
            parent.push(parent[t as usize]);
            if let Some(l) = edges.get_mut(&key(y, z)) {
                for id in l.iter_mut() {
                    if *id == t {
                        *id = nt;
                    }
                }
            }
            edges.entry(key(x, m)).or_default().push(t);
            edges.entry(key(m, y)).or_default().push(nt);
            let mz = key(m, z);
            let entry = edges.entry(mz).or_default();
            entry.push(t);
            entry.push(nt);
            new_edges.push(mz);
        }
        new_edges.sort_unstable();
        new_edges.dedup();
        for ne in new_edges {
            let l = len(&verts, ne);
            if wanted(&dist, ne, l) {
                queue.push((l.to_bits(), ne));
            }
        }
    }
    Refined { mesh: Mesh::new(verts, tris), parent }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    #[test]
    fn refining_a_square_keeps_its_area_and_stays_conforming() {
        let m = Mesh::new(
            vec![Point3::new(0.0, 0.0, 0.0), Point3::new(10.0, 0.0, 0.0), Point3::new(10.0, 10.0, 0.0), Point3::new(0.0, 10.0, 0.0)],
            vec![[0, 1, 2], [0, 2, 3]],
        );
        let r = refine_near_boundaries(&m, &[&[0]], 1.0, 100.0, 100_000);
        assert!(r.mesh.triangles.len() > 100);
        assert!((r.mesh.area() - 100.0).abs() < 1e-9);
        assert_eq!(r.parent.iter().filter(|&&p| p == 0).count() * 2, r.mesh.triangles.len());
        // Conforming: every interior edge is shared by exactly two triangles.
        let rep = crate::mesh::check::inspect(&r.mesh);
        assert_eq!(rep.nonmanifold_edges, 0);
        // Each 10 mm side halves down to 16 segments of 0.625 mm.
        assert_eq!(rep.boundary_edges, 64, "{rep:?}");
        for t in 0..r.mesh.triangles.len() {
            let [a, b, c] = r.mesh.corners(t);
            assert!((b - a).norm().max((c - b).norm()).max((a - c).norm()) <= 1.0 + 1e-9);
        }
    }
}
