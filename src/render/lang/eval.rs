//! The evaluator: statements to [`Csg`] nodes, expressions to [`Value`]s, with OpenSCAD's
//! scoping (assignments hoisted per scope, last value at the position of the first; lexical
//! variables; dynamic `$` variables; `use` importing only functions and modules; `include`
//! spliced textually).

use super::ast::*;
use super::builtins;
use super::error::{Loc, ScadError};
use super::modules;
use super::parser::parse_file;
use super::rng::Mt19937;
pub use super::scope::Env;
use super::scope::{enclosing_children, lookup_function, lookup_module, lookup_var, ChildrenCtx, Frame};
use super::value::{binary, negate, Closure, Value};
use crate::render::csg::Csg;
use crate::hashing::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::limits::{self, Budget, StackGuard, MAX_CALL_DEPTH as MAX_DEPTH};

/// Evaluated call arguments: `(name, value)` in call order.
pub struct Args {
    /// The arguments.
    pub items: Vec<(Option<String>, Value)>,
}

impl Args {
    /// The argument named `name`, or else the `pos`-th positional one.
    pub fn get(&self, name: &str, pos: Option<usize>) -> Option<&Value> {
        if let Some((_, v)) = self.items.iter().rev().find(|(n, _)| n.as_deref() == Some(name)) {
            return Some(v);
        }
        self.positional().nth(pos?)
    }

    /// Like [`Args::get`] but `undef` counts as absent.
    pub fn defined(&self, name: &str, pos: Option<usize>) -> Option<&Value> {
        self.get(name, pos).filter(|v| !matches!(v, Value::Undef))
    }

    /// The unnamed arguments.
    pub fn positional(&self) -> impl Iterator<Item = &Value> {
        self.items.iter().filter(|(n, _)| n.is_none()).map(|(_, v)| v)
    }
}

/// Evaluation state for one run: output streams, loaded libraries, the root scope.
pub struct Evaluator {
    /// `ECHO: ...` lines in order.
    pub echoes: Vec<String>,
    /// `WARNING: ...` / `DEPRECATED: ...` lines in order.
    pub warnings: Vec<String>,
    libs: HashMap<PathBuf, Env>,
    loading: Vec<PathBuf>,
    root: Env,
    depth: usize,
    /// Generator for `rands` without a seed (seeded, so runs repeat).
    pub rng: Mt19937,
    root_override: Option<Csg>,
    /// Running totals checked against [`limits`].
    budget: Budget,
}

enum Tail {
    Done(Value),
    Again(Args),
}

fn group(mut items: Vec<Csg>) -> Csg {
    items.retain(|c| *c != Csg::Empty);
    match items.len() {
        0 => Csg::Empty,
        1 => items.pop().unwrap_or(Csg::Empty),
        _ => Csg::Union(items),
    }
}

fn is_instantiation(s: &Stmt) -> bool {
    matches!(s.kind, StmtKind::Instantiate { .. } | StmtKind::If { .. } | StmtKind::Block(_))
}

fn needs_frame(stmts: &[Stmt]) -> bool {
    stmts.iter().any(|s| matches!(s.kind, StmtKind::Assign(..) | StmtKind::Function(_) | StmtKind::Module(_)))
}

impl Default for Evaluator {
    fn default() -> Self {
        Self::new()
    }
}

impl Evaluator {
    /// A fresh evaluator with OpenSCAD's built-in variables (`$fn = 0`, `$fa = 12`, `$fs = 2`,
    /// `$preview = false`, `$t = 0`, `PI`).
    pub fn new() -> Evaluator {
        let root = Frame::new(None, None);
        root.set("$fn", Value::Number(0.0));
        root.set("$fa", Value::Number(12.0));
        root.set("$fs", Value::Number(2.0));
        root.set("$preview", Value::Bool(false));
        root.set("$t", Value::Number(0.0));
        root.set("$children", Value::Number(0.0));
        root.set("PI", Value::Number(std::f64::consts::PI));
        Evaluator {
            echoes: Vec::new(),
            warnings: Vec::new(),
            libs: HashMap::default(),
            loading: Vec::new(),
            root: Arc::new(root),
            depth: 0,
            rng: Mt19937::new(5489),
            root_override: None,
            budget: Budget::default(),
        }
    }

    /// Records a warning in OpenSCAD's style (`WARNING: ... in file a.scad, line 3`).
    pub fn warn(&mut self, message: impl AsRef<str>, loc: &Loc) {
        self.warnings.push(format!("WARNING: {} in file {}, line {}", message.as_ref(), loc.file.display(), loc.line));
    }

    /// A [`ScadError::Limit`] at `loc`.
    pub fn limit_error(&self, loc: &Loc, message: impl Into<String>) -> ScadError {
        ScadError::Limit { loc: loc.clone(), message: message.into() }
    }

    /// Fails when the native stack is nearly used up (expressions or calls nested too deeply).
    fn check_stack(&self, loc: &Loc) -> Result<(), ScadError> {
        if StackGuard::exhausted() {
            return Err(self.limit_error(loc, "expressions and calls nest too deeply for the evaluator's stack; add a stop condition or flatten the nesting"));
        }
        Ok(())
    }

    /// Counts `n` loop iterations or calls against [`limits::MAX_STEPS`].
    pub fn step(&mut self, n: u64, loc: &Loc) -> Result<(), ScadError> {
        self.budget.steps += n;
        if self.budget.steps > limits::MAX_STEPS {
            return Err(self.limit_error(
                loc,
                format!("more than {} loop iterations and calls in one evaluation; the file would run for too long", limits::MAX_STEPS),
            ));
        }
        Ok(())
    }

