"""The meshcat scene of a :class:`~speedratio_pin.sim.simulate.Run`: robot, points, paths, camera.

The robot is drawn from its URDF visuals (yourdfpy parses the URDF and gives the forward
kinematics, trimesh reads mesh files), with the control points (the lamina triangle when K = 3),
the desired paths (blue, translucent) and the generated paths (red); :func:`draw_run` returns the
link poses as a meshcat animation. The scene is shifted so that its center is the world origin,
which the camera orbits, at a distance that frames everything the robot sweeps during the run.
Only :mod:`speedratio_pin.viz.viewer` imports this module (and so meshcat), and re-exports its
names.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np
import trimesh
import yourdfpy

with warnings.catch_warnings():  # meshcat 0.3.2 imports the deprecated zmq.eventloop.ioloop
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat
    import meshcat.geometry as mg
    import meshcat.transformations as tf
    from meshcat.animation import Animation

from ..exceptions import ModelError
from ..sim.simulate import Run
from ..tolerances import DUPLICATE_POINT, TIME_SLACK, ZERO_LENGTH
from .meshes import resolve_mesh

__all__ = ["draw_run"]

DESIRED_COLOR, TRACED_COLOR, LAMINA_COLOR, DEFAULT_COLOR = 0x2F6FD0, 0xD62828, 0x2A9D5C, 0xA0A0A8
ROOT = "speedratio"  # the scene's node under /meshcat
CAMERA_FOV = 40.0  # vertical field of view [deg]
CAMERA_VIEW = np.array([0.6, -0.8, 1.0])  # from the scene center towards the camera (world)
_Y_TO_Z = tf.rotation_matrix(np.pi / 2, [1, 0, 0])  # meshcat cylinders lie along y, URDF's on z


def _material(rgba=None, color: int = DEFAULT_COLOR, opacity: float = 1.0):
    if rgba is not None:
        rgb = np.round(np.clip(np.asarray(rgba, float)[:3], 0.0, 1.0) * 255).astype(int)
        color, opacity = int(rgb[0]) << 16 | int(rgb[1]) << 8 | int(rgb[2]), float(rgba[3])
    return mg.MeshPhongMaterial(color=color, opacity=opacity, shininess=30)


def _mesh_parts(filename: str, urdf_path: Path, folders=()) -> list:
    """(geometry, rgba or None, transform) per part of a mesh file; [] + a warning if unusable."""
    path = resolve_mesh(filename, urdf_path, folders)
    scene: Any = None  # a trimesh.Scene (trimesh's annotations say Geometry)
    problem = "not found under the URDF's package roots (skipped)"
    if path is not None:
        try:
            scene = trimesh.load(str(path), force="scene")
        except Exception as exc:  # noqa: BLE001 - any reader error
            problem = f"unreadable ({exc})"
    parts = []
    for node in scene.graph.nodes_geometry if scene is not None else ():
        transform, name = scene.graph[node]
        mesh = scene.geometry[name]
        if isinstance(mesh, trimesh.Trimesh) and len(mesh.faces):
            visual: Any = mesh.visual  # ColorVisuals or TextureVisuals, by its kind
            kind, rgba = visual.kind, None
            if kind == "texture" and hasattr(visual.material, "main_color"):
                rgba = visual.material.main_color / 255.0
            elif kind in ("face", "vertex"):
                rgba = visual.main_color / 255.0
            shaded = mesh.smooth_shaded  # vertices split at sharp edges, for browser normals
            geometry = mg.TriangularMeshGeometry(shaded.vertices, shaded.faces)
            parts.append((geometry, rgba, transform))
    if not parts:
        problem = problem if scene is None else "without triangles"
        warnings.warn(f"mesh file {filename!r} {problem}; drawing a placeholder box", stacklevel=4)
    return parts


def _visual_parts(visual, colors: dict, urdf_path: Path, folders=()) -> list:
    """(geometry, rgba or None, transform in the link frame) of the parts of one URDF visual."""
    shape, origin = visual.geometry, visual.origin if visual.origin is not None else np.eye(4)
    color = visual.material and (visual.material.color or colors.get(visual.material.name))
    rgba = color.rgba if color else None
    if shape is None:
        return []
    if shape.box is not None:
        return [(mg.Box(shape.box.size), rgba, origin)]
    if shape.sphere is not None:
        return [(mg.Sphere(shape.sphere.radius), rgba, origin)]
    if shape.cylinder is not None:
        return [(mg.Cylinder(shape.cylinder.length, shape.cylinder.radius), rgba, origin @ _Y_TO_Z)]
    if shape.mesh is None:
        return []
    factors = 1.0 if shape.mesh.scale is None else shape.mesh.scale
    scale = np.diag(np.append(np.broadcast_to(factors, 3), 1.0))
    if not (parts := _mesh_parts(shape.mesh.filename, urdf_path, folders)):
        return [(mg.Box([0.05, 0.05, 0.05]), (1.0, 0.0, 1.0, 1.0), origin)]  # placeholder
    # like RViz: the mesh file's own colors (e.g. in .dae) first, then the URDF material
    return [(g, rgba if c is None else c, origin @ scale @ t) for g, c, t in parts]


def _load_urdf(run: Run) -> tuple[yourdfpy.URDF, Path]:
    text = str(run.meta.get("urdf", ""))
    path = Path(text)
    if not text or not path.is_file():
        raise ModelError(f"the run's URDF is not found: {text!r}", text)
    try:
        urdf = yourdfpy.URDF.load(str(path), load_meshes=False)  # meshes: see _mesh_parts
    except Exception as exc:  # noqa: BLE001 - any parser error
        raise ModelError(f"cannot load URDF {text!r}: {exc}", text) from exc
    return urdf, path


def _joint_angles(run: Run, urdf: yourdfpy.URDF) -> np.ndarray:
    """(N+1, nv) joint values from ``run.q`` (Pinocchio's continuous joints are cos, sin)."""
    if missing := [n for n in run.joint_names if n not in urdf.joint_map]:
        raise ModelError(f"joints {missing} of the run are not in the URDF", missing)
    continuous = [urdf.joint_map[n].type == "continuous" for n in run.joint_names]
    pairs = run.q.shape[1] == len(continuous) + sum(continuous)
    if not pairs and run.q.shape[1] != len(continuous):
        raise ModelError(f"run.q has {run.q.shape[1]} columns for joints {run.joint_names}")
    columns, i = [], 0
    for two in (c and pairs for c in continuous):
        columns.append(np.unwrap(np.arctan2(run.q[:, i + 1], run.q[:, i])) if two else run.q[:, i])
        i += 2 if two else 1
    return np.column_stack(columns) if columns else np.zeros((len(run.q), 0))


def _tube(points: np.ndarray, radius: float, sides: int = 10, closed: bool = False):
    """A tube mesh around a polyline (parallel-transported rings); None if it has no length."""
    points = np.vstack([points, points[:1]]) if closed else np.asarray(points, dtype=float)
    length = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))]
    if length[-1] < ZERO_LENGTH:
        return None
    keep = np.unique(np.r_[np.searchsorted(length, np.linspace(0, length[-1], 600)[:-1]), -1])
    points = points[np.unique(keep % len(points))]
    points = points[np.r_[True, np.linalg.norm(np.diff(points, axis=0), axis=1) > DUPLICATE_POINT]]
    tangents = np.gradient(points, axis=0)
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
    normal = np.cross(tangents[0], np.eye(3)[np.argmin(np.abs(tangents[0]))])
    circle = np.linspace(0.0, 2 * np.pi, sides, endpoint=False)
    rings = []
    for point, tangent in zip(points, tangents):
        normal = normal - normal.dot(tangent) * tangent
        normal /= np.linalg.norm(normal)
        rings.append(
            point
            + radius
            * (
                np.outer(np.cos(circle), normal)
                + np.outer(np.sin(circle), np.cross(tangent, normal))
            )
        )
    i, j = np.meshgrid(np.arange(len(points) - 1) * sides, np.arange(sides), indexing="ij")
    a, b = i + j, i + (j + 1) % sides
    faces = np.stack([a, b, b + sides, a, b + sides, a + sides], axis=-1).reshape(-1, 3)
    return mg.TriangularMeshGeometry(np.concatenate(rings), faces)


