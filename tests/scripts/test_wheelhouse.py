"""scripts/gpu/wheelhouse.py, install_wheels.sh and check_install.py on tiny fake wheels: no
network, no GPU."""

import importlib.util
import json
import random
import shutil
import subprocess
import tarfile
import zipfile
from pathlib import Path

import pytest

GPU = Path(__file__).resolve().parents[2] / "scripts" / "gpu"


def _load(name: str):
  spec = importlib.util.spec_from_file_location(f"gpu_{name}", GPU / f"{name}.py")
  module = importlib.util.module_from_spec(spec)
  spec.loader.exec_module(module)
  return module


wh = _load("wheelhouse")
ci = _load("check_install")


def fake_wheel(folder: Path, name: str, version: str, size: int, requires=()) -> Path:
  """A valid wheel-shaped zip: METADATA plus `size` incompressible bytes, stored."""
  folder.mkdir(parents=True, exist_ok=True)
  path = folder / f"{name}-{version}-py3-none-any.whl"
  meta = f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n"
  meta += "".join(f"Requires-Dist: {r}\n" for r in requires)
  with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as z:
    z.writestr(f"{name}-{version}.dist-info/METADATA", meta)
    z.writestr(f"{name}/blob.bin", random.Random(name).randbytes(size))
  return path


@pytest.fixture
def wheels(tmp_path) -> list[Path]:
  folder = tmp_path / "wh" / "wheels"
  sizes = {"alpha": 30_000, "beta": 9_000, "gamma": 100}
  return [fake_wheel(folder, n, "1.0", s) for n, s in sizes.items()]


def test_pack_cuts_parts_that_join_into_the_tar(tmp_path, wheels):
  part = 16 * 1024
  m = wh.pack(wheels, tmp_path / "wh", part)
  parts = sorted((tmp_path / "wh" / "parts").glob("part-*"))
  assert len(parts) == len(m["parts"]) >= 3
  assert all(p.stat().st_size == part for p in parts[:-1]) and 0 < parts[-1].stat().st_size <= part
  whole = wh.pack(wheels, tmp_path / "one", 1 << 30)
  assert whole["tar"]["sha256"] == m["tar"]["sha256"]  # deterministic, whatever the cut
  joined = tmp_path / "joined.tar"
  assert wh.verify_parts(tmp_path / "wh" / "parts", joined) == m["tar"]["sha256"]
  assert joined.read_bytes() == (tmp_path / "one" / "parts" / "part-00").read_bytes()
  with tarfile.open(joined) as tar:
    assert {t.name: tar.extractfile(t).read() for t in tar} == {
      w.name: w.read_bytes() for w in wheels
    }
  manifest = json.loads((tmp_path / "wh" / "manifest.json").read_text())
  assert [w["name"] for w in manifest["wheels"]] == ["alpha", "beta", "gamma"]  # largest first
  assert manifest["total_wheel_bytes"] == sum(w.stat().st_size for w in wheels)


def test_a_missing_or_corrupt_part_is_named(tmp_path, wheels):
  wh.pack(wheels, tmp_path / "wh", 16 * 1024)
  parts = tmp_path / "wh" / "parts"
  data = bytearray((parts / "part-01").read_bytes())
  data[100] ^= 0xFF
  (parts / "part-01").write_bytes(data)
  (parts / "part-02").unlink()
  with pytest.raises(SystemExit, match=r"missing \['part-02'\], corrupt \['part-01'\]"):
    wh.verify_parts(parts)


@pytest.mark.skipif(not shutil.which("sha256sum"), reason="needs coreutils' sha256sum")
def test_install_script_joins_and_checks_the_parts(tmp_path, wheels):
  m = wh.pack(wheels, tmp_path / "wh", 16 * 1024)
  parts, work = tmp_path / "wh" / "parts", tmp_path / "work"

  def run():
    cmd = ["bash", str(GPU / "install_wheels.sh"), str(parts), "--verify-only"]
    env = {"PATH": "/usr/bin:/bin", "WORK": str(work)}
    return subprocess.run(cmd, env=env, capture_output=True, text=True)

  r = run()
  assert r.returncode == 0, r.stderr
  tar = (work / "wheels.tar").read_bytes()
  assert len(tar) == m["tar"]["size"] and "join" in r.stdout and "verify" in r.stdout
  data = bytearray((parts / "part-01").read_bytes())
  data[-1] ^= 1
  (parts / "part-01").write_bytes(data)
  (parts / "part-00").unlink()
  r = run()
  assert r.returncode == 1
  assert "missing in" in r.stderr and "part-00" in r.stderr
  assert "corrupt" in r.stderr and "part-01" in r.stderr


