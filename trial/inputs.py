"""The apps' input checks, in one place: each runs before any model is loaded or any
simulation starts, and a bad input is an :class:`InputError` whose message says what to change;
``trial.cli.run_app`` turns it into exit code 2 with nothing logged and nothing moved.

The checks delegate to the layer that owns each fact: mesh units and watertightness to
``objects.user``, scenario files and names to ``station.scenario``, the object sets to the
manifest, grasp files to ``planner.grasp_io``; a grasp source's options are checked by the
source (``trial.grasp_sources.arguments``).
"""

from __future__ import annotations

import logging
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from trial.errors import TrialError

if TYPE_CHECKING:
    import trimesh

    from planner.grasp_io import GraspSet
    from station.scenario import Scenario

__all__ = [
    "EXIT_BAD_INPUT",
    "InputError",
    "check_camera",
    "check_completion",
    "check_grasp_file",
    "check_grasps_match",
    "check_mesh_options",
    "check_number",
    "check_object",
    "check_output",
    "check_scenario",
    "check_user_mesh",
]

_log = logging.getLogger(__name__)

EXIT_BAD_INPUT = 2
"""Exit status of an app given bad input (argparse's as well)."""


class InputError(TrialError):
    """An app's input is wrong; the message names the option and what to change."""


def check_number(option: str, value, minimum=None, maximum=None, *, integer: bool = False,
                 exclusive_minimum: bool = False):
    """``value`` (None passes: the default applies) within [minimum, maximum] (``exclusive_
    minimum``: > minimum), finite, whole when ``integer``; returns it."""
    if value is None:
        return None
    if not np.isfinite(value) or (integer and int(value) != value):
        raise InputError(f"{option} must be a {'whole ' if integer else ''}number, got {value}")
    low_ok = minimum is None or (value > minimum if exclusive_minimum else value >= minimum)
    if not low_ok or (maximum is not None and value > maximum):
        bound = []
        if minimum is not None:
            bound.append(f"{'>' if exclusive_minimum else '>='} {minimum}")
        if maximum is not None:
            bound.append(f"<= {maximum}")
        raise InputError(f"{option} must be {' and '.join(bound)}, got {value}")
    return value


def check_scenario(specs: str | list[str], camera: str | None = None) -> Scenario:
    """The scenario of ``specs`` (names and YAML files, merged in order:
    ``station.scenario.load_scenarios``); with ``camera``, that camera must be in it."""
    from station.scenario import ScenarioError, load_scenarios
    try:
        scenario = load_scenarios(specs)
    except ScenarioError as error:
        raise InputError(f"--scenario: {error}") from error
    if camera is not None:
        check_camera(scenario, camera)
    return scenario


def check_camera(scenario: Scenario, camera: str) -> None:
    if camera not in scenario.cameras:
        names = ", ".join(sorted(scenario.cameras)) or "none"
        raise InputError(f"--camera {camera!r} is not a camera of the scenario (it has: "
                         f"{names})")


def check_user_mesh(path: str | Path, scale: float = 1.0, repair: bool = False
                    ) -> trimesh.Trimesh:
    """The user's mesh file, read, scaled, its size that of a graspable object in metres, and
    watertight (or repaired with ``repair``)."""
    from objects.errors import ObjectsError
    from objects.user import read_user_mesh
    try:
        return read_user_mesh(path, scale, repair)[0]
    except ObjectsError as error:
        raise InputError(str(error)) from error


def check_mesh_options(obj: str | None, scale: float | None = None,
                       density: float | None = None, repair: bool = False) -> bool:
    """Whether ``obj`` (an app's ``--object``) names a mesh file of the user's rather than an
    object; ``--scale`` and ``--density`` must then be > 0, and they and ``--repair`` are only
    for such a file (the mesh itself: :func:`check_user_mesh`)."""
    from objects.user import is_mesh_path
    check_number("--scale", scale, 0, exclusive_minimum=True)
    check_number("--density", density, 0, exclusive_minimum=True)
    mesh_file = obj is not None and is_mesh_path(obj)
    for option, given in (("--scale", scale is not None), ("--density", density is not None),
                          ("--repair", repair)):
        if given and not mesh_file:
            raise InputError(f"{option} is for a mesh file of your own given with --object "
                             "FILE; this run grasps a known object")
    return mesh_file


