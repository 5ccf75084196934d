//! The OpenSCAD binary as a rendering engine: runs it, parses its stderr, validates the mesh.
//!
//! OpenSCAD 2021.01 exits 0 after many geometry errors, so any stderr line containing `ERROR`,
//! `WARNING` or `DEPRECATED` counts as a failure and is quoted in the error. A run that exceeds its time
//! limit is killed.

use crate::mesh::check::inspect;
use crate::mesh::io::{load, MeshError};
use crate::mesh::Mesh;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant, SystemTime};

/// The program we run (looked up on `PATH`).
pub const OPENSCAD: &str = "openscad";

/// Why rendering (or echoing) with OpenSCAD failed.
#[derive(Debug, thiserror::Error)]
pub enum OpenscadError {
    /// The binary could not be started.
    #[error("cannot run `{OPENSCAD}`: {source}; install OpenSCAD (Debian: apt install openscad) or use the embedded renderer")]
    NotInstalled {
        /// The OS error.
        source: std::io::Error,
    },
    /// A `-D` definition was malformed.
    #[error("bad -D definition `{name}`: {reason}")]
    InvalidDefine {
        /// The variable name given.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// The run exceeded its time limit and was killed.
    #[error("{scad}: OpenSCAD did not finish within {seconds:.1} s and was killed; simplify the model (lower $fn) or raise the timeout")]
    Timeout {
        /// The input file.
        scad: PathBuf,
        /// The limit in seconds.
        seconds: f64,
    },
    /// OpenSCAD exited with an error code or printed ERROR/WARNING lines.
    #[error("{scad}: OpenSCAD failed (exit {code:?}):\n{}", lines.join("\n"))]
    Failed {
        /// The input file.
        scad: PathBuf,
        /// The exit code (`None` when killed by a signal).
        code: Option<i32>,
        /// The ERROR/WARNING lines (or the last stderr lines when there were none).
        lines: Vec<String>,
    },
    /// OpenSCAD reported success but wrote no (new) output file.
    #[error("{out}: OpenSCAD wrote no output file (is the top-level object empty or 2-D?)")]
    NoOutput {
        /// The expected output.
        out: PathBuf,
    },
    /// The output could not be read.
    #[error(transparent)]
    Load(#[from] MeshError),
    /// The output mesh is not printable.
    #[error("{out}: OpenSCAD's mesh is not printable: {problems}")]
    NotPrintable {
        /// The output file.
        out: PathBuf,
        /// What the check found.
        problems: String,
    },
    /// Some other I/O problem (temporary files, pipes).
    #[error("OpenSCAD run: {0}")]
    Io(#[from] std::io::Error),
}

/// What one OpenSCAD run printed.
struct RunOutput {
    code: Option<i32>,
    stderr: String,
}

fn check_defines(defines: &[(String, String)]) -> Result<(), OpenscadError> {
    for (name, value) in defines {
        let mut chars = name.chars();
        let ok_start = chars.next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_' || c == '$');
        if !ok_start || !chars.all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(OpenscadError::InvalidDefine {
                name: name.clone(),
                reason: "a variable name is letters, digits and _ (not starting with a digit)".into(),
            });
        }
        if value.trim().is_empty() || value.contains('\n') || value.contains('\r') {
            return Err(OpenscadError::InvalidDefine {
                name: name.clone(),
                reason: format!("value {value:?} must be one non-empty OpenSCAD expression on one line"),
            });
        }
    }
    Ok(())
}

/// Runs `openscad -o out [-D name=value]... scad`, killing it after `timeout`.
fn run(scad: &Path, out: &Path, defines: &[(String, String)], timeout: Duration) -> Result<RunOutput, OpenscadError> {
    check_defines(defines)?;
    let mut cmd = Command::new(OPENSCAD);
    cmd.arg("-o").arg(out);
    for (name, value) in defines {
        cmd.arg("-D").arg(format!("{name}={value}"));
    }
    cmd.arg(scad).stdin(Stdio::null()).stdout(Stdio::null()).stderr(Stdio::piped());
    let mut child = cmd.spawn().map_err(|source| OpenscadError::NotInstalled { source })?;
    let mut pipe = child.stderr.take().expect("stderr was piped");
    let reader = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = pipe.read_to_end(&mut s);
        String::from_utf8_lossy(&s).into_owned()
    });
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait()? {
            break status;
        }
        if start.elapsed() >= timeout {
            let _ = child.kill();
            let _ = child.wait();
            let _ = reader.join();
            return Err(OpenscadError::Timeout { scad: scad.to_path_buf(), seconds: timeout.as_secs_f64() });
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let stderr = reader.join().unwrap_or_default();
    Ok(RunOutput { code: status.code(), stderr })
}

/// The stderr lines that make a run a failure (ERROR, WARNING or DEPRECATED anywhere in the
/// line; the embedded engine fails on the same three).
pub fn diagnostic_lines(stderr: &str) -> Vec<String> {
    stderr
        .lines()
        .filter(|l| l.contains("ERROR") || l.contains("WARNING") || l.contains("DEPRECATED"))
        .map(|l| l.trim_end().to_string())
        .collect()
}

fn check_run(scad: &Path, r: &RunOutput, extra: &str) -> Result<(), OpenscadError> {
    let mut lines = diagnostic_lines(&r.stderr);
    for l in diagnostic_lines(extra) {
        if !lines.contains(&l) {
            lines.push(l);
        }
    }
    if r.code != Some(0) || !lines.is_empty() {
        if lines.is_empty() {
            let all: Vec<&str> = r.stderr.lines().collect();
            lines = all[all.len().saturating_sub(8)..].iter().map(|s| s.to_string()).collect();
        }
        return Err(OpenscadError::Failed { scad: scad.to_path_buf(), code: r.code, lines });
    }
    Ok(())
}

/// Renders `scad` with the OpenSCAD binary into `out` (format from its extension: .stl, .off,
/// .3mf, ...), with `-D name=value` definitions, within `timeout`; loads the result and checks
/// it is printable. Any ERROR/WARNING line is a failure even when OpenSCAD exits 0.
pub fn render_with_openscad(
    scad: &Path,
    out: &Path,
    defines: &[(String, String)],
    timeout: Duration,
) -> Result<Mesh, OpenscadError> {
    let started = SystemTime::now() - Duration::from_secs(1);
    let r = run(scad, out, defines, timeout)?;
    check_run(scad, &r, "")?;
    let fresh = std::fs::metadata(out).and_then(|m| m.modified()).map(|t| t >= started).unwrap_or(false);
    if !fresh {
        return Err(OpenscadError::NoOutput { out: out.to_path_buf() });
    }
    let mesh = load(out)?;
    let report = inspect(&mesh);
    if let Some(problems) = report.problems() {
        return Err(OpenscadError::NotPrintable { out: out.to_path_buf(), problems });
    }
    Ok(mesh)
}

/// The installed OpenSCAD's version (e.g. `"2021.01"`), or `None` when it cannot be run.
pub fn openscad_version() -> Option<String> {
    let o = Command::new(OPENSCAD).arg("--version").stdin(Stdio::null()).output().ok()?;
    let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    text.lines()
        .find_map(|l| l.trim().strip_prefix("OpenSCAD version ").map(|v| v.trim().to_string()))
}

/// What an echo run printed: the `ECHO:` lines and the ERROR/WARNING lines.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EchoOutput {
    /// `ECHO: ...` lines in order, without the `ECHO: ` prefix.
    pub echo: Vec<String>,
    /// ERROR/WARNING lines.
    pub diagnostics: Vec<String>,
}

