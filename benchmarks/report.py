"""Markdown tables of a benchmark report: accuracy per scene, step cost, growth."""

from __future__ import annotations

__all__ = ["markdown", "median"]


def median(entry: dict, name: str) -> float | None:
    """Median cost of ``name`` on one timing entry [µs], or None."""
    stat = entry["stats"].get(name)
    return None if stat is None else stat["median_us"]


def _fmt(x, spec: str = ".2e") -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    return format(x, spec) if isinstance(x, float) else str(x)


def _table(headers: list[str], rows: list[list]) -> str:
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def accuracy_table(evaluation: dict) -> str:
    """One scene's best-tuned result per method."""
    rows = []
    for family, s in evaluation["best"].items():
        params = ", ".join(
            f"{k}={v:.3g}" for k, v in s["params"].items() if isinstance(v, float) and k != "eps"
        )
        rows.append(
            [
                family,
                s["hold"],
                params or "-",
                _fmt(s["max_position_error"]),
                _fmt(s["max_path_error"]),
                _fmt(s["final_position_error"]),
                _fmt(s["max_joint_velocity"], ".3f"),
                _fmt(s["max_joint_acceleration"], ".2f"),
                f"{s['max_velocity_over_limit']:.2f}, {s['max_acceleration_over_limit']:.2f}",
                f"{s['max_velocity_jump']:.3f} ({s['max_jump_over_h']:.1f})",
                _fmt(s.get("effort_fraction"), ".2f"),
                _fmt(s["reached"]) + ("" if not s["failure"] else f": {s['failure']}"),
            ]
        )
    headers = ["method", "hold", "best setting", "max pos err", "max path err", "final err"]
    headers += ["max abs q̇", "max abs q̈", "of limit (q̇, q̈)", "max Δq̇ at feedback (÷h)"]
    headers += ["max abs τ ÷ limit", "reached"]
    return _table(headers, rows)


def timing_table(entry: dict) -> str:
    """Per-step cost on one scene, with ours order 3 relative to each."""
    o3 = median(entry, "ours_order3")
    rows = [
        [name, f"{s['median_us']:.1f}", f"{s['p95_us']:.1f}", f"{o3 / s['median_us']:.2f}"]
        for name, s in entry["stats"].items()
    ]
    return _table(["function", "median µs", "p95 µs", "ours order 3 ÷ this"], rows)


def growth_table(tim: dict) -> str:
    """Median cost vs number of joints and coordination order [µs]."""
    names = ["kinematic_state"] + [f"coordinate_order{p}" for p in range(1, 6)]
    names += ["ours_order2", "ours_order3", "floor", "dls_rate"]
    rows = [
        [f"{e['robot']} ({e['nv']} joints, {e['points']} pts)"]
        + [_fmt(median(e, n), ".1f") for n in names]
        for e in sorted(tim.values(), key=lambda e: e["nv"])
    ]
    return _table(["robot"] + names, rows)


def _span(values: list[float]) -> str:
    low, high = min(values), max(values)
    return f"{low:g}" if low == high else f"{low:g}–{high:g}"


def _conditions(evaluation: dict) -> str:
    """One line: rate, gains and the limits every method ran under."""
    limits = evaluation["limits"]
    return (
        f"{evaluation['rate']:g} Hz, k_p {evaluation['kp']:g}, k_v {evaluation['kv']:g}; "
        f"every method limited to |q̇| ≤ {_span(limits['velocity'])} rad/s, "
        f"|q̈| ≤ {_span(limits['acceleration'])} rad/s²."
    )


def _accuracy_part(name: str, evaluation: dict) -> list[str]:
    parts = [f"### Accuracy: {name}, {evaluation['servo']} servo ({evaluation['description']})"]
    conditions = _conditions(evaluation)
    if evaluation.get("lag_periods"):
        conditions += f" First-order lag of {evaluation['lag_periods']:g} periods."
    if evaluation.get("delay_samples"):
        conditions += f" Measurement delayed {evaluation['delay_samples']} sample(s)."
    parts += [conditions, accuracy_table(evaluation)]
    notes = evaluation["notes"] + [
        f"{family}: {w}" for family, s in evaluation["best"].items() for w in s["warnings"]
    ]
    if notes:
        parts.append("\n".join(f"- {n}" for n in notes))
    return parts


def markdown(report: dict) -> str:
    """Readable tables for the terminal and for README.md."""
    parts = []
    servos = list(dict.fromkeys(s for by in report["accuracy"].values() for s in by))
    for servo in servos:
        parts.append(f"## {servo.capitalize()} servo")
        for name, by_servo in report["accuracy"].items():
            if servo in by_servo:
                parts += _accuracy_part(name, by_servo[servo])
    if report.get("skipped"):
        parts.append("\n".join(f"- {reason}" for reason in report["skipped"]))
    for name, entry in report["timing"].items():
        parts.append(
            f"### Step cost: {name} ({entry['nv']} joints, {entry['states']} states × "
            f"{entry['repeats']} repeats, interleaved)"
        )
        parts.append(timing_table(entry))
        if entry["notes"]:
            parts.append("\n".join(f"- {n}" for n in entry["notes"]))
    parts.append("### Growth (median µs)")
    parts.append(growth_table(report["timing"]))
    context = report["headline"].get("paper_context")
    lines = [f"- {context}"] if context else []
    lines += _latency_lines(report["headline"].get("first_call_latency") or {})
    lines.append(f"- wall time {report['wall_time_s']:.1f} s, command `{report['command']}`")
    parts.append("\n".join(lines))
    return "\n\n".join(parts)


def _latency_lines(latency: dict) -> list[str]:
    """The first command of a fresh process, warm and cold numba cache (timing.py)."""
    return [
        f"- first step in a fresh process, {label} cache: {e['first_step_total_s']:.2f} s "
        f"(import {e['import_s']:.2f}, Tracker() {e['tracker_s']:.2f}, first step "
        f"{e['first_step_s'] * 1e3:.1f} ms, first compiled step "
        f"{e['first_compiled_step_s'] * 1e6:.0f} µs)"
        for label, e in latency.items()
        if "first_step_total_s" in e
    ]
