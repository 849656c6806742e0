"""Fly a sweep's flights on Dask (dask.distributed) and write them to flights.csv as they end.

The flight code is offboard.simulate.simulate() unchanged: a worker calls fly(flight) for one
Flight and returns one flat row. Where the workers are is the Client's business: a LocalCluster
on this machine (one single-threaded worker process per core: the offline loop holds the GIL)
or an existing cluster at tcp://HOST:8786 whose workers have this package installed.

Warm-up: every worker runs warm_up() once when it joins (a WorkerPlugin, so workers that join
later warm up too): it imports the controllers and flies 0.1 s, which loads (or compiles) the
numba plant kernel, so no flight pays for compilation and a flight's wall_s is its own cost.

Resume: flights whose key is already in flights.csv are not submitted again. Rows are appended
and flushed one by one as flights complete, so an interrupted sweep keeps every finished flight.
"""

from __future__ import annotations

import csv
import functools
import os
import time
from collections.abc import Callable, Iterable
from pathlib import Path

from offboard.config import ConfigError
from offboard.sweep.spec import SCENARIO_FIELDS, Flight

AXES = ("x", "y", "z", "psi", "total")
PARAM_COLUMNS = ("key", "controller", "gains", "mission", "t_end", "sim", "airframe", "output",
                 "seed", "diverge_bound", *SCENARIO_FIELDS)
RESULT_COLUMNS = (*(f"rmse_{a}" for a in AXES), "rmse_true_total", "diverged", "reason",
                  "error", "sim_s", "wall_s", "worker")
COLUMNS = (*PARAM_COLUMNS, *RESULT_COLUMNS)


@functools.lru_cache(maxsize=16)
def _world(mission: str, sim: str, airframe: str):
    """Mission, environment and airframe, loaded once per worker process."""
    from offboard.airframe import load_airframe
    from offboard.mission import load_mission
    from sim.environment import load_environment

    return load_mission(mission), load_environment(sim), load_airframe(airframe)


@functools.lru_cache(maxsize=64)
def _gains(base: str, overrides_json: str):
    """A Gains from `base` with `overrides` deep-merged over it, via a file in this worker's
    temporary directory that `extends` the base by name (so a remote worker resolves the base
    in its own config/gains)."""
    import json
    import tempfile

    import yaml

    from offboard.control.gains import load_gains

    data = {"extends": base or "paper_hw", **json.loads(overrides_json)}
    data.setdefault("name", f"{base}+overrides")
    with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as f:
        yaml.safe_dump(data, f)
    try:
        return load_gains(f.name)
    finally:
        os.unlink(f.name)


def fly(flight: Flight) -> dict:
    """One flight -> one row of COLUMNS. Never raises for a flight's own failure: a controller
    or scenario that cannot be built gives a row with `error` set (diverged False)."""
    from offboard.simulate import Scenario, simulate

    row = dict(flight.params())
    row.update({f"rmse_{a}": float("nan") for a in AXES})
    row.update(rmse_true_total=float("nan"), diverged=False, reason="", error="", sim_s=0.0,
               wall_s=0.0, worker=f"{os.uname().nodename}:{os.getpid()}")
    t0 = time.perf_counter()
    try:
        mission, env, airframe = _world(flight.mission, flight.sim, flight.airframe)
        gains = flight.gains or None
        if flight.gains_overrides:
            import json

            gains = _gains(flight.gains, json.dumps(flight.gains_overrides, sort_keys=True))
        res = simulate(flight.controller, mission, airframe, env, t_end=flight.t_end,
                       seed=flight.seed, output=flight.output, gains=gains,
                       diverge_bound=flight.diverge_bound,
                       scenario=Scenario(**flight.scenario))
    except Exception as e:  # a flight that cannot fly is a result, not a crash of the sweep
        row["error"] = f"{type(e).__name__}: {e}".splitlines()[0]
        row["wall_s"] = time.perf_counter() - t0
        return row
    row.update({f"rmse_{a}": float(res.rmse[a]) for a in AXES})
    row.update(rmse_true_total=float(res.rmse_true["total"]), diverged=bool(res.diverged),
               reason=res.reason, sim_s=float(res.arrays["t"][-1]) if res.steps else 0.0,
               wall_s=time.perf_counter() - t0)
    return row


def warm_up() -> float:
    """Import the flight code and fly 0.1 s per controller (loads the numba kernel); s taken."""
    from offboard.control import CONTROLLERS
    from offboard.simulate import simulate

    t0 = time.perf_counter()
    for c in CONTROLLERS:
        simulate(c, "hold_circle_hold_smooth", t_end=0.1)
    return time.perf_counter() - t0


try:
    from distributed.diagnostics.plugin import WorkerPlugin
