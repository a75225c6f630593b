//! `robc lsp`: the language server, over stdio (issue 16 item 1). Consumes the client's
//! JSON-RPC messages, produces diagnostics, hovers, definitions, references, completions,
//! document symbols, semantic tokens and formatting edits.
//!
//! Built on lsp-server and lsp-types, rust-analyzer's own transport and protocol types:
//! synchronous, with crossbeam channels, so the main loop can wait on the client and on the
//! heavy stages at once without an async runtime (tower-lsp would bring tokio for a server
//! that needs no concurrency on its request path).
//!
//! The request path only parses and checks (`robc::ide`, milliseconds). The heavy stages
//! (derivation, design, certificate) run in a child process, `robc lsp --stage-worker`,
//! managed by a worker thread: a change to the document kills the running child, so a
//! stale design never takes a core from the new one, and a crash in a stage cannot take the
//! server down. Results carry the document version they were computed for and are dropped
//! when the document has moved on.

use crate::diag::Diagnostic;
use crate::ide::{self, Analysis, Stage, Stages, TokenClass};
use crossbeam_channel::{Receiver, Sender, never, select, unbounded};
use lsp_server::{Connection, ErrorCode, Message, Notification, Request, Response};
use lsp_types as lsp;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, VecDeque};
use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::Instant;

/// Serves one client on stdin/stdout until it says `exit`. Returns the exit code.
pub fn run() -> i32 {
    let (connection, io_threads) = Connection::stdio();
    let code = match serve(&connection) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("robc lsp: {e}");
            1
        }
    };
    drop(connection);
    // The reader thread ends with stdin; a broken pipe there is the client's business.
    let _ = io_threads.join();
    code
}

fn serve(connection: &Connection) -> Result<(), Box<dyn std::error::Error>> {
    let (id, _params) = connection.initialize_start()?;
    let result = lsp::InitializeResult {
        capabilities: capabilities(),
        server_info: Some(lsp::ServerInfo {
            name: "robc".into(),
            version: Some(crate::VERSION.into()),
        }),
    };
    connection.initialize_finish(id, serde_json::to_value(result)?)?;
    let (jobs, job_rx) = unbounded();
    let (event_tx, events) = unbounded();
    let exe = std::env::current_exe()?;
    let worker = std::thread::spawn(move || worker(exe, job_rx, event_tx));
    let mut server = Server {
        out: connection.sender.clone(),
        jobs,
        docs: BTreeMap::new(),
    };
    loop {
        select! {
            recv(connection.receiver) -> msg => match msg {
                Ok(Message::Request(req)) => {
                    if connection.handle_shutdown(&req)? {
                        break;
                    }
                    server.request(req);
                }
                Ok(Message::Notification(n)) => server.notification(n),
                Ok(Message::Response(_)) => {}
                Err(_) => break,
            },
            recv(events) -> ev => match ev {
                Ok(ev) => server.stage_event(ev),
                Err(_) => break,
            },
        }
    }
    let _ = server.jobs.send(Job::Stop);
    let _ = worker.join();
    Ok(())
}

fn capabilities() -> lsp::ServerCapabilities {
    lsp::ServerCapabilities {
        position_encoding: Some(lsp::PositionEncodingKind::UTF16),
        text_document_sync: Some(lsp::TextDocumentSyncCapability::Kind(
            lsp::TextDocumentSyncKind::FULL,
        )),
        hover_provider: Some(lsp::HoverProviderCapability::Simple(true)),
        definition_provider: Some(lsp::OneOf::Left(true)),
        references_provider: Some(lsp::OneOf::Left(true)),
        document_symbol_provider: Some(lsp::OneOf::Left(true)),
        document_formatting_provider: Some(lsp::OneOf::Left(true)),
        completion_provider: Some(lsp::CompletionOptions::default()),
        semantic_tokens_provider: Some(
            lsp::SemanticTokensServerCapabilities::SemanticTokensOptions(
                lsp::SemanticTokensOptions {
                    legend: legend(),
                    full: Some(lsp::SemanticTokensFullOptions::Bool(true)),
                    range: None,
                    work_done_progress_options: Default::default(),
                },
            ),
        ),
        ..Default::default()
    }
}

