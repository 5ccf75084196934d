//! Snap-fit joints between the parts of a split shell.
