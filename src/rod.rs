//! The rod between the two holders: radius from the bending-stress formula, end points.