    /// Fails when a list would grow past [`limits::MAX_LIST_ELEMENTS`].
    pub fn check_list_len(&self, len: usize, loc: &Loc) -> Result<(), ScadError> {
        if len > limits::MAX_LIST_ELEMENTS {
            return Err(self.limit_error(loc, format!("a list of more than {} elements", limits::MAX_LIST_ELEMENTS)));
        }
        Ok(())
    }

    /// The elements a `for` iterates over, refusing ranges of more than
    /// [`limits::MAX_RANGE_ELEMENTS`] elements as OpenSCAD 2021.01 does.
    fn loop_items(&mut self, seq: &Value, loc: &Loc) -> Result<Vec<Value>, ScadError> {
        if let Value::Range { start, step, end } = *seq {
            let n = range_len(start, step, end);
            if n > limits::MAX_RANGE_ELEMENTS as f64 {
                return Err(self.limit_error(
                    loc,
                    format!(
                        "Bad range parameter in for statement: too many elements ({n:.0}); OpenSCAD allows at most {} too",
                        limits::MAX_RANGE_ELEMENTS
                    ),
                ));
            }
        }
        let items = seq.iter_items();
        self.step(items.len() as u64, loc)?;
        Ok(items)
    }

    /// Counts the geometry of a node just built (its own, not its children's) against the
    /// primitive and vertex limits.
    fn charge_geometry(&mut self, csg: &Csg, loc: &Loc) -> Result<(), ScadError> {
        let cost = own_vertices(csg);
        if cost == 0 {
            return Ok(());
        }
        self.budget.primitives += 1;
        self.budget.vertices = self.budget.vertices.saturating_add(cost);
        if self.budget.primitives > limits::MAX_PRIMITIVES {
            return Err(self.limit_error(loc, format!("more than {} primitives in one evaluation", limits::MAX_PRIMITIVES)));
        }
        if self.budget.vertices > limits::MAX_GEOMETRY_VERTICES {
            return Err(self.limit_error(
                loc,
                format!(
                    "the geometry would have more than {} vertices (this one: about {cost}); lower $fn, slices or the number of parts",
                    limits::MAX_GEOMETRY_VERTICES
                ),
            ));
        }
        Ok(())
    }

    /// Records a `DEPRECATED: ...` line (collected with the warnings).
    pub fn deprecated_warning(&mut self, message: &str, loc: &Loc) {
        self.warnings.push(format!("DEPRECATED: {} in file {}, line {}", message, loc.file.display(), loc.line));
    }

    // ------------------------------------------------------------------ files

    /// Parses `text` as file `path` and splices its `include`s.
    pub fn parse_source(&mut self, text: &str, path: &Path) -> Result<Vec<Stmt>, ScadError> {
        let stmts = parse_file(text, &Arc::new(path.to_path_buf()))?;
        self.resolve_includes(stmts, 0)
    }

    fn resolve_path(&self, rel: &str, loc: &Loc) -> PathBuf {
        let base = loc.file.parent().map(Path::to_path_buf).unwrap_or_default();
        let direct = base.join(rel);
        if direct.exists() {
            return direct;
        }
        if let Some(paths) = std::env::var_os("OPENSCADPATH") {
            for dir in std::env::split_paths(&paths) {
                let p = dir.join(rel);
                if p.exists() {
                    return p;
                }
            }
        }
        direct
    }

    /// Reads a `use`d or `include`d file: a regular file of at most
    /// [`limits::MAX_SOURCE_BYTES`] (a FIFO or device such as `/dev/zero` is refused).
    fn read(&self, path: &Path, from: Option<&Loc>) -> Result<String, ScadError> {
        let io = |os_error| ScadError::Io { path: path.to_path_buf(), from: from.cloned(), os_error };
        let bytes = crate::fsout::read_regular_file(path, limits::MAX_SOURCE_BYTES as u64).map_err(|e| match e {
            crate::fsout::ReadError::Io(e) => io(e),
            other => io(std::io::Error::other(other.to_string())),
        })?;
        String::from_utf8(bytes).map_err(|_| io(std::io::Error::new(std::io::ErrorKind::InvalidData, "not UTF-8 text")))
    }

    fn resolve_includes(&mut self, stmts: Vec<Stmt>, depth: usize) -> Result<Vec<Stmt>, ScadError> {
        let mut out = Vec::with_capacity(stmts.len());
        for s in stmts {
            let Stmt { kind, loc } = s;
            let kind = match kind {
                StmtKind::Include(rel) => {
                    if depth > 64 {
                        return Err(ScadError::Eval { loc, message: format!("include <{rel}> nests more than 64 levels (an include cycle?)") });
                    }
                    let path = self.resolve_path(&rel, &loc);
                    let text = self.read(&path, Some(&loc))?;
                    let inner = parse_file(&text, &Arc::new(path))?;
                    out.extend(self.resolve_includes(inner, depth + 1)?);
                    continue;
                }
                StmtKind::Module(m) => {
                    let body = self.resolve_includes(m.body.as_ref().clone(), depth)?;
                    StmtKind::Module(Arc::new(ModuleDef { name: m.name.clone(), params: m.params.clone(), body: Arc::new(body) }))
                }
                StmtKind::Instantiate { name, args, children, modifier, first_arg_text } => StmtKind::Instantiate {
                    name,
                    args,
                    children: Arc::new(self.resolve_includes(children.as_ref().clone(), depth)?),
                    modifier,
                    first_arg_text,
                },
                StmtKind::If { cond, then, otherwise, modifier } => StmtKind::If {
                    cond,
                    then: Arc::new(self.resolve_includes(then.as_ref().clone(), depth)?),
                    otherwise: Arc::new(self.resolve_includes(otherwise.as_ref().clone(), depth)?),
                    modifier,
                },
                StmtKind::Block(b) => StmtKind::Block(Arc::new(self.resolve_includes(b.as_ref().clone(), depth)?)),
                other => other,
            };
            out.push(Stmt { kind, loc });
        }
        Ok(out)
    }

