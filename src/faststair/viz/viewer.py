"""mjlab's browser viewer (viser) as `faststair play` opens it: on a chosen port, and stoppable
from another thread (a test, a notebook) as well as by Ctrl+C.

mjlab's `ViserPlayViewer` makes its own server on viser's default port and runs until the
process is interrupted; this one is given its server and runs until `stop()`. Everything else
(the scene, the playback controls, the command terms' GUI: the twist command's joystick
sliders, the debug visuals, the reward and metric plots, the Checkpoints tab) is mjlab's.
This module imports viser and mjlab at its top: `faststair.viz.play` imports it only where a
viewer opens, so `faststair play --help` does not wait for them.
"""

from __future__ import annotations

import threading

import viser
from mjlab.viewer import ViserPlayViewer
from mjlab.viewer.base import EnvProtocol, PolicyProtocol
from mjlab.viewer.viser.viewer import CheckpointManager
from typing_extensions import override


class PlayViewer(ViserPlayViewer):
  """`ViserPlayViewer` serving on `port` (viser takes the next free one when it is in use; 0:
  any free port) until `stop()`, Ctrl+C or ``run(num_steps)``'s last step."""

  def __init__(
    self,
    env: EnvProtocol,
    policy: PolicyProtocol,
    *,
    port: int,
    checkpoint_manager: CheckpointManager | None = None,
  ) -> None:
    server = viser.ViserServer(port=port, label="FastStair", verbose=False)
    try:
      super().__init__(env, policy, viser_server=server, checkpoint_manager=checkpoint_manager)
    except BaseException:
      server.stop()
      raise
    self._stop_requested = threading.Event()

  @property
  def server(self) -> viser.ViserServer:
    return self._server

  @property
  def port(self) -> int:
    """The port the server is bound to (the one asked for, unless it was taken or 0)."""
    return self._server.get_port()

  @property
  def url(self) -> str:
    return f"http://localhost:{self.port}"

  def stop(self) -> None:
    """End `run()` after its current tick (callable from any thread)."""
    self._stop_requested.set()

  @override
  def is_running(self) -> bool:
    return not self._stop_requested.is_set()

  @override
  def close(self) -> None:
    # The server was handed in, so mjlab's close leaves it running; this viewer owns it.
    super().close()
    self._server.stop()
