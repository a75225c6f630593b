//! Writes a simulation as CSV: a header row (`run`, `t`, every state, the input, the
//! reference `<output>_ref`, the error `e`, every disturbance), then one row per run and
//! output sample. Numbers use one fixed format (12 significant digits in scientific
//! notation, `{:.11e}`), so the same trace always gives byte-identical text.
//!
//! [`Writer`] is a [`Sink`]: `robc simulate` streams each row to the file as the
//! integrator produces it. [`to_csv`] writes a whole [`Trace`] through the same writer.

use crate::sim::{Row, RunStart, Sink, Trace};
use std::io::{self, Write};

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

/// Writes the CSV to `out` as the rows arrive; nothing but the current run's label is kept.
/// Give it a buffered writer: every number is a small write.
pub struct Writer<W: Write> {
    out: W,
    /// The current run's label, quoted for CSV.
    label: String,
}

impl<W: Write> Writer<W> {
    /// Writes the header row of `trace`'s channels (its runs are not looked at).
    pub fn new(mut out: W, trace: &Trace) -> io::Result<Writer<W>> {
        out.write_all(header(trace).join(",").as_bytes())?;
        out.write_all(b"\n")?;
        Ok(Writer {
            out,
            label: String::new(),
        })
    }

    /// The writer, everything written to it.
    pub fn into_inner(self) -> W {
        self.out
    }
}

impl<W: Write> Sink for Writer<W> {
    fn begin_run(&mut self, run: &RunStart<'_>) -> io::Result<()> {
        self.label = field(run.label);
        Ok(())
    }

    fn row(&mut self, row: &Row<'_>) -> io::Result<()> {
        // `{:.11e}` as in [`number`], written without a String per number.
        let out = &mut self.out;
        out.write_all(self.label.as_bytes())?;
        write!(out, ",{:.11e}", row.t)?;
        for v in row.x {
            write!(out, ",{v:.11e}")?;
        }
        write!(
            out,
            ",{:.11e},{:.11e},{:.11e}",
            row.u, row.reference, row.error
        )?;
        for v in row.w {
            write!(out, ",{v:.11e}")?;
        }
        out.write_all(b"\n")
    }
}

/// The whole trace as CSV text (the rows [`Writer`] streams, collected).
pub fn to_csv(trace: &Trace) -> String {
    let mut bytes = Vec::new();
    // Writing to a Vec cannot fail.
    if let Ok(mut w) = Writer::new(&mut bytes, trace) {
        let _ = crate::sim::replay(trace, &mut w);
    }
    // Only str pieces were written, so the bytes are UTF-8.
    String::from_utf8(bytes).unwrap_or_else(|e| String::from_utf8_lossy(e.as_bytes()).into_owned())
}
