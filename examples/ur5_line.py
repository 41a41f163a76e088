"""A UR5 moves its tool along a straight line from where it stands, at 100 Hz.

Run: python examples/ur5_line.py; writes an HTML replay there. On a real arm, read
q0 from it and call tracker.step(t, q, dq) once per cycle (README, "The loop").
"""

from pathlib import Path

import numpy as np

import speedratio_pin as srp
from speedratio_pin.viz.viewer import export_html

out = Path("out/ur5_line")
robot = srp.Robot.from_example("ur5")  # tip tool0; 3 control points on the tool
q0 = [0.3, -1.4, 1.6, -1.8, -1.57, 0.2]  # the arm's current joint angles [rad]
start = robot.tip_pose(q0)  # the current tool pose
task = srp.Task.line(start, [0.0, 0.1, 0.1], duration=2.0, offsets=robot.points)  # [m], [s]
limits = srp.Limits(velocity=3.14, acceleration=15.0)  # [rad/s], [rad/s^2]
tracker = srp.Tracker(robot, task, lead="auto", kp=250.0, kv=70.0, limits=limits)
run = srp.simulate(tracker, q0, rate=100.0)
print(f"max position error {run.max_position_error:.3g} m")
print(f"peak joint velocity {np.abs(run.sample_dq).max():.3g} rad/s")
print("wrote", export_html(run, out / "replay.html", robot="ur5", task="line"))