    /// Builds the top-level scope of a file: definitions, `use`d libraries, assignments
    /// (plus `extra` assignments appended after the file's own, as `-D` does).
    pub fn file_scope(&mut self, stmts: &[Stmt], extra: &[(String, Expr)]) -> Result<Env, ScadError> {
        let mut f = Frame::new(Some(self.root.clone()), None);
        f.hoist(stmts);
        for s in stmts {
            if let StmtKind::Use(rel) = &s.kind {
                if let Some(lib) = self.library(rel, &s.loc)? {
                    f.uses.push(lib);
                }
            }
        }
        let env = Arc::new(f);
        self.assign_all(stmts, &env, extra)?;
        Ok(env)
    }

    fn library(&mut self, rel: &str, loc: &Loc) -> Result<Option<Env>, ScadError> {
        let path = self.resolve_path(rel, loc);
        let key = std::fs::canonicalize(&path).unwrap_or_else(|_| path.clone());
        if let Some(env) = self.libs.get(&key) {
            return Ok(Some(env.clone()));
        }
        if self.loading.contains(&key) {
            return Ok(None);
        }
        let text = self.read(&path, Some(loc))?;
        self.loading.push(key.clone());
        let result = self.parse_source(&text, &path).and_then(|stmts| self.file_scope(&stmts, &[]));
        self.loading.pop();
        let env = result?;
        self.libs.insert(key, env.clone());
        Ok(Some(env))
    }

    /// Evaluates a whole file: scope, then every top-level instantiation; `!` picks the root.
    pub fn run(&mut self, stmts: &[Stmt], extra: &[(String, Expr)]) -> Result<Csg, ScadError> {
        let env = self.file_scope(stmts, extra)?;
        let items = self.eval_body(stmts, &env)?;
        Ok(self.root_override.take().unwrap_or_else(|| group(items)))
    }

    // ------------------------------------------------------------------ scopes

    /// Evaluates the assignments of a statement list into `env` in OpenSCAD's order.
    fn assign_all(&mut self, stmts: &[Stmt], env: &Env, extra: &[(String, Expr)]) -> Result<(), ScadError> {
        let mut order: Vec<(&str, &Expr, &Loc)> = Vec::new();
        let mut index: HashMap<&str, usize> = HashMap::default();
        for s in stmts {
            if let StmtKind::Assign(name, e) = &s.kind {
                match index.get(name.as_str()) {
                    Some(&i) => {
                        let first = order[i].2.clone();
                        if *first.file == *s.loc.file {
                            self.warn(format!("{name} was assigned on line {} but was overwritten", first.line), &s.loc);
                        }
                        order[i].1 = e;
                    }
                    None => {
                        index.insert(name, order.len());
                        order.push((name, e, &s.loc));
                    }
                }
            }
        }
        for (name, e) in extra {
            match index.get(name.as_str()) {
                Some(&i) => order[i].1 = e,
                None => {
                    index.insert(name, order.len());
                    order.push((name, e, &e.loc));
                }
            }
        }
        for (name, e, _) in order {
            let v = self.eval(e, env)?;
            env.set(name, v);
        }
        Ok(())
    }

    /// The scope for a statement list (a new frame only when it defines something or the
    /// dynamic parent differs).
    fn body_scope(&mut self, stmts: &[Stmt], parent: &Env, dynamic: Option<&Env>) -> Result<Env, ScadError> {
        if dynamic.is_none() && !needs_frame(stmts) {
            return Ok(parent.clone());
        }
        let mut f = Frame::new(Some(parent.clone()), dynamic.cloned());
        f.hoist(stmts);
        let env = Arc::new(f);
        self.assign_all(stmts, &env, &[])?;
        Ok(env)
    }

    /// One node per instantiation of `stmts` (assignments must already be in `env`).
    fn eval_body(&mut self, stmts: &[Stmt], env: &Env) -> Result<Vec<Csg>, ScadError> {
        let mut out = Vec::new();
        for s in stmts {
            if is_instantiation(s) {
                out.push(self.instantiate(s, env)?);
            }
        }
        Ok(out)
    }

    fn scoped_group(&mut self, stmts: &[Stmt], parent: &Env, dynamic: Option<&Env>) -> Result<Vec<Csg>, ScadError> {
        let env = self.body_scope(stmts, parent, dynamic)?;
        self.eval_body(stmts, &env)
    }

    // ------------------------------------------------------------------ statements

    fn instantiate(&mut self, s: &Stmt, env: &Env) -> Result<Csg, ScadError> {
        self.check_stack(&s.loc)?;
        self.budget.geometry_nesting += 1;
        let r = if self.budget.geometry_nesting > limits::MAX_GEOMETRY_NESTING {
            Err(self.limit_error(
                &s.loc,
                format!("geometry operations nest more than {} levels deep; flatten the nesting", limits::MAX_GEOMETRY_NESTING),
            ))
        } else {
            self.instantiate_inner(s, env)
        };
        self.budget.geometry_nesting -= 1;
        r
    }

