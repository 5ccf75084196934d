//! Free-form holders: shells grown on the object's surface until they hold it by form closure.
//!
//! [`design_shells`] runs the whole method on a closed object mesh (world mm):
//! 1. Centre and scale the object into the unit box ([`UnitFrame`]); everything below is in
//!    that frame.
//! 2. Build the targets ([`targets`]): the surface itself; the extrusion along the first free
//!    direction (when one is given); the convex hull ([`hull`]) when `convex_hull` is
//!    [`HullMode::Always`], or with [`HullMode::Auto`] when the surface alone cannot reach the
//!    threshold ("stalls").
//! 3. Per target: contact data ([`holdability::Contacts`]), intrinsic free motions
//!    ([`free_motion`]), the excluded cones of Eq. 6 (`phi . psi > alpha`, alpha =
//!    [`FREE_CONE_COSINE`], a cosine) around the user's free rays and around samples of the
//!    intrinsic free subspace in both senses, the eligible triangles (not blocking a user free
//!    motion by more than [`BLOCK_TOL`], not uncoverable), one-way free motions the eligible
//!    triangles cannot block (excluded like the others, [`free_motion::one_way_free_motions`]),
//!    the whole target's certified holdability bracket `H(all)` ([`certify`]), whose upper
//!    bound normalises every lower bound (and whose lower bound every upper bound), and whether
//!    the eligible triangles can reach the threshold at all (a certified decision). With
//!    [`FreeFormOptions::solid_touch`] set (the pipeline sets it), a hull or extrusion target is
//!    also dropped when the object triangles a printed solid there could touch cannot hold at
//!    the finished-solid threshold ([`touch_estimate`]).
//! 4. `generated` candidates in parallel (rayon), each with its own seeded RNG: a target
//!    (round-robin over targets that can reach the threshold), a seed triangle (sampled near a
//!    detected symmetry plane ([`symmetry`]) for three of four candidates when planes exist,
//!    else uniformly), growth weights; the growth order ([`growth`]) is computed once and the
//!    stop index searched along it (holdability only grows along the order; safeguarded
//!    interpolation search, see `bisect_stop`). Each probe is the certified decision "is
//!    `H(prefix) >= threshold * upper(H(all))`?"; one that is not settled within its cell
//!    budget counts as not reaching it (conservative: the shell grows a little further).
//! 5. Identical shells are dropped and `candidates` diverse ones chosen ([`cluster`]); each
//!    chosen shell's holdability is bracketed to 5% ([`certify::certify`]) and reported as
//!    `[lower / upper(H(all)), upper / lower(H(all))]` with its weakest twist.
//!
//! Sign convention: normals point out of the object; a covered triangle blocks a motion whose
//! contact velocity has a positive outward component (the object would push into the shell).
//! Free motions are never blocked: the growth never adds a triangle with `J_i . xi > BLOCK_TOL`
//! for a user free motion `xi` (unit), and twists within the cones are excluded from the
//! minimisation. An object with nothing free is still grown into a full form-closure shell;
//! the caller splits it.

pub mod bench;
pub mod certify;
pub mod cluster;
pub mod decimate;
mod distance;
pub mod free_motion;
pub mod geodesic;
pub mod growth;
pub mod holdability;
pub mod hull;
pub mod level_set;
pub(crate) mod keepout;
pub mod lp;
pub mod nearest;
pub(crate) mod refine;
pub(crate) mod smooth;
pub mod snapfit;
pub mod solid_holdability;
pub mod solids;
pub mod candidate;
pub mod split;
pub mod symmetry;
pub mod targets;
pub mod thicken;
pub mod verify;

pub use holdability::{holdability, min_blocking, Contacts, MinBlocking, MotionExclusion, Twist};
pub use solid_holdability::{solid_holdability, SolidHoldability};

use crate::mesh::{check::inspect, Mesh};
use geodesic::DualGraph;
use growth::GrowthParams;
use nalgebra::{Matrix4, Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use symmetry::Plane;
use targets::Target;

/// Eq. 6's alpha: a twist `phi` (unit) is excluded when `phi . phi_free > alpha` for a free
/// motion `phi_free` (unit). A cosine: 0.5 is a cone of half-angle 60 degrees.
pub const FREE_CONE_COSINE: f64 = 0.5;
/// Relative gap of the bracket reported per chosen shell (`upper <= 1.05 lower`).
pub const SHELL_GAP: f64 = 0.05;
/// Relative gap of the whole target's bracket (it enters every normalised value).
const FULL_GAP: f64 = 0.02;
/// Cell budget of one growth probe (a decision); an undecided probe counts as failing.
const PROBE_CELLS: usize = 1500;
/// Cell budget of a reported bracket.
const BRACKET_CELLS: usize = 20_000;
/// A triangle blocks a user free motion `xi` (unit) when `J_i . xi` exceeds this.
pub const BLOCK_TOL: f64 = 0.02;
/// A whole target whose holdability is below this (area-fraction units) cannot hold at all.
const MIN_FULL_H: f64 = 1e-9;

/// Options of [`design_shells`].
#[derive(Clone, Debug)]
pub struct FreeFormOptions {
    /// Translations (world frame, any length) the object must stay free to make, e.g. lifting
    /// out along `+z`. Only the given sense is free.
    pub free_directions: Vec<Vector3<f64>>,
    /// Twists `(omega, v)` (world frame, mm, about the world origin) that must stay free.
    pub free_motions: Vec<[f64; 6]>,
    /// Regions the shell must not cover.
    pub uncoverable: Vec<Uncoverable>,
    /// Whether to grow on the convex hull too.
    pub convex_hull: HullMode,
    /// Global direction whose angle to a triangle's normal delays its growth (world, nonzero).
    pub gravity: Vector3<f64>,
    /// Normalised holdability at which growth stops, in (0, 1]. Default 0.1.
    pub threshold: f64,
    /// Number of candidates generated (m). Default 40.
    pub generated: usize,
    /// Number of diverse candidates returned (n <= m). Default 9.
    pub candidates: usize,
    /// Seed of every random choice.
    pub seed: u64,
    /// When set, a convex-hull or extrusion target is grown on only when the object triangles
    /// near it could hold the object as the finished-solid check requires ([`touch_estimate`]);
    /// `None` grows on every target that reaches `threshold`.
    pub solid_touch: Option<SolidTouch>,
}

/// What the finished-solid check ([`solid_holdability::solid_holdability`]) will ask of a
/// printed solid, so that targets whose solids cannot pass it are not grown on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolidTouch {
    /// How close (mm) the object must come to a target for a solid there to touch it: one grid
    /// step of the thickening (its check tolerance is half a step, the inner surface's
    /// deviation from the clearance surface the other half).
    pub reach_mm: f64,
    /// The normalised holdability the finished solid must reach (the shells are grown beyond
    /// it, to `threshold`).
    pub threshold: f64,
}

