//! The report stage: the machine-readable `report.json`, typed, and its schema.
//!
//! Schema `autoconnect-report/1` (documented in the README): units, seed, per-stage timings,
//! warnings, the two objects, and per candidate its files, holders, rods, volume and checks.
//! Lengths mm, masses kg (printed mass g), forces N, torques N*m, stresses MPa, volumes mm^3.
//! The same types are read back by `pick` and the pictures ([`Report::load`]).

use crate::freeform::TargetKind;
use crate::holders::checks::CheckFailure;
use crate::holders::sides::SideDesign;
use crate::holders::HolderKind;
use crate::job::Role;
use crate::render::connectors::Connector;
use crate::rod::{Rod, RodPlan};
use crate::scene::{PlacedObject, Scene};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::path::{Path, PathBuf};

/// Schema identifier written into every report.
pub const SCHEMA: &str = "autoconnect-report/1";

/// The units of every number in the report.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Units {
    /// "mm".
    pub length: String,
    /// "kg".
    pub mass: String,
    /// "N".
    pub force: String,
    /// "N*m".
    pub torque: String,
    /// "MPa".
    pub stress: String,
    /// "mm^3".
    pub volume: String,
    /// "ms".
    pub time: String,
}

impl Default for Units {
    fn default() -> Self {
        let s = |x: &str| x.to_string();
        Units { length: s("mm"), mass: s("kg"), force: s("N"), torque: s("N*m"), stress: s("MPa"), volume: s("mm^3"), time: s("ms") }
    }
}

/// Names with values, in order, written as a JSON object (`{"wall_t": 3.1, ...}`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NamedValues(pub Vec<(String, f64)>);

impl Serialize for NamedValues {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

impl<'de> Deserialize<'de> for NamedValues {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let map = serde_json::Map::<String, serde_json::Value>::deserialize(d)?;
        map.into_iter()
            .map(|(k, v)| v.as_f64().map(|x| (k.clone(), x)).ok_or_else(|| serde::de::Error::custom(format!("{k}: not a number"))))
            .collect::<Result<Vec<_>, _>>()
            .map(NamedValues)
    }
}

/// The whole report.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Report {
    /// Always [`SCHEMA`].
    pub schema: String,
    /// Tool name and version.
    pub tool: String,
    /// Units of all numbers.
    pub units: Units,
    /// The job file (or `<built-in job>`).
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
    pub timings_ms: NamedValues,
    /// Notes the user should read (clamped tables, fewer candidates than asked, ...).
    pub warnings: Vec<String>,
    /// The two objects as placed.
    pub objects: Vec<ObjectEntry>,
    /// Candidates, best first.
    pub candidates: Vec<CandidateEntry>,
    /// Candidates that failed a check and were left out (`--only-valid`).
    #[serde(default)]
    pub dropped: Vec<DroppedCandidate>,
}

/// A candidate left out of the result because it failed a check (`--only-valid`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct DroppedCandidate {
    /// The id it had before ranking.
    pub id: String,
    /// Its holders' types, held side first (`"free_form + snap_pipe_clamp"`).
    pub design: String,
    /// Why it failed.
    pub failed_checks: Vec<FailedCheck>,
}

/// Why a report could not be read back.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The file could not be read.
    #[error("{0}: cannot read the report")]
    Io(PathBuf, #[source] std::io::Error),
    /// The file is not a report of this schema.
    #[error("{0}: not an {SCHEMA} report")]
    Parse(PathBuf, #[source] serde_json::Error),
}

impl Report {
    /// Reads `report.json` as written by `connect`.
    pub fn load(path: &Path) -> Result<Report, ReportError> {
        let text = std::fs::read_to_string(path).map_err(|e| ReportError::Io(path.to_path_buf(), e))?;
        serde_json::from_str(&text).map_err(|e| ReportError::Parse(path.to_path_buf(), e))
    }

    /// The report as pretty JSON with a final newline.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a report serialises") + "\n"
    }

    /// The candidate with this id.
    pub fn candidate(&self, id: &str) -> Option<&CandidateEntry> {
        self.candidates.iter().find(|c| c.id == id)
    }
}

/// One object as placed.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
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
    /// mechanical holders name the one they grip in `area`. Absent when detection did not run.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub detected_shapes: Vec<crate::detect::describe::ShapeEntry>,
}

