//! Integration tests: every written mesh passes our check, admesh and `prusa-slicer --info`
//! alike; parts are written separately, named, laid flat and listed with a bill of materials;
//! messages a maker can act on.

use crate::common;
use autoconnect::mesh::{check, io};
use autoconnect::pipeline::{self, ConnectOptions};
use autoconnect::render::Engine;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;

/// True when `tool` runs; under `CI=true` a missing tool is a failure.
fn tool(name: &str, arg: &str) -> bool {
    let ok = Command::new(name).arg(arg).stdout(Stdio::null()).stderr(Stdio::null()).status().is_ok();
    if !ok && std::env::var("CI").as_deref() == Ok("true") {
        panic!("{name} is not installed but CI=true: the checker cross-checks must run");
    }
    ok
}

/// A connect run kept for all tests of this module.
struct Run {
    _dir: tempfile::TempDir,
    out: PathBuf,
    report: serde_json::Value,
}

fn connect(job: autoconnect::job::Job) -> Run {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    let opts = ConnectOptions { out_dir: out.clone(), force: false, engine: Some(Engine::Embedded), previews: false, progress: false, only_valid: false, slice: false };
    pipeline::connect(&job, &opts).unwrap_or_else(|e| panic!("{}: {}", job.display_name(), autoconnect::error::chain(&e)));
    let report = serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    Run { _dir: d, out, report }
}

fn reference(name: &str) -> Run {
    connect(autoconnect::job::load_job(&common::shared().join("jobs").join(name)).unwrap())
}

/// The can-deskleg reference job (two labelled cylinders, no meshes) with the can moved to
/// [0, 80, 0]: as given, the 7 mm gap leaves no room for any clamp (every candidate invalid);
/// spaced, its clamps are valid designs.
fn spaced_can() -> Run {
    let text = std::fs::read_to_string(common::shared().join("jobs/can-deskleg.toml")).unwrap();
    let moved = text.replace("[0, 60, 0]", "[0, 80, 0]");
    assert_ne!(moved, text);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("can-deskleg-spaced.toml");
    std::fs::write(&path, moved).unwrap();
    connect(autoconnect::job::load_job(&path).unwrap())
}

/// A small free-form job: the bunny (scaled to 40 mm) held in a shell that lets it lift out,
/// beside a shelf edge; one candidate. The threshold is low because a shell this small and open
/// at the top certifies at about 0.05 once thickened (at 0.1 or 0.05 no solid passes).
fn small_freeform() -> Run {
    let bunny = common::shared_mesh("public/bunny.obj");
    let text = format!(
        r#"units = "mm"
safety_factor = 5.0
[output]
candidates = 1
generated = 4
seed = 3
[[object]]
name = "bunny"
role = "held"
mesh = "{}"
mesh_scale = 25.4
rotate_deg = [90, 0, 0]
mass_kg = 0.05
holder = "free_form"
free_directions = [[0, 0, 1]]
holdability_threshold = 0.04
[[object]]
name = "shelf"
role = "base"
shape = {{ type = "box_edge", point = [0, 60, -10], edge = [1, 0, 0], outward = [0, -1, 0], up = [0, 0, 1], thickness = 18 }}
"#,
        bunny.display()
    );
    connect(autoconnect::job::parse_job(&text, None).unwrap())
}

