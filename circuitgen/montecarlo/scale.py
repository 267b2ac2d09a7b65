"""Where the batches run: in this process, in K local processes, or on a
running Dask distributed cluster. The batches are the same in every case
(fixed runs per batch, each run's values drawn before), so the results are
too.
"""

from __future__ import annotations

import socket
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

from circuitgen.montecarlo.batch import Batch, Plan, RunFigures, evaluate_batch

__all__ = ["BatchRunner", "SCHEDULER_TIMEOUT_S", "CONNECT_TIMEOUT_S"]

#: how long a scheduler's address may take to accept a TCP connection (one
#: where nothing listens is refused at once), then how long the scheduler
#: that accepted it may take to answer dask's handshake
CONNECT_TIMEOUT_S = 4.0
SCHEDULER_TIMEOUT_S = 30.0


class BatchRunner:
    """``with BatchRunner(plan, workers, scheduler) as run: run(batches)``:
    evaluates batches (lists of (index, values)) and returns every (index,
    figures) sorted by index; the processes or the Dask client live as long
    as the ``with``."""

    def __init__(self, plan: Plan | None, workers: int = 1,
                 scheduler: str | None = None) -> None:
        self.plan, self.workers, self.scheduler = plan, workers, scheduler
        self._pool: ProcessPoolExecutor | None = None
        self._client: Any = None
        self._plan_f: Any = None

    def set_plan(self, plan: Plan) -> None:
        """The Plan every later batch runs with (sent once to a cluster)."""
        self.plan = plan
        if self._client is not None:
            [self._plan_f] = self._client.scatter([plan], broadcast=True)

    def __enter__(self) -> BatchRunner:
        if self.scheduler is not None:
            host, port = self.scheduler.removeprefix("tcp://").rsplit(":", 1)
            # nothing listening: refused (OSError) before dask retries for its timeout
            socket.create_connection((host.strip("[]"), int(port)),
                                     timeout=CONNECT_TIMEOUT_S).close()
            from distributed import Client          # dask: a heavy optional import
            self._client = Client(self.scheduler, timeout=SCHEDULER_TIMEOUT_S)
            if self.plan is not None:
                self.set_plan(self.plan)
        elif self.workers > 1:
            self._pool = ProcessPoolExecutor(max_workers=self.workers)
        return self

    def __exit__(self, *exc: object) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
        if self._client is not None:
            self._client.close()

    def __call__(self, batches: Sequence[Batch],
                 done: Callable[[int], object] | None = None) -> list[RunFigures]:
        done = done or (lambda n: None)
        out: list[RunFigures] = []
        plan = self.plan
        if plan is None:
            raise RuntimeError("BatchRunner: set_plan() before running batches")
        if self._client is not None:
            from distributed import as_completed as dask_completed  # dask, as above
            futures = self._client.map(evaluate_batch, [self._plan_f] * len(batches), batches,
                                       pure=False)
            sizes = {f.key: len(b) for f, b in zip(futures, batches)}
            for fut in dask_completed(futures):
                out += fut.result()
                done(sizes[fut.key])
        elif self._pool is not None:
            pending = {self._pool.submit(evaluate_batch, plan, b): len(b) for b in batches}
            for done_f in as_completed(pending):
                out += done_f.result()
                done(pending[done_f])
        else:
            for b in batches:
                out += evaluate_batch(plan, b)
                done(len(b))
        return sorted(out, key=lambda item: item[0])
