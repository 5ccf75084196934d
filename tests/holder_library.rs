//! Integration tests: holder_library (the .scad modules, the parameter table, the grip CSVs
//! and the analytic volume, cross-checked against OpenSCAD renders).

use crate::common;
use autoconnect::holders::grip_model;
use autoconnect::holders::table::{self, GripTable, HolderSpec};
use autoconnect::holders::volume::volume_mm3_fn;
use autoconnect::holders::HolderKind;
use autoconnect::mesh;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::process::Command;

fn scad_source(kind: HolderKind) -> &'static str {
    let path = format!("holders/{}.scad", kind.name());
    table::library_files().into_iter().find(|(p, _)| *p == path).map(|(_, s)| s).expect("library file of every kind")
}

/// `(name, default)` of every argument in the signature of `module <name>(...)`.
fn module_signature(source: &str, name: &str) -> Vec<(String, f64)> {
    let head = format!("module {name}(");
    let start = source.find(&head).unwrap_or_else(|| panic!("no `{head}` in the source")) + head.len();
    let end = start + source[start..].find(')').expect("closing parenthesis");
    source[start..end]
        .split(',')
        .map(|arg| {
            let (n, d) = arg.split_once('=').unwrap_or_else(|| panic!("argument {arg:?} of {name} has no default"));
            (n.trim().to_string(), d.trim().parse().unwrap_or_else(|_| panic!("default of {arg:?} is not a number")))
        })
        .collect()
}

/// Writes the embedded library into a fresh temporary directory.
fn library_dir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("temp dir");
    for (rel, src) in table::library_files() {
        let p = dir.path().join(rel);
        std::fs::create_dir_all(p.parent().expect("parent")).expect("mkdir");
        std::fs::write(p, src).expect("write library file");
    }
    dir
}

struct Render {
    stderr: String,
    stl: Option<PathBuf>,
}

/// Renders `kind(args...)` (plus `echo(kind_anchor(args...))`) with `-D name=value` for each
/// argument, `fn` last.
fn render(lib: &Path, tag: &str, kind: HolderKind, names: &[String], values: &[f64], fn_: u32) -> Render {
    let takes_fn = module_signature(scad_source(kind), kind.name()).last().is_some_and(|(n, _)| n == "fn");
    let call: Vec<String> = names.iter().map(|n| format!("{n} = {n}")).chain(takes_fn.then(|| "fn = fn_".to_string())).collect();
    let src = format!(
        "use <holders/{k}.scad>\necho(anchor = {k}_anchor({c}));\n{k}({c});\n",
        k = kind.name(),
        c = call.join(", ")
    );
    let scad = lib.join(format!("{tag}.scad"));
    std::fs::write(&scad, src).expect("write case");
    let stl = lib.join(format!("{tag}.stl"));
    let mut cmd = Command::new("openscad");
    cmd.arg("-o").arg(&stl).arg(&scad);
    for (n, v) in names.iter().zip(values) {
        cmd.arg("-D").arg(format!("{n}={v}"));
    }
    if takes_fn {
        cmd.arg("-D").arg(format!("fn_={fn_}"));
    }
    let out = cmd.output().expect("run openscad");
    Render { stderr: String::from_utf8_lossy(&out.stderr).into_owned(), stl: out.status.success().then_some(stl).filter(|p| p.exists()) }
}

fn all_values(spec: &HolderSpec, mut pick: impl FnMut(f64, f64, f64) -> f64) -> Vec<f64> {
    // A typical fit value: the middle of the range, at most 17 mm above its minimum.
    let mut out = Vec::new();
    for f in &spec.fit {
        out.push(pick(f.min, f.max, (0.5 * (f.min + f.max)).min(f.min + 17.0)));
    }
    for p in &spec.params {
        out.push(pick(p.min, p.max, p.default));
    }
    out
}

