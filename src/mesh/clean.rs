//! The one cleaned triangle list every mesh writer uses.
//!
//! STL and 3MF both store single-precision (`f32`) coordinates, while our meshes are `f64`
//! (manifold's 64-bit mesh output). Two distinct `f64` vertices can round to the same `f32`
//! point, which turns a sliver into a zero-area triangle: an STL reader that welds by position
//! drops it, an indexed 3MF keeps it and then an edge is shared by three triangles. So before
//! anything is written, [`for_writing`] rounds every vertex to `f32`, welds identical positions,
//! after collapsing edges shorter than `f32` resolves along the surface (so rounding never merges
//! vertices that are not joined by an edge), drops triangles that collapsed, removes slivers
//! (zero or unresolvably small height, whose normal `f32` cannot carry) by flipping their longest
//! edge, and removes duplicated triangles. STL and 3MF are then written from the same list, so `autoconnect
//! check`, admesh and PrusaSlicer see the same surface in both.

use super::Mesh;
use nalgebra::Point3;
use crate::hashing::HashMap;

/// What [`for_writing`] changed, for tests and diagnostics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CleanStats {
    /// Edges shorter than `f32` resolves, collapsed before rounding.
    pub collapsed_edges: usize,
    /// Vertices merged into another at the same `f32` position.
    pub welded_vertices: usize,
    /// Triangles dropped because two corners became one vertex.
    pub collapsed_triangles: usize,
    /// Slivers (height below what `f32` resolves, collinear corners included) removed by an
    /// edge flip.
    pub flipped_slivers: usize,
    /// Slivers left because no flip could remove them.
    pub zero_area_left: usize,
    /// Triangles dropped as duplicates (same corners; opposite pairs cancel).
    pub duplicate_triangles: usize,
}

/// Edges shorter than this (mm) are collapsed before writing: a micrometre, far below what a
/// printer resolves. A needle triangle with a shorter edge beside two long ones (a boolean's
/// sliver: 28.7 mm x 0.1 um seen on a fused bunny) has a normal that readers computing in f32
/// (admesh, slicers) get a few degrees off ours, so admesh "fixes" it and the checkers disagree.
pub const MIN_WRITTEN_EDGE_MM: f64 = 1e-3;

/// The mesh as it will be written: `f32` positions, welded, no collapsed, zero-area or duplicated
/// triangles, unused vertices dropped. See the module docs.
pub fn for_writing(mesh: &Mesh) -> Mesh {
    for_writing_with_stats(mesh).0
}

/// As [`for_writing`], also saying what was changed.
pub fn for_writing_with_stats(mesh: &Mesh) -> (Mesh, CleanStats) {
    let mut stats = CleanStats::default();
    // 0. Edges shorter than what f32 resolves at this size, or than a micrometre: collapse them
    // first, along the edge (so the surface stays closed), rather than letting rounding merge
    // unrelated vertices or leaving needles whose normals other readers compute differently.
    let max_abs = mesh.vertices.iter().flat_map(|p| [p.x.abs(), p.y.abs(), p.z.abs()]).fold(0.0, f64::max);
    let eps = (16.0 * f32::EPSILON as f64 * max_abs).max(MIN_WRITTEN_EDGE_MM);
    let (collapsed_mesh, n) = collapse_short_edges(mesh, eps);
    stats.collapsed_edges = n;
    let mesh = &collapsed_mesh;
    // 1. Round to f32 (+0.0 folds -0.0 into 0.0) and weld identical positions.
    let mut ids: HashMap<[u32; 3], u32> = HashMap::with_capacity_and_hasher(mesh.vertices.len(), Default::default());
    let mut vertices: Vec<Point3<f64>> = Vec::with_capacity(mesh.vertices.len());
    let remap: Vec<u32> = mesh
        .vertices
        .iter()
        .map(|p| {
            let q = [p.x as f32 + 0.0, p.y as f32 + 0.0, p.z as f32 + 0.0];
            let key = [q[0].to_bits(), q[1].to_bits(), q[2].to_bits()];
            *ids.entry(key).or_insert_with(|| {
                vertices.push(Point3::new(q[0] as f64, q[1] as f64, q[2] as f64));
                (vertices.len() - 1) as u32
            })
        })
        .collect();
    stats.welded_vertices = mesh.vertices.len() - vertices.len();
    // 2. Drop triangles that collapsed.
    let mut tris: Vec<[u32; 3]> = Vec::with_capacity(mesh.triangles.len());
    for t in &mesh.triangles {
        let t = [remap[t[0] as usize], remap[t[1] as usize], remap[t[2] as usize]];
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            stats.collapsed_triangles += 1;
        } else {
            tris.push(t);
        }
    }
    // 3. Zero-area slivers: flip their longest edge with the neighbour across it.
    let (flipped, left) = flip_slivers(&vertices, &mut tris, eps);
    stats.flipped_slivers = flipped;
    stats.zero_area_left = left;
    // 4. Duplicates: per corner set, keep the net orientation once.
    stats.duplicate_triangles = drop_duplicates(&mut tris);
    // 5. Compact.
    let mut out = Mesh { vertices, triangles: tris };
    out = compact(&out);
    (out, stats)
}

