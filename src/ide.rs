//! Editor analysis of one `.rt` document (issue 16 item 1): what a language server (and the
//! playground) asks of a spec while it is being typed. Consumes source text; produces its
//! diagnostics, the names it declares with every place each is used, hover text,
//! completions, document symbols and semantic tokens, all located by byte spans
//! ([`LineIndex`] converts them to the UTF-16 positions editors use).
//!
//! The analysis runs the fast stages only (syntax and `sema`). What the heavy stages found
//! (the derived rows of A(q), the design) is handed in as [`Stages`] by the caller, which
//! runs them elsewhere so that typing never waits for a design.
#![warn(missing_docs)]

mod builtins;
mod line_index;
#[cfg(test)]
mod tests;

pub use builtins::{SIGNALS, SignalDoc, VALUE_WORDS};
pub use line_index::{LineIndex, Position};

use crate::diag::{Diagnostic, Span};
use crate::syntax::{self, ast, tokens};
use crate::{derive, ir};
use builtins::Block;
use std::collections::BTreeMap;

/// What a declared name is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SymbolKind {
    /// `model NAME`.
    Model,
    /// `const NAME = ...`.
    Const,
    /// `uncertain NAME in [lo, hi]`: an uncertain parameter q_i.
    Uncertain,
    /// `state NAME`.
    State,
    /// `input NAME`.
    Input,
    /// `disturbance NAME`.
    Disturbance,
    /// `output NAME = expr` (`output x` of a state declares no name).
    Output,
    /// `let NAME = ...`.
    Let,
    /// `scenario NAME`.
    Scenario,
    /// The design block (a document symbol, never a name).
    Design,
}

impl SymbolKind {
    /// The kind in words for hovers and completions (`uncertain parameter`).
    pub fn noun(self) -> &'static str {
        match self {
            SymbolKind::Model => "model",
            SymbolKind::Const => "constant",
            SymbolKind::Uncertain => "uncertain parameter",
            SymbolKind::State => "state",
            SymbolKind::Input => "input",
            SymbolKind::Disturbance => "disturbance",
            SymbolKind::Output => "output",
            SymbolKind::Let => "let binding",
            SymbolKind::Scenario => "scenario",
            SymbolKind::Design => "design",
        }
    }
}

/// A declared name.
#[derive(Clone, Debug, PartialEq)]
pub struct Symbol {
    /// The name as declared.
    pub name: String,
    /// What it declares.
    pub kind: SymbolKind,
    /// The name in its declaration.
    pub name_span: Span,
    /// The whole declaration.
    pub span: Span,
    /// The declaration's bracketed unit, without brackets.
    pub unit: Option<String>,
    /// The declaration's quoted description, without quotes.
    pub description: Option<String>,
    /// Its position among the declarations of its kind (state 0 is x_1).
    pub index: usize,
}

/// What a word in the source stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// A declared name (index into [`Analysis::symbols`]).
    Symbol(usize),
    /// A function of expressions.
    Function(ir::Func),
    /// A signal of scenarios (index into [`SIGNALS`]).
    Signal(usize),
    /// A named argument of a signal: (signal, argument) indices into [`SIGNALS`].
    Argument(usize, usize),
    /// `A`, `b`, `c` or `T`.
    Matrix(&'static str),
    /// A word standing for a value: `min`, `nominal`, `max`, an integrator.
    Value(&'static str),
    /// A name that resolves to nothing (the checker reports it).
    Unknown,
}

/// One word of the source and what it stands for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Occurrence {
    /// The word.
    pub span: Span,
    /// What it stands for.
    pub target: Target,
    /// Whether this is the declaration.
    pub declaration: bool,
}

/// The state of a heavy stage for the current text of a document.
#[derive(Clone, Debug, PartialEq)]
pub enum Stage<T> {
    /// Not run, and why (the spec has errors, ...).
    NotRun(String),
    /// Started for this text, not finished yet.
    Running,
    /// Finished with this result.
    Ready(T),
    /// The stage reported errors (they are published as diagnostics too): a summary.
    Failed(String),
}

/// What the heavy stages found for the current text.
#[derive(Clone, Debug, PartialEq)]
pub struct Stages {
    /// The linearised row of each state, in state order ([`derived_rows`]).
    pub derived: Stage<Vec<String>>,
    /// The design and its certificate, as text ([`design_text`]).
    pub design: Stage<String>,
}

impl Default for Stages {
    fn default() -> Stages {
        let why = "the spec has not been checked yet".to_string();
        Stages {
            derived: Stage::NotRun(why.clone()),
            design: Stage::NotRun(why),
        }
    }
}

