//! Objects placed in the world frame (mm): poses, meshes, standard shapes, mass properties.
//!
//! [`build_scene`] turns a validated [`Job`] into two [`PlacedObject`]s: meshes loaded, checked,
//! scaled to mm and posed (rotate XYZ like OpenSCAD, then translate); shapes normalised into
//! orthonormal frames; the centre of mass resolved; every option converted to mm and typed
//! ([`Settings`], [`HolderChoice`], [`ShellSettings`]). It refuses objects that intersect.
//!
//! An object's *attachment areas* ([`PlacedObject::areas`]) are where a mechanical holder may
//! grip it: its labelled shape, or the standard shapes found on its mesh ([`crate::detect`])
//! when the job says `shape = "detect"`, or says nothing (`holder = "auto"`, a mesh, no shape,
//! not printed). When detection finds nothing a holder fits, an explicit `"detect"` is an error
//! naming what came closest; the implicit case falls back to a free-form shell with a warning
//! ([`Scene::warnings`]).
//!
//! The raw job stops here: every later stage takes the [`Scene`] (all mm, validated) as its
//! one input.

use crate::freeform::{split::SplitPlane, FreeFormOptions, HullMode, Uncoverable};
use crate::holders::HolderKind;
use crate::detect::area::AttachmentArea;
use crate::detect::{self, DetectOptions, Detection};
use crate::job::{ConvexHullSetting, DetectSpec, Job, ObjectSection, Role, ShapeRequest, ShapeSpec, UncoverableSpec};
use crate::geom::perpendicular_pair;
use crate::mesh::{check, io, Mesh};
use nalgebra::{Matrix4, Point3, Rotation3, Vector3};
use std::path::PathBuf;

/// Why a scene could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// A mesh failed to load.
    #[error("object '{object}': {source}")]
    Mesh {
        /// Object name.
        object: String,
        /// The loader's error (names the file).
        source: io::MeshError,
    },
    /// A mesh loaded but is not a closed surface.
    #[error("object '{object}': {path}: {problem}; repair the mesh (e.g. close holes in MeshLab) or label a shape instead")]
    BadTopology {
        /// Object name.
        object: String,
        /// Mesh file.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// `shape = "detect"` found nothing a holder fits (or could not run).
    #[error("object '{object}': {path}: shape = \"detect\": {detail}")]
    Detect {
        /// Object name.
        object: String,
        /// Mesh file.
        path: PathBuf,
        /// What was found, what came closest and what to change.
        detail: NoAreaFound,
    },
    /// The two objects overlap.
    #[error("{job}: objects '{a}' and '{b}' intersect (by about {depth_mm:.1} mm); move them apart with translate")]
    Intersecting {
        /// Job name.
        job: String,
        /// First object.
        a: String,
        /// Second object.
        b: String,
        /// Estimated penetration depth.
        depth_mm: f64,
    },
}

/// A labelled attachment shape in world mm with an orthonormal frame.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// Round pipe: axis through `point` along unit `axis`.
    Cylinder {
        /// Point on the axis.
        point: Point3<f64>,
        /// Unit axis.
        axis: Vector3<f64>,
        /// Diameter (mm).
        diameter: f64,
    },
    /// Rectangular bar.
    RectPrism {
        /// Centre of the cross-section.
        point: Point3<f64>,
        /// Unit axis.
        axis: Vector3<f64>,
        /// Unit width direction (orthogonal to axis).
        width_dir: Vector3<f64>,
        /// Size along `width_dir` (mm).
        width: f64,
        /// Size along `axis x width_dir` (mm).
        height: f64,
    },
    /// Board edge.
    BoxEdge {
        /// Point on the edge, mid-thickness.
        point: Point3<f64>,
        /// Unit edge direction.
        edge: Vector3<f64>,
        /// Unit direction out of the board (orthogonal to edge).
        outward: Vector3<f64>,
        /// Unit board normal (edge x outward, sign kept as given).
        up: Vector3<f64>,
        /// Thickness (mm).
        thickness: f64,
    },
    /// Flat surface.
    Plane {
        /// Point on it.
        point: Point3<f64>,
        /// Unit outward normal.
        normal: Vector3<f64>,
    },
}

