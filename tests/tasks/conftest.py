"""The task tests' fixtures: a scripted stand-in env for the reward terms, and a debug
visualiser that records what the command terms draw."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from faststair.planner import stance_foot, swing_foot


class _ScriptedCommand:
  """The foothold command's read side, on scripted values."""

  def __init__(self, feet_w, swing_left, desired_w, phase=None):
    self._feet, self.swing_left, self.desired_w = feet_w, swing_left, desired_w
    self.phase = phase

  def feet_w(self):
    return self._feet

  def swing_foot_w(self):
    return swing_foot(self._feet, self.swing_left)

  def stance_sole_z(self):
    return stance_foot(self._feet[..., 2], self.swing_left)


def _scripted_env(**state):
  """A stand-in for the env with just the state reward terms read, each given by hand:
  robot data (root_link_pos_w, root_link_quat_w, root_link_lin_vel_w, root_link_ang_vel_b,
  qfrc_actuator, actuator_force, joint_vel, joint_acc, projected_gravity_b, qvel), actions
  (action, prev_action, prev_prev_action), twist [B, 3], feet_w [B, 2, 3], swing_left [B],
  desired_w [B, 3], phase [B] (the gait clock's), foot_forces [B, 2, 3], foot_found [B, 2]
  (contacts per foot), step_dt."""
  from types import SimpleNamespace as NS

  from mjlab.managers.scene_entity_config import SceneEntityCfg

  b = state["root_link_pos_w"].shape[0]
  data = NS(**{k: state[k] for k in state if k not in ("twist", "step_dt", "actions", "phase")})
  data.data = NS(qvel=state.get("qvel", torch.zeros(b, 6)))
  data.indexing = NS(free_joint_v_adr=torch.arange(6))
  robot = NS(data=data)
  cmd = _ScriptedCommand(
    state.get("feet_w"), state.get("swing_left"), state.get("desired_w"), state.get("phase")
  )
  feet = NS(force=state.get("foot_forces"), found=state.get("foot_found"))
  sensors = {"feet_ground_contact": NS(data=feet)}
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
