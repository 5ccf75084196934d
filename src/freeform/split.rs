//! Splitting a closed shell that wraps its object fully into parts that each come off it.
//!
//! [`split_solid`] cuts the thickened shell with each candidate plane in turn (manifold's
//! plane split), and for each half searches for a direction in the half's side of the plane
//! (the normal itself first, then tilted by 25 and 50 degrees in eight azimuths) along which
//! it slides off the object without touching it ([`super::verify::slides_out_with`], an exact
//! swept test). The first plane whose halves both come off wins; snap-fits
//! ([`super::snapfit`]) are added at the cut, and every part is checked watertight
//! ([`crate::mesh::check`]) and clear of the object ([`super::verify::clearance_report`]).

use crate::mesh::bvh::TriangleBvh;
use super::distance::{ActiveCells, TargetDistance};
use super::snapfit::{engagement_probes, joint, SnapFitSize, SnapSite};
use super::thicken::SolidError;
use super::verify::{clearance_report, escape_distance, slides_out_with};
use crate::manifold::{ManifoldError, Solid};
use crate::mesh::{check, Aabb, Mesh};
use nalgebra::{Matrix3, Point3, SymmetricEigen, Vector3};

/// A cutting plane (world mm).
#[derive(Clone, Debug, PartialEq)]
pub struct SplitPlane {
    /// A point on the plane.
    pub point: Point3<f64>,
    /// Its normal (any length; normalised when used). Part 0 lies on this side.
    pub normal: Vector3<f64>,
}

/// One printable part of a split shell and the direction it comes off the object.
#[derive(Clone, Debug)]
pub struct ShellPart {
    /// The part (closed, outward oriented).
    pub mesh: Mesh,
    /// Unit direction the part moves to come off the object.
    pub removal: Vector3<f64>,
}

/// Options of [`split_solid`].
#[derive(Clone, Debug, PartialEq)]
pub struct SplitOptions {
    /// Gap between the object and the parts, and between moving snap-fit features, mm.
    pub clearance_mm: f64,
    /// Add snap-fits at the cut.
    pub snap_fits: bool,
    /// Number of snap-fit joints around the cut (spread evenly by angle).
    pub snap_count: usize,
    /// Sizes of the snap-fit features.
    pub snap_size: SnapFitSize,
}

impl Default for SplitOptions {
    fn default() -> Self {
        SplitOptions { clearance_mm: 0.2, snap_fits: true, snap_count: 4, snap_size: SnapFitSize::default() }
    }
}

/// Principal axes (unit, longest spread first) and area-weighted centroid of a surface.
fn principal_axes(object: &Mesh) -> (Point3<f64>, [Vector3<f64>; 3]) {
    let n = object.triangles.len();
    let areas: Vec<f64> = (0..n).map(|t| object.triangle_area(t)).collect();
    let total: f64 = areas.iter().sum::<f64>().max(1e-300);
    let c = Point3::from((0..n).map(|t| object.barycentre(t).coords * areas[t]).sum::<Vector3<f64>>() / total);
    let mut cov = Matrix3::zeros();
    for t in 0..n {
        let d = object.barycentre(t) - c;
        cov += d * d.transpose() * areas[t];
    }
    let eig = SymmetricEigen::new(cov / total);
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    (c, idx.map(|k| eig.eigenvectors.column(k).into_owned()))
}

/// Planes to split along when the user gave none: the object's reflective symmetry planes
/// ([`super::symmetry::symmetry_planes`], whose tolerances are relative to the object's size,
/// so it runs on the world mesh directly), best first; then the planes through the centroid
/// perpendicular to the principal axes, longest axis first (skipping normals within 10 degrees
/// of a plane already listed).
pub fn default_split_planes(object: &Mesh) -> Vec<SplitPlane> {
    if object.triangles.is_empty() {
        return Vec::new();
    }
    let mut out: Vec<SplitPlane> =
        super::symmetry::symmetry_planes(object).into_iter().map(|p| SplitPlane { point: p.point, normal: p.normal }).collect();
    let (c, axes) = principal_axes(object);
    for a in axes {
        if out.iter().all(|p| p.normal.normalize().dot(&a).abs() < 10f64.to_radians().cos()) {
            out.push(SplitPlane { point: c, normal: a });
        }
    }
    out
}