/// The files of one candidate, relative to the report.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct CandidateFiles {
    /// The editable assembly (`cNN/assembly.scad`).
    pub assembly: String,
    /// Its OpenSCAD parameter set (`cNN/assembly.json`).
    pub parameters: String,
    /// The print-ready STL, when rendered.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stl: Option<String>,
    /// The print-ready 3MF, when rendered.
    #[serde(default, rename = "3mf", skip_serializing_if = "Option::is_none")]
    pub threemf: Option<String>,
    /// The held side's shell as a .scad polyhedron.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shell_held: Option<String>,
    /// The base side's shell as a .scad polyhedron.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shell_base: Option<String>,
    /// The mesh the held side's shell was grown on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_mesh_held: Option<String>,
    /// The mesh the base side's shell was grown on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_mesh_base: Option<String>,
    /// The further parts of a split held-side shell (STL and 3MF each).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub shell_parts_held: Vec<String>,
    /// The further parts of a split base-side shell.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub shell_parts_base: Vec<String>,
    /// Every printed part on its own, laid flat (`cNN/parts/NAME.stl`), when rendered.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub parts: Vec<String>,
    /// All parts on one build plate (`cNN/print.3mf`), when rendered.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub print_3mf: Option<String>,
}

impl CandidateFiles {
    /// The same files after the candidate's folder was renamed from `old` to `new`.
    pub fn renumbered(&self, old: &str, new: &str) -> CandidateFiles {
        let from = format!("{old}/");
        let fix = |p: &String| p.strip_prefix(&from).map_or_else(|| p.clone(), |rest| format!("{new}/{rest}"));
        let fix_opt = |p: &Option<String>| p.as_ref().map(fix);
        CandidateFiles {
            assembly: fix(&self.assembly),
            parameters: fix(&self.parameters),
            stl: fix_opt(&self.stl),
            threemf: fix_opt(&self.threemf),
            shell_held: fix_opt(&self.shell_held),
            shell_base: fix_opt(&self.shell_base),
            target_mesh_held: fix_opt(&self.target_mesh_held),
            target_mesh_base: fix_opt(&self.target_mesh_base),
            shell_parts_held: self.shell_parts_held.iter().map(fix).collect(),
            shell_parts_base: self.shell_parts_base.iter().map(fix).collect(),
            parts: self.parts.iter().map(fix).collect(),
            print_3mf: fix_opt(&self.print_3mf),
        }
    }
}

/// A check a candidate failed.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct FailedCheck {
    /// The check's stable name (`fits_labelled_shape`, `clear_of_objects`,
    /// `touches_gripped_surface`, `holders_placed`, `clear_of_shell_objects`, `final_mesh`).
    pub check: String,
    /// What failed, for a person.
    pub detail: String,
}

/// The report's form of a candidate's failed checks.
pub fn failed_checks(failures: &[CheckFailure]) -> Vec<FailedCheck> {
    failures.iter().map(|f| FailedCheck { check: f.check().to_string(), detail: f.to_string() }).collect()
}

/// `"free_form"` in a holder's `type`.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
pub enum FreeFormTag {
    /// The only value.
    #[serde(rename = "free_form")]
    FreeForm,
}

/// `"printed"` in a holder's `type`.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
pub enum PrintedTag {
    /// The only value.
    #[serde(rename = "printed")]
    Printed,
}

/// One side's holder in a candidate, as reported.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(untagged)]
#[allow(clippy::large_enum_variant)] // a few per candidate, read and written once
pub enum HolderReport {
    /// A free-form shell.
    FreeForm(FreeFormReport),
    /// The object itself, printed.
    Printed(PrintedReport),
    /// A mechanical holder from the library.
    Mechanical(MechanicalReport),
}

impl HolderReport {
    /// The object it holds.
    pub fn object(&self) -> &str {
        match self {
            HolderReport::FreeForm(h) => &h.object,
            HolderReport::Printed(h) => &h.object,
            HolderReport::Mechanical(h) => &h.object,
        }
    }

    /// The `type` as written: a holder type name, `free_form` or `printed`.
    pub fn type_name(&self) -> &'static str {
        match self {
            HolderReport::FreeForm(_) => "free_form",
            HolderReport::Printed(_) => "printed",
            HolderReport::Mechanical(h) => h.kind.name(),
        }
    }
}

