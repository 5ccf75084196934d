//! Small geometric primitives shared by every stage: orthonormal frames and poses.

use nalgebra::{Matrix4, Point3, Vector3};

/// Two unit vectors `(u, v)` completing `axis` (any non-zero length) to a right-handed
/// orthonormal frame `(u, v, axis)`. `u` is the world x axis made perpendicular to `axis`
/// (the world y axis when `axis` is within about 25 degrees of x), so the frame is a
/// deterministic function of the axis.
pub fn perpendicular_pair(axis: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let a = axis.normalize();
    let helper = if a.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let u = (helper - a * helper.dot(&a)).normalize();
    let v = a.cross(&u);
    (u, v)
}

/// The pose (local -> world) whose local x, y, z axes are `x`, `y`, `z` and whose origin is
/// `origin`: the columns of the rotation part are the axes.
pub fn frame_matrix(x: &Vector3<f64>, y: &Vector3<f64>, z: &Vector3<f64>, origin: &Point3<f64>) -> Matrix4<f64> {
    let mut m = Matrix4::identity();
    for k in 0..3 {
        m[(k, 0)] = x[k];
        m[(k, 1)] = y[k];
        m[(k, 2)] = z[k];
        m[(k, 3)] = origin[k];
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn perpendicular_pairs_are_right_handed_and_orthonormal() {
        for axis in [Vector3::x(), Vector3::y(), Vector3::z() * 3.0, Vector3::new(1.0, -2.0, 0.5), Vector3::new(0.95, 0.1, 0.0)] {
            let (u, v) = perpendicular_pair(&axis);
            let a = axis.normalize();
            assert!((u.norm() - 1.0).abs() < 1e-12 && (v.norm() - 1.0).abs() < 1e-12);
            assert!(u.dot(&a).abs() < 1e-12 && v.dot(&a).abs() < 1e-12 && u.dot(&v).abs() < 1e-12);
            assert!((u.cross(&v) - a).norm() < 1e-12, "right-handed");
        }
    }

    #[test]
    fn a_frame_matrix_maps_local_axes_to_its_columns() {
        let (x, y, z) = (Vector3::y(), -Vector3::x(), Vector3::z());
        let m = frame_matrix(&x, &y, &z, &Point3::new(1.0, 2.0, 3.0));
        assert!((m.transform_point(&Point3::new(1.0, 0.0, 0.0)) - Point3::new(1.0, 3.0, 3.0)).norm() < 1e-12);
        assert!((m.transform_vector(&Vector3::y()) - y).norm() < 1e-12);
    }
}
