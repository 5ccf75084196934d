//! Rendering .scad files to meshes, by the embedded evaluator on manifold3d (default) or by the
//! OpenSCAD binary. Both paths validate the result (watertight, oriented, volume > 0).

pub mod bench;
pub mod connectors;
pub mod csg;
pub mod geometry;
pub mod lang;
pub mod openscad;

use crate::mesh::{check, Mesh};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Which renderer turns .scad into a mesh.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Engine {
    /// Our evaluator + manifold3d, in-process.
    Embedded,
    /// The `openscad` binary (2021.01 here).
    #[value(name = "openscad")]
    OpenScad,
}

impl std::str::FromStr for Engine {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "embedded" => Ok(Engine::Embedded),
            "openscad" => Ok(Engine::OpenScad),
            _ => Err(format!("unknown engine '{s}': use embedded or openscad")),
        }
    }
}

/// Why a render failed.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The language evaluator failed (syntax, unsupported feature, assert); the message names
    /// the file, line and column.
    #[error(transparent)]
    Language(#[from] lang::ScadError),
    /// The evaluator warned (unknown variable, function or module): treated as a failure, as
    /// OpenSCAD's warnings are.
    #[error("{}: {}", path.display(), warnings.join("; "))]
    Warnings {
        /// The file.
        path: PathBuf,
        /// The warnings.
        warnings: Vec<String>,
    },
    /// Geometry failed.
    #[error("{}: geometry", path.display())]
    Geometry {
        /// The file.
        path: PathBuf,
        /// Cause.
        #[source]
        source: geometry::GeometryError,
    },
    /// OpenSCAD failed.
    #[error(transparent)]
    OpenScad(#[from] openscad::OpenscadError),
    /// No temporary folder for OpenSCAD's output.
    #[error("cannot create a temporary folder for OpenSCAD's output")]
    TempDir(#[source] std::io::Error),
    /// The mesh is not printable.
    #[error("{}: the rendered mesh is not printable: {problem}", path.display())]
    NotPrintable {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
}

/// Checks a rendered mesh (watertight, oriented, volume > 0).
fn printable(mesh: Mesh, path: &Path) -> Result<Mesh, RenderError> {
    match check::inspect(&mesh).problems() {
        Some(problem) => Err(RenderError::NotPrintable { path: path.to_path_buf(), problem }),
        None => Ok(mesh),
    }
}

/// Builds an evaluation's geometry with the embedded engine (warnings are failures).
fn build_evaluation(ev: lang::Evaluation, path: &Path) -> Result<Mesh, RenderError> {
    if !ev.warnings.is_empty() {
        return Err(RenderError::Warnings { path: path.to_path_buf(), warnings: ev.warnings });
    }
    geometry::build(&ev.csg).map_err(|source| RenderError::Geometry { path: path.to_path_buf(), source })
}

/// Renders `path` with `-D name=value` overrides through `engine` and validates the result.
pub fn render_file(path: &Path, defines: &[(String, String)], engine: Engine) -> Result<Mesh, RenderError> {
    let mesh = match engine {
        Engine::Embedded => build_evaluation(lang::evaluate_file(path, defines)?, path)?,
        Engine::OpenScad => {
            let dir = tempfile::tempdir().map_err(RenderError::TempDir)?;
            let out = dir.path().join("out.stl");
            openscad::render_with_openscad(path, &out, defines, OPENSCAD_TIMEOUT)?
        }
    };
    printable(mesh, path)
}

/// Renders .scad `source` as if it were the file `file_name` (which locates `use`d files) with
/// the embedded engine, and validates the result.
pub fn render_source(source: &str, file_name: &Path, defines: &[(String, String)]) -> Result<Mesh, RenderError> {
    let mesh = build_evaluation(lang::evaluate_source(source, file_name, defines)?, file_name)?;
    printable(mesh, file_name)
}

/// How long the OpenSCAD binary may take for one render.
pub const OPENSCAD_TIMEOUT: Duration = Duration::from_secs(1800);
