//! The TextMate grammar of `.rt` (editors/vscode/syntaxes/robc.tmLanguage.json) is generated
//! from the sources of the language: the keywords and scenario units of grammar/robc.pest,
//! robc's functions (`ir::Func::ALL`) and the editor's table of signals and value words
//! (`robc::ide`). This test regenerates it and fails when the committed file differs, so the
//! grammar cannot drift from the parser; `ROBC_UPDATE_GRAMMAR=1 cargo test --test
//! editor_grammar` rewrites the file. VS Code uses it, and so does the playground's editor
//! (wasm/www/lang.js reads the same file), so the two highlight alike; editors/test.sh
//! tokenises every example with a real TextMate engine against a reviewed snapshot.

use serde_json::{Value, json};

const PATH: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/editors/vscode/syntaxes/robc.tmLanguage.json"
);

/// The quoted words of the pest rules whose names satisfy `rule`.
fn words_of(pest: &str, rule: impl Fn(&str) -> bool) -> Vec<String> {
    let mut out = Vec::new();
    for line in pest.lines() {
        let Some((name, body)) = line.split_once('=') else {
            continue;
        };
        if rule(name.trim()) {
            out.extend(body.split('"').skip(1).step_by(2).map(str::to_string));
        }
    }
    out
}

/// `\b` for ASCII names, written with lookarounds so that Oniguruma (VS Code) and
/// JavaScript (the playground) read it alike.
const B: &str = "(?<![A-Za-z0-9_])";
const E: &str = "(?![A-Za-z0-9_])";
const NAME: &str = "[A-Za-z_][A-Za-z0-9_]*";

fn alternatives(words: &[String]) -> String {
    // Longest first, so that `deg/s` wins over `deg`.
    let mut w: Vec<String> = words.iter().map(|w| w.replace('/', "\\/")).collect();
    w.sort_by(|a, b| b.len().cmp(&a.len()).then(a.cmp(b)));
    w.dedup();
    w.join("|")
}

fn generate() -> String {
    let pest =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/grammar/robc.pest")).unwrap();
    let mut keywords = words_of(&pest, |n| n.starts_with("kw_"));
    keywords.extend(words_of(&pest, |n| n == "deg"));
    let units = words_of(&pest, |n| n == "qty_unit");
    let functions: Vec<String> = robc::ir::Func::ALL
        .iter()
        .map(|f| f.name().to_string())
        .collect();
    let signals: Vec<String> = robc::ide::SIGNALS
        .iter()
        .map(|s| s.name.to_string())
        .collect();
    let values: Vec<String> = robc::ide::VALUE_WORDS
        .iter()
        .filter(|w| !keywords.iter().any(|k| k == *w))
        .map(|w| w.to_string())
        .collect();
    let declares: Vec<String> = [
        "const",
        "uncertain",
        "state",
        "input",
        "disturbance",
        "let",
        "output",
    ]
    .iter()
    .map(|w| w.to_string())
    .collect();
    assert!(declares.iter().all(|d| keywords.contains(d)));
    let kw = alternatives(&keywords);
    let patterns = vec![
        json!({"name": "comment.line.double-slash.rt", "match": "//.*$"}),
        json!({"name": "string.quoted.double.rt", "match": "\"[^\"\\n]*(\"|$)"}),
        // A unit in brackets after a declaration: not after `[`, `=`, `,` or `(` (a matrix or
        // an interval), starting with a letter, without commas.
        json!({
            "name": "entity.name.type.unit.rt",
            "match": "(?<![\\[=,(])(?<![\\[=,(] )\\[[A-Za-z_][^\\[\\],\"\\n]*\\]"
        }),
        json!({
            "match": format!(
                "(?<![A-Za-z0-9_.])((?:[0-9]+(?:\\.[0-9]*)?|\\.[0-9]+)(?:[eE][+-]?[0-9]+)?)(?:\\s*({}){E})?",
                alternatives(&units)
            ),
            "captures": {
                "1": {"name": "constant.numeric.rt"},
                "2": {"name": "keyword.other.unit.rt"}
            }
        }),
        json!({
            "match": format!("{B}(model|scenario)\\s+({NAME})"),
            "captures": {
                "1": {"name": "keyword.other.rt"},
                "2": {"name": "entity.name.namespace.rt"}
            }
        }),
        json!({
            "match": format!("{B}({})\\s+({NAME})", alternatives(&declares)),
            "captures": {
                "1": {"name": "keyword.other.rt"},
                "2": {"name": "entity.name.variable.rt"}
            }
        }),
        json!({
            "name": "support.function.math.rt",
            "match": format!("{B}({}){E}(?=\\s*\\()", alternatives(&functions))
        }),
        json!({
            "name": "support.function.signal.rt",
            "match": format!("{B}({}){E}(?=\\s*\\()", alternatives(&signals))
        }),
        json!({
            "name": "variable.other.matrix.rt",
            "match": format!("{B}(A|b|c|T){E}(?=\\s*=)")
        }),
        json!({"name": "keyword.other.rt", "match": format!("{B}({kw}){E}")}),
        json!({"name": "constant.language.rt", "match": format!("{B}({}){E}", alternatives(&values))}),
        json!({"name": "keyword.operator.rt", "match": "[-+*/^=]"}),
        json!({"name": "punctuation.separator.rt", "match": ","}),
        json!({"name": "punctuation.bracket.rt", "match": "[\\[\\](){}]"}),
        json!({"name": "variable.other.rt", "match": NAME}),
    ];
    let grammar = json!({
        "$comment": "Generated by tests/editor_grammar.rs from grammar/robc.pest and robc's tables; do not edit.",
        "name": "robc",
        "scopeName": "source.rt",
        "fileTypes": ["rt"],
        "patterns": patterns,
    });
    let mut text = serde_json::to_string_pretty(&grammar).unwrap();
    text.push('\n');
    text
}

#[test]
fn the_textmate_grammar_is_generated_from_the_language() {
    let want = generate();
    if std::env::var_os("ROBC_UPDATE_GRAMMAR").is_some() {
        std::fs::write(PATH, &want).unwrap();
    }
    let have = std::fs::read_to_string(PATH).unwrap_or_default();
    assert!(
        have == want,
        "{PATH} is out of date: run `ROBC_UPDATE_GRAMMAR=1 cargo test --test editor_grammar`"
    );
    // Every rule is a single-line `match` (what the playground's reader handles).
    let v: Value = serde_json::from_str(&have).unwrap();
    for p in v["patterns"].as_array().unwrap() {
        assert!(p["match"].is_string() && p.get("begin").is_none(), "{p}");
    }
}
