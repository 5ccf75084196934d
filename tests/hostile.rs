//! Hostile and careless input (issue 13): no code injection, no lost files, no hang, no crash.
//! Each test is headed by the input that broke it.

use crate::common;
use autoconnect::render::{self, Engine};
use std::path::Path;
use std::process::Command;

fn autoconnect() -> Command {
    Command::new(env!("CARGO_BIN_EXE_autoconnect"))
}

/// A fast two-cylinder job (one candidate) with the given object names.
fn cylinder_job(held: &str, base: &str) -> String {
    let q = |s: &str| serde_json::to_string(s).unwrap(); // a TOML basic string is a JSON string
    format!(
        r#"units = "mm"
[output]
candidates = 1
generated = 1
[[object]]
name = {}
role = "held"
mass_kg = 0.4
center_of_mass = [0, 70, 0]
shape = {{ type = "cylinder", point = [0, 70, 0], axis = [0, 0, 1], diameter = 70 }}
[[object]]
name = {}
role = "base"
shape = {{ type = "cylinder", point = [0, 0, 0], axis = [0.5, 0, 1], diameter = 35 }}
"#,
        q(held),
        q(base)
    )
}

/// `connect`'s exit code when it wrote its folder with `--engine none`: nothing was rendered,
/// so no candidate's final mesh was checked and none is valid (4).
const WRITTEN_NONE_CHECKED: i32 = autoconnect::commands::NO_VALID_CANDIDATE as i32;

/// Runs `connect` (no meshes, no pictures) on `job` written into `dir`; returns (code, stderr).
fn connect_in(dir: &Path, job: &str, out: &Path, extra: &[&str]) -> (i32, String) {
    std::fs::create_dir_all(dir).unwrap();
    let job_path = dir.join("job.toml");
    std::fs::write(&job_path, job).unwrap();
    let o = autoconnect()
        .arg("connect")
        .arg(&job_path)
        .arg("--out")
        .arg(out)
        .args(["--engine", "none", "--no-previews", "-q"])
        .args(extra)
        .output()
        .unwrap();
    (o.status.code().unwrap_or(-1), String::from_utf8_lossy(&o.stderr).into_owned())
}

fn volume(path: &Path, engine: Engine) -> f64 {
    render::render_file(path, &[], engine).unwrap_or_else(|e| panic!("{}: {e}", path.display())).volume()
}

/// Input that broke it: `name = "L */ cube(778); /* "` and a job folder named
/// `a\ncube(555);\n` put live cubes into assembly.scad (469,102,232 mm^3 reported).
#[test]
fn names_and_the_job_path_cannot_inject_scad_code() {
    let d = tempfile::tempdir().unwrap();
    let clean_dir = d.path().join("clean");
    let (code, err) = connect_in(&clean_dir, &cylinder_job("L", "B"), &clean_dir.join("out"), &[]);
    assert_eq!(code, WRITTEN_NONE_CHECKED, "{err}");
    let hostile_dir = d.path().join("a\ncube(555);\n*/ cube(556); /*");
    let (code, err) = connect_in(
        &hostile_dir,
        &cylinder_job("L */ cube(778); /* ", "B // \"q\" \\ ] [Hidden] 日本 🚲"),
        &hostile_dir.join("out"),
        &[],
    );
    assert_eq!(code, WRITTEN_NONE_CHECKED, "{err}");
    let clean = volume(&clean_dir.join("out/c01/assembly.scad"), Engine::Embedded);
    let assembly = hostile_dir.join("out/c01/assembly.scad");
    let text = std::fs::read_to_string(&assembly).unwrap();
    assert!(text.contains("日本 🚲"), "unicode names are kept in comments");
    let embedded = volume(&assembly, Engine::Embedded);
    assert!((embedded - clean).abs() <= 1e-6 * clean, "embedded: {embedded} vs clean {clean}");
    if common::openscad_available() {
        let theirs = volume(&assembly, Engine::OpenScad);
        assert!((theirs - clean).abs() <= 0.005 * clean, "openscad: {theirs} vs clean {clean}");
    }
}

/// Input that broke it: a 300 KB object name made `connect` take 588 s and write 150 MB.
#[test]
fn overlong_names_and_control_characters_are_refused_by_name() {
    let d = tempfile::tempdir().unwrap();
    for (name, needle) in [
        ("x".repeat(300_000), "300000 characters"),
        ("L\ncube(777);\n//".to_string(), "control character"),
        ("nul\0".to_string(), "control character"),
    ] {
        let out = d.path().join("out");
        let (code, err) = connect_in(d.path(), &cylinder_job(&name, "B"), &out, &[]);
        assert_eq!(code, 1, "{err}");
        assert!(err.contains(needle) && err.contains("job.toml"), "{err}");
        assert!(err.len() < 400, "the message does not repeat the whole name: {} bytes", err.len());
        assert!(!out.exists());
    }
}