/// Candidate removal directions in the half-space of `axis`: the axis, then tilted.
fn directions(axis: &Vector3<f64>) -> Vec<Vector3<f64>> {
    let a = axis.normalize();
    let (u, v) = crate::geom::perpendicular_pair(&a);
    let mut out = vec![a];
    for tilt in [25f64, 50.0] {
        let t = tilt.to_radians();
        for k in 0..8 {
            let phi = k as f64 * std::f64::consts::TAU / 8.0;
            out.push(a * t.cos() + (u * phi.cos() + v * phi.sin()) * t.sin());
        }
    }
    out
}

/// The first direction along which `part` comes off the object, if any.
fn removal_direction(ob: &TriangleBvh, object: &Mesh, part: &Mesh, axis: &Vector3<f64>) -> Option<Vector3<f64>> {
    let pb = TriangleBvh::new(part);
    directions(axis).into_iter().find(|d| {
        // The part moving along d is the object moving along -d relative to it.
        let back = -d;
        slides_out_with(ob, object, &pb, part, &back, escape_distance(object, part, &back))
    })
}

/// Sites for `count` joints: for evenly spread in-plane directions, where the ray from `point`
/// in that direction last leaves the solid (its outer face in the plane), or, where the ray
/// misses it, the solid's outermost vertex near the plane within a narrow sector around it.
/// The ray does not depend on where the mesh has vertices: a decimated wall has few near the
/// plane, and the outermost one left can be on its inner face (a meat can's shell put two of
/// three sites 3 mm inside its wall that way).
fn snap_sites(solid: &Mesh, point: &Point3<f64>, n: &Vector3<f64>, count: usize, band: f64) -> Vec<SnapSite> {
    let (u, v) = crate::geom::perpendicular_pair(n);
    let tree = TriangleBvh::new(solid);
    let near: Vec<Point3<f64>> = solid.vertices.iter().filter(|p| n.dot(&(*p - point)).abs() < band).copied().collect();
    let mut sites = Vec::new();
    for k in 0..count {
        let phi = k as f64 * std::f64::consts::TAU / count as f64;
        let dir = u * phi.cos() + v * phi.sin();
        if let Some(radial) = tree.last_ray_hit(point, &dir) {
            sites.push(SnapSite { point: point + dir * radial, radial: dir, inset: 0.0 });
            continue;
        }
        // Outermost vertex within a narrow angular sector around dir.
        let best = near
            .iter()
            .filter(|p| {
                let r = **p - point;
                let inplane = r - n * n.dot(&r);
                inplane.norm() > 0.0 && inplane.normalize().dot(&dir) > 0.97
            })
            .max_by(|a, b| dir.dot(&(**a - point)).total_cmp(&dir.dot(&(**b - point))));
        if let Some(p) = best {
            let r = *p - point;
            let radial = dir.dot(&r);
            sites.push(SnapSite { point: point + dir * radial, radial: dir, inset: 0.0 });
        }
    }
    sites
}

fn mesh_of(s: &Solid) -> Mesh {
    s.to_mesh()
}

