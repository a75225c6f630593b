//! Syntax: source text -> [`ast::File`] (owned, with byte spans). Runs the input limits
//! first (`input_limits::precheck`), then the pest grammar `grammar/robc.pest`, then lowers the
//! pairs at once (`lower`). Parsing stops at the first syntax error.
#![warn(missing_docs)]

pub mod ast;
pub mod input_limits;
mod lower;
pub(crate) mod tokens;

use crate::diag::{Diagnostic, Span};
use crate::numeric::sort::CompactSort;
use pest::Parser;

/// The parser pest derives from `grammar/robc.pest`. Its generated `Rule` (one variant per
/// grammar rule, named as in the grammar) carries no docs of its own, so the module that
/// holds it is exempt from `missing_docs`.
#[allow(missing_docs)]
mod parser {
    #[derive(pest_derive::Parser)]
    #[grammar = "../grammar/robc.pest"]
    pub(super) struct RobcParser;
}
use parser::RobcParser;
pub use parser::Rule;

/// The span of a pair without the whitespace and comments the parser skipped at its end
/// (pest includes them when a rule ends in an optional part that was absent).
pub(crate) fn span_of(p: &pest::iterators::Pair<Rule>) -> Span {
    let s = p.as_span();
    Span::new(s.start(), s.start() + trimmed_len(s.as_str()))
}

/// Length of `text` without trailing whitespace and trailing `//` comments.
fn trimmed_len(text: &str) -> usize {
    let mut t = text.trim_end();
    loop {
        let line_start = t.rfind('\n').map_or(0, |i| i + 1);
        let line = &t[line_start..];
        // A `//` outside a string starts a comment (strings do not span lines).
        let mut in_string = false;
        let mut cut = None;
        let b = line.as_bytes();
        for i in 0..b.len() {
            match b[i] {
                b'"' => in_string = !in_string,
                b'/' if !in_string && b.get(i + 1) == Some(&b'/') => {
                    cut = Some(i);
                    break;
                }
                _ => {}
            }
        }
        match cut {
            Some(i) => t = t[..line_start + i].trim_end(),
            None => return t.len(),
        }
    }
}

/// Parses a whole `.rt` source into its syntax tree, or returns the first error
/// (a limit E0002..E0008 or the syntax error E0001).
pub fn parse(source: &str) -> Result<ast::File, Diagnostic> {
    input_limits::precheck(source)?;
    let mut pairs = RobcParser::parse(Rule::file, source).map_err(|e| syntax_error(source, e))?;
    // `file` always yields exactly one pair when parsing succeeds.
    let file = pairs.next().expect("pest returns the file pair on success");
    lower::file(file)
}

