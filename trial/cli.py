"""How the apps end: one wrapper, one set of exit codes.

``run_app(main, argv)`` calls an app's ``main`` and turns what escapes it into an exit status
and one line on stderr, never a traceback for a user's mistake:

- 0 done, 1 the work ran and failed (the app says so; for a benchmark, an empty or NaN result:
  :func:`require_results`; a fault of the cell, ``station.errors.CellFaultError``), 2 bad
  input (:class:`InputError` or any other of the project's typed errors, all rooted in
  ``cell.errors.ProjectError``: the message says what to change), 130 / 143 stopped by
  SIGINT / SIGTERM (``trial.stop``), 141 quietly when the reader of stdout went away
  (``| head``).

``stop_with_signals(stop)``: for the stand-ins (``apps/*_sim.py``), SIGINT and SIGTERM call
``stop`` (which only sets a flag) instead of raising ``KeyboardInterrupt`` wherever the process
happens to be, so that a stand-in always ends through its own clean-up and exits 0.
"""

from __future__ import annotations

import logging
import math
import os
import signal
import sys
from collections.abc import Callable, Sequence

from cell.errors import ProjectError
from station.errors import CellFaultError
from trial.errors import TrialError
from trial.inputs import EXIT_BAD_INPUT, InputError

__all__ = ["EXIT_BROKEN_PIPE", "EXIT_INTERRUPTED", "EmptyResultError", "require_results",
           "run_app", "stop_with_signals", "summary"]

_log = logging.getLogger(__name__)

EXIT_FAILED = 1
EXIT_INTERRUPTED = 130
EXIT_BROKEN_PIPE = 141


def summary(doc: str | None) -> str:
    """An app's ``--help`` description: the first paragraph of its module docstring as one
    line (a first line alone may end mid-sentence)."""
    paragraph = (doc or "").strip().split("\n\n")[0]
    return " ".join(line.strip() for line in paragraph.splitlines())


class EmptyResultError(TrialError):
    """A benchmark measured nothing, or measured NaN: its figures must not be reported."""


def require_results(what: str, result) -> None:
    """EmptyResultError when ``result`` (numbers, or lists / dicts of them, nested) holds no
    number or any NaN; ``what`` names it in the message."""
    numbers: list[float] = []

    def walk(value, path: str) -> None:
        if isinstance(value, dict):
            for k, v in value.items():
                walk(v, f"{path}.{k}")
        elif isinstance(value, (list, tuple)):
            for i, v in enumerate(value):
                walk(v, f"{path}[{i}]")
        elif isinstance(value, (bool, str)) or value is None:
            return
        else:
            try:
                number = float(value)
            except (TypeError, ValueError):
                return
            if math.isnan(number):
                raise EmptyResultError(f"{what}: {path.lstrip('.')} is NaN; nothing to report")
            numbers.append(number)

    walk(result, "")
    if not numbers:
        raise EmptyResultError(f"{what}: no result (no object or sample was measured)")


def run_app(main: Callable[[Sequence[str] | None], int], argv: Sequence[str] | None = None,
            errors: tuple[type[Exception], ...] = ()) -> int:
    """``main(argv)``'s status (``main()`` when ``argv`` is None: a program that reads
    ``sys.argv`` itself); ``errors``: more error types that mean bad input (e.g. a layer-3
    package's own root error, which this module cannot import)."""
    try:
        code = int((main() if argv is None else main(argv)) or 0)
        sys.stdout.flush()  # a reader that went away shows here, not at interpreter exit
        return code
    except EmptyResultError as error:
        print(f"error: {error}", file=sys.stderr)
        return EXIT_FAILED
    except InputError as error:
        print(f"error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except CellFaultError as error:  # the cell refused or faulted: not the user's mistake
        print(f"error: {error}", file=sys.stderr)
        return EXIT_FAILED
    except (ProjectError, *errors) as error:
        print(f"error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:
        _quiet_stdout()
        return EXIT_BROKEN_PIPE
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def stop_with_signals(stop: Callable[[], None]) -> None:
    """From now on SIGINT and SIGTERM call ``stop()`` (it must only set a flag that the
    process's loop reads)."""

    def handler(signum, frame) -> None:
        _log.info("%s: stopping", signal.Signals(signum).name)
        stop()

    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, handler)


def _quiet_stdout() -> None:
    """After a broken pipe: point stdout at /dev/null so the interpreter's final flush does not
    raise again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass
