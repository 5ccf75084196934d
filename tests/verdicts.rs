//! Every candidate checked against the real objects (issue 12): labelled shapes measured on
//! their meshes, holders that stay on their surfaces, verdicts in the report. The cases are the
//! ones a user hit with a hammer: here the IndustReal peg (a 12 mm rod, file in metres) stands
//! for the handle.

use crate::common;
use autoconnect::pipeline::{self, ConnectOptions};
use autoconnect::render::Engine;
use std::path::{Path, PathBuf};

/// A job holding the peg (mesh + the labelled cylinder `shape`) against `base` (TOML lines).
fn peg_job(dir: &Path, shape: &str, base: &str) -> PathBuf {
    let peg = common::shared_mesh("public/peg.obj");
    let text = format!(
        "units = \"mm\"\nsafety_factor = 3.0\n[output]\ncandidates = 4\nseed = 3\n\
         [[object]]\nname = \"handle\"\nrole = \"held\"\nmesh = \"{}\"\nmesh_units = \"m\"\nmass_kg = 0.05\n{shape}\n\
         [[object]]\nname = \"wall\"\nrole = \"base\"\n{base}\n",
        peg.display()
    );
    let p = dir.join("job.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn connect(job: &Path, out: &Path) -> Result<serde_json::Value, String> {
    let job = autoconnect::job::load_job(job).map_err(|e| e.to_string())?;
    let opts = ConnectOptions { out_dir: out.to_path_buf(), force: false, engine: Some(Engine::Embedded), previews: false, progress: false, only_valid: false, slice: false };
    pipeline::connect(&job, &opts).map_err(|e| autoconnect::error::chain(&e))?;
    Ok(serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap())
}

/// Was: a labelled `diameter = 60` on a 27 mm handle was accepted silently.
#[test]
fn a_labelled_diameter_the_mesh_does_not_have_is_refused_with_the_measured_value() {
    let d = tempfile::tempdir().unwrap();
    let job = peg_job(d.path(), "shape = { type = \"cylinder\", point = [0, 0, 25], axis = [0, 0, 1], diameter = 30 }", "shape = { type = \"plane\", point = [0, -40, 0], normal = [0, 1, 0] }");
    let e = connect(&job, &d.path().join("out")).unwrap_err();
    assert!(e.contains("'handle'") && e.contains("labelled diameter 30.00") && e.contains("measures 11.9"), "{e}");
    assert!(!d.path().join("out").exists());
}

/// Was: a pipe clamp sat at z = 375-409 mm on a hammer that ends at z = 365: `shape.point`
/// along the axis was not used, nothing measured the mesh there.
#[test]
fn a_clamp_labelled_beyond_the_end_of_the_mesh_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let job = peg_job(d.path(), "shape = { type = \"cylinder\", point = [0, 0, 90], axis = [0, 0, 1], diameter = 12 }", "shape = { type = \"plane\", point = [0, -40, 0], normal = [0, 1, 0] }");
    let e = connect(&job, &d.path().join("out")).unwrap_err();
    assert!(e.contains("'handle'") && e.contains("no cylindrical surface"), "{e}");
}

/// Was: the suction cup and the pipe clamp overlapped, so the cup was "moved 20.6 mm along its
/// axis" — off the wall — and the rod ran inside the handle; no warning.
#[test]
fn a_cup_on_a_wall_40_mm_from_a_handle_stays_on_the_wall_and_every_verdict_is_true() {
    let d = tempfile::tempdir().unwrap();
    let job = peg_job(d.path(), "shape = { type = \"cylinder\", point = [0, 0, 25], axis = [0, 0, 1], diameter = 12 }", "shape = { type = \"plane\", point = [0, -40, 0], normal = [0, 1, 0] }");
    let out = d.path().join("out");
    let report = connect(&job, &out).unwrap();
    let cands = report["candidates"].as_array().unwrap();
    assert!(!cands.is_empty());
    let peg = autoconnect::mesh::io::load(&common::shared_mesh("public/peg.obj")).unwrap().transformed(&nalgebra::Matrix4::new_scaling(1000.0));
    let peg_tree = autoconnect::mesh::bvh::TriangleBvh::with_robust_signs(&peg);
    let mut seen_invalid = false;
    for c in cands {
        let id = c["id"].as_str().unwrap();
        let valid = c["valid"].as_bool().unwrap();
        let failed = c["failed_checks"].as_array().unwrap();
        assert_eq!(valid, failed.is_empty(), "{id}: valid {valid} with failures {failed:?}");
        if !valid {
            seen_invalid = true;
            continue;
        }
        let mesh = autoconnect::mesh::io::load(&out.join(c["files"]["stl"].as_str().unwrap())).unwrap();
        // Nothing behind the wall (y < -40), and the cup's face lies on it.
        let min_y = mesh.vertices.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
        assert!(min_y > -40.0 - 0.05 && min_y < -40.0 + 0.5, "{id}: the connector's lowest y is {min_y:.2}, the wall is at -40");
        // The connector does not run through the handle (only the clamp presses on it).
        let deepest = mesh.vertices.iter().map(|p| peg_tree.signed_distance(p, f64::INFINITY).map_or(0.0, |s| (-s).max(0.0))).fold(0.0, f64::max);
        assert!(deepest <= 1.0, "{id}: the connector reaches {deepest:.2} mm into the handle");
    }
    // Ranking: every valid candidate comes before every invalid one.
    let flags: Vec<bool> = cands.iter().map(|c| c["valid"].as_bool().unwrap()).collect();
    assert!(flags.windows(2).all(|w| w[0] || !w[1]), "valid candidates first: {flags:?}");
    let _ = seen_invalid;
}

/// The can-deskleg reference job leaves 7 mm between the 66 mm can and the 40 mm leg: every
/// clamp band is thicker than half of that, and sliding along the parallel axes cannot help
/// (both are infinite labelled cylinders). Was: all three candidates reported as fine.
#[test]
fn clamps_with_no_room_between_can_and_leg_are_all_reported_invalid_with_the_reason() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    let report = connect(&common::shared().join("jobs/can-deskleg.toml"), &out).unwrap();
    let cands = report["candidates"].as_array().unwrap();
    assert_eq!(cands.len(), 3);
    for c in cands {
        assert_eq!(c["valid"], false, "{c}");
        let all: Vec<&str> = c["failed_checks"].as_array().unwrap().iter().map(|f| f["detail"].as_str().unwrap()).collect();
        assert!(all.iter().any(|f| f.contains("cuts") && (f.contains("into 'can'") || f.contains("into 'deskleg'"))), "{all:?}");
    }
    // --only-valid keeps none of them and lists why each was dropped.
    let only = d.path().join("only");
    let job = autoconnect::job::load_job(&common::shared().join("jobs/can-deskleg.toml")).unwrap();
    let opts = ConnectOptions { out_dir: only.clone(), force: false, engine: Some(Engine::Embedded), previews: false, progress: false, only_valid: true, slice: false };
    pipeline::connect(&job, &opts).unwrap();
    let rep: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(only.join("report.json")).unwrap()).unwrap();
    assert!(rep["candidates"].as_array().unwrap().is_empty());
    let dropped = rep["dropped"].as_array().unwrap();
    assert_eq!(dropped.len(), 3, "each dropped candidate is listed with its reasons");
    assert!(dropped.iter().all(|x| !x["failed_checks"].as_array().unwrap().is_empty()));
    assert!(!only.join("c01").exists());
}
