//! Assembly .scad per candidate, written with tera templates from `templates/`.