/// The cases rendered per holder: defaults, all-min, all-max and two seeded random points.
fn cases(spec: &HolderSpec) -> Vec<(String, Vec<f64>, u32)> {
    let mut out = vec![
        ("default".to_string(), all_values(spec, |_, _, d| d), 48),
        ("min".to_string(), all_values(spec, |lo, _, _| lo), 48),
        ("max".to_string(), all_values(spec, |_, hi, _| hi), 48),
    ];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(41 + spec.kind as u64);
    for i in 0..2 {
        let v = all_values(spec, |lo, hi, _| ((lo + rng.gen::<f64>() * (hi - lo)) * 100.0).round() / 100.0);
        out.push((format!("random{i}"), v, [32, 40][i]));
    }
    out
}

#[test]
fn scad_modules_take_the_table_arguments_in_order_with_the_table_defaults() {
    for kind in HolderKind::ALL {
        let spec = table::spec(kind);
        let src = scad_source(kind);
        let mut sig = module_signature(src, kind.name());
        if sig.last().map(|(n, _)| n.as_str()) == Some("fn") {
            sig.pop();
        }
        let names: Vec<String> = sig.iter().map(|(n, _)| n.clone()).collect();
        assert_eq!(names, spec.argument_names(), "{}: module arguments vs data/holders.toml", kind.name());
        for ((n, d), p) in sig[spec.fit.len()..].iter().zip(&spec.params) {
            assert_eq!(*d, p.default, "{}: default of {n}", kind.name());
        }
        let anchor = format!("function {}_anchor(", kind.name());
        let anchor_sig = src.split(&anchor).nth(1).and_then(|s| s.split(')').next()).expect("anchor function");
        let module_sig = src.split(&format!("module {}(", kind.name())).nth(1).and_then(|s| s.split(')').next()).expect("module");
        assert_eq!(anchor_sig, module_sig, "{}: the anchor takes the module's arguments", kind.name());
        // Nothing else public: every other module/function name starts with `_`.
        for line in src.lines() {
            for kw in ["module ", "function "] {
                if let Some(rest) = line.strip_prefix(kw) {
                    let name = rest.split('(').next().unwrap_or("").trim();
                    assert!(
                        name == kind.name() || name == format!("{}_anchor", kind.name()) || name.starts_with('_'),
                        "{}: public helper {name}",
                        kind.name()
                    );
                }
            }
        }
    }
}

#[test]
fn grip_csv_columns_are_the_fit_and_parameter_names() {
    for kind in HolderKind::ALL {
        let spec = table::spec(kind);
        let header = table::grip_csv(kind).lines().find(|l| !l.starts_with('#')).expect("header");
        let mut want = spec.argument_names();
        want.extend(["force_n".to_string(), "torque_nm".to_string()]);
        assert_eq!(header.split(',').map(str::to_string).collect::<Vec<_>>(), want, "{}", kind.name());
        assert!((15..=25).contains(&spec.grip.points.len()), "{}: {} samples", kind.name(), spec.grip.points.len());
        for (p, _) in spec.grip.points.iter().zip(&spec.grip.force_n) {
            let bounds = spec.fit.iter().map(|f| (f.min, f.max)).chain(spec.params.iter().map(|q| (q.min, q.max)));
            for (v, (lo, hi)) in p.iter().zip(bounds) {
                assert!(*v >= lo && *v <= hi, "{}: sample {v} outside [{lo}, {hi}]", kind.name());
            }
        }
    }
}

#[test]
fn grip_csvs_equal_the_model_output() {
    for kind in HolderKind::ALL {
        let text = table::grip_csv(kind);
        if !text.starts_with("# source: model") {
            continue; // replaced by measurements (see data/README.md)
        }
        let spec = table::spec(kind);
        let model = grip_model::csv_text(kind, &spec.fit, &spec.params);
        let regenerated = GripTable::from_csv(kind.name(), &spec.argument_names(), &model).expect("model CSV parses");
        let stored = &spec.grip;
        assert_eq!(stored.points, regenerated.points, "{}: sample points differ; run `cargo test --test suite regenerate -- --ignored`", kind.name());
        for (a, b) in stored.force_n.iter().zip(&regenerated.force_n).chain(stored.torque_nm.iter().zip(&regenerated.torque_nm)) {
            assert!((a - b).abs() <= 1e-3 + 1e-6 * b.abs(), "{}: stored {a} vs model {b}; regenerate", kind.name());
        }
    }
}

