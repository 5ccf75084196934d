//! Runtime values, their arithmetic and their OpenSCAD-style printing.

use super::ast::{BinOp, FunctionDef};
use super::scope::Env;
use std::fmt;
use std::sync::Arc;

/// A function value (from a function literal) with the scope it was created in.
pub struct Closure {
    /// The definition.
    pub def: Arc<FunctionDef>,
    /// The scope captured at creation.
    pub env: Env,
}

/// An OpenSCAD value. Vectors are shared (`Arc`) so passing large point lists around is cheap.
#[derive(Clone, Default)]
pub enum Value {
    /// `undef`
    #[default]
    Undef,
    /// `true` / `false`
    Bool(bool),
    /// A number (OpenSCAD has only doubles).
    Number(f64),
    /// A string.
    String(String),
    /// A vector.
    Vector(Arc<Vec<Value>>),
    /// `[start : step : end]`.
    Range {
        /// First value.
        start: f64,
        /// Increment.
        step: f64,
        /// Last value (inclusive bound).
        end: f64,
    },
    /// A function value.
    Function(Arc<Closure>),
}

impl fmt::Debug for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.to_echo_string())
    }
}

impl PartialEq for Value {
    fn eq(&self, other: &Self) -> bool {
        match (self, other) {
            (Value::Undef, Value::Undef) => true,
            (Value::Bool(a), Value::Bool(b)) => a == b,
            (Value::Number(a), Value::Number(b)) => a == b,
            (Value::String(a), Value::String(b)) => a == b,
            (Value::Vector(a), Value::Vector(b)) => Arc::ptr_eq(a, b) || a == b,
            (Value::Range { start: a, step: b, end: c }, Value::Range { start: d, step: e, end: f }) => {
                a == d && b == e && c == f
            }
            (Value::Function(a), Value::Function(b)) => Arc::ptr_eq(a, b),
            _ => false,
        }
    }
}

/// Formats a number as OpenSCAD 2021 prints it (double-conversion `ToPrecision(6)`): six
/// significant digits, fixed notation for exponents -5..=5 (`0.000012345`), otherwise exponents
/// without padding (`1e-7`, `1.23457e+6`); `-0` as `0`, `inf`, `-inf`, `nan`.
pub fn format_number(x: f64) -> String {
    if x.is_nan() {
        return "nan".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf".into() } else { "-inf".into() };
    }
    if x == 0.0 {
        return "0".into();
    }
    // Six significant digits, ties rounded away from zero on the exact binary value (as
    // double-conversion's ToPrecision, which OpenSCAD uses; printf would round 100000.5 down).
    let exact = format!("{:.30e}", x.abs());
    let (mant, exp) = exact.split_once('e').unwrap_or((&exact, "0"));
    let mut exp: i32 = exp.parse().unwrap_or(0);
    let all: Vec<u8> = mant.bytes().filter(|c| c.is_ascii_digit()).map(|c| c - b'0').collect();
    let mut digits: Vec<u8> = all[..6].to_vec();
    if all[6] >= 5 {
        let mut k = 5;
        loop {
            if digits[k] == 9 {
                digits[k] = 0;
                if k == 0 {
                    digits.insert(0, 1);
                    digits.pop();
                    exp += 1;
                    break;
                }
                k -= 1;
            } else {
                digits[k] += 1;
                break;
            }
        }
    }
    let sign = if x < 0.0 { "-" } else { "" };
    let text: String = digits.iter().map(|d| (b'0' + d) as char).collect();
    if (-5..6).contains(&exp) {
        let s = if exp >= 0 {
            let (int, frac) = text.split_at(exp as usize + 1);
            format!("{int}.{frac}")
        } else {
            format!("0.{}{}", "0".repeat((-exp - 1) as usize), text)
        };
        format!("{sign}{}", strip_zeros(&s))
    } else {
        let m = strip_zeros(&format!("{}.{}", &text[..1], &text[1..]));
        format!("{sign}{m}e{}{}", if exp < 0 { '-' } else { '+' }, exp.abs())
    }
}

fn strip_zeros(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s.to_string()
    }
}

impl Value {
    /// A vector value.
    pub fn list(items: Vec<Value>) -> Value {
        Value::Vector(Arc::new(items))
    }

