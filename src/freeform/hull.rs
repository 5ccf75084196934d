//! Convex hull of a point set (quickhull, our own implementation).
//!
//! Start from a non-degenerate tetrahedron of extreme points; every other point is assigned to
//! the outside set of one face it lies above (by more than `eps`). Repeatedly take a face with a
//! non-empty outside set and its farthest point `p`, find all faces `p` sees, replace them by
//! the fan joining `p` to the horizon (edges of seen faces whose twin is not seen), and
//! redistribute the orphaned outside points to the new faces. `eps` is relative to the extent.

use crate::mesh::Mesh;
use nalgebra::{Point3, Vector3};
use crate::hashing::HashMap;

/// Why no hull could be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum HullError {
    /// All points lie on a plane, line or point.
    #[error("the points are degenerate (coplanar, collinear or fewer than 4): no 3-D convex hull")]
    Degenerate,
}

struct Face {
    v: [usize; 3],
    n: Vector3<f64>,
    d: f64,
    outside: Vec<usize>,
    alive: bool,
}

fn make_face(p: &[Point3<f64>], v: [usize; 3]) -> Face {
    let n = (p[v[1]] - p[v[0]]).cross(&(p[v[2]] - p[v[0]]));
    let n = if n.norm() > 0.0 { n.normalize() } else { n };
    Face { v, n, d: n.dot(&p[v[0]].coords), outside: Vec::new(), alive: true }
}

