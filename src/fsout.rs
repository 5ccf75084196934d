//! Safe output: every file is written to a temporary sibling and renamed into place, an
//! existing user file is never replaced without `force`, and an output *folder* is owned.
//!
//! Output folders ([`OutputClaim`]):
//! - claimed atomically at the start of a run: the folder is created (`mkdir`, which fails when
//!   anything is already there) and holds a marker file ([`MARKER`], with the report schema)
//!   saying a run is writing it, so a concurrent run or a folder created meanwhile is refused,
//!   never overwritten;
//! - `--force` replaces only a folder autoconnect wrote: its marker must be there and list every
//!   file in it (a folder holding anything else — the job, the user's notes — is refused, naming
//!   the file), and never the job's folder, the working directory or an ancestor of either;
//! - everything is staged in a hidden sibling (`.autoconnect-stage-<pid>-<token>`) and renamed
//!   over the claimed (empty) folder at the end; on an error, a panic, SIGINT, SIGTERM or SIGHUP
//!   the staging folder is removed and the claim rolled back (a replaced folder is put back);
//!   a staging folder left by a killed run (its process gone) is removed by the next run beside
//!   it, which says so.

use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The marker file autoconnect writes into every output folder it owns.
pub const MARKER: &str = ".autoconnect-output.json";
const STAGE_PREFIX: &str = ".autoconnect-stage-";
const OLD_PREFIX: &str = ".autoconnect-old-";

/// Why an output could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The target exists and `--force` was not given.
    #[error("{0}: already exists; pass --force to overwrite it")]
    Exists(String),
    /// An I/O error while writing.
    #[error("{path}: cannot write: {os_error}")]
    Io {
        /// The file.
        path: String,
        /// The OS error (shown in the message, so not a `source`).
        os_error: std::io::Error,
    },
    /// `--force` was given but the folder is not one autoconnect wrote.
    #[error("{path}: not replaced although --force was given: {why}; choose another --out or move it away yourself")]
    NotOurs {
        /// The folder.
        path: String,
        /// What makes it someone else's.
        why: String,
    },
    /// The target is (or contains) the job's folder or the working directory.
    #[error("{path}: refusing to use it as the output folder: it is {what}; choose a new folder for --out")]
    Protected {
        /// The folder.
        path: String,
        /// What it holds.
        what: String,
    },
    /// Another autoconnect run is writing the folder.
    #[error("{path}: another autoconnect run (process {pid}) is writing this folder; wait for it or choose another --out")]
    Busy {
        /// The folder.
        path: String,
        /// Its process id.
        pid: u32,
    },
    /// Something else wrote into the claimed folder during the run.
    #[error("{path}: the output folder changed during the run ({why}); nothing was replaced, the new output was discarded")]
    Changed {
        /// The folder.
        path: String,
        /// What changed.
        why: String,
    },
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> OutputError + '_ {
    move |os_error| OutputError::Io { path: path.display().to_string(), os_error }
}

/// Writes `bytes` to `path` through a temporary file in the same folder, then renames it.
/// Without `force` an existing file is kept, even one created while this was writing.
pub fn write_atomic(path: &Path, bytes: &[u8], force: bool) -> Result<(), OutputError> {
    let shown = path.display().to_string();
    if path.exists() && !force {
        return Err(OutputError::Exists(shown));
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let io = |os_error| OutputError::Io { path: shown.clone(), os_error };
    std::fs::create_dir_all(dir).map_err(io)?;
    let mut tmp = temporary_file_in(dir).map_err(io)?;
    tmp.write_all(bytes).map_err(io)?;
    tmp.as_file().sync_all().map_err(io)?;
    if force {
        tmp.persist(path).map_err(|e| io(e.error))?;
    } else {
        tmp.persist_noclobber(path).map_err(|e| match e.error.kind() {
            std::io::ErrorKind::AlreadyExists => OutputError::Exists(shown.clone()),
            _ => io(e.error),
        })?;
    }
    Ok(())
}

/// A temporary file in `dir` whose mode, once renamed into place, is that of any file the user
/// creates there: read-write for everyone the umask allows (`tempfile`'s default, owner-only
/// 0600, would leave every output unreadable to a web server or another account).
fn temporary_file_in(dir: &Path) -> std::io::Result<tempfile::NamedTempFile> {
    let mut b = tempfile::Builder::new();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        b.permissions(std::fs::Permissions::from_mode(0o666));
    }
    b.tempfile_in(dir)
}

