//! Target surfaces on which shells grow: the object's surface, its convex hull, and its
//! extrusion along the free direction. All built in the unit-box frame.
//!
//! **Extrusion target** (direction `d`, the object leaves along `+d`). The region the object
//! sweeps while leaving is `S = {p + t d : p in object, t >= 0}`; a holder may touch `S`'s
//! boundary without blocking `+d`. It is built as:
//! 1. *Floor*: every object triangle with `n . d <= 0.02` whose outside point
//!    `q = barycentre + 1e-3 n` lies outside `S`, i.e. the ray from `q` along `-d` hits no
//!    triangle (tested on a 2-D grid of the triangles projected along `d`). This keeps the
//!    lower envelope and the outer side faces, and drops cavities (a mug's inside, which
//!    the object's own floor lies under) and faces shadowed by lower parts.
//! 2. *Walls*: for every edge between a floor triangle and a non-floor triangle whose outside
//!    point (edge midpoint + 1e-3 along the wall normal, the in-plane normal perpendicular to
//!    `d` pointing away from the object) has a vertical line missing the object entirely
//!    (the edge is on the outline of the object's projection along `d`), a quad strip from the
//!    edge up to the object's highest point along `d`, split into `rows` rows (the object's
//!    height along `d` over 3 mean edge lengths, clamped to 2..12). Wall normals are perpendicular to `d`, so walls never block
//!    it; they stand on the outline like the sides of a cup, and share the floor's vertices.
//!
//! Each target triangle records its `source`: the object triangle it lies on (floor), stands on
//! (wall), or is nearest to (hull, by barycentre), used to apply uncoverable triangle lists.

use super::hull::{convex_hull, HullError};
use super::nearest::PointGrid;
use super::TargetKind;
use crate::mesh::Mesh;
use nalgebra::{Point3, Vector3};
use crate::hashing::HashMap;

/// A target surface in the unit-box frame.
#[derive(Clone, Debug)]
pub struct Target {
    /// Which construction made it.
    pub kind: TargetKind,
    /// Its triangles (unit-box frame, outward normals).
    pub mesh: Mesh,
    /// The object triangle each target triangle comes from.
    pub source: Vec<usize>,
}

/// Contact points sit at triangle barycentres, so a target of a few big triangles (a 12-triangle
/// box) samples its contact too coarsely: a box's faces touched only at their centres let it
/// rotate. While the target has fewer than `min_triangles` triangles and some edge is longer
/// than `max_edge` (unit-box frame), each triangle is split into four at its edge midpoints
/// (shared along edges, so a closed target stays closed); `source` follows the split.
pub fn subdivide_coarse(target: Target, max_edge: f64, min_triangles: usize) -> Target {
    let Target { kind, mut mesh, mut source } = target;
    loop {
        let longest = (0..mesh.triangles.len())
            .map(|t| {
                let [a, b, c] = mesh.corners(t);
                (b - a).norm().max((c - b).norm()).max((a - c).norm())
            })
            .fold(0.0, f64::max);
        if longest <= max_edge || mesh.triangles.len() >= min_triangles {
            return Target { kind, mesh, source };
        }
        let (vid, _) = mesh.position_ids();
        let mut mids: HashMap<(u32, u32), u32> = HashMap::default();
        let mut vertices = mesh.vertices.clone();
        let mut triangles = Vec::with_capacity(4 * mesh.triangles.len());
        let mut src = Vec::with_capacity(4 * mesh.triangles.len());
        for (t, tri) in mesh.triangles.iter().enumerate() {
            let mut m = [0u32; 3];
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                let key = (vid[a as usize].min(vid[b as usize]), vid[a as usize].max(vid[b as usize]));
                m[k] = *mids.entry(key).or_insert_with(|| {
                    vertices.push(Point3::from((mesh.vertices[a as usize].coords + mesh.vertices[b as usize].coords) * 0.5));
                    (vertices.len() - 1) as u32
                });
            }
            for sub in [[tri[0], m[0], m[2]], [m[0], tri[1], m[1]], [m[2], m[1], tri[2]], [m[0], m[1], m[2]]] {
                triangles.push(sub);
                src.push(source[t]);
            }
        }
        mesh = Mesh { vertices, triangles };
        source = src;
    }
}

/// The object's own surface.
pub fn surface_target(unit: &Mesh) -> Target {
    Target { kind: TargetKind::Surface, mesh: unit.clone(), source: (0..unit.triangles.len()).collect() }
}

