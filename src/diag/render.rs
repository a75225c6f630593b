//! Renders diagnostics for humans (plain or colour, via codespan-reporting) and machines (JSON
//! with line/column ranges). Consumes [`Diagnostic`]s plus the source they point into,
//! produces strings; never touches the terminal itself.

use super::{Diagnostic, Severity, Span};
use crate::numeric::sort::CompactSort;
use codespan_reporting::diagnostic as cs;
use codespan_reporting::files;
use codespan_reporting::term::{self, Config, Styles, StylesWriter, termcolor};
use serde::Serialize;

/// Clamps a span to the source and to character boundaries, so rendering never fails.
fn clamp(source: &str, span: Span) -> std::ops::Range<usize> {
    let fix = |mut i: usize| {
        i = i.min(source.len());
        while !source.is_char_boundary(i) {
            i -= 1;
        }
        i
    };
    let (a, b) = (fix(span.start as usize), fix(span.end as usize));
    a.min(b)..b.max(a)
}

fn to_codespan(shown: &Shown, d: &Diagnostic) -> cs::Diagnostic<()> {
    let severity = match d.severity {
        Severity::Error => cs::Severity::Error,
        Severity::Warning => cs::Severity::Warning,
        Severity::Note => cs::Severity::Note,
    };
    let labels = d
        .labels
        .iter()
        .map(|l| {
            let style = if l.primary {
                cs::LabelStyle::Primary
            } else {
                cs::LabelStyle::Secondary
            };
            let r = clamp(shown.source, l.span);
            cs::Label::new(style, (), shown.to_shown(r.start)..shown.to_shown(r.end))
                .with_message(super::escape(&l.message))
        })
        .collect();
    let mut notes: Vec<String> = d
        .notes
        .iter()
        .map(|n| format!("note: {}", super::escape(n)))
        .collect();
    if let Some(h) = &d.help {
        notes.push(format!("help: {}", super::escape(h)));
    }
    cs::Diagnostic::new(severity)
        .with_code(d.code)
        .with_message(super::escape(&d.message))
        .with_labels(labels)
        .with_notes(notes)
}

/// The longest source line printed whole; a longer one is cut around the labels on it.
pub const MAX_SHOWN_LINE_CHARS: usize = 160;
/// Characters kept on each side of a label's ends on a cut line.
const CUT_CONTEXT_CHARS: usize = 40;

/// One run of the shown text and the source bytes it stands for: a copy (equal lengths),
/// or a stand-in (a control picture for a control character, `…` for a cut-out part, nothing
/// for the byte-order mark).
#[derive(Clone, Copy, Debug)]
struct Piece {
    shown: usize,
    orig: usize,
    shown_len: usize,
    orig_len: usize,
    copy: bool,
}

/// The source as the terminal shows it (issue 18 item 10): control and invisible format
/// characters replaced by visible stand-ins, a leading byte-order mark dropped, and lines
/// longer than [`MAX_SHOWN_LINE_CHARS`] cut to the parts around the labels. Every line is
/// kept, so line numbers are the source's; columns are computed on the source.
struct Shown<'s> {
    name: &'s str,
    source: &'s str,
    text: String,
    line_starts: Vec<usize>,
    pieces: Vec<Piece>,
}

/// The stand-in shown for a character a terminal would not show faithfully, if it needs one.
fn stand_in(c: char) -> Option<char> {
    match c {
        '\n' | '\t' => None,
        '\u{0}'..='\u{1f}' => char::from_u32(0x2400 + c as u32),
        '\u{7f}' => Some('\u{2421}'),
        _ if super::is_invisible(c) => Some('\u{fffd}'),
        _ => None,
    }
}

