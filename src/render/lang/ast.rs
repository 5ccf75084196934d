//! The syntax tree the parser builds and the evaluator walks.

use super::error::Loc;
use super::value::Value;
use std::sync::Arc;

/// Binary operators.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BinOp {
    /// `+`
    Add,
    /// `-`
    Sub,
    /// `*`
    Mul,
    /// `/`
    Div,
    /// `%`
    Mod,
    /// `^`
    Pow,
    /// `<`
    Lt,
    /// `<=`
    Le,
    /// `>`
    Gt,
    /// `>=`
    Ge,
    /// `==`
    Eq,
    /// `!=`
    Ne,
    /// `&&`
    And,
    /// `||`
    Or,
}

/// Unary operators.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UnOp {
    /// `-x`
    Neg,
    /// `+x`
    Plus,
    /// `!x`
    Not,
}

/// One argument of a call: `expr` or `name = expr`.
#[derive(Clone, Debug)]
pub struct Arg {
    /// The name for a named argument.
    pub name: Option<String>,
    /// The value.
    pub expr: Expr,
}

/// A parameter of a function or module definition, with its optional default.
#[derive(Clone, Debug)]
pub struct Param {
    /// The name.
    pub name: String,
    /// The default value expression.
    pub default: Option<Expr>,
}

/// An expression node with its source position.
#[derive(Clone, Debug)]
pub struct Expr {
    /// What it is.
    pub kind: ExprKind,
    /// Where it starts.
    pub loc: Loc,
}

/// The kinds of expression.
#[derive(Clone, Debug)]
pub enum ExprKind {
    /// A literal or a folded constant.
    Const(Value),
    /// A variable reference.
    Var(String),
    /// `[a : b]` or `[a : s : b]`.
    Range(Box<Expr>, Option<Box<Expr>>, Box<Expr>),
    /// `[ ... ]` whose elements may be comprehensions.
    Vector(Vec<Expr>),
    /// A unary operation.
    Unary(UnOp, Box<Expr>),
    /// A binary operation.
    Binary(BinOp, Box<Expr>, Box<Expr>),
    /// `c ? a : b`.
    Ternary(Box<Expr>, Box<Expr>, Box<Expr>),
    /// `f(args)`; the callee is usually a [`ExprKind::Var`].
    Call(Box<Expr>, Vec<Arg>),
    /// `v[i]`.
    Index(Box<Expr>, Box<Expr>),
    /// `v.x`, `v.y`, `v.z`.
    Member(Box<Expr>, String),
    /// `let (a = 1, ...) body`.
    Let(Vec<Arg>, Box<Expr>),
    /// `function (params) body`.
    FunctionLiteral(Arc<FunctionDef>),
    /// `assert(args) body` as an expression.
    Assert(Vec<Arg>, Option<Box<Expr>>, String),
    /// `echo(args) body` as an expression.
    Echo(Vec<Arg>, Option<Box<Expr>>),
    /// List-comprehension `for (i = ...) body` (only inside `[...]`).
    LcFor(Vec<Arg>, Box<Expr>),
    /// C-style list-comprehension `for (init; cond; update) body`.
    LcForC(Vec<Arg>, Box<Expr>, Vec<Arg>, Box<Expr>),
    /// List-comprehension `if (c) a else b`.
    LcIf(Box<Expr>, Box<Expr>, Option<Box<Expr>>),
    /// List-comprehension `each v`.
    LcEach(Box<Expr>),
}

/// `function name(params) = body;` (or the value of a function literal).
#[derive(Clone, Debug)]
pub struct FunctionDef {
    /// The name (`"function"` for literals).
    pub name: String,
    /// Parameters.
    pub params: Vec<Param>,
    /// Body.
    pub body: Expr,
    /// Source text of the definition, for `echo` of function values.
    pub text: String,
}

/// `module name(params) body`.
#[derive(Clone, Debug)]
pub struct ModuleDef {
    /// The name.
    pub name: String,
    /// Parameters.
    pub params: Vec<Param>,
    /// Body statements.
    pub body: Arc<Vec<Stmt>>,
}

/// The `! # % *` prefix of a module instantiation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Modifier {
    /// No modifier.
    None,
    /// `!`: only this subtree is rendered.
    Root,
    /// `#`: highlighted (rendered normally).
    Highlight,
    /// `%`: background (not part of the result).
    Background,
    /// `*`: disabled.
    Disable,
}

/// A statement.
#[derive(Clone, Debug)]
pub struct Stmt {
    /// What it is.
    pub kind: StmtKind,
    /// Where it starts.
    pub loc: Loc,
}

/// The kinds of statement.
#[derive(Clone, Debug)]
pub enum StmtKind {
    /// `name = expr;`
    Assign(String, Expr),
    /// `function ...`
    Function(Arc<FunctionDef>),
    /// `module ...`
    Module(Arc<ModuleDef>),
    /// `name(args) children` (including `for`, `let`, `echo`, `assert`, `children`).
    Instantiate {
        /// Module name.
        name: String,
        /// Arguments.
        args: Vec<Arg>,
        /// Child statements.
        children: Arc<Vec<Stmt>>,
        /// Prefix modifier.
        modifier: Modifier,
        /// Source text of the first argument (for assert messages).
        first_arg_text: String,
    },
    /// `if (c) a else b`.
    If {
        /// Condition.
        cond: Expr,
        /// Then branch.
        then: Arc<Vec<Stmt>>,
        /// Else branch.
        otherwise: Arc<Vec<Stmt>>,
        /// Prefix modifier.
        modifier: Modifier,
    },
    /// `{ ... }` as a statement.
    Block(Arc<Vec<Stmt>>),
    /// `use <path>`.
    Use(String),
    /// `include <path>`.
    Include(String),
}