impl Default for FreeFormOptions {
    fn default() -> Self {
        FreeFormOptions {
            free_directions: Vec::new(),
            free_motions: Vec::new(),
            uncoverable: Vec::new(),
            convex_hull: HullMode::Auto,
            gravity: Vector3::new(0.0, 0.0, -1.0),
            threshold: 0.1,
            generated: 40,
            candidates: 9,
            seed: 1,
            solid_touch: None,
        }
    }
}

/// A region of the object the shell must leave uncovered (world coordinates).
#[derive(Clone, Debug, PartialEq)]
pub enum Uncoverable {
    /// Triangles whose outward normal is within `within_deg` degrees of `normal`.
    Normal {
        /// Reference direction (any length).
        normal: Vector3<f64>,
        /// Half-angle in degrees, 0..=180.
        within_deg: f64,
    },
    /// Triangles whose barycentre lies in the box.
    Box {
        /// Smallest corner (mm).
        min: Point3<f64>,
        /// Largest corner (mm).
        max: Point3<f64>,
    },
    /// Triangles of the object mesh by index (on the hull and the extrusion: target
    /// triangles whose source triangle is listed).
    Triangles(Vec<usize>),
}

/// Whether shells also grow on the object's convex hull.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HullMode {
    /// Only when the surface alone cannot reach the threshold.
    Auto,
    /// Always.
    Always,
    /// Never.
    Never,
}

/// The surface a shell was grown on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TargetKind {
    /// The object's surface.
    Surface,
    /// The convex hull of the object.
    ConvexHull,
    /// The object's surface swept along the free direction (floor + walls, see [`targets`]).
    Extrusion,
}

/// One shell: a connected set of target triangles that holds the object.
#[derive(Clone, Debug)]
pub struct ShellCandidate {
    /// Which target it lies on.
    pub target: TargetKind,
    /// The target surface (world mm); `triangles` index into it.
    pub target_mesh: Mesh,
    /// Covered triangles (sorted).
    pub triangles: Vec<usize>,
    /// Certified lower bound of the normalised holdability `H(shell) / H(whole target)`:
    /// `lower(H(shell)) / upper(H(whole))`.
    pub holdability: f64,
    /// Upper bound of the normalised holdability: `upper(H(shell)) / lower(H(whole))`.
    pub holdability_upper: f64,
    /// The allowed unit twist (unit-box frame, omega first) at which the shell's blocking
    /// attains `upper(H(shell))`: the direction in which the shell holds least.
    pub weakest_twist: [f64; 6],
    /// True when the shell's bracket reached [`SHELL_GAP`] within its cell budget (the bounds
    /// are valid either way).
    pub bracket_complete: bool,
    /// Wall time (ms) of this shell's growth, its certified stopping probes included.
    pub growth_ms: f64,
    /// Wall time (ms) of the final bracket of its holdability.
    pub bracket_ms: f64,
    /// The excluded cones the holdability was measured under.
    pub exclusion: MotionExclusion,
    /// Everything needed to re-measure a finished solid on the object's own surface
    /// ([`solid_holdability`]).
    pub surface: std::sync::Arc<SurfaceHoldability>,
    /// The finished solid's certified holdability, once measured (set by the pipeline after
    /// thickening and verification).
    pub solid_holdability: Option<SolidHoldability>,
    /// The triangle growth started from.
    pub seed_triangle: usize,
    /// Growth weights `[geodesic, symmetry-plane distance, normal angle]`.
    pub weights: [f64; 3],
    /// Free motions kept free (unit-box frame, omega first): the intrinsic subspace's basis,
    /// then the user's, then one-way intrinsic ones; their cones are in `exclusion`.
    pub free_motions: Vec<[f64; 6]>,
    /// For a shell on the extrusion target: the unit direction (world) the object leaves along.
    pub sweep_direction: Option<Vector3<f64>>,
}

