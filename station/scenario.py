"""The typed ``Scenario``: everything that defines one station, loaded from YAML.

``load_scenario(name)`` reads ``station/scenarios/*.scenarios.yaml`` (each file maps scenario
names to overrides of the defaults below); ``load_scenario(data=..., name=...)`` reads inline
YAML; ``load_scenarios(["default", "my_camera.scenario.yaml"])`` merges a user's files over a
named scenario, in order (what the apps' ``--scenario`` takes). Loading uses
``pydrake.common.yaml.yaml_load_typed``: an unknown key is an error that names it. A map given
in a named scenario (``cameras``, ``model_drivers``, ``lcm_buses``) replaces the default map; in
a file merged after the first, it adds or replaces entries by key; a nested struct overrides
only the fields it names.

Units: metres, radians, seconds, newtons; angles in YAML ``!Rpy {deg: [...]}`` are degrees.
"""


import dataclasses
import typing
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.common.schema import Rotation, Transform
from pydrake.common.yaml import yaml_load_file, yaml_load_typed
from pydrake.lcm import DrakeLcmParams
from pydrake.multibody.parsing import AddDirectives, AddModel, AddWeld, ModelDirective
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import SimulatorConfig
from pydrake.systems.sensors import CameraConfig
from pydrake.visualization import VisualizationConfig

from cell.barrett import HAND_MODEL, PAD_FRICTION
from cell.d435 import D435_BASELINE_M, D435_DEPTH_UNIT_M, D435_SUBPIXEL_RMS_PX, d435_depth_focal_px
from cell.panda import PANDA_MODEL
from cell.paths import REPO_ROOT, package_uri
from station.drivers_config import BarrettHandDriver, PandaDriver
from station.errors import StationError

__all__ = [
    "SCENARIOS_DIR",
    "BoardConfig",
    "ContactModelConfig",
    "DepthNoiseConfig",
    "DepthNoiseConfigError",
    "ObjectConfig",
    "RandomPlacement",
    "RealSenseSelection",
    "Scenario",
    "ScenarioError",
    "d435_camera_config",
    "load_scenario",
    "load_scenarios",
    "scenario_names",
]

SCENARIOS_DIR = Path(__file__).resolve().parent / "scenarios"


class ScenarioError(StationError):
    """A scenario could not be loaded or is inconsistent; the message says what and where."""


@dataclass
class RandomPlacement:
    """Object placed upright at a random position on the table top (seeded)."""

    seed: int = 0
    x: list[float] = field(default_factory=lambda: [0.55, 0.68])
    """Range [m] of the object's x in world (clear of the board, which ends at x = 0.49)."""
    y: list[float] = field(default_factory=lambda: [-0.05, 0.20])
    """Range [m] of the object's y in world."""
    random_yaw: bool = True
    """Draw the yaw uniformly in [-pi, pi) (else 0)."""


@dataclass
class RealSenseSelection:
    """Which RealSense feeds a camera's ports on the hardware station: a device by ``serial``
    (None: the only one connected) or a ``recording`` (.db3) for dry runs."""

    serial: typing.Optional[str] = None  # noqa: UP045 (Drake's YAML reads typing.Optional)
    recording: typing.Optional[str] = None  # noqa: UP045


@dataclass
class ObjectConfig:
    """The object on the table. ``primitives`` are built from their analytic spec (no files
    needed); ``ycb`` and ``egad`` are read from ``root`` (see objects/README.md)."""

    set: str = "primitives"
    name: str = "cylinder_r3_h15"
    root: str = "data/objects"
    """Object-set root, relative to the repository root unless absolute (not for primitives)."""
    X_WO: Transform = field(default_factory=lambda: Transform(translation=[0.55, 0.05, 0.075]))
    """Pose of the object frame (centre of mass) in world; unused with ``random_on_table``."""
    random_on_table: RandomPlacement | None = None
    table_z: float = 0.0
    """Height [m] of the table top in world (the Panda base stands on it)."""
    density: float = 800.0
    """[kg/m^3] of primitives (objects.DEFAULT_DENSITY)."""

    def resolved_root(self) -> Path:
        root = Path(self.root)
        return root if root.is_absolute() else REPO_ROOT / root


