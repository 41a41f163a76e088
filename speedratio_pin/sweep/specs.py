"""Run specs: small, picklable descriptions of one closed-loop run, and grids of them.

A spec is a plain dict of JSON values, ``{"task": {...}, "settings": {...}, "seed": n}``,
so that it is cheap to send to a worker and its :func:`spec_key` (a hash of its canonical JSON)
names the run in a records file (a rerun skips the keys already there).

Task specs (``"kind"``):

- ``{"kind": "lamina"}``: the paper's 6R lamina example (Sec. 4,
  :func:`~speedratio_pin.paper_example`);
- ``{"kind": "scenario", "name": "ur5-singular-start"}``: any other registered scenario
  (:func:`speedratio_pin.sim.scenarios.names`);
- ``{"kind": "file", "path": "/abs/task.toml", "sha256": "..."}``: a TOML task file, read
  where the run executes (a cluster needs a shared file system), checked against its hash;
- ``{"kind": "toml", "text": "...", "name": "..."}``: a task file's text (campaign tasks).

Settings (each optional; the scenario's own value where missing): ``kp`` [1/s²], ``kv``
[1/s], ``rate`` [Hz], ``hold`` (2 or 3), ``order`` (2 or 3; default: the hold, since a
third-order hold of a second-order command carries no jerk and equals the second-order hold),
``lead``, ``feedback`` ("reference" or "paper"), ``noise`` (std of Gaussian noise on the
measured joint angles [rad]), ``tolerance`` [m], ``gain_check`` (False: run gains the
tracker's check predicts unstable anyway, to measure them; True: they end as a GainsError).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from pathlib import Path

import numpy as np

from ..exceptions import TaskError
from ..sim.runfile import plain_json

__all__ = [
    "SETTINGS",
    "make_spec",
    "spec_key",
    "grid",
    "sample",
    "task_spec",
    "parse_axis",
]

#: Setting names a spec may carry, with their types.
SETTINGS = {
    "kp": float,
    "kv": float,
    "rate": float,
    "hold": int,
    "order": int,
    "lead": str,
    "feedback": str,
    "noise": float,
    "tolerance": float,
    "gain_check": bool,
}


def _setting(name: str, value):
    if name not in SETTINGS:
        raise TaskError(f"unknown sweep setting {name!r}", name, sorted(SETTINGS))
    kind = SETTINGS[name]
    if kind is str:
        return value if isinstance(value, str) else int(value)  # a lead may be an index
    if kind is bool:
        return bool(value)
    number = kind(value)
    if kind is float and not math.isfinite(number):
        raise TaskError(f"sweep setting {name} must be finite, got {value!r}", value)
    return number


def make_spec(task: dict, settings: dict | None = None, seed: int = 0) -> dict:
    """One run spec (module docstring), settings checked and typed."""
    settings = {k: _setting(k, v) for k, v in sorted((settings or {}).items())}
    return {"task": plain_json(dict(task)), "settings": settings, "seed": int(seed)}


def spec_key(spec: dict) -> str:
    """A stable name of the run: 16 hex digits of the SHA-256 of its canonical JSON."""
    text = json.dumps(plain_json(spec), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def task_spec(name: str) -> dict:
    """The task spec of a registered scenario's name (:mod:`..scenarios`) or a task-file path.

    ``example:NAME`` is a task file shipped with the package (:mod:`..example_tasks`).

    Raises:
        TaskError: ``name`` is neither (listing the scenario names), or an unknown example.
    """
    from ..sim import scenarios
    from ..taskfiles import examples as example_tasks

    if name.startswith(example_tasks.PREFIX):
        name = str(example_tasks.path(name))
    if name == "lamina":
        return {"kind": "lamina"}  # the spec (and spec key) sweeps have always written
    if name in scenarios.SCENARIOS:
        return {"kind": "scenario", "name": name}
    path = Path(name)
    if not path.is_file():
        raise TaskError(
            f"task {name!r} is neither a scenario nor a task file",
            name,
            [*scenarios.names(), "PATH.toml", "example:NAME"],
        )
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    return {"kind": "file", "path": str(path.resolve()), "sha256": digest}


def grid(tasks: list[dict], axes: dict, seeds: int = 1) -> list[dict]:
    """Every combination of the axes' values (a dict of name -> list), for each task and seed.

    The order is the nesting of ``tasks``, then the axes in the order given, then the seeds:
    the first axis varies slowest.
    """
    names = list(axes)
    specs = []
    for task in tasks:
        for values in itertools.product(*(axes[n] for n in names)):
            for seed in range(seeds):
                specs.append(make_spec(task, dict(zip(names, values)), seed))
    return specs


def sample(tasks: list[dict], ranges: dict, count: int, seed: int = 0, fixed=None) -> list[dict]:
    """``count`` random settings per task: each range (low, high[, "log"]) sampled uniformly.

    A range given as a list of values is sampled from those values. The sample is a pure
    function of ``seed``; run k of a task gets seed k.
    """
    rng = np.random.default_rng(seed)
    specs = []
    for task in tasks:
        for k in range(count):
            settings = dict(fixed or {})
            for name, rule in ranges.items():
                settings[name] = _draw(rng, rule)
            specs.append(make_spec(task, settings, k))
    return specs


def _draw(rng: np.random.Generator, rule):
    if isinstance(rule, list):
        return rule[int(rng.integers(len(rule)))]
    low, high, *scale = rule
    if scale and scale[0] == "log":
        return float(math.exp(rng.uniform(math.log(low), math.log(high))))
    return float(rng.uniform(low, high))


def parse_axis(text: str) -> list:
    """Values of one axis from the command line.

    ``"10,30,90"`` (a list), ``"1:3000:12:log"`` (12 log-spaced values), ``"0:100:11"``
    (11 evenly spaced values). Values that are not numbers stay strings ("auto", "theta2").

    Raises:
        TaskError: a fourth field other than "log".
    """
    parts = text.split(":")
    if len(parts) in (3, 4) and all(_is_number(p) for p in parts[:3]):
        low, high, count = float(parts[0]), float(parts[1]), int(parts[2])
        if len(parts) == 4 and parts[3] == "log":
            values = np.geomspace(low, high, count)
        elif len(parts) == 3:
            values = np.linspace(low, high, count)
        else:
            raise TaskError(f"axis {text!r}: the fourth field may only be 'log'", text)
        return [float(_round(v)) for v in values]
    return [_number_or_text(p) for p in text.split(",") if p]


def _round(value: float) -> float:
    """A grid value with 6 significant digits, so that it reads as typed in a table."""
    return float(f"{value:.6g}")


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _number_or_text(text: str):
    try:
        number = float(text)
    except ValueError:
        return text
    return int(number) if number.is_integer() and "." not in text and "e" not in text else number
