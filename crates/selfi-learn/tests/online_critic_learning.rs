//! What SELFI's critic can learn (the fixes of the self-improvement review):
//! the previous action reaches it (actuator delay), a uniform shift of every
//! action in the batch has a gradient in the actor step (no batch-norm
//! cancellation), and on a small synthetic chain `Qbar` converges to
//! `r / (1 - gamma)` and ranks a penalised action below an unpenalised one.

mod online_support;

use burn::module::Module;
use burn::tensor::{Tensor, TensorData};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use selfi_core::constants::HORIZON;
use selfi_learn::backend::cpu_device;
use selfi_learn::online::{Method, Selfi, SelfiConfig, Transition, WSchedule};
use selfi_learn::{ActorOutput, Critic, CriticConfig, NetworkPreset};

use online_support::{F, objective_without_pedestrians, tiny_actor, transitions};

fn refs(t: &[Transition]) -> Vec<&Transition> {
    t.iter().collect()
}

fn selfi(config: SelfiConfig) -> Selfi {
    let (policy_config, actor) = tiny_actor(1);
    Selfi::new(config, &policy_config, &actor, None, &cpu_device()).unwrap()
}

/// A critic-only SELFI (`w = 0`) with discount `gamma`. The output layer
/// starts small (0.01 of its default scale, the default before issue 11's
/// tuning), so that these few thousand updates measure how values
/// propagate and rank, not how fast a random initial offset of order 1 (the
/// current default, `1.0`) decays on a reward scale of 0.1.
fn critic_config(gamma: f32) -> SelfiConfig {
    SelfiConfig {
        objective: objective_without_pedestrians(),
        q_weight: WSchedule::Constant(0.0),
        gamma,
        critic_output_init_scale: 0.01,
        ..SelfiConfig::default()
    }
}

/// `Qbar_1` in eval mode (running statistics) on each transition's
/// `(s, a_{t-1}, tau)`.
fn q_values(s: &Selfi, data: &[Transition]) -> Vec<f32> {
    let critic: Critic = s.critic().q1.valid();
    let device = cpu_device();
    let b = data.len();
    let features: Vec<f32> = data.iter().flat_map(|t| t.features.clone()).collect();
    let prev: Vec<f32> = data.iter().flat_map(|t| t.prev_action).collect();
    let plan: Vec<f32> = data.iter().flat_map(|t| t.plan.concat()).collect();
    let q = critic.forward(
        Tensor::from_data(TensorData::new(features, [b, F]), &device),
        Tensor::from_data(TensorData::new(prev, [b, 2]), &device),
        Tensor::from_data(TensorData::new(plan, [b, HORIZON, 2]), &device),
    );
    q.into_data().convert::<f32>().try_to_vec::<f32>().unwrap()
}

fn mean(v: impl IntoIterator<Item = f32>) -> f32 {
    let v: Vec<f32> = v.into_iter().collect();
    v.iter().sum::<f32>() / v.len() as f32
}

/// `n` transitions of one state `s -> s` (the same features before and
/// after), random previous actions, each with `plan` and `reward` from
/// `kind(i, prev_action)`.
fn chain(
    n: usize,
    seed: u64,
    kind: impl Fn(usize, [f32; 2]) -> ([f32; 2], f32),
) -> Vec<Transition> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut data = transitions(n, seed);
    let features: Vec<f32> = (0..F).map(|_| rng.random_range(-1.0..1.0)).collect();
    for (i, t) in data.iter_mut().enumerate() {
        t.features = features.clone();
        t.next_features = features.clone();
        t.prev_action = [rng.random_range(0.0..0.5), rng.random_range(-1.0..1.0)];
        let (action, reward) = kind(i, t.prev_action);
        t.plan = [action; HORIZON];
        t.reward = reward;
        t.terminated = false;
        t.truncated = false;
    }
    data
}

#[test]
fn a_uniform_shift_of_every_action_has_a_gradient_in_the_actor_step() {
    let device = cpu_device().autodiff();
    let config = NetworkPreset::Tiny.critic(ActorOutput::Sequence);
    let critic = config.init(&device);
    let b = 16;
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut values =
        |n: usize| -> Vec<f32> { (0..n).map(|_| rng.random_range(-1.0..1.0)).collect() };
    let features = Tensor::<2>::from_data(TensorData::new(values(b * F), [b, F]), &device);
    let prev = Tensor::<2>::from_data(TensorData::new(values(b * 2), [b, 2]), &device);
    let tau = Tensor::<3>::from_data(
        TensorData::new(values(b * HORIZON * 2), [b, HORIZON, 2]),
        &device,
    );
    // d/d(delta) mean_B Qbar(s, a_{t-1}, tau + delta), delta shared by the batch.
    let gradient = |running: bool| -> f32 {
        let delta = Tensor::<3>::zeros([1, HORIZON, 2], &device).require_grad();
        let shifted = tau.clone() + delta.clone().repeat_dim(0, b);
        let q = if running {
            critic.forward_running_stats(features.clone(), prev.clone(), shifted)
        } else {
            critic.forward(features.clone(), prev.clone(), shifted)
        };
        let grads = q.mean().backward();
        let g = delta.grad(&grads).unwrap();
        g.into_data()
            .convert::<f32>()
            .try_to_vec::<f32>()
            .unwrap()
            .iter()
            .map(|v| v.abs())
            .sum()
    };
    let (batch_stats, running_stats) = (gradient(false), gradient(true));
    // Batch statistics subtract the shift again: the gradient vanishes
    // (rounding only); the running statistics pass it on.
    assert!(batch_stats < 1e-5, "batch statistics: {batch_stats}");
    assert!(running_stats > 1e-3, "running statistics: {running_stats}");
}

