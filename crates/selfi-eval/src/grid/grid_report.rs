//! `selfi report GRID_DIR`: the paper's tables, curves, contacts and a
//! verdict per claim, from a grid's run directories alone.
//!
//! What it writes into the output folder:
//!
//! - `report.md`: Table I per scenario and over all scenarios (each seed's
//!   mean over the scenarios, so the interval is still over seeds), Table II
//!   on `env1` (or the first scenario), each with the paper's numbers in an
//!   italic row under the method they belong to, the best mean per column
//!   in bold; contacts by kind, UFS, interventions by trigger and pedestrian
//!   disturbance per method; the interventions per training lap; and a
//!   verdict per paper claim from the paired-by-seed differences;
//! - `table1.csv`, `table2.csv`, `contacts.csv`: the same numbers;
//! - `seeds.csv`: one row per run (scenario, method, seed), every value;
//! - `curves_SCENARIO.svg`: interventions per training lap, mean and a
//!   band of one standard deviation over seeds, one line per method (the
//!   paper's Fig. 5).
//!
//! Every interval is Student's 95 % interval of the mean over seeds, each
//! seed being the mean of its evaluation laps. Cells without a finished run
//! are listed and left out.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::grid_error::GridError;
use super::grid_spec::{Cell, CellKind, GridSpec, cell_finished, scenario_dir_name};
use super::paper_numbers::{PaperRow, TABLE_I_METRICS, TABLE_II_METRICS, paper_row};
use super::run_result::RunResult;
use crate::atomic_write;
use crate::figures::{InterventionCurve, InterventionFigureConfig, render_interventions_svg};
use crate::summary::MetricStat;

/// Metrics where a larger value is better.
const HIGHER_IS_BETTER: [&str; 3] = ["SPL", "STL", "driven_share"];

/// Columns of the contacts table: (key in a run's values, title).
const CONTACT_COLUMNS: [(&str, &str); 12] = [
    ("CO:glass", "glass"),
    ("CO:small_object", "small object"),
    ("CO:thin_legged", "thin-legged"),
    ("CO:furniture", "furniture"),
    ("CO:wall", "wall"),
    ("UFS", "UFS [s]"),
    ("Int:pedestrian_contact", "Int ped. contact"),
    ("Int:stuck_in_contact", "Int stuck in contact"),
    ("Int:stuck", "Int stuck"),
    ("Int:off_route", "Int off route"),
    ("ped_extra_time", "ped. delay [s]"),
    ("ped_delayed_share", "ped. delayed > 1 s"),
];

/// Every finished run of a grid directory.
#[derive(Debug, Clone)]
pub struct GridResults {
    /// The grid's `grid.toml`.
    pub spec: GridSpec,
    /// The grid directory.
    pub grid_dir: PathBuf,
    /// `runs[scenario][method]`: `(seed, result)` in the grid's seed order.
    pub runs: Vec<Vec<Vec<(u64, RunResult)>>>,
    /// Cells without a finished run.
    pub missing: Vec<Cell>,
}

/// A run's values by key: the metrics, `CO:KIND` and `Int:TRIGGER`.
type Values = BTreeMap<String, f64>;

fn values_of(run: &RunResult) -> Values {
    let mut v = run.metrics.clone();
    for (k, n) in &run.contacts_by_kind {
        v.insert(format!("CO:{k}"), *n);
    }
    for (k, n) in &run.interventions_by_cause {
        v.insert(format!("Int:{k}"), *n);
    }
    v
}

