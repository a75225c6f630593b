//! How robc writes numbers for people (issue 15 item 4): the one module for the
//! significant-digit formats of reports, messages, generated docs and the playground. It
//! depends on nothing but the portable maths, so every stage may use it; each format is a
//! fixed style, named by where it is used, so that a figure reads the same wherever that
//! kind of figure appears. (Numbers for machines are elsewhere: Rust literals in
//! `codegen::rust::f64_lit`, CSV in `sim::csv::number`, JSON through serde.)
#![warn(missing_docs)]

use crate::numeric::math;

/// `x` with `digits` significant digits, trailing zeros dropped; exponent form only beyond
/// 1e-5 and 1e15 in magnitude. The format of the design's figures (eps, gains, regions) in
/// reports, messages and hovers.
pub fn significant(x: f64, digits: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return if x == 0.0 { "0".into() } else { format!("{x}") };
    }
    let mag = math::log10(x.abs()).floor() as i32;
    let decimals = (digits as i32 - 1 - mag).max(0) as usize;
    if !(-5..=15).contains(&mag) {
        return format!("{:.*e}", digits.saturating_sub(1), x);
    }
    let s = format!("{:.*}", decimals, x);
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" { "0".into() } else { s }
}

/// `x` to 6 significant digits, trailing zeros dropped; exponent form with 3 decimals
/// outside 1e-4..1e7. The format of the verifier's estimates (spectral abscissae, damping
/// ratios, periods and rates).
pub fn estimate(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let mag = math::log10(x.abs()).floor() as i32;
    if !(-4..=6).contains(&mag) {
        return format!("{x:.3e}");
    }
    let s = format!("{:.*}", (5 - mag).max(0) as usize, x);
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// `x` to 6 significant digits, trailing zeros dropped; exponent form with 5 decimals
/// outside 1e-4..1e9. The format of polynomial coefficients shown as decimals (A** in the
/// derivation's report, method.md section 7).
pub fn coefficient(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let mag = math::log10(x.abs()).floor() as i32;
    if (-4..9).contains(&mag) {
        let s = format!("{:.*}", (5 - mag).max(0) as usize, x);
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{x:.5e}")
    }
}

/// `x` rounded to 8 significant digits and written as the shortest decimal that reads
/// back as the rounded value; exponent form outside 1e-4..1e8. The format of numbers in
/// generated code's docs.
pub fn doc_number(x: f64) -> String {
    if !x.is_finite() || x == 0.0 {
        return format!("{x}");
    }
    let rounded: f64 = format!("{x:.7e}").parse().unwrap_or(x);
    if (1e-4..1e8).contains(&rounded.abs()) {
        format!("{rounded}")
    } else {
        format!("{rounded:e}")
    }
}

/// `x` rounded to 6 significant digits and written as the shortest decimal that reads
/// back as the rounded value; exponent form (5 decimals) outside 1e-4..1e7. The format of
/// the playground's summary.
pub fn shortest6(x: f64) -> String {
    let rounded: f64 = format!("{x:.5e}").parse().unwrap_or(x);
    let a = rounded.abs();
    if a != 0.0 && !(1e-4..1e7).contains(&a) {
        format!("{rounded:.5e}")
    } else {
        format!("{rounded}")
    }
}

/// `x` with at most 6 decimals, trailing zeros dropped (`0.000278`); exponent form when
/// that leaves 0. The format of values quoted in the front end's messages.
pub fn message(x: f64) -> String {
    let s = format!("{x:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "0" {
        format!("{x:e}")
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_style_on_the_figures_it_writes() {
        // method.md section 7: the F-16's gains, eps and regions.
        assert_eq!(significant(4450.0, 6), "4450");
        assert_eq!(significant(0.12463978, 8), "0.12463978");
        assert_eq!(significant(0.00044649855, 8), "0.00044649855");
        assert_eq!(significant(-0.0, 6), "0");
        assert_eq!(significant(1.5e-7, 3), "1.50e-7");
        assert_eq!(estimate(-0.00193634), "-0.00193634");
        assert_eq!(estimate(0.000145313), "0.000145313");
        assert_eq!(estimate(3.2e-5), "3.200e-5");
        assert_eq!(coefficient(1.0 / 3.0), "0.333333");
        assert_eq!(coefficient(479.27188910), "479.272");
        assert_eq!(coefficient(-2.5e-7), "-2.50000e-7");
        assert_eq!(doc_number(0.0019363378), "0.0019363378");
        assert_eq!(doc_number(123456789.0), "1.2345679e8");
        assert_eq!(shortest6(0.1 + 0.2), "0.3");
        // The playground's A** and eps (method.md section 7).
        assert_eq!(shortest6(20.503_149), "20.5031");
        assert_eq!(shortest6(0.271_970_4), "0.27197");
        assert_eq!(shortest6(0.000_446_498_55), "0.000446499");
        assert_eq!(shortest6(1.5e-7), "1.50000e-7");
        assert_eq!(shortest6(0.0), "0");
        assert_eq!(shortest6(12345678.0), "1.23457e7");
        assert_eq!(message(1.0 / 3600.0), "0.000278");
        assert_eq!(message(2.5e-9), "2.5e-9");
    }
}