#[test]
fn the_critic_sees_the_previous_action_and_learns_a_delayed_penalty() {
    // The bumper fires one step after the command that caused it: the
    // penalty depends on a_{t-1}, not on the plan the critic is asked about.
    let data = chain(64, 5, |i, prev| {
        let plan = [if i % 2 == 0 { 0.1 } else { 0.4 }, 0.0];
        (plan, if prev[0] > 0.25 { -0.3 } else { 0.1 })
    });
    let batch = refs(&data);
    let gap = |with_previous_action: bool| {
        let mut s = selfi(SelfiConfig {
            critic_previous_action: with_previous_action,
            ..critic_config(0.5)
        });
        for _ in 0..600 {
            s.update(&batch).unwrap();
        }
        let q = q_values(&s, &data);
        let (fast, slow): (Vec<_>, Vec<_>) = data
            .iter()
            .zip(q)
            .partition(|(t, _)| t.prev_action[0] > 0.25);
        mean(slow.into_iter().map(|(_, q)| q)) - mean(fast.into_iter().map(|(_, q)| q))
    };
    let (with, without) = (gap(true), gap(false));
    // With a_{t-1}: the delayed penalty (0.4 apart in r) is ranked; without,
    // nothing the critic sees tells the two apart.
    assert!(with > 0.2, "with the previous action: {with}");
    assert!(
        without.abs() < 0.05,
        "without the previous action: {without}"
    );
}

#[test]
fn on_a_synthetic_chain_qbar_converges_to_r_over_one_minus_gamma() {
    let gamma = 0.8;
    let r = 0.1;
    // Plans spread over the whole command range, so that the target's
    // smoothed pi'(s') lies among the data (no extrapolation to unseen
    // actions), and the same reward for every action.
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let plans: Vec<[f32; 2]> = (0..64)
        .map(|_| [rng.random_range(0.0..0.5), rng.random_range(-1.0..1.0)])
        .collect();
    let data = chain(64, 7, |i, _| (plans[i], r));
    let batch = refs(&data);
    // A learning rate at which the critic tracks its target, so that what
    // is measured is the Bellman propagation through the soft targets: time
    // constant 1 / (rho (1 - gamma)) = 1000 updates at rho = 0.005 when the
    // targets move on every update, twice that when they move only with the
    // actor (TD3's schedule, the code before the fix).
    let value_after = |every_update: bool| {
        let mut s = selfi(SelfiConfig {
            critic_learning_rate: 1e-3,
            critic_target_every_update: every_update,
            ..critic_config(gamma)
        });
        for _ in 0..3000 {
            s.update(&batch).unwrap();
        }
        mean(q_values(&s, &data))
    };
    let (every, with_actor) = (value_after(true), value_after(false));
    let fixed_point = r / (1.0 - gamma);
    // 1 - exp(-3) = 95 % of the way with a perfect tracker; the clipped
    // double Q and the tracking lag keep it somewhat below, never above.
    assert!(
        every > 0.7 * fixed_point && every < 1.05 * fixed_point,
        "Qbar {every}, r / (1 - gamma) = {fixed_point}"
    );
    assert!(
        every > with_actor + 0.1 * fixed_point,
        "targets every update {every} vs with the actor {with_actor}"
    );
}

#[test]
fn on_a_synthetic_chain_qbar_ranks_a_penalised_action_below_an_unpenalised_one() {
    let gamma = 0.8;
    // Two actions from the same state: slow (r = 0.1) and fast into a
    // contact (r = 0.1 + 0.2 - 0.3 - 0.2: more progress, the collision
    // penalty and the bumpy one).
    let data = chain(32, 9, |i, _| {
        if i % 2 == 0 {
            ([0.1, 0.0], 0.1)
        } else {
            ([0.45, 0.0], -0.2)
        }
    });
    let batch = refs(&data);
    let mut s = selfi(critic_config(gamma));
    for _ in 0..2000 {
        s.update(&batch).unwrap();
    }
    let q = q_values(&s, &data);
    let slow = mean(q.iter().step_by(2).copied());
    let fast = mean(q.iter().skip(1).step_by(2).copied());
    // Same successor, so the gap is the reward gap, 0.3.
    assert!(
        (slow - fast - 0.3).abs() < 0.1,
        "Qbar slow {slow}, fast {fast}: gap {}",
        slow - fast
    );
}

#[test]
fn the_previous_action_input_is_part_of_the_critic_layout() {
    let with = CriticConfig::new(F, ActorOutput::Sequence);
    let without = with.clone().with_previous_action(false);
    assert_eq!(with.input_dim(), F + 2 + 2 * HORIZON);
    assert_eq!(without.input_dim(), F + 2 * HORIZON);
    assert_eq!(with.num_params() - without.num_params(), 2 * with.hidden[0]);
}