    /// The number, if this is one.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Number(n) => Some(*n),
            _ => None,
        }
    }

    /// The elements, if this is a vector.
    pub fn as_list(&self) -> Option<&[Value]> {
        match self {
            Value::Vector(v) => Some(v),
            _ => None,
        }
    }

    /// A vector of three numbers.
    pub fn as_vec3(&self) -> Option<[f64; 3]> {
        match self.as_list()? {
            [a, b, c] => Some([a.as_f64()?, b.as_f64()?, c.as_f64()?]),
            _ => None,
        }
    }

    /// Every element a number (any length).
    pub fn as_numbers(&self) -> Option<Vec<f64>> {
        self.as_list()?.iter().map(|v| v.as_f64()).collect()
    }

    /// OpenSCAD's truthiness.
    pub fn truthy(&self) -> bool {
        match self {
            Value::Undef => false,
            Value::Bool(b) => *b,
            Value::Number(n) => *n != 0.0,
            Value::String(s) => !s.is_empty(),
            Value::Vector(v) => !v.is_empty(),
            Value::Range { .. } | Value::Function(_) => true,
        }
    }

    /// The type name OpenSCAD uses in messages.
    pub fn type_name(&self) -> &'static str {
        match self {
            Value::Undef => "undefined",
            Value::Bool(_) => "bool",
            Value::Number(_) => "number",
            Value::String(_) => "string",
            Value::Vector(_) => "vector",
            Value::Range { .. } => "range",
            Value::Function(_) => "function",
        }
    }

    /// True when printing this value would take more than `limit` characters (roughly: one
    /// per number, the length of each string). Stops early, so it is cheap on shared lists that
    /// would print exponentially large (`x = [x, x]` repeated).
    pub fn printed_size_exceeds(&self, limit: usize) -> bool {
        let mut left = limit;
        let mut todo: Vec<&Value> = vec![self];
        while let Some(v) = todo.pop() {
            let cost = match v {
                Value::String(s) => s.len().max(1),
                Value::Vector(items) => {
                    todo.extend(items.iter());
                    2
                }
                Value::Function(c) => c.def.text.len().max(1),
                _ => 1,
            };
            if cost > left {
                return true;
            }
            left -= cost;
        }
        false
    }

    /// How `echo` prints the value (strings quoted).
    pub fn to_echo_string(&self) -> String {
        let mut s = String::new();
        self.write(&mut s, true);
        s
    }

    /// How `str` prints the value (top-level strings unquoted).
    pub fn to_str_string(&self) -> String {
        match self {
            Value::String(s) => s.clone(),
            _ => self.to_echo_string(),
        }
    }

    fn write(&self, out: &mut String, quote: bool) {
        match self {
            Value::Undef => out.push_str("undef"),
            Value::Bool(b) => out.push_str(if *b { "true" } else { "false" }),
            Value::Number(n) => out.push_str(&format_number(*n)),
            Value::String(s) => {
                if quote {
                    out.push('"');
                    out.push_str(s);
                    out.push('"');
                } else {
                    out.push_str(s);
                }
            }
            Value::Vector(v) => {
                out.push('[');
                for (i, e) in v.iter().enumerate() {
                    if i > 0 {
                        out.push_str(", ");
                    }
                    e.write(out, true);
                }
                out.push(']');
            }
            Value::Range { start, step, end } => {
                out.push_str(&format!("[{} : {} : {}]", format_number(*start), format_number(*step), format_number(*end)))
            }
            Value::Function(c) => out.push_str(&super::ast::function_text(&c.def)),
        }
    }

    /// The elements a `for` loop or `each` walks: vector elements, range values, string
    /// characters; anything else is itself once.
    pub fn iter_items(&self) -> Vec<Value> {
        match self {
            Value::Vector(v) => v.as_ref().clone(),
            Value::Range { .. } => self.range_values().into_iter().map(Value::Number).collect(),
            Value::String(s) => s.chars().map(|c| Value::String(c.to_string())).collect(),
            Value::Undef => Vec::new(),
            other => vec![other.clone()],
        }
    }

    /// The numbers of a range (empty for a step that never reaches the end; capped to avoid
    /// runaway loops).
    pub fn range_values(&self) -> Vec<f64> {
        let Value::Range { start, step, end } = *self else { return Vec::new() };
        let (mut start, mut end) = (start, end);
        if !(start.is_finite() && step.is_finite() && end.is_finite()) || step == 0.0 {
            return Vec::new();
        }
        // OpenSCAD swaps a two-argument range written backwards ([5:1]); with an explicit
        // negative step it counts down.
        if step > 0.0 && start > end {
            return Vec::new();
        }
        if step < 0.0 && start < end {
            return Vec::new();
        }
        if step < 0.0 {
            std::mem::swap(&mut start, &mut end);
            let n = ((end - start) / -step + 1e-10).floor() as usize;
            return (0..=n.min(10_000_000)).map(|i| end + step * i as f64).collect();
        }
        let n = ((end - start) / step + 1e-10).floor() as usize;
        (0..=n.min(10_000_000)).map(|i| start + step * i as f64).collect()
    }

    /// `v[i]`: vector element, string character, or undef.
    pub fn index(&self, i: &Value) -> Value {
        let Some(i) = i.as_f64() else { return Value::Undef };
        if !(i >= 0.0) || !i.is_finite() {
            return Value::Undef;
        }
        let i = i as usize;
        match self {
            Value::Vector(v) => v.get(i).cloned().unwrap_or(Value::Undef),
            Value::String(s) => s.chars().nth(i).map(|c| Value::String(c.to_string())).unwrap_or(Value::Undef),
            _ => Value::Undef,
        }
    }
}

