//! Our one wrapper around `manifold3d::sys`: owns the pointers, checks status, volume and genus after every operation.
//!
//! Two owning handles: [`Solid`] (a `ManifoldManifold`, 3-D) and [`Section`] (a
//! `ManifoldCrossSection`, 2-D). Every C object is created the way the C API requires: memory
//! from `manifold_alloc_*`, the default object placed there by the allocator destroyed, the
//! result constructed in place, and finally `manifold_delete_*` (destructor + free) on drop.
//! After every operation the status is read (which also forces manifold's lazy CSG tree to be
//! evaluated, so a [`Solid`] never shares unevaluated state between threads) and a failure
//! becomes a [`ManifoldError`] naming the operation.
//!
//! Matrices are nalgebra homogeneous matrices (`Matrix4` for 3-D, `Matrix3` for 2-D); lengths in
//! mm, angles in degrees. All `unsafe` of the crate lives in this file.

use crate::mesh::{Aabb, Mesh};
use manifold3d::sys;
use nalgebra::{Matrix3, Matrix4, Point3, Vector3};
use crate::hashing::HashMap;
use std::ffi::c_void;

/// What manifold reported about an object (`ManifoldError` in the C API).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// No error.
    NoError,
    /// A vertex had a NaN or infinite coordinate.
    NonFiniteVertex,
    /// The input was not a closed 2-manifold (holes, edges shared by 3+ triangles, flips).
    NotManifold,
    /// A triangle referenced a vertex that does not exist.
    VertexIndexOutOfBounds,
    /// The vertex property array length did not match.
    PropertiesWrongLength,
    /// Vertices had fewer than three properties.
    MissingPositionProperties,
    /// Merge vectors had different lengths.
    MergeVectorsDifferentLengths,
    /// A merge index was out of bounds.
    MergeIndexOutOfBounds,
    /// A transform had the wrong length.
    TransformWrongLength,
    /// A run index had the wrong length.
    RunIndexWrongLength,
    /// A face-id array had the wrong length.
    FaceIdWrongLength,
    /// A constructor got invalid parameters (e.g. a non-positive radius).
    InvalidConstruction,
    /// A code this wrapper does not know.
    Unknown(u32),
}

impl Status {
    fn from_raw(code: sys::ManifoldError) -> Status {
        match code {
            sys::ManifoldError_MANIFOLD_NO_ERROR => Status::NoError,
            sys::ManifoldError_MANIFOLD_NON_FINITE_VERTEX => Status::NonFiniteVertex,
            sys::ManifoldError_MANIFOLD_NOT_MANIFOLD => Status::NotManifold,
            sys::ManifoldError_MANIFOLD_VERTEX_INDEX_OUT_OF_BOUNDS => Status::VertexIndexOutOfBounds,
            sys::ManifoldError_MANIFOLD_PROPERTIES_WRONG_LENGTH => Status::PropertiesWrongLength,
            sys::ManifoldError_MANIFOLD_MISSING_POSITION_PROPERTIES => Status::MissingPositionProperties,
            sys::ManifoldError_MANIFOLD_MERGE_VECTORS_DIFFERENT_LENGTHS => Status::MergeVectorsDifferentLengths,
            sys::ManifoldError_MANIFOLD_MERGE_INDEX_OUT_OF_BOUNDS => Status::MergeIndexOutOfBounds,
            sys::ManifoldError_MANIFOLD_TRANSFORM_WRONG_LENGTH => Status::TransformWrongLength,
            sys::ManifoldError_MANIFOLD_RUN_INDEX_WRONG_LENGTH => Status::RunIndexWrongLength,
            sys::ManifoldError_MANIFOLD_FACE_ID_WRONG_LENGTH => Status::FaceIdWrongLength,
            sys::ManifoldError_MANIFOLD_INVALID_CONSTRUCTION => Status::InvalidConstruction,
            other => Status::Unknown(other),
        }
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = match self {
            Status::NoError => "no error",
            Status::NonFiniteVertex => "a vertex has a NaN or infinite coordinate",
            Status::NotManifold => "the mesh is not a closed 2-manifold (holes, non-manifold edges or flipped faces)",
            Status::VertexIndexOutOfBounds => "a triangle references a vertex that does not exist",
            Status::PropertiesWrongLength => "the vertex property array has the wrong length",
            Status::MissingPositionProperties => "vertices have fewer than 3 properties",
            Status::MergeVectorsDifferentLengths => "merge vectors have different lengths",
            Status::MergeIndexOutOfBounds => "a merge index is out of bounds",
            Status::TransformWrongLength => "a transform has the wrong length",
            Status::RunIndexWrongLength => "a run index has the wrong length",
            Status::FaceIdWrongLength => "a face-id array has the wrong length",
            Status::InvalidConstruction => "invalid construction parameters",
            Status::Unknown(c) => return write!(f, "unknown manifold status code {c}"),
        };
        f.write_str(s)
    }
}

/// Why a manifold operation failed. Every variant names the operation (`op`).
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum ManifoldError {
    /// Manifold flagged the result with a non-zero status.
    #[error("manifold {op} failed: {status}")]
    Status {
        /// The operation.
        op: &'static str,
        /// What manifold reported.
        status: Status,
    },
    /// The arguments were rejected before calling manifold.
    #[error("manifold {op}: invalid input: {reason}")]
    InvalidInput {
        /// The operation.
        op: &'static str,
        /// What is wrong and how to fix it.
        reason: String,
    },
    /// The result had to be a solid but is empty or encloses no volume.
    #[error("manifold {op}: the result is not a solid (volume {volume:.6} mm^3, {triangles} triangles); check that the inputs overlap / are not degenerate")]
    NotSolid {
        /// The operation.
        op: &'static str,
        /// Enclosed volume of the result.
        volume: f64,
        /// Triangles of the result.
        triangles: usize,
    },
    /// The signed-distance callback of [`Solid::level_set`] panicked.
    #[error("manifold level_set: the SDF callback panicked; make it total (no unwrap/index panics) over the whole bounds")]
    SdfPanicked,
}

/// Result type of this module.
pub type Result<T> = std::result::Result<T, ManifoldError>;

/// Boolean operation kinds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BoolOp {
    /// A ∪ B.
    Union,
    /// A − B.
    Difference,
    /// A ∩ B.
    Intersection,
}

impl BoolOp {
    fn raw(self) -> sys::ManifoldOpType {
        match self {
            BoolOp::Union => sys::ManifoldOpType_MANIFOLD_ADD,
            BoolOp::Difference => sys::ManifoldOpType_MANIFOLD_SUBTRACT,
            BoolOp::Intersection => sys::ManifoldOpType_MANIFOLD_INTERSECT,
        }
    }
    fn name(self) -> &'static str {
        match self {
            BoolOp::Union => "union",
            BoolOp::Difference => "difference",
            BoolOp::Intersection => "intersection",
        }
    }
}

/// How overlapping or nested 2-D outlines fill (`ManifoldFillRule`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FillRule {
    /// Alternating inside/outside at every crossing (OpenSCAD's `polygon` rule).
    EvenOdd,
    /// Inside where the winding number is non-zero.
    NonZero,
    /// Inside where the winding number is positive.
    Positive,
    /// Inside where the winding number is negative.
    Negative,
}