/// The semantic token legend: one type per [`TokenClass`], in [`TokenClass::ALL`]'s order.
fn legend() -> lsp::SemanticTokensLegend {
    use lsp::SemanticTokenType as T;
    let name = |c: TokenClass| match c {
        TokenClass::Keyword => T::KEYWORD,
        TokenClass::Comment => T::COMMENT,
        TokenClass::String => T::STRING,
        TokenClass::Number => T::NUMBER,
        TokenClass::Operator => T::OPERATOR,
        TokenClass::Unit => T::TYPE,
        TokenClass::Namespace => T::NAMESPACE,
        TokenClass::Variable => T::VARIABLE,
        TokenClass::Parameter => T::PARAMETER,
        TokenClass::Function => T::FUNCTION,
        TokenClass::Property => T::PROPERTY,
        TokenClass::Value => T::ENUM_MEMBER,
    };
    lsp::SemanticTokensLegend {
        token_types: TokenClass::ALL.iter().map(|c| name(*c)).collect(),
        token_modifiers: vec![
            lsp::SemanticTokenModifier::DECLARATION,
            lsp::SemanticTokenModifier::READONLY,
            lsp::SemanticTokenModifier::DEFAULT_LIBRARY,
        ],
    }
}

/// One open document.
struct Doc {
    uri: lsp::Uri,
    version: i32,
    analysis: Analysis,
    stages: Stages,
    /// Diagnostics of the heavy stages for this version.
    stage_diagnostics: Vec<Wire>,
}

struct Server {
    out: Sender<Message>,
    jobs: Sender<Job>,
    docs: BTreeMap<String, Doc>,
}

impl Server {
    fn send(&self, m: impl Into<Message>) {
        // The writer thread is gone only when the client is: nothing left to tell it.
        let _ = self.out.send(m.into());
    }

    fn notify<N: lsp::notification::Notification>(&self, params: N::Params) {
        self.send(Notification::new(N::METHOD.into(), params));
    }

    fn log(&self, message: String) {
        self.notify::<lsp::notification::LogMessage>(lsp::LogMessageParams {
            typ: lsp::MessageType::LOG,
            message,
        });
    }

    fn notification(&mut self, n: Notification) {
        use lsp::notification::{
            DidChangeTextDocument, DidCloseTextDocument, DidOpenTextDocument, Notification as _,
        };
        match n.method.as_str() {
            DidOpenTextDocument::METHOD => {
                if let Ok(p) = serde_json::from_value::<lsp::DidOpenTextDocumentParams>(n.params) {
                    let d = p.text_document;
                    self.update(d.uri, d.version, d.text);
                }
            }
            DidChangeTextDocument::METHOD => {
                if let Ok(p) = serde_json::from_value::<lsp::DidChangeTextDocumentParams>(n.params)
                    // Full sync: the last change holds the whole text.
                    && let Some(c) = p.content_changes.into_iter().last()
                {
                    self.update(p.text_document.uri, p.text_document.version, c.text);
                }
            }
            DidCloseTextDocument::METHOD => {
                if let Ok(p) = serde_json::from_value::<lsp::DidCloseTextDocumentParams>(n.params) {
                    let key = p.text_document.uri.as_str().to_string();
                    self.docs.remove(&key);
                    let _ = self.jobs.send(Job::Cancel { uri: key });
                    self.notify::<lsp::notification::PublishDiagnostics>(
                        lsp::PublishDiagnosticsParams {
                            uri: p.text_document.uri,
                            diagnostics: Vec::new(),
                            version: None,
                        },
                    );
                }
            }
            _ => {}
        }
    }

    /// A new text for a document: check it at once, publish its diagnostics, and start the
    /// heavy stages for it (which cancels those of the previous text).
    fn update(&mut self, uri: lsp::Uri, version: i32, text: String) {
        let key = uri.as_str().to_string();
        let analysis = Analysis::new(&text);
        let checks = analysis.spec.is_some();
        let stages = if checks {
            Stages {
                derived: Stage::Running,
                design: Stage::Running,
            }
        } else {
            let why = "the spec has errors".to_string();
            Stages {
                derived: Stage::NotRun(why.clone()),
                design: Stage::NotRun(why),
            }
        };
        let doc = Doc {
            uri,
            version,
            analysis,
            stages,
            stage_diagnostics: Vec::new(),
        };
        self.publish(&doc);
        self.docs.insert(key.clone(), doc);
        let _ = self.jobs.send(if checks {
            Job::Run {
                uri: key,
                version,
                text,
            }
        } else {
            Job::Cancel { uri: key }
        });
    }

