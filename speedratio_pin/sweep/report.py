"""Sweep reports: heat maps of error over (kp, kv) per rate, best gains per rate, a table.

Records are grouped by every setting except kp, kv, rate and the seed (task, feedback law,
hold, order, lead, noise, ...). Each group gets one figure with a panel per rate: the colour is
log10 of the run's max position error, a cross marks a run that failed and a dot one that
ended in an error (both keep their colour when they measured an error). The white dashed line is
the stability boundary the tracker's own check predicts (spectral radius 1 of
:meth:`~speedratio_pin.control.feedback.Feedback.stability`, on a fine grid); the black line is the
measured one, the edge of the region where runs succeeded.
"""

from __future__ import annotations

import math
import textwrap
from collections import defaultdict
from pathlib import Path

import numpy as np

from .runner import predicted_radius

__all__ = ["group_records", "best_gains", "table", "heat_map", "write_report"]

_AXES = ("kp", "kv", "rate")


def _task_label(task: dict) -> str:
    kind = task.get("kind")
    if kind == "scenario":
        return task["name"]
    if kind == "file":
        return Path(task["path"]).stem
    return str(task.get("name", kind))


def group_label(key: tuple) -> str:
    """A file-name-safe label of a group key."""
    task, settings = key
    shown = [(k, v) for k, v in settings if not (k == "gain_check" and not v)]
    parts = [task] + [str(v) if k in ("feedback", "lead") else f"{k}{v}" for k, v in shown]
    return "_".join(p.replace("/", "-").replace(" ", "") for p in parts)


def group_records(records: list[dict]) -> dict[tuple, list[dict]]:
    """Records by (task label, the other settings as sorted pairs)."""
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for record in records:
        rest = tuple(sorted((k, v) for k, v in record["settings"].items() if k not in _AXES))
        groups[(_task_label(record["task"]), rest)].append(record)
    return dict(groups)


def _error(record: dict) -> float:
    value = record.get("max_position_error")
    return value if isinstance(value, (int, float)) and math.isfinite(value) else math.nan


def best_gains(records: list[dict], predicted_stable: bool = False) -> dict[float, dict | None]:
    """Per rate, the succeeded run with the smallest max position error (None if none did).

    With ``predicted_stable``, only among gains the tracker's check predicts stable: a
    short run can succeed on a slightly unstable loop before its error has grown.
    """
    out: dict[float, dict | None] = {}
    for rate in sorted({r["settings"].get("rate") for r in records}, key=lambda x: x or 0):
        runs = [r for r in records if r["settings"].get("rate") == rate]
        ok = [r for r in runs if r["status"] == "succeeded" and math.isfinite(_error(r))
              and (r.get("predicted_stable") or not predicted_stable)]  # fmt: skip
        out[rate] = min(ok, key=_error) if ok else None
    return out