@dataclass
class BoardConfig:
    """The ChArUco board (``sdf/charuco_board``, spec ``cell.board.DEFAULT_BOARD``)."""

    add: bool = True
    X_WB: Transform = field(default_factory=lambda: Transform(
        translation=[0.2, 0.0, 0.005],
        rotation=Rotation(value=Rotation.Rpy(deg=[180.0, 0.0, 0.0]))))
    """Pose of the board frame (pattern corner, +z into the board) in world: lying on the table,
    printed face up, covering x 0.20..0.48 m, y -0.20..0.00 m."""


@dataclass
class ContactModelConfig:
    """Contact parameters applied to the collision geometry after parsing (the model files carry
    none). Used by ``contact_model`` ``hydroelastic_with_fallback`` (compliant hand links and
    object) or ``point`` (the hydroelastic values are ignored)."""

    mu_grasp: float = PAD_FRICTION
    """Coulomb friction (static = dynamic) of the hand links and the object
    (``cell.barrett.PAD_FRICTION``); contact pairs combine mu as 2 mu1 mu2 / (mu1 + mu2), so a
    hand-object pair has this value. The trial evaluates, ranks and anneals grasps with it."""
    mu_environment: float = 0.5
    """Friction of every other geometry (table, arm, board)."""
    hydroelastic_modulus_hand: float = 5.0e6
    """[Pa] compliant finger pads / palm."""
    hydroelastic_modulus_object: float = 1.0e7
    """[Pa] compliant object (stiff plastic-like, softened for simulation speed)."""
    hunt_crossley_dissipation: float = 5.0
    """[s/m] of the compliant geometries."""
    resolution_hint: float = 0.01
    """[m] tessellation of compliant cylinders and spheres."""
    rigid_hydroelastic_table: bool = True
    """The table top is rigid hydroelastic, so the compliant object rests on it with a pressure
    field over the contact patch. Without it the pair falls back to point contact, one point
    per pair: a box lying on the table rattled between its corners and spun on the spot
    (measured: 21 deg/s of yaw, still after 6 s)."""


class DepthNoiseConfigError(StationError):
    """A depth-noise setting is out of its range."""


