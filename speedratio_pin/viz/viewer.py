"""Browser replay of a :class:`~speedratio_pin.sim.simulate.Run` with meshcat: HTML page and server.

:func:`export_html` writes a standalone page and :func:`serve` serves a live replay; both run
the looping meshcat animation of :func:`~speedratio_pin.viz.scene.draw_run` (the robot, the
control points and the paths), with play, pause and scrub controls. The HTML replay opens with
its controls shown, a legend and a page title naming the robot and the task. Only this module
imports meshcat, itself and through :mod:`speedratio_pin.viz.scene`, whose public names are
importable from here. The meshcat server is a subprocess bound to 127.0.0.1 that
:func:`meshcat_server` kills on exit (and that exits by itself when its parent process dies).
"""

from __future__ import annotations

import atexit
import contextlib
import math
import queue
import re
import subprocess
import sys
import tempfile
import threading
import time
import warnings
import webbrowser
from collections.abc import Iterator
from functools import partial
from html import escape
from pathlib import Path

import numpy as np
import zmq

with warnings.catch_warnings():  # meshcat 0.3.2 imports the deprecated zmq.eventloop.ioloop
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat
    from meshcat.visualizer import ViewerWindow

from ..exceptions import ViewerError
from ..sim.simulate import Run
from .scene import CAMERA_FOV as CAMERA_FOV
from .scene import CAMERA_VIEW as CAMERA_VIEW
from .scene import DEFAULT_COLOR as DEFAULT_COLOR
from .scene import DESIRED_COLOR, LAMINA_COLOR, TRACED_COLOR, draw_run
from .scene import ROOT as ROOT

__all__ = ["meshcat_server", "draw_run", "export_html", "serve"]

# meshcat's own server (web server bound to 127.0.0.1), exiting when its stdin (our pipe) closes.
_LAUNCHER = """import functools, os, sys, threading, tornado.web as w
threading.Thread(target=lambda: (sys.stdin.buffer.read(), os._exit(0)), daemon=True).start()
w.Application.listen = functools.partialmethod(w.Application.listen, address="127.0.0.1")
import meshcat.servers.zmqserver as z
z.main()
"""


class _Window(ViewerWindow):
    """A meshcat window on a running server whose ZMQ requests time out instead of hanging."""

    def __init__(self, proc: subprocess.Popen, urls: dict, timeout: float):
        self.server_proc, self.zmq_url, self.web_url = proc, urls["zmq_url"], urls["web_url"]
        self._timeout_ms = int(timeout * 1000)
        self.connect_zmq()

    def connect_zmq(self):  # noqa: D102
        self.zmq_socket = self.context.socket(zmq.REQ)
        for option in (zmq.RCVTIMEO, zmq.SNDTIMEO):
            self.zmq_socket.setsockopt(option, self._timeout_ms)
        self.zmq_socket.setsockopt(zmq.LINGER, 0)
        self.zmq_socket.connect(self.zmq_url)


def _stop(proc: subprocess.Popen) -> None:
    with contextlib.suppress(OSError):
        if proc.stdin is not None:
            proc.stdin.close()
    if proc.poll() is None:
        proc.kill()
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(timeout=10)


def _pump(stream, lines: queue.Queue) -> None:
    """Forward the server's stdout lines to ``lines`` (then None), so that it never blocks."""
    with contextlib.suppress(ValueError, OSError):
        for line in iter(stream.readline, b""):
            lines.put(line.decode(errors="replace").strip())
    lines.put(None)


def _server_urls(lines: queue.Queue, errors, timeout: float) -> dict[str, str]:
    """The server's zmq_url and web_url, read from its output lines within ``timeout``."""
    urls: dict[str, str] = {}
    deadline = time.monotonic() + timeout
    while len(urls) < 2:
        try:
            line = lines.get(timeout=max(deadline - time.monotonic(), 0.0))
        except queue.Empty:
            raise ViewerError(f"the meshcat server did not start in {timeout} s") from None
        if line is None:
            errors.seek(0)
            detail = errors.read().decode(errors="replace")[-2000:]
            raise ViewerError(f"the meshcat server exited: {detail}")
        if match := re.fullmatch(r"(zmq_url|web_url)=(\S+)", line):
            urls[match[1]] = match[2]
    return urls


