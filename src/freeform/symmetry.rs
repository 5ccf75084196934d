//! Reflective symmetry planes of a surface (unit-box frame).
//!
//! Candidates are planes through the area-weighted centroid of the triangle barycentres with
//! normals along the three principal axes of their area-weighted covariance and along the
//! three coordinate axes (scanned objects are often aligned). Each candidate is scored by the
//! reflection distance: the mean distance from each reflected sample barycentre (up to 1500,
//! evenly strided) to the nearest original barycentre. A plane is accepted when that mean is
//! below `max(0.01 * largest bounding-box edge, 0.5 * mean edge length)`; planes whose normals
//! are within 10 degrees of a better one are dropped. Result sorted best first.

use super::nearest::PointGrid;
use crate::mesh::Mesh;
use nalgebra::{Matrix3, Point3, SymmetricEigen, Vector3};

/// A plane `{x : normal . (x - point) = 0}`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// A point on the plane.
    pub point: Point3<f64>,
    /// Unit normal.
    pub normal: Vector3<f64>,
    /// Mean reflection distance (lower is more symmetric).
    pub score: f64,
}

impl Plane {
    /// Signed distance of `p` to the plane.
    pub fn signed_distance(&self, p: &Point3<f64>) -> f64 {
        self.normal.dot(&(p - self.point))
    }
}

/// Mean reflection distance of `mesh` for the plane `(point, normal)`.
pub fn reflection_distance(grid: &PointGrid, samples: &[Point3<f64>], point: &Point3<f64>, normal: &Vector3<f64>) -> f64 {
    let n = normal.normalize();
    let total: f64 = samples
        .iter()
        .map(|p| {
            let r = p - n * (2.0 * n.dot(&(p - point)));
            grid.nearest(&r).map_or(f64::INFINITY, |x| x.1)
        })
        .sum();
    total / samples.len().max(1) as f64
}

/// Detected reflective symmetry planes of `mesh` (see the module doc).
pub fn symmetry_planes(mesh: &Mesh) -> Vec<Plane> {
    let n = mesh.triangles.len();
    if n < 4 {
        return Vec::new();
    }
    let cents: Vec<Point3<f64>> = (0..n).map(|t| mesh.barycentre(t)).collect();
    let areas: Vec<f64> = (0..n).map(|t| mesh.triangle_area(t)).collect();
    let atot: f64 = areas.iter().sum();
    if atot <= 0.0 {
        return Vec::new();
    }
    let c = Point3::from(cents.iter().zip(&areas).map(|(p, a)| p.coords * *a).sum::<Vector3<f64>>() / atot);
    let mut cov = Matrix3::zeros();
    for (p, a) in cents.iter().zip(&areas) {
        let d = p - c;
        cov += d * d.transpose() * *a;
    }
    let eig = SymmetricEigen::new(cov / atot);
    let scale = mesh.bbox().size().max().max(1e-300);
    let mut edge = 0.0;
    for t in 0..n {
        let [a, b, cc] = mesh.corners(t);
        edge += ((b - a).norm() + (cc - b).norm() + (a - cc).norm()) / 3.0;
    }
    edge /= n as f64;
    let tol = (0.5 * edge).max(0.01 * scale);
    let grid = PointGrid::new(cents.clone(), (2.0 * edge).max(1e-3));
    let stride = (n / 1500).max(1);
    let samples: Vec<Point3<f64>> = cents.iter().step_by(stride).copied().collect();
    let mut cands: Vec<Vector3<f64>> = (0..3).map(|k| eig.eigenvectors.column(k).into_owned()).collect();
    cands.extend([Vector3::x(), Vector3::y(), Vector3::z()]);
    let mut planes: Vec<Plane> = cands
        .into_iter()
        .map(|nrm| Plane { point: c, normal: nrm.normalize(), score: reflection_distance(&grid, &samples, &c, &nrm) })
        .filter(|p| p.score < tol)
        .collect();
    planes.sort_by(|a, b| a.score.total_cmp(&b.score));
    let mut out: Vec<Plane> = Vec::new();
    for p in planes {
        if out.iter().all(|q| q.normal.dot(&p.normal).abs() < 10f64.to_radians().cos()) {
            out.push(p);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A closed lumpy blob: a UV sphere whose radius varies with position; mirror symmetric
    /// in x (x -> -x) unless `sym` is false.
    fn blob(sym: bool) -> Mesh {
        let (nu, nv) = (48usize, 24usize);
        let mut m = Mesh::default();
        m.vertices.push(Point3::new(0.0, 0.0, -1.0));
        for j in 1..nv {
            let th = std::f64::consts::PI * j as f64 / nv as f64 - std::f64::consts::FRAC_PI_2;
            for i in 0..nu {
                let ph = 2.0 * std::f64::consts::PI * i as f64 / nu as f64;
                let d = Vector3::new(th.cos() * ph.cos(), th.cos() * ph.sin(), th.sin());
                let r = 1.0 + 0.3 * (3.0 * d.y).sin() + 0.2 * d.x * d.x + if sym { 0.0 } else { 0.25 * d.x * (d.y + 0.5) };
                m.vertices.push(Point3::from(d * r));
            }
        }
        m.vertices.push(Point3::new(0.0, 0.0, 1.0));
        let top = (m.vertices.len() - 1) as u32;
        let id = |j: usize, i: usize| (1 + (j - 1) * nu + i % nu) as u32;
        for i in 0..nu {
            m.triangles.push([0, id(1, i + 1), id(1, i)]);
            m.triangles.push([top, id(nv - 1, i), id(nv - 1, i + 1)]);
        }
        for j in 1..nv - 1 {
            for i in 0..nu {
                m.triangles.push([id(j, i), id(j, i + 1), id(j + 1, i + 1)]);
                m.triangles.push([id(j, i), id(j + 1, i + 1), id(j + 1, i)]);
            }
        }
        m
    }

    #[test]
    fn a_mirror_symmetric_surface_reports_its_plane() {
        let planes = symmetry_planes(&blob(true));
        assert!(planes.iter().any(|p| p.normal.x.abs() > 0.99), "{planes:?}");
        assert!(planes.iter().all(|p| p.normal.y.abs() < 0.9));
    }

    #[test]
    fn a_sheared_surface_has_no_x_mirror_plane() {
        let planes = symmetry_planes(&blob(false));
        assert!(planes.iter().all(|p| p.normal.x.abs() < 0.99), "{planes:?}");
    }
}
