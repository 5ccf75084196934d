//! The machine-readable report (report.json) and its schema.