impl FillRule {
    fn raw(self) -> sys::ManifoldFillRule {
        match self {
            FillRule::EvenOdd => sys::ManifoldFillRule_MANIFOLD_FILL_RULE_EVEN_ODD,
            FillRule::NonZero => sys::ManifoldFillRule_MANIFOLD_FILL_RULE_NON_ZERO,
            FillRule::Positive => sys::ManifoldFillRule_MANIFOLD_FILL_RULE_POSITIVE,
            FillRule::Negative => sys::ManifoldFillRule_MANIFOLD_FILL_RULE_NEGATIVE,
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Raw memory helpers: allocate with manifold_alloc_*, then destroy the default object so the
// memory is ready for the in-place constructors (`void *mem` arguments).

fn mem_manifold() -> *mut c_void {
    // SAFETY: alloc returns a `new`-ed default Manifold; destructing it leaves raw memory of the
    // right size and alignment that a C constructor re-initialises before anyone reads it.
    unsafe {
        let p = sys::manifold_alloc_manifold();
        sys::manifold_destruct_manifold(p);
        p as *mut c_void
    }
}

fn mem_manifold_vec() -> *mut c_void {
    // SAFETY: as in `mem_manifold`.
    unsafe {
        let p = sys::manifold_alloc_manifold_vec();
        sys::manifold_destruct_manifold_vec(p);
        p as *mut c_void
    }
}

fn mem_cross_section() -> *mut c_void {
    // SAFETY: as in `mem_manifold`.
    unsafe {
        let p = sys::manifold_alloc_cross_section();
        sys::manifold_destruct_cross_section(p);
        p as *mut c_void
    }
}

fn mem_cross_section_vec() -> *mut c_void {
    // SAFETY: as in `mem_manifold`.
    unsafe {
        let p = sys::manifold_alloc_cross_section_vec();
        sys::manifold_destruct_cross_section_vec(p);
        p as *mut c_void
    }
}

fn mem_meshgl64() -> *mut c_void {
    // SAFETY: as in `mem_manifold`.
    unsafe {
        let p = sys::manifold_alloc_meshgl64();
        sys::manifold_destruct_meshgl64(p);
        p as *mut c_void
    }
}

fn mem_box() -> *mut c_void {
    // SAFETY: as in `mem_manifold`.
    unsafe {
        let p = sys::manifold_alloc_box();
        sys::manifold_destruct_box(p);
        p as *mut c_void
    }
}

fn mem_rect() -> *mut c_void {
    // SAFETY: as in `mem_manifold`.
    unsafe {
        let p = sys::manifold_alloc_rect();
        sys::manifold_destruct_rect(p);
        p as *mut c_void
    }
}

fn mem_simple_polygon() -> *mut c_void {
    // SAFETY: as in `mem_manifold`.
    unsafe {
        let p = sys::manifold_alloc_simple_polygon();
        sys::manifold_destruct_simple_polygon(p);
        p as *mut c_void
    }
}

fn mem_polygons() -> *mut c_void {
    // SAFETY: as in `mem_manifold`.
    unsafe {
        let p = sys::manifold_alloc_polygons();
        sys::manifold_destruct_polygons(p);
        p as *mut c_void
    }
}

/// An owned `ManifoldPolygons` (freed on drop).
struct Polygons(*mut sys::ManifoldPolygons);

impl Polygons {
    fn new(outlines: &[Vec<[f64; 2]>]) -> Polygons {
        let simples: Vec<*mut sys::ManifoldSimplePolygon> = outlines
            .iter()
            .map(|o| {
                let mut pts: Vec<sys::ManifoldVec2> = o.iter().map(|p| sys::ManifoldVec2 { x: p[0], y: p[1] }).collect();
                // SAFETY: the constructor copies `pts` into the freshly prepared memory.
                unsafe { sys::manifold_simple_polygon(mem_simple_polygon(), pts.as_mut_ptr(), pts.len()) }
            })
            .collect();
        let mut ptrs = simples.clone();
        // SAFETY: copies every simple polygon; we free our copies right after.
        let p = unsafe { sys::manifold_polygons(mem_polygons(), ptrs.as_mut_ptr(), ptrs.len()) };
        for s in simples {
            // SAFETY: each was created above and is not used again.
            unsafe { sys::manifold_delete_simple_polygon(s) };
        }
        Polygons(p)
    }

    fn outlines(&self) -> Vec<Vec<[f64; 2]>> {
        // SAFETY: read-only queries on a valid object, indices within the reported lengths.
        unsafe {
            let n = sys::manifold_polygons_length(self.0);
            (0..n)
                .map(|i| {
                    let m = sys::manifold_polygons_simple_length(self.0, i as i32);
                    (0..m)
                        .map(|j| {
                            let v = sys::manifold_polygons_get_point(self.0, i as i32, j as i32);
                            [v.x, v.y]
                        })
                        .collect()
                })
                .collect()
        }
    }
}

impl Drop for Polygons {
    fn drop(&mut self) {
        // SAFETY: we own the object.
        unsafe { sys::manifold_delete_polygons(self.0) }
    }
}

fn finite3(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

// ---------------------------------------------------------------------------------------------

/// An owned manifold solid (`ManifoldManifold`). Cheap to clone (manifold shares the mesh).
pub struct Solid {
    ptr: *mut sys::ManifoldManifold,
}

// SAFETY: a Solid's C++ object is only reached through this handle, and every constructor in
// this module evaluates the lazy CSG tree (by reading the status) before returning, so what may
// be shared with clones is an immutable, fully evaluated mesh.
unsafe impl Send for Solid {}

impl Drop for Solid {
    fn drop(&mut self) {
        // SAFETY: we own the object; it was constructed in memory from manifold_alloc_manifold.
        unsafe { sys::manifold_delete_manifold(self.ptr) }
    }
}

impl Clone for Solid {
    fn clone(&self) -> Solid {
        // SAFETY: copy-constructs into fresh memory.
        Solid { ptr: unsafe { sys::manifold_copy(mem_manifold(), self.ptr) } }
    }
}

impl std::fmt::Debug for Solid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Solid")
            .field("triangles", &self.num_tri())
            .field("volume", &self.volume())
            .field("genus", &self.genus())
            .finish()
    }
}

impl Solid {
    /// Takes ownership of a freshly constructed object and checks its status.
    fn wrap(op: &'static str, ptr: *mut sys::ManifoldManifold) -> Result<Solid> {
        let s = Solid { ptr };
        match s.status() {
            Status::NoError => Ok(s),
            status => Err(ManifoldError::Status { op, status }),
        }
    }

    /// Like [`Solid::wrap`] but also requires a non-empty result with positive volume.
    fn wrap_solid(op: &'static str, ptr: *mut sys::ManifoldManifold) -> Result<Solid> {
        Solid::wrap(op, ptr)?.require_solid(op)
    }

    /// Returns `self` when it is non-empty with positive volume, else [`ManifoldError::NotSolid`].
    pub fn require_solid(self, op: &'static str) -> Result<Solid> {
        let volume = self.volume();
        if self.is_empty() || !(volume > 0.0) {
            return Err(ManifoldError::NotSolid { op, volume, triangles: self.num_tri() });
        }
        Ok(self)
    }

    /// The empty solid.
    pub fn empty() -> Solid {
        // SAFETY: constructs into fresh memory.
        Solid { ptr: unsafe { sys::manifold_empty(mem_manifold()) } }
    }

    /// An axis-aligned box with edge lengths `size`, min corner at the origin or centred.
    pub fn cube(size: [f64; 3], center: bool) -> Result<Solid> {
        if !finite3(&size) || size.iter().any(|&s| s <= 0.0) {
            return Err(ManifoldError::InvalidInput {
                op: "cube",
                reason: format!("edge lengths {size:?} must be finite and positive"),
            });
        }
        // SAFETY: constructs into fresh memory.
        let p = unsafe { sys::manifold_cube(mem_manifold(), size[0], size[1], size[2], center as i32) };
        Solid::wrap_solid("cube", p)
    }

    /// Manifold's geodesic sphere (`segments` around, rounded up to a multiple of 4). For
    /// OpenSCAD's ring-layout sphere build the points and use [`Solid::hull_points`].
    pub fn sphere(r: f64, segments: u32) -> Result<Solid> {
        if !(r.is_finite() && r > 0.0) || segments < 3 {
            return Err(ManifoldError::InvalidInput {
                op: "sphere",
                reason: format!("radius {r} must be positive and segments {segments} at least 3"),
            });
        }
        // SAFETY: constructs into fresh memory.
        let p = unsafe { sys::manifold_sphere(mem_manifold(), r, segments as i32) };
        Solid::wrap_solid("sphere", p)
    }

    /// A cylinder or cone along +z: `r_low` at z = 0, `r_high` at z = h (either may be 0 for a
    /// cone, not both); circle points at 360*i/segments degrees; `center` puts it on z = 0.
    pub fn cylinder(h: f64, r_low: f64, r_high: f64, segments: u32, center: bool) -> Result<Solid> {
        let ok = h.is_finite() && h > 0.0 && r_low.is_finite() && r_high.is_finite();
        if !ok || r_low < 0.0 || r_high < 0.0 || (r_low == 0.0 && r_high == 0.0) || segments < 3 {
            return Err(ManifoldError::InvalidInput {
                op: "cylinder",
                reason: format!(
                    "h {h} must be positive, radii {r_low}/{r_high} non-negative and not both 0, segments {segments} >= 3"
                ),
            });
        }
        if r_low == 0.0 {
            // Manifold needs a positive bottom radius: build the cone upside down and flip it.
            let flipped = Solid::cylinder(h, r_high, 0.0, segments, false)?;
            let m = Matrix4::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0, h, 0.0, 0.0, 0.0, 1.0);
            let up = flipped.transform(&m)?;
            return if center { up.translate([0.0, 0.0, -h / 2.0]) } else { Ok(up) };
        }
        // SAFETY: constructs into fresh memory.
        let p = unsafe { sys::manifold_cylinder(mem_manifold(), h, r_low, r_high, segments as i32, center as i32) };
        Solid::wrap_solid("cylinder", p)
    }

    /// A solid from a closed, outward (counter-clockwise) triangle mesh. Vertices at identical
    /// positions are welded first and manifold then merges nearly coincident open-edge
    /// vertices, so an STL-like triangle soup of a closed surface becomes a manifold.
    pub fn from_mesh(mesh: &Mesh) -> Result<Solid> {
        const OP: &str = "from_mesh";
        if mesh.triangles.is_empty() {
            return Err(ManifoldError::InvalidInput { op: OP, reason: "the mesh has no triangles".into() });
        }
        let nv = mesh.vertices.len();
        if let Some(t) = mesh.triangles.iter().find(|t| t.iter().any(|&i| i as usize >= nv)) {
            return Err(ManifoldError::InvalidInput {
                op: OP,
                reason: format!("triangle {t:?} references a vertex beyond the {nv} vertices"),
            });
        }
        if let Some(p) = mesh.vertices.iter().find(|p| !finite3(p.coords.as_slice())) {
            return Err(ManifoldError::InvalidInput { op: OP, reason: format!("vertex {p:?} is not finite") });
        }
        // Exact-position weld (STL soups repeat each corner bit-identically).
        let mut ids: HashMap<[u64; 3], u64> = HashMap::with_capacity_and_hasher(nv, Default::default());
        let mut props: Vec<f64> = Vec::with_capacity(nv * 3);
        let remap: Vec<u64> = mesh
            .vertices
            .iter()
            .map(|p| {
                let n = ids.len() as u64;
                *ids.entry(crate::mesh::position_key(p)).or_insert_with(|| {
                    // +0.0 writes -0.0 as 0.0, as the key welds them.
                    props.extend_from_slice(&[p.x + 0.0, p.y + 0.0, p.z + 0.0]);
                    n
                })
            })
            .collect();
        let mut tris: Vec<u64> = Vec::with_capacity(mesh.triangles.len() * 3);
        for t in &mesh.triangles {
            let (a, b, c) = (remap[t[0] as usize], remap[t[1] as usize], remap[t[2] as usize]);
            if a != b && b != c && a != c {
                tris.extend_from_slice(&[a, b, c]);
            }
        }
        if tris.is_empty() {
            return Err(ManifoldError::InvalidInput { op: OP, reason: "every triangle is degenerate".into() });
        }
        let n_verts = props.len() / 3;
        // SAFETY: the constructor copies both arrays; `merge` either returns a new object in
        // `mem2` (then we free the original) or frees `mem2` itself and returns the original.
        unsafe {
            let mg = sys::manifold_meshgl64(mem_meshgl64(), props.as_mut_ptr(), n_verts, 3, tris.as_mut_ptr(), tris.len() / 3);
            let mem2 = mem_meshgl64();
            let merged = sys::manifold_meshgl64_merge(mem2, mg);
            if merged as *mut c_void == mem2 {
                sys::manifold_delete_meshgl64(mg);
            }
            let p = sys::manifold_of_meshgl64(mem_manifold(), merged);
            sys::manifold_delete_meshgl64(merged);
            Solid::wrap(OP, p)
        }
    }

    /// The triangle mesh (vertices shared, counter-clockwise outward).
    pub fn to_mesh(&self) -> Mesh {
        // SAFETY: the mesh is copied into buffers sized by the reported lengths, then freed.
        unsafe {
            let mg = sys::manifold_get_meshgl64(mem_meshgl64(), self.ptr);
            let nprop = sys::manifold_meshgl64_num_prop(mg).max(3);
            let mut props = vec![0.0f64; sys::manifold_meshgl64_vert_properties_length(mg)];
            sys::manifold_meshgl64_vert_properties(props.as_mut_ptr() as *mut c_void, mg);
            let mut tris = vec![0u64; sys::manifold_meshgl64_tri_length(mg)];
            sys::manifold_meshgl64_tri_verts(tris.as_mut_ptr() as *mut c_void, mg);
            sys::manifold_delete_meshgl64(mg);
            let vertices = props.chunks_exact(nprop).map(|v| Point3::new(v[0], v[1], v[2])).collect();
            let triangles = tris.chunks_exact(3).map(|t| [t[0] as u32, t[1] as u32, t[2] as u32]).collect();
            Mesh { vertices, triangles }
        }
    }

    /// A ∪ B.
    pub fn union(&self, other: &Solid) -> Result<Solid> {
        self.boolean(other, BoolOp::Union)
    }

    /// A − B.
    pub fn difference(&self, other: &Solid) -> Result<Solid> {
        self.boolean(other, BoolOp::Difference)
    }

    /// A ∩ B.
    pub fn intersection(&self, other: &Solid) -> Result<Solid> {
        self.boolean(other, BoolOp::Intersection)
    }

    /// A binary boolean (the result may be empty; see [`Solid::require_solid`]).
    pub fn boolean(&self, other: &Solid, op: BoolOp) -> Result<Solid> {
        // SAFETY: constructs into fresh memory from two valid objects.
        let p = unsafe { sys::manifold_boolean(mem_manifold(), self.ptr, other.ptr, op.raw()) };
        Solid::wrap(op.name(), p)
    }

    /// A boolean over many solids at once (manifold orders the work; much faster than a chain):
    /// union of all, the first minus all others, or the intersection of all. No solids gives
    /// the empty solid.
    pub fn batch(solids: &[Solid], op: BoolOp) -> Result<Solid> {
        match solids.len() {
            0 => return Ok(Solid::empty()),
            1 => return Ok(solids[0].clone()),
            _ => {}
        }
        let v = ManifoldVec::new(solids);
        // SAFETY: constructs into fresh memory from a valid vector.
        let p = unsafe { sys::manifold_batch_boolean(mem_manifold(), v.0, op.raw()) };
        Solid::wrap(op.name(), p)
    }

    /// Union of many solids.
    pub fn union_all(solids: &[Solid]) -> Result<Solid> {
        Solid::batch(solids, BoolOp::Union)
    }

    /// The first solid minus all the others.
    pub fn difference_all(solids: &[Solid]) -> Result<Solid> {
        Solid::batch(solids, BoolOp::Difference)
    }

    /// Intersection of many solids.
    pub fn intersection_all(solids: &[Solid]) -> Result<Solid> {
        Solid::batch(solids, BoolOp::Intersection)
    }

    /// Convex hull of this solid.
    pub fn hull(&self) -> Result<Solid> {
        // SAFETY: constructs into fresh memory.
        let p = unsafe { sys::manifold_hull(mem_manifold(), self.ptr) };
        Solid::wrap("hull", p)
    }

    /// Convex hull of many solids together.
    pub fn hull_all(solids: &[Solid]) -> Result<Solid> {
        if solids.is_empty() {
            return Ok(Solid::empty());
        }
        let v = ManifoldVec::new(solids);
        // SAFETY: constructs into fresh memory from a valid vector.
        let p = unsafe { sys::manifold_batch_hull(mem_manifold(), v.0) };
        Solid::wrap("hull", p)
    }

    /// Convex hull of points (empty when they are fewer than 4 or coplanar).
    pub fn hull_points(points: &[Point3<f64>]) -> Result<Solid> {
        if let Some(p) = points.iter().find(|p| !finite3(p.coords.as_slice())) {
            return Err(ManifoldError::InvalidInput { op: "hull", reason: format!("point {p:?} is not finite") });
        }
        let mut pts: Vec<sys::ManifoldVec3> =
            points.iter().map(|p| sys::ManifoldVec3 { x: p.x, y: p.y, z: p.z }).collect();
        // SAFETY: the constructor copies the points.
        let p = unsafe { sys::manifold_hull_pts(mem_manifold(), pts.as_mut_ptr(), pts.len()) };
        Solid::wrap("hull", p)
    }

    /// Applies an affine transform (the last row of `m` is ignored). A mirroring matrix is fine:
    /// manifold keeps the result outward-oriented.
    pub fn transform(&self, m: &Matrix4<f64>) -> Result<Solid> {
        if !finite3(m.as_slice()) {
            return Err(ManifoldError::InvalidInput { op: "transform", reason: format!("matrix {m} is not finite") });
        }
        let det = m.fixed_view::<3, 3>(0, 0).determinant();
        if det.abs() < 1e-300 {
            return Err(ManifoldError::InvalidInput {
                op: "transform",
                reason: "the matrix is singular (zero scale on an axis) and would flatten the solid".into(),
            });
        }
        // SAFETY: constructs into fresh memory; columns of the 3x4 matrix as manifold expects.
        let p = unsafe {
            sys::manifold_transform(
                mem_manifold(),
                self.ptr,
                m[(0, 0)],
                m[(1, 0)],
                m[(2, 0)],
                m[(0, 1)],
                m[(1, 1)],
                m[(2, 1)],
                m[(0, 2)],
                m[(1, 2)],
                m[(2, 2)],
                m[(0, 3)],
                m[(1, 3)],
                m[(2, 3)],
            )
        };
        Solid::wrap("transform", p)
    }

    /// Moves the solid by `v`.
    pub fn translate(&self, v: [f64; 3]) -> Result<Solid> {
        self.transform(&Matrix4::new_translation(&Vector3::from(v)))
    }

    /// Scales the solid per axis (non-zero factors; negative ones mirror).
    pub fn scale(&self, s: [f64; 3]) -> Result<Solid> {
        self.transform(&Matrix4::new_nonuniform_scaling(&Vector3::from(s)))
    }

    /// Splits by the plane `normal . x = offset`: (the part on the normal's side, the rest).
    pub fn split_by_plane(&self, normal: [f64; 3], offset: f64) -> Result<(Solid, Solid)> {
        check_plane("split_by_plane", normal, offset)?;
        // SAFETY: both halves are constructed into fresh memory.
        let pair = unsafe {
            sys::manifold_split_by_plane(mem_manifold(), mem_manifold(), self.ptr, normal[0], normal[1], normal[2], offset)
        };
        let a = Solid::wrap("split_by_plane", pair.first);
        let b = Solid::wrap("split_by_plane", pair.second);
        Ok((a?, b?))
    }

    /// Keeps only the part on the normal's side of the plane `normal . x = offset`.
    pub fn trim_by_plane(&self, normal: [f64; 3], offset: f64) -> Result<Solid> {
        check_plane("trim_by_plane", normal, offset)?;
        // SAFETY: constructs into fresh memory.
        let p = unsafe { sys::manifold_trim_by_plane(mem_manifold(), self.ptr, normal[0], normal[1], normal[2], offset) };
        Solid::wrap("trim_by_plane", p)
    }

    /// The connected components as separate solids.
    pub fn decompose(&self) -> Vec<Solid> {
        // SAFETY: the vector is constructed into fresh memory; every element is copied out
        // into its own fresh memory before the vector is freed.
        unsafe {
            let v = sys::manifold_decompose(mem_manifold_vec(), self.ptr);
            let n = sys::manifold_manifold_vec_length(v);
            let out = (0..n)
                .map(|i| Solid { ptr: sys::manifold_manifold_vec_get(mem_manifold(), v, i as i32) })
                .collect();
            sys::manifold_delete_manifold_vec(v);
            out
        }
    }

    /// Manifold's signed-distance mesher: the surface `sdf(p) = level` inside `bounds`
    /// (positive `sdf` is inside, as manifold defines it), sampled on a grid of `edge_length`.
    pub fn level_set<F>(sdf: F, bounds: Aabb, edge_length: f64, level: f64) -> Result<Solid>
    where
        F: Fn([f64; 3]) -> f64 + Sync,
    {
        Self::level_set_within(sdf, bounds, edge_length, level, -1.0)
    }

    /// [`Solid::level_set`] with every output vertex within `tolerance` of the true surface
    /// (root finding along the grid edge, more `sdf` calls); a non-positive tolerance keeps
    /// manifold's linear interpolation between the two nearest grid values.
    pub fn level_set_within<F>(sdf: F, bounds: Aabb, edge_length: f64, level: f64, tolerance: f64) -> Result<Solid>
    where
        F: Fn([f64; 3]) -> f64 + Sync,
    {
        const OP: &str = "level_set";
        let size = bounds.size();
        if bounds.is_empty() || !finite3(bounds.min.coords.as_slice()) || !finite3(bounds.max.coords.as_slice()) {
            return Err(ManifoldError::InvalidInput { op: OP, reason: format!("bounds {bounds:?} are empty or not finite") });
        }
        if !(edge_length.is_finite() && edge_length > 0.0 && level.is_finite()) {
            return Err(ManifoldError::InvalidInput {
                op: OP,
                reason: format!("edge length {edge_length} must be positive and level {level} finite"),
            });
        }
        let cells: f64 = (0..3).map(|k| (size[k] / edge_length).ceil() + 1.0).product();
        const MAX_CELLS: f64 = 2e8;
        if cells > MAX_CELLS {
            return Err(ManifoldError::InvalidInput {
                op: OP,
                reason: format!("{cells:.3e} grid cells exceed {MAX_CELLS:.0e}; use a larger edge length or smaller bounds"),
            });
        }
        struct Ctx<'a, F> {
            sdf: &'a F,
            panicked: std::sync::atomic::AtomicBool,
        }
        extern "C" fn trampoline<F: Fn([f64; 3]) -> f64 + Sync>(x: f64, y: f64, z: f64, ctx: *mut c_void) -> f64 {
            // SAFETY: ctx is the &Ctx passed below, alive for the whole call.
            let ctx = unsafe { &*(ctx as *const Ctx<F>) };
            match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| (ctx.sdf)([x, y, z]))) {
                Ok(v) if v.is_finite() => v,
                Ok(_) => -1e30,
                Err(_) => {
                    ctx.panicked.store(true, std::sync::atomic::Ordering::Relaxed);
                    -1e30
                }
            }
        }
        let ctx = Ctx { sdf: &sdf, panicked: std::sync::atomic::AtomicBool::new(false) };
        // SAFETY: the box and solid are constructed into fresh memory; the callback only reads
        // `ctx`, which outlives the call; the box is freed after use.
        let p = unsafe {
            let b = sys::manifold_box(
                mem_box(),
                bounds.min.x,
                bounds.min.y,
                bounds.min.z,
                bounds.max.x,
                bounds.max.y,
                bounds.max.z,
            );
            let p = sys::manifold_level_set(
                mem_manifold(),
                Some(trampoline::<F>),
                b,
                edge_length,
                level,
                if tolerance.is_finite() { tolerance } else { -1.0 },
                &ctx as *const Ctx<F> as *mut c_void,
            );
            sys::manifold_delete_box(b);
            p
        };
        let s = Solid::wrap(OP, p);
        if ctx.panicked.load(std::sync::atomic::Ordering::Relaxed) {
            return Err(ManifoldError::SdfPanicked);
        }
        s
    }

    /// Enclosed volume (mm^3).
    pub fn volume(&self) -> f64 {
        // SAFETY: read-only query.
        unsafe { sys::manifold_volume(self.ptr) }
    }

    /// Surface area (mm^2).
    pub fn surface_area(&self) -> f64 {
        // SAFETY: read-only query.
        unsafe { sys::manifold_surface_area(self.ptr) }
    }

    /// Topological genus of the whole mesh, `1 - euler/2` (0 for a ball, 1 for a torus; two
    /// separate balls give -1).
    pub fn genus(&self) -> i32 {
        // SAFETY: read-only query.
        unsafe { sys::manifold_genus(self.ptr) }
    }

    /// Number of triangles.
    pub fn num_tri(&self) -> usize {
        // SAFETY: read-only query.
        unsafe { sys::manifold_num_tri(self.ptr) }
    }

    /// Number of vertices.
    pub fn num_vert(&self) -> usize {
        // SAFETY: read-only query.
        unsafe { sys::manifold_num_vert(self.ptr) }
    }

    /// Axis-aligned bounds ([`Aabb::empty`] for an empty solid).
    pub fn bounds(&self) -> Aabb {
        if self.is_empty() {
            return Aabb::empty();
        }
        // SAFETY: the box is constructed into fresh memory, read, then freed.
        unsafe {
            let b = sys::manifold_bounding_box(mem_box(), self.ptr);
            let (lo, hi) = (sys::manifold_box_min(b), sys::manifold_box_max(b));
            sys::manifold_delete_box(b);
            Aabb { min: Point3::new(lo.x, lo.y, lo.z), max: Point3::new(hi.x, hi.y, hi.z) }
        }
    }

    /// True when the solid has no triangles.
    pub fn is_empty(&self) -> bool {
        // SAFETY: read-only query.
        unsafe { sys::manifold_is_empty(self.ptr) != 0 }
    }

    /// What manifold reports about this solid.
    pub fn status(&self) -> Status {
        // SAFETY: read-only query (evaluates pending CSG).
        Status::from_raw(unsafe { sys::manifold_status(self.ptr) })
    }
}

