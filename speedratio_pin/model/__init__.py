"""The robot: a URDF's kinematic chain on Pinocchio and its kinematic state.

- :mod:`.urdf`, :mod:`.urdf_chain`: loading a URDF and cutting the base → tip chain;
- :mod:`.robot`: :class:`~.robot.Robot`, its control points and :class:`~.robot.KinematicState`;
- :mod:`.kinematics`, :mod:`.coordinates`, :mod:`.frames`, :mod:`.control_points`: the
  derivative terms of the points (Eqs. 9-16), joint coordinates, frames, the three points;
- :mod:`.named_robots`: robots by name (the package's URDFs and example-robot-data);
- :mod:`.joints`: joints by velocity coordinate (names, ranges) for limits and leads.

May import: the base modules and :mod:`..maths`.
"""
