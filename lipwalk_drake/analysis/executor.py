"""Where the analysis commands run their tasks: local processes, this process, or a Dask cluster.

``sweep``, ``suite``, ``limit-cycle`` and ``study`` submit plain-dict tasks to any
:class:`concurrent.futures.Executor` from :func:`make_executor`: a local process pool
(``spawn``, so no Drake state is forked) by default, this process for ``workers=0``
(:class:`SerialExecutor`), or a Dask ``distributed`` cluster (``--scheduler``). Workers receive a
scenario as YAML text and return plain dicts of floats and strings; no Drake object crosses a
process boundary.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import contextlib
import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence

from lipwalk_drake.progress import Progress

__all__ = [
    "SerialExecutor",
    "add_executor_arguments",
    "executor_for",
    "make_executor",
    "run_tasks",
]


class SerialExecutor(cf.Executor):
    """Runs each task at submit time in this process (``workers=0``; debugging and tests)."""

    def submit(self, fn, /, *args, **kwargs) -> cf.Future:  # noqa: D102
        fut: cf.Future = cf.Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as err:  # noqa: BLE001 - delivered through the future
            fut.set_exception(err)
        return fut


@contextlib.contextmanager
def make_executor(
    workers: int | None = None, scheduler: str | None = None
) -> Iterator[cf.Executor]:
    """The executor a command runs on.

    Args:
        workers: local worker processes (``spawn`` context, so no Drake state is forked);
            0 runs in this process; None uses ``os.cpu_count()``.
        scheduler: a Dask scheduler address (``tcp://host:port``); the tasks then run on that
            cluster's workers, which must have ``lipwalk_drake`` installed.
    """
    if scheduler:
        from distributed import Client

        client = Client(scheduler)
        try:
            yield client.get_executor(pure=False)
        finally:
            client.close()
        return
    n = (os.cpu_count() or 1) if workers is None else workers
    if n <= 0:
        yield SerialExecutor()
        return
    ctx = multiprocessing.get_context("spawn")
    with cf.ProcessPoolExecutor(max_workers=n, mp_context=ctx) as pool:
        yield pool


def executor_for(
    executor: cf.Executor | None, workers: int | None, scheduler: str | None
) -> contextlib.AbstractContextManager[cf.Executor]:
    """``executor`` itself when given (not shut down here), else :func:`make_executor`."""
    if executor is not None:
        return contextlib.nullcontext(executor)
    return make_executor(workers, scheduler)


def run_tasks(
    executor: cf.Executor,
    fn: Callable[[dict], dict],
    tasks: Sequence[dict],
    progress: Progress | None = None,
    on_result: Callable[[int, dict], None] | None = None,
) -> list[dict]:
    """Run ``fn(task)`` for every task on ``executor``; results in task order.

    ``on_result(index, result)`` is called in this process as each one finishes, and
    ``progress`` advances by one per task.
    """
    futures = {executor.submit(fn, task): i for i, task in enumerate(tasks)}
    results: list[dict | None] = [None] * len(tasks)
    for fut in cf.as_completed(futures):
        i = futures[fut]
        results[i] = fut.result()
        if on_result is not None:
            on_result(i, results[i])
        if progress is not None:
            progress.advance()
    return results  # type: ignore[return-value]


def add_executor_arguments(p: argparse.ArgumentParser) -> None:
    """``--workers``, ``--scheduler``, ``--set`` and ``--quiet`` (every analysis command)."""
    from lipwalk_drake.scenario import add_override_argument

    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="local worker processes (default: the CPU count; 0: in this process)",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="tcp://HOST:PORT",
        help="run on this Dask distributed scheduler instead of local processes "
        "(default: none, local processes; needs the [dask] extra)",
    )
    add_override_argument(
        p,
        "override a scenario field, e.g. --set planner.e_des=0.3 (repeatable)",
    )
    p.add_argument(
        "--quiet",
        action="store_true",
        help="no progress display (without it, a bar on a terminal, else a line every 5 s)",
    )
