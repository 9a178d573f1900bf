"""Comparisons scored in worker processes, each with its own precision state and its own caches.

mpmath's working precision is process-wide, so inside one process the
comparisons take turns on ``reference.numerics.arith.exclusive_precision``:
a last-digit submission that costs a second would hold every other
evaluation of the server for that second.  Here each comparison runs in a
worker process of a pool of ``FITREF_SCORING_WORKERS``; a request waits only
for a free worker, never for another request's arithmetic.  The lock stays
where it is for the offline path (``fitref compare``) and is uncontended in
a worker, which scores one request at a time.

Each worker keeps the dataset documents it was sent and their prepared
points (``service.services.scoring.PREPARED``, i.e.
``reference.compare.prepare`` and the ``PreparedPoints._memoised``
reference-side values) in caches of its own: the pool sends a dataset's
document only to a worker that does not hold it yet, and prefers an idle
worker that does.  The worker runs the same ``scoring.score`` as the server
would, so the report is the same one, byte for byte.

Workers are forked from a ``multiprocessing`` fork server that has imported
the reference library once (a clean single-threaded process, unlike the
server): a new worker costs milliseconds, not the second of a fresh
interpreter's imports.
"""
from __future__ import annotations

import multiprocessing
import threading
from collections import OrderedDict

from reference import errors as ref_errors

__all__ = ["ScoringPool"]

_PRELOAD = ["service.services.scoring", "service.services.scoring_pool"]
_CTX = None
_CTX_LOCK = threading.Lock()


def _context():
    global _CTX
    with _CTX_LOCK:
        if _CTX is None:
            ctx = multiprocessing.get_context("forkserver")
            ctx.set_forkserver_preload(_PRELOAD)
            _CTX = ctx
        return _CTX


def _serve(conn, cache_size: int) -> None:
    """The worker's loop: ``(key, dataset | None, arguments)`` in, ``("ok", report)`` or an error out."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)    # Ctrl-C is the server's to handle: it then closes the pool
    from reference.errors import FitrefError
    from service.errors import ServiceError
    from service.services.scoring import score

    documents: OrderedDict = OrderedDict()
    while True:
        try:
            key, dataset, arguments = conn.recv()
        except (EOFError, OSError):
            return
        if dataset is None:
            dataset = documents.get(key)
            if dataset is None:
                conn.send(("missing",))
                continue
            documents.move_to_end(key)
        elif key is not None:
            documents[key] = dataset
            while len(documents) > cache_size:
                documents.popitem(last=False)
        try:
            out = ("ok", score(dataset=dataset, **arguments))
        except FitrefError as exc:
            out = ("error", "reference", type(exc).__name__, str(exc), getattr(exc, "kind", None))
        except ServiceError as exc:
            out = ("error", "service", type(exc).__name__, exc.message, None)
        except Exception as exc:  # the server answers 500
            out = ("crash", type(exc).__name__, str(exc))
        conn.send(out)


class _Worker:
    def __init__(self, cache_size: int):
        ctx = _context()
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_serve, args=(child, cache_size), daemon=True, name="fitref-scoring")
        self.proc.start()
        child.close()
        self.held: OrderedDict = OrderedDict()   # the keys this worker's document cache holds, oldest first
        self.cache_size = cache_size

    def alive(self) -> bool:
        return self.proc.is_alive()

    def kill(self) -> None:
        if self.proc.is_alive():
            self.proc.kill()
        self.proc.join(5)
        self.conn.close()

    def _remember(self, key) -> None:
        if key is None:
            return
        self.held[key] = True
        self.held.move_to_end(key)
        while len(self.held) > self.cache_size:
            self.held.popitem(last=False)

    def score(self, key, dataset: dict, arguments: dict):
        send_document = key is None or key not in self.held
        self.conn.send((key, dataset if send_document else None, arguments))
        reply = self.conn.recv()
        if reply[0] == "missing":   # the worker's cache and this mirror disagree: send the document after all
            self.conn.send((key, dataset, arguments))
            reply = self.conn.recv()
        self._remember(key)
        return reply


def _key(dataset: dict):
    """What identifies a dataset's document in a worker's cache (None: not cached, sent every time)."""
    sha = dataset.get("points_sha256")
    if not sha or not dataset.get("id") or not isinstance(dataset.get("reference"), dict):
        return None
    coords = dataset.get("coordinates", dataset["reference"].get("coordinates", "cartesian"))
    return dataset["id"], sha, dataset.get("feature"), coords


class ScoringPool:
    """At most ``size`` scoring workers, started on demand; ``score`` blocks the calling thread until its report."""

    def __init__(self, size: int = 2, cache_size: int = 8):
        self.size = max(1, size)
        self.cache_size = cache_size
        self._slots = threading.BoundedSemaphore(self.size)
        self._idle: list[_Worker] = []      # most recently used last
        self._all: set = set()
        self._lock = threading.Lock()
        self._closed = False

    def _take(self, key) -> _Worker:
        with self._lock:
            if self._closed:
                raise RuntimeError("the scoring pool is closed")
            for w in [w for w in self._idle if not w.alive()]:
                self._idle.remove(w)
                self._all.discard(w)
            for i in range(len(self._idle) - 1, -1, -1):
                if key is not None and key in self._idle[i].held:
                    return self._idle.pop(i)
            if self._idle and len(self._all) >= self.size:
                return self._idle.pop()
        w = _Worker(self.cache_size)         # room for one more: a worker of its own rather than a cache miss
        with self._lock:
            self._all.add(w)
        return w

    def score(self, *, dataset: dict, **arguments) -> dict:
        """``service.services.scoring.score(dataset=dataset, **arguments)``, computed in a worker."""
        key = _key(dataset)
        with self._slots:
            w = self._take(key)
            try:
                reply = w.score(key, dataset, arguments)
            except BaseException:
                w.kill()
                with self._lock:
                    self._all.discard(w)
                raise
            with self._lock:
                if self._closed:
                    w.kill()
                else:
                    self._idle.append(w)
        return _result(reply)

    def close(self) -> None:
        with self._lock:
            self._closed = True
            workers = list(self._all)
            self._all.clear()
            self._idle.clear()
        for w in workers:
            w.kill()


def _result(reply) -> dict:
    if reply[0] == "ok":
        return reply[1]
    if reply[0] == "error":
        _, source, kind, message, ref_kind = reply
        if source == "service":
            from .. import errors as service_errors

            cls = getattr(service_errors, kind, None)
            if isinstance(cls, type) and issubclass(cls, service_errors.ServiceError):
                raise cls(message)
        cls = getattr(ref_errors, kind, None)
        if not (isinstance(cls, type) and issubclass(cls, ref_errors.FitrefError)):
            cls = ref_errors.InputError
        exc = cls(message)
        if ref_kind is not None:
            exc.kind = ref_kind
        raise exc
    raise RuntimeError(f"the scoring worker failed: {reply[1]}: {reply[2]}")
