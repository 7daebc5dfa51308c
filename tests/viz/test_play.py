"""`faststair play CHECKPOINT`: an MP4 of the play task (offscreen), mjlab's browser viewer's
scene (the robot's meshes and the debug markers) and, with Chromium, the page it serves.

docs/play.png is the browser test's screenshot:
``FASTSTAIR_PLAY_SCREENSHOT=docs/play.png pytest -m slow tests/viz/test_play.py -k browser``.
"""

from __future__ import annotations

import base64
import dataclasses
import json
import os
import re
import shutil
import subprocess
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from faststair.cli import main
from faststair.rl.contract import DualExpertActor, PolicyContract, load_policy
from faststair.tasks.stages import BASELINES, STAGES
from faststair.utils.video import read_mp4
from faststair.viz.play import PlayArgs, open_viewer, play_env_cfg

SECONDS, WIDTH, HEIGHT = 0.6, 320, 240
STEPS = 30  # SECONDS at the G1's 50 Hz


@pytest.fixture(scope="module")
def video(zero_policy, tmp_path_factory) -> Path:
  """`faststair play --video` of the default-pose policy: 0.6 s (30 steps) at 320 x 240."""
  out = tmp_path_factory.mktemp("play") / "play.mp4"
  argv = ["play", str(zero_policy[0]), "--video", str(out), "--video-seconds", str(SECONDS)]
  main([*argv, "--video-width", str(WIDTH), "--video-height", str(HEIGHT), "--num-envs", "2"])
  return out


