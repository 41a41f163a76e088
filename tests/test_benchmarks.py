"""benchmarks/ runs against the package as it is: every method on every servo, the fast DLS.

Not timings (those live in benchmarks/run.py): a smoke test that the benchmark code still
imports, builds its scenes and runs its closed loops, so a change in the package cannot break
the benchmarks unseen.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"
sys.path.insert(0, str(BENCHMARKS))

import baselines_fast  # noqa: E402
import methods  # noqa: E402
import plant  # noqa: E402
import run as bench_run  # noqa: E402
import scenes  # noqa: E402


@pytest.fixture(scope="module")
def ur5_line():
    return scenes.build("ur5-line")


def test_the_scene_list_and_the_registry_spelling(capsys):
    assert bench_run.main(["--list"]) == 0
    listed = capsys.readouterr().out
    for name in ("lamina", "ur5-singular-start", "panda-singular-start", "ur5-line"):
        assert name in listed


@pytest.mark.parametrize("servo", list(plant.SERVOS))
def test_every_family_runs_on_every_servo(ur5_line, servo):
    servo = plant.SERVOS[servo]
    family = [
        methods.SpeedRatio(ur5_line, 3, servo),
        methods.ResolvedRateDLS(ur5_line, 1e-3, 0.5 * ur5_line.rate, servo),
        methods.ResolvedAccelerationDLS(ur5_line, 1e-3, servo),
    ]
    if methods.pink_available() is None:
        family.append(methods.PinkIK(ur5_line, 1e-6, servo=servo))
    for method in family:
        if servo.delay and not isinstance(method, methods.SpeedRatio):
            method = methods.DelayCompensated(method, ur5_line.robot, servo.delay, 0.01)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = plant.run(method, ur5_line, servo)
        # the harness's contract for every method: the whole task, finite errors, and the
        # final error under the scene's reach tolerance (Result.reached)
        assert result.failure is None and result.reached, (method.name, result.failure)
        assert np.all(np.isfinite(result.errors))
        if isinstance(method, methods.SpeedRatio):  # ours: on the path all along
            assert result.summary()["max_position_error"] < ur5_line.reach_tolerance
    if servo.plant == "dynamic":
        assert 0 < result.effort_fraction < 1


def test_the_fast_dls_baselines_equal_the_plain_one(ur5_line):
    plain = methods.ResolvedRateDLS(ur5_line, 1e-2, 50.0)
    rng = np.random.default_rng(11)
    for fast in (baselines_fast.NumpyDLS(ur5_line, 1e-2, 50.0),
                 baselines_fast.CompiledDLS(ur5_line, 1e-2, 50.0)):  # fmt: skip
        for _ in range(3):
            q = ur5_line.q0 + rng.normal(0, 0.05, 6)
            dq = rng.normal(0, 0.1, 6)
            a, b = plain.step(0.5, q, dq), fast.step(0.5, q, dq)
            np.testing.assert_allclose(b.dq, a.dq, rtol=1e-9, atol=1e-12)


def test_a_robot_without_inertias_skips_the_dynamic_table():
    lamina = scenes.build("lamina")
    assert "skipped" in plant.unavailable(plant.SERVOS["dynamic"], lamina)
    assert plant.unavailable(plant.SERVOS["velocity"], lamina) is None


def test_the_servo_cost_table_times_every_servo_with_and_without_a_period():
    """One repeat over 30 states of the UR5 line: every tracker timed, its period learned, its
    steps compiled (a regular line: every replayed step is a common one)."""
    import servo_costs

    built = {"ur5-line": scenes.build("ur5-line")}
    table = servo_costs.servo_costs(built, 1, 2, names=("ur5-line",), states_at_most=30)
    for rows in table.values():
        assert rows["floor_us"] > 0 and rows["dls_numpy_us"] > 0
        for kind in servo_costs.KINDS:
            for key in (f"{kind}_order2", f"{kind}_order3_learned"):
                assert rows[key]["median_us"] > 0 and rows[key]["compiled"] >= 0.9, (key, rows)
    assert "| ur5-line | velocity | 3 | learned |" in servo_costs.costs_markdown(table)
