"""Stand-in BH8-282 pucks on a python-can bus (``station.standins.barrett_can_peer``), for dry runs
of the hardware station and its tests.

    .venv/bin/python apps/barrett_can_sim.py --interface udp_multicast --channel 239.74.163.2
    .venv/bin/python apps/barrett_can_sim.py --object-at 1.2     # fingers stall at 1.2 rad
    .venv/bin/python apps/barrett_can_sim.py --mute              # no answers: the host times out

Exit 0 when stopped (Ctrl-C, SIGTERM, --duration), 2 on bad input.
"""

from __future__ import annotations

import argparse
import sys

from station.standins.barrett_can_peer import BarrettCanPeer, BarrettPeerConfig
from trial import inputs
from trial.cli import run_app, stop_with_signals, summary


def _main(argv=None) -> int:
    p = argparse.ArgumentParser(description=summary(__doc__))
    p.add_argument("--interface", default="udp_multicast",
                   help="python-can interface (one that works across processes)")
    p.add_argument("--channel", default="239.74.163.2")
    p.add_argument("--speed", type=float, default=2.0, help="[rad/s] of every joint")
    p.add_argument("--object-at", type=float, default=None,
                   help="[rad] proximal angle where closing fingers meet an object")
    p.add_argument("--mute", action="store_true", help="answer nothing")
    p.add_argument("--duration", type=float, default=None, help="[s] run this long")
    args = p.parse_args(argv)
    inputs.check_number("--speed", args.speed, 0, exclusive_minimum=True)
    inputs.check_number("--object-at", args.object_at, 0)
    inputs.check_number("--duration", args.duration, 0)

    peer = BarrettCanPeer(BarrettPeerConfig(args.interface, args.channel, args.speed,
                                            args.object_at, args.mute, args.duration))
    stop_with_signals(peer.stop)
    print(f"barrett_can_sim: pucks 11-14 on {args.interface}:{args.channel}", flush=True)
    peer.run()
    return 0


def main(argv=None) -> int:
    """The program: its exit status (see the module docstring)."""
    return run_app(_main, argv)


if __name__ == "__main__":
    sys.exit(main())
