"""Build the wheelhouse that brings FastStair's missing runtime packages to an offline GPU host.

An offline host (an air-gapped cluster node, a locked-down lab machine) has its own Python
packages (PyTorch & co, `--host-packages FILE`: its `pip list --format=freeze`) but no mjlab
and no package index, and what one transfer to it may carry is capped. So: resolve FastStair's
dependencies for the host's Python (cp312, manylinux x86_64) against what the host holds,
download the wheels it lacks, and pack them as one tar cut into parts of `--part-mib` each,
every part fitting in one transfer (`--transfer-mib`) beside the working tree that travels with
it. scripts/gpu/install_wheels.sh joins, checks and installs them on the host.

  bash scripts/gpu/wheelhouse.sh --host-packages FILE [--part-mib N] [--transfer-mib M]
                                [--out .wheelhouse] [--ship NAME] [--no-download | --check]
"""

import argparse
import datetime
import glob
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tarfile
import zipfile
from email.parser import HeaderParser
from pathlib import Path

import tomllib
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[2]
MIB = 1 << 20
TRANSFER_MIB, MARGIN = 64.0, 2 * MIB
TAR = "wheels.tar"
QUIET = dict(capture_output=True, text=True)
# The example host's python3 is 3.12.3, Ubuntu 24.04's (glibc 2.39); allowing up to
# manylinux_2_35 keeps a margin, and pip there refuses outright a wheel whose tag it cannot run.
PLATFORMS = [f"manylinux_2_{n}_x86_64" for n in range(35, 16, -1)]
PLATFORMS += ["manylinux2014_x86_64", "manylinux2010_x86_64", "manylinux1_x86_64"]
TARGET = ["--only-binary=:all:", "--python-version", "3.12", "--implementation", "cp"]
TARGET += ["--abi", "cp312", *(a for p in PLATFORMS for a in ("--platform", p))]
MARKERS = dict(
  python_version="3.12", python_full_version="3.12.3", implementation_name="cpython",
  implementation_version="3.12.3", platform_python_implementation="CPython", os_name="posix",
  sys_platform="linux", platform_system="Linux", platform_machine="x86_64",
)  # fmt: skip


def sha256(path: Path) -> str:
  with open(path, "rb") as f:
    return hashlib.file_digest(f, "sha256").hexdigest()


def host_packages(path: Path) -> dict[str, str | None]:
  """{normalised name: version or None} from a host package list (`pip list --format=freeze`
  or one name a line; ``#`` starts a comment)."""
  out = {}
  for line in path.read_text().splitlines():
    if line := line.split("#", 1)[0].strip():
      name, _, version = line.partition("==")
      out[canonicalize_name(name)] = version.strip() or None
  return out


def pip(args: list[str], **kw) -> subprocess.CompletedProcess:
  # This machine's pip config adds local wheel folders and a torch cap that say nothing of the
  # host: ask the index alone.
  env = {k: v for k, v in os.environ.items() if k not in ("PIP_FIND_LINKS", "PIP_CONSTRAINT")}
  env["PIP_CONFIG_FILE"] = os.devnull
  return subprocess.run([sys.executable, "-m", "pip", *args], env=env, **kw)


def python312() -> str:
  """A Python 3.12 to resolve under, so that pip evaluates markers as the host would."""
  pyenv = sorted(glob.glob(os.path.expanduser("~/.pyenv/versions/3.12*/bin/python3.12")))
  for cand in ["python3.12", *pyenv]:
    try:
      r = subprocess.run([cand, "-c", "import sys; print(sys.version_info[:2])"], **QUIET)
      if r.returncode == 0 and r.stdout.strip() == "(3, 12)":
        return cand
    except OSError:
      pass
  print("warning: no Python 3.12 here; pip evaluates markers for this one", file=sys.stderr)
  return sys.executable


def resolve(roots: list[str], host: dict[str, str | None], work: Path) -> tuple[dict, str]:
  """pip's report for installing `roots` into an empty cp312 venv holding metadata-only
  stand-ins for the host packages of known version: pip keeps those as installed and reads
  none of their own dependencies (torch's pin CUDA wheels that the index may not have)."""
  shutil.rmtree(work, ignore_errors=True)
  subprocess.run([python312(), "-m", "venv", "--without-pip", work / "venv"], check=True)
  vpy = str(work / "venv/bin/python")
  purelib = "import sysconfig; print(sysconfig.get_path('purelib'))"
  site = Path(subprocess.run([vpy, "-c", purelib], check=True, **QUIET).stdout.strip())
  pins = {n: v for n, v in host.items() if v}
  for name, version in pins.items():
    (info := site / f"{name.replace('-', '_')}-{version}.dist-info").mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n")
  (work / "constraints.txt").write_text("".join(f"{n}=={v}\n" for n, v in pins.items()))
  # Pinned, pip backtracks to releases that accept the host's versions; only where none do
  # does it replace a host package, which select() reports as a conflict.
  for mode, extra in (("pinned", ["-c", str(work / "constraints.txt")]), ("unpinned", [])):
    report = work / f"report-{mode}.json"
    args = ["--python", vpy, "install", "--dry-run", "-q", "--report", str(report), *TARGET]
    if (r := pip([*args, *extra, *roots], **QUIET)).returncode == 0:
      return json.loads(report.read_text()), mode
    if mode == "pinned":
      print(f"!!! no resolution keeps the host's versions:\n{r.stderr}", file=sys.stderr)
  raise SystemExit(f"pip could not resolve {roots} for the host:\n{r.stderr}")