    fn publish(&self, doc: &Doc) {
        let a = &doc.analysis;
        let diagnostics = a
            .diagnostics
            .iter()
            .map(Wire::from)
            .chain(doc.stage_diagnostics.iter().cloned())
            .map(|d| to_lsp(&d, &doc.uri, a))
            .collect();
        self.notify::<lsp::notification::PublishDiagnostics>(lsp::PublishDiagnosticsParams {
            uri: doc.uri.clone(),
            diagnostics,
            version: Some(doc.version),
        });
    }

    fn stage_event(&mut self, ev: Event) {
        if let EventKind::Cancelled = ev.what {
            // Cancelled because the document moved on: only said.
            self.log(format!(
                "robc: cancelled the design of version {}",
                ev.version
            ));
            return;
        }
        let Some(doc) = self.docs.get_mut(&ev.uri) else {
            return;
        };
        if doc.version != ev.version {
            return;
        }
        let mut republish = false;
        let message = match ev.what {
            EventKind::Stage(WireEvent::Derived(rows)) => {
                doc.stages.derived = Stage::Ready(rows);
                format!("derived A(q) for version {}", ev.version)
            }
            EventKind::Stage(WireEvent::Designed(text)) => {
                doc.stages.design = Stage::Ready(text);
                format!(
                    "designed and certified version {} in {} ms",
                    ev.version, ev.millis
                )
            }
            EventKind::Stage(WireEvent::Failed { stage, diagnostics }) => {
                let summary = diagnostics
                    .iter()
                    .map(|d| format!("{}: {}", d.code, d.message))
                    .collect::<Vec<_>>()
                    .join("; ");
                if stage == "derive" {
                    doc.stages.derived = Stage::Failed(summary.clone());
                }
                doc.stages.design = Stage::Failed(summary);
                doc.stage_diagnostics = diagnostics;
                republish = true;
                format!("the {stage} of version {} failed", ev.version)
            }
            EventKind::Cancelled => return,
            EventKind::Crashed(why) => {
                let why = format!("the stage worker stopped: {why}");
                doc.stages.design = Stage::Failed(why.clone());
                if doc.stages.derived == Stage::Running {
                    doc.stages.derived = Stage::Failed(why.clone());
                }
                why
            }
        };
        if republish && let Some(doc) = self.docs.get(&ev.uri) {
            self.publish(doc);
        }
        self.log(format!("robc: {message}"));
    }

    fn request(&mut self, req: Request) {
        let id = req.id.clone();
        let response = match self.answer(req) {
            Ok(value) => Response::new_ok(id, value),
            Err((code, message)) => Response::new_err(id, code as i32, message),
        };
        self.send(response);
    }

    fn doc(&self, uri: &lsp::Uri) -> Result<&Doc, (ErrorCode, String)> {
        self.docs.get(uri.as_str()).ok_or((
            ErrorCode::InvalidParams,
            format!("`{}` is not open", uri.as_str()),
        ))
    }