impl<'s> Shown<'s> {
    fn new(name: &'s str, source: &'s str, points: &mut Vec<usize>) -> Shown<'s> {
        points.compact_sort();
        points.dedup();
        let mut shown = Shown {
            name,
            source,
            text: String::new(),
            line_starts: vec![0],
            pieces: Vec::new(),
        };
        let mut at = 0;
        if source.starts_with('\u{feff}') {
            shown.push(at, 3, "", false);
            at = 3;
        }
        while at <= source.len() {
            let end = source[at..].find('\n').map_or(source.len(), |i| at + i);
            shown.line(at, end, points);
            if end == source.len() {
                break;
            }
            shown.push(end, 1, "\n", true);
            shown.line_starts.push(shown.text.len());
            at = end + 1;
        }
        shown
    }

    /// One line `source[start..end]` (without its newline).
    fn line(&mut self, start: usize, end: usize, points: &[usize]) {
        let line = &self.source[start..end];
        if line.chars().nth(MAX_SHOWN_LINE_CHARS).is_none() {
            self.chars(start, end);
            return;
        }
        // The parts kept: CUT_CONTEXT_CHARS either side of each label end on this line, or
        // the line's beginning when no label is on it.
        let first = points.partition_point(|&p| p < start);
        let last = points.partition_point(|&p| p <= end);
        let back = |p: usize| {
            self.source[start..p]
                .char_indices()
                .rev()
                .take(CUT_CONTEXT_CHARS)
                .last()
                .map_or(p, |(i, _)| start + i)
        };
        let ahead = |p: usize| {
            self.source[p..end]
                .char_indices()
                .nth(CUT_CONTEXT_CHARS)
                .map_or(end, |(i, _)| p + i)
        };
        let mut keep: Vec<(usize, usize)> = Vec::new();
        if first == last {
            keep.push((start, start + ahead_n(line, MAX_SHOWN_LINE_CHARS)));
        }
        for &p in &points[first..last] {
            let (a, b) = (back(p), ahead(p));
            match keep.last_mut() {
                Some(k) if a <= k.1 => k.1 = k.1.max(b),
                _ => keep.push((a, b)),
            }
        }
        let mut at = start;
        for (a, b) in keep {
            if a > at {
                self.push(at, a - at, "\u{2026}", false);
            }
            self.chars(a, b);
            at = b;
        }
        if end > at {
            self.push(at, end - at, "\u{2026}", false);
        }
    }

    /// `source[start..end]` with stand-ins for control and invisible characters.
    fn chars(&mut self, start: usize, end: usize) {
        let mut run = start;
        for (i, c) in self.source[start..end].char_indices() {
            let i = start + i;
            // A carriage return that ends a line is left to the terminal, as before.
            let keep_cr = c == '\r' && i + 1 == end && self.source[end..].starts_with('\n');
            if let Some(s) = stand_in(c).filter(|_| !keep_cr) {
                if i > run {
                    self.push(run, i - run, &self.source[run..i], true);
                }
                self.push(i, c.len_utf8(), s.encode_utf8(&mut [0; 4]), false);
                run = i + c.len_utf8();
            }
        }
        if end > run {
            self.push(run, end - run, &self.source[run..end], true);
        }
    }

    fn push(&mut self, orig: usize, orig_len: usize, text: &str, copy: bool) {
        let shown = self.text.len();
        self.text.push_str(text);
        if let Some(p) = self.pieces.last_mut()
            && copy
            && p.copy
            && p.orig + p.orig_len == orig
        {
            p.shown_len += text.len();
            p.orig_len += orig_len;
            return;
        }
        self.pieces.push(Piece {
            shown,
            orig,
            shown_len: text.len(),
            orig_len,
            copy,
        });
    }

    /// The shown offset of a source offset (the start of a stand-in for one inside it).
    fn to_shown(&self, orig: usize) -> usize {
        let i = self.pieces.partition_point(|p| p.orig <= orig);
        let Some(p) = i.checked_sub(1).map(|i| self.pieces[i]) else {
            return 0;
        };
        if p.copy {
            p.shown + (orig - p.orig).min(p.shown_len)
        } else if orig >= p.orig + p.orig_len {
            p.shown + p.shown_len
        } else {
            p.shown
        }
    }

    /// The source offset of a shown offset.
    fn to_orig(&self, shown: usize) -> usize {
        let i = self.pieces.partition_point(|p| p.shown <= shown);
        let Some(p) = i.checked_sub(1).map(|i| self.pieces[i]) else {
            return 0;
        };
        if p.copy {
            p.orig + (shown - p.shown).min(p.orig_len)
        } else if shown >= p.shown + p.shown_len {
            p.orig + p.orig_len
        } else {
            p.orig
        }
    }

    fn line_start(&self, line: usize) -> Result<usize, files::Error> {
        match line.cmp(&self.line_starts.len()) {
            std::cmp::Ordering::Less => Ok(self.line_starts[line]),
            std::cmp::Ordering::Equal => Ok(self.text.len()),
            std::cmp::Ordering::Greater => Err(files::Error::LineTooLarge {
                given: line,
                max: self.line_starts.len() - 1,
            }),
        }
    }
}

