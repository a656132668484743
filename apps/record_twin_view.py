"""Record what the twin's camera sees as a RealSense ``.db3`` (for dry runs of the hardware
station: the perception stage reads it as it would a D435).

    .venv/bin/python apps/record_twin_view.py --scenario default --out results/view.db3

The scenario's object at its pose (``--object`` to change it), the arm at the ready pose,
``--frames`` identical framesets of the colour image and depth (0: no data), with the twin's
intrinsics, aligned depth. Exit 0 written, 2 bad input.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from trial import inputs
from trial.cli import run_app, summary


def _main(argv=None) -> int:
    p = argparse.ArgumentParser(description=summary(__doc__))
    p.add_argument("--scenario", nargs="+", default=["default"], metavar="NAME|FILE")
    p.add_argument("--camera", default="camera0")
    p.add_argument("--object", default=None, help="object name (default: the scenario's)")
    p.add_argument("--frames", type=int, default=5)
    p.add_argument("--out", type=Path, required=True, help="the .db3 to write")
    args = p.parse_args(argv)
    inputs.check_number("--frames", args.frames, 1, integer=True)
    inputs.check_output("--out", args.out)
    if args.out.suffix != ".db3":
        raise inputs.InputError("--out must end in .db3 (librealsense records only .db3)")
    scenario = inputs.check_scenario(args.scenario, camera=args.camera)
    if args.object is not None:
        scenario.object = dataclasses.replace(scenario.object, name=args.object)
    from perception.twin import render_twin_frame
    from station.hardware.realsense_config import StreamIntrinsics
    from station.standins.realsense_recording import SyntheticStreams, write_recording

    frame = render_twin_frame(scenario, args.camera)
    h, w = frame.depth.shape
    K = frame.K
    intrinsics = StreamIntrinsics(w, h, float(K[0, 0]), float(K[1, 1]), float(K[0, 2]),
                                  float(K[1, 2]))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    n = write_recording(args.out, [(frame.rgb[..., :3], frame.depth)] * args.frames,
                        SyntheticStreams(color=intrinsics, depth=intrinsics))
    print(f"wrote {n} framesets of {args.camera} ({w} x {h}) to {args.out}")
    return 0


def main(argv=None) -> int:
    """The program: its exit status (see the module docstring)."""
    return run_app(_main, argv)


if __name__ == "__main__":
    sys.exit(main())
