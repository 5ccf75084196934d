//! Rendering .scad files to meshes, by the embedded evaluator on manifold3d or by the
//! OpenSCAD binary.

pub mod csg;
pub mod geometry;
pub mod lang;
pub mod openscad;
