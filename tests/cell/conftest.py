"""Shared fixtures for the model tests: the whole cell built from the project's sdf/ package."""

from __future__ import annotations

import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder

from cell.paths import load_directives

CELL_DIRECTIVES = ("panda_bh282_table.dmd.yaml", "camera_board.dmd.yaml")


def _build(directives: tuple[str, ...]):
    builder = DiagramBuilder()
    config = MultibodyPlantConfig(time_step=0.001, discrete_contact_approximation="sap")
    plant, scene_graph = AddMultibodyPlant(config, builder)
    load_directives(Parser(plant), directives)
    plant.Finalize()
    return builder.Build(), plant, scene_graph


@pytest.fixture
def build_cell():
    """Factory: ``build_cell(directives=CELL_DIRECTIVES) -> (diagram, plant, scene_graph)``."""
    return lambda directives=CELL_DIRECTIVES: _build(tuple(directives))
