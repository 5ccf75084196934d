//! Benchmark of the two rendering engines on one assembly-like file: a holder from the
//! library, a rod, and a 10 000-triangle polyhedron (a stand-in for a free-form shell, written
//! in OpenSCAD's clockwise winding), unioned. The embedded engine (median of `reps` runs) and
//! the OpenSCAD binary (once, when installed) render the same file; the rows report both times
//! and the speed-up. Called by `autoconnect bench`.

use super::{render_file, Engine};
use crate::holders::table;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Longitude segments and latitude bands of the blob: `2 * SEGMENTS * (BANDS - 1)` triangles.
const SEGMENTS: usize = 100;
/// Latitude bands (poles included as single vertices).
const BANDS: usize = 51;
/// Facets of the holder and the rod.
const BENCH_FN: u32 = 48;

/// A closed, lumpy, star-shaped blob around `centre` with outward (counter-clockwise) triangles:
/// `2 * SEGMENTS * (BANDS - 1)` = 10 000 of them.
fn blob(centre: [f64; 3], radius: f64) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let r_at = |theta: f64, phi: f64| radius * (1.0 + 0.12 * (3.0 * theta).sin() * (2.0 * phi).cos() + 0.05 * (5.0 * phi).sin());
    let point = |theta: f64, phi: f64| {
        let r = r_at(theta, phi);
        [centre[0] + r * theta.sin() * phi.cos(), centre[1] + r * theta.sin() * phi.sin(), centre[2] + r * theta.cos()]
    };
    let mut pts = vec![point(0.0, 0.0), point(std::f64::consts::PI, 0.0)];
    for i in 1..BANDS {
        let theta = std::f64::consts::PI * i as f64 / BANDS as f64;
        for j in 0..SEGMENTS {
            pts.push(point(theta, 2.0 * std::f64::consts::PI * j as f64 / SEGMENTS as f64));
        }
    }
    let ring = |i: usize, j: usize| 2 + (i - 1) * SEGMENTS + j % SEGMENTS;
    let mut tris = Vec::with_capacity(2 * SEGMENTS * (BANDS - 1));
    for j in 0..SEGMENTS {
        tris.push([0, ring(1, j), ring(1, j + 1)]);
        tris.push([1, ring(BANDS - 1, j + 1), ring(BANDS - 1, j)]);
    }
    for i in 1..BANDS - 1 {
        for j in 0..SEGMENTS {
            let (a, b, c, d) = (ring(i, j), ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1));
            tris.push([a, c, d]);
            tris.push([a, d, b]);
        }
    }
    (pts, tris)
}

/// Writes the library and `assembly.scad` into `dir`; returns the assembly's path and the
/// polyhedron's triangle count.
fn write_assembly(dir: &Path) -> anyhow::Result<(PathBuf, usize)> {
    for (rel, src) in table::library_files() {
        let p = dir.join(rel);
        if let Some(parent) = p.parent() {
            std::fs::create_dir_all(parent)?;
        }
        std::fs::write(p, src)?;
    }
    // The rod leaves the clamp's pad on +x; the shell sits on its far end, overlapping it, so
    // the union is one part.
    let (pts, tris) = blob([62.0, 0.0, 0.0], 14.0);
    let mut s = String::new();
    s.push_str("// Benchmark assembly: holder + rod + a 10k-triangle shell.\n");
    s.push_str("use <holders/snap_pipe_clamp.scad>\nuse <rod.scad>\n");
    s.push_str("shell_points = [");
    for (i, p) in pts.iter().enumerate() {
        let _ = write!(s, "{}[{:.4}, {:.4}, {:.4}]", if i > 0 { ", " } else { "" }, p[0], p[1], p[2]);
    }
    s.push_str("];\nshell_faces = [");
    for (i, t) in tris.iter().enumerate() {
        // OpenSCAD lists faces clockwise seen from outside.
        let _ = write!(s, "{}[{}, {}, {}]", if i > 0 { ", " } else { "" }, t[2], t[1], t[0]);
    }
    s.push_str("];\n");
    let _ = write!(
        s,
        "union() {{\n    snap_pipe_clamp(pipe_d = 25, wall_t = 3, width = 15, wrap_deg = 240, interference = 0.2, fn = {BENCH_FN});\n    \
         rod([17, 0, 0], [52, 0, 0], 4, {BENCH_FN});\n    polyhedron(points = shell_points, faces = shell_faces);\n}}\n"
    );
    let path = dir.join("assembly.scad");
    std::fs::write(&path, s)?;
    Ok((path, tris.len()))
}

