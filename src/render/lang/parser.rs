//! Recursive-descent parser with OpenSCAD's grammar and operator precedence:
//! ternary < `||` < `&&` < `== !=` < `< <= > >=` < `+ -` < `* / %` < unary `+ - !` < `^`
//! (right-associative) < call/index/member. Literal vectors are folded into constants so large
//! `polyhedron` literals cost one allocation per element.

use super::ast::*;
use super::error::{Loc, ScadError};
use super::lexer::{tokenize, Tok, Token};
use super::limits::MAX_SOURCE_NESTING;
use super::value::Value;
use std::path::PathBuf;
use std::sync::Arc;

/// Parses a whole file into statements.
pub fn parse_file(text: &str, file: &Arc<PathBuf>) -> Result<Vec<Stmt>, ScadError> {
    let toks = tokenize(text, file)?;
    let mut p = Parser { toks, i: 0, text, file: file.clone(), depth: 0 };
    let mut out = Vec::new();
    while !p.at_eof() {
        p.statement(&mut out)?;
    }
    Ok(out)
}

/// Parses one expression (the whole text must be the expression).
pub fn parse_expression(text: &str, file: &Arc<PathBuf>) -> Result<Expr, ScadError> {
    let toks = tokenize(text, file)?;
    let mut p = Parser { toks, i: 0, text, file: file.clone(), depth: 0 };
    let e = p.expr()?;
    if !p.at_eof() {
        return Err(p.unexpected("end of expression"));
    }
    Ok(e)
}

struct Parser<'a> {
    toks: Vec<Token>,
    i: usize,
    text: &'a str,
    file: Arc<PathBuf>,
    /// Current nesting (see [`super::limits::MAX_SOURCE_NESTING`]).
    depth: usize,
}

fn describe(t: &Tok) -> String {
    match t {
        Tok::Num(n) => format!("number {n}"),
        Tok::Str(s) => format!("string \"{s}\""),
        Tok::Ident(s) => format!("'{s}'"),
        Tok::Use(p) => format!("'use <{p}>'"),
        Tok::Include(p) => format!("'include <{p}>'"),
        Tok::Sym(s) => format!("'{s}'"),
        Tok::Eof => "end of file".into(),
    }
}

const KEYWORDS: [&str; 11] = ["module", "function", "if", "else", "for", "let", "each", "true", "false", "undef", "assert"];

impl<'a> Parser<'a> {
    fn peek(&self) -> &Tok {
        &self.toks[self.i].tok
    }

    fn peek_at(&self, k: usize) -> &Tok {
        &self.toks[(self.i + k).min(self.toks.len() - 1)].tok
    }

    fn at_eof(&self) -> bool {
        matches!(self.peek(), Tok::Eof)
    }

    fn loc(&self) -> Loc {
        let t = &self.toks[self.i];
        Loc { file: self.file.clone(), line: t.line, col: t.col }
    }

    fn unexpected(&self, expected: &str) -> ScadError {
        ScadError::Parse {
            loc: self.loc(),
            message: format!("syntax error: expected {expected} but found {}", describe(self.peek())),
        }
    }

    /// Enters one level of nesting; refuses sources nested deeper than
    /// [`MAX_SOURCE_NESTING`], so parsing never overflows the native stack.
    fn nest(&mut self) -> Result<(), ScadError> {
        self.depth += 1;
        if self.depth > MAX_SOURCE_NESTING {
            return Err(ScadError::Parse {
                loc: self.loc(),
                message: format!(
                    "the source nests more than {MAX_SOURCE_NESTING} levels deep (brackets, blocks, operators); split it into modules or functions"
                ),
            });
        }
        Ok(())
    }

    fn is_sym(&self, s: &str) -> bool {
        matches!(self.peek(), Tok::Sym(x) if *x == s)
    }

    fn is_word(&self, w: &str) -> bool {
        matches!(self.peek(), Tok::Ident(x) if x == w)
    }

    fn eat_sym(&mut self, s: &str) -> bool {
        if self.is_sym(s) {
            self.i += 1;
            true
        } else {
            false
        }
    }

