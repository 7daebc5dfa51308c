"""`faststair bench learning`: does the stage-1 wiring teach anything? A learned run beside a
frozen control, over seeds.

A wiring check, like an RL library's "does it learn" test, not stair running: on a 2-core CPU
the stair task steps ~70-150 env-steps/s, 1/500 of what stage 1 gets on a GPU. Each seed runs
the same preset twice from the same initial policy and the same env seed: once with PPO
updating it ("learned"), once with it frozen at its initialisation, normalisers included
("control"). Per iteration both write the mean length of the episodes that ended, the
termination rate, the episode return, the per-step foothold and velocity-tracking rewards and
the termination causes; the JSON and a PNG of the curves go to ``--out``. The learned curves
must separate from the control by more than the seed-to-seed spread.

The preset (`wiring_preset`, documented in docs/learning.md) is stage 1 with what a CPU budget
cannot afford removed; with ``--num-envs 4096 --device cuda`` the same code is the real
learning curve of that preset.
"""

from __future__ import annotations

import json
import math
import statistics
import time
from collections import deque
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from faststair.engines import EngineOption, ThreadsOption
from faststair.rl.precision import (
  Precision,
  UpdatePrecision,
  check_update_precision,
  resolve_update_precision,
)
from faststair.robots.spec import RobotDescription
from faststair.tasks.names import FOOTHOLD_REWARD, TRACK_LINEAR_VELOCITY_REWARD, TWIST_COMMAND
from faststair.utils.errors import FastStairInputError, InputNotADirectory

if TYPE_CHECKING:  # torch is imported where it runs: `--help` must not wait for it
  import torch

PRESETS = ("wiring", "stage1")


@dataclass(kw_only=True)
class BenchLearningArgs:
  """Learned vs frozen-control curves of a reduced stage-1 preset, over seeds."""

  preset: Literal["wiring", "stage1"] = "wiring"
  """wiring: the reduced stage 1 of docs/learning.md; stage1: stage 1 as `train` runs it."""
  num_envs: int = 32
  iterations: int = 80
  """PPO iterations per run (the stage's rollout of 24 env steps at 50 Hz each, as in training)."""
  seeds: tuple[int, ...] = (0, 1)
  device: str = "auto"
  """cpu, cuda, cuda:N or auto."""
  engine: EngineOption = "auto"
  threads: ThreadsOption = None
  robot: str = "g1"
  robot_description: RobotDescription = None
  clip_reward_at_zero: bool | None = None
  """Override the preset's clipping of each step's total reward at zero."""
  alive_bonus: float | None = None
  """Override the preset's per-step alive reward (mjlab's `is_alive`); 0 removes it."""
  termination_penalty: float | None = None
  """Override the preset's termination penalty (mjlab's `is_terminated`, a negative weight)."""
  init_std: float | None = None
  """Override the preset's initial action std (the actor's Gaussian)."""
  output_init_gain: float | None = None
  """Override the preset's scale of the actor's initial last-layer weights."""
  update_precision: UpdatePrecision = "fp32"
  """`faststair train --update-precision`: the learned runs' PPO update in fp32, bf16,
  or auto (bf16 where the device has native bfloat16); the result records the one that
  took effect."""
  control: bool = True
  """Also run the frozen-policy control of every seed."""
  out: Path = Path("bench_learning")
  """Directory for learning.json and learning.png."""

  def run(self) -> dict:
    return bench_learning(self)


