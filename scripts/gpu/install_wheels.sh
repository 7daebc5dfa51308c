#!/usr/bin/env bash
# Runs on the offline GPU host (no network), after one transfer per part has copied
# .wheelhouse/parts/part-NN and SHA256SUMS into PARTS_DIR: checks every part and their join
# against SHA256SUMS, installs the wheels into SITE (replacing it) and runs check_install.py.
# A SITE whose stamp names the same tar is left as it is, so later jobs may run this again.
#
#   bash scripts/gpu/install_wheels.sh [PARTS_DIR] [--verify-only] [--require-cuda] [--no-gpu-step]
#   env: SITE (/tmp/site), WORK (/tmp/fs_wheelhouse), PYTHON (python3)
# Afterwards: export PYTHONPATH=$SITE:src
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
repo=$(cd "$here/../.." && pwd)
parts=/tmp/fs_parts verify_only=0 check_args=()
for arg in "$@"; do
  case $arg in
    --verify-only) verify_only=1 ;;
    --require-cuda | --no-gpu-step) check_args+=("$arg") ;;
    -*) echo "install_wheels: unknown option $arg" >&2; exit 2 ;;
    *) parts=$arg ;;
  esac
done
site=${SITE:-/tmp/site} work=${WORK:-/tmp/fs_wheelhouse} py=${PYTHON:-python3}
die() { echo "install_wheels: $*" >&2; exit 1; }
t0=$(date +%s.%N)
phase() { # report the seconds since the last phase
  local t; t=$(date +%s.%N)
  awk -v a="$t0" -v b="$t" -v p="$1" 'BEGIN { printf "[install_wheels] %-8s %6.1f s\n", p, b - a }'
  t0=$t
}

sums=$parts/SHA256SUMS
[[ -f $sums ]] || die "no $sums: copy .wheelhouse/parts/SHA256SUMS there beside the parts"
tar_sha=$(awk '$2 == "wheels.tar" { print $1 }' "$sums")
[[ -n $tar_sha ]] || die "$sums names no wheels.tar"
if (( !verify_only )) && [[ -f $site/.wheelhouse-sha256 && $(<"$site/.wheelhouse-sha256") == "$tar_sha" ]]; then
  echo "[install_wheels] $site already holds wheels.tar $tar_sha: nothing to do"
  exit 0
fi

missing=() corrupt=()
while read -r want name; do
  [[ $name == wheels.tar ]] && continue
  if [[ ! -f $parts/$name ]]; then
    missing+=("$name")
  elif [[ $(sha256sum "$parts/$name" | cut -d' ' -f1) != "$want" ]]; then
    corrupt+=("$name")
  fi
done <"$sums"
(( ${#missing[@]} == 0 )) || echo "install_wheels: missing in $parts: ${missing[*]} (copy every part there)" >&2
(( ${#corrupt[@]} == 0 )) || echo "install_wheels: corrupt (sha256 differs from SHA256SUMS): ${corrupt[*]}; copy it again" >&2
(( ${#missing[@]} + ${#corrupt[@]} == 0 )) || exit 1
phase verify

mkdir -p "$work"
tar=$work/wheels.tar
awk '$2 != "wheels.tar" { print $2 }' "$sums" | sort | sed "s|^|$parts/|" | xargs cat >"$tar"
got=$(sha256sum "$tar" | cut -d' ' -f1)
[[ $got == "$tar_sha" ]] || die "the parts join into a tar of sha256 $got, not $tar_sha"
phase join
if (( verify_only )); then
  echo "[install_wheels] $tar is good ($tar_sha)"
  exit 0
fi

rm -rf "$work/wheels" "$site.new"
mkdir -p "$work/wheels"
tar -xf "$tar" -C "$work/wheels"
rm -f "$tar"
phase extract

# A fresh folder swapped in: no stale version of a package is left beside the new one. No
# pip config either: a constraint or index set there would not describe these wheels.
PIP_CONFIG_FILE=/dev/null "$py" -m pip install -q --no-index --no-deps --no-compile --no-cache-dir \
  --target "$site.new" "$work"/wheels/*.whl
rm -rf "$site" "$work/wheels"
mv "$site.new" "$site"
phase install

PYTHONPATH=$site:$repo/src${PYTHONPATH:+:$PYTHONPATH} "$py" "$here/check_install.py" \
  --site "$site" "${check_args[@]}"
echo "$tar_sha" >"$site/.wheelhouse-sha256"
phase check
echo "[install_wheels] installed into $site; export PYTHONPATH=$site:src"
