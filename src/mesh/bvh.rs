//! A bounding-volume hierarchy over a mesh's triangles: nearest point, signed distance
//! (sign by angle-weighted pseudo-normals, Baerentzen & Aanaes 2005) and triangle / swept-triangle
//! overlap queries (separating-axis tests), the queries the shell thickener and the verifier use.
//!
//! The sign is exact for a closed, consistently oriented mesh; for an open mesh it is the sign of
//! the nearest feature's pseudo-normal, which is right near the surface and a guess far from holes.

use crate::mesh::{Aabb, Mesh};
use nalgebra::{Point3, Vector3};

type P3 = Point3<f64>;
type V3 = Vector3<f64>;

/// Triangles per leaf.
const LEAF: usize = 4;

/// A traversal stack that lives on the call stack: a median-split tree over `u32` triangle
/// indices is at most 31 levels deep and a descent keeps at most one pending node per level
/// plus the current one, so the inline part always suffices; `spill` only keeps it correct
/// beyond that.
struct Stack<T: Copy + Default> {
    inline: [T; 64],
    len: usize,
    spill: Vec<T>,
}

impl<T: Copy + Default> Stack<T> {
    #[inline]
    fn new() -> Self {
        Stack { inline: [T::default(); 64], len: 0, spill: Vec::new() }
    }

    #[inline]
    fn push(&mut self, x: T) {
        if self.len < self.inline.len() {
            self.inline[self.len] = x;
            self.len += 1;
        } else {
            self.spill.push(x);
        }
    }

    #[inline]
    fn pop(&mut self) -> Option<T> {
        if let Some(x) = self.spill.pop() {
            return Some(x);
        }
        if self.len == 0 {
            return None;
        }
        self.len -= 1;
        Some(self.inline[self.len])
    }
}

#[derive(Clone, Debug)]
struct Node {
    bbox: Aabb,
    /// Leaf: first index into `order`; inner: index of the left child (right = left + 1).
    start: u32,
    /// Leaf: number of triangles; inner: 0.
    count: u32,
}

/// Which feature of a triangle the nearest point lies on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Feature {
    /// Inside the face.
    Face,
    /// On edge `k` (from corner `k` to corner `(k + 1) % 3`).
    Edge(u8),
    /// On corner `k`.
    Vertex(u8),
}

/// The nearest surface point to a query point.
#[derive(Clone, Copy, Debug)]
pub struct Nearest {
    /// The surface point.
    pub point: P3,
    /// Index of the triangle it lies on (into the mesh the tree was built from).
    pub triangle: usize,
    /// Barycentric coordinates of `point` in that triangle (sum to 1).
    pub bary: [f64; 3],
    /// Distance from the query point.
    pub distance: f64,
    /// The feature of the triangle the point lies on.
    pub feature: Feature,
}

/// A BVH over the triangles of one mesh, with pseudo-normals for signed distances.
#[derive(Clone, Debug)]
pub struct TriangleBvh {
    /// The triangles' corners in leaf order (a leaf's triangles lie next to each other in
    /// memory); triangle `t` of the mesh is at `slot[t]`.
    tris: Vec<[P3; 3]>,
    nodes: Vec<Node>,
    /// Per leaf-order position: the mesh's triangle index.
    order: Vec<u32>,
    /// Per mesh triangle: its position in `tris`.
    slot: Vec<u32>,
    face_normals: Vec<V3>,
    /// Per triangle, per edge `k`: pseudo-normal of that edge.
    edge_normals: Vec<[V3; 3]>,
    /// Per triangle, per corner: welded vertex id.
    corner_ids: Vec<[u32; 3]>,
    vertex_normals: Vec<V3>,
    /// Per triangle: its pseudo-normal sign cannot be trusted (it or a neighbour crosses or
    /// lies inside another part of the surface); empty when not checked ([`Self::with_robust_signs`]).
    unreliable: Vec<bool>,
}

/// Directions of the rays that count windings (fixed, far from the axes and from each other).
const RAYS: [[f64; 3]; 3] = [[0.5123, 0.6271, 0.5867], [-0.7013, 0.1937, 0.6861], [0.2417, -0.8893, 0.3883]];

impl TriangleBvh {
    /// Builds the tree (median split on the longest centroid axis) and the pseudo-normals.
    /// Vertices are welded by exact position first, so a triangle soup gets the same signs.
    pub fn new(mesh: &Mesh) -> Self {
        let tris: Vec<[P3; 3]> = (0..mesh.triangles.len()).map(|t| mesh.corners(t)).collect();
        let face_normals: Vec<V3> = (0..tris.len()).map(|t| mesh.normal(t)).collect();
        // Exact-position weld for connectivity.
        let (vid, id_count) = mesh.position_ids();
        let mut vertex_normals = vec![V3::zeros(); id_count];
        let corner_ids: Vec<[u32; 3]> =
            mesh.triangles.iter().map(|t| [vid[t[0] as usize], vid[t[1] as usize], vid[t[2] as usize]]).collect();
        // Edge pseudo-normals: the sum of the normals of the triangles on each (welded) edge,
        // gathered by sorting the edges rather than hashing them (a tree is built per
        // decimation run, and hashing was a tenth of its cost).
        let mut edges: Vec<(u64, u32)> = Vec::with_capacity(3 * tris.len());
        for (t, c) in corner_ids.iter().enumerate() {
            let n = face_normals[t];
            let p = &tris[t];
            for k in 0..3 {
                let a = (p[(k + 1) % 3] - p[k]).normalize();
                let b = (p[(k + 2) % 3] - p[k]).normalize();
                let ang = a.dot(&b).clamp(-1.0, 1.0).acos();
                if ang.is_finite() {
                    vertex_normals[c[k] as usize] += ang * n;
                }
                let (u, v) = (c[k], c[(k + 1) % 3]);
                edges.push(((u.min(v) as u64) << 32 | u.max(v) as u64, (3 * t + k) as u32));
            }
        }
        edges.sort_unstable();
        let mut edge_normals = vec![[V3::zeros(); 3]; tris.len()];
        for run in edges.chunk_by(|a, b| a.0 == b.0) {
            // Summed in corner order (the entries are distinct, so the sort orders a run by
            // corner): the same sums, to the bit, as accumulating triangle by triangle.
            let sum = run.iter().fold(V3::zeros(), |acc, &(_, corner)| acc + face_normals[corner as usize / 3]);
            for &(_, corner) in run {
                edge_normals[corner as usize / 3][corner as usize % 3] = sum;
            }
        }
        let mut bvh = TriangleBvh {
            tris,
            nodes: Vec::new(),
            order: Vec::new(),
            slot: Vec::new(),
            face_normals,
            edge_normals,
            corner_ids,
            vertex_normals,
            unreliable: Vec::new(),
        };
        bvh.build();
        bvh
    }