def test_the_video_plays_in_real_time(video):
  frames, fps = read_mp4(video)
  # A frame every 2nd of the G1's 20 ms steps (the whole division of 50 Hz nearest 30 fps),
  # from the reset state on: 15 frames of 40 ms for 30 steps.
  assert frames.shape == (STEPS // 2, HEIGHT, WIDTH, 3)
  assert fps == pytest.approx(25.0)
  assert not list(video.parent.glob(".*partial*"))  # the temporary was renamed into place


def test_the_video_shows_a_scene_that_moves(video):
  """Not blank (many colours: terrain, robot, sky), and the robot settling from its reset
  pose changes the frames over the 0.6 s."""
  frames, _ = read_mp4(video)
  for f in (frames[0], frames[-1]):
    q = f.astype(np.int64)
    assert len(np.unique(q[..., 0] << 16 | q[..., 1] << 8 | q[..., 2])) > 500
    assert f.std() > 20
  change = np.abs(frames[1:].astype(int) - frames[:-1]).mean(axis=(1, 2, 3))
  assert (change > 0).mean() > 0.8  # nearly every step moves something
  assert np.abs(frames[-1].astype(int) - frames[1]).mean() > 2.0


def _checkpoint_of_stage(zero_policy: tuple[Path, Path], stage: str, root: Path) -> Path:
  """A checkpoint of `stage` with the zero policy's layout (the stages' actors see the same
  observation) and a freshly initialised actor of its architecture."""
  contract = PolicyContract.of_checkpoint(zero_policy[0])
  actor = contract.actor
  if stage == "lora":
    actor = DualExpertActor(hidden_dims=actor.hidden_dims)
  contract = dataclasses.replace(contract, stage=stage, actor=actor)
  out = root / stage
  out.mkdir()
  contract.write(out)
  torch.save({"actor_state_dict": contract.build_actor().state_dict()}, out / "model_3.pt")
  return out / "model_3.pt"


@pytest.mark.parametrize("stage", STAGES + BASELINES)
def test_every_stage_builds_its_play_task(zero_policy, stage, tmp_path):
  """Each stage's checkpoint gets its own stage's play task (no noise, pushes or curriculum)
  on one staircase per robot, and its actor acts on that task's observation."""
  ckpt = _checkpoint_of_stage(zero_policy, stage, tmp_path)
  actor, contract = load_policy(ckpt)
  args = PlayArgs(checkpoint=ckpt, num_envs=3, rise=0.12)
  cfg = play_env_cfg(args, contract)
  terrain = cfg.scene.terrain.terrain_generator
  assert cfg.scene.num_envs == 3 and terrain.num_cols == 3 and terrain.num_rows == 1
  assert terrain.sub_terrains["stairs"].step_height_range == (0.12, 0.12)
  assert "push_robot" not in cfg.events and not cfg.observations["actor"].enable_corruption
  assert cfg.commands["foothold"].debug_vis and cfg.commands["twist"].debug_vis
  obs = TensorDict({"actor": torch.zeros(3, contract.actor_obs_dim)}, batch_size=[3])
  assert actor(obs).shape == (3, contract.action_dim)


def test_an_oli_checkpoint_builds_the_oli_task(oli_zero_policy):
  _, contract = load_policy(oli_zero_policy[0])
  cfg = play_env_cfg(PlayArgs(checkpoint=oli_zero_policy[0]), contract)
  assert contract.robot == "oli"
  assert cfg.decimation * cfg.sim.mujoco.timestep == pytest.approx(contract.control.control_dt)


def test_an_oli_video(oli_zero_policy, tmp_path):
  """The whole --video path for Oli (its own description, 100 Hz control: 33.3 fps)."""
  out = tmp_path / "oli.mp4"
  main(["play", str(oli_zero_policy[0]), "--video", str(out), "--video-seconds", "0.1"])
  frames, fps = read_mp4(out)
  # 0.1 s is 10 of Oli's 10 ms steps, a frame every 3rd (100 Hz / 3 nearest 30 fps): steps 0,
  # 3, 6, 9; the container stores the rate rounded.
  assert frames.shape == (4, 480, 640, 3) and fps == pytest.approx(100.0 / 3, rel=1e-3)
  assert frames[-1].std() > 20


# --- the browser viewer --------------------------------------------------------------------


@pytest.fixture(scope="module")
def viewer(zero_policy):
  """The viewer on two robots, on a free port, stepping in a background thread."""
  v = open_viewer(PlayArgs(checkpoint=zero_policy[0], port=0, num_envs=2, device="cpu"))
  thread = threading.Thread(target=v.run, daemon=True)
  thread.start()
  yield v
  v.stop()
  thread.join(timeout=60)
  v.env.close()
  assert not thread.is_alive(), "the viewer did not stop"


def _scene(viewer, ready, timeout: float = 180.0) -> dict:
  """The server's scene nodes (name -> handle) once `ready(nodes)`; the last ones seen on a
  timeout (the assertions then name what is missing)."""
  deadline = time.monotonic() + timeout
  while True:
    nodes = dict(viewer.server.scene._handle_from_node_name)
    if ready(nodes) or time.monotonic() > deadline:
      return nodes
    time.sleep(0.2)


def _stepped(viewer) -> bool:
  return viewer.get_status().step_count > 2


MARKERS = {
  "arrow_shafts": "the twist command's velocity arrows",
  "spheres": "the planner's targets and map points (FootholdCommand._debug_vis_impl)",
  "cylinders": "the planner's swing curve and search window (FootholdCommand._debug_vis_impl)",
}


def _markers(nodes: dict) -> dict[str, int]:
  """Debug marker node -> its instance count, for the robot on show."""
  return {
    name.rsplit("/", 1)[1]: len(h.batched_positions)
    for name, h in nodes.items()
    if name.startswith("/debug/env_0/") and hasattr(h, "batched_positions")
  }


def test_the_viewer_serves_the_robot_and_the_markers(viewer):
  assert re.fullmatch(r"http://localhost:\d+", viewer.url) and viewer.port > 0
  nodes = _scene(viewer, lambda n: _stepped(viewer) and set(MARKERS) <= set(_markers(n)))
  bodies = {n.split("/")[3] for n in nodes if re.match(r"^/bodies/robot/[^/]+/group\d$", n)}
  for body in ("pelvis", "torso_link", "left_ankle_roll_link", "right_ankle_roll_link"):
    assert body in bodies, f"no mesh of the robot's {body} in the scene: {sorted(bodies)}"
  assert len(bodies) >= 25  # every link of the G1 that has a visual mesh
  assert any(n.startswith("/fixed_bodies/terrain/") for n in nodes), "no staircase"
  markers = _markers(nodes)
  for name, what in MARKERS.items():
    assert markers.get(name, 0) >= 1, f"no {what} ({name}) in the scene: {markers}"
  # The planner's own markers, told apart from the foot-height scan's spheres: a swing target
  # in a foot's colour, its map points (hundreds), its swing curve and window (cylinders).
  from faststair.tasks.mdp import foothold_command as fc

  spheres = nodes["/debug/env_0/spheres"]
  colors = np.asarray(spheres.batched_colors, dtype=float) / 255.0
  feet = np.asarray(fc.FOOT_RGB)
  assert (np.abs(colors[:, None] - feet[None]).max(-1) < 0.01).any(), "no swing target sphere"
  assert markers["spheres"] >= 100, f"too few spheres for the planner's map points: {markers}"
  assert markers["cylinders"] >= fc.SWING_REF_SAMPLES - 1 + 4, markers
  assert viewer.get_status().step_count > 0 and viewer.get_status().last_error is None


def test_the_viewer_has_the_velocity_sliders(viewer):
  """The twist command's joystick (Commands > Twist): mjlab's, with this stage's ranges."""
  _scene(viewer, lambda n: _stepped(viewer))
  twist = viewer.env.unwrapped.command_manager.get_term("twist")
  sliders = twist._joystick_sliders
  assert [s.label for s in sliders] == ["lin_vel_x", "lin_vel_y", "ang_vel_z"]
  assert sliders[0].max == pytest.approx(1.0)  # stage 1's v_x band ends at 1 m/s


def _chromium() -> str | None:
  for name in ("chromium", "chromium-browser", "google-chrome", "chrome"):
    if found := shutil.which(name):
      return found
  return None


class _Browser:
  """Headless Chromium driven over the DevTools protocol (its websocket: viser's `websockets`
  dependency), with WebGL on SwiftShader, Chromium's CPU renderer."""

  def __init__(self, exe: str, profile: Path, size: tuple[int, int]):
    from websockets.sync.client import connect

    self.proc = subprocess.Popen(
      [
        exe,
        "--headless=new",
        "--no-sandbox",  # root in a container
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        "--remote-debugging-port=0",
        f"--user-data-dir={profile}",
        f"--window-size={size[0]},{size[1]}",
        "--hide-scrollbars",
        "about:blank",
      ],
      stderr=subprocess.PIPE,
      text=True,
    )
    for line in self.proc.stderr:
      if m := re.search(r"DevTools listening on ws://[^:]+:(\d+)/", line):
        break
    else:
      raise RuntimeError(f"{exe} exited with {self.proc.wait()} before DevTools came up")
    # Chromium keeps logging to stderr: drain it, or it blocks once the pipe is full.
    threading.Thread(target=self.proc.stderr.read, daemon=True).start()
    pages = json.load(urllib.request.urlopen(f"http://127.0.0.1:{m[1]}/json/list", timeout=30))
    page = next(p for p in pages if p["type"] == "page")
    self.ws = connect(page["webSocketDebuggerUrl"], max_size=2**27, open_timeout=30)
    self._id = 0
    w, h = size
    self.call(
      "Emulation.setDeviceMetricsOverride", width=w, height=h, deviceScaleFactor=1, mobile=False
    )

  def call(self, method: str, **params):
    self._id += 1
    self.ws.send(json.dumps({"id": self._id, "method": method, "params": params}))
    while True:
      reply = json.loads(self.ws.recv(timeout=120))
      if reply.get("id") == self._id:
        if "error" in reply:
          raise RuntimeError(f"{method}: {reply['error']}")
        return reply.get("result", {})

  def screenshot(self) -> np.ndarray:
    import imageio.v2 as imageio

    png = base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])
    return np.asarray(imageio.imread(png, format="png"))[..., :3]

  def close(self) -> None:
    self.ws.close()
    self.proc.terminate()
    self.proc.wait(timeout=30)


