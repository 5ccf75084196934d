//! Small primitive meshes for annotations: cylinders, cones, boxes, plane patches and 3-D arrows.
//! All closed ones are watertight and outward-oriented (counter-clockwise seen from outside).

use nalgebra::{Point3, Vector3};

use crate::mesh::Mesh;

use crate::geom::perpendicular_pair as frame;

/// A closed frustum from `base` along `axis_dir` (any length > 0) of height `height`, radius
/// `r0` at the base and `r1` at the top (`r1 = 0` gives a cone), `segments` >= 3 around.
/// Returns an empty mesh for a zero or non-finite direction, height or radii.
pub fn frustum(base: &Point3<f64>, axis_dir: &Vector3<f64>, height: f64, r0: f64, r1: f64, segments: usize) -> Mesh {
    let n = axis_dir.norm();
    let ok = n.is_finite() && n > 0.0 && height.is_finite() && height > 0.0 && r0.is_finite() && r1.is_finite();
    if !ok || r0 < 0.0 || r1 < 0.0 || (r0 == 0.0 && r1 == 0.0) || !base.coords.iter().all(|c| c.is_finite()) {
        return Mesh::default();
    }
    let axis = axis_dir / n;
    let (u, v) = frame(&axis);
    let seg = segments.max(3);
    let top = base + axis * height;
    let ring = |c: &Point3<f64>, r: f64, k: usize| {
        let a = std::f64::consts::TAU * k as f64 / seg as f64;
        c + (u * a.cos() + v * a.sin()) * r
    };
    let mut m = Mesh::default();
    // Vertex 0 = base centre, 1 = top centre, then base ring, then top ring (or apex).
    m.vertices.push(*base);
    m.vertices.push(top);
    let b0 = 2u32;
    for k in 0..seg {
        m.vertices.push(ring(base, r0, k));
    }
    let t0 = b0 + seg as u32;
    let apex = r1 == 0.0;
    if !apex {
        for k in 0..seg {
            m.vertices.push(ring(&top, r1, k));
        }
    }
    let s = seg as u32;
    for k in 0..s {
        let k1 = (k + 1) % s;
        // Base cap faces -axis: seen from below the ring runs clockwise, so reverse it.
        m.triangles.push([0, b0 + k1, b0 + k]);
        if apex {
            m.triangles.push([b0 + k, b0 + k1, 1]);
        } else {
            m.triangles.push([1, t0 + k, t0 + k1]);
            m.triangles.push([b0 + k, b0 + k1, t0 + k1]);
            m.triangles.push([b0 + k, t0 + k1, t0 + k]);
        }
    }
    if r0 == 0.0 {
        // A point at the base: the base cap is degenerate; drop it (the side closes the solid).
        m.triangles.retain(|t| t[0] != 0);
    }
    m
}

/// A closed cylinder of radius `r` from `a` to `b`.
pub fn cylinder(a: &Point3<f64>, b: &Point3<f64>, r: f64, segments: usize) -> Mesh {
    let d = b - a;
    frustum(a, &d, d.norm(), r, r, segments)
}

/// A closed cone with base centre `base`, apex `apex` and base radius `r`.
pub fn cone(base: &Point3<f64>, apex: &Point3<f64>, r: f64, segments: usize) -> Mesh {
    let d = apex - base;
    frustum(base, &d, d.norm(), r, 0.0, segments)
}

