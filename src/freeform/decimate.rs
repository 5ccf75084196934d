//! Decimation of a meshed shell solid to print resolution, with its deviation measured.
//!
//! The level-set mesher leaves triangles at grid size (a few hundred thousand per shell). Edge
//! collapses by meshoptimizer's quadric simplifier (`meshopt`, error bound in mm) remove the
//! ones a print does not need; each remaining vertex is one of the fine mesh's vertices (they
//! lie on the exact surface within the mesher's tolerance), so only chords move. The deviation
//! from the fine mesh is then *measured*, not taken from the simplifier's estimate: every fine
//! vertex against the decimated surface, and the centre and edge midpoints of every decimated
//! triangle against the fine surface (two-sided, sampled Hausdorff distance). A result that is
//! not watertight, oriented and manifold, or that deviates more than asked, is retried with a
//! smaller error bound; when nothing passes, the fine mesh is kept and the caller is told.

use crate::mesh::bvh::TriangleBvh;
use crate::mesh::Mesh;
use nalgebra::Point3;
use rayon::prelude::*;

/// What [`decimate`] aims for.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DecimateOptions {
    /// Largest allowed deviation from the fine mesh, mm.
    pub max_deviation_mm: f64,
    /// Upper bound on the triangle count; the error bound wins when both cannot hold.
    pub max_triangles: usize,
}

impl Default for DecimateOptions {
    fn default() -> Self {
        DecimateOptions { max_deviation_mm: 0.05, max_triangles: 60_000 }
    }
}

/// A decimated mesh and how far it lies from the mesh it came from.
#[derive(Clone, Debug)]
pub struct Decimated {
    /// The decimated mesh (only the vertices it uses, in their original f64 positions).
    pub mesh: Mesh,
    /// Triangles of the input.
    pub fine_triangles: usize,
    /// Measured two-sided deviation from the input surface, mm (0 when the input was kept).
    pub deviation_mm: f64,
    /// False when no decimation passed the checks and the input was kept unchanged.
    pub decimated: bool,
}

/// Decimates a closed, oriented, manifold `mesh` within `opts` (see the module doc), with no
/// keep-out: [`decimate_clear_of`] with nothing to keep clear of.
pub fn decimate(mesh: &Mesh, opts: &DecimateOptions) -> Decimated {
    decimate_clear_of(mesh, opts, &|m: &Mesh| vec![false; m.triangles.len()])
}

/// Cosine of the largest angle between a decimated triangle's normal and the fine surface's
/// normal at the point nearest its centre (60 degrees): a triangle tilted further is folded
/// over (a collapse flipped it) or stands across the surface, whatever its distance.
const MAX_TILT_COS: f64 = 0.5;

/// Edges shorter than this (mm) left where a folded spike was removed are collapsed (pinched
/// sheets are parted by 1e-3 mm, so their needles are shorter).
const NEEDLE_EDGE_MM: f64 = 2.5e-3;

/// Simplifier runs before giving up and keeping the fine mesh.
const MAX_RUNS: usize = 12;

