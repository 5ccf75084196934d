//! The job file (TOML): the user contract, parsed and validated.
//!
//! [`JobFile`] mirrors the file exactly (unknown keys are errors); [`load_job`] validates it and
//! resolves mesh paths relative to the job file. Lengths are in the job's `units` (mesh vertices in
//! `mesh_units`, default the job's), masses in kg, strengths in MPa. See the README for the format.

use crate::units::LengthUnit;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Why a job file was rejected. Every message names the file.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// The file could not be read.
    #[error("{path}: cannot read job file: {os_error}")]
    Io {
        /// The job file.
        path: PathBuf,
        /// The OS error (shown in the message, so not a `source`).
        os_error: std::io::Error,
    },
    /// TOML syntax error or a key/type that does not belong.
    #[error("{path}: {detail}")]
    Syntax {
        /// The job file.
        path: PathBuf,
        /// The parser's message (with line and column).
        detail: String,
    },
    /// The path is not a regular file, or the file is too large.
    #[error("{path}: cannot read job file: {reason}")]
    Unreadable {
        /// The job file.
        path: PathBuf,
        /// What it is, or its size and the limit.
        reason: crate::fsout::ReadError,
    },
    /// The file holds nothing but white space.
    #[error("{path}: the job file is empty")]
    Empty {
        /// The job file.
        path: PathBuf,
    },
    /// The file is not UTF-8 text.
    #[error("{path}: not UTF-8 text (byte {byte})")]
    NotUtf8 {
        /// The job file.
        path: PathBuf,
        /// Offset of the first byte that is not UTF-8.
        byte: usize,
    },
    /// The values are well-formed but make no sense.
    #[error("{path}: {problem}")]
    Invalid {
        /// The job file.
        path: PathBuf,
        /// What is wrong and how to fix it.
        problem: JobValueError,
    },
}

/// What is wrong with a job's values ([`JobError::Invalid`]); each message names the key and
/// says what would be valid.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum JobValueError {
    /// `safety_factor` is not a positive number.
    #[error("safety_factor must be a positive number, got {0}")]
    SafetyFactor(f64),
    /// `gravity` is zero or not finite.
    #[error("gravity must be a non-zero finite vector, got {0:?}")]
    Gravity([f64; 3]),
    /// `material.sigma_max_mpa` is outside [`SIGMA_RANGE_MPA`].
    #[error(
        "material.sigma_max_mpa = {0} MPa is not the strength of a printable material; give one between {lo} and {hi} MPa (PLA is about 25 across layers)",
        lo = SIGMA_RANGE_MPA.0,
        hi = SIGMA_RANGE_MPA.1
    )]
    Strength(f64),
    /// `material.density_g_cm3` is outside [`DENSITY_RANGE_G_CM3`].
    #[error(
        "material.density_g_cm3 = {0} is not a printable material's density; give one between {lo} and {hi} g/cm^3 (PLA is 1.24)",
        lo = DENSITY_RANGE_G_CM3.0,
        hi = DENSITY_RANGE_G_CM3.1
    )]
    Density(f64),
    /// A position or size lies beyond [`MAX_LENGTH_MM`].
    #[error("{field}: {value} (job units) is farther than any printable part ({MAX_LENGTH_MM} mm); check the units")]
    TooFar {
        /// Where it is written (`rod.min_radius`, `object "name": translate`, ...).
        field: String,
        /// The value as written.
        value: f64,
    },
    /// `output.candidates` is 0.
    #[error("output.candidates must be at least 1")]
    NoCandidates,
    /// `output.generated` is below `output.candidates`.
    #[error("output.generated ({generated}) must be at least output.candidates ({candidates})")]
    TooFewGenerated {
        /// `output.generated`.
        generated: usize,
        /// `output.candidates`.
        candidates: usize,
    },
    /// `output.fn` is below 3.
    #[error("output.fn must be at least 3")]
    TooFewFragments,
    /// `rod.count` is 0.
    #[error("rod.count must be at least 1")]
    NoRods,
    /// `rod.min_radius` is negative or not finite.
    #[error("rod.min_radius must be a non-negative number, got {0}")]
    RodMinRadius(f64),
    /// Not exactly one held and one base object.
    #[error(
        "a job needs exactly two [[object]] tables, one with role = \"held\" and one with role = \"base\" (found {objects} objects: {held} held, {base} base)"
    )]
    Roles {
        /// `[[object]]` tables.
        objects: usize,
        /// Of them held.
        held: usize,
        /// Of them base.
        base: usize,
    },
    /// More than one object has `printed = true`.
    #[error("at most one object may be printed = true (the connector needs something to hold)")]
    SeveralPrinted,
    /// An object's name is unusable.
    #[error("object {shown} ([[object]] table {table}): {problem}")]
    Name {
        /// The name as shown (quoted, escaped, cut to 40 characters).
        shown: String,
        /// 1-based `[[object]]` table.
        table: usize,
        /// What is wrong with it.
        problem: NameError,
    },
    /// Two objects share a name.
    #[error("two objects are named '{0}'")]
    DuplicateName(String),
    /// One object's values are wrong.
    #[error("object '{name}': {problem}")]
    Object {
        /// The object's name.
        name: String,
        /// What is wrong.
        problem: ObjectError,
    },
}

/// What is wrong with an object's name.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum NameError {
    /// Blank.
    #[error("name must not be empty")]
    Empty,
    /// Longer than [`MAX_NAME_CHARS`].
    #[error("name is {0} characters long; use at most {MAX_NAME_CHARS}")]
    TooLong(usize),
    /// Holds a control character.
    #[error("name contains the control character {0:?}; use printable text (no newlines, tabs or NUL)")]
    Control(char),
}

