"""Run many specs: serially, on a local Dask cluster, or on an existing one.

- ``scheduler="local"`` (default): a :class:`distributed.LocalCluster` on 127.0.0.1 with one
  single-threaded worker process per core (``workers``), started and closed by :func:`run`.
- ``scheduler="tcp://host:8786"`` (or the ``DASK_SCHEDULER_ADDRESS`` environment variable when
  ``scheduler`` is None): the same job on an existing cluster. Its workers need
  speedratio-pin installed, and task files on a shared path.
- ``scheduler="serial"``: a plain loop in this process, the reference the others must match.

Each finished record is appended to the records file (JSON lines) at once, so an interrupted
run keeps what it finished; a rerun with the same file skips the specs whose ``key`` is already
there and returns the old and new records together, in the order of the specs. Before it
resumes, the lines of the file that are not records (a line the interruption cut short, ...)
are moved into ``OUT.rejected`` with a :class:`~speedratio_pin.exceptions.RecordsWarning`
(:mod:`.records`).
"""

from __future__ import annotations

import json
import os
import time
import warnings
from contextlib import contextmanager
from pathlib import Path

from ..exceptions import RecordsWarning
from ..optional import require
from .progress import progress_bar
from .records import moved_note, read_records, repair_records
from .runner import TIMING_FIELDS, run_many, run_one
from .specs import spec_key

__all__ = ["run", "read_records", "comparable", "local_client", "resolve_scheduler"]


def comparable(record: dict) -> dict:
    """A record without the fields that time the machine (for serial == distributed)."""
    return {k: v for k, v in record.items() if k not in TIMING_FIELDS}


def resolve_scheduler(scheduler: str | None) -> str:
    """"serial", "local", or an address (``DASK_SCHEDULER_ADDRESS`` when None)."""
    if scheduler is None:
        scheduler = os.environ.get("DASK_SCHEDULER_ADDRESS") or "local"
    return scheduler


@contextmanager
def local_client(workers: int | None = None, address: str | None = None):
    """A Dask client: on ``address``, or on a new loopback LocalCluster of ``workers`` processes.

    Raises:
        DependencyError: dask.distributed is not installed (``pip install speedratio-pin[sweep]``;
            ``scheduler="serial"`` runs without it).
    """
    distributed = require("distributed", "--scheduler serial runs without it")
    Client, LocalCluster = distributed.Client, distributed.LocalCluster
    if address:
        with Client(address) as client:
            yield client
        return
    workers = workers or os.cpu_count() or 1
    with LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        worker_dashboard_address=None,
    ) as cluster, Client(cluster) as client:  # fmt: skip
        yield client


def _append(path: Path):
    """``path`` open for appending, after a newline if an interruption cut its last line."""
    cut = False
    if path.is_file() and path.stat().st_size:
        with path.open("rb") as old:
            old.seek(-1, os.SEEK_END)
            cut = old.read(1) != b"\n"
    file = path.open("a", encoding="utf-8")
    if cut:
        file.write("\n")
    return file


def _resumed(out: str | Path) -> list[dict]:
    """The records of ``out``, its unreadable lines moved aside with a RecordsWarning."""
    records, moved = repair_records(out)
    if moved:
        warnings.warn(moved_note(out, moved), RecordsWarning, stacklevel=3)
    return records


def _chunks(specs: list[dict], size: int) -> list[list[dict]]:
    return [specs[i : i + size] for i in range(0, len(specs), size)]


def _bar(total: int, done: int, progress: bool):
    return progress_bar(total, done) if progress else None


def _serial(todo, write, bar) -> None:
    for spec in todo:
        write([run_one(spec)], bar)


def _distributed(todo, write, bar, client, chunk: int) -> None:
    from distributed import as_completed

    futures = [client.submit(run_many, part, pure=False) for part in _chunks(todo, chunk)]
    try:
        for future in as_completed(futures):
            write(future.result(), bar)
    except BaseException:
        client.cancel(futures)  # an interrupt: what is written stays, the rest is dropped
        raise


def _dispatch(todo, write, bar, scheduler, workers, chunk, client) -> None:
    mode = "client" if client is not None else resolve_scheduler(scheduler)
    if mode == "serial":
        _serial(todo, write, bar)
    elif mode == "client":
        _distributed(todo, write, bar, client, chunk)
    else:
        with local_client(workers, None if mode == "local" else mode) as own:
            _distributed(todo, write, bar, own, chunk)


def run(
    specs: list[dict],
    out: str | Path | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    chunk: int = 1,
    progress: bool = True,
    client=None,
) -> list[dict]:
    """Run every spec (resuming from ``out``) and return its records in the order of ``specs``.

    Args:
        specs: run specs (:func:`.specs.make_spec`); duplicates run once.
        out: the JSON-lines records file, appended to as runs finish; None keeps them in memory.
            Its unreadable lines are moved into ``OUT.rejected`` first (:mod:`.records`).
        scheduler: "local", "serial", an address, or None (module docstring).
        workers: worker processes of the local cluster (default: one per core).
        chunk: specs per Dask task (raise it for very short runs or millions of them).
        progress: show progress on stderr (a tqdm bar when tqdm is installed).
        client: an existing ``distributed.Client`` to use instead of ``scheduler``.
    """
    keys = [spec_key(s) for s in specs]
    done = {r["key"]: r for r in _resumed(out)} if out else {}
    unique = {k: s for k, s in zip(keys, specs) if k not in done}
    todo = list(unique.values())
    bar = _bar(len(set(keys)), len(set(keys)) - len(todo), progress and bool(todo))
    file = _append(Path(out)) if out else None

    def write(records: list[dict], bar) -> None:
        for record in records:
            done[record["key"]] = record
            if file:
                file.write(json.dumps(record) + "\n")
        if file:
            file.flush()
        if bar is not None:
            bar.update(len(records))

    try:
        if todo:
            _dispatch(todo, write, bar, scheduler, workers, chunk, client)
    finally:
        if file:
            file.close()
        if bar is not None:
            bar.close()
    return [done[k] for k in keys]


def timed(specs: list[dict], **kwargs) -> tuple[list[dict], float]:
    """:func:`run` and its wall time [s] (cluster start and stop included)."""
    start = time.perf_counter()
    records = run(specs, **kwargs)
    return records, time.perf_counter() - start