impl GridResults {
    /// Reads the grid in `grid_dir`; `progress(done, total)` after each cell.
    ///
    /// # Errors
    ///
    /// [`GridError::Invalid`] if `grid_dir` holds no `grid.toml`; the
    /// errors of [`GridSpec::load`] and [`RunResult::read`].
    pub fn read(
        grid_dir: &Path,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<Self, GridError> {
        let spec_path = grid_dir.join("grid.toml");
        if !spec_path.is_file() {
            return Err(GridError::Invalid {
                path: grid_dir.to_path_buf(),
                reason: "no grid.toml here: not a directory written by `selfi grid`".into(),
            });
        }
        let spec = GridSpec::load(&spec_path)?;
        let mut runs = vec![vec![Vec::new(); spec.methods.len()]; spec.scenarios.len()];
        let mut missing = Vec::new();
        let cells = spec.cells();
        for (i, cell) in cells.iter().enumerate() {
            let dir = spec.run_dir(grid_dir, cell);
            if cell_finished(spec.methods[cell.method].kind(), &dir) {
                runs[cell.scenario][cell.method].push((cell.seed, RunResult::read(&dir)?));
            } else {
                missing.push(cell.clone());
            }
            progress(i + 1, cells.len());
        }
        Ok(Self {
            spec,
            grid_dir: grid_dir.to_path_buf(),
            runs,
            missing,
        })
    }

    /// Per method, `(seed, values)` of one block: a scenario, or (`None`)
    /// every seed's mean over all scenarios (seeds finished in every one).
    fn block(&self, scenario: Option<usize>) -> Vec<Vec<(u64, Values)>> {
        (0..self.spec.methods.len())
            .map(|m| match scenario {
                Some(s) => self.runs[s][m]
                    .iter()
                    .map(|(seed, r)| (*seed, values_of(r)))
                    .collect(),
                None => self
                    .spec
                    .seeds
                    .iter()
                    .filter_map(|&seed| {
                        let per: Vec<Values> = (0..self.spec.scenarios.len())
                            .map(|s| {
                                self.runs[s][m]
                                    .iter()
                                    .find(|(x, _)| *x == seed)
                                    .map(|(_, r)| values_of(r))
                            })
                            .collect::<Option<_>>()?;
                        Some((seed, mean_values(&per)))
                    })
                    .collect(),
            })
            .collect()
    }

    /// The method playing `role` (a paper key, or `sacson` for `run = "eval"`).
    fn method_with_role(&self, role: &str) -> Option<usize> {
        self.spec.methods.iter().position(|m| {
            m.paper_key() == Some(role) || (role == "sacson" && m.kind() == CellKind::EvalInit)
        })
    }

    /// The index of the scenario Table II uses: `env1`, else the first.
    fn table_ii_scenario(&self) -> usize {
        self.spec
            .scenarios
            .iter()
            .position(|s| s == "env1")
            .unwrap_or(0)
    }

    /// Writes every file of the report into `out` (created if missing).
    ///
    /// # Errors
    ///
    /// [`GridError::Io`] / [`GridError::Write`] / [`GridError::Figure`] on
    /// a write failure.
    pub fn write_report(&self, out: &Path) -> Result<Vec<PathBuf>, GridError> {
        std::fs::create_dir_all(out).map_err(|source| GridError::Io {
            path: out.to_path_buf(),
            source,
        })?;
        let mut written = Vec::new();
        let mut put = |name: &str, text: &str| -> Result<(), GridError> {
            let path = out.join(name);
            atomic_write(&path, text.as_bytes())?;
            written.push(path);
            Ok(())
        };
        put("report.md", &self.markdown())?;
        put("table1.csv", &self.table_csv(&TABLE_I_METRICS, true))?;
        put("table2.csv", &self.table_csv(&TABLE_II_METRICS, false))?;
        put("contacts.csv", &self.contacts_csv())?;
        put("seeds.csv", &self.seeds_csv())?;
        for (s, scenario) in self.spec.scenarios.iter().enumerate() {
            let curves: Vec<InterventionCurve> = self
                .spec
                .methods
                .iter()
                .enumerate()
                .filter_map(|(m, method)| {
                    let per_seed: Vec<Vec<f32>> = self.runs[s][m]
                        .iter()
                        .filter_map(|(_, r)| r.training_curve.as_ref())
                        .map(|c| c.iter().map(|&x| x as f32).collect())
                        .collect();
                    (!per_seed.is_empty()).then(|| InterventionCurve {
                        label: method.name.clone(),
                        per_seed,
                    })
                })
                .collect();
            if curves.is_empty() {
                continue;
            }
            let path = out.join(format!("curves_{}.svg", scenario_dir_name(scenario)));
            let config = InterventionFigureConfig {
                title: Some(format!(
                    "{}: interventions per training lap (mean ± 1 std over seeds)",
                    scenario_dir_name(scenario)
                )),
                ..InterventionFigureConfig::default()
            };
            render_interventions_svg(&path, &curves, &config)?;
            written.push(path);
        }
        Ok(written)
    }

    fn block_names(&self) -> Vec<(String, Option<usize>)> {
        let mut blocks: Vec<(String, Option<usize>)> = self
            .spec
            .scenarios
            .iter()
            .enumerate()
            .map(|(s, name)| (scenario_dir_name(name), Some(s)))
            .collect();
        if self.spec.scenarios.len() > 1 {
            blocks.push(("all scenarios".into(), None));
        }
        blocks
    }

    /// The whole `report.md`.
    pub fn markdown(&self) -> String {
        let mut md = String::new();
        let spec = &self.spec;
        let _ = writeln!(md, "# Grid `{}`\n", spec.name);
        let _ = writeln!(
            md,
            "{} methods × {} scenarios × {} seeds; {} training laps, {} evaluation laps. \
             Each cell: mean ± Student 95 % interval over seeds (each seed: the mean of \
             its evaluation laps); **bold**: the best mean of the column. Italic rows: the \
             paper's own numbers (real robot), for reference.\n",
            spec.methods.len(),
            spec.scenarios.len(),
            spec.seeds.len(),
            spec.train_laps,
            spec.eval_laps
        );
        if !self.missing.is_empty() {
            let _ = writeln!(
                md,
                "**{} of {} cells have no finished run** and are left out: {}.\n",
                self.missing.len(),
                spec.cells().len(),
                self.missing
                    .iter()
                    .map(|c| format!(
                        "{}/{}/s{}",
                        scenario_dir_name(&spec.scenarios[c.scenario]),
                        spec.methods[c.method].name,
                        c.seed
                    ))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        let _ = writeln!(md, "## Table I\n");
        for (name, scenario) in self.block_names() {
            let paper = scenario.is_none() || spec.scenarios.len() == 1;
            let _ = writeln!(md, "### {name}\n");
            md.push_str(&self.markdown_table(scenario, &TABLE_I_METRICS, paper.then_some(true)));
            md.push('\n');
        }
        let s2 = self.table_ii_scenario();
        let _ = writeln!(
            md,
            "## Table II ({})\n",
            scenario_dir_name(&spec.scenarios[s2])
        );
        md.push_str(&self.markdown_table(Some(s2), &TABLE_II_METRICS, Some(false)));
        md.push('\n');
        let _ = writeln!(
            md,
            "## Contacts, uneven floor, interventions by trigger, pedestrian disturbance\n\n\
             Static contacts per lap by what was hit (the controller's own, not \
             teleoperated), seconds on the uneven floor per lap, interventions per lap \
             by trigger, and pedestrian disturbance: the extra time the pedestrians need \
             to reach their own progress against the run without the robot (summed \
             over the pedestrians of a lap, per lap) and the share of them delayed by \
             more than 1 s.\n"
        );
        let keys: Vec<&str> = CONTACT_COLUMNS.iter().map(|c| c.0).collect();
        let titles: Vec<&str> = CONTACT_COLUMNS.iter().map(|c| c.1).collect();
        for (name, scenario) in self.block_names() {
            let _ = writeln!(md, "### {name}\n");
            md.push_str(&self.plain_table(scenario, &keys, &titles));
            md.push('\n');
        }
        let _ = writeln!(md, "## Interventions per training lap (mean over seeds)\n");
        for (s, scenario) in spec.scenarios.iter().enumerate() {
            for (m, method) in spec.methods.iter().enumerate() {
                let curves: Vec<&Vec<f64>> = self.runs[s][m]
                    .iter()
                    .filter_map(|(_, r)| r.training_curve.as_ref())
                    .collect();
                let Some(laps) = curves.iter().map(|c| c.len()).min() else {
                    continue;
                };
                let mean: Vec<String> = (0..laps)
                    .map(|i| {
                        format!(
                            "{:.1}",
                            curves.iter().map(|c| c[i]).sum::<f64>() / curves.len() as f64
                        )
                    })
                    .collect();
                let _ = writeln!(
                    md,
                    "- {} / {} ({} seeds): {} (figure: `curves_{}.svg`)",
                    scenario_dir_name(scenario),
                    method.name,
                    curves.len(),
                    mean.join(" "),
                    scenario_dir_name(scenario)
                );
            }
        }
        md.push('\n');
        md.push_str(&self.claims_markdown());
        md
    }

    /// A metric table of one block; `paper`: `Some(true)` adds the paper's
    /// Table I rows, `Some(false)` its Table II rows.
    fn markdown_table(
        &self,
        scenario: Option<usize>,
        metrics: &[&str],
        paper: Option<bool>,
    ) -> String {
        let block = self.block(scenario);
        let stats: Vec<Vec<MetricStat>> = block
            .iter()
            .map(|seeds| metrics.iter().map(|m| stat_of(seeds, m)).collect())
            .collect();
        let best: Vec<Option<f64>> = (0..metrics.len())
            .map(|k| {
                let means = stats.iter().filter_map(|s| s[k].mean);
                if HIGHER_IS_BETTER.contains(&metrics[k]) {
                    means.reduce(f64::max)
                } else {
                    means.reduce(f64::min)
                }
            })
            .collect();
        let mut md = String::new();
        let titles: Vec<String> = metrics.iter().map(|m| column_title(m)).collect();
        let _ = writeln!(md, "| method | seeds | {} |", titles.join(" | "));
        let _ = writeln!(md, "|---|---|{}", "---|".repeat(metrics.len()));
        for (m, method) in self.spec.methods.iter().enumerate() {
            let cells: Vec<String> = stats[m]
                .iter()
                .enumerate()
                .map(|(k, s)| {
                    let text = format_stat(s, metrics[k]);
                    if s.mean.is_some() && s.mean == best[k] && stats.len() > 1 {
                        format!("**{text}**")
                    } else {
                        text
                    }
                })
                .collect();
            let _ = writeln!(
                md,
                "| {} | {} | {} |",
                method.name,
                block[m].len(),
                cells.join(" | ")
            );
            if let Some(table_i) = paper
                && let Some(row) = method.paper_key().and_then(paper_row)
                && let Some(values) = paper_values(row, table_i)
            {
                let cells: Vec<String> = metrics
                    .iter()
                    .map(|m| {
                        paper_metric(values, table_i, m)
                            .map_or("–".into(), |v| format!("*{v:.3}*"))
                    })
                    .collect();
                let _ = writeln!(md, "| *paper: {}* | | {} |", row.label, cells.join(" | "));
            }
        }
        md
    }

    /// A table of `keys` for one block without paper rows or bold.
    fn plain_table(&self, scenario: Option<usize>, keys: &[&str], titles: &[&str]) -> String {
        let block = self.block(scenario);
        let mut md = String::new();
        let _ = writeln!(md, "| method | seeds | {} |", titles.join(" | "));
        let _ = writeln!(md, "|---|---|{}", "---|".repeat(keys.len()));
        for (m, method) in self.spec.methods.iter().enumerate() {
            let cells: Vec<String> = keys
                .iter()
                .map(|k| format_stat(&stat_of(&block[m], k), k))
                .collect();
            let _ = writeln!(
                md,
                "| {} | {} | {} |",
                method.name,
                block[m].len(),
                cells.join(" | ")
            );
        }
        md
    }

    fn table_csv(&self, metrics: &[&str], table_i: bool) -> String {
        let mut csv = String::from("block,method,seeds");
        for m in metrics {
            let _ = write!(csv, ",{m}_mean,{m}_ci95,{m}_paper");
        }
        csv.push('\n');
        let blocks = if table_i {
            self.block_names()
        } else {
            let s = self.table_ii_scenario();
            vec![(scenario_dir_name(&self.spec.scenarios[s]), Some(s))]
        };
        for (name, scenario) in blocks {
            let block = self.block(scenario);
            let with_paper = !table_i || scenario.is_none() || self.spec.scenarios.len() == 1;
            for (m, method) in self.spec.methods.iter().enumerate() {
                let _ = write!(csv, "{name},{},{}", method.name, block[m].len());
                let paper = method
                    .paper_key()
                    .and_then(paper_row)
                    .and_then(|r| paper_values(r, table_i))
                    .filter(|_| with_paper);
                for metric in metrics {
                    let s = stat_of(&block[m], metric);
                    let p = paper.and_then(|v| paper_metric(v, table_i, metric));
                    let _ = write!(csv, ",{},{},{}", opt(s.mean), opt(s.ci95), opt(p));
                }
                csv.push('\n');
            }
        }
        csv
    }

    fn contacts_csv(&self) -> String {
        let mut csv = String::from("block,method,seeds");
        for (key, _) in CONTACT_COLUMNS {
            let _ = write!(csv, ",{key}_mean,{key}_ci95");
        }
        csv.push('\n');
        for (name, scenario) in self.block_names() {
            let block = self.block(scenario);
            for (m, method) in self.spec.methods.iter().enumerate() {
                let _ = write!(csv, "{name},{},{}", method.name, block[m].len());
                for (key, _) in CONTACT_COLUMNS {
                    let s = stat_of(&block[m], key);
                    let _ = write!(csv, ",{},{}", opt(s.mean), opt(s.ci95));
                }
                csv.push('\n');
            }
        }
        csv
    }

    fn seeds_csv(&self) -> String {
        let mut keys: Vec<String> = Vec::new();
        for per_method in &self.runs {
            for runs in per_method {
                for (_, r) in runs {
                    for k in values_of(r).into_keys() {
                        if !keys.contains(&k) {
                            keys.push(k);
                        }
                    }
                }
            }
        }
        let mut csv = format!("scenario,method,seed,{},curve\n", keys.join(","));
        for (s, scenario) in self.spec.scenarios.iter().enumerate() {
            for (m, method) in self.spec.methods.iter().enumerate() {
                for (seed, r) in &self.runs[s][m] {
                    let v = values_of(r);
                    let cells: Vec<String> = keys.iter().map(|k| opt(v.get(k).copied())).collect();
                    let curve = r.training_curve.as_ref().map_or(String::new(), |c| {
                        c.iter()
                            .map(|x| format!("{x}"))
                            .collect::<Vec<_>>()
                            .join(" ")
                    });
                    let _ = writeln!(
                        csv,
                        "{},{},{seed},{},{curve}",
                        scenario_dir_name(scenario),
                        method.name,
                        cells.join(",")
                    );
                }
            }
        }
        csv
    }

    /// The verdict on each of the paper's claims whose methods the grid has.
    pub fn claims(&self) -> Vec<ClaimVerdict> {
        let mut verdicts = Vec::new();
        for claim in CLAIMS {
            let scenario = if claim.table_ii {
                Some(self.table_ii_scenario())
            } else if self.spec.scenarios.len() == 1 {
                Some(0)
            } else {
                None
            };
            let (Some(better), Some(worse)) = (
                self.method_with_role(claim.better),
                self.method_with_role(claim.worse),
            ) else {
                continue;
            };
            let block = self.block(scenario);
            let sign = if HIGHER_IS_BETTER.contains(&claim.metric) {
                -1.0
            } else {
                1.0
            };
            let diffs: Vec<f64> = block[better]
                .iter()
                .filter_map(|(seed, b)| {
                    let (_, w) = block[worse].iter().find(|(s, _)| s == seed)?;
                    Some(sign * (w.get(claim.metric)? - b.get(claim.metric)?))
                })
                .collect();
            let stat = MetricStat::of(claim.metric, &diffs);
            let outcome = Outcome::of(&stat);
            verdicts.push(ClaimVerdict {
                claim,
                better: self.spec.methods[better].name.clone(),
                worse: self.spec.methods[worse].name.clone(),
                block: scenario.map_or("all scenarios".into(), |s| {
                    scenario_dir_name(&self.spec.scenarios[s])
                }),
                difference: stat,
                outcome,
            });
        }
        verdicts
    }

    fn claims_markdown(&self) -> String {
        let mut md = String::from("## The paper's claims, measured\n\n");
        md.push_str(
            "Each claim: the advantage of the first method over the second on one metric, \
             paired by seed (the second minus the first for lower-is-better metrics, the \
             first minus the second otherwise: positive favours the first), mean ± Student \
             95 % interval. *supported*: the interval is above 0; *contradicted*: below 0; \
             *not separated*: it contains 0. Claims whose methods the grid lacks are left \
             out.\n\n",
        );
        let verdicts = self.claims();
        if verdicts.is_empty() {
            md.push_str("No claim applies: the grid lacks the methods they compare.\n");
        }
        for v in verdicts {
            let d = &v.difference;
            let _ = writeln!(
                md,
                "- {} ({}: `{}` vs `{}`, {}): **{}**, {} (n = {}).",
                v.claim.text,
                v.block,
                v.better,
                v.worse,
                column_title(v.claim.metric),
                v.outcome.as_str(),
                format_stat(d, v.claim.metric),
                d.n
            );
        }
        md
    }
}

/// What the measured interval says about a claim.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// The interval of the advantage is above 0.
    Supported,
    /// It contains 0.
    NotSeparated,
    /// It is below 0.
    Contradicted,
    /// One seed only: no interval.
    NoInterval,
    /// No seed has both methods.
    NotMeasured,
}

impl Outcome {
    /// What the interval of an advantage (positive favours the claim) says.
    pub fn of(advantage: &MetricStat) -> Self {
        match (advantage.mean, advantage.ci95) {
            (None, _) => Outcome::NotMeasured,
            (Some(_), None) => Outcome::NoInterval,
            (Some(m), Some(h)) if m - h > 0.0 => Outcome::Supported,
            (Some(m), Some(h)) if m + h < 0.0 => Outcome::Contradicted,
            _ => Outcome::NotSeparated,
        }
    }

    /// Word used in the report.
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Supported => "supported",
            Outcome::NotSeparated => "not separated",
            Outcome::Contradicted => "contradicted",
            Outcome::NoInterval => "one seed, no interval",
            Outcome::NotMeasured => "not measured",
        }
    }
}