    fn instantiate_inner(&mut self, s: &Stmt, env: &Env) -> Result<Csg, ScadError> {
        let (csg, modifier) = match &s.kind {
            StmtKind::If { cond, then, otherwise, modifier } => {
                if matches!(modifier, Modifier::Disable | Modifier::Background) {
                    return Ok(Csg::Empty);
                }
                let branch = if self.eval(cond, env)?.truthy() { then } else { otherwise };
                (group(self.scoped_group(branch, env, None)?), *modifier)
            }
            StmtKind::Block(b) => (group(self.scoped_group(b, env, None)?), Modifier::None),
            StmtKind::Instantiate { name, args, children, modifier, .. } => {
                if matches!(modifier, Modifier::Disable | Modifier::Background) {
                    return Ok(Csg::Empty);
                }
                (self.call_module(name, args, children, env, &s.loc)?, *modifier)
            }
            _ => return Ok(Csg::Empty),
        };
        if modifier == Modifier::Root && self.root_override.is_none() {
            self.root_override = Some(csg.clone());
        }
        Ok(csg)
    }

    fn eval_args(&mut self, args: &[Arg], env: &Env) -> Result<Args, ScadError> {
        let mut items = Vec::with_capacity(args.len());
        for a in args {
            items.push((a.name.clone(), self.eval(&a.expr, env)?));
        }
        Ok(Args { items })
    }

    fn call_module(
        &mut self,
        name: &str,
        args: &[Arg],
        children: &Arc<Vec<Stmt>>,
        env: &Env,
        loc: &Loc,
    ) -> Result<Csg, ScadError> {
        match name {
            "for" | "intersection_for" => {
                let mut out = Vec::new();
                self.for_module(args, 0, env, children, &mut out, loc)?;
                return Ok(if name == "for" {
                    group(out)
                } else {
                    out.retain(|c| *c != Csg::Empty);
                    match out.len() {
                        0 => Csg::Empty,
                        1 => out.pop().unwrap_or(Csg::Empty),
                        _ => Csg::Intersection(out),
                    }
                });
            }
            "let" => {
                let frame = self.let_frame(args, env, loc)?;
                return Ok(group(self.scoped_group(children, &frame, None)?));
            }
            "echo" => {
                let a = self.eval_args(args, env)?;
                self.echo(&a, loc)?;
                return Ok(group(self.scoped_group(children, env, None)?));
            }
            "assert" => {
                let a = self.eval_args(args, env)?;
                self.check_assert(&a, args, loc)?;
                return Ok(group(self.scoped_group(children, env, None)?));
            }
            "children" => {
                let a = self.eval_args(args, env)?;
                return self.children(&a, env, loc);
            }
            _ => {}
        }
        if let Some((def, def_env)) = lookup_module(env, name) {
            let a = self.eval_args(args, env)?;
            return self.call_user_module(&def, &def_env, a, children, env, loc);
        }
        if modules::UNSUPPORTED.contains(&name) {
            return Err(ScadError::Unsupported { feature: format!("{name}()"), loc: loc.clone() });
        }
        if !modules::is_builtin(name) {
            self.warn(format!("Ignoring unknown module '{name}'"), loc);
            return Ok(Csg::Empty);
        }
        let a = self.eval_args(args, env)?;
        self.check_builtin_args(name, &a, loc);
        // `$` arguments of a built-in reach its children dynamically.
        let call_env = if a.items.iter().any(|(n, _)| n.as_deref().is_some_and(|n| n.starts_with('$'))) {
            let f = Frame::new(Some(env.clone()), None);
            for (n, v) in &a.items {
                if let Some(n) = n.as_deref().filter(|n| n.starts_with('$')) {
                    f.set(n, v.clone());
                }
            }
            Arc::new(f)
        } else {
            env.clone()
        };
        let kids = if modules::takes_children(name) {
            let scope = self.body_scope(children, &call_env, None)?;
            let mut kids = Vec::new();
            for s in children.iter().filter(|s| is_instantiation(s)) {
                kids.push(self.instantiate(s, &scope)?);
            }
            kids
        } else {
            if children.iter().any(is_instantiation) {
                self.warn(format!("module {name}() does not support child modules"), loc);
            }
            Vec::new()
        };
        let csg = modules::build(self, name, &a, &call_env, kids, loc)?;
        self.charge_geometry(&csg, loc)?;
        Ok(csg)
    }

    fn for_module(
        &mut self,
        args: &[Arg],
        k: usize,
        env: &Env,
        children: &Arc<Vec<Stmt>>,
        out: &mut Vec<Csg>,
        loc: &Loc,
    ) -> Result<(), ScadError> {
        let Some(arg) = args.get(k) else {
            if k > 0 {
                out.push(group(self.scoped_group(children, env, None)?));
            }
            return Ok(());
        };
        let seq = self.eval(&arg.expr, env)?;
        let Some(var) = &arg.name else {
            self.warn("for() needs a loop variable: for (i = [0 : 3])", loc);
            return Ok(());
        };
        for item in self.loop_items(&seq, &arg.expr.loc)? {
            let f = Frame::new(Some(env.clone()), None);
            f.set(var, item);
            self.for_module(args, k + 1, &Arc::new(f), children, out, loc)?;
        }
        Ok(())
    }

