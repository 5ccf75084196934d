//! Does the labelled shape match the mesh where a holder sits?
//!
//! A user labels an attachment area (`shape = { type = "cylinder", diameter = 25.4, ... }`);
//! when the object also has a mesh, [`measure`] measures the same dimension on the mesh in the
//! holder's footprint (a slab across the axis, a stretch of the board edge, a disc of the
//! plane), from the triangles whose normals face the way the shape's surface would, weighted
//! by area, and [`check`] compares it with the label. A holder placed where the mesh is not
//! (beyond the end of a handle) finds no such surface.

use crate::mesh::Mesh;
use crate::scene::Shape;
use nalgebra::{Point3, Vector3};

/// Relative tolerance between a labelled and a measured dimension.
pub const FIT_TOLERANCE_REL: f64 = 0.04;
/// Absolute tolerance (mm) between a labelled and a measured dimension, for small parts and
/// scan noise.
pub const FIT_TOLERANCE_MM: f64 = 0.6;
/// A triangle's normal counts as facing a shape's surface direction within this cosine.
const FACING_COS: f64 = 0.8;
/// Fraction of the angular sectors around a pipe that must carry surface for a clamp to wrap it.
const MIN_WRAP_COVERAGE: f64 = 0.75;
/// Angular sectors used to measure how far a surface goes round an axis.
const SECTORS: usize = 16;
/// Fraction of a plane's probe disc that must be flat surface for a cup.
const MIN_PLANE_COVERAGE: f64 = 0.6;

/// Where a holder sits on its shape and how much of the shape it covers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    /// The holder's centre on the shape (on the axis, the edge, or in the plane), world mm.
    pub centre: Point3<f64>,
    /// Half its length along the axis or edge, or its radius on a plane (mm).
    pub half_size_mm: f64,
}

/// A dimension measured on the mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct Measured {
    /// The dimension's name as labelled (`diameter`, `width`, `height`, `thickness`, `flatness`).
    pub field: &'static str,
    /// The labelled value (mm).
    pub labelled: f64,
    /// The value on the mesh (mm).
    pub measured: f64,
}

/// Why the mesh does not carry the labelled shape at the holder.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FitError {
    /// No surface of the labelled kind in the footprint.
    #[error("no {kind} surface of the mesh at [{:.1}, {:.1}, {:.1}] within {half:.1} mm{detail}", at.x, at.y, at.z)]
    NoSurface {
        /// What was looked for (`cylindrical`, `flat`, ...).
        kind: &'static str,
        /// The footprint's centre.
        at: Point3<f64>,
        /// The footprint's half size.
        half: f64,
        /// What was found instead.
        detail: String,
    },
    /// The mesh measures a different dimension than the label.
    #[error("labelled {field} {labelled:.2} mm, but the mesh measures {measured:.2} mm at [{:.1}, {:.1}, {:.1}]; correct the shape's {field} (or its point/axis)", at.x, at.y, at.z)]
    Mismatch {
        /// The dimension.
        field: &'static str,
        /// The label's value (mm).
        labelled: f64,
        /// The mesh's value (mm).
        measured: f64,
        /// Where it was measured.
        at: Point3<f64>,
    },
}

/// Spacing (mm) of the surface samples a measurement uses.
const SAMPLE_SPACING_MM: f64 = 2.0;
/// At most this many subdivisions along a triangle's longest edge.
const MAX_SUBDIVISIONS: usize = 48;

/// Surface samples of `mesh` as (point, unit normal, area): every triangle split into `n x n`
/// similar pieces (`n` from its longest edge and [`SAMPLE_SPACING_MM`]), one sample at each
/// piece's centroid, so a coarse CAD mesh is measured as densely as a fine scan.
fn facets(mesh: &Mesh) -> Vec<(Point3<f64>, Vector3<f64>, f64)> {
    let mut out = Vec::new();
    for t in 0..mesh.triangles.len() {
        let area = mesh.triangle_area(t);
        if !(area > 0.0) {
            continue;
        }
        let [a, b, c] = mesh.corners(t);
        let longest = (b - a).norm().max((c - b).norm()).max((a - c).norm());
        let n = ((longest / SAMPLE_SPACING_MM).ceil() as usize).clamp(1, MAX_SUBDIVISIONS);
        let normal = mesh.normal(t);
        let w = area / (n * n) as f64;
        let (e1, e2) = ((b - a) / n as f64, (c - a) / n as f64);
        for i in 0..n {
            for j in 0..n - i {
                // The upright piece at (i, j) and, where it exists, the inverted one beside it.
                let p = a + e1 * (i as f64 + 1.0 / 3.0) + e2 * (j as f64 + 1.0 / 3.0);
                out.push((p, normal, w));
                if i + j + 1 < n {
                    out.push((a + e1 * (i as f64 + 2.0 / 3.0) + e2 * (j as f64 + 2.0 / 3.0), normal, w));
                }
            }
        }
    }
    out
}

