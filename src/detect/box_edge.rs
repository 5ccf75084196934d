//! Board edges from planes: two opposite faces (the board's top and bottom) and a face
//! perpendicular to both that closes the gap between them at one end (the edge face).
//!
//! `up` is along `n_top - n_bottom`, `outward` is the edge face's normal made perpendicular to
//! `up`, and `edge = outward x up` (so `up = edge x outward`, the job file's convention). The
//! thickness is the separation of the two faces; the edge face must lie between them and cover
//! most of the gap (60%), and both faces must run up to it (a rounded or chamfered transition
//! may take up to half the thickness). The *depth* is how far both faces reach back from the
//! edge: a toggle clamp's jaws must not reach further. A board is at least [`MIN_DEPTH_RATIO`]
//! times as deep as it is thick (a squatter block is a rectangular prism, found as one).

use super::sampling::{mean_along, range_along};
use super::{FaceFit, PlaneFace};
use nalgebra::{Point3, Vector3};

/// Smallest depth of a board behind its edge, in thicknesses.
pub const MIN_DEPTH_RATIO: f64 = 2.0;

/// A board edge found from three faces.
#[derive(Clone, Debug)]
pub struct EdgeFit {
    /// The faces (top, bottom, edge face), the length of the edge where all three are present
    /// (centred on `point`) and their residuals.
    pub fit: FaceFit<3>,
    /// On the edge face, mid-thickness, at the middle of the edge's extent.
    pub point: Point3<f64>,
    /// Unit direction the edge runs.
    pub edge: Vector3<f64>,
    /// Unit direction out of the board.
    pub outward: Vector3<f64>,
    /// Unit board normal (`edge x outward`).
    pub up: Vector3<f64>,
    /// Board thickness (mm).
    pub thickness: f64,
    /// How far both faces reach back from the edge (mm).
    pub depth: f64,
}

/// Every board edge the faces form (see the module doc).
pub fn find_edges(faces: &[PlaneFace], parallel_cos: f64, epsilon: f64) -> Vec<EdgeFit> {
    let o = Point3::origin();
    let perp_sin = (1.0 - parallel_cos * parallel_cos).sqrt();
    let mut out = Vec::new();
    for i in 0..faces.len() {
        for j in 0..faces.len() {
            if i == j || faces[i].normal.dot(&faces[j].normal) >= -parallel_cos {
                continue;
            }
            let up = (faces[i].normal - faces[j].normal).normalize();
            let (oi, oj) = (mean_along(&faces[i].samples, &o, &up), mean_along(&faces[j].samples, &o, &up));
            let t = oi - oj;
            if !(t > 2.0 * epsilon) {
                continue;
            }
            let m = (3.0 * epsilon).max(0.1 * t);
            for k in 0..faces.len() {
                if k == i || k == j || faces[k].normal.dot(&up).abs() > perp_sin {
                    continue;
                }
                let outward = (faces[k].normal - up * faces[k].normal.dot(&up)).normalize();
                let edge = outward.cross(&up);
                let ok = mean_along(&faces[k].samples, &o, &outward);
                // The edge face closes the gap.
                let (a, b) = range_along(&faces[k].samples, &o, &up, 0.02);
                if a < oj - m || b > oi + m || b - a < 0.6 * t {
                    continue;
                }
                // Both faces run up to the edge face and reach back from it.
                let reach = |f: usize| range_along(&faces[f].samples, &o, &outward, 0.01);
                let ((ai, bi), (aj, bj)) = (reach(i), reach(j));
                let near = (3.0 * epsilon).max(0.5 * t);
                if bi < ok - near || bj < ok - near || bi > ok + m || bj > ok + m {
                    continue;
                }
                let depth = ok - ai.max(aj);
                if depth < MIN_DEPTH_RATIO * t {
                    continue;
                }
                let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
                for f in [i, j, k] {
                    let (a, b) = range_along(&faces[f].samples, &o, &edge, 0.01);
                    lo = lo.max(a);
                    hi = hi.min(b);
                }
                if hi - lo < 2.0 * epsilon {
                    continue;
                }
                let point = o + up * (0.5 * (oi + oj)) + outward * ok + edge * (0.5 * (lo + hi));
                let (residual_rms, residual_max) = super::joint_residuals(faces, &[(i, up, oi), (j, up, oj), (k, outward, ok)]);
                out.push(EdgeFit { fit: FaceFit { faces: [i, j, k], length: hi - lo, residual_rms, residual_max }, point, edge, outward, up, thickness: t, depth });
            }
        }
    }
    // (i, j) and (j, i) describe the same board seen upside down: keep the one whose up is
    // nearer the world's +z, then +y, then +x (a stable, readable choice).
    let score = |e: &EdgeFit| (e.up.z, e.up.y, e.up.x);
    let mut kept: Vec<EdgeFit> = Vec::new();
    for e in out {
        let [top, bottom, face] = e.fit.faces;
        match kept.iter().position(|q| q.fit.faces == [bottom, top, face]) {
            Some(s) => {
                if score(&e) > score(&kept[s]) {
                    kept[s] = e;
                }
            }
            None => kept.push(e),
        }
    }
    kept
}
