"""The compiled (numba) kernels of the tracker's common step (issue 14, docs/design.md §2).

The names :mod:`.fast`, the tests and the benchmarks use, gathered from the modules of the
step: :mod:`.layout` (slot tables, work layout), :mod:`.kinematics_terms` (Lie-bracket
derivative terms, Eq. 9), :mod:`.linalg` (Cholesky and the truncated pseudoinverse's factor),
:mod:`.task_terms` (task clock, compiled tasks), :mod:`.desired_terms` (desired and corrected
motion, arc terms, 𝕁 of Eq. 39), :mod:`.solves` (the solves per order, the self-motion rule),
:mod:`.metric_terms` (the rule's metric in the range zones), :mod:`.timing_terms` (lead rates,
the time scaler), :mod:`.servo_terms` (the servo's targets, held velocity and balanced aim) and
:mod:`.step` (the checks, lead, joint command; :func:`step_kernel`).
"""

from __future__ import annotations

from .kinematics_terms import curve_terms, jacobian_terms
from .layout import IP, MARGIN, SC, ST, STATUS, work_layout, work_size
from .servo_terms import aim_entry
from .step import step_entry, step_kernel
from .task_terms import clock_at

__all__ = [
    "step_kernel", "step_entry", "aim_entry", "clock_at", "work_size", "work_layout", "curve_terms",
    "jacobian_terms", "IP", "SC", "ST", "STATUS", "MARGIN",
]  # fmt: skip
