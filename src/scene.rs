//! Objects placed in the world frame (mm): poses, meshes, standard shapes, mass properties.
