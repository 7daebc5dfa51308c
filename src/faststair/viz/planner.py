"""`faststair plot planner`: the paper's Fig. 7 view of the planner on a staircase.

A point-foot VHIP walks up a staircase on the planner's footholds: each step the robot-
centred map is sampled from the world terrain and the planner picks the swing foot's target.
At each lift-off the DCM sits at its nominal periodic offset from the stance foot, as a
tracking policy keeps it; a pure LIP that stepped exactly on terrain-shifted targets would
carry each shift delta into the next step amplified by e^sigma(T) (~4.5) and soon leave the
0.6 m window. The figure shows the elevation and the steepness cost top-down with the search
windows and the chosen footholds, so one sees at a glance whether targets sit on treads.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
  # matplotlib, numpy, torch and the planner are imported where they run: `faststair plot
  # planner --help` must not wait for them.
  import numpy as np
  import torch

  from faststair.planner import PlannerCfg


@dataclass(kw_only=True)
class PlotPlannerArgs:
  """Draw planned footholds on a staircase (elevation, steepness, windows), like Fig. 7."""

  out: Path = Path("planner.png")
  """Where to write the PNG."""
  steps: int = 8
  """Footsteps to plan."""
  speed: float = 0.8
  """Commanded forward speed [m/s]."""
  swing_time: float = 0.4
  """Swing duration T [s]."""
  rise: float = 0.17
  """Stair rise [m]."""
  tread: float = 0.30
  """Stair tread [m]."""
  first_edge: float = 0.35
  """World x of the first riser [m]."""

  def run(self) -> Path:
    from faststair.planner import PlannerCfg
    from faststair.utils.checks import output_file, require_range

    # Checked here, naming the option: the planner's own checks would read as a bug.
    require_range("--steps", self.steps, 1)
    require_range("--swing-time", self.swing_time, 0.0, lo_open=True, unit="s")
    require_range("--tread", self.tread, 0.0, lo_open=True, unit="m")
    for option, value in (("--speed", self.speed), ("--rise", self.rise)):
      require_range(option, value)  # finite
    require_range("--first-edge", self.first_edge)
    output_file("--out", self.out)
    walk = walk_stairs(PlannerCfg(), self)
    return draw(PlannerCfg(), self, walk)


@dataclass
class Step:
  stance_w: np.ndarray
  target_w: np.ndarray
  nominal_w: np.ndarray
  origin_w: np.ndarray
  swing_left: bool
  valid: bool


def world_heights(args: PlotPlannerArgs, x_w: torch.Tensor) -> torch.Tensor:
  """Terrain height at world x (the staircase ascends along +x, uniform in y)."""
  from faststair.terrain import staircase_height

  return staircase_height(x_w, rise=args.rise, tread=args.tread, first_edge=args.first_edge)


def walk_stairs(cfg: PlannerCfg, args: PlotPlannerArgs) -> list[Step]:
  import torch

  from faststair.planner import PlannerInputs, plan_footholds, sigma
  from faststair.planner.dcm import nominal_offset, nominal_step
  from faststair.terrain import stair_heights

  T = torch.tensor([args.swing_time])
  v = torch.tensor([[args.speed, 0.0]])
  swing_left = torch.tensor([True])
  stance_w = torch.tensor([[0.0, -cfg.step_width / 2]])
  zero = torch.zeros(1)
  walk = []
  k_prev = zero
  for _ in range(args.steps):
    s_T = sigma(T, k_prev, cfg.z0, cfg.gravity)
    xi_w = stance_w + nominal_offset(v, T, s_T, cfg.pelvis_width, ~swing_left)
    # Map frame: yaw = 0 and origin under the base, taken midway between stance and DCM.
    origin = torch.tensor([[float((stance_w[0, 0] + xi_w[0, 0]) / 2), 0.0]])
    heights = stair_heights(
      cfg, 1, rise=args.rise, tread=args.tread, first_edge=args.first_edge - float(origin[0, 0])
    )
    heights = heights - world_heights(args, origin[:, 0])[:, None, None]
    stance = stance_w - origin
    nominal = stance + nominal_step(v, T, cfg.step_width, swing_left)
    # VHIP slope: the CoM rises with the terrain between the stance foot and the nominal
    # target over the swing, clipped to the paper's [-1, 1].
    dz = world_heights(args, (nominal + origin)[:, 0]) - world_heights(args, stance_w[:, 0])
    k = torch.clamp(dz / T, -1.0, 1.0)
    out = plan_footholds(
      cfg, PlannerInputs(heights, xi_w - origin, stance, zero, T, k, v, swing_left)
    )
    target_w = out.xy + origin
    walk.append(
      Step(
        stance_w[0].numpy().copy(),
        target_w[0].numpy(),
        (nominal + origin)[0].numpy(),
        origin[0].numpy(),
        bool(swing_left),
        bool(out.valid),
      )
    )
    stance_w, swing_left, k_prev = target_w, ~swing_left, k
  return walk


def draw(cfg: PlannerCfg, args: PlotPlannerArgs, walk: list[Step]) -> Path:
  import matplotlib

  matplotlib.use("Agg")
  import matplotlib.pyplot as plt
  import numpy as np
  import torch
  from matplotlib.patches import Rectangle

  from faststair.planner import steepness_map

  x_hi = max(s.target_w[0] for s in walk) + 0.5
  region = (-0.4, x_hi, -0.6, 0.6)
  big = replace(cfg, map_size=(region[1] - region[0], region[3] - region[2]))
  H, W = big.map_shape
  # Half a cell off the risers, so every tread holds the same number of cells.
  xs = region[0] + cfg.resolution * (np.arange(H) + 0.5)
  heights = world_heights(args, torch.tensor(xs, dtype=torch.float32))[None, :, None].expand(
    1, H, W
  )
  steep = steepness_map(big, heights.contiguous())[0].numpy()
  extent = (
    region[2] - cfg.resolution / 2,
    region[3] + cfg.resolution / 2,
    xs[0] - cfg.resolution / 2,
    xs[-1] + cfg.resolution / 2,
  )

  fig, axes = plt.subplots(1, 2, figsize=(11, 8), sharey=True)
  panels = ((heights[0].numpy(), "terrain", "height [m]"), (steep, "magma", "steepness S [m/m]"))
  for ax, (img, cmap, label) in zip(axes, panels, strict=True):
    # Plotted as seen from above with the robot walking up the page: x up, y to the left.
    im = ax.imshow(img, origin="lower", extent=extent, cmap=cmap, aspect="equal")
    ax.invert_xaxis()
    fig.colorbar(im, ax=ax, shrink=0.7, label=label)
    n_treads = int((x_hi - args.first_edge) / args.tread) + 1
    for n in range(n_treads):
      centre = args.first_edge + (n + 0.5) * args.tread
      ax.axhline(centre, color="w", lw=0.6, ls=":", alpha=0.8)
    for s in walk:
      colour = "tab:red" if s.swing_left else "tab:cyan"
      wx, wy = cfg.window
      ax.add_patch(
        Rectangle(
          (s.nominal_w[1] - wy / 2, s.nominal_w[0] - wx / 2),
          wy,
          wx,
          fill=False,
          ec=colour,
          lw=0.8,
          ls="--",
          alpha=0.7,
        )
      )
      ax.plot(s.nominal_w[1], s.nominal_w[0], "x", color=colour, ms=6, mew=1.2)
      fl, fw = cfg.foot_size
      ax.add_patch(
        Rectangle(
          (s.target_w[1] - fw / 2, s.target_w[0] - fl / 2),
          fw,
          fl,
          fc=colour,
          ec="k",
          lw=0.8,
          alpha=0.9,
        )
      )
    ax.set_xlabel("y [m] (left)")
  axes[0].set_ylabel("x [m] (walking direction)")
  axes[0].set_title("elevation, search windows (dashed), nominal (x), footholds")
  axes[1].set_title("steepness cost: Sobel slope, foot-box mean")
  fig.suptitle(
    f"FastStair planner: {args.steps} steps at {args.speed} m/s, T = {args.swing_time} s, "
    f"stairs {100 * args.rise:.0f} cm x {100 * args.tread:.0f} cm (dotted: tread centres; "
    "red: left foot, cyan: right)"
  )
  fig.tight_layout()
  args.out.parent.mkdir(parents=True, exist_ok=True)
  fig.savefig(args.out, dpi=110)
  plt.close(fig)
  print(f"wrote {args.out}")
  return args.out
