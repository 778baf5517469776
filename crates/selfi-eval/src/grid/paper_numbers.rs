//! The paper's own numbers (real robot), shown beside a grid's measurements.
//!
//! From "SELFI: Autonomous Self-Improvement with Reinforcement Learning for
//! Social Navigation": Table I (means over its three environments, five
//! evaluation laps each) and Table II (Environment 1). They are the paper's
//! measurements on a real robot, not reproductions; a report prints them as
//! such.

/// A paper row a grid method can be compared with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperRow {
    /// Key a grid method names in `paper` (or its `run`).
    pub key: &'static str,
    /// The row's name in the paper.
    pub label: &'static str,
    /// Table I values in [`TABLE_I_METRICS`] order, if the row is in Table I.
    pub table_i: Option<[f64; 8]>,
    /// Table II values in [`TABLE_II_METRICS`] order, if the row is in Table II.
    pub table_ii: Option<[f64; 5]>,
}

/// Columns of Table I.
pub const TABLE_I_METRICS: [&str; 8] = ["IDV", "NCO", "UFS", "CP", "CO", "Int", "SPL", "STL"];
/// Columns of Table II.
pub const TABLE_II_METRICS: [&str; 5] = ["IDV", "CP", "Int", "SPL", "STL"];

/// Every row of the paper's Tables I and II.
pub const PAPER_ROWS: [PaperRow; 8] = [
    PaperRow {
        key: "sampling",
        label: "Sampling-based motion planning*",
        table_i: Some([21.512, 11.633, 10.212, 1.333, 3.333, 0.733, 0.808, 0.652]),
        table_ii: Some([23.909, 1.800, 0.400, 0.839, 0.678]),
    },
    PaperRow {
        key: "td3",
        label: "TD3+BC -> TD3",
        table_i: None,
        table_ii: Some([34.632, 0.800, 6.600, 0.773, 0.383]),
    },
    PaperRow {
        key: "fastrlap",
        label: "FastRLAP",
        table_i: None,
        table_ii: Some([43.623, 2.000, 10.000, 0.702, 0.306]),
    },
    PaperRow {
        key: "residual-rl",
        label: "Residual RL",
        table_i: Some([28.731, 12.365, 8.073, 3.200, 4.333, 2.067, 0.817, 0.641]),
        table_ii: Some([21.754, 4.200, 3.000, 0.780, 0.568]),
    },
    PaperRow {
        key: "residual-rl-sacson",
        label: "Residual RL†",
        table_i: None,
        table_ii: Some([39.627, 2.800, 9.400, 0.598, 0.466]),
    },
    PaperRow {
        key: "sacson-ft",
        label: "SACSoN with fine-tuning",
        table_i: Some([18.018, 11.229, 3.578, 0.800, 2.667, 0.733, 0.838, 0.596]),
        table_ii: Some([19.534, 0.200, 1.000, 0.788, 0.549]),
    },
    PaperRow {
        key: "selfi",
        label: "Ours (SELFI)",
        table_i: Some([7.978, 3.938, 3.067, 0.200, 1.400, 0.267, 0.918, 0.739]),
        table_ii: Some([10.712, 0.0, 0.600, 0.932, 0.699]),
    },
    PaperRow {
        key: "selfi-prior-data",
        label: "Ours + prior data",
        table_i: None,
        table_ii: Some([6.610, 0.0, 0.200, 0.900, 0.713]),
    },
];

/// The paper row with `key`.
pub fn paper_row(key: &str) -> Option<&'static PaperRow> {
    PAPER_ROWS.iter().find(|r| r.key == key)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Spot checks against the paper's tables, and the paper's own ordering
    /// claims hold on its numbers (so a transcription slip shows).
    #[test]
    fn the_paper_numbers_are_transcribed_and_keep_the_papers_claims() {
        let ours = paper_row("selfi").unwrap();
        let ft = paper_row("sacson-ft").unwrap();
        let (o, f) = (ours.table_i.unwrap(), ft.table_i.unwrap());
        // "Our method has the best scores for all metrics" (Table I).
        for row in PAPER_ROWS.iter().filter_map(|r| r.table_i) {
            for (k, m) in TABLE_I_METRICS.iter().enumerate() {
                if matches!(*m, "SPL" | "STL") {
                    assert!(o[k] >= row[k], "{m}");
                } else {
                    assert!(o[k] <= row[k], "{m}");
                }
            }
        }
        // "reduces IDV and NCO by more than 50 % against the strongest baseline".
        assert!(o[0] < 0.5 * f[0] && o[1] < 0.5 * f[1]);
        assert_eq!(
            paper_row("selfi-prior-data").unwrap().table_ii.unwrap()[2],
            0.2
        );
        assert!(paper_row("nope").is_none());
    }
}
