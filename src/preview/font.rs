//! A tiny built-in 5x7 bitmap font (our own glyphs) for view names, labels and scale bars.
//!
//! Each glyph is 5 columns x 7 rows drawn as text art (`#` = ink); characters advance by 6
//! columns, lines by 9 rows, all multiplied by an integer `scale`. Unknown characters draw as `?`.

use super::image::{Image, Rgb};

/// Glyph width in font pixels.
pub const GLYPH_W: i64 = 5;
/// Glyph height in font pixels.
pub const GLYPH_H: i64 = 7;
/// Horizontal advance per character in font pixels.
pub const ADVANCE: i64 = 6;
/// Line height in font pixels.
pub const LINE_H: i64 = 9;

/// The glyph table: `(char, 7 rows of 5 cells)`.
const GLYPHS: &[(char, [&str; 7])] = &[
    (' ', ["     ", "     ", "     ", "     ", "     ", "     ", "     "]),
    ('0', [" ### ", "#   #", "#  ##", "# # #", "##  #", "#   #", " ### "]),
    ('1', ["  #  ", " ##  ", "  #  ", "  #  ", "  #  ", "  #  ", " ### "]),
    ('2', [" ### ", "#   #", "    #", "   # ", "  #  ", " #   ", "#####"]),
    ('3', ["#####", "   # ", "  #  ", "   # ", "    #", "#   #", " ### "]),
    ('4', ["   # ", "  ## ", " # # ", "#  # ", "#####", "   # ", "   # "]),
    ('5', ["#####", "#    ", "#### ", "    #", "    #", "#   #", " ### "]),
    ('6', ["  ## ", " #   ", "#    ", "#### ", "#   #", "#   #", " ### "]),
    ('7', ["#####", "    #", "   # ", "  #  ", " #   ", " #   ", " #   "]),
    ('8', [" ### ", "#   #", "#   #", " ### ", "#   #", "#   #", " ### "]),
    ('9', [" ### ", "#   #", "#   #", " ####", "    #", "   # ", " ##  "]),
    ('A', [" ### ", "#   #", "#   #", "#####", "#   #", "#   #", "#   #"]),
    ('B', ["#### ", "#   #", "#   #", "#### ", "#   #", "#   #", "#### "]),
    ('C', [" ### ", "#   #", "#    ", "#    ", "#    ", "#   #", " ### "]),
    ('D', ["###  ", "#  # ", "#   #", "#   #", "#   #", "#  # ", "###  "]),
    ('E', ["#####", "#    ", "#    ", "#### ", "#    ", "#    ", "#####"]),
    ('F', ["#####", "#    ", "#    ", "#### ", "#    ", "#    ", "#    "]),
    ('G', [" ### ", "#   #", "#    ", "# ###", "#   #", "#   #", " ####"]),
    ('H', ["#   #", "#   #", "#   #", "#####", "#   #", "#   #", "#   #"]),
    ('I', [" ### ", "  #  ", "  #  ", "  #  ", "  #  ", "  #  ", " ### "]),
    ('J', ["  ###", "   # ", "   # ", "   # ", "   # ", "#  # ", " ##  "]),
    ('K', ["#   #", "#  # ", "# #  ", "##   ", "# #  ", "#  # ", "#   #"]),
    ('L', ["#    ", "#    ", "#    ", "#    ", "#    ", "#    ", "#####"]),
    ('M', ["#   #", "## ##", "# # #", "# # #", "#   #", "#   #", "#   #"]),
    ('N', ["#   #", "#   #", "##  #", "# # #", "#  ##", "#   #", "#   #"]),
    ('O', [" ### ", "#   #", "#   #", "#   #", "#   #", "#   #", " ### "]),
    ('P', ["#### ", "#   #", "#   #", "#### ", "#    ", "#    ", "#    "]),
    ('Q', [" ### ", "#   #", "#   #", "#   #", "# # #", "#  # ", " ## #"]),
    ('R', ["#### ", "#   #", "#   #", "#### ", "# #  ", "#  # ", "#   #"]),
    ('S', [" ####", "#    ", "#    ", " ### ", "    #", "    #", "#### "]),
    ('T', ["#####", "  #  ", "  #  ", "  #  ", "  #  ", "  #  ", "  #  "]),
    ('U', ["#   #", "#   #", "#   #", "#   #", "#   #", "#   #", " ### "]),
    ('V', ["#   #", "#   #", "#   #", "#   #", "#   #", " # # ", "  #  "]),
    ('W', ["#   #", "#   #", "#   #", "# # #", "# # #", "# # #", " # # "]),
    ('X', ["#   #", "#   #", " # # ", "  #  ", " # # ", "#   #", "#   #"]),
    ('Y', ["#   #", "#   #", " # # ", "  #  ", "  #  ", "  #  ", "  #  "]),
    ('Z', ["#####", "    #", "   # ", "  #  ", " #   ", "#    ", "#####"]),
    ('a', ["     ", "     ", " ### ", "    #", " ####", "#   #", " ####"]),
    ('b', ["#    ", "#    ", "# ## ", "##  #", "#   #", "#   #", "#### "]),
    ('c', ["     ", "     ", " ### ", "#    ", "#    ", "#   #", " ### "]),
    ('d', ["    #", "    #", " ## #", "#  ##", "#   #", "#   #", " ####"]),
    ('e', ["     ", "     ", " ### ", "#   #", "#####", "#    ", " ### "]),
    ('f', ["  ## ", " #  #", " #   ", "###  ", " #   ", " #   ", " #   "]),
    ('g', ["     ", " ####", "#   #", "#   #", " ####", "    #", " ### "]),
    ('h', ["#    ", "#    ", "# ## ", "##  #", "#   #", "#   #", "#   #"]),
    ('i', ["  #  ", "     ", " ##  ", "  #  ", "  #  ", "  #  ", " ### "]),
    ('j', ["   # ", "     ", "  ## ", "   # ", "   # ", "#  # ", " ##  "]),
    ('k', ["#    ", "#    ", "#  # ", "# #  ", "##   ", "# #  ", "#  # "]),
    ('l', [" ##  ", "  #  ", "  #  ", "  #  ", "  #  ", "  #  ", " ### "]),
    ('m', ["     ", "     ", "## # ", "# # #", "# # #", "#   #", "#   #"]),
    ('n', ["     ", "     ", "# ## ", "##  #", "#   #", "#   #", "#   #"]),
    ('o', ["     ", "     ", " ### ", "#   #", "#   #", "#   #", " ### "]),
    ('p', ["     ", "     ", "#### ", "#   #", "#### ", "#    ", "#    "]),
    ('q', ["     ", "     ", " ## #", "#  ##", " ####", "    #", "    #"]),
    ('r', ["     ", "     ", "# ## ", "##  #", "#    ", "#    ", "#    "]),
    ('s', ["     ", "     ", " ### ", "#    ", " ### ", "    #", "#### "]),
    ('t', [" #   ", " #   ", "###  ", " #   ", " #   ", " #  #", "  ## "]),
    ('u', ["     ", "     ", "#   #", "#   #", "#   #", "#  ##", " ## #"]),
    ('v', ["     ", "     ", "#   #", "#   #", "#   #", " # # ", "  #  "]),
    ('w', ["     ", "     ", "#   #", "#   #", "# # #", "# # #", " # # "]),
    ('x', ["     ", "     ", "#   #", " # # ", "  #  ", " # # ", "#   #"]),
    ('y', ["     ", "     ", "#   #", "#   #", " ####", "    #", " ### "]),
    ('z', ["     ", "     ", "#####", "   # ", "  #  ", " #   ", "#####"]),
    ('.', ["     ", "     ", "     ", "     ", "     ", " ##  ", " ##  "]),
    (',', ["     ", "     ", "     ", "     ", " ##  ", "  #  ", " #   "]),
    (':', ["     ", " ##  ", " ##  ", "     ", " ##  ", " ##  ", "     "]),
    (';', ["     ", " ##  ", " ##  ", "     ", " ##  ", "  #  ", " #   "]),
    ('-', ["     ", "     ", "     ", "#####", "     ", "     ", "     "]),
    ('+', ["     ", "  #  ", "  #  ", "#####", "  #  ", "  #  ", "     "]),
    ('=', ["     ", "     ", "#####", "     ", "#####", "     ", "     "]),
    ('/', ["     ", "    #", "   # ", "  #  ", " #   ", "#    ", "     "]),
    ('(', ["   # ", "  #  ", " #   ", " #   ", " #   ", "  #  ", "   # "]),
    (')', [" #   ", "  #  ", "   # ", "   # ", "   # ", "  #  ", " #   "]),
    ('[', [" ### ", " #   ", " #   ", " #   ", " #   ", " #   ", " ### "]),
    (']', [" ### ", "   # ", "   # ", "   # ", "   # ", "   # ", " ### "]),
    ('%', ["##   ", "##  #", "   # ", "  #  ", " #   ", "#  ##", "   ##"]),
    ('_', ["     ", "     ", "     ", "     ", "     ", "     ", "#####"]),
    ('#', [" # # ", " # # ", "#####", " # # ", "#####", " # # ", " # # "]),
    ('?', [" ### ", "#   #", "    #", "   # ", "  #  ", "     ", "  #  "]),
    ('!', ["  #  ", "  #  ", "  #  ", "  #  ", "  #  ", "     ", "  #  "]),
    ('\'', ["  #  ", "  #  ", " #   ", "     ", "     ", "     ", "     "]),
    ('"', [" # # ", " # # ", "     ", "     ", "     ", "     ", "     "]),
    ('<', ["   # ", "  #  ", " #   ", "#    ", " #   ", "  #  ", "   # "]),
    ('>', [" #   ", "  #  ", "   # ", "    #", "   # ", "  #  ", " #   "]),
    ('*', ["     ", "  #  ", "# # #", " ### ", "# # #", "  #  ", "     "]),
    ('°', [" ##  ", "#  # ", "#  # ", " ##  ", "     ", "     ", "     "]),
    ('^', ["  #  ", " # # ", "#   #", "     ", "     ", "     ", "     "]),
    ('³', ["###  ", "  #  ", " ##  ", "  #  ", "###  ", "     ", "     "]),
    ('²', [" ##  ", "   # ", "  #  ", " #   ", "#### ", "     ", "     "]),
    ('×', ["     ", "#   #", " # # ", "  #  ", " # # ", "#   #", "     "]),
];

