//! Integration tests: the connect pipeline end to end on the reference jobs, the optimiser's
//! behaviour under rising load, and the demo.

use crate::common;
use autoconnect::holders::optimize::{self, Load};
use autoconnect::holders::HolderKind;
use autoconnect::mesh::check;
use autoconnect::pipeline::{self, ConnectOptions};
use autoconnect::render::{self, Engine};
use std::path::{Path, PathBuf};

fn run_job(name: &str, engine: Option<Engine>) -> (tempfile::TempDir, PathBuf, serde_json::Value) {
    run_job_at(common::shared().join("jobs").join(name), engine)
}

/// The can-deskleg reference job leaves 7 mm between can and leg, too little for any clamp
/// band (every candidate is reported invalid, see tests/verdicts.rs); this copy moves the can
/// 20 mm further out.
fn spaced_can_job(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(common::shared().join("jobs/can-deskleg.toml")).unwrap();
    let moved = text.replace("[0, 60, 0]", "[0, 80, 0]");
    assert_ne!(moved, text);
    let job = dir.join("can-deskleg-spaced.toml");
    std::fs::write(&job, moved).unwrap();
    job
}

fn run_job_at(path: PathBuf, engine: Option<Engine>) -> (tempfile::TempDir, PathBuf, serde_json::Value) {
    let name = path.display().to_string();
    let job = autoconnect::job::load_job(&path).unwrap();
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    pipeline::connect(&job, &ConnectOptions { out_dir: out.clone(), force: false, engine, previews: false, progress: false, only_valid: false, slice: false })
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    (d, out, report)
}

fn rel(out: &Path, v: &serde_json::Value) -> PathBuf {
    out.join(v.as_str().unwrap())
}

/// Every mechanical holder in the report: satisfies its constraints.
fn assert_constraints(report: &serde_json::Value) {
    for c in report["candidates"].as_array().unwrap() {
        for h in c["holders"].as_array().unwrap() {
            if h.get("grip_force_n").is_some() {
                assert!(h["grip_force_n"].as_f64().unwrap() >= h["required_force_n"].as_f64().unwrap(), "{h}");
                assert!(h["grip_torque_nm"].as_f64().unwrap() >= h["required_torque_nm"].as_f64().unwrap() - 1e-12, "{h}");
            }
        }
        let rod = &c["rod"];
        assert!(rod["radius_mm"].as_f64().unwrap() >= rod["required_radius_mm"].as_f64().unwrap());
    }
}

fn cross_check_with_openscad(path: PathBuf) {
    let job = path.file_name().unwrap().to_string_lossy().to_string();
    let (_d, out, report) = run_job_at(path, Some(Engine::Embedded));
    assert_constraints(&report);
    assert_eq!(report["units"]["length"], "mm");
    let cands = report["candidates"].as_array().unwrap().clone();
    assert!(!cands.is_empty());
    for c in &cands {
        assert_eq!(c["valid"], true, "{job}: {c}");
    }
    if !common::openscad_available() {
        return;
    }
    use rayon::prelude::*;
    cands.par_iter().for_each(|c| {
        let assembly = rel(&out, &c["files"]["assembly"]);
        let mesh = render::render_file(&assembly, &[], Engine::OpenScad).unwrap_or_else(|e| panic!("{e}"));
        let rep = check::inspect(&mesh);
        assert!(rep.printable(), "{job} {}: {:?}", c["id"], rep.problems());
        let ours = c["volume_mm3"].as_f64().unwrap();
        assert!(c["volume_measured"].as_bool().unwrap());
        let err = (rep.volume - ours).abs() / ours;
        assert!(err < 0.005, "{job} {}: OpenSCAD {:.1} vs report {:.1} mm^3 ({:.2}%)", c["id"], rep.volume, ours, err * 100.0);
        // The embedded engine's connector has the same bounding box within 0.05 mm.
        let embedded = autoconnect::mesh::io::load(&rel(&out, &c["files"]["stl"])).unwrap();
        let (a, b) = (mesh.bbox(), embedded.bbox());
        let gap = (a.min - b.min).abs().max().max((a.max - b.max).abs().max());
        assert!(gap < 0.05, "{job} {}: bounding boxes differ by {gap:.4} mm", c["id"]);
        // Each holder's analytic volume V(x), the optimiser's objective, matches the module
        // rendered alone by OpenSCAD within 3%.
        for h in c["holders"].as_array().unwrap() {
            let Some(kind) = h["type"].as_str().filter(|_| h.get("grip_force_n").is_some()) else { continue };
            let args: Vec<String> = h["fit"]
                .as_object()
                .unwrap()
                .iter()
                .chain(h["params"].as_object().unwrap().iter())
                .map(|(k, v)| format!("{k} = {}", v.as_f64().unwrap()))
                .collect();
            let scad = out.join(format!("{}-{kind}-alone.scad", c["id"].as_str().unwrap()));
            std::fs::write(&scad, format!("use <lib/holders/{kind}.scad>\n{kind}({});\n", args.join(", "))).unwrap();
            let alone = render::render_file(&scad, &[], Engine::OpenScad).unwrap_or_else(|e| panic!("{e}"));
            let v = h["volume_mm3"].as_f64().unwrap();
            let err = (alone.volume() - v).abs() / alone.volume();
            assert!(err < 0.03, "{job} {} {kind}: V(x) {v:.1} vs OpenSCAD {:.1} mm^3 ({:.2}%)", c["id"], alone.volume(), err * 100.0);
        }
    });
}

