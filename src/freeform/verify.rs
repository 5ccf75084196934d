//! Verification of the printable free-form solids.