/// Collapses edges shorter than `eps` (mm) into their midpoint, shortest first, when that keeps
/// the surface a closed 2-manifold (the link condition: the edge's two ends share no neighbour
/// but the two corners opposite it), until none is left that can go (a collapse can bring a
/// neighbour within `eps`; cleaning must give the same mesh when run again). Returns the mesh
/// and how many edges were collapsed.
pub fn collapse_short_edges(mesh: &Mesh, eps: f64) -> (Mesh, usize) {
    let (mut m, mut done) = collapse_short_edges_once(mesh, eps);
    let mut last = done;
    // Each pass removes at least one vertex, so this ends; a few passes settle real meshes.
    while last > 0 {
        let (next, n) = collapse_short_edges_once(&m, eps);
        m = next;
        last = n;
        done += n;
    }
    (m, done)
}

/// One pass of [`collapse_short_edges`] over the edges short at its start.
fn collapse_short_edges_once(mesh: &Mesh, eps: f64) -> (Mesh, usize) {
    let mut v = mesh.vertices.clone();
    let mut tris = mesh.triangles.clone();
    let len = |v: &[Point3<f64>], a: u32, b: u32| (v[a as usize] - v[b as usize]).norm();
    let mut short: Vec<(f64, u32, u32)> = Vec::new();
    for t in &tris {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let l = len(&v, a, b);
            if a < b && l < eps {
                short.push((l, a, b));
            }
        }
    }
    if short.is_empty() {
        return (mesh.clone(), 0);
    }
    short.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut around: Vec<Vec<usize>> = vec![Vec::new(); v.len()];
    for (i, t) in tris.iter().enumerate() {
        for &x in t {
            around[x as usize].push(i);
        }
    }
    let mut alive = vec![true; tris.len()];
    let mut merged_into: Vec<u32> = (0..v.len() as u32).collect();
    let neighbours = |tris: &[[u32; 3]], alive: &[bool], around: &[Vec<usize>], x: u32| -> Vec<u32> {
        let mut n: Vec<u32> = around[x as usize].iter().filter(|&&t| alive[t]).flat_map(|&t| tris[t]).filter(|&y| y != x).collect();
        n.sort_unstable();
        n.dedup();
        n
    };
    let mut done = 0;
    for (_, a, b) in short {
        // Both ends must still be themselves and still joined by a short edge.
        if merged_into[a as usize] != a || merged_into[b as usize] != b || len(&v, a, b) >= eps {
            continue;
        }
        let shared: Vec<usize> = around[a as usize].iter().copied().filter(|&t| alive[t] && tris[t].contains(&b)).collect();
        if shared.len() != 2 {
            continue;
        }
        let opposite: Vec<u32> = shared.iter().map(|&t| tris[t].iter().copied().find(|&x| x != a && x != b).expect("a third corner")).collect();
        let na = neighbours(&tris, &alive, &around, a);
        let nb = neighbours(&tris, &alive, &around, b);
        let common: Vec<u32> = na.iter().copied().filter(|x| nb.binary_search(x).is_ok()).collect();
        if common.len() != 2 || !opposite.iter().all(|o| common.contains(o)) || opposite[0] == opposite[1] {
            continue;
        }
        v[a as usize] = nalgebra::center(&v[a as usize], &v[b as usize]);
        for &t in &shared {
            alive[t] = false;
        }
        let moved: Vec<usize> = around[b as usize].iter().copied().filter(|&t| alive[t]).collect();
        for t in moved {
            for x in tris[t].iter_mut() {
                if *x == b {
                    *x = a;
                }
            }
            around[a as usize].push(t);
        }
        merged_into[b as usize] = a;
        done += 1;
    }
    let kept: Vec<[u32; 3]> = tris.iter().zip(&alive).filter(|(_, &l)| l).map(|(t, _)| *t).collect();
    (compact(&Mesh { vertices: v, triangles: kept }), done)
}

