//! The built-in demo: procedural objects, no files needed.
