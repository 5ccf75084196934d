//! Topology and geometry checks of a mesh: watertight, consistently oriented, finite, genus.
//!
//! Vertices are first welded by exact position, so a mesh written as a triangle soup (STL) is
//! judged by its shape, not by how its file shares vertices.

use super::Mesh;
use serde::Serialize;
use crate::hashing::HashMap;

/// What [`inspect`] found in a mesh.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct MeshReport {
    /// Number of triangles.
    pub triangles: usize,
    /// Number of distinct vertex positions.
    pub vertices: usize,
    /// Edges used by exactly one triangle (holes).
    pub boundary_edges: usize,
    /// Edges used by three or more triangles.
    pub nonmanifold_edges: usize,
    /// Edges whose two triangles traverse them in the same direction (orientation flips).
    pub misoriented_edges: usize,
    /// Triangles with (near) zero area.
    pub degenerate_triangles: usize,
    /// Vertices with a NaN or infinite coordinate.
    pub non_finite_vertices: usize,
    /// Connected components (by shared edges).
    pub components: usize,
    /// Euler characteristic V - E + F.
    pub euler: i64,
    /// Genus assuming a closed orientable surface per component: (2C - euler) / 2.
    pub genus: i64,
    /// Signed volume in mesh units cubed.
    pub volume: f64,
    /// Surface area in mesh units squared.
    pub area: f64,
}

impl MeshReport {
    /// Closed: no boundary and no non-manifold edge.
    pub fn watertight(&self) -> bool {
        self.triangles > 0 && self.boundary_edges == 0 && self.nonmanifold_edges == 0
    }
    /// Watertight, consistently oriented, outward (positive volume) and finite.
    pub fn printable(&self) -> bool {
        self.watertight() && self.misoriented_edges == 0 && self.volume > 0.0 && self.non_finite_vertices == 0
    }
    /// One-line human summary of what is wrong, or `None` when printable.
    pub fn problems(&self) -> Option<String> {
        let mut p = Vec::new();
        if self.triangles == 0 {
            p.push("no triangles".to_string());
        }
        if self.non_finite_vertices > 0 {
            p.push(format!("{} vertices with NaN/infinite coordinates", self.non_finite_vertices));
        }
        if self.boundary_edges > 0 {
            p.push(format!("not watertight: {} boundary edges", self.boundary_edges));
        }
        if self.nonmanifold_edges > 0 {
            p.push(format!("non-manifold: {} edges shared by 3+ triangles", self.nonmanifold_edges));
        }
        if self.misoriented_edges > 0 {
            p.push(format!("inconsistent orientation on {} edges", self.misoriented_edges));
        }
        if self.triangles > 0 && self.volume <= 0.0 && self.watertight() {
            p.push(format!("volume {:.6} is not positive (inside out?)", self.volume));
        }
        if p.is_empty() {
            None
        } else {
            if self.degenerate_triangles > 0 {
                p.push(format!("{} degenerate (zero-area) triangles", self.degenerate_triangles));
            }
            Some(p.join("; "))
        }
    }
}

/// Inspects a mesh's topology (after exact-position welding) and geometry.
pub fn inspect(mesh: &Mesh) -> MeshReport {
    let non_finite_vertices = mesh
        .vertices
        .iter()
        .filter(|p| !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()))
        .count();
    let (remap, nv) = mesh.position_ids();
    // Directed edge counts.
    let mut edges: HashMap<(u32, u32), (u32, u32)> = HashMap::default(); // undirected -> (forward, backward)
    let mut degenerate = 0;
    let tris: Vec<[u32; 3]> = mesh
        .triangles
        .iter()
        .map(|t| [remap[t[0] as usize], remap[t[1] as usize], remap[t[2] as usize]])
        .collect();
    let mut collapsed = 0usize;
    for (i, t) in tris.iter().enumerate() {
        // A triangle with a repeated corner is a degenerate sliver, not a face: counting its
        // edges would make its neighbours' edge look shared by three faces (non-manifold).
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            degenerate += 1;
            collapsed += 1;
            continue;
        }
        if mesh.triangle_area(i) <= 1e-14 {
            degenerate += 1;
        }
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if a == b {
                continue;
            }
            let e = edges.entry((a.min(b), a.max(b))).or_insert((0, 0));
            if a < b {
                e.0 += 1
            } else {
                e.1 += 1
            }
        }
    }
    let mut boundary = 0;
    let mut nonmanifold = 0;
    let mut misoriented = 0;
    for &(f, b) in edges.values() {
        match f + b {
            1 => boundary += 1,
            2 => {
                if f != 1 {
                    misoriented += 1
                }
            }
            _ => nonmanifold += 1,
        }
    }
    // Components by union-find over vertices of triangles.
    let mut sets = super::union_find::UnionFind::new(nv);
    let mut used = vec![false; nv];
    for t in &tris {
        for k in 0..3 {
            used[t[k] as usize] = true;
        }
        sets.union(t[0], t[1]);
        sets.union(t[0], t[2]);
    }
    let used_count = used.iter().filter(|&&u| u).count();
    let components = (0..nv as u32).filter(|&v| used[v as usize] && sets.find(v) == v).count();
    let euler = used_count as i64 - edges.len() as i64 + (tris.len() - collapsed) as i64;
    MeshReport {
        triangles: mesh.triangles.len(),
        vertices: used_count,
        boundary_edges: boundary,
        nonmanifold_edges: nonmanifold,
        misoriented_edges: misoriented,
        degenerate_triangles: degenerate,
        non_finite_vertices,
        components,
        euler,
        genus: (2 * components as i64 - euler) / 2,
        volume: mesh.volume(),
        area: mesh.area(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::tests::unit_cube;

    #[test]
    fn a_closed_cube_is_printable_with_genus_zero() {
        let r = inspect(&unit_cube());
        assert!(r.printable(), "{:?}", r);
        assert_eq!((r.euler, r.genus, r.components), (2, 0, 1));
    }

    #[test]
    fn a_cube_missing_a_face_has_boundary_edges() {
        let mut m = unit_cube();
        m.triangles.truncate(10);
        let r = inspect(&m);
        assert!(!r.watertight());
        assert_eq!(r.boundary_edges, 4);
    }

    #[test]
    fn a_flipped_triangle_is_reported_as_misoriented() {
        let mut m = unit_cube();
        m.triangles[0].swap(1, 2);
        let r = inspect(&m);
        assert!(r.watertight() && !r.printable());
        assert_eq!(r.misoriented_edges, 3);
    }

    /// Input that broke it: a closed tetrahedron plus a zero-area triangle `1 2 2` was called
    /// "non-manifold: 1 edges shared by 3+ triangles".
    #[test]
    fn a_zero_area_triangle_is_degenerate_not_non_manifold() {
        let mut m = crate::mesh::tests::unit_cube();
        let t = m.triangles[0];
        m.triangles.push([t[0], t[1], t[1]]);
        let r = inspect(&m);
        assert_eq!(r.nonmanifold_edges, 0);
        assert_eq!(r.degenerate_triangles, 1);
        assert_eq!(r.genus, 0);
        assert!(r.printable(), "{:?}", r.problems());
        // When something else is wrong, the degenerate triangle is named as such.
        m.triangles.remove(1);
        let p = inspect(&m).problems().unwrap();
        assert!(p.contains("1 degenerate (zero-area) triangles") && !p.contains("non-manifold"), "{p}");
    }
}
