//! Thickening a chosen shell of surface triangles into a printable solid.
//!
//! The solid is the level set of one field, meshed by manifold's marching tetrahedra
//! ([`Solid::level_set`]), so it is watertight and manifold by construction:
//!
//! ```text
//! f(p) = min( t/2 - |phi(p) - (c + t/2)| ,  g(q(p)) )
//! ```
//!
//! * `phi` is the signed distance to the object (BVH nearest point, sign by pseudo-normals), so
//!   the first term is positive exactly in the layer `c <= phi <= c + t` (clearance `c`,
//!   thickness `t`);
//! * `q(p)` is the nearest object point and `g` a smooth function on the object surface,
//!   positive on the (smoothed) patch: the geodesic (Dijkstra) signed distance to the patch's
//!   boundary, Laplacian-smoothed so the jagged triangle staircase becomes a smooth curve. The
//!   cut `g = 0` is therefore normal to the object's surface, giving a clean rim.
//!
//! Where the object's triangles are larger than half the smoothing radius, the surface is first
//! refined near the patch boundary ([`super::refine`]) so `g` can resolve a smooth curve.
//!
//! Far from the object (beyond the layer plus two grid cells) the field is a constant negative
//! value, so those grid points cost one pruned BVH descent each.

use crate::mesh::bvh::{closest_on_triangle, Nearest, TriangleBvh};
use super::decimate::{decimate_clear_of, DecimateOptions};
use super::distance::{ActiveCells, TargetDistance};
use super::keepout;
use super::level_set::{Band, Lattice, Sample};
use super::refine::refine_near_boundaries;
use crate::manifold::{ManifoldError, Solid};
use crate::mesh::{Aabb, Mesh};
use nalgebra::{Point3, Vector3};
use crate::hashing::HashMap;

/// Refinement stops at this many triangles (bounds memory and time on huge inputs).
const MAX_REFINED_TRIANGLES: usize = 400_000;

/// How a shell is turned into a solid.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ShellSolidOptions {
    /// Wall thickness of the solid, mm.
    pub thickness_mm: f64,
    /// Gap left between the object and the solid's inner face, mm.
    pub clearance_mm: f64,
    /// Grid spacing of the mesher (about the output edge length), mm; at most half the thickness.
    pub resolution_mm: f64,
    /// Radius over which the patch boundary is smoothed, mm (0 keeps the triangle staircase).
    pub smoothing: f64,
    /// Decimation to print resolution before the solid is checked (`None`: grid resolution).
    pub decimate: Option<DecimateOptions>,
}

impl ShellSolidOptions {
    /// The default options with this wall and clearance, and a grid fitted to the object: 1 mm
    /// up to 150 mm objects, then a 150th of the object's longest side (at most half the
    /// thickness), so a boot-sized shell stays within a few hundred thousand triangles.
    pub fn for_object(object: &Mesh, thickness_mm: f64, clearance_mm: f64) -> Self {
        let b = object.bbox();
        let longest = (0..3).map(|k| b.max[k] - b.min[k]).fold(0.0, f64::max);
        let resolution_mm = (longest / 150.0).max(1.0).min(0.5 * thickness_mm.max(0.0));
        // A multiple of 1/64 mm, so the level-set lattice is exact in binary and shells on one
        // target share its points (see `LatticeCache`).
        let resolution_mm = ((resolution_mm * 64.0).floor() / 64.0).max(resolution_mm.min(1.0 / 64.0));
        ShellSolidOptions { thickness_mm, clearance_mm, resolution_mm, ..Default::default() }
    }

    /// How far from the object (the boundary the cuts are taken round) a face of the level-set
    /// solid must lie for no later step to move or remove it, mm: the exact cuts reach the
    /// clearance plus a tenth of the resolution, out to the corners of the icosahedra round it
    /// (1/0.7947 of that, see `keepout::carve_hulls`), the push onto the clearance moves only
    /// vertices within it, decimation moves the surface by at most its deviation; a tenth of
    /// the resolution more as a margin.
    pub fn untouched_beyond_mm(&self) -> f64 {
        let deviation = self.decimate.as_ref().map_or(0.0, |d| d.max_deviation_mm);
        (self.clearance_mm + 0.1 * self.resolution_mm) / 0.7947 + deviation + 0.1 * self.resolution_mm
    }
}

impl Default for ShellSolidOptions {
    fn default() -> Self {
        ShellSolidOptions {
            thickness_mm: 3.0,
            clearance_mm: 0.2,
            resolution_mm: 1.0,
            smoothing: 3.0,
            decimate: Some(DecimateOptions::default()),
        }
    }
}

/// Why a shell could not be turned into (printable parts of) a solid.
#[derive(Debug, thiserror::Error)]
pub enum SolidError {
    /// The object mesh has no triangles or has non-finite coordinates.
    #[error("the object mesh is unusable: {0}; load it with mesh::io::load, which rejects such meshes")]
    BadObject(String),
    /// No triangle was chosen.
    #[error("the shell is empty: choose at least one triangle of the object")]
    EmptyShell,
    /// A chosen triangle index does not exist.
    #[error("shell triangle {index} does not exist: the object has {triangles} triangles")]
    TriangleOutOfRange {
        /// The bad index.
        index: usize,
        /// Triangles of the object.
        triangles: usize,
    },
    /// An option is out of range.
    #[error("option {name} = {value} is invalid: {fix}")]
    BadOption {
        /// The option's name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What would be valid.
        fix: String,
    },
    /// The mesher produced nothing (the smoothed patch vanished).
    #[error("the shell solid came out empty: the patch is too small or too thin for smoothing {smoothing} mm; choose more triangles or reduce the smoothing")]
    Vanished {
        /// The smoothing radius used.
        smoothing: f64,
    },
    /// The result is not a printable solid.
    #[error("the shell solid is not printable ({0}); try a finer resolution_mm")]
    NotPrintable(String),
    /// A manifold operation failed.
    #[error(transparent)]
    Geometry(#[from] ManifoldError),
    /// A check on the level-set solid (see [`FineCheck`]) found a failure no later step mends.
    #[error("{0}")]
    Rejected(String),
    /// A split plane is unusable.
    #[error("split plane is invalid: {0}")]
    BadPlane(String),
    /// The plane does not cut the solid into two parts.
    #[error("the plane does not cut the solid into two parts ({0}); move the plane through the shell")]
    PlaneMissesSolid(String),
    /// A part has no collision-free way off the object.
    #[error("split part {part} cannot be removed: no tested direction in its half-space lets it slide off the object ({tried} directions tried); choose another split plane")]
    PartStuck {
        /// Index of the part (0: the plane normal's side).
        part: usize,
        /// Directions tried.
        tried: usize,
    },
    /// No split plane gave parts that each come off the object.
    #[error("no split plane works ({tried} tried): {failures}; give split planes through the object's widest section")]
    NoSplitPlane {
        /// Planes tried.
        tried: usize,
        /// Why each plane failed.
        failures: super::split::PlaneFailures,
    },
}

/// A thickened shell at print resolution, with what its construction measured.
#[derive(Clone, Debug)]
pub struct ShellSolid {
    /// The watertight solid (decimated when the options ask for it), world mm.
    pub mesh: Mesh,
    /// What was measured while building it.
    pub stats: SolidStats,
}

/// Measurements of one thickening (see [`ShellSolid`]); lengths in mm, times in ms.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SolidStats {
    /// Grid spacing of the level set, mm.
    pub resolution_mm: f64,
    /// How far a level-set vertex may lie from the exact surface (root-finding tolerance), mm.
    pub vertex_tolerance_mm: f64,
    /// Triangles the level set produced (grid resolution).
    pub fine_triangles: usize,
    /// Triangles of the finished solid.
    pub triangles: usize,
    /// Measured two-sided deviation of the decimated surface from the level-set mesh, mm
    /// (0 when not decimated).
    pub decimation_deviation_mm: f64,
    /// False when decimation was off or no decimation passed its checks.
    pub decimated: bool,
    /// True when the finished solid has more than `DecimateOptions::max_triangles` triangles:
    /// no mesh within the limit kept the deviation (the finer one that did, or the grid mesh,
    /// is printed), or the exact cuts around unresolved features added triangles beyond it.
    /// False within the limit, or when decimation was off.
    #[serde(default)]
    pub over_triangle_limit: bool,
    /// Rounds of exact cuts around features the grid could not resolve.
    pub carve_rounds: usize,
    /// Wall-clock time of the thickening, ms.
    pub thicken_ms: f64,
}

/// A step of one thickening, reported to a progress callback (see [`solidify_candidate_with`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ThickenStep {
    /// Refining the surface near the patch boundary and building the distance trees.
    Preparing,
    /// Meshing the level set.
    LevelSet,
    /// Decimating to print resolution.
    Decimating,
    /// Checking for and cutting around unresolved features.
    Carving,
    /// Final clean-up and mesh checks.
    Finishing,
}

impl ThickenStep {
    /// Number of steps (for a progress bar's length).
    pub const COUNT: u64 = 5;

    /// Position of the step, from 0.
    pub fn index(self) -> u64 {
        self as u64
    }

    /// A short label.
    pub fn label(self) -> &'static str {
        match self {
            ThickenStep::Preparing => "preparing",
            ThickenStep::LevelSet => "level set",
            ThickenStep::Decimating => "decimating",
            ThickenStep::Carving => "carving",
            ThickenStep::Finishing => "finishing",
        }
    }
}