#[test]
fn the_bike_light_on_a_handlebar_renders_watertight_in_openscad_at_the_reported_volume() {
    cross_check_with_openscad(common::shared().join("jobs/light-handlebar.toml"));
}

#[test]
fn the_can_on_a_desk_leg_renders_watertight_in_openscad_at_the_reported_volume() {
    let d = tempfile::tempdir().unwrap();
    cross_check_with_openscad(spaced_can_job(d.path()));
}

#[test]
fn a_printed_bunny_is_fused_to_a_suction_cup() {
    let (_d, out, report) = run_job("bunny-window.toml", Some(Engine::Embedded));
    let cands = report["candidates"].as_array().unwrap();
    assert_eq!(cands.len(), 3);
    for c in cands {
        let types: Vec<&str> = c["holders"].as_array().unwrap().iter().map(|h| h["type"].as_str().unwrap()).collect();
        assert_eq!(types, ["printed", "suction_cup"]);
        let stl = autoconnect::mesh::io::load(&rel(&out, &c["files"]["stl"])).unwrap();
        let rep = check::inspect(&stl);
        assert!(rep.printable(), "{:?}", rep.problems());
        assert_eq!(rep.components, 1, "bunny, rod and cup are one part");
    }
    // The candidates differ in where the rod meets the bunny.
    let from: Vec<String> = cands.iter().map(|c| c["rod"]["from"].to_string()).collect();
    assert!(from[0] != from[1] && from[1] != from[2]);
}

#[test]
fn a_rising_load_never_shrinks_the_optimised_holder_and_always_meets_it() {
    // The method's Fig. 6: volume grows with the load until the holder runs out of range.
    for kind in HolderKind::ALL {
        let (fit, _) = autoconnect::bench::typical_case(kind);
        let mut last = 0.0;
        let mut feasible = 0;
        for step in 0..12 {
            let mass = 0.02 * 1.5f64.powi(step);
            let load = Load { mass_kg: mass, safety_factor: 5.0, lever_mm: 30.0 };
            match optimize::optimise(kind, &fit, &load, 7) {
                Ok(d) => {
                    feasible += 1;
                    assert!(d.grip_force_n >= load.required_force_n(), "{kind:?} {mass}");
                    assert!(d.grip_torque_nm >= load.required_torque_nm(), "{kind:?} {mass}");
                    assert!(d.volume_mm3 >= last * 0.995, "{kind:?}: {mass} kg gives {} < {last}", d.volume_mm3);
                    last = d.volume_mm3;
                }
                Err(optimize::OptimizeError::Infeasible { best_safety_factor, .. }) => {
                    assert!(best_safety_factor < 5.0, "{kind:?}: infeasible yet reaches s = {best_safety_factor}");
                    // Once infeasible, heavier loads stay infeasible.
                    for more in step..12 {
                        let load = Load { mass_kg: 0.02 * 1.5f64.powi(more), safety_factor: 5.0, lever_mm: 30.0 };
                        assert!(optimize::optimise(kind, &fit, &load, 7).is_err());
                    }
                    break;
                }
                Err(e) => panic!("{kind:?}: {e}"),
            }
        }
        assert!(feasible >= 2, "{kind:?} carries at least the two lightest loads");
    }
}

