//! Small Rust-source building blocks for the generator: consumes names and numbers, produces
//! identifiers that compile without warnings, round-trip exact `f64` literals, and array and
//! doc-comment text laid out the way rustfmt (default configuration) lays it out.

use std::collections::BTreeSet;

/// The widest line rustfmt allows (its default `max_width`).
pub const MAX_WIDTH: usize = 100;
/// rustfmt's default `array_width` (60% of `max_width`).
const ARRAY_WIDTH: usize = 60;
/// rustfmt's default `short_array_element_width_threshold`.
const SHORT_ELEMENT: usize = 10;

/// Rust's strict and reserved keywords (2024 edition), which cannot be identifiers.
const KEYWORDS: &[&str] = &[
    "abstract", "as", "async", "await", "become", "box", "break", "const", "continue", "crate",
    "do", "dyn", "else", "enum", "extern", "false", "final", "fn", "for", "gen", "if", "impl",
    "in", "let", "loop", "macro", "match", "mod", "move", "mut", "override", "priv", "pub", "ref",
    "return", "self", "static", "struct", "super", "trait", "true", "try", "type", "typeof",
    "unsafe", "unsized", "use", "virtual", "where", "while", "yield",
];

/// A round-trip exact `f64` literal: the shortest decimal that parses back to the same bits
/// (Rust's `Debug` form, which always has a `.` or an exponent, so it is a float literal).
/// Non-finite values become the `f64` associated constants.
pub fn f64_lit(v: f64) -> String {
    if v.is_nan() {
        "f64::NAN".to_string()
    } else if v == f64::INFINITY {
        "f64::INFINITY".to_string()
    } else if v == f64::NEG_INFINITY {
        "f64::NEG_INFINITY".to_string()
    } else {
        format!("{v:?}")
    }
}

/// A Rust string literal for `s` (escaped with `Debug`, which Rust source accepts).
pub fn str_lit(s: &str) -> String {
    format!("{s:?}")
}

/// Keeps ASCII letters, digits and `_`; anything else becomes `_`; a leading digit gets a
/// `_` in front; a name of underscores only (`_` is not an identifier Rust can read from)
/// gets a `v` after them.
fn sanitize(name: &str) -> String {
    let mut out: String = name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    if out.is_empty() || out.starts_with(|c: char| c.is_ascii_digit()) {
        out.insert(0, '_');
    }
    if out.chars().all(|c| c == '_') {
        out.push('v');
    }
    // Runs of `_` after the first letter become one: `a__b` is not snake case to rustc.
    let lead = out.len() - out.trim_start_matches('_').len();
    let mut body = String::new();
    for c in out[lead..].chars() {
        if !(c == '_' && body.ends_with('_')) {
            body.push(c);
        }
    }
    format!("{}{body}", &out[..lead])
}

/// The stem of the file generated for a model (`<stem>.rs`): the model's name, unless it is
/// the simulator core's own file, which every simulator module includes.
pub fn module_file_stem(model: &str, reserved_files: &[&str]) -> String {
    let mut stem = model.to_string();
    while reserved_files.contains(&format!("{stem}.rs").as_str()) {
        stem.push_str("_model");
    }
    stem
}

/// Hands out identifiers that are unique within one scope, are not keywords and are not in
/// a reserved set (the function's own parameters).
#[derive(Debug, Default)]
pub struct Scope {
    taken: BTreeSet<String>,
}

impl Scope {
    /// A scope in which the `reserved` names are already taken.
    pub fn new(reserved: &[&str]) -> Scope {
        Scope {
            taken: reserved.iter().map(|s| s.to_string()).collect(),
        }
    }

    fn claim(&mut self, base: String) -> String {
        let base = if KEYWORDS.contains(&base.as_str()) {
            format!("{base}_")
        } else {
            base
        };
        let mut name = base.clone();
        let mut k = 2;
        // `self_` and 2 give `self_2`, not `self__2` (not snake case).
        let stem = match base.trim_end_matches('_') {
            "" => base.as_str(),
            s => s,
        };
        while self.taken.contains(&name) {
            name = format!("{stem}_{k}");
            k += 1;
        }
        self.taken.insert(name.clone());
        name
    }

    /// A snake_case local (lower-cased), e.g. `Vt` -> `vt`.
    pub fn local(&mut self, name: &str) -> String {
        self.claim(sanitize(name).to_ascii_lowercase())
    }

    /// An UPPER_CASE constant, e.g. `cbar` -> `CBAR`.
    pub fn constant(&mut self, name: &str) -> String {
        self.claim(sanitize(name).to_ascii_uppercase())
    }
}

