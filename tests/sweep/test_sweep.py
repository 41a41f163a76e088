"""Sweeps and campaigns: serial equals a 2-worker LocalCluster, resume, records, task files."""

import argparse
import json
import os
import sys

import numpy as np
import pytest

import speedratio_pin as srp
from speedratio_pin.cli import commands as cli_commands
from speedratio_pin.cli import sweep as cli
from speedratio_pin.cli.main import main
from speedratio_pin.cli.sweep import main as sweep_cli_main
from speedratio_pin.exceptions import RecordsWarning
from speedratio_pin.sweep import campaign, engine, generate, report, runner
from speedratio_pin.sweep.specs import grid, make_spec, parse_axis, sample, spec_key, task_spec

LAMINA = {"kind": "lamina"}


def _specs():
    """Short lamina runs (10 Hz: 35 steps): stable, predicted-unstable, noisy, order 3."""
    return grid(
        [LAMINA],
        {"rate": [10.0], "kp": [20.0, 400.0], "kv": [8.0], "feedback": ["paper"],
         "noise": [0.0, 1e-5]},
    ) + [make_spec(LAMINA, {"rate": 10.0, "kp": 20.0, "kv": 8.0, "hold": 3})]


@pytest.fixture(scope="module")
def serial():
    return engine.run(_specs(), scheduler="serial", progress=False)


def test_records_are_plain_json_with_status_and_prediction(serial):
    for record in serial:
        assert json.loads(json.dumps(record)) == record
        assert record["status"] in campaign.STATUSES
        assert record["key"] == spec_key({k: record[k] for k in ("task", "settings", "seed")})
    stable, unstable = serial[0], serial[2]
    assert stable["status"] == "succeeded" and stable["predicted_stable"]
    assert stable["max_position_error"] < 1e-3
    assert not unstable["predicted_stable"] and unstable["spectral_radius"] > 1
    assert unstable["steps"] >= 35  # measured, not refused: the gain check is off in sweeps
    assert serial[1]["max_position_error"] != stable["max_position_error"]  # the noise acts
    assert serial[4]["settings"]["hold"] == 3


def test_gain_check_keeps_the_trackers_gains_error():
    spec = make_spec(LAMINA, {"rate": 10.0, "kp": 400.0, "kv": 8.0, "feedback": "paper",
                              "gain_check": True})
    record = runner.run_one(spec)
    assert (record["status"], record["reason"]) == ("typed-error", "GainsError")


def test_runs_are_pure_functions_of_the_spec(serial):
    again = [runner.run_one(spec) for spec in reversed(_specs())][::-1]
    assert [engine.comparable(r) for r in again] == [engine.comparable(r) for r in serial]


def test_two_worker_local_cluster_resumes_and_equals_serial(serial, tmp_path):
    distributed = pytest.importorskip("distributed")
    out = tmp_path / "records.jsonl"
    out.write_text("".join(json.dumps(r) + "\n" for r in serial[:2]) + '{"key": "cut', "utf-8")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None,
                                  worker_dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        with distributed.Client(cluster) as client:
            assert len(client.scheduler_info()["workers"]) == 2
            with pytest.warns(RecordsWarning, match="moved 1 unreadable line "):  # the cut one
                records = engine.run(_specs(), out=out, client=client, progress=False)
    assert [engine.comparable(r) for r in records] == [engine.comparable(r) for r in serial]
    assert records[:2] == serial[:2]  # read back from the file, not run again
    assert {r["worker"] for r in records[2:]}.isdisjoint({os.getpid()})
    assert len(engine.read_records(out)) == len(serial)


def test_interrupted_sweep_keeps_its_records_and_a_rerun_resumes(serial, tmp_path, monkeypatch):
    out = tmp_path / "records.jsonl"
    calls = []

    def interrupted(spec):
        if len(calls) == 3:
            raise KeyboardInterrupt
        calls.append(spec_key(spec))
        return runner.run_one(spec)

    monkeypatch.setattr(engine, "run_one", interrupted)
    with pytest.raises(KeyboardInterrupt):
        engine.run(_specs(), out=out, scheduler="serial", progress=False)
    assert [r["key"] for r in engine.read_records(out)] == calls
    calls.clear()
    monkeypatch.setattr(engine, "run_one", lambda spec: calls.append(1) or runner.run_one(spec))
    records = engine.run(_specs(), out=out, scheduler="serial", progress=False)
    assert len(calls) == len(serial) - 3
    assert [engine.comparable(r) for r in records] == [engine.comparable(r) for r in serial]


