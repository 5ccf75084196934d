//! Print time and filament per candidate from PrusaSlicer: every part of `cNN/parts/` sliced as
//! laid flat, with supports when it needs them and the density of its material.

use crate::report::CandidateEntry;
use crate::slicer::{self, SliceSettings};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// PrusaSlicer's estimate for one part.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PartEstimate {
    /// The part's name.
    pub part: String,
    /// Sliced with support material.
    pub supports: bool,
    /// Print time (s, PrusaSlicer's normal mode).
    pub print_time_s: f64,
    /// The time as PrusaSlicer wrote it.
    pub print_time_text: String,
    /// Filament length (mm).
    pub filament_mm: f64,
    /// Filament mass (g) at the part's material density.
    pub filament_g: f64,
}

/// PrusaSlicer's estimate for a whole candidate (its parts printed one after another).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrintEstimate {
    /// What was run (slicer and settings).
    pub slicer: String,
    /// Per part.
    pub parts: Vec<PartEstimate>,
    /// Sum of the parts' print times (s).
    pub total_time_s: f64,
    /// Filament mass per material (g).
    pub filament_g_by_material: std::collections::BTreeMap<String, f64>,
    /// Parts PrusaSlicer could not slice, with its words.
    pub failures: Vec<String>,
}

/// Slices every part of every valid candidate (in parallel) and stores the estimates in
/// `candidates[].print.estimate`. Does nothing for candidates without print-ready parts or that
/// failed a check (nobody should print those). Returns how many parts were sliced.
pub fn slice_candidates(root: &Path, density_of: &(dyn Fn(&str) -> f64 + Sync), candidates: &mut [CandidateEntry]) -> usize {
    let jobs: Vec<(usize, String, String, String, bool)> = candidates
        .iter()
        .enumerate()
        .filter(|(_, c)| c.valid)
        .flat_map(|(i, c)| {
            c.print
                .iter()
                .flat_map(move |p| p.parts.iter().map(move |part| (i, part.name.clone(), part.file.clone(), part.material.clone(), part.needs_support)))
        })
        .collect();
    let results: Vec<(usize, String, Result<PartEstimate, slicer::SlicerError>)> = jobs
        .par_iter()
        .map(|(i, name, file, material, supports)| {
            let settings = SliceSettings { density_g_cm3: density_of(material), supports: *supports };
            let r = slicer::slice_with(&root.join(file), &settings)
                .map(|e| PartEstimate {
                    part: name.clone(),
                    supports: *supports,
                    print_time_s: e.print_time_s,
                    print_time_text: e.print_time_text,
                    filament_mm: e.filament_mm,
                    filament_g: e.filament_g,
                });
            (*i, material.clone(), r)
        })
        .collect();
    let n = results.len();
    for (i, c) in candidates.iter_mut().enumerate() {
        if !c.valid {
            continue;
        }
        let Some(p) = c.print.as_mut() else { continue };
        let mut est = PrintEstimate {
            slicer: "PrusaSlicer (its built-in defaults: 0.15 mm layers, 20 % infill; --support-material where a part needs support)".into(),
            parts: Vec::new(),
            total_time_s: 0.0,
            filament_g_by_material: Default::default(),
            failures: Vec::new(),
        };
        for (_, material, r) in results.iter().filter(|r| r.0 == i) {
            match r {
                Ok(e) => {
                    est.total_time_s += e.print_time_s;
                    *est.filament_g_by_material.entry(material.clone()).or_insert(0.0) += e.filament_g;
                    est.parts.push(e.clone());
                }
                Err(why) => est.failures.push(crate::error::chain(why)),
            }
        }
        p.estimate = Some(est);
    }
    n
}

/// `1h 2m` style text for seconds.
pub fn duration_text(s: f64) -> String {
    let m = (s / 60.0).round() as u64;
    if m >= 60 {
        format!("{}h {}m", m / 60, m % 60)
    } else {
        format!("{m}m")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_read_as_hours_and_minutes() {
        assert_eq!(duration_text(59.0), "1m");
        assert_eq!(duration_text(3600.0 + 25.0 * 60.0), "1h 25m");
    }
}