/// A smooth function on the object surface: signed distance (mm) to the patch boundary,
/// positive inside the patch, one value per welded vertex, plus per triangle its linear
/// interpolant (extended to the whole plane) for the blend in space ([`SurfaceRegion::in_space`]).
pub(crate) struct SurfaceRegion {
    /// Welded vertex id of every corner of every object triangle.
    corner_ids: Vec<[u32; 3]>,
    /// Value per welded vertex.
    values: Vec<f64>,
    /// Per triangle: value at its first corner and in-plane gradient (length at most 2).
    linear: Vec<(f64, Vector3<f64>)>,
    /// Per triangle: area.
    areas: Vec<f64>,
    /// The steepest in-plane gradient of the interpolants (at most 2).
    max_gradient: f64,
}

/// The region's triangles as [`SurfaceRegion::in_space`] reads them, in the leaf order of the
/// surface's tree, so the triangles of one leaf are read from one stretch of memory (the blend
/// sums some 70 triangles per call, hundreds of thousands of calls per shell).
pub(crate) struct BlendFaces<'b> {
    bvh: &'b TriangleBvh,
    faces: Vec<BlendFace>,
}

/// One triangle of [`BlendFaces`].
struct BlendFace {
    normal: Vector3<f64>,
    area: f64,
    /// The region's linear interpolant on the triangle: its value at the first corner and its
    /// in-plane gradient.
    value: f64,
    gradient: Vector3<f64>,
    first_corner: Point3<f64>,
}

/// Neighbourhood of the blend in space, as a multiple of the distance to the surface.
const BLEND_REACH: f64 = 1.5;

impl SurfaceRegion {
    /// Builds the region from a triangle set; `smoothing` is the radius (mm) of the smoothing.
    /// Vertices farther than `keep_beyond` mm (along the surface) from the patch boundary keep
    /// their exact distance: the diffusion only runs in the band where the rim is shaped.
    pub(crate) fn new(object: &Mesh, shell: &[usize], smoothing: f64, keep_beyond: f64) -> Self {
        let (vid, nv) = object.position_ids();
        let mut pos = vec![Point3::origin(); nv];
        for (i, p) in object.vertices.iter().enumerate() {
            pos[vid[i] as usize] = *p;
        }
        let corner_ids: Vec<[u32; 3]> =
            object.triangles.iter().map(|t| [vid[t[0] as usize], vid[t[1] as usize], vid[t[2] as usize]]).collect();
        let mut in_patch = vec![false; object.triangles.len()];
        for &t in shell {
            in_patch[t] = true;
        }
        // Per vertex: touches a patch triangle / touches a non-patch triangle.
        let mut touches = vec![(false, false); nv];
        let mut adj: Vec<Vec<u32>> = vec![Vec::new(); nv];
        for (t, c) in corner_ids.iter().enumerate() {
            for k in 0..3 {
                let v = c[k] as usize;
                if in_patch[t] {
                    touches[v].0 = true;
                } else {
                    touches[v].1 = true;
                }
                let w = c[(k + 1) % 3];
                adj[v].push(w);
                adj[w as usize].push(c[k]);
            }
        }
        for a in &mut adj {
            a.sort_unstable();
            a.dedup();
        }
        let boundary: Vec<bool> = touches.iter().map(|&(inside, outside)| inside && outside).collect();
        let dist = crate::mesh::graph::edge_distances(&pos, &adj, &boundary);
        // Vertices in components without a boundary: wholly inside or outside the patch.
        let far = 1e6;
        let mut values: Vec<f64> = (0..nv)
            .map(|v| {
                let d = if dist[v].is_finite() { dist[v] } else { far };
                if touches[v].0 && !touches[v].1 {
                    d
                } else if touches[v].0 {
                    0.0
                } else {
                    -d
                }
            })
            .collect();
        let raw = values.clone();
        // Intrinsic (cotangent) diffusion: straight boundaries stay put whatever the triangle
        // sizes; jagged and sharply curved ones are rounded over about the smoothing radius.
        if smoothing > 0.0 {
            let keep = keep_beyond.max(2.0 * smoothing);
            let fixed: Vec<bool> = values.iter().map(|v| v.abs() >= 0.5 * far || v.abs() > keep).collect();
            values = super::smooth::diffuse(&pos, &corner_ids, &values, &fixed, 0.5 * smoothing * smoothing);
        }
        // Smoothing only ever shrinks the patch: the chosen triangles were checked not to block
        // the object's free motions, a larger region might.
        for (v, r) in values.iter_mut().zip(&raw) {
            *v = v.min(*r);
        }
        let mut linear = Vec::with_capacity(corner_ids.len());
        let mut areas = Vec::with_capacity(corner_ids.len());
        for c in &corner_ids {
            let p = [pos[c[0] as usize], pos[c[1] as usize], pos[c[2] as usize]];
            let f = [values[c[0] as usize], values[c[1] as usize], values[c[2] as usize]];
            let n2 = (p[1] - p[0]).cross(&(p[2] - p[0]));
            let a2 = n2.norm();
            let mut grad = Vector3::zeros();
            if a2 > 1e-12 && f.iter().all(|x| x.abs() < 0.5 * far) {
                let n = n2 / a2;
                for k in 0..3 {
                    let e = p[(k + 2) % 3] - p[(k + 1) % 3];
                    grad += n.cross(&e) * (f[k] / a2);
                }
                let g = grad.norm();
                if g > 2.0 {
                    grad *= 2.0 / g;
                }
            }
            linear.push((f[0], grad));
            areas.push(0.5 * a2);
        }
        let max_gradient = linear.iter().map(|(_, g)| g.norm()).fold(0.0, f64::max);
        SurfaceRegion { corner_ids, values, linear, areas, max_gradient }
    }

    /// The region value at a point `p` off the surface, `nearest` being its nearest surface point:
    /// the mean over the triangles within [`BLEND_REACH`] times the distance that face `p` (it lies
    /// in front of their plane) of each one's linear interpolant at the projection of `p`, or,
    /// when the projection misses the triangle, at the projection mirrored about the triangle's
    /// closest point (so a point beyond an edge reads the value as far inside), weighted by how
    /// directly the triangle faces `p`, its nearness and its area (capped at the ball's
    /// cross-section). Over a smooth
    /// surface this is about the value at the nearest point, so the cut `g = 0` stands normal to
    /// the surface; in the wedge outside a crease, where the nearest point is the same for a
    /// whole range of directions, the faces on both sides contribute and the cut bisects the
    /// wedge instead of being undetermined. Continuous in `p`.
    pub(crate) fn in_space(&self, faces: &BlendFaces, p: &Point3<f64>, nearest: &Nearest) -> f64 {
        let d0 = nearest.distance;
        let at_nearest = self.at(nearest.triangle, &nearest.bary);
        if d0 <= 1e-9 {
            return at_nearest;
        }
        let reach = BLEND_REACH * d0;
        let inv_reach4 = reach.powi(-4);
        let (mut sw, mut swg) = (0.0, 0.0);
        let r2 = reach * reach;
        // A triangle contributes only when `p` lies in front of its plane, nearer than the
        // reach: both read from the plane (the closest point lies in it), before that point is
        // computed.
        let in_front = |slot: usize| {
            let face = &faces.faces[slot];
            let facing = face.normal.dot(&(p - face.first_corner));
            facing > 0.0 && facing * facing < r2
        };
        faces.bvh.for_each_slot_within_where(p, reach, in_front, |slot, q, d2| {
            let face = &faces.faces[slot];
            // The cosine's sign and square, and the falloff, from the squared distance alone
            // (no root or division per triangle beyond these).
            let facing = face.normal.dot(&(p - q));
            if facing <= 0.0 {
                return;
            }
            let d2 = d2.max(1e-24);
            let falloff = 1.0 / (d2 * d2) - inv_reach4;
            if falloff <= 0.0 {
                return;
            }
            let cos2 = facing * facing / d2;
            let w = cos2 * falloff * face.area.min(std::f64::consts::PI * (reach * reach - d2));
            sw += w;
            // The interpolant at the closest point mirrored back from the projection of `p`
            // (the projection itself when it falls inside the triangle).
            let mirrored = q.coords * 2.0 - p.coords;
            swg += w * (face.value + face.gradient.dot(&(mirrored - face.first_corner.coords)));
        });
        if sw > 0.0 {
            swg / sw
        } else {
            at_nearest
        }
    }

    /// What [`Self::in_space`] reads of every triangle of `surface` (the mesh the region was
    /// built on, whose tree `bvh` is), in the tree's leaf order.
    pub(crate) fn blend_faces<'b>(&self, surface: &Mesh, bvh: &'b TriangleBvh) -> BlendFaces<'b> {
        let faces = bvh
            .leaf_order()
            .iter()
            .map(|&t| {
                let t = t as usize;
                let (value, gradient) = self.linear[t];
                BlendFace { normal: bvh.face_normal(t), area: self.areas[t], value, gradient, first_corner: surface.vertices[surface.triangles[t][0] as usize] }
            })
            .collect();
        BlendFaces { bvh, faces }
    }

    /// The value at a point of triangle `t` with barycentric coordinates `bary`.
    pub(crate) fn at(&self, t: usize, bary: &[f64; 3]) -> f64 {
        let c = &self.corner_ids[t];
        bary[0] * self.values[c[0] as usize] + bary[1] * self.values[c[1] as usize] + bary[2] * self.values[c[2] as usize]
    }

    /// True when some corner of triangle `t` lies in the (smoothed) region.
    pub(crate) fn touches(&self, t: usize) -> bool {
        self.corner_ids[t].iter().any(|&v| self.values[v as usize] > 0.0)
    }
}

