//! Built-in functions (math in degrees, list and string helpers, type tests, `rands`, version).

use super::error::Loc;
use super::eval::{Args, Evaluator};
use super::rng::Mt19937;
use super::value::Value;

/// Built-in functions of OpenSCAD that the embedded evaluator refuses with an error.
pub const UNSUPPORTED: [&str; 3] = ["parent_module", "textmetrics", "fontmetrics"];

const NAMES: [&str; 39] = [
    "abs", "sign", "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "floor", "ceil", "round", "sqrt", "pow", "exp",
    "ln", "log", "min", "max", "norm", "cross", "len", "concat", "lookup", "str", "chr", "ord", "search", "is_undef",
    "is_num", "is_bool", "is_string", "is_list", "is_function", "rands", "version", "version_num", "exp", "sqrt",
];

/// True when `name` is a built-in function.
pub fn is_builtin(name: &str) -> bool {
    NAMES.contains(&name)
}

/// Normalises degrees to [0, 360).
fn norm_deg(x: f64) -> f64 {
    if (0.0..360.0).contains(&x) {
        x
    } else {
        let r = x % 360.0;
        if r < 0.0 {
            r + 360.0
        } else {
            r
        }
    }
}

/// Sine of degrees, exact at multiples of 30 and 45 (as OpenSCAD's `sin_degrees`).
pub fn sin_deg(x: f64) -> f64 {
    if !x.is_finite() {
        return f64::NAN;
    }
    let mut x = norm_deg(x);
    let oppose = x >= 180.0;
    if oppose {
        x -= 180.0;
    }
    if x > 90.0 {
        x = 180.0 - x;
    }
    let s = if x < 45.0 {
        if x == 30.0 {
            0.5
        } else {
            x.to_radians().sin()
        }
    } else if x == 45.0 {
        std::f64::consts::FRAC_1_SQRT_2
    } else if x == 60.0 {
        3f64.sqrt() / 2.0
    } else {
        (90.0 - x).to_radians().cos()
    };
    if oppose {
        -s
    } else {
        s
    }
}

/// Cosine of degrees, exact at multiples of 30 and 45 (as OpenSCAD's `cos_degrees`).
pub fn cos_deg(x: f64) -> f64 {
    if !x.is_finite() {
        return f64::NAN;
    }
    let mut x = norm_deg(x);
    let mut oppose = x >= 180.0;
    if oppose {
        x -= 180.0;
    }
    if x > 90.0 {
        x = 180.0 - x;
        oppose = !oppose;
    }
    let c = if x > 45.0 {
        if x == 60.0 {
            0.5
        } else {
            (90.0 - x).to_radians().sin()
        }
    } else if x == 45.0 {
        std::f64::consts::FRAC_1_SQRT_2
    } else if x == 30.0 {
        3f64.sqrt() / 2.0
    } else {
        x.to_radians().cos()
    };
    if oppose {
        -c
    } else {
        c
    }
}

fn num_list(v: &Value) -> Option<Vec<f64>> {
    v.as_numbers()
}

fn search(needle: &Value, hay: &Value, max: usize, col: usize) -> Value {
    // (whole element, its `index_col_num` column)
    let items: Vec<(Value, Value)> = match hay {
        Value::String(s) => s.chars().map(|c| Value::String(c.to_string())).map(|c| (c.clone(), c)).collect(),
        Value::Vector(v) => v
            .iter()
            .map(|e| (e.clone(), if let Value::Vector(_) = e { e.index(&Value::Number(col as f64)) } else { e.clone() }))
            .collect(),
        _ => return Value::list(Vec::new()),
    };
    // A vector key matches a whole element (OpenSCAD's rule), anything else the column.
    let find = |key: &Value| -> Vec<Value> {
        let mut hits = Vec::new();
        for (i, (whole, it)) in items.iter().enumerate() {
            if it == key || (matches!(key, Value::Vector(_)) && whole == key) {
                hits.push(Value::Number(i as f64));
                if max > 0 && hits.len() == max {
                    break;
                }
            }
        }
        hits
    };
    match needle {
        Value::String(s) => {
            let mut out = Vec::new();
            for c in s.chars() {
                let hits = find(&Value::String(c.to_string()));
                if max == 1 {
                    out.extend(hits.into_iter().next());
                } else {
                    out.push(Value::list(hits));
                }
            }
            Value::list(out)
        }
        Value::Vector(v) => Value::list(
            v.iter()
                .map(|e| {
                    let hits = find(e);
                    if max == 1 && !hits.is_empty() {
                        hits[0].clone()
                    } else {
                        Value::list(hits)
                    }
                })
                .collect(),
        ),
        other => Value::list(find(other)),
    }
}

