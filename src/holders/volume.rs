//! Printed volume V(x) of each holder, matching the rendered module.
