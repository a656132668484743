"""A stand-in BH8-262 on a pseudo-terminal (``station.standins.barrett_serial_peer``), for dry runs
of the hardware station with the older, serial hand: it prints the device to give the scenario's
``BarrettHandDriver.serial_port``.

    .venv/bin/python apps/barrett_serial_sim.py                  # prints e.g. /dev/pts/5
    .venv/bin/python apps/barrett_serial_sim.py --object-at 1.2  # fingers stall at 1.2 rad
    .venv/bin/python apps/barrett_serial_sim.py --mute           # no answers: the host times out

Exit 0 when stopped (Ctrl-C, SIGTERM, --duration), 2 on bad input.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

from trial import inputs
from trial.cli import run_app, stop_with_signals, summary


def _main(argv=None) -> int:
    from station.standins.barrett_serial_peer import (
        BarrettSerialPeer,
        BarrettSerialPeerConfig,
        open_pty,
    )

    p = argparse.ArgumentParser(description=summary(__doc__))
    p.add_argument("--speed", type=float, default=2.0, help="[rad/s] of every motor")
    p.add_argument("--object-at", type=float, default=None,
                   help="[rad] proximal angle where closing fingers meet an object")
    p.add_argument("--mute", action="store_true", help="answer nothing")
    p.add_argument("--duration", type=float, default=None, help="[s] run this long")
    args = p.parse_args(argv)
    inputs.check_number("--speed", args.speed, 0, exclusive_minimum=True)
    inputs.check_number("--object-at", args.object_at, 0)
    inputs.check_number("--duration", args.duration, 0)

    stopping = []
    stop_with_signals(lambda: stopping.append(True))
    master, device = open_pty()
    peer = BarrettSerialPeer(master, BarrettSerialPeerConfig(args.speed, args.object_at,
                                                             mute=args.mute)).start()
    print(f"barrett_serial_sim: a BH8-262 on {device}", flush=True)
    print(device, flush=True)
    try:
        end = None if args.duration is None else time.monotonic() + args.duration
        while not stopping and (end is None or time.monotonic() < end):
            time.sleep(0.01)
    finally:
        peer.stop()
        os.close(master)
    return 0


def main(argv=None) -> int:
    """The program: its exit status (see the module docstring)."""
    return run_app(_main, argv)


if __name__ == "__main__":
    sys.exit(main())
