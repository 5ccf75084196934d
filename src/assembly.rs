//! The assembly stage: an editable .scad per candidate, written with the tera template
//! `templates/assembly.scad.tera` ([`write_candidate`] writes a candidate's whole folder of
//! sources).
//!
//! The optimised values become top-level Customizer parameters (with their bounds from the
//! parameter table, so sliders and optimiser bounds cannot drift apart); the rod end points are
//! computed in OpenSCAD from the holders' anchor functions, so a hand edit of a parameter moves
//! the rod with it. Free-form shells and printed objects are separate files beside the assembly.

use crate::fsout::{self, OutputError};
use crate::holders::optimize::HolderDesign;
use crate::holders::sides::SideDesign;
use crate::escape;
use crate::holders::table;
use crate::mesh::io::{self, MeshError};
use crate::report::CandidateFiles;
use crate::rod::{RodEnd, RodPlan, ROD_EMBED_MM};
use crate::scene::Scene;
use nalgebra::{Matrix4, Point3};
use serde::Serialize;
use std::path::{Path, PathBuf};

const TEMPLATE: &str = include_str!("../templates/assembly.scad.tera");

/// Formats a number for .scad text: short, exact enough (1e-6 mm), never `-0`.
pub fn num(x: f64) -> String {
    format_fixed((x * 1e6).round() / 1e6)
}

/// [`num`] rounded up (towards +inf) at its sixth decimal: for a lower bound that must hold as
/// printed, such as the rod radius the load needs.
pub fn num_up(x: f64) -> String {
    // The small allowance keeps an exact 6-decimal value (3.5 stored as 3.5000000000000004) put.
    format_fixed((x * 1e6 - 1e-6).ceil() / 1e6)
}

fn format_fixed(r: f64) -> String {
    let r = if r == 0.0 { 0.0 } else { r };
    let s = format!("{r:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.').to_string();
    if s.is_empty() || s == "-" {
        "0".into()
    } else {
        s
    }
}

/// A point as a .scad vector literal.
pub fn vec3(p: &Point3<f64>) -> String {
    format!("[{}, {}, {}]", num(p.x), num(p.y), num(p.z))
}

/// A 4x4 matrix as a .scad row-major literal.
pub fn matrix(m: &Matrix4<f64>) -> String {
    let rows: Vec<String> = (0..4)
        .map(|i| format!("[{}]", (0..4).map(|j| num(m[(i, j)])).collect::<Vec<_>>().join(", ")))
        .collect();
    format!("[{}]", rows.join(", "))
}

/// One side of the connector as the assembly sees it.
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)] // a handful per job; boxing buys nothing
pub enum AssemblySide {
    /// A mechanical holder placed by `pose` (holder frame -> world).
    Mechanical {
        /// The optimised design.
        design: HolderDesign,
        /// Holder frame to world.
        pose: Matrix4<f64>,
        /// Name of the object it grips.
        object: String,
    },
    /// A solid in a separate .scad file beside the assembly, defining `module <module>()`.
    Solid {
        /// File name beside the assembly (e.g. `shell_held.scad`).
        file: String,
        /// Module name inside it.
        module: String,
        /// Name of the object.
        object: String,
    },
}

/// Everything the template needs for one candidate.
#[derive(Clone, Debug)]
pub struct AssemblySpec {
    /// Candidate id (`c01`).
    pub id: String,
    /// Job name.
    pub job: String,
    /// Seed used.
    pub seed: u64,
    /// Held side (A) and base side (B).
    pub sides: [AssemblySide; 2],
    /// Number of rods (each from A to B; extra rods only with a solid side).
    pub rod_ends: Vec<(RodEnd, RodEnd)>,
    /// Rod radius used (mm).
    pub rod_radius_mm: f64,
    /// Rod radius required (mm).
    pub rod_required_mm: f64,
    /// Rod end depth into the parts (mm).
    pub rod_embed_mm: f64,
    /// `$fn` of round parts.
    pub fragments: u32,
    /// Path of the holder library relative to the assembly (`../lib`).
    pub library: String,
}

#[derive(Serialize)]
struct ParamCtx {
    var: String,
    value: String,
    min: String,
    max: String,
    step: String,
    doc: String,
    unit: String,
    note: String,
}