/// Decimates a closed, oriented, manifold `mesh` within `opts` and keeps it clear of an object:
/// `keep_out(m)` flags, per triangle of a mesh `m`, where it comes closer to the object than the
/// caller's checks allow. Besides the measured deviation, a decimation is accepted only when it
/// has no self-intersection ([`TriangleBvh::self_intersecting`]), no triangle tilted more than
/// 60 degrees from the fine surface (folds), and no keep-out violation where the fine mesh had
/// none nearby (those are the caller's to cut). Around each defect the fine vertices are locked
/// and the simplification rerun, so the rest of the mesh stays decimated.
pub fn decimate_clear_of(mesh: &Mesh, opts: &DecimateOptions, keep_out: &(dyn Fn(&Mesh) -> Vec<bool> + Sync)) -> Decimated {
    let fine_triangles = mesh.triangles.len();
    let input = mesh;
    let keep = || Decimated { mesh: input.clone(), fine_triangles, deviation_mm: 0.0, decimated: false };
    if fine_triangles == 0 || !(opts.max_deviation_mm > 0.0) {
        return keep();
    }
    let trace = std::env::var_os("AUTOCONNECT_TRACE").is_some();
    // The level-set mesh itself may hold zero-volume folded spikes (root-found vertices that
    // crossed, sheets parted by `unpinch`): those are removed first, and the needles left where
    // they stood collapsed, so that the decimation starts from a surface without them. The
    // deviation is then measured from that repaired surface.
    let repaired;
    let mesh = {
        let bad = TriangleBvh::new(input).self_intersecting();
        let before = bad.iter().filter(|&&x| x).count();
        if before == 0 {
            input
        } else {
            let (m, spikes) = crate::mesh::clean::remove_folded_spikes(input, &bad);
            let (m, collapsed) = crate::mesh::clean::collapse_short_edges(&m, NEEDLE_EDGE_MM);
            if trace {
                let after = TriangleBvh::new(&m).self_intersecting().iter().filter(|&&x| x).count();
                eprintln!("[decimate] level-set mesh: {before} self-intersecting triangles; {spikes} folded spikes removed, {collapsed} needle edges collapsed, {after} left");
            }
            repaired = m;
            &repaired
        }
    };
    // Positions relative to the box centre, so f32 keeps about 1e-5 mm on objects of a metre.
    let centre = mesh.bbox().center();
    let positions: Vec<[f32; 3]> =
        mesh.vertices.iter().map(|p| [(p.x - centre.x) as f32, (p.y - centre.y) as f32, (p.z - centre.z) as f32]).collect();
    let indices: Vec<u32> = mesh.triangles.iter().flatten().copied().collect();
    let fine_tree = std::sync::OnceLock::new();
    let fine_keep_out = std::sync::OnceLock::new();
    let (weld, _) = mesh.position_ids();
    let mut ring: Vec<Vec<u32>> = vec![Vec::new(); mesh.vertices.len()];
    for t in &mesh.triangles {
        for k in 0..3 {
            ring[t[k] as usize].push(t[(k + 1) % 3]);
            ring[t[(k + 1) % 3] as usize].push(t[k]);
        }
    }
    // The simplifier's error is a quadric estimate (distances to the planes of the removed
    // faces, at the kept vertices), which a chord across a curved part can exceed: aim below the
    // bound, measure, and tighten in proportion to the overshoot.
    let mut bound = 0.8 * opts.max_deviation_mm;
    // Locks only accumulate: each one marks a place where a collapse broke the mesh.
    let mut lock = vec![false; mesh.vertices.len()];
    let (mut manifold_rounds, mut defect_rounds) = (0, 0);
    for _ in 0..MAX_RUNS {
        let out = meshopt::simplify_with_locks_decoder(
            &indices,
            &positions,
            &lock,
            0,
            bound as f32,
            meshopt::SimplifyOptions::ErrorAbsolute,
            None,
        );
        if out.len() / 3 >= mesh.triangles.len() {
            return keep();
        }
        // Its collapses do not always keep the surface manifold (two sheets brought onto one
        // edge): the vertices around such an edge are locked and the simplification rerun.
        let bad = non_manifold_vertices(&out, &weld);
        if !bad.is_empty() {
            if trace {
                eprintln!("[decimate] bound {bound:.4} mm, lock round {manifold_rounds}: {} non-manifold vertices", bad.len());
            }
            manifold_rounds += 1;
            if manifold_rounds % 4 == 0 {
                bound *= 0.5;
            }
            for &v in &out {
                if bad.contains(&weld[v as usize]) {
                    lock[v as usize] = true;
                    ring[v as usize].iter().for_each(|&n| lock[n as usize] = true);
                }
            }
            continue;
        }
        let (candidate, used) = compact(mesh, &out);
        if let Some(p) = crate::mesh::check::inspect(&candidate).problems() {
            if trace {
                eprintln!("[decimate] bound {bound:.4} mm: {} tris, {p}", candidate.triangles.len());
            }
            bound *= 0.5;
            continue;
        }
        let tree = fine_tree.get_or_init(|| TriangleBvh::new(mesh));
        let coarse_tree = TriangleBvh::new(&candidate);
        let (deviation, tilted) = measure(mesh, tree, &candidate, &coarse_tree);
        if trace {
            eprintln!("[decimate] bound {bound:.4} mm: {} tris, measured deviation {deviation:.4} mm", candidate.triangles.len());
        }
        if deviation > opts.max_deviation_mm {
            bound *= (0.9 * opts.max_deviation_mm / deviation).clamp(0.2, 0.9);
            continue;
        }
        // Defects the deviation cannot see: folds and crossings lie on the surface.
        let crossing = coarse_tree.self_intersecting();
        let close = keep_out(&candidate);
        let radius = |t: usize| {
            let c = candidate.barycentre(t);
            (c, candidate.corners(t).iter().map(|p| (p - c).norm()).fold(0.0, f64::max))
        };
        // Where the fine mesh is too close as well, the caller cuts the object's neighbourhood
        // out; only what the decimation made worse is redone here.
        let fine_close: &[bool] = if close.iter().any(|&x| x) { fine_keep_out.get_or_init(|| keep_out(mesh)) } else { &[] };
        let new_close: Vec<bool> = (0..candidate.triangles.len())
            .into_par_iter()
            .map(|t| {
                if !close.get(t).copied().unwrap_or(false) {
                    return false;
                }
                let (c, r) = radius(t);
                let mut near = false;
                tree.for_each_within(&c, r, |u, _, _| near |= fine_close.get(u).copied().unwrap_or(false));
                !near
            })
            .collect();
        let defects: Vec<usize> = (0..candidate.triangles.len()).filter(|&t| crossing[t] || tilted[t] || new_close[t]).collect();
        if trace {
            let count = |f: &[bool]| f.iter().filter(|&&x| x).count();
            eprintln!(
                "[decimate] defect round {defect_rounds}: {} self-intersecting, {} tilted, {} too close to the object ({} where the fine mesh is too)",
                count(&crossing),
                count(&tilted),
                count(&new_close),
                count(&close) - count(&new_close)
            );
        }
        if defects.is_empty() {
            return Decimated { mesh: candidate, fine_triangles, deviation_mm: deviation, decimated: true };
        }
        // Chords too close all over (an object as curved as the shell, hugging it): the bound
        // is what is too loose, not a few collapses.
        let too_close = new_close.iter().filter(|&&x| x).count();
        if too_close * 100 > candidate.triangles.len() {
            bound *= 0.7;
            continue;
        }
        // Lock the fine mesh around each defect (a wider ball each round), so the collapses
        // that made it cannot happen again.
        let grow = 1.0 + 0.5 * defect_rounds as f64;
        defect_rounds += 1;
        for t in defects {
            let (c, r) = radius(t);
            for &v in &candidate.triangles[t] {
                lock[used[v as usize] as usize] = true;
            }
            tree.for_each_within(&c, grow * r, |u, _, _| mesh.triangles[u].iter().for_each(|&v| lock[v as usize] = true));
        }
    }
    if trace {
        eprintln!("[decimate] no decimation passed in {MAX_RUNS} runs: the fine mesh is kept");
    }
    keep()
}

