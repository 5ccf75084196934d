//! The machine-readable report (`report.json`) and its schema.
//!
//! Schema `autoconnect-report/1` (documented in the README): units, seed, per-stage timings,
//! warnings, the two objects, and per candidate its files, holders, rods, volume and checks.
//! Lengths mm, masses kg (printed mass g), forces N, torques N*m, stresses MPa, volumes mm^3.

use crate::rod::Rod;
use serde::Serialize;

/// Schema identifier written into every report.
pub const SCHEMA: &str = "autoconnect-report/1";

/// The units of every number in the report.
#[derive(Clone, Debug, Serialize)]
pub struct Units {
    /// "mm".
    pub length: &'static str,
    /// "kg".
    pub mass: &'static str,
    /// "N".
    pub force: &'static str,
    /// "N*m".
    pub torque: &'static str,
    /// "MPa".
    pub stress: &'static str,
    /// "mm^3".
    pub volume: &'static str,
    /// "ms".
    pub time: &'static str,
}

impl Default for Units {
    fn default() -> Self {
        Units { length: "mm", mass: "kg", force: "N", torque: "N*m", stress: "MPa", volume: "mm^3", time: "ms" }
    }
}

/// The whole report.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// Always [`SCHEMA`].
    pub schema: &'static str,
    /// Tool name and version.
    pub tool: String,
    /// Units of all numbers.
    pub units: Units,
    /// The job file (or `<built-in demo>`).
    pub job: String,
    /// Seed of every random choice.
    pub seed: u64,
    /// Safety factor s.
    pub safety_factor: f64,
    /// Unit gravity direction.
    pub gravity: [f64; 3],
    /// Rod material strength (MPa).
    pub sigma_max_mpa: f64,
    /// Wall-clock time per stage (ms), in pipeline order.
    pub timings_ms: serde_json::Map<String, serde_json::Value>,
    /// Notes the user should read (clamped tables, fewer candidates than asked, ...).
    pub warnings: Vec<String>,
    /// The two objects as placed.
    pub objects: Vec<ObjectEntry>,
    /// Candidates, best first.
    pub candidates: Vec<CandidateEntry>,
}

/// One object as placed.
#[derive(Clone, Debug, Serialize)]
pub struct ObjectEntry {
    /// Name.
    pub name: String,
    /// "held" or "base".
    pub role: String,
    /// "structured", "free_form" or "printed".
    pub kind: String,
    /// Labelled shape type, if any.
    pub shape: Option<String>,
    /// Mass (kg), held only.
    pub mass_kg: Option<f64>,
    /// Centre of mass (mm, world).
    pub center_of_mass: [f64; 3],
    /// Mesh bounding box in world mm: [min, max].
    pub bbox_mm: Option<[[f64; 3]; 2]>,
    /// Standard shapes found on the mesh (when detection ran), largest first; candidates'
    /// mechanical holders name the one they grip in `area`.
    pub detected_shapes: Vec<crate::detect::describe::ShapeEntry>,
}

/// One candidate design.
#[derive(Clone, Debug, Serialize)]
pub struct CandidateEntry {
    /// Id (`c01`...), also its folder name.
    pub id: String,
    /// Files, relative to the report.
    pub files: serde_json::Map<String, serde_json::Value>,
    /// Holder A (held side) then holder B (base side).
    pub holders: Vec<serde_json::Value>,
    /// The first rod.
    pub rod: Rod,
    /// Every rod (the first repeated).
    pub rods: Vec<Rod>,
    /// Printed volume of the whole connector (mm^3): measured on the rendered mesh when
    /// rendered, else the sum of the parts.
    pub volume_mm3: f64,
    /// Whether `volume_mm3` was measured on the final mesh.
    pub volume_measured: bool,
    /// Printed mass (g) at the job's material density.
    pub mass_g: f64,
    /// Smallest grip margin (grip / required) over mechanical holders, if any.
    pub grip_margin: Option<f64>,
    /// Normalised holdability of free-form shells, if any.
    pub holdability: Option<f64>,
    /// Checks of the final mesh (watertight, genus, triangles), when rendered.
    pub mesh_check: Option<serde_json::Value>,
}
