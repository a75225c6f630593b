//! Draws a [`Trace`] as SVG with plotters' SVG backend, like the paper's figures
//! (method.md section 9): [`response_svg`] is Fig. 4 (the output with its command, every
//! other state, the rate of every rate-limited state, the input, the tracking error: a panel
//! per signal, a line per run, legend, labelled axes with units) and [`inputs_svg`] is Fig. 3 (the efficiency schedule and every
//! disturbance signal).
//!
//! The plots need far fewer points than a run has: [`Keeper`] is a [`Sink`] that keeps, per
//! run, only the decimated lines it draws (at most [`MAX_POINTS`] + 1 points per line, fewer
//! when a scenario has many runs: [`POINTS_PER_PANEL`]), computed as the samples stream past,
//! so `robc simulate` never holds a run in memory. [`response_svg`] and [`inputs_svg`] draw
//! a whole [`Trace`] through the same keeper.

use plotters::prelude::*;

use crate::diag::Diagnostic;
use crate::sim::{Channel, Row, RunStart, Sink, Stats, Trace};
use std::io;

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
pub const MAX_POINTS: usize = 3000;

/// Most points all runs' lines of one panel keep together: with more than
/// `POINTS_PER_PANEL / MAX_POINTS` runs each run's lines get fewer buckets (at least one),
/// so the plots' memory and the SVG's size do not grow with the number of runs.
pub const POINTS_PER_PANEL: usize = 300_000;

/// The points a run's line may have when the scenario has `runs` runs.
fn points_per_line(runs: usize) -> usize {
    (POINTS_PER_PANEL / runs.max(1)).clamp(3, MAX_POINTS)
}

/// A line decimated as its points stream in: up to `limit` points are kept as they are;
/// a longer line (its length is known beforehand) is cut into `limit / 3` buckets of equal
/// size, of which each keeps its first, lowest and highest point in time order, and the last
/// point is kept too. The same points a decimation of the whole line would keep.
#[derive(Clone, Debug)]
struct Decimated {
    /// 0: keep every point.
    bucket: usize,
    out: Vec<(f64, f64)>,
    /// The current bucket: how many points it has, its first, lowest and highest point
    /// (with their places in it; the first lowest and highest win ties).
    filled: usize,
    first: (f64, f64),
    lo: (usize, (f64, f64)),
    hi: (usize, (f64, f64)),
    last: Option<(f64, f64)>,
}

impl Decimated {
    fn new(count: usize, limit: usize) -> Decimated {
        let bucket = if count <= limit {
            0
        } else {
            count.div_ceil((limit / 3).max(1))
        };
        Decimated {
            bucket,
            out: Vec::with_capacity(count.min(limit + 1)),
            filled: 0,
            first: (0.0, 0.0),
            lo: (0, (0.0, 0.0)),
            hi: (0, (0.0, 0.0)),
            last: None,
        }
    }

    fn push(&mut self, p: (f64, f64)) {
        if self.bucket == 0 {
            self.out.push(p);
            return;
        }
        self.last = Some(p);
        if self.filled == 0 {
            self.first = p;
            self.lo = (0, p);
            self.hi = (0, p);
        } else {
            if p.1 < self.lo.1.1 {
                self.lo = (self.filled, p);
            }
            if p.1 > self.hi.1.1 {
                self.hi = (self.filled, p);
            }
        }
        self.filled += 1;
        if self.filled == self.bucket {
            self.close_bucket();
        }
    }

    fn close_bucket(&mut self) {
        let mut idx = [(0, self.first), self.lo, self.hi];
        idx.sort_unstable_by_key(|&(i, _)| i);
        let mut prev = usize::MAX;
        for (i, p) in idx {
            if i != prev {
                self.out.push(p);
                prev = i;
            }
        }
        self.filled = 0;
    }

    fn finish(mut self) -> Vec<(f64, f64)> {
        if self.bucket > 0 {
            if self.filled > 0 {
                self.close_bucket();
            }
            if let (Some(last), Some(end)) = (self.out.last(), self.last)
                && *last != end
            {
                self.out.push(end);
            }
        }
        self.out
    }
}

/// A whole line decimated at once ([`Decimated`]).
#[cfg(test)]
fn series(t: &[f64], v: &[f64]) -> Vec<(f64, f64)> {
    let mut d = Decimated::new(t.len().min(v.len()), MAX_POINTS);
    for p in t.iter().copied().zip(v.iter().copied()) {
        d.push(p);
    }
    d.finish()
}

