//! Hostile input: limits give coded diagnostics, never a hang, stack overflow or
//! out-of-memory (syntax::input_limits).

fn codes(src: &str) -> Vec<&'static str> {
    match robc::check(src) {
        Ok(_) => Vec::new(),
        Err(d) => d.iter().map(|d| d.code).collect(),
    }
}

const BASE: &str = "model m {\n  state x\n  input u\n  output x\n  der x = EXPR\n  operating point { x = 0 }\n}\ndesign { track x order 1 }\n";

#[test]
fn file_too_large() {
    let src = format!(
        "{BASE}{}",
        " ".repeat(robc::syntax::input_limits::MAX_FILE_BYTES)
    );
    assert_eq!(codes(&src), ["E0002"]);
}

#[test]
fn deep_nesting_is_refused_before_parsing() {
    let src = BASE.replace(
        "EXPR",
        &format!("{}x{}", "(".repeat(100_000), ")".repeat(100_000)),
    );
    assert_eq!(codes(&src), ["E0003"]);
    // Unbalanced too: the count happens before the parser sees it.
    let src = BASE.replace("EXPR", &"[".repeat(100_000));
    assert_eq!(codes(&src), ["E0003"]);
}

#[test]
fn nesting_at_the_limit_is_accepted() {
    let depth = robc::syntax::input_limits::MAX_NESTING - 1; // the operating point's braces count one
    let src = BASE.replace(
        "EXPR",
        &format!("{}x{}", "(".repeat(depth), ")".repeat(depth)),
    );
    assert_eq!(codes(&src), Vec::<&str>::new());
}

#[test]
fn long_chains_within_the_size_limit_do_not_overflow() {
    // Right-associative powers and prefix minus recurse in the Pratt parser and in sema.
    let pow = vec!["x"; 450].join("^");
    assert_eq!(codes(&BASE.replace("EXPR", &pow)), Vec::<&str>::new());
    let neg = format!("{}x", "-".repeat(900));
    assert_eq!(codes(&BASE.replace("EXPR", &neg)), Vec::<&str>::new());
    let sum = vec!["x"; 2000].join("+");
    assert_eq!(codes(&BASE.replace("EXPR", &sum)), ["E0008"]);
}

#[test]
fn huge_exponents_and_numbers_are_refused() {
    assert_eq!(codes(&BASE.replace("EXPR", "x^100000")), ["E0007"]);
    assert_eq!(codes(&BASE.replace("EXPR", "x^(1/1000)")), ["E0007"]);
    assert_eq!(codes(&BASE.replace("EXPR", "x * 1e100000")), ["E0005"]);
    assert_eq!(
        codes(&BASE.replace("EXPR", "x * ((10^60)^60)^60")),
        ["E0005"]
    );
    // A power tower of constants is stopped by the exponent limit, not evaluated.
    assert_eq!(codes(&BASE.replace("EXPR", "x * 2^2^2^2^2^2^2")), ["E0007"]);
}

#[test]
fn many_lets_in_reverse_order_are_sorted() {
    let n = 999;
    let mut lets = String::new();
    for i in (1..n).rev() {
        lets.push_str(&format!("  let a{i} = a{} + 1\n", i - 1));
    }
    lets.push_str("  let a0 = x\n");
    let src = BASE.replace(
        "  der x = EXPR\n",
        &format!("{lets}  der x = -a{}\n", n - 1),
    );
    let spec = robc::check(&src).unwrap();
    assert_eq!(spec.model.lets[0].name, "a0");
    assert_eq!(spec.model.lets[n - 1].name, format!("a{}", n - 1));
}