/// A hover: Markdown text for the word at `span`.
#[derive(Clone, Debug, PartialEq)]
pub struct Hover {
    /// The text shown, Markdown.
    pub markdown: String,
    /// The word or statement the hover is about.
    pub span: Span,
}

/// What a completion inserts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CompletionKind {
    /// A name declared in the model.
    Symbol(SymbolKind),
    /// A function of expressions (`sin`).
    Function,
    /// A signal of scenarios (`step`).
    Signal,
    /// A keyword, a matrix name or `deg`.
    Keyword,
    /// A value word: `min`, `nominal`, `max`, an integrator.
    Value,
}

/// One thing that may be typed at the cursor.
#[derive(Clone, Debug, PartialEq)]
pub struct Completion {
    /// The text inserted.
    pub label: String,
    /// What it is.
    pub kind: CompletionKind,
    /// A one-line description shown beside it.
    pub detail: String,
}

/// A document outline entry.
#[derive(Clone, Debug, PartialEq)]
pub struct DocumentSymbol {
    /// The declared name (`design` for the design block).
    pub name: String,
    /// What it declares.
    pub kind: SymbolKind,
    /// The title of a model or scenario, the kind in words for a declaration.
    pub detail: Option<String>,
    /// The whole declaration or block.
    pub span: Span,
    /// The name (the keyword `design` for the design block).
    pub name_span: Span,
    /// A model's declarations; empty for the others.
    pub children: Vec<DocumentSymbol>,
}

/// The classes of semantic tokens, in the order of [`TokenClass::ALL`] (the server's legend).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TokenClass {
    /// A keyword, or a word the analysis cannot place.
    Keyword,
    /// A `//` comment.
    Comment,
    /// A quoted title or description.
    String,
    /// A number.
    Number,
    /// `+ - * / ^ =`.
    Operator,
    /// A unit: `[kg/m^3]`, `deg/s`.
    Unit,
    /// A model or scenario name.
    Namespace,
    /// Constants, states, the input, disturbances, the output, lets.
    Variable,
    /// Uncertain parameters.
    Parameter,
    /// Functions and signals.
    Function,
    /// Signal arguments and the matrix names.
    Property,
    /// `min`, `nominal`, `max`, integrators.
    Value,
}

impl TokenClass {
    /// Every class, in legend order: a class's index here is its number in the protocol.
    pub const ALL: [TokenClass; 12] = [
        TokenClass::Keyword,
        TokenClass::Comment,
        TokenClass::String,
        TokenClass::Number,
        TokenClass::Operator,
        TokenClass::Unit,
        TokenClass::Namespace,
        TokenClass::Variable,
        TokenClass::Parameter,
        TokenClass::Function,
        TokenClass::Property,
        TokenClass::Value,
    ];
}

/// A classified piece of the source. `declaration`, `readonly` (constants) and `builtin`
/// are the modifiers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SemanticToken {
    /// The piece of source.
    pub span: Span,
    /// Its class.
    pub class: TokenClass,
    /// Whether it is a name in its declaration.
    pub declaration: bool,
    /// Whether it is a constant.
    pub readonly: bool,
    /// Whether it is a built-in function or signal.
    pub builtin: bool,
}

/// One document, analysed.
#[derive(Debug)]
pub struct Analysis {
    /// The text analysed.
    pub source: String,
    /// Its line starts, for converting spans to editor positions.
    pub lines: LineIndex,
    /// The syntax error, or every error `sema` found (empty when the spec checks).
    pub diagnostics: Vec<Diagnostic>,
    /// The syntax tree; None after a syntax error.
    pub file: Option<ast::File>,
    /// The checked model, when the spec checks.
    pub spec: Option<ir::Spec>,
    /// Every declared name, in source order (a model's name before its declarations).
    pub symbols: Vec<Symbol>,
    /// Every name in the source, by position.
    pub occurrences: Vec<Occurrence>,
}

impl Analysis {
    /// Parses and checks `source` and indexes its names.
    pub fn new(source: &str) -> Analysis {
        let lines = LineIndex::new(source);
        let (file, spec, diagnostics) = match syntax::parse(source) {
            Err(d) => (None, None, vec![d]),
            Ok(file) => match crate::sema::check(&file) {
                Ok(spec) => (Some(file), Some(spec), Vec::new()),
                Err(d) => (Some(file), None, d),
            },
        };
        let mut a = Analysis {
            source: source.to_string(),
            lines,
            diagnostics,
            file: None,
            spec,
            symbols: Vec::new(),
            occurrences: Vec::new(),
        };
        if let Some(f) = &file {
            Indexer::run(&mut a, f);
        }
        a.file = file;
        a
    }

