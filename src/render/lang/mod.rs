//! The embedded OpenSCAD language: lexer, parser and evaluator producing a [`Csg`] tree.
//!
//! Pipeline: [`lexer`] (tokens with line/column) -> [`parser`] (recursive descent, OpenSCAD's
//! precedence) -> [`ast`] -> [`eval`] (scopes in [`scope`], values in [`value`], built-in
//! functions in [`builtins`], built-in modules in [`modules`]) -> [`Csg`].
//! Semantics follow OpenSCAD 2021.01; `echo` output and warnings are collected in
//! [`Evaluation`] so callers can compare them with OpenSCAD's or treat warnings as failures.
//! Integration tests: scad_language.

pub mod ast;
pub mod builtins;
pub mod error;
pub mod eval;
pub mod lexer;
pub mod limits;
pub mod modules;
pub mod parser;
pub mod rng;
pub mod scope;
pub mod value;

pub use error::{Loc, ScadError};
pub use value::Value;

use crate::render::csg::Csg;
use eval::Evaluator;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Stack for the evaluation thread: deep (but bounded) recursion in user functions must not
/// overflow the caller's (possibly small) thread stack.
const EVAL_STACK_BYTES: usize = 512 << 20;

/// The result of evaluating a file.
#[derive(Debug)]
pub struct Evaluation {
    /// The geometry tree.
    pub csg: Csg,
    /// `ECHO: ...` lines, formatted exactly as OpenSCAD prints them.
    pub echoes: Vec<String>,
    /// `WARNING: ...` and `DEPRECATED: ...` lines (unknown variables, functions, modules, ...).
    pub warnings: Vec<String>,
}

fn on_big_stack<T: Send + 'static>(
    what: &Path,
    f: impl FnOnce() -> Result<T, ScadError> + Send + 'static,
) -> Result<T, ScadError> {
    let loc = Loc { file: Arc::new(what.to_path_buf()), line: 0, col: 0 };
    let guarded = move || {
        limits::StackGuard::declare(limits::EVAL_STACK_BUDGET);
        f()
    };
    let handle = std::thread::Builder::new().name("scad-eval".into()).stack_size(EVAL_STACK_BYTES).spawn(guarded).map_err(|e| {
        ScadError::Eval { loc: loc.clone(), message: format!("cannot start the evaluation thread: {e}") }
    })?;
    handle
        .join()
        .unwrap_or_else(|_| Err(ScadError::Eval { loc, message: "internal error: the evaluator panicked (please report this file)".into() }))
}

fn parse_defines(defines: &[(String, String)]) -> Result<Vec<(String, ast::Expr)>, ScadError> {
    let file = Arc::new(PathBuf::from("<-D>"));
    defines
        .iter()
        .map(|(name, value)| {
            let ok_name = !name.is_empty()
                && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '$')
                && !name.starts_with(|c: char| c.is_ascii_digit());
            if !ok_name {
                return Err(ScadError::Define { name: name.clone(), value: value.clone(), message: "not a variable name".into() });
            }
            let expr = parser::parse_expression(value, &file).map_err(|e| ScadError::Define {
                name: name.clone(),
                value: value.clone(),
                message: e.to_string(),
            })?;
            Ok((name.clone(), expr))
        })
        .collect()
}

/// Reads and evaluates a .scad file; `defines` act like OpenSCAD's `-D name=value` (appended
/// after the file's assignments, so they win, at the position of the file's first assignment).
pub fn evaluate_file(path: &Path, defines: &[(String, String)]) -> Result<Evaluation, ScadError> {
    let io = |os_error| ScadError::Io { path: path.to_path_buf(), from: None, os_error };
    let bytes = crate::fsout::read_regular_file(path, limits::MAX_SOURCE_BYTES as u64).map_err(|e| match e {
        crate::fsout::ReadError::Io(e) => io(e),
        other => io(std::io::Error::other(other.to_string())),
    })?;
    let source = String::from_utf8(bytes).map_err(|_| io(std::io::Error::new(std::io::ErrorKind::InvalidData, "not UTF-8 text")))?;
    evaluate_source(&source, path, defines)
}

/// Evaluates `source` as if it were the file `file_name` (which locates `use`, `include` and
/// `import` paths and names the file in messages).
pub fn evaluate_source(source: &str, file_name: &Path, defines: &[(String, String)]) -> Result<Evaluation, ScadError> {
    let source = source.to_string();
    let file = file_name.to_path_buf();
    let defines = defines.to_vec();
    on_big_stack(file_name, move || {
        let extra = parse_defines(&defines)?;
        let mut ev = Evaluator::new();
        let stmts = ev.parse_source(&source, &file)?;
        let csg = ev.run(&stmts, &extra)?;
        Ok(Evaluation { csg, echoes: ev.echoes, warnings: ev.warnings })
    })
}

/// Evaluates an expression with everything `use`d from `library` in scope (for anchor
/// functions). Any warning (unknown function or variable, ...) is returned as an error.
pub fn eval_expression(library: &Path, expr: &str) -> Result<Value, ScadError> {
    let library = library.to_path_buf();
    let expr = expr.to_string();
    on_big_stack(&library.clone(), move || {
        let file = Arc::new(library.with_file_name("<expression>"));
        let e = parser::parse_expression(&expr, &file)?;
        let mut ev = Evaluator::new();
        let name = library.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let wrapper = ev.parse_source(&format!("use <{name}>\n"), &file)?;
        let env = ev.file_scope(&wrapper, &[])?;
        let v = ev.eval(&e, &env)?;
        if let Some(w) = ev.warnings.first() {
            return Err(ScadError::Eval {
                loc: Loc { file: file.clone(), line: 1, col: 1 },
                message: format!("evaluating '{expr}' with {} in scope: {w}", library.display()),
            });
        }
        Ok(v)
    })
}
