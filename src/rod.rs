//! The rods stage: where each rod attaches and how thick it is.
//!
//! A solid round rod of radius r cantilevered at the base carries the bending moment
//! M = s * |l| * |m g| (l from the rod's base end to the held centre of mass). With
//! sigma = 4 M / (pi r^3) <= sigma_max this gives the method's
//! r = (4/pi * s*|l|*|mg| / sigma_max)^(1/3), in mm with l in mm, mg in N, sigma in MPa.
//!
//! On a mechanical side the rod ends at the holder's anchor (where its grip was measured); on a
//! shell or printed side ([`plan_rods`]) at the shortest attachment whose rod keeps clear of
//! both objects ([`solid_attachments`]), ending in a ball sunk [`ROD_EMBED_MM`] into the solid.

use crate::holders::sides::SideDesign;
use crate::mesh::bvh::TriangleBvh;
use crate::mesh::Mesh;
use crate::scene::Scene;
use crate::units::STANDARD_GRAVITY;
use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

/// Smallest rod radius we print regardless of load (mm): four 0.4 mm perimeters across.
pub const MIN_PRINTABLE_RADIUS_MM: f64 = 2.0;

/// Required rod radius in mm for safety factor `s`, lever `lever_mm`, mass `mass_kg` and
/// allowable stress `sigma_max_mpa`.
pub fn required_radius_mm(s: f64, lever_mm: f64, mass_kg: f64, sigma_max_mpa: f64) -> f64 {
    let moment_nmm = s * lever_mm.abs() * mass_kg * STANDARD_GRAVITY;
    (4.0 / std::f64::consts::PI * moment_nmm / sigma_max_mpa).cbrt()
}

/// A rod as reported: end points in world mm and radii.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Rod {
    /// Start (on holder A / the held side), world mm.
    pub from: [f64; 3],
    /// End (on holder B / the base side), world mm.
    pub to: [f64; 3],
    /// Radius used (mm).
    pub radius_mm: f64,
    /// Radius required by the formula (mm).
    pub required_radius_mm: f64,
    /// Length between the end points (mm).
    pub length_mm: f64,
}

impl Rod {
    /// A rod between two points, sized for the load, never thinner than `min_radius_mm`.
    pub fn between(from: Point3<f64>, to: Point3<f64>, required_radius_mm: f64, min_radius_mm: f64) -> Rod {
        Rod {
            from: from.coords.into(),
            to: to.coords.into(),
            radius_mm: required_radius_mm.max(min_radius_mm).max(MIN_PRINTABLE_RADIUS_MM),
            required_radius_mm,
            length_mm: (to - from).norm(),
        }
    }
}

/// How deep a rod end sinks into the part it joins (mm): a holder's anchor pad, or a shell or
/// printed object under the rod's end ball.
pub const ROD_EMBED_MM: f64 = 1.5;
/// Smallest distance (mm) between two rods' attachment points on one solid.
pub const ATTACHMENT_SPACING_MM: f64 = 8.0;
/// How many of a solid's vertices nearest the other side are tried as attachment points.
const ATTACHMENT_TRIES: usize = 4000;

/// Where one rod end is: on a mechanical side's anchor, or a fixed world point.
#[derive(Clone, Debug)]
pub enum RodEnd {
    /// The anchor of side 0 (A) or 1 (B).
    Anchor(usize),
    /// A fixed world point.
    Point(Point3<f64>),
    /// On the surface of a solid (shell, printed object): a ball of the rod's radius whose
    /// centre, the rod's end, stands `rod_r - rod_embed` off the surface point along its
    /// outward normal, so it sinks `rod_embed` into the solid whatever the rod's angle.
    Surface {
        /// The surface point (world mm).
        point: Point3<f64>,
        /// The solid's outward unit normal there.
        normal: Vector3<f64>,
    },
}

/// The rods of one candidate.
#[derive(Clone, Debug)]
pub struct RodPlan {
    /// Every rod, sized for the load.
    pub rods: Vec<Rod>,
    /// Per rod: where its two ends are, as the assembly places them.
    pub ends: Vec<(RodEnd, RodEnd)>,
    /// Radius every rod is printed with (the largest needed, mm).
    pub radius_mm: f64,
    /// Radius the bending formula requires (the largest over the rods, mm).
    pub required_mm: f64,
}