fn check_plane(op: &'static str, normal: [f64; 3], offset: f64) -> Result<()> {
    let n2: f64 = normal.iter().map(|x| x * x).sum();
    if !finite3(&normal) || !offset.is_finite() || n2 < 1e-24 {
        return Err(ManifoldError::InvalidInput {
            op,
            reason: format!("plane normal {normal:?} must be finite and non-zero, offset {offset} finite"),
        });
    }
    Ok(())
}

/// An owned `ManifoldManifoldVec` holding copies of solids (freed on drop).
struct ManifoldVec(*mut sys::ManifoldManifoldVec);

impl ManifoldVec {
    fn new(solids: &[Solid]) -> ManifoldVec {
        // SAFETY: constructs into fresh memory; push_back copies (shares) each manifold.
        unsafe {
            let v = sys::manifold_manifold_empty_vec(mem_manifold_vec());
            sys::manifold_manifold_vec_reserve(v, solids.len());
            for s in solids {
                sys::manifold_manifold_vec_push_back(v, s.ptr);
            }
            ManifoldVec(v)
        }
    }
}

impl Drop for ManifoldVec {
    fn drop(&mut self) {
        // SAFETY: we own the vector.
        unsafe { sys::manifold_delete_manifold_vec(self.0) }
    }
}

