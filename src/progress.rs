//! Progress on stderr for the long steps (indicatif), silent when disabled or when stderr is not
//! a terminal: a stage spinner, and during free-form thickening one bar per candidate.

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::time::Duration;

/// A stage spinner, with room for per-candidate bars below it.
pub struct Progress {
    multi: Option<MultiProgress>,
    bar: Option<ProgressBar>,
}

impl Progress {
    /// A spinner when `enabled` (hidden automatically when stderr is not a terminal).
    pub fn new(enabled: bool) -> Progress {
        if !enabled {
            return Progress { multi: None, bar: None };
        }
        let multi = MultiProgress::with_draw_target(ProgressDrawTarget::stderr());
        let b = multi.add(ProgressBar::new_spinner());
        b.set_style(ProgressStyle::with_template("{spinner} [{elapsed}] {msg}").expect("valid template"));
        b.enable_steady_tick(Duration::from_millis(120));
        Progress { multi: Some(multi), bar: Some(b) }
    }

    /// Announces the stage now running.
    pub fn stage(&self, name: &str) {
        if let Some(b) = &self.bar {
            b.set_message(name.to_string());
        }
    }

    /// One bar per candidate (`count` of them, `steps` long each), labelled `what`; hidden when
    /// progress is off. The bars disappear when the returned value is dropped.
    pub fn candidates(&self, count: usize, steps: u64, what: &str) -> CandidateBars {
        let Some(multi) = &self.multi else {
            return CandidateBars { multi: None, bars: Vec::new() };
        };
        let style = ProgressStyle::with_template("  {prefix} [{bar:20}] {pos}/{len} {msg} ({elapsed})")
            .expect("valid template")
            .progress_chars("=> ");
        let bars = (0..count)
            .map(|i| {
                let b = multi.add(ProgressBar::new(steps));
                b.set_style(style.clone());
                b.set_prefix(format!("{what} {}/{count}", i + 1));
                b.set_message("waiting");
                b
            })
            .collect();
        CandidateBars { multi: Some(multi.clone()), bars }
    }

    /// Clears the spinner.
    pub fn done(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.done();
    }
}

/// Per-candidate progress bars (see [`Progress::candidates`]); every method is a no-op when
/// progress is off.
pub struct CandidateBars {
    multi: Option<MultiProgress>,
    bars: Vec<ProgressBar>,
}

impl CandidateBars {
    /// Candidate `i` starts step `position` (from 0), named `label`.
    pub fn step(&self, i: usize, position: u64, label: &str) {
        if let Some(b) = self.bars.get(i) {
            b.set_position(position);
            b.set_message(label.to_string());
        }
    }

    /// Candidate `i` is done, with `outcome` shown until the bars are cleared.
    pub fn finish(&self, i: usize, outcome: &str) {
        if let Some(b) = self.bars.get(i) {
            b.set_position(b.length().unwrap_or(0));
            b.finish_with_message(outcome.to_string());
        }
    }
}

impl Drop for CandidateBars {
    fn drop(&mut self) {
        if let Some(m) = &self.multi {
            for b in &self.bars {
                b.finish_and_clear();
                m.remove(b);
            }
        }
    }
}

/// This process's peak resident memory (VmHWM), kB; 0 where /proc is not there (for the
/// benchmarks and the `AUTOCONNECT_TRACE` lines).
pub fn peak_rss_kb() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| l.split_whitespace().nth(1)?.parse().ok()))
        .unwrap_or(0)
}
