//! The pre-training driver: loads the dataset, builds the trainer of the
//! method, runs the optimiser steps with hindsight batches, logs the losses,
//! writes periodic atomic checkpoints and resumes from them bit-for-bit.
//!
//! Checkpoint directory layout: `latest.safetensors` (policy methods: the
//! networks, optimizer state, counters, resolved config; loadable by
//! `selfi eval --controller checkpoint:PATH`), `config.json` (the resolved
//! config), `loss.csv`, `loss.svg`; for PedNet `latest.safetensors` is its
//! training state (weights, Adam, counters, config; see
//! [`crate::pretrain::pednet_checkpoint`]), and the trained network goes to
//! `pednet.safetensors` with `pednet_eval.json` at the end.

use std::path::{Path, PathBuf};
use std::time::Instant;

use burn::tensor::Device;
use serde::Serialize;

use crate::checkpoint::{Checkpoint, CheckpointWriter, write_atomic};
use crate::pednet_training::{
    PedNetEvaluation, PedNetTrainer, PedNetTrainingConfig, evaluate_pednet, split_by_episode,
};
use crate::pretrain::batch_sampler::{HindsightSampler, step_rng};
use crate::pretrain::loaded_dataset::LoadedDataset;
use crate::pretrain::loss_log::LossLog;
use crate::pretrain::pednet_checkpoint::{
    load_pednet, restore_pednet_state, save_pednet, save_pednet_state,
};
use crate::pretrain::pednet_from_dataset::{pednet_samples, with_robot_future_dropout};
use crate::pretrain::policy_batch::host_batch;
use crate::pretrain::policy_trainer::PolicyTrainer;
use crate::pretrain::pretrain_config::{PretrainConfig, PretrainMethod};
use crate::pretrain::pretrain_error::PretrainError;
use crate::pretrain::sacson_trainer::SacsonTrainer;
use crate::pretrain::td3bc_trainer::Td3BcTrainer;
use crate::pretrain::train_state::{
    CONFIG_FILE, SAMPLES_COUNTER, STEP_COUNTER, latest_checkpoint, resume_step,
};

/// File name of the PedNet checkpoint.
pub const PEDNET_CHECKPOINT: &str = "pednet.safetensors";
/// File name of the PedNet evaluation.
pub const PEDNET_EVALUATION: &str = "pednet_eval.json";

/// Reported after every optimiser step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PretrainProgress {
    /// Steps done (including those before a resume).
    pub step: u64,
    /// Steps in total.
    pub total: u64,
    /// Samples per second of this process so far.
    pub samples_per_second: f64,
    /// Loss of the last step.
    pub loss: f32,
}

/// What a run did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PretrainReport {
    /// The method.
    pub method: PretrainMethod,
    /// Step the run started from (0, or the resumed checkpoint's).
    pub start_step: u64,
    /// Steps done in total.
    pub steps: u64,
    /// Training samples per epoch (hindsight anchors, or PedNet samples of the training split).
    pub samples_per_epoch: usize,
    /// Samples per second of this process.
    pub samples_per_second: f64,
    /// Seconds per epoch at that rate.
    pub seconds_per_epoch: f64,
    /// Wall time of this process (s).
    pub wall_seconds: f64,
    /// Mean loss of the last logging interval.
    pub final_loss: Option<f32>,
    /// The checkpoint written.
    pub checkpoint: PathBuf,
    /// PedNet only: held-out ADE/FDE next to constant velocity.
    pub pednet: Option<PedNetEvaluation>,
}

/// Runs `config` on the dataset in `data_dir`, writing to `out_dir`.
///
/// Without `resume`, an `out_dir` that already holds a checkpoint is refused
/// (nothing is written). With `resume`, the run continues from
/// `out_dir/latest.safetensors` if its config matches (all but `steps`).
///
/// # Errors
///
/// Any [`PretrainError`]; a bad config or dataset changes nothing on disk.
pub fn run_pretrain(
    config: &PretrainConfig,
    data_dir: &Path,
    out_dir: &Path,
    resume: bool,
    progress: &mut dyn FnMut(&PretrainProgress),
) -> Result<PretrainReport, PretrainError> {
    config.validate()?;
    let latest = latest_checkpoint(out_dir);
    if !resume && (latest.exists() || out_dir.join(PEDNET_CHECKPOINT).exists()) {
        return Err(PretrainError::Resume {
            path: out_dir.to_path_buf(),
            reason: "the directory already holds a checkpoint: pass --resume to continue it, or choose another --out".into(),
        });
    }
    let device = config.device.inference_device()?;
    let data = LoadedDataset::load(data_dir)?;
    match config.method {
        PretrainMethod::Pednet => run_pednet(config, &data, out_dir, resume, &device, progress),
        PretrainMethod::Sacson | PretrainMethod::PoseOnly => {
            let pednet = match &config.pednet_checkpoint {
                Some(path)
                    if config.method == PretrainMethod::Sacson
                        && config.objective.pedestrian_weight > 0.0 =>
                {
                    Some(load_pednet(path, &device)?.0)
                }
                _ => None,
            };
            let mut trainer = SacsonTrainer::new(config, pednet, &device)?;
            run_policy(config, &data, out_dir, resume, &mut trainer, progress)
        }
        PretrainMethod::Td3bc => {
            let mut trainer = Td3BcTrainer::new(config, &device)?;
            run_policy(config, &data, out_dir, resume, &mut trainer, progress)
        }
    }
}

