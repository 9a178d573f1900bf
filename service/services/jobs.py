"""Fits and blind datasets as jobs on a huey queue: bounded, drained by any number of processes, cancellable.

The queue is huey's (``huey.SqliteHuey`` in the data directory for the
embedded SQLite default, ``huey.PostgresHuey`` in the service's PostgreSQL
database otherwise, tables ``fitref_queue_*``): why huey and not
procrastinate, Dramatiq, Celery or arq is said in docs/architecture.md.  A
job is drained by ``fitref serve`` itself (``FITREF_QUEUE_IN_PROCESS``,
threads of the server process) and by any ``fitref worker`` process on any
host that reaches the same database; it runs in one of the draining
process's fit worker subprocesses (:class:`~service.services.fitting.FitPool`).

Bounded: a job is refused with :class:`~service.errors.QueueFull` (503 and
Retry-After) when ``FITREF_QUEUE_MAX`` jobs already wait.  Cancellable: a
job whose client gave up is revoked (a fit or a large scoring waited for on
the event loop, :meth:`Jobs.run_async`; a test run's blind datasets waited
for in a thread, :meth:`Jobs.run` with ``cancelled``); one still waiting is
never run, one running is noticed within 0.1 s by the process computing it,
which kills the fit's worker subprocess and stores no result.
"""
from __future__ import annotations

import math
import threading
import time

import anyio
from huey import PostgresHuey, SqliteHuey
from huey.exceptions import ResultTimeout
from sqlalchemy.engine import make_url

from ..errors import QueueFull
from .fitting import FitCancelled, FitPool

__all__ = ["Jobs", "make_huey", "create_queue_tables", "QUEUE_TABLES"]

TABLE_PREFIX = "fitref_queue"
#: huey's tables in the PostgreSQL database (huey creates and owns their layout; Alembic leaves them alone)
QUEUE_TABLES = tuple(f"{TABLE_PREFIX}_{t}" for t in ("kv", "schedule", "task", "counter"))


def make_huey(settings, create_tables: bool = False):
    """The huey queue of ``settings``: in the PostgreSQL database when there is one, else an SQLite file.

    Its tables are made by :func:`create_queue_tables` (``init_database``, i.e. when the service migrates): a
    service role that may not CREATE in the schema still uses them.
    """
    url = make_url(settings.url)
    if url.get_backend_name() == "postgresql":
        dsn = url.set(drivername="postgresql").render_as_string(hide_password=False)
        return PostgresHuey("fitref", dsn=dsn, table_prefix=TABLE_PREFIX, read_timeout=0.5,
                            create_tables=create_tables)
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    return SqliteHuey("fitref", filename=str(settings.data_dir / "queue.db"), timeout=30, create_tables=create_tables)


def create_queue_tables(settings) -> None:
    """Make the queue's tables (if absent) as the database's owner."""
    make_huey(settings, create_tables=True).storage.close()