    fn expect_sym(&mut self, s: &str) -> Result<(), ScadError> {
        if self.eat_sym(s) {
            Ok(())
        } else {
            Err(self.unexpected(&format!("'{s}'")))
        }
    }

    fn ident(&mut self, what: &str) -> Result<String, ScadError> {
        match self.peek().clone() {
            Tok::Ident(s) if !KEYWORDS.contains(&s.as_str()) => {
                self.i += 1;
                Ok(s)
            }
            _ => Err(self.unexpected(what)),
        }
    }

    fn text_between(&self, from_tok: usize, to_tok: usize) -> String {
        if to_tok <= from_tok {
            return String::new();
        }
        self.text[self.toks[from_tok].start..self.toks[to_tok - 1].end].to_string()
    }

    // ---------------------------------------------------------------- statements

    fn statement(&mut self, out: &mut Vec<Stmt>) -> Result<(), ScadError> {
        self.nest()?;
        let r = self.statement_inner(out);
        self.depth -= 1;
        r
    }

    fn statement_inner(&mut self, out: &mut Vec<Stmt>) -> Result<(), ScadError> {
        let loc = self.loc();
        match self.peek().clone() {
            Tok::Sym(";") => {
                self.i += 1;
            }
            Tok::Sym("{") => {
                // A bare block opens no scope in OpenSCAD: its statements belong to the
                // enclosing list (`x = 1; { x = 2; }` reassigns x).
                let body = self.block()?;
                out.extend(body);
            }
            Tok::Use(p) => {
                self.i += 1;
                out.push(Stmt { kind: StmtKind::Use(p), loc });
            }
            Tok::Include(p) => {
                self.i += 1;
                out.push(Stmt { kind: StmtKind::Include(p), loc });
            }
            Tok::Ident(w) if w == "module" => {
                self.i += 1;
                let name = self.ident("a module name")?;
                self.expect_sym("(")?;
                let params = self.params()?;
                let mut body = Vec::new();
                self.statement(&mut body)?;
                // A single block body is the body itself.
                let body = match body.as_slice() {
                    [Stmt { kind: StmtKind::Block(b), .. }] => b.clone(),
                    _ => Arc::new(body),
                };
                out.push(Stmt { kind: StmtKind::Module(Arc::new(ModuleDef { name, params, body })), loc });
            }
            Tok::Ident(w) if w == "function" => {
                let first = self.i;
                self.i += 1;
                let name = self.ident("a function name")?;
                self.expect_sym("(")?;
                let params = self.params()?;
                self.expect_sym("=")?;
                let body = self.expr()?;
                let text = self.text_between(first, self.i);
                self.expect_sym(";")?;
                out.push(Stmt { kind: StmtKind::Function(Arc::new(FunctionDef { name, params, body, text })), loc });
            }
            Tok::Ident(w) if !KEYWORDS.contains(&w.as_str()) && matches!(self.peek_at(1), Tok::Sym("=")) => {
                self.i += 2;
                let e = self.expr()?;
                self.expect_sym(";")?;
                out.push(Stmt { kind: StmtKind::Assign(w, e), loc });
            }
            _ => {
                let s = self.instantiation()?;
                out.push(s);
            }
        }
        Ok(())
    }

    fn block(&mut self) -> Result<Vec<Stmt>, ScadError> {
        self.expect_sym("{")?;
        let mut body = Vec::new();
        while !self.is_sym("}") {
            if self.at_eof() {
                return Err(self.unexpected("'}'"));
            }
            self.statement(&mut body)?;
        }
        self.i += 1;
        Ok(body)
    }

    fn child_statements(&mut self) -> Result<Vec<Stmt>, ScadError> {
        self.nest()?;
        let r = self.child_statements_inner();
        self.depth -= 1;
        r
    }

    fn child_statements_inner(&mut self) -> Result<Vec<Stmt>, ScadError> {
        if self.eat_sym(";") {
            return Ok(Vec::new());
        }
        if self.is_sym("{") {
            return self.block();
        }
        Ok(vec![self.instantiation()?])
    }

