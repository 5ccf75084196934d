//! Integration tests: scad_language.
//!
//! The embedded evaluator against OpenSCAD 2021.01 on snippets covering the language subset:
//! every case carries the `ECHO:` lines and warnings OpenSCAD printed for it (recorded from
//! `openscad -o out.echo`), so the embedded side always runs; when the binary is installed the
//! recordings themselves are re-checked against a live run. Plus the `$fn/$fa/$fs` fragment
//! rule (vertex counts of rendered meshes) and error messages (syntax errors with file, line
//! and column; unknown modules and functions; unsupported features named).

use crate::common;
use autoconnect::render::lang::{evaluate_file, evaluate_source, ScadError};
use autoconnect::render::openscad::echo_output;
use autoconnect::render::{render_file, Engine, RenderError};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// One snippet: its files (the first is the main file, the others sit beside it for `use` and
/// `include`), `-D` definitions, and what OpenSCAD 2021.01 printed.
struct Case {
    name: &'static str,
    files: &'static [(&'static str, &'static str)],
    defines: &'static [(&'static str, &'static str)],
    /// `ECHO:` lines without the prefix, in order.
    echo: &'static [&'static str],
    /// Warning and deprecation lines as `message (line N)`, in order.
    warnings: &'static [&'static str],
}

/// `WARNING: msg in file f.scad, line 3` -> `msg (line 3)` (the file name differs per run).
fn normalise_warning(line: &str) -> String {
    let body = line.strip_prefix("WARNING: ").or_else(|| line.strip_prefix("DEPRECATED: ")).unwrap_or(line);
    match body.rfind(" in file ") {
        Some(i) => {
            let (msg, loc) = body.split_at(i);
            match loc.rfind(", line ") {
                Some(j) => format!("{msg} (line {})", &loc[j + ", line ".len()..]),
                None => msg.to_string(),
            }
        }
        None => body.to_string(),
    }
}

/// Writes a case's files into a fresh directory and returns it with the main file's path.
fn write_case(case: &Case) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("temp dir");
    for (name, text) in case.files {
        std::fs::write(dir.path().join(name), text).expect("write case file");
    }
    let main = dir.path().join(case.files[0].0);
    (dir, main)
}

fn defines(case: &Case) -> Vec<(String, String)> {
    case.defines.iter().map(|(n, v)| (n.to_string(), v.to_string())).collect()
}

/// Compares what was printed with the case's record; `None` when equal.
fn diff(case: &Case, who: &str, echo: &[String], warnings: &[String]) -> Option<String> {
    let want_echo: Vec<String> = case.echo.iter().map(|s| s.to_string()).collect();
    let want_warn: Vec<String> = case.warnings.iter().map(|s| s.to_string()).collect();
    let got_warn: Vec<String> = warnings.iter().map(|w| normalise_warning(w)).collect();
    let mut out = String::new();
    if echo != want_echo.as_slice() {
        out += &format!("  echo:\n    {who}: {echo:?}\n    want: {want_echo:?}\n");
    }
    if got_warn != want_warn {
        out += &format!("  warnings:\n    {who}: {got_warn:?}\n    want: {want_warn:?}\n");
    }
    (!out.is_empty()).then(|| format!("case {}:\n{out}", case.name))
}

#[test]
fn embedded_echo_output_equals_openscad_2021_on_every_snippet() {
    let mut failures = Vec::new();
    for case in CASES {
        let (_dir, main) = write_case(case);
        match evaluate_file(&main, &defines(case)) {
            Ok(ev) => {
                let echo: Vec<String> = ev.echoes.iter().map(|l| l.strip_prefix("ECHO: ").unwrap_or(l).to_string()).collect();
                failures.extend(diff(case, "embedded", &echo, &ev.warnings));
            }
            Err(e) => failures.push(format!("case {}: embedded evaluation failed: {e}", case.name)),
        }
    }
    assert!(failures.is_empty(), "{} of {} cases differ:\n{}", failures.len(), CASES.len(), failures.join("\n"));
}

#[test]
fn the_recorded_outputs_are_what_openscad_prints() {
    if !common::openscad_available() {
        return;
    }
    let failures: Vec<String> = CASES
        .par_iter()
        .filter_map(|case| {
            let (_dir, main) = write_case(case);
            match echo_output(&main, &defines(case)) {
                Ok(out) => diff(case, "openscad", &out.echo, &out.diagnostics),
                Err(e) => Some(format!("case {}: openscad failed: {e}", case.name)),
            }
        })
        .collect();
    assert!(failures.is_empty(), "{} of {} recordings are stale:\n{}", failures.len(), CASES.len(), failures.join("\n"));
}

