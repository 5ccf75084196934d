//! The commands behind the CLI: each validates its flags into a configuration, runs the
//! library and prints human text on stderr, machine-readable output on stdout.

use crate::job;
use crate::mesh::{check, io};
use crate::pipeline::{self, ConnectOptions};
use crate::render::{self, Engine};
use anyhow::{bail, Context, Result};
use std::path::Path;

/// Writes `text` and a newline to stdout. A reader that went away (`autoconnect check x.stl |
/// head -1`) ends the output quietly instead of failing.
fn print_stdout(text: &str) -> Result<()> {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    match writeln!(out, "{text}").and_then(|_| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e).context("cannot write to stdout"),
        _ => Ok(()),
    }
}

fn check_mesh_ext(out: &Path) -> Result<()> {
    match out.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
        Some("stl") | Some("3mf") => Ok(()),
        _ => bail!("{}: output must end in .stl or .3mf", out.display()),
    }
}

fn print_summary(report: &crate::report::Report, out: &Path) {
    let valid = report.candidates.iter().filter(|c| c.valid).count();
    eprintln!(
        "wrote {} candidate(s) to {} (seed {}): {valid} valid, {} failed a check",
        report.candidates.len(),
        out.display(),
        report.seed,
        report.candidates.len() - valid
    );
    for d in &report.dropped {
        let why: Vec<&str> = d.failed_checks.iter().map(|f| f.detail.as_str()).collect();
        eprintln!("  dropped ({}, --only-valid): {}: {}", d.id, d.design, why.join("; "));
    }
    for c in &report.candidates {
        let types: Vec<&str> = c.holders.iter().map(|h| h.type_name()).collect();
        let print = c.print.as_ref().map(|p| {
            let time = p.estimate.as_ref().filter(|e| e.failures.is_empty()).map(|e| format!(", {}", crate::print::estimate::duration_text(e.total_time_s)));
            format!("  {} part(s){}", p.parts.len(), time.unwrap_or_default())
        });
        eprintln!(
            "  {}: {}  volume {:.0} mm^3 ({:.1} g)  rod r {:.2} mm{}{}",
            c.id,
            types.join(" + "),
            c.volume_mm3,
            c.mass_g,
            c.rod.radius_mm,
            print.unwrap_or_default(),
            if c.valid { String::new() } else { format!("  INVALID: {}", c.failed_checks.iter().map(|f| f.detail.as_str()).collect::<Vec<_>>().join("; ")) }
        );
    }
    for w in &report.warnings {
        eprintln!("warning: {w}");
    }
}

/// `autoconnect connect`.
pub fn connect(job_path: &Path, opts: &ConnectOptions, json: bool) -> Result<u8> {
    let job = job::load_job(job_path)?;
    let outcome = pipeline::connect(&job, opts)?;
    if json {
        print_stdout(&serde_json::to_string_pretty(&outcome.report)?)?;
    }
    if opts.progress {
        print_summary(&outcome.report, &opts.out_dir);
    }
    Ok(if outcome.report.candidates.iter().any(|c| c.valid) { 0 } else { NO_VALID_CANDIDATE })
}

/// Exit code of `connect` when it wrote its folder but no candidate passed every check.
pub const NO_VALID_CANDIDATE: u8 = 4;
/// One line for an error and its causes: each cause is added only when the message does not
/// already say it (our errors embed their source's text, which anyhow would repeat).
pub fn error_message(e: &anyhow::Error) -> String {
    let mut msg = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !msg.contains(&c) {
            msg.push_str(": ");
            msg.push_str(&c);
        }
    }
    msg
}

/// Splits `-D name=value` flags.
pub fn parse_defines(defines: &[String]) -> Result<Vec<(String, String)>> {
    defines
        .iter()
        .map(|d| {
            let (n, v) = d.split_once('=').with_context(|| format!("-D {d}: expected NAME=VALUE"))?;
            let n = n.trim();
            if n.is_empty() || !n.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '$') {
                bail!("-D {d}: '{n}' is not a variable name");
            }
            Ok((n.to_string(), v.trim().to_string()))
        })
        .collect()
}

