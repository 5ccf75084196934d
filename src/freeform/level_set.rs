//! Narrow-band sampling of a level set on a body-centred cubic lattice: the field is
//! evaluated only at the lattice points inside the solid (`field > 0`) and at their
//! neighbours, never over a whole box.
//!
//! ```text
//!   seeds ──> lattice points with field > 0 ──flood──> every inside point + its 14 neighbours
//!     ├─> Band::sample: manifold's mesher reads the values back (what thickening uses)
//!     └─> mesh_level_set: one vertex per sign-changing edge (root-found), 1-2 triangles per
//!         tetrahedron the surface crosses (a mesher of our own, complete but not used yet)
//! ```
//!
//! The lattice is the one manifold's level set samples: with `h` the spacing, its points are
//! `origin + h/2 * (a, b, c)` with `a, b, c` all even (cell corners) or all odd (cell centres).
//! Each point has 14 neighbours: the 8 of the other kind at `(±1, ±1, ±1)` and the 6 of its own
//! kind at two steps along an axis; these are exactly the edges of the lattice's tetrahedra
//! (four round every axis edge between two corners, each with the two corners and two
//! consecutive cell centres of the ring round that edge).
//!
//! A marching-tetrahedra mesher only places vertices on edges with an inside end, and reads
//! only the two ends' values there; everywhere else only the sign matters. So once the flood
//! has evaluated every inside point and its neighbours, the rest of the lattice can answer a
//! constant outside value and the mesh comes out the same ([`Band::sample`]; test
//! `manifolds_mesher_reading_the_band_builds_what_it_builds_from_the_whole_field`).
//!
//! The flood starts from seed points the caller knows to lie in the solid (each is replaced by
//! its nearest corner and cell centre) and spreads through inside points only, so a connected
//! piece of the solid with no seed is not found. Thickening seeds the middle of the layer over
//! every corner and centre of every shell triangle; on the mug job the pieces left out were 48
//! lattice points in all, each next to a shell's surface.
//!
//! The work is proportional to the solid's volume in cells, where sampling its box costs the
//! whole box. Each wave of the flood is evaluated in parallel; the result does not depend on
//! the number of threads.
//!
//! [`mesh_level_set`] meshes the band itself (closed and manifold by construction: every
//! surface edge lies in a face shared by two tetrahedra). Measured on the mug job it gave
//! 1.5-2.3 times manifold's triangles (manifold moves lattice points near the surface onto it
//! and merges their vertices), and the decimation after it took five times as long, so
//! thickening keeps manifold's mesher and uses the band only to sample.

use crate::hashing::IntegerMap;
use crate::mesh::{Aabb, Mesh};
use nalgebra::{Point3, Vector3};
use rayon::prelude::*;

/// A lattice point, in half spacings from the origin.
type Index = [i32; 3];

/// The 14 neighbours of a lattice point: 8 of the other kind, 6 of its own.
const NEIGHBOURS: [Index; 14] = [
    [1, 1, 1],
    [1, 1, -1],
    [1, -1, 1],
    [1, -1, -1],
    [-1, 1, 1],
    [-1, 1, -1],
    [-1, -1, 1],
    [-1, -1, -1],
    [2, 0, 0],
    [-2, 0, 0],
    [0, 2, 0],
    [0, -2, 0],
    [0, 0, 2],
    [0, 0, -2],
];

/// Bits per axis of a packed [`Index`] (relative to the box's low corner).
const KEY_BITS: u32 = 21;

/// Where the field is sampled: the lattice of `spacing` through `origin`, clipped to `bounds`
/// (points outside count as outside the solid, so a solid reaching a face of the box is cut
/// flat there, as manifold's level set cuts it).
#[derive(Clone, Copy, Debug)]
pub struct Lattice {
    /// A lattice corner, mm.
    pub origin: Point3<f64>,
    /// Distance between neighbouring corners, mm.
    pub spacing: f64,
    /// The box sampled, mm.
    pub bounds: Aabb,
}

