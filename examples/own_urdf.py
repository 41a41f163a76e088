"""Your own arm from its URDF file: load it, take the tool pose, track a line, view the run.

Run: python examples/own_urdf.py [URDF [TIP_LINK]]; writes out/own_urdf/replay.html. Without
arguments it loads the shipped robots/sixr.urdf as a stand-in for your file; the tip defaults
to the URDF's last frame.
"""

import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

import speedratio_pin as srp
from speedratio_pin.model.robot import ROBOTS_DIR
from speedratio_pin.viz.viewer import export_html

urdf, tip = (sys.argv[1:] + [None, None])[:2]
robot = srp.Robot.from_urdf(urdf or ROBOTS_DIR / "sixr.urdf", tip=tip)
q0 = robot.integrate(pin.neutral(robot.model), np.full(robot.nv, 0.4))  # your arm's current q
start = robot.tip_pose(q0)
task = srp.Task.line(start, [-0.1, 0.05, -0.05], duration=2.0, offsets=robot.points)
tracker = srp.Tracker(robot, task, lead="auto", kp=250.0, kv=70.0, limits=srp.Limits(2.0, 15.0))
run = srp.simulate(tracker, q0, rate=100.0)
print(f"{robot}: max position error {run.max_position_error:.3g} m")
print(f"peak joint velocity {np.abs(run.sample_dq).max():.3g} rad/s")
print("wrote", export_html(run, Path("out/own_urdf/replay.html")))