/// The area-weighted median of `(value, weight)` pairs (None when empty).
fn weighted_median(mut v: Vec<(f64, f64)>) -> Option<f64> {
    let total: f64 = v.iter().map(|x| x.1).sum();
    if v.is_empty() || total <= 0.0 {
        return None;
    }
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut acc = 0.0;
    for (x, w) in &v {
        acc += w;
        if acc >= total / 2.0 {
            return Some(*x);
        }
    }
    v.last().map(|x| x.0)
}

/// Opposite faces along `dir` within the footprint: the distance between the median
/// position of facets facing `+dir` and of those facing `-dir` (None when one side is missing).
fn between_faces(facets: &[(Point3<f64>, Vector3<f64>, f64)], origin: &Point3<f64>, dir: &Vector3<f64>) -> Option<f64> {
    let side = |sign: f64| {
        weighted_median(facets.iter().filter(|f| f.1.dot(dir) * sign > FACING_COS).map(|f| ((f.0 - origin).dot(dir), f.2)).collect())
    };
    Some(side(1.0)? - side(-1.0)?)
}

/// Measures on `mesh` the dimension of `shape` that a holder at `fp` relies on.
pub fn measure(mesh: &Mesh, shape: &Shape, fp: &Footprint) -> Result<Measured, FitError> {
    let c = fp.centre;
    let half = fp.half_size_mm;
    let none = |kind: &'static str, detail: String| FitError::NoSurface { kind, at: c, half, detail };
    match shape {
        Shape::Cylinder { axis, diameter, .. } => {
            let reach = diameter + 10.0;
            let mut radial = Vec::new();
            let mut sectors = [0.0f64; SECTORS];
            let (u, v) = crate::geom::perpendicular_pair(axis);
            for (p, n, a) in facets(mesh) {
                let d = p - c;
                let along = d.dot(axis);
                let r = d - axis * along;
                if along.abs() > half || r.norm() > reach || r.norm() < 1e-9 {
                    continue;
                }
                if n.dot(&(r / r.norm())) > FACING_COS {
                    radial.push((r.norm(), a));
                    let phi = r.dot(&v).atan2(r.dot(&u)) + std::f64::consts::PI;
                    sectors[((phi / std::f64::consts::TAU * SECTORS as f64) as usize).min(SECTORS - 1)] += a;
                }
            }
            let covered = sectors.iter().filter(|&&s| s > 0.0).count() as f64 / SECTORS as f64;
            let Some(r) = weighted_median(radial) else {
                return Err(none("cylindrical", " (the mesh does not reach there)".into()));
            };
            if covered < MIN_WRAP_COVERAGE {
                return Err(none("cylindrical", format!(" all round the axis (only {:.0}% of the way round)", covered * 100.0)));
            }
            Ok(Measured { field: "diameter", labelled: *diameter, measured: 2.0 * r })
        }
        Shape::RectPrism { axis, width_dir, width, height, .. } => {
            let hdir = axis.cross(width_dir);
            let reach = width.max(*height) + 10.0;
            let near: Vec<_> = facets(mesh)
                .into_iter()
                .filter(|(p, _, _)| {
                    let d = p - c;
                    d.dot(axis).abs() <= half && (d - axis * d.dot(axis)).norm() <= reach
                })
                .collect();
            let w = between_faces(&near, &c, width_dir);
            let h = between_faces(&near, &c, &hdir);
            match (w, h) {
                (Some(w), Some(h)) => {
                    let (ew, eh) = (mismatch(*width, w), mismatch(*height, h));
                    Ok(if ew >= eh {
                        Measured { field: "width", labelled: *width, measured: w }
                    } else {
                        Measured { field: "height", labelled: *height, measured: h }
                    })
                }
                _ => Err(none("rectangular", " (no pair of opposite faces across the bar there)".into())),
            }
        }
        Shape::BoxEdge { edge, outward, up, thickness, .. } => {
            let depth = (3.0 * thickness).max(30.0);
            let near: Vec<_> = facets(mesh)
                .into_iter()
                .filter(|(p, _, _)| {
                    let d = p - c;
                    let out = d.dot(outward);
                    d.dot(edge).abs() <= half && out <= 1.0 && out >= -depth && d.dot(up).abs() <= 2.0 * thickness + 5.0
                })
                .collect();
            match between_faces(&near, &c, up) {
                Some(t) => Ok(Measured { field: "thickness", labelled: *thickness, measured: t }),
                None => Err(none("board", " (no top and bottom faces near the edge there)".into())),
            }
        }
        Shape::Plane { normal, .. } => {
            let mut flat = 0.0;
            let mut offsets = Vec::new();
            for (p, n, a) in facets(mesh) {
                let d = p - c;
                let along = d.dot(normal);
                if (d - normal * along).norm() > half || along.abs() > 5.0 || n.dot(normal) < FACING_COS {
                    continue;
                }
                flat += a;
                offsets.push((along, a));
            }
            let disc = std::f64::consts::PI * half * half;
            if flat < MIN_PLANE_COVERAGE * disc {
                return Err(none("flat", format!(" (only {:.0}% of the disc is surface facing the normal)", 100.0 * flat / disc)));
            }
            let off = weighted_median(offsets).unwrap_or(0.0);
            Ok(Measured { field: "flatness", labelled: 0.0, measured: off })
        }
    }
}

