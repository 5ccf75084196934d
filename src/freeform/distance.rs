//! Signed distance to the surface a shell is thickened against.
//!
//! For a closed target (the object itself, its convex hull) the sign comes from the BVH
//! (pseudo-normals, or winding counts where a scan crosses itself). The extrusion target is an
//! open surface (floor + walls of the region `S` the object sweeps while leaving along `d`), on
//! which pseudo-normal signs are meaningless near its gaps and open top. There the sign is
//! exact instead: `p` lies in `S` exactly when the line through `p` along `d` enters the object
//! at or below `p`'s height, which one vertical-ray query on the object answers.

use crate::mesh::bvh::{Nearest, TriangleBvh};
use super::targets::RayGrid;
use crate::mesh::{Aabb, Mesh};
use nalgebra::{Point3, Vector3};

/// Distance to a thickening target with the sign that fits its kind (see the module doc).
pub(crate) struct TargetDistance<'a> {
    /// The target's triangles (nearest points for the patch region, normals, triangle tests).
    pub bvh: TriangleBvh,
    /// For an extrusion target: vertical rays on the object, the direction it leaves along, and
    /// the rest of the swept region's boundary that the target leaves out (see [`Self::swept`]).
    swept: Option<std::sync::Arc<Swept<'a>>>,
}

struct Swept<'a> {
    rays: RayGrid<'a>,
    d: Vector3<f64>,
    rest: TriangleBvh,
}

impl<'a> TargetDistance<'a> {
    /// A closed target surface: sign by pseudo-normals, winding counts where it crosses itself.
    pub(crate) fn closed(target: &Mesh) -> Self {
        TargetDistance { bvh: TriangleBvh::with_robust_signs(target), swept: None }
    }

    /// The extrusion target `target` of `object` along `direction`: inside means inside the
    /// region `S` the object sweeps while leaving along `direction`. The target covers only
    /// part of `S`'s boundary (its floor skips the object's slightly upward-facing scan facets,
    /// its walls stand only on the outline and stop at the object's top), so distances are
    /// taken to the nearest of the target, the object and the walls swept up from every contour
    /// edge of the object (where its facets turn from facing against `direction` to along it)
    /// to `extend_mm` above its top. `S`'s boundary lies in that union and the union in `S`,
    /// so outside `S` the distance is exact.
    pub(crate) fn swept(target: &Mesh, object: &'a Mesh, direction: &Vector3<f64>, extend_mm: f64) -> Self {
        let d = direction.normalize();
        let rays = RayGrid::new(object, d);
        let mut rest = object.clone();
        rest.append(&contour_walls(object, &d, extend_mm));
        if std::env::var_os("AUTOCONNECT_TRACE").is_some() {
            eprintln!("[distance] swept boundary: {} object + {} wall triangles", object.triangles.len(), rest.triangles.len() - object.triangles.len());
        }
        TargetDistance { bvh: TriangleBvh::new(target), swept: Some(std::sync::Arc::new(Swept { rays, d, rest: TriangleBvh::new(&rest) })) }
    }

    /// The same kind of distance to `surface`, another triangulation of this target's surface
    /// (its refinement, say): a closed target's own signs; for an extrusion, this one's swept
    /// region, shared rather than built again.
    pub(crate) fn for_surface(&self, surface: &Mesh) -> Self {
        match &self.swept {
            None => TargetDistance::closed(surface),
            Some(s) => TargetDistance { bvh: TriangleBvh::new(surface), swept: Some(s.clone()) },
        }
    }

    /// The region `object` sweeps along `direction` (no target of its own): for clearing the
    /// path of a part that moves off the object along `-direction`.
    pub(crate) fn swept_region(object: &'a Mesh, direction: &Vector3<f64>, extend_mm: f64) -> Self {
        TargetDistance::swept(&Mesh::default(), object, direction, extend_mm)
    }

    /// For an extrusion: true when `p` lies in the swept region (false for a closed target).
    pub(crate) fn in_swept_region(&self, p: &Point3<f64>) -> bool {
        self.swept.as_ref().is_some_and(|s| {
            let h = s.d.dot(&p.coords);
            s.rays.crossings(p).iter().any(|&z| z <= h)
        })
    }

    /// True when `p` lies outside the target's volume (`n`: its nearest target point).
    pub(crate) fn is_outside(&self, p: &Point3<f64>, n: &Nearest) -> bool {
        match &self.swept {
            None => self.bvh.is_outside(p, n),
            Some(_) => !self.in_swept_region(p),
        }
    }

    /// Unsigned distance of `p` to the whole boundary (see [`Self::signed`]); `n` is its
    /// nearest target point.
    pub(crate) fn distance(&self, p: &Point3<f64>, n: &Nearest) -> f64 {
        let mut dist = n.distance;
        if let Some(s) = &self.swept {
            if let Some(m) = s.rest.nearest(p, dist) {
                dist = dist.min(m.distance);
            }
        }
        dist
    }

