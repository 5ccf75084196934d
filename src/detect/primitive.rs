//! The two primitives RANSAC looks for, planes and (convex) cylinders: distance, normal, the
//! compatibility test of an oriented surface element, and the shape through a minimal set.
//!
//! A plane is one-sided (its normal points to the free side, so the two faces of a board are
//! two planes) and a cylinder faces outwards (a pipe, not a bore): an element is compatible
//! when it lies within `epsilon` of the surface and its normal is within `alpha` of the
//! surface's outward normal there (Schnabel et al. 2007, section 4.3).

use nalgebra::{Point3, Vector3};

/// A plane or an outward-facing cylinder (world mm).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Primitive {
    /// All points `x` with `(x - point) . normal = 0`; `normal` is unit and points outwards.
    Plane {
        /// A point on the plane.
        point: Point3<f64>,
        /// Unit outward normal.
        normal: Vector3<f64>,
    },
    /// Points at distance `radius` from the line through `point` along unit `axis`.
    Cylinder {
        /// A point on the axis.
        point: Point3<f64>,
        /// Unit axis direction.
        axis: Vector3<f64>,
        /// Radius (mm).
        radius: f64,
    },
}

impl Primitive {
    /// The job-file name of the primitive.
    pub fn type_name(&self) -> &'static str {
        match self {
            Primitive::Plane { .. } => "plane",
            Primitive::Cylinder { .. } => "cylinder",
        }
    }

    /// Signed distance of `p` to the surface (positive outside).
    pub fn signed_distance(&self, p: &Point3<f64>) -> f64 {
        match self {
            Primitive::Plane { point, normal } => (p - point).dot(normal),
            Primitive::Cylinder { point, axis, radius } => {
                let d = p - point;
                (d - axis * d.dot(axis)).norm() - radius
            }
        }
    }

    /// The outward unit normal of the surface at the point nearest `p` (for a point on the
    /// axis of a cylinder, an arbitrary perpendicular).
    pub fn normal_at(&self, p: &Point3<f64>) -> Vector3<f64> {
        match self {
            Primitive::Plane { normal, .. } => *normal,
            Primitive::Cylinder { point, axis, .. } => {
                let d = p - point;
                (d - axis * d.dot(axis)).try_normalize(1e-12).unwrap_or_else(|| crate::geom::perpendicular_pair(axis).0)
            }
        }
    }

    /// True when the element at `p` with unit normal `n` lies within `epsilon` of the surface
    /// and its normal is within the angle whose cosine is `cos_alpha`.
    pub fn compatible(&self, p: &Point3<f64>, n: &Vector3<f64>, epsilon: f64, cos_alpha: f64) -> bool {
        self.signed_distance(p).abs() <= epsilon && n.dot(&self.normal_at(p)) >= cos_alpha
    }

    /// The plane through one oriented element.
    pub fn plane_through(p: &Point3<f64>, n: &Vector3<f64>) -> Primitive {
        Primitive::Plane { point: *p, normal: *n }
    }

    /// The outward cylinder through two oriented elements (Schnabel et al. 2007, 4.2.3): the
    /// axis along `n0 x n1`, its point where the two normal lines come closest, the radius the
    /// mean distance of the two points. `None` when the normals are (nearly) parallel, when the
    /// surface would face inwards, or when the two points disagree on the radius by more than
    /// `epsilon`.
    pub fn cylinder_through(p0: &Point3<f64>, n0: &Vector3<f64>, p1: &Point3<f64>, n1: &Vector3<f64>, epsilon: f64) -> Option<Primitive> {
        let axis = n0.cross(n1).try_normalize(1e-9)?;
        if n0.cross(n1).norm() < 0.05 {
            return None;
        }
        // The normals without their axial parts, and the two normal lines' closest points.
        let m0 = (n0 - axis * n0.dot(&axis)).normalize();
        let m1 = (n1 - axis * n1.dot(&axis)).normalize();
        let w = p0 - p1;
        let b = m0.dot(&m1);
        let den = 1.0 - b * b;
        if den < 1e-9 {
            return None;
        }
        let (d, e) = (m0.dot(&w), m1.dot(&w));
        let s = (b * e - d) / den;
        let u = (e - b * d) / den;
        // Outward: the axis lies behind both points.
        if s >= 0.0 || u >= 0.0 {
            return None;
        }
        let c = Point3::from(((p0 + m0 * s).coords + (p1 + m1 * u).coords) / 2.0);
        let r0 = ((p0 - c) - axis * (p0 - c).dot(&axis)).norm();
        let r1 = ((p1 - c) - axis * (p1 - c).dot(&axis)).norm();
        if (r0 - r1).abs() > 2.0 * epsilon {
            return None;
        }
        Some(Primitive::Cylinder { point: c, axis, radius: 0.5 * (r0 + r1) })
    }

    /// True when two primitives describe about the same surface: same type, normals / axes
    /// within `angle_cos`, and positions within `distance` (radii within `distance` too).
    pub fn similar(&self, other: &Primitive, angle_cos: f64, distance: f64) -> bool {
        match (self, other) {
            (Primitive::Plane { point: p, normal: n }, Primitive::Plane { point: q, normal: m }) => {
                n.dot(m) >= angle_cos && (q - p).dot(n).abs() <= distance && (p - q).dot(m).abs() <= distance
            }
            (Primitive::Cylinder { point: p, axis: a, radius: r }, Primitive::Cylinder { point: q, axis: b, radius: s }) => {
                let d = q - p;
                a.dot(b).abs() >= angle_cos && (d - a * d.dot(a)).norm() <= distance && (r - s).abs() <= distance
            }
            _ => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_points_on_a_pipe_give_the_pipe() {
        let (r, axis) = (7.0, Vector3::new(0.0, 0.6, 0.8));
        let (u, v) = crate::geom::perpendicular_pair(&axis);
        let at = |phi: f64, t: f64| {
            let n = u * phi.cos() + v * phi.sin();
            (Point3::new(1.0, 2.0, 3.0) + n * r + axis * t, n)
        };
        let (p0, n0) = at(0.3, 1.0);
        let (p1, n1) = at(2.0, -4.0);
        let Some(Primitive::Cylinder { point, axis: a, radius }) = Primitive::cylinder_through(&p0, &n0, &p1, &n1, 0.01) else {
            panic!("no cylinder")
        };
        assert!((radius - r).abs() < 1e-9 && a.dot(&axis).abs() > 1.0 - 1e-12);
        let d = point - Point3::new(1.0, 2.0, 3.0);
        assert!((d - axis * d.dot(&axis)).norm() < 1e-9);
        // The inside of a bore is not a (convex) cylinder.
        assert!(Primitive::cylinder_through(&p0, &-n0, &p1, &-n1, 0.01).is_none());
    }
}
