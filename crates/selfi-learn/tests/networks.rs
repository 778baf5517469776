//! Shapes, batch-norm modes, output bounds and gradients of the networks
//! (tiny preset, fast).

use burn::module::Module;
use burn::tensor::{Tensor, TensorData};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use selfi_learn::{
    ActorOutput, NetworkPreset, PolicyConfig, cpu_device, cpu_training_device, reseed,
};

fn random_tensor<const D: usize>(
    shape: [usize; D],
    low: f32,
    high: f32,
    seed: u64,
    device: &selfi_learn::Device,
) -> Tensor<D> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n: usize = shape.iter().product();
    let values: Vec<f32> = (0..n).map(|_| rng.random_range(low..high)).collect();
    Tensor::from_data(TensorData::new(values, shape), device)
}

fn to_vec<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_to_vec::<f32>().unwrap()
}

#[test]
fn shapes_of_every_network() {
    let device = cpu_device();
    let preset = NetworkPreset::Tiny;
    let h = preset.input_size();
    let encoder = preset.encoder().init(&device);
    let images = random_tensor([3, 48, h, h], 0.0, 1.0, 1, &device);
    let feature = encoder.forward(images);
    assert_eq!(feature.dims(), [3, 32]);

    let prev = random_tensor([3, 2], -1.0, 1.0, 2, &device);
    let radius = Tensor::<2>::ones([3, 1], &device) * 0.5;
    for (output, t) in [(ActorOutput::Sequence, 8), (ActorOutput::Single, 1)] {
        let actor = preset.actor(output).init(&device);
        let actions = actor.forward(feature.clone(), prev.clone(), radius.clone());
        assert_eq!(actions.dims(), [3, t, 2]);
        let twin = preset.critic(output).init_twin(&device);
        let (q1, q2) = twin.forward(feature.clone(), prev.clone(), actions.clone());
        assert_eq!(q1.dims(), [3, 1]);
        let min = to_vec(twin.min(feature.clone(), prev.clone(), actions));
        for ((m, a), b) in min.iter().zip(to_vec(q1)).zip(to_vec(q2)) {
            assert_eq!(*m, a.min(b));
        }
    }
}

#[test]
fn twin_critics_are_independent() {
    let device = cpu_device();
    let twin = NetworkPreset::Tiny
        .critic(ActorOutput::Sequence)
        .init_twin(&device);
    let w1 = to_vec(twin.q1.fc0.weight.val());
    let w2 = to_vec(twin.q2.fc0.weight.val());
    assert_ne!(w1, w2);
}

#[test]
fn actions_respect_bounds_for_extreme_inputs() {
    let device = cpu_device();
    let preset = NetworkPreset::Tiny;
    let actor = reseed(preset.actor(ActorOutput::Sequence).init(&device), 3);
    // Huge features saturate the tanh; both ends must stay inside the bounds.
    let feature = random_tensor([64, 32], -1000.0, 1000.0, 4, &device);
    let prev = random_tensor([64, 2], -1.0, 1.0, 5, &device);
    let radius = Tensor::<2>::ones([64, 1], &device) * 0.5;
    let actions = to_vec(actor.forward(feature, prev, radius));
    let (mut v_lo, mut v_hi) = (f32::MAX, f32::MIN);
    for pair in actions.chunks_exact(2) {
        assert!((0.0..=0.5).contains(&pair[0]), "v = {}", pair[0]);
        assert!((-1.0..=1.0).contains(&pair[1]), "omega = {}", pair[1]);
        v_lo = v_lo.min(pair[0]);
        v_hi = v_hi.max(pair[0]);
    }
    // Saturation reaches (close to) both ends of the v range.
    assert!(v_lo < 0.01 && v_hi > 0.49, "v range {v_lo}..{v_hi}");
}

