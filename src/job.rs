//! The job file (TOML): the user contract, parsed and validated.
