//! Verification of the printable free-form solids: does a solid keep its clearance from the
//! object, and can the object slide out of it along a direction?
//!
//! Both checks are exact up to floating point, not sampled: surfaces are tested triangle against
//! triangle with separating axes ([`TriangleBvh::hits_swept_triangle`]). The slide test sweeps
//! every object triangle along the whole path, so a collision anywhere on the way is found no
//! matter how thin the obstacle. Containment (one body wholly inside the other) is checked with
//! pseudo-normal inside tests at the start position; a translation that never makes the surfaces
//! touch cannot change it.

use crate::mesh::bvh::TriangleBvh;
use crate::mesh::Mesh;
use nalgebra::Vector3;
use rayon::prelude::*;
use serde::Serialize;

/// What [`clearance_report`] measured between an object and a solid (both closed meshes).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClearanceReport {
    /// Some object triangle touches or crosses some solid triangle.
    pub surfaces_intersect: bool,
    /// Solid vertices lying inside the object.
    pub solid_vertices_inside_object: usize,
    /// Object vertices lying inside the solid.
    pub object_vertices_inside_solid: usize,
    /// Smallest distance from a solid vertex to the object surface or from an object vertex to
    /// the solid surface, mm (a vertex-based upper bound of the true surface gap).
    pub min_vertex_gap_mm: f64,
    /// Smallest distance from the centre of a solid triangle to the object surface, mm (the
    /// chords between vertices, where a decimated surface lies closest to a convex object).
    pub min_face_centre_gap_mm: f64,
}

impl ClearanceReport {
    /// True when the bodies do not overlap and every vertex keeps at least half the clearance
    /// (the level-set mesher may cut the nominal gap by a fraction of its resolution).
    pub fn ok(&self, clearance_mm: f64) -> bool {
        !self.surfaces_intersect
            && self.solid_vertices_inside_object == 0
            && self.object_vertices_inside_solid == 0
            && self.min_vertex_gap_mm >= 0.5 * clearance_mm
            && self.min_face_centre_gap_mm >= 0.5 * clearance_mm
    }
}

/// Measures how `solid` sits against `object`: surface intersections, vertices inside the other
/// body and the smallest vertex-to-surface gap.
pub fn clearance_report(object: &Mesh, solid: &Mesh) -> ClearanceReport {
    let ob = TriangleBvh::with_robust_signs(object);
    let sb = TriangleBvh::with_robust_signs(solid);
    clearance_report_with(&ob, object, &sb, solid)
}

fn clearance_report_with(ob: &TriangleBvh, object: &Mesh, sb: &TriangleBvh, solid: &Mesh) -> ClearanceReport {
    let surfaces_intersect =
        (0..solid.triangles.len()).into_par_iter().any(|t| ob.hits_swept_triangle(&solid.corners(t), &Vector3::zeros()));
    let gaps = |tree: &TriangleBvh, pts: &Mesh| -> (usize, f64) {
        pts.vertices
            .par_iter()
            .map(|p| match tree.signed_distance(p, f64::INFINITY) {
                Some(d) => ((d < 0.0) as usize, d.abs()),
                None => (0, f64::INFINITY),
            })
            .reduce(|| (0, f64::INFINITY), |a, b| (a.0 + b.0, a.1.min(b.1)))
    };
    let (solid_in, gap_s) = gaps(ob, solid);
    let (object_in, gap_o) = gaps(sb, object);
    let gap_c = (0..solid.triangles.len())
        .into_par_iter()
        .map(|t| ob.nearest(&solid.barycentre(t), f64::INFINITY).map_or(f64::INFINITY, |n| n.distance))
        .reduce(|| f64::INFINITY, f64::min);
    ClearanceReport {
        surfaces_intersect,
        solid_vertices_inside_object: solid_in,
        object_vertices_inside_solid: object_in,
        min_vertex_gap_mm: gap_s.min(gap_o),
        min_face_centre_gap_mm: gap_c,
    }
}

/// Why a solid fails [`verify_solid`].
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum VerifyError {
    /// The bodies overlap or come closer than half the clearance.
    #[error(
        "it overlaps the object or comes closer than the clearance (surfaces intersect: {}, solid vertices inside: {}, object vertices inside: {}, smallest gap {:.3} mm at vertices, {:.3} mm at face centres)",
        .0.surfaces_intersect, .0.solid_vertices_inside_object, .0.object_vertices_inside_solid, .0.min_vertex_gap_mm, .0.min_face_centre_gap_mm
    )]
    Overlap(ClearanceReport),
    /// The object cannot slide out along a direction it must.
    #[error(
        "the object cannot slide out along [{:.3}, {:.3}, {:.3}] (direction {index} of the {count} it must leave free): part of the solid is in its way; \
         change free_directions, put the other object on another side, or lower holdability_threshold so the shell covers less",
        .direction.x, .direction.y, .direction.z
    )]
    Stuck {
        /// The blocked direction.
        direction: Vector3<f64>,
        /// Its 1-based place among the free directions.
        index: usize,
        /// How many free directions there are.
        count: usize,
    },
}