#[test]
#[ignore = "writes data/grip/*.csv; run with `cargo test --test suite regenerate -- --ignored`"]
fn regenerate_grip_csvs_from_the_model() {
    for kind in HolderKind::ALL {
        let (_, _, fit, params) = table::parameters(table::HOLDERS_TOML, kind).expect("table");
        let path = common::repo().join("data/grip").join(format!("{}.csv", kind.name()));
        std::fs::write(path, grip_model::csv_text(kind, &fit, &params)).expect("write csv");
    }
}

#[test]
fn grip_never_drops_as_walls_thicken_or_holders_widen() {
    let grows = ["wall_t", "width", "jaw_t", "skirt_t", "strap_w", "cup_d", "interference", "wrap_deg", "cam_e", "lip_d", "squeeze"];
    for kind in HolderKind::ALL {
        let spec = table::spec(kind);
        let nf = spec.fit.len();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for _ in 0..20 {
            let base: Vec<f64> = spec.fit.iter().map(|f| (f.min, f.max)).chain(spec.params.iter().map(|p| (p.min, p.max))).map(|(lo, hi)| lo + rng.gen::<f64>() * (hi - lo)).collect();
            for (j, p) in spec.params.iter().enumerate().filter(|(_, p)| grows.contains(&p.name.as_str())) {
                let mut prev = f64::NEG_INFINITY;
                for s in 0..=10 {
                    let mut x = base.clone();
                    x[nf + j] = p.min + (p.max - p.min) * s as f64 / 10.0;
                    let g = grip_model::grip(kind, &x[..nf], &x[nf..]);
                    assert!(g.force_n.is_finite() && g.force_n >= 0.0 && g.torque_nm >= 0.0);
                    assert!(g.force_n >= prev - 1e-9, "{}: force drops as {} rises at {x:?}", kind.name(), p.name);
                    prev = g.force_n;
                }
            }
        }
        let typical = all_values(spec, |_, _, d| d);
        let g = grip_model::grip(kind, &typical[..nf], &typical[nf..]);
        assert!(g.force_n > 1.0 && g.torque_nm > 0.01, "{}: default grip {g:?} is implausibly weak", kind.name());
    }
}

#[test]
fn library_files_hold_every_holder_and_the_rod() {
    let files = table::library_files();
    for kind in HolderKind::ALL {
        assert!(scad_source(kind).contains(&format!("module {}(", kind.name())));
    }
    assert!(files.iter().any(|(p, s)| *p == "rod.scad" && s.contains("module rod(")));
    assert_eq!(files.len(), 7);
}

fn parse_anchor(stderr: &str) -> Option<[f64; 6]> {
    let line = stderr.lines().find(|l| l.starts_with("ECHO: anchor = "))?;
    let nums: Vec<f64> = line["ECHO: anchor = ".len()..]
        .split(|c: char| c == '[' || c == ']' || c == ',' || c.is_whitespace())
        .filter(|s| !s.is_empty())
        .filter_map(|s| s.parse().ok())
        .collect();
    (nums.len() == 6).then(|| [nums[0], nums[1], nums[2], nums[3], nums[4], nums[5]])
}

