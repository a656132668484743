"""Test-wide set-up: non-interactive plotting, seeded random number generators and
reproducible property-based tests (hypothesis draws the same examples on every run; set
HYPOTHESIS_PROFILE=explore to draw new ones)."""

from __future__ import annotations

import os
import random

import numpy as np
import pytest
from hypothesis import settings

os.environ.setdefault("MPLBACKEND", "Agg")
settings.register_profile("ci", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture(autouse=True)
def _seed_rngs() -> None:
    """Seed Python's, NumPy's legacy and torch's global RNGs before every test."""
    random.seed(0)
    np.random.seed(0)  # noqa: NPY002 - legacy global RNG, for code that still uses it
    try:
        import torch
    except ImportError:
        return
    torch.manual_seed(0)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0)


def sigterm_while_annealing(command: list[str], timeout: float = 240.0):
    """Run ``command`` (an app with ``--verbose``), send it SIGTERM once its annealer reports
    progress, and return ``(returncode, stdout, stderr after that line)``."""
    import signal
    import subprocess
    import time

    from cell.paths import REPO_ROOT

    app = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           cwd=REPO_ROOT)
    try:
        deadline = time.monotonic() + timeout
        for line in app.stderr:
            if "sa:" in line and "iterations" in line:
                app.send_signal(signal.SIGTERM)
                break
            assert time.monotonic() < deadline, "the app never reached the grasp source"
        out, err = app.communicate(timeout=timeout)
    finally:
        app.kill()
    return app.returncode, out, err


@pytest.fixture
def sigterm_during_annealing():
    """:func:`sigterm_while_annealing` for tests."""
    return sigterm_while_annealing

