//! Standard shapes found on meshes: the attachment areas a mechanical holder can grip, found
//! instead of typed.
//!
//! [`detect_shapes`] takes a mesh (world mm) and finds:
//! * **planes** (point, normal, footprint and the largest free disc on it: where a suction cup
//!   fits),
//! * **cylinders** (axis, diameter, the axial extent that is really cylindrical, the arc it
//!   covers),
//! * **rectangular prisms** (axis, width, height) from two perpendicular pairs of opposite
//!   planes,
//! * **box edges** (edge line, board thickness, up, outward, depth) from two opposite planes and
//!   the face that closes them,
//!
//! each with its fit residual and the fraction of the surface around it that fits. The method is
//! efficient RANSAC with normals (Schnabel, Wahl and Klein 2007, [`ransac`]) on the mesh's
//! triangles, seeded (ChaCha8) and deterministic, each shape refined by least squares
//! ([`plane_fit`], [`cylinder_fit`]); prisms and edges are assembled from the planes
//! ([`prism`], [`box_edge`]). Noise sets the tolerance: the scan's roughness is measured
//! ([`noise`]) and the distance tolerance is three times it (at least a thousandth of the size,
//! 0.05 mm), unless the caller gives one; noisy normals are smoothed first ([`normals`]). What a
//! holder can reach of each shape ([`clearance`]) and which holders fit it ([`area`]) come
//! last. Stages: surface -> noise -> normals -> RANSAC -> extents -> composites -> clearance.

pub mod area;
pub mod box_edge;
pub mod clearance;
pub mod cylinder_fit;
pub mod describe;
pub mod extent;
pub mod grid;
pub mod noise;
pub mod normals;
pub mod plane_fit;
pub mod primitive;
pub mod prism;
pub mod ransac;
pub mod sampling;
pub mod surface;

use crate::mesh::Mesh;
use crate::scene::Shape;
use extent::{cylinder_profile, sample_spacing, PlaneRegion};
use nalgebra::{Point3, Vector3};
use primitive::Primitive;
use rand::SeedableRng;
use surface::Surface;

/// Default normal tolerance alpha (degrees).
pub const DEFAULT_ANGLE_DEG: f64 = 20.0;
/// Noise multiple the automatic distance tolerance allows (3 sigma holds 99.7% of a Gaussian).
pub const NOISE_MULTIPLE: f64 = 3.0;
/// Smallest arc a cylinder must cover (degrees): a clamp wraps more than half of it.
pub const MIN_ARC_DEG: f64 = 150.0;
/// Smallest share of the surface around a cylinder (its extent, near its radius) that must
/// fit it.
pub const MIN_FIT_FRACTION: f64 = 0.6;
/// Largest radius of a fillet (a partial cylinder whose surface is taken but not reported), as
/// a fraction of the mesh's diagonal.
pub const FILLET_RADIUS_FRACTION: f64 = 0.1;
/// Largest bulge of a plane's surface (the swing of its quadric fit), in tolerances.
pub const MAX_PLANE_BULGE: f64 = 2.0;
/// Smallest shape, as a fraction of the mesh's area.
pub const MIN_AREA_FRACTION: f64 = 0.01;
/// Most shapes extracted by RANSAC.
pub const MAX_SHAPES: usize = 24;
/// Opposite or perpendicular faces of prisms and edges agree within this angle (degrees).
pub const PARALLEL_DEG: f64 = 5.0;

/// How detection runs.
#[derive(Clone, Debug)]
pub struct DetectOptions {
    /// Distance tolerance epsilon (mm); `None` = three times the measured noise.
    pub tolerance_mm: Option<f64>,
    /// Normal tolerance alpha (degrees).
    pub angle_deg: f64,
    /// Seed of every random choice.
    pub seed: u64,
}

impl Default for DetectOptions {
    fn default() -> Self {
        DetectOptions { tolerance_mm: None, angle_deg: DEFAULT_ANGLE_DEG, seed: 1 }
    }
}