/// Welded ids of the end points of edges (of the flat triangle list `indices`) that are not
/// shared by exactly two triangles running them in opposite directions.
fn non_manifold_vertices(indices: &[u32], weld: &[u32]) -> std::collections::HashSet<u32> {
    let mut directed: std::collections::HashMap<(u32, u32), u32> = std::collections::HashMap::new();
    for t in indices.chunks_exact(3) {
        for k in 0..3 {
            let e = (weld[t[k] as usize], weld[t[(k + 1) % 3] as usize]);
            *directed.entry(e).or_default() += 1;
        }
    }
    directed
        .iter()
        .filter(|(&(a, b), &n)| n != 1 || directed.get(&(b, a)) != Some(&1))
        .flat_map(|(&(a, b), _)| [a, b])
        .collect()
}

/// The mesh with triangles `indices` (flat, into `mesh.vertices`), keeping only used vertices;
/// also the index into `mesh.vertices` of each of its vertices.
fn compact(mesh: &Mesh, indices: &[u32]) -> (Mesh, Vec<u32>) {
    let mut map = vec![u32::MAX; mesh.vertices.len()];
    let mut vertices = Vec::new();
    let mut used = Vec::new();
    let mut triangles = Vec::with_capacity(indices.len() / 3);
    for t in indices.chunks_exact(3) {
        let mut tri = [0u32; 3];
        for k in 0..3 {
            let v = t[k] as usize;
            if map[v] == u32::MAX {
                map[v] = vertices.len() as u32;
                vertices.push(mesh.vertices[v]);
                used.push(v as u32);
            }
            tri[k] = map[v];
        }
        triangles.push(tri);
    }
    (Mesh::new(vertices, triangles), used)
}

