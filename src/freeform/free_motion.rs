//! Intrinsic free motions of a target: rigid motions the whole surface does not block.
//!
//! A motion `xi` is unblocked by every triangle when `J_i . xi = 0` for all `i` (a sphere's
//! rotations, a surface of revolution's spin, a prism's slide). Such twists span the near-null
//! space of `M = sum_i a_i J_i J_i^T` (6 x 6, `J_i = (p_i x n_i ; n_i)`, `a_i` area fractions):
//! eigenvectors with `lambda <= rel_tol * lambda_max` whose blocking sum in both senses is also
//! below [`MAX_BLOCKING`] of `sum_i a_i |J_i|` (an upper bound of any unit twist's blocking).
//! The defaults accept a 32 x 16 UV sphere's rotations (ratio 4e-4, blocking 0.005) and reject
//! the mug's spin (its handle gives ratio 0.013). They are free in both senses, so they
//! are returned as an orthonormal subspace basis and excluded (with their cones) from the
//! minimisation; no subset of the surface can block them either.

use super::holdability::{Contacts, Twist};
use nalgebra::{Matrix6, SymmetricEigen};

/// Default relative eigenvalue tolerance of [`intrinsic_free_motions`].
pub const DEFAULT_REL_TOL: f64 = 3e-3;
/// Largest relative blocking sum of an intrinsic free motion.
pub const MAX_BLOCKING: f64 = 0.02;

/// An orthonormal basis of the intrinsic free motions of `contacts` (possibly empty).
pub fn intrinsic_free_motions(contacts: &Contacts, rel_tol: f64) -> Vec<Twist> {
    let mut m = Matrix6::zeros();
    for (j, &a) in contacts.jac.iter().zip(&contacts.area) {
        let v = Twist::from_column_slice(j);
        m += v * v.transpose() * a;
    }
    let eig = SymmetricEigen::new(m);
    let lmax = eig.eigenvalues.max();
    if lmax <= 0.0 {
        return Vec::new();
    }
    // Largest blocking of any unit twist is bounded by sum a_i |J_i|; use it as the scale.
    let scale: f64 = contacts.jac.iter().zip(&contacts.area).map(|(j, a)| a * Twist::from_column_slice(j).norm()).sum();
    let mut out = Vec::new();
    for k in 0..6 {
        if eig.eigenvalues[k] > rel_tol * lmax {
            continue;
        }
        let v: Twist = eig.eigenvectors.column(k).into_owned().normalize();
        let worst = contacts.blocking(&v).max(contacts.blocking(&-v));
        if worst <= MAX_BLOCKING * scale {
            out.push(v);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn contacts_from(normals_points: &[([f64; 3], [f64; 3])]) -> Contacts {
        let mut jac = Vec::new();
        for (n, p) in normals_points {
            let n = nalgebra::Vector3::from(*n).normalize();
            let p = nalgebra::Vector3::from(*p);
            let m = p.cross(&n);
            jac.push([m.x, m.y, m.z, n.x, n.y, n.z]);
        }
        let k = jac.len();
        Contacts { jac, area: vec![1.0 / k as f64; k] }
    }

    #[test]
    fn a_square_prism_slides_along_its_axis() {
        let c = contacts_from(&[
            ([1.0, 0.0, 0.0], [0.5, 0.0, 0.0]),
            ([-1.0, 0.0, 0.0], [-0.5, 0.0, 0.0]),
            ([0.0, 1.0, 0.0], [0.0, 0.5, 0.3]),
            ([0.0, -1.0, 0.0], [0.0, -0.5, -0.3]),
            ([1.0, 0.0, 0.0], [0.5, 0.2, 0.4]),
            ([0.0, 1.0, 0.0], [0.1, 0.5, -0.4]),
        ]);
        let f = intrinsic_free_motions(&c, DEFAULT_REL_TOL);
        assert_eq!(f.len(), 1, "{f:?}");
        assert!(f[0][5].abs() > 0.999);
    }

    #[test]
    fn a_generic_closed_box_has_no_free_motion() {
        let c = contacts_from(&[
            ([1.0, 0.0, 0.0], [0.5, 0.1, 0.0]),
            ([-1.0, 0.0, 0.0], [-0.5, 0.0, 0.2]),
            ([0.0, 1.0, 0.0], [0.0, 0.5, 0.3]),
            ([0.0, -1.0, 0.0], [0.3, -0.5, -0.3]),
            ([0.0, 0.0, 1.0], [0.2, 0.1, 0.5]),
            ([0.0, 0.0, -1.0], [0.0, -0.3, -0.5]),
        ]);
        assert!(intrinsic_free_motions(&c, DEFAULT_REL_TOL).is_empty());
    }
}
