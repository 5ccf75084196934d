//! Print-ready output per candidate: the stage after rendering.
//!
//! [`prepare`] takes a candidate's rendered connector and writes what a maker prints and buys:
//!
//! * `cNN/parts/<name>.stl`: one file per printed part (a connected body, named from the holder
//!   library's data: `connector`, `toggle_clamp_lever`, `cam_pipe_clamp_lever`, split shell parts
//!   `shell_held_part2`, and a region that needs another material, `suction_cup` in TPU), each
//!   laid on the bed in the orientation with the least area needing support ([`crate::mesh::orient`]);
//! * `cNN/print.3mf`: every part as a named object (world-frame mesh, its material as a 3MF base
//!   material) whose build item's transform is that orientation, the parts side by side on a
//!   200 x 200 mm bed;
//! * in `report.json` (`candidates[].print`): the parts with their material, mass and support area
//!   before and after laying them flat, the bill of materials (hardware from `data/holders.toml`
//!   sized for the optimised arguments, and the printed parts), and, after [`slice_candidates`]
//!   with PrusaSlicer installed, the print time and filament per part and in total.
//!
//! Units: mm, mm², mm³, g, s.

pub mod bom;
pub mod estimate;
pub mod parts;

use crate::holders::{table, HolderKind};
use crate::mesh::io::{self, MeshError};
use crate::mesh::{check, orient, Mesh};
use crate::report::CandidateEntry;
use crate::scene::Settings;
use nalgebra::{Matrix4, Point3, Vector3};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

pub use bom::BomLine;
pub use estimate::{slice_candidates, PrintEstimate};

/// A part whose support area after laying it flat is above this (mm²) is sliced with supports.
pub const SUPPORT_NEEDED_MM2: f64 = 1.0;
/// Gap between parts on the build plate of `print.3mf` (mm).
pub const PLATE_GAP_MM: f64 = 5.0;
/// Centre of the build plate the parts of `print.3mf` are arranged around (PrusaSlicer's
/// default 200 x 200 mm bed), mm.
pub const PLATE_CENTRE_MM: [f64; 2] = [100.0, 100.0];

/// Why the print-ready output could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PrintError {
    /// A holder module could not be rendered alone or its data is inconsistent.
    #[error("{kind}: cannot make its print parts: {detail}")]
    Holder {
        /// Holder type.
        kind: String,
        /// What went wrong.
        detail: String,
    },
    /// A holder module alone could not be evaluated (its `.scad` or its `_anchor()` function).
    #[error("{kind}: cannot make its print parts: the module does not evaluate")]
    HolderScad {
        /// Holder type.
        kind: String,
        /// The evaluator's error.
        #[source]
        source: crate::render::lang::ScadError,
    },
    /// A holder module alone evaluated but its geometry could not be built.
    #[error("{kind}: cannot make its print parts: its geometry does not build")]
    HolderGeometry {
        /// Holder type.
        kind: String,
        /// The geometry builder's error.
        #[source]
        source: crate::render::geometry::GeometryError,
    },
    /// A region printed in another material could not be cut out of the connector.
    #[error("{kind}: cannot cut the {material} region out of the connector")]
    RegionCut {
        /// Holder type.
        kind: String,
        /// The region's material.
        material: String,
        /// The boolean's error.
        #[source]
        source: crate::manifold::ManifoldError,
    },
    /// The report entry lacks what is needed (a mechanical holder without its pose).
    #[error("candidate {id}: {detail}")]
    Entry {
        /// Candidate id.
        id: String,
        /// What is missing.
        detail: String,
    },
    /// A part could not be written or a split shell's part read back.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// The `parts/` folder could not be made.
    #[error("{0}: cannot make the parts folder")]
    Folder(PathBuf, #[source] std::io::Error),
}

/// A mechanical holder as placed in a candidate.
#[derive(Clone, Debug)]
pub struct HolderPlacement {
    /// The object it grips.
    pub object: String,
    /// Holder type.
    pub kind: HolderKind,
    /// Module arguments `(name, value)`: fit values, then parameters, in table order.
    pub arguments: Vec<(String, f64)>,
    /// Holder frame to world (mm).
    pub pose: Matrix4<f64>,
}