def test_untyped_errors_are_recorded_not_raised(monkeypatch):
    def broken(task):
        raise ZeroDivisionError("found by the campaign")

    monkeypatch.setattr(runner, "scenario", broken)
    record = runner.run_one(make_spec(LAMINA, {"rate": 10.0}))
    assert record["status"] == "untyped-error" and record["error_type"] == "ZeroDivisionError"
    assert record["traceback"]


def test_axes_grids_and_samples():
    assert parse_axis("10,30,90") == [10, 30, 90]
    assert parse_axis("1:1000:4:log") == [1.0, 10.0, 100.0, 1000.0]
    assert parse_axis("auto,theta2") == ["auto", "theta2"]
    specs = grid([LAMINA], {"kp": [1.0, 2.0], "kv": [3.0]}, seeds=2)
    assert [(s["settings"]["kp"], s["seed"]) for s in specs] == [(1, 0), (1, 1), (2, 0), (2, 1)]
    assert len({spec_key(s) for s in specs}) == 4
    drawn = sample([LAMINA], {"kp": (1.0, 100.0, "log"), "hold": [2, 3]}, 5, seed=3)
    assert drawn == sample([LAMINA], {"kp": (1.0, 100.0, "log"), "hold": [2, 3]}, 5, seed=3)
    assert all(1.0 <= s["settings"]["kp"] <= 100.0 for s in drawn)
    assert task_spec("ur5-singular-start") == {"kind": "scenario", "name": "ur5-singular-start"}


def test_campaign_counts_and_worst_cases_reproduce(tmp_path):
    specs = campaign.plan(["ur5"], 4, seed=11, starts=("regular", "singular"),
                          shapes=("line", "screw"))
    assert [s["task"]["start"] for s in specs] == ["regular", "singular"] * 2
    records = engine.run(specs, scheduler="serial", progress=False)
    assert generate.random_task_text.cache_info().currsize >= 4
    table = campaign.counts_table(records)
    assert "| ur5 | 4 |" in table and "untyped-error" in table
    assert all(r["status"] != "untyped-error" and r["status"] != "nan" for r in records)
    assert all(r["reason"] for r in records if r["status"] != "succeeded")
    written = campaign.write_report(records, tmp_path, worst=2)
    assert written["histograms"].stat().st_size > 0 and written["worst"]
    for path in written["worst"]:
        key = path.stem.rsplit("_", 1)[1]
        original = next(r for r in records if r["key"] == key)
        replay = runner.run_one(make_spec(task_spec(str(path)), {"gain_check": True}))
        for field in ("status", "reason", "max_position_error", "max_path_error", "steps"):
            assert replay[field] == original[field], field


def test_cli_sweep_writes_records_and_report(tmp_path, capsys):
    out = tmp_path / "s.jsonl"
    code = cli.main(["sweep", "--rate", "10", "--kp", "20,400", "--kv", "8", "--hold", "2",
                     "--feedback", "paper", "--scheduler", "serial", "--no-progress",
                     "--out", str(out), "--report", str(tmp_path / "rep")])
    assert code == 0 and len(engine.read_records(out)) == 2
    assert (tmp_path / "rep" / "report.md").is_file()
    row = "| lamina_paper_hold2 | 10 | 2 | 1 | 1 | 0 | 1 | 0 | 0 | 20, 8: "
    assert row in capsys.readouterr().out
    assert report.best_gains(engine.read_records(out))[10.0]["settings"]["kp"] == 20.0


def test_unchecked_unstable_gains_set_the_period_as_the_tracker_does():
    """gain_check=False passes the loop check only: the clock and the limiter get the period."""
    from speedratio_pin.control.clock import CATCH_UP
    from speedratio_pin.sim import scenarios

    lamina = scenarios.get("lamina")
    unstable = dict(kp=400.0, kv=8.0, feedback="paper", period=0.1, servo="velocity")
    with pytest.raises(srp.GainsError):
        lamina.tracker(**unstable)
    tracker = runner.SweepTracker(lamina.robot, lamina.task, gain_check=False, **unstable)
    assert tracker.stability.radius > 1 and tracker.period == tracker.limiter.period == 0.1
    assert tracker.clock.catch_up == min(max(tracker.feedback.decay_rate, CATCH_UP), 10.0)
    assert tracker.limiter.jump_share == 0.5  # the velocity servo's bounds were set


_UNREADABLE = [b"\xff\xfe not utf-8\n", b"[1, 2]\n", b'{"key": [1], "status": "failed"}\n',
               b'{"key": "cut']  # not UTF-8, not an object, a list-valued key, a cut last line