@contextlib.contextmanager
def meshcat_server(timeout: float = 30.0) -> Iterator[meshcat.Visualizer]:
    """Start a meshcat server subprocess on 127.0.0.1 and connect a visualizer to it.

    The server is killed and waited for when the ``with`` block exits, however it exits; no
    call waits for a browser, and every request to the server times out after ``timeout``.

    Args:
        timeout: seconds to wait for the server to start, and for each request.

    Yields:
        The ``meshcat.Visualizer``; ``vis.window.server_proc`` is the server process.

    Raises:
        ViewerError: the meshcat server did not start within ``timeout`` seconds, or exited.
    """
    errors = tempfile.TemporaryFile()
    proc = subprocess.Popen(
        [sys.executable, "-u", "-c", _LAUNCHER],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=errors,
    )
    lines: queue.Queue = queue.Queue()
    pump = threading.Thread(target=_pump, args=(proc.stdout, lines), daemon=True)
    pump.start()
    cleanup, window = partial(_stop, proc), None
    atexit.register(cleanup)
    try:
        window = _Window(proc, _server_urls(lines, errors, timeout), timeout)
        yield meshcat.Visualizer(window=window)
    finally:
        if window is not None:
            window.zmq_socket.close(linger=0)
        cleanup()
        atexit.unregister(cleanup)
        pump.join(timeout=5)
        if proc.stdout is not None:
            proc.stdout.close()
        errors.close()


def _as_run(run: Run | str | Path) -> Run:
    return run if isinstance(run, Run) else Run.load(run)  # RunFileError if missing/corrupt


def export_html(
    run: Run | str | Path,
    path: str | Path,
    *,
    fps: float = 30.0,
    play: bool = True,
    loop: bool = True,
    at: float | None = None,
    robot: str | None = None,
    task: str | None = None,
    mesh_folders=(),
) -> Path:
    """Write a standalone HTML replay of ``run`` (a Run or a run file) to ``path``.

    The file embeds meshcat's viewer and the whole scene, so it opens from disk without a server
    or network access. A meshcat server runs only while the scene is built. The page opens with
    the animation controls shown (play, pause, reset, time) and a legend; its title names the
    robot and the task.

    Args:
        run: the run, or the path of a run file.
        path: the HTML file to write (missing parent folders are created).
        fps: animation frames per second.
        play: start the animation when the page opens.
        loop: repeat the animation until paused (else it plays once and stops at the end).
        at: run time [s] of the pose shown before (or without) playing; default the start.
        robot: robot name for the title and legend (default ``run.meta["robot"]`` or the
            URDF's file name).
        task: task name for the title and legend (default ``run.meta["task"]``).
        mesh_folders: more folders holding ROS packages; meshes are read only under the
            URDF's package roots (:mod:`.meshes`), and a skipped one is drawn as a box.

    Returns:
        The path written.

    Raises:
        RunFileError: ``run`` is the path of a missing or corrupt run file.
        ModelError: the run's URDF is missing.
    """
    run, path = _as_run(run), Path(path)
    with meshcat_server() as vis:
        animation = draw_run(vis, run, fps=fps, at=at, mesh_folders=mesh_folders)
        vis.set_animation(animation, play=play, repetitions=math.inf if loop else 1)
        html = _decorate(vis.static_html(), run, robot, task)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(html, encoding="utf-8")
    return path


#: Width of meshcat's controls (dat.GUI) [px]: the 3D view sits left of them, beside the legend.
PANEL_WIDTH = 245
_PAGE_STYLE = f"""
body {{ background: #e9ecf2; }}
#meshcat-pane {{ width: calc(100vw - {PANEL_WIDTH}px); }}
#speedratio-legend {{ position: fixed; right: 0; bottom: 0; width: {PANEL_WIDTH}px;
  box-sizing: border-box; padding: 10px 12px; background: #ffffff;
  border-top: 1px solid #b8bcc6; font: 13px/1.45 system-ui, sans-serif; color: #1d2330; }}
#speedratio-legend .title {{ font-weight: 600; font-size: 14px; }}
#speedratio-legend .settings {{ color: #4a5262; font-size: 12px; margin-bottom: 6px; }}
#speedratio-legend .key {{ display: inline-block; width: 26px; height: 7px; margin-right: 8px;
  border-radius: 4px; vertical-align: middle; }}
#speedratio-legend .dot {{ width: 11px; height: 11px; border-radius: 6px;
  margin: 0 15px 0 7px; }}
#speedratio-legend .hint {{ color: #4a5262; font-size: 12px; margin-top: 6px; }}
"""


