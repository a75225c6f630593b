//! Draws a [`Trace`] as SVG with plotters' SVG backend, like the paper's figures
//! (method.md section 9): [`response_svg`] is Fig. 4 (the output with its command, every
//! other state, the rate of every rate-limited state, the input, the tracking error: a panel
//! per signal, a line per run, legend, labelled axes with units) and [`inputs_svg`] is Fig. 3 (the efficiency schedule and every
//! disturbance signal).

use plotters::prelude::*;

use crate::diag::Diagnostic;
use crate::sim::{Channel, Trace};

const WIDTH: u32 = 900;
const PANEL_HEIGHT: u32 = 230;

/// One line of a panel: legend label, colour index, points.
type Line = (String, usize, Vec<(f64, f64)>);

/// One panel: a caption, a y-axis label and its lines.
struct Panel {
    title: String,
    y_label: String,
    lines: Vec<Line>,
}

fn axis_label(c: &Channel) -> String {
    match &c.unit {
        Some(u) => format!("{} [{u}]", c.name),
        None => c.name.clone(),
    }
}

/// Most points a line is drawn with; longer traces keep each bucket's first, minimum and
/// maximum point, so peaks survive and the SVG stays small.
const MAX_POINTS: usize = 3000;

fn series(t: &[f64], v: &[f64]) -> Vec<(f64, f64)> {
    let pts: Vec<(f64, f64)> = t.iter().copied().zip(v.iter().copied()).collect();
    if pts.len() <= MAX_POINTS {
        return pts;
    }
    let buckets = MAX_POINTS / 3;
    let size = pts.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(MAX_POINTS + 1);
    for chunk in pts.chunks(size) {
        let first = 0;
        let (mut lo, mut hi) = (0, 0);
        for (i, p) in chunk.iter().enumerate() {
            if p.1 < chunk[lo].1 {
                lo = i;
            }
            if p.1 > chunk[hi].1 {
                hi = i;
            }
        }
        let mut idx = [first, lo, hi];
        idx.sort_unstable();
        let mut prev = usize::MAX;
        for i in idx {
            if i != prev {
                out.push(chunk[i]);
                prev = i;
            }
        }
    }
    if let (Some(last), Some(end)) = (out.last(), pts.last())
        && last != end
    {
        out.push(*end);
    }
    out
}

/// The rate of a sampled signal for drawing: central differences inside, one-sided at the
/// ends (second order on a uniform grid; the exact peaks are in [`crate::sim::limits`]).
fn rate(t: &[f64], v: &[f64]) -> Vec<f64> {
    let m = t.len().min(v.len());
    (0..m)
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(m - 1));
            if b > a && t[b] > t[a] {
                (v[b] - v[a]) / (t[b] - t[a])
            } else {
                0.0
            }
        })
        .collect()
}

fn plot_error(e: impl std::fmt::Display) -> Diagnostic {
    Diagnostic::error("E0504", format!("drawing the plot failed: {e}"))
}

/// Fig. 4: the closed-loop response of every run.
pub fn response_svg(trace: &Trace) -> Result<String, Diagnostic> {
    let mut panels = Vec::new();
    // The output with its command.
    let mut lines = Vec::new();
    if let Some(first) = trace.runs.first() {
        lines.push((
            format!("{}_ref", trace.output.name),
            0,
            series(&first.t, &first.reference),
        ));
    }
    for (i, run) in trace.runs.iter().enumerate() {
        let y: Vec<f64> = match trace.output_state {
            Some(s) => run.states[s].clone(),
            None => run
                .reference
                .iter()
                .zip(&run.error)
                .map(|(r, e)| r + e)
                .collect(),
        };
        lines.push((run.label.clone(), i + 1, series(&run.t, &y)));
    }
    panels.push(Panel {
        title: format!("{} and its command", trace.output.name),
        y_label: axis_label(&trace.output),
        lines,
    });
    for (s, ch) in trace.states.iter().enumerate() {
        if Some(s) == trace.output_state {
            continue;
        }
        panels.push(Panel {
            title: format!("state {}", ch.name),
            y_label: axis_label(ch),
            lines: per_run(trace, |r| &r.states[s]),
        });
    }
    for &s in &trace.rate_limited {
        let Some(ch) = trace.states.get(s) else {
            continue;
        };
        panels.push(Panel {
            title: format!("rate of {}", ch.name),
            y_label: axis_label(&Channel {
                name: format!("{} rate", ch.name),
                unit: ch.unit.as_ref().map(|u| format!("{u}/s")),
            }),
            lines: trace
                .runs
                .iter()
                .enumerate()
                .map(|(i, r)| {
                    (
                        r.label.clone(),
                        i + 1,
                        series(&r.t, &rate(&r.t, &r.states[s])),
                    )
                })
                .collect(),
        });
    }
    panels.push(Panel {
        title: format!("input {}", trace.input.name),
        y_label: axis_label(&trace.input),
        lines: per_run(trace, |r| &r.input),
    });
    let unit = trace.output.unit.clone();
    panels.push(Panel {
        title: "tracking error".into(),
        y_label: axis_label(&Channel {
            name: format!("e = {} - {}_ref", trace.output.name, trace.output.name),
            unit,
        }),
        lines: per_run(trace, |r| &r.error),
    });
    draw(trace, "response", &panels)
}