/// A readable name for a grammar rule in "expected ..." messages.
fn describe(rule: Rule) -> Option<&'static str> {
    use Rule::*;
    Some(match rule {
        EOI => "end of file",
        ident => "a name",
        number => "a number",
        string => "a string",
        unit => "a unit in brackets",
        expr => "an expression",
        matrix => "a bracketed list `[...]`",
        qty => "a number",
        qty_unit => "a unit (s, ms, Hz, deg, rad, deg/s, rad/s)",
        add | sub | mul | div | pow => "an operator",
        neg => "`-`",
        deg => "`deg`",
        kw_model => "`model`",
        kw_const => "`const`",
        kw_uncertain => "`uncertain`",
        kw_in => "`in`",
        kw_nominal => "`nominal`",
        kw_state => "`state`",
        kw_input => "`input`",
        kw_disturbance => "`disturbance`",
        kw_output => "`output`",
        kw_let => "`let`",
        kw_der => "`der`",
        kw_operating => "`operating point`",
        kw_point => "`point`",
        kw_design => "`design`",
        kw_track => "`track`",
        kw_order => "`order`",
        kw_epsilon => "`epsilon`",
        kw_fraction => "`fraction`",
        kw_optimise => "`optimise`",
        kw_core => "`core degree`",
        kw_degree => "`degree`",
        kw_gain => "`gain bound`",
        kw_bound => "`bound`",
        kw_scenario => "`scenario`",
        kw_duration => "`duration`",
        kw_step => "`step`",
        kw_reference => "`reference`",
        kw_fault => "`fault`",
        kw_efficiency => "`efficiency`",
        kw_during => "`during`",
        kw_limit => "`limit`",
        kw_rate => "`rate`",
        kw_run => "`run`",
        kw_at => "`at`",
        kw_grid => "`grid`",
        kw_integrator => "`integrator`",
        const_decl => "`const`",
        uncertain_decl => "`uncertain`",
        state_decl => "`state`",
        input_decl => "`input`",
        disturbance_decl | disturbance_signal => "`disturbance`",
        output_decl => "`output`",
        let_decl => "`let`",
        der_decl => "`der`",
        operating_point => "`operating point`",
        matrix_assign => "a matrix assignment `NAME = [...]`",
        model => "`model`",
        design => "`design`",
        scenario => "`scenario`",
        track => "`track`",
        epsilon => "`epsilon`",
        core_degree => "`core degree`",
        gain_bound => "`gain bound`",
        duration => "`duration`",
        sample_step => "`step`",
        reference => "`reference`",
        fault => "`fault`",
        limit => "`limit`",
        run => "`run`",
        integrator => "`integrator`",
        call => "a function call",
        signal => "a signal such as `step(1)`",
        arg | arg_name => "an argument",
        point => "a point `(t, v)`",
        binding => "`NAME = value`",
        _ => return None,
    })
}

