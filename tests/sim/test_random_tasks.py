"""Random rigid-body tasks from random start configurations: finite runs or typed errors.

For each arm, RUNS random starts inside the joint limits (fixed seeds) follow a random small
screw motion of the end effector (rest-to-rest quintic timing, the three default points) with
the automatic leading joint. Every run must either complete with all-finite arrays or raise a
:class:`SpeedRatioError` subclass; no other exception and no floating-point overflow.
"""

import collections
import warnings

import numpy as np
import pytest
from helpers import random_configuration, random_unit, run_is_finite, tip_pose, twist_about

from speedratio_pin import PolynomialTiming, Robot, SpeedRatioError, Task, Tracker, simulate
from speedratio_pin.paths import ScrewMotion

RUNS = 50
DURATION, RATE = 0.5, 100.0
#: Smallest rigid-motion singular value of the stacked point Jacobian, relative to the largest,
#: along a "well-conditioned" run (one that stays away from singular configurations).
CONDITIONED = 0.01
#: Upper arm + forearm length [m or the paper's units]: the error bar is 1e-4 of it, the
#: scenarios' 1e-4 m for an arm of about a metre.
ARM_LENGTH = {"sixr": 1.2 + 1.5, "ur5": 0.425 + 0.392, "panda": 0.316 + 0.384}


def _random_task(robot, q0, rng, rotate=True):
    """A small random screw of the tip: size relative to the robot's control-point triangle."""
    size = robot.points[1, 0]  # 10 % of the reach
    pose = tip_pose(robot, q0)
    omega = rng.uniform(0.0, 0.3) * random_unit(rng) * rotate  # [rad] over the motion
    through = pose.translation + rng.normal(scale=2 * size, size=3)
    translation = rng.uniform(0.0, 0.5 * size) * random_unit(rng)
    twist = twist_about(omega, through, rng.uniform(-0.3, 0.3) * size, translation)
    screw = ScrewMotion(twist, pose)
    timing = PolynomialTiming.rest_to_rest(DURATION, 0.0, 1.0, degree=5)
    return Task(screw.position, timing, robot.points, screw.orientation)


def _conditioning(robot, q):
    values = np.linalg.svd(robot.state(q).jacobians.reshape(-1, robot.nv), compute_uv=False)
    return values[5] / values[0]


def _campaign(name, seed, runs=RUNS, rotate=True):
    robot = Robot.from_example(name)
    rng = np.random.default_rng(seed)
    outcomes, errors, conditioned_errors, others = collections.Counter(), [], [], []
    for _ in range(runs):
        q0 = random_configuration(robot, rng)
        task = _random_task(robot, q0, rng, rotate)
        tracker = Tracker(robot, task, lead="auto", kp=250.0, kv=70.0)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error", RuntimeWarning)  # overflow / invalid in numpy
                run = simulate(tracker, q0, rate=RATE)
        except SpeedRatioError as exc:
            outcomes[type(exc).__name__] += 1
            continue
        except Exception as exc:  # noqa: BLE001 - counted and reported by the test
            outcomes["other"] += 1
            others.append(f"{type(exc).__name__}: {exc}")
            continue
        if not run_is_finite(run):
            outcomes["non-finite"] += 1
            continue
        outcomes["completed"] += 1
        errors.append(run.max_position_error)
        if min(_conditioning(robot, q) for q in run.q) > CONDITIONED:
            conditioned_errors.append(run.max_position_error)
    return {
        "outcomes": outcomes,
        "errors": np.array(errors),
        "conditioned_errors": np.array(conditioned_errors),
        "others": others,
    }


def _report(name, result):
    errors = result["errors"]
    quantiles = np.quantile(errors, [0.0, 0.5, 0.9, 1.0]) if len(errors) else []
    print(
        f"\n{name}: {dict(result['outcomes'])}; max position error min/median/p90/max = "
        f"{np.array2string(np.asarray(quantiles), precision=2)}; well-conditioned runs: "
        f"{len(result['conditioned_errors'])}, worst "
        f"{result['conditioned_errors'].max() if len(result['conditioned_errors']) else None}"
    )
    if result["others"]:
        print("  first other exception:", result["others"][0][:300])


def _check(name, result, runs=RUNS):
    outcomes = result["outcomes"]
    assert sum(outcomes.values()) == runs
    assert outcomes["other"] == 0, result["others"][:3]
    assert outcomes["non-finite"] == 0
    # small motions from random starts: most runs should complete
    assert outcomes["completed"] >= runs // 2, dict(outcomes)
    # away from singular configurations the tracker is accurate
    assert len(result["conditioned_errors"]) >= runs // 4
    assert result["conditioned_errors"].max() <= 1e-4 * ARM_LENGTH[name]


@pytest.mark.parametrize(("name", "seed"), [("sixr", 501), ("ur5", 502)])
def test_random_tasks_on_nonredundant_arms(name, seed):
    result = _campaign(name, seed)
    _report(name, result)
    _check(name, result)


def test_random_tasks_on_the_redundant_panda():
    result = _campaign("panda", 503)
    _report("panda", result)
    _check("panda", result)


def test_random_translations_on_the_redundant_panda():
    """Without rotation the tangents stay consistent (no rank-9 solve), yet runs diverge."""
    result = _campaign("panda", 504, runs=20, rotate=False)
    _report("panda (translations)", result)
    _check("panda", result, runs=20)
