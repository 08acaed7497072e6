"""Executors of a campaign: the same :func:`~scenarios.campaign.batch.run_sample_batch` in this process, in
``concurrent.futures`` processes, or on a Dask cluster (the optional extra ``[dask]``).

Each takes the campaign's :class:`~scenarios.progress.CampaignProgress` (or None): in this process the batch's
loop reports to it; a worker process counts its loop's reports into a shared integer the progress reads (so the
compile notice knows whether any loop has started); a Dask cluster reports nothing but its finished batches.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import signal
from collections.abc import Callable, Iterator
from typing import Any

from scenarios.campaign.batch import run_sample_batch
from scenarios.campaign.config import CampaignError, MonteCarloConfig

__all__ = ["EXECUTORS", "check_executor", "sequential"]

Job = tuple[int, ...]
_REPORTS: Any = None  # in a worker process: the shared count of its loops' progress reports


def sequential(campaign: MonteCarloConfig, jobs: list[Job], workers: int, scheduler: str | None,
               progress=None) -> Iterator[list]:
    shown = progress is not None and progress.enabled
    for job in jobs:
        yield run_sample_batch(campaign, job, progress=progress.step) if shown else run_sample_batch(campaign, job)


def _worker_init(reports=None) -> None:
    """A worker process's initializer: Ctrl-C and SIGTERM are the parent's (it stops the workers; a worker that
    took them itself could stop inside the pool's queues and hang the parent), and keep the shared counter."""
    global _REPORTS
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _REPORTS = reports


def _report(t: float, t_final: float) -> None:
    _REPORTS.value += 1  # unlocked: the parent only asks whether it is still 0


def _counted_batch(campaign: MonteCarloConfig, job: Job) -> list:
    return run_sample_batch(campaign, job, progress=_report)


def _processes(campaign: MonteCarloConfig, jobs: list[Job], workers: int, scheduler: str | None,
               progress=None) -> Iterator[list]:
    # fork: the children need not re-import the caller's __main__ (``python -m scenarios`` has no guard)
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
    if progress is None or not progress.enabled:
        pool = concurrent.futures.ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init)
        run = run_sample_batch
    else:
        progress.ticks = ctx.RawValue("q", 0)
        pool = concurrent.futures.ProcessPoolExecutor(max_workers=workers, mp_context=ctx,
                                                      initializer=_worker_init, initargs=(progress.ticks,))
        run = _counted_batch
    futures = []
    try:
        futures = [pool.submit(run, campaign, job) for job in jobs]
        for fut in concurrent.futures.as_completed(futures):
            yield fut.result()
    finally:
        if not all(f.done() for f in futures):  # stopped early (Ctrl-C, an error): drop the batches in flight
            for proc in list(getattr(pool, "_processes", {}).values()):  # (no public way before Python 3.14)
                proc.terminate()
        pool.shutdown(wait=True, cancel_futures=True)


def _dask(campaign: MonteCarloConfig, jobs: list[Job], workers: int, scheduler: str | None,
          progress=None) -> Iterator[list]:
    from distributed import Client, LocalCluster, as_completed

    if progress is not None:
        progress.notice.cancel()  # the cluster's workers say nothing of their loops: no notice either way

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        futures = [client.submit(run_sample_batch, campaign, job, pure=False) for job in jobs]
        # this client's loop: as_completed would otherwise take default_client()'s, another client's when the caller
        # holds one too (a notebook, the tests), and the futures' results would be awaited on the wrong loop
        for fut in as_completed(futures, loop=client.loop):
            yield fut.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


EXECUTORS: dict[str, Callable[..., Iterator[list]]] = {"local": _processes, "dask": _dask}


def check_executor(executor: str) -> None:
    """Raise CampaignError when the executor is unknown or its engine is not installed."""
    if executor not in EXECUTORS:
        raise CampaignError(f"--executor {executor!r} is not allowed; allowed: {', '.join(EXECUTORS)}")
    if executor == "dask":
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise CampaignError("--executor dask needs the optional extra: pip install -e '.[dask]'") from None
