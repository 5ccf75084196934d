//! Units of length and their factors to millimetres (the unit of everything inside).

use serde::{Deserialize, Serialize};

/// A unit of length accepted in job files and for meshes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LengthUnit {
    /// Millimetres (the internal unit).
    Mm,
    /// Centimetres.
    Cm,
    /// Metres.
    M,
    /// Inches.
    In,
}

impl LengthUnit {
    /// How many millimetres one unit is.
    pub fn to_mm(self) -> f64 {
        match self {
            LengthUnit::Mm => 1.0,
            LengthUnit::Cm => 10.0,
            LengthUnit::M => 1000.0,
            LengthUnit::In => 25.4,
        }
    }
}

/// Standard gravity in m/s^2 (force in N = mass in kg x this).
pub const STANDARD_GRAVITY: f64 = 9.80665;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_inch_is_25_4_mm() {
        assert_eq!(LengthUnit::In.to_mm(), 25.4);
        assert_eq!(LengthUnit::M.to_mm(), 1000.0);
    }
}