/// A meshed level set and what meshing it took.
#[derive(Debug, Default)]
pub struct LevelSetMesh {
    /// The closed surface of the solid `field > 0`, outward-oriented (mm).
    pub mesh: Mesh,
    /// Which faces of the box (-x, -y, -z, +x, +y, +z) the solid reached and was cut on.
    pub box_faces_reached: [bool; 6],
    /// Field evaluations at lattice points.
    pub lattice_evaluations: usize,
    /// Field evaluations on edges, finding where the surface crosses them.
    pub edge_evaluations: usize,
    /// Lattice points inside the solid.
    pub inside_points: usize,
}

/// Why a level set could not be meshed.
#[derive(Debug, thiserror::Error)]
pub enum LevelSetError {
    /// The spacing or the box is not usable.
    #[error("level set: {0}")]
    BadLattice(String),
}

/// The lattice clipped to its box, in half spacings.
struct Grid {
    origin: Point3<f64>,
    half: f64,
    lo: Index,
    hi: Index,
}

impl Grid {
    fn new(lattice: &Lattice) -> Result<Grid, LevelSetError> {
        let h = lattice.spacing;
        let b = &lattice.bounds;
        if !(h.is_finite() && h > 0.0) {
            return Err(LevelSetError::BadLattice(format!("spacing {h} mm must be positive")));
        }
        if b.is_empty() || !(0..3).all(|k| b.min[k].is_finite() && b.max[k].is_finite()) {
            return Err(LevelSetError::BadLattice(format!("box {b:?} is empty or not finite")));
        }
        let half = 0.5 * h;
        let rel = |x: f64, k: usize| (x - lattice.origin[k]) / half;
        let lo = [0, 1, 2].map(|k| rel(b.min[k], k).ceil());
        let hi = [0, 1, 2].map(|k| rel(b.max[k], k).floor());
        let limit = f64::from(1u32 << (KEY_BITS - 1)) - 4.0;
        if (0..3).any(|k| lo[k].abs() > limit || hi[k].abs() > limit || hi[k] - lo[k] > 2.0 * limit) {
            return Err(LevelSetError::BadLattice(format!("box {b:?} spans too many {h} mm cells")));
        }
        if (0..3).any(|k| hi[k] < lo[k]) {
            return Err(LevelSetError::BadLattice(format!("box {b:?} holds no lattice point")));
        }
        Ok(Grid { origin: lattice.origin, half, lo: lo.map(|x| x as i32), hi: hi.map(|x| x as i32) })
    }

    fn inside(&self, i: &Index) -> bool {
        (0..3).all(|k| self.lo[k] <= i[k] && i[k] <= self.hi[k])
    }

    /// A point in the box (or one step beyond it) packed into one word.
    fn key(&self, i: &Index) -> u64 {
        let part = |k: usize| (i[k] - self.lo[k] + 2) as u64;
        part(0) << (2 * KEY_BITS) | part(1) << KEY_BITS | part(2)
    }

    fn position(&self, i: &Index) -> Point3<f64> {
        self.origin + Vector3::new(i[0] as f64, i[1] as f64, i[2] as f64) * self.half
    }

    /// The corner and the cell centre nearest to `p`.
    fn nearest(&self, p: &Point3<f64>) -> [Index; 2] {
        let rel = (p - self.origin) / self.half;
        let corner = [0, 1, 2].map(|k| 2 * (0.5 * rel[k]).round() as i32);
        let centre = [0, 1, 2].map(|k| 2 * (0.5 * (rel[k] - 1.0)).round() as i32 + 1);
        [corner, centre]
    }
}

fn add(a: &Index, b: &Index) -> Index {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub(a: &Index, b: &Index) -> [i64; 3] {
    [0, 1, 2].map(|k| i64::from(a[k]) - i64::from(b[k]))
}

fn det(a: [i64; 3], b: [i64; 3], c: [i64; 3]) -> i64 {
    a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0])
}

/// The field's value, non-finite values counting as far outside.
fn value(field: &(dyn Fn(&Point3<f64>) -> f64 + Sync), p: &Point3<f64>) -> f64 {
    let v = field(p);
    if v.is_finite() {
        v
    } else {
        -1e30
    }
}