/// The minimums a .scad file's comments ask for: a comment line saying `at least <number>` right
/// above a top-level assignment `name = ...;` (as the assembly's `rod_r`: "the load needs at
/// least 3.35 mm"), as `(name, minimum, 1-based line)`.
pub fn required_minimums(source: &str) -> Vec<(String, f64, usize)> {
    let mut out = Vec::new();
    let mut pending: Option<f64> = None;
    for (i, line) in source.lines().enumerate() {
        let t = line.trim();
        if let Some(comment) = t.strip_prefix("//") {
            pending = comment.split("at least").nth(1).and_then(|rest| {
                let num: String = rest.trim_start().chars().take_while(|c| c.is_ascii_digit() || *c == '.').collect();
                num.trim_end_matches('.').parse::<f64>().ok()
            });
            continue;
        }
        if let (Some(min), Some((name, _))) = (pending.take(), t.split_once('=')) {
            let name = name.trim();
            if !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                out.push((name.to_string(), min, i + 1));
            }
        }
    }
    out
}

/// Warnings for `-D name=value` overrides below the minimum the file's comments give for `name`
/// ([`required_minimums`]); values are OpenSCAD expressions, evaluated as such.
pub fn below_required_minimum(file: &Path, defines: &[(String, String)]) -> Vec<String> {
    let Ok(source) = std::fs::read_to_string(file) else { return Vec::new() };
    let minimums = required_minimums(&source);
    let mut out = Vec::new();
    for (name, value) in defines {
        let Some((_, min, line)) = minimums.iter().find(|(n, _, _)| n == name) else { continue };
        let v = value.parse::<f64>().ok().or_else(|| render::lang::eval_expression(file, value).ok().and_then(|v| v.as_f64()));
        if let Some(v) = v.filter(|v| v < min) {
            out.push(format!(
                "-D {name}={value}: {v} is below the {min} the comment above {name} asks for ({}:{line}); the part may not carry the load",
                file.display()
            ));
        }
    }
    out
}

/// `autoconnect render`.
pub fn render(file: &Path, out: &Path, engine: Engine, defines: &[String], force: bool) -> Result<u8> {
    check_mesh_ext(out)?;
    if out.exists() && !force {
        bail!("{}: already exists; pass --force to overwrite it", out.display());
    }
    let defines = parse_defines(defines)?;
    for w in below_required_minimum(file, &defines) {
        eprintln!("warning: {w}");
    }
    let t = std::time::Instant::now();
    let mesh = crate::mesh::clean::for_writing(&render::render_file(file, &defines, engine)?);
    let rep = check::inspect(&mesh);
    io::save(&mesh, out, force)?;
    eprintln!(
        "wrote {} ({} triangles, volume {:.1} mm^3, genus {}, {:.0} ms)",
        out.display(),
        rep.triangles,
        rep.volume,
        rep.genus,
        t.elapsed().as_secs_f64() * 1000.0
    );
    Ok(0)
}

/// `autoconnect check`: exit 0 when printable, 3 when not.
pub fn check(mesh: &Path, json: bool) -> Result<u8> {
    let m = io::load(mesh)?;
    let rep = check::inspect(&m);
    if json {
        let mut v = serde_json::to_value(&rep)?;
        v["file"] = serde_json::json!(mesh.display().to_string());
        v["printable"] = serde_json::json!(rep.printable());
        v["problems"] = serde_json::json!(rep.problems());
        v["units"] = serde_json::json!("file units (mm for our outputs)");
        print_stdout(&serde_json::to_string_pretty(&v)?)?;
    } else {
        let b = m.bbox();
        let verdict = match rep.problems() {
            None => "printable: watertight, consistently oriented, positive volume".to_string(),
            Some(p) => format!("NOT printable: {p}"),
        };
        print_stdout(&format!(
            "{}: {} triangles, {} vertices, volume {:.3}, area {:.3}, genus {}, components {}, bbox {:.3} x {:.3} x {:.3}\n{verdict}",
            mesh.display(),
            rep.triangles,
            rep.vertices,
            rep.volume,
            rep.area,
            rep.genus,
            rep.components,
            b.size().x,
            b.size().y,
            b.size().z
        ))?;
    }
    Ok(if rep.printable() { 0 } else { 3 })
}