    fn build(&mut self) {
        let n = self.tris.len();
        let centroids: Vec<P3> =
            self.tris.iter().map(|t| P3::from((t[0].coords + t[1].coords + t[2].coords) / 3.0)).collect();
        self.order = (0..n as u32).collect();
        self.nodes.clear();
        if n == 0 {
            return;
        }
        self.nodes.push(Node { bbox: Aabb::empty(), start: 0, count: 0 });
        // (node index, range start, range end)
        let mut stack = vec![(0usize, 0usize, n)];
        while let Some((ni, s, e)) = stack.pop() {
            let mut bbox = Aabb::empty();
            let mut cbox = Aabb::empty();
            for &t in &self.order[s..e] {
                for p in &self.tris[t as usize] {
                    bbox.grow(p);
                }
                cbox.grow(&centroids[t as usize]);
            }
            self.nodes[ni].bbox = bbox;
            if e - s <= LEAF {
                self.nodes[ni].start = s as u32;
                self.nodes[ni].count = (e - s) as u32;
                continue;
            }
            let size = cbox.size();
            let axis = if size.x >= size.y && size.x >= size.z {
                0
            } else if size.y >= size.z {
                1
            } else {
                2
            };
            let mid = (s + e) / 2;
            self.order[s..e].select_nth_unstable_by(mid - s, |&a, &b| {
                centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis])
            });
            let left = self.nodes.len();
            self.nodes.push(Node { bbox: Aabb::empty(), start: 0, count: 0 });
            self.nodes.push(Node { bbox: Aabb::empty(), start: 0, count: 0 });
            self.nodes[ni].start = left as u32;
            self.nodes[ni].count = 0;
            stack.push((left, s, mid));
            stack.push((left + 1, mid, e));
        }
        self.tris = self.order.iter().map(|&t| self.tris[t as usize]).collect();
        self.slot = vec![0; n];
        for (s, &t) in self.order.iter().enumerate() {
            self.slot[t as usize] = s as u32;
        }
    }

    /// The corners of mesh triangle `t`.
    #[inline]
    fn tri(&self, t: usize) -> &[P3; 3] {
        &self.tris[self.slot[t] as usize]
    }

    /// [`Self::new`], then finds the triangles near which the pseudo-normal sign is unreliable:
    /// those crossing another triangle or folded onto a neighbour (the mesher's zero-volume fins,
    /// a fan folded over itself: see [`Self::self_intersecting`]), those lying inside another
    /// part of the surface (the point just off their outer side has a nonzero winding number),
    /// and their neighbours. There [`Self::is_outside`] (and so the signed distance and containment tests)
    /// count windings along rays instead, so a self-intersecting scan (overlapping shells) is
    /// judged as the union of the volumes it encloses.
    pub fn with_robust_signs(mesh: &Mesh) -> Self {
        let mut b = TriangleBvh::new(mesh);
        let n = b.tris.len();
        let eps = b.meeting_eps();
        use rayon::prelude::*;
        let crossing = b.self_intersecting();
        let bad: Vec<bool> = (0..n)
            .into_par_iter()
            .map(|t| {
                let tri = *b.tri(t);
                let c = P3::from((tri[0].coords + tri[1].coords + tri[2].coords) / 3.0);
                crossing[t] || b.winding(&(c + b.face_normals[t] * eps)) != 0
            })
            .collect();
        if bad.iter().any(|&x| x) {
            let mut vbad = vec![false; b.vertex_normals.len()];
            for t in 0..n {
                if bad[t] {
                    for &v in &b.corner_ids[t] {
                        vbad[v as usize] = true;
                    }
                }
            }
            b.unreliable = b.corner_ids.iter().map(|c| c.iter().any(|&v| vbad[v as usize])).collect();
        } else {
            b.unreliable = vec![false; n];
        }
        b
    }

    /// Per triangle: it meets another triangle of the surface anywhere but along the corners
    /// and edges the two share (corners welded by exact position), or it is degenerate. Pairs
    /// without a common corner meet when the separating-axis test finds them touching; pairs
    /// with one common corner meet when the edge of either opposite that corner touches the
    /// other (their intersection is convex and contains the corner, so any other common point
    /// makes one of those edges touch); pairs with a common edge meet when they are folded onto
    /// each other (opening angle at the edge below [`FOLD_ANGLE`]); a repeated triangle meets its
    /// twin. Conservative: touching counts as meeting, so a mesh with no triangle flagged has no
    /// self-intersection.
    pub fn self_intersecting(&self) -> Vec<bool> {
        use rayon::prelude::*;
        let eps = self.meeting_eps();
        // Each pair is tested once, from its lower-numbered triangle (a triangle meeting `t`
        // touches it within `t`'s bounding sphere, so the search from `t` finds it), and a
        // meeting flags both.
        let met: Vec<(u32, u32)> = (0..self.tris.len())
            .into_par_iter()
            .flat_map_iter(|t| {
                let mut found = Vec::new();
                self.for_each_met(t, true, eps, true, |u| {
                    found.push((t as u32, u as u32));
                    false
                });
                found
            })
            .collect();
        let mut flags: Vec<bool> = self.face_normals.iter().map(|n| n.norm_squared() == 0.0).collect();
        for (t, u) in met {
            flags[t as usize] = true;
            flags[u as usize] = true;
        }
        flags
    }

    /// The distance within which [`Self::self_intersecting`] counts triangles as meeting, mm.
    fn meeting_eps(&self) -> f64 {
        1e-6 * (self.bbox().max - self.bbox().min).norm().max(1e-9)
    }

    /// [`Self::self_intersecting`]'s flag of each of `triangles` (mesh indices), in their order:
    /// the same answer per triangle, for a caller that needs only a few of a large mesh's.
    pub fn self_intersecting_among(&self, triangles: &[usize]) -> Vec<bool> {
        use rayon::prelude::*;
        let eps = self.meeting_eps();
        triangles.par_iter().map(|&t| self.face_normals[t].norm_squared() == 0.0 || self.meets_another(t, true, eps)).collect()
    }

    /// True when triangle `t` meets another triangle (see [`Self::self_intersecting`]); with
    /// `adjacent` false only triangles without a common corner are tested.
    fn meets_another(&self, t: usize, adjacent: bool, eps: f64) -> bool {
        let mut meets = false;
        self.for_each_met(t, adjacent, eps, false, |_| {
            meets = true;
            true
        });
        meets
    }

    /// Calls `met(u)` for each triangle `u` that triangle `t` meets (see
    /// [`Self::meets_another`]), only those numbered above `t` when `above`, until it returns true.
    fn for_each_met(&self, t: usize, adjacent: bool, eps: f64, above: bool, mut met: impl FnMut(usize) -> bool) {
        let tri = self.tri(t);
        let c = P3::from((tri[0].coords + tri[1].coords + tri[2].coords) / 3.0);
        let r = tri.iter().map(|p| (p - c).norm()).fold(0.0, f64::max);
        let me = SweptTriangle::new(tri, &V3::zeros());
        let ids = &self.corner_ids[t];
        let mut done = false;
        self.for_each_within(&c, r + eps, |u, _, _| {
            if done || u == t || (above && u < t) {
                return;
            }
            let other = &self.corner_ids[u];
            let mut shared = [0usize; 3];
            let mut nshared = 0;
            for k in 0..3 {
                if other.contains(&ids[k]) {
                    shared[nshared] = k;
                    nshared += 1;
                }
            }
            let shared = &shared[..nshared];
            let meets = match shared.len() {
                0 => me.touches_triangle(self.tri(u)),
                _ if !adjacent => false,
                1 => {
                    let k = shared[0];
                    let j = other.iter().position(|x| *x == ids[k]).unwrap_or(0);
                    let (a1, a2) = (tri[(k + 1) % 3], tri[(k + 2) % 3]);
                    let o = self.tri(u);
                    let (b1, b2) = (o[(j + 1) % 3], o[(j + 2) % 3]);
                    segment_touches_triangle(&a1, &a2, o) || segment_touches_triangle(&b1, &b2, tri)
                }
                2 => {
                    let k = (0..3).find(|k| !shared.contains(k)).unwrap_or(0);
                    let j = (0..3).find(|&j| !ids.contains(&other[j])).unwrap_or(0);
                    folded(&tri[(k + 1) % 3], &tri[(k + 2) % 3], &tri[k], &self.tri(u)[j])
                }
                _ => true,
            };
            if meets {
                done = met(u);
            }
        });
    }

    /// Number of triangles [`Self::with_robust_signs`] found unreliable for the sign.
    pub fn unreliable_count(&self) -> usize {
        self.unreliable.iter().filter(|&&x| x).count()
    }

    /// Winding number of the surface around `p` along one ray (signed crossings).
    /// Calls `hit(det, s)` for every triangle the ray `p + s dir` crosses with `s` in
    /// `(s_min, s_max)`: `det` is positive where the ray enters the triangle's back side.
    fn for_each_ray_hit(&self, p: &P3, dir: &V3, s_min: f64, s_max: f64, mut hit: impl FnMut(f64, f64) -> bool) {
        if self.nodes.is_empty() {
            return;
        }
        let inv = V3::new(1.0 / dir.x, 1.0 / dir.y, 1.0 / dir.z);
        let mut stack: Stack<u32> = Stack::new();
        stack.push(0);
        while let Some(ni) = stack.pop() {
            let node = &self.nodes[ni as usize];
            // Slab test of the ray p + s dir, s in [s_min, s_max].
            let (mut lo, mut hi) = (s_min.max(0.0), s_max);
            for k in 0..3 {
                let a = (node.bbox.min[k] - p[k]) * inv[k];
                let b = (node.bbox.max[k] - p[k]) * inv[k];
                lo = lo.max(a.min(b));
                hi = hi.min(a.max(b));
            }
            if lo > hi {
                continue;
            }
            if node.count > 0 {
                for s in node.start as usize..(node.start + node.count) as usize {
                    let [a, b, c] = self.tris[s];
                    let (e1, e2) = (b - a, c - a);
                    let h = dir.cross(&e2);
                    let det = e1.dot(&h);
                    if det.abs() < 1e-300 {
                        continue;
                    }
                    let f = 1.0 / det;
                    let s = p - a;
                    let u = f * s.dot(&h);
                    if !(0.0..1.0).contains(&u) {
                        continue;
                    }
                    let q = s.cross(&e1);
                    let v = f * dir.dot(&q);
                    if v < 0.0 || u + v >= 1.0 {
                        continue;
                    }
                    let along = f * e2.dot(&q);
                    if along > s_min && along < s_max && !hit(det, along) {
                        return;
                    }
                }
            } else {
                stack.push(node.start);
                stack.push(node.start + 1);
            }
        }
    }

    fn ray_winding(&self, p: &P3, dir: &V3) -> i32 {
        let mut w = 0;
        self.for_each_ray_hit(p, dir, 0.0, f64::INFINITY, |det, _| {
            w += if det > 0.0 { -1 } else { 1 };
            true
        });
        w
    }

    /// How far along the ray `p + s dir` (`s > 0`) it last crosses a triangle, if it crosses any.
    pub fn last_ray_hit(&self, p: &P3, dir: &V3) -> Option<f64> {
        let mut last: Option<f64> = None;
        self.for_each_ray_hit(p, dir, 0.0, f64::INFINITY, |_, s| {
            last = Some(last.map_or(s, |l| l.max(s)));
            true
        });
        last
    }

    /// True when the segment from `a` to `b`, less `end_gap` at each end, crosses a triangle.
    pub fn segment_hits(&self, a: &P3, b: &P3, end_gap: f64) -> bool {
        let d = b - a;
        let len = d.norm();
        if len <= 2.0 * end_gap {
            return false;
        }
        let mut any = false;
        self.for_each_ray_hit(a, &(d / len), end_gap, len - end_gap, |_, _| {
            any = true;
            false
        });
        any
    }

    /// Winding number of the (closed, outward-oriented) surface around `p`: the majority of three
    /// ray counts (1 inside a simple closed surface, 0 outside, 2 where two shells overlap).
    pub fn winding(&self, p: &P3) -> i32 {
        let w: Vec<i32> = RAYS.iter().map(|d| self.ray_winding(p, &V3::new(d[0], d[1], d[2]))).collect();
        if w[0] == w[1] || w[0] == w[2] {
            w[0]
        } else {
            w[1]
        }
    }

    /// True when `p`, whose nearest surface point is `n`, lies outside: the pseudo-normal sign,
    /// or a winding count where that sign is unreliable (see [`Self::with_robust_signs`]).
    pub fn is_outside(&self, p: &P3, n: &Nearest) -> bool {
        if self.unreliable.get(n.triangle).copied().unwrap_or(false) {
            self.winding(p) <= 0
        } else {
            self.pseudo_normal(n).dot(&(p - n.point)) >= 0.0
        }
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.tris.len()
    }

    /// True when the tree holds no triangle.
    pub fn is_empty(&self) -> bool {
        self.tris.is_empty()
    }

    /// Bounding box of all triangles.
    pub fn bbox(&self) -> Aabb {
        self.nodes.first().map(|n| n.bbox).unwrap_or_else(Aabb::empty)
    }

    /// The corners of triangle `t`.
    pub fn triangle(&self, t: usize) -> &[P3; 3] {
        self.tri(t)
    }

    /// The nearest surface point within `max_distance` of `p` (`None` when none is that close).
    pub fn nearest(&self, p: &P3, max_distance: f64) -> Option<Nearest> {
        self.nearest_hinted(p, max_distance, None)
    }

    /// [`Self::nearest`], starting from the distance to triangle `hint` (a mesh index, say the
    /// nearest triangle of a point close by), so the search skips every subtree farther than
    /// that: the same answer, found sooner when the hint is good. (Of triangles equally near,
    /// the last one the descent reaches is returned, as without a hint: the subtrees skipped
    /// hold none of them, and the hint is met again on the way.)
    pub fn nearest_hinted(&self, p: &P3, max_distance: f64, hint: Option<usize>) -> Option<Nearest> {
        if self.nodes.is_empty() {
            return None;
        }
        let mut best_d2 = max_distance * max_distance;
        let mut best: Option<Nearest> = None;
        if let Some(t) = hint.filter(|&t| t < self.slot.len()) {
            let (q, bary, feature) = closest_on_triangle(p, &self.tris[self.slot[t] as usize]);
            let dd = (q - p).norm_squared();
            if dd <= best_d2 {
                best_d2 = dd;
                best = Some(Nearest { point: q, triangle: t, bary, distance: 0.0, feature });
            }
        }
        let mut stack: Stack<(u32, f64)> = Stack::new();
        let root_d2 = box_dist2(&self.nodes[0].bbox, p);
        if root_d2 > best_d2 {
            return None;
        }
        stack.push((0, root_d2));
        while let Some((ni, d2)) = stack.pop() {
            if d2 > best_d2 {
                continue;
            }
            let node = &self.nodes[ni as usize];
            if node.count > 0 {
                for s in node.start as usize..(node.start + node.count) as usize {
                    let t = self.order[s];
                    let (q, bary, feature) = closest_on_triangle(p, &self.tris[s]);
                    let dd = (q - p).norm_squared();
                    if dd <= best_d2 {
                        best_d2 = dd;
                        best = Some(Nearest { point: q, triangle: t as usize, bary, distance: 0.0, feature });
                    }
                }
            } else {
                let (l, r) = (node.start, node.start + 1);
                let dl = box_dist2(&self.nodes[l as usize].bbox, p);
                let dr = box_dist2(&self.nodes[r as usize].bbox, p);
                // Push the farther child first so the nearer one is visited first.
                if dl < dr {
                    if dr <= best_d2 {
                        stack.push((r, dr));
                    }
                    if dl <= best_d2 {
                        stack.push((l, dl));
                    }
                } else {
                    if dl <= best_d2 {
                        stack.push((l, dl));
                    }
                    if dr <= best_d2 {
                        stack.push((r, dr));
                    }
                }
            }
        }
        best.map(|mut b| {
            b.distance = best_d2.sqrt();
            b
        })
    }

    /// Calls `f(triangle, closest point, squared distance)` for every triangle closer to `p`
    /// than `radius`.
    pub fn for_each_within(&self, p: &P3, radius: f64, mut f: impl FnMut(usize, &P3, f64)) {
        self.for_each_slot_within(p, radius, |s, q, dd| f(self.order[s] as usize, q, dd));
    }

    /// The mesh triangle at each position of the tree's leaf order (see
    /// [`Self::for_each_slot_within`]).
    pub fn leaf_order(&self) -> &[u32] {
        &self.order
    }

    /// [`Self::for_each_within`] naming each triangle by its position in the leaf order
    /// ([`Self::leaf_order`]) instead of its mesh index: data per triangle stored in that order
    /// is read in memory order, a leaf's triangles next to each other.
    pub fn for_each_slot_within(&self, p: &P3, radius: f64, f: impl FnMut(usize, &P3, f64)) {
        self.for_each_slot_within_where(p, radius, |_| true, f)
    }

    /// [`Self::for_each_slot_within`] over the slots `wanted` accepts only, asked before the
    /// closest point is computed (a cheap test, such as a plane's side, saves that work).
    pub fn for_each_slot_within_where(&self, p: &P3, radius: f64, wanted: impl Fn(usize) -> bool, mut f: impl FnMut(usize, &P3, f64)) {
        if self.nodes.is_empty() {
            return;
        }
        let r2 = radius * radius;
        let mut stack: Stack<u32> = Stack::new();
        stack.push(0);
        while let Some(ni) = stack.pop() {
            let node = &self.nodes[ni as usize];
            if box_dist2(&node.bbox, p) >= r2 {
                continue;
            }
            if node.count > 0 {
                for s in node.start as usize..(node.start + node.count) as usize {
                    if !wanted(s) {
                        continue;
                    }
                    let (q, _, _) = closest_on_triangle(p, &self.tris[s]);
                    let dd = (q - p).norm_squared();
                    if dd < r2 {
                        f(s, &q, dd);
                    }
                }
            } else {
                stack.push(node.start);
                stack.push(node.start + 1);
            }
        }
    }

    /// Unit normal of triangle `t` (zero for a degenerate one).
    pub fn face_normal(&self, t: usize) -> V3 {
        self.face_normals[t]
    }

    /// The pseudo-normal of the feature a nearest point lies on (not normalised).
    pub fn pseudo_normal(&self, n: &Nearest) -> V3 {
        match n.feature {
            Feature::Face => self.face_normals[n.triangle],
            Feature::Edge(k) => self.edge_normals[n.triangle][k as usize],
            Feature::Vertex(k) => self.vertex_normals[self.corner_ids[n.triangle][k as usize] as usize],
        }
    }

    /// Signed distance to the surface (negative inside), or `None` when farther than
    /// `max_distance` (then only `|d| > max_distance` is known).
    pub fn signed_distance(&self, p: &P3, max_distance: f64) -> Option<f64> {
        let n = self.nearest(p, max_distance)?;
        Some(if self.is_outside(p, &n) { n.distance } else { -n.distance })
    }

    /// True when `p` lies inside the closed surface (pseudo-normal sign of the nearest feature).
    pub fn contains(&self, p: &P3) -> bool {
        if !box_contains(&self.bbox(), p) {
            return false;
        }
        self.signed_distance(p, f64::INFINITY).is_some_and(|d| d < 0.0)
    }

    /// True when some triangle of the tree touches the triangle `tri` swept along `sweep`
    /// (the prism `tri + s * sweep`, `s` in [0, 1]; a zero sweep tests the triangle itself).
    pub fn hits_swept_triangle(&self, tri: &[P3; 3], sweep: &V3) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        let prism = SweptTriangle::new(tri, sweep);
        let mut stack: Stack<u32> = Stack::new();
        stack.push(0);
        while let Some(ni) = stack.pop() {
            let node = &self.nodes[ni as usize];
            if !prism.may_touch_box(&node.bbox) {
                continue;
            }
            if node.count > 0 {
                for tri in &self.tris[node.start as usize..(node.start + node.count) as usize] {
                    if prism.touches_triangle(tri) {
                        return true;
                    }
                }
            } else {
                stack.push(node.start);
                stack.push(node.start + 1);
            }
        }
        false
    }

    /// True when some triangle of the tree comes closer than `d` to the triangle `tri`
    /// (touching or crossing counts). Exact: two triangles that do not touch are closest
    /// between a corner of one and the other, or between an edge of each.
    pub fn triangle_within(&self, tri: &[P3; 3], d: f64) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        let mut lo = tri[0];
        let mut hi = tri[0];
        for c in &tri[1..] {
            lo = lo.inf(c);
            hi = hi.sup(c);
        }
        let (lo, hi) = (lo - V3::repeat(d), hi + V3::repeat(d));
        let mut stack: Stack<u32> = Stack::new();
        stack.push(0);
        while let Some(ni) = stack.pop() {
            let node = &self.nodes[ni as usize];
            if (0..3).any(|k| node.bbox.min[k] > hi[k] || node.bbox.max[k] < lo[k]) {
                continue;
            }
            if node.count > 0 {
                if self.tris[node.start as usize..(node.start + node.count) as usize].iter().any(|t| triangles_closer(tri, t, d)) {
                    return true;
                }
            } else {
                stack.push(node.start);
                stack.push(node.start + 1);
            }
        }
        false
    }
}

