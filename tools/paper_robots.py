"""Build-time generator of the shipped URDFs: DH tables to URDF, the paper's robots.

The paper's 6R and its regional 3R structure (docs/design.md §4) are written from their DH
tables to ``robots/sixr.urdf`` and ``robots/spatial3r.urdf``; the package only reads them.

Classical (Spong) convention: A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i). Link ``link{i}`` is the
frame just after joint i rotates (origin of DH frame i-1), joint i+1 sits at A_i in it, and the
fixed tip link (``wrist``) sits at A_n, the origin of DH frame n.

Regenerate the shipped files with ``python tools/paper_robots.py robots/``
(``tests/model/test_paper_robots.py`` checks that they match byte for byte).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yourdfpy

__all__ = ["DHRow", "SIXR_DH", "SPATIAL3R_DH", "dh_to_urdf", "write_paper_robots"]


@dataclass(frozen=True)
class DHRow:
    """One row of a classical DH table: offsets ``d``, ``a`` [m] and twist ``alpha`` [rad]."""

    d: float
    a: float
    alpha: float


#: The paper's 6R (Fig. 1, docs/design.md §4): l0 = 1, d2 = 0.25, l1 = 1.2, l2 = 1.5.
SIXR_DH = (
    DHRow(1.0, 0.0, np.pi / 2),
    DHRow(0.25, 1.2, 0.0),
    DHRow(0.0, 1.5, np.pi / 2),
    DHRow(0.0, 0.0, -np.pi / 2),
    DHRow(0.0, 0.0, np.pi / 2),
    DHRow(0.0, 0.0, 0.0),
)

#: The 6R's regional structure theta1-theta3; its tip is the wrist center.
SPATIAL3R_DH = SIXR_DH[:3]

_GREY = yourdfpy.Material(name="grey", color=yourdfpy.Color(rgba=np.array([0.6, 0.6, 0.65, 1.0])))
_ORANGE = yourdfpy.Material(
    name="orange", color=yourdfpy.Color(rgba=np.array([0.9, 0.5, 0.1, 1.0]))
)


def _dh_transform(row: DHRow) -> np.ndarray:
    """Tz(d) Tx(a) Rx(alpha): the fixed part of A_i, after the joint rotation."""
    c, s = np.cos(row.alpha), np.sin(row.alpha)
    return np.array([[1, 0, 0, row.a], [0, c, -s, 0], [0, s, c, row.d], [0, 0, 0, 1.0]])


def _clean(matrix: np.ndarray) -> np.ndarray:
    """Round away float noise (6e-17) so that the written file is stable."""
    out = np.round(matrix, 12)
    out[out == 0.0] = 0.0
    return out


def _translation(xyz) -> np.ndarray:
    """A homogeneous translation [m]."""
    out = np.eye(4)
    out[:3, 3] = xyz
    return out


def _segment_visual(start: np.ndarray, end: np.ndarray, radius: float) -> yourdfpy.Visual | None:
    """A cylinder from ``start`` to ``end`` (link frame), or None when they coincide."""
    axis = end - start
    length = float(np.linalg.norm(axis))
    if length < 1e-9:
        return None
    z = axis / length
    helper = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    origin = np.eye(4)
    origin[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    origin[:3, 3] = (start + end) / 2
    geometry = yourdfpy.Geometry(cylinder=yourdfpy.Cylinder(radius=radius, length=length))
    return yourdfpy.Visual(origin=_clean(origin), geometry=geometry, material=_GREY)


def _base_link(radius: float) -> yourdfpy.Link:
    """The fixed ``base`` link: a flat box just below the first joint."""
    base = yourdfpy.Link(name="base")
    base.visuals.append(
        yourdfpy.Visual(
            origin=_translation([0.0, 0.0, -radius]),
            geometry=yourdfpy.Geometry(box=yourdfpy.Box(size=np.array([8, 8, 2.0]) * radius)),
            material=_GREY,
        )
    )
    return base


def _moving_link(
    name: str, row: DHRow, radius: float, joint_geometry: yourdfpy.Geometry
) -> yourdfpy.Link:
    """Link ``name``, moved by the joint before it: its cylinder, then bars along d and a."""
    link = yourdfpy.Link(name=name)
    link.visuals.append(yourdfpy.Visual(geometry=joint_geometry, material=_ORANGE))
    elbow = np.array([0.0, 0.0, row.d])
    for start, end in ((np.zeros(3), elbow), (elbow, elbow + [row.a, 0.0, 0.0])):
        visual = _segment_visual(start, end, radius)
        if visual is not None:
            link.visuals.append(visual)
    return link


def _revolute_joint(
    name: str, parent: str, child: str, origin: np.ndarray, velocity_limit: float
) -> yourdfpy.Joint:
    """A revolute joint at ``origin`` in ``parent``, about its z axis, within [-pi, pi]."""
    return yourdfpy.Joint(
        name=name,
        type="revolute",
        parent=parent,
        child=child,
        origin=_clean(origin),
        axis=np.array([0.0, 0.0, 1.0]),
        limit=yourdfpy.Limit(effort=100.0, velocity=velocity_limit, lower=-np.pi, upper=np.pi),
    )


def _tip_link(name: str, radius: float) -> yourdfpy.Link:
    """The fixed tip link ``name``: a sphere."""
    tip_link = yourdfpy.Link(name=name)
    tip_link.visuals.append(
        yourdfpy.Visual(
            geometry=yourdfpy.Geometry(sphere=yourdfpy.Sphere(radius=1.2 * radius)),
            material=_ORANGE,
        )
    )
    return tip_link


def dh_to_urdf(
    rows: tuple[DHRow, ...],
    name: str,
    joint_names: list[str] | None = None,
    tip: str = "wrist",
    velocity_limit: float = 15.0,
) -> yourdfpy.URDF:
    """Build a revolute serial chain from a classical DH table, with cylinder visuals.

    Joints are named ``joint_names`` (default ``theta1`` ... ``thetaN``) and rotate about the DH
    z axes; the fixed link ``tip`` sits at the origin of DH frame N.
    """
    joint_names = joint_names or [f"theta{i + 1}" for i in range(len(rows))]
    scale = max(max(abs(r.d), abs(r.a)) for r in rows)
    radius = 0.04 * scale
    joint_geometry = yourdfpy.Geometry(
        cylinder=yourdfpy.Cylinder(radius=1.6 * radius, length=5 * radius)
    )
    links = [_base_link(radius)]
    joints = []
    parent, origin = "base", np.eye(4)
    for i, (row, joint_name) in enumerate(zip(rows, joint_names)):
        child = f"link{i + 1}"
        links.append(_moving_link(child, row, radius, joint_geometry))
        joints.append(_revolute_joint(joint_name, parent, child, origin, velocity_limit))
        parent, origin = child, _dh_transform(row)
    links.append(_tip_link(tip, radius))
    joints.append(
        yourdfpy.Joint(
            name=f"{tip}_fixed", type="fixed", parent=parent, child=tip, origin=_clean(origin)
        )
    )
    robot = yourdfpy.Robot(name=name, links=links, joints=joints, materials=[_GREY, _ORANGE])
    return yourdfpy.URDF(robot=robot, build_scene_graph=False, load_meshes=False)


def paper_robot_urdfs() -> dict[str, str]:
    """The XML text of ``sixr.urdf`` and ``spatial3r.urdf``, keyed by file name."""
    return {
        "sixr.urdf": dh_to_urdf(SIXR_DH, "sixr").write_xml_string().decode(),
        "spatial3r.urdf": dh_to_urdf(SPATIAL3R_DH, "spatial3r").write_xml_string().decode(),
    }


def write_paper_robots(directory: str | Path) -> list[Path]:
    """Write the paper's robots as URDF files into ``directory``; return their paths."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for filename, text in paper_robot_urdfs().items():
        path = directory / filename
        path.write_text(text)
        paths.append(path)
    return paths


if __name__ == "__main__":  # pragma: no cover
    for written in write_paper_robots(sys.argv[1] if len(sys.argv) > 1 else "robots"):
        print(written)