    fn answer(&mut self, req: Request) -> Result<serde_json::Value, (ErrorCode, String)> {
        use lsp::request::{
            Completion, DocumentSymbolRequest, Formatting, GotoDefinition, HoverRequest,
            References, Request as _, SemanticTokensFullRequest,
        };
        fn params<P: serde::de::DeserializeOwned>(req: Request) -> Result<P, (ErrorCode, String)> {
            serde_json::from_value(req.params)
                .map_err(|e| (ErrorCode::InvalidParams, e.to_string()))
        }
        let json = |v: serde_json::Result<serde_json::Value>| {
            v.map_err(|e| (ErrorCode::InternalError, e.to_string()))
        };
        match req.method.as_str() {
            HoverRequest::METHOD => {
                let p: lsp::HoverParams = params(req)?;
                let doc = self.doc(&p.text_document_position_params.text_document.uri)?;
                let a = &doc.analysis;
                let at = offset(a, p.text_document_position_params.position);
                let hover = a.hover(at, &doc.stages).map(|h| lsp::Hover {
                    contents: lsp::HoverContents::Markup(lsp::MarkupContent {
                        kind: lsp::MarkupKind::Markdown,
                        value: h.markdown,
                    }),
                    range: Some(range(a, h.span)),
                });
                json(serde_json::to_value(hover))
            }
            GotoDefinition::METHOD => {
                let p: lsp::GotoDefinitionParams = params(req)?;
                let tdp = p.text_document_position_params;
                let doc = self.doc(&tdp.text_document.uri)?;
                let a = &doc.analysis;
                let def = a.definition(offset(a, tdp.position)).map(|span| {
                    lsp::GotoDefinitionResponse::Scalar(lsp::Location {
                        uri: doc.uri.clone(),
                        range: range(a, span),
                    })
                });
                json(serde_json::to_value(def))
            }
            References::METHOD => {
                let p: lsp::ReferenceParams = params(req)?;
                let tdp = p.text_document_position;
                let doc = self.doc(&tdp.text_document.uri)?;
                let a = &doc.analysis;
                let refs: Vec<lsp::Location> = a
                    .references(offset(a, tdp.position), p.context.include_declaration)
                    .into_iter()
                    .map(|span| lsp::Location {
                        uri: doc.uri.clone(),
                        range: range(a, span),
                    })
                    .collect();
                json(serde_json::to_value(refs))
            }
            Completion::METHOD => {
                let p: lsp::CompletionParams = params(req)?;
                let tdp = p.text_document_position;
                let doc = self.doc(&tdp.text_document.uri)?;
                let a = &doc.analysis;
                let items: Vec<lsp::CompletionItem> = a
                    .completions(offset(a, tdp.position))
                    .into_iter()
                    .map(|c| lsp::CompletionItem {
                        label: c.label,
                        kind: Some(completion_kind(c.kind)),
                        detail: Some(c.detail),
                        ..Default::default()
                    })
                    .collect();
                json(serde_json::to_value(lsp::CompletionResponse::Array(items)))
            }
            DocumentSymbolRequest::METHOD => {
                let p: lsp::DocumentSymbolParams = params(req)?;
                let doc = self.doc(&p.text_document.uri)?;
                let a = &doc.analysis;
                let symbols: Vec<lsp::DocumentSymbol> = a
                    .document_symbols()
                    .iter()
                    .map(|s| document_symbol(a, s))
                    .collect();
                json(serde_json::to_value(lsp::DocumentSymbolResponse::Nested(
                    symbols,
                )))
            }
            SemanticTokensFullRequest::METHOD => {
                let p: lsp::SemanticTokensParams = params(req)?;
                let doc = self.doc(&p.text_document.uri)?;
                json(serde_json::to_value(lsp::SemanticTokensResult::Tokens(
                    semantic_tokens(&doc.analysis),
                )))
            }
            Formatting::METHOD => {
                let p: lsp::DocumentFormattingParams = params(req)?;
                let doc = self.doc(&p.text_document.uri)?;
                let a = &doc.analysis;
                match crate::fmt::format(&a.source) {
                    Ok(text) if text == a.source => json(serde_json::to_value(Vec::<()>::new())),
                    Ok(text) => json(serde_json::to_value(vec![lsp::TextEdit {
                        range: range(a, crate::diag::Span::new(0, a.source.len())),
                        new_text: text,
                    }])),
                    Err(d) => Err((
                        ErrorCode::RequestFailed,
                        format!("cannot format: {}: {}", d.code, d.message),
                    )),
                }
            }
            _ => Err((
                ErrorCode::MethodNotFound,
                format!("robc lsp does not handle `{}`", req.method),
            )),
        }
    }
}

fn offset(a: &Analysis, p: lsp::Position) -> usize {
    a.offset(ide::Position {
        line: p.line,
        column: p.character,
    })
}

fn position(a: &Analysis, offset: usize) -> lsp::Position {
    let p = a.position(offset);
    lsp::Position {
        line: p.line,
        character: p.column,
    }
}

fn range(a: &Analysis, span: crate::diag::Span) -> lsp::Range {
    lsp::Range {
        start: position(a, span.start as usize),
        end: position(a, span.end as usize),
    }
}

