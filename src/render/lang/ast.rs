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