fn is_num_vec(v: &[Value]) -> bool {
    v.iter().all(|e| matches!(e, Value::Number(_)))
}

fn dot(a: &[Value], b: &[Value]) -> Value {
    if a.len() != b.len() || !is_num_vec(a) || !is_num_vec(b) {
        return Value::Undef;
    }
    Value::Number(a.iter().zip(b).map(|(x, y)| x.as_f64().unwrap_or(0.0) * y.as_f64().unwrap_or(0.0)).sum())
}

fn elementwise(a: &[Value], b: &[Value], f: impl Fn(&Value, &Value) -> Value) -> Value {
    Value::list(a.iter().zip(b).map(|(x, y)| f(x, y)).collect())
}

fn map_vec(v: &[Value], f: &dyn Fn(&Value) -> Value) -> Value {
    Value::list(v.iter().map(f).collect())
}

fn matrix_cols(m: &[Value]) -> Option<usize> {
    let first = m.first()?.as_list()?.len();
    for row in m {
        let r = row.as_list()?;
        if r.len() != first || !is_num_vec(r) {
            return None;
        }
    }
    Some(first)
}

fn multiply(a: &Value, b: &Value) -> Value {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => Value::Number(x * y),
        (Value::Number(_), Value::Vector(v)) => map_vec(v, &|e| multiply(a, e)),
        (Value::Vector(v), Value::Number(_)) => map_vec(v, &|e| multiply(e, b)),
        (Value::Vector(l), Value::Vector(r)) => {
            let l_num = l.first().is_some_and(|e| matches!(e, Value::Number(_)));
            let r_num = r.first().is_some_and(|e| matches!(e, Value::Number(_)));
            match (l_num, r_num) {
                (true, true) => dot(l, r),
                (true, false) => {
                    // vector * matrix
                    match matrix_cols(r) {
                        Some(cols) if is_num_vec(l) && l.len() == r.len() => Value::list(
                            (0..cols)
                                .map(|j| {
                                    Value::Number(
                                        l.iter()
                                            .zip(r.iter())
                                            .map(|(x, row)| x.as_f64().unwrap_or(0.0) * row.index(&Value::Number(j as f64)).as_f64().unwrap_or(0.0))
                                            .sum(),
                                    )
                                })
                                .collect(),
                        ),
                        _ => Value::Undef,
                    }
                }
                (false, true) => match matrix_cols(l) {
                    // matrix * vector
                    Some(cols) if cols == r.len() && is_num_vec(r) => {
                        Value::list(l.iter().map(|row| dot(row.as_list().unwrap_or(&[]), r)).collect())
                    }
                    _ => Value::Undef,
                },
                (false, false) => match (matrix_cols(l), matrix_cols(r)) {
                    (Some(lc), Some(rc)) if lc == r.len() => Value::list(
                        l.iter()
                            .map(|row| {
                                let row = row.as_list().unwrap_or(&[]);
                                Value::list(
                                    (0..rc)
                                        .map(|j| {
                                            Value::Number(
                                                row.iter()
                                                    .zip(r.iter())
                                                    .map(|(x, rrow)| {
                                                        x.as_f64().unwrap_or(0.0)
                                                            * rrow.index(&Value::Number(j as f64)).as_f64().unwrap_or(0.0)
                                                    })
                                                    .sum(),
                                            )
                                        })
                                        .collect(),
                                )
                            })
                            .collect(),
                    ),
                    _ => Value::Undef,
                },
            }
        }
        _ => Value::Undef,
    }
}

fn add_sub(a: &Value, b: &Value, sign: f64) -> Value {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => Value::Number(x + sign * y),
        (Value::Vector(l), Value::Vector(r)) => elementwise(l, r, |x, y| add_sub(x, y, sign)),
        _ => Value::Undef,
    }
}