/// Writes text atomically (see [`write_atomic`]).
pub fn write_text(path: &Path, text: &str, force: bool) -> Result<(), OutputError> {
    write_atomic(path, text.as_bytes(), force)
}

/// Reads a whole regular file of at most `max_bytes`. A FIFO, socket, device or folder is
/// refused without blocking (it is opened non-blocking and checked before any read), and so is
/// a file larger than the limit.
pub fn read_regular_file(path: &Path, max_bytes: u64) -> Result<Vec<u8>, ReadError> {
    use std::io::Read;
    let mut opts = std::fs::OpenOptions::new();
    opts.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        opts.custom_flags(libc::O_NONBLOCK);
    }
    let file = opts.open(path).map_err(ReadError::Io)?;
    let meta = file.metadata().map_err(ReadError::Io)?;
    if !meta.is_file() {
        return Err(ReadError::NotRegular(file_kind(&meta)));
    }
    if meta.len() > max_bytes {
        return Err(ReadError::TooLarge { size: meta.len(), max: max_bytes });
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(max_bytes + 1).read_to_end(&mut bytes).map_err(ReadError::Io)?;
    if bytes.len() as u64 > max_bytes {
        return Err(ReadError::TooLarge { size: bytes.len() as u64, max: max_bytes });
    }
    Ok(bytes)
}

fn file_kind(meta: &std::fs::Metadata) -> &'static str {
    if meta.is_dir() {
        return "a folder";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        let t = meta.file_type();
        if t.is_fifo() {
            return "a named pipe (FIFO)";
        }
        if t.is_socket() {
            return "a socket";
        }
        if t.is_block_device() || t.is_char_device() {
            return "a device";
        }
    }
    "not a regular file"
}

/// Why [`read_regular_file`] refused a file (the caller names the file).
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// Opening or reading failed.
    #[error("{0}")]
    Io(std::io::Error),
    /// Not a regular file.
    #[error("it is {0}, not a regular file")]
    NotRegular(&'static str),
    /// Larger than allowed.
    #[error("it is {size} bytes, more than the {max}-byte limit for this kind of file")]
    TooLarge {
        /// Its size in bytes.
        size: u64,
        /// The limit.
        max: u64,
    },
}

// ---------------------------------------------------------------------- output folders

/// The marker file's contents.
#[derive(Debug, Serialize, Deserialize)]
struct Marker {
    /// The report schema of the output (`autoconnect-report/1`).
    schema: String,
    /// `writing` while a run owns the folder, `complete` once it is in place.
    state: String,
    /// The process that wrote it.
    pid: u32,
    /// The claim's unique token.
    token: String,
    /// Every file in the folder (relative, `/`-separated), the marker excepted.
    #[serde(default)]
    files: Vec<String>,
}

fn read_marker(dir: &Path) -> Option<Marker> {
    let bytes = read_regular_file(&dir.join(MARKER), 64 << 20).ok()?;
    let m: Marker = serde_json::from_slice(&bytes).ok()?;
    m.schema.starts_with("autoconnect-report/").then_some(m)
}

fn write_marker(dir: &Path, m: &Marker) -> Result<(), OutputError> {
    let text = serde_json::to_string_pretty(m).expect("marker serialises") + "\n";
    write_atomic(&dir.join(MARKER), text.as_bytes(), true)
}

/// True while process `pid` exists (on systems without `/proc`, always assumed alive).
fn process_alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    let proc_root = Path::new("/proc");
    if !proc_root.join("self").exists() {
        return true;
    }
    proc_root.join(pid.to_string()).exists()
}