fn completion_kind(k: ide::CompletionKind) -> lsp::CompletionItemKind {
    use ide::{CompletionKind as C, SymbolKind as S};
    use lsp::CompletionItemKind as K;
    match k {
        C::Symbol(S::Const) => K::CONSTANT,
        C::Symbol(S::Uncertain) => K::TYPE_PARAMETER,
        C::Symbol(S::Let) => K::VARIABLE,
        C::Symbol(_) => K::FIELD,
        C::Function | C::Signal => K::FUNCTION,
        C::Keyword => K::KEYWORD,
        C::Value => K::ENUM_MEMBER,
    }
}

fn document_symbol(a: &Analysis, s: &ide::DocumentSymbol) -> lsp::DocumentSymbol {
    use ide::SymbolKind as S;
    use lsp::SymbolKind as K;
    let kind = match s.kind {
        S::Model => K::MODULE,
        S::Design => K::OBJECT,
        S::Scenario => K::EVENT,
        S::Const => K::CONSTANT,
        S::Uncertain => K::TYPE_PARAMETER,
        S::State | S::Input | S::Disturbance | S::Output => K::FIELD,
        S::Let => K::VARIABLE,
    };
    #[allow(deprecated, reason = "lsp-types requires the field; it is always None")]
    lsp::DocumentSymbol {
        name: s.name.clone(),
        detail: s.detail.clone(),
        kind,
        tags: None,
        deprecated: None,
        range: range(a, s.span),
        selection_range: range(a, s.name_span),
        children: Some(s.children.iter().map(|c| document_symbol(a, c)).collect()),
    }
}

/// The protocol's relative encoding: each token's line and start as deltas from the
/// previous token's, lengths and starts in UTF-16 units.
fn semantic_tokens(a: &Analysis) -> lsp::SemanticTokens {
    let mut data = Vec::new();
    let (mut line, mut start) = (0u32, 0u32);
    for t in a.semantic_tokens() {
        let from = a.position(t.span.start as usize);
        let to = a.position(t.span.end as usize);
        if to.line != from.line {
            continue; // tokens never span lines; be safe
        }
        let class = TokenClass::ALL
            .iter()
            .position(|c| *c == t.class)
            .unwrap_or(0);
        let modifiers =
            u32::from(t.declaration) | u32::from(t.readonly) << 1 | u32::from(t.builtin) << 2;
        let delta_line = from.line - line;
        let delta_start = if delta_line == 0 {
            from.column - start
        } else {
            from.column
        };
        data.push(lsp::SemanticToken {
            delta_line,
            delta_start,
            length: to.column - from.column,
            token_type: class as u32,
            token_modifiers_bitset: modifiers,
        });
        (line, start) = (from.line, from.column);
    }
    lsp::SemanticTokens {
        result_id: None,
        data,
    }
}

// ---- diagnostics ------------------------------------------------------------------------

/// A diagnostic as it crosses the process boundary: `robc::diag::Diagnostic`'s JSON form
/// (its serialisation), read back with owned strings.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Wire {
    severity: String,
    code: String,
    message: String,
    labels: Vec<WireLabel>,
    notes: Vec<String>,
    help: Option<String>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
struct WireLabel {
    span: WireSpan,
    message: String,
    primary: bool,
}

#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
struct WireSpan {
    start: u32,
    end: u32,
}

impl WireSpan {
    fn span(self) -> crate::diag::Span {
        crate::diag::Span::new(self.start as usize, self.end as usize)
    }
}

impl From<&Diagnostic> for Wire {
    fn from(d: &Diagnostic) -> Wire {
        Wire {
            severity: serde_json::to_value(d.severity)
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_else(|| "error".into()),
            code: d.code.to_string(),
            message: d.message.clone(),
            labels: d
                .labels
                .iter()
                .map(|l| WireLabel {
                    span: WireSpan {
                        start: l.span.start,
                        end: l.span.end,
                    },
                    message: l.message.clone(),
                    primary: l.primary,
                })
                .collect(),
            notes: d.notes.clone(),
            help: d.help.clone(),
        }
    }
}