/// Removes folded spikes: a vertex with exactly three triangles `(v, a, b)`, `(v, b, c)`,
/// `(v, c, a)`, one of them flagged in `bad` (a self-intersection, see
/// [`crate::mesh::bvh::TriangleBvh::self_intersecting`]), is dropped and its three triangles
/// replaced by `(a, b, c)`, which keeps the surface closed and oriented (a level-set mesher's
/// zero-volume fins are such tetrahedral spikes). Skipped where `(a, b, c)` already exists.
/// Returns the mesh (unused vertices dropped) and how many spikes were removed.
pub fn remove_folded_spikes(mesh: &Mesh, bad: &[bool]) -> (Mesh, usize) {
    let mut around: Vec<Vec<usize>> = vec![Vec::new(); mesh.vertices.len()];
    for (i, t) in mesh.triangles.iter().enumerate() {
        for &x in t {
            around[x as usize].push(i);
        }
    }
    let mut faces: crate::hashing::HashSet<[u32; 3]> = mesh.triangles.iter().map(|t| sorted(*t)).collect();
    let mut alive = vec![true; mesh.triangles.len()];
    let mut added = Vec::new();
    for v in 0..mesh.vertices.len() as u32 {
        let fan = &around[v as usize];
        if fan.len() != 3 || !fan.iter().any(|&t| bad.get(t).copied().unwrap_or(false)) || !fan.iter().all(|&t| alive[t]) {
            continue;
        }
        // The edge opposite v in each fan triangle, in that triangle's direction.
        let mut next: HashMap<u32, u32> = HashMap::default();
        for &t in fan {
            let tri = mesh.triangles[t];
            let k = tri.iter().position(|&x| x == v).unwrap_or(0);
            next.insert(tri[(k + 1) % 3], tri[(k + 2) % 3]);
        }
        let Some(&a) = next.keys().min() else { continue };
        let Some(&b) = next.get(&a) else { continue };
        let Some(&c) = next.get(&b) else { continue };
        let face = [a, b, c];
        if next.len() != 3 || next.get(&c) != Some(&a) || a == b || b == c || c == a || faces.contains(&sorted(face)) {
            continue;
        }
        for &t in fan {
            alive[t] = false;
        }
        faces.insert(sorted(face));
        added.push(face);
    }
    let done = added.len();
    if done == 0 {
        return (mesh.clone(), 0);
    }
    let mut kept: Vec<[u32; 3]> = mesh.triangles.iter().zip(&alive).filter(|(_, &l)| l).map(|(t, _)| *t).collect();
    kept.extend(added);
    (compact(&Mesh { vertices: mesh.vertices.clone(), triangles: kept }), done)
}

fn sorted(mut t: [u32; 3]) -> [u32; 3] {
    t.sort_unstable();
    t
}

/// A triangle whose height over its longest edge is below this fraction of that edge is a
/// sliver: `f32` arithmetic (a slicer's, admesh's) gets its normal wrong by more than 0.001.
pub const SLIVER_ASPECT: f64 = 2e-4;

/// True when the triangle is a sliver: its height over its longest edge is below `h` (mm) or
/// [`SLIVER_ASPECT`] of that edge (exactly collinear corners included).
fn sliver(v: &[Point3<f64>], t: &[u32; 3], h: f64) -> bool {
    let (height, longest) = height_and_longest_edge(v, t);
    height <= h.max(SLIVER_ASPECT * longest)
}

