//! Property tests: random and mutated inputs thrown at the mesh readers (OBJ, STL, OFF, 3MF),
//! the TOML job loader and the .scad lexer/parser/evaluator. Every input must give `Ok` or an
//! error that names the file, never a panic and never a hang past the per-input time limit.
//!
//! Inputs come from `proptest` strategies drawn from a seeded ChaCha generator (seed printed,
//! `AUTOCONNECT_FUZZ_SEED` overrides it), run by a small driver with a time budget: a short
//! one in `cargo test`, a long one with `cargo test --test suite fuzz -- --ignored`
//! (`AUTOCONNECT_FUZZ_SECS` per target, default 600).

use autoconnect::{job, mesh, render};
use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use std::panic::AssertUnwindSafe;
use std::path::Path;
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// One mutation of a seed input; positions are fractions of its length.
#[derive(Clone, Debug)]
enum Mutation {
    Flip(f64, u8),
    Set(f64, u8),
    Insert(f64, Vec<u8>),
    Token(f64, usize),
    Delete(f64, usize),
    Truncate(f64),
    Duplicate(f64, usize),
}

fn at(pos: f64, len: usize) -> usize {
    ((pos * len as f64) as usize).min(len)
}

fn apply(seed: &[u8], muts: &[Mutation], tokens: &[&str]) -> Vec<u8> {
    let mut b = seed.to_vec();
    for m in muts {
        let n = b.len();
        match m {
            Mutation::Flip(p, bit) if n > 0 => {
                let i = at(*p, n - 1);
                b[i] ^= 1 << (bit % 8);
            }
            Mutation::Set(p, v) if n > 0 => {
                let i = at(*p, n - 1);
                b[i] = *v;
            }
            Mutation::Insert(p, bytes) => {
                let i = at(*p, n);
                b.splice(i..i, bytes.iter().copied());
            }
            Mutation::Token(p, k) => {
                let i = at(*p, n);
                let t = tokens[k % tokens.len()].as_bytes();
                b.splice(i..i, t.iter().copied());
            }
            Mutation::Delete(p, len) => {
                let i = at(*p, n);
                let j = (i + len).min(n);
                b.drain(i..j);
            }
            Mutation::Truncate(p) => b.truncate(at(*p, n)),
            Mutation::Duplicate(p, len) => {
                let i = at(*p, n);
                let j = (i + len).min(n);
                let chunk: Vec<u8> = b[i..j].to_vec();
                b.splice(j..j, chunk);
            }
            _ => {}
        }
    }
    b
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let pos = 0.0..1.0f64;
    prop_oneof![
        (pos.clone(), any::<u8>()).prop_map(|(p, b)| Mutation::Flip(p, b)),
        (pos.clone(), any::<u8>()).prop_map(|(p, b)| Mutation::Set(p, b)),
        (pos.clone(), prop::collection::vec(any::<u8>(), 0..16)).prop_map(|(p, b)| Mutation::Insert(p, b)),
        (pos.clone(), any::<usize>()).prop_map(|(p, k)| Mutation::Token(p, k)),
        (pos.clone(), 0..64usize).prop_map(|(p, l)| Mutation::Delete(p, l)),
        pos.clone().prop_map(Mutation::Truncate),
        (pos, 0..256usize).prop_map(|(p, l)| Mutation::Duplicate(p, l)),
    ]
}

/// A seed picked by index, mutated 0-7 times; or plain random bytes.
fn mutated(seeds: Vec<Vec<u8>>, tokens: &'static [&'static str]) -> impl Strategy<Value = Vec<u8>> {
    let n = seeds.len();
    prop_oneof![
        8 => (0..n, prop::collection::vec(mutation(), 0..8)).prop_map(move |(k, m)| apply(&seeds[k], &m, tokens)),
        1 => prop::collection::vec(any::<u8>(), 0..512),
    ]
}

/// What one target did over its budget.
struct Figures {
    cases: u64,
    errors: u64,
    slowest: Duration,
}