def table(records: list[dict]) -> str:
    """Markdown: per group and rate, counts, predicted vs measured stability and best gains."""
    lines = [
        "| group | rate [Hz] | runs | succeeded | failed | errors | predicted stable | "
        "pred. stable & failed | pred. unstable & succeeded | best kp, kv: max error [m] | "
        "best predicted stable |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for key, runs in sorted(group_records(records).items(), key=lambda x: group_label(x[0])):
        stable_best = best_gains(runs, predicted_stable=True)
        for rate, best in best_gains(runs).items():
            at = [r for r in runs if r["settings"].get("rate") == rate]
            ok = [r["status"] == "succeeded" for r in at]
            stable = [bool(r.get("predicted_stable")) for r in at]
            failed = sum(r["status"] == "failed" for r in at)
            errors = len(at) - sum(ok) - failed
            cells = [
                group_label(key), f"{rate:g}", len(at), sum(ok), failed, errors, sum(stable),
                sum(s and not o for s, o in zip(stable, ok)),
                sum(o and not s for s, o in zip(stable, ok)),
            ]  # fmt: skip
            cells += [_gains(best), _gains(stable_best[rate])]
            lines.append("| " + " | ".join(str(c) for c in cells) + " |")
    return "\n".join(lines)


def _gains(record: dict | None) -> str:
    if record is None:
        return "-"
    settings = record["settings"]
    return f"{settings['kp']:g}, {settings['kv']:g}: {_error(record):.3g}"


def _edges(values: np.ndarray) -> np.ndarray:
    """Cell edges around sorted positive values (geometric midpoints when log-spaced)."""
    if len(values) == 1:
        return np.array([values[0] / 1.5, values[0] * 1.5])
    logs = np.log(values)
    mids = 0.5 * (logs[1:] + logs[:-1])
    return np.exp(np.concatenate([[2 * logs[0] - mids[0]], mids, [2 * logs[-1] - mids[-1]]]))


def _predicted_radius(law: str, rate: float, hold: int, kp_range, kv_range, size=120):
    kps = np.geomspace(kp_range[0], kp_range[1], size)
    kvs = np.geomspace(kv_range[0], kv_range[1], size)
    radius = np.empty((size, size))
    for i, kp in enumerate(kps):
        for j, kv in enumerate(kvs):
            radius[i, j] = predicted_radius(law, kp, kv, rate, hold)
    return kps, kvs, radius


def _measured_boundary(ax, ok: np.ndarray, ex: np.ndarray, ey: np.ndarray) -> None:
    """Cell edges between succeeded and other runs (black)."""
    style = {"color": "k", "lw": 1.4}
    for i, j in zip(*np.nonzero(ok[:, 1:] != ok[:, :-1])):
        ax.plot([ex[j + 1]] * 2, [ey[i], ey[i + 1]], **style)
    for i, j in zip(*np.nonzero(ok[1:] != ok[:-1])):
        ax.plot([ex[j], ex[j + 1]], [ey[i + 1]] * 2, **style)


def _panel(ax, runs: list[dict], rate: float, law: str, hold: int, norm):
    kps = np.array(sorted({r["settings"]["kp"] for r in runs}))
    kvs = np.array(sorted({r["settings"]["kv"] for r in runs}))
    errors = np.full((len(kps), len(kvs)), np.nan)
    ok = np.zeros_like(errors)
    for r in runs:
        i, j = np.searchsorted(kps, r["settings"]["kp"]), np.searchsorted(kvs, r["settings"]["kv"])
        errors[i, j] = math.log10(max(_error(r), 1e-12)) if math.isfinite(_error(r)) else np.nan
        ok[i, j] = r["status"] == "succeeded"
        if r["status"] != "succeeded":
            marker = "x" if r["status"] == "failed" else "."
            ax.plot(kvs[j], kps[i], marker, color="k", ms=4, mew=0.8)
    ex, ey = _edges(kvs), _edges(kps)
    mesh = ax.pcolormesh(ex, ey, np.ma.masked_invalid(errors), cmap="viridis", norm=norm)
    _measured_boundary(ax, ok, ex, ey)
    pkp, pkv, radius = _predicted_radius(law, rate, hold, (ey[0], ey[-1]), (ex[0], ex[-1]))
    if radius.min() < 1 < radius.max():
        ax.contour(pkv, pkp, radius, levels=[1.0], colors="w", linewidths=1.6, linestyles="--")
    else:
        where = "stable" if radius.max() < 1 else "unstable"
        ax.text(0.03, 0.97, f"predicted {where} everywhere", transform=ax.transAxes,
                va="top", fontsize=8, color="w")  # fmt: skip
    ax.set(xscale="log", yscale="log", xlabel="kv [1/s]", ylabel="kp [1/s²]")
    _ticks(ax.xaxis, kvs, rotate=len(kvs) > 4)
    _ticks(ax.yaxis, kps)
    return mesh


def _tick(value: float) -> str:
    """A swept value as a plain tick label: 3 significant digits, no exponent (3000, 0.894)."""
    text = f"{value:.3g}"
    return f"{value:.0f}" if "e+" in text else text


def _ticks(axis, values: np.ndarray, rotate: bool = False, most: int = 12) -> None:
    """Plain labels at the swept values (every k-th of many), no minor ticks or labels."""
    from matplotlib.ticker import FixedFormatter, FixedLocator, NullFormatter, NullLocator

    every = -(-len(values) // most)
    labels = [_tick(v) if k % every == 0 else "" for k, v in enumerate(values)]
    axis.set_major_locator(FixedLocator([float(v) for v in values]))
    axis.set_major_formatter(FixedFormatter(labels))
    axis.set_minor_locator(NullLocator())
    axis.set_minor_formatter(NullFormatter())
    if rotate:
        axis.set_tick_params(labelrotation=90)


def heat_map(runs: list[dict], key: tuple, path: Path) -> Path:
    """One figure of the group: a panel per rate (module docstring)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import Normalize

    settings = dict(key[1])
    law, hold = settings.get("feedback", "reference"), settings.get("hold", 2)
    rates = sorted({r["settings"]["rate"] for r in runs})
    fig, axes = plt.subplots(1, len(rates), figsize=(4.6 * len(rates), 4.2), squeeze=False,
                             layout="constrained")  # fmt: skip
    norm = Normalize(-7, 0)
    best = best_gains(runs)
    for ax, rate in zip(axes[0], rates):
        mesh = _panel(ax, [r for r in runs if r["settings"]["rate"] == rate], rate, law, hold,
                      norm)  # fmt: skip
        b = best[rate]
        title = f"{rate:g} Hz" + (
            f"\nbest kp {b['settings']['kp']:g}, kv {b['settings']['kv']:g}: {_error(b):.2g} m"
            if b else "\nnone succeeded"
        )
        ax.set_title(title, fontsize=9)
    fig.colorbar(mesh, ax=axes[0].tolist(), label="log10 max position error [m]")
    title = (f"{key[0]}: {law} feedback, hold {hold}, order {settings.get('order', hold)}. "
             "White dashed: predicted stability boundary; black: measured one (x failed, "
             "· error)")  # fmt: skip
    width = fig.get_figwidth() * 72 / (9 * 0.6)  # characters of 9 pt text across the figure
    fig.suptitle(textwrap.fill(title, int(width)), fontsize=9)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def settings_lines(records: list[dict]) -> list[str]:
    """One markdown line per setting of the records: its values (one value: fixed)."""
    values: dict[str, set] = defaultdict(set)
    for record in records:
        for name, value in record["settings"].items():
            values[name].add(value)
    tasks = sorted({_task_label(r["task"]) for r in records})
    lines = [f"- task: {', '.join(tasks)}"]
    for name in sorted(values):
        shown = sorted(values[name], key=lambda v: (isinstance(v, str), v))
        text = ", ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in shown)
        lines.append(f"- {name}: {text}")
    return lines


def write_report(records: list[dict], folder: str | Path, prefix: str = "sweep",
                 header: str = "") -> dict:  # fmt: skip
    """report.md (``header``, the settings, best gains, table) and a heat map PNG per group."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    figures = []
    for key, runs in sorted(group_records(records).items(), key=lambda x: group_label(x[0])):
        have = all(k in r["settings"] for r in runs for k in _AXES)
        if have and len({r["settings"]["kp"] for r in runs}) > 1:
            figures.append(heat_map(runs, key, folder / f"{prefix}_{group_label(key)}.png"))
    intro = [header, ""] if header else []
    intro += ["The runs' settings (those not listed are the task's own):", ""]
    text = "# Sweep report\n\n" + "\n".join(intro + settings_lines(records)) + "\n\n"
    text += table(records) + "\n\n" + "\n".join(
        f"![{p.stem}]({p.name})" for p in figures
    )
    (folder / "report.md").write_text(text + "\n", encoding="utf-8")
    return {"report": folder / "report.md", "figures": figures}