except ImportError:  # pragma: no cover - dask is a dependency; keeps `import` cheap elsewhere
    WorkerPlugin = object  # type: ignore[misc,assignment]


class WarmUp(WorkerPlugin):
    """Runs warm_up() once in every worker process, when it starts or joins."""

    name = "offboard-warm-up"

    def setup(self, worker) -> None:
        worker.offboard_warm_up_s = warm_up()


# ---------------------------------------------------------------------- table file
def read_table(path: Path) -> list[dict]:
    """Rows of flights.csv as dicts of strings ([] if the file does not exist)."""
    if not path.exists():
        return []
    with open(path, newline="") as f:
        r = csv.DictReader(f)
        if tuple(r.fieldnames or ()) != COLUMNS:
            raise ConfigError(f"{path}: expected the columns of an `offboard sweep` table "
                              f"(this version), found others; use another --out")
        return list(r)


class TableWriter:
    """Appends rows to flights.csv (header once), flushing every row."""

    def __init__(self, path: Path) -> None:
        new = not path.exists() or path.stat().st_size == 0
        self._f = open(path, "a", newline="")
        self._w = csv.DictWriter(self._f, fieldnames=COLUMNS)
        if new:
            self._w.writeheader()
            self._f.flush()

    def write(self, row: dict) -> None:
        self._w.writerow({k: _cell(row.get(k)) for k in COLUMNS})
        self._f.flush()

    def close(self) -> None:
        self._f.close()


def _cell(v):
    if isinstance(v, float):
        return repr(v)  # round-trips exactly; nan as 'nan'
    return "" if v is None else v


# ---------------------------------------------------------------------- running
def connect(scheduler: str | None, workers: int):
    """A dask Client: to `scheduler` (tcp://HOST:PORT), or to a new LocalCluster of `workers`
    single-threaded worker processes. Returns (client, cluster or None)."""
    import logging

    from distributed import Client, LocalCluster

    from offboard.cli import UserError

    if scheduler:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as e:
            raise UserError(f"--scheduler: cannot reach {scheduler} ({e})") from None
        return client, None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=":0", silence_logs=logging.ERROR)
    return Client(cluster), cluster


def run_flights(client, flights: Iterable[Flight], writer: TableWriter,
                on_row: Callable[[dict], None] | None = None,
                on_start: Callable[[], None] | None = None) -> tuple[int, float]:
    """Warm the workers up, submit the flights, write each row as it completes; returns (rows
    written, wall s from the first submission: warm-up excluded). on_start is called when
    the flights are submitted. Ctrl-C cancels what has not finished and re-raises after the
    finished rows are written."""
    from distributed import as_completed

    client.register_plugin(WarmUp())  # returns when every current worker has run setup()
    flights = list(flights)
    if on_start is not None:
        on_start()
    t0 = time.perf_counter()
    futures = [client.submit(fly, f, key=f"flight-{f.key}", pure=False) for f in flights]
    by_key = {fut.key: f for fut, f in zip(futures, flights, strict=True)}
    n = 0
    try:
        for fut in as_completed(futures):
            try:
                row = fut.result()
            except Exception as e:  # the worker died under it (KilledWorker, ...): a result
                row = dict(by_key[fut.key].params(), error=f"{type(e).__name__}: {e}"
                           .splitlines()[0])
            writer.write(row)
            n += 1
            if on_row is not None:
                on_row(row)
    except KeyboardInterrupt:
        client.cancel(futures)
        raise
    return n, time.perf_counter() - t0


def progress_bar():
    """A rich progress bar for a run of flights (flights done, rate, time left)."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                    TextColumn("{task.fields[rate]}"), TimeElapsedColumn(),
                    TimeRemainingColumn())


def sigterm_is_interrupt() -> None:
    """SIGTERM ends a sweep like Ctrl-C: finished flights kept, cluster closed, summary
    written (a batch system or `kill` stops it cleanly)."""
    import signal
    import threading

    def handler(signum, frame):
        raise KeyboardInterrupt

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, handler)


def add_cluster_arguments(p) -> None:
    """--workers / --scheduler: where the flights run (a LocalCluster or an existing cluster)."""
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="LocalCluster worker processes (default: the CPU count)")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:8786",
                   help="use an existing Dask cluster instead of a LocalCluster")


def cluster_workers(args) -> int:
    """The LocalCluster's worker count from --workers / --scheduler (UserError, one line, for a
    count below 1 or a count given with a scheduler, whose cluster has its own workers)."""
    import os

    from offboard.cli import UserError

    if args.workers is not None and args.workers < 1:
        raise UserError(f"--workers: expected a number >= 1, got {args.workers}")
    if args.workers is not None and args.scheduler:
        raise UserError("--workers: not with --scheduler (the cluster has its own workers)")
    return args.workers or os.cpu_count() or 1