fn syntax_error(source: &str, e: pest::error::Error<Rule>) -> Diagnostic {
    use pest::error::{ErrorVariant, InputLocation};
    let (start, end) = match e.location {
        InputLocation::Pos(p) => (p, p),
        InputLocation::Span((a, b)) => (a, b),
    };
    // Mark one character (or the end of the file).
    let end = if end > start {
        end
    } else {
        source[start..]
            .chars()
            .next()
            .map_or(start, |c| start + c.len_utf8())
    };
    let found = match source[start..].chars().next() {
        None => "the end of the file".to_string(),
        Some(_) => {
            let word: String = source[start..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .take(20)
                .collect();
            if word.is_empty() {
                format!("`{}`", &source[start..end])
            } else {
                format!("`{word}`")
            }
        }
    };
    let expected = match &e.variant {
        ErrorVariant::ParsingError { positives, .. } => {
            let mut names: Vec<&str> = positives.iter().filter_map(|r| describe(*r)).collect();
            names.compact_sort();
            names.dedup();
            names
        }
        ErrorVariant::CustomError { .. } => Vec::new(),
    };
    let message = if expected.is_empty() {
        format!("unexpected {found}")
    } else {
        format!("expected {}, found {found}", join_or(&expected))
    };
    Diagnostic::error("E0001", message)
        .with_primary(Span::new(start, end), "unexpected here")
        .with_help("see docs/language.md for the form of each statement")
}

fn join_or(items: &[&str]) -> String {
    match items {
        [] => String::new(),
        [a] => a.to_string(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    }
}

#[cfg(test)]
mod tests {
    use super::ast::{ExprKind, Item, ModelItem};
    use super::*;

    /// Parses `const k = EXPR` and prints the expression tree in prefix form.
    fn tree(expr: &str) -> String {
        let src = format!("model m {{ const k = {expr} }}");
        let file = parse(&src).unwrap_or_else(|d| panic!("{expr}: {d:?}"));
        let Item::Model(m) = &file.items[0] else {
            panic!()
        };
        let ModelItem::Const { expr, .. } = &m.items[0] else {
            panic!()
        };
        fn show(e: &ast::Expr) -> String {
            match &e.kind {
                ExprKind::Num(v) => v.to_string(),
                ExprKind::Name(n) => n.clone(),
                ExprKind::Neg(a) => format!("(neg {})", show(a)),
                ExprKind::Deg(a) => format!("(deg {})", show(a)),
                ExprKind::Binary(op, a, b) => format!("({op:?} {} {})", show(a), show(b)),
                ExprKind::Call(f, args) => {
                    let args: Vec<String> = args.iter().map(show).collect();
                    format!("({} {})", f.name, args.join(" "))
                }
            }
        }
        show(expr)
    }

    #[test]
    fn precedence_and_associativity() {
        assert_eq!(tree("a - b - c"), "(Sub (Sub a b) c)");
        assert_eq!(tree("a + b * c"), "(Add a (Mul b c))");
        assert_eq!(tree("a / b * c"), "(Mul (Div a b) c)");
        assert_eq!(tree("2 ^ 3 ^ 2"), "(Pow 2 (Pow 3 2))");
        assert_eq!(tree("-x ^ 2"), "(neg (Pow x 2))");
        assert_eq!(tree("x ^ -1"), "(Pow x (neg 1))");
        assert_eq!(tree("-a * b"), "(Mul (neg a) b)");
        assert_eq!(tree("25 deg"), "(deg 25)");
        assert_eq!(tree("-25 deg"), "(neg (deg 25))");
        assert_eq!(tree("(a + b) * c"), "(Mul (Add a b) c)");
        assert_eq!(tree("atan2(y, x) + sqrt(2)"), "(Add (atan2 y x) (sqrt 2))");
    }

    #[test]
    fn decimals_are_exact() {
        assert_eq!(tree("0.65381"), "65381/100000");
        assert_eq!(tree("1.5e-3"), "3/2000");
        assert_eq!(tree("2E2"), "200");
        assert_eq!(tree(".5"), "1/2");
        assert_eq!(tree("3."), "3");
    }

    #[test]
    fn keywords_end_at_word_boundaries() {
        // `constant` is not `const ant`, and a state may be called `step`.
        assert!(parse("model m { constant = [1] }").is_ok());
        let f = parse("model m { state step  state rate }").unwrap();
        let Item::Model(m) = &f.items[0] else {
            panic!()
        };
        assert_eq!(m.items.len(), 2);
    }

    #[test]
    fn spans_exclude_trailing_whitespace_and_comments() {
        let src = "model m {\n  state x   // the state\n  input u\n}";
        let f = parse(src).unwrap();
        let Item::Model(m) = &f.items[0] else {
            panic!()
        };
        let ModelItem::Signal { span, .. } = &m.items[0] else {
            panic!()
        };
        assert_eq!(&src[span.range()], "state x");
    }

    #[test]
    fn syntax_error_says_what_was_expected() {
        let d = parse("model m { state }").unwrap_err();
        assert_eq!(d.code, "E0001");
        assert!(d.message.contains("a name"), "{}", d.message);
        assert_eq!(d.primary_span(), Some(Span::new(16, 17)));
    }

    /// Issue 14 item 11: every number that is not an expression (eps, durations, limits,
    /// ...) may be an exact fraction, so `epsilon = [1, 93/1000]` means 93/1000 exactly.
    #[test]
    fn quantities_accept_exact_fractions() {
        use super::ast::{DesignItem, EpsAst};
        let file = parse("design { epsilon = [1, 93/1000, -2 / 3, 1.5/2e1] }").unwrap();
        let Item::Design(d) = &file.items[0] else {
            panic!("{:?}", file.items[0])
        };
        let DesignItem::Epsilon {
            choice: EpsAst::List(qs),
            ..
        } = &d.items[0]
        else {
            panic!("{:?}", d.items[0])
        };
        let values: Vec<String> = qs.iter().map(|q| q.value.to_string()).collect();
        assert_eq!(values, ["1", "93/1000", "-2/3", "3/40"]);
        // The span covers the whole fraction, for diagnostics that point at it.
        assert_eq!(qs[1].span, Span::new(23, 30));
        let d = parse("design { epsilon = [1, 3/0] }").unwrap_err();
        assert_eq!(d.code, "E0205");
        assert_eq!(d.primary_span(), Some(Span::new(23, 26)));
        // A unit after a fraction, and `deg/s` still a unit rather than a division.
        let file = parse("scenario s { duration 1/2 s limit u in [-1/3, 1/3] rate 60 deg/s }");
        assert!(file.is_ok(), "{file:?}");
    }
}
