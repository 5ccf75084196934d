//! Safe output: every file is written to a temporary sibling and renamed into place, and an
//! existing user file is never replaced without `force`.

use std::io::Write;
use std::path::Path;

/// Why an output could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The target exists and `--force` was not given.
    #[error("{0}: already exists; pass --force to overwrite it")]
    Exists(String),
    /// An I/O error while writing.
    #[error("{path}: cannot write: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
}

/// Writes `bytes` to `path` through a temporary file in the same folder, then renames it.
pub fn write_atomic(path: &Path, bytes: &[u8], force: bool) -> Result<(), OutputError> {
    let shown = path.display().to_string();
    if path.exists() && !force {
        return Err(OutputError::Exists(shown));
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let io = |source| OutputError::Io { path: shown.clone(), source };
    std::fs::create_dir_all(dir).map_err(io)?;
    let mut tmp = tempfile::NamedTempFile::new_in(dir).map_err(io)?;
    tmp.write_all(bytes).map_err(io)?;
    tmp.as_file().sync_all().map_err(io)?;
    tmp.persist(path).map_err(|e| io(e.error))?;
    Ok(())
}

/// Writes text atomically (see [`write_atomic`]).
pub fn write_text(path: &Path, text: &str, force: bool) -> Result<(), OutputError> {
    write_atomic(path, text.as_bytes(), force)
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
}
