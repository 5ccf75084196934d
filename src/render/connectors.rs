//! The meshes stage of `connect`: each candidate's assembly rendered to its print-ready
//! connector, checked (watertight, oriented, volume; clear of every object a shell holds and
//! still letting it out), and written as STL and 3MF.

use super::{render_file, Engine, RenderError};
use crate::freeform::verify::{verify_solid, VerifyError};
use crate::holders::checks::{contact, Body, Contact};
use crate::mesh::check::{inspect, MeshReport};
use crate::mesh::io::{self, MeshError};
use crate::mesh::Mesh;
use crate::scene::Scene;
use nalgebra::Vector3;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// A candidate's rendered connector and its checks.
#[derive(Clone, Debug)]
pub struct Connector {
    /// The fused mesh (world mm), as written: [`crate::mesh::clean::for_writing`]'s triangles.
    pub mesh: Mesh,
    /// Its topology and volume.
    pub report: MeshReport,
    /// Per object a shell holds: its name and whether the fused connector passes against it.
    pub shell_checks: Vec<(String, Result<(), VerifyError>)>,
    /// Per object a mechanical holder grips: its name and how the connector sits against it.
    pub grip_contacts: Vec<(String, Contact)>,
}

impl Connector {
    /// True when the connector passes against every object a shell holds.
    pub fn clear_of_shell_objects(&self) -> bool {
        self.shell_checks.iter().all(|(_, r)| r.is_ok())
    }
}

/// Why a connector could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ConnectorError {
    /// The assembly did not render.
    #[error(transparent)]
    Render(#[from] RenderError),
    /// The mesh could not be written.
    #[error("{0}: cannot write the connector")]
    Write(PathBuf, #[source] MeshError),
}

/// What a candidate's fused connector must be checked against: one entry per object a shell
/// holds, with the directions it must still leave along (none for a split shell, whose other
/// parts come off on their own ways; the fused part is checked for clearance only).
#[derive(Clone, Debug)]
pub struct ShellObjectCheck<'a> {
    /// The object's name.
    pub name: &'a str,
    /// Its mesh (world mm).
    pub mesh: &'a Mesh,
    /// Directions the object must still slide out along.
    pub free_directions: Vec<Vector3<f64>>,
    /// Gap the connector must keep (mm).
    pub clearance_mm: f64,
}

/// The objects of `scene` a candidate's shells hold, given whether each side's shell is split.
pub fn shell_object_checks<'a>(scene: &'a Scene, shell_sides: [Option<bool>; 2]) -> Vec<ShellObjectCheck<'a>> {
    [&scene.held, &scene.base]
        .into_iter()
        .zip(shell_sides)
        .filter_map(|(o, split)| {
            let split = split?;
            let mesh = o.mesh.as_ref()?;
            let free_directions = if split { Vec::new() } else { o.shell.options.free_directions.clone() };
            Some(ShellObjectCheck { name: &o.name, mesh, free_directions, clearance_mm: o.shell.clearance_mm })
        })
        .collect()
}

/// Renders `assembly` with `engine`, checks it against `checks` (objects shells hold) and
/// `gripped` (objects mechanical holders grip), and writes `connector.stl` and
/// `connector.3mf` beside it.
pub fn make_connector(assembly: &Path, engine: Engine, checks: &[ShellObjectCheck], gripped: &[(&str, &Body)]) -> Result<Connector, ConnectorError> {
    // The triangles the STL and 3MF writers write, so every check below is of the files.
    let mesh = crate::mesh::clean::for_writing(&render_file(assembly, &[], engine)?);
    let report = inspect(&mesh);
    let shell_checks = checks
        .par_iter()
        .map(|c| (c.name.to_string(), verify_solid(c.mesh, &mesh, &c.free_directions, c.clearance_mm)))
        .collect();
    let grip_contacts = gripped.iter().map(|(name, body)| (name.to_string(), contact(&mesh, body))).collect();
    let dir = assembly.parent().unwrap_or(Path::new("."));
    for name in ["connector.stl", "connector.3mf"] {
        let path = dir.join(name);
        io::save(&mesh, &path, true).map_err(|e| ConnectorError::Write(path.clone(), e))?;
    }
    Ok(Connector { mesh, report, shell_checks, grip_contacts })
}
