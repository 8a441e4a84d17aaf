"""Running independent tasks in local worker processes, with one progress bar in the parent.

Each task is a picklable callable taking a ``progress`` function (called with the simulated
seconds it completed); results come back in task order. Also the thread policy of the
simulation loops (:func:`one_blas_thread`).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import queue as queue_mod
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from functools import wraps
from typing import Any

__all__ = ["run_tasks", "default_jobs", "one_blas_thread"]


def one_blas_thread(fn: Callable) -> Callable:
    """Run ``fn`` with BLAS (OpenBLAS, through threadpoolctl) on one thread, from the main
    thread.

    For the simulation loops. A multi-threaded BLAS product (a chunk's features) leaves its
    threads spinning after it returns, and on two cores they take CPU from the per-tick loop
    and from ``abaInParallel``'s OpenMP threads: a 2 s UR5 RBFNN-O run ticked at 34 us instead
    of 24 us. The loops' own BLAS calls are small; a large lattice's feature products run on
    one thread too, which costs little beside its per-tick weight update.

    The limit is the process's, so only the main thread sets it: simulations that run in
    other threads (a Dask worker's) leave it as it is, rather than race to restore it.
    """

    @wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        if threading.current_thread() is not threading.main_thread():
            return fn(*args, **kwargs)
        from threadpoolctl import threadpool_limits

        with threadpool_limits(limits=1, user_api="blas"):
            return fn(*args, **kwargs)

    return wrapper


def default_jobs() -> int:
    """Worker processes to use by default: the cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _context() -> mp.context.BaseContext:
    # fork starts workers in milliseconds with Pinocchio already imported; elsewhere use spawn.
    methods = mp.get_all_start_methods()
    return mp.get_context("fork" if "fork" in methods else "spawn")


def _run_with_queue(task: Callable[[Callable[[float], None]], Any], q: Any) -> Any:
    return task(q.put)


def run_tasks(
    tasks: Sequence[Callable[[Callable[[float], None]], Any]],
    jobs: int,
    *,
    total: float | None = None,
    label: str = "simulate",
    progress: bool = True,
) -> list[Any]:
    """Run ``tasks`` on up to ``jobs`` processes (in this process when ``jobs == 1``).

    Parameters
    ----------
    tasks : sequence of callable
        ``task(progress) -> result``; ``progress(seconds)`` reports simulated time done.
    jobs : int
        Worker processes.
    total : float, optional
        Total simulated seconds over all tasks, for the bar.
    label : str
        Bar label.
    progress : bool
        Show the bar.

    Returns
    -------
    list
        The tasks' results, in order.
    """
    bar = None
    if progress:
        from .progress import bar as seconds_bar

        bar = seconds_bar(total or None, label)
    tick = bar.update if bar is not None else (lambda _s: None)
    try:
        if jobs <= 1 or len(tasks) <= 1:
            return [task(tick) for task in tasks]
        ctx = _context()
        with ctx.Manager() as manager:
            q = manager.Queue()
            stop = threading.Event()

            def pump() -> None:
                while not stop.is_set():
                    try:
                        tick(q.get(timeout=0.1))
                    except queue_mod.Empty:
                        continue
                    except (EOFError, OSError):
                        return

            th = threading.Thread(target=pump, daemon=True)
            th.start()
            try:
                with ProcessPoolExecutor(max_workers=min(jobs, len(tasks)), mp_context=ctx) as ex:
                    futures = [ex.submit(_run_with_queue, task, q) for task in tasks]
                    return [f.result() for f in futures]
            finally:
                stop.set()
                th.join()
    finally:
        if bar is not None:
            bar.close()
