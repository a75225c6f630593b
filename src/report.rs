//! Assembles the stages' outputs of a [`Compilation`] into the human report (`--emit
//! report`) and the machine JSON document (`--emit json`). Each stage provides its own
//! section; this module only orders them.

pub mod snapshot;

use crate::Compilation;
use serde_json::Value;

/// The JSON document of `robc compile --emit json`: one object whose fields are those of
/// every stage (derivation: "model", "n", "r", "states", "uncertain", "open_loop",
/// "a_star_star", ...; synthesis: "t", "staircase_columns", "eps_regions", "eps", "gains",
/// ...; "verification"; "sampled": the sampled-data certificate, see
/// [`crate::verify::sampled::to_json`]; "limits": per limited scenario and run, the peak |value| and
/// |rate| against each bound, see [`crate::sim::limits::to_json`]), plus "robc" (the version).
pub fn json(c: &Compilation) -> Value {
    crate::view::to_value(&view(c))
}

/// The document of [`json`] as its view.
pub fn view(c: &Compilation) -> crate::view::Compile {
    crate::view::Compile {
        robc: crate::VERSION,
        derivation: crate::derive::view(&c.derivation),
        synthesis: crate::synth::view(&c.design),
        verification: crate::verify::view(&c.certificate),
        sampled: crate::verify::sampled::view(&c.sampled),
        limits: crate::sim::limits::view(&c.spec, &c.limits),
    }
}

/// The human report: a title line, then each stage's section.
pub fn text(c: &Compilation) -> String {
    let m = &c.spec.model;
    let mut s = format!(
        "robc {} report for model `{}`{}\n\n",
        crate::VERSION,
        m.name,
        m.title
            .as_deref()
            .map(|t| format!(" ({t})"))
            .unwrap_or_default()
    );
    s.push_str(&crate::derive::report(&c.derivation));
    s.push('\n');
    s.push_str(&crate::synth::report(&c.design));
    s.push('\n');
    s.push_str(&crate::verify::report(&c.certificate));
    s.push_str(&crate::verify::sampled::report(&c.sampled));
    if !s.ends_with('\n') {
        s.push('\n');
    }
    let limits = crate::sim::limits::report(&c.spec, &c.limits);
    if !limits.is_empty() {
        s.push('\n');
        s.push_str(&limits);
    }
    s
}
