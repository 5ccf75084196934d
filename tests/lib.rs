//! All integration tests, one binary, one module per area.

mod common;

mod bad_input;
mod detect;
mod embedded_render;
mod freeform;
mod fuzz;
mod holder_library;
mod hostile;
mod pipeline;
mod preview;
mod print_ready;
mod scad_language;
mod solids;
mod verdicts;
