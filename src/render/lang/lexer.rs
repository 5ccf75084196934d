//! Hand-written lexer: source text to tokens with line/column positions.
//!
//! Follows OpenSCAD's lexer: `//` and `/* */` comments, numbers like `1`, `1.5`, `.5`, `1e-3`,
//! strings with `\n \t \r \\ \" \xNN \uNNNN \UNNNNNN` escapes, and `use <path>` / `include <path>`
//! recognised as single tokens.

use super::error::{Loc, ScadError};
use std::path::PathBuf;
use std::sync::Arc;

/// What a token is.
#[derive(Clone, Debug, PartialEq)]
pub enum Tok {
    /// A number literal.
    Num(f64),
    /// A string literal (escapes resolved).
    Str(String),
    /// An identifier or keyword (`$fn` included).
    Ident(String),
    /// `use <path>`.
    Use(String),
    /// `include <path>`.
    Include(String),
    /// Punctuation or an operator (`(`, `<=`, `&&`, ...).
    Sym(&'static str),
    /// End of input.
    Eof,
}

/// A token with its position.
#[derive(Clone, Debug)]
pub struct Token {
    /// The token.
    pub tok: Tok,
    /// 1-based line.
    pub line: u32,
    /// 1-based column.
    pub col: u32,
    /// Byte offset of the first character.
    pub start: usize,
    /// Byte offset one past the last character.
    pub end: usize,
}

const SYMS: [&str; 31] = [
    "<=", ">=", "==", "!=", "&&", "||", "(", ")", "[", "]", "{", "}", ";", ",", ":", "=", "?", "+", "-", "*", "/",
    "%", "^", "!", "<", ">", ".", "#", "&", "|", "~",
];

struct Lexer<'a> {
    src: &'a [u8],
    text: &'a str,
    pos: usize,
    line: u32,
    /// Characters (not bytes) since the start of the line, kept up to date by `bump` so
    /// positions cost O(1) even on a 500 kB single-line `polyhedron` literal.
    col: u32,
    file: Arc<PathBuf>,
}

/// Splits `text` into tokens; the last one is [`Tok::Eof`].
pub fn tokenize(text: &str, file: &Arc<PathBuf>) -> Result<Vec<Token>, ScadError> {
    let mut lx = Lexer { src: text.as_bytes(), text, pos: 0, line: 1, col: 0, file: file.clone() };
    let mut out = Vec::with_capacity(text.len() / 3 + 1);
    loop {
        lx.skip_space_and_comments()?;
        let (line, col, start) = (lx.line, lx.col(), lx.pos);
        let tok = match lx.peek(0) {
            None => {
                out.push(Token { tok: Tok::Eof, line, col, start, end: start });
                return Ok(out);
            }
            Some(c) if c.is_ascii_digit() || (c == b'.' && lx.peek(1).is_some_and(|d| d.is_ascii_digit())) => {
                lx.number()?
            }
            Some(c) if c.is_ascii_alphabetic() || c == b'_' || c == b'$' || c >= 0x80 => lx.ident_or_import()?,
            Some(b'"') => lx.string()?,
            Some(_) => lx.symbol()?,
        };
        out.push(Token { tok, line, col, start, end: lx.pos });
    }
}

impl<'a> Lexer<'a> {
    fn peek(&self, k: usize) -> Option<u8> {
        self.src.get(self.pos + k).copied()
    }

    fn col(&self) -> u32 {
        self.col + 1
    }

    fn loc(&self) -> Loc {
        Loc { file: self.file.clone(), line: self.line, col: self.col() }
    }

    fn err(&self, message: impl Into<String>) -> ScadError {
        ScadError::Parse { loc: self.loc(), message: message.into() }
    }

    fn bump(&mut self) -> Option<u8> {
        let c = self.peek(0)?;
        self.pos += 1;
        if c == b'\n' {
            self.line += 1;
            self.col = 0;
        } else if c & 0xC0 != 0x80 {
            // Not a UTF-8 continuation byte: a new character.
            self.col += 1;
        }
        Some(c)
    }

