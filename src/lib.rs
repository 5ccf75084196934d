//! # autoconnect
//!
//! Designs custom, 3D-printable connectors between two physical objects. A connector is
//! holder A + holder B + a rod. Data flows one way through one module per stage:
//!
//! ```text
//! job (TOML) -> scene (placed objects, mm) -> holders (mechanical | free-form)
//!            -> rod -> assembly (.scad per candidate) -> render (mesh: embedded | OpenSCAD)
//!            -> report.json, connector.stl / .3mf, previews
//! ```
//!
//! Units everywhere: millimetres, kilograms, newtons, MPa.
#![warn(missing_docs)]

pub mod assembly;
pub mod detect;
pub mod freeform;
pub mod fsout;
pub mod holders;
pub mod job;
pub mod manifold;
pub mod mesh;
pub mod pipeline;
pub mod preview;
pub mod render;
pub mod report;
pub mod rod;
pub mod scene;
pub mod shape;
pub mod slicer;
pub mod units;
pub mod pictures;
pub mod progress;
pub mod bench;
pub mod commands;
