"""Figures for the robots people have: mimic fingers, torsos, long chains, planar arms, roots.

    python tools/joint_kinds.py

Every run: a 2 s rest-to-rest line of the tool at 100 Hz, the URDF velocity limits and
15 rad/s², Δq̇/h counted, ``lead="auto"``, default gains for the period. The cases and helpers
are those of ``tests/model/test_joint_kinds.py`` and ``tests/model/test_urdf_classes.py``.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
import test_joint_kinds as kinds  # noqa: E402

import speedratio_pin as srp  # noqa: E402


def show(name: str, run, order: int) -> None:
    """One line per run: status, errors, delay, largest step-to-step velocity change."""
    gap = f", order-3 continuation gap {kinds._continuation_gap(run):.1e}" if order == 3 else ""
    print(
        f"{name:30s} order {order}: {run.status:9s} max error {run.max_position_error:.2e} m, "
        f"delay {run.max_delay:.3g} s, max |Δq̇| {kinds._largest_step(run):.4f} "
        f"(a_max/rate {kinds.STEP:.2f}){gap}, violations {sum(run.meta['violations'].values())}"
        f" {run.failure[:80]}"
    )


def main() -> None:
    """Print the figures."""
    for label, (path, tip), angles in (
        ("PR2 arm + torso, z", kinds.PR2, kinds.PR2_ANGLES),
        ("TIAGo Pro arm + torso, z", kinds.TIAGO_PRO, kinds.TIAGO_PRO_ANGLES),
    ):
        robot = kinds._robot(path, tip)
        for order in (2, 3):
            show(label, kinds._line_run(robot, angles, [0, 0, 1], order), order)
    for label, (path, tip), cases in (
        ("TALOS arm + torso (9)", kinds.TALOS, kinds.TALOS_CASES),
        ("iCub arm + torso (10)", kinds.ICUB, kinds.ICUB_CASES),
    ):
        robot = kinds._robot(path, tip)
        for i, case in enumerate(cases):
            for order in (2, 3):
                show(f"{label} #{i}", kinds._line_run(robot, *case, order), order)
    for points, label in ((kinds.THREE_POINTS, "3 points"), ([[0.0, 0.0, 0.0]], "1 point")):
        robot = kinds._robot(kinds.PLANAR, points=points)
        angles = [0.3, 0.8, 0.7, 0.6, 0.5]
        show(f"planar 5R, {label}", kinds._line_run(robot, angles, [1, 1, 0], 2, 0.1), 2)
    panda = srp.Robot.from_example("panda", tip="panda_rightfinger")
    run = kinds._line_run(panda, [0.0, -0.4, 0.0, -2.0, 0.0, 1.8, 0.8], [0, 0, 1])
    fingers = {k: v for k, v in panda.locked.items() if "finger" in k}
    show("Panda, tip panda_rightfinger", run, 2)
    print(f"  {'':28s} finger joints held at {fingers} m (range [0, 0.04])")
    root = srp.Robot.from_example("spatial3r", root_joint="planar", points=[[0.0, 0.0, 0.0]])
    run = kinds._line_run(root, [0.1, 0.2, 0.3, 0.3, 0.8, -0.6], [1, 0.5, 0.3], 2, 0.05)
    show("planar-root spatial3r", run, 2)
    print(f"  {'':28s} leads used: {sorted({run.joint_names[k] for k in run.lead})}")
    for name, path in (
        ("so100", kinds.ERD / "so_arm_description/urdf/so100.urdf"),
        ("z1", kinds.ERD / "z1_description/urdf/z1.urdf"),
    ):
        try:
            robot = srp.Robot.from_urdf(path, tip=None if name == "so100" else "gripperStator")
            print(f"{name}: loads, tip {robot.tip!r}, nv {robot.nv}")
        except srp.SpeedRatioError as exc:
            print(f"{name}: {type(exc).__name__}: {exc}")



if __name__ == "__main__":
    main()
