//! Rectangular prisms from planes: two pairs of opposite faces, the pairs perpendicular, that
//! bound one bar.
//!
//! For pairs (i, j) and (k, l) of opposite planes with perpendicular normals, the joint frame
//! is w along `n_i - n_j`, h along `n_k - n_l` made perpendicular to w, and the axis `w x h`;
//! each face's offset is the area-weighted mean of its samples along its direction, so width
//! and height are face separations and the four faces are exactly parallel or perpendicular in
//! the result. The four faces must close a bar: each face's samples stay between the two faces
//! across from it and cover at least half of the gap between them. The axial extent is where
//! all four faces are present.

use super::sampling::{mean_along, range_along};
use super::{FaceFit, PlaneFace};
use nalgebra::{Point3, Vector3};

/// A bar found from four faces.
#[derive(Clone, Debug)]
pub struct PrismFit {
    /// The faces (+w, -w, +h, -h), the axial extent where all four are present
    /// ([-length/2, length/2] from `point`) and their residuals.
    pub fit: FaceFit<4>,
    /// Size along `width_dir` (mm).
    pub width: f64,
    /// Size along `axis x width_dir` (mm).
    pub height: f64,
    /// Centre of the cross-section, at the middle of the axial extent.
    pub point: Point3<f64>,
    /// Unit axis.
    pub axis: Vector3<f64>,
    /// Unit width direction.
    pub width_dir: Vector3<f64>,
}

/// Every bar the faces form (see the module doc); normals count as parallel within the angle
/// whose cosine is `parallel_cos`; `epsilon` is the distance tolerance.
pub fn find_prisms(faces: &[PlaneFace], parallel_cos: f64, epsilon: f64) -> Vec<PrismFit> {
    let o = Point3::origin();
    let perp_sin = (1.0 - parallel_cos * parallel_cos).sqrt();
    let pairs: Vec<(usize, usize)> = (0..faces.len())
        .flat_map(|i| (0..faces.len()).map(move |j| (i, j)))
        .filter(|&(i, j)| i < j && faces[i].normal.dot(&faces[j].normal) < -parallel_cos)
        .collect();
    let mut out: Vec<PrismFit> = Vec::new();
    for (a, &(i, j)) in pairs.iter().enumerate() {
        for &(k, l) in &pairs[a + 1..] {
            if [k, l].iter().any(|x| *x == i || *x == j) || faces[i].normal.dot(&faces[k].normal).abs() > perp_sin {
                continue;
            }
            let w = (faces[i].normal - faces[j].normal).normalize();
            let hh = faces[k].normal - faces[l].normal;
            let h = (hh - w * w.dot(&hh)).normalize();
            let axis = w.cross(&h);
            let off = |f: usize, d: &Vector3<f64>| mean_along(&faces[f].samples, &o, d);
            let (oi, oj, ok, ol) = (off(i, &w), off(j, &w), off(k, &h), off(l, &h));
            let (width, height) = (oi - oj, ok - ol);
            if !(width > 2.0 * epsilon && height > 2.0 * epsilon) {
                continue;
            }
            let m = (3.0 * epsilon).max(0.1 * width.min(height));
            // Each face spans between the two faces across from it, over half the gap or more.
            let spans = |f: usize, d: &Vector3<f64>, lo: f64, hi: f64| {
                let (a, b) = range_along(&faces[f].samples, &o, d, 0.02);
                a >= lo - m && b <= hi + m && b - a >= 0.5 * (hi - lo)
            };
            if !(spans(i, &h, ol, ok) && spans(j, &h, ol, ok) && spans(k, &w, oj, oi) && spans(l, &w, oj, oi)) {
                continue;
            }
            let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
            for f in [i, j, k, l] {
                let (a, b) = range_along(&faces[f].samples, &o, &axis, 0.01);
                lo = lo.max(a);
                hi = hi.min(b);
            }
            if hi - lo < 2.0 * epsilon {
                continue;
            }
            let point = o + w * (0.5 * (oi + oj)) + h * (0.5 * (ok + ol)) + axis * (0.5 * (lo + hi));
            let (residual_rms, residual_max) = super::joint_residuals(faces, &[(i, w, oi), (j, w, oj), (k, h, ok), (l, h, ol)]);
            let fit = PrismFit { fit: FaceFit { faces: [i, j, k, l], length: hi - lo, residual_rms, residual_max }, width, height, point, axis, width_dir: w };
            let face_area = |p: &PrismFit| p.fit.faces.iter().map(|&f| faces[f].area).sum::<f64>();
            // One bar per axis and size: keep the one made of the most face area.
            let same = out.iter().position(|q| {
                q.axis.dot(&fit.axis).abs() > parallel_cos && {
                    let (a, b) = if q.width_dir.dot(&fit.width_dir).abs() > 0.5 { (fit.width, fit.height) } else { (fit.height, fit.width) };
                    (a - q.width).abs() < 0.05 * q.width && (b - q.height).abs() < 0.05 * q.height
                }
            });
            match same {
                Some(s) if face_area(&out[s]) >= face_area(&fit) => {}
                Some(s) => out[s] = fit,
                None => out.push(fit),
            }
        }
    }
    out
}