@dataclass(kw_only=True)
class Preset:
  """What the wiring check changes in stage 1 (everything else is `train pretrain`'s)."""

  flat: bool = True
  """Flat ground only: stairs cannot be learned in a CPU budget, standing and stepping can."""
  commands: bool = True
  """Replace stage 1's twist command by the bands below (False: keep stage 1's, with mjlab's
  heading controller)."""
  lin_vel_x: tuple[float, float] = (0.0, 0.5)
  """Forward command band [m/s]: the low end of stage 1's."""
  lin_vel_y: tuple[float, float] = (0.0, 0.0)
  ang_vel_z: tuple[float, float] = (-0.2, 0.2)
  init_std: float = 0.3
  """Initial action std: 1.0 with the G1's action scale knocks the robot over by itself."""
  output_init_gain: float = 1.0
  """Scale of the actor's last-layer weights at initialisation (bias zeroed when < 1): 0.01
  starts the policy at the default pose, the "small policy output layer" of Andrychowicz et
  al. 2021 (What matters in on-policy RL), instead of a random posture that falls."""
  alive_bonus: float = 0.0
  """Weight of mjlab's `is_alive` (per second, as every mjlab reward)."""
  termination_penalty: float = 0.0
  """Weight of mjlab's `is_terminated` (a fall ends the episode with this one-off charge)."""
  episode_length_s: float = 10.0
  """Episodes time out after this: long enough to show standing, short enough to end inside
  a run so the mean episode length can grow to its cap."""
  pushes: bool = False
  """mjlab's velocity kicks and FastStair's force impulses."""
  clip_reward_at_zero: bool = False
  """legged_gym's ``only_positive_rewards``: the total reward of a step is max(r, 0), so a
  robot never earns by ending its episode early."""
  penalty_curriculum: bool = False
  """Keep the walking recipe's penalty curriculum (`WalkLevers.penalty_curriculum`). Off in the
  wiring check: it scales an arm's penalties by that arm's own episode lengths, so the learned
  arm's and the frozen control's returns would be scored under different weights."""


PRESET_DEFAULTS = {
  # The reduced stage 1 chosen from the CPU measurements in docs/learning.md: Table I's weights
  # and mjlab's reward set are kept. The G1 falls in ~1.4 s from its default pose with zero
  # actions (mjlab's own flat G1 task too), so what a CPU budget can show is balance being
  # learned: the policy starts at the default pose (small output layer) with a small std.
  # A termination penalty, an alive bonus or clipping each step's reward at zero did not
  # lengthen episodes within 25 iterations (docs/learning.md); they stay options.
  "wiring": Preset(output_init_gain=0.01),
  "stage1": Preset(
    flat=False,
    commands=False,
    init_std=1.0,
    episode_length_s=20.0,
    pushes=True,
    penalty_curriculum=True,
  ),
}


def wiring_preset(robot, preset: Preset):
  """(env cfg, agent cfg) of stage 1 reduced by `preset`."""
  from mjlab.envs import mdp as envs_mdp
  from mjlab.managers.reward_manager import RewardTermCfg
  from mjlab.terrains.config import flat

  from faststair.rl.ppo_cfg import stairs_ppo_cfg
  from faststair.tasks.stages import PRETRAIN
  from faststair.tasks.stairs_env_cfg import stairs_env_cfg
  from faststair.tasks.walk_levers import WalkLevers

  # Stage 1 as `train` builds it by default (the recipe's walk levers), then reduced.
  levers = WalkLevers()
  if not preset.penalty_curriculum:
    levers = replace(levers, penalty_curriculum=None)
  env_cfg = levers.apply(stairs_env_cfg(robot, PRETRAIN))
  agent_cfg = stairs_ppo_cfg(PRETRAIN, robot.name, robot.control_dt)
  if preset.flat:
    gen = env_cfg.scene.terrain.terrain_generator
    gen.sub_terrains = {"flat": flat(proportion=1.0)}
    gen.num_rows, gen.num_cols, gen.curriculum = 2, 2, False
    env_cfg.curriculum.pop("terrain_levels", None)
    env_cfg.scene.terrain.max_init_terrain_level = None
  if preset.commands:
    twist = env_cfg.commands[TWIST_COMMAND].ranges
    twist.lin_vel_x, twist.lin_vel_y, twist.ang_vel_z = (
      preset.lin_vel_x,
      preset.lin_vel_y,
      preset.ang_vel_z,
    )
    # Yaw from the band above, not from mjlab's heading controller (which can ask up to its
    # own ang_vel_z limit to turn towards a random heading).
    env_cfg.commands[TWIST_COMMAND].heading_command = False
    twist.heading = None
  if not preset.pushes:
    env_cfg.events.pop("push_robot", None)
    env_cfg.events.pop("force_impulse", None)
  env_cfg.episode_length_s = preset.episode_length_s
  if preset.alive_bonus:
    env_cfg.rewards["alive"] = RewardTermCfg(func=envs_mdp.is_alive, weight=preset.alive_bonus)
  if preset.termination_penalty:
    env_cfg.rewards["termination"] = RewardTermCfg(
      func=envs_mdp.is_terminated, weight=preset.termination_penalty
    )
  agent_cfg.actor.distribution_cfg["init_std"] = preset.init_std
  return env_cfg, agent_cfg