fn lookup(key: f64, table: &Value) -> Value {
    let Some(rows) = table.as_list() else { return Value::Undef };
    let mut low: Option<(f64, f64)> = None;
    let mut high: Option<(f64, f64)> = None;
    for r in rows {
        let Some([k, v]) = r.as_numbers().and_then(|n| <[f64; 2]>::try_from(n).ok()) else { continue };
        if k <= key && low.is_none_or(|(lk, _)| k > lk) {
            low = Some((k, v));
        }
        if k >= key && high.is_none_or(|(hk, _)| k < hk) {
            high = Some((k, v));
        }
    }
    match (low, high) {
        (None, None) => Value::Undef,
        (Some((_, v)), None) | (None, Some((_, v))) => Value::Number(v),
        (Some((lk, lv)), Some((hk, hv))) => {
            if hk == lk {
                Value::Number(lv)
            } else {
                Value::Number(lv + (key - lk) / (hk - lk) * (hv - lv))
            }
        }
    }
}

fn chr_into(v: &Value, out: &mut String) {
    match v {
        Value::Number(n) => {
            // OpenSCAD truncates (chr(65.5) is "A") and drops 0, negatives and non-code points.
            if let Some(c) = (*n >= 1.0 && *n <= 1_114_111.0).then(|| char::from_u32(*n as u32)).flatten() {
                out.push(c);
            }
        }
        Value::Vector(items) => items.iter().for_each(|i| chr_into(i, out)),
        Value::Range { .. } => v.range_values().into_iter().for_each(|n| chr_into(&Value::Number(n), out)),
        _ => {}
    }
}