/// Runs `check` on inputs drawn from `strategy` until `budget` is spent, each on a worker
/// thread watched for `per_case`: a panic or a hang fails the test with the seed, the case
/// number and the input.
fn drive<S>(name: &str, strategy: S, budget: Duration, per_case: Duration, check: fn(&S::Value) -> Result<(), String>) -> Figures
where
    S: Strategy,
    S::Value: Send + std::fmt::Debug + 'static,
{
    let seed: u64 = std::env::var("AUTOCONNECT_FUZZ_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(13);
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    key[8..8 + name.len().min(24)].copy_from_slice(&name.as_bytes()[..name.len().min(24)]);
    let mut runner = TestRunner::new_with_rng(Config::default(), TestRng::from_seed(RngAlgorithm::ChaCha, &key));
    let (to_worker, inbox) = mpsc::channel::<S::Value>();
    let (to_main, results) = mpsc::channel::<Result<Result<(), String>, String>>();
    let worker = std::thread::Builder::new()
        .name(format!("fuzz-{name}"))
        .stack_size(16 << 20)
        .spawn(move || {
            for v in inbox {
                let r = std::panic::catch_unwind(AssertUnwindSafe(|| check(&v))).map_err(|p| {
                    p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string())).unwrap_or_default()
                });
                if to_main.send(r).is_err() {
                    return;
                }
            }
        })
        .unwrap();
    let start = Instant::now();
    let mut f = Figures { cases: 0, errors: 0, slowest: Duration::ZERO };
    // A panic message goes to stderr through the default hook; keep it.
    while start.elapsed() < budget {
        let value = strategy.new_tree(&mut runner).expect("strategy").current();
        let shown = format!("{value:?}");
        let t = Instant::now();
        to_worker.send(value).unwrap();
        match results.recv_timeout(per_case) {
            Ok(Ok(Ok(()))) => {}
            Ok(Ok(Err(_))) => f.errors += 1,
            Ok(Err(panic)) => panic!("{name}: seed {seed}, case {}: PANIC {panic}\ninput: {}", f.cases, cut(&shown)),
            Err(_) => panic!("{name}: seed {seed}, case {}: HANG (over {per_case:?})\ninput: {}", f.cases, cut(&shown)),
        }
        f.slowest = f.slowest.max(t.elapsed());
        f.cases += 1;
    }
    drop(to_worker);
    let _ = worker.join();
    eprintln!(
        "fuzz {name}: seed {seed}: {} inputs in {:.1} s ({} refused with an error), 0 panics, 0 hangs, slowest {:.3} s",
        f.cases,
        start.elapsed().as_secs_f64(),
        f.errors,
        f.slowest.as_secs_f64()
    );
    f
}

fn cut(s: &str) -> String {
    if s.len() > 4000 {
        format!("{}... ({} bytes)", &s[..s.char_indices().nth(4000).map_or(s.len(), |(i, _)| i)], s.len())
    } else {
        s.to_string()
    }
}

// ------------------------------------------------------------------------- mesh readers

const MESH_TOKENS: &[&str] = &[
    "nan", "inf", "-inf", "-1", "0", "1e308", "-1e308", "4294967295", "18446744073709551615", "1e18", " ", "\n", "/", "//",
    "v ", "f ", "vt ", "vn ", "solid ", "facet normal 0 0 1\n", "outer loop\n", "vertex 0 0 0\n", "endloop\n", "endfacet\n",
    "endsolid\n", "OFF\n", "#", "<", ">", "\"", "'", "=", "<vertex x=\"1\" y=\"2\" z=\"3\"/>", "<triangle v1=\"0\" v2=\"1\" v3=\"99\"/>",
    "unit=\"micron\"", "unit=\"parsec\"", "<object id=\"2\" type=\"model\">", "<vertices>", "</vertices>", "\0", "\u{FFFD}",
];

fn cube_mesh() -> mesh::Mesh {
    render::geometry::build(&render::csg::Csg::Cube { size: [1.0, 2.0, 3.0], center: false }).unwrap()
}