/// What is wrong with one `[[object]]` table.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ObjectError {
    /// `rotate_deg` or `translate` is not finite.
    #[error("rotate_deg and translate must be finite numbers")]
    NonFinitePose,
    /// The held object has no `mass_kg`.
    #[error("the held object needs mass_kg")]
    NoMass,
    /// `mass_kg` is not a positive number.
    #[error("mass_kg must be a positive number of kilograms, got {0}")]
    BadMass(f64),
    /// The base object has a `mass_kg`.
    #[error("mass_kg belongs to the held object only")]
    MassOnBase,
    /// `center_of_mass` is not finite.
    #[error("center_of_mass must be finite")]
    CentreOfMass,
    /// Neither a mesh nor a shape.
    #[error("needs a mesh, a shape, or both")]
    NoGeometry,
    /// `mesh_scale` is not a positive number.
    #[error("mesh_scale must be a positive number (the factor the mesh's coordinates are multiplied by), got {0}")]
    MeshScale(f64),
    /// `mesh_scale` without a mesh.
    #[error("mesh_scale needs a mesh")]
    MeshScaleWithoutMesh,
    /// The labelled shape is wrong.
    #[error(transparent)]
    Shape(#[from] ShapeError),
    /// `holder = "free_form"` without a mesh.
    #[error("holder = \"free_form\" needs a mesh to grow the shell on")]
    FreeFormWithoutMesh,
    /// `holder` names no holder type.
    #[error(
        "unknown holder '{0}'; use \"auto\", \"free_form\" or one of {kinds}",
        kinds = crate::holders::HolderKind::ALL.map(|k| k.name()).join(", ")
    )]
    UnknownHolder(String),
    /// A holder type named without a shape for it.
    #[error("holder = \"{0}\" needs a labelled shape (or shape = \"detect\" to find one on the mesh)")]
    HolderWithoutShape(String),
    /// The holder type named does not fit the labelled shape.
    #[error("holder '{holder}' does not fit a {shape}")]
    HolderMisfit {
        /// The holder type.
        holder: String,
        /// The shape's type name.
        shape: &'static str,
    },
    /// `printed = true` without a mesh.
    #[error("printed = true needs a mesh (the object itself is printed)")]
    PrintedWithoutMesh,
    /// A free direction is zero or not finite.
    #[error("free direction {0:?} must be a non-zero finite vector")]
    FreeDirection([f64; 3]),
    /// A free motion is zero or not finite.
    #[error("free motion {0:?} must be a non-zero finite twist")]
    FreeMotion([f64; 6]),
    /// `convex_hull` is a word other than "auto".
    #[error("convex_hull must be \"auto\", true or false, got \"{0}\"")]
    ConvexHull(String),
    /// A split plane is not finite or has a zero normal.
    #[error("split plane needs a finite point and a non-zero normal")]
    SplitPlane,
    /// `shell_thickness_mm` is below 0.8.
    #[error("shell_thickness_mm must be at least 0.8 (two 0.4 mm perimeters), got {0}")]
    ShellThickness(f64),
    /// `clearance_mm` is negative or not finite.
    #[error("clearance_mm must be non-negative, got {0}")]
    Clearance(f64),
    /// `holdability_threshold` is outside (0, 1].
    #[error("holdability_threshold must be in (0, 1], got {0}")]
    Holdability(f64),
    /// An uncoverable normal region is degenerate.
    #[error("uncoverable normal needs a non-zero normal and a finite within_deg")]
    UncoverableNormal,
    /// An uncoverable box is not finite or inside out.
    #[error("uncoverable box needs finite min <= max")]
    UncoverableBox,
    /// `shape = "detect"` without a mesh.
    #[error("shape = \"detect\" needs a mesh to find the shapes on")]
    DetectWithoutMesh,
    /// `shape = "detect"` on a printed or free-form object.
    #[error("shape = \"detect\" finds areas for mechanical holders; it does not go with printed = true or holder = \"free_form\"")]
    DetectNotMechanical,
    /// The detection tolerance is not a positive length.
    #[error("shape detect tolerance_mm must be a positive length in mm, got {0}")]
    DetectTolerance(f64),
    /// The detection angle is outside 1-60 degrees.
    #[error("shape detect angle_deg must be between 1 and 60 degrees, got {0}")]
    DetectAngle(f64),
}

/// What is wrong with a labelled shape.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ShapeError {
    /// The point is not finite.
    #[error("shape point must be finite")]
    Point,
    /// A direction is zero or not finite.
    #[error("shape {name} {value:?} is degenerate: give a non-zero direction")]
    Degenerate {
        /// The field (`axis`, `normal`, ...).
        name: &'static str,
        /// Its value.
        value: [f64; 3],
    },
    /// A size is not a positive length.
    #[error("shape {name} must be a positive length, got {value}")]
    NotPositive {
        /// The field (`diameter`, `width`, ...).
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A prism's width direction is parallel to its axis.
    #[error("shape width_dir must not be parallel to axis")]
    WidthAlongAxis,
    /// A box edge's three directions are not different.
    #[error("shape edge, outward and up must be three different directions")]
    EdgeFrame,
}

fn default_units() -> LengthUnit {
    LengthUnit::Mm
}
fn default_safety() -> f64 {
    5.0
}
fn default_gravity() -> [f64; 3] {
    [0.0, 0.0, -1.0]
}

/// The whole job file as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JobFile {
    /// Unit of every length in the file (and of meshes without `mesh_units`).
    #[serde(default = "default_units")]
    pub units: LengthUnit,
    /// Safety factor s applied to every load.
    #[serde(default = "default_safety")]
    pub safety_factor: f64,
    /// Direction of gravity (normalised on load).
    #[serde(default = "default_gravity")]
    pub gravity: [f64; 3],
    /// Rod material.
    #[serde(default)]
    pub material: MaterialSection,
    /// Output options.
    #[serde(default)]
    pub output: OutputSection,
    /// Rod options.
    #[serde(default)]
    pub rod: RodSection,
    /// The two objects.
    #[serde(default)]
    pub object: Vec<ObjectSection>,
}

