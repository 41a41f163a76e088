"""Gain, rate and robustness sweeps of the tracker, serial or on Dask (``[sweep]`` extra).

``speedratio_pin.sweep`` runs grids or random samples of settings (gains, rate, hold, order,
lead, feedback law, noise) over one task or a task family, and campaigns of random tasks on
registry robots or URDFs. Runs are pure functions of small specs (:mod:`.specs`), executed by
:func:`.runner.run_one` on every worker; :func:`.engine.run` runs them serially, on a loopback
LocalCluster, or on an existing Dask cluster, appending JSON-lines records as they finish.
:mod:`.report` and :mod:`.campaign` turn records into heat maps, tables and task files.

May import: every layer up to :mod:`..taskfiles` (its command line lives in
:mod:`..cli.sweep`).
"""

from .engine import comparable, read_records, run
from .runner import SweepTracker, run_one
from .specs import grid, make_spec, parse_axis, sample, spec_key, task_spec

__all__ = [
    "SweepTracker",
    "comparable",
    "grid",
    "make_spec",
    "parse_axis",
    "read_records",
    "run",
    "run_one",
    "sample",
    "spec_key",
    "task_spec",
]