class Jobs:
    """The queue, its one task (a fit worker request), and this process's fit workers that compute it."""

    def __init__(self, settings, fit_workers: int | None = None, create_tables: bool = False):
        self.settings = settings
        self.huey = make_huey(settings, create_tables)
        self.pool = FitPool(fit_workers or settings.fit_concurrency)
        self.max_queued = max(1, settings.queue_max)
        self._task = self.huey.task(context=True, name="fitref.fit_worker_request")(self._execute)
        self._stop = threading.Event()
        self._drains: list[threading.Thread] = []

    # -- the job, in whichever process drains it ------------------------------------------------------------------
    def _execute(self, request: dict, timeout_s: float, task=None):
        """The worker's answer; None (nothing stored) when the job was revoked meanwhile or ran out of time."""
        try:
            answer = self.pool.run(request, timeout_s, cancelled=lambda: self.huey.is_revoked(task))
        except FitCancelled:
            self._consume_revocation(task)
            return None
        except TimeoutError:
            return {"status": "timeout"}
        except RuntimeError as exc:    # the worker died without an answer: the service answers 500
            return {"status": "crash", "kind": type(exc).__name__, "message": str(exc)}
        if self.huey.is_revoked(task):
            self._consume_revocation(task)
            return None
        return answer

    def _consume_revocation(self, task) -> None:
        """Drop the revocation record of a job stopped while it ran: huey removes it only when it sees the job
        before running it, so a job revoked while running would leave it in the queue's store for good."""
        if task is not None:
            self.huey.is_revoked(task, peek=False)

    # -- submitting -----------------------------------------------------------------------------------------------
    def retry_after(self) -> int:
        """Seconds after which a refused job may find room: the time limit of the jobs ahead, per drain."""
        ahead = self.max_queued * self.settings.fit_timeout_s / max(1, self.settings.fit_concurrency)
        return max(1, math.ceil(min(ahead, 3600)))

    def submit(self, request: dict, timeout_s: float):
        """Enqueue one job (a huey Result) or refuse with QueueFull."""
        waiting = self.huey.pending_count()
        if waiting >= self.max_queued:
            raise QueueFull(f"the service's job queue holds its most ({self.max_queued} jobs waiting); "
                            f"try again in {self.retry_after()} s", retry_after=self.retry_after())
        return self._task(request, timeout_s)

    def abandon(self, result) -> None:
        """The client gave up: never run the job, stop it if it runs, and drop a result it may have left."""
        result.revoke()
        result.get(preserve=False)

    def run(self, request: dict, timeout_s: float, cancelled=None) -> dict:
        """Submit and wait in this thread (the FitPool interface of ``run_fit``/``run_blind``); TimeoutError when
        the job does not finish within its time limit after it starts.

        ``cancelled()``, asked before the job is queued and every few tens of milliseconds while it waits or runs,
        says the client gave up: the job is then abandoned (never run, or stopped) and FitCancelled raised.
        """
        if cancelled is not None and cancelled():
            raise FitCancelled
        result = self.submit(request, timeout_s)
        wait = timeout_s * (self.max_queued + 2) / max(1, self.settings.fit_concurrency) + 5
        try:
            if cancelled is None:
                answer = result.get(blocking=True, timeout=wait, max_delay=0.2)
            else:
                answer = self._poll(result, wait, cancelled)
        except ResultTimeout:
            self.abandon(result)
            raise TimeoutError from None
        except BaseException:
            self.abandon(result)
            raise
        if answer.get("status") == "timeout":
            raise TimeoutError
        return answer

    @staticmethod
    def _poll(result, wait: float, cancelled) -> dict:
        """The job's answer, asking ``cancelled()`` between looks (FitCancelled; ResultTimeout after ``wait`` s)."""
        end = time.monotonic() + wait
        delay = 0.01
        while True:
            answer = result.get()
            if answer is not None:
                return answer
            if cancelled():
                raise FitCancelled
            if time.monotonic() > end:
                raise ResultTimeout
            time.sleep(delay)
            delay = min(delay * 1.5, 0.05)

    async def run_async(self, request: dict, timeout_s: float, gave_up) -> dict | None:
        """Submit and wait on the event loop, asking ``await gave_up()`` meanwhile; None (job revoked) if it says
        so, a worker's answer otherwise ({"status": "timeout"} when the fit ran out of time)."""
        result = await anyio.to_thread.run_sync(self.submit, request, timeout_s)
        delay = 0.02
        try:
            while True:
                answer = await anyio.to_thread.run_sync(result.get)
                if answer is not None:
                    return answer
                if await gave_up():
                    await anyio.to_thread.run_sync(self.abandon, result)
                    return None
                await anyio.sleep(delay)
                delay = min(delay * 1.5, 0.2)
        except BaseException:
            with anyio.CancelScope(shield=True):
                await anyio.to_thread.run_sync(self.abandon, result)
            raise

    # -- draining in this process ---------------------------------------------------------------------------------
    def start_draining(self, threads: int) -> None:
        """Drain the queue from ``threads`` threads of this process (``fitref serve``'s in-process worker)."""
        for i in range(max(1, threads)):
            t = threading.Thread(target=self._drain, name=f"fitref-queue-{i}", daemon=True)
            t.start()
            self._drains.append(t)

    def _drain(self) -> None:
        while not self._stop.is_set():
            task = self.huey.dequeue()
            if task is None:
                self._stop.wait(0.05)
                continue
            self.huey.execute(task)

    def consumer(self, workers: int):
        """huey's own consumer over this queue (``fitref worker``): ``workers`` threads, signals handled."""
        return self.huey.create_consumer(workers=max(1, workers), worker_type="thread", periodic=False,
                                         initial_delay=0.05, max_delay=0.5)

    def close(self) -> None:
        self._stop.set()
        for t in self._drains:
            t.join(5)
        self.pool.close()
        self.huey.storage.close()