/// `[material]`: what the connector is printed from.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSection {
    /// Allowable bending stress of the rod material, MPa (PLA: about 25 with layer lines).
    #[serde(default = "MaterialSection::default_sigma")]
    pub sigma_max_mpa: f64,
    /// Density in g/cm^3 for mass estimates (PLA 1.24).
    #[serde(default = "MaterialSection::default_density")]
    pub density_g_cm3: f64,
}

impl MaterialSection {
    fn default_sigma() -> f64 {
        25.0
    }
    fn default_density() -> f64 {
        1.24
    }
}

impl Default for MaterialSection {
    fn default() -> Self {
        MaterialSection { sigma_max_mpa: 25.0, density_g_cm3: 1.24 }
    }
}

/// `[output]`: how many designs and how they are drawn.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Designs to show (n).
    #[serde(default = "OutputSection::default_candidates")]
    pub candidates: usize,
    /// Designs generated before picking diverse ones (m).
    #[serde(default = "OutputSection::default_generated")]
    pub generated: usize,
    /// Seed of every random choice.
    #[serde(default = "OutputSection::default_seed")]
    pub seed: u64,
    /// `$fn` of round parts in the assemblies.
    #[serde(default = "OutputSection::default_fn", rename = "fn")]
    pub fragments: u32,
}

impl OutputSection {
    fn default_candidates() -> usize {
        9
    }
    fn default_generated() -> usize {
        40
    }
    fn default_seed() -> u64 {
        1
    }
    fn default_fn() -> u32 {
        48
    }
}

impl Default for OutputSection {
    fn default() -> Self {
        OutputSection { candidates: 9, generated: 40, seed: 1, fragments: 48 }
    }
}

/// `[rod]`: the user may ask for more rods or a thicker one.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RodSection {
    /// Number of rods (more than one needs a free-form or printed side).
    pub count: Option<usize>,
    /// Minimum radius in the job's units (the formula's radius is used when larger).
    pub min_radius: Option<f64>,
}

/// Whether an object is the one carried or the one it is attached to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// The carried object (has `mass_kg`).
    Held,
    /// The object the connector is fixed to.
    Base,
}

/// A labelled standard shape of the attachment area, in the world frame (job units).
#[derive(Clone, Debug, Deserialize, serde::Serialize, PartialEq)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ShapeSpec {
    /// A round pipe or bar.
    Cylinder {
        /// A point on the axis.
        point: [f64; 3],
        /// Axis direction.
        axis: [f64; 3],
        /// Diameter.
        diameter: f64,
    },
    /// A bar of rectangular cross-section.
    RectPrism {
        /// A point on the axis (centre of the cross-section).
        point: [f64; 3],
        /// Axis direction.
        axis: [f64; 3],
        /// Direction of the `width` side (perpendicular to the axis).
        width_dir: [f64; 3],
        /// Cross-section size along `width_dir`.
        width: f64,
        /// Cross-section size along `axis x width_dir`.
        height: f64,
    },
    /// The edge of a board or shelf.
    BoxEdge {
        /// A point on the edge, mid-thickness.
        point: [f64; 3],
        /// Direction the edge runs.
        edge: [f64; 3],
        /// Direction pointing out of the board, away from it.
        outward: [f64; 3],
        /// The board's normal.
        up: [f64; 3],
        /// Board thickness.
        thickness: f64,
    },
    /// A flat surface (a window, a wall).
    Plane {
        /// A point on the surface.
        point: [f64; 3],
        /// Outward normal (towards the free side).
        normal: [f64; 3],
    },
}

/// `shape = ...`: a labelled shape, or `"detect"` (also `{ type = "detect", tolerance_mm = ..,
/// angle_deg = .. }`) to find the attachment areas on the object's mesh (`src/detect/`).
#[derive(Clone, Debug, PartialEq)]
pub enum ShapeRequest {
    /// A shape typed by the user.
    Given(ShapeSpec),
    /// Find the shapes on the mesh.
    Detect(DetectSpec),
}

/// Options of `shape = { type = "detect", ... }`.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DetectSpec {
    /// Distance tolerance in mm (default: three times the measured surface noise).
    pub tolerance_mm: Option<f64>,
    /// Normal tolerance in degrees (default 20).
    pub angle_deg: Option<f64>,
}

impl<'de> Deserialize<'de> for ShapeRequest {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        match toml::Value::deserialize(d)? {
            toml::Value::String(w) if w == "detect" => Ok(ShapeRequest::Detect(DetectSpec::default())),
            toml::Value::String(w) => Err(D::Error::custom(format!(
                "shape = \"{w}\": write shape = \"detect\" or a table such as {{ type = \"cylinder\", point = [..], axis = [..], diameter = .. }}"
            ))),
            toml::Value::Table(mut t) if t.get("type").and_then(|x| x.as_str()) == Some("detect") => {
                t.remove("type");
                DetectSpec::deserialize(toml::Value::Table(t)).map(ShapeRequest::Detect).map_err(|e| D::Error::custom(e.message()))
            }
            other => ShapeSpec::deserialize(other).map(ShapeRequest::Given).map_err(|e| D::Error::custom(e.message())),
        }
    }
}

/// `holder = ...`: `"auto"`, `"free_form"` or a holder type name.
pub type HolderChoice = String;

/// `convex_hull = "auto" | true | false`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum ConvexHullSetting {
    /// `true` / `false`.
    Bool(bool),
    /// `"auto"`.
    Word(String),
}

impl Default for ConvexHullSetting {
    fn default() -> Self {
        ConvexHullSetting::Word("auto".into())
    }
}

