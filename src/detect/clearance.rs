//! Which part of a shape a holder can actually reach: the object's own surface must not stand
//! in the holder's way.
//!
//! A holder wraps a band around its shape: a ring around a pipe, a U around a bar, jaws above
//! and below a board, a cup on a face. Probe points spread over the whole mesh (corners,
//! centroids and samples of large elements) that fall in that band, [`ENVELOPE_MM`] deep
//! outside the surface, block the positions along the axis (or the cells of a plane) they
//! stand over. The usable extent is the longest unblocked stretch of the shape's extent.

use super::extent::PlaneRegion;
use super::sampling::element_samples;
use super::surface::Surface;
use crate::scene::Shape;
use nalgebra::{Point3, Vector3};

/// How far out from its shape a holder reaches (mm): the thickest ring wall, jaw or cup.
pub const ENVELOPE_MM: f64 = 10.0;

/// Probe points spread over the whole surface (about one per `spacing` squared).
pub fn probe_points(s: &Surface, spacing: f64) -> Vec<Point3<f64>> {
    let mut out: Vec<Point3<f64>> = s.positions.clone();
    let mut tmp = Vec::new();
    for t in 0..s.len() {
        tmp.clear();
        element_samples(s, t, spacing, &mut tmp);
        out.extend(tmp.iter().map(|p| p.0));
    }
    out
}

/// The longest stretch of `[lo, hi]` clear of `blocked` positions, each blocking `pad` on
/// either side; `None` when nothing is clear.
pub fn longest_free(lo: f64, hi: f64, mut blocked: Vec<f64>, pad: f64) -> Option<(f64, f64)> {
    blocked.retain(|b| *b + pad > lo && *b - pad < hi);
    blocked.sort_by(f64::total_cmp);
    let mut best: Option<(f64, f64)> = None;
    let mut from = lo;
    let consider = |a: f64, b: f64, best: &mut Option<(f64, f64)>| {
        if b > a && best.is_none_or(|(x, y)| b - a > y - x) {
            *best = Some((a, b));
        }
    };
    for b in blocked {
        consider(from, (b - pad).min(hi), &mut best);
        from = from.max(b + pad);
    }
    consider(from, hi, &mut best);
    best
}

/// Positions along the axis or edge of `shape` (offsets from its point) of the probes that stand
/// in a holder's way: between `margin` and [`ENVELOPE_MM`] outside a cylinder or a bar; over a
/// board's faces as far back as jaws reaching `board_depth`, or in front of its edge face. A
/// plane has no axis ([`block_plane`] blocks its cells): none.
pub fn blocked_along(probes: &[Point3<f64>], shape: &Shape, board_depth: f64, margin: f64) -> Vec<f64> {
    let along = |point: &Point3<f64>, axis: &Vector3<f64>, blocks: &dyn Fn(&Vector3<f64>) -> bool| -> Vec<f64> {
        probes
            .iter()
            .filter_map(|p| {
                let d = p - point;
                blocks(&d).then(|| d.dot(axis))
            })
            .collect()
    };
    match shape {
        Shape::Cylinder { point, axis, diameter } => along(point, axis, &|d| in_envelope((d - axis * d.dot(axis)).norm() - diameter / 2.0, margin)),
        Shape::RectPrism { point, axis, width_dir, width, height } => {
            let h = axis.cross(width_dir);
            along(point, axis, &|d| {
                let (x, y) = (d.dot(width_dir).abs() - width / 2.0, d.dot(&h).abs() - height / 2.0);
                in_envelope((x.max(0.0).powi(2) + y.max(0.0).powi(2)).sqrt() + x.max(y).min(0.0), margin)
            })
        }
        Shape::BoxEdge { point, edge, outward, up, thickness } => along(point, edge, &|d| {
            let (out, across) = (d.dot(outward), d.dot(up).abs() - thickness / 2.0);
            // Above / below the faces within reach, or in front of the edge face.
            let over_faces = out > -board_depth && out < ENVELOPE_MM && in_envelope(across, margin);
            let in_front = in_envelope(out, margin) && across <= margin;
            over_faces || in_front
        }),
        Shape::Plane { .. } => Vec::new(),
    }
}

/// True when a probe `out` mm outside a surface lies between `margin` and [`ENVELOPE_MM`].
fn in_envelope(out: f64, margin: f64) -> bool {
    out > margin && out < ENVELOPE_MM
}

/// Marks the cells of a plane's region that a probe stands in front of (between `margin` and
/// [`ENVELOPE_MM`] off the plane through `point`).
pub fn block_plane(region: &mut PlaneRegion, probes: &[Point3<f64>], point: &Point3<f64>, margin: f64) {
    for p in probes {
        let h = (p - point).dot(&region.normal);
        if h > margin && h < ENVELOPE_MM {
            if let Some(i) = region.cell_index(p) {
                region.blocked[i] = true;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_longest_clear_stretch_skips_blocked_positions() {
        assert_eq!(longest_free(0.0, 10.0, vec![], 0.5), Some((0.0, 10.0)));
        assert_eq!(longest_free(0.0, 10.0, vec![3.0], 0.5), Some((3.5, 10.0)));
        assert_eq!(longest_free(0.0, 10.0, vec![7.0, 2.0], 0.5), Some((2.5, 6.5)));
        assert_eq!(longest_free(0.0, 1.0, vec![0.2, 0.5, 0.8], 0.5), None);
    }
}
