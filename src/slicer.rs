//! Print estimates from PrusaSlicer (the `prusa-slicer` binary, run headless).
//!
//! [`slice_estimate`] first asks `prusa-slicer --info <mesh>` whether the mesh is manifold
//! (`manifold = yes/no`, `open_edges = N`), then slices it with
//! `prusa-slicer --export-gcode --output <tmp>.gcode <mesh>` using PrusaSlicer's built-in
//! defaults (0.15 mm layers, 20 % infill, 1.75 mm PLA) plus a PLA density so the mass is filled
//! in, and reads the estimates from the G-code's closing comments
//! (`; estimated printing time (normal mode) = 13m 45s`, `; filament used [mm] = ...`,
//! `[cm3]`, `[g]`). PrusaSlicer exits 0 even for some failures, so a missing G-code file or
//! missing estimate lines are errors too.

use std::path::Path;
use std::process::Command;

/// The binary that is run.
pub const PRUSA_SLICER: &str = "prusa-slicer";

/// PLA density used for the mass estimate, g/cm^3.
pub const PLA_DENSITY_G_CM3: f64 = 1.24;

/// What PrusaSlicer estimates for printing one mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct SliceEstimate {
    /// Estimated printing time, seconds (normal mode).
    pub print_time_s: f64,
    /// The time as PrusaSlicer wrote it, e.g. `1h 2m 3s`.
    pub print_time_text: String,
    /// Filament length, mm.
    pub filament_mm: f64,
    /// Filament volume, cm^3.
    pub filament_cm3: f64,
    /// Filament mass, g (at [`PLA_DENSITY_G_CM3`] unless another density was given).
    pub filament_g: f64,
    /// PrusaSlicer's verdict from `--info` (`manifold = yes`).
    pub manifold: bool,
    /// Open (boundary) edges reported by `--info`, when it reported any.
    pub open_edges: Option<u64>,
    /// Mesh volume reported by `--info`, mm^3 (in the file's units cubed).
    pub mesh_volume_mm3: Option<f64>,
    /// Warnings PrusaSlicer printed while slicing (e.g. empty layers), one per line.
    pub warnings: Vec<String>,
}

/// Why slicing failed.
#[derive(Debug, thiserror::Error)]
pub enum SlicerError {
    /// The binary could not be started.
    #[error("cannot run {PRUSA_SLICER}: {0}; install PrusaSlicer (Debian: apt-get install prusa-slicer) or skip slicing")]
    NotInstalled(std::io::Error),
    /// The mesh file does not exist.
    #[error("{0}: no such mesh file; write the STL/3MF/OBJ first")]
    NoMesh(String),
    /// PrusaSlicer could not read or slice the mesh.
    #[error("{PRUSA_SLICER} failed on {mesh}: {message}; check the mesh (watertight, in mm, not empty) with `autoconnect check`")]
    Failed {
        /// The mesh file.
        mesh: String,
        /// PrusaSlicer's own words (its last error lines).
        message: String,
    },
    /// The G-code came out without the estimate comments.
    #[error("{PRUSA_SLICER} wrote G-code for {mesh} without an estimate line `{missing}`; this PrusaSlicer version may format its summary differently")]
    NoEstimate {
        /// The mesh file.
        mesh: String,
        /// The comment that was not found.
        missing: MissingEstimate,
    },
    /// The G-code PrusaSlicer wrote could not be read back.
    #[error("cannot read the G-code {PRUSA_SLICER} wrote for {mesh}")]
    Gcode {
        /// The mesh file.
        mesh: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A temporary folder could not be made.
    #[error("cannot create a temporary folder for the G-code: {0}")]
    Temp(std::io::Error),
}

/// An estimate comment missing from PrusaSlicer's G-code (or one whose value does not read),
/// shown as the line that was looked for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum MissingEstimate {
    /// No print time line.
    #[error("; estimated printing time (normal mode) = ...")]
    PrintTime,
    /// The print time is not in `1d 2h 3m 4s` form.
    #[error("; estimated printing time (normal mode) = <d h m s>")]
    PrintTimeFormat,
    /// No filament length line.
    #[error("; filament used [mm] = ...")]
    FilamentMm,
    /// No filament volume line.
    #[error("; filament used [cm3] = ...")]
    FilamentCm3,
    /// No filament mass line.
    #[error("; filament used [g] = ...")]
    FilamentG,
}