/// Calls built-in function `name` (which [`is_builtin`] accepted).
pub fn call(ev: &mut Evaluator, name: &str, a: &Args, loc: &Loc) -> Value {
    let pos: Vec<&Value> = a.positional().collect();
    let n = |i: usize| pos.get(i).and_then(|v| v.as_f64());
    let unary = |f: fn(f64) -> f64| n(0).map(|x| Value::Number(f(x)));
    let result: Option<Value> = match name {
        "abs" => unary(f64::abs),
        "sign" => unary(|x| if x > 0.0 { 1.0 } else if x < 0.0 { -1.0 } else { 0.0 }),
        "sin" => unary(sin_deg),
        "cos" => unary(cos_deg),
        "tan" => unary(|x| {
            let r = norm_deg(x);
            if r == 0.0 || r == 180.0 {
                0.0 * x.signum()
            } else if r == 45.0 || r == 225.0 {
                1.0
            } else if r == 135.0 || r == 315.0 {
                -1.0
            } else {
                x.to_radians().tan()
            }
        }),
        "asin" => unary(|x| x.asin().to_degrees()),
        "acos" => unary(|x| x.acos().to_degrees()),
        "atan" => unary(|x| x.atan().to_degrees()),
        "atan2" => n(0).zip(n(1)).map(|(y, x)| Value::Number(y.atan2(x).to_degrees())),
        "floor" => unary(f64::floor),
        "ceil" => unary(f64::ceil),
        "round" => unary(f64::round),
        "sqrt" => unary(f64::sqrt),
        "exp" => unary(f64::exp),
        "ln" => unary(f64::ln),
        "log" => match (n(0), n(1)) {
            (Some(b), Some(x)) => Some(Value::Number(x.ln() / b.ln())),
            (Some(x), None) => Some(Value::Number(x.log10())),
            _ => None,
        },
        "pow" => n(0).zip(n(1)).map(|(b, e)| Value::Number(b.powf(e))),
        "min" | "max" if pos.is_empty() => {
            ev.warn(format!("{name}() number of parameters does not match"), loc);
            return Value::Undef;
        }
        "min" | "max" => {
            let list: Option<Vec<f64>> = if pos.len() == 1 {
                match pos[0] {
                    Value::Vector(_) => num_list(pos[0]),
                    Value::Number(x) => Some(vec![*x]),
                    _ => None,
                }
            } else {
                pos.iter().map(|v| v.as_f64()).collect()
            };
            list.filter(|l| !l.is_empty()).map(|l| {
                let pick = if name == "min" { f64::min } else { f64::max };
                Value::Number(l.iter().copied().fold(l[0], pick))
            })
        }
        // OpenSCAD returns undef for a non-vector without a warning.
        "norm" => Some(
            pos.first()
                .and_then(|v| num_list(v))
                .map_or(Value::Undef, |l| Value::Number(l.iter().map(|x| x * x).sum::<f64>().sqrt())),
        ),
        "cross" => match (pos.first().and_then(|v| num_list(v)), pos.get(1).and_then(|v| num_list(v))) {
            (Some(u), Some(v)) if u.len() == 3 && v.len() == 3 => Some(Value::list(
                [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
                    .into_iter()
                    .map(Value::Number)
                    .collect(),
            )),
            (Some(u), Some(v)) if u.len() == 2 && v.len() == 2 => Some(Value::Number(u[0] * v[1] - u[1] * v[0])),
            _ => None,
        },
        "len" => match pos.first() {
            Some(Value::Vector(v)) => Some(Value::Number(v.len() as f64)),
            Some(Value::String(s)) => Some(Value::Number(s.chars().count() as f64)),
            _ => None,
        },
        "concat" if pos.iter().map(|v| v.as_list().map_or(1, |l| l.len())).sum::<usize>() > super::limits::MAX_LIST_ELEMENTS => {
            ev.warn(format!("concat() would make a list of more than {} elements", super::limits::MAX_LIST_ELEMENTS), loc);
            Some(Value::Undef)
        }
        "str" | "chr" if pos.iter().any(|v| v.printed_size_exceeds(super::limits::MAX_TEXT_CHARS)) => {
            ev.warn(format!("{name}() would make a string of more than {} characters", super::limits::MAX_TEXT_CHARS), loc);
            Some(Value::Undef)
        }
        "concat" => {
            let mut out = Vec::new();
            for v in &pos {
                match v {
                    Value::Vector(items) => out.extend(items.iter().cloned()),
                    other => out.push((*other).clone()),
                }
            }
            Some(Value::list(out))
        }
        "lookup" => n(0).map(|k| pos.get(1).map_or(Value::Undef, |t| lookup(k, t))),
        "str" => Some(Value::String(pos.iter().map(|v| v.to_str_string()).collect())),
        "chr" => {
            let mut s = String::new();
            pos.iter().for_each(|v| chr_into(v, &mut s));
            Some(Value::String(s))
        }
        // The code of the first character (OpenSCAD 2021.01 ignores the rest); "" is undef.
        "ord" => match pos.first() {
            Some(Value::String(s)) => Some(s.chars().next().map_or(Value::Undef, |c| Value::Number(c as u32 as f64))),
            _ => None,
        },
        "search" => {
            let max = a.get("num_returns_per_match", Some(2)).and_then(|v| v.as_f64()).unwrap_or(1.0).max(0.0) as usize;
            let col = a.get("index_col_num", Some(3)).and_then(|v| v.as_f64()).unwrap_or(0.0).max(0.0) as usize;
            match (pos.first(), pos.get(1)) {
                (Some(needle), Some(hay)) => Some(search(needle, hay, max, col)),
                _ => None,
            }
        }
        "is_undef" => Some(Value::Bool(matches!(pos.first(), None | Some(Value::Undef)))),
        "is_num" => Some(Value::Bool(matches!(pos.first(), Some(Value::Number(x)) if !x.is_nan()))),
        "is_bool" => Some(Value::Bool(matches!(pos.first(), Some(Value::Bool(_))))),
        "is_string" => Some(Value::Bool(matches!(pos.first(), Some(Value::String(_))))),
        "is_list" => Some(Value::Bool(matches!(pos.first(), Some(Value::Vector(_))))),
        "is_function" => Some(Value::Bool(matches!(pos.first(), Some(Value::Function(_))))),
        "rands" => match (n(0), n(1), n(2)) {
            (Some(lo), Some(hi), Some(count)) if count >= 0.0 && count.is_finite() => {
                let (lo, hi) = if hi < lo { (hi, lo) } else { (lo, hi) };
                let mut seeded = n(3).map(|s| Mt19937::new(s as i64 as u32));
                let count = (count as usize).min(10_000_000);
                let mut out = Vec::with_capacity(count);
                for _ in 0..count {
                    let g = seeded.as_mut().unwrap_or(&mut ev.rng);
                    out.push(Value::Number(if lo == hi { lo } else { g.uniform(lo, hi) }));
                }
                Some(Value::list(out))
            }
            _ => None,
        },
        "version" => Some(Value::list(vec![Value::Number(2021.0), Value::Number(1.0), Value::Number(0.0)])),
        "version_num" => Some(Value::Number(20210100.0)),
        _ => None,
    };
    match result {
        Some(v) => v,
        None => {
            if !matches!(name, "is_undef") {
                ev.warn(format!("{name}() parameter could not be converted"), loc);
            }
            Value::Undef
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn degree_trigonometry_is_exact_at_special_angles() {
        assert_eq!(sin_deg(180.0), 0.0);
        assert_eq!(cos_deg(90.0), 0.0);
        assert_eq!(sin_deg(30.0), 0.5);
        assert_eq!(cos_deg(-60.0), 0.5);
        assert_eq!(sin_deg(270.0), -1.0);
        assert!((sin_deg(10.0) - 10f64.to_radians().sin()).abs() < 1e-15);
    }
}