def _applies(req: Requirement, extras) -> bool:
  return not req.marker or any(req.marker.evaluate({**MARKERS, "extra": e}) for e in extras)


def select(report: dict, roots: list[str], host: dict[str, str | None]):
  """(ship, assumed, conflicts): the resolved packages reachable from `roots` other than through
  a host package; the requirements laid on host packages; the host packages whose known
  version pip had to replace, with the requirements on them."""
  items = {canonicalize_name(i["metadata"]["name"]): i for i in report["install"]}
  ship, assumed, seen = {}, {}, set()
  todo = [(r, "faststair") for r in map(Requirement, roots) if _applies(r, [""])]
  while todo:
    req, parent = todo.pop()
    name, extras = canonicalize_name(req.name), tuple(sorted(req.extras))
    on_host = name in host
    if on_host:
      assumed.setdefault(name, set()).add(f"{str(req).split(';')[0].strip()} <- {parent}")
    if name not in items:
      if on_host:
        continue  # pip kept the host's stand-in
      raise SystemExit(f"{req} (needed by {parent}) is not in pip's resolution: marker mismatch?")
    item, version = items[name], items[name]["metadata"]["version"]
    on_host &= host.get(name) in (None, version)
    if not on_host:
      ship[name] = item
    if (name, extras) not in seen:
      seen.add((name, extras))
      for dep in map(Requirement, item["metadata"].get("requires_dist", [])):
        # The host's copy has its own base dependencies; only what an extra adds may lack.
        if _applies(dep, extras or [""]) and not (on_host and _applies(dep, [""])):
          todo.append((dep, f"{name} {version}"))
  conflicts = {}
  for n in sorted(n for n in ship if host.get(n)):
    conflicts[n] = f"host has {host[n]}, shipping {ship[n]['metadata']['version']}"
    conflicts[n] += f" for {sorted(assumed.pop(n))}"
  return ship, {n: sorted(s) for n, s in sorted(assumed.items())}, conflicts


def download(ship: dict, wheels: Path) -> list[Path]:
  """The wheels of `ship` in `wheels`, fetching those absent or whose sha256 differs."""
  files, need = [], []
  for name, item in sorted(ship.items()):
    info = item["download_info"].get("archive_info", {})
    want = info.get("hashes", {}).get("sha256") or info.get("hash", "=").split("=", 1)[1]
    files.append((wheels / item["download_info"]["url"].rsplit("/", 1)[1], want))
    if not (files[-1][0].exists() and sha256(files[-1][0]) == want):
      need.append(f"{name}=={item['metadata']['version']} --hash=sha256:{want}\n")
  print(f"{len(files) - len(need)} wheels already here, {len(need)} to download")
  if need:
    wheels.mkdir(parents=True, exist_ok=True)
    (reqs := wheels.parent / "download.txt").write_text("".join(need))
    pip(["download", "-q", "--no-deps", *TARGET, "-d", str(wheels), "-r", str(reqs)], check=True)
  for path, want in files:
    if not path.exists() or sha256(path) != want:
      raise SystemExit(f"{path.name}: missing, or its sha256 is not the index's {want}")
  return [p for p, _ in files]


def wheel_meta(path: Path) -> tuple[str, str]:
  with zipfile.ZipFile(path) as z:
    meta = [n for n in z.namelist() if n.count("/") == 1 and n.endswith(".dist-info/METADATA")]
    if len(meta) != 1:
      raise SystemExit(f"{path.name}: expected one *.dist-info/METADATA, found {meta}")
    head = HeaderParser().parsestr(z.read(meta[0]).decode())
  return canonicalize_name(head["Name"]), head["Version"]