/// Time limit of the echo helpers.
const ECHO_TIMEOUT: Duration = Duration::from_secs(60);

/// Evaluates `scad` (with `-D` definitions) into a `.echo` file and returns what it printed,
/// warnings included; fails only when OpenSCAD cannot run, times out or exits non-zero.
pub fn echo_output(scad: &Path, defines: &[(String, String)]) -> Result<EchoOutput, OpenscadError> {
    let dir = tempfile::tempdir()?;
    let out = dir.path().join("out.echo");
    let r = run(scad, &out, defines, ECHO_TIMEOUT)?;
    let text = std::fs::read_to_string(&out).unwrap_or_default();
    if r.code != Some(0) {
        check_run(scad, &r, &text)?;
    }
    let echo = echo_records(&text);
    let mut diagnostics = diagnostic_lines(&text);
    for l in diagnostic_lines(&r.stderr) {
        if !diagnostics.contains(&l) {
            diagnostics.push(l);
        }
    }
    Ok(EchoOutput { echo, diagnostics })
}

/// The `ECHO:` records of an `.echo` file without the prefix; a string with a newline spans
/// several lines of the file, which are joined back (with `\n`) into one record.
fn echo_records(text: &str) -> Vec<String> {
    let mut echo: Vec<String> = Vec::new();
    let mut open = false;
    for l in text.lines() {
        if let Some(rest) = l.strip_prefix("ECHO: ") {
            echo.push(rest.to_string());
            open = true;
        } else if l.starts_with("WARNING") || l.starts_with("ERROR") || l.starts_with("DEPRECATED") || l.starts_with("TRACE") {
            open = false;
        } else if let (true, Some(last)) = (open, echo.last_mut()) {
            last.push('\n');
            last.push_str(l);
        }
    }
    echo
}

/// The `ECHO:` lines (without the prefix) of evaluating `scad`; any ERROR or WARNING makes it
/// a failure (use [`echo_output`] to see warnings instead).
pub fn echo_lines(scad: &Path, defines: &[(String, String)]) -> Result<Vec<String>, OpenscadError> {
    let e = echo_output(scad, defines)?;
    if !e.diagnostics.is_empty() {
        return Err(OpenscadError::Failed { scad: scad.to_path_buf(), code: Some(0), lines: e.diagnostics });
    }
    Ok(e.echo)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn warning_and_error_lines_are_picked_out_of_stderr() {
        let s = "Geometries in cache: 1\nWARNING: Ignoring unknown variable 'y'\nECHO: 3\nERROR: Parser error\n";
        assert_eq!(diagnostic_lines(s), vec!["WARNING: Ignoring unknown variable 'y'", "ERROR: Parser error"]);
    }

    #[test]
    fn echo_records_rejoin_strings_with_newlines() {
        let text = "ECHO: 1\nECHO: \"a\nb\"\nWARNING: x\nECHO: 2\n";
        assert_eq!(echo_records(text), vec!["1", "\"a\nb\"", "2"]);
    }

    #[test]
    fn malformed_defines_are_rejected_before_running() {
        let bad = [("1x".to_string(), "3".to_string())];
        let err = render_with_openscad(Path::new("x.scad"), Path::new("x.stl"), &bad, Duration::from_secs(1)).unwrap_err();
        assert!(matches!(err, OpenscadError::InvalidDefine { .. }), "{err}");
        let bad = [("x".to_string(), "3;\ncube(9)".to_string())];
        assert!(matches!(check_defines(&bad), Err(OpenscadError::InvalidDefine { .. })));
        assert!(check_defines(&[("$fn".into(), "12".into()), ("w_d".into(), "[1, 2]".into())]).is_ok());
    }
}
