//! Thickening a chosen shell of surface triangles into a printable solid.