impl Shape {
    /// The job-file type name.
    pub fn type_name(&self) -> &'static str {
        match self {
            Shape::Cylinder { .. } => "cylinder",
            Shape::RectPrism { .. } => "rect_prism",
            Shape::BoxEdge { .. } => "box_edge",
            Shape::Plane { .. } => "plane",
        }
    }

    /// The reference point of the shape.
    pub fn point(&self) -> Point3<f64> {
        match self {
            Shape::Cylinder { point, .. }
            | Shape::RectPrism { point, .. }
            | Shape::BoxEdge { point, .. }
            | Shape::Plane { point, .. } => *point,
        }
    }

    /// Signed distance from `p` to the shape's solid (negative inside). Cylinders and prisms are
    /// infinitely long, an edge is a half-infinite slab, a plane bounds a half-space behind it.
    pub fn signed_distance(&self, p: &Point3<f64>) -> f64 {
        match self {
            Shape::Cylinder { point, axis, diameter } => {
                let d = p - point;
                (d - axis * d.dot(axis)).norm() - diameter / 2.0
            }
            Shape::RectPrism { point, axis, width_dir, width, height } => {
                let d = p - point;
                let hdir = axis.cross(width_dir);
                box2_sd(d.dot(width_dir), d.dot(&hdir), width / 2.0, height / 2.0)
            }
            Shape::BoxEdge { point, outward, up, thickness, .. } => {
                let d = p - point;
                // Slab |up.d| <= t/2, extending towards -outward.
                let across = d.dot(up).abs() - thickness / 2.0;
                let along = d.dot(outward);
                if along <= 0.0 {
                    across
                } else if across <= 0.0 {
                    along
                } else {
                    (along * along + across * across).sqrt()
                }
            }
            Shape::Plane { point, normal } => (p - point).dot(normal),
        }
    }

    /// A finite mesh standing for the shape (for previews, intersection tests and fused
    /// objects): `extent_mm` long along an axis, or square for a plane/edge.
    pub fn proxy_mesh(&self, extent_mm: f64, fragments: u32) -> Mesh {
        let n = fragments.max(8) as usize;
        match self {
            Shape::Cylinder { point, axis, diameter } => {
                let (u, v) = perpendicular_pair(axis);
                prism_mesh(point, axis, extent_mm, &(0..n)
                    .map(|i| {
                        let a = std::f64::consts::TAU * i as f64 / n as f64;
                        u * (diameter / 2.0 * a.cos()) + v * (diameter / 2.0 * a.sin())
                    })
                    .collect::<Vec<_>>())
            }
            Shape::RectPrism { point, axis, width_dir, width, height } => {
                let h = axis.cross(width_dir);
                let (a, b) = (width_dir * (width / 2.0), h * (height / 2.0));
                prism_mesh(point, axis, extent_mm, &[-a - b, a - b, a + b, -a + b])
            }
            Shape::BoxEdge { point, edge, outward, up, thickness } => {
                let centre = point - outward * (extent_mm / 2.0);
                let (a, b) = (outward * (extent_mm / 2.0), up * (thickness / 2.0));
                let mut m = prism_mesh(&centre, edge, extent_mm, &[-a - b, a - b, a + b, -a + b]);
                if edge.dot(&outward.cross(up)) < 0.0 {
                    m.flip();
                }
                m
            }
            Shape::Plane { point, normal } => {
                let (u, v) = perpendicular_pair(normal);
                let t = (extent_mm * 0.02).max(1.0);
                let centre = point - normal * (t / 2.0);
                let (a, b) = (u * (extent_mm / 2.0), v * (extent_mm / 2.0));
                prism_mesh(&centre, normal, t, &[-a - b, a - b, a + b, -a + b])
            }
        }
    }
}