#[derive(Serialize)]
struct HolderTab {
    tab: String,
    params: Vec<ParamCtx>,
}

#[derive(Serialize)]
struct MechCtx {
    prefix: String,
    module: String,
    pose: String,
    args: String,
    /// `, fn = fragments` when the module has round parts (a `fn` parameter), else empty.
    fn_arg: String,
}

/// True when the holder module's signature in the library has a `fn` (fragments) parameter:
/// the .scad source decides, so a module without round parts is not passed one.
pub fn module_takes_fragments(module: &str) -> bool {
    let head = format!("module {module}(");
    table::library_files().iter().any(|(_, src)| {
        src.lines().any(|l| {
            l.trim_start().starts_with(&head)
                && l.split_once('(').map(|(_, a)| a.split(',').any(|arg| arg.trim().starts_with("fn ") || arg.trim().starts_with("fn="))).unwrap_or(false)
        })
    })
}

#[derive(Serialize)]
struct FixedEnd {
    var: String,
    value: String,
}

#[derive(Serialize)]
struct RodCtx {
    from: String,
    to: String,
    balls: Vec<String>,
}

/// Prefix of side `i` in variable names: `a` (held) or `b` (base).
pub fn prefix(i: usize) -> &'static str {
    ["a", "b"][i]
}

/// The Customizer variable of argument `name` on side `i` (e.g. `a_wall_t`).
pub fn variable(i: usize, name: &str) -> String {
    format!("{}_{}", prefix(i), name)
}

/// Renders the assembly text.
pub fn assembly_scad(spec: &AssemblySpec) -> Result<String, tera::Error> {
    let mut holders = Vec::new();
    let mut mechanical = Vec::new();
    let mut uses = vec![format!("{}/rod.scad", spec.library)];
    let mut solids = Vec::new();
    for (i, side) in spec.sides.iter().enumerate() {
        match side {
            AssemblySide::Mechanical { design, pose, object } => {
                let s = table::spec(design.kind);
                let mut params = Vec::new();
                for (f, (name, value)) in s.fit.iter().zip(&design.fit) {
                    params.push(ParamCtx {
                        var: variable(i, name),
                        value: num(*value),
                        min: num(f.min),
                        max: num(f.max),
                        step: "0.1".into(),
                        doc: format!("Fit: the object's {}", crate::holders::shape_field_str(f.from)),
                        unit: f.unit.clone(),
                        note: format!("fitted to {}", escape::scad_comment(object)),
                    });
                }
                for (p, (name, value)) in s.params.iter().zip(&design.params) {
                    params.push(ParamCtx {
                        var: variable(i, name),
                        value: num(*value),
                        min: num(p.min),
                        max: num(p.max),
                        step: num(p.step),
                        doc: p.doc.clone(),
                        unit: p.unit.clone(),
                        note: "optimised".into(),
                    });
                }
                let side_name = ["A", "B"][i];
                holders.push(HolderTab {
                    tab: format!("Holder {side_name}: {} on {}", design.kind.name(), escape::scad_comment(object)),
                    params,
                });
                let args = design
                    .arguments()
                    .iter()
                    .map(|(n, _)| format!("{n} = {}", variable(i, n)))
                    .collect::<Vec<_>>()
                    .join(", ");
                uses.push(format!("{}/holders/{}.scad", spec.library, design.kind.name()));
                let fn_arg = if module_takes_fragments(design.kind.name()) { ", fn = fragments".to_string() } else { String::new() };
                mechanical.push(MechCtx { prefix: prefix(i).into(), module: design.kind.name().into(), pose: matrix(pose), args, fn_arg });
            }
            AssemblySide::Solid { file, module, .. } => {
                uses.push(file.clone());
                solids.push(format!("{module}();"));
            }
        }
    }
    let mut fixed_ends = Vec::new();
    let mut rods = Vec::new();
    for (k, (a, b)) in spec.rod_ends.iter().enumerate() {
        let mut balls = Vec::new();
        let mut end = |e: &RodEnd, which: &str| -> String {
            let var = format!("rod{}_{which}", k + 1);
            match e {
                RodEnd::Anchor(i) => format!("{}_end", prefix(*i)),
                RodEnd::Point(p) => {
                    fixed_ends.push(FixedEnd { var: var.clone(), value: vec3(p) });
                    var
                }
                RodEnd::Surface { point, normal } => {
                    fixed_ends.push(FixedEnd { var: format!("{var}_on"), value: vec3(point) });
                    fixed_ends.push(FixedEnd { var: format!("{var}_normal"), value: vec3(&Point3::from(*normal)) });
                    fixed_ends.push(FixedEnd { var: var.clone(), value: format!("{var}_on + (rod_r - rod_embed) * {var}_normal") });
                    balls.push(var.clone());
                    var
                }
            }
        };
        let from = end(a, "from");
        let to = end(b, "to");
        rods.push(RodCtx { from, to, balls });
    }
    uses.sort();
    uses.dedup();
    let held_name = side_object(&spec.sides[0]);
    let base_name = side_object(&spec.sides[1]);
    let mut ctx = tera::Context::new();
    // User-written text reaches only comments, each through the one .scad comment escape.
    ctx.insert("id", &escape::scad_comment(&spec.id));
    ctx.insert("job", &escape::scad_comment(&spec.job));
    ctx.insert("seed", &spec.seed);
    ctx.insert("held_name", &escape::scad_comment(held_name));
    ctx.insert("base_name", &escape::scad_comment(base_name));
    ctx.insert("holders", &holders);
    ctx.insert("mechanical", &mechanical);
    ctx.insert("uses", &uses);
    ctx.insert("solids", &solids);
    ctx.insert("fixed_ends", &fixed_ends);
    ctx.insert("rods", &rods);
    // Both rounded up at the printed precision, so the rod written is never thinner than the
    // radius its comment says the load needs.
    ctx.insert("rod_r", &num_up(spec.rod_radius_mm));
    ctx.insert("rod_required", &num_up(spec.rod_required_mm));
    ctx.insert("rod_min", &num(crate::rod::MIN_PRINTABLE_RADIUS_MM));
    ctx.insert("rod_max", &num((spec.rod_radius_mm * 3.0).max(20.0).ceil()));
    ctx.insert("rod_embed", &num(spec.rod_embed_mm));
    ctx.insert("fragments", &spec.fragments);
    let mut tera = tera::Tera::default();
    tera.autoescape_on(vec![]);
    tera.add_raw_template("assembly.scad", TEMPLATE)?;
    tera.render("assembly.scad", &ctx)
}

