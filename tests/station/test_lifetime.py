"""A station that is done is freed (``station.twin.lifetime``): with pydrake's bookkeeping a diagram
holding a Python system otherwise stays in memory for the life of the process."""

from __future__ import annotations

import gc
import os
import weakref

from pydrake.systems.framework import DiagramBuilder, LeafSystem

from station.scenario import load_scenario
from station.twin.lifetime import release_diagram
from station.twin.runner import StationSimulation


class _PythonSource(LeafSystem):
    def __init__(self):
        super().__init__()
        self.DeclareVectorOutputPort("y", 1, self._calc)

    def _calc(self, context, output) -> None:
        output.SetFromVector([1.0])


def _diagram():
    builder = DiagramBuilder()
    source = builder.AddSystem(_PythonSource())
    builder.ExportOutput(source.get_output_port(0), "y")
    return builder.Build()


def test_a_diagram_with_a_python_system_is_freed_only_when_released():
    diagram = _diagram()
    kept = weakref.ref(diagram)
    del diagram
    gc.collect()
    assert kept() is not None, ("pydrake now frees such diagrams by itself: "
                                "station.twin.lifetime's workaround may go")
    diagram = _diagram()
    context = diagram.CreateDefaultContext()
    assert diagram.get_output_port(0).Eval(context)[0] == 1.0
    freed = weakref.ref(diagram)
    del context
    release_diagram(diagram)
    del diagram
    assert freed() is None  # at once, by reference count


def _rss_mb() -> float:
    with open(f"/proc/{os.getpid()}/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def test_closed_stations_are_freed_and_memory_stays_flat():
    scenario = load_scenario("default")  # with the D435 and its renderer
    diagrams, rss = [], []
    for _ in range(6):
        with StationSimulation(scenario) as sim:
            sim.advance(0.01)
            sim.read("camera0.depth_image_32f")
            diagrams.append(weakref.ref(sim.diagram))
        rss.append(_rss_mb())
    assert all(d() is None for d in diagrams)
    assert sim.diagram is None and sim.simulator is None
    sim.close()  # a second close does nothing
    # Unreleased, each build kept about 20 MB (measured); released, the last four add little.
    assert rss[-1] - rss[1] < 20.0, rss