fn box2_sd(x: f64, y: f64, hx: f64, hy: f64) -> f64 {
    let (dx, dy) = (x.abs() - hx, y.abs() - hy);
    let outside = (dx.max(0.0).powi(2) + dy.max(0.0).powi(2)).sqrt();
    outside + dx.max(dy).min(0.0)
}

/// A closed prism: the CCW (seen from +axis) outline `ring` swept along `axis` by `length`,
/// centred on `centre`.
fn prism_mesh(centre: &Point3<f64>, axis: &Vector3<f64>, length: f64, ring: &[Vector3<f64>]) -> Mesh {
    let n = ring.len() as u32;
    let a = axis.normalize() * (length / 2.0);
    let mut m = Mesh::default();
    for r in ring {
        m.vertices.push(centre + r - a);
    }
    for r in ring {
        m.vertices.push(centre + r + a);
    }
    let (bot_c, top_c) = (2 * n, 2 * n + 1);
    m.vertices.push(centre - a);
    m.vertices.push(centre + a);
    for i in 0..n {
        let j = (i + 1) % n;
        m.triangles.push([i, j, n + j]);
        m.triangles.push([i, n + j, n + i]);
        m.triangles.push([bot_c, j, i]);
        m.triangles.push([top_c, n + i, n + j]);
    }
    // Orientation depends on the ring's handedness about the axis: make the volume positive.
    if m.volume() < 0.0 {
        m.flip();
    }
    m
}

/// One object in the world frame, mm.
#[derive(Clone, Debug)]
pub struct PlacedObject {
    /// Name from the job.
    pub name: String,
    /// Held or base.
    pub role: Role,
    /// The posed mesh in mm, if any.
    pub mesh: Option<Mesh>,
    /// Mesh file, if any.
    pub mesh_path: Option<PathBuf>,
    /// The labelled shape in mm, if any (detected shapes are in `areas` only).
    pub shape: Option<Shape>,
    /// Where a mechanical holder may grip: the labelled shape, or the detected shapes a holder
    /// fits (largest first); empty for free-form and printed objects.
    pub areas: Vec<AttachmentArea>,
    /// What detection found on the mesh, when it ran.
    pub detection: Option<Detection>,
    /// Mass in kg (held only).
    pub mass_kg: f64,
    /// World centre of mass (mm).
    pub center_of_mass: Point3<f64>,
    /// How the job asks for it to be held.
    pub holder: HolderChoice,
    /// The object is itself printed and fused to the rod.
    pub printed: bool,
    /// Free-form shell settings (used when the object gets a shell), world mm.
    pub shell: ShellSettings,
    /// The pose applied to the mesh (mesh units -> world mm).
    pub pose: Matrix4<f64>,
}

/// The job's `holder = ...`, typed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HolderChoice {
    /// `"auto"`: every holder that fits the shape, or a shell without a shape.
    Auto,
    /// `"free_form"`: a shell grown on the mesh.
    FreeForm,
    /// One named mechanical holder type.
    Mechanical(HolderKind),
}

impl HolderChoice {
    /// Parses a validated job's `holder` value.
    fn from_job(name: &str) -> HolderChoice {
        match name {
            "free_form" => HolderChoice::FreeForm,
            other => HolderKind::from_name(other).map_or(HolderChoice::Auto, HolderChoice::Mechanical),
        }
    }
}

/// An object's free-form settings in the world frame, mm.
#[derive(Clone, Debug)]
pub struct ShellSettings {
    /// The options of shell growth (free directions normalised, regions in mm).
    pub options: FreeFormOptions,
    /// The user's planes to split a shell along when nothing is free (mm; empty: automatic).
    pub split_planes: Vec<SplitPlane>,
    /// Wall thickness of the shell (mm).
    pub thickness_mm: f64,
    /// Gap between shell and object (mm).
    pub clearance_mm: f64,
}

