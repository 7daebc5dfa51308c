"""FastStairPPO's bf16 update: matrix products in bf16, the PPO arithmetic and the weights in
fp32, and an update that moves the policy as the fp32 one does."""

import pytest
import torch

from faststair.rl.ppo import FastStairPPO


def _linear_output_dtypes(model: torch.nn.Module) -> tuple[list[torch.dtype], list]:
  """Record the dtype each linear layer of `model` produces (a hook registered before the
  update's, so it sees the raw output)."""
  seen: list[torch.dtype] = []
  handles = [
    m.register_forward_hook(lambda m, i, o: seen.append(o.dtype))
    for m in model.modules()
    if isinstance(m, torch.nn.Linear)
  ]
  return seen, handles


def _weights(runner) -> torch.Tensor:
  return torch.cat([p.detach().flatten() for p in runner.alg.actor.parameters()])


@pytest.mark.parametrize(
  ("precision", "matmul_dtype"), [("fp32", torch.float32), ("bf16", torch.bfloat16)]
)
def test_the_update_multiplies_in_the_chosen_precision_and_keeps_fp32_outside(
  point_runner, precision, matmul_dtype
):
  runner = point_runner(update_precision=precision)
  alg = runner.alg
  assert isinstance(alg, FastStairPPO) and alg.update_precision == precision
  hooks_before = [len(m._forward_hooks) for m in alg.actor.modules()]
  seen, handles = _linear_output_dtypes(alg.actor)
  runner.learn(1)
  for h in handles:
    h.remove()
  assert seen and set(seen[-4:]) == {matmul_dtype}  # the update's last forward passes
  # Whatever the precision, the Gaussian the ratio and the KL are computed from is fp32 ...
  dist_dtypes = {p.dtype for p in alg.actor.output_distribution_params}
  assert dist_dtypes == {torch.float32}
  # ... the weights stay fp32, and the update's hooks are gone.
  assert {p.dtype for p in alg.actor.parameters()} == {torch.float32}
  assert [len(m._forward_hooks) for m in alg.actor.modules()] == hooks_before
  # Collection after the update is fp32 again.
  alg.actor(runner.env.get_observations(), stochastic_output=True)
  assert alg.actor.output_distribution_params[0].dtype == torch.float32


def test_a_bf16_update_moves_the_policy_as_the_fp32_one_does(point_runner):
  """Same seeds, same rollout, 20 minibatch steps: the change of the action mean and of the
  value over the rollout's observations points the same way as in fp32 and has the same size
  (a weight-cast cache kept across the optimiser steps gave a cosine of 0.85 and 30x the
  change, the adaptive schedule reading a stale policy's KL)."""
  hidden = (128, 128)
  fresh = point_runner(hidden=hidden)
  obs = fresh.env.get_observations()
  with torch.no_grad():
    start = torch.cat([fresh.alg.actor(obs).flatten(), fresh.alg.critic(obs).flatten()])
  change = {}
  for precision in ("fp32", "bf16"):
    runner = point_runner(hidden=hidden, update_precision=precision)
    torch.manual_seed(1)
    runner.learn(1)
    with torch.no_grad():
      end = torch.cat([runner.alg.actor(obs).flatten(), runner.alg.critic(obs).flatten()])
    change[precision] = end - start
  a, b = change["fp32"], change["bf16"]
  assert a.norm() > 1e-3
  assert torch.nn.functional.cosine_similarity(a, b, dim=0) > 0.99
  assert abs(b.norm() / a.norm() - 1) < 0.05


def test_a_moments_only_update_in_bf16_still_leaves_the_policy_alone(point_runner):
  runner = point_runner(update_precision="bf16")
  before = _weights(runner)
  runner.alg.refill_moments(3e-4)
  runner.learn(1)
  assert torch.equal(_weights(runner), before)
  assert runner.alg.learning_rate == pytest.approx(3e-4)
  assert any(s["exp_avg_sq"].abs().sum() > 0 for s in runner.alg.optimizer.state.values())


def test_an_unknown_precision_is_named(point_runner):
  with pytest.raises(ValueError, match="'fp16'"):
    point_runner(update_precision="fp16")


