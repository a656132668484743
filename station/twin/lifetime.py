"""Freeing a diagram that holds Python systems.

With pydrake 1.51, a ``Diagram`` that contains a system written in Python (a ``LeafSystem``
subclass, such as the station's hand simulation and command sources) is never freed: the C++
diagram owns the Python system and keeps its Python object alive with a reference the garbage
collector cannot see, while pydrake's reference-cycle bookkeeping (the
``_pydrake_internal_ref_cycle_peers`` sets linking the builder, the diagram, its systems and
their ports) makes that object hold the diagram's own Python object. Each station built stayed
in memory (about 20 MB with the D435 and its renderer, 3 MB without, measured), so a long series
in one process grew without bound.

:func:`release_diagram` breaks the bookkeeping of a diagram that will not be used again, so the
next collection frees it with everything it owns. Afterwards, every Python object that refers
into that diagram (its systems, ports, contexts, a simulator) is dangling: drop them first.
"""

from __future__ import annotations

from pydrake.systems.framework import Diagram

_PEERS = "_pydrake_internal_ref_cycle_peers"


def release_diagram(diagram: Diagram) -> None:
    """Let ``diagram`` (and the diagrams inside it) be freed once the caller drops its last
    reference (the next ``gc.collect()`` frees what is left in cycles); see the module
    docstring for what must be dropped before."""
    todo = [diagram]
    while todo:
        system = todo.pop()
        vars(system).pop(_PEERS, None)
        if isinstance(system, Diagram):
            todo += list(system.GetSystems())


__all__ = ["release_diagram"]
