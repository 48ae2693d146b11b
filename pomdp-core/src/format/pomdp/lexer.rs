//! Tokens of Cassandra's `.POMDP` format, and [`Tokens`], the cursor over
//! them that the preamble and body parsers share: one token of look-ahead,
//! errors and warnings at a token's position, and the numbers every
//! statement reads.
//!
//! The grammar is free-form: line breaks are white space, so a value may
//! stand on the line after its indices. `#` starts a comment that runs to
//! the end of the line.

use std::fmt;

use super::Warning;
use crate::error::{Error, Result, SourcePos, echo};
use crate::format::footprint::Footprint;

/// A 1-based line and column; the file's name is added only when a message
/// is made, so that positions stay small in the per-row records.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Pos {
    pub line: u32,
    pub column: u32,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum TokenKind<'a> {
    Colon,
    Star,
    /// A number; `integer` is set when it was written without a fraction or
    /// exponent, so that it may also serve as an index.
    Number {
        value: f64,
        integer: Option<u64>,
        text: &'a str,
    },
    Word(&'a str),
    Eof,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Token<'a> {
    pub kind: TokenKind<'a>,
    pub line: u32,
    pub column: u32,
}

impl<'a> Token<'a> {
    pub fn pos(&self) -> Pos {
        Pos {
            line: self.line,
            column: self.column,
        }
    }

    pub fn word(&self) -> Option<&'a str> {
        match self.kind {
            TokenKind::Word(w) => Some(w),
            _ => None,
        }
    }
}

impl fmt::Display for TokenKind<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TokenKind::Colon => write!(f, "`:`"),
            TokenKind::Star => write!(f, "`*`"),
            TokenKind::Number { text, .. } => write!(f, "number `{}`", echo(text)),
            TokenKind::Word(w) => write!(f, "`{}`", echo(w)),
            TokenKind::Eof => write!(f, "end of file"),
        }
    }
}

/// A lexical error at a position.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct LexError {
    pub line: u32,
    pub column: u32,
    pub message: String,
}

pub(crate) struct Lexer<'a> {
    src: &'a str,
    pos: usize,
    line: u32,
    line_start: usize,
    /// A byte offset on the current line whose column is known, and that
    /// column less one: columns are counted on from the last token, not
    /// from the line's start, so that a file on one line lexes in linear
    /// time.
    counted_to: usize,
    counted: u32,
    /// How many bytes the column counts have read, for the test that
    /// lexing stays linear on a long line.
    #[cfg(test)]
    scanned: std::cell::Cell<usize>,
}

pub(super) fn is_word_start(b: u8) -> bool {
    b.is_ascii_alphabetic() || b == b'_'
}

pub(super) fn is_word_char(b: u8) -> bool {
    b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.' | b'\'' | b'/' | b'+')
}

/// White space: what separates tokens. It includes the vertical tab
/// (`\x0b`), which [`u8::is_ascii_whitespace`] leaves out.
fn is_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\n' | b'\r' | b'\x0c' | b'\x0b')
}

fn is_delimiter(b: u8) -> bool {
    is_space(b) || b == b':' || b == b'#'
}

impl<'a> Lexer<'a> {
    pub fn new(src: &'a str) -> Self {
        Self {
            src,
            pos: 0,
            line: 1,
            line_start: 0,
            counted_to: 0,
            counted: 0,
            #[cfg(test)]
            scanned: std::cell::Cell::new(0),
        }
    }

    /// The number of characters on the current line before byte `to`,
    /// counted on from the last counted offset when `to` lies at or after
    /// it, from the line's start otherwise.
    fn characters_before(&self, to: usize) -> u32 {
        let (from, before) = if self.counted_to >= self.line_start && self.counted_to <= to {
            (self.counted_to, self.counted)
        } else {
            (self.line_start, 0)
        };
        // Columns count characters, so that a non-ASCII comment earlier on
        // the line does not shift them: every byte but UTF-8's continuation
        // bytes starts one.
        let starts = self
            .src
            .as_bytes()
            .get(from..to)
            .unwrap_or_default()
            .iter()
            .filter(|&&b| b & 0xC0 != 0x80)
            .count();
        #[cfg(test)]
        self.scanned.set(self.scanned.get() + to.saturating_sub(from));
        before.saturating_add(u32::try_from(starts).unwrap_or(u32::MAX))
    }