/// One printed part as written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrintedPart {
    /// Name (file stem and 3MF object name).
    pub name: String,
    /// The part laid flat, relative to the report (`cNN/parts/<name>.stl`).
    pub file: String,
    /// What it is.
    pub doc: String,
    /// Material to print it in.
    pub material: String,
    /// Volume (mm³), measured on the mesh.
    pub volume_mm3: f64,
    /// Mass (g) at the material's density (the job's `material.density_g_cm3` for the job's
    /// material).
    pub mass_g: f64,
    /// Triangles written.
    pub triangles: usize,
    /// Support as designed (world frame, +z up, resting on its lowest point).
    pub support_before: orient::SupportArea,
    /// Support laid flat as written.
    pub support_after: orient::SupportArea,
    /// True when it still needs support laid flat (more than 1 mm²); it is then sliced with
    /// supports.
    pub needs_support: bool,
    /// The world direction that points up on the bed.
    pub up: [f64; 3],
    /// World frame -> the part's file (rotation, then translation onto the bed), row-major 4x4.
    pub transform: [[f64; 4]; 4],
}

/// What [`prepare`] adds to a candidate in `report.json` (`candidates[].print`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrintReady {
    /// Every printed part, the body the rod joins first.
    pub parts: Vec<PrintedPart>,
    /// All parts as one 3MF, relative to the report.
    pub print_3mf: String,
    /// Hardware to buy, then the printed parts.
    pub bom: Vec<BomLine>,
    /// Mass per material (g), e.g. `{"PLA": 8.5}`.
    pub mass_g_by_material: std::collections::BTreeMap<String, f64>,
    /// PrusaSlicer's estimate, when it was run.
    pub estimate: Option<PrintEstimate>,
    /// What the maker should know (a lever that prints fused, two materials).
    pub warnings: Vec<String>,
}

/// The mechanical holders of a report entry, with their module arguments (fit, then
/// parameters, in the table's order) and poses.
pub fn placements(entry: &CandidateEntry) -> Result<Vec<HolderPlacement>, PrintError> {
    let missing = |detail: String| PrintError::Entry { id: entry.id.clone(), detail };
    let mut out = Vec::new();
    for h in entry.mechanical() {
        let (kind, object) = (h.kind, h.object.clone());
        let value = |name: &str| h.fit.0.iter().chain(&h.params.0).find(|(n, _)| n == name).map(|(_, v)| *v);
        let mut arguments = Vec::new();
        for name in table::spec(kind).argument_names() {
            let v = value(&name).ok_or_else(|| missing(format!("{} on '{object}' lacks argument {name}", kind.name())))?;
            arguments.push((name, v));
        }
        let rows = h.pose.ok_or_else(|| missing(format!("{} on '{object}' has no pose", kind.name())))?;
        let pose = Matrix4::from_fn(|i, j| rows[i][j]);
        out.push(HolderPlacement { object, kind, arguments, pose });
    }
    Ok(out)
}

/// The density (g/cm³) of `material`: the job's for the job's material, else the table's.
fn density(material: &str, job_material: &str, job_density: f64) -> f64 {
    if material == job_material {
        return job_density;
    }
    table::material(material).map(|m| m.density_g_cm3).unwrap_or(job_density)
}

/// The density (g/cm³) a part of `material` is printed at with the job's `settings`.
pub fn material_density(material: &str, settings: &Settings) -> f64 {
    density(material, &job_material_name(settings), settings.density_g_cm3)
}

/// The material name of the job's `[material]`: the table's material of that density (PLA at
/// the default 1.24 g/cm³), else `job material (<density> g/cm^3)`.
pub fn job_material_name(settings: &Settings) -> String {
    let d = settings.density_g_cm3;
    table::materials()
        .iter()
        .find(|m| (m.density_g_cm3 - d).abs() < 0.005)
        .map(|m| m.name.clone())
        .unwrap_or_else(|| format!("job material ({d} g/cm^3)"))
}

fn rows(m: &Matrix4<f64>) -> [[f64; 4]; 4] {
    let mut r = [[0.0; 4]; 4];
    for (i, row) in r.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            let v = m[(i, j)];
            *x = if v.abs() < 1e-15 { 0.0 } else { v };
        }
    }
    r
}

