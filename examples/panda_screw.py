"""A Panda (7 joints) moves its hand along a screw: turning while it rises and advances.

Run: python examples/panda_screw.py; writes an HTML replay there. The 9x9 stacked
system of a 7-joint arm has a null space: the speed ratios are its minimum-norm solution.
"""

from pathlib import Path

import numpy as np

import speedratio_pin as srp
from speedratio_pin.viz.viewer import export_html

out = Path("out/panda_screw")
robot = srp.Robot.from_example("panda")  # tip panda_hand_tcp; the fingers are locked
q0 = [0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785]  # the arm's current joint angles [rad]
twist = [0.05, 0.0, 0.05, 0.0, 0.0, 0.6]  # whole motion: v at the hand [m], omega [rad]
task = srp.Task.screw(robot.tip_pose(q0), twist, duration=2.0, offsets=robot.points)
limits = srp.Limits(velocity=2.0, acceleration=15.0)  # [rad/s], [rad/s^2]
tracker = srp.Tracker(robot, task, lead="auto", kp=250.0, kv=70.0, limits=limits)
run = srp.simulate(tracker, q0, rate=100.0)
print(f"max position error {run.max_position_error:.3g} m")
print(f"peak joint velocity {np.abs(run.sample_dq).max():.3g} rad/s")
print("wrote", export_html(run, out / "replay.html", robot="panda", task="screw"))
