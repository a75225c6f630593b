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
    CodeInfo {
        code: "E0401",
        title: "no positive antisymmetric submatrix (no admissible T)",
        explanation: "robc searched for an invertible T such that A** T contains a positive \
                      antisymmetric staircase (method.md section 4): column k of A** T must \
                      vanish identically above row k and be positive on all of Q at row k, and \
                      the last column must be a robustly Hurwitz core. The message names the \
                      first row for which no column could be found; the notes say why (the \
                      nullspace of the rows above forces the row to vanish, or every candidate \
                      column changes sign on Q, with the point where it fails, or positivity \
                      stayed undecided). Robust tracking by this method is then not established: \
                      the input gain may change sign on Q, the box may be too wide, or a higher \
                      core degree (`core degree`) may be needed.",
    },
    CodeInfo {
        code: "E0402",
        title: "T has the wrong shape",
        explanation: "A T given in the design block must be square of size N + 1 = n + r + 1 \
                      (n states, reference order r), written row by row as in the paper.",
    },
    CodeInfo {
        code: "E0403",
        title: "T is singular",
        explanation: "The gains are [1, f] = T f~ / (T f~)_0, and the method needs T to be \
                      invertible (method.md section 4). The T given in the design block has \
                      linearly dependent rows.",
    },
    CodeInfo {
        code: "E0404",
        title: "the given T gives no positive antisymmetric staircase",
        explanation: "A T given in the spec is checked, not trusted: for every staircase row k \
                      some column of A** T must vanish identically above row k and be proven \
                      positive on Q at row k, and a core column must be robustly Hurwitz. The \
                      notes name the row that has no such column and why (with a point of Q \
                      where a positivity condition fails). Remove T to let robc search.",
    },
    CodeInfo {
        code: "E0405",
        title: "wrong number of eps values",
        explanation: "An explicit `epsilon = [...]` list needs one value per eps step, i.e. one \
                      fewer than the number of staircase columns of A** T (method.md section 5).",
    },
    CodeInfo {
        code: "E0406",
        title: "eps value outside its admissible region",
        explanation: "For fixed earlier epsilons, the admissible set of eps_k is the union of \
                      open intervals on which the step-k polynomial is Hurwitz for every q in \
                      Q (method.md section 5). The given value lies outside it; the message \
                      shows the region robc computed (endpoints to 8 significant digits). \
                      Choose a value inside it, or leave epsilon out to let robc choose.",
    },
    CodeInfo {
        code: "E0407",
        title: "empty eps region",
        explanation: "No eps > 0 makes the step polynomial Hurwitz on all of Q. In exact \
                      arithmetic a small enough eps always works when the earlier steps are \
                      Hurwitz (Wei-Barmish); an empty region means an earlier eps was chosen \
                      at the edge of its own region, or the admissible interval is narrower \
                      than double precision resolves.",
    },
    CodeInfo {
        code: "E0408",
        title: "design not certified",
        explanation: "The verification (method.md section 6, independent of the synthesis) \
                      could not prove that det(sI - A~(q) - b~(q) f) is Hurwitz for every q in \
                      Q. Either a counterexample q was found (the closed loop is unstable \
                      there) or the interval proof stayed undecided within its subdivision \
                      limit; the message says which, and where.",
    },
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
