//! Mechanical holders for structured objects: the six holder types, their tables, grip
//! interpolation and parameter optimisation.

pub mod checks;
pub mod fit;
pub mod grip_model;
pub mod optimize;
pub mod placement;
pub mod rbf;
pub mod sides;
pub mod table;
pub mod volume;

use serde::{Deserialize, Serialize};

/// The six mechanical holder types of the method. The OpenSCAD module of each lives in
/// `scad/holders/<name>.scad`, its tables in `data/`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum HolderKind {
    /// A C-shaped ring that snaps over a pipe (4 design parameters).
    SnapPipeClamp,
    /// A split ring closed by a cam lever (3).
    CamPipeClamp,
    /// A saddle tied to a pipe by a strap (1).
    StrapPipeClamp,
    /// A U-shaped clip that snaps over a rectangular bar (4).
    SnapBoxClamp,
    /// A C-clamp closed by a toggle over a board edge (3).
    ToggleClamp,
    /// A suction cup on a flat surface (3).
    SuctionCup,
}

impl HolderKind {
    /// Every holder type, in a fixed order.
    pub const ALL: [HolderKind; 6] = [
        HolderKind::SnapPipeClamp,
        HolderKind::CamPipeClamp,
        HolderKind::StrapPipeClamp,
        HolderKind::SnapBoxClamp,
        HolderKind::ToggleClamp,
        HolderKind::SuctionCup,
    ];

    /// The snake_case name used in job files, data files and .scad module names.
    pub fn name(self) -> &'static str {
        match self {
            HolderKind::SnapPipeClamp => "snap_pipe_clamp",
            HolderKind::CamPipeClamp => "cam_pipe_clamp",
            HolderKind::StrapPipeClamp => "strap_pipe_clamp",
            HolderKind::SnapBoxClamp => "snap_box_clamp",
            HolderKind::ToggleClamp => "toggle_clamp",
            HolderKind::SuctionCup => "suction_cup",
        }
    }

    /// Looks a type up by its snake_case name.
    pub fn from_name(name: &str) -> Option<HolderKind> {
        HolderKind::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// True when holder `kind` can grip a labelled shape of type `shape_type` (job-file name),
/// as listed in `data/holders.toml` (`applies_to`).
pub fn applies_to(kind: HolderKind, shape_type: &str) -> bool {
    table::spec(kind).applies_to.iter().any(|s| shape_type_str(*s) == shape_type)
}

/// The job-file name of a table shape type.
pub fn shape_type_str(t: table::ShapeType) -> &'static str {
    match t {
        table::ShapeType::Cylinder => "cylinder",
        table::ShapeType::RectPrism => "rect_prism",
        table::ShapeType::BoxEdge => "box_edge",
        table::ShapeType::Plane => "plane",
    }
}

/// The shape field name (`diameter`, `width`, `height`, `thickness`) feeding a fit argument.
pub fn shape_field_str(f: table::ShapeField) -> &'static str {
    match f {
        table::ShapeField::Diameter => "diameter",
        table::ShapeField::Width => "width",
        table::ShapeField::Height => "height",
        table::ShapeField::Thickness => "thickness",
    }
}
