#!/usr/bin/env python3
"""The SELFI online update (SPEC S8) in PyTorch, for the side-by-side ratio of
SPEC S14 against the Rust implementation (`crates/selfi-learn/src/online/selfi.rs`).

Same shapes and ops as the Rust code, on CPU, one thread by default:

    tau~ = clip(pi'(s', a_t) + clip(eps, -c, c), low, high)        target smoothing
    y    = r + gamma (1 - terminated) min_i Qbar'_i(s', tau~)       no J (J(s,tau) ~ gamma J(s',tau'))
    L_Q  = sum_i mean_B (y - Qbar_i(s, tau_t))^2                    -> Adam on Qbar_1, Qbar_2
    every 2nd update:
      L_pi = -mean_B [ J_sacson(s, pi(s)) + w Qbar_1(s, pi(s)) ]    -> Adam on pi
      targets <- (1 - rho) targets + rho online                     soft updates (BN stats too)

`J_sacson` is the full differentiable objective of `crates/selfi-learn/src/objective/`:
unicycle integration (dt = 1/3 s, 3 sub-steps), pose term with heading, geometry
squared hinge against the nearest of P masked points, pedestrian counterfactual
term with PedNet run on the plan and without the robot (one batch of 2 B K rows)
for K pedestrians, and the smoothness regularisation. Defaults are the Rust
defaults (`SelfiConfig`, `SacsonObjectiveConfig`, the `cpu` preset widths).

Inputs are synthetic (as `online/synthetic_transitions.rs`: random features, a
plan within the bounds, a goal ahead, P points on two walls, K pedestrians
walking towards the robot), drawn once from a fixed seed; the same batch is
used for every update. Warm-up updates are untimed, then `--updates` updates
are timed one by one.

Output (stdout, one line, machine-readable):

    pytorch_selfi_update batch=76 updates_per_s=XX.X ms_per_update=YY.Y threads=1 ...

Run: `bench/pytorch/.venv/bin/python bench/pytorch/selfi_update.py [--threads N]`
(see bench/pytorch/README.md; `bench/compare_selfi_update.sh` runs both sides).
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import statistics
import sys
import time
from dataclasses import dataclass, field

import torch
from torch import Tensor, nn


@dataclass
class Args:
    """Every knob, with the Rust default it mirrors."""

    threads: int = 1
    """Intra-op CPU threads (`torch.set_num_threads`). Default 1 (burn's Flex backend runs on one thread)."""
    batch: int = 76
    """Batch size B (SPEC S8: 38 online + 38 offline)."""
    feature_dim: int = 256
    """Cached encoder feature width F (the `cpu` preset's 256; the `paper` preset has 512)."""
    points: int = 256
    """Point-cloud slots P (`selfi_data::CLOUD_CAPACITY`)."""
    pedestrians: int = 8
    """Pedestrian slots K (`selfi_data::TRACK_CAPACITY`)."""
    warmup: int = 20
    """Untimed updates before timing."""
    updates: int = 200
    """Timed updates (half of them also update the actor and the targets)."""
    seed: int = 0
    """Seed of the weights, the inputs and the smoothing noise."""
    # SelfiConfig defaults.
    gamma: float = 0.97
    """TD discount (the paper)."""
    target_update_rate: float = 0.005
    """Polyak rate rho (TD3)."""
    learning_rate: float = 1e-4
    """Adam learning rate of actor and critics (the paper)."""
    adam_eps: float = 1e-5
    """Adam epsilon (burn's `AdamConfig` default; PyTorch's is 1e-8)."""
    foreach: bool = False
    """Adam's multi-tensor (`foreach`) implementation; PyTorch's CPU default is the per-tensor loop."""
    policy_delay: int = 2
    """Actor update every this many critic updates (the paper)."""
    target_noise: float = 0.2
    """Smoothing noise std, fraction of each component's half range (TD3)."""
    noise_clip: float = 0.5
    """Smoothing noise clip, same unit (TD3)."""
    q_weight_start: float = 0.1
    """Ramp of w in J + w Qbar: start."""
    q_weight_end: float = 1.0
    """Ramp of w: end."""
    q_weight_updates: int = 3000
    """Ramp of w: length (updates)."""
    robot_radius: float = 0.5
    """Actor input r_r (m)."""
    critic_output_init_scale: float = 1.0
    """Factor on the critics' output layer at init."""


# Network widths (actor.rs, critic.rs, presets.rs `cpu`; pednet.rs).
ACTOR_HIDDEN = (128, 64)
CRITIC_HIDDEN = (256, 256, 128, 64)
PEDNET_HIDDEN = 64
PEDNET_CODE = 32
HORIZON = 8
TRACK_LENGTH = 8
BN_MOMENTUM = 0.1
BN_EPS = 1e-5
V_BOUNDS = (0.0, 0.5)  # m/s
OMEGA_MAX = 1.0  # rad/s

# SacsonObjectiveConfig defaults (objective/*.rs).
J_GAMMA = 1.0
W_POSE, W_GEOM, W_PED, W_REG = 1.0, 10.0, 0.25, 1.0
UNICYCLE_DT, UNICYCLE_SUBSTEPS = 1.0 / 3.0, 3
POSE_FINAL, POSE_INTERMEDIATE, POSE_HEADING_LENGTH, POSE_SMOOTHING = 1.0, 0.1, 0.5, 0.05
GEOM_RADIUS = 0.5
PED_PERTURBATION, PED_INTRUSION, PED_INTIMATE = 1.0, 10.0, 1.0
PED_MAX_SPEED, PED_DT = 1.5, 1.0 / 3.0
REG_V, REG_OMEGA, REG_SOFT, REG_EXCESS = 1.0, 0.5, 0.7, 1.0
DISTANCE_EPSILON_SQ = 1e-8


def bn(n: int) -> nn.BatchNorm1d:
    return nn.BatchNorm1d(n, eps=BN_EPS, momentum=BN_MOMENTUM)


class Actor(nn.Module):
    """`feature ‖ a_prev ‖ r_r -> 128 -> 64 -> 16` (BN + ReLU), tanh scaled to the bounds."""

    def __init__(self, feature_dim: int) -> None:
        super().__init__()
        h0, h1 = ACTOR_HIDDEN
        self.fc0, self.bn0 = nn.Linear(feature_dim + 3, h0), bn(h0)
        self.fc1, self.bn1 = nn.Linear(h0, h1), bn(h1)
        self.fc2 = nn.Linear(h1, 2 * HORIZON)
        low = torch.tensor([V_BOUNDS[0], -OMEGA_MAX]).view(1, 1, 2)
        high = torch.tensor([V_BOUNDS[1], OMEGA_MAX]).view(1, 1, 2)
        self.register_buffer("low", low, persistent=False)
        self.register_buffer("span", 0.5 * (high - low), persistent=False)

    def forward(self, feature: Tensor, prev_action: Tensor, radius: Tensor) -> Tensor:
        """[B, F], [B, 2], [B, 1] -> [B, 8, 2]."""
        x = torch.cat([feature, prev_action, radius], 1)
        x = torch.relu(self.bn0(self.fc0(x)))
        x = torch.relu(self.bn1(self.fc1(x)))
        unit = torch.tanh(self.fc2(x)).reshape(-1, HORIZON, 2)
        return (unit + 1.0) * self.span + self.low


class Critic(nn.Module):
    """`feature ‖ tau -> 4 x (FC -> BN -> ReLU) -> FC`."""

    def __init__(self, feature_dim: int) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        d = feature_dim + 2 * HORIZON
        for h in CRITIC_HIDDEN:
            layers += [nn.Linear(d, h), bn(h), nn.ReLU()]
            d = h
        layers.append(nn.Linear(d, 1))
        self.net = nn.Sequential(*layers)

    def forward(self, feature: Tensor, tau: Tensor) -> Tensor:
        """[B, F], [B, 8, 2] -> [B, 1]."""
        return self.net(torch.cat([feature, tau.reshape(tau.shape[0], -1)], 1))


class TwinCritic(nn.Module):
    def __init__(self, feature_dim: int, output_scale: float) -> None:
        super().__init__()
        self.q1, self.q2 = Critic(feature_dim), Critic(feature_dim)
        with torch.no_grad():
            for q in (self.q1, self.q2):
                q.net[-1].weight.mul_(output_scale)
                q.net[-1].bias.mul_(output_scale)

    def forward(self, feature: Tensor, tau: Tensor) -> tuple[Tensor, Tensor]:
        return self.q1(feature, tau), self.q2(feature, tau)


class PedNet(nn.Module):
    """pednet.rs: code = MLP_enc([ped_past ‖ robot_past]); vel = v_max tanh(MLP_dec([code ‖ future ‖ present]))."""

    def __init__(self) -> None:
        super().__init__()
        h, c = PEDNET_HIDDEN, PEDNET_CODE
        self.encoder = nn.Sequential(
            nn.Linear(TRACK_LENGTH * 5, h), nn.ReLU(), nn.Linear(h, h), nn.ReLU(), nn.Linear(h, c)
        )
        self.decoder = nn.Sequential(
            nn.Linear(c + HORIZON * 3 + 1, h), nn.ReLU(), nn.Linear(h, h), nn.ReLU(),
            nn.Linear(h, HORIZON * 2),
        )

    def forward(self, ped_past: Tensor, robot_past: Tensor, future: Tensor, present: Tensor) -> Tensor:
        """[N, 8, 2], [N, 8, 3], [N, 8, 3], [N, 1] -> [N, 8, 2] positions."""
        n = ped_past.shape[0]
        last = ped_past[:, TRACK_LENGTH - 1 : TRACK_LENGTH]
        code = self.encoder(torch.cat([ped_past.reshape(n, -1), robot_past.reshape(n, -1)], 1))
        x = torch.cat([code, future.reshape(n, -1), present], 1)
        velocity = (torch.tanh(self.decoder(x)) * PED_MAX_SPEED).reshape(n, HORIZON, 2)
        return torch.cumsum(velocity * PED_DT, 1) + last


# ---------------------------------------------------------------- J_sacson


def unicycle(tau: Tensor) -> Tensor:
    """objective/unicycle.rs: [B, T, 2] -> poses p_1..p_T [B, T, 3] (explicit Euler, cumsums)."""
    b, t, _ = tau.shape
    s = UNICYCLE_SUBSTEPS
    h = UNICYCLE_DT / s
    fine = tau.unsqueeze(2).repeat(1, 1, s, 1).reshape(b, t * s, 2)
    v = fine[:, :, 0:1]
    dtheta = fine[:, :, 1:2] * h
    theta_after = torch.cumsum(dtheta, 1)
    theta_before = theta_after - dtheta
    advance = v * h
    x = torch.cumsum(advance * torch.cos(theta_before), 1)
    y = torch.cumsum(advance * torch.sin(theta_before), 1)
    fine_poses = torch.cat([x, y, theta_after], 2)
    return fine_poses.reshape(b, t, s, 3)[:, :, s - 1]


def pose_reward(poses: Tensor, goal: Tensor, step_weights: Tensor) -> Tensor:
    """objective/pose_reward.rs: -w_t (sqrt(|dxy|^2 + L^2 2(1-cos dtheta) + delta^2) - delta), [B, T]."""
    b, t, _ = poses.shape
    goal = goal.unsqueeze(1)
    delta_xy = poses[:, :, 0:2] - goal[:, :, 0:2]
    dtheta = poses[:, :, 2:3] - goal[:, :, 2:3]
    chord_sq = (1.0 - torch.cos(dtheta)) * 2.0
    dist_sq = delta_xy.square().sum(2, keepdim=True) + chord_sq * (POSE_HEADING_LENGTH**2)
    dist = torch.sqrt(dist_sq + POSE_SMOOTHING**2) - POSE_SMOOTHING
    return -(dist.reshape(b, t) * step_weights)


def geometry_reward(positions: Tensor, cloud: Tensor, mask: Tensor) -> Tensor:
    """objective/geometry_reward.rs: -max_p mask_p max(0, r_r - |x_t - q_p|)^2, [B, T]."""
    diff = positions.unsqueeze(2) - cloud.unsqueeze(1)  # [B, T, P, 2]
    dist = torch.sqrt(diff.square().sum(3) + DISTANCE_EPSILON_SQ)  # [B, T, P]
    hinge = torch.clamp_min(GEOM_RADIUS - dist, 0.0).square()
    masked = hinge * mask.unsqueeze(1)
    return -masked.max(2).values


def pedestrian_reward(
    pednet: PedNet, poses: Tensor, ped_past: Tensor, robot_past: Tensor, ped_mask: Tensor
) -> Tensor:
    """objective/pedestrian_reward.rs: counterfactual perturbation + intimate-distance hinge, [B, T]."""
    b, k = ped_past.shape[0], ped_past.shape[1]
    rows = b * k

    def per_ped(x: Tensor) -> Tensor:
        return x.unsqueeze(1).repeat(1, k, 1, 1).reshape(rows, HORIZON, 3)

    plan, past = per_ped(poses), per_ped(robot_past)
    ped = ped_past.reshape(rows, TRACK_LENGTH, 2)
    futures = torch.cat([plan, torch.zeros_like(plan)], 0)
    present = torch.cat([torch.ones(rows, 1), torch.zeros(rows, 1)], 0)
    predicted = pednet(torch.cat([ped, ped], 0), torch.cat([past, past], 0), futures, present)
    with_plan = predicted[:rows].reshape(b, k, HORIZON, 2)
    without_robot = predicted[rows:].reshape(b, k, HORIZON, 2)
    perturbation = (with_plan - without_robot).square().sum(3)  # [B, K, T]
    positions = poses[:, :, 0:2].unsqueeze(1)  # [B, 1, T, 2]
    dist = torch.sqrt((positions - with_plan).square().sum(3) + DISTANCE_EPSILON_SQ)
    intrusion = torch.clamp_min(PED_INTIMATE - dist, 0.0).square()
    penalty = perturbation * PED_PERTURBATION + intrusion * PED_INTRUSION
    return -(penalty * ped_mask.unsqueeze(2)).sum(1)


def regularization_reward(tau: Tensor, prev_action: Tensor) -> Tensor:
    """objective/regularization.rs: -(w_v dv^2 + w_w domega^2 + w_exc max(0, |omega| - soft)^2), [B, T]."""
    previous = torch.cat([prev_action.unsqueeze(1), tau[:, :-1]], 1)
    change = (tau - previous).square()
    smooth = change[:, :, 0:1] * REG_V + change[:, :, 1:2] * REG_OMEGA
    excess = torch.clamp_min(tau[:, :, 1:2].abs() - REG_SOFT, 0.0).square() * REG_EXCESS
    return -(smooth + excess).reshape(tau.shape[0], tau.shape[1])


def j_sacson(tau: Tensor, inputs: dict[str, Tensor], pednet: PedNet) -> Tensor:
    """objective/sacson_objective.rs: J = sum_t gamma^t (w_pose r^pose + w_geom r^geom + w_ped r^ped + w_reg r^reg), [B]."""
    poses = unicycle(tau)
    discount = inputs["discount"]

    def discounted(r: Tensor, w: float) -> Tensor:
        return (r * discount).sum(1) * w

    pose = discounted(pose_reward(poses, inputs["goal_pose"], inputs["pose_weights"]), W_POSE)
    geom = discounted(
        geometry_reward(poses[:, :, 0:2], inputs["point_cloud"], inputs["point_mask"]), W_GEOM
    )
    ped = discounted(
        pedestrian_reward(pednet, poses, inputs["ped_past"], inputs["robot_past"], inputs["ped_mask"]),
        W_PED,
    )
    reg = discounted(regularization_reward(tau, inputs["prev_action"]), W_REG)
    return pose + geom + ped + reg


# ---------------------------------------------------------------- the update


@dataclass
class Selfi:
    args: Args
    actor: Actor
    target_actor: Actor
    critic: TwinCritic
    target_critic: TwinCritic
    pednet: PedNet
    actor_optimizer: torch.optim.Optimizer
    critic_optimizer: torch.optim.Optimizer
    generator: torch.Generator
    updates: int = 0
    low: Tensor = field(default_factory=lambda: torch.tensor([V_BOUNDS[0], -OMEGA_MAX]).view(1, 1, 2))
    high: Tensor = field(default_factory=lambda: torch.tensor([V_BOUNDS[1], OMEGA_MAX]).view(1, 1, 2))

    @staticmethod
    def new(args: Args) -> "Selfi":
        torch.manual_seed(args.seed)
        actor = Actor(args.feature_dim)
        critic = TwinCritic(args.feature_dim, args.critic_output_init_scale)
        target_actor, target_critic = Actor(args.feature_dim), TwinCritic(args.feature_dim, 1.0)
        target_actor.load_state_dict(actor.state_dict())
        target_critic.load_state_dict(critic.state_dict())
        # Targets: eval-mode batch norm (running statistics), no gradients, as in Rust.
        for target in (target_actor, target_critic):
            target.eval().requires_grad_(False)
        pednet = PedNet().eval().requires_grad_(False)  # frozen; J's gradient flows through it
        adam = lambda m: torch.optim.Adam(
            m.parameters(), lr=args.learning_rate, eps=args.adam_eps, foreach=args.foreach
        )
        return Selfi(
            args=args,
            actor=actor.train(),
            target_actor=target_actor,
            critic=critic.train(),
            target_critic=target_critic,
            pednet=pednet,
            actor_optimizer=adam(actor),
            critic_optimizer=adam(critic),
            generator=torch.Generator().manual_seed(args.seed + 2),  # smoothing-noise stream
        )

    def q_weight(self) -> float:
        a = self.args
        f = min(self.updates / max(a.q_weight_updates, 1), 1.0)
        return a.q_weight_start + (a.q_weight_end - a.q_weight_start) * f

    def is_actor_update(self) -> bool:
        return (self.updates + 1) % self.args.policy_delay == 0

    def update(self, batch: dict[str, Tensor]) -> dict[str, float]:
        a = self.args
        w = self.q_weight()
        stats: dict[str, float] = {"w": w}

        # Critic target: TD3 target smoothing, clipped double Q, no J term.
        with torch.no_grad():
            target_plan = self.target_actor(batch["next_features"], batch["next_prev_action"], batch["radius"])
            half = 0.5 * (self.high - self.low)
            eps = torch.randn(target_plan.shape, generator=self.generator) * a.target_noise
            noise = eps.clamp(-a.noise_clip, a.noise_clip) * half
            smoothed = torch.maximum(torch.minimum(target_plan + noise, self.high), self.low)
            q1_next, q2_next = self.target_critic(batch["next_features"], smoothed)
            y = batch["reward"] + batch["not_terminated"] * torch.minimum(q1_next, q2_next) * a.gamma
        stats["td_target_mean"] = y.mean().item()

        # Critic step: sum_i mean_B (y - Qbar_i(s, tau_t))^2.
        q1, q2 = self.critic(batch["features"], batch["plan"])
        stats["q_mean"] = q1.mean().item()
        critic_loss = (q1 - y).square().mean() + (q2 - y).square().mean()
        stats["critic_loss"] = critic_loss.item()
        self.critic_optimizer.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_optimizer.step()

        if self.is_actor_update():
            # Actor step: maximise J(s, pi(s)) + w Qbar_1(s, pi(s)), through J (PedNet frozen) and
            # the critic (its parameter gradients are computed and discarded, as in Rust).
            tau = self.actor(batch["features"], batch["prev_action"], batch["radius"])
            j = j_sacson(tau, batch, self.pednet)
            q = self.critic.q1(batch["features"], tau).reshape(-1)
            actor_loss = -(j + q * w).mean()
            stats["actor_j"], stats["actor_q"] = j.mean().item(), q.mean().item()
            stats["actor_loss"] = actor_loss.item()
            self.actor_optimizer.zero_grad(set_to_none=True)
            actor_loss.backward()
            self.actor_optimizer.step()
            # Soft target updates, batch-norm running statistics included.
            with torch.no_grad():
                for target, online in ((self.target_critic, self.critic), (self.target_actor, self.actor)):
                    for (_, t), (_, o) in zip(target.state_dict().items(), online.state_dict().items()):
                        if t.is_floating_point():
                            t.lerp_(o, a.target_update_rate)
        self.updates += 1
        return stats


def synthetic_batch(args: Args) -> dict[str, Tensor]:
    """As online/synthetic_transitions.rs (and OnlineBatch / ObjectiveInputs), drawn from `args.seed`."""
    g = torch.Generator().manual_seed(args.seed + 1)
    b, f, p, k = args.batch, args.feature_dim, args.points, args.pedestrians

    def unit(lo: float, hi: float, *shape: int) -> Tensor:
        return lo + (hi - lo) * torch.rand(shape, generator=g)

    plan = torch.stack([unit(0.0, 0.5, b, HORIZON), unit(-1.0, 1.0, b, HORIZON)], 2)
    prev_action = torch.stack([unit(0.0, 0.5, b), unit(-1.0, 1.0, b)], 1)
    goal = torch.stack([unit(1.0, 4.0, b), unit(-1.5, 1.5, b), unit(-1.0, 1.0, b)], 1)
    offset = unit(-0.3, 0.3, b, 1)
    idx = torch.arange(p)
    xs = -2.0 + 8.0 * (idx // 2).float() / max(p // 2, 1)
    ys = torch.where(idx % 2 == 0, 1.5, -1.5).float()
    cloud = torch.stack([xs.expand(b, p), ys.expand(b, p) + offset], 2)
    back = (TRACK_LENGTH - 1 - torch.arange(TRACK_LENGTH)).float() / 3.0  # [8]
    x0, y0, v = unit(1.0, 6.0, b, k, 1), unit(-1.2, 1.2, b, k, 1), unit(0.5, 1.4, b, k, 1)
    ped_past = torch.stack([x0 + v * back, y0.expand(b, k, TRACK_LENGTH)], 3)
    robot_past = torch.stack(
        [-0.3 * back, torch.zeros(TRACK_LENGTH), torch.zeros(TRACK_LENGTH)], 1
    ).expand(b, TRACK_LENGTH, 3).contiguous()
    step_weights = torch.tensor([POSE_INTERMEDIATE] * (HORIZON - 1) + [POSE_FINAL]).view(1, HORIZON)
    discount = torch.tensor([J_GAMMA**t for t in range(HORIZON)]).view(1, HORIZON)
    return {
        "features": unit(-1.0, 1.0, b, f),
        "next_features": unit(-1.0, 1.0, b, f),
        "prev_action": prev_action,
        "next_prev_action": plan[:, 0].contiguous(),  # a_t, the first action of the executed plan
        "plan": plan,
        "reward": unit(-0.4, 0.5, b, 1),
        "not_terminated": torch.ones(b, 1),
        "radius": torch.full((b, 1), args.robot_radius),
        "goal_pose": goal,
        "point_cloud": cloud.contiguous(),
        "point_mask": torch.ones(b, p),
        "ped_past": ped_past.contiguous(),
        "ped_mask": torch.ones(b, k),
        "robot_past": robot_past,
        "pose_weights": step_weights,
        "discount": discount,
    }


def parse_args(argv: list[str]) -> Args:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    for f in dataclasses.fields(Args):
        flag = "--" + f.name.replace("_", "-")
        if isinstance(f.default, bool):
            parser.add_argument(flag, action=argparse.BooleanOptionalAction, default=f.default)
        else:
            parser.add_argument(flag, type=type(f.default), default=f.default, help=f"(default: {f.default})")
    args = Args(**vars(parser.parse_args(argv)))
    if args.threads < 1 or args.batch < 2 or args.updates < 1 or args.policy_delay < 1:
        parser.error("--threads, --updates and --policy-delay must be >= 1, --batch >= 2 (batch norm)")
    return args


def main(argv: list[str]) -> int:
    args = parse_args(argv)
    torch.set_num_threads(args.threads)
    torch.set_num_interop_threads(1)
    print(f"# config: {args}", file=sys.stderr)
    print(
        f"# torch {torch.__version__} on {platform.processor() or platform.machine()}, "
        f"threads={torch.get_num_threads()}",
        file=sys.stderr,
    )
    selfi = Selfi.new(args)
    batch = synthetic_batch(args)
    for _ in range(args.warmup):
        selfi.update(batch)
    critic_only_ms: list[float] = []
    actor_ms: list[float] = []
    all_ms: list[float] = []
    start = time.perf_counter()
    for _ in range(args.updates):
        actor = selfi.is_actor_update()
        t0 = time.perf_counter()
        stats = selfi.update(batch)
        all_ms.append((time.perf_counter() - t0) * 1e3)
        (actor_ms if actor else critic_only_ms).append(all_ms[-1])
    total_s = time.perf_counter() - start
    # Fastest window of `policy_delay` consecutive updates (one actor update each),
    # per update: the least load-sensitive figure, comparable to divan's "fastest".
    d = args.policy_delay
    windows = [sum(all_ms[i : i + d]) / d for i in range(0, len(all_ms) - d + 1, d)]
    for name, value in stats.items():
        if value != value:  # NaN
            print(f"non-finite {name} after {selfi.updates} updates", file=sys.stderr)
            return 1
    median = lambda xs: statistics.median(xs) if xs else float("nan")
    print(
        f"pytorch_selfi_update batch={args.batch} updates_per_s={args.updates / total_s:.1f} "
        f"ms_per_update={total_s * 1e3 / args.updates:.2f} threads={args.threads} "
        f"fastest_ms_per_update={min(windows, default=float('nan')):.2f} "
        f"critic_only_median_ms={median(critic_only_ms):.2f} actor_update_median_ms={median(actor_ms):.2f} "
        f"feature_dim={args.feature_dim} points={args.points} pedestrians={args.pedestrians} "
        f"updates={args.updates} adam_foreach={args.foreach} torch={torch.__version__}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