/// Two-sided sampled distance between `fine` (with its tree) and `coarse`, mm: every fine vertex
/// to the coarse surface, and every coarse triangle's centre and edge midpoints to the fine one.
pub fn deviation(fine: &Mesh, fine_tree: &TriangleBvh, coarse: &Mesh) -> f64 {
    measure(fine, fine_tree, coarse, &TriangleBvh::new(coarse)).0
}

/// [`deviation`] with the coarse mesh's tree, and per coarse triangle whether its normal is
/// tilted more than [`MAX_TILT_COS`] allows from the fine surface's pseudo-normal at the point
/// nearest its centre.
fn measure(fine: &Mesh, fine_tree: &TriangleBvh, coarse: &Mesh, coarse_tree: &TriangleBvh) -> (f64, Vec<bool>) {
    let far = |tree: &TriangleBvh, p: &Point3<f64>| tree.nearest(p, f64::INFINITY).map_or(f64::INFINITY, |n| n.distance);
    let a = fine.vertices.par_iter().map(|p| far(coarse_tree, p)).reduce(|| 0.0, f64::max);
    let per_triangle: Vec<(f64, bool)> = (0..coarse.triangles.len())
        .into_par_iter()
        .map(|t| {
            let [p, q, r] = coarse.corners(t);
            let centre = Point3::from((p.coords + q.coords + r.coords) / 3.0);
            let samples = [nalgebra::center(&p, &q), nalgebra::center(&q, &r), nalgebra::center(&r, &p)];
            let gap = samples.iter().map(|s| far(fine_tree, s)).fold(0.0, f64::max);
            match fine_tree.nearest(&centre, f64::INFINITY) {
                Some(n) => {
                    let normal = fine_tree.pseudo_normal(&n).try_normalize(1e-300).unwrap_or_else(nalgebra::Vector3::zeros);
                    (gap.max(n.distance), !(coarse.normal(t).dot(&normal) >= MAX_TILT_COS))
                }
                None => (f64::INFINITY, true),
            }
        })
        .collect();
    let b = per_triangle.iter().map(|x| x.0).fold(0.0, f64::max);
    (a.max(b), per_triangle.into_iter().map(|x| x.1).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::manifold::Solid;

    #[test]
    fn a_finely_meshed_sphere_shrinks_within_the_bound_and_stays_closed() {
        let fine = Solid::sphere(20.0, 256).unwrap().to_mesh();
        let d = decimate(&fine, &DecimateOptions { max_deviation_mm: 0.05, max_triangles: 60_000 });
        assert!(d.decimated);
        assert!(d.mesh.triangles.len() * 4 < fine.triangles.len(), "{} of {}", d.mesh.triangles.len(), fine.triangles.len());
        assert!(d.deviation_mm <= 0.05 && d.deviation_mm > 0.0, "{}", d.deviation_mm);
        assert!(crate::mesh::check::inspect(&d.mesh).printable());
        assert!((d.mesh.volume() / fine.volume() - 1.0).abs() < 0.01);
        // Every vertex is one of the fine mesh's vertices.
        assert!(d.mesh.vertices.iter().all(|p| fine.vertices.contains(p)));
    }

    /// Per triangle of `coarse`: its normal is tilted more than 60 degrees from `fine`'s at the
    /// point nearest its centre.
    fn tilted(fine: &Mesh, coarse: &Mesh) -> usize {
        measure(fine, &TriangleBvh::new(fine), coarse, &TriangleBvh::new(coarse)).1.iter().filter(|&&x| x).count()
    }

    #[test]
    fn a_level_set_cup_decimates_without_folds_or_self_intersections() {
        // The grid mesh of a cup below a sphere's equator (the solids test's): quadric collapses
        // folded two triangles flat onto each other at its rounded rim (normals -0.99999999
        // apart), which the deviation cannot see and which flipped the inside test there.
        let r = 20.0;
        let s = Solid::sphere(r, 96).unwrap().to_mesh();
        let cup: Vec<usize> = (0..s.triangles.len()).filter(|&t| s.barycentre(t).z < -0.2 * r).collect();
        let opts = crate::freeform::thicken::ShellSolidOptions { resolution_mm: 0.75, decimate: None, ..Default::default() };
        let fine = crate::freeform::thicken::solidify(&s, &cup, &opts).unwrap();
        let d = decimate(&fine, &DecimateOptions::default());
        assert!(d.decimated && d.mesh.triangles.len() * 3 < fine.triangles.len(), "{} of {}", d.mesh.triangles.len(), fine.triangles.len());
        let crossing = TriangleBvh::new(&d.mesh).self_intersecting().iter().filter(|&&x| x).count();
        assert_eq!(crossing, 0, "self-intersecting triangles");
        assert_eq!(tilted(&fine, &d.mesh), 0, "folded triangles");
        assert!(crate::mesh::check::inspect(&d.mesh).printable());
    }

    #[test]
    fn a_keep_out_holds_the_chords_off_an_object_just_inside() {
        // A keep-out 0.02 mm inside the fine sphere's innermost face centre: chords at the full
        // 0.05 mm deviation cross it, so the decimation must hold them off (a tighter bound).
        let fine = Solid::sphere(20.0, 256).unwrap().to_mesh();
        let inner = (0..fine.triangles.len()).map(|t| fine.barycentre(t).coords.norm()).fold(f64::INFINITY, f64::min);
        let keep_out = |m: &Mesh| (0..m.triangles.len()).map(|t| m.barycentre(t).coords.norm() < inner - 0.02).collect::<Vec<bool>>();
        assert!(!keep_out(&fine).iter().any(|&x| x), "the fine mesh keeps the gap");
        let plain = decimate(&fine, &DecimateOptions::default());
        assert!(keep_out(&plain.mesh).iter().any(|&x| x), "without the keep-out some chord comes closer");
        let d = decimate_clear_of(&fine, &DecimateOptions::default(), &keep_out);
        assert!(d.decimated && d.mesh.triangles.len() * 4 < 3 * fine.triangles.len(), "{} of {}", d.mesh.triangles.len(), fine.triangles.len());
        assert!(!keep_out(&d.mesh).iter().any(|&x| x));
        assert!(d.deviation_mm <= 0.05);
        assert!(crate::mesh::check::inspect(&d.mesh).printable());
    }

    #[test]
    fn a_mesh_with_nothing_to_remove_is_kept() {
        let cube = Solid::cube([10.0; 3], true).unwrap().to_mesh();
        let d = decimate(&cube, &DecimateOptions::default());
        assert_eq!(d.mesh.triangles.len(), cube.triangles.len());
        assert_eq!(d.deviation_mm, 0.0);
    }
}
