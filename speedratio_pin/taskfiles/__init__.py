"""Task files: a tracking problem in TOML (robot, path, timing, limits, gains).

- :mod:`.taskfile`: the format and :func:`~.taskfile.load_task_file`;
- :mod:`.values`, :mod:`.paths`: reading values and the path types' tables;
- :mod:`.examples`: the task files shipped with the package (``example:NAME``).

May import: every layer below it, :mod:`..sim` included (a task file is a scenario on disk).
"""
