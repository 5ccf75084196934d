//! Triangle meshes: the one exchange type every pipeline stage uses.
//!
//! A [`Mesh`] is `V` (#V x 3 vertex positions, millimetres unless a caller says otherwise) and
//! `F` (#F x 3 vertex indices, counter-clockwise seen from outside). Loading and writing live in
//! [`io`], topology checks (watertight, oriented, genus) in [`check`], the triangle tree for
//! distances, ray casts and swept-triangle tests in [`bvh`], distances along edges in [`graph`], the triangle list every writer
//! uses in [`clean`], the print orientation (least support) in [`orient`].

pub mod bvh;
pub mod check;
pub mod clean;
pub mod graph;
pub mod io;
pub mod orient;
pub mod union_find;

use nalgebra::{Matrix4, Point3, Vector3};

/// The key of the exact position weld, the one rule every stage welds by: two vertices are the
/// same point when their coordinates are equal as numbers, so -0.0 welds with +0.0 (adding 0.0
/// turns -0.0 into +0.0 and leaves every other value, NaN included, as it is).
pub fn position_key(p: &Point3<f64>) -> [u64; 3] {
    [(p.x + 0.0).to_bits(), (p.y + 0.0).to_bits(), (p.z + 0.0).to_bits()]
}

/// An indexed triangle mesh (positions in mm, faces counter-clockwise seen from outside).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions.
    pub vertices: Vec<Point3<f64>>,
    /// Triangles as indices into `vertices`.
    pub triangles: Vec<[u32; 3]>,
}

/// An axis-aligned bounding box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Smallest corner.
    pub min: Point3<f64>,
    /// Largest corner.
    pub max: Point3<f64>,
}

impl Aabb {
    /// The empty box (min = +inf, max = -inf); growing it by a point gives that point.
    pub fn empty() -> Self {
        Aabb {
            min: Point3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY),
            max: Point3::new(f64::NEG_INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY),
        }
    }
    /// Grows the box to contain `p`.
    pub fn grow(&mut self, p: &Point3<f64>) {
        for k in 0..3 {
            self.min[k] = self.min[k].min(p[k]);
            self.max[k] = self.max[k].max(p[k]);
        }
    }
    /// The union of two boxes.
    pub fn union(&self, other: &Aabb) -> Aabb {
        let mut b = *self;
        b.grow(&other.min);
        b.grow(&other.max);
        b
    }
    /// Edge lengths (zero vector for an empty box).
    pub fn size(&self) -> Vector3<f64> {
        if self.is_empty() {
            Vector3::zeros()
        } else {
            self.max - self.min
        }
    }
    /// Centre point.
    pub fn center(&self) -> Point3<f64> {
        nalgebra::center(&self.min, &self.max)
    }
    /// True when no point was added.
    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x
    }
    /// True when the two boxes overlap by more than `tol` on every axis.
    pub fn overlaps(&self, other: &Aabb, tol: f64) -> bool {
        (0..3).all(|k| self.min[k] + tol < other.max[k] && other.min[k] + tol < self.max[k])
    }
    /// The largest per-axis distance between corresponding corners of two boxes.
    pub fn max_corner_distance(&self, other: &Aabb) -> f64 {
        (0..3)
            .map(|k| (self.min[k] - other.min[k]).abs().max((self.max[k] - other.max[k]).abs()))
            .fold(0.0, f64::max)
    }
}

impl Mesh {
    /// Ids of the distinct vertex positions (exact weld, see [`position_key`]): `ids[i]` is
    /// vertex `i`'s position id, ids numbered in first-seen order; also returns how many there
    /// are. Used for connectivity where duplicated corners (STL soups, seams) must count as one
    /// vertex.
    pub fn position_ids(&self) -> (Vec<u32>, usize) {
        let mut seen: crate::hashing::HashMap<[u64; 3], u32> = crate::hashing::HashMap::default();
        let ids = self
            .vertices
            .iter()
            .map(|p| {
                let n = seen.len() as u32;
                *seen.entry(position_key(p)).or_insert(n)
            })
            .collect();
        (ids, seen.len())
    }

