//! `robc lsp` driven by a real client over JSON-RPC on stdio (issue 16 items 1 and 4):
//! initialize, open a spec with an error and receive the diagnostic at the right UTF-16
//! range, fix it and receive an empty list, hover, definition, references, completion,
//! symbols, semantic tokens, formatting, the heavy stages arriving (and being cancelled by
//! an edit), shutdown and exit.

use serde_json::{Value, json};
use std::io::{BufRead, BufReader, Read, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant};

struct Client {
    child: Child,
    stdin: ChildStdin,
    messages: Receiver<Value>,
    /// Notifications received while waiting for something else.
    seen: Vec<Value>,
    next_id: i64,
}

/// Generous: a debug build on a loaded machine.
const WAIT: Duration = Duration::from_secs(120);

impl Client {
    fn start() -> Client {
        let mut child = Command::new(env!("CARGO_BIN_EXE_robc"))
            .arg("lsp")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("robc lsp starts");
        let stdin = child.stdin.take().unwrap();
        let mut out = BufReader::new(child.stdout.take().unwrap());
        let (tx, messages) = channel();
        std::thread::spawn(move || {
            loop {
                // Content-Length framing.
                let mut len = None;
                loop {
                    let mut line = String::new();
                    if out.read_line(&mut line).unwrap_or(0) == 0 {
                        return;
                    }
                    let line = line.trim_end();
                    if line.is_empty() {
                        break;
                    }
                    if let Some(v) = line.strip_prefix("Content-Length: ") {
                        len = v.parse::<usize>().ok();
                    }
                }
                let mut body = vec![0; len.expect("a Content-Length header")];
                out.read_exact(&mut body).unwrap();
                if tx.send(serde_json::from_slice(&body).unwrap()).is_err() {
                    return;
                }
            }
        });
        Client {
            child,
            stdin,
            messages,
            seen: Vec::new(),
            next_id: 1,
        }
    }

    fn send(&mut self, v: Value) {
        let body = v.to_string();
        write!(self.stdin, "Content-Length: {}\r\n\r\n{body}", body.len()).unwrap();
        self.stdin.flush().unwrap();
    }

    fn notify(&mut self, method: &str, params: Value) {
        self.send(json!({"jsonrpc": "2.0", "method": method, "params": params}));
    }

    fn next(&mut self, until: Instant) -> Value {
        match self
            .messages
            .recv_timeout(until.saturating_duration_since(Instant::now()))
        {
            Ok(v) => v,
            Err(RecvTimeoutError::Timeout) => panic!("timed out; seen: {:#?}", self.seen),
            Err(RecvTimeoutError::Disconnected) => panic!("the server closed its output"),
        }
    }

    /// Sends a request and returns its result (panics on an error response).
    fn request(&mut self, method: &str, params: Value) -> Value {
        let r = self.request_raw(method, params);
        assert!(r.get("error").is_none(), "{method}: {r}");
        r["result"].clone()
    }

    fn request_raw(&mut self, method: &str, params: Value) -> Value {
        let id = self.next_id;
        self.next_id += 1;
        self.send(json!({"jsonrpc": "2.0", "id": id, "method": method, "params": params}));
        let until = Instant::now() + WAIT;
        loop {
            let m = self.next(until);
            if m["id"] == json!(id) && m.get("method").is_none() {
                return m;
            }
            self.seen.push(m);
        }
    }

    /// The first notification (already seen or still to come) with this method that
    /// satisfies `pred`; it is removed from the seen list.
    fn wait_for(&mut self, method: &str, pred: impl Fn(&Value) -> bool) -> Value {
        if let Some(i) = self
            .seen
            .iter()
            .position(|m| m["method"] == method && pred(&m["params"]))
        {
            return self.seen.remove(i)["params"].clone();
        }
        let until = Instant::now() + WAIT;
        loop {
            let m = self.next(until);
            if m["method"] == method && pred(&m["params"]) {
                return m["params"].clone();
            }
            self.seen.push(m);
        }
    }

    fn diagnostics(&mut self, uri: &str, version: i64) -> Vec<Value> {
        let p = self.wait_for("textDocument/publishDiagnostics", |p| {
            p["uri"] == uri && p["version"] == version
        });
        p["diagnostics"].as_array().unwrap().clone()
    }

    fn logged(&mut self, text: &str) -> Value {
        self.wait_for("window/logMessage", |p| {
            p["message"].as_str().unwrap_or("").contains(text)
        })
    }
}