/// The 7 rows of `c`'s glyph, or `?`'s for characters the font lacks.
fn glyph(c: char) -> &'static [&'static str; 7] {
    let find = |c: char| GLYPHS.iter().find(|(g, _)| *g == c).map(|(_, rows)| rows);
    find(c).or_else(|| find('?')).expect("the font has a '?' glyph")
}

/// True when the font has a glyph of its own for `c` (others draw as `?`).
pub fn has_glyph(c: char) -> bool {
    GLYPHS.iter().any(|(g, _)| *g == c)
}

/// Width in image pixels of `text` drawn at integer `scale` (one line).
pub fn text_width(text: &str, scale: i64) -> i64 {
    let n = text.chars().count() as i64;
    if n == 0 {
        0
    } else {
        (n * ADVANCE - 1) * scale
    }
}

/// Height in image pixels of one line of text at `scale`.
pub fn text_height(scale: i64) -> i64 {
    GLYPH_H * scale
}

/// Draws `text` with its top-left corner at (`x`, `y`) in colour `c` at integer `scale` (>= 1).
pub fn draw_text(img: &mut Image, x: i64, y: i64, text: &str, scale: i64, c: Rgb) {
    let s = scale.max(1);
    for (i, ch) in text.chars().enumerate() {
        let gx = x + i as i64 * ADVANCE * s;
        for (row, line) in glyph(ch).iter().enumerate() {
            for (col, cell) in line.bytes().enumerate() {
                if cell == b'#' {
                    img.fill_rect(gx + col as i64 * s, y + row as i64 * s, s, s, c);
                }
            }
        }
    }
}