    /// The exact weld as a new vertex list: the distinct positions (first-seen order, -0.0
    /// written as 0.0) and each old vertex's index into them ([`Mesh::position_ids`]).
    pub fn welded_positions(&self) -> (Vec<Point3<f64>>, Vec<u32>) {
        let (ids, n) = self.position_ids();
        let mut positions = vec![Point3::origin(); n];
        let mut seen = vec![false; n];
        for (p, &id) in self.vertices.iter().zip(&ids) {
            if !seen[id as usize] {
                seen[id as usize] = true;
                positions[id as usize] = Point3::new(p.x + 0.0, p.y + 0.0, p.z + 0.0);
            }
        }
        (positions, ids)
    }

    /// Outward unit normal at each vertex: the area-weighted sum of the normals of the
    /// triangles using it (zero for an unused vertex).
    pub fn vertex_normals(&self) -> Vec<Vector3<f64>> {
        let mut n = vec![Vector3::zeros(); self.vertices.len()];
        for t in 0..self.triangles.len() {
            let w = self.scaled_normal(t);
            for &i in &self.triangles[t] {
                n[i as usize] += w;
            }
        }
        n.into_iter().map(|x| x.try_normalize(1e-12).unwrap_or_else(Vector3::zeros)).collect()
    }

    /// Builds a mesh from positions and triangles.
    pub fn new(vertices: Vec<Point3<f64>>, triangles: Vec<[u32; 3]>) -> Self {
        Mesh { vertices, triangles }
    }

    /// True when the mesh has no triangles.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// The three corner positions of triangle `t`.
    pub fn corners(&self, t: usize) -> [Point3<f64>; 3] {
        let [a, b, c] = self.triangles[t];
        [self.vertices[a as usize], self.vertices[b as usize], self.vertices[c as usize]]
    }

    /// Area-weighted normal of triangle `t` (length = 2 x area).
    pub fn scaled_normal(&self, t: usize) -> Vector3<f64> {
        let [a, b, c] = self.corners(t);
        (b - a).cross(&(c - a))
    }

    /// Unit normal of triangle `t` (zero for a degenerate triangle).
    pub fn normal(&self, t: usize) -> Vector3<f64> {
        let n = self.scaled_normal(t);
        let l = n.norm();
        if l > 0.0 {
            n / l
        } else {
            Vector3::zeros()
        }
    }

    /// Area of triangle `t`.
    pub fn triangle_area(&self, t: usize) -> f64 {
        0.5 * self.scaled_normal(t).norm()
    }

    /// Barycentre (centroid) of triangle `t`.
    pub fn barycentre(&self, t: usize) -> Point3<f64> {
        let [a, b, c] = self.corners(t);
        Point3::from((a.coords + b.coords + c.coords) / 3.0)
    }

    /// Total surface area.
    pub fn area(&self) -> f64 {
        (0..self.triangles.len()).map(|t| self.triangle_area(t)).sum()
    }

    /// Signed enclosed volume (positive for a closed, outward-oriented mesh).
    pub fn volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|&[a, b, c]| {
                let (a, b, c) = (
                    self.vertices[a as usize].coords,
                    self.vertices[b as usize].coords,
                    self.vertices[c as usize].coords,
                );
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum()
    }

    /// Volume centroid of a closed mesh (falls back to the vertex mean for zero volume).
    pub fn volume_centroid(&self) -> Point3<f64> {
        let mut acc = Vector3::zeros();
        let mut vol = 0.0;
        for &[a, b, c] in &self.triangles {
            let (a, b, c) = (
                self.vertices[a as usize].coords,
                self.vertices[b as usize].coords,
                self.vertices[c as usize].coords,
            );
            let v = a.dot(&b.cross(&c)) / 6.0;
            vol += v;
            acc += v * (a + b + c) / 4.0;
        }
        if vol.abs() > 1e-12 {
            Point3::from(acc / vol)
        } else {
            let n = self.vertices.len().max(1) as f64;
            Point3::from(self.vertices.iter().map(|p| p.coords).sum::<Vector3<f64>>() / n)
        }
    }