/// True when the triangles `a` and `b` touch or come closer than `d`: a corner of one closer
/// to the other, two edges closer to each other, or an edge touching the other triangle.
fn triangles_closer(a: &[P3; 3], b: &[P3; 3], d: f64) -> bool {
    let d2 = d * d;
    let corner_near = |p: &P3, t: &[P3; 3]| (closest_on_triangle(p, t).0 - p).norm_squared() < d2;
    if a.iter().any(|p| corner_near(p, b)) || b.iter().any(|p| corner_near(p, a)) {
        return true;
    }
    for i in 0..3 {
        for j in 0..3 {
            if segment_distance2(&a[i], &a[(i + 1) % 3], &b[j], &b[(j + 1) % 3]) < d2 {
                return true;
            }
        }
    }
    (0..3).any(|i| segment_touches_triangle(&a[i], &a[(i + 1) % 3], b) || segment_touches_triangle(&b[i], &b[(i + 1) % 3], a))
}

/// Squared distance between the segments `p1`-`q1` and `p2`-`q2` (closest parameters clamped
/// to the segments; a degenerate segment is its point).
fn segment_distance2(p1: &P3, q1: &P3, p2: &P3, q2: &P3) -> f64 {
    let (u, v, w) = (q1 - p1, q2 - p2, p1 - p2);
    let (uu, vv, uv, uw, vw) = (u.norm_squared(), v.norm_squared(), u.dot(&v), u.dot(&w), v.dot(&w));
    const TINY: f64 = 1e-30;
    let (s, t) = if uu <= TINY && vv <= TINY {
        (0.0, 0.0)
    } else if uu <= TINY {
        (0.0, (vw / vv).clamp(0.0, 1.0))
    } else if vv <= TINY {
        ((-uw / uu).clamp(0.0, 1.0), 0.0)
    } else {
        // Closest parameters of the two lines, s clamped first, then t and s again.
        let det = uu * vv - uv * uv;
        let s = if det > TINY * uu * vv { ((uv * vw - vv * uw) / det).clamp(0.0, 1.0) } else { 0.0 };
        let t = (uv * s + vw) / vv;
        if t < 0.0 {
            ((-uw / uu).clamp(0.0, 1.0), 0.0)
        } else if t > 1.0 {
            (((uv - uw) / uu).clamp(0.0, 1.0), 1.0)
        } else {
            (s, t)
        }
    };
    (w + u * s - v * t).norm_squared()
}

