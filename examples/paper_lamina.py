"""The paper's run (Sec. 4): the 6R leaves its singular start carrying the lamina.

Run: python examples/paper_lamina.py; writes both plots and an HTML replay there.
The paper's lead theta2 reverses once, at t = 1.756 s, in this reconstruction of the arm: a
dwell (Sec. 2.6) that the run passes with finite joint rates (README, "The paper's run").
"""

import warnings
from pathlib import Path

import speedratio_pin as srp
from speedratio_pin.viz.plots import write_plots
from speedratio_pin.viz.viewer import export_html

out = Path("out/paper_lamina")
out.mkdir(parents=True, exist_ok=True)
ex = srp.paper_example()  # sixr, lamina, start at theta0, lead theta2, kp 250, kv 70, 90 Hz
with warnings.catch_warnings():  # the dwell is explained above and recorded in run.dwell
    warnings.simplefilter("ignore", srp.LeadDwellWarning)
    run = srp.simulate(ex.tracker(), ex.q0, rate=ex.rate)
print(f"max position error {run.max_position_error:.3g}")  # as `speedratio-pin lamina` prints
print(f"singular start: {bool(run.singular[0])}; theta2 dwells at t =", run.times[:-1][run.dwell])
write_plots(run, out, robot="sixr", task=ex.name, limits=ex.limits)
print("wrote", export_html(run, out / "replay.html", robot="sixr", task=ex.name))
