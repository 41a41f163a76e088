"""What a method that knew the whole future could reach on a campaign task's velocity servo.

The velocity servo holds one joint velocity v_k per period (``sim.plants.VelocityHold``):
q(t_k + s) = q_k + s v_k. Under the campaign's limits (|v_k| <= v_max, the jumps
|v_k - v_(k-1)| / h <= a_max counted, v_(-1) = 0 from rest) this tool searches the held
velocities of the first ``--horizon`` seconds for the smallest max position error against the
task's timing, max_t max_i |r_i(q(t)) - P_i(t)| at two instants a period. It minimizes the
smooth p-norm of the errors (p = ``--power``) with SLSQP from ours' own commands (feasible), a
local optimum: an upper bound on the best any method can do there, not a lower one. It says
how much a singular start's error is the limits' and how much the method's::

    python tools/hindsight_bound.py panda 23            # campaign task panda#23, 0.25 s
    python tools/hindsight_bound.py panda 23 --horizon 0.4

Prints ours' and pink's max error over the horizon (``benchmarks/campaign.py``'s methods and
settings) and the optimized commands' one.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

ROOT = Path(__file__).resolve().parents[1]
for _folder in (ROOT / "benchmarks", ROOT):
    if str(_folder) not in sys.path:
        sys.path.insert(0, str(_folder))

import campaign  # noqa: E402
import plant  # noqa: E402

from speedratio_pin.sweep.campaign import plan  # noqa: E402

SAMPLES = (0.5, 1.0)  # the instants of a period where the error is taken, in periods


def held_run(scene, method: str, horizon: float):
    """(max error over the horizon, the held velocities) of ``method`` on the velocity servo."""
    built = campaign.make_method(method, scene, plant.SERVOS["velocity"])
    holds, step = [], built.step

    def logged(t, q, dq):
        command = step(t, q, dq)
        holds.append(np.array(command.dq_hold, dtype=float))
        return command

    built.step = logged
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        run = plant.run(built, scene, plant.SERVOS["velocity"], overtime=campaign.OVERTIME)
    return float(run.errors[run.times <= scene.task.t_start + horizon + 1e-9].max()), holds


class Problem:
    """The errors of N periods of held velocities v (N·nv,) from the task's q0.

    The objective is the sum of (|e| / ``scale``)^p over the instants and points.
    """

    def __init__(self, scene, periods: int, scale: float, power: int):
        self.robot, self.h, self.n = scene.robot, 1.0 / scene.rate, periods
        self.q0, self.scale, self.power = np.asarray(scene.q0, float), scale, power
        t0, task = scene.task.t_start, scene.task
        times = [t0 + (k + s) * self.h for k in range(periods) for s in SAMPLES]
        self.desired = np.array([task.positions(min(t, task.t_end)) for t in times])

    def configurations(self, v: np.ndarray) -> np.ndarray:
        """The configurations at the sampled instants under the held velocities v."""
        v = v.reshape(self.n, -1)
        starts = self.q0 + self.h * np.vstack([np.zeros(v.shape[1]), np.cumsum(v, 0)[:-1]])
        return np.array([starts[k] + s * self.h * v[k] for k in range(self.n) for s in SAMPLES])

    def errors(self, v: np.ndarray) -> np.ndarray:
        """The max over points of |r_i - P_i| at each sampled instant [m]."""
        at = np.array([self.robot.positions(q) for q in self.configurations(v)])
        return np.linalg.norm(at - self.desired, axis=2).max(axis=1)

    def objective(self, v: np.ndarray):
        """(the p-norm objective, its gradient in v); the point Jacobians by differences."""
        nv, p = self.robot.nv, self.power
        gradient = np.zeros(self.n * nv)
        total = 0.0
        for m, q in enumerate(self.configurations(v)):
            error = (self.robot.positions(q) - self.desired[m]) / self.scale
            squared = (error * error).sum(axis=1)
            total += float((squared ** (p / 2)).sum())
            weight = p * squared ** (p / 2 - 1) / self.scale
            dq = np.einsum("k,kc,kcj->j", weight, error, self._jacobian(q))
            k, share = divmod(m, len(SAMPLES))
            gradient[: k * nv] += np.tile(dq * self.h, k)
            gradient[k * nv : (k + 1) * nv] += dq * self.h * SAMPLES[share]
        return total, gradient

    def _jacobian(self, q: np.ndarray, eps: float = 1e-7) -> np.ndarray:
        columns = []
        for j in range(self.robot.nv):
            d = np.zeros(self.robot.nv)
            d[j] = eps
            columns.append((self.robot.positions(q + d) - self.robot.positions(q - d)) / (2 * eps))
        return np.stack(columns, axis=-1)


def jump_constraints(periods: int, nv: int, bound: float) -> list[dict]:
    """|v_k - v_(k-1)| <= bound per joint (v_(-1) = 0), as two linear inequalities."""
    difference = np.eye(periods * nv) - np.eye(periods * nv, k=-nv)
    return [
        {"type": "ineq", "fun": lambda v: bound - difference @ v, "jac": lambda v: -difference},
        {"type": "ineq", "fun": lambda v: bound + difference @ v, "jac": lambda v: difference},
    ]


def main(argv=None) -> int:
    """Command line (module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("robot", choices=["sixr", "ur5", "panda"])
    parser.add_argument("index", type=int, help="the campaign task's index (seed 0)")
    parser.add_argument("--horizon", type=float, default=0.25, help="seconds from the start")
    parser.add_argument("--power", type=int, default=8, help="the p of the p-norm objective")
    args = parser.parse_args(argv)
    spec = plan([args.robot], args.index + 1, 0)[args.index]
    scene = campaign.scene_of(spec)
    h, limits = 1.0 / scene.rate, scene.limits
    periods = int(round(args.horizon / h))
    ours, holds = held_run(scene, "ours", args.horizon)
    pink, _ = held_run(scene, "pink", args.horizon)
    problem = Problem(scene, periods, ours, args.power)
    nv = scene.robot.nv
    v_max = np.broadcast_to(np.asarray(limits.velocity, float), (nv,))
    bounds = [(-v_max[j % nv], v_max[j % nv]) for j in range(periods * nv)]
    a_max = float(np.min(limits.acceleration))
    start = np.array(holds[:periods]).ravel() * (1 - 1e-9)  # ours' commands, strictly inside
    found = minimize(problem.objective, start, jac=True, method="SLSQP", bounds=bounds,
                     constraints=jump_constraints(periods, nv, a_max * h),
                     options={"maxiter": 500, "ftol": 1e-14})  # fmt: skip
    best = float(problem.errors(found.x).max())
    held = np.vstack([np.zeros(nv), found.x.reshape(periods, nv)])
    slack = a_max * h - float(np.abs(np.diff(held, axis=0)).max())  # >= 0 within the limit
    print(f"{campaign.task_id(spec)} on the velocity servo, first {args.horizon:g} s, "
          f"a_max {a_max:g}: max position error")  # fmt: skip
    print(f"  ours      {ours:.3e}")
    print(f"  pink      {pink:.3e}")
    print(f"  hindsight {best:.3e} (SLSQP: {found.message}; jump slack {slack:.1e})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