/// Opening angle (radians) at a common edge below which [`TriangleBvh::self_intersecting`]
/// counts two triangles as folded onto each other: exact folding up to the rounding of a few
/// ulps in the angle.
pub const FOLD_ANGLE: f64 = 1e-6;

/// True when the segment `a`-`b` touches triangle `t` (separating axes; touching counts, and a
/// segment lying in the triangle's plane is tested conservatively).
fn segment_touches_triangle(a: &P3, b: &P3, t: &[P3; 3]) -> bool {
    SweptTriangle::new(&[*a; 3], &(b - a)).touches_triangle(t)
}

/// True when the triangles (`p`, `q`, `c`) and (`q`, `p`, `d`) on the common edge `p`-`q` lie
/// folded onto each other: `c` and `d` on the same side of the edge, the half-planes at an
/// angle below [`FOLD_ANGLE`] (a degenerate side counts as folded).
fn folded(p: &P3, q: &P3, c: &P3, d: &P3) -> bool {
    let Some(e) = (q - p).try_normalize(0.0) else {
        return true;
    };
    let perp = |x: &P3| {
        let v = x - p;
        v - e * v.dot(&e)
    };
    let (u, v) = (perp(c), perp(d));
    let (lu, lv) = (u.norm(), v.norm());
    if !(lu > 0.0 && lv > 0.0) {
        return true;
    }
    u.dot(&v) / (lu * lv) > FOLD_ANGLE.cos()
}

