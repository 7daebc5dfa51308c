"""The training runner: mjlab's rsl_rl runner with named hook points, atomic checkpoints, run
counters that survive resumes, and resumes from the compact (optimiser-free) checkpoint form.

What training does beyond rsl_rl's loop is a `RunnerHook` passed to `FastStairRunner`
(progress rows, the wall-time budget, a chunk's return: `faststair.rl.train`) or an override
here (the lr-0 moments update of a compact resume, the checkpoint record). No method of an
rsl_rl or mjlab object is replaced at run time."""

from __future__ import annotations

import errno
import os
import shutil
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import torch
from mjlab.rl import MjlabOnPolicyRunner
from rsl_rl.utils import check_nan

from faststair.rl.checkpoints import INFOS_KEY, RunRecord, is_compact, load_checkpoint
from faststair.rl.lora import class_path
from faststair.rl.ppo import FastStairPPO
from faststair.utils.console import quiet_stdout
from faststair.utils.errors import DiskFull, FastStairInputError
from faststair.utils.io import atomic_path


@dataclass(frozen=True, kw_only=True)
class Iteration:
  """One finished PPO iteration, as the hooks see it."""

  it: int
  """Its index (the run's count, resumes included)."""
  start_it: int
  """The first iteration of this `learn` call."""
  total_it: int
  """One past the last iteration this `learn` call would run."""
  collect_s: float
  """Wall time of the rollout [s]."""
  learn_s: float
  """Wall time of the returns and the update [s]."""
  phase_s: Mapping[str, float] = field(default_factory=dict)
  """The iteration's wall time by phase [s]: ``act``, ``env``, ``storage`` (the rollout's,
  summed over its steps: collect_s is their sum), ``returns`` and ``update`` (learn_s)."""
  env_steps: int
  """Env steps this iteration collected, over every GPU worker."""
  loss: dict
  """The update's losses (rsl_rl's ``loss_dict``; empty for none)."""
  learning_rate: float
  """The learning rate after the update."""
  episodes_ended: int
  """Episodes that ended during the rollout (this worker's envs)."""
  time_outs: int
  """Those of them that ended by the time-out (the rest by a termination)."""


class RunnerHook:
  """Named hook points of `FastStairRunner.learn`. Subclass and override the ones you need;
  the runner calls each hook's methods in the order the hooks were passed, on every GPU
  worker (rank 0 alone writes files: test ``runner.logger.writer is not None``)."""

  def on_iteration(self, runner: FastStairRunner, iteration: Iteration) -> None:
    """After the iteration's update, the run's counters and rsl_rl's log; before the
    periodic checkpoint."""

  def should_stop(self, runner: FastStairRunner, iteration: Iteration) -> bool:
    """After the periodic checkpoint: True ends training now, with a checkpoint of this
    iteration. Rank 0's answer is every worker's."""
    return False

  def on_checkpoint(self, runner: FastStairRunner, path: Path) -> None:
    """After ``model_<it>.pt`` was written (rank 0 only)."""


