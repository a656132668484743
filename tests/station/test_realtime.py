"""station.hardware.realtime: SCHED_FIFO when allowed, else a higher nice priority, else normal with
a warning. The OS calls are replaced by recorders: the test process keeps its own scheduling."""

from __future__ import annotations

import logging
import os

import pytest

from station.errors import StationError
from station.hardware.panda_lcm import PandaLcmConfig
from station.hardware.realtime import NICE_FALLBACK, request_realtime


@pytest.fixture
def calls(monkeypatch):
    made = []

    def fifo(pid, policy, param):
        made.append(("fifo", pid, policy, param.sched_priority))

    def nice(which, who, value):
        made.append(("nice", which, who, value))

    monkeypatch.setattr(os, "sched_setscheduler", fifo)
    monkeypatch.setattr(os, "setpriority", nice)
    return made


def _refuse(*_args):
    raise PermissionError(1, "Operation not permitted")


def test_sched_fifo_when_allowed(calls):
    assert request_realtime(20) == "SCHED_FIFO 20"
    assert calls == [("fifo", 0, os.SCHED_FIFO, 20)]


def test_nice_when_fifo_is_refused_then_normal_with_a_warning(calls, monkeypatch, caplog):
    monkeypatch.setattr(os, "sched_setscheduler", _refuse)
    assert request_realtime(20) == f"nice {NICE_FALLBACK}"
    assert calls == [("nice", os.PRIO_PROCESS, 0, NICE_FALLBACK)]
    monkeypatch.setattr(os, "setpriority", _refuse)
    with caplog.at_level(logging.WARNING, logger="station.hardware.realtime"):
        assert request_realtime(20, "the sender") == "normal"
    assert "the sender runs at normal priority" in caplog.text and "ulimit -r" in caplog.text


def test_priority_zero_asks_for_nothing_and_bad_ones_are_refused(calls):
    assert request_realtime(0) == "normal" and calls == []
    for bad in (-1, 100, 2.5):
        with pytest.raises(StationError, match="1-99"):
            request_realtime(bad)
    with pytest.raises(StationError, match="1-99"):  # before any process starts
        PandaLcmConfig("udpm://239.255.76.67:7667?ttl=0", realtime_priority=120)


def test_available_cpus_is_the_affinity_or_the_cgroup_quota_where_lower(tmp_path, monkeypatch):
    from station.hardware.realtime import available_cpus

    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1, 2, 3})
    assert available_cpus(str(tmp_path)) == 4.0                # no cgroup files
    (tmp_path / "cpu.max").write_text("max 100000\n")
    assert available_cpus(str(tmp_path)) == 4.0                # v2, no quota
    (tmp_path / "cpu.max").write_text("150000 100000\n")
    assert available_cpus(str(tmp_path)) == 1.5                # v2 quota below the cores
    (tmp_path / "cpu.max").write_text("800000 100000\n")
    assert available_cpus(str(tmp_path)) == 4.0                # quota above the cores
    (tmp_path / "cpu.max").unlink()
    (tmp_path / "cpu").mkdir()
    (tmp_path / "cpu" / "cpu.cfs_quota_us").write_text("100000\n")
    (tmp_path / "cpu" / "cpu.cfs_period_us").write_text("100000\n")
    assert available_cpus(str(tmp_path)) == 1.0                # v1 quota
    (tmp_path / "cpu" / "cpu.cfs_quota_us").write_text("-1\n")
    assert available_cpus(str(tmp_path)) == 4.0                # v1, no quota