    /// The editor position (line, UTF-16 column) of byte `offset` of the source.
    pub fn position(&self, offset: usize) -> Position {
        self.lines.position(&self.source, offset)
    }

    /// The byte offset of an editor position ([`LineIndex::offset`]).
    pub fn offset(&self, pos: Position) -> usize {
        self.lines.offset(&self.source, pos)
    }

    /// The occurrence under the cursor at `offset` (a cursor just after a word is on it).
    pub fn occurrence_at(&self, offset: usize) -> Option<&Occurrence> {
        let offset = offset as u32;
        self.occurrences
            .iter()
            .find(|o| o.span.start <= offset && offset <= o.span.end)
    }

    /// Where the name under the cursor is declared.
    pub fn definition(&self, offset: usize) -> Option<Span> {
        match self.occurrence_at(offset)?.target {
            Target::Symbol(i) => Some(self.symbols[i].name_span),
            _ => None,
        }
    }

    /// Every place the name (or built-in word) under the cursor is used, in source order;
    /// with `declaration`, its declaration too.
    pub fn references(&self, offset: usize, declaration: bool) -> Vec<Span> {
        let Some(o) = self.occurrence_at(offset) else {
            return Vec::new();
        };
        if o.target == Target::Unknown {
            return Vec::new();
        }
        let target = o.target;
        self.occurrences
            .iter()
            .filter(|x| x.target == target && (declaration || !x.declaration))
            .map(|x| x.span)
            .collect()
    }

    /// The outline: the model with its declarations, the design block, the scenarios.
    pub fn document_symbols(&self) -> Vec<DocumentSymbol> {
        let Some(file) = &self.file else {
            return Vec::new();
        };
        let leaf = |s: &Symbol| DocumentSymbol {
            name: s.name.clone(),
            kind: s.kind,
            detail: Some(s.kind.noun().to_string()),
            span: s.span,
            name_span: s.name_span,
            children: Vec::new(),
        };
        let mut out = Vec::new();
        for item in &file.items {
            match item {
                ast::Item::Model(m) => {
                    let children = self
                        .symbols
                        .iter()
                        .filter(|s| {
                            !matches!(s.kind, SymbolKind::Model | SymbolKind::Scenario)
                                && m.span.start <= s.span.start
                                && s.span.end <= m.span.end
                        })
                        .map(leaf)
                        .collect();
                    out.push(DocumentSymbol {
                        name: m.name.name.clone(),
                        kind: SymbolKind::Model,
                        detail: m.title.as_ref().map(|t| t.value.clone()),
                        span: m.span,
                        name_span: m.name.span,
                        children,
                    });
                }
                ast::Item::Design(d) => out.push(DocumentSymbol {
                    name: "design".into(),
                    kind: SymbolKind::Design,
                    detail: None,
                    span: d.span,
                    name_span: Span::new(d.span.start as usize, d.span.start as usize + 6),
                    children: Vec::new(),
                }),
                ast::Item::Scenario(s) => out.push(DocumentSymbol {
                    name: s.name.name.clone(),
                    kind: SymbolKind::Scenario,
                    detail: s.title.as_ref().map(|t| t.value.clone()),
                    span: s.span,
                    name_span: s.name.span,
                    children: Vec::new(),
                }),
            }
        }
        out
    }

    /// The block the offset is in.
    fn block_at(&self, offset: usize) -> (Block, Option<&ast::Item>) {
        let offset = offset as u32;
        let Some(file) = &self.file else {
            return (Block::File, None);
        };
        for item in &file.items {
            let (block, span) = match item {
                ast::Item::Model(m) => (Block::Model, m.span),
                ast::Item::Design(d) => (Block::Design, d.span),
                ast::Item::Scenario(s) => (Block::Scenario, s.span),
            };
            if span.start < offset && offset < span.end {
                return (block, Some(item));
            }
        }
        (Block::File, None)
    }

