//! The canonical layout of `.rt` specs: what `robc fmt` writes and the language server's
//! formatting returns (issue 16 item 2; the rules are listed in docs/language.md, "Layout").
//!
//! Consumes source text and produces the same spec laid out canonically, or the syntax
//! error that stops it. The syntax tree decides the structure (statements, blocks, matrix
//! rows, which minus signs negate); the text is re-spaced token by token, so numbers,
//! names, strings, units and parentheses stay exactly as written. Comments come from a
//! lexical scan and stay with the statement, row, binding or expression line they were
//! written at. Before it is returned the output is parsed again and must give the same
//! syntax tree (spans aside): formatting never changes what a spec means.

#[cfg(test)]
mod tests;

use crate::diag::{Diagnostic, Span};
use crate::syntax::tokens::{self, Kind, Tok};
use crate::syntax::{self, ast};

/// Lines longer than this put an operating point's bindings one per line.
pub const MAX_WIDTH: usize = 100;
/// One level of indentation.
const INDENT: usize = 4;

/// Formats a whole `.rt` source. Errors: the first syntax error (as `robc check` reports
/// it), or E0602 if the layout would change the syntax tree (a bug in the formatter,
/// reported rather than written).
pub fn format(source: &str) -> Result<String, Diagnostic> {
    let file = syntax::parse(source)?;
    let out = Formatter::new(source, &file).file(&file);
    let same = out
        .as_deref()
        .ok()
        .and_then(|o| syntax::parse(o).ok())
        .is_some_and(|again| shape(&again) == shape(&file));
    match out {
        Ok(text) if same => Ok(text),
        _ => Err(Diagnostic::error(
            "E0602",
            "robc fmt cannot lay out this file without changing its meaning",
        )
        .with_primary(Span::new(0, 0), "the file is left as it is")
        .with_help("please report this file; `robc check` still accepts it")),
    }
}

/// The syntax tree with every span erased: what must not change. (The tree's `Debug` form
/// prints every field, so two trees with equal shapes are equal but for positions.)
pub(crate) fn shape(file: &ast::File) -> String {
    erase_spans(&format!("{file:?}"))
}

/// Replaces every `Span { start: N, end: M }` in a `Debug` rendering by `Span`.
pub(crate) fn erase_spans(debug: &str) -> String {
    const OPEN: &str = "Span { start: ";
    let mut out = String::with_capacity(debug.len());
    let mut rest = debug;
    while let Some(i) = rest.find(OPEN) {
        out.push_str(&rest[..i]);
        out.push_str("Span");
        rest = &rest[i + OPEN.len()..];
        rest = rest.find('}').map_or("", |j| &rest[j + 1..]);
    }
    out.push_str(rest);
    out
}

/// A layout step that met a token it has no place for (the output check would catch it;
/// this stops earlier).
struct Unplaced;

type Lines = Vec<String>;