/// A region the shell must never cover.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged, deny_unknown_fields)]
pub enum UncoverableSpec {
    /// Triangles whose normal is within `within_deg` of `normal` (e.g. a phone screen).
    Normal {
        /// Direction (world frame).
        normal: [f64; 3],
        /// Half-angle in degrees.
        within_deg: f64,
    },
    /// Triangles whose barycentre is inside a world box (job units).
    Box {
        /// The box.
        r#box: BoxSpec,
    },
    /// Triangle indices (0-based) of the object's mesh as loaded.
    Triangles {
        /// The indices.
        triangles: Vec<usize>,
    },
}

/// An axis-aligned box.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    /// Smallest corner.
    pub min: [f64; 3],
    /// Largest corner.
    pub max: [f64; 3],
}

/// A plane `{point, normal}`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlaneSpec {
    /// A point on the plane.
    pub point: [f64; 3],
    /// Its normal.
    pub normal: [f64; 3],
}

fn default_holder() -> String {
    "auto".into()
}
fn default_shell_t() -> f64 {
    3.0
}
fn default_clearance() -> f64 {
    0.2
}

/// One `[[object]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSection {
    /// Name used in messages and the report.
    pub name: String,
    /// `held` or `base`.
    pub role: Role,
    /// OBJ/STL/OFF/3MF path relative to the job file.
    pub mesh: Option<PathBuf>,
    /// Unit of the mesh's vertices (default: the job's `units`).
    pub mesh_units: Option<LengthUnit>,
    /// Factor the mesh's coordinates are multiplied by before `mesh_units` apply (default 1), for
    /// meshes in arbitrary units: `mesh_scale = 78` with `mesh_units = "mm"` makes 1 unit 78 mm.
    pub mesh_scale: Option<f64>,
    /// XYZ Euler angles in degrees (OpenSCAD's `rotate`), applied before `translate`.
    #[serde(default)]
    pub rotate_deg: [f64; 3],
    /// Translation (job units).
    #[serde(default)]
    pub translate: [f64; 3],
    /// Mass in kg (held object only).
    pub mass_kg: Option<f64>,
    /// World-frame centre of mass (default: the mesh's volume centroid).
    pub center_of_mass: Option<[f64; 3]>,
    /// Holder choice.
    #[serde(default = "default_holder")]
    pub holder: HolderChoice,
    /// The labelled attachment shape, or a request to detect it on the mesh.
    pub shape: Option<ShapeRequest>,
    /// The object is itself printed and fused to the rod instead of being held.
    #[serde(default)]
    pub printed: bool,
    /// Translations the holder must leave free (world frame).
    #[serde(default)]
    pub free_directions: Vec<[f64; 3]>,
    /// General twists the holder must leave free (omega first, then v).
    #[serde(default)]
    pub free_motions: Vec<[f64; 6]>,
    /// Regions the shell must never cover.
    #[serde(default)]
    pub uncoverable: Vec<UncoverableSpec>,
    /// Also (or only) grow on the convex hull.
    #[serde(default)]
    pub convex_hull: ConvexHullSetting,
    /// Planes to split a shell along when nothing is free.
    #[serde(default)]
    pub split_planes: Vec<PlaneSpec>,
    /// Shell thickness in mm.
    #[serde(default = "default_shell_t")]
    pub shell_thickness_mm: f64,
    /// Gap between shell and object in mm.
    #[serde(default = "default_clearance")]
    pub clearance_mm: f64,
    /// Holdability threshold (normalised), default 0.1.
    pub holdability_threshold: Option<f64>,
}

impl ObjectSection {
    /// The shape typed in the job, if any (not a detection request).
    pub fn labelled_shape(&self) -> Option<&ShapeSpec> {
        match &self.shape {
            Some(ShapeRequest::Given(s)) => Some(s),
            _ => None,
        }
    }
}

/// A parsed, validated job with its location (mesh paths resolved).
#[derive(Clone, Debug)]
pub struct Job {
    /// Where the job came from (for messages); `None` for built-in jobs.
    pub path: Option<PathBuf>,
    /// The validated contents.
    pub file: JobFile,
}

impl ObjectSection {
    /// Millimetres per unit of the mesh file's coordinates: `mesh_scale` (default 1) times the
    /// unit `mesh_units` (default the job's `units`).
    pub fn mesh_to_mm(&self, job_units: LengthUnit) -> f64 {
        self.mesh_scale.unwrap_or(1.0) * self.mesh_units.unwrap_or(job_units).to_mm()
    }
}

impl Job {
    /// The name shown in messages.
    pub fn display_name(&self) -> String {
        self.path.as_ref().map(|p| p.display().to_string()).unwrap_or_else(|| "<built-in job>".into())
    }
    /// Folders an output must never replace: the job file's folder (with the meshes beside it).
    pub fn protected_folders(&self) -> Vec<PathBuf> {
        match self.path.as_ref().and_then(|p| p.parent()) {
            Some(d) if d.as_os_str().is_empty() => vec![PathBuf::from(".")],
            Some(d) => vec![d.to_path_buf()],
            None => Vec::new(),
        }
    }
    /// The held object.
    pub fn held(&self) -> &ObjectSection {
        self.file.object.iter().find(|o| o.role == Role::Held).expect("validated")
    }
    /// The base object.
    pub fn base(&self) -> &ObjectSection {
        self.file.object.iter().find(|o| o.role == Role::Base).expect("validated")
    }
}

/// Largest job file read (a job is a few kilobytes; uncoverable triangle lists can be long).
pub const MAX_JOB_BYTES: u64 = 64 << 20;

/// Reads, parses and validates a job file (a FIFO or other non-regular file is refused
/// without blocking).
pub fn load_job(path: &Path) -> Result<Job, JobError> {
    use crate::fsout::{read_regular_file, ReadError};
    let bytes = read_regular_file(path, MAX_JOB_BYTES).map_err(|e| match e {
        ReadError::Io(os_error) => JobError::Io { path: path.to_path_buf(), os_error },
        reason => JobError::Unreadable { path: path.to_path_buf(), reason },
    })?;
    let text = String::from_utf8(bytes)
        .map_err(|e| JobError::NotUtf8 { path: path.to_path_buf(), byte: e.utf8_error().valid_up_to() })?;
    parse_job(&text, Some(path))
}