/// The convex hull of the object's vertices.
pub fn hull_target(unit: &Mesh) -> Result<Target, HullError> {
    let mesh = convex_hull(&unit.vertices)?;
    let cents: Vec<Point3<f64>> = (0..unit.triangles.len()).map(|t| unit.barycentre(t)).collect();
    let grid = PointGrid::new(cents, 0.02);
    let source = (0..mesh.triangles.len()).map(|t| grid.nearest(&mesh.barycentre(t)).map_or(0, |x| x.0)).collect();
    Ok(Target { kind: TargetKind::ConvexHull, mesh, source })
}

/// Triangles projected along `d` into a 2-D grid, for vertical ray queries.
pub(crate) struct RayGrid<'a> {
    mesh: &'a Mesh,
    e1: Vector3<f64>,
    e2: Vector3<f64>,
    d: Vector3<f64>,
    lo: (f64, f64),
    cell: f64,
    nx: usize,
    ny: usize,
    cells: Vec<Vec<u32>>,
}

impl<'a> RayGrid<'a> {
    /// Bins `mesh`'s triangles by their projection along the unit direction `d`.
    pub(crate) fn new(mesh: &'a Mesh, d: Vector3<f64>) -> Self {
        let (e1, e2) = crate::geom::perpendicular_pair(&d);
        let pr: Vec<(f64, f64)> = mesh.vertices.iter().map(|p| (e1.dot(&p.coords), e2.dot(&p.coords))).collect();
        let (mut lo, mut hi) = ((f64::INFINITY, f64::INFINITY), (f64::NEG_INFINITY, f64::NEG_INFINITY));
        for &(u, v) in &pr {
            lo = (lo.0.min(u), lo.1.min(v));
            hi = (hi.0.max(u), hi.1.max(v));
        }
        let g = ((mesh.triangles.len() as f64).sqrt().ceil() as usize).clamp(1, 256);
        let cell = ((hi.0 - lo.0).max(hi.1 - lo.1) / g as f64).max(1e-9);
        let nx = ((hi.0 - lo.0) / cell) as usize + 1;
        let ny = ((hi.1 - lo.1) / cell) as usize + 1;
        let mut cells = vec![Vec::new(); nx * ny];
        for (t, tri) in mesh.triangles.iter().enumerate() {
            let ps = tri.map(|i| pr[i as usize]);
            let (u0, u1) = (ps.iter().map(|p| p.0).fold(f64::INFINITY, f64::min), ps.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max));
            let (v0, v1) = (ps.iter().map(|p| p.1).fold(f64::INFINITY, f64::min), ps.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max));
            let (i0, i1) = (((u0 - lo.0) / cell) as usize, (((u1 - lo.0) / cell) as usize).min(nx - 1));
            let (j0, j1) = (((v0 - lo.1) / cell) as usize, (((v1 - lo.1) / cell) as usize).min(ny - 1));
            for j in j0..=j1 {
                for i in i0..=i1 {
                    cells[j * nx + i].push(t as u32);
                }
            }
        }
        RayGrid { mesh, e1, e2, d, lo, cell, nx, ny, cells }
    }

    /// Heights (along `d`) where the line through `q` parallel to `d` crosses the mesh.
    pub(crate) fn crossings(&self, q: &Point3<f64>) -> Vec<f64> {
        let (u, v) = (self.e1.dot(&q.coords), self.e2.dot(&q.coords));
        let (fi, fj) = ((u - self.lo.0) / self.cell, (v - self.lo.1) / self.cell);
        if fi < 0.0 || fj < 0.0 || fi as usize >= self.nx || fj as usize >= self.ny {
            return Vec::new();
        }
        let mut out = Vec::new();
        for &t in &self.cells[fj as usize * self.nx + fi as usize] {
            let c = self.mesh.corners(t as usize);
            let p: Vec<(f64, f64, f64)> = c.iter().map(|x| (self.e1.dot(&x.coords), self.e2.dot(&x.coords), self.d.dot(&x.coords))).collect();
            let det = (p[1].0 - p[0].0) * (p[2].1 - p[0].1) - (p[2].0 - p[0].0) * (p[1].1 - p[0].1);
            if det.abs() < 1e-18 {
                continue;
            }
            let l1 = ((u - p[0].0) * (p[2].1 - p[0].1) - (p[2].0 - p[0].0) * (v - p[0].1)) / det;
            let l2 = ((p[1].0 - p[0].0) * (v - p[0].1) - (u - p[0].0) * (p[1].1 - p[0].1)) / det;
            let l0 = 1.0 - l1 - l2;
            if l0 >= 0.0 && l1 >= 0.0 && l2 >= 0.0 {
                out.push(l0 * p[0].2 + l1 * p[1].2 + l2 * p[2].2);
            }
        }
        out
    }
}