/// Input that broke it: the demo's snap pipe clamp was designed and reported with 64 N of grip
/// force, its table's largest being 23.6 N.
#[test]
fn the_demo_holders_promise_no_more_grip_than_their_tables() {
    let scene = autoconnect::scene::build_scene(&autoconnect::examples::demo_job()).unwrap();
    let mut warnings = Vec::new();
    let sides = autoconnect::holders::sides::design_sides(&scene, &mut warnings, &autoconnect::progress::Progress::new(false)).unwrap();
    let mut holders = 0;
    for side in sides.iter().flatten() {
        let autoconnect::holders::sides::SideDesign::Mechanical { design, .. } = side else { continue };
        let (force_max, torque_max) = optimize::table_grip_max(design.kind).unwrap();
        assert!(design.grip_force_n <= force_max, "{}: {} N > {force_max} N", design.kind.name(), design.grip_force_n);
        assert!(design.grip_torque_nm <= torque_max, "{}: {} N*m > {torque_max} N*m", design.kind.name(), design.grip_torque_nm);
        assert!(design.grip_force_n >= design.required_force_n && design.grip_torque_nm >= design.required_torque_nm);
        holders += 1;
    }
    assert!(holders > 0);
    // A capped grip is reported as clamped, with the interpolated value, in the run's warnings.
    for w in warnings.iter().filter(|w| w.contains("more than the largest grip")) {
        assert!(w.contains("(clamped)"), "{w}");
    }
}

#[test]
fn optimisation_is_deterministic_for_a_seed() {
    let (fit, load) = autoconnect::bench::typical_case(HolderKind::SnapPipeClamp);
    let a = optimize::optimise(HolderKind::SnapPipeClamp, &fit, &load, 3).unwrap();
    let b = optimize::optimise(HolderKind::SnapPipeClamp, &fit, &load, 3).unwrap();
    assert_eq!(a.params, b.params);
}

#[test]
fn a_target_outside_the_table_is_clamped_and_reported() {
    let kind = HolderKind::SnapPipeClamp;
    let spec = autoconnect::holders::table::spec(kind);
    let table_max = spec.grip.points.iter().map(|p| p[0]).fold(0.0, f64::max);
    let d = (table_max + 10.0).min(spec.fit[0].max);
    assert!(d > table_max, "the module must accept pipes beyond the table for this test");
    let design = optimize::optimise(kind, &[d], &Load { mass_kg: 0.05, safety_factor: 2.0, lever_mm: 10.0 }, 1).unwrap();
    assert!(design.clamped);
    assert!(design.warnings[0].contains("clamped"));
}

#[test]
fn a_hand_edited_parameter_re_renders_with_the_new_value() {
    let d = tempfile::tempdir().unwrap();
    let (_d, out, report) = run_job_at(spaced_can_job(d.path()), None);
    let c = &report["candidates"][0];
    let assembly = rel(&out, &c["files"]["assembly"]);
    let base = render::render_file(&assembly, &[], Engine::Embedded).unwrap();
    let thicker = render::render_file(&assembly, &[("rod_r".into(), "9".into())], Engine::Embedded).unwrap();
    assert!(thicker.volume() > base.volume() * 1.01, "{} vs {}", thicker.volume(), base.volume());
    if common::openscad_available() {
        let o = render::render_file(&assembly, &[("rod_r".into(), "9".into())], Engine::OpenScad).unwrap();
        assert!((o.volume() - thicker.volume()).abs() / o.volume() < 0.005);
    }
}

