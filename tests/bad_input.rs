//! Integration tests: bad input gets one clear message naming the file and the problem, a
//! non-zero exit, and nothing half-written.

use crate::common;
use std::path::{Path, PathBuf};
use std::process::Command;

fn autoconnect() -> Command {
    Command::new(env!("CARGO_BIN_EXE_autoconnect"))
}

/// Runs `connect` on a job text written into a temp folder; returns (exit code, stderr, out dir).
fn connect_text(job: &str) -> (i32, String, PathBuf, tempfile::TempDir) {
    let d = tempfile::tempdir().unwrap();
    let job_path = d.path().join("job.toml");
    std::fs::write(&job_path, job).unwrap();
    let out = d.path().join("out");
    let o = autoconnect()
        .args(["connect", job_path.to_str().unwrap(), "--out", out.to_str().unwrap(), "--engine", "none", "--no-previews", "-q"])
        .output()
        .unwrap();
    (o.status.code().unwrap_or(-1), String::from_utf8_lossy(&o.stderr).into_owned(), out, d)
}

fn job_with_mesh(mesh: &Path) -> String {
    format!(
        r#"units = "mm"
[[object]]
name = "thing"
role = "held"
mass_kg = 0.2
mesh = "{}"
holder = "free_form"
free_directions = [[0, 0, 1]]
[[object]]
name = "wall"
role = "base"
shape = {{ type = "plane", point = [0, 0, -1000], normal = [0, 0, 1] }}
"#,
        mesh.display()
    )
}