    /// The column of byte `pos` of the current line, remembered so that
    /// the next token's column is counted from here.
    fn column_at(&mut self, pos: usize) -> u32 {
        let before = self.characters_before(pos);
        self.counted_to = pos;
        self.counted = before;
        before.saturating_add(1)
    }

    fn error(&self, pos: usize, message: String) -> LexError {
        LexError {
            line: self.line,
            column: self.characters_before(pos).saturating_add(1),
            message,
        }
    }

    fn skip_space_and_comments(&mut self) {
        let bytes = self.src.as_bytes();
        while self.pos < bytes.len() {
            match bytes[self.pos] {
                b'\n' => {
                    self.pos += 1;
                    self.line = self.line.saturating_add(1);
                    self.line_start = self.pos;
                }
                b if is_space(b) => self.pos += 1,
                b'#' => {
                    while self.pos < bytes.len() && bytes[self.pos] != b'\n' {
                        self.pos += 1;
                    }
                }
                _ => break,
            }
        }
    }

    pub fn next_token(&mut self) -> Result<Token<'a>, LexError> {
        self.skip_space_and_comments();
        let bytes = self.src.as_bytes();
        let start = self.pos;
        let line = self.line;
        let column = self.column_at(start);
        let tok = |kind| Ok(Token { kind, line, column });
        let Some(&b) = bytes.get(start) else {
            return tok(TokenKind::Eof);
        };
        match b {
            b':' => {
                self.pos += 1;
                tok(TokenKind::Colon)
            }
            b'*' => {
                self.pos += 1;
                tok(TokenKind::Star)
            }
            b'0'..=b'9' | b'-' | b'+' | b'.' => self.number(start).map(|kind| Token { kind, line, column }),
            b if is_word_start(b) => {
                let mut end = start + 1;
                while end < bytes.len() && is_word_char(bytes[end]) {
                    end += 1;
                }
                self.pos = end;
                tok(TokenKind::Word(&self.src[start..end]))
            }
            _ => {
                let ch = self.src[start..].chars().next().unwrap_or('\u{fffd}');
                Err(self.error(start, format!("unexpected character {ch:?}")))
            }
        }
    }

    fn number(&mut self, start: usize) -> Result<TokenKind<'a>, LexError> {
        let bytes = self.src.as_bytes();
        let mut end = start;
        while end < bytes.len() && !is_delimiter(bytes[end]) {
            end += 1;
        }
        let text = &self.src[start..end];
        let digits = text.trim_start_matches(['-', '+']);
        if digits.starts_with('.') {
            return Err(self.error(
                start,
                format!(
                    "malformed number `{}`: a digit must come before the decimal point (write `0{}`)",
                    echo(text),
                    echo(digits)
                ),
            ));
        }
        if !digits.starts_with(|c: char| c.is_ascii_digit()) || digits.len() + 1 < text.len() {
            return Err(self.error(start, format!("malformed number `{}`", echo(text))));
        }
        // Rust's float grammar is a superset of the format's except for
        // `inf` and `nan`, which the digit check above already excludes.
        let Ok(value) = text.parse::<f64>() else {
            return Err(self.error(start, format!("malformed number `{}`", echo(text))));
        };
        if !value.is_finite() {
            return Err(self.error(start, format!("number `{}` is out of range", echo(text))));
        }
        let integer = if text.bytes().all(|b| b.is_ascii_digit()) {
            text.parse::<u64>().ok()
        } else {
            None
        };
        self.pos = end;
        Ok(TokenKind::Number { value, integer, text })
    }
}

/// The token stream of one file, with one token of look-ahead.
///
/// The per-token methods are `#[inline]`: the preamble and body parsers
/// call them from other modules, which may be other codegen units, and
/// without it they were not inlined there (TagAvoid parsed 5 % slower
/// than when the parser was one module).
pub(super) struct Tokens<'a> {
    lexer: Lexer<'a>,
    peeked: Option<Token<'a>>,
    file: &'a str,
    warnings: Vec<Warning>,
    /// The memory the read may take, in bytes ([`crate::ReadOptions`]).
    budget: u64,
}