/// One of the paper's claims: `better` beats `worse` on `metric`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Claim {
    /// The claim in words.
    pub text: &'static str,
    /// Role of the method claimed better (a paper key, `sacson` for the pre-trained policy).
    pub better: &'static str,
    /// Role of the method claimed worse.
    pub worse: &'static str,
    /// Metric.
    pub metric: &'static str,
    /// A Table II (env1) claim; else a Table I claim over all scenarios.
    pub table_ii: bool,
}

const fn claim(
    text: &'static str,
    better: &'static str,
    worse: &'static str,
    metric: &'static str,
    table_ii: bool,
) -> Claim {
    Claim {
        text,
        better,
        worse,
        metric,
        table_ii,
    }
}

/// The claims checked, from the paper's Sec. V.
pub const CLAIMS: [Claim; 15] = [
    claim(
        "Online learning improves on the pre-trained SACSoN policy",
        "selfi",
        "sacson",
        "Int",
        false,
    ),
    claim(
        "SELFI needs fewer interventions than SACSoN with fine-tuning",
        "selfi",
        "sacson-ft",
        "Int",
        false,
    ),
    claim(
        "SELFI needs fewer interventions than Residual RL",
        "selfi",
        "residual-rl",
        "Int",
        false,
    ),
    claim(
        "SELFI needs fewer interventions than the sampling-based planner*",
        "selfi",
        "sampling",
        "Int",
        false,
    ),
    claim(
        "SELFI violates intimate distance less than SACSoN with fine-tuning",
        "selfi",
        "sacson-ft",
        "IDV",
        false,
    ),
    claim(
        "SELFI spends less time near collision than SACSoN with fine-tuning",
        "selfi",
        "sacson-ft",
        "NCO",
        false,
    ),
    claim(
        "SELFI spends less time on the uneven floor than SACSoN with fine-tuning",
        "selfi",
        "sacson-ft",
        "UFS",
        false,
    ),
    claim(
        "SELFI hits fewer static objects than SACSoN with fine-tuning",
        "selfi",
        "sacson-ft",
        "CO",
        false,
    ),
    claim(
        "SELFI hits fewer pedestrians than SACSoN with fine-tuning",
        "selfi",
        "sacson-ft",
        "CP",
        false,
    ),
    claim(
        "SELFI has a higher SPL than SACSoN with fine-tuning",
        "selfi",
        "sacson-ft",
        "SPL",
        false,
    ),
    claim(
        "SELFI has a higher STL than SACSoN with fine-tuning",
        "selfi",
        "sacson-ft",
        "STL",
        false,
    ),
    claim(
        "Prior data in the environment reduces SELFI's interventions",
        "selfi-prior-data",
        "selfi",
        "Int",
        true,
    ),
    claim(
        "Residual RL with the SACSoN base is worse than with the pose-only base",
        "residual-rl",
        "residual-rl-sacson",
        "Int",
        true,
    ),
    claim(
        "SELFI needs fewer interventions than TD3+BC -> TD3",
        "selfi",
        "td3",
        "Int",
        true,
    ),
    claim(
        "SELFI needs fewer interventions than FastRLAP",
        "selfi",
        "fastrlap",
        "Int",
        true,
    ),
];