/// Why detection could not run or found nothing.
#[derive(Debug, thiserror::Error)]
pub enum DetectError {
    /// The mesh has no triangles.
    #[error("the mesh has no triangles")]
    Empty,
    /// A coordinate is NaN or infinite.
    #[error("vertex {vertex} has a coordinate that is not a finite number; fix the file")]
    NotFinite {
        /// 0-based vertex index.
        vertex: usize,
    },
    /// A triangle refers to a vertex that does not exist.
    #[error("triangle {triangle} refers to a vertex that does not exist")]
    BadIndex {
        /// 0-based triangle index.
        triangle: usize,
    },
    /// Every triangle has zero area.
    #[error("every triangle has zero area")]
    Degenerate,
    /// A tolerance or angle out of range.
    #[error("{0}")]
    BadOption(String),
    /// The surface is rougher than the tolerance allows.
    #[error("{0}")]
    TooNoisy(String),
    /// No usable standard shape (the text says what came closest and why it was refused).
    #[error("{0}")]
    NothingFound(String),
}

/// How far a shape extends.
#[derive(Clone, Debug, PartialEq)]
pub enum Extent {
    /// Along an axis (cylinder, prism) or an edge, centred on the shape's point.
    Axial {
        /// Length where the shape really is that shape (mm).
        length_mm: f64,
        /// The part a holder can reach, as offsets from the point along the axis (mm);
        /// `None` when the object's own surface is in the way everywhere.
        usable_mm: Option<[f64; 2]>,
        /// Angle a cylinder's surface covers around its axis (degrees).
        arc_deg: Option<f64>,
        /// How far a board's faces reach back from its edge (mm).
        depth_mm: Option<f64>,
    },
    /// On a plane: the footprint and the largest free disc, centred on the shape's point.
    Planar {
        /// Footprint along its two principal in-plane directions (mm).
        size_mm: [f64; 2],
        /// Diameter of the largest disc of the footprint with nothing in front of it (mm).
        usable_diameter_mm: f64,
    },
}

/// One shape found.
#[derive(Clone, Debug)]
pub struct DetectedShape {
    /// `d1`, `d2`, ... in order of area.
    pub id: String,
    /// The shape (world mm), its point at the middle of its extent (a plane: at the centre of
    /// its largest free disc).
    pub shape: Shape,
    /// Surface area that fits it (mm^2).
    pub area_mm2: f64,
    /// RMS distance of its surface points to it (mm).
    pub residual_rms_mm: f64,
    /// Largest such distance (mm).
    pub residual_max_mm: f64,
    /// Fraction of the mesh's area in the shape's region (its extent, close to its surface)
    /// that fits it within the tolerance.
    pub fit_fraction: f64,
    /// Where it is that shape and what a holder can reach of it.
    pub extent: Extent,
    /// Ids of the planes a prism or edge is made of.
    pub faces: Vec<String>,
}

/// A shape RANSAC found but refused, for messages.
#[derive(Clone, Debug)]
pub struct Rejected {
    /// What it was, e.g. `cylinder D49.8 mm, axis [0.00, 0.00, 1.00]`.
    pub description: String,
    /// Its area (mm^2) and share of the surface.
    pub area_mm2: f64,
    /// Why it was refused.
    pub reason: String,
}

/// Everything one detection found.
#[derive(Clone, Debug)]
pub struct Detection {
    /// The shapes, largest first.
    pub shapes: Vec<DetectedShape>,
    /// Refused shapes, largest first (at most five).
    pub rejected: Vec<Rejected>,
    /// Measured surface noise (mm).
    pub noise_mm: f64,
    /// Distance tolerance used (mm).
    pub tolerance_mm: f64,
    /// True when the tolerance came from the noise, false when given.
    pub tolerance_auto: bool,
    /// Normal tolerance used (degrees).
    pub angle_deg: f64,
    /// The seed.
    pub seed: u64,
    /// The mesh's area (mm^2).
    pub surface_area_mm2: f64,
    /// Notes for the user (a tolerance below the noise, ...).
    pub notes: Vec<String>,
}