/// Every file under `dir` (relative, `/`-separated, sorted), folders implied; symbolic links
/// count as files and are not followed.
fn list_files(dir: &Path) -> std::io::Result<Vec<String>> {
    let mut out = Vec::new();
    let mut todo = vec![PathBuf::new()];
    while let Some(rel) = todo.pop() {
        for entry in std::fs::read_dir(dir.join(&rel))? {
            let entry = entry?;
            let r = rel.join(entry.file_name());
            if entry.file_type()?.is_dir() {
                todo.push(r);
            } else {
                out.push(r.to_string_lossy().replace('\\', "/"));
            }
        }
    }
    out.sort();
    Ok(out)
}

/// `path` made absolute with `.` and `..` resolved through the existing part of it.
fn resolved(path: &Path) -> std::io::Result<PathBuf> {
    let path = if path.as_os_str().is_empty() { Path::new(".") } else { path };
    if let Ok(p) = std::fs::canonicalize(path) {
        return Ok(p);
    }
    let abs = std::path::absolute(path)?;
    let name = abs.file_name().map(|n| n.to_os_string());
    match (abs.parent(), name) {
        (Some(parent), Some(name)) => Ok(resolved(parent)?.join(name)),
        _ => Ok(abs),
    }
}

fn unique_token() -> String {
    use std::sync::atomic::{AtomicU64, Ordering};
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos() as u64).unwrap_or(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    format!("{:x}", nanos ^ (n.wrapping_mul(0x9E37_79B9_7F4A_7C15)) ^ ((std::process::id() as u64) << 40))
}

/// The folders of one claim, shared with the signal handler so it can roll back.
#[derive(Clone, Debug)]
struct ClaimDirs {
    target: PathBuf,
    staging: PathBuf,
    old: Option<PathBuf>,
    token: String,
}

static LIVE_CLAIMS: Mutex<Vec<ClaimDirs>> = Mutex::new(Vec::new());

impl ClaimDirs {
    /// Removes the staging folder and gives the target back as it was before the claim. Never
    /// removes a file it did not write: a target someone else wrote into is left alone.
    fn roll_back(&self) {
        remove_tree(&self.staging);
        let ours = read_marker(&self.target).is_some_and(|m| m.token == self.token && m.state == "writing");
        if ours && list_files(&self.target).map(|f| f == [MARKER]).unwrap_or(false) {
            let _ = std::fs::remove_file(self.target.join(MARKER));
            let _ = std::fs::remove_dir(&self.target);
        }
        if let Some(old) = &self.old {
            if !self.target.exists() {
                let _ = std::fs::rename(old, &self.target);
            }
        }
    }
}

/// Removes a folder we own, retrying while a writer still adds files to it.
fn remove_tree(dir: &Path) {
    for _ in 0..5 {
        match std::fs::remove_dir_all(dir) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => std::thread::sleep(std::time::Duration::from_millis(20)),
            _ => return,
        }
    }
}

/// Installs (once) the SIGINT/SIGTERM/SIGHUP handler that rolls back every live claim and
/// exits with 128 + the signal number, as a shell reports a killed process.
fn install_signal_cleanup() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        #[cfg(unix)]
        {
            use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
            if let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) {
                let _ = std::thread::Builder::new().name("output-cleanup".into()).spawn(move || {
                    if let Some(sig) = signals.forever().next() {
                        let claims = LIVE_CLAIMS.lock().map(|c| c.clone()).unwrap_or_default();
                        for c in &claims {
                            c.roll_back();
                        }
                        eprintln!("interrupted (signal {sig}): the unfinished output was removed");
                        std::process::exit(128 + sig);
                    }
                });
            }
        }
    });
}

