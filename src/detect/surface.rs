//! The mesh as detection sees it: triangles as oriented surface elements.
//!
//! Every non-degenerate triangle becomes an element with its centroid, area and unit face
//! normal (world mm); corners are welded by exact position ([`Mesh::position_ids`]) so STL
//! soups and UV seams connect; elements that share an edge are neighbours (the connectivity
//! RANSAC's largest-component rule runs on). Positions: #W welded vertices; triangles: #T.

use super::DetectError;
use crate::mesh::Mesh;
use nalgebra::{Point3, Vector3};
use crate::hashing::HashMap;

/// Triangles as oriented elements, with welded corners and edge adjacency.
pub struct Surface {
    /// Welded vertex positions (#W, mm).
    pub positions: Vec<Point3<f64>>,
    /// Welded corner ids of each element (#T).
    pub corners: Vec<[u32; 3]>,
    /// Index of each element's triangle in the input mesh.
    pub source: Vec<u32>,
    /// Centroid of each element.
    pub centroid: Vec<Point3<f64>>,
    /// Unit face normal of each element (outward for an outward-oriented mesh).
    pub face_normal: Vec<Vector3<f64>>,
    /// Area of each element (mm^2).
    pub area: Vec<f64>,
    /// Sum of `area`.
    pub total_area: f64,
    /// Edge neighbours of each element in CSR form: `adjacency[adj_start[t]..adj_start[t + 1]]`.
    pub adjacency: Vec<u32>,
    /// CSR offsets into `adjacency` (#T + 1).
    pub adj_start: Vec<u32>,
    /// Median edge length (mm).
    pub median_edge: f64,
    /// Length of the bounding box diagonal (mm).
    pub diagonal: f64,
}

impl Surface {
    /// Builds the elements of `mesh`; refuses an empty mesh, non-finite coordinates or a mesh
    /// with no triangle of positive area.
    pub fn new(mesh: &Mesh) -> Result<Surface, DetectError> {
        if mesh.triangles.is_empty() {
            return Err(DetectError::Empty);
        }
        if let Some(i) = mesh.vertices.iter().position(|p| !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite())) {
            return Err(DetectError::NotFinite { vertex: i });
        }
        let n = mesh.vertices.len();
        if let Some(t) = mesh.triangles.iter().position(|t| t.iter().any(|&i| i as usize >= n)) {
            return Err(DetectError::BadIndex { triangle: t });
        }
        let (ids, count) = mesh.position_ids();
        let mut positions = vec![Point3::origin(); count];
        for (i, &id) in ids.iter().enumerate() {
            positions[id as usize] = mesh.vertices[i];
        }
        let mut corners = Vec::with_capacity(mesh.triangles.len());
        let mut source = Vec::with_capacity(mesh.triangles.len());
        let mut centroid = Vec::with_capacity(mesh.triangles.len());
        let mut face_normal = Vec::with_capacity(mesh.triangles.len());
        let mut area = Vec::with_capacity(mesh.triangles.len());
        let mut edges = Vec::with_capacity(mesh.triangles.len() * 3);
        for (t, tri) in mesh.triangles.iter().enumerate() {
            let c = tri.map(|i| ids[i as usize]);
            if c[0] == c[1] || c[1] == c[2] || c[0] == c[2] {
                continue;
            }
            let [a, b, d] = c.map(|i| positions[i as usize]);
            let s = (b - a).cross(&(d - a));
            let len = s.norm();
            if !(len > 0.0) {
                continue;
            }
            for k in 0..3 {
                edges.push((positions[c[k] as usize] - positions[c[(k + 1) % 3] as usize]).norm());
            }
            corners.push(c);
            source.push(t as u32);
            centroid.push(Point3::from((a.coords + b.coords + d.coords) / 3.0));
            face_normal.push(s / len);
            area.push(0.5 * len);
        }
        if corners.is_empty() {
            return Err(DetectError::Degenerate);
        }
        edges.sort_by(f64::total_cmp);
        let median_edge = edges[edges.len() / 2];
        let total_area = area.iter().sum();
        let (adjacency, adj_start) = edge_adjacency(&corners);
        let bb = mesh.bbox();
        Ok(Surface {
            positions,
            corners,
            source,
            centroid,
            face_normal,
            area,
            total_area,
            adjacency,
            adj_start,
            median_edge,
            diagonal: bb.size().norm(),
        })
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.corners.len()
    }

    /// True when there are no elements (never, once built).
    pub fn is_empty(&self) -> bool {
        self.corners.is_empty()
    }

    /// Edge neighbours of element `t`.
    pub fn neighbours(&self, t: usize) -> &[u32] {
        &self.adjacency[self.adj_start[t] as usize..self.adj_start[t + 1] as usize]
    }

    /// The corner positions of element `t`.
    pub fn corner_points(&self, t: usize) -> [Point3<f64>; 3] {
        self.corners[t].map(|i| self.positions[i as usize])
    }

    /// The largest edge-connected group (by area) among the elements for which `keep` is
    /// true, as sorted element indices.
    pub fn largest_component(&self, keep: &[bool]) -> Vec<u32> {
        let mut seen = vec![false; self.len()];
        let mut best: (f64, Vec<u32>) = (0.0, Vec::new());
        let mut stack = Vec::new();
        for s in 0..self.len() {
            if !keep[s] || seen[s] {
                continue;
            }
            let mut group = Vec::new();
            let mut a = 0.0;
            seen[s] = true;
            stack.push(s as u32);
            while let Some(t) = stack.pop() {
                group.push(t);
                a += self.area[t as usize];
                for &u in self.neighbours(t as usize) {
                    if keep[u as usize] && !seen[u as usize] {
                        seen[u as usize] = true;
                        stack.push(u);
                    }
                }
            }
            if a > best.0 {
                best = (a, group);
            }
        }
        best.1.sort_unstable();
        best.1
    }
}

