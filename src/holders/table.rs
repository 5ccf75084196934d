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

/// How a hardware size follows from the holder's arguments: `constant + Σ per[name] · value`,
/// then rounded to a stock size (the next larger one, or the next smaller with
/// `round = "down"`) or to a multiple of `step`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SizeRule {
    /// Fixed part (mm).
    #[serde(default)]
    pub constant: f64,
    /// Coefficient per module argument (fit or parameter name).
    #[serde(default)]
    pub per: std::collections::BTreeMap<String, f64>,
    /// Sizes sold (mm), ascending.
    #[serde(default)]
    pub stock: Vec<f64>,
    /// Round to a multiple of this (mm) when there is no stock list.
    pub step: Option<f64>,
    /// `"up"` (default) or `"down"`.
    #[serde(default)]
    pub round: Rounding,
}

/// Which way a size is rounded to stock.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Rounding {
    /// The next size at least as large (a screw long enough).
    #[default]
    Up,
    /// The next size at most as large (a nut that fits in its bore).
    Down,
}

/// Why a hardware size could not be worked out.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SizeError {
    /// The rule names an argument the holder does not have.
    #[error("the size rule uses '{0}', which is not an argument of the holder; fix data/holders.toml")]
    UnknownArgument(String),
    /// No stock size fits.
    #[error("{needed:.1} mm is outside the stock sizes {stock:?}; add a size to data/holders.toml")]
    NoStock {
        /// The size the rule gives (mm).
        needed: f64,
        /// The stock list.
        stock: Vec<f64>,
    },
}

impl SizeRule {
    /// The size (mm) for the holder's arguments `(name, value)`.
    pub fn size_mm(&self, args: &[(String, f64)]) -> Result<f64, SizeError> {
        let mut x = self.constant;
        for (name, k) in &self.per {
            let v = args.iter().find(|(n, _)| n == name).map(|a| a.1).ok_or_else(|| SizeError::UnknownArgument(name.clone()))?;
            x += k * v;
        }
        let eps = 1e-9;
        if !self.stock.is_empty() {
            let pick = match self.round {
                Rounding::Up => self.stock.iter().copied().find(|&s| s >= x - eps),
                Rounding::Down => self.stock.iter().rev().copied().find(|&s| s <= x + eps),
            };
            return pick.ok_or(SizeError::NoStock { needed: x, stock: self.stock.clone() });
        }
        Ok(match (self.step, self.round) {
            (Some(st), Rounding::Up) if st > 0.0 => (x / st - eps).ceil() * st,
            (Some(st), Rounding::Down) if st > 0.0 => (x / st + eps).floor() * st,
            _ => x,
        })
    }
}

/// Something to buy to assemble a holder (`[[holder.hardware]]`).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HardwareSpec {
    /// What it is, e.g. `M3 socket head cap screw (ISO 4762)`.
    pub item: String,
    /// How many per holder.
    pub qty: u32,
    /// Its length, when it has one to choose.
    pub length_mm: Option<SizeRule>,
    /// Its width, when it has one to choose.
    pub width_mm: Option<SizeRule>,
    /// Where it goes.
    pub doc: String,
}

/// A body the module draws that is printed separately (`[[holder.body]]`).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodySpec {
    /// Short name, e.g. `lever` (the part is called `<kind>_<name>`).
    pub name: String,
    /// What it is and how to print it.
    pub doc: String,
    /// Its material when not the holder's.
    pub material: Option<String>,
}

/// A printing material (`[[material]]`).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    /// Name as shown to the user and written into 3MF files.
    pub name: String,
    /// Density, g/cm³.
    pub density_g_cm3: f64,
    /// When to use it.
    pub doc: String,
}

/// What printing and assembling a holder needs, from `data/holders.toml`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PrintData {
    /// The material its printed bodies need, when not the job's.
    pub material: Option<String>,
    /// Separately printed bodies after the main one, largest first.
    pub bodies: Vec<BodySpec>,
    /// Hardware to buy.
    pub hardware: Vec<HardwareSpec>,
}

#[derive(Deserialize)]
struct RawPrintFile {
    holder: Vec<RawPrintHolder>,
    #[serde(default)]
    material: Vec<MaterialSpec>,
}

#[derive(Deserialize)]
struct RawPrintHolder {
    kind: HolderKind,
    material: Option<String>,
    #[serde(default)]
    body: Vec<BodySpec>,
    #[serde(default)]
    hardware: Vec<HardwareSpec>,
}

