"""Every command the README shows exists as written: each ``apps/*.py`` or
``benchmarks/*.py`` it names is a program whose ``--help`` lists every option the README gives
it (the README is what users copy from)."""

from __future__ import annotations

import re
import subprocess
import sys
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


def _help(script: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(REPO_ROOT / script), "--help"], cwd=REPO_ROOT,
                          capture_output=True, text=True, timeout=300)


@cache
def help_texts() -> dict[str, subprocess.CompletedProcess]:
    """Every README script's ``--help``, two at a time (each imports its libraries)."""
    from concurrent.futures import ThreadPoolExecutor

    scripts = sorted({s for s, _ in readme_commands() if (REPO_ROOT / s).is_file()})
    with ThreadPoolExecutor(2) as pool:
        return dict(zip(scripts, pool.map(_help, scripts), strict=True))


def help_options(script: str) -> frozenset[str]:
    done = help_texts()[script]
    assert done.returncode == 0, f"{script} --help: exit {done.returncode}\n{done.stderr}"
    return frozenset(OPTION.findall(done.stdout))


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