    /// What may be typed at `offset`: the names declared in the model, the keywords of the
    /// block, and the functions (in the model) or signals (in a scenario).
    pub fn completions(&self, offset: usize) -> Vec<Completion> {
        let (block, _) = self.block_at(offset);
        let mut out = Vec::new();
        let keyword = |w: &str, doc: &str| Completion {
            label: w.to_string(),
            kind: CompletionKind::Keyword,
            detail: doc.to_string(),
        };
        for k in builtins::KEYWORDS.iter().filter(|k| k.block == block) {
            out.push(keyword(k.word, k.doc));
        }
        if block == Block::File {
            return out;
        }
        for s in &self.symbols {
            if matches!(s.kind, SymbolKind::Model | SymbolKind::Scenario) {
                continue;
            }
            let mut detail = s.kind.noun().to_string();
            if let Some(u) = &s.unit {
                detail.push_str(&format!(" [{u}]"));
            }
            if let Some(d) = &s.description {
                detail.push_str(&format!(": {d}"));
            }
            out.push(Completion {
                label: s.name.clone(),
                kind: CompletionKind::Symbol(s.kind),
                detail,
            });
        }
        match block {
            Block::Model => {
                for f in ir::Func::ALL {
                    out.push(Completion {
                        label: f.name().to_string(),
                        kind: CompletionKind::Function,
                        detail: builtins::function_doc(f).to_string(),
                    });
                }
                for m in ["A", "b", "c"] {
                    out.push(keyword(m, builtins::matrix_doc(m).unwrap_or_default()));
                }
                out.push(keyword("deg", "`x deg`: degrees, x pi / 180"));
            }
            Block::Design => {
                for w in ["order", "fraction", "optimise"] {
                    out.push(keyword(
                        w,
                        builtins::keyword_doc(w, block).unwrap_or_default(),
                    ));
                }
                out.push(keyword("T", builtins::matrix_doc("T").unwrap_or_default()));
            }
            Block::Scenario => {
                for s in SIGNALS {
                    out.push(Completion {
                        label: s.name.to_string(),
                        kind: CompletionKind::Signal,
                        detail: format!("{}: {}", s.signature, s.doc),
                    });
                }
                for w in builtins::RUN_VALUES.iter().chain(builtins::INTEGRATORS) {
                    out.push(Completion {
                        label: w.to_string(),
                        kind: CompletionKind::Value,
                        detail: builtins::value_word_doc(w).unwrap_or_default().to_string(),
                    });
                }
                for w in ["efficiency", "during", "in", "rate", "at", "grid"] {
                    out.push(keyword(
                        w,
                        builtins::keyword_doc(w, block).unwrap_or_default(),
                    ));
                }
            }
            Block::File => {}
        }
        out
    }

    /// The source classified for highlighting, in order, one token per word, number,
    /// string, unit, comment and operator.
    pub fn semantic_tokens(&self) -> Vec<SemanticToken> {
        let toks = tokens::lex_file(&self.source, self.file.as_ref());
        let mut occ = self.occurrences.iter().peekable();
        let mut out = Vec::new();
        for t in toks {
            let span = Span::new(t.start as usize, t.end as usize);
            let text = &self.source[span.range()];
            let mut tok = SemanticToken {
                span,
                class: TokenClass::Keyword,
                declaration: false,
                readonly: false,
                builtin: false,
            };
            while occ
                .peek()
                .is_some_and(|o| o.span.end <= span.start && o.span != span)
            {
                occ.next();
            }
            tok.class = match t.kind {
                tokens::Kind::Comment => TokenClass::Comment,
                tokens::Kind::Number => TokenClass::Number,
                tokens::Kind::Opaque if text.starts_with('"') => TokenClass::String,
                tokens::Kind::Opaque => TokenClass::Unit,
                tokens::Kind::Punct(b'+' | b'-' | b'*' | b'/' | b'^' | b'=') => {
                    TokenClass::Operator
                }
                tokens::Kind::Punct(_) => continue,
                tokens::Kind::Word => match occ.peek().filter(|o| o.span == span) {
                    None if self.file.is_none() && !is_keyword(text) => TokenClass::Variable,
                    None => TokenClass::Keyword,
                    Some(o) => {
                        tok.declaration = o.declaration;
                        match o.target {
                            Target::Symbol(i) => match self.symbols[i].kind {
                                SymbolKind::Model | SymbolKind::Scenario => TokenClass::Namespace,
                                SymbolKind::Uncertain => TokenClass::Parameter,
                                SymbolKind::Const => {
                                    tok.readonly = true;
                                    TokenClass::Variable
                                }
                                _ => TokenClass::Variable,
                            },
                            Target::Function(_) | Target::Signal(_) => {
                                tok.builtin = true;
                                TokenClass::Function
                            }
                            Target::Argument(..) | Target::Matrix(_) => TokenClass::Property,
                            Target::Value(_) => TokenClass::Value,
                            Target::Unknown => TokenClass::Variable,
                        }
                    }
                },
            };
            out.push(tok);
        }
        out
    }

