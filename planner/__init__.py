"""Grasp analysis, the simulated-annealing baseline, ranking, IK and trajectory planning.

Nothing is built here yet: grasp analysis and the baseline arrive with issue 3, motion planning
with issue 6. The package exists so that the project installs as DESIGN.md lays it out.
"""

__all__: list[str] = []
