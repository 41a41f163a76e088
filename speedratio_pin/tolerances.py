"""Numerical tolerances of speedratio-pin, each named once, with what it protects.

A relative tolerance is a fraction of the scale its line names; an absolute one carries its
unit. Modules import them from here (a few re-export one under the name they documented, e.g.
``coordination.SINGULAR_TOLERANCE``), so that a change is made, and reviewed, in one place.
Settings a user chooses (the tracking tolerance of a run, the start and near-singular
tolerances of a :class:`~speedratio_pin.control.tracker.Tracker`) have their defaults here too.
"""

from __future__ import annotations

# Floors --------------------------------------------------------------------------------------

#: Floor of a divisor or a scale: a zero one gives a huge but finite quotient, never a
#: ZeroDivisionError, inf or NaN, and a comparison against a zero scale stays meaningful.
TINY = 1e-300

# Numerical rank and singularities (Sec. 2.5, App. C) --------------------------------------------

#: Numerical rank: a singular value at or below this fraction of the largest counts as zero
#: (about this many radians from a singular pose). One notion of rank for 𝕁's truncated
#: pseudoinverse (Eq. 39), the singularity classes (Eq. 37), the generic rank of the point
#: Jacobian (``Robot.task_rank``), the start lead's null motions and a redundant arm's
#: self-motion rule, so that they agree on which configurations are rank-deficient.
RANK_TOLERANCE = 1e-8
#: 𝕁⁺ = (𝕁ᵀ𝕁)⁻¹𝕁ᵀ while trace(𝕁ᵀ𝕁)·trace((𝕁ᵀ𝕁)⁻¹), which bounds cond(𝕁)² within a factor
#: cols², stays below this (the normal equations then lose at most 8 digits); else the SVD.
NORMAL_EQUATIONS_CONDITION = 1e8
#: |u_1| / |∂r/∂λ| at or below which a configuration is exactly singular (u_1 = 0, Sec. 2.5).
SINGULAR_TOLERANCE = 1e-8
#: Default of ``Tracker(singular_tolerance=...)`` [rad]: a pose about this close to an ordinary
#: singularity takes the singular branch (Eqs. 32-33), so that encoder noise (a typical
#: resolution is a hundred times smaller) does not flip the class.
NEAR_SINGULAR_TOLERANCE = 1e-4
#: "At rest" along the path near a singularity: a speed below this fraction of the speed the
#: desired acceleration reaches in one period (``singular.near_singular``).
REST_FRACTION = 0.05
#: A null motion of [J' | -T] whose path-speed part exceeds this fraction of max(1, |J'|)
#: produces the desired tangents: the singularity is non-ordinary (App. C).
TANGENT_IN_RANGE = 1e-6
#: Eq. C1, [T]× J n̄_1 = 0, counts as solved while its residual is below this fraction of
#: max(1, |J|); otherwise the lead dwells at the non-ordinary singularity (App. C).
C1_RESIDUAL = 1e-9
#: A root r of Eq. C3's quadratic counts as real when |Im r| < this · (1 + |r|) (App. C).
REAL_ROOT = 1e-9
#: Eqs. 32-33: R̈·r_λλ/|r_λλ|² below -this · |R̈|/|r_λλ| points to the side of the singularity
#: the arm cannot reach (an error, not rounding); a λ̇ below this · |R̈|/|r_λλ| is rest.
SINGULAR_ACCELERATION = 1e-12

# Paths and timing ------------------------------------------------------------------------------

