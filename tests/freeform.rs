//! Integration tests: freeform.
