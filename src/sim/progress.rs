//! A text progress bar for long simulations: consumes the fractions reported by
//! [`crate::sim::simulate`] and draws `[#####.....]  45%` on stderr, only when stderr is a
//! terminal and only once the work has taken longer than half a second.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

/// Renders one bar of `width` cells for `fraction` in [0, 1].
pub fn bar(fraction: f64, width: usize) -> String {
    let f = if fraction.is_finite() {
        fraction.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let filled = (f * width as f64).round() as usize;
    format!(
        "[{}{}] {:3.0}%",
        "#".repeat(filled),
        ".".repeat(width - filled),
        100.0 * f
    )
}

/// A progress bar on stderr; silent when stderr is not a terminal.
pub struct ProgressBar {
    start: Instant,
    enabled: bool,
    shown: bool,
    last: f64,
}

impl Default for ProgressBar {
    fn default() -> ProgressBar {
        ProgressBar::new()
    }
}

impl ProgressBar {
    /// A bar whose half-second delay starts now; it draws only if stderr is a terminal.
    pub fn new() -> ProgressBar {
        ProgressBar {
            start: Instant::now(),
            enabled: std::io::stderr().is_terminal(),
            shown: false,
            last: -1.0,
        }
    }
    /// Reports progress; draws when visible and the fraction moved by at least 1%.
    pub fn update(&mut self, fraction: f64) {
        if !self.enabled || self.start.elapsed() < Duration::from_millis(500) {
            return;
        }
        if fraction - self.last < 0.01 && fraction < 1.0 {
            return;
        }
        self.last = fraction;
        self.shown = true;
        let mut err = std::io::stderr();
        // A failing write to the terminal is not worth stopping a simulation for.
        let _ = write!(err, "\r  simulating {}", bar(fraction, 30));
        let _ = err.flush();
    }
    /// Ends the bar's line if one was drawn.
    pub fn finish(&mut self) {
        if self.shown {
            let _ = writeln!(std::io::stderr());
            self.shown = false;
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn bar_renders_fractions() {
        assert_eq!(super::bar(0.0, 4), "[....]   0%");
        assert_eq!(super::bar(0.5, 4), "[##..]  50%");
        assert_eq!(super::bar(2.0, 4), "[####] 100%");
        assert_eq!(super::bar(f64::NAN, 4), "[....]   0%");
    }
}