/// The byte offset of the `n`th character of `s` (its length if it has fewer).
fn ahead_n(s: &str, n: usize) -> usize {
    s.char_indices().nth(n).map_or(s.len(), |(i, _)| i)
}

impl<'a> files::Files<'a> for Shown<'_> {
    type FileId = ();
    type Name = &'a str;
    type Source = &'a str;

    fn name(&'a self, (): ()) -> Result<&'a str, files::Error> {
        Ok(self.name)
    }
    fn source(&'a self, (): ()) -> Result<&'a str, files::Error> {
        Ok(&self.text)
    }
    fn line_index(&'a self, (): (), byte_index: usize) -> Result<usize, files::Error> {
        Ok(self
            .line_starts
            .binary_search(&byte_index)
            .unwrap_or_else(|next| next - 1))
    }
    fn line_range(&'a self, (): (), line: usize) -> Result<std::ops::Range<usize>, files::Error> {
        Ok(self.line_start(line)?..self.line_start(line + 1)?)
    }
    /// The column in the source, not in the shown text: cuts and stand-ins do not move it.
    fn column_number(
        &'a self,
        (): (),
        _line: usize,
        byte_index: usize,
    ) -> Result<usize, files::Error> {
        Ok(line_col(self.source, self.to_orig(byte_index)).column)
    }
}

fn render(file_name: &str, source: &str, diags: &[Diagnostic], colour: bool) -> String {
    let mut points: Vec<usize> = diags
        .iter()
        .flat_map(|d| &d.labels)
        .flat_map(|l| {
            let r = clamp(source, l.span);
            [r.start, r.end]
        })
        .collect();
    let file = Shown::new(file_name, source, &mut points);
    let config = Config::default();
    let mut out = Vec::new();
    let styles = Styles::default();
    for d in diags {
        let cd = to_codespan(&file, d);
        // Spans are clamped to the one file, so the only possible error is an I/O error
        // writing to a Vec, which cannot happen; fall back to the message if it does.
        let result = if colour {
            let mut w = StylesWriter::new(termcolor::Ansi::new(&mut out), &styles);
            term::emit_to_write_style(&mut w, &config, &file, &cd)
        } else {
            term::emit_to_io_write(&mut out, &config, &file, &cd)
        };
        if result.is_err() {
            out.extend_from_slice(
                format!("error[{}]: {}\n", d.code, super::escape(&d.message)).as_bytes(),
            );
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Plain text without colour: what snapshots hold and what non-terminals get.
pub fn plain(file_name: &str, source: &str, diags: &[Diagnostic]) -> String {
    render(file_name, source, diags, false)
}

/// Text with ANSI colour, for terminals.
pub fn colored(file_name: &str, source: &str, diags: &[Diagnostic]) -> String {
    render(file_name, source, diags, true)
}

/// What `robc check` prints on a terminal (or, with `colour` false, into a pipe or a build
/// script's stderr): the rendered diagnostics and, if there are errors, a summary line.
pub fn for_terminal(file_name: &str, source: &str, diags: &[Diagnostic], colour: bool) -> String {
    let mut text = render(file_name, source, diags, colour);
    let errors = diags.iter().filter(|d| d.is_error()).count();
    if errors > 0 {
        text.push_str(&format!(
            "error: `{file_name}` has {errors} error{}\n",
            if errors == 1 { "" } else { "s" }
        ));
    }
    text
}

/// A position as 1-based line and column (columns count characters).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct LineCol {
    /// 1-based line.
    pub line: usize,
    /// 1-based column, in characters.
    pub column: usize,
}

/// 1-based line and column of a byte offset (clamped to the source).
pub fn line_col(source: &str, offset: usize) -> LineCol {
    let r = clamp(source, Span::new(offset, offset));
    let before = &source[..r.start];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    // A byte-order mark is not a column: editors do not show it.
    let line_start = if line_start == 0 && before.starts_with('\u{feff}') {
        3
    } else {
        line_start
    };
    LineCol {
        line,
        column: source[line_start..r.start].chars().count() + 1,
    }
}

/// JSON for `--message-format json` and the playground: an array of diagnostics, each with
/// code, message, labels (byte spans plus 1-based line/column ranges), notes and help.
pub fn json(file_name: &str, source: &str, diags: &[Diagnostic]) -> String {
    // Serialising plain structs of strings and numbers cannot fail.
    serde_json::to_string_pretty(&view(file_name, source, diags)).unwrap_or_else(|_| "[]".into())
}

/// The diagnostics of [`json`] as views, for embedding them in a larger document (the
/// `diagnostics` field of `robc --message-format json`, [`crate::view::Run`]).
pub fn view(file_name: &str, source: &str, diags: &[Diagnostic]) -> Vec<crate::view::Diagnostic> {
    view_with(file_name, source, diags, line_col)
}

/// The diagnostics as views whose label positions come from `position(source, offset)`:
/// [`line_col`] for [`view`]; the playground adds the UTF-16 offsets of its editor.
pub fn view_with<P>(
    file_name: &str,
    source: &str,
    diags: &[Diagnostic],
    position: impl Fn(&str, usize) -> P,
) -> Vec<crate::view::Diagnostic<P>> {
    use crate::view::{Diagnostic as View, Label};
    diags
        .iter()
        .map(|d| View {
            file: file_name.to_string(),
            severity: d.severity,
            code: d.code,
            title: super::codes::lookup(d.code).map_or("", |c| c.title),
            message: super::escape(&d.message),
            labels: d
                .labels
                .iter()
                .map(|l| Label {
                    primary: l.primary,
                    message: super::escape(&l.message),
                    start: l.span.start,
                    end: l.span.end,
                    start_pos: position(source, l.span.start as usize),
                    end_pos: position(source, l.span.end as usize),
                })
                .collect(),
            notes: d.notes.iter().map(|n| super::escape(n)).collect(),
            help: d.help.as_deref().map(super::escape),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> (String, Vec<Diagnostic>) {
        let src = "model m {\n  state x\n  stat y\n}\n".to_string();
        let d = Diagnostic::error("E0001", "expected a thing")
            .with_primary(Span::new(22, 26), "here")
            .with_secondary(Span::new(14, 21), "context")
            .with_note("a note")
            .with_help("a help");
        (src, vec![d])
    }

    #[test]
    fn plain_has_code_labels_and_help() {
        let (src, d) = sample();
        let out = plain("m.rt", &src, &d);
        assert!(out.contains("error[E0001]: expected a thing"), "{out}");
        assert!(out.contains("m.rt:3:3"), "{out}");
        assert!(out.contains("help: a help"), "{out}");
        assert!(!out.contains('\u{1b}'));
    }

    #[test]
    fn colour_has_escapes() {
        let (src, d) = sample();
        assert!(colored("m.rt", &src, &d).contains('\u{1b}'));
    }

    #[test]
    fn json_has_line_columns() {
        let (src, d) = sample();
        let v: serde_json::Value = serde_json::from_str(&json("m.rt", &src, &d)).unwrap();
        assert_eq!(v[0]["code"], "E0001");
        assert_eq!(v[0]["labels"][0]["start_pos"]["line"], 3);
        assert_eq!(v[0]["labels"][0]["start_pos"]["column"], 3);
        assert_eq!(v[0]["labels"][0]["end_pos"]["column"], 7);
    }

    /// Issue 18 item 10: control characters are shown as control pictures in the source and
    /// as escapes in messages; nothing invisible reaches the terminal.
    #[test]
    fn control_characters_are_visible() {
        let src = "model m {\n  state x\u{0}\u{1b}[2J\n}\n";
        let at = src.find('\u{0}').unwrap();
        let d = vec![
            Diagnostic::error("E0001", format!("unexpected `{}`", &src[at..at + 1]))
                .with_primary(Span::new(at, at + 2), "here \u{202e}"),
        ];
        let out = plain("m.rt", src, &d);
        assert!(out.contains("unexpected `\\0`"), "{out}");
        assert!(out.contains("here \\u{202e}"), "{out}");
        assert!(out.contains("state x\u{2400}\u{241b}[2J"), "{out}");
        assert!(out.contains("m.rt:2:10"), "{out}");
        assert!(
            !out.chars()
                .any(|c| c != '\n' && (c.is_control() || crate::diag::is_invisible(c))),
            "{out:?}"
        );
        let v: serde_json::Value = serde_json::from_str(&json("m.rt", src, &d)).unwrap();
        assert_eq!(v[0]["message"], "unexpected `\\0`");
        assert_eq!(v[0]["labels"][0]["start_pos"]["column"], 10);
    }

    /// Issue 18 item 10: a 900 KB line is cut around the caret; line and column stay the
    /// source's.
    #[test]
    fn a_long_line_is_cut_around_the_caret() {
        let mut src = String::from("model m {\n  let a = ");
        let col0 = "  let a = ".len();
        src.push_str(&"1 + ".repeat(120_000));
        let at = src.len();
        src.push_str("@ + ");
        src.push_str(&"2 + ".repeat(110_000));
        src.push_str("3\n}\n");
        let d = vec![
            Diagnostic::error("E0001", "unexpected `@`")
                .with_primary(Span::new(at, at + 1), "unexpected here")
                .with_secondary(Span::new(11, 14), "the let"),
        ];
        let out = plain("m.rt", &src, &d);
        assert!(out.len() < 2000, "{} bytes:\n{out}", out.len());
        let column = 120_000 * 4 + col0 + 1;
        assert!(out.contains(&format!("m.rt:2:{column}")), "{out}");
        assert!(out.contains("1 + 1 + @ + 2 + 2"), "{out}");
        // The caret stands under the `@`.
        let lines: Vec<&str> = out.lines().collect();
        let shown = lines.iter().position(|l| l.contains("1 + @ + 2")).unwrap();
        let column_of = |line: &str, c: char| line.chars().position(|x| x == c).unwrap();
        assert_eq!(
            column_of(lines[shown + 1], '^'),
            column_of(lines[shown], '@'),
            "{out}"
        );
        assert!(out.contains('\u{2026}'), "{out}");
        // A short line is shown whole, and a long line without a label is cut at its start.
        let src2 = format!("{}\n  x@\n", "y".repeat(5000));
        let at2 = src2.find('@').unwrap();
        let d2 = vec![
            Diagnostic::error("E0001", "e")
                .with_primary(Span::new(at2, at2 + 1), "here")
                .with_secondary(Span::new(0, src2.len()), "all"),
        ];
        let out2 = plain("f", &src2, &d2);
        assert!(out2.contains("  x@"), "{out2}");
        assert!(out2.len() < 2000, "{out2}");
    }

    /// Issue 18 item 10: a byte-order mark is neither shown nor counted as a column.
    #[test]
    fn a_byte_order_mark_is_not_a_column() {
        let src = "\u{feff}model m {\n  stat y\n}\n";
        let at = src.find("model").unwrap();
        let d = vec![Diagnostic::error("E0001", "x").with_primary(Span::new(at, at + 5), "here")];
        let out = plain("m.rt", src, &d);
        assert!(out.contains("m.rt:1:1"), "{out}");
        assert!(!out.contains('\u{feff}'), "{out:?}");
        assert_eq!(line_col(src, at), LineCol { line: 1, column: 1 });
    }

    #[test]
    fn out_of_range_spans_do_not_panic() {
        let d = vec![Diagnostic::error("E0001", "x").with_primary(Span::new(100, 200), "far")];
        let _ = plain("f", "ab\u{e9}", &d);
        let _ = json("f", "ab\u{e9}", &d);
        assert_eq!(line_col("ab\u{e9}", 3), LineCol { line: 1, column: 3 });
    }
}
