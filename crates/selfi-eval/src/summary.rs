//! Aggregation of metric rows: mean, standard deviation and 95 % confidence
//! interval per metric, over laps, and over seeds by aggregating summaries.
//!
//! Any row type that lists named values ([`MetricRow`]) can be aggregated;
//! [`crate::LapMetrics`] is one, and so is [`Summary`] itself (its means), so
//! a summary over seeds is `Summary::of(&per_seed_summaries)`. Missing values
//! (`None`, e.g. the minimum pedestrian distance of a lap without
//! pedestrians) are left out of their metric only; `n` says how many values
//! each statistic used. The standard deviation is the sample standard
//! deviation (divisor `n - 1`), absent for `n < 2`; `ci95` is the half-width
//! `t_{0.975, n-1} s / sqrt(n)` of Student's 95 % interval of the mean.

use serde::{Deserialize, Serialize};

/// A row of named metric values.
pub trait MetricRow {
    /// `(name, value)` pairs in display order; `None` for a missing value.
    fn metric_values(&self) -> Vec<(String, Option<f64>)>;
}

/// Statistics of one metric over the rows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetricStat {
    /// Metric name.
    pub name: String,
    /// Number of rows with a value.
    pub n: usize,
    /// Mean; `None` when `n = 0`.
    pub mean: Option<f64>,
    /// Sample standard deviation; `None` when `n < 2`.
    pub std: Option<f64>,
    /// Half-width of the 95 % confidence interval of the mean; `None` when `n < 2`.
    pub ci95: Option<f64>,
    /// Smallest value; `None` when `n = 0`.
    pub min: Option<f64>,
    /// Largest value; `None` when `n = 0`.
    pub max: Option<f64>,
}

impl MetricStat {
    /// Statistics of `values`.
    pub fn of(name: impl Into<String>, values: &[f64]) -> Self {
        let n = values.len();
        let mean = (n > 0).then(|| values.iter().sum::<f64>() / n as f64);
        let std = mean.filter(|_| n >= 2).map(|m| {
            let ss: f64 = values.iter().map(|v| (v - m) * (v - m)).sum();
            (ss / (n - 1) as f64).sqrt()
        });
        Self {
            name: name.into(),
            n,
            mean,
            std,
            ci95: std.map(|s| student_t_975(n - 1) * s / (n as f64).sqrt()),
            min: values.iter().copied().reduce(f64::min),
            max: values.iter().copied().reduce(f64::max),
        }
    }
}

/// Statistics of every metric over a list of rows.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Summary {
    /// Number of rows aggregated.
    pub count: usize,
    /// One entry per metric, in the rows' order of first appearance.
    pub metrics: Vec<MetricStat>,
}

impl Summary {
    /// Aggregate `rows`.
    pub fn of<T: MetricRow>(rows: &[T]) -> Self {
        let mut names: Vec<String> = Vec::new();
        let mut values: Vec<Vec<f64>> = Vec::new();
        for row in rows {
            for (name, value) in row.metric_values() {
                let i = match names.iter().position(|n| *n == name) {
                    Some(i) => i,
                    None => {
                        names.push(name);
                        values.push(Vec::new());
                        names.len() - 1
                    }
                };
                if let Some(v) = value.filter(|v| v.is_finite()) {
                    values[i].push(v);
                }
            }
        }
        Self {
            count: rows.len(),
            metrics: names
                .into_iter()
                .zip(values)
                .map(|(n, v)| MetricStat::of(n, &v))
                .collect(),
        }
    }

    /// Statistics of metric `name`.
    pub fn get(&self, name: &str) -> Option<&MetricStat> {
        self.metrics.iter().find(|m| m.name == name)
    }

    /// Mean of metric `name`.
    pub fn mean(&self, name: &str) -> Option<f64> {
        self.get(name).and_then(|m| m.mean)
    }
}

impl MetricRow for Summary {
    /// The means: aggregating summaries gives statistics over their means.
    fn metric_values(&self) -> Vec<(String, Option<f64>)> {
        self.metrics
            .iter()
            .map(|m| (m.name.clone(), m.mean))
            .collect()
    }
}

/// Two-sided 95 % quantile `t_{0.975}` of Student's t with `df` degrees of freedom.
fn student_t_975(df: usize) -> f64 {
    const TABLE: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match df {
        0 => f64::INFINITY,
        1..=30 => TABLE[df - 1],
        // Within 0.003 of the exact quantile for df > 30.
        _ => 1.96 + 2.4 / df as f64,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    struct Row(f64, Option<f64>);

    impl MetricRow for Row {
        fn metric_values(&self) -> Vec<(String, Option<f64>)> {
            vec![("a".to_owned(), Some(self.0)), ("b".to_owned(), self.1)]
        }
    }

    #[test]
    fn mean_std_ci_by_hand() {
        let rows = [
            Row(1.0, Some(5.0)),
            Row(2.0, None),
            Row(3.0, Some(7.0)),
            Row(4.0, None),
        ];
        let s = Summary::of(&rows);
        assert_eq!(s.count, 4);
        let a = s.get("a").unwrap();
        assert_eq!(a.n, 4);
        assert_relative_eq!(a.mean.unwrap(), 2.5);
        // Sample variance of 1..4: (2.25 + 0.25 + 0.25 + 2.25) / 3 = 5/3.
        assert_relative_eq!(a.std.unwrap(), (5.0f64 / 3.0).sqrt());
        assert_relative_eq!(a.ci95.unwrap(), 3.182 * (5.0f64 / 3.0).sqrt() / 2.0);
        assert_eq!((a.min, a.max), (Some(1.0), Some(4.0)));
        // Missing values are left out of their metric only.
        let b = s.get("b").unwrap();
        assert_eq!(b.n, 2);
        assert_relative_eq!(b.mean.unwrap(), 6.0);
        assert_relative_eq!(b.std.unwrap(), 2f64.sqrt());
        assert_eq!(
            s.metrics
                .iter()
                .map(|m| m.name.as_str())
                .collect::<Vec<_>>(),
            ["a", "b"]
        );
    }

    #[test]
    fn single_value_has_no_spread_and_empty_has_no_mean() {
        let s = Summary::of(&[Row(3.0, None)]);
        let a = s.get("a").unwrap();
        assert_eq!((a.mean, a.std, a.ci95), (Some(3.0), None, None));
        assert_eq!(s.get("b").unwrap().mean, None);
        let empty = Summary::of::<Row>(&[]);
        assert_eq!(empty.count, 0);
        assert!(empty.metrics.is_empty());
    }

    #[test]
    fn summary_over_seeds_aggregates_the_means() {
        let seed_a = Summary::of(&[Row(1.0, None), Row(3.0, None)]);
        let seed_b = Summary::of(&[Row(5.0, None), Row(7.0, None)]);
        let over = Summary::of(&[seed_a, seed_b]);
        let a = over.get("a").unwrap();
        assert_relative_eq!(a.mean.unwrap(), 4.0);
        // Means 2 and 6: sample std sqrt(8).
        assert_relative_eq!(a.std.unwrap(), 8f64.sqrt());
        assert_eq!(over.mean("b"), None);
    }

    #[test]
    fn t_quantile_is_continuous_past_the_table() {
        assert!((student_t_975(30) - student_t_975(31)).abs() < 0.01);
        assert!((student_t_975(120) - 1.980).abs() < 0.003);
    }
}
