"""Mathematics that knows no robot: Taylor series, jets, path geometry, null spaces.

- :mod:`.series`: Taylor-series algebra (composition, Faà di Bruno's chain matrix, App. B);
- :mod:`.jets`: Taylor-mode propagation of joint motions through a chain (orders above 3);
- :mod:`.geometry`: the Frenet–Serret frame and arc-length terms of any path's derivatives;
- :mod:`.redundancy`: the self-motion rule of a redundant arm's stacked system.

May import: the top folder's base modules (exceptions, tolerances, checks, registry, optional).
"""