def test_resume_moves_unreadable_lines_aside_and_rewrites_valid_json_lines(serial, tmp_path,
                                                                           monkeypatch):
    out = tmp_path / "records.jsonl"
    good = [json.dumps(r).encode() + b"\n" for r in serial[:2]]
    out.write_bytes(good[0] + b"".join(_UNREADABLE[:3]) + good[1] + _UNREADABLE[3])
    assert engine.read_records(out) == serial[:2] and out.read_bytes().endswith(b"cut")
    monkeypatch.setattr(engine, "run_one", lambda spec: pytest.fail("resumed, not run"))
    with pytest.warns(RecordsWarning, match=r"moved 4 unreadable lines .*/records\.jsonl\.rej"):
        records = engine.run(_specs()[:2], out=out, scheduler="serial", progress=False)
    assert records == serial[:2]
    assert [json.loads(line) for line in out.read_text("utf-8").splitlines()] == serial[:2]
    rejected = (tmp_path / "records.jsonl.rejected").read_bytes()
    assert rejected == b"".join(_UNREADABLE) + b"\n"  # as they were, the cut line ended
    engine.run(_specs()[:2], out=out, scheduler="serial", progress=False)  # nothing more moved
    assert (tmp_path / "records.jsonl.rejected").read_bytes() == rejected


