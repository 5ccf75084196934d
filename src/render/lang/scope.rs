//! Scopes: lexical frames for ordinary variables, a dynamic (caller) chain for `$` variables,
//! function and module tables hoisted from a statement list, and the `use`d libraries of a file.

use super::ast::{FunctionDef, ModuleDef, Stmt, StmtKind};
use super::value::Value;
use crate::hashing::HashMap;
use std::sync::{Arc, Mutex};

/// A shared scope frame.
pub type Env = Arc<Frame>;

/// The children of a module instantiation and the scope they are evaluated in.
pub struct ChildrenCtx {
    /// The child statements as written at the call site.
    pub stmts: Arc<Vec<Stmt>>,
    /// The caller's scope.
    pub env: Env,
}

/// One scope frame.
pub struct Frame {
    vars: Mutex<Vec<(String, Value)>>,
    /// Functions defined in this frame.
    pub functions: HashMap<String, Arc<FunctionDef>>,
    /// Modules defined in this frame.
    pub modules: HashMap<String, Arc<ModuleDef>>,
    /// The lexically enclosing frame.
    pub parent: Option<Env>,
    /// The calling frame (for `$` variables); `None` means "same as parent".
    pub dynamic: Option<Env>,
    /// For module-instance frames: the instantiation's children.
    pub children: Option<ChildrenCtx>,
    /// For file frames: the libraries brought in by `use`.
    pub uses: Vec<Env>,
}

impl Frame {
    /// A frame with nothing defined.
    pub fn new(parent: Option<Env>, dynamic: Option<Env>) -> Frame {
        Frame {
            vars: Mutex::new(Vec::new()),
            functions: HashMap::default(),
            modules: HashMap::default(),
            parent,
            dynamic,
            children: None,
            uses: Vec::new(),
        }
    }

    /// Hoists the function and module definitions of `stmts` into this frame.
    pub fn hoist(&mut self, stmts: &[Stmt]) {
        for s in stmts {
            match &s.kind {
                StmtKind::Function(f) => {
                    self.functions.insert(f.name.clone(), f.clone());
                }
                StmtKind::Module(m) => {
                    self.modules.insert(m.name.clone(), m.clone());
                }
                _ => {}
            }
        }
    }

    /// Defines (or shadows) a variable in this frame.
    pub fn set(&self, name: &str, value: Value) {
        let mut vars = self.vars.lock().unwrap_or_else(|e| e.into_inner());
        vars.push((name.to_string(), value));
    }

    /// The variable defined in this frame only.
    pub fn get_local(&self, name: &str) -> Option<Value> {
        let vars = self.vars.lock().unwrap_or_else(|e| e.into_inner());
        vars.iter().rev().find(|(n, _)| n == name).map(|(_, v)| v.clone())
    }
}

/// Looks up an ordinary variable along the lexical chain, or a `$` variable along the
/// dynamic (caller) chain.
pub fn lookup_var(env: &Env, name: &str) -> Option<Value> {
    let dynamic = name.starts_with('$');
    let mut cur = Some(env);
    while let Some(f) = cur {
        if let Some(v) = f.get_local(name) {
            return Some(v);
        }
        cur = if dynamic { f.dynamic.as_ref().or(f.parent.as_ref()) } else { f.parent.as_ref() };
    }
    None
}

/// Finds a user function and the frame that defines it (file frames also search their `use`d
/// libraries).
pub fn lookup_function(env: &Env, name: &str) -> Option<(Arc<FunctionDef>, Env)> {
    let mut cur = Some(env);
    while let Some(f) = cur {
        if let Some(d) = f.functions.get(name) {
            return Some((d.clone(), f.clone()));
        }
        for lib in f.uses.iter().rev() {
            if let Some(d) = lib.functions.get(name) {
                return Some((d.clone(), lib.clone()));
            }
        }
        cur = f.parent.as_ref();
    }
    None
}

/// Finds a user module and the frame that defines it.
pub fn lookup_module(env: &Env, name: &str) -> Option<(Arc<ModuleDef>, Env)> {
    let mut cur = Some(env);
    while let Some(f) = cur {
        if let Some(d) = f.modules.get(name) {
            return Some((d.clone(), f.clone()));
        }
        for lib in f.uses.iter().rev() {
            if let Some(d) = lib.modules.get(name) {
                return Some((d.clone(), lib.clone()));
            }
        }
        cur = f.parent.as_ref();
    }
    None
}

/// The nearest module-instance frame along the lexical chain (where `children()` looks).
pub fn enclosing_children(env: &Env) -> Option<(&ChildrenCtx, &Env)> {
    let mut cur = Some(env);
    while let Some(f) = cur {
        if let Some(c) = &f.children {
            return Some((c, f));
        }
        cur = f.parent.as_ref();
    }
    None
}
