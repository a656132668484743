"""Benchmark (not a test): how steady the Panda's 1 kHz command stream is on this machine.

Usage (from the repository root):
    .venv/bin/python benchmarks/bench_panda_stream.py [--seconds 20] [--load 2] [--host-busy]
        [--priorities 20,0] [--out results/bench_panda_stream.json]

For each command-process priority in ``--priorities`` (``PandaLcmConfig.realtime_priority``;
0: normal scheduling), in the same invocation: the stand-in driver (``apps/panda_lcm_sim.py``)
and ``PandaLcmArm`` on loopback, the arm streaming a checked motion back and forth for
``--seconds`` while ``--load`` busy processes (normal priority) and, with ``--host-busy``, a
thread of the host computing pure Python hold the cores. An idle probe process at the same
real-time priority measures the machine's own stalls meanwhile: what no priority prevents (the
hypervisor taking a virtual CPU away, shown as steal time in ``/proc/stat``).

Prints, per priority: what the OS granted; the sender's largest gap between two sends (what the
hardware station's 20 ms target is about, ``docs/hardware.md``); the gaps as received by the
stand-in (largest, 99.9th percentile, how many >= 20 ms); the stand-in's own largest stall; the
probe's largest stall and its count over 5 ms; the steal share of the run. Writes the same as
JSON to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

from cell.panda import PANDA_READY_Q
from cell.paths import REPO_ROOT
from motion import time_joint_path
from station.hardware.panda_lcm import PandaFaultError, PandaLcmArm, PandaLcmConfig
from station.hardware.realtime import DEFAULT_REALTIME_PRIORITY, StallProbe, check_priority
from station.hardware.runner import HardwareStationRunner
from station.streaming import CommandStream
from trial import inputs
from trial.cli import require_results, run_app, summary

TARGET_GAP = 0.020
"""[s] the largest pause of the command stream the hardware station aims at
(``docs/hardware.md``)."""



def _cpu_times() -> tuple[int, int]:
    """(steal, total) jiffies of all CPUs since boot (0, 1 where /proc/stat is missing)."""
    try:
        fields = [int(v) for v in Path("/proc/stat").read_text().split("\n")[0].split()[1:]]
    except (OSError, ValueError):
        return 0, 1
    return (fields[7] if len(fields) > 7 else 0), sum(fields[:8])


def _spin(stop: threading.Event) -> None:
    while not stop.is_set():
        sum(i * i for i in range(2000))


def _run(priority: int, seconds: float, load: int, host_busy: bool, url: str,
         record: Path) -> dict:
    peer = subprocess.Popen([sys.executable, str(REPO_ROOT / "apps" / "panda_lcm_sim.py"),
                             "--lcm-url", url, "--record", str(record)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=REPO_ROOT)
    if not peer.stdout.readline():
        raise SystemExit(f"the stand-in driver did not start: {peer.stderr.read()}")
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(load)]
    probe = StallProbe(priority or DEFAULT_REALTIME_PRIORITY, seconds).start()
    stop_spin = threading.Event()
    spinner = threading.Thread(target=_spin, args=(stop_spin,), daemon=True)
    arm = PandaLcmArm(PandaLcmConfig(url, realtime_priority=priority))
    steal0, total0 = _cpu_times()
    moves, fault = 0, None
    try:
        arm.start()
        runner = HardwareStationRunner(arm)
        stream = CommandStream(runner)
        if host_busy:
            spinner.start()
        q0 = np.array(PANDA_READY_Q)
        dq = np.array([0.3, -0.2, 0.0, 0.2, 0.0, 0.1, 0.0])
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            start = runner.panda_q()
            goal = q0 + dq if moves % 2 == 0 else q0
            timed = time_joint_path(np.array([start, goal]))
            if not timed.success:
                raise SystemExit(f"timing the benchmark motion failed: {timed.status}")
            try:
                result = stream.follow(timed.trajectory, settle_time=0.1, tolerance=0.02)
            except PandaFaultError as error:  # the watchdog stopped the motion: a finding
                fault = str(error)
                break
            if not result.success:
                raise SystemExit(f"the stand-in did not follow: {result.status}")
            moves += 1
        max_gap, sent, granted = arm.max_gap, arm.sent, arm.scheduling
    finally:
        stop_spin.set()
        arm.stop()
        steal1, total1 = _cpu_times()
        peer.send_signal(signal.SIGTERM)
        peer.communicate(timeout=30)
        for process in busy:
            process.kill()
            process.wait()
        probe.stop(timeout=seconds + 30)
    stand_in = np.load(record)
    gaps = np.diff(stand_in["received"])
    return {
        "priority": priority, "granted": granted, "moves": moves, "sent": sent, "fault": fault,
        "sender_max_gap_ms": 1e3 * max_gap,
        "received_max_gap_ms": 1e3 * float(gaps.max()),
        "received_p999_gap_ms": 1e3 * float(np.percentile(gaps, 99.9)),
        "received_gaps_over_target": int((gaps >= TARGET_GAP).sum()),
        "expired": int(stand_in["expired"]),
        "stand_in_max_stall_ms": 1e3 * float(stand_in["loop_max_gap"]),
        "probe_granted": probe.granted,
        "probe_max_stall_ms": 1e3 * probe.worst,
        "probe_stalls_over_5ms": probe.over_5ms,
        "steal_share": (steal1 - steal0) / max(total1 - total0, 1),
        "target_met": bool(fault is None and max_gap < TARGET_GAP),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=summary(__doc__))
    parser.add_argument("--seconds", type=float, default=20.0, help="streaming time per run")
    parser.add_argument("--load", type=int, default=2, help="busy processes beside it")
    parser.add_argument("--host-busy", action="store_true",
                        help="a thread of the host computes pure Python meanwhile")
    parser.add_argument("--priorities", default=f"{DEFAULT_REALTIME_PRIORITY},0",
                        help="command-process priorities to compare (0: normal)")
    parser.add_argument("--lcm-url", default="udpm://239.255.76.67:7671?ttl=0")
    parser.add_argument("--out", type=Path, default=REPO_ROOT / "results" /
                        "bench_panda_stream.json")
    args = parser.parse_args(argv)
    inputs.check_number("--seconds", args.seconds, 1.0)
    inputs.check_number("--load", args.load, 0, integer=True)
    try:
        priorities = [int(p) for p in args.priorities.split(",")]
    except ValueError:
        raise inputs.InputError(f"--priorities must be integers 0-99 separated by commas, got "
                                f"{args.priorities!r}") from None
    for priority in priorities:
        check_priority(priority)
    inputs.check_output("--out", args.out)
    runs = []
    for k, priority in enumerate(priorities):
        print(f"run {k + 1}/{len(priorities)}: priority {priority}, {args.seconds:.0f} s, "
              f"{args.load} busy processes{', host busy' if args.host_busy else ''} ...",
              flush=True)
        runs.append(_run(priority, args.seconds, args.load, args.host_busy, args.lcm_url,
                         args.out.with_suffix(f".{priority}.npz")))
    result = {"seconds": args.seconds, "load": args.load, "host_busy": args.host_busy,
              "cpus": os.cpu_count(), "target_gap_ms": 1e3 * TARGET_GAP, "runs": runs}
    require_results("bench_panda_stream", runs)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    print("| priority | granted | sender max gap [ms] | received max / p99.9 [ms] | "
          ">= 20 ms | stand-in stall [ms] | probe stall [ms] (> 5 ms) | steal | 20 ms met |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in runs:
        if r["fault"]:
            print(f"| {r['priority']} | {r['granted']} | watchdog fault after {r['moves']} "
                  f"motions: {r['fault']} | | | | | | no |")
            continue
        print(f"| {r['priority']} | {r['granted']} | {r['sender_max_gap_ms']:.1f} | "
              f"{r['received_max_gap_ms']:.1f} / {r['received_p999_gap_ms']:.1f} | "
              f"{r['received_gaps_over_target']} | {r['stand_in_max_stall_ms']:.1f} | "
              f"{r['probe_max_stall_ms']:.1f} ({r['probe_stalls_over_5ms']}) | "
              f"{100 * r['steal_share']:.1f}% | {'yes' if r['target_met'] else 'no'} |")
    print(f"written: {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(run_app(main))
