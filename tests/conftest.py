"""Fixtures several test directories share: the Oli description, default-pose policies, the
flat and one-staircase tasks, and the figure checks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

# Imported here, before any test module: faststair sets MUJOCO_GL (EGL), which mujoco reads once
# at its import, and a test module may import mujoco first.
import faststair  # noqa: F401
from faststair.tasks.stages import PRETRAIN

OLI_DESCRIPTION = (
  Path(__file__).resolve().parents[2] / "shared" / "robots" / "limx_oli" / "HU_D04_description"
)
"""The shared copy of LimX's Oli description (../shared beside the checkout)."""


@pytest.fixture(scope="session")
def oli_description() -> Path:
  """The Oli description's path; skips the test, saying why, when it is absent."""
  if not OLI_DESCRIPTION.is_dir():
    pytest.skip(f"LimX Oli description not found at {OLI_DESCRIPTION} (see ../shared/README.md)")
  return OLI_DESCRIPTION


def _zero_policy(out: Path, robot) -> tuple[Path, Path]:
  """A pretrain checkpoint for `robot` (and its ONNX export) whose actor outputs 0: the robot
  holds its default pose. Its contract.json comes from a real 1-env task, as training writes it."""
  from mjlab.envs import ManagerBasedRlEnv

  from faststair.rl.contract import PolicyContract
  from faststair.rl.export import export_policy
  from faststair.rl.ppo_cfg import stairs_ppo_cfg
  from faststair.tasks.stairs_env_cfg import stairs_env_cfg

  cfg = stairs_env_cfg(robot, PRETRAIN, play=True)
  cfg.scene.num_envs = 1
  cfg.scene.terrain.terrain_generator.num_rows = cfg.scene.terrain.terrain_generator.num_cols = 1
  env = ManagerBasedRlEnv(cfg=cfg, device="cpu")
  contract = PolicyContract.from_env(
    robot, PRETRAIN, env, stairs_ppo_cfg(PRETRAIN, robot.name, robot.control_dt), {}
  )
  env.close()
  actor = contract.build_actor()
  last = [m for m in actor.mlp if isinstance(m, torch.nn.Linear)][-1]
  torch.nn.init.zeros_(last.weight)
  torch.nn.init.zeros_(last.bias)
  out = out / "pretrain"
  out.mkdir()
  torch.save({"actor_state_dict": actor.state_dict()}, out / "model_0.pt")
  contract.write(out)
  return out / "model_0.pt", export_policy(out / "model_0.pt", out / "policy.onnx")


def _with_metadata(src: Path, dst: Path, **values) -> Path:
  """A copy of the ONNX policy `src` at `dst` with the metadata entries `values` (JSON)."""
  import json

  import onnx

  model = onnx.load(str(src))
  for entry in model.metadata_props:
    if entry.key in values:
      entry.value = json.dumps(values[entry.key])
  onnx.save(model, str(dst))
  return dst


@pytest.fixture(scope="session")
def with_metadata():
  """`rewrite(src, dst, **entries) -> dst`: see `_with_metadata`."""
  return _with_metadata


@pytest.fixture(scope="session")
def zero_policy(tmp_path_factory):
  """(checkpoint, ONNX) of a G1 default-pose policy (see `_zero_policy`)."""
  from faststair.robots import robot_spec

  return _zero_policy(tmp_path_factory.mktemp("zero_policy"), robot_spec("g1"))


@pytest.fixture(scope="session")
def oli_zero_policy(tmp_path_factory, oli_description):
  """(checkpoint, ONNX) of an Oli default-pose policy (see `_zero_policy`)."""
  from faststair.robots import robot_spec

  robot = robot_spec("oli", oli_description)
  return _zero_policy(tmp_path_factory.mktemp("oli_zero_policy"), robot)


def _without_randomisation(cfg):
  """`cfg` with only the nominal robot's events, sim2sim's (`NOMINAL_EVENTS`: the resets of
  the base and the joints), in place; returned for chaining."""
  from faststair.tasks.stairs_env_cfg import NOMINAL_EVENTS

  for name in [n for n in cfg.events if n not in NOMINAL_EVENTS]:
    cfg.events.pop(name)
  return cfg


def _flat_env(robot):
  """`robot`'s play task in mjlab (MuJoCo Warp, CPU) on flat ground, one robot, without the
  randomisations that would make a run differ from a nominal robot's (sim2sim's); reset."""
  from mjlab.envs import ManagerBasedRlEnv
  from mjlab.terrains.config import flat

  from faststair.tasks.stairs_env_cfg import stairs_env_cfg

  cfg = stairs_env_cfg(robot, PRETRAIN, play=True)
  cfg.scene.num_envs = 1
  gen = cfg.scene.terrain.terrain_generator
  gen.sub_terrains = {"flat": flat(proportion=1.0)}
  gen.num_rows = gen.num_cols = 1
  _without_randomisation(cfg)
  cfg.events["reset_base"].params["pose_range"] = {}
  env = ManagerBasedRlEnv(cfg=cfg, device="cpu")
  env.reset()
  return env


