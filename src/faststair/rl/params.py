"""A run's resolved configs, ``RUN_DIR/<stage>/params/{env,agent}.yaml`` (`train` dumps them with
mjlab's `dump_yaml` at every start and resume), read back as plain data."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import yaml

from faststair.utils.errors import InputFileNotFound


class _ResolvedLoader(yaml.SafeLoader):
  """mjlab's dumped configs tag tuples and callables as Python objects: read them as plain
  sequences, mappings and strings (never constructing the objects)."""


_ResolvedLoader.add_multi_constructor(
  "tag:yaml.org,2002:python/",
  lambda loader, _suffix, node: (
    loader.construct_sequence(node)
    if isinstance(node, yaml.SequenceNode)
    else loader.construct_mapping(node)
    if isinstance(node, yaml.MappingNode)
    else loader.construct_scalar(node)
  ),
)


def read_params(stage_dir: Path, which: Literal["env", "agent"]) -> dict[str, Any]:
  """``stage_dir/params/<which>.yaml`` as of the run's last start or resume."""
  path = Path(stage_dir) / "params" / f"{which}.yaml"
  if not path.is_file():
    raise InputFileNotFound(f"{stage_dir} has no params/{which}.yaml (a `train` run writes it)")
  return yaml.load(path.read_text(), Loader=_ResolvedLoader)  # noqa: S506 - a safe loader
