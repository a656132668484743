"""Every model and directive parses offline, finalizes and simulates without warnings."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from cell.authoring.write import stale_models
from cell.paths import DIRECTIVES_DIR, REPO_ROOT, SDF_DIR, add_project_packages

MODEL_FILES = sorted(p.relative_to(SDF_DIR).as_posix() for p in SDF_DIR.rglob("*.sdf"))
DIRECTIVE_FILES = sorted(p.name for p in DIRECTIVES_DIR.glob("*.dmd.yaml"))
FORBIDDEN = "package://" + "drake_models"  # split so this file does not match itself
TEXT_SUFFIXES = {".sdf", ".urdf", ".xml", ".yaml", ".yml", ".py", ".md", ".toml", ".obj", ".mtl"}
SKIP_DIRS = {".venv", ".git", "data", "results", "__pycache__", ".pytest_cache", ".ruff_cache"}


def _drake_warnings(caplog) -> list[str]:
    return [r.getMessage() for r in caplog.records
            if r.name.startswith("drake") and r.levelno >= logging.WARNING]


def test_expected_models_exist():
    assert {"panda/panda_arm.sdf", "barrett/bh282.sdf", "adapter/panda_bh_adapter.sdf",
            "table/table.sdf", "d435/d435.sdf", "charuco_board/charuco_board.sdf"} <= set(
        MODEL_FILES)
    assert {"panda_bh282_table.dmd.yaml", "camera_board.dmd.yaml"} <= set(DIRECTIVE_FILES)


def test_no_file_references_remote_drake_models():
    offenders = []
    for path in REPO_ROOT.rglob("*"):
        if SKIP_DIRS.intersection(path.relative_to(REPO_ROOT).parts):
            continue
        if path.is_file() and path.suffix in TEXT_SUFFIXES and FORBIDDEN in path.read_text(
                errors="ignore"):
            offenders.append(str(path.relative_to(REPO_ROOT)))
    assert offenders == []


def test_committed_models_match_their_generators():
    assert stale_models(SDF_DIR) == [], "run `make models` and commit the result"


def test_warning_capture_works(caplog, tmp_path: Path):
    """Positive control: the warning check below would see a Drake parser warning."""
    bad = tmp_path / "warns.sdf"
    bad.write_text('<sdf version="1.9"><model name="w"><link name="l">'
                   "<self_collide>true</self_collide></link></model></sdf>")
    with caplog.at_level(logging.WARNING):
        plant = MultibodyPlant(0.0)
        Parser(plant).AddModels(str(bad))
    assert any("self_collide" in m for m in _drake_warnings(caplog))


@pytest.mark.parametrize("relative", MODEL_FILES)
def test_model_parses_finalizes_and_simulates(relative: str, caplog):
    with caplog.at_level(logging.WARNING):
        builder = DiagramBuilder()
        config = MultibodyPlantConfig(time_step=0.001, discrete_contact_approximation="sap")
        plant, _ = AddMultibodyPlant(config, builder)
        parser = Parser(plant)
        add_project_packages(parser)
        (instance,) = parser.AddModels(str(SDF_DIR / relative))
        plant.Finalize()
        assert plant.num_bodies() > 1
        simulator = Simulator(builder.Build())
        simulator.AdvanceTo(0.5)
        q = plant.GetPositions(plant.GetMyContextFromRoot(simulator.get_context()))
    assert np.all(np.isfinite(q))
    assert _drake_warnings(caplog) == []


@pytest.mark.parametrize("name", DIRECTIVE_FILES)
def test_directive_parses_alone(name: str, caplog, build_cell):
    with caplog.at_level(logging.WARNING):
        _, plant, _ = build_cell((name,))
    assert plant.num_model_instances() > 2
    assert _drake_warnings(caplog) == []


def test_cell_simulates_half_a_second_without_warnings(caplog, build_cell):
    with caplog.at_level(logging.WARNING):
        diagram, plant, _ = build_cell()
        simulator = Simulator(diagram)
        simulator.AdvanceTo(0.5)
        context = plant.GetMyContextFromRoot(simulator.get_context())
        q = plant.GetPositions(context)
    assert np.all(np.isfinite(q))
    assert _drake_warnings(caplog) == []


def test_every_model_folder_has_a_provenance_readme():
    folders = {(SDF_DIR / m).parent for m in MODEL_FILES}
    missing = [str(f.relative_to(SDF_DIR)) for f in folders if not (f / "README.md").is_file()]
    assert missing == []