const CASES: &[Case] = &[
    Case {
        name: "args",
        files: &[("main.scad", r#"function f(a, b = 2, c = a + b) = [a, b, c];
echo(f(1), f(1, c = 5), f(b = 3, a = 1), f(), f(1, 2, 3));
module m(x = 1, y) { echo(x = x, y = y); }
m();
m(5);
m(y = 2);
m(3, 4);
function g(v = [1, 2]) = v * 2;
echo(g(), g([3]));
module dflt(size = s0 * 2) echo(size = size);
s0 = 4;
dflt();
"#)],
        defines: &[],
        echo: &["[1, 2, undef], [1, 2, 5], [1, 3, undef], [undef, 2, undef], [1, 2, 3]", "x = 1, y = undef", "x = 5, y = undef", "x = 1, y = 2", "x = 3, y = 4", "[2, 4], [6]", "size = 8"],
        warnings: &["Ignoring unknown variable 'b' (line 1)", "Ignoring unknown variable 'a' (line 1)", "undefined operation (undefined + undefined) (line 1)", "Ignoring unknown variable 'b' (line 1)", "Ignoring unknown variable 'a' (line 1)", "undefined operation (undefined + undefined) (line 1)", "Ignoring unknown variable 'b' (line 1)", "Ignoring unknown variable 'a' (line 1)", "undefined operation (undefined + undefined) (line 1)", "Ignoring unknown variable 'b' (line 1)", "Ignoring unknown variable 'a' (line 1)", "undefined operation (undefined + undefined) (line 1)", "Ignoring unknown variable 'b' (line 1)", "Ignoring unknown variable 'a' (line 1)", "undefined operation (undefined + undefined) (line 1)"],
    },
    Case {
        name: "args_quirks",
        files: &[("main.scad", r#"module m(n = $fn) echo(n = n);
m($fn = 5);
module w() m();
w($fn = 7);
$fn = 3;
m();
function ff(a = $fa) = a;
echo(ff(), ff($fa = 1));
function fd(a, b = a) = b;
echo(fd(4));
"#)],
        defines: &[],
        echo: &["n = 3", "n = 7", "n = 3", "12, 12", "undef"],
        warnings: &["Ignoring unknown variable 'a' (line 9)"],
    },
    Case {
        name: "argument_binding",
        files: &[("main.scad", r#"function f(a, b) = [a, b];
echo(f(a = 1, 2));
echo(f(2, a = 1));
echo(f(1, 2, a = 5));
echo(f(a = 1, a = 2));
echo(f(1, 2, 3, 4));
module m(a, b) echo(a = a, b = b);
m(a = 3, 4);
m(4, a = 3);
m(1, 2, 3);
m(c = 1);
m(a = 1, a = 2);
cube(1, true, 3);
cube(1, c = 2);
"#)],
        defines: &[],
        echo: &["[2, undef]", "[1, undef]", "[5, 2]", "[2, undef]", "[1, 2]", "a = 4, b = undef", "a = 3, b = undef", "a = 1, b = 2", "a = undef, b = undef", "a = 2, b = undef"],
        warnings: &["argument a supplied more than once (line 3)", "argument a supplied more than once (line 4)", "argument a supplied more than once (line 5)", "Too many unnamed arguments supplied (line 6)", "argument a supplied more than once (line 9)", "Too many unnamed arguments supplied (line 10)", "variable c not specified as parameter (line 11)", "argument a supplied more than once (line 12)", "Too many unnamed arguments supplied (line 13)", "variable c not specified as parameter (line 14)"],
    },
    Case {
        name: "builtin_arguments",
        files: &[("main.scad", r#"sphere(1, 2);
circle(1, 2);
square(1, true, 3);
translate([1, 0, 0], 2) cube(1);
rotate(1, [0, 0, 1], 3) cube(1);
scale(1, 2) cube(1);
mirror([1, 0, 0], 2) cube(1);
color("red", 1, 2) cube(1);
cylinder(1, 2, 3, true, 5);
resize([1, 1, 1], true, 3, 4) cube(1);
polygon([[0, 0], [1, 0], [0, 1]], [[0, 1, 2]], 1, 2);
union(1) cube(1);
hull(1) cube(1);
render(1, 2) cube(1);
sphere(rr = 1);
cylinder(h = 1, r = 1, rr = 2, $fn = 5);
linear_extrude(height = 1, foo = 2) square(1);
rotate_extrude(angle = 90, foo = 1) translate([2, 0]) square(1);
color(c = "red", alpha = 1, beta = 2) cube(1);
cube(size = 1, size = 2);
cube(2, size = 3);
echo(1, foo = 2);
"#)],
        defines: &[],
        echo: &["1, foo = 2"],
        warnings: &["Too many unnamed arguments supplied (line 1)", "Too many unnamed arguments supplied (line 2)", "Too many unnamed arguments supplied (line 3)", "Too many unnamed arguments supplied (line 4)", "Too many unnamed arguments supplied (line 5)", "Too many unnamed arguments supplied (line 6)", "Too many unnamed arguments supplied (line 7)", "Too many unnamed arguments supplied (line 8)", "Too many unnamed arguments supplied (line 9)", "Too many unnamed arguments supplied (line 10)", "Too many unnamed arguments supplied (line 11)", "Too many unnamed arguments supplied (line 13)", "Too many unnamed arguments supplied (line 14)", "variable rr not specified as parameter (line 15)", "variable rr not specified as parameter (line 16)", "variable foo not specified as parameter (line 17)", "variable foo not specified as parameter (line 18)", "variable beta not specified as parameter (line 19)", "argument size supplied more than once (line 20)", "argument size supplied more than once (line 21)"],
    },
    Case {
        name: "builtin_misuse",
        files: &[("main.scad", r#"echo(len(5), norm("a"), cross([1, 2], [3, 4]), ord(""), ord("ab"), abs([1]));
echo(min(), max("a", "b"), sign(undef), floor("x"), sqrt(-1), pow(0, -1), ln(0), log(-1));
echo(chr(0), chr(-1), chr(1114112), chr(65.5), chr("A"), str(chr(955)), len(chr(955)));
echo(concat("a", "b"), lookup(5, [[10, 1], [0, 3], [5, 7]]), lookup(2, []), search(3, 3));
echo(round(-0.5), round(0.5), atan2(0, -1), is_num(1/0), is_num(-1/0));
"#)],
        defines: &[],
        echo: &["undef, undef, -2, undef, 97, undef", "undef, undef, undef, undef, nan, inf, -inf, nan", "\"\", \"\", \"\", \"A\", \"\", \"λ\", 1", "[\"a\", \"b\"], 7, undef, []", "-1, 1, 180, true, true"],
        warnings: &["len() parameter could not be converted (line 1)", "abs() parameter could not be converted (line 1)", "min() number of parameters does not match (line 2)", "max() parameter could not be converted (line 2)", "sign() parameter could not be converted (line 2)", "floor() parameter could not be converted (line 2)"],
    },
    Case {
        name: "children",
        files: &[("main.scad", r#"module count() { echo(n = $children); children(); }
module pick(i) { children(i); }
module each_child() { for (k = [0 : $children - 1]) echo(k = k) children(k); }
module wrap() { count() children(); }
count() { cube(1); sphere(1); cylinder(1); }
count();
pick(1) { echo("zero"); echo("one"); echo("two"); }
each_child() { echo("a"); echo("b"); }
wrap() { echo("w1"); echo("w2"); }
module sel() children([0, 2]);
sel() { echo("s0"); echo("s1"); echo("s2"); }
module rng() children([1 : 2]);
rng() { echo("r0"); echo("r1"); echo("r2"); }
"#)],
        defines: &[],
        echo: &["n = 3", "n = 0", "\"one\"", "k = 0", "\"a\"", "k = 1", "\"b\"", "n = 1", "\"w1\"", "\"w2\"", "\"s0\"", "\"s2\"", "\"r1\"", "\"r2\""],
        warnings: &[],
    },
    Case {
        name: "comprehensions",
        files: &[("main.scad", r#"echo([for (i = [1 : 5]) if (i % 2 == 1) i]);
echo([for (i = [1 : 5]) if (i % 2 == 1) i else -i]);
echo([for (i = [0 : 2], j = [0 : 1]) [i, j]]);
echo([for (i = [0 : 2]) for (j = [0 : i]) j]);
echo([for (v = [[1, 2], [3]]) each v], [each [1, 2], each [3 : 5], 9]);
echo([for (i = [1 : 3]) let(s = i * i) [i, s]]);
echo([for (i = 0, s = 0; i < 5; i = i + 1, s = s + i) s]);
echo([for (a = [1, 2, 3]) if (a > 1) if (a < 3) a]);
echo([for (i = [1 : 3]) each [i, -i]], [for (x = "ab") each [x, x]]);
echo([if (true) 1, if (false) 2, 3]);
"#)],
        defines: &[],
        echo: &["[1, 3, 5]", "[1, -2, 3, -4, 5]", "[[0, 0], [0, 1], [1, 0], [1, 1], [2, 0], [2, 1]]", "[0, 0, 1, 0, 1, 2]", "[1, 2, 3], [1, 2, 3, 4, 5, 9]", "[[1, 1], [2, 4], [3, 9]]", "[0, 1, 3, 6, 10]", "[2]", "[1, -1, 2, -2, 3, -3], [\"a\", \"a\", \"b\", \"b\"]", "[1, 3]"],
        warnings: &[],
    },
    Case {
        name: "comprehensions2",
        files: &[("main.scad", r#"echo([for (i = undef) i], [for (i = 5) i], [for (i = []) i], [each []], [each "ab"], [each [0 : 2]]);
echo([for (i = [0 : 2]) let(i = i * 10) i], [for (a = [1, 2], b = [a : 3]) [a, b]]);
echo([for (i = [0 : 3]) if (i > 0) if (i < 3) i else -1]);
echo([for (i = [0 : 3]) (i % 2 == 0) ? i : -i], [for (x = [[1, 2], [3, 4]]) for (y = x) y * 2]);
echo([for (i = 0; i < 3; i = i + 1) for (j = [0 : i]) j], [for (s = "a", n = 0; n < 3; s = str(s, "b"), n = n + 1) s]);
v = [for (i = [1 : 4]) [i, i * i]];
echo(v, [for (p = v) p[1]], [for (p = v) if (p[0] % 2 == 0) p.y]);
echo(len([for (i = [0 : 999]) i]), [for (i = [0 : 4]) each [i]][3]);
"#)],
        defines: &[],
        echo: &["[], [5], [], [], [\"a\", \"b\"], [0, 1, 2]", "[0, 10, 20], [[1, 1], [1, 2], [1, 3], [2, 2], [2, 3]]", "[1, 2, -1]", "[0, -1, 2, -3], [2, 4, 6, 8]", "[0, 0, 1, 0, 1, 2], [\"a\", \"ab\", \"abb\"]", "[[1, 1], [2, 4], [3, 9], [4, 16]], [1, 4, 9, 16], [4, 16]", "1000, 3"],
        warnings: &[],
    },
    Case {
        name: "defines",
        files: &[("main.scad", r#"w = 10;
h = w * 2;
echo(w = w, h = h, s = s, k = k);
module m() echo(d = $d);
m();
"#)],
        defines: &[("w", "3"), ("s", "\"txt\""), ("$d", "[1, 2]"), ("k", "w + 1")],
        echo: &["w = 3, h = 6, s = \"txt\", k = 4", "d = [1, 2]"],
        warnings: &[],
    },
    Case {
        name: "echo_forms",
        files: &[("main.scad", r#"echo();
echo("a");
echo(x = 1, "b");
echo(undef);
echo([undef], x = [1, [2]]);
x = echo("side") 3;
echo(x);
echo(assert(true) 5);
y = assert(x == 3, "never") x + 1;
echo(y);
"#)],
        defines: &[],
        echo: &["\"side\"", "", "\"a\"", "x = 1, \"b\"", "undef", "[undef], x = [1, [2]]", "3", "5", "4"],
        warnings: &[],
    },
    Case {
        name: "function_literals",
        files: &[("main.scad", r#"f = function(x) x * 2;
g = function(x, y = 10) x + y;
compose = function(a, b) function(x) a(b(x));
echo(f(3), g(1), g(1, 2), g(y = 5, x = 1), compose(f, f)(5), is_function(f), is_function(3));
function apply(h, v) = [for (e = v) h(e)];
echo(apply(function(t) t + 1, [1, 2, 3]));
k = 7;
h = function() k;
echo(h());
echo(f);
"#)],
        defines: &[],
        echo: &["6, 11, 3, 6, 20, true, false", "[2, 3, 4]", "7", "function(x) (x * 2)"],
        warnings: &[],
    },
    Case {
        name: "include_lib",
        files: &[("main.scad", r#"include <lib.scad>
echo(f = lib_f(1));
lib_m();
echo(v = lib_var);
lib_var = 1;
echo(again = lib_f(1));
"#), ("lib.scad", r#"lib_var = 42;
function lib_f(x) = x + lib_var;
module lib_m() echo(in_lib_m = lib_var);
echo("lib top level");
cube(1);
"#)],
        defines: &[],
        echo: &["\"lib top level\"", "f = 2", "in_lib_m = 1", "v = 1", "again = 2"],
        warnings: &[],
    },
    Case {
        name: "let",
        files: &[("main.scad", r#"echo(let(a = 1, b = a + 1) [a, b]);
echo(let(a = 2) let(a = a * 10) a);
x = 5;
echo(let(x = x + 1, y = x * 2) [x, y]);
f = let(k = 3) k * k;
echo(f);
"#)],
        defines: &[],
        echo: &["[1, 2]", "20", "[6, 12]", "9"],
        warnings: &[],
    },
    Case {
        name: "lists",
        files: &[("main.scad", r#"echo(concat([1], [2, 3], 4), concat(), concat([[1]], [[2]]), concat("a", [1]));
t = [[0, 0], [1, 10], [2, 20], [4, 0]];
echo(lookup(1.5, t), lookup(-1, t), lookup(5, t), lookup(3, t), lookup(2, t));
echo(search("a", "abca"), search("ab", "abca"), search("a", "abca", 0), search("x", "abc"));
echo(search(1, [1, 2, 1]), search([1, 2], [1, 2, 1]), search([1], [[1, "x"], [2, "y"]]));
echo(search("y", [["x", 1], ["y", 2]]), search(2, [[1, 2], [3, 2]], 0, 1), search([[1, 2]], [[1, 2], [3]]));
echo(search("abc", "aabbcc", 0), search("abc", "aabbcc", 2));
"#)],
        defines: &[],
        echo: &["[1, 2, 3, 4], [], [[1], [2]], [\"a\", 1]", "15, 0, 0, 10, 20", "[0], [0, 1], [[0, 3]], []", "[0], [0, 1], [0]", "[1], [0, 1], [0]", "[[0, 1], [2, 3], [4, 5]], [[0, 1], [2, 3], [4, 5]]"],
        warnings: &[],
    },
    Case {
        name: "math",
        files: &[("main.scad", r#"echo(abs(-3), sign(-2), sign(0), sign(5), sin(30), cos(60), tan(45), sin(180), cos(90));
echo(asin(1), acos(0.5), atan(1), atan2(1, 1), atan2(-1, -1), sin(10), cos(-30), tan(60));
echo(floor(-1.5), ceil(-1.5), round(2.5), round(-2.5), round(1.4999), floor(3), ceil(3.0001));
echo(sqrt(2), pow(2, 10), pow(2, 0.5), exp(1), ln(10), log(100), log(2, 8), PI);
echo(min(3, 1, 2), max([3, 1, 2]), min([5]), max(4), min(1.5, -2), max([1, 7, 7]));
echo(norm([3, 4]), norm([1, 1, 1]), cross([1, 0, 0], [0, 1, 0]), cross([1, 2, 3], [4, 5, 6]));
echo(sin(270), cos(180), sin(-90), cos(360), sin(45), cos(45), tan(0), acos(1));
"#)],
        defines: &[],
        echo: &["3, -1, 0, 1, 0.5, 0.5, 1, 0, 0", "90, 60, 45, 45, -135, 0.173648, 0.866025, 1.73205", "-2, -1, 3, -3, 1, 3, 4", "1.41421, 1024, 1.41421, 2.71828, 2.30259, 2, 3, 3.14159", "1, 3, 5, 4, -2, 7", "5, 1.73205, [0, 0, 1], [-3, 6, -3]", "-1, -1, -1, 1, 0.707107, 0.707107, 0, 0"],
        warnings: &[],
    },
    Case {
        name: "namespaces",
        files: &[("main.scad", r#"f = 3;
function f() = 4;
module f() echo(module_f = f);
echo(f, f());
f();
function g(x) = x;
echo(g(1, 2), g(x = 5, y = 6));
module h(a) echo(a = a);
h(b = 1);
h(1, 2);
function k(n) = n;
echo(k(n = 1, n = 2));
"#)],
        defines: &[],
        echo: &["3, 4", "module_f = 3", "1, 5", "a = undef", "a = 1", "2"],
        warnings: &["Too many unnamed arguments supplied (line 7)", "variable y not specified as parameter (line 7)", "variable b not specified as parameter (line 9)", "Too many unnamed arguments supplied (line 10)", "argument n supplied more than once (line 12)"],
    },
    Case {
        name: "nesting",
        files: &[("main.scad", r#"module outer(n) {
    function sq(x) = x * x * n;
    module inner(k) echo(inner = sq(k), n = n);
    m = n + 1;
    inner(m);
    for (i = [1 : 2]) inner(i);
}
outer(2);
module tree(d) { echo(d = d, c = $children); if (d > 0) tree(d - 1) children(); }
tree(2) cube(1);
module kids() for (i = [0 : $children - 1]) let(j = $children - 1 - i) children(j);
kids() { echo("k0"); echo("k1"); echo("k2"); }
function outer_f(a) = let(inner = function(b) a + b) inner(10);
echo(outer_f(5));
module deep() { $deep = 1; mid(); }
module mid() { echo(deep = $deep, fn = $fn); leaf($fn = 5); }
module leaf() echo(leaf_fn = $fn, leaf_deep = $deep);
deep();
"#)],
        defines: &[],
        echo: &["inner = 18, n = 2", "inner = 2, n = 2", "inner = 8, n = 2", "d = 2, c = 1", "d = 1, c = 1", "d = 0, c = 1", "\"k2\"", "\"k1\"", "\"k0\"", "15", "deep = 1, fn = 0", "leaf_fn = 5, leaf_deep = 1"],
        warnings: &[],
    },
    Case {
        name: "numbers",
        files: &[("main.scad", r#"echo(1/3, -0, 1e-7, 1e6, 123456, 1234567, 0.1 + 0.2, 2.5e20, 100000.5, 3, -12.5, 0.000012345);
echo(1/0, -1/0, 0/0, 1e21, 7 % 3, -7 % 3, 7.5 % 2, 2 ^ 10, 2 ^ 0.5, -2 ^ 2, 1e-5, 123.456789);
echo(1.5e3, .5, 5., 1E2, 0.1 * 3, 1 - 0.9, 99999.95, 999999.5, -1e-300, 4.94e-324);
"#)],
        defines: &[],
        echo: &["0.333333, 0, 1e-7, 1e+6, 123456, 1.23457e+6, 0.3, 2.5e+20, 100001, 3, -12.5, 0.000012345", "inf, -inf, nan, 1e+21, 1, -1, 1.5, 1024, 1.41421, -4, 0.00001, 123.457", "1500, 0.5, 5, 100, 0.3, 0.1, 99999.9, 1e+6, -1e-300, 4.94066e-324"],
        warnings: &[],
    },
    Case {
        name: "numbers2",
        files: &[("main.scad", r#"echo(1e15, 123456789, 0.1 + 0.7, 1e5, 1e-4, 12345.65, 0.5e-5, -0.000001, 3.14159265, 2/3*3);
echo(1e308 * 10, -1e-320, 5e-324 / 2, 0.30000000000000004, 1 - 1e-16, 4503599627370497);
echo(2 * 3 ^ 2, -2 ^ 2, 2 ^ 3 ^ 2, 2 ^ -1, (-8) ^ (1/3), 10 % 3.5, -10 % 3, 5 % 0);
echo(1 + 2 * 3 - 4 / 2, (1 + 2) * 3, 1 < 2 == true, !true == false, 1 - -1, - - 1);
"#)],
        defines: &[],
        echo: &["1e+15, 1.23457e+8, 0.8, 100000, 0.0001, 12345.6, 5e-6, -1e-6, 3.14159, 2", "inf, -9.99989e-321, 0, 0.3, 1, 4.5036e+15", "18, -4, 512, 0.5, nan, 3, -1, nan", "5, 9, true, true, 2, 1"],
        warnings: &[],
    },
    Case {
        name: "rands",
        files: &[("main.scad", r#"echo(rands(0, 1, 3, 42));
echo(rands(5, 5, 2, 1), rands(10, 0, 2, 7), len(rands(0, 1, 0)));
echo(rands(-1, 1, 4, 123456));
"#)],
        defines: &[],
        echo: &["[0.796543, 0.183435, 0.779691]", "[5, 5], [2.27339, 3.18972], 0", "[0.0298265, 0.796251, 0.41164, 0.557659]"],
        warnings: &[],
    },
    Case {
        name: "ranges",
        files: &[("main.scad", r#"r = [0 : 3];
echo(r, [0 : 2 : 7], [1.5 : 0.5 : 3]);
echo([for (i = [0 : 2 : 7]) i], [for (i = [5 : -1 : 1]) i], [for (i = [0 : 0.1 : 0.3]) i]);
echo([for (i = r) i * i], [for (i = [0 : 0.25 : 1]) i], [for (i = [1 : -1 : 3]) i]);
echo([for (i = [0 : 3 : 10]) i], [for (x = [2 : 2]) x]);
"#)],
        defines: &[],
        echo: &["[0 : 1 : 3], [0 : 2 : 7], [1.5 : 0.5 : 3]", "[0, 2, 4, 6], [5, 4, 3, 2, 1], [0, 0.1, 0.2, 0.3]", "[0, 1, 4, 9], [0, 0.25, 0.5, 0.75, 1], []", "[0, 3, 6, 9], [2]"],
        warnings: &["begin is smaller than the end, but step is negative (line 4)"],
    },
    Case {
        name: "recursion",
        files: &[("main.scad", r#"function fact(n) = n <= 1 ? 1 : n * fact(n - 1);
function fib(n) = n < 2 ? n : fib(n - 1) + fib(n - 2);
function sum(n, acc = 0) = n == 0 ? acc : sum(n - 1, acc + n);
function rev(s, i = 0) = i >= len(s) ? "" : str(rev(s, i + 1), s[i]);
function flat(l) = [for (x = l) each is_list(x) ? flat(x) : [x]];
echo(fact(10), fact(20), fib(15), sum(100000), rev("hello"), flat([1, [2, [3, [4]]], 5]));
"#)],
        defines: &[],
        echo: &["3.6288e+6, 2.4329e+18, 610, 5.00005e+9, \"olleh\", [1, 2, 3, 4, 5]"],
        warnings: &[],
    },
    Case {
        name: "scoping",
        files: &[("main.scad", r#"a = 1;
echo(a = a);
module m() { echo(inner = b); b = 5; }
m();
module n() { x = 1; { x = 2; echo(block = x); } echo(mod = x); }
n();
q = 3;
module p() echo(q = q);
p();
if (true) { q = 4; echo(q_if = q); }
echo(q_top = q);
module dyn() echo(fn = $fn, own = $own);
dyn($fn = 9, $own = "d");
module outer() { $own = "o"; dyn(); }
outer();
for (i = [1 : 2]) { y = i * 10; echo(y = y); }
function uses_top() = a * 100;
echo(uses_top());
"#)],
        defines: &[],
        echo: &["a = 1", "inner = 5", "block = 2", "mod = 2", "q = 3", "q_if = 4", "q_top = 3", "fn = 9, own = \"d\"", "fn = 0, own = \"o\"", "y = 10", "y = 20", "100"],
        warnings: &["x was assigned on line 5 but was overwritten (line 5)"],
    },
    Case {
        name: "statements",
        files: &[("main.scad", r#"if (0) echo("no"); else if (1) echo("yes"); else echo("never");
if ([]) echo("empty list is false"); else echo("else");
for (i = [0 : 1], j = [5, 6]) echo(i = i, j = j);
for (x = 5) echo(x = x);
for (c = "ab") echo(c = c);
for (v = [[1, 2], [3, 4]]) echo(v[1]);
let(a = 1, b = a + 1) echo(a = a, b = b);
intersection_for(i = [0 : 1]) echo(ifor = i);
module m(n) if (n > 0) { echo(n = n); m(n - 1); }
m(3);
for (i = [3 : 1]) echo(backwards = i);
"#)],
        defines: &[],
        echo: &["\"yes\"", "\"else\"", "i = 0, j = 5", "i = 0, j = 6", "i = 1, j = 5", "i = 1, j = 6", "x = 5", "c = \"a\"", "c = \"b\"", "2", "4", "a = 1, b = 2", "ifor = 0", "ifor = 1", "n = 3", "n = 2", "n = 1", "backwards = 1", "backwards = 2", "backwards = 3"],
        warnings: &["Using ranges of the form [begin:end] with begin value greater than the end value is deprecated (line 11)"],
    },
    Case {
        name: "strings",
        files: &[("main.scad", r#"echo("plain", "tab\there", "quote\"s", "back\\slash", "nl\nline");
echo(str("x", 1, [1, 2], true, undef, "y"), str(1/3), str(), str([1, "a"]));
echo(len("hello"), "abc"[1], "abc"[5], chr(65), chr([72, 105]), chr(72, 105), ord("A"), ord("é"));
echo("abc" == "abc", "abc" < "abd", "b" > "abc", str("a", "b") == "ab");
echo([for (c = "xyz") c], "\x41\u263A");
"#)],
        defines: &[],
        echo: &["\"plain\", \"tab\there\", \"quote\"s\", \"back\\slash\", \"nl\nline\"", "\"x1[1, 2]trueundefy\", \"0.333333\", \"\", \"[1, \"a\"]\"", "5, \"b\", undef, \"A\", \"Hi\", \"Hi\", 65, 233", "true, true, true, true", "[\"x\", \"y\", \"z\"], \"A☺\""],
        warnings: &[],
    },
    Case {
        name: "types",
        files: &[("main.scad", r#"echo(is_undef(undef), is_undef(0), is_num(1), is_num("1"), is_num(0/0), is_bool(false), is_bool(0));
echo(is_string("s"), is_string(["s"]), is_list([]), is_list("ab"), is_list([0 : 2]), is_undef([][0]));
echo(undef == undef, 0 == false, 1 == true, "" == false, [] == false, !undef, !0, ![], !"", !"a");
echo(true && 0, 1 || false, true ? "y" : "n", undef ? 1 : 2, [0] ? 1 : 2, 3 < 4 && 4 < 5);
echo(version(), version_num());
"#)],
        defines: &[],
        echo: &["true, false, true, false, false, true, false", "true, false, true, false, false, true", "true, false, false, false, false, true, true, true, true, false", "false, true, \"y\", 2, 1, true", "[2021, 1, 0], 2.02101e+7"],
        warnings: &[],
    },
    Case {
        name: "use_lib",
        files: &[("main.scad", r#"use <lib.scad>
echo(f = lib_f(1));
lib_m();
echo(v = lib_var);
lib_var = 1;
echo(again = lib_f(1));
"#), ("lib.scad", r#"lib_var = 42;
function lib_f(x) = x + lib_var;
module lib_m() echo(in_lib_m = lib_var);
echo("lib top level");
cube(1);
"#)],
        defines: &[],
        echo: &["f = 43", "in_lib_m = 42", "v = 1", "again = 43"],
        warnings: &[],
    },
    Case {
        name: "vector_quirks",
        files: &[("main.scad", r#"echo([1, 2] + [1], [1] + [1, 2], [1, 2, 3] * [1, 2]);
echo(-[1, "a"], [1, 2] * "x");
echo(1 < "a", "a" + 1);
echo(undef + 1, [1] == 1, true + 1);
"#)],
        defines: &[],
        echo: &["[2], [2], undef", "[-1, undef], undef", "undef, undef", "undef, false, undef"],
        warnings: &["vector*vector requires matching lengths (3 != 2) (line 1)", "undefined operation (vector * string) (line 2)", "undefined operation (number < string) (line 3)", "undefined operation (string + number) (line 3)", "undefined operation (undefined + number) (line 4)", "undefined operation (bool + number) (line 4)"],
    },
    Case {
        name: "vectors",
        files: &[("main.scad", r#"echo([1, [2, "a"], true, undef], [], [[]]);
echo([1, 2] + [3, 4], [1, 2, 3] * 2, 2 * [1, 2], [1, 2] * [3, 4], -[1, 2], [6, 9] / 3);
echo([[1, 2], [3, 4]] * [1, 1], [1, 1] * [[1, 2], [3, 4]], [[1, 2], [3, 4]] * [[0, 1], [1, 0]]);
v = [10, 20, 30];
echo(v[0], v[2], v[3], v[-1], v.x, v.y, v.z, [[1, 2], [3, 4]][1][0], v[1.7]);
echo([1, 2] == [1, 2], [1, 2] != [1, 3], [1, [2]] == [1, [2]], [] == []);
echo(len(v), len([]), len([[1], 2]));
"#)],
        defines: &[],
        echo: &["[1, [2, \"a\"], true, undef], [], [[]]", "[4, 6], [2, 4, 6], [2, 4], 11, [-1, -2], [2, 3]", "[3, 7], [4, 6], [[2, 1], [4, 3]]", "10, 30, undef, undef, 10, 20, 30, 3, 20", "true, true, true, true", "3, 0, 2"],
        warnings: &[],
    },

];

/// `(source, fragments)`: a circle (extruded, so the mesh has `2 n` vertices) whose fragment
/// count follows OpenSCAD's `get_fragments_from_r`:
/// `r < GRID_FINE ? 3 : $fn > 0 ? max($fn, 3) : ceil(max(min(360 / $fa, 2 pi r / $fs), 5))`.
const FRAGMENT_CASES: &[(&str, usize)] = &[
    ("linear_extrude(1) circle(r = 5);", 16),
    ("linear_extrude(1) circle(r = 1);", 5),
    ("linear_extrude(1) circle(r = 10);", 30),
    ("linear_extrude(1) circle(r = 10, $fa = 5, $fs = 0.5);", 72),
    ("linear_extrude(1) circle(r = 0.5, $fa = 1, $fs = 0.1);", 32),
    ("linear_extrude(1) circle(r = 20, $fa = 7, $fs = 1);", 52),
    ("linear_extrude(1) circle(r = 3, $fn = 7);", 7),
    ("linear_extrude(1) circle(r = 3, $fn = 2);", 3),
    ("linear_extrude(1) circle(r = 3, $fn = 4.7);", 4),
    ("linear_extrude(1) circle(d = 8, $fn = 0, $fa = 30, $fs = 0.01);", 12),
    ("$fa = 6; $fs = 1; linear_extrude(1) circle(r = 4);", 26),
    ("module m() circle(5); linear_extrude(1) m($fn = 9);", 9),
    ("$fn = 11; module m() circle(5); linear_extrude(1) m();", 11),
    ("linear_extrude(1, $fn = 6) circle(5);", 6),
];

/// Vertex count of a mesh (distinct positions).
fn distinct_vertices(mesh: &autoconnect::mesh::Mesh) -> usize {
    let mut keys: Vec<[i64; 3]> =
        mesh.vertices.iter().map(|p| [(p.x * 1e6).round() as i64, (p.y * 1e6).round() as i64, (p.z * 1e6).round() as i64]).collect();
    keys.sort_unstable();
    keys.dedup();
    keys.len()
}

fn fragment_counts(engine: Engine) -> Vec<String> {
    FRAGMENT_CASES
        .par_iter()
        .filter_map(|(src, n)| {
            let dir = tempfile::tempdir().expect("temp dir");
            let path = dir.path().join("fragments.scad");
            std::fs::write(&path, src).expect("write");
            match render_file(&path, &[], engine) {
                Ok(mesh) => {
                    let got = distinct_vertices(&mesh);
                    (got != 2 * n).then(|| format!("{src}: {engine:?} made {} fragments, OpenSCAD's rule says {n}", got / 2))
                }
                Err(e) => Some(format!("{src}: {engine:?} failed: {e}")),
            }
        })
        .collect()
}

#[test]
fn circle_fragments_follow_the_fn_fa_fs_rule_and_dynamic_scoping() {
    let bad = fragment_counts(Engine::Embedded);
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

#[test]
fn openscad_makes_the_same_fragment_counts() {
    if !common::openscad_available() {
        return;
    }
    let bad = fragment_counts(Engine::OpenScad);
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

fn eval_err(src: &str) -> ScadError {
    match evaluate_source(src, Path::new("/tmp/case.scad"), &[]) {
        Ok(ev) => panic!("{src:?} evaluated (echo {:?}, warnings {:?})", ev.echoes, ev.warnings),
        Err(e) => e,
    }
}

/// Parser errors name the file, line and column where the parser stopped.
#[test]
fn syntax_errors_name_file_line_and_column() {
    let cases: &[(&str, u32, u32)] = &[
        ("cube(1);\nsphere(2\ntranslate([1, 0, 0]) cube(1);\n", 3, 1),
        ("x = 3;\ny = x +;\n", 2, 8),
        ("cube([1, 2, 3]);\nmodule m( { }\n", 2, 11),
        ("echo(\"unterminated);\n", 1, 6),
        ("a = 1;\n/* never closed\ncube(1);\n", 2, 1),
        ("if (true) cube(1) else cube(2);\n", 1, 19),
        ("cube(1)\n", 2, 1),
    ];
    for (src, line, col) in cases {
        let err = eval_err(src);
        let text = err.to_string();
        match &err {
            ScadError::Parse { loc, .. } => {
                assert_eq!((loc.line, loc.col), (*line, *col), "{src:?}: {text}");
                assert!(text.contains("/tmp/case.scad") && text.contains(&format!("line {line}, column {col}")), "{text}");
            }
            other => panic!("{src:?}: expected a parse error, got {other}"),
        }
    }
}

/// OpenSCAD stops at the same line for the same syntax errors.
#[test]
fn openscad_reports_syntax_errors_on_the_same_lines() {
    if !common::openscad_available() {
        return;
    }
    let cases: &[(&str, u32)] = &[("cube(1);\nsphere(2\ntranslate([1, 0, 0]) cube(1);\n", 3), ("x = 3;\ny = x +;\n", 2)];
    for (src, line) in cases {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("bad.scad");
        std::fs::write(&path, src).expect("write");
        let err = render_file(&path, &[], Engine::OpenScad).unwrap_err().to_string();
        assert!(err.contains("Parser error") && err.contains(&format!("line {line}")), "{src:?}: {err}");
        let ours = eval_err(src);
        assert!(matches!(ours, ScadError::Parse { ref loc, .. } if loc.line == *line), "{ours}");
    }
}

/// An unknown module or function is a warning in OpenSCAD (and in our evaluator); rendering
/// treats every warning as a failure, so the render names it with its line.
#[test]
fn unknown_modules_functions_and_variables_fail_the_render_by_name() {
    let cases: &[(&str, &str)] = &[
        ("cube(1);\nwidget(3);\n", "Ignoring unknown module 'widget'"),
        ("cube(size = frob(2));\n", "Ignoring unknown function 'frob'"),
        ("cube(size = w);\n", "Ignoring unknown variable 'w'"),
        ("cube(1) sphere(2);\n", "module cube() does not support child modules"),
    ];
    for (src, want) in cases {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("unknown.scad");
        std::fs::write(&path, src).expect("write");
        match render_file(&path, &[], Engine::Embedded) {
            Err(e @ (RenderError::Language(_) | RenderError::Warnings { .. })) => {
                let msg = e.to_string();
                assert!(msg.contains(want), "{src:?}: {msg}");
                assert!(msg.contains("unknown.scad") && msg.contains("line "), "{msg}");
            }
            Err(other) => panic!("{src:?}: wrong error {other}"),
            Ok(_) => panic!("{src:?} rendered"),
        }
    }
}

/// Features the evaluator does not implement are refused with an error naming them and
/// where they are used, never silently dropped.
#[test]
fn unsupported_features_are_named_errors() {
    let cases: &[(&str, &str, u32, u32)] = &[
        ("cube(1);\nminkowski() { cube(1); sphere(1); }\n", "minkowski()", 2, 1),
        ("surface(file = \"h.dat\");\n", "surface()", 1, 1),
        ("  text(\"hi\");\n", "text()", 1, 3),
        ("offset(r = 1) square(2);\n", "offset()", 1, 1),
        ("projection() cube(2);\n", "projection()", 1, 1),
        ("module m() echo(parent_module(0));\nm();\n", "parent_module()", 1, 17),
        ("translate([1, 0, 0]) {\n  cube(1);\n  rotate(5) text(\"x\");\n}\n", "text()", 3, 13),
        ("cube(1);\nlinear_extrude(2) import(\"plate.dxf\");\n", "import of .dxf files", 2, 19),
    ];
    for (src, feature, line, col) in cases {
        let err = eval_err(src);
        let text = err.to_string();
        match &err {
            ScadError::Unsupported { feature: f, loc } => {
                assert_eq!(f, feature, "{text}");
                assert_eq!((loc.line, loc.col), (*line, *col), "{src:?}: {text}");
                assert!(text.contains(feature) && text.contains("not") && text.contains("/tmp/case.scad"), "{text}");
            }
            other => panic!("{src:?}: expected unsupported {feature}, got {other}"),
        }
    }
}

#[test]
fn assertions_recursion_missing_files_and_bad_defines_are_clear_errors() {
    let src = "module holder(w = 1) { assert(w > 2 && w < 9, str(\"w must be > 2, got \", w)); cube(w); }\nholder();\n";
    let err = eval_err(src);
    let text = err.to_string();
    // OpenSCAD quotes the condition as it prints expressions back, and the message as echo.
    let want = "Assertion '((w > 2) && (w < 9))' failed: \"w must be > 2, got 1\"";
    assert!(matches!(err, ScadError::Assertion { .. }), "{text}");
    assert!(text.contains(want) && text.contains("line 1"), "{text}");
    if common::openscad_available() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("assert.scad");
        std::fs::write(&path, src).expect("write");
        let theirs = render_file(&path, &[], Engine::OpenScad).unwrap_err().to_string();
        assert!(theirs.contains(want), "{theirs}");
    }

    let err = eval_err("function f(n) = f(n + 1) + 1;\necho(f(0));\n");
    assert!(err.to_string().contains("Recursion detected calling 'f'"), "{err}");

    let err = eval_err("include <no_such_library.scad>\ncube(1);\n");
    let text = err.to_string();
    assert!(matches!(err, ScadError::Io { .. }) && text.contains("no_such_library.scad") && text.contains("line 1"), "{text}");

    let err = evaluate_source("cube(w);\n", Path::new("/tmp/d.scad"), &[("w".into(), "(2".into())]).unwrap_err();
    assert!(matches!(err, ScadError::Define { .. }) && err.to_string().contains("w=(2"), "{err}");
}

/// `-D` definitions are appended after the file's assignments: they win, later assignments
/// see them, and a define may name a variable the file does not assign.
#[test]
fn defines_override_like_openscad_dash_d() {
    let src = "w = 10;\nh = w * 2;\necho(w = w, h = h);\nmodule m() cube([w, 1, 1]);\nm();\n";
    let ev = evaluate_source(src, Path::new("/tmp/d.scad"), &[("w".into(), "3".into())]).unwrap();
    assert_eq!(ev.echoes, vec!["ECHO: w = 3, h = 6"]);
    let ev = evaluate_source(src, Path::new("/tmp/d.scad"), &[("extra".into(), "[1, \"a\"]".into())]).unwrap();
    assert_eq!(ev.echoes, vec!["ECHO: w = 10, h = 20"]);
    assert!(ev.warnings.is_empty(), "{:?}", ev.warnings);
}