/// Cuts `solid` (a thickened shell around `object`) with the first of `planes` that yields two
/// parts that each slide off the object, adds snap-fits at the cut when `opts.snap_fits`
/// (cantilever hooks on part 0, matching slots with the clearance on part 1), checks every part
/// watertight and clear of the object, and returns the parts (part 0 on the plane normal's
/// side). Errors: [`SolidError::BadPlane`] for a degenerate plane, [`SolidError::NoSplitPlane`]
/// (with each plane's reason) when no plane works.
pub fn split_solid(object: &Mesh, solid: &Mesh, planes: &[SplitPlane], opts: &SplitOptions) -> Result<Vec<ShellPart>, SolidError> {
    if object.triangles.is_empty() {
        return Err(SolidError::BadObject("it has no triangles".into()));
    }
    if !(opts.clearance_mm.is_finite() && opts.clearance_mm >= 0.0) {
        return Err(SolidError::BadOption { name: "clearance_mm", value: opts.clearance_mm, fix: "must be zero or positive".into() });
    }
    let whole = Solid::from_mesh(solid)?;
    let ob = TriangleBvh::with_robust_signs(object);
    let mut failures = Vec::new();
    for (i, plane) in planes.iter().enumerate() {
        let Some(n) = plane.normal.try_normalize(1e-12) else {
            return Err(SolidError::BadPlane(format!("plane {i} has a zero normal")));
        };
        if !(plane.point.coords.iter().all(|x| x.is_finite()) && n.iter().all(|x| x.is_finite())) {
            return Err(SolidError::BadPlane(format!("plane {i} is not finite")));
        }
        let offset = n.dot(&plane.point.coords);
        let (a, b) = whole.split_by_plane([n.x, n.y, n.z], offset)?;
        if a.is_empty() || b.is_empty() {
            failures.push(PlaneFailure { plane: i, why: PlaneProblem::MissesTheSolid });
            continue;
        }
        // A half that no tested direction frees (a scan's bumps, a rim it wraps under) moves
        // along the normal after everything in its way is cut off it.
        let free_half = |half: Solid, axis: Vector3<f64>, k: usize| -> Result<(Solid, Mesh, Vector3<f64>), PlaneFailure> {
            let m = mesh_of(&half);
            if let Some(d) = removal_direction(&ob, object, &m, &axis) {
                return Ok((half, m, d));
            }
            let cleared = clear_path(object, &half, &axis, opts.clearance_mm, wall_thickness(&ob, &m))
                .map_err(|source| PlaneFailure { plane: i, why: PlaneProblem::PathNotClearable { part: k, source } })?;
            let m = mesh_of(&cleared);
            Ok((cleared, m, axis))
        };
        let ((mut a, ma, da), (mut b, mb, db)) = match (free_half(a, n, 0), free_half(b, -n, 1)) {
            (Ok(x), Ok(y)) => (x, y),
            (Err(why), _) | (_, Err(why)) => {
                failures.push(why);
                continue;
            }
        };
        if opts.snap_fits && opts.snap_count > 0 {
            let wall = wall_thickness(&ob, &ma);
            let mut sites = snap_sites(solid, &plane.point, &n, opts.snap_count, 1.0);
            let bb = TriangleBvh::new(&mb);
            let hook_level = -opts.snap_size.length + 0.5 * opts.snap_size.hook_height;
            for s in &mut sites {
                s.inset = wall_inset(&bb, s, &n, hook_level, 2.0 * wall);
            }
            let mut adds = vec![a.clone()];
            let mut cuts = vec![b.clone()];
            for s in &sites {
                // On an uneven wall a site may sit where the wall is thin or turned away: keep
                // only joints whose base sits in part 0's wall and whose hook catches in part 1's.
                let [(base, base_v), (hook, hook_v)] = engagement_probes(s, &n, wall, &opts.snap_size)?;
                let anchored = base.intersection(&a)?.volume() >= 0.5 * base_v;
                let catches = hook.intersection(&b)?.volume() >= 0.5 * hook_v;
                if !(anchored && catches) {
                    continue;
                }
                let (add, cut) = joint(s, &n, wall, opts.clearance_mm, &opts.snap_size)?;
                // The arm and hook travel with part 0: they must not catch on the object.
                let am = add.to_mesh();
                if !slides_out_with(&ob, object, &TriangleBvh::new(&am), &am, &-da, escape_distance(object, &am, &-da)) {
                    continue;
                }
                adds.push(add);
                cuts.push(cut);
            }
            let engaged = adds.len() - 1;
            if engaged < opts.snap_count.min(2) {
                failures.push(PlaneFailure { plane: i, why: PlaneProblem::TooFewSnapFits { engaged, sites: sites.len() } });
                continue;
            }
            a = Solid::union_all(&adds)?;
            b = Solid::difference_all(&cuts)?;
        }
        // Booleans can leave two sheets meeting at one position (manifold by index, not as
        // slicers judge it): part them by a micrometre.
        let parts = [(mesh_of(&a), da), (mesh_of(&b), db)].map(|(mut m, d)| {
            super::thicken::unpinch(&mut m, 1e-3);
            (m, d)
        });
        let mut ok = true;
        for (k, (m, d)) in parts.iter().enumerate() {
            if let Some(p) = check::inspect(m).problems() {
                failures.push(PlaneFailure { plane: i, why: PlaneProblem::NotPrintable { part: k, problems: p } });
                ok = false;
                break;
            }
            let rep = clearance_report(object, m);
            if !rep.ok(opts.clearance_mm) {
                failures.push(PlaneFailure { plane: i, why: PlaneProblem::TouchesTheObject { part: k, report: Box::new(rep) } });
                ok = false;
                break;
            }
            let pb = TriangleBvh::new(m);
            if !slides_out_with(&ob, object, &pb, m, &-d, escape_distance(object, m, &-d)) {
                failures.push(PlaneFailure { plane: i, why: PlaneProblem::CannotComeOff { part: k } });
                ok = false;
                break;
            }
        }
        if ok {
            return Ok(parts.into_iter().map(|(mesh, removal)| ShellPart { mesh, removal }).collect());
        }
    }
    Err(SolidError::NoSplitPlane { tried: planes.len(), failures: PlaneFailures(failures) })
}

