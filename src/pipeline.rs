//! The connect pipeline: job -> scene -> holders -> rod -> assembly -> mesh -> report.
//!
//! [`connect`] runs every stage, stages all output in a temporary folder beside the target and
//! renames it into place only when everything succeeded, so a failure never leaves a
//! half-written result (and an existing folder is replaced only with `force`).

use crate::assembly::{self, AssemblySide, AssemblySpec, RodEnd};
use crate::detect::area::AttachmentArea;
use crate::freeform::{self, FreeFormOptions, ShellCandidate};
use crate::holders::optimize::{self, HolderDesign, Load, OptimizeError};
use crate::holders::{table, HolderKind};
use crate::job::{ConvexHullSetting, Job, Role, UncoverableSpec};
use crate::mesh::{check, io, Mesh};
use crate::render::{self, Engine};
use crate::report::{self, CandidateEntry, ObjectEntry, Report};
use crate::rod::{self, Rod};
use crate::scene::{self, perpendicular_pair, PlacedObject, Scene, Shape};
use nalgebra::{Matrix4, Point3, Vector3};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Why `connect` failed. Each message names the job or file and the problem.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// The scene could not be built (bad mesh, intersecting objects).
    #[error(transparent)]
    Scene(#[from] scene::SceneError),
    /// No holder type can carry the load on one side.
    #[error("{job}: object '{object}': no holder can carry the load:\n  {reasons}")]
    NoHolder {
        /// Job name.
        job: String,
        /// Object name.
        object: String,
        /// One line per holder type tried.
        reasons: String,
    },
    /// Free-form shell design failed.
    #[error("{job}: object '{object}': {source}")]
    FreeForm {
        /// Job name.
        job: String,
        /// Object name.
        object: String,
        /// Cause.
        source: freeform::FreeFormError,
    },
    /// Thickening a shell failed.
    #[error("{job}: object '{object}': cannot thicken the shell: {detail}")]
    Solid {
        /// Job name.
        job: String,
        /// Object name.
        object: String,
        /// Cause.
        detail: String,
    },
    /// The output folder exists.
    #[error("{0}: output folder already exists; pass --force to replace it")]
    OutputExists(PathBuf),
    /// Writing output failed.
    #[error("{path}: cannot write output: {detail}")]
    Output {
        /// File or folder.
        path: PathBuf,
        /// Cause.
        detail: String,
    },
    /// Rendering a candidate failed.
    #[error("{path}: render failed: {detail}")]
    Render {
        /// Assembly file.
        path: PathBuf,
        /// Cause.
        detail: String,
    },
    /// The job combines sides in a way not supported.
    #[error("{job}: {detail}")]
    Unsupported {
        /// Job name.
        job: String,
        /// What and why.
        detail: String,
    },
}

/// How `connect` runs.
#[derive(Clone, Debug)]
pub struct ConnectOptions {
    /// Output folder.
    pub out_dir: PathBuf,
    /// Replace an existing output folder.
    pub force: bool,
    /// Engine for the final meshes; `None` writes only .scad sources and the report.
    pub engine: Option<Engine>,
    /// Write preview pictures, the gallery and index.html.
    pub previews: bool,
    /// Show progress on stderr.
    pub progress: bool,
}

/// What `connect` produced.
#[derive(Clone, Debug)]
pub struct ConnectOutcome {
    /// The report as written.
    pub report: Report,
    /// The output folder.
    pub out_dir: PathBuf,
    /// Per candidate (report order): the printed solids that are not holder-library modules
    /// (free-form shells, printed objects), world mm, for pictures.
    pub parts: Vec<Vec<Mesh>>,
}

/// One side's design option.
#[derive(Clone, Debug)]
enum SideOption {
    /// `area`: the id of the attachment area it grips (`shape` or a detected shape's id).
    Mechanical { design: HolderDesign, pose: Matrix4<f64>, area: String },
    /// A free-form shell: `solid` takes the rod; `extra_parts` are the other parts of a split
    /// shell (printed separately, snapped on), each with the direction it comes off.
    Shell { shell: Box<ShellCandidate>, solid: Mesh, removal: Vector3<f64>, extra_parts: Vec<freeform::split::ShellPart> },
    Printed { mesh: Mesh },
}

impl SideOption {
    fn volume(&self) -> f64 {
        match self {
            SideOption::Mechanical { design, .. } => design.volume_mm3,
            SideOption::Shell { solid, extra_parts, .. } => solid.volume() + extra_parts.iter().map(|p| p.mesh.volume()).sum::<f64>(),
            SideOption::Printed { mesh } => mesh.volume(),
        }
    }
}