/// The rate of a signal as its samples stream in, for drawing: central differences inside,
/// one-sided at the ends (second order on a uniform grid; the exact peaks are in
/// [`crate::sim::limits`]). The rate at a sample is known once the next one is in.
#[derive(Clone, Debug, Default)]
struct Rate {
    prev: Option<(f64, f64)>,
    cur: Option<(f64, f64)>,
}

impl Rate {
    fn slope(a: (f64, f64), b: (f64, f64)) -> f64 {
        if b.0 > a.0 {
            (b.1 - a.1) / (b.0 - a.0)
        } else {
            0.0
        }
    }

    /// The next sample; gives the previous sample's (t, rate).
    fn push(&mut self, p: (f64, f64)) -> Option<(f64, f64)> {
        let out = self
            .cur
            .map(|c| (c.0, Rate::slope(self.prev.unwrap_or(c), p)));
        self.prev = self.cur;
        self.cur = Some(p);
        out
    }

    /// The last sample's (t, rate): one-sided, 0 for a single sample.
    fn finish(&self) -> Option<(f64, f64)> {
        self.cur.map(|c| match self.prev {
            Some(a) => (c.0, Rate::slope(a, c)),
            None => (c.0, 0.0),
        })
    }
}

/// The lines one run contributes to the plots.
#[derive(Clone, Debug)]
struct KeptRun<L> {
    label: String,
    /// The output (the state, or reference + error for an output expression).
    output: L,
    /// Every state's line (the output state's stays empty: indices stay the states').
    states: Vec<L>,
    /// The rate of each state in [`Trace::rate_limited`], in that order.
    rates: Vec<L>,
    input: L,
    error: L,
    /// The first run only (identical in every run): the reference, the efficiency and the
    /// disturbances.
    reference: Option<L>,
    efficiency: Option<L>,
    disturbances: Vec<L>,
}

impl<L> KeptRun<L> {
    fn map<M>(self, mut f: impl FnMut(L) -> M) -> KeptRun<M> {
        KeptRun {
            label: self.label,
            output: f(self.output),
            states: self.states.into_iter().map(&mut f).collect(),
            rates: self.rates.into_iter().map(&mut f).collect(),
            input: f(self.input),
            error: f(self.error),
            reference: self.reference.map(&mut f),
            efficiency: self.efficiency.map(&mut f),
            disturbances: self.disturbances.into_iter().map(&mut f).collect(),
        }
    }
}

/// Keeps what the plots of a scenario draw while its samples stream past (a [`Sink`]):
/// the decimated lines of every run, at most `points_per_line` + 1 points each, and the
/// rate estimators' last two samples. Its memory is bounded by the number of runs and
/// lines, never by the number of samples.
#[derive(Clone, Debug)]
pub struct Keeper {
    /// The scenario's channels (no runs).
    outline: Trace,
    runs: Vec<KeptRun<Vec<(f64, f64)>>>,
    /// The run being received, and its rate estimators.
    current: Option<(KeptRun<Decimated>, Vec<Rate>)>,
}

impl Keeper {
    /// A keeper for the scenario `trace` outlines (its runs are not looked at).
    pub fn new(trace: &Trace) -> Keeper {
        Keeper {
            outline: Trace {
                runs: Vec::new(),
                ..trace.clone()
            },
            runs: Vec::new(),
            current: None,
        }
    }

    /// Fig. 4 of the runs received.
    pub fn response_svg(&self) -> Result<String, Diagnostic> {
        response(&self.outline, &self.runs)
    }

    /// Fig. 3 of the runs received.
    pub fn inputs_svg(&self) -> Result<String, Diagnostic> {
        inputs(&self.outline, &self.runs)
    }

    /// The most points any kept line has: bounded by [`MAX_POINTS`] + 1 whatever the
    /// runs' length (the memory test of `robc simulate`).
    pub fn max_line_points(&self) -> usize {
        let mut most = 0;
        for r in &self.runs {
            let r = r.clone().map(|l| l.len());
            let lines = [r.output, r.input, r.error]
                .into_iter()
                .chain(r.states)
                .chain(r.rates)
                .chain(r.reference)
                .chain(r.efficiency)
                .chain(r.disturbances);
            most = lines.fold(most, usize::max);
        }
        most
    }

    fn close_run(&mut self) {
        if let Some((mut run, rates)) = self.current.take() {
            for (line, rate) in run.rates.iter_mut().zip(&rates) {
                if let Some(p) = rate.finish() {
                    line.push(p);
                }
            }
            self.runs.push(run.map(Decimated::finish));
        }
    }
}

