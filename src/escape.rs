//! One escaping function per output format. Every piece of user-written text (object names,
//! the job's path, file names) that reaches generated text goes through the function of that
//! format, so a name like `L */ cube(778); /*` or `"a\ncube(555);"` stays text and never
//! becomes code or markup.
//!
//! | format | function | what it guarantees |
//! |---|---|---|
//! | .scad comment (`//` line or `/* */` block, Customizer tab) | [`scad_comment`] | one line, no `*/`, `/*`, `[`, `]` |
//! | .scad string literal | [`scad_string`] | a complete `"..."` literal that lexes back to the text |
//! | OBJ / text-format comment | [`line_comment`] | one line |
//! | HTML text and attribute values | [`html`] | no markup, no control characters |
//! | XML (3MF) text and attribute values | [`xml`] | well-formed XML 1.0 character data |
//!
//! JSON needs no function of ours: `serde_json` escapes every string it writes.

/// Characters that end a line in some editor or viewer: a comment must never contain one.
fn breaks_line(c: char) -> bool {
    c.is_control() || matches!(c, '\u{2028}' | '\u{2029}' | '\u{85}')
}

/// Text made safe for one line of a comment in any line-oriented text format: every control
/// character (newline, carriage return, NUL, ...) and Unicode line separator becomes a space.
pub fn line_comment(s: &str) -> String {
    s.chars().map(|c| if breaks_line(c) { ' ' } else { c }).collect()
}

/// Text made safe inside an OpenSCAD comment of any kind: a `//` line, a `/* ... */` block or a
/// Customizer group `/* [Tab] */`. It is one line ([`line_comment`]), `*/` and `/*` are broken
/// apart (`* /`, `/ *`) so a block cannot be closed or opened, and square brackets become round
/// ones so a Customizer tab name cannot end early. Unicode text is kept.
pub fn scad_comment(s: &str) -> String {
    let one_line = line_comment(s);
    let mut out = String::with_capacity(one_line.len() + 8);
    let mut prev: Option<char> = None;
    for c in one_line.chars() {
        match (prev, c) {
            (Some('*'), '/') | (Some('/'), '*') => {
                out.push(' ');
                out.push(c);
            }
            (_, '[') => out.push('('),
            (_, ']') => out.push(')'),
            _ => out.push(c),
        }
        prev = Some(c);
    }
    out
}

/// A complete OpenSCAD string literal (with its quotes) whose value is `s`: `\` and `"` are
/// escaped, newline, tab and carriage return use `\n`, `\t`, `\r`, other control characters
/// `\xNN`; NUL, which OpenSCAD strings cannot hold, becomes U+FFFD.
pub fn scad_string(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '\\' => out.push_str("\\\\"),
            '"' => out.push_str("\\\""),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            '\r' => out.push_str("\\r"),
            '\0' => out.push('\u{FFFD}'),
            c if (c as u32) < 0x20 || c as u32 == 0x7f => out.push_str(&format!("\\x{:02x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// The entity of a markup character, valid in both HTML and XML.
fn markup_entity(c: char) -> Option<&'static str> {
    Some(match c {
        '&' => "&amp;",
        '<' => "&lt;",
        '>' => "&gt;",
        '"' => "&quot;",
        '\'' => "&#39;",
        _ => return None,
    })
}

/// Text for HTML element content and (quoted) attribute values: `& < > " '` as entities,
/// control characters other than tab and newline as U+FFFD.
pub fn html(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match markup_entity(c) {
            Some(e) => o.push_str(e),
            None if c.is_control() && c != '\t' && c != '\n' => o.push('\u{FFFD}'),
            None => o.push(c),
        }
    }
    o
}

/// Text for XML 1.0 (the 3MF model) element content and quoted attribute values: `& < > " '`
/// as entities; tab, newline and carriage return as character references (so attribute values
/// keep them); what XML 1.0 does not allow (NUL and the other C0 controls, U+FFFE, U+FFFF) as
/// U+FFFD.
pub fn xml(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match (markup_entity(c), c) {
            (Some(e), _) => o.push_str(e),
            (None, '\t' | '\n' | '\r') => o.push_str(&format!("&#{};", c as u32)),
            (None, c) if (c as u32) < 0x20 || c == '\u{FFFE}' || c == '\u{FFFF}' => o.push('\u{FFFD}'),
            (None, c) => o.push(c),
        }
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hostile strings: quotes, newlines, comment ends, line comments, backslashes, NUL, unicode.
    pub(crate) const HOSTILE: [&str; 9] = [
        "L\ncube(777);\n//",
        "L */ cube(778); /* ",
        "a\"b'c\\d",
        "x\r\ny\0z",
        "// not a comment",
        "/* open",
        "tab] */ cube(1); /* [x",
        "Grüße 日本 🚲 \u{2028}next",
        "<script>alert(1)</script>&amp;",
    ];

    #[test]
    fn scad_comments_stay_one_line_and_closed() {
        for s in HOSTILE {
            let c = scad_comment(s);
            assert!(!c.contains('\n') && !c.contains('\r') && !c.contains('\0') && !c.contains('\u{2028}'), "{c:?}");
            assert!(!c.contains("*/") && !c.contains("/*") && !c.contains(']') && !c.contains('['), "{c:?}");
        }
        assert_eq!(scad_comment("Grüße 日本"), "Grüße 日本");
    }

    #[test]
    fn html_and_xml_have_no_markup_or_control_characters() {
        for s in HOSTILE {
            for e in [html(s), xml(s)] {
                assert!(!e.contains('<') && !e.contains('>') && !e.contains('"') && !e.contains('\'') && !e.contains('\0'), "{e:?}");
                assert!(e.chars().all(|c| !c.is_control() || c == '\n' || c == '\t'), "{e:?}");
            }
        }
        assert_eq!(xml("a\"b<c>&'\n"), "a&quot;b&lt;c&gt;&amp;&#39;&#10;");
        assert_eq!(html("<a href=\"x\">&'"), "&lt;a href=&quot;x&quot;&gt;&amp;&#39;");
    }

    #[test]
    fn scad_string_literals_lex_back_to_the_text() {
        let file = std::sync::Arc::new(std::path::PathBuf::from("t.scad"));
        for s in HOSTILE {
            let lit = scad_string(s);
            let v = crate::render::lang::parser::parse_expression(&lit, &file).unwrap();
            let want = s.replace('\0', "\u{FFFD}");
            match v.kind {
                crate::render::lang::ast::ExprKind::Const(crate::render::lang::Value::String(got)) => assert_eq!(got, want, "{lit}"),
                other => panic!("{lit}: {other:?}"),
            }
        }
    }

    #[test]
    fn json_through_serde_round_trips_hostile_text() {
        for s in HOSTILE {
            let text = serde_json::to_string(&serde_json::json!({ "name": s })).unwrap();
            assert!(!text.contains('\n') && !text.contains('\0'));
            let back: serde_json::Value = serde_json::from_str(&text).unwrap();
            assert_eq!(back["name"], *s);
        }
    }
}