/// Parses and validates job text; mesh paths are resolved relative to `path`'s folder.
pub fn parse_job(text: &str, path: Option<&Path>) -> Result<Job, JobError> {
    let shown = path.map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from("<built-in job>"));
    if text.trim().is_empty() {
        return Err(JobError::Empty { path: shown });
    }
    let mut file: JobFile = toml::from_str(text)
        .map_err(|e| JobError::Syntax { path: shown.clone(), detail: e.to_string().trim_end().to_string() })?;
    let dir = path.and_then(Path::parent).map(Path::to_path_buf).unwrap_or_default();
    for o in &mut file.object {
        if let Some(m) = &o.mesh {
            if m.is_relative() {
                o.mesh = Some(dir.join(m));
            }
        }
    }
    normalise_directions(&mut file);
    validate(&file).map_err(|problem| JobError::Invalid { path: shown.clone(), problem })?;
    Ok(Job { path: path.map(Path::to_path_buf), file })
}

/// `v` as a unit vector, scaled by its largest component first so huge or tiny directions
/// (`[0, 1e200, 0]`, `[1e-200, 0, 0]`) neither overflow nor vanish; `None` for a zero or
/// non-finite vector.
pub fn unit_direction(v: &[f64; 3]) -> Option<[f64; 3]> {
    if !finite(v) {
        return None;
    }
    let m = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if m == 0.0 {
        return None;
    }
    let w = v.map(|x| x / m);
    let n = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    Some(w.map(|x| x / n))
}

/// Every direction of the job (gravity, shape axes and normals, free directions, split and
/// uncoverable normals) as a unit vector; zero or non-finite ones are left for [`validate`].
fn normalise_directions(f: &mut JobFile) {
    let fix = |v: &mut [f64; 3]| {
        if let Some(u) = unit_direction(v) {
            *v = u;
        }
    };
    fix(&mut f.gravity);
    for o in &mut f.object {
        match &mut o.shape {
            Some(ShapeRequest::Given(ShapeSpec::Cylinder { axis, .. })) => fix(axis),
            Some(ShapeRequest::Given(ShapeSpec::RectPrism { axis, width_dir, .. })) => {
                fix(axis);
                fix(width_dir);
            }
            Some(ShapeRequest::Given(ShapeSpec::BoxEdge { edge, outward, up, .. })) => {
                fix(edge);
                fix(outward);
                fix(up);
            }
            Some(ShapeRequest::Given(ShapeSpec::Plane { normal, .. })) => fix(normal),
            Some(ShapeRequest::Detect(_)) | None => {}
        }
        o.free_directions.iter_mut().for_each(fix);
        o.split_planes.iter_mut().for_each(|p| fix(&mut p.normal));
        for u in &mut o.uncoverable {
            if let UncoverableSpec::Normal { normal, .. } = u {
                fix(normal);
            }
        }
    }
}

/// Largest coordinate or size accepted, in mm (a kilometre: nothing printable is near it, and
/// it keeps every later product of lengths finite).
pub const MAX_LENGTH_MM: f64 = 1e6;
/// Allowable rod stress accepted, MPa: from soft TPU-like materials to printed metals.
pub const SIGMA_RANGE_MPA: (f64, f64) = (1.0, 2000.0);
/// Material density accepted, g/cm^3: from foamed filaments to tungsten-filled ones.
pub const DENSITY_RANGE_G_CM3: (f64, f64) = (0.1, 25.0);

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// A usable direction: finite and not zero (directions are normalised on load, see
/// [`unit_direction`]).
fn nonzero(v: &[f64; 3]) -> bool {
    unit_direction(v).is_some()
}

fn validate(f: &JobFile) -> Result<(), JobValueError> {
    if !(f.safety_factor.is_finite() && f.safety_factor > 0.0) {
        return Err(JobValueError::SafetyFactor(f.safety_factor));
    }
    if !finite(&f.gravity) || !nonzero(&f.gravity) {
        return Err(JobValueError::Gravity(f.gravity));
    }
    let (lo, hi) = SIGMA_RANGE_MPA;
    if !(f.material.sigma_max_mpa.is_finite() && f.material.sigma_max_mpa >= lo && f.material.sigma_max_mpa <= hi) {
        return Err(JobValueError::Strength(f.material.sigma_max_mpa));
    }
    let (lo, hi) = DENSITY_RANGE_G_CM3;
    if !(f.material.density_g_cm3.is_finite() && f.material.density_g_cm3 >= lo && f.material.density_g_cm3 <= hi) {
        return Err(JobValueError::Density(f.material.density_g_cm3));
    }
    check_lengths(f)?;
    if f.output.candidates == 0 {
        return Err(JobValueError::NoCandidates);
    }
    if f.output.generated < f.output.candidates {
        return Err(JobValueError::TooFewGenerated { generated: f.output.generated, candidates: f.output.candidates });
    }
    if f.output.fragments < 3 {
        return Err(JobValueError::TooFewFragments);
    }
    if let Some(c) = f.rod.count {
        if c == 0 {
            return Err(JobValueError::NoRods);
        }
    }
    if let Some(r) = f.rod.min_radius {
        if !(r.is_finite() && r >= 0.0) {
            return Err(JobValueError::RodMinRadius(r));
        }
    }
    let held = f.object.iter().filter(|o| o.role == Role::Held).count();
    let base = f.object.iter().filter(|o| o.role == Role::Base).count();
    if f.object.len() != 2 || held != 1 || base != 1 {
        return Err(JobValueError::Roles { objects: f.object.len(), held, base });
    }
    let printed = f.object.iter().filter(|o| o.printed).count();
    if printed > 1 {
        return Err(JobValueError::SeveralPrinted);
    }
    for (k, o) in f.object.iter().enumerate() {
        validate_name(&o.name).map_err(|problem| JobValueError::Name { shown: shown_name(&o.name), table: k + 1, problem })?;
    }
    let mut names = crate::hashing::HashSet::default();
    for o in &f.object {
        if !names.insert(o.name.as_str()) {
            return Err(JobValueError::DuplicateName(o.name.clone()));
        }
        validate_object(o).map_err(|problem| JobValueError::Object { name: o.name.clone(), problem })?;
    }
    Ok(())
}