/// `autoconnect demo`; `slice`: print estimates from PrusaSlicer when it is installed.
pub fn demo(out: &Path, force: bool, slice: bool) -> Result<u8> {
    let job = crate::examples::demo_job();
    let opts = ConnectOptions {
        out_dir: out.to_path_buf(),
        force,
        engine: Some(Engine::Embedded),
        previews: true,
        progress: true,
        only_valid: false,
        slice,
    };
    let outcome = pipeline::connect(&job, &opts)?;
    print_summary(&outcome.report, out);
    if let Some(stl) = outcome.report.candidates.first().and_then(|c| c.files.stl.as_ref()) {
        eprintln!("print-ready connector: {}", out.join(stl).display());
    }
    Ok(0)
}

/// `autoconnect preview`.
pub fn preview(job_path: &Path, out: &Path, force: bool) -> Result<u8> {
    let job = job::load_job(job_path)?;
    let scene = crate::scene::build_scene(&job)?;
    crate::pictures::write_job_preview(&scene, out, force)?;
    eprintln!("wrote {}", out.display());
    Ok(0)
}

/// `autoconnect pick`.
pub fn pick(dir: &Path, id: &str, out: &Path, force: bool) -> Result<u8> {
    check_mesh_ext(out)?;
    if out.exists() && !force {
        bail!("{}: already exists; pass --force to overwrite it", out.display());
    }
    let report_path = dir.join("report.json");
    let report = crate::report::Report::load(&report_path)?;
    let c = report.candidate(id).with_context(|| {
        let ids: Vec<&str> = report.candidates.iter().map(|c| c.id.as_str()).collect();
        format!("{}: no candidate '{id}' (have {})", report_path.display(), ids.join(", "))
    })?;
    let assembly = dir.join(&c.files.assembly);
    let mesh = crate::mesh::clean::for_writing(&render::render_file(&assembly, &[], Engine::Embedded)?);
    io::save(&mesh, out, force)?;
    let rep = check::inspect(&mesh);
    eprintln!("wrote {} ({} triangles, volume {:.1} mm^3, printable: {})", out.display(), rep.triangles, rep.volume, rep.printable());
    crate::slicer::report_slice(out);
    Ok(0)
}

/// `autoconnect bench [--quick] [--detect]`.
pub fn bench(quick: bool, detect_only: bool) -> Result<u8> {
    crate::bench::run(quick, detect_only)?;
    Ok(0)
}

/// Parses a length unit name (`mm`, `cm`, `m`, `in`).
fn parse_unit(s: &str) -> Result<crate::units::LengthUnit> {
    use crate::units::LengthUnit;
    Ok(match s {
        "mm" => LengthUnit::Mm,
        "cm" => LengthUnit::Cm,
        "m" => LengthUnit::M,
        "in" => LengthUnit::In,
        other => bail!("--units {other}: use mm, cm, m or in"),
    })
}