impl<'a> Tokens<'a> {
    /// `file` names the source in messages. The memory budget is
    /// unlimited until [`Tokens::with_budget`] sets it.
    pub fn new(text: &'a str, file: &'a str) -> Self {
        Self {
            lexer: Lexer::new(text),
            peeked: None,
            file,
            warnings: Vec::new(),
            budget: u64::MAX,
        }
    }

    /// These tokens with a memory budget of `bytes`.
    pub fn with_budget(self, bytes: u64) -> Self {
        Self { budget: bytes, ..self }
    }

    /// The length of the text, in bytes.
    pub fn text_len(&self) -> u64 {
        self.lexer.src.len() as u64
    }

    /// [`Error::MemoryBudget`] at `pos` if `footprint` exceeds the budget;
    /// `what` says what needs the memory.
    pub fn check_budget(&self, pos: Pos, footprint: &Footprint, what: impl FnOnce() -> String) -> Result<()> {
        let estimated = footprint.bytes();
        if estimated <= self.budget {
            return Ok(());
        }
        Err(Error::MemoryBudget {
            pos: self.source_pos(pos),
            what: what(),
            estimated,
            budget: self.budget,
        })
    }

    #[inline]
    pub fn next(&mut self) -> Result<Token<'a>> {
        if let Some(t) = self.peeked.take() {
            return Ok(t);
        }
        self.lexer.next_token().map_err(|e| {
            self.error_at(
                Pos {
                    line: e.line,
                    column: e.column,
                },
                e.message,
            )
        })
    }

    #[inline]
    pub fn peek(&mut self) -> Result<Token<'a>> {
        if let Some(t) = self.peeked {
            return Ok(t);
        }
        let t = self.next()?;
        self.peeked = Some(t);
        Ok(t)
    }

    pub fn source_pos(&self, pos: Pos) -> SourcePos {
        SourcePos::new(self.file, pos.line as usize, pos.column as usize)
    }

    pub fn error_at(&self, pos: Pos, message: impl Into<String>) -> Error {
        Error::parse(self.source_pos(pos), message)
    }

    pub fn error(&self, tok: &Token<'_>, message: impl Into<String>) -> Error {
        self.error_at(tok.pos(), message)
    }

    pub fn warn(&mut self, pos: Pos, message: impl Into<String>) {
        let pos = self.source_pos(pos);
        self.warnings.push(Warning {
            pos,
            message: message.into(),
        });
    }

    pub fn into_warnings(self) -> Vec<Warning> {
        self.warnings
    }

    #[inline]
    pub fn expect_colon(&mut self, after: &str) -> Result<()> {
        let t = self.next()?;
        if t.kind == TokenKind::Colon {
            Ok(())
        } else {
            Err(self.error(&t, format!("expected `:` after `{after}`, found {}", t.kind)))
        }
    }

    /// A number in [0, 1]; `what` describes it for messages, and is only
    /// formatted when there is one.
    #[inline]
    pub fn probability(&mut self, what: impl FnOnce() -> String) -> Result<f64> {
        let t = self.next()?;
        match t.kind {
            TokenKind::Number { value, .. } if (0.0..=1.0).contains(&value) => Ok(value),
            TokenKind::Number { text, .. } => Err(self.error(
                &t,
                format!("probability `{}` is outside [0, 1] ({})", echo(text), what()),
            )),
            _ => Err(self.error(&t, format!("expected a probability for {}, found {}", what(), t.kind))),
        }
    }

    /// Any number; `what` describes it for messages.
    #[inline]
    pub fn real(&mut self, what: impl FnOnce() -> String) -> Result<f64> {
        let t = self.next()?;
        match t.kind {
            TokenKind::Number { value, .. } => Ok(value),
            _ => Err(self.error(&t, format!("expected a number for {}, found {}", what(), t.kind))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kinds(src: &str) -> Vec<TokenKind<'_>> {
        let mut lx = Lexer::new(src);
        let mut out = Vec::new();
        loop {
            let t = lx.next_token().unwrap();
            if t.kind == TokenKind::Eof {
                return out;
            }
            out.push(t.kind);
        }
    }

    #[test]
    fn splits_glued_colons_and_reads_exponents() {
        let k = kinds("T:listen : * # comment\n 1.5e-3 -2 3");
        assert_eq!(k[0], TokenKind::Word("T"));
        assert_eq!(k[1], TokenKind::Colon);
        assert_eq!(k[2], TokenKind::Word("listen"));
        assert_eq!(k[4], TokenKind::Star);
        assert!(matches!(k[5], TokenKind::Number { value, integer: None, .. } if value == 1.5e-3));
        assert!(matches!(k[6], TokenKind::Number { value, integer: None, .. } if value == -2.0));
        assert!(matches!(k[7], TokenKind::Number { integer: Some(3), .. }));
    }

    #[test]
    fn positions_count_lines_and_columns() {
        let mut lx = Lexer::new("a\n  b");
        lx.next_token().unwrap();
        let t = lx.next_token().unwrap();
        assert_eq!((t.line, t.column), (2, 3));
    }

    #[test]
    fn columns_count_characters_on_from_the_last_token() {
        // Many tokens on one line, then a second line: each column as the
        // token's character offset in its line says.
        let first: Vec<String> = (0..300).map(|i| format!("w{i}")).collect();
        let first = first.join(" ");
        let src = format!("{first}\n  x :y # é€ comment\n  z é");
        let mut expected = Vec::new();
        for (l, line) in src.lines().enumerate() {
            let line = line.split('#').next().unwrap_or("");
            let mut prev = ' ';
            for (c, ch) in line.chars().enumerate() {
                if ch != ' ' && (prev == ' ' || ch == ':' || prev == ':') {
                    expected.push((l as u32 + 1, c as u32 + 1));
                }
                prev = ch;
            }
        }
        let mut lx = Lexer::new(&src);
        let mut at = Vec::new();
        loop {
            match lx.next_token() {
                Ok(t) if t.kind == TokenKind::Eof => break,
                Ok(t) => at.push((t.line, t.column)),
                Err(e) => {
                    // `é` at line 3, column 5: one column, not two bytes.
                    at.push((e.line, e.column));
                    break;
                }
            }
        }
        assert_eq!(at.len(), 300 + 3 + 2);
        assert_eq!(at, expected);
        assert_eq!(at.last(), Some(&(3, 5)));
    }

    #[test]
    fn a_model_on_one_line_is_lexed_in_linear_time() {
        // 20 000 tokens on one line: the columns read each byte once, not
        // once per token after it.
        let src = "1 ".repeat(20_000);
        let mut lx = Lexer::new(&src);
        let mut tokens = 0;
        while lx.next_token().map(|t| t.kind != TokenKind::Eof) == Ok(true) {
            tokens += 1;
        }
        assert_eq!(tokens, 20_000);
        assert!(
            lx.scanned.get() <= src.len(),
            "{} bytes read for {}",
            lx.scanned.get(),
            src.len()
        );
    }

    #[test]
    fn rejects_leading_dot_and_garbage() {
        let e = Lexer::new("  .5").next_token().unwrap_err();
        assert_eq!((e.line, e.column), (1, 3));
        assert!(e.message.contains("0.5"), "{}", e.message);
        assert!(Lexer::new("1.2.3").next_token().is_err());
        assert!(Lexer::new("12abc").next_token().is_err());
        assert!(Lexer::new("\u{1}").next_token().is_err());
        assert!(Lexer::new("1e999").next_token().is_err());
    }

    #[test]
    fn peek_does_not_consume_and_errors_carry_the_file() {
        let mut t = Tokens::new("x\n 0.5 2", "f.pomdp");
        assert_eq!(t.peek().unwrap().kind, TokenKind::Word("x"));
        assert_eq!(t.next().unwrap().kind, TokenKind::Word("x"));
        assert_eq!(t.probability(|| "p".into()).unwrap(), 0.5);
        let e = t.probability(|| "the second entry".into()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "f.pomdp:2:6: probability `2` is outside [0, 1] (the second entry)"
        );
        assert_eq!(t.next().unwrap().kind, TokenKind::Eof);
    }
}