/// An output folder owned by this run: claimed at the start ([`OutputClaim::claim`]), filled
/// in [`OutputClaim::staging`], put in place by [`OutputClaim::commit`]. Dropped without a
/// commit (an error or a panic) it removes the staging folder and rolls the claim back.
#[derive(Debug)]
pub struct OutputClaim {
    dirs: ClaimDirs,
    notes: Vec<String>,
    committed: bool,
}

impl OutputClaim {
    /// Claims `target` for a new output. Refused when it exists (unless `force` and it is a
    /// folder autoconnect wrote, holding nothing else, that no running process is writing), when
    /// it is or contains the working directory or one of `protected` (the job's folder), or when
    /// it is created by someone else meanwhile.
    pub fn claim(target: &Path, force: bool, protected: &[PathBuf]) -> Result<OutputClaim, OutputError> {
        let shown = target.display().to_string();
        let abs = resolved(target).map_err(io_err(target))?;
        let (Some(parent), Some(_)) = (abs.parent().map(Path::to_path_buf), abs.file_name()) else {
            return Err(OutputError::Protected { path: shown, what: "the root of the file system".into() });
        };
        let mut guarded: Vec<(PathBuf, String)> = Vec::new();
        if let Ok(cwd) = std::env::current_dir() {
            guarded.push((resolved(&cwd).unwrap_or(cwd), "the working directory".into()));
        }
        for p in protected {
            if let Ok(r) = resolved(p) {
                guarded.push((r, format!("the job's folder ({})", p.display())));
            }
        }
        for (p, what) in &guarded {
            if p.starts_with(&abs) {
                let what = if p == &abs { what.clone() } else { format!("an ancestor of {what}") };
                return Err(OutputError::Protected { path: shown, what });
            }
        }
        std::fs::create_dir_all(&parent).map_err(io_err(&parent))?;
        let notes = clean_stale(&parent);
        let token = unique_token();
        let marker = Marker {
            schema: crate::report::SCHEMA.into(),
            state: "writing".into(),
            pid: std::process::id(),
            token: token.clone(),
            files: Vec::new(),
        };
        let mut old = None;
        match std::fs::create_dir(&abs) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                if !force {
                    return Err(OutputError::Exists(shown));
                }
                check_replaceable(&abs, &shown)?;
                let aside = parent.join(format!("{OLD_PREFIX}{}-{token}", std::process::id()));
                std::fs::rename(&abs, &aside).map_err(io_err(&abs))?;
                if let Err(e) = std::fs::create_dir(&abs) {
                    if e.kind() == std::io::ErrorKind::AlreadyExists {
                        return Err(OutputError::Changed {
                            path: shown,
                            why: format!("it was created again while the old one was moved aside; the old output is kept at {}", aside.display()),
                        });
                    }
                    let _ = std::fs::rename(&aside, &abs);
                    return Err(io_err(&abs)(e));
                }
                old = Some(aside);
            }
            Err(e) => return Err(io_err(&abs)(e)),
        }
        let staging = parent.join(format!("{STAGE_PREFIX}{}-{token}", std::process::id()));
        let dirs = ClaimDirs { target: abs.clone(), staging: staging.clone(), old, token };
        // From here on a failure rolls back through Drop.
        let claim = OutputClaim { dirs: dirs.clone(), notes, committed: false };
        write_marker(&abs, &marker)?;
        std::fs::create_dir(&staging).map_err(io_err(&staging))?;
        if let Ok(mut live) = LIVE_CLAIMS.lock() {
            live.push(dirs);
        }
        install_signal_cleanup();
        Ok(claim)
    }

    /// The hidden sibling folder to write the whole output into.
    pub fn staging(&self) -> &Path {
        &self.dirs.staging
    }

    /// The claimed output folder (absolute).
    pub fn target(&self) -> &Path {
        &self.dirs.target
    }

    /// What the claim did that the user should know (stale folders of killed runs removed or
    /// named), one line each.
    pub fn notes(&self) -> &[String] {
        &self.notes
    }

    /// Puts the staged output in place: writes the marker listing every file, checks that the
    /// claimed folder still holds only this run's marker, renames the staging folder over it and
    /// removes the folder it replaced (with `--force`).
    pub fn commit(mut self) -> Result<PathBuf, OutputError> {
        let d = self.dirs.clone();
        let files = list_files(&d.staging).map_err(io_err(&d.staging))?;
        let marker = Marker {
            schema: crate::report::SCHEMA.into(),
            state: "complete".into(),
            pid: std::process::id(),
            token: d.token.clone(),
            files: files.into_iter().filter(|f| f != MARKER).collect(),
        };
        write_marker(&d.staging, &marker)?;
        let shown = d.target.display().to_string();
        let ours = read_marker(&d.target).is_some_and(|m| m.token == d.token);
        let now = list_files(&d.target).unwrap_or_default();
        if !ours || now != [MARKER] {
            let extra: Vec<&String> = now.iter().filter(|f| f.as_str() != MARKER).take(3).collect();
            let why = if !ours { "its claim marker was replaced".to_string() } else { format!("it now holds {extra:?}") };
            return Err(OutputError::Changed { path: shown, why });
        }
        std::fs::remove_file(d.target.join(MARKER)).map_err(io_err(&d.target))?;
        // rename(2) replaces an empty folder atomically; elsewhere remove it first.
        if std::fs::rename(&d.staging, &d.target).is_err() {
            std::fs::remove_dir(&d.target).map_err(io_err(&d.target))?;
            std::fs::rename(&d.staging, &d.target).map_err(io_err(&d.target))?;
        }
        self.committed = true;
        self.unregister();
        if let Some(old) = &d.old {
            remove_tree(old);
        }
        Ok(d.target)
    }

    fn unregister(&self) {
        if let Ok(mut live) = LIVE_CLAIMS.lock() {
            live.retain(|c| c.token != self.dirs.token);
        }
    }
}