/// `items` as an array expression starting at column `start` (the column of `[`), followed
/// by `tail` (e.g. `;`), indented by `indent` spaces, laid out like rustfmt: on one line
/// when it fits in `array_width`, else mixed (several short items per line) when every item
/// is short, else one item per line.
pub fn array(items: &[String], start: usize, indent: usize, tail: &str) -> String {
    let one_line = format!("[{}]", items.join(", "));
    let inner: usize =
        items.iter().map(|s| s.len()).sum::<usize>() + 2 * items.len().saturating_sub(1);
    if items.is_empty()
        || (inner <= ARRAY_WIDTH && start + one_line.len() + tail.len() <= MAX_WIDTH)
    {
        return format!("{one_line}{tail}");
    }
    let pad = " ".repeat(indent + 4);
    let mut out = String::from("[\n");
    if items.iter().all(|s| s.len() <= SHORT_ELEMENT) {
        let mut line = String::new();
        for item in items {
            let piece = format!("{item},");
            if !line.is_empty() && pad.len() + line.len() + 1 + piece.len() > MAX_WIDTH {
                out.push_str(&format!("{pad}{line}\n"));
                line.clear();
            }
            if !line.is_empty() {
                line.push(' ');
            }
            line.push_str(&piece);
        }
        out.push_str(&format!("{pad}{line}\n"));
    } else {
        for item in items {
            out.push_str(&format!("{pad}{item},\n"));
        }
    }
    out.push_str(&" ".repeat(indent));
    out.push(']');
    out.push_str(tail);
    out
}

/// A struct (or enum variant) literal laid out like rustfmt over several lines: `name {`,
/// one `field: value,` line per field at `pad` plus four spaces (an empty value writes the
/// shorthand `field,`), then `}` at `pad`. A value may span lines; it carries its own
/// indentation after the first.
pub fn struct_lit(name: &str, fields: &[(&str, String)], pad: &str) -> String {
    let mut s = format!("{name} {{\n");
    for (field, value) in fields {
        if value.is_empty() {
            s.push_str(&format!("{pad}    {field},\n"));
        } else {
            s.push_str(&format!("{pad}    {field}: {value},\n"));
        }
    }
    s.push_str(pad);
    s.push('}');
    s
}

/// Word-wraps `text` into `///` (or `//!`, `//`) comment lines of at most [`MAX_WIDTH`]
/// columns at indentation `indent`. Empty lines in `text` are kept as paragraph breaks.
pub fn comment(prefix: &str, text: &str, indent: usize) -> String {
    let pad = " ".repeat(indent);
    let width = MAX_WIDTH.saturating_sub(indent + prefix.len() + 1).max(20);
    let mut out = String::new();
    for para in text.split('\n') {
        if para.trim().is_empty() {
            out.push_str(&format!("{pad}{prefix}\n"));
            continue;
        }
        let mut line = String::new();
        for word in para.split_whitespace() {
            if !line.is_empty() && line.len() + 1 + word.len() > width {
                out.push_str(&format!("{pad}{prefix} {line}\n"));
                line.clear();
            }
            if !line.is_empty() {
                line.push(' ');
            }
            line.push_str(word);
        }
        out.push_str(&format!("{pad}{prefix} {line}\n"));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn literals_round_trip() {
        for v in [
            0.65381,
            284.4,
            20.0,
            1e-5,
            -300.0,
            1.0 / 3.0,
            6.02e23,
            5e-324,
        ] {
            let s = f64_lit(v);
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{s}");
            assert!(
                s.contains('.') || s.contains('e'),
                "{s} is not a float literal"
            );
        }
        assert_eq!(f64_lit(f64::NAN), "f64::NAN");
    }

    #[test]
    fn names_are_unique_and_not_keywords() {
        let mut s = Scope::new(&["x"]);
        assert_eq!(s.local("x"), "x_2");
        assert_eq!(s.local("Vt"), "vt");
        assert_eq!(s.local("vt"), "vt_2");
        assert_eq!(s.local("type"), "type_");
        assert_eq!(s.local("2b"), "_2b");
        let mut c = Scope::default();
        assert_eq!(c.constant("m"), "M");
        assert_eq!(c.constant("M"), "M_2");
        // Issue 14 item 8: `_` is not an identifier, `self`/`Self` are keywords that clash
        // once lower-cased, double underscores are not snake case.
        assert_eq!(s.local("_"), "_v");
        assert_eq!(s.local("__"), "__v");
        assert_eq!(s.local("self"), "self_");
        assert_eq!(s.local("Self"), "self_2");
        assert_eq!(s.local("a__b"), "a_b");
        assert_eq!(s.local("a_b"), "a_b_2");
        assert_eq!(s.local("__c__"), "__c_");
    }
}