/// Longest object name accepted, in characters: names reach comments of every generated file.
pub const MAX_NAME_CHARS: usize = 200;

/// A name as shown in messages: quoted and escaped like a Rust string, cut to 40 characters.
fn shown_name(name: &str) -> String {
    let cut: String = name.chars().take(40).collect();
    let more = if name.chars().count() > 40 { "..." } else { "" };
    format!("{:?}{more}", cut)
}

/// An object name: not blank, at most [`MAX_NAME_CHARS`] characters, no control characters
/// (newline, tab, NUL, ...). Any other Unicode text is fine: it is escaped wherever it is written.
fn validate_name(name: &str) -> Result<(), NameError> {
    if name.trim().is_empty() {
        return Err(NameError::Empty);
    }
    let n = name.chars().count();
    if n > MAX_NAME_CHARS {
        return Err(NameError::TooLong(n));
    }
    if let Some(c) = name.chars().find(|c| c.is_control() || matches!(c, '\u{2028}' | '\u{2029}')) {
        return Err(NameError::Control(c));
    }
    Ok(())
}

/// Every position and size of the job within [`MAX_LENGTH_MM`] (after units).
fn check_lengths(f: &JobFile) -> Result<(), JobValueError> {
    let mm = f.units.to_mm();
    let check = |what: &str, v: &[f64]| -> Result<(), JobValueError> {
        match v.iter().find(|x| x.is_finite() && x.abs() * mm > MAX_LENGTH_MM) {
            Some(&value) => Err(JobValueError::TooFar { field: what.to_string(), value }),
            None => Ok(()),
        }
    };
    if let Some(r) = f.rod.min_radius {
        check("rod.min_radius", &[r])?;
    }
    for o in &f.object {
        let what = |field: &str| format!("object {}: {field}", shown_name(&o.name));
        check(&what("translate"), &o.translate)?;
        if let Some(c) = &o.center_of_mass {
            check(&what("center_of_mass"), c)?;
        }
        match &o.shape {
            Some(ShapeRequest::Given(ShapeSpec::Cylinder { point, diameter, .. })) => check(&what("shape"), &[point[0], point[1], point[2], *diameter])?,
            Some(ShapeRequest::Given(ShapeSpec::RectPrism { point, width, height, .. })) => check(&what("shape"), &[point[0], point[1], point[2], *width, *height])?,
            Some(ShapeRequest::Given(ShapeSpec::BoxEdge { point, thickness, .. })) => check(&what("shape"), &[point[0], point[1], point[2], *thickness])?,
            Some(ShapeRequest::Given(ShapeSpec::Plane { point, .. })) => check(&what("shape"), point)?,
            Some(ShapeRequest::Detect(_)) | None => {}
        }
        for p in &o.split_planes {
            check(&what("split_planes"), &p.point)?;
        }
    }
    Ok(())
}

fn validate_object(o: &ObjectSection) -> Result<(), ObjectError> {
    if !finite(&o.rotate_deg) || !finite(&o.translate) {
        return Err(ObjectError::NonFinitePose);
    }
    match (o.role, o.mass_kg) {
        (Role::Held, None) => return Err(ObjectError::NoMass),
        (Role::Held, Some(m)) if !(m.is_finite() && m > 0.0) => return Err(ObjectError::BadMass(m)),
        (Role::Base, Some(_)) => return Err(ObjectError::MassOnBase),
        _ => {}
    }
    if let Some(c) = o.center_of_mass {
        if !finite(&c) {
            return Err(ObjectError::CentreOfMass);
        }
    }
    if o.mesh.is_none() && o.shape.is_none() {
        return Err(ObjectError::NoGeometry);
    }
    if let Some(k) = o.mesh_scale {
        if !(k.is_finite() && k > 0.0) {
            return Err(ObjectError::MeshScale(k));
        }
        if o.mesh.is_none() {
            return Err(ObjectError::MeshScaleWithoutMesh);
        }
    }
    match &o.shape {
        Some(ShapeRequest::Given(s)) => validate_shape(s)?,
        Some(ShapeRequest::Detect(d)) => validate_detect(o, d)?,
        None => {}
    }
    match o.holder.as_str() {
        "auto" => {}
        "free_form" => {
            if o.mesh.is_none() {
                return Err(ObjectError::FreeFormWithoutMesh);
            }
        }
        name => {
            let kind = crate::holders::HolderKind::from_name(name).ok_or_else(|| ObjectError::UnknownHolder(name.to_string()))?;
            match &o.shape {
                None => return Err(ObjectError::HolderWithoutShape(name.to_string())),
                Some(ShapeRequest::Given(shape)) => {
                    let shape_type = shape_type_name(shape);
                    if !crate::holders::applies_to(kind, shape_type) {
                        return Err(ObjectError::HolderMisfit { holder: name.to_string(), shape: shape_type });
                    }
                }
                Some(ShapeRequest::Detect(_)) => {}
            }
            let _ = kind;
        }
    }
    if o.printed && o.mesh.is_none() {
        return Err(ObjectError::PrintedWithoutMesh);
    }
    for d in &o.free_directions {
        if !finite(d) || !nonzero(d) {
            return Err(ObjectError::FreeDirection(*d));
        }
    }
    for m in &o.free_motions {
        if !finite(m) || m.iter().map(|x| x * x).sum::<f64>().sqrt() < 1e-9 {
            return Err(ObjectError::FreeMotion(*m));
        }
    }
    if let ConvexHullSetting::Word(w) = &o.convex_hull {
        if w != "auto" {
            return Err(ObjectError::ConvexHull(w.clone()));
        }
    }
    for p in &o.split_planes {
        if !finite(&p.point) || !finite(&p.normal) || !nonzero(&p.normal) {
            return Err(ObjectError::SplitPlane);
        }
    }
    if !(o.shell_thickness_mm.is_finite() && o.shell_thickness_mm >= 0.8) {
        return Err(ObjectError::ShellThickness(o.shell_thickness_mm));
    }
    if !(o.clearance_mm.is_finite() && o.clearance_mm >= 0.0) {
        return Err(ObjectError::Clearance(o.clearance_mm));
    }
    if let Some(t) = o.holdability_threshold {
        if !(t.is_finite() && t > 0.0 && t <= 1.0) {
            return Err(ObjectError::Holdability(t));
        }
    }
    for u in &o.uncoverable {
        match u {
            UncoverableSpec::Normal { normal, within_deg } => {
                if !finite(normal) || !nonzero(normal) || !within_deg.is_finite() {
                    return Err(ObjectError::UncoverableNormal);
                }
            }
            UncoverableSpec::Box { r#box } => {
                if !finite(&r#box.min) || !finite(&r#box.max) || (0..3).any(|k| r#box.min[k] > r#box.max[k]) {
                    return Err(ObjectError::UncoverableBox);
                }
            }
            UncoverableSpec::Triangles { .. } => {}
        }
    }
    Ok(())
}