def _part_points(shape) -> np.ndarray:
    """Points on the outside of a meshcat geometry, in its own frame, to frame the camera.

    Box corners; rings of a cylinder; 26 points of a sphere; for a mesh, its extreme vertices
    along each axis plus up to 300 others.
    """
    if isinstance(shape, mg.Box):
        signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
        return signs * np.asarray(shape.lengths, dtype=float) / 2
    if isinstance(shape, mg.Sphere):
        directions = np.array(np.meshgrid([-1, 0, 1], [-1, 0, 1], [-1, 0, 1])).reshape(3, -1).T
        directions = directions[np.any(directions, axis=1)]
        return float(shape.radius) * directions / np.linalg.norm(directions, axis=1)[:, None]
    if isinstance(shape, mg.Cylinder):  # along y
        radius = max(float(shape.radiusTop), float(shape.radiusBottom))
        angles = np.linspace(0.0, 2 * np.pi, 16, endpoint=False)
        ring = np.column_stack([radius * np.cos(angles), np.zeros(16), radius * np.sin(angles)])
        return np.concatenate([ring + [0, y, 0] for y in (-shape.height / 2, shape.height / 2)])
    if isinstance(shape, mg.TriangularMeshGeometry) and len(shape.vertices):
        vertices = np.asarray(shape.vertices, dtype=float)
        extremes = np.concatenate([vertices.argmin(axis=0), vertices.argmax(axis=0)])
        spread = np.linspace(0, len(vertices) - 1, min(len(vertices), 300)).astype(int)
        return vertices[np.unique(np.concatenate([extremes, spread]))]
    return np.zeros((1, 3))


