//! Units of length and their factors to millimetres.
