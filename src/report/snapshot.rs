//! The design snapshot: a stable text form of what robc derived and designed for a spec, for
//! snapshot tests in the user's repository (issue 16 item 5; the format is documented in
//! docs/snapshot.md). Consumes a [`Compilation`], produces text that changes exactly when
//! the derived coefficients, the design or the certificate change: no version, no timing,
//! exact numbers where robc computes exactly and six significant digits elsewhere.
//!
//! `robc::Config::design_snapshot(true)` writes it next to the generated code as
//! `<model>.design.txt`.

use crate::Compilation;
use crate::cas::Style;
use crate::derive::Derivation;
use crate::numfmt::significant;
use crate::synth;
use crate::verify::{self, Certificate};
use std::fmt::Write;

/// The first line of every snapshot; the number changes when the format does.
pub const HEADER: &str = "robc design snapshot, format 1";

/// Significant digits of every floating-point figure.
const DIGITS: usize = 6;

/// Writes the snapshot of a compilation to `DIR/<model>.design.txt` (only when it changed,
/// like the generated code); returns the path.
pub fn write(dir: &std::path::Path, c: &Compilation) -> std::io::Result<std::path::PathBuf> {
    let path = dir.join(format!("{}.design.txt", c.spec.model.name));
    crate::build::write_if_changed(&path, &text(c))?;
    Ok(path)
}

/// The whole snapshot: model, linearised plant, open loop, A** (symbolic and at the
/// nominal point), T and the staircase, eps regions and choices, gains, certificate.
pub fn text(c: &Compilation) -> String {
    let d = &c.derivation;
    let mut s = String::new();
    let _ = writeln!(s, "{HEADER}");
    let title = c.spec.model.title.as_deref();
    let _ = writeln!(
        s,
        "model {}{}",
        d.model,
        title.map(|t| format!(" \"{t}\"")).unwrap_or_default()
    );
    s.push('\n');
    s.push_str(&model_section(c));
    s.push('\n');
    s.push_str(&plant_section(d));
    s.push('\n');
    s.push_str(&a_star_star_section(d));
    s.push('\n');
    s.push_str(&design_section(&c.design));
    s.push('\n');
    s.push_str(&certificate_section(&c.certificate));
    s
}

fn model_section(c: &Compilation) -> String {
    let d = &c.derivation;
    let m = &c.spec.model;
    let mut s = String::from("== model\n");
    let _ = writeln!(s, "states: {}", d.states.join(", "));
    let _ = writeln!(s, "input: {}", m.input.name);
    let _ = writeln!(s, "output: {}", m.output.name);
    let _ = writeln!(s, "n = {}, r = {}, N = n + r = {}", d.n, d.r, d.big_n());
    for p in &d.uncertain {
        let _ = writeln!(
            s,
            "uncertain {} in [{}, {}], nominal {}",
            p.name, p.min, p.max, p.nominal
        );
    }
    s
}

/// A(q), b(q), c(q) with the constants substituted, and the open-loop polynomial.
fn plant_section(d: &Derivation) -> String {
    let dec = |p: &crate::cas::Poly| d.ctx.print(p, Style::Decimal);
    let mut s =
        String::from("== linearised plant (constants substituted, coefficients to 6 digits)\n");
    for i in 0..d.n {
        let row: Vec<String> = d.numeric.a_row(i).iter().map(dec).collect();
        let _ = writeln!(s, "A[{}] = [{}]", i + 1, row.join(", "));
    }
    let b: Vec<String> = d.numeric.b().iter().map(dec).collect();
    let c: Vec<String> = d.numeric.c().iter().map(dec).collect();
    let _ = writeln!(s, "b = [{}]", b.join(", "));
    let _ = writeln!(s, "c = [{}]", c.join(", "));
    let _ = writeln!(s, "\n== open loop det(sI - A), s^{} first", d.n);
    for (k, p) in d.symbolic.open_loop.iter().enumerate() {
        let _ = writeln!(
            s,
            "s^{}: {}\n     = {}",
            d.n - k,
            d.ctx.print(p, Style::Plain),
            dec(&d.numeric.open_loop[k])
        );
    }
    s
}