/// The extrusion target along the unit direction `d` (see the module doc).
pub fn extrusion_target(unit: &Mesh, d: &Vector3<f64>) -> Target {
    let d = d.normalize();
    let grid = RayGrid::new(unit, d);
    let eps = 1e-3;
    let n = unit.triangles.len();
    let floor: Vec<bool> = (0..n)
        .map(|t| {
            let nrm = unit.normal(t);
            if nrm.norm() == 0.0 || nrm.dot(&d) > 0.02 {
                return false;
            }
            let q = unit.barycentre(t) + nrm * eps;
            let h = d.dot(&q.coords);
            grid.crossings(&q).iter().all(|&z| z >= h)
        })
        .collect();
    let top = unit.vertices.iter().map(|p| d.dot(&p.coords)).fold(f64::NEG_INFINITY, f64::max);
    let mut edge_len = 0.0;
    for t in 0..n {
        let [a, b, _] = unit.corners(t);
        edge_len += (b - a).norm();
    }
    edge_len /= n.max(1) as f64;
    // Edges between floor and non-floor triangles (exact-position vertex ids).
    let (vid, _) = unit.position_ids();
    let mut edges: HashMap<(u32, u32), Vec<(usize, u32, u32)>> = HashMap::default();
    for (t, tri) in unit.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            let (ia, ib) = (vid[a as usize], vid[b as usize]);
            edges.entry((ia.min(ib), ia.max(ib))).or_default().push((t, a, b));
        }
    }
    let mut mesh = Mesh { vertices: unit.vertices.clone(), triangles: Vec::new() };
    let mut source = Vec::new();
    for t in 0..n {
        if floor[t] {
            mesh.triangles.push(unit.triangles[t]);
            source.push(t);
        }
    }
    let bottom = unit.vertices.iter().map(|p| d.dot(&p.coords)).fold(f64::INFINITY, f64::min);
    let rows = ((top - bottom) / (3.0 * edge_len.max(1e-9))).ceil().clamp(2.0, 12.0) as usize;
    let mut column: HashMap<u32, Vec<u32>> = HashMap::default();
    let mut keys: Vec<_> = edges.keys().copied().collect();
    keys.sort_unstable();
    for key in keys {
        let list = &edges[&key];
        if list.len() != 2 || floor[list[0].0] == floor[list[1].0] {
            continue;
        }
        let (ft, a, b) = if floor[list[0].0] { list[0] } else { list[1] };
        let other = if floor[list[0].0] { list[1].0 } else { list[0].0 };
        let (pa, pb) = (unit.vertices[a as usize], unit.vertices[b as usize]);
        let along = pb - pa;
        let mut w = along.cross(&d);
        if w.norm() < 1e-12 {
            continue;
        }
        w = w.normalize();
        let hint = unit.normal(ft) + unit.normal(other);
        let hint = hint - d * d.dot(&hint);
        if w.dot(&hint) < 0.0 {
            w = -w;
        }
        let q = Point3::from((pa.coords + pb.coords) * 0.5) + w * eps;
        if !grid.crossings(&q).is_empty() {
            continue;
        }
        let mut col = |v: u32, mesh: &mut Mesh| -> Vec<u32> {
            column
                .entry(v)
                .or_insert_with(|| {
                    let p = unit.vertices[v as usize];
                    let h0 = d.dot(&p.coords);
                    let mut c = vec![v];
                    for r in 1..=rows {
                        let h = h0 + (top - h0) * r as f64 / rows as f64;
                        mesh.vertices.push(p + d * (h - h0));
                        c.push((mesh.vertices.len() - 1) as u32);
                    }
                    c
                })
                .clone()
        };
        let ca = col(a, &mut mesh);
        let cb = col(b, &mut mesh);
        let r = ca.len().min(cb.len()) - 1;
        for k in 0..r {
            for tri in [[ca[k], cb[k], cb[k + 1]], [ca[k], cb[k + 1], ca[k + 1]]] {
                let [x, y, z] = tri.map(|i| mesh.vertices[i as usize]);
                let nrm = (y - x).cross(&(z - x));
                if nrm.norm() < 1e-12 {
                    continue; // a column of zero height (the edge already at the top)
                }
                let tri = if nrm.dot(&w) < 0.0 { [tri[0], tri[2], tri[1]] } else { tri };
                mesh.triangles.push(tri);
                source.push(ft);
            }
        }
    }
    Target { kind: TargetKind::Extrusion, mesh, source }
}
