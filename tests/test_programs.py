"""Every program in ``apps/`` and ``benchmarks/`` imports (so none can rot unnoticed: a renamed
library function breaks this test, not a user's first run) and has a ``main``."""

from __future__ import annotations

import importlib.util

import pytest

from cell.paths import REPO_ROOT

PROGRAMS = sorted([*REPO_ROOT.glob("apps/*.py"), *REPO_ROOT.glob("benchmarks/*.py")])


def _load(path):
    spec = importlib.util.spec_from_file_location(f"program_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # module level only: main() is not run
    return module


MAKE_TARGETS = {"make_models.py": "make models", "make_objects.py": "make objects"}
"""Programs the README names by their Makefile target."""


def test_every_program_is_documented():
    """A user finds every program in the README or docs/ (by file name, or its make target)."""
    text = "\n".join(p.read_text() for p in [REPO_ROOT / "README.md",
                                              *sorted((REPO_ROOT / "docs").glob("*.md"))])
    missing = [f"{p.parent.name}/{p.name}" for p in PROGRAMS
               if p.name not in text and MAKE_TARGETS.get(p.name, p.name) not in text]
    assert not missing, f"not named in README.md or docs/: {missing}"


@pytest.mark.parametrize("path", PROGRAMS, ids=[f"{p.parent.name}/{p.name}" for p in PROGRAMS])
def test_program_imports_and_its_help_starts_on_a_fresh_clone(path, capsys):
    module = _load(path)
    assert callable(getattr(module, "main", None)), f"{path.name} has no main()"
    with pytest.raises(SystemExit) as exit_:
        module.main(["--help"])
    assert exit_.value.code == 0
    assert "usage:" in capsys.readouterr().out


NEED_OBJECTS = ["bench_completion", "bench_grasp_evaluation", "bench_multifingan",
                "bench_planning", "bench_sa", "bench_sa_closure", "bench_stop_latency",
                "bench_trial"]
"""Benchmarks of the object sets: with none built they say which command builds them."""
TINY = {"bench_hand_kinematics": ["--grasps", "8", "--repeats", "2"],
        "bench_motion_timing": ["--paths", "2"],
        "bench_motion_fuzz": ["--worlds", "1", "--plans", "2", "--boxes", "1,1"]}
"""Benchmarks that build their own input: a tiny run."""
SLOW = {"bench_panda_stream", "bench_segmentation", "bench_station"}
"""Self-contained but ~1 min even when small (renders, simulates, streams in real time):
--help only here."""


def test_every_benchmark_is_covered():
    names = {p.stem for p in PROGRAMS if p.parent.name == "benchmarks"}
    assert names == set(NEED_OBJECTS) | set(TINY) | SLOW


@pytest.mark.parametrize("name", NEED_OBJECTS)
def test_benchmark_without_objects_names_the_command_that_builds_them(name, tmp_path, capsys):
    from trial.cli import run_app

    main = _load(REPO_ROOT / "benchmarks" / f"{name}.py").main
    code = run_app(main, ["--objects-root", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "make_objects.py" in err or "make objects" in err, err
    assert "Traceback" not in err


@pytest.mark.parametrize("name", sorted(TINY))
def test_self_contained_benchmark_runs_on_a_tiny_input(name, capsys):
    from trial.cli import run_app

    main = _load(REPO_ROOT / "benchmarks" / f"{name}.py").main
    assert run_app(main, TINY[name]) == 0, capsys.readouterr().err
    assert "median" in capsys.readouterr().out


def test_require_results_refuses_empty_and_nan():
    import math

    from trial.cli import EmptyResultError, require_results

    require_results("ok", {"a": [1.0, 2.0], "b": "text"})
    with pytest.raises(EmptyResultError, match="no result"):
        require_results("empty", {"sets": {}})
    with pytest.raises(EmptyResultError, match=r"sets.ycb.iou is NaN"):
        require_results("nan", {"sets": {"ycb": {"iou": math.nan}}})


def test_run_app_exit_codes():
    from objects.errors import ObjectsError
    from trial.cli import run_app
    from trial.inputs import InputError

    def raising(error):
        def main(argv=None):
            raise error
        return main

    assert run_app(lambda argv=None: 0, []) == 0
    assert run_app(lambda argv=None: None, []) == 0
    assert run_app(raising(InputError("--x must be >= 1")), []) == 2
    assert run_app(raising(ObjectsError("no manifest")), []) == 2
    from grasp_data.errors import GraspDataError  # a layer-3 package's error, never named
    from station.errors import CellFaultError

    assert run_app(raising(GraspDataError("no grasp data")), []) == 2
    assert run_app(raising(CellFaultError("reflex: joint 4 torque")), []) == 1  # not the user's
    assert run_app(raising(KeyboardInterrupt()), []) == 130
    assert run_app(raising(BrokenPipeError()), []) == 141
    with pytest.raises(RuntimeError):  # a bug is a traceback, not bad input
        run_app(raising(RuntimeError("bug")), [])


def test_stop_with_signals_calls_stop_on_sigint_and_sigterm_and_raises_nothing():
    import os
    import signal

    from trial.cli import stop_with_signals

    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    stops = []
    try:
        stop_with_signals(lambda: stops.append(True))
        for signum in (signal.SIGTERM, signal.SIGINT):
            os.kill(os.getpid(), signum)  # handled at the loop's next bytecode check
        assert stops == [True, True]
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def test_a_closed_pipe_ends_a_report_quietly(tmp_path):
    import subprocess
    import sys

    from trial.log import TrialLog
    with TrialLog(tmp_path / "t.sqlite"):
        pass
    app = subprocess.Popen([sys.executable, str(REPO_ROOT / "apps" / "trial_report.py"),
                            "--log", str(tmp_path / "t.sqlite")],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=REPO_ROOT)
    app.stdout.close()  # as `| head -0` does
    err = app.stderr.read().decode()
    app.wait(timeout=120)
    assert "Traceback" not in err and "BrokenPipe" not in err
    assert app.returncode in (0, 141)
