//! Integration tests: scad_language.