impl Sink for Keeper {
    fn begin_run(&mut self, run: &RunStart<'_>) -> io::Result<()> {
        // A run that ended without `end_run` failed: its lines are not drawn.
        self.current = None;
        let limit = points_per_line(run.runs);
        let line = || Decimated::new(run.samples, limit);
        let first = self.runs.is_empty();
        let o = &self.outline;
        let kept = KeptRun {
            label: run.label.to_string(),
            output: line(),
            states: o.states.iter().map(|_| line()).collect(),
            rates: o.rate_limited.iter().map(|_| line()).collect(),
            input: line(),
            error: line(),
            reference: first.then(line),
            efficiency: first.then(line),
            disturbances: if first {
                o.disturbances.iter().map(|_| line()).collect()
            } else {
                Vec::new()
            },
        };
        let rates = vec![Rate::default(); o.rate_limited.len()];
        self.current = Some((kept, rates));
        Ok(())
    }

    fn row(&mut self, row: &Row<'_>) -> io::Result<()> {
        let Some((run, rates)) = &mut self.current else {
            return Ok(());
        };
        let t = row.t;
        let state = |i: usize| row.x.get(i).copied().unwrap_or(f64::NAN);
        let y = match self.outline.output_state {
            Some(s) => state(s),
            None => row.reference + row.error,
        };
        run.output.push((t, y));
        for (i, line) in run.states.iter_mut().enumerate() {
            // The output state is drawn as the output; its own line would be unused.
            if Some(i) != self.outline.output_state {
                line.push((t, state(i)));
            }
        }
        for ((line, rate), &s) in run
            .rates
            .iter_mut()
            .zip(rates.iter_mut())
            .zip(&self.outline.rate_limited)
        {
            if let Some(p) = rate.push((t, state(s))) {
                line.push(p);
            }
        }
        run.input.push((t, row.u));
        run.error.push((t, row.error));
        if let Some(line) = &mut run.reference {
            line.push((t, row.reference));
        }
        if let Some(line) = &mut run.efficiency {
            line.push((t, row.efficiency));
        }
        for (j, line) in run.disturbances.iter_mut().enumerate() {
            line.push((t, row.w.get(j).copied().unwrap_or(f64::NAN)));
        }
        Ok(())
    }

    fn end_run(&mut self, _stats: &Stats) -> io::Result<()> {
        self.close_run();
        Ok(())
    }
}

/// A trace's runs through a [`Keeper`].
fn keep(trace: &Trace) -> Keeper {
    let mut keeper = Keeper::new(trace);
    // The keeper itself never fails.
    let _ = crate::sim::replay(trace, &mut keeper);
    keeper
}

fn plot_error(e: impl std::fmt::Display) -> Diagnostic {
    Diagnostic::error("E0504", format!("drawing the plot failed: {e}"))
}

/// Fig. 4: the closed-loop response of every run.
pub fn response_svg(trace: &Trace) -> Result<String, Diagnostic> {
    keep(trace).response_svg()
}

/// Fig. 3: the efficiency schedule and the disturbance signals (identical in every run, so
/// drawn from the first run).
pub fn inputs_svg(trace: &Trace) -> Result<String, Diagnostic> {
    keep(trace).inputs_svg()
}

type Kept = KeptRun<Vec<(f64, f64)>>;

fn response(trace: &Trace, runs: &[Kept]) -> Result<String, Diagnostic> {
    let mut panels = Vec::new();
    // The output with its command.
    let mut lines = Vec::new();
    if let Some(reference) = runs.first().and_then(|r| r.reference.as_ref()) {
        lines.push((format!("{}_ref", trace.output.name), 0, reference.clone()));
    }
    for (i, run) in runs.iter().enumerate() {
        lines.push((run.label.clone(), i + 1, run.output.clone()));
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
            lines: per_run(runs, |r| r.states.get(s)),
        });
    }
    for (k, &s) in trace.rate_limited.iter().enumerate() {
        let Some(ch) = trace.states.get(s) else {
            continue;
        };
        panels.push(Panel {
            title: format!("rate of {}", ch.name),
            y_label: axis_label(&Channel {
                name: format!("{} rate", ch.name),
                unit: ch.unit.as_ref().map(|u| format!("{u}/s")),
            }),
            lines: per_run(runs, |r| r.rates.get(k)),
        });
    }
    panels.push(Panel {
        title: format!("input {}", trace.input.name),
        y_label: axis_label(&trace.input),
        lines: per_run(runs, |r| Some(&r.input)),
    });
    let unit = trace.output.unit.clone();
    panels.push(Panel {
        title: "tracking error".into(),
        y_label: axis_label(&Channel {
            name: format!("e = {} - {}_ref", trace.output.name, trace.output.name),
            unit,
        }),
        lines: per_run(runs, |r| Some(&r.error)),
    });
    draw(trace, "response", &panels)
}