impl Drop for OutputClaim {
    fn drop(&mut self) {
        if !self.committed {
            self.dirs.roll_back();
            self.unregister();
        }
    }
}

/// With `--force`: the folder must carry our marker, list every file it holds, and not be
/// written by a live run.
fn check_replaceable(dir: &Path, shown: &str) -> Result<(), OutputError> {
    let not_ours = |why: String| OutputError::NotOurs { path: shown.to_string(), why };
    let meta = std::fs::symlink_metadata(dir).map_err(io_err(dir))?;
    if !meta.is_dir() {
        return Err(not_ours("it is not a folder".into()));
    }
    let Some(marker) = read_marker(dir) else {
        return Err(not_ours(format!("it has no {MARKER}, so autoconnect did not write it")));
    };
    if marker.state == "writing" && process_alive(marker.pid) {
        return Err(OutputError::Busy { path: shown.to_string(), pid: marker.pid });
    }
    let files = list_files(dir).map_err(io_err(dir))?;
    let foreign: Vec<&String> = files.iter().filter(|f| f.as_str() != MARKER && !marker.files.contains(f)).collect();
    if let Some(first) = foreign.first() {
        let more = if foreign.len() > 1 { format!(" and {} more", foreign.len() - 1) } else { String::new() };
        return Err(not_ours(format!("it holds '{first}'{more}, which autoconnect did not write")));
    }
    Ok(())
}

