"""``speedratio-pin compile``: the kernels compiled (or loaded) ahead of time (issue 23)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from speedratio_pin.cli.main import main

ROOT = Path(__file__).resolve().parents[2]


def test_compile_loads_the_kernels_and_says_where_the_cache_is(capsys):
    assert main(["compile", "--json"]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures["trackers"] == 12 and figures["seconds"] > 0
    assert figures["compiled"] + figures["loaded"] >= 2
    assert figures["cache"] and all(Path(p).is_dir() for p in figures["cache"])


def test_compile_with_an_empty_cache_compiles_then_loads(tmp_path):
    """A fresh NUMBA_CACHE_DIR: the first run compiles into it (tens of seconds), the next loads."""
    pythonpath = os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])
    env = {**os.environ, "PYTHONPATH": pythonpath, "NUMBA_CACHE_DIR": str(tmp_path)}
    runs = []
    for _ in range(2):
        done = subprocess.run(
            [sys.executable, "-m", "speedratio_pin", "compile", "--json"], env=env,
            capture_output=True, text=True, check=True, timeout=900,
        )  # fmt: skip
        runs.append(json.loads(done.stdout))
    cold, warm = runs
    assert cold["compiled"] >= 2 and warm["compiled"] == 0 and warm["loaded"] >= 2
    assert all(Path(p).is_relative_to(tmp_path) for p in cold["cache"])
    print(f"cold {cold['seconds']:.1f} s, warm {warm['seconds']:.1f} s")
