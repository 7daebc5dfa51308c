"""mjlab's `ManagerBasedRlEnv` on the MuJoCo C engine: the same managers, terms and step order.

mjlab builds its `Simulation` inside ``ManagerBasedRlEnv.__init__`` and keeps it as ``self.sim``;
this subclass takes it there (a property) and runs it as a `MujocoCSimulation`, before the scene,
the sensors and the managers see it. Everything else is mjlab's, unchanged: ``step()``,
``reset()``, both reset paths and the order of physics, terminations, rewards, events, resets,
``forward()``, commands, ``sense()`` and observations.
"""

from __future__ import annotations

from mjlab.envs import ManagerBasedRlEnv
from mjlab.sim.sim import Simulation

from faststair.engines.mujoco_c.simulation import MujocoCSimulation


class MujocoCRlEnv(ManagerBasedRlEnv):
  """`ManagerBasedRlEnv` whose physics runs on MuJoCo C in `threads` threads (CPU only)."""

  simulation_class: type[MujocoCSimulation] = MujocoCSimulation
  """What runs mjlab's `Simulation` (a subclass may name its own)."""

  def __init__(self, cfg, device: str, *, threads: int, render_mode: str | None = None) -> None:
    self._threads = threads
    super().__init__(cfg=cfg, device=device, render_mode=render_mode)
    self._sim.check_model_writes()

  @property
  def sim(self) -> MujocoCSimulation:
    return self._sim

  @sim.setter
  def sim(self, sim: Simulation) -> None:
    if not isinstance(sim, MujocoCSimulation):
      sim = self.simulation_class(sim, self._threads, spec=self.scene.spec)
    self._sim = sim

  def close(self) -> None:
    super().close()
    self._sim.close()