impl BinOp {
    /// The operator as written in source.
    pub fn symbol(self) -> &'static str {
        match self {
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
            BinOp::Mod => "%",
            BinOp::Pow => "^",
            BinOp::Lt => "<",
            BinOp::Le => "<=",
            BinOp::Gt => ">",
            BinOp::Ge => ">=",
            BinOp::Eq => "==",
            BinOp::Ne => "!=",
            BinOp::And => "&&",
            BinOp::Or => "||",
        }
    }
}

/// Writes `args` as OpenSCAD dumps call arguments (`1, q = "s"`).
fn write_args(f: &mut std::fmt::Formatter<'_>, args: &[Arg]) -> std::fmt::Result {
    for (i, a) in args.iter().enumerate() {
        if i > 0 {
            f.write_str(", ")?;
        }
        match &a.name {
            Some(n) => write!(f, "{n} = {}", a.expr)?,
            None => write!(f, "{}", a.expr)?,
        }
    }
    Ok(())
}

/// Writes parameters with their defaults (`x, y = 3`).
pub fn write_params(f: &mut std::fmt::Formatter<'_>, params: &[Param]) -> std::fmt::Result {
    for (i, p) in params.iter().enumerate() {
        if i > 0 {
            f.write_str(", ")?;
        }
        f.write_str(&p.name)?;
        if let Some(d) = &p.default {
            write!(f, " = {d}")?;
        }
    }
    Ok(())
}

/// An expression printed as OpenSCAD 2021.01 prints it back (in `echo` of function values
/// and in assertion messages): every binary and ternary operation parenthesised, numbers in
/// `echo` format, strings quoted and escaped.
impl std::fmt::Display for Expr {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.kind {
            ExprKind::Const(Value::String(s)) => {
                f.write_str("\"")?;
                for c in s.chars() {
                    match c {
                        '"' => f.write_str("\\\"")?,
                        '\\' => f.write_str("\\\\")?,
                        '\t' => f.write_str("\\t")?,
                        '\n' => f.write_str("\\n")?,
                        '\r' => f.write_str("\\r")?,
                        c => write!(f, "{c}")?,
                    }
                }
                f.write_str("\"")
            }
            ExprKind::Const(v) => f.write_str(&v.to_echo_string()),
            ExprKind::Var(n) => f.write_str(n),
            ExprKind::Range(a, s, b) => match s {
                Some(s) => write!(f, "[{a} : {s} : {b}]"),
                None => write!(f, "[{a} : {b}]"),
            },
            ExprKind::Vector(items) => {
                f.write_str("[")?;
                for (i, e) in items.iter().enumerate() {
                    if i > 0 {
                        f.write_str(", ")?;
                    }
                    write!(f, "{e}")?;
                }
                f.write_str("]")
            }
            ExprKind::Unary(op, x) => {
                let s = match op {
                    UnOp::Neg => "-",
                    UnOp::Plus => "+",
                    UnOp::Not => "!",
                };
                write!(f, "{s}{x}")
            }
            ExprKind::Binary(op, a, b) => write!(f, "({a} {} {b})", op.symbol()),
            ExprKind::Ternary(c, a, b) => write!(f, "({c} ? {a} : {b})"),
            ExprKind::Call(callee, args) => {
                write!(f, "{callee}(")?;
                write_args(f, args)?;
                f.write_str(")")
            }
            ExprKind::Index(v, i) => write!(f, "{v}[{i}]"),
            ExprKind::Member(v, m) => write!(f, "{v}.{m}"),
            ExprKind::Let(args, body) => {
                f.write_str("let(")?;
                write_args(f, args)?;
                write!(f, ") {body}")
            }
            ExprKind::FunctionLiteral(def) => {
                f.write_str("function(")?;
                write_params(f, &def.params)?;
                write!(f, ") {}", def.body)
            }
            ExprKind::Assert(args, body, _) => {
                f.write_str("assert(")?;
                write_args(f, args)?;
                f.write_str(")")?;
                match body {
                    Some(b) => write!(f, " {b}"),
                    None => Ok(()),
                }
            }
            ExprKind::Echo(args, body) => {
                f.write_str("echo(")?;
                write_args(f, args)?;
                f.write_str(")")?;
                match body {
                    Some(b) => write!(f, " {b}"),
                    None => Ok(()),
                }
            }
            ExprKind::LcFor(args, body) => {
                f.write_str("for(")?;
                write_args(f, args)?;
                write!(f, ") ({body})")
            }
            ExprKind::LcForC(init, cond, update, body) => {
                f.write_str("for(")?;
                write_args(f, init)?;
                write!(f, "; {cond}; ")?;
                write_args(f, update)?;
                write!(f, ") ({body})")
            }
            ExprKind::LcIf(c, a, b) => {
                write!(f, "if({c}) ({a})")?;
                match b {
                    Some(b) => write!(f, " else ({b})"),
                    None => Ok(()),
                }
            }
            ExprKind::LcEach(x) => write!(f, "each ({x})"),
        }
    }
}

/// The condition of an `assert(condition, message)` call as OpenSCAD prints it.
pub fn condition_text(args: &[Arg]) -> String {
    args.iter()
        .find(|a| a.name.as_deref() == Some("condition"))
        .or_else(|| args.iter().find(|a| a.name.is_none()))
        .map(|a| a.expr.to_string())
        .unwrap_or_default()
}

/// A function value as `echo` prints it: `function(x, y = 3) (x + y)`.
pub fn function_text(def: &FunctionDef) -> String {
    struct Params<'a>(&'a [Param]);
    impl std::fmt::Display for Params<'_> {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            write_params(f, self.0)
        }
    }
    format!("function({}) {}", Params(&def.params), def.body)
}
