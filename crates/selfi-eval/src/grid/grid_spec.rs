//! The TOML file of a grid: methods × scenarios × seeds (issue 13).
//!
//! ```toml
//! name = "table1"
//! seeds = [0, 1, 2]
//! scenarios = ["env1", "env2", "env3"]
//! train_laps = 15          # default 15
//! eval_laps = 5            # default 5
//! init = "assets/demo/sacson-cpu-f16.safetensors"
//! pednet = "assets/demo/pednet.safetensors"
//! data = "data/default"    # optional: offline half of the online batches
//!
//! [[methods]]
//! name = "sampling"        # directory name and table row
//! run = "sampling"         # `sampling`, `eval` or a `selfi train --method`
//!
//! [[methods]]
//! name = "selfi"
//! run = "selfi"
//! config = "grids/some.toml"   # optional `--config` of every run of this row
//! ```
//!
//! `run = "sampling"` evaluates the sampling-based motion planner with the
//! true goal pose (the paper's `*` row), `run = "eval"` evaluates the `init`
//! policy as it is (the pre-trained SACSoN row), anything else is an online
//! method trained with `selfi train --method RUN` for `train_laps` laps and
//! then evaluated for `eval_laps`. A method may name its own `init` (the
//! checkpoint its method starts from, e.g. a TD3+BC policy). Paths are taken
//! relative to the directory the command runs in.
//!
//! A grid directory holds `grid.toml` (this file, as resolved) and one run
//! directory per cell, `SCENARIO/METHOD/sSEED`, with its log beside it
//! (`SCENARIO/METHOD/sSEED.log`).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::grid_error::GridError;
use super::paper_numbers::{PAPER_ROWS, paper_row};

/// Largest number of cells a grid may hold (a typo in `seeds` should not
/// start a month of runs).
pub const MAX_CELLS: usize = 10_000;

/// One method (table row) of a grid.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridMethod {
    /// Row name, also the directory name (letters, digits, `-`, `_`, `.`).
    pub name: String,
    /// `sampling`, `eval` or the `selfi train --method` to run.
    pub run: String,
    /// `--config` TOML passed to every run of this method.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub config: Option<PathBuf>,
    /// Starting checkpoint of this method, in place of the grid's `init`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub init: Option<PathBuf>,
    /// The paper's row to show beside this one ([`super::paper_numbers`]
    /// keys; default: `run` when it is a key, e.g. `selfi`, `sacson-ft`,
    /// `sampling`; `"none"` shows none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub paper: Option<String>,
}

/// What a method's cells run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CellKind {
    /// `selfi eval --controller sampling`.
    Sampling,
    /// `selfi eval --controller checkpoint:INIT`.
    EvalInit,
    /// `selfi train --method RUN`, then its evaluation laps.
    Train,
}

impl GridMethod {
    /// Key of the paper row shown beside this method, if any.
    pub fn paper_key(&self) -> Option<&str> {
        match self.paper.as_deref() {
            Some("none") => None,
            Some(key) => Some(key),
            None => paper_row(&self.run).map(|r| r.key),
        }
    }

    /// What this method's cells run.
    pub fn kind(&self) -> CellKind {
        match self.run.as_str() {
            "sampling" => CellKind::Sampling,
            "eval" => CellKind::EvalInit,
            _ => CellKind::Train,
        }
    }
}

fn default_train_laps() -> usize {
    15
}

fn default_eval_laps() -> usize {
    5
}

/// A grid file.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridSpec {
    /// Name of the grid (shown in reports).
    pub name: String,
    /// Seeds of every (method, scenario).
    pub seeds: Vec<u64>,
    /// Built-in scenario names or scenario files.
    pub scenarios: Vec<String>,
    /// Online training laps (default `15`, the paper's).
    #[serde(default = "default_train_laps")]
    pub train_laps: usize,
    /// Evaluation laps of every cell (default `5`).
    #[serde(default = "default_eval_laps")]
    pub eval_laps: usize,
    /// Policy checkpoint the online methods start from and `eval` evaluates.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub init: Option<PathBuf>,
    /// PedNet checkpoint for J's pedestrian term.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pednet: Option<PathBuf>,
    /// HuRoN-sim dataset for the offline half of each batch.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub data: Option<PathBuf>,
    /// Rows, in table order.
    pub methods: Vec<GridMethod>,
}

/// One run of a grid.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Cell {
    /// Index into [`GridSpec::scenarios`].
    pub scenario: usize,
    /// Index into [`GridSpec::methods`].
    pub method: usize,
    /// Seed.
    pub seed: u64,
}

/// A name usable as one directory component.
fn valid_component(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= 64
        && name != "."
        && name != ".."
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
}

/// The directory name of a scenario: a built-in name as it is, a file by its stem.
pub fn scenario_dir_name(scenario: &str) -> String {
    let path = Path::new(scenario);
    if path.extension().is_some() || scenario.contains('/') {
        path.file_stem()
            .map_or_else(|| scenario.to_owned(), |s| s.to_string_lossy().into_owned())
    } else {
        scenario.to_owned()
    }
}