/// The LSP position (UTF-16 columns) of byte `offset` of `text`.
fn position(text: &str, offset: usize) -> Value {
    let line = text[..offset].matches('\n').count();
    let start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let character = text[start..offset].encode_utf16().count();
    json!({"line": line, "character": character})
}

fn range(text: &str, start: usize, end: usize) -> Value {
    json!({"start": position(text, start), "end": position(text, end)})
}

fn at(uri: &str, text: &str, offset: usize) -> Value {
    json!({"textDocument": {"uri": uri}, "position": position(text, offset)})
}

fn f16() -> String {
    std::fs::read_to_string("examples/f16.rt").unwrap()
}

#[test]
fn a_client_edits_a_spec() {
    let mut c = Client::start();
    let init = c.request(
        "initialize",
        json!({"processId": null, "rootUri": null, "capabilities": {}}),
    );
    let caps = &init["capabilities"];
    assert_eq!(caps["positionEncoding"], "utf-16");
    assert_eq!(caps["hoverProvider"], true);
    assert_eq!(caps["documentFormattingProvider"], true);
    assert!(caps["semanticTokensProvider"]["legend"]["tokenTypes"].is_array());
    assert_eq!(init["serverInfo"]["name"], "robc");
    c.notify("initialized", json!({}));

    // An error after characters that take 2 and 4 bytes, 1 and 2 UTF-16 units.
    let good = f16();
    let model_line_end = good.find("{\n").unwrap() + 2;
    let bad_line = "    const k1 = 1 \"é𝛼\"  const k2 = k1 * zzz\n";
    let bad = format!(
        "{}{bad_line}{}",
        &good[..model_line_end],
        &good[model_line_end..]
    );
    let uri = "file:///tmp/robc-lsp-test/f16.rt";
    c.notify(
        "textDocument/didOpen",
        json!({"textDocument": {"uri": uri, "languageId": "robc", "version": 1, "text": bad}}),
    );
    let d = c.diagnostics(uri, 1);
    assert_eq!(d.len(), 1, "{d:#?}");
    let zzz = bad.find("zzz").unwrap();
    assert_eq!(d[0]["range"], range(&bad, zzz, zzz + 3));
    // The UTF-16 column differs from the byte and the char column here.
    let line_start = bad[..zzz].rfind('\n').unwrap() + 1;
    assert_eq!(d[0]["range"]["start"]["character"], zzz - line_start - 3);
    assert_eq!(d[0]["code"], "E0101");
    assert_eq!(d[0]["source"], "robc");
    let msg = d[0]["message"].as_str().unwrap();
    assert!(msg.starts_with("unknown name `zzz`"), "{msg}");
    assert!(msg.contains("\nhelp: "), "{msg}");

    // A duplicate: the first declaration is the related information.
    let dup = bad.replace("const k2 = k1 * zzz", "const rho = 2");
    c.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": uri, "version": 2}, "contentChanges": [{"text": dup}]}),
    );
    let d = c.diagnostics(uri, 2);
    assert_eq!(d.len(), 1, "{d:#?}");
    assert_eq!(d[0]["code"], "E0102");
    let first = dup.find("rho").unwrap();
    let second = dup[first + 1..].find("rho").unwrap() + first + 1;
    // (the added line comes first in the file)
    let (a, b) = (first.min(second), first.max(second));
    assert_eq!(d[0]["range"], range(&dup, b, b + 3));
    let rel = &d[0]["relatedInformation"][0];
    assert_eq!(rel["location"]["uri"], uri);
    assert_eq!(rel["location"]["range"], range(&dup, a, a + 3));

    // Fixed: an empty list, then the heavy stages for this version.
    c.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": uri, "version": 3}, "contentChanges": [{"text": good}]}),
    );
    assert_eq!(c.diagnostics(uri, 3), Vec::<Value>::new());
    let text = good.clone();

    // Hover on a use of the uncertain parameter: interval and nominal.
    let cla = text.find("CLa * aw").unwrap();
    let h = c.request("textDocument/hover", at(uri, &text, cla + 1));
    let md = h["contents"]["value"].as_str().unwrap();
    assert_eq!(h["contents"]["kind"], "markdown");
    assert!(md.contains("interval [1.5, 6] · nominal 3.5"), "{md}");
    assert!(md.contains("lift-curve slope"), "{md}");
    assert_eq!(h["range"], range(&text, cla, cla + 3));

    // Definition of that use: the declaration's name.
    let def = c.request("textDocument/definition", at(uri, &text, cla));
    let decl = text.find("CLa in").unwrap();
    assert_eq!(def["uri"], uri);
    assert_eq!(def["range"], range(&text, decl, decl + 3));
    let refs = c.request(
        "textDocument/references",
        json!({"textDocument": {"uri": uri}, "position": position(&text, decl),
               "context": {"includeDeclaration": true}}),
    );
    // Declared, used in `let L` and in `run CLa at ...`.
    assert_eq!(refs.as_array().unwrap().len(), 3, "{refs:#}");

    // The derivation and the design arrive for version 3; hovers show them.
    c.logged("designed and certified version 3");
    let der = text.find("der de").unwrap();
    let h = c.request("textDocument/hover", at(uri, &text, der));
    let md = h["contents"]["value"].as_str().unwrap();
    assert!(md.contains("de' = (-20) de\n     + (20) ue"), "{md}");
    let design = text.find("track alpha").unwrap();
    let h = c.request("textDocument/hover", at(uri, &text, design));
    let md = h["contents"]["value"].as_str().unwrap();
    assert!(md.contains("gains f = [4450, 2250, 0, -300]"), "{md}");
    assert!(md.contains("certified for every q in Q"), "{md}");

    // Completion, outline, semantic tokens.
    let items = c.request(
        "textDocument/completion",
        at(uri, &text, text.find("let aw").unwrap()),
    );
    let labels: Vec<&str> = items
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i["label"].as_str().unwrap())
        .collect();
    assert!(labels.contains(&"CLa") && labels.contains(&"sin") && labels.contains(&"der"));
    let symbols = c.request(
        "textDocument/documentSymbol",
        json!({"textDocument": {"uri": uri}}),
    );
    assert_eq!(symbols[0]["name"], "f16");
    assert_eq!(symbols[2]["name"], "paper");
    let tokens = c.request(
        "textDocument/semanticTokens/full",
        json!({"textDocument": {"uri": uri}}),
    );
    let data = tokens["data"].as_array().unwrap();
    assert_eq!(data.len() % 5, 0);
    assert!(data.len() > 5 * 200, "{} tokens", data.len() / 5);

    // Formatting: one edit that yields robc fmt's layout.
    let messy = text.replace("const rho  = 0.65381", "const   rho=0.65381");
    c.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": uri, "version": 4}, "contentChanges": [{"text": messy}]}),
    );
    let edits = c.request(
        "textDocument/formatting",
        json!({"textDocument": {"uri": uri}, "options": {"tabSize": 4, "insertSpaces": true}}),
    );
    let edits = edits.as_array().unwrap();
    assert_eq!(edits.len(), 1);
    assert_eq!(edits[0]["range"], range(&messy, 0, messy.len()));
    assert_eq!(
        edits[0]["newText"].as_str().unwrap(),
        robc::fmt::format(&messy).unwrap()
    );

    let r = c.request("shutdown", Value::Null);
    assert_eq!(r, Value::Null);
    c.notify("exit", Value::Null);
    let status = c.child.wait().unwrap();
    assert!(status.success(), "{status}");
}