/// A statement, declaration or binding: anything that a block holds.
#[derive(Clone, Copy)]
enum Stmt<'a> {
    Top(&'a ast::Item),
    Model(&'a ast::ModelItem),
    Design(&'a ast::DesignItem),
    Scenario(&'a ast::ScenarioItem),
    Controller(&'a ast::ControllerItem),
    Binding(&'a ast::Binding),
}

impl Stmt<'_> {
    fn span(self) -> Span {
        use ast::{DesignItem as D, ModelItem as M, ScenarioItem as S};
        match self {
            Stmt::Top(ast::Item::Model(m)) => m.span,
            Stmt::Top(ast::Item::Design(d)) => d.span,
            Stmt::Top(ast::Item::Scenario(s)) => s.span,
            Stmt::Model(M::Matrix(m)) | Stmt::Design(D::Matrix(m)) => m.span,
            Stmt::Model(
                M::Const { span, .. }
                | M::Uncertain { span, .. }
                | M::Signal { span, .. }
                | M::Output { span, .. }
                | M::Let { span, .. }
                | M::Der { span, .. }
                | M::OperatingPoint { span, .. },
            ) => *span,
            Stmt::Design(
                D::Track { span, .. }
                | D::Epsilon { span, .. }
                | D::CoreDegree { span, .. }
                | D::GainBound { span, .. }
                | D::Controller { span, .. },
            ) => *span,
            Stmt::Controller(
                ast::ControllerItem::Rate { span, .. }
                | ast::ControllerItem::Period { span, .. }
                | ast::ControllerItem::Delay { span, .. }
                | ast::ControllerItem::Limit { span, .. }
                | ast::ControllerItem::AntiWindup { span, .. },
            ) => *span,
            Stmt::Scenario(
                S::Duration { span, .. }
                | S::Step { span, .. }
                | S::Reference { span, .. }
                | S::Disturbance { span, .. }
                | S::Fault { span, .. }
                | S::Limit { span, .. }
                | S::RunValues { span, .. }
                | S::RunGrid { span, .. }
                | S::Integrator { span, .. },
            ) => *span,
            Stmt::Binding(b) => b.span,
        }
    }
}

/// Statements whose parts are aligned in columns when several of one class follow each
/// other, one per line (`const`s' `=`, units and descriptions; `let`s' and `der`s' `=`).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Class {
    Const,
    Uncertain,
    Signal,
    Let,
    Der,
}

impl Class {
    /// The separator printed before each column after the first.
    fn separators(self) -> &'static [&'static str] {
        match self {
            Class::Const => &[" ", "  ", "  "],
            Class::Uncertain => &[" ", " ", "  ", "  "],
            Class::Signal => &["  ", "  "],
            Class::Let | Class::Der => &[" "],
        }
    }
}

/// One element of a block: a statement or a comment on its own line.
struct Entry<'a> {
    what: EntryKind<'a>,
    /// Whether the source has a blank line before it.
    blank_before: bool,
    /// A comment after it on its line (token index).
    trailing: Option<usize>,
}

enum EntryKind<'a> {
    Stmt(Stmt<'a>),
    Comment(usize),
}

/// The statements of a block and the comments around them.
struct Block<'a> {
    /// A comment on the line of the opening `{`.
    header_comment: Option<usize>,
    entries: Vec<Entry<'a>>,
}

struct Formatter<'a> {
    src: &'a str,
    toks: Vec<Tok>,
    /// Comments already written (by token index); the rest of a statement's comments go
    /// above it.
    placed: Vec<bool>,
}

impl<'a> Formatter<'a> {
    fn new(src: &'a str, file: &ast::File) -> Formatter<'a> {
        let toks = tokens::lex_file(src, Some(file));
        let placed = vec![false; toks.len()];
        Formatter { src, toks, placed }
    }

    fn text(&self, i: usize) -> &'a str {
        let t = &self.toks[i];
        &self.src[t.start as usize..t.end as usize]
    }

    /// The token indices inside `span`.
    fn range(&self, span: Span) -> std::ops::Range<usize> {
        let lo = self.toks.partition_point(|t| t.start < span.start);
        let hi = self.toks.partition_point(|t| t.start < span.end);
        lo..hi
    }

    /// Newlines in the source between the end of token `a` (or the file start) and the
    /// start of token `b`.
    fn newlines_before(&self, b: usize, after: Option<usize>) -> usize {
        let from = after.map_or(0, |a| self.toks[a].end as usize);
        let to = self.toks[b].start as usize;
        self.src[from.min(to)..to].matches('\n').count()
    }

    fn comment(&mut self, i: usize) -> String {
        self.placed[i] = true;
        self.text(i).to_string()
    }

    // ---- files and blocks -----------------------------------------------------------------

    fn file(&mut self, file: &ast::File) -> Result<String, Unplaced> {
        let stmts: Vec<Stmt> = file.items.iter().map(Stmt::Top).collect();
        let block = self.block(0..self.toks.len(), None, &stmts)?;
        let mut lines: Lines = Vec::new();
        let mut prev_stmt = false;
        for (k, e) in block.entries.iter().enumerate() {
            let this_stmt = matches!(e.what, EntryKind::Stmt(_));
            // Top-level items are always one blank line apart, and so is a comment after
            // one; elsewhere the source's blank lines are kept.
            if k > 0 && (e.blank_before || prev_stmt) {
                lines.push(String::new());
            }
            prev_stmt = this_stmt;
            let mut part = match e.what {
                EntryKind::Stmt(s) => self.stmt(s, 0)?,
                EntryKind::Comment(c) => vec![self.comment(c)],
            };
            self.attach(&mut part, e.trailing);
            lines.extend(part);
        }
        let mut out = lines.join("\n");
        out.push('\n');
        if out.trim().is_empty() {
            out.clear();
        }
        Ok(out)
    }

