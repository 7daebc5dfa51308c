"""The AMP core: LSGAN loss and style reward against hand-computed numbers, the gradient
penalty's value and its expert-only support, the normaliser's statistics, the FIFO replay
buffer, and a discriminator that learns a tiny synthetic clip. Pure torch, no env."""

import copy
import math

import pytest
import torch

from faststair.rl.amp import (
  NORMALIZER_EPS,
  AmpDiscriminator,
  AmpDiscriminatorCfg,
  ReplayBuffer,
  RunningNormalizer,
  discriminator_step,
  gradient_penalty,
  lsgan_loss,
  make_pairs,
  mixed_reward,
  style_reward,
)

SMALL = AmpDiscriminatorCfg(hidden_dims=(32, 32))


@pytest.fixture(autouse=True)
def one_thread():
  """One intra-op thread for every test here: these tiny MLPs gain nothing from more, and
  on a loaded 2-core machine two threads contend (the circle test: 0.3 s against 40 s)."""
  threads = torch.get_num_threads()
  torch.set_num_threads(1)
  yield
  torch.set_num_threads(threads)


# -- losses and rewards ---------------------------------------------------------------------


def test_lsgan_loss_hand_computed():
  # expert (d - 1)^2 = 0, 1, 4 -> mean 5/3, halved 5/6; policy (d + 1)^2 = 0, 4 -> mean 2,
  # halved 1: total 11/6.
  d_expert = torch.tensor([1.0, 0.0, 3.0])
  d_policy = torch.tensor([-1.0, 1.0])
  assert lsgan_loss(d_expert, d_policy).item() == pytest.approx(11.0 / 6.0)
  # At the targets the loss is 0; swapped targets give 0.5 * 4 + 0.5 * 4.
  assert lsgan_loss(torch.ones(4), -torch.ones(2)).item() == 0.0
  assert lsgan_loss(-torch.ones(4), torch.ones(2)).item() == pytest.approx(4.0)


@pytest.mark.parametrize("scale", [1.0, 2.5])
def test_style_reward_hand_computed(scale):
  d = torch.tensor([1.0, -1.0, 0.0, 3.0, 2.0, -5.0])
  # 1 - 0.25 (d - 1)^2 = 1, 0, 0.75, 0, 0.75, -8 -> clamped at 0.
  expected = scale * torch.tensor([1.0, 0.0, 0.75, 0.0, 0.75, 0.0])
  torch.testing.assert_close(style_reward(d, scale), expected)


def test_style_reward_bounded_and_finite_on_large_inputs():
  g = torch.Generator().manual_seed(0)
  d = torch.cat(
    (
      torch.randn(1000, generator=g) * 1e20,  # (d - 1)^2 overflows float32 to inf
      torch.randn(1000, generator=g) * 3.0,
      torch.tensor([math.inf, -math.inf, 3.4e38, -3.4e38]),
    )
  )
  r = style_reward(d, 2.0)
  assert torch.isfinite(r).all()
  assert r.min().item() >= 0.0 and r.max().item() <= 2.0
  with pytest.raises(ValueError, match="scale"):
    style_reward(d, -1.0)


def test_mixed_reward():
  task, style = torch.tensor([1.0, 2.0]), torch.tensor([3.0, 0.0])
  torch.testing.assert_close(mixed_reward(task, style, 0.25), torch.tensor([1.5, 1.5]))
  torch.testing.assert_close(mixed_reward(task, style, 0.0), task)
  torch.testing.assert_close(mixed_reward(task, style, 1.0), style)
  with pytest.raises(ValueError, match="style_share"):
    mixed_reward(task, style, 1.5)
  with pytest.raises(ValueError, match="shape"):
    mixed_reward(task, style[:1], 0.5)


# -- the gradient penalty -------------------------------------------------------------------


