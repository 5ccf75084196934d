//! Holder parameter and grip-strength tables loaded from `data/`.
//!
//! `data/holders.toml` holds, once, every holder's fit arguments and design parameters (names,
//! units, bounds, steps, defaults, docs); `data/grip/<kind>.csv` its grip samples. Both are
//! embedded with `include_str!`, so the binary works anywhere, and the `.scad` library is
//! embedded too ([`library_files`]) so it can be written next to the outputs.

use super::HolderKind;
use serde::Deserialize;
use std::sync::OnceLock;

/// What went wrong reading a holder table.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    /// The TOML text does not parse or does not have the expected fields.
    #[error("holder table is not valid TOML for the expected layout: {0}; compare with data/holders.toml")]
    Toml(#[from] toml::de::Error),
    /// The table has no entry for a holder.
    #[error("holder table has no [[holder]] with kind = \"{0}\"; add one")]
    Missing(&'static str),
    /// A parameter's bounds or default are inconsistent.
    #[error("holder {kind}: {name} needs min <= default <= max and step > 0 (got min {min}, default {default}, max {max}, step {step})")]
    Bounds {
        /// Holder name.
        kind: String,
        /// Parameter name.
        name: String,
        /// Lower bound.
        min: f64,
        /// Default.
        default: f64,
        /// Upper bound.
        max: f64,
        /// Step.
        step: f64,
    },
    /// A grip CSV line is malformed.
    #[error("grip table {kind}, line {line}: {message}")]
    Csv {
        /// Holder name.
        kind: String,
        /// 1-based line number in the CSV text.
        line: usize,
        /// What is wrong and how to fix it.
        message: String,
    },
}

/// A kind of structured shape a holder can grip.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShapeType {
    /// A cylinder (pipe, handlebar, rod).
    Cylinder,
    /// A rectangular prism (bar, rail).
    RectPrism,
    /// The edge of a board (table top, shelf).
    BoxEdge,
    /// A flat surface (window, tile).
    Plane,
}

/// The field of a shape that feeds a fit argument.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShapeField {
    /// Cylinder diameter.
    Diameter,
    /// Cross-section width (local x of the holder).
    Width,
    /// Cross-section height (local y of the holder).
    Height,
    /// Board thickness.
    Thickness,
}

/// A fit argument: a value the module takes from the target shape.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct FitSpec {
    /// Argument name in the `.scad` module.
    pub name: String,
    /// Unit (`mm`).
    pub unit: String,
    /// Which shape field supplies it.
    pub from: ShapeField,
    /// Smallest value the module accepts.
    pub min: f64,
    /// Largest value the module accepts.
    pub max: f64,
}

/// A design parameter the optimiser chooses.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct ParamSpec {
    /// Argument name in the `.scad` module and column name in the grip CSV.
    pub name: String,
    /// Unit (`mm` or `deg`).
    pub unit: String,
    /// Lower bound (for walls: the minimum printable thickness).
    pub min: f64,
    /// Upper bound.
    pub max: f64,
    /// Useful resolution (Customizer slider step).
    pub step: f64,
    /// Default value (as in the module's signature).
    pub default: f64,
    /// One-line description.
    pub doc: String,
}

/// Grip samples: inputs (fit values then parameters, in table order) and the minimum force
/// and torque that move the held object relative to the holder.
#[derive(Clone, Debug, PartialEq)]
pub struct GripTable {
    /// Column names of the inputs: fit names, then parameter names.
    pub inputs: Vec<String>,
    /// One row of input values per sample (`points.len()` by `inputs.len()`).
    pub points: Vec<Vec<f64>>,
    /// Minimum force in N per sample.
    pub force_n: Vec<f64>,
    /// Minimum torque in N·m per sample.
    pub torque_nm: Vec<f64>,
}