fn divide(a: &Value, b: &Value) -> Value {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => Value::Number(x / y),
        (Value::Vector(v), Value::Number(_)) => map_vec(v, &|e| divide(e, b)),
        (Value::Number(_), Value::Vector(v)) => map_vec(v, &|e| divide(a, e)),
        _ => Value::Undef,
    }
}

fn compare(a: &Value, b: &Value) -> Option<std::cmp::Ordering> {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => x.partial_cmp(y),
        (Value::String(x), Value::String(y)) => Some(x.cmp(y)),
        (Value::Bool(x), Value::Bool(y)) => Some(x.cmp(y)),
        _ => None,
    }
}

/// Applies a binary operator (not `&&`/`||`, which short-circuit in the evaluator).
pub fn binary(op: BinOp, a: &Value, b: &Value) -> Value {
    use std::cmp::Ordering::*;
    match op {
        BinOp::Add => add_sub(a, b, 1.0),
        BinOp::Sub => add_sub(a, b, -1.0),
        BinOp::Mul => multiply(a, b),
        BinOp::Div => divide(a, b),
        BinOp::Mod => match (a, b) {
            (Value::Number(x), Value::Number(y)) => Value::Number(x % y),
            _ => Value::Undef,
        },
        BinOp::Pow => match (a, b) {
            (Value::Number(x), Value::Number(y)) => Value::Number(x.powf(*y)),
            _ => Value::Undef,
        },
        BinOp::Eq => Value::Bool(a == b),
        BinOp::Ne => Value::Bool(a != b),
        BinOp::Lt => compare(a, b).map_or(Value::Undef, |o| Value::Bool(o == Less)),
        BinOp::Le => compare(a, b).map_or(Value::Undef, |o| Value::Bool(o != Greater)),
        BinOp::Gt => compare(a, b).map_or(Value::Undef, |o| Value::Bool(o == Greater)),
        BinOp::Ge => compare(a, b).map_or(Value::Undef, |o| Value::Bool(o != Less)),
        BinOp::And => Value::Bool(a.truthy() && b.truthy()),
        BinOp::Or => Value::Bool(a.truthy() || b.truthy()),
    }
}

/// Unary minus (numbers and vectors, recursively).
pub fn negate(a: &Value) -> Value {
    match a {
        Value::Number(x) => Value::Number(-x),
        Value::Vector(v) => map_vec(v, &negate),
        _ => Value::Undef,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn n(x: f64) -> Value {
        Value::Number(x)
    }
    fn v(xs: &[f64]) -> Value {
        Value::list(xs.iter().map(|x| n(*x)).collect())
    }

    #[test]
    fn numbers_print_like_openscad_echo() {
        let cases = [
            (1.0 / 3.0, "0.333333"),
            (-0.0, "0"),
            (1e-7, "1e-7"),
            (1e6, "1e+6"),
            (123456.0, "123456"),
            (1234567.0, "1.23457e+6"),
            (100000.5, "100001"),
            (0.1 + 0.2, "0.3"),
            (2.5e20, "2.5e+20"),
            (0.0001234, "0.0001234"),
            (0.000012345, "0.000012345"),
            (1e-6, "1e-6"),
            (999999.5, "1e+6"),
            (99999.95, "99999.9"),
            (-12.5, "-12.5"),
        ];
        for (x, s) in cases {
            assert_eq!(format_number(x), s, "{x}");
        }
    }

    #[test]
    fn vector_products_follow_linear_algebra() {
        let m = Value::list(vec![v(&[1.0, 2.0]), v(&[3.0, 4.0])]);
        assert_eq!(binary(BinOp::Mul, &v(&[1.0, 2.0]), &v(&[3.0, 4.0])), n(11.0));
        assert_eq!(binary(BinOp::Mul, &m, &v(&[1.0, 1.0])), v(&[3.0, 7.0]));
        assert_eq!(binary(BinOp::Mul, &v(&[1.0, 1.0]), &m), v(&[4.0, 6.0]));
        let mm = binary(BinOp::Mul, &m, &m);
        assert_eq!(mm, Value::list(vec![v(&[7.0, 10.0]), v(&[15.0, 22.0])]));
        assert_eq!(binary(BinOp::Mul, &v(&[1.0, 2.0]), &v(&[3.0])), Value::Undef);
    }

    #[test]
    fn ranges_count_inclusively_and_stop_on_wrong_direction() {
        let r = Value::Range { start: 0.0, step: 0.1, end: 0.3 };
        assert_eq!(r.range_values().len(), 4);
        assert!(Value::Range { start: 0.0, step: 1.0, end: -3.0 }.range_values().is_empty());
    }
}
