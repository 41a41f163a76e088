"""Markdown tables of a benchmark report: accuracy per scene, step cost, growth."""

from __future__ import annotations

import statistics

__all__ = ["markdown", "median", "campaign_markdown", "reason_class"]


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


# The campaign (benchmarks/campaign.py) --------------------------------------------------------

#: Ids listed in a table cell before "...".
SHOWN_IDS = 8


def reason_class(reason: str) -> str:
    """The class of a campaign record's reason: "limit: velocity", "missed: end", "error: X"."""
    if reason.startswith("limit: "):
        return reason.split(" of joint")[0]
    for missed in ("missed: end", "missed: max error"):
        if reason.startswith(missed):
            return missed
    if reason.startswith("error: "):
        return "error: " + reason[len("error: ") :].split(":")[0]
    return reason


def _by_task(records: list[dict]) -> dict[tuple, dict[str, dict]]:
    """(robot, start, servo) -> task -> method -> record."""
    groups: dict[tuple, dict[str, dict]] = {}
    for r in records:
        group = groups.setdefault((r["robot"], r["start"], r["servo"]), {})
        group.setdefault(r["task"], {})[r["method"]] = r
    return groups


def _ok(runs: dict, method: str) -> bool:
    return runs.get(method, {}).get("outcome") == "succeeded"


def _ids(tasks: list[str]) -> str:
    if not tasks:
        return "0"
    shown = sorted(tasks, key=lambda t: int(t.rsplit("#", 1)[1]))[:SHOWN_IDS]
    more = ", ..." if len(tasks) > SHOWN_IDS else ""
    return f"{len(tasks)} ({', '.join(shown)}{more})"


def _failures(tasks: dict[str, dict]) -> str:
    counts: dict[str, int] = {}
    for runs in tasks.values():
        r = runs.get("ours")
        if r is not None and r["outcome"] == "failed":
            counts[reason_class(r["reason"])] = counts.get(reason_class(r["reason"]), 0) + 1
    return "; ".join(f"{k} ×{v}" for k, v in sorted(counts.items())) or "-"


def _medians(tasks: dict[str, dict], key: str, baselines: list[str]) -> str:
    """Median ``key`` of ours vs the best baseline on the tasks every method completes."""
    common = [runs for runs in tasks.values() if all(_ok(runs, m) for m in ["ours", *baselines])]
    if not common or not baselines:
        return "-"
    median = {m: statistics.median(runs[m][key] for runs in common) for m in ["ours", *baselines]}
    best = min(baselines, key=median.get)
    ratio = median["ours"] / median[best] if median[best] > 0 else float("inf")
    return f"{median['ours']:.2e} vs {median[best]:.2e} ({best}): {ratio:.2g} (n={len(common)})"


def _baseline_only(tasks: dict[str, dict], baselines: list[str]) -> list[str]:
    """The tasks a baseline completes and ours does not."""
    return [t for t, runs in tasks.items()
            if not _ok(runs, "ours") and any(_ok(runs, b) for b in baselines)]  # fmt: skip


def _campaign_row(group: tuple, tasks: dict[str, dict], baselines: list[str]) -> list:
    count = {m: sum(_ok(runs, m) for runs in tasks.values()) for m in ["ours", *baselines]}
    refused = sum(runs.get("ours", {}).get("outcome") == "refused" for runs in tasks.values())
    lost = _baseline_only(tasks, baselines)
    won = [f"{b} {sum(_ok(r, 'ours') and not _ok(r, b) for r in tasks.values())}"
           for b in baselines]  # fmt: skip
    cells = [*group, len(tasks), count["ours"], refused, _failures(tasks)]
    cells += [count[b] for b in baselines]
    cells += [_ids(lost), ", ".join(won) or "-"]
    cells += [_medians(tasks, "max_position_error", baselines)]
    cells += [_medians(tasks, "max_path_error", baselines)]
    return cells


def campaign_markdown(records: list[dict]) -> str:
    """The campaign's table per robot × start × servo, and the overall baseline-only line."""
    if not records:
        return "(no records)"
    present = {r["method"] for r in records}
    baselines = [m for m in ("pink", "DLS") if m in present]
    groups = _by_task(records)
    headers = ["robot", "start", "servo", "tasks", "ours ok", "ours refused", "ours failed"]
    headers += [f"{b} ok" for b in baselines]
    headers += ["a baseline completes, ours not", "ours completes, baseline not"]
    headers += ["median max error, all complete: ours vs best", "median path error: same"]
    rows = [_campaign_row(g, groups[g], baselines) for g in sorted(groups)]
    pairs = sum(len(tasks) for tasks in groups.values())
    lost = sum(len(_baseline_only(tasks, baselines)) for tasks in groups.values())
    tasks = len({r["task"] for r in records})
    lines = [_table(headers, rows), ""]
    lines.append(f"- {tasks} tasks × servos = {pairs} task-servo pairs; a baseline completes "
                 f"and ours does not on {lost} ({100 * lost / pairs:.1f} %).")  # fmt: skip
    lines += _status_line(records)
    return "\n".join(lines)


def _status_line(records: list[dict]) -> list[str]:
    totals: dict[str, int] = {}
    for r in records:
        for status, n in (r.get("statuses") or {}).items():
            totals[status] = totals.get(status, 0) + n
    if not totals:
        return []
    return ["- ours' steps per status: " + ", ".join(f"{k} {v}" for k, v in sorted(totals.items()))]