/// The object's surface as contacts are taken from it, for re-measuring finished solids
/// ([`solid_holdability::solid_holdability`]).
#[derive(Clone, Debug)]
pub struct SurfaceHoldability {
    /// The object's surface (world mm; subdivided like the surface target when coarse).
    pub mesh: Mesh,
    /// The unit-box frame of the design.
    pub frame: UnitFrame,
    /// Excluded cones on the object's own surface: its intrinsic free subspace together with
    /// the target's, the user's rays and the target's one-way motions.
    pub exclusion: MotionExclusion,
    /// Certified bracket `[lower, upper]` of the whole surface's holdability under it.
    pub full: (f64, f64),
}

/// Why no shells could be designed.
#[derive(Debug, thiserror::Error)]
pub enum FreeFormError {
    /// The mesh has no triangles.
    #[error("the object mesh has no triangles; load a mesh with geometry")]
    EmptyMesh,
    /// NaN or infinite coordinates.
    #[error("the object mesh has {0} vertices with NaN/infinite coordinates; repair or re-export it")]
    NonFinite(usize),
    /// Holes in the surface.
    #[error("the object mesh is open: {boundary_edges} boundary edges (holes); free-form shells need a closed surface to tell inside from outside. Close the holes (e.g. MeshLab 'Close Holes', admesh --fill-holes) and retry")]
    OpenMesh {
        /// Edges with a single triangle.
        boundary_edges: usize,
    },
    /// Edges shared by 3+ triangles.
    #[error("the object mesh is non-manifold: {0} edges are shared by 3 or more triangles; remove the extra sheets (e.g. MeshLab 'Repair non-manifold edges')")]
    NonManifold(usize),
    /// Inconsistent winding.
    #[error("the object mesh is inconsistently oriented on {0} edges; re-orient its faces coherently")]
    Misoriented(usize),
    /// Inside-out or flat.
    #[error("the object mesh encloses volume {0:.6} (not positive): it is inside out or flat; flip its faces")]
    InsideOut(f64),
    /// An option is out of range.
    #[error("invalid free-form option: {0}")]
    BadOption(String),
    /// Everything is uncoverable or blocks a free motion.
    #[error("no triangle may be covered: every triangle of {0} is uncoverable or blocks a free motion; relax the uncoverable regions or the free directions")]
    NothingCoverable(String),
    /// Every motion is free.
    #[error("every rigid motion is free (free cones cover all twists), so there is nothing to hold; remove some free motions")]
    EverythingFree,
    /// No target reaches the threshold.
    #[error("holdability_threshold = {threshold} cannot be reached: the best normalised holdability any shell could reach is at most {best:.4} ({targets}); {}", unreachable_advice(*best, *estimated))]
    Unreachable {
        /// The threshold asked for.
        threshold: f64,
        /// The best value any target allows.
        best: f64,
        /// Per-target best values.
        targets: String,
        /// True when `best` is a [`touch_estimate`] (what a finished solid could hold at most).
        estimated: bool,
    },
}

/// What to change when no target reaches the threshold (`best`: the best value, `estimated`
/// when it bounds finished solids rather than shells).
fn unreachable_advice(best: f64, estimated: bool) -> String {
    let change = "free fewer motions (free_directions, free_motions), shrink the uncoverable regions or set convex_hull = true";
    if estimated {
        format!(
            "{change}, or give it a mechanical holder; a holdability_threshold under {} lets shells grow there, but that value bounds the finished solids from above and they hold less than it",
            reachable_threshold(best)
        )
    } else {
        format!("set holdability_threshold = {} or lower for this object, or {change}", reachable_threshold(best))
    }
}

/// A threshold just below `best` (rounded down to two significant digits) that growth can reach.
pub fn reachable_threshold(best: f64) -> String {
    if !(best.is_finite() && best > 0.0) {
        return "0 (nothing holds it: change the free directions or the uncoverable regions)".into();
    }
    let digits = (-best.log10().floor()) as i32 + 1;
    let scale = 10f64.powi(digits.max(0));
    let t = (best * scale).floor() / scale;
    let t = if t > 0.0 { t } else { best };
    format!("{t}")
}

/// The map from world mm into the unit box: `p_unit = scale * (p_world - centre)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnitFrame {
    /// Bounding-box centre (world).
    pub centre: Point3<f64>,
    /// 1 / largest bounding-box edge.
    pub scale: f64,
}

impl UnitFrame {
    /// The frame of a mesh (None for a zero-size box).
    pub fn of(mesh: &Mesh) -> Option<Self> {
        let b = mesh.bbox();
        let ext = b.size().max();
        (ext > 0.0 && ext.is_finite()).then(|| UnitFrame { centre: b.center(), scale: 1.0 / ext })
    }
    /// World -> unit matrix.
    pub fn to_unit(&self) -> Matrix4<f64> {
        Matrix4::new_scaling(self.scale) * Matrix4::new_translation(&-self.centre.coords)
    }
    /// Unit -> world matrix.
    pub fn to_world(&self) -> Matrix4<f64> {
        Matrix4::new_translation(&self.centre.coords) * Matrix4::new_scaling(1.0 / self.scale)
    }
    /// A world twist (omega, v about the world origin, mm) in the unit frame:
    /// `omega' = omega`, `v' = scale * (v + omega x centre)`.
    pub fn twist_to_unit(&self, xi: &[f64; 6]) -> Twist {
        let w = Vector3::new(xi[0], xi[1], xi[2]);
        let v = Vector3::new(xi[3], xi[4], xi[5]);
        let v2 = (v + w.cross(&self.centre.coords)) * self.scale;
        Twist::new(w.x, w.y, w.z, v2.x, v2.y, v2.z)
    }
}