fn check_inputs(object: &Mesh, shell: &[usize], opts: &ShellSolidOptions) -> Result<(), SolidError> {
    if object.triangles.is_empty() {
        return Err(SolidError::BadObject("it has no triangles".into()));
    }
    if object.vertices.iter().any(|p| !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite())) {
        return Err(SolidError::BadObject("it has NaN or infinite coordinates".into()));
    }
    if let Some(&bad) = object.triangles.iter().flatten().find(|&&i| i as usize >= object.vertices.len()) {
        return Err(SolidError::BadObject(format!("vertex index {bad} is out of range")));
    }
    if shell.is_empty() {
        return Err(SolidError::EmptyShell);
    }
    if let Some(&index) = shell.iter().find(|&&t| t >= object.triangles.len()) {
        return Err(SolidError::TriangleOutOfRange { index, triangles: object.triangles.len() });
    }
    let t = opts.thickness_mm;
    if !(t.is_finite() && t > 0.0) {
        return Err(SolidError::BadOption { name: "thickness_mm", value: t, fix: "must be a positive length".into() });
    }
    let c = opts.clearance_mm;
    if !(c.is_finite() && c >= 0.0) {
        return Err(SolidError::BadOption { name: "clearance_mm", value: c, fix: "must be zero or positive".into() });
    }
    let r = opts.resolution_mm;
    if !(r.is_finite() && r > 0.0 && r <= 0.5 * t) {
        return Err(SolidError::BadOption {
            name: "resolution_mm",
            value: r,
            fix: format!("must be positive and at most half the thickness ({} mm)", 0.5 * t),
        });
    }
    let s = opts.smoothing;
    if !(s.is_finite() && s >= 0.0) {
        return Err(SolidError::BadOption { name: "smoothing", value: s, fix: "must be zero or a positive radius in mm".into() });
    }
    Ok(())
}

/// Thickens the shell `shell_triangles` (indices into `object.triangles`) into a watertight
/// solid lying between `clearance_mm` and `clearance_mm + thickness_mm` from the object's
/// surface over the smoothed patch (which never extends past the chosen triangles). `object`
/// should be closed and outward-oriented; where it crosses itself (scans) the inside test counts
/// windings. Places the grid could not resolve are cut clear with exact convex pieces
/// ([`super::keepout`]) and vertices short of the clearance pushed out onto it. Components smaller than 2 % of the largest are
/// dropped; the cavity of a shell wrapping the object fully is kept.
pub fn solidify(object: &Mesh, shell_triangles: &[usize], opts: &ShellSolidOptions) -> Result<Mesh, SolidError> {
    solidify_measured(object, shell_triangles, opts).map(|s| s.mesh)
}

/// [`solidify`], with what the thickening measured (grid and print triangle counts, measured
/// decimation deviation).
pub fn solidify_measured(object: &Mesh, shell_triangles: &[usize], opts: &ShellSolidOptions) -> Result<ShellSolid, SolidError> {
    check_inputs(object, shell_triangles, opts)?;
    let prepared = PreparedTarget::new(object, None, &[shell_triangles], opts);
    solidify_on(&prepared, shell_triangles, opts, &|_| {}, None)
}

/// [`solidify`] for a shell on the extrusion target `target` of `object` along `direction`
/// (see [`super::targets`]): an open surface, so "inside" is decided exactly as "inside the
/// region the object sweeps while leaving along `direction`" ([`super::distance`]).
pub fn solidify_on_extrusion(
    target: &Mesh,
    object: &Mesh,
    direction: &Vector3<f64>,
    shell_triangles: &[usize],
    opts: &ShellSolidOptions,
) -> Result<Mesh, SolidError> {
    let d = sweep_direction(object, direction)?;
    check_inputs(target, shell_triangles, opts)?;
    let prepared = PreparedTarget::new(target, Some((object, d)), &[shell_triangles], opts);
    solidify_on(&prepared, shell_triangles, opts, &|_| {}, None).map(|s| s.mesh)
}

fn sweep_direction(object: &Mesh, direction: &Vector3<f64>) -> Result<Vector3<f64>, SolidError> {
    if object.triangles.is_empty() {
        return Err(SolidError::BadObject("it has no triangles".into()));
    }
    direction.try_normalize(1e-12).filter(|d| d.iter().all(|x| x.is_finite())).ok_or_else(|| SolidError::BadOption {
        name: "direction",
        value: direction.norm(),
        fix: "must be a finite non-zero vector".into(),
    })
}

/// Thickens a designed shell (world mm) of `object`: on its own target, with the extrusion
/// target's exact inside test when the shell lies on it.
pub fn solidify_candidate(object: &Mesh, shell: &super::ShellCandidate, opts: &ShellSolidOptions) -> Result<Mesh, SolidError> {
    let prepared = PreparedTarget::for_shells(object, std::slice::from_ref(shell), opts)?;
    solidify_candidate_with(&prepared, shell, opts, &|_| {}, None).map(|s| s.mesh)
}

/// [`solidify_candidate`] on targets prepared once for all shells of an object
/// ([`PreparedTarget::for_shells`]), with its measurements, calling `on_step` as each step
/// starts (for a progress bar) and `check_fine`, when given, on the level-set solid (see
/// [`FineCheck`]).
pub fn solidify_candidate_with(
    prepared: &[PreparedTarget<'_>],
    shell: &super::ShellCandidate,
    opts: &ShellSolidOptions,
    on_step: &(dyn Fn(ThickenStep) + Sync),
    check_fine: Option<&FineCheck<'_>>,
) -> Result<ShellSolid, SolidError> {
    check_inputs(&shell.target_mesh, &shell.triangles, opts)?;
    let target = prepared.iter().find(|p| p.serves(shell)).ok_or_else(|| {
        SolidError::BadObject("no prepared target matches the shell's target mesh (prepare the targets from the same shells)".into())
    })?;
    solidify_on(target, &shell.triangles, opts, on_step, check_fine)
}

/// A check of the level-set solid (crumbs dropped, before it is decimated and cut) for a
/// failure that no later step can mend. It is given the faces no later step moves or removes
/// (see [`untouched_faces`]); a message rejects the solid there ([`SolidError::Rejected`]) and
/// saves the costly steps, `None` goes on.
pub type FineCheck<'a> = dyn Fn(&Mesh) -> Option<String> + Sync + 'a;

/// The triangles of `mesh` (sharing its vertices) that lie wholly farther than `reach` from
/// the boundary the cuts are taken round (`bvh`: the target and, for an extrusion, the rest of
/// the swept region's boundary), on either side of it: every point of a face is within its
/// longest edge of a corner, so the nearest corner's distance less that edge bounds it.
fn untouched_faces(bvh: &TargetDistance, mesh: &Mesh, reach: f64) -> Mesh {
    use rayon::prelude::*;
    let edge = |t: usize| {
        let c = mesh.corners(t);
        (c[1] - c[0]).norm().max((c[2] - c[1]).norm()).max((c[0] - c[2]).norm())
    };
    let longest = (0..mesh.triangles.len()).map(edge).fold(0.0, f64::max);
    let dist: Vec<f64> = mesh.vertices.par_iter().map(|p| bvh.signed(p, reach + longest).map_or(f64::INFINITY, f64::abs)).collect();
    let far = |t: usize| mesh.triangles[t].iter().map(|&v| dist[v as usize]).fold(f64::INFINITY, f64::min) - edge(t) > reach;
    Mesh { vertices: mesh.vertices.clone(), triangles: (0..mesh.triangles.len()).filter(|&t| far(t)).map(|t| mesh.triangles[t]).collect() }
}

/// What every shell thickened on one target shares: the target refined once near all their
/// boundaries, its distance trees (built once), and a cache of the distance queries on the
/// level-set lattice, which every shell's level set samples at the same points. (Each shell's
/// region lives on a refinement near its own border, [`OwnSurface`], so a shell's solid is the
/// same whichever other shells share its target.)
pub struct PreparedTarget<'a> {
    /// The target mesh the shells index into.
    source: &'a Mesh,
    /// The direction of the swept region, for an extrusion target.
    sweep: Option<Vector3<f64>>,
    /// Per triangle of the refined surface (whose tree `dist` holds), the source triangle it
    /// lies in.
    parent: Vec<u32>,
    /// Distances to the refined surface (for the checks and cuts, which name its pieces).
    dist: TargetDistance<'a>,
    /// Distances to the source mesh itself, for the level sets' queries: the same surface
    /// (the refinement only splits triangles in their planes), in a tenth to a twentieth of
    /// the triangles, so each query visits fewer of them; the shell's region is then read on
    /// its own refinement through the source triangle ([`OwnSurface::locate`]).
    source_dist: TargetDistance<'a>,
    /// The level sets' distance queries on the lattice, naming source triangles.
    cache: Option<LatticeCache>,
}