impl ShellSettings {
    /// True when the user left no motion free (a shell must then be split to be put on).
    pub fn nothing_free(&self) -> bool {
        self.options.free_directions.is_empty() && self.options.free_motions.is_empty()
    }
}

/// Job-wide settings, typed and in mm, kg, MPa.
#[derive(Clone, Debug)]
pub struct Settings {
    /// The job's name for messages and the report.
    pub job_name: String,
    /// Safety factor s.
    pub safety_factor: f64,
    /// Rod material's allowable stress (MPa).
    pub sigma_max_mpa: f64,
    /// Print material density (g/cm^3) for mass estimates.
    pub density_g_cm3: f64,
    /// Designs to show (n).
    pub candidates: usize,
    /// Designs generated before choosing (m).
    pub generated: usize,
    /// Seed of every random choice.
    pub seed: u64,
    /// `$fn` of round parts in the assemblies.
    pub fragments: u32,
    /// Number of rods.
    pub rod_count: usize,
    /// Smallest rod radius the user asks for (mm, 0 when none).
    pub rod_min_radius_mm: f64,
}

impl Settings {
    fn from_job(job: &Job) -> Settings {
        let f = &job.file;
        Settings {
            job_name: job.display_name(),
            safety_factor: f.safety_factor,
            sigma_max_mpa: f.material.sigma_max_mpa,
            density_g_cm3: f.material.density_g_cm3,
            candidates: f.output.candidates,
            generated: f.output.generated,
            seed: f.output.seed,
            fragments: f.output.fragments,
            rod_count: f.rod.count.unwrap_or(1),
            rod_min_radius_mm: f.rod.min_radius.map_or(0.0, |r| r * f.units.to_mm()),
        }
    }
}

impl PlacedObject {
    /// The geometry standing for the object: its mesh, else a proxy of its shape.
    pub fn solid_mesh(&self, extent_mm: f64) -> Mesh {
        match (&self.mesh, &self.shape) {
            (Some(m), _) => m.clone(),
            (None, Some(s)) => s.proxy_mesh(extent_mm, 48),
            (None, None) => Mesh::default(),
        }
    }

    /// A representative point (centre of mass for the held object, else the shape point or
    /// mesh centroid).
    pub fn reference_point(&self) -> Point3<f64> {
        if self.role == Role::Held {
            return self.center_of_mass;
        }
        match (&self.shape, &self.mesh) {
            (Some(s), _) => s.point(),
            (None, Some(m)) => m.volume_centroid(),
            _ => Point3::origin(),
        }
    }

    /// True when the object gets a free-form shell (`holder = "free_form"`, or `"auto"` with no
    /// attachment area: no shape, and detection found none).
    pub fn is_free_form(&self) -> bool {
        !self.printed && (self.holder == HolderChoice::FreeForm || (self.areas.is_empty() && self.holder == HolderChoice::Auto))
    }

    /// The holder kinds this object may use: the one its job names, else all.
    pub fn allowed_kinds(&self) -> Vec<HolderKind> {
        match self.holder {
            HolderChoice::Mechanical(k) => vec![k],
            _ => HolderKind::ALL.to_vec(),
        }
    }
}

/// Both objects of a job in the world frame.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The held object.
    pub held: PlacedObject,
    /// The base object.
    pub base: PlacedObject,
    /// Unit gravity direction.
    pub gravity: Vector3<f64>,
    /// Job-wide settings.
    pub settings: Settings,
    /// Notes for the report (a detection that fell back to a free-form shell, ...).
    pub warnings: Vec<String>,
}

/// OpenSCAD's `rotate([x, y, z])`: Rz * Ry * Rx, angles in degrees.
pub fn euler_xyz_deg(r: [f64; 3]) -> Matrix4<f64> {
    let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), r[0].to_radians());
    let ry = Rotation3::from_axis_angle(&Vector3::y_axis(), r[1].to_radians());
    let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), r[2].to_radians());
    (rz * ry * rx).to_homogeneous()
}

fn v3(a: [f64; 3], s: f64) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2]) * s
}