def _host_list(tmp_path) -> Path:
  path = tmp_path / "host_packages.txt"
  path.write_text("# a tiny host\ntorch==2.11.0\nnumpy==2.5.2\nfsspec\n")
  return path


def test_cli_packs_without_download_and_checks(tmp_path, wheels, capsys):
  out = tmp_path / "wh"
  host = _host_list(tmp_path)
  wh.main(["--no-download", "--out", str(out), "--host-packages", str(host), "--part-mib", "0.01"])
  assert "3 wheels" in capsys.readouterr().out
  assert all(p.stat().st_size <= 0.01 * wh.MIB for p in (out / "parts").glob("part-*"))
  wh.main(["--check", "--out", str(out)])
  wheels[1].write_bytes(b"not the same wheel")
  with pytest.raises(SystemExit, match="beta-1.0"):
    wh.main(["--check", "--out", str(out)])


WHEELHOUSE_SH = GPU / "wheelhouse.sh"


def _sh(*args: str) -> subprocess.CompletedProcess:
  import sys

  env = {"PATH": "/usr/bin:/bin", "PYTHON": sys.executable}
  return subprocess.run(
    ["bash", str(WHEELHOUSE_SH), *args], env=env, capture_output=True, text=True
  )


def test_wheelhouse_sh_takes_the_host_list_and_part_size(tmp_path, wheels):
  out, host = tmp_path / "wh", _host_list(tmp_path)
  r = _sh("--host-packages", str(host), "--part-mib", "0.02", "--no-download", "--out", str(out))
  assert r.returncode == 0, r.stderr
  parts = sorted((out / "parts").glob("part-*"))
  size = int(0.02 * wh.MIB)
  assert len(parts) >= 2 and all(p.stat().st_size == size for p in parts[:-1])
  assert 0 < parts[-1].stat().st_size <= size
  assert json.loads((out / "manifest.json").read_text())["host_packages"] == str(host)
  assert wh.host_packages(host) == {"torch": "2.11.0", "numpy": "2.5.2", "fsspec": None}


def test_wheelhouse_sh_refuses_a_missing_list_or_a_part_that_cannot_travel(tmp_path, wheels):
  out = str(tmp_path / "wh")
  r = _sh("--no-download", "--out", out)
  assert r.returncode == 1 and "give --host-packages FILE" in r.stderr
  r = _sh("--host-packages", str(tmp_path / "nope.txt"), "--no-download", "--out", out)
  assert (
    r.returncode == 1 and "--host-packages" in r.stderr and "nope.txt: no such file" in r.stderr
  )
  host = str(_host_list(tmp_path))
  # A part as large as the transfer leaves no room for the working tree that travels with it.
  r = _sh("--host-packages", host, "--part-mib", "64", "--no-download", "--out", out)
  assert (
    r.returncode == 1 and "does not fit in a 64 MiB transfer beside the working tree" in r.stderr
  )
  r = _sh("--host-packages", host, "--transfer-mib", "1", "--no-download", "--out", out)
  assert r.returncode == 1 and "give --part-mib of at most 0.00" in r.stderr
  r = _sh("--host-packages", host, "--part-mib", "0", "--no-download", "--out", out)
  assert r.returncode == 1 and "--part-mib 0.0: give a part size above 0 MiB" in r.stderr
  assert not (tmp_path / "wh" / "parts").exists()  # refused before anything was written


def test_a_part_must_fit_beside_the_tree_in_one_transfer():
  tree = 4 * wh.MIB  # room in a 10 MiB transfer: 10 - 4 - 2 (the margin) = 4 MiB
  assert wh.part_size_for(3, 10, tree) == 3 * wh.MIB
  assert wh.part_size_for(None, 10, tree) == 4 * wh.MIB
  with pytest.raises(SystemExit, match=r"part of 5.00 MiB does not fit .* tree \(4.00 MiB\)"):
    wh.part_size_for(5, 10, tree)
  with pytest.raises(SystemExit, match="at most 0.00"):
    wh.part_size_for(None, 5, tree)  # the tree alone fills the transfer