impl GripTable {
    /// Parses grip CSV text whose header must be `inputs` followed by `force_n,torque_nm`.
    /// Lines starting with `#` are comments. Every value must be a finite number and the
    /// force and torque non-negative.
    pub fn from_csv(kind: &str, inputs: &[String], text: &str) -> Result<GripTable, TableError> {
        let err = |line: usize, message: String| TableError::Csv { kind: kind.to_string(), line, message };
        let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
        let (hl, header) = lines.next().ok_or_else(|| err(1, "no header line; write the column names first".into()))?;
        let cols: Vec<&str> = header.split(',').map(str::trim).collect();
        let mut want: Vec<&str> = inputs.iter().map(String::as_str).collect();
        want.extend(["force_n", "torque_nm"]);
        if cols != want {
            return Err(err(hl + 1, format!("header is {cols:?}, expected {want:?}")));
        }
        let mut table = GripTable { inputs: inputs.to_vec(), points: Vec::new(), force_n: Vec::new(), torque_nm: Vec::new() };
        for (i, line) in lines {
            let vals: Result<Vec<f64>, _> = line.split(',').map(|v| v.trim().parse::<f64>()).collect();
            let vals = vals.map_err(|e| err(i + 1, format!("not a number ({e}) in {line:?}")))?;
            if vals.len() != want.len() {
                return Err(err(i + 1, format!("{} values, expected {}", vals.len(), want.len())));
            }
            if vals.iter().any(|v| !v.is_finite()) {
                return Err(err(i + 1, "values must be finite".into()));
            }
            let (f, t) = (vals[inputs.len()], vals[inputs.len() + 1]);
            if f < 0.0 || t < 0.0 {
                return Err(err(i + 1, "force_n and torque_nm must be >= 0".into()));
            }
            table.points.push(vals[..inputs.len()].to_vec());
            table.force_n.push(f);
            table.torque_nm.push(t);
        }
        if table.points.is_empty() {
            return Err(err(hl + 1, "no data rows after the header".into()));
        }
        Ok(table)
    }
}

/// Everything known about one holder type.
#[derive(Clone, Debug, PartialEq)]
pub struct HolderSpec {
    /// The holder type.
    pub kind: HolderKind,
    /// One-line description.
    pub doc: String,
    /// Shape types it can grip.
    pub applies_to: Vec<ShapeType>,
    /// Fit arguments, in module order.
    pub fit: Vec<FitSpec>,
    /// Design parameters, in module order (after the fit arguments).
    pub params: Vec<ParamSpec>,
    /// Grip samples.
    pub grip: GripTable,
}

impl HolderSpec {
    /// Fit names then parameter names: the module's arguments (before `fn`) and the CSV inputs.
    pub fn argument_names(&self) -> Vec<String> {
        self.fit.iter().map(|f| f.name.clone()).chain(self.params.iter().map(|p| p.name.clone())).collect()
    }

    /// The parameters' default values, in order.
    pub fn defaults(&self) -> Vec<f64> {
        self.params.iter().map(|p| p.default).collect()
    }
}

#[derive(Deserialize)]
struct RawFile {
    holder: Vec<RawHolder>,
}

#[derive(Deserialize)]
struct RawHolder {
    kind: HolderKind,
    doc: String,
    applies_to: Vec<ShapeType>,
    fit: Vec<FitSpec>,
    #[serde(default)]
    param: Vec<ParamSpec>,
}

/// The embedded parameter table (`data/holders.toml`).
pub const HOLDERS_TOML: &str = include_str!("../../data/holders.toml");

/// The embedded grip CSV of a holder (`data/grip/<kind>.csv`).
pub fn grip_csv(kind: HolderKind) -> &'static str {
    match kind {
        HolderKind::SnapPipeClamp => include_str!("../../data/grip/snap_pipe_clamp.csv"),
        HolderKind::CamPipeClamp => include_str!("../../data/grip/cam_pipe_clamp.csv"),
        HolderKind::StrapPipeClamp => include_str!("../../data/grip/strap_pipe_clamp.csv"),
        HolderKind::SnapBoxClamp => include_str!("../../data/grip/snap_box_clamp.csv"),
        HolderKind::ToggleClamp => include_str!("../../data/grip/toggle_clamp.csv"),
        HolderKind::SuctionCup => include_str!("../../data/grip/suction_cup.csv"),
    }
}

