//! Turns a [`crate::render::csg::Csg`] tree into a checked mesh on manifold3d.