/// Checks that `mesh` is a closed, oriented, finite surface.
pub fn validate_object(mesh: &Mesh) -> Result<(), FreeFormError> {
    if mesh.triangles.is_empty() {
        return Err(FreeFormError::EmptyMesh);
    }
    let r = inspect(mesh);
    if r.non_finite_vertices > 0 {
        return Err(FreeFormError::NonFinite(r.non_finite_vertices));
    }
    if r.boundary_edges > 0 {
        return Err(FreeFormError::OpenMesh { boundary_edges: r.boundary_edges });
    }
    if r.nonmanifold_edges > 0 {
        return Err(FreeFormError::NonManifold(r.nonmanifold_edges));
    }
    if r.misoriented_edges > 0 {
        return Err(FreeFormError::Misoriented(r.misoriented_edges));
    }
    if r.volume <= 0.0 {
        return Err(FreeFormError::InsideOut(r.volume));
    }
    Ok(())
}

fn validate_options(opts: &FreeFormOptions, ntri: usize) -> Result<(), FreeFormError> {
    let bad = |s: String| Err(FreeFormError::BadOption(s));
    if !(opts.threshold > 0.0 && opts.threshold <= 1.0) {
        return bad(format!("threshold {} must be in (0, 1]", opts.threshold));
    }
    if opts.candidates == 0 || opts.generated < opts.candidates {
        return bad(format!(
            "need 1 <= candidates <= generated, got candidates {} and generated {}",
            opts.candidates, opts.generated
        ));
    }
    for d in &opts.free_directions {
        if !(d.norm() > 1e-12 && d.iter().all(|x| x.is_finite())) {
            return bad(format!("free direction {:?} must be finite and nonzero", d.as_slice()));
        }
    }
    for m in &opts.free_motions {
        if !(m.iter().all(|x| x.is_finite()) && m.iter().any(|x| x.abs() > 1e-12)) {
            return bad(format!("free motion {m:?} must be finite and nonzero"));
        }
    }
    if !(opts.gravity.norm() > 1e-12 && opts.gravity.iter().all(|x| x.is_finite())) {
        return bad("gravity must be finite and nonzero".into());
    }
    if let Some(t) = &opts.solid_touch {
        if !(t.reach_mm.is_finite() && t.reach_mm > 0.0 && t.threshold > 0.0 && t.threshold <= 1.0) {
            return bad(format!("solid touch reach {} mm and threshold {}: need a positive reach and a threshold in (0, 1]", t.reach_mm, t.threshold));
        }
    }
    for u in &opts.uncoverable {
        match u {
            Uncoverable::Normal { normal, within_deg } => {
                if !(normal.norm() > 1e-12) || !(0.0..=180.0).contains(within_deg) {
                    return bad(format!("uncoverable normal {:?} within {within_deg} deg: need a nonzero normal and 0..180 deg", normal.as_slice()));
                }
            }
            Uncoverable::Box { min, max } => {
                if (0..3).any(|k| !(min[k] <= max[k])) {
                    return bad(format!("uncoverable box min {min} must not exceed max {max}"));
                }
            }
            Uncoverable::Triangles(list) => {
                if let Some(t) = list.iter().find(|&&t| t >= ntri) {
                    return bad(format!("uncoverable triangle {t} does not exist (the mesh has {ntri})"));
                }
            }
        }
    }
    Ok(())
}

/// A target with everything growth needs.
struct Prepared {
    target: Target,
    contacts: Contacts,
    graph: DualGraph,
    eligible: Vec<bool>,
    excl: MotionExclusion,
    intrinsic: Vec<Twist>,
    one_way: Vec<Twist>,
    /// Certified bracket of the whole target's holdability.
    full_lower: f64,
    full_h: f64,
    /// Whether the eligible triangles reach the threshold (certified), and the best
    /// normalised value known (a lower bound when reachable, an upper bound when not).
    viable: bool,
    reach: f64,
    /// True when [`touch_estimate`] made the target unviable (`reach` is then its estimate).
    touch_limited: bool,
    planes: Vec<Plane>,
    surface: std::sync::Arc<SurfaceHoldability>,
}

/// The object's own surface: unit-frame mesh, contacts and intrinsic free motions.
struct ObjectSurface {
    unit: Mesh,
    contacts: Contacts,
    intrinsic: Vec<Twist>,
    frame: UnitFrame,
}

fn bracket_options(gap: f64, cells: usize) -> certify::CertifyOptions {
    certify::CertifyOptions { rel_gap: gap, max_cells: cells, ..Default::default() }
}

