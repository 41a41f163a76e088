"""Browser replay (speedratio_pin.viz.viewer): HTML export, chromium screenshots, errors."""

from __future__ import annotations

import base64
import dataclasses
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
import warnings
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest
import umsgpack

from speedratio_pin.exceptions import ModelError, RunFileError
from speedratio_pin.sim.paper import paper_example
from speedratio_pin.sim.simulate import Run, simulate
from speedratio_pin.viz import viewer

CHROMIUM = shutil.which("chromium")
BROWSER_TIMEOUT = 60  # s, per chromium call
needs_chromium = pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed")


# ---------------------------------------------------------------- helpers


def _server_pids(parent: int | None = None) -> set[int]:
    """PIDs of running meshcat servers (children of ``parent`` if given), from /proc."""
    pids = set()
    for entry in Path("/proc").glob("[0-9]*"):
        try:
            cmdline = (entry / "cmdline").read_bytes()
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        state, ppid = stat.rsplit(")", 1)[1].split()[:2]
        if b"meshcat.servers.zmqserver" in cmdline and state != "Z":
            if parent is None or int(ppid) == parent:
                pids.add(int(entry.name))
    return pids


@pytest.fixture(autouse=True)
def no_leftover_servers():
    """Every test must leave no meshcat server child of this process behind."""
    yield
    if Path("/proc/self").exists():
        assert _server_pids(os.getpid()) == set()


@pytest.fixture(scope="session")
def short_run() -> Run:
    example = paper_example()  # 1 s at the paper's 90 Hz (at 30 Hz these gains diverge)
    return simulate(example.tracker(), example.q0, duration=1.0, rate=90)


@pytest.fixture(scope="session")
def html_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("html")


@pytest.fixture(scope="session")
def replay_html(short_run, html_dir) -> Path:
    return viewer.export_html(short_run, html_dir / "replay.html", robot="sixr", task="lamina")


def _commands(html: str) -> list[dict]:
    """The meshcat commands embedded (msgpack in base64 data URLs) in a static HTML file."""
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    return [umsgpack.unpackb(base64.b64decode(blob)) for blob in blobs]


def _fake_run(urdf: Path | str, joints, tip: str, steps: int = 11) -> Run:
    """A hand-made run log for a URDF: joints sweep 0 -> 0.5 rad, one point on a line."""
    t = np.linspace(0.0, 1.0, steps)
    nv = len(joints)
    z = np.zeros
    positions = np.stack([t, 0.3 * t, 0.5 + 0 * t], axis=1)[:, None, :]
    return Run(
        times=t,
        q=np.outer(t, 0.5 * np.ones(nv)),
        dq=z((steps, nv)),
        commands=z((steps - 1, 3, nv)),
        sample_times=t,
        positions=positions,
        desired=positions + 0.01,
        errors=z((steps, 1)),
        sample_dq=z((steps, nv)),
        sample_ddq=z((steps, nv)),
        lead=z(steps - 1, int),
        singular=z(steps - 1, bool),
        saturated=z(steps - 1, bool),
        dwell=z(steps - 1, bool),
        step_time=z(steps - 1),
        joint_names=list(joints),
        meta={"urdf": str(urdf), "tip": tip, "points": [[0.0, 0.0, 0.0]]},
    )


def _screenshot(html: Path, png: Path, size=(1000, 640), budget_ms: int = 5000) -> np.ndarray:
    """Render ``html`` in headless chromium; the RGB screenshot as floats in [0, 1]."""
    profile = png.with_suffix(".profile")
    command = [
        CHROMIUM,
        "--headless=new",
        "--no-sandbox",
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        "--disable-gpu-sandbox",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={profile}",
        f"--window-size={size[0]},{size[1]}",
        f"--virtual-time-budget={budget_ms}",
        f"--screenshot={png}",
        html.resolve().as_uri(),
    ]
    result = subprocess.run(command, capture_output=True, timeout=BROWSER_TIMEOUT, check=False)
    assert png.is_file(), result.stderr.decode(errors="replace")[-2000:]
    image = matplotlib.image.imread(png)[..., :3]
    assert image.shape[:2] == (size[1], size[0])
    return image