def _run(
  robot,
  preset: Preset,
  args: BenchLearningArgs,
  seed: int,
  learn: bool,
  device: str,
  precision: Precision,
):
  """One run: ``{"rows": per-iteration rows, "actor_change": ||theta_end - theta_0||, ...}``
  (`_actor_state`: exactly 0 for the frozen control)."""
  import torch
  from mjlab.rl import MjlabOnPolicyRunner, RslRlVecEnvWrapper

  from faststair.engines import make_env
  from faststair.rl.ppo_cfg import shrink_actor_output

  env_cfg, agent_cfg = wiring_preset(robot, preset)
  env_cfg.scene.num_envs = args.num_envs
  env_cfg.seed = agent_cfg.seed = seed
  agent_cfg.logger = "tensorboard"
  agent_cfg.algorithm.update_precision = precision
  env = make_env(env_cfg, device, engine=args.engine, threads=args.threads)
  vec_env = RslRlVecEnvWrapper(env, clip_actions=agent_cfg.clip_actions)
  torch.manual_seed(seed)
  runner = MjlabOnPolicyRunner(vec_env, asdict(agent_cfg), log_dir=None, device=device)
  alg = runner.alg
  if preset.output_init_gain != 1.0:
    shrink_actor_output(alg.actor, preset.output_init_gain)
  initial = _actor_state(alg.actor).clone()
  terms = env.reward_manager.active_terms
  term_index = {n: terms.index(n) for n in (FOOTHOLD_REWARD, TRACK_LINEAR_VELOCITY_REWARD)}
  causes = list(env.termination_manager.active_terms)
  rows: list[dict] = []
  obs = vec_env.get_observations().to(device)
  # The frozen control stays at its initialisation: its normalisers are in eval mode (rsl_rl's
  # `EmpiricalNormalization.update` learns only in training mode) and it takes no update.
  if learn:
    alg.train_mode()
  else:
    alg.eval_mode()
  # Mean over the last num_envs episodes that ended (rsl_rl's rolling-buffer convention): the
  # envs start together, so per-iteration means of the few episodes ending in it would swing.
  ended_len: deque[float] = deque(maxlen=args.num_envs)
  ended_ret: deque[float] = deque(maxlen=args.num_envs)
  ep_return = torch.zeros(args.num_envs, device=device)
  ep_len = torch.zeros(args.num_envs, device=device)
  for it in range(args.iterations):
    start = time.perf_counter()
    # Accumulated on the device and read once per iteration: no host sync per env step.
    per_step = torch.zeros(len(term_index), device=device)
    reward_sum = torch.zeros((), device=device)
    cause_counts = torch.zeros(len(causes), device=device)
    terminated = torch.zeros((), device=device)
    ended = []  # per step: (length, return) of the episodes that ended, NaN elsewhere
    with torch.inference_mode():
      for _ in range(agent_cfg.num_steps_per_env):
        actions = alg.act(obs)
        obs, rewards, dones, extras = vec_env.step(actions.to(device))
        if preset.clip_reward_at_zero:
          rewards = rewards.clamp(min=0.0)
        alg.process_env_step(obs, rewards, dones, extras)
        per_step += env.reward_manager._step_reward[:, list(term_index.values())].mean(0)
        ep_return += rewards
        reward_sum += rewards.mean()
        ep_len += 1
        done = dones > 0
        tm = env.termination_manager
        cause_counts += torch.stack([tm.get_term(c).sum() for c in causes]).float()
        terminated += tm.terminated.sum()
        nan = torch.full_like(ep_len, math.nan)
        ended.append(
          torch.stack((torch.where(done, ep_len, nan), torch.where(done, ep_return, nan)))
        )
        ep_len = torch.where(done, 0.0, ep_len)
        ep_return = torch.where(done, 0.0, ep_return)
      alg.compute_returns(obs)
    ended_now = torch.stack(ended, 1).flatten(1).cpu()  # [2, T * B]
    keep = ~ended_now[0].isnan()
    ended_len.extend(ended_now[0, keep].tolist())
    ended_ret.extend(ended_now[1, keep].tolist())
    counts = dict(zip(causes, cause_counts.cpu().long().tolist(), strict=True))
    terminations = int(terminated)
    per_step_h = dict(
      zip(term_index, (per_step / agent_cfg.num_steps_per_env).tolist(), strict=True)
    )
    if learn:
      alg.update()
    else:
      alg.storage.clear()
    elapsed = time.perf_counter() - start
    steps = agent_cfg.num_steps_per_env * args.num_envs
    rows.append(
      {
        "iteration": it,
        "env_steps": steps,
        "episode_length": statistics.mean(ended_len) if ended_len else math.nan,
        "episode_return": statistics.mean(ended_ret) if ended_ret else math.nan,
        "termination_rate": terminations / steps,
        "reward_per_step": float(reward_sum) / agent_cfg.num_steps_per_env,
        "foothold_reward": per_step_h[FOOTHOLD_REWARD],
        "tracking_reward": per_step_h["track_linear_velocity"],
        "terminations": counts,
        "env_steps_per_s": steps / elapsed,
        "action_std": float(alg.get_policy().output_std.detach().mean()),
      }
    )
    r = rows[-1]
    print(
      f"[bench learning] seed {seed} {'learned' if learn else 'control'} it {it:4d}  "
      f"ep len {r['episode_length']:6.1f}  term/step {r['termination_rate']:.4f}  "
      f"r/step {r['reward_per_step']:+.4f}  "
      f"foothold {r['foothold_reward']:.3f}  track {r['tracking_reward']:.3f}  "
      f"{r['env_steps_per_s']:5.0f} env-steps/s",
      flush=True,
    )
  env.close()
  final = _actor_state(alg.actor)
  return {
    "rows": rows,
    "actor_change": float(torch.linalg.norm(final - initial)),
    "actor_init_norm": float(torch.linalg.norm(initial)),
  }