fn inputs(trace: &Trace, runs: &[Kept]) -> Result<String, Diagnostic> {
    let mut panels = Vec::new();
    if let Some(run) = runs.first() {
        if let Some(eta) = &run.efficiency {
            panels.push(Panel {
                title: format!("{} efficiency", trace.input.name),
                y_label: "efficiency [-]".into(),
                lines: vec![("eta".into(), 1, eta.clone())],
            });
        }
        for (ch, line) in trace.disturbances.iter().zip(&run.disturbances) {
            panels.push(Panel {
                title: format!("disturbance {}", ch.name),
                y_label: axis_label(ch),
                lines: vec![(ch.name.clone(), 1, line.clone())],
            });
        }
    }
    draw(trace, "efficiency and disturbances", &panels)
}

fn per_run(runs: &[Kept], get: impl Fn(&Kept) -> Option<&Vec<(f64, f64)>>) -> Vec<Line> {
    runs.iter()
        .enumerate()
        .map(|(i, r)| {
            let pts = get(r).cloned().unwrap_or_default();
            (r.label.clone(), i + 1, pts)
        })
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The decimation of a whole line as it was before streaming: the streamed one must
    /// keep exactly these points, so plots stay byte-identical.
    fn whole_line(t: &[f64], v: &[f64]) -> Vec<(f64, f64)> {
        let pts: Vec<(f64, f64)> = t.iter().copied().zip(v.iter().copied()).collect();
        if pts.len() <= MAX_POINTS {
            return pts;
        }
        let size = pts.len().div_ceil(MAX_POINTS / 3);
        let mut out = Vec::new();
        for chunk in pts.chunks(size) {
            let (mut lo, mut hi) = (0, 0);
            for (i, p) in chunk.iter().enumerate() {
                if p.1 < chunk[lo].1 {
                    lo = i;
                }
                if p.1 > chunk[hi].1 {
                    hi = i;
                }
            }
            let mut idx = [0, lo, hi];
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

    /// The rate as it was computed on a whole line.
    fn whole_rate(t: &[f64], v: &[f64]) -> Vec<f64> {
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

    #[test]
    fn streamed_decimation_and_rate_keep_the_whole_line_points() {
        let mut rng = crate::sim::core::SplitMix64::new(3);
        for len in [0, 1, 2, 5, 2999, 3000, 3001, 3002, 4000, 10_001, 99_999] {
            let t: Vec<f64> = (0..len).map(|k| k as f64 * 1e-3).collect();
            // Plateaus (ties), spikes and a NaN: the comparisons must agree on all.
            let v: Vec<f64> = (0..len)
                .map(|k| match k % 97 {
                    0..=9 => 1.0,
                    50 => f64::NAN,
                    _ => (rng.next_open01() * 8.0).floor(),
                })
                .collect();
            assert_eq!(series(&t, &v).len(), whole_line(&t, &v).len(), "{len}");
            let same = |a: &[(f64, f64)], b: &[(f64, f64)]| {
                a.len() == b.len()
                    && a.iter().zip(b).all(|(p, q)| {
                        p.0.to_bits() == q.0.to_bits() && p.1.to_bits() == q.1.to_bits()
                    })
            };
            assert!(same(&series(&t, &v), &whole_line(&t, &v)), "{len}");
            let mut rate = Rate::default();
            let mut streamed: Vec<f64> = t
                .iter()
                .zip(&v)
                .filter_map(|(&t, &v)| rate.push((t, v)).map(|p| p.1))
                .collect();
            streamed.extend(rate.finish().map(|p| p.1));
            let whole = whole_rate(&t, &v);
            assert_eq!(streamed.len(), whole.len());
            assert!(
                streamed
                    .iter()
                    .zip(&whole)
                    .all(|(a, b)| a.to_bits() == b.to_bits()),
                "{len}"
            );
        }
    }

    #[test]
    fn many_runs_share_one_panel_budget() {
        for runs in [1, 3, 100, 101, 2500, 100_000] {
            let per = points_per_line(runs);
            assert!((3..=MAX_POINTS).contains(&per));
            // Up to 100 runs draw at full resolution (every example), more share the budget
            // (one bucket of first, lowest and highest point, plus the end, at the least).
            if runs <= POINTS_PER_PANEL / MAX_POINTS {
                assert_eq!(per, MAX_POINTS);
            } else {
                assert!(runs * (per + 1) <= POINTS_PER_PANEL + 4 * runs, "{runs}");
            }
        }
    }
}
