"""The cell in Drake: model paths and generators, object sets; later the scenario, the simulated
twin, the hardware interface and perception (see DESIGN.md).

Importing this package does not import pydrake; submodules that need it import it themselves.
"""

from station.errors import StationError
from station.paths import (
    DIRECTIVES_DIR,
    REPO_ROOT,
    SDF_DIR,
    SDF_PACKAGE,
    add_project_packages,
    load_directives,
    package_uri,
)

__all__ = [
    "DIRECTIVES_DIR",
    "REPO_ROOT",
    "SDF_DIR",
    "SDF_PACKAGE",
    "StationError",
    "add_project_packages",
    "load_directives",
    "package_uri",
]