/// An LSP diagnostic: the code, the message with the primary label, notes and help, the
/// primary range, and the secondary labels as related information.
fn to_lsp(d: &Wire, uri: &lsp::Uri, a: &Analysis) -> lsp::Diagnostic {
    let primary = d.labels.iter().find(|l| l.primary);
    let mut message = d.message.clone();
    if let Some(l) = primary
        && !l.message.is_empty()
    {
        message.push_str(&format!(" ({})", l.message));
    }
    for n in &d.notes {
        message.push_str(&format!("\nnote: {n}"));
    }
    if let Some(h) = &d.help {
        message.push_str(&format!("\nhelp: {h}"));
    }
    let related: Vec<lsp::DiagnosticRelatedInformation> = d
        .labels
        .iter()
        .filter(|l| !l.primary)
        .map(|l| lsp::DiagnosticRelatedInformation {
            location: lsp::Location {
                uri: uri.clone(),
                range: range(a, l.span.span()),
            },
            message: l.message.clone(),
        })
        .collect();
    lsp::Diagnostic {
        range: range(
            a,
            primary.map_or(crate::diag::Span::default(), |l| l.span.span()),
        ),
        severity: Some(match d.severity.as_str() {
            "warning" => lsp::DiagnosticSeverity::WARNING,
            "note" => lsp::DiagnosticSeverity::INFORMATION,
            _ => lsp::DiagnosticSeverity::ERROR,
        }),
        code: Some(lsp::NumberOrString::String(d.code.clone())),
        code_description: None,
        source: Some("robc".into()),
        message,
        related_information: (!related.is_empty()).then_some(related),
        tags: None,
        data: None,
    }
}

// ---- the heavy stages -------------------------------------------------------------------

/// What the server asks of the worker thread.
enum Job {
    /// Run the heavy stages of this text (superseding any run for the same document).
    Run {
        uri: String,
        version: i32,
        text: String,
    },
    /// Stop any run for this document.
    Cancel {
        uri: String,
    },
    Stop,
}

/// What a stage worker prints, one JSON object per line.
#[derive(Debug, Serialize, Deserialize)]
enum WireEvent {
    /// [`ide::derived_rows`].
    Derived(Vec<String>),
    /// [`ide::design_text`] of a certified design.
    Designed(String),
    /// A stage reported errors.
    Failed {
        stage: String,
        diagnostics: Vec<Wire>,
    },
}

struct Event {
    uri: String,
    version: i32,
    millis: u128,
    what: EventKind,
}

enum EventKind {
    Stage(WireEvent),
    Cancelled,
    Crashed(String),
}

/// A running stage worker.
struct Running {
    uri: String,
    version: i32,
    child: Child,
    lines: Receiver<String>,
    started: Instant,
    /// Whether it reported its last stage.
    finished: bool,
}