/// Squared distance from `p` to a box (0 inside).
fn box_dist2(b: &Aabb, p: &P3) -> f64 {
    let mut d = 0.0;
    for k in 0..3 {
        let v = if p[k] < b.min[k] {
            b.min[k] - p[k]
        } else if p[k] > b.max[k] {
            p[k] - b.max[k]
        } else {
            0.0
        };
        d += v * v;
    }
    d
}

fn box_contains(b: &Aabb, p: &P3) -> bool {
    (0..3).all(|k| p[k] >= b.min[k] && p[k] <= b.max[k])
}

/// The closest point of triangle `t` to `p`, its barycentric coordinates and feature
/// (region classification after Ericson, "Real-Time Collision Detection", 5.1.5).
#[inline]
pub fn closest_on_triangle(p: &P3, t: &[P3; 3]) -> (P3, [f64; 3], Feature) {
    let (a, b, c) = (t[0], t[1], t[2]);
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, [1.0, 0.0, 0.0], Feature::Vertex(0));
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, [0.0, 1.0, 0.0], Feature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, [1.0 - v, v, 0.0], Feature::Edge(0));
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, [0.0, 0.0, 1.0], Feature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, [1.0 - w, 0.0, w], Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, [0.0, 1.0 - w, w], Feature::Edge(1));
    }
    let denom = va + vb + vc;
    if denom.abs() < 1e-300 {
        // Degenerate triangle: fall back to its first corner.
        return (a, [1.0, 0.0, 0.0], Feature::Vertex(0));
    }
    let v = vb / denom;
    let w = vc / denom;
    (a + ab * v + ac * w, [1.0 - v - w, v, w], Feature::Face)
}

