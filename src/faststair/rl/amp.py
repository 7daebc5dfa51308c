"""The AMP baseline's core (Peng et al., "AMP: Adversarial Motion Priors for Stylized
Physics-Based Character Control", SIGGRAPH 2021): a discriminator on consecutive AMP-state
pairs (s, s'), its least-squares GAN loss with a gradient penalty on the reference (expert)
samples, the bounded style reward it gives the policy, the replay buffer of the policy's
pairs and the task/style reward mix. Plain torch: the caller (a PPO subclass or a runner)
builds the AMP states, draws expert pairs from the reference clips and calls these pieces.

The AMP state s (the caller's to build, one row per env, ``[B, D]``), in the base frame
where it is a vector, as the legged-robot AMP ports use it (Escontrela et al., IROS 2022):

- base height above the terrain ``[B, 1]``;
- base linear velocity ``[B, 3]`` and angular velocity ``[B, 3]``, base frame;
- projected gravity ``[B, 3]`` (the world's -z in the base frame: the base's roll and pitch);
- joint positions ``[B, J]`` and velocities ``[B, J]``;
- key body positions (feet, hands, ...) relative to the base, base frame ``[B, 3 K]``;

so D = 13 + 2 J + 3 K. (The AMP baseline's own state, `faststair.tasks.mdp.amp_state`, keeps
the velocities, gravity and joints only: D = 9 + 2 J; its docstring says why.) The
discriminator sees a pair x = [s, s'] ``[B, 2 D]``
(`make_pairs`), s' one control step (the env's ``step_dt``) after s; the reference clips
must be resampled at that step, and their states built by the same function as the
policy's. After a reset the env's next observation is the new episode's first state: the
pair of an env that just ended must use its terminal state as s' or be left out, else the
discriminator learns from pairs no motion has.

Sign convention: D is trained towards +1 on expert pairs and -1 on policy pairs (LSGAN,
Mao et al. 2017, with Peng et al.'s targets), so D > 0 reads "looks like the clips".
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import torch
import torch.nn as nn

ACTIVATIONS: dict[str, type[nn.Module]] = {
  "relu": nn.ReLU,
  "elu": nn.ELU,
  "tanh": nn.Tanh,
  "silu": nn.SiLU,
}
"""The hidden-layer activations `AmpDiscriminatorCfg.activation` may name."""

NORMALIZER_EPS = 1e-2
"""Added to the running std before dividing, in the feature's own units, as rsl_rl's
EmpiricalNormalization does: a feature constant over the data (std 0) is scaled by
1/eps rather than by 1/0."""


@dataclass(kw_only=True, frozen=True)
class AmpDiscriminatorCfg:
  """The discriminator, its update and the reward it gives. Defaults: Peng et al. 2021's
  network and penalty weight; the logit regularisation of the IsaacGymEnvs/ASE AMP configs."""

  hidden_dims: tuple[int, ...] = (1024, 512)
  """Hidden layer widths (Peng et al. 2021: 1024, 512; smaller ones for tests and CPUs)."""
  activation: str = "relu"
  """Hidden-layer activation, a key of `ACTIVATIONS` (Peng et al.: ReLU)."""
  grad_penalty_weight: float = 10.0
  """w_gp of Peng et al. 2021 Eq. 8, whose penalty term is (w_gp / 2) E_expert ||grad D||^2
  beside the two unit-weight least-squares terms. `lsgan_loss` halves those terms, so
  `discriminator_step` adds (w_gp / 4) `gradient_penalty` to keep the paper's ratio. The
  legged-robot ports (AMP_for_hardware, amp-rsl-rl's R1) add lambda * gp to the same halved
  loss with lambda = 10: that is w_gp = 4 lambda = 40 here."""
  logit_reg_weight: float = 0.05
  """Weight of sum(W_out^2), the squared weights of the output layer: keeps the logits from
  growing without bound once the two sets separate (IsaacGymEnvs/ASE AMP: 0.05)."""
  style_reward_scale: float = 1.0
  """The style reward's scale: `style_reward` lies in [0, scale]."""
  style_share: float = 0.5
  """The style reward's share of the reward PPO sees, in [0, 1] (`mixed_reward`):
  r = (1 - share) r_task + share r_style (Peng et al. Eq. 4 with w_G + w_S = 1)."""
  learning_rate: float = 1e-4
  """Adam step size of the discriminator's own optimiser (`make_optimizer`)."""
  replay_buffer_size: int = 100_000
  """Policy pairs the `ReplayBuffer` keeps (the newest; FIFO overwrite)."""

  def __post_init__(self) -> None:
    if not self.hidden_dims or any(int(h) < 1 for h in self.hidden_dims):
      raise ValueError(f"hidden_dims must be non-empty positive widths, got {self.hidden_dims}")
    if self.activation not in ACTIVATIONS:
      raise ValueError(f"activation must be one of {sorted(ACTIVATIONS)}, got {self.activation!r}")
    for name in ("grad_penalty_weight", "logit_reg_weight", "style_reward_scale"):
      value = getattr(self, name)
      if not (math.isfinite(value) and value >= 0.0):
        raise ValueError(f"{name} must be finite and >= 0, got {value}")
    _check_share(self.style_share)
    if not (math.isfinite(self.learning_rate) and self.learning_rate > 0.0):
      raise ValueError(f"learning_rate must be > 0, got {self.learning_rate}")
    if not 1 <= self.replay_buffer_size <= MAX_REPLAY:
      raise ValueError(
        f"replay_buffer_size must be in [1, {MAX_REPLAY}], got {self.replay_buffer_size}"
      )


def _check_share(share: float) -> None:
  if not (0.0 <= share <= 1.0):
    raise ValueError(f"style_share must lie in [0, 1], got {share}")


def make_pairs(states: torch.Tensor, next_states: torch.Tensor) -> torch.Tensor:
  """The discriminator's input x = [s, s'] ``[B, 2 D]`` from s ``[B, D]`` and s' ``[B, D]``."""
  if states.ndim != 2 or states.shape != next_states.shape:
    raise ValueError(
      f"states and next_states must both be [B, D], got {tuple(states.shape)} and "
      f"{tuple(next_states.shape)}"
    )
  return torch.cat((states, next_states), dim=-1)


class RunningNormalizer(nn.Module):
  """Running mean and variance of D-dimensional rows; normalises x as
  (x - mean) / (std + `NORMALIZER_EPS`). Starts at mean 0, std 1.

  `update` merges a batch's population statistics into the running ones exactly (Chan et
  al. 1979): with n rows so far and m new ones, delta = mean_b - mean,
  mean <- mean + delta m / (n + m), var <- (n var + m var_b + delta^2 n m / (n + m)) / (n + m),
  so after any sequence of updates they are the mean and the population variance of every
  row seen."""

  def __init__(self, dim: int) -> None:
    super().__init__()
    if dim < 1:
      raise ValueError(f"dim must be >= 1, got {dim}")
    self.dim = dim
    self.register_buffer("mean", torch.zeros(dim))
    self.register_buffer("var", torch.ones(dim))
    # float64: a float32 count stops growing at 2^24 rows, a few minutes of a big run.
    self.register_buffer("count", torch.zeros((), dtype=torch.float64))

  def forward(self, x: torch.Tensor) -> torch.Tensor:
    """x ``[..., D]`` normalised, same shape."""
    return (x - self.mean) / (self.var.sqrt() + NORMALIZER_EPS)

  @torch.no_grad()
  def update(self, x: torch.Tensor) -> None:
    """Merge the rows of x ``[N, D]`` into the statistics."""
    if x.ndim != 2 or x.shape[1] != self.dim:
      raise ValueError(f"expected rows [N, {self.dim}], got {tuple(x.shape)}")
    m = x.shape[0]
    if m == 0:
      return
    x = x.to(self.mean.dtype)
    mean_b = x.mean(dim=0)
    var_b = x.var(dim=0, unbiased=False)
    n = self.count.item()
    total = n + m
    delta = mean_b - self.mean
    self.mean += delta * (m / total)
    self.var.copy_((n * self.var + m * var_b + delta.square() * (n * m / total)) / total)
    self.count += m


class AmpDiscriminator(nn.Module):
  """D(s, s'): x = [s, s'] ``[B, 2 D]`` -> ``[B]``.

  Each half of x is normalised by one `RunningNormalizer` over the D state features (s and
  s' are the same features, so they share the statistics), then an MLP (`cfg.hidden_dims`,
  `cfg.activation`) maps the normalised pair to one unbounded score. `normalize` and `score`
  are the two stages: the gradient penalty is taken at the MLP's input, the normalised pair,
  as in Peng et al.'s code (the gradient with respect to the features the MLP sees; with
  respect to the raw pair it would carry each feature's 1/std). The forward pass never
  updates the statistics: `update_normalizer` does, on expert and policy pairs alike."""

  def __init__(self, state_dim: int, cfg: AmpDiscriminatorCfg) -> None:
    super().__init__()
    if state_dim < 1:
      raise ValueError(f"state_dim must be >= 1, got {state_dim}")
    self.state_dim = state_dim
    self.input_dim = 2 * state_dim
    self.cfg = cfg
    self.normalizer = RunningNormalizer(state_dim)
    layers: list[nn.Module] = []
    width = self.input_dim
    for hidden in cfg.hidden_dims:
      layers += [nn.Linear(width, int(hidden)), ACTIVATIONS[cfg.activation]()]
      width = int(hidden)
    self.trunk = nn.Sequential(*layers)
    self.head = nn.Linear(width, 1)
    """The output layer, whose weights the logit regularisation penalises."""

  def _check(self, pairs: torch.Tensor) -> None:
    if pairs.ndim != 2 or pairs.shape[1] != self.input_dim:
      raise ValueError(
        f"expected pairs [B, {self.input_dim}] (= [s, s'] with D = {self.state_dim}), got "
        f"{tuple(pairs.shape)}"
      )

  def normalize(self, pairs: torch.Tensor) -> torch.Tensor:
    """[s, s'] ``[B, 2 D]`` -> [norm(s), norm(s')] ``[B, 2 D]``."""
    self._check(pairs)
    b = pairs.shape[0]
    return self.normalizer(pairs.reshape(b, 2, self.state_dim)).reshape(b, self.input_dim)

  def score(self, normalized_pairs: torch.Tensor) -> torch.Tensor:
    """The MLP on normalised pairs ``[B, 2 D]`` -> D ``[B]``."""
    return self.head(self.trunk(normalized_pairs)).squeeze(-1)

  def forward(self, pairs: torch.Tensor) -> torch.Tensor:
    """D(s, s') ``[B]`` of raw pairs ``[B, 2 D]``."""
    return self.score(self.normalize(pairs))

  @torch.no_grad()
  def update_normalizer(self, *pair_batches: torch.Tensor) -> None:
    """Merge the states of each ``[B, 2 D]`` batch (its s and s' rows, 2 B of them) into
    the normaliser."""
    for pairs in pair_batches:
      self._check(pairs)
      self.normalizer.update(pairs.reshape(-1, self.state_dim))

  def logit_reg(self) -> torch.Tensor:
    """sum(W_out^2) over the output layer's weights (not its bias), a scalar."""
    return self.head.weight.square().sum()

  @torch.no_grad()
  def style_reward(self, pairs: torch.Tensor) -> torch.Tensor:
    """`style_reward` of D(pairs) at ``cfg.style_reward_scale``, ``[B]``, without a graph."""
    return style_reward(self(pairs), self.cfg.style_reward_scale)

  def make_optimizer(self) -> torch.optim.Adam:
    """Adam over the discriminator's parameters at ``cfg.learning_rate``."""
    return torch.optim.Adam(self.parameters(), lr=self.cfg.learning_rate)


def lsgan_loss(d_expert: torch.Tensor, d_policy: torch.Tensor) -> torch.Tensor:
  """0.5 mean((D_expert - 1)^2) + 0.5 mean((D_policy + 1)^2), a scalar: the least-squares
  terms of Peng et al. 2021 Eq. 8 (targets +1 expert, -1 policy), each halved as in
  DeepMimic's and the legged-robot ports' code. d_expert ``[B_e]``, d_policy ``[B_p]``."""
  if d_expert.numel() == 0 or d_policy.numel() == 0:
    raise ValueError("lsgan_loss needs at least one expert and one policy score")
  return 0.5 * (d_expert - 1.0).square().mean() + 0.5 * (d_policy + 1.0).square().mean()


def gradient_penalty(
  disc: Callable[[torch.Tensor], torch.Tensor], expert_pairs: torch.Tensor
) -> torch.Tensor:
  """mean_b ||grad_x D(x_b)||^2 at the expert samples x_b ``[B, 2 D]``, a scalar that keeps
  its graph (differentiable in disc's parameters).

  Peng et al. 2021 (Eq. 8) penalise the gradient on the reference data only, not on policy
  samples nor on expert/policy interpolates (WGAN-GP's choice): the penalty flattens D
  around the motions the policy should reach, so the reward keeps a slope there instead of
  a cliff at the edge of the data. `disc` maps ``[B, 2 D]`` to ``[B]`` (or ``[B, 1]``)
  with each row's output depending on that row alone (no batch statistics in the forward
  pass), which makes grad of sum_b D(x_b) with respect to x_b each row's own gradient. For
  an `AmpDiscriminator` pass ``disc.score`` and ``disc.normalize(expert_pairs)``
  (`discriminator_step` does)."""
  if expert_pairs.ndim != 2 or expert_pairs.shape[0] == 0:
    raise ValueError(f"expert_pairs must be a non-empty [B, 2 D], got {tuple(expert_pairs.shape)}")
  # A fresh leaf: clone() also turns a tensor made under torch.inference_mode (a rollout's)
  # into one autograd may record.
  x = expert_pairs.detach().clone().requires_grad_(True)
  d = disc(x).reshape(-1)
  if d.shape[0] != x.shape[0]:
    raise ValueError(f"disc must give one score per row: {x.shape[0]} rows, {d.shape[0]} scores")
  (grad,) = torch.autograd.grad(d.sum(), x, create_graph=True)
  return grad.square().sum(dim=-1).mean()


def style_reward(d: torch.Tensor, scale: float = 1.0) -> torch.Tensor:
  """r = scale max(0, 1 - 0.25 (d - 1)^2), same shape as d (Peng et al. 2021 Eq. 7).

  d = 1 (expert-like) gives scale, d = 0 gives 0.75 scale and d <= -1 or >= 3 gives 0: the
  reward lies in [0, scale]. Overflow stays bounded ((d - 1)^2 = inf gives 0); a NaN score
  stays NaN."""
  if not (math.isfinite(scale) and scale >= 0.0):
    raise ValueError(f"scale must be finite and >= 0, got {scale}")
  return scale * torch.clamp(1.0 - 0.25 * (d - 1.0).square(), min=0.0)


def mixed_reward(task_r: torch.Tensor, style_r: torch.Tensor, style_share: float) -> torch.Tensor:
  """(1 - style_share) r_task + style_share r_style, ``[B]`` from two ``[B]`` (Peng et al.
  2021 Eq. 4 with w_G = 1 - share, w_S = share)."""
  _check_share(style_share)
  if task_r.shape != style_r.shape:
    raise ValueError(
      f"task_r and style_r must have one shape, got {tuple(task_r.shape)} and "
      f"{tuple(style_r.shape)}"
    )
  return (1.0 - style_share) * task_r + style_share * style_r


MAX_REPLAY = 2**24
"""Largest replay buffer: `ReplayBuffer.sample` draws with ``torch.multinomial``, which takes at
most 2^24 categories (slots)."""


class ReplayBuffer:
  """The policy's recent pairs ``[capacity, W]`` (W = 2 D): a ring that overwrites its
  oldest rows first (FIFO) and samples the kept rows uniformly, with replacement.

  The discriminator trains on pairs from past policies too (Peng et al. 2021), so one
  rollout's pairs do not make it forget what earlier policies did. `insert` may run under
  torch.inference_mode (a rollout): it writes in place into storage made outside it, and
  `sample` returns ordinary tensors. It never reads a tensor's value on the host, so a
  rollout on a GPU does not wait on it each step: a batch's rows that are not to be kept (the
  pairs across a reset) take their slots as empty rows, and only `sample` and `len` (in the
  update) look at which slots hold a pair."""

  def __init__(self, capacity: int, width: int, device: str | torch.device = "cpu") -> None:
    if not (1 <= capacity <= MAX_REPLAY and width >= 1):
      raise ValueError(
        f"capacity must be in [1, {MAX_REPLAY}] and width >= 1, got {capacity} and {width}"
      )
    self.capacity, self.width = capacity, width
    self.device = torch.device(device)
    self._data = torch.zeros(capacity, width, device=self.device)
    self._kept = torch.zeros(capacity, dtype=torch.bool, device=self.device)
    """Slots that hold a pair ``[capacity]`` (False: never written, or written empty)."""
    self._next = 0
    """Row the next insert writes first."""

  def __len__(self) -> int:
    """The pairs stored (a host read of `_kept`)."""
    return int(self._kept.sum())

  @property
  def rows(self) -> torch.Tensor:
    """The stored pairs ``[len, W]`` (a copy, in slot order, not insertion order)."""
    return self._data[self._kept]

  def insert(self, pairs: torch.Tensor, keep: torch.Tensor | None = None) -> None:
    """Append pairs ``[N, W]``, of which `keep` ``[N]`` (bool; None: all) are stored; past the
    capacity the oldest slots go first (of a batch longer than the buffer only its last
    `capacity` rows stay). A row not kept still takes its slot, as an empty one."""
    if pairs.ndim != 2 or pairs.shape[1] != self.width:
      raise ValueError(f"expected pairs [N, {self.width}], got {tuple(pairs.shape)}")
    n = pairs.shape[0]
    if keep is None:
      keep = torch.ones(n, dtype=torch.bool, device=self.device)
    elif keep.shape != (n,) or keep.dtype != torch.bool:
      raise ValueError(f"expected keep [{n}] bool, got {tuple(keep.shape)} {keep.dtype}")
    if n == 0:
      return
    if n > self.capacity:
      self._next = (self._next + n - self.capacity) % self.capacity
      pairs, keep, n = pairs[-self.capacity :], keep[-self.capacity :], self.capacity
    slots = (self._next + torch.arange(n, device=self.device)) % self.capacity
    self._data[slots] = pairs.to(self._data)
    self._kept[slots] = keep.to(self._kept)
    self._next = (self._next + n) % self.capacity

  def sample(self, n: int, generator: torch.Generator | None = None) -> torch.Tensor:
    """n stored pairs ``[n, W]``, drawn uniformly with replacement."""
    if n < 1:
      raise ValueError(f"n must be >= 1, got {n}")
    if len(self) == 0:
      raise ValueError("the replay buffer is empty: insert policy pairs before sampling")
    idx = torch.multinomial(self._kept.float(), n, replacement=True, generator=generator)
    return self._data[idx]


def discriminator_step(
  disc: AmpDiscriminator,
  optimizer: torch.optim.Optimizer,
  expert_pairs: torch.Tensor,
  policy_pairs: torch.Tensor,
  cfg: AmpDiscriminatorCfg,
) -> dict[str, float]:
  """One optimiser step on expert pairs ``[B_e, 2 D]`` and policy pairs ``[B_p, 2 D]``
  (from the `ReplayBuffer`), raw (unnormalised); returns the logged values.

  loss = `lsgan_loss` + (w_gp / 4) `gradient_penalty` + w_logit sum(W_out^2): one half of
  Peng et al. 2021 Eq. 8 (see `AmpDiscriminatorCfg.grad_penalty_weight`) plus the logit
  regularisation. The scores and the penalty use the normaliser as it was before this step;
  the step's expert and policy states are merged into it afterwards, so a batch is not
  normalised by statistics it moved.

  Keys (floats, ``amp_`` prefixed to sit beside PPO's in rsl_rl's ``loss_dict``):
  ``amp_loss`` (the total), ``amp_lsgan``, ``amp_grad_penalty`` (the unweighted mean
  squared gradient norm), ``amp_logit_reg`` (sum W_out^2), ``amp_d_expert`` and
  ``amp_d_policy`` (mean scores), ``amp_acc_expert`` (fraction D > 0) and
  ``amp_acc_policy`` (fraction D < 0)."""
  disc.train()
  z_expert = disc.normalize(expert_pairs)
  z_policy = disc.normalize(policy_pairs)
  d_expert = disc.score(z_expert)
  d_policy = disc.score(z_policy)
  fit = lsgan_loss(d_expert, d_policy)
  penalty = gradient_penalty(disc.score, z_expert)
  logit = disc.logit_reg()
  loss = fit + 0.25 * cfg.grad_penalty_weight * penalty + cfg.logit_reg_weight * logit
  optimizer.zero_grad(set_to_none=True)
  loss.backward()
  optimizer.step()
  disc.update_normalizer(expert_pairs, policy_pairs)
  with torch.no_grad():
    values = torch.stack(
      (
        loss,
        fit,
        penalty,
        logit,
        d_expert.mean(),
        d_policy.mean(),
        (d_expert > 0).float().mean(),
        (d_policy < 0).float().mean(),
      )
    ).tolist()  # one host sync for all eight
  keys = (
    "amp_loss",
    "amp_lsgan",
    "amp_grad_penalty",
    "amp_logit_reg",
    "amp_d_expert",
    "amp_d_policy",
    "amp_acc_expert",
    "amp_acc_policy",
  )
  return dict(zip(keys, values, strict=True))