fn shape_to_world(spec: &ShapeSpec, s: f64) -> Shape {
    let unit = |a: &[f64; 3]| v3(*a, 1.0).normalize();
    match spec {
        ShapeSpec::Cylinder { point, axis, diameter } => {
            Shape::Cylinder { point: Point3::from(v3(*point, s)), axis: unit(axis), diameter: diameter * s }
        }
        ShapeSpec::RectPrism { point, axis, width_dir, width, height } => {
            let a = unit(axis);
            let w = unit(width_dir);
            let w = (w - a * w.dot(&a)).normalize();
            Shape::RectPrism { point: Point3::from(v3(*point, s)), axis: a, width_dir: w, width: width * s, height: height * s }
        }
        ShapeSpec::BoxEdge { point, edge, outward, up, thickness } => {
            let e = unit(edge);
            let o = unit(outward);
            let o = (o - e * o.dot(&e)).normalize();
            let u0 = unit(up);
            let u = e.cross(&o);
            let u = if u.dot(&u0) < 0.0 { -u } else { u };
            Shape::BoxEdge { point: Point3::from(v3(*point, s)), edge: e, outward: o, up: u, thickness: thickness * s }
        }
        ShapeSpec::Plane { point, normal } => Shape::Plane { point: Point3::from(v3(*point, s)), normal: unit(normal) },
    }
}

