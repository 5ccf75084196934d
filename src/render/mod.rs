//! Rendering .scad files to meshes, by the embedded evaluator on manifold3d (default) or by the
//! OpenSCAD binary. Both paths validate the result (watertight, oriented, volume > 0).

pub mod bench;
pub mod csg;
pub mod geometry;
pub mod lang;
pub mod openscad;

use crate::mesh::{check, Mesh};
use std::path::Path;
use std::time::Duration;

/// Which renderer turns .scad into a mesh.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Engine {
    /// Our evaluator + manifold3d, in-process.
    Embedded,
    /// The `openscad` binary (2021.01 here).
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
    /// The language evaluator failed (syntax, unsupported feature, assert, warning).
    #[error("{0}")]
    Language(String),
    /// Geometry failed.
    #[error("{path}: geometry: {detail}")]
    Geometry {
        /// The file.
        path: String,
        /// Cause.
        detail: String,
    },
    /// OpenSCAD failed.
    #[error("{0}")]
    OpenScad(String),
    /// The mesh is not printable.
    #[error("{path}: the rendered mesh is not printable: {problem}")]
    NotPrintable {
        /// The file.
        path: String,
        /// What is wrong.
        problem: String,
    },
}

/// Renders `path` with `-D name=value` overrides through `engine` and validates the result.
pub fn render_file(path: &Path, defines: &[(String, String)], engine: Engine) -> Result<Mesh, RenderError> {
    let shown = path.display().to_string();
    let mesh = match engine {
        Engine::Embedded => {
            let ev = lang::evaluate_file(path, defines).map_err(|e| RenderError::Language(e.to_string()))?;
            if !ev.warnings.is_empty() {
                return Err(RenderError::Language(format!("{shown}: {}", ev.warnings.join("; "))));
            }
            geometry::build(&ev.csg).map_err(|e| RenderError::Geometry { path: shown.clone(), detail: e.to_string() })?
        }
        Engine::OpenScad => {
            let dir = tempfile::tempdir().map_err(|e| RenderError::OpenScad(e.to_string()))?;
            let out = dir.path().join("out.stl");
            openscad::render_with_openscad(path, &out, defines, Duration::from_secs(1800))
                .map_err(|e| RenderError::OpenScad(e.to_string()))?
        }
    };
    let rep = check::inspect(&mesh);
    if let Some(problem) = rep.problems() {
        return Err(RenderError::NotPrintable { path: shown, problem });
    }
    Ok(mesh)
}
