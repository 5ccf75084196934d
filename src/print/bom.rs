//! The bill of materials of a candidate: the hardware its holders need (from
//! `data/holders.toml`, sized for the optimised arguments) and its printed parts with their
//! materials and masses.

use super::{HolderPlacement, PrintedPart};
use crate::holders::table;
use serde::{Deserialize, Serialize};

/// One line of the bill of materials.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BomLine {
    /// `hardware` (to buy) or `printed` (a part in `parts/`).
    pub kind: String,
    /// What it is.
    pub item: String,
    /// How many.
    pub qty: u32,
    /// Size to buy or print (e.g. `20 mm long`, `8 mm wide x 170 mm long`, `PLA, 8.5 g`).
    pub size: String,
    /// The holder (type on object) it belongs to, or the part's origin.
    pub used_for: String,
    /// Where it goes / how to print it.
    pub note: String,
}

/// Formats a size in mm without needless decimals (`20`, `8.5`).
fn mm(x: f64) -> String {
    let s = format!("{x:.1}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// Hardware lines for the holders, in holder order, sized from their arguments.
pub fn hardware_lines(holders: &[HolderPlacement], warnings: &mut Vec<String>) -> Vec<BomLine> {
    let mut out = Vec::new();
    for h in holders {
        let used_for = format!("{} on '{}'", h.kind.name(), h.object);
        for hw in &table::print_data(h.kind).hardware {
            let mut size = Vec::new();
            for (what, rule) in [("wide", &hw.width_mm), ("long", &hw.length_mm)] {
                let Some(rule) = rule else { continue };
                match rule.size_mm(&h.arguments) {
                    Ok(x) => size.push(format!("{} mm {what}", mm(x))),
                    Err(e) => {
                        warnings.push(format!("{used_for}: {}: {e}", hw.item));
                        size.push(format!("? mm {what}"));
                    }
                }
            }
            out.push(BomLine {
                kind: "hardware".into(),
                item: hw.item.clone(),
                qty: hw.qty,
                size: size.join(" x "),
                used_for: used_for.clone(),
                note: hw.doc.clone(),
            });
        }
    }
    out
}

/// Printed-part lines: one per part, with its material and mass.
pub fn printed_lines(parts: &[PrintedPart]) -> Vec<BomLine> {
    parts
        .iter()
        .map(|p| BomLine {
            kind: "printed".into(),
            item: format!("printed part {}", p.name),
            qty: 1,
            size: format!("{}, {:.1} g ({:.0} mm^3)", p.material, p.mass_g, p.volume_mm3),
            used_for: p.doc.clone(),
            note: format!(
                "{}{}",
                p.file,
                if p.needs_support { format!("; needs support under {:.0} mm^2", p.support_after.overhang_mm2) } else { "; no support needed".into() }
            ),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::holders::HolderKind;
    use nalgebra::Matrix4;

    #[test]
    fn a_toggle_clamp_needs_a_pivot_screw_sized_to_its_width_and_a_nut() {
        let h = HolderPlacement {
            object: "shelf".into(),
            kind: HolderKind::ToggleClamp,
            arguments: vec![("board_t".into(), 18.0), ("jaw_t".into(), 5.0), ("width".into(), 24.0), ("reach".into(), 25.0)],
            pose: Matrix4::identity(),
        };
        let mut w = Vec::new();
        let lines = hardware_lines(&[h], &mut w);
        assert!(w.is_empty(), "{w:?}");
        assert_eq!(lines.len(), 2);
        assert!(lines[0].item.contains("M3") && lines[0].size == "30 mm long", "{:?}", lines[0]);
        assert!(lines[1].item.contains("nut") && lines[1].size.is_empty());
        assert_eq!(lines[0].used_for, "toggle_clamp on 'shelf'");
    }

    #[test]
    fn a_strap_is_as_wide_as_the_tunnel_and_long_enough_to_go_round() {
        let h = HolderPlacement {
            object: "bar".into(),
            kind: HolderKind::StrapPipeClamp,
            arguments: vec![("pipe_d".into(), 40.0), ("strap_w".into(), 12.0)],
            pose: Matrix4::identity(),
        };
        let lines = hardware_lines(&[h], &mut Vec::new());
        // pi * 40 + 90 = 215.7 -> 220 mm.
        assert_eq!(lines[0].size, "12 mm wide x 220 mm long");
    }
}