HIDE_NOTICES = """document.querySelectorAll('[class*="Notification"]').forEach(
  e => e.style.display = 'none')"""
"""JavaScript: hide viser's notices (SwiftShader's 'Software WebGL rendering detected')."""
PANEL_X, GIZMO = 930, (720, 80)
"""The 3D view is left of viser's control panel in a 1280 px wide window; its axes gizmo sits
in the bottom-left corner (from row 720, to column 80)."""


def canvas_shares(rgb: np.ndarray) -> dict[str, float]:
  """Shares of the 3D view's pixels in the colours of what it shows: viser's white sky, the
  red staircase (mjlab's stair terrain), the robot's dark parts (head, hands, joints) and the
  bluish markers (the planner's elevation-map points, low ones blue, and the velocity
  arrows); and the number of distinct colours."""
  c = rgb[:, :PANEL_X].astype(np.int64)
  keep = np.ones(c.shape[:2], dtype=bool)
  keep[GIZMO[0] :, : GIZMO[1]] = False
  c = c[keep]
  r, g, b = c[:, 0], c[:, 1], c[:, 2]
  hi, lo = c.max(-1), c.min(-1)
  return {
    "sky": float((lo > 245).mean()),
    "stairs": float(((r - g > 60) & (r > 150)).mean()),
    "robot": float(((hi < 90) & (hi - lo < 25)).mean()),
    "markers": float((b - r > 25).mean()),
    "colours": float(len(np.unique(r << 16 | g << 8 | b))),
  }


