"""The planner in the loop: gait clock, DCM, foothold search and swing reference per step.

Every control step, for each environment (paper Sec. III-A, III-B-2):
  1. the gait clock advances: phase phi += f dt, the left foot swings for phi in [0, 1/2),
     the right one for [1/2, 1); swing duration T = 1 / (2 f), time since lift-off t;
  2. the elevation map comes from the yaw-aligned ray-cast grid (37 x 25, planner layout);
  3. the DCM xi = c + c_dot / omega0, omega0 = sqrt(g / z0), of the whole-body CoM c;
  4. the VHIP slope k = (h(nominal target) - h(stance)) / T, clipped to the paper's [-1, 1];
  5. `plan_footholds` gives u_T; the target is [u_T, h_z] in the world;
  6. p_f^d = Bezier(lift-off, apex, target) at the phase of the *next* step, (t + dt) / T.
The target is re-planned every step from the current DCM (as the paper does), so it follows
the robot's actual state rather than a plan frozen at lift-off.

Where this sits in mjlab's step (`ManagerBasedRlEnv.step`): physics, terminations, rewards,
auto-reset, `forward()`, `command_manager.compute`, `sim.sense()`, observations. Step 1 runs in
`compute`; steps 2-6 need the map cast at the current pose, which exists only after
`sim.sense()`, so they run lazily on the first read of `heights_w`, `target_w` or `desired_w`
after each sense (the observations), never on the previous step's rays. Both reset paths
(`env.reset()` and the auto-reset inside `step()`) call `reset(env_ids)` and then `compute`;
`reset` marks the envs and `compute` re-initialises the marked ones from their post-reset
state (clock at phi = 0, lift-off at the swing sole) instead of advancing them.

Debug visuals (`_debug_vis_impl`, on with `cfg.debug_vis`, which the play configs set): mjlab
calls them only from its viewers and from `env.render()`, never from `env.step`, and they draw
what the step computed. The one piece of state they add, the last targets of each foot, is
updated only with `cfg.debug_vis` and cleared on both reset paths with the clock.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np
import torch

from faststair.planner import (
  PlannerCfg,
  PlannerInputs,
  bezier_swing,
  height_at,
  plan_footholds,
  stance_foot,
  swing_foot,
)
from faststair.planner.dcm import nominal_step
from faststair.tasks.mdp.sensors import MapScanSensor
from faststair.utils.frames import world_to_yaw_xy, yaw_to_world_xy
from faststair.utils.grid import cell_coords, cell_index

if TYPE_CHECKING:
  from mjlab.envs import ManagerBasedRlEnv
  from mjlab.viewer.debug_visualizer import DebugVisualizer

from mjlab.managers.command_manager import CommandTerm, CommandTermCfg

from faststair.tasks.names import MAP_SCAN, TWIST_COMMAND

# Debug visuals (`FootholdCommand._debug_vis_impl`): colours are RGBA in [0, 1], sizes in m.

FOOT_RGB = ((0.95, 0.3, 0.25), (0.15, 0.85, 0.9))
"""(left, right) foot colour: red-ish left, cyan-ish right; the swing target and the past
targets take the colour of their foot."""
TARGET_RADIUS = 0.035
"""Sphere at the swing foot's planned target `target_w` [u_T, h_z] (its foot's colour, opaque)."""
HISTORY_LEN = 4
"""Past targets kept per foot (the target each swing ended with, taken at the next lift-off)."""
HISTORY_FADE = (0.2, 0.4, 0.6, 0.8)
"""How far each past target's colour is mixed towards white, newest first: they fade with
age (one per `HISTORY_LEN`). By colour, not opacity: mjlab's viser viewer draws all spheres of
a frame as one batch with one opacity."""
HISTORY_RADIUS = 0.025
"""Sphere of a past target (its foot's colour faded by `HISTORY_FADE`, opaque)."""
SWING_REF_COLOR = (1.0, 0.8, 0.1, 0.9)
"""Yellow: the Bezier swing reference from lift-off to the target, and p_f^d of the next step."""
SWING_REF_SAMPLES = 10
"""Points at which the swing reference is sampled, s = 0 (lift-off) to 1 (target); joined by
`SWING_REF_SAMPLES - 1` cylinders."""
SWING_REF_RADIUS = 0.006
"""Cylinders of the swing-reference curve."""
DESIRED_RADIUS = 0.015
"""Sphere at p_f^d (`desired_w`), where the swing foot should be next step."""
WINDOW_COLOR = (1.0, 1.0, 1.0, 0.8)
"""White: the search window's outline (`PlannerCfg.window`, around the nominal target, in the
yaw frame), at the map height of the nominal target."""
WINDOW_RADIUS = 0.006
"""Cylinders of the window outline."""
MAP_LOW_RGB = (0.2, 0.3, 0.95)
"""Colour of the lowest elevation-map point of an env's map (blue)..."""
MAP_HIGH_RGB = (0.95, 0.4, 0.05)
"""...and of its highest (orange); linear in height in between."""
MAP_ALPHA = 0.7
"""Opacity of the elevation-map points."""
MAP_STRIDE = 2
"""Every `MAP_STRIDE`-th cell along x and y is drawn (19 x 13 of the 37 x 25 map)."""
MAP_RADIUS = 0.012
"""Sphere of an elevation-map point (the map-scan sensor's hit; missed rays are not drawn)."""
DCM_COLOR = (0.65, 0.2, 0.95, 1.0)
"""Purple: the DCM xi (planar), drawn at the stance sole's height."""
STANCE_COLOR = (0.2, 0.85, 0.3, 1.0)
"""Green: the stance sole."""
POINT_RADIUS = 0.03
"""Spheres of the DCM and the stance sole."""
PIN_HEIGHT = 0.3
"""Vertical cylinder rising from the DCM and stance spheres (their colours, `WINDOW_RADIUS`
thick), so that they show past the feet and legs that hide the spheres from above."""


@dataclass(kw_only=True)
class FootholdCommandCfg(CommandTermCfg):
  """Gait clock + planner command term; its `gait_clock` (mjlab's `command`) is
  [sin 2 pi phi, cos 2 pi phi]. mjlab's `debug_vis` turns on the method's debug visuals
  (`FootholdCommand._debug_vis_impl`) and the target history they show."""

  planner: PlannerCfg
  """Planner parameters (robot-specific: z0, step width, foot size)."""
  foot_sites: tuple[str, str]
  """(left, right) sole sites of the robot entity."""
  entity_name: str = "robot"
  sensor_name: str = MAP_SCAN
  """Ray-cast grid sensor in the planner's layout (yaw-aligned, base-centred)."""
  twist_name: str = TWIST_COMMAND
  """Velocity command term whose [v_x, v_y] the planner follows."""
  gait_freq_range: tuple[float, float] = (1.0, 1.5)
  """Stepping frequency f [Hz] per environment (paper Sec. IV-B); resampled with the timer."""
  swing_clearance: float = 0.08
  """Apex clearance over the higher of lift-off and landing heights [m]."""
  resampling_time_range: tuple[float, float] = field(default=(10.0, 10.0))
  sync_planner_timing: bool = False
  """CUDA-synchronise before and after the planner so `planner_ms` is its device time, not
  the launches' (a stall per step: for `faststair bench env` and GPU chunks' reports)."""
  compile_planner: bool | None = None
  """torch.compile the search; None: on CUDA only (fewer kernel launches at 4096 envs; on a
  CPU the one-off compile costs more than a smoke run gains)."""

  def build(self, env: ManagerBasedRlEnv) -> FootholdCommand:
    return FootholdCommand(self, env)


class FootholdCommand(CommandTerm):
  cfg: FootholdCommandCfg

  def __init__(self, cfg: FootholdCommandCfg, env: ManagerBasedRlEnv):
    super().__init__(cfg, env)
    self.robot = env.scene[cfg.entity_name]
    self.sensor = env.scene[cfg.sensor_name]
    ids, names = self.robot.find_sites(cfg.foot_sites, preserve_order=True)
    if tuple(names) != tuple(cfg.foot_sites):
      raise ValueError(f"FootholdCommand: foot sites {cfg.foot_sites} not found, got {names}")
    self.site_ids = torch.tensor(ids, device=self.device)
    compile_ = cfg.compile_planner
    if compile_ is None:
      compile_ = str(self.device).startswith("cuda")
    self.planner_cfg = replace(cfg.planner, compile=compile_)
    n, dev = self.num_envs, self.device
    self.freq = torch.full((n,), sum(cfg.gait_freq_range) / 2, device=dev)
    self.phase = torch.zeros(n, device=dev)
    self.swing_left = torch.ones(n, dtype=torch.bool, device=dev)
    self.lift_off_w = torch.zeros(n, 3, device=dev)
    """Swing sole position at its lift-off, world ``[B, 3]``."""
    self._target_w = torch.zeros(n, 3, device=dev)
    self._desired_w = torch.zeros(n, 3, device=dev)
    self._heights_w = torch.full((n, *cfg.planner.map_shape), torch.nan, device=dev)
    self.valid = torch.ones(n, dtype=torch.bool, device=dev)
    self._fresh = torch.ones(n, dtype=torch.bool, device=dev)
    """Envs reset since the last `compute`: re-initialised there, not advanced."""
    self._planned_at = -1
    """`sense_count` of the map the current plan was made from (-1: none yet)."""
    self._dt: torch.Tensor | float = env.step_dt
    self.target_history_w = torch.full((n, 2, HISTORY_LEN, 3), torch.nan, device=dev)
    """Targets of the (left, right) foot's last swings, newest first, world
    ``[B, 2, HISTORY_LEN, 3]`` (NaN: none yet this episode). Kept only with `cfg.debug_vis`."""
    self._nominal_target_yaw = torch.zeros(n, 2, device=dev)
    """Nominal target (stance + [L_nom, W_nom]) of the last plan, in its yaw frame ``[B, 2]``."""
    self._xi_w = torch.zeros(n, 2, device=dev)
    """DCM xi of the last plan, world ``[B, 2]``."""
    self._stance_w = torch.zeros(n, 3, device=dev)
    """Stance sole of the last plan, world ``[B, 3]``."""
    self._base_w = torch.zeros(n, 3, device=dev)
    self._yaw = torch.zeros(n, device=dev)
    """Base position ``[B, 3]`` and heading ``[B]`` of the last plan: its map frame."""
    self.planner_ms = 0.0
    """Host wall time of the last planner call [ms]: exact on a CPU; on CUDA the launches only
    unless `cfg.sync_planner_timing` (no sync by default, so as not to stall the step)."""
    self.metrics["planner_valid"] = torch.zeros(n, device=dev)
    self.metrics["foot_to_reference_m"] = torch.zeros(n, device=dev)
    self.metrics["planner_ms"] = torch.zeros(n, device=dev)
    self._check_sensor()

  def _check_sensor(self) -> None:
    if not isinstance(self.sensor, MapScanSensor):
      raise TypeError(
        f"FootholdCommand: sensor {self.cfg.sensor_name!r} is a {type(self.sensor).__name__}; "
        "the planner needs a MapScanSensorCfg (it counts the casts, so the planner "
        "never reads the previous step's rays)"
      )
    h, w = self.cfg.planner.map_shape
    rays = self.sensor.num_rays_per_frame
    if rays != h * w:
      raise ValueError(
        f"FootholdCommand: sensor {self.cfg.sensor_name!r} has {rays} rays, the planner's "
        f"{self.cfg.planner.map_size} m map at {self.cfg.planner.resolution} m needs {h} x {w}"
      )

  # The planner's outputs: read them, and the plan is brought up to this step's map first.

  @property
  def heights_w(self) -> torch.Tensor:
    """Noise-free elevation map of this step (world heights, NaN = no hit) ``[B, H, W]``."""
    self.ensure_planned()
    return self._heights_w

  @property
  def target_w(self) -> torch.Tensor:
    """Planned landing point [u_T, h_z] of the swing foot, world ``[B, 3]``."""
    self.ensure_planned()
    return self._target_w

  @property
  def desired_w(self) -> torch.Tensor:
    """Swing reference p_f^d for the next control step, world ``[B, 3]``."""
    self.ensure_planned()
    return self._desired_w

  @property
  def gait_clock(self) -> torch.Tensor:
    """Gait clock ``[num_envs, 2]``: [sin(2 pi phi), cos(2 pi phi)] of the phase phi in [0, 1)
    (left swing for phi < 1/2); continuous across the wrap at phi = 1."""
    angle = 2 * math.pi * self.phase
    return torch.stack((torch.sin(angle), torch.cos(angle)), dim=-1)

  @property
  def command(self) -> torch.Tensor:
    """mjlab's command of this term (what `get_command` and `generated_commands` return): the
    gait clock, `gait_clock` ``[num_envs, 2]``."""
    return self.gait_clock

  @property
  def swing_time(self) -> torch.Tensor:
    """Swing duration T = 1 / (2 f) ``[B]``."""
    return 0.5 / self.freq

  @property
  def time_in_swing(self) -> torch.Tensor:
    """Time since lift-off t ``[B]``."""
    return torch.remainder(self.phase, 0.5) / self.freq

  def feet_w(self) -> torch.Tensor:
    """(left, right) sole positions in the world ``[B, 2, 3]``."""
    return self.robot.data.site_pos_w[:, self.site_ids]

  def swing_foot_w(self) -> torch.Tensor:
    """The clock's swing sole in the world ``[B, 3]``."""
    return swing_foot(self.feet_w(), self.swing_left)

  def stance_foot_w(self) -> torch.Tensor:
    """The clock's stance sole in the world ``[B, 3]``."""
    return stance_foot(self.feet_w(), self.swing_left)

  def stance_sole_z(self) -> torch.Tensor:
    """Height of the clock's stance sole in the world ``[B]``."""
    return stance_foot(self.feet_w()[..., 2], self.swing_left)

  # mjlab's CommandTerm interface.

  def reset(self, env_ids: torch.Tensor | slice | None) -> dict[str, float]:
    extras = super().reset(env_ids)
    self._fresh[env_ids] = True
    return extras

  def compute(self, dt: float | torch.Tensor, env_ids: torch.Tensor | None = None) -> None:
    # The auto-reset passes dt per env (0 for the freshly reset ones): keep it for the clock.
    self._dt = dt
    super().compute(dt, env_ids)

  def _resample_command(self, env_ids: torch.Tensor) -> None:
    self.freq[env_ids] = torch.empty(len(env_ids), device=self.device).uniform_(
      *self.cfg.gait_freq_range
    )

  def _update_metrics(self) -> None:
    # Runs at the start of `compute`: the reference planned last step against the foot now.
    self.metrics["planner_valid"] = self.valid.float()
    # A freshly reset env has no reference of this episode yet: 0, not last episode's.
    error = torch.linalg.norm(self.swing_foot_w() - self._desired_w, dim=-1)
    self.metrics["foot_to_reference_m"] = torch.where(self._fresh, 0.0, error)
    self.metrics["planner_ms"].fill_(self.planner_ms)

  def _update_command(self, env_ids: torch.Tensor | None) -> None:
    fresh = self._fresh.clone()
    if env_ids is None:
      # Step 1 for the envs that were not just reset: phi += f dt, lift-off when the clock
      # hands the swing to the other foot.
      dt = self._dt if isinstance(self._dt, torch.Tensor) else torch.full_like(self.phase, self._dt)
      phase = torch.remainder(self.phase + self.freq * dt, 1.0)
      self.phase = torch.where(fresh, self.phase, phase)
      swing_left = self.phase < 0.5
      lifted = (swing_left != self.swing_left) & ~fresh
      if self.cfg.debug_vis:
        # The foot that swung until now lands: its last target joins its history.
        self._push_target_history(lifted, landed_left=self.swing_left)
      self.swing_left = swing_left
      self.lift_off_w = torch.where(lifted[:, None], self.swing_foot_w(), self.lift_off_w)
    # Re-initialise the reset envs from their post-reset state (this runs after `forward()`,
    # so the sole sites are where the reset put the robot): a left lift-off at phi = 0. Masked
    # rather than branched on `fresh.any()`, which would stall the step on a host sync.
    self.phase = torch.where(fresh, 0.0, self.phase)
    self.swing_left = self.swing_left | fresh
    left = self.feet_w()[:, 0]
    self.lift_off_w = torch.where(fresh[:, None], left, self.lift_off_w)
    self._target_w = torch.where(fresh[:, None], left, self._target_w)
    self._desired_w = torch.where(fresh[:, None], left, self._desired_w)
    if self.cfg.debug_vis:
      self.target_history_w = torch.where(
        fresh[:, None, None, None], torch.nan, self.target_history_w
      )
    self._fresh &= ~fresh
    self._planned_at = -1  # the clock moved: plan again once this step's map is cast

  def _push_target_history(self, lifted: torch.Tensor, landed_left: torch.Tensor) -> None:
    """Shift `target_history_w` of the landing foot by one and put its last target first,
    where `lifted` ``[B]`` (masked, no host sync); `landed_left` ``[B]``: the left foot lands."""
    hist = self.target_history_w
    shifted = torch.cat((self._target_w[:, None, None].expand(-1, 2, 1, 3), hist[:, :, :-1]), 2)
    push = lifted[:, None] & torch.stack((landed_left, ~landed_left), -1)  # [B, 2]
    self.target_history_w = torch.where(push[..., None, None], shifted, hist)

  def ensure_planned(self) -> None:
    """Run steps 2-6 if the plan is older than the sensor's last cast.

    The plan is made only from a cast of the current state: read between a physics step (or a
    reset) and the next `sim.sense()`, it would be of a map cast at another pose, so that read
    is an error. In mjlab's step the observations read it right after the cast; a task whose
    observations do not read the planner (its rewards would be the first readers, a step late)
    must add one that does.
    """
    count = self.sensor.sense_count
    if self._planned_at == count:
      return
    if not self.sensor.current:
      raise RuntimeError(
        "FootholdCommand: the plan was read before this step's ray cast (sim.sense()); "
        "observe `elevation_map` or `foothold_target_b`, which read it right after the cast"
      )
    self._planned_at = count
    self.replan()

  def replan(self) -> None:
    """Steps 2-6 of the module docstring for every environment, from the sensor's last cast."""
    cfg = self.planner_cfg
    data = self.robot.data
    base = data.root_link_pos_w
    yaw = data.heading_w

    def to_map(p_w: torch.Tensor) -> torch.Tensor:
      return world_to_yaw_xy(p_w[:, :2] - base[:, :2], yaw)

    self._heights_w = self.sensor_heights()
    # The paper's DCM is of the whole-body CoM (Sec. III-A), not of the pelvis link.
    com_w, com_vel_w = whole_body_com_w(self.robot)
    omega0 = math.sqrt(cfg.gravity / cfg.z0)
    xi_w = com_w[:, :2] + com_vel_w[:, :2] / omega0
    stance_w = self.stance_foot_w()
    stance = to_map(stance_w)
    T = self.swing_time
    t = torch.minimum(self.time_in_swing, T)
    v_cmd = self._env.command_manager.get_command(self.cfg.twist_name)[:, :2]
    nominal = stance + nominal_step(v_cmd, T, cfg.step_width, self.swing_left)
    dz = height_at(cfg, self._heights_w, nominal) - height_at(cfg, self._heights_w, stance)
    k = torch.nan_to_num(dz / T, nan=0.0).clamp(-1.0, 1.0)
    sync = self.cfg.sync_planner_timing and self._heights_w.is_cuda
    if sync:
      torch.cuda.synchronize(self._heights_w.device)
    start = time.perf_counter()
    out = plan_footholds(
      cfg, PlannerInputs(self._heights_w, to_map(xi_w), stance, t, T, k, v_cmd, self.swing_left)
    )
    if sync:
      torch.cuda.synchronize(self._heights_w.device)
    self.planner_ms = 1e3 * (time.perf_counter() - start)
    # Kept for the debug visuals: references to tensors computed anyway, no copies.
    self._nominal_target_yaw, self._xi_w, self._stance_w = nominal, xi_w, stance_w
    self._base_w, self._yaw = base, yaw
    target_xy = base[:, :2] + yaw_to_world_xy(out.xy, yaw)
    target_z = torch.where(out.valid, out.z, stance_w[:, 2])
    self._target_w = torch.cat((target_xy, target_z[:, None]), -1)
    self.valid = out.valid
    # Sole sites sit on the sole (the G1's 1.5 mm above ground in stance), so the terrain
    # height is the landing sole height.
    self._desired_w = bezier_swing(
      self.lift_off_w, self._target_w, (t + self._env.step_dt) / T, self.cfg.swing_clearance
    )

  def sensor_heights(self) -> torch.Tensor:
    """World terrain heights ``[B, H, W]`` (x-major, the planner's layout); NaN where no hit."""
    h, w = self.cfg.planner.map_shape
    data = self.sensor.data
    z = torch.where(data.distances >= 0, data.hit_pos_w[..., 2], torch.nan)
    # mjlab's grid pattern orders rays y-major (meshgrid "xy"): [W, H] -> [H, W].
    return z.view(-1, w, h).transpose(1, 2).contiguous()

  def rays_near(self, points_w: torch.Tensor, radius: float) -> torch.Tensor:
    """Indices into the map scan's rays of a window of cells around each world point
    ``[B, P, >=2]``, ``[B, P, K]``: every ray that hit within `radius` [m] of a point (in the
    plane) is among them, so a term that needs only the ground near a few points (the soles)
    need not test all H x W rays.

    The window is (2k + 1)^2 cells around the point's nearest cell (i, j), clamped into the
    map (a window overhanging an edge repeats edge cells, which a max or a min ignores). A ray
    within `radius` of the point has its cell (i*, j*) with |i* - i| <= radius / res + 1/2
    (the point's index is rounded), an integer, so k = floor(radius / res + 1/2) covers it
    (plus 1e-3 of a cell for float error in the frame; the G1's sole, radius 0.106 m on the
    5 cm map: k = 2, 25 cells). The map frame is the last plan's, which is the last cast's
    (the rays were cast from that pose), so this reads the plan as `heights_w` does: after the
    step's cast, or between the physics and the next cast if the plan was made from the last
    one (a reward's case), and it raises if no plan was made from the last cast.
    """
    self.ensure_planned()
    cfg = self.planner_cfg
    h, w = cfg.map_shape
    xy = world_to_yaw_xy(points_w[..., :2] - self._base_w[:, None, :2], self._yaw[:, None])
    i, j = cell_index(cfg, xy, clamp=False)  # [B, P]
    k = math.floor(radius / cfg.resolution + 0.5 + 1e-3)
    offsets = torch.arange(-k, k + 1, device=xy.device)
    di, dj = (g.reshape(-1) for g in torch.meshgrid(offsets, offsets, indexing="ij"))
    cells_i = (i[..., None] + di).clamp(0, h - 1)  # [B, P, K]
    cells_j = (j[..., None] + dj).clamp(0, w - 1)
    return cells_j * h + cells_i  # the ray of cell (i, j): y-major, as in `sensor_heights`

  # Debug visuals.

  def _debug_vis_impl(self, visualizer: DebugVisualizer) -> None:
    """Draw the method for the visualiser's envs (sizes and colours: the module's constants).

    The swing target and the past targets of both feet (`FOOT_RGB`), the Bezier swing
    reference from lift-off to the target and p_f^d (`SWING_REF_COLOR`), the search window
    around the nominal target (`WINDOW_COLOR`), the elevation-map points coloured by height
    (`MAP_LOW_RGB` to `MAP_HIGH_RGB`), the DCM (`DCM_COLOR`) and the stance sole
    (`STANCE_COLOR`). Drawn from the plan of the sensor's last cast; between a physics step
    and the next cast (where no viewer draws) there is no such plan and nothing is drawn.
    """
    envs = list(visualizer.get_env_indices(self.num_envs))
    if not envs:
      return
    if not self.sensor.current:
      return  # the robot has moved since the last cast: that plan no longer belongs to it
    self.ensure_planned()
    if self._planned_at != self.sensor.sense_count:
      return
    cfg = self.planner_cfg
    ids = torch.tensor(envs, device=self.device)

    # The swing reference of the current swing at s = 0 .. 1: B(0) = lift-off, B(1) = target.
    n = SWING_REF_SAMPLES
    s = torch.linspace(0.0, 1.0, n, device=self.device).repeat(len(envs))
    lift_off = self.lift_off_w[ids].repeat_interleave(n, 0)
    target = self._target_w[ids].repeat_interleave(n, 0)
    curve = bezier_swing(lift_off, target, s, self.cfg.swing_clearance).view(len(envs), n, 3)

    # Window corners: the planner's candidate window (`plan_footholds`), the cells +- the
    # window's half cells around the cell nearest the nominal target (through the centres of
    # its outermost candidates), in the yaw frame, turned into the world, at the map height of
    # the nominal target (the stance sole's where it is unobserved).
    nominal = self._nominal_target_yaw[ids]
    centre = torch.stack(cell_coords(cfg, *cell_index(cfg, nominal, clamp=False)), -1)
    hx, hy = (n * cfg.resolution for n in cfg.window_half_cells)
    half = torch.tensor([[hx, hy], [hx, -hy], [-hx, -hy], [-hx, hy]], device=self.device)
    corners_yaw = centre[:, None] + half  # [E, 4, 2], a closed loop in this order
    base, yaw = self._base_w[ids], self._yaw[ids]
    corners_xy = base[:, None, :2] + yaw_to_world_xy(corners_yaw, yaw[:, None])
    stance = self._stance_w[ids]
    z_nom = height_at(cfg, self._heights_w[ids], nominal)
    z_nom = torch.where(torch.isfinite(z_nom), z_nom, stance[:, 2])
    corners = torch.cat((corners_xy, z_nom[:, None, None].expand(-1, 4, 1)), -1)

    # Map points: the sensor's hits in the planner's [H, W] layout, every MAP_STRIDE-th cell.
    h, w = cfg.map_shape
    hits = self.sensor.data.hit_pos_w[ids].view(-1, w, h, 3).transpose(1, 2)
    hits = hits[:, ::MAP_STRIDE, ::MAP_STRIDE]  # [E, H', W', 3]
    hit = torch.isfinite(self._heights_w[ids, ::MAP_STRIDE, ::MAP_STRIDE])  # [E, H', W']

    cpu = {
      name: x.detach().cpu().numpy()
      for name, x in dict(
        target=self._target_w[ids],
        desired=self._desired_w[ids],
        swing_left=self.swing_left[ids],
        history=self.target_history_w[ids],
        curve=curve,
        corners=corners,
        hits=hits,
        hit=hit,
        xi=self._xi_w[ids],
        stance=stance,
      ).items()
    }
    for k, env in enumerate(envs):
      self._draw_env(visualizer, env, {name: x[k] for name, x in cpu.items()})

  @staticmethod
  def _draw_env(visualizer: DebugVisualizer, env: int, d: dict[str, np.ndarray]) -> None:
    """One env's visuals from its numpy values `d` (the keys `_debug_vis_impl` gathers)."""
    tag = f"foothold/{env}"
    swing = 0 if d["swing_left"] else 1
    visualizer.add_sphere(d["target"], TARGET_RADIUS, (*FOOT_RGB[swing], 1.0), f"{tag}/target")
    for foot, side in enumerate(("left", "right")):
      for age, (p, fade) in enumerate(zip(d["history"][foot], HISTORY_FADE, strict=True)):
        if np.isfinite(p).all():
          color = (*(c + fade * (1.0 - c) for c in FOOT_RGB[foot]), 1.0)
          visualizer.add_sphere(p, HISTORY_RADIUS, color, f"{tag}/history/{side}/{age}")
    curve = d["curve"]
    for i in range(len(curve) - 1):
      visualizer.add_cylinder(
        curve[i], curve[i + 1], SWING_REF_RADIUS, SWING_REF_COLOR, f"{tag}/swing_ref/{i}"
      )
    visualizer.add_sphere(d["desired"], DESIRED_RADIUS, SWING_REF_COLOR, f"{tag}/desired")
    corners = d["corners"]
    for i in range(4):
      visualizer.add_cylinder(
        corners[i], corners[(i + 1) % 4], WINDOW_RADIUS, WINDOW_COLOR, f"{tag}/window/{i}"
      )
    # Map points, labelled by their map cell (i, j); height in [0, 1] over this map's range
    # (a flat map reads 0: all low).
    ii, jj = np.nonzero(d["hit"])
    if len(ii):
      hits = d["hits"][ii, jj]
      z = hits[:, 2]
      frac = (z - z.min()) / max(float(z.max() - z.min()), 1e-6)
      low, high = np.array(MAP_LOW_RGB), np.array(MAP_HIGH_RGB)
      for i, j, p, f in zip(ii, jj, hits, frac, strict=True):
        rgb = ((1.0 - f) * low + f * high).tolist()
        label = f"{tag}/map/{MAP_STRIDE * i},{MAP_STRIDE * j}"
        visualizer.add_sphere(p, MAP_RADIUS, (*rgb, MAP_ALPHA), label)
    stance = d["stance"]
    xi = np.array([*d["xi"], stance[2]])
    up = np.array([0.0, 0.0, PIN_HEIGHT])
    for name, p, color in (("dcm", xi, DCM_COLOR), ("stance", stance, STANCE_COLOR)):
      visualizer.add_sphere(p, POINT_RADIUS, color, f"{tag}/{name}")
      visualizer.add_cylinder(p, p + up, WINDOW_RADIUS, color, f"{tag}/{name}_pin")


def whole_body_com_w(robot) -> tuple[torch.Tensor, torch.Tensor]:
  """Whole-body CoM position and velocity in the world, ``([B, 3], [B, 3])``.

  c is MuJoCo's `subtree_com` of the root body; c_dot = sum_i m_i v_i / M over the robot's
  bodies, v_i each body's CoM velocity (from `cvel`) and m_i the per-world (randomised)
  masses: MuJoCo's `subtree_linvel` of the root, which MuJoCo Warp only computes when a
  sensor asks for it.
  """
  data = robot.data
  com = data.data.subtree_com[:, data.indexing.root_body_id]
  mass = data.model.body_mass[:, data.indexing.body_ids]  # [B or 1, nbody]
  vel = (mass[..., None] * data.body_com_lin_vel_w).sum(1) / mass.sum(-1, keepdim=True)
  return com, vel