@dataclass
class DepthNoiseConfig:
    """Depth noise of the simulated D435 (scenario key ``depth_noise``, applied by
    ``station.twin.depth_noise``); ``enabled: false`` gives the renderer's exact depth."""

    enabled: bool = True
    subpixel_rms_px: float = D435_SUBPIXEL_RMS_PX
    """RMS disparity error [px]."""
    baseline_m: float = D435_BASELINE_M
    focal_px: float = d435_depth_focal_px()
    """Focal length of the depth imager [px] (848 x 480 stream)."""
    correlation_px: float = 1.5
    """Standard deviation of the Gaussian that correlates the error between pixels [px]."""
    edge_jump_m: float = 0.01
    """Depth difference to a 4-neighbour that marks a depth edge [m]."""
    edge_dropout: float = 0.5
    """Probability that a depth-edge pixel has no data."""
    edge_width_px: int = 1
    """Width of the band around a depth edge that may drop out [px]."""
    dropout: float = 0.002
    """Fraction of the remaining valid pixels with no data."""
    quantum_m: float = D435_DEPTH_UNIT_M
    """Depth step [m] (0: no quantisation)."""
    seed: int = 0

    def validate(self) -> "DepthNoiseConfig":
        for name in ("subpixel_rms_px", "correlation_px", "edge_jump_m", "quantum_m"):
            if not getattr(self, name) >= 0.0:
                raise DepthNoiseConfigError(f"depth_noise.{name} must be >= 0, got "
                                            f"{getattr(self, name)}")
        for name in ("baseline_m", "focal_px"):
            if not getattr(self, name) > 0.0:
                raise DepthNoiseConfigError(f"depth_noise.{name} must be > 0, got "
                                            f"{getattr(self, name)}")
        for name in ("edge_dropout", "dropout"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise DepthNoiseConfigError(f"depth_noise.{name} is a probability in [0, 1], "
                                            f"got {getattr(self, name)}")
        if self.edge_width_px < 0:
            raise DepthNoiseConfigError(f"depth_noise.edge_width_px must be >= 0, got "
                                        f"{self.edge_width_px}")
        return self


def d435_camera_config(name: str = "camera0") -> CameraConfig:
    """RealSense D435 colour stream at 640x480 (fx = fy = 615 px, centred principal point) with
    depth aligned to it (range 0.1-3 m) and labels, mounted at ``d435::d435_color_optical_frame``,
    nominally 10 Hz, rendered by VTK when its ports are read (``station.twin.cameras``)."""
    return CameraConfig(
        name=name, width=640, height=480, focal=CameraConfig.FocalLength(x=615.0, y=615.0),
        clipping_near=0.01, clipping_far=10.0, z_near=0.1, z_far=3.0,
        X_PB=Transform(base_frame="d435::d435_color_optical_frame"),
        renderer_name="vtk", renderer_class="RenderEngineVtk", fps=10.0,
        rgb=True, depth=True, label=True, lcm_bus="default")


def _default_directives() -> list[ModelDirective]:
    camera_pose = Transform(translation=[0.55, -0.6, 0.6],
                            rotation=Rotation(value=Rotation.Rpy(deg=[0.0, 45.0, 90.0])))
    return [
        ModelDirective(add_directives=AddDirectives(
            file=package_uri("directives/panda_bh282_torqueswitch_table.dmd.yaml"))),
        ModelDirective(add_model=AddModel(name="d435", file=package_uri("d435/d435.sdf"))),
        ModelDirective(add_weld=AddWeld(parent="world", child="d435::d435_link",
                                        X_PC=camera_pose)),
    ]


def _default_plant_config() -> MultibodyPlantConfig:
    """4 ms SAP steps with hydroelastic contact: SAP is stable at this step for the stiff PD
    joints and the compliant grasp contacts, and it halves the cost of 2 ms (the grasp outcomes
    of a fixed set of ten test-split trials were the same at both; docs/architecture.md)."""
    return MultibodyPlantConfig(time_step=0.004, discrete_contact_approximation="sap",
                                contact_model="hydroelastic_with_fallback")


@dataclass
class Scenario:
    """One station: the robot cell, the simulation settings and the drivers."""

    random_seed: int = 0
    """Seed of the simulator's random context (random placement has its own seed)."""
    directives: list[ModelDirective] = field(default_factory=_default_directives)
    """Model directives: Panda + adapter + BH8-282 (TorqueSwitch variant) on the table, and the
    D435 body welded at 45 degrees looking at (0.55, 0, 0)."""
    plant_config: MultibodyPlantConfig = field(default_factory=_default_plant_config)
    """Time step [s], contact model and discrete solver (SAP needed by the coupler constraints)."""
    simulator_config: SimulatorConfig = field(default_factory=SimulatorConfig)
    contact: ContactModelConfig = field(default_factory=ContactModelConfig)
    model_drivers: dict[str, PandaDriver | BarrettHandDriver] = field(
        default_factory=lambda: {PANDA_MODEL: PandaDriver(), HAND_MODEL: BarrettHandDriver()})
    """Driver per model instance name (YAML tags ``!PandaDriver``, ``!BarrettHandDriver``)."""
    cameras: dict[str, CameraConfig] = field(
        default_factory=lambda: {"camera0": d435_camera_config("camera0")})
    """Cameras by port prefix; each config's ``name`` must equal its key."""
    depth_noise: DepthNoiseConfig = field(default_factory=DepthNoiseConfig)
    """D435 depth noise on every simulated depth image (``enabled: false``: exact depth)."""
    board: BoardConfig = field(default_factory=BoardConfig)
    object: ObjectConfig | None = field(default_factory=ObjectConfig)
    realsense: dict[str, RealSenseSelection] = field(default_factory=dict)
    """Hardware: the RealSense of each camera (keys of ``cameras``); the apps'
    ``--camera-serial`` / ``--recording`` override it. Unused by the twin."""
    lcm_buses: dict[str, DrakeLcmParams] = field(
        default_factory=lambda: {"default": DrakeLcmParams(lcm_url="memq://null")})
    """LCM buses of the hardware interface (unused by the simulated twin)."""
    visualization: VisualizationConfig = field(
        default_factory=lambda: VisualizationConfig(publish_proximity=False,
                                                    publish_inertia=False))
    """Meshcat visualization (used only when ``MakeStation`` gets a Meshcat)."""

    def validate(self) -> "Scenario":
        """Raise :class:`ScenarioError` on inconsistent fields; returns ``self``."""
        if self.plant_config.time_step <= 0.0:
            raise ScenarioError("plant_config.time_step must be > 0 s (discrete plant needed)")
        approx = self.plant_config.discrete_contact_approximation
        if approx not in ("sap", "similar", "lagged"):
            raise ScenarioError(f"plant_config.discrete_contact_approximation {approx!r}: the "
                                "hand's coupler constraints need a SAP-solved approximation; "
                                "valid: 'sap', 'similar', 'lagged'")
        for key, camera in self.cameras.items():
            if camera.name != key:
                raise ScenarioError(f"cameras[{key!r}].name is {camera.name!r}; it must equal "
                                    "its key (the port prefix)")
        try:
            self.depth_noise.validate()
        except StationError as exc:
            raise ScenarioError(str(exc)) from exc
        kinds = [type(d).__name__ for d in self.model_drivers.values()]
        for kind in ("PandaDriver", "BarrettHandDriver"):
            if kinds.count(kind) != 1:
                raise ScenarioError(f"model_drivers needs exactly one {kind}, got {kinds}")
        if self.object is not None and self.object.random_on_table is not None:
            placement = self.object.random_on_table
            for axis in ("x", "y"):
                bounds = getattr(placement, axis)
                if len(bounds) != 2 or not bounds[0] <= bounds[1]:
                    raise ScenarioError(f"object.random_on_table.{axis} must be [min, max] [m], "
                                        f"got {bounds}")
        return self

    def replace(self, **changes) -> "Scenario":
        return dataclasses.replace(self, **changes)


def _scenario_files() -> list[Path]:
    return sorted(SCENARIOS_DIR.glob("*.scenarios.yaml"))


def scenario_names() -> dict[str, Path]:
    """Every named scenario and the file defining it."""
    names: dict[str, Path] = {}
    for path in _scenario_files():
        for name in yaml_load_file(str(path)) or {}:
            if name in names:
                raise ScenarioError(f"scenario {name!r} is defined in {names[name]} and {path}")
            names[name] = path
    return names


def load_scenario(name: str | None = None, *, data: str | None = None,
                  filename: str | Path | None = None) -> Scenario:
    """Load scenario ``name`` from ``data`` (inline YAML), ``filename`` or the named scenario
    files; with neither ``data`` nor ``filename`` and no ``name``, the defaults (``Scenario()``).

    Raises ScenarioError naming the unknown key, the bad value or the valid scenario names.
    """
    if data is None and filename is None:
        if name is None:
            return Scenario().validate()
        known = scenario_names()
        if name not in known:
            raise ScenarioError(f"unknown scenario {name!r}; valid: {', '.join(sorted(known))}")
        filename = known[name]
    source = "inline YAML" if data is not None else str(filename)
    try:
        scenario = yaml_load_typed(
            schema=Scenario, data=data, filename=None if filename is None else str(filename),
            child_name=name, defaults=Scenario(), retain_map_defaults=False)
    except (RuntimeError, ValueError, TypeError, KeyError) as error:
        where = f"scenario {name!r} in {source}" if name else source
        raise ScenarioError(f"{where}: {error}") from error
    return scenario.validate()


def transform_matrix(transform: Transform) -> np.ndarray:
    """4x4 homogeneous matrix of a deterministic schema ``Transform``."""
    return transform.GetDeterministicValue().GetAsMatrix4()


def _split_file_spec(spec: str) -> tuple[Path, str | None] | None:
    """(file, scenario name or None) when ``spec`` names a YAML file, else None (a name)."""
    path, _, name = spec.rpartition(":") if ":" in spec and not Path(spec).exists() else \
        (spec, "", "")
    if path.endswith((".yaml", ".yml")) or "/" in path or Path(path).is_file():
        return Path(path), name or None
    return None


def _check_fragment_keys(path: Path, top: dict, fields: set[str]) -> None:
    """Raise ScenarioError for a file's top-level key that is no scenario field where the file
    is a fragment of fields (some top-level key is a field, a key is close to a field's name,
    or a value is no map, as a named scenario's is), naming the closest fields."""
    import difflib

    unknown = sorted(set(top) - fields)
    close = {key: difflib.get_close_matches(key, sorted(fields)) for key in unknown}
    named = all(not value or isinstance(value, dict) for value in top.values()) and not any(
        close.values())  # a misspelt field reads as a scenario's name otherwise
    if set(top) & fields or not named:
        hints = "; ".join(f"{key!r} (did you mean {' or '.join(close[key])}?)" if close[key]
                          else repr(key) for key in unknown)
        raise ScenarioError(f"scenario file {path}: unknown top-level key {hints}; the fields "
                            f"are {', '.join(sorted(fields))}")


def load_scenarios(specs: str | list[str]) -> Scenario:
    """The scenario of one or more ``specs`` merged in order: the first a scenario name, a YAML
    file or ``FILE:NAME`` (a named scenario in the user's own file); each later one a YAML file
    that overrides the result field by field, its maps (``cameras``, ``model_drivers``,
    ``lcm_buses``) adding or replacing entries by key, so ``["default",
    "results/calibration/camera_pose.scenario.yaml"]`` is the default cell with the calibrated
    camera. A file's top level is either scenario fields (a fragment, as the calibration writes)
    or named scenarios (then it holds exactly one, or is given as ``FILE:NAME``).

    Raises ScenarioError naming the spec that failed: an unknown name (with the valid ones), a
    missing or unreadable file, an unknown key."""
    if isinstance(specs, str):
        specs = [specs]
    if not specs:
        raise ScenarioError("no scenario given; name one (e.g. default) or a YAML file")
    fields = {f.name for f in dataclasses.fields(Scenario)}
    scenario: Scenario | None = None
    for spec in map(str, specs):
        file_spec = _split_file_spec(spec)
        if file_spec is None:
            if scenario is not None:
                raise ScenarioError(f"scenario {spec!r}: a scenario name comes first; what "
                                    "follows it are YAML files that override it")
            scenario = load_scenario(spec)
            continue
        path, name = file_spec
        if not path.is_file():
            raise ScenarioError(f"scenario file {path} does not exist (a scenario is a name, "
                                f"one of {', '.join(sorted(scenario_names()))}, or a YAML file)")
        try:
            top = yaml_load_file(str(path)) or {}
        except RuntimeError as error:
            raise ScenarioError(f"scenario file {path} is not readable YAML: {error}") from error
        if not isinstance(top, dict):
            raise ScenarioError(f"scenario file {path}: its top level must be a map of scenario "
                                "fields or of named scenarios")
        if name is None and top and not set(top) <= fields:
            _check_fragment_keys(path, top, fields)
            if len(top) != 1:
                raise ScenarioError(f"scenario file {path} holds scenarios "
                                    f"{', '.join(sorted(top))}; pick one as {path}:NAME")
            name = next(iter(top))
        if name is not None and name not in top:
            raise ScenarioError(f"scenario file {path} has no scenario {name!r}; it has "
                                f"{', '.join(sorted(top)) or 'none'}")
        try:
            scenario = yaml_load_typed(schema=Scenario, filename=str(path), child_name=name,
                                       defaults=scenario or Scenario(),
                                       retain_map_defaults=scenario is not None)
        except (RuntimeError, ValueError, TypeError, KeyError) as error:
            raise ScenarioError(f"scenario file {path}: {error}") from error
        scenario.validate()
    return scenario