def test_the_host_list_decides_what_ships(tmp_path, monkeypatch):
  seen = {}

  def resolve(roots, host, work):
    seen["host"] = dict(host)
    raise SystemExit("stop after the resolution's inputs")

  monkeypatch.setattr(wh, "resolve", resolve)
  host = _host_list(tmp_path)
  args = ["--host-packages", str(host), "--out", str(tmp_path / "wh"), "--part-mib", "1"]
  with pytest.raises(SystemExit, match="stop after"):
    wh.main(args)
  assert seen["host"] == {"torch": "2.11.0", "numpy": "2.5.2", "fsspec": None}
  with pytest.raises(SystemExit, match="stop after"):
    wh.main([*args, "--ship", "numpy"])  # shipped though the host has it: not a host package
  assert seen["host"] == {"torch": "2.11.0", "fsspec": None}
  with pytest.raises(SystemExit, match="--ship scipy: not a host package"):
    wh.main([*args, "--ship", "scipy"])


def test_two_versions_of_a_package_are_refused(tmp_path, wheels):
  fake_wheel(wheels[0].parent, "alpha", "2.0", 10)
  with pytest.raises(SystemExit, match="alpha"):
    wh.pack(sorted(wheels[0].parent.glob("*.whl")), tmp_path / "wh", 1 << 20)


def _item(name, version, *requires):
  return {"metadata": {"name": name, "version": version, "requires_dist": list(requires)}}


def test_select_ships_what_the_host_lacks_and_flags_conflicts():
  host = {"numpy": "2.5.2", "torch": "2.11.0", "etils": None, "fsspec": None, "zipp": None}
  report = {
    "install": [
      _item("a", "1.0", "b", "etils[epath]", "torch>=2.7", "c; python_version < '3.12'"),
      _item("b", "2.0", "numpy>=2.6", "d; extra == 'dev'"),
      _item("etils", "1.15", "zipp", "fsspec; extra == 'epath'"),
      _item("numpy", "2.6.0"),  # pip had to replace the host's 2.5.2
    ]
  }
  ship, assumed, conflicts = wh.select(report, ["a>=1"], host)
  assert sorted(ship) == ["a", "b", "numpy"]
  assert sorted(assumed) == ["etils", "fsspec", "torch"]  # zipp is etils's own business
  assert "2.5.2" in conflicts["numpy"] and "numpy>=2.6 <- b 2.0" in conflicts["numpy"]
  with pytest.raises(SystemExit, match="marker mismatch"):
    wh.select(report, ["a", "e"], host)


def test_requirement_checker_flags_what_is_not_met(tmp_path):
  info = tmp_path / "site" / "demo-1.0.dist-info"
  info.mkdir(parents=True)
  requires = [
    "packaging>=1",
    "packaging>=9999",
    "no-such-dist-for-faststair",
    "docs-only; extra == 'docs'",
    "windows-only; sys_platform == 'win32'",
  ]
  (info / "METADATA").write_text(
    "Metadata-Version: 2.1\nName: demo\nVersion: 1.0\n"
    + "".join(f"Requires-Dist: {r}\n" for r in requires)
  )
  reqs, names = ci.site_requirements(tmp_path / "site")
  assert names == ["demo"] and len(reqs) == len(requires)
  bad = ci.unsatisfied(reqs)
  assert len(bad) == 2
  assert "packaging>=9999" in bad[0] and "is installed" in bad[0] and "demo 1.0" in bad[0]
  assert "no-such-dist-for-faststair is not installed" in bad[1]
  fake = {"torch": "2.11.0+cu130"}.get
  assert ci.unsatisfied([("torch==2.11.0", "x"), ("torch>=2.7", "y")], fake) == []
  assert ci.unsatisfied([("torch>=2.12", "tensordict")], fake) != []


def test_check_install_runs_here_without_cuda(tmp_path, capsys, monkeypatch):
  monkeypatch.setattr(ci, "MODULES", ("tyro", "faststair"))  # mjlab's import alone takes 10 s
  assert ci.main(["--site", str(tmp_path / "empty")]) == 0
  assert "no CUDA device" in capsys.readouterr().out
  assert ci.main(["--site", str(tmp_path / "empty"), "--require-cuda"]) == 1