/// A triangle swept along a vector: the convex prism the separating-axis tests use.
struct SweptTriangle {
    pts: [P3; 6],
    npts: usize,
    /// Candidate separating axes of the prism alone (`naxes` of them).
    axes: [V3; 8],
    naxes: usize,
    edges: [V3; 4],
    nedges: usize,
    bbox: Aabb,
}

impl SweptTriangle {
    fn new(t: &[P3; 3], sweep: &V3) -> Self {
        let swept = sweep.norm_squared() > 0.0;
        let mut pts = [t[0]; 6];
        pts[..3].copy_from_slice(t);
        let npts = if swept {
            for k in 0..3 {
                pts[3 + k] = t[k] + sweep;
            }
            6
        } else {
            3
        };
        let e = [t[1] - t[0], t[2] - t[1], t[0] - t[2]];
        let n = e[0].cross(&e[1]);
        let mut edges = [e[0], e[1], e[2], *sweep];
        let nedges = if swept { 4 } else { 3 };
        let mut axes = [n; 8];
        let mut naxes = 1;
        let mut add = |a: V3| {
            axes[naxes] = a;
            naxes += 1;
        };
        for k in 0..3 {
            add(n.cross(&e[k]));
            if swept {
                add(e[k].cross(sweep));
            }
        }
        if swept {
            add(n.cross(sweep));
        }
        let mut bbox = Aabb::empty();
        for p in &pts[..npts] {
            bbox.grow(p);
        }
        edges[3] = *sweep;
        SweptTriangle { pts, npts, axes, naxes, edges, nedges, bbox }
    }

    fn interval(&self, axis: &V3) -> (f64, f64) {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for p in &self.pts[..self.npts] {
            let d = axis.dot(&p.coords);
            lo = lo.min(d);
            hi = hi.max(d);
        }
        (lo, hi)
    }

    /// Conservative: false only when a separating axis (box faces or prism faces) exists.
    fn may_touch_box(&self, b: &Aabb) -> bool {
        if !(0..3).all(|k| self.bbox.min[k] <= b.max[k] && b.min[k] <= self.bbox.max[k]) {
            return false;
        }
        let c = b.center().coords;
        let h = (b.max - b.min) * 0.5;
        for axis in &self.axes[..self.naxes] {
            if axis.norm_squared() < 1e-300 {
                continue;
            }
            let (lo, hi) = self.interval(axis);
            let mid = axis.dot(&c);
            let r = h.x * axis.x.abs() + h.y * axis.y.abs() + h.z * axis.z.abs();
            if hi < mid - r || lo > mid + r {
                return false;
            }
        }
        true
    }

