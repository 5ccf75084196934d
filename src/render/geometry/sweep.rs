//! `linear_extrude` and `rotate_extrude` meshes laid out like OpenSCAD 2021.01 builds them.
//!
//! Both sweep every outline of the 2-D profile through a sequence of placements, join
//! consecutive rings with two triangles per edge, and close the ends with the profile's
//! triangulation. Points that land on the same position (profile points on the rotation axis)
//! are welded by [`Solid::from_mesh`], which also drops the triangles that collapse.

use super::{cosd, mf, sind, GeometryError};
use crate::manifold::{triangulate, Section, Solid};
use crate::mesh::Mesh;
use nalgebra::Point3;

/// Stand-in for a zero top scale on one axis (see [`linear_extrude`]).
const ZERO_SCALE: f64 = 1e-6;

/// Parameters of `linear_extrude` (see [`crate::render::csg::Csg::LinearExtrude`]).
pub(super) struct LinearParams {
    pub height: f64,
    pub center: bool,
    pub twist_deg: f64,
    pub slices: u32,
    pub scale: [f64; 2],
}

/// The profile's outlines and the triangulation of its area (indices into the outlines'
/// points concatenated).
struct Profile {
    outlines: Vec<Vec<[f64; 2]>>,
    cap: Vec<[usize; 3]>,
    points: usize,
}

fn profile(section: &Section, node: &'static str) -> Result<Profile, GeometryError> {
    let outlines: Vec<Vec<[f64; 2]>> = section.to_polygons().into_iter().filter(|o| o.len() >= 3).collect();
    let cap = triangulate(&outlines, -1.0).map_err(mf(node))?;
    let points = outlines.iter().map(|o| o.len()).sum();
    Ok(Profile { outlines, cap, points })
}

fn signed_area(o: &[[f64; 2]]) -> f64 {
    (0..o.len())
        .map(|i| {
            let (a, b) = (o[i], o[(i + 1) % o.len()]);
            a[0] * b[1] - a[1] * b[0]
        })
        .sum::<f64>()
        / 2.0
}

/// Two triangles per profile edge between ring `lo` and ring `hi` (ring = one placement of all
/// points, `np` points each), for corners a = (lo, i), b = (lo, i+1), c = (hi, i+1),
/// d = (hi, i). `split_ac(a, b, c, d, ccw)` says whether the quad is split along a-c (else
/// b-d); `ccw` tells whether the outline runs counter-clockwise (outer) or not (hole).
/// Triangles face right of the edge direction when `hi` lies in the sweep's forward direction.
fn join_rings(p: &Profile, lo: usize, hi: usize, split_ac: &dyn Fn([u32; 4], bool) -> bool, tris: &mut Vec<[u32; 3]>) {
    let np = p.points;
    let mut start = 0;
    for o in &p.outlines {
        let ccw = signed_area(o) > 0.0;
        for i in 0..o.len() {
            let j = (i + 1) % o.len();
            let a = (lo * np + start + i) as u32;
            let b = (lo * np + start + j) as u32;
            let c = (hi * np + start + j) as u32;
            let d = (hi * np + start + i) as u32;
            if split_ac([a, b, c, d], ccw) {
                tris.push([a, b, c]);
                tris.push([a, c, d]);
            } else {
                tris.push([a, b, d]);
                tris.push([b, c, d]);
            }
        }
        start += o.len();
    }
}

/// Adds the profile's triangulation on ring `ring`, facing the profile's +normal or reversed.
fn cap(p: &Profile, ring: usize, reversed: bool, tris: &mut Vec<[u32; 3]>) {
    let off = (ring * p.points) as u32;
    for t in &p.cap {
        let (a, b, c) = (t[0] as u32 + off, t[1] as u32 + off, t[2] as u32 + off);
        tris.push(if reversed { [a, c, b] } else { [a, b, c] });
    }
}

fn solid_of(mut mesh: Mesh, node: &'static str) -> Result<Solid, GeometryError> {
    if mesh.volume() < 0.0 {
        mesh.flip();
    }
    Solid::from_mesh(&mesh).map_err(mf(node))?.require_solid(node).map_err(mf(node))
}