#[test]
fn batch_norm_train_mode_uses_the_batch_and_eval_mode_does_not() {
    let train_device = cpu_training_device();
    let config = PolicyConfig::from_preset(NetworkPreset::Tiny, ActorOutput::Sequence);
    let policy = config.init_seeded(&train_device, 11);
    let h = config.input_size();
    let images = random_tensor([4, 48, h, h], 0.0, 1.0, 6, &train_device);
    let prev = random_tensor([4, 2], 0.0, 0.5, 7, &train_device);
    let radius = Tensor::<2>::ones([4, 1], &train_device) * 0.5;

    let running_before = to_vec(policy.encoder.bn0.running_mean.value_sync());
    let train_out = to_vec(policy.forward(images.clone(), prev.clone(), radius.clone()));
    let running_after = to_vec(policy.encoder.bn0.running_mean.value_sync());
    assert_ne!(
        running_before, running_after,
        "train mode updates running stats"
    );

    // Eval mode: a sample's output does not depend on the rest of the batch.
    let eval = policy.valid();
    let eval_device = cpu_device();
    let images = images.inner();
    let full = to_vec(eval.forward(images.clone(), prev.clone().inner(), radius.clone().inner()));
    let first = to_vec(eval.forward(
        images.clone().narrow(0, 0, 1),
        prev.clone().inner().narrow(0, 0, 1),
        Tensor::<2>::ones([1, 1], &eval_device) * 0.5,
    ));
    assert_eq!(&full[..16], first.as_slice());
    assert_ne!(full, train_out, "eval uses running stats, not batch stats");
    let running_eval = to_vec(eval.encoder.bn0.running_mean.value_sync());
    assert_eq!(
        running_eval, running_after,
        "eval mode leaves running stats alone"
    );
}

#[test]
fn gradients_reach_the_first_encoder_layer_and_valid_keeps_them() {
    let device = cpu_training_device();
    let config = PolicyConfig::from_preset(NetworkPreset::Tiny, ActorOutput::Single);
    let policy = config.init_seeded(&device, 12);
    // Taking an inference snapshot must not disable the original's gradients.
    let _snapshot = policy.valid();
    let h = config.input_size();
    let images = random_tensor([4, 48, h, h], 0.0, 1.0, 8, &device);
    let prev = random_tensor([4, 2], 0.0, 0.5, 9, &device);
    let radius = Tensor::<2>::ones([4, 1], &device) * 0.5;
    let loss = policy.forward(images, prev, radius).powi_scalar(2).sum();
    let grads = loss.backward();
    let g = policy
        .encoder
        .conv0
        .weight
        .grad(&grads)
        .expect("conv0 weight gradient");
    let g = to_vec(g);
    assert!(g.iter().any(|v| *v != 0.0) && g.iter().all(|v| v.is_finite()));
}

#[test]
fn seeded_init_is_reproducible() {
    let device = cpu_device();
    let config = PolicyConfig::from_preset(NetworkPreset::Tiny, ActorOutput::Sequence);
    let a = config.init_seeded(&device, 5);
    let b = config.init_seeded(&device, 5);
    assert_eq!(
        to_vec(a.encoder.conv3.weight.val()),
        to_vec(b.encoder.conv3.weight.val())
    );
    assert_eq!(
        to_vec(a.actor.fc2.bias.unwrap().val()),
        to_vec(b.actor.fc2.bias.unwrap().val())
    );
}

#[test]
fn preset_sizes_are_as_documented() {
    let paper = PolicyConfig::from_preset(NetworkPreset::Paper, ActorOutput::Sequence);
    assert_eq!(paper.preset_name(), "paper");
    assert_eq!(paper.encoder.feature_dim(), 512);
    // Param count from the config matches the built module.
    let tiny = PolicyConfig::from_preset(NetworkPreset::Tiny, ActorOutput::Sequence);
    // burn's count includes the batch-norm running mean and variance; ours
    // counts trainable parameters only.
    let built = tiny.init(&cpu_device());
    let bn_encoder: usize = tiny.encoder.layers.iter().map(|l| l.out_channels).sum();
    let bn_actor: usize = tiny.actor.hidden.iter().sum();
    assert_eq!(
        built.num_params(),
        tiny.num_params() + 2 * (bn_encoder + bn_actor)
    );
    let critic = NetworkPreset::Tiny.critic(ActorOutput::Sequence);
    let bn_critic: usize = critic.hidden.iter().sum();
    assert_eq!(
        critic.init(&cpu_device()).num_params(),
        critic.num_params() + 2 * bn_critic
    );
}