fn mesh_seeds() -> Vec<(&'static str, Vec<u8>)> {
    let cube = cube_mesh();
    let obj = mesh::io::obj_bytes(&cube, "fuzz seed");
    let stl = mesh::io::stl_bytes(&cube);
    let mut ascii = String::from("solid cube\n");
    for t in 0..cube.triangles.len() {
        ascii.push_str("facet normal 0 0 0\nouter loop\n");
        for p in cube.corners(t) {
            ascii.push_str(&format!("vertex {} {} {}\n", p.x, p.y, p.z));
        }
        ascii.push_str("endloop\nendfacet\n");
    }
    ascii.push_str("endsolid cube\n");
    let mut off = format!("OFF\n{} {} 0\n", cube.vertices.len(), cube.triangles.len());
    for p in &cube.vertices {
        off.push_str(&format!("{} {} {}\n", p.x, p.y, p.z));
    }
    for t in &cube.triangles {
        off.push_str(&format!("3 {} {} {}\n", t[0], t[1], t[2]));
    }
    vec![("obj", obj), ("stl", stl), ("stl", ascii.into_bytes()), ("off", off.into_bytes())]
}

/// The 3MF model XML of the cube (mutated before it is zipped: a mutated zip rarely unzips).
fn model_xml() -> Vec<u8> {
    use std::io::Read;
    let bytes = mesh::io::threemf_bytes(&cube_mesh()).unwrap();
    let mut zip = zip::ZipArchive::new(std::io::Cursor::new(bytes)).unwrap();
    let mut s = Vec::new();
    zip.by_name("3D/3dmodel.model").unwrap().read_to_end(&mut s).unwrap();
    s
}

fn zip_model(xml: &[u8]) -> Vec<u8> {
    use std::io::Write;
    let mut buf = std::io::Cursor::new(Vec::new());
    let mut zw = zip::ZipWriter::new(&mut buf);
    zw.start_file("3D/3dmodel.model", zip::write::SimpleFileOptions::default()).unwrap();
    zw.write_all(xml).unwrap();
    zw.finish().unwrap();
    buf.into_inner()
}

fn mesh_strategy() -> impl Strategy<Value = (usize, Vec<u8>)> {
    let seeds = mesh_seeds();
    let formats = seeds.len();
    let by_format: Vec<Vec<u8>> = seeds.into_iter().map(|(_, b)| b).collect();
    let xml = model_xml();
    prop_oneof![
        4 => (0..formats).prop_flat_map(move |k| (Just(k), mutated(vec![by_format[k].clone()], MESH_TOKENS))),
        1 => mutated(vec![xml], MESH_TOKENS).prop_map(|x| (usize::MAX, zip_model(&x))),
        1 => mutated(vec![zip_model(&model_xml())], MESH_TOKENS).prop_map(|z| (usize::MAX, z)),
    ]
}

fn check_mesh(input: &(usize, Vec<u8>)) -> Result<(), String> {
    let (k, bytes) = input;
    let ext = if *k == usize::MAX { "3mf" } else { mesh_seeds()[*k].0 };
    let path = format!("fuzz.{ext}");
    let p = Path::new(&path);
    let r = match ext {
        "obj" => mesh::io::parse_obj(p, bytes),
        "stl" => mesh::io::parse_stl(p, bytes),
        "off" => mesh::io::parse_off(p, bytes),
        _ => mesh::io::parse_3mf(p, bytes),
    };
    match r {
        Ok(m) => {
            // Whatever a reader accepts, the checker must take.
            if m.triangles.iter().all(|t| t.iter().all(|&i| (i as usize) < m.vertices.len())) {
                let _ = mesh::check::inspect(&m);
                Ok(())
            } else {
                panic!("{path}: reader returned out-of-range indices")
            }
        }
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.contains(&path), "error does not name the file: {msg}");
            Err(msg)
        }
    }
}

// ------------------------------------------------------------------------- job loader