    /// Hover text at `offset`: a name's declaration, unit and description (an uncertain
    /// parameter's interval and nominal value); on `der x` the state's linearised row; in
    /// the design block the design's gains, eps regions and certificate; on a built-in word
    /// its description.
    pub fn hover(&self, offset: usize, stages: &Stages) -> Option<Hover> {
        let file = self.file.as_ref()?;
        let (block, item) = self.block_at(offset);
        // `der x = ...`: on the keyword or the name, the derived row.
        if let Some(ast::Item::Model(m)) = item {
            for it in &m.items {
                if let ast::ModelItem::Der { name, span, .. } = it
                    && span.start as usize <= offset
                    && offset <= name.span.end as usize
                {
                    return Some(Hover {
                        markdown: self.der_hover(name, stages),
                        span: Span::new(span.start as usize, name.span.end as usize),
                    });
                }
            }
        }
        if let Some(o) = self.occurrence_at(offset) {
            let markdown = match o.target {
                Target::Symbol(i) => self.symbol_hover(i),
                Target::Function(f) => {
                    let args = if f.arity() == 2 { "y, x" } else { "x" };
                    format!(
                        "```rt\n{}({args})\n```\n{}",
                        f.name(),
                        builtins::function_doc(f)
                    )
                }
                Target::Signal(s) => {
                    let s = &SIGNALS[s];
                    format!("```rt\n{}\n```\n{}", s.signature, s.doc)
                }
                Target::Argument(s, a) => {
                    let s = &SIGNALS[s];
                    let (name, doc) = s.args[a];
                    format!("argument `{name}` of `{}`: {doc}", s.signature)
                }
                Target::Matrix(m) => {
                    format!("`{m}`: {}", builtins::matrix_doc(m).unwrap_or_default())
                }
                Target::Value(w) => {
                    format!("`{w}`: {}", builtins::value_word_doc(w).unwrap_or_default())
                }
                Target::Unknown => return None,
            };
            return Some(Hover {
                markdown,
                span: o.span,
            });
        }
        if let Some(ast::Item::Design(_)) = item {
            return Some(Hover {
                markdown: design_hover(&stages.design),
                span: design_span(file, offset)?,
            });
        }
        // A keyword: what the statement does.
        let toks = tokens::lex_file(&self.source, Some(file));
        let t = toks.iter().find(|t| {
            t.kind == tokens::Kind::Word && t.start as usize <= offset && offset <= t.end as usize
        })?;
        let word = &self.source[t.start as usize..t.end as usize];
        let doc = builtins::keyword_doc(word, block)?;
        Some(Hover {
            markdown: doc.to_string(),
            span: Span::new(t.start as usize, t.end as usize),
        })
    }

    fn symbol_hover(&self, i: usize) -> String {
        let s = &self.symbols[i];
        let decl = self.source[s.span.range()].trim();
        let mut md = format!("```rt\n{decl}\n```\n");
        let mut what = format!("**{}** `{}`", s.kind.noun(), s.name);
        let model = self.spec.as_ref().map(|spec| &spec.model);
        if s.kind == SymbolKind::State {
            let n = self
                .symbols
                .iter()
                .filter(|x| x.kind == SymbolKind::State)
                .count();
            what.push_str(&format!(", x_{} of {n}", s.index + 1));
        }
        if let Some(u) = &s.unit {
            what.push_str(&format!(" · unit {u}"));
        }
        if let Some(d) = &s.description {
            what.push_str(&format!(" · {d}"));
        }
        md.push_str(&what);
        md.push('\n');
        match s.kind {
            SymbolKind::Const => {
                if let Some(c) = model.and_then(|m| m.consts.get(s.index)) {
                    md.push_str(&format!("\nvalue {}\n", show_exact(&c.value)));
                }
            }
            SymbolKind::Uncertain => {
                md.push('\n');
                md.push_str(&match model.and_then(|m| m.params.get(s.index)) {
                    Some(p) => format!(
                        "interval [{}, {}] · nominal {}\n",
                        show_exact(&p.min),
                        show_exact(&p.max),
                        show_exact(&p.nominal)
                    ),
                    None => self.uncertain_as_written(s).unwrap_or_default(),
                });
            }
            SymbolKind::Disturbance => {
                md.push_str("\nzero in the design; scenarios give it a signal\n");
            }
            _ => {}
        }
        md
    }

    /// An uncertain parameter's interval and nominal value as written (when the spec does
    /// not check, so that the values are not known).
    fn uncertain_as_written(&self, s: &Symbol) -> Option<String> {
        let file = self.file.as_ref()?;
        for item in &file.items {
            let ast::Item::Model(m) = item else { continue };
            for it in &m.items {
                if let ast::ModelItem::Uncertain {
                    name,
                    interval_span,
                    nominal,
                    ..
                } = it
                    && name.span == s.name_span
                {
                    let nominal = match nominal {
                        Some(n) => self.source[n.span.range()].to_string(),
                        None => "the midpoint".to_string(),
                    };
                    return Some(format!(
                        "interval {} · nominal {nominal} (as written; the values are shown when the spec checks)\n",
                        &self.source[interval_span.range()]
                    ));
                }
            }
        }
        None
    }