/// True when the rod of radius `r` ending in a ball of that radius centred at `a` (standing off
/// the solid) and running to `b` keeps `gap` from every obstacle: the ball (26 points) and rings
/// of 16 points every half radius along the rod (up to one radius short of `b`, which sits on
/// the other holder), against the obstacles' surfaces.
fn rod_end_clear(trees: &[TriangleBvh], a: &Point3<f64>, b: &Point3<f64>, r: f64, gap: f64) -> bool {
    let Some(axis) = (a - b).try_normalize(1e-12) else {
        return false;
    };
    let (u, v) = crate::geom::perpendicular_pair(&axis);
    let len = (b - a).norm();
    let mut pts: Vec<Point3<f64>> = Vec::new();
    for i in -1i32..=1 {
        for j in -1i32..=1 {
            for k in -1i32..=1 {
                if let Some(d) = Vector3::new(i as f64, j as f64, k as f64).try_normalize(1e-12) {
                    pts.push(a + d * r);
                }
            }
        }
    }
    let mut back = 0.0;
    while back <= (len - r).max(0.0) {
        let c = a - axis * back;
        pts.push(c);
        pts.extend((0..16).map(|k| {
            let phi = k as f64 * std::f64::consts::TAU / 16.0;
            c + (u * phi.cos() + v * phi.sin()) * r
        }));
        back += 0.5 * r.max(0.5);
    }
    trees.iter().all(|tree| pts.iter().all(|q| tree.signed_distance(q, f64::INFINITY).is_none_or(|d| d >= gap)))
}

/// Attachment points on a solid for a rod of about radius `r` towards `other`, with the
/// solid's outward normal there: the shortest rods whose centre line stays clear of the
/// obstacles and whose end ball (see [`RodEnd::Surface`], sunk `embed` mm) and body keep `gap`
/// from them, at least [`ATTACHMENT_SPACING_MM`] apart, best first. Falls back to the nearest
/// point when no point passes (the final checks then report the overlap).
pub fn solid_attachments(
    solid: &Mesh,
    other: &Point3<f64>,
    obstacles: &[&Mesh],
    count: usize,
    r: f64,
    embed: f64,
    gap: f64,
) -> Vec<(Point3<f64>, Vector3<f64>)> {
    let normals = solid.vertex_normals();
    let mut cands: Vec<(f64, usize)> = (0..solid.vertices.len())
        .filter(|&i| normals[i].dot(&(other - solid.vertices[i])) > 0.0)
        .map(|i| ((solid.vertices[i] - other).norm(), i))
        .collect();
    if cands.is_empty() {
        cands = (0..solid.vertices.len()).map(|i| ((solid.vertices[i] - other).norm(), i)).collect();
    }
    cands.sort_by(|a, b| a.0.total_cmp(&b.0));
    let trees: Vec<TriangleBvh> = obstacles.iter().map(|m| TriangleBvh::new(m)).collect();
    let mut chosen: Vec<(Point3<f64>, Vector3<f64>)> = Vec::new();
    for &(_, i) in cands.iter().take(ATTACHMENT_TRIES) {
        if chosen.len() >= count {
            break;
        }
        let (p, n) = (solid.vertices[i], normals[i]);
        if chosen.iter().any(|c| (c.0 - p).norm() < ATTACHMENT_SPACING_MM) {
            continue;
        }
        let centre = p + n * (r - embed);
        if trees.iter().any(|t| t.segment_hits(&centre, other, 1.0)) {
            continue;
        }
        if !rod_end_clear(&trees, &centre, other, r, gap) {
            continue;
        }
        chosen.push((p, n));
    }
    if chosen.is_empty() {
        if let Some(&(_, i)) = cands.first() {
            chosen.push((solid.vertices[i], normals[i]));
        }
    }
    chosen
}