fn create_dir(dir: &Path) -> Result<(), PretrainError> {
    std::fs::create_dir_all(dir).map_err(|e| PretrainError::io(dir, e))
}

fn write_config(config: &PretrainConfig, out_dir: &Path) -> Result<(), PretrainError> {
    let text = serde_json::to_string_pretty(&config.to_json()).unwrap_or_default();
    write_atomic(&out_dir.join(CONFIG_FILE), text.as_bytes())?;
    Ok(())
}

/// The policy loop shared by every [`PolicyTrainer`].
fn run_policy(
    config: &PretrainConfig,
    data: &LoadedDataset,
    out_dir: &Path,
    resume: bool,
    trainer: &mut dyn PolicyTrainer,
    progress: &mut dyn FnMut(&PretrainProgress),
) -> Result<PretrainReport, PretrainError> {
    let sampler = HindsightSampler::new(data, config.hindsight, trainer.needs_next_state())?;
    let meta = trainer
        .checkpoint_meta(config.method.name())
        .with_config(config.to_json());
    let latest = latest_checkpoint(out_dir);
    let start = if resume {
        let checkpoint = Checkpoint::read(&latest)?;
        checkpoint.expect_architecture(&meta)?;
        let step = resume_step(&checkpoint, config)?;
        trainer.restore(&checkpoint)?;
        step
    } else {
        0
    };
    create_dir(out_dir)?;
    write_config(config, out_dir)?;
    let mut log = LossLog::open(out_dir, trainer.columns(), resume.then_some(start));
    let size = trainer.input_size();
    let next_state = trainer.needs_next_state();
    let batch_size = config.batch_size as u64;
    let started = Instant::now();
    let save =
        |trainer: &dyn PolicyTrainer, step: u64, log: &LossLog| -> Result<(), PretrainError> {
            let meta = meta
                .clone()
                .with_counter(STEP_COUNTER, step)
                .with_counter(SAMPLES_COUNTER, step * batch_size);
            let mut writer = CheckpointWriter::new(meta);
            trainer.add_to_checkpoint(&mut writer)?;
            writer.write(&latest)?;
            log.write()
        };
    let mut skipped = 0u64;
    for step in start..config.steps {
        let mut rng = step_rng(config.seed, step);
        let picks = sampler.draw(&mut rng, config.batch_size);
        let batch = host_batch(data, &picks, size, next_state);
        let values = match trainer.train_step(step, &batch, &mut rng) {
            Ok(values) => values,
            Err(e @ PretrainError::NonFiniteLoss { .. }) => {
                skipped += 1;
                tracing::warn!("{e} ({skipped} so far)");
                if skipped >= config.max_nonfinite_steps {
                    return Err(PretrainError::Diverged {
                        step,
                        skipped,
                        limit: config.max_nonfinite_steps,
                        checkpoint: latest.clone(),
                    });
                }
                vec![f32::NAN; trainer.columns().len()]
            }
            Err(e) => return Err(e),
        };
        let last_loss = values[0];
        log.record(values);
        let done = step + 1;
        if done.is_multiple_of(config.log_every) || done == config.steps {
            log.flush(done, done * batch_size);
        }
        if done.is_multiple_of(config.checkpoint_every) || done == config.steps {
            save(trainer, done, &log)?;
        }
        let elapsed = started.elapsed().as_secs_f64().max(1e-9);
        progress(&PretrainProgress {
            step: done,
            total: config.steps,
            samples_per_second: (done - start) as f64 * batch_size as f64 / elapsed,
            loss: last_loss,
        });
    }
    if start >= config.steps {
        save(trainer, start, &log)?;
    }
    let wall = started.elapsed().as_secs_f64();
    let rate = (config.steps.saturating_sub(start) * batch_size) as f64 / wall.max(1e-9);
    Ok(PretrainReport {
        method: config.method,
        start_step: start,
        steps: config.steps.max(start),
        samples_per_epoch: sampler.anchors(),
        samples_per_second: rate,
        seconds_per_epoch: sampler.anchors() as f64 / rate.max(1e-9),
        wall_seconds: wall,
        final_loss: log.rows().last().map(|r| r.values[0]),
        checkpoint: latest,
        pednet: None,
    })
}