/// Draws `text` with a one-pixel `halo` around every stroke, so it stays legible over a picture.
pub fn draw_text_halo(img: &mut Image, x: i64, y: i64, text: &str, scale: i64, c: Rgb, halo: Rgb) {
    for (dx, dy) in [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (1, 1), (-1, 1), (1, -1)] {
        draw_text(img, x + dx, y + dy, text, scale, halo);
    }
    draw_text(img, x, y, text, scale, c);
}

/// `text` shortened with a trailing `..` so that it fits in `max_px` at `scale`.
pub fn fit_text(text: &str, scale: i64, max_px: i64) -> String {
    if text_width(text, scale) <= max_px {
        return text.to_string();
    }
    let chars: Vec<char> = text.chars().collect();
    for keep in (0..chars.len()).rev() {
        let t: String = chars[..keep].iter().collect::<String>() + "..";
        if text_width(&t, scale) <= max_px {
            return t;
        }
    }
    String::new()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_glyph_is_five_by_seven() {
        for (c, rows) in GLYPHS {
            for r in rows {
                assert_eq!(r.chars().count(), 5, "glyph {c:?} row {r:?}");
                assert!(r.chars().all(|x| x == ' ' || x == '#'), "glyph {c:?}");
            }
        }
    }

    #[test]
    fn glyphs_are_distinct_and_cover_the_alphabet() {
        for c in ('0'..='9').chain('A'..='Z').chain('a'..='z') {
            assert!(has_glyph(c), "missing {c}");
        }
        let mut seen = crate::hashing::HashMap::default();
        for (c, rows) in GLYPHS {
            assert!(seen.insert(rows.concat(), *c).is_none(), "glyph {c:?} is drawn twice");
        }
    }

    #[test]
    fn drawn_text_has_the_measured_width() {
        let mut img = Image::new(100, 20, Rgb::WHITE);
        draw_text(&mut img, 2, 2, "20 mm", 2, Rgb::BLACK);
        let mut max_x = 0;
        for y in 0..20 {
            for x in 0..100 {
                if img.get(x, y) == Some(Rgb::BLACK) {
                    max_x = max_x.max(x);
                }
            }
        }
        assert!(max_x < 2 + text_width("20 mm", 2));
        assert!(max_x > 2 + text_width("20 m", 2));
        assert_eq!(fit_text("a long caption", 1, text_width("a lo..", 1)), "a lo..");
    }
}
