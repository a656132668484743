"""Small SDFormat text builders shared by the model generators.

Every function returns a string of SDFormat 1.9 XML. Poses are ``(x, y, z, roll, pitch, yaw)``
in metres and radians, expressed in the element's parent frame (SDFormat's default). The
generators compose these strings; they do not parse SDF.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

DRAKE_NS = "http://drake.mit.edu"

Pose = Sequence[float]


def fmt(value: float) -> str:
    """Format a float with enough digits to round-trip (repr), without '-0'."""
    value = float(value)
    if value == 0.0:
        return "0"
    return repr(value)


def pose(p: Pose, relative_to: str | None = None) -> str:
    attr = f' relative_to="{relative_to}"' if relative_to else ""
    return f"<pose{attr}>{' '.join(fmt(v) for v in p)}</pose>"


@dataclass(frozen=True)
class Inertia:
    """Mass [kg], centre of mass [m] in the link frame and rotational inertia [kg m^2] about it."""

    mass: float
    com: tuple[float, float, float]
    ixx: float
    iyy: float
    izz: float
    ixy: float = 0.0
    ixz: float = 0.0
    iyz: float = 0.0

    def xml(self) -> str:
        return (
            f"<inertial>{pose((*self.com, 0, 0, 0))}<mass>{fmt(self.mass)}</mass><inertia>"
            f"<ixx>{fmt(self.ixx)}</ixx><ixy>{fmt(self.ixy)}</ixy><ixz>{fmt(self.ixz)}</ixz>"
            f"<iyy>{fmt(self.iyy)}</iyy><iyz>{fmt(self.iyz)}</iyz><izz>{fmt(self.izz)}</izz>"
            "</inertia></inertial>"
        )


def box_inertia(mass: float, size: Sequence[float], com: Sequence[float]) -> Inertia:
    """Solid box of uniform density, axes aligned with the link frame."""
    x, y, z = (float(s) for s in size)
    k = mass / 12.0
    return Inertia(mass, tuple(com), k * (y * y + z * z), k * (x * x + z * z), k * (x * x + y * y))


def cylinder_inertia(mass: float, radius: float, length: float, com: Sequence[float]) -> Inertia:
    """Solid cylinder of uniform density with its axis along the link's z."""
    r2, l2 = radius * radius, length * length
    i_perp = mass * (3 * r2 + l2) / 12.0
    return Inertia(mass, tuple(com), i_perp, i_perp, mass * r2 / 2.0)


def box(size: Sequence[float]) -> str:
    return f"<box><size>{' '.join(fmt(s) for s in size)}</size></box>"


def cylinder(radius: float, length: float) -> str:
    return f"<cylinder><radius>{fmt(radius)}</radius><length>{fmt(length)}</length></cylinder>"


def capsule(radius: float, length: float) -> str:
    """Capsule along the geometry frame's z; ``length`` is the cylindrical part only."""
    return f"<capsule><radius>{fmt(radius)}</radius><length>{fmt(length)}</length></capsule>"


def mesh(uri: str, convex: bool = False) -> str:
    tag = "<drake:declare_convex/>" if convex else ""
    return f"<mesh><uri>{uri}</uri>{tag}</mesh>"


def collision(name: str, geometry: str, p: Pose = (0, 0, 0, 0, 0, 0)) -> str:
    return f'<collision name="{name}">{pose(p)}<geometry>{geometry}</geometry></collision>'


def visual(name: str, geometry: str, rgba: Sequence[float], p: Pose = (0, 0, 0, 0, 0, 0)) -> str:
    color = " ".join(fmt(c) for c in rgba)
    return (
        f'<visual name="{name}">{pose(p)}<geometry>{geometry}</geometry>'
        f"<material><diffuse>{color}</diffuse></material></visual>"
    )


def link(name: str, inertia: Inertia | None, body: Sequence[str], p: Pose | None = None,
         relative_to: str | None = None) -> str:
    parts = [f'<link name="{name}">']
    if p is not None:
        parts.append(pose(p, relative_to))
    if inertia is not None:
        parts.append(inertia.xml())
    parts.extend(body)
    parts.append("</link>")
    return "".join(parts)


@dataclass(frozen=True)
class JointLimits:
    """Position limits [rad], velocity [rad/s] and effort [N m] of a revolute joint."""

    lower: float
    upper: float
    velocity: float
    effort: float
    damping: float = 0.0


def revolute_joint(name: str, parent: str, child: str, axis: Sequence[float],
                   limits: JointLimits, mimic: tuple[str, float, float] | None = None) -> str:
    """Revolute joint whose frame coincides with the child link frame (SDFormat default)."""
    mimic_xml = ""
    if mimic is not None:
        joint, multiplier, offset = mimic
        mimic_xml = (
            f'<drake:mimic joint="{joint}" multiplier="{fmt(multiplier)}" offset="{fmt(offset)}"/>'
        )
    xyz = " ".join(fmt(a) for a in axis)
    return (
        f'<joint name="{name}" type="revolute"><parent>{parent}</parent><child>{child}</child>'
        f"<axis><xyz>{xyz}</xyz><limit><lower>{fmt(limits.lower)}</lower>"
        f"<upper>{fmt(limits.upper)}</upper><effort>{fmt(limits.effort)}</effort>"
        f"<velocity>{fmt(limits.velocity)}</velocity></limit>"
        f"<dynamics><damping>{fmt(limits.damping)}</damping></dynamics></axis>"
        f"{mimic_xml}</joint>"
    )


def fixed_joint(name: str, parent: str, child: str) -> str:
    return (f'<joint name="{name}" type="fixed"><parent>{parent}</parent>'
            f"<child>{child}</child></joint>")


def frame(name: str, attached_to: str, p: Pose) -> str:
    return f'<frame name="{name}" attached_to="{attached_to}">{pose(p)}</frame>'


def filter_group_xml(name: str, members: tuple[str, ...]) -> str:
    """A Drake collision filter group whose members never collide with each other."""
    inner = "".join(f"<drake:member>{m}</drake:member>" for m in members)
    return (f'<drake:collision_filter_group name="{name}">{inner}'
            f"<drake:ignored_collision_filter_group>{name}</drake:ignored_collision_filter_group>"
            "</drake:collision_filter_group>")


def model_document(name: str, body: Sequence[str], static: bool = False,
                   header_comment: str = "") -> str:
    """A complete SDF document with one model; pretty-printed for reading and diffs."""
    from xml.dom import minidom

    static_xml = "<static>true</static>" if static else ""
    raw = (
        f'<sdf version="1.9" xmlns:drake="{DRAKE_NS}"><model name="{name}">{static_xml}'
        + "".join(body)
        + "</model></sdf>"
    )
    pretty = minidom.parseString(raw).toprettyxml(indent="  ")
    lines = [ln for ln in pretty.splitlines() if ln.strip()]
    comment = f"<!-- {header_comment} -->" if header_comment else ""
    if comment:
        lines.insert(1, comment)
    return "\n".join(lines) + "\n"
