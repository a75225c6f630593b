//! Writes a [`Trace`] as CSV: a header row (`run`, `t`, every state, the input, the
//! reference `<output>_ref`, the error `e`, every disturbance), then one row per run and
//! output sample. Numbers use one fixed format (12 significant digits in scientific
//! notation, `{:.11e}`), so the same trace always gives byte-identical text.

use crate::sim::Trace;
use std::fmt::Write;

/// The header columns of the CSV.
pub fn header(trace: &Trace) -> Vec<String> {
    let mut cols = vec!["run".to_string(), "t".to_string()];
    cols.extend(trace.states.iter().map(|s| s.name.clone()));
    cols.push(trace.input.name.clone());
    cols.push(format!("{}_ref", trace.output.name));
    cols.push("e".to_string());
    cols.extend(trace.disturbances.iter().map(|s| s.name.clone()));
    cols
}

/// One number in the CSV's fixed format.
pub fn number(v: f64) -> String {
    format!("{v:.11e}")
}

/// A run label as a CSV field (quoted if it holds a comma or a quote).
fn field(label: &str) -> String {
    if label.contains([',', '"', '\n']) {
        format!("\"{}\"", label.replace('"', "\"\""))
    } else {
        label.to_string()
    }
}

/// The whole trace as CSV text.
pub fn to_csv(trace: &Trace) -> String {
    let mut out = String::new();
    out.push_str(&header(trace).join(","));
    out.push('\n');
    for run in &trace.runs {
        let label = field(&run.label);
        for k in 0..run.t.len() {
            out.push_str(&label);
            // Writing to a String cannot fail.
            let _ = write!(out, ",{}", number(run.t[k]));
            for s in &run.states {
                let _ = write!(out, ",{}", number(s[k]));
            }
            let _ = write!(
                out,
                ",{},{},{}",
                number(run.input[k]),
                number(run.reference[k]),
                number(run.error[k])
            );
            for w in &run.disturbances {
                let _ = write!(out, ",{}", number(w[k]));
            }
            out.push('\n');
        }
    }
    out
}