fn assert_refused(code: i32, err: &str, out: &Path, needles: &[&str]) {
    assert_eq!(code, 1, "expected exit 1, stderr: {err}");
    for n in needles {
        assert!(err.to_lowercase().contains(&n.to_lowercase()), "stderr lacks '{n}': {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out.exists(), "nothing may be written on failure");
    let stray: Vec<_> = std::fs::read_dir(out.parent().unwrap())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with(".autoconnect"))
        .collect();
    assert!(stray.is_empty(), "staging folders left behind");
}

#[test]
fn an_empty_mesh_file_is_refused_by_name() {
    let m = common::shared_mesh("bad/empty.obj");
    let (code, err, out, _d) = connect_text(&job_with_mesh(&m));
    assert_refused(code, &err, &out, &["empty.obj", "no geometry"]);
}

#[test]
fn a_truncated_stl_is_refused_with_the_byte_counts() {
    let m = common::shared_mesh("bad/boot_truncated.stl");
    let (code, err, out, _d) = connect_text(&job_with_mesh(&m));
    assert_refused(code, &err, &out, &["boot_truncated.stl", "truncated", "10000 triangles"]);
}

#[test]
fn nan_coordinates_are_refused() {
    let m = common::shared_mesh("bad/bunny_nan.obj");
    let (code, err, out, _d) = connect_text(&job_with_mesh(&m));
    assert_refused(code, &err, &out, &["bunny_nan.obj", "vertex 10", "non-finite"]);
}

#[test]
fn a_mesh_with_scan_holes_is_refused_as_not_watertight() {
    let m = common::shared_mesh("bad/bunny_scan_holes.obj");
    let (code, err, out, _d) = connect_text(&job_with_mesh(&m));
    assert_refused(code, &err, &out, &["bunny_scan_holes.obj", "not watertight", "boundary edges"]);
}

#[test]
fn non_manifold_fins_are_refused() {
    let m = common::shared_mesh("bad/spot_nonmanifold.obj");
    let (code, err, out, _d) = connect_text(&job_with_mesh(&m));
    assert_refused(code, &err, &out, &["spot_nonmanifold.obj", "non-manifold: 3 edges"]);
}

#[test]
fn quads_with_negative_indices_load_as_the_same_spot() {
    let quads = autoconnect::mesh::io::load(&common::shared_mesh("bad/spot_quads_negidx.obj")).unwrap();
    let tris = autoconnect::mesh::io::load(&common::shared_mesh("public/spot.obj")).unwrap();
    assert_eq!(quads.triangles.len(), 5856);
    let r = autoconnect::mesh::check::inspect(&quads);
    assert!(r.printable(), "{r:?}");
    assert!((r.volume - tris.volume()).abs() / tris.volume() < 0.01);
}

#[test]
fn the_open_teapot_is_refused_as_not_watertight() {
    let m = common::shared_mesh("public/teapot.obj");
    let (code, err, out, _d) = connect_text(&job_with_mesh(&m));
    assert_refused(code, &err, &out, &["teapot.obj", "not watertight"]);
}

const CANS: &str = r#"units = "mm"
safety_factor = 5.0
[[object]]
name = "can"
role = "held"
mass_kg = 0.3
shape = { type = "cylinder", point = [0, 80, 0], axis = [0, 0, 1], diameter = 66 }
[[object]]
name = "leg"
role = "base"
shape = { type = "cylinder", point = [0, 0, 0], axis = [0, 0, 1], diameter = 40 }
"#;

#[test]
fn a_good_job_runs_so_the_refusals_below_mean_something() {
    let (code, err, out, _d) = connect_text(CANS);
    // Exit 4: written, but with `--engine none` no final mesh was checked, so none is valid.
    assert_eq!(code, 4, "{err}");
    assert!(out.join("report.json").exists());
}

#[test]
fn unknown_keys_are_named_with_their_line() {
    let (code, err, out, _d) = connect_text(&CANS.replace("safety_factor", "safty_factor"));
    assert_refused(code, &err, &out, &["job.toml", "safty_factor", "line 2"]);
}

#[test]
fn two_held_objects_are_refused() {
    let (code, err, out, _d) = connect_text(&CANS.replace("role = \"base\"", "role = \"held\"\nmass_kg = 1.0"));
    assert_refused(code, &err, &out, &["job.toml", "role = \"held\""]);
}

#[test]
fn zero_and_negative_masses_are_refused() {
    for m in ["0.0", "-0.3"] {
        let (code, err, out, _d) = connect_text(&CANS.replace("mass_kg = 0.3", &format!("mass_kg = {m}")));
        assert_refused(code, &err, &out, &["job.toml", "mass_kg must be a positive"]);
    }
}

#[test]
fn a_degenerate_axis_is_refused() {
    let (code, err, out, _d) = connect_text(&CANS.replace("axis = [0, 0, 1], diameter = 40", "axis = [0, 0, 0], diameter = 40"));
    assert_refused(code, &err, &out, &["job.toml", "leg", "degenerate"]);
}

#[test]
fn intersecting_objects_are_refused() {
    let (code, err, out, _d) = connect_text(&CANS.replace("point = [0, 80, 0]", "point = [0, 30, 0]"));
    assert_refused(code, &err, &out, &["job.toml", "intersect", "can", "leg"]);
}

#[test]
fn an_infeasible_load_names_the_constraint_and_the_best_safety_factor() {
    let (code, err, out, _d) = connect_text(&CANS.replace("mass_kg = 0.3", "mass_kg = 500.0"));
    assert_refused(code, &err, &out, &["infeasible load", "best achievable safety factor", "constraint"]);
}

#[test]
fn an_existing_output_folder_is_kept_without_force() {
    let d = tempfile::tempdir().unwrap();
    let job_path = d.path().join("job.toml");
    std::fs::write(&job_path, CANS).unwrap();
    let out = d.path().join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("mine.txt"), "keep me").unwrap();
    let run = |force: bool| {
        let mut c = autoconnect();
        c.args(["connect", job_path.to_str().unwrap(), "--out", out.to_str().unwrap(), "--engine", "none", "--no-previews", "-q"]);
        if force {
            c.arg("--force");
        }
        c.output().unwrap()
    };
    let o = run(false);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--force"));
    assert_eq!(std::fs::read_to_string(out.join("mine.txt")).unwrap(), "keep me");
    // A folder autoconnect did not write is not replaced, even with --force.
    let o = run(true);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("did not write"), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_to_string(out.join("mine.txt")).unwrap(), "keep me");
    // One that autoconnect wrote is.
    std::fs::remove_dir_all(&out).unwrap();
    // 4: written (with `--engine none` no candidate's final mesh was checked).
    assert_eq!(run(false).status.code(), Some(4));
    let o = run(true);
    assert_eq!(o.status.code(), Some(4), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("report.json").exists());
}

#[test]
fn a_missing_job_file_is_named() {
    let o = autoconnect().args(["connect", "/nonexistent/job.toml", "--out", "/tmp/never-written"]).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent/job.toml"));
}

#[test]
fn check_exits_3_on_an_open_mesh_and_0_on_a_closed_one() {
    let o = autoconnect().args(["check", common::shared_mesh("public/teapot.obj").to_str().unwrap()]).output().unwrap();
    assert_eq!(o.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&o.stdout).contains("NOT printable"));
    let o = autoconnect().args(["check", common::shared_mesh("public/spot.obj").to_str().unwrap(), "--json"]).output().unwrap();
    assert_eq!(o.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["triangles"], 5856);
    assert_eq!(v["printable"], true);
}