    /// Exact (up to degenerate coplanar configurations) separating-axis test against a triangle.
    fn touches_triangle(&self, t: &[P3; 3]) -> bool {
        let mut tb = Aabb::empty();
        for p in t {
            tb.grow(p);
        }
        if !(0..3).all(|k| self.bbox.min[k] <= tb.max[k] && tb.min[k] <= self.bbox.max[k]) {
            return false;
        }
        let e = [t[1] - t[0], t[2] - t[1], t[0] - t[2]];
        let n = e[0].cross(&e[1]);
        let separated = |axis: &V3| -> bool {
            let len2 = axis.norm_squared();
            if len2 < 1e-300 {
                return false;
            }
            let (lo, hi) = self.interval(axis);
            let d = [axis.dot(&t[0].coords), axis.dot(&t[1].coords), axis.dot(&t[2].coords)];
            let tlo = d[0].min(d[1]).min(d[2]);
            let thi = d[0].max(d[1]).max(d[2]);
            // A tiny relative margin so that exact touching counts as contact.
            let eps = 1e-12 * (lo.abs() + hi.abs() + tlo.abs() + thi.abs() + 1.0);
            hi < tlo - eps || thi < lo - eps
        };
        if self.axes[..self.naxes].iter().any(&separated) {
            return false;
        }
        if separated(&n) {
            return false;
        }
        for k in 0..3 {
            if separated(&n.cross(&e[k])) {
                return false;
            }
            for j in 0..self.nedges {
                if separated(&e[k].cross(&self.edges[j])) {
                    return false;
                }
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn octahedron() -> Mesh {
        let v = vec![
            P3::new(1.0, 0.0, 0.0),
            P3::new(-1.0, 0.0, 0.0),
            P3::new(0.0, 1.0, 0.0),
            P3::new(0.0, -1.0, 0.0),
            P3::new(0.0, 0.0, 1.0),
            P3::new(0.0, 0.0, -1.0),
        ];
        let t = vec![[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]];
        Mesh::new(v, t)
    }

    /// A unit cube whose top face is a fan around a point beyond its edge (x = 1.5): the fan's
    /// triangle over x in [1, 1.5] is flipped (facing down) and folded onto its two neighbours.
    fn cube_with_a_folded_top() -> Mesh {
        let v = vec![
            P3::new(0.0, 0.0, 0.0),
            P3::new(1.0, 0.0, 0.0),
            P3::new(1.0, 1.0, 0.0),
            P3::new(0.0, 1.0, 0.0),
            P3::new(0.0, 0.0, 1.0),
            P3::new(1.0, 0.0, 1.0),
            P3::new(1.0, 1.0, 1.0),
            P3::new(0.0, 1.0, 1.0),
            P3::new(1.5, 0.5, 1.0),
        ];
        let t = vec![
            [0, 2, 1],
            [0, 3, 2],
            [0, 1, 5],
            [0, 5, 4],
            [1, 2, 6],
            [1, 6, 5],
            [2, 3, 7],
            [2, 7, 6],
            [3, 0, 4],
            [3, 4, 7],
            [4, 5, 8],
            [5, 6, 8],
            [6, 7, 8],
            [7, 4, 8],
        ];
        Mesh::new(v, t)
    }

    /// Beside the cube, just under its folded fan (covered there twice, once facing up and once
    /// facing down), the nearest face may be the upward one, whose pseudo-normal calls the point
    /// inside; the robust tree sees the fold and counts windings there instead.
    #[test]
    fn a_fold_makes_the_sign_a_winding_count() {
        let m = cube_with_a_folded_top();
        let beside = P3::new(1.2, 0.5, 0.95);
        let plain = TriangleBvh::new(&m);
        assert!(plain.signed_distance(&beside, 10.0).unwrap() < 0.0, "the fixture must fool the pseudo-normal");
        let robust = TriangleBvh::with_robust_signs(&m);
        assert!(robust.unreliable_count() > 0);
        let d = robust.signed_distance(&beside, 10.0).unwrap();
        assert!((d - 0.05).abs() < 1e-12, "{d}");
        assert!(robust.contains(&P3::new(0.5, 0.5, 0.5)));
        assert!(!robust.contains(&P3::new(0.5, 0.5, 1.2)));
    }

    #[test]
    fn segments_hit_the_surface_they_cross_and_not_their_trimmed_ends() {
        let b = TriangleBvh::new(&octahedron());
        // Through the centre: crosses two faces.
        assert!(b.segment_hits(&P3::new(-2.0, 0.1, 0.2), &P3::new(2.0, 0.1, 0.2), 0.0));
        // Wholly outside.
        assert!(!b.segment_hits(&P3::new(2.0, 2.0, 2.0), &P3::new(3.0, 2.0, 2.0), 0.0));
        // From inside to a point just past the face x+y+z=1: only the last 0.1 crosses it.
        let (a, e) = (P3::new(0.1, 0.1, 0.1), P3::new(0.5, 0.4, 0.3));
        assert!(b.segment_hits(&a, &e, 0.0));
        assert!(!b.segment_hits(&a, &e, 0.15));
    }

    #[test]
    fn signed_distance_is_negative_inside_and_exact_outside() {
        let m = octahedron();
        assert!(m.volume() > 0.0);
        let b = TriangleBvh::new(&m);
        assert!(b.contains(&P3::new(0.1, 0.1, 0.1)));
        assert!(!b.contains(&P3::new(0.6, 0.6, 0.6)));
        // Outside a face: distance along the face normal (1,1,1)/sqrt3, face plane x+y+z=1.
        let d = b.signed_distance(&P3::new(1.0, 1.0, 1.0), 10.0).unwrap();
        assert!((d - 2.0 / 3f64.sqrt()).abs() < 1e-12, "{d}");
        // Beyond a corner: distance to the corner, positive (vertex pseudo-normal).
        let d = b.signed_distance(&P3::new(3.0, 0.0, 0.0), 10.0).unwrap();
        assert!((d - 2.0).abs() < 1e-12);
        // Inside, nearest to the centre: -1/sqrt3.
        let d = b.signed_distance(&P3::origin(), 10.0).unwrap();
        assert!((d + 1.0 / 3f64.sqrt()).abs() < 1e-12);
        assert!(b.nearest(&P3::new(5.0, 0.0, 0.0), 1.0).is_none());
    }

    #[test]
    fn swept_triangle_hits_only_what_lies_on_its_path() {
        let m = octahedron();
        let b = TriangleBvh::new(&m);
        let tri = [P3::new(-0.1, -0.1, 3.0), P3::new(0.1, -0.1, 3.0), P3::new(0.0, 0.1, 3.0)];
        assert!(!b.hits_swept_triangle(&tri, &V3::zeros()));
        assert!(!b.hits_swept_triangle(&tri, &V3::new(0.0, 0.0, 1.9)));
        assert!(b.hits_swept_triangle(&tri, &V3::new(0.0, 0.0, -2.1)));
        // Swept sideways past the top corner: misses.
        assert!(!b.hits_swept_triangle(&tri, &V3::new(5.0, 0.0, 0.0)));
        // A triangle piercing a face.
        let pierce = [P3::new(0.3, 0.3, 0.0), P3::new(0.3, 0.3, 1.0), P3::new(0.35, 0.3, 1.0)];
        assert!(b.hits_swept_triangle(&pierce, &V3::zeros()));
    }

    #[test]
    fn a_triangle_is_within_a_distance_exactly_where_its_nearest_point_is() {
        let square = Mesh::new(
            vec![P3::new(0.0, 0.0, 0.0), P3::new(10.0, 0.0, 0.0), P3::new(10.0, 10.0, 0.0), P3::new(0.0, 10.0, 0.0)],
            vec![[0, 1, 2], [0, 2, 3]],
        );
        let b = TriangleBvh::new(&square);
        // Parallel, 0.3 above the middle of the face: only the face is near (corner to face).
        let above = [P3::new(4.0, 4.0, 0.3), P3::new(6.0, 4.0, 0.3), P3::new(5.0, 6.0, 0.3)];
        assert!(b.triangle_within(&above, 0.31) && !b.triangle_within(&above, 0.29));
        // Big and crossing the face through its middle, every corner and edge-to-edge pair far
        // away: caught by the edge that pierces it.
        let pierce = [P3::new(5.0, 5.0, -20.0), P3::new(5.0, -30.0, 20.0), P3::new(5.0, 40.0, 20.0)];
        assert!(b.triangle_within(&pierce, 1e-9) && b.triangle_within(&pierce, 0.0));
        // An edge along the square's edge x = 10, 0.2 beyond it in x and 0.25 up (parallel edges);
        // the triangle's corners and the square's corners are all farther than 1.
        let skew = [P3::new(10.2, -5.0, 0.25), P3::new(10.2, 15.0, 0.25), P3::new(30.0, 5.0, 20.0)];
        let gap = (0.2f64 * 0.2 + 0.25 * 0.25).sqrt();
        assert!(b.triangle_within(&skew, gap + 1e-9) && !b.triangle_within(&skew, gap - 1e-9));
        assert!((segment_distance2(&skew[0], &skew[1], &square.vertices[1], &square.vertices[2]) - gap * gap).abs() < 1e-12);
        // Degenerate and parallel segments.
        let (o, x) = (P3::new(0.0, 0.0, 0.0), P3::new(1.0, 0.0, 0.0));
        assert!((segment_distance2(&o, &o, &P3::new(0.0, 2.0, 0.0), &P3::new(0.0, 2.0, 0.0)) - 4.0).abs() < 1e-12);
        assert!((segment_distance2(&o, &x, &P3::new(3.0, 1.0, 0.0), &P3::new(5.0, 1.0, 0.0)) - 5.0).abs() < 1e-12);
    }

    #[test]
    fn triangles_named_by_leaf_position_are_the_same_triangles_at_the_same_points() {
        // A bumpy sheet of 800 triangles, so the tree has many leaves in an order of its own.
        let n = 20;
        let vertices: Vec<P3> = (0..=n).flat_map(|i| (0..=n).map(move |j| P3::new(i as f64, j as f64, (0.7 * i as f64).sin() + (0.3 * j as f64).cos()))).collect();
        let id = |i: usize, j: usize| (i * (n + 1) + j) as u32;
        let triangles: Vec<[u32; 3]> = (0..n).flat_map(|i| (0..n).flat_map(move |j| [[id(i, j), id(i + 1, j), id(i + 1, j + 1)], [id(i, j), id(i + 1, j + 1), id(i, j + 1)]])).collect();
        let b = TriangleBvh::new(&Mesh::new(vertices, triangles));
        let order = b.leaf_order();
        assert_eq!(order.len(), 2 * n * n);
        assert!(order.iter().enumerate().any(|(s, &t)| s != t as usize), "the leaf order is not the mesh order");
        for p in [P3::new(3.3, 7.1, 2.0), P3::new(10.0, 10.0, -1.0), P3::new(-2.0, 5.0, 0.0)] {
            let mut by_index = Vec::new();
            b.for_each_within(&p, 2.5, |t, q, d2| by_index.push((t, *q, d2)));
            let mut by_slot = Vec::new();
            b.for_each_slot_within(&p, 2.5, |s, q, d2| by_slot.push((order[s] as usize, *q, d2)));
            assert!(!by_index.is_empty());
            assert_eq!(by_index, by_slot);
        }
    }

    /// The folded cube with an octahedron pushed up through its floor: crossings, a fold, and
    /// points equally near two or more triangles (edges, corners, the fold's twin faces).
    fn crossing_meshes() -> Mesh {
        let mut m = cube_with_a_folded_top();
        let shift = nalgebra::Matrix4::new_translation(&V3::new(0.5, 0.5, -0.7));
        m.append(&octahedron().transformed(&shift));
        m
    }

    #[test]
    fn a_hint_changes_how_soon_the_nearest_triangle_is_found_not_which() {
        // As built, and turned and moved off the axes, where a point's distance to a box and to
        // the triangle in it are rounded differently.
        let turn = nalgebra::Rotation3::from_euler_angles(0.3, -1.1, 2.2).to_homogeneous();
        let placed = nalgebra::Matrix4::new_translation(&V3::new(123.4, -56.7, 89.01)) * turn;
        for (m, place) in [(crossing_meshes(), nalgebra::Matrix4::identity()), (crossing_meshes().transformed(&placed), placed)] {
            hints_never_change_the_answer(&m, &place);
        }
    }

    fn hints_never_change_the_answer(m: &Mesh, place: &nalgebra::Matrix4<f64>) {
        let tree = TriangleBvh::new(m);
        let mut ties = 0;
        for i in 0..9 {
            for j in 0..9 {
                for k in 0..9 {
                    // On a grid of quarter steps, so many points are equally near several faces.
                    let p = P3::new(-0.5 + 0.25 * i as f64, -0.5 + 0.25 * j as f64, -0.5 + 0.25 * k as f64);
                    let p = place.transform_point(&p);
                    let plain = tree.nearest(&p, 1.5);
                    let close = (0..m.triangles.len()).filter(|&t| plain.as_ref().is_some_and(|n| {
                        let (q, _, _) = closest_on_triangle(&p, tree.tri(t));
                        (q - p).norm() == n.distance
                    }));
                    ties += usize::from(close.count() > 1);
                    for hint in (0..m.triangles.len()).map(Some).chain([None, Some(m.triangles.len() + 5)]) {
                        let hinted = tree.nearest_hinted(&p, 1.5, hint);
                        match (&plain, &hinted) {
                            (None, None) => {}
                            (Some(a), Some(b)) => {
                                assert_eq!((a.triangle, a.point, a.distance, a.bary), (b.triangle, b.point, b.distance, b.bary), "at {p:?} with hint {hint:?}");
                            }
                            _ => panic!("at {p:?} with hint {hint:?}: {plain:?} vs {hinted:?}"),
                        }
                    }
                }
            }
        }
        assert!(ties > 50, "only {ties} points with ties: the fixture tests too little");
    }

    #[test]
    fn each_triangle_s_crossing_flag_is_the_same_asked_alone_or_with_all() {
        let m = crossing_meshes();
        let tree = TriangleBvh::new(&m);
        let all = tree.self_intersecting();
        assert!(all.iter().any(|&x| x) && !all.iter().all(|&x| x), "{all:?}");
        let each: Vec<usize> = (0..m.triangles.len()).rev().collect();
        let alone: Vec<bool> = tree.self_intersecting_among(&each).into_iter().rev().collect();
        assert_eq!(all, alone);
        // The fold alone is found too, without the octahedron.
        let folded = TriangleBvh::new(&cube_with_a_folded_top()).self_intersecting();
        assert!(folded.iter().any(|&x| x));
    }
}
