//! Keeping a meshed solid clear of the object where the level-set grid could not resolve it.
//!
//! The shell's level set is sampled on a grid of the output resolution, so object features
//! thinner than a grid cell (fins, lips and slivers of scanned meshes) can be swallowed by the
//! solid, and the mesher's linear interpolation can pull vertices a fraction of a cell towards
//! the object. [`violations`] finds every place where the meshed solid crosses the object or
//! comes closer than a gap; [`carve_hulls`] subtracts from the solid, around those places only,
//! the nearby boundary triangles grown by the clearance (exact convex solids, manifold booleans,
//! so the result stays watertight); [`push_clear`] finally moves the few vertices still short of
//! the clearance out onto it.

use crate::mesh::bvh::TriangleBvh;
use super::distance::TargetDistance;
use crate::manifold::{ManifoldError, Solid};
use crate::mesh::Mesh;
use nalgebra::{Point3, Vector3};
use rayon::prelude::*;


/// Points of `solid` where it crosses the object or where a vertex or a face centre comes
/// closer than `min_gap` to it (inside counts as closer), and object vertices closer than
/// `min_gap` to the solid's surface.
pub(crate) fn violations(bvh: &TargetDistance, solid: &Mesh, min_gap: f64) -> Vec<Point3<f64>> {
    let sd: Vec<f64> = solid.vertices.par_iter().map(|p| bvh.signed(p, f64::INFINITY).unwrap_or(f64::INFINITY)).collect();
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
            // Crossings, and centres closer than the gap (the verification measures gaps at
            // vertices both ways and at face centres, see `verify::ClearanceReport`).
            let centre = solid.barycentre(t);
            let near = bvh.closest(&centre, min_gap).is_some();
            (near || bvh.hits_triangle(&c)).then_some(centre)
        })
        .collect();
    out.extend(tris.iter().copied());
    // Boundary vertices (scan spikes) that a solid face passes too close to.
    let tree = TriangleBvh::new(solid);
    let spikes: Vec<Point3<f64>> =
        bvh.boundary_vertices().into_par_iter().filter(|q| tree.nearest(q, min_gap).is_some()).collect();
    if std::env::var_os("AUTOCONNECT_TRACE").is_some() {
        let nv = out.len() - tris.len();
        eprintln!("[keepout] violations: {nv} vertices, {} triangles, {} object vertices", tris.len(), spikes.len());
    }
    out.extend(spikes);
    out
}

/// Per triangle of `solid`: it crosses the object, or one of its corners or its centre comes
/// closer than `min_gap` to it (inside counts as closer), or an object vertex comes closer than
/// `min_gap` to it: the places [`violations`] reports, by triangle (for the decimation to redo).
pub(crate) fn violating_triangles(bvh: &TargetDistance, solid: &Mesh, min_gap: f64) -> Vec<bool> {
    let sd: Vec<f64> = solid.vertices.par_iter().map(|p| bvh.signed(p, f64::INFINITY).unwrap_or(f64::INFINITY)).collect();
    let mut flags: Vec<bool> = (0..solid.triangles.len())
        .into_par_iter()
        .map(|t| {
            let tri = solid.triangles[t];
            if tri.iter().any(|&v| sd[v as usize] < min_gap) {
                return true;
            }
            let c = solid.corners(t);
            let longest = (c[1] - c[0]).norm().max((c[2] - c[1]).norm()).max((c[0] - c[2]).norm());
            let dmin = tri.iter().map(|&v| sd[v as usize].abs()).fold(f64::INFINITY, f64::min);
            if dmin > longest + min_gap {
                return false;
            }
            bvh.closest(&solid.barycentre(t), min_gap).is_some() || bvh.hits_triangle(&c)
        })
        .collect();
    let tree = TriangleBvh::new(solid);
    let near: Vec<usize> = bvh.boundary_vertices().into_par_iter().filter_map(|q| tree.nearest(&q, min_gap).map(|n| n.triangle)).collect();
    for t in near {
        flags[t] = true;
    }
    flags
}

