//! Diagnostics: every stage's errors as data (`Diagnostic`), one registry of codes
//! (`codes`), and the renderers (plain text, colour, JSON). codespan-reporting is used
//! only here.
#![warn(missing_docs)]

pub mod codes;
pub mod render;

use serde::Serialize;

/// A byte range in the spec source. The CAS has no spans; callers attach them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct Span {
    /// The first byte.
    pub start: u32,
    /// One past the last byte.
    pub end: u32,
}

impl Span {
    /// The bytes `start..end`.
    pub fn new(start: usize, end: usize) -> Span {
        Span {
            start: start as u32,
            end: end as u32,
        }
    }
    /// The smallest span covering both.
    pub fn to(self, other: Span) -> Span {
        Span {
            start: self.start.min(other.start),
            end: self.end.max(other.end),
        }
    }
    /// The span as a range of byte offsets, for slicing the source.
    pub fn range(self) -> std::ops::Range<usize> {
        self.start as usize..self.end as usize
    }
}

/// How serious a diagnostic is: an error stops the pipeline, a warning does not.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    /// The spec cannot be used as it is (exit code 1).
    Error,
    /// Worth knowing; the result stands.
    Warning,
    /// Information only.
    Note,
}

/// A label on a span: the primary one says what is wrong where, secondary ones add context.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Label {
    /// Where, in the spec's source.
    pub span: Span,
    /// What the label says there.
    pub message: String,
    /// Whether this is the primary label (the location of the problem).
    pub primary: bool,
}

/// One problem found in a spec. Built with [`Diagnostic::error`] and the `with_*` methods.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Diagnostic {
    /// Error, warning or note.
    pub severity: Severity,
    /// A code from [`codes::REGISTRY`], e.g. `E0101`.
    pub code: &'static str,
    /// The one-line headline.
    pub message: String,
    /// The source locations, the primary one first as a rule.
    pub labels: Vec<Label>,
    /// Further facts, one line each (printed as `= note:`).
    pub notes: Vec<String>,
    /// What the user can do about it (printed as `= help:`).
    pub help: Option<String>,
}

impl Diagnostic {
    /// An error with a registered `code` and its headline; add labels, notes and help with
    /// the `with_*` methods.
    pub fn error(code: &'static str, message: impl Into<String>) -> Diagnostic {
        debug_assert!(codes::lookup(code).is_some(), "unregistered code {code}");
        Diagnostic {
            severity: Severity::Error,
            code,
            message: escape(&message.into()),
            labels: Vec::new(),
            notes: Vec::new(),
            help: None,
        }
    }
    /// A warning, otherwise as [`Diagnostic::error`].
    pub fn warning(code: &'static str, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            severity: Severity::Warning,
            ..Diagnostic::error(code, message)
        }
    }
    /// The primary label: where the problem is.
    pub fn with_primary(mut self, span: Span, message: impl Into<String>) -> Diagnostic {
        self.labels.push(Label {
            span,
            message: escape(&message.into()),
            primary: true,
        });
        self
    }
    /// A secondary label: related context (the declaration, the other duplicate, ...).
    pub fn with_secondary(mut self, span: Span, message: impl Into<String>) -> Diagnostic {
        self.labels.push(Label {
            span,
            message: escape(&message.into()),
            primary: false,
        });
        self
    }
    /// Adds a note: a further fact.
    pub fn with_note(mut self, note: impl Into<String>) -> Diagnostic {
        self.notes.push(escape(&note.into()));
        self
    }
    /// Sets the help: what to do about it.
    pub fn with_help(mut self, help: impl Into<String>) -> Diagnostic {
        self.help = Some(escape(&help.into()));
        self
    }
    /// Whether the severity is [`Severity::Error`].
    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }
    /// The span of the primary label, if any.
    pub fn primary_span(&self) -> Option<Span> {
        self.labels.iter().find(|l| l.primary).map(|l| l.span)
    }
}

/// Is `c` a character a terminal shows as nothing (or that reorders the text around it): the
/// zero-width and bidirectional formatting characters and the byte-order mark?
pub fn is_invisible(c: char) -> bool {
    matches!(c,
        '\u{ad}' | '\u{200b}'..='\u{200f}' | '\u{2028}'..='\u{202e}' | '\u{2060}'..='\u{2064}'
        | '\u{2066}'..='\u{206f}' | '\u{feff}' | '\u{fff9}'..='\u{fffb}')
}

/// `text` with control and invisible characters written as escapes (`\0`, `\u{1b}`,
/// `\u{202e}`), so a message quoting the source never hides or garbles what it quotes
/// (issue 18 item 10). Line breaks are kept.
pub fn escape(text: &str) -> String {
    if !text.chars().any(needs_escape) {
        return text.to_string();
    }
    let mut out = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        if needs_escape(c) {
            out.extend(c.escape_debug());
        } else {
            out.push(c);
        }
    }
    out
}

fn needs_escape(c: char) -> bool {
    (c.is_control() && c != '\n') || is_invisible(c)
}

/// What every stage returns on failure: all the diagnostics it could collect.
pub type Diagnostics = Vec<Diagnostic>;
