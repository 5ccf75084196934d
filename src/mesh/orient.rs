//! Print orientation: the way up that leaves the least area needing support.
//!
//! A facet needs support when it faces down more steeply than [`OVERHANG_DEG`] from the
//! vertical (its outward normal within 45 degrees of straight down) and does not lie on the bed;
//! facets lying on the bed (within [`BED_TOLERANCE_MM`] of the lowest point, facing straight
//! down) are the bed contact. [`support_area`] measures both for one "up" direction;
//! [`lay_flat`] tries every face of the convex hull (a part resting on the bed rests on one of
//! them), the six axis directions and the orientation as designed, and keeps, among those with a
//! bed contact of at least [`MIN_CONTACT_MM2`], the one with the least support area, then the
//! largest contact, then the lowest height. The support area is an estimate of where a slicer
//! puts support: bridges (a short ceiling over a hole) are counted as needing it.
//! Units: mm, mm².

use super::Mesh;
use nalgebra::{Matrix4, Rotation3, Unit, Vector3};

/// Facets facing down more steeply than this from the vertical need support (degrees).
pub const OVERHANG_DEG: f64 = 45.0;
/// A facet whose corners are all within this height of the lowest point lies on the bed (mm).
pub const BED_TOLERANCE_MM: f64 = 0.05;
/// The smallest bed contact (mm²) an orientation needs to be printable (not balanced on an edge).
pub const MIN_CONTACT_MM2: f64 = 10.0;

/// The support a part needs in one orientation (mm²).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SupportArea {
    /// Area of facets facing down more steeply than 45° from vertical, off the bed (mm²).
    pub overhang_mm2: f64,
    /// Area of facets lying on the bed (mm²).
    pub bed_contact_mm2: f64,
    /// Height of the part standing this way up (mm).
    pub height_mm: f64,
}

/// The chosen way to put a part on the bed.
#[derive(Clone, Debug, PartialEq)]
pub struct Orientation {
    /// Rotation then translation from the part's frame to the bed: the lowest point at z = 0 and
    /// the footprint centred on x = y = 0.
    pub transform: Matrix4<f64>,
    /// The direction (part frame) that points up on the bed.
    pub up: Vector3<f64>,
    /// Support as designed (part frame +z up).
    pub before: SupportArea,
    /// Support in the chosen orientation.
    pub after: SupportArea,
}

/// The support `mesh` needs when `up` (part frame, normalised here) points up from the bed.
pub fn support_area(mesh: &Mesh, up: &Vector3<f64>) -> SupportArea {
    let up = up.normalize();
    let heights: Vec<f64> = mesh.vertices.iter().map(|p| p.coords.dot(&up)).collect();
    let (lo, hi) = heights.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &h| (a.min(h), b.max(h)));
    let limit = OVERHANG_DEG.to_radians().cos();
    let mut overhang = 0.0;
    let mut contact = 0.0;
    for t in 0..mesh.triangles.len() {
        let scaled = mesh.scaled_normal(t);
        let twice_area = scaled.norm();
        if twice_area == 0.0 {
            continue;
        }
        let down = -scaled.dot(&up) / twice_area; // cosine between the normal and straight down
        if down < limit {
            continue;
        }
        let on_bed = mesh.triangles[t].iter().all(|&i| heights[i as usize] - lo <= BED_TOLERANCE_MM);
        if on_bed && down > 0.9998 {
            contact += 0.5 * twice_area;
        } else {
            overhang += 0.5 * twice_area;
        }
    }
    SupportArea { overhang_mm2: overhang, bed_contact_mm2: contact, height_mm: if hi >= lo { hi - lo } else { 0.0 } }
}

/// Candidate "up" directions: the inward normals of the convex hull's faces (coplanar triangles
/// merged, largest faces first, at most `limit`), then the six axis directions.
fn candidate_ups(mesh: &Mesh, limit: usize) -> Vec<Vector3<f64>> {
    let mut ups: Vec<(f64, Vector3<f64>)> = Vec::new();
    if let Ok(hull) = crate::manifold::Solid::hull_points(&mesh.vertices) {
        let h = hull.to_mesh();
        for t in 0..h.triangles.len() {
            let n = h.scaled_normal(t);
            let a = 0.5 * n.norm();
            let Some(n) = n.try_normalize(1e-300) else { continue };
            match ups.iter_mut().find(|(_, u)| u.dot(&-n) > 1.0 - 1e-9) {
                Some(e) => e.0 += a,
                None => ups.push((a, -n)),
            }
        }
    }
    ups.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut out: Vec<Vector3<f64>> = ups.into_iter().take(limit).map(|(_, u)| u).collect();
    for k in 0..3 {
        for s in [1.0, -1.0] {
            let mut u = Vector3::zeros();
            u[k] = s;
            if !out.iter().any(|v| v.dot(&u) > 1.0 - 1e-9) {
                out.push(u);
            }
        }
    }
    out
}