/// A mechanical holder: its optimised parameters and what it grips with.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct MechanicalReport {
    /// The object it grips.
    pub object: String,
    /// Holder type.
    #[serde(rename = "type")]
    pub kind: HolderKind,
    /// Fit arguments (mm) from the object's shape.
    pub fit: NamedValues,
    /// Optimised design parameters.
    pub params: NamedValues,
    /// V(x), the analytic printed volume (mm^3).
    pub volume_mm3: f64,
    /// Interpolated grip force (N), at most the largest in the holder's grip table.
    pub grip_force_n: f64,
    /// s*m*g (N).
    pub required_force_n: f64,
    /// Interpolated grip torque (N*m), at most the largest in the holder's grip table.
    pub grip_torque_nm: f64,
    /// s*l*m*g (N*m).
    pub required_torque_nm: f64,
    /// l: distance from the held centre of mass to the holder's rotation axis (mm).
    #[serde(default)]
    pub lever_arm_mm: f64,
    /// The detected shape it grips (an `id` of the object's `detected_shapes`); absent on a
    /// labelled shape.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub area: Option<String>,
    /// The target lay outside the grip table and was clamped, or the interpolated grip exceeded
    /// the table's largest and was capped to it (the warnings say which).
    pub clamped: bool,
    /// Notes (clamping).
    pub warnings: Vec<String>,
    /// Holder frame -> world (mm), row-major 4x4, as placed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose: Option<[[f64; 4]; 4]>,
}

/// A free-form shell: where it was grown and how well it holds.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct FreeFormReport {
    /// The object it holds.
    pub object: String,
    /// Always `free_form`.
    #[serde(rename = "type")]
    pub kind: FreeFormTag,
    /// The surface it was grown on.
    pub target: TargetKind,
    /// That surface as a file (world mm).
    pub target_mesh: String,
    /// Covered triangles (0-based into `target_mesh`).
    pub triangles: Vec<usize>,
    /// Certified lower bound of the normalised holdability Hbar of the grown shell.
    pub holdability: f64,
    /// Upper bound of the certified bracket on the normalised holdability.
    pub holdability_upper: f64,
    /// The allowed unit twist attaining the upper bound: the direction the shell holds least
    /// (unit-box frame, omega first).
    pub weakest_twist: [f64; 6],
    /// Certified lower bound of the finished solid's holdability (the object triangles it touches).
    pub solid_holdability: Option<f64>,
    /// Upper bound of the finished solid's bracket.
    pub solid_holdability_upper: Option<f64>,
    /// Wall time (ms) of the shell's growth, its certified stopping probes included (a timing:
    /// varies between runs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub growth_ms: Option<f64>,
    /// Wall time (ms) of the final holdability bracket (a timing).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bracket_ms: Option<f64>,
    /// How the solid was made at print resolution (grid, triangles, decimation deviation, time).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solid: Option<crate::freeform::thicken::SolidStats>,
    /// Free motions kept free (unit-box frame, omega first).
    pub free_motions: Vec<[f64; 6]>,
    /// The triangle growth started from.
    pub seed_triangle: usize,
    /// Growth weights `[w1, w2, w3]`.
    pub weights: [f64; 3],
    /// Printed parts (1 unless split).
    pub parts: usize,
    /// The further parts' files (STL and 3MF each).
    pub part_files: Vec<String>,
    /// The direction each further part comes off.
    pub part_removal_directions: Vec<[f64; 3]>,
    /// The direction the rod's part comes off (split shells only).
    pub removal_direction: Option<[f64; 3]>,
    /// Printed volume of the rod's part (mm^3).
    pub volume_mm3: f64,
    /// Wall thickness (mm).
    pub thickness_mm: f64,
    /// Gap to the object (mm).
    pub clearance_mm: f64,
}

/// A printed object fused to the rod.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PrintedReport {
    /// The object.
    pub object: String,
    /// Always `printed`.
    #[serde(rename = "type")]
    pub kind: PrintedTag,
    /// Its printed volume (mm^3).
    pub volume_mm3: f64,
}

/// Checks of a candidate's final mesh.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct MeshCheck {
    /// Closed and manifold.
    pub watertight: bool,
    /// Watertight, consistently oriented, positive volume.
    pub printable: bool,
    /// Genus.
    pub genus: i64,
    /// Connected components.
    pub components: usize,
    /// Triangles.
    pub triangles: usize,
    /// The fused connector keeps clear of every object a shell holds and frees its way out.
    pub clear_of_shell_objects: bool,
}

/// One candidate design.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct CandidateEntry {
    /// Id (`c01`...), also its folder name.
    pub id: String,
    /// Files, relative to the report.
    pub files: CandidateFiles,
    /// Holder A (held side) then holder B (base side).
    pub holders: Vec<HolderReport>,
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
    pub mesh_check: Option<MeshCheck>,
    /// True only when the final mesh was checked against both objects and every check passed.
    #[serde(default)]
    pub valid: bool,
    /// The checks that failed (empty for a valid candidate).
    #[serde(default)]
    pub failed_checks: Vec<FailedCheck>,
    /// Print-ready output, when rendered: parts laid flat, bill of materials, print estimate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub print: Option<crate::print::PrintReady>,
}

