#!/usr/bin/env bash
# Idempotent set-up of a fresh machine: Graphviz's `dot`, a virtual environment in .venv,
# the CPU build of torch, and bsn itself (editable) with its test extras.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v dot >/dev/null 2>&1; then
  echo "setup: installing Graphviz (dot)" >&2
  SUDO=""; [ "$(id -u)" -ne 0 ] && command -v sudo >/dev/null 2>&1 && SUDO="sudo"
  ($SUDO apt-get update -qq && $SUDO apt-get install -y -qq graphviz >/dev/null) \
    || echo "setup: could not install graphviz; PNG/SVG drawing will fail (DOT output still works)" >&2
fi

if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv" >&2
  python3 -m venv .venv
fi
PY=.venv/bin/python
# Torch first, pinned: here it is a CPU build on disk; an unpinned torch would pull CUDA wheels.
if ! $PY -c "import torch" >/dev/null 2>&1; then
  echo "setup: installing torch 2.13.0 (CPU)" >&2
  $PY -m pip install -q torch==2.13.0 2>&1 | grep -v "^WARNING: Location" || true
fi
if ! $PY -c "import bsn, bsn_cli, pytest, stable_baselines3, sb3_contrib, onnxruntime, imageio_ffmpeg" >/dev/null 2>&1; then
  echo "setup: installing bsn and its test extras" >&2
  $PY -m pip install -q -e '.[test]' 2>&1 | grep -v "^WARNING: Location" || true
fi
$PY -c "import bsn, bsn_cli, torch" || { echo "setup: installation failed" >&2; exit 1; }
