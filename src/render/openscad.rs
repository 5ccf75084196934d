//! The OpenSCAD binary as a rendering engine: runs it, parses its stderr, validates the mesh.
