#!/usr/bin/env bash
# Set up a fresh machine: Debian EGL/GL libraries for offscreen rendering, a .venv with the
# package and its dev tools. Idempotent: re-running only installs what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! ldconfig -p 2>/dev/null | grep -q "libEGL.so.1"; then
  if command -v apt-get >/dev/null; then
    SUDO=""; [ "$(id -u)" = 0 ] || SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq libegl1 libgl1 libegl-mesa0 libgl1-mesa-dri >/dev/null
  else
    echo "warning: libEGL not found; install your distribution's libegl1 and libgl1 (Mesa) for rendering" >&2
  fi
fi

VENV="${NOPE_VENV:-.venv}"
[ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
"$VENV/bin/python" -m pip install -q --upgrade pip
# torch pinned first (pyproject allows >=2.4,<2.14): on CPU-only machines of this project a
# CPU build of 2.13.0 is on disk; elsewhere pip fetches the default (CUDA) build of 2.13.0.
"$VENV/bin/python" -m pip install -q "${NOPE_TORCH_SPEC:-torch==2.13.0}"
"$VENV/bin/python" -m pip install -q -e ".[dev]"
echo "environment ready: $VENV"