// ---------------------------------------------------------------------------------------------

/// An owned 2-D region (`ManifoldCrossSection`): polygons with holes, in the xy plane.
pub struct Section {
    ptr: *mut sys::ManifoldCrossSection,
}

// SAFETY: a CrossSection is an immutable shared path set; this handle is its only access.
unsafe impl Send for Section {}

impl Drop for Section {
    fn drop(&mut self) {
        // SAFETY: we own the object.
        unsafe { sys::manifold_delete_cross_section(self.ptr) }
    }
}

impl Clone for Section {
    fn clone(&self) -> Section {
        // SAFETY: copy-constructs into fresh memory.
        Section { ptr: unsafe { sys::manifold_cross_section_copy(mem_cross_section(), self.ptr) } }
    }
}

impl std::fmt::Debug for Section {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Section").field("area", &self.area()).field("vertices", &self.num_vert()).finish()
    }
}

impl Section {
    fn wrap(ptr: *mut sys::ManifoldCrossSection) -> Section {
        Section { ptr }
    }

    /// The empty region.
    pub fn empty() -> Section {
        // SAFETY: constructs into fresh memory.
        Section::wrap(unsafe { sys::manifold_cross_section_empty(mem_cross_section()) })
    }

    /// A rectangle with sides `size`, min corner at the origin or centred.
    pub fn square(size: [f64; 2], center: bool) -> Result<Section> {
        if !finite3(&size) || size.iter().any(|&s| s <= 0.0) {
            return Err(ManifoldError::InvalidInput {
                op: "square",
                reason: format!("side lengths {size:?} must be finite and positive"),
            });
        }
        // SAFETY: constructs into fresh memory.
        Ok(Section::wrap(unsafe { sys::manifold_cross_section_square(mem_cross_section(), size[0], size[1], center as i32) }))
    }

