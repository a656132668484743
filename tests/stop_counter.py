"""A ``should_stop`` for tests: counts its reads and says stop from the ``k``-th on (never with
``k`` None), so a test can check that a computation read it more than once and ended right
after the read that said stop."""

from __future__ import annotations


class StopAfter:
    def __init__(self, k: int | None = None) -> None:
        self.k, self.reads = k, 0

    def __call__(self) -> bool:
        self.reads += 1
        return self.k is not None and self.reads >= self.k
