//! Small Rust-source building blocks for the generator: consumes names and numbers, produces
//! identifiers that compile without warnings, round-trip exact `f64` literals, and array and
//! doc-comment text laid out the way rustfmt (default configuration) lays it out; and the
//! `Writer` every emitter writes its item through, which owns the indentation.

use std::collections::BTreeSet;

/// The widest line rustfmt allows (its default `max_width`).
pub const MAX_WIDTH: usize = 100;
/// One level of indentation (rustfmt's default `tab_spaces`).
pub(crate) const INDENT: usize = 4;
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
/// by `tail` (e.g. `;`), on a line indented by `indent` spaces, laid out like rustfmt: on
/// one line when it fits in `array_width`, else mixed (several short items per line) when
/// every item is short, else one item per line. The columns are absolute (they decide the
/// layout), the text is relative: the lines after the first are indented from the first
/// line's indentation (items by four columns, `]` by none), which the writer adds.
pub fn array(items: &[String], start: usize, indent: usize, tail: &str) -> String {
    let one_line = format!("[{}]", items.join(", "));
    let inner: usize =
        items.iter().map(|s| s.len()).sum::<usize>() + 2 * items.len().saturating_sub(1);
    if items.is_empty()
        || (inner <= ARRAY_WIDTH && start + one_line.len() + tail.len() <= MAX_WIDTH)
    {
        return format!("{one_line}{tail}");
    }
    let pad = " ".repeat(INDENT);
    let mut out = String::from("[\n");
    if items.iter().all(|s| s.len() <= SHORT_ELEMENT) {
        let mut line = String::new();
        for item in items {
            let piece = format!("{item},");
            if !line.is_empty() && indent + INDENT + line.len() + 1 + piece.len() > MAX_WIDTH {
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
    out.push(']');
    out.push_str(tail);
    out
}

/// A struct (or enum variant) literal laid out like rustfmt over several lines: `name {`,
/// one `field: value,` line per field (an empty value writes the shorthand `field,`), then
/// `}`. Relative like [`array()`]: the fields are indented by four columns from the line the
/// literal starts on, and a value spanning lines (relative to its own first line) moves
/// with its field.
pub fn struct_lit(name: &str, fields: &[(&str, String)]) -> String {
    let pad = " ".repeat(INDENT);
    let mut s = format!("{name} {{\n");
    for (field, value) in fields {
        if value.is_empty() {
            s.push_str(&format!("{pad}{field},\n"));
        } else {
            let value = indent_rest(value, &pad);
            s.push_str(&format!("{pad}{field}: {value},\n"));
        }
    }
    s.push('}');
    s
}

/// `name(args)` on one line if it fits rustfmt's call width on a line indented by
/// `indent`, else one argument per line (indented from that line, like [`struct_lit`]).
pub(crate) fn call(name: &str, args: &[String], indent: usize) -> String {
    let one = format!("{name}({})", args.join(", "));
    if args.join(", ").len() <= 60 && indent + 12 + one.len() <= MAX_WIDTH {
        return one;
    }
    let pad = " ".repeat(INDENT);
    let mut s = format!("{name}(\n");
    for a in args {
        s.push_str(&format!("{pad}{a},\n"));
    }
    s.push(')');
    s
}

/// The value of field `field` of a struct literal on a line at indentation `indent`: the
/// array of `items` after `prefix` (e.g. `vec!`), laid out by [`array()`] from the column it
/// starts at (followed by the field's comma, which [`struct_lit`] writes).
pub(crate) fn field_array(indent: usize, field: &str, prefix: &str, items: &[String]) -> String {
    let field_indent = indent + INDENT;
    let start = field_indent + format!("{field}: {prefix}").len();
    let laid = array(items, start, field_indent, ",");
    format!("{prefix}{}", laid.strip_suffix(',').unwrap_or(&laid))
}

/// `text` with `pad` in front of every line after the first that is not empty.
fn indent_rest(text: &str, pad: &str) -> String {
    let mut lines = text.split('\n');
    let mut out = lines.next().unwrap_or_default().to_string();
    for line in lines {
        out.push('\n');
        if !line.is_empty() {
            out.push_str(pad);
        }
        out.push_str(line);
    }
    out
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

/// The generated source under construction. Every emitter writes its item through one
/// writer, which owns the indentation: an emitter writes lines, blocks and documented items
/// and never spells a column; what lays itself out by column (arrays) asks the writer where
/// it starts.
#[derive(Debug, Default)]
pub(crate) struct Writer {
    out: String,
    indent: usize,
}

impl Writer {
    /// An empty writer at column 0.
    pub(crate) fn new() -> Writer {
        Writer::default()
    }

    /// The current indentation, in columns.
    pub(crate) fn indent(&self) -> usize {
        self.indent
    }

    /// The column after `prefix` written at the start of a line here.
    pub(crate) fn column_after(&self, prefix: &str) -> usize {
        self.indent + prefix.len()
    }

    /// An empty writer for the body of a block opened here (one level deeper). Lets an
    /// emitter see a body before it writes the line above it (a signature names only the
    /// arguments its body reads); [`Writer::function`] puts the body in place.
    pub(crate) fn nested(&self) -> Writer {
        Writer {
            out: String::new(),
            indent: self.indent + INDENT,
        }
    }

    /// What has been written so far.
    pub(crate) fn text(&self) -> &str {
        &self.out
    }

    /// Writes `text` at the current indentation and ends the line. A text of several lines
    /// (a value laid out over lines, its later lines indented from its first) gets the
    /// indentation on every line; an empty line stays empty.
    pub(crate) fn line(&mut self, text: &str) {
        for line in text.split('\n') {
            if !line.is_empty() {
                self.out.extend(std::iter::repeat_n(' ', self.indent));
                self.out.push_str(line);
            }
            self.out.push('\n');
        }
    }

    /// An empty line.
    pub(crate) fn blank(&mut self) {
        self.out.push('\n');
    }

    /// A fixed block of lines (`text` ends with a newline), each at the current indentation
    /// plus its own.
    pub(crate) fn verbatim(&mut self, text: &str) {
        self.line(text.strip_suffix('\n').unwrap_or(text));
    }

    /// `text` as word-wrapped comment lines starting with `prefix` (`///`, `//!` or `//`).
    pub(crate) fn doc(&mut self, prefix: &str, text: &str) {
        self.out.push_str(&comment(prefix, text, self.indent));
    }

    /// A `fn` with signature `sig` (see [`Writer::signature`]) and the body written into
    /// `body`, a writer from [`Writer::nested`].
    pub(crate) fn function(&mut self, sig: &str, body: Writer) {
        self.open_fn(sig);
        self.out.push_str(&body.out);
        self.close("");
    }

    /// `head {`, then one level deeper.
    pub(crate) fn open(&mut self, head: &str) {
        self.line(&format!("{head} {{"));
        self.indent += INDENT;
    }

    /// One level back, then `}` and `tail`.
    pub(crate) fn close(&mut self, tail: &str) {
        self.indent = self.indent.saturating_sub(INDENT);
        self.line(&format!("}}{tail}"));
    }

    /// A `fn` signature `sig` (up to and with its `{` or `{}`), broken one parameter per
    /// line when it is too long (rustfmt's layout).
    pub(crate) fn signature(&mut self, sig: &str) {
        if self.indent + sig.len() <= MAX_WIDTH {
            return self.line(sig);
        }
        let (head, rest) = sig.split_once('(').unwrap_or((sig, ""));
        let (params, tail) = rest.rsplit_once(')').unwrap_or((rest, ""));
        self.line(&format!("{head}("));
        self.indent += INDENT;
        for p in params.split(", ") {
            self.line(&format!("{p},"));
        }
        self.indent = self.indent.saturating_sub(INDENT);
        self.line(&format!("){tail}"));
    }

    /// The signature `sig` of a `fn` whose body follows (see [`Writer::signature`]), then
    /// one level deeper.
    pub(crate) fn open_fn(&mut self, sig: &str) {
        self.signature(&format!("{sig} {{"));
        self.indent += INDENT;
    }

    /// `pub const NAME: TYPE = VALUE;` with its docs.
    pub(crate) fn constant(&mut self, doc: &str, name: &str, ty: &str, value: &str) {
        self.doc("///", doc);
        self.line(&format!("pub const {name}: {ty} = {value};"));
    }

    /// `pub const NAME: [ELEM; LEN] = [...];` with its docs, the array laid out by [`array()`].
    pub(crate) fn array_const(&mut self, doc: &str, name: &str, elem: &str, items: &[String]) {
        self.doc("///", doc);
        let head = format!("pub const {name}: [{elem}; {}] = ", items.len());
        self.array_line(&head, items, ";");
    }

    /// `head` followed by the array of `items` and `tail` (e.g. `let runs = vec!` ... `;`),
    /// laid out by [`array()`] from where it starts.
    pub(crate) fn array_line(&mut self, head: &str, items: &[String], tail: &str) {
        let laid = array(items, self.column_after(head), self.indent, tail);
        self.line(&format!("{head}{laid}"));
    }

    /// The source written.
    pub(crate) fn finish(self) -> String {
        self.out
    }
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

    #[test]
    fn writer_owns_the_indentation() {
        let mut w = Writer::new();
        w.open("mod m");
        w.doc("///", "Docs.");
        let mut body = w.nested();
        body.line(&struct_lit(
            "S",
            &[("a", "1".to_string()), ("b", String::new())],
        ));
        w.function("fn f() -> S", body);
        w.blank();
        let items: Vec<String> = (0..30).map(|i| format!("item_{i}")).collect();
        w.array_line("let v = vec!", &items[..2], ";");
        w.verbatim("\nfn g() {\n    h();\n}\n");
        w.close("");
        let want = "mod m {\n    /// Docs.\n    fn f() -> S {\n        S {\n            a: 1,\n            b,\n        }\n    }\n\n    let v = vec![item_0, item_1];\n\n    fn g() {\n        h();\n    }\n}\n";
        assert_eq!(w.finish(), want);
        // A signature too wide for its line is broken one parameter per line.
        let mut w = Writer::new();
        w.open("impl T");
        let params: Vec<String> = (0..8).map(|i| format!("argument_{i}: f64")).collect();
        w.signature(&format!("fn f({}) {{}}", params.join(", ")));
        let text = w.finish();
        assert!(
            text.starts_with("impl T {\n    fn f(\n        argument_0: f64,\n"),
            "{text}"
        );
        assert!(
            text.ends_with("        argument_7: f64,\n    ) {}\n"),
            "{text}"
        );
    }
}
