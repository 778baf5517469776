//! The benchmark entry point runs and reports every column (tiny preset, one run).

use selfi_learn::learn_bench::{LearnBenchConfig, run_learn_bench};
use selfi_learn::{ActorOutput, NetworkPreset, cpu_device};

#[test]
fn tiny_bench_reports_positive_timings() {
    let bench = LearnBenchConfig {
        presets: vec![NetworkPreset::Tiny],
        output: ActorOutput::Sequence,
        inference_runs: 2,
        train_batch: 4,
        train_runs: 1,
    };
    let report = run_learn_bench(&bench, &cpu_device());
    let row = &report.rows[0];
    assert_eq!(row.name, "tiny");
    assert_eq!(row.input_size, 16);
    assert!(row.inference.median_ms > 0.0 && row.train_step.median_ms > 0.0);
    assert!(row.samples_per_s() > 0.0);
    let table = report.to_string();
    assert!(
        table.lines().nth(2).unwrap().starts_with("| tiny | 16 |"),
        "{table}"
    );
}