    /// A regular polygon of `segments` points at 360*i/segments degrees on radius `r`.
    pub fn circle(r: f64, segments: u32) -> Result<Section> {
        if !(r.is_finite() && r > 0.0) || segments < 3 {
            return Err(ManifoldError::InvalidInput {
                op: "circle",
                reason: format!("radius {r} must be positive and segments {segments} at least 3"),
            });
        }
        // SAFETY: constructs into fresh memory.
        Ok(Section::wrap(unsafe { sys::manifold_cross_section_circle(mem_cross_section(), r, segments as i32) }))
    }

    /// A region from outlines (any orientation) filled by `rule`.
    pub fn from_polygons(outlines: &[Vec<[f64; 2]>], rule: FillRule) -> Result<Section> {
        if let Some(p) = outlines.iter().flatten().find(|p| !finite3(&p[..])) {
            return Err(ManifoldError::InvalidInput { op: "polygon", reason: format!("point {p:?} is not finite") });
        }
        let polys = Polygons::new(outlines);
        // SAFETY: constructs into fresh memory from a valid polygon set.
        Ok(Section::wrap(unsafe { sys::manifold_cross_section_of_polygons(mem_cross_section(), polys.0, rule.raw()) }))
    }

    /// The outlines (outer counter-clockwise, holes clockwise).
    pub fn to_polygons(&self) -> Vec<Vec<[f64; 2]>> {
        // SAFETY: constructs into fresh memory; freed by `Polygons`' drop.
        let p = Polygons(unsafe { sys::manifold_cross_section_to_polygons(mem_polygons(), self.ptr) });
        p.outlines()
    }