/// A closed axis-aligned box between corners `min` and `max` (12 triangles; empty if inverted).
pub fn cuboid(min: &Point3<f64>, max: &Point3<f64>) -> Mesh {
    if !(0..3).all(|k| min[k].is_finite() && max[k].is_finite() && min[k] < max[k]) {
        return Mesh::default();
    }
    let v = (0..8)
        .map(|i| {
            Point3::new(
                if i & 1 == 0 { min.x } else { max.x },
                if i & 2 == 0 { min.y } else { max.y },
                if i & 4 == 0 { min.z } else { max.z },
            )
        })
        .collect();
    let t = vec![
        [0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
        [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5],
    ];
    Mesh::new(v, t)
}

/// An open square patch of side `2 * half` centred at `center`, facing `normal` (2 triangles,
/// counter-clockwise seen from the side `normal` points to). Empty for a zero normal.
pub fn plane_patch(center: &Point3<f64>, normal: &Vector3<f64>, half: f64) -> Mesh {
    let n = normal.norm();
    if !(n.is_finite() && n > 0.0 && half.is_finite() && half > 0.0) {
        return Mesh::default();
    }
    let (u, v) = frame(&(normal / n));
    let c = |a: f64, b: f64| center + u * (a * half) + v * (b * half);
    Mesh::new(vec![c(-1.0, -1.0), c(1.0, -1.0), c(1.0, 1.0), c(-1.0, 1.0)], vec![[0, 1, 2], [0, 2, 3]])
}

/// A 3-D arrow from `from` along `dir` (any length > 0), `length` mm long overall: a cylinder of
/// radius `shaft_r` and a cone head `head_len` long with base radius `head_r`.
pub fn arrow(from: &Point3<f64>, dir: &Vector3<f64>, length: f64, shaft_r: f64, head_r: f64, head_len: f64, segments: usize) -> Mesh {
    let n = dir.norm();
    if !(n.is_finite() && n > 0.0 && length.is_finite() && length > 0.0) {
        return Mesh::default();
    }
    let d = dir / n;
    let head = head_len.clamp(0.0, length);
    let neck = from + d * (length - head);
    let mut m = if length - head > 1e-9 { cylinder(from, &neck, shaft_r, segments) } else { Mesh::default() };
    m.append(&cone(&neck, &(from + d * length), head_r, segments));
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn primitive_volumes_match_their_formulas() {
        let cyl = cylinder(&Point3::origin(), &Point3::new(0.0, 0.0, 10.0), 2.0, 256);
        assert!((cyl.volume() - PI * 4.0 * 10.0).abs() / (PI * 40.0) < 1e-3);
        let cn = cone(&Point3::new(1.0, 2.0, 3.0), &Point3::new(4.0, 2.0, 3.0), 1.0, 256);
        assert!((cn.volume() - PI / 3.0 * 3.0).abs() / PI < 1e-3, "{}", cn.volume());
        let bx = cuboid(&Point3::new(0.0, 0.0, 0.0), &Point3::new(1.0, 2.0, 3.0));
        assert!((bx.volume() - 6.0).abs() < 1e-12);
        let ar = arrow(&Point3::origin(), &Vector3::new(0.0, 3.0, 0.0), 10.0, 0.5, 1.0, 2.0, 64);
        let expect = PI * 0.25 * 8.0 + PI / 3.0 * 2.0;
        assert!((ar.volume() - expect).abs() / expect < 1e-2);
        assert!((ar.bbox().max.y - 10.0).abs() < 1e-12);
    }

    #[test]
    fn closed_primitives_are_watertight() {
        let cyl = cylinder(&Point3::origin(), &Point3::new(1.0, 1.0, 1.0), 0.3, 12);
        let rep = crate::mesh::check::inspect(&cyl);
        assert!(rep.printable(), "{rep:?}");
        assert!(crate::mesh::check::inspect(&cone(&Point3::origin(), &Point3::new(0.0, 0.0, 1.0), 0.3, 12)).printable());
    }

    #[test]
    fn degenerate_inputs_give_empty_meshes() {
        assert!(cylinder(&Point3::origin(), &Point3::origin(), 1.0, 8).is_empty());
        assert!(plane_patch(&Point3::origin(), &Vector3::zeros(), 1.0).is_empty());
        assert!(arrow(&Point3::origin(), &Vector3::new(f64::NAN, 0.0, 0.0), 1.0, 0.1, 0.2, 0.3, 8).is_empty());
        assert!(cuboid(&Point3::new(1.0, 0.0, 0.0), &Point3::origin()).is_empty());
    }
}
