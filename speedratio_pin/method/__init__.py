"""The speed-ratio method on a robot (paper Secs. 2.3-2.6, App. C).

- :mod:`.coordination`: the stacked system 𝕁 of Eq. 39 and its solves per order (Eqs. 13-16);
- :mod:`.singular`: the singularity classes (Eq. 37), near-singular starts, App. C;
- :mod:`.temporal`: the leading joint's rates (Eqs. 20-22, 32-33) and the joint series
  (Eqs. 23-25);
- :mod:`.lead`: choosing and switching the leading joint (Sec. 2.6);
- :mod:`.reach`: a task no joint motion gives (a planar arm's path out of its plane).

May import: the base modules, :mod:`..maths`, :mod:`..model` and :mod:`..paths`.
"""