    /// A binary boolean.
    pub fn boolean(&self, other: &Section, op: BoolOp) -> Section {
        // SAFETY: constructs into fresh memory.
        Section::wrap(unsafe { sys::manifold_cross_section_boolean(mem_cross_section(), self.ptr, other.ptr, op.raw()) })
    }

    /// A ∪ B.
    pub fn union(&self, other: &Section) -> Section {
        self.boolean(other, BoolOp::Union)
    }

    /// A − B.
    pub fn difference(&self, other: &Section) -> Section {
        self.boolean(other, BoolOp::Difference)
    }

    /// A ∩ B.
    pub fn intersection(&self, other: &Section) -> Section {
        self.boolean(other, BoolOp::Intersection)
    }

    /// A boolean over many regions (union of all, first minus the rest, intersection of all).
    pub fn batch(sections: &[Section], op: BoolOp) -> Section {
        match sections.len() {
            0 => return Section::empty(),
            1 => return sections[0].clone(),
            _ => {}
        }
        let v = SectionVec::new(sections);
        // SAFETY: constructs into fresh memory from a valid vector.
        Section::wrap(unsafe { sys::manifold_cross_section_batch_boolean(mem_cross_section(), v.0, op.raw()) })
    }

    /// Convex hull.
    pub fn hull(&self) -> Section {
        // SAFETY: constructs into fresh memory.
        Section::wrap(unsafe { sys::manifold_cross_section_hull(mem_cross_section(), self.ptr) })
    }

    /// Convex hull of many regions together.
    pub fn hull_all(sections: &[Section]) -> Section {
        if sections.is_empty() {
            return Section::empty();
        }
        let v = SectionVec::new(sections);
        // SAFETY: constructs into fresh memory from a valid vector.
        Section::wrap(unsafe { sys::manifold_cross_section_batch_hull(mem_cross_section(), v.0) })
    }

    /// Applies a 2-D affine transform (homogeneous 3x3; the last row is ignored).
    pub fn transform(&self, m: &Matrix3<f64>) -> Result<Section> {
        if !finite3(m.as_slice()) {
            return Err(ManifoldError::InvalidInput { op: "transform 2-D", reason: format!("matrix {m} is not finite") });
        }
        // SAFETY: constructs into fresh memory; columns of the 2x3 matrix.
        Ok(Section::wrap(unsafe {
            sys::manifold_cross_section_transform(
                mem_cross_section(),
                self.ptr,
                m[(0, 0)],
                m[(1, 0)],
                m[(0, 1)],
                m[(1, 1)],
                m[(0, 2)],
                m[(1, 2)],
            )
        }))
    }

    /// Moves the region by `v`.
    pub fn translate(&self, v: [f64; 2]) -> Result<Section> {
        self.transform(&Matrix3::new(1.0, 0.0, v[0], 0.0, 1.0, v[1], 0.0, 0.0, 1.0))
    }

    /// Area (mm^2).
    pub fn area(&self) -> f64 {
        // SAFETY: read-only query.
        unsafe { sys::manifold_cross_section_area(self.ptr) }
    }

    /// Number of vertices over all outlines.
    pub fn num_vert(&self) -> usize {
        // SAFETY: read-only query.
        unsafe { sys::manifold_cross_section_num_vert(self.ptr) as usize }
    }

    /// True when the region is empty.
    pub fn is_empty(&self) -> bool {
        // SAFETY: read-only query.
        unsafe { sys::manifold_cross_section_is_empty(self.ptr) != 0 }
    }

    /// Bounds as (min, max); `None` when empty.
    pub fn bounds(&self) -> Option<([f64; 2], [f64; 2])> {
        if self.is_empty() {
            return None;
        }
        // SAFETY: the rect is constructed into fresh memory, read, then freed.
        unsafe {
            let r = sys::manifold_cross_section_bounds(mem_rect(), self.ptr);
            let (lo, hi) = (sys::manifold_rect_min(r), sys::manifold_rect_max(r));
            sys::manifold_delete_rect(r);
            Some(([lo.x, lo.y], [hi.x, hi.y]))
        }
    }

    /// Extrudes along +z from z = 0 to `height` in `slices` slabs (OpenSCAD's meaning, >= 1),
    /// rotating the top by `twist_deg` (counter-clockwise, manifold's sense) and scaling it by
    /// `scale` (a zero scale makes an apex). The result must be a solid.
    pub fn extrude(&self, height: f64, slices: u32, twist_deg: f64, scale: [f64; 2]) -> Result<Solid> {
        const OP: &str = "extrude";
        if !(height.is_finite() && height > 0.0 && slices != 0 && twist_deg.is_finite() && finite3(&scale)) {
            return Err(ManifoldError::InvalidInput {
                op: OP,
                reason: format!("height {height} must be positive, slices {slices} >= 1, twist and scale finite"),
            });
        }
        if scale[0] < 0.0 || scale[1] < 0.0 {
            return Err(ManifoldError::InvalidInput { op: OP, reason: format!("scale {scale:?} must be non-negative") });
        }
        if self.is_empty() {
            return Err(ManifoldError::InvalidInput { op: OP, reason: "the 2-D profile is empty".into() });
        }
        let polys = Polygons::new(&self.to_polygons());
        // SAFETY: constructs into fresh memory from a valid polygon set.
        let p = unsafe {
            sys::manifold_extrude(mem_manifold(), polys.0, height, slices as i32 - 1, twist_deg, scale[0], scale[1])
        };
        Solid::wrap_solid(OP, p)
    }

