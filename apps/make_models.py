"""Regenerate the model files under sdf/ from cell/authoring (run after editing it)."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from cell.authoring.write import stale_models, write_models
from cell.paths import SDF_DIR
from trial.cli import run_app, summary


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=summary(__doc__))
    parser.add_argument("--out", type=Path, default=SDF_DIR,
                        help="sdf folder (default: %(default)s)")
    parser.add_argument("--check", action="store_true",
                        help="only report files that differ from their generators; exit 1 if any")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    if args.check:
        stale = stale_models(args.out)
        for rel in stale:
            print(f"stale: {args.out / rel}")
        print("all model files are up to date" if not stale else f"{len(stale)} stale file(s)")
        return 1 if stale else 0
    for path in write_models(args.out):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(run_app(main))
