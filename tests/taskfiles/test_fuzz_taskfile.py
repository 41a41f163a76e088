"""Fuzzed task files: hand-picked, random-value and raw-byte mutations of ``examples/*.toml``.

Every file either loads (and then gives a tracker and a task that evaluates) or raises a
:class:`SpeedRatioError` whose message is short (a huge value is echoed cut); none raises
anything else, takes longer than a few seconds, writes to the terminal or warns.
"""

import json
import math
import random
import signal
import sys
import time
import warnings
from pathlib import Path

import pytest

from speedratio_pin import SpeedRatioError
from speedratio_pin.taskfiles.taskfile import load_task_file

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

EXAMPLES = sorted((Path(__file__).resolve().parents[2] / "examples").glob("*.toml"))
SEED = 20110211
RANDOM_CASES = 220
BYTE_CASES = 120
CASE_SECONDS = 10.0  # per-case bound: a hang fails the case, not the suite
HUGE = 10**6  # characters of a huge string value
MESSAGE_CHARS = 1000  # longest error message: values are echoed cut short (checks.short)

_BARE = set("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-")


def _key(key: str) -> str:
    return key if key and set(key) <= _BARE else json.dumps(key)


def _value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(v)}" for k, v in value.items()) + "}"
    return "[" + ", ".join(_value(v) for v in value) + "]"


def dumps(spec: dict) -> str:
    """A small TOML writer: scalars and arrays at the top, one [table] per dict."""
    lines = [f"{_key(k)} = {_value(v)}" for k, v in spec.items() if not isinstance(v, dict)]
    for name, table in spec.items():
        if isinstance(table, dict):
            lines.append(f"[{_key(name)}]")
            lines += [f"{_key(k)} = {_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


HAND_PICKED = [
    ("q0", "abc"),
    ("q0", [1, "a", 3]),
    ("q0", [0.0] * 40),
    ("q0", [1e300] * 6),
    ("q0", [10.0] * 6),
    ("robot", 5),
    ("robot", ""),
    ("robot", "r2d2"),
    ("robot", "/etc/hostname"),
    ("robot", "/dev/null"),
    ("robot", "."),
    ("tip", 5),
    ("tip", "nope"),
    ("points", "abc"),
    ("points", [[0, 0, 0], [1, 0]]),
    ("points", [[0, 0, 0]] * 3),
    ("locked", [1, 2]),
    ("locked", {"elbow_joint": "x"}),
    ("locked", {"shoulder_pan_joint": 1e9}),
    ("locked", {"nope": 0.0}),
    ("root_joint", "wheels"),
    ("root_joint", 1),
    ("lead", 5.5),
    ("lead", True),
    ("lead", "nope"),
    ("lead", 99),
    ("rate", 1e9),
    ("rate", 0),
    ("rate", -100.0),
    ("rate", "fast"),
    ("rate", math.inf),
    ("kp", "250"),
    ("kp", -1.0),
    ("kp", 1e300),
    ("kv", math.nan),
    ("order", 4),
    ("order", 2.5),
    ("hold", 1),
    ("kpp", 250),
    ("timing.duration", 1e7),
    ("timing.duration", 0.0),
    ("timing.duration", -3.0),
    ("timing.duration", [1.0]),
    ("timing.degree", 5.9),
    ("timing.degree", 4),
    ("timing.degree", "5"),
    ("timing.hold", 3),
    ("limits.velocity", 0.0),
    ("limits.velocity", [1.0, 2.0]),
    ("limits.velocity", "fast"),
    ("limits.acceleration", -1),
    ("limits.jerk", 1.0),
    ("path.type", "spline"),
    ("path.type", 5),
    ("path.waypoints", 5),
    ("path.waypoints", []),
    ("path.waypoints", [5]),
    ("path.waypoints", [{"position": [0.0, 0.0, 0.0]}]),
    ("path.waypoints", [{"positon": [0.1, 0.0, 0.0]}]),
    ("path.waypoints", [{"position": [0.1, 0.0, 0.0]}] * 5000),
    ("path.direction", [0.0, 0.0, 0.0]),
    ("path.direction", "up"),
    ("path.length", 0.0),
    ("path.length", 1e308),
    ("path.center", [0.0, 0.0, 0.0]),
    ("path.center", [1e300, 0.0, 0.0]),
    ("path.normal", [0.0, 0.0, 0.0]),
    ("path.angle", 1e20),
    ("path.twist", [0.0] * 6),
    ("path.twist", [1e200] * 6),
    ("path.radius", 1.0),
    ("timing", 5),
    ("path", "line"),
    ("limits", [1, 2]),
    # integers too large for a float, and huge values: a typed error that echoes a short repr
    ("rate", 10**400),
    ("q0", [10**400] * 6),
    ("lead", 10**400),
    ("locked", {"elbow_joint": 10**400}),
    ("points", [[10**400, 0, 0], [0, 0, 0], [0, 0, 1]]),
    ("limits.velocity", 10**400),
    ("timing.duration", 10**400),
    ("path.length", 10**400),
    ("path.waypoints", [{"position": [10**400, 0.0, 0.0]}]),
    ("robot", "x" * HUGE),
    ("tip", "x" * HUGE),
    ("lead", "x" * HUGE),
    ("root_joint", "x" * HUGE),
    ("path.type", "x" * HUGE),
    ("locked", {"x" * HUGE: 0.0}),
    ("x" * HUGE, 1),
    ("timing.duration", ["x" * HUGE]),
]
RAW_PICKED = [
    b"\xff\xfe\x00robot = 'ur5'\n",
    b'robot = "ur5\xc3\x28"\n',
    b"[[[[[[[[[[" * 200,
    b"q0 = " + b"[" * 5000 + b"]" * 5000,
    b"",
    b"robot = 'ur5'\n[timing]\nduration = 1.0\n",
    b"\x00" * 64,
    b"rate = " + b"1" * 5001 + b"\n",  # past Python's int-string conversion limit
    b"robot = 'ur5'\nq0 = [" + b"9" * 5001 + b"]\n",
]


def _set(spec: dict, dotted: str, value) -> dict:
    spec = json.loads(json.dumps(spec))  # deep copy (task files hold JSON-like values)
    *tables, key = dotted.split(".")
    where = spec
    for table in tables:
        if not isinstance(where.get(table), dict):
            where[table] = {}
        where = where[table]
    where[key] = value
    return spec


def _random_value(rng: random.Random):
    pool = [
        lambda: rng.choice([0, 1, -1, 2, 3, 5, 10**6, -(10**9), 2**62]),
        lambda: rng.choice([0.0, -0.0, 1e-300, 1e300, -1e308, math.nan, math.inf, -math.inf]),
        lambda: rng.uniform(-10, 10),
        lambda: rng.choice(["", "auto", "ur5", "panda", "abc", "line", "x" * 300, "é"]),
        lambda: rng.choice([True, False]),
        lambda: [rng.uniform(-2, 2) for _ in range(rng.choice([0, 1, 2, 3, 6, 7, 9]))],
        lambda: [rng.choice([1, "a", 2.5, True]) for _ in range(3)],
        lambda: {"position": [rng.uniform(-0.2, 0.2) for _ in range(3)]},
        lambda: [{"position": [rng.uniform(-0.2, 0.2) for _ in range(3)]}],
        lambda: [[rng.uniform(-1, 1) for _ in range(3)] for _ in range(rng.choice([1, 2, 3]))],
    ]
    return rng.choice(pool)()


def _paths(spec: dict) -> list[str]:
    out = []
    for key, value in spec.items():
        out.append(key)
        if isinstance(value, dict):
            out += [f"{key}.{inner}" for inner in value]
    return out


def _jitter(value, rng: random.Random):
    """Numbers scaled by a factor in [0.8, 1.2]: mostly still a valid task."""
    if isinstance(value, bool) or isinstance(value, str):
        return value
    if isinstance(value, (int, float)):
        return type(value)(value * rng.uniform(0.8, 1.2)) if isinstance(value, float) else value
    if isinstance(value, list):
        return [_jitter(v, rng) for v in value]
    if isinstance(value, dict):
        return {k: _jitter(v, rng) for k, v in value.items()}
    return value


def _mutate(spec: dict, rng: random.Random) -> dict:
    spec = json.loads(json.dumps(spec))
    if rng.random() < 0.3:
        return _jitter(spec, rng)
    for _ in range(rng.choice([1, 1, 2, 3])):
        paths = _paths(spec)
        action = rng.random()
        if action < 0.15 and paths:  # delete a key
            *tables, key = rng.choice(paths).split(".")
            where = spec
            for table in tables:
                where = where[table]
            del where[key]
        elif action < 0.25:  # a new key, near a real one
            base = rng.choice(paths) if paths else "rate"
            spec = _set(spec, base + rng.choice(["x", "_", "s"]), _random_value(rng))
        else:
            spec = _set(spec, rng.choice(paths) if paths else "robot", _random_value(rng))
    return spec


def _cases() -> list[tuple[str, bytes]]:
    rng = random.Random(SEED)
    bases = {p.stem: p.read_bytes() for p in EXAMPLES}
    specs = {name: tomllib.loads(text.decode()) for name, text in bases.items()}
    cases = [(f"example:{name}", text) for name, text in bases.items()]
    for name, spec in specs.items():
        for dotted, value in HAND_PICKED:
            label = f"{name}:{dotted[:30]}={str(value)[:30]}"
            cases.append((label, dumps(_set(spec, dotted, value))))
    cases += [(f"raw{i}", raw) for i, raw in enumerate(RAW_PICKED)]
    names = sorted(specs)
    for i in range(RANDOM_CASES):
        name = rng.choice(names)
        cases.append((f"random{i}:{name}", dumps(_mutate(specs[name], rng))))
    for i in range(BYTE_CASES):
        name = rng.choice(names)
        data = bytearray(bases[name])
        for _ in range(rng.choice([1, 2, 4, 8])):
            position = rng.randrange(len(data))
            kind = rng.random()
            if kind < 0.4:
                data[position] = rng.randrange(256)
            elif kind < 0.7:
                del data[position]
            else:
                data[position:position] = bytes([rng.randrange(256)])
        cases.append((f"bytes{i}:{name}", bytes(data)))
    return [(label, text.encode() if isinstance(text, str) else text) for label, text in cases]


class _Timeout(Exception):
    pass


def _alarm(signum, frame):
    raise _Timeout


def _exercise(path: Path) -> None:
    scenario = load_task_file(path)
    scenario.tracker()
    task = scenario.task
    for t in (0.0, 0.5 * scenario.duration, scenario.duration):
        assert all(math.isfinite(x) for x in task.time_derivatives(t, 3).ravel())


@pytest.mark.skipif(not hasattr(signal, "setitimer"), reason="needs SIGALRM")
def test_fuzzed_task_files_give_typed_errors_only(tmp_path, capfd):
    cases = _cases()
    assert len(cases) >= 300
    untyped, hangs, stray, verbose, loaded, typed = [], [], [], [], 0, 0
    previous = signal.signal(signal.SIGALRM, _alarm)
    started = time.perf_counter()
    try:
        for i, (label, data) in enumerate(cases):
            path = tmp_path / f"case{i}.toml"
            path.write_bytes(data)
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                signal.setitimer(signal.ITIMER_REAL, CASE_SECONDS)
                try:
                    _exercise(path)
                    loaded += 1
                except _Timeout:
                    hangs.append(label)
                except SpeedRatioError as exc:
                    typed += 1
                    if len(str(exc)) > MESSAGE_CHARS:
                        verbose.append(f"{label}: {len(str(exc))} characters: {str(exc)[:200]}")
                except Exception as exc:  # noqa: BLE001
                    untyped.append(f"{label}: {type(exc).__name__}: {exc}"[:300])
                finally:
                    signal.setitimer(signal.ITIMER_REAL, 0)
            out, err = capfd.readouterr()
            if out or err or caught:
                stray.append(f"{label}: {(out + err)[:200]!r} {[str(w.message) for w in caught]}")
    finally:
        signal.signal(signal.SIGALRM, previous)
    elapsed = time.perf_counter() - started
    print(f"{len(cases)} cases: {loaded} loaded, {typed} typed errors in {elapsed:.1f} s")
    assert untyped == [], untyped
    assert hangs == [], hangs
    assert stray == [], stray
    assert verbose == [], verbose
    assert loaded >= 20 and typed >= 200  # both outcomes are exercised


def test_huge_values_give_short_typed_errors(tmp_path):
    """A 10 MB value is echoed cut to a short repr; a 5001-digit integer is a TaskError."""
    from speedratio_pin import TaskError
    from speedratio_pin.checks import ECHO_LIMIT, short

    path = tmp_path / "huge.toml"
    path.write_text('robot = "ur5"\nrate = "' + "x" * 10_000_000 + '"\n', "utf-8")
    with pytest.raises(TaskError, match="'rate' must be a finite number, got 'xxx") as error:
        load_task_file(path)
    assert len(str(error.value)) < 200 and str(error.value).endswith("x…")
    path.write_text("rate = " + "1" * 5001 + "\n", "utf-8")
    with pytest.raises(TaskError, match="has an integer too long to read"):
        load_task_file(path)
    assert short(10**5000) == f"<an integer of {(10**5000).bit_length()} bits>"
    nested: list = []
    for _ in range(100_000):
        nested = [nested]
    assert short(nested) == "<a list nested too deeply to show>"
    assert len(short("y" * 10**6)) == ECHO_LIMIT and short([1, 2]) == "[1, 2]"