/// Subtracts from `solid` every point closer than `clearance` to a boundary triangle that
/// comes within `radius` of one of `points` and that the solid comes closer to than `near`
/// (or crosses): each such triangle grown by the clearance (the convex hull of its corners,
/// each surrounded by an icosahedron that contains the ball of that radius) is an exact convex
/// solid, so thin features of the object that the grid missed are cut out without a finer grid.
/// Triangles the solid keeps `near` from are left alone: cutting there would only trade the
/// level set's face for facets (the mug's shells: 5,600 hulls around 210 places, most of them
/// under a face already at the clearance), and carving only removes material, so they stay at
/// least `near` away. Pieces of the solid left stranded inside the object are crumbs for the
/// caller to drop.
pub(crate) fn carve_hulls(
    solid: &Solid,
    bvh: &TargetDistance,
    points: &[Point3<f64>],
    clearance: f64,
    near: f64,
    radius: f64,
) -> Result<Solid, ManifoldError> {
    let tris = bvh.triangles_near(points, radius);
    if tris.is_empty() || clearance <= 0.0 {
        return Ok(solid.clone());
    }
    let solid_tree = TriangleBvh::new(&solid.to_mesh());
    let tris: Vec<[Point3<f64>; 3]> = tris.into_par_iter().filter(|t| comes_within(&solid_tree, t, near)).collect();
    if tris.is_empty() {
        return Ok(solid.clone());
    }
    // Icosahedron vertices; its inradius is 0.7947 of its circumradius.
    let g = (1.0 + 5f64.sqrt()) / 2.0;
    let mut ico: Vec<Vector3<f64>> = Vec::with_capacity(12);
    for a in [-1.0, 1.0] {
        for b in [-g, g] {
            ico.push(Vector3::new(0.0, a, b));
            ico.push(Vector3::new(a, b, 0.0));
            ico.push(Vector3::new(b, 0.0, a));
        }
    }
    let scale = clearance / 0.7947 / ico[0].norm();
    let pieces: Vec<Solid> = tris
        .par_iter()
        .filter_map(|tri| {
            let pts: Vec<Point3<f64>> = tri.iter().flat_map(|c| ico.iter().map(move |v| c + v * scale)).collect();
            Solid::hull_points(&pts).ok().filter(|h| !h.is_empty())
        })
        .collect();
    if std::env::var_os("AUTOCONNECT_TRACE").is_some() {
        eprintln!("[keepout] carving {} hulls of {} triangles", pieces.len(), pieces.iter().map(|p| p.num_tri()).sum::<usize>());
    }
    let mut all = Vec::with_capacity(pieces.len() + 1);
    all.push(solid.clone());
    all.extend(pieces);
    Solid::difference_all(&all)
}

/// Smallest piece [`comes_within`] splits a triangle into (circumradius, mm): below it, the
/// piece counts as within (the answer errs towards cutting).
const SMALLEST_PIECE_MM: f64 = 1e-3;

/// True when some point of the triangle `tri` lies closer than `d` to the closed surface of
/// `tree`, or inside it. Branch and bound over halvings of the triangle: a piece whose centre
/// is farther than `d` plus its circumradius from the surface is wholly out, or wholly inside
/// (which decides), as the distance is 1-Lipschitz; one whose centre is within `d` (or inside)
/// decides; the rest is split in four.
fn comes_within(tree: &TriangleBvh, tri: &[Point3<f64>; 3], d: f64) -> bool {
    let mut stack = vec![*tri];
    while let Some([a, b, c]) = stack.pop() {
        let centre = Point3::from((a.coords + b.coords + c.coords) / 3.0);
        let r = (a - centre).norm().max((b - centre).norm()).max((c - centre).norm());
        match tree.signed_distance(&centre, d + r) {
            // Farther than that from the surface: all of the piece is out, or all of it inside
            // (a thin fin of the object the solid swallowed whole).
            None if tree.contains(&centre) => return true,
            None => continue,
            Some(s) if s < d => return true,
            Some(_) if r < SMALLEST_PIECE_MM => return true,
            Some(_) => {
                let (ab, bc, ca) = (nalgebra::center(&a, &b), nalgebra::center(&b, &c), nalgebra::center(&c, &a));
                stack.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
            }
        }
    }
    false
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

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f64, y: f64, z: f64) -> Point3<f64> {
        Point3::new(x, y, z)
    }

    /// A 10 mm cube from the origin.
    fn cube() -> TriangleBvh {
        TriangleBvh::new(&crate::preview::primitives::cuboid(&p(0.0, 0.0, 0.0), &p(10.0, 10.0, 10.0)))
    }

    #[test]
    fn a_triangle_comes_within_a_distance_where_any_point_of_it_does() {
        let tree = cube();
        // Parallel to the top face, 0.3 mm above it.
        let above = [p(2.0, 2.0, 10.3), p(8.0, 2.0, 10.3), p(5.0, 8.0, 10.3)];
        assert!(!comes_within(&tree, &above, 0.2));
        assert!(comes_within(&tree, &above, 0.4));
        // Inside the cube counts as within any distance.
        let inside = [p(2.0, 2.0, 5.0), p(8.0, 2.0, 5.0), p(5.0, 8.0, 5.0)];
        assert!(comes_within(&tree, &inside, 0.01));
        // A small one deep inside (a fin the solid swallowed), far from every face.
        let deep = [p(4.9, 5.0, 5.0), p(5.1, 5.0, 5.0), p(5.0, 5.1, 5.0)];
        assert!(comes_within(&tree, &deep, 0.15));
        // A big triangle whose corners and centre are far from the cube while one edge passes
        // 0.1 mm beside its top edge along x at z = 10.1: only the edge's middle is near.
        let edge = [p(-40.0, -0.1, 10.1), p(50.0, -0.1, 10.1), p(5.0, -60.0, 80.0)];
        assert!(tree.signed_distance(&edge.iter().fold(p(0.0, 0.0, 0.0), |s, q| s + q.coords / 3.0), 1.0).is_none());
        assert!(comes_within(&tree, &edge, 0.15));
        assert!(!comes_within(&tree, &edge, 0.12));
    }
}