impl CandidateEntry {
    /// The mechanical holders.
    pub fn mechanical(&self) -> impl Iterator<Item = &MechanicalReport> {
        self.holders.iter().filter_map(|h| match h {
            HolderReport::Mechanical(m) => Some(m),
            _ => None,
        })
    }

    /// The free-form shells.
    pub fn free_form(&self) -> impl Iterator<Item = &FreeFormReport> {
        self.holders.iter().filter_map(|h| match h {
            HolderReport::FreeForm(f) => Some(f),
            _ => None,
        })
    }
}

/// The report entry of one side's holder; `side` 0 is the held side (A), 1 the base (B).
pub fn holder_report(object: &PlacedObject, side: usize, design: &SideDesign, files: &CandidateFiles) -> HolderReport {
    let name = object.name.clone();
    match design {
        SideDesign::Mechanical { design: d, area, pose, .. } => HolderReport::Mechanical(MechanicalReport {
            area: area.clone(),
            object: name,
            kind: d.kind,
            fit: NamedValues(d.fit.clone()),
            params: NamedValues(d.params.clone()),
            volume_mm3: d.volume_mm3,
            grip_force_n: d.grip_force_n,
            required_force_n: d.required_force_n,
            grip_torque_nm: d.grip_torque_nm,
            required_torque_nm: d.required_torque_nm,
            lever_arm_mm: d.lever_arm_mm,
            clamped: d.clamped,
            warnings: d.warnings.clone(),
            pose: Some(std::array::from_fn(|r| std::array::from_fn(|c| pose[(r, c)]))),
        }),
        SideDesign::Shell(s) => {
            let (target_mesh, part_files) = if side == 0 {
                (&files.target_mesh_held, &files.shell_parts_held)
            } else {
                (&files.target_mesh_base, &files.shell_parts_base)
            };
            let split = !s.extra_parts.is_empty();
            HolderReport::FreeForm(FreeFormReport {
                object: name,
                kind: FreeFormTag::FreeForm,
                target: s.shell.target,
                target_mesh: target_mesh.clone().unwrap_or_default(),
                triangles: s.shell.triangles.clone(),
                holdability: s.shell.holdability,
                holdability_upper: s.shell.holdability_upper,
                weakest_twist: s.shell.weakest_twist,
                solid_holdability: s.shell.solid_holdability.map(|h| h.lower),
                solid_holdability_upper: s.shell.solid_holdability.map(|h| h.upper),
                growth_ms: Some(s.shell.growth_ms),
                bracket_ms: Some(s.shell.bracket_ms),
                solid: Some(s.stats.clone()),
                free_motions: s.shell.free_motions.clone(),
                seed_triangle: s.shell.seed_triangle,
                weights: s.shell.weights,
                parts: 1 + s.extra_parts.len(),
                part_files: part_files.clone(),
                part_removal_directions: s.extra_parts.iter().map(|p| p.removal.into()).collect(),
                removal_direction: split.then(|| s.removal.into()),
                volume_mm3: s.solid.volume(),
                thickness_mm: object.shell.thickness_mm,
                clearance_mm: object.shell.clearance_mm,
            })
        }
        SideDesign::Printed { mesh } => HolderReport::Printed(PrintedReport { object: name, kind: PrintedTag::Printed, volume_mm3: mesh.volume() }),
    }
}

/// Smallest grip margin (grip / required, force and torque) over the mechanical holders.
fn grip_margin(sides: [&SideDesign; 2]) -> Option<f64> {
    sides
        .iter()
        .filter_map(|s| match s {
            SideDesign::Mechanical { design, .. } => {
                let torque = if design.required_torque_nm > 1e-12 { design.grip_torque_nm / design.required_torque_nm } else { f64::INFINITY };
                Some((design.grip_force_n / design.required_force_n).min(torque))
            }
            _ => None,
        })
        .reduce(f64::min)
}

