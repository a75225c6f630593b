//! Simulation traces (`robc::sim::Trace`) to the page's runs ([`SimRun`]): one panel per
//! quantity of the paper's Fig. 3 and 4 (method.md section 9): the output with its
//! reference, every other state, the tracking error, the input, the efficiency when a fault
//! acts, and every disturbance that is not identically zero. Long runs are thinned to at
//! most [`MAX_SAMPLES`] samples for the page; `samples` keeps the original count.

use crate::schema::{NamedValue, SimRun, Trace as PageTrace};
use robc::sim::{Channel, Trace};

/// Samples per run sent to the page (plots reduce further per pixel column).
pub const MAX_SAMPLES: usize = 4000;

/// Indices of the samples kept: every k-th, and always the last.
fn kept(len: usize) -> Vec<usize> {
    if len <= MAX_SAMPLES {
        return (0..len).collect();
    }
    let stride = len.div_ceil(MAX_SAMPLES - 1);
    let mut idx: Vec<usize> = (0..len).step_by(stride).collect();
    if idx.last() != Some(&(len - 1)) {
        idx.push(len - 1);
    }
    idx
}

fn signal(
    c: &Channel,
    panel: &str,
    style: Option<&'static str>,
    values: &[f64],
    idx: &[usize],
) -> PageTrace {
    PageTrace {
        name: c.name.clone(),
        unit: c.unit.clone(),
        panel: panel.to_string(),
        style,
        values: idx
            .iter()
            .map(|&k| values.get(k).copied().unwrap_or(f64::NAN))
            .collect(),
    }
}

/// Converts every run of a trace; `param_names` are the model's uncertain parameters in
/// declaration order (the order of `RunTrace::params`).
pub fn sim_runs(trace: &Trace, param_names: &[String]) -> Vec<SimRun> {
    trace
        .runs
        .iter()
        .map(|run| {
            let idx = kept(run.t.len());
            let out = &trace.output;
            // y = e + y_r holds whatever the output map is.
            let y: Vec<f64> = run
                .error
                .iter()
                .zip(&run.reference)
                .map(|(e, r)| e + r)
                .collect();
            let reference = Channel {
                name: format!("{}_ref", out.name),
                unit: out.unit.clone(),
            };
            let mut signals = vec![
                signal(out, &out.name, None, &y, &idx),
                signal(
                    &reference,
                    &out.name,
                    Some("reference"),
                    &run.reference,
                    &idx,
                ),
            ];
            for (i, c) in trace.states.iter().enumerate() {
                if Some(i) != trace.output_state {
                    signals.push(signal(c, &c.name, None, &run.states[i], &idx));
                }
            }
            let error = Channel {
                name: format!("e = {} - {}_ref", out.name, out.name),
                unit: out.unit.clone(),
            };
            signals.push(signal(&error, "tracking error e", None, &run.error, &idx));
            signals.push(signal(
                &trace.input,
                &trace.input.name,
                None,
                &run.input,
                &idx,
            ));
            if run.efficiency.iter().any(|&e| e != 1.0) {
                let eta = Channel {
                    name: format!("efficiency of {}", trace.input.name),
                    unit: None,
                };
                signals.push(signal(&eta, "efficiency", None, &run.efficiency, &idx));
            }
            for (j, c) in trace.disturbances.iter().enumerate() {
                if run.disturbances[j].iter().any(|&w| w != 0.0) {
                    signals.push(signal(c, &c.name, None, &run.disturbances[j], &idx));
                }
            }
            SimRun {
                label: run.label.clone(),
                params: param_names
                    .iter()
                    .zip(&run.params)
                    .map(|(name, &value)| NamedValue {
                        name: name.clone(),
                        value,
                    })
                    .collect(),
                t: idx.iter().map(|&k| run.t[k]).collect(),
                signals,
                samples: run.t.len(),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thinning_keeps_both_ends_and_the_bound() {
        for len in [0, 1, 2, MAX_SAMPLES, MAX_SAMPLES + 1, 10_001, 123_457] {
            let idx = kept(len);
            assert!(idx.len() <= MAX_SAMPLES, "{len}: {}", idx.len());
            if len > 0 {
                assert_eq!((idx[0], *idx.last().unwrap()), (0, len - 1));
            }
            assert!(idx.windows(2).all(|w| w[0] < w[1]));
        }
        assert_eq!(kept(MAX_SAMPLES).len(), MAX_SAMPLES);
    }
}
