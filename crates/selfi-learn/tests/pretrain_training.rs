//! A few hundred steps on the tiny preset lower the loss; PedNet learns the
//! synthetic pedestrians; `selfi pretrain` refuses what it cannot continue.

mod pretrain_support;

use selfi_learn::NetworkPreset;
use selfi_learn::backend::cpu_device;
use selfi_learn::pednet::PedNetConfig;
use selfi_learn::pretrain::{
    HindsightSampler, LoadedDataset, PretrainConfig, PretrainError, PretrainMethod, SacsonTrainer,
    host_batch, load_pednet, pednet_samples, run_pretrain, save_pednet, step_rng,
};

fn mean(v: &[f32]) -> f32 {
    v.iter().sum::<f32>() / v.len() as f32
}

#[test]
fn sacson_pretraining_lowers_the_loss() {
    let dir = pretrain_support::scratch("sacson-loss");
    pretrain_support::write_dataset(&dir, 2, 60);
    let data = LoadedDataset::load(&dir).unwrap();
    let mut config = PretrainConfig::new(PretrainMethod::Sacson, NetworkPreset::Tiny);
    config.batch_size = 16;
    config.learning_rate = 1e-3;
    config.objective.pedestrian_weight = 0.0;
    config.validate().unwrap();
    let sampler = HindsightSampler::new(&data, config.hindsight, false).unwrap();
    let mut trainer = SacsonTrainer::new(&config, None, &cpu_device()).unwrap();
    let losses: Vec<f32> = (0..300)
        .map(|step| {
            let picks = sampler.draw(&mut step_rng(0, step), config.batch_size);
            let batch = host_batch(&data, &picks, 16, false);
            let values = trainer.step(&batch).unwrap();
            assert!(values.iter().all(|v| v.is_finite()), "{values:?}");
            values[0]
        })
        .collect();
    let (first, last) = (mean(&losses[..30]), mean(&losses[270..]));
    assert!(last < 0.7 * first, "loss {first} -> {last}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn full_sacson_objective_runs_with_a_pednet_checkpoint() {
    let dir = pretrain_support::scratch("sacson-full");
    pretrain_support::write_dataset(&dir, 2, 40);
    let out = pretrain_support::scratch("sacson-full-out");
    let pednet_path = out.join("random-pednet.safetensors");
    let net = PedNetConfig::default().init(&cpu_device(), 4).unwrap();
    save_pednet(
        &pednet_path,
        &net,
        &PedNetConfig::default(),
        serde_json::Value::Null,
        0,
    )
    .unwrap();
    let run = out.join("run");
    let mut config = PretrainConfig::new(PretrainMethod::Sacson, NetworkPreset::Tiny);
    config.steps = 10;
    config.batch_size = 8;
    config.log_every = 1;
    // Without the PedNet checkpoint the config is refused, naming the field.
    let err = run_pretrain(&config, &dir, &run, false, &mut |_| {}).unwrap_err();
    assert!(err.to_string().contains("pednet_checkpoint"), "{err}");
    assert!(!run.exists(), "a refused run must not write anything");
    config.pednet_checkpoint = Some(pednet_path);
    let report = run_pretrain(&config, &dir, &run, false, &mut |_| {}).unwrap();
    assert!(report.final_loss.is_some_and(f32::is_finite));
    let csv = std::fs::read_to_string(run.join("loss.csv")).unwrap();
    assert_eq!(
        csv.lines().next(),
        Some("step,samples,loss,pose,geometry,pedestrian,regularization")
    );
    assert_eq!(csv.lines().count(), 11);
    // A policy checkpoint is not a PedNet.
    let err = load_pednet(&report.checkpoint, &cpu_device()).unwrap_err();
    assert!(err.to_string().contains("not a PedNet"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn pednet_pretraining_lowers_the_loss_and_saves_a_loadable_checkpoint() {
    let dir = pretrain_support::scratch("pednet-data");
    pretrain_support::write_dataset(&dir, 3, 50);
    let data = LoadedDataset::load(&dir).unwrap();
    let samples = pednet_samples(&data);
    // 2 pedestrians x (rows with 8 future rows) per trajectory.
    assert_eq!(samples.len(), 2 * (42 + 17 + 17 + 42));
    assert!(samples.iter().any(|s| s.near_robot));
    let out = pretrain_support::scratch("pednet-out");
    let mut config = PretrainConfig::new(PretrainMethod::Pednet, NetworkPreset::Tiny);
    config.steps = 300;
    config.batch_size = 64;
    config.learning_rate = 1e-3;
    let report = run_pretrain(&config, &dir, &out, false, &mut |_| {}).unwrap();
    let csv = std::fs::read_to_string(out.join("loss.csv")).unwrap();
    let losses: Vec<f32> = csv
        .lines()
        .skip(1)
        .map(|l| l.rsplit(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(losses.len(), 30);
    assert!(losses[29] < 0.5 * losses[0], "{losses:?}");
    let eval = report.pednet.unwrap();
    assert!(eval.pednet.count > 0 && eval.pednet.ade.is_finite());
    load_pednet(&report.checkpoint, &cpu_device()).unwrap();
    assert!(out.join("loss.svg").exists() && out.join("config.json").exists());
    // A second run into the same directory without --resume is refused.
    let again = run_pretrain(&config, &dir, &out, false, &mut |_| {}).unwrap_err();
    assert!(matches!(again, PretrainError::Resume { .. }), "{again}");
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&out);
}