/// The report entry of one candidate: its files, holders, rods, volume (measured on the
/// connector when it was rendered, else the sum of the parts), mass and checks.
pub fn candidate_entry(
    scene: &Scene,
    id: &str,
    files: &CandidateFiles,
    sides: [&SideDesign; 2],
    rods: &RodPlan,
    connector: Option<&Connector>,
    failures: &[CheckFailure],
) -> CandidateEntry {
    let objects = [&scene.held, &scene.base];
    let mut files = files.clone();
    if connector.is_some() {
        files.stl = Some(format!("{id}/connector.stl"));
        files.threemf = Some(format!("{id}/connector.3mf"));
    }
    let holders = (0..2).map(|i| holder_report(objects[i], i, sides[i], &files)).collect();
    let parts_volume = sides.iter().map(|s| s.volume()).sum::<f64>()
        + rods.rods.iter().map(|r| std::f64::consts::PI * r.radius_mm * r.radius_mm * r.length_mm).sum::<f64>();
    let volume_mm3 = connector.map_or(parts_volume, |c| c.report.volume);
    let holdability = sides
        .iter()
        .filter_map(|s| match s {
            SideDesign::Shell(sh) => Some(sh.shell.holdability),
            _ => None,
        })
        .reduce(f64::min);
    CandidateEntry {
        id: id.to_string(),
        files,
        holders,
        rod: rods.rods[0].clone(),
        rods: rods.rods.clone(),
        volume_mm3,
        volume_measured: connector.is_some(),
        mass_g: volume_mm3 / 1000.0 * scene.settings.density_g_cm3,
        grip_margin: grip_margin(sides),
        holdability,
        mesh_check: connector.map(|c| MeshCheck {
            watertight: c.report.watertight(),
            printable: c.report.printable(),
            genus: c.report.genus,
            components: c.report.components,
            triangles: c.report.triangles,
            clear_of_shell_objects: c.clear_of_shell_objects(),
        }),
        valid: connector.is_some() && failures.is_empty(),
        failed_checks: failed_checks(failures),
        print: None,
    }
}