    fn der_hover(&self, name: &ast::Ident, stages: &Stages) -> String {
        let state = self
            .symbols
            .iter()
            .position(|s| s.kind == SymbolKind::State && s.name == name.name);
        let mut md = match state {
            Some(i) => self.symbol_hover(i),
            None => format!("`der {}`: not a declared state\n", name.name),
        };
        md.push('\n');
        md.push_str(&match (&stages.derived, state) {
            (Stage::Ready(rows), Some(i)) => {
                rows.get(self.symbols[i].index).cloned().unwrap_or_default()
            }
            (Stage::Running, _) => "deriving A(q) ...".to_string(),
            (Stage::NotRun(why), _) => format!("no derived row: {why}"),
            (Stage::Failed(why), _) => format!("the derivation failed: {why}"),
            (Stage::Ready(_), None) => String::new(),
        });
        md
    }
}

fn design_hover(stage: &Stage<String>) -> String {
    match stage {
        Stage::Ready(text) => format!("```text\n{}```", text),
        Stage::Running => "designing the controller and its certificate ...".into(),
        Stage::NotRun(why) => format!("no design yet: {why}"),
        Stage::Failed(why) => format!("the design failed: {why}"),
    }
}

/// The `design` keyword's span, for a hover anywhere in the design block.
fn design_span(file: &ast::File, offset: usize) -> Option<Span> {
    file.items.iter().find_map(|i| match i {
        ast::Item::Design(d)
            if d.span.start as usize <= offset && offset <= d.span.end as usize =>
        {
            Some(Span::new(
                d.span.start as usize,
                d.span.start as usize + "design".len(),
            ))
        }
        _ => None,
    })
}

fn is_keyword(w: &str) -> bool {
    builtins::KEYWORDS
        .iter()
        .any(|k| k.word.split(' ').next() == Some(w))
        || builtins::OTHER_KEYWORDS.iter().any(|(k, _)| *k == w)
}

/// An exact number for people: its decimal expansion when that is finite and short, else
/// p/q with an approximation.
fn show_exact(v: &crate::cas::Rational) -> String {
    use num_bigint::BigInt;
    use num_traits::{Signed, Zero};
    if v.is_integer() {
        return v.trunc().to_string();
    }
    // p/q has a finite decimal expansion when q = 2^a 5^b; then v 10^max(a, b) is whole.
    let mut d = v.denom().clone();
    let mut count = [0usize; 2];
    for (k, f) in [2u32, 5].into_iter().enumerate() {
        let f = BigInt::from(f);
        while (&d % &f).is_zero() {
            d /= &f;
            count[k] += 1;
        }
    }
    let places = count[0].max(count[1]);
    if d == BigInt::from(1) && places <= 30 {
        let scaled =
            (v * crate::cas::Rational::from_integer(BigInt::from(10).pow(places as u32))).trunc();
        let digits = format!("{:0>width$}", scaled.abs(), width = places + 1);
        let (int, frac) = digits.split_at(digits.len() - places);
        let sign = if v.is_negative() { "-" } else { "" };
        return format!("{sign}{int}.{frac}");
    }
    let approx = v.to_f64();
    format!("{v} (about {})", crate::numfmt::significant(approx, 8))
}

/// The linearised row of every state (method.md sections 2 and 7): `der x_i` at the
/// operating point is `sum_j A[i, j](q) x_j + b[i](q) u`, with the constants substituted;
/// each row as Markdown with the entries' values at the nominal point.
pub fn derived_rows(d: &derive::Derivation, spec: &ir::Spec) -> Vec<String> {
    use crate::cas::Style;
    let nominal = d.nominal();
    let at: Vec<String> = d
        .uncertain
        .iter()
        .zip(&nominal)
        .map(|(p, v)| format!("{} = {}", p.name, crate::numfmt::significant(*v, 6)))
        .collect();
    let input = &spec.model.input.name;
    (0..d.n)
        .map(|i| {
            let mut polys: Vec<crate::cas::Poly> = d.numeric.a_row(i).to_vec();
            polys.push(d.numeric.b()[i].clone());
            let values = d
                .compile(&polys)
                .map(|c| c.eval_f64(&nominal))
                .unwrap_or_default();
            let mut md = format!(
                "linearised at the operating point (row {} of A(q) and b(q)):\n\n```text\n{}' =",
                i + 1,
                d.states[i]
            );
            let names = d.states.iter().chain(std::iter::once(input));
            let mut first = true;
            for (k, (p, var)) in polys.iter().zip(names).enumerate() {
                if p.is_zero() {
                    continue;
                }
                let entry = d.ctx.print_brief(p, Style::Decimal);
                md.push_str(&format!(
                    "{}({entry}) {var}",
                    if first { " " } else { "\n     + " }
                ));
                // The value at the nominal point, for entries that depend on q.
                if let Some(v) = values.get(k)
                    && !at.is_empty()
                    && p.as_constant().is_none()
                {
                    md.push_str(&format!(
                        "   [nominal {}]",
                        crate::numfmt::significant(*v, 6)
                    ));
                }
                first = false;
            }
            if first {
                md.push_str(" 0");
            }
            md.push_str("\n```\n");
            if !at.is_empty() {
                md.push_str(&format!("nominal point: {}\n", at.join(", ")));
            }
            md
        })
        .collect()
}

