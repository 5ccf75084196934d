//! Choosing holder parameters: minimise V(x) under grip, fit and thickness constraints (COBYLA).