impl Detection {
    /// The message for "nothing found": what came closest and why it was refused, and what to
    /// change.
    pub fn nothing_found(&self) -> String {
        let mut s = format!(
            "no standard shape found (planes and cylinders covering at least {:.0}% of the surface within {:.3} mm and {:.0} degrees)",
            MIN_AREA_FRACTION * 100.0,
            self.tolerance_mm,
            self.angle_deg
        );
        match self.rejected.first() {
            Some(r) => s += &format!(
                "; the closest was a {} over {:.0} mm^2 ({:.1}% of the surface), refused: {}",
                r.description,
                r.area_mm2,
                100.0 * r.area_mm2 / self.surface_area_mm2.max(1e-300),
                r.reason
            ),
            None => s += "; nothing came close",
        }
        if NOISE_MULTIPLE * self.noise_mm > self.tolerance_mm {
            s += &format!("; the surface noise ({:.3} mm) is more than a third of the tolerance: raise the tolerance to {:.2} mm", self.noise_mm, NOISE_MULTIPLE * self.noise_mm);
        }
        s
    }
}

/// A plane found by RANSAC, with what composites need of it.
#[derive(Clone, Debug)]
pub struct PlaneFace {
    /// A point on it.
    pub point: Point3<f64>,
    /// Unit outward normal.
    pub normal: Vector3<f64>,
    /// Area of its elements (mm^2).
    pub area: f64,
    /// Evenly spread weighted points on its elements.
    pub samples: Vec<(Point3<f64>, f64)>,
    /// Its elements' corners, weighted (for residuals).
    pub corners: Vec<(Point3<f64>, f64)>,
    /// Its elements.
    pub inliers: Vec<u32>,
}

/// The automatic distance tolerance's lower bound (mm) for a mesh of this diagonal.
pub fn tolerance_floor(diagonal_mm: f64) -> f64 {
    (0.001 * diagonal_mm).max(0.05)
}

/// The largest automatic tolerance (mm): 2% of the diagonal, between 0.5 and 3 mm.
pub fn tolerance_ceiling(diagonal_mm: f64) -> f64 {
    (0.02 * diagonal_mm).clamp(0.5, 3.0)
}