    fn instantiation(&mut self) -> Result<Stmt, ScadError> {
        let loc = self.loc();
        let modifier = match self.peek() {
            Tok::Sym("!") => Modifier::Root,
            Tok::Sym("#") => Modifier::Highlight,
            Tok::Sym("%") => Modifier::Background,
            Tok::Sym("*") => Modifier::Disable,
            _ => Modifier::None,
        };
        if modifier != Modifier::None {
            self.i += 1;
            let mut inner = self.instantiation()?;
            match &mut inner.kind {
                StmtKind::Instantiate { modifier: m, .. } | StmtKind::If { modifier: m, .. } if *m == Modifier::None => *m = modifier,
                _ => {}
            }
            return Ok(inner);
        }
        if self.is_word("if") {
            self.i += 1;
            self.expect_sym("(")?;
            let cond = self.expr()?;
            self.expect_sym(")")?;
            let then = self.child_statements()?;
            let otherwise = if self.is_word("else") {
                self.i += 1;
                self.child_statements()?
            } else {
                Vec::new()
            };
            return Ok(Stmt {
                kind: StmtKind::If { cond, then: Arc::new(then), otherwise: Arc::new(otherwise), modifier },
                loc,
            });
        }
        let name = match self.peek().clone() {
            Tok::Ident(w) if !["module", "function", "else", "true", "false", "undef", "each"].contains(&w.as_str()) => {
                self.i += 1;
                w
            }
            _ => return Err(self.unexpected("a statement")),
        };
        if !self.is_sym("(") {
            return Err(self.unexpected(&format!("'(' or '=' after '{name}'")));
        }
        self.i += 1;
        let first = self.i;
        let args = self.args_after_paren()?;
        let first_arg_text = match args.first() {
            Some(_) => {
                // Text of the first argument: up to the first top-level ',' or the closing ')'.
                let mut depth = 0i32;
                let mut j = first;
                while j < self.i - 1 {
                    match &self.toks[j].tok {
                        Tok::Sym("(" | "[" | "{") => depth += 1,
                        Tok::Sym(")" | "]" | "}") => depth -= 1,
                        Tok::Sym(",") if depth == 0 => break,
                        _ => {}
                    }
                    j += 1;
                }
                self.text_between(first, j)
            }
            None => String::new(),
        };
        let children = self.child_statements()?;
        Ok(Stmt { kind: StmtKind::Instantiate { name, args, children: Arc::new(children), modifier, first_arg_text }, loc })
    }

    fn params(&mut self) -> Result<Vec<Param>, ScadError> {
        let mut out = Vec::new();
        loop {
            if self.eat_sym(")") {
                return Ok(out);
            }
            let name = self.ident("a parameter name")?;
            let default = if self.eat_sym("=") { Some(self.expr()?) } else { None };
            out.push(Param { name, default });
            if !self.eat_sym(",") {
                self.expect_sym(")")?;
                return Ok(out);
            }
        }
    }

    /// Arguments after an already consumed `(`, through the closing `)`.
    fn args_after_paren(&mut self) -> Result<Vec<Arg>, ScadError> {
        let mut out = Vec::new();
        loop {
            if self.eat_sym(")") {
                return Ok(out);
            }
            let name = match (self.peek().clone(), self.peek_at(1)) {
                (Tok::Ident(w), Tok::Sym("=")) if !KEYWORDS.contains(&w.as_str()) => {
                    self.i += 2;
                    Some(w)
                }
                _ => None,
            };
            let expr = self.expr()?;
            out.push(Arg { name, expr });
            if !self.eat_sym(",") {
                self.expect_sym(")")?;
                return Ok(out);
            }
        }
    }

    fn assignments_in_parens(&mut self) -> Result<Vec<Arg>, ScadError> {
        self.expect_sym("(")?;
        let args = self.args_after_paren()?;
        Ok(args)
    }

    // ---------------------------------------------------------------- expressions

    /// `expr`: ternary, `let`, `assert`, `echo`, function literals.
    pub fn expr(&mut self) -> Result<Expr, ScadError> {
        self.nest()?;
        let r = self.expr_inner();
        self.depth -= 1;
        r
    }

