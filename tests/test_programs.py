"""Every program in ``apps/`` and ``benchmarks/`` imports (so none can rot unnoticed: a renamed
library function breaks this test, not a user's first run) and has a ``main``."""

from __future__ import annotations

import importlib.util

import pytest

from cell.paths import REPO_ROOT

PROGRAMS = sorted([*REPO_ROOT.glob("apps/*.py"), *REPO_ROOT.glob("benchmarks/*.py")])


def test_there_are_programs():
    assert len(PROGRAMS) > 10


@pytest.mark.parametrize("path", PROGRAMS, ids=[f"{p.parent.name}/{p.name}" for p in PROGRAMS])
def test_program_imports_and_has_a_main(path):
    spec = importlib.util.spec_from_file_location(f"program_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # module level only: main() is not run
    assert callable(getattr(module, "main", None)), f"{path.name} has no main()"
