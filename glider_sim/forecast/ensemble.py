"""The ensemble on Dask (dask.distributed): each member is one task on a LocalCluster of this machine
or on the cluster of a running `dask scheduler` (`--scheduler tcp://HOST:8786`).

Nothing large goes through the scheduler: a task gets the ForecastSetup (paths and numbers) and the
member index, and returns its small result dict (glider_sim.forecast.member.run_member). The files
are opened by path on the workers, so on a cluster they must be at the same paths there (a shared
file system, or the same checkout on every host). A member that fails is reported with its reason;
so is a task that raised on its worker. Neither stops the forecast.
"""

from __future__ import annotations

import logging
import os
import sys
import time
from contextlib import contextmanager

from glider_sim.forecast.member import ForecastSetup, load_base, member_result, run_member, setup_paths


@contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None):
    """A distributed Client: to `scheduler`, or to a LocalCluster of `workers` single-threaded processes
    (the engine holds the GIL, so members scale with processes, not threads)."""
    from distributed import Client, LocalCluster

    if scheduler:
        client = Client(scheduler, timeout="30s")
        try:
            yield client
        finally:
            client.close()
        return
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(
        n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0", silence_logs=logging.ERROR
    )
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


def submit(setup: ForecastSetup, members: int, client, truth: bool = False, first_member: int = 0) -> list:
    """Queue members first_member .. first_member+members-1 (and the truth run if asked) as Dask tasks;
    returns [(future, setup, member, is_truth)]."""
    setup = setup_paths(setup)
    indices = list(range(first_member, first_member + members))
    futures = client.map(run_member, [setup] * len(indices), indices, [False] * len(indices), pure=False)
    tasks = [(f, setup, i, False) for f, i in zip(futures, indices)]
    if truth:
        tasks.append((client.submit(run_member, setup, 0, True, pure=False), setup, 0, True))
    return tasks


def collect(tasks: list, progress: bool = True) -> list[tuple[ForecastSetup, dict]]:
    """[(setup, result)] as the tasks finish, with a tqdm bar; a task that raised becomes a failed member."""
    from distributed import as_completed
    from tqdm import tqdm

    meta = {f.key: (setup, member, is_truth) for f, setup, member, is_truth in tasks}
    out = []
    failed = 0
    bar = tqdm(
        total=len(tasks),
        desc="members",
        unit="member",
        file=sys.stderr,
        disable=not progress,
        dynamic_ncols=True,
    )
    for fut in as_completed([t[0] for t in tasks]):
        setup, member, is_truth = meta[fut.key]
        try:
            res = fut.result()
        except Exception as exc:  # the task itself died (worker lost, import error ...)
            res = member_result(member, is_truth, status="failed", end="error",
                                reason=f"task failed on its worker: {type(exc).__name__}: {exc}")
        failed += res["status"] != "ok"
        out.append((setup, res))
        bar.set_postfix(failed=failed)
        bar.update()
    bar.close()
    return out


def run_ensemble(
    setup: ForecastSetup,
    members: int,
    client,
    progress: bool = True,
    truth: bool = False,
    first_member: int = 0,
) -> list[dict]:
    """Run the members (plus the truth run if asked) as Dask tasks; results sorted by member."""
    results = [r for _, r in collect(submit(setup, members, client, truth, first_member), progress)]
    return sorted(results, key=lambda r: (r["truth"], r["member"]))


def forecast(
    setup: ForecastSetup,
    members: int,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool = True,
) -> tuple[list[dict], dict]:
    """Validate the setup here (files, time window, vehicle), then run the members on Dask."""
    setup = setup_paths(setup)
    base = load_base(setup)  # a bad file or field fails now, before any task
    start = time.perf_counter()
    with dask_client(scheduler, workers) as client:
        n_workers = len(client.scheduler_info().get("workers", {}))
        t0 = time.perf_counter()
        results = run_ensemble(setup, members, client, progress)
        run_s = time.perf_counter() - t0
    info = {
        "members": members,
        "workers": n_workers,
        "scheduler": scheduler or "LocalCluster",
        "wall_s": time.perf_counter() - start,
        "ensemble_s": run_s,
        "start_time_utc": str(base.start_time)[:19] + "Z",
        "current_error": None
        if base.error is None
        else {
            "std_north_mps": base.error.std_north_mps,
            "std_east_mps": base.error.std_east_mps,
            "length_km": base.error.length_m / 1e3,
            "time_h": base.error.time_s / 3600.0,
        },
        "posterior": {k: {"mean": m, "std": s} for k, (m, s) in base.posterior.items()},
    }
    return results, info