#[test]
fn analytic_volume_matches_openscad_renders_within_two_percent() {
    if !common::openscad_available() {
        return;
    }
    let lib = library_dir();
    let jobs: Vec<(HolderKind, String, Vec<f64>, u32)> = HolderKind::ALL
        .into_iter()
        .flat_map(|k| cases(table::spec(k)).into_iter().map(move |(tag, v, f)| (k, tag, v, f)))
        .collect();
    let started = std::time::Instant::now();
    let results: Vec<String> = jobs
        .par_iter()
        .map(|(kind, tag, values, fn_)| {
            let spec = table::spec(*kind);
            let names = spec.argument_names();
            let r = render(lib.path(), &format!("{}_{tag}", kind.name()), *kind, &names, values, *fn_);
            assert!(
                !r.stderr.contains("WARNING") && !r.stderr.contains("ERROR"),
                "{} {tag} {values:?}: openscad said\n{}",
                kind.name(),
                r.stderr
            );
            let stl = r.stl.unwrap_or_else(|| panic!("{} {tag}: no STL\n{}", kind.name(), r.stderr));
            let m = mesh::io::load(&stl).expect("load STL");
            let report = mesh::check::inspect(&m);
            assert!(report.printable(), "{} {tag}: {:?}", kind.name(), report.problems());
            let nf = spec.fit.len();
            let analytic = volume_mm3_fn(*kind, &values[..nf], &values[nf..], *fn_);
            let err = (analytic - report.volume) / report.volume;
            assert!(err.abs() < 0.02, "{} {tag} {values:?}: analytic {analytic} vs rendered {}", kind.name(), report.volume);
            // The anchor lies on the outermost face in its direction.
            let a = parse_anchor(&r.stderr).unwrap_or_else(|| panic!("{} {tag}: no anchor echo\n{}", kind.name(), r.stderr));
            let (pos, dir) = ([a[0], a[1], a[2]], [a[3], a[4], a[5]]);
            let reach = m.vertices.iter().map(|v| v.x * dir[0] + v.y * dir[1] + v.z * dir[2]).fold(f64::MIN, f64::max);
            let along = pos[0] * dir[0] + pos[1] * dir[1] + pos[2] * dir[2];
            assert!((reach - along).abs() < 1e-3, "{} {tag}: anchor {pos:?} is not on the outer face (max {reach})", kind.name());
            format!("{} {tag}: rendered {:.1} mm3, analytic {:.1} mm3, error {:+.4}%", kind.name(), report.volume, analytic, 100.0 * err)
        })
        .collect();
    for r in &results {
        eprintln!("{r}");
    }
    eprintln!("{} renders in {:.1} s", results.len(), started.elapsed().as_secs_f64());
}

#[test]
fn an_out_of_bound_argument_stops_the_module_with_its_name() {
    if !common::openscad_available() {
        return;
    }
    let lib = library_dir();
    let jobs: Vec<(HolderKind, usize, bool)> =
        HolderKind::ALL.into_iter().flat_map(|k| (0..table::spec(k).argument_names().len()).map(move |i| (k, i, i % 2 == 0))).collect();
    jobs.par_iter().for_each(|&(kind, i, high)| {
        let spec = table::spec(kind);
        let names = spec.argument_names();
        let mut values = all_values(spec, |_, _, d| d);
        let (lo, hi) = spec.fit.iter().map(|f| (f.min, f.max)).chain(spec.params.iter().map(|p| (p.min, p.max))).nth(i).expect("bound");
        values[i] = if high { hi + 0.5 * (hi - lo) } else { lo - 0.25 * (hi - lo) - 0.1 };
        let r = render(lib.path(), &format!("{}_bad{i}", kind.name()), kind, &names, &values, 48);
        assert!(r.stl.is_none(), "{}: {} = {} rendered anyway", kind.name(), names[i], values[i]);
        assert!(
            r.stderr.contains("Assertion") && r.stderr.contains(&format!("{} must be in", names[i])),
            "{}: {} = {} gave\n{}",
            kind.name(),
            names[i],
            values[i],
            r.stderr
        );
    });
}

#[test]
fn the_rod_joins_its_two_points() {
    if !common::openscad_available() {
        return;
    }
    let lib = library_dir();
    let scad = lib.path().join("rod_case.scad");
    std::fs::write(&scad, "use <rod.scad>\nrod([1, 2, 3], [21, -8, 33], 4, 32);\n").expect("write");
    let stl = lib.path().join("rod_case.stl");
    let out = Command::new("openscad").arg("-o").arg(&stl).arg(&scad).output().expect("openscad");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success() && !stderr.contains("WARNING"), "{stderr}");
    let m = mesh::io::load(&stl).expect("load");
    let len = (20f64 * 20.0 + 100.0 + 900.0).sqrt();
    let want = 16.0 * 16.0 * (2.0 * std::f64::consts::PI / 32.0).sin() * len;
    assert!((m.volume() - want).abs() / want < 1e-3, "rod volume {} vs {want}", m.volume());
    let b = m.bbox();
    assert!((b.min.x - (1.0 - 4.0)).abs() < 4.0 && (b.max.z - (33.0 + 4.0)).abs() < 4.0);
}
