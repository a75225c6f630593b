//! Assembles the stages' outputs of a [`Compilation`] into the human report (`--emit
//! report`) and the machine JSON document (`--emit json`). Each stage provides its own
//! section; this module only orders them.

use crate::Compilation;
use serde_json::Value;

/// The JSON document of `robc compile --emit json`: one object whose fields are those of
/// every stage (derivation: "model", "n", "r", "states", "uncertain", "open_loop",
/// "a_star_star", ...), plus "robc" (the version).
pub fn json(c: &Compilation) -> Value {
    let mut doc = serde_json::Map::new();
    doc.insert("robc".into(), Value::String(crate::VERSION.into()));
    merge(&mut doc, crate::derive::to_json(&c.derivation));
    Value::Object(doc)
}

/// The human report: a title line, then each stage's section.
pub fn text(c: &Compilation) -> String {
    let m = &c.spec.model;
    let mut s = format!(
        "robc {} report for model `{}`{}\n\n",
        crate::VERSION,
        m.name,
        m.title
            .as_deref()
            .map(|t| format!(" ({t})"))
            .unwrap_or_default()
    );
    s.push_str(&crate::derive::report(&c.derivation));
    s
}

fn merge(doc: &mut serde_json::Map<String, Value>, part: Value) {
    if let Value::Object(fields) = part {
        doc.extend(fields);
    }
}