impl<'a> PreparedTarget<'a> {
    /// Prepares `target` (with the swept region of an object along a unit direction, for an
    /// extrusion target) for the shells `shells` (triangle lists into `target`).
    fn new(target: &'a Mesh, swept: Option<(&'a Mesh, Vector3<f64>)>, shells: &[&[usize]], opts: &ShellSolidOptions) -> Self {
        let trace = std::env::var_os("AUTOCONNECT_TRACE").is_some();
        let t0 = std::time::Instant::now();
        let (surface, parent) = refine_for_region(target, shells, opts);
        let source_dist = match swept {
            None => TargetDistance::closed(target),
            Some((obj, d)) => TargetDistance::swept(target, obj, &d, 2.0 * (opts.clearance_mm + opts.thickness_mm) + 4.0 * opts.resolution_mm),
        };
        let dist = source_dist.for_surface(&surface);
        let cache = LatticeCache::new(&surface.bbox(), opts);
        if trace {
            eprintln!(
                "[thicken] prepared target: {} -> {} tris for {} shell(s), lattice cache {}: {:.0} ms",
                target.triangles.len(),
                surface.triangles.len(),
                shells.len(),
                cache.as_ref().map_or("off".to_string(), |c| format!("over {} points", c.points())),
                t0.elapsed().as_secs_f64() * 1e3
            );
        }
        PreparedTarget { source: target, sweep: swept.map(|s| s.1), parent, dist, source_dist, cache }
    }

    /// One prepared target per distinct target among `shells` (world mm) of `object`.
    pub fn for_shells(object: &'a Mesh, shells: &'a [super::ShellCandidate], opts: &ShellSolidOptions) -> Result<Vec<Self>, SolidError> {
        let mut groups: Vec<(&'a super::ShellCandidate, Vec<&'a [usize]>)> = Vec::new();
        for s in shells {
            check_inputs(&s.target_mesh, &s.triangles, opts)?;
            match groups.iter_mut().find(|(first, _)| same_target(first, s)) {
                Some((_, list)) => list.push(&s.triangles),
                None => groups.push((s, vec![&s.triangles])),
            }
        }
        use rayon::prelude::*;
        groups
            .par_iter()
            .map(|(first, list)| {
                let swept = match first.sweep_direction {
                    Some(d) => Some((object, sweep_direction(object, &d)?)),
                    None => None,
                };
                Ok(PreparedTarget::new(&first.target_mesh, swept, list, opts))
            })
            .collect()
    }

    /// True when `shell` lies on this target.
    fn serves(&self, shell: &super::ShellCandidate) -> bool {
        let same_sweep = match (self.sweep, shell.sweep_direction) {
            (None, None) => true,
            (Some(a), Some(b)) => b.try_normalize(1e-12).is_some_and(|b| (a - b).norm() < 1e-12),
            _ => false,
        };
        same_sweep && (std::ptr::eq(self.source, &shell.target_mesh) || *self.source == shell.target_mesh)
    }

    /// The target refined near the border of `shell` (source triangles) alone, for that
    /// shell's region (see [`OwnSurface`]).
    fn own_surface(&self, shell: &[usize], opts: &ShellSolidOptions) -> OwnSurface {
        let (mesh, parent) = refine_for_region(self.source, &[shell], opts);
        let mut start = vec![0u32; self.source.triangles.len() + 1];
        for &p in &parent {
            start[p as usize + 1] += 1;
        }
        for k in 1..start.len() {
            start[k] += start[k - 1];
        }
        let mut fill = start.clone();
        let mut pieces = vec![0u32; parent.len()];
        for (t, &p) in parent.iter().enumerate() {
            pieces[fill[p as usize] as usize] = t as u32;
            fill[p as usize] += 1;
        }
        let mut member = vec![false; self.source.triangles.len()];
        shell.iter().for_each(|&t| member[t] = true);
        let patch = (0..parent.len()).filter(|&t| member[parent[t] as usize]).collect();
        let bvh = TriangleBvh::new(&mesh);
        OwnSurface { mesh, bvh, start, pieces, patch }
    }
}

/// One shell's own refinement of its target: the source triangles split near this shell's
/// border only. The shared refinement ([`PreparedTarget`], split near every shell's border so
/// that one cache of distance queries serves them all) has about three times the triangles
/// near any one shell where the shells overlap, and the region's blend in space sums over
/// every triangle near a point: the region lives on this mesh instead, and a point found on
/// the shared surface is located in this one through the source triangle both split.
struct OwnSurface {
    mesh: Mesh,
    bvh: TriangleBvh,
    /// Per source triangle `p`, its pieces here are `pieces[start[p]..start[p + 1]]`.
    start: Vec<u32>,
    pieces: Vec<u32>,
    /// The pieces of the shell's triangles.
    patch: Vec<usize>,
}

impl OwnSurface {
    /// The piece of source triangle `parent` that holds `x` (a point of that source triangle)
    /// and `x`'s barycentric coordinates in it: the first piece within [`ON_PIECE_MM`] of `x`
    /// (the pieces lie in their source triangle's plane, so the one holding `x` is at distance
    /// zero up to rounding), else the nearest.
    fn locate(&self, parent: usize, x: &Point3<f64>) -> (usize, [f64; 3]) {
        let mut best = (0, [1.0, 0.0, 0.0], f64::INFINITY);
        for &t in &self.pieces[self.start[parent] as usize..self.start[parent + 1] as usize] {
            let (q, bary, _) = closest_on_triangle(x, &self.mesh.corners(t as usize));
            let d2 = (q - x).norm_squared();
            if d2 < best.2 {
                best = (t as usize, bary, d2);
            }
            // Without this stop every piece was tried (exact zero is rare in floating point):
            // mug shell 0 took 32.3 s instead of 28.6 s.
            if d2 <= ON_PIECE_MM * ON_PIECE_MM {
                break;
            }
        }
        (best.0, best.1)
    }
}

/// How near a piece of a source triangle a point of that triangle must be to lie on it, mm
/// (splitting leaves the pieces' corners within about 1e-13 mm of the source plane).
const ON_PIECE_MM: f64 = 1e-9;

/// The target split near the borders of `shells` for the region's smoothing (edges of half
/// the smoothing radius, at least the grid spacing, within twice that radius of a border),
/// with each piece's source triangle; the target itself without smoothing.
fn refine_for_region(target: &Mesh, shells: &[&[usize]], opts: &ShellSolidOptions) -> (Mesh, Vec<u32>) {
    if opts.smoothing > 0.0 {
        let edge = (0.5 * opts.smoothing).max(opts.resolution_mm);
        let r = refine_near_boundaries(target, shells, edge, 2.0 * opts.smoothing + edge, MAX_REFINED_TRIANGLES);
        (r.mesh, r.parent)
    } else {
        (target.clone(), (0..target.triangles.len() as u32).collect())
    }
}

fn same_target(a: &super::ShellCandidate, b: &super::ShellCandidate) -> bool {
    let sweep = match (a.sweep_direction, b.sweep_direction) {
        (None, None) => true,
        (Some(x), Some(y)) => x == y,
        _ => false,
    };
    sweep && a.target == b.target && a.target_mesh == b.target_mesh
}

/// A lazily filled record of the distance queries at the points of the level-set lattice (the
/// multiples of the grid spacing and the cell centres between them, in world coordinates): one
/// shell's level set computes a point's nearest target point, side and distance, and every
/// later shell on the same target reads it back. Off-lattice points (the mesher's root finding,
/// shifted grids) are computed directly.
struct LatticeCache {
    spacing: f64,
    /// Lattice index of the first point per axis.
    lo: [i64; 3],
    dims: [usize; 3],
    /// Blocks per axis (`dims` divided by [`CACHE_BLOCK`], rounded up).
    blocks_per_axis: [usize; 3],
    /// One slot per block of `CACHE_BLOCK`^3 corner points and their cell centres, x-major,
    /// allocated the first time one of its points is asked for: shells probe only a band around
    /// their patches, so the rest of the box is never stored (on the mug job, 30-37 % of it).
    blocks: Vec<std::sync::OnceLock<Box<[std::sync::OnceLock<Probe>]>>>,
}

/// Lattice points per block edge of a [`LatticeCache`] (a block holds 2 * 4^3 probes, 3 KB).
const CACHE_BLOCK: usize = 4;

impl Drop for LatticeCache {
    /// Under `AUTOCONNECT_TRACE`, tells how much of the box the shells needed.
    fn drop(&mut self) {
        if std::env::var_os("AUTOCONNECT_TRACE").is_some() {
            eprintln!("[thicken] lattice cache: {} of {} points stored", self.stored_points(), self.points());
        }
    }
}

/// A cached distance query (see [`LatticeCache`]).
#[derive(Clone, Copy, Debug)]
struct Probe {
    /// Nearest triangle of the source mesh within reach, or `u32::MAX` when none.
    triangle: u32,
    bary: [f32; 2],
    /// Distance to the nearest target point.
    distance: f32,
    /// Distance to the whole boundary when outside, NaN when inside.
    phi: f32,
}

/// Most lattice points a cache may cover (about 24 bytes each where probed).
const MAX_CACHE_POINTS: usize = 12_000_000;

