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
