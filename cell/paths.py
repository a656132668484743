"""Where the project's model files live and how Drake's parser finds them.

Models are referenced as ``package://multifingan_sdf/<folder>/<file>``; never through
Drake's remote ``drake_models`` package (which Drake would fetch from the network).
"""

from __future__ import annotations

from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
SDF_DIR = REPO_ROOT / "sdf"
SDF_PACKAGE = "multifingan_sdf"
DIRECTIVES_DIR = SDF_DIR / "directives"


def add_project_packages(parser) -> None:
    """Register ``sdf/package.xml`` with a ``pydrake.multibody.parsing.Parser``."""
    package_map = parser.package_map()
    if not package_map.Contains(SDF_PACKAGE):
        package_map.AddPackageXml(str(SDF_DIR / "package.xml"))


def package_uri(relative: str) -> str:
    """``package://`` URI of a file under ``sdf/``."""
    return f"package://{SDF_PACKAGE}/{relative}"


def load_directives(parser, names: tuple[str, ...]) -> list:
    """Process the named ``sdf/directives/*.dmd.yaml`` files into ``parser``'s plant.

    Returns the added models (``ModelInstanceInfo`` list). Raises ``FileNotFoundError`` naming
    the available directives when one is missing.
    """
    from pydrake.multibody.parsing import LoadModelDirectives, ProcessModelDirectives

    add_project_packages(parser)
    added = []
    for name in names:
        path = DIRECTIVES_DIR / name
        if not path.is_file():
            available = sorted(p.name for p in DIRECTIVES_DIR.glob("*.dmd.yaml"))
            raise FileNotFoundError(f"No directive file {name!r} in {DIRECTIVES_DIR}; "
                                    f"available: {available}")
        added.extend(ProcessModelDirectives(LoadModelDirectives(str(path)), parser))
    return added