def check_object(name: str, object_set: str, split: str | None, root: str | Path) -> None:
    """``name`` (or ``random``) is an object of ``object_set``/``split`` under ``root``; the
    message lists what there is, or the command that makes the sets."""
    from objects.errors import ObjectsError
    from trial.setup import OBJECT_SETS, SPLITS, object_names
    if object_set not in OBJECT_SETS:
        raise InputError(f"--set {object_set!r} is not an object set; valid: "
                         f"{', '.join(OBJECT_SETS)}")
    if split is not None and split not in SPLITS:
        raise InputError(f"--split {split!r} is not a split; valid: {', '.join(SPLITS)}")
    try:
        names = object_names(object_set, split, root)
    except ObjectsError as error:
        raise InputError(f"--objects-root {root}: {error} (run `make objects` to build the "
                         "object sets)") from error
    if not names:
        raise InputError(f"no {object_set} objects{f' in split {split}' if split else ''} under "
                         f"{root}; run `make objects` (or pass --objects-root)")
    if name not in (None, "random") and name not in names:
        others = object_names(object_set, None, root)
        where = f" (it is in the set, not in split {split})" if name in others else ""
        shown = ", ".join(names[:12]) + (", ..." if len(names) > 12 else "")
        raise InputError(f"unknown object {name!r}: not a {object_set} object"
                         f"{f' of split {split}' if split else ''}{where}; valid: {shown}")


def check_completion(method: str | None, checkpoint: str | Path | None = None):
    """The shape completer ``method`` (None: the default) loaded, its checkpoint with it."""
    from models.errors import ModelsError
    from models.shape_completion import DEFAULT_COMPLETION, make_completer
    method = method or DEFAULT_COMPLETION
    if checkpoint is not None and method != "network":
        raise InputError(f"--completion-checkpoint is for the network completion, not "
                         f"{method!r}")
    if checkpoint is not None and not Path(checkpoint).is_file():
        raise InputError(f"--completion-checkpoint {checkpoint} does not exist")
    try:
        return make_completer(method, checkpoint)
    except (ModelsError, OSError, RuntimeError) as error:
        raise InputError(f"--completion {method}: {error}") from error


def check_grasp_file(path: str | Path) -> GraspSet:
    from planner.errors import PlannerError
    from planner.grasp_io import load_grasps
    try:
        return load_grasps(path)
    except PlannerError as error:
        raise InputError(f"--grasps: {error}") from error


MAX_PALM_DISTANCE = 0.3
"""[m] farthest a grasp's palm may be from the object's centre: the Barrett's fingers reach
~ 0.15 m past the palm, so a grasp farther away cannot touch the object (a file for another
object, or in other units)."""


def check_grasps_match(grasps: GraspSet, name: str, mesh: trimesh.Trimesh,
                       any_object: bool = False) -> None:
    """The grasp file was made for this object: its recorded name is ``name`` (unless
    ``any_object``) and its palms lie within reach of the mesh."""
    recorded = (grasps.object or {}).get("name")
    if recorded and recorded != name and not any_object:
        raise InputError(f"the grasps were made for object {recorded!r}, not {name!r}; pass "
                         f"--object {recorded} (or --any-object to evaluate them anyway)")
    X, _ = grasps.arrays()
    if len(X) == 0:
        raise InputError("the grasp file holds no grasps")
    centre = np.asarray(mesh.bounds).mean(axis=0)
    reach = MAX_PALM_DISTANCE + 0.5 * float(np.max(mesh.extents))
    far = np.linalg.norm(X[:, :3, 3] - centre, axis=1) > reach
    if np.all(far):
        raise InputError(f"every grasp's palm is more than {reach:.2f} m from the object's "
                         "centre: the file is for another object or frame")
    if np.any(far):
        _log.warning("%d of %d grasps have the palm out of reach of the object", int(far.sum()),
                     len(far))


def check_output(option: str, path: str | Path) -> Path:
    """``path`` can be written: not a directory, its parent a directory or creatable."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{option} {path} is a directory; give a file name")
    parent = path.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise InputError(f"{option} {path}: {parent} is not a directory")
    if parent != path.parent or not path.exists():
        # What will be created (the missing folders, the file) must be creatable in the
        # nearest existing folder: tried there with a folder of its own, removed at once.
        import tempfile
        try:
            tempfile.TemporaryDirectory(dir=parent).cleanup()
        except OSError as error:
            raise InputError(f"{option} {path}: cannot create anything in {parent} "
                             f"({error.strerror or error})") from error
    elif not os.access(path, os.W_OK):
        raise InputError(f"{option} {path} is not writable")
    return path
