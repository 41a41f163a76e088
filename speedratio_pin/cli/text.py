"""Long texts of the command line: its description, the commands' descriptions, epilog and notes.

``speedratio_pin.cli`` fills the paragraphs to 79 columns; indented lines stay as written.
"""

ERROR_DEFINITION = (
    "Position error, in every output: the largest distance |r_i - P_i| between a control point "
    "and its desired position, over the control points and over 10 sub-samples of every "
    "feedback interval (Run.max_position_error)."
)

DESCRIPTION = f"""\
Speed-ratio trajectory tracking (Ambike, Schmiedeler and Stanisic, ASME J. Mech. Design 2011)
on Pinocchio: the robot keeps the desired path's geometry, through ordinary singularities.

  speedratio-pin lamina --out out/lamina       the paper's 6R lamina run (Sec. 4)
  speedratio-pin track --task FILE.toml        a TOML task file on any URDF arm
  speedratio-pin scenario ur5-singular-start   a UR5 or Panda singular start or end
  speedratio-pin view out/lamina/run.npz       replay a saved run in the browser

{ERROR_DEFINITION}"""

LAMINA_DESCRIPTION = (
    "Rerun the paper's example (Sec. 4): the 6R starts at rest with its elbow straight (an "
    "ordinary singularity) and carries a triangular lamina whose corners follow a circle. "
    "Defaults are the paper's settings. Prints the summary; --out also writes the plots "
    "(Figs. 3 and 4), the run log, an HTML replay and the summary.\n\n" + ERROR_DEFINITION
)

TRACK_DESCRIPTION = (
    "Track the motion of a task file from its start pose q0, on a known robot or any "
    "URDF arm. The file sets the robot, start, lead, gains, rate, limits, timing and path; "
    "the options below override them."
)

TRACK_EPILOG = """\
task file format (TOML). Offsets [m] and rotation vectors [rad] are in world
axes, from the tool pose at q0, so that the motion starts where the robot is:

  robot = "ur5"          # a known robot name, or a URDF path
  tip = "tool0"          # optional, like points = [[x, y, z], ...], [locked]
  q0 = [0.3, -1.4, 1.6, -1.8, -1.57, 0.2]      # start configuration [rad]
  lead = "auto"          # or a joint name (default auto)
  rate = 100.0           # [Hz]; kp, kv (default 250, 70), order, hold
  [timing]
  duration = 3.0         # [s]; degree = 5 (default) or 3 (singular start)
  [limits]               # optional: velocity [rad/s], acceleration [rad/s^2]
  velocity = 3.0
  [path]
  type = "line"          # line: direction, length [m]
                         # circle: center (an offset), normal, angle [rad]
                         # screw: twist = [v at the tool, omega] in all
                         # waypoints: [{position = [..], rotation = [..]}]
  direction = [0.0, 0.0, 1.0]
  length = 0.1

Examples shipped with the package (the repository's examples/*.toml):

  speedratio-pin track --task example:ur5_waypoints
  speedratio-pin track --task example:panda_circle --out out/panda"""

SCENARIO_DESCRIPTION = (
    "Run a registered scenario (speedratio_pin.sim.scenarios) with its own settings. The "
    "singular ones start at rest in a singular configuration and leave it along the motion "
    "the arm cannot make at first order (singular-start), or run that motion backwards into "
    "the singularity (singular-end), at 100 Hz, kp 250, kv 70, lead auto, the URDF's "
    "velocity limits and 15 rad/s^2; lamina is the paper's run (the lamina command shows its "
    "settings)."
)

VIEW_DESCRIPTION = (
    "Replay a run.npz written by --out: live on 127.0.0.1 until Ctrl-C, or as a standalone "
    "HTML file with --html."
)

LAMINA_DWELL_NOTE = (
    "The paper has theta2 lead the entire motion. Its Fig. 1 is not in the text, and in this "
    "reconstruction of the arm theta2 and theta3 both reverse at t = 1.75 s. The paper's lead "
    "is kept; --lead auto switches lead before the dwell, at the same error."
)
