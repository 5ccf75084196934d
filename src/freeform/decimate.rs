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

/// Decimates a closed, oriented, manifold `mesh` within `opts` (see the module doc).
pub fn decimate(mesh: &Mesh, opts: &DecimateOptions) -> Decimated {
    let fine_triangles = mesh.triangles.len();
    let keep = || Decimated { mesh: mesh.clone(), fine_triangles, deviation_mm: 0.0, decimated: false };
    if fine_triangles == 0 || !(opts.max_deviation_mm > 0.0) {
        return keep();
    }
    // Positions relative to the box centre, so f32 keeps about 1e-5 mm on objects of a metre.
    let centre = mesh.bbox().center();
    let positions: Vec<[f32; 3]> =
        mesh.vertices.iter().map(|p| [(p.x - centre.x) as f32, (p.y - centre.y) as f32, (p.z - centre.z) as f32]).collect();
    let indices: Vec<u32> = mesh.triangles.iter().flatten().copied().collect();
    let fine_tree = std::sync::OnceLock::new();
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
    let trace = std::env::var_os("AUTOCONNECT_TRACE").is_some();
    let mut bound = 0.8 * opts.max_deviation_mm;
    for _ in 0..4 {
        // Its collapses do not always keep the surface manifold (two sheets brought onto one
        // edge): the vertices around such an edge are locked and the simplification rerun.
        let mut lock = vec![false; mesh.vertices.len()];
        for round in 0..4 {
            let out = meshopt::simplify_with_locks_decoder(
                &indices,
                &positions,
                &lock,
                0,
                bound as f32,
                meshopt::SimplifyOptions::ErrorAbsolute,
                None,
            );
            if out.len() / 3 >= fine_triangles {
                return keep();
            }
            let bad = non_manifold_vertices(&out, &weld);
            if !bad.is_empty() {
                if trace {
                    eprintln!("[decimate] bound {bound:.4} mm, lock round {round}: {} non-manifold vertices", bad.len());
                }
                if round == 3 {
                    bound *= 0.5;
                }
                for t in out.chunks_exact(3) {
                    for &v in t {
                        if bad.contains(&weld[v as usize]) {
                            lock[v as usize] = true;
                            ring[v as usize].iter().for_each(|&n| lock[n as usize] = true);
                        }
                    }
                }
                continue;
            }
            let candidate = compact(mesh, &out);
            if let Some(p) = crate::mesh::check::inspect(&candidate).problems() {
                if trace {
                    eprintln!("[decimate] bound {bound:.4} mm: {} tris, {p}", candidate.triangles.len());
                }
                bound *= 0.5;
                break;
            }
            let tree = fine_tree.get_or_init(|| TriangleBvh::new(mesh));
            let deviation = deviation(mesh, tree, &candidate);
            if trace {
                eprintln!("[decimate] bound {bound:.4} mm: {} tris, measured deviation {deviation:.4} mm", candidate.triangles.len());
            }
            if deviation <= opts.max_deviation_mm {
                return Decimated { mesh: candidate, fine_triangles, deviation_mm: deviation, decimated: true };
            }
            bound *= (0.9 * opts.max_deviation_mm / deviation).clamp(0.2, 0.9);
            break;
        }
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

/// The mesh with triangles `indices` (flat, into `mesh.vertices`), keeping only used vertices.
fn compact(mesh: &Mesh, indices: &[u32]) -> Mesh {
    let mut map = vec![u32::MAX; mesh.vertices.len()];
    let mut vertices = Vec::new();
    let mut triangles = Vec::with_capacity(indices.len() / 3);
    for t in indices.chunks_exact(3) {
        let mut tri = [0u32; 3];
        for k in 0..3 {
            let v = t[k] as usize;
            if map[v] == u32::MAX {
                map[v] = vertices.len() as u32;
                vertices.push(mesh.vertices[v]);
            }
            tri[k] = map[v];
        }
        triangles.push(tri);
    }
    Mesh::new(vertices, triangles)
}

/// Two-sided sampled distance between `fine` (with its tree) and `coarse`, mm: every fine vertex
/// to the coarse surface, and every coarse triangle's centre and edge midpoints to the fine one.
pub fn deviation(fine: &Mesh, fine_tree: &TriangleBvh, coarse: &Mesh) -> f64 {
    let coarse_tree = TriangleBvh::new(coarse);
    let far = |tree: &TriangleBvh, p: &Point3<f64>| tree.nearest(p, f64::INFINITY).map_or(f64::INFINITY, |n| n.distance);
    let a = fine.vertices.par_iter().map(|p| far(&coarse_tree, p)).reduce(|| 0.0, f64::max);
    let b = (0..coarse.triangles.len())
        .into_par_iter()
        .map(|t| {
            let [p, q, r] = coarse.corners(t);
            let samples = [
                Point3::from((p.coords + q.coords + r.coords) / 3.0),
                nalgebra::center(&p, &q),
                nalgebra::center(&q, &r),
                nalgebra::center(&r, &p),
            ];
            samples.iter().map(|s| far(fine_tree, s)).fold(0.0, f64::max)
        })
        .reduce(|| 0.0, f64::max);
    a.max(b)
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

    #[test]
    fn a_mesh_with_nothing_to_remove_is_kept() {
        let cube = Solid::cube([10.0; 3], true).unwrap().to_mesh();
        let d = decimate(&cube, &DecimateOptions::default());
        assert_eq!(d.mesh.triangles.len(), cube.triangles.len());
        assert_eq!(d.deviation_mm, 0.0);
    }
}