/// The gallery page with hostile names: no markup from the names reaches the HTML.
#[test]
fn hostile_names_are_text_in_index_html() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("<b>job</b>");
    std::fs::create_dir_all(&dir).unwrap();
    let job_path = dir.join("job.toml");
    std::fs::write(&job_path, cylinder_job("<script>alert(1)</script>", "B\" onload=\"x")).unwrap();
    let out = dir.join("out");
    let o = autoconnect().arg("connect").arg(&job_path).arg("--out").arg(&out).args(["--engine", "none", "-q"]).output().unwrap();
    assert_eq!(o.status.code(), Some(WRITTEN_NONE_CHECKED), "{}", String::from_utf8_lossy(&o.stderr));
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(!html.contains("<script>alert") && !html.contains("<b>job") && !html.contains("\" onload=\"x"), "{html}");
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["objects"][0]["name"], "<script>alert(1)</script>");
}

fn stray_folders(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".autoconnect"))
        .collect()
}

/// Input that broke it: `connect jd/job.toml --out jd --force` deleted job.toml and notes.txt;
/// `--out . --force` failed with "Device or resource busy" and left a staging folder.
#[test]
fn force_never_replaces_the_job_folder_or_the_working_directory() {
    let d = tempfile::tempdir().unwrap();
    let jd = d.path().join("jd");
    std::fs::create_dir_all(&jd).unwrap();
    std::fs::write(jd.join("notes.txt"), "mine").unwrap();
    for (out, cwd) in [(jd.clone(), d.path().to_path_buf()), (jd.join(".."), d.path().to_path_buf()), (Path::new(".").to_path_buf(), jd.clone())] {
        std::fs::write(jd.join("job.toml"), cylinder_job("L", "B")).unwrap();
        let o = autoconnect()
            .current_dir(&cwd)
            .arg("connect")
            .arg(jd.join("job.toml"))
            .arg("--out")
            .arg(&out)
            .args(["--force", "--engine", "none", "--no-previews", "-q"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{}: {err}", out.display());
        assert!(err.contains("refusing to use it as the output folder"), "{err}");
        assert_eq!(std::fs::read_to_string(jd.join("notes.txt")).unwrap(), "mine");
        assert!(jd.join("job.toml").exists());
        assert!(stray_folders(d.path()).is_empty() && stray_folders(&jd).is_empty());
    }
}

/// Input that broke it: SIGINT or SIGTERM during `connect` left a `.autoconnect-*` staging
/// folder (101 MB - 1 GB) beside --out.
#[test]
fn an_interrupted_run_leaves_no_staging_folder_and_no_output() {
    let mug = common::shared().join("jobs/mug-chairarm.toml");
    if !mug.exists() {
        return;
    }
    for sig in ["TERM", "INT"] {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("out");
        let mut child = autoconnect()
            .arg("connect")
            .arg(&mug)
            .arg("--out")
            .arg(&out)
            .args(["-q", "--no-previews"])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let t = std::time::Instant::now();
        while stray_folders(d.path()).is_empty() && t.elapsed().as_secs() < 60 {
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        assert!(!stray_folders(d.path()).is_empty(), "the run stages its output beside --out");
        std::thread::sleep(std::time::Duration::from_millis(300));
        let ok = Command::new("kill").arg(format!("-{sig}")).arg(child.id().to_string()).status().unwrap().success();
        assert!(ok);
        let status = child.wait().unwrap();
        assert!(!status.success(), "SIG{sig}: {status:?}");
        assert!(stray_folders(d.path()).is_empty(), "SIG{sig}: {:?}", stray_folders(d.path()));
        assert!(!out.exists(), "SIG{sig}: the claimed output folder is given back");
    }
}

/// A staging folder left by a run that was killed with SIGKILL (no handler runs) is removed
/// by the next run beside it, which says so in the report's warnings.
#[test]
fn a_stale_staging_folder_is_cleaned_by_the_next_run() {
    let d = tempfile::tempdir().unwrap();
    let stale = d.path().join(".autoconnect-stage-4294967-dead");
    std::fs::create_dir_all(stale.join("c01")).unwrap();
    let out = d.path().join("out");
    let (code, err) = connect_in(&d.path().join("jd"), &cylinder_job("L", "B"), &out, &[]);
    assert_eq!(code, WRITTEN_NONE_CHECKED, "{err}");
    assert!(!stale.exists());
    let report = std::fs::read_to_string(out.join("report.json")).unwrap();
    assert!(report.contains("killed"), "{report}");
}

/// Renders `src` (written to a temp file) with the embedded engine on a thread with a 2 MiB
/// stack (rayon's default, where the pipeline renders), returning the error text or the volume.
fn render_small_stack(src: &str) -> Result<f64, String> {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("hostile.scad");
    std::fs::write(&p, src).unwrap();
    let t = std::time::Instant::now();
    let r = std::thread::Builder::new()
        .stack_size(2 << 20)
        .spawn(move || render::render_file(&p, &[], Engine::Embedded).map(|m| m.volume()).map_err(|e| e.to_string()))
        .unwrap()
        .join()
        .expect("no stack overflow, no panic");
    assert!(t.elapsed().as_secs() < 60, "took {:?}", t.elapsed());
    r
}

fn assert_limit(src: &str, needles: &[&str]) {
    let e = render_small_stack(src).expect_err(src.get(..80).unwrap_or(src));
    assert!(e.contains("hostile.scad\", line"), "file, line and column: {e}");
    for n in needles {
        assert!(e.contains(n), "'{n}' missing from: {e}");
    }
}

/// Input that broke it: `function f(n) = f(n + 1); x = f(0); cube(1);` never returned.
#[test]
fn endless_recursion_is_an_error_like_openscad() {
    assert_limit("function f(n) = f(n + 1);\nx = f(0);\ncube(1);\n", &["Recursion detected calling function 'f'", "line 2, column 5"]);
    assert_limit("function g(n) = n == 0 ? 0 : 1 + g(n - 1);\nx = g(100000);\ncube(1);\n", &["Recursion detected calling 'g'"]);
    assert_limit("module m(n) { m(n + 1); }\nm(0);\n", &["nest more than"]);
    assert_limit("function a(n) = b(n) + 1;\nfunction b(n) = a(n) + 1;\nx = a(0);\ncube(1);\n", &["Recursion detected"]);
    // Deep expressions inside deep recursion: the evaluator's stack guard, not a crash.
    let body = format!("{}f(n - 1){}", "(1 + ".repeat(150), ")".repeat(150));
    let src = format!("function f(n) = n == 0 ? 0 : {body};\nx = f(4900);\ncube(1);\n");
    match render_small_stack(&src) {
        Ok(v) => assert!((v - 1.0).abs() < 1e-9),
        Err(e) => assert!(e.contains("nest too deeply") || e.contains("Recursion detected"), "{e}"),
    }
}

/// Input that broke it: 10,000 chained `translate([0,0,0])` before `cube(1)`, or 100,000
/// nested `[`: stack overflow, SIGABRT.
#[test]
fn deep_nesting_is_an_error_never_a_crash() {
    assert_limit(&format!("{}cube(1);", "translate([0,0,0]) ".repeat(10_000)), &["nests more than"]);
    assert_limit(&format!("x = {}{};\ncube(1);", "[".repeat(100_000), "]".repeat(100_000)), &["nests more than"]);
    assert_limit(&format!("x = {}1;\ncube(1);", "-".repeat(100_000)), &["nests more than"]);
    // Geometry nested as deep as the source allows builds on a 2 MiB stack.
    let v = render_small_stack(&format!("{}cube(1);", "translate([0,0,0]) ".repeat(150))).unwrap();
    assert!((v - 1.0).abs() < 1e-9);
    // Recursion that nests geometry close to the limit (three counted levels per call, a
    // transform and a union each in the tree) also builds.
    let v = render_small_stack("module m(n) { translate([0, 0, 0]) { cube(1); if (n > 0) m(n - 1); } }\nm(320);\n").unwrap();
    assert!((v - 1.0).abs() < 1e-9);
    assert_limit("module m(n) { translate([0, 0, 0]) { cube(1); if (n > 0) m(n - 1); } }\nm(400);\n", &["nest more than"]);
}

/// Input that broke it: `for (i = [0:1e9]) translate([i,0,0]) cube(1);` aborted with "memory
/// allocation failed" (exit 134).
#[test]
fn huge_loops_lists_and_geometry_are_errors() {
    assert_limit("for (i = [0:1e9]) translate([i,0,0]) cube(1);\n", &["too many elements (1000000001)", "column 10"]);
    assert_limit("x = [for (i = [0:1e7]) i];\ncube(1);\n", &["too many elements"]);
    assert_limit("for (i = [0:999], j = [0:999]) translate([i, j, 0]) cube(1);\n", &["primitives"]);
    assert_limit("x = [for (i = [0:99999]) for (j = [0:999]) i];\ncube(1);\n", &["more than"]);
    assert_limit("sphere(1, $fn = 1e9);\n", &["vertices"]);
    assert_limit("linear_extrude(10, slices = 1e9, twist = 10) square(1);\n", &["vertices"]);
    assert_limit("x = [for (i = 0; true; i = i + 1) i];\ncube(1);\n", &["for (;;) comprehension ran more than"]);
    // Sharing makes lists that print exponentially large.
    let doubling: String = (0..60).map(|k| format!("x{} = [x{k}, x{k}];\n", k + 1)).collect();
    assert_limit(&format!("x0 = 1;\n{doubling}echo(x60);\ncube(1);\n"), &["echo() would print more than"]);
    let v = render_small_stack(&format!("x0 = 1;\n{doubling}echo(len(x60));\ncube(1);\n")).unwrap();
    assert!((v - 1.0).abs() < 1e-9);
}
