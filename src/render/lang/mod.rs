//! The embedded OpenSCAD language: lexer, parser and evaluator producing a [`crate::render::csg::Csg`] tree.
