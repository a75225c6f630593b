//! The one registry of diagnostic codes. Codes are never reused: a retired code stays here
//! with its explanation marked as retired. Ranges: E00xx syntax and limits, E01xx names and
//! declarations, E02xx model and uncertainty, E03xx algebra (derivation), E04xx synthesis and
//! verification, E05xx simulation, E06xx code generation and I/O; W0xxx warnings.

/// One registered code with its one-line title and long explanation (`robc explain CODE`).
#[derive(Debug)]
pub struct CodeInfo {
    pub code: &'static str,
    pub title: &'static str,
    pub explanation: &'static str,
}

/// Finds a code's entry; case-insensitive.
pub fn lookup(code: &str) -> Option<&'static CodeInfo> {
    REGISTRY.iter().find(|c| c.code.eq_ignore_ascii_case(code))
}

pub static REGISTRY: &[CodeInfo] = &[
    // ---- E00xx: syntax and input limits -------------------------------------------------
    CodeInfo {
        code: "E0001",
        title: "syntax error",
        explanation: "The parser found a token it did not expect. The message lists what it \
                      expected at that point.",
    },
    // ---- E01xx: names and declarations ----------------------------------------------------
    // ---- E02xx: model and uncertainty -----------------------------------------------------
    // ---- E03xx: algebra (derivation of A**) ------------------------------------------------
    // ---- E04xx: synthesis and verification -------------------------------------------------
    // ---- E05xx: simulation ----------------------------------------------------------------
    // ---- E06xx: code generation and I/O ---------------------------------------------------
    // ---- W0xxx: warnings ------------------------------------------------------------------
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_are_unique_and_well_formed() {
        let mut seen = std::collections::HashSet::new();
        for c in REGISTRY {
            assert!(seen.insert(c.code), "duplicate code {}", c.code);
            assert_eq!(c.code.len(), 5, "{}", c.code);
            assert!(c.code.starts_with('E') || c.code.starts_with('W'));
            assert!(c.code[1..].chars().all(|d| d.is_ascii_digit()));
            assert!(!c.title.is_empty() && !c.explanation.is_empty());
        }
    }
}