impl LatticeCache {
    /// A cache over `bounds` grown by the field's reach, or `None` when the spacing is not a
    /// multiple of 1/64 mm (the lattice would not be exact in binary) or it would be too big.
    fn new(bounds: &Aabb, opts: &ShellSolidOptions) -> Option<Self> {
        let h = opts.resolution_mm;
        if bounds.is_empty() || (h * 64.0).fract() != 0.0 {
            return None;
        }
        let grow = opts.clearance_mm + opts.thickness_mm + 4.0 * h;
        let lo = [0, 1, 2].map(|k| ((bounds.min[k] - grow) / h).floor() as i64);
        let hi = [0, 1, 2].map(|k| ((bounds.max[k] + grow) / h).ceil() as i64);
        let dims = [0, 1, 2].map(|k| (hi[k] - lo[k] + 1) as usize);
        if 2 * dims[0] * dims[1] * dims[2] > MAX_CACHE_POINTS {
            return None;
        }
        let blocks_per_axis = dims.map(|d| d.div_ceil(CACHE_BLOCK));
        let mut blocks = Vec::new();
        blocks.resize_with(blocks_per_axis.iter().product(), std::sync::OnceLock::new);
        Some(LatticeCache { spacing: h, lo, dims, blocks_per_axis, blocks })
    }

    /// Points of the lattice the cache covers (corner points and cell centres).
    fn points(&self) -> usize {
        2 * self.dims.iter().product::<usize>()
    }

    /// Points whose block has been allocated so far.
    fn stored_points(&self) -> usize {
        self.blocks.iter().filter(|b| b.get().is_some()).count() * 2 * CACHE_BLOCK.pow(3)
    }

    /// The block slot and the index within the block of the point `i` (per-axis indices from
    /// `lo`) of parity `odd` (0 corner, 1 cell centre), or `None` outside the cache.
    fn locate(&self, i: [i64; 3], odd: usize) -> Option<(usize, usize)> {
        let (mut block, mut within) = (0usize, 0usize);
        for k in 0..3 {
            if i[k] < 0 || i[k] as usize >= self.dims[k] {
                return None;
            }
            let i = i[k] as usize;
            block = block * self.blocks_per_axis[k] + i / CACHE_BLOCK;
            within = within * CACHE_BLOCK + i % CACHE_BLOCK;
        }
        Some((block, odd * CACHE_BLOCK.pow(3) + within))
    }

    /// The cell of the lattice point within a millionth of a spacing of `p`, and that lattice
    /// point exactly, or `None` when `p` is off the lattice or outside. A cell's probe is always
    /// computed at its exact lattice point, so what it holds does not depend on which of the
    /// mesher's nearly coincident points reached it first (shells on one target are thickened in
    /// parallel and share the cache).
    fn cell(&self, p: &Point3<f64>) -> Option<(&std::sync::OnceLock<Probe>, Point3<f64>)> {
        let mut twice = [0i64; 3];
        for k in 0..3 {
            let h = 2.0 * p[k] / self.spacing;
            let r = h.round();
            if (h - r).abs() > 1e-6 {
                return None;
            }
            twice[k] = r as i64;
        }
        let odd = twice[0].rem_euclid(2);
        if twice.iter().any(|t| t.rem_euclid(2) != odd) {
            return None;
        }
        // A cell centre at i - 1/2 is stored under i.
        let i = [0, 1, 2].map(|k| (twice[k] + odd).div_euclid(2) - self.lo[k]);
        let (block, within) = self.locate(i, odd as usize)?;
        let block = self.blocks[block].get_or_init(|| {
            let mut probes = Vec::new();
            probes.resize_with(2 * CACHE_BLOCK.pow(3), std::sync::OnceLock::new);
            probes.into_boxed_slice()
        });
        let exact = Point3::from(Vector3::from(twice.map(|t| t as f64 * 0.5 * self.spacing)));
        Some((&block[within], exact))
    }

    /// The nearest target triangle already found for a corner point of the lattice next to
    /// `p` (the one `p` rounds to, or one step from it along an axis), if any: a hint that lets
    /// the distance query at `p` skip most of the tree (the answer does not depend on it).
    fn known_triangle_near(&self, p: &Point3<f64>) -> Option<usize> {
        let base: [i64; 3] = [0, 1, 2].map(|k| (p[k] / self.spacing).round() as i64 - self.lo[k]);
        let steps = [[0, 0, 0], [0, 0, -1], [0, -1, 0], [-1, 0, 0], [0, 0, 1], [0, 1, 0], [1, 0, 0]];
        steps.iter().find_map(|d| {
            let (block, within) = self.locate([0, 1, 2].map(|k| base[k] + d[k]), 0)?;
            let probe = self.blocks[block].get()?[within].get()?;
            (probe.triangle != u32::MAX).then_some(probe.triangle as usize)
        })
    }

    /// Snaps `bounds` outwards onto the lattice, so a level set over them samples its points.
    fn snap(&self, bounds: &Aabb) -> Aabb {
        let h = self.spacing;
        Aabb {
            min: Point3::from(bounds.min.coords.map(|x| (x / h).floor() * h)),
            max: Point3::from(bounds.max.coords.map(|x| (x / h).ceil() * h)),
        }
    }
}

/// Thickens `shell_triangles` (into the prepared target's source mesh).
fn solidify_on(
    prepared: &PreparedTarget<'_>,
    shell_triangles: &[usize],
    opts: &ShellSolidOptions,
    on_step: &(dyn Fn(ThickenStep) + Sync),
    check_fine: Option<&FineCheck<'_>>,
) -> Result<ShellSolid, SolidError> {
    on_step(ThickenStep::Preparing);
    let trace = std::env::var_os("AUTOCONNECT_TRACE").is_some();
    let t0 = std::time::Instant::now();
    // Each step's time, and the process's peak memory so far (where /proc tells it).
    let lap = |what: &str| {
        if trace {
            eprintln!("[thicken] {what}: {:.0} ms, peak {} MB", t0.elapsed().as_secs_f64() * 1e3, crate::progress::peak_rss_kb() / 1024)
        }
    };
    let bvh = &prepared.dist;
    let own = prepared.own_surface(shell_triangles, opts);
    let region = SurfaceRegion::new(&own.mesh, &own.patch, opts.smoothing, 2.0 * (opts.clearance_mm + opts.thickness_mm) + 4.0 * opts.smoothing);
    lap("region");
    let mut stats = SolidStats {
        resolution_mm: opts.resolution_mm,
        vertex_tolerance_mm: vertex_tolerance(opts.clearance_mm),
        ..Default::default()
    };
    // Marching tetrahedra may snap two sheets onto one position where the field's zero sets
    // nearly touch (a manifold mesh by index, not by position, which slicers reject); such
    // coincidences depend on the grid, so a shifted grid is tried before giving up.
    let mut last = String::new();
    for shift in [0.0, 0.37, 0.61] {
        on_step(ThickenStep::LevelSet);
        let cache = if shift == 0.0 { prepared.cache.as_ref() } else { None };
        let fine = shell_level_set(cache, &region, prepared, &own, opts, shift * opts.resolution_mm)?;
        lap("level set");
        stats.fine_triangles = fine.num_tri();
        // Print resolution first: every later check and cut works on the mesh that is printed.
        let mut solid = match &opts.decimate {
            Some(d) => {
                on_step(ThickenStep::Decimating);
                // Sheets the mesher pinched onto one position are parted first, so the mesh is
                // manifold by position as well as by index before edges are collapsed.
                let mut m = drop_crumbs(&fine);
                // The grid mesh is not needed past this point; its manifold copy is freed now
                // rather than held through the decimation.
                drop(fine);
                unpinch(&mut m, 1e-3);
                lap("crumbs dropped");
                if let Some(why) = check_fine.and_then(|check| check(&untouched_faces(bvh, &m, opts.untouched_beyond_mm()))) {
                    lap("rejected before decimation");
                    return Err(SolidError::Rejected(why));
                }
                // No chord may come closer to the object than the checks below allow where
                // the grid mesh does not (`keepout::violations`, `verify::ClearanceReport::ok`).
                let out = decimate_clear_of(&m, d, &|mesh: &Mesh, tree: &TriangleBvh| keepout::violating_triangles(bvh, mesh, tree, 0.5 * opts.clearance_mm));
                stats.decimated = out.decimated;
                stats.decimation_deviation_mm = out.deviation_mm;
                lap(&format!("decimated {} -> {} tris, deviation {:.4} mm", out.fine_triangles, out.mesh.triangles.len(), out.deviation_mm));
                if out.mesh.is_empty() {
                    return Err(SolidError::Vanished { smoothing: opts.smoothing });
                }
                Solid::from_mesh(&out.mesh)?
            }
            None => fine,
        };
        on_step(ThickenStep::Carving);
        // Where the grid could not resolve the object (features thinner than a cell), cut the
        // clearance out of the solid with exact convex pieces.
        // The verification's bound (`verify::ClearanceReport::ok`): vertices are root-found onto
        // the clearance surface, so only chords across unresolved features fall short of it.
        let min_gap = 0.5 * opts.clearance_mm;
        stats.carve_rounds = 0;
        for round in 0..4 {
            let mesh = solid.to_mesh();
            let solid_tree = TriangleBvh::new(&mesh);
            let bad = keepout::violations(bvh, &mesh, &solid_tree, min_gap);
            lap(&format!("violations: {}", bad.len()));
            if bad.is_empty() {
                break;
            }
            // Exact cuts around the boundary triangles near each violation, reaching a little
            // farther each round; the clearance is widened by a tenth of the resolution so the
            // new cut faces do not land right on the bound.
            let radius = (1.5 + round as f64) * opts.resolution_mm + opts.clearance_mm;
            // Only the object's triangles the solid comes within three quarters of the
            // clearance of are cut around (more than `min_gap`, so none it leaves is a violation).
            let cut = keepout::Cut { clearance: opts.clearance_mm + 0.1 * opts.resolution_mm, near: 0.75 * opts.clearance_mm, radius };
            solid = keepout::carve_hulls(&solid, &solid_tree, bvh, &prepared.parent, &bad, cut)?;
            stats.carve_rounds = round + 1;
            if trace {
                lap(&format!("carved round {round} ({} tris)", solid.num_tri()));
            }
        }
        on_step(ThickenStep::Finishing);
        let mut mesh = drop_crumbs(&solid);
        if mesh.is_empty() {
            return Err(SolidError::Vanished { smoothing: opts.smoothing });
        }
        keepout::push_clear(bvh, &mut mesh, opts.clearance_mm);
        unpinch(&mut mesh, 1e-3);
        lap("pushed");
        match crate::mesh::check::inspect(&mesh).problems() {
            None => {
                stats.triangles = mesh.triangles.len();
                stats.over_triangle_limit = opts.decimate.as_ref().is_some_and(|d| stats.triangles > d.max_triangles);
                stats.thicken_ms = t0.elapsed().as_secs_f64() * 1e3;
                return Ok(ShellSolid { mesh, stats });
            }
            Some(p) => last = p,
        }
    }
    Err(SolidError::NotPrintable(last))
}