/// The rotation taking `up` to +z (a half turn about x when `up` is straight down).
fn rotation_to_z(up: &Vector3<f64>) -> Rotation3<f64> {
    Rotation3::rotation_between(up, &Vector3::z())
        .unwrap_or_else(|| Rotation3::from_axis_angle(&Unit::new_normalize(Vector3::x()), std::f64::consts::PI))
}

/// `a` is a better orientation than `b`: printable contact first, then less support, then more
/// contact, then lower.
fn better(a: &SupportArea, b: &SupportArea, tol: f64) -> bool {
    let ca = a.bed_contact_mm2 >= MIN_CONTACT_MM2;
    let cb = b.bed_contact_mm2 >= MIN_CONTACT_MM2;
    if ca != cb {
        return ca;
    }
    if (a.overhang_mm2 - b.overhang_mm2).abs() > tol {
        return a.overhang_mm2 < b.overhang_mm2;
    }
    if (a.bed_contact_mm2 - b.bed_contact_mm2).abs() > tol {
        return a.bed_contact_mm2 > b.bed_contact_mm2;
    }
    a.height_mm < b.height_mm - 1e-6
}

/// Chooses how to lay `mesh` (a closed part, mm) on the bed; see the module docs.
pub fn lay_flat(mesh: &Mesh) -> Orientation {
    let before = support_area(mesh, &Vector3::z());
    // Differences below this (mm²) are ties: numerical noise, not a better print.
    let tol = 1e-6 * mesh.area().max(1.0);
    let mut best_up = Vector3::z();
    let mut best = before;
    for up in candidate_ups(mesh, 200) {
        let s = support_area(mesh, &up);
        if better(&s, &best, tol) {
            best = s;
            best_up = up;
        }
    }
    let rot = rotation_to_z(&best_up).to_homogeneous();
    let turned = mesh.transformed(&rot);
    let b = turned.bbox();
    let shift = if b.is_empty() { Vector3::zeros() } else { Vector3::new(-(b.min.x + b.max.x) / 2.0, -(b.min.y + b.max.y) / 2.0, -b.min.z) };
    Orientation { transform: Matrix4::new_translation(&shift) * rot, up: best_up, before, after: best }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::manifold::Solid;

    fn boxes(list: &[([f64; 3], [f64; 3])]) -> Mesh {
        let solids: Vec<Solid> =
            list.iter().map(|(at, size)| Solid::cube(*size, false).unwrap().translate(*at).unwrap()).collect();
        Solid::union_all(&solids).unwrap().to_mesh()
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-6 * (1.0 + b.abs())
    }

    #[test]
    fn a_cube_needs_no_support_and_rests_on_a_face() {
        let m = boxes(&[([0.0; 3], [10.0, 10.0, 10.0])]);
        let s = support_area(&m, &Vector3::z());
        assert!(close(s.overhang_mm2, 0.0) && close(s.bed_contact_mm2, 100.0) && close(s.height_mm, 10.0), "{s:?}");
        let o = lay_flat(&m);
        assert!(close(o.after.overhang_mm2, 0.0) && close(o.after.bed_contact_mm2, 100.0));
    }

    #[test]
    fn an_upright_t_is_turned_so_its_bar_needs_no_support() {
        // Stem 10 x 10 x 20, bar 30 x 10 x 5 on top: as designed the bar's underside (30 x 10
        // minus the 10 x 10 on the stem = 200 mm²) hangs in the air.
        let m = boxes(&[([10.0, 0.0, 0.0], [10.0, 10.0, 20.0]), ([0.0, 0.0, 20.0], [30.0, 10.0, 5.0])]);
        let o = lay_flat(&m);
        assert!(close(o.before.overhang_mm2, 200.0), "{:?}", o.before);
        assert!(close(o.before.bed_contact_mm2, 100.0));
        assert!(close(o.after.overhang_mm2, 0.0), "{:?}", o.after);
        // Lying on its side (the T's outline on the bed: 30 x 5 + 10 x 20 = 350 mm²) beats the
        // bar face down (300 mm²).
        assert!(close(o.after.bed_contact_mm2, 350.0), "{:?}", o.after);
        let laid = m.transformed(&o.transform);
        let b = laid.bbox();
        assert!(b.min.z.abs() < 1e-9 && (b.min.x + b.max.x).abs() < 1e-9 && (b.min.y + b.max.y).abs() < 1e-9);
        assert!(close(support_area(&laid, &Vector3::z()).overhang_mm2, 0.0));
    }

    #[test]
    fn a_flat_pyramid_upside_down_needs_its_sides_supported() {
        // Square pyramid, base 20 x 20, height 5: its sides face 63.4 degrees from horizontal,
        // so tip down all four need support (their area: 4 * 0.5 * 20 * sqrt(10² + 5²)).
        let pts = [[-10.0, -10.0, 0.0], [10.0, -10.0, 0.0], [10.0, 10.0, 0.0], [-10.0, 10.0, 0.0], [0.0, 0.0, 5.0]];
        let m = Solid::hull_points(&pts.map(|p| nalgebra::Point3::new(p[0], p[1], p[2]))).unwrap().to_mesh();
        let sides = 4.0 * 0.5 * 20.0 * (100.0f64 + 25.0).sqrt();
        let down = support_area(&m, &-Vector3::z());
        assert!(close(down.overhang_mm2, sides) && close(down.bed_contact_mm2, 0.0), "{down:?}");
        let up = support_area(&m, &Vector3::z());
        assert!(close(up.overhang_mm2, 0.0) && close(up.bed_contact_mm2, 400.0), "{up:?}");
        // A steep pyramid (height 20) tip down needs no support but touches the bed at a point:
        // not printable, so base down is chosen.
        let steep = [[-10.0, -10.0, 20.0], [10.0, -10.0, 20.0], [10.0, 10.0, 20.0], [-10.0, 10.0, 20.0], [0.0, 0.0, 0.0]];
        let m = Solid::hull_points(&steep.map(|p| nalgebra::Point3::new(p[0], p[1], p[2]))).unwrap().to_mesh();
        let s = support_area(&m, &Vector3::z());
        assert!(close(s.overhang_mm2, 0.0) && s.bed_contact_mm2 < MIN_CONTACT_MM2, "{s:?}");
        let o = lay_flat(&m);
        assert!(close(o.after.bed_contact_mm2, 400.0) && close(o.after.overhang_mm2, 0.0), "{:?}", o.after);
        assert!((o.up + Vector3::z()).norm() < 1e-9, "base down: up is the part's -z, got {:?}", o.up);
    }

    #[test]
    fn a_rod_lying_down_is_stood_up() {
        let rod = Solid::cylinder(40.0, 4.0, 4.0, 48, false).unwrap();
        let lying = rod.transform(&Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2).to_homogeneous()).unwrap();
        let m = lying.to_mesh();
        let o = lay_flat(&m);
        assert!(o.before.overhang_mm2 > 100.0, "{:?}", o.before);
        assert!(close(o.after.overhang_mm2, 0.0), "{:?}", o.after);
        assert!(o.after.height_mm > 39.0);
    }

    #[test]
    fn the_chosen_orientation_is_never_worse_than_any_axis_direction() {
        let m = boxes(&[([0.0; 3], [20.0, 4.0, 4.0]), ([0.0, 0.0, 4.0], [4.0, 4.0, 12.0]), ([16.0, 0.0, 8.0], [4.0, 12.0, 4.0])]);
        let o = lay_flat(&m);
        for k in 0..3 {
            for s in [1.0, -1.0] {
                let mut u = Vector3::zeros();
                u[k] = s;
                let a = support_area(&m, &u);
                if a.bed_contact_mm2 >= MIN_CONTACT_MM2 {
                    assert!(o.after.overhang_mm2 <= a.overhang_mm2 + 1e-6, "{:?} vs {u:?}: {a:?}", o.after);
                }
            }
        }
    }
}
