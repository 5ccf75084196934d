//! Objects placed in the world frame (mm): poses, meshes, standard shapes, mass properties.
//!
//! [`build_scene`] turns a validated [`Job`] into two [`PlacedObject`]s: meshes loaded, checked,
//! scaled to mm and posed (rotate XYZ like OpenSCAD, then translate); shapes normalised into
//! orthonormal frames; the centre of mass resolved. It refuses objects that intersect.
//!
//! An object's *attachment areas* are where a mechanical holder may grip it: its labelled shape,
//! or the standard shapes found on its mesh ([`crate::detect`]) when the job says
//! `shape = "detect"`, or says nothing (`holder = "auto"`, a mesh, no shape, not printed). When
//! detection finds nothing a holder fits, an explicit `"detect"` is an error naming what came
//! closest; the implicit case falls back to a free-form shell with a warning.

use crate::detect::area::AttachmentArea;
use crate::detect::{self, DetectOptions, Detection};
use crate::holders::HolderKind;
use crate::job::{DetectSpec, Job, ObjectSection, Role, ShapeRequest, ShapeSpec};
use crate::mesh::{check, io, Mesh};
use nalgebra::{Matrix4, Point3, Rotation3, Vector3};
pub use crate::shape::{perpendicular_pair, Shape};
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
        detail: String,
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
    /// The job section (free-form options, holder choice).
    pub section: ObjectSection,
    /// The pose applied to the mesh (mesh units -> world mm).
    pub pose: Matrix4<f64>,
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
    /// attachment area).
    pub fn is_free_form(&self) -> bool {
        !self.section.printed && (self.section.holder == "free_form" || (self.areas.is_empty() && self.section.holder == "auto"))
    }

    /// The holder kinds this object may use: the one its job names, else all.
    pub fn allowed_kinds(&self) -> Vec<HolderKind> {
        match HolderKind::from_name(&self.section.holder) {
            Some(k) => vec![k],
            None => HolderKind::ALL.to_vec(),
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

/// What detection to run for `o`: `(options, explicit)`; `None` when the object has a labelled
/// shape, is printed or free-form, or has no mesh.
fn detection_request(o: &ObjectSection) -> Option<(DetectSpec, bool)> {
    match &o.shape {
        Some(ShapeRequest::Detect(d)) => Some((d.clone(), true)),
        None if o.mesh.is_some() && !o.printed && o.holder == "auto" => Some((DetectSpec::default(), false)),
        _ => None,
    }
}

/// Runs detection on the posed mesh and keeps the shapes a holder fits: `(areas, detection)`,
/// or the reason nothing usable was found.
fn detect_areas(mesh: &Mesh, spec: &DetectSpec, kinds: &[HolderKind], seed: u64) -> (Vec<AttachmentArea>, Option<Detection>, Option<String>) {
    let opts = DetectOptions { tolerance_mm: spec.tolerance_mm, angle_deg: spec.angle_deg.unwrap_or(detect::DEFAULT_ANGLE_DEG), seed };
    let det = match detect::detect_shapes(mesh, &opts) {
        Ok(d) => d,
        Err(e) => return (Vec::new(), None, Some(e.to_string())),
    };
    let mut areas = Vec::new();
    let mut reasons = Vec::new();
    for d in &det.shapes {
        match AttachmentArea::detected(d) {
            Some(a) => {
                let (ok, why) = a.fitting(kinds);
                if ok.is_empty() {
                    reasons.extend(why);
                } else {
                    areas.push(a);
                }
            }
            None => reasons.push(format!("the object's own surface is in the way of a holder all along {}", d.id)),
        }
    }
    let why = if !areas.is_empty() {
        None
    } else if det.shapes.is_empty() {
        Some(det.nothing_found())
    } else {
        let found: Vec<String> = det.shapes.iter().map(crate::detect::describe::label).collect();
        Some(format!("found {} ({}), but no holder fits any: {}", found.len(), found.join(", "), reasons.join("; ")))
    };
    (areas, Some(det), why)
}

fn place(job: &Job, o: &ObjectSection, warnings: &mut Vec<String>) -> Result<PlacedObject, SceneError> {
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
            let ms = o.mesh_units.unwrap_or(job.file.units).to_mm() * o.mesh_scale.unwrap_or(1.0);
            let m = raw.transformed(&(pose * Matrix4::new_scaling(ms)));
            Some(m)
        }
    };
    let shape = o.labelled_shape().map(|sp| shape_to_world(sp, s));
    let mut areas: Vec<AttachmentArea> = shape.iter().cloned().map(AttachmentArea::labelled).collect();
    let mut detection = None;
    if let (Some((spec, explicit)), Some(m)) = (detection_request(o), &mesh) {
        let kinds = match HolderKind::from_name(&o.holder) {
            Some(k) => vec![k],
            None => HolderKind::ALL.to_vec(),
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
        section: o.clone(),
        pose,
    })
}

/// Loads and places both objects and checks that they do not intersect.
pub fn build_scene(job: &Job) -> Result<Scene, SceneError> {
    let mut warnings = Vec::new();
    let held = place(job, job.held(), &mut warnings)?;
    let base = place(job, job.base(), &mut warnings)?;
    let g = v3(job.file.gravity, 1.0).normalize();
    let scene = Scene { held, base, gravity: g, warnings };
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