def _hex(color: int) -> str:
    return f"#{color:06x}"


def _decorate(html: str, run: Run, robot: str | None, task: str | None) -> str:
    """The static meshcat page with a title, a legend and the controls opened."""
    from .plots import run_names, run_title

    robot, task = run_names(run, robot, task)
    title = escape(f"{robot}, {task}: speedratio-pin replay")
    count = int(run.meta.get("num_points") or np.asarray(run.positions).shape[1])
    points = "control points and their triangle" if count == 3 else "control point"
    legend = f"""<div id="speedratio-legend">
  <div class="title">{escape(f"{robot}, {task}")}</div>
  <div class="settings">{escape(run_title(run, robot, task).split(": ", 1)[-1])}<br>
    max position error {run.max_position_error:.3g}</div>
  <div><span class="key" style="background:{_hex(DESIRED_COLOR)};opacity:0.55"></span>desired
    paths</div>
  <div><span class="key" style="background:{_hex(TRACED_COLOR)};height:3px"></span>generated
    paths</div>
  <div><span class="key dot" style="background:{_hex(LAMINA_COLOR)}"></span>{points}</div>
  <div class="hint">Above: Animations, default: play, pause, reset and the time
    slider. Drag the view to orbit, scroll to zoom.</div>
</div>
<style>{_PAGE_STYLE}</style>
<script>
  // meshcat's controls open (closed by default; the Animations folder is open), Scene closed
  if (typeof viewer !== "undefined" && viewer.gui) {{
    viewer.gui.open();
    if (viewer.scene_tree && viewer.scene_tree.folder) {{ viewer.scene_tree.folder.close(); }}
  }}
</script>
"""
    html, titled = re.subn(r"<title>.*?</title>", f"<title>{title}</title>", html, count=1)
    if not titled:
        html = html.replace("<head>", f"<head><title>{title}</title>", 1)
    head, body_end, tail = html.rpartition("</body>")
    if not body_end:
        raise ViewerError("meshcat's static HTML has no </body>; cannot add the legend")
    return head + legend + body_end + tail


def serve(
    run: Run | str | Path,
    open_browser: bool = False,
    fps: float = 30.0,
    duration: float | None = None,
    mesh_folders=(),
) -> None:
    """Serve a live replay of ``run`` on 127.0.0.1 until Ctrl-C (or for ``duration`` seconds).

    Prints the URL; the animation plays when a browser connects. The server is shut down on
    return, on Ctrl-C and on errors.

    Args:
        run: the run, or the path of a run file.
        open_browser: also open the URL in the default web browser.
        fps: animation frames per second.
        duration: stop after this many seconds (default: run until interrupted).
        mesh_folders: more folders holding ROS packages (:mod:`.meshes`).

    Raises:
        RunFileError: ``run`` is the path of a missing or corrupt run file.
        ModelError: the run's URDF is missing.
    """
    run = _as_run(run)
    with meshcat_server() as vis:
        animation = draw_run(vis, run, fps=fps, mesh_folders=mesh_folders)
        vis.set_animation(animation, play=True, repetitions=math.inf)
        print(f"replay at {vis.url()} (Ctrl-C to stop)", flush=True)
        if open_browser:
            webbrowser.open(vis.url(), new=2)
        deadline = None if duration is None else time.monotonic() + duration
        try:
            while deadline is None or time.monotonic() < deadline:
                if vis.window.server_proc.poll() is not None:
                    raise ViewerError("the meshcat server exited unexpectedly")
                time.sleep(0.2)
        except KeyboardInterrupt:
            print("stopped", flush=True)