    fn let_frame(&mut self, args: &[Arg], env: &Env, loc: &Loc) -> Result<Env, ScadError> {
        let f = Arc::new(Frame::new(Some(env.clone()), None));
        for a in args {
            let v = self.eval(&a.expr, &f)?;
            match &a.name {
                Some(n) => f.set(n, v),
                None => self.warn("let() arguments must be assignments (name = value)", loc),
            }
        }
        Ok(f)
    }

    fn echo(&mut self, a: &Args, loc: &Loc) -> Result<(), ScadError> {
        if a.items.iter().any(|(_, v)| v.printed_size_exceeds(limits::MAX_TEXT_CHARS)) {
            return Err(self.limit_error(loc, format!("echo() would print more than {} characters", limits::MAX_TEXT_CHARS)));
        }
        let parts: Vec<String> = a
            .items
            .iter()
            .map(|(n, v)| match n {
                Some(n) => format!("{n} = {}", v.to_echo_string()),
                None => v.to_echo_string(),
            })
            .collect();
        self.echoes.push(format!("ECHO: {}", parts.join(", ")));
        Ok(())
    }

    /// Fails when the condition is false, quoting it as OpenSCAD prints it (`'(w > 2)'`).
    fn check_assert(&mut self, a: &Args, exprs: &[Arg], loc: &Loc) -> Result<(), ScadError> {
        let cond = a.get("condition", Some(0)).cloned().unwrap_or(Value::Undef);
        if cond.truthy() {
            return Ok(());
        }
        let message = a.get("message", Some(1)).map(|m| m.to_echo_string());
        Err(ScadError::Assertion { condition: condition_text(exprs), message, loc: loc.clone() })
    }

    fn children(&mut self, a: &Args, env: &Env, loc: &Loc) -> Result<Csg, ScadError> {
        let Some((ctx, _)) = enclosing_children(env) else {
            return Ok(Csg::Empty);
        };
        let (stmts, caller) = (ctx.stmts.clone(), ctx.env.clone());
        let insts: Vec<&Stmt> = stmts.iter().filter(|s| is_instantiation(s)).collect();
        let scope = self.body_scope(&stmts, &caller, Some(env))?;
        let selected: Vec<usize> = match a.positional().next() {
            None => (0..insts.len()).collect(),
            Some(Value::Number(i)) => vec![*i as isize as usize],
            Some(v @ (Value::Vector(_) | Value::Range { .. })) => {
                v.iter_items().iter().filter_map(|x| x.as_f64()).map(|x| x as isize as usize).collect()
            }
            Some(v) => {
                self.warn(format!("children() index must be a number, vector or range, not {}", v.type_name()), loc);
                Vec::new()
            }
        };
        let mut out = Vec::new();
        for i in selected {
            match insts.get(i) {
                Some(s) => out.push(self.instantiate(s, &scope)?),
                None => self.warn(format!("Children index ({i}) out of bounds ({} children)", insts.len()), loc),
            }
        }
        Ok(group(out))
    }