/// The free-form settings of `o` in world mm (`mesh_tris`: triangles of the posed mesh, for
/// triangle lists).
fn shell_settings(job: &Job, o: &ObjectSection, gravity: &Vector3<f64>, mesh_tris: usize) -> ShellSettings {
    let s = job.file.units.to_mm();
    let out = &job.file.output;
    let options = FreeFormOptions {
        free_directions: o.free_directions.iter().map(|d| Vector3::from(*d).normalize()).collect(),
        free_motions: o.free_motions.clone(),
        uncoverable: o
            .uncoverable
            .iter()
            .map(|u| match u {
                UncoverableSpec::Normal { normal, within_deg } => {
                    Uncoverable::Normal { normal: Vector3::from(*normal).normalize(), within_deg: *within_deg }
                }
                UncoverableSpec::Box { r#box } => {
                    Uncoverable::Box { min: Point3::from(Vector3::from(r#box.min) * s), max: Point3::from(Vector3::from(r#box.max) * s) }
                }
                UncoverableSpec::Triangles { triangles } => {
                    Uncoverable::Triangles(triangles.iter().copied().filter(|&t| t < mesh_tris).collect())
                }
            })
            .collect(),
        convex_hull: match &o.convex_hull {
            ConvexHullSetting::Bool(true) => HullMode::Always,
            ConvexHullSetting::Bool(false) => HullMode::Never,
            ConvexHullSetting::Word(_) => HullMode::Auto,
        },
        gravity: *gravity,
        threshold: o.holdability_threshold.unwrap_or(DEFAULT_HOLDABILITY_THRESHOLD),
        generated: out.generated,
        candidates: out.candidates,
        seed: out.seed,
        // Set from the thickening's grid step when the shells are grown (`freeform::solids`).
        solid_touch: None,
    };
    let split_planes = o
        .split_planes
        .iter()
        .map(|p| SplitPlane { point: Point3::from(Vector3::from(p.point) * s), normal: Vector3::from(p.normal) })
        .collect();
    ShellSettings { options, split_planes, thickness_mm: o.shell_thickness_mm, clearance_mm: o.clearance_mm }
}

/// The method's normalised holdability threshold when the job gives none.
pub const DEFAULT_HOLDABILITY_THRESHOLD: f64 = 0.1;

/// What detection to run for `o`: `(options, explicit)`; `None` when the object has a labelled
/// shape, is printed or free-form, or has no mesh.
fn detection_request(o: &ObjectSection) -> Option<(DetectSpec, bool)> {
    match &o.shape {
        Some(ShapeRequest::Detect(d)) => Some((d.clone(), true)),
        None if o.mesh.is_some() && !o.printed && o.holder == "auto" => Some((DetectSpec::default(), false)),
        _ => None,
    }
}

/// Runs detection on the posed mesh and keeps the shapes a holder fits: `(areas, detection,
/// why none)`; `why none` says what was found or came closest when no area is usable.
fn detect_areas(mesh: &Mesh, spec: &DetectSpec, kinds: &[HolderKind], seed: u64) -> (Vec<AttachmentArea>, Option<Detection>, Option<NoAreaFound>) {
    let opts = DetectOptions { tolerance_mm: spec.tolerance_mm, angle_deg: spec.angle_deg.unwrap_or(detect::DEFAULT_ANGLE_DEG), seed };
    let det = match detect::detect_shapes(mesh, &opts) {
        Ok(d) => d,
        Err(e) => return (Vec::new(), None, Some(NoAreaFound::DetectionFailed(e))),
    };
    let mut areas = Vec::new();
    let mut refusals = Vec::new();
    for d in &det.shapes {
        match AttachmentArea::detected(d) {
            Some(a) => {
                let (ok, why) = a.fitting(kinds);
                if ok.is_empty() {
                    refusals.extend(why.into_iter().map(AreaRefusal::NoHolderFits));
                } else {
                    areas.push(a);
                }
            }
            None => refusals.push(AreaRefusal::SurfaceInTheWay { shape: d.id.clone() }),
        }
    }
    let why = if !areas.is_empty() {
        None
    } else if det.shapes.is_empty() {
        Some(NoAreaFound::NothingFound { summary: det.nothing_found() })
    } else {
        Some(NoAreaFound::NoneFits { found: det.shapes.iter().map(detect::describe::label).collect(), refusals })
    };
    (areas, Some(det), why)
}

/// Why shape detection gave an object no attachment area.
#[derive(Debug)]
pub enum NoAreaFound {
    /// Detection could not run on the mesh.
    DetectionFailed(detect::DetectError),
    /// No standard shape was found.
    NothingFound {
        /// What detection looked for and what came closest ([`Detection::nothing_found`]).
        summary: String,
    },
    /// Shapes were found but no holder fits any of them.
    NoneFits {
        /// The shapes found, labelled.
        found: Vec<String>,
        /// Why each was refused.
        refusals: Vec<AreaRefusal>,
    },
}

/// Why one detected shape cannot carry a holder.
#[derive(Debug)]
pub enum AreaRefusal {
    /// A holder type does not fit the area.
    NoHolderFits(crate::detect::area::AreaError),
    /// The object's own surface blocks a holder all along the shape.
    SurfaceInTheWay {
        /// The shape's id.
        shape: String,
    },
}

impl std::fmt::Display for AreaRefusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AreaRefusal::NoHolderFits(e) => write!(f, "{e}"),
            AreaRefusal::SurfaceInTheWay { shape } => write!(f, "the object's own surface is in the way of a holder all along {shape}"),
        }
    }
}

impl std::fmt::Display for NoAreaFound {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NoAreaFound::DetectionFailed(e) => f.write_str(&crate::error::chain(e)),
            NoAreaFound::NothingFound { summary } => f.write_str(summary),
            NoAreaFound::NoneFits { found, refusals } => {
                let reasons: Vec<String> = refusals.iter().map(ToString::to_string).collect();
                write!(f, "found {} ({}), but no holder fits any: {}", found.len(), found.join(", "), reasons.join("; "))
            }
        }
    }
}