/// The shape's `type` name as written in job files.
pub fn shape_type_name(s: &ShapeSpec) -> &'static str {
    match s {
        ShapeSpec::Cylinder { .. } => "cylinder",
        ShapeSpec::RectPrism { .. } => "rect_prism",
        ShapeSpec::BoxEdge { .. } => "box_edge",
        ShapeSpec::Plane { .. } => "plane",
    }
}

fn validate_detect(o: &ObjectSection, d: &DetectSpec) -> Result<(), ObjectError> {
    if o.mesh.is_none() {
        return Err(ObjectError::DetectWithoutMesh);
    }
    if o.printed || o.holder == "free_form" {
        return Err(ObjectError::DetectNotMechanical);
    }
    if let Some(t) = d.tolerance_mm {
        if !(t.is_finite() && t > 0.0) {
            return Err(ObjectError::DetectTolerance(t));
        }
    }
    if let Some(a) = d.angle_deg {
        if !(a.is_finite() && (1.0..=60.0).contains(&a)) {
            return Err(ObjectError::DetectAngle(a));
        }
    }
    Ok(())
}

fn validate_shape(s: &ShapeSpec) -> Result<(), ShapeError> {
    let dir = |name: &'static str, v: &[f64; 3]| -> Result<(), ShapeError> {
        if !finite(v) || !nonzero(v) {
            Err(ShapeError::Degenerate { name, value: *v })
        } else {
            Ok(())
        }
    };
    let pos = |name: &'static str, x: f64| -> Result<(), ShapeError> {
        if x.is_finite() && x > 0.0 {
            Ok(())
        } else {
            Err(ShapeError::NotPositive { name, value: x })
        }
    };
    let point = |p: &[f64; 3]| if finite(p) { Ok(()) } else { Err(ShapeError::Point) };
    match s {
        ShapeSpec::Cylinder { point: p, axis, diameter } => {
            point(p)?;
            dir("axis", axis)?;
            pos("diameter", *diameter)
        }
        ShapeSpec::RectPrism { point: p, axis, width_dir, width, height } => {
            point(p)?;
            dir("axis", axis)?;
            dir("width_dir", width_dir)?;
            if parallel(axis, width_dir) {
                return Err(ShapeError::WidthAlongAxis);
            }
            pos("width", *width)?;
            pos("height", *height)
        }
        ShapeSpec::BoxEdge { point: p, edge, outward, up, thickness } => {
            point(p)?;
            dir("edge", edge)?;
            dir("outward", outward)?;
            dir("up", up)?;
            if parallel(edge, outward) || parallel(edge, up) || parallel(outward, up) {
                return Err(ShapeError::EdgeFrame);
            }
            pos("thickness", *thickness)
        }
        ShapeSpec::Plane { point: p, normal } => {
            point(p)?;
            dir("normal", normal)
        }
    }
}