def _swept_corners(frames: list[dict], link: str, parts: list) -> np.ndarray:
    """World points on a link's visuals (and its origin) over the animation frames."""
    pieces = [np.zeros((1, 3))]
    for shape, _, transform in parts:
        corners = _part_points(shape)
        pieces.append(corners @ np.asarray(transform)[:3, :3].T + np.asarray(transform)[:3, 3])
    local = np.concatenate(pieces)
    poses = np.array([frame[link] for frame in frames])  # (F, 4, 4)
    return (np.einsum("fij,pj->fpi", poses[:, :3, :3], local) + poses[:, None, :3, 3]).reshape(
        -1, 3
    )


def _camera_frame(
    points: np.ndarray, aspect: float = 1.0, margin: float = 0.9
) -> tuple[np.ndarray, np.ndarray]:
    """Camera target and position (world, z up) that keep ``points`` in view.

    The view direction is fixed (from the front right, above). The target is moved in the
    image plane and the distance is the smallest at which every point lies inside ``margin`` of
    the vertical field of view, and of the horizontal one for a view of width/height
    ``aspect`` (or wider), centered.

    Returns:
        (target, eye): the point looked at and the camera position, both (3,).
    """
    view = CAMERA_VIEW / np.linalg.norm(CAMERA_VIEW)
    right = np.cross(-view, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, -view)
    tan_v = np.tan(np.deg2rad(CAMERA_FOV) / 2) * margin
    along, x, y = points @ view, points @ right, points @ up

    def offsets(distance: float):
        """Image-plane target offsets (right, up) that fit at ``distance``, else None."""
        depth = distance - along
        if np.any(depth <= 0):
            return None
        fits = []
        for lateral, tan in ((x, tan_v * aspect), (y, tan_v)):
            low, high = np.max(lateral - tan * depth), np.min(lateral + tan * depth)
            if low > high:
                return None
            fits.append((low + high) / 2)
        return fits

    near = float(np.max(along)) + 1e-6
    far = near + 2 * float(np.max(np.abs(np.concatenate([x, y]))) / tan_v) + 1.0
    for _ in range(60):  # the smallest distance at which the points fit, by bisection
        middle = (near + far) / 2
        near, far = (near, middle) if offsets(middle) is not None else (middle, far)
    ox, oy = offsets(far)
    target = ox * right + oy * up
    return target, target + far * view