fn run_pednet(
    config: &PretrainConfig,
    data: &LoadedDataset,
    out_dir: &Path,
    resume: bool,
    device: &Device,
    progress: &mut dyn FnMut(&PretrainProgress),
) -> Result<PretrainReport, PretrainError> {
    let samples = pednet_samples(data);
    let training = PedNetTrainingConfig {
        net: config.pednet.net,
        steps: config.steps as usize,
        batch_size: config.batch_size,
        learning_rate: config.learning_rate,
        validation_fraction: config.pednet.validation_fraction,
        near_weight: config.pednet.near_weight,
        seed: config.seed,
    };
    let (train, held_out) = split_by_episode(&samples, training.validation_fraction, training.seed);
    if train.is_empty() || held_out.is_empty() {
        return Err(PretrainError::NotEnoughData {
            dir: data.dir().to_path_buf(),
            reason: format!(
                "PedNet needs pedestrian tracks from at least two episodes ({} samples found)",
                samples.len()
            ),
        });
    }
    let train_samples = with_robot_future_dropout(
        train.iter().map(|&i| samples[i]).collect(),
        config.pednet.robot_future_dropout,
        config.seed,
    );
    let held_out: Vec<_> = held_out.iter().map(|&i| samples[i]).collect();
    let samples_per_epoch = train_samples.len();
    let mut trainer = PedNetTrainer::new(training, train_samples, device)?;
    // The split, the dropout copies and the initial weights are functions of
    // the config; the checkpoint holds the rest (weights, Adam, step, batch
    // RNG position), so a resumed run continues bit-for-bit.
    let latest = latest_checkpoint(out_dir);
    let start = if resume {
        restore_pednet_state(&Checkpoint::read(&latest)?, config, &mut trainer)?
    } else {
        0
    };
    create_dir(out_dir)?;
    write_config(config, out_dir)?;
    let mut log = LossLog::open(out_dir, &["loss"], resume.then_some(start));
    let save = |trainer: &PedNetTrainer, log: &LossLog| -> Result<(), PretrainError> {
        save_pednet_state(&latest, trainer, config)?;
        log.write()
    };
    let started = Instant::now();
    let batch_size = config.batch_size as u64;
    for step in start..config.steps {
        let loss = trainer.step();
        log.record(vec![loss]);
        let done = step + 1;
        if done.is_multiple_of(config.log_every) || done == config.steps {
            log.flush(done, done * batch_size);
        }
        if done.is_multiple_of(config.checkpoint_every) || done == config.steps {
            save(&trainer, &log)?;
        }
        let elapsed = started.elapsed().as_secs_f64().max(1e-9);
        progress(&PretrainProgress {
            step: done,
            total: config.steps,
            samples_per_second: (done - start) as f64 * batch_size as f64 / elapsed,
            loss,
        });
    }
    if start >= config.steps {
        save(&trainer, &log)?;
    }
    let wall = started.elapsed().as_secs_f64();
    let steps = config.steps.max(start);
    let net = trainer.into_net();
    let evaluation = evaluate_pednet(&net, &held_out, device);
    let path = out_dir.join(PEDNET_CHECKPOINT);
    let extra = serde_json::json!({ "run": config.to_json(), "validation": evaluation });
    save_pednet(&path, &net, &config.pednet.net, extra, steps)?;
    let eval_text = serde_json::to_string_pretty(&evaluation).unwrap_or_default();
    write_atomic(&out_dir.join(PEDNET_EVALUATION), eval_text.as_bytes())?;
    log.write()?;
    let rate = (config.steps.saturating_sub(start) * batch_size) as f64 / wall.max(1e-9);
    Ok(PretrainReport {
        method: config.method,
        start_step: start,
        steps,
        samples_per_epoch,
        samples_per_second: rate,
        seconds_per_epoch: samples_per_epoch as f64 / rate.max(1e-9),
        wall_seconds: wall,
        final_loss: log.rows().last().map(|r| r.values[0]),
        checkpoint: path,
        pednet: Some(evaluation),
    })
}
