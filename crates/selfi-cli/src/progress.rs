//! Progress bars for long work (indicatif on stderr).

use indicatif::{ProgressBar, ProgressStyle};
use selfi_eval::EvalProgress;

/// A progress bar for an evaluation of `laps` laps: one tick per 1 % of a lap.
pub fn eval_bar(laps: usize) -> ProgressBar {
    let bar = ProgressBar::new((laps * 100) as u64);
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:30} {msg}")
            .expect("valid template"),
    );
    bar.set_message("recording the topological map");
    bar
}

/// Update `bar` from an evaluation progress event.
pub fn on_eval_progress(bar: &ProgressBar, p: EvalProgress) {
    match p {
        EvalProgress::Mapping => bar.set_message("recording the topological map"),
        EvalProgress::Episode(e) => {
            bar.set_position((e.laps as f32 * 100.0 + e.lap_fraction * 100.0) as u64);
            bar.set_message(format!(
                "lap {} ({:.0}%), robot time {:.0} s, {} interventions",
                e.laps + 1,
                e.lap_fraction * 100.0,
                e.time,
                e.interventions
            ));
        }
        EvalProgress::Counterfactual(s, n) => bar.set_message(format!(
            "counterfactual crowd without the robot: step {s}/{n}"
        )),
        EvalProgress::Scoring => bar.set_message("scoring"),
    }
}