/// The solid without its crumbs: connected components whose volume is under 2 % of the largest
/// are dropped. Cavities (components of negative volume, the inner surface of a shell that wraps
/// the object fully) are kept when they are not crumbs themselves and lie within a kept
/// component's bounds.
fn drop_crumbs(solid: &Solid) -> Mesh {
    let parts: Vec<Solid> = solid.decompose();
    let biggest = parts.iter().map(|s| s.volume()).fold(0.0, f64::max);
    let kept: Vec<&Solid> = parts.iter().filter(|s| s.volume() > 0.0 && s.volume() >= 0.02 * biggest).collect();
    let mut mesh = Mesh::default();
    for p in &kept {
        mesh.append(&p.to_mesh());
    }
    for c in parts.iter().filter(|s| s.volume() < 0.0 && -s.volume() >= 0.02 * biggest) {
        let b = c.bounds();
        let inside = kept.iter().any(|k| {
            let kb = k.bounds();
            (0..3).all(|i| kb.min[i] <= b.min[i] && b.max[i] <= kb.max[i])
        });
        if inside {
            mesh.append(&c.to_mesh());
        }
    }
    mesh
}

/// Separates distinct vertices that sit at exactly the same position (sheets the mesher pinched
/// together at one point): each moves `offset` mm into its own solid, against the area-weighted
/// normal of its own incident triangles, so the mesh is manifold by position too, as STL
/// readers and slicers judge it. Into its own solid is away from the other sheet whichever way
/// they meet (two bodies touching, or one body's faces across a gap of zero width), where a move
/// along the surface can carry one sheet through the other when the two touch tangentially.
pub(crate) fn unpinch(mesh: &mut Mesh, offset: f64) {
    let mut by_pos: HashMap<[u64; 3], Vec<u32>> = HashMap::default();
    for (i, p) in mesh.vertices.iter().enumerate() {
        by_pos.entry(crate::mesh::position_key(p)).or_default().push(i as u32);
    }
    let shared: Vec<Vec<u32>> = by_pos.into_values().filter(|v| v.len() > 1).collect();
    if shared.is_empty() {
        return;
    }
    // Twice the area-weighted normal of each vertex's fan, and the centre of its triangles (the
    // fallback direction for a fan whose normals cancel).
    let mut normal = vec![Vector3::zeros(); mesh.vertices.len()];
    let mut centre = vec![(Vector3::zeros(), 0usize); mesh.vertices.len()];
    for t in 0..mesh.triangles.len() {
        let [a, b, c] = mesh.corners(t);
        let n = (b - a).cross(&(c - a));
        let bc = mesh.barycentre(t).coords;
        for &v in &mesh.triangles[t] {
            normal[v as usize] += n;
            centre[v as usize].0 += bc;
            centre[v as usize].1 += 1;
        }
    }
    for group in shared {
        for v in group {
            let p = mesh.vertices[v as usize];
            let inward = (-normal[v as usize]).try_normalize(1e-300).or_else(|| {
                let (sum, n) = centre[v as usize];
                (n > 0).then(|| (sum / n as f64 - p.coords).try_normalize(1e-12)).flatten()
            });
            if let Some(dir) = inward {
                mesh.vertices[v as usize] = p + dir * offset;
            }
        }
    }
}

/// How far (mm) a mesher's vertex may lie from the true surface: a tenth of the clearance
/// (within 5 um .. 50 um), so the inner face keeps the clearance at every vertex.
pub(crate) fn vertex_tolerance(clearance_mm: f64) -> f64 {
    (0.1 * clearance_mm).clamp(0.005, 0.05)
}