fn runs() -> &'static Vec<(&'static str, Run)> {
    static RUNS: OnceLock<Vec<(&'static str, Run)>> = OnceLock::new();
    RUNS.get_or_init(|| {
        let demo = autoconnect::examples::demo_job();
        vec![
            ("demo", connect(demo)),
            ("light-handlebar", reference("light-handlebar.toml")),
            ("can-deskleg (spaced)", spaced_can()),
            ("bunny-window", reference("bunny-window.toml")),
            ("small free-form bunny", small_freeform()),
        ]
    })
}

/// Every mesh file a candidate lists (connector, parts, print.3mf, shell parts).
fn mesh_files(out: &Path, c: &serde_json::Value) -> Vec<PathBuf> {
    let mut v = Vec::new();
    for (_, f) in c["files"].as_object().unwrap() {
        for s in f.as_array().cloned().unwrap_or_else(|| vec![f.clone()]) {
            if let Some(s) = s.as_str().filter(|s| s.ends_with(".stl") || s.ends_with(".3mf")) {
                v.push(out.join(s));
            }
        }
    }
    v.sort();
    v.dedup();
    v
}

/// admesh's statistics of an STL: `(label, value)` of its "Processing Statistics" and parts.
fn admesh(path: &Path) -> Vec<(String, f64)> {
    let o = Command::new("admesh").arg(path).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    let mut v = Vec::new();
    for line in text.lines() {
        for field in ["Number of parts", "Degenerate facets", "Edges fixed", "Facets removed", "Facets added", "Facets reversed", "Backwards edges", "Normals fixed"] {
            if let Some(rest) = line.trim_start().strip_prefix(field) {
                let num = rest.trim_start_matches([' ', ':']).split_whitespace().next().unwrap_or("");
                v.push((field.to_string(), num.parse().unwrap_or(f64::NAN)));
            }
        }
    }
    v
}

#[test]
fn every_written_mesh_passes_our_check_admesh_and_prusaslicer_alike() {
    let have_admesh = tool("admesh", "--version");
    let have_prusa = tool("prusa-slicer", "--help");
    let mut checked = 0;
    for (job, run) in runs() {
        for c in run.report["candidates"].as_array().unwrap() {
            for f in mesh_files(&run.out, c) {
                let what = format!("{job} {}: {}", c["id"], f.display());
                let m = io::load(&f).unwrap_or_else(|e| panic!("{what}: {e}"));
                let r = check::inspect(&m);
                assert!(r.printable(), "{what}: {:?}", r.problems());
                assert_eq!(r.degenerate_triangles, 0, "{what}");
                let single = !f.ends_with("print.3mf");
                if have_admesh && f.extension().is_some_and(|e| e == "stl") {
                    for (field, n) in admesh(&f) {
                        let want = if field == "Number of parts" { r.components as f64 } else { 0.0 };
                        assert_eq!(n, want, "{what}: admesh {field}");
                    }
                }
                if have_prusa {
                    let info = autoconnect::slicer::info(&f).unwrap_or_else(|e| panic!("{what}: {e}"));
                    for s in &info {
                        assert_eq!(s.get("manifold").map(String::as_str), Some("yes"), "{what}: {s:?}");
                        for bad in ["open_edges", "degenerate_facets", "facets_removed", "facets_reversed", "backwards_edges"] {
                            assert!(s.get(bad).is_none_or(|v| v.trim() == "0"), "{what}: PrusaSlicer {bad} = {:?}", s.get(bad));
                        }
                    }
                    if single {
                        let parts: f64 = info.iter().filter_map(|s| s.get("number_of_parts")?.trim().parse::<f64>().ok()).sum();
                        assert_eq!(parts, r.components as f64, "{what}: PrusaSlicer's parts");
                        let v: f64 = info.iter().filter_map(|s| s.get("volume")?.parse::<f64>().ok()).sum();
                        assert!((v - r.volume).abs() <= 1e-3 * r.volume, "{what}: volume {v} vs ours {}", r.volume);
                    } else {
                        let objects = c["print"]["parts"].as_array().unwrap().len();
                        assert_eq!(info.len(), objects, "{what}: one object per part");
                    }
                }
                checked += 1;
            }
        }
    }
    assert!(checked >= 40, "only {checked} files checked");
}

#[test]
fn stl_and_3mf_carry_the_same_triangles() {
    for (job, run) in runs() {
        for c in run.report["candidates"].as_array().unwrap() {
            let stl = io::load(&run.out.join(c["files"]["stl"].as_str().unwrap())).unwrap();
            let tmf = io::load(&run.out.join(c["files"]["3mf"].as_str().unwrap())).unwrap();
            let key = |m: &autoconnect::mesh::Mesh| {
                let mut v: Vec<[[u32; 3]; 3]> = (0..m.triangles.len())
                    .map(|t| {
                        let mut k = m.corners(t).map(|p| [p.x as f32, p.y as f32, p.z as f32].map(f32::to_bits));
                        let r = (0..3).min_by_key(|&i| k[i]).unwrap();
                        k.rotate_left(r);
                        k
                    })
                    .collect();
                v.sort();
                v
            };
            assert_eq!(key(&stl), key(&tmf), "{job} {}", c["id"]);
            assert_eq!(c["mesh_check"]["triangles"].as_u64().unwrap() as usize, stl.triangles.len(), "{job} {}: report counts the written triangles", c["id"]);
        }
    }
}

#[test]
fn every_part_is_written_separately_named_and_laid_flat_with_a_bill_of_materials() {
    for (job, run) in runs() {
        for c in run.report["candidates"].as_array().unwrap() {
            let id = c["id"].as_str().unwrap();
            let p = &c["print"];
            let parts = p["parts"].as_array().unwrap_or_else(|| panic!("{job} {id}: no print parts"));
            assert_eq!(parts[0]["name"], "connector", "{job} {id}");
            let components = c["mesh_check"]["components"].as_u64().unwrap() as usize;
            let loose: usize = c["files"].as_object().unwrap().iter().filter(|(k, _)| k.starts_with("shell_parts_")).map(|(_, v)| v.as_array().unwrap().len() / 2).sum();
            let split = parts.iter().filter(|x| x["material"] != "PLA").count();
            assert_eq!(parts.len(), components + loose + split, "{job} {id}: one part per body: {parts:?}");
            let types: Vec<&str> = c["holders"].as_array().unwrap().iter().filter_map(|h| h["type"].as_str()).collect();
            for part in parts {
                let f = run.out.join(part["file"].as_str().unwrap());
                let m = io::load(&f).unwrap();
                let b = m.bbox();
                assert!(b.min.z.abs() < 1e-3, "{job} {id} {}: not on the bed (z from {})", part["name"], b.min.z);
                let after = part["support_after"]["overhang_mm2"].as_f64().unwrap();
                let before = part["support_before"]["overhang_mm2"].as_f64().unwrap();
                let contact = part["support_before"]["bed_contact_mm2"].as_f64().unwrap();
                if contact >= autoconnect::mesh::orient::MIN_CONTACT_MM2 {
                    // `before` is measured on the f64 design, `after` on the f32 file: kept as
                    // designed, the two differ by the rounding (a few 1e-8 of the area).
                    assert!(after <= before * (1.0 + 1e-6) + 1e-6, "{job} {id} {}: support {before} -> {after}", part["name"]);
                }
                // The file holds the orientation the report says.
                let s = autoconnect::mesh::orient::support_area(&m, &nalgebra::Vector3::z());
                assert!((s.overhang_mm2 - after).abs() <= 1e-3 * (1.0 + after), "{job} {id} {}", part["name"]);
            }
            let names: Vec<&str> = parts.iter().map(|x| x["name"].as_str().unwrap()).collect();
            assert!(!names.iter().any(|n| n.starts_with("piece_")), "{job} {id}: unnamed bodies {names:?}");
            if types.contains(&"toggle_clamp") {
                assert!(names.contains(&"toggle_clamp_lever"), "{job} {id}: {names:?}");
            }
            if types.contains(&"cam_pipe_clamp") {
                assert!(names.iter().any(|n| n.ends_with("cam_pipe_clamp_lever")), "{job} {id}: {names:?}");
            }
            let bom = p["bom"].as_array().unwrap();
            let items: Vec<String> = bom.iter().map(|b| format!("{} {}", b["item"].as_str().unwrap(), b["size"].as_str().unwrap())).collect();
            assert!(bom.iter().filter(|b| b["kind"] == "printed").count() == parts.len(), "{job} {id}: {items:?}");
            for (t, needle) in [("toggle_clamp", "M3"), ("cam_pipe_clamp", "M4"), ("strap_pipe_clamp", "strap")] {
                if types.contains(&t) {
                    assert!(items.iter().any(|i| i.contains(needle) && i.contains("mm")), "{job} {id}: {t} needs {needle}: {items:?}");
                }
            }
            if types.contains(&"suction_cup") {
                let cup = parts.iter().find(|x| x["name"] == "suction_cup").unwrap_or_else(|| panic!("{job} {id}: the cup is its own part: {names:?}"));
                assert_eq!(cup["material"], "TPU 95A");
                assert_eq!(parts[0]["material"], "PLA");
                assert!(p["warnings"].as_array().unwrap().iter().any(|w| w.as_str().unwrap().contains("TPU")));
            }
            // print.3mf: one named object per part, each with its orientation as the build transform.
            let model = {
                let bytes = std::fs::read(run.out.join(p["print_3mf"].as_str().unwrap())).unwrap();
                let mut z = zip::ZipArchive::new(std::io::Cursor::new(bytes)).unwrap();
                let mut s = String::new();
                std::io::Read::read_to_string(&mut z.by_name("3D/3dmodel.model").unwrap(), &mut s).unwrap();
                s
            };
            for n in &names {
                assert!(model.contains(&format!("name=\"{n}\"")), "{job} {id}: {n} not in print.3mf");
            }
            assert_eq!(model.matches("<item ").count(), parts.len());
            assert_eq!(model.matches(" transform=\"").count(), parts.len(), "{job} {id}: every part placed by a transform");
        }
    }
}

fn autoconnect() -> Command {
    Command::new(env!("CARGO_BIN_EXE_autoconnect"))
}

#[test]
fn check_and_its_json_end_quietly_when_the_reader_closes_stdout() {
    let (_, run) = &runs()[0];
    let stl = run.out.join("c01/connector.stl");
    for json in [false, true] {
        let mut cmd = autoconnect();
        cmd.arg("check").arg(&stl);
        if json {
            cmd.arg("--json");
        }
        let mut child = cmd.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
        drop(child.stdout.take()); // like `| head -0`: the reader is gone before we write
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("panicked") && !err.contains("Broken pipe"), "json {json}: {err}");
        assert_eq!(o.status.code(), Some(0), "json {json}: {err}");
    }
}