/// Fig. 3: the efficiency schedule and the disturbance signals (identical in every run, so
/// drawn from the first run).
pub fn inputs_svg(trace: &Trace) -> Result<String, Diagnostic> {
    let mut panels = Vec::new();
    if let Some(run) = trace.runs.first() {
        panels.push(Panel {
            title: format!("{} efficiency", trace.input.name),
            y_label: "efficiency [-]".into(),
            lines: vec![("eta".into(), 1, series(&run.t, &run.efficiency))],
        });
        for (j, ch) in trace.disturbances.iter().enumerate() {
            panels.push(Panel {
                title: format!("disturbance {}", ch.name),
                y_label: axis_label(ch),
                lines: vec![(ch.name.clone(), 1, series(&run.t, &run.disturbances[j]))],
            });
        }
    }
    draw(trace, "efficiency and disturbances", &panels)
}

fn per_run(trace: &Trace, get: impl Fn(&crate::sim::RunTrace) -> &Vec<f64>) -> Vec<Line> {
    trace
        .runs
        .iter()
        .enumerate()
        .map(|(i, r)| (r.label.clone(), i + 1, series(&r.t, get(r))))
        .collect()
}

fn colour(i: usize) -> RGBColor {
    const COLOURS: [RGBColor; 8] = [
        RGBColor(0, 0, 0),
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(255, 127, 14),
        RGBColor(140, 86, 75),
        RGBColor(23, 190, 207),
    ];
    COLOURS[i % COLOURS.len()]
}

fn draw(trace: &Trace, what: &str, panels: &[Panel]) -> Result<String, Diagnostic> {
    let mut svg = String::new();
    let height = PANEL_HEIGHT * panels.len().max(1) as u32 + 40;
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, height)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        let title = match &trace.title {
            Some(t) => format!("{} / {} ({what}): {t}", trace.model, trace.scenario),
            None => format!("{} / {} ({what})", trace.model, trace.scenario),
        };
        let root = root
            .titled(&title, ("sans-serif", 18))
            .map_err(plot_error)?;
        let areas = root.split_evenly((panels.len().max(1), 1));
        for (panel, area) in panels.iter().zip(areas.iter()) {
            draw_panel(panel, area)?;
        }
        root.present().map_err(plot_error)?;
    }
    Ok(svg)
}

fn draw_panel(
    panel: &Panel,
    area: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
) -> Result<(), Diagnostic> {
    let (mut t0, mut t1) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY);
    for (_, _, pts) in &panel.lines {
        for &(t, y) in pts {
            if t.is_finite() && y.is_finite() {
                t0 = t0.min(t);
                t1 = t1.max(t);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
        }
    }
    if t0 >= t1 {
        (t0, t1) = (0.0, 1.0);
    }
    if y0 > y1 {
        (y0, y1) = (-1.0, 1.0);
    }
    let pad = if y1 - y0 > 0.0 {
        0.08 * (y1 - y0)
    } else {
        0.5 * y0.abs().max(1.0)
    };
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 14))
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(70)
        .build_cartesian_2d(t0..t1, (y0 - pad)..(y1 + pad))
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc(panel.y_label.as_str())
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(plot_error)?;
    // Data lines are 2 px wide, legend samples and axes 1 px.
    for (label, c, pts) in &panel.lines {
        let col = colour(*c);
        let style = col.stroke_width(2);
        let s = chart
            .draw_series(LineSeries::new(pts.iter().copied(), style))
            .map_err(plot_error)?;
        s.label(label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], col));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(plot_error)?;
    Ok(())
}
