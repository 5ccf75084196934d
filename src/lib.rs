//! # autoconnect
//!
//! Designs custom, 3D-printable connectors between two physical objects. A connector is
//! holder A + holder B + a rod. Data flows one way through one module per stage:
//!
//! ```text
//! job (TOML) -> scene (placed objects, mm) -> holders (mechanical | free-form)
//!            -> rod -> assembly (.scad per candidate) -> render (mesh: embedded | OpenSCAD)
//!            -> print (parts laid flat, bill of materials, estimates)
//!            -> report.json, connector.stl / .3mf, parts/, print.3mf, previews
//! ```
//!
//! Units everywhere: millimetres, kilograms, newtons, MPa.
#![warn(missing_docs)]
#![deny(unsafe_code)]

// The stages, in pipeline order.
pub mod job;
pub mod scene;
pub mod detect;
pub mod holders;
pub mod freeform;
pub mod rod;
pub mod assembly;
pub mod render;
pub mod print;
pub mod report;
pub mod pictures;
pub mod printable;
pub mod pipeline;

// Shared tools.
pub mod error;
pub mod escape;
pub mod fsout;
pub mod geom;
pub mod hashing;
#[allow(unsafe_code)]
pub mod manifold;
pub mod mesh;
pub mod preview;
pub mod progress;
pub mod slicer;
pub mod units;

// Built on top of the pipeline: examples, measurements, the command line.
pub mod bench;
pub mod commands;
pub mod examples;