def test_gradient_penalty_linear_is_norm_w_squared():
  # D(x) = w . x + b has grad w at every x: the penalty is ||w||^2 = 1 + 4 + 4 = 9 exactly.
  lin = torch.nn.Linear(3, 1)
  with torch.no_grad():
    lin.weight.copy_(torch.tensor([[1.0, -2.0, 2.0]]))
    lin.bias.fill_(0.7)
  x = torch.randn(5, 3, generator=torch.Generator().manual_seed(1))
  gp = gradient_penalty(lin, x)
  assert gp.item() == pytest.approx(9.0)
  # It keeps its graph: d gp / d w = 2 w.
  (grad_w,) = torch.autograd.grad(gp, lin.weight)
  torch.testing.assert_close(grad_w, 2.0 * lin.weight.detach())


def test_gradient_penalty_is_taken_at_the_given_samples():
  # D(x) = 0.5 ||x||^2 has grad x: the penalty is mean ||x_b||^2 of the rows it is given.
  def quadratic(x):
    return 0.5 * x.square().sum(-1)

  expert = torch.tensor([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0]])  # (1 + 4) / 2
  policy = torch.tensor([[3.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # (9 + 1) / 2
  assert gradient_penalty(quadratic, expert).item() == pytest.approx(2.5)
  assert gradient_penalty(quadratic, policy).item() == pytest.approx(5.0)
  # Interpolates (the WGAN-GP choice) would give neither.
  mid = 0.5 * (expert + policy)  # rows [2, 0, 0], [0, 1, 0.5]: (4 + 1.25) / 2
  assert gradient_penalty(quadratic, mid).item() == pytest.approx(2.625)


def _pairs(n, d, seed, offset=0.0):
  g = torch.Generator().manual_seed(seed)
  return torch.randn(n, 2 * d, generator=g) * 2.0 + offset


def test_discriminator_step_penalises_expert_samples_only():
  torch.manual_seed(0)
  disc = AmpDiscriminator(3, SMALL)
  disc.update_normalizer(_pairs(64, 3, 9))  # non-trivial statistics
  expert = _pairs(32, 3, 1)
  policy_a, policy_b = _pairs(32, 3, 2, offset=3.0), _pairs(32, 3, 3, offset=-2.0)
  on_expert = gradient_penalty(disc.score, disc.normalize(expert)).item()
  on_policy = gradient_penalty(disc.score, disc.normalize(policy_a)).item()
  assert on_policy != pytest.approx(on_expert, rel=1e-3)  # the two sets are told apart

  reports = []
  for policy in (policy_a, policy_b):
    d = copy.deepcopy(disc)
    reports.append(discriminator_step(d, d.make_optimizer(), expert, policy, SMALL))
  # Different policy samples leave the penalty as it was on the expert samples, before the
  # step (the normaliser takes the step's states only after it).
  for report in reports:
    assert report["amp_grad_penalty"] == pytest.approx(on_expert, rel=1e-5)
  assert reports[0]["amp_lsgan"] != pytest.approx(reports[1]["amp_lsgan"], rel=1e-3)


def test_discriminator_step_loss_composition_and_normalizer_update():
  torch.manual_seed(0)
  cfg = AmpDiscriminatorCfg(hidden_dims=(8,), grad_penalty_weight=10.0, logit_reg_weight=0.05)
  disc = AmpDiscriminator(1, cfg)
  w_out = disc.logit_reg().item()
  # D = 1: expert rows s = 1, s' = 3; policy rows s = 5, s' = 7.
  expert = torch.tensor([[1.0, 3.0]]).repeat(4, 1)
  policy = torch.tensor([[5.0, 7.0]]).repeat(4, 1)
  out = discriminator_step(disc, disc.make_optimizer(), expert, policy, cfg)
  assert out["amp_logit_reg"] == pytest.approx(w_out)
  total = out["amp_lsgan"] + 2.5 * out["amp_grad_penalty"] + 0.05 * out["amp_logit_reg"]
  assert out["amp_loss"] == pytest.approx(total, rel=1e-6)
  # The normaliser saw the 16 states 1, 3, 1, 3, ..., 5, 7: mean 4, population variance
  # (9 + 1 + 1 + 9) / 4 = 5.
  assert disc.normalizer.count.item() == 16
  torch.testing.assert_close(disc.normalizer.mean, torch.tensor([4.0]))
  torch.testing.assert_close(disc.normalizer.var, torch.tensor([5.0]))
  # A state one std above the mean normalises to std / (std + eps).
  root5 = math.sqrt(5.0)
  z = disc.normalize(torch.tensor([[4.0, 4.0 + root5]]))
  torch.testing.assert_close(z, torch.tensor([[0.0, root5 / (root5 + NORMALIZER_EPS)]]))


# -- the normaliser, pairs, config ----------------------------------------------------------


def test_running_normalizer_matches_the_concatenated_batches():
  g = torch.Generator().manual_seed(4)
  a, b = torch.randn(7, 3, generator=g) * 3 + 1, torch.randn(20, 3, generator=g) - 2
  norm = RunningNormalizer(3)
  norm.update(a)
  norm.update(b)
  both = torch.cat((a, b))
  torch.testing.assert_close(norm.mean, both.mean(0))
  torch.testing.assert_close(norm.var, both.var(0, unbiased=False))
  assert norm.count.item() == 27
  # Hand numbers: rows 0 then 2, 4 -> mean 2, variance (4 + 0 + 4) / 3.
  n1 = RunningNormalizer(1)
  n1.update(torch.tensor([[0.0]]))
  n1.update(torch.tensor([[2.0], [4.0]]))
  assert n1.mean.item() == pytest.approx(2.0) and n1.var.item() == pytest.approx(8.0 / 3.0)


def test_pairs_and_shapes_are_checked():
  s, s2 = torch.zeros(4, 3), torch.ones(4, 3)
  torch.testing.assert_close(make_pairs(s, s2)[:, 3:], s2)
  with pytest.raises(ValueError, match=r"\[B, D\]"):
    make_pairs(s, s2[:, :2])
  disc = AmpDiscriminator(3, SMALL)
  assert disc(make_pairs(s, s2)).shape == (4,)
  with pytest.raises(ValueError, match=r"\[B, 6\]"):
    disc(torch.zeros(4, 5))


@pytest.mark.parametrize(
  "kwargs",
  [
    {"hidden_dims": ()},
    {"activation": "gelu"},
    {"grad_penalty_weight": -1.0},
    {"style_share": 1.2},
    {"learning_rate": 0.0},
    {"replay_buffer_size": 0},
    {"replay_buffer_size": 2**24 + 1},  # past torch.multinomial's categories
  ],
)
def test_cfg_rejects_bad_values(kwargs):
  with pytest.raises(ValueError):
    AmpDiscriminatorCfg(**kwargs)


# -- the replay buffer ----------------------------------------------------------------------


def _rows(*ids):
  """Rows [i, -i] for each id: the id is readable back from a sample."""
  ids = torch.tensor(ids, dtype=torch.float32)
  return torch.stack((ids, -ids), dim=1)


def _stored(buf):
  return sorted(buf.rows[:, 0].tolist())


def test_replay_buffer_overwrites_fifo():
  buf = ReplayBuffer(4, 2)
  buf.insert(_rows(0, 1, 2))
  assert len(buf) == 3 and _stored(buf) == [0, 1, 2]
  buf.insert(_rows(3, 4, 5))  # wraps: 0 and 1, the oldest, go
  assert len(buf) == 4 and _stored(buf) == [2, 3, 4, 5]
  buf.insert(_rows(6))  # then 2
  assert _stored(buf) == [3, 4, 5, 6]
  buf.insert(_rows(*range(10, 20)))  # longer than the buffer: its last 4 rows stay
  assert _stored(buf) == [16, 17, 18, 19]
  buf.insert(_rows(20))  # and the oldest of those, 16, goes next
  assert _stored(buf) == [17, 18, 19, 20]


def test_replay_buffer_samples_only_stored_rows():
  buf = ReplayBuffer(8, 2)
  with pytest.raises(ValueError, match="empty"):
    buf.sample(1)
  with torch.inference_mode():  # as in a rollout
    buf.insert(_rows(*range(1, 13)))  # keeps 5..12
  x = buf.sample(2000, generator=torch.Generator().manual_seed(0))
  assert x.shape == (2000, 2) and not x.is_inference()
  torch.testing.assert_close(x[:, 1], -x[:, 0])  # whole rows, never mixed
  ids = x[:, 0]
  assert set(ids.tolist()) == set(range(5, 13))  # every stored row, nothing else
  counts = torch.bincount(ids.long(), minlength=13)[5:].float()
  assert (counts - 250).abs().max().item() < 60  # uniform: 250 each, sd ~15
  with pytest.raises(ValueError, match=r"\[N, 2\]"):
    buf.insert(torch.zeros(3, 5))
  # Part-filled: only the rows written, never the empty (zero) slots.
  part = ReplayBuffer(8, 2)
  part.insert(_rows(1, 2, 3))
  ids = part.sample(500, generator=torch.Generator().manual_seed(1))[:, 0]
  assert set(ids.tolist()) == {1.0, 2.0, 3.0}


def test_replay_buffer_drops_the_rows_not_kept_in_their_slots():
  """The rollout's mask (pairs across a reset are not kept) is applied without reading it on
  the host: a row not kept takes its slot as an empty one and is never sampled."""
  buf = ReplayBuffer(4, 2)
  buf.insert(_rows(1, 2, 3), keep=torch.tensor([True, False, True]))
  assert len(buf) == 2 and _stored(buf) == [1, 3]
  ids = buf.sample(400, generator=torch.Generator().manual_seed(2))[:, 0]
  assert set(ids.tolist()) == {1.0, 3.0}
  buf.insert(_rows(4, 5), keep=torch.tensor([True, True]))  # the oldest slot (1's) goes
  assert _stored(buf) == [3, 4, 5]
  buf.insert(_rows(6, 7), keep=torch.tensor([False, False]))  # overwrites 2's (empty) and 3's
  assert _stored(buf) == [4, 5]
  with pytest.raises(ValueError, match=r"keep \[2\] bool"):
    buf.insert(_rows(8, 9), keep=torch.tensor([1, 0]))
  empty = ReplayBuffer(4, 2)
  empty.insert(_rows(1), keep=torch.tensor([False]))
  with pytest.raises(ValueError, match="empty"):
    empty.sample(1)


# -- learning -------------------------------------------------------------------------------


def _circle(n, g):
  theta = torch.rand(n, generator=g) * 2 * math.pi
  return torch.stack((theta.cos(), theta.sin()), dim=1)


def test_discriminator_learns_a_circle_clip():
  """The clip: s on the unit circle, s' = R(0.5 rad) s. The policy: s and s' drawn
  independently on the circle, so each state's distribution is the clip's and only the
  transition tells them apart. 200 Adam steps with a replay buffer in the loop.

  grad_penalty_weight 1, not 10: the penalty keeps D flat at the clip's pairs, so random
  pairs close to the clip's curve score as expert ones. At 10 the balanced accuracy after
  200 steps is ~0.88 here (the clip all right, ~1 in 4 random pairs taken for it); at 1 it
  is ~0.92-0.93 over seeds."""
  torch.manual_seed(0)
  g = torch.Generator().manual_seed(0)
  c, s_ = math.cos(0.5), math.sin(0.5)
  rot = torch.tensor([[c, -s_], [s_, c]])

  def expert(n):
    s = _circle(n, g)
    return make_pairs(s, s @ rot.T)

  def policy(n):
    return make_pairs(_circle(n, g), _circle(n, g))

  cfg = AmpDiscriminatorCfg(
    hidden_dims=(64, 64), grad_penalty_weight=1.0, learning_rate=3e-3, replay_buffer_size=4096
  )
  disc = AmpDiscriminator(2, cfg)
  opt = disc.make_optimizer()
  buf = ReplayBuffer(cfg.replay_buffer_size, 4)
  for _ in range(200):
    with torch.inference_mode():
      buf.insert(policy(256))
    out = discriminator_step(disc, opt, expert(256), buf.sample(256, generator=g), cfg)
  assert math.isfinite(out["amp_loss"])
  with torch.no_grad():
    d_e, d_p = disc(expert(2000)), disc(policy(2000))
  accuracy = 0.5 * ((d_e > 0).float().mean() + (d_p < 0).float().mean()).item()
  assert accuracy > 0.9
  # And the style reward it gives ranks them: clip pairs near the top, random ones low.
  assert disc.style_reward(expert(500)).mean() > disc.style_reward(policy(500)).mean() + 0.3
