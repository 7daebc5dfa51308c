#!/usr/bin/env bash
# Builds .wheelhouse/ (the wheels an offline GPU host lacks, in parts that fit its transfers) with
# the project's venv, whose pip and packaging the script uses. Arguments go to wheelhouse.py.
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
py=${PYTHON:-$repo/.venv/bin/python}
[[ -x $py ]] || { echo "wheelhouse.sh: no python at $py (make the venv, or set PYTHON)" >&2; exit 1; }
exec "$py" "$repo/scripts/gpu/wheelhouse.py" "$@"