/// Why one split plane was rejected (see [`SolidError::NoSplitPlane`]).
#[derive(Debug)]
pub struct PlaneFailure {
    /// Index of the plane in the list tried.
    pub plane: usize,
    /// What went wrong with it.
    pub why: PlaneProblem,
}

/// What rejected a split plane.
#[derive(Debug)]
pub enum PlaneProblem {
    /// The plane does not cut the solid into two.
    MissesTheSolid,
    /// A half cannot come off the object and clearing its path failed.
    PathNotClearable {
        /// 0: the half on the normal's side, 1: the other.
        part: usize,
        /// Why clearing failed.
        source: ClearPathError,
    },
    /// Too few snap-fit sites have wall to anchor in, wall to catch in and a free way off.
    TooFewSnapFits {
        /// Sites that engage.
        engaged: usize,
        /// Sites tried.
        sites: usize,
    },
    /// A part fails the mesh check.
    NotPrintable {
        /// Part index.
        part: usize,
        /// The check's problems.
        problems: String,
    },
    /// A part with its snap-fits comes within the clearance of the object.
    TouchesTheObject {
        /// Part index.
        part: usize,
        /// What the clearance check measured.
        report: Box<super::verify::ClearanceReport>,
    },
    /// A part with its snap-fits cannot slide off the object.
    CannotComeOff {
        /// Part index.
        part: usize,
    },
}

impl std::fmt::Display for PlaneFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let i = self.plane;
        match &self.why {
            PlaneProblem::MissesTheSolid => write!(f, "plane {i} misses the solid"),
            PlaneProblem::PathNotClearable { part, source } => write!(f, "plane {i}: part {part} cannot come off ({})", crate::error::chain(source)),
            PlaneProblem::TooFewSnapFits { engaged, sites } => {
                write!(f, "plane {i}: only {engaged} of {sites} snap-fit sites have wall to anchor and catch in and a free way off")
            }
            PlaneProblem::NotPrintable { part, problems } => write!(f, "plane {i}: part {part} is not printable ({problems})"),
            PlaneProblem::TouchesTheObject { part, report } => write!(f, "plane {i}: part {part} with snap-fits touches the object ({report:?})"),
            PlaneProblem::CannotComeOff { part } => write!(f, "plane {i}: part {part} with snap-fits cannot come off"),
        }
    }
}

/// Every plane's failure, shown `; `-separated ("no planes given" when the list is empty).
#[derive(Debug)]
pub struct PlaneFailures(pub Vec<PlaneFailure>);

impl std::fmt::Display for PlaneFailures {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.0.is_empty() {
            return f.write_str("no planes given");
        }
        for (k, p) in self.0.iter().enumerate() {
            if k > 0 {
                f.write_str("; ")?;
            }
            write!(f, "{p}")?;
        }
        Ok(())
    }
}

/// How far inward from `site` the outer face of the part in `tree` lies at `level` along
/// `normal` (negative when it lies outward), probed in 0.1 mm steps from `reach` outside to
/// `reach` inside; 0 when no wall is found there.
fn wall_inset(tree: &TriangleBvh, site: &SnapSite, normal: &Vector3<f64>, level: f64, reach: f64) -> f64 {
    let start = site.point + normal * level;
    let steps = (2.0 * reach / 0.1).ceil() as usize;
    (0..=steps)
        .map(|k| -reach + 0.1 * k as f64)
        .find(|x| tree.contains(&(start - site.radial * *x)))
        .unwrap_or(0.0)
}

/// Most of a half may be cut away to clear its path; beyond this share it no longer holds.
const MAX_CLEARED_SHARE: f64 = 0.5;

