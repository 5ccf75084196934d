//! Errors of the embedded OpenSCAD language, each naming file, line and column.

use std::fmt;
use std::path::PathBuf;
use std::sync::Arc;

/// A position in a source file (1-based line and column).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Loc {
    /// The file as it was named to the evaluator (or by `use`/`include`).
    pub file: Arc<PathBuf>,
    /// 1-based line.
    pub line: u32,
    /// 1-based column.
    pub col: u32,
}

impl fmt::Display for Loc {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "in file \"{}\", line {}, column {}", self.file.display(), self.line, self.col)
    }
}

/// Why a .scad file could not be parsed or evaluated.
#[derive(Debug, thiserror::Error)]
pub enum ScadError {
    /// The source is not valid OpenSCAD syntax.
    #[error("Parser error {loc}: {message}")]
    Parse {
        /// Where the parser stopped.
        loc: Loc,
        /// What it expected or found.
        message: String,
    },
    /// The file uses an OpenSCAD feature the embedded evaluator does not implement.
    #[error("Unsupported feature '{feature}' {loc}: the embedded evaluator cannot do this; remove it or render with the OpenSCAD binary")]
    Unsupported {
        /// The module or function name.
        feature: String,
        /// Where it is used.
        loc: Loc,
    },
    /// An `assert` failed.
    #[error("Assertion '{condition}' failed{} {loc}", message.as_ref().map(|m| format!(": {m}")).unwrap_or_default())]
    Assertion {
        /// The condition as written in the source.
        condition: String,
        /// The optional message argument, printed as `echo` would (strings quoted).
        message: Option<String>,
        /// Where the assert is.
        loc: Loc,
    },
    /// Evaluation failed (recursion too deep, bad import, ...).
    #[error("Evaluation error {loc}: {message}")]
    Eval {
        /// Where it happened.
        loc: Loc,
        /// What went wrong and how to fix it.
        message: String,
    },
    /// Evaluation hit one of the limits of [`super::limits`] (recursion, loop, list, geometry
    /// or nesting size): the file would hang, exhaust memory or overflow the stack.
    #[error("Limit exceeded {loc}: {message}")]
    Limit {
        /// Where it happened.
        loc: Loc,
        /// Which limit, its value, and how to stay within it.
        message: String,
    },
    /// A file (the main file, a `use`d or `include`d one) could not be read.
    #[error("cannot read \"{}\": {os_error}{}", path.display(), from.as_ref().map(|l| format!(" (referenced {l})")).unwrap_or_default())]
    Io {
        /// The file.
        path: PathBuf,
        /// Where it was referenced (`None` for the main file).
        from: Option<Loc>,
        /// The OS error (shown in the message, so not a `source`).
        os_error: std::io::Error,
    },
    /// A `-D name=value` override is malformed.
    #[error("bad define '{name}={value}': {message}; write it as an OpenSCAD assignment, e.g. -D 'width=12'")]
    Define {
        /// The variable name.
        name: String,
        /// The value text.
        value: String,
        /// What is wrong.
        message: String,
    },
}