/// The convex hull of `points` as an outward-oriented closed mesh (only hull vertices kept).
pub fn convex_hull(points: &[Point3<f64>]) -> Result<Mesh, HullError> {
    if points.len() < 4 {
        return Err(HullError::Degenerate);
    }
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for p in points {
        lo = lo.inf(&p.coords);
        hi = hi.sup(&p.coords);
    }
    let extent = (hi - lo).norm();
    if !(extent > 0.0) {
        return Err(HullError::Degenerate);
    }
    let eps = 1e-9 * extent;
    // Initial simplex: the two farthest-apart axis extremes, the farthest from their line, the
    // farthest from their plane.
    let mut ext = Vec::new();
    for k in 0..3 {
        let imin = (0..points.len()).min_by(|&a, &b| points[a][k].total_cmp(&points[b][k])).unwrap();
        let imax = (0..points.len()).max_by(|&a, &b| points[a][k].total_cmp(&points[b][k])).unwrap();
        ext.push((imin, imax));
    }
    let (a, b) = ext.into_iter().max_by(|x, y| (points[x.0] - points[x.1]).norm().total_cmp(&(points[y.0] - points[y.1]).norm())).unwrap();
    let ab = (points[b] - points[a]).normalize();
    let line_dist = |i: usize| {
        let d = points[i] - points[a];
        (d - ab * ab.dot(&d)).norm()
    };
    let c = (0..points.len()).max_by(|&x, &y| line_dist(x).total_cmp(&line_dist(y))).unwrap();
    if line_dist(c) <= eps * 10.0 {
        return Err(HullError::Degenerate);
    }
    let pn = (points[b] - points[a]).cross(&(points[c] - points[a])).normalize();
    let plane_dist = |i: usize| pn.dot(&(points[i] - points[a]));
    let d = (0..points.len()).max_by(|&x, &y| plane_dist(x).abs().total_cmp(&plane_dist(y).abs())).unwrap();
    if plane_dist(d).abs() <= eps * 10.0 {
        return Err(HullError::Degenerate);
    }
    let mut faces: Vec<Face> = if plane_dist(d) < 0.0 {
        vec![[a, b, c], [a, d, b], [b, d, c], [c, d, a]]
    } else {
        vec![[a, c, b], [a, b, d], [b, c, d], [c, a, d]]
    }
    .into_iter()
    .map(|v| make_face(points, v))
    .collect();
    let assign = |faces: &mut Vec<Face>, ids: &[usize], cand: &[usize], pts: &[Point3<f64>]| {
        for &i in ids {
            for &f in cand {
                if faces[f].n.dot(&pts[i].coords) - faces[f].d > eps {
                    faces[f].outside.push(i);
                    break;
                }
            }
        }
    };
    let all: Vec<usize> = (0..points.len()).filter(|&i| ![a, b, c, d].contains(&i)).collect();
    assign(&mut faces, &all, &[0, 1, 2, 3], points);
    while let Some(fi) = faces.iter().position(|f| f.alive && !f.outside.is_empty()) {
        let f = &faces[fi];
        let p = *f.outside.iter().max_by(|&&x, &&y| (f.n.dot(&points[x].coords)).total_cmp(&f.n.dot(&points[y].coords))).unwrap();
        let visible: Vec<usize> =
            (0..faces.len()).filter(|&g| faces[g].alive && faces[g].n.dot(&points[p].coords) - faces[g].d > eps).collect();
        let mut directed: HashMap<(usize, usize), ()> = HashMap::default();
        for &g in &visible {
            let v = faces[g].v;
            for k in 0..3 {
                directed.insert((v[k], v[(k + 1) % 3]), ());
            }
        }
        let horizon: Vec<(usize, usize)> = directed.keys().filter(|&&(x, y)| !directed.contains_key(&(y, x))).copied().collect();
        let mut orphans = Vec::new();
        for &g in &visible {
            faces[g].alive = false;
            orphans.append(&mut faces[g].outside);
        }
        let first_new = faces.len();
        for (x, y) in horizon {
            faces.push(make_face(points, [x, y, p]));
        }
        let cand: Vec<usize> = (first_new..faces.len()).collect();
        orphans.retain(|&i| i != p);
        assign(&mut faces, &orphans, &cand, points);
    }
    let mut map = HashMap::default();
    let mut mesh = Mesh::default();
    for f in faces.iter().filter(|f| f.alive) {
        let mut t = [0u32; 3];
        for k in 0..3 {
            t[k] = *map.entry(f.v[k]).or_insert_with(|| {
                mesh.vertices.push(points[f.v[k]]);
                (mesh.vertices.len() - 1) as u32
            });
        }
        mesh.triangles.push(t);
    }
    Ok(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::check::inspect;

    #[test]
    fn hull_of_a_cube_with_inner_points_is_the_cube() {
        let mut pts = Vec::new();
        for i in 0..8 {
            pts.push(Point3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64));
        }
        for i in 0..50 {
            let t = i as f64 / 50.0;
            pts.push(Point3::new(0.1 + 0.8 * t, 0.5 + 0.3 * (7.0 * t).sin(), 0.5 + 0.3 * (5.0 * t).cos()));
        }
        let h = convex_hull(&pts).unwrap();
        let r = inspect(&h);
        assert!(r.printable(), "{r:?}");
        assert!((h.volume() - 1.0).abs() < 1e-9);
        assert_eq!(h.vertices.len(), 8);
    }

    #[test]
    fn hull_of_points_on_a_sphere_contains_all_points() {
        let pts: Vec<Point3<f64>> = (0..400)
            .map(|i| {
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / 400.0;
                let phi = i as f64 * 2.399963;
                let r = (1.0 - z * z).sqrt();
                Point3::new(r * phi.cos(), r * phi.sin(), z)
            })
            .collect();
        let h = convex_hull(&pts).unwrap();
        assert!(inspect(&h).printable());
        for t in 0..h.triangles.len() {
            let n = h.normal(t);
            let c = h.barycentre(t);
            assert!(pts.iter().all(|p| n.dot(&(p - c)) < 1e-9));
        }
        assert!(h.volume() > 0.95 * 4.0 / 3.0 * std::f64::consts::PI);
    }

    /// The same points give the same hull, triangle for triangle: the horizon is walked in an
    /// order that does not depend on a per-map random seed (see `crate::hashing`).
    #[test]
    fn the_same_points_give_the_same_hull_every_time() {
        let pts: Vec<Point3<f64>> = (0..300)
            .map(|i| {
                let f = i as f64;
                Point3::new((f * 0.731).sin() * 3.0, (f * 1.377).cos() * 2.0, (f * 2.113).sin() + (f * 0.05).cos())
            })
            .collect();
        let first = convex_hull(&pts).unwrap();
        for _ in 0..5 {
            let again = convex_hull(&pts).unwrap();
            assert!(again.vertices == first.vertices && again.triangles == first.triangles);
        }
    }

    #[test]
    fn coplanar_points_are_refused() {
        let pts: Vec<Point3<f64>> = (0..10).map(|i| Point3::new(i as f64, (i * i) as f64, 0.0)).collect();
        assert_eq!(convex_hull(&pts), Err(HullError::Degenerate));
    }
}
