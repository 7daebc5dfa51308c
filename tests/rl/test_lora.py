"""The LoRA dual-expert actor: hand-checked adapter math, exact experts at init, frozen
weights, checkpoint round trip, the switch read from the observation, ONNX parity."""

import copy

import numpy as np
import pytest
import torch
from rsl_rl.models import MLPModel
from tensordict import TensorDict

from faststair.rl.lora import DualExpertModel, LoRALinear

OBS_DIM, ACT_DIM, HIDDEN = 12, 4, (32, 16)
DIST = {"class_name": "GaussianDistribution", "init_std": 1.0, "std_type": "scalar"}
GROUPS = {"actor": ["actor"], "critic": ["actor"]}


def obs_batch(vx, seed=0):
  g = torch.Generator().manual_seed(seed)
  x = torch.randn(len(vx), OBS_DIM, generator=g)
  x[:, 0] = torch.tensor(vx)
  return TensorDict({"actor": x}, batch_size=[len(vx)])


def expert(seed):
  torch.manual_seed(seed)
  m = MLPModel(obs_batch([0.0]), GROUPS, "actor", ACT_DIM, HIDDEN, "elu", True, copy.deepcopy(DIST))
  m.update_normalization(obs_batch([0.3] * 64, seed=seed + 10))  # non-trivial normaliser stats
  m.distribution.std_param.data.fill_(0.3 + 0.2 * seed)
  return m


@pytest.fixture
def fused():
  low, high = expert(1), expert(2)
  model = DualExpertModel(
    obs_batch([0.0]), GROUPS, "actor", ACT_DIM, HIDDEN, "elu", True, copy.deepcopy(DIST)
  )
  model.load_experts(low.state_dict(), high.state_dict())
  return model, low, high


def test_lora_linear_hand_computed():
  base = torch.nn.Linear(2, 2)
  base.weight.data = torch.tensor([[1.0, 2.0], [3.0, 4.0]])
  base.bias.data = torch.tensor([0.5, -0.5])
  layer = LoRALinear(base, rank=1, alpha=16.0)
  x = torch.tensor([[1.0, 1.0]])
  torch.testing.assert_close(layer(x), torch.tensor([[3.5, 6.5]]))  # B = 0: exactly W x + b
  layer.lora_A.data = torch.tensor([[1.0, 1.0]])
  layer.lora_B.data = torch.tensor([[2.0], [0.0]])
  # A x = 2, B A x = [4, 0], scaled by alpha / r = 16: [64, 0] -> [67.5, 6.5].
  torch.testing.assert_close(layer(x), torch.tensor([[67.5, 6.5]]))


def test_init_reproduces_each_expert_on_its_side(fused):
  model, low, high = fused
  obs = obs_batch([-0.3, 0.0, 0.5, 0.8, 0.81, 1.2, 1.6])
  out = model(obs)
  is_high = obs["actor"][:, 0] > 0.8
  assert torch.equal(out[~is_high], low(obs)[~is_high])
  assert torch.equal(out[is_high], high(obs)[is_high])
  # The std starts as the experts' mean (0.5, 0.7 -> 0.6).
  torch.testing.assert_close(model.distribution.std_param, torch.full((ACT_DIM,), 0.6))


def test_only_adapters_and_std_train_and_frozen_weights_stay_bit_identical(fused):
  model, _, _ = fused
  trainable = {n for n, p in model.named_parameters() if p.requires_grad}
  assert trainable and all("lora_" in n or n.startswith("distribution.") for n in trainable)
  before = {k: v.clone() for k, v in model.state_dict().items()}
  opt = torch.optim.Adam(model.parameters(), lr=1e-2)  # as PPO: every parameter handed over
  obs = obs_batch([0.2, 1.0, 1.4, -0.1] * 8)
  for _ in range(2):
    model(obs, stochastic_output=True)
    loss = model.get_output_log_prob(torch.ones(32, ACT_DIM)).sum() + model(obs).square().sum()
    opt.zero_grad()
    loss.backward()
    opt.step()
  after = model.state_dict()
  changed = {k for k in before if not torch.equal(before[k], after[k])}
  assert changed and all("lora_" in k or k.startswith("distribution.") for k in changed)
  assert any("lora_B" in k for k in changed)


def test_checkpoint_round_trip(fused):
  model, _, _ = fused
  for p in model.parameters():
    if p.requires_grad:
      p.data.normal_()
  clone = DualExpertModel(
    obs_batch([0.0]), GROUPS, "actor", ACT_DIM, HIDDEN, "elu", True, copy.deepcopy(DIST)
  )
  clone.load_state_dict(model.state_dict())
  obs = obs_batch([0.1, 0.9, 1.5])
  assert torch.equal(clone(obs), model(obs))


def test_switch_reads_the_command_column_of_the_observation(fused):
  model, low, high = fused
  obs = obs_batch([0.5, 0.5])
  obs["actor"][1, 0] = 1.3  # only the command column differs between the two rows
  out = model(obs)
  assert torch.equal(out[0], low(obs)[0]) and torch.equal(out[1], high(obs)[1])


def test_onnx_matches_torch_on_both_sides(fused, tmp_path):
  import onnxruntime as ort

  model, _, _ = fused
  for p in model.parameters():
    if p.requires_grad:
      p.data.normal_(std=0.1)
  export = model.as_onnx(verbose=False).eval()
  path = tmp_path / "policy.onnx"
  torch.onnx.export(
    export,
    export.get_dummy_inputs(),
    str(path),
    input_names=["obs"],
    output_names=["actions"],
    dynamo=False,
    opset_version=18,
  )
  sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
  for vx in (0.2, 1.2):
    obs = obs_batch([vx])
    ref = model(obs).detach().numpy()
    got = sess.run(None, {"obs": obs["actor"].numpy()})[0]
    np.testing.assert_allclose(got, ref, atol=1e-5)