    fn expr_inner(&mut self) -> Result<Expr, ScadError> {
        let loc = self.loc();
        if self.is_word("let") {
            self.i += 1;
            let a = self.assignments_in_parens()?;
            let body = self.expr()?;
            return Ok(Expr { kind: ExprKind::Let(a, Box::new(body)), loc });
        }
        if self.is_word("assert") && matches!(self.peek_at(1), Tok::Sym("(")) {
            self.i += 2;
            let first = self.i;
            let a = self.args_after_paren()?;
            let text = self.first_arg_text(first);
            let body = if self.expr_can_start() { Some(Box::new(self.expr()?)) } else { None };
            return Ok(Expr { kind: ExprKind::Assert(a, body, text), loc });
        }
        if self.is_word("echo") && matches!(self.peek_at(1), Tok::Sym("(")) {
            self.i += 1;
            let a = self.assignments_in_parens()?;
            let body = if self.expr_can_start() { Some(Box::new(self.expr()?)) } else { None };
            return Ok(Expr { kind: ExprKind::Echo(a, body), loc });
        }
        if self.is_word("function") {
            let first = self.i;
            self.i += 1;
            self.expect_sym("(")?;
            let params = self.params()?;
            let body = self.expr()?;
            let text = self.text_between(first, self.i);
            return Ok(Expr {
                kind: ExprKind::FunctionLiteral(Arc::new(FunctionDef { name: "function".into(), params, body, text })),
                loc,
            });
        }
        let c = self.binary(0)?;
        if self.eat_sym("?") {
            let a = self.expr()?;
            self.expect_sym(":")?;
            let b = self.expr()?;
            return Ok(Expr { kind: ExprKind::Ternary(Box::new(c), Box::new(a), Box::new(b)), loc });
        }
        Ok(c)
    }

    fn first_arg_text(&self, first: usize) -> String {
        let mut depth = 0i32;
        let mut j = first;
        while j < self.i - 1 {
            match &self.toks[j].tok {
                Tok::Sym("(" | "[" | "{") => depth += 1,
                Tok::Sym(")" | "]" | "}") => depth -= 1,
                Tok::Sym(",") if depth == 0 => break,
                _ => {}
            }
            j += 1;
        }
        self.text_between(first, j)
    }

    fn expr_can_start(&self) -> bool {
        !matches!(self.peek(), Tok::Sym(")" | "]" | ";" | "," | ":" | "}") | Tok::Eof)
            && !matches!(self.peek(), Tok::Ident(w) if w == "else")
    }