    fn enter(&mut self, name: &str, loc: &Loc) -> Result<(), ScadError> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            self.depth = 0;
            return Err(self.limit_error(loc, format!("Recursion detected calling '{name}' (more than {MAX_DEPTH} nested calls); add a stop condition")));
        }
        self.check_stack(loc)?;
        self.step(1, loc)
    }

    /// Binds call arguments to parameters as OpenSCAD 2021.01 does: every default first (see
    /// below), then the arguments in call order: the k-th unnamed one sets the k-th parameter
    /// (silently replacing a named one), a named one sets its parameter (warning when it was
    /// already set), `$` names become dynamic variables of the call.
    fn bind_params(&mut self, params: &[Param], args: Args, frame: &Env, loc: &Loc) -> Result<(), ScadError> {
        // Every default is evaluated, even for given arguments, in the definition's scope with
        // the caller's `$` variables: defaults see neither the other parameters nor the
        // call's own `$` arguments (`function f(a, b = a)` gives b = undef).
        let mut values: Vec<Value> = Vec::with_capacity(params.len());
        if params.iter().any(|p| p.default.is_some()) {
            let default_env = Arc::new(Frame::new(frame.parent.clone(), frame.dynamic.clone()));
            for p in params {
                values.push(match &p.default {
                    Some(e) => self.eval(e, &default_env)?,
                    None => Value::Undef,
                });
            }
        } else {
            values.resize(params.len(), Value::Undef);
        }
        let mut set = vec![false; params.len()];
        let mut next_positional = 0usize;
        let mut warned_extra = false;
        for (n, v) in args.items {
            match n {
                Some(n) if n.starts_with('$') => frame.set(&n, v),
                Some(n) => match params.iter().position(|p| p.name == n) {
                    Some(i) => {
                        if set[i] {
                            self.warn(format!("argument {n} supplied more than once"), loc);
                        }
                        values[i] = v;
                        set[i] = true;
                    }
                    None => self.warn(format!("variable {n} not specified as parameter"), loc),
                },
                None => {
                    if next_positional < params.len() {
                        values[next_positional] = v;
                        set[next_positional] = true;
                    } else if !warned_extra {
                        self.warn("Too many unnamed arguments supplied", loc);
                        warned_extra = true;
                    }
                    next_positional += 1;
                }
            }
        }
        for (p, v) in params.iter().zip(values) {
            frame.set(&p.name, v);
        }
        Ok(())
    }

    /// The argument warnings OpenSCAD gives for a built-in module: unknown names, too many
    /// unnamed arguments, an argument given twice.
    fn check_builtin_args(&mut self, name: &str, a: &Args, loc: &Loc) {
        let Some((positional, named_only)) = modules::signature(name) else { return };
        let mut seen: Vec<&str> = Vec::new();
        let mut k = 0usize;
        let mut warned_extra = false;
        for (n, _) in &a.items {
            match n.as_deref() {
                Some(n) if n.starts_with('$') => {}
                Some(n) => {
                    let known = positional.is_some_and(|p| p.contains(&n)) || named_only.contains(&n);
                    if !known {
                        self.warn(format!("variable {n} not specified as parameter"), loc);
                    } else if seen.contains(&n) {
                        self.warn(format!("argument {n} supplied more than once"), loc);
                    }
                    seen.push(n);
                }
                None => {
                    if let Some(p) = positional {
                        match p.get(k) {
                            Some(pn) => seen.push(pn),
                            None if !warned_extra => {
                                self.warn("Too many unnamed arguments supplied", loc);
                                warned_extra = true;
                            }
                            None => {}
                        }
                    }
                    k += 1;
                }
            }
        }
    }

    fn call_user_module(
        &mut self,
        def: &Arc<ModuleDef>,
        def_env: &Env,
        args: Args,
        children: &Arc<Vec<Stmt>>,
        caller: &Env,
        loc: &Loc,
    ) -> Result<Csg, ScadError> {
        self.enter(&def.name, loc)?;
        let mut f = Frame::new(Some(def_env.clone()), Some(caller.clone()));
        f.hoist(&def.body);
        f.children = Some(ChildrenCtx { stmts: children.clone(), env: caller.clone() });
        let frame = Arc::new(f);
        let n_children = children.iter().filter(|s| is_instantiation(s)).count();
        frame.set("$children", Value::Number(n_children as f64));
        let result = self
            .bind_params(&def.params, args, &frame, loc)
            .and_then(|_| self.assign_all(&def.body, &frame, &[]))
            .and_then(|_| self.eval_body(&def.body, &frame));
        self.depth = self.depth.saturating_sub(1);
        Ok(group(result?))
    }

    // ------------------------------------------------------------------ expressions

    /// Evaluates an expression in `env`.
    pub fn eval(&mut self, e: &Expr, env: &Env) -> Result<Value, ScadError> {
        self.check_stack(&e.loc)?;
        Ok(match &e.kind {
            ExprKind::Const(v) => v.clone(),
            ExprKind::Var(name) => match lookup_var(env, name) {
                Some(v) => v,
                None => {
                    self.warn(format!("Ignoring unknown variable '{name}'"), &e.loc);
                    Value::Undef
                }
            },
            ExprKind::Range(a, s, b) => {
                let start = self.eval(a, env)?;
                let step = match s {
                    Some(s) => Some(self.eval(s, env)?),
                    None => None,
                };
                let end = self.eval(b, env)?;
                match (start.as_f64(), step.as_ref().map_or(Some(1.0), |s| s.as_f64()), end.as_f64()) {
                    (Some(mut start), Some(step), Some(mut end)) => {
                        if s.is_none() && start > end {
                            self.deprecated_warning(
                                "Using ranges of the form [begin:end] with begin value greater than the end value is deprecated",
                                &e.loc,
                            );
                            std::mem::swap(&mut start, &mut end);
                        } else if s.is_some() && step < 0.0 && start < end {
                            self.warn("begin is smaller than the end, but step is negative", &e.loc);
                        } else if s.is_some() && step > 0.0 && start > end {
                            self.warn("begin is greater than the end, but step is positive", &e.loc);
                        }
                        Value::Range { start, step, end }
                    }
                    _ => Value::Undef,
                }
            }
            ExprKind::Vector(items) => {
                let mut out = Vec::with_capacity(items.len());
                for it in items {
                    self.eval_lc(it, env, &mut out)?;
                }
                Value::list(out)
            }
            ExprKind::Unary(op, x) => {
                let v = self.eval(x, env)?;
                match op {
                    UnOp::Neg => negate(&v),
                    UnOp::Plus => match v {
                        Value::Number(_) | Value::Vector(_) => v,
                        _ => Value::Undef,
                    },
                    UnOp::Not => Value::Bool(!v.truthy()),
                }
            }
            ExprKind::Binary(BinOp::And, a, b) => Value::Bool(self.eval(a, env)?.truthy() && self.eval(b, env)?.truthy()),
            ExprKind::Binary(BinOp::Or, a, b) => Value::Bool(self.eval(a, env)?.truthy() || self.eval(b, env)?.truthy()),
            ExprKind::Binary(op, a, b) => {
                // OpenSCAD 2021.01 (built with GCC) evaluates the right operand first; the
                // order shows in warnings and in echo() side effects.
                let y = self.eval(b, env)?;
                let x = self.eval(a, env)?;
                let v = binary(*op, &x, &y);
                if matches!(v, Value::Undef) {
                    let message = match (op, &x, &y) {
                        (BinOp::Mul, Value::Vector(l), Value::Vector(r))
                            if l.len() != r.len() && [l, r].iter().all(|v| v.first().is_some_and(|e| matches!(e, Value::Number(_)))) =>
                        {
                            format!("vector*vector requires matching lengths ({} != {})", l.len(), r.len())
                        }
                        _ => format!("undefined operation ({} {} {})", x.type_name(), op.symbol(), y.type_name()),
                    };
                    self.warn(message, &e.loc);
                }
                v
            }
            ExprKind::Ternary(c, a, b) => {
                if self.eval(c, env)?.truthy() {
                    self.eval(a, env)?
                } else {
                    self.eval(b, env)?
                }
            }
            ExprKind::Call(callee, args) => self.call(callee, args, env, &e.loc)?,
            ExprKind::Index(v, i) => {
                let v = self.eval(v, env)?;
                let i = self.eval(i, env)?;
                v.index(&i)
            }
            ExprKind::Member(v, m) => {
                let v = self.eval(v, env)?;
                match m.as_str() {
                    "x" => v.index(&Value::Number(0.0)),
                    "y" => v.index(&Value::Number(1.0)),
                    "z" => v.index(&Value::Number(2.0)),
                    _ => Value::Undef,
                }
            }
            ExprKind::Let(args, body) => {
                let f = self.let_frame(args, env, &e.loc)?;
                self.eval(body, &f)?
            }
            ExprKind::FunctionLiteral(def) => Value::Function(Arc::new(Closure { def: def.clone(), env: env.clone() })),
            ExprKind::Assert(args, body, _) => {
                let a = self.eval_args(args, env)?;
                self.check_assert(&a, args, &e.loc)?;
                match body {
                    Some(b) => self.eval(b, env)?,
                    None => Value::Undef,
                }
            }
            ExprKind::Echo(args, body) => {
                let a = self.eval_args(args, env)?;
                self.echo(&a, &e.loc)?;
                match body {
                    Some(b) => self.eval(b, env)?,
                    None => Value::Undef,
                }
            }
            ExprKind::LcFor(..) | ExprKind::LcForC(..) | ExprKind::LcIf(..) | ExprKind::LcEach(..) => {
                let mut out = Vec::new();
                self.eval_lc(e, env, &mut out)?;
                Value::list(out)
            }
        })
    }

    /// Appends what a vector element (or list-comprehension element) produces to `out`.
    fn eval_lc(&mut self, e: &Expr, env: &Env, out: &mut Vec<Value>) -> Result<(), ScadError> {
        self.check_stack(&e.loc)?;
        self.check_list_len(out.len(), &e.loc)?;
        match &e.kind {
            ExprKind::LcFor(args, body) => self.lc_for(args, 0, env, body, out),
            ExprKind::LcForC(init, cond, update, body) => {
                let mut frame = self.let_frame(init, env, &e.loc)?;
                let mut n = 0usize;
                while self.eval(cond, &frame)?.truthy() {
                    self.eval_lc(body, &frame, out)?;
                    // The updates run in order, each seeing the ones before it
                    // (`i = i + 1, s = s + i` adds the new i), like let().
                    let next = Arc::new(Frame::new(Some(env.clone()), None));
                    for a in init {
                        if let Some(n) = &a.name {
                            next.set(n, frame.get_local(n).unwrap_or_default());
                        }
                    }
                    for a in update {
                        let v = self.eval(&a.expr, &next)?;
                        if let Some(n) = &a.name {
                            next.set(n, v);
                        }
                    }
                    frame = next;
                    n += 1;
                    self.step(1, &e.loc)?;
                    if n > limits::MAX_RANGE_ELEMENTS {
                        return Err(self.limit_error(
                            &e.loc,
                            format!("for (;;) comprehension ran more than {} times; check its condition", limits::MAX_RANGE_ELEMENTS),
                        ));
                    }
                }
                Ok(())
            }
            ExprKind::LcIf(c, a, b) => {
                if self.eval(c, env)?.truthy() {
                    self.eval_lc(a, env, out)
                } else if let Some(b) = b {
                    self.eval_lc(b, env, out)
                } else {
                    Ok(())
                }
            }
            ExprKind::LcEach(body) => {
                let mut tmp = Vec::new();
                self.eval_lc(body, env, &mut tmp)?;
                for v in tmp {
                    let items = self.loop_items(&v, &e.loc)?;
                    self.check_list_len(out.len() + items.len(), &e.loc)?;
                    out.extend(items);
                }
                Ok(())
            }
            ExprKind::Let(args, body) => {
                let f = self.let_frame(args, env, &e.loc)?;
                self.eval_lc(body, &f, out)
            }
            _ => {
                out.push(self.eval(e, env)?);
                Ok(())
            }
        }
    }

    fn lc_for(&mut self, args: &[Arg], k: usize, env: &Env, body: &Expr, out: &mut Vec<Value>) -> Result<(), ScadError> {
        let Some(arg) = args.get(k) else {
            return self.eval_lc(body, env, out);
        };
        let seq = self.eval(&arg.expr, env)?;
        let name = arg.name.clone().unwrap_or_default();
        for item in self.loop_items(&seq, &arg.expr.loc)? {
            let f = Frame::new(Some(env.clone()), None);
            f.set(&name, item);
            self.lc_for(args, k + 1, &Arc::new(f), body, out)?;
        }
        Ok(())
    }

    fn call(&mut self, callee: &Expr, args: &[Arg], env: &Env, loc: &Loc) -> Result<Value, ScadError> {
        if let ExprKind::Var(name) = &callee.kind {
            if let Some((def, def_env)) = lookup_function(env, name) {
                let a = self.eval_args(args, env)?;
                return self.call_function(&def, &def_env, a, env, loc);
            }
            if let Some(Value::Function(c)) = lookup_var(env, name) {
                let a = self.eval_args(args, env)?;
                return self.call_function(&c.def, &c.env, a, env, loc);
            }
            if builtins::UNSUPPORTED.contains(&name.as_str()) {
                return Err(ScadError::Unsupported { feature: format!("{name}()"), loc: loc.clone() });
            }
            if builtins::is_builtin(name) {
                let a = self.eval_args(args, env)?;
                return Ok(builtins::call(self, name, &a, loc));
            }
            self.warn(format!("Ignoring unknown function '{name}'"), loc);
            return Ok(Value::Undef);
        }
        match self.eval(callee, env)? {
            Value::Function(c) => {
                let a = self.eval_args(args, env)?;
                self.call_function(&c.def, &c.env, a, env, loc)
            }
            other => {
                self.warn(format!("Can't call a {} as a function", other.type_name()), loc);
                Ok(Value::Undef)
            }
        }
    }

    fn call_function(&mut self, def: &Arc<FunctionDef>, def_env: &Env, args: Args, caller: &Env, loc: &Loc) -> Result<Value, ScadError> {
        self.enter(&def.name, loc)?;
        let mut args = args;
        let mut iterations = 0usize;
        let result = loop {
            iterations += 1;
            if iterations > limits::MAX_TAIL_ITERATIONS {
                break Err(self.limit_error(
                    loc,
                    format!(
                        "Recursion detected calling function '{}' (more than {} tail-recursive iterations, as OpenSCAD); add a stop condition",
                        def.name,
                        limits::MAX_TAIL_ITERATIONS
                    ),
                ));
            }
            if let Err(e) = self.step(1, loc) {
                break Err(e);
            }
            let frame = Arc::new(Frame::new(Some(def_env.clone()), Some(caller.clone())));
            if let Err(e) = self.bind_params(&def.params, args, &frame, loc) {
                break Err(e);
            }
            match self.eval_tail(&def.body, &frame, def, def_env) {
                Ok(Tail::Done(v)) => break Ok(v),
                Ok(Tail::Again(a)) => args = a,
                Err(e) => break Err(e),
            }
        };
        self.depth = self.depth.saturating_sub(1);
        result
    }

    /// Evaluates a function body, turning a self-call in tail position into a loop.
    fn eval_tail(&mut self, e: &Expr, env: &Env, def: &Arc<FunctionDef>, def_env: &Env) -> Result<Tail, ScadError> {
        match &e.kind {
            ExprKind::Ternary(c, a, b) => {
                let branch = if self.eval(c, env)?.truthy() { a } else { b };
                self.eval_tail(branch, env, def, def_env)
            }
            ExprKind::Let(args, body) => {
                let f = self.let_frame(args, env, &e.loc)?;
                self.eval_tail(body, &f, def, def_env)
            }
            ExprKind::Call(callee, args) => {
                if let ExprKind::Var(name) = &callee.kind {
                    if let Some((d, de)) = lookup_function(env, name) {
                        if Arc::ptr_eq(&d, def) && Arc::ptr_eq(&de, def_env) {
                            return Ok(Tail::Again(self.eval_args(args, env)?));
                        }
                    }
                }
                Ok(Tail::Done(self.eval(e, env)?))
            }
            _ => Ok(Tail::Done(self.eval(e, env)?)),
        }
    }

    /// `$fn`, `$fa`, `$fs` as seen from `env`.
    pub fn fragment_vars(&self, env: &Env) -> (f64, f64, f64) {
        let get = |n: &str, d: f64| lookup_var(env, n).and_then(|v| v.as_f64()).unwrap_or(d);
        (get("$fn", 0.0), get("$fa", 12.0), get("$fs", 2.0))
    }
}