class FastStairRunner(MjlabOnPolicyRunner):
  """mjlab's runner with:

  - `learn`: rsl_rl's loop with the `RunnerHook` points, in this order per iteration:
    rollout, returns, update, counters, rsl_rl's log, ``on_iteration``, the
    periodic checkpoint, ``should_stop``; then the final checkpoint.
  - `save`: every checkpoint goes to a temporary file first and is renamed into place, so an
    interruption (Ctrl-C, a pre-empted job) never leaves a truncated ``model_<iter>.pt``; the
    `RunRecord` rides in its infos.
  - `load`: checkpoints are read with ``weights_only=True``; a compact one re-estimates Adam's
    moments (`_reestimate_moments`); the counters and the terrain curriculum come back.

  ``env_steps`` and ``train_s`` count env steps and training wall time over the whole run,
  resumes included. ``stopped_at`` is the iteration a hook stopped at, None otherwise.

  ``verbose=False`` (`faststair train` without ``--verbose``) keeps rsl_rl's prints off the
  console: its observation sets and both networks at construction, the git-diff note and
  the ~40-line block it prints per iteration (the tensorboard scalars are still written);
  a hook prints FastStair's one line per iteration instead."""

  def __init__(
    self, *args, verbose: bool = True, hooks: Sequence[RunnerHook] = (), **kwargs
  ) -> None:
    with quiet_stdout(not verbose):
      super().__init__(*args, **kwargs)
    self.verbose = verbose
    self.hooks = tuple(hooks)
    self.env_steps = 0
    self.train_s = 0.0
    self.last_save_s = 5.0
    """Wall time of the last checkpoint write and its ``on_checkpoint`` hooks [s] (5 s until
    one is timed): budgets use it."""
    self.stopped_at: int | None = None
    self._saved_it: int | None = None

  # -- the loop -------------------------------------------------------------------------

  def learn(self, num_learning_iterations: int, init_at_random_ep_len: bool = False) -> None:
    """rsl_rl 5.4's ``OnPolicyRunner.learn``, step for step, with the hook points (see the
    class docstring). rsl_rl's loop has no hook of its own; rsl-rl-lib is pinned to 5.4 in
    pyproject.toml, and tests/rl/test_runner.py compares this loop's rollout with rsl_rl's."""
    env, alg, cfg = self.env, self.alg, self.cfg
    obs = self._begin(init_at_random_ep_len)
    start_it = self.current_learning_iteration
    total_it = start_it + num_learning_iterations
    self.stopped_at = None
    for it in range(start_it, total_it):
      obs, ended, time_outs, phase_s = self._rollout(obs)
      started = time.perf_counter()
      loss = alg.update()
      phase_s["update"] = time.perf_counter() - started
      collect_s = phase_s["act"] + phase_s["env"] + phase_s["storage"]
      learn_s = phase_s["returns"] + phase_s["update"]
      self.current_learning_iteration = it
      steps = cfg["num_steps_per_env"] * env.num_envs * self.gpu_world_size
      self.env_steps += steps
      self.train_s += collect_s + learn_s
      with quiet_stdout(not self.verbose):
        self.logger.log(
          it=it,
          start_it=start_it,
          total_it=total_it,
          collect_time=collect_s,
          learn_time=learn_s,
          loss_dict=loss,
          learning_rate=alg.learning_rate,
          action_std=alg.get_policy().output_std,
          rnd_weight=alg.rnd.weight if cfg["algorithm"]["rnd_cfg"] else None,
        )
      done = Iteration(
        it=it,
        start_it=start_it,
        total_it=total_it,
        collect_s=collect_s,
        learn_s=learn_s,
        phase_s=phase_s,
        env_steps=steps,
        loss=dict(loss),
        learning_rate=float(alg.learning_rate),
        episodes_ended=int(ended),
        time_outs=int(time_outs),
      )
      for hook in self.hooks:
        hook.on_iteration(self, done)
      if self.logger.writer is not None and it % cfg["save_interval"] == 0:
        self.save(self._checkpoint_path(it))
      if self._agree([hook.should_stop(self, done) for hook in self.hooks]):
        self.stopped_at = it
        break
    if self.logger.writer is not None:
      if self._saved_it != self.current_learning_iteration:
        self.save(self._checkpoint_path(self.current_learning_iteration))
      self.logger.stop_logging_writer()

  def _begin(self, init_at_random_ep_len: bool) -> torch.Tensor:
    """rsl_rl's set-up before the first iteration; returns the first observation."""
    env = self.env
    if init_at_random_ep_len:
      env.episode_length_buf = torch.randint_like(
        env.episode_length_buf, high=int(env.max_episode_length)
      )
    obs = env.get_observations().to(self.device)
    self.alg.train_mode()
    if self.is_distributed:
      self.alg.broadcast_parameters()
    with quiet_stdout(not self.verbose):
      self.logger.init_logging_writer()
    return obs

  def _rollout(self, obs: torch.Tensor):
    """One iteration's rollout and returns, rsl_rl's order: per step the policy's action, the
    env step, then the storage (the NaN check, the transition, the logger's episode sums).
    Returns the last observation, the episodes ended and timed out (counted on the device, read
    once per iteration: no host sync per step) and the wall time of each phase [s] (``act``,
    ``env``, ``storage``, ``returns``; host time, so on a GPU a phase is charged for the
    kernels it waits on rather than those it launches)."""
    env, alg, cfg = self.env, self.alg, self.cfg
    rnd = bool(cfg["algorithm"]["rnd_cfg"])
    phase_s = dict.fromkeys(("act", "env", "storage", "returns"), 0.0)
    ended = torch.zeros((), dtype=torch.long, device=self.device)
    time_outs = torch.zeros((), dtype=torch.long, device=self.device)
    clock = time.perf_counter
    with torch.inference_mode():
      for _ in range(cfg["num_steps_per_env"]):
        t0 = clock()
        actions = alg.act(obs)
        t1 = clock()
        obs, rewards, dones, extras = env.step(actions.to(env.device))
        t2 = clock()
        if cfg.get("check_for_nan", True):
          check_nan(obs, rewards, dones)
        obs, rewards = obs.to(self.device), rewards.to(self.device)
        dones = dones.to(self.device)
        alg.process_env_step(obs, rewards, dones, extras)
        intrinsic = alg.intrinsic_rewards if rnd else None
        self.logger.process_env_step(rewards, dones, extras, intrinsic)
        ended += (dones > 0).sum()
        if "time_outs" in extras:
          time_outs += (extras["time_outs"].to(self.device) > 0).sum()
        t3 = clock()
        phase_s["act"] += t1 - t0
        phase_s["env"] += t2 - t1
        phase_s["storage"] += t3 - t2
      t0 = clock()
      alg.compute_returns(obs)
      phase_s["returns"] = clock() - t0
    return obs, ended, time_outs, phase_s

  def _checkpoint_path(self, it: int) -> str:
    return os.path.join(self.logger.log_dir, f"model_{it}.pt")

  def _agree(self, answers: list[bool]) -> bool:
    """Whether any hook asked to stop, as rank 0 sees it: every GPU worker must leave the same
    iteration (a worker that stopped alone would hang the others' all-reduce)."""
    stop = any(answers)
    if self.is_distributed:
      flag = torch.tensor([float(stop)], device=self.device)
      torch.distributed.broadcast(flag, src=0)
      stop = bool(flag.item())
    return stop

  # -- checkpoints ------------------------------------------------------------------------

  def save(self, path: str, infos=None) -> None:
    terrain = self.env.unwrapped.scene.terrain
    curriculum = terrain is not None and getattr(terrain, "terrain_origins", None) is not None
    record = RunRecord(
      learning_rate=float(self.alg.learning_rate),
      env_steps=int(self.env_steps),
      train_s=float(self.train_s),
      form="full",
      terrain_levels=terrain.terrain_levels.to("cpu", torch.int16) if curriculum else None,
      terrain_types=terrain.terrain_types.to("cpu", torch.int16) if curriculum else None,
    )
    started = time.monotonic()
    try:
      with atomic_path(Path(path)) as tmp:
        super().save(str(tmp), {**(infos or {}), INFOS_KEY: record.to_infos()})
    except RuntimeError as e:
      # torch reports a short write (a full disk, a quota) as "unexpected pos" or "file write
      # failed"; the previous checkpoints are untouched and the temporary is gone.
      if "unexpected pos" not in str(e) and "file write failed" not in str(e):
        raise
      free = shutil.disk_usage(Path(path).parent).free
      raise DiskFull(
        errno.ENOSPC,
        f"no space left on device writing {path} ({free / 2**20:.0f} MiB free; the earlier "
        "checkpoints are intact, resume once there is room)",
      ) from None
    self._saved_it = self.current_learning_iteration
    for hook in self.hooks:
      hook.on_checkpoint(self, Path(path))
    # With its hooks (a chunk's return writes the compact form beside it): a budget stop pays
    # for both.
    self.last_save_s = time.monotonic() - started

  def load(
    self,
    path: str,
    load_cfg: dict | None = None,
    strict: bool = True,
    map_location: str | None = None,
    *,
    state: dict | None = None,
  ) -> dict:
    """mjlab's load (weights, optimiser, iteration, mjlab's step counter) from a checkpoint
    read with ``weights_only=True`` (`load_checkpoint`; mjlab's own reads any pickle), plus
    the compact form's moment re-estimation and FastStair's counters and curriculum. `state`:
    the file's contents where the caller has read them already (`Checkpoint.loaded`)."""
    if state is None:
      state = load_checkpoint(Path(path), map_location or self.device)
    if load_cfg is None:
      load_cfg = dict.fromkeys(("actor", "critic", "optimizer", "iteration", "rnd"), True)
    reestimate = bool(load_cfg.get("optimizer")) and is_compact(state)
    if reestimate:
      load_cfg = {**load_cfg, "optimizer": False}
    record = RunRecord.of(state, path)
    resumed = self.alg.load(state, load_cfg, strict)
    if resumed:
      self.current_learning_iteration = state["iter"]
    if reestimate:
      if record is None:
        raise FastStairInputError(
          f"{path}: a compact checkpoint without infos.{INFOS_KEY}.learning_rate"
        )
      self._reestimate_moments(path, record)
    if resumed and record is not None:
      self.env_steps, self.train_s = record.env_steps, record.train_s
      if record.terrain_levels is not None:
        self._restore_terrain_levels(record.terrain_levels, record.terrain_types)
    infos = state.get("infos") or {}
    if "env_state" in infos:
      # After the curriculum's restore: that reset relies on the fresh env's counter of 0.
      self.env.unwrapped.common_step_counter = infos["env_state"]["common_step_counter"]
    return infos

  def _restore_terrain_levels(self, levels: torch.Tensor, types: torch.Tensor) -> None:
    """The terrain curriculum where the checkpoint left it: a chunked run resumes every few
    hundred iterations, and restarting every env at a random initial level each time would
    undo the curriculum. Same envs: each env its level; another number of envs: each env a
    level drawn from those the saved envs of its terrain type had reached."""
    env = self.env.unwrapped
    terrain = env.scene.terrain
    if terrain is None or getattr(terrain, "terrain_origins", None) is None:
      return
    rows, cols = terrain.terrain_origins.shape[:2]
    device = terrain.terrain_levels.device
    levels, types = levels.to(device, torch.long), types.to(device, torch.long)
    if int(levels.max()) >= rows or int(types.max()) >= cols:
      print(f"[faststair] terrain grid changed ({rows} x {cols}): curriculum levels not restored")
      return
    if env.common_step_counter != 0:
      # mjlab's terrain curriculum holds the levels on a reset only before the first step
      # (`terrain_levels_vel`): later, the reset below would score the jump to the restored
      # origins as distance walked and move every env up a level.
      raise RuntimeError("terrain levels are restored into a fresh env only (no step yet)")
    mine = terrain.terrain_types
    if levels.shape == mine.shape and torch.equal(types, mine):
      new = levels
    else:
      new = terrain.terrain_levels.clone()
      for t in range(cols):
        pool, here = levels[types == t], mine == t
        if len(pool) and bool(here.any()):
          new[here] = pool[torch.randint(len(pool), (int(here.sum()),), device=device)]
    terrain.terrain_levels[:] = new
    terrain.env_origins[:] = terrain.terrain_origins[new, mine]
    # The robots still stand on the sub-terrains of the levels drawn at construction: reset
    # them onto the restored origins (the curriculum holds still: the counter is 0).
    env.reset()
    if not torch.equal(terrain.terrain_levels, new):
      raise RuntimeError("the reset after restoring the terrain levels moved them")

  def _reestimate_moments(self, path: str, record: RunRecord) -> None:
    """Resume without Adam's moments. rsl_rl's default would restart the learning rate at its
    configured value, while the adaptive schedule may have brought it 100x lower: measured on
    a G1 stage-1 run (8 envs, lr 1e-5 reached), the first resumed update then moved the actor
    ~25x as far as an exact resume's did. So the adapted rate is restored (that alone removes
    the spike), and the first update runs at lr = 0 (`FastStairPPO.refill_moments`): its 20
    minibatch steps (5 epochs x 4) fill the moments from real gradients without moving the
    policy, so learning resumes with averaged moments rather than fresh Adam's sign-like steps
    (each parameter moved by lr whatever its gradient's scale); the next update's step then
    matched the exact resume's to 1 %. It costs one iteration of learning per resume."""
    if not isinstance(self.alg, FastStairPPO):
      raise FastStairInputError(
        f"{path} is compact: resuming it needs algorithm.class_name {class_path(FastStairPPO)}, "
        f"the runner config names {type(self.alg).__name__}"
      )
    self.alg.refill_moments(record.learning_rate)
    print(
      f"[faststair] {Path(path).name} is compact (no optimiser moments): learning rate "
      f"{record.learning_rate:.3g} restored, the first update re-estimates Adam's moments at "
      "lr 0",
      flush=True,
    )