fn parallel(a: &[f64; 3], b: &[f64; 3]) -> bool {
    let a = nalgebra::Vector3::from(*a).normalize();
    let b = nalgebra::Vector3::from(*b).normalize();
    a.cross(&b).norm() < 1e-6
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
units = "mm"
safety_factor = 5.0
[[object]]
name = "can"
role = "held"
mass_kg = 0.3
shape = { type = "cylinder", point = [0, 60, 0], axis = [0, 0, 1], diameter = 66 }
[[object]]
name = "leg"
role = "base"
shape = { type = "cylinder", point = [0, 0, 0], axis = [0, 0, 1], diameter = 40 }
"#;

    fn err(text: &str) -> String {
        parse_job(text, Some(Path::new("j.toml"))).unwrap_err().to_string()
    }

    #[test]
    fn a_good_job_parses_with_defaults() {
        let j = parse_job(GOOD, None).unwrap();
        assert_eq!(j.file.output.candidates, 9);
        assert_eq!(j.held().name, "can");
        assert_eq!(j.file.material.sigma_max_mpa, 25.0);
    }

    #[test]
    fn an_unknown_key_is_named() {
        let e = err(&GOOD.replace("safety_factor", "safety_factr"));
        assert!(e.contains("j.toml") && e.contains("safety_factr"), "{e}");
    }

    #[test]
    fn two_held_objects_are_refused() {
        let e = err(&GOOD.replace("role = \"base\"", "role = \"held\"\nmass_kg = 1.0"));
        assert!(e.contains("one with role = \"held\""), "{e}");
    }

    #[test]
    fn zero_and_negative_masses_are_refused() {
        for m in ["0.0", "-1.0", "nan"] {
            let e = err(&GOOD.replace("mass_kg = 0.3", &format!("mass_kg = {m}")));
            assert!(e.contains("mass_kg must be a positive"), "{m}: {e}");
        }
    }

    #[test]
    fn a_degenerate_axis_is_refused() {
        let e = err(&GOOD.replace("axis = [0, 0, 1], diameter = 66", "axis = [0, 0, 0], diameter = 66"));
        assert!(e.contains("degenerate") && e.contains("can"), "{e}");
    }

    #[test]
    fn a_toml_error_keeps_the_lines_toml_reports() {
        let e = err(&GOOD.replace("safety_factor", "safety_factr"));
        assert!(e.lines().count() >= 4, "{e}");
        assert!(e.contains("^^^^") && e.lines().any(|l| l.contains("safety_factr = 5.0")), "{e}");
        assert!(!e.contains(" | |"), "{e}");
    }

    #[test]
    fn mesh_scale_multiplies_the_mesh_units() {
        let with = GOOD.replace("role = \"held\"", "role = \"held\"\nmesh = \"x.obj\"\nmesh_units = \"cm\"\nmesh_scale = 2.5");
        let j = parse_job(&with, None).unwrap();
        assert_eq!(j.held().mesh_to_mm(j.file.units), 25.0);
        assert_eq!(j.base().mesh_to_mm(LengthUnit::In), 25.4);
        for bad in ["0", "-1", "nan"] {
            let e = err(&with.replace("mesh_scale = 2.5", &format!("mesh_scale = {bad}")));
            assert!(e.contains("mesh_scale must be a positive number"), "{bad}: {e}");
        }
        let e = err(&GOOD.replace("role = \"base\"", "role = \"base\"\nmesh_scale = 2"));
        assert!(e.contains("mesh_scale needs a mesh"), "{e}");
    }

    #[test]
    fn a_refused_value_is_a_typed_error_whose_message_names_file_object_and_key() {
        let e = parse_job(&GOOD.replace("mass_kg = 0.3", "mass_kg = -2"), Some(Path::new("j.toml"))).unwrap_err();
        assert!(
            matches!(&e, JobError::Invalid { problem: JobValueError::Object { name, problem: ObjectError::BadMass(m) }, .. } if name == "can" && *m == -2.0),
            "{e:?}"
        );
        assert_eq!(e.to_string(), "j.toml: object 'can': mass_kg must be a positive number of kilograms, got -2");
        let e = parse_job(&GOOD.replace("axis = [0, 0, 1], diameter = 66", "axis = [0, 0, 0], diameter = 66"), None).unwrap_err();
        assert!(
            matches!(&e, JobError::Invalid { problem: JobValueError::Object { problem: ObjectError::Shape(ShapeError::Degenerate { name: "axis", .. }), .. }, .. }),
            "{e:?}"
        );
        assert_eq!(e.to_string(), "<built-in job>: object 'can': shape axis [0.0, 0.0, 0.0] is degenerate: give a non-zero direction");
    }

    #[test]
    fn an_empty_job_is_refused() {
        assert!(err("  \n").contains("empty"));
    }

    /// Input that broke it: `axis = [0, 1e200, 0]` (a valid direction) failed inside a hidden
    /// temporary assembly ("multmatrix: zero scale").
    #[test]
    fn huge_and_tiny_directions_are_normalised_safely() {
        let j = parse_job(&GOOD.replace("axis = [0, 0, 1], diameter = 66", "axis = [0, 1e200, 0], diameter = 66"), None).unwrap();
        match &j.held().shape {
            Some(ShapeRequest::Given(ShapeSpec::Cylinder { axis, .. })) => assert_eq!(*axis, [0.0, 1.0, 0.0]),
            other => panic!("{other:?}"),
        }
        let j = parse_job(&GOOD.replace("axis = [0, 0, 1], diameter = 66", "axis = [1e-200, 1e-200, 0], diameter = 66"), None).unwrap();
        match &j.held().shape {
            Some(ShapeRequest::Given(ShapeSpec::Cylinder { axis, .. })) => assert!((axis[0] - 0.5f64.sqrt()).abs() < 1e-12, "{axis:?}"),
            other => panic!("{other:?}"),
        }
        let j = parse_job(&format!("gravity = [0, 0, -1e300]\n{GOOD}"), None).unwrap();
        assert_eq!(j.file.gravity, [0.0, 0.0, -1.0]);
    }

    /// Input that broke it: `sigma_max_mpa = 1e-9` gave a 19.5 m rod reported printable.
    #[test]
    fn absurd_material_values_are_refused() {
        for (key, v) in [("sigma_max_mpa", "1e-9"), ("sigma_max_mpa", "1e9"), ("density_g_cm3", "0.0001"), ("density_g_cm3", "1000")] {
            let e = err(&format!("{GOOD}\n[material]\n{key} = {v}\n"));
            assert!(e.contains(key) && e.contains("printable material"), "{key}={v}: {e}");
        }
        let e = err(&GOOD.replace("point = [0, 60, 0]", "point = [0, 1e200, 0]"));
        assert!(e.contains("farther than any printable part") && e.contains("can"), "{e}");
    }

    #[test]
    fn names_are_limited_in_length_and_to_printable_text() {
        let e = err(&GOOD.replace("name = \"can\"", &format!("name = \"{}\"", "x".repeat(201))));
        assert!(e.contains("201 characters") && e.len() < 300, "{e}");
        let e = err(&GOOD.replace("name = \"can\"", "name = \"a\\nb\""));
        assert!(e.contains("control character"), "{e}");
        assert!(parse_job(&GOOD.replace("name = \"can\"", "name = \"Grüße */ 日本\""), None).is_ok());
    }
}