def _actor_state(actor: torch.nn.Module) -> torch.Tensor:
  """The actor's weights, action std and observation-normaliser statistics, flattened; the
  normaliser's sample count is left out (it only counts, and would dominate the norm)."""
  import torch

  return torch.cat(
    [
      t.detach().flatten().float()
      for name, t in actor.state_dict().items()
      if not name.endswith("count")
    ]
  )


def _tail_mean(rows: list[dict], key: str, frac: float = 0.25) -> float:
  vals = [r[key] for r in rows[-max(1, int(len(rows) * frac)) :] if not math.isnan(r[key])]
  return statistics.mean(vals) if vals else math.nan


def separation(runs: dict, key: str) -> dict:
  """Learned minus control of `key` over the last quarter of each run, per seed, against the
  seed-to-seed spread (max - min over seeds of either arm)."""
  learned = [_tail_mean(r["learned"], key) for r in runs.values()]
  control = [_tail_mean(r["control"], key) for r in runs.values() if "control" in r]
  if not control:
    return {"learned": learned}
  gap = statistics.mean(learned) - statistics.mean(control)
  spread = max(max(learned) - min(learned), max(control) - min(control))
  return {
    "learned": learned,
    "control": control,
    "gap": gap,
    "seed_spread": spread,
    "separated": abs(gap) > spread,
  }