    /// Splits the tokens `inner` of a block (between its braces, or the whole file) into
    /// entries: the statements `stmts` (in order) and the comments between them. Commas
    /// between statements (an operating point's bindings) are skipped. `open` is the
    /// opening brace, whose line a comment may share.
    fn block<'s>(
        &self,
        inner: std::ops::Range<usize>,
        open: Option<usize>,
        stmts: &[Stmt<'s>],
    ) -> Result<Block<'s>, Unplaced> {
        let mut block = Block {
            header_comment: None,
            entries: Vec::new(),
        };
        let mut next = 0;
        let mut prev = open;
        let mut i = inner.start;
        while i < inner.end {
            let t = self.toks[i];
            let newlines = self.newlines_before(i, prev);
            if t.is_comment() {
                let trailing_slot = newlines == 0
                    && prev.is_some()
                    && match block.entries.last() {
                        Some(e) => e.trailing.is_none(),
                        None => block.header_comment.is_none(),
                    };
                if trailing_slot {
                    match block.entries.last_mut() {
                        Some(e) => e.trailing = Some(i),
                        None => block.header_comment = Some(i),
                    }
                } else {
                    // A comment on a line whose trailing slot is taken (after the comma
                    // that follows a binding with its own comment: `x = 0 // a` then
                    // `, // b`) goes on its own line.
                    block.entries.push(Entry {
                        what: EntryKind::Comment(i),
                        blank_before: newlines >= 2,
                        trailing: None,
                    });
                }
                prev = Some(i);
                i += 1;
            } else if t.is(b',') {
                prev = Some(i);
                i += 1;
            } else {
                let Some(s) = stmts
                    .get(next)
                    .copied()
                    .filter(|s| s.span().start == t.start)
                else {
                    return Err(Unplaced);
                };
                next += 1;
                let r = self.range(s.span());
                block.entries.push(Entry {
                    what: EntryKind::Stmt(s),
                    blank_before: newlines >= 2,
                    trailing: None,
                });
                prev = Some(r.end - 1);
                i = r.end;
            }
        }
        if next != stmts.len() {
            return Err(Unplaced);
        }
        Ok(block)
    }

    /// Appends a trailing comment to the last line.
    fn attach(&mut self, lines: &mut Lines, trailing: Option<usize>) {
        if let Some(c) = trailing {
            let text = self.comment(c);
            match lines.last_mut() {
                Some(l) => {
                    l.push_str("  ");
                    l.push_str(&text);
                }
                None => lines.push(text),
            }
        }
    }

    /// The lines of a block's entries at `indent`, with statements of one class aligned;
    /// `separator` ends every statement line (`,` between an operating point's bindings).
    fn entries(
        &mut self,
        block: &Block<'_>,
        indent: usize,
        separator: &str,
    ) -> Result<Lines, Unplaced> {
        let pad = " ".repeat(indent);
        let mut lines = Vec::new();
        let mut k = 0;
        while k < block.entries.len() {
            let e = &block.entries[k];
            if k > 0 && e.blank_before {
                lines.push(String::new());
            }
            match e.what {
                EntryKind::Comment(c) => {
                    let text = self.comment(c);
                    lines.push(format!("{pad}{text}"));
                    k += 1;
                }
                EntryKind::Stmt(s) => {
                    // A run of statements of one class, each on one line, is aligned.
                    let mut group = Vec::new();
                    if let Some((class, cells)) = self.cells(s) {
                        group.push((k, cells));
                        while let Some(next) = block.entries.get(k + group.len())
                            && !next.blank_before
                            && let EntryKind::Stmt(n) = next.what
                            && let Some((c, cells)) = self.cells(n)
                            && c == class
                        {
                            group.push((k + group.len(), cells));
                        }
                        for (j, text) in align(class, &group) {
                            let mut part = vec![format!("{pad}{text}{separator}")];
                            self.attach(&mut part, block.entries[j].trailing);
                            lines.extend(part);
                        }
                        k += group.len();
                    } else {
                        let mut part = self.stmt(s, indent)?;
                        if let Some(last) = part.last_mut() {
                            last.push_str(separator);
                        }
                        self.attach(&mut part, e.trailing);
                        lines.extend(part);
                        k += 1;
                    }
                }
            }
        }
        Ok(lines)
    }

    /// `HEADER {` + the entries + `}` for a block item at `indent` whose statements are
    /// `stmts`; `header` is the token range before the opening brace.
    fn braced(
        &mut self,
        span: Span,
        stmts: &[Stmt<'_>],
        indent: usize,
        separator: &str,
        one_line: bool,
    ) -> Result<Lines, Unplaced> {
        let r = self.range(span);
        let open = (r.start..r.end)
            .find(|&i| self.toks[i].is(b'{'))
            .ok_or(Unplaced)?;
        let close = r.end - 1;
        if !self.toks[close].is(b'}') {
            return Err(Unplaced);
        }
        let mut lines = indented(indent, self.flow(r.start..open, indent + INDENT));
        let block = self.block(open + 1..close, Some(open), stmts)?;
        if block.entries.is_empty()
            && block.header_comment.is_none()
            && !self.toks[open - 1].is_comment()
        {
            lines.last_mut().ok_or(Unplaced)?.push_str(" {}");
            return Ok(lines);
        }
        if one_line && block.header_comment.is_none() {
            // No comment in the braces nor in the header (which would end the line).
            let no_comments = (r.start..close).all(|i| !self.toks[i].is_comment());
            if no_comments && block.entries.iter().all(|e| e.trailing.is_none()) {
                let parts: Vec<String> = stmts
                    .iter()
                    .map(|s| self.stmt(*s, 0).map(|l| l.join(" ")))
                    .collect::<Result<_, _>>()?;
                let line = format!("{} {{ {} }}", lines.join(" "), parts.join(", "));
                if line.chars().count() <= MAX_WIDTH && lines.len() == 1 {
                    return Ok(vec![line]);
                }
            }
        }
        if self.toks[open - 1].is_comment() {
            // The header ends in a comment: the brace goes on the next line.
            lines.push(format!("{}{{", " ".repeat(indent)));
        } else {
            lines.last_mut().ok_or(Unplaced)?.push_str(" {");
        }
        self.attach(&mut lines, block.header_comment);
        lines.extend(self.entries(&block, indent + INDENT, separator)?);
        lines.push(format!("{}}}", " ".repeat(indent)));
        Ok(lines)
    }

    // ---- statements -----------------------------------------------------------------------

    /// The lines of one statement at `indent` (its own comments included; any the layout
    /// has no place for go above it).
    fn stmt(&mut self, s: Stmt<'_>, indent: usize) -> Result<Lines, Unplaced> {
        let span = s.span();
        let mut lines = match s {
            Stmt::Top(ast::Item::Model(m)) => {
                let stmts: Vec<Stmt> = m.items.iter().map(Stmt::Model).collect();
                self.braced(span, &stmts, indent, "", false)?
            }
            Stmt::Top(ast::Item::Design(d)) => {
                let stmts: Vec<Stmt> = d.items.iter().map(Stmt::Design).collect();
                self.braced(span, &stmts, indent, "", false)?
            }
            Stmt::Top(ast::Item::Scenario(sc)) => {
                let stmts: Vec<Stmt> = sc.items.iter().map(Stmt::Scenario).collect();
                self.braced(span, &stmts, indent, "", false)?
            }
            Stmt::Design(ast::DesignItem::Controller { items, .. }) => {
                // One statement per line: the block's statements are not comma-separated.
                let stmts: Vec<Stmt> = items.iter().map(Stmt::Controller).collect();
                self.braced(span, &stmts, indent, "", false)?
            }
            Stmt::Model(ast::ModelItem::OperatingPoint { bindings, .. }) => {
                let stmts: Vec<Stmt> = bindings.iter().map(Stmt::Binding).collect();
                self.braced(span, &stmts, indent, ",", true)?
            }
            Stmt::Model(ast::ModelItem::Matrix(m)) | Stmt::Design(ast::DesignItem::Matrix(m)) => {
                self.matrix_assign(m, indent)?
            }
            _ => indented(indent, self.flow(self.range(span), indent + INDENT)),
        };
        let r = self.range(span);
        let above: Vec<String> = r
            .filter(|&i| self.toks[i].is_comment() && !self.placed[i])
            .collect::<Vec<_>>()
            .into_iter()
            .map(|i| format!("{}{}", " ".repeat(indent), self.comment(i)))
            .collect();
        if !above.is_empty() {
            lines.splice(0..0, above);
        }
        Ok(lines)
    }

    /// The aligned columns of a one-line statement of an aligned class, or None (another
    /// kind of statement, or one with a comment inside).
    fn cells(&self, s: Stmt<'_>) -> Option<(Class, Vec<String>)> {
        use ast::ModelItem as M;
        let Stmt::Model(item) = s else { return None };
        let starts = |d: &ast::Doc| {
            [
                d.unit.as_ref().map(|u| u.span.start),
                d.description.as_ref().map(|u| u.span.start),
            ]
        };
        let (class, bounds): (Class, Vec<Option<u32>>) = match item {
            M::Const {
                name, doc, span, ..
            } => {
                let [u, d] = starts(doc);
                (
                    Class::Const,
                    vec![Some(span.start), Some(name.span.end), u, d],
                )
            }
            M::Uncertain {
                name,
                interval_span,
                doc,
                span,
                ..
            } => {
                let [u, d] = starts(doc);
                (
                    Class::Uncertain,
                    vec![
                        Some(span.start),
                        Some(name.span.end),
                        Some(interval_span.end),
                        u,
                        d,
                    ],
                )
            }
            M::Signal { doc, span, .. } | M::Output { doc, span, .. } => {
                let [u, d] = starts(doc);
                (Class::Signal, vec![Some(span.start), u, d])
            }
            M::Let { name, span, .. } => (Class::Let, vec![Some(span.start), Some(name.span.end)]),
            M::Der { name, span, .. } => (Class::Der, vec![Some(span.start), Some(name.span.end)]),
            _ => return None,
        };
        let r = self.range(s.span());
        if r.clone().any(|i| self.toks[i].is_comment()) {
            return None;
        }
        let mut cells = vec![Vec::new(); bounds.len()];
        for i in r {
            let start = self.toks[i].start;
            let col = bounds
                .iter()
                .rposition(|b| b.is_some_and(|b| b <= start))
                .unwrap_or(0);
            cells[col].push(i);
        }
        Some((
            class,
            cells
                .iter()
                .map(|c| self.inline(c.iter().copied()))
                .collect(),
        ))
    }

    /// `NAME = [...]`: a list of two or more rows (or with comments between its entries)
    /// has one row per line, aligned after its opening bracket.
    fn matrix_assign(&mut self, m: &ast::MatrixAssign, indent: usize) -> Result<Lines, Unplaced> {
        let r = self.range(m.span);
        let lit = self.range(m.value.span());
        let head = self.inline(r.start..lit.start);
        let col = indent + head.len() + 1;
        let mut lines = self.list(&m.value, lit, col)?;
        let first = lines.first_mut().ok_or(Unplaced)?;
        first.insert_str(0, &format!("{}{head} ", " ".repeat(indent)));
        Ok(lines)
    }

    /// A bracketed list whose `[` is at column `col`. The first line is returned without
    /// indentation, later lines with it.
    fn list(
        &mut self,
        lit: &ast::MatrixLit,
        r: std::ops::Range<usize>,
        col: usize,
    ) -> Result<Lines, Unplaced> {
        let ast::MatrixLit::List(elems, _) = lit else {
            return Err(Unplaced);
        };
        let (open, close) = (r.start, r.end.checked_sub(1).ok_or(Unplaced)?);
        if !self.toks[open].is(b'[') || !self.toks[close].is(b']') {
            return Err(Unplaced);
        }
        let groups = self.split_commas(open + 1..close);
        if groups.len() != elems.len() {
            return Err(Unplaced);
        }
        // Comments before the first entry or after the last go above the statement; only
        // those between and inside the entries shape the layout.
        let inner = groups
            .first()
            .map_or(0..0, |f| f.start..groups[groups.len() - 1].end);
        let has_comment = inner.clone().any(|i| self.toks[i].is_comment());
        let rows = elems.len() >= 2
            && (has_comment || elems.iter().all(|e| matches!(e, ast::MatrixLit::List(..))));
        let pad = " ".repeat(col + 1);
        let mut lines: Lines = vec!["[".to_string()];
        for (k, (elem, g)) in elems.iter().zip(&groups).enumerate() {
            if k > 0 && rows {
                lines.last_mut().ok_or(Unplaced)?.push(',');
                // Comments between two rows: on the earlier row's line if written there,
                // else on lines of their own above the next row.
                for i in groups[k - 1].end..g.start {
                    if !self.toks[i].is_comment() {
                        continue;
                    }
                    let own_line = self.newlines_before(i, Some(i - 1)) > 0;
                    let text = self.comment(i);
                    let last = lines.last_mut().ok_or(Unplaced)?;
                    if own_line || last.contains("//") {
                        lines.push(format!("{pad}{text}"));
                    } else {
                        last.push_str("  ");
                        last.push_str(&text);
                    }
                }
                lines.push(pad.clone());
            } else if k > 0 {
                lines.last_mut().ok_or(Unplaced)?.push_str(", ");
            }
            let mut part = match elem {
                ast::MatrixLit::List(..) => self.list(elem, g.clone(), col + 1)?,
                ast::MatrixLit::Scalar(_) => self.flow(g.clone(), col + 1 + INDENT),
            };
            let first = part.remove(0);
            lines.last_mut().ok_or(Unplaced)?.push_str(&first);
            lines.extend(part);
        }
        lines.last_mut().ok_or(Unplaced)?.push(']');
        Ok(lines)
    }

    /// The entries of a list between its brackets: token ranges split at the commas of
    /// depth 0 (a trailing comma gives no entry). Comments before an entry's first token
    /// are left between the ranges.
    fn split_commas(&self, inner: std::ops::Range<usize>) -> Vec<std::ops::Range<usize>> {
        let mut groups = Vec::new();
        let mut depth = 0usize;
        let mut start = inner.start;
        let end_of = |start: usize, end: usize, groups: &mut Vec<std::ops::Range<usize>>| {
            // Skip leading comments; a range of comments only is no entry.
            let first = (start..end).find(|&i| !self.toks[i].is_comment());
            if let Some(first) = first {
                let last = (first..end)
                    .rev()
                    .find(|&i| !self.toks[i].is_comment())
                    .unwrap_or(first);
                groups.push(first..last + 1);
            }
        };
        for i in inner.clone() {
            let t = self.toks[i];
            if t.opens() {
                depth += 1;
            } else if t.closes() {
                depth = depth.saturating_sub(1);
            } else if depth == 0 && t.is(b',') {
                end_of(start, i, &mut groups);
                start = i + 1;
            }
        }
        end_of(start, inner.end, &mut groups);
        groups
    }

    // ---- tokens to text ---------------------------------------------------------------------

    /// Tokens on one line, spaced canonically. Comments are skipped (the statement puts
    /// them above itself).
    fn inline(&self, toks: impl IntoIterator<Item = usize>) -> String {
        let mut line = String::new();
        let mut prev: Option<Tok> = None;
        let list: Vec<usize> = toks.into_iter().collect();
        for (k, &i) in list.iter().enumerate() {
            let t = self.toks[i];
            if t.is_comment() || self.dropped_comma(&list, k) {
                continue;
            }
            if let Some(p) = prev
                && space_between(&p, &t)
            {
                line.push(' ');
            }
            line.push_str(self.text(i));
            prev = Some(t);
        }
        line
    }

    /// A trailing comma before a closing bracket is left out.
    fn dropped_comma(&self, list: &[usize], k: usize) -> bool {
        self.toks[list[k]].is(b',')
            && list[k + 1..]
                .iter()
                .find(|&&j| !self.toks[j].is_comment())
                .is_some_and(|&j| self.toks[j].closes())
    }

    /// Tokens laid out on one line, except that a comment ends its line (a comment that
    /// had a line of its own keeps it) and the text after it continues on the next line at
    /// column `cont`. The first line is returned without indentation.
    fn flow(&mut self, r: std::ops::Range<usize>, cont: usize) -> Lines {
        let cont = " ".repeat(cont);
        let list: Vec<usize> = r.collect();
        let mut lines: Lines = Vec::new();
        let mut line = String::new();
        let mut fresh = true;
        let mut prev: Option<Tok> = None;
        for (k, &i) in list.iter().enumerate() {
            let t = self.toks[i];
            if t.is_comment() {
                let own_line = k > 0 && self.newlines_before(i, Some(list[k - 1])) > 0;
                let text = self.comment(i);
                if fresh {
                    line.push_str(&text);
                } else if own_line {
                    lines.push(std::mem::replace(&mut line, format!("{cont}{text}")));
                } else {
                    line.push_str("  ");
                    line.push_str(&text);
                }
                lines.push(std::mem::replace(&mut line, cont.clone()));
                fresh = true;
                continue;
            }
            if self.dropped_comma(&list, k) {
                continue;
            }
            if !fresh
                && let Some(p) = prev
                && space_between(&p, &t)
            {
                line.push(' ');
            }
            line.push_str(self.text(i));
            prev = Some(t);
            fresh = false;
        }
        if !fresh || lines.is_empty() {
            lines.push(line);
        }
        lines
    }
}