    /// Revolves the part in x >= 0 about the y axis, which becomes z (the profile's y is the
    /// solid's z), over `angle_deg` (<= 360) in `segments` steps (>= 3). The result must be a
    /// solid.
    pub fn revolve(&self, segments: u32, angle_deg: f64) -> Result<Solid> {
        const OP: &str = "revolve";
        if segments < 3 || !(angle_deg.is_finite() && angle_deg > 0.0 && angle_deg <= 360.0) {
            return Err(ManifoldError::InvalidInput {
                op: OP,
                reason: format!("segments {segments} must be >= 3 and angle {angle_deg} in (0, 360]"),
            });
        }
        if self.is_empty() {
            return Err(ManifoldError::InvalidInput { op: OP, reason: "the 2-D profile is empty".into() });
        }
        let polys = Polygons::new(&self.to_polygons());
        // SAFETY: constructs into fresh memory from a valid polygon set.
        let p = unsafe { sys::manifold_revolve(mem_manifold(), polys.0, segments as i32, angle_deg) };
        Solid::wrap_solid(OP, p)
    }
}

/// Tunes the C allocator (glibc's malloc, which manifold's C++ and our Rust both use) so the
/// memory a shell frees is given back:
/// * one arena for all threads instead of one per thread, up to eight per core. The level set,
///   the decimation and the checks free a few hundred MB per shell on worker threads; held in
///   separate arenas, those pages were not reused by the other threads and the mug job's peak
///   grew with every shell (682-699 MB peak, with one arena 590-614 MB in the same time);
/// * blocks of 1 MiB and more always mapped on their own, so freeing one returns it to the
///   system. By default glibc raises that threshold to the largest block freed so far (up to
///   32 MiB), after which the level sets' and meshes' big arrays come from the heap and
///   fragment it (mug job, alternated runs: 419-433 MB peak against 458-508 MB, for about 8 s
///   more system time of some 140 s CPU).
///
/// Call it first thing in `main`, before any thread starts; elsewhere than glibc it does nothing.
/// (Not manifold's, but a foreign call: every `unsafe` of the crate is in this file.)
pub fn tune_allocator() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets an allocator parameter; it reads no memory of ours, and an
    // unknown or refused parameter is reported by its return value (ignored: the default stays).
    unsafe {
        libc::mallopt(libc::M_ARENA_MAX, 1);
        libc::mallopt(libc::M_MMAP_THRESHOLD, 1 << 20);
    }
}

/// Triangulates planar outlines (outer counter-clockwise, holes clockwise, as
/// [`Section::to_polygons`] gives them) with manifold's ear clipper. Returned indices point
/// into the outlines' points concatenated in order; triangles are counter-clockwise.
/// `epsilon` is the merge tolerance (negative: manifold's automatic value).
pub fn triangulate(outlines: &[Vec<[f64; 2]>], epsilon: f64) -> Result<Vec<[usize; 3]>> {
    if let Some(p) = outlines.iter().flatten().find(|p| !finite3(&p[..])) {
        return Err(ManifoldError::InvalidInput { op: "triangulate", reason: format!("point {p:?} is not finite") });
    }
    let total: usize = outlines.iter().map(|o| o.len()).sum();
    let polys = Polygons::new(outlines);
    // SAFETY: the triangulation is constructed into fresh memory, copied into a buffer of the
    // reported size, then freed.
    let flat = unsafe {
        let p = sys::manifold_alloc_triangulation();
        sys::manifold_destruct_triangulation(p);
        let t = sys::manifold_triangulate(p as *mut c_void, polys.0, epsilon);
        let n = sys::manifold_triangulation_num_tri(t);
        let mut flat = vec![0i32; 3 * n];
        sys::manifold_triangulation_tri_verts(flat.as_mut_ptr() as *mut c_void, t);
        sys::manifold_delete_triangulation(t);
        flat
    };
    let tris: Vec<[usize; 3]> = flat.chunks_exact(3).map(|t| [t[0] as usize, t[1] as usize, t[2] as usize]).collect();
    if tris.iter().flatten().any(|&i| i >= total) {
        return Err(ManifoldError::InvalidInput { op: "triangulate", reason: "triangulation indices out of range".into() });
    }
    Ok(tris)
}

/// An owned `ManifoldCrossSectionVec` holding copies of regions (freed on drop).
struct SectionVec(*mut sys::ManifoldCrossSectionVec);

impl SectionVec {
    fn new(sections: &[Section]) -> SectionVec {
        // SAFETY: constructs into fresh memory; push_back copies each region.
        unsafe {
            let v = sys::manifold_cross_section_empty_vec(mem_cross_section_vec());
            sys::manifold_cross_section_vec_reserve(v, sections.len());
            for s in sections {
                sys::manifold_cross_section_vec_push_back(v, s.ptr);
            }
            SectionVec(v)
        }
    }
}