/// Finds the standard shapes on `mesh` (world mm); see the module doc.
pub fn detect_shapes(mesh: &Mesh, opts: &DetectOptions) -> Result<Detection, DetectError> {
    if !(opts.angle_deg.is_finite() && opts.angle_deg >= 1.0 && opts.angle_deg <= 60.0) {
        return Err(DetectError::BadOption(format!("the normal tolerance must be between 1 and 60 degrees, got {}", opts.angle_deg)));
    }
    if let Some(t) = opts.tolerance_mm {
        if !(t.is_finite() && t > 0.0) {
            return Err(DetectError::BadOption(format!("the tolerance must be a positive length in mm, got {t}")));
        }
    }
    let trace = std::env::var_os("AUTOCONNECT_TRACE").is_some();
    let clock = std::time::Instant::now();
    let lap = |what: &str| {
        if trace {
            eprintln!("detect: {what} at {:.1} ms", clock.elapsed().as_secs_f64() * 1000.0);
        }
    };
    let s = Surface::new(mesh)?;
    lap("surface");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(opts.seed ^ 0x0000_15E0_D15E);
    let noise = noise::estimate_noise(&s, &mut rng);
    let needed = (NOISE_MULTIPLE * noise.sigma_mm).max(tolerance_floor(s.diagonal));
    let mut notes = Vec::new();
    let (epsilon, auto) = match opts.tolerance_mm {
        Some(t) => {
            if needed > t {
                notes.push(format!(
                    "the surface noise ({:.3} mm) is more than a third of the tolerance {t:.3} mm: shapes may be missed or broken up; a tolerance of {needed:.2} mm would hold it",
                    noise.sigma_mm
                ));
            }
            (t, false)
        }
        None => {
            let ceiling = tolerance_ceiling(s.diagonal);
            if needed > ceiling {
                return Err(DetectError::TooNoisy(format!(
                    "the scan is too noisy for the automatic tolerance: its surface noise is about {:.2} mm, so shapes would need a tolerance of {needed:.2} mm, more than the automatic limit of {ceiling:.2} mm (2% of its {:.0} mm size, within 0.5-3 mm); if the mesh is right, raise the tolerance to {needed:.2} mm (autoconnect detect --tolerance {needed:.2}; in a job: shape = {{ type = \"detect\", tolerance_mm = {needed:.2} }})",
                    noise.sigma_mm, s.diagonal
                )));
            }
            (needed, true)
        }
    };
    lap("noise");
    let smoothing = normals::smoothing_radius(&s, noise.sigma_mm);
    let normals = normals::smoothed_normals(&s, smoothing);
    let cos_alpha = opts.angle_deg.to_radians().cos();
    let params = ransac::RansacParams {
        epsilon,
        cos_alpha,
        min_area: (MIN_AREA_FRACTION * s.total_area).max(25.0f64.min(0.1 * s.total_area)),
        max_shapes: MAX_SHAPES,
        seed: opts.seed,
    };
    use ransac::Verdict;
    let judge = |f: &ransac::Extracted| -> Verdict {
        if let Primitive::Plane { point, normal } = f.primitive {
            let bulge = extent::plane_bulge(&s, &f.inliers, &point, &normal);
            if bulge > MAX_PLANE_BULGE * epsilon {
                return Verdict::Refuse(format!(
                    "it curves by {bulge:.2} mm across its surface (more than {MAX_PLANE_BULGE} x the {epsilon:.2} mm tolerance): a rounded surface, not a flat one"
                ));
            }
            // Smoothed normals turn gradually across a sharp edge: a strip no wider than the
            // smoothing there is that edge, not a face.
            if smoothing > 0.0 {
                let narrow = PlaneRegion::new(&s, &f.inliers, &point, &normal).size_mm()[1];
                if narrow < 2.0 * smoothing + epsilon {
                    return Verdict::Refuse(format!(
                        "it is a strip {narrow:.1} mm wide along an edge, no wider than the normals are smoothed over ({:.1} mm): a rounded or blurred edge",
                        2.0 * smoothing
                    ));
                }
            }
            return Verdict::Keep;
        }
        let Primitive::Cylinder { point, axis, radius } = f.primitive else { return Verdict::Keep };
        let prof = cylinder_profile(&s, &f.inliers, &point, &axis, radius, epsilon);
        let length = prof.end - prof.start;
        if length < (2.0 * epsilon).max(1.0) {
            return Verdict::Refuse(format!("it is only {length:.1} mm long"));
        }
        // The surface around it (within its extent and the sectors it covers, near its radius)
        // must mostly fit it.
        let centre = point + axis * (0.5 * (prof.start + prof.end));
        let prim = Primitive::Cylinder { point: centre, axis, radius };
        let band = (3.0 * epsilon).max(0.2 * radius);
        let region: f64 = (0..s.len())
            .filter(|&t| {
                let c = &s.centroid[t];
                ((c - centre).dot(&axis)).abs() <= 0.5 * length && prim.signed_distance(c).abs() <= band && prof.in_sectors(&point, &axis, c)
            })
            .map(|t| s.area[t])
            .sum();
        let fraction = prof.area / region.max(prof.area);
        if fraction < MIN_FIT_FRACTION {
            return Verdict::Refuse(format!(
                "only {:.0}% of the surface around it fits (a cylinder needs {:.0}%): the rest bulges away from it",
                100.0 * fraction,
                100.0 * MIN_FIT_FRACTION
            ));
        }
        let taper_limit = (0.5 * epsilon).max(0.01);
        if prof.taper_mm > taper_limit {
            return Verdict::Refuse(format!(
                "its radius changes by {:.2} mm along its {length:.1} mm (more than {taper_limit:.2} mm): the surface is a cone, a sphere or a torus there, not a cylinder",
                prof.taper_mm
            ));
        }
        if prof.ovality_mm > taper_limit {
            return Verdict::Refuse(format!(
                "it is {:.2} mm out of round (more than {taper_limit:.2} mm): an oval or flattened section, not a cylinder",
                prof.ovality_mm
            ));
        }
        // A true cylinder that covers too little of its circumference for a clamp: a small one
        // is a fillet or rounded corner, whose surface is taken so that no plane is forced onto
        // it; a large one (a gently curved face) is left to the planes.
        if prof.arc_deg < MIN_ARC_DEG {
            let why = format!("it covers only {:.0} degrees around its axis (a clamp needs {MIN_ARC_DEG:.0})", prof.arc_deg);
            return if radius < FILLET_RADIUS_FRACTION * s.diagonal {
                Verdict::Claim(format!("{why}: a rounded corner or fillet"))
            } else {
                Verdict::Refuse(why)
            };
        }
        Verdict::Keep
    };
    lap("normals");
    let (mut found, refused) = ransac::extract(&s, &normals, &params, &judge);
    lap("ransac");
    // On a smoothed (noisy) surface each plane is refitted away from its blurred edges.
    if smoothing > 0.0 {
        for f in &mut found {
            if matches!(f.primitive, Primitive::Plane { .. }) {
                if let Some(p) = plane_fit::refit_interior(&s, &f.inliers, smoothing, epsilon, &f.primitive) {
                    f.primitive = p;
                }
            }
        }
    }
    lap("interior refits");
    let probes = clearance::probe_points(&s, s.median_edge.max(s.diagonal / 300.0));
    let margin = (2.0 * epsilon).max(0.5);
    let region_band = (3.0 * epsilon).max(0.5);

    let mut shapes: Vec<(DetectedShape, Vec<usize>)> = Vec::new();
    let mut faces: Vec<PlaneFace> = Vec::new();
    let mut face_shape: Vec<usize> = Vec::new();
    for f in &found {
        match f.primitive {
            Primitive::Plane { point, normal } => {
                let mut region = PlaneRegion::new(&s, &f.inliers, &point, &normal);
                let size = region.size_mm();
                // Area of same-facing elements over the footprint, near the plane.
                let mut region_area = 0.0;
                for t in 0..s.len() {
                    let c = s.centroid[t];
                    let h = (c - point).dot(&normal);
                    if h.abs() <= region_band && s.face_normal[t].dot(&normal) > 0.0 {
                        if let Some(i) = region.cell_index(&c) {
                            if region.covered[i] {
                                region_area += s.area[t];
                            }
                        }
                    }
                }
                clearance::block_plane(&mut region, &probes, &point, margin);
                let (centre, radius) = region.inscribed_disc();
                let corners = ransac::corner_points(&s, &f.inliers);
                let (rms, max) = residuals(&corners, |p| (p - point).dot(&normal));
                let samples = sampling::samples(&s, &f.inliers, sample_spacing(0.5 * s.median_edge, f.area, 3_000.0));
                let shape = DetectedShape {
                    id: String::new(),
                    shape: Shape::Plane { point: centre - normal * (centre - point).dot(&normal), normal },
                    area_mm2: f.area,
                    residual_rms_mm: rms,
                    residual_max_mm: max,
                    fit_fraction: (f.area / region_area.max(f.area)).min(1.0),
                    extent: Extent::Planar { size_mm: size, usable_diameter_mm: 2.0 * radius },
                    faces: Vec::new(),
                };
                face_shape.push(shapes.len());
                shapes.push((shape, Vec::new()));
                faces.push(PlaneFace { point, normal, area: f.area, samples, corners, inliers: f.inliers.clone() });
            }
            Primitive::Cylinder { point, axis, radius } => {
                let prof = cylinder_profile(&s, &f.inliers, &point, &axis, radius, epsilon);
                let mid = 0.5 * (prof.start + prof.end);
                let centre = point + axis * mid;
                let half = 0.5 * (prof.end - prof.start);
                let inside = |p: &Point3<f64>| ((p - centre).dot(&axis)).abs() <= half;
                let kept: Vec<u32> = f.inliers.iter().copied().filter(|&t| inside(&s.centroid[t as usize])).collect();
                let corners = ransac::corner_points(&s, &kept);
                let prim = Primitive::Cylinder { point: centre, axis, radius };
                let (rms, max) = residuals(&corners, |p| prim.signed_distance(p));
                let band = region_band.max(0.2 * radius);
                let region_area: f64 = (0..s.len())
                    .filter(|&t| {
                        let c = &s.centroid[t];
                        inside(c) && prim.signed_distance(c).abs() <= band && prof.in_sectors(&point, &axis, c)
                    })
                    .map(|t| s.area[t])
                    .sum();
                let blocked = clearance::blocked_along(&probes, &Shape::Cylinder { point: centre, axis, diameter: 2.0 * radius }, 0.0, margin);
                let usable = clearance::longest_free(-half, half, blocked, 0.5 * s.median_edge);
                shapes.push((
                    DetectedShape {
                        id: String::new(),
                        shape: Shape::Cylinder { point: centre, axis, diameter: 2.0 * radius },
                        area_mm2: prof.area,
                        residual_rms_mm: rms,
                        residual_max_mm: max,
                        fit_fraction: (prof.area / region_area.max(prof.area)).min(1.0),
                        extent: Extent::Axial {
                            length_mm: 2.0 * half,
                            usable_mm: usable.map(|(a, b)| [a, b]),
                            arc_deg: Some(prof.arc_deg),
                            depth_mm: None,
                        },
                        faces: Vec::new(),
                    },
                    Vec::new(),
                ));
            }
        }
    }
    lap("planes and cylinders");
    let parallel_cos = PARALLEL_DEG.to_radians().cos();
    for p in prism::find_prisms(&faces, parallel_cos, epsilon) {
        let half = 0.5 * p.fit.length;
        let hdir = p.axis.cross(&p.width_dir);
        let sd = |c: &Point3<f64>| {
            let d = c - p.point;
            let (x, y) = (d.dot(&p.width_dir).abs() - p.width / 2.0, d.dot(&hdir).abs() - p.height / 2.0);
            (x.max(0.0).powi(2) + y.max(0.0).powi(2)).sqrt() + x.max(y).min(0.0)
        };
        let inside = |c: &Point3<f64>| (c - p.point).dot(&p.axis).abs() <= half;
        let band = region_band.max(0.1 * p.width.min(p.height));
        let shape = Shape::RectPrism { point: p.point, axis: p.axis, width_dir: p.width_dir, width: p.width, height: p.height };
        let found = composite_shape(&s, &faces, &p.fit, shape, (&probes, margin), None, |c| inside(c) && sd(c).abs() <= band, inside);
        shapes.push((found, p.fit.faces.iter().map(|&f| face_shape[f]).collect()));
    }
    lap("prisms");
    for e in box_edge::find_edges(&faces, parallel_cos, epsilon) {
        let half = 0.5 * e.fit.length;
        let m = region_band.max(0.1 * e.thickness);
        let in_zone = |c: &Point3<f64>| {
            let d = c - e.point;
            d.dot(&e.edge).abs() <= half && d.dot(&e.outward) >= -e.depth && d.dot(&e.outward) <= m && d.dot(&e.up).abs() <= e.thickness / 2.0 + m
        };
        let shape = Shape::BoxEdge { point: e.point, edge: e.edge, outward: e.outward, up: e.up, thickness: e.thickness };
        let found = composite_shape(&s, &faces, &e.fit, shape, (&probes, margin), Some(e.depth), in_zone, in_zone);
        shapes.push((found, e.fit.faces.iter().map(|&f| face_shape[f]).collect()));
    }
    lap("edges");
    // Largest first; ids in that order; composites name their faces.
    let mut order: Vec<usize> = (0..shapes.len()).collect();
    order.sort_by(|&a, &b| shapes[b].0.area_mm2.total_cmp(&shapes[a].0.area_mm2).then(a.cmp(&b)));
    let mut id_of = vec![String::new(); shapes.len()];
    for (rank, &i) in order.iter().enumerate() {
        id_of[i] = format!("d{}", rank + 1);
    }
    let mut out: Vec<DetectedShape> = order
        .iter()
        .map(|&i| {
            let (mut d, f) = shapes[i].clone();
            d.id = id_of[i].clone();
            d.faces = f.iter().map(|&k| id_of[k].clone()).collect();
            d
        })
        .collect();
    out.shrink_to_fit();
    let mut rejected: Vec<Rejected> = refused
        .iter()
        .map(|r| Rejected { description: describe::primitive_text(&r.primitive), area_mm2: r.area, reason: r.reason.clone() })
        .collect();
    rejected.sort_by(|a, b| b.area_mm2.total_cmp(&a.area_mm2));
    rejected.truncate(5);
    Ok(Detection {
        shapes: out,
        rejected,
        noise_mm: noise.sigma_mm,
        tolerance_mm: epsilon,
        tolerance_auto: auto,
        angle_deg: opts.angle_deg,
        seed: opts.seed,
        surface_area_mm2: s.total_area,
        notes,
    })
}

