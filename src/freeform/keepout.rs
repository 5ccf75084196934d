//! Keeping a meshed solid clear of the object where the level-set grid could not resolve it.
//!
//! The shell's level set is sampled on a grid of the output resolution, so object features
//! thinner than a grid cell (fins, lips and slivers of scanned meshes) can be swallowed by the
//! solid, and the mesher's linear interpolation can pull vertices a fraction of a cell towards
//! the object. [`violations`] finds every place where the meshed solid crosses the object or
//! comes closer than a gap; [`carve`] subtracts from the solid, around those places only, the
//! object dilated by the clearance, meshed on a grid four times finer (manifold booleans, so the
//! result stays watertight); [`push_clear`] finally moves the few vertices still short of the
//! clearance out onto it.

use super::bvh::TriangleBvh;
use super::distance::TargetDistance;
use crate::manifold::{ManifoldError, Solid};
use crate::mesh::{Aabb, Mesh};
use nalgebra::{Point3, Vector3};
use rayon::prelude::*;
use std::collections::HashSet;

/// Signed distance to the boundary, or `None` beyond `max`.
fn signed(bvh: &TargetDistance, p: &Point3<f64>, max: f64) -> Option<(f64, ())> {
    bvh.signed(p, max).map(|d| (d, ()))
}

/// Points of `solid` where it crosses the object or where a vertex or triangle centre comes
/// closer than `min_gap` to it (inside counts as closer), and object vertices closer than
/// `min_gap` to the solid's surface.
pub(crate) fn violations(bvh: &TargetDistance, solid: &Mesh, min_gap: f64) -> Vec<Point3<f64>> {
    let sd: Vec<f64> = solid.vertices.par_iter().map(|p| signed(bvh, p, f64::INFINITY).map_or(f64::INFINITY, |s| s.0)).collect();
    let unsigned: Vec<f64> = sd.iter().map(|d| d.abs()).collect();
    let mut out: Vec<Point3<f64>> =
        solid.vertices.iter().zip(&sd).filter(|(_, d)| **d < min_gap).map(|(p, _)| *p).collect();
    let tris: Vec<Point3<f64>> = (0..solid.triangles.len())
        .into_par_iter()
        .filter_map(|t| {
            let c = solid.corners(t);
            let longest = (c[1] - c[0]).norm().max((c[2] - c[1]).norm()).max((c[0] - c[2]).norm());
            let dmin = solid.triangles[t].iter().map(|&v| unsigned[v as usize]).fold(f64::INFINITY, f64::min);
            if dmin > longest + min_gap {
                return None;
            }
            let centre = solid.barycentre(t);
            let close = signed(bvh, &centre, min_gap).is_some_and(|s| s.0 < min_gap);
            (close || bvh.hits_triangle(&c)).then_some(centre)
        })
        .collect();
    out.extend(tris);
    // Boundary vertices (scan spikes) that a solid face passes too close to.
    let tree = TriangleBvh::new(solid);
    let spikes: Vec<Point3<f64>> =
        bvh.boundary_vertices().into_par_iter().filter(|q| tree.nearest(q, min_gap).is_some()).collect();
    out.extend(spikes);
    out
}

/// Subtracts from `solid`, in boxes around `points`, the set of points closer than `clearance`
/// to the object but not deeper inside it than `depth` (meshed at `resolution`).
pub(crate) fn carve(
    solid: &Solid,
    bvh: &TargetDistance,
    points: &[Point3<f64>],
    clearance: f64,
    resolution: f64,
    depth: f64,
) -> Result<Solid, ManifoldError> {
    let cell = (12.0 * resolution).max(2.0);
    let cells: HashSet<(i64, i64, i64)> = points
        .iter()
        .map(|p| ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64, (p.z / cell).floor() as i64))
        .collect();
    let margin = clearance + 2.0 * resolution;
    let pieces: Vec<Solid> = cells
        .into_par_iter()
        .filter_map(|(i, j, k)| {
            let lo = Point3::new(i as f64 * cell, j as f64 * cell, k as f64 * cell);
            let bounds = Aabb { min: lo - Vector3::repeat(margin), max: lo + Vector3::repeat(cell + margin) };
            let cap = 4.0 * resolution;
            let field = |q: [f64; 3]| -> f64 {
                let p = Point3::new(q[0], q[1], q[2]);
                // Only a band of the object's surface, from `depth` inside to the clearance
                // outside: the solid never reaches deeper (its own field is negative there), and
                // a band has far fewer triangles than the object's interior closed by the box.
                match signed(bvh, &p, clearance + depth) {
                    Some((d, _)) => (clearance - d).min(d + depth).min(cap),
                    None => -cap,
                }
            };
            Solid::level_set_within(field, bounds, resolution, 0.0, super::thicken::vertex_tolerance(clearance)).ok().filter(|s| !s.is_empty())
        })
        .collect();
    if pieces.is_empty() {
        return Ok(solid.clone());
    }
    let mut all = vec![solid.clone()];
    all.extend(pieces);
    Solid::difference_all(&all)
}

/// Moves every vertex closer than `0.9 * clearance` to the object (or inside it) out along the
/// direction away from its nearest object point until it is `clearance` away. Returns how many
/// vertices moved.
pub(crate) fn push_clear(bvh: &TargetDistance, mesh: &mut Mesh, clearance: f64) -> usize {
    let moves: Vec<(usize, Point3<f64>)> = mesh
        .vertices
        .par_iter()
        .enumerate()
        .filter_map(|(v, p)| {
            let n = bvh.closest(p, 0.9 * clearance)?;
            let away = if n.outside { p - n.point } else { n.point - p };
            let dir = away.try_normalize(1e-12).or_else(|| n.normal.try_normalize(1e-12))?;
            Some((v, n.point + dir * clearance))
        })
        .collect();
    for &(v, p) in &moves {
        mesh.vertices[v] = p;
    }
    moves.len()
}
