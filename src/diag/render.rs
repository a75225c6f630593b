//! Renders diagnostics for humans (plain or colour, via codespan-reporting) and machines (JSON).
