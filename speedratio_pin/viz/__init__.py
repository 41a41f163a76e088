"""Looking at runs: the meshcat replay (live or a standalone HTML page) and the plots.

- :mod:`.viewer`: ``serve`` and ``export_html``; :mod:`.scene`: what the replay draws;
- :mod:`.meshes`: the URDF's mesh files, resolved inside its own package only;
- :mod:`.plots`: the position-error and joint-velocity figures (the paper's Figs. 3 and 4).

May import: every layer below it, up to :mod:`..sim`.
"""
