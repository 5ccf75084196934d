//! Mechanical holders for structured objects: the six holder types, their tables, grip
//! interpolation and parameter optimisation.

pub mod optimize;
pub mod rbf;
pub mod table;
pub mod volume;