/// The report entry of a placed object.
pub fn object_entry(o: &PlacedObject) -> ObjectEntry {
    ObjectEntry {
        name: o.name.clone(),
        role: if o.role == Role::Held { "held".into() } else { "base".into() },
        kind: if o.printed {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A report as `autoconnect-report/1` has been written (one candidate of each holder kind),
    /// read into the typed report and written again: the same JSON.
    #[test]
    fn a_written_report_round_trips_through_the_typed_report() {
        let text = r#"{
  "schema": "autoconnect-report/1", "tool": "autoconnect 0.1.0",
  "units": {"length": "mm", "mass": "kg", "force": "N", "torque": "N*m", "stress": "MPa", "volume": "mm^3", "time": "ms"},
  "job": "jobs/x.toml", "seed": 7, "safety_factor": 5.0, "gravity": [0.0, 0.0, -1.0], "sigma_max_mpa": 25.0,
  "timings_ms": {"scene": 1.5, "holders": 20.0},
  "warnings": ["w"],
  "objects": [{"name": "mug", "role": "held", "kind": "free_form", "shape": null, "mass_kg": 0.3,
               "center_of_mass": [0.0, 0.0, 5.0], "bbox_mm": [[-1.0, -1.0, 0.0], [1.0, 1.0, 9.0]]}],
  "candidates": [{
    "id": "c01",
    "files": {"shell_parts_held": ["c01/shell_held_part2.stl"], "shell_held": "c01/shell_held.scad",
              "target_mesh_held": "c01/target_held.obj", "assembly": "c01/assembly.scad",
              "parameters": "c01/assembly.json", "stl": "c01/connector.stl", "3mf": "c01/connector.3mf",
              "parts": ["c01/parts/connector.stl", "c01/parts/toggle_clamp_lever.stl"], "print_3mf": "c01/print.3mf"},
    "holders": [
      {"object": "mug", "type": "free_form", "target": "convexhull", "target_mesh": "c01/target_held.obj",
       "triangles": [1, 2], "holdability": 0.12, "holdability_upper": 0.125,
       "weakest_twist": [0.0, 0.0, 0.0, 1.0, 0.0, 0.0], "solid_holdability": 0.11, "solid_holdability_upper": 0.115, "free_motions": [[0.0, 0.0, 0.0, 0.0, 0.0, 1.0]],
       "seed_triangle": 1, "weights": [1.0, 0.5, 0.2], "parts": 2, "part_files": ["c01/shell_held_part2.stl"],
       "part_removal_directions": [[1.0, 0.0, 0.0]], "removal_direction": [-1.0, 0.0, 0.0],
       "volume_mm3": 100.0, "thickness_mm": 3.0, "clearance_mm": 0.2},
      {"object": "arm", "type": "toggle_clamp", "fit": {"thickness": 30.0}, "params": {"jaw_t": 4.0, "depth": 20.0},
       "volume_mm3": 50.0, "grip_force_n": 30.0, "required_force_n": 14.7, "grip_torque_nm": 1.0,
       "required_torque_nm": 0.5, "lever_arm_mm": 70.0, "clamped": false, "warnings": [],
       "pose": [[1.0, 0.0, 0.0, 5.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]}
    ],
    "rod": {"from": [0.0, 0.0, 0.0], "to": [0.0, 1.0, 0.0], "radius_mm": 3.0, "required_radius_mm": 2.5, "length_mm": 1.0},
    "rods": [{"from": [0.0, 0.0, 0.0], "to": [0.0, 1.0, 0.0], "radius_mm": 3.0, "required_radius_mm": 2.5, "length_mm": 1.0}],
    "volume_mm3": 150.0, "volume_measured": true, "mass_g": 0.186, "grip_margin": 2.0, "holdability": 0.12,
    "mesh_check": {"watertight": true, "printable": true, "genus": 1, "components": 1, "triangles": 100, "clear_of_shell_objects": true},
    "valid": true, "failed_checks": [],
    "print": {
      "parts": [{"name": "connector", "file": "c01/parts/connector.stl", "doc": "the body the rod joins", "material": "PLA",
                 "volume_mm3": 140.0, "mass_g": 0.17, "triangles": 90,
                 "support_before": {"overhang_mm2": 12.0, "bed_contact_mm2": 0.0, "height_mm": 30.0},
                 "support_after": {"overhang_mm2": 0.0, "bed_contact_mm2": 40.0, "height_mm": 9.0},
                 "needs_support": false, "up": [0.0, 0.0, 1.0],
                 "transform": [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 2.0], [0.0, 0.0, 0.0, 1.0]]}],
      "print_3mf": "c01/print.3mf",
      "bom": [{"kind": "hardware", "item": "M3 socket head screw", "qty": 1, "size": "30 mm long", "used_for": "toggle_clamp on 'arm'", "note": "pivot"}],
      "mass_g_by_material": {"PLA": 0.17},
      "estimate": {"slicer": "PrusaSlicer", "parts": [{"part": "connector", "supports": false, "print_time_s": 600.0,
                   "print_time_text": "10m", "filament_mm": 100.0, "filament_g": 0.3}],
                   "total_time_s": 600.0, "filament_g_by_material": {"PLA": 0.3}, "failures": []},
      "warnings": []
    }
  }, {
    "id": "c02",
    "files": {"assembly": "c02/assembly.scad", "parameters": "c02/assembly.json"},
    "holders": [{"object": "bunny", "type": "printed", "volume_mm3": 10.0},
                {"object": "window", "type": "suction_cup", "fit": {}, "params": {"cup_d": 40.0}, "volume_mm3": 5.0,
                 "grip_force_n": 30.0, "required_force_n": 14.7, "grip_torque_nm": 1.0, "required_torque_nm": 0.5,
                 "lever_arm_mm": 12.5, "area": "d2", "clamped": true, "warnings": ["clamped"]}],
    "rod": {"from": [0.0, 0.0, 0.0], "to": [0.0, 1.0, 0.0], "radius_mm": 3.0, "required_radius_mm": 2.5, "length_mm": 1.0},
    "rods": [],
    "volume_mm3": 15.0, "volume_measured": false, "mass_g": 0.0186, "grip_margin": null, "holdability": null, "mesh_check": null,
    "valid": false, "failed_checks": [{"check": "final_mesh", "detail": "not rendered"}]
  }],
  "dropped": [{"id": "c03", "design": "free_form + toggle_clamp",
               "failed_checks": [{"check": "clear_of_objects", "detail": "the rod cuts 1.00 mm into 'mug'"}]}]
}"#;
        let original: serde_json::Value = serde_json::from_str(text).unwrap();
        let typed: Report = serde_json::from_str(text).unwrap();
        assert!(matches!(typed.candidates[0].holders[0], HolderReport::FreeForm(_)));
        assert!(matches!(typed.candidates[0].holders[1], HolderReport::Mechanical(_)));
        assert!(matches!(typed.candidates[1].holders[0], HolderReport::Printed(_)));
        assert_eq!(typed.candidates[0].holders[1].type_name(), "toggle_clamp");
        let again: serde_json::Value = serde_json::from_str(&typed.to_json()).unwrap();
        assert_eq!(again, original);
    }
}
