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
    CodeInfo {
        code: "E0501",
        title: "simulation diverged",
        explanation: "A state of the closed loop became NaN, infinite or larger than 1e10 \
                      during a scenario run. The message names the run (the values of the \
                      uncertain parameters) and the time. Either the closed loop is unstable \
                      for those values (check the design's certificate, the fault schedule \
                      and the limits, which the certificate does not cover), or an explicit \
                      integrator (`integrator rk4` or `dopri`) was used on a stiff loop: fast \
                      closed-loop poles such as the paper's -6019 rad/s make RK4 at a 1 ms \
                      step unstable. The default integrator (Rodas4, L-stable) copes with \
                      stiffness on its own.",
    },
    CodeInfo {
        code: "E0502",
        title: "simulation stalled",
        explanation: "The adaptive integrator could not make progress: the step size fell \
                      below round-off, the iteration matrix of the implicit method was \
                      singular, or the run needed more steps than allowed. This usually \
                      means the model has a singularity near the trajectory (a division by \
                      zero, sqrt or log of a negative number) or the tolerances are tighter \
                      than double precision allows.",
    },
    CodeInfo {
        code: "E0503",
        title: "gains do not match the model",
        explanation: "Simulation needs n + r gains for a model with n states and reference \
                      order r: first the r integral gains f_1..f_r, then the n state gains in \
                      the order the states are declared (method.md section 2). The gains \
                      given have a different length or are not finite numbers.",
    },
    CodeInfo {
        code: "E0504",
        title: "plot could not be drawn",
        explanation: "The SVG backend reported an error while drawing a simulation plot. \
                      The message carries the backend's reason.",
    },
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
