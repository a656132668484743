"""Setting up trials: which object (a name, or drawn from a set and split, or a mesh file of the
user's: :func:`with_user_mesh`), where it rests on the table (the scenario's pose, or a seeded
random upright pose), and the identifiers the log keeps (scenario hash, code revision)."""

from __future__ import annotations

import dataclasses
import logging

import numpy as np
from pydrake.common.schema import Transform
from pydrake.common.yaml import yaml_dump_typed

from objects import UnknownObjectError, find_object, load_manifest
from objects.primitives import PRIMITIVES
from objects.splits import assign_split
from perception.twin import resting_pose
from station.scenario import ObjectConfig, Scenario, ScenarioError
from trial.log_io import code_revision, scenario_hash
from trial.perception_stage import true_object_mesh
from trial.run import TrialContext

__all__ = ["ObjectChoice", "PlacementConfig", "choose_object", "place_object", "trial_context",
           "with_user_mesh"]

LOGGER = logging.getLogger(__name__)
OBJECT_SETS = ("primitives", "ycb", "egad")
SPLITS = ("train", "val", "test")


@dataclasses.dataclass(frozen=True)
class ObjectChoice:
    set: str
    name: str
    split: str | None


@dataclasses.dataclass(frozen=True)
class PlacementConfig:
    x: tuple[float, float] = (0.52, 0.62)
    """[m] range of the object's x in world (in reach, in the camera's view, off the board)."""
    y: tuple[float, float] = (-0.05, 0.12)
    """[m]."""
    clearance: float = 5.0e-4
    """[m] gap between the lowest vertex and the table."""


def object_names(object_set: str, split: str | None, root) -> list[str]:
    """Names of the set's objects in ``split`` (None: all), in manifest order."""
    return [n for n, _ in _names(object_set, split, root)]


def _names(object_set: str, split: str | None, root) -> list[tuple[str, str]]:
    if object_set == "primitives":
        entries = [(spec.name, assign_split("primitives", spec.name)) for spec in PRIMITIVES]
    else:
        entries = [(r.name, r.split) for r in load_manifest(root) if r.set_name == object_set]
    return [(n, s) for n, s in entries if split is None or s == split]


def choose_object(name: str | None, object_set: str, split: str | None, root,
                  rng: np.random.Generator) -> ObjectChoice:
    """``name`` (``None`` or ``'random'``: drawn uniformly from ``object_set``/``split``)."""
    if object_set not in OBJECT_SETS:
        raise ScenarioError(f"unknown object set {object_set!r}; valid: {', '.join(OBJECT_SETS)}")
    if split is not None and split not in SPLITS:
        raise ScenarioError(f"unknown split {split!r}; valid: {', '.join(SPLITS)}")
    entries = _names(object_set, split, root)
    if not entries:
        raise ScenarioError(f"no {object_set} objects in split {split!r} under {root} (run "
                            "`make objects` for ycb and egad)")
    if name in (None, "random"):
        chosen, chosen_split = entries[int(rng.integers(len(entries)))]
        return ObjectChoice(object_set, chosen, chosen_split)
    for entry_name, entry_split in entries:
        if entry_name == name:
            return ObjectChoice(object_set, name, entry_split)
    raise UnknownObjectError(name, [n for n, _ in entries])


def board_footprint(scenario: Scenario) -> tuple[tuple[float, float, float, float], ...]:
    """The calibration board's plate on the table as an (x0, x1, y0, y1) rectangle in world
    [m] (``cell.authoring.scene.BoardModelSpec``: the pattern and its margin), or none when
    the scenario has no board."""
    from cell.authoring.scene import BoardModelSpec

    if scenario.board is None or not scenario.board.add:
        return ()
    spec = BoardModelSpec()
    w, h = spec.board.size
    m = spec.margin
    corners = np.array([[u, v, 0.0, 1.0] for u in (-m, w + m) for v in (-m, h + m)])
    world = (scenario.board.X_WB.GetDeterministicValue().GetAsMatrix4() @ corners.T)[:2]
    return ((float(world[0].min()), float(world[0].max()), float(world[1].min()),
             float(world[1].max())),)


def place_object(scenario: Scenario, choice: ObjectChoice, rng: np.random.Generator | None,
                 config: PlacementConfig = PlacementConfig()) -> Scenario:
    """A copy of ``scenario`` holding the chosen object; with ``rng`` at a random upright pose
    (uniform x, y and yaw) resting on the table, else at the scenario's pose."""
    base = scenario.object or ObjectConfig()
    obj = dataclasses.replace(base, set=choice.set, name=choice.name)
    if rng is not None:
        X_WO = resting_pose(np.asarray(true_object_mesh(obj).vertices), rng, config.x,
                            config.y, clearance=config.clearance, table_z=obj.table_z,
                            keep_out=board_footprint(scenario))
        obj = dataclasses.replace(obj, X_WO=Transform(X_WO), random_on_table=None)
    return dataclasses.replace(scenario, object=obj).validate()


def with_user_mesh(scenario: Scenario, path, scale: float | None = None,
                   density: float | None = None, repair: bool = False) -> Scenario:
    """A copy of ``scenario`` holding the user's mesh file ``path`` (``scale`` to metres,
    default 1; ``density`` [kg/m^3], default ``objects.DEFAULT_DENSITY``; ``repair`` when it is
    not watertight) as an object of set ``user``, built on first use and cached under
    ``objects.user.DEFAULT_USER_ROOT``."""
    from objects import DEFAULT_DENSITY
    from objects.user import DEFAULT_USER_ROOT, UserMeshConfig, user_object

    density = DEFAULT_DENSITY if density is None else density
    record = user_object(path, DEFAULT_USER_ROOT,
                         UserMeshConfig(scale=scale or 1.0, density=density, repair=repair))
    LOGGER.info("own object %s: %.3f kg, extents %s m", record.name, record.mass,
                record.extents.round(3).tolist())
    obj = dataclasses.replace(scenario.object or ObjectConfig(), set="user", name=record.name,
                              root=str(DEFAULT_USER_ROOT.resolve()), density=density)
    return dataclasses.replace(scenario, object=obj)


def trial_context(scenario: Scenario, scenario_name: str, choice: ObjectChoice,
                  completer=None, hand=None) -> TrialContext:
    text = yaml_dump_typed(scenario)
    return TrialContext(scenario, scenario_name, scenario_hash(text), text, code_revision(),
                        choice.set, choice.name, choice.split, completer, hand)


def check_object(choice: ObjectChoice, scenario: Scenario) -> None:
    """Raise UnknownObjectError early for a mesh object that is not materialized."""
    if choice.set != "primitives":
        find_object(choice.name, scenario.object.resolved_root(), set_name=choice.set)