#[test]
fn an_edit_cancels_the_running_design_and_requests_do_not_wait() {
    let mut c = Client::start();
    c.request(
        "initialize",
        json!({"processId": null, "rootUri": null, "capabilities": {}}),
    );
    c.notify("initialized", json!({}));
    // The limit-aware eps search of f16_auto simulates candidate designs: seconds of work.
    let slow = std::fs::read_to_string("examples/f16_auto.rt").unwrap();
    let uri = "file:///tmp/robc-lsp-test/f16_auto.rt";
    c.notify(
        "textDocument/didOpen",
        json!({"textDocument": {"uri": uri, "languageId": "robc", "version": 1, "text": slow}}),
    );
    assert_eq!(c.diagnostics(uri, 1), Vec::<Value>::new());
    let edited = slow.replace("rate 60 deg/s", "rate 50 deg/s");
    c.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": uri, "version": 2}, "contentChanges": [{"text": edited}]}),
    );
    // While version 2 is being designed, requests are answered at once.
    let t = Instant::now();
    let h = c.request(
        "textDocument/hover",
        at(uri, &edited, edited.find("track alpha").unwrap()),
    );
    assert!(
        h["contents"]["value"]
            .as_str()
            .unwrap()
            .contains("designing the controller")
    );
    assert!(t.elapsed() < Duration::from_secs(5), "{:?}", t.elapsed());
    c.logged("cancelled the design of version 1");
    // Version 1 is never reported designed.
    assert!(!c.seen.iter().any(|m| {
        m["params"]["message"]
            .as_str()
            .is_some_and(|s| s.contains("designed and certified version 1"))
    }));
    c.request("shutdown", Value::Null);
    c.notify("exit", Value::Null);
    assert!(c.child.wait().unwrap().success());
}
