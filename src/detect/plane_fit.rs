//! Least-squares plane through weighted points: the weighted centroid and the direction of
//! least spread of the weighted scatter matrix (total least squares, orthogonal distances);
//! and the refit of a found face on its interior, away from the edges that smoothed normals
//! blur.

use super::grid::PointGrid;
use super::primitive::Primitive;
use super::ransac::corner_points;
use super::surface::Surface;
use nalgebra::{Matrix3, Point3, Vector3};

/// Smallest share of a face's area its interior must keep for [`refit_interior`] to use it.
pub const MIN_INTERIOR_SHARE: f64 = 0.25;

/// The plane minimising the weighted sum of squared orthogonal distances to `points`
/// (`(position, weight)`), with its normal turned towards `towards`. `None` for fewer than
/// three points or zero total weight.
pub fn fit_plane(points: &[(Point3<f64>, f64)], towards: &Vector3<f64>) -> Option<Primitive> {
    let w: f64 = points.iter().map(|p| p.1).sum();
    if points.len() < 3 || !(w > 0.0) {
        return None;
    }
    let c = points.iter().fold(Vector3::zeros(), |acc, (p, k)| acc + p.coords * *k) / w;
    let mut cov = Matrix3::zeros();
    for (p, k) in points {
        let d = p.coords - c;
        cov += d * d.transpose() * *k;
    }
    let eig = cov.symmetric_eigen();
    let i = eig.eigenvalues.imin();
    let mut n: Vector3<f64> = eig.eigenvectors.column(i).into();
    if n.dot(towards) < 0.0 {
        n = -n;
    }
    Some(Primitive::Plane { point: Point3::from(c), normal: n.normalize() })
}

/// The elements of `face` (indices into `s`) whose centroids lie farther than `depth` (mm) from
/// every border element of the face: one with an edge neighbour outside the face or an open
/// edge. Sorted like `face`.
pub fn interior(s: &Surface, face: &[u32], depth: f64) -> Vec<u32> {
    let mut member = vec![false; s.len()];
    for &t in face {
        member[t as usize] = true;
    }
    let border: Vec<Point3<f64>> = face
        .iter()
        .filter(|&&t| {
            let n = s.neighbours(t as usize);
            n.len() < 3 || n.iter().any(|&u| !member[u as usize])
        })
        .map(|&t| s.centroid[t as usize])
        .collect();
    if border.is_empty() || depth <= 0.0 {
        return face.to_vec();
    }
    let grid = PointGrid::new(&border, depth);
    let mut near = Vec::new();
    face.iter()
        .copied()
        .filter(|&t| {
            near.clear();
            grid.within(&s.centroid[t as usize], depth, &mut near);
            near.is_empty()
        })
        .collect()
}

/// Rounds of the robust reweighting in [`refit_interior`].
pub const ROBUST_ROUNDS: usize = 5;