impl Drop for SectionVec {
    fn drop(&mut self) {
        // SAFETY: we own the vector.
        unsafe { sys::manifold_delete_cross_section_vec(self.0) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::check::inspect;

    /// A unit cube [0,1]^3 like `mesh::tests::unit_cube` (that one is private to `mesh`).
    fn unit_cube() -> Mesh {
        let v = (0..8).map(|i| Point3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64)).collect();
        let t = vec![
            [0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
            [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5],
        ];
        Mesh::new(v, t)
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * b.abs().max(1.0)
    }

    #[test]
    fn a_cube_has_its_volume_area_and_bounds() {
        let c = Solid::cube([2.0, 3.0, 4.0], false).unwrap();
        assert!(close(c.volume(), 24.0, 1e-12));
        assert!(close(c.surface_area(), 52.0, 1e-12));
        assert_eq!((c.genus(), c.num_tri(), c.status()), (0, 12, Status::NoError));
        let b = c.bounds();
        assert_eq!((b.min, b.max), (Point3::origin(), Point3::new(2.0, 3.0, 4.0)));
        let centred = Solid::cube([2.0, 2.0, 2.0], true).unwrap().bounds();
        assert_eq!(centred.min, Point3::new(-1.0, -1.0, -1.0));
    }

    #[test]
    fn union_and_difference_of_overlapping_cubes_have_the_expected_volumes() {
        let a = Solid::cube([2.0, 2.0, 2.0], false).unwrap();
        let b = a.translate([1.0, 0.0, 0.0]).unwrap();
        assert!(close(a.union(&b).unwrap().volume(), 12.0, 1e-9));
        assert!(close(a.difference(&b).unwrap().volume(), 4.0, 1e-9));
        assert!(close(a.intersection(&b).unwrap().volume(), 4.0, 1e-9));
        let c = b.translate([1.0, 0.0, 0.0]).unwrap();
        let all = [a.clone(), b.clone(), c];
        assert!(close(Solid::union_all(&all).unwrap().volume(), 16.0, 1e-9));
        assert!(close(Solid::difference_all(&all).unwrap().volume(), 4.0, 1e-9));
        assert!(Solid::intersection_all(&all).unwrap().is_empty() || Solid::intersection_all(&all).unwrap().volume() < 1e-9);
    }

    #[test]
    fn a_block_with_a_through_hole_has_genus_one() {
        let block = Solid::cube([10.0, 10.0, 4.0], true).unwrap();
        let rod = Solid::cylinder(10.0, 2.0, 2.0, 16, true).unwrap();
        let ring = block.difference(&rod).unwrap();
        assert_eq!(ring.genus(), 1);
        let report = inspect(&ring.to_mesh());
        assert!(report.printable(), "{report:?}");
        assert_eq!(report.genus, 1);
        let hole_area = 0.5 * 16.0 * 2.0 * 2.0 * (std::f64::consts::TAU / 16.0).sin();
        assert!(close(ring.volume(), 400.0 - hole_area * 4.0, 1e-9));
    }

    #[test]
    fn a_mesh_round_trips_and_a_triangle_soup_is_welded() {
        let s = Solid::from_mesh(&unit_cube()).unwrap();
        assert!(close(s.volume(), 1.0, 1e-12));
        // The same cube as an unindexed soup (every corner repeated per triangle).
        let cube = unit_cube();
        let mut soup = Mesh::default();
        for t in 0..cube.triangles.len() {
            let n = soup.vertices.len() as u32;
            soup.vertices.extend_from_slice(&cube.corners(t));
            soup.triangles.push([n, n + 1, n + 2]);
        }
        let s = Solid::from_mesh(&soup).unwrap();
        assert_eq!((s.num_vert(), s.genus()), (8, 0));
        let back = s.to_mesh();
        assert!(inspect(&back).printable());
        assert!(close(back.volume(), 1.0, 1e-12));
    }

    #[test]
    fn an_open_mesh_is_rejected_with_a_status_error() {
        let mut m = unit_cube();
        m.triangles.pop();
        let err = Solid::from_mesh(&m).unwrap_err();
        assert_eq!(err, ManifoldError::Status { op: "from_mesh", status: Status::NotManifold });
        assert!(err.to_string().contains("from_mesh"));
        let mut m = unit_cube();
        m.triangles[0][0] = 99;
        assert!(matches!(Solid::from_mesh(&m), Err(ManifoldError::InvalidInput { op: "from_mesh", .. })));
        assert!(matches!(Solid::cube([1.0, 0.0, 1.0], false), Err(ManifoldError::InvalidInput { .. })));
    }

    #[test]
    fn level_set_of_a_sphere_sdf_approximates_the_ball() {
        let r = 5.0;
        let bounds = Aabb { min: Point3::new(-6.0, -6.0, -6.0), max: Point3::new(6.0, 6.0, 6.0) };
        let s = Solid::level_set(|p| r - (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt(), bounds, 0.5, 0.0).unwrap();
        let exact = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        assert!((s.volume() - exact).abs() / exact < 0.02, "volume {} vs {}", s.volume(), exact);
        assert_eq!(s.genus(), 0);
        assert!((s.bounds().max.x - r).abs() < 0.1);
        let panicking = Solid::level_set(|p| if p[0] > 1.0 { panic!("boom") } else { 1.0 }, bounds, 1.0, 0.0);
        assert_eq!(panicking.unwrap_err(), ManifoldError::SdfPanicked);
    }

    #[test]
    fn hull_transform_and_plane_split_behave() {
        let a = Solid::cube([1.0, 1.0, 1.0], false).unwrap();
        let b = a.translate([3.0, 0.0, 0.0]).unwrap();
        let h = Solid::hull_all(&[a.clone(), b]).unwrap();
        assert!(close(h.volume(), 4.0, 1e-9));
        let m = Matrix4::new(0.0, -1.0, 0.0, 5.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        let t = a.transform(&m).unwrap().bounds();
        assert_eq!((t.min, t.max), (Point3::new(4.0, 0.0, 0.0), Point3::new(5.0, 1.0, 2.0)));
        let mirrored = a.scale([-1.0, 1.0, 1.0]).unwrap();
        assert!(close(mirrored.volume(), 1.0, 1e-12));
        let (top, bottom) = h.split_by_plane([0.0, 0.0, 1.0], 0.25).unwrap();
        assert!(close(top.volume(), 3.0, 1e-9) && close(bottom.volume(), 1.0, 1e-9));
        assert!(close(h.trim_by_plane([1.0, 0.0, 0.0], 2.0).unwrap().volume(), 2.0, 1e-9));
        let two = a.union(&a.translate([5.0, 0.0, 0.0]).unwrap()).unwrap();
        assert_eq!(two.decompose().len(), 2);
    }

    #[test]
    fn a_cone_with_zero_bottom_radius_points_down() {
        let c = Solid::cylinder(3.0, 0.0, 2.0, 12, false).unwrap();
        let b = c.bounds();
        assert!(close(b.min.z, 0.0, 1e-12) && close(b.max.z, 3.0, 1e-12));
        let area = 0.5 * 12.0 * 4.0 * (std::f64::consts::TAU / 12.0).sin();
        assert!(close(c.volume(), area * 3.0 / 3.0, 1e-9));
        assert!(c.split_by_plane([0.0, 0.0, 1.0], 2.9).unwrap().0.volume() > c.split_by_plane([0.0, 0.0, -1.0], -0.1).unwrap().0.volume());
    }

    #[test]
    fn a_polygon_with_a_hole_triangulates_to_its_area() {
        let outl = vec![
            vec![[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]],
            vec![[1.0, 1.0], [1.0, 3.0], [3.0, 3.0], [3.0, 1.0]],
        ];
        let pts: Vec<[f64; 2]> = outl.iter().flatten().copied().collect();
        let tris = triangulate(&outl, -1.0).unwrap();
        assert_eq!(tris.len(), 8);
        let area: f64 = tris
            .iter()
            .map(|t| {
                let (a, b, c) = (pts[t[0]], pts[t[1]], pts[t[2]]);
                0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
            })
            .sum();
        assert!(close(area, 12.0, 1e-12));
    }

    #[test]
    fn sections_combine_extrude_and_revolve() {
        let sq = Section::square([4.0, 4.0], true).unwrap();
        let hole = Section::circle(1.0, 4).unwrap();
        let ring = sq.difference(&hole);
        assert!(close(ring.area(), 16.0 - 2.0, 1e-9));
        let prism = ring.extrude(2.0, 1, 0.0, [1.0, 1.0]).unwrap();
        assert!(close(prism.volume(), 28.0, 1e-9));
        assert_eq!(prism.genus(), 1);
        // Even-odd: the inner square is a hole.
        let outl = vec![
            vec![[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]],
            vec![[1.0, 1.0], [3.0, 1.0], [3.0, 3.0], [1.0, 3.0]],
        ];
        assert!(close(Section::from_polygons(&outl, FillRule::EvenOdd).unwrap().area(), 12.0, 1e-9));
        let moved = sq.translate([10.0, 0.0]).unwrap();
        let (lo, hi) = moved.bounds().unwrap();
        assert_eq!((lo, hi), ([8.0, -2.0], [12.0, 2.0]));
        let tube = Section::square([1.0, 2.0], false).unwrap().translate([2.0, 0.0]).unwrap().revolve(4, 360.0).unwrap();
        // Square ring with 4 segments: outer square of circumradius 3, inner circumradius 2.
        assert!(close(tube.volume(), 2.0 * 2.0 * (9.0 - 4.0), 1e-9));
        let hull = Section::batch(&[sq.clone(), moved], BoolOp::Union).hull();
        assert!(close(hull.area(), 14.0 * 4.0, 1e-9));
        assert!(matches!(Section::empty().extrude(1.0, 1, 0.0, [1.0, 1.0]), Err(ManifoldError::InvalidInput { .. })));
    }
}