/// Number of elements of `[start : step : end]` (0 for an empty or invalid range), as a float
/// so absurd ranges do not overflow.
fn range_len(start: f64, step: f64, end: f64) -> f64 {
    if !(start.is_finite() && step.is_finite() && end.is_finite()) || step == 0.0 {
        return 0.0;
    }
    let n = ((end - start) / step + 1e-10).floor() + 1.0;
    if n.is_finite() { n.max(0.0) } else { f64::INFINITY }
}

/// Estimated vertex count of a node's own geometry (0 for operations, whose children were
/// counted when they were built).
fn own_vertices(c: &Csg) -> u64 {
    let f = |n: u32| n as u64;
    match c {
        Csg::Cube { .. } => 8,
        Csg::Square { .. } => 4,
        Csg::Sphere { fragments, .. } => f(*fragments).saturating_mul(f(*fragments).div_ceil(2)),
        Csg::Circle { fragments, .. } => f(*fragments),
        Csg::Cylinder { fragments, .. } => f(*fragments).saturating_mul(2),
        Csg::Polyhedron { points, .. } => points.len() as u64,
        Csg::Polygon { points, .. } => points.len() as u64,
        Csg::Mesh(m) => m.vertices.len() as u64,
        Csg::LinearExtrude { slices, children, .. } => {
            (f(*slices) + 1).saturating_mul(children.iter().map(outline_points).fold(0u64, u64::saturating_add))
        }
        Csg::RotateExtrude { fragments, children, .. } => {
            f(*fragments).saturating_mul(children.iter().map(outline_points).fold(0u64, u64::saturating_add))
        }
        _ => 0,
    }
}

/// Outline points of 2-D geometry (what an extrusion multiplies).
fn outline_points(c: &Csg) -> u64 {
    match c {
        Csg::Square { .. } => 4,
        Csg::Circle { fragments, .. } => *fragments as u64,
        Csg::Polygon { points, .. } => points.len() as u64,
        Csg::Transform { children, .. } | Csg::Resize { children, .. } => children.iter().map(outline_points).fold(0, u64::saturating_add),
        Csg::Union(ch) | Csg::Difference(ch) | Csg::Intersection(ch) | Csg::Hull(ch) => {
            ch.iter().map(outline_points).fold(0, u64::saturating_add)
        }
        _ => 0,
    }
}