/// Elements sharing an edge (any number per edge, so non-manifold edges still connect).
fn edge_adjacency(corners: &[[u32; 3]]) -> (Vec<u32>, Vec<u32>) {
    let mut by_edge: HashMap<(u32, u32), Vec<u32>> = HashMap::with_capacity_and_hasher(corners.len() * 2, Default::default());
    for (t, c) in corners.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (c[k], c[(k + 1) % 3]);
            by_edge.entry((a.min(b), a.max(b))).or_default().push(t as u32);
        }
    }
    let mut lists: Vec<Vec<u32>> = vec![Vec::new(); corners.len()];
    for ts in by_edge.values() {
        for &t in ts {
            for &u in ts {
                if t != u {
                    lists[t as usize].push(u);
                }
            }
        }
    }
    let mut adjacency = Vec::new();
    let mut start = Vec::with_capacity(corners.len() + 1);
    start.push(0u32);
    for mut l in lists {
        l.sort_unstable();
        l.dedup();
        adjacency.extend(l);
        start.push(adjacency.len() as u32);
    }
    (adjacency, start)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> Mesh {
        let v = (0..8).map(|i| Point3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64)).collect();
        let t = vec![[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4], [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]];
        Mesh::new(v, t)
    }

    #[test]
    fn a_cube_has_twelve_elements_each_with_three_neighbours() {
        let s = Surface::new(&cube()).unwrap();
        assert_eq!(s.len(), 12);
        assert!((s.total_area - 6.0).abs() < 1e-12);
        assert!((0..12).all(|t| s.neighbours(t).len() == 3));
        assert_eq!(s.largest_component(&[true; 12]).len(), 12);
    }

    #[test]
    fn an_empty_or_nan_mesh_is_refused() {
        assert!(matches!(Surface::new(&Mesh::default()), Err(DetectError::Empty)));
        let mut m = cube();
        m.vertices[3].x = f64::NAN;
        assert!(matches!(Surface::new(&m), Err(DetectError::NotFinite { vertex: 3 })));
    }
}
