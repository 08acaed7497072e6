"""Executors of a campaign: the same :func:`~scenarios.campaign.batch.run_sample_batch` in this process, in
``concurrent.futures`` processes, or on a Dask cluster (the optional extra ``[dask]``)."""

from __future__ import annotations

import concurrent.futures
import multiprocessing
from collections.abc import Callable, Iterator

from scenarios.campaign.batch import run_sample_batch
from scenarios.campaign.config import CampaignError, MonteCarloConfig

__all__ = ["EXECUTORS", "check_executor", "sequential"]

Job = tuple[int, ...]


def sequential(campaign: MonteCarloConfig, jobs: list[Job], workers: int, scheduler: str | None) -> Iterator[list]:
    for job in jobs:
        yield run_sample_batch(campaign, job)


def _processes(campaign: MonteCarloConfig, jobs: list[Job], workers: int, scheduler: str | None) -> Iterator[list]:
    # fork: the children need not re-import the caller's __main__ (``python -m scenarios`` has no guard)
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
    pool = concurrent.futures.ProcessPoolExecutor(max_workers=workers, mp_context=ctx)
    try:
        futures = [pool.submit(run_sample_batch, campaign, job) for job in jobs]
        for fut in concurrent.futures.as_completed(futures):
            yield fut.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _dask(campaign: MonteCarloConfig, jobs: list[Job], workers: int, scheduler: str | None) -> Iterator[list]:
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        futures = [client.submit(run_sample_batch, campaign, job, pure=False) for job in jobs]
        for fut in as_completed(futures):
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