    /// Bounding box of all vertices.
    pub fn bbox(&self) -> Aabb {
        let mut b = Aabb::empty();
        for p in &self.vertices {
            b.grow(p);
        }
        b
    }

    /// A copy with every vertex mapped by the homogeneous matrix `m` (winding is flipped when
    /// `m` mirrors, so the result stays outward-oriented).
    pub fn transformed(&self, m: &Matrix4<f64>) -> Mesh {
        let vertices = self.vertices.iter().map(|p| m.transform_point(p)).collect();
        let mut out = Mesh { vertices, triangles: self.triangles.clone() };
        if m.fixed_view::<3, 3>(0, 0).determinant() < 0.0 {
            out.flip();
        }
        out
    }

    /// Reverses the winding of every triangle.
    pub fn flip(&mut self) {
        for t in &mut self.triangles {
            t.swap(1, 2);
        }
    }

    /// Appends another mesh (no boolean union: the result may self-intersect).
    pub fn append(&mut self, other: &Mesh) {
        let off = self.vertices.len() as u32;
        self.vertices.extend_from_slice(&other.vertices);
        self.triangles.extend(other.triangles.iter().map(|t| [t[0] + off, t[1] + off, t[2] + off]));
    }

    /// The sub-mesh made of the listed triangles (vertices compacted).
    pub fn submesh(&self, triangles: &[usize]) -> Mesh {
        let mut map = vec![u32::MAX; self.vertices.len()];
        let mut out = Mesh::default();
        for &t in triangles {
            let mut tri = [0u32; 3];
            for (k, &v) in self.triangles[t].iter().enumerate() {
                if map[v as usize] == u32::MAX {
                    map[v as usize] = out.vertices.len() as u32;
                    out.vertices.push(self.vertices[v as usize]);
                }
                tri[k] = map[v as usize];
            }
            out.triangles.push(tri);
        }
        out
    }

    /// A closed box of `size` (x, y, z, mm) centred on the origin, each face a grid of cells
    /// with edges of about `h` mm (two triangles a cell, outward oriented), welded.
    pub fn gridded_box(size: [f64; 3], h: f64) -> Mesh {
        let mut m = Mesh::default();
        for k in 0..3 {
            for s in [-1.0, 1.0] {
                let n = Vector3::ith(k, s);
                // In-plane axes a, b with a x b = n.
                let (a, b) = (Vector3::ith((k + 1) % 3, 1.0), Vector3::ith((k + 2) % 3, s));
                let (la, lb) = (size[(k + 1) % 3], size[(k + 2) % 3]);
                let (na, nb) = (((la / h).ceil() as usize).max(1), ((lb / h).ceil() as usize).max(1));
                let c = Point3::from(n * (size[k] / 2.0));
                let base = m.vertices.len() as u32;
                for j in 0..=nb {
                    for i in 0..=na {
                        m.vertices.push(c + a * ((i as f64 / na as f64 - 0.5) * la) + b * ((j as f64 / nb as f64 - 0.5) * lb));
                    }
                }
                let id = |i: usize, j: usize| base + (j * (na + 1) + i) as u32;
                for j in 0..nb {
                    for i in 0..na {
                        m.triangles.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                        m.triangles.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
                    }
                }
            }
        }
        let diagonal = Vector3::from(size).norm();
        m.weld(1e-7 * diagonal)
    }

