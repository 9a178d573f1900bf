"""Reference fits of a user's own points, and test runs' blind datasets, in worker processes of their own.

A fit is CPU-bound for up to seconds and cannot be interrupted from Python,
so it runs in a separate worker process (``python -m
service.services.fit_worker``, talking JSON lines over its pipes): the event
loop stays free, and a fit that exceeds the time limit is stopped by killing
its worker, which is replaced on the next request.  Workers are plain
subprocesses rather than forks of the (threaded) server.
"""
from __future__ import annotations

import json
import queue
import subprocess
import sys
import threading
import time

from reference import errors as ref_errors

from ..errors import GenerationFailed, LimitExceeded

__all__ = ["FitPool", "FitCancelled", "run_fit", "run_blind", "fit_answer", "fit_request", "interpret"]


class FitCancelled(Exception):
    """The caller gave the fit up while it ran; its worker was killed."""


class _Worker:
    def __init__(self):
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "service.services.fit_worker"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, bufsize=1,
        )

    def alive(self) -> bool:
        return self.proc.poll() is None

    def kill(self) -> None:
        if self.alive():
            self.proc.kill()
        self.proc.wait(5)
        for f in (self.proc.stdin, self.proc.stdout):
            try:
                f.close()
            except OSError:
                pass

    def call(self, request: dict, timeout_s: float, cancelled=None) -> dict:
        """Send one request and wait for its answer.

        Raises TimeoutError after ``timeout_s``, FitCancelled as soon as
        ``cancelled()`` (asked every 0.1 s) is true; the worker is then killed.
        """
        self.proc.stdin.write(json.dumps(request) + "\n")
        self.proc.stdin.flush()
        box: list = []
        reader = threading.Thread(target=lambda: box.append(self.proc.stdout.readline()), daemon=True)
        reader.start()
        deadline = time.monotonic() + timeout_s
        while reader.is_alive():
            left = deadline - time.monotonic()
            if left <= 0:
                break
            reader.join(min(left, 0.1) if cancelled is not None else left)
            if reader.is_alive() and cancelled is not None and cancelled():
                self.kill()
                reader.join(5)
                raise FitCancelled
        if reader.is_alive() or not box:
            self.kill()
            reader.join(5)
            raise TimeoutError
        if not box[0]:
            raise RuntimeError("the fit worker ended without an answer")
        return json.loads(box[0])


class FitPool:
    """At most ``size`` workers, started on demand, killed on timeout or close."""

    def __init__(self, size: int = 1):
        self.size = max(1, size)
        self._idle: queue.LifoQueue = queue.LifoQueue()
        self._slots = threading.BoundedSemaphore(self.size)
        self._all: set = set()
        self._lock = threading.Lock()

    def _take(self) -> _Worker:
        while True:
            try:
                w = self._idle.get_nowait()
            except queue.Empty:
                w = _Worker()
                with self._lock:
                    self._all.add(w)
                return w
            if w.alive():
                return w
            self._forget(w)

    def _forget(self, w: _Worker) -> None:
        with self._lock:
            self._all.discard(w)

    def run(self, request: dict, timeout_s: float, cancelled=None) -> dict:
        with self._slots:
            w = self._take()
            try:
                answer = w.call(request, timeout_s, cancelled)
            except BaseException:
                w.kill()
                self._forget(w)
                raise
            self._idle.put(w)
            return answer

    def close(self) -> None:
        with self._lock:
            workers = list(self._all)
            self._all.clear()
        for w in workers:
            w.kill()


def fit_request(*, feature: str, points: list, criterion: str, digits: int, sigma: float | None,
                coordinates: str = "cartesian", radius: str | None = None, dimension: int | None = None) -> dict:
    """The worker's request for ``reference.fitting.fit.fit(...)`` (``dimension``: a flat's k, issue 15)."""
    out = {"task": "fit", "feature": feature, "points": points, "criterion": criterion, "digits": digits,
           "sigma": sigma, "coordinates": coordinates, "radius": radius}
    if dimension is not None:
        out["dimension"] = dimension
    return out


def _too_slow(timeout_s: float) -> str:
    return f"the reference fit did not finish within the {timeout_s:g} s limit; send fewer points or ask for fewer digits"


def run_fit(*, pool: FitPool, timeout_s: float, **arguments) -> dict:
    """``reference.fitting.fit.fit(...).to_dict()`` computed in a worker, or the error it raised."""
    return _answer(pool, fit_request(**arguments), timeout_s, _too_slow(timeout_s))


def fit_answer(msg: dict | None, timeout_s: float) -> dict:
    """The fit document of a worker's answer (None: it ran out of time), or the error it stands for."""
    if msg is None:
        raise LimitExceeded(_too_slow(timeout_s))
    return interpret(msg)


def run_blind(*, pool: FitPool, timeout_s: float, cancelled=None, **arguments) -> dict:
    """``service.services.blind.blind_dataset(**arguments)`` computed in a worker, or the error it raised.

    A worker process of its own: the certification holds the library's
    precision lock (``reference.numerics.arith.exclusive_precision``) for its whole fit,
    which in the server's threads would hold up every evaluation meanwhile.
    ``cancelled()`` true (the client hung up) stops it: FitCancelled.
    """
    try:
        return _answer(pool, {"task": "blind", "arguments": arguments}, timeout_s,
                       f"a blind dataset was not certified within the {timeout_s:g} s limit; ask for fewer datasets "
                       f"or try again", cancelled)
    except ref_errors.GenerationError as exc:   # the generator refused every design: the service's failing
        raise GenerationFailed(f"a blind dataset could not be certified ({exc}); please try again") from None


def _answer(pool: FitPool, req: dict, timeout_s: float, too_slow: str, cancelled=None) -> dict:
    try:
        msg = pool.run(req, timeout_s) if cancelled is None else pool.run(req, timeout_s, cancelled)
    except TimeoutError:
        raise LimitExceeded(too_slow) from None
    return interpret(msg)


def interpret(msg: dict):
    """A fit worker's answer: its result, or the error it stands for (a crash: RuntimeError, the service's 500)."""
    from .. import errors as service_errors

    if msg["status"] == "ok":
        return msg["result"]
    if msg["status"] == "error":
        if msg.get("source") == "service":
            cls = getattr(service_errors, msg["kind"], None)
            if isinstance(cls, type) and issubclass(cls, service_errors.ServiceError):
                raise cls(msg["message"])
        cls = getattr(ref_errors, msg["kind"], None)
        if not (isinstance(cls, type) and issubclass(cls, ref_errors.FitrefError)):
            cls = ref_errors.InputError
        raise cls(msg["message"])
    raise RuntimeError(f"the fit worker failed: {msg.get('kind')}: {msg.get('message')}")
