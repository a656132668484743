"""The packages form layers (``docs/architecture.md``): every import of a project package, lazy
ones inside functions included, goes to the same layer or one below, and the package graph has
no cycle; inside ``station``, the twin, the cell's hardware and the stand-ins keep to their rooms
(:data:`STATION_ROOMS`). The checkers are shown to catch a planted upward import, a planted
cycle and planted imports across rooms."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from cell.paths import REPO_ROOT

LAYERS: dict[str, int] = {
    "cell": 0, "objects": 0,
    "station": 1,
    "models": 2, "perception": 2, "planner": 2, "motion": 2, "calibration": 2,
    "trial": 3, "grasp_data": 3,
    "experiment": 4,
    "apps": 5, "benchmarks": 5,
}
"""Rank of each top-level package (and of the program folders ``apps``, ``benchmarks``)."""


def _imported_packages(path: Path, names: set[str]) -> list[tuple[int, str]]:
    """(line, top-level package) of every absolute import of one of ``names`` in ``path``,
    wherever it stands (module level, function body, ``if TYPE_CHECKING``)."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            modules = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            modules = [node.module]
        else:
            continue
        found += [(node.lineno, m.split(".")[0]) for m in modules if m.split(".")[0] in names]
    return found


def package_graph(root: Path, layers: dict[str, int]):
    """(edges {(a, b): [example 'file:line', ...]}, upward imports ['file:line a -> b', ...])."""
    edges: dict[tuple[str, str], list[str]] = {}
    upward = []
    for package, rank in layers.items():
        for path in sorted((root / package).rglob("*.py")):
            for line, target in _imported_packages(path, set(layers)):
                if target == package:
                    continue
                where = f"{path.relative_to(root)}:{line}"
                edges.setdefault((package, target), []).append(where)
                if layers[target] > rank:
                    upward.append(f"{where} {package} (layer {rank}) -> {target} (layer "
                                  f"{layers[target]})")
    return edges, upward


STATION_ROOMS: dict[str, set[str]] = {
    "": {"twin", "hardware", "standins"},
    "twin": {"hardware", "standins"},
    "hardware": {"twin", "standins"},
    "standins": {"twin"},
}
"""The rooms of ``station`` (``""``: its top-level modules, what the rooms share) and the rooms
each may not import: the twin and the cell's hardware never import each other, the stand-ins
mirror the hardware's protocols, and what they share imports none of them."""


def station_room_imports(root: Path, layers: dict[str, int]) -> list[str]:
    """'file:line room -> module' for every import that breaks :data:`STATION_ROOMS`, and for
    every import of ``station.standins`` by a library package (programs and tests run them)."""
    wrong = []
    for path in sorted(root.rglob("*.py")):
        parts = path.relative_to(root).parts
        if parts[0] not in layers:
            continue
        if parts[0] == "station":
            room = parts[1] if len(parts) > 2 else ""
            forbidden = STATION_ROOMS.get(room, set())
            label = f"station/{room}" if room else "station"
        else:
            forbidden = set() if parts[0] in ("apps", "benchmarks") else {"standins"}
            label = parts[0]
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                modules = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                modules = [node.module] + [f"station.{alias.name}" for alias in node.names
                                           if node.module == "station"]
            else:
                continue
            for module in modules:
                names = module.split(".")
                if names[0] == "station" and len(names) > 1 and names[1] in forbidden:
                    wrong.append(f"{path.relative_to(root)}:{node.lineno} {label} -> {module}")
    return wrong


def find_cycle(edges) -> list[str] | None:
    """One cycle of the package graph as [a, b, ..., a], or None."""
    graph: dict[str, set[str]] = {}
    for a, b in edges:
        graph.setdefault(a, set()).add(b)
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt):] + [nxt]
            if state.get(nxt) is None and (cycle := visit(nxt)):
                return cycle
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if state.get(node) is None and (cycle := visit(node)):
            return cycle
    return None


def test_every_top_level_package_has_a_layer():
    packages = {p.parent.name for p in REPO_ROOT.glob("*/__init__.py")}
    assert packages - set(LAYERS) == set(), "give each new package a layer in LAYERS and docs"


def test_imports_only_go_down_and_packages_have_no_cycle():
    edges, upward = package_graph(REPO_ROOT, LAYERS)
    assert upward == []
    cycle = find_cycle(edges)
    assert cycle is None, f"package cycle {' -> '.join(cycle)} via {edges[(cycle[0], cycle[1])]}"


def test_station_rooms_keep_apart():
    assert station_room_imports(REPO_ROOT, LAYERS) == []


def _write(root: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


@pytest.mark.parametrize("lazy", [False, True])
def test_checker_catches_a_planted_upward_import(tmp_path, lazy):
    body = ("def f():\n    from trial.run import run_trial\n" if lazy
            else "from trial.run import run_trial\n")
    _write(tmp_path, {"station/__init__.py": "", "station/twin/runner.py": body,
                      "trial/__init__.py": "", "trial/run.py": "import station.twin.runner\n"})
    edges, upward = package_graph(tmp_path, {"station": 1, "trial": 3})
    assert upward == [f"station/twin/runner.py:{2 if lazy else 1} station (layer 1) -> trial "
                      "(layer 3)"]
    assert find_cycle(edges) == ["station", "trial", "station"]


def test_checker_catches_a_planted_same_layer_cycle(tmp_path):
    _write(tmp_path, {"planner/__init__.py": "import models.kinematics\n",
                      "models/__init__.py": "", "models/kinematics.py":
                      "def f():\n    import planner\n"})
    edges, upward = package_graph(tmp_path, {"planner": 2, "models": 2})
    assert upward == []
    assert find_cycle(edges) == ["models", "planner", "models"]


def test_checker_catches_a_room_importing_another(tmp_path):
    _write(tmp_path, {"station/__init__.py": "", "station/ports.py": "from station import twin\n",
                      "station/twin/runner.py": "import station.hardware.panda_lcm\n",
                      "station/hardware/panda_lcm.py": "from station.ports import HandState\n",
                      "station/scenario.py": "def f():\n    from station.twin import runner\n",
                      "trial/run.py": "from station.standins.panda_lcm_peer import PandaPeer\n",
                      "apps/dry_run.py": "import station.standins.panda_lcm_peer\n"})
    layers = {"station": 1, "trial": 3, "apps": 5}
    assert station_room_imports(tmp_path, layers) == [
        "station/ports.py:1 station -> station.twin",
        "station/scenario.py:2 station -> station.twin",
        "station/twin/runner.py:1 station/twin -> station.hardware.panda_lcm",
        "trial/run.py:1 trial -> station.standins.panda_lcm_peer"]
