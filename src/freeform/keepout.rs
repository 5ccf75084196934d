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


/// Points of `solid` (with its tree `solid_tree`) where it crosses the object or where a vertex
/// or a face centre comes closer than `min_gap` to it (inside counts as closer), and object
/// vertices closer than `min_gap` to the solid's surface.
pub(crate) fn violations(bvh: &TargetDistance, solid: &Mesh, solid_tree: &TriangleBvh, min_gap: f64) -> Vec<Point3<f64>> {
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
    let spikes: Vec<Point3<f64>> =
        bvh.boundary_vertices().into_par_iter().filter(|q| solid_tree.nearest(q, min_gap).is_some()).collect();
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
/// `tree` is the tree of `solid`'s triangles.
pub(crate) fn violating_triangles(bvh: &TargetDistance, solid: &Mesh, tree: &TriangleBvh, min_gap: f64) -> Vec<bool> {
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
    // Every triangle an object vertex comes that close to, not only the nearest one: each
    // triangle's flag then depends on that triangle alone, so flags computed on a piece of a
    // mesh are the whole mesh's there (the decimation asks for a few of a fine mesh's).
    let near: Vec<Vec<usize>> = bvh
        .boundary_vertices()
        .into_par_iter()
        .map(|q| {
            let mut within = Vec::new();
            tree.for_each_within(&q, min_gap, |t, _, _| within.push(t));
            within
        })
        .collect();
    for t in near.into_iter().flatten() {
        flags[t] = true;
    }
    flags
}

/// Subtracts from `solid` every point closer than `clearance` to a boundary triangle that
/// comes within `radius` of one of `points` and that the solid comes closer to than `near`
/// (or crosses): each such triangle grown by the clearance (the convex hull of its corners,
/// each surrounded by an icosahedron that contains the ball of that radius) is an exact convex
/// solid, so thin features of the object that the grid missed are cut out without a finer grid.
/// Target triangles that are pieces of one source triangle (`source[t]`, the refinement's
/// parents) are cut as one hull: they lie in one plane, so the hull of their corners lies in
/// the source triangle and grown by the clearance stays within the clearance of the object,
/// as each piece's does, with one hull where the refinement made tens (the mug's worst shell:
/// 4,033 pieces, 807 hulls). Triangles the solid keeps `near` from are left alone: cutting there
/// would only trade the level set's face for facets (the mug's shells: 5,600 hulls around 210
/// places, most of them under a face already at the clearance), and carving only removes
/// material, so they stay at least `near` away. Pieces of the solid left stranded inside the
/// object are crumbs for the caller to drop. `solid_tree` is the tree of `solid`'s triangles.
pub(crate) fn carve_hulls(
    solid: &Solid,
    solid_tree: &TriangleBvh,
    bvh: &TargetDistance,
    source: &[u32],
    points: &[Point3<f64>],
    cut: Cut,
) -> Result<Solid, ManifoldError> {
    let Cut { clearance, near, radius } = cut;
    let t0 = std::time::Instant::now();
    let tris = bvh.triangles_near(points, radius);
    if tris.is_empty() || clearance <= 0.0 {
        return Ok(solid.clone());
    }
    let tris: Vec<(Option<usize>, [Point3<f64>; 3])> = tris.into_par_iter().filter(|(_, t)| comes_within(solid_tree, t, near)).collect();
    if tris.is_empty() {
        return Ok(solid.clone());
    }
    let chosen_ms = t0.elapsed().as_secs_f64() * 1e3;
    let pieces = grown_hulls(&tris, source, clearance);
    let (count, hull_tris) = (pieces.len(), pieces.iter().map(|p| p.num_tri()).sum::<usize>());
    let hulls_ms = t0.elapsed().as_secs_f64() * 1e3 - chosen_ms;
    let mut all = Vec::with_capacity(pieces.len() + 1);
    all.push(solid.clone());
    all.extend(pieces);
    let carved = Solid::difference_all(&all);
    if std::env::var_os("AUTOCONNECT_TRACE").is_some() {
        eprintln!(
            "[keepout] carved {count} hulls of {hull_tris} triangles (from {} boundary triangles): chosen in {chosen_ms:.0} ms, built in {hulls_ms:.0} ms, subtracted in {:.0} ms",
            tris.len(),
            t0.elapsed().as_secs_f64() * 1e3 - chosen_ms - hulls_ms
        );
    }
    carved
}

/// The triangles `tris` (with their target index, see [`TargetDistance::triangles_near`])
/// grown by `clearance`: one convex hull per source triangle (`source[t]`) for the target's
/// pieces of it, one per other triangle; each corner is surrounded by an icosahedron that
/// contains the ball of that radius.
fn grown_hulls(tris: &[(Option<usize>, [Point3<f64>; 3])], source: &[u32], clearance: f64) -> Vec<Solid> {
    let mut groups: Vec<Vec<Point3<f64>>> = Vec::new();
    let mut group_of: crate::hashing::HashMap<u32, usize> = crate::hashing::HashMap::default();
    for (t, corners) in tris {
        let source_triangle = t.and_then(|t| source.get(t).copied());
        match source_triangle.and_then(|s| group_of.get(&s)) {
            Some(&g) => groups[g].extend_from_slice(corners),
            None => {
                if let Some(s) = source_triangle {
                    group_of.insert(s, groups.len());
                }
                groups.push(corners.to_vec());
            }
        }
    }
    for g in &mut groups {
        g.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)).then(a.z.total_cmp(&b.z)));
        g.dedup();
    }
    // Icosahedron vertices; its inradius is 0.7947 of its circumradius.
    let gr = (1.0 + 5f64.sqrt()) / 2.0;
    let mut ico: Vec<Vector3<f64>> = Vec::with_capacity(12);
    for a in [-1.0, 1.0] {
        for b in [-gr, gr] {
            ico.push(Vector3::new(0.0, a, b));
            ico.push(Vector3::new(a, b, 0.0));
            ico.push(Vector3::new(b, 0.0, a));
        }
    }
    let scale = clearance / 0.7947 / ico[0].norm();
    groups
        .par_iter()
        .filter_map(|corners| {
            let pts: Vec<Point3<f64>> = corners.iter().flat_map(|c| ico.iter().map(move |v| c + v * scale)).collect();
            Solid::hull_points(&pts).ok().filter(|h| !h.is_empty())
        })
        .collect()
}