#: Curvature [1/m] at or below which a path is straight: N is then a fixed normal, τ = 0.
STRAIGHT_CURVATURE = 1e-12
#: |R'|² at or below this fraction of 1 + |R|²: the path's tangent vanishes (a point on a screw
#: axis, Sec. 3) and it has no Frenet-Serret frame.
STATIONARY_TANGENT = 1e-24
#: Largest entry of |RᵀR - I| and largest |det R - 1| of a matrix accepted as a rotation.
ROTATION_TOLERANCE = 1e-6
#: Lengths at or below this [m] are zero: coinciding waypoints (the path would stall), a task
#: file's circle whose axis passes through the tool, a zero-length tube of the replay.
ZERO_LENGTH = 1e-9
#: Consecutive points of a drawn path closer than this [m] are one point (the replay's tubes).
DUPLICATE_POINT = 1e-12
#: A time up to this fraction of max(1, |t_end|) [s] outside a timing domain (the rounding of
#: t = k h) counts as inside; the same slack on a duration [s] and on a run's final delay.
TIME_SLACK = 1e-9
#: A time up to this [s] before the task's start or the last step is rounding (the task clock).
CLOCK_SLACK = 1e-12

# Robot and joints ------------------------------------------------------------------------------

#: Largest |norm - 1| of the (cos, sin) pair of a continuous joint and of a quaternion in q.
NORM_TOLERANCE = 1e-6
#: Slack [rad or m] of a given value checked against a joint range (a task file's q0, the value
#: of a locked joint).
RANGE_SLACK = 1e-9
#: A joint whose motion subspace has an angular part at most this is a translation [m].
ANGULAR_ZERO = 1e-12
#: Three control points are collinear when their triangle's area is at most this · span².
COLLINEAR_AREA = 1e-6

# Tracking, limits and runs ---------------------------------------------------------------------

#: Default tracking tolerance of a run [m]: a larger position error fails it.
TRACKING_TOLERANCE = 1e-3
#: Default of ``Tracker(start_tolerance=...)`` [m]: the largest position error accepted at the
#: first step (encoder noise of 1e-5 rad on a 1 m arm gives about 1e-5 m).
START_TOLERANCE = 1e-3
#: Relative slack on every joint limit, a value within this · (1 + |value|) of it being inside
#: (rounding only): the time scaler's checks and the run's violation count.
LIMIT_SLACK = 1e-9
#: A joint this close to its range end [rad or m] counts as at the end.
RANGE_TOLERANCE = 1e-6
#: A clock rate below this fraction of the nominal one has the joint stopped (at a range end).
STOPPED_FRACTION = 1e-3
#: Room to a velocity bound above this (a fraction of the velocity limit) does not bind: the
#: acceleration limit does.
BINDING_ROOM = 1e-6
#: A speed ratio at most this in magnitude is zero: the joint does not move with the lead.
ZERO_RATIO = 1e-12
#: A path speed |P'| at most this [m per unit of task time] is rest: the path leaves along P''.
REST_SPEED = 1e-12
#: The curvature term of the arc length, |P''·T| Δs, is negligible below this · |P'|².
NEGLIGIBLE_CURVING = 1e-12
#: The desired point moves when |Ṗ|² exceeds this · (1 + |P̈|²) [m²/s²]: its corrected motion
#: then gives the tangent to follow.
MOVING_SPEED_SQ = 1e-18
#: ... and when the corrected |Ṗ*|² exceeds this fraction of |Ṗ|² (a correction alone gives
#: no tangent to follow).
CORRECTED_SPEED_FRACTION = 1e-3
#: Control points whose speed along the path is within 1 - this of the fastest tie; the first
#: of them times the lead.
TIE_FRACTION = 0.99

#: A run is back on its task after a degraded or stopped episode when every point is within
#: this of its desired position [m] and the clock within one period of t (docs/design.md §14).
RECOVERED_ERROR = 1e-5
#: Default longest time the task clock may stay stopped by a limit before the tracker takes
#: the least-deviation command instead of waiting [s] (``Tracker(max_stall=...)``).
MAX_STALL = 0.25
#: Default largest predicted deviation a degraded step accepts before it raises the exact
#: step's error (``Tracker(max_deviation=...)``) [m]: ten times the tracking tolerance.
MAX_DEVIATION = 1e-2
#: Default largest lag behind the task's timing that keeping the path may cost [m]
#: (``Tracker(max_lag=...)``): half the tracking tolerance (docs/design.md §14).
MAX_LAG = 5e-4