/// The design's text for the hover on the design block: T, the eps regions and choices,
/// the gains and the certificate's figures (the design snapshot's sections).
pub fn design_text(c: &crate::Compilation) -> String {
    let mut s = crate::report::snapshot::design_section(&c.design);
    s.push_str(&crate::report::snapshot::certificate_section(
        &c.certificate,
    ));
    s
}

/// Builds the symbol table and the occurrences of a parsed file.
struct Indexer<'a> {
    a: &'a mut Analysis,
    /// The first declaration of each model name.
    names: BTreeMap<String, usize>,
    counts: BTreeMap<&'static str, usize>,
}

impl Indexer<'_> {
    fn run(a: &mut Analysis, file: &ast::File) {
        let mut ix = Indexer {
            a,
            names: BTreeMap::new(),
            counts: BTreeMap::new(),
        };
        // Declarations first: uses may come before them (lets, ders, outputs).
        for item in &file.items {
            match item {
                ast::Item::Model(m) => {
                    ix.declare(&m.name, SymbolKind::Model, m.span, None, false);
                    for it in &m.items {
                        ix.declare_item(it);
                    }
                }
                ast::Item::Scenario(s) => {
                    ix.declare(&s.name, SymbolKind::Scenario, s.span, None, false);
                }
                ast::Item::Design(_) => {}
            }
        }
        for item in &file.items {
            match item {
                ast::Item::Model(m) => m.items.iter().for_each(|it| ix.model_uses(it)),
                ast::Item::Design(d) => d.items.iter().for_each(|it| ix.design_uses(it)),
                ast::Item::Scenario(s) => s.items.iter().for_each(|it| ix.scenario_uses(it)),
            }
        }
        ix.a.occurrences
            .sort_by_key(|o| (o.span.start, !o.declaration));
    }

    fn declare(
        &mut self,
        name: &ast::Ident,
        kind: SymbolKind,
        span: Span,
        doc: Option<&ast::Doc>,
        model_name: bool,
    ) {
        let index = self.counts.entry(kind.noun()).or_default();
        let i = self.a.symbols.len();
        self.a.symbols.push(Symbol {
            name: name.name.clone(),
            kind,
            name_span: name.span,
            span,
            unit: doc.and_then(|d| d.unit.as_ref()).map(|u| u.value.clone()),
            description: doc
                .and_then(|d| d.description.as_ref())
                .map(|u| u.value.clone()),
            index: *index,
        });
        *index += 1;
        if model_name {
            self.names.entry(name.name.clone()).or_insert(i);
        }
        self.a.occurrences.push(Occurrence {
            span: name.span,
            target: Target::Symbol(i),
            declaration: true,
        });
    }

    fn declare_item(&mut self, it: &ast::ModelItem) {
        use ast::ModelItem as M;
        match it {
            M::Const {
                name, doc, span, ..
            } => self.declare(name, SymbolKind::Const, *span, Some(doc), true),
            M::Uncertain {
                name, doc, span, ..
            } => self.declare(name, SymbolKind::Uncertain, *span, Some(doc), true),
            M::Signal {
                kind,
                name,
                doc,
                span,
            } => {
                let kind = match kind {
                    ast::SignalKind::State => SymbolKind::State,
                    ast::SignalKind::Input => SymbolKind::Input,
                    ast::SignalKind::Disturbance => SymbolKind::Disturbance,
                };
                self.declare(name, kind, *span, Some(doc), true)
            }
            // `output y = expr` declares y; `output x` names a state.
            M::Output {
                name,
                expr: Some(_),
                doc,
                span,
            } => self.declare(name, SymbolKind::Output, *span, Some(doc), true),
            M::Let { name, span, .. } => self.declare(name, SymbolKind::Let, *span, None, true),
            _ => {}
        }
    }

    /// A use of a model name.
    fn use_name(&mut self, name: &str, span: Span) {
        let target = self
            .names
            .get(name)
            .map_or(Target::Unknown, |&i| Target::Symbol(i));
        self.a.occurrences.push(Occurrence {
            span,
            target,
            declaration: false,
        });
    }

    fn word(&mut self, span: Span, target: Target) {
        self.a.occurrences.push(Occurrence {
            span,
            target,
            declaration: false,
        });
    }

    fn expr(&mut self, e: &ast::Expr) {
        struct Uses(Vec<(Span, Result<String, Option<ir::Func>>)>);
        impl ast::Visit for Uses {
            fn expr(&mut self, e: &ast::Expr) {
                match &e.kind {
                    ast::ExprKind::Name(n) => self.0.push((e.span, Ok(n.clone()))),
                    ast::ExprKind::Call(f, _) => self.0.push((
                        f.span,
                        Err(ir::Func::ALL.iter().copied().find(|g| g.name() == f.name)),
                    )),
                    _ => {}
                }
            }
        }
        let mut uses = Uses(Vec::new());
        ast::visit_expr(&mut uses, e);
        for (span, u) in uses.0 {
            match u {
                Ok(name) => self.use_name(&name, span),
                Err(Some(f)) => self.word(span, Target::Function(f)),
                Err(None) => self.word(span, Target::Unknown),
            }
        }
    }

    fn matrix(&mut self, m: &ast::MatrixAssign) {
        let target = match m.name.name.as_str() {
            "A" => Target::Matrix("A"),
            "b" => Target::Matrix("b"),
            "c" => Target::Matrix("c"),
            "T" => Target::Matrix("T"),
            _ => Target::Unknown,
        };
        self.word(m.name.span, target);
        let mut stack = vec![&m.value];
        while let Some(v) = stack.pop() {
            match v {
                ast::MatrixLit::Scalar(e) => self.expr(e),
                ast::MatrixLit::List(elems, _) => stack.extend(elems.iter()),
            }
        }
    }

    fn model_uses(&mut self, it: &ast::ModelItem) {
        use ast::ModelItem as M;
        match it {
            M::Const { expr, .. } | M::Let { expr, .. } => self.expr(expr),
            M::Uncertain {
                min, max, nominal, ..
            } => {
                self.expr(min);
                self.expr(max);
                if let Some(n) = nominal {
                    self.expr(n);
                }
            }
            M::Signal { .. } => {}
            M::Output { name, expr, .. } => match expr {
                Some(e) => self.expr(e),
                None => self.use_name(&name.name, name.span),
            },
            M::Der { name, expr, .. } => {
                self.use_name(&name.name, name.span);
                self.expr(expr);
            }
            M::OperatingPoint { bindings, .. } => {
                for b in bindings {
                    self.use_name(&b.name.name, b.name.span);
                    self.expr(&b.expr);
                }
            }
            M::Matrix(m) => self.matrix(m),
        }
    }

    fn design_uses(&mut self, it: &ast::DesignItem) {
        match it {
            ast::DesignItem::Track { name, .. } => self.use_name(&name.name, name.span),
            ast::DesignItem::Matrix(m) => self.matrix(m),
            _ => {}
        }
    }

    fn signal(&mut self, call: &ast::SignalCall) {
        let Some(s) = builtins::signal(&call.name.name) else {
            self.word(call.name.span, Target::Unknown);
            return;
        };
        self.word(call.name.span, Target::Signal(s));
        for a in &call.args {
            if let Some(n) = &a.name {
                let target = SIGNALS[s]
                    .args
                    .iter()
                    .position(|(x, _)| *x == n.name)
                    .map_or(Target::Unknown, |k| Target::Argument(s, k));
                self.word(n.span, target);
            }
        }
    }

    fn scenario_uses(&mut self, it: &ast::ScenarioItem) {
        use ast::ScenarioItem as S;
        match it {
            S::Reference { name, signal, .. } | S::Disturbance { name, signal, .. } => {
                self.use_name(&name.name, name.span);
                self.signal(signal);
            }
            S::Fault { input, .. } => self.use_name(&input.name, input.span),
            S::Limit { state, .. } => self.use_name(&state.name, state.span),
            S::RunValues { param, values, .. } => {
                self.use_name(&param.name, param.span);
                for v in values {
                    if let ast::RunValueAst::Name(n) = v {
                        let w = builtins::RUN_VALUES.iter().find(|w| **w == n.name);
                        self.word(n.span, w.map_or(Target::Unknown, |w| Target::Value(w)));
                    }
                }
            }
            S::Integrator { name, .. } => {
                let w = builtins::INTEGRATORS.iter().find(|w| **w == name.name);
                self.word(name.span, w.map_or(Target::Unknown, |w| Target::Value(w)));
            }
            S::Duration { .. } | S::Step { .. } | S::RunGrid { .. } => {}
        }
    }
}