const GOOD_JOB: &str = r#"units = "mm"
safety_factor = 5.0
gravity = [0, 0, -1]
[material]
sigma_max_mpa = 25.0
density_g_cm3 = 1.24
[output]
candidates = 3
generated = 9
seed = 1
fn = 48
[rod]
count = 1
min_radius = 3.0
[[object]]
name = "light"
role = "held"
mass_kg = 0.15
center_of_mass = [0, 60, 0]
rotate_deg = [0, 0, 0]
translate = [0, 0, 0]
holder = "auto"
free_directions = [[0, 0, 1]]
uncoverable = [ { normal = [0, 1, 0], within_deg = 30 }, { box = { min = [0,0,0], max = [1,1,1] } }, { triangles = [1, 2, 3] } ]
split_planes = [ { point = [0, 0, 0], normal = [1, 0, 0] } ]
shape = { type = "cylinder", point = [0, 60, 0], axis = [1, 0, 0], diameter = 25.4 }
[[object]]
name = "bike"
role = "base"
shape = { type = "box_edge", point = [0, 0, 0], edge = [1, 0, 0], outward = [0, 1, 0], up = [0, 0, 1], thickness = 18 }
"#;

const TOML_TOKENS: &[&str] = &[
    "1e308", "-1e308", "nan", "inf", "-0", "0", "-1", "1e-320", "18446744073709551615", "\"\"", "\"x\"", "[]", "[1, 2]",
    "[0, 1e200, 0]", "[0, 0, 0]", "{}", "true", "[[object]]\n", "[material]\n", "\nname = \"n\"\n", "role = \"held\"\n",
    "mass_kg = 1\n", "printed = true\n", "mesh = \"/dev/zero\"\n", "holder = \"free_form\"\n", "type = \"plane\"", "=", "\n",
    "\"\"\"", "'", "#", ",", "]", "[", "}", "{", "\\", "\\u0000", "*/ cube(1); /*",
];

fn check_job(bytes: &[u8]) -> Result<(), String> {
    let text = String::from_utf8_lossy(bytes);
    match job::parse_job(&text, Some(Path::new("fuzz.toml"))) {
        Ok(j) => {
            // Accepted jobs satisfy the contract every later stage relies on.
            assert!(j.file.gravity.iter().all(|x| x.is_finite()));
            assert!(j.file.object.len() == 2 && j.file.object.iter().all(|o| o.name.chars().count() <= job::MAX_NAME_CHARS));
            Ok(())
        }
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.contains("fuzz.toml"), "error does not name the file: {msg}");
            Err(msg)
        }
    }
}

// ------------------------------------------------------------------------- .scad

const SCAD_SNIPPETS: &[&str] = &[
    "function f(n) = n <= 0 ? 0 : n + f(n - 1);\necho(f(10));\ncube(f(3));\n",
    "module m(s) { translate([s, 0, 0]) children(); }\nm(2) { sphere(r = 1, $fn = 12); cube(1, center = true); }\n",
    "x = [for (i = [0:4]) if (i % 2 == 0) i * i];\necho(x, len(x), concat(x, [1]), str(\"a\", x));\n",
    "difference() { cube(10); translate([1, 1, 1]) cylinder(h = 20, r = 3, $fn = 16); }\n",
    "v = let (a = 2, b = a * 3) [a, b, norm([a, b, 0]), cross([1,0,0],[0,1,0])];\nassert(v[0] == 2, \"bad\");\n",
    "linear_extrude(height = 5, twist = 30, slices = 4) polygon([[0,0],[4,0],[0,3]]);\n",
    "rotate_extrude($fn = 16) translate([5, 0]) circle(1);\n",
    "hull() { cube(1); translate([3, 0, 0]) sphere(1); }\nintersection() { cube(2); sphere(1.5); }\n",
    "polyhedron(points = [[0,0,0],[1,0,0],[0,1,0],[0,0,1]], faces = [[0,1,2],[0,3,1],[0,2,3],[1,3,2]]);\n",
    "s = [for (i = 0, t = 0; i < 5; i = i + 1, t = t + i) t];\necho(s, search(3, s), lookup(1.5, [[1, 10], [2, 20]]));\n",
    "g = function (x) x * 2;\necho(g(3), [each [1, 2], each [3:5]], rands(0, 1, 3, 42));\n",
];