/// How far a measured value is from the label, in tolerances (<= 1 passes).
fn mismatch(labelled: f64, measured: f64) -> f64 {
    (measured - labelled).abs() / (FIT_TOLERANCE_MM.max(FIT_TOLERANCE_REL * labelled))
}

/// Checks that the mesh carries the labelled shape at `fp` with the labelled dimension (a plane:
/// surface within [`FIT_TOLERANCE_MM`] of it over most of the disc).
pub fn check(mesh: &Mesh, shape: &Shape, fp: &Footprint) -> Result<Measured, FitError> {
    let m = measure(mesh, shape, fp)?;
    if mismatch(m.labelled, m.measured) > 1.0 {
        return Err(FitError::Mismatch { field: m.field, labelled: m.labelled, measured: m.measured, at: fp.centre });
    }
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tube(d: f64, len: f64) -> (Mesh, Shape) {
        let s = Shape::Cylinder { point: Point3::origin(), axis: Vector3::z(), diameter: d };
        (s.proxy_mesh(len, 64), s)
    }

    #[test]
    fn a_labelled_diameter_is_measured_on_the_mesh() {
        let (mesh, shape) = tube(27.0, 200.0);
        let fp = Footprint { centre: Point3::origin(), half_size_mm: 10.0 };
        let m = check(&mesh, &shape, &fp).unwrap();
        assert!((m.measured - 27.0).abs() < 0.1, "{m:?}");
        let wrong = Shape::Cylinder { point: Point3::origin(), axis: Vector3::z(), diameter: 60.0 };
        let e = check(&mesh, &wrong, &fp).unwrap_err();
        assert!(matches!(e, FitError::Mismatch { field: "diameter", .. }), "{e}");
        assert!(e.to_string().contains(&format!("{:.2} mm", m.measured)) && e.to_string().contains("60.00"), "{e}");
    }

    #[test]
    fn a_holder_beyond_the_end_of_a_mesh_finds_no_surface() {
        let (mesh, shape) = tube(27.0, 200.0);
        let fp = Footprint { centre: Point3::new(0.0, 0.0, 130.0), half_size_mm: 10.0 };
        assert!(matches!(check(&mesh, &shape, &fp), Err(FitError::NoSurface { .. })));
    }

    #[test]
    fn a_board_edge_and_a_bar_are_measured_across_their_faces() {
        let edge = Shape::BoxEdge { point: Point3::origin(), edge: Vector3::x(), outward: Vector3::y(), up: Vector3::z(), thickness: 18.0 };
        let board = edge.proxy_mesh(200.0, 8);
        let fp = Footprint { centre: Point3::origin(), half_size_mm: 15.0 };
        assert!((check(&board, &edge, &fp).unwrap().measured - 18.0).abs() < 1e-9);
        let bar = Shape::RectPrism { point: Point3::origin(), axis: Vector3::x(), width_dir: Vector3::y(), width: 35.0, height: 30.0 };
        let m = check(&bar.proxy_mesh(100.0, 8), &bar, &fp).unwrap();
        assert!(m.measured == 35.0 || m.measured == 30.0, "{m:?}");
        let wide = Shape::RectPrism { point: Point3::origin(), axis: Vector3::x(), width_dir: Vector3::y(), width: 45.0, height: 30.0 };
        assert!(matches!(check(&bar.proxy_mesh(100.0, 8), &wide, &fp), Err(FitError::Mismatch { field: "width", .. })));
    }

    #[test]
    fn a_cup_needs_flat_surface_under_it() {
        let wall = Shape::Plane { point: Point3::origin(), normal: Vector3::z() };
        let mesh = wall.proxy_mesh(100.0, 8);
        assert!(check(&mesh, &wall, &Footprint { centre: Point3::origin(), half_size_mm: 20.0 }).is_ok());
        // Mostly past the edge of the 100 mm slab, whichever way its sides run.
        let off = Footprint { centre: Point3::new(70.0, 0.0, 0.0), half_size_mm: 20.0 };
        assert!(matches!(check(&mesh, &wall, &off), Err(FitError::NoSurface { .. })));
    }
}