/// Checks a solid against its object (world mm): the bodies do not overlap and keep half the
/// clearance (see [`ClearanceReport::ok`]), and the object slides out along every one of
/// `free_directions` without touching it ([`slides_out`], exact swept test).
pub fn verify_solid(object: &Mesh, solid: &Mesh, free_directions: &[Vector3<f64>], clearance_mm: f64) -> Result<(), VerifyError> {
    let rep = clearance_report(object, solid);
    if !rep.ok(clearance_mm) {
        return Err(VerifyError::Overlap(rep));
    }
    for (k, d) in free_directions.iter().enumerate() {
        if !slides_out(object, solid, d, escape_distance(object, solid, d)) {
            return Err(VerifyError::Stuck { direction: *d, index: k + 1, count: free_directions.len() });
        }
    }
    Ok(())
}

/// The first of `free_directions` along which the object, sliding out, touches one of the
/// triangles of `faces` (any triangles, not necessarily closed: the faces of a solid that no
/// later step will move, see [`super::thicken::FineCheck`]), as the [`VerifyError::Stuck`]
/// [`verify_solid`] would give; `None` when every direction is clear of them.
pub fn blocked_by(object: &Mesh, faces: &Mesh, free_directions: &[Vector3<f64>]) -> Option<VerifyError> {
    if faces.triangles.is_empty() {
        return None;
    }
    let tree = TriangleBvh::new(faces);
    free_directions.iter().enumerate().find_map(|(k, d)| {
        let sweep = d.try_normalize(1e-12)? * escape_distance(object, faces, d);
        let hit = (0..object.triangles.len()).into_par_iter().any(|t| tree.hits_swept_triangle(&object.corners(t), &sweep));
        hit.then_some(VerifyError::Stuck { direction: *d, index: k + 1, count: free_directions.len() })
    })
}

/// True when `solid` does not overlap `object` and keeps at least half of `clearance_mm` from it
/// at every vertex (see [`ClearanceReport::ok`]).
pub fn clearance_ok(object: &Mesh, solid: &Mesh, clearance_mm: f64) -> bool {
    clearance_report(object, solid).ok(clearance_mm)
}

/// How far the object must travel along `direction` until its extent along that direction has
/// fully left the solid's extent (plus 1 mm): beyond that no collision is possible.
pub fn escape_distance(object: &Mesh, solid: &Mesh, direction: &Vector3<f64>) -> f64 {
    let Some(d) = direction.try_normalize(1e-12) else {
        return 0.0;
    };
    let lo_obj = object.vertices.iter().map(|p| p.coords.dot(&d)).fold(f64::INFINITY, f64::min);
    let hi_sol = solid.vertices.iter().map(|p| p.coords.dot(&d)).fold(f64::NEG_INFINITY, f64::max);
    (hi_sol - lo_obj).max(0.0) + 1.0
}

/// True when the object, translated along `direction` (any length; normalised here) by up to
/// `distance_mm`, never touches the solid. Exact swept test: each object triangle swept over the
/// whole path is tested against the solid's triangles, plus a containment test at the start.
/// A zero direction or a non-positive distance tests the start position only.
pub fn slides_out(object: &Mesh, solid: &Mesh, direction: &Vector3<f64>, distance_mm: f64) -> bool {
    let sb = TriangleBvh::new(solid);
    let ob = TriangleBvh::new(object);
    slides_out_with(&ob, object, &sb, solid, direction, distance_mm)
}

