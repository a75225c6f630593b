//! The source cut into tokens for the formatter and the editor: the pieces the grammar's
//! atomic rules match (names and keywords, numbers, strings, units, operators and brackets)
//! and the comments the grammar skips. Strings, declaration units and scenario units
//! (`deg/s`) are taken whole from the syntax tree's spans, because only the parser knows
//! whether a `[` opens a unit or a matrix, and so is the knowledge of which `-` negates;
//! everything else is lexical.

use super::ast;
use crate::diag::Span;
use crate::numeric::sort::CompactSort;
use std::collections::BTreeSet;

/// The tokens of `src`, using its syntax tree when it parsed (without one, strings are found
/// lexically and units are not told apart from brackets).
pub(crate) fn lex_file(src: &str, file: Option<&ast::File>) -> Vec<Tok> {
    let mut marks = Marks::default();
    if let Some(f) = file {
        f.visit(&mut marks);
    }
    marks.opaque.compact_sort();
    lex(src, &marks.opaque, &marks.unary, file.is_none())
}

/// What the lexer needs from the syntax tree.
#[derive(Default)]
struct Marks {
    opaque: Vec<Span>,
    unary: BTreeSet<u32>,
}

impl ast::Visit for Marks {
    fn expr(&mut self, e: &ast::Expr) {
        if let ast::ExprKind::Neg(_) = e.kind {
            self.unary.insert(e.span.start);
        }
    }
    fn qty(&mut self, q: &ast::Qty) {
        // A quantity's span starts at its sign when it has one (and at a number, which is
        // no `-` token, when it has none).
        self.unary.insert(q.span.start);
        if let Some((_, s)) = q.unit {
            self.opaque.push(s);
        }
    }
    fn text(&mut self, s: &ast::Str) {
        self.opaque.push(s.span);
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kind {
    /// A name or keyword (the grammar does not reserve keywords).
    Word,
    Number,
    /// A string, a `[unit]` or a scenario unit: printed exactly as written.
    Opaque,
    /// `// ...` up to the end of its line, trailing blanks removed.
    Comment,
    /// One punctuation character: `+ - * / ^ = , ( ) [ ] { }`.
    Punct(u8),
}

#[derive(Clone, Copy, Debug)]
pub(crate) struct Tok {
    pub kind: Kind,
    pub start: u32,
    pub end: u32,
    /// A `-` that negates (the syntax tree's `Neg` or a quantity's sign), not a subtraction.
    pub unary: bool,
}

impl Tok {
    pub fn is(&self, c: u8) -> bool {
        self.kind == Kind::Punct(c)
    }
    pub fn is_comment(&self) -> bool {
        self.kind == Kind::Comment
    }
    pub fn opens(&self) -> bool {
        matches!(self.kind, Kind::Punct(b'(' | b'[' | b'{'))
    }
    pub fn closes(&self) -> bool {
        matches!(self.kind, Kind::Punct(b')' | b']' | b'}'))
    }
}

/// Cuts `src` into tokens. `opaque` are the spans of strings and units (sorted by start),
/// `unary` the byte offsets of negating minus signs; with `strings`, a `"` starts a string
/// that runs to the next `"` on its line.
fn lex(src: &str, opaque: &[Span], unary: &BTreeSet<u32>, strings: bool) -> Vec<Tok> {
    let b = src.as_bytes();
    let mut toks = Vec::new();
    let mut next_opaque = 0;
    let mut i = 0;
    let tok = |kind, start: usize, end: usize| Tok {
        kind,
        start: start as u32,
        end: end as u32,
        unary: false,
    };
    while i < b.len() {
        while next_opaque < opaque.len() && (opaque[next_opaque].start as usize) < i {
            next_opaque += 1;
        }
        if let Some(s) = opaque.get(next_opaque)
            && s.start as usize == i
        {
            toks.push(tok(Kind::Opaque, i, s.end as usize));
            i = s.end as usize;
            next_opaque += 1;
            continue;
        }
        let c = b[i];
        if strings && c == b'"' {
            let line_end = src[i..].find('\n').map_or(b.len(), |n| i + n);
            let end = src[i + 1..line_end]
                .find('"')
                .map_or(line_end, |n| i + 1 + n + 1);
            toks.push(tok(Kind::Opaque, i, end));
            i = end;
        } else if c.is_ascii_whitespace() {
            i += 1;
        } else if c == b'/' && b.get(i + 1) == Some(&b'/') {
            let end = src[i..].find('\n').map_or(b.len(), |n| i + n);
            let text = src[i..end].trim_end();
            toks.push(tok(Kind::Comment, i, i + text.len()));
            i = end;
        } else if c.is_ascii_digit() || (c == b'.' && b.get(i + 1).is_some_and(u8::is_ascii_digit))
        {
            let end = number_end(b, i);
            toks.push(tok(Kind::Number, i, end));
            i = end;
        } else if c.is_ascii_alphabetic() || c == b'_' {
            let mut end = i + 1;
            while end < b.len() && (b[end].is_ascii_alphanumeric() || b[end] == b'_') {
                end += 1;
            }
            toks.push(tok(Kind::Word, i, end));
            i = end;
        } else {
            // Punctuation is ASCII in a file that parsed; anything else is kept whole.
            let len = src[i..].chars().next().map_or(1, char::len_utf8);
            let mut t = tok(Kind::Punct(c), i, i + len);
            t.unary = c == b'-' && unary.contains(&(i as u32));
            toks.push(t);
            i += len;
        }
    }
    toks
}

/// The end of the number starting at `i`, as the grammar's `number` rule reads it:
/// `digits [. digits*] | . digits`, then an optional exponent `e [+-] digits`.
fn number_end(b: &[u8], i: usize) -> usize {
    let digits = |mut j: usize| {
        while j < b.len() && b[j].is_ascii_digit() {
            j += 1;
        }
        j
    };
    let mut j = digits(i);
    if j < b.len() && b[j] == b'.' {
        j = digits(j + 1);
    }
    if j < b.len() && (b[j] == b'e' || b[j] == b'E') {
        let mut k = j + 1;
        if k < b.len() && (b[k] == b'+' || b[k] == b'-') {
            k += 1;
        }
        if k < b.len() && b[k].is_ascii_digit() {
            j = digits(k);
        }
    }
    j
}