    fn skip_space_and_comments(&mut self) -> Result<(), ScadError> {
        loop {
            match (self.peek(0), self.peek(1)) {
                (Some(c), _) if c.is_ascii_whitespace() => {
                    self.bump();
                }
                (Some(b'/'), Some(b'/')) => {
                    while self.peek(0).is_some_and(|c| c != b'\n') {
                        self.bump();
                    }
                }
                (Some(b'/'), Some(b'*')) => {
                    let at = self.loc();
                    self.bump();
                    self.bump();
                    loop {
                        match (self.peek(0), self.peek(1)) {
                            (Some(b'*'), Some(b'/')) => {
                                self.bump();
                                self.bump();
                                break;
                            }
                            (Some(_), _) => {
                                self.bump();
                            }
                            (None, _) => {
                                return Err(ScadError::Parse { loc: at, message: "unterminated /* comment".into() })
                            }
                        }
                    }
                }
                _ => return Ok(()),
            }
        }
    }

    fn number(&mut self) -> Result<Tok, ScadError> {
        let start = self.pos;
        while self.peek(0).is_some_and(|c| c.is_ascii_digit()) {
            self.bump();
        }
        if self.peek(0) == Some(b'.') && self.peek(1) != Some(b'.') {
            self.bump();
            while self.peek(0).is_some_and(|c| c.is_ascii_digit()) {
                self.bump();
            }
        }
        if matches!(self.peek(0), Some(b'e' | b'E')) {
            let digit_at = if matches!(self.peek(1), Some(b'+' | b'-')) { 2 } else { 1 };
            if self.peek(digit_at).is_some_and(|c| c.is_ascii_digit()) {
                for _ in 0..digit_at {
                    self.bump();
                }
                while self.peek(0).is_some_and(|c| c.is_ascii_digit()) {
                    self.bump();
                }
            }
        }
        let text = &self.text[start..self.pos];
        text.parse::<f64>().map(Tok::Num).map_err(|_| self.err(format!("bad number '{text}'")))
    }

    fn ident_or_import(&mut self) -> Result<Tok, ScadError> {
        let start = self.pos;
        while self.peek(0).is_some_and(|c| c.is_ascii_alphanumeric() || c == b'_' || c == b'$' || c >= 0x80) {
            self.bump();
        }
        let word = &self.text[start..self.pos];
        if word == "use" || word == "include" {
            let mut k = 0;
            while self.peek(k).is_some_and(|c| c.is_ascii_whitespace()) {
                k += 1;
            }
            if self.peek(k) == Some(b'<') {
                for _ in 0..=k {
                    self.bump();
                }
                let p0 = self.pos;
                while self.peek(0).is_some_and(|c| c != b'>' && c != b'\n') {
                    self.bump();
                }
                if self.peek(0) != Some(b'>') {
                    return Err(self.err(format!("missing '>' after '{word} <'")));
                }
                let path = self.text[p0..self.pos].trim().to_string();
                self.bump();
                return Ok(if word == "use" { Tok::Use(path) } else { Tok::Include(path) });
            }
        }
        Ok(Tok::Ident(word.to_string()))
    }

    fn hex(&mut self, digits: usize) -> Result<u32, ScadError> {
        let mut v = 0u32;
        for _ in 0..digits {
            let c = self.peek(0).ok_or_else(|| self.err("unterminated string"))?;
            let d = (c as char).to_digit(16).ok_or_else(|| self.err("bad hex digit in string escape"))?;
            v = v * 16 + d;
            self.bump();
        }
        Ok(v)
    }

