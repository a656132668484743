"""Every command the README shows exists as written: each ``apps/*.py`` or
``benchmarks/*.py`` it names is a program whose ``--help`` lists every option the README gives
it (the README is what users copy from)."""

from __future__ import annotations

import contextlib
import importlib.util
import io
import re
from functools import cache

import pytest

from cell.paths import REPO_ROOT

SCRIPT = re.compile(r"\b((?:apps|benchmarks)/[a-z_0-9]+\.py)((?:[^`\n]|\\\n)*)")
OPTION = re.compile(r"(?<![\w-])(--[a-z][a-z0-9-]*)")


def readme_commands() -> list[tuple[str, tuple[str, ...]]]:
    """(script, options) of every command in the README, continuation lines joined; a
    comment (``# ...``) ends a command."""
    text = (REPO_ROOT / "README.md").read_text().replace("\\\n", " ")
    out = []
    for match in SCRIPT.finditer(text):
        rest = match.group(2).split("  #")[0].split(" # ")[0]
        out.append((match.group(1), tuple(OPTION.findall(rest))))
    return out


def _help(script: str) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of ``script --help``, run in this process (its ``main``;
    tests/test_programs.py checks that every program loads and has one)."""
    path = REPO_ROOT / script
    spec = importlib.util.spec_from_file_location(f"readme_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            spec.loader.exec_module(module)
            module.main(["--help"])
            code = 0
        except SystemExit as exit_:
            code = exit_.code if isinstance(exit_.code, int) else 1
    return code, out.getvalue(), err.getvalue()


@cache
def help_options(script: str) -> frozenset[str]:
    code, out, err = _help(script)
    assert code == 0, f"{script} --help: exit {code}\n{err}"
    return frozenset(OPTION.findall(out))


def test_the_readme_names_commands():
    commands = readme_commands()
    assert len({script for script, _ in commands}) >= 20
    assert ("apps/benchmark.py", ("--out", "--report-only")) in commands


@pytest.mark.parametrize("script", sorted({s for s, _ in readme_commands()}))
def test_every_readme_option_exists(script):
    assert (REPO_ROOT / script).is_file(), f"the README names {script}, which does not exist"
    given = {o for s, options in readme_commands() if s == script for o in options}
    missing = sorted(given - help_options(script) - {"--help"})
    assert not missing, f"the README gives {script} {', '.join(missing)}, not in its --help"