/// The triangle's height over its longest edge (mm).
fn height(v: &[Point3<f64>], t: &[u32; 3]) -> f64 {
    height_and_longest_edge(v, t).0
}

/// The triangle's height over its longest edge and that edge's length (mm).
fn height_and_longest_edge(v: &[Point3<f64>], t: &[u32; 3]) -> (f64, f64) {
    let (a, b, c) = (v[t[0] as usize], v[t[1] as usize], v[t[2] as usize]);
    let longest = (b - a).norm().max((c - b).norm()).max((a - c).norm());
    ((b - a).cross(&(c - a)).norm() / longest.max(1e-300), longest)
}

/// Removes slivers (height below `h` mm, down to exactly collinear corners): the longest edge
/// `a -> b` of the sliver `(a, b, c)` is flipped with the neighbour `(b, a, d)` across it into `(a, c, d)` and
/// `(c, b, d)`, which keeps the surface closed; only when the thinner of the two new triangles is
/// thicker than the thinner of the two old ones, so the passes cannot go round in circles.
/// Returns (slivers removed, slivers left).
fn flip_slivers(v: &[Point3<f64>], tris: &mut [[u32; 3]], h: f64) -> (usize, usize) {
    let mut flipped = 0;
    // Each pass removes at least one sliver or stops; the bound guards against cycles.
    for _ in 0..64 {
        let slivers: Vec<usize> = (0..tris.len()).filter(|&i| sliver(v, &tris[i], h)).collect();
        if slivers.is_empty() {
            return (flipped, 0);
        }
        let mut edge: HashMap<(u32, u32), usize> = HashMap::with_capacity_and_hasher(tris.len() * 3, Default::default());
        for (i, t) in tris.iter().enumerate() {
            for k in 0..3 {
                edge.insert((t[k], t[(k + 1) % 3]), i);
            }
        }
        let mut dead = vec![false; tris.len()];
        let mut progress = false;
        for &s in &slivers {
            if dead[s] {
                continue;
            }
            let t = tris[s];
            // The longest edge (a -> b) and the corner c between them, in winding order a, b, c.
            let k = (0..3)
                .max_by(|&i, &j| {
                    let l = |k: usize| (v[t[(k + 1) % 3] as usize] - v[t[k] as usize]).norm_squared();
                    l(i).total_cmp(&l(j))
                })
                .expect("three edges");
            let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
            let Some(&n) = edge.get(&(b, a)) else { continue };
            if n == usize::MAX || dead[n] || n == s {
                continue;
            }
            let nt = tris[n];
            let Some(d) = nt.iter().copied().find(|&x| x != a && x != b) else { continue };
            if d == c || edge.contains_key(&(c, d)) || edge.contains_key(&(d, c)) {
                continue; // the flip would duplicate an edge
            }
            if height(v, &[c, a, d]).min(height(v, &[b, c, d])) <= height(v, &t).min(height(v, &nt)) {
                // A flat strip (d near the line a-b too): the flip would only trade this sliver
                // for one as thin, and repeated passes would go round in circles. Leave it.
                continue;
            }
            // Sliver (a, b, c) with c on segment a-b, neighbour (b, a, d): split the neighbour's
            // edge b -> a at c into (b, c, d) and (c, a, d), which take over the sliver's edges
            // b -> c and c -> a with their windings.
            tris[s] = [c, a, d];
            tris[n] = [b, c, d];
            for (x, y) in [(c, a), (a, d), (d, c), (b, c), (c, d), (d, b)] {
                edge.insert((x, y), usize::MAX);
            }
            dead[s] = true;
            dead[n] = true;
            flipped += 1;
            progress = true;
        }
        if !progress {
            return (flipped, slivers.len());
        }
    }
    let left = (0..tris.len()).filter(|&i| sliver(v, &tris[i], h)).count();
    (flipped, left)
}