const SCAD_TOKENS: &[&str] = &[
    "cube(1);", "sphere(", "r = ", "1", "0", "-1", "1e308", "1e9", "nan", "[", "]", "(", ")", "{", "}", ";", ",", "for ",
    "(i = [0:3])", "(i = [0:1e9])", "if ", "else ", "let ", "function ", "module ", "f", "m", "x", "=", "+", "-", "*", "/",
    "%", "^", "?", ":", "!", "&&", "||", "==", "<", ">", "echo(", "assert(", "each ", "$fn = 1e9", "$fn", "translate(",
    "union()", "children();", "\"str\"", "\"\\u0000\"", "undef", "true", "concat(", "len(", "rands(0, 1, 1e12)", "str(",
    "search(", "lookup(", "norm(", "cross(", "max(", "min(", "polyhedron(", "linear_extrude(", "rotate_extrude(", "hull()",
    "difference()", "import(\"/dev/zero\")", "use <x.scad>", "include </dev/zero>", "/*", "*/", "//", "\n", "f(n + 1)",
    "function f(n) = f(n + 1);", "module m() { m(); }", "m();", "x = [x, x];",
];

fn scad_strategy() -> impl Strategy<Value = String> {
    let mut seeds: Vec<Vec<u8>> = SCAD_SNIPPETS.iter().map(|s| s.as_bytes().to_vec()).collect();
    for (_, src) in autoconnect::holders::table::library_files() {
        seeds.push(format!("{src}\n").into_bytes());
    }
    prop_oneof![
        3 => mutated(seeds, SCAD_TOKENS).prop_map(|b| String::from_utf8_lossy(&b).into_owned()),
        1 => prop::collection::vec(0..SCAD_TOKENS.len(), 0..60).prop_map(|ks| ks.iter().map(|&k| SCAD_TOKENS[k]).collect::<Vec<_>>().join(" ")),
    ]
}

fn check_scad(src: &str) -> Result<(), String> {
    let file = Path::new("/nonexistent-fuzz-dir/fuzz.scad");
    match render::lang::evaluate_source(src, file, &[]) {
        Ok(_) => Ok(()),
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.contains(".scad") || msg.contains("/dev/zero"), "error does not name a file: {msg}");
            assert!(!msg.contains("internal error"), "{msg}");
            Err(msg)
        }
    }
}

// ------------------------------------------------------------------------- budgets

fn secs(short: f64) -> Duration {
    Duration::from_secs_f64(short)
}

fn long_budget() -> Duration {
    let s: u64 = std::env::var("AUTOCONNECT_FUZZ_SECS").ok().and_then(|s| s.parse().ok()).unwrap_or(600);
    Duration::from_secs(s)
}

#[test]
fn fuzz_mesh_readers_briefly() {
    let f = drive("mesh", mesh_strategy(), secs(1.5), Duration::from_secs(20), check_mesh);
    assert!(f.cases > 50, "only {} inputs", f.cases);
}

#[test]
fn fuzz_job_loader_briefly() {
    let f = drive("job", mutated(vec![GOOD_JOB.as_bytes().to_vec()], TOML_TOKENS), secs(1.0), Duration::from_secs(20), |b: &Vec<u8>| check_job(b));
    assert!(f.cases > 50, "only {} inputs", f.cases);
}

#[test]
fn fuzz_scad_evaluator_briefly() {
    let f = drive("scad", scad_strategy(), secs(2.0), Duration::from_secs(60), |s: &String| check_scad(s));
    assert!(f.cases > 20, "only {} inputs", f.cases);
}

#[test]
#[ignore = "long fuzzing run: cargo test --test suite fuzz -- --ignored --nocapture"]
fn fuzz_mesh_readers_for_long() {
    drive("mesh", mesh_strategy(), long_budget(), Duration::from_secs(30), check_mesh);
}

#[test]
#[ignore = "long fuzzing run: cargo test --test suite fuzz -- --ignored --nocapture"]
fn fuzz_job_loader_for_long() {
    drive("job", mutated(vec![GOOD_JOB.as_bytes().to_vec()], TOML_TOKENS), long_budget(), Duration::from_secs(30), |b: &Vec<u8>| check_job(b));
}

#[test]
#[ignore = "long fuzzing run: cargo test --test suite fuzz -- --ignored --nocapture"]
fn fuzz_scad_evaluator_for_long() {
    drive("scad", scad_strategy(), long_budget(), Duration::from_secs(60), |s: &String| check_scad(s));
}