/// The lattice points a flood from seeds evaluated (see the module docs): every point inside
/// the solid that a seed reaches and every neighbour of one, with the field's value there.
pub struct Band {
    grid: Grid,
    values: IntegerMap<u64, f64>,
    /// The inside points, in the order found.
    inside: Vec<Index>,
    /// Which faces of the box (-x, -y, -z, +x, +y, +z) an inside point's neighbour lay beyond.
    pub box_faces_reached: [bool; 6],
    /// Field evaluations at lattice points.
    pub lattice_evaluations: usize,
}

/// What a [`Band`] knows of a point (see [`Band::sample`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sample {
    /// A lattice point the flood evaluated, and the field there.
    Known(f64),
    /// A lattice point the flood did not reach: outside the solid, and no neighbour of it
    /// inside (or in a piece of the solid with no seed).
    Away,
    /// Not a lattice point.
    OffLattice,
}

impl Band {
    /// Floods the solid `field > 0` on `lattice` from `seeds`: each seed's nearest corner and
    /// cell centre, then every neighbour of every inside point in the box (neighbours beyond the
    /// box are evaluated but count as outside), wave by wave, each wave evaluated in parallel.
    pub fn flood(field: &(dyn Fn(&Point3<f64>) -> f64 + Sync), lattice: &Lattice, seeds: &[Point3<f64>]) -> Result<Band, LevelSetError> {
        let grid = Grid::new(lattice)?;
        let mut band = Band { values: IntegerMap::default(), inside: Vec::new(), box_faces_reached: [false; 6], lattice_evaluations: 0, grid };
        let grid = &band.grid;
        let mut wave: Vec<Index> = seeds.iter().flat_map(|p| grid.nearest(p)).filter(|i| grid.inside(i)).collect();
        wave.sort_unstable();
        wave.dedup();
        while !wave.is_empty() {
            let found: Vec<f64> = wave.par_iter().map(|i| value(field, &grid.position(i))).collect();
            band.lattice_evaluations += wave.len();
            let mut next: Vec<Index> = Vec::new();
            for (i, v) in wave.iter().zip(found) {
                band.values.insert(grid.key(i), v);
                if v > 0.0 && grid.inside(i) {
                    band.inside.push(*i);
                    for d in &NEIGHBOURS {
                        let n = add(i, d);
                        if !grid.inside(&n) {
                            for k in 0..3 {
                                band.box_faces_reached[k] |= n[k] < grid.lo[k];
                                band.box_faces_reached[k + 3] |= n[k] > grid.hi[k];
                            }
                        }
                        if !band.values.contains_key(&grid.key(&n)) {
                            next.push(n);
                        }
                    }
                }
            }
            next.sort_unstable();
            next.dedup();
            wave = next;
        }
        Ok(band)
    }

    /// The box round the inside points, `None` when there are none.
    pub fn inside_bounds(&self) -> Option<Aabb> {
        let mut b = Aabb::empty();
        self.inside.iter().for_each(|i| b.grow(&self.grid.position(i)));
        (!b.is_empty()).then_some(b)
    }

    /// Lattice points inside the solid.
    pub fn inside_points(&self) -> usize {
        self.inside.len()
    }

    /// What the flood found at `p` (a lattice point when within 1e-9 half spacings of one).
    pub fn sample(&self, p: &Point3<f64>) -> Sample {
        let mut i = [0i32; 3];
        for k in 0..3 {
            let r = (p[k] - self.grid.origin[k]) / self.grid.half;
            let round = r.round();
            if (r - round).abs() > 1e-9 || !(round.abs() < f64::from(1u32 << (KEY_BITS - 1))) {
                return Sample::OffLattice;
            }
            i[k] = round as i32;
        }
        if i[1].rem_euclid(2) != i[0].rem_euclid(2) || i[2].rem_euclid(2) != i[0].rem_euclid(2) {
            return Sample::OffLattice;
        }
        if (0..3).any(|k| i[k] < self.grid.lo[k] - 2 || i[k] > self.grid.hi[k] + 2) {
            return Sample::Away;
        }
        self.values.get(&self.grid.key(&i)).map_or(Sample::Away, |&v| Sample::Known(v))
    }
}

