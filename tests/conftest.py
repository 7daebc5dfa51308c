"""Shared fixtures and the slow, loop-based reference planner the batched one is held against."""

from __future__ import annotations

import math
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
import torch

from faststair.planner import PlannerCfg, PlannerInputs, cell_index, stance_foot, swing_foot


def env_numpy(s: PlannerInputs, b: int) -> dict:
  """Environment b of a batch as float64 numpy values, for the reference."""
  out = {
    f.name: getattr(s, f.name)[b].double().numpy() for f in fields(s) if f.name != "swing_left"
  }
  out["swing_left"] = bool(s.swing_left[b])
  return out


@pytest.fixture
def cfg() -> PlannerCfg:
  return PlannerCfg()


@pytest.fixture
def rng() -> torch.Generator:
  return torch.Generator().manual_seed(1234)


def random_state(cfg: PlannerCfg, heights: torch.Tensor, gen: torch.Generator) -> PlannerInputs:
  """Random but plausible gait states: stance near a foot position, DCM ahead of it."""
  b = heights.shape[0]

  def u(lo, hi, *shape):
    return lo + (hi - lo) * torch.rand(*shape, generator=gen)

  swing_left = torch.rand(b, generator=gen) < 0.5
  side = torch.where(swing_left, -1.0, 1.0)  # the stance foot is the other one
  stance = torch.stack((u(-0.15, 0.15, b), side * cfg.step_width / 2 + u(-0.03, 0.03, b)), -1)
  T = u(0.33, 0.5, b)
  t = T * u(0.0, 1.0, b)
  v_cmd = torch.stack((u(-0.3, 1.6, b), u(-0.3, 0.3, b)), -1)
  xi = stance + torch.stack((u(-0.05, 0.15, b), -side * u(0.0, 0.08, b)), -1)
  k = u(-1.0, 1.0, b)
  return PlannerInputs(heights, xi, stance, t, T, k, v_cmd, swing_left)