/// Removes staging folders of runs that no longer exist beside `parent`'s outputs, and names
/// folders moved aside by a killed `--force` run (they may be a user's previous output).
fn clean_stale(parent: &Path) -> Vec<String> {
    let mut notes = Vec::new();
    let Ok(entries) = std::fs::read_dir(parent) else { return notes };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let (prefix, stage) = if name.starts_with(STAGE_PREFIX) {
            (STAGE_PREFIX, true)
        } else if name.starts_with(OLD_PREFIX) {
            (OLD_PREFIX, false)
        } else {
            continue;
        };
        let pid = name[prefix.len()..].split('-').next().and_then(|p| p.parse::<u32>().ok());
        let Some(pid) = pid else { continue };
        if process_alive(pid) {
            continue;
        }
        let path = entry.path();
        if stage {
            remove_tree(&path);
            notes.push(format!("removed {}, the unfinished output of a run that was killed (process {pid})", path.display()));
        } else {
            notes.push(format!(
                "{} holds an output a killed run (process {pid}) was replacing; move it back or delete it",
                path.display()
            ));
        }
    }
    notes
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_existing_file_is_kept_without_force() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("a.txt");
        write_text(&p, "one", false).unwrap();
        assert!(matches!(write_text(&p, "two", false), Err(OutputError::Exists(_))));
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "one");
        write_text(&p, "two", true).unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "two");
    }

    /// Outputs get the mode of a file the user creates in the same folder (the umask's), not
    /// the temporary file's owner-only 0600.
    #[cfg(unix)]
    #[test]
    fn a_written_file_has_the_mode_of_a_file_created_normally() {
        use std::os::unix::fs::PermissionsExt;
        let d = tempfile::tempdir().unwrap();
        let normal = d.path().join("normal.txt");
        std::fs::write(&normal, "x").unwrap();
        let ours = d.path().join("ours.txt");
        write_text(&ours, "x", false).unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&ours), mode(&normal));
    }

    /// A finished output at `dir/out` whose report says `text`; returns the folder.
    fn committed_output(dir: &Path, text: &str) -> PathBuf {
        let out = dir.join("out");
        let c = OutputClaim::claim(&out, false, &[]).unwrap();
        stage_one(&c, text);
        c.commit().unwrap();
        out
    }

    fn stage_one(claim: &OutputClaim, text: &str) {
        std::fs::create_dir_all(claim.staging().join("c01")).unwrap();
        std::fs::write(claim.staging().join("report.json"), text).unwrap();
        std::fs::write(claim.staging().join("c01/assembly.scad"), "cube(1);").unwrap();
    }

    #[test]
    fn a_claim_creates_the_folder_and_a_commit_fills_it() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("out");
        let claim = OutputClaim::claim(&out, false, &[]).unwrap();
        assert!(out.join(MARKER).exists(), "the folder is claimed at once");
        stage_one(&claim, "1");
        claim.commit().unwrap();
        assert_eq!(std::fs::read_to_string(out.join("report.json")).unwrap(), "1");
        let m = read_marker(&out).unwrap();
        assert_eq!(m.state, "complete");
        assert_eq!(m.files, vec!["c01/assembly.scad".to_string(), "report.json".to_string()]);
        let names: Vec<_> = std::fs::read_dir(d.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names.len(), 1, "no staging folder left: {names:?}");
    }

    #[test]
    fn a_dropped_claim_leaves_nothing_behind() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("out");
        let claim = OutputClaim::claim(&out, false, &[]).unwrap();
        stage_one(&claim, "1");
        drop(claim);
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 0);
    }

    /// Input that broke it: two concurrent runs into one --out both exited 0; a folder created
    /// at --out during a run was renamed away and deleted.
    #[test]
    fn a_second_claim_on_the_same_folder_is_refused_even_with_force() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("out");
        let first = OutputClaim::claim(&out, false, &[]).unwrap();
        assert!(matches!(OutputClaim::claim(&out, false, &[]), Err(OutputError::Exists(_))));
        assert!(matches!(OutputClaim::claim(&out, true, &[]), Err(OutputError::Busy { .. })));
        stage_one(&first, "first");
        first.commit().unwrap();
        assert_eq!(std::fs::read_to_string(out.join("report.json")).unwrap(), "first");
    }

    #[test]
    fn a_folder_someone_writes_into_during_the_run_is_not_replaced() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("out");
        let claim = OutputClaim::claim(&out, false, &[]).unwrap();
        std::fs::write(out.join("mine.txt"), "user data").unwrap();
        stage_one(&claim, "1");
        assert!(matches!(claim.commit(), Err(OutputError::Changed { .. })));
        assert_eq!(std::fs::read_to_string(out.join("mine.txt")).unwrap(), "user data");
        assert!(!out.join("report.json").exists());
    }

    /// Input that broke it: `connect jd/job.toml --out jd --force` deleted job.toml and notes.txt.
    #[test]
    fn force_replaces_only_folders_autoconnect_wrote() {
        let d = tempfile::tempdir().unwrap();
        let out = committed_output(d.path(), "old");
        // Ours: replaced with --force.
        let c = OutputClaim::claim(&out, true, &[]).unwrap();
        assert_eq!(std::fs::read_to_string(out.join("report.json")).err().map(|e| e.kind()), Some(std::io::ErrorKind::NotFound));
        stage_one(&c, "new");
        c.commit().unwrap();
        assert_eq!(std::fs::read_to_string(out.join("report.json")).unwrap(), "new");
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1, "the replaced folder is gone");
        // A user's file inside: refused, nothing touched.
        std::fs::write(out.join("c01/notes.txt"), "keep me").unwrap();
        let e = OutputClaim::claim(&out, true, &[]).unwrap_err();
        assert!(e.to_string().contains("c01/notes.txt"), "{e}");
        assert_eq!(std::fs::read_to_string(out.join("c01/notes.txt")).unwrap(), "keep me");
        // A folder without our marker: refused.
        let theirs = d.path().join("theirs");
        std::fs::create_dir(&theirs).unwrap();
        let e = OutputClaim::claim(&theirs, true, &[]).unwrap_err();
        assert!(matches!(e, OutputError::NotOurs { .. }) && e.to_string().contains(MARKER), "{e}");
    }

    #[test]
    fn a_failed_forced_run_puts_the_old_output_back() {
        let d = tempfile::tempdir().unwrap();
        let out = committed_output(d.path(), "old");
        let c = OutputClaim::claim(&out, true, &[]).unwrap();
        stage_one(&c, "new");
        drop(c);
        assert_eq!(std::fs::read_to_string(out.join("report.json")).unwrap(), "old");
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);
    }

    #[test]
    fn the_job_folder_the_working_directory_and_their_ancestors_are_protected() {
        let d = tempfile::tempdir().unwrap();
        let job_dir = d.path().join("jobs/jd");
        std::fs::create_dir_all(&job_dir).unwrap();
        for target in [job_dir.clone(), d.path().join("jobs"), job_dir.join("..")] {
            let e = OutputClaim::claim(&target, true, std::slice::from_ref(&job_dir)).unwrap_err();
            assert!(matches!(e, OutputError::Protected { .. }), "{}: {e}", target.display());
        }
        let e = OutputClaim::claim(Path::new("."), true, &[]).unwrap_err();
        assert!(e.to_string().contains("working directory"), "{e}");
        // Inside the job folder is fine.
        let c = OutputClaim::claim(&job_dir.join("out"), false, std::slice::from_ref(&job_dir)).unwrap();
        drop(c);
    }

    #[test]
    fn a_stale_staging_folder_of_a_dead_process_is_removed_and_named() {
        let d = tempfile::tempdir().unwrap();
        // Process ids are below 2^22 on Linux: this one cannot be running.
        let stale = d.path().join(format!("{STAGE_PREFIX}4294967-abc"));
        std::fs::create_dir_all(stale.join("c01")).unwrap();
        let c = OutputClaim::claim(&d.path().join("out"), false, &[]).unwrap();
        assert!(!stale.exists());
        assert!(c.notes().iter().any(|n| n.contains("killed")), "{:?}", c.notes());
    }

    #[test]
    fn a_fifo_is_refused_without_blocking() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("pipe.stl");
        let ok = std::process::Command::new("mkfifo").arg(&p).status().map(|s| s.success()).unwrap_or(false);
        if !ok {
            return;
        }
        let e = read_regular_file(&p, 1 << 20).unwrap_err();
        assert!(e.to_string().contains("FIFO"), "{e}");
        assert!(read_regular_file(d.path(), 1 << 20).unwrap_err().to_string().contains("folder"));
    }
}
