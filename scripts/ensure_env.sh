#!/usr/bin/env bash
# Creates .venv with everything bilateral-rehab needs, if missing or out of date, and the headless
# rendering library. Sourced by ./run.sh and ./test.sh; safe to run again (it does nothing then).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
PY="${PYTHON:-python3.11}"
command -v "$PY" >/dev/null 2>&1 || PY=python3
STAMP=".venv/.installed-$(sha256sum pyproject.toml | cut -c1-16)"

# Headless MuJoCo rendering uses OSMesa (MUJOCO_GL=osmesa): Debian's libosmesa6.
if ! ldconfig -p 2>/dev/null | grep -q libOSMesa; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "installing libosmesa6 for headless rendering" >&2
    (apt-get install -y -q libosmesa6 >/dev/null 2>&1 || { apt-get update -q >/dev/null 2>&1 && apt-get install -y -q libosmesa6 >/dev/null; }) \
      || echo "warning: could not install libosmesa6; rgb_array rendering will be unavailable" >&2
  else
    echo "warning: libOSMesa not found and not root: install libosmesa6 for rgb_array rendering" >&2
  fi
fi

if [ ! -f "$STAMP" ]; then
  echo "setting up .venv (first run: a few minutes)" >&2
  [ -x .venv/bin/python ] || "$PY" -m venv .venv
  .venv/bin/python -m pip install -q --upgrade pip
  # The CPU build of torch that lies on this machine, before anything that depends on torch, so that
  # no dependency pulls a CUDA build.
  .venv/bin/python -m pip install -q "torch==2.13.0"
  .venv/bin/python -m pip install -q -e ".[rl,viz,ray,test]"
  .venv/bin/python scripts/compile_kernels.py >&2
  rm -f .venv/.installed-*
  touch "$STAMP"
fi
export MUJOCO_GL="${MUJOCO_GL:-osmesa}"
export PYOPENGL_PLATFORM="${PYOPENGL_PLATFORM:-osmesa}"