#[test]
fn a_missing_file_is_named_once() {
    let d = tempfile::tempdir().unwrap();
    let o = autoconnect().args(["check", d.path().join("nope.stl").to_str().unwrap()]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(err.matches("nope.stl").count(), 1, "{err}");
    assert_eq!(err.matches("No such file").count(), 1, "{err}");
    let job = d.path().join("job.toml");
    std::fs::write(&job, "[[object]]\nname = \"a\"\nrole = \"held\"\nmass_kg = 1\nmesh = \"gone.stl\"\nholder = \"free_form\"\n[[object]]\nname = \"b\"\nrole = \"base\"\nshape = { type = \"plane\", point = [0, 0, -100], normal = [0, 0, 1] }\n").unwrap();
    let o = autoconnect().args(["connect", job.to_str().unwrap(), "--out", d.path().join("out").to_str().unwrap(), "-q"]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.matches("gone.stl").count(), 1, "{err}");
    assert_eq!(err.matches("No such file").count(), 1, "{err}");
}

#[test]
fn a_rod_radius_below_the_required_one_warns_on_render() {
    let (_, run) = &runs()[1];
    let asm = run.out.join("c01/assembly.scad");
    let required = run.report["candidates"][0]["rod"]["required_radius_mm"].as_f64().unwrap();
    let d = tempfile::tempdir().unwrap();
    let o = autoconnect()
        .args(["render", asm.to_str().unwrap(), "--out", d.path().join("thin.stl").to_str().unwrap(), "-D", "rod_r=1"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let shown = autoconnect::assembly::num_up(required);
    assert!(err.contains("warning: -D rod_r=1") && err.contains(&format!("below the {shown} ")), "{err}");
    // At or above the required radius, and at the radius the file itself was written with: no
    // warning (the comment's minimum is never above the rod it sits over).
    let text = std::fs::read_to_string(&asm).unwrap();
    let written = text.lines().find_map(|l| l.strip_prefix("rod_r = ")).and_then(|l| l.split(';').next()).unwrap().to_string();
    assert!(text.contains(&format!("the load needs at least {shown} mm")), "{text}");
    for value in [written, format!("{}", required + 0.5)] {
        let o = autoconnect()
            .args(["render", asm.to_str().unwrap(), "--out", d.path().join("ok.stl").to_str().unwrap(), "--force", "-D", &format!("rod_r={value}")])
            .output()
            .unwrap();
        assert!(!String::from_utf8_lossy(&o.stderr).contains("warning"), "rod_r={value}: {}", String::from_utf8_lossy(&o.stderr));
    }
}

#[test]
fn mesh_scale_sizes_a_mesh_in_arbitrary_units() {
    // The bunny's file units: x 25.4 ("in") and mesh_scale = 25.4 with mm give the same scene.
    let (_, run) = &runs()[4];
    let bbox = &run.report["objects"][0]["bbox_mm"];
    let size: Vec<f64> = (0..3).map(|k| bbox[1][k].as_f64().unwrap() - bbox[0][k].as_f64().unwrap()).collect();
    let reference = autoconnect::job::load_job(&common::shared().join("jobs/bunny-window.toml")).unwrap();
    let scene = autoconnect::scene::build_scene(&reference).unwrap();
    let want = scene.held.mesh.as_ref().unwrap().bbox().size();
    for k in 0..3 {
        assert!((size[k] - want[k]).abs() < 1e-6, "axis {k}: {} vs {}", size[k], want[k]);
    }
}

#[test]
fn a_crease_sliver_gets_the_normal_admesh_computes_for_it() {
    // One triangle of a mug shell's written connector (c06, 0.59 x 0.75 x 1.34 mm, 0.5 um^2):
    // its corners are nearly collinear, so an f32 or an exact normal is more than admesh's
    // 0.001 away from the one admesh computes, and admesh reported "normals fixed: 1".
    if !tool("admesh", "--version") {
        return;
    }
    let corners: [[f32; 3]; 3] = [
        [44.946_987, 12.368_67, 45.678_27],
        [45.477_623, 12.474_649, 45.907_635],
        [46.154_43, 12.609_82, 46.200_184],
    ];
    // Closed by an apex 5 mm behind it (admesh reports nothing for an open single triangle);
    // flipping the sliver's long edge would duplicate an edge, so it stays as it is.
    let mut v: Vec<nalgebra::Point3<f64>> = corners.iter().map(|p| nalgebra::Point3::new(p[0] as f64, p[1] as f64, p[2] as f64)).collect();
    let n = (v[1] - v[0]).cross(&(v[2] - v[0])).normalize();
    let centre = nalgebra::Point3::from((v[0].coords + v[1].coords + v[2].coords) / 3.0);
    v.push(centre - n * 5.0);
    let mesh = autoconnect::mesh::Mesh::new(v, vec![[0, 1, 2], [1, 0, 3], [2, 1, 3], [0, 2, 3]]);
    assert!(check::inspect(&mesh).printable());
    let d = tempfile::tempdir().unwrap();
    let path = d.path().join("sliver.stl");
    std::fs::write(&path, io::stl_bytes(&mesh)).unwrap();
    let stats = admesh(&path);
    let fixed = stats.iter().find(|(k, _)| k == "Normals fixed").map(|s| s.1);
    assert_eq!(fixed, Some(0.0), "{stats:?}");
}