    /// Signed distance of `p` (negative inside) to the whole boundary (the target and, for an
    /// extrusion, the rest of the swept region's boundary), or `None` when nothing lies within
    /// `max`.
    pub(crate) fn signed(&self, p: &Point3<f64>, max: f64) -> Option<f64> {
        self.closest(p, max).map(|c| if c.outside { c.distance } else { -c.distance })
    }

    /// The nearest boundary point of `p` within `max` (see [`Self::signed`]).
    pub(crate) fn closest(&self, p: &Point3<f64>, max: f64) -> Option<Closest> {
        let on_target = self.bvh.nearest(p, max);
        let (n, tree) = match (&self.swept, on_target) {
            (None, n) => (n?, &self.bvh),
            (Some(s), n) => {
                let bound = n.as_ref().map_or(max, |n| n.distance);
                match (s.rest.nearest(p, bound), n) {
                    (Some(m), Some(n)) if m.distance < n.distance => (m, &s.rest),
                    (_, Some(n)) => (n, &self.bvh),
                    (Some(m), None) => (m, &s.rest),
                    (None, None) => return None,
                }
            }
        };
        let outside = self.is_outside(p, &n);
        Some(Closest { point: n.point, distance: n.distance, outside, normal: tree.pseudo_normal(&n) })
    }

    /// Every vertex of the boundary's triangles (see [`Self::signed`]).
    pub(crate) fn boundary_vertices(&self) -> Vec<Point3<f64>> {
        let mut out: Vec<Point3<f64>> = (0..self.bvh.len()).flat_map(|t| *self.bvh.triangle(t)).collect();
        if let Some(s) = &self.swept {
            out.extend((0..s.rest.len()).flat_map(|t| *s.rest.triangle(t)));
        }
        out.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)).then(a.z.total_cmp(&b.z)));
        out.dedup();
        out
    }

    /// Every boundary triangle (see [`Self::signed`]) that comes within `radius` of one of
    /// `points`, each once, with its index into the target (`None` for the rest of a swept
    /// region's boundary).
    pub(crate) fn triangles_near(&self, points: &[Point3<f64>], radius: f64) -> Vec<(Option<usize>, [Point3<f64>; 3])> {
        let mut out = Vec::new();
        let mut trees = vec![(true, &self.bvh)];
        if let Some(s) = &self.swept {
            trees.push((false, &s.rest));
        }
        for (is_target, tree) in trees {
            let mut hit = vec![false; tree.len()];
            for p in points {
                tree.for_each_within(p, radius, |t, _, _| hit[t] = true);
            }
            out.extend((0..tree.len()).filter(|&t| hit[t]).map(|t| (is_target.then_some(t), *tree.triangle(t))));
        }
        out
    }

    /// True when the triangle `tri` touches or crosses the boundary (see [`Self::signed`]).
    pub(crate) fn hits_triangle(&self, tri: &[Point3<f64>; 3]) -> bool {
        self.bvh.hits_swept_triangle(tri, &Vector3::zeros())
            || self.swept.as_ref().is_some_and(|s| s.rest.hits_swept_triangle(tri, &Vector3::zeros()))
    }
}

/// A nearest boundary point (see [`TargetDistance::closest`]).
pub(crate) struct Closest {
    /// The point.
    pub point: Point3<f64>,
    /// Its distance from the query point.
    pub distance: f64,
    /// The query point lies outside.
    pub outside: bool,
    /// The boundary's pseudo-normal there (a fallback direction away from it).
    pub normal: Vector3<f64>,
}