/// Puts `indent` spaces before the first line (later lines carry their own).
fn indented(indent: usize, mut lines: Lines) -> Lines {
    if let Some(first) = lines.first_mut() {
        first.insert_str(0, &" ".repeat(indent));
    }
    lines
}

/// Whether the canonical layout puts a space between two tokens on a line.
fn space_between(prev: &Tok, next: &Tok) -> bool {
    if next.is(b',') || next.is(b')') || next.is(b']') {
        return false;
    }
    if prev.is(b'(') || prev.is(b'[') || prev.is(b'^') || next.is(b'^') || prev.unary {
        return false;
    }
    if prev.is(b'{') && next.is(b'}') {
        return false;
    }
    // A call: `sin(x)`, `step(0.05)`.
    if next.is(b'(') && prev.kind == Kind::Word {
        return false;
    }
    true
}

/// The rows of an aligned group: each column padded to its widest cell among the rows that
/// go on after it, columns empty in every row left out, no spaces after a row's last cell.
fn align(class: Class, group: &[(usize, Vec<String>)]) -> Vec<(usize, String)> {
    let seps = class.separators();
    let columns = group.first().map_or(0, |(_, c)| c.len());
    let last = |cells: &[String]| cells.iter().rposition(|c| !c.is_empty()).unwrap_or(0);
    let width: Vec<usize> = (0..columns)
        .map(|c| {
            group
                .iter()
                .filter(|(_, cells)| c < last(cells))
                .map(|(_, cells)| cells[c].chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let present: Vec<bool> = (0..columns)
        .map(|c| group.iter().any(|(_, cells)| !cells[c].is_empty()))
        .collect();
    group
        .iter()
        .map(|(k, cells)| {
            let last = last(cells);
            let mut row = String::new();
            for c in 0..=last {
                if !present[c] {
                    continue;
                }
                if c > 0 {
                    row.push_str(seps[c - 1]);
                }
                row.push_str(&cells[c]);
                if c < last {
                    let n = width[c] - cells[c].chars().count();
                    row.extend(std::iter::repeat_n(' ', n));
                }
            }
            (*k, row)
        })
        .collect()
}