def _tip_link(urdf: yourdfpy.URDF, run: Run, urdf_path: Path) -> str:
    """The link that carries the control points: ``run.meta["tip"]`` or its joint's child."""
    tip = str(run.meta.get("tip", ""))
    tip = urdf.joint_map[tip].child if tip in urdf.joint_map else tip
    if tip not in urdf.link_map:
        raise ModelError(f"tip {tip!r} is not a link of {str(urdf_path)!r}", tip)
    return tip


def _pose_function(run: Run, urdf: yourdfpy.URDF):
    """The link poses (base frame) at a run time, ``poses(t) -> {link: (4, 4)}``."""
    angles, links, names = _joint_angles(run, urdf), list(urdf.link_map), run.joint_names
    locked = dict(run.meta.get("locked", {}))

    def poses(t: float) -> dict[str, np.ndarray]:
        cfg = dict.fromkeys(urdf.actuated_joint_names, 0.0)
        cfg.update({k: v for k, v in locked.items() if k in cfg})  # locked joints as locked
        cfg.update({n: np.interp(t, run.times, angles[:, j]) for j, n in enumerate(names)})
        urdf.update_cfg(cfg)
        return {link: urdf.get_transform(link, urdf.base_link) for link in links}

    return poses


def _frame_times(run: Run, fps: float) -> np.ndarray:
    """Animation frame times: every 1/``fps`` from the first sample, and the last sample."""
    t0, t1 = float(run.sample_times[0]), float(run.sample_times[-1])
    times = t0 + np.arange(int(np.floor((t1 - t0) * fps + TIME_SLACK)) + 1) / fps
    return times if times[-1] >= t1 - TIME_SLACK else np.r_[times, t1]


def _link_parts(urdf: yourdfpy.URDF, urdf_path: Path, folders=()) -> dict[str, list]:
    """Per link, its ``(node name, (geometry, rgba or None, transform))`` visual parts."""
    colors = {m.name: m.color for m in urdf.robot.materials if m.color is not None}
    return {
        link: [
            (f"visual{i}_{k}", part)
            for i, visual in enumerate(urdf.link_map[link].visuals)
            for k, part in enumerate(_visual_parts(visual, colors, urdf_path, folders))
        ]
        for link in urdf.link_map
    }


def _framing(frames: list[dict], parts: dict, desired: np.ndarray, traced: np.ndarray):
    """Scene center and size, and the camera (target, eye) around the centered scene.

    Returns:
        (center, size, look_at, eye): the center (3,) of everything drawn over the run, its
        diagonal (at least 0.1), and :func:`_camera_frame` of the points about the center.
    """
    corners = np.concatenate(
        [
            desired.reshape(-1, 3),
            traced.reshape(-1, 3),
            *[_swept_corners(frames, link, [p for _, p in named]) for link, named in parts.items()],
        ]
    )
    low, high = corners.min(axis=0), corners.max(axis=0)
    center, size = (low + high) / 2, max(float(np.linalg.norm(high - low)), 0.1)
    look_at, eye = _camera_frame(corners - center)
    return center, size, look_at, eye


def _draw_robot(robot: meshcat.Visualizer, parts: dict) -> None:
    """The links' visual parts, each under ``robot/<link>/<part>`` in its link frame."""
    for link, named in parts.items():
        for name, (shape, rgba, pose) in named:
            robot[link][name].set_object(shape, _material(rgba))
            robot[link][name].set_transform(pose)