/// Walls swept along `d` from the contour edges of `object` (an edge whose two facets face to
/// opposite sides of `d`, or an open edge) to `extend` past the object's top. Each wall is cut
/// into pieces about three edge lengths tall, so the tree over them stays tight.
fn contour_walls(object: &Mesh, d: &Vector3<f64>, extend: f64) -> Mesh {
    let mut out = Mesh::default();
    if object.vertices.is_empty() {
        return out;
    }
    let hs: Vec<f64> = object.vertices.iter().map(|p| d.dot(&p.coords)).collect();
    let top = hs.iter().copied().fold(f64::NEG_INFINITY, f64::max) + extend.max(0.0);
    let (vid, _) = object.position_ids();
    let mut faces: crate::hashing::HashMap<(u32, u32), (u32, u32, Vec<usize>)> = crate::hashing::HashMap::default();
    for (t, tri) in object.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            let key = (vid[a as usize].min(vid[b as usize]), vid[a as usize].max(vid[b as usize]));
            faces.entry(key).or_insert_with(|| (a, b, Vec::new())).2.push(t);
        }
    }
    let mut edges: Vec<(u32, u32)> = faces
        .values()
        .filter(|(_, _, f)| {
            let n: Vec<Vector3<f64>> = f.iter().map(|&t| object.normal(t)).collect();
            if n.len() == 2 && n[0].dot(d) * n[1].dot(d) > 0.0 {
                return false;
            }
            true
        })
        .map(|(a, b, _)| (*a.min(b), *a.max(b)))
        .collect();
    edges.sort_unstable();
    for (a, b) in edges {
        let (pa, pb) = (object.vertices[a as usize], object.vertices[b as usize]);
        let piece = (3.0 * (pb - pa).norm()).max(2.0);
        let (ha, hb) = (top - d.dot(&pa.coords), top - d.dot(&pb.coords));
        let rows = ((ha.max(hb) / piece).ceil() as usize).max(1);
        let k0 = out.vertices.len() as u32;
        for r in 0..=rows {
            let f = r as f64 / rows as f64;
            out.vertices.push(pa + d * (ha * f));
            out.vertices.push(pb + d * (hb * f));
        }
        for r in 0..rows as u32 {
            let (i, j) = (k0 + 2 * r, k0 + 2 * r + 2);
            out.triangles.push([i, i + 1, j + 1]);
            out.triangles.push([i, j + 1, j]);
        }
    }
    out
}

/// A coarse grid over a mesher's box marking the cells within some distance of given boxes:
/// a field that can only be positive near them answers a constant elsewhere, without queries.
pub(crate) struct ActiveCells {
    origin: Point3<f64>,
    cell: f64,
    dims: [usize; 3],
    on: Vec<bool>,
}

impl ActiveCells {
    /// Cells of size `cell` over `bounds` within `within` of one of `boxes`.
    pub(crate) fn around(boxes: impl Iterator<Item = Aabb>, bounds: &Aabb, within: f64, cell: f64) -> Self {
        let size = bounds.max - bounds.min;
        let dims = [0, 1, 2].map(|k| ((size[k] / cell).ceil() as usize).max(1));
        let mut on = vec![false; dims[0] * dims[1] * dims[2]];
        let index = |x: f64, k: usize| (((x - bounds.min[k]) / cell).floor().max(0.0) as usize).min(dims[k] - 1);
        for b in boxes {
            if b.is_empty() {
                continue;
            }
            let lo = [0, 1, 2].map(|k| index(b.min[k] - within, k));
            let hi = [0, 1, 2].map(|k| index(b.max[k] + within, k));
            for i in lo[0]..=hi[0] {
                for j in lo[1]..=hi[1] {
                    for l in lo[2]..=hi[2] {
                        on[(i * dims[1] + j) * dims[2] + l] = true;
                    }
                }
            }
        }
        ActiveCells { origin: bounds.min, cell, dims, on }
    }

    /// True when `p` lies in a marked cell (false outside the box).
    pub(crate) fn contains(&self, p: &Point3<f64>) -> bool {
        let mut idx = [0usize; 3];
        for k in 0..3 {
            let f = ((p[k] - self.origin[k]) / self.cell).floor();
            if f < 0.0 || f as usize >= self.dims[k] {
                return false;
            }
            idx[k] = f as usize;
        }
        self.on[(idx[0] * self.dims[1] + idx[1]) * self.dims[2] + idx[2]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::freeform::targets::extrusion_target;

    fn cube() -> Mesh {
        let v = |x: f64, y: f64, z: f64| Point3::new(x, y, z);
        let vertices = vec![v(0., 0., 0.), v(1., 0., 0.), v(1., 1., 0.), v(0., 1., 0.), v(0., 0., 1.), v(1., 0., 1.), v(1., 1., 1.), v(0., 1., 1.)];
        let triangles = vec![
            [0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
            [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7],
        ];
        Mesh { vertices, triangles }
    }

    #[test]
    fn swept_sign_is_inside_above_the_object_and_outside_beside_and_below_it() {
        let c = cube();
        let t = extrusion_target(&c, &Vector3::z());
        let dist = TargetDistance::swept(&t.mesh, &c, &Vector3::z(), 5.0);
        let sign = |x: f64, y: f64, z: f64| dist.signed(&Point3::new(x, y, z), 10.0).unwrap();
        assert!(sign(0.5, 0.5, 0.5) < 0.0, "inside the object");
        assert!(sign(0.5, 0.5, 3.0) < 0.0, "above it: in the swept region");
        assert!(sign(0.5, 0.5, -0.3) > 0.0, "below it");
        let beside = sign(1.2, 0.5, 0.5);
        assert!((beside - 0.2).abs() < 1e-9, "beside it: the wall's distance, {beside}");
        // Above the top, beside the swept region: the extended wall's distance, not the top edge's.
        let above = sign(1.2, 0.5, 3.0);
        assert!((above - 0.2).abs() < 1e-9, "above the top: {above}");
    }
}
