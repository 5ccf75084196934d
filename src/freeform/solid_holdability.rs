//! The holdability of what is printed: thickening, smoothing, path clearing and splitting change
//! a shell after it was grown, so the finished solid is measured again on the object itself.
//!
//! A triangle of the object's surface ([`super::SurfaceHoldability::mesh`], the surface the
//! contacts of the design were taken from) counts as held when the solid touches it: some
//! point `q` of a part's surface lies within `clearance + tolerance` of the triangle's
//! barycentre `p` (its contact point) and in front of it, `(q - p) . n >= 0.5 |q - p|` (within
//! 60 degrees of the outward normal `n`, so a part passing beside a triangle does not count as
//! blocking it). For a split shell the parts are taken together (the shell holds when
//! assembled). The held triangles' holdability is then bracketed by the same certified search
//! as the shells ([`super::certify::certify`]), under the object surface's excluded cones, and
//! normalised by the whole surface's bracket like the shells: `[lower / upper(H(all)),
//! upper / lower(H(all))]`.

use crate::mesh::bvh::TriangleBvh;
use super::certify::{certify, CertifyOptions};
use super::holdability::{Contacts, Twist};
use super::{ShellCandidate, SHELL_GAP};
use crate::mesh::Mesh;
use rayon::prelude::*;

/// The certified holdability of a finished solid (normalised like the shells').
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolidHoldability {
    /// Certified lower bound.
    pub lower: f64,
    /// Upper bound.
    pub upper: f64,
    /// The allowed unit twist attaining the upper bound (unit-box frame, omega first).
    pub weakest_twist: [f64; 6],
    /// Object triangles the solid holds.
    pub contacts: usize,
    /// True when the bracket reached [`SHELL_GAP`] within its cell budget.
    pub complete: bool,
}

/// Object triangles (indices into `shell.surface.mesh`) that `parts` touch within
/// `clearance_mm + tolerance_mm` (see the module doc).
pub fn touched_triangles(shell: &ShellCandidate, parts: &[&Mesh], clearance_mm: f64, tolerance_mm: f64) -> Vec<usize> {
    let mesh = &shell.surface.mesh;
    let reach = clearance_mm + tolerance_mm;
    let trees: Vec<TriangleBvh> = parts.iter().map(|m| TriangleBvh::new(m)).collect();
    (0..mesh.triangles.len())
        .into_par_iter()
        .filter(|&t| {
            let p = mesh.barycentre(t);
            let n = mesh.normal(t);
            if n.norm() == 0.0 {
                return false;
            }
            trees.iter().any(|tree| {
                tree.nearest(&p, reach).is_some_and(|q| {
                    let d = q.point - p;
                    d.dot(&n) >= 0.5 * d.norm()
                })
            })
        })
        .collect()
}

/// The certified holdability of the solid made of `parts` (world mm) for `shell` (see the
/// module doc). `tolerance_mm` is how far beyond the clearance a part may stand and still
/// count as touching (the thickening's resolution leaves the inner surface that close to the
/// clearance surface).
pub fn solid_holdability(shell: &ShellCandidate, parts: &[&Mesh], clearance_mm: f64, tolerance_mm: f64) -> SolidHoldability {
    let touched = touched_triangles(shell, parts, clearance_mm, tolerance_mm);
    let s = &shell.surface;
    let unit = s.mesh.transformed(&s.frame.to_unit());
    let contacts = Contacts::from_mesh(&unit).gather(&touched);
    let seed = Twist::from_column_slice(&shell.weakest_twist);
    let opts = CertifyOptions { rel_gap: SHELL_GAP, max_cells: 20_000, ..Default::default() };
    let (full_lo, full_up) = s.full;
    match certify(&contacts, &s.exclusion, &[seed], &opts) {
        Some(b) => SolidHoldability {
            lower: b.lower / full_up,
            upper: b.upper / full_lo.max(f64::MIN_POSITIVE),
            weakest_twist: std::array::from_fn(|i| b.twist[i]),
            contacts: touched.len(),
            complete: b.complete,
        },
        None => SolidHoldability { lower: 0.0, upper: 0.0, weakest_twist: [0.0; 6], contacts: touched.len(), complete: false },
    }
}