def reference_plan(cfg: PlannerCfg, s: dict) -> tuple[float, tuple[int, int] | None, np.ndarray]:
  """Loops over every cell, in float64: (min cost, argmin cell or None, steepness map).

  Written from the paper's formulas, independently of the package: the original sigma with
  its division by k, explicit per-cell Sobel and foot averaging, a literal candidate loop.
  """
  h = s["heights"]
  H, W = h.shape
  res = cfg.resolution
  obs = np.isfinite(h)
  filled = h.copy()
  finite_mean = h[obs].mean() if obs.any() else 0.0
  for i in range(H):
    for j in range(W):
      if obs[i, j]:
        continue
      vals = [
        h[a, b]
        for a in range(i - 1, i + 2)
        for b in range(j - 1, j + 2)
        if 0 <= a < H and 0 <= b < W and obs[a, b]
      ]
      filled[i, j] = np.mean(vals) if vals else finite_mean

  def hc(a, b):
    return filled[min(max(a, 0), H - 1), min(max(b, 0), W - 1)]

  slope = np.zeros((H, W))
  for i in range(H):
    for j in range(W):
      w = (1.0, 2.0, 1.0)
      gx = sum(w[d + 1] * (hc(i + 1, j + d) - hc(i - 1, j + d)) for d in (-1, 0, 1))
      gy = sum(w[d + 1] * (hc(i + d, j + 1) - hc(i + d, j - 1)) for d in (-1, 0, 1))
      slope[i, j] = math.hypot(gx, gy) / (8 * res)
  fx, fy = (n // 2 for n in cfg.foot_kernel)
  steep = np.zeros((H, W))
  for i in range(H):
    for j in range(W):
      steep[i, j] = slope[max(i - fx, 0) : i + fx + 1, max(j - fy, 0) : j + fy + 1].mean()

  g, z0 = cfg.gravity, cfg.z0
  k, t, T = float(s["k"]), float(s["t"]), float(s["T"])

  def sig(tau):
    if k == 0.0:
      return tau * math.sqrt(g / z0)
    return 2 * math.sqrt(g) * (math.sqrt(k * tau + z0) - math.sqrt(z0)) / k

  sign = 1.0 if s["swing_left"] else -1.0
  vx, vy = s["v_cmd"]
  n = np.array([vx * T, vy * T + sign * cfg.step_width])
  e = math.exp(sig(T))
  b_nom = np.array([vx * T / (e - 1), vy * T / (e - 1) - sign * cfg.pelvis_width / (1 + e)])
  c = (s["xi"] - s["stance"]) * math.exp(sig(T) - sig(t))
  target = s["stance"] + n
  ci = int(np.round(target[0] / res + (H - 1) / 2))
  cj = int(np.round(target[1] / res + (W - 1) / 2))
  hx, hy = cfg.window_half_cells
  a1, a2, a3 = cfg.alpha
  best, arg = math.inf, None
  for i in range(ci - hx, ci + hx + 1):
    for j in range(cj - hy, cj + hy + 1):
      if not (0 <= i < H and 0 <= j < W and obs[i, j]):
        continue
      u = np.array([(i - (H - 1) / 2) * res, (j - (W - 1) / 2) * res]) - s["stance"]
      b = c - u
      cost = a1 * np.sum((u - n) ** 2) + a2 * np.sum((b - b_nom) ** 2) + a3 * steep[i, j]
      if cost < best:
        best, arg = cost, (i, j)
  return best, arg, steep


def cell_of(cfg: PlannerCfg, xy: torch.Tensor) -> tuple[int, int]:
  """Map cell (i, j) whose centre is at the map-frame point `xy` ``[2]`` (not clamped)."""
  i, j = cell_index(cfg, xy, clamp=False)
  return int(i), int(j)


@pytest.fixture
def make_state():
  """`random_state(cfg, heights, gen) -> PlannerInputs`."""
  return random_state


@pytest.fixture
def as_numpy():
  """`env_numpy(inputs, b) -> dict`: one environment for the reference."""
  return env_numpy


@pytest.fixture
def reference():
  """`reference_plan(cfg, env_dict) -> (min cost, cell, steepness)`."""
  return reference_plan


@pytest.fixture
def cell():
  """`cell_of(cfg, xy) -> (i, j)`."""
  return cell_of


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
  holds its default pose. Its kind.json comes from a real 1-env task, as training writes it."""
  from mjlab.envs import ManagerBasedRlEnv

  from faststair.rl.contract import PolicyContract
  from faststair.rl.export import export_policy
  from faststair.rl.ppo_cfg import stairs_ppo_cfg
  from faststair.tasks.stairs_env_cfg import stairs_env_cfg

  cfg = stairs_env_cfg(robot, "pretrain", play=True)
  cfg.scene.num_envs = 1
  cfg.scene.terrain.terrain_generator.num_rows = cfg.scene.terrain.terrain_generator.num_cols = 1
  env = ManagerBasedRlEnv(cfg=cfg, device="cpu")
  contract = PolicyContract.from_env(
    robot, "pretrain", env, stairs_ppo_cfg("pretrain", robot.name, robot.control_dt), {}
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


SIM2SIM_UNMATCHED_EVENTS = (
  "randomize_terrain",
  "pd_gains",
  "link_inertia",
  "restitution",
  "foot_friction",
  "encoder_bias",
  "base_com",
)
"""Training randomisations a plain-MuJoCo run does not reproduce."""


def _without_randomisation(cfg):
  """`cfg` without `SIM2SIM_UNMATCHED_EVENTS` (in place; returned for chaining)."""
  for name in SIM2SIM_UNMATCHED_EVENTS:
    cfg.events.pop(name, None)
  return cfg


@pytest.fixture(scope="session")
def without_randomisation():
  """`strip(cfg) -> cfg`: see `_without_randomisation`."""
  return _without_randomisation


def _flat_env(robot):
  """`robot`'s play task in mjlab (MuJoCo Warp, CPU) on flat ground, one robot, without the
  randomisations that would make a run differ from a plain-MuJoCo one; reset."""
  from mjlab.envs import ManagerBasedRlEnv
  from mjlab.terrains.config import flat

  from faststair.tasks.stairs_env_cfg import stairs_env_cfg

  cfg = stairs_env_cfg(robot, "pretrain", play=True)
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

    cfg = stairs_env_cfg(robot or robot_spec("g1"), "pretrain", play=play)
    cfg.scene.num_envs = num_envs
    cfg.seed = seed
    cfg.scene.terrain.terrain_generator.seed = seed
    return single_staircase(
      cfg, rise=rise, up=False, tread=tread, platform_width=0.6, num_cols=num_cols
    )

  return make


class _ScriptedCommand:
  """The foothold command's read side, on scripted values."""

  def __init__(self, feet_w, swing_left, desired_w):
    self._feet, self.swing_left, self.desired_w = feet_w, swing_left, desired_w

  def feet_w(self):
    return self._feet

  def swing_foot_w(self):
    return swing_foot(self._feet, self.swing_left)

  def stance_sole_z(self):
    return stance_foot(self._feet[..., 2], self.swing_left)


def _scripted_env(**state):
  """A stand-in for the env with just the state reward terms read, each given by hand:
  robot data (root_link_pos_w, root_link_quat_w, root_link_lin_vel_w, qfrc_actuator, actuator_force,
  joint_vel, joint_acc, projected_gravity_b, qvel), actions (action, prev_action,
  prev_prev_action), twist [B, 3], feet_w [B, 2, 3], swing_left [B], desired_w [B, 3],
  foot_forces [B, 2, 3], step_dt."""
  from types import SimpleNamespace as NS

  from mjlab.managers.scene_entity_config import SceneEntityCfg

  b = state["root_link_pos_w"].shape[0]
  data = NS(**{k: state[k] for k in state if k not in ("twist", "step_dt", "actions")})
  data.data = NS(qvel=state.get("qvel", torch.zeros(b, 6)))
  data.indexing = NS(free_joint_v_adr=torch.arange(6))
  robot = NS(data=data)
  cmd = _ScriptedCommand(state.get("feet_w"), state.get("swing_left"), state.get("desired_w"))
  sensors = {"feet_ground_contact": NS(data=NS(force=state.get("foot_forces")))}
  scene = {"robot": robot, **sensors}
  commands = NS(get_term=lambda name: cmd, get_command=lambda name: state.get("twist"))
  actions = NS(**state.get("actions", {}))
  env = NS(
    scene=scene,
    command_manager=commands,
    action_manager=actions,
    step_dt=state.get("step_dt", 0.02),
    num_envs=b,
    device="cpu",
  )
  env.asset_cfg = SceneEntityCfg("robot")
  return env


@pytest.fixture
def scripted_env():
  """`make(**state) -> env`: see `_scripted_env`."""
  return _scripted_env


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


def _recording_visualizer_cls():
  from mjlab.viewer.debug_visualizer import DebugVisualizer

  class RecordingVisualizer(DebugVisualizer):
    """An mjlab `DebugVisualizer` that draws nothing and records every ``add_*`` call in
    `calls` as ``(kind, label, args)``: kind "sphere", "cylinder", "arrow", "box", "frame",
    "ellipsoid" or "ghost_mesh"; args the call's arguments by name, arrays as float64 numpy."""

    def __init__(self, env_idx: int = 0, show_all_envs: bool = False, meansize: float = 0.1):
      self.env_idx, self.show_all_envs, self._meansize = env_idx, show_all_envs, meansize
      self.calls: list[tuple[str, str | None, dict]] = []

    @property
    def meansize(self) -> float:
      return self._meansize

    def _record(self, kind: str, label: str | None, **args) -> None:
      def value(x):
        return np.asarray(x, dtype=np.float64) if isinstance(x, np.ndarray | torch.Tensor) else x

      self.calls.append((kind, label, {k: value(v) for k, v in args.items()}))

    def labelled(self, prefix: str) -> dict[str, tuple[str, dict]]:
      """{label: (kind, args)} of the calls whose label starts with `prefix`."""
      return {lab: (kind, a) for kind, lab, a in self.calls if lab and lab.startswith(prefix)}

    def find(self, label: str) -> tuple[str, dict]:
      """(kind, args) of the one call labelled `label` (asserts there is exactly one)."""
      found = [(kind, a) for kind, lab, a in self.calls if lab == label]
      assert len(found) == 1, f"{len(found)} calls labelled {label!r}"
      return found[0]

    def add_arrow(self, start, end, color, width=0.015, label=None):
      self._record("arrow", label, start=start, end=end, color=color, width=width)

    def add_ghost_mesh(self, qpos, model, mocap_pos=None, mocap_quat=None, alpha=0.5, label=None):
      self._record("ghost_mesh", label, qpos=qpos, alpha=alpha)

    def add_frame(
      self,
      position,
      rotation_matrix,
      scale=0.3,
      label=None,
      axis_radius=0.01,
      alpha=1.0,
      axis_colors=None,
    ):
      self._record("frame", label, position=position, rotation_matrix=rotation_matrix, scale=scale)

    def add_sphere(self, center, radius, color, label=None):
      self._record("sphere", label, center=center, radius=radius, color=color)

    def add_cylinder(self, start, end, radius, color, label=None):
      self._record("cylinder", label, start=start, end=end, radius=radius, color=color)

    def add_ellipsoid(self, center, size, mat, color, label=None):
      self._record("ellipsoid", label, center=center, size=size, mat=mat, color=color)

    def add_box(self, center, size, mat, color, label=None):
      self._record("box", label, center=center, size=size, mat=mat, color=color)

    def clear(self):
      self.calls.clear()

  return RecordingVisualizer


@pytest.fixture(scope="session")
def recording_visualizer():
  """`make(env_idx=0, show_all_envs=False, meansize=0.1) -> RecordingVisualizer`: an mjlab
  debug visualiser recording its calls (`.calls`, `.labelled(prefix)`, `.find(label)`), built
  here so that importing conftest does not import mjlab."""
  return _recording_visualizer_cls()
