"""Spreading a population over evaluation workers: the optimizer's scheduler, without ROS.

A *worker* evaluates chunks of candidates somewhere else (an ``evaluator`` node
reached through its ``<node>/evaluate`` action, in :mod:`susp_ros.nodes.clients`;
a fake one in the tests).  It is anything with a ``name``, an ``alive()`` test
(is it on the network now?) and ``submit(X)``, which sends the rows ``X`` and
returns a :class:`Ticket` at once; the ticket later says whether the request was
accepted and holds the results.  Nothing here blocks on a worker: the
:class:`Scheduler` polls its tickets and waits on an injected :class:`Clock`,
so a test drives it with a fake clock and no sleeps.

What :meth:`Scheduler.evaluate` does with one population (docs/distributed.md):

* looks for new workers first (``discover``): one that joins mid-run is used
  from the next batch;
* splits the population into contiguous chunks in proportion to each worker's
  measured speed (:func:`split`; designs per second of its last chunks, a moving
  average; an unmeasured worker counts as the mean of the measured ones);
* sends every chunk at once and waits for all of them together, at most
  ``timeout`` s from the send.  A request not accepted within
  ``accept_timeout`` is sent again (``resends`` times: a goal lost while DDS is
  still matching a new worker; evaluation is a pure function of the chunk, so a
  second answer is harmless, and the first one to come is used);
* a chunk whose worker refuses it, answers with the wrong number of results,
  leaves the network for ``gone_grace`` s or does not answer in time is marked
  failed, its worker dead (not used again in this run while another is left),
  and the failed chunks go round robin to the live workers, for at most as many
  rounds as there are workers plus one.  An answer that arrives from a dead
  worker later is ignored.

Every result is a pure function of its candidate, so the results of a batch do
not depend on how it was split or where a chunk was retried.
"""
from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable, Collection, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, TypeVar

import numpy as np

from ..errors import EvaluationError

__all__ = ["Ticket", "Worker", "Clock", "MonotonicClock", "Scheduler", "split", "spread", "wait_until"]

Result = dict[str, Any]
L = TypeVar("L")
R = TypeVar("R")


class Ticket(Protocol):
    """One request sent to a worker."""

    def accepted(self) -> bool | None:
        """True once the worker took the request, False if it refused it, None while it has not answered."""

    def results(self) -> list[Result] | None:
        """The result dicts, one per row sent, once the worker answered; None before."""


class Worker(Protocol):
    """Something that evaluates chunks of candidates (an evaluator node, a fake in the tests)."""

    name: str

    def submit(self, X: np.ndarray) -> Ticket:
        """Send the candidates ``X`` (rows of the population) for evaluation; return at once."""

    def alive(self) -> bool:
        """Whether the worker is on the network now (a server that is gone cannot answer)."""


class Clock(Protocol):
    """Time as the scheduler sees it: injected so that tests need no sleeps."""

    def now(self) -> float:
        """Seconds, monotonic."""

    def wait(self, seconds: float) -> None:
        """Let ``seconds`` pass, or fewer if a ticket may have changed meanwhile."""


class MonotonicClock:
    """The wall clock; :meth:`notify` (e.g. from a future's done callback) ends a :meth:`wait` early."""

    def __init__(self) -> None:
        self._event = threading.Event()

    def now(self) -> float:
        return time.monotonic()

    def wait(self, seconds: float) -> None:
        self._event.wait(max(0.0, seconds))
        self._event.clear()

    def notify(self, *_: Any) -> None:
        self._event.set()


def split(n: int, speeds: Sequence[float]) -> list[np.ndarray]:
    """Split indices 0..n-1 into contiguous chunks in proportion to ``speeds`` (largest remainder).

    A worker not measured yet (speed 0) counts as the mean of the measured ones (1 if none is).
    """
    known = [v for v in speeds if v > 0]
    w = np.array([v if v > 0 else (float(np.mean(known)) if known else 1.0) for v in speeds], dtype=float)
    if n == 0 or not len(w):
        return []
    share = n * w / w.sum()
    counts = np.floor(share).astype(int)
    for k in np.argsort(-(share - counts), kind="stable")[: n - counts.sum()]:
        counts[k] += 1
    return np.split(np.arange(n), np.cumsum(counts)[:-1])