def _draw_lamina(lamina: meshcat.Visualizer, run: Run, size: float) -> None:
    """The control points (spheres) and, for three, their triangle with its edges."""
    points = np.asarray(run.meta.get("points", [[0.0, 0.0, 0.0]]), dtype=float).reshape(-1, 3)
    for i, point in enumerate(points):
        lamina[f"point{i}"].set_object(mg.Sphere(0.012 * size), _material(color=LAMINA_COLOR))
        lamina[f"point{i}"].set_transform(tf.translation_matrix(point))
    if len(points) == 3:
        face = mg.TriangularMeshGeometry(points, [[0, 1, 2]])
        lamina["face"].set_object(face, _material(color=LAMINA_COLOR, opacity=0.55))
        edges = _tube(points, 0.003 * size, 6, closed=True)
        lamina["edges"].set_object(edges, _material(color=LAMINA_COLOR))


def _draw_paths(paths: meshcat.Visualizer, desired, traced, size: float) -> None:
    """Per control point, its desired path (thick, translucent) and generated path (thin)."""
    for i in range(desired.shape[1]):
        for name, path, radius, color, opacity in (
            ("desired", desired[:, i], 0.006, DESIRED_COLOR, 0.45),
            ("traced", traced[:, i], 0.0028, TRACED_COLOR, 1.0),
        ):
            if (tube := _tube(path, radius * size)) is not None:
                paths[f"{name}{i}"].set_object(tube, _material(None, color, opacity))


def _animation(robot: meshcat.Visualizer, frames: list[dict], fps: float) -> Animation:
    """The animation of the link poses under ``robot``, one frame per entry of ``frames``."""
    animation = Animation(default_framerate=fps)
    for k, frame in enumerate(frames):
        with animation.at_frame(robot, k) as target:
            for link, pose in frame.items():
                target[link].set_transform(pose)
    return animation


def _set_view(vis: meshcat.Visualizer, eye: np.ndarray) -> None:
    """Background, no grid or axes, and the camera at ``eye`` (world, from the target)."""
    vis["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
    vis["/Background"].set_property("bottom_color", [0.84, 0.87, 0.92])
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    # world (x, y, z) is (x, z, -y) in the y-up camera frame
    camera = vis["/Cameras/default/rotated/<object>"]
    camera.set_property("fov", CAMERA_FOV)
    camera.set_property("position", [eye[0], eye[2], -eye[1]])


def draw_run(
    vis: meshcat.Visualizer, run: Run, fps: float = 30.0, at: float | None = None, mesh_folders=()
):
    """Draw the robot, control points and paths of ``run`` and return its animation.

    Args:
        vis: the visualizer to draw in (under ``/speedratio``; also sets camera and background).
        run: the run to replay.
        fps: animation frames per second of run time.
        at: run time [s] of the pose set outside the animation (default the start).
        mesh_folders: more folders that hold ROS packages (:mod:`.meshes`).

    Returns:
        The ``meshcat.animation.Animation`` of the link poses, for ``vis.set_animation``.

    Raises:
        ModelError: the run's URDF is missing or does not match the run.
    """
    urdf, urdf_path = _load_urdf(run)
    tip = _tip_link(urdf, run, urdf_path)
    poses = _pose_function(run, urdf)
    frames = [poses(t) for t in _frame_times(run, fps)]
    desired, traced = np.asarray(run.desired), np.asarray(run.positions)
    parts = _link_parts(urdf, urdf_path, mesh_folders)
    center, size, look_at, eye = _framing(frames, parts, desired, traced)

    root = vis[ROOT]
    root.delete()
    root.set_transform(tf.translation_matrix(-center - look_at))  # the camera orbits the origin
    _draw_robot(root["robot"], parts)
    _draw_lamina(root["robot"][tip]["lamina"], run, size)  # in the tip frame: moves with it
    _draw_paths(root["paths"], desired, traced, size)
    for link, pose in poses(float(run.sample_times[0]) if at is None else float(at)).items():
        root["robot"][link].set_transform(pose)
    animation = _animation(root["robot"], frames, fps)
    _set_view(vis, eye - look_at)
    return animation
