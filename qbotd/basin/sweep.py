"""A basin sweep over a grid, in worker processes, with progress.

The grid's starts are cut into chunks (two per worker, so progress moves and a slow
worker on the shared machine is balanced by the others); each chunk is stepped as arrays
by :func:`qbotd.basin.batch.run_starts`. Workers are fresh (spawned) interpreters with a
one-thread BLAS (``gains.nnpool.one_thread_blas``; the sweep does no BLAS work, but a
multi-threaded BLAS in each of two workers would fight for the two cores), each given the
table and the setup once. ``jobs = 1`` runs the chunks in this process. Results do not
depend on the chunking or the number of workers (each start is stepped on its own; the
test checks it).
"""

from __future__ import annotations

import multiprocessing
import os
import time
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass

import numpy as np

from gains import GainTable
from gains.nnpool import one_thread_blas
from qbotd.basin.batch import Outcomes, SweepSetup, run_starts
from qbotd.basin.grid import Grid

__all__ = ["BasinResult", "ProgressCallback", "default_jobs", "sweep"]

ProgressCallback = Callable[[int, int, float], None]  # starts done, total, elapsed s
_CHUNKS_PER_JOB = 2
_MIN_CHUNK = 128

_worker: dict[str, object] = {}  # each worker process's table and setup (set once)


@dataclass(frozen=True)
class BasinResult:
    """The grid, every start's outcome (in ``grid.starts()`` order), the wall time."""

    grid: Grid
    outcomes: Outcomes
    elapsed_s: float
    jobs: int

    def results(self) -> dict[str, np.ndarray]:
        """The outcomes on the grid, each of shape (nx, ny, ntheta)."""
        shape = self.grid.shape
        return {
            name: np.asarray(getattr(self.outcomes, name)).reshape(shape)
            for name in ("converged", "settle_time_s", "reversing_fraction",
                         "saturated_fraction", "faulted")
        }  # fmt: skip


def default_jobs() -> int:
    """One worker per core."""
    return max(1, os.cpu_count() or 1)


def _init_worker(table: GainTable, setup: SweepSetup) -> None:
    _worker["table"], _worker["setup"] = table, setup


def _run_chunk(starts: np.ndarray) -> Outcomes:
    table, setup = _worker["table"], _worker["setup"]
    assert isinstance(table, GainTable) and isinstance(setup, SweepSetup)
    return run_starts(table, starts, setup)


def sweep(
    table: GainTable,
    grid: Grid,
    setup: SweepSetup,
    *,
    jobs: int = 1,
    progress: ProgressCallback | None = None,
) -> BasinResult:
    """Every start of ``grid`` through the whole trajectory, in ``jobs`` processes."""
    starts = grid.starts()
    jobs = max(1, min(jobs, len(starts) // _MIN_CHUNK or 1))
    count = max(1, min(jobs * _CHUNKS_PER_JOB, len(starts) // _MIN_CHUNK))
    chunks = np.array_split(starts, count)
    began = time.perf_counter()
    parts: dict[int, Outcomes] = {}
    done = 0

    def finished(index: int, part: Outcomes) -> None:
        nonlocal done
        parts[index] = part
        done += len(chunks[index])
        if progress is not None:
            progress(done, len(starts), time.perf_counter() - began)

    if jobs == 1:
        for i, chunk in enumerate(chunks):
            finished(i, run_starts(table, chunk, setup))
    else:
        context = multiprocessing.get_context("spawn")
        with (
            one_thread_blas(),
            ProcessPoolExecutor(
                max_workers=jobs,
                mp_context=context,
                initializer=_init_worker,
                initargs=(table, setup),
            ) as pool,
        ):
            futures: dict[Future[Outcomes], int] = {
                pool.submit(_run_chunk, chunk): i for i, chunk in enumerate(chunks)
            }
            for future in as_completed(futures):
                finished(futures[future], future.result())
    outcomes = Outcomes.concat([parts[i] for i in range(len(chunks))])
    return BasinResult(grid, outcomes, time.perf_counter() - began, jobs)