    /// Merges vertices closer than `tol` (grid hashing) and drops triangles that collapse.
    pub fn weld(&self, tol: f64) -> Mesh {
        use crate::hashing::HashMap;
        let inv = if tol > 0.0 { 1.0 / tol } else { 1e9 };
        let mut grid: HashMap<(i64, i64, i64), Vec<u32>> = HashMap::default();
        let mut remap = Vec::with_capacity(self.vertices.len());
        let mut verts: Vec<Point3<f64>> = Vec::new();
        for p in &self.vertices {
            let key = ((p.x * inv).floor() as i64, (p.y * inv).floor() as i64, (p.z * inv).floor() as i64);
            let mut found = None;
            'outer: for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        if let Some(list) = grid.get(&(key.0 + dx, key.1 + dy, key.2 + dz)) {
                            for &i in list {
                                if (verts[i as usize] - p).norm() <= tol {
                                    found = Some(i);
                                    break 'outer;
                                }
                            }
                        }
                    }
                }
            }
            let idx = found.unwrap_or_else(|| {
                let i = verts.len() as u32;
                verts.push(*p);
                grid.entry(key).or_default().push(i);
                i
            });
            remap.push(idx);
        }
        let triangles = self
            .triangles
            .iter()
            .map(|t| [remap[t[0] as usize], remap[t[1] as usize], remap[t[2] as usize]])
            .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
            .collect();
        Mesh { vertices: verts, triangles }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit cube [0,1]^3, outward-oriented, 12 triangles.
    pub(crate) fn unit_cube() -> Mesh {
        let v = (0..8)
            .map(|i| Point3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64))
            .collect();
        let t = vec![
            [0, 2, 1], [1, 2, 3], // z=0
            [4, 5, 6], [5, 7, 6], // z=1
            [0, 1, 4], [1, 5, 4], // y=0
            [2, 6, 3], [3, 6, 7], // y=1
            [0, 4, 2], [2, 4, 6], // x=0
            [1, 3, 5], [3, 7, 5], // x=1
        ];
        Mesh::new(v, t)
    }

    #[test]
    fn the_weld_joins_equal_numbers_only_and_minus_zero_with_zero() {
        let m = Mesh::new(
            vec![
                Point3::new(0.0, 1.0, 2.0),
                Point3::new(-0.0, 1.0, 2.0),
                Point3::new(0.0, 1.0, -0.0),
                Point3::new(0.0, 1.0, 0.0),
                Point3::new(0.0, 1.0 + f64::EPSILON, 2.0),
            ],
            vec![],
        );
        let (ids, n) = m.position_ids();
        assert_eq!(ids, vec![0, 0, 1, 1, 2]);
        assert_eq!(n, 3);
        let (positions, remap) = m.welded_positions();
        assert_eq!(remap, ids);
        assert_eq!(positions.len(), 3);
        assert!(positions.iter().all(|p| p.iter().all(|c| !(c.is_sign_negative() && *c == 0.0))), "{positions:?}");
        assert_eq!(position_key(&Point3::new(-0.0, 0.0, 0.0)), position_key(&Point3::origin()));
    }

    #[test]
    fn unit_cube_has_unit_volume_and_centroid_at_half() {
        let m = unit_cube();
        assert!((m.volume() - 1.0).abs() < 1e-12);
        assert!((m.area() - 6.0).abs() < 1e-12);
        assert!((m.volume_centroid() - Point3::new(0.5, 0.5, 0.5)).norm() < 1e-12);
    }

    #[test]
    fn mirroring_keeps_the_volume_positive() {
        let m = unit_cube().transformed(&Matrix4::new_nonuniform_scaling(&Vector3::new(-2.0, 1.0, 1.0)));
        assert!((m.volume() - 2.0).abs() < 1e-12);
    }

    #[test]
    fn weld_merges_duplicated_corners() {
        let mut m = unit_cube();
        let copy = m.clone();
        m.append(&copy);
        assert_eq!(m.weld(1e-9).vertices.len(), 8);
    }
}
