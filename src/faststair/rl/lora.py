"""Stage 3 (paper Sec. III-B-6): both speed experts in one network, fused through LoRA.

Each expert keeps its frozen weights and observation normaliser; every linear layer of each
branch gets a LoRA adapter, W x + (alpha / r) B A x with A ``[r, in]``, B ``[out, r]`` (paper:
alpha = 16, r = 8). B starts at zero, so at initialisation the fused network *is* the two
experts. A rule switch reads the commanded v_x from the observation: the high-speed branch
acts where v_x > 0.8 m/s, the low-speed branch elsewhere. Fine-tuning then trains only the
adapters (and the action std) so the two sides meet smoothly at the switch.

Both classes are rsl_rl models (the interface of ``rsl_rl.models.MLPModel``), so PPO, the
runner's checkpoints, ONNX export and mjlab's play use them unchanged.
"""

from __future__ import annotations

import copy
import math

import torch
import torch.nn as nn
from rsl_rl.models import MLPModel
from rsl_rl.modules import MLP
from tensordict import TensorDict

from faststair.tasks.stages import LORA_ALPHA, LORA_RANK, LORA_SWITCH_VX
from faststair.utils.errors import FastStairInputError


class LoRALinear(nn.Module):
  """A frozen ``nn.Linear`` plus a low-rank update: y = W x + b + (alpha / r) B (A x)."""

  def __init__(self, base: nn.Linear, rank: int = 8, alpha: float = 16.0):
    super().__init__()
    if rank < 1:
      raise ValueError(f"LoRA rank must be >= 1, got {rank}")
    self.base = base
    for p in self.base.parameters():
      p.requires_grad_(False)
    self.rank, self.alpha = rank, alpha
    self.scaling = alpha / rank
    self.lora_A = nn.Parameter(torch.empty(rank, base.in_features))
    self.lora_B = nn.Parameter(torch.zeros(base.out_features, rank))
    # A as nn.Linear's default init, B = 0: the update starts at exactly zero (LoRA paper).
    nn.init.kaiming_uniform_(self.lora_A, a=math.sqrt(5))

  def forward(self, x: torch.Tensor) -> torch.Tensor:
    return self.base(x) + self.scaling * ((x @ self.lora_A.T) @ self.lora_B.T)


def with_lora(mlp: nn.Sequential, rank: int, alpha: float) -> nn.Sequential:
  """A new ``nn.Sequential`` of `mlp`'s layers (rsl_rl's flat `MLP`), each ``nn.Linear``
  wrapped in a `LoRALinear` (the layers themselves are shared, not copied). `mlp` is left as
  it was; the child indices, so the state-dict keys (``<i>.base.weight``, ``<i>.lora_A``),
  are the same."""
  if any(isinstance(m, nn.Sequential) for m in mlp):
    raise TypeError("with_lora takes a flat nn.Sequential (rsl_rl's MLP)")
  layers = (LoRALinear(m, rank, alpha) if isinstance(m, nn.Linear) else m for m in mlp)
  return nn.Sequential(*layers)


class _Switched(nn.Module):
  """Two (normaliser, MLP) branches and the v_x rule; pure tensors in, tensors out."""

  def __init__(
    self,
    norms: tuple[nn.Module, nn.Module],
    mlps: tuple[nn.Module, nn.Module],
    index: int,
    threshold: float,
  ):
    super().__init__()
    self.norm_low, self.norm_high = norms
    self.mlp_low, self.mlp_high = mlps
    self.index, self.threshold = index, threshold

  def forward(self, x: torch.Tensor) -> torch.Tensor:
    high = x[:, self.index : self.index + 1] > self.threshold
    low_out = self.mlp_low(self.norm_low(x))
    high_out = self.mlp_high(self.norm_high(x))
    return torch.where(high, high_out, low_out)


