//! Renders diagnostics for humans (plain or colour, via codespan-reporting) and machines (JSON
//! with line/column ranges). Consumes [`Diagnostic`]s plus the source they point into,
//! produces strings; never touches the terminal itself.

use super::{Diagnostic, Severity, Span};
use codespan_reporting::diagnostic as cs;
use codespan_reporting::files::SimpleFile;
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

fn to_codespan(source: &str, d: &Diagnostic) -> cs::Diagnostic<()> {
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
            cs::Label::new(style, (), clamp(source, l.span)).with_message(l.message.clone())
        })
        .collect();
    let mut notes: Vec<String> = d.notes.iter().map(|n| format!("note: {n}")).collect();
    if let Some(h) = &d.help {
        notes.push(format!("help: {h}"));
    }
    cs::Diagnostic::new(severity)
        .with_code(d.code)
        .with_message(d.message.clone())
        .with_labels(labels)
        .with_notes(notes)
}

fn render(file_name: &str, source: &str, diags: &[Diagnostic], colour: bool) -> String {
    let file = SimpleFile::new(file_name, source);
    let config = Config::default();
    let mut out = Vec::new();
    let styles = Styles::default();
    for d in diags {
        let cd = to_codespan(source, d);
        // Spans are clamped to the one file, so the only possible error is an I/O error
        // writing to a Vec, which cannot happen; fall back to the message if it does.
        let result = if colour {
            let mut w = StylesWriter::new(termcolor::Ansi::new(&mut out), &styles);
            term::emit_to_write_style(&mut w, &config, &file, &cd)
        } else {
            term::emit_to_io_write(&mut out, &config, &file, &cd)
        };
        if result.is_err() {
            out.extend_from_slice(format!("error[{}]: {}\n", d.code, d.message).as_bytes());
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
    pub line: usize,
    pub column: usize,
}

/// 1-based line and column of a byte offset (clamped to the source).
pub fn line_col(source: &str, offset: usize) -> LineCol {
    let r = clamp(source, Span::new(offset, offset));
    let before = &source[..r.start];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    LineCol {
        line,
        column: source[line_start..r.start].chars().count() + 1,
    }
}

#[derive(Serialize)]
struct JsonLabel<'a> {
    primary: bool,
    message: &'a str,
    start: u32,
    end: u32,
    start_pos: LineCol,
    end_pos: LineCol,
}

#[derive(Serialize)]
struct JsonDiagnostic<'a> {
    file: &'a str,
    severity: Severity,
    code: &'a str,
    title: &'a str,
    message: &'a str,
    labels: Vec<JsonLabel<'a>>,
    notes: &'a [String],
    help: Option<&'a str>,
}

/// JSON for `--message-format json` and the playground: an array of diagnostics, each with
/// code, message, labels (byte spans plus 1-based line/column ranges), notes and help.
pub fn json(file_name: &str, source: &str, diags: &[Diagnostic]) -> String {
    // Serialising plain structs of strings and numbers cannot fail.
    serde_json::to_string_pretty(&json_items(file_name, source, diags))
        .unwrap_or_else(|_| "[]".into())
}

/// The diagnostics of [`json`] as a value, for embedding them in a larger document (the
/// `diagnostics` field of `robc --message-format json`).
pub fn json_value(file_name: &str, source: &str, diags: &[Diagnostic]) -> serde_json::Value {
    serde_json::to_value(json_items(file_name, source, diags))
        .unwrap_or_else(|_| serde_json::Value::Array(Vec::new()))
}

fn json_items<'a>(
    file_name: &'a str,
    source: &str,
    diags: &'a [Diagnostic],
) -> Vec<JsonDiagnostic<'a>> {
    diags
        .iter()
        .map(|d| JsonDiagnostic {
            file: file_name,
            severity: d.severity,
            code: d.code,
            title: super::codes::lookup(d.code).map_or("", |c| c.title),
            message: &d.message,
            labels: d
                .labels
                .iter()
                .map(|l| JsonLabel {
                    primary: l.primary,
                    message: &l.message,
                    start: l.span.start,
                    end: l.span.end,
                    start_pos: line_col(source, l.span.start as usize),
                    end_pos: line_col(source, l.span.end as usize),
                })
                .collect(),
            notes: &d.notes,
            help: d.help.as_deref(),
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

    #[test]
    fn out_of_range_spans_do_not_panic() {
        let d = vec![Diagnostic::error("E0001", "x").with_primary(Span::new(100, 200), "far")];
        let _ = plain("f", "ab\u{e9}", &d);
        let _ = json("f", "ab\u{e9}", &d);
        assert_eq!(line_col("ab\u{e9}", 3), LineCol { line: 1, column: 3 });
    }
}