class _Parts:
  """A write-only stream cut into files of at most `size` bytes, hashed whole and by part."""

  def __init__(self, folder: Path, size: int):
    self.folder, self.size, self.f = folder, size, None
    self.parts, self.whole = [], hashlib.sha256()

  def write(self, b) -> int:
    view = memoryview(b)
    while view:
      if self.f is None or self.f.tell() == self.size:
        self.close()
        self.parts.append((self.folder / f"part-{len(self.parts):02d}", hashlib.sha256()))
        self.f = open(self.parts[-1][0], "wb")
      room = self.size - self.f.tell()
      chunk, view = view[:room], view[room:]
      self.f.write(chunk)
      self.parts[-1][1].update(chunk)
      self.whole.update(chunk)
    return len(b)

  def close(self):
    if self.f is not None:
      self.f.close()


def pack(wheels: list[Path], out: Path, part_size: int, info: dict | None = None) -> dict:
  """Write `out`/parts/part-NN (one deterministic tar of `wheels`), SHA256SUMS, manifest.json."""
  if part_size < 1:
    raise SystemExit(f"part size {part_size} B: give a part size of at least 1 B")
  recs = []
  for p in sorted(wheels, key=lambda p: -p.stat().st_size):
    name, version = wheel_meta(p)
    recs.append(dict(name=name, version=version, file=p.name, size=p.stat().st_size))
    recs[-1]["sha256"] = sha256(p)
  names = [r["name"] for r in recs]
  if dups := sorted({n for n in names if names.count(n) > 1}):
    raise SystemExit(f"more than one wheel of {dups} in the wheelhouse: keep one version of each")
  shutil.rmtree(parts_dir := out / "parts", ignore_errors=True)
  parts_dir.mkdir(parents=True)
  stream = _Parts(parts_dir, part_size)
  # Zeroed times and owners: the same wheels give the same tar, hence the same install stamp.
  with tarfile.open(fileobj=stream, mode="w|", format=tarfile.GNU_FORMAT) as tar:
    for path in sorted(wheels, key=lambda p: p.name):
      ti = tarfile.TarInfo(path.name)
      ti.size, ti.mode = path.stat().st_size, 0o644
      with open(path, "rb") as f:
        tar.addfile(ti, f)
  stream.close()
  parts = [dict(file=p.name, size=p.stat().st_size, sha256=h.hexdigest()) for p, h in stream.parts]
  tar_rec = dict(file=TAR, size=sum(p["size"] for p in parts), sha256=stream.whole.hexdigest())
  sums = "".join(f"{p['sha256']}  {p['file']}\n" for p in [*parts, tar_rec])
  (parts_dir / "SHA256SUMS").write_text(sums)
  now = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
  manifest = dict(date=now, wheels=recs, total_wheel_bytes=sum(r["size"] for r in recs))
  manifest |= dict(tar=tar_rec, part_size=part_size, parts=parts, **(info or {}))
  (out / "manifest.json").write_text(json.dumps(manifest, indent=1) + "\n")
  return manifest


def verify_parts(parts_dir: Path, dest: Path | None = None) -> str:
  """The tar's sha256, after checking every part and their join against SHA256SUMS (the join
  is written to `dest` if given). Raises SystemExit naming each missing or corrupt part."""
  want = {n.strip(): h for h, n in (ln.split(None, 1) for ln in (parts_dir / "SHA256SUMS").open())}
  missing, bad, whole = [], [], hashlib.sha256()
  with open(dest or os.devnull, "wb") as out:
    for n in sorted(n for n in want if n != TAR):
      if not (parts_dir / n).exists():
        missing.append(n)
        continue
      data = (parts_dir / n).read_bytes()
      if hashlib.sha256(data).hexdigest() != want[n]:
        bad.append(n)
      whole.update(data)
      out.write(data)
  if missing or bad:
    raise SystemExit(f"wheelhouse parts in {parts_dir}: missing {missing}, corrupt {bad}")
  if whole.hexdigest() != want[TAR]:
    raise SystemExit(f"the parts join into a tar of sha256 {whole.hexdigest()}, not {want[TAR]}")
  return want[TAR]


def tree_bytes(root: Path = ROOT) -> int:
  """What travels with each part: the working tree's tracked and untracked-unignored files
  (and the repository's shared/ folder of data, where a checkout has one)."""
  ls = ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"]
  listed = subprocess.run(ls, cwd=root, check=True, capture_output=True).stdout.decode()
  paths = {root / p for p in listed.split("\0") if p}
  if (root / "shared").is_dir():
    paths |= set((root / "shared").rglob("*"))
  return sum(p.lstat().st_size for p in paths if os.path.lexists(p) and not p.is_dir())


