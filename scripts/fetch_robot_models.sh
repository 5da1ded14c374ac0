#!/usr/bin/env bash
# Unpack real robot models for `scripts/suggest_zoo.py` and the optional zoo test into
# third_party/ (git-ignored): the dm_control suite and mujoco_playground's robots (no meshes).
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p third_party/wheels
PY=${PY:-.venv/bin/python}
$PY -m pip download --no-deps -q -d third_party/wheels dm_control playground 2>&1 | grep -v "^WARNING: Location" || true
for wheel in third_party/wheels/*.whl; do
  dir=third_party/$(basename "$wheel" .whl)
  [ -d "$dir" ] || (mkdir -p "$dir" && cd "$dir" && unzip -q "../wheels/$(basename "$wheel")")
done
ls -d third_party/*/ 