impl GridSpec {
    /// Parses and validates a grid file's text; `origin` names it in errors.
    ///
    /// # Errors
    ///
    /// [`GridError::Parse`] on bad TOML or an unknown field,
    /// [`GridError::Invalid`] naming the field that is wrong.
    pub fn from_toml_str(text: &str, origin: &Path) -> Result<Self, GridError> {
        let spec: GridSpec = toml::from_str(text).map_err(|e| GridError::Parse {
            path: origin.to_path_buf(),
            message: e.message().to_owned(),
        })?;
        spec.validate().map_err(|reason| GridError::Invalid {
            path: origin.to_path_buf(),
            reason,
        })?;
        Ok(spec)
    }

    /// Reads and validates the grid file at `path`.
    ///
    /// # Errors
    ///
    /// [`GridError::Io`] if it cannot be read, else as [`Self::from_toml_str`].
    pub fn load(path: &Path) -> Result<Self, GridError> {
        let text = std::fs::read_to_string(path).map_err(|source| GridError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, path)
    }

    /// The spec as TOML (what `grid.toml` of a grid directory holds).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("a grid spec serialises")
    }

    /// Checks every field; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        if !valid_component(&self.name) {
            return Err(format!(
                "name {:?}: use 1-64 letters, digits, `-`, `_` or `.`",
                self.name
            ));
        }
        if self.seeds.is_empty() {
            return Err("seeds is empty: give at least one seed".into());
        }
        if let Some(s) = first_duplicate(&self.seeds) {
            return Err(format!("seeds: seed {s} is listed twice"));
        }
        if self.scenarios.is_empty() {
            return Err("scenarios is empty: give at least one (e.g. \"env1\")".into());
        }
        let dirs: Vec<String> = self
            .scenarios
            .iter()
            .map(|s| scenario_dir_name(s))
            .collect();
        for (s, dir) in self.scenarios.iter().zip(&dirs) {
            if !valid_component(dir) {
                return Err(format!(
                    "scenarios: {s:?} does not make a directory name (letters, digits, `-`, `_`, `.`)"
                ));
            }
        }
        if let Some(d) = first_duplicate(&dirs) {
            return Err(format!(
                "scenarios: two scenarios share the directory name {d:?}"
            ));
        }
        if !(1..=1000).contains(&self.train_laps) {
            return Err(format!(
                "train_laps is {}: must be in 1..=1000",
                self.train_laps
            ));
        }
        if !(1..=1000).contains(&self.eval_laps) {
            return Err(format!(
                "eval_laps is {}: must be in 1..=1000",
                self.eval_laps
            ));
        }
        if self.methods.is_empty() {
            return Err("methods is empty: add at least one [[methods]] table".into());
        }
        for (i, m) in self.methods.iter().enumerate() {
            if !valid_component(&m.name) {
                return Err(format!(
                    "methods[{i}].name {:?}: use 1-64 letters, digits, `-`, `_` or `.`",
                    m.name
                ));
            }
            if m.run.trim().is_empty() {
                return Err(format!("methods[{i}] ({}): run is empty", m.name));
            }
            if let Some(key) = m.paper.as_deref()
                && key != "none"
                && paper_row(key).is_none()
            {
                let keys: Vec<&str> = PAPER_ROWS.iter().map(|r| r.key).collect();
                return Err(format!(
                    "methods[{i}] ({}): paper = {key:?} is not a row of the paper's tables \
                     (one of {}, or \"none\")",
                    m.name,
                    keys.join(", ")
                ));
            }
            let needs_init = m.kind() != CellKind::Sampling;
            if needs_init && m.init.is_none() && self.init.is_none() {
                return Err(format!(
                    "methods[{i}] ({}): run = {:?} needs a policy: set `init` in the grid or the method",
                    m.name, m.run
                ));
            }
        }
        let names: Vec<&str> = self.methods.iter().map(|m| m.name.as_str()).collect();
        if let Some(n) = first_duplicate(&names) {
            return Err(format!("methods: the name {n:?} is used twice"));
        }
        let cells = self.seeds.len() * self.scenarios.len() * self.methods.len();
        if cells > MAX_CELLS {
            return Err(format!(
                "{cells} cells (seeds x scenarios x methods): at most {MAX_CELLS}"
            ));
        }
        Ok(())
    }

    /// The `init` of `method` (its own, else the grid's).
    pub fn init_of<'a>(&'a self, method: &'a GridMethod) -> Option<&'a Path> {
        method.init.as_deref().or(self.init.as_deref())
    }

    /// Every file the grid names, with the field naming it, for a check
    /// before anything starts.
    pub fn named_files(&self) -> Vec<(String, &Path)> {
        let mut files = Vec::new();
        for (field, path) in [
            ("init", &self.init),
            ("pednet", &self.pednet),
            ("data", &self.data),
        ] {
            if let Some(p) = path {
                files.push((field.to_owned(), p.as_path()));
            }
        }
        for (i, m) in self.methods.iter().enumerate() {
            if let Some(p) = &m.config {
                files.push((format!("methods[{i}].config"), p.as_path()));
            }
            if let Some(p) = &m.init {
                files.push((format!("methods[{i}].init"), p.as_path()));
            }
        }
        files
    }

    /// Every cell, seed-major (a grid stopped early has every row on the
    /// same seeds), then scenario, then method.
    pub fn cells(&self) -> Vec<Cell> {
        let mut cells = Vec::new();
        for &seed in &self.seeds {
            for scenario in 0..self.scenarios.len() {
                for method in 0..self.methods.len() {
                    cells.push(Cell {
                        scenario,
                        method,
                        seed,
                    });
                }
            }
        }
        cells
    }

    /// The run directory of `cell` under `grid_dir`.
    pub fn run_dir(&self, grid_dir: &Path, cell: &Cell) -> PathBuf {
        grid_dir
            .join(scenario_dir_name(&self.scenarios[cell.scenario]))
            .join(&self.methods[cell.method].name)
            .join(format!("s{}", cell.seed))
    }

    /// The log file of `cell` under `grid_dir` (beside its run directory).
    pub fn log_path(&self, grid_dir: &Path, cell: &Cell) -> PathBuf {
        self.run_dir(grid_dir, cell).with_extension("log")
    }
}

