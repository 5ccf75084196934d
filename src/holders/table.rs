//! Holder parameter and grip-strength tables loaded from `data/`.