/// A claim with its measurement.
#[derive(Debug, Clone, PartialEq)]
pub struct ClaimVerdict {
    /// The claim.
    pub claim: Claim,
    /// The grid method in the better role.
    pub better: String,
    /// The grid method in the worse role.
    pub worse: String,
    /// Scenario (or "all scenarios") it was measured on.
    pub block: String,
    /// Advantage of `better` over `worse`, paired by seed.
    pub difference: MetricStat,
    /// What the interval says.
    pub outcome: Outcome,
}

fn mean_values(per: &[Values]) -> Values {
    let mut sums: BTreeMap<String, (f64, usize)> = BTreeMap::new();
    for v in per {
        for (k, x) in v {
            let e = sums.entry(k.clone()).or_default();
            e.0 += x;
            e.1 += 1;
        }
    }
    // A key missing from a scenario (e.g. no pedestrians) averages what there is.
    sums.into_iter()
        .map(|(k, (s, n))| (k, s / n as f64))
        .collect()
}

fn stat_of(seeds: &[(u64, Values)], key: &str) -> MetricStat {
    let v: Vec<f64> = seeds
        .iter()
        .filter_map(|(_, x)| x.get(key).copied())
        .collect();
    MetricStat::of(key, &v)
}

fn column_title(metric: &str) -> String {
    let arrow = if HIGHER_IS_BETTER.contains(&metric) {
        "↑"
    } else {
        "↓"
    };
    let unit = match metric {
        "IDV" | "NCO" | "UFS" => " [s]",
        "CP" | "CO" | "Int" => " [#]",
        _ => "",
    };
    format!("{metric}{unit} {arrow}")
}