MIN_SHARES = {"sky": 0.03, "stairs": 0.2, "robot": 2e-4, "markers": 5e-4, "colours": 2000}


@pytest.mark.slow
def test_the_browser_draws_the_scene(viewer, tmp_path):
  """Chromium loads the viewer's page and draws it with WebGL: sky, stairs, robot and markers
  on the canvas (one to two minutes on two CPU cores: SwiftShader draws the G1's meshes). The
  simulation is paused first, with the robot still upright in its pit: the page then gets one
  complete scene, not one whose markers are rebuilt as it loads."""
  exe = _chromium()
  if exe is None:
    pytest.skip("no Chromium on PATH (Debian: apt-get install chromium): needed to load the page")
  _scene(viewer, lambda n: _stepped(viewer) and set(MARKERS) <= set(_markers(n)))
  viewer.request_toggle_pause()
  _scene(viewer, lambda n: viewer.get_status().paused, timeout=30)
  browser = _Browser(exe, tmp_path / "profile", (1280, 800))
  try:
    t0 = time.monotonic()
    browser.call("Page.navigate", url=viewer.url)
    # The page fades the scene in as the meshes arrive over the websocket: poll.
    while True:
      browser.call("Runtime.evaluate", expression=HIDE_NOTICES)
      shot = browser.screenshot()
      shares = canvas_shares(shot)
      if all(shares[k] >= v for k, v in MIN_SHARES.items()) or time.monotonic() - t0 > 300:
        break
      time.sleep(2.0)
  finally:
    browser.close()
    viewer.request_toggle_pause()
  import imageio.v2 as imageio

  out = Path(os.environ.get("FASTSTAIR_PLAY_SCREENSHOT", tmp_path / "play.png"))
  imageio.imwrite(out, shot)
  assert shot.shape == (800, 1280, 3)
  for k, v in MIN_SHARES.items():
    assert shares[k] >= v, f"{out}: {k} {shares[k]:.4g} < {v} ({shares})"