@pytest.fixture
def flat_env():
  """`make(robot) -> env`: see `_flat_env` (the caller closes it)."""
  return _flat_env


@pytest.fixture
def default_pose_rollout():
  """`rollout(robot, steps) -> [steps, 2]`: (x - x0, z) of the base while `robot` holds its
  default pose (zero actions) in `_flat_env`."""

  def rollout(robot, steps: int):
    env = _flat_env(robot)
    base = env.scene["robot"].data
    origin = base.root_link_pos_w[0].clone()
    out = []
    for _ in range(steps):
      env.step(torch.zeros(1, env.action_manager.total_action_dim))
      p = base.root_link_pos_w[0]
      out.append([float(p[0] - origin[0]), float(p[2])])
    env.close()
    return np.array(out)

  return rollout


@pytest.fixture(scope="session")
def one_staircase_cfg():
  """`make(rise, play=True, num_envs=2, seed=0, robot=None, tread=None, num_cols=1)`: the
  stair task (the G1's unless `robot` is given) on a single seeded staircase of `rise` (and
  treads of `tread`, else the training range) with a small top platform, so the robots stand
  on the flights; `num_cols` copies of it side by side."""

  def make(
    rise: float = 0.15,
    *,
    play: bool = True,
    num_envs: int = 2,
    seed: int = 0,
    robot=None,
    tread: float | None = None,
    num_cols: int = 1,
  ):
    from faststair.robots import robot_spec
    from faststair.tasks.stairs_env_cfg import single_staircase, stairs_env_cfg

    cfg = stairs_env_cfg(robot or robot_spec("g1"), PRETRAIN, play=play)
    cfg.scene.num_envs = num_envs
    cfg.seed = seed
    cfg.scene.terrain.terrain_generator.seed = seed
    return single_staircase(
      cfg, rise=rise, up=False, tread=tread, platform_width=0.6, num_cols=num_cols
    )

  return make


class FigurePixels:
  """A written PNG figure's pixels (RGB in [0, 1], ``[H, W, 3]``) and the statistics figure
  tests check: size, how much is drawn, and which colours."""

  def __init__(self, path: Path):
    import matplotlib.image

    assert Path(path).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    img = matplotlib.image.imread(path)
    self.rgb = (img[..., :3] / 255.0 if img.dtype == np.uint8 else img[..., :3]).astype(float)

  @property
  def size(self) -> tuple[int, int]:
    """(width, height) in pixels: figsize * dpi for a figure saved without a tight bbox."""
    return self.rgb.shape[1], self.rgb.shape[0]

  def share(self, colour, tol: float = 0.04, min_alpha: float = 0.5) -> float:
    """Fraction of pixels of the matplotlib colour `colour`: within `tol` (every channel) of
    it, or of it antialiased over white with an opacity of at least `min_alpha` (thin lines).
    A grey is not told apart from antialiased black (text, axes) this way."""
    from matplotlib.colors import to_rgb

    d = np.array(to_rgb(colour)) - 1.0  # from white to the colour
    a = ((self.rgb - 1.0) @ d / d.dot(d)).clip(min_alpha, 1.0) if d.any() else 1.0
    expected = 1.0 + np.asarray(a)[..., None] * d
    return float((np.abs(self.rgb - expected).max(axis=-1) <= tol).mean())

  def ink(self) -> float:
    """Fraction of pixels that are not (near) white: what the figure draws."""
    return 1.0 - self.share("white", tol=0.02)

  def distinct(self) -> int:
    """Number of distinct colours (8 bits per channel)."""
    q = np.round(self.rgb * 255).astype(np.int64)
    return len(np.unique(q[..., 0] << 16 | q[..., 1] << 8 | q[..., 2]))


def check_figure(path, size=None, colours=(), min_share: float = 1e-4) -> FigurePixels:
  """Assert the PNG at `path` is a drawn figure: `size` (width, height) if given, neither blank
  nor one colour (axes, text and data: many colours, some ink but not all), and each of
  `colours` drawn on at least `min_share` of it. Returns its pixels for further checks."""
  px = FigurePixels(path)
  if size is not None:
    assert px.size == tuple(size), f"{path}: {px.size} px, expected {tuple(size)}"
  assert px.distinct() > 20 and 0.005 < px.ink() < 0.995, f"{path} looks blank"
  for c in colours:
    assert px.share(c) >= min_share, f"{path}: {c} covers {px.share(c):.2e} < {min_share:.0e}"
  return px


@pytest.fixture
def figure():
  """`check(path, size=None, colours=(), min_share=1e-4) -> FigurePixels`: see `check_figure`
  (and `FigurePixels` for the statistics)."""
  return check_figure