def test_cli_sweep_resumes_from_a_file_with_unreadable_lines(tmp_path, capsys):
    out = tmp_path / "s.jsonl"
    out.write_bytes(b"".join(_UNREADABLE))
    code = cli.main(["sweep", "--rate", "10", "--kp", "20", "--kv", "8", "--hold", "2",
                     "--feedback", "paper", "--scheduler", "serial", "--no-progress",
                     "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 0 and f"moved 4 unreadable lines (not a sweep record) to {out}.rejected" in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 2  # with "1 runs -> ..."
    assert len(engine.read_records(out)) == 1 and out.read_bytes().count(b"\n") == 1

@pytest.fixture
def without_sweep_extra(monkeypatch):
    """tqdm, dask and distributed missing: importing them raises ImportError."""
    for name in ("tqdm", "dask", "distributed"):
        monkeypatch.setitem(sys.modules, name, None)
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS", raising=False)


def test_serial_sweep_runs_without_the_sweep_extra(without_sweep_extra, tmp_path, capsys):
    out = tmp_path / "s.jsonl"
    argv = ["sweep", "--rate", "10", "--kp", "20", "--kv", "8", "--scheduler", "serial",
            "--out", str(out)]
    assert main(argv) == 0
    assert len(engine.read_records(out)) == 1 and "1 / 1 runs" in capsys.readouterr().err


@pytest.mark.parametrize("argv", [["sweep", "--rate", "10", "--kp", "20", "--kv", "8"],
                                  ["sweep", "--compare-serial"], ["campaign", "--tasks", "1"],
                                  ["sweep", "--scheduler", "tcp://127.0.0.1:1"]])
def test_missing_sweep_extra_gives_an_install_hint(without_sweep_extra, argv, tmp_path, capsys):
    out = tmp_path / "s.jsonl"
    assert main([*argv, "--no-progress", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and 'pip install "speedratio-pin[sweep]"' in err, err
    assert "DependencyError: distributed is not installed" in err
    assert sweep_cli_main([*argv, "--no-progress", "--out", str(out)]) == 2


def test_any_missing_optional_module_gives_the_hint(monkeypatch, capsys):
    def needs_tqdm(args):
        import tqdm  # noqa: F401

    monkeypatch.setitem(sys.modules, "tqdm", None)
    monkeypatch.setattr(cli_commands, "lamina", needs_tqdm)
    assert main(["lamina"]) == 2
    assert capsys.readouterr().err == (
        'speedratio-pin: error: tqdm is not installed: pip install "speedratio-pin[sweep]"\n')
    monkeypatch.setitem(sys.modules, "no_such_dependency", None)
    monkeypatch.setattr(cli_commands, "lamina", lambda args: __import__("no_such_dependency"))
    with pytest.raises(ModuleNotFoundError):  # not an optional dependency: a bug, not a hint
        main(["lamina"])


def _sweep_args(*argv):
    parser = argparse.ArgumentParser()
    cli.add_commands(parser.add_subparsers(dest="command"))
    return parser.parse_args(["sweep", *argv])


def test_the_grid_is_exactly_the_values_named(capsys):
    args = _sweep_args("--kp", "100,250", "--kv", "30,70", "--rate", "90")
    specs = cli.sweep_specs(args)
    assert len(specs) == 4 and {s["settings"]["hold"] for s in specs} == {2}
    assert {s["settings"]["rate"] for s in specs} == {90}
    defaults = cli.sweep_specs(_sweep_args())
    assert [d["settings"] for d in defaults] == [{"gain_check": False, "hold": 2, "kp": 250,
                                                  "kv": 70, "rate": 90}]
    header = cli.sweep_header(args, len(specs))
    assert "4 runs (grid) of lamina: --kp 100,250, --kv 30,70, --rate 90 (default), " in header
    assert "--hold 2 (default); not swept: order: the hold" in header
    with pytest.raises(SystemExit):
        main(["sweep", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for default in ("[1/s^2]: a,b,c", "(default: 250)", "(default: 70)", "(default: 90)",
                    "(default: 2)", "(default: the hold)", "(default: reference)"):
        assert default in text, default


def test_cli_sweep_report_names_its_settings(tmp_path):
    argv = ["sweep", "--rate", "10", "--kp", "20,400", "--kv", "8", "--feedback", "paper",
            "--scheduler", "serial", "--no-progress", "--out", str(tmp_path / "s.jsonl"),
            "--report", str(tmp_path / "rep")]
    assert cli.main(argv) == 0 and len(engine.read_records(tmp_path / "s.jsonl")) == 2
    text = (tmp_path / "rep" / "report.md").read_text()
    assert "2 runs (grid) of lamina: --kp 20,400, --kv 8, --rate 10, --hold 2 (default)" in text
    assert "- hold: 2\n- kp: 20, 400\n- kv: 8\n- rate: 10\n" in text


def _figure_of(monkeypatch, draw):
    """The figure ``draw()`` saves (kept for inspection after pyplot closes it)."""
    import matplotlib.figure
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    saved = []
    original = matplotlib.figure.Figure.savefig
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig",
                        lambda self, *a, **k: saved.append(self) or original(self, *a, **k))
    draw()
    (figure,) = saved
    canvas = FigureCanvasAgg(figure)  # pyplot's was closed: draw it again, as it was saved
    canvas.draw()
    return figure, canvas.get_renderer()


def _record(kp, kv, rate=90.0, error=1e-5):
    return {"task": LAMINA, "settings": {"kp": kp, "kv": kv, "rate": rate, "hold": 2},
            "status": "succeeded", "max_position_error": error, "predicted_stable": True}


def test_heat_map_title_fits_and_ticks_are_the_swept_values(monkeypatch, tmp_path):
    runs = [_record(kp, kv) for kp in (100.0, 250.0) for kv in (30.0, 70.0)]
    key = next(iter(report.group_records(runs)))
    figure, renderer = _figure_of(monkeypatch, lambda: report.heat_map(runs, key,
                                                                       tmp_path / "h.png"))
    title = figure._suptitle.get_window_extent(renderer)
    assert 0 <= title.x0 and title.x1 <= figure.bbox.width and title.y1 <= figure.bbox.height
    ax = figure.axes[0]
    assert list(ax.get_xticks()) == [30.0, 70.0] and list(ax.get_yticks()) == [100.0, 250.0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["30", "70"]
    assert not len(ax.xaxis.get_minorticklocs()) and not len(ax.yaxis.get_minorticklocs())
    many = [_record(kp, kv) for kp in (1.0, 3000.0) for kv in np.geomspace(0.5, 300, 12)]
    figure, renderer = _figure_of(monkeypatch, lambda: report.heat_map(many, key,
                                                                       tmp_path / "m.png"))
    labels = [t for t in figure.axes[0].get_xticklabels() if t.get_text()]
    boxes = [t.get_window_extent(renderer) for t in labels]
    assert len(labels) == 12 and all(a.x1 <= b.x0 for a, b in zip(boxes, boxes[1:]))
    assert [t.get_text() for t in figure.axes[0].get_yticklabels()] == ["1", "3000"]


def test_campaign_legend_counts_what_the_table_counts(monkeypatch, tmp_path):
    task = {"kind": "random", "robot": "ur5", "shape": "line", "start": "singular"}
    ran = [{"key": f"r{i}", "task": task, "settings": {}, "status": status, "steps": 10,
            "max_position_error": error} for i, (status, error) in
           enumerate([("succeeded", 1e-6), ("typed-error", 1e-2), ("typed-error", 1e-4),
                      ("typed-error", 1e-3)])]  # fmt: skip
    before = [{"key": f"b{i}", "task": task, "settings": {}, "status": "typed-error",
               "reason": "GainsError"} for i in range(2)]  # raised before the run: no error
    records = ran + before
    assert "| ur5 | 6 | 1 | 0 | 5 | 0 | 0 |" in campaign.counts_table(records)
    figure, _ = _figure_of(monkeypatch, lambda: campaign.histograms(records, tmp_path / "e.png"))
    labels = figure.axes[0].get_legend_handles_labels()[1]
    assert labels == ["succeeded (1)", "typed-error (5; 2 before the run, not drawn)",
                      "tolerance 0.001 m"]