fn side_object(s: &AssemblySide) -> &str {
    match s {
        AssemblySide::Mechanical { object, .. } | AssemblySide::Solid { object, .. } => object,
    }
}

/// The OpenSCAD parameter-set JSON (`openscad -p assembly.json -P optimised`) holding the
/// optimised values, so a user can always go back to them.
pub fn parameter_set_json(spec: &AssemblySpec) -> String {
    let mut set = serde_json::Map::new();
    for (i, side) in spec.sides.iter().enumerate() {
        if let AssemblySide::Mechanical { design, .. } = side {
            for (n, v) in design.arguments() {
                set.insert(variable(i, &n), serde_json::Value::String(num(v)));
            }
        }
    }
    set.insert("rod_r".into(), serde_json::Value::String(num(spec.rod_radius_mm)));
    set.insert("fragments".into(), serde_json::Value::String(spec.fragments.to_string()));
    let doc = serde_json::json!({
        "fileFormatVersion": "1",
        "parameterSets": { "optimised": set },
        "_units": "mm",
    });
    serde_json::to_string_pretty(&doc).expect("json") + "\n"
}

/// A free-form or printed solid as a .scad file: `module <name>()` with a polyhedron in
/// OpenSCAD's winding (clockwise seen from outside). The polyhedron carries the triangles the
/// STL and 3MF carry ([`crate::mesh::clean::for_writing`]): OpenSCAD 2021.01 snaps points to a
/// 1e-6 mm grid, and a boolean's or a mesher's sliver, collinear once snapped, makes CGAL stop
/// with an assertion when it turns the shell into a Nef polyhedron (three of six mug shells did).
pub fn solid_scad(module: &str, mesh: &crate::mesh::Mesh, comment: &str) -> String {
    use std::fmt::Write as _;
    let mesh = &crate::mesh::clean::for_writing(mesh);
    let mut s = String::with_capacity(48 * (mesh.vertices.len() + mesh.triangles.len()) + 256);
    let _ = writeln!(s, "// {}\n// Units: millimetres, world frame. Generated by autoconnect; faces clockwise seen from outside (OpenSCAD).", escape::scad_comment(comment));
    let _ = writeln!(s, "module {module}() {{\n    polyhedron(points = [");
    // Several points and faces per line, without spaces: a third less text for OpenSCAD to read
    // (these files are most of an output folder) and nothing a maker edits by hand.
    for (k, p) in mesh.vertices.iter().enumerate() {
        let sep = if k + 1 == mesh.vertices.len() { "\n" } else if k % POINTS_PER_LINE == POINTS_PER_LINE - 1 { ",\n" } else { "," };
        let _ = write!(s, "[{},{},{}]{sep}", num(p.x), num(p.y), num(p.z));
    }
    let _ = writeln!(s, "    ], faces = [");
    for (k, t) in mesh.triangles.iter().enumerate() {
        let sep = if k + 1 == mesh.triangles.len() { "\n" } else if k % FACES_PER_LINE == FACES_PER_LINE - 1 { ",\n" } else { "," };
        let _ = write!(s, "[{},{},{}]{sep}", t[0], t[2], t[1]);
    }
    let _ = writeln!(s, "    ], convexity = 10);\n}}");
    s
}

