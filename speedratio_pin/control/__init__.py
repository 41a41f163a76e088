"""The tracker: one control step as a pipeline of stages, and its settings.

- :mod:`.tracker`: :class:`~.tracker.Tracker` (``plan`` → ``command``), the step's results;
- :mod:`.stages`: the stage interfaces (lead policy, singularity strategy, limiter);
- :mod:`.strategies`: the package's singularity strategies (regular, ordinary, near, App. C);
- :mod:`.clock`: the task clock that slows where the limits bind (Sec. 8 of docs/design.md);
- :mod:`.limits`: joint limits and the time scaler; :mod:`.feedback`: the feedback laws;
- :mod:`.servo`: the fields each servo takes (``dq_hold``, ``q_next``) and their lag math;
- :mod:`.commands`: the command a step returns; :mod:`.settings`: the checked settings.

The compiled common step plugs in through :func:`.tracker.register_fast_step`.

May import: the base modules, :mod:`..maths`, :mod:`..model`, :mod:`..paths` and
:mod:`..method`.
"""
