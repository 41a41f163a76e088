"""The figures of the tracker's guarantees (limits, status, noise, singular starts, feedback).

    python tools/guarantees.py [limits|noise|near-singular|singular-start|knock|all] [--runs N]

Every figure is measured here, on the project's own API; nothing is hard-coded.
"""

from __future__ import annotations

import argparse
import collections
import time
import warnings
from dataclasses import replace

import numpy as np

import speedratio_pin as srp
from speedratio_pin.paths import ScrewMotion
from speedratio_pin.sim.scenarios import _tool_pose_and_lost_twist, singular_start

warnings.simplefilter("ignore", srp.LeadDwellWarning)
LIMITS = dict(velocity=3.14, acceleration=15.0)


def _unit(rng) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def random_task(robot, q0, rng, duration=2.0):
    """A 2-10 cm line or screw of the tool from its pose at q0, rest to rest over 2 s."""
    pose = robot.tip_pose(q0)
    length = rng.uniform(0.02, 0.10)
    v = length * _unit(rng)
    omega = rng.uniform(0.0, 0.5) * _unit(rng) if rng.uniform() < 0.5 else np.zeros(3)
    twist = np.concatenate([v - np.cross(omega, pose.translation), omega])
    screw = ScrewMotion(twist, pose)
    timing = srp.PolynomialTiming.rest_to_rest(duration, 0.0, 1.0, degree=5)
    return srp.Task(screw.position, timing, robot.points, screw.orientation)


def limits_figures(runs: int) -> None:
    """Random tasks on sixr, ur5, panda: limit violations, statuses, typed errors."""
    print(f"# Limits: {runs} random tasks per robot (2-10 cm line or screw over 2 s, lead auto,")
    print("# 3.14 rad/s, 15 rad/s², Δq̇/h counted, URDF ranges; 100 Hz; Tracker defaults)")
    total = collections.Counter()
    for name in ("sixr", "ur5", "panda"):
        robot = srp.Robot.from_example(name)
        rng = np.random.default_rng(10)
        low, high = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
        counts, reasons, worst = collections.Counter(), collections.Counter(), 0.0
        violations = collections.Counter()
        silent = 0
        for _ in range(runs):
            q0 = robot.configuration(rng.uniform(low, high))
            task = random_task(robot, q0, rng)
            tracker = srp.Tracker(robot, task, limits=srp.Limits(**LIMITS))
            try:
                run = srp.simulate(tracker, q0, rate=100.0)
            except srp.SpeedRatioError as exc:
                counts["typed error at start"] += 1
                reasons[type(exc).__name__] += 1
                continue
            counts[run.status] += 1
            violations.update(run.meta["violations"])
            if run.status == "failed":
                reasons[run.failure.split(" ")[0]] += 1
            silent += run.status == "succeeded" and run.max_position_error > 1e-3
            worst = max(worst, run.max_position_error if run.status == "succeeded" else 0.0)
        total.update(counts)
        print(
            f"{name:6s} {dict(counts)}  violations {dict(violations)}  silent failures {silent}"
            f"  worst succeeded {worst:.3g} m  failure kinds {dict(reasons)}"
        )
    print(f"total  {dict(total)}")
    ex = srp.paper_example()
    for rate in (30.0, 45.0, 60.0):
        tracker = ex.tracker(limits=replace(ex.limits, count_jumps=True))
        run = srp.simulate(tracker, ex.q0, rate=rate)
        print(
            f"lamina {rate:.0f} Hz kp 250 kv 70, Δq̇/h counted: {run.status}, max error "
            f"{run.max_position_error:.3g}, path {run.max_path_error:.3g}, delay "
            f"{run.max_delay:.3g} s, violations {run.meta['violations']}"
        )


def noise_figures() -> None:
    """Lamina under encoder noise; UR5 starting near its straight elbow."""
    ex = srp.paper_example()
    for sigma, bar in ((1e-6, 1e-5), (1e-5, 1e-4)):
        errors = [
            srp.simulate(ex.tracker(), ex.q0, rate=ex.rate, noise=sigma, seed=s).max_position_error
            for s in range(5)
        ]
        print(
            f"lamina, noise σ = {sigma:g} rad at every step: median max error over 5 seeds "
            f"{np.median(errors):.3g} (bar {bar:g}); per seed {[f'{e:.3g}' for e in errors]}"
        )
    start = singular_start("ur5")
    robot = start.robot
    elbow = robot.model.joints[robot.model.getJointId("elbow_joint")].idx_q
    _, twist = _tool_pose_and_lost_twist(robot, start.q0)
    for delta in (0.0, 1e-6, 1e-4):
        q0 = start.q0.copy()
        q0[elbow] += delta
        pose = robot.tip_pose(q0)
        screw = ScrewMotion(start.task.curve.screw.twist, pose)
        task = srp.Task(screw.position, start.task.timing, robot.points, screw.orientation)
        for jumps in (False, True):
            limits = replace(start.limits, count_jumps=jumps)
            run = srp.simulate(
                srp.Tracker(robot, task, kp=250.0, kv=70.0, limits=limits), q0, rate=100.0
            )
            print(
                f"ur5 elbow {delta:g} rad from straight, Δq̇/h {'counted' if jumps else 'free'}: "
                f"{run.status}, max error {run.max_position_error:.3g}, path "
                f"{run.max_path_error:.3g}, delay {run.max_delay:.3g} s, singular start "
                f"{bool(run.singular[0])}, violations {sum(run.meta['violations'].values())}"
            )