fn first_duplicate<T: PartialEq + Clone>(items: &[T]) -> Option<T> {
    items
        .iter()
        .enumerate()
        .find(|(i, x)| items[..*i].contains(x))
        .map(|(_, x)| x.clone())
}

/// Whether the run directory of a cell of `kind` holds a finished run.
pub fn cell_finished(kind: CellKind, run_dir: &Path) -> bool {
    match kind {
        CellKind::Train => run_dir.join("report.json").is_file(),
        CellKind::Sampling | CellKind::EvalInit => run_dir.join("summary.json").is_file(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
name = "t"
seeds = [0, 1]
scenarios = ["env1", "runs/tune/b0.toml"]
init = "p.safetensors"
[[methods]]
name = "sampling"
run = "sampling"
[[methods]]
name = "selfi"
run = "selfi"
"#;

    fn parse(text: &str) -> Result<GridSpec, GridError> {
        GridSpec::from_toml_str(text, Path::new("g.toml"))
    }

    #[test]
    fn a_good_grid_has_its_cells_seed_major_and_its_directories() {
        let spec = parse(GOOD).unwrap();
        assert_eq!((spec.train_laps, spec.eval_laps), (15, 5));
        let cells = spec.cells();
        assert_eq!(cells.len(), 8);
        assert!(cells[..4].iter().all(|c| c.seed == 0));
        let dir = spec.run_dir(Path::new("G"), &cells[3]);
        assert_eq!(dir, Path::new("G/b0/selfi/s0"));
        assert_eq!(
            spec.log_path(Path::new("G"), &cells[3]),
            Path::new("G/b0/selfi/s0.log")
        );
        assert_eq!(spec.methods[0].kind(), CellKind::Sampling);
        assert_eq!(spec.methods[1].kind(), CellKind::Train);
        // The resolved spec reads back as itself.
        assert_eq!(parse(&spec.to_toml_string()).unwrap(), spec);
    }

    /// The grid files the repository ships parse and validate.
    #[test]
    fn the_shipped_grids_are_valid() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../grids");
        for name in ["table1.toml", "table2.toml"] {
            let spec = GridSpec::load(&dir.join(name)).unwrap_or_else(|e| panic!("{e}"));
            assert!(
                spec.seeds.len() >= 3,
                "{name}: the issue asks for 3 seeds at least"
            );
        }
    }

    #[test]
    fn bad_grids_name_the_field() {
        let cases = [
            (
                GOOD.replace("seeds = [0, 1]", "seeds = []"),
                "seeds is empty",
            ),
            (
                GOOD.replace("seeds = [0, 1]", "seeds = [3, 3]"),
                "seed 3 is listed twice",
            ),
            (
                GOOD.replace("name = \"selfi\"", "name = \"sampling\""),
                "\"sampling\" is used twice",
            ),
            (
                GOOD.replace("name = \"selfi\"", "name = \"a/b\""),
                "methods[1].name",
            ),
            (
                GOOD.replace("init = \"p.safetensors\"", ""),
                "needs a policy",
            ),
            (
                GOOD.replace("name = \"t\"", "name = \"t\"\ntrain_laps = 0"),
                "train_laps is 0",
            ),
            (
                GOOD.replace(
                    "scenarios = [\"env1\", \"runs/tune/b0.toml\"]",
                    "scenarios = [\"env1\", \"x/env1.toml\"]",
                ),
                "share the directory name",
            ),
            (format!("{GOOD}\ncolour = 1"), "unknown field"),
            (
                format!("{GOOD}\npaper = \"ours\""),
                "not a row of the paper's tables",
            ),
        ];
        for (text, expected) in cases {
            let e = parse(&text).unwrap_err().to_string();
            assert!(e.contains(expected), "{expected:?} not in {e:?}");
            assert!(e.contains("g.toml"), "the file is named: {e}");
        }
    }
}
