//! The last look at a candidate before it is shown: a design we show is a promise that it
//! prints. [`print_problems`] names what no printer can make (a rod longer or thicker than
//! [`MAX_PRINT_MM`]) and a connector that falls apart because a printed object is in several
//! pieces (naming it; separate holder bodies such as levers are meant to be loose); the pipeline records each as a failed check, so the candidate is
//! never shown as valid.

use crate::mesh::check::MeshReport;
use crate::rod::RodPlan;

/// Largest printable extent, mm: the build volume of the largest common FDM printers.
pub const MAX_PRINT_MM: f64 = 1000.0;

/// What makes a candidate unprintable as delivered, one sentence per problem. `connector` is
/// the check of its fused mesh (when rendered); `printed` names the objects printed and fused to
/// it with their own component counts; `sigma_max_mpa` is the rod material's strength.
pub fn print_problems(rods: &RodPlan, connector: Option<&MeshReport>, printed: &[(String, usize)], sigma_max_mpa: f64) -> Vec<String> {
    let mut out = Vec::new();
    for r in &rods.rods {
        let d = 2.0 * r.radius_mm;
        if !(r.length_mm <= MAX_PRINT_MM && d <= MAX_PRINT_MM) {
            out.push(format!(
                "its rod would be {:.0} mm long and {:.0} mm thick, beyond any printer ({MAX_PRINT_MM:.0} mm); check material.sigma_max_mpa ({sigma_max_mpa} MPa), the mass and where the objects are placed",
                r.length_mm, d
            ));
        }
    }
    // Separate bodies of mechanical holders (a toggle lever, a cam lever) are meant to be loose
    // parts; a printed object in several pieces is not held by anything.
    if let (Some(check), Some((name, n))) = (connector.filter(|c| c.components > 1), printed.iter().find(|(_, n)| *n > 1)) {
        out.push(format!(
            "not printable as one part: the connector is {} separate pieces: the printed object '{}' has {n} separate pieces",
            check.components,
            crate::escape::line_comment(name)
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rod::Rod;

    fn plan(length_mm: f64, radius_mm: f64) -> RodPlan {
        let rod = Rod { from: [0.0; 3], to: [0.0, 0.0, length_mm], radius_mm, required_radius_mm: radius_mm, length_mm };
        RodPlan { rods: vec![rod], ends: Vec::new(), radius_mm, required_mm: radius_mm }
    }

    #[test]
    fn a_rod_beyond_any_printer_is_named_with_its_size() {
        assert!(print_problems(&plan(120.0, 4.0), None, &[], 25.0).is_empty());
        let p = print_problems(&plan(1500.0, 4.0), None, &[], 25.0);
        assert!(p.len() == 1 && p[0].contains("1500 mm long") && p[0].contains("25 MPa"), "{p:?}");
        assert_eq!(print_problems(&plan(100.0, 600.0), None, &[], 25.0).len(), 1);
        assert_eq!(print_problems(&plan(f64::NAN, 4.0), None, &[], 25.0).len(), 1);
    }

    #[test]
    fn a_connector_in_pieces_names_the_printed_object_that_has_them() {
        let two = crate::mesh::Mesh::new(
            vec![
                [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0],
                [5.0, 0.0, 0.0], [6.0, 0.0, 0.0], [5.0, 1.0, 0.0], [5.0, 0.0, 1.0],
            ]
            .into_iter()
            .map(nalgebra::Point3::from)
            .collect(),
            vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3], [4, 6, 5], [4, 5, 7], [4, 7, 6], [5, 6, 7]],
        );
        let rep = crate::mesh::check::inspect(&two);
        assert_eq!(rep.components, 2);
        let p = print_problems(&plan(50.0, 3.0), Some(&rep), &[("bunny".into(), 2)], 25.0);
        assert!(p.len() == 1 && p[0].contains("2 separate pieces") && p[0].contains("'bunny'"), "{p:?}");
    }
}