/// True when `prusa-slicer` can be started (`--help` exits cleanly).
pub fn prusa_slicer_available() -> bool {
    Command::new(PRUSA_SLICER)
        .arg("--help")
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
}

/// Slices `mesh_path` with PrusaSlicer's defaults and PLA density; see the module docs.
pub fn slice_estimate(mesh_path: &Path) -> Result<SliceEstimate, SlicerError> {
    slice_estimate_with(mesh_path, PLA_DENSITY_G_CM3)
}

/// Lines PrusaSlicer prints on stdout/stderr minus its logging noise (`[trace]`, progress).
fn meaningful_lines(out: &std::process::Output) -> Vec<String> {
    let mut v = Vec::new();
    for bytes in [&out.stdout, &out.stderr] {
        for l in String::from_utf8_lossy(bytes).lines() {
            let t = l.trim();
            let progress = t.split_once(" => ").is_some_and(|(n, _)| n.chars().all(|c| c.is_ascii_digit()));
            if t.is_empty() || t.contains("[trace]") || t.contains("[info]") || progress {
                continue;
            }
            v.push(t.to_string());
        }
    }
    v
}

/// Like [`slice_estimate`] with filament density `density_g_cm3` for the mass.
pub fn slice_estimate_with(mesh_path: &Path, density_g_cm3: f64) -> Result<SliceEstimate, SlicerError> {
    slice_with(mesh_path, &SliceSettings { density_g_cm3, supports: false })
}

/// What [`slice_with`] changes from PrusaSlicer's defaults.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SliceSettings {
    /// Filament density for the mass estimate, g/cm^3.
    pub density_g_cm3: f64,
    /// Generate support material (`--support-material`: PrusaSlicer's automatic supports under
    /// overhangs).
    pub supports: bool,
}

/// Slices `mesh_path` with PrusaSlicer's defaults changed by `settings`; see the module docs.
pub fn slice_with(mesh_path: &Path, settings: &SliceSettings) -> Result<SliceEstimate, SlicerError> {
    let density_g_cm3 = settings.density_g_cm3;
    let shown = mesh_path.display().to_string();
    if !mesh_path.is_file() {
        return Err(SlicerError::NoMesh(shown));
    }
    let failed = |message: String| SlicerError::Failed { mesh: shown.clone(), message };
    let tmp = tempfile::tempdir().map_err(SlicerError::Temp)?;
    let datadir = tmp.path().join("config");

    // 1. --info: manifold verdict and mesh statistics.
    let sections = info_in(mesh_path, &datadir)?;
    let field = |k: &str| sections.iter().find_map(|s| s.get(k).cloned());
    if sections.iter().any(|s| !s.contains_key("manifold")) {
        return Err(failed("it printed no manifold verdict".into()));
    }
    // Manifold only when every object is.
    let manifold = if sections.iter().all(|s| s["manifold"] == "yes") { "yes" } else { "no" };
    let open_edges = field("open_edges").and_then(|v| v.parse().ok());
    let mesh_volume_mm3 = Some(sections.iter().filter_map(|s| s.get("volume").and_then(|v| v.parse::<f64>().ok())).sum::<f64>())
        .filter(|_| field("volume").is_some());

    // 2. Slice.
    let gcode = tmp.path().join("out.gcode");
    let density = if density_g_cm3.is_finite() && density_g_cm3 > 0.0 { density_g_cm3 } else { PLA_DENSITY_G_CM3 };
    let out = Command::new(PRUSA_SLICER)
        .args(["--loglevel", "2", "--datadir"])
        .arg(&datadir)
        .arg("--filament-density")
        .arg(format!("{density}"))
        .args(if settings.supports { &["--support-material"][..] } else { &[][..] })
        .arg("--export-gcode")
        .arg("--output")
        .arg(&gcode)
        .arg(mesh_path)
        .output()
        .map_err(SlicerError::NotInstalled)?;
    let lines = meaningful_lines(&out);
    if !out.status.success() || !gcode.is_file() {
        let msg = if lines.is_empty() { format!("exit status {}", out.status) } else { lines.join(" | ") };
        return Err(failed(msg));
    }
    let text = std::fs::read_to_string(&gcode).map_err(|source| SlicerError::Gcode { mesh: shown.clone(), source })?;
    let mut est = parse_gcode_summary(&text).map_err(|missing| SlicerError::NoEstimate { mesh: shown.clone(), missing })?;
    est.manifold = manifold == "yes";
    est.open_edges = open_edges;
    est.mesh_volume_mm3 = mesh_volume_mm3;
    est.warnings = lines
        .into_iter()
        .filter(|l| !l.starts_with("Slicing result exported"))
        .map(|l| l.trim_start_matches("print warning:").trim().to_string())
        .filter(|l| !l.is_empty())
        .collect();
    Ok(est)
}