/// Points per line of a written polyhedron (see [`solid_scad`]).
const POINTS_PER_LINE: usize = 4;

/// Faces per line of a written polyhedron (see [`solid_scad`]).
const FACES_PER_LINE: usize = 8;

/// Why a candidate's sources could not be written.
#[derive(Debug, thiserror::Error)]
pub enum AssemblyError {
    /// A text file could not be written.
    #[error(transparent)]
    Write(#[from] OutputError),
    /// A mesh file could not be written.
    #[error("{0}: cannot write the part")]
    Part(PathBuf, #[source] MeshError),
    /// The template failed (a bug: the template and its context disagree).
    #[error("assembly template")]
    Template(#[source] tera::Error),
}

/// Which side's files: `held` (A) or `base` (B).
fn side_word(i: usize) -> &'static str {
    ["held", "base"][i]
}

/// Writes candidate `id`'s sources into its folder `dir`: the shells' and printed objects'
/// .scad polyhedra, the targets shells were grown on, the further parts of split shells (STL
/// and 3MF), `assembly.scad` and its parameter set `assembly.json`. `library` is the holder
/// library's path relative to `dir`. Returns the files, relative to `dir`'s parent.
pub fn write_candidate(dir: &Path, id: &str, library: &str, scene: &Scene, sides: [&SideDesign; 2], rods: &RodPlan) -> Result<CandidateFiles, AssemblyError> {
    let objects = [&scene.held, &scene.base];
    let mut files = CandidateFiles { assembly: format!("{id}/assembly.scad"), parameters: format!("{id}/assembly.json"), ..Default::default() };
    let mut asides = Vec::new();
    for i in 0..2 {
        let who = side_word(i);
        let object = objects[i].name.clone();
        match sides[i] {
            SideDesign::Mechanical { design, pose, .. } => {
                asides.push(AssemblySide::Mechanical { design: design.clone(), pose: *pose, object });
            }
            SideDesign::Shell(s) => {
                let mut part_files = Vec::new();
                for (k, part) in s.extra_parts.iter().enumerate() {
                    for ext in ["stl", "3mf"] {
                        let name = format!("shell_{who}_part{}.{ext}", k + 2);
                        let path = dir.join(&name);
                        io::save(&part.mesh, &path, true).map_err(|e| AssemblyError::Part(path.clone(), e))?;
                        part_files.push(format!("{id}/{name}"));
                    }
                }
                let module = format!("shell_{who}");
                let file = format!("{module}.scad");
                let text = solid_scad(&module, &s.solid, &format!("Free-form shell holding '{object}'"));
                fsout::write_text(&dir.join(&file), &text, true)?;
                let target = format!("target_{who}.obj");
                fsout::write_atomic(&dir.join(&target), &io::obj_bytes(&s.shell.target_mesh, "free-form target mesh, world frame"), true)?;
                let (shell_file, target_file, parts) = if i == 0 {
                    (&mut files.shell_held, &mut files.target_mesh_held, &mut files.shell_parts_held)
                } else {
                    (&mut files.shell_base, &mut files.target_mesh_base, &mut files.shell_parts_base)
                };
                *shell_file = Some(format!("{id}/{file}"));
                *target_file = Some(format!("{id}/{target}"));
                *parts = part_files;
                asides.push(AssemblySide::Solid { file, module, object });
            }
            SideDesign::Printed { mesh } => {
                let module = format!("printed_{who}");
                let file = format!("{module}.scad");
                let text = solid_scad(&module, mesh, &format!("Printed object '{object}' fused to the rod"));
                fsout::write_text(&dir.join(&file), &text, true)?;
                asides.push(AssemblySide::Solid { file, module, object });
            }
        }
    }
    let base = asides.pop().expect("two sides");
    let held = asides.pop().expect("two sides");
    let spec = AssemblySpec {
        id: id.to_string(),
        job: scene.settings.job_name.clone(),
        seed: scene.settings.seed,
        sides: [held, base],
        rod_ends: rods.ends.clone(),
        rod_radius_mm: rods.radius_mm,
        rod_required_mm: rods.required_mm,
        rod_embed_mm: ROD_EMBED_MM,
        fragments: scene.settings.fragments,
        library: library.to_string(),
    };
    let scad = assembly_scad(&spec).map_err(AssemblyError::Template)?;
    fsout::write_text(&dir.join("assembly.scad"), &scad, true)?;
    fsout::write_text(&dir.join("assembly.json"), &parameter_set_json(&spec), true)?;
    Ok(files)
}

/// Rewrites the id in a candidate folder's `assembly.scad` after the candidate was renumbered
/// from `old` to `new` (its first line names it).
pub fn renumber(dir: &Path, old: &str, new: &str) -> Result<(), AssemblyError> {
    let path = dir.join("assembly.scad");
    let text = std::fs::read_to_string(&path).map_err(|os_error| OutputError::Io { path: path.display().to_string(), os_error })?;
    let (first, rest) = text.split_once('\n').unwrap_or((&text, ""));
    let head = format!("// autoconnect assembly {old} ");
    let first = match first.strip_prefix(&head) {
        Some(tail) => format!("// autoconnect assembly {new} {tail}"),
        None => first.to_string(),
    };
    fsout::write_text(&path, &format!("{first}\n{rest}"), true)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_modules_with_round_parts_take_fragments() {
        assert!(module_takes_fragments("snap_pipe_clamp"));
        assert!(module_takes_fragments("suction_cup"));
        assert!(!module_takes_fragments("snap_box_clamp"));
        assert!(!module_takes_fragments("no_such_module"));
    }

    #[test]
    fn numbers_print_short_and_without_negative_zero() {
        assert_eq!(num(2.5), "2.5");
        assert_eq!(num(-0.0000001), "0");
        assert_eq!(num(3.0), "3");
        assert_eq!(num(1.0 / 3.0), "0.333333");
    }

    #[test]
    fn lower_bounds_print_rounded_up() {
        // The rod comment says what the load needs; the written rod must not read thinner.
        assert_eq!(num_up(3.8845886), "3.884589");
        assert_eq!(num_up(3.3414661), "3.341467");
        assert_eq!(num_up(3.5), "3.5");
        assert_eq!(num_up(0.1 + 0.2), "0.3");
        assert_eq!(num_up(2.0 / 3.0), "0.666667");
    }

    #[test]
    fn matrices_print_row_major() {
        let m = Matrix4::new_translation(&nalgebra::Vector3::new(1.0, 2.0, 3.0));
        assert_eq!(matrix(&m), "[[1, 0, 0, 1], [0, 1, 0, 2], [0, 0, 1, 3], [0, 0, 0, 1]]");
    }

    /// The corners of each written face as OpenSCAD reads them: the printed decimals in
    /// millionths of a millimetre (its grid), exactly.
    fn faces_as_read(text: &str) -> Vec<[[i64; 3]; 3]> {
        let body = |from: &str, to: &str| text[text.find(from).unwrap() + from.len()..text.find(to).unwrap()].to_string();
        let numbers = |s: String| -> Vec<String> { s.split(|c: char| "[], \n".contains(c)).filter(|x| !x.is_empty()).map(str::to_string).collect() };
        let micro = |x: &str| -> i64 {
            let (int, frac) = x.split_once('.').unwrap_or((x, ""));
            let sign = if int.starts_with('-') { -1 } else { 1 };
            let whole: i64 = int.trim_start_matches('-').parse().unwrap();
            let frac: i64 = format!("{frac:0<6}").parse().unwrap();
            sign * (whole * 1_000_000 + frac)
        };
        let points: Vec<[i64; 3]> = numbers(body("points = [", "], faces")).chunks(3).map(|c| [micro(&c[0]), micro(&c[1]), micro(&c[2])]).collect();
        let faces: Vec<usize> = numbers(body("faces = [", "], convexity")).iter().map(|x| x.parse().unwrap()).collect();
        faces.chunks(3).map(|f| [points[f[0]], points[f[1]], points[f[2]]]).collect()
    }

    /// Input that broke it: three of six mug shells made OpenSCAD 2021.01 stop with "CGAL ERROR:
    /// assertion violation" because slivers a few nanometres thick were written as they were and
    /// became collinear on OpenSCAD's 1e-6 mm grid. Here a 10 mm cube whose front bottom edge
    /// has a vertex 4 nm above its midpoint, with the sliver that closes it.
    #[test]
    fn no_written_face_is_collinear_on_openscads_grid() {
        use nalgebra::Point3;
        let p = |x: f64, y: f64, z: f64| Point3::new(x, y, z);
        let cube = crate::mesh::Mesh {
            vertices: vec![p(0., 0., 0.), p(10., 0., 0.), p(10., 10., 0.), p(0., 10., 0.), p(0., 0., 10.), p(10., 0., 10.), p(10., 10., 10.), p(0., 10., 10.), p(5., 0., 4e-9)],
            triangles: vec![
                [0, 2, 1], [0, 3, 2], [0, 8, 4], [8, 1, 5], [8, 5, 4], [0, 1, 8], [1, 2, 6], [1, 6, 5],
                [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7], [4, 5, 6], [4, 6, 7],
            ],
        };
        assert!(crate::mesh::check::inspect(&cube).problems().is_none(), "the input is a closed solid");
        let text = solid_scad("shell_held", &cube, "sliver");
        for [a, b, c] in faces_as_read(&text) {
            let (u, v) = ([b[0] - a[0], b[1] - a[1], b[2] - a[2]], [c[0] - a[0], c[1] - a[1], c[2] - a[2]]);
            let n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
            assert_ne!(n, [0, 0, 0], "face {a:?} {b:?} {c:?} is collinear as OpenSCAD reads it");
        }
        let ev = crate::render::lang::evaluate_source(&format!("{text}\nshell_held();\n"), std::path::Path::new("shell_held.scad"), &[]).unwrap();
        let mesh = crate::render::geometry::build(&ev.csg).unwrap();
        assert!((mesh.volume() - 1000.0).abs() < 1e-6, "volume {}", mesh.volume());
    }

    /// Input that broke it: an object named `L\ncube(777);\n//` put a live cube into
    /// printed_held.scad's comment line.
    #[test]
    fn a_hostile_name_in_a_solid_file_stays_a_comment() {
        let cube = crate::render::geometry::build(&crate::render::csg::Csg::Cube { size: [1.0; 3], center: false }).unwrap();
        for name in ["L\ncube(777);\n//", "L */ cube(778); /* ", "x\r\ncube(779);\0"] {
            let text = solid_scad("printed_held", &cube, &format!("Printed object '{name}' fused to the rod"));
            let src = format!("{text}\nprinted_held();\n");
            let ev = crate::render::lang::evaluate_source(&src, std::path::Path::new("printed_held.scad"), &[]).unwrap();
            let mesh = crate::render::geometry::build(&ev.csg).unwrap();
            assert!((mesh.volume() - 1.0).abs() < 1e-9, "{name:?}: volume {}", mesh.volume());
        }
    }
}
