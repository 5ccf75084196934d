//! Integration tests: holder_library.