/// Meshes the solid where `field > 0` on `lattice`, flooding from `seeds` (see the module
/// docs), with every vertex within `tolerance` mm of the surface along its lattice edge
/// (root finding; a non-positive tolerance interpolates linearly between the edge's ends).
pub fn mesh_level_set(
    field: &(dyn Fn(&Point3<f64>) -> f64 + Sync),
    lattice: &Lattice,
    seeds: &[Point3<f64>],
    tolerance: f64,
) -> Result<LevelSetMesh, LevelSetError> {
    let band = Band::flood(field, lattice, seeds)?;
    let (grid, values, inside) = (&band.grid, &band.values, &band.inside);
    let mut out = LevelSetMesh { box_faces_reached: band.box_faces_reached, lattice_evaluations: band.lattice_evaluations, ..Default::default() };
    out.inside_points = inside.len();
    let is_inside = |i: &Index| grid.inside(i) && values.get(&grid.key(i)).is_some_and(|&v| v > 0.0);

    // One vertex per edge from an inside point to an outside one.
    let mut crossings: Vec<(Index, Index)> = Vec::new();
    for i in inside {
        for d in &NEIGHBOURS {
            let n = add(i, d);
            if !is_inside(&n) {
                crossings.push((*i, n));
            }
        }
    }
    let located: Vec<(Point3<f64>, usize)> = crossings
        .par_iter()
        .map(|(a, b)| {
            let (pa, pb) = (grid.position(a), grid.position(b));
            let fa = values[&grid.key(a)];
            match grid.inside(b).then(|| values[&grid.key(b)]) {
                Some(fb) => find_surface(field, pa, fa, pb, fb, tolerance),
                // Beyond the box: the surface is closed on the box's face.
                None => {
                    let s = (0..3)
                        .filter(|&k| b[k] < grid.lo[k] || b[k] > grid.hi[k])
                        .map(|k| {
                            let face = if b[k] < grid.lo[k] { lattice.bounds.min[k] } else { lattice.bounds.max[k] };
                            (face - pa[k]) / (pb[k] - pa[k])
                        })
                        .fold(1.0, f64::min);
                    (pa + (pb - pa) * s.clamp(EDGE_END, 1.0 - EDGE_END), 0)
                }
            }
        })
        .collect();
    out.edge_evaluations = located.iter().map(|l| l.1).sum();
    let mut vertex_of: IntegerMap<(u64, u64), u32> = IntegerMap::default();
    vertex_of.reserve(crossings.len());
    for (v, (a, b)) in crossings.iter().enumerate() {
        vertex_of.insert((grid.key(a), grid.key(b)), v as u32);
    }
    out.mesh.vertices = located.into_iter().map(|l| l.0).collect();

    // The corner-to-corner edges (by low end and axis) whose tetrahedra have an inside
    // corner: every inside point with an outside neighbour names those its tetrahedra hang on.
    let mut edges: Vec<(Index, usize)> = Vec::new();
    let mut last: Option<Index> = None;
    for (a, _) in &crossings {
        if last == Some(*a) {
            continue;
        }
        last = Some(*a);
        for k in 0..3 {
            if a[0].rem_euclid(2) == 0 {
                let mut below = *a;
                below[k] -= 2;
                edges.push((*a, k));
                edges.push((below, k));
            } else {
                // A cell centre lies in the rings of the twelve edges whose low end is one
                // diagonal step from it, with the step along the edge negative.
                for s in [[-1, -1], [-1, 1], [1, -1], [1, 1]] {
                    let (i, j) = ((k + 1) % 3, (k + 2) % 3);
                    let mut low = *a;
                    low[k] -= 1;
                    low[i] += s[0];
                    low[j] += s[1];
                    edges.push((low, k));
                }
            }
        }
    }
    edges.sort_unstable();
    edges.dedup();
    let vertex = |a: &Index, b: &Index| -> u32 { vertex_of[&(grid.key(a), grid.key(b))] };
    for (low, k) in edges {
        let high = {
            let mut h = low;
            h[k] += 2;
            h
        };
        let (i, j) = ((k + 1) % 3, (k + 2) % 3);
        let ring: [Index; 4] = [[1, 1], [-1, 1], [-1, -1], [1, -1]].map(|s| {
            let mut r = low;
            r[k] += 1;
            r[i] += s[0];
            r[j] += s[1];
            r
        });
        for m in 0..4 {
            let tet = [low, high, ring[m], ring[(m + 1) % 4]];
            let ins: Vec<&Index> = tet.iter().filter(|t| is_inside(t)).collect();
            let outs: Vec<&Index> = tet.iter().filter(|t| !is_inside(t)).collect();
            match (ins.len(), outs.len()) {
                (1, 3) => {
                    let (c, o) = (ins[0], &outs);
                    let tri = [vertex(c, o[0]), vertex(c, o[1]), vertex(c, o[2])];
                    let ccw = det(sub(o[0], c), sub(o[1], c), sub(o[2], c)) > 0;
                    out.mesh.triangles.push(if ccw { tri } else { [tri[0], tri[2], tri[1]] });
                }
                (3, 1) => {
                    let (o, c) = (outs[0], &ins);
                    let tri = [vertex(c[0], o), vertex(c[1], o), vertex(c[2], o)];
                    let ccw = det(sub(c[0], o), sub(c[1], o), sub(c[2], o)) < 0;
                    out.mesh.triangles.push(if ccw { tri } else { [tri[0], tri[2], tri[1]] });
                }
                (2, 2) => {
                    let (i1, i2, o1, o2) = (ins[0], ins[1], outs[0], outs[1]);
                    // The quad through the four crossing edges, in order round it; its
                    // orientation from the edges' midpoints (twice, so exact in integers).
                    let pairs = [(i1, o1), (i1, o2), (i2, o2), (i2, o1)];
                    let mid = |(a, b): (&Index, &Index)| [0, 1, 2].map(|k| i64::from(a[k]) + i64::from(b[k]));
                    let m: Vec<[i64; 3]> = pairs.iter().map(|&p| mid(p)).collect();
                    let e1 = [0, 1, 2].map(|k| m[1][k] - m[0][k]);
                    let e2 = [0, 1, 2].map(|k| m[2][k] - m[0][k]);
                    let n = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]];
                    let away = [0, 1, 2].map(|k| sub(o1, i1)[k] + sub(o2, i2)[k]);
                    let mut q = pairs.map(|(a, b)| vertex(a, b));
                    if n[0] * away[0] + n[1] * away[1] + n[2] * away[2] < 0 {
                        q.swap(1, 3);
                    }
                    // Split along the shorter diagonal.
                    let p = |v: u32| out.mesh.vertices[v as usize];
                    if (p(q[0]) - p(q[2])).norm_squared() <= (p(q[1]) - p(q[3])).norm_squared() {
                        out.mesh.triangles.push([q[0], q[1], q[2]]);
                        out.mesh.triangles.push([q[0], q[2], q[3]]);
                    } else {
                        out.mesh.triangles.push([q[1], q[2], q[3]]);
                        out.mesh.triangles.push([q[1], q[3], q[0]]);
                    }
                }
                _ => {}
            }
        }
    }
    Ok(out)
}

