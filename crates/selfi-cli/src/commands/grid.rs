//! `selfi grid GRID.toml --out DIR`: every (method, scenario, seed) of a grid
//! file as an ordinary `selfi train` / `selfi eval` run directory, at most
//! `--jobs` at a time (issue 13; format in `selfi_eval::grid::grid_spec`).
//!
//! - **Resumable.** A cell whose run directory holds its result
//!   (`report.json` of a training run, `summary.json` of an evaluation) is
//!   skipped; a training cell that was killed is continued with `selfi train
//!   --resume` (bit for bit, from its last checkpoint; one killed before its
//!   first checkpoint starts over); a killed evaluation is redone
//!   (`--force`). So rerunning the same command after a crash finishes the
//!   grid.
//! - **One grid per directory.** `DIR/grid.toml` holds the grid as
//!   resolved; a rerun with a different grid file is refused rather than
//!   mixing two grids' runs.
//! - **Ctrl-C / SIGTERM** stops starting cells; the running ones get the
//!   signal too (a training run checkpoints and exits), and the command
//!   says how to resume.
//! - Each cell's output goes to `SCENARIO/METHOD/sSEED.log`; a failed cell
//!   does not stop the others, and the command ends with the list of
//!   failures and their logs.

use std::collections::VecDeque;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use selfi_eval::grid::grid_spec::scenario_dir_name;
use selfi_eval::grid::{Cell, CellKind, GridSpec, cell_finished};

use crate::cli::GridArgs;

/// One cell to run, with its command.
struct Job {
    label: String,
    run_dir: PathBuf,
    log: PathBuf,
    args: Vec<String>,
}

pub fn run(args: GridArgs) -> Result<()> {
    let spec = GridSpec::load(&args.grid)?;
    check_inputs(&spec)?;
    if args.jobs == 0 {
        bail!("--jobs 0: at least one cell must run at a time");
    }
    claim_directory(&spec, &args.out)?;
    let mut jobs = VecDeque::new();
    let mut done = 0usize;
    for cell in spec.cells() {
        let run_dir = spec.run_dir(&args.out, &cell);
        if cell_finished(spec.methods[cell.method].kind(), &run_dir) {
            done += 1;
            continue;
        }
        jobs.push_back(job(&spec, &args.out, &cell));
    }
    let total = spec.cells().len();
    eprintln!(
        "grid {}: {total} cells ({} methods x {} scenarios x {} seeds), {done} already done, \
         {} to run, {} at a time, in {}",
        spec.name,
        spec.methods.len(),
        spec.scenarios.len(),
        spec.seeds.len(),
        jobs.len(),
        args.jobs.min(jobs.len().max(1)),
        args.out.display()
    );
    if args.dry_run {
        for j in &jobs {
            println!("{}: selfi {}", j.label, j.args.join(" "));
        }
        return Ok(());
    }
    if jobs.is_empty() {
        eprintln!(
            "nothing to do: every cell is finished (`selfi report {}`)",
            args.out.display()
        );
        return Ok(());
    }
    let stop = stop_flag()?;
    let failures = run_jobs(jobs, args.jobs, &stop)?;
    if stop.load(Ordering::SeqCst) {
        eprintln!(
            "interrupted: finished cells are kept and a stopped training run resumes from its \
             checkpoint; rerun `selfi grid {} --out {}` to go on",
            args.grid.display(),
            args.out.display()
        );
        std::process::exit(130);
    }
    if !failures.is_empty() {
        bail!(
            "{} of the cells failed (the others finished): {}",
            failures.len(),
            failures.join("; ")
        );
    }
    eprintln!(
        "grid finished: `selfi report {}` writes its tables",
        args.out.display()
    );
    Ok(())
}