/// Why a half's path off the object could not be cleared ([`clear_path`]).
#[derive(Debug, thiserror::Error)]
pub enum ClearPathError {
    /// Building the keep-out region or cutting it from the half failed.
    #[error("clearing its path along the normal failed")]
    Geometry(#[source] ManifoldError),
    /// Too much of the half would be cut away.
    #[error("clearing its path along the normal would cut away {percent:.0}% of it")]
    CutsTooMuch {
        /// Share of the half's volume cut away, %.
        percent: f64,
    },
}

/// `part` without everything that would come within `clearance` of the object while the part
/// moves off along `removal`: the object swept along `-removal` (the way it moves relative to
/// the part), dilated by the clearance (plus a tenth of a millimetre for the mesher's chords),
/// meshed near the part (whose walls are `wall` thick) on a 1 mm grid with vertices on the
/// surface, and subtracted. Fails when nothing of the part, or less than half of it, is left.
fn clear_path(object: &Mesh, part: &Solid, removal: &Vector3<f64>, clearance: f64, wall: f64) -> Result<Solid, ClearPathError> {
    let pm = part.to_mesh();
    let pb = part.bounds();
    let size = (pb.max - pb.min).norm();
    let dist = TargetDistance::swept_region(object, &-removal, size);
    let res = 1.0;
    let gap = clearance + 0.1;
    let cap = 2.0 * res;
    let within = gap + cap + 0.5 * wall;
    let bounds = Aabb { min: pb.min - Vector3::repeat(gap + cap), max: pb.max + Vector3::repeat(gap + cap) };
    let boxes = (0..pm.triangles.len()).map(|t| {
        let mut b = Aabb::empty();
        pm.corners(t).iter().for_each(|p| b.grow(p));
        b
    });
    let active = ActiveCells::around(boxes, &bounds, within, 4.0);
    let field = |q: [f64; 3]| -> f64 {
        let p = Point3::new(q[0], q[1], q[2]);
        if !active.contains(&p) {
            return -cap;
        }
        match dist.signed(&p, gap + cap) {
            Some(d) => (gap - d).min(cap),
            // Farther than the band from the boundary: inside the swept region or outside it.
            None if dist.in_swept_region(&p) => cap,
            None => -cap,
        }
    };
    // The mesher can pinch the cut against the part's own faces at one grid; another grid
    // offset gives a clean one.
    let mut cleared = part.clone();
    for shift in [0.0, 0.37, 0.61] {
        let b = Aabb { min: bounds.min - Vector3::new(1.0, 0.7, 0.4) * (shift * res), max: bounds.max };
        let keepout = Solid::level_set_within(field, b, res, 0.0, super::thicken::vertex_tolerance(clearance)).map_err(ClearPathError::Geometry)?;
        cleared = if keepout.is_empty() { part.clone() } else { part.difference(&keepout).map_err(ClearPathError::Geometry)? };
        if check::inspect(&cleared.to_mesh()).problems().is_none() {
            break;
        }
    }
    let (before, after) = (part.volume(), cleared.volume());
    if cleared.is_empty() || after < (1.0 - MAX_CLEARED_SHARE) * before {
        return Err(ClearPathError::CutsTooMuch { percent: 100.0 * (1.0 - after / before.max(1e-300)) });
    }
    Ok(cleared)
}

/// Median distance from the part's outer vertices (farther than half the median from the object)
/// to the object minus the clearance band: a robust estimate of the wall thickness.
fn wall_thickness(ob: &TriangleBvh, part: &Mesh) -> f64 {
    let mut d: Vec<f64> = part.vertices.iter().filter_map(|p| ob.nearest(p, f64::INFINITY).map(|n| n.distance)).collect();
    if d.is_empty() {
        return 1.0;
    }
    d.sort_by(|a, b| a.total_cmp(b));
    let max = d[(d.len() as f64 * 0.95) as usize];
    let min = d[(d.len() as f64 * 0.05) as usize];
    (max - min).max(0.5)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Input that broke it: a decimated shell has few vertices near the cut plane, and the
    /// outermost one in a direction could be on the inner face of the wall. Here a hollow box
    /// (walls 3 mm thick) with vertices only at its corners, far from the plane.
    #[test]
    fn snap_sites_sit_on_the_outer_face_whatever_the_vertices() {
        let outer = crate::preview::primitives::cuboid(&Point3::new(0.0, 0.0, 0.0), &Point3::new(20.0, 20.0, 20.0));
        let mut inner = crate::preview::primitives::cuboid(&Point3::new(3.0, 3.0, 3.0), &Point3::new(17.0, 17.0, 17.0));
        inner.triangles.iter_mut().for_each(|t| t.swap(1, 2));
        let mut hollow = outer;
        hollow.append(&inner);
        let centre = Point3::new(10.0, 10.0, 10.0);
        let sites = snap_sites(&hollow, &centre, &Vector3::z(), 3, 1.0);
        assert_eq!(sites.len(), 3);
        for s in &sites {
            let q = s.point;
            assert!((q.z - 10.0).abs() < 1e-9, "{q:?} is off the plane");
            let out = (q.x - 10.0).abs().max((q.y - 10.0).abs());
            assert!((out - 10.0).abs() < 1e-9, "{q:?} is not on the outer face");
        }
    }
}