/// OpenSCAD's `linear_extrude`: slice k of `slices` sits at z = height*k/slices with the profile
/// rotated by -twist*k/slices (clockwise for positive twist) and then scaled by
/// 1 + (scale-1)*k/slices.
pub(super) fn linear_extrude(section: &Section, lp: &LinearParams) -> Result<Solid, GeometryError> {
    const NODE: &str = "linear_extrude";
    let slices = lp.slices.max(1) as usize;
    let z0 = if lp.center { -lp.height / 2.0 } else { 0.0 };
    if lp.scale[0] < 0.0 || lp.scale[1] < 0.0 {
        return Err(GeometryError::InvalidParameter {
            node: NODE,
            reason: format!("scale {:?} must not be negative", lp.scale),
        });
    }
    let scale = match lp.scale {
        [x, y] if x == 0.0 && y == 0.0 => {
            // The top collapses to a point: manifold's extrude builds that apex cleanly.
            let s = section.extrude(lp.height, slices as u32, -lp.twist_deg, lp.scale).map_err(mf(NODE))?;
            return s.translate([0.0, 0.0, z0]).map_err(mf(NODE));
        }
        // A top collapsed to a segment would fold the surface onto itself (edges shared by
        // 3+ faces); a top one millionth wide keeps it a manifold, changing the volume by
        // about 1e-6 of itself.
        [x, y] => [if x == 0.0 { ZERO_SCALE } else { x }, if y == 0.0 { ZERO_SCALE } else { y }],
    };
    let p = profile(section, NODE)?;
    let mut vertices = Vec::with_capacity(p.points * (slices + 1));
    for k in 0..=slices {
        let t = k as f64 / slices as f64;
        let rot = -lp.twist_deg * t;
        let (c, s) = (cosd(rot), sind(rot));
        let sx = 1.0 + (scale[0] - 1.0) * t;
        let sy = 1.0 + (scale[1] - 1.0) * t;
        let z = z0 + lp.height * t;
        for q in p.outlines.iter().flatten() {
            let (x, y) = (c * q[0] - s * q[1], s * q[0] + c * q[1]);
            vertices.push(Point3::new(sx * x, sy * y, z));
        }
    }
    // OpenSCAD splits each (generally non-planar) side quad along its shorter diagonal; on a
    // tie the slice's rotation decides (a-c on outer outlines for clockwise twist).
    let twist_rule = sind(lp.twist_deg / slices as f64) > 0.0;
    let split_ac = |[a, b, c, d]: [u32; 4], ccw: bool| {
        let v = |i: u32| vertices[i as usize];
        let (ac, bd) = ((v(a) - v(c)).norm_squared(), (v(b) - v(d)).norm_squared());
        let tie = 1e-9 * ac.max(bd);
        if (ac - bd).abs() > tie {
            ac < bd
        } else {
            twist_rule == ccw
        }
    };
    let mut tris = Vec::with_capacity(2 * p.points * slices + 2 * p.cap.len());
    for k in 0..slices {
        join_rings(&p, k, k + 1, &split_ac, &mut tris);
    }
    cap(&p, 0, true, &mut tris);
    cap(&p, slices, false, &mut tris);
    solid_of(Mesh::new(vertices, tris), NODE)
}

/// OpenSCAD's `rotate_extrude`: the profile (x, y) becomes (x cos a, x sin a, y) for
/// `steps + 1` angles a = angle*j/steps, `steps = max(floor(fragments*|angle|/360), 1)`, for a
/// partial angle; a full turn is a closed ring of `fragments` steps at a = 180 + 360*j/fragments
/// (OpenSCAD 2021.01 starts full revolutions at -x).
pub(super) fn rotate_extrude(section: &Section, angle_deg: f64, fragments: u32) -> Result<Solid, GeometryError> {
    const NODE: &str = "rotate_extrude";
    let (lo, hi) = section.bounds().unwrap_or(([0.0; 2], [0.0; 2]));
    if lo[0] < 0.0 && hi[0] > 0.0 {
        return Err(GeometryError::InvalidParameter {
            node: NODE,
            reason: format!(
                "the profile spans x = {:.3}..{:.3}; all points must have the same X sign (move it to x >= 0)",
                lo[0], hi[0]
            ),
        });
    }
    let angle = angle_deg.clamp(-360.0, 360.0);
    let full = angle.abs() >= 360.0;
    let steps = if full { fragments as usize } else { ((fragments as f64 * angle.abs() / 360.0).floor() as usize).max(1) };
    let rings = if full { steps } else { steps + 1 };
    let p = profile(section, NODE)?;
    let mut vertices = Vec::with_capacity(p.points * rings);
    for j in 0..rings {
        let a = if full { 180.0 + 360.0 * j as f64 / steps as f64 } else { angle * j as f64 / steps as f64 };
        let (c, s) = (cosd(a), sind(a));
        for q in p.outlines.iter().flatten() {
            vertices.push(Point3::new(q[0] * c, q[0] * s, q[1]));
        }
    }
    let mut tris = Vec::with_capacity(2 * p.points * steps + 2 * p.cap.len());
    for j in 0..steps {
        // Ring quads are planar (isosceles trapezoids), so the diagonal does not matter.
        join_rings(&p, j, (j + 1) % rings, &|_, _| true, &mut tris);
    }
    if !full {
        // Before the flip below everything faces inward: the start cap's counter-clockwise
        // triangulation faces against the sweep (outward), so it goes in reversed.
        cap(&p, 0, true, &mut tris);
        cap(&p, steps, false, &mut tris);
    }
    let mut mesh = Mesh::new(vertices, tris);
    // join_rings faces "right of the edge" for a forward sweep along +z; here the sweep runs
    // along the ring direction, which turns that side inward for x > 0: flip to outward.
    mesh.flip();
    solid_of(mesh, NODE)
}