/// Drops duplicated triangles: for each set of three corners the copies of one winding cancel
/// those of the other, and one copy of the net winding (if any) is kept. Returns how many
/// triangles were dropped.
fn drop_duplicates(tris: &mut Vec<[u32; 3]>) -> usize {
    let canonical = |t: &[u32; 3]| -> ([u32; 3], i32) {
        // Rotate so the smallest index is first; the winding is then read off the rest.
        let k = (0..3).min_by_key(|&k| t[k]).expect("three corners");
        let r = [t[k], t[(k + 1) % 3], t[(k + 2) % 3]];
        if r[1] < r[2] {
            (r, 1)
        } else {
            ([r[0], r[2], r[1]], -1)
        }
    };
    let mut net: HashMap<[u32; 3], i32> = HashMap::with_capacity_and_hasher(tris.len(), Default::default());
    for t in tris.iter() {
        let (key, s) = canonical(t);
        *net.entry(key).or_insert(0) += s;
    }
    if net.len() == tris.len() {
        return 0;
    }
    let before = tris.len();
    let mut kept: HashMap<[u32; 3], bool> = HashMap::default();
    tris.retain(|t| {
        let (key, s) = canonical(t);
        let n = net[&key];
        if n == 0 || n.signum() != s || kept.contains_key(&key) {
            return false;
        }
        kept.insert(key, true);
        true
    });
    before - tris.len()
}

