"""A stand-in for drake-franka-driver: the Panda's LCM protocol with a kinematic arm, for dry runs
of the hardware station and its tests (``station.standins.panda_lcm_peer``).

    .venv/bin/python apps/panda_lcm_sim.py --lcm-url "udpm://239.255.76.67:7667?ttl=0"
    .venv/bin/python apps/panda_lcm_sim.py --drop-status-after 2.0   # rehearse the watchdog

It publishes PANDA_STATUS at 1 kHz, takes fresh position-mode PANDA_COMMANDs (as the driver:
anything else is a protocol error and exits 1), and with ``--record FILE.npz`` writes every
command it took when it stops (Ctrl-C, SIGTERM, ``--duration``). Exit 0 when stopped, 1 on a
protocol error (or an LCM socket that keeps failing), 2 on bad input.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from cell.panda import PANDA_DRIVER_EXPIRE, PANDA_READY_Q
from station.standins.panda_lcm_peer import (
    PandaLcmPeer,
    PandaPeerConfig,
    PandaPeerLcmError,
    PandaProtocolError,
)
from trial import inputs
from trial.cli import run_app, stop_with_signals, summary

DEFAULT_URL = "udpm://239.255.76.67:7667?ttl=0"


def _parse(argv):
    p = argparse.ArgumentParser(description=summary(__doc__))
    p.add_argument("--lcm-url", default=DEFAULT_URL, help=f"LCM URL (default {DEFAULT_URL})")
    p.add_argument("--command-channel", default="PANDA_COMMAND")
    p.add_argument("--status-channel", default="PANDA_STATUS")
    p.add_argument("--initial-q", type=float, nargs=7, default=list(PANDA_READY_Q),
                   metavar="Q", help="start joints [rad] (default: the ready pose)")
    p.add_argument("--lag", type=float, default=0.005, help="[s] arm time constant")
    p.add_argument("--expire", type=float, default=PANDA_DRIVER_EXPIRE,
                   help="[s] commands older than this are ignored (the driver's --expire_sec)")
    p.add_argument("--drop-status-after", type=float, default=None,
                   help="[s] stop publishing status after this (still taking commands)")
    p.add_argument("--stop-after", type=float, default=None,
                   help="[s] stop answering at all after this")
    p.add_argument("--latency", type=float, default=0.0, help="[s] added to every status")
    p.add_argument("--duration", type=float, default=None, help="[s] run this long")
    p.add_argument("--record", type=Path, default=None,
                   help="write the commands taken (received time, utime, q) to this .npz")
    p.add_argument("--verbose", action="store_true")
    return p.parse_args(argv)


def _main(argv=None) -> int:
    args = _parse(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    inputs.check_number("--lag", args.lag, 0, exclusive_minimum=True)
    inputs.check_number("--expire", args.expire, 0, exclusive_minimum=True)
    inputs.check_number("--drop-status-after", args.drop_status_after, 0)
    inputs.check_number("--stop-after", args.stop_after, 0)
    inputs.check_number("--latency", args.latency, 0)
    inputs.check_number("--duration", args.duration, 0)
    if args.record is not None:
        inputs.check_output("--record", args.record)

    peer = PandaLcmPeer(PandaPeerConfig(
        args.lcm_url, args.command_channel, args.status_channel, tuple(args.initial_q),
        args.lag, args.expire, args.drop_status_after, args.stop_after, args.latency,
        args.duration, args.record))
    stop_with_signals(peer.stop)
    print(f"panda_lcm_sim: {args.status_channel} at 1 kHz on {args.lcm_url}", flush=True)
    try:
        peer.run()
    except (PandaProtocolError, PandaPeerLcmError) as error:
        peer.save()
        print(f"error: {error}", file=sys.stderr)
        return 1
    return 0


def main(argv=None) -> int:
    """The program: its exit status (see the module docstring)."""
    return run_app(_main, argv)


if __name__ == "__main__":
    sys.exit(main())
