"""URDFs shipped with speedratio-pin: the paper's 6R (``sixr.urdf``) and a spatial 3R.

Installed as the package ``speedratio_pin.robots`` (see ``pyproject.toml``); regenerate the
files with ``python tools/paper_robots.py robots/`` (a build-time tool, not in the package).
"""
