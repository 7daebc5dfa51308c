"""The import graph points down the layers and has no cycle (docs/architecture.md: "Layers",
and rule 1 of its "House style").

utils -> terrain -> planner -> perception -> robots -> tasks -> engines -> rl -> eval, sim2sim
-> bench, viz -> cli. Benchmarks and figures measure and show the layers below them, evaluation and
sim-to-sim included; eval and sim2sim do not import each other. Every import counts: module
level, inside functions and under ``TYPE_CHECKING``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import faststair

ROOT = Path(faststair.__file__).parent
LAYERS = {
  "utils": 0,
  "terrain": 1,
  "planner": 2,
  "perception": 3,
  "robots": 4,
  "tasks": 5,
  "engines": 6,
  "rl": 7,
  "eval": 8,
  "sim2sim": 8,
  "bench": 9,
  "viz": 9,
  "cli": 10,
}


def _module(path: Path, root: Path = ROOT) -> str:
  parts = path.relative_to(root).with_suffix("").parts
  return ".".join(("faststair", *parts)).removesuffix(".__init__")


def import_graph(root: Path = ROOT) -> dict[str, set[tuple[str, int]]]:
  """FastStair module -> {(imported FastStair module, line)}, every import statement."""
  graph: dict[str, set[tuple[str, int]]] = {}
  for path in sorted(root.rglob("*.py")):
    mod = _module(path, root)
    edges = graph.setdefault(mod, set())
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
      if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
        names = [node.module]
        # `from faststair.x import y` may name a submodule y.
        names += [f"{node.module}.{a.name}" for a in node.names]
      elif isinstance(node, ast.Import):
        names = [a.name for a in node.names]
      else:
        continue
      for name in names:
        if name.startswith("faststair.") and _exists(root, name):
          edges.add((name, node.lineno))
  return graph


def _exists(root: Path, name: str) -> bool:
  path = root.joinpath(*name.split(".")[1:])
  return path.with_suffix(".py").is_file() or (path / "__init__.py").is_file()


def _layer(mod: str) -> str | None:
  parts = mod.split(".")
  return parts[1] if len(parts) > 1 else None


def upward_edges(graph) -> list[str]:
  out = []
  for src, edges in graph.items():
    a = _layer(src)
    for dst, line in edges:
      b = _layer(dst)
      if a is None or b is None or a == b:
        continue
      if LAYERS[b] >= LAYERS[a]:
        out.append(f"{src}:{line} imports {dst} ({a} -> {b})")
  return sorted(out)


def cycles(graph) -> list[list[str]]:
  """Every strongly connected component of more than one module (Tarjan)."""
  index: dict[str, int] = {}
  low: dict[str, int] = {}
  stack: list[str] = []
  on: set[str] = set()
  found: list[list[str]] = []

  def visit(v: str) -> None:
    index[v] = low[v] = len(index)
    stack.append(v)
    on.add(v)
    for w, _ in graph.get(v, ()):
      if w == v or w not in graph:
        continue
      if w not in index:
        visit(w)
        low[v] = min(low[v], low[w])
      elif w in on:
        low[v] = min(low[v], index[w])
    if low[v] == index[v]:
      comp = []
      while True:
        w = stack.pop()
        on.discard(w)
        comp.append(w)
        if w == v:
          break
      if len(comp) > 1:
        found.append(sorted(comp))

  for v in sorted(graph):
    if v not in index:
      visit(v)
  return found


def _package_edges(graph) -> dict[str, set[tuple[str, int]]]:
  """Imports of a package's ``__init__`` re-exports are not cycles of its modules: drop
  package -> own-submodule edges."""
  return {
    src: {(dst, ln) for dst, ln in edges if not dst.startswith(src + ".")}
    for src, edges in graph.items()
  }


def test_every_layer_is_known():
  packages = {_layer(m) for m in import_graph()} - {None}
  assert packages <= set(LAYERS), packages - set(LAYERS)


def test_no_module_imports_a_higher_layer():
  assert upward_edges(import_graph()) == []


def test_no_import_cycle():
  assert cycles(_package_edges(import_graph())) == []


def test_the_checks_see_an_upward_edge_and_a_cycle(tmp_path):
  """The analysis itself: a planted upward import and a planted cycle are reported."""
  pkg = tmp_path / "faststair"
  for sub in ("planner", "rl"):
    (pkg / sub).mkdir(parents=True)
    (pkg / sub / "__init__.py").write_text("")
  (pkg / "__init__.py").write_text("")
  (pkg / "planner" / "a.py").write_text("def f():\n  from faststair.rl.b import g\n")
  (pkg / "rl" / "b.py").write_text("from faststair.rl import c\n")
  (pkg / "rl" / "c.py").write_text("import faststair.rl.b\n")
  graph = import_graph(pkg)
  assert upward_edges(graph) == ["faststair.planner.a:2 imports faststair.rl.b (planner -> rl)"]
  assert cycles(_package_edges(graph)) == [["faststair.rl.b", "faststair.rl.c"]]