fn decimals(metric: &str) -> usize {
    if matches!(metric, "SPL" | "STL" | "driven_share" | "ped_delayed_share") {
        3
    } else {
        2
    }
}

fn format_stat(s: &MetricStat, metric: &str) -> String {
    let d = decimals(metric);
    match (s.mean, s.ci95) {
        (None, _) => "–".into(),
        (Some(m), None) => format!("{m:.d$}"),
        (Some(m), Some(h)) => format!("{m:.d$} ± {h:.d$}"),
    }
}

fn opt(v: Option<f64>) -> String {
    v.map_or(String::new(), |x| format!("{x:.6}"))
}

/// The row's values of Table I (`true`) or II.
fn paper_values(row: &PaperRow, table_i: bool) -> Option<&'static [f64]> {
    let row: &'static PaperRow = paper_row(row.key)?;
    if table_i {
        row.table_i.as_ref().map(|v| v.as_slice())
    } else {
        row.table_ii.as_ref().map(|v| v.as_slice())
    }
}

fn paper_metric(values: &[f64], table_i: bool, metric: &str) -> Option<f64> {
    let names: &[&str] = if table_i {
        &TABLE_I_METRICS
    } else {
        &TABLE_II_METRICS
    };
    names.iter().position(|m| *m == metric).map(|k| values[k])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_claim_is_supported_only_when_its_whole_interval_favours_it() {
        let of = |v: &[f64]| Outcome::of(&MetricStat::of("Int", v));
        assert_eq!(of(&[1.0, 1.2, 0.9]), Outcome::Supported);
        assert_eq!(of(&[-1.0, -1.2, -0.9]), Outcome::Contradicted);
        assert_eq!(of(&[1.0, -0.5, 0.3]), Outcome::NotSeparated);
        assert_eq!(of(&[2.0]), Outcome::NoInterval);
        assert_eq!(of(&[]), Outcome::NotMeasured);
    }

    #[test]
    fn the_all_scenarios_mean_averages_each_key_over_the_scenarios_that_have_it() {
        let a = Values::from([("Int".to_owned(), 2.0), ("IDV".to_owned(), 10.0)]);
        let b = Values::from([("Int".to_owned(), 4.0)]);
        let m = mean_values(&[a, b]);
        assert_eq!(m["Int"], 3.0);
        // A key one scenario lacks averages the scenarios that have it.
        assert_eq!(m["IDV"], 10.0);
    }
}