/// A** symbolic (every non-zero entry, constants as named symbols) and at the nominal q.
fn a_star_star_section(d: &Derivation) -> String {
    let nn = d.big_n();
    let mut s = format!(
        "== A** symbolic (rows s^{nn} .. s^0; columns 1, f_1 .. f_{nn}; zero entries left out)\n"
    );
    for i in 0..=nn {
        for j in 0..=nn {
            let p = d.symbolic.a_star_star.get(i, j);
            if !p.is_zero() {
                let _ = writeln!(s, "[{i},{j}] {}", d.ctx.print(p, Style::Plain));
            }
        }
    }
    let nominal = d.nominal();
    let at: Vec<String> = d
        .uncertain
        .iter()
        .zip(&nominal)
        .map(|(p, v)| format!("{} = {}", p.name, significant(*v, DIGITS)))
        .collect();
    let _ = writeln!(s, "\n== A** at the nominal point {}", at.join(", "));
    let vals = d.a_star_star_at(&nominal);
    for i in 0..=nn {
        let row: Vec<String> = (0..=nn)
            .map(|j| significant(vals[i * (nn + 1) + j], DIGITS))
            .collect();
        let _ = writeln!(s, "row s^{}: [{}]", nn - i, row.join(", "));
    }
    s
}

/// T and the staircase, every eps region and choice, the gains and the control law
/// (method.md sections 4, 5 and 8). The language server's hover on the design block shows
/// this section.
pub fn design_section(d: &synth::Design) -> String {
    let st = &d.staircase;
    let mut s = format!(
        "== design\nT ({}):\n",
        if st.given {
            "given in the spec, checked"
        } else {
            "found by the search"
        }
    );
    for row in &st.t {
        let r: Vec<String> = row.iter().map(|x| x.to_string()).collect();
        let _ = writeln!(s, "  [{}]", r.join(", "));
    }
    let cols: Vec<String> = st
        .staircase_columns()
        .iter()
        .map(|c| c.to_string())
        .collect();
    let _ = writeln!(
        s,
        "staircase columns of A** T: {}; core of degree {}",
        cols.join(", "),
        st.core_degree
    );
    for (j, step) in d.steps.iter().enumerate() {
        let region: Vec<String> = step
            .region
            .intervals
            .iter()
            .map(|(lo, hi)| {
                let hi = if hi.value.is_finite() {
                    significant(hi.value, DIGITS)
                } else {
                    "inf".into()
                };
                format!("({}, {hi})", significant(lo.value, DIGITS))
            })
            .collect();
        let region = if region.is_empty() {
            "(empty)".to_string()
        } else {
            region.join(" U ")
        };
        let _ = writeln!(
            s,
            "eps_{} in {region}; chosen {} ({})",
            j + 1,
            significant(step.eps, DIGITS),
            step.rule.describe()
        );
    }
    let g: Vec<String> = d.gains.iter().map(|x| significant(*x, DIGITS)).collect();
    let _ = writeln!(s, "gains f = [{}]", g.join(", "));
    if let Some(exact) = &d.gains_exact {
        let g: Vec<String> = exact.iter().map(|x| x.to_string()).collect();
        let _ = writeln!(s, "gains exactly = [{}]", g.join(", "));
    }
    let _ = writeln!(s, "{}", synth::control_law(d));
    s
}

/// The certificate's verdict and figures (method.md section 6).
pub fn certificate_section(c: &Certificate) -> String {
    let at = |q: &[f64]| {
        c.param_names
            .iter()
            .zip(q)
            .map(|(n, v)| format!("{n} = {}", significant(*v, DIGITS)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut s = String::from("== certificate\n");
    let _ = writeln!(
        s,
        "{}",
        match &c.proof {
            verify::Proof::Proven { boxes } => format!(
                "certified for every q in Q: {} on {boxes} box{}",
                match c.method {
                    verify::Method::Symbolic => "symbolic Lienard-Chipart conditions",
                    verify::Method::Kharitonov => "Kharitonov",
                },
                if *boxes == 1 { "" } else { "es" }
            ),
            verify::Proof::Counterexample { q, abscissa, exact } => format!(
                "NOT certified: counterexample at {} (eigenvalue real part {}; {} Routh test)",
                at(q),
                significant(*abscissa, DIGITS),
                if *exact { "exact" } else { "interval" }
            ),
            verify::Proof::Undecided { q, reason } =>
                format!("NOT certified: undecided near {}: {reason}", at(q)),
        }
    );
    let _ = writeln!(
        s,
        "worst spectral abscissa {} at {} ({} points)",
        significant(c.worst_spectral_abscissa, DIGITS),
        at(&c.worst_at),
        c.grid_points
    );
    let _ = writeln!(
        s,
        "min damping ratio {} at {}",
        significant(c.min_damping_ratio, DIGITS),
        at(&c.damping_at)
    );
    s
}