/// Every file the grid names exists, and so does every scenario file.
fn check_inputs(spec: &GridSpec) -> Result<()> {
    for (field, path) in spec.named_files() {
        if !path.exists() {
            bail!(
                "grid field `{field}`: {} does not exist (the comments at the top of the grid \
                 file may say how to make it)",
                path.display()
            );
        }
    }
    for scenario in &spec.scenarios {
        let path = Path::new(scenario);
        let is_file = path.extension().is_some() || scenario.contains('/');
        if is_file && !path.is_file() {
            bail!("grid field `scenarios`: {scenario} does not exist");
        }
        if !is_file && selfi_sim::scenario::Scenario::resolve(scenario).is_err() {
            bail!("grid field `scenarios`: {scenario:?} is neither a built-in scenario nor a file");
        }
    }
    Ok(())
}

/// Writes `DIR/grid.toml`, or checks that the one there is this grid.
fn claim_directory(spec: &GridSpec, out: &Path) -> Result<()> {
    let path = out.join("grid.toml");
    let text = spec.to_toml_string();
    if path.is_file() {
        let there = GridSpec::load(&path)
            .with_context(|| format!("{} holds a grid file that cannot be read", out.display()))?;
        if &there != spec {
            bail!(
                "{} holds another grid ({}): give a new --out, or the grid file it was \
                 started with",
                out.display(),
                path.display()
            );
        }
        return Ok(());
    }
    if out.exists()
        && std::fs::read_dir(out)
            .with_context(|| format!("reading {}", out.display()))?
            .next()
            .is_some()
    {
        bail!(
            "{} exists, is not empty and holds no grid.toml: give a new or empty --out",
            out.display()
        );
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    selfi_eval::atomic_write(&path, text.as_bytes())?;
    Ok(())
}

fn job(spec: &GridSpec, grid_dir: &Path, cell: &Cell) -> Job {
    let method = &spec.methods[cell.method];
    let scenario = &spec.scenarios[cell.scenario];
    let run_dir = spec.run_dir(grid_dir, cell);
    let started = run_dir.exists();
    let s = |p: &Path| p.display().to_string();
    let mut args: Vec<String> = Vec::new();
    match method.kind() {
        CellKind::Sampling | CellKind::EvalInit => {
            let controller = if method.kind() == CellKind::Sampling {
                "sampling".to_owned()
            } else {
                format!("checkpoint:{}", s(spec.init_of(method).expect("validated")))
            };
            args.extend(
                ["eval", "--scenario", scenario, "--controller", &controller].map(String::from),
            );
            args.extend(["--laps".into(), spec.eval_laps.to_string()]);
            if started {
                args.push("--force".into());
            }
        }
        CellKind::Train => {
            args.extend(
                ["train", "--scenario", scenario, "--method", &method.run].map(String::from),
            );
            args.extend(["--init".into(), s(spec.init_of(method).expect("validated"))]);
            if let Some(p) = &spec.pednet {
                args.extend(["--pednet".into(), s(p)]);
            }
            if let Some(p) = &spec.data {
                args.extend(["--data".into(), s(p)]);
            }
            args.extend(["--laps".into(), spec.train_laps.to_string()]);
            args.extend(["--eval-laps".into(), spec.eval_laps.to_string()]);
            if started {
                args.push("--resume".into());
            }
        }
    }
    args.extend([
        "--seed".into(),
        cell.seed.to_string(),
        "--out".into(),
        s(&run_dir),
    ]);
    if let Some(c) = &method.config {
        args.extend(["--config".into(), s(c)]);
    }
    Job {
        label: format!(
            "{}/{}/s{}",
            scenario_dir_name(scenario),
            method.name,
            cell.seed
        ),
        log: spec.log_path(grid_dir, cell),
        run_dir,
        args,
    }
}

/// Raised by the first Ctrl-C or SIGTERM; a second one ends the grid at once.
fn stop_flag() -> Result<Arc<AtomicBool>> {
    let flag = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(signal, 130, flag.clone())
            .context("installing the signal handler")?;
        signal_hook::flag::register(signal, flag.clone())
            .context("installing the signal handler")?;
    }
    Ok(flag)
}

