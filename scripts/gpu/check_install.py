"""Check that the wheelhouse's install gives a working FastStair stack (on the host, or here).

Every distribution installed in SITE must have its requirements (markers evaluated for this
interpreter, extras skipped) met by what is importable, the host's own packages included,
and so must FastStair's own; the key modules must import; Warp must start. With a CUDA device,
one MuJoCo Warp step runs on it.

  PYTHONPATH=/tmp/site:src python3 scripts/gpu/check_install.py [--site /tmp/site] [--require-cuda]
"""

import argparse
import importlib
import importlib.metadata as md
import platform
import sys
from collections.abc import Callable, Iterable
from pathlib import Path

import tomllib
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[2]
MODULES = ("mjlab", "mujoco", "mujoco_warp", "warp", "rsl_rl", "tyro", "faststair")
FALLING_BOX = """<mujoco><worldbody><geom type="plane" size="1 1 .1"/>
<body pos="0 0 1"><freejoint/><geom type="box" size=".1 .1 .1"/></body></worldbody></mujoco>"""


def _installed_version(name: str) -> str | None:
  try:
    return md.version(name)
  except md.PackageNotFoundError:
    return None


def unsatisfied(
  requirements: Iterable[tuple[str, str]],
  version_of: Callable[[str], str | None] = _installed_version,
) -> list[str]:
  """The (requirement, required by) pairs that what is installed does not meet, as messages."""
  out = []
  for text, who in requirements:
    req = Requirement(text)
    if req.marker and not req.marker.evaluate({"extra": ""}):
      continue  # another platform's or an extra's
    version = version_of(req.name)
    if version is None:
      out.append(f"{who} needs {req}: {req.name} is not installed")
    elif not req.specifier.contains(version, prereleases=True):
      out.append(f"{who} needs {req}: {req.name} {version} is installed")
  return out


def site_requirements(site: Path) -> tuple[list[tuple[str, str]], list[str]]:
  """(requirement, required by) for every distribution in `site`, and their names."""
  reqs, names = [], []
  for dist in md.distributions(path=[str(site)]):
    names.append(canonicalize_name(name := dist.metadata["Name"]))
    reqs += [(r, f"{name} {dist.version}") for r in dist.requires or []]
  return reqs, names


def gpu_step(device: str = "cuda:0") -> str:
  """One MuJoCo Warp step of a falling box on `device`; what it did."""
  import mujoco
  import mujoco_warp as mjw
  import warp as wp

  wp.config.quiet = True  # one line per compiled kernel otherwise
  model = mujoco.MjModel.from_xml_string(FALLING_BOX)
  data = mujoco.MjData(model)
  with wp.ScopedDevice(device):
    m, d = mjw.put_model(model), mjw.put_data(model, data)
    mjw.step(m, d)
    wp.synchronize()
    z = float(d.qpos.numpy().reshape(-1)[2])
  if not 0.99 < z < 1.0:
    raise RuntimeError(f"the box's height after one step is {z}, not just under 1")
  return f"one mujoco_warp step on {device}: box z 1 -> {z:.6f}"


def main(argv: list[str] | None = None) -> int:
  ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
  ap.add_argument("--site", type=Path, default=Path("/tmp/site"))
  ap.add_argument("--require-cuda", action="store_true", help="fail when no CUDA device is seen")
  ap.add_argument("--no-gpu-step", action="store_true", help="skip the MuJoCo Warp step (compiles)")
  args = ap.parse_args(argv)
  failures = []
  print(f"python {platform.python_version()} at {sys.executable}; libc {platform.libc_ver()}")

  reqs, names = site_requirements(args.site) if args.site.is_dir() else ([], [])
  print(f"{args.site}: {len(names)} distributions" if names else f"{args.site}: none installed")
  failures += [
    f"{n} is installed twice in {args.site}" for n in sorted(set(names)) if names.count(n) > 1
  ]
  own = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
  failures += unsatisfied([*reqs, *((r, "faststair") for r in own)])

  dists = md.packages_distributions()
  for name in MODULES:
    try:
      mod = importlib.import_module(name)
      version = md.version(dists[name][0]) if name in dists else getattr(mod, "__version__", "?")
      print(f"import {name}: {version} from {Path(mod.__file__).parent}")
    except Exception as e:  # any import failure is a finding, not a crash
      failures.append(f"import {name}: {type(e).__name__}: {e}")

  try:
    import warp as wp

    wp.init()
    n = wp.get_cuda_device_count()
    gpus = [wp.get_device(f"cuda:{i}").name for i in range(n)]
    print(f"warp {wp.config.version}: {n} CUDA device(s) {gpus}" if n else "no CUDA device")
    if not n and args.require_cuda:
      failures.append("no CUDA device, and --require-cuda was given")
    if n and not args.no_gpu_step:
      print(gpu_step())
  except Exception as e:
    failures.append(f"warp / mujoco_warp on the GPU: {type(e).__name__}: {e}")

  if failures:
    print(f"\nFAILED ({len(failures)}):", *failures, sep="\n  ", file=sys.stderr)
    return 1
  print("\nok: requirements met, modules import, warp initialised")
  return 0


if __name__ == "__main__":
  sys.exit(main())
