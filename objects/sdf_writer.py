"""SDFormat 1.9 files of the objects: one model, one body, both named after the object.

The body frame is the object frame: its origin is the centre of mass, so the ``<inertial>`` pose
is the identity. Mesh URIs are relative to the SDF file, so an object folder can be moved.
Collision meshes carry ``<drake:declare_convex/>`` (Drake then uses their convex hull directly).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

import numpy as np

__all__ = ["DRAKE_NAMESPACE", "mesh_object_sdf", "primitive_sdf", "write_sdf"]

DRAKE_NAMESPACE = "http://drake.mit.edu"
ET.register_namespace("drake", DRAKE_NAMESPACE)


def _sub(parent: ET.Element, tag: str, text: str | None = None, **attrib: str) -> ET.Element:
    element = ET.SubElement(parent, tag, attrib)
    if text is not None:
        element.text = text
    return element


def _model(name: str, mass: float, I_Cm: np.ndarray) -> tuple[ET.Element, ET.Element]:
    root = ET.Element("sdf", {"version": "1.9"})
    # Declared explicitly so that the namespace is present even without drake: elements.
    root.set("xmlns:drake", DRAKE_NAMESPACE)
    model = _sub(root, "model", name=name)
    link = _sub(model, "link", name=name)
    inertial = _sub(link, "inertial")
    _sub(inertial, "pose", "0 0 0 0 0 0")
    _sub(inertial, "mass", repr(float(mass)))
    inertia = _sub(inertial, "inertia")
    entries = {
        "ixx": (0, 0),
        "ixy": (0, 1),
        "ixz": (0, 2),
        "iyy": (1, 1),
        "iyz": (1, 2),
        "izz": (2, 2),
    }
    for tag, (i, j) in entries.items():
        _sub(inertia, tag, repr(float(I_Cm[i, j])))
    return root, link


def _to_text(root: ET.Element) -> str:
    ET.indent(root, space="  ")
    text = ET.tostring(root, encoding="unicode")
    # ElementTree adds its own xmlns:drake when a drake: element is used; keep a single one.
    declaration = f'xmlns:drake="{DRAKE_NAMESPACE}"'
    if text.count(declaration) > 1:
        head, rest = text.split(declaration, 1)
        text = head + declaration + rest.replace(" " + declaration, "", 1)
    return '<?xml version="1.0"?>\n' + text + "\n"


def mesh_object_sdf(
    name: str,
    mass: float,
    I_Cm: np.ndarray,
    visual_uri: str,
    collision_uris: Sequence[str],
) -> str:
    """SDF text: visual = the mesh, collisions = the convex pieces."""
    root, link = _model(name, mass, I_Cm)
    visual = _sub(link, "visual", name="visual")
    _sub(_sub(_sub(visual, "geometry"), "mesh"), "uri", visual_uri)
    for k, uri in enumerate(collision_uris):
        collision = _sub(link, "collision", name=f"collision_{k}")
        mesh = _sub(_sub(collision, "geometry"), "mesh")
        _sub(mesh, "uri", uri)
        _sub(mesh, f"{{{DRAKE_NAMESPACE}}}declare_convex")
    return _to_text(root)


def primitive_sdf(name: str, mass: float, I_Cm: np.ndarray, shape: str, dims: dict) -> str:
    """SDF text with the analytic ``shape`` (``box``, ``cylinder`` or ``sphere``).

    ``dims`` holds the SDFormat children, e.g. ``{"size": "0.05 0.05 0.05"}`` or
    ``{"radius": "0.03", "length": "0.1"}``.
    """
    root, link = _model(name, mass, I_Cm)
    for kind in ("visual", "collision"):
        element = _sub(link, kind, name=kind)
        geometry = _sub(_sub(element, "geometry"), shape)
        for tag, value in dims.items():
            _sub(geometry, tag, value)
    return _to_text(root)


def write_sdf(text: str, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path
