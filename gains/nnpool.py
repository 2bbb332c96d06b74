"""The six entry fits in worker processes, each with a one-thread BLAS.

Why processes with one BLAS thread each: the fit is small dense linear algebra (J'J of a
~500 x 78 Jacobian, a 78 x 78 solve, per epoch), and OpenBLAS spreads each such product
over every core. On the shared 2-core machine that made one fit 2.7x slower in wall time
than the same fit on one thread (1.28 s against 0.47 s for 500 epochs, measured beside
other jobs), and it leaves the second core nothing to do. So each worker is a fresh
(spawned) interpreter started with ``OPENBLAS_NUM_THREADS=1`` (and the OpenMP and MKL
equivalents) in its environment, fitting whole entries, ``jobs`` at a time.

Results equal :func:`gains.nnfit.fit_networks` run in one process with a one-thread BLAS,
bit for bit: each entry has its own generator (``SeedSequence(seed).spawn(6)[e]``) and is
fitted by one worker from start to end. Progress of an entry's restarts is reported when
that entry finishes, in the order entries finish.
"""

from __future__ import annotations

import multiprocessing
import os
import time
from collections.abc import Iterator
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from contextlib import contextmanager

from gains.nn import NetworkGains
from gains.nnfit import TrainingData, fit_data, network_from_fits, training_data
from gains.nnoptions import EntryFit, FitOptions, FitProgress, ProgressCallback
from gains.table import GainTable

__all__ = ["ONE_THREAD_ENV", "default_jobs", "fit_networks_parallel", "one_thread_blas"]

ONE_THREAD_ENV = {
    "OPENBLAS_NUM_THREADS": "1",
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
}


def default_jobs() -> int:
    """Worker processes by default: one per core, at most one per entry."""
    return max(1, min(6, os.cpu_count() or 1))


@contextmanager
def one_thread_blas() -> Iterator[None]:
    """``ONE_THREAD_ENV`` in os.environ while the block runs (workers spawned in it inherit
    it); the environment as it was afterwards."""
    saved = {name: os.environ.get(name) for name in ONE_THREAD_ENV}
    os.environ.update(ONE_THREAD_ENV)
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _fit_one(data: TrainingData, options: FitOptions) -> tuple[EntryFit, list[FitProgress]]:
    seen: list[FitProgress] = []
    return fit_data(data, options, seen.append), seen


def fit_networks_parallel(
    table: GainTable,
    options: FitOptions | None = None,
    progress: ProgressCallback | None = None,
    *,
    jobs: int | None = None,
    command: str = "",
) -> NetworkGains:
    """Fit all six networks to ``table`` in ``jobs`` one-BLAS-thread worker processes."""
    options = options or FitOptions()
    jobs = default_jobs() if jobs is None else max(1, min(6, jobs))
    stride = options.stride_for(len(table.times))
    data = [training_data(table, index, stride) for index in range(6)]
    start = time.perf_counter()
    fits: dict[int, EntryFit] = {}
    context = multiprocessing.get_context("spawn")
    with (
        one_thread_blas(),
        ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool,
    ):
        futures: dict[Future[tuple[EntryFit, list[FitProgress]]], int] = {
            pool.submit(_fit_one, d, options): d.index for d in data
        }
        for future in as_completed(futures):
            fit, seen = future.result()
            fits[futures[future]] = fit
            if progress is not None:
                for p in seen:
                    progress(p)
    return network_from_fits(
        table,
        [fits[index] for index in range(6)],
        options,
        elapsed_s=time.perf_counter() - start,
        command=command,
        jobs=jobs,
    )