fn prepare(
    target: Target,
    object: &ObjectSurface,
    user_rays: &[Twist],
    opts: &FreeFormOptions,
    uncoverable_src: &[bool],
) -> Result<Prepared, FreeFormError> {
    let frame = &object.frame;
    let contacts = Contacts::from_mesh(&target.mesh);
    let graph = DualGraph::new(&target.mesh);
    let intrinsic = free_motion::intrinsic_free_motions_of(&target.mesh, &contacts);
    let excl0 = MotionExclusion::new(&intrinsic, user_rays, FREE_CONE_COSINE);
    let to_world = frame.to_world();
    let n = target.mesh.triangles.len();
    let eligible: Vec<bool> = (0..n)
        .map(|t| {
            if user_rays.iter().any(|r| contacts.normal_velocity(t, r) > BLOCK_TOL) {
                return false;
            }
            let nrm = target.mesh.normal(t);
            let c = to_world.transform_point(&target.mesh.barycentre(t));
            !opts.uncoverable.iter().any(|u| match u {
                Uncoverable::Normal { normal, within_deg } => nrm.norm() > 0.0 && nrm.angle(normal).to_degrees() <= *within_deg,
                Uncoverable::Box { min, max } => (0..3).all(|k| c[k] >= min[k] && c[k] <= max[k]),
                Uncoverable::Triangles(_) => uncoverable_src[target.source[t]],
            })
        })
        .collect();
    let elig: Vec<usize> = (0..n).filter(|&t| eligible[t]).collect();
    let elig_contacts = contacts.gather(&elig);
    let one_way = free_motion::one_way_free_motions(&elig_contacts, &excl0);
    let excl = excl0.with_rays(&one_way);
    let full = certify::certify(&contacts, &excl, &[], &bracket_options(FULL_GAP, BRACKET_CELLS)).ok_or(FreeFormError::EverythingFree)?;
    let (full_lower, full_h) = (full.lower, full.upper);
    let (mut viable, mut reach) = if full_h > MIN_FULL_H && !elig.is_empty() {
        let bound = opts.threshold * full_h;
        match certify::decide(&elig_contacts, &excl, &[full.twist], bound, &bracket_options(SHELL_GAP, BRACKET_CELLS / 4)) {
            certify::Decision::AtLeast(l) => (true, l / full_h),
            certify::Decision::Below { value, .. } => (false, value / full_h),
            certify::Decision::Undecided { upper, .. } => (false, upper / full_h),
            certify::Decision::NothingAllowed => (false, 0.0),
        }
    } else {
        (false, 0.0)
    };
    let planes = symmetry::symmetry_planes(&target.mesh);
    // The object's own surface, for re-measuring finished solids: its intrinsic free motions
    // join the target's (a sphere's rotations stay free however it is held).
    let surface = if target.kind == TargetKind::Surface && target.mesh.triangles.len() == object.unit.triangles.len() {
        SurfaceHoldability { mesh: object.unit.transformed(&frame.to_world()), frame: *frame, exclusion: excl.clone(), full: (full_lower, full_h) }
    } else {
        let mut sub = object.intrinsic.clone();
        sub.extend_from_slice(&intrinsic);
        let mut rays = user_rays.to_vec();
        rays.extend_from_slice(&one_way);
        let sx = MotionExclusion::new(&sub, &rays, FREE_CONE_COSINE);
        let b = certify::certify(&object.contacts, &sx, &[], &bracket_options(FULL_GAP, BRACKET_CELLS)).ok_or(FreeFormError::EverythingFree)?;
        SurfaceHoldability { mesh: object.unit.transformed(&frame.to_world()), frame: *frame, exclusion: sx, full: (b.lower, b.upper) }
    };
    let mut touch_limited = false;
    if let (true, true, Some(touch)) = (viable, target.kind != TargetKind::Surface, &opts.solid_touch) {
        if let Some(at_most) = touch_estimate(&target.mesh, &object.unit, &object.contacts, &surface, touch.reach_mm * frame.scale, touch.threshold) {
            (viable, reach, touch_limited) = (false, at_most, true);
        }
    }
    Ok(Prepared {
        target,
        contacts,
        graph,
        eligible,
        excl,
        intrinsic,
        one_way,
        full_lower,
        full_h,
        viable,
        reach,
        touch_limited,
        planes,
        surface: std::sync::Arc::new(surface),
    })
}

/// An estimate of the most a printed solid on `target` can hold `object` (both unit-box frame;
/// `contacts` are the object's, [`Contacts::from_mesh`]), as the finished-solid check measures
/// it: `Some(at_most)` when that is below `threshold`, `None` when it may reach it.
///
/// The check counts an object triangle as held when the solid comes within `clearance +
/// tolerance` of it. The solid stands outside the target at the clearance (give or take the
/// grid's deviation), so it can hold only object triangles within about `reach` of the target
/// (one grid step; no direction test, so a few more than it could touch), and blockage only
/// grows with contacts: the certified bracket of all those triangles together, normalised like
/// the check ([`SurfaceHoldability`]: by the upper end of the whole surface's bracket), bounds
/// every solid's certified value from above. It is an estimate and not a bound because an
/// extrusion's swept region can have boundary the target leaves out (walls under overhangs),
/// which a solid may come near. On the boot lifted out upwards it is 0.0976 at 1.5 mm, where the
/// finished solids reached 0.0155: targets like that, whose walls stand off the object, are
/// dropped in seconds instead of after thickening every shell.
pub fn touch_estimate(target: &Mesh, object: &Mesh, contacts: &Contacts, surface: &SurfaceHoldability, reach: f64, threshold: f64) -> Option<f64> {
    let tree = crate::mesh::bvh::TriangleBvh::new(target);
    let near: Vec<usize> =
        (0..object.triangles.len()).into_par_iter().filter(|&t| tree.nearest(&object.barycentre(t), reach).is_some()).collect();
    let near = contacts.gather(&near);
    let full_upper = surface.full.1;
    match certify::decide(&near, &surface.exclusion, &[], threshold * full_upper, &bracket_options(SHELL_GAP, BRACKET_CELLS / 4)) {
        certify::Decision::Below { value, twist } => {
            // The decision stops at the first witness under the bound; the bracket says how far under.
            let b = certify::certify(&near, &surface.exclusion, &[twist], &bracket_options(SHELL_GAP, BRACKET_CELLS / 4));
            Some(b.map_or(value, |b| b.upper.min(value)) / full_upper)
        }
        certify::Decision::NothingAllowed => Some(0.0),
        certify::Decision::AtLeast(_) | certify::Decision::Undecided { .. } => None,
    }
}

