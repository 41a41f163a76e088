"""The compiled fraction on real arms: a 1 s line on each of example-robot-data, pybullet_data.

    python tools/real_arms.py [--names NAME ...] [--rate 100]

Per arm: the URDF loaded as a user would (``Robot.from_urdf``, its default tip, or where that is
ambiguous the first listed candidate whose name says tool, hand or end effector), a regular start
(of 50 seeded draws inside the ranges, the one where the smallest singular value of the points'
Jacobian is largest), a 5 cm rest-to-rest line of the tool in 1 s along a seeded direction (in
the plane a planar arm moves in; its orientation held, with three points, where the arm's task
rank is 6; one point otherwise), ``lead="auto"``, ``period=1/rate``, the URDF's velocity limits
and 15 rad/s². Printed: the joints, nq / nv, the run's status and max error, the fraction of
steps the compiled kernel took (``tracker.compiled_steps``) and the reasons the others took the
general path (``tracker.fallback_reasons``; what each means:
``speedratio_pin.compiled.fast.GENERAL_PATH``).
"""

from __future__ import annotations

import argparse
import re
import warnings
from pathlib import Path

import numpy as np
import pybullet_data

import speedratio_pin as srp
from speedratio_pin.exceptions import ModelError
from speedratio_pin.model.named_robots import example_robot_data_dir
from speedratio_pin.paths import ConstantOrientation

ERD = example_robot_data_dir()
PYBULLET = Path(pybullet_data.getDataPath())

#: name → (folder, URDF path in it, tip or None for the default).
ARMS: dict[str, tuple[Path, str, str | None]] = {
    "ur3": (ERD, "ur_description/urdf/ur3_robot.urdf", None),
    "ur5": (ERD, "ur_description/urdf/ur5_robot.urdf", None),
    "ur10": (ERD, "ur_description/urdf/ur10_robot.urdf", None),
    "ur5_limited": (ERD, "ur_description/urdf/ur5_joint_limited_robot.urdf", None),
    "ur5_gripper": (ERD, "ur_description/urdf/ur5_gripper.urdf", None),
    "panda": (ERD, "panda_description/urdf/panda.urdf", "panda_hand_tcp"),
    "kinova_jaco2": (ERD, "kinova_description/robots/kinova.urdf", "j2s6s200_end_effector"),
    "xarm7": (ERD, "xarm_description/urdf/xarm7.urdf", None),
    "z1": (ERD, "z1_description/urdf/z1.urdf", "gripperStator"),
    "so100": (ERD, "so_arm_description/urdf/so100.urdf", None),  # the default tip, its jaw,
    "so101": (ERD, "so_arm_description/urdf/so101.urdf", None),
    "b1_z1": (ERD, "b1_description/urdf/b1-z1.urdf", "gripperStator"),
    "anymal_kinova": (
        ERD, "anymal_b_simple_description/robots/anymal-kinova.urdf", "j2s6s200_end_effector",
    ),  # fmt: skip,
    "talos_left_arm": (ERD, "talos_data/robots/talos_left_arm.urdf", None),
    "tiago": (ERD, "tiago_description/robots/tiago.urdf", None),
    "tiago_no_hand": (ERD, "tiago_description/robots/tiago_no_hand.urdf", None),
    "tiago_dual": (ERD, "tiago_description/robots/tiago_dual.urdf", None),
    "tiago_pro": (ERD, "tiago_pro_description/robots/tiago_pro.urdf", None),
    "g1_arm": (ERD, "g1_description/urdf/g1_29dof_rev_1_0.urdf", None),
    "icub_arm": (ERD, "icub_description/robots/icub_reduced.urdf", "l_hand_dh_frame"),
    "pr2_arm": (ERD, "pr2_description/urdf/pr2.urdf", None),
    "baxter_arm": (ERD, "baxter_description/urdf/baxter.urdf", None),
    "romeo_arm": (ERD, "romeo_description/urdf/romeo_small.urdf", None),
    "centauro_arm": (ERD, "centauro_description/urdf/centauro.urdf", None),
    "double_pendulum": (ERD, "double_pendulum_description/urdf/double_pendulum.urdf", None),
    "double_pendulum_continuous": (
        ERD, "double_pendulum_description/urdf/double_pendulum_continuous.urdf", None,
    ),  # fmt: skip
    "double_pendulum_simple": (
        ERD, "double_pendulum_description/urdf/double_pendulum_simple.urdf", None,
    ),  # fmt: skip
    "asr_twodof": (ERD, "asr_twodof_description/urdf/TwoDofs.urdf", None),
    "finger_edu": (ERD, "finger_edu_description/robots/finger_edu.urdf", None),
    "solo12_leg": (ERD, "solo_description/robots/solo12.urdf", None),
    "borinot_arm": (ERD, "borinot_description/urdf/borinot_flying_arm_2.urdf", None),
    "hextilt_arm": (ERD, "hextilt_description/urdf/hextilt_flying_arm_5.urdf", None),
    "kuka_iiwa": (PYBULLET, "kuka_iiwa/model.urdf", None),
    "kuka_iiwa_vr": (PYBULLET, "kuka_iiwa/model_vr_limits.urdf", None),
    "franka_panda_pb": (PYBULLET, "franka_panda/panda.urdf", None),
    "xarm6": (PYBULLET, "xarm/xarm6_robot.urdf", None),
    "xarm6_gripper": (PYBULLET, "xarm/xarm6_with_gripper.urdf", None),
    "pendulum5": (PYBULLET, "pendulum5.urdf", None),
    "two_joint_fixed": (PYBULLET, "TwoJointRobot_w_fixedJoints.urdf", None),
    "two_joint": (PYBULLET, "TwoJointRobot_wo_fixedJoints.urdf", None),
}
TOOLISH = re.compile(r"tcp|tool|end_?effector|eef|ee_link|hand|gripper|wrist|palm|foot|tip", re.I)


