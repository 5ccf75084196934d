//! Least-squares plane through weighted points: the weighted centroid and the direction of
//! least spread of the weighted scatter matrix (total least squares, orthogonal distances).

use super::primitive::Primitive;
use nalgebra::{Matrix3, Point3, Vector3};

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
}
