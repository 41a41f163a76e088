"""The servos as a user of a real arm tries them (issue 12).

Noise, quantization, other rates and gains, a pose near a singularity, arms from
example-robot-data, jumps counted. Run: python tools/servo_checks.py; one line per closed loop:
status, trajectory and path error, delay, limit violations, and why a run failed.
"""

import warnings

import numpy as np

import speedratio_pin as srp
from speedratio_pin.sim import scenarios

QUANTUM = 2 * np.pi / 2**19


def report(label: str, run: srp.Run) -> None:
    """One line of a run's figures."""
    violations = sum(run.meta["violations"].values())
    print(
        f"{label:58s} {run.status:9s} err {run.max_position_error:.2e} "
        f"path {run.max_path_error:.2e} delay {run.max_delay:.3f} viol {violations} "
        f"{run.failure[:80]}"
    )


def panda_line() -> None:
    """The Panda's ready pose, a line, a fast velocity servo and a slow position servo."""
    panda = srp.Robot.from_example("panda")
    q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    task = srp.Task.line(panda.tip_pose(q0), [0.06, 0.1, -0.08], 2.0, panda.points)
    limits = srp.Limits(velocity=panda.velocity_limit, acceleration=10.0)
    for servo, rate in (("velocity", 250.0), ("position", 50.0)):
        tracker = srp.Tracker(panda, task, servo=servo, order=3, period=1 / rate, kp=400.0,
                              kv=40.0, limits=limits)  # fmt: skip
        run = srp.simulate(tracker, q0, rate=rate, noise=1e-5, quantization=QUANTUM,
                           tolerance=5e-3)  # fmt: skip
        report(f"panda line, {servo} {rate:g} Hz, kp 400, noise 1e-5, quantized", run)


def ur5_near_singular() -> None:
    """0.01 rad from the UR5's elbow singularity: the screw that leaves it, and another one."""
    ur5 = srp.Robot.from_example("ur5")
    start = scenarios.singular_start("ur5")
    q0 = start.q0.copy()
    q0[2] += 0.01
    limits = srp.Limits(velocity=ur5.velocity_limit, acceleration=15.0)
    twists = {"leaving": start.task.curve.screw.twist, "sideways": [0, 0.05, 0.05, 0, 0, 0]}
    for name, twist in twists.items():
        if name == "leaving":  # the scenario's screw, from this pose
            screw = srp.ScrewMotion(np.asarray(twist), ur5.tip_pose(q0))
            task = srp.Task(screw.position, start.task.timing, ur5.points, screw.orientation)
        else:
            task = srp.Task.screw(ur5.tip_pose(q0), twist, 2.0, ur5.points)
        for servo, plant in (("velocity", None), ("position", None), ("acceleration", None),
                             ("acceleration", "dynamic")):  # fmt: skip
            tracker = srp.Tracker(ur5, task, servo=servo, period=0.01, limits=limits)
            run = srp.simulate(tracker, q0, rate=100.0, noise=1e-6, plant=plant,
                               delay=1 if plant else 0)  # fmt: skip
            report(f"ur5 near-singular, {name} screw, {plant or servo}", run)


if __name__ == "__main__":
    warnings.simplefilter("ignore")
    panda_line()
    ur5_near_singular()