/// Meshes the shell field (see the module docs) with manifold's level set.
fn shell_level_set(
    cache: Option<&LatticeCache>,
    region: &SurfaceRegion,
    prepared: &PreparedTarget<'_>,
    own: &OwnSurface,
    opts: &ShellSolidOptions,
    shift: f64,
) -> Result<Solid, SolidError> {
    let (c, t, res) = (opts.clearance_mm, opts.thickness_mm, opts.resolution_mm);
    let margin = 2.0 * res;
    let reach = c + t + margin;
    // The region lives on the shell's own refinement; the distance queries (and their cache)
    // on the source mesh, shared by every shell on this target.
    let (object, source, dist) = (&own.mesh, prepared.source, &prepared.source_dist);
    let mut bounds = Aabb::empty();
    for tri in 0..object.triangles.len() {
        if region.touches(tri) {
            for p in object.corners(tri) {
                bounds.grow(&p);
            }
        }
    }
    if bounds.is_empty() {
        return Err(SolidError::Vanished { smoothing: opts.smoothing });
    }
    let grow = Vector3::repeat(reach);
    let shift = Vector3::new(shift, 0.7 * shift, 0.4 * shift);
    let bounds = Aabb { min: bounds.min - grow - shift, max: bounds.max + grow };
    // On the shared lattice the distance queries of earlier shells are read back.
    let mut bounds = cache.map_or(bounds, |c| c.snap(&bounds));
    // The box is sized by the layer around the touching triangles, but the region's blend can
    // keep the field positive a little beyond it; the mesher closes the surface flat on the
    // box's faces there. Any face the surface reaches is moved out by `reach` and the level set
    // run again (the lattice cache answers the points already probed). The triangles the blend
    // sums over do not depend on the box, so they are found once.
    let blend_faces = region.blend_faces(object, &own.bvh);
    // The narrow band's flood starts in the middle of the layer over the centre and corners of
    // every triangle touching the region, on both sides (an extrusion target's normals need not
    // face out of its swept region); a piece of the solid none of these lies in is left out (on
    // the mug job 48 lattice points in all, next to the shells; see `level_set`).
    let seeds: Vec<Point3<f64>> = (0..object.triangles.len())
        .filter(|&tri| region.touches(tri))
        .flat_map(|tri| {
            let [a, b, cc] = object.corners(tri);
            let centre = Point3::from((a.coords + b.coords + cc.coords) / 3.0);
            let n = (b - a).cross(&(cc - a)).try_normalize(1e-300).unwrap_or_else(Vector3::zeros) * (c + 0.5 * t);
            [centre, a, b, cc].into_iter().flat_map(move |q| [q + n, q - n])
        })
        .collect();
    for growth in 0..=MAX_BOX_GROWTHS {
        let mid = c + 0.5 * t;
        // Near the patch boundary the region value comes from the blend in space (see
        // `SurfaceRegion::in_space`): a weighted mean of nearby triangles' interpolants at points
        // within `BLEND_REACH * d` of surface points within `(BLEND_REACH + 1) * d` of the nearest
        // point (`d` its distance), so on a surface smooth at that scale it differs from the nearest
        // point's value by at most `spread(d)`, the region's steepest gradient times that reach.
        // Where the nearest value is that far above the layer term, or that far below zero, the
        // blend cannot change the field's value (above) or its sign (below), and is skipped.
        let spread = |d: f64| (2.0 * BLEND_REACH + 1.0) * region.max_gradient * d + res;
        // The field can only be positive within the blend's reach of a triangle touching the
        // region; elsewhere (most of the box: the object's inside, the far side) it answers a
        // constant negative value without any distance query.
        let touching = (0..object.triangles.len()).filter(|&t| region.touches(t)).map(|t| {
            let mut b = Aabb::empty();
            object.corners(t).iter().for_each(|p| b.grow(p));
            b
        });
        let active = ActiveCells::around(touching, &bounds, BLEND_REACH * reach + res, (0.5 * reach).max(2.0 * res));
        use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
        let trace = std::env::var_os("AUTOCONNECT_TRACE").is_some();
        let counts: [AtomicU64; 7] = Default::default();
        let count = |k: usize| {
            if trace {
                counts[k].fetch_add(1, Relaxed);
            }
        };
        let field = |q: [f64; 3]| -> f64 {
            count(0);
            let p = Point3::new(q[0], q[1], q[2]);
            if !active.contains(&p) {
                return -margin;
            }
            count(1);
            // The target's nearest point within reach, its side and the boundary distance: shared
            // by every shell on this target (candidate-independent), so cached on the lattice.
            let probe = |p: &Point3<f64>| -> Probe {
                let hint = cache.and_then(|c| c.known_triangle_near(p));
                match dist.bvh.nearest_hinted(p, reach, hint) {
                    None => Probe { triangle: u32::MAX, bary: [0.0; 2], distance: 0.0, phi: 0.0 },
                    Some(n) => Probe {
                        triangle: n.triangle as u32,
                        bary: [n.bary[0] as f32, n.bary[1] as f32],
                        distance: n.distance as f32,
                        phi: if dist.is_outside(p, &n) { dist.distance(p, &n) as f32 } else { f32::NAN },
                    },
                }
            };
            let pr = match cache.and_then(|c| c.cell(&p)) {
                Some((cell, lattice_point)) => *cell.get_or_init(|| {
                    count(5);
                    probe(&lattice_point)
                }),
                None => {
                    count(6);
                    probe(&p)
                }
            };
            if pr.triangle == u32::MAX {
                return -margin;
            }
            let (b0, b1) = (pr.bary[0] as f64, pr.bary[1] as f64);
            let corners = source.corners(pr.triangle as usize);
            let point = Point3::from(corners[0].coords * b0 + corners[1].coords * b1 + corners[2].coords * (1.0 - b0 - b1));
            let (triangle, bary) = own.locate(pr.triangle as usize, &point);
            let n = Nearest { point, triangle, bary, distance: pr.distance as f64, feature: crate::mesh::bvh::Feature::Face };
            count(2);
            let g = region.at(n.triangle, &n.bary);
            let spread = spread(n.distance);
            if g + spread <= -margin {
                // Outside the patch by more than the blend can move: negative whatever the layer.
                return g;
            }
            count(3);
            if pr.phi.is_nan() {
                // Inside: the layer term is below -clearance whatever the exact depth, and only the
                // sign matters to the mesher's root finding here.
                return -c - n.distance;
            }
            let phi = pr.phi as f64;
            let layer = 0.5 * t - (phi - mid).abs();
            if layer <= -margin || g - spread >= layer {
                return layer;
            }
            count(4);
            layer.min(region.in_space(&blend_faces, &p, &n))
        };
        // On the cache's lattice (the world lattice manifold's grid lands on exactly when its box
        // is snapped to it) the field is first evaluated only where it matters: a flood from the
        // seeds through the points inside the solid and their neighbours ([`Band`]). The mesher
        // then meshes only the box round what the flood found, reading its values back, and gets
        // the constant outside value at the points the flood did not reach: it places vertices
        // only on edges with an inside end, from both ends' values, so that changes nothing it
        // builds (pieces of the solid no seed reaches are left out; see `level_set`). Off the
        // cache's lattice (the shifted grids) the whole box is sampled as before.
        let (band, mesh_box) = match cache {
            Some(cache) => {
                let at = |p: &Point3<f64>| field([p.x, p.y, p.z]);
                let band = Band::flood(&at, &Lattice { origin: Point3::origin(), spacing: res, bounds }, &seeds)
                    .map_err(|e| SolidError::NotPrintable(e.to_string()))?;
                // One spacing round the inside points: every neighbour of one lies in the box or
                // its half-cell padding, where the mesher reads the flood's values unchanged.
                let Some(inside) = band.inside_bounds() else {
                    return Err(SolidError::Vanished { smoothing: opts.smoothing });
                };
                let step = Vector3::repeat(res);
                let grown = cache.snap(&Aabb { min: inside.min - step, max: inside.max + step });
                let mesh_box = Aabb { min: grown.min.sup(&bounds.min), max: grown.max.inf(&bounds.max) };
                if trace {
                    eprintln!(
                        "[thicken] narrow band: {} lattice points evaluated, {} inside; meshed in {:?} of {:?}",
                        band.lattice_evaluations,
                        band.inside_points(),
                        mesh_box.size().map(|x| (x / res).round() as i64),
                        bounds.size().map(|x| (x / res).round() as i64)
                    );
                }
                (Some(band), mesh_box)
            }
            None => (None, bounds),
        };
        let banded = |q: [f64; 3]| match band.as_ref().map(|b| b.sample(&Point3::new(q[0], q[1], q[2]))) {
            Some(Sample::Known(v)) => v,
            Some(Sample::Away) => -margin,
            Some(Sample::OffLattice) | None => field(q),
        };
        let solid = Solid::level_set_within(banded, mesh_box, res, 0.0, vertex_tolerance(opts.clearance_mm));
        if trace {
            let c: Vec<u64> = counts.iter().map(|c| c.load(Relaxed)).collect();
            eprintln!(
                "[thicken] field calls {} / active {} / near target {} / near patch {} / blended {} / new lattice probes {} / off the lattice {}",
                c[0], c[1], c[2], c[3], c[4], c[5], c[6]
            );
        }
        let solid = solid?;
        let reached = box_faces_reached(&solid.bounds(), &mesh_box, 1e-6 * res);
        if trace {
            eprintln!("[thicken] level-set box faces reached (-x -y -z +x +y +z): {reached:?}");
        }
        if growth == MAX_BOX_GROWTHS || !reached.iter().any(|&r| r) {
            return Ok(solid);
        }
        for k in 0..3 {
            if reached[k] {
                bounds.min[k] -= reach;
            }
            if reached[k + 3] {
                bounds.max[k] += reach;
            }
        }
        bounds = cache.map_or(bounds, |c| c.snap(&bounds));
    }
    unreachable!("the last growth returns")
}

/// Times a shell's level-set box may grow where the surface reaches it (see `shell_level_set`).
const MAX_BOX_GROWTHS: usize = 3;