/// One object's section of `prusa-slicer --info`: its `key = value` lines (`manifold`,
/// `number_of_facets`, `number_of_parts`, `volume`, `open_edges`, `degenerate_facets`,
/// `facets_removed`, ...).
pub type InfoSection = std::collections::BTreeMap<String, String>;

/// What `prusa-slicer --info MESH` says about a mesh, one section per object it loaded.
pub fn info(mesh_path: &Path) -> Result<Vec<InfoSection>, SlicerError> {
    let tmp = tempfile::tempdir().map_err(SlicerError::Temp)?;
    info_in(mesh_path, &tmp.path().join("config"))
}

fn info_in(mesh_path: &Path, datadir: &Path) -> Result<Vec<InfoSection>, SlicerError> {
    let shown = mesh_path.display().to_string();
    if !mesh_path.is_file() {
        return Err(SlicerError::NoMesh(shown));
    }
    let out = Command::new(PRUSA_SLICER)
        .args(["--loglevel", "1", "--datadir"])
        .arg(datadir)
        .arg("--info")
        .arg(mesh_path)
        .output()
        .map_err(SlicerError::NotInstalled)?;
    let text = String::from_utf8_lossy(&out.stdout);
    let mut sections: Vec<InfoSection> = Vec::new();
    for l in text.lines() {
        let t = l.trim();
        if t.starts_with('[') && t.ends_with(']') {
            sections.push(InfoSection::new());
        } else if let Some((a, b)) = t.split_once('=') {
            if sections.is_empty() {
                sections.push(InfoSection::new());
            }
            sections.last_mut().expect("one section").insert(a.trim().to_string(), b.trim().to_string());
        }
    }
    sections.retain(|s| !s.is_empty());
    if sections.is_empty() {
        let lines = meaningful_lines(&out);
        return Err(SlicerError::Failed {
            mesh: shown,
            message: if lines.is_empty() { "it printed no mesh information".into() } else { lines.join(" | ") },
        });
    }
    Ok(sections)
}

/// Parses `1d 2h 3m 4s` (any subset, in this order) into seconds.
pub fn parse_duration(s: &str) -> Option<f64> {
    let mut total = 0.0;
    let mut any = false;
    for part in s.split_whitespace() {
        let (n, unit) = part.split_at(part.find(|c: char| !c.is_ascii_digit() && c != '.')?);
        let n: f64 = n.parse().ok()?;
        total += n * match unit {
            "d" => 86400.0,
            "h" => 3600.0,
            "m" => 60.0,
            "s" => 1.0,
            _ => return None,
        };
        any = true;
    }
    any.then_some(total)
}