fn kind_name(k: TargetKind) -> &'static str {
    match k {
        TargetKind::Surface => "surface",
        TargetKind::ConvexHull => "convex hull",
        TargetKind::Extrusion => "extrusion",
    }
}

/// A mesh of fewer than [`COARSE_MIN_TRIANGLES`] triangles is subdivided while some edge is
/// longer than this (unit-box frame).
const COARSE_EDGE: f64 = 0.1;
/// Meshes with at least this many triangles are left as they are.
const COARSE_MIN_TRIANGLES: usize = 500;

/// One grown shell before conversion to world units.
struct Grown {
    target: usize,
    triangles: Vec<usize>,
    /// Certified lower bound of `H(shell)` (not normalised).
    lower: f64,
    seed_triangle: usize,
    weights: [f64; 3],
    /// Wall time of the growth (ms), every attempt included.
    growth_ms: f64,
}

fn grow_one(p: &Prepared, tid: usize, c: usize, opts: &FreeFormOptions, gravity: &Vector3<f64>) -> Option<Grown> {
    let started = std::time::Instant::now();
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed ^ (c as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let elig: Vec<usize> = (0..p.eligible.len()).filter(|&t| p.eligible[t]).collect();
    if elig.is_empty() {
        return None;
    }
    for _attempt in 0..4 {
        let plane = if !p.planes.is_empty() && rng.gen::<f64>() < 0.75 {
            Some(p.planes[rng.gen_range(0..p.planes.len())])
        } else {
            None
        };
        let seed_triangle = match plane {
            Some(pl) => {
                let mut near: Vec<(f64, usize)> =
                    elig.iter().map(|&t| (pl.signed_distance(&p.target.mesh.barycentre(t)).abs(), t)).collect();
                near.sort_by(|a, b| a.0.total_cmp(&b.0));
                let k = (near.len() / 50).clamp(1, near.len());
                near[rng.gen_range(0..k)].1
            }
            None => elig[rng.gen_range(0..elig.len())],
        };
        let weights = [
            rng.gen_range(0.5..1.5),
            if plane.is_some() { rng.gen_range(0.0..2.0) } else { 0.0 },
            rng.gen_range(0.0..1.5),
        ];
        let params = GrowthParams { seed_triangle, weights, planes: p.planes.clone(), direction: *gravity };
        let prio = growth::priorities(&p.target.mesh, &p.graph, &params);
        let order = growth::growth_order(&p.graph, &p.eligible, &prio, seed_triangle);
        if let Some((k, v)) = bisect_stop(p, &order, opts.threshold) {
            let mut triangles = order[..k].to_vec();
            triangles.sort_unstable();
            return Some(Grown { target: tid, triangles, lower: v, seed_triangle, weights, growth_ms: started.elapsed().as_secs_f64() * 1e3 });
        }
    }
    None
}

/// Everything [`design_shells`] has grown before choosing (shared with [`bench`]).
struct Generated {
    frame: UnitFrame,
    prepared: Vec<Prepared>,
    user_rays: Vec<Twist>,
    distinct: Vec<Grown>,
    /// The free direction the extrusion target was built along (world = unit-box frame axes).
    sweep: Option<Vector3<f64>>,
}

/// The smallest prefix of `order` whose holdability is certified to reach `threshold` (of the
/// whole target's upper bound), with its certified lower bound `H` (None when the whole order
/// does not). Holdability only grows along the order, so the prefix length is searched in two
/// phases. First by the local search alone ([`holdability::min_blocking_until`]): its value is
/// `f` at an allowed twist, an upper bound of `H`, so a prefix it puts below the bound truly
/// fails, and the first prefix it does not is the smallest candidate. Then by certified
/// decisions ([`certify::decide`]) from [`CERTIFY_SLACK`] beyond it: when that length is
/// certified it is the answer; otherwise (the local search over-reported) the length gallops up
/// in growing steps until one is certified, and bisects back to within [`CERTIFY_SLACK`] of the
/// last failing length. Witnesses (weak twists of failing prefixes) are tried first on later
/// probes. A probe left undecided by its cell budget counts as failing, so the result is always
/// certified.
fn bisect_stop(p: &Prepared, order: &[usize], threshold: f64) -> Option<(usize, f64)> {
    if order.is_empty() {
        return None;
    }
    let bound = threshold * p.full_h;
    let opts = bracket_options(SHELL_GAP, PROBE_CELLS);
    let mut witnesses: Vec<Twist> = Vec::new();
    let remember = |witnesses: &mut Vec<Twist>, t: Twist| {
        witnesses.insert(0, t);
        witnesses.truncate(4);
    };
    // Phase 1: the local search's value (an upper bound of H; stops early once below the bound).
    let estimate = |k: usize, witnesses: &[Twist]| -> (f64, Option<Twist>) {
        match holdability::min_blocking_until(&p.contacts.gather(&order[..k]), &p.excl, witnesses, bound) {
            Some(m) => (m.value, Some(m.twist)),
            None => (0.0, None),
        }
    };
    let (full, _) = estimate(order.len(), &witnesses);
    if full < bound {
        return None;
    }
    // Safeguarded interpolation search: the next probe interpolates the bracket's values
    // linearly to the bound, alternating with a bisection step whenever the previous probe
    // did not halve the bracket.
    let (mut lo, mut hi, mut hv, mut lv) = (0usize, order.len(), full, 0.0f64);
    let mut bisect_next = false;
    while hi - lo > 1 {
        let width = hi - lo;
        let mid = if bisect_next || hv <= lv {
            lo + width / 2
        } else {
            let f = ((bound - lv) / (hv - lv)).clamp(0.0, 1.0);
            (lo + (f * width as f64).round() as usize).clamp(lo + 1, hi - 1)
        };
        let (v, tw) = estimate(mid, &witnesses);
        if v >= bound {
            hi = mid;
            hv = v;
        } else {
            lo = mid;
            lv = v.max(lv);
            if let Some(t) = tw {
                remember(&mut witnesses, t);
            }
        }
        bisect_next = 2 * (hi - lo) > width;
    }
    // Phase 2: certified decisions from the local search's candidate `hi` upwards.
    let decide = |k: usize, witnesses: &[Twist]| -> (Option<f64>, Option<Twist>) {
        // Every probe of this phase is at least `hi` long, where the local search passed.
        match certify::decide_past_local_pass(&p.contacts.gather(&order[..k]), &p.excl, witnesses, bound, &opts) {
            certify::Decision::AtLeast(l) => (Some(l), None),
            certify::Decision::Below { twist, .. } | certify::Decision::Undecided { twist, .. } => (None, Some(twist)),
            certify::Decision::NothingAllowed => (None, None),
        }
    };
    let mut failing = lo;
    let slack = (CERTIFY_SLACK * hi as f64).ceil().max(1.0) as usize;
    let mut probe = (hi + slack).min(order.len());
    let mut step = slack;
    let (mut passing, mut lower) = loop {
        let (pass, tw) = decide(probe, &witnesses);
        if let Some(l) = pass {
            break (probe, l);
        }
        if let Some(t) = tw {
            remember(&mut witnesses, t);
        }
        if probe == order.len() {
            return None;
        }
        failing = probe;
        probe = (probe + step).min(order.len());
        step *= 2;
    };
    while passing - failing > 1 + (CERTIFY_SLACK * passing as f64).ceil() as usize {
        let mid = failing + (passing - failing) / 2;
        match decide(mid, &witnesses) {
            (Some(l), _) => (passing, lower) = (mid, l),
            (None, tw) => {
                failing = mid;
                if let Some(t) = tw {
                    remember(&mut witnesses, t);
                }
            }
        }
    }
    Some((passing, lower))
}

/// How far beyond the shortest prefix the local search accepts (a fraction of its length) the
/// certified phase of [`bisect_stop`] probes first, and how close it brings a passing prefix
/// to the longest failing one: a certified decision at a prefix whose holdability is barely
/// above the bound costs up to the whole cell budget, one a few percent above a tenth of that,
/// and a shell 3% longer than the shortest holds a little more.
const CERTIFY_SLACK: f64 = 0.03;

/// Designs up to `opts.candidates` diverse shells holding `object_world` (see the module doc).
/// Fewer are returned only when fewer distinct shells were grown.
pub fn design_shells(object_world: &Mesh, opts: &FreeFormOptions) -> Result<Vec<ShellCandidate>, FreeFormError> {
    let g = generate(object_world, opts)?;
    let chosen = choose(&g, opts);
    Ok(finish(&g, &chosen))
}

/// Steps 1-4 of the method: targets, their preparation and the distinct grown shells.
fn generate(object_world: &Mesh, opts: &FreeFormOptions) -> Result<Generated, FreeFormError> {
    validate_object(object_world)?;
    validate_options(opts, object_world.triangles.len())?;
    let frame = UnitFrame::of(object_world).ok_or(FreeFormError::EmptyMesh)?;
    // A coarse object (a 12-triangle box) is subdivided first: contacts sit at barycentres.
    let unit = targets::subdivide_coarse(targets::surface_target(&object_world.transformed(&frame.to_unit())), COARSE_EDGE, COARSE_MIN_TRIANGLES);
    let parent = unit.source;
    let unit = unit.mesh;
    let object = {
        let contacts = Contacts::from_mesh(&unit);
        let intrinsic = free_motion::intrinsic_free_motions_of(&unit, &contacts);
        ObjectSurface { unit: unit.clone(), contacts, intrinsic, frame }
    };
    let mut user_rays: Vec<Twist> = opts.free_directions.iter().map(|d| holdability::translation(&d.normalize())).collect();
    user_rays.extend(opts.free_motions.iter().map(|m| frame.twist_to_unit(m).normalize()));
    let mut unc_object = vec![false; object_world.triangles.len()];
    for u in &opts.uncoverable {
        if let Uncoverable::Triangles(list) = u {
            list.iter().for_each(|&t| unc_object[t] = true);
        }
    }
    let unc_src: Vec<bool> = parent.iter().map(|&t| unc_object[t]).collect();
    let gravity = opts.gravity.normalize();
    let mut targets: Vec<Target> = vec![targets::surface_target(&unit)];
    if let Some(d) = opts.free_directions.first() {
        let ext = targets::extrusion_target(&unit, &d.normalize());
        if !ext.mesh.triangles.is_empty() {
            targets.push(ext);
        }
    }
    let mut prepared: Vec<Prepared> = targets
        .into_par_iter()
        .map(|t| prepare(t, &object, &user_rays, opts, &unc_src))
        .collect::<Result<_, _>>()?;
    let want_hull = match opts.convex_hull {
        HullMode::Always => true,
        HullMode::Never => false,
        HullMode::Auto => !prepared[0].viable,
    };
    if want_hull {
        if let Ok(h) = targets::hull_target(&unit) {
            prepared.push(prepare(targets::subdivide_coarse(h, COARSE_EDGE, COARSE_MIN_TRIANGLES), &object, &user_rays, opts, &unc_src)?);
        }
    }
    if prepared.iter().all(|p| !p.eligible.iter().any(|&e| e)) {
        let names: Vec<&str> = prepared.iter().map(|p| kind_name(p.target.kind)).collect();
        return Err(FreeFormError::NothingCoverable(names.join(", ")));
    }
    if !prepared.iter().any(|p| p.viable) {
        // Each target's value is the witness that settled its decision, only just under the
        // threshold: bracket what its coverable triangles hold, so the error says how far.
        prepared.par_iter_mut().filter(|p| !p.touch_limited && p.reach > 0.0).for_each(|p| {
            let elig: Vec<usize> = (0..p.eligible.len()).filter(|&t| p.eligible[t]).collect();
            if let Some(b) = certify::certify(&p.contacts.gather(&elig), &p.excl, &[], &bracket_options(SHELL_GAP, BRACKET_CELLS / 4)) {
                p.reach = p.reach.min(b.upper / p.full_h);
            }
        });
    }
    let summary = || {
        prepared
            .iter()
            .map(|p| {
                let how = if p.touch_limited { " (estimated for its finished solid: the object triangles within a grid step of it)" } else { "" };
                format!("{} {:.4}{how}", kind_name(p.target.kind), p.reach)
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    let viable: Vec<usize> = (0..prepared.len()).filter(|&i| prepared[i].viable).collect();
    let best = prepared.iter().map(|p| p.reach).fold(0.0, f64::max);
    let estimated = prepared.iter().any(|p| p.touch_limited && p.reach == best);
    if viable.is_empty() {
        return Err(FreeFormError::Unreachable { threshold: opts.threshold, best, targets: summary(), estimated });
    }
    let grown: Vec<Grown> = (0..opts.generated)
        .into_par_iter()
        .filter_map(|c| {
            let tid = viable[c % viable.len()];
            grow_one(&prepared[tid], tid, c, opts, &gravity)
        })
        .collect();
    let mut distinct: Vec<Grown> = Vec::new();
    for g in grown {
        if !distinct.iter().any(|d| d.target == g.target && d.triangles == g.triangles) {
            distinct.push(g);
        }
    }
    if distinct.is_empty() {
        return Err(FreeFormError::Unreachable { threshold: opts.threshold, best, targets: summary(), estimated });
    }
    Ok(Generated { frame, prepared, user_rays, distinct, sweep: opts.free_directions.first().map(|d| d.normalize()) })
}

/// Step 5: indices into `g.distinct` of `opts.candidates` diverse shells.
fn choose(g: &Generated, opts: &FreeFormOptions) -> Vec<usize> {
    let members: Vec<cluster::Member> = g
        .distinct
        .iter()
        .map(|d| cluster::Member { target: d.target, target_size: g.prepared[d.target].eligible.len(), triangles: &d.triangles })
        .collect();
    cluster::choose_diverse(&members, opts.candidates, opts.seed)
}

/// The chosen shells in world units, each with its certified holdability bracket.
fn finish(g: &Generated, chosen: &[usize]) -> Vec<ShellCandidate> {
    let to_world = g.frame.to_world();
    let world_meshes: Vec<Mesh> = g.prepared.iter().map(|p| p.target.mesh.transformed(&to_world)).collect();
    chosen
        .par_iter()
        .map(|&i| {
            let d = &g.distinct[i];
            let p = &g.prepared[d.target];
            let mut free: Vec<[f64; 6]> = p.intrinsic.iter().map(twist_array).collect();
            free.extend(g.user_rays.iter().map(twist_array));
            free.extend(p.one_way.iter().map(twist_array));
            let started = std::time::Instant::now();
            let b = certify::certify(&p.contacts.gather(&d.triangles), &p.excl, &[], &bracket_options(SHELL_GAP, BRACKET_CELLS));
            let bracket_ms = started.elapsed().as_secs_f64() * 1e3;
            let (lower, upper, twist, complete) = match b {
                Some(b) => (b.lower.max(d.lower), b.upper, b.twist, b.complete || b.upper <= (1.0 + SHELL_GAP) * d.lower),
                None => (d.lower, d.lower, Twist::zeros(), false),
            };
            ShellCandidate {
                target: p.target.kind,
                target_mesh: world_meshes[d.target].clone(),
                triangles: d.triangles.clone(),
                holdability: lower / p.full_h,
                holdability_upper: upper / p.full_lower.max(f64::MIN_POSITIVE),
                weakest_twist: twist_array(&twist),
                bracket_complete: complete,
                growth_ms: d.growth_ms,
                bracket_ms,
                exclusion: p.excl.clone(),
                surface: p.surface.clone(),
                solid_holdability: None,
                seed_triangle: d.seed_triangle,
                weights: d.weights,
                free_motions: free,
                sweep_direction: if p.target.kind == TargetKind::Extrusion { g.sweep } else { None },
            }
        })
        .collect()
}

fn twist_array(t: &Twist) -> [f64; 6] {
    [t[0], t[1], t[2], t[3], t[4], t[5]]
}
