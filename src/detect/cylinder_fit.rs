//! Least-squares cylinder through weighted points: Levenberg-Marquardt on the orthogonal
//! distances `|(x - p) x a| - r`, started from a RANSAC cylinder.
//!
//! Five unknowns per step in the frame (u, v) perpendicular to the current axis: two small
//! rotations of the axis, two shifts of the axis point and the radius change, with analytic
//! derivatives. After each step the axis point is moved to the foot of the points' weighted
//! centroid, so the rotations turn the axis about the middle of the data.

use super::primitive::Primitive;
use crate::geom::perpendicular_pair;
use nalgebra::{Point3, SMatrix, SVector, Vector3};

/// Most Levenberg-Marquardt iterations.
const MAX_ITERATIONS: usize = 40;

fn weighted_cost(points: &[(Point3<f64>, f64)], p: &Point3<f64>, a: &Vector3<f64>, r: f64) -> f64 {
    points
        .iter()
        .map(|(x, w)| {
            let d = x - p;
            let e = (d - a * d.dot(a)).norm() - r;
            w * e * e
        })
        .sum()
}

fn foot_of_centroid(points: &[(Point3<f64>, f64)], p: &Point3<f64>, a: &Vector3<f64>) -> Point3<f64> {
    let w: f64 = points.iter().map(|q| q.1).sum();
    let c = points.iter().fold(Vector3::zeros(), |acc, (x, k)| acc + x.coords * *k) / w.max(1e-300);
    p + a * (Point3::from(c) - p).dot(a)
}

/// Refines `start` (a cylinder) to the weighted least-squares cylinder of `points`
/// (`(position, weight)`); `None` when `start` is not a cylinder, there are fewer than five
/// points, or the fit degenerates (radius not positive and finite).
pub fn fit_cylinder(points: &[(Point3<f64>, f64)], start: &Primitive) -> Option<Primitive> {
    let Primitive::Cylinder { point, axis, radius } = *start else { return None };
    if points.len() < 5 {
        return None;
    }
    let mut a = axis.normalize();
    let mut p = foot_of_centroid(points, &point, &a);
    let mut r = radius;
    let mut cost = weighted_cost(points, &p, &a, r);
    let mut lambda = 1e-3;
    for _ in 0..MAX_ITERATIONS {
        let (u, v) = perpendicular_pair(&a);
        let mut jtj = SMatrix::<f64, 5, 5>::zeros();
        let mut jtr = SVector::<f64, 5>::zeros();
        for (x, w) in points {
            let d = x - p;
            let t = d.dot(&a);
            let q = d - a * t;
            let rho = q.norm();
            if rho < 1e-12 {
                continue;
            }
            let e = q / rho;
            let (eu, ev) = (e.dot(&u), e.dot(&v));
            // d(rho)/d(axis turn about u, v), d(rho)/d(point shift along u, v), d/dr.
            let j = SVector::<f64, 5>::from([-t * eu, -t * ev, -eu, -ev, -1.0]);
            let res = rho - r;
            jtj += j * j.transpose() * *w;
            jtr += j * (res * *w);
        }
        let mut improved = false;
        for _ in 0..8 {
            let mut m = jtj;
            for k in 0..5 {
                m[(k, k)] += lambda * (jtj[(k, k)].max(1e-12));
            }
            let Some(ch) = m.cholesky() else {
                lambda *= 10.0;
                continue;
            };
            let step = ch.solve(&(-jtr));
            let a2 = (a + u * step[0] + v * step[1]).normalize();
            let p2 = p + u * step[2] + v * step[3];
            let r2 = r + step[4];
            if !(r2 > 0.0 && r2.is_finite()) {
                lambda *= 10.0;
                continue;
            }
            let p2 = foot_of_centroid(points, &p2, &a2);
            let c2 = weighted_cost(points, &p2, &a2, r2);
            if c2 <= cost {
                let gain = cost - c2;
                a = a2;
                p = p2;
                r = r2;
                cost = c2;
                lambda = (lambda * 0.3).max(1e-9);
                improved = gain > 1e-14 * cost.max(1e-300);
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    (r > 0.0 && r.is_finite() && a.iter().all(|x| x.is_finite())).then_some(Primitive::Cylinder { point: p, axis: a, radius: r })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn a_noisy_tube_is_recovered_from_a_rough_start() {
        let axis = Vector3::new(0.2, 0.1, 1.0).normalize();
        let (u, v) = perpendicular_pair(&axis);
        let centre = Point3::new(5.0, -3.0, 2.0);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let pts: Vec<(Point3<f64>, f64)> = (0..2000)
            .map(|_| {
                let phi: f64 = rng.gen_range(0.0..std::f64::consts::PI); // half a tube
                let t: f64 = rng.gen_range(-30.0..30.0);
                let n = u * phi.cos() + v * phi.sin();
                (centre + n * (12.5 + rng.gen_range(-0.2..0.2)) + axis * t, 1.0)
            })
            .collect();
        let start = Primitive::Cylinder { point: centre + u * 1.0, axis: (axis + u * 0.05).normalize(), radius: 11.0 };
        let Some(Primitive::Cylinder { point, axis: a, radius }) = fit_cylinder(&pts, &start) else { panic!() };
        assert!((radius - 12.5).abs() < 0.02, "{radius}");
        assert!(a.dot(&axis).abs().acos().to_degrees() < 0.1);
        let d = point - centre;
        assert!((d - axis * d.dot(&axis)).norm() < 0.05);
    }
}