def test_an_update_that_raises_leaves_no_hooks_and_no_autocast(point_runner, monkeypatch):
  from rsl_rl.algorithms import PPO

  runner = point_runner(update_precision="bf16")
  before = [len(m._forward_hooks) for m in runner.alg.critic.modules()]

  def broken(self):
    assert torch.is_autocast_enabled("cpu")  # inside the bf16 region
    raise RuntimeError("planted")

  monkeypatch.setattr(PPO, "update", broken)
  with pytest.raises(RuntimeError, match="planted"):
    runner.alg.update()
  assert not torch.is_autocast_enabled("cpu")
  assert [len(m._forward_hooks) for m in runner.alg.critic.modules()] == before


def test_the_precision_is_checked_before_any_env_with_its_name():
  from faststair.rl.precision import check_update_precision

  assert check_update_precision("fp32", "cpu") is None
  with pytest.raises(
    ValueError, match="--update-precision must be one of fp32, bf16, auto; got 'fp16'"
  ):
    check_update_precision("fp16", "cpu")
  warning = check_update_precision("bf16", "cpu")
  # A warning exactly where the CPU has no native bfloat16 (it still runs, emulated).
  flags = torch.cpu.get_capabilities()
  native = any(flags.get(k) for k in ("avx512_bf16", "amx_bf16", "bf16", "sve_bf16"))
  assert (warning is None) == (native and torch.ops.mkldnn._is_mkldnn_bf16_supported())


@pytest.mark.parametrize(
  ("flags", "onednn", "native"),
  [
    ({"avx2": True, "avx512_f": False, "avx512_bf16": False, "amx_bf16": False}, False, False),
    ({"avx512_f": True, "avx512_bf16": False, "amx_bf16": False}, True, False),  # emulated
    ({"avx512_f": True, "avx512_bf16": True, "amx_bf16": False}, True, True),
    ({"avx512_f": True, "avx512_bf16": False, "amx_bf16": True}, True, True),
    ({"asimd": True, "bf16": True, "sve_bf16": True}, True, True),  # an Arm CPU with BF16
    ({"avx512_f": True, "avx512_bf16": True}, False, False),  # oneDNN cannot use it
  ],
)
def test_native_bf16_needs_the_bf16_instructions_not_avx512_alone(
  monkeypatch, flags, onednn, native
):
  from faststair.rl.precision import check_update_precision, cpu_has_native_bf16

  monkeypatch.setattr(torch.cpu, "get_capabilities", lambda: flags)
  monkeypatch.setattr(torch.ops.mkldnn, "_is_mkldnn_bf16_supported", lambda: onednn)
  assert cpu_has_native_bf16() is native
  warning = check_update_precision("bf16", "cpu")
  assert (warning is None) is native
  if not native:
    assert "this CPU has no bfloat16 instructions" in warning


@pytest.mark.parametrize("native", [True, False])
def test_auto_takes_bf16_exactly_where_the_cpu_has_it(monkeypatch, native):
  from faststair.rl.precision import check_update_precision, resolve_update_precision

  flags = {"avx512_f": True, "avx512_bf16": native, "amx_bf16": False}
  monkeypatch.setattr(torch.cpu, "get_capabilities", lambda: flags)
  monkeypatch.setattr(torch.ops.mkldnn, "_is_mkldnn_bf16_supported", lambda: True)
  assert resolve_update_precision("auto", "cpu") == ("bf16" if native else "fp32")
  assert check_update_precision("auto", "cpu") is None  # auto never runs emulated: no warning
  # Asked for by name, each is what it says, wherever it runs.
  assert resolve_update_precision("fp32", "cpu") == "fp32"
  assert resolve_update_precision("bf16", "cpu") == "bf16"
  with pytest.raises(ValueError, match="got 'bf32'"):
    resolve_update_precision("bf32", "cpu")


@pytest.mark.parametrize(
  ("capability", "took"), [((7, 5), "fp32"), ((8, 0), "bf16"), ((9, 0), "bf16")]
)
def test_auto_on_a_gpu_takes_bf16_from_ampere_on(monkeypatch, capability, took):
  from faststair.rl.precision import resolve_update_precision

  monkeypatch.setattr(torch.cuda, "get_device_capability", lambda device=None: capability)
  assert resolve_update_precision("auto", "cuda:0") == took


def test_the_algorithm_refuses_an_unresolved_auto(point_runner):
  with pytest.raises(ValueError, match="auto is resolved before the algorithm is built"):
    point_runner(update_precision="auto")