/// Lines above the bar on a terminal, plain lines on stderr otherwise.
struct Reporter {
    bar: ProgressBar,
    terminal: bool,
}

impl Reporter {
    fn line(&self, text: String) {
        if self.terminal {
            self.bar.println(text);
        } else {
            eprintln!("{text}");
        }
    }
}

/// Runs the jobs on `workers` threads; the labels and logs of failed cells.
fn run_jobs(jobs: VecDeque<Job>, workers: usize, stop: &Arc<AtomicBool>) -> Result<Vec<String>> {
    let exe = std::env::current_exe().context("finding the selfi executable")?;
    let total = jobs.len();
    let bar = ProgressBar::new(total as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} cells, ETA {eta} {msg}",
        )
        .expect("valid template"),
    );
    bar.enable_steady_tick(Duration::from_secs(1));
    let reporter = Arc::new(Reporter {
        bar,
        terminal: std::io::stderr().is_terminal(),
    });
    let queue = Arc::new(Mutex::new(jobs));
    let failures = Arc::new(Mutex::new(Vec::new()));
    let finished = Arc::new(Mutex::new(0usize));
    let started = Instant::now();
    let handles: Vec<_> = (0..workers.min(total))
        .map(|_| {
            let (queue, failures, finished, reporter, stop, exe) = (
                queue.clone(),
                failures.clone(),
                finished.clone(),
                reporter.clone(),
                stop.clone(),
                exe.clone(),
            );
            std::thread::spawn(move || {
                loop {
                    if stop.load(Ordering::SeqCst) {
                        return;
                    }
                    let Some(job) = queue.lock().expect("queue").pop_front() else {
                        return;
                    };
                    let t0 = Instant::now();
                    let outcome = run_one(&exe, &job);
                    let mut n = finished.lock().expect("counter");
                    *n += 1;
                    let elapsed = started.elapsed().as_secs_f64();
                    let status = match outcome {
                        Ok(()) => "ok".to_owned(),
                        Err(e) if stop.load(Ordering::SeqCst) => format!("stopped ({e})"),
                        Err(e) => {
                            failures.lock().expect("failures").push(format!(
                                "{} ({e}; log {})",
                                job.label,
                                job.log.display()
                            ));
                            format!("FAILED: {e} (log {})", job.log.display())
                        }
                    };
                    reporter.line(format!(
                        "[{n}/{total}] {}: {status} in {:.0} s (ETA {:.0} min)",
                        job.label,
                        t0.elapsed().as_secs_f64(),
                        elapsed / *n as f64 * (total - *n) as f64 / 60.0
                    ));
                    reporter.bar.inc(1);
                }
            })
        })
        .collect();
    for h in handles {
        h.join()
            .map_err(|_| anyhow::anyhow!("a grid worker panicked"))?;
    }
    reporter.bar.finish_and_clear();
    let failures = failures.lock().expect("failures").clone();
    Ok(failures)
}

/// Runs one cell with its output in its log.
fn run_one(exe: &Path, job: &Job) -> Result<()> {
    if let Some(parent) = job.run_dir.parent() {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("creating {}", parent.display()))?;
    }
    let mut log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&job.log)
        .with_context(|| format!("opening {}", job.log.display()))?;
    use std::io::Write as _;
    writeln!(log, "# selfi {}", job.args.join(" "))
        .with_context(|| format!("writing {}", job.log.display()))?;
    let err = log
        .try_clone()
        .with_context(|| format!("opening {}", job.log.display()))?;
    let status = Command::new(exe)
        .args(&job.args)
        .env("NO_COLOR", "1")
        .stdin(Stdio::null())
        .stdout(log)
        .stderr(err)
        .status()
        .with_context(|| format!("starting {}", exe.display()))?;
    if status.success() {
        Ok(())
    } else {
        bail!(
            "exit {}",
            status
                .code()
                .map_or("by a signal".to_owned(), |c| c.to_string())
        )
    }
}