/// The plane of a found face refitted on its [`interior`] (elements more than `depth` mm from
/// its border; the whole face when the interior keeps less than [`MIN_INTERIOR_SHARE`] of its
/// area, a narrow strip), by least squares reweighted [`ROBUST_ROUNDS`] times with Tukey's
/// biweight at `cutoff` mm (a corner farther than that from the current plane counts for
/// nothing), starting from the plane `start`. On a noisy scan the normals are smoothed over a
/// radius, so along a face's edges they turn gradually and elements there, half on the
/// neighbouring face, are taken into the face; their far corners tilt a plain fit (a tube's cap
/// by its rim, a board's narrow side by the broad faces either side). `None` for fewer than
/// three points.
pub fn refit_interior(s: &Surface, face: &[u32], depth: f64, cutoff: f64, start: &Primitive) -> Option<Primitive> {
    let Primitive::Plane { point: p0, normal: n0 } = *start else { return None };
    let inner = interior(s, face, depth);
    let area = |set: &[u32]| set.iter().map(|&t| s.area[t as usize]).sum::<f64>();
    let set = if area(&inner) >= MIN_INTERIOR_SHARE * area(face) { &inner[..] } else { face };
    let corners = corner_points(s, set);
    let (mut point, mut normal) = (p0, n0);
    for _ in 0..ROBUST_ROUNDS {
        let weighted: Vec<(Point3<f64>, f64)> = corners
            .iter()
            .filter_map(|(p, w)| {
                let u = (p - point).dot(&normal) / cutoff;
                (u.abs() < 1.0).then(|| (*p, w * (1.0 - u * u).powi(2)))
            })
            .collect();
        match fit_plane(&weighted, &n0)? {
            Primitive::Plane { point: p, normal: n } => (point, normal) = (p, n),
            Primitive::Cylinder { .. } => return None,
        }
    }
    Some(Primitive::Plane { point, normal })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_on_a_tilted_plane_give_it_back() {
        let n = Vector3::new(1.0, -2.0, 2.0).normalize();
        let (u, v) = crate::geom::perpendicular_pair(&n);
        let pts: Vec<(Point3<f64>, f64)> =
            (0..50).map(|i| (Point3::new(3.0, 1.0, -2.0) + u * (i % 7) as f64 + v * (i / 7) as f64, 1.0 + (i % 3) as f64)).collect();
        let Some(Primitive::Plane { point, normal }) = fit_plane(&pts, &n) else { panic!() };
        assert!(normal.dot(&n) > 1.0 - 1e-12);
        assert!((point - Point3::new(3.0, 1.0, -2.0)).dot(&n).abs() < 1e-9);
    }

    /// A flat square of `n` x `n` unit cells in z = 0 with a rim of cells bent up by 30 degrees
    /// along its +x side (the blurred edge a noisy face carries).
    fn square_with_bent_rim(n: usize) -> crate::mesh::Mesh {
        let mut m = crate::mesh::Mesh::default();
        let lift = 30f64.to_radians();
        for j in 0..=n {
            for i in 0..=n + 2 {
                let (x, z) = if i <= n { (i as f64, 0.0) } else { (n as f64 + (i - n) as f64 * lift.cos(), (i - n) as f64 * lift.sin()) };
                m.vertices.push(Point3::new(x, j as f64, z));
            }
        }
        let w = n + 3;
        for j in 0..n {
            for i in 0..n + 2 {
                let id = |i: usize, j: usize| (j * w + i) as u32;
                m.triangles.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                m.triangles.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        m
    }

    #[test]
    fn a_face_refitted_on_its_interior_ignores_its_bent_rim() {
        let s = Surface::new(&square_with_bent_rim(20)).unwrap();
        let all: Vec<u32> = (0..s.len() as u32).collect();
        // Fitted on everything, the rim tilts the plane.
        let Some(Primitive::Plane { normal: tilted, .. }) = fit_plane(&corner_points(&s, &all), &Vector3::z()) else { panic!() };
        assert!(tilted.dot(&Vector3::z()) < (0.5f64).to_radians().cos(), "{tilted}");
        // The interior (3 mm from the border) is the flat part only.
        let inner = interior(&s, &all, 3.0);
        assert!(!inner.is_empty() && inner.iter().all(|&t| s.centroid[t as usize].z.abs() < 1e-12));
        let start = Primitive::Plane { point: Point3::new(10.0, 10.0, 0.3), normal: tilted };
        let Some(Primitive::Plane { normal, point }) = refit_interior(&s, &all, 3.0, 1.0, &start) else { panic!() };
        assert!(normal.dot(&Vector3::z()) > 1.0 - 1e-12, "{normal}");
        assert!(point.z.abs() < 1e-12);
        // A strip narrower than twice the depth has no interior: the whole face is refitted,
        // and the reweighting drops the rim's corners that lie beyond the cutoff.
        assert!(interior(&s, &all, 11.0).is_empty());
        let Some(Primitive::Plane { normal, .. }) = refit_interior(&s, &all, 11.0, 0.3, &start) else { panic!() };
        assert!(normal.dot(&Vector3::z()) > tilted.dot(&Vector3::z()), "{normal} vs {tilted}");
    }
}