/// Benchmark rows `(stage, input, ms, target)`: the embedded render (median of `reps`), the
/// OpenSCAD render (once; a note row when the binary is missing) and the speed-up.
pub fn bench_rows(reps: usize, row: &mut dyn FnMut(&str, &str, f64, &str)) -> anyhow::Result<()> {
    let dir = tempfile::tempdir()?;
    let (path, n_tris) = write_assembly(dir.path())?;
    let input = format!("holder + rod + {n_tris}-tri polyhedron");
    let mut times = Vec::new();
    let mut ours = None;
    for _ in 0..reps.max(1) {
        let t = Instant::now();
        let mesh = render_file(&path, &[], Engine::Embedded)?;
        times.push(t.elapsed().as_secs_f64() * 1000.0);
        ours = Some(mesh);
    }
    times.sort_by(f64::total_cmp);
    let embedded_ms = times[times.len() / 2];
    let ours = ours.expect("at least one run");
    row("render assembly (embedded)", &input, embedded_ms, "< 2000 ms");
    if super::openscad::openscad_version().is_none() {
        row("render assembly (OpenSCAD)", &input, f64::NAN, "skipped: openscad is not installed");
        return Ok(());
    }
    let t = Instant::now();
    let theirs = render_file(&path, &[], Engine::OpenScad)?;
    let openscad_ms = t.elapsed().as_secs_f64() * 1000.0;
    let version = super::openscad::openscad_version().unwrap_or_default();
    row(&format!("render assembly (OpenSCAD {version})"), &input, openscad_ms, "reference (1 run)");
    let dv = 100.0 * (ours.volume() - theirs.volume()) / theirs.volume();
    let db = ours.bbox().max_corner_distance(&theirs.bbox());
    row(
        "render speed-up embedded/OpenSCAD",
        &input,
        embedded_ms,
        &format!("{:.1}x faster (target >= 20x); volume {dv:+.3}%, bbox {db:.3} mm apart", openscad_ms / embedded_ms),
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Mesh;
    use nalgebra::Point3;

    #[test]
    fn the_bench_shell_is_a_closed_outward_10k_triangle_polyhedron() {
        let (pts, tris) = blob([0.0, 62.0, 0.0], 14.0);
        assert_eq!(tris.len(), 10_000);
        let mesh = Mesh {
            vertices: pts.iter().map(|p| Point3::new(p[0], p[1], p[2])).collect(),
            triangles: tris.iter().map(|t| [t[0] as u32, t[1] as u32, t[2] as u32]).collect(),
        };
        let report = crate::mesh::check::inspect(&mesh);
        assert!(report.problems().is_none(), "{:?}", report.problems());
        // Outward: the volume is positive and near the sphere's.
        let sphere = 4.0 / 3.0 * std::f64::consts::PI * 14f64.powi(3);
        assert!((mesh.volume() / sphere - 1.0).abs() < 0.1, "{} vs {sphere}", mesh.volume());
    }

    /// Measures the engines (slow: OpenSCAD takes a while). Run with
    /// `cargo test --release --lib render::bench -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn measure_embedded_against_openscad() {
        bench_rows(5, &mut |stage, input, ms, target| println!("{stage:<40} {input:<36} {ms:>10.1} ms   {target}")).unwrap();
    }
}
#[cfg(test)]
mod phase_timings {
    /// Where the embedded render's time goes (minimum of 7 runs per phase). Run with
    /// `cargo test --release --lib render::bench::phase_timings -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn phases() {
        let dir = tempfile::tempdir().unwrap();
        let (path, _) = super::write_assembly(dir.path()).unwrap();
        let src = std::fs::read_to_string(&path).unwrap();
        let file = std::sync::Arc::new(path.clone());
        let min_ms = |f: &mut dyn FnMut()| {
            (0..7)
                .map(|_| {
                    let t = std::time::Instant::now();
                    f();
                    t.elapsed().as_secs_f64() * 1000.0
                })
                .fold(f64::INFINITY, f64::min)
        };
        let lex = min_ms(&mut || drop(crate::render::lang::lexer::tokenize(&src, &file).unwrap()));
        let parse = min_ms(&mut || drop(crate::render::lang::parser::parse_file(&src, &file).unwrap()));
        let eval = min_ms(&mut || drop(crate::render::lang::evaluate_file(&path, &[]).unwrap()));
        let ev = crate::render::lang::evaluate_file(&path, &[]).unwrap();
        let geom = min_ms(&mut || { let _ = crate::render::geometry::build(&ev.csg).unwrap(); });
        let mesh = crate::render::geometry::build(&ev.csg).unwrap();
        let check = min_ms(&mut || { std::hint::black_box(crate::mesh::check::inspect(&mesh)); });
        let total = min_ms(&mut || drop(crate::render::render_file(&path, &[], crate::render::Engine::Embedded).unwrap()));
        eprintln!("lex {lex:.1} ms, parse (incl. lex) {parse:.1} ms, evaluate (incl. parse) {eval:.1} ms, geometry {geom:.1} ms, check {check:.1} ms, render_file {total:.1} ms");
    }
}