/// Weighted RMS and largest absolute value of `distance` over weighted points.
fn residuals(points: &[(Point3<f64>, f64)], distance: impl Fn(&Point3<f64>) -> f64) -> (f64, f64) {
    weighted_rms_and_max(points.iter().map(|(p, k)| (distance(p), *k)))
}

/// Weighted RMS and largest distance of the corners of the listed faces to their planes in a
/// joint model: `(face, unit normal, offset of the plane from the origin along it)` each.
pub fn joint_residuals(faces: &[PlaneFace], planes: &[(usize, Vector3<f64>, f64)]) -> (f64, f64) {
    let o = Point3::origin();
    weighted_rms_and_max(planes.iter().flat_map(|&(f, d, off)| faces[f].corners.iter().map(move |(p, w)| ((p - o).dot(&d) - off, *w))))
}

/// Weighted RMS and largest absolute value of `(distance, weight)` pairs.
fn weighted_rms_and_max(distances: impl Iterator<Item = (f64, f64)>) -> (f64, f64) {
    let (mut ss, mut w, mut mx) = (0.0, 0.0, 0.0f64);
    for (d, k) in distances {
        ss += k * d * d;
        w += k;
        mx = mx.max(d.abs());
    }
    ((ss / w.max(1e-300)).sqrt(), mx)
}