/// Reads the estimate comments from PrusaSlicer G-code; the error names the first one missing.
/// `manifold`, `open_edges` and `warnings` are left at their defaults.
pub fn parse_gcode_summary(gcode: &str) -> Result<SliceEstimate, MissingEstimate> {
    let mut time = None;
    let (mut mm, mut cm3, mut g) = (None, None, None);
    for l in gcode.lines().rev() {
        let Some(rest) = l.strip_prefix("; ") else { continue };
        let Some((k, v)) = rest.split_once(" = ") else { continue };
        let v = v.trim();
        match k.trim() {
            "estimated printing time (normal mode)" => time = Some(v.to_string()),
            "filament used [mm]" => mm = v.parse::<f64>().ok(),
            "filament used [cm3]" => cm3 = v.parse::<f64>().ok(),
            "filament used [g]" | "total filament used [g]" if g.is_none() => g = v.parse::<f64>().ok(),
            _ => {}
        }
        if time.is_some() && mm.is_some() && cm3.is_some() && g.is_some() {
            break;
        }
    }
    let t = time.ok_or(MissingEstimate::PrintTime)?;
    let secs = parse_duration(&t).ok_or(MissingEstimate::PrintTimeFormat)?;
    Ok(SliceEstimate {
        print_time_s: secs,
        print_time_text: t,
        filament_mm: mm.ok_or(MissingEstimate::FilamentMm)?,
        filament_cm3: cm3.ok_or(MissingEstimate::FilamentCm3)?,
        filament_g: g.ok_or(MissingEstimate::FilamentG)?,
        manifold: false,
        open_edges: None,
        mesh_volume_mm3: None,
        warnings: Vec::new(),
    })
}

/// After `pick`: prints PrusaSlicer's print time and filament estimate for `mesh` and whether
/// it reads the mesh as manifold, or says why it was skipped. Returns the estimate.
pub fn report_slice(mesh: &Path) -> Option<SliceEstimate> {
    if !prusa_slicer_available() {
        eprintln!("prusa-slicer is not installed: no print estimate (apt-get install prusa-slicer)");
        return None;
    }
    match slice_estimate(mesh) {
        Ok(e) => {
            eprintln!(
                "PrusaSlicer: {} ({:.0} s), filament {:.0} mm = {:.1} g; manifold: {}",
                e.print_time_text,
                e.print_time_s,
                e.filament_mm,
                e.filament_g,
                if e.manifold { "yes" } else { "NO" }
            );
            for w in &e.warnings {
                eprintln!("PrusaSlicer warning: {w}");
            }
            Some(e)
        }
        Err(err) => {
            eprintln!("PrusaSlicer could not slice {}: {err}", mesh.display());
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_in_prusa_format_become_seconds() {
        assert_eq!(parse_duration("13m 45s"), Some(825.0));
        assert_eq!(parse_duration("1d 2h 0m 5s"), Some(93605.0));
        assert_eq!(parse_duration("soon"), None);
        assert_eq!(parse_duration(""), None);
    }

    #[test]
    fn the_summary_comments_are_read_and_a_missing_one_is_named() {
        let g = "G1 X1\n; filament used [mm] = 1491.16\n; filament used [cm3] = 3.59\n\
                 ; filament used [g] = 4.45\n; total filament used [g] = 4.45\n\
                 ; estimated printing time (normal mode) = 1h 13m 45s\n";
        let e = parse_gcode_summary(g).unwrap();
        assert_eq!(e.print_time_s, 3600.0 + 825.0);
        assert_eq!((e.filament_mm, e.filament_cm3, e.filament_g), (1491.16, 3.59, 4.45));
        let no_time = g.replace("estimated printing time", "time");
        assert!(parse_gcode_summary(&no_time).unwrap_err().to_string().contains("estimated printing time"));
    }
}
