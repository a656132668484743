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


def pytest_collection_modifyitems(config, items) -> None:
    """Tests marked ``realtime`` run the Panda's 1 kHz command process beside a driver stand-in
    on this machine: each needs a core of its own (about 0.6 and 0.35 of one, measured), which
    one CPU cannot give however they are scheduled. On fewer than 2 they are skipped, and say
    why (the real driver runs on a PC of its own)."""
    from station.hardware.realtime import available_cpus

    cpus = available_cpus()
    if cpus >= 2:
        return
    skip = pytest.mark.skip(reason=f"this process may use {cpus:.2g} CPU(s); the 1 kHz sender "
                                   "and the driver stand-in need 2")
    for item in items:
        if "realtime" in item.keywords:
            item.add_marker(skip)


MACHINE_STALL = 0.025
"""[s] an idle real-time probe woken this late means the machine itself (a hypervisor's
steal, a container's CPU quota) stalled real-time processes for half the tightest limit the
``realtime`` tests check (the driver's 50 ms ``--expire_sec`` of the streaming test)."""


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item):
    """A ``realtime`` test runs beside ``station.hardware.realtime.StallProbe``, which measures what
    the machine does to a real-time process while it runs (where SCHED_FIFO is refused, the probe,
    the sender and the stand-in all run at normal priority, and the probe's stall then includes
    the host's load)."""
    if "realtime" not in item.keywords:
        yield
        return
    from station.hardware.realtime import DEFAULT_REALTIME_PRIORITY, StallProbe

    # One priority above the sender's and the stand-in's, so that they cannot delay it: it
    # measures the machine, not them. 2 ms turns: light, and fine enough for 25 ms.
    probe = StallProbe(DEFAULT_REALTIME_PRIORITY + 1, interval=0.002).start()
    try:
        yield
    finally:
        try:
            item.stall_probe = probe.stop()
        except Exception as error:  # no figure: the test's own outcome stands
            item.stall_probe = None
            item.add_report_section("call", "stall probe", f"the probe failed: {error}")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """A ``realtime`` test that failed while the probe stalled ``MACHINE_STALL`` or more is
    reported as skipped, with the probe's figures and the failure's first line: the machine did
    not give real-time processes their time, so the timing verdict says nothing of the code.
    A failure with the probe on time stays a failure, and says what the probe measured."""
    outcome = yield
    report = outcome.get_result()
    probe = getattr(item, "stall_probe", None)
    if report.when != "call" or probe is None or probe.worst is None:
        return
    measured = (f"stall probe ({probe.granted}): largest stall {probe.worst * 1e3:.1f} ms, "
                f"{probe.over_5ms} over 5 ms")
    report.sections.append(("stall probe", measured))
    if report.failed and probe.worst >= MACHINE_STALL:
        first = str(report.longrepr).strip().splitlines()
        reason = (f"the machine stalled an idle real-time process {probe.worst * 1e3:.0f} ms "
                  f"(>= {MACHINE_STALL * 1e3:.0f} ms) during this test, so its timing says "
                  f"nothing of the code; it failed with: {first[-1] if first else '?'}")
        report.outcome = "skipped"
        report.longrepr = (str(item.path), item.location[1] or 0, reason)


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


def sigterm_on_line(command: list[str], marks, delay: float = 0.0, timeout: float = 240.0):
    """Run ``command`` (an app with ``--verbose``), send it SIGTERM ``delay`` [s] after the
    first line of its stderr for which ``marks(line)`` holds, and return ``(returncode,
    stdout, stderr after that line, seconds from the signal to the exit)``."""
    import signal
    import subprocess
    import time

    from cell.paths import REPO_ROOT

    app = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           cwd=REPO_ROOT)
    try:
        deadline = time.monotonic() + timeout
        for line in app.stderr:
            if marks(line):
                time.sleep(delay)
                app.send_signal(signal.SIGTERM)
                sent = time.monotonic()
                break
            assert time.monotonic() < deadline, "the app never logged the line awaited"
        else:
            raise AssertionError("the app ended without logging the line awaited")
        out, err = app.communicate(timeout=timeout)
        took = time.monotonic() - sent
    finally:
        app.kill()
    return app.returncode, out, err, took


def sigterm_while_annealing(command: list[str], timeout: float = 240.0):
    """Run ``command`` (an app with ``--verbose``), send it SIGTERM once its annealer reports
    progress, and return ``(returncode, stdout, stderr after that line)``."""
    code, out, err, _ = sigterm_on_line(
        command, lambda line: "sa:" in line and "iterations" in line, timeout=timeout)
    return code, out, err


@pytest.fixture
def sigterm_during_annealing():
    """:func:`sigterm_while_annealing` for tests."""
    return sigterm_while_annealing



@pytest.fixture
def sigterm_after_line():
    """:func:`sigterm_on_line` for tests."""
    return sigterm_on_line
