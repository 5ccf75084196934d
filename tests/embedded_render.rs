//! Integration tests: embedded_render.