/// Which faces of `bounds` (-x, -y, -z, +x, +y, +z) a solid whose own bounds are `extent`
/// (inside `bounds`) reaches within `tol`: its extreme vertices lie on them.
fn box_faces_reached(extent: &Aabb, bounds: &Aabb, tol: f64) -> [bool; 6] {
    let mut reached = [false; 6];
    if extent.is_empty() {
        return reached;
    }
    for k in 0..3 {
        reached[k] = (extent.min[k] - bounds.min[k]).abs() <= tol;
        reached[k + 3] = (extent.max[k] - bounds.max[k]).abs() <= tol;
    }
    reached
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat 2x2 grid of unit squares in z=0 (open sheet), for the region function.
    fn sheet(n: usize) -> Mesh {
        let mut m = Mesh::default();
        for j in 0..=n {
            for i in 0..=n {
                m.vertices.push(Point3::new(i as f64, j as f64, 0.0));
            }
        }
        let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
        for j in 0..n {
            for i in 0..n {
                m.triangles.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                m.triangles.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        m
    }

    #[test]
    fn a_lattice_cell_is_probed_at_its_exact_point_whichever_nearby_point_asks() {
        let bounds = Aabb { min: Point3::new(-10.0, -5.0, 0.0), max: Point3::new(10.0, 5.0, 8.0) };
        let opts = ShellSolidOptions { resolution_mm: 0.75, ..Default::default() };
        let cache = LatticeCache::new(&bounds, &opts).expect("0.75 mm is a multiple of 1/64 mm");
        let corner = Point3::new(3.0 * 0.75, -2.0 * 0.75, 5.0 * 0.75);
        let centre = corner + Vector3::repeat(0.375);
        for (point, what) in [(corner, "corner"), (centre, "cell centre")] {
            let (cell, exact) = cache.cell(&point).expect("on the lattice");
            assert_eq!(exact, point, "{what}");
            // The mesher's points a rounding error away share the cell and its exact point.
            for nudge in [Vector3::new(1e-9, 0.0, 0.0), Vector3::new(0.0, -2e-9, 1e-9)] {
                let (near, at) = cache.cell(&(point + nudge)).expect("within a millionth of a spacing");
                assert!(std::ptr::eq(near, cell), "{what}: another cell");
                assert_eq!(at, point, "{what}: probed off the lattice point");
            }
        }
        assert!(cache.cell(&(corner + Vector3::new(0.1, 0.0, 0.0))).is_none(), "off the lattice");
        assert!(cache.cell(&Point3::new(300.0, 0.0, 0.0)).is_none(), "outside");
        // Storage is taken a block at a time, only for blocks asked for: the corner and the
        // centre next to it share one; a hint lookup elsewhere allocates nothing.
        assert_eq!(cache.stored_points(), 2 * CACHE_BLOCK.pow(3));
        assert!(cache.known_triangle_near(&Point3::new(-9.0, 4.0, 7.0)).is_none());
        assert_eq!(cache.stored_points(), 2 * CACHE_BLOCK.pow(3));
        assert!(cache.points() > 100 * cache.stored_points(), "{} points in all", cache.points());
    }

    /// A surface closed flat on the level-set box is seen on each face it lies on, and only there.
    #[test]
    fn box_faces_reached_names_the_faces_a_solid_lies_on() {
        let cube = crate::manifold::Solid::cube([2.0, 3.0, 4.0], false).unwrap().to_mesh();
        let own = cube.bbox();
        assert_eq!(box_faces_reached(&own, &own, 1e-9), [true; 6]);
        let mut taller = own;
        taller.max.z += 1.0;
        taller.min.x -= 0.5;
        assert_eq!(box_faces_reached(&own, &taller, 1e-9), [false, true, true, true, true, false]);
        let wide = Aabb { min: own.min - Vector3::repeat(0.1), max: own.max + Vector3::repeat(0.1) };
        assert_eq!(box_faces_reached(&own, &wide, 1e-9), [false; 6]);
        assert_eq!(box_faces_reached(&Aabb::empty(), &own, 1e-9), [false; 6]);
    }

    /// Two cubes meeting along an edge (one mesh, manifold by index, four triangles on that edge
    /// by position): parted, every copy of an edge vertex lies strictly inside its own cube's
    /// side of the edge, so the two bodies no longer touch and nothing crosses.
    #[test]
    fn unpinch_moves_each_sheet_into_its_own_solid() {
        let cube = crate::manifold::Solid::cube([1.0, 1.0, 1.0], false).unwrap().to_mesh();
        let mut m = cube.clone();
        m.append(&cube.transformed(&nalgebra::Matrix4::new_translation(&Vector3::new(1.0, 1.0, 0.0))));
        let first = cube.vertices.len();
        let on_edge = |p: &Point3<f64>| p.x == 1.0 && p.y == 1.0;
        let before: Vec<bool> = m.vertices.iter().map(on_edge).collect();
        assert_eq!(before.iter().filter(|&&b| b).count(), 4, "two corners of each cube sit on the shared edge");
        unpinch(&mut m, 1e-3);
        for (v, p) in m.vertices.iter().enumerate() {
            if !before[v] {
                continue;
            }
            if v < first {
                assert!(p.x < 1.0 && p.y < 1.0, "cube A's copy {v} moved to {p:?}");
            } else {
                assert!(p.x > 1.0 && p.y > 1.0, "cube B's copy {v} moved to {p:?}");
            }
            assert!((0.0..=1.0).contains(&p.z), "into the solid along z as well: {p:?}");
        }
        assert!(!crate::mesh::bvh::TriangleBvh::new(&m).self_intersecting().iter().any(|&x| x));
        let (ids, _) = m.position_ids();
        let mut edges: HashMap<(u32, u32), usize> = HashMap::default();
        for t in &m.triangles {
            for k in 0..3 {
                let (a, b) = (ids[t[k] as usize], ids[t[(k + 1) % 3] as usize]);
                *edges.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        }
        assert!(edges.values().all(|&n| n == 2), "manifold by position");
    }

    #[test]
    fn region_is_positive_inside_the_patch_and_negative_outside() {
        let m = sheet(20);
        // Patch: the left half (x < 10).
        let patch: Vec<usize> = (0..m.triangles.len()).filter(|&t| m.barycentre(t).x < 10.0).collect();
        let r = SurfaceRegion::new(&m, &patch, 2.0, f64::INFINITY);
        let inside = m.triangles.iter().position(|t| t.iter().all(|&v| m.vertices[v as usize].x <= 4.0)).unwrap();
        let outside = m.triangles.iter().position(|t| t.iter().all(|&v| m.vertices[v as usize].x >= 16.0)).unwrap();
        assert!(r.at(inside, &[1.0 / 3.0; 3]) > 4.0);
        assert!(r.at(outside, &[1.0 / 3.0; 3]) < -4.0);
        // The straight boundary stays at x = 10 after smoothing (a linear field is harmonic).
        let on = m.vertices.iter().position(|p| p.x == 10.0 && p.y == 10.0).unwrap();
        // No duplicate positions in the sheet: welded ids equal vertex indices.
        let v = r.values[on];
        assert!(v.abs() < 0.3, "{v}");
    }

    #[test]
    fn options_out_of_range_are_rejected_with_the_option_named() {
        let m = sheet(2);
        let o = ShellSolidOptions { resolution_mm: 2.0, ..Default::default() };
        let e = solidify(&m, &[0], &o).unwrap_err().to_string();
        assert!(e.contains("resolution_mm"), "{e}");
        assert!(matches!(solidify(&m, &[], &Default::default()), Err(SolidError::EmptyShell)));
        assert!(matches!(solidify(&m, &[99], &Default::default()), Err(SolidError::TriangleOutOfRange { index: 99, .. })));
    }

    #[test]
    fn only_faces_out_of_every_later_step_s_reach_count_as_untouched() {
        use crate::preview::primitives::cuboid;
        let p = |x: f64, y: f64, z: f64| Point3::new(x, y, z);
        let object = cuboid(&p(0.0, 0.0, 0.0), &p(10.0, 10.0, 10.0));
        let dist = TargetDistance::closed(&object);
        // Split to edges of 1 mm or less, like a level-set mesh.
        let fine = |m: Mesh| {
            let half: Vec<usize> = (0..m.triangles.len() / 2).collect();
            crate::freeform::refine::refine_near_boundaries(&m, &[&half], 1.0, 1e3, 10_000_000).mesh
        };
        let reach = ShellSolidOptions::default().untouched_beyond_mm();
        assert!(reach > 0.2 / 0.7947 && reach < 1.0, "{reach}");
        // A roof 5 mm over the top: every face out of reach.
        let roof = fine(cuboid(&p(-2.0, -2.0, 15.0), &p(12.0, 12.0, 17.0)));
        assert_eq!(untouched_faces(&dist, &roof, reach).triangles.len(), roof.triangles.len());
        // The same roof in 14 mm faces: some point of them might be near, so none counts.
        assert!(untouched_faces(&dist, &cuboid(&p(-2.0, -2.0, 15.0), &p(12.0, 12.0, 17.0)), 1.35).triangles.is_empty());
        // A lip 0.3 mm over the top edge, 0.3 mm thick, reaching 2 mm beyond the side: it stops
        // the object going up, but only with faces the cuts round the object may still take
        // away; its untouched faces lie beside the object.
        let lip = fine(cuboid(&p(8.0, -2.0, 10.3), &p(12.0, 12.0, 10.6)));
        let up = [Vector3::z()];
        assert!(!super::super::verify::slides_out(&object, &lip, &up[0], 10.0));
        let untouched = untouched_faces(&dist, &lip, reach);
        assert!(!untouched.triangles.is_empty() && untouched.triangles.len() < lip.triangles.len());
        assert!(super::super::verify::blocked_by(&object, &untouched, &up).is_none());
        assert!(super::super::verify::blocked_by(&object, &roof, &up).is_some());
        // Far inside counts as untouched too (nothing cuts there).
        let core = fine(cuboid(&p(4.0, 4.0, 4.0), &p(6.0, 6.0, 6.0)));
        assert_eq!(untouched_faces(&dist, &core, 1.35).triangles.len(), core.triangles.len());
    }

    #[test]
    fn a_shell_s_solid_does_not_depend_on_the_other_shells_sharing_its_target() {
        // Two overlapping patches on one sphere: the lower cap, and a side patch whose border
        // crosses the cap's. Prepared for the cap alone, the target is split near the cap's
        // border only; prepared for both, near both borders. The cap's region lives on its own
        // refinement either way, so the level set is the same surface.
        let sphere = Solid::sphere(12.0, 40).unwrap().to_mesh();
        let cap: Vec<usize> = (0..sphere.triangles.len()).filter(|&t| sphere.barycentre(t).z < -3.0).collect();
        let side: Vec<usize> = (0..sphere.triangles.len()).filter(|&t| sphere.barycentre(t).x > 2.0).collect();
        let opts = ShellSolidOptions { decimate: None, ..Default::default() };
        let alone = PreparedTarget::new(&sphere, None, &[&cap], &opts);
        let shared = PreparedTarget::new(&sphere, None, &[&cap, &side], &opts);
        // The refinements they hold (their trees', made the same way).
        let (alone_surface, _) = refine_for_region(&sphere, &[&cap], &opts);
        let (shared_surface, shared_parent) = refine_for_region(&sphere, &[&cap, &side], &opts);
        assert_eq!(shared_parent, shared.parent);
        assert!(shared_surface.triangles.len() > alone_surface.triangles.len() + 100, "the side's border is refined too");
        let a = solidify_on(&alone, &cap, &opts, &|_| {}, None).unwrap().mesh;
        let b = solidify_on(&shared, &cap, &opts, &|_| {}, None).unwrap().mesh;
        let (va, vb) = (a.volume(), b.volume());
        assert!(va > 100.0 && ((va - vb) / va).abs() < 1e-6, "volumes {va} and {vb}");
        let (na, nb) = (a.triangles.len() as f64, b.triangles.len() as f64);
        assert!(((na - nb) / na).abs() < 2e-3, "triangles {na} and {nb}");
        // A point of the shared refinement is found in the piece of the own one that holds it.
        let own = shared.own_surface(&cap, &opts);
        assert_eq!(own.mesh.triangles.len(), alone_surface.triangles.len());
        for t in (0..shared_surface.triangles.len()).step_by(37) {
            let x = shared_surface.barycentre(t);
            let (piece, bary) = own.locate(shared.parent[t] as usize, &x);
            let c = own.mesh.corners(piece);
            let back = Point3::from(c[0].coords * bary[0] + c[1].coords * bary[1] + c[2].coords * bary[2]);
            assert!((back - x).norm() < 1e-9 && bary.iter().all(|&b| b > -1e-9), "{t}: {bary:?}");
        }
    }
}