/// `autoconnect detect`: the standard shapes on a mesh, as job-file lines (stdout) or JSON.
/// Exit 0 when at least one shape was found, 1 (with the closest refused shape named) when not.
pub fn detect(mesh_path: &Path, units: &str, tolerance: Option<f64>, angle: f64, seed: u64, json: bool) -> Result<u8> {
    use crate::detect::{self, describe, DetectOptions};
    let unit = parse_unit(units)?;
    let raw = io::load(mesh_path)?;
    let mesh = raw.transformed(&nalgebra::Matrix4::new_scaling(unit.to_mm()));
    let t = std::time::Instant::now();
    let det = detect::detect_shapes(&mesh, &DetectOptions { tolerance_mm: tolerance, angle_deg: angle, seed })
        .map_err(|e| anyhow::anyhow!("{}: {e}", mesh_path.display()))?;
    let ms = t.elapsed().as_secs_f64() * 1000.0;
    let kinds = crate::holders::HolderKind::ALL;
    let entries = describe::entries(&det, &kinds);
    if json {
        let v = serde_json::json!({
            "schema": "autoconnect-detect/1",
            "file": mesh_path.display().to_string(),
            "units": { "length": "mm", "angle": "deg", "time": "ms" },
            "mesh_units": units,
            "frame": "the mesh's own axes, scaled to mm",
            "triangles": mesh.triangles.len(),
            "noise_mm": det.noise_mm,
            "tolerance_mm": det.tolerance_mm,
            "tolerance_auto": det.tolerance_auto,
            "angle_deg": det.angle_deg,
            "seed": det.seed,
            "time_ms": (ms * 10.0).round() / 10.0,
            "shapes": entries,
            "rejected": det.rejected.iter().map(|r| serde_json::json!({"shape": r.description, "area_mm2": r.area_mm2, "reason": r.reason})).collect::<Vec<_>>(),
            "notes": det.notes,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "# {}: {} triangles in {units}, shown in mm; surface noise {:.3} mm, tolerance {:.3} mm ({}), normals within {:.0} deg, seed {seed}; {:.0} ms",
            mesh_path.display(),
            mesh.triangles.len(),
            det.noise_mm,
            det.tolerance_mm,
            if det.tolerance_auto { "3 x noise" } else { "given" },
            det.angle_deg,
            ms
        );
        if !det.shapes.is_empty() {
            println!(
                "# Shapes in the mesh's own frame: paste one into an [[object]] with mesh = \"{}\", mesh_units = \"{units}\", units = \"mm\" and no rotate_deg / translate.",
                mesh_path.display()
            );
        }
        for (d, e) in det.shapes.iter().zip(&entries) {
            let mut info = format!(
                "# {}: {:.0} mm^2, residual {:.3} mm rms ({:.3} max), {:.0}% of its region fits",
                describe::label(d),
                d.area_mm2,
                d.residual_rms_mm,
                d.residual_max_mm,
                100.0 * d.fit_fraction
            );
            match &e.extent {
                describe::ExtentEntry::Axial { usable_mm, arc_deg, depth_mm, .. } => {
                    if let Some(u) = usable_mm {
                        info += &format!(", usable {:.1} mm", u[1] - u[0]);
                    }
                    if let Some(a) = arc_deg {
                        info += &format!(", arc {a:.0} deg");
                    }
                    if let Some(dp) = depth_mm {
                        info += &format!(", {dp:.0} mm deep");
                    }
                }
                describe::ExtentEntry::Planar { usable_diameter_mm: u, .. } => info += &format!(", free disc D{u:.0}"),
            }
            if !d.faces.is_empty() {
                info += &format!(", faces {}", d.faces.join(" "));
            }
            println!("{info}");
            println!("#   holders: {}", if e.holders.is_empty() { "none fit".to_string() } else { e.holders.join(", ") });
            for w in &e.too_small {
                println!("#   {w}");
            }
            println!("{}", e.toml);
        }
        for n in &det.notes {
            eprintln!("note: {n}");
        }
    }
    if det.shapes.is_empty() {
        let e = match (det.tolerance_auto, detect::NOISE_MULTIPLE * det.noise_mm > det.tolerance_mm) {
            (false, true) => detect::DetectError::TooNoisy(format!(
                "the surface noise ({:.3} mm) is more than a third of the tolerance {:.3} mm, and no shape was found: raise --tolerance to at least {:.2} mm",
                det.noise_mm,
                det.tolerance_mm,
                detect::NOISE_MULTIPLE * det.noise_mm
            )),
            _ => detect::DetectError::NothingFound(det.nothing_found()),
        };
        bail!("{}: {e}", mesh_path.display());
    }
    Ok(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Input that broke it: a missing job file printed "cannot read job file: No such file or
    /// directory (os error 2): No such file or directory (os error 2)".
    #[test]
    fn error_causes_are_not_repeated() {
        let direct = job::load_job(Path::new("/nonexistent/job.toml")).unwrap_err();
        let m = crate::error::chain(&direct);
        assert_eq!(m.matches("os error 2").count(), 1, "{m}");
        let e = anyhow::Error::from(direct);
        let m = error_message(&e);
        assert_eq!(m.matches("os error 2").count(), 1, "{m}");
        let with_context = Err::<(), _>(e).context("loading the job").unwrap_err();
        let m = error_message(&with_context);
        assert!(m.starts_with("loading the job: /nonexistent/job.toml") && m.matches("os error 2").count() == 1, "{m}");
    }
}
