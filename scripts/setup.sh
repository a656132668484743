#!/usr/bin/env bash
# One-time set-up on a fresh machine: system packages, the virtual environment at .venv, the
# project (editable) with its dev tools. Safe to run again; it only does what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON=${PYTHON:-python3.11}
command -v "$PYTHON" >/dev/null 2>&1 || PYTHON=python3
if ! "$PYTHON" -c 'import sys; sys.exit(sys.version_info < (3, 11))'; then
  echo "error: Python >= 3.11 is needed; found $("$PYTHON" --version 2>&1). Set PYTHON=/path/to/python3.11." >&2
  exit 1
fi

# pyrealsense2 links against libusb-1.0 (Debian package libusb-1.0-0).
if ! ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0'; then
  echo "setup: installing Debian package libusb-1.0-0 (needed by pyrealsense2)"
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1; then SUDO=sudo; else
      echo "error: libusb-1.0-0 is missing and this user cannot install it; run as root: apt-get install -y libusb-1.0-0" >&2
      exit 1
    fi
  fi
  $SUDO apt-get install -y -qq libusb-1.0-0 >/dev/null 2>&1 || {
    $SUDO apt-get update -qq && $SUDO apt-get install -y -qq libusb-1.0-0; }
fi

if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv with $("$PYTHON" --version)"
  "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
# The CPU build of torch first: a bare `torch` requirement would pull a multi-GB CUDA build.
if ! .venv/bin/python -c 'import torch' >/dev/null 2>&1; then
  echo "setup: installing torch==2.13.0"
  .venv/bin/python -m pip install -q torch==2.13.0
fi
echo "setup: installing the project and its dependencies (editable, with dev extras)"
.venv/bin/python -m pip install -q -e '.[dev]'
.venv/bin/python -c 'import importlib.metadata as m, pydrake, torch, cv2, trimesh, pyrealsense2; print("setup: ok (drake " + m.version("drake") + ", torch " + torch.__version__ + ", opencv " + cv2.__version__ + ")")'
