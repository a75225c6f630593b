//! Limits against hostile input, checked on the raw source BEFORE pest runs: file size,
//! bracket nesting depth and identifier length. Consumes source text, produces at most one
//! diagnostic (the first limit exceeded). Later limits (expression size, number size,
//! exponent size, number of declarations) are checked during lowering and in `sema`.

use crate::diag::{Diagnostic, Span};

/// Largest accepted source file, in bytes.
pub const MAX_FILE_BYTES: usize = 1 << 20;
/// Deepest accepted nesting of `(`, `[` and `{`.
pub const MAX_NESTING: usize = 64;
/// Longest accepted identifier, in bytes.
pub const MAX_IDENT_LEN: usize = 64;
/// Most tokens (operands and operators, all levels) in one expression.
pub const MAX_EXPR_NODES: usize = 1000;
/// Longest accepted number literal, in characters.
pub const MAX_NUMBER_LEN: usize = 100;
/// Largest |decimal exponent| of a number literal (`1e300`).
pub const MAX_NUMBER_EXPONENT: i64 = 300;
/// Largest |numerator| and denominator of a constant exponent in `x ^ p`.
pub const MAX_POWER: i64 = 64;
/// Largest exact value accepted while evaluating constants, in bits (numerator + denominator).
pub const MAX_EXACT_BITS: u64 = 8192;
/// Most states of a model (and rows/columns of a matrix literal).
pub const MAX_STATES: usize = 20;
/// Most uncertain parameters.
pub const MAX_PARAMS: usize = 10;
/// Highest reference order r.
pub const MAX_ORDER: u32 = 10;
/// Most declarations of one kind (constants, lets, disturbances, scenarios).
pub const MAX_DECLS: usize = 1000;
/// Most output samples of a scenario (duration / step).
pub const MAX_SAMPLES: f64 = 1e7;

/// E0002: the file is over [`MAX_FILE_BYTES`].
pub fn file_too_large() -> Diagnostic {
    // The CLI reads at most one byte past the limit, so the true size is unknown.
    Diagnostic::error(
        "E0002",
        format!("the file is larger than the limit of {MAX_FILE_BYTES} bytes"),
    )
    .with_primary(Span::new(0, 0), "file starts here")
    .with_help("split the spec or remove generated content; specs are small text files")
}

/// Checks size, nesting and identifier length without recursion.
pub fn precheck(source: &str) -> Result<(), Diagnostic> {
    if source.len() > MAX_FILE_BYTES {
        return Err(file_too_large());
    }
    let bytes = source.as_bytes();
    let mut depth = 0usize;
    let mut i = 0usize;
    while i < bytes.len() {
        let b = bytes[i];
        match b {
            b'/' if bytes.get(i + 1) == Some(&b'/') => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
                continue;
            }
            b'"' => {
                i += 1;
                while i < bytes.len() && bytes[i] != b'"' && bytes[i] != b'\n' {
                    i += 1;
                }
            }
            b'(' | b'[' | b'{' => {
                depth += 1;
                if depth > MAX_NESTING {
                    return Err(Diagnostic::error(
                        "E0003",
                        format!("brackets are nested more than {MAX_NESTING} deep"),
                    )
                    .with_primary(Span::new(i, i + 1), "this bracket is too deep")
                    .with_help("introduce a `let` for the inner part of the expression"));
                }
            }
            b')' | b']' | b'}' => depth = depth.saturating_sub(1),
            c if c.is_ascii_alphabetic() || c == b'_' => {
                let start = i;
                while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                    i += 1;
                }
                if i - start > MAX_IDENT_LEN {
                    return Err(Diagnostic::error(
                        "E0004",
                        format!(
                            "this name is {} characters long, more than the limit of {MAX_IDENT_LEN}",
                            i - start
                        ),
                    )
                    .with_primary(Span::new(start, i), "name too long")
                    .with_help("use a shorter name and put the long form in a description string"));
                }
                continue;
            }
            c if c.is_ascii_digit() => {
                // Skip a whole number-like run so that `1e5abc` is not read as a name here.
                while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'.') {
                    i += 1;
                }
                continue;
            }
            _ => {}
        }
        i += 1;
    }
    Ok(())
}