/// The holder frame (holder local -> world) and the fit dimensions by shape field, for a holder
/// of `kind` on `shape`, turned so its anchor faces `toward`.
pub fn holder_frame(kind: HolderKind, shape: &Shape, toward: &Point3<f64>) -> (Matrix4<f64>, Vec<(&'static str, f64)>) {
    let frame = |x: Vector3<f64>, y: Vector3<f64>, z: Vector3<f64>, o: Point3<f64>| {
        let mut m = Matrix4::identity();
        for k in 0..3 {
            m[(k, 0)] = x[k];
            m[(k, 1)] = y[k];
            m[(k, 2)] = z[k];
            m[(k, 3)] = o[k];
        }
        m
    };
    let perp = |axis: &Vector3<f64>, o: &Point3<f64>| -> Vector3<f64> {
        let d = toward - o;
        let p = d - axis * d.dot(axis);
        if p.norm() > 1e-6 {
            p.normalize()
        } else {
            perpendicular_pair(axis).0
        }
    };
    match shape {
        Shape::Cylinder { point, axis, diameter } => {
            let o = point + axis * (toward - point).dot(axis);
            let x = perp(axis, &o);
            (frame(x, axis.cross(&x), *axis, o), vec![("diameter", *diameter)])
        }
        Shape::RectPrism { point, axis, width_dir, width, height } => {
            let o = point + axis * (toward - point).dot(axis);
            let hdir = axis.cross(width_dir);
            let want = perp(axis, &o);
            // Candidate "out" directions and the half extent along them / across them.
            let options = [
                (hdir, *height, *width),
                (-hdir, *height, *width),
                (*width_dir, *width, *height),
                (-width_dir, *width, *height),
            ];
            let (out, along_out, across) = options
                .into_iter()
                .max_by(|a, b| a.0.dot(&want).total_cmp(&b.0.dot(&want)))
                .expect("four options");
            match kind {
                HolderKind::ToggleClamp => {
                    // Board frame: x = bar axis (edge), y = out, z = x cross y; the edge face at y = 0.
                    let z = axis.cross(&out);
                    let oo = o + out * (along_out / 2.0);
                    (frame(*axis, out, z, oo), vec![("thickness", across)])
                }
                _ => {
                    // Bar frame: z = axis, y = out, x = y cross z; box_w along x, box_h along y.
                    let x = out.cross(axis);
                    (frame(x, out, *axis, o), vec![("width", across), ("height", along_out)])
                }
            }
        }
        Shape::BoxEdge { point, edge, outward, up, thickness } => {
            let o = point + edge * (toward - point).dot(edge);
            (frame(*edge, *outward, *up, o), vec![("thickness", *thickness)])
        }
        Shape::Plane { point, normal } => {
            let o = toward - normal * (toward - point).dot(normal);
            let (u, v) = perpendicular_pair(normal);
            (frame(u, v, *normal, o), vec![])
        }
    }
}

/// The lever arm (mm) of the held weight about the holder's rotation axis: the pipe/bar axis
/// (local z) for pipe and box clamps, the board edge (local x) for the toggle clamp, and the
/// peeling axes in the surface (perpendicular to local z) for the suction cup.
pub fn lever_arm_mm(kind: HolderKind, pose: &Matrix4<f64>, com: &Point3<f64>, gravity: &Vector3<f64>) -> f64 {
    let o = Point3::new(pose[(0, 3)], pose[(1, 3)], pose[(2, 3)]);
    let col = |j: usize| Vector3::new(pose[(0, j)], pose[(1, j)], pose[(2, j)]);
    let moment = (com - o).cross(gravity); // per unit weight, mm
    match kind {
        HolderKind::SnapPipeClamp | HolderKind::CamPipeClamp | HolderKind::StrapPipeClamp | HolderKind::SnapBoxClamp => {
            moment.dot(&col(2)).abs()
        }
        HolderKind::ToggleClamp => moment.dot(&col(0)).abs(),
        HolderKind::SuctionCup => {
            let n = col(2);
            (moment - n * moment.dot(&n)).norm()
        }
    }
}

/// Holder kinds to try on an attachment area: the one the object names, or every kind that fits
/// the area's shape.
fn kinds_for(o: &PlacedObject, area: &AttachmentArea) -> Vec<HolderKind> {
    o.allowed_kinds().into_iter().filter(|&k| crate::holders::applies_to(k, area.shape.type_name())).collect()
}

/// Optimises every applicable mechanical holder for `o`, whose anchor must face `toward`.
fn mechanical_options(
    job: &Job,
    scene: &Scene,
    o: &PlacedObject,
    toward: &Point3<f64>,
    warnings: &mut Vec<String>,
) -> Result<Vec<SideOption>, PipelineError> {
    let mut out = Vec::new();
    let mut reasons = Vec::new();
    // Every applicable holder on every attachment area; an area too small for a holder is a
    // skipped option with the numbers.
    let jobs: Vec<(&AttachmentArea, HolderKind)> = o.areas.iter().flat_map(|a| kinds_for(o, a).into_iter().map(move |k| (a, k))).collect();
    let results: Vec<(HolderKind, &AttachmentArea, Result<(HolderDesign, Matrix4<f64>), String>)> = {
        use rayon::prelude::*;
        jobs.into_par_iter()
            .map(|(area, kind)| {
                let plan = match area.plan(kind, toward) {
                    Ok(p) => p,
                    Err(why) => return (kind, area, Err(why)),
                };
                let shape = &area.shape;
                let (pose, dims) = holder_frame(kind, shape, &plan.aim);
                let spec = table::spec(kind);
                let fit: Vec<f64> = spec
                    .fit
                    .iter()
                    .map(|f| dims.iter().find(|(n, _)| *n == crate::holders::shape_field_str(f.from)).map(|d| d.1).unwrap_or(f64::NAN))
                    .collect();
                let lever = lever_arm_mm(kind, &pose, &scene.held.center_of_mass, &scene.gravity);
                let load = Load { mass_kg: scene.held.mass_kg, safety_factor: job.file.safety_factor, lever_mm: lever };
                let r = optimize::optimise_capped(kind, &fit, &load, job.file.output.seed, &plan.caps)
                    .map(|d| {
                        // Slide a holder shorter than its area towards the other side (along the
                        // axis only: the lever arm does not change).
                        let pose = holder_frame(kind, shape, &area.settle(&d, toward)).0;
                        (d, pose)
                    })
                    .map_err(|e: OptimizeError| e.to_string());
                (kind, area, r)
            })
            .collect()
    };
    let several = o.areas.len() > 1;
    for (kind, area, r) in results {
        let on = if several { format!(" on area {}", area.id) } else { String::new() };
        match r {
            Ok((design, pose)) => {
                for w in &design.warnings {
                    warnings.push(format!("object '{}'{on}: {w}", o.name));
                }
                out.push(SideOption::Mechanical { design, pose, area: area.id.clone() });
            }
            Err(e) => reasons.push(format!("{}{on}: {e}", kind.name())),
        }
    }
    if out.is_empty() {
        return Err(PipelineError::NoHolder { job: job.display_name(), object: o.name.clone(), reasons: reasons.join("\n  ") });
    }
    for r in reasons {
        warnings.push(format!("object '{}': skipped {r}", o.name));
    }
    out.sort_by(|a, b| a.volume().total_cmp(&b.volume()));
    Ok(out)
}

/// The free-form options of an object (world frame, mm).
fn freeform_options(job: &Job, scene: &Scene, o: &PlacedObject) -> FreeFormOptions {
    let s = job.file.units.to_mm();
    let mesh_tris = o.mesh.as_ref().map(|m| m.triangles.len()).unwrap_or(0);
    FreeFormOptions {
        free_directions: o.section.free_directions.iter().map(|d| Vector3::from(*d).normalize()).collect(),
        free_motions: o.section.free_motions.clone(),
        uncoverable: o
            .section
            .uncoverable
            .iter()
            .map(|u| match u {
                UncoverableSpec::Normal { normal, within_deg } => {
                    freeform::Uncoverable::Normal { normal: Vector3::from(*normal).normalize(), within_deg: *within_deg }
                }
                UncoverableSpec::Box { r#box } => freeform::Uncoverable::Box {
                    min: Point3::from(Vector3::from(r#box.min) * s),
                    max: Point3::from(Vector3::from(r#box.max) * s),
                },
                UncoverableSpec::Triangles { triangles } => {
                    freeform::Uncoverable::Triangles(triangles.iter().copied().filter(|&t| t < mesh_tris).collect())
                }
            })
            .collect(),
        convex_hull: match &o.section.convex_hull {
            ConvexHullSetting::Bool(true) => freeform::HullMode::Always,
            ConvexHullSetting::Bool(false) => freeform::HullMode::Never,
            ConvexHullSetting::Word(_) => freeform::HullMode::Auto,
        },
        gravity: scene.gravity,
        threshold: o.section.holdability_threshold.unwrap_or(0.1),
        generated: job.file.output.generated,
        candidates: job.file.output.candidates,
        seed: job.file.output.seed,
    }
}

/// Grows and thickens the free-form shells of `o`.
fn shell_options(job: &Job, scene: &Scene, o: &PlacedObject, toward: &Point3<f64>, warnings: &mut Vec<String>) -> Result<Vec<SideOption>, PipelineError> {
    let mesh = o.mesh.as_ref().expect("free-form objects have meshes");
    let opts = freeform_options(job, scene, o);
    let shells = freeform::design_shells(mesh, &opts)
        .map_err(|source| PipelineError::FreeForm { job: job.display_name(), object: o.name.clone(), source })?;
    let sopts = freeform::thicken::ShellSolidOptions::for_object(mesh, o.section.shell_thickness_mm, o.section.clearance_mm);
    use rayon::prelude::*;
    let solids: Vec<Result<Mesh, String>> = shells
        .par_iter()
        .map(|s| freeform::thicken::solidify_candidate(mesh, s, &sopts).map_err(|e| e.to_string()))
        .collect();
    // With nothing free the shell wraps the object and cannot be put on: split it (user planes,
    // else symmetry / principal planes) into parts that each come off, joined by snap-fits.
    let nothing_free = opts.free_directions.is_empty() && opts.free_motions.is_empty();
    let s_mm = job.file.units.to_mm();
    let planes: Vec<freeform::split::SplitPlane> = if o.section.split_planes.is_empty() {
        freeform::split::default_split_planes(mesh)
    } else {
        o.section
            .split_planes
            .iter()
            .map(|p| freeform::split::SplitPlane { point: Point3::from(Vector3::from(p.point) * s_mm), normal: Vector3::from(p.normal) })
            .collect()
    };
    let split_opts = freeform::split::SplitOptions { clearance_mm: o.section.clearance_mm, ..Default::default() };
    let parts: Vec<Result<Vec<freeform::split::ShellPart>, String>> = solids
        .par_iter()
        .map(|solid| {
            let solid = solid.as_ref().map_err(|e| e.clone())?;
            if nothing_free {
                freeform::split::split_solid(mesh, solid, &planes, &split_opts).map_err(|e| format!("cannot split it: {e}"))
            } else {
                Ok(vec![freeform::split::ShellPart { mesh: solid.clone(), removal: Vector3::zeros() }])
            }
        })
        .collect();
    // Every part is checked against the real object: no overlap (clearance kept) and the
    // object slides out along each free direction (a split part: comes off along its removal
    // direction). Failing candidates are dropped, with a note.
    let free: Vec<Vector3<f64>> = opts.free_directions.clone();
    let verdicts: Vec<Result<(), String>> = parts
        .par_iter()
        .map(|ps| {
            let ps = ps.as_ref().map_err(|e| e.clone())?;
            for p in ps {
                let dirs: Vec<Vector3<f64>> = if nothing_free { vec![-p.removal] } else { free.clone() };
                verify_shell_solid(mesh, &p.mesh, &dirs, o.section.clearance_mm)?;
            }
            Ok(())
        })
        .collect();
    let mut out = Vec::new();
    let mut first_failure = None;
    for (i, ((shell, ps), verdict)) in shells.into_iter().zip(parts).zip(verdicts).enumerate() {
        match (ps, verdict) {
            (Ok(mut ps), Ok(())) => {
                // The part nearest the other side takes the rod.
                let near = ps
                    .iter()
                    .enumerate()
                    .min_by(|a, b| {
                        let d = |m: &Mesh| (m.volume_centroid() - toward).norm();
                        d(&a.1.mesh).total_cmp(&d(&b.1.mesh))
                    })
                    .map(|(k, _)| k)
                    .unwrap_or(0);
                let main = ps.remove(near);
                out.push(SideOption::Shell { shell: Box::new(shell), solid: main.mesh, removal: main.removal, extra_parts: ps });
            }
            (Err(why), _) | (Ok(_), Err(why)) => {
                warnings.push(format!("object '{}': shell candidate {} dropped: {why}", o.name, i + 1));
                first_failure.get_or_insert(why);
            }
        }
    }
    if out.is_empty() {
        return Err(PipelineError::Solid {
            job: job.display_name(),
            object: o.name.clone(),
            detail: format!("no thickened shell passed verification ({})", first_failure.unwrap_or_default()),
        });
    }
    Ok(out)
}

/// Checks a thickened shell against its object (world mm): the bodies do not overlap and keep
/// the clearance, and the object slides out along every free direction without touching it.
pub fn verify_shell_solid(object: &Mesh, solid: &Mesh, free_directions: &[Vector3<f64>], clearance_mm: f64) -> Result<(), String> {
    let rep = freeform::verify::clearance_report(object, solid);
    if !rep.ok(clearance_mm) {
        return Err(format!(
            "it overlaps the object or comes closer than the clearance (surfaces intersect: {}, solid vertices inside: {}, object vertices inside: {}, smallest gap {:.3} mm)",
            rep.surfaces_intersect, rep.solid_vertices_inside_object, rep.object_vertices_inside_solid, rep.min_vertex_gap_mm
        ));
    }
    for d in free_directions {
        let dist = freeform::verify::escape_distance(object, solid, d);
        if !freeform::verify::slides_out(object, solid, d, dist) {
            return Err(format!("the object cannot slide out along [{:.3}, {:.3}, {:.3}]", d.x, d.y, d.z));
        }
    }
    Ok(())
}

/// Design options of one side, given where the other side is.
fn side_options(
    job: &Job,
    scene: &Scene,
    o: &PlacedObject,
    toward: &Point3<f64>,
    warnings: &mut Vec<String>,
) -> Result<Vec<SideOption>, PipelineError> {
    if o.section.printed {
        return Ok(vec![SideOption::Printed { mesh: o.mesh.clone().expect("printed objects have meshes") }]);
    }
    if o.is_free_form() {
        return shell_options(job, scene, o, toward, warnings);
    }
    mechanical_options(job, scene, o, toward, warnings)
}

/// Chooses up to `n` (held, base) pairs: every mechanical combination by total volume, shells
/// paired with mechanical options in turn, printed objects with several rod attachments.
fn combine(held: &[SideOption], base: &[SideOption], n: usize) -> Vec<(usize, usize, usize)> {
    let is_multi = |s: &[SideOption]| s.iter().any(|o| matches!(o, SideOption::Shell { .. }));
    let mut out = Vec::new();
    if is_multi(held) || is_multi(base) {
        let k = held.len().max(base.len());
        for i in 0..k.min(n) {
            out.push((i % held.len(), i % base.len(), 0));
        }
    } else {
        let mut pairs: Vec<(usize, usize)> = (0..held.len()).flat_map(|a| (0..base.len()).map(move |b| (a, b))).collect();
        pairs.sort_by(|x, y| (held[x.0].volume() + base[x.1].volume()).total_cmp(&(held[y.0].volume() + base[y.1].volume())));
        let printed = held.iter().chain(base).any(|o| matches!(o, SideOption::Printed { .. }));
        // With a printed side, repeat pairs with further rod attachment variants.
        let variants = if printed { n.div_ceil(pairs.len().max(1)) } else { 1 };
        for v in 0..variants {
            for &(a, b) in &pairs {
                if out.len() < n {
                    out.push((a, b, v));
                }
            }
        }
    }
    out
}

/// Smallest clear distance (mm) between two holders' rod pads along the rod.
const MIN_ROD_GAP_MM: f64 = 2.0;

/// The extent (mm) of a holder module along its local z axis (the pipe / bar axis), from the
/// module itself rendered by the embedded engine. `work` is a scratch folder holding `lib/`.
fn holder_extent_along_z(work: &Path, design: &HolderDesign) -> Result<f64, String> {
    let args = design.arguments().iter().map(|(n, v)| format!("{n} = {}", assembly::num(*v))).collect::<Vec<_>>().join(", ");
    let src = format!("use <lib/holders/{0}.scad>\n{0}({args});\n", design.kind.name());
    let ev = render::lang::evaluate_source(&src, &work.join("extent.scad"), &[]).map_err(|e| e.to_string())?;
    let mesh = render::geometry::build(&ev.csg).map_err(|e| e.to_string())?;
    Ok(mesh.bbox().size().z)
}

/// The anchor of a mechanical holder in world coordinates, evaluated from the .scad library
/// (the source of truth) by the embedded evaluator.
fn anchor_world(lib: &Path, design: &HolderDesign, pose: &Matrix4<f64>) -> Result<(Point3<f64>, Vector3<f64>), String> {
    let file = lib.join("holders").join(format!("{}.scad", design.kind.name()));
    let args = design.arguments().iter().map(|(n, v)| format!("{n} = {}", assembly::num(*v))).collect::<Vec<_>>().join(", ");
    let expr = format!("{}_anchor({args})", design.kind.name());
    let v = render::lang::eval_expression(&file, &expr).map_err(|e| e.to_string())?;
    let (p, d) = match &v {
        render::lang::Value::Vector(items) if items.len() == 2 => (items[0].as_vec3(), items[1].as_vec3()),
        _ => (None, None),
    };
    let (Some(p), Some(d)) = (p, d) else {
        return Err(format!("{expr} returned {} instead of [pos, dir]", v.to_echo_string()));
    };
    let p = pose.transform_point(&Point3::from(p));
    let d = pose.transform_vector(&Vector3::from(d)).normalize();
    Ok((p, d))
}

/// True when the rod of radius `r` ending in a ball of that radius centred at `a` (standing off
/// the solid) and running to `b` keeps `gap` from every obstacle: the ball (26 points) and rings
/// of 16 points every half radius along the rod (up to one radius short of `b`, which sits on
/// the other holder), against the obstacles' surfaces.
fn rod_end_clear(trees: &[freeform::bvh::TriangleBvh], a: &Point3<f64>, b: &Point3<f64>, r: f64, gap: f64) -> bool {
    let Some(axis) = (a - b).try_normalize(1e-12) else {
        return false;
    };
    let u = if axis.x.abs() < 0.9 { Vector3::x().cross(&axis).normalize() } else { Vector3::y().cross(&axis).normalize() };
    let v = axis.cross(&u);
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

/// Outward unit normal of `mesh` at each vertex (area-weighted over the triangles using it).
fn vertex_normals(mesh: &Mesh) -> Vec<Vector3<f64>> {
    let mut n = vec![Vector3::zeros(); mesh.vertices.len()];
    for t in 0..mesh.triangles.len() {
        let [a, b, c] = mesh.corners(t);
        let w = (b - a).cross(&(c - a));
        for &i in &mesh.triangles[t] {
            n[i as usize] += w;
        }
    }
    n.into_iter().map(|x| x.try_normalize(1e-12).unwrap_or_else(Vector3::zeros)).collect()
}

/// Attachment points on a solid for a rod of about radius `r` towards `other`, with the
/// solid's outward normal there: the shortest rods whose centre line stays clear of the
/// objects and whose end ball (see [`RodEnd::Surface`], sunk `embed` mm) and body keep `gap`
/// from them, at least `spacing` apart, best first. Falls back to the nearest point when no
/// point passes (the final checks then report the overlap).
#[allow(clippy::too_many_arguments)]
fn solid_attachments(
    solid: &Mesh,
    other: &Point3<f64>,
    obstacles: &[&Mesh],
    spacing: f64,
    count: usize,
    r: f64,
    embed: f64,
    gap: f64,
) -> Vec<(Point3<f64>, Vector3<f64>)> {
    let normals = vertex_normals(solid);
    let mut cands: Vec<(f64, usize)> = (0..solid.vertices.len())
        .filter(|&i| normals[i].dot(&(other - solid.vertices[i])) > 0.0)
        .map(|i| ((solid.vertices[i] - other).norm(), i))
        .collect();
    if cands.is_empty() {
        cands = (0..solid.vertices.len()).map(|i| ((solid.vertices[i] - other).norm(), i)).collect();
    }
    cands.sort_by(|a, b| a.0.total_cmp(&b.0));
    let trees: Vec<freeform::bvh::TriangleBvh> = obstacles.iter().map(|m| freeform::bvh::TriangleBvh::new(m)).collect();
    let mut chosen: Vec<(Point3<f64>, Vector3<f64>)> = Vec::new();
    for &(_, i) in cands.iter().take(4000) {
        if chosen.len() >= count {
            break;
        }
        let (p, n) = (solid.vertices[i], normals[i]);
        if chosen.iter().any(|c| (c.0 - p).norm() < spacing) {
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

/// Runs the whole pipeline for `job` and writes the result folder.
pub fn connect(job: &Job, opts: &ConnectOptions) -> Result<ConnectOutcome, PipelineError> {
    let out = &opts.out_dir;
    if out.exists() && !opts.force {
        return Err(PipelineError::OutputExists(out.clone()));
    }
    let progress = crate::progress::Progress::new(opts.progress);
    let mut timings = serde_json::Map::new();
    let mut warnings = Vec::new();
    let mut clock = Instant::now();
    let mut lap = |name: &str, timings: &mut serde_json::Map<String, serde_json::Value>| {
        let ms = clock.elapsed().as_secs_f64() * 1000.0;
        timings.insert(name.into(), json!((ms * 10.0).round() / 10.0));
        clock = Instant::now();
    };

    progress.stage("placing objects");
    let scene = scene::build_scene(job)?;
    warnings.extend(scene.warnings.iter().cloned());
    lap("scene", &mut timings);

    // Each side's anchor faces the other side's reference point.
    progress.stage("designing holders");
    let held_toward = scene.base.reference_point();
    let base_toward = scene.held.reference_point();
    // The cheap mechanical side first, so an infeasible load fails before shells are grown.
    let (held_opts, base_opts) = if scene.held.is_free_form() && !scene.base.is_free_form() {
        let base_opts = side_options(job, &scene, &scene.base, &base_toward, &mut warnings)?;
        (side_options(job, &scene, &scene.held, &held_toward, &mut warnings)?, base_opts)
    } else {
        let held_opts = side_options(job, &scene, &scene.held, &held_toward, &mut warnings)?;
        (held_opts, side_options(job, &scene, &scene.base, &base_toward, &mut warnings)?)
    };
    lap("holders", &mut timings);

    let n = job.file.output.candidates;
    let picks = combine(&held_opts, &base_opts, n);
    if picks.len() < n {
        warnings.push(format!(
            "{} candidate(s) asked, {} distinct design(s) exist for this pair of objects",
            n,
            picks.len()
        ));
    }

    // Stage everything in a sibling temp folder; rename at the end.
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent).map_err(|e| PipelineError::Output { path: parent.clone(), detail: e.to_string() })?;
    let stage_dir = tempfile::Builder::new()
        .prefix(".autoconnect-")
        .tempdir_in(&parent)
        .map_err(|e| PipelineError::Output { path: parent.clone(), detail: e.to_string() })?;
    let root = stage_dir.path().to_path_buf();
    let lib = root.join("lib");
    write_library(&lib)?;

    progress.stage("writing assemblies");
    let rod_count = job.file.rod.count.unwrap_or(1);
    let min_r = job.file.rod.min_radius.map(|r| r * job.file.units.to_mm()).unwrap_or(0.0);
    let obstacles: Vec<Mesh> = [&scene.held, &scene.base].iter().map(|o| o.solid_mesh(400.0)).collect();
    let obstacle_refs: Vec<&Mesh> = obstacles.iter().collect();
    let mut built = Vec::new();
    let mut parts: Vec<Vec<Mesh>> = Vec::new();
    for (ci, &(a, b, variant)) in picks.iter().enumerate() {
        let id = format!("c{:02}", ci + 1);
        let dir = root.join(&id);
        std::fs::create_dir_all(&dir).map_err(|e| PipelineError::Output { path: dir.clone(), detail: e.to_string() })?;
        let mut owned = [held_opts[a].clone(), base_opts[b].clone()];
        let objects = [&scene.held, &scene.base];
        // Mechanical anchors first.
        let mut anchors: [Option<(Point3<f64>, Vector3<f64>)>; 2] = [None, None];
        let anchor_of = |o: &SideOption| -> Result<Option<(Point3<f64>, Vector3<f64>)>, PipelineError> {
            match o {
                SideOption::Mechanical { design, pose, .. } => Ok(Some(
                    anchor_world(&lib, design, pose).map_err(|detail| PipelineError::Render { path: lib.join("holders"), detail })?,
                )),
                _ => Ok(None),
            }
        };
        for i in 0..2 {
            anchors[i] = anchor_of(&owned[i])?;
        }
        // Two mechanical holders whose rod pads would run into each other (objects closer
        // than the holders are deep): slide the base holder along its own axis until the two
        // sit side by side, so each keeps its strap slot / clamp free.
        if let (Some((pa, da)), Some((pb, db))) = (anchors[0], anchors[1]) {
            if (pb - pa).dot(&da) < MIN_ROD_GAP_MM || (pa - pb).dot(&db) < MIN_ROD_GAP_MM {
                if let (SideOption::Mechanical { design: d0, .. }, SideOption::Mechanical { design: d1, pose: p1, area: a1 }) = (&owned[0], &owned[1]) {
                    let axis = p1.fixed_view::<3, 1>(0, 2).into_owned();
                    if axis.norm() > 0.5 {
                        let axis = axis.normalize();
                        let ext = |d: &HolderDesign| holder_extent_along_z(&root, d).unwrap_or(40.0);
                        let shift = 0.5 * (ext(d0) + ext(d1)) + MIN_ROD_GAP_MM;
                        // Put the base holder above the held one (against gravity), or along +axis.
                        let up = -scene.gravity.dot(&axis);
                        let sign = if up < -1e-9 { -1.0 } else { 1.0 };
                        // A detected area is finite: the moved holder must stay on it (else the
                        // other way, else it stays and the report says so).
                        let area = objects[1].areas.iter().find(|a| a.id == *a1);
                        let on_area = |m: &Matrix4<f64>| area.is_none_or(|a| a.holds_at(d1, &Point3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)])));
                        let options = [sign, -sign].map(|sg| Matrix4::new_translation(&(axis * (sg * shift))) * p1);
                        let moved = options.iter().find(|m| on_area(m)).copied();
                        let note = match moved {
                            Some(_) => format!(
                                "{id}: the holders on '{}' and '{}' would overlap; the {} on '{}' was moved {:.1} mm along its axis",
                                objects[0].name,
                                objects[1].name,
                                d1.kind.name(),
                                objects[1].name,
                                shift
                            ),
                            None => format!(
                                "{id}: the holders on '{}' and '{}' may overlap: moving the {} on '{}' {:.1} mm along its axis would take it off area {a1}",
                                objects[0].name,
                                objects[1].name,
                                d1.kind.name(),
                                objects[1].name,
                                shift
                            ),
                        };
                        let moved = moved.unwrap_or(*p1);
                        owned[1] = SideOption::Mechanical { design: d1.clone(), pose: moved, area: a1.clone() };
                        anchors[1] = anchor_of(&owned[1])?;
                        warnings.push(note);
                    }
                }
            }
        }
        let sides = [&owned[0], &owned[1]];
        if rod_count > 1 && sides.iter().all(|s| matches!(s, SideOption::Mechanical { .. })) {
            return Err(PipelineError::Unsupported {
                job: job.display_name(),
                detail: "rod.count > 1 needs a free-form or printed side (a mechanical holder has one anchor)".into(),
            });
        }
        // Rod ends on solid sides: shortest clear rods towards the other side.
        let rod_embed = 1.5;
        let mut ends: Vec<[Point3<f64>; 2]> = Vec::new();
        let mut solid_points: [Vec<(Point3<f64>, Vector3<f64>)>; 2] = [vec![], vec![]];
        let mut rod_r_est = [0.0f64; 2];
        for i in 0..2 {
            let solid = match sides[i] {
                SideOption::Shell { solid, .. } => solid,
                SideOption::Printed { mesh } => mesh,
                SideOption::Mechanical { .. } => continue,
            };
            let other = match anchors[1 - i] {
                Some((p, _)) => p,
                None => objects[1 - i].reference_point(),
            };
            let wanted = rod_count * (variant + 1);
            // The rod's radius as sized below, estimated from the lever to the other end.
            let r_est = rod::required_radius_mm(
                job.file.safety_factor,
                (scene.held.center_of_mass - other).norm(),
                scene.held.mass_kg,
                job.file.material.sigma_max_mpa,
            )
            .max(min_r);
            let gap = objects.iter().map(|o| o.section.clearance_mm).fold(0.0, f64::max);
            // A printed object is the solid the rod is fused to, not an obstacle.
            let printed = matches!(sides[i], SideOption::Printed { .. });
            let keep_clear: Vec<&Mesh> =
                obstacle_refs.iter().enumerate().filter(|(k, _)| !(printed && *k == i)).map(|(_, m)| *m).collect();
            let pts = solid_attachments(solid, &other, &keep_clear, 8.0, wanted, r_est, rod_embed, gap);
            rod_r_est[i] = r_est;
            let skip = (variant * rod_count).min(pts.len().saturating_sub(rod_count));
            solid_points[i] = pts.into_iter().skip(skip).take(rod_count).collect();
        }
        // Per rod: its two ends (a ball centre on a solid side) and, on solid sides, the surface
        // point and normal the ball stands on.
        let mut surface: Vec<[Option<(Point3<f64>, Vector3<f64>)>; 2]> = Vec::new();
        for k in 0..rod_count {
            let mut e = [Point3::origin(); 2];
            let mut on = [None, None];
            for i in 0..2 {
                e[i] = match anchors[i] {
                    Some((p, d)) => p - d * rod_embed,
                    None => {
                        let pts = &solid_points[i];
                        let (p, n) = pts[k.min(pts.len() - 1)];
                        on[i] = Some((p, n));
                        p + n * (rod_r_est[i] - rod_embed)
                    }
                };
            }
            ends.push(e);
            surface.push(on);
        }
        // Rod sizing: moment of the held weight about the base end.
        let rods: Vec<Rod> = ends
            .iter()
            .map(|e| {
                // |l|: from the rod's base end to the held centre of mass (conservative: the
                // full distance, whatever the direction of gravity).
                let lever = (scene.held.center_of_mass - e[1]).norm();
                let req = rod::required_radius_mm(job.file.safety_factor, lever, scene.held.mass_kg, job.file.material.sigma_max_mpa);
                Rod::between(e[0], e[1], req, min_r)
            })
            .collect();
        let rod_r = rods.iter().map(|r| r.radius_mm).fold(0.0, f64::max);
        let rod_req = rods.iter().map(|r| r.required_radius_mm).fold(0.0, f64::max);
        // The assembly stands each end ball off its surface by the final `rod_r - rod_embed`.
        let ends: Vec<[Point3<f64>; 2]> = ends
            .iter()
            .zip(&surface)
            .map(|(e, on)| {
                let mut e = *e;
                for i in 0..2 {
                    if let Some((p, n)) = on[i] {
                        e[i] = p + n * (rod_r - rod_embed);
                    }
                }
                e
            })
            .collect();
        let rods: Vec<Rod> = rods.iter().zip(&ends).map(|(r, e)| Rod::between(e[0], e[1], r.required_radius_mm, r.radius_mm)).collect();
        // Assembly sides.
        let mut asides = Vec::new();
        let mut holder_entries = Vec::new();
        let mut files = serde_json::Map::new();
        let mut solids_here = Vec::new();
        for i in 0..2 {
            let who = ["held", "base"][i];
            match sides[i] {
                SideOption::Mechanical { design, pose, area } => {
                    asides.push(AssemblySide::Mechanical { design: design.clone(), pose: *pose, object: objects[i].name.clone() });
                    holder_entries.push(mechanical_entry(&objects[i].name, design, area));
                }
                SideOption::Shell { shell, solid, removal, extra_parts } => {
                    // Further parts of a split shell: printed separately and snapped on.
                    let mut part_files = Vec::new();
                    let mut removals = Vec::new();
                    for (k, part) in extra_parts.iter().enumerate() {
                        for ext in ["stl", "3mf"] {
                            let name = format!("shell_{who}_part{}.{ext}", k + 2);
                            io::save(&part.mesh, &dir.join(&name), true)
                                .map_err(|e| PipelineError::Output { path: dir.join(&name), detail: e.to_string() })?;
                            part_files.push(json!(format!("{id}/{name}")));
                        }
                        removals.push(json!([part.removal.x, part.removal.y, part.removal.z]));
                    }
                    if !part_files.is_empty() {
                        files.insert(format!("shell_parts_{who}"), json!(part_files));
                    }
                    let module = format!("shell_{who}");
                    let file = format!("{module}.scad");
                    let text = assembly::solid_scad(&module, solid, &format!("Free-form shell holding '{}'", objects[i].name));
                    write(&dir.join(&file), text.as_bytes())?;
                    let target_file = format!("target_{who}.obj");
                    write(&dir.join(&target_file), &io::obj_bytes(&shell.target_mesh, "free-form target mesh, world frame"))?;
                    files.insert(format!("shell_{who}"), json!(format!("{id}/{file}")));
                    files.insert(format!("target_mesh_{who}"), json!(format!("{id}/{target_file}")));
                    asides.push(AssemblySide::Solid { file, module, rod_end: ends[0][i], object: objects[i].name.clone() });
                    solids_here.push(solid.clone());
                    holder_entries.push(json!({
                        "object": objects[i].name,
                        "type": "free_form",
                        "target": format!("{:?}", shell.target).to_lowercase(),
                        "target_mesh": format!("{id}/{target_file}"),
                        "triangles": shell.triangles,
                        "holdability": shell.holdability,
                        "free_motions": shell.free_motions,
                        "seed_triangle": shell.seed_triangle,
                        "weights": shell.weights,
                        "parts": 1 + extra_parts.len(),
                        "part_files": part_files,
                        "part_removal_directions": removals,
                        "removal_direction": if extra_parts.is_empty() { serde_json::Value::Null } else { json!([removal.x, removal.y, removal.z]) },
                        "volume_mm3": solid.volume(),
                        "thickness_mm": objects[i].section.shell_thickness_mm,
                        "clearance_mm": objects[i].section.clearance_mm,
                    }));
                }
                SideOption::Printed { mesh } => {
                    let module = format!("printed_{who}");
                    let file = format!("{module}.scad");
                    let text = assembly::solid_scad(&module, mesh, &format!("Printed object '{}' fused to the rod", objects[i].name));
                    write(&dir.join(&file), text.as_bytes())?;
                    asides.push(AssemblySide::Solid { file, module, rod_end: ends[0][i], object: objects[i].name.clone() });
                    solids_here.push(mesh.clone());
                    holder_entries.push(json!({
                        "object": objects[i].name,
                        "type": "printed",
                        "volume_mm3": mesh.volume(),
                    }));
                }
            }
        }
        let rod_ends = ends
            .iter()
            .zip(&surface)
            .map(|(e, on)| {
                let end = |i: usize| match (anchors[i].is_some(), on[i]) {
                    (true, _) => RodEnd::Anchor(i),
                    (false, Some((point, normal))) => RodEnd::Surface { point, normal },
                    (false, None) => RodEnd::Point(e[i]),
                };
                (end(0), end(1))
            })
            .collect();
        let spec = AssemblySpec {
            id: id.clone(),
            job: job.display_name(),
            seed: job.file.output.seed,
            sides: [asides.remove(0), asides.remove(0)],
            rod_ends,
            rod_radius_mm: rod_r,
            rod_required_mm: rod_req,
            rod_embed_mm: rod_embed,
            fragments: job.file.output.fragments,
            library: "../lib".into(),
        };
        let scad = assembly::assembly_scad(&spec).map_err(|e| PipelineError::Output { path: dir.join("assembly.scad"), detail: format!("{e:?}") })?;
        write(&dir.join("assembly.scad"), scad.as_bytes())?;
        write(&dir.join("assembly.json"), assembly::parameter_set_json(&spec).as_bytes())?;
        files.insert("assembly".into(), json!(format!("{id}/assembly.scad")));
        files.insert("parameters".into(), json!(format!("{id}/assembly.json")));
        let parts_volume: f64 = sides.iter().map(|s| s.volume()).sum::<f64>()
            + rods.iter().map(|r| std::f64::consts::PI * r.radius_mm * r.radius_mm * r.length_mm).sum::<f64>();
        let grip_margin = sides
            .iter()
            .filter_map(|s| match s {
                SideOption::Mechanical { design, .. } => Some(
                    (design.grip_force_n / design.required_force_n).min(if design.required_torque_nm > 1e-12 {
                        design.grip_torque_nm / design.required_torque_nm
                    } else {
                        f64::INFINITY
                    }),
                ),
                _ => None,
            })
            .reduce(f64::min);
        let holdability = sides
            .iter()
            .filter_map(|s| match s {
                SideOption::Shell { shell, .. } => Some(shell.holdability),
                _ => None,
            })
            .reduce(f64::min);
        parts.push(solids_here);
        built.push((
            dir,
            CandidateEntry {
                id,
                files,
                holders: holder_entries,
                rod: rods[0].clone(),
                rods,
                volume_mm3: parts_volume,
                volume_measured: false,
                mass_g: 0.0,
                grip_margin,
                holdability,
                mesh_check: None,
            },
        ));
    }
    lap("assembly", &mut timings);

    if let Some(engine) = opts.engine {
        progress.stage("rendering print-ready meshes");
        let results: Vec<Result<(Mesh, check::MeshReport), PipelineError>> = {
            use rayon::prelude::*;
            built
                .par_iter()
                .map(|(dir, _)| {
                    let path = dir.join("assembly.scad");
                    let mesh = render::render_file(&path, &[], engine)
                        .map_err(|e| PipelineError::Render { path: path.clone(), detail: e.to_string() })?;
                    let rep = check::inspect(&mesh);
                    Ok((mesh, rep))
                })
                .collect()
        };
        // The fused connector (shell, rod ball and rod, the other holder) against every object
        // a shell holds: still clear of it, and it still comes out along its free directions.
        let shell_objects: Vec<(String, Vec<Vector3<f64>>, f64, &Mesh)> = [&scene.held, &scene.base]
            .iter()
            .filter_map(|o| {
                let m = o.mesh.as_ref()?;
                Some((o.name.clone(), freeform_options(job, &scene, o).free_directions, o.section.clearance_mm, m))
            })
            .collect();
        let connector_checks: Vec<Vec<(String, Result<(), String>)>> = {
            use rayon::prelude::*;
            built
                .par_iter()
                .zip(&results)
                .map(|((_, entry), res)| {
                    let Ok((mesh, _)) = res else { return Vec::new() };
                    entry
                        .holders
                        .iter()
                        .filter(|h| h["type"] == "free_form")
                        .filter_map(|h| {
                            let (name, dirs, clearance, object) = shell_objects.iter().find(|s| h["object"] == s.0.as_str())?;
                            // A split shell's free parts come off on their own ways; the fused part
                            // is checked for clearance only.
                            let split = h["parts"].as_u64().unwrap_or(1) > 1;
                            let dirs: &[Vector3<f64>] = if split { &[] } else { dirs };
                            Some((name.clone(), verify_shell_solid(object, mesh, dirs, *clearance)))
                        })
                        .collect()
                })
                .collect()
        };
        for ((_, entry), checks) in built.iter().zip(&connector_checks) {
            for (name, r) in checks {
                if let Err(why) = r {
                    warnings.push(format!("candidate {}: the fused connector fails against '{name}': {why}", entry.id));
                }
            }
        }
        for (((dir, entry), res), checks) in built.iter_mut().zip(results).zip(connector_checks) {
            let (mesh, rep) = res?;
            let clear = checks.iter().all(|(_, r)| r.is_ok());
            for (name, ext) in [("connector.stl", "stl"), ("connector.3mf", "3mf")] {
                io::save(&mesh, &dir.join(name), true).map_err(|e| PipelineError::Output { path: dir.join(name), detail: e.to_string() })?;
                entry.files.insert(ext.into(), json!(format!("{}/{name}", entry.id)));
            }
            entry.volume_mm3 = rep.volume;
            entry.volume_measured = true;
            entry.mesh_check = Some(json!({
                "watertight": rep.watertight(),
                "printable": rep.printable(),
                "genus": rep.genus,
                "components": rep.components,
                "triangles": rep.triangles,
                "clear_of_shell_objects": clear,
            }));
        }
        lap("render", &mut timings);
    }
    for (_, e) in &mut built {
        e.mass_g = e.volume_mm3 / 1000.0 * job.file.material.density_g_cm3;
    }

    let mut report = Report {
        schema: report::SCHEMA,
        tool: format!("autoconnect {}", env!("CARGO_PKG_VERSION")),
        units: Default::default(),
        job: job.display_name(),
        seed: job.file.output.seed,
        safety_factor: job.file.safety_factor,
        gravity: scene.gravity.into(),
        sigma_max_mpa: job.file.material.sigma_max_mpa,
        timings_ms: timings,
        warnings,
        objects: [&scene.held, &scene.base].iter().map(|o| object_entry(o)).collect(),
        candidates: built.iter().map(|(_, e)| e.clone()).collect(),
    };

    if opts.previews {
        progress.stage("drawing previews");
        let t = Instant::now();
        crate::pictures::write_previews(&root, &scene, &report, job, &parts).map_err(|detail| PipelineError::Output { path: root.clone(), detail })?;
        report.timings_ms.insert("preview".into(), json!((t.elapsed().as_secs_f64() * 10000.0).round() / 10.0));
    }
    let text = serde_json::to_string_pretty(&report).expect("report serialises") + "\n";
    write(&root.join("report.json"), text.as_bytes())?;

    // Move into place.
    let staged = stage_dir.keep();
    if out.exists() {
        let trash = parent.join(format!(".autoconnect-old-{}", std::process::id()));
        std::fs::rename(out, &trash).map_err(|e| PipelineError::Output { path: out.clone(), detail: e.to_string() })?;
        std::fs::rename(&staged, out).map_err(|e| PipelineError::Output { path: out.clone(), detail: e.to_string() })?;
        let _ = std::fs::remove_dir_all(&trash);
    } else {
        std::fs::rename(&staged, out).map_err(|e| PipelineError::Output { path: out.clone(), detail: e.to_string() })?;
    }
    progress.done();
    Ok(ConnectOutcome { report, out_dir: out.clone(), parts })
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), PipelineError> {
    crate::fsout::write_atomic(path, bytes, true).map_err(|e| PipelineError::Output { path: path.to_path_buf(), detail: e.to_string() })
}

/// Writes the .scad holder library (holders + rod) into `dir`.
pub fn write_library(dir: &Path) -> Result<(), PipelineError> {
    for (rel, src) in table::library_files() {
        write(&dir.join(rel), src.as_bytes())?;
    }
    Ok(())
}

fn mechanical_entry(object: &str, d: &HolderDesign, area: &str) -> serde_json::Value {
    let params: serde_json::Map<String, serde_json::Value> = d.params.iter().map(|(n, v)| (n.clone(), json!(v))).collect();
    let fit: serde_json::Map<String, serde_json::Value> = d.fit.iter().map(|(n, v)| (n.clone(), json!(v))).collect();
    json!({
        "object": object,
        "type": d.kind.name(),
        "area": area,
        "fit": fit,
        "params": params,
        "volume_mm3": d.volume_mm3,
        "grip_force_n": d.grip_force_n,
        "required_force_n": d.required_force_n,
        "grip_torque_nm": d.grip_torque_nm,
        "required_torque_nm": d.required_torque_nm,
        "clamped": d.clamped,
        "warnings": d.warnings,
    })
}

fn object_entry(o: &PlacedObject) -> ObjectEntry {
    ObjectEntry {
        name: o.name.clone(),
        role: if o.role == Role::Held { "held".into() } else { "base".into() },
        kind: if o.section.printed {
            "printed".into()
        } else if o.is_free_form() {
            "free_form".into()
        } else {
            "structured".into()
        },
        shape: o.shape.as_ref().map(|s| s.type_name().to_string()),
        mass_kg: (o.role == Role::Held).then_some(o.mass_kg),
        center_of_mass: o.center_of_mass.coords.into(),
        bbox_mm: o.mesh.as_ref().map(|m| {
            let b = m.bbox();
            [b.min.coords.into(), b.max.coords.into()]
        }),
        detected_shapes: o.detection.as_ref().map(|d| crate::detect::describe::entries(d, &o.allowed_kinds())).unwrap_or_default(),
    }
}