def near_singular_figures() -> None:
    """Paths that stay near a singularity: the UR5 wrist and the UR10."""
    cases = [("ur5", "wrist_2_joint", 0.0, "line"), ("ur10", "wrist_2_joint", 1e-8, "lost")]
    for name, joint, value, kind in cases:
        robot = srp.Robot.from_example(name)
        q0 = robot.configuration(np.array([0.0, -1.2, 1.5, -1.0, 0.0, 0.3]))
        q0[robot.model.joints[robot.model.getJointId(joint)].idx_q] = value
        pose = robot.tip_pose(q0)
        if kind == "line":
            twist = np.array([0.0, 0.0, 0.1, 0.0, 0.0, 0.0])
        else:
            _, lost = _tool_pose_and_lost_twist(robot, q0)
            twist = 0.1 * lost / np.linalg.norm(lost[:3] + np.cross(lost[3:], pose.translation))
        screw = ScrewMotion(twist, pose)
        timing = srp.PolynomialTiming.rest_to_rest(2.0, 0.0, 1.0, degree=3)
        task = srp.Task(screw.position, timing, robot.points, screw.orientation)
        limits = srp.Limits(velocity=3.14, acceleration=15.0)
        try:
            run = srp.simulate(srp.Tracker(robot, task, limits=limits), q0, rate=100.0)
            print(
                f"{name} {joint} = {value:g}, {kind}: {run.status} max error "
                f"{run.max_position_error:.3g}, path {run.max_path_error:.3g}, delay "
                f"{run.max_delay:.3g}, violations {sum(run.meta['violations'].values())}; "
                f"{run.failure[:160]}"
            )
        except srp.SpeedRatioError as exc:
            print(f"{name} {joint} = {value:g}, {kind}: refused, {type(exc).__name__}: {exc}")


def singular_start_figures() -> None:
    """Leaving the lamina's singular rest pose within 15 rad/s², Δq̇/h counted."""
    ex = srp.paper_example()
    for law in ("reference", "paper"):
        tracker = ex.tracker(feedback=law, limits=replace(ex.limits, count_jumps=True))
        run = srp.simulate(tracker, ex.q0, rate=ex.rate)
        jumps = np.abs(run.commands[:, 0] - run.dq[:-1]).max() * ex.rate
        print(
            f"lamina ({law} law), Δq̇/h counted: {run.status}, max path error "
            f"{run.max_path_error:.3g}, max delay {run.max_delay:.3g} s, max error "
            f"{run.max_position_error:.3g}, largest Δq̇/h {jumps:.3g} rad/s², max |q̈| "
            f"{np.abs(run.sample_ddq).max():.3g}"
        )


def knock_figures() -> None:
    """A 1e-3 rad knock on θ2 at t = 1 s: the error's measured decay rate."""
    ex = srp.paper_example()
    theta2 = ex.robot.velocity_names.index("theta2")
    for law in ("reference", "paper"):
        tracker = ex.tracker(feedback=law)
        tracker.set_period(1 / ex.rate)
        h, q, dq = 1 / ex.rate, ex.q0.copy(), np.zeros(6)
        times, errors = [], []
        for k in range(round(ex.duration * ex.rate)):
            if k == round(1.0 * ex.rate):
                q[theta2] += 1e-3
            command = tracker.step(k * h, q, dq)
            times.append(k * h)
            errors.append(np.linalg.norm(command.info.errors, axis=1).max())
            q = ex.robot.integrate(q, command.dq * h + command.ddq * h * h / 2)
            dq = command.dq + command.ddq * h
        times, errors = np.array(times), np.array(errors)
        after = (times >= 1.0) & (errors > 20 * errors[times < 1.0].max())
        fit = np.polyfit(times[after][:40], np.log(errors[after][:40]), 1)
        roots = np.sort(-np.roots([1, tracker.kv, tracker.kp]).real)
        print(
            f"knock 1e-3 rad on theta2 at t = 1 s ({law} law): measured decay "
            f"{-fit[0]:.3g} /s over {after.sum()} steps; implied by kp {tracker.kp:g}, kv "
            f"{tracker.kv:g}: roots {roots[0]:.3g} and {roots[1]:.3g} /s; the law's own "
            f"k_e = {tracker.feedback.decay_rate:.3g} /s, loop prediction "
            f"{tracker.stability.decay:.3g} /s"
        )


def main() -> None:
    """Print the chosen figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "which",
        nargs="?",
        default="all",
        choices=["limits", "noise", "near-singular", "singular-start", "knock", "all"],
    )
    parser.add_argument("--runs", type=int, default=200, help="random tasks per robot")
    args = parser.parse_args()
    start = time.perf_counter()
    figures = {
        "singular-start": singular_start_figures,
        "knock": knock_figures,
        "noise": noise_figures,
        "near-singular": near_singular_figures,
        "limits": lambda: limits_figures(args.runs),
    }
    for name, figure in figures.items():
        if args.which in (name, "all"):
            figure()
    print(f"({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
