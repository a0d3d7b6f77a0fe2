#!/usr/bin/env bash
# The main job's first run after `pip install .` (docs/performance.md): a fresh venv, a clone of
# this checkout installed into it, then `symnav train -q` timed RUNS times, numba's cache files
# deleted before each (so every run compiles the kernels, as the first one after an install does).
#
#   bash examples/first_run.sh [RUNS]      (default 4; needs python3 -m venv and network or a
#                                           pip cache for the dependencies)
set -euo pipefail
runs="${1:-4}"
source_dir="$(cd "$(dirname "$0")/.." && pwd)"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
git clone -q "$source_dir" "$work/src"
python3 -m venv "$work/venv"
"$work/venv/bin/pip" install -q "$work/src"
mkdir "$work/run"
cd "$work/run"
for _ in $(seq "$runs"); do
  find "$work/venv" \( -name '*.nbi' -o -name '*.nbc' \) -delete
  rm -rf runs
  /usr/bin/time -f "%e s" "$work/venv/bin/symnav" train -q 2>&1 | tail -1
done