/// The faces a shape made of several planes (a bar, a board edge) was found from, and how well
/// they fit it.
#[derive(Clone, Debug)]
pub struct FaceFit<const N: usize> {
    /// Indices of the faces in the list they were found in.
    pub faces: [usize; N],
    /// Length where all the faces are present, centred on the shape's point (mm).
    pub length: f64,
    /// RMS distance of the faces' corner points to their face in the joint model (mm).
    pub residual_rms: f64,
    /// Largest such distance (mm).
    pub residual_max: f64,
}

/// The detected shape `shape` made of `fit`'s faces: its area is that of its faces' elements
/// whose centroid `on_fit` accepts, its fit fraction that area over all the surface whose
/// centroid `in_region` accepts; its usable stretch is what `probes` leave free (`blocking`:
/// the probes and their margin); `depth` is a board's depth behind its edge.
fn composite_shape<const N: usize>(
    s: &Surface,
    faces: &[PlaneFace],
    fit: &FaceFit<N>,
    shape: Shape,
    (probes, margin): (&[Point3<f64>], f64),
    depth: Option<f64>,
    in_region: impl Fn(&Point3<f64>) -> bool,
    on_fit: impl Fn(&Point3<f64>) -> bool,
) -> DetectedShape {
    let region_area: f64 = (0..s.len()).filter(|&t| in_region(&s.centroid[t])).map(|t| s.area[t]).sum();
    let fit_area: f64 = fit.faces.iter().flat_map(|&f| faces[f].inliers.iter()).filter(|&&t| on_fit(&s.centroid[t as usize])).map(|&t| s.area[t as usize]).sum();
    let half = 0.5 * fit.length;
    let blocked = clearance::blocked_along(probes, &shape, depth.unwrap_or(0.0), margin);
    let usable = clearance::longest_free(-half, half, blocked, 0.5 * s.median_edge);
    DetectedShape {
        id: String::new(),
        shape,
        area_mm2: fit_area,
        residual_rms_mm: fit.residual_rms,
        residual_max_mm: fit.residual_max,
        fit_fraction: (fit_area / region_area.max(fit_area)).min(1.0),
        extent: Extent::Axial { length_mm: fit.length, usable_mm: usable.map(|(a, b)| [a, b]), arc_deg: None, depth_mm: depth },
        faces: Vec::new(),
    }
}