    fn binary(&mut self, level: usize) -> Result<Expr, ScadError> {
        const LEVELS: [&[(&str, BinOp)]; 6] = [
            &[("||", BinOp::Or)],
            &[("&&", BinOp::And)],
            &[("==", BinOp::Eq), ("!=", BinOp::Ne)],
            &[("<", BinOp::Lt), ("<=", BinOp::Le), (">", BinOp::Gt), (">=", BinOp::Ge)],
            &[("+", BinOp::Add), ("-", BinOp::Sub)],
            &[("*", BinOp::Mul), ("/", BinOp::Div), ("%", BinOp::Mod)],
        ];
        if level == LEVELS.len() {
            return self.unary();
        }
        let mut lhs = self.binary(level + 1)?;
        'outer: loop {
            for (sym, op) in LEVELS[level] {
                if self.is_sym(sym) {
                    let loc = self.loc();
                    self.i += 1;
                    let rhs = self.binary(level + 1)?;
                    lhs = Expr { kind: ExprKind::Binary(*op, Box::new(lhs), Box::new(rhs)), loc };
                    continue 'outer;
                }
            }
            return Ok(lhs);
        }
    }

    fn unary(&mut self) -> Result<Expr, ScadError> {
        self.nest()?;
        let r = self.unary_inner();
        self.depth -= 1;
        r
    }

    fn unary_inner(&mut self) -> Result<Expr, ScadError> {
        let loc = self.loc();
        let op = match self.peek() {
            Tok::Sym("-") => UnOp::Neg,
            Tok::Sym("+") => UnOp::Plus,
            Tok::Sym("!") => UnOp::Not,
            _ => return self.exponent(),
        };
        self.i += 1;
        let e = self.unary()?;
        if let (UnOp::Neg, ExprKind::Const(Value::Number(n))) = (op, &e.kind) {
            return Ok(Expr { kind: ExprKind::Const(Value::Number(-n)), loc });
        }
        Ok(Expr { kind: ExprKind::Unary(op, Box::new(e)), loc })
    }

    fn exponent(&mut self) -> Result<Expr, ScadError> {
        let base = self.postfix()?;
        if self.is_sym("^") {
            let loc = self.loc();
            self.i += 1;
            let e = self.unary()?;
            return Ok(Expr { kind: ExprKind::Binary(BinOp::Pow, Box::new(base), Box::new(e)), loc });
        }
        Ok(base)
    }

    fn postfix(&mut self) -> Result<Expr, ScadError> {
        let mut e = self.primary()?;
        loop {
            if !matches!(self.peek(), Tok::Sym("(" | "[" | ".")) {
                return Ok(e);
            }
            let loc = self.loc();
            if self.eat_sym("(") {
                let args = self.args_after_paren()?;
                let at = e.loc.clone();
                e = Expr { kind: ExprKind::Call(Box::new(e), args), loc: at };
            } else if self.eat_sym("[") {
                let idx = self.expr()?;
                self.expect_sym("]")?;
                e = Expr { kind: ExprKind::Index(Box::new(e), Box::new(idx)), loc };
            } else if self.eat_sym(".") {
                let name = self.ident("a member name (x, y or z)")?;
                e = Expr { kind: ExprKind::Member(Box::new(e), name), loc };
            } else {
                return Ok(e);
            }
        }
    }

    fn primary(&mut self) -> Result<Expr, ScadError> {
        let loc = self.loc();
        let kind = match self.peek().clone() {
            Tok::Num(n) => {
                self.i += 1;
                ExprKind::Const(Value::Number(n))
            }
            Tok::Str(s) => {
                self.i += 1;
                ExprKind::Const(Value::String(s))
            }
            Tok::Ident(w) => match w.as_str() {
                "true" | "false" => {
                    self.i += 1;
                    ExprKind::Const(Value::Bool(w == "true"))
                }
                "undef" => {
                    self.i += 1;
                    ExprKind::Const(Value::Undef)
                }
                _ if KEYWORDS.contains(&w.as_str()) => return Err(self.unexpected("an expression")),
                _ => {
                    self.i += 1;
                    ExprKind::Var(w)
                }
            },
            Tok::Sym("(") => {
                self.i += 1;
                let e = self.expr()?;
                self.expect_sym(")")?;
                return Ok(e);
            }
            Tok::Sym("[") => {
                self.i += 1;
                return self.vector_or_range(loc);
            }
            _ => return Err(self.unexpected("an expression")),
        };
        Ok(Expr { kind, loc })
    }

    fn vector_or_range(&mut self, loc: Loc) -> Result<Expr, ScadError> {
        if self.eat_sym("]") {
            return Ok(Expr { kind: ExprKind::Const(Value::list(Vec::new())), loc });
        }
        let first = self.list_element()?;
        if self.eat_sym(":") {
            let second = self.expr()?;
            let kind = if self.eat_sym(":") {
                let third = self.expr()?;
                ExprKind::Range(Box::new(first), Some(Box::new(second)), Box::new(third))
            } else {
                ExprKind::Range(Box::new(first), None, Box::new(second))
            };
            self.expect_sym("]")?;
            return Ok(Expr { kind, loc });
        }
        let mut items = vec![first];
        loop {
            if self.eat_sym("]") {
                break;
            }
            self.expect_sym(",")?;
            if self.eat_sym("]") {
                break;
            }
            items.push(self.list_element()?);
        }
        if items.iter().all(|e| matches!(e.kind, ExprKind::Const(_))) {
            let values = items
                .into_iter()
                .map(|e| match e.kind {
                    ExprKind::Const(v) => v,
                    _ => Value::Undef,
                })
                .collect();
            return Ok(Expr { kind: ExprKind::Const(Value::list(values)), loc });
        }
        Ok(Expr { kind: ExprKind::Vector(items), loc })
    }

    /// A vector element: an expression or a list-comprehension element.
    fn list_element(&mut self) -> Result<Expr, ScadError> {
        self.nest()?;
        let r = self.list_element_inner();
        self.depth -= 1;
        r
    }

    fn list_element_inner(&mut self) -> Result<Expr, ScadError> {
        let loc = self.loc();
        // Fast path for the elements of big literal lists (`polyhedron` points): a number or
        // a negated number followed by `,` or `]` skips the ten precedence levels.
        match (self.peek(), self.peek_at(1), self.peek_at(2)) {
            (Tok::Num(n), Tok::Sym("," | "]"), _) => {
                let n = *n;
                self.i += 1;
                return Ok(Expr { kind: ExprKind::Const(Value::Number(n)), loc });
            }
            (Tok::Sym("-"), Tok::Num(n), Tok::Sym("," | "]")) => {
                let n = -*n;
                self.i += 2;
                return Ok(Expr { kind: ExprKind::Const(Value::Number(n)), loc });
            }
            _ => {}
        }
        if self.is_word("for") {
            self.i += 1;
            self.expect_sym("(")?;
            let init = self.comprehension_assignments()?;
            if self.eat_sym(";") {
                let cond = self.expr()?;
                self.expect_sym(";")?;
                let update = self.comprehension_assignments()?;
                self.expect_sym(")")?;
                let body = self.list_element()?;
                return Ok(Expr { kind: ExprKind::LcForC(init, Box::new(cond), update, Box::new(body)), loc });
            }
            self.expect_sym(")")?;
            let body = self.list_element()?;
            return Ok(Expr { kind: ExprKind::LcFor(init, Box::new(body)), loc });
        }
        if self.is_word("each") {
            self.i += 1;
            let body = self.list_element()?;
            return Ok(Expr { kind: ExprKind::LcEach(Box::new(body)), loc });
        }
        if self.is_word("if") {
            self.i += 1;
            self.expect_sym("(")?;
            let cond = self.expr()?;
            self.expect_sym(")")?;
            let then = self.list_element()?;
            let otherwise = if self.is_word("else") {
                self.i += 1;
                Some(Box::new(self.list_element()?))
            } else {
                None
            };
            return Ok(Expr { kind: ExprKind::LcIf(Box::new(cond), Box::new(then), otherwise), loc });
        }
        if self.is_word("let") {
            self.i += 1;
            let a = self.assignments_in_parens()?;
            let body = self.list_element()?;
            return Ok(Expr { kind: ExprKind::Let(a, Box::new(body)), loc });
        }
        if self.is_sym("(") && matches!(self.peek_at(1), Tok::Ident(w) if w == "for" || w == "each" || w == "if") {
            self.i += 1;
            let e = self.list_element()?;
            self.expect_sym(")")?;
            return Ok(e);
        }
        self.expr()
    }

    /// `a = 1, b = 2` inside a comprehension `for (...)`, stopping before `;` or `)`.
    fn comprehension_assignments(&mut self) -> Result<Vec<Arg>, ScadError> {
        let mut out = Vec::new();
        while !self.is_sym(";") && !self.is_sym(")") {
            let name = self.ident("a loop variable")?;
            self.expect_sym("=")?;
            let expr = self.expr()?;
            out.push(Arg { name: Some(name), expr });
            if !self.eat_sym(",") {
                break;
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(s: &str) -> Expr {
        parse_expression(s, &Arc::new(PathBuf::from("t.scad"))).unwrap()
    }

    #[test]
    fn exponent_binds_tighter_than_unary_minus_and_is_right_associative() {
        match p("-2^3^2").kind {
            ExprKind::Unary(UnOp::Neg, e) => match e.kind {
                ExprKind::Binary(BinOp::Pow, _, rhs) => assert!(matches!(rhs.kind, ExprKind::Binary(BinOp::Pow, _, _))),
                k => panic!("{k:?}"),
            },
            k => panic!("{k:?}"),
        }
    }

    #[test]
    fn multiplication_binds_tighter_than_comparison_and_logic() {
        match p("1 + 2 * 3 < 4 || x").kind {
            ExprKind::Binary(BinOp::Or, lhs, _) => match lhs.kind {
                ExprKind::Binary(BinOp::Lt, a, _) => assert!(matches!(a.kind, ExprKind::Binary(BinOp::Add, _, _))),
                k => panic!("{k:?}"),
            },
            k => panic!("{k:?}"),
        }
    }

    #[test]
    fn literal_vectors_fold_into_constants() {
        assert!(matches!(p("[[1, -2], [3, 4e-3]]").kind, ExprKind::Const(Value::Vector(_))));
        assert!(matches!(p("[1, x]").kind, ExprKind::Vector(_)));
    }

    #[test]
    fn syntax_error_names_file_line_and_column() {
        let e = parse_file("a = 1;\nb = (2 + ;\n", &Arc::new(PathBuf::from("a.scad"))).unwrap_err().to_string();
        assert_eq!(e, "Parser error in file \"a.scad\", line 2, column 10: syntax error: expected an expression but found ';'");
    }

    #[test]
    fn statements_parse_modules_functions_if_else_and_modifiers() {
        let s = parse_file(
            "module m(a = 1) { if (a) cube(a); else { sphere(); } }\nfunction f(x) = x * 2;\n#m();\n",
            &Arc::new(PathBuf::from("a.scad")),
        )
        .unwrap();
        assert_eq!(s.len(), 3);
        assert!(matches!(&s[2].kind, StmtKind::Instantiate { modifier: Modifier::Highlight, .. }));
    }

    /// Sources nested `n` levels deep in each way the grammar recurses.
    fn nested_sources(n: usize) -> Vec<(&'static str, String)> {
        vec![
            ("parentheses", format!("x = {}1{};", "(".repeat(n), ")".repeat(n))),
            ("brackets", format!("x = {}{};", "[".repeat(n), "]".repeat(n))),
            ("unary minus", format!("x = {}1;", "-".repeat(n))),
            ("not", format!("x = {}1;", "!".repeat(n))),
            ("exponents", format!("x = 2{};", "^2".repeat(n))),
            ("ternaries", format!("x = {}1;", "1 ? 1 : ".repeat(n))),
            ("lets", format!("x = {}1;", "let (a = 1) ".repeat(n))),
            ("indexing", format!("x = a{};", "[0]".repeat(n))),
            ("calls", format!("x = {}1{};", "f(".repeat(n), ")".repeat(n))),
            ("comprehensions", format!("x = [{}1];", "for (i = [0:1]) ".repeat(n))),
            ("chained transforms", format!("{}cube(1);", "translate([0, 0, 0]) ".repeat(n))),
            ("blocks", format!("{}cube(1);{}", "{".repeat(n), "}".repeat(n))),
            ("if chains", format!("{}cube(1);", "if (true) ".repeat(n))),
            ("modules in modules", format!("{}{}", "module m() { ".repeat(n), "}".repeat(n))),
        ]
    }

    /// Input that broke it: 100,000 nested `[` or 10,000 chained `translate` overflowed the
    /// native stack (SIGABRT). Parsing anything up to the limit fits in a 1 MiB stack; beyond it
    /// is a parse error with file, line and column.
    #[test]
    fn deep_nesting_is_a_parse_error_never_a_stack_overflow() {
        let run = |n: usize| {
            std::thread::Builder::new()
                .stack_size(8 << 20) // a default main-thread stack; parsing runs on the evaluator's 512 MiB thread
                .spawn(move || {
                    let file = Arc::new(PathBuf::from("deep.scad"));
                    nested_sources(n).into_iter().map(|(what, src)| (what, parse_file(&src, &file).map(|_| ()))).collect::<Vec<_>>()
                })
                .unwrap()
                .join()
                .expect("no stack overflow")
        };
        // Each level of these constructs costs at most three levels of nesting.
        for (what, r) in run(MAX_SOURCE_NESTING / 3 - 2) {
            assert!(r.is_ok(), "{what}: {r:?}");
        }
        for n in [MAX_SOURCE_NESTING + 1, 100_000] {
            for (what, r) in run(n) {
                if what == "indexing" {
                    // `a[0][0]...` is a loop in the parser, not nesting.
                    assert!(r.is_ok(), "{what}: {r:?}");
                    continue;
                }
                let e = r.expect_err(what).to_string();
                assert!(e.contains("deep.scad\", line 1, column") && e.contains("nests more than"), "{what}: {e}");
            }
        }
    }
}
