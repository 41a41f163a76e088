"""Closed-loop runs: plants, ``simulate``, runs and run files, metrics, ready scenarios.

- :mod:`.plants`: what moves the joints between instants (acceleration, velocity, position,
  rigid-body) and the sensor; :mod:`.simulate`: the closed loop;
- :mod:`.run`, :mod:`.runfile`: a run's log and its file; :mod:`.metrics`: errors, violations;
- :mod:`.scenario`, :mod:`.scenarios`, :mod:`.paper`: ready tracking problems by name, the
  paper's lamina run (Sec. 4) among them.

May import: every layer below it (the base modules, maths, model, paths, method, control,
compiled).
"""