fn place(job: &Job, o: &ObjectSection, gravity: &Vector3<f64>, warnings: &mut Vec<String>) -> Result<PlacedObject, SceneError> {
    let s = job.file.units.to_mm();
    let pose = Matrix4::new_translation(&v3(o.translate, s)) * euler_xyz_deg(o.rotate_deg);
    let mesh = match &o.mesh {
        None => None,
        Some(path) => {
            let raw = io::load(path).map_err(|source| SceneError::Mesh { object: o.name.clone(), source })?;
            let report = check::inspect(&raw);
            if let Some(problem) = report.problems() {
                if !(o.role == Role::Base && o.shape.is_some()) || report.triangles == 0 {
                    return Err(SceneError::BadTopology { object: o.name.clone(), path: path.clone(), problem });
                }
            }
            let ms = o.mesh_to_mm(job.file.units);
            let m = raw.transformed(&(pose * Matrix4::new_scaling(ms)));
            Some(m)
        }
    };
    let shape = o.labelled_shape().map(|sp| shape_to_world(sp, s));
    let holder = HolderChoice::from_job(&o.holder);
    let mut areas: Vec<AttachmentArea> = shape.iter().cloned().map(AttachmentArea::labelled).collect();
    let mut detection = None;
    if let (Some((spec, explicit)), Some(m)) = (detection_request(o), &mesh) {
        let kinds = match holder {
            HolderChoice::Mechanical(k) => vec![k],
            _ => HolderKind::ALL.to_vec(),
        };
        let (found, det, why) = detect_areas(m, &spec, &kinds, job.file.output.seed);
        detection = det;
        areas = found;
        if let Some(why) = why {
            let path = o.mesh.clone().unwrap_or_default();
            if explicit {
                return Err(SceneError::Detect { object: o.name.clone(), path, detail: why });
            }
            warnings.push(format!(
                "object '{}': {}: no standard shape for a mechanical holder ({why}); it gets a free-form shell (write holder = \"free_form\" to skip detection, or shape = {{ ... }} to label the area)",
                o.name,
                path.display()
            ));
        }
    }
    let center_of_mass = match (o.center_of_mass, &mesh, &shape) {
        (Some(c), _, _) => Point3::from(v3(c, s)),
        (None, Some(m), _) => m.volume_centroid(),
        (None, None, Some(sh)) => sh.point(),
        _ => Point3::origin(),
    };
    let shell = shell_settings(job, o, gravity, mesh.as_ref().map_or(0, |m| m.triangles.len()));
    Ok(PlacedObject {
        name: o.name.clone(),
        role: o.role,
        mesh,
        mesh_path: o.mesh.clone(),
        shape,
        areas,
        detection,
        mass_kg: o.mass_kg.unwrap_or(0.0),
        center_of_mass,
        holder,
        printed: o.printed,
        shell,
        pose,
    })
}

/// Loads and places both objects and checks that they do not intersect.
pub fn build_scene(job: &Job) -> Result<Scene, SceneError> {
    let g = v3(job.file.gravity, 1.0).normalize();
    let mut warnings = Vec::new();
    let held = place(job, job.held(), &g, &mut warnings)?;
    let base = place(job, job.base(), &g, &mut warnings)?;
    let scene = Scene { held, base, gravity: g, settings: Settings::from_job(job), warnings };
    if let Some(depth) = penetration_depth(&scene.held, &scene.base) {
        return Err(SceneError::Intersecting {
            job: job.display_name(),
            a: scene.held.name.clone(),
            b: scene.base.name.clone(),
            depth_mm: depth,
        });
    }
    Ok(scene)
}

/// Tolerance below which touching objects are not called intersecting (mm).
const CONTACT_TOLERANCE_MM: f64 = 0.5;

