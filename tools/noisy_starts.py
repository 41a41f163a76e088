"""Singular starts as a user meets them, on the example-robot-data UR5 and Panda.

Encoder noise and quantization (2π/2¹⁹), other rates with the default gains, a start a little
off the singular pose, velocity servos, and a limiter passed in. Prints one line per run:
status, max position and path error [m], limit violations, and how many steps the compiled
path answered. ``python tools/noisy_starts.py``
"""

from __future__ import annotations

import warnings

import numpy as np

import speedratio_pin as srp
from speedratio_pin.sim import scenarios


def run(scenario, q0, rate, servo, noise, **settings) -> str:
    """One closed-loop run, summarised in a line (a refused start: its typed error)."""
    tracker = scenario.tracker(kp=None, kv=None, period=1 / rate, servo=servo, **settings)
    try:
        log = srp.simulate(tracker, q0, rate=rate, noise=noise, seed=1, plant=servo,
                           quantization=2 * np.pi / 2**19)  # fmt: skip
    except srp.SpeedRatioError as error:
        return f"refused: {type(error).__name__}: {str(error)[:90]}"
    fast = "-" if tracker._fast is None else int(tracker._fast.counts[0])
    return (f"{log.status} pos {log.max_position_error:.2e} path {log.max_path_error:.2e} "
            f"violations {sum(log.meta['violations'].values())} compiled {fast}")  # fmt: skip


def main() -> None:
    """Every combination, one line each."""
    warnings.simplefilter("ignore")
    for name in ("ur5-singular-start", "panda-singular-start"):
        scenario = scenarios.get(name)
        robot = scenario.robot
        for offset in (0.0, 2e-5):
            shift = np.random.default_rng(3).normal(0, offset, robot.nv)
            q0 = robot.integrate(scenario.q0, shift)
            for rate in (125.0, 250.0):
                for servo in ("acceleration", "velocity"):
                    for noise in (0.0, 1e-6):
                        line = run(scenario, q0, rate, servo, noise)
                        print(f"{name} off {offset:g} rad, {rate:g} Hz, {servo}, noise {noise:g}: "
                              f"{line}")  # fmt: skip
        limiter = srp.TimeScaler(scenario.limits, robot.velocity_names, robot.lower, robot.upper)
        line = run(scenario, scenario.q0, 250.0, "acceleration", 0.0, limits=None, limiter=limiter)
        print(f"{name}, a limiter passed in: {line}")


if __name__ == "__main__":
    main()
