//! Our one wrapper around `manifold3d::sys`: owns the pointers, checks status, volume and genus after every operation.