impl Running {
    fn kill(mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The worker thread: runs one stage worker at a time, the newest text of each document
/// first come, first served; a newer text of the running document kills it.
fn worker(exe: PathBuf, jobs: Receiver<Job>, events: Sender<Event>) {
    let mut pending: VecDeque<(String, i32, String)> = VecDeque::new();
    let mut running: Option<Running> = None;
    let event = |uri: &str, version: i32, started: Instant, what: EventKind| Event {
        uri: uri.to_string(),
        version,
        millis: started.elapsed().as_millis(),
        what,
    };
    loop {
        if running.is_none()
            && let Some((uri, version, text)) = pending.pop_front()
        {
            match spawn(&exe, &text) {
                Ok((child, lines)) => {
                    running = Some(Running {
                        uri,
                        version,
                        child,
                        lines,
                        started: Instant::now(),
                        finished: false,
                    })
                }
                Err(e) => {
                    let ev = event(&uri, version, Instant::now(), EventKind::Crashed(e));
                    let _ = events.send(ev);
                    continue;
                }
            }
        }
        let lines = running.as_ref().map_or(never(), |r| r.lines.clone());
        select! {
            recv(jobs) -> job => match job {
                Ok(Job::Run { uri, version, text }) => {
                    if let Some(r) = running.take_if(|r| r.uri == uri) {
                        let ev = event(&r.uri, r.version, r.started, EventKind::Cancelled);
                        r.kill();
                        let _ = events.send(ev);
                    }
                    pending.retain(|(u, ..)| *u != uri);
                    pending.push_back((uri, version, text));
                }
                Ok(Job::Cancel { uri }) => {
                    if let Some(r) = running.take_if(|r| r.uri == uri) {
                        let ev = event(&r.uri, r.version, r.started, EventKind::Cancelled);
                        r.kill();
                        let _ = events.send(ev);
                    }
                    pending.retain(|(u, ..)| *u != uri);
                }
                Ok(Job::Stop) | Err(_) => {
                    if let Some(r) = running.take() {
                        r.kill();
                    }
                    return;
                }
            },
            recv(lines) -> line => {
                let Some(r) = running.as_mut() else { continue };
                match line {
                    Ok(line) => match serde_json::from_str::<WireEvent>(&line) {
                        Ok(what) => {
                            r.finished |= !matches!(what, WireEvent::Derived(_));
                            let ev = event(&r.uri, r.version, r.started, EventKind::Stage(what));
                            let _ = events.send(ev);
                        }
                        Err(e) => {
                            let what = EventKind::Crashed(format!("unreadable output: {e}"));
                            let _ = events.send(event(&r.uri, r.version, r.started, what));
                        }
                    },
                    // The child closed its output: it has finished (or died).
                    Err(_) => {
                        if let Some(mut r) = running.take() {
                            let status = r.child.wait();
                            if !r.finished {
                                let why = match status {
                                    Ok(s) => format!("it exited with {s} before the design was done"),
                                    Err(e) => e.to_string(),
                                };
                                let _ = events.send(event(&r.uri, r.version, r.started, EventKind::Crashed(why)));
                            }
                        }
                    }
                }
            },
        }
    }
}

/// The arguments that make `robc` a stage worker (main.rs reads them before clap).
pub const STAGE_WORKER_ARGS: [&str; 2] = ["lsp", "--stage-worker"];

/// Starts `robc lsp --stage-worker` on `text`; its output lines arrive on the receiver,
/// which disconnects when the child closes its stdout.
fn spawn(exe: &PathBuf, text: &str) -> Result<(Child, Receiver<String>), String> {
    let mut child = Command::new(exe)
        .args(STAGE_WORKER_ARGS)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .map_err(|e| format!("cannot start `{}`: {e}", exe.display()))?;
    let mut stdin = child.stdin.take().ok_or("no stdin")?;
    let stdout = child.stdout.take().ok_or("no stdout")?;
    // Specs are small (1 MiB at most): writing all of it before reading cannot deadlock
    // against the child, which reads all of its input before it writes.
    stdin
        .write_all(text.as_bytes())
        .map_err(|e| format!("cannot write to the stage worker: {e}"))?;
    drop(stdin);
    let (tx, rx) = unbounded();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    Ok((child, rx))
}

/// `robc lsp --stage-worker`: reads a spec on stdin and prints, one JSON line each, the
/// derived rows and then the design (or the first failing stage's errors). The stages run
/// through `robc::pipeline`, as in `robc compile`, so the editor shows the same design: once
/// through the derivation, whose rows are shown at once, and once through the actuator
/// limits (the derivation again, milliseconds against the design's seconds).
pub fn stage_worker() -> i32 {
    use crate::pipeline::{self, Options, Stage};
    let mut text = String::new();
    if std::io::Read::read_to_string(&mut std::io::stdin(), &mut text).is_err() {
        return 2;
    }
    let say = |e: &WireEvent| {
        let mut out = std::io::stdout().lock();
        let line = serde_json::to_string(e).unwrap_or_default();
        let _ = writeln!(out, "{line}");
        let _ = out.flush();
    };
    // The stage that stopped a run: the first one it did not complete.
    let fail = |outcome: pipeline::Outcome| {
        let stage = Stage::ALL
            .into_iter()
            .find(|s| !outcome.reached(*s))
            .unwrap_or(Stage::Limits);
        say(&WireEvent::Failed {
            // check, derive, design, verify or limits.
            stage: format!("{stage:?}").to_lowercase(),
            diagnostics: outcome.diagnostics.iter().map(Wire::from).collect(),
        });
        0
    };
    let derived = pipeline::run("spec.rt", &text, &Options::until(Stage::Derive));
    let (Some(spec), Some(derivation), true) =
        (&derived.spec, &derived.derivation, derived.is_ok())
    else {
        return fail(derived);
    };
    say(&WireEvent::Derived(ide::derived_rows(derivation, spec)));
    let designed = pipeline::run_spec(spec.clone(), &Options::until(Stage::Limits));
    if !designed.is_ok() {
        return fail(designed);
    }
    match designed.compilation() {
        Ok(c) => {
            say(&WireEvent::Designed(ide::design_text(&c)));
            0
        }
        Err(d) => fail(pipeline::Outcome {
            diagnostics: d,
            ..Default::default()
        }),
    }
}