/// How [`carve_hulls`] cuts (mm): the clearance each boundary triangle is grown by, the
/// distance within which the solid must come of a triangle for it to be cut round, and how far
/// from a violation the triangles are taken.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Cut {
    /// Radius the triangles are grown by.
    pub clearance: f64,
    /// Only triangles the solid comes closer than this to are cut round.
    pub near: f64,
    /// Only triangles this close to a violation are considered.
    pub radius: f64,
}

/// True when some point of the triangle `tri` lies closer than `d` to the closed surface of
/// `tree`, or inside it: exactly, by the triangle-to-triangle distance to the surface's
/// triangles nearby ([`TriangleBvh::triangle_within`]); a triangle that stays farther than `d`
/// from the surface is wholly inside or wholly out, which its centre decides. (A branch and
/// bound over halvings of the triangle did the same with distance queries; on the long wall
/// triangles of an extrusion target it took 14 s of a mug shell's 15 s cut.)
fn comes_within(tree: &TriangleBvh, tri: &[Point3<f64>; 3], d: f64) -> bool {
    tree.triangle_within(tri, d) || tree.contains(&Point3::from((tri[0].coords + tri[1].coords + tri[2].coords) / 3.0))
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
    fn a_piece_of_a_mesh_gets_the_keep_out_flags_the_whole_mesh_has_there() {
        // A slab resting 0.05 mm into a 10 mm cube's top, in 1 mm pieces: some inside the cube,
        // some beside its top edges and corners, most far off.
        let object = crate::preview::primitives::cuboid(&p(0.0, 0.0, 0.0), &p(10.0, 10.0, 10.0));
        let slab = crate::preview::primitives::cuboid(&p(-1.0, -1.0, 9.95), &p(11.0, 11.0, 12.0));
        let all: Vec<usize> = (0..slab.triangles.len()).collect();
        let slab = crate::freeform::refine::refine_near_boundaries(&slab, &[&all[..4]], 0.7, 100.0, 1_000_000).mesh;
        let dist = TargetDistance::closed(&object);
        let whole = violating_triangles(&dist, &slab, &TriangleBvh::new(&slab), 0.1);
        let flagged = whole.iter().filter(|&&x| x).count();
        assert!(flagged > 20 && flagged * 2 < whole.len(), "{flagged} of {}", whole.len());
        // Every third triangle, on its own.
        let kept: Vec<usize> = (0..slab.triangles.len()).step_by(3).collect();
        let piece = Mesh::new(slab.vertices.clone(), kept.iter().map(|&t| slab.triangles[t]).collect());
        let part = violating_triangles(&dist, &piece, &TriangleBvh::new(&piece), 0.1);
        let expected: Vec<bool> = kept.iter().map(|&t| whole[t]).collect();
        assert_eq!(part, expected);
        // Two big triangles whose common edge passes 0.04 mm over the cube's corner (0, 0, 10),
        // their corners and centres far off: each is flagged for the corner, whole or alone.
        let h = |x: f64, y: f64| p(x, y, 10.05 + 0.5 * (x + y));
        let sheet = Mesh::new(vec![h(-20.0, -20.0), h(20.0, -20.0), h(20.0, 20.0), h(-20.0, 20.0)], vec![[0, 1, 2], [0, 2, 3]]);
        let flags = |m: &Mesh| violating_triangles(&dist, m, &TriangleBvh::new(m), 0.1);
        assert_eq!(flags(&sheet), vec![true, true]);
        for t in 0..2 {
            let alone = Mesh::new(sheet.vertices.clone(), vec![sheet.triangles[t]]);
            assert_eq!(flags(&alone), vec![true], "triangle {t} alone");
        }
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

    #[test]
    fn pieces_of_one_source_triangle_are_cut_as_one_hull_removing_the_same() {
        // The cube's top and a side refined into many pieces; a slab crossing the whole top.
        let object = crate::preview::primitives::cuboid(&p(0.0, 0.0, 0.0), &p(10.0, 10.0, 10.0));
        let all: Vec<usize> = (0..object.triangles.len()).collect();
        let refined = crate::freeform::refine::refine_near_boundaries(&object, &[&all[..6]], 1.0, 100.0, 1_000_000);
        assert!(refined.mesh.triangles.len() > 100, "{} pieces", refined.mesh.triangles.len());
        let slab = Solid::from_mesh(&crate::preview::primitives::cuboid(&p(-1.0, -1.0, 9.9), &p(11.0, 11.0, 12.0))).unwrap();
        let dist = TargetDistance::closed(&refined.mesh);
        let solid_tree = TriangleBvh::new(&slab.to_mesh());
        let tris: Vec<(Option<usize>, [Point3<f64>; 3])> = dist
            .triangles_near(&[p(5.0, 5.0, 10.0)], 20.0)
            .into_iter()
            .filter(|(_, t)| comes_within(&solid_tree, t, 0.15))
            .collect();
        let each: Vec<u32> = (0..refined.mesh.triangles.len() as u32).collect();
        let one_each = grown_hulls(&tris, &each, 0.3);
        let grouped = grown_hulls(&tris, &refined.parent, 0.3);
        assert_eq!(one_each.len(), tris.len());
        assert!(grouped.len() * 5 < one_each.len(), "{} hulls for {} pieces", grouped.len(), one_each.len());
        let carve = |hulls: Vec<Solid>| {
            let mut all = vec![slab.clone()];
            all.extend(hulls);
            Solid::difference_all(&all).unwrap()
        };
        let (a, b) = (carve(one_each), carve(grouped));
        // Every piece of a source triangle is cut round (the slab covers the top), so the
        // hull of the pieces is the source triangle's and the union of theirs: the same cut.
        assert!((a.volume() - b.volume()).abs() < 1e-6 * a.volume(), "{} vs {}", a.volume(), b.volume());
        // The object's part of the slab and the 0.3 mm over its top (10 x 10 x 0.4 mm), more
        // round its top edges: about 47 mm^3.
        let removed = slab.volume() - a.volume();
        assert!((40.0..55.0).contains(&removed), "{removed} mm^3 cut");
        // And what is left keeps the clearance from the object.
        let cube = TriangleBvh::new(&object);
        for q in &b.to_mesh().vertices {
            let d = cube.signed_distance(q, 0.3 - 1e-3);
            assert!(d.is_none(), "vertex {q:?} at {d:?} from the object");
        }
    }
}
