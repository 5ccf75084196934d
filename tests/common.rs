//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The repository root.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `../shared` beside the checkout (read-only third-party meshes and reference jobs).
pub fn shared() -> PathBuf {
    repo().join("../shared")
}

/// A mesh from `../shared/meshes/<rel>`.
pub fn shared_mesh(rel: &str) -> PathBuf {
    shared().join("meshes").join(rel)
}

/// True when the OpenSCAD binary can be run. Under `CI=true` a missing binary is a failure,
/// not a skip, so cross-checks can never silently disappear.
pub fn openscad_available() -> bool {
    let ok = std::process::Command::new("openscad").arg("--version").output().is_ok();
    if !ok && std::env::var("CI").as_deref() == Ok("true") {
        panic!("openscad is not installed but CI=true: the cross-checks must run");
    }
    ok
}