def part_size_for(part_mib: float | None, transfer_mib: float, tree: int) -> int:
  """Bytes per part: `part_mib`, or what a `transfer_mib` transfer leaves beside the `tree` and a
  2 MiB margin. A part that does not fit beside the tree in one transfer is a SystemExit
  naming the sizes."""
  room = int(transfer_mib * MIB) - tree - MARGIN
  if part_mib is None:
    part = room
  elif not part_mib > 0:
    raise SystemExit(f"wheelhouse: --part-mib {part_mib}: give a part size above 0 MiB")
  else:
    part = int(part_mib * MIB)
  if part > room or part < 1:
    raise SystemExit(
      f"wheelhouse: a part of {part / MIB:.2f} MiB does not fit in a {transfer_mib:g} MiB "
      f"transfer beside the working tree ({tree / MIB:.2f} MiB) and the 2 MiB margin: give "
      f"--part-mib of at most {max(room, 0) / MIB:.2f}, or a larger --transfer-mib"
    )
  return part


def main(argv: list[str] | None = None) -> None:
  ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
  ap.add_argument(
    "--host-packages", type=Path, help="required: the host's `pip list --format=freeze`"
  )
  ap.add_argument("--part-mib", type=float, help="default: what a transfer leaves beside the tree")
  ap.add_argument(
    "--transfer-mib", type=float, default=TRANSFER_MIB, help="one transfer's cap (%(default)s)"
  )
  ap.add_argument("--out", type=Path, default=ROOT / ".wheelhouse")
  ap.add_argument("--no-download", action="store_true", help="pack the wheels in OUT/wheels")
  ap.add_argument("--check", action="store_true", help="verify OUT's checksums, download nothing")
  # For a host package that check_install finds too old there.
  ap.add_argument("--ship", action="append", default=[], help="ship it though the host has it")
  args = ap.parse_args(argv)
  out = args.out.resolve()
  wheels_dir = out / "wheels"
  if args.check:
    manifest = json.loads((out / "manifest.json").read_text())
    here = [w for w in manifest["wheels"] if (wheels_dir / w["file"]).exists()]
    if bad := [w["file"] for w in here if sha256(wheels_dir / w["file"]) != w["sha256"]]:
      raise SystemExit(f"wheels that differ from {out / 'manifest.json'}: {bad}")
    tar_sha = verify_parts(out / "parts")
    print(f"ok: {len(here)} wheels, {len(manifest['parts'])} parts, tar sha256 {tar_sha}")
    return
  if args.host_packages is None:
    raise SystemExit(
      "wheelhouse: give --host-packages FILE, the host's `python3 -m pip list --format=freeze` "
      "(an example: scripts/gpu/example_host_packages_py312_torch2.11.txt)"
    )
  if not args.host_packages.is_file():
    raise SystemExit(f"wheelhouse: --host-packages {args.host_packages}: no such file")
  host = host_packages(args.host_packages)
  tree = tree_bytes()
  part_size = part_size_for(args.part_mib, args.transfer_mib, tree)
  print(f"working tree that travels with each part: {tree} B ({tree / MIB:.2f} MiB)")
  info: dict = {"tree_bytes": tree, "host_packages": str(args.host_packages)}
  if args.no_download:
    wheels = sorted(wheels_dir.glob("*.whl"))
  else:
    roots = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    for name in map(canonicalize_name, args.ship):
      if host.pop(name, False) is False:
        raise SystemExit(f"--ship {name}: not a host package, so it ships anyway if needed")
    report, mode = resolve(roots, host, out / "resolve")
    ship, assumed, conflicts = select(report, roots, host)
    for name, why in conflicts.items():
      print(f"!!! VERSION CONFLICT with the host's packages: {name}: {why}", file=sys.stderr)
    wheels = download(ship, wheels_dir)
    pins = {n: v for n, v in host.items() if v}
    resolver = dict(roots=roots, mode=mode, ship=args.ship, host_pins=pins, target=TARGET)
    resolver["pip"] = report["pip_version"]
    info |= dict(assumed_present=assumed, conflicts=conflicts, resolver=resolver)
  if not wheels:
    raise SystemExit(f"no wheels in {wheels_dir}")
  m = pack(wheels, out, part_size, info)
  total, n_parts = m["total_wheel_bytes"] / MIB, len(m["parts"])
  print(f"\n{len(m['wheels'])} wheels, {total:.1f} MiB, tar {m['tar']['size']} B, in {n_parts}")
  print(f"parts of at most {part_size / MIB:.2f} MiB ({part_size} B). Largest first:")
  for w in m["wheels"]:
    print(f"  {w['size'] / MIB:8.2f} MiB  {w['name']}=={w['version']}")
  rel = out.relative_to(ROOT) if out.is_relative_to(ROOT) else out
  print(f"To the host: one transfer per part, {rel}/parts/part-NN with {rel}/parts/SHA256SUMS,")
  print("all into one folder there (e.g. /tmp/fs_parts); then, on the host:")
  print("  bash scripts/gpu/install_wheels.sh /tmp/fs_parts")


if __name__ == "__main__":
  main()