/// How near an edge's ends its vertex may come, as a fraction of the edge (so the vertices on
/// the edges round one lattice point never coincide).
const EDGE_END: f64 = 1e-3;

/// The point between `p0` (inside, `f0 > 0`) and `p1` (outside) where the field changes sign,
/// within `tol` mm along the edge, and the evaluations it took: secant steps pulled a tenth
/// of the way to the bracket's middle, with a bisection whenever two steps did not halve it.
fn find_surface(
    field: &(dyn Fn(&Point3<f64>) -> f64 + Sync),
    p0: Point3<f64>,
    f0: f64,
    p1: Point3<f64>,
    f1: f64,
    tol: f64,
) -> (Point3<f64>, usize) {
    let len = (p1 - p0).norm();
    let (mut a, mut fa, mut b, mut fb) = (0.0f64, f0, 1.0f64, f1);
    let mut evaluations = 0;
    let mut widths = [1.0f64, 1.0f64];
    if tol > 0.0 {
        while (b - a) * len > 2.0 * tol && evaluations < 64 {
            let secant = a + (b - a) * fa / (fa - fb);
            let middle = 0.5 * (a + b);
            let x = if (b - a) > 0.5 * widths[0] { middle } else { 0.9 * secant + 0.1 * middle };
            let fx = value(field, &(p0 + (p1 - p0) * x));
            evaluations += 1;
            widths = [widths[1], b - a];
            if fx > 0.0 {
                (a, fa) = (x, fx);
            } else {
                (b, fb) = (x, fx);
            }
        }
    }
    let t = if fa - fb > 0.0 { a + (b - a) * fa / (fa - fb) } else { 0.5 * (a + b) };
    (p0 + (p1 - p0) * t.clamp(EDGE_END, 1.0 - EDGE_END), evaluations)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ball(r: f64) -> impl Fn(&Point3<f64>) -> f64 + Sync {
        move |p: &Point3<f64>| r - p.coords.norm()
    }

    /// A ball of radius 3 at x = -3 and one of `radius` at (3, `y`, 0), joined along the x axis
    /// by a rod of radius `neck` reaching `half_length` either side of the origin.
    fn dumbbell(radius: f64, y: f64, neck: f64, half_length: f64) -> impl Fn(&Point3<f64>) -> f64 + Sync {
        move |p: &Point3<f64>| {
            let a = 3.0 - (p - Point3::new(-3.0, 0.0, 0.0)).norm();
            let b = radius - (p - Point3::new(3.0, y, 0.0)).norm();
            let rod = (neck - (p.y * p.y + p.z * p.z).sqrt()).min(half_length - p.x.abs());
            a.max(b).max(rod)
        }
    }

    fn cube(min: f64, max: f64) -> Aabb {
        Aabb { min: Point3::new(min, min, min), max: Point3::new(max, max, max) }
    }

    #[test]
    fn a_ball_comes_out_closed_outward_and_of_the_right_volume() {
        let lattice = Lattice { origin: Point3::origin(), spacing: 0.5, bounds: cube(-6.0, 6.0) };
        let out = mesh_level_set(&ball(5.0), &lattice, &[Point3::origin()], 1e-4).unwrap();
        let problems = crate::mesh::check::inspect(&out.mesh).problems();
        assert!(problems.is_none(), "{problems:?}");
        let v = out.mesh.volume();
        let exact = 4.0 / 3.0 * std::f64::consts::PI * 125.0;
        assert!((v - exact).abs() < 0.01 * exact, "volume {v} against {exact}");
        assert!(out.mesh.vertices.iter().all(|p| (p.coords.norm() - 5.0).abs() < 2e-3));
        assert_eq!(out.box_faces_reached, [false; 6]);
        // Only a band round the ball's inside is evaluated, not the box.
        let box_points = 2 * 25usize.pow(3);
        assert!(out.lattice_evaluations < box_points, "{} of {box_points}", out.lattice_evaluations);
    }

    #[test]
    fn the_same_solid_as_manifolds_level_set_on_the_same_lattice() {
        // Two balls joined by a thin neck and a separate third: manifold meshes all of its box.
        let dumbbell = dumbbell(3.0, 0.0, 0.8, 4.0);
        let f = |p: &Point3<f64>| dumbbell(p).max(2.0 - (p - Point3::new(0.0, 7.0, 0.0)).norm());
        let bounds = Aabb { min: Point3::new(-8.0, -4.0, -4.0), max: Point3::new(8.0, 10.0, 4.0) };
        let ours = mesh_level_set(&f, &Lattice { origin: bounds.min, spacing: 0.25, bounds }, &[Point3::new(-3.0, 0.0, 0.0), Point3::new(0.0, 7.0, 0.0)], 1e-3).unwrap();
        let theirs = crate::manifold::Solid::level_set_within(|q| f(&Point3::new(q[0], q[1], q[2])), bounds, 0.25, 0.0, 1e-3).unwrap();
        let (a, b) = (ours.mesh.volume(), theirs.volume());
        assert!((a - b).abs() < 0.002 * b, "ours {a} mm^3, manifold's {b}");
        let solid = crate::manifold::Solid::from_mesh(&ours.mesh).unwrap();
        assert_eq!(solid.decompose().len(), 2);
        assert!(crate::mesh::check::inspect(&ours.mesh).problems().is_none());
    }

    #[test]
    fn a_solid_cut_by_the_box_says_which_faces_and_is_still_closed() {
        let lattice = Lattice { origin: Point3::origin(), spacing: 0.5, bounds: Aabb { min: Point3::new(-6.0, -6.0, -6.0), max: Point3::new(6.0, 6.0, 3.0) } };
        let out = mesh_level_set(&ball(5.0), &lattice, &[Point3::origin()], 1e-3).unwrap();
        assert_eq!(out.box_faces_reached, [false, false, false, false, false, true]);
        assert!(crate::mesh::check::inspect(&out.mesh).problems().is_none());
        assert!(out.mesh.vertices.iter().all(|p| p.z <= 3.0 + EDGE_END * 0.5 + 1e-12));
    }

    #[test]
    fn no_seed_inside_gives_nothing_and_a_bad_lattice_an_error() {
        let lattice = Lattice { origin: Point3::origin(), spacing: 0.5, bounds: cube(-6.0, 6.0) };
        let out = mesh_level_set(&ball(1.0), &lattice, &[Point3::new(4.0, 4.0, 4.0)], 1e-3).unwrap();
        assert!(out.mesh.triangles.is_empty());
        let bad = Lattice { spacing: 0.0, ..lattice };
        assert!(mesh_level_set(&ball(1.0), &bad, &[Point3::origin()], 1e-3).is_err());
        let huge = Lattice { spacing: 1e-6, ..lattice };
        assert!(mesh_level_set(&ball(1.0), &huge, &[Point3::origin()], 1e-3).is_err());
    }

    #[test]
    fn threads_do_not_change_the_mesh() {
        let lattice = Lattice { origin: Point3::new(0.1, 0.2, 0.3), spacing: 0.4, bounds: cube(-6.0, 6.0) };
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| mesh_level_set(&ball(4.0), &lattice, &[Point3::origin()], 1e-3).unwrap().mesh)
        };
        let (a, b) = (run(1), run(3));
        assert_eq!(a.triangles, b.triangles);
        assert_eq!(a.vertices, b.vertices);
    }

    #[test]
    fn manifolds_mesher_reading_the_band_builds_what_it_builds_from_the_whole_field() {
        let f = dumbbell(2.0, 0.5, 0.7, 3.5);
        let h = 0.25;
        let bounds = Aabb { min: Point3::new(-8.0, -5.0, -5.0), max: Point3::new(7.0, 5.0, 5.0) };
        let band = Band::flood(&f, &Lattice { origin: Point3::origin(), spacing: h, bounds }, &[Point3::new(-3.0, 0.0, 0.0)]).unwrap();
        let evaluated = band.lattice_evaluations;
        assert!(evaluated < 2 * 61 * 41 * 41 / 3, "{evaluated} points evaluated");
        assert_eq!(band.box_faces_reached, [false; 6]);
        // Meshed only round what the flood found (a spacing beyond it), on the same lattice.
        let inside = band.inside_bounds().unwrap();
        let snap = |x: f64, up: bool| if up { (x / h).ceil() * h } else { (x / h).floor() * h };
        let mesh_box = Aabb { min: inside.min.map(|x| snap(x - h, false)), max: inside.max.map(|x| snap(x + h, true)) };
        let read = |q: [f64; 3]| match band.sample(&Point3::new(q[0], q[1], q[2])) {
            Sample::Known(v) => v,
            Sample::Away => -1.0,
            Sample::OffLattice => f(&Point3::new(q[0], q[1], q[2])),
        };
        let banded = crate::manifold::Solid::level_set_within(read, mesh_box, h, 0.0, 1e-3).unwrap().to_mesh();
        let whole = crate::manifold::Solid::level_set_within(|q| f(&Point3::new(q[0], q[1], q[2])), bounds, h, 0.0, 1e-3).unwrap().to_mesh();
        assert_eq!(banded.triangles.len(), whole.triangles.len());
        let (a, b) = (banded.volume(), whole.volume());
        assert!((a - b).abs() < 1e-9 * b, "{a} against {b} mm^3");
        assert!(matches!(band.sample(&Point3::new(0.1, 0.0, 0.0)), Sample::OffLattice));
        assert!(matches!(band.sample(&Point3::new(-3.0, 0.0, 0.0)), Sample::Known(v) if (v - 3.0).abs() < 1e-12));
        assert_eq!(band.sample(&Point3::new(-7.5, 4.5, 4.5)), Sample::Away);
    }
}
