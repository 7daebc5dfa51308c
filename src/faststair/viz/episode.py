"""`faststair plot episode`: a rollout on stairs seen from above, planned vs actual footholds.

One robot walks forward on a staircase for a few seconds. The figure shows the terrain the
elevation map saw (its ray hits, coloured by height), the base path, the soles' touchdown
points, left and right, and for each landing the foothold evaluation counts
(`faststair.eval.mjlab_eval.update_touchdowns`: a swing's last planned target against its
landing, late ones included) the target, with a line from it to the touchdown. With a
checkpoint the trained policy acts; without one the robot holds its default pose and only the
planner's targets move.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from faststair.robots.spec import RobotDescription
from faststair.tasks.names import ACTOR_GROUP, FEET_CONTACT, FOOTHOLD_COMMAND
from faststair.tasks.stages import PRETRAIN
from faststair.utils.errors import FastStairInputError, InputFileNotFound

if TYPE_CHECKING:
  from faststair.rl.contract import PolicyContract


@dataclass(kw_only=True)
class PlotEpisodeArgs:
  """Top-down plot of a rollout on stairs: terrain, planned targets and actual touchdowns."""

  checkpoint: Path | None = None
  """A `faststair train` checkpoint (model_<iter>.pt); none: hold the default pose."""
  out: Path = Path("episode.png")
  seconds: float = 4.0
  speed: float = 0.8
  """Commanded forward speed [m/s]."""
  rise: float = 0.15
  """Stair rise [m]."""
  robot: str = "g1"
  """Robot: g1 (mjlab's Unitree G1) or oli (LimX Oli, from --robot-description)."""
  robot_description: RobotDescription = None
  device: str = "cpu"
  seed: int = 0

  def run(self) -> dict:
    return plot_episode(self)


def episode_env_cfg(args: PlotEpisodeArgs, contract: PolicyContract | None = None):
  """The play task of the checkpoint's stage (stage 1 without one) on one staircase."""
  from faststair.robots import robot_spec
  from faststair.tasks.stairs_env_cfg import (
    fixed_forward_command,
    single_staircase,
    stairs_env_cfg,
  )
  from faststair.terrain.generators import STEP_HEIGHT_RANGE

  if contract is not None and contract.robot != args.robot:
    raise FastStairInputError(
      f"{args.checkpoint} was trained for robot {contract.robot!r}, --robot is {args.robot!r}"
    )
  recorded = contract.robot_description if contract is not None else None
  robot = robot_spec(args.robot, args.robot_description or recorded)
  if contract is not None:
    contract.require(args.checkpoint, robot=robot.name, control_dt=robot.control_dt)
  cfg = stairs_env_cfg(robot, contract.spec if contract is not None else PRETRAIN, play=True)
  cfg.scene.num_envs = 1
  cfg.seed = args.seed
  lo, hi = STEP_HEIGHT_RANGE
  if not lo <= args.rise <= hi:
    raise FastStairInputError(f"--rise must be within {STEP_HEIGHT_RANGE} m, got {args.rise}")
  single_staircase(cfg, rise=args.rise, up=False, platform_width=1.0)
  fixed_forward_command(cfg, args.speed)
  return cfg, robot


def rollout(args: PlotEpisodeArgs) -> dict:
  import torch
  from mjlab.rl import RslRlVecEnvWrapper
  from tensordict import TensorDict

  from faststair.engines import make_env
  from faststair.eval.mjlab_eval import latch_swing_targets, touchdowns, update_touchdowns
  from faststair.rl.contract import load_policy

  contract = actor = None
  if args.checkpoint is not None:
    # Of any stage (stage 1, an expert, the unified LoRA policy, a baseline): the actor its
    # contract describes, in the play task of its own stage.
    actor, contract = load_policy(args.checkpoint, args.device)
  cfg, robot = episode_env_cfg(args, contract)
  env = make_env(cfg, args.device)
  vec = RslRlVecEnvWrapper(env)
  if actor is not None:
    actor.to(args.device)

    def policy(obs):
      return actor(TensorDict({ACTOR_GROUP: obs[ACTOR_GROUP]}, batch_size=[obs.batch_size[0]]))
  else:
    zeros = torch.zeros(1, env.action_manager.total_action_dim, device=args.device)

    def policy(_obs):
      return zeros

  obs = vec.get_observations()
  cmd = env.command_manager.get_term(FOOTHOLD_COMMAND)
  contact = env.scene[FEET_CONTACT]
  rec = {k: [] for k in ("base", "hits", "targets", "touchdowns", "falls")}
  was_down = contact.data.found.bool().clone()
  planned = torch.full((1, 2, 2), torch.nan, device=args.device)
  steps = int(args.seconds / env.step_dt)
  with torch.inference_mode():
    for _ in range(steps):
      # The swing in effect during this step: its foot and its (re-planned) target.
      target, swing_left = cmd.target_w[:, :2].clone(), cmd.swing_left.clone()
      obs, _, dones, _ = vec.step(policy(obs))
      rec["base"].append(env.scene["robot"].data.root_link_pos_w[0].cpu().numpy())
      rec["hits"].append(cmd.sensor.data.hit_pos_w[0, ::3].cpu().numpy())
      down = contact.data.found.bool()
      feet = cmd.feet_w()
      # Every touchdown is drawn; the target lines are those the foothold evaluation counts
      # (`update_touchdowns`: each swing's last target against its landing, late ones too,
      # none for a reset robot), drawn from the target that swing latched.
      latched = latch_swing_targets(planned, target, swing_left)
      planned, error, _ = update_touchdowns(
        planned, target, swing_left, was_down, down, feet[:, :, :2], ~dones.bool()
      )
      onset = touchdowns(was_down, down)[0]
      for side in (0, 1):
        if onset[side]:
          rec["touchdowns"].append((side, feet[0, side].cpu().numpy()))
        if not error[0, side].isnan():
          rec["targets"].append((side, latched[0, side].cpu().numpy(), feet[0, side].cpu().numpy()))
      was_down = down.clone()
      if bool(dones[0]):
        rec["falls"].append(len(rec["base"]))
  env.close()
  return rec


def plot_episode(args: PlotEpisodeArgs) -> dict:
  # Imported here, not at the top: `faststair plot episode --help` must not wait for them.
  import matplotlib

  matplotlib.use("Agg")
  import matplotlib.pyplot as plt
  import numpy as np

  if args.checkpoint is not None and not args.checkpoint.is_file():
    raise InputFileNotFound(f"--checkpoint {args.checkpoint}: no such file")
  rec = rollout(args)
  hits = np.concatenate(rec["hits"])
  base = np.array(rec["base"])
  fig, ax = plt.subplots(figsize=(9, 7))
  sc = ax.scatter(hits[:, 0], hits[:, 1], c=hits[:, 2], s=2, cmap="viridis", alpha=0.5)
  fig.colorbar(sc, ax=ax, shrink=0.7, label="terrain height [m] (elevation-map hits)")
  # A fall resets the episode: break the path there instead of drawing the jump.
  path = np.insert(base, [f for f in rec["falls"] if f < len(base)], np.nan, axis=0)
  ax.plot(path[:, 0], path[:, 1], "k-", lw=1.2, label=f"base path ({len(rec['falls'])} falls)")
  colours = ("tab:red", "tab:cyan")
  for side, target, actual in rec["targets"]:
    ax.plot(*target[:2], "x", color=colours[side], ms=9, mew=2)
    ax.plot([target[0], actual[0]], [target[1], actual[1]], color=colours[side], lw=0.8)
  for side, actual in rec["touchdowns"]:
    ax.plot(*actual[:2], "o", mfc="none", mec=colours[side], ms=7, mew=1.5)
  ax.plot([], [], "x", color="k", label="planned target (at touchdown)")
  ax.plot([], [], "o", mfc="none", mec="k", label="actual touchdown")
  ax.set_aspect("equal")
  ax.set_xlabel("x [m]")
  ax.set_ylabel("y [m]")
  errors = [float(np.linalg.norm(t[:2] - a[:2])) for _, t, a in rec["targets"]]
  who = args.checkpoint.name if args.checkpoint else "default pose (no checkpoint)"
  ax.set_title(
    f"{args.seconds:.1f} s on {100 * args.rise:.0f} cm stairs at {args.speed} m/s, policy: {who}\n"
    f"{len(rec['touchdowns'])} touchdowns, mean planar target error "
    f"{np.mean(errors) if errors else float('nan'):.3f} m (red: left, cyan: right)"
  )
  ax.legend(loc="upper left", fontsize=8)
  fig.tight_layout()
  args.out.parent.mkdir(parents=True, exist_ok=True)
  fig.savefig(args.out, dpi=110)
  plt.close(fig)
  print(f"wrote {args.out}")
  return {"touchdowns": len(rec["touchdowns"]), "target_errors_m": errors, "falls": rec["falls"]}
