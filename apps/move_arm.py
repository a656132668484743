"""Move the Panda to a named or given joint position: planned with collision checking, timed
within Franka's limits, checked at 1 kHz, streamed (``trial.move``), on the twin or the cell.

    .venv/bin/python apps/move_arm.py --to ready                          # the twin
    .venv/bin/python apps/move_arm.py --hardware --scenario hardware --to ready
    .venv/bin/python apps/move_arm.py --hardware --scenario hardware_dryrun \\
        --to 0.2 -0.6 0 -2.2 0 1.6 0.8           # against apps/panda_lcm_sim.py

``--to`` takes ``ready`` / ``home`` (the ready pose) or 7 joint positions [rad]. On hardware it
connects to drake-franka-driver on the scenario's LCM bus (``--lcm-url`` overrides), holds the
measured position, plans from it and streams; the hand is not needed (``--with-hand`` wakes it
and plans with its measured posture). Ctrl-C or SIGTERM decelerates the arm to rest along the
planned path (within Franka's limits, in under a second: ``motion.stopping``), then the arm
holds and the program exits 130/143. Exit 0 arrived, 1 not planned or not arrived (nothing
moved when not planned), 2 bad input or a driver that does not answer, 130/143 stopped by a
signal.
"""

from __future__ import annotations

import argparse
import logging
import sys

from trial import inputs
from trial.cli import run_app, summary


def _parse(argv):
    p = argparse.ArgumentParser(description=summary(__doc__))
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--sim", action="store_true", default=True, help="the twin (default)")
    mode.add_argument("--hardware", action="store_true", help="the real cell over LCM/CAN")
    p.add_argument("--scenario", nargs="+", default=["default"], metavar="NAME|FILE")
    p.add_argument("--to", nargs="+", required=True, metavar="ready|home|Q")
    p.add_argument("--lcm-url", default=None, help="the Panda driver's LCM URL (hardware)")
    p.add_argument("--with-hand", action="store_true",
                   help="hardware: wake the BH8-282 and plan with its measured posture")
    p.add_argument("--tolerance", type=float, default=0.01,
                   help="[rad] arrived when every joint is this close after settling")
    p.add_argument("--verbose", action="store_true")
    return p.parse_args(argv)


def _main(argv=None) -> int:
    args = _parse(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    from trial.errors import TrialError
    from trial.move import move_arm, parse_target
    try:
        q_goal = parse_target(args.to)
    except TrialError as error:
        raise inputs.InputError(str(error)) from error
    inputs.check_number("--tolerance", args.tolerance, 0, exclusive_minimum=True)
    scenario = inputs.check_scenario(args.scenario)
    if args.hardware:
        from station.hardware.connect import connect_hardware, lcm_url_of
        lcm_url_of(scenario, args.lcm_url)  # a bad URL before connecting
        runner = connect_hardware(scenario, args.lcm_url, hand=args.with_hand)
    else:
        from station.twin.runner import StationSimulation
        runner = StationSimulation(scenario)

    from trial.stop import exit_code, stop_on_signals

    # A signal stops the move along its path (a cut stream would be a jump to rest, which
    # Franka's limits forbid); the arm then holds and the exit code says so.
    with stop_on_signals() as stop:
        try:
            result = move_arm(runner, scenario, q_goal, tolerance=args.tolerance, stop=stop)
        finally:
            if args.hardware:
                runner.close()
    print(f"{result.status}: from {result.q_start.round(3).tolist()} to "
          f"{result.q_goal.round(3).tolist()}"
          + (f" in {result.duration:.2f} s" if result.duration else ""))
    if stop.requested:
        print(f"stopped by {stop.signal_name}; the arm holds", file=sys.stderr)
        return exit_code(stop)
    return 0 if result.success else 1


def main(argv=None) -> int:
    """The program: its exit status (see the module docstring)."""
    return run_app(_main, argv)


if __name__ == "__main__":
    sys.exit(main())