def wait_until(missing: Callable[[], list[str]], timeout: float, clock: Clock, poll: float = 0.05) -> list[str]:
    """Wait (at most ``timeout`` s) until ``missing()`` is empty; return what is still missing then."""
    t0 = clock.now()
    while (gone := missing()) and clock.now() - t0 <= timeout:
        clock.wait(poll)
    return gone


def spread(n: int, lanes: Sequence[L], run: Callable[[L, int], R]) -> list[R]:
    """Items 0..n-1 over ``lanes`` running in parallel, each lane taking the next item when it is free.

    ``run(lane, i)`` computes item i; the results come back in item order.  The first
    exception of any lane stops the others taking new items and is raised here.
    """
    todo: queue.SimpleQueue[int] = queue.SimpleQueue()
    for i in range(n):
        todo.put(i)
    out: list[Any] = [None] * n
    errors: list[BaseException] = []

    def work(lane: L) -> None:
        while not errors:
            try:
                i = todo.get_nowait()
            except queue.Empty:
                return
            try:
                out[i] = run(lane, i)
            except BaseException as exc:  # noqa: BLE001 - re-raised in the caller's thread
                errors.append(exc)
                return

    used = list(lanes[:max(1, n)])
    if len(used) == 1:
        work(used[0])
    else:
        threads = [threading.Thread(target=work, args=(lane,), name=f"lane{k}", daemon=True)
                   for k, lane in enumerate(used)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    if errors:
        raise errors[0]
    return out


@dataclass
class _Job:
    """One chunk in one round: where it went, its requests (the latest last), when it was last sent."""

    worker: Worker
    index: np.ndarray
    tickets: list[Ticket]
    sent: float
    gone_since: float | None = None
    accepted: bool = False
    why: str = field(default="")


class Scheduler:
    """Evaluates populations over a changing set of workers; an :data:`~susp_ros.optim.EvaluateFn`.

    Parameters
    ----------
    workers : the workers known at the start
    clock : time and waiting (:class:`MonotonicClock` in the node, a fake one in tests)
    timeout : s, the longest a round of chunks may take from its send (parameter ``eval_timeout``)
    discover : called with the names known so far before every batch (and after a failed
        round); returns the workers that joined
    accept_timeout : s, a request not accepted by then is sent again
    resends : how many times a request is sent again
    gone_grace : s, a worker not alive for this long has died
    poll : s, the longest wait between two looks at the tickets
    log : called with (level, message), level ``"info"`` or ``"warning"``
    """

    def __init__(self, workers: Iterable[Worker] = (), *, clock: Clock, timeout: float,
                 discover: Callable[[Collection[str]], Iterable[Worker]] | None = None,
                 accept_timeout: float = 3.0, resends: int = 2, gone_grace: float = 2.0, poll: float = 0.2,
                 log: Callable[[str, str], None] | None = None) -> None:
        self.workers: dict[str, Worker] = {w.name: w for w in workers}
        self.dead: set[str] = set()
        self.speed: dict[str, float] = {}  # worker -> designs per second (moving average)
        self.clock = clock
        self.timeout = float(timeout)
        self.accept_timeout = float(accept_timeout)
        self.resends = int(resends)
        self.gone_grace = float(gone_grace)
        self.poll = float(poll)
        self.batches = 0
        self._discover = discover
        self._log = log or (lambda _level, _msg: None)

    # ------------------------------------------------------------ the workers
    def discover(self) -> list[str]:
        """Add the workers that joined; return their names."""
        if self._discover is None:
            return []
        new = [w for w in self._discover(set(self.workers)) if w.name not in self.workers]
        for w in new:
            self.workers[w.name] = w
        if new:
            self._log("info", f"evaluator(s) joined: {', '.join(w.name for w in new)}")
        return [w.name for w in new]

    def ready(self) -> list[str]:
        """Names of the workers alive now, sorted."""
        return sorted(n for n, w in self.workers.items() if w.alive())

    def wait_for(self, minimum: int, timeout: float, what: str = "") -> list[str]:
        """Discover until ``minimum`` workers are alive (at most ``timeout`` s); return their names.

        Raises
        ------
        EvaluationError
            Fewer than ``minimum`` within ``timeout``, naming how many (``what`` says which, e.g.
            ``matching '*evaluator*'``).
        """
        t0 = last_log = self.clock.now()
        while True:
            self.discover()
            ready = self.ready()
            if len(ready) >= minimum:
                return ready
            now = self.clock.now()
            if now - t0 > timeout:
                raise EvaluationError(f"only {len(ready)} of {minimum} evaluator(s){' ' + what if what else ''} "
                                      f"found within {timeout:g} s: {', '.join(ready) or 'none'}")
            if now - last_log > 5.0:
                last_log = now
                self._log("info", f"found {len(ready)} of {minimum} evaluator(s) so far")
            self.clock.wait(0.1)

    # ------------------------------------------------------------ one batch
    def evaluate(self, X: np.ndarray) -> list[Result]:
        """Results of every row of ``X``, in order (see the module's docstring).

        Raises
        ------
        EvaluationError
            No worker at all, none left alive after a failed round, or the rounds used up.
        """
        X = np.asarray(X, dtype=float)
        n = X.shape[0]
        if n == 0:
            return []
        self.batches += 1
        self.discover()
        if not self.workers:
            raise EvaluationError("no evaluator to send the batch to")
        usable = [w for n_, w in self.workers.items() if n_ not in self.dead] or list(self.workers.values())
        live = [w for w in usable if w.alive()] or usable
        chunks = split(n, [self.speed.get(w.name, 0.0) for w in live])
        pending = [(w, idx) for w, idx in zip(live, chunks, strict=True) if len(idx)]
        out: list[Result | None] = [None] * n
        for _round in range(len(self.workers) + 1):
            failed = self._round(X, pending, out)
            if not failed:
                return out  # type: ignore[return-value]
            self.discover()  # one that joined meanwhile can take over
            live = [w for n_, w in self.workers.items() if n_ not in self.dead and w.alive()]
            if not live:
                raise EvaluationError("no evaluator node answers (all timed out or died)")
            pending = [(live[k % len(live)], idx) for k, idx in enumerate(failed)]
        raise EvaluationError("batch could not be evaluated")

    def _round(self, X: np.ndarray, pending: list[tuple[Worker, np.ndarray]],
               out: list[Result | None]) -> list[np.ndarray]:
        """Send every chunk, wait for all of them; fill ``out``; return the chunks that failed."""
        t0 = self.clock.now()
        deadline = t0 + self.timeout
        accept = min(self.accept_timeout, self.timeout)
        jobs = [_Job(w, idx, [w.submit(X[idx])], t0) for w, idx in pending]
        active = list(jobs)
        failed: list[_Job] = []
        while active:
            now = self.clock.now()
            for job in list(active):
                outcome = self._look(job, now, deadline, accept, X, out)
                if outcome is None:
                    continue
                active.remove(job)
                if outcome:
                    failed.append(job)
            if active:
                self.clock.wait(max(0.0, min(self.poll, deadline - self.clock.now())))
        for job in failed:
            self.dead.add(job.worker.name)
            self._log("warning", f"evaluator {job.worker.name!r} did not answer batch {self.batches} "
                                 f"({job.why}); retrying")
        return [job.index for job in failed]

    def _look(self, job: _Job, now: float, deadline: float, accept: float, X: np.ndarray,
              out: list[Result | None]) -> str | None:
        """Look at a job: None while it runs, "" when done (its results in place), else why it failed."""
        for t in job.tickets:
            res = t.results()
            if res is not None:
                if len(res) != len(job.index):
                    job.why = f"{len(res)} results for {len(job.index)} designs"
                    return job.why
                for j, r in zip(job.index, res, strict=True):
                    out[j] = r
                name = job.worker.name
                v = len(job.index) / max(now - job.sent, 1e-6)
                self.speed[name] = v if name not in self.speed else 0.5 * (self.speed[name] + v)
                return ""
        states = [t.accepted() for t in job.tickets]
        job.accepted = job.accepted or any(s is True for s in states)
        if states[-1] is False and not job.accepted:
            job.why = "refused"
        elif not job.accepted and now - job.sent >= accept:
            if len(job.tickets) <= self.resends:
                job.tickets.append(job.worker.submit(X[job.index]))
                job.sent = now
                return None
            job.why = f"not accepted within {accept:g} s, {len(job.tickets)} times"
        elif now >= deadline:
            job.why = f"no answer within {self.timeout:g} s"
        elif job.worker.alive():
            job.gone_since = None
            return None
        elif job.gone_since is None:
            job.gone_since = now
            return None
        elif now - job.gone_since > self.gone_grace:
            job.why = f"gone for {self.gone_grace:g} s"
        else:
            return None
        return job.why