/// [`slides_out`] with prebuilt trees (the object's tree is reused across many candidate parts).
pub fn slides_out_with(
    ob: &TriangleBvh,
    object: &Mesh,
    sb: &TriangleBvh,
    solid: &Mesh,
    direction: &Vector3<f64>,
    distance_mm: f64,
) -> bool {
    let sweep = match direction.try_normalize(1e-12) {
        Some(d) if distance_mm > 0.0 => d * distance_mm,
        _ => Vector3::zeros(),
    };
    if object.vertices.iter().take(1).any(|p| sb.contains(p)) || solid.vertices.iter().take(1).any(|p| ob.contains(p)) {
        return false;
    }
    !(0..object.triangles.len()).into_par_iter().any(|t| sb.hits_swept_triangle(&object.corners(t), &sweep))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix4, Point3};

    fn cube(min: [f64; 3], max: [f64; 3]) -> Mesh {
        let v = (0..8)
            .map(|i| {
                Point3::new(
                    if i & 1 == 0 { min[0] } else { max[0] },
                    if i & 2 == 0 { min[1] } else { max[1] },
                    if i & 4 == 0 { min[2] } else { max[2] },
                )
            })
            .collect();
        let t = vec![
            [0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
            [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5],
        ];
        Mesh::new(v, t)
    }

    #[test]
    fn a_block_beside_the_object_keeps_its_clearance_and_an_overlapping_one_does_not() {
        let object = cube([0.0; 3], [10.0; 3]);
        let beside = cube([10.5, 0.0, 0.0], [13.0, 10.0, 10.0]);
        let r = clearance_report(&object, &beside);
        assert!(!r.surfaces_intersect);
        assert!((r.min_vertex_gap_mm - 0.5).abs() < 1e-9);
        assert!((r.min_face_centre_gap_mm - 0.5).abs() < 1e-9);
        assert!(r.ok(0.5) && !r.ok(1.5));
        let overlapping = cube([9.0, 2.0, 2.0], [13.0, 8.0, 8.0]);
        assert!(!clearance_ok(&object, &overlapping, 0.2));
        // Wholly inside: no surface crossing, caught by the containment count.
        let inner = cube([2.0; 3], [3.0; 3]);
        let r = clearance_report(&object, &inner);
        assert!(!r.surfaces_intersect && r.solid_vertices_inside_object == 8 && !r.ok(0.2));
    }

    #[test]
    fn an_object_slides_away_from_a_block_but_not_through_it() {
        let object = cube([0.0; 3], [10.0; 3]);
        let wall = cube([10.5, -5.0, -5.0], [11.0, 15.0, 15.0]);
        assert!(slides_out(&object, &wall, &Vector3::new(-1.0, 0.0, 0.0), 50.0));
        // Up: the wall's x-range is never entered.
        assert!(slides_out(&object, &wall, &Vector3::new(0.0, 0.0, 1.0), 50.0));
        // A short push towards the wall stops just short of it; a longer one hits it.
        assert!(slides_out(&object, &wall, &Vector3::new(1.0, 0.0, 0.0), 0.4));
        assert!(!slides_out(&object, &wall, &Vector3::new(1.0, 0.0, 0.0), 0.6));
        // Sliding sideways along the wall's face never touches it...
        let tall = cube([10.5, -5.0, -100.0], [11.0, 15.0, 100.0]);
        assert!(slides_out(&object, &tall, &Vector3::new(0.0, 0.0, 1.0), 50.0));
        // ...but moving into it does, even though the wall is thinner than a big step.
        assert!(!slides_out(&object, &tall, &Vector3::new(1.0, 0.0, 0.0), 50.0));
        let moved = object.transformed(&Matrix4::new_translation(&Vector3::new(0.0, 0.0, 3.0)));
        assert!((escape_distance(&moved, &wall, &Vector3::new(0.0, 0.0, 2.0)) - 13.0).abs() < 1e-9);
    }

    #[test]
    fn faces_in_the_way_are_found_and_faces_beside_are_not() {
        let object = cube([0.0; 3], [10.0; 3]);
        let up = [Vector3::new(0.0, 0.0, 1.0)];
        // A roof's bottom face 5 mm above the top: in the way up.
        let roof = cube([-2.0, -2.0, 15.0], [12.0, 12.0, 17.0]);
        let bottom = Mesh::new(roof.vertices.clone(), vec![roof.triangles[0], roof.triangles[1]]);
        match blocked_by(&object, &bottom, &up) {
            Some(VerifyError::Stuck { index: 1, count: 1, .. }) => {}
            other => panic!("expected the roof to be in the way, got {other:?}"),
        }
        // A wall beside the object is never in the way up; towards it, direction 2 is reported.
        let wall = cube([13.0, -5.0, -5.0], [15.0, 15.0, 15.0]);
        let both = [Vector3::new(0.0, 0.0, 1.0), Vector3::new(1.0, 0.0, 0.0)];
        assert!(blocked_by(&object, &wall, &up).is_none());
        match blocked_by(&object, &wall, &both) {
            Some(VerifyError::Stuck { index: 2, count: 2, .. }) => {}
            other => panic!("expected direction 2 to be blocked, got {other:?}"),
        }
        assert!(blocked_by(&object, &Mesh::default(), &both).is_none());
    }
}