/// The rods of one candidate: `sides` are its held and base designs, `anchors` the world
/// anchors of its mechanical sides, `variant` which attachment set on solid sides (0: the
/// best), `obstacles` the two objects' solids `[held, base]`.
pub fn plan_rods(
    scene: &Scene,
    sides: [&SideDesign; 2],
    anchors: &[Option<(Point3<f64>, Vector3<f64>)>; 2],
    variant: usize,
    obstacles: &[Mesh; 2],
) -> RodPlan {
    let st = &scene.settings;
    let objects = [&scene.held, &scene.base];
    let count = st.rod_count;
    // Rod ends on solid sides: shortest clear rods towards the other side.
    let mut solid_points: [Vec<(Point3<f64>, Vector3<f64>)>; 2] = [vec![], vec![]];
    let mut r_est = [0.0f64; 2];
    for i in 0..2 {
        let solid = match sides[i] {
            SideDesign::Shell(s) => &s.solid,
            SideDesign::Printed { mesh } => mesh,
            SideDesign::Mechanical { .. } => continue,
        };
        let other = anchors[1 - i].map_or_else(|| objects[1 - i].reference_point(), |(p, _)| p);
        // The rod's radius as sized below, estimated from the lever to the other end.
        r_est[i] = required_radius_mm(st.safety_factor, (scene.held.center_of_mass - other).norm(), scene.held.mass_kg, st.sigma_max_mpa)
            .max(st.rod_min_radius_mm);
        let gap = objects.iter().map(|o| o.shell.clearance_mm).fold(0.0, f64::max);
        // A printed object is the solid the rod is fused to, not an obstacle.
        let printed = matches!(sides[i], SideDesign::Printed { .. });
        let keep_clear: Vec<&Mesh> = obstacles.iter().enumerate().filter(|(k, _)| !(printed && *k == i)).map(|(_, m)| m).collect();
        let pts = solid_attachments(solid, &other, &keep_clear, count * (variant + 1), r_est[i], ROD_EMBED_MM, gap);
        let skip = (variant * count).min(pts.len().saturating_sub(count));
        solid_points[i] = pts.into_iter().skip(skip).take(count).collect();
    }
    // Per rod: its two end points (a ball centre on a solid side) and, on solid sides, the
    // surface point and normal the ball stands on.
    let mut ends: Vec<[Point3<f64>; 2]> = Vec::new();
    let mut surface: Vec<[Option<(Point3<f64>, Vector3<f64>)>; 2]> = Vec::new();
    for k in 0..count {
        let mut e = [Point3::origin(); 2];
        let mut on = [None, None];
        for i in 0..2 {
            e[i] = match anchors[i] {
                Some((p, d)) => p - d * ROD_EMBED_MM,
                None => {
                    let pts = &solid_points[i];
                    let (p, n) = pts[k.min(pts.len() - 1)];
                    on[i] = Some((p, n));
                    p + n * (r_est[i] - ROD_EMBED_MM)
                }
            };
        }
        ends.push(e);
        surface.push(on);
    }
    // Sizing: the moment of the held weight about each rod's base end (conservative: the full
    // distance |l|, whatever the direction of gravity).
    let sized: Vec<Rod> = ends
        .iter()
        .map(|e| {
            let lever = (scene.held.center_of_mass - e[1]).norm();
            Rod::between(e[0], e[1], required_radius_mm(st.safety_factor, lever, scene.held.mass_kg, st.sigma_max_mpa), st.rod_min_radius_mm)
        })
        .collect();
    let radius_mm = sized.iter().map(|r| r.radius_mm).fold(0.0, f64::max);
    let required_mm = sized.iter().map(|r| r.required_radius_mm).fold(0.0, f64::max);
    // The assembly stands each end ball off its surface by the final `rod_r - rod_embed`.
    let mut rods = Vec::new();
    let mut rod_ends = Vec::new();
    for ((e, on), r) in ends.iter().zip(&surface).zip(&sized) {
        let mut e = *e;
        for i in 0..2 {
            if let Some((p, n)) = on[i] {
                e[i] = p + n * (radius_mm - ROD_EMBED_MM);
            }
        }
        rods.push(Rod::between(e[0], e[1], r.required_radius_mm, r.radius_mm));
        let end = |i: usize| match (anchors[i].is_some(), on[i]) {
            (true, _) => RodEnd::Anchor(i),
            (false, Some((point, normal))) => RodEnd::Surface { point, normal },
            (false, None) => RodEnd::Point(e[i]),
        };
        rod_ends.push((end(0), end(1)));
    }
    RodPlan { rods, ends: rod_ends, radius_mm, required_mm }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radius_follows_the_cube_root_of_the_moment() {
        // 1 kg at 100 mm, s = 1, sigma = 25 MPa: M = 980.665 N mm.
        let r = required_radius_mm(1.0, 100.0, 1.0, 25.0);
        let expect = (4.0 / std::f64::consts::PI * 980.665 / 25.0_f64).cbrt();
        assert!((r - expect).abs() < 1e-12);
        // Eight times the moment doubles the radius.
        assert!((required_radius_mm(8.0, 100.0, 1.0, 25.0) / r - 2.0).abs() < 1e-12);
    }

    #[test]
    fn the_used_radius_is_never_below_printable() {
        let rod = Rod::between(Point3::origin(), Point3::new(0.0, 0.0, 10.0), 0.1, 0.0);
        assert_eq!(rod.radius_mm, MIN_PRINTABLE_RADIUS_MM);
        assert_eq!(rod.length_mm, 10.0);
    }
}