/// Fit and parameter specs of `kind` from a parameter table (no grip data), bounds checked.
pub fn parameters(toml_text: &str, kind: HolderKind) -> Result<(String, Vec<ShapeType>, Vec<FitSpec>, Vec<ParamSpec>), TableError> {
    let raw: RawFile = toml::from_str(toml_text)?;
    let h = raw.holder.into_iter().find(|h| h.kind == kind).ok_or(TableError::Missing(kind.name()))?;
    let bad = |name: &str, min: f64, default: f64, max: f64, step: f64| TableError::Bounds {
        kind: kind.name().into(),
        name: name.into(),
        min,
        default,
        max,
        step,
    };
    for p in &h.param {
        if !(p.min <= p.default && p.default <= p.max && p.step > 0.0) {
            return Err(bad(&p.name, p.min, p.default, p.max, p.step));
        }
    }
    for f in &h.fit {
        if !(f.min < f.max) {
            return Err(bad(&f.name, f.min, f.min, f.max, 1.0));
        }
    }
    Ok((h.doc, h.applies_to, h.fit, h.param))
}

/// Parses a parameter table and grip CSVs into one [`HolderSpec`] per kind (in
/// [`HolderKind::ALL`] order). `csv` gives the grip CSV text of a kind.
pub fn load(toml_text: &str, csv: impl Fn(HolderKind) -> String) -> Result<Vec<HolderSpec>, TableError> {
    HolderKind::ALL
        .into_iter()
        .map(|kind| {
            let (doc, applies_to, fit, params) = parameters(toml_text, kind)?;
            let inputs: Vec<String> = fit.iter().map(|f| f.name.clone()).chain(params.iter().map(|p| p.name.clone())).collect();
            let grip = GripTable::from_csv(kind.name(), &inputs, &csv(kind))?;
            Ok(HolderSpec { kind, doc, applies_to, fit, params, grip })
        })
        .collect()
}

/// The embedded specification of a holder type (parsed once).
pub fn spec(kind: HolderKind) -> &'static HolderSpec {
    static SPECS: OnceLock<Vec<HolderSpec>> = OnceLock::new();
    let specs = SPECS.get_or_init(|| {
        load(HOLDERS_TOML, |k| grip_csv(k).to_string())
            .expect("the embedded data/holders.toml and data/grip/*.csv are checked by tests and must parse")
    });
    &specs[HolderKind::ALL.iter().position(|k| *k == kind).expect("every kind is in HolderKind::ALL")]
}

/// The OpenSCAD holder library as `(relative path, source)`, e.g.
/// `("holders/snap_pipe_clamp.scad", ...)` and `("rod.scad", ...)`, for copying next to outputs.
pub fn library_files() -> Vec<(&'static str, &'static str)> {
    vec![
        ("holders/snap_pipe_clamp.scad", include_str!("../../scad/holders/snap_pipe_clamp.scad")),
        ("holders/cam_pipe_clamp.scad", include_str!("../../scad/holders/cam_pipe_clamp.scad")),
        ("holders/strap_pipe_clamp.scad", include_str!("../../scad/holders/strap_pipe_clamp.scad")),
        ("holders/snap_box_clamp.scad", include_str!("../../scad/holders/snap_box_clamp.scad")),
        ("holders/toggle_clamp.scad", include_str!("../../scad/holders/toggle_clamp.scad")),
        ("holders/suction_cup.scad", include_str!("../../scad/holders/suction_cup.scad")),
        ("rod.scad", include_str!("../../scad/rod.scad")),
    ]
}
