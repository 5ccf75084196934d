//! Splitting a shell that has no free motion into parts that can be put on.
