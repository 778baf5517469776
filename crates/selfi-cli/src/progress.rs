//! Progress bars for long work (indicatif on stderr).
//!
//! indicatif draws nothing when stderr is not a terminal (a log file, `nohup`,
//! CI). [`StepProgress`] then prints a plain line every 5 % instead, so a
//! background run's log still says how far it is.

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressStyle};
use selfi_eval::EvalProgress;

/// A step-counting progress bar with a plain-line fallback off a terminal.
pub struct StepProgress {
    bar: ProgressBar,
    total: u64,
    unit: &'static str,
    /// `Some(next position to report)` when stderr is not a terminal.
    plain_next: Option<u64>,
    started: std::time::Instant,
}

impl StepProgress {
    /// A bar to `total` `unit`s (e.g. "steps") drawn with `template`.
    pub fn new(total: u64, unit: &'static str, template: &str) -> Self {
        let bar = ProgressBar::new(total);
        bar.set_style(ProgressStyle::with_template(template).expect("valid template"));
        let plain_next = (!std::io::stderr().is_terminal()).then_some(0);
        Self {
            bar,
            total,
            unit,
            plain_next,
            started: std::time::Instant::now(),
        }
    }

    /// Moves to `position`; `message` is shown on the bar, or printed with
    /// the position on each 5 % off a terminal.
    pub fn update(&mut self, position: u64, message: impl FnOnce() -> String) {
        self.bar.set_position(position);
        match self.plain_next {
            None => self.bar.set_message(message()),
            Some(next) if position >= next => {
                eprintln!(
                    "[{:>6.0} s] {:>3} % ({position}/{} {}): {}",
                    self.started.elapsed().as_secs_f64(),
                    position * 100 / self.total.max(1),
                    self.total,
                    self.unit,
                    message()
                );
                let every = (self.total / 20).max(1);
                self.plain_next = Some((position / every + 1) * every);
            }
            Some(_) => {}
        }
    }

    /// Shows `message` on the bar without moving it (nothing is printed off
    /// a terminal).
    pub fn set_message(&self, message: impl Into<std::borrow::Cow<'static, str>>) {
        if self.plain_next.is_none() {
            self.bar.set_message(message);
        }
    }

    /// Removes the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// A progress bar for `laps` laps: one tick per 1 % of a lap.
pub fn laps_bar(laps: usize) -> StepProgress {
    let bar = StepProgress::new(
        (laps * 100) as u64,
        "hundredths of a lap",
        "{spinner} [{elapsed_precise}] {bar:30} {msg}",
    );
    bar.set_message("recording the topological map");
    bar
}

/// The bar position of `lap_fraction` into lap `laps` (0-based).
pub fn lap_position(laps: usize, lap_fraction: f32) -> u64 {
    (laps as f32 * 100.0 + lap_fraction * 100.0) as u64
}

/// Update `bar` from an evaluation progress event.
pub fn on_eval_progress(bar: &mut StepProgress, p: EvalProgress) {
    match p {
        EvalProgress::Mapping => bar.set_message("recording the topological map"),
        EvalProgress::Episode(e) => {
            bar.update(lap_position(e.laps, e.lap_fraction), || {
                format!(
                    "lap {} ({:.0}%), robot time {:.0} s, {} interventions",
                    e.laps + 1,
                    e.lap_fraction * 100.0,
                    e.time,
                    e.interventions
                )
            });
        }
        EvalProgress::Counterfactual(s, n) => bar.set_message(format!(
            "counterfactual crowd without the robot: step {s}/{n}"
        )),
        EvalProgress::Scoring => bar.set_message("scoring"),
    }
}