def bench_learning(args: BenchLearningArgs) -> dict:
  from faststair.engines import check_threads, resolve_engine
  from faststair.rl.launch import resolve_device
  from faststair.robots import robot_spec

  if args.num_envs < 1 or args.iterations < 1 or not args.seeds:
    raise FastStairInputError(
      f"--num-envs and --iterations must be >= 1 and --seeds non-empty, got "
      f"{args.num_envs}, {args.iterations}, {args.seeds}"
    )
  if args.out.exists() and not args.out.is_dir():
    raise InputNotADirectory(f"--out {args.out} exists and is not a directory")
  device = resolve_device(args.device)
  engine = resolve_engine(args.engine, device)
  check_threads(args.threads)
  warning = check_update_precision(args.update_precision, device)
  if warning:
    print(f"[bench learning] warning: {warning}", flush=True)
  precision = resolve_update_precision(args.update_precision, device)
  args.out.mkdir(parents=True, exist_ok=True)
  robot = robot_spec(args.robot, args.robot_description)
  preset = PRESET_DEFAULTS[args.preset]
  overrides = {
    "clip_reward_at_zero": args.clip_reward_at_zero,
    "alive_bonus": args.alive_bonus,
    "termination_penalty": args.termination_penalty,
    "init_std": args.init_std,
    "output_init_gain": args.output_init_gain,
  }
  preset = Preset(**{**asdict(preset), **{k: v for k, v in overrides.items() if v is not None}})
  start = time.time()
  runs: dict[str, dict] = {}
  actor_change: dict[str, dict] = {}
  actor_init: dict[str, dict] = {}
  for seed in args.seeds:
    arms = {"learned": True, "control": False} if args.control else {"learned": True}
    for arm, learn in arms.items():
      out = _run(robot, preset, args, seed, learn, device, precision)
      runs.setdefault(str(seed), {})[arm] = out["rows"]
      actor_change.setdefault(str(seed), {})[arm] = out["actor_change"]
      actor_init.setdefault(str(seed), {})[arm] = out["actor_init_norm"]
  result = {
    "preset": args.preset,
    "preset_values": asdict(preset),
    "robot": robot.name,
    "device": device,
    "engine": engine,
    "update_precision": precision,
    "num_envs": args.num_envs,
    "iterations": args.iterations,
    "env_steps_per_run": args.iterations * runs[str(args.seeds[0])]["learned"][0]["env_steps"],
    "wall_s": time.time() - start,
    "runs": runs,
    "actor_change": actor_change,
    "actor_init_norm": actor_init,
    "separation": {
      key: separation(runs, key)
      for key in ("episode_length", "termination_rate", "episode_return", "foothold_reward")
    },
  }
  (args.out / "learning.json").write_text(json.dumps(result, indent=1) + "\n")
  _plot(result, args.out / "learning.png")
  for key, s in result["separation"].items():
    if "gap" in s:
      print(
        f"[bench learning] {key}: learned - control {s['gap']:+.4g} over the last quarter, "
        f"seed spread {s['seed_spread']:.4g}: {'separated' if s['separated'] else 'NOT separated'}"
      )
  print(f"[bench learning] wrote {args.out / 'learning.json'} and learning.png")
  return result


def _plot(result: dict, path: Path) -> None:
  import matplotlib

  matplotlib.use("Agg")
  import matplotlib.pyplot as plt

  keys = (
    ("episode_length", "mean length of ended episodes [steps]"),
    ("termination_rate", "terminations per env-step"),
    ("foothold_reward", "foothold reward per step (weighted)"),
    ("tracking_reward", "velocity tracking per step (weighted)"),
    ("env_steps_per_s", "env-steps/s"),
  )
  fig, axes = plt.subplots(2, 3, figsize=(15, 8))
  colours = {"learned": "tab:blue", "control": "tab:grey"}
  for ax, (key, title) in zip(axes.flat, keys, strict=False):
    for seed, run in result["runs"].items():
      for arm, rows in run.items():
        ax.plot(
          [r["iteration"] for r in rows],
          [r[key] for r in rows],
          color=colours[arm],
          ls="-" if seed == next(iter(result["runs"])) else "--",
          label=f"{arm} seed {seed}",
        )
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("PPO iteration")
  axes.flat[0].legend(fontsize=8)
  ax = axes.flat[5]
  labels, values, colors = [], [], []
  for seed, run in result["runs"].items():
    for arm, rows in run.items():
      for c in rows[0]["terminations"]:
        n = sum(r["terminations"][c] for r in rows)
        if n:
          labels.append(f"{arm} {seed}\n{c}")
          values.append(n)
          colors.append(colours[arm])
  ax.bar(labels, values, color=colors)
  ax.set_title("termination causes (whole run)", fontsize=10)
  ax.tick_params(axis="x", labelsize=7)
  fig.suptitle(
    f"bench learning: preset {result['preset']}, {result['robot']}, {result['num_envs']} envs, "
    f"{result['device']}"
  )
  fig.tight_layout()
  fig.savefig(path, dpi=80)
  plt.close(fig)
