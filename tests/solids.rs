//! Integration tests: solids.