#[test]
fn the_demo_writes_a_print_ready_connector() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("demo");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_autoconnect"))
        .args(["demo", "--out", out.to_str().unwrap(), "--no-slice"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let m = autoconnect::mesh::io::load(&out.join("c01/connector.stl")).unwrap();
    assert!(check::inspect(&m).printable());
    let m3 = autoconnect::mesh::io::load(&out.join("c01/connector.3mf")).unwrap();
    assert!((m3.volume() - m.volume()).abs() / m.volume() < 1e-3);
    // With --no-slice the parts are still written, but PrusaSlicer is not run.
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let c = &report["candidates"][0];
    assert!(out.join(c["files"]["print_3mf"].as_str().unwrap()).is_file());
    assert!(!c["print"]["parts"].as_array().unwrap().is_empty() && c["print"]["estimate"].is_null(), "{}", c["print"]);
    assert!(report["timings_ms"].get("slice").is_none());
}

#[test]
fn an_object_with_nothing_free_gets_a_split_shell_whose_parts_each_come_off() {
    // A 60 x 40 x 30 mm ellipsoid held all round (no free direction), beside a desk board's edge.
    let d = tempfile::tempdir().unwrap();
    let mesh = d.path().join("ellipsoid.obj");
    std::fs::write(&mesh, ellipsoid_obj([30.0, 20.0, 15.0], 32, 16)).unwrap();
    let job_text = format!(
        r#"units = "mm"
safety_factor = 3.0
[output]
candidates = 2
generated = 8
seed = 3
[[object]]
name = "can"
role = "held"
mesh = "{}"
mass_kg = 0.3
holder = "free_form"
[[object]]
name = "desk"
role = "base"
shape = {{ type = "box_edge", point = [0, 60, 0], edge = [1, 0, 0], outward = [0, -1, 0], up = [0, 0, 1], thickness = 18 }}
"#,
        mesh.display()
    );
    let job_path = d.path().join("job.toml");
    std::fs::write(&job_path, job_text).unwrap();
    let job = autoconnect::job::load_job(&job_path).unwrap();
    let out = d.path().join("out");
    let opts = ConnectOptions { out_dir: out.clone(), force: false, engine: Some(Engine::Embedded), previews: false, progress: false, only_valid: false, slice: false };
    pipeline::connect(&job, &opts).unwrap_or_else(|e| panic!("{e}"));
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let can = autoconnect::scene::build_scene(&job).unwrap().held.mesh.unwrap();
    for c in report["candidates"].as_array().unwrap() {
        let shell = &c["holders"][0];
        assert_eq!(shell["type"], "free_form");
        assert!(shell["parts"].as_u64().unwrap() >= 2, "{shell}");
        let dirs = shell["part_removal_directions"].as_array().unwrap();
        let files: Vec<&str> = shell["part_files"].as_array().unwrap().iter().filter_map(|f| f.as_str()).filter(|f| f.ends_with(".stl")).collect();
        assert_eq!(files.len(), dirs.len());
        for (f, dir) in files.iter().zip(dirs) {
            let part = autoconnect::mesh::io::load(&out.join(f)).unwrap();
            assert!(check::inspect(&part).printable(), "{f}");
            let v: Vec<f64> = dir.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
            let off = -nalgebra::Vector3::new(v[0], v[1], v[2]);
            let dist = autoconnect::freeform::verify::escape_distance(&can, &part, &off);
            assert!(autoconnect::freeform::verify::slides_out(&can, &part, &off, dist), "{f} does not come off");
        }
        // The rod's part, fused with the rod and the clamp, is the print-ready connector.
        let stl = autoconnect::mesh::io::load(&rel(&out, &c["files"]["stl"])).unwrap();
        assert!(check::inspect(&stl).printable());
    }
}

/// A closed UV ellipsoid (semi-axes `r`, mm) as OBJ text, outward-facing.
fn ellipsoid_obj(r: [f64; 3], around: usize, rings: usize) -> String {
    use std::f64::consts::PI;
    let mut v = vec![[0.0, 0.0, r[2]]];
    for i in 1..rings {
        let th = PI * i as f64 / rings as f64;
        for j in 0..around {
            let ph = 2.0 * PI * j as f64 / around as f64;
            v.push([r[0] * th.sin() * ph.cos(), r[1] * th.sin() * ph.sin(), r[2] * th.cos()]);
        }
    }
    v.push([0.0, 0.0, -r[2]]);
    let ring = |i: usize, j: usize| 1 + i * around + j % around;
    let mut f = Vec::new();
    for j in 0..around {
        f.push([0, ring(0, j), ring(0, j + 1)]);
    }
    for i in 0..rings - 2 {
        for j in 0..around {
            f.push([ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)]);
            f.push([ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)]);
        }
    }
    let last = v.len() - 1;
    for j in 0..around {
        f.push([ring(rings - 2, j), last, ring(rings - 2, j + 1)]);
    }
    let mut s = String::from("# ellipsoid, mm\n");
    for p in &v {
        s += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    for t in &f {
        s += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    s
}

#[test]
fn the_real_mug_on_a_chair_arm_gets_distinct_verified_shells_it_lifts_out_of() {
    // The reference job (YCB mug scan, "up" free, toggle clamp on the arm) with fewer
    // candidates, to stay within the suite's time budget.
    let mut job = autoconnect::job::load_job(&common::shared().join("jobs/mug-chairarm.toml")).unwrap();
    job.file.output.generated = 12;
    job.file.output.candidates = 3;
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    let t = std::time::Instant::now();
    pipeline::connect(&job, &ConnectOptions { out_dir: out.clone(), force: false, engine: Some(Engine::Embedded), previews: false, progress: false, only_valid: false, slice: false })
        .unwrap_or_else(|e| panic!("{e}"));
    eprintln!("mug job, 12 generated / 3 chosen: {:?}", t.elapsed());
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_constraints(&report);
    let mug = autoconnect::scene::build_scene(&job).unwrap().held.mesh.unwrap();
    let cands = report["candidates"].as_array().unwrap();
    // A chosen shell whose solid blocks the lift-out or holds less than the threshold is
    // dropped with a warning; most survive.
    assert!(cands.len() >= 2, "{} of 3 chosen shells survived: {:?}", cands.len(), report["warnings"]);
    let mut shells: Vec<Vec<u64>> = Vec::new();
    for c in cands {
        let shell = c["holders"].as_array().unwrap().iter().find(|h| h["type"] == "free_form").unwrap();
        assert!(shell["holdability"].as_f64().unwrap() >= 0.1, "{}", c["id"]);
        // Certified bracket, and the finished solid re-measured on the mug itself.
        assert!(shell["holdability_upper"].as_f64().unwrap() >= shell["holdability"].as_f64().unwrap(), "{}", c["id"]);
        assert!(shell["solid_holdability"].as_f64().unwrap() >= 0.1, "{}: {}", c["id"], shell["solid_holdability"]);
        eprintln!("{}: Hbar [{}, {}], solid [{}, {}]", c["id"], shell["holdability"], shell["holdability_upper"], shell["solid_holdability"], shell["solid_holdability_upper"]);
        shells.push(shell["triangles"].as_array().unwrap().iter().map(|t| t.as_u64().unwrap()).collect());
        let connector = autoconnect::mesh::io::load(&rel(&out, &c["files"]["stl"])).unwrap();
        assert!(check::inspect(&connector).printable(), "{}", c["id"]);
        assert_eq!(c["mesh_check"]["clear_of_shell_objects"], true, "{}", c["id"]);
        let rep = autoconnect::freeform::verify::clearance_report(&mug, &connector);
        assert!(rep.ok(0.2), "{}: {rep:?}", c["id"]);
        let up = nalgebra::Vector3::z();
        let dist = autoconnect::freeform::verify::escape_distance(&mug, &connector, &up);
        assert!(autoconnect::freeform::verify::slides_out(&mug, &connector, &up, dist), "{}: the mug does not lift out", c["id"]);
    }
    for i in 0..shells.len() {
        for j in 0..i {
            assert_ne!(shells[i], shells[j], "candidates {i} and {j} share a shell");
        }
    }
}

/// The generated assembly text of the built-in demo's first candidate, byte for byte, against
/// `tests/golden/demo_c01_assembly.scad` (generated text gets golden files, meshes get
/// invariants). After an intended change, rewrite the file with
/// `AUTOCONNECT_UPDATE_GOLDEN=1 cargo test demo_assembly_text` and review the diff.
#[test]
fn the_demo_assembly_text_matches_its_golden_file() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    let job = autoconnect::examples::demo_job();
    pipeline::connect(&job, &ConnectOptions { out_dir: out.clone(), force: false, engine: None, previews: false, progress: false, only_valid: false, slice: false }).unwrap();
    let text = std::fs::read_to_string(out.join("c01/assembly.scad")).unwrap();
    let golden = common::repo().join("tests/golden/demo_c01_assembly.scad");
    if std::env::var("AUTOCONNECT_UPDATE_GOLDEN").as_deref() == Ok("1") {
        std::fs::create_dir_all(golden.parent().unwrap()).unwrap();
        std::fs::write(&golden, &text).unwrap();
    }
    let want = std::fs::read_to_string(&golden).unwrap_or_else(|e| panic!("{}: {e}; create it with AUTOCONNECT_UPDATE_GOLDEN=1", golden.display()));
    if text != want {
        let line = text.lines().zip(want.lines()).position(|(a, b)| a != b).map_or(text.lines().count().min(want.lines().count()), |k| k);
        panic!(
            "assembly.scad differs from {} at line {}:\n  got:  {}\n  want: {}\n(AUTOCONNECT_UPDATE_GOLDEN=1 rewrites it)",
            golden.display(),
            line + 1,
            text.lines().nth(line).unwrap_or("<end>"),
            want.lines().nth(line).unwrap_or("<end>")
        );
    }
}