def load(name: str, points=None) -> srp.Robot:
    """The arm ``name`` of :data:`ARMS`: its tip, or the first tool-like candidate if ambiguous."""
    folder, relative, tip = ARMS[name]
    path = folder / relative
    try:
        return srp.Robot.from_urdf(path, tip=tip, points=points)
    except ModelError as exc:
        choices = list(getattr(exc, "choices", None) or [])
        if tip is not None or not choices:
            raise
        tip = next((c for c in choices if TOOLISH.search(c)), choices[0])
        return srp.Robot.from_urdf(path, tip=tip, points=points)


def _start(robot: srp.Robot, rng) -> np.ndarray:
    """A regular start: the best conditioned of 50 draws inside the ranges (cut to ±π).

    Each draw stays 10 % of its range away from the range's ends.
    """
    low = np.maximum(np.where(np.isfinite(robot.lower), robot.lower, -np.pi), -np.pi)
    high = np.minimum(np.where(np.isfinite(robot.upper), robot.upper, np.pi), np.pi)
    middle, spread = (low + high) / 2, 0.4 * (high - low)

    def smallest(q):
        return np.linalg.svd(robot.state(q).jacobians.reshape(-1, robot.nv), compute_uv=False)[
            min(robot.task_rank, robot.nv) - 1
        ]

    draws = [robot.configuration(middle + rng.uniform(-1, 1, robot.nv) * spread) for _ in range(50)]
    return max(draws, key=smallest)


def line_run(name: str, rate: float = 100.0, seed: int = 0):
    """(robot, tracker, run) of the 1 s line on arm ``name`` (module docstring)."""
    robot = load(name)
    if robot.task_rank < 6:  # the orientation cannot be held: the position of one point
        robot = load(name, points=[[0.0, 0.0, 0.0]])
    rng = np.random.default_rng(seed)
    q0 = _start(robot, rng)
    pose = robot.tip_pose(q0)
    direction = rng.normal(size=3)
    if robot.motion_normal is not None:  # a planar arm: in the plane its points move in
        direction -= (direction @ robot.motion_normal) * robot.motion_normal
    if robot.nv < 3:  # a planar or 1-DOF chain: along the tool's own velocity
        direction = robot.state(q0).jacobians[0] @ np.ones(robot.nv)
        if not np.linalg.norm(direction) > 1e-9:
            raise srp.TaskError(f"the tip {robot.tip!r} does not move: it is on the joints' axes")
    line = srp.Line(robot.positions(q0)[0], direction)
    timing = srp.PolynomialTiming.rest_to_rest(1.0, 0.0, 0.05)
    orientation = ConstantOrientation(pose.rotation) if robot.num_points == 3 else None
    task = srp.Task(line, timing, robot.points, orientation)
    limits = srp.Limits(velocity=robot.velocity_limit, acceleration=15.0)
    tracker = srp.Tracker(robot, task, lead="auto", period=1 / rate, limits=limits)
    return robot, tracker, srp.simulate(tracker, q0, rate=rate)


def row(name: str, rate: float) -> str:
    """One Markdown row for arm ``name``."""
    try:
        robot, tracker, run = line_run(name, rate)
    except srp.SpeedRatioError as exc:
        return f"| {name} | — | — | {type(exc).__name__}: {str(exc)[:90]} | — | — |"
    steps = tracker.compiled_steps + tracker.general_steps
    fraction = tracker.compiled_steps / steps if steps else 0.0
    reasons = ", ".join(f"{k} ×{v}" for k, v in sorted(tracker.fallback_reasons.items()))
    status = run.status if run.status == "succeeded" else f"{run.status}: {run.failure[:60]}"
    return (
        f"| {name} | {robot.tip} | {robot.model.nq} / {robot.nv} | {status} | "
        f"{run.max_position_error:.2g} | {fraction:.1%} | {reasons} |"
    )


def main(argv=None) -> None:
    """Print the table for the arms asked for (all of :data:`ARMS` by default)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--names", nargs="+", choices=sorted(ARMS), default=list(ARMS))
    parser.add_argument("--rate", type=float, default=100.0)
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore")
    print("| arm | tip | nq / nv | run | max error [m] | compiled | general path: reasons |")
    print("|---|---|---|---|---|---|---|")
    for name in args.names:
        print(row(name, args.rate), flush=True)


if __name__ == "__main__":
    main()