/// How deep the two objects overlap (mm), or `None` when they are apart.
fn penetration_depth(a: &PlacedObject, b: &PlacedObject) -> Option<f64> {
    let mut worst: f64 = 0.0;
    // Shape vs the other's points: exact signed distances.
    for (x, y) in [(a, b), (b, a)] {
        if let Some(shape) = &x.shape {
            if x.mesh.is_none() || x.role == Role::Base {
                let size = y.solid_mesh(200.0).bbox().size().norm().max(10.0);
                let pts = y.solid_mesh(size * 2.0);
                let sample = sample_points(&pts, 4000);
                for p in &sample {
                    worst = worst.max(-shape.signed_distance(p));
                }
            }
        }
    }
    // Mesh vs mesh: points of one inside the other (winding number).
    if let (Some(ma), Some(mb)) = (&a.mesh, &b.mesh) {
        if ma.bbox().overlaps(&mb.bbox(), CONTACT_TOLERANCE_MM) {
            for (x, y) in [(ma, mb), (mb, ma)] {
                let yb = y.bbox();
                for p in sample_points(x, 1500) {
                    if (0..3).all(|k| p[k] > yb.min[k] && p[k] < yb.max[k]) && winding_number(y, &p) > 0.5 {
                        worst = worst.max(CONTACT_TOLERANCE_MM * 2.0);
                    }
                }
            }
        }
    }
    (worst > CONTACT_TOLERANCE_MM).then_some(worst)
}

/// Up to `n` points spread over the mesh: vertices (strided) and barycentres.
fn sample_points(m: &Mesh, n: usize) -> Vec<Point3<f64>> {
    let stride = (m.vertices.len() / n.max(1)).max(1);
    let mut pts: Vec<Point3<f64>> = m.vertices.iter().step_by(stride).copied().collect();
    let tstride = (m.triangles.len() / n.max(1)).max(1);
    pts.extend((0..m.triangles.len()).step_by(tstride).map(|t| m.barycentre(t)));
    pts
}

/// Generalised winding number of a closed mesh at `p` (1 inside, 0 outside).
pub fn winding_number(m: &Mesh, p: &Point3<f64>) -> f64 {
    let mut total = 0.0;
    for t in 0..m.triangles.len() {
        let [a, b, c] = m.corners(t);
        let (a, b, c) = (a - p, b - p, c - p);
        let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
        let num = a.dot(&b.cross(&c));
        let den = la * lb * lc + a.dot(&b) * lc + b.dot(&c) * la + c.dot(&a) * lb;
        total += 2.0 * num.atan2(den);
    }
    total / (4.0 * std::f64::consts::PI)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn openscad_rotation_order_is_z_after_y_after_x() {
        let m = euler_xyz_deg([90.0, 0.0, 90.0]);
        let p = m.transform_point(&Point3::new(0.0, 1.0, 0.0));
        // rotate x 90: (0,1,0) -> (0,0,1); then z 90 keeps it.
        assert!((p - Point3::new(0.0, 0.0, 1.0)).norm() < 1e-12);
    }

    #[test]
    fn shape_proxies_are_closed_with_the_right_volume() {
        let c = Shape::Cylinder { point: Point3::origin(), axis: Vector3::z(), diameter: 20.0 };
        let m = c.proxy_mesh(50.0, 64);
        assert!(check::inspect(&m).printable());
        let exact = std::f64::consts::PI * 100.0 * 50.0;
        assert!((m.volume() - exact).abs() / exact < 0.01);
        let e = Shape::BoxEdge {
            point: Point3::origin(),
            edge: Vector3::x(),
            outward: Vector3::y(),
            up: Vector3::z(),
            thickness: 18.0,
        };
        let m = e.proxy_mesh(100.0, 8);
        assert!(check::inspect(&m).printable());
        assert!(m.bbox().max.y.abs() < 1e-9, "the board lies behind its edge");
    }

    #[test]
    fn winding_number_tells_inside_from_outside() {
        let c = Shape::Cylinder { point: Point3::origin(), axis: Vector3::z(), diameter: 20.0 }.proxy_mesh(20.0, 32);
        assert!((winding_number(&c, &Point3::origin()) - 1.0).abs() < 1e-6);
        assert!(winding_number(&c, &Point3::new(30.0, 0.0, 0.0)).abs() < 1e-6);
    }

    #[test]
    fn signed_distance_to_a_cylinder_is_radial() {
        let c = Shape::Cylinder { point: Point3::origin(), axis: Vector3::z(), diameter: 20.0 };
        assert!((c.signed_distance(&Point3::new(15.0, 0.0, 99.0)) - 5.0).abs() < 1e-12);
    }
}
