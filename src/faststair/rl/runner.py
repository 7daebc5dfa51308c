"""The training runner: mjlab's rsl_rl runner with atomic checkpoints, run counters that survive
resumes, and resumes from the compact (optimiser-free) checkpoint form."""

from __future__ import annotations

import errno
import shutil
from pathlib import Path

import torch
from mjlab.rl import MjlabOnPolicyRunner

from faststair.rl.checkpoints import INFOS_KEY, is_compact, load_checkpoint
from faststair.utils.console import quiet_stdout, silenced
from faststair.utils.io import atomic_path


class FastStairRunner(MjlabOnPolicyRunner):
  """Writes every checkpoint to a temporary file first and renames it into place, so an
  interruption (Ctrl-C, a pre-empted job) never leaves a truncated ``model_<iter>.pt``.

  ``env_steps`` and ``train_s`` count env steps and training wall time over the whole run,
  resumes included (kept in the checkpoint's infos); the learning rate the adaptive schedule
  has reached is recorded beside them so the compact form can restore it.

  ``verbose=False`` (`faststair train` without ``--verbose``) keeps rsl_rl's prints off the
  console: its observation sets and both networks at construction, the git-diff note and
  the ~40-line block it prints per iteration (the tensorboard scalars are still written);
  `faststair.rl.train` prints one line per iteration instead."""

  def __init__(self, *args, verbose: bool = True, **kwargs):
    with quiet_stdout(not verbose):
      super().__init__(*args, **kwargs)
    if not verbose:
      # Per instance, around rsl_rl's own methods: its Logger has no switch for the print.
      self.logger.log = silenced(self.logger.log)
      self.logger.init_logging_writer = silenced(self.logger.init_logging_writer)
    self.env_steps = 0
    self.train_s = 0.0

  def save(self, path: str, infos=None) -> None:
    ours = {
      "learning_rate": float(self.alg.learning_rate),
      "env_steps": int(self.env_steps),
      "train_s": float(self.train_s),
      "form": "full",
    }
    terrain = self.env.unwrapped.scene.terrain
    if terrain is not None and getattr(terrain, "terrain_origins", None) is not None:
      ours["terrain_levels"] = terrain.terrain_levels.to("cpu", torch.int16)
      ours["terrain_types"] = terrain.terrain_types.to("cpu", torch.int16)
    try:
      with atomic_path(Path(path)) as tmp:
        super().save(str(tmp), {**(infos or {}), INFOS_KEY: ours})
    except RuntimeError as e:
      # torch reports a short write (a full disk, a quota) as "unexpected pos" or "file write
      # failed"; the previous checkpoints are untouched and the temporary is gone.
      if "unexpected pos" not in str(e) and "file write failed" not in str(e):
        raise
      free = shutil.disk_usage(Path(path).parent).free
      raise OSError(
        errno.ENOSPC,
        f"no space left on device writing {path} ({free / 2**20:.0f} MiB free; the earlier "
        "checkpoints are intact, resume once there is room)",
      ) from None

  def load(
    self,
    path: str,
    load_cfg: dict | None = None,
    strict: bool = True,
    map_location: str | None = None,
  ) -> dict:
    """mjlab's load (weights, optimiser, iteration, mjlab's step counter) from a checkpoint
    read with ``weights_only=True`` (`load_checkpoint`; mjlab's own reads any pickle), plus
    the compact form's moment re-estimation and FastStair's counters and curriculum."""
    state = load_checkpoint(Path(path), map_location or self.device)
    if load_cfg is None:
      load_cfg = dict.fromkeys(("actor", "critic", "optimizer", "iteration", "rnd"), True)
    reestimate = bool(load_cfg.get("optimizer")) and is_compact(state)
    if reestimate:
      load_cfg = {**load_cfg, "optimizer": False}
    resumed = self.alg.load(state, load_cfg, strict)
    if resumed:
      self.current_learning_iteration = state["iter"]
    infos = state.get("infos") or {}
    if "env_state" in infos:
      self.env.unwrapped.common_step_counter = infos["env_state"]["common_step_counter"]
    ours = infos.get(INFOS_KEY) or {}
    if reestimate:
      self._reestimate_moments(path, ours)
    if resumed:
      self.env_steps = int(ours.get("env_steps", 0))
      self.train_s = float(ours.get("train_s", 0.0))
      if "terrain_levels" in ours:
        self._restore_terrain_levels(ours["terrain_levels"], ours["terrain_types"])
    return infos

  def _restore_terrain_levels(self, levels: torch.Tensor, types: torch.Tensor) -> None:
    """The terrain curriculum where the checkpoint left it: a chunked run resumes every few
    hundred iterations, and restarting every env at a random initial level each time would
    undo the curriculum. Same envs: each env its level; another number of envs: each env a
    level drawn from those the saved envs of its terrain type had reached."""
    terrain = self.env.unwrapped.scene.terrain
    if terrain is None or getattr(terrain, "terrain_origins", None) is None:
      return
    rows, cols = terrain.terrain_origins.shape[:2]
    device = terrain.terrain_levels.device
    levels, types = levels.to(device, torch.long), types.to(device, torch.long)
    if int(levels.max()) >= rows or int(types.max()) >= cols:
      print(f"[faststair] terrain grid changed ({rows} x {cols}): curriculum levels not restored")
      return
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
    # them onto the restored origins. Without a curriculum step: it would score that reset's
    # "distance walked" from the old origin to the new one and move every env up a level.
    env = self.env.unwrapped
    env.curriculum_manager.compute = lambda env_ids=None: None
    try:
      env.reset()
    finally:
      del env.curriculum_manager.compute

  def _reestimate_moments(self, path: str, ours: dict) -> None:
    """Resume without Adam's moments. rsl_rl's default would restart the learning rate at its
    configured value, while the adaptive schedule may have brought it 100x lower: measured on
    a G1 stage-1 run (8 envs, lr 1e-5 reached), the first resumed update then moved the actor
    ~25x as far as an exact resume's did. So the adapted rate is restored (that alone removes
    the spike), and the first update runs at lr = 0: its 20 minibatch steps (5 epochs x 4)
    fill the moments from real gradients without moving the policy, so learning resumes with
    averaged moments rather than fresh Adam's sign-like steps (each parameter moved by lr
    whatever its gradient's scale); the next update's step then matched the exact resume's
    to 1 %. It costs one iteration of learning per resume."""
    lr = ours.get("learning_rate")
    if lr is None:
      raise ValueError(f"{path}: a compact checkpoint without infos.{INFOS_KEY}.learning_rate")
    alg = self.alg
    alg.learning_rate = float(lr)
    update = alg.update

    def moments_only_update() -> dict:
      for group in alg.optimizer.param_groups:
        group["lr"] = 0.0
      # The adaptive schedule would lift lr 0 to its 1e-5 floor on a KL above 2x the target
      # (the rollout's normaliser updates alone can cause one): off for this update.
      alg.learning_rate, desired_kl, alg.desired_kl = 0.0, alg.desired_kl, None
      try:
        return update()
      finally:
        alg.learning_rate, alg.desired_kl = float(lr), desired_kl
        for group in alg.optimizer.param_groups:
          group["lr"] = float(lr)
        del alg.update

    alg.update = moments_only_update
    print(
      f"[faststair] {Path(path).name} is compact (no optimiser moments): learning rate "
      f"{float(lr):.3g} restored, the first update re-estimates Adam's moments at lr 0",
      flush=True,
    )