    fn string(&mut self) -> Result<Tok, ScadError> {
        let at = self.loc();
        self.bump();
        let mut s = String::new();
        loop {
            let Some(c) = self.peek(0) else {
                return Err(ScadError::Parse { loc: at, message: "unterminated string".into() });
            };
            match c {
                b'"' => {
                    self.bump();
                    return Ok(Tok::Str(s));
                }
                b'\\' => {
                    self.bump();
                    // The escaped character may be any UTF-8 character, not one byte.
                    let e = self.text[self.pos..].chars().next().ok_or_else(|| self.err("unterminated string"))?;
                    for _ in 0..e.len_utf8() {
                        self.bump();
                    }
                    match e {
                        'n' => s.push('\n'),
                        't' => s.push('\t'),
                        'r' => s.push('\r'),
                        '\\' => s.push('\\'),
                        '"' => s.push('"'),
                        'x' => {
                            let v = self.hex(2)?;
                            s.push(char::from_u32(v.min(0x7f)).unwrap_or('?'));
                        }
                        'u' | 'U' => {
                            let v = self.hex(if e == 'u' { 4 } else { 6 })?;
                            s.push(char::from_u32(v).unwrap_or('\u{fffd}'));
                        }
                        other => {
                            // OpenSCAD keeps unknown escapes verbatim.
                            s.push('\\');
                            s.push(other);
                        }
                    }
                }
                _ => {
                    // Copy one UTF-8 character.
                    let ch = self.text[self.pos..].chars().next().unwrap_or('?');
                    for _ in 0..ch.len_utf8() {
                        self.bump();
                    }
                    s.push(ch);
                }
            }
        }
    }

    fn symbol(&mut self) -> Result<Tok, ScadError> {
        let rest = &self.text[self.pos..];
        for sym in SYMS {
            if rest.starts_with(sym) {
                for _ in 0..sym.len() {
                    self.bump();
                }
                return Ok(Tok::Sym(sym));
            }
        }
        let ch = rest.chars().next().unwrap_or('?');
        Err(self.err(format!("unexpected character '{ch}'")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn toks(s: &str) -> Vec<Tok> {
        tokenize(s, &Arc::new(PathBuf::from("t.scad"))).unwrap().into_iter().map(|t| t.tok).collect()
    }

    #[test]
    fn numbers_strings_and_operators_are_split_like_openscad() {
        assert_eq!(
            toks("a=1e-3+.5<=\"x\\n\\\"\";"),
            vec![
                Tok::Ident("a".into()),
                Tok::Sym("="),
                Tok::Num(1e-3),
                Tok::Sym("+"),
                Tok::Num(0.5),
                Tok::Sym("<="),
                Tok::Str("x\n\"".into()),
                Tok::Sym(";"),
                Tok::Eof
            ]
        );
    }

    #[test]
    fn use_and_include_take_their_angle_bracket_path() {
        assert_eq!(toks("use <lib/a.scad>\ninclude<b.scad>")[..2], [Tok::Use("lib/a.scad".into()), Tok::Include("b.scad".into())]);
    }

    #[test]
    fn comments_are_skipped_and_positions_count_lines_and_columns() {
        let t = tokenize("// c\n/* x\n y */  foo", &Arc::new(PathBuf::from("t.scad"))).unwrap();
        assert_eq!((t[0].line, t[0].col), (3, 8));
    }

    #[test]
    fn unterminated_string_reports_its_start() {
        let e = tokenize("x = 1;\n  y = \"abc", &Arc::new(PathBuf::from("t.scad"))).unwrap_err().to_string();
        assert!(e.contains("line 2, column 7"), "{e}");
    }

    /// Found by the property tests: a backslash before a multi-byte character (`"\é"`) split
    /// the character and panicked.
    #[test]
    fn an_escaped_multibyte_character_is_kept_verbatim() {
        let toks = tokenize("x = \"a\\é日\";", &std::sync::Arc::new(std::path::PathBuf::from("t.scad"))).unwrap();
        assert!(toks.iter().any(|t| matches!(&t.tok, Tok::Str(s) if s == "a\\é日")), "{:?}", toks.iter().map(|t| &t.tok).collect::<Vec<_>>());
    }
}