/// Loads the loose (separately printed) parts a report entry lists: split shell parts.
fn loose_parts(root: &Path, entry: &CandidateEntry) -> Result<Vec<(String, String, Mesh)>, PrintError> {
    let mut out = Vec::new();
    for (who, files) in [("held", &entry.files.shell_parts_held), ("base", &entry.files.shell_parts_base)] {
        for f in files.iter().filter(|f| f.ends_with(".stl")) {
            let mesh = io::load(&root.join(f))?;
            let name = Path::new(f).file_stem().and_then(|s| s.to_str()).unwrap_or("shell_part").to_string();
            out.push((name, format!("a further part of the shell on the {who} object, snapped on"), mesh));
        }
    }
    Ok(out)
}

/// Writes the print-ready files of one candidate (`root/<id>/parts/*.stl`, `root/<id>/print.3mf`)
/// from its rendered `connector` (world mm) and records them in `entry` (`files.parts`,
/// `files.print_3mf`, `print`). `root` is the output folder holding `lib/`; `settings` give the
/// material's density and `$fn`.
pub fn prepare(root: &Path, entry: &mut CandidateEntry, connector: &Mesh, settings: &Settings) -> Result<(), PrintError> {
    let holders = placements(entry)?;
    let loose = loose_parts(root, entry)?;
    let material = job_material_name(settings);
    let mut warnings = Vec::new();
    let rod_mid = entry.rods.first().map(|r| Point3::from((Vector3::from(r.from) + Vector3::from(r.to)) / 2.0));
    let named = parts::named_parts(&root.join("lib"), connector, &holders, &loose, rod_mid, &material, settings.fragments, &mut warnings)?;
    let dir = root.join(&entry.id).join("parts");
    std::fs::create_dir_all(&dir).map_err(|e| PrintError::Folder(dir.clone(), e))?;
    let mut printed = Vec::new();
    let mut laid: Vec<(orient::Orientation, f64)> = Vec::new();
    for p in &named {
        let o = orient::lay_flat(&p.mesh);
        let flat = p.mesh.transformed(&o.transform);
        let rel = format!("{}/parts/{}.stl", entry.id, p.name);
        io::save(&flat, &root.join(&rel), true)?;
        // Measured on the triangles the file holds, so the report and the file agree exactly.
        let written = crate::mesh::clean::for_writing(&flat);
        let rep = check::inspect(&written);
        let volume = rep.volume;
        let after = orient::support_area(&written, &Vector3::z());
        printed.push(PrintedPart {
            name: p.name.clone(),
            file: rel,
            doc: p.doc.clone(),
            material: p.material.clone(),
            volume_mm3: volume,
            mass_g: volume / 1000.0 * density(&p.material, &material, settings.density_g_cm3),
            triangles: rep.triangles,
            support_before: o.before,
            support_after: after,
            needs_support: after.overhang_mm2 > SUPPORT_NEEDED_MM2,
            up: o.up.into(),
            transform: rows(&o.transform),
        });
        laid.push((o, flat.bbox().size().x));
    }
    // print.3mf: the parts side by side along x around the plate's centre.
    let total: f64 = laid.iter().map(|(_, w)| w).sum::<f64>() + PLATE_GAP_MM * laid.len().saturating_sub(1) as f64;
    let mut x = PLATE_CENTRE_MM[0] - total / 2.0;
    let mut objects = Vec::new();
    for (p, (o, w)) in named.iter().zip(&laid) {
        let shift = Matrix4::new_translation(&Vector3::new(x + w / 2.0, PLATE_CENTRE_MM[1], 0.0));
        x += w + PLATE_GAP_MM;
        objects.push(io::ThreeMfObject { name: p.name.clone(), mesh: &p.mesh, transform: shift * o.transform, material: Some(p.material.clone()) });
    }
    let rel_3mf = format!("{}/print.3mf", entry.id);
    io::save_3mf_objects(&objects, &root.join(&rel_3mf), true)?;
    let mut bom = bom::hardware_lines(&holders, &mut warnings);
    bom.extend(bom::printed_lines(&printed));
    let mut by_material = std::collections::BTreeMap::new();
    for p in &printed {
        *by_material.entry(p.material.clone()).or_insert(0.0) += p.mass_g;
    }
    entry.files.parts = printed.iter().map(|p| p.file.clone()).collect();
    entry.files.print_3mf = Some(rel_3mf.clone());
    entry.print = Some(PrintReady { parts: printed, print_3mf: rel_3mf, bom, mass_g_by_material: by_material, estimate: None, warnings });
    Ok(())
}