class DualExpertModel(MLPModel):
  """Low- and high-speed branches with a rule switch on the commanded v_x (an rsl_rl model).

  Args beyond MLPModel's:
    switch_index: column of the *raw* observation holding the commanded v_x (the actor's
      and the critic's first term is the velocity command, so 0).
    switch_vx: threshold [m/s]; the high branch acts where v_x > switch_vx.
    lora_rank, lora_alpha: LoRA adapters on every linear layer; ``lora_rank=0`` trains the
      branches in full instead (the critic).
  """

  def __init__(
    self,
    obs: TensorDict,
    obs_groups: dict[str, list[str]],
    obs_set: str,
    output_dim: int,
    hidden_dims: tuple[int, ...] | list[int] = (512, 256, 128),
    activation: str = "elu",
    obs_normalization: bool = True,
    distribution_cfg: dict | None = None,
    switch_index: int = 0,
    switch_vx: float = LORA_SWITCH_VX,
    lora_rank: int = LORA_RANK,
    lora_alpha: float = LORA_ALPHA,
  ) -> None:
    super().__init__(
      obs,
      obs_groups,
      obs_set,
      output_dim,
      hidden_dims,
      activation,
      obs_normalization,
      copy.deepcopy(distribution_cfg),
    )
    if not 0 <= switch_index < self.obs_dim:
      raise ValueError(f"switch_index {switch_index} outside the {self.obs_dim}-dim observation")
    self.switch_index, self.switch_vx = switch_index, switch_vx
    self.lora_rank, self.lora_alpha = lora_rank, lora_alpha
    # MLPModel built self.mlp / self.obs_normalizer: they become the low branch.
    self.mlp_high = MLP(self.obs_dim, self.mlp[-1].out_features, hidden_dims, activation)
    self.obs_normalizer_high = copy.deepcopy(self.obs_normalizer)
    if lora_rank > 0:
      for module in (self.mlp, self.mlp_high):
        for p in module.parameters():
          p.requires_grad_(False)
      # This subclass's own branches, built around the MLPs (rsl_rl's MLPModel has no hook
      # for the MLP it builds; its MLP objects are not altered).
      self.mlp = with_lora(self.mlp, lora_rank, lora_alpha)
      self.mlp_high = with_lora(self.mlp_high, lora_rank, lora_alpha)
    for norm in (self.obs_normalizer, self.obs_normalizer_high):
      for p in norm.parameters():
        p.requires_grad_(False)

  def load_experts(self, low: dict[str, torch.Tensor], high: dict[str, torch.Tensor]) -> None:
    """Copy the experts' ``MLPModel`` state dicts (``mlp.*``, ``obs_normalizer.*``, std)
    into the two branches. The action std starts as the experts' mean."""
    for sd, mlp, norm in (
      (low, self.mlp, self.obs_normalizer),
      (high, self.mlp_high, self.obs_normalizer_high),
    ):
      _load_linear_weights(mlp, {k[4:]: v for k, v in sd.items() if k.startswith("mlp.")})
      norm_sd = {
        k[len("obs_normalizer.") :]: v for k, v in sd.items() if k.startswith("obs_normalizer.")
      }
      if norm_sd:
        norm.load_state_dict(norm_sd)
    if self.distribution is not None:
      for name, p in self.distribution.named_parameters():
        key = f"distribution.{name}"
        if key in low and key in high:
          p.data.copy_(0.5 * (low[key] + high[key]))

  def forward(self, obs, masks=None, hidden_state=None, stochastic_output: bool = False):
    x = torch.cat([obs[g] for g in self.obs_groups], dim=-1)
    out = self._switched()(x)
    if self.distribution is not None:
      if stochastic_output:
        self.distribution.update(out)
        return self.distribution.sample()
      return self.distribution.deterministic_output(out)
    return out

  def update_normalization(self, obs: TensorDict) -> None:
    """No-op: each branch keeps its expert's normaliser, so the experts stay reproducible."""

  def _switched(self) -> _Switched:
    return _Switched(
      (self.obs_normalizer, self.obs_normalizer_high),
      (self.mlp, self.mlp_high),
      self.switch_index,
      self.switch_vx,
    )

  def as_onnx(self, verbose: bool) -> nn.Module:
    return _OnnxDualExpert(self)

  def as_jit(self) -> nn.Module:
    return _OnnxDualExpert(self)


class _OnnxDualExpert(nn.Module):
  """Deterministic export: raw observation -> action, switch included."""

  is_recurrent = False

  def __init__(self, model: DualExpertModel):
    super().__init__()
    self.net = copy.deepcopy(model._switched())
    self.deterministic_output = (
      model.distribution.as_deterministic_output_module()
      if model.distribution is not None
      else nn.Identity()
    )
    self.input_size = model.obs_dim

  def forward(self, x: torch.Tensor) -> torch.Tensor:
    return self.deterministic_output(self.net(x))

  def get_dummy_inputs(self) -> tuple[torch.Tensor]:
    return (torch.zeros(1, self.input_size),)

  @property
  def input_names(self) -> list[str]:
    return ["obs"]

  @property
  def output_names(self) -> list[str]:
    return ["actions"]


def _load_linear_weights(mlp: nn.Module, plain: dict[str, torch.Tensor]) -> None:
  """Load a plain MLP state dict into an MLP whose linears may be wrapped by `LoRALinear`."""
  target = mlp.state_dict()
  mapped = {}
  for key, value in plain.items():
    idx, param = key.rsplit(".", 1)
    wrapped = f"{idx}.base.{param}"
    name = wrapped if wrapped in target else key
    if name not in target:
      raise FastStairInputError(f"expert weight {key!r} has no place in the fused branch")
    if target[name].shape != value.shape:
      raise FastStairInputError(
        f"expert weight {key!r} has shape {tuple(value.shape)}, the fused branch expects "
        f"{tuple(target[name].shape)}: the experts were trained with other hidden_dims"
      )
    mapped[name] = value
  missing = [k for k in target if "lora_" not in k and k not in mapped]
  if missing:
    raise FastStairInputError(f"expert checkpoint lacks {missing}")
  mlp.load_state_dict({**target, **mapped})


class DualExpertCritic(DualExpertModel):
  """The stage-3 critic: the same two branches and switch, trained in full (no adapters)."""

  def __init__(self, *args, lora_rank: int = 0, **kwargs) -> None:
    super().__init__(*args, lora_rank=lora_rank, **kwargs)


def class_path(cls: type) -> str:
  """``module:QualName`` of a class, the form rsl_rl's config resolves (mjlab's configs hold
  strings, so a run's dumped config and mjlab's own play can rebuild the model)."""
  return f"{cls.__module__}:{cls.__qualname__}"