/// The mesh without unused vertices (order of first use kept).
fn compact(m: &Mesh) -> Mesh {
    m.submesh(&(0..m.triangles.len()).collect::<Vec<_>>())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::check::inspect;
    use crate::mesh::tests::unit_cube;

    /// A cube of side `side` (mm) whose edge 4-5 (shared by the top face [4,5,6] and the y=0
    /// face [1,5,4]) is split at a vertex `gap` mm from corner 5, in both faces.
    fn cube_with_a_vertex_near_corner_5(side: f64, gap: f64) -> Mesh {
        let mut m = unit_cube().transformed(&nalgebra::Matrix4::new_scaling(side));
        let near = m.vertices[5] - nalgebra::Vector3::new(gap, 0.0, 0.0);
        m.vertices.push(near);
        let x = 8u32;
        m.triangles = m
            .triangles
            .iter()
            .flat_map(|t| match t {
                [4, 5, 6] => vec![[4, x, 6], [x, 5, 6]],
                [1, 5, 4] => vec![[1, 5, x], [1, x, 4]],
                t => vec![*t],
            })
            .collect();
        m
    }

    #[test]
    fn a_triangle_soup_is_welded_by_position() {
        let cube = unit_cube();
        let mut soup = Mesh::default();
        for t in 0..cube.triangles.len() {
            let base = soup.vertices.len() as u32;
            soup.vertices.extend(cube.corners(t));
            soup.triangles.push([base, base + 1, base + 2]);
        }
        let (c, s) = for_writing_with_stats(&soup);
        assert_eq!((s.welded_vertices, c.vertices.len()), (28, 8));
        assert!(inspect(&c).printable());
    }

    #[test]
    fn a_clean_cube_is_unchanged_but_for_compaction() {
        let (m, s) = for_writing_with_stats(&unit_cube());
        assert_eq!(s, CleanStats::default());
        assert_eq!(m.triangles.len(), 12);
        assert!(inspect(&m).printable());
    }

    #[test]
    fn vertices_that_meet_in_f32_are_merged_along_their_edge() {
        // Split the cube's top face edge (4, 5) at a vertex 1e-9 mm from corner 5: distinct in
        // f64, the same point in f32. The triangle using both becomes a collapsed sliver.
        let m = cube_with_a_vertex_near_corner_5(1.0, 1e-9);
        assert!(inspect(&m).printable());
        let (c, s) = for_writing_with_stats(&m);
        // The 1e-9 mm edge is collapsed along the surface before rounding.
        assert_eq!((s.collapsed_edges, s.welded_vertices, s.collapsed_triangles), (1, 0, 0));
        let r = inspect(&c);
        assert!(r.printable(), "{r:?}");
        assert_eq!((r.triangles, r.degenerate_triangles), (12, 0));
    }

    #[test]
    fn a_needle_beside_long_edges_is_collapsed_before_writing() {
        // A 30 mm cube whose top edge (4, 5) gets a vertex 0.1 um from corner 5: distinct even in
        // f32, but the needles it makes (30 mm x 0.1 um) have f32 normals a few degrees off, as
        // admesh reports ("normals fixed"). The edge is collapsed along the surface.
        let m = cube_with_a_vertex_near_corner_5(30.0, 1e-4);
        assert!(inspect(&m).printable());
        let (c, s) = for_writing_with_stats(&m);
        assert_eq!(s.collapsed_edges, 1, "{s:?}");
        let r = inspect(&c);
        assert!(r.printable(), "{r:?}");
        assert_eq!((r.triangles, r.degenerate_triangles), (12, 0));
        // The corner moved 0.05 um (to the edge midpoint): the volume by at most 900 mm^2 x that.
        assert!((r.volume - 27_000.0).abs() < 0.05, "{}", r.volume);
    }

    #[test]
    fn a_collinear_sliver_is_flipped_away_and_the_surface_stays_closed() {
        // Put a vertex at the middle of the cube's bottom diagonal 1-2 and split one bottom
        // triangle by it, leaving a zero-area triangle (mid, 2, 1) against the other.
        let mut m = unit_cube();
        m.vertices.push(Point3::new(0.5, 0.5, 0.0));
        let mid = 8u32;
        m.triangles.retain(|t| *t != [0, 2, 1]);
        m.triangles.push([0, 2, mid]);
        m.triangles.push([0, mid, 1]);
        m.triangles.push([mid, 2, 1]); // zero area: mid is on 2-1
        let before = inspect(&m);
        assert!(before.printable(), "{before:?}");
        assert_eq!(before.degenerate_triangles, 1);
        let (c, s) = for_writing_with_stats(&m);
        assert_eq!((s.flipped_slivers, s.zero_area_left), (1, 0));
        let r = inspect(&c);
        assert!(r.printable(), "{r:?}");
        assert_eq!(r.degenerate_triangles, 0);
        assert!((r.volume - 1.0).abs() < 1e-9);
    }

    #[test]
    fn a_strip_of_two_slivers_is_flipped_away_through_thicker_ones() {
        // Two vertices 10 nm either side of the bottom diagonal 1-2, 0.42 mm apart: the strip
        // between them is two slivers. The first flip makes two slightly thicker slivers (each
        // flip must thicken the thinner of its pair, so passes cannot go round in circles, as
        // they did 64 times on a mug shell); flipping those with the face's fans clears them.
        let mut m = unit_cube();
        let along = |t: f64, off: f64| Point3::new(1.0 - t - off, t - off, 0.0);
        m.vertices.push(along(0.3, 1e-5 / 2f64.sqrt()));
        m.vertices.push(along(0.6, -1e-5 / 2f64.sqrt()));
        let (m1, m2) = (8u32, 9u32);
        m.triangles.retain(|t| *t != [0, 2, 1] && *t != [1, 2, 3]);
        m.triangles.extend([[0, 2, m1], [0, m1, 1], [1, m2, 3], [m2, 2, 3], [1, m1, 2], [2, m2, 1]]);
        assert!(inspect(&m).printable());
        let (c, s) = for_writing_with_stats(&m);
        assert_eq!((s.flipped_slivers, s.zero_area_left), (3, 0), "{s:?}");
        let r = inspect(&c);
        assert!(r.printable(), "{r:?}");
        assert!((r.volume - 1.0).abs() < 1e-9);
        // Cleaning is idempotent: the written mesh comes back unchanged.
        let (again, s2) = for_writing_with_stats(&c);
        assert_eq!(again.triangles, c.triangles);
        assert_eq!(s2.flipped_slivers, 0);
    }

    #[test]
    fn duplicated_and_cancelling_triangles_are_removed() {
        let mut m = unit_cube();
        m.triangles.push(m.triangles[3]); // a duplicate
        m.triangles.push([0, 1, 7]); // a fin: both windings
        m.triangles.push([0, 7, 1]);
        let (c, s) = for_writing_with_stats(&m);
        assert_eq!(s.duplicate_triangles, 3);
        assert_eq!(c.triangles.len(), 12);
        assert!(inspect(&c).printable());
    }
}