/// Why the print data of the table is unusable.
#[derive(Debug, thiserror::Error)]
pub enum PrintDataError {
    /// The TOML text does not parse into the expected layout.
    #[error("holder table print data: {0}; compare with data/holders.toml")]
    Toml(#[from] toml::de::Error),
    /// A holder or body names a material the `[[material]]` list lacks.
    #[error("holder table: {owner} needs material '{material}', which no [[material]] defines")]
    UnknownMaterial {
        /// The holder (or holder body).
        owner: String,
        /// The material named.
        material: String,
    },
    /// A material's density is not a positive number.
    #[error("holder table: material '{0}' needs a positive density_g_cm3")]
    BadDensity(String),
}

/// Parses the print data (materials, bodies, hardware) of every holder from a table, in
/// [`HolderKind::ALL`] order, and the material list; checks every material named exists.
pub fn parse_print_data(toml_text: &str) -> Result<(Vec<PrintData>, Vec<MaterialSpec>), PrintDataError> {
    let raw: RawPrintFile = toml::from_str(toml_text)?;
    for m in &raw.material {
        if !(m.density_g_cm3.is_finite() && m.density_g_cm3 > 0.0) {
            return Err(PrintDataError::BadDensity(m.name.clone()));
        }
    }
    let known = |owner: String, m: &Option<String>| -> Result<(), PrintDataError> {
        match m {
            Some(name) if !raw.material.iter().any(|x| &x.name == name) => {
                Err(PrintDataError::UnknownMaterial { owner, material: name.clone() })
            }
            _ => Ok(()),
        }
    };
    let mut out = Vec::new();
    for kind in HolderKind::ALL {
        let Some(h) = raw.holder.iter().find(|h| h.kind == kind) else {
            out.push(PrintData::default());
            continue;
        };
        known(kind.name().to_string(), &h.material)?;
        for b in &h.body {
            known(format!("{} {}", kind.name(), b.name), &b.material)?;
        }
        out.push(PrintData { material: h.material.clone(), bodies: h.body.clone(), hardware: h.hardware.clone() });
    }
    Ok((out, raw.material))
}

fn embedded_print_data() -> &'static (Vec<PrintData>, Vec<MaterialSpec>) {
    static DATA: OnceLock<(Vec<PrintData>, Vec<MaterialSpec>)> = OnceLock::new();
    DATA.get_or_init(|| parse_print_data(HOLDERS_TOML).expect("the embedded data/holders.toml print data is checked by tests and must parse"))
}

/// The embedded print data of a holder type: its material, separate bodies and hardware.
pub fn print_data(kind: HolderKind) -> &'static PrintData {
    &embedded_print_data().0[HolderKind::ALL.iter().position(|k| *k == kind).expect("every kind is in HolderKind::ALL")]
}

/// The embedded material list (`[[material]]`).
pub fn materials() -> &'static [MaterialSpec] {
    &embedded_print_data().1
}

/// A material of the embedded list by name.
pub fn material(name: &str) -> Option<&'static MaterialSpec> {
    materials().iter().find(|m| m.name == name)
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

#[cfg(test)]
mod tests {
    use super::*;

    fn args(list: &[(&str, f64)]) -> Vec<(String, f64)> {
        list.iter().map(|(n, v)| (n.to_string(), *v)).collect()
    }

    #[test]
    fn the_embedded_print_data_names_the_hardware_the_holders_need() {
        let toggle = print_data(HolderKind::ToggleClamp);
        assert!(toggle.hardware.iter().any(|h| h.item.contains("M3") && h.item.contains("screw")));
        assert_eq!(toggle.bodies.iter().map(|b| b.name.as_str()).collect::<Vec<_>>(), ["lever"]);
        let cam = print_data(HolderKind::CamPipeClamp);
        assert!(cam.hardware.iter().any(|h| h.item.contains("M4") && h.item.contains("screw")));
        assert!(print_data(HolderKind::StrapPipeClamp).hardware.iter().any(|h| h.item.contains("strap")));
        let cup = print_data(HolderKind::SuctionCup);
        assert_eq!(cup.material.as_deref(), Some("TPU 95A"));
        assert!(material("TPU 95A").is_some() && material("PLA").is_some());
        assert!(print_data(HolderKind::SnapPipeClamp).hardware.is_empty());
    }

    #[test]
    fn sizes_round_to_stock_and_steps() {
        let toggle = print_data(HolderKind::ToggleClamp);
        let screw = toggle.hardware[0].length_mm.as_ref().unwrap();
        // width 12 + 5 = 17 -> the next stock length, 20 mm.
        assert_eq!(screw.size_mm(&args(&[("board_t", 18.0), ("jaw_t", 5.0), ("width", 12.0), ("reach", 25.0)])), Ok(20.0));
        assert_eq!(screw.size_mm(&args(&[("width", 11.0)])), Ok(16.0));
        assert!(matches!(screw.size_mm(&args(&[("width", 60.0)])), Err(SizeError::NoStock { .. })));
        assert_eq!(screw.size_mm(&args(&[("jaw_t", 5.0)])), Err(SizeError::UnknownArgument("width".into())));
        let nut = print_data(HolderKind::CamPipeClamp).hardware[1].length_mm.as_ref().unwrap();
        // A 9 mm lever takes an 8 mm barrel nut, an 11 mm one a 10 mm nut.
        assert_eq!(nut.size_mm(&args(&[("wall_t", 2.0)])), Ok(8.0));
        assert_eq!(nut.size_mm(&args(&[("wall_t", 3.0)])), Ok(10.0));
        let strap = print_data(HolderKind::StrapPipeClamp).hardware[0].length_mm.as_ref().unwrap();
        // pi * 25.4 + 90 = 169.8 -> 170 mm.
        assert_eq!(strap.size_mm(&args(&[("pipe_d", 25.4), ("strap_w", 20.0)])), Ok(170.0));
    }

    #[test]
    fn an_unknown_material_is_refused_by_name() {
        let text = HOLDERS_TOML.replace("material = \"TPU 95A\"\n", "material = \"rubber\"\n");
        let e = parse_print_data(&text).unwrap_err().to_string();
        assert!(e.contains("suction_cup") && e.contains("rubber"), "{e}");
    }
}