def _canvas(image: np.ndarray) -> np.ndarray:
    """The 3D view: the screenshot left of the controls and legend column."""
    return image[:, : image.shape[1] - viewer.PANEL_WIDTH]


def _center(image: np.ndarray) -> np.ndarray:
    image = _canvas(image)
    h, w = image.shape[:2]
    return image[h // 8 : h - h // 8, w // 8 : w - w // 8]


def _changed(a: np.ndarray, b: np.ndarray, level: float = 0.1) -> float:
    """Fraction of pixels whose color differs by more than ``level`` in some channel."""
    return float((np.abs(a - b).max(axis=-1) > level).mean())


def _near(image: np.ndarray, rgb, tol: float = 0.12) -> float:
    """Fraction of pixels close to the color ``rgb`` (0..1)."""
    return float((np.abs(image - np.asarray(rgb)).max(axis=-1) < tol).mean())


def _quaternion_matrix(x, y, z, w) -> np.ndarray:
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


# ---------------------------------------------------------------- HTML export


def test_export_is_standalone_with_animation(replay_html, short_run):
    html = replay_html.read_text(encoding="utf-8")
    assert "new MeshCat.Viewer" in html
    assert not re.search(r"<script[^>]+src=", html), "scripts must be inlined"
    assert not re.search(r"""(src|href)=["']https?://""", html)
    commands = _commands(html)
    kinds = {c["type"] for c in commands}
    assert {"set_object", "set_transform", "set_property", "set_animation"} <= kinds
    objects = {c["path"] for c in commands if c["type"] == "set_object"}
    root = f"/meshcat/{viewer.ROOT}"
    for expected in [
        "robot/link1/visual0_0",
        "robot/wrist/lamina/face",
        "robot/wrist/lamina/edges",
        *[f"paths/{kind}{i}" for kind in ("desired", "traced") for i in range(3)],
    ]:
        assert f"{root}/{expected}" in objects
    (animation,) = [c for c in commands if c["type"] == "set_animation"]
    assert animation["options"]["play"] is True
    assert animation["options"]["repetitions"] == math.inf  # loops until paused
    clips = {a["path"]: a["clip"] for a in animation["animations"]}
    assert f"{root}/robot/link3" in clips
    frames = int(np.floor((short_run.sample_times[-1] - short_run.sample_times[0]) * 30 + 1e-9)) + 1
    for clip in clips.values():
        assert clip["fps"] == 30
        for track in clip["tracks"]:
            assert [k["time"] for k in track["keys"]] == list(range(frames))


def test_animation_moves_the_lamina_through_the_generated_points(replay_html, short_run):
    """Tip-link keyframes (yourdfpy FK of run.q) carry the control points onto run.positions."""
    commands = _commands(replay_html.read_text(encoding="utf-8"))
    (animation,) = [c for c in commands if c["type"] == "set_animation"]
    clip = {a["path"]: a["clip"] for a in animation["animations"]}[
        f"/meshcat/{viewer.ROOT}/robot/wrist"
    ]
    tracks = {t["name"]: [k["value"] for k in t["keys"]] for t in clip["tracks"]}
    points = np.asarray(short_run.meta["points"])
    for k, (position, quaternion) in enumerate(zip(tracks[".position"], tracks[".quaternion"])):
        t = short_run.sample_times[0] + k / 30
        j = int(np.argmin(np.abs(short_run.sample_times - t)))
        assert abs(short_run.sample_times[j] - t) < 1e-9
        world = points @ _quaternion_matrix(*quaternion).T + np.asarray(position)
        np.testing.assert_allclose(world, short_run.positions[j], atol=1e-5)


def test_export_from_run_file_and_paused_pose(short_run, tmp_path):
    run_file = short_run.save(tmp_path / "run.npz")
    path = viewer.export_html(run_file, tmp_path / "sub" / "replay.html", play=False, fps=10)
    commands = _commands(path.read_text(encoding="utf-8"))
    (animation,) = [c for c in commands if c["type"] == "set_animation"]
    assert animation["options"]["play"] is False
    assert animation["animations"][0]["clip"]["fps"] == 10
    once = viewer.export_html(short_run, tmp_path / "once.html", loop=False)
    (animation,) = [c for c in _commands(once.read_text()) if c["type"] == "set_animation"]
    assert animation["options"]["repetitions"] == 1


def test_page_names_robot_and_task_and_has_a_legend(short_run, tmp_path):
    path = viewer.export_html(short_run, tmp_path / "r.html", robot="sixr", task="lamina")
    html = path.read_text(encoding="utf-8")
    assert re.search(r"<title>sixr, lamina: speedratio-pin replay</title>", html)
    assert html.count("<title>") == 1 and html.find("MeshCat</title>") < 0
    legend = html[html.index('<div id="speedratio-legend">') :]
    for text in ("desired", "generated", "control points and their triangle", "90 Hz", "k_p 250"):
        assert text in legend
    for color in (viewer.DESIRED_COLOR, viewer.TRACED_COLOR, viewer.LAMINA_COLOR):
        assert f"#{color:06x}" in legend  # the legend's keys are the scene's colors
    assert html.find("viewer.gui.open()") > 0
    meta = {**short_run.meta, "robot": "my-6r", "task": "circle"}
    named = viewer.export_html(dataclasses.replace(short_run, meta=meta), tmp_path / "m.html")
    title = re.search(r"<title>(.*?)</title>", named.read_text(encoding="utf-8"))
    assert title and title[1] == "my-6r, circle: speedratio-pin replay"


# ---------------------------------------------------------------- real browser


def _export_without(run, path: Path, *nodes: str) -> Path:
    """A static replay (paused at the start) with the given scene nodes deleted."""
    with viewer.meshcat_server() as vis:
        viewer.draw_run(vis, run)  # same camera and background, fewer objects
        for node in nodes:
            vis[viewer.ROOT][node].delete()
        html = viewer._decorate(vis.static_html(), run, None, None)  # same page layout
        path.write_text(html, encoding="utf-8")
    return path


@pytest.fixture(scope="session")
def browser_shots(short_run, html_dir):
    """Screenshots: empty scene, paths only, start and end poses (paused), played replays."""
    if CHROMIUM is None:
        pytest.skip("chromium is not installed")
    _export_without(short_run, html_dir / "empty.html", "robot", "paths")
    _export_without(short_run, html_dir / "paths.html", "robot")
    t_end = float(short_run.sample_times[-1])
    viewer.export_html(short_run, html_dir / "start.html", play=False)
    viewer.export_html(short_run, html_dir / "end.html", play=False, at=t_end)
    viewer.export_html(short_run, html_dir / "played.html", play=True)  # loops
    viewer.export_html(short_run, html_dir / "once.html", play=True, loop=False)
    shots = {
        name: _screenshot(html_dir / f"{name}.html", html_dir / f"{name}.png")
        for name in ("empty", "paths", "start", "end", "played", "once")
    }
    shots["played_late"] = _screenshot(  # half an animation later
        html_dir / "played.html", html_dir / "played_late.png", budget_ms=5500
    )
    return shots


@needs_chromium
def test_browser_draws_robot_and_paths(browser_shots):
    empty, paths = _center(browser_shots["empty"]), _center(browser_shots["paths"])
    start = _center(browser_shots["start"])
    assert _changed(empty, start) > 0.03, "the replay looks like the empty scene"
    assert _changed(empty, paths) > 5e-4, "no desired or generated paths drawn"
    assert _changed(paths, start) > 0.03, "no robot drawn"
    assert _near(empty, (0.9, 0.5, 0.1)) < 1e-4  # nothing orange in the empty scene
    assert _near(start, (0.9, 0.5, 0.1), 0.15) > 2e-3, "no orange joints drawn"
    assert _near(start, (0.6, 0.6, 0.65), 0.12) > 5e-3, "no grey links drawn"


@needs_chromium
def test_browser_poses_differ_and_animation_loops(browser_shots):
    start, end = _center(browser_shots["start"]), _center(browser_shots["end"])
    once = _center(browser_shots["once"])
    assert _changed(start, end) > 0.01, "start and end poses look the same"
    # the virtual-time budget (5 s) outlasts the 1 s animation: played once, it stops at the end
    assert _changed(once, end) < 0.2 * _changed(start, end)
    # looping, it is not held at the end: 5 s and 5.5 s in, at least one is far from it
    away = [_changed(_center(browser_shots[k]), end) for k in ("played", "played_late")]
    assert max(away) > 0.5 * _changed(start, end), away


def _dom(html: Path, size=(1000, 640), budget_ms: int = 3000) -> str:
    """The page's DOM after its scripts ran, from headless chromium."""
    profile = html.with_suffix(".dom-profile")
    command = [
        CHROMIUM,
        "--headless=new",
        "--no-sandbox",
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        "--disable-gpu-sandbox",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={profile}",
        f"--window-size={size[0]},{size[1]}",
        f"--virtual-time-budget={budget_ms}",
        "--dump-dom",
        html.resolve().as_uri(),
    ]
    result = subprocess.run(command, capture_output=True, timeout=BROWSER_TIMEOUT, check=False)
    dom = result.stdout.decode(errors="replace")
    assert "</html>" in dom, result.stderr.decode(errors="replace")[-2000:]
    return dom


@needs_chromium
def test_browser_opens_with_controls_legend_and_title(replay_html):
    dom = _dom(replay_html)  # 2.7 MB: test booleans, so that pytest never diffs the page
    title = re.search(r"<title>(.*?)</title>", dom)
    assert title and title[1] == "sixr, lamina: speedratio-pin replay"
    # meshcat's controls: the root open, Animations and default open with a play button, the
    # Scene tree closed
    button = re.search(r'<div class="close-button[^"]*"[^>]*>(\w+) Controls</div>', dom)
    assert button and button[1] == "Close", "the controls are closed"
    assert re.search(r'<div class="dg main"[^>]*><ul>', dom) is not None
    assert re.search(r'<ul><li class="title">Animations</li>', dom) is not None
    default = dom.find('<ul><li class="title">default</li>')
    has_play = '<span class="property-name">play</span>' in dom[default : default + 3000]
    assert default > 0 and has_play, "no open default animation folder with a play button"
    assert re.search(r'<ul class="closed"><li class="title">Scene</li>', dom) is not None
    legend = dom[dom.find('<div id="speedratio-legend">') :][:3000]
    missing = [t for t in ("desired", "generated", "control points") if t not in legend]
    assert legend and not missing, missing


def _without_overlays(html: Path, path: Path) -> Path:
    """A copy of a replay page with the controls and legend hidden (the 3D view unchanged)."""
    text = html.read_text(encoding="utf-8")
    hide = "<style>.dg.main, #speedratio-legend { display: none !important; }</style>"
    path.write_text(text.replace("</body>", hide + "</body>"), encoding="utf-8")
    return path


@pytest.fixture(scope="session")
def ur5_run() -> Run:
    from speedratio_pin import Limits, Robot, Task, Tracker

    robot = Robot.from_example("ur5")
    q0 = [0.3, -1.4, 1.6, -1.8, -1.57, 0.2]
    task = Task.line(robot.tip_pose(q0), [0.0, 0.1, 0.1], 0.6, robot.points)
    tracker = Tracker(robot, task, lead="auto", kp=250.0, kv=70.0, limits=Limits(3.14, 15.0))
    return simulate(tracker, q0, rate=100)


@needs_chromium
@pytest.mark.parametrize("which", ["lamina", "ur5", "kinova"])
def test_browser_camera_frames_the_whole_motion(which, short_run, ur5_run, tmp_path):
    """At the start and the end pose, robot and paths lie inside the view, and fill it."""
    from speedratio_pin.model.named_robots import example_robot_data_dir
    from speedratio_pin.model.robot import Robot

    if which == "kinova":  # a larger arm (continuous joints, .dae meshes) on a fake run
        urdf = example_robot_data_dir() / "kinova_description/robots/kinova.urdf"
        robot = Robot.from_urdf(urdf, tip="j2s6s200_end_effector")
        run = _fake_run(urdf, robot.joint_names, robot.tip)
        run.positions[:] = run.desired[:] = [[0.3, 0.0, 0.6]]  # a point path in its reach
    else:
        run = short_run if which == "lamina" else ur5_run
    t_end = float(run.sample_times[-1])
    empty = _export_without(run, tmp_path / "empty.html", "robot", "paths")
    pages = [
        viewer.export_html(run, tmp_path / "start.html", play=False),
        viewer.export_html(run, tmp_path / "end.html", play=False, at=t_end),
    ]
    shot = {
        name: _canvas(
            _screenshot(
                _without_overlays(page, tmp_path / f"{name}.bare.html"),
                tmp_path / f"{name}.png",
                budget_ms=2000,
            )
        )
        for name, page in (("empty", empty), ("start", pages[0]), ("end", pages[1]))
    }
    spans = []
    for name in ("start", "end"):
        drawn = np.abs(shot[name] - shot["empty"]).max(axis=-1) > 0.1
        rows, cols = np.flatnonzero(drawn.any(axis=1)), np.flatnonzero(drawn.any(axis=0))
        h, w = drawn.shape
        border = 4
        assert rows.min() >= border and rows.max() < h - border, (name, rows.min(), rows.max())
        assert cols.min() >= border and cols.max() < w - border, (name, cols.min(), cols.max())
        spans.append(max((rows.max() - rows.min()) / h, (cols.max() - cols.min()) / w))
    assert max(spans) > 0.5, f"the scene fills too little of the view: {spans}"


# ---------------------------------------------------------------- meshes and errors


def _write_urdf(folder: Path, mesh_uri: str) -> Path:
    """tiny/{package.xml, urdf/tiny.urdf, meshes/cube.stl}: a ROS package."""
    urdf = folder / "tiny" / "urdf" / "tiny.urdf"
    urdf.parent.mkdir(parents=True)
    (folder / "tiny" / "package.xml").write_text("<package><name>tiny</name></package>")
    urdf.write_text(f"""<?xml version="1.0"?>
<robot name="tiny">
  <material name="blue"><color rgba="0.1 0.2 0.9 1"/></material>
  <link name="base"><visual><geometry><box size="0.2 0.2 0.1"/></geometry>
    <material name="blue"/></visual></link>
  <link name="arm">
    <visual><geometry><mesh filename="{mesh_uri}"/></geometry></visual>
    <visual><geometry><mesh filename="package://tiny/meshes/cube.stl" scale="2 2 2"/>
    </geometry></visual>
    <visual><geometry><cylinder radius="0.02" length="0.5"/></geometry></visual>
  </link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
</robot>
""")
    import trimesh

    (folder / "tiny" / "meshes").mkdir()
    trimesh.creation.box(extents=(0.05, 0.05, 0.05)).export(folder / "tiny/meshes/cube.stl")
    return urdf


def test_missing_mesh_draws_placeholder_and_warns(tmp_path):
    urdf = _write_urdf(tmp_path, "package://tiny/meshes/does_not_exist.stl")
    run = _fake_run(urdf, ["j1"], "arm")
    with pytest.warns(UserWarning, match="does_not_exist.stl"):
        path = viewer.export_html(run, tmp_path / "tiny.html")
    objects = {
        c["path"]: c["object"]
        for c in _commands(path.read_text(encoding="utf-8"))
        if c["type"] == "set_object"
    }
    arm = f"/meshcat/{viewer.ROOT}/robot/arm"
    assert objects[f"{arm}/visual0_0"]["geometries"][0]["type"] == "BoxGeometry"  # placeholder
    assert objects[f"{arm}/visual1_0"]["geometries"][0]["type"] == "BufferGeometry"  # the STL
    assert objects[f"{arm}/visual2_0"]["geometries"][0]["type"] == "CylinderGeometry"
    base = objects[f"/meshcat/{viewer.ROOT}/robot/base/visual0_0"]
    assert base["materials"][0]["color"] == 0x1A33E6  # the URDF's named material


def test_resolved_mesh_gives_no_warning(tmp_path):
    urdf = _write_urdf(tmp_path, "../meshes/cube.stl")  # relative to the URDF's folder
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        viewer.export_html(_fake_run(urdf, ["j1"], "arm"), tmp_path / "tiny.html")


def test_mesh_outside_the_package_is_skipped_and_not_embedded(tmp_path):
    """A mesh by absolute path outside the URDF's package: a placeholder and a warning, not
    the mesh in the page (the folder above a URDF without package.xml was once its package
    root, so that a URDF in a top-level folder could embed any file of the disk)."""
    urdf = _write_urdf(tmp_path, "")
    secret = tmp_path / "tiny" / "elsewhere" / "secret.stl"
    secret.parent.mkdir()
    (tmp_path / "tiny" / "meshes" / "cube.stl").rename(secret)
    text = urdf.read_text().replace('filename=""', f'filename="{secret}"')
    urdf.write_text(text.replace("package://tiny/meshes/cube.stl", "package://tiny/../tiny/x"))
    (tmp_path / "tiny" / "package.xml").unlink()  # the URDF's own folder is its package
    with pytest.warns(UserWarning) as caught:
        path = viewer.export_html(_fake_run(urdf, ["j1"], "arm"), tmp_path / "tiny.html")
    skipped = [str(w.message) for w in caught if "placeholder" in str(w.message)]
    assert any("secret.stl" in m for m in skipped)
    assert any("package://tiny/../tiny/x" in m for m in skipped)
    objects = {c["path"]: c["object"] for c in _commands(path.read_text(encoding="utf-8"))
               if c["type"] == "set_object"}  # fmt: skip
    arm = f"/meshcat/{viewer.ROOT}/robot/arm"
    assert objects[f"{arm}/visual0_0"]["geometries"][0]["type"] == "BoxGeometry"
    assert objects[f"{arm}/visual1_0"]["geometries"][0]["type"] == "BoxGeometry"


def test_unreadable_mesh_draws_placeholder_and_warns(tmp_path):
    urdf = _write_urdf(tmp_path, "package://tiny/meshes/broken.dae")
    (tmp_path / "tiny/meshes/broken.dae").write_bytes(b"<not a collada file")
    with pytest.warns(UserWarning, match="broken.dae"):
        path = viewer.export_html(_fake_run(urdf, ["j1"], "arm"), tmp_path / "tiny.html")
    objects = {
        c["path"]: c["object"]
        for c in _commands(path.read_text(encoding="utf-8"))
        if c["type"] == "set_object"
    }
    placeholder = objects[f"/meshcat/{viewer.ROOT}/robot/arm/visual0_0"]
    assert placeholder["geometries"][0]["type"] == "BoxGeometry"


def test_example_robot_data_meshes_resolve(tmp_path):
    """package://example-robot-data/... meshes (ur5: .dae visuals) load without placeholders."""
    from speedratio_pin.model.named_robots import urdf_path
    from speedratio_pin.model.robot import Robot

    robot = Robot.from_example("ur5")
    run = _fake_run(urdf_path("ur5"), robot.joint_names, robot.tip)
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        path = viewer.export_html(run, tmp_path / "ur5.html")
    types = [
        c["object"]["geometries"][0]["type"]
        for c in _commands(path.read_text(encoding="utf-8"))
        if c["type"] == "set_object" and "/robot/" in c["path"] and "/lamina/" not in c["path"]
    ]
    assert types.count("BufferGeometry") >= 6 and "BoxGeometry" not in types


def test_corrupt_run_file(tmp_path):
    bad = tmp_path / "run.npz"
    bad.write_bytes(b"\x00garbage\xff" * 100)
    with pytest.raises(RunFileError, match="corrupt"):
        viewer.export_html(bad, tmp_path / "x.html")
    with pytest.raises(RunFileError):
        viewer.serve(bad, duration=0)
    assert not (tmp_path / "x.html").exists()


def test_missing_run_file(tmp_path):
    with pytest.raises(RunFileError, match="not found"):
        viewer.export_html(tmp_path / "nothing.npz", tmp_path / "x.html")


def test_missing_urdf_is_model_error(short_run, tmp_path):
    run = _fake_run(tmp_path / "gone" / "robot.urdf", short_run.joint_names, "wrist")
    with pytest.raises(ModelError, match=re.escape(str(tmp_path / "gone" / "robot.urdf"))):
        viewer.export_html(run, tmp_path / "x.html")


def test_run_joint_not_in_urdf_is_model_error(short_run, tmp_path):
    run = _fake_run(short_run.meta["urdf"], ["no_such_joint"], "wrist")
    with pytest.raises(ModelError, match="no_such_joint"):
        viewer.export_html(run, tmp_path / "x.html")


# ---------------------------------------------------------------- live server


def _listeners(port: int) -> set[str]:
    """Local addresses (hex, as in /proc/net/tcp) listening on ``port``."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with open(table) as f:
            for line in f.readlines()[1:]:
                local, state = line.split()[1], line.split()[3]
                address, hex_port = local.rsplit(":", 1)
                if state == "0A" and int(hex_port, 16) == port:
                    found.add(address)
    return found


def test_serve_on_localhost_then_shuts_down(short_run, capsys):
    thread = threading.Thread(target=viewer.serve, args=(short_run,), kwargs={"duration": 8.0})
    thread.start()
    try:
        url, deadline = None, time.monotonic() + 30
        while url is None and time.monotonic() < deadline:
            time.sleep(0.1)
            match = re.search(r"replay at (\S+)", capsys.readouterr().out)
            url = match and match[1]
        assert url and url.startswith("http://127.0.0.1:"), url
        with urllib.request.urlopen(url, timeout=10) as response:
            assert b"meshcat" in response.read().lower()
        if Path("/proc/net/tcp").exists():
            port = int(url.split(":")[2].split("/")[0])
            assert _listeners(port) == {"0100007F"}, "web server must bind 127.0.0.1 only"
    finally:
        thread.join(timeout=30)
    assert not thread.is_alive()
    with pytest.raises(urllib.error.URLError):
        urllib.request.urlopen(url, timeout=5)


def _default_sigint():
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.skipif(not Path("/proc").exists(), reason="needs /proc")
@pytest.mark.parametrize("how", ["ctrl-c", "kill -9"])
def test_server_dies_with_serve_process(short_run, tmp_path, how):
    run_file = short_run.save(tmp_path / "run.npz")
    code = f"from speedratio_pin.viz.viewer import serve; serve({str(run_file)!r})"
    # a shell's background job (`cmd &`, nohup) inherits SIGINT ignored, and Python then keeps
    # it ignored: give the child the default disposition, as a terminal's Ctrl-C finds it
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True,
                            preexec_fn=_default_sigint)  # fmt: skip
    try:
        assert "replay at http://127.0.0.1:" in proc.stdout.readline()  # blocks until served
        (server,) = _server_pids(proc.pid)
        proc.send_signal(signal.SIGINT if how == "ctrl-c" else signal.SIGKILL)
        proc.wait(timeout=30)
        deadline = time.monotonic() + 15
        while server in _server_pids() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert server not in _server_pids()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
